//! Linear micropolar laws fitted to (strain, stress) samples: the regression behind methods 1
//! (RVE probes) and 4 (control volume).
//!
//! A sample is `(ε̄, κ, T, M)` with the DESIGN.md orderings ε̄ = (ε̄11, ε̄22, ε̄12, ε̄21),
//! T = (T11, T22, T12, T21). The isotropic law T = λ tr(ε̄) I + (μ+μ_c) ε̄ + (μ−μ_c) ε̄ᵀ,
//! M = D κ is linear in its moduli, and its stress and couple parts share no modulus, so
//! (λ, μ, μ_c) come from the T rows and D from the M rows, two constrained linear least
//! squares ([`super::fit::constrained_lsq`]) with μ > 0, λ + μ > 0, μ_c ≥ 0 and D ≥ 0.
//! Each part's residual variance is estimated from its own misfit (the covariance is block
//! diagonal).
//!
//! The general (anisotropic) linear law T = C ε̄, M = B κ (4×4 and 2×2, 20 moduli) is fitted
//! too, by plain least squares; [`Anisotropy`] compares it with the isotropic fit.

use super::fit::{Constraints, Fit, FitError, constrained_lsq};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix4};

/// One (kinematics, stress) sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// ε̄ = (ε̄11, ε̄22, ε̄12, ε̄21).
    pub strain: [f64; 4],
    pub kappa: [f64; 2],
    /// T = (T11, T22, T12, T21).
    pub stress: [f64; 4],
    pub couple: [f64; 2],
}

/// The isotropic fit: (λ, μ, μ_c) from the stresses, D from the couple stresses.
#[derive(Debug, Clone, PartialEq)]
pub struct IsotropicFit {
    pub stress: Fit,
    pub couple: Fit,
}

impl IsotropicFit {
    /// (λ, μ, μ_c, D).
    pub fn moduli(&self) -> [f64; 4] {
        let t = &self.stress.theta;
        [t[0], t[1], t[2], self.couple.theta[0]]
    }

    /// The block-diagonal 4×4 covariance of (λ, μ, μ_c, D) and the smaller of the two
    /// degrees of freedom (conservative t quantile), or None if a block is singular.
    pub fn covariance(&self) -> (Option<DMatrix<f64>>, usize) {
        let dof = self.stress.dof.min(self.couple.dof);
        match (&self.stress.covariance, &self.couple.covariance) {
            (Some(a), Some(b)) => {
                let mut c = DMatrix::zeros(4, 4);
                c.view_mut((0, 0), (3, 3)).copy_from(a);
                c[(3, 3)] = b[(0, 0)];
                (Some(c), dof)
            }
            _ => (None, dof),
        }
    }
}

/// The T rows of the isotropic law for strain e: T = A(e)·(λ, μ, μ_c).
fn stress_rows(e: &[f64; 4]) -> [[f64; 3]; 4] {
    let tr = e[0] + e[1];
    let (s, w) = (e[2] + e[3], e[2] - e[3]);
    [
        [tr, 2.0 * e[0], 0.0],
        [tr, 2.0 * e[1], 0.0],
        [0.0, s, w],
        [0.0, s, -w],
    ]
}

/// Fits the isotropic law (module docs). Needs at least 2 samples with strain and 1 with
/// curvature (and one spare datum per part for the uncertainty).
pub fn fit_isotropic(samples: &[Sample]) -> Result<IsotropicFit, FitError> {
    let n = samples.len();
    if n == 0 {
        return Err(FitError::Input("no samples".into()));
    }
    let ts = samples
        .iter()
        .flat_map(|s| s.stress)
        .fold(0.0f64, |a, x| a.max(x.abs()));
    let ms = samples
        .iter()
        .flat_map(|s| s.couple)
        .fold(0.0f64, |a, x| a.max(x.abs()));
    if !(ts > 0.0 && ms > 0.0 && ts.is_finite() && ms.is_finite()) {
        return Err(FitError::Input(
            "the samples need non-zero, finite stresses and couple stresses (probe both strain and curvature)".into(),
        ));
    }
    let mut a = DMatrix::zeros(4 * n, 3);
    let mut b = DVector::zeros(4 * n);
    for (k, s) in samples.iter().enumerate() {
        let rows = stress_rows(&s.strain);
        for i in 0..4 {
            for j in 0..3 {
                a[(4 * k + i, j)] = rows[i][j] / ts;
            }
            b[4 * k + i] = s.stress[i] / ts;
        }
    }
    let mu_floor = 1e-12 * ts;
    let c = Constraints::new()
        .lower(3, 1, mu_floor)
        .lower(3, 2, 0.0)
        .row(vec![-1.0, -1.0, 0.0], -mu_floor);
    let (x, active) = constrained_lsq(&a, &b, &c)?;
    let r: Vec<f64> = (&a * &x - &b).iter().copied().collect();
    let stress = Fit::at(x.iter().copied().collect(), &a, r, active, 1);
    let mut am = DMatrix::zeros(2 * n, 1);
    let mut bm = DVector::zeros(2 * n);
    for (k, s) in samples.iter().enumerate() {
        for j in 0..2 {
            am[(2 * k + j, 0)] = s.kappa[j] / ms;
            bm[2 * k + j] = s.couple[j] / ms;
        }
    }
    let (xm, active_m) = constrained_lsq(&am, &bm, &Constraints::new().lower(1, 0, 0.0))?;
    let rm: Vec<f64> = (&am * &xm - &bm).iter().copied().collect();
    let couple = Fit::at(vec![xm[0]], &am, rm, active_m, 1);
    Ok(IsotropicFit { stress, couple })
}

