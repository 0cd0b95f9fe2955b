//! The schema of `kind = "fe2"` scenes: a micropolar (or second-gradient) macro specimen whose
//! Gauss points are DEM RVEs (FE²). The element and `rve.order` must match: a micropolar
//! element (u/φ) with `order = "micropolar"` RVEs, a mixed second-gradient element (Q9F5L1,
//! Q8F5L1, …: u, ψ ≈ ∇u, ρ) with `order = "gradient"` RVEs (boundary particles at
//! u = H·X + ½ G:(X ⊗ X)); anything else is refused naming `mesh.element`.
//!
//! ```toml
//! kind = "fe2"
//! seed = 2004                      # the RVE realizations' generator seed
//! problem = "biaxial"              # plane-strain compression between smooth platens
//! [run]
//! max_steps = 400                  # cap on load steps
//! threads = 0
//! [geometry]
//! width = 4.0                      # cm
//! height = 8.0
//! [mesh]
//! element = "Q4/Q4"                # a micropolar element (u/φ), or with rve.order =
//!                                  #   "gradient" a second-gradient one (Q9F5L1)
//! nx = 6
//! ny = 12
//! [loading]
//! top_displacement = 0.4           # top u_y = −λ · top_displacement (cm)
//! confinement = 0.0                # side traction at λ = 1 (kN/cm², proportional to λ)
//! [imperfection]                   # weaker RVEs in a disc: breaking thresholds × factor
//! center = [0.0, 2.0]
//! radius = 0.7
//! factor = 0.7
//! [rve]                            # the RVE, as in kind = "rve" scenes (scene::rve)
//! ...
//! [solver]
//! method = "newton"                # "newton": displacement steps Δλ = 1/steps with staggered
//!                                  #   bond breaking and macro re-equilibration (default);
//!                                  # "arclength": bonds break inside the RVE evaluations
//!                                  # "events": event-driven path (fe2::LoadPath::Events):
//!                                  #   λ scaled to the next bond failure, may decrease
//! steps = 20                       # newton: load steps to λ = 1; events: Δλ ≤ 1/steps
//! event_tolerance = 0.01           # events: overshoot of the critical λ
//! max_break_rounds = 200           # newton: break passes per step before giving up
//! initial_load_factor = 0.02       # arclength: first arc as a fraction of λ = 1
//! stop_fraction = 0.6              # stop below this fraction of the peak force
//! max_load_factor = 2.0            # stop at this λ
//! max_iterations = 25
//! tol_residual = 1e-8
//! tol_increment = 1e-6
//! max_cutbacks = 10
//! [output]
//! vtk = true
//! vtk_every = 1
//! snapshots = [[2.0, 4.0]]         # RVEs of the Gauss points nearest these points
//! snapshot_every = 5
//! ```
//!
//! Units: kN, cm; unit thickness.

use super::rve::RveSection;
use super::{RunSection, Validate, Validator};
use serde::Deserialize;

/// A `kind = "fe2"` scene.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fe2Scene {
    pub kind: String,
    pub seed: u64,
    #[serde(default = "biaxial")]
    pub problem: String,
    pub run: RunSection,
    pub geometry: Geometry,
    pub mesh: MeshSection,
    pub loading: Loading,
    pub imperfection: Option<Imperfection>,
    pub rve: RveSection,
    #[serde(default)]
    pub solver: SolverSection,
    #[serde(default)]
    pub output: OutputSection,
}

fn biaxial() -> String {
    "biaxial".into()
}

/// `[geometry]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    pub width: f64,
    pub height: f64,
}

/// `[mesh]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    pub element: String,
    pub nx: usize,
    pub ny: usize,
}

/// `[loading]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    pub top_displacement: f64,
    #[serde(default)]
    pub confinement: f64,
}

/// `[imperfection]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Imperfection {
    pub center: [f64; 2],
    pub radius: f64,
    pub factor: f64,
}

/// `[solver]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    #[serde(default = "newton")]
    pub method: String,
    #[serde(default = "steps")]
    pub steps: usize,
    #[serde(default = "initial_lf")]
    pub initial_load_factor: f64,
    #[serde(default = "stop_fraction")]
    pub stop_fraction: f64,
    #[serde(default = "max_lf")]
    pub max_load_factor: f64,
    #[serde(default = "max_it")]
    pub max_iterations: usize,
    #[serde(default = "tol_r")]
    pub tol_residual: f64,
    #[serde(default = "tol_u")]
    pub tol_increment: f64,
    #[serde(default = "cutbacks")]
    pub max_cutbacks: usize,
    #[serde(default = "rounds")]
    pub max_break_rounds: usize,
    #[serde(default = "event_tol")]
    pub event_tolerance: f64,
}

