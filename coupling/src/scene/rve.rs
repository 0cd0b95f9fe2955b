//! The schema of `kind = "rve"` scenes (one RVE probed by `fedem rve`) and of the `[rve]` table
//! that `kind = "fe2"` scenes share.
//!
//! ```toml
//! kind = "rve"
//! seed = 7                        # the realization's generator seed
//! [run]
//! max_steps = 1                   # (every scene has it; a probe is one solve)
//! [rve]
//! size = 7                        # RVE_k: about k particles across (sect. 8.4.1)
//! spacing = 1.0                   # lattice spacing d (cm)
//! irregularity = 1.0              # lattice irregularity a ∈ [0, 1] (sect. 3.2)
//! cohesion = "beam"               # "beam" | "interface" (ch. 5) | "none" (granular)
//! kinematics = "linear"           # "linear" (small-displacement beams, linearized interface
//!                                 # kinematics) | "corotational" (finite rotations)
//! order = "micropolar"            # "micropolar" | "gradient"
//! boundary = "affine"             # "affine" (w̃ = 0 on ∂R) | "minimal" (∮ w̃ ⊗ n = 0, (9.21))
//!                                 # | "periodic" (a k × k periodic cell, w̃ periodic)
//! adjust_volume = true            # contact stress adjusted by ∂R₁/∂R₂ (8.37)
//! solver = "implicit"             # "implicit" (Newton; an intact linear RVE by its cached
//!                                 # linear response) | "relax" (dynamic relaxation, always)
//! fallback = true                 # relax when Newton stalls (and Newton again from where a
//!                                 # relaxation that did not converge stopped)
//! realization = "shared"          # fe2: "shared" | "per_point" (seeded by the point index)
//! [rve.beam]
//! E = 1000.0                      # E_b (kN/cm²)
//! nu = 0.2                        # beam Poisson ratio, G_b = E_b/(2(1+ν_b))
//! shear_correction = 0.8333333    # κ_s
//! eps_max = 0.03                  # breaking rule (4.3)
//! phi_max_deg = 3.0
//! breakable = true
//! compression = "never"          # beams in compression (ε < 0): "never" break (the seed's
//!                                 # ε ≥ 0 of (4.3)), break by "bending" only (max|θ|/φ_max > 1),
//!                                 # or "full" ((4.3) without ε ≥ 0); the last two are extensions
//! [rve.interface]                # cohesion = "interface": the keys of the DEM scenes'
//! k_n = 1200.0                    # [interfaces] table (kN/cm³)
//! k_t = 360.0                     # kN/cm³
//! tensile_strength = 0.12         # σ_n^max (kN/cm²)
//! cohesion = 0.12                 # σ_t^max (kN/cm²)
//! friction_angle = 26.6           # φ (°)
//! tension_angle = 10.0            # γ (°)
//! dilatancy_angle = 0.0           # ψ (°)
//! g_fn = 5.94e-4                  # G_f,n (kN/cm)
//! g_ft = 2.98e-3                  # G_f,t (kN/cm)
//! n_ip = 4                        # spring sets per interface
//! [rve.contact]
//! E_p = 100.0                     # kN/cm²; 0 switches contacts off
//! [rve.newton]
//! tol = 1e-10                     # max |r_f| ≤ tol · mean element force
//! max_iterations = 30
//! line_search = true
//! max_events = 10000              # bond failures per solve before "avalanche"
//! [rve.relax]
//! tol = 1e-9
//! max_steps = 2000000
//! stall_steps = 16384             # no halving of the residual in this many steps: stalled
//! ```
//!
//! Units: kN, cm; unit thickness.

use super::{RunSection, Validate, Validator};
use crate::rve::{Boundary, Cohesion, Order, RveSpec, SolverKind, SolverSpec};
use micro_dem::bond::beam::{BeamMaterial, BreakingRule};
use micro_dem::statics::{
    BondKinematics, Breaking, CompressionBreaking, NewtonOptions, RelaxOptions,
};
use serde::Deserialize;

/// The physical range of `rve.spacing` (cm): particles from 10 nm to 100 m.
pub const SPACING_RANGE: (f64, f64) = (1e-6, 1e4);

/// A `kind = "rve"` scene.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RveScene {
    pub kind: String,
    pub seed: u64,
    pub run: RunSection,
    pub rve: RveSection,
}

