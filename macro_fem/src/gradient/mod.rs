//! The second-gradient continuum (sect. 2.2.4) on the mixed C0 elements of
//! `element::mixed_gradient` with the law of `material::gradient_elastic`: closed forms
//! ([`analytic`]), the benchmark problems (the 1D layer and bar, pure bending, the
//! manufactured field) solvable on any mesh, and the stability checks of the element choice
//! ([`stability`]).

pub mod analytic;
pub mod stability;

use crate::assembly::Model;
use crate::bc::{BoundaryConditions, Component, Load};
use crate::element::ElementType;
use crate::error::FemError;
use crate::material::{GaussPointId, GradientConstants, GradientElastic, Material};
use crate::problems::{Solution, solve_linear};
use crate::solve::Solver;
use analytic::{Layer1d, PlateGradient};
use meshes::{CellKind, Mesh};

/// A column mesh 0 ≤ x ≤ w, 0 ≤ y ≤ h with `nx × ny` cells, refined towards both plates:
/// `plate_grading` is the ratio of the middle to the plate cell height. Groups "bottom",
/// "right", "top", "left", "domain".
pub fn layer_mesh(
    kind: CellKind,
    h: f64,
    w: f64,
    nx: usize,
    ny: usize,
    plate_grading: f64,
) -> Result<Mesh, FemError> {
    use meshes::structured::{Block, Side, graded};
    let half = graded(ny.div_ceil(2), plate_grading);
    let mut t: Vec<f64> = half.iter().map(|s| 0.5 * s).collect();
    if ny % 2 == 1 {
        // An odd count: the middle cell straddles h/2.
        t.pop();
    }
    for s in half.iter().rev().skip(1) {
        t.push(1.0 - 0.5 * s);
    }
    let map = move |s: f64, tt: f64| [s * w, tt * h];
    let side = |sd: Side, _p: f64| match sd {
        Side::Bottom => "bottom",
        Side::Right => "right",
        Side::Top => "top",
        Side::Left => "left",
    };
    Block {
        kind,
        s: graded(nx, 1.0),
        t,
        map: &map,
        side_group: &side,
    }
    .build()
    .map_err(|e| FemError::Input(e.0))
}

/// What moves in the 1D layer problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayerMode {
    /// Simple shear u_x(y), u_y = 0: modulus μ.
    Shear,
    /// Uniaxial strain u_y(y), u_x = 0 (the bar of reference §4.2): modulus λ + 2μ.
    Uniaxial,
}

/// The layer 0 ≤ y ≤ h between two plates (reference §4.2): bottom u = 0, top u = U in the
/// loaded direction, the other displacement component and its gradient zero everywhere;
/// the plates' gradient conditions from `ends`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientLayer {
    pub mode: LayerMode,
    pub ends: PlateGradient,
    pub top_u: f64,
    /// Double traction R̄ on the top plate (with `BottomClamped`; 0 otherwise).
    pub top_double_traction: f64,
    pub k: GradientConstants,
}

impl GradientLayer {
    /// The loaded component (0: x for shear, 1: y for the bar).
    fn comp(&self) -> usize {
        match self.mode {
            LayerMode::Shear => 0,
            LayerMode::Uniaxial => 1,
        }
    }

    /// The modulus m of the 1D equation.
    pub fn modulus(&self) -> f64 {
        match self.mode {
            LayerMode::Shear => self.k.mu,
            LayerMode::Uniaxial => self.k.p_modulus(),
        }
    }

    /// The closed form of a layer of height h.
    pub fn exact(&self, h: f64) -> Layer1d {
        Layer1d {
            h,
            l: self.k.l,
            top_u: self.top_u,
            modulus: self.modulus(),
            ends: self.ends,
            top_double_traction: self.top_double_traction,
        }
    }

    pub fn bc(&self) -> BoundaryConditions {
        let (i, o) = (self.comp(), 1 - self.comp());
        let c = |i: usize| [Component::Ux, Component::Uy][i];
        let mut bc = BoundaryConditions::default();
        bc.fix("bottom", c(i), 0.0)
            .fix("top", c(i), self.top_u)
            .fix("domain", c(o), 0.0)
            .fix("domain", Component::psi(o, 0), 0.0)
            .fix("domain", Component::psi(o, 1), 0.0);
        match self.ends {
            PlateGradient::Clamped => {
                bc.clamp_gradient("bottom").clamp_gradient("top");
            }
            PlateGradient::BottomClamped => {
                bc.clamp_gradient("bottom");
            }
            PlateGradient::Free => {}
        }
        if self.top_double_traction != 0.0 {
            let mut r = [0.0; 2];
            r[i] = self.top_double_traction;
            bc.loads.push(Load::DoubleTraction {
                group: "top".into(),
                r,
            });
        }
        bc
    }

