//! Method 3: the size effect of the apparent shear modulus of layers (reference-solutions.md
//! §3): a layer of height h between plates that clamp the microrotation (φ = 0) has
//! `G_app/μ = 1 / [1 − (2N²/(kh)) tanh(kh/2)]`, `k = N/l_b = 1/c`, with the DESIGN.md
//! conventions `N² = μ_c/(μ+μ_c)` and `l_b² = D/(4μ)`, so `k² = 4μμ_c/(D(μ+μ_c))`.
//!
//! The fit is over θ = (μ, μ_c, D) with μ > 0, μ_c ≥ 0, D ≥ 0 (constrained Levenberg–Marquardt
//! of [`super::fit`]); residuals are relative, `(G(h_i; θ) − G_i)/G_i`, so every height weighs
//! the same and the common relative noise level is estimated from the misfit. Three
//! parameters need at least four heights (one degree of freedom for the uncertainty); the
//! heights have to straddle the coupling length c for μ_c and D to be separable (large h only
//! gives μ and the product N l_b through `G_app/μ ≈ 1 + 2N l_b/h`).

use super::fit::{Constraints, Fit, FitError, LmOptions, Residuals, levenberg_marquardt};

/// `G_app(h)` of the Cosserat layer with clamped microrotation for moduli μ, μ_c, D (§3).
pub fn g_app(mu: f64, mu_c: f64, d: f64, h: f64) -> f64 {
    if mu_c <= 0.0 || d <= 0.0 {
        // μ_c = 0: φ decouples; D = 0: φ can jump at the plates; either way no size effect.
        return mu;
    }
    let n2 = mu_c / (mu + mu_c);
    let k = (4.0 * mu * mu_c / (d * (mu + mu_c))).sqrt();
    let x = k * h;
    // 2N² tanh(x/2)/x, with its series for small x (→ N²) to avoid cancellation.
    let f = if x < 1e-4 {
        n2 * (1.0 - x * x / 12.0)
    } else {
        2.0 * n2 * (0.5 * x).tanh() / x
    };
    mu / (1.0 - f)
}

/// One layer: height and measured apparent shear modulus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerModulus {
    pub h: f64,
    pub g_app: f64,
}

struct Model<'a> {
    data: &'a [LayerModulus],
    scale: Vec<f64>,
}

impl Residuals for Model<'_> {
    fn n_params(&self) -> usize {
        3
    }
    fn n_residuals(&self) -> usize {
        self.data.len()
    }
    fn residuals(&self, t: &[f64], r: &mut [f64]) {
        for (ri, d) in r.iter_mut().zip(self.data) {
            *ri = (g_app(t[0], t[1], t[2], d.h) - d.g_app) / d.g_app;
        }
    }
    fn scale(&self) -> Vec<f64> {
        self.scale.clone()
    }
}

/// The constraints μ ≥ 1e-9 μ_scale, μ_c ≥ 0, D ≥ 0 on θ = (μ, μ_c, D).
pub fn shear_constraints(mu_scale: f64) -> Constraints {
    Constraints::new()
        .lower(3, 0, 1e-9 * mu_scale)
        .lower(3, 1, 0.0)
        .lower(3, 2, 0.0)
}

/// Fits θ = (μ, μ_c, D) to the apparent moduli of layers of several heights (module docs).
/// The start point: μ from the thickest layer, μ_c = μ, D from the large-h asymptote
/// `G/μ − 1 ≈ 2N l_b/h` of the thickest layer; several starts (μ_c/μ = 0.1, 1, 10) are tried
/// and the best fit is kept, so that a start on the wrong side of a shallow valley does not
/// decide the answer.
pub fn fit(data: &[LayerModulus]) -> Result<Fit, FitError> {
    if data.len() < 4 {
        return Err(FitError::Input(format!(
            "the size effect fits 3 moduli (μ, μ_c, D): it needs at least 4 layer heights, got {}",
            data.len()
        )));
    }
    for d in data {
        if !(d.h.is_finite() && d.h > 0.0 && d.g_app.is_finite() && d.g_app > 0.0) {
            return Err(FitError::Input(format!(
                "layer heights and apparent moduli must be > 0 (got h = {}, G_app = {})",
                d.h, d.g_app
            )));
        }
    }
    let thick = data
        .iter()
        .max_by(|a, b| a.h.total_cmp(&b.h))
        .expect("non-empty");
    let thin = data
        .iter()
        .min_by(|a, b| a.h.total_cmp(&b.h))
        .expect("non-empty");
    let mu0 = data.iter().map(|d| d.g_app).fold(f64::INFINITY, f64::min);
    let scale = vec![mu0, mu0, mu0 * thin.h * thin.h];
    let model = Model { data, scale };
    let c = shear_constraints(mu0);
    let mut best: Option<Fit> = None;
    for ratio in [0.1, 1.0, 10.0] {
        let mu_c0 = ratio * mu0;
        let n2 = ratio / (1.0 + ratio);
        // G/μ − 1 ≈ 2 N l_b / h  ⇒  l_b ≈ (G/μ − 1) h / (2N).
        let excess = (thick.g_app / mu0 - 1.0).max(1e-3);
        let l_b = excess * thick.h / (2.0 * n2.sqrt());
        let d0 = 4.0 * mu0 * l_b * l_b;
        match levenberg_marquardt(&model, &[mu0, mu_c0, d0], &c, &LmOptions::default()) {
            Ok(f) => {
                if best.as_ref().is_none_or(|b| f.rss < b.rss) {
                    best = Some(f);
                }
            }
            Err(e) => {
                if best.is_none() && ratio == 10.0 {
                    return Err(e);
                }
            }
        }
    }
    best.ok_or(FitError::NotConverged(LmOptions::default().max_iterations))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g_app_matches_the_table_of_section_3() {
        // μ = 1, N = 0.5, l_b = 1: μ_c = N²/(1−N²), D = 4.
        let mu_c = 0.25 / 0.75;
        for (h, g) in [
            (0.1, 1.33324),
            (1.0, 1.32436),
            (10.0, 1.10946),
            (100.0, 1.01010),
        ] {
            assert!((g_app(1.0, mu_c, 4.0, h) - g).abs() < 1e-5, "h = {h}");
        }
        assert_eq!(g_app(2.0, 0.0, 1.0, 1.0), 2.0);
    }

    #[test]
    fn exact_data_are_recovered() {
        let (mu, mu_c, d) = (1000.0, 400.0, 50.0);
        let data: Vec<LayerModulus> = [0.2, 0.5, 1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&h| LayerModulus {
                h,
                g_app: g_app(mu, mu_c, d, h),
            })
            .collect();
        let f = fit(&data).unwrap();
        for (a, b) in f.theta.iter().zip([mu, mu_c, d]) {
            assert!((a / b - 1.0).abs() < 1e-8, "{:?}", f.theta);
        }
        assert!(fit(&data[..3]).is_err());
    }
}
