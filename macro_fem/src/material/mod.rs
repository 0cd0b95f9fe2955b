//! The `Material` trait (DESIGN.md: "kinematics and history in; stress measures, tangent and new
//! history out") and the closed-form laws.
//!
//! A material sees one Gauss point at a time. The solver keeps two history vectors, committed
//! and trial; [`Material::evaluate`] reads the committed history and writes the trial one
//! (reusing its allocation, which matters for an FE² material whose history is a whole DEM
//! RVE). When a load step converges the solver swaps the vectors; when it is rejected the trial
//! vector is simply overwritten again from the untouched committed one, so the restore is
//! bitwise. Gauss points are evaluated in parallel (rayon) in a fixed partition, so a material
//! must be `Sync` and must not keep mutable shared state.
//!
//! Generalized strain and stress vectors (the tangent is their Jacobian, row-major):
//! * classical: strain (H11, H22, H12, H21) with H = grad u, stress (T11, T22, T12, T21);
//! * micropolar: strain (ε̄11, ε̄22, ε̄12, ε̄21, κ1, κ2) with ε̄ = grad u + E·φ (2.31), i.e.
//!   ε̄12 = u1,2 + φ and ε̄21 = u2,1 − φ, κ = grad φ (2.33); stress (T11, T22, T12, T21, M1,
//!   M2), t = T·n, m = M·n.
//!
//! An RVE whose response depends on H and φ̄ separately gives its tangent in these variables
//! by the chain rule (∂/∂φ̄ = ∂/∂ε̄12 − ∂/∂ε̄21); see [`Kinematics::micropolar_strain`].
//!
//! * second gradient (sect. 2.2.4): strain (H11, H22, H12, H21, G111, G112, G122, G211,
//!   G212, G222) with H = grad u and the second displacement gradient G_ijk = ∂_j∂_k u_i,
//!   symmetric in its last two indices (so G112 = G121, G212 = G221 are stored once); stress
//!   (T11, T22, T12, T21, Q111, Q112, Q122, Q211, Q212, Q222) with Q_ijk = ∂W/∂G_ijk (the
//!   symmetric double stress conjugate to G, Q_ijk = Q_ikj). The work density is
//!   T:δH + Q⋮δG, in which each stored off-diagonal pair counts twice:
//!   Σ_k w_k s_k δe_k with the weights w = [`Formulation::work_weights`] (1 except 2 for
//!   Q112 and Q212). The tangent is still ∂s_k/∂e_l with the stored components as the
//!   independent variables, so it is not symmetric itself; w_k ∂s_k/∂e_l is (a hyperelastic
//!   law's Hessian). The element hands over H = ∇u from the displacement field and
//!   G = sym₂₃(∇ψ) from the relaxed gradient ψ ≈ ∇u (see `element::mixed_gradient`); the
//!   stress T is not required to be symmetric.
//!
//!   **For an RVE (FE², issue 7).** With boundary particles at u_i = H_ij X_j +
//!   ½ G_ijk X_j X_k (DESIGN.md), the virtual work per volume (1/V) Σ f_i δu_i gives
//!   T_ij = (1/V) Σ f_i X_j and Q_ijk = (1/2V) Σ f_i X_j X_k. The seed's (9.26) writes
//!   ⟨Q⟩ = (1/V) Σ f ⊗ Δx₀ ⊗ Δx₀ conjugate to *its* G of (9.2), which carries the Taylor
//!   factor ½ (G_seed = ½ ∇∇u): so Q here = ½ ⟨Q⟩ of (9.26). The tangent block ∂Q/∂G then
//!   follows from the condensed RVE stiffness in the same variables.

pub mod damage;
pub mod elastic;
pub mod gradient_elastic;

pub use damage::{MicropolarDamage, Softening};
pub use elastic::{LinearElastic, LinearMicropolar, MicropolarConstants};
pub use gradient_elastic::{GradientConstants, GradientElastic};

/// Largest generalized strain vector (second gradient: 4 + 6).
pub const MAX_STRAIN: usize = 10;

/// The continuum a material belongs to; it fixes the kinematics the element hands over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Formulation {
    /// Classical (Boltzmann) plane strain, DOFs (u1, u2).
    Classical,
    /// Micropolar (Cosserat) plane strain, DOFs (u1, u2, φ).
    Micropolar,
    /// Second-gradient plane strain (sect. 2.2.4), mixed: DOFs (u1, u2) and the relaxed
    /// gradient ψ at nodes, the multiplier ρ per element.
    Gradient,
}

