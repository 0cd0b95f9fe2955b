//! Constrained least squares: the fitting machinery of every calibration method.
//!
//! * [`constrained_lsq`] — linear least squares `min ½‖W(Aθ − b)‖²` under linear inequalities
//!   `Gθ ≤ g` (μ_c ≥ 0, D ≥ 0, λ + μ > 0). The unconstrained minimizer (Cholesky of the normal
//!   matrix, QR-free because the problems are tiny and well scaled) is tried first: for a convex
//!   QP a feasible unconstrained minimizer *is* the constrained one. Otherwise clarabel solves
//!   the QP; its active set (constraints with vanishing slack) is then polished by an exact KKT
//!   solve, so that the result is accurate to round-off and not only to the interior-point
//!   tolerance.
//! * [`levenberg_marquardt`] — nonlinear least squares `min ½‖r(θ)‖²` under the same kind of
//!   constraints: each step solves the linearized subproblem
//!   `min ½‖Jδ + r‖² + ½ν‖Dδ‖²` s.t. `G(θ + δ) ≤ g` (D² = diag JᵀJ, Marquardt's scaling) with
//!   [`constrained_lsq`] (so clarabel whenever the step would leave the feasible set); ν is
//!   decreased after a successful step and increased after a failed one.
//! * [`Fit`] — the estimate with its linearized covariance `Σ = s² (JᵀJ)⁻¹`,
//!   `s² = ‖r‖²/(m − n)` (the residuals are scaled so that their variance is unknown but equal),
//!   intervals `θ ± t_{0.975, m−n} √Σ_ii` (Student's t, [`student_t_quantile`]) and the delta
//!   method for derived quantities ([`Fit::derived`]).
//!
//! Parameters are scaled internally by the caller's typical magnitudes so that clarabel and
//! the Cholesky factorization see an O(1) problem.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};

/// Why a fit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{0}")]
    Input(String),
    #[error("the constrained least-squares problem could not be solved: {0}")]
    Solver(String),
    #[error("the fit did not converge in {0} iterations")]
    NotConverged(usize),
}

/// Linear inequality constraints `a·θ ≤ b`, one row each.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Constraints {
    pub rows: Vec<(Vec<f64>, f64)>,
}