impl Validate for RveScene {
    fn validate(&self, v: &mut Validator) {
        self.run.validate(v);
        self.rve.validate(v);
        v.check(
            self.rve.realization.is_none(),
            "rve.realization",
            "only used by kind = \"fe2\" scenes (a probe has one realization: `seed`)",
        );
    }
}

/// `[rve]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RveSection {
    pub size: u32,
    pub spacing: f64,
    #[serde(default = "one")]
    pub irregularity: f64,
    #[serde(default = "beam")]
    pub cohesion: String,
    #[serde(default = "linear")]
    pub kinematics: String,
    #[serde(default = "micropolar")]
    pub order: String,
    #[serde(default = "affine")]
    pub boundary: String,
    #[serde(default = "yes")]
    pub adjust_volume: bool,
    #[serde(default = "implicit")]
    pub solver: String,
    #[serde(default = "yes")]
    pub fallback: bool,
    pub realization: Option<String>,
    pub beam: Option<BeamSection>,
    /// `[rve.interface]`: the keys of the DEM scenes' `[interfaces]`.
    pub interface: Option<super::dem_cohesion::InterfacesSection>,
    #[serde(default)]
    pub contact: ContactSection,
    #[serde(default)]
    pub newton: NewtonSection,
    #[serde(default)]
    pub relax: RelaxSection,
}

/// `[rve.beam]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamSection {
    #[serde(rename = "E")]
    pub e: f64,
    #[serde(default = "beam_nu")]
    pub nu: f64,
    #[serde(default = "shear_corr")]
    pub shear_correction: f64,
    #[serde(default = "eps_max")]
    pub eps_max: f64,
    #[serde(default = "phi_max")]
    pub phi_max_deg: f64,
    #[serde(default = "yes")]
    pub breakable: bool,
    #[serde(default = "never")]
    pub compression: String,
}

fn never() -> String {
    "never".into()
}

/// `[rve.contact]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    #[serde(rename = "E_p", default = "e_p")]
    pub e_p: f64,
}

impl Default for ContactSection {
    fn default() -> Self {
        ContactSection { e_p: e_p() }
    }
}

/// `[rve.newton]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewtonSection {
    #[serde(default = "newton_tol")]
    pub tol: f64,
    #[serde(default = "newton_it")]
    pub max_iterations: usize,
    #[serde(default = "yes")]
    pub line_search: bool,
    #[serde(default = "max_events")]
    pub max_events: usize,
}

impl Default for NewtonSection {
    fn default() -> Self {
        NewtonSection {
            tol: newton_tol(),
            max_iterations: newton_it(),
            line_search: true,
            max_events: max_events(),
        }
    }
}

/// `[rve.relax]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelaxSection {
    #[serde(default = "relax_tol")]
    pub tol: f64,
    #[serde(default = "relax_steps")]
    pub max_steps: usize,
    #[serde(default = "relax_stall")]
    pub stall_steps: usize,
}