/// Work weights of the generalized vectors (module docs): the second-gradient pairs 112 and
/// 212 are stored once and count twice.
const WEIGHTS_GRADIENT: [f64; 10] = [1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 2.0, 1.0];
const WEIGHTS_ONE: [f64; 6] = [1.0; 6];

impl Formulation {
    /// Length of the generalized strain vector.
    pub fn n_strain(self) -> usize {
        match self {
            Formulation::Classical => 4,
            Formulation::Micropolar => 6,
            Formulation::Gradient => 10,
        }
    }

    /// w with work density Σ_k w_k s_k δe_k (module docs), length [`Self::n_strain`].
    pub fn work_weights(self) -> &'static [f64] {
        match self {
            Formulation::Classical => &WEIGHTS_ONE[..4],
            Formulation::Micropolar => &WEIGHTS_ONE,
            Formulation::Gradient => &WEIGHTS_GRADIENT,
        }
    }
}

/// Which Gauss point is being evaluated (for messages, seeding per-point RVEs and history).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussPointId {
    /// Index of the element in the solver's element list.
    pub element: usize,
    /// The file's element id (gmsh tag), for messages.
    pub element_id: usize,
    /// Quadrature point within the element.
    pub point: usize,
    /// Global Gauss point index (position in the history vectors).
    pub index: usize,
    /// Physical position.
    pub x: [f64; 2],
}

/// Kinematics at a Gauss point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kinematics {
    Classical {
        /// H_ij = ∂u_i/∂x_j.
        h: [[f64; 2]; 2],
    },
    Micropolar {
        h: [[f64; 2]; 2],
        /// Microrotation φ (counter-clockwise).
        phi: f64,
        /// κ_j = ∂φ/∂x_j.
        kappa: [f64; 2],
    },
    Gradient {
        /// H_ij = ∂u_i/∂x_j.
        h: [[f64; 2]; 2],
        /// G_ijk = ∂_j∂_k u_i, symmetric in j, k (`g[i][j][k] == g[i][k][j]`).
        g: [[[f64; 2]; 2]; 2],
    },
}

impl Kinematics {
    /// The generalized strain vector of the formulation (module docs).
    pub fn strain(&self, out: &mut [f64; MAX_STRAIN]) -> usize {
        match *self {
            Kinematics::Classical { h } => {
                out[..4].copy_from_slice(&[h[0][0], h[1][1], h[0][1], h[1][0]]);
                4
            }
            Kinematics::Micropolar { h, phi, kappa } => {
                let e = Self::micropolar_strain(h, phi);
                out[..6].copy_from_slice(&[e[0], e[1], e[2], e[3], kappa[0], kappa[1]]);
                6
            }
            Kinematics::Gradient { h, g } => {
                out[..4].copy_from_slice(&[h[0][0], h[1][1], h[0][1], h[1][0]]);
                out[4..10].copy_from_slice(&Self::g_vector(&g));
                10
            }
        }
    }

    /// The stored components (G111, G112, G122, G211, G212, G222) of a G symmetric in its
    /// last two indices (the 12- and 21-entries are averaged).
    pub fn g_vector(g: &[[[f64; 2]; 2]; 2]) -> [f64; 6] {
        let mut v = [0.0; 6];
        for i in 0..2 {
            v[3 * i] = g[i][0][0];
            v[3 * i + 1] = 0.5 * (g[i][0][1] + g[i][1][0]);
            v[3 * i + 2] = g[i][1][1];
        }
        v
    }

    /// The full G (or Q) from its stored components (inverse of [`Self::g_vector`]).
    pub fn g_tensor(v: &[f64]) -> [[[f64; 2]; 2]; 2] {
        let mut g = [[[0.0; 2]; 2]; 2];
        for i in 0..2 {
            g[i][0][0] = v[3 * i];
            g[i][0][1] = v[3 * i + 1];
            g[i][1][0] = v[3 * i + 1];
            g[i][1][1] = v[3 * i + 2];
        }
        g
    }

    /// ε̄ = grad u + E·φ (2.31) as (ε̄11, ε̄22, ε̄12, ε̄21).
    pub fn micropolar_strain(h: [[f64; 2]; 2], phi: f64) -> [f64; 4] {
        [h[0][0], h[1][1], h[0][1] + phi, h[1][0] - phi]
    }
}