impl Constraints {
    pub fn new() -> Self {
        Self::default()
    }
    /// `θ_i ≥ lo`.
    pub fn lower(mut self, n: usize, i: usize, lo: f64) -> Self {
        let mut a = vec![0.0; n];
        a[i] = -1.0;
        self.rows.push((a, -lo));
        self
    }
    /// `a·θ ≤ b`.
    pub fn row(mut self, a: Vec<f64>, b: f64) -> Self {
        self.rows.push((a, b));
        self
    }
    /// Largest violation `max(a·θ − b, 0)`.
    pub fn violation(&self, theta: &[f64]) -> f64 {
        self.rows
            .iter()
            .map(|(a, b)| dot(a, theta) - b)
            .fold(0.0, f64::max)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves the convex QP `min ½ xᵀPx + qᵀx` s.t. `Gx ≤ g` (P symmetric positive definite).
/// Returns the minimizer and which constraints are active.
fn qp(
    p: &DMatrix<f64>,
    q: &DVector<f64>,
    c: &Constraints,
) -> Result<(DVector<f64>, Vec<bool>), FitError> {
    let n = q.len();
    let chol = p
        .clone()
        .cholesky()
        .ok_or_else(|| FitError::Solver("the normal matrix is not positive definite (parameters not identifiable from these data)".into()))?;
    let x0 = chol.solve(&(-q));
    let tol = |b: f64, a: &[f64]| 1e-12 * (1.0 + b.abs() + a.iter().map(|v| v.abs()).sum::<f64>());
    if c.rows
        .iter()
        .all(|(a, b)| dot(a, x0.as_slice()) <= b + tol(*b, a))
    {
        return Ok((x0, vec![false; c.rows.len()]));
    }
    // clarabel: min ½xᵀPx + qᵀx s.t. Gx + s = g, s ≥ 0. P is passed as its upper triangle.
    let mut pd = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in i..n {
            pd[i][j] = 0.5 * (p[(i, j)] + p[(j, i)]);
        }
    }
    let pm = CscMatrix::from(&pd);
    let gm: Vec<Vec<f64>> = c.rows.iter().map(|r| r.0.clone()).collect();
    let am = CscMatrix::from(&gm);
    let g: Vec<f64> = c.rows.iter().map(|r| r.1).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .max_iter(400)
        .build()
        .map_err(|e| FitError::Solver(format!("{e:?}")))?;
    let cones = [NonnegativeConeT(c.rows.len())];
    let mut solver = DefaultSolver::new(&pm, q.as_slice(), &am, &g, &cones, settings)
        .map_err(|e| FitError::Solver(format!("{e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => return Err(FitError::Solver(format!("clarabel status {s:?}"))),
    }
    let x = DVector::from_column_slice(&solver.solution.x);
    // Active set: slack small against the constraint's scale, or a clearly positive multiplier.
    let zmax = solver.solution.z.iter().cloned().fold(0.0, f64::max);
    let active: Vec<bool> = c
        .rows
        .iter()
        .zip(solver.solution.s.iter().zip(&solver.solution.z))
        .map(|((a, b), (s, z))| {
            *s <= 1e-7 * (1.0 + b.abs() + a.iter().map(|v| v.abs()).sum::<f64>())
                || *z > 1e-6 * zmax.max(1e-300)
        })
        .collect();
    // Polish: equality-constrained QP on the active set, by the KKT system.
    let na = active.iter().filter(|a| **a).count();
    if na == 0 {
        return Ok((x, active));
    }
    let mut k = DMatrix::zeros(n + na, n + na);
    let mut rhs = DVector::zeros(n + na);
    k.view_mut((0, 0), (n, n)).copy_from(p);
    for i in 0..n {
        rhs[i] = -q[i];
    }
    for (r, (row, _)) in c.rows.iter().zip(&active).filter(|(_, a)| **a).enumerate() {
        for j in 0..n {
            k[(n + r, j)] = row.0[j];
            k[(j, n + r)] = row.0[j];
        }
        rhs[n + r] = row.1;
    }
    if let Some(sol) = k.lu().solve(&rhs) {
        let xp = sol.rows(0, n).into_owned();
        // KKT: P x + q + Gᵀ y = 0 with y ≥ 0 on the active rows.
        let mult_ok = (0..na).all(|i| sol[n + i] >= -1e-9 * (1.0 + sol.amax()));
        if xp.iter().all(|v| v.is_finite())
            && c.violation(xp.as_slice()) <= 1e-9 * (1.0 + xp.amax())
            && mult_ok
        {
            return Ok((xp, active));
        }
    }
    Ok((x, active))
}

/// `min ½‖Aθ − b‖²` s.t. `c` (module docs). Rows may be pre-weighted by the caller.
pub fn constrained_lsq(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    c: &Constraints,
) -> Result<(DVector<f64>, Vec<bool>), FitError> {
    if a.nrows() != b.len() || a.ncols() == 0 {
        return Err(FitError::Input(format!(
            "{} rows of A for {} data, {} parameters",
            a.nrows(),
            b.len(),
            a.ncols()
        )));
    }
    let p = a.transpose() * a;
    let q = -(a.transpose() * b);
    qp(&p, &q, c)
}

/// A nonlinear least-squares model: `m` residuals of `n` parameters.
pub trait Residuals {
    fn n_params(&self) -> usize;
    fn n_residuals(&self) -> usize;
    /// Writes `r(θ)` into `r` (length `n_residuals`).
    fn residuals(&self, theta: &[f64], r: &mut [f64]);
    /// Typical magnitude of each parameter (finite-difference steps and scaling).
    fn scale(&self) -> Vec<f64>;
    /// `J = ∂r/∂θ` by central differences with steps `1e-6 · max(|θ_i|, scale_i)` (truncation
    /// error ~1e-12 relative, far below any data noise).
    fn jacobian(&self, theta: &[f64]) -> DMatrix<f64> {
        let (m, n) = (self.n_residuals(), self.n_params());
        let s = self.scale();
        let mut j = DMatrix::zeros(m, n);
        let mut rp = vec![0.0; m];
        let mut rm = vec![0.0; m];
        let mut t = theta.to_vec();
        for k in 0..n {
            let h = 1e-6 * theta[k].abs().max(s[k]);
            t[k] = theta[k] + h;
            self.residuals(&t, &mut rp);
            t[k] = theta[k] - h;
            self.residuals(&t, &mut rm);
            t[k] = theta[k];
            for i in 0..m {
                j[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        j
    }
}

/// A least-squares estimate with its linearized uncertainty (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub theta: Vec<f64>,
    /// Covariance `s² (JᵀJ)⁻¹`; `None` when JᵀJ is singular (a parameter not identified).
    pub covariance: Option<DMatrix<f64>>,
    /// Residual sum of squares.
    pub rss: f64,
    /// Degrees of freedom `m − n`.
    pub dof: usize,
    /// Which constraints are active at the solution.
    pub active: Vec<bool>,
    pub iterations: usize,
    /// Residuals at the solution.
    pub residuals: Vec<f64>,
}

/// A value with its two-sided 95 % interval (`None` bounds: not identified).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub value: f64,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
}

impl Interval {
    pub fn exact(value: f64) -> Self {
        Interval {
            value,
            lo: Some(value),
            hi: Some(value),
        }
    }
    /// Whether `x` lies in the interval (false when it is not identified).
    pub fn covers(&self, x: f64) -> bool {
        matches!((self.lo, self.hi), (Some(l), Some(h)) if l <= x && x <= h)
    }
    /// Half-width relative to the value (None when not identified).
    pub fn rel_half_width(&self) -> Option<f64> {
        match (self.lo, self.hi) {
            (Some(l), Some(h)) if self.value != 0.0 => Some(0.5 * (h - l) / self.value.abs()),
            _ => None,
        }
    }
}

impl Fit {
    /// Builds the fit at `theta` from the Jacobian (of the *weighted* residuals) there.
    pub fn at(
        theta: Vec<f64>,
        j: &DMatrix<f64>,
        r: Vec<f64>,
        active: Vec<bool>,
        iterations: usize,
    ) -> Self {
        let (m, n) = (j.nrows(), j.ncols());
        let rss: f64 = r.iter().map(|x| x * x).sum();
        let dof = m.saturating_sub(n);
        let covariance = if dof == 0 {
            None
        } else {
            let s2 = rss / dof as f64;
            let jtj = j.transpose() * j;
            // Scale to unit diagonal before inverting (the columns have different units).
            let d: Vec<f64> = (0..n).map(|i| jtj[(i, i)].sqrt()).collect();
            if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                None
            } else {
                let sc = DMatrix::from_fn(n, n, |a, b| jtj[(a, b)] / (d[a] * d[b]));
                let svd = sc.clone().svd(true, true);
                let smax = svd.singular_values.max();
                if svd.singular_values.min() <= 1e-13 * smax {
                    None
                } else {
                    sc.try_inverse()
                        .map(|inv| DMatrix::from_fn(n, n, |a, b| s2 * inv[(a, b)] / (d[a] * d[b])))
                }
            }
        };
        Fit {
            theta,
            covariance,
            rss,
            dof,
            active,
            iterations,
            residuals: r,
        }
    }

    /// Standard deviation of parameter `i`.
    pub fn sd(&self, i: usize) -> Option<f64> {
        self.covariance.as_ref().map(|c| c[(i, i)].max(0.0).sqrt())
    }

    /// The 95 % interval of parameter `i`, truncated at `lower` (a bound of the constraints).
    pub fn interval(&self, i: usize, lower: Option<f64>) -> Interval {
        self.derived_bounded(|t| t[i], lower)
    }

    /// Delta-method 95 % interval of `g(θ)`: `g ± t √(∇gᵀ Σ ∇g)`, ∇g by central differences.
    pub fn derived(&self, g: impl Fn(&[f64]) -> f64) -> Interval {
        self.derived_bounded(g, None)
    }

    /// As [`Fit::derived`], the lower end clipped at `lower`.
    pub fn derived_bounded(&self, g: impl Fn(&[f64]) -> f64, lower: Option<f64>) -> Interval {
        delta_interval(&self.theta, self.covariance.as_ref(), self.dof, g, lower)
    }
}

/// Delta-method 95 % interval of `g(θ)` for an estimate θ with covariance `cov` and `dof`
/// degrees of freedom: `g ± t_{0.975,dof} √(∇gᵀ Σ ∇g)`, ∇g by central differences; the lower
/// end clipped at `lower`. A non-finite value or no covariance gives an interval without
/// bounds (not identified).
pub fn delta_interval(
    theta: &[f64],
    cov: Option<&DMatrix<f64>>,
    dof: usize,
    g: impl Fn(&[f64]) -> f64,
    lower: Option<f64>,
) -> Interval {
    let value = g(theta);
    let none = Interval {
        value,
        lo: None,
        hi: None,
    };
    let Some(cov) = cov else {
        return none;
    };
    if dof == 0 || !value.is_finite() {
        return none;
    }
    let n = theta.len();
    let mut grad = vec![0.0; n];
    let mut t = theta.to_vec();
    for k in 0..n {
        let sd = cov[(k, k)].max(0.0).sqrt();
        let h = 1e-6 * theta[k].abs().max(sd);
        if h == 0.0 {
            continue;
        }
        t[k] = theta[k] + h;
        let gp = g(&t);
        t[k] = theta[k] - h;
        let gm = g(&t);
        t[k] = theta[k];
        grad[k] = (gp - gm) / (2.0 * h);
    }
    let mut var = 0.0;
    for a in 0..n {
        for b in 0..n {
            if grad[a] != 0.0 && grad[b] != 0.0 {
                var += grad[a] * cov[(a, b)] * grad[b];
            }
        }
    }
    let half = student_t_quantile(0.975, dof as f64) * var.max(0.0).sqrt();
    if !half.is_finite() {
        return none;
    }
    let lo = value - half;
    Interval {
        value,
        lo: Some(lower.map_or(lo, |l| lo.max(l))),
        hi: Some(value + half),
    }
}

/// Options of [`levenberg_marquardt`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    pub max_iterations: usize,
    /// Converged when the relative decrease of the cost and the scaled step are below this.
    pub tol: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 200,
            tol: 1e-14,
        }
    }
}

