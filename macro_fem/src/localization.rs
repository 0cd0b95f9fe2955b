//! Localization analysis of a material tangent: the acoustic tensor and the loss of its
//! ellipticity, the classical indicator of a shear band (Rudnicki and Rice 1975; for Cosserat
//! continua de Borst 1991, Iordache and Willam 1998).
//!
//! A stationary discontinuity across a line with unit normal n carries a jump of the
//! displacement gradient `[[∇u]] = g ⊗ n`; for a micropolar continuum the microrotation is
//! continuous and its gradient jumps as `[[κ]] = h n`. Continuity of the tractions
//! `t = T·n` (and of the couple traction `m = M·n`) across the line demands `Q(n) (g, h) = 0`
//! with the acoustic tensor, in the generalized vectors of [`crate::material`] (ε̄ jumps like
//! ∇u because φ is continuous):
//!
//! * `Q_ik = Σ_jl ∂T_ij/∂ε̄_kl n_j n_l` (i, k = 1, 2),
//! * `Q_i3 = Σ_jl ∂T_ij/∂κ_l n_j n_l`, `Q_3k = Σ_jl ∂M_j/∂ε̄_kl n_j n_l`,
//! * `Q_33 = Σ_jl ∂M_j/∂κ_l n_j n_l`.
//!
//! A band can form along the line of normal n once `det Q(n) ≤ 0`. For the isotropic laws of
//! [`crate::material::elastic`], `det Q = (λ + 2μ)(μ + μ_c) D` for every n (classical:
//! `(λ + 2μ) μ`). The classical and the second-gradient formulation use the 2 × 2 block of
//! `∂T/∂H` (for second gradient this is the first-gradient part; its double stress keeps
//! the band width finite, it does not change where the first-gradient part loses
//! ellipticity).
//!
//! The indicator [`scan`] measures `det Q(n)` against a reference tangent (the elastic one),
//! `r(n) = det Q(n) / det Q_ref(n)`: 1 in the reference state, ≤ 0 where a band may form, and
//! free of units and of the elastic anisotropy. Its minimum over the normals and the normal
//! that attains it are what the Gauss-point output reports.
//!
//! The indicator tests the tangent it is given. For the event-driven FE² path that is the
//! exact tangent of the piecewise-linear beam RVE between bond failures (the elastic tangent
//! of the damaged lattice): it measures how much acoustic stiffness the failures took, and
//! along which normal, but stays > 0 because the softening is in the events. A law whose
//! tangent at its own committed state is the unloading (secant) one — the damage law of
//! [`crate::material::damage`] — would need its loading-branch tangent for a bifurcation
//! analysis; the indicator is not wired to it.

use crate::material::Formulation;

/// The strain- (and stress-) vector index of the tensor component `(i, j)`: 11, 22, 12, 21.
const IJ: [[usize; 2]; 2] = [[0, 2], [3, 1]];

/// The acoustic tensor `Q(n)` of the tangent `c` (row-major `n_strain × n_strain` of the
/// formulation, module docs) for the unit normal `n`, and its size (2 or 3).
pub fn acoustic_tensor(formulation: Formulation, c: &[f64], n: [f64; 2]) -> ([[f64; 3]; 3], usize) {
    let stride = formulation.n_strain();
    let at = |row: usize, col: usize| c[row * stride + col];
    let mut q = [[0.0; 3]; 3];
    for i in 0..2 {
        for k in 0..2 {
            for j in 0..2 {
                for l in 0..2 {
                    q[i][k] += at(IJ[i][j], IJ[k][l]) * n[j] * n[l];
                }
            }
        }
    }
    if formulation != Formulation::Micropolar {
        return (q, 2);
    }
    for i in 0..2 {
        for j in 0..2 {
            for l in 0..2 {
                q[i][2] += at(IJ[i][j], 4 + l) * n[j] * n[l];
                q[2][i] += at(4 + j, IJ[i][l]) * n[j] * n[l];
            }
        }
    }
    for j in 0..2 {
        for l in 0..2 {
            q[2][2] += at(4 + j, 4 + l) * n[j] * n[l];
        }
    }
    (q, 3)
}

/// `det Q(n)` of [`acoustic_tensor`].
pub fn acoustic_determinant(formulation: Formulation, c: &[f64], n: [f64; 2]) -> f64 {
    let (q, size) = acoustic_tensor(formulation, c, n);
    if size == 2 {
        q[0][0] * q[1][1] - q[0][1] * q[1][0]
    } else {
        q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1])
            - q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0])
            + q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0])
    }
}

