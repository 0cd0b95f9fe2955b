//! Post-processing: stress recovery at nodes and error norms against exact fields.

use crate::assembly::{self, Model};
use crate::element::{self, MAX_NODES};
use crate::material::{GaussPointId, Material};
use crate::solve::Solver;

/// Stress T and couple stress M at mesh node `node`, recovered as the average over the
/// elements that contain the node of the stress evaluated at the node itself from each
/// element's interpolation (the material is called with the converged history of the
/// element's first Gauss point; exact for history-free laws).
pub fn stress_at_node<M: Material>(
    s: &Solver<'_, M>,
    node: usize,
) -> Option<([[f64; 2]; 2], [f64; 2])> {
    let m = s.model;
    let mut t = [[0.0; 2]; 2];
    let mut mm = [0.0; 2];
    let mut cnt = 0.0;
    let ngp = m.rule.len();
    for (k, e) in m.elements.iter().enumerate() {
        let Some(a) = e.nodes.iter().position(|&n| n == node) else {
            continue;
        };
        let xs: Vec<[f64; 2]> = e.nodes.iter().map(|&n| m.nodes[n]).collect();
        let xi = m.etype.u.node_coords()[a];
        let pd = element::eval_point(&m.etype, &xs, xi, e.id, element::size_scale(&xs)).ok()?;
        let ue: Vec<f64> = e.dofs.iter().map(|&d| s.u[d]).collect();
        let bbar = assembly::bbar_operator(m, k, &xs);
        let kin = assembly::kinematics(m, &pd, &ue, bbar.as_ref());
        let gp = GaussPointId {
            element: k,
            element_id: e.id,
            point: 0,
            index: k * ngp,
            x: pd.x,
        };
        let mut trial = s.committed[k * ngp].clone();
        let r = s
            .material
            .evaluate(&gp, &kin, &s.committed[k * ngp], &mut trial)
            .ok()?;
        let rt = r.t();
        for i in 0..2 {
            for j in 0..2 {
                t[i][j] += rt[i][j];
            }
            mm[i] += r.m()[i];
        }
        cnt += 1.0;
    }
    if cnt == 0.0 {
        return None;
    }
    for i in 0..2 {
        for j in 0..2 {
            t[i][j] /= cnt;
        }
        mm[i] /= cnt;
    }
    Some((t, mm))
}

/// The mesh node nearest to `p` among `candidates` (all nodes if empty).
pub fn nearest_node(model: &Model, p: [f64; 2], candidates: &[usize]) -> usize {
    let all: Vec<usize>;
    let list = if candidates.is_empty() {
        all = (0..model.nodes.len())
            .filter(|&n| model.dofs.u[n].is_some())
            .collect();
        &all
    } else {
        candidates
    };
    *list
        .iter()
        .min_by(|&&a, &&b| {
            let da = (model.nodes[a][0] - p[0]).hypot(model.nodes[a][1] - p[1]);
            let db = (model.nodes[b][0] - p[0]).hypot(model.nodes[b][1] - p[1]);
            da.total_cmp(&db)
        })
        .expect("a non-empty node list")
}

/// Errors of a discrete solution against an exact one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorNorms {
    pub u_l2: f64,
    pub u_h1: f64,
    pub phi_l2: f64,
    pub phi_h1: f64,
}

/// L2 norms and H1 seminorms of u − u_exact and φ − φ_exact over the domain, with the
/// element's high-order load rule. `exact(x)` returns (u_x, u_y, φ) and `grad(x)` their
/// gradients [[u_x,x, u_x,y], [u_y,x, u_y,y], [φ,x, φ,y]].
pub fn error_norms(
    model: &Model,
    u: &[f64],
    exact: &dyn Fn([f64; 2]) -> [f64; 3],
    grad: &dyn Fn([f64; 2]) -> [[f64; 2]; 3],
) -> ErrorNorms {
    let rule = model.etype.load_rule();
    let mut e = ErrorNorms::default();
    let nu = model.etype.u.nodes();
    let np = model.etype.phi_nodes();
    for el in &model.elements {
        let xs: Vec<[f64; 2]> = el.nodes.iter().map(|&n| model.nodes[n]).collect();
        let scale = element::size_scale(&xs);
        let ue: Vec<f64> = el.dofs.iter().map(|&d| u[d]).collect();
        for (p, w) in rule.points.iter().zip(&rule.weights) {
            let Ok(pd) = element::eval_point(&model.etype, &xs, *p, el.id, scale) else {
                continue;
            };
            let dw = w * pd.det_j;
            let ex = exact(pd.x);
            let gx = grad(pd.x);
            let mut uh = [0.0; 2];
            let mut gh = [[0.0; 2]; 2];
            for a in 0..nu.min(MAX_NODES) {
                for i in 0..2 {
                    uh[i] += pd.n[a] * ue[2 * a + i];
                    for j in 0..2 {
                        gh[i][j] += pd.dn[a][j] * ue[2 * a + i];
                    }
                }
            }
            for i in 0..2 {
                e.u_l2 += (uh[i] - ex[i]).powi(2) * dw;
                for j in 0..2 {
                    e.u_h1 += (gh[i][j] - gx[i][j]).powi(2) * dw;
                }
            }
            if np > 0 {
                let mut ph = 0.0;
                let mut gp = [0.0; 2];
                for b in 0..np {
                    let v = ue[2 * nu + b];
                    ph += pd.m[b] * v;
                    gp[0] += pd.dm[b][0] * v;
                    gp[1] += pd.dm[b][1] * v;
                }
                e.phi_l2 += (ph - ex[2]).powi(2) * dw;
                e.phi_h1 += ((gp[0] - gx[2][0]).powi(2) + (gp[1] - gx[2][1]).powi(2)) * dw;
            }
        }
    }
    ErrorNorms {
        u_l2: e.u_l2.sqrt(),
        u_h1: e.u_h1.sqrt(),
        phi_l2: e.phi_l2.sqrt(),
        phi_h1: e.phi_h1.sqrt(),
    }
}
