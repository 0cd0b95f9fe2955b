//! Gradient averages of an RVE (seed ch. 9): the Taylor fit of [`super::gradient`] over the
//! members, the higher-order stresses (9.26), the fluctuation checks (9.28)–(9.29).
//!
//! # The fit (sect. 9.2)
//! Over the seed's pairs `(M, N^j)` of the base particle with every other member
//! ([`PairSet::Base`]), reference positions `X`, displacements `u = x − X`; expansion point
//! `X_M`. The gradients are fedem's true derivatives ([`super::gradient`] module doc):
//! `Δx_t = F Δx_0 + ½ G:Δx_0² + ⅙ K⋮Δx_0³ + w̃`, `G^seed = G/2`, `K^seed = K/6`.
//!
//! # Higher-order stresses (9.26)
//! With the resultant outward forces `f^(i)` of (8.15) (unadjusted; [`super::micropolar`]) and
//! the *initial* distance vectors `Δx_0^(i) = X^(i) − X_M` from the base,
//! `⟨T⟩_R = (1/V) Σ f ⊗ Δx_0`, `⟨Q⟩ = (1/V) Σ f ⊗ Δx_0 ⊗ Δx_0`,
//! `⟨R⟩ = (1/V) Σ f ⊗ Δx_0 ⊗ Δx_0 ⊗ Δx_0`, `V = V₂⁰` (reference). Their work with the seed's
//! gradients (9.22)–(9.24) is, with `δW = (1/V) Σ f·Δx_t^(i)`,
//! `δW = ⟨T⟩_R : ⟨F⟩ + ⟨Q⟩ ⋮ G^seed + ⟨R⟩ :: K^seed + ⟨T̃⟩` exactly, so the stresses conjugate
//! to fedem's `G` and `K` are `Q/2` and `R/6`.
//!
//! # The work of the fluctuations (9.28)₂ — erratum
//! `⟨T̃⟩ = (1/V) ∫ t·w̃ da` (9.25) becomes `(1/V) Σ f^(i)·w̃^(i)` — `f^(i)` is already the
//! traction integrated over the particle's share of the boundary. The printed discrete form
//! `(1/V) Σ f^(i)·½ Δw^i (w̃^i + w̃^{i+1})` carries an extra length `Δw` (kN instead of
//! kN/cm²); the dimensionally consistent form is used, and with it the work identity above
//! holds to round-off (a test). `⟨W̃⟩` (9.28)₁ is the boundary integral with `Δw`, as printed.
//!
//! # Prepared fits
//! The design matrix of the fit depends only on the reference positions (the seed's `K*` of
//! (9.10) holds "only the geometrical information of the initial stage"), so a pass over many
//! states factorizes it once: [`PreparedFit`] stores its pseudo-inverse (from an SVD, after the
//! rank check of [`GradientFitter`]) and every later fit is two matrix–vector products. It
//! gives the same least-squares solution as [`GradientFitter`] to round-off (a test).

use super::gradient::{FitError, FitOrder, GradientFit, GradientFitter, PairSet};
use super::micropolar::Loads;
use super::rve::{Assembly, Rve};
use super::{State, Vec2};
use nalgebra::DMatrix;
use nalgebra::Matrix2;