fn event_tol() -> f64 {
    0.01
}

fn newton() -> String {
    "newton".into()
}
fn steps() -> usize {
    20
}
fn initial_lf() -> f64 {
    0.02
}
fn stop_fraction() -> f64 {
    0.6
}
fn max_lf() -> f64 {
    2.0
}
fn max_it() -> usize {
    25
}
fn tol_r() -> f64 {
    1e-8
}
fn tol_u() -> f64 {
    1e-6
}
fn cutbacks() -> usize {
    10
}
fn rounds() -> usize {
    200
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            method: newton(),
            steps: steps(),
            initial_load_factor: initial_lf(),
            stop_fraction: stop_fraction(),
            max_load_factor: max_lf(),
            max_iterations: max_it(),
            tol_residual: tol_r(),
            tol_increment: tol_u(),
            max_cutbacks: cutbacks(),
            max_break_rounds: rounds(),
            event_tolerance: event_tol(),
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    #[serde(default = "yes")]
    pub vtk: bool,
    #[serde(default = "one")]
    pub vtk_every: usize,
    #[serde(default)]
    pub snapshots: Vec<[f64; 2]>,
    #[serde(default = "five")]
    pub snapshot_every: usize,
}

fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}
fn five() -> usize {
    5
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            vtk: true,
            vtk_every: 1,
            snapshots: Vec::new(),
            snapshot_every: 5,
        }
    }
}

/// The memory an FE² run may take for its RVE states (bytes): 4 GB of a 24 GB machine that
/// several runs share.
pub const RVE_STATE_BUDGET: f64 = 4.0e9;

/// Memory per (Gauss point × RVE particle), measured as the growth of the peak RSS of the
/// default scene from 288 to 4608 Gauss points (RVE_7, 33 particles): 8.3 kB per Gauss
/// point with one shared realization (250 B per particle; 110 B with RVE_21), and 208 kB with
/// `realization = "per_point"` (6 kB per particle; about 10 kB with RVE_21, whose 1152
/// realizations took 3.8 GB), which builds each point's particle model and linear response.
pub const BYTES_PER_RVE_PARTICLE: (f64, f64) = (256.0, 10.0e3);

impl Fe2Scene {
    /// Refuses a run whose RVE states would exceed [`RVE_STATE_BUDGET`]: Gauss points (cells ×
    /// the element's stiffness rule, two triangles per cell) × particles per RVE (about
    /// π k²/4 for RVE_k, sect. 8.4.1: 38 for RVE_7 where 33–37 are cut) × the bytes each
    /// takes ([`BYTES_PER_RVE_PARTICLE`]).
    fn check_rve_states(
        &self,
        v: &mut Validator,
        n: [usize; 2],
        et: &macro_fem::element::ElementType,
    ) {
        let per_cell =
            et.stiffness_rule().points.len() as f64 * if et.u.is_triangle() { 2.0 } else { 1.0 };
        let gauss = n[0] as f64 * n[1] as f64 * per_cell;
        let k = f64::from(self.rve.size);
        let particles = std::f64::consts::FRAC_PI_4 * k * k;
        let per_point = self.rve.realization.as_deref() == Some("per_point");
        let bytes = if per_point {
            BYTES_PER_RVE_PARTICLE.1
        } else {
            BYTES_PER_RVE_PARTICLE.0
        };
        let states = gauss * particles;
        let limit = RVE_STATE_BUDGET / bytes;
        v.check(
            states <= limit,
            "mesh.nx × mesh.ny",
            format!(
                "{} × {} cells of {} hold {gauss:e} Gauss points with an RVE_{} of about {particles:.0} particles each: {states:.3e} particle states; the limit is {limit:.3e} (about {:.0} GB at {:.0} B per particle state with realization = \"{}\", measured): use fewer cells or a smaller RVE",
                n[0],
                n[1],
                et.name(),
                self.rve.size,
                RVE_STATE_BUDGET / 1e9,
                bytes,
                if per_point { "per_point" } else { "shared" },
            ),
        );
    }
}

