//! The simplified isotropic strain-gradient elasticity of Altan & Aifantis (1992), Ru &
//! Aifantis (1993) (reference-solutions.md §4.1), plane strain:
//!
//! W = ½λ(tr ε)² + μ ε:ε + l² [½λ |∇ tr ε|² + μ ∇ε ⋮ ∇ε]
//!   = ½ ε:τ + ½ l² Σ_k ∂_kε : ∂_kτ,        τ = λ tr ε I + 2με,
//!
//! written in the second-gradient kinematics of the `Material` trait (module docs of
//! `material`): ε = sym H, ∂_k ε_ij = ½(G_ijk + G_jik) with G_ijk = ∂_j∂_k u_i. The stresses
//! are T = τ (the Cauchy-type stress conjugate to H, symmetric here) and the double stress
//! conjugate to G, Q_ijk = ∂W/∂G_ijk = ½ l² (∂_k τ_ij + ∂_j τ_ik), symmetric in j, k. In
//! Mindlin's Form II notation (reference §4.1) μ_kij = l² ∂_k τ_ij and Q_ijk = ½(μ_kij + μ_jik);
//! the total (equilibrium) stress is σ = T − div Q, i.e. σ_ij = τ_ij − ∂_k Q_ijk, and with
//! ψ = ∇u exactly this is τ − l²Δτ (the bulk equation (1 − l²Δ)[μΔu + (λ+μ)∇div u] + f = 0).
//! In Mindlin's Form-I coefficients this is a1 = a3 = 0, a2 = λl²/2, a4 = a5 = μl²/2, and
//! both internal lengths equal l.
//!
//! The law is linear: its tangent is computed once, column by column from unit strains.

use super::{Formulation, GaussPointId, Kinematics, MAX_STRAIN, Material, MaterialError, Response};

/// λ, μ (plane strain) and the internal length l of the simplified gradient law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientConstants {
    pub lambda: f64,
    pub mu: f64,
    pub l: f64,
}

impl GradientConstants {
    /// From E, ν (plane strain λ = Eν/((1+ν)(1−2ν)), μ = E/(2(1+ν))) and l. The caller
    /// validates −1 < ν < ½, E > 0, l > 0.
    pub fn from_engineering(e: f64, nu: f64, l: f64) -> Self {
        GradientConstants {
            lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            mu: e / (2.0 * (1.0 + nu)),
            l,
        }
    }

    /// The plane-strain modulus of uniaxial strain, λ + 2μ.
    pub fn p_modulus(&self) -> f64 {
        self.lambda + 2.0 * self.mu
    }

    /// Stress vector and energy density of the strain vector `e` (module docs).
    pub fn response(&self, e: &[f64]) -> ([f64; MAX_STRAIN], f64) {
        let (lam, mu, l2) = (self.lambda, self.mu, self.l * self.l);
        let eps = [[e[0], 0.5 * (e[2] + e[3])], [0.5 * (e[2] + e[3]), e[1]]];
        let tr = eps[0][0] + eps[1][1];
        let mut tau = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                tau[i][j] = 2.0 * mu * eps[i][j] + if i == j { lam * tr } else { 0.0 };
            }
        }
        let g = Kinematics::g_tensor(&e[4..10]);
        // ∂_k ε_ij and ∂_k τ_ij.
        let mut de = [[[0.0; 2]; 2]; 2];
        let mut dt = [[[0.0; 2]; 2]; 2];
        for k in 0..2 {
            let dtr = g[0][0][k] + g[1][1][k];
            for i in 0..2 {
                for j in 0..2 {
                    de[k][i][j] = 0.5 * (g[i][j][k] + g[j][i][k]);
                }
            }
            for i in 0..2 {
                for j in 0..2 {
                    dt[k][i][j] = 2.0 * mu * de[k][i][j] + if i == j { lam * dtr } else { 0.0 };
                }
            }
        }
        let mut s = [0.0; MAX_STRAIN];
        s[0] = tau[0][0];
        s[1] = tau[1][1];
        s[2] = tau[0][1];
        s[3] = tau[1][0];
        for i in 0..2 {
            let q = |j: usize, k: usize| 0.5 * l2 * (dt[k][i][j] + dt[j][i][k]);
            s[4 + 3 * i] = q(0, 0);
            s[5 + 3 * i] = q(0, 1);
            s[6 + 3 * i] = q(1, 1);
        }
        let mut w = 0.0;
        for i in 0..2 {
            for j in 0..2 {
                w += 0.5 * eps[i][j] * tau[i][j];
                for k in 0..2 {
                    w += 0.5 * l2 * de[k][i][j] * dt[k][i][j];
                }
            }
        }
        (s, w)
    }
}