    /// Solves on `mesh` (groups "bottom", "top", "domain"). Scalars: `m_app` = τ h / U with
    /// τ the reaction on "top" per unit width (the total stress σ = T − ρ), `ratio` =
    /// m_app/m, `ratio_reference`, `tau`, `u_error` = max over nodes |u − u_exact| / U,
    /// `gamma_error` = max over ψ nodes |ψ − u′_exact| / max |u′_exact|.
    pub fn solve(&self, mesh: Mesh, element: ElementType) -> Result<Solution, FemError> {
        if self.top_double_traction != 0.0 && self.ends != PlateGradient::BottomClamped {
            return Err(FemError::Input(format!(
                "a double traction on the top plate needs the top gradient free (plates = \"bottom_clamped\"), not \"{}\"",
                self.ends.name()
            )));
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &mesh.nodes {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let exact = self.exact(h);
        let mat = GradientElastic::new(self.k);
        let (i, top_u) = (self.comp(), self.top_u);
        let mut sol = solve_linear(mesh, element, &mat, &self.bc(), |s, m: &Model| {
            let psi = m.nodal_psi(&s.u);
            let (mut eu, mut eg, mut gmax) = (0.0f64, 0.0f64, 0.0f64);
            for (n, p) in m.nodes.iter().enumerate() {
                let ex = exact.at(p[1] - lo[1]);
                if let Some(d) = m.dofs.u[n] {
                    eu = eu.max((s.u[d[i]] - ex[0]).abs());
                }
                if m.dofs.psi[n].is_some() {
                    eg = eg.max((psi[n][2 * i + 1] - ex[1]).abs());
                    gmax = gmax.max(ex[1].abs());
                }
            }
            vec![
                ("u_error".into(), eu / top_u.abs()),
                ("gamma_error".into(), eg / gmax),
            ]
        })?;
        let r = sol
            .reactions
            .iter()
            .find(|r| r.0 == "top")
            .map_or(f64::NAN, |r| r.1[i]);
        let tau = r / w;
        let m_app = tau * h / top_u;
        sol.scalars.extend([
            ("m_app".into(), m_app),
            ("ratio".into(), m_app / self.modulus()),
            ("ratio_reference".into(), exact.stiffness_ratio()),
            ("tau".into(), tau),
            ("energy".into(), sol.energy),
        ]);
        Ok(sol)
    }
}

/// Loads of the body force of a field `f` (per unit area).
pub fn body_load(f: impl Fn([f64; 2]) -> [f64; 2] + Send + Sync + 'static) -> Load {
    Load::Body(std::sync::Arc::new(move |p| {
        let v = f(p);
        [v[0], v[1], 0.0]
    }))
}

/// An exact second-gradient field for error norms: u, ∇u ([i][j] = ∂_j u_i), ∇∇u
/// ([i][j][k] = ∂_j∂_k u_i) and the multiplier ρ = div Q.
pub trait ExactField {
    fn u(&self, p: [f64; 2]) -> [f64; 2];
    fn grad(&self, p: [f64; 2]) -> [[f64; 2]; 2];
    fn hess(&self, p: [f64; 2]) -> [[[f64; 2]; 2]; 2];
    fn rho(&self, p: [f64; 2]) -> [[f64; 2]; 2];
}

impl ExactField for analytic::Manufactured {
    fn u(&self, p: [f64; 2]) -> [f64; 2] {
        analytic::Manufactured::u(self, p)
    }
    fn grad(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        analytic::Manufactured::grad(self, p)
    }
    fn hess(&self, p: [f64; 2]) -> [[[f64; 2]; 2]; 2] {
        analytic::Manufactured::hess(self, p)
    }
    fn rho(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        analytic::Manufactured::rho(self, p)
    }
}

/// Errors of a mixed solution against an exact field.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GradientErrors {
    /// ‖u − u_h‖ and |u − u_h|₁ (L2 of ∇u − ∇u_h).
    pub u_l2: f64,
    pub u_h1: f64,
    /// ‖∇u − ψ_h‖ and ‖∇∇u − ∇ψ_h‖.
    pub psi_l2: f64,
    pub psi_h1: f64,
    /// ‖ρ − ρ_h‖ over the elements that do not touch the boundary (the multiplier of the
    /// continuum has a surface part on edges where the tangential ψ is free; its discrete
    /// image is a boundary layer one element thick, see `element::mixed_gradient`).
    pub rho_l2_interior: f64,
    /// ‖ρ − ρ_h‖ over all elements.
    pub rho_l2: f64,
}

/// L2 errors of u, ∇u, ψ, ∇ψ and ρ of the converged state of `s` against `exact`, with the
/// element's high-order load rule.
pub fn error_norms<M: Material>(s: &Solver<'_, M>, exact: &dyn ExactField) -> GradientErrors {
    let (model, u) = (s.model, &s.u[..]);
    use crate::element::{self, mixed_gradient as mixed};
    let rule = model.etype.load_rule();
    let mut on_boundary = vec![false; model.nodes.len()];
    for c in model.mesh.cells.iter().filter(|c| c.kind.dim() == 1) {
        for &n in &c.nodes {
            on_boundary[n] = true;
        }
    }
    let rho_elem = element_multipliers(s);
    let mut e = GradientErrors::default();
    let mut ue = vec![0.0; model.nd()];
    for (k, el) in model.elements.iter().enumerate() {
        let xs: Vec<[f64; 2]> = el.nodes.iter().map(|&n| model.nodes[n]).collect();
        let scale = element::size_scale(&xs);
        let mx = mixed::Mixed::new(&model.etype, &xs, &model.rule, el.id, el.free_edges);
        for (o, &d) in ue.iter_mut().zip(&el.dofs) {
            *o = u[d];
        }
        let interior = !el.nodes.iter().any(|&n| on_boundary[n]);
        for (p, w) in rule.points.iter().zip(&rule.weights) {
            let Ok(pd) = element::eval_point(&model.etype, &xs, *p, el.id, scale) else {
                continue;
            };
            let dw = w * pd.det_j;
            let (ux, gx, hx, rx) = (
                exact.u(pd.x),
                exact.grad(pd.x),
                exact.hess(pd.x),
                exact.rho(pd.x),
            );
            let psi = mixed::psi_at(&mx, &pd, &ue);
            let dpsi = mixed::grad_psi_at(&mx, &pd, &ue);
            let rho = rho_elem[k];
            for i in 0..2 {
                let mut uh = 0.0;
                for a in 0..mx.lay.nu {
                    uh += pd.n[a] * ue[2 * a + i];
                }
                e.u_l2 += (uh - ux[i]).powi(2) * dw;
                for j in 0..2 {
                    let mut gh = 0.0;
                    for a in 0..mx.lay.nu {
                        gh += pd.dn[a][j] * ue[2 * a + i];
                    }
                    e.u_h1 += (gh - gx[i][j]).powi(2) * dw;
                    e.psi_l2 += (psi[i][j] - gx[i][j]).powi(2) * dw;
                    for kk in 0..2 {
                        e.psi_h1 += (dpsi[i][j][kk] - hx[i][j][kk]).powi(2) * dw;
                    }
                    let r2 = (rho[i][j] - rx[i][j]).powi(2) * dw;
                    e.rho_l2 += r2;
                    if interior {
                        e.rho_l2_interior += r2;
                    }
                }
            }
        }
    }
    GradientErrors {
        u_l2: e.u_l2.sqrt(),
        u_h1: e.u_h1.sqrt(),
        psi_l2: e.psi_l2.sqrt(),
        psi_h1: e.psi_h1.sqrt(),
        rho_l2_interior: e.rho_l2_interior.sqrt(),
        rho_l2: e.rho_l2.sqrt(),
    }
}

/// The multiplier ρ_K of every element (P0): the DOF values for global multipliers; for an
/// element-wise eliminated one (`element::mixed_gradient`) it is recovered from the bubble's
/// equation, ρ_K,ij = −(1/∫_K b) ∫_K Σ_r w_r s_r ∂e_r/∂(ψ_b)_ij dA, with s the stress
/// vector of the converged state and e the generalized strain.
pub fn element_multipliers<M: Material>(s: &Solver<'_, M>) -> Vec<[[f64; 2]; 2]> {
    use crate::element;
    let model = s.model;
    let ngp = model.rule.len();
    let w = model.formulation.work_weights();
    let mut out = Vec::with_capacity(model.elements.len());
    let mut ue = vec![0.0; model.nd()];
    let mut trial = s.committed.clone();
    for (k, el) in model.elements.iter().enumerate() {
        let xs: Vec<[f64; 2]> = el.nodes.iter().map(|&n| model.nodes[n]).collect();
        let scale = element::size_scale(&xs);
        let op = crate::assembly::bbar_operator(model, k, &xs).expect("mixed element");
        let mx = op.mixed.as_ref().expect("mixed element");
        for (o, &d) in ue.iter_mut().zip(&el.dofs) {
            *o = s.u[d];
        }
        if !mx.lay.condensed() {
            let mut r = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    r[i][j] = ue[mx.lay.rho + 2 * i + j];
                }
            }
            out.push(r);
            continue;
        }
        let mut r = [[0.0; 2]; 2];
        for q in 0..ngp {
            let Ok(pd) = element::eval_point(&model.etype, &xs, model.rule.points[q], el.id, scale)
            else {
                continue;
            };
            let gp = GaussPointId {
                element: k,
                element_id: el.id,
                point: q,
                index: k * ngp + q,
                x: pd.x,
            };
            let kin = crate::assembly::kinematics(model, &pd, &ue, Some(&op));
            let Ok(resp) = s.material.evaluate(
                &gp,
                &kin,
                &s.committed[k * ngp + q],
                &mut trial[k * ngp + q],
            ) else {
                continue;
            };
            let dw = model.rule.weights[q] * pd.det_j;
            let db = pd.dp[mx.lay.nc];
            for i in 0..2 {
                // ∂G_i,jk/∂(ψ_b)_ij' : rows 4 + 3i + (11, 12, 22).
                let base = 4 + 3 * i;
                let ws = |rr: usize| w[rr] * resp.stress[rr];
                // j' = 1: G_i11 ← ∂_1 b, G_i12 ← ½ ∂_2 b.
                r[i][0] -= (ws(base) * db[0] + ws(base + 1) * 0.5 * db[1]) * dw;
                // j' = 2: G_i12 ← ½ ∂_1 b, G_i22 ← ∂_2 b.
                r[i][1] -= (ws(base + 1) * 0.5 * db[0] + ws(base + 2) * db[1]) * dw;
            }
        }
        for row in &mut r {
            for v in row.iter_mut() {
                *v /= mx.bubble_integral;
            }
        }
        out.push(r);
    }
    out
}

