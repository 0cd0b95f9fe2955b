//! The schema of `kind = "calibrate"` scenes: which RVE material to calibrate and how.
//!
//! ```toml
//! kind = "calibrate"
//! seed = 2004
//! [run]
//! max_steps = 1000          # cap on the static DEM solves the plan may use
//! [material]                # the RVE material (beam-bonded Voronoi, seed ch. 4)
//! generator = "voronoi"     # the vectorizable random lattice + Voronoi (sect. 3.2)
//! spacing = 1.0             # particle size ℓ (cm)
//! irregularity = 1.0        # lattice irregularity a
//! bond = "beam"
//! E_b = 1000.0              # beam Young's modulus (kN/cm²)
//! nu_b = 0.2                # G_b = E_b/(2(1+ν_b)) (DESIGN.md default)
//! shear_correction = 0.8333 # κ_s
//! [calibrate]
//! methods = ["shear_layer", "size_effect", "control_volume"]
//! primary = "shear_layer"   # whose constants are the calibrated law
//! realizations = 6          # seeds seed, seed+1, … (the bootstrap resamples them)
//! bootstrap = 1000
//! strain = 1e-4             # shear (and compression) strain U/h of the elastic solves
//! [shear_layer]             # plaquettes of ℓ: W = width ℓ, H = height ℓ
//! width = 30
//! height = 20
//! strips_per_particle = 2
//! [size_effect]
//! width = 20
//! heights = [3, 4, 5, 6, 8, 10, 14, 20, 30]
//! [control_volume]
//! rve_radius = 1.5          # averaging radius in particle sizes
//! band = 3.0                # control-volume width along each plate, in particle sizes
//! [probes]
//! rve_radius = 5.0          # RVE radius in particle sizes
//! amplitude = 1e-4
//! ```

use super::{RunSection, Validate, Validator};
use crate::calibrate::Method;
use serde::Deserialize;

/// A `kind = "calibrate"` scene.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrateScene {
    pub kind: String,
    pub seed: u64,
    pub run: RunSection,
    pub material: RveMaterial,
    pub calibrate: Plan,
    #[serde(default)]
    pub shear_layer: ShearLayerSection,
    #[serde(default)]
    pub size_effect: SizeEffectSection,
    #[serde(default)]
    pub control_volume: ControlVolumeSection,
    #[serde(default)]
    pub probes: ProbesSection,
}

/// `[material]`: the RVE's particle assembly and bonds.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RveMaterial {
    pub generator: String,
    pub spacing: f64,
    pub irregularity: f64,
    pub bond: String,
    #[serde(rename = "E_b")]
    pub e_b: f64,
    #[serde(default = "nu_b")]
    pub nu_b: f64,
    #[serde(default = "kappa_s")]
    pub shear_correction: f64,
}

fn nu_b() -> f64 {
    micro_dem::bond::beam::BeamMaterial::DEFAULT_POISSON
}
fn kappa_s() -> f64 {
    micro_dem::bond::beam::BeamMaterial::DEFAULT_SHEAR_CORRECTION
}

impl RveMaterial {
    /// The beam material.
    pub fn beam(&self) -> micro_dem::bond::beam::BeamMaterial {
        let mut b = micro_dem::bond::beam::BeamMaterial::with_poisson(self.e_b, self.nu_b);
        b.shear_correction = self.shear_correction;
        b
    }
}

/// `[calibrate]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub methods: Vec<String>,
    pub primary: Option<String>,
    #[serde(default = "six")]
    pub realizations: usize,
    #[serde(default = "thousand")]
    pub bootstrap: usize,
    #[serde(default = "strain")]
    pub strain: f64,
}

fn six() -> usize {
    6
}
fn thousand() -> usize {
    1000
}
fn strain() -> f64 {
    1e-4
}

/// `[shear_layer]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShearLayerSection {
    #[serde(default = "w30")]
    pub width: usize,
    #[serde(default = "h20")]
    pub height: usize,
    #[serde(default = "two")]
    pub strips_per_particle: usize,
}

