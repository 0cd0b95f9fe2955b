//! The tangent handed to the macro solver: the RVE stiffness condensed onto the boundary,
//! `K_bb − K_bi K_ii⁻¹ K_ib`, projected onto the macro kinematics by the boundary map `A`,
//! `∂Σ/∂g = (1/V) Aᵀ K_cond A` (7 × 7 for the micropolar order, 10 × 10 for the gradient
//! order), computed from the interior factorization with `m` right-hand sides
//! ([`micro_dem::statics::condense`]). With the volume adjustment the contact part of the T
//! rows is scaled like the stress it differentiates.
//!
//! # The 6 × 6 in (ε̄, κ)
//! With small-displacement beams alone the micropolar response depends on `(H, φ̄)` only
//! through `ε̄ = H + E φ̄` (`ε̄12 = H12 + φ̄`, `ε̄21 = H21 − φ̄`): a rigid rotation
//! `H12 = −θ, H21 = θ, φ̄ = θ` is a null direction, `C₇ r = 0` for `r = (0, −1, 1, 0, 1, 0, 0)`,
//! and the φ̄ row of Σ is `T12 − T21`. Contacts (polygons turned exactly by φ) and
//! co-rotational beams break that, so the material evaluates every RVE at `g` with `φ̄ = 0`
//! (`RveMaterial::micropolar_input`): the macro's strain vector `(ε̄11, ε̄22, ε̄12, ε̄21, κ1, κ2)`
//! is then `g` itself, and its stress vector and 6 × 6 tangent are the rows and columns
//! [`MICROPOLAR_INDEX`] of Σ and C₇ — the exact derivative.
//!
//! # The linear response
//! An intact RVE with small-displacement beams and no contact is linear: `q = L g` with
//! `L = [A; −Z]`, `Σ = C g`. [`linear_cache`] computes `L`, `C` and each bond's deformation map
//! once per realization; [`linear_response`] then evaluates a material point with a matrix
//! product, and returns `None` (take the full path) when a bond would break or a contact
//! would close at `g`.

use super::average;
use super::{Configuration, LinearCache, Order, Realization, RveResponse};
use micro_dem::bond::beam::BeamDeformation;
use micro_dem::bond::interface::IpState;
use micro_dem::geometry::{MAX_VERTICES, OverlapScratch, Vec2, overlap_in};
use micro_dem::statics::Breaking;
use micro_dem::statics::{
    BreakEvent, Condensed, ElementKind, EquilibriumReport, Sink, Workspace, condense,
};
use nalgebra::Matrix6;

/// Positions in `g` of the macro strain components (ε̄11, ε̄22, ε̄12, ε̄21, κ1, κ2).
pub const MICROPOLAR_INDEX: [usize; 6] = [0, 3, 1, 2, 5, 6];

/// The generalized coordinates of micropolar kinematics (h[i][j] = H_ij).
pub fn micropolar_g(h: [[f64; 2]; 2], phi: f64, kappa: [f64; 2]) -> [f64; 10] {
    let mut g = [0.0; 10];
    g[..7].copy_from_slice(&[h[0][0], h[0][1], h[1][0], h[1][1], phi, kappa[0], kappa[1]]);
    g
}

/// The stress vector (T11, T22, T12, T21, M1, M2) and the 6 × 6 tangent (row-major) of a
/// micropolar response (module docs).
pub fn reduce_micropolar(sigma: &[f64], c7: &[f64]) -> ([f64; 6], [f64; 36]) {
    let mut s = [0.0; 6];
    let mut c = [0.0; 36];
    for (a, &ia) in MICROPOLAR_INDEX.iter().enumerate() {
        s[a] = sigma[ia];
        for (b, &ib) in MICROPOLAR_INDEX.iter().enumerate() {
            c[a * 6 + b] = c7[ia * 7 + ib];
        }
    }
    (s, c)
}

