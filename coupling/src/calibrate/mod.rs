//! Calibration of the linear micropolar law and its internal length from DEM results
//! (DESIGN.md "Internal length"; seed sect. 8.1, 8.6, 10.2).
//!
//! Convention (DESIGN.md): T = λ tr(ε̄) I + (μ + μ_c) ε̄ + (μ − μ_c) ε̄ᵀ, M = D κ; lengths
//! l_b = √(D/4μ) (bending length), N = √(μ_c/(μ+μ_c)) (coupling number), c = l_b/N (coupling
//! length) and the seed's l_c from D = 2 μ_c l_c² (undefined when μ_c = 0).
//!
//! Methods, each a pure fit of measured data plus a way to measure them:
//! * [`probes`] — RVE probes with prescribed H, φ̄, κ → [`law::fit_isotropic`] and the
//!   anisotropy of the general law;
//! * [`shear_layer`] — profiles of u and φ across a sheared layer → the closed-form layer;
//! * [`size_effect`] — G_app of layers of several heights → G_app/μ = 1/[1 − (2N²/(kh))
//!   tanh(kh/2)];
//! * [`control_volume`] — control-volume averages ⟨⟨T⟩⟩*, ⟨⟨M̄⟩⟩* against ⟨⟨ε̄⟩⟩*, ⟨⟨κ⟩⟩*
//!   over the RVEs inside a localization zone (sect. 8.6);
//! * [`dem_layer`] — the DEM data source of methods 2–4: a periodic beam-bonded Voronoi layer
//!   between rough plates, solved statically in the elastic range;
//! * [`measure`] — the DEM solves and fits of each method on an RVE material (what `fedem
//!   calibrate` runs);
//! * [`fit`] — constrained least squares (clarabel) and the uncertainty;
//! * [`report`] — calibration.json and the PNG report.

pub mod control_volume;
pub mod dem_layer;
pub mod fit;
pub mod law;
pub mod measure;
pub mod probes;
pub mod report;
pub mod shear_layer;
pub mod size_effect;

use fit::{Interval, delta_interval, percentile_interval};
use nalgebra::DMatrix;
use serde::Serialize;

/// The calibration methods (issue 8), by their scene/file names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Probes,
    ShearLayer,
    SizeEffect,
    ControlVolume,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::Probes,
        Method::ShearLayer,
        Method::SizeEffect,
        Method::ControlVolume,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Probes => "probes",
            Method::ShearLayer => "shear_layer",
            Method::SizeEffect => "size_effect",
            Method::ControlVolume => "control_volume",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }

    /// One line on what the method measures.
    pub fn description(self) -> &'static str {
        match self {
            Method::Probes => {
                "RVE probes: prescribed H, φ̄, κ on the boundary particles, least-squares isotropic micropolar law"
            }
            Method::ShearLayer => {
                "sheared layer between rough plates (φ = 0): profiles of u and φ fitted to the closed-form Cosserat layer; λ from the confined compression of the same layer"
            }
            Method::SizeEffect => {
                "size effect: G_app of layers of several heights fitted to G_app/μ = 1/[1 − (2N²/(kh)) tanh(kh/2)]; λ from confined compression"
            }
            Method::ControlVolume => {
                "control volume (sect. 8.6): RVE averages ⟨⟨T⟩⟩*, ⟨⟨M̄⟩⟩* against ⟨⟨ε̄⟩⟩*, ⟨⟨κ⟩⟩* inside the zone where κ localizes"
            }
        }
    }
}

/// Names of the reported quantities, in order.
pub const QUANTITIES: [&str; 8] = ["lambda", "mu", "mu_c", "D", "l_b", "N", "c", "l_c"];

/// (λ, μ, μ_c, D, l_b, N, c, l_c) of moduli (λ, μ, μ_c, D); NaN where undefined (λ not
/// measured; c and l_c when μ_c = 0).
pub fn quantities(m: &[f64; 4]) -> [f64; 8] {
    let [l, mu, mc, d] = *m;
    let l_b = (d / (4.0 * mu)).sqrt();
    let n = (mc / (mu + mc)).sqrt();
    let (c, l_c) = if mc > 0.0 {
        (l_b / n, (d / (2.0 * mc)).sqrt())
    } else {
        (f64::NAN, f64::NAN)
    };
    [l, mu, mc, d, l_b, n, c, l_c]
}

/// Lower bounds of the quantities (for clipping intervals): λ none, the rest ≥ 0.
const LOWER: [Option<f64>; 8] = [
    None,
    Some(0.0),
    Some(0.0),
    Some(0.0),
    Some(0.0),
    Some(0.0),
    Some(0.0),
    Some(0.0),
];