impl Default for RelaxSection {
    fn default() -> Self {
        RelaxSection {
            tol: relax_tol(),
            max_steps: relax_steps(),
            stall_steps: relax_stall(),
        }
    }
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn beam() -> String {
    "beam".into()
}
fn linear() -> String {
    "linear".into()
}
fn affine() -> String {
    "affine".into()
}
fn micropolar() -> String {
    "micropolar".into()
}
fn implicit() -> String {
    "implicit".into()
}
fn beam_nu() -> f64 {
    BeamMaterial::DEFAULT_POISSON
}
fn shear_corr() -> f64 {
    BeamMaterial::DEFAULT_SHEAR_CORRECTION
}
fn eps_max() -> f64 {
    0.03
}
fn phi_max() -> f64 {
    3.0
}
fn e_p() -> f64 {
    100.0
}
fn newton_tol() -> f64 {
    NewtonOptions::default().tol
}
fn newton_it() -> usize {
    NewtonOptions::default().max_iterations
}
fn max_events() -> usize {
    NewtonOptions::default().max_events
}
fn relax_tol() -> f64 {
    RelaxOptions::default().tol
}
fn relax_steps() -> usize {
    RelaxOptions::default().max_steps
}
fn relax_stall() -> usize {
    RelaxOptions::default().stall_steps
}

impl RveSection {
    /// Checks the table (keys reported as `rve.…`).
    pub fn validate(&self, v: &mut Validator) {
        v.check(
            (3..=61).contains(&self.size),
            "rve.size",
            format!(
                "must be an RVE_k size with 3 ≤ k ≤ 61 (got {}); RVE_3 is the smallest with a boundary polygon",
                self.size
            ),
        );
        v.check(
            self.spacing.is_finite() && (SPACING_RANGE.0..=SPACING_RANGE.1).contains(&self.spacing),
            "rve.spacing",
            format!(
                "must lie in [{:e}, {:e}] cm (got {}): the spacing is the particle size, and fedem's units (kN, cm) and geometric tolerances are meant for particles from 10 nm (fine powders) to 100 m (rock blocks); outside that range particle areas d² under- or overflow",
                SPACING_RANGE.0,
                SPACING_RANGE.1,
                super::validate::num(self.spacing)
            ),
        );
        v.in_closed("rve.irregularity", self.irregularity, 0.0, 1.0);
        v.check(
            ["beam", "interface", "none"].contains(&self.cohesion.as_str()),
            "rve.cohesion",
            format!(
                "must be \"beam\", \"interface\" or \"none\" (got \"{}\")",
                self.cohesion
            ),
        );
        v.check(
            ["linear", "corotational"].contains(&self.kinematics.as_str()),
            "rve.kinematics",
            format!(
                "must be \"linear\" or \"corotational\" (got \"{}\")",
                self.kinematics
            ),
        );
        v.check(
            ["micropolar", "gradient"].contains(&self.order.as_str()),
            "rve.order",
            format!(
                "must be \"micropolar\" or \"gradient\" (got \"{}\")",
                self.order
            ),
        );
        v.check(
            ["affine", "minimal", "periodic"].contains(&self.boundary.as_str()),
            "rve.boundary",
            format!(
                "must be \"affine\", \"minimal\" or \"periodic\" (got \"{}\")",
                self.boundary
            ),
        );
        v.check(
            !(self.boundary != "affine" && self.order == "gradient"),
            "rve.boundary",
            format!(
                "{} boundary conditions are implemented for the micropolar order only",
                self.boundary
            ),
        );
        v.check(
            ["implicit", "relax"].contains(&self.solver.as_str()),
            "rve.solver",
            format!(
                "must be \"implicit\" or \"relax\" (got \"{}\")",
                self.solver
            ),
        );
        if let Some(r) = &self.realization {
            v.check(
                r == "shared" || r == "per_point",
                "rve.realization",
                format!("must be \"shared\" or \"per_point\" (got \"{r}\")"),
            );
        }
        match (&self.beam, self.cohesion.as_str()) {
            (Some(b), "beam") => {
                v.positive("rve.beam.E", b.e);
                v.check(
                    b.nu.is_finite() && b.nu > -1.0 && b.nu < 0.5,
                    "rve.beam.nu",
                    format!("must lie in (−1, 0.5) (got {})", b.nu),
                );
                v.positive("rve.beam.shear_correction", b.shear_correction);
                v.check(
                    b.eps_max.is_finite() && (1e-8..=1.0).contains(&b.eps_max),
                    "rve.beam.eps_max",
                    format!(
                        "must lie in [1e-8, 1] (got {}): a breaking strain from far below the most brittle solid's (1e-4) to 100 %; beyond it the breaking measure ε/ε_max of (4.3) overflows",
                        super::validate::num(b.eps_max)
                    ),
                );
                v.check(
                    b.phi_max_deg.is_finite() && b.phi_max_deg >= 1e-6 && b.phi_max_deg <= 180.0,
                    "rve.beam.phi_max_deg",
                    format!(
                        "must lie in [1e-6, 180] degrees (got {}): the breaking rotation of (4.3)",
                        super::validate::num(b.phi_max_deg)
                    ),
                );
                v.check(
                    ["never", "bending", "full"].contains(&b.compression.as_str()),
                    "rve.beam.compression",
                    format!(
                        "must be \"never\", \"bending\" or \"full\" (got \"{}\")",
                        b.compression
                    ),
                );
            }
            (None, "beam") => v.fail("rve.beam", "cohesion = \"beam\" needs a [rve.beam] table"),
            (Some(_), _) => v.fail("rve.beam", "only used with cohesion = \"beam\""),
            _ => {}
        }
        match (&self.interface, self.cohesion.as_str()) {
            (Some(i), "interface") => {
                let max = micro_dem::bond::interface::interaction::MAX_IP;
                v.check(
                    (1..=max).contains(&i.n_ip),
                    "rve.interface.n_ip",
                    format!("must be an integer in [1, {max}] (got {})", i.n_ip),
                );
                // The law's own rules (sect. 5.3), each with its key.
                if let Err(e) = i.params().validate() {
                    for pe in e.0 {
                        v.fail(&format!("rve.interface.{}", pe.key), pe.rule);
                    }
                }
            }
            (None, "interface") => v.fail(
                "rve.interface",
                "cohesion = \"interface\" needs a [rve.interface] table",
            ),
            (Some(_), _) => v.fail("rve.interface", "only used with cohesion = \"interface\""),
            _ => {}
        }
        v.non_negative("rve.contact.E_p", self.contact.e_p);
        if self.cohesion == "none" {
            v.check(
                self.contact.e_p > 0.0,
                "rve.contact.E_p",
                "a granular RVE (cohesion = \"none\") needs contacts: E_p > 0",
            );
        }
        v.check(
            self.newton.tol > 0.0 && self.newton.tol < 1e-2,
            "rve.newton.tol",
            format!("must lie in (0, 0.01) (got {})", self.newton.tol),
        );
        v.check(
            self.newton.max_iterations >= 1,
            "rve.newton.max_iterations",
            "must be ≥ 1",
        );
        v.check(
            self.relax.tol > 0.0 && self.relax.tol < 1e-2,
            "rve.relax.tol",
            format!("must lie in (0, 0.01) (got {})", self.relax.tol),
        );
        v.check(
            self.relax.max_steps >= 1,
            "rve.relax.max_steps",
            "must be ≥ 1",
        );
        // A healthy relaxation halves its residual every 10–70 steps (micro_dem::statics::relax).
        v.check(
            self.relax.stall_steps >= 256,
            "rve.relax.stall_steps",
            format!(
                "must be ≥ 256, the steps without a halving of the residual after which the relaxation is stalled (got {})",
                self.relax.stall_steps
            ),
        );
    }