/// The gradient averages of one RVE at one fit order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientAverages {
    pub order: FitOrder,
    /// `⟨F⟩ − I`.
    pub h: Matrix2<f64>,
    /// `⟨G⟩_ijk = g[i][(j, k)]` (true second gradient; zero below quadratic).
    pub g: [Matrix2<f64>; 2],
    /// `⟨K⟩`: `k[i] = [K_i111, K_i112, K_i122, K_i222]` (zero below cubic).
    pub k: [[f64; 4]; 2],
    /// The constant fluctuation `w̃ = ⟨w̃^j⟩` (9.4) (fig. 9.5).
    pub w_mean: Vec2,
    /// `max_j |w̃^j|` over the members (total fluctuation `w̃ + δw̃^j`).
    pub w_max: f64,
    /// `⟨T⟩_R` of (9.26)₁.
    pub t_ref: Matrix2<f64>,
    /// `⟨Q⟩_ijk = q[i][(j, k)]` of (9.26)₂ (conjugate to `G^seed = G/2`).
    pub q: [Matrix2<f64>; 2],
    /// `⟨R⟩`: `r[i] = [R_i111, R_i112, R_i122, R_i222]` of (9.26)₃ (conjugate to `K/6`).
    pub r: [[f64; 4]; 2],
    /// `⟨W̃⟩` (9.28)₁.
    pub w_tensor: Matrix2<f64>,
    /// `⟨T̃⟩` (9.28)₂ (module doc).
    pub t_tilde: f64,
    /// `δW = (1/V) Σ f^(i)·Δx_t^(i)`, the boundary work (9.23).
    pub work: f64,
    /// Root mean square of the variable fluctuation, `√(⟨|δw̃^j|²⟩)` over the pairs: the fit's
    /// residual (9.5), `√(J/p)`. The fits are nested least squares, so it never grows with the
    /// order (unlike `|w̃|`, the fitted constant).
    pub dw_rms: f64,
    /// `(⟨δw̃⟩, ⟨δw̃_norm⟩)` over all pairs of the RVE (9.29), `N_* = N_R`.
    pub dw_rve: (Vec2, f64),
    /// The same over the boundary particles, `N_* = N_∂R`.
    pub dw_boundary: (Vec2, f64),
}

impl GradientAverages {
    /// `⟨F⟩ = I + ⟨H⟩`.
    pub fn f(&self) -> Matrix2<f64> {
        Matrix2::identity() + self.h
    }

    /// Frobenius norm of `⟨F⟩` (fig. 9.4 (a)).
    pub fn f_norm(&self) -> f64 {
        self.f().norm()
    }

    /// Frobenius norm of `⟨G⟩` over all 8 components (fig. 9.3, 9.4 (b)).
    pub fn g_norm(&self) -> f64 {
        (self.g[0].norm_squared() + self.g[1].norm_squared()).sqrt()
    }

    /// Frobenius norm of `⟨K⟩` over all 16 components (fig. 9.3, 9.4 (c)).
    pub fn k_norm(&self) -> f64 {
        let m = [1.0, 3.0, 3.0, 1.0];
        self.k
            .iter()
            .map(|k| (0..4).map(|a| m[a] * k[a] * k[a]).sum::<f64>())
            .sum::<f64>()
            .sqrt()
    }

    /// `⟨T⟩_R : ⟨F⟩ + ⟨Q⟩ ⋮ G^seed + ⟨R⟩ :: K^seed` (the right-hand side of (9.22)).
    pub fn macro_work(&self) -> f64 {
        let mut w = self.t_ref.component_mul(&self.f()).sum();
        let mult = [1.0, 3.0, 3.0, 1.0];
        for i in 0..2 {
            w += 0.5 * self.q[i].component_mul(&self.g[i]).sum();
            w += (0..4)
                .map(|a| mult[a] * self.r[i][a] * self.k[i][a])
                .sum::<f64>()
                / 6.0;
        }
        w
    }
}

/// Reusable buffers of [`gradient`].
#[derive(Debug, Clone)]
pub struct GradientScratch {
    pub fitter: GradientFitter,
    pub fit: GradientFit,
    x: Vec<Vec2>,
    u: Vec<Vec2>,
}

impl Default for GradientScratch {
    fn default() -> Self {
        GradientScratch {
            fitter: GradientFitter::new(),
            fit: GradientFit::empty(FitOrder::Linear, PairSet::All),
            x: Vec::new(),
            u: Vec::new(),
        }
    }
}

