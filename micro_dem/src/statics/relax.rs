//! Dynamic relaxation: the equilibrium of the same force model as [`super::newton`], reached
//! by a damped explicit dynamics with fictitious masses — the robust reference solver.
//!
//! Leapfrog with unit time step, `v_{n+½} = ((2 − c) v_{n−½} − 2 M⁻¹ r_n)/(2 + c)`,
//! `q_{n+1} = q_n + v_{n+½}` (Underwood 1983). The masses make the unit step stable by
//! Gershgorin's bound: `m_d = ` [`MASS_FACTOR`] `· Σ_j |K_dj|` gives
//! `λ_max(M⁻¹K) ≤ 1/MASS_FACTOR < 4`; they are refreshed whenever the set of contacts in
//! action changes. The damping follows the lowest mode by the Rayleigh quotient of the last
//! step, `ω² ≈ (Δqᵀ Δr)/(Δqᵀ M Δq)`, `c = 2ω` (critical damping of that mode), and kinetic
//! damping resets the velocities whenever the kinetic energy passes a peak (Cundall), which
//! also stops the undamped drift of a zero-stiffness mode (a mechanism, where `ω → 0`). Converged when
//! the unbalanced force is below `tol` times the mean element force (the measure of
//! [`super::newton`]).
//!
//! Stalled when the residual has not fallen to half of its value at the last such halving
//! for [`RelaxOptions::stall_steps`] steps (default 16 384). A healthy relaxation halves it
//! every 10–70 steps (beam and granular RVE_7 to RVE_19 reach 1e-9 in 180–990 steps). A
//! frictionless granular RVE stretched sideways at zero confinement rearranges: its residual
//! sits on a plateau while particles are squeezed into the opening gaps, for a few thousand
//! steps when a new contact network forms (one such RVE_7 converged after 23 145 steps, with
//! plateaus longer than 4 096), for ever when none does (a mechanism: no progress in 16 384
//! steps at a residual 24 times its best). Relaxing on to `max_steps` (2·10⁶) cost minutes per
//! RVE there, and an FE² step evaluates hundreds.
//!
//! Linear constraints `C q = b` are kept exactly: the start is projected onto them
//! (M-weighted), and the dynamics carries the constraint forces `Cᵀλ`,
//! `λ = (C M⁻¹ Cᵀ)⁻¹ C M⁻¹ r`, so that `C v = 0` at every step.

use super::model::{ElementKind, Sink, StaticModel};
use super::newton::{
    Constraint, EquilibriumReport, Gram, Prescribed, StaticsError, Workspace, internal_forces,
    relative, residual_norms,
};
use crate::bond::interface::IpState;
use nalgebra::Matrix6;
use nalgebra::{DMatrix, DVector};

/// `m_d = MASS_FACTOR · Σ_j |K_dj|` (module docs).
pub const MASS_FACTOR: f64 = 0.3;

/// Dynamic-relaxation controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxOptions {
    /// Converged when `max |r_f| ≤ tol · F̄`.
    pub tol: f64,
    pub max_steps: usize,
    /// Stalled (an error) when the residual has not halved for this many steps (module docs).
    pub stall_steps: usize,
}

impl Default for RelaxOptions {
    fn default() -> Self {
        RelaxOptions {
            tol: 1e-9,
            max_steps: 2_000_000,
            stall_steps: 16_384,
        }
    }
}

struct RowSums<'a> {
    m: &'a mut [f64],
    model: &'a StaticModel,
}

impl Sink for RowSums<'_> {
    fn element(
        &mut self,
        kind: ElementKind,
        dofs: &[usize; 6],
        _r: &[f64; 6],
        k: Option<&Matrix6<f64>>,
    ) {
        // An interface may unload elastically from a softening state during the relaxation:
        // its masses follow the elastic stiffness, the largest it can show.
        let k = match kind {
            ElementKind::Interface(i) => Some(self.model.interfaces()[i].k0()),
            _ => k,
        };
        if let Some(k) = k {
            for a in 0..6 {
                let s: f64 = (0..6).map(|c| k[(a, c)].abs()).sum();
                self.m[dofs[a]] += s;
            }
        }
    }
}

fn masses(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    m: &mut [f64],
) {
    m.fill(0.0);
    model.assemble(q, broken, history, true, &mut RowSums { m, model });
    let mmax = pres.free().iter().fold(0.0f64, |a, &d| a.max(m[d]));
    for &d in pres.free() {
        // A DOF without stiffness (a particle that lost all its interactions) carries no
        // force; any positive mass keeps it at rest.
        m[d] = MASS_FACTOR * m[d].max(1e-12 * mmax).max(f64::MIN_POSITIVE);
    }
}

/// `C M⁻¹ Cᵀ` over the free DOFs, factorized.
fn mass_gram(
    cons: Option<&Constraint<'_>>,
    pres: &Prescribed,
    m: &[f64],
) -> Option<nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>> {
    cons.map(|c| {
        let k = c.rows();
        DMatrix::from_fn(k, k, |i, j| {
            pres.free()
                .iter()
                .map(|&d| c.c[(i, d)] * c.c[(j, d)] / m[d])
                .sum::<f64>()
        })
        .lu()
    })
}

