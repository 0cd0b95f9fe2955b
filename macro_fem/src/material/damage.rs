//! A softening micropolar law: isotropic scalar damage of the deviatoric symmetric (shear)
//! part, driven by an equivalent shear strain that contains the curvature through l_b.
//!
//! T = (λ + μ) tr(ε̄) I + (1 − d) 2μ dev(sym ε̄) + 2μ_c skew ε̄,   M = D κ
//! (dev is the in-plane deviator; with d = 0 this is the linear law),
//! ε_eq² = (ε̄11 − ε̄22)² + (ε̄12 + ε̄21)² + l_b² |κ|²   (= γ² in simple shear γ),
//! d = d(k), k = max over the history of ε_eq (Kuhn–Tucker: no damage growth on unloading).
//!
//! Only the deviatoric symmetric part softens. The bulk part stays, so a band cannot open or
//! compact freely; a band that is isochoric has a tangential displacement jump and therefore a
//! macro-rotation. The skew (μ_c) and couple (D) stiffnesses stay too, so inside the band φ
//! must follow that rotation and the curvature energy of the transition keeps the band from
//! collapsing to one element row: its width scales with the coupling length c = l_b/N. With
//! l_b → 0 (D → 0) the law is local and the band width is set by the mesh. The consistent
//! tangent is non-symmetric while damage grows:
//! C_t = C_vol + (1 − d) C_dev + C_k − d′(k) (2μ dev ε̄) ⊗ ∂ε_eq/∂ε̄.

use super::{
    Formulation, GaussPointId, Kinematics, MAX_STRAIN, Material, MaterialError,
    MicropolarConstants, Response,
};

/// Damage evolution d(k) for k > k0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Softening {
    /// Linear stress–strain softening to zero at k_f: d = k_f (k − k0) / (k (k_f − k0)).
    Linear { k_f: f64 },
    /// Exponential: d = 1 − (k0/k) exp(−(k − k0)/(k_f − k0)).
    Exponential { k_f: f64 },
}

/// History of one Gauss point: the largest equivalent strain so far and the damage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DamageState {
    pub k: f64,
    pub d: f64,
}

/// The micropolar damage law (module docs).
pub struct MicropolarDamage {
    pub constants: MicropolarConstants,
    /// Damage threshold of ε_eq.
    pub k0: f64,
    pub softening: Softening,
    /// Upper bound of d, keeping a residual stiffness (e.g. 0.99).
    pub d_max: f64,
    /// Factor on k0 at a position (an imperfection that triggers localization); 1 = none.
    pub k0_factor: Box<dyn Fn([f64; 2]) -> f64 + Send + Sync>,
}

impl MicropolarDamage {
    /// d and d′ = ∂d/∂k at history variable k with threshold k0 (d capped at `d_max`, where
    /// d′ = 0).
    pub fn damage(&self, k: f64, k0: f64) -> (f64, f64) {
        if k <= k0 {
            return (0.0, 0.0);
        }
        let (d, dd) = match self.softening {
            Softening::Linear { k_f } => {
                let kf = k_f.max(k0 * (1.0 + 1e-12));
                if k >= kf {
                    (1.0, 0.0)
                } else {
                    let d = kf * (k - k0) / (k * (kf - k0));
                    (d, kf * k0 / (k * k * (kf - k0)))
                }
            }
            Softening::Exponential { k_f } => {
                let s = (k_f - k0).max(1e-300);
                let e = (-(k - k0) / s).exp();
                let d = 1.0 - k0 / k * e;
                (d, k0 / k * e * (1.0 / k + 1.0 / s))
            }
        };
        if d >= self.d_max {
            (self.d_max, 0.0)
        } else {
            (d, dd)
        }
    }
}

/// ε_eq of the module docs for the micropolar strain vector `e` and l_b² = `lb2`.
fn equivalent_strain(e: &[f64; MAX_STRAIN], lb2: f64) -> f64 {
    ((e[0] - e[1]).powi(2) + (e[2] + e[3]).powi(2) + lb2 * (e[4].powi(2) + e[5].powi(2))).sqrt()
}

impl Material for MicropolarDamage {
    type State = DamageState;

    fn formulation(&self) -> Formulation {
        Formulation::Micropolar
    }