/// Positions in `g` of the macro second-gradient strain components (H11, H22, H12, H21,
/// G111, G112, G122, G211, G212, G222) (macro_fem's `Formulation::Gradient`).
pub const GRADIENT_INDEX: [usize; 10] = [0, 3, 1, 2, 4, 5, 6, 7, 8, 9];

/// The generalized coordinates of second-gradient kinematics (h[i][j] = H_ij; `gv` the
/// stored components (G111, G112, G122, G211, G212, G222), G symmetric in its last two
/// indices).
pub fn gradient_g(h: [[f64; 2]; 2], gv: &[f64; 6]) -> [f64; 10] {
    let mut g = [0.0; 10];
    g[..4].copy_from_slice(&[h[0][0], h[0][1], h[1][0], h[1][1]]);
    g[4..].copy_from_slice(gv);
    g
}

/// The macro stress vector (T11, T22, T12, T21, Q111, Q112, Q122, Q211, Q212, Q222) and the
/// 10 × 10 tangent ∂s_k/∂e_l (row-major, the stored components as variables) of a
/// second-gradient response. Σ is work-conjugate to `g`, in which `G_i12` stands for both
/// `G_i12` and `G_i21`; the macro work density counts the stored `Q_i12 δG_i12` twice
/// (macro_fem's work weights), so `Q_i12 = Σ_{G_i12} / 2` and every other component is the
/// entry of Σ itself: `Q_ijk = ∂W/∂G_ijk` (half the ⟨Q⟩ of (9.26), material module docs).
/// The rows of the tangent scale alike; weighted by the work weights it is `∂Σ/∂g` reordered,
/// symmetric for a hyperelastic RVE.
pub fn reduce_gradient(sigma: &[f64], c10: &[f64]) -> ([f64; 10], [f64; 100]) {
    let mut s = [0.0; 10];
    let mut c = [0.0; 100];
    for (a, &ia) in GRADIENT_INDEX.iter().enumerate() {
        let w = if a == 5 || a == 8 { 0.5 } else { 1.0 };
        s[a] = w * sigma[ia];
        for (b, &ib) in GRADIENT_INDEX.iter().enumerate() {
            c[a * 10 + b] = w * c10[ia * 10 + ib];
        }
    }
    (s, c)
}

/// Row scaling of the contact part: the T rows (0..4) by the volume-adjustment factor.
fn contact_row_scale(real: &Realization, row: usize) -> f64 {
    if real.order == Order::Micropolar && row < 4 {
        real.contact_factor
    } else {
        1.0
    }
}

/// `∂Σ/∂g` from a condensation (row-major).
pub fn projected(real: &Realization, c: &Condensed) -> Vec<f64> {
    let m = c.m;
    let mut out = vec![0.0; m * m];
    for i in 0..m {
        let s = contact_row_scale(real, i);
        for j in 0..m {
            out[i * m + j] = (c.cohesive[i * m + j] + s * c.contact[i * m + j]) / real.volume;
        }
    }
    out
}

/// The linear response of the intact realization (module docs); `None` unless small-
/// displacement beams and at least one bond.
pub fn linear_cache(real: &Realization) -> Option<LinearCache> {
    let model = &real.model;
    let n = model.n_dofs();
    let m = real.order.m();
    let q = vec![0.0; n];
    let broken = vec![false; model.n_bonds()];
    let cond = condensation(real, &q, &broken, &[]);
    if cond.regularized {
        return None;
    }
    let l = cond.y.clone();
    let _ = (n, m);
    let bond_maps = model
        .bonds()
        .iter()
        .map(|b| {
            let dofs = b.dofs();
            let b0 = b.b0();
            let mut out = vec![0.0; 3 * m];
            for r in 0..3 {
                for (c, &d) in dofs.iter().enumerate() {
                    for g in 0..m {
                        out[r * m + g] += b0[(r, c)] * l[(d, g)];
                    }
                }
            }
            out
        })
        .collect();
    Some(LinearCache {
        l,
        c: projected(real, &cond),
        bond_maps,
    })
}

