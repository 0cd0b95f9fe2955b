//! Newton–Raphson with load stepping and step cut-back.
//!
//! A step to load factor λ_{n+1} starts from the tangent predictor (the converged state's
//! tangent applied to the load increment), sets the prescribed DOFs to λ_{n+1} ū_d and iterates
//! K_ff δu = −R_f with the consistent tangent until ‖R_f‖ ≤ tol_r · F (F the larger of the
//! external and internal force norms) and — for nonlinear materials — ‖δu‖ ≤ tol_u ‖Δu‖.
//! A re-equilibration ([`Solver::reequilibrate`]) cannot cut back: its iteration cap
//! `max_iterations` stretches to [`super::STEADY_EXTENSION`] times itself while the iteration
//! converges linearly at a rate that reaches the tolerance within that ([`steady_within`]; near
//! a limit point the tangent is nearly singular and Newton converges linearly). A load step
//! keeps the plain cap and is cut back: on the FE² event path a smaller increment is another
//! path, which measured better than iterating on (README, FE² section). An attempt that
//! converges within the cap is unchanged.
//! Divergence (no convergence within the iteration cap, a non-finite residual, a failed
//! factorization, or a material point that cannot be evaluated) rejects the attempt: the
//! history is left at the committed state and the increment is halved. After
//! `max_cutbacks` halvings the run fails with the step, the load factor and — for a
//! material failure — the Gauss point.

use super::{AttemptFailure, Solver, StepReport};
use crate::error::FemError;
use crate::material::Material;

/// How a load path ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathEnd {
    Completed,
    MaxSteps,
}