/// Stress measures and tangent at a Gauss point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// Length of the generalized vectors (4 classical, 6 micropolar).
    pub n: usize,
    /// Generalized stress (module docs): T11, T22, T12, T21 [, M1, M2].
    pub stress: [f64; MAX_STRAIN],
    /// ∂stress/∂strain, row-major `n × n` in the first `n²` entries.
    pub tangent: [f64; MAX_STRAIN * MAX_STRAIN],
    /// Stored energy density (for damage: the undamaged part times (1 − d) plus the rest).
    pub energy_density: f64,
}

impl Response {
    pub fn zero(n: usize) -> Self {
        Response {
            n,
            stress: [0.0; MAX_STRAIN],
            tangent: [0.0; MAX_STRAIN * MAX_STRAIN],
            energy_density: 0.0,
        }
    }

    /// The (non-symmetric) stress tensor T, T_ij = i-component of the force on the j-face.
    pub fn t(&self) -> [[f64; 2]; 2] {
        [
            [self.stress[0], self.stress[2]],
            [self.stress[3], self.stress[1]],
        ]
    }

    /// The double stress Q_ijk (second-gradient materials; zero otherwise).
    pub fn q(&self) -> [[[f64; 2]; 2]; 2] {
        if self.n == 10 {
            Kinematics::g_tensor(&self.stress[4..10])
        } else {
            [[[0.0; 2]; 2]; 2]
        }
    }

    /// The couple stress vector M (zero for classical and second-gradient materials).
    pub fn m(&self) -> [f64; 2] {
        if self.n == 6 {
            [self.stress[4], self.stress[5]]
        } else {
            [0.0; 2]
        }
    }

    /// Tangent entry (i, j).
    pub fn c(&self, i: usize, j: usize) -> f64 {
        self.tangent[i * self.n + j]
    }

    /// How close the tangent is to having no stiffness in some mode: the smallest singular
    /// value of the Jacobi-scaled tangent D^{-1/2} C D^{-1/2} (D the diagonal's magnitudes),
    /// relative to its largest, and the strain component that dominates that mode. The scaling
    /// makes the measure free of units, so that strain and curvature (or second-gradient)
    /// entries compare. Classical and second-gradient laws carry no stiffness against the skew
    /// part of H (a rigid rotation), so their H block is taken on the symmetric strains
    /// (H11, H22, H12 + H21); the micropolar ε̄ keeps its skew part, which the Cosserat
    /// coupling resists. A failure report uses it to say whether the material has lost its
    /// stiffness where Newton stopped.
    pub fn weakest_mode(&self, formulation: Formulation) -> WeakestMode {
        let n = self.n;
        let names: &[&'static str] = match formulation {
            Formulation::Classical => &["H11", "H22", "H12+H21"],
            Formulation::Micropolar => &["ε̄11", "ε̄22", "ε̄12", "ε̄21", "κ1", "κ2"],
            Formulation::Gradient => &[
                "H11", "H22", "H12+H21", "G111", "G112", "G122", "G211", "G212", "G222",
            ],
        };
        // P: reduced strain → generalized strain (the shear pair shares γ = H12 + H21).
        let m = names.len();
        let p = |row: usize, col: usize| -> f64 {
            if m == n {
                return if row == col { 1.0 } else { 0.0 };
            }
            match (row, col) {
                (0, 0) | (1, 1) => 1.0,
                (2, 2) | (3, 2) => 0.5,
                (r, c) if r >= 4 && c == r - 1 => 1.0,
                _ => 0.0,
            }
        };
        if self.tangent[..n * n].iter().any(|x| !x.is_finite()) {
            return WeakestMode {
                ratio: f64::NAN,
                component: names[0],
            };
        }
        let c = nalgebra::DMatrix::from_fn(n, n, |i, j| self.c(i, j));
        let pm = nalgebra::DMatrix::from_fn(n, m, p);
        let red = pm.transpose() * c * &pm;
        let dmax = (0..m).map(|i| red[(i, i)].abs()).fold(0.0f64, f64::max);
        if !(dmax > 0.0 && dmax.is_finite()) {
            return WeakestMode {
                ratio: if dmax == 0.0 { 0.0 } else { f64::NAN },
                component: names[0],
            };
        }
        let d: Vec<f64> = (0..m)
            .map(|i| red[(i, i)].abs().max(1e-12 * dmax).sqrt())
            .collect();
        let scaled = nalgebra::DMatrix::from_fn(m, m, |i, j| red[(i, j)] / (d[i] * d[j]));
        let svd = scaled.svd(false, true);
        let s = &svd.singular_values;
        let (k, smin) =
            s.iter().enumerate().fold(
                (0, f64::INFINITY),
                |a, (i, &v)| if v < a.1 { (i, v) } else { a },
            );
        let smax = s.iter().copied().fold(0.0f64, f64::max);
        let component = svd
            .v_t
            .as_ref()
            .map(|vt| {
                let row = vt.row(k);
                let mut best = 0;
                for j in 1..m {
                    if row[j].abs() > row[best].abs() {
                        best = j;
                    }
                }
                names[best]
            })
            .unwrap_or(names[0]);
        WeakestMode {
            ratio: smin / smax,
            component,
        }
    }
}

