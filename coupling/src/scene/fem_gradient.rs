//! The `model = "gradient_elastic"` part of the FE scene schema: the simplified isotropic
//! strain-gradient law (macro_fem::material::gradient_elastic) on the mixed second-gradient
//! elements (macro_fem::element::mixed_gradient).
//!
//! ```toml
//! kind = "fem"
//! problem = "shear_layer"          # or "bar" (uniaxial strain u_y(y))
//! [geometry]
//! height = 1.0                     # h (cm); width defaults to h/10 (one column of cells)
//! [mesh]
//! element = "Q9F5L1"               # "Q9F5L1" | "Q8F5L1" | "T6F4L1" (+ "g": global multiplier)
//! ny = 32
//! plate_grading = 4.0
//! [material]
//! model = "gradient_elastic"
//! E = 2600.0                       # kN/cm²
//! nu = 0.3
//! l = 0.1                          # internal length (cm)
//! [loading]
//! plates = "clamped"               # u′ = 0 on both plates | "bottom_clamped" | "free"
//! top_double_traction = 0.0        # R̄ on the top plate (bottom_clamped only), kN/cm
//! top_displacement = 0.01          # cm, default 0.01 h
//! ```
//!
//! `[[bc]]` may prescribe the relaxed-gradient components "dux_dx", "dux_dy", "duy_dx",
//! "duy_dy" (ψ_ij ≈ ∂u_i/∂x_j) and `[[load]]` may be a "double_traction" [R_x, R_y] (kN/cm on
//! lines); "phi", couple tractions and point moments do not exist for this model.

use super::Validator;
use super::fem::FemScene;

/// The elements offered for the second-gradient law: the stable pairings (bubble-enriched
/// ψ) with the multiplier eliminated per element or global.
pub const GRADIENT_ELEMENTS: [&str; 6] = [
    "Q9F5L1", "Q8F5L1", "T6F4L1", "Q9F5L1g", "Q8F5L1g", "T6F4L1g",
];

impl FemScene {
    /// The checks of a `gradient_elastic` scene (module docs).
    pub(crate) fn validate_gradient(&self, v: &mut Validator) {
        let m = &self.material;
        match m.l {
            Some(l) => v.check(
                l.is_finite() && l > 0.0,
                "material.l",
                format!(
                    "must be > 0 (got {l}); l = 0 is classical elasticity: use model = \"elastic\""
                ),
            ),
            None => v.fail(
                "material.l",
                "required by gradient_elastic (internal length, cm)",
            ),
        }
        v.check(
            m.n == 0.0 && m.l_b == 0.0,
            "material.N",
            "N and l_b are micropolar constants; gradient_elastic takes E, nu and l",
        );
        v.check(
            GRADIENT_ELEMENTS.contains(&self.mesh.element.as_str()),
            "mesh.element",
            format!(
                "gradient_elastic needs a second-gradient element: {} (got \"{}\")",
                GRADIENT_ELEMENTS.join(", "),
                self.mesh.element
            ),
        );
        v.check(
            self.problem == "shear_layer" || self.problem == "bar",
            "problem",
            format!(
                "gradient_elastic runs with problem = \"shear_layer\" or \"bar\" (got \"{}\")",
                self.problem
            ),
        );
        let plates = self.loading.plates.as_deref().unwrap_or("clamped");
        v.check(
            ["clamped", "bottom_clamped", "free"].contains(&plates),
            "loading.plates",
            format!("must be \"clamped\", \"bottom_clamped\" or \"free\" (got \"{plates}\")"),
        );
        if let Some(r) = self.loading.top_double_traction {
            v.finite("loading.top_double_traction", r);
            v.check(
                r == 0.0 || plates == "bottom_clamped",
                "loading.top_double_traction",
                "a double traction on the top plate needs its gradient free: plates = \"bottom_clamped\"",
            );
        }
        if self.loading.clamp_phi.is_some() {
            v.fail(
                "loading.clamp_phi",
                "a micropolar option; the gradient layer uses loading.plates",
            );
        }
    }

    /// The gradient-only keys are refused for the other models.
    pub(crate) fn refuse_gradient_keys(&self, v: &mut Validator) {
        for (k, set) in [
            ("material.l", self.material.l.is_some()),
            ("loading.plates", self.loading.plates.is_some()),
            (
                "loading.top_double_traction",
                self.loading.top_double_traction.is_some(),
            ),
        ] {
            v.check(!set, k, "only used by model = \"gradient_elastic\"");
        }
        v.check(
            self.problem != "bar",
            "problem",
            "problem = \"bar\" needs model = \"gradient_elastic\"",
        );
    }
}