/// How the pure-bending strip of reference §4.3 is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BendingSupport {
    /// u and ∂_x u of the exact field prescribed on both ends x = 0, L (the corner forces
    /// are reactions).
    ClampedEnds,
    /// Left end clamped; right end loaded by the exact traction P = (E′κy, 0) with R = 0,
    /// and — if `corner_forces` — the corner forces E_x = ±l²E′κ at its two corners.
    LoadedEnd { corner_forces: bool },
}

/// Pure bending of the strip 0 ≤ x ≤ L, |y| ≤ h/2 (reference §4.3): the exact field has
/// constant ∇ε and needs the corner forces E_x = ±l²E′κ; D/D₀ = 1 + 12 (l/h)².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BendingStrip {
    pub kappa: f64,
    pub k: GradientConstants,
    pub support: BendingSupport,
}

impl BendingStrip {
    /// ν of the law (plane strain), for the exact field.
    pub fn nu(&self) -> f64 {
        self.k.lambda / (2.0 * (self.k.lambda + self.k.mu))
    }

    pub fn field(&self) -> analytic::Bending {
        analytic::Bending {
            kappa: self.kappa,
            nu: self.nu(),
        }
    }

    /// The conditions on a mesh with groups "left", "right" and the corner point groups
    /// "top_right", "bottom_right" (meshes::structured::rectangle).
    pub fn bc(&self) -> BoundaryConditions {
        let f = self.field();
        let mut bc = BoundaryConditions::default();
        let mut clamp = |g: &str| {
            for i in 0..2 {
                bc.prescribe(
                    g,
                    [Component::Ux, Component::Uy][i],
                    std::sync::Arc::new(move |x| f.u(x)[i]),
                );
            }
            bc.normal_gradient.push(crate::bc::NormalGradient {
                group: g.to_string(),
                value: [0, 1].map(|i| {
                    crate::bc::Value::Field(std::sync::Arc::new(move |x| f.grad(x)[i][0]))
                }),
            });
        };
        clamp("left");
        match self.support {
            BendingSupport::ClampedEnds => clamp("right"),
            BendingSupport::LoadedEnd { corner_forces } => {
                let ep = 2.0 * self.k.mu / (1.0 - self.nu());
                let kappa = self.kappa;
                bc.loads.push(Load::TractionField {
                    group: "right".into(),
                    t: std::sync::Arc::new(move |x| [ep * kappa * x[1], 0.0]),
                });
                if corner_forces {
                    let e = analytic::Bending::corner_force(&self.k, self.nu(), self.kappa);
                    bc.loads.push(Load::Point {
                        group: "top_right".into(),
                        f: [e, 0.0, 0.0],
                    });
                    bc.loads.push(Load::Point {
                        group: "bottom_right".into(),
                        f: [-e, 0.0, 0.0],
                    });
                }
            }
        }
        bc
    }