/// The weakest mode of a tangent ([`Response::weakest_mode`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeakestMode {
    /// Smallest over largest singular value of the Jacobi-scaled tangent, in [0, 1] (NaN for
    /// a non-finite tangent): 0 when the material has no stiffness in some mode.
    pub ratio: f64,
    /// The (reduced) strain component with the largest share in that mode.
    pub component: &'static str,
}

/// A material point that cannot be evaluated (an RVE that cannot equilibrate, a
/// non-finite strain). The solver cuts the load step back and, if that does not help,
/// reports a numerical failure naming the Gauss point and the load step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct MaterialError(pub String);

/// A constitutive law seen from one Gauss point (module docs).
pub trait Material: Send + Sync {
    /// The history of one Gauss point.
    type State: Clone + Send + Sync;

    /// The continuum this law belongs to.
    fn formulation(&self) -> Formulation;

    /// History before any load.
    fn initial_state(&self, gp: &GaussPointId) -> Self::State;

    /// Stress measures and tangent for the kinematics `kin`, starting from the `committed`
    /// history; writes the history that results into `trial` (which holds stale data on entry).
    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &Self::State,
        trial: &mut Self::State,
    ) -> Result<Response, MaterialError>;

    /// Whether the tangent is always symmetric (then the solver uses Cholesky).
    fn symmetric_tangent(&self) -> bool {
        true
    }

    /// Whether the response is linear in the strain and history-free (then one factorization
    /// serves every load step).
    fn is_linear(&self) -> bool {
        false
    }

    /// Whether the stress is linear in the strain at fixed history with a symmetric secant
    /// operator, stress = C_s(history) · strain (elastic-damage laws: unloading runs back to
    /// the origin). Then the stored energy is ½ uᵀ f_int and the dissipation of a load step is
    /// ½ (f₀ᵀu₁ − f₁ᵀu₀), which dissipation-based path following controls.
    fn secant_unloading(&self) -> bool {
        false
    }

    /// Whether the points of one element, with the `committed` histories, are costly enough
    /// to evaluate in parallel rather than in turn (discrete RVEs solved at the points). The
    /// assembly is parallel over elements either way; this splits an element with several
    /// expensive points (the damaged RVEs of a localizing band) into one task per point, so
    /// that no thread works through an element's points in sequence while the other waits.
    /// The result is the same bit for bit.
    fn parallel_points(&self, _committed: &[Self::State]) -> bool {
        false
    }

    /// Whether one element may cost far more to evaluate than another (discrete RVEs, of which
    /// the damaged ones are solved and the intact ones read from a cached linear response):
    /// the assembly then hands out the elements one task each rather than in rayon's adaptive
    /// ranges. The result is the same bit for bit.
    fn uneven_elements(&self) -> bool {
        false
    }

    /// Switches a costlier, path-following evaluation on or off, and says whether the law has
    /// one (default: no). An FE² RVE may hold two equilibria at one macro strain, and its
    /// solve from the committed state then lands on one or the other depending on the strain:
    /// its response jumps, and the macro Newton iterates straddle the jump with residuals that
    /// repeat (period two; longer when several points take turns). Followed from the committed
    /// state in substeps instead, the solve stays on the branch connected to it. The solver
    /// switches it on to retry such an attempt once, and off after; the law must then give the
    /// same response on any thread count.
    fn set_path_following(&self, _on: bool) -> bool {
        false
    }

    /// The tangent for a bifurcation (localization) analysis at the `committed` state reached
    /// with the kinematics `kin`: the one of continued loading from it. By default the
    /// tangent of [`Self::evaluate`] at the same kinematics, which is that one for laws without
    /// a loading/unloading switch (and for the piecewise-linear FE² RVE between bond
    /// failures); a law that returns its unloading tangent at its own committed state
    /// (elastic–damage: no damage growth without a strain increment) overrides it.
    fn bifurcation_response(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &Self::State,
    ) -> Result<Response, MaterialError> {
        let mut scratch = committed.clone();
        self.evaluate(gp, kin, committed, &mut scratch)
    }

    /// Names of the history scalars written to the Gauss-point output.
    fn history_names(&self) -> Vec<&'static str> {
        Vec::new()
    }

    /// Values of the history scalars, in the order of [`Self::history_names`].
    fn history_values(&self, _state: &Self::State, _out: &mut Vec<f64>) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    const GP: GaussPointId = GaussPointId {
        element: 0,
        element_id: 1,
        point: 0,
        index: 0,
        x: [0.0; 2],
    };

    fn response_of<M: Material<State = ()>>(m: &M, kin: Kinematics) -> Response {
        m.evaluate(&GP, &kin, &(), &mut ()).unwrap()
    }

    /// Plane-strain isotropic elasticity on (H11, H22, H12 + H21): the scaled tangent
    /// [[1, a, 0], [a, 1, 0], [0, 0, 1]] with a = ν/(1 − ν) has the singular values 1 ± a and 1,
    /// so the ratio is (1 − a)/(1 + a) = 1 − 2ν, in the volumetric mode (H11 and H22 alike); the
    /// rotation, which no classical law resists, is not a lost mode.
    #[test]
    fn weakest_mode_of_isotropic_elasticity_is_one_minus_two_nu() {
        for nu in [0.0, 0.3, 0.45] {
            let r = response_of(
                &LinearElastic::new(30.0, nu),
                Kinematics::Classical { h: [[0.0; 2]; 2] },
            );
            let w = r.weakest_mode(Formulation::Classical);
            assert!(
                (w.ratio - (1.0 - 2.0 * nu)).abs() < 1e-12,
                "ν = {nu}: {w:?}"
            );
            if nu > 0.0 {
                assert!(w.component == "H11" || w.component == "H22", "{w:?}");
            }
        }
    }

    /// Micropolar: the Cosserat coupling μ_c resists the skew part of ε̄, the couple modulus the
    /// curvature; either one at zero is a mode without stiffness, named by its component. The
    /// second-gradient law is not flagged for the rotation either.
    #[test]
    fn weakest_mode_finds_the_missing_micropolar_modulus_and_skips_rigid_rotation() {
        let kin = Kinematics::Micropolar {
            h: [[0.0; 2]; 2],
            phi: 0.0,
            kappa: [0.0; 2],
        };
        let sound = MicropolarConstants::from_engineering(2.6, 0.3, 0.5, 0.1);
        let w =
            response_of(&LinearMicropolar::new(sound), kin).weakest_mode(Formulation::Micropolar);
        assert!(w.ratio > 0.05 && w.ratio < 1.0, "{w:?}");
        let no_coupling = MicropolarConstants::from_engineering(2.6, 0.3, 0.0, 0.1);
        let w = response_of(&LinearMicropolar::new(no_coupling), kin)
            .weakest_mode(Formulation::Micropolar);
        assert!(w.ratio < 1e-12, "{w:?}");
        assert!(w.component == "ε̄12" || w.component == "ε̄21", "{w:?}");
        let no_bending = MicropolarConstants::from_engineering(2.6, 0.3, 0.5, 0.0);
        let w = response_of(&LinearMicropolar::new(no_bending), kin)
            .weakest_mode(Formulation::Micropolar);
        assert!(w.ratio < 1e-12, "{w:?}");
        assert!(w.component.starts_with('κ'), "{w:?}");
        let g = GradientElastic::new(GradientConstants::from_engineering(30.0, 0.3, 0.2));
        let kin = Kinematics::Gradient {
            h: [[0.0; 2]; 2],
            g: [[[0.0; 2]; 2]; 2],
        };
        let w = response_of(&g, kin).weakest_mode(Formulation::Gradient);
        assert!(w.ratio > 1e-3 && w.ratio < 1.0, "{w:?}");
    }

    /// A zero or non-finite tangent: ratio 0 or NaN, never a panic.
    #[test]
    fn weakest_mode_of_a_zero_or_non_finite_tangent() {
        let mut r = Response::zero(6);
        assert_eq!(r.weakest_mode(Formulation::Micropolar).ratio, 0.0);
        r.tangent[0] = f64::NAN;
        assert!(r.weakest_mode(Formulation::Micropolar).ratio.is_nan());
    }
}