/// The condensation of the RVE at `q` with its boundary conditions (interfaces stepping from
/// the committed `history`).
pub fn condensation(
    real: &Realization,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
) -> Condensed {
    condensation_in(real, q, broken, history, &mut real.workspace())
}

/// [`condensation`] in the workspace `ws` (of `real`), reusing the factorization it holds
/// when that is the tangent at `q`.
pub fn condensation_in(
    real: &Realization,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    ws: &mut Workspace,
) -> Condensed {
    condense(
        &real.model,
        q,
        broken,
        history,
        &real.pres,
        real.a_p.as_ref(),
        real.constraints
            .as_ref()
            .map(|(c, b)| (c.as_ref(), b.as_ref())),
        &real.stress_dofs,
        real.a_s.as_ref(),
        ws,
    )
}

/// Whether any bond-free candidate pair overlaps at `q`.
fn loose_contact(real: &Realization, q: &[f64]) -> bool {
    if real.loose_pairs.is_empty() {
        return false;
    }
    let model = &real.model;
    let mut a = [Vec2::zeros(); MAX_VERTICES];
    let mut b = [Vec2::zeros(); MAX_VERTICES];
    let mut scratch = OverlapScratch::default();
    real.loose_pairs.iter().any(|&k| {
        let p = model.contact_candidates()[k];
        let na = model.placed_into(
            p.i,
            Vec2::new(q[3 * p.i], q[3 * p.i + 1]),
            q[3 * p.i + 2],
            &mut a,
        );
        let nb = model.placed_into(
            p.j,
            Vec2::new(q[3 * p.j], q[3 * p.j + 1]),
            q[3 * p.j + 2],
            &mut b,
        );
        overlap_in(&mut scratch, &a[..na], &b[..nb]).is_some()
    })
}

/// `(T, M, Q)`: stress, couple stress and (second-gradient order) the higher-order stress.
type Measures = ([[f64; 2]; 2], [f64; 2], Option<[[[f64; 2]; 2]; 2]>);

/// Splits `Σ` into the stress measures of the order.
fn measures(order: Order, sigma: &[f64]) -> Measures {
    let t = [[sigma[0], sigma[1]], [sigma[2], sigma[3]]];
    match order {
        Order::Micropolar => (t, [sigma[5], sigma[6]], None),
        Order::Gradient => {
            let mut q = [[[0.0; 2]; 2]; 2];
            for i in 0..2 {
                let s = &sigma[4 + 3 * i..7 + 3 * i];
                q[i][0][0] = 2.0 * s[0];
                q[i][0][1] = s[1];
                q[i][1][0] = s[1];
                q[i][1][1] = 2.0 * s[2];
            }
            (t, [0.0; 2], Some(q))
        }
    }
}

/// The response of an intact RVE from its linear cache (module docs); writes `q = L g`.
pub fn linear_response(
    real: &Realization,
    lin: &LinearCache,
    rule: Option<&Breaking>,
    g: &[f64],
    q: &mut [f64],
) -> Option<RveResponse> {
    let m = real.order.m();
    let g = &g[..m];
    if let Some(rule) = rule {
        for (k, map) in lin.bond_maps.iter().enumerate() {
            let d: [f64; 3] =
                std::array::from_fn(|r| (0..m).map(|c| map[r * m + c] * g[c]).sum::<f64>());
            let l0 = real.model.bonds()[k].beam.length0();
            let def = BeamDeformation {
                length: l0 * (1.0 + d[0]),
                eps: d[0],
                theta_i: d[1],
                theta_j: d[2],
                chord_rotation: 0.0,
            };
            if rule.check(&def).broken {
                return None;
            }
        }
    }
    for (d, qd) in q.iter_mut().enumerate() {
        *qd = (0..m).map(|c| lin.l[(d, c)] * g[c]).sum();
    }
    if !real.loose_pairs.is_empty() && loose_contact(real, q) {
        return None;
    }
    let sigma: Vec<f64> = (0..m)
        .map(|i| (0..m).map(|j| lin.c[i * m + j] * g[j]).sum())
        .collect();
    let energy_density = 0.5 * sigma.iter().zip(g).map(|(s, x)| s * x).sum::<f64>();
    let (t, mm, qq) = measures(real.order, &sigma);
    Some(RveResponse {
        order: real.order,
        t,
        m: mm,
        q: qq,
        tangent: lin.c.clone(),
        sigma,
        energy_density,
        fluctuation_norm: real.fluctuation_norm(q, g),
        events: Vec::new(),
        broken_total: 0,
        contacts: 0,
        iterations: 0,
        fallback: false,
        regularized: false,
        linear: true,
    })
}

