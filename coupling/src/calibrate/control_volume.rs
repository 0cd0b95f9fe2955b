//! Method 4: the control volume of seed sect. 8.6 (fig. 8.30).
//!
//! Averages over a whole sample smear out couple stresses and curvatures, which localize in
//! narrow zones; the seed proposes to average the RVE averages only over a *control volume*
//! that covers such a zone, counting an RVE only when its averaging circle lies completely
//! inside, and to relate ⟨⟨M̄⟩⟩* = 2μ_c l_c² ⟨⟨κ⟩⟩* = D ⟨⟨κ⟩⟩* there. We fit the whole
//! isotropic law to the control-volume averages (⟨⟨T⟩⟩* against ⟨⟨ε̄⟩⟩* as well, by
//! [`super::law::fit_isotropic`]), one sample per control volume, and bootstrap the RVEs
//! inside every control volume for the interval (resampling RVEs with replacement, seeded).

use super::fit::FitError;
use super::law::{IsotropicFit, Sample, fit_isotropic};

/// One RVE's averages: the base particle's position, the averaging radius and the sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RveAverage {
    pub x: [f64; 2],
    pub radius: f64,
    pub sample: Sample,
}

/// A control volume: the band |n·(x − p)| ≤ half_width (n a unit normal), e.g. a strip along
/// a plate of the sheared layer or an inclined shear band of a biaxial test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    pub point: [f64; 2],
    pub normal: [f64; 2],
    pub half_width: f64,
}

impl Band {
    /// A horizontal strip y_min ≤ y ≤ y_max.
    pub fn strip(y_min: f64, y_max: f64) -> Self {
        Band {
            point: [0.0, 0.5 * (y_min + y_max)],
            normal: [0.0, 1.0],
            half_width: 0.5 * (y_max - y_min),
        }
    }

    /// Whether the RVE's averaging circle lies completely inside (fig. 8.30 (b)).
    pub fn contains(&self, r: &RveAverage) -> bool {
        let d =
            self.normal[0] * (r.x[0] - self.point[0]) + self.normal[1] * (r.x[1] - self.point[1]);
        d.abs() + r.radius <= self.half_width
    }
}

/// ⟨⟨·⟩⟩* of the RVEs `idx`: the plain mean of their averages.
pub fn average(rves: &[RveAverage], idx: &[usize]) -> Sample {
    let n = idx.len().max(1) as f64;
    let mut s = Sample {
        strain: [0.0; 4],
        kappa: [0.0; 2],
        stress: [0.0; 4],
        couple: [0.0; 2],
    };
    for &i in idx {
        let r = &rves[i].sample;
        for k in 0..4 {
            s.strain[k] += r.strain[k] / n;
            s.stress[k] += r.stress[k] / n;
        }
        for k in 0..2 {
            s.kappa[k] += r.kappa[k] / n;
            s.couple[k] += r.couple[k] / n;
        }
    }
    s
}

/// The result: the fit of the control-volume averages, the averages themselves, how many RVEs
/// each control volume holds, and the bootstrap moduli (λ, μ, μ_c, D).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlVolumeFit {
    pub fit: IsotropicFit,
    pub averages: Vec<Sample>,
    pub counts: Vec<usize>,
    pub bootstrap: Vec<[f64; 4]>,
}

/// Fits the isotropic law to the averages over the control volumes `bands` (module docs).
/// `states` are the load states (RVE averages of the same sample under different loadings);
/// every (state, band) pair gives one sample. Each band must hold at least 2 RVEs.
pub fn fit(
    states: &[Vec<RveAverage>],
    bands: &[Band],
    resamples: usize,
    seed: u64,
) -> Result<ControlVolumeFit, FitError> {
    use rand::{RngExt, SeedableRng};
    let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
    for (s, rves) in states.iter().enumerate() {
        for (b, band) in bands.iter().enumerate() {
            let idx: Vec<usize> = (0..rves.len())
                .filter(|&i| band.contains(&rves[i]))
                .collect();
            if idx.len() < 2 {
                return Err(FitError::Input(format!(
                    "control volume {b} holds {} RVE(s) in load state {s}: at least 2 are needed (widen the band or use smaller RVEs)",
                    idx.len()
                )));
            }
            groups.push((s, idx));
        }
    }
    let averages: Vec<Sample> = groups
        .iter()
        .map(|(s, idx)| average(&states[*s], idx))
        .collect();
    let fit = fit_isotropic(&averages)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut bootstrap = Vec::with_capacity(resamples);
    let mut pick = Vec::new();
    for _ in 0..resamples {
        let av: Vec<Sample> = groups
            .iter()
            .map(|(s, idx)| {
                pick.clear();
                pick.extend((0..idx.len()).map(|_| idx[rng.random_range(0..idx.len())]));
                average(&states[*s], &pick)
            })
            .collect();
        if let Ok(f) = fit_isotropic(&av) {
            bootstrap.push(f.moduli());
        }
    }
    Ok(ControlVolumeFit {
        fit,
        averages,
        counts: groups.iter().map(|g| g.1.len()).collect(),
        bootstrap,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inclusion_follows_fig_8_30() {
        let b = Band::strip(0.0, 1.0);
        let r = |y: f64, radius: f64| RveAverage {
            x: [3.0, y],
            radius,
            sample: average(&[], &[]),
        };
        assert!(b.contains(&r(0.5, 0.5)));
        assert!(!b.contains(&r(0.5, 0.51)));
        assert!(!b.contains(&r(0.2, 0.3)));
    }
}