    fn initial_state(&self, _gp: &GaussPointId) -> DamageState {
        DamageState::default()
    }

    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &DamageState,
        trial: &mut DamageState,
    ) -> Result<Response, MaterialError> {
        let mut e = [0.0; MAX_STRAIN];
        if kin.strain(&mut e) != 6 {
            return Err(MaterialError(
                "the micropolar damage law needs micropolar kinematics".into(),
            ));
        }
        if !e[..6].iter().all(|x| x.is_finite()) {
            return Err(MaterialError(format!("non-finite strain {:?}", &e[..6])));
        }
        let c = &self.constants;
        let lb2 = c.d / (4.0 * c.mu);
        let (l, m, mc) = (c.lambda, c.mu, c.mu_c);
        // Deviatoric symmetric stress S = 2μ dev(sym ε̄) (the damaged part) and the bulk part.
        let es = 0.5 * (e[2] + e[3]);
        let tr = e[0] + e[1];
        let kb = l + m;
        let s = [
            m * (e[0] - e[1]),
            m * (e[1] - e[0]),
            2.0 * m * es,
            2.0 * m * es,
        ];
        let sk = mc * (e[2] - e[3]);
        let eq = equivalent_strain(&e, lb2);
        let k0 = self.k0 * (self.k0_factor)(gp.x);
        let loading = eq > committed.k && eq > k0;
        trial.k = committed.k.max(eq);
        let (d, dd) = self.damage(trial.k, k0);
        trial.d = d.max(committed.d);
        let d = trial.d;
        let mut r = Response::zero(6);
        r.stress[..4].copy_from_slice(&[
            kb * tr + (1.0 - d) * s[0],
            kb * tr + (1.0 - d) * s[1],
            (1.0 - d) * s[2] + sk,
            (1.0 - d) * s[3] - sk,
        ]);
        r.stress[4] = c.d * e[4];
        r.stress[5] = c.d * e[5];
        let mut ct = [0.0; 36];
        c.tangent(&mut ct);
        // C = C_vol + C_dev + C_k; only C_dev is scaled by (1 − d).
        let cs: [[f64; 4]; 4] = [
            [m, -m, 0.0, 0.0],
            [-m, m, 0.0, 0.0],
            [0.0, 0.0, m, m],
            [0.0, 0.0, m, m],
        ];
        for i in 0..4 {
            for j in 0..4 {
                ct[i * 6 + j] -= d * cs[i][j];
            }
        }
        if loading && dd > 0.0 && eq > 0.0 {
            let g = [
                (e[0] - e[1]) / eq,
                -(e[0] - e[1]) / eq,
                (e[2] + e[3]) / eq,
                (e[2] + e[3]) / eq,
                lb2 * e[4] / eq,
                lb2 * e[5] / eq,
            ];
            for i in 0..4 {
                for j in 0..6 {
                    ct[i * 6 + j] -= dd * s[i] * g[j];
                }
            }
        }
        r.tangent[..36].copy_from_slice(&ct);
        let w_s = 0.5 * (s[0] * e[0] + s[1] * e[1] + s[2] * es * 2.0);
        r.energy_density =
            (1.0 - d) * w_s + 0.5 * sk * (e[2] - e[3]) + 0.5 * c.d * (e[4] * e[4] + e[5] * e[5]);
        Ok(r)
    }

    fn symmetric_tangent(&self) -> bool {
        false
    }

    /// At a point on its damage surface (ε_eq = k > k0) the tangent of continued loading: the
    /// consistent tangent of the module docs with the d′ term, evaluated from an undamaged
    /// history (k is then set by ε_eq, d = d(ε_eq) is the committed damage). Elsewhere, the
    /// elastic or unloading (secant) tangent of [`Material::evaluate`].
    fn bifurcation_response(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &DamageState,
    ) -> Result<Response, MaterialError> {
        let mut e = [0.0; MAX_STRAIN];
        kin.strain(&mut e);
        let lb2 = self.constants.d / (4.0 * self.constants.mu);
        let eq = equivalent_strain(&e, lb2);
        let on_surface = eq >= committed.k && eq > self.k0 * (self.k0_factor)(gp.x);
        let from = if on_surface {
            DamageState::default()
        } else {
            *committed
        };
        let mut scratch = from;
        self.evaluate(gp, kin, &from, &mut scratch)
    }

    /// T = C_s(d) ε̄, M = D κ with C_s = C_vol + (1 − d) C_dev + C_skew symmetric.
    fn secant_unloading(&self) -> bool {
        true
    }

    fn history_names(&self) -> Vec<&'static str> {
        vec!["damage", "kappa_eq"]
    }

    fn history_values(&self, state: &DamageState, out: &mut Vec<f64>) {
        out.push(state.d);
        out.push(state.k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(softening: Softening) -> MicropolarDamage {
        MicropolarDamage {
            constants: MicropolarConstants::from_engineering(1.0, 0.2, 0.5, 0.1),
            k0: 1e-3,
            softening,
            d_max: 0.99,
            k0_factor: Box::new(|_| 1.0),
        }
    }

    const GP: GaussPointId = GaussPointId {
        element: 0,
        element_id: 1,
        point: 0,
        index: 0,
        x: [0.0; 2],
    };

    /// The consistent tangent equals central differences of the stress (while loading).
    #[test]
    fn consistent_tangent_matches_finite_differences() {
        for soft in [
            Softening::Linear { k_f: 1e-2 },
            Softening::Exponential { k_f: 5e-3 },
        ] {
            let m = law(soft);
            let committed = DamageState { k: 1.5e-3, d: 0.0 };
            let h = [[1.1e-3, 1.9e-3], [-0.4e-3, -0.7e-3]];
            let base = Kinematics::Micropolar {
                h,
                phi: 2e-4,
                kappa: [3e-3, -1e-3],
            };
            let mut st = DamageState::default();
            let r = m.evaluate(&GP, &base, &committed, &mut st).unwrap();
            assert!(st.d > 0.0 && st.k > committed.k);
            let mut e0 = [0.0; MAX_STRAIN];
            base.strain(&mut e0);
            let kin_of = |e: &[f64; MAX_STRAIN]| Kinematics::Micropolar {
                h: [[e[0], e[2]], [e[3], e[1]]],
                phi: 0.0,
                kappa: [e[4], e[5]],
            };
            let step = 1e-8;
            for j in 0..6 {
                let (mut ep, mut em) = (e0, e0);
                ep[j] += step;
                em[j] -= step;
                let rp = m.evaluate(&GP, &kin_of(&ep), &committed, &mut st).unwrap();
                let rm = m.evaluate(&GP, &kin_of(&em), &committed, &mut st).unwrap();
                for i in 0..6 {
                    let fd = (rp.stress[i] - rm.stress[i]) / (2.0 * step);
                    let scale = 1.0;
                    assert!(
                        (fd - r.c(i, j)).abs() < 1e-6 * scale,
                        "{soft:?} C[{i}][{j}] = {} vs fd {fd}",
                        r.c(i, j)
                    );
                }
            }
        }
    }

    #[test]
    fn unloading_is_secant_and_damage_never_heals() {
        let m = law(Softening::Linear { k_f: 1e-2 });
        let d = m.damage(4e-3, 1e-3).0;
        let committed = DamageState { k: 4e-3, d };
        let small = Kinematics::Micropolar {
            h: [[0.0, 1e-3], [0.0, 0.0]],
            phi: 0.0,
            kappa: [0.0; 2],
        };
        let mut st = DamageState::default();
        let r = m.evaluate(&GP, &small, &committed, &mut st).unwrap();
        assert_eq!(st, committed);
        // Secant: T12 = (1 − d) μ γ + μ_c γ.
        let k = m.constants;
        let expect = (1.0 - d) * k.mu * 1e-3 + k.mu_c * 1e-3;
        assert!((r.stress[2] - expect).abs() < 1e-15);
    }

    /// At a committed state on the damage surface the bifurcation tangent is the loading one
    /// the solver used in the step that reached it (with the d′ term); below the surface it is
    /// the secant one of `evaluate`.
    #[test]
    fn the_bifurcation_tangent_continues_loading_on_the_surface_only() {
        let m = law(Softening::Exponential { k_f: 5e-3 });
        let kin = Kinematics::Micropolar {
            h: [[1.1e-3, 1.9e-3], [-0.4e-3, -0.7e-3]],
            phi: 2e-4,
            kappa: [3e-3, -1e-3],
        };
        let before = DamageState { k: 1.5e-3, d: 0.0 };
        let mut reached = DamageState::default();
        let loading = m.evaluate(&GP, &kin, &before, &mut reached).unwrap();
        assert!(reached.k > before.k && reached.d > 0.0);
        let b = m.bifurcation_response(&GP, &kin, &reached).unwrap();
        for i in 0..36 {
            assert!(
                (b.tangent[i] - loading.tangent[i]).abs()
                    <= 1e-15 * loading.tangent[i].abs().max(1.0),
                "C[{i}]: {} vs {}",
                b.tangent[i],
                loading.tangent[i]
            );
        }
        // Its own evaluate at the committed state is the secant tangent, which differs.
        let mut st = reached;
        let secant = m.evaluate(&GP, &kin, &reached, &mut st).unwrap();
        assert!((0..36).any(|i| (secant.tangent[i] - loading.tangent[i]).abs() > 1e-3));
        // Below the surface (a smaller strain), the bifurcation tangent is the secant one.
        let small = Kinematics::Micropolar {
            h: [[0.5e-3, 0.0], [0.0, 0.0]],
            phi: 0.0,
            kappa: [0.0; 2],
        };
        let mut st = reached;
        let sec = m.evaluate(&GP, &small, &reached, &mut st).unwrap();
        let b = m.bifurcation_response(&GP, &small, &reached).unwrap();
        assert_eq!(b.tangent, sec.tangent);
    }
}