/// Constrained Levenberg–Marquardt from `theta0` (module docs); `theta0` must be feasible.
pub fn levenberg_marquardt(
    model: &dyn Residuals,
    theta0: &[f64],
    c: &Constraints,
    opts: &LmOptions,
) -> Result<Fit, FitError> {
    let (m, n) = (model.n_residuals(), model.n_params());
    if theta0.len() != n {
        return Err(FitError::Input(format!(
            "{} start values for {n} parameters",
            theta0.len()
        )));
    }
    if m < n {
        return Err(FitError::Input(format!("{m} data for {n} parameters")));
    }
    if c.violation(theta0) > 1e-12 * (1.0 + theta0.iter().map(|x| x.abs()).sum::<f64>()) {
        return Err(FitError::Input(
            "the start point violates the constraints".into(),
        ));
    }
    // Work in scaled parameters p = θ / s.
    let s = model.scale();
    let cs = Constraints {
        rows: c
            .rows
            .iter()
            .map(|(a, b)| (a.iter().zip(&s).map(|(x, y)| x * y).collect(), *b))
            .collect(),
    };
    let cost = |t: &[f64], r: &mut Vec<f64>| {
        model.residuals(t, r);
        0.5 * r.iter().map(|x| x * x).sum::<f64>()
    };
    let mut theta = theta0.to_vec();
    let mut r = vec![0.0; m];
    let mut f = cost(&theta, &mut r);
    if !f.is_finite() {
        return Err(FitError::Input(
            "the residuals are not finite at the start point".into(),
        ));
    }
    let mut nu = 1e-3;
    let mut active = vec![false; c.rows.len()];
    let mut rt = vec![0.0; m];
    for it in 0..opts.max_iterations {
        let j = model.jacobian(&theta);
        let js = DMatrix::from_fn(m, n, |a, b| j[(a, b)] * s[b]);
        let jtj = js.transpose() * &js;
        let g = js.transpose() * DVector::from_column_slice(&r);
        let p: Vec<f64> = theta.iter().zip(&s).map(|(t, s)| t / s).collect();
        // Constraints on the step: G(p + δ) ≤ g ⇔ Gδ ≤ g − Gp.
        let step_c = Constraints {
            rows: cs
                .rows
                .iter()
                .map(|(a, b)| (a.clone(), b - dot(a, &p)))
                .collect(),
        };
        let mut accepted = false;
        for _ in 0..40 {
            let mut pm = jtj.clone();
            for i in 0..n {
                pm[(i, i)] += nu * jtj[(i, i)].max(1e-12);
            }
            let (delta, act) = qp(&pm, &g, &step_c)?;
            let cand: Vec<f64> = (0..n).map(|i| (p[i] + delta[i]) * s[i]).collect();
            let fc = cost(&cand, &mut rt);
            if fc.is_finite() && fc <= f {
                let dec = (f - fc) / f.max(1e-300);
                let step = delta.norm() / (1.0 + DVector::from_column_slice(&p).norm());
                theta = cand;
                std::mem::swap(&mut r, &mut rt);
                f = fc;
                active = act;
                nu = (nu / 3.0).max(1e-12);
                accepted = true;
                if (dec <= opts.tol && step <= 1e-9) || f == 0.0 || step <= opts.tol {
                    let j = model.jacobian(&theta);
                    return Ok(Fit::at(theta, &j, r, active, it + 1));
                }
                break;
            }
            nu *= 4.0;
        }
        if !accepted {
            // No decrease for any damping: θ is a (constrained) stationary point to round-off.
            let j = model.jacobian(&theta);
            return Ok(Fit::at(theta, &j, r, active, it + 1));
        }
    }
    Err(FitError::NotConverged(opts.max_iterations))
}