/// Collects the internal forces split by element kind.
struct Split<'a> {
    coh: &'a mut [f64],
    con: &'a mut [f64],
}

impl Sink for Split<'_> {
    fn element(
        &mut self,
        kind: ElementKind,
        dofs: &[usize; 6],
        r: &[f64; 6],
        _k: Option<&Matrix6<f64>>,
    ) {
        let out = if kind.is_cohesive() {
            &mut *self.coh
        } else {
            &mut *self.con
        };
        for a in 0..6 {
            out[dofs[a]] += r[a];
        }
    }
}

/// The response of an equilibrated configuration: reactions, stresses, condensed tangent —
/// the interfaces stepping from the committed `history` to `cfg.q` (their forces and the
/// algorithmic tangent of the step).
#[allow(clippy::too_many_arguments)]
pub fn full_response(
    real: &Realization,
    g: &[f64],
    cfg: &Configuration,
    history: &[IpState],
    rep: &EquilibriumReport,
    events: Vec<BreakEvent>,
    fallback: bool,
    ws: &mut Workspace,
) -> RveResponse {
    let model = &real.model;
    let n = model.n_dofs();
    let m = real.order.m();
    let mut coh = vec![0.0; n];
    let mut con = vec![0.0; n];
    let stats = model.assemble(
        &cfg.q,
        &cfg.broken,
        history,
        false,
        &mut Split {
            coh: &mut coh,
            con: &mut con,
        },
    );
    let mut sigma = vec![0.0; m];
    for (row, &d) in real.stress_dofs.iter().enumerate() {
        for (i, s) in sigma.iter_mut().enumerate() {
            *s += real.a_s[(row, i)] * (coh[d] + contact_row_scale(real, i) * con[d]);
        }
    }
    for s in &mut sigma {
        *s /= real.volume;
    }
    let (t, mm, q) = match (real.order, &real.rve) {
        // A periodic cell is not cut: T and M are the rows of Σ (`periodic` module doc).
        (Order::Micropolar, None) => measures(real.order, &sigma),
        (Order::Micropolar, Some(rve)) => {
            let (t, mm) =
                average::micropolar_stress(real, rve, &coh, &con, real.contact_factor != 1.0);
            (t, mm, None)
        }
        (Order::Gradient, _) => {
            let total: Vec<f64> = coh.iter().zip(&con).map(|(a, b)| a + b).collect();
            let (t, q) = average::gradient_stress(real, &total);
            (t, [0.0; 2], Some(q))
        }
    };
    let cond = condensation_in(real, &cfg.q, &cfg.broken, history, ws);
    RveResponse {
        order: real.order,
        sigma,
        t,
        m: mm,
        q,
        tangent: projected(real, &cond),
        energy_density: stats.energy / real.volume,
        fluctuation_norm: real.fluctuation_norm(&cfg.q, g),
        events,
        broken_total: cfg.n_broken(),
        contacts: stats.contacts,
        iterations: rep.iterations,
        fallback,
        regularized: rep.regularized || cond.regularized,
        linear: false,
    }
}