impl Validate for Fe2Scene {
    fn validate(&self, v: &mut Validator) {
        self.run.validate(v);
        v.check(
            self.problem == "biaxial",
            "problem",
            format!("must be \"biaxial\" (got \"{}\")", self.problem),
        );
        let (lo, hi) = super::fem::LENGTH_RANGE;
        let num = super::validate::num;
        for (k, x) in [
            ("geometry.width", self.geometry.width),
            ("geometry.height", self.geometry.height),
        ] {
            v.check(
                x.is_finite() && (lo..=hi).contains(&x),
                k,
                format!(
                    "must lie in [{lo:e}, {hi:e}] cm (got {}): a specimen from 10 nm to 10 km in fedem's units (kN, cm); beyond it element Jacobians (length²) under- or overflow",
                    num(x)
                ),
            );
        }
        let (w, h) = (self.geometry.width, self.geometry.height);
        if w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite() {
            v.check(
                (1e-4..=1e4).contains(&(w / h)),
                "geometry.width",
                format!(
                    "must lie within 10⁴ of the height (got w / h = {})",
                    num(w / h)
                ),
            );
            let u = self.loading.top_displacement;
            v.check(
                u.is_nan() || u <= h,
                "loading.top_displacement",
                format!(
                    "{} exceeds the height {} cm: a strain beyond 1, outside the RVEs' and the macro element's small-strain kinematics",
                    num(u),
                    num(h)
                ),
            );
        }
        let gradient = self.rve.order == "gradient";
        match macro_fem::element::ElementType::parse(&self.mesh.element) {
            None => v.fail(
                "mesh.element",
                format!(
                    "unknown element \"{}\": use a micropolar element such as Q4/Q4, Q9/Q4, T6/T3 (or, with rve.order = \"gradient\", a second-gradient element such as Q9F5L1)",
                    self.mesh.element
                ),
            ),
            Some(et) if gradient => v.check(
                et.psi.is_some(),
                "mesh.element",
                format!(
                    "\"{}\" is not a second-gradient element, but rve.order = \"gradient\" (the RVEs return T and Q and need u and ∇∇u): use a mixed gradient element such as Q9F5L1 or Q8F5L1, or micropolar RVEs",
                    self.mesh.element
                ),
            ),
            Some(et) => v.check(
                et.phi.is_some(),
                "mesh.element",
                format!(
                    "\"{}\" is not a micropolar element, but the RVEs are micropolar (they return T, M and need u and φ): use a micropolar element such as Q4/Q4 or Q9/Q4, or rve.order = \"gradient\" with a second-gradient element",
                    self.mesh.element
                ),
            ),
        }
        for (k, n) in [("mesh.nx", self.mesh.nx), ("mesh.ny", self.mesh.ny)] {
            v.check(
                (1..=10_000).contains(&n),
                k,
                format!("must be in 1..=10000 (got {n})"),
            );
        }
        if let Some(et) = macro_fem::element::ElementType::parse(&self.mesh.element) {
            let n = [self.mesh.nx, self.mesh.ny];
            super::fem::check_grid_size(v, ["mesh.nx", "mesh.ny"], n, &et);
            self.check_rve_states(v, n, &et);
        }
        v.check(
            self.loading.top_displacement.is_finite() && self.loading.top_displacement > 0.0,
            "loading.top_displacement",
            format!(
                "must be a finite compression > 0 (cm) (got {})",
                self.loading.top_displacement
            ),
        );
        v.non_negative("loading.confinement", self.loading.confinement);
        if let Some(imp) = &self.imperfection {
            v.finite("imperfection.center", imp.center[0]);
            v.finite("imperfection.center", imp.center[1]);
            v.positive("imperfection.radius", imp.radius);
            v.check(
                imp.factor.is_finite() && imp.factor > 0.0 && imp.factor <= 1.0,
                "imperfection.factor",
                format!("must lie in (0, 1] (got {})", imp.factor),
            );
        }
        self.rve.validate(v);
        let s = &self.solver;
        v.check(
            ["arclength", "newton", "events"].contains(&s.method.as_str()),
            "solver.method",
            format!(
                "must be \"newton\", \"events\" or \"arclength\" (got \"{}\")",
                s.method
            ),
        );
        v.check(
            s.event_tolerance > 0.0 && s.event_tolerance < 0.5,
            "solver.event_tolerance",
            format!("must lie in (0, 0.5) (got {})", s.event_tolerance),
        );
        v.check(s.steps >= 1, "solver.steps", "must be ≥ 1");
        v.check(
            s.max_break_rounds >= 1,
            "solver.max_break_rounds",
            "must be ≥ 1",
        );
        v.check(
            s.initial_load_factor > 0.0 && s.initial_load_factor <= 1.0,
            "solver.initial_load_factor",
            format!("must lie in (0, 1] (got {})", s.initial_load_factor),
        );
        v.in_half_open("solver.stop_fraction", s.stop_fraction, 0.0, 1.0);
        v.positive("solver.max_load_factor", s.max_load_factor);
        v.check(
            s.max_iterations >= 1,
            "solver.max_iterations",
            "must be ≥ 1",
        );
        for (k, x) in [
            ("solver.tol_residual", s.tol_residual),
            ("solver.tol_increment", s.tol_increment),
        ] {
            v.check(
                x > 0.0 && x < 1.0,
                k,
                format!("must lie in (0, 1) (got {x})"),
            );
        }
        v.check(
            self.output.vtk_every >= 1,
            "output.vtk_every",
            "must be ≥ 1",
        );
        v.check(
            self.output.snapshot_every >= 1,
            "output.snapshot_every",
            "must be ≥ 1",
        );
        let (w, h) = (self.geometry.width, self.geometry.height);
        // The specimen is [0, w] × [0, h]; a point on its outline is inside (round-off of a
        // typed coordinate: 1e-9 of the size).
        let tol = 1e-9 * w.max(h);
        for (k, p) in self.output.snapshots.iter().enumerate() {
            let finite = p[0].is_finite() && p[1].is_finite();
            v.check(
                finite,
                "output.snapshots",
                format!("point {k} must be finite (got [{}, {}])", p[0], p[1]),
            );
            if finite && w.is_finite() && h.is_finite() {
                v.check(
                    p[0] >= -tol && p[0] <= w + tol && p[1] >= -tol && p[1] <= h + tol,
                    "output.snapshots",
                    format!(
                        "point {k} [{}, {}] lies outside the specimen [0, {}] × [0, {}] (cm): a snapshot is the RVE of the Gauss point nearest a point of the specimen",
                        p[0],
                        p[1],
                        super::validate::num(w),
                        super::validate::num(h)
                    ),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{self, Override, SceneSource};

    fn load_default(sets: &[&str]) -> crate::error::Result<()> {
        let o = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
        let src = SceneSource::embedded(include_str!("../../../scenes/default.toml"), o);
        scene::load::<Fe2Scene>(&src, "fe2").map(|_| ())
    }

    /// The size caps refuse, before anything is allocated, a macro mesh beyond 2 M DOFs (the
    /// 10⁴ × 10⁴ grid that was OOM-killed at 24 GB) and RVE states beyond the budget
    /// (per-point RVE_21 realizations at 2048 Gauss points: 7 × 10⁵ particle states, about
    /// 7 GB); the default scene and the measured 1152-point per-point run pass.
    #[test]
    fn oversized_fe2_runs_are_refused_with_the_count_and_the_limit() {
        let e = load_default(&["mesh.nx=10000", "mesh.ny=10000"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mesh.nx × mesh.ny") && e.contains("DOFs") && e.contains("the limit is 2e6"),
            "{e}"
        );
        assert!(e.contains("particle states"), "{e}");
        let e = load_default(&[
            "mesh.nx=16",
            "mesh.ny=32",
            "rve.size=21",
            "rve.realization=\"per_point\"",
        ])
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("2.048e3 Gauss points") && e.contains("per_point"),
            "{e}"
        );
        load_default(&[]).unwrap();
        load_default(&[
            "mesh.nx=12",
            "mesh.ny=24",
            "rve.size=21",
            "rve.realization=\"per_point\"",
        ])
        .unwrap();
    }

    /// Specimen lengths outside the physical range and a compression beyond the height are
    /// refused naming the key (they ended as a degenerate element or an RVE failure).
    #[test]
    fn non_physical_fe2_geometry_names_the_key() {
        for (set, key) in [
            ("geometry.height=1e-300", "geometry.height"),
            ("geometry.width=1e300", "geometry.width"),
            ("geometry.width=1e-4", "geometry.width"),
            ("loading.top_displacement=100", "loading.top_displacement"),
        ] {
            let e = load_default(&[set]).unwrap_err().to_string();
            assert!(e.contains(&format!("key `{key}`")), "{set}: {e}");
        }
    }

    /// A snapshot point outside the 4 × 8 specimen is refused (it used to map silently to
    /// the nearest Gauss point); the specimen's corners are inside.
    #[test]
    fn snapshots_outside_the_specimen_are_refused() {
        let e = load_default(&["output.snapshots=[[100.0, 100.0]]"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("output.snapshots") && e.contains("outside the specimen [0, 4] × [0, 8]"),
            "{e}"
        );
        load_default(&["output.snapshots=[[4.0, 8.0], [0.0, 0.0]]"]).unwrap();
    }
}