/// ln Γ(x), x > 0 (Lanczos, g = 7, 9 terms; relative error ~1e-15).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularized incomplete beta function I_x(a, b) (continued fraction, modified Lentz).
fn inc_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - inc_beta(1.0 - x, b, a);
    }
    let tiny = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..400 {
        let m = m as f64;
        for k in 0..2 {
            let num = if k == 0 {
                m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m))
            } else {
                -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0))
            };
            d = 1.0 + num * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + num / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            h *= d * c;
            if k == 1 && (d * c - 1.0).abs() < 1e-16 {
                return front * h / a;
            }
        }
    }
    front * h / a
}

/// CDF of Student's t with `nu` degrees of freedom.
pub fn student_t_cdf(t: f64, nu: f64) -> f64 {
    let tail = 0.5 * inc_beta(nu / (nu + t * t), 0.5 * nu, 0.5);
    if t >= 0.0 { 1.0 - tail } else { tail }
}

/// Quantile of Student's t by bisection on the CDF; ν is capped at 1e7 (then within 2.5e-7 of
/// the normal quantile).
pub fn student_t_quantile(p: f64, nu: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) || nu.is_nan() || nu <= 0.0 {
        return f64::NAN;
    }
    let nu = nu.min(1e7);
    if p < 0.5 {
        return -student_t_quantile(1.0 - p, nu);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while student_t_cdf(hi, nu) < p {
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if student_t_cdf(mid, nu) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Percentile interval of a bootstrap sample (95 %, the 2.5 % and 97.5 % order statistics by
/// linear interpolation).
pub fn percentile_interval(value: f64, sample: &mut Vec<f64>) -> Interval {
    sample.retain(|x| x.is_finite());
    if sample.len() < 2 {
        return Interval {
            value,
            lo: None,
            hi: None,
        };
    }
    sample.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| {
        let x = p * (sample.len() - 1) as f64;
        let i = x.floor() as usize;
        let f = x - i as f64;
        if i + 1 < sample.len() {
            sample[i] * (1.0 - f) + sample[i + 1] * f
        } else {
            sample[i]
        }
    };
    Interval {
        value,
        lo: Some(q(0.025).min(value)),
        hi: Some(q(0.975).max(value)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        for (nu, q) in [
            (1.0, 12.706204736),
            (2.0, 4.302652730),
            (5.0, 2.570581836),
            (10.0, 2.228138852),
            (30.0, 2.042272456),
            // ν is capped at 1e7: t(0.975, 1e7) − z = (z³ + z)/(4ν) ≈ 2.4e-7.
            (1e9, 1.959963985 + 2.4e-7),
        ] {
            let t = student_t_quantile(0.975, nu);
            assert!((t - q).abs() < 1e-8 * q, "t(0.975, {nu}) = {t} vs {q}");
        }
    }

    #[test]
    fn lsq_respects_bounds_and_polishes() {
        // min (x−1)² + (y+2)² s.t. y ≥ 0 → (1, 0) exactly.
        let a = DMatrix::identity(2, 2);
        let b = DVector::from_vec(vec![1.0, -2.0]);
        let c = Constraints::new().lower(2, 1, 0.0);
        let (x, act) = constrained_lsq(&a, &b, &c).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-14 && x[1].abs() < 1e-14, "{x}");
        assert_eq!(act, vec![true]);
        // Inactive: the unconstrained minimizer.
        let b = DVector::from_vec(vec![1.0, 2.0]);
        let (x, act) = constrained_lsq(&a, &b, &c).unwrap();
        assert_eq!((x[0], x[1]), (1.0, 2.0));
        assert_eq!(act, vec![false]);
        // A general row: x + y ≤ 1 with target (1, 2) → (0, 1).
        let c = Constraints::new().row(vec![1.0, 1.0], 1.0);
        let (x, _) = constrained_lsq(&a, &b, &c).unwrap();
        assert!((x[0]).abs() < 1e-13 && (x[1] - 1.0).abs() < 1e-13, "{x}");
    }

    struct Exp {
        t: Vec<f64>,
        y: Vec<f64>,
    }
    impl Residuals for Exp {
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            self.t.len()
        }
        fn residuals(&self, th: &[f64], r: &mut [f64]) {
            for ((r, t), y) in r.iter_mut().zip(&self.t).zip(&self.y) {
                *r = th[0] * (-th[1] * t).exp() - y;
            }
        }
        fn scale(&self) -> Vec<f64> {
            vec![1.0, 1.0]
        }
    }

    #[test]
    fn lm_recovers_an_exponential_and_honours_a_bound() {
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.2).collect();
        let y: Vec<f64> = t.iter().map(|t| 3.0 * (-0.7 * t).exp()).collect();
        let m = Exp { t: t.clone(), y };
        let f = levenberg_marquardt(&m, &[1.0, 0.1], &Constraints::new(), &LmOptions::default())
            .unwrap();
        assert!((f.theta[0] - 3.0).abs() < 1e-10 && (f.theta[1] - 0.7).abs() < 1e-10);
        // The decay rate bounded above by 0.5: the optimum sits on the bound.
        let c = Constraints::new().row(vec![0.0, 1.0], 0.5);
        let f = levenberg_marquardt(&m, &[1.0, 0.1], &c, &LmOptions::default()).unwrap();
        assert!((f.theta[1] - 0.5).abs() < 1e-9, "{:?}", f.theta);
        assert_eq!(f.active, vec![true]);
    }
}