    /// Solves on `mesh` (the strip, y from −h/2 to h/2). Scalars: `stiffness_ratio` =
    /// energy / (½ D₀ κ² L) with D₀ = E′h³/12, `stiffness_ratio_reference` = 1 + 12(l/h)²,
    /// `u_error` = max over nodes |u − u_exact| / max |u_exact|, and the reactions on
    /// "right": `end_moment` = Σ R_x y and `corner_reaction` = R_x at "top_right".
    pub fn solve(&self, mesh: Mesh, element: ElementType) -> Result<Solution, FemError> {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &mesh.nodes {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let (len, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let f = self.field();
        let mat = GradientElastic::new(self.k);
        let mut sol = solve_linear(mesh, element, &mat, &self.bc(), |s, m: &Model| {
            let (mut e, mut umax) = (0.0f64, 0.0f64);
            for (n, p) in m.nodes.iter().enumerate() {
                if let Some(d) = m.dofs.u[n] {
                    let ex = f.u(*p);
                    for i in 0..2 {
                        e = e.max((s.u[d[i]] - ex[i]).abs());
                        umax = umax.max(ex[i].abs());
                    }
                }
            }
            let reaction =
                |n: usize| m.dofs.u[n].map_or(0.0, |d| s.f_int[d[0]] - s.lambda * m.f_ref[d[0]]);
            let nodes_of = |g: &str| {
                m.mesh
                    .group(g, None)
                    .map(|g| m.mesh.nodes_in(g))
                    .unwrap_or_default()
            };
            // The end moment M = ∫ σ_xx y of the reactions, from their virtual work on a
            // rigid rotation (δu = θ(−y, x), δψ_xy = −θ, δψ_yx = θ): the u reactions and
            // the reactions of the prescribed ψ (double forces) both take part.
            let r = |d: usize| s.f_int[d] - s.lambda * m.f_ref[d];
            let moment: f64 = nodes_of("right")
                .iter()
                .map(|&n| {
                    let x = m.nodes[n];
                    let mut v = 0.0;
                    if let Some(d) = m.dofs.u[n] {
                        v += x[1] * r(d[0]) - x[0] * r(d[1]);
                    }
                    if let Some(d) = m.dofs.psi[n] {
                        v += r(d[1]) - r(d[2]);
                    }
                    v
                })
                .sum();
            let corner: f64 = nodes_of("top_right").iter().map(|&n| reaction(n)).sum();
            vec![
                ("u_error".into(), e / umax),
                ("end_moment".into(), moment),
                ("corner_reaction".into(), corner),
            ]
        })?;
        let ep = 2.0 * self.k.mu / (1.0 - self.nu());
        let d0 = ep * h.powi(3) / 12.0;
        sol.scalars.extend([
            (
                "stiffness_ratio".into(),
                sol.energy / (0.5 * d0 * self.kappa * self.kappa * len),
            ),
            (
                "stiffness_ratio_reference".into(),
                analytic::Bending::stiffness_ratio(self.k.l, h),
            ),
            ("energy".into(), sol.energy),
        ]);
        Ok(sol)
    }
}