fn w30() -> usize {
    30
}
fn h20() -> usize {
    20
}
fn two() -> usize {
    2
}

impl Default for ShearLayerSection {
    fn default() -> Self {
        ShearLayerSection {
            width: 30,
            height: 20,
            strips_per_particle: 2,
        }
    }
}

/// `[size_effect]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeEffectSection {
    #[serde(default = "w20")]
    pub width: usize,
    #[serde(default = "heights")]
    pub heights: Vec<usize>,
}

fn w20() -> usize {
    20
}
fn heights() -> Vec<usize> {
    vec![3, 4, 5, 6, 8, 10, 14, 20, 30]
}

impl Default for SizeEffectSection {
    fn default() -> Self {
        SizeEffectSection {
            width: 20,
            heights: heights(),
        }
    }
}

/// `[control_volume]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlVolumeSection {
    #[serde(default = "r15")]
    pub rve_radius: f64,
    #[serde(default = "b3")]
    pub band: f64,
}

fn r15() -> f64 {
    1.5
}
fn b3() -> f64 {
    3.0
}

impl Default for ControlVolumeSection {
    fn default() -> Self {
        ControlVolumeSection {
            rve_radius: 1.5,
            band: 3.0,
        }
    }
}

/// `[probes]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbesSection {
    #[serde(default = "r5")]
    pub rve_radius: f64,
    #[serde(default = "strain")]
    pub amplitude: f64,
}

fn r5() -> f64 {
    5.0
}

impl Default for ProbesSection {
    fn default() -> Self {
        ProbesSection {
            rve_radius: 5.0,
            amplitude: 1e-4,
        }
    }
}

impl CalibrateScene {
    /// The selected methods, in the order given.
    pub fn methods(&self) -> Vec<Method> {
        self.calibrate
            .methods
            .iter()
            .filter_map(|m| Method::parse(m))
            .collect()
    }

    /// The method whose constants become the calibrated law: `primary`, else the first.
    pub fn primary(&self) -> Method {
        self.calibrate
            .primary
            .as_deref()
            .and_then(Method::parse)
            .unwrap_or_else(|| self.methods()[0])
    }

    /// Static solves the plan needs (each realization: one shear and one compression per
    /// layer).
    pub fn planned_solves(&self) -> u64 {
        let r = self.calibrate.realizations as u64;
        let mut n = 0;
        for m in self.methods() {
            n += match m {
                Method::ShearLayer | Method::ControlVolume => 2 * r,
                Method::SizeEffect => 2 * r * self.size_effect.heights.len() as u64,
                Method::Probes => 18 * r,
            };
        }
        n
    }
}