/// The general linear law T = C ε̄, M = B κ by least squares (module docs), or None if the
/// samples do not span the strain (4) and curvature (2) spaces.
pub fn fit_general(samples: &[Sample]) -> Option<(Matrix4<f64>, Matrix2<f64>)> {
    let n = samples.len();
    let e = DMatrix::from_fn(n, 4, |k, j| samples[k].strain[j]);
    let t = DMatrix::from_fn(n, 4, |k, j| samples[k].stress[j]);
    let kap = DMatrix::from_fn(n, 2, |k, j| samples[k].kappa[j]);
    let m = DMatrix::from_fn(n, 2, |k, j| samples[k].couple[j]);
    // T_k = C e_k for every k  ⇔  t = e Cᵀ.
    let solve = |x: &DMatrix<f64>, y: &DMatrix<f64>| {
        let xtx = x.transpose() * x;
        let svd = xtx.clone().svd(false, false);
        if svd.singular_values.min() <= 1e-12 * svd.singular_values.max() {
            return None;
        }
        xtx.cholesky().map(|ch| ch.solve(&(x.transpose() * y)))
    };
    let ct = solve(&e, &t)?;
    let bt = solve(&kap, &m)?;
    let c = Matrix4::from_fn(|i, j| ct[(j, i)]);
    let b = Matrix2::from_fn(|i, j| bt[(j, i)]);
    Some((c, b))
}

/// The isotropic 4×4 stress tangent of (λ, μ, μ_c) in the ε̄ ordering of the module docs.
pub fn isotropic_matrix(lambda: f64, mu: f64, mu_c: f64) -> Matrix4<f64> {
    Matrix4::new(
        lambda + 2.0 * mu,
        lambda,
        0.0,
        0.0,
        lambda,
        lambda + 2.0 * mu,
        0.0,
        0.0,
        0.0,
        0.0,
        mu + mu_c,
        mu - mu_c,
        0.0,
        0.0,
        mu - mu_c,
        mu + mu_c,
    )
}

/// How far a general linear law is from isotropy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anisotropy {
    /// ‖C − C_iso‖_F / ‖C‖_F (the stress part; C_iso the isotropic fit).
    pub stress_index: f64,
    /// ‖B − D I‖_F / ‖B‖_F (the couple part).
    pub couple_index: f64,
    /// Largest / smallest constrained (P-wave) modulus C'_1111(β) of the general law over the
    /// directions β (1° steps): 1 for an isotropic law.
    pub p_modulus_ratio: f64,
    /// The direction β (rad) of the largest C'_1111.
    pub p_modulus_max_dir: f64,
    /// Relative asymmetry of the general law's symmetric-shear coupling ‖C − Cᵀ‖/‖C‖ (a
    /// hyperelastic lattice gives a symmetric C; a large value flags noise).
    pub asymmetry: f64,
}

/// Directional constrained modulus: C'_1111(β) = n_i n_j C_ijkl n_k n_l with n = (cos β, sin β)
/// for the ε̄ ordering (11, 22, 12, 21).
pub fn directional_modulus(c: &Matrix4<f64>, beta: f64) -> f64 {
    let (s, co) = beta.sin_cos();
    // n⊗n in the ordering (11, 22, 12, 21).
    let nn = nalgebra::Vector4::new(co * co, s * s, co * s, s * co);
    nn.dot(&(c * nn))
}