/// The linear simplified gradient-elastic law (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientElastic {
    pub k: GradientConstants,
    c: [f64; MAX_STRAIN * MAX_STRAIN],
}

impl GradientElastic {
    pub fn new(k: GradientConstants) -> Self {
        let mut c = [0.0; MAX_STRAIN * MAX_STRAIN];
        for col in 0..10 {
            let mut e = [0.0; 10];
            e[col] = 1.0;
            let (s, _) = k.response(&e);
            for row in 0..10 {
                c[row * 10 + col] = s[row];
            }
        }
        GradientElastic { k, c }
    }

    /// The constant tangent ∂s/∂e (10 × 10, row-major).
    pub fn tangent(&self) -> &[f64] {
        &self.c[..100]
    }
}

impl Material for GradientElastic {
    type State = ();

    fn formulation(&self) -> Formulation {
        Formulation::Gradient
    }

    fn initial_state(&self, _gp: &GaussPointId) {}

    fn evaluate(
        &self,
        _gp: &GaussPointId,
        kin: &Kinematics,
        _committed: &(),
        _trial: &mut (),
    ) -> Result<Response, MaterialError> {
        let mut e = [0.0; MAX_STRAIN];
        if kin.strain(&mut e) != 10 {
            return Err(MaterialError(
                "the gradient-elastic law needs second-gradient kinematics".into(),
            ));
        }
        if !e.iter().all(|x| x.is_finite()) {
            return Err(MaterialError(format!("non-finite strain {e:?}")));
        }
        let mut r = Response::zero(10);
        r.tangent[..100].copy_from_slice(&self.c[..100]);
        let w = Formulation::Gradient.work_weights();
        let mut energy = 0.0;
        for i in 0..10 {
            let s: f64 = (0..10).map(|j| self.c[i * 10 + j] * e[j]).sum();
            r.stress[i] = s;
            energy += 0.5 * w[i] * s * e[i];
        }
        r.energy_density = energy;
        Ok(r)
    }

    fn is_linear(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strain(seed: u64) -> [f64; 10] {
        let mut e = [0.0; 10];
        let mut x = seed as f64;
        for v in &mut e {
            x = (x * 12.9898 + 78.233).sin() * 43758.5453;
            *v = x - x.floor() - 0.5;
        }
        e
    }

    /// The stress vector is the weighted gradient of W (w_k s_k = ∂W/∂e_k, the work
    /// convention of the trait), checked by central differences of the energy; w∘C is
    /// symmetric; and Q matches ½ l²(∂_kτ_ij + ∂_jτ_ik) for a pure-gradient state.
    #[test]
    fn stress_is_the_weighted_energy_gradient_and_the_hessian_is_symmetric() {
        let k = GradientConstants::from_engineering(2.6, 0.3, 0.7);
        let m = GradientElastic::new(k);
        let w = Formulation::Gradient.work_weights();
        for seed in 1..6 {
            let e = strain(seed);
            let (s, _) = k.response(&e);
            for i in 0..10 {
                let d = 1e-6;
                let (mut ep, mut em) = (e, e);
                ep[i] += d;
                em[i] -= d;
                let fd = (k.response(&ep).1 - k.response(&em).1) / (2.0 * d);
                // Quadratic energy: central differences are exact up to round-off ~1e-10.
                assert!(
                    (fd - w[i] * s[i]).abs() < 1e-8,
                    "{i}: {fd} vs {}",
                    w[i] * s[i]
                );
            }
        }
        let c = m.tangent();
        for i in 0..10 {
            for j in 0..10 {
                assert!((w[i] * c[i * 10 + j] - w[j] * c[j * 10 + i]).abs() < 1e-12);
            }
        }
        // u_x = y²/2: G_xyy = 1, ∂_yτ_xy = μ; Q_xyy = l²μ, Q_yxy = ½ l²μ (reference §4.2:
        // R_x = n·n·Q = l²μ u″ on y = const).
        let mut e = [0.0; 10];
        e[6] = 1.0;
        let (s, _) = k.response(&e);
        let l2 = 0.49;
        assert!((s[6] - l2 * k.mu).abs() < 1e-14);
        assert!((s[8] - 0.5 * l2 * k.mu).abs() < 1e-14);
        for (i, v) in s.iter().enumerate() {
            if ![6, 8].contains(&i) {
                assert_eq!(*v, 0.0, "{i}");
            }
        }
    }
}
