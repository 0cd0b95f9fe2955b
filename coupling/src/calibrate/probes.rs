//! Method 1: RVE probes. Prescribed macro kinematics (H, φ̄, κ) on the RVE's boundary particles
//! (u_i = H·X_i, φ_i = φ̄ + κ·X_i, DESIGN.md "RVE as material"), the responses (T, M) fitted by
//! the isotropic micropolar law ([`super::law::fit_isotropic`]); the general linear law of the
//! same probes measures the anisotropy of the RVE, and the second-order fabric tensor of its
//! bond normals (seed (6.1), [`micro_dem::damage::fabric`]) shows where it comes from.
//!
//! The probe set: each of the seven kinematic components alone at amplitude ±a (H11, H22, H12,
//! H21, φ̄ and κ1, κ2 at a/ℓ with ℓ the particle size), and the two rotated uniaxial strains
//! at 45° and 135° (so that the isotropy check sees directions off the axes). Fourteen plus
//! four probes give 18 samples; in the elastic range the ± pairs are antisymmetric, which the
//! report checks as a linearity measure.

use super::law::Sample;
use macro_fem::material::Kinematics;

/// One probe: the macro kinematics handed to the RVE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// H_ij = ∂u_i/∂x_j.
    pub h: [[f64; 2]; 2],
    pub phi: f64,
    pub kappa: [f64; 2],
}

impl Probe {
    /// The sample of this probe with its response (T row-major [[T11, T12], [T21, T22]], M).
    pub fn sample(&self, t: [[f64; 2]; 2], m: [f64; 2]) -> Sample {
        let e = Kinematics::micropolar_strain(self.h, self.phi);
        Sample {
            strain: e,
            kappa: self.kappa,
            stress: [t[0][0], t[1][1], t[0][1], t[1][0]],
            couple: m,
        }
    }
}

/// The probe set of the module docs with strain amplitude `a` and particle size `ell`.
pub fn probe_set(a: f64, ell: f64) -> Vec<Probe> {
    let zero = Probe {
        h: [[0.0; 2]; 2],
        phi: 0.0,
        kappa: [0.0; 2],
    };
    let mut v = Vec::new();
    for s in [1.0, -1.0] {
        for (i, j) in [(0, 0), (1, 1), (0, 1), (1, 0)] {
            let mut p = zero;
            p.h[i][j] = s * a;
            v.push(p);
        }
        let mut p = zero;
        p.phi = s * a;
        v.push(p);
        for j in 0..2 {
            let mut p = zero;
            p.kappa[j] = s * a / ell;
            v.push(p);
        }
        for beta in [45f64, 135.0] {
            let (sn, c) = beta.to_radians().sin_cos();
            let mut p = zero;
            // Uniaxial strain a n⊗n, rotation-free: H = a n⊗n, φ̄ = 0.
            p.h = [
                [s * a * c * c, s * a * c * sn],
                [s * a * sn * c, s * a * sn * sn],
            ];
            v.push(p);
        }
    }
    v
}

/// Linearity of ± probe pairs: max over pairs of |r(+) + r(−)| / (|r(+)| + |r(−)|) over the
/// stress and couple components (0 for a linear response).
pub fn linearity_defect(samples: &[Sample]) -> f64 {
    let half = samples.len() / 2;
    let mut worst: f64 = 0.0;
    for k in 0..half {
        let (p, m) = (&samples[k], &samples[k + half]);
        let sum: f64 = (0..4)
            .map(|i| (p.stress[i] + m.stress[i]).abs())
            .chain((0..2).map(|i| (p.couple[i] + m.couple[i]).abs()))
            .sum();
        let mag: f64 = (0..4)
            .map(|i| p.stress[i].abs() + m.stress[i].abs())
            .chain((0..2).map(|i| p.couple[i].abs() + m.couple[i].abs()))
            .sum();
        if mag > 0.0 {
            worst = worst.max(sum / mag);
        }
    }
    worst
}

/// The bond fabric (seed sect. 6.3): the eigenvalues of the first-kind N_ij = ⟨n_i n_j⟩ (6.1)
/// and the second-order third-kind deviator magnitude |D_2|, with `D_ij = 4(N_ij − ½δ_ij)`
/// (6.5), (6.10) — 0 for an isotropic network — and the fourth-order Fourier amplitude
/// √(a4² + b4²) of (6.8). Computed by [`micro_dem::damage::fabric`] from the bond directions
/// (rad). None for no bonds.
pub fn bond_fabric(angles: &[f64]) -> Option<BondFabric> {
    use micro_dem::damage::fabric::FirstKind;
    let f = FirstKind::from_angles(angles, None).ok()?;
    let n2 = f.n2;
    let tr = 0.5 * (n2[(0, 0)] + n2[(1, 1)]);
    let r = (0.25 * (n2[(0, 0)] - n2[(1, 1)]).powi(2) + n2[(0, 1)].powi(2)).sqrt();
    let d2 = f.third_kind().d2;
    let four = f.third_kind().fourier();
    Some(BondFabric {
        n_max: tr + r,
        n_min: tr - r,
        deviator: (0.5 * (d2[(0, 0)].powi(2) + d2[(1, 1)].powi(2)) + d2[(0, 1)].powi(2)).sqrt(),
        fourth_order: four.a4.hypot(four.b4),
        bonds: angles.len(),
    })
}

/// See [`bond_fabric`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondFabric {
    pub n_max: f64,
    pub n_min: f64,
    /// Magnitude of the second-order deviator D_2 (the a2, b2 Fourier amplitude).
    pub deviator: f64,
    /// √(a4² + b4²), the fourth-order anisotropy.
    pub fourth_order: f64,
    pub bonds: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::law::{fit_isotropic, isotropic_matrix};

    #[test]
    fn probes_of_an_isotropic_law_recover_it() {
        let (l, m, mc, d) = (300.0, 700.0, 200.0, 1.5);
        let c = isotropic_matrix(l, m, mc);
        let samples: Vec<Sample> = probe_set(1e-4, 0.1)
            .iter()
            .map(|p| {
                let e = Kinematics::micropolar_strain(p.h, p.phi);
                let t = c * nalgebra::Vector4::from(e);
                p.sample(
                    [[t[0], t[2]], [t[3], t[1]]],
                    [d * p.kappa[0], d * p.kappa[1]],
                )
            })
            .collect();
        assert_eq!(samples.len(), 18);
        assert!(linearity_defect(&samples) < 1e-15);
        let f = fit_isotropic(&samples).unwrap();
        for (a, b) in f.moduli().iter().zip([l, m, mc, d]) {
            assert!((a / b - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn fabric_of_isotropic_and_aligned_bonds() {
        let iso: Vec<f64> = (0..360).map(|k| (k as f64).to_radians()).collect();
        let f = bond_fabric(&iso).unwrap();
        assert!((f.n_max - 0.5).abs() < 1e-12 && (f.n_min - 0.5).abs() < 1e-12);
        assert!(f.deviator < 1e-12 && f.fourth_order < 1e-12);
        // All bonds along x: N = diag(1, 0), D_2 = diag(2, −2), |D_2| = 2.
        let f = bond_fabric(&[0.0, std::f64::consts::PI]).unwrap();
        assert!((f.n_max - 1.0).abs() < 1e-15 && f.n_min.abs() < 1e-15);
        assert!((f.deviator - 2.0).abs() < 1e-12, "{}", f.deviator);
    }
}