impl Validate for CalibrateScene {
    fn validate(&self, v: &mut Validator) {
        self.run.validate(v);
        let m = &self.material;
        v.check(
            m.generator == "voronoi",
            "material.generator",
            format!(
                "must be \"voronoi\" (the vectorizable random lattice; got \"{}\")",
                m.generator
            ),
        );
        v.check(
            m.bond == "beam",
            "material.bond",
            format!(
                "must be \"beam\": the elastic calibration runs the beam-bonded assembly (got \"{}\")",
                m.bond
            ),
        );
        v.positive("material.spacing", m.spacing);
        v.in_closed("material.irregularity", m.irregularity, 0.0, 1.0);
        v.positive("material.E_b", m.e_b);
        v.check(
            m.nu_b.is_finite() && m.nu_b > -1.0 && m.nu_b < 0.5,
            "material.nu_b",
            format!("must lie in (−1, 0.5) (got {})", m.nu_b),
        );
        v.positive("material.shear_correction", m.shear_correction);
        let p = &self.calibrate;
        v.check(
            !p.methods.is_empty(),
            "calibrate.methods",
            "name at least one method: \"probes\", \"shear_layer\", \"size_effect\", \"control_volume\"",
        );
        let mut seen = Vec::new();
        for (i, name) in p.methods.iter().enumerate() {
            match Method::parse(name) {
                None => v.fail(
                    &format!("calibrate.methods[{i}]"),
                    format!(
                        "unknown method \"{name}\": use \"probes\", \"shear_layer\", \"size_effect\" or \"control_volume\""
                    ),
                ),
                Some(m) if seen.contains(&m) => v.fail(
                    &format!("calibrate.methods[{i}]"),
                    format!("\"{name}\" is listed twice"),
                ),
                Some(m) => seen.push(m),
            }
        }
        if let Some(pr) = &p.primary {
            match Method::parse(pr) {
                None => v.fail("calibrate.primary", format!("unknown method \"{pr}\"")),
                Some(m) => v.check(
                    seen.contains(&m),
                    "calibrate.primary",
                    format!("\"{pr}\" is not among calibrate.methods"),
                ),
            }
        }
        if seen.contains(&Method::Probes) {
            v.fail(
                "calibrate.methods",
                "\"probes\" needs the RVE material of the FE² coupling (coupling::rve), which this build does not have yet",
            );
        }
        v.check(
            (1..=1000).contains(&p.realizations),
            "calibrate.realizations",
            format!("must be in 1..=1000 (got {})", p.realizations),
        );
        v.check(
            p.bootstrap == 0 || (100..=100_000).contains(&p.bootstrap),
            "calibrate.bootstrap",
            format!(
                "must be 0 (covariance intervals) or in 100..=100000 (got {})",
                p.bootstrap
            ),
        );
        v.check(
            p.strain.is_finite() && p.strain > 0.0 && p.strain <= 1e-2,
            "calibrate.strain",
            format!(
                "must lie in (0, 0.01]: the calibration is elastic, small strain (got {})",
                p.strain
            ),
        );
        let sl = &self.shear_layer;
        v.check(
            (3..=2000).contains(&sl.width),
            "shear_layer.width",
            "must be in 3..=2000 plaquettes",
        );
        v.check(
            (3..=2000).contains(&sl.height),
            "shear_layer.height",
            "must be in 3..=2000 plaquettes (two plate rows and at least one free row)",
        );
        v.check(
            (1..=20).contains(&sl.strips_per_particle),
            "shear_layer.strips_per_particle",
            "must be in 1..=20",
        );
        let se = &self.size_effect;
        if seen.contains(&Method::SizeEffect) {
            v.check(
                se.heights.len() >= 4,
                "size_effect.heights",
                format!(
                    "the size effect fits 3 moduli (μ, μ_c, D): give at least 4 layer heights (got {})",
                    se.heights.len()
                ),
            );
            let mut hs = se.heights.clone();
            hs.sort_unstable();
            hs.dedup();
            v.check(
                hs.len() == se.heights.len(),
                "size_effect.heights",
                "heights must be distinct",
            );
            v.check(
                se.heights.iter().all(|h| (3..=2000).contains(h)),
                "size_effect.heights",
                "every height must be in 3..=2000 plaquettes",
            );
        }
        v.check(
            (3..=2000).contains(&se.width),
            "size_effect.width",
            "must be in 3..=2000 plaquettes",
        );
        let cv = &self.control_volume;
        v.positive("control_volume.rve_radius", cv.rve_radius);
        v.positive("control_volume.band", cv.band);
        if cv.band.is_finite() && cv.rve_radius.is_finite() {
            v.check(
                cv.band >= 2.0 * cv.rve_radius,
                "control_volume.band",
                format!(
                    "must be ≥ 2 rve_radius = {} so that whole averaging circles fit (fig. 8.30)",
                    2.0 * cv.rve_radius
                ),
            );
        }
        v.positive("probes.rve_radius", self.probes.rve_radius);
        v.check(
            self.probes.amplitude.is_finite()
                && self.probes.amplitude > 0.0
                && self.probes.amplitude <= 1e-2,
            "probes.amplitude",
            "must lie in (0, 0.01]",
        );
        if v.is_clean() {
            let n = self.planned_solves();
            v.check(
                n <= self.run.max_steps,
                "run.max_steps",
                format!(
                    "the plan needs {n} static solves; raise run.max_steps (now {}) or reduce realizations/heights",
                    self.run.max_steps
                ),
            );
        }
    }
}