/// The effective force `f = −r + Cᵀλ` with `λ = (C M⁻¹ Cᵀ)⁻¹ C M⁻¹ r` (free DOFs) into `f`.
fn effective_force(
    cons: Option<&Constraint<'_>>,
    mg: &Option<nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    pres: &Prescribed,
    m: &[f64],
    r: &[f64],
    f: &mut [f64],
) {
    for &d in pres.free() {
        f[d] = -r[d];
    }
    if let (Some(c), Some(lu)) = (cons, mg) {
        let k = c.rows();
        let rhs = DVector::from_fn(k, |i, _| {
            pres.free()
                .iter()
                .map(|&d| c.c[(i, d)] * r[d] / m[d])
                .sum::<f64>()
        });
        let l = lu.solve(&rhs).unwrap_or_else(|| DVector::zeros(k));
        for &d in pres.free() {
            for i in 0..k {
                f[d] += c.c[(i, d)] * l[i];
            }
        }
    }
}

/// Relaxes the free DOFs of `q` to equilibrium under the constraints `cons` (module docs). On
/// return `ws.forces()` holds the internal forces (the reactions at the prescribed and
/// constrained DOFs) and `ws.multipliers()` the constraint loads.
#[allow(clippy::too_many_arguments)]
pub fn relax(
    model: &StaticModel,
    q: &mut [f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    cons: Option<&Constraint<'_>>,
    opts: &RelaxOptions,
    ws: &mut Workspace,
) -> Result<EquilibriumReport, StaticsError> {
    let ls = model.length_scale();
    masses(model, q, broken, history, pres, &mut ws.mass);
    let gram = Gram::new(cons, pres);
    let mut mg = mass_gram(cons, pres, &ws.mass);
    // Start on the constraints: q += M⁻¹ Cᵀ (C M⁻¹ Cᵀ)⁻¹ (b − C q).
    if let (Some(c), Some(lu)) = (cons, &mg) {
        let k = c.rows();
        let res = DVector::from_fn(k, |i, _| {
            c.rhs[i] - (0..q.len()).map(|d| c.c[(i, d)] * q[d]).sum::<f64>()
        });
        if let Some(mu) = lu.solve(&res) {
            for &d in pres.free() {
                let s: f64 = (0..k).map(|i| c.c[(i, d)] * mu[i]).sum();
                q[d] += s / ws.mass[d];
            }
        }
    }
    ws.vel.fill(0.0);
    let mut rep = EquilibriumReport::default();
    let mut f = vec![0.0; q.len()];
    let mut f_old = vec![0.0; q.len()];
    let mut stats = internal_forces(model, q, broken, history, pres, &mut ws.r);
    let mut contacts = stats.contacts;
    let mut c: f64 = 0.0;
    let mut ke_old = 0.0;
    effective_force(cons, &mg, pres, &ws.mass, &ws.r, &mut f);
    // The residual at the last halving, the step it was reached, and the best one seen.
    let (mut mark, mut mark_step, mut best) = (f64::INFINITY, 0usize, f64::INFINITY);
    for step in 0..=opts.max_steps {
        ws.r_old.copy_from_slice(&ws.r);
        gram.project(cons, pres, &mut ws.r_old, &mut ws.lambda);
        let (mx, _) = residual_norms(&ws.r_old, pres, ls);
        if !mx.is_finite() {
            return Err(super::newton::non_finite_force(&ws.r, pres));
        }
        let rel = relative(mx, &stats);
        if step % 64 == 0 || rel <= opts.tol {
            rep.residuals.push(rel);
        }
        rep.iterations = step;
        rep.stats = stats;
        if rel <= opts.tol || pres.free().is_empty() {
            return Ok(rep);
        }
        best = best.min(rel);
        if rel <= 0.5 * mark {
            (mark, mark_step) = (rel, step);
        } else if step - mark_step >= opts.stall_steps {
            rep.residuals.push(rel);
            return Err(StaticsError::Stalled {
                iterations: step,
                residual: rel,
                best,
                window: opts.stall_steps,
            });
        }
        if step == opts.max_steps {
            break;
        }
        let (a1, a2) = ((2.0 - c) / (2.0 + c), 2.0 / (2.0 + c));
        let mut ke = 0.0;
        for &d in pres.free() {
            ws.vel[d] = a1 * ws.vel[d] + a2 * f[d] / ws.mass[d];
            ke += ws.mass[d] * ws.vel[d] * ws.vel[d];
        }
        if ke < ke_old {
            // Kinetic damping: past the peak of the kinetic energy, start from rest.
            for &d in pres.free() {
                ws.vel[d] = a2 * f[d] / ws.mass[d];
            }
            ke = 0.0;
        }
        ke_old = ke;
        for &d in pres.free() {
            q[d] += ws.vel[d];
        }
        f_old.copy_from_slice(&f);
        stats = internal_forces(model, q, broken, history, pres, &mut ws.r);
        if stats.contacts != contacts {
            contacts = stats.contacts;
            masses(model, q, broken, history, pres, &mut ws.mass);
            mg = mass_gram(cons, pres, &ws.mass);
        }
        effective_force(cons, &mg, pres, &ws.mass, &ws.r, &mut f);
        // Rayleigh quotient of the step Δq = v: Δf ≈ −K v.
        let (mut num, mut den) = (0.0, 0.0);
        for &d in pres.free() {
            let v = ws.vel[d];
            num -= v * (f[d] - f_old[d]);
            den += v * v * ws.mass[d];
        }
        if den > 0.0 && num > 0.0 {
            c = (2.0 * (num / den).sqrt()).min(1.9);
        }
    }
    Err(StaticsError::NotConverged {
        iterations: opts.max_steps,
        residual: rep.residuals.last().copied().unwrap_or(f64::NAN),
    })
}
