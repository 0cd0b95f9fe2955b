//! Method 2: the profiles of u and φ across a sheared layer fitted to the closed-form Cosserat
//! layer (reference-solutions.md §3; seed sect. 8.6 after Tejchman & Gudehus: a layer
//! between rough plates that fix the rotations).
//!
//! Layer 0 ≤ y ≤ h, u(0) = 0, u(h) = U, φ(0) = φ(h) = 0, shear traction τ on the plates:
//!
//! ```text
//! φ(y) = −(τ/2μ) [1 − cosh(k(y − h/2)) / cosh(kh/2)]
//! u(y) = (τ/μ) y − (μ_c τ/(μ(μ+μ_c)k)) [sinh(k(y − h/2)) + sinh(kh/2)] / cosh(kh/2)
//! k² = 4μμ_c/(D(μ+μ_c)) = N²/l_b²
//! ```
//!
//! With τ measured (the plate reaction per unit length) the profiles determine θ = (μ, μ_c, D):
//! the core rotation −τ/(2μ) gives μ, the decay of the boundary layer gives k and the
//! deficit of u at the plates gives N². The residuals are the profile misfits, each group
//! (u, φ) divided by its own scale (U and U/h) so that both weigh alike; the common variance
//! is estimated from the misfit. A profile sample is a (y, u, φ) triple — an FE node, or a
//! strip average of DEM particles.

use super::fit::{Fit, FitError, LmOptions, Residuals, levenberg_marquardt};
use super::size_effect::{g_app, shear_constraints};

/// One sample of the profiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    pub y: f64,
    pub u: f64,
    pub phi: f64,
}

/// A sheared layer's measured profiles.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerProfile {
    pub h: f64,
    /// Top plate displacement U.
    pub top_u: f64,
    /// Shear traction on the plates τ (reaction per unit length).
    pub tau: f64,
    pub points: Vec<ProfilePoint>,
}

/// (u(y), φ(y)) of the closed form for θ = (μ, μ_c, D) and traction τ (module docs).
pub fn profile(mu: f64, mu_c: f64, d: f64, h: f64, tau: f64, y: f64) -> (f64, f64) {
    if mu_c <= 0.0 {
        // φ decouples and is not loaded: u linear, φ = 0.
        return (tau / mu * y, 0.0);
    }
    if d <= 0.0 {
        // k → ∞: the core everywhere, φ = −τ/(2μ) except exactly at the plates.
        return (tau / mu * y, -tau / (2.0 * mu));
    }
    let k = (4.0 * mu * mu_c / (d * (mu + mu_c))).sqrt();
    let a = k * (y - 0.5 * h);
    let b = 0.5 * k * h;
    // cosh(a)/cosh(b), sinh(a)/cosh(b) without overflow for thin boundary layers (|a| ≤ b).
    let ratio_c = ((a.abs() - b).exp() + (-a.abs() - b).exp()) / (1.0 + (-2.0 * b).exp());
    let ratio_s =
        a.signum() * ((a.abs() - b).exp() - (-a.abs() - b).exp()) / (1.0 + (-2.0 * b).exp());
    let tanh_b = b.tanh();
    let phi = -(tau / (2.0 * mu)) * (1.0 - ratio_c);
    let u = tau / mu * y - mu_c * tau / (mu * (mu + mu_c) * k) * (ratio_s + tanh_b);
    (u, phi)
}

struct Model<'a> {
    data: &'a LayerProfile,
    su: f64,
    sphi: f64,
    scale: Vec<f64>,
}

impl Residuals for Model<'_> {
    fn n_params(&self) -> usize {
        3
    }
    fn n_residuals(&self) -> usize {
        2 * self.data.points.len()
    }
    fn residuals(&self, t: &[f64], r: &mut [f64]) {
        let d = self.data;
        for (i, p) in d.points.iter().enumerate() {
            let (u, phi) = profile(t[0], t[1], t[2], d.h, d.tau, p.y);
            r[2 * i] = (u - p.u) / self.su;
            r[2 * i + 1] = (phi - p.phi) / self.sphi;
        }
    }
    fn scale(&self) -> Vec<f64> {
        self.scale.clone()
    }
}