impl<M: Material> Solver<'_, M> {
    /// One Newton attempt at load factor `lam` from the converged state. One that runs out of
    /// iterations with residuals that repeat ([`residual_cycle`]) is tried once more with the
    /// material's path-following evaluation, if it has one ([`Material::set_path_following`]):
    /// for an FE² RVE the branch connected to its committed state, reached in smaller
    /// increments. So is one that meets a material point that cannot be evaluated, when the
    /// attempt cannot be cut back (`cut_back` false: a re-equilibration); a load step is cut
    /// back instead, which makes the point's increment smaller as well.
    pub(crate) fn attempt(
        &mut self,
        lam: f64,
        cut_back: bool,
    ) -> Result<(Vec<f64>, StepReport), AttemptFailure> {
        let s = self.preload;
        let first = self.attempt_to(lam, s);
        let why = match (&first, self.failed_cycle) {
            (Ok(_), _) => return first,
            (Err(_), Some(1)) => "whose residuals stalled".to_string(),
            (Err(_), Some(p)) => format!("whose residuals repeated with period {p}"),
            (Err(f), None) => match f.gp {
                Some(g) if !cut_back => format!(
                    "in which the material at element {} Gauss point {} could not be evaluated",
                    g.element_id, g.point
                ),
                _ => return first,
            },
        };
        if !self.material.set_path_following(true) {
            return first;
        }
        self.path_following_retries += 1;
        self.factor_valid = false;
        let second = self.attempt_to(lam, s);
        self.material.set_path_following(false);
        match second {
            Ok((u, mut rep)) => {
                self.path_following_successes += 1;
                rep.path_following = true;
                Ok((u, rep))
            }
            Err(mut f) => {
                f.what = format!(
                    "{} (retried with the material's path-following evaluation after a first \
                     attempt {why})",
                    f.what
                );
                Err(f)
            }
        }
    }

    /// One Newton attempt at load factor `lam` and constant-part factor `fixed` (the preload
    /// phase moves `fixed` from 0 to 1 at λ = 0) from the converged state. The attempt sets
    /// `self.preload = fixed` while it runs; the caller restores it on failure.
    pub(crate) fn attempt_to(
        &mut self,
        lam: f64,
        fixed: f64,
    ) -> Result<(Vec<f64>, StepReport), AttemptFailure> {
        let model = self.model;
        self.failed_iterate = None;
        self.failed_previous = None;
        self.failed_cycle = None;
        let mut u = self.u.clone();
        let mut uf = self.free_part(&u);
        let uf0 = uf.clone();
        let mut r = vec![0.0; model.n_free];
        // Tangent predictor from the converged state: K δ = Δλ q − R_n with
        // q = f_ref − K_fd ū_d, so a prescribed increment spreads through the body instead of
        // straining only the elements next to the prescribed DOFs in the first iterate. (The
        // preload has no predictor: its first iterate is the converged state with the new
        // constant values, and Newton spreads them.)
        let is_preload = fixed != self.preload;
        if !is_preload {
            let with_k = self.need_tangent();
            let u0 = self.u.clone();
            self.assemble_at(&u0, with_k)?;
            if with_k {
                self.factor_valid = false;
            }
            self.residual(self.lambda, &mut r);
            if let Err(f) = self.factorize() {
                self.failed_iterate = Some(u0);
                return Err(f);
            }
            let dl = lam - self.lambda;
            for (d, f) in model.free.iter().enumerate() {
                if let Some(i) = f {
                    r[*i] = dl * (model.f_ref[d] - self.asm.k_fd_ud[*i]) - r[*i];
                }
            }
            self.lin.solve_in_place(&mut r);
            if let Some(i) = r.iter().position(|x| !x.is_finite()) {
                self.failed_iterate = Some(self.u.clone());
                return Err(AttemptFailure {
                    what: format!(
                        "the tangent of the converged state is singular: the predictor's solve \
                         gave a non-finite increment (free DOF {i}); the material has lost its \
                         stiffness in some mode"
                    ),
                    gp: None,
                    hopeless: true,
                });
            }
            for i in 0..uf.len() {
                uf[i] += r[i];
            }
        }
        self.preload = fixed;
        model.expand_with(&uf, lam, fixed, &mut u);
        let control = if is_preload { "preload" } else { "newton" };
        let mut rep = StepReport::new(self.reports.len() + 1, lam, fixed, control);
        let mut last_inc = f64::INFINITY;
        // The iterate before the current one, for the failure report's linearization check.
        let mut prev: Option<Vec<f64>> = None;
        // A re-equilibration goes past the cap while it converges steadily (`steady_within`).
        let cap = self.options.max_iterations;
        let hard_cap = if self.steady_extension {
            super::STEADY_EXTENSION * cap
        } else {
            cap
        };
        for it in 0..=hard_cap {
            let with_k = self.need_tangent();
            self.assemble_at(&u, with_k)?;
            if with_k {
                self.factor_valid = false;
            }
            let (rn, scale) = self.residual(lam, &mut r);
            if !rn.is_finite() {
                return Err(AttemptFailure {
                    hopeless: false,
                    what: "non-finite residual".into(),
                    gp: None,
                });
            }
            let rel = rn / scale;
            rep.residuals.push(rel);
            if let Some(hook) = self.on_iteration {
                hook(super::Iteration {
                    step: rep.step,
                    load_factor: lam,
                    iteration: it,
                    residual: rel,
                });
            }
            let inc_ok = self.material.is_linear()
                || it == 0 && rn == 0.0
                || last_inc <= self.options.tol_increment;
            // A linear material's factorization is exact: once iterative refinement stops
            // reducing the residual it sits at the round-off floor of an ill-conditioned
            // system (e.g. a second-gradient layer with l ≫ h), accepted below 1e-6.
            let floor = self.material.is_linear()
                && it > 0
                && rel <= 1e-6
                && rep.residuals.len() >= 2
                && rel >= 0.5 * rep.residuals[rep.residuals.len() - 2];
            if (rel <= self.options.tol_residual
                && (inc_ok || rel <= 1e-3 * self.options.tol_residual))
                || floor
            {
                rep.iterations = it;
                return Ok((u, rep));
            }
            if it >= hard_cap {
                break;
            }
            if it >= cap {
                // On the way to the residual tolerance; once below it, on the way to either
                // acceptance: the increments' tolerance, or a residual a thousand times below.
                let left = hard_cap - it;
                let tol = self.options.tol_residual;
                let steady = if rel > tol {
                    steady_within(&rep.residuals, tol, left)
                } else {
                    steady_within(&rep.residuals, 1e-3 * tol, left)
                        || steady_within(&rep.increments, self.options.tol_increment, left)
                };
                if !steady {
                    break;
                }
            }
            if rel > 1e8 && it > 2 {
                self.failed_iterate = Some(u);
                return Err(AttemptFailure {
                    hopeless: false,
                    what: format!("residual diverged to {rel:.3e}"),
                    gp: None,
                });
            }
            if let Err(f) = self.factorize() {
                self.failed_iterate = Some(u);
                return Err(f);
            }
            for x in &mut r {
                *x = -*x;
            }
            self.lin.solve_in_place(&mut r);
            if let Some(i) = r.iter().position(|x| !x.is_finite()) {
                self.failed_iterate = Some(u);
                return Err(AttemptFailure {
                    what: format!(
                        "singular tangent: Newton iteration {it}'s solve gave a non-finite \
                         increment (free DOF {i})"
                    ),
                    gp: None,
                    hopeless: false,
                });
            }
            let mut dn = 0.0;
            let mut du = 0.0;
            for i in 0..uf.len() {
                uf[i] += r[i];
                dn += r[i] * r[i];
                du += (uf[i] - uf0[i]).powi(2);
            }
            last_inc = dn.sqrt() / du.sqrt().max(1e-300);
            rep.increments.push(last_inc);
            match &mut prev {
                Some(p) => p.copy_from_slice(&u),
                None => prev = Some(u.clone()),
            }
            model.expand_with(&uf, lam, fixed, &mut u);
        }
        self.failed_iterate = Some(u);
        self.failed_previous = prev;
        let period = residual_cycle(&rep.residuals);
        self.failed_cycle = period;
        let cycle = match period {
            Some(1) => "; they stall, as across a jump in the response".to_string(),
            Some(p) => format!("; they repeat with period {p}, as across a jump in the response"),
            None => String::new(),
        };
        Err(AttemptFailure {
            hopeless: false,
            what: format!(
                "no convergence in {} iterations (last relative residual {:.3e}; the last five: {}{})",
                rep.residuals.len() - 1,
                rep.residuals.last().copied().unwrap_or(f64::NAN),
                tail_of(&rep.residuals, 5),
                cycle
            ),
            gp: None,
        })
    }

    /// Re-solves the equilibrium at the converged load factor after the caller changed the
    /// committed material history (a staggered history update, e.g. bonds broken in the RVEs
    /// of an FE² run after a step converged), and commits the new state. Not counted as a load
    /// step. A failure leaves the state as it was.
    pub fn reequilibrate(&mut self) -> Result<StepReport, FemError> {
        self.factor_valid = false;
        let lam = self.lambda;
        self.steady_extension = true;
        let attempt = self.attempt(lam, false);
        self.steady_extension = false;
        match attempt {
            Ok((u, rep)) => {
                self.commit(u, lam);
                Ok(rep)
            }
            Err(f) => {
                let f = self.with_tangent_diagnosis(f);
                Err(FemError::Numerical {
                    what: format!("re-equilibration after a history update: {}", f.what),
                    location: f.location(),
                    when: format!("after load step {} at λ = {:.6e}", self.reports.len(), lam),
                })
            }
        }
    }

    /// Advances from the converged load factor to `lam_end` in `n_steps` equal increments,
    /// cutting a failing increment back by halves (and growing it again after success).
    /// `on_step` sees every converged step.
    pub fn solve_to(
        &mut self,
        lam_end: f64,
        n_steps: usize,
        mut on_step: impl FnMut(&Self, &StepReport),
    ) -> Result<PathEnd, FemError> {
        if self.preload_constant_parts(&mut on_step)? == PathEnd::MaxSteps {
            return Ok(PathEnd::MaxSteps);
        }
        let nominal = (lam_end - self.lambda) / n_steps.max(1) as f64;
        let mut dl = nominal;
        let mut cut = 0;
        let tol = 1e-12 * lam_end.abs().max(1.0);
        while (lam_end - self.lambda).abs() > tol {
            if self.reports.len() >= self.options.max_steps {
                return Ok(PathEnd::MaxSteps);
            }
            let remaining = lam_end - self.lambda;
            // A step that reaches the end (to the loop's tolerance) lands on it exactly, so
            // that the path ends at λ_end whatever the sequence of increments summed to.
            let lam = if dl.abs() >= remaining.abs() || (remaining - dl).abs() <= tol {
                lam_end
            } else {
                self.lambda + dl
            };
            match self.attempt(lam, true) {
                Ok((u, mut rep)) => {
                    rep.cutbacks = cut;
                    self.commit(u, lam);
                    on_step(self, &rep);
                    self.reports.push(rep);
                    if cut > 0 {
                        cut -= 1;
                        dl = (2.0 * dl).clamp(-nominal.abs(), nominal.abs());
                    }
                }
                Err(f) => {
                    self.factor_valid = false;
                    cut += 1;
                    if cut > self.options.max_cutbacks || f.hopeless {
                        let f = self.with_tangent_diagnosis(f);
                        return Err(f.into_error(
                            cut,
                            format!(
                                "load step {} from λ = {:.6e} towards λ = {:.6e}",
                                self.reports.len() + 1,
                                self.lambda,
                                lam
                            ),
                        ));
                    }
                    dl *= 0.5;
                }
            }
        }
        Ok(PathEnd::Completed)
    }

    /// The preload phase: applies the constant prescribed values and loads (those not scaled
    /// by λ) at the current λ in `options.preload_steps` equal increments of their factor,
    /// halving a failing increment. Does nothing once they are applied (or if there are none).
    /// Each converged increment is reported (`StepReport::preload` < 1 until the last).
    pub fn preload_constant_parts(
        &mut self,
        mut on_step: impl FnMut(&Self, &StepReport),
    ) -> Result<PathEnd, FemError> {
        let nominal = 1.0 / self.options.preload_steps.max(1) as f64;
        let mut ds = nominal;
        let mut cut = 0;
        while self.preload < 1.0 {
            if self.reports.len() >= self.options.max_steps {
                return Ok(PathEnd::MaxSteps);
            }
            let old = self.preload;
            let target = (old + ds).min(1.0);
            let lam = self.lambda;
            match self.attempt_to(lam, target) {
                Ok((u, mut rep)) => {
                    rep.cutbacks = cut;
                    self.commit(u, lam);
                    on_step(self, &rep);
                    self.reports.push(rep);
                    if cut > 0 {
                        cut -= 1;
                        ds = (2.0 * ds).min(nominal);
                    }
                }
                Err(f) => {
                    self.preload = old;
                    self.factor_valid = false;
                    cut += 1;
                    if cut > self.options.max_cutbacks || f.hopeless {
                        let f = self.with_tangent_diagnosis(f);
                        return Err(f.into_error(
                            cut,
                            format!(
                                "preload (constant conditions) from {:.4} towards {:.4} of their value, step {}",
                                old,
                                target,
                                self.reports.len() + 1
                            ),
                        ));
                    }
                    ds *= 0.5;
                }
            }
        }
        Ok(PathEnd::Completed)
    }
}

