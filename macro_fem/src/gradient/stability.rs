//! Numerical stability checks of a mixed second-gradient discretization on small meshes,
//! with dense linear algebra (nalgebra):
//!
//! * [`dense_tangent`]: the assembled tangent on the free DOFs; its zero eigenvalues
//!   ([`zero_modes`]) are the rigid modes not removed by the constraints plus any spurious
//!   zero-energy kinematic mode or multiplier mode;
//! * [`inf_sup`]: the discrete inf–sup constant of the multiplier,
//!   β_h = min_ρ sup_(u,ψ) ∫ρ:(ψ − ∇u) / (‖(u, ψ)‖_X ‖ρ‖₀) with ‖(u, ψ)‖²_X = ‖u‖²₁ + ‖ψ‖²₀,
//!   the square root of the smallest eigenvalue of B X⁻¹ Bᵀ r = β² M r (M the L2 mass of
//!   the multiplier). A choice of orders is stable if β_h stays bounded away from zero under
//!   refinement (Chapelle & Bathe's numerical inf–sup test).
//!
//! Both need the multiplier as DOFs: use the global ("…g") elements; the element-wise
//! elimination changes nothing in u and ψ (tests).

use crate::assembly::{self, Assembled, Model};
use crate::element;
use crate::error::FemError;
use crate::material::Material;
use nalgebra::{DMatrix, DVector};

/// The tangent K_ff of `model` at zero displacement as a dense matrix.
pub fn dense_tangent<M: Material>(model: &Model, material: &M) -> Result<DMatrix<f64>, FemError> {
    let ngp = model.rule.len();
    let mut committed = Vec::with_capacity(model.n_gauss());
    for (k, e) in model.elements.iter().enumerate() {
        for q in 0..ngp {
            committed.push(material.initial_state(&crate::material::GaussPointId {
                element: k,
                element_id: e.id,
                point: q,
                index: k * ngp + q,
                x: [0.0; 2],
            }));
        }
    }
    let mut trial = committed.clone();
    let mut asm = Assembled::new(model);
    let u = vec![0.0; model.dofs.n_dofs];
    assembly::assemble(model, material, &u, &committed, &mut trial, true, &mut asm)
        .map_err(|f| FemError::Input(f.message))?;
    let n = model.n_free;
    let p = &asm.pattern;
    let mut k = DMatrix::zeros(n, n);
    for j in 0..n {
        for q in p.col_ptr[j]..p.col_ptr[j + 1] {
            k[(p.row_idx[q], j)] = asm.k_values[q];
        }
    }
    Ok(k)
}

/// Number of eigenvalues of the symmetric `k` with |λ| ≤ `tol` · max |λ|.
pub fn zero_modes(k: &DMatrix<f64>, tol: f64) -> usize {
    let eig = k.clone().symmetric_eigen();
    let max = eig.eigenvalues.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    eig.eigenvalues
        .iter()
        .filter(|v| v.abs() <= tol * max)
        .count()
}

/// The discrete inf–sup constant β_h of the multiplier of `model` (module docs), which must
/// carry global multipliers. Returns (β_h, number of multiplier DOFs).
pub fn inf_sup<M: Material>(model: &Model, material: &M) -> Result<(f64, usize), FemError> {
    let k = dense_tangent(model, material)?;
    // Free DOF lists: multipliers and primal (u, ψ) unknowns.
    let mut mult = Vec::new();
    let mut primal = Vec::new();
    for (d, f) in model.free.iter().enumerate() {
        if let Some(i) = f {
            if model.dofs.is_multiplier(d) {
                mult.push((d, *i));
            } else {
                primal.push((d, *i));
            }
        }
    }
    if mult.is_empty() {
        return Err(FemError::Input(
            "inf–sup: the model has no multiplier DOFs (use a global \"…g\" element)".into(),
        ));
    }
    let mut pos = vec![usize::MAX; model.dofs.n_dofs];
    for (k, (d, _)) in primal.iter().enumerate() {
        pos[*d] = k;
    }
    // X: H1 Gram of u, L2 Gram of ψ (corner and bubble shapes), on the free primal DOFs.
    let np = primal.len();
    let mut x = DMatrix::<f64>::zeros(np, np);
    let mut mass = vec![0.0; model.dofs.n_dofs];
    let lay = element::mixed_gradient::Layout::of(&model.etype);
    for e in &model.elements {
        let xs: Vec<[f64; 2]> = e.nodes.iter().map(|&n| model.nodes[n]).collect();
        let scale = element::size_scale(&xs);
        for (q, w) in model.rule.points.iter().zip(&model.rule.weights) {
            let pd = element::eval_point(&model.etype, &xs, *q, e.id, scale)
                .map_err(|err| FemError::Input(err.to_string()))?;
            let dw = w * pd.det_j;
            for a in 0..lay.nu {
                for b in 0..lay.nu {
                    let g =
                        (pd.n[a] * pd.n[b] + pd.dn[a][0] * pd.dn[b][0] + pd.dn[a][1] * pd.dn[b][1])
                            * dw;
                    for i in 0..2 {
                        let (r, c) = (pos[e.dofs[2 * a + i]], pos[e.dofs[2 * b + i]]);
                        if r != usize::MAX && c != usize::MAX {
                            x[(r, c)] += g;
                        }
                    }
                }
            }
            for a in 0..lay.npsi {
                for b in 0..lay.npsi {
                    let g = pd.p[a] * pd.p[b] * dw;
                    for c4 in 0..4 {
                        let (r, c) = (
                            pos[e.dofs[lay.psi + 4 * a + c4]],
                            pos[e.dofs[lay.psi + 4 * b + c4]],
                        );
                        if r != usize::MAX && c != usize::MAX {
                            x[(r, c)] += g;
                        }
                    }
                }
            }
            for m in 0..lay.nrho {
                for c4 in 0..4 {
                    mass[e.dofs[lay.rho + 4 * m + c4]] += dw;
                }
            }
        }
    }
    let nm = mult.len();
    let mut bt = DMatrix::<f64>::zeros(np, nm);
    for (c, (_, fi)) in mult.iter().enumerate() {
        for (r, (_, fj)) in primal.iter().enumerate() {
            bt[(r, c)] = k[(*fj, *fi)];
        }
    }
    let chol = x.clone().cholesky().ok_or_else(|| {
        FemError::Input("inf–sup: the norm matrix is not positive definite".into())
    })?;
    let y = chol.solve(&bt);
    let s = bt.transpose() * y;
    let minv: DVector<f64> =
        DVector::from_iterator(nm, mult.iter().map(|(d, _)| 1.0 / mass[*d].sqrt()));
    let mut sm = s;
    for i in 0..nm {
        for j in 0..nm {
            sm[(i, j)] *= minv[i] * minv[j];
        }
    }
    let ev = sm.symmetric_eigen().eigenvalues;
    let min = ev.iter().cloned().fold(f64::INFINITY, f64::min).max(0.0);
    Ok((min.sqrt(), nm))
}