/// The unit normal at `deg` degrees from the x axis.
pub fn normal(deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [c, s]
}

/// The result of [`scan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Localization {
    /// `min_n det Q(n) / det Q_ref(n)`: 1 for the reference tangent, ≤ 0 once a band may form.
    pub ratio: f64,
    /// The normal of the minimum, in degrees from the x axis, in [0°, 180°).
    pub normal_deg: f64,
}

impl Localization {
    /// The angle of the band line (perpendicular to the normal) to the y axis, in [0°, 90°]:
    /// 0° for a band along y, 90° for one along x.
    pub fn band_angle_to_y_deg(&self) -> f64 {
        // The band line is at normal + 90° from x, i.e. at `normal_deg` from y.
        let a = self.normal_deg.rem_euclid(180.0);
        a.min(180.0 - a)
    }
}

/// Why [`scan`] has no answer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LocalizationError {
    #[error(
        "the reference tangent is not strongly elliptic: det Q_ref = {det:.3e} at the normal {normal_deg}°"
    )]
    Reference { det: f64, normal_deg: f64 },
    #[error("the tangent is not finite")]
    NotFinite,
}

/// Number of normals sampled on [0°, 180°) before the minimum is refined. `det Q(n)` is a
/// trigonometric polynomial of degree ≤ 6 in the normal's angle (degree 4 for 2 × 2), and so
/// is the reference's, so 2° resolve every minimum of their ratio.
const SAMPLES: usize = 90;