/// Fits θ = (μ, μ_c, D) to the profiles (module docs). Needs at least 2 samples (6 data for
/// 3 parameters; in practice a profile across the whole layer). The start: μ from τh/U
/// corrected by nothing (G_app ≥ μ), μ_c = μ, D from a boundary layer a tenth of the height;
/// several starts are tried and the best kept.
pub fn fit(data: &LayerProfile) -> Result<Fit, FitError> {
    if data.points.len() < 2 {
        return Err(FitError::Input(format!(
            "the profile fit needs at least 2 samples across the layer, got {}",
            data.points.len()
        )));
    }
    let finite = data
        .points
        .iter()
        .all(|p| p.y.is_finite() && p.u.is_finite() && p.phi.is_finite());
    if !(finite && data.h > 0.0 && data.top_u != 0.0 && data.tau.is_finite() && data.tau != 0.0) {
        return Err(FitError::Input(
            "the layer profile needs h > 0, U ≠ 0, τ ≠ 0 and finite samples".into(),
        ));
    }
    let g0 = data.tau * data.h / data.top_u;
    if g0 <= 0.0 {
        return Err(FitError::Input(format!(
            "τ h / U = {g0} must be > 0 (τ and U of the same sign)"
        )));
    }
    let su = data.top_u.abs();
    let sphi = su / data.h;
    let scale = vec![g0, g0, g0 * data.h * data.h];
    let model = Model {
        data,
        su,
        sphi,
        scale,
    };
    let c = shear_constraints(g0);
    let mut best: Option<Fit> = None;
    let mut last_err = None;
    for (ratio, frac) in [(1.0, 0.1), (0.2, 0.05), (5.0, 0.2), (1.0, 0.02)] {
        let mu_c0 = ratio * g0;
        let n2 = ratio / (1.0 + ratio);
        let k = 1.0 / (frac * data.h);
        // k² = 4 μ μ_c / (D (μ + μ_c)) = 4 μ N² / D.
        let d0 = 4.0 * g0 * n2 / (k * k);
        match levenberg_marquardt(&model, &[g0, mu_c0, d0], &c, &LmOptions::default()) {
            Ok(f) => {
                if best.as_ref().is_none_or(|b| f.rss < b.rss) {
                    best = Some(f);
                }
            }
            Err(e) => last_err = Some(e),
        }
    }
    best.ok_or_else(|| last_err.unwrap_or(FitError::NotConverged(0)))
}

/// The apparent modulus τh/U the fitted θ predicts for this layer (a consistency check: it
/// must equal the measured one when the profiles and τ are consistent).
pub fn predicted_g_app(theta: &[f64], h: f64) -> f64 {
    g_app(theta[0], theta[1], theta[2], h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use macro_fem::analytic::layer_profile;
    use macro_fem::material::MicropolarConstants;

    #[test]
    fn profile_equals_the_closed_form_of_macro_fem() {
        let k = MicropolarConstants {
            lambda: 1.0,
            mu: 10.0,
            mu_c: 5.0,
            d: 0.4,
        };
        let (h, u) = (1.0, 0.01);
        let tau =
            k.mu * (u / h) * macro_fem::analytic::layer_g_ratio(k.coupling_number(), k.l_b(), h);
        for y in [0.0, 0.1, 0.37, 0.5, 0.9, 1.0] {
            let (a, b) = profile(k.mu, k.mu_c, k.d, h, tau, y);
            let (c, d) = layer_profile(&k, h, u, y);
            assert!((a - c).abs() < 1e-14 && (b - d).abs() < 1e-14, "y = {y}");
        }
        // u(h) = U: the traction is consistent with the plate displacement.
        assert!((profile(k.mu, k.mu_c, k.d, h, tau, h).0 - u).abs() < 1e-15);
    }
}