/// Compares the general law (C, B) with the isotropic moduli (λ, μ, μ_c, D).
pub fn anisotropy(c: &Matrix4<f64>, b: &Matrix2<f64>, iso: [f64; 4]) -> Anisotropy {
    let ci = isotropic_matrix(iso[0], iso[1], iso[2]);
    let (mut pmax, mut pmin, mut dir) = (f64::NEG_INFINITY, f64::INFINITY, 0.0);
    for k in 0..180 {
        let beta = (k as f64).to_radians();
        let p = directional_modulus(c, beta);
        if p > pmax {
            pmax = p;
            dir = beta;
        }
        pmin = pmin.min(p);
    }
    Anisotropy {
        stress_index: (c - ci).norm() / c.norm(),
        couple_index: (b - Matrix2::identity() * iso[3]).norm() / b.norm(),
        p_modulus_ratio: pmax / pmin,
        p_modulus_max_dir: dir,
        asymmetry: (c - c.transpose()).norm() / c.norm(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(l: f64, m: f64, mc: f64, d: f64) -> Vec<Sample> {
        let c = isotropic_matrix(l, m, mc);
        let mut v = Vec::new();
        for k in 0..6 {
            let mut e = [0.0; 4];
            let mut kap = [0.0; 2];
            if k < 4 {
                e[k] = 1e-3;
            } else {
                kap[k - 4] = 1e-2;
            }
            let t = c * nalgebra::Vector4::from(e);
            v.push(Sample {
                strain: e,
                kappa: kap,
                stress: [t[0], t[1], t[2], t[3]],
                couple: [d * kap[0], d * kap[1]],
            });
        }
        // One mixed sample so that each part has a spare datum.
        let e = [1e-3, -2e-3, 0.5e-3, 1e-3];
        let t = c * nalgebra::Vector4::from(e);
        v.push(Sample {
            strain: e,
            kappa: [3e-3, -1e-3],
            stress: [t[0], t[1], t[2], t[3]],
            couple: [d * 3e-3, -d * 1e-3],
        });
        v
    }

    #[test]
    fn exact_isotropic_samples_are_recovered_and_isotropic() {
        let s = samples(500.0, 800.0, 300.0, 2.5);
        let f = fit_isotropic(&s).unwrap();
        for (a, b) in f.moduli().iter().zip([500.0, 800.0, 300.0, 2.5]) {
            assert!((a / b - 1.0).abs() < 1e-12, "{:?}", f.moduli());
        }
        let (c, b) = fit_general(&s).unwrap();
        let an = anisotropy(&c, &b, f.moduli());
        assert!(an.stress_index < 1e-12 && an.couple_index < 1e-12);
        assert!((an.p_modulus_ratio - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_negative_cosserat_modulus_is_clipped_to_the_bound() {
        // Data of a law with μ_c = −100 (inadmissible): the fit sits on μ_c = 0.
        let s = samples(500.0, 800.0, -100.0, 2.5);
        let f = fit_isotropic(&s).unwrap();
        assert!(f.moduli()[2].abs() < 1e-12, "{:?}", f.moduli());
        assert!(f.stress.active[1]);
    }
}

/// The general linear micropolar law `(T11, T22, T12, T21, M1, M2) = C (ε̄11, ε̄22, ε̄12, ε̄21,
/// κ1, κ2)` with a full 6 × 6 C (row-major): the condensed tangent of an RVE (a calibration
/// file's `tangent_6`), anisotropic and with the stress–couple coupling the RVE has. The
/// `model = "calibrated"`, `law = "anisotropic"` material of kind = "fem" scenes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneralMicropolar {
    pub c: [f64; 36],
}

impl macro_fem::material::Material for GeneralMicropolar {
    type State = ();

    fn formulation(&self) -> macro_fem::material::Formulation {
        macro_fem::material::Formulation::Micropolar
    }

    fn initial_state(&self, _gp: &macro_fem::material::GaussPointId) {}

    fn evaluate(
        &self,
        _gp: &macro_fem::material::GaussPointId,
        kin: &macro_fem::material::Kinematics,
        _committed: &(),
        _trial: &mut (),
    ) -> Result<macro_fem::material::Response, macro_fem::material::MaterialError> {
        use macro_fem::material::{MAX_STRAIN, MaterialError, Response};
        let mut e = [0.0; MAX_STRAIN];
        if kin.strain(&mut e) != 6 {
            return Err(MaterialError(
                "the micropolar law needs micropolar kinematics".into(),
            ));
        }
        if e.iter().any(|x| !x.is_finite()) {
            return Err(MaterialError("non-finite strain".into()));
        }
        let mut r = Response::zero(6);
        r.tangent[..36].copy_from_slice(&self.c);
        let mut w = 0.0;
        for i in 0..6 {
            let s: f64 = (0..6).map(|j| self.c[i * 6 + j] * e[j]).sum();
            r.stress[i] = s;
            w += 0.5 * s * e[i];
        }
        r.energy_density = w;
        Ok(r)
    }

    fn is_linear(&self) -> bool {
        true
    }
}