/// The minimum over the normals of `r(n) = det Q(n) / det Q_ref(n)` (module docs) for the
/// tangent `c` against the reference tangent `reference`: sampled every 2° and refined by a
/// golden-section search on the sample's neighbourhood (to 1e-6°). Ties go to the smallest
/// angle, so the result is a function of the tangents alone.
pub fn scan(
    formulation: Formulation,
    c: &[f64],
    reference: &[f64],
) -> Result<Localization, LocalizationError> {
    let len = formulation.n_strain().pow(2);
    if c[..len]
        .iter()
        .chain(&reference[..len])
        .any(|x| !x.is_finite())
    {
        return Err(LocalizationError::NotFinite);
    }
    let ratio = |deg: f64| -> Result<f64, LocalizationError> {
        let n = normal(deg);
        let r = acoustic_determinant(formulation, reference, n);
        if r.is_nan() || r <= 0.0 {
            return Err(LocalizationError::Reference {
                det: r,
                normal_deg: deg,
            });
        }
        Ok(acoustic_determinant(formulation, c, n) / r)
    };
    let step = 180.0 / SAMPLES as f64;
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..SAMPLES {
        let deg = k as f64 * step;
        let r = ratio(deg)?;
        if r < best.0 {
            best = (r, deg);
        }
    }
    // Golden section on [θ − step, θ + step]; the ratio is periodic in 180°.
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (best.1 - step, best.1 + step);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (ratio(x1)?, ratio(x2)?);
    while b - a > 1e-6 {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = ratio(x1)?;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = ratio(x2)?;
        }
    }
    let (r, deg) = if f1 <= f2 { (f1, x1) } else { (f2, x2) };
    let (ratio, deg) = if r < best.0 { (r, deg) } else { best };
    Ok(Localization {
        ratio,
        normal_deg: deg.rem_euclid(180.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MicropolarConstants;

    fn isotropic(n_c: f64) -> (MicropolarConstants, [f64; 36]) {
        let k = MicropolarConstants::from_engineering(30.0, 0.2, n_c, 0.1);
        let mut c = [0.0; 36];
        k.tangent(&mut c);
        (k, c)
    }

    /// The 4 × 4 classical block of a 6 × 6 micropolar tangent.
    fn classical(c6: &[f64; 36]) -> [f64; 16] {
        std::array::from_fn(|p| c6[(p / 4) * 6 + p % 4])
    }

    #[test]
    fn isotropic_laws_have_the_closed_form_determinant_at_every_normal() {
        let (k, c) = isotropic(0.5);
        let c4 = classical(&isotropic(0.0).1);
        let (l, m, mc, d) = (k.lambda, k.mu, k.mu_c, k.d);
        for deg in [0.0, 17.0, 45.0, 90.0, 133.3] {
            let n = normal(deg);
            let det = acoustic_determinant(Formulation::Micropolar, &c, n);
            let want = (l + 2.0 * m) * (m + mc) * d;
            assert!((det - want).abs() < 1e-12 * want, "{deg}: {det} vs {want}");
            let det = acoustic_determinant(Formulation::Classical, &c4, n);
            let want = (l + 2.0 * m) * m;
            assert!((det - want).abs() < 1e-12 * want, "{deg}: {det} vs {want}");
        }
        let s = scan(Formulation::Micropolar, &c, &c).unwrap();
        assert!((s.ratio - 1.0).abs() < 1e-14, "{s:?}");
    }

    #[test]
    fn the_index_convention_is_t_dot_n() {
        // Only T11/ε̄11, T22/ε̄22, T12/ε̄12 (= a) and T21/ε̄21 (= b): with t_i = T_ij n_j and
        // [[ε̄_kl]] = g_k n_l, Q = diag(n1² + a n2², b n1² + n2²).
        let (a, b) = (3.0, 7.0);
        let mut c = [0.0; 16];
        c[0] = 1.0;
        c[5] = 1.0;
        c[10] = a;
        c[15] = b;
        let det = |deg| acoustic_determinant(Formulation::Classical, &c, normal(deg));
        assert!((det(90.0) - a).abs() < 1e-14);
        assert!((det(0.0) - b).abs() < 1e-14);
    }

    /// `C − s ⊗ s / k` with `s = C:(g₀ ⊗ n₀)` and `k = (g₀ ⊗ n₀):C:(g₀ ⊗ n₀)` in the ε̄
    /// block: singular along n₀ with the jump g₀, and `r(n) = 1 − vᵀ Q_e(n)⁻¹ v / k` with
    /// `v_i = Σ_j s_ij n_j`, which is ≥ 0 (Cauchy–Schwarz in the C-inner product) and 0 only
    /// at ±n₀.
    fn rank_one_softened(c: &[f64; 36], n0: [f64; 2], g0: [f64; 2]) -> [f64; 36] {
        let mut jump = [0.0; 6];
        for k in 0..2 {
            for l in 0..2 {
                jump[IJ[k][l]] = g0[k] * n0[l];
            }
        }
        let s: [f64; 6] = std::array::from_fn(|r| (0..6).map(|q| c[r * 6 + q] * jump[q]).sum());
        let kk: f64 = (0..6).map(|r| jump[r] * s[r]).sum();
        std::array::from_fn(|p| c[p] - s[p / 6] * s[p % 6] / kk)
    }

    #[test]
    fn a_rank_one_softening_loses_ellipticity_exactly_at_its_normal() {
        let (_, ce) = isotropic(0.4);
        for (deg0, gdeg) in [(30.0, 75.0), (90.0, 90.0), (151.0, 10.0), (4.0, 94.0)] {
            let n0 = normal(deg0);
            let g0 = normal(gdeg);
            let c = rank_one_softened(&ce, n0, g0);
            let s = scan(Formulation::Micropolar, &c, &ce).unwrap();
            let d = (s.normal_deg - deg0).rem_euclid(180.0);
            assert!(d.min(180.0 - d) < 1e-5, "{deg0}: {s:?}");
            assert!(s.ratio.abs() < 1e-10, "{deg0}: {s:?}");
            // Elsewhere the ratio is the closed form and positive.
            for deg in [deg0 + 20.0, deg0 + 90.0, deg0 + 135.0] {
                let n = normal(deg);
                let (qe, _) = acoustic_tensor(Formulation::Micropolar, &ce, n);
                let mut jump = [0.0; 6];
                for k in 0..2 {
                    for l in 0..2 {
                        jump[IJ[k][l]] = g0[k] * n0[l];
                    }
                }
                let sv: [f64; 6] =
                    std::array::from_fn(|r| (0..6).map(|q| ce[r * 6 + q] * jump[q]).sum());
                let kk: f64 = (0..6).map(|r| jump[r] * sv[r]).sum();
                let v: [f64; 2] =
                    std::array::from_fn(|i| (0..2).map(|j| sv[IJ[i][j]] * n[j]).sum::<f64>());
                // The ε̄ block does not couple to κ here, so Q_e⁻¹ is that of its 2 × 2 block.
                let det2 = qe[0][0] * qe[1][1] - qe[0][1] * qe[1][0];
                let inv = [
                    [qe[1][1] / det2, -qe[0][1] / det2],
                    [-qe[1][0] / det2, qe[0][0] / det2],
                ];
                let vav: f64 = (0..2)
                    .map(|i| (0..2).map(|k| v[i] * inv[i][k] * v[k]).sum::<f64>())
                    .sum();
                let want = 1.0 - vav / kk;
                let got = acoustic_determinant(Formulation::Micropolar, &c, n)
                    / acoustic_determinant(Formulation::Micropolar, &ce, n);
                assert!((got - want).abs() < 1e-12, "{deg}: {got} vs {want}");
                assert!(got > 1e-3, "{deg}: {got}");
            }
        }
    }

    /// `C'` of the tangent `c` in axes turned by `alpha` (ε̄, T second-order tensors; κ, M
    /// vectors; φ a scalar).
    fn rotated(c: &[f64; 36], alpha: f64) -> [f64; 36] {
        let (s, co) = alpha.to_radians().sin_cos();
        let r = [[co, -s], [s, co]];
        // The 6 × 6 transformation P with e' = P e.
        let mut p = [[0.0; 6]; 6];
        for i in 0..2 {
            for j in 0..2 {
                for a in 0..2 {
                    for b in 0..2 {
                        p[IJ[i][j]][IJ[a][b]] = r[i][a] * r[j][b];
                    }
                }
            }
            for a in 0..2 {
                p[4 + i][4 + a] = r[i][a];
            }
        }
        // C' = P C Pᵀ (P is orthogonal).
        std::array::from_fn(|q| {
            let (i, j) = (q / 6, q % 6);
            let mut v = 0.0;
            for a in 0..6 {
                for b in 0..6 {
                    v += p[i][a] * c[a * 6 + b] * p[j][b];
                }
            }
            v
        })
    }

    #[test]
    fn the_critical_normal_turns_with_the_material() {
        let (_, ce) = isotropic(0.4);
        // An anisotropic reference as well, so that the rotation is not hidden by isotropy.
        let mut ca = ce;
        ca[0] *= 1.7;
        ca[14] *= 0.6;
        let c = rank_one_softened(&ca, normal(25.0), normal(70.0));
        // Partly softened: the minimum is inside (0, 1), not at a zero of the determinant.
        let c: [f64; 36] = std::array::from_fn(|p| 0.5 * (c[p] + ca[p]));
        let s0 = scan(Formulation::Micropolar, &c, &ca).unwrap();
        assert!(s0.ratio > 0.05 && s0.ratio < 0.9, "{s0:?}");
        for alpha in [10.0, 47.0, 120.0] {
            let s = scan(
                Formulation::Micropolar,
                &rotated(&c, alpha),
                &rotated(&ca, alpha),
            )
            .unwrap();
            let d = (s.normal_deg - s0.normal_deg - alpha).rem_euclid(180.0);
            assert!(d.min(180.0 - d) < 1e-5, "{alpha}: {s:?} vs {s0:?}");
            assert!(
                (s.ratio - s0.ratio).abs() < 1e-12,
                "{alpha}: {s:?} vs {s0:?}"
            );
        }
    }

    #[test]
    fn a_reference_that_is_not_elliptic_and_a_nan_are_refused() {
        let (_, ce) = isotropic(0.4);
        let soft = rank_one_softened(&ce, normal(40.0), normal(40.0));
        let beyond: [f64; 36] = std::array::from_fn(|p| 2.0 * soft[p] - ce[p]);
        let e = scan(Formulation::Micropolar, &ce, &beyond).unwrap_err();
        assert!(matches!(e, LocalizationError::Reference { .. }), "{e}");
        let mut nan = ce;
        nan[7] = f64::NAN;
        assert_eq!(
            scan(Formulation::Micropolar, &nan, &ce),
            Err(LocalizationError::NotFinite)
        );
    }

    #[test]
    fn band_angles_are_measured_from_the_y_axis() {
        let at = |normal_deg| {
            Localization {
                ratio: 0.0,
                normal_deg,
            }
            .band_angle_to_y_deg()
        };
        assert!((at(90.0) - 90.0).abs() < 1e-12); // horizontal band
        assert!(at(0.0).abs() < 1e-12); // vertical band
        assert!((at(30.0) - 30.0).abs() < 1e-12);
        assert!((at(150.0) - 30.0).abs() < 1e-12);
    }
}