/// The gradient averages of `rve` at `order`, with the outward loads `loads` of the same state
/// (from [`super::micropolar::outward_loads`] or [`super::micropolar::micropolar`]). The full fit
/// is left in `scratch.fit`.
pub fn gradient(
    rve: &Rve,
    asm: &Assembly,
    state: &State<'_>,
    loads: &Loads,
    order: FitOrder,
    scratch: &mut GradientScratch,
) -> Result<GradientAverages, FitError> {
    let xr = asm.centres();
    scratch.x.clear();
    scratch.u.clear();
    for &m in &rve.members {
        scratch.x.push(xr[m]);
        scratch.u.push(state.x[m] - xr[m]);
    }
    let pairs = PairSet::Base(rve.base_local);
    scratch
        .fitter
        .fit_into(order, pairs, &scratch.x, &scratch.u, &mut scratch.fit)?;
    Ok(averages(rve, state, loads, order, &scratch.fit))
}

/// The averages of `rve` from a finished fit over its members (in member order).
fn averages(
    rve: &Rve,
    state: &State<'_>,
    loads: &Loads,
    order: FitOrder,
    fit: &GradientFit,
) -> GradientAverages {
    let v = rve.v2;
    let mut t = Matrix2::zeros();
    let mut q = [Matrix2::zeros(); 2];
    let mut r = [[0.0; 4]; 2];
    let mut t_tilde = 0.0;
    let mut work = 0.0;
    let mut w_max: f64 = 0.0;
    let xb = state.x[rve.base];
    for (l, &m) in rve.members.iter().enumerate() {
        w_max = w_max.max(fit.fluctuation(l).norm());
        let f = loads.force(l);
        if f == Vec2::zeros() {
            continue;
        }
        let d = fit.dx[l];
        let (dx, dy) = (d.x, d.y);
        t += f * d.transpose();
        let dd = d * d.transpose();
        let cubic = [dx * dx * dx, dx * dx * dy, dx * dy * dy, dy * dy * dy];
        for i in 0..2 {
            q[i] += f[i] * dd;
            for a in 0..4 {
                r[i][a] += f[i] * cubic[a];
            }
        }
        t_tilde += f.dot(&fit.fluctuation(l));
        work += f.dot(&(state.x[m] - xb));
    }
    for (qi, ri) in q.iter_mut().zip(r.iter_mut()) {
        *qi /= v;
        ri.iter_mut().for_each(|x| *x /= v);
    }
    GradientAverages {
        order,
        h: fit.h,
        g: fit.g,
        k: fit.k,
        w_mean: fit.w_mean,
        w_max,
        t_ref: t / v,
        q,
        r,
        w_tensor: fit.boundary_fluctuation_tensor(
            &rve.boundary_local,
            &rve.widths,
            &rve.normals,
            v,
        ),
        t_tilde: t_tilde / v,
        work: work / v,
        dw_rms: fit.residual_rms(),
        dw_rve: fit.mean_fluctuation(None),
        dw_boundary: fit.mean_fluctuation(Some(&rve.boundary_local)),
    }
}

/// The gradient fit of one RVE at one order with its design matrix factorized once (module
/// doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedFit {
    pub order: FitOrder,
    base_local: usize,
    /// Scale of the coordinates (largest pair distance).
    rho: f64,
    /// The members that are pairs with the base (all but the base), in member order.
    rows: Vec<usize>,
    /// Pseudo-inverse of the scaled design matrix, `m × rows` row-major.
    pinv: Vec<f64>,
}