/// How a method's uncertainty was obtained.
#[derive(Debug, Clone)]
pub enum Uncertainty {
    /// Parameters p with covariance and degrees of freedom; `map` sends p to (λ, μ, μ_c, D)
    /// (NaN for a modulus the method does not measure). Intervals by the delta method.
    Linearized {
        p: Vec<f64>,
        cov: Option<DMatrix<f64>>,
        dof: usize,
        map: fn(&[f64]) -> [f64; 4],
    },
    /// Bootstrap replicates of the moduli (resampled RVE realizations, refitted); the
    /// interval of every quantity is the 95 % percentile interval of its replicates.
    Bootstrap {
        estimate: [f64; 4],
        replicates: Vec<[f64; 4]>,
    },
}

/// The calibrated constants of one method with their 95 % intervals.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimates {
    pub method: Method,
    /// (λ, μ, μ_c, D, l_b, N, c, l_c), in [`QUANTITIES`] order.
    pub values: [Interval; 8],
    /// "covariance" or "bootstrap".
    pub uncertainty: &'static str,
    /// Remarks (constraint active, parameter not identified, misfit).
    pub notes: Vec<String>,
}

impl Estimates {
    /// Intervals of every quantity from the uncertainty description.
    pub fn new(method: Method, u: &Uncertainty) -> Self {
        let values = match u {
            Uncertainty::Linearized { p, cov, dof, map } => std::array::from_fn(|q| {
                delta_interval(p, cov.as_ref(), *dof, |t| quantities(&map(t))[q], LOWER[q])
            }),
            Uncertainty::Bootstrap {
                estimate,
                replicates,
            } => {
                let est = quantities(estimate);
                std::array::from_fn(|q| {
                    let mut s: Vec<f64> = replicates.iter().map(|m| quantities(m)[q]).collect();
                    if est[q].is_finite() {
                        percentile_interval(est[q], &mut s)
                    } else {
                        Interval {
                            value: est[q],
                            lo: None,
                            hi: None,
                        }
                    }
                })
            }
        };
        Estimates {
            method,
            values,
            uncertainty: match u {
                Uncertainty::Linearized { .. } => "covariance",
                Uncertainty::Bootstrap { .. } => "bootstrap",
            },
            notes: Vec::new(),
        }
    }

    /// The interval of a named quantity.
    pub fn get(&self, name: &str) -> Interval {
        let i = QUANTITIES
            .iter()
            .position(|q| *q == name)
            .expect("a known quantity");
        self.values[i]
    }

    /// (λ, μ, μ_c, D) point values.
    pub fn moduli(&self) -> [f64; 4] {
        std::array::from_fn(|i| self.values[i].value)
    }
}

/// The mean of moduli vectors.
pub fn mean4(s: &[[f64; 4]]) -> [f64; 4] {
    let n = s.len().max(1) as f64;
    std::array::from_fn(|i| s.iter().map(|m| m[i]).sum::<f64>() / n)
}

/// `resamples` bootstrap resamples (with replacement, seeded ChaCha8) of the indices
/// 0..n; empty for n < 2.
pub fn bootstrap_indices(n: usize, resamples: usize, seed: u64) -> Vec<Vec<usize>> {
    use rand::{RngExt, SeedableRng};
    if n < 2 {
        return Vec::new();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..resamples)
        .map(|_| (0..n).map(|_| rng.random_range(0..n)).collect())
        .collect()
}

/// Whether two intervals overlap (both identified).
pub fn overlap(a: &Interval, b: &Interval) -> Option<bool> {
    match (a.lo, a.hi, b.lo, b.hi) {
        (Some(al), Some(ah), Some(bl), Some(bh)) => Some(al <= bh && bl <= ah),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_follow_design_md() {
        // μ = 1, N = 0.5, l_b = 0.2: μ_c = 1/3, D = 0.16.
        let q = quantities(&[2.0, 1.0, 1.0 / 3.0, 0.16]);
        assert!((q[4] - 0.2).abs() < 1e-15);
        assert!((q[5] - 0.5).abs() < 1e-15);
        assert!((q[6] - 0.4).abs() < 1e-15);
        assert!((q[7] - (0.16f64 / (2.0 / 3.0)).sqrt()).abs() < 1e-15);
        let q0 = quantities(&[2.0, 1.0, 0.0, 0.16]);
        assert!(q0[6].is_nan() && q0[7].is_nan() && q0[5] == 0.0);
    }

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(Method::parse(m.name()), Some(m));
        }
        assert_eq!(Method::parse("nonsense"), None);
    }
}