    /// The RVE definition (the table must have validated).
    pub fn spec(&self) -> RveSpec {
        let cohesion = match &self.beam {
            Some(b) if self.cohesion == "beam" => Cohesion::Beam {
                material: BeamMaterial {
                    shear_correction: b.shear_correction,
                    ..BeamMaterial::with_poisson(b.e, b.nu)
                },
                breaking: b.breakable.then(|| Breaking {
                    rule: BreakingRule::from_degrees(b.eps_max, b.phi_max_deg),
                    compression: match b.compression.as_str() {
                        "bending" => CompressionBreaking::Bending,
                        "full" => CompressionBreaking::Full,
                        _ => CompressionBreaking::Never,
                    },
                }),
            },
            _ => match &self.interface {
                Some(i) if self.cohesion == "interface" => Cohesion::Interface {
                    params: i.params(),
                    n_ip: i.n_ip,
                },
                _ => Cohesion::None,
            },
        };
        RveSpec {
            size: self.size,
            spacing: self.spacing,
            irregularity: self.irregularity,
            cohesion,
            contact_stiffness: (self.contact.e_p > 0.0).then_some(self.contact.e_p),
            kinematics: if self.kinematics == "corotational" {
                BondKinematics::Corotational
            } else {
                BondKinematics::Linear
            },
            order: if self.order == "gradient" {
                Order::Gradient
            } else {
                Order::Micropolar
            },
            boundary: match self.boundary.as_str() {
                "minimal" => Boundary::Minimal,
                "periodic" => Boundary::Periodic,
                _ => Boundary::Affine,
            },
            adjust_volume: self.adjust_volume,
            solver: SolverSpec {
                kind: if self.solver == "relax" {
                    SolverKind::Relax
                } else {
                    SolverKind::Implicit
                },
                newton: NewtonOptions {
                    tol: self.newton.tol,
                    max_iterations: self.newton.max_iterations,
                    line_search: self.newton.line_search,
                    max_events: self.newton.max_events,
                },
                relax: RelaxOptions {
                    tol: self.relax.tol,
                    max_steps: self.relax.max_steps,
                    stall_steps: self.relax.stall_steps,
                },
                fallback: self.fallback,
            },
        }
    }
}