/// The last `k` of the residuals `r`, in order, for a failure message: how an iteration
/// stalled (a floor, a slow linear rate, oscillation) tells its cause.
pub(crate) fn tail_of(r: &[f64], k: usize) -> String {
    r[r.len().saturating_sub(k)..]
        .iter()
        .map(|v| format!("{v:.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The period (1 to 4) with which the last relative residuals repeat, if they do. Periods
/// two to four: the last `p` values each within 3 % of the one `p` before, and not all alike
/// (the largest at least 1.001 times the smallest). Otherwise period one: the last four
/// within 1 % of one another (a stall: Newton moves, the residual does not). Newton does that when its
/// iterates straddle a jump in the response, each step landing on the other branch's
/// equilibrium (period two, or one when both branches leave the same residual), or when
/// several points take turns (longer periods); a floor of round-off scatters, and a linear
/// rate falls.
pub(crate) fn residual_cycle(r: &[f64]) -> Option<usize> {
    let n = r.len();
    let positive = |t: &[f64]| t.iter().all(|x| x.is_finite() && *x > 0.0);
    let spread = |t: &[f64]| {
        let hi = t.iter().copied().fold(0.0f64, f64::max);
        let lo = t.iter().copied().fold(f64::INFINITY, f64::min);
        hi / lo
    };
    let cycle = (2..=4).find(|&p| {
        if n < 2 * p {
            return false;
        }
        let t = &r[n - 2 * p..];
        positive(t)
            && (p..2 * p).all(|k| (t[k] - t[k - p]).abs() <= 0.03 * t[k].max(t[k - p]))
            && spread(&t[p..]) >= 1.001
    });
    let stall = n >= 4 && positive(&r[n - 4..]) && spread(&r[n - 4..]) <= 1.01;
    cycle.or(stall.then_some(1))
}

/// Whether the relative residuals `r` (one per iteration) converge linearly at a rate that
/// reaches `tol` within `left` more iterations: each of the last three iterations reduced the
/// residual to at most 0.9 of the one before, and at the slowest of those three rates the
/// remaining reduction takes at most `left` iterations.
pub(crate) fn steady_within(r: &[f64], tol: f64, left: usize) -> bool {
    let n = r.len();
    if n < 4 {
        return false;
    }
    let rates = (n - 3..n).map(|k| r[k] / r[k - 1]);
    // Written so that a NaN rate refuses too (`f64::max` would drop it).
    if !rates.clone().all(|q| q > 0.0 && q <= 0.9) {
        return false;
    }
    let rate = rates.fold(0.0f64, f64::max);
    let needed = (tol / r[n - 1]).ln() / rate.ln();
    needed <= left as f64
}

#[cfg(test)]
mod tests {
    use super::{residual_cycle, steady_within, tail_of};

    fn geometric(r0: f64, rate: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| r0 * rate.powi(k as i32)).collect()
    }

    /// A steady linear rate is extended exactly when it reaches the tolerance in the budget:
    /// from 1.2e-4 at the rate 0.5, 1e-9 takes 16.9 more iterations.
    #[test]
    fn steady_within_predicts_from_the_slowest_of_the_last_three_rates() {
        let mut r = geometric(1.0, 0.5, 14);
        let last = *r.last().unwrap();
        let needed = (1e-9 / last).ln() / 0.5f64.ln();
        assert!((needed - (needed.round())).abs() > 1e-6);
        assert!(steady_within(&r, 1e-9, needed.ceil() as usize));
        assert!(!steady_within(&r, 1e-9, needed.floor() as usize));
        // Below the tolerance already: nothing more is needed.
        assert!(steady_within(&r, 1.0, 0));
        // One slow rate among the last three decides (0.95 > 0.9).
        r.push(last * 0.95);
        assert!(!steady_within(&r, 1e-9, 1000));
        // Too slow, growing, stalled, NaN, or too short a history: no extension.
        assert!(!steady_within(&geometric(1.0, 0.95, 10), 1e-9, 10_000));
        assert!(!steady_within(&geometric(1.0, 1.1, 10), 1e-9, 10_000));
        assert!(!steady_within(&[1e-6; 10], 1e-9, 10_000));
        assert!(!steady_within(&[1.0, 0.5, f64::NAN, 0.1], 1e-9, 10_000));
        assert!(!steady_within(&[1.0, 0.5, 0.25], 1e-9, 10_000));
    }

    /// Period two: 1.472e-2, 1.48e-2 alternating (the jump test in `failure_reports.rs`), and
    /// the stiff-contact FE² run's 2.58e-6, 2.63e-6; period four: the `"bending"` run's
    /// 8.02e-6, 3.77e-5, 3.57e-6, 3.63e-5; period one: a stall at 2.05e-4; not a linear rate,
    /// a short history, a NaN or scatter that does not come back.
    #[test]
    fn residual_cycles_are_repeats_and_not_floors_or_rates() {
        let two = [1.0, 1.472e-2, 1.48e-2, 1.472e-2, 1.48e-2, 1.472e-2, 1.48e-2];
        assert_eq!(residual_cycle(&two), Some(2));
        let two = [2.58e-6, 2.63e-6, 2.58e-6, 2.63e-6, 2.58e-6, 2.63e-6];
        assert_eq!(residual_cycle(&two), Some(2));
        let four = [
            1.0, 8.02e-6, 3.77e-5, 3.57e-6, 3.63e-5, 8.02e-6, 3.77e-5, 3.57e-6, 3.63e-5,
        ];
        assert_eq!(residual_cycle(&four), Some(4));
        // A stall (period one): Newton moves, the residual does not.
        assert_eq!(
            residual_cycle(&[1.0, 2.051e-4, 2.049e-4, 2.052e-4, 2.05e-4]),
            Some(1)
        );
        assert_eq!(residual_cycle(&[1e-6; 8]), Some(1));
        assert_eq!(residual_cycle(&geometric(1.0, 0.5, 8)), None);
        assert_eq!(residual_cycle(&[1.0, 0.5, 1.0]), None);
        assert_eq!(residual_cycle(&[1.0, 0.5, 1.0, f64::NAN, 1.0, 0.5]), None);
        let scatter = [
            1.0e-12, 1.3e-12, 0.9e-12, 1.2e-12, 1.05e-12, 1.25e-12, 0.8e-12, 1.1e-12,
        ];
        assert_eq!(residual_cycle(&scatter), None);
    }

    #[test]
    fn tail_of_lists_the_last_residuals_in_order() {
        assert_eq!(tail_of(&[1.0, 0.5, 0.25], 2), "5.00e-1, 2.50e-1");
        assert_eq!(tail_of(&[1.0], 5), "1.00e0");
        assert_eq!(tail_of(&[], 5), "");
    }
}