impl PreparedFit {
    /// Prepares the fit of `rve` at `order`: the rank check of [`GradientFitter`] (same errors),
    /// then the pseudo-inverse of the scaled design matrix.
    pub fn new(rve: &Rve, asm: &Assembly, order: FitOrder) -> Result<Self, FitError> {
        let xr = asm.centres();
        let x: Vec<Vec2> = rve.members.iter().map(|&m| xr[m]).collect();
        let zero = vec![Vec2::zeros(); x.len()];
        GradientFitter::new().fit(order, PairSet::Base(rve.base_local), &x, &zero)?;
        let xb = x[rve.base_local];
        let rows: Vec<usize> = (0..x.len()).filter(|&j| j != rve.base_local).collect();
        let rho = rows.iter().map(|&j| (x[j] - xb).norm()).fold(0.0, f64::max);
        let m = order.per_component();
        let mut a = DMatrix::<f64>::zeros(rows.len(), m);
        for (r, &j) in rows.iter().enumerate() {
            let s = (x[j] - xb) / rho;
            let (p, q) = (s.x, s.y);
            let mono = [
                1.0,
                p,
                q,
                p * p,
                p * q,
                q * q,
                p * p * p,
                p * p * q,
                p * q * q,
                q * q * q,
            ];
            for c in 0..m {
                a[(r, c)] = mono[c];
            }
        }
        let svd = a.svd(true, true);
        let smax = svd.singular_values.max();
        let pinv = svd
            .pseudo_inverse(1e-12 * smax)
            .map_err(|_| FitError::Degenerate {
                order,
                rank: 0,
                needed: m,
                minimum: order.min_particles(PairSet::Base(0)),
            })?;
        let mut flat = Vec::with_capacity(m * rows.len());
        for c in 0..m {
            for r in 0..rows.len() {
                flat.push(pinv[(c, r)]);
            }
        }
        Ok(PreparedFit {
            order,
            base_local: rve.base_local,
            rho,
            rows,
            pinv: flat,
        })
    }

    /// Fits the members' displacements `u = x − X` into `fit` (the same fields as
    /// [`GradientFitter::fit_into`]).
    pub fn fit_into(&self, x: &[Vec2], u: &[Vec2], fit: &mut GradientFit) {
        let m = self.order.per_component();
        let nr = self.rows.len();
        let origin = x[self.base_local];
        let u0 = u[self.base_local];
        let mut coef = [[0.0f64; 10]; 2];
        for (c, row) in self.pinv.chunks_exact(nr).enumerate().take(m) {
            let (mut sx, mut sy) = (0.0, 0.0);
            for (&w, &j) in row.iter().zip(&self.rows) {
                let d = u[j] - u0;
                sx += w * d.x;
                sy += w * d.y;
            }
            coef[0][c] = sx;
            coef[1][c] = sy;
        }
        let (r1, r2, r3) = (
            self.rho,
            self.rho * self.rho,
            self.rho * self.rho * self.rho,
        );
        fit.order = self.order;
        fit.pairs = PairSet::Base(self.base_local);
        fit.origin = origin;
        fit.h = Matrix2::zeros();
        fit.g = [Matrix2::zeros(); 2];
        fit.k = [[0.0; 4]; 2];
        for (i, c) in coef.iter().enumerate().take(2) {
            fit.w_mean[i] = c[0];
            fit.h[(i, 0)] = c[1] / r1;
            fit.h[(i, 1)] = c[2] / r1;
            if m > 3 {
                fit.g[i] = Matrix2::new(2.0 * c[3] / r2, c[4] / r2, c[4] / r2, 2.0 * c[5] / r2);
            }
            if m > 6 {
                fit.k[i] = [
                    6.0 * c[6] / r3,
                    2.0 * c[7] / r3,
                    2.0 * c[8] / r3,
                    6.0 * c[9] / r3,
                ];
            }
        }
        fit.dx.clear();
        fit.dx.extend(x.iter().map(|p| p - origin));
        fit.du.clear();
        fit.du.extend(u.iter().map(|p| p - u0));
        fit.residuals.clear();
        fit.residuals.resize(x.len(), Vec2::zeros());
        for &j in &self.rows {
            fit.residuals[j] = fit.du[j] - fit.w_mean - fit.eval(&fit.dx[j]);
        }
    }
}

/// [`gradient`] with a [`PreparedFit`] of the same RVE.
pub fn gradient_prepared(
    rve: &Rve,
    asm: &Assembly,
    state: &State<'_>,
    loads: &Loads,
    prepared: &PreparedFit,
    scratch: &mut GradientScratch,
) -> GradientAverages {
    let xr = asm.centres();
    scratch.x.clear();
    scratch.u.clear();
    for &m in &rve.members {
        scratch.x.push(xr[m]);
        scratch.u.push(state.x[m] - xr[m]);
    }
    prepared.fit_into(&scratch.x, &scratch.u, &mut scratch.fit);
    averages(rve, state, loads, prepared.order, &scratch.fit)
}
