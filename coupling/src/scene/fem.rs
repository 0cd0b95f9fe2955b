//! The schema of `kind = "fem"` scenes: a macro FE run with a closed-form material.
//!
//! ```toml
//! kind = "fem"
//! seed = 1
//! problem = "plate_hole"          # "plate_hole" | "shear_layer" | "biaxial" | "general" | "bar"
//! preset_conditions = true        # the problem's own supports and loads (false: only the lists)
//! [run]
//! max_steps = 100
//! [geometry]
//! hole_radius = 0.216             # plate_hole: a, plate_size L
//! height = 1.0                    # shear_layer / biaxial: h (width w)
//! [mesh]
//! element = "Q9/Q4"               # see macro_fem::element (a `b` selects B̄: "Q9b/Q4")
//! file = "plate.msh"              # optional gmsh mesh (else the built-in structured mesh)
//! [material]
//! model = "micropolar"            # "micropolar" | "elastic" | "micropolar_damage" |
//!                                 # "gradient_elastic" (E, nu, l; see `fem_gradient`) |
//!                                 # "calibrated" (the linear micropolar law of
//!                                 # `calibration = "out/calibrate/calibration.json"`,
//!                                 # written by `fedem calibrate`; no E, nu, N, l_b)
//! E = 2600.0
//! nu = 0.3
//! N = 0.5
//! l_b = 0.2032
//! [loading]                       # per problem, see `Loading`
//! [solver]                        # "newton" (load steps) | "arclength"
//! [output]
//!
//! [[bc]]                          # a prescribed DOF component on every node of a group
//! group = "top"
//! component = "uy"                # "ux" | "uy" | "phi"
//! value = -0.01                   # cm (rad for phi)
//! scaled = true                   # × load factor λ (default); false: held constant
//! [[load]]
//! group = "right"
//! kind = "traction"               # "traction" [t_x, t_y] kN/cm² on lines |
//! components = [1.0, 0.0]         # "couple_traction" [m] kN/cm on lines |
//! scaled = true                   # "point" [f_x, f_y] or [f_x, f_y, moment] per node (kN, kN·cm)
//! follower = false                # dead loads (the solver is geometrically linear)
//! [[symmetry]]
//! group = "left"
//! normal = "x"                    # u_n = 0 and φ = 0 on a line x = const ("x") or y = const ("y")
//! ```
//!
//! The named problems bring their own conditions (presets, listed in summary.json under
//! `conditions`); the lists add to them (`preset_conditions = false` drops the presets). Two
//! conditions on one DOF must agree. Units: kN, cm (E in kN/cm², lengths in cm, tractions in
//! kN/cm²), unit thickness.

use super::validate::num;
use super::{RunSection, Validate, Validator};
use serde::Deserialize;

/// A `kind = "fem"` scene.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FemScene {
    pub kind: String,
    pub seed: u64,
    /// "plate_hole", "shear_layer", "biaxial" or "general" (conditions from the lists only).
    pub problem: String,
    /// Apply the named problem's own conditions (default true).
    #[serde(default = "yes")]
    pub preset_conditions: bool,
    /// Prescribed DOF components on groups (`[[bc]]`).
    #[serde(default)]
    pub bc: Vec<BcEntry>,
    /// Loads on groups (`[[load]]`).
    #[serde(default)]
    pub load: Vec<LoadEntry>,
    /// Symmetry lines (`[[symmetry]]`).
    #[serde(default)]
    pub symmetry: Vec<SymmetryEntry>,
    pub run: RunSection,
    #[serde(default)]
    pub geometry: Geometry,
    pub mesh: MeshSection,
    pub material: MaterialSection,
    #[serde(default)]
    pub loading: Loading,
    #[serde(default)]
    pub solver: SolverSection,
    #[serde(default)]
    pub output: OutputSection,
}

/// One `[[bc]]`: `component` = `value` on every node of `group`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BcEntry {
    pub group: String,
    /// "ux", "uy" or "phi".
    pub component: String,
    /// cm for ux/uy, rad for phi (at λ = 1 if scaled).
    pub value: f64,
    /// Multiplied by the load factor λ (default true); false: held constant from the start.
    #[serde(default = "yes")]
    pub scaled: bool,
}

/// One `[[load]]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadEntry {
    pub group: String,
    /// "traction" ([t_x, t_y], kN/cm² on the group's lines), "couple_traction" ([m], kN/cm
    /// on lines) or "point" ([f_x, f_y] or [f_x, f_y, moment], kN and kN·cm at every node).
    pub kind: String,
    pub components: Vec<f64>,
    /// Multiplied by the load factor λ (default true); false: held constant from the start.
    #[serde(default = "yes")]
    pub scaled: bool,
    /// Follower loads are refused: the solver is geometrically linear (dead loads only).
    #[serde(default)]
    pub follower: bool,
}

/// One `[[symmetry]]`: u_n = 0 and φ = 0 on a straight group.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SymmetryEntry {
    pub group: String,
    /// "x" (a line x = const, u_x = 0) or "y" (a line y = const, u_y = 0).
    pub normal: String,
}

/// `[geometry]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// plate_hole: hole radius a (cm); default 0.216.
    pub hole_radius: Option<f64>,
    /// plate_hole: side L of the quarter plate (cm); default 16.2 (75 a).
    pub plate_size: Option<f64>,
    /// shear_layer / biaxial: height h (cm); default 1 (layer), 2 (biaxial).
    pub height: Option<f64>,
    /// shear_layer / biaxial: width w (cm); default h/10 (layer), 1 (biaxial).
    pub width: Option<f64>,
}

/// `[mesh]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Element name, e.g. "Q9/Q4", "T6/T3", "Q9" (classical), "Q9b/Q4" (B̄).
    pub element: String,
    /// A gmsh `.msh` file (relative to the scene file); else the built-in structured mesh.
    pub file: Option<String>,
    /// plate_hole built-in: cells radially and around the hole (even), grading ratio of the
    /// outermost to the innermost ring.
    pub n_radial: Option<usize>,
    pub n_theta: Option<usize>,
    pub radial_grading: Option<f64>,
    /// shear_layer / biaxial built-in: cells in x and y.
    pub nx: Option<usize>,
    pub ny: Option<usize>,
    /// shear_layer built-in: ratio of the middle to the plate cell height (refines towards
    /// both plates); default 1.
    pub plate_grading: Option<f64>,
}

/// `[material]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// "micropolar", "elastic" (classical, φ dropped) or "micropolar_damage".
    pub model: String,
    /// Young's modulus (kN/cm²) and Poisson's ratio: required, except with model =
    /// "calibrated", which takes them from the file (the run fills them in).
    #[serde(rename = "E")]
    pub e: Option<f64>,
    pub nu: Option<f64>,
    /// model = "calibrated": the calibration.json of `fedem calibrate` (relative to the scene
    /// file's folder); its top-level λ, μ, μ_c, D are the linear micropolar law.
    pub calibration: Option<String>,
    /// model = "calibrated": "isotropic" (default: λ, μ, μ_c, D of the file) or
    /// "anisotropic" (the file's `tangent_6`, the RVE's condensed 6 × 6 law; problem =
    /// "general" only).
    pub law: Option<String>,
    /// The anisotropic law read from the calibration file (set by the run, not a key).
    #[serde(skip)]
    pub calibrated_tangent: Option<[f64; 36]>,
    /// Coupling number N = √(μ_c/(μ+μ_c)), 0 ≤ N < 1 (micropolar models).
    #[serde(rename = "N", default)]
    pub n: f64,
    /// Bending length l_b = √(D/4μ) (cm) (micropolar models).
    #[serde(default)]
    pub l_b: f64,
    /// micropolar_damage: threshold of the equivalent strain, softening end, law.
    pub k0: Option<f64>,
    pub k_f: Option<f64>,
    /// "exponential" (default) or "linear".
    pub softening: Option<String>,
    /// Upper bound of the damage (residual stiffness), default 0.99.
    pub d_max: Option<f64>,
    /// gradient_elastic: the internal length l (cm) of the simplified gradient law.
    pub l: Option<f64>,
}

/// `[loading]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    /// plate_hole: "exact" (exact Cosserat far field on right/top, default) or "traction";
    /// biaxial: "compression" (default) or "shear".
    pub mode: Option<String>,
    /// plate_hole: remote tension T (kN/cm²), default 1.
    #[serde(rename = "T")]
    pub t: Option<f64>,
    /// shear_layer / biaxial: top displacement at λ = 1 (cm); default 0.01 h (layer),
    /// 0.01 (biaxial).
    pub top_displacement: Option<f64>,
    /// shear_layer: φ = 0 on both plates (default true); false = free microrotation.
    pub clamp_phi: Option<bool>,
    /// biaxial: confining pressure on the sides (kN/cm², ≥ 0), default 0.
    pub confinement: Option<f64>,
    /// biaxial: u_y = 0 on every node (1D shear kinematics), default false.
    pub constrain_uy: Option<bool>,
    /// biaxial: imperfection (k0 weakened by `imperfection_factor` in a Gaussian spot).
    pub imperfection_center: Option<[f64; 2]>,
    pub imperfection_radius: Option<f64>,
    pub imperfection_factor: Option<f64>,
    /// gradient_elastic layer/bar: the plates' gradient conditions, "clamped" (u′ = 0 on
    /// both, default), "bottom_clamped" (the top free of double traction) or "free".
    pub plates: Option<String>,
    /// gradient_elastic layer/bar with plates = "bottom_clamped": double traction R̄ on the
    /// top plate (kN/cm), default 0.
    pub top_double_traction: Option<f64>,
}

/// `[solver]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// "newton" (load stepping to λ = 1) or "arclength"; default newton (arclength for
    /// micropolar_damage).
    pub method: Option<String>,
    /// Newton: number of load steps (default 1 for linear materials, 20 otherwise).
    pub steps: Option<usize>,
    pub max_iterations: Option<usize>,
    pub tol_residual: Option<f64>,
    pub tol_increment: Option<f64>,
    pub max_cutbacks: Option<usize>,
    /// arclength: stop once the load has fallen below this fraction of its peak (default 0.5).
    pub stop_fraction: Option<f64>,
    /// arclength: stop past this load factor (default 5).
    pub max_load_factor: Option<f64>,
    /// arclength: "auto" (default: dissipation-based once damage dissipates, for the damage
    /// law), "dissipation" or "cylindrical" (Crisfield throughout).
    pub path_control: Option<String>,
}

/// `[output]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Write the VTK series (default true).
    #[serde(default = "yes")]
    pub vtk: bool,
    /// Write every n-th converged step (default 1; the last step is always written).
    #[serde(default = "one")]
    pub vtk_every: usize,
    /// problem = "general": the curve's y is the reaction sum (if the group prescribes the
    /// component) or the mean nodal value of `monitor_component` on `monitor_group`; default:
    /// the first scaled non-zero `[[bc]]`, else the first scaled `[[load]]`.
    pub monitor_group: Option<String>,
    /// "ux", "uy" or "phi".
    pub monitor_component: Option<String>,
}

/// The physical range of Young's modulus (kN/cm²): 10 Pa to 2 × 10⁸ kN/cm².
pub const E_RANGE: (f64, f64) = (1e-6, 2e8);

/// The physical range of a specimen length (cm): 10 nm to 10 km.
pub const LENGTH_RANGE: (f64, f64) = (1e-6, 1e6);

/// The largest ratio of a material length (l_b, l) to the specimen's extent: 10³. Beyond it
/// the couple-stress (gradient) stiffness D/(μ L²) = 4 (l_b/L)² exceeds 4 × 10⁶ and the
/// response is the rigid-rotation limit to six digits; the constants would only overflow.
pub const MAX_LENGTH_RATIO: f64 = 1e3;

/// The largest a N / l_b of the plate with a hole: the closed forms (and the exact far field)
/// hold K_ν(a N / l_b), which underflows beyond 745; at 700, F < 16/700² = 3.3 × 10⁻⁵ for
/// any ν and N, and the SCF is Kirsch's to 2 × 10⁻⁵.
pub const MAX_HOLE_X: f64 = 700.0;

/// The range of a mesh grading ratio: 10⁻⁴ to 10⁴ (the shipped hole scene uses 400);
/// beyond it the smallest cell rounds away against the largest.
pub const GRADING_RANGE: (f64, f64) = (1e-4, 1e4);

/// The largest macro problem a run accepts, in DOFs. Measured (peak RSS of `fedem run` on
/// the shear layer, release build): 2.7 GB at 1.9 M DOFs (Q9/Q9, 400 × 400 cells) and
/// 0.84 GB at 0.48 M DOFs (T6/T6, 200 × 200), i.e. 1.4–1.8 kB per DOF for the mesh, the
/// sparse matrix and its factorization; 2 M DOFs keep a run within about 3.5 GB of a 24 GB
/// machine that several runs share.
pub const MAX_DOFS: f64 = 2.0e6;

/// Memory per DOF (bytes) quoted with [`MAX_DOFS`] (the measured upper end).
pub const BYTES_PER_DOF: f64 = 1.8e3;

/// The DOFs of a structured grid of `cells` quadrilateral cells (each split into two
/// triangles for T-elements) of element `et`, for a large grid: per cell one node of a linear
/// field, three of a Q8 field, four of a Q9 or T6 field; u has two components, φ one, the
/// relaxed gradient ψ four (on the corners), and the global variant of a second-gradient
/// element adds its bubble ψ and the multiplier ρ per element.
pub fn grid_dofs(et: &macro_fem::element::ElementType, cells: f64) -> f64 {
    use macro_fem::element::Shape;
    let per_cell = |s: Shape| match s {
        Shape::Q8 => 3.0,
        Shape::Q9 | Shape::T6 => 4.0,
        _ => 1.0,
    };
    let elements_per_cell = if et.u.is_triangle() { 2.0 } else { 1.0 };
    let mut dofs = 2.0 * per_cell(et.u) + et.phi.map_or(0.0, per_cell);
    if let Some(psi) = et.psi {
        dofs += 4.0 * per_cell(psi);
        if et.rho_global {
            dofs += elements_per_cell
                * 4.0
                * (f64::from(et.rho_modes) + if et.psi_bubble { 1.0 } else { 0.0 });
        }
    }
    cells * dofs
}

/// Refuses a structured grid of `n[0] × n[1]` cells whose DOFs exceed [`MAX_DOFS`], naming
/// `keys` (the two cell-count keys) with the count and the limit.
pub fn check_grid_size(
    v: &mut Validator,
    keys: [&str; 2],
    n: [usize; 2],
    et: &macro_fem::element::ElementType,
) {
    let cells = n[0] as f64 * n[1] as f64;
    let dofs = grid_dofs(et, cells);
    v.check(
        dofs <= MAX_DOFS,
        &format!("{} × {}", keys[0], keys[1]),
        format!(
            "{} × {} = {cells:e} cells of {} give about {dofs:.3e} DOFs; the limit is {MAX_DOFS:e} DOFs (about {:.1} GB at {:.1} kB per DOF for the sparse factorization, measured): use fewer cells",
            n[0],
            n[1],
            et.name(),
            MAX_DOFS * BYTES_PER_DOF / 1e9,
            BYTES_PER_DOF / 1e3
        ),
    );
}

fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}

impl MaterialSection {
    /// E (kN/cm²) of a validated scene: given, or filled in from the calibration file by the
    /// run (model = "calibrated").
    pub fn young(&self) -> f64 {
        self.e
            .expect("validated: E is given, or read from the calibration")
    }

    /// ν of a validated scene (as [`Self::young`]).
    pub fn poisson(&self) -> f64 {
        self.nu
            .expect("validated: nu is given, or read from the calibration")
    }
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            vtk: true,
            vtk_every: 1,
            monitor_group: None,
            monitor_component: None,
        }
    }
}

impl FemScene {
    pub fn hole_radius(&self) -> f64 {
        self.geometry.hole_radius.unwrap_or(0.216)
    }
    pub fn plate_size(&self) -> f64 {
        self.geometry.plate_size.unwrap_or(16.2)
    }
    pub fn height(&self) -> f64 {
        self.geometry
            .height
            .unwrap_or(if self.problem == "biaxial" { 2.0 } else { 1.0 })
    }
    pub fn width(&self) -> f64 {
        self.geometry.width.unwrap_or(match self.problem.as_str() {
            "biaxial" | "general" => 1.0,
            _ => self.height() / 10.0,
        })
    }
    pub fn is_damage(&self) -> bool {
        self.material.model == "micropolar_damage"
    }
    pub fn is_gradient(&self) -> bool {
        self.material.model == "gradient_elastic"
    }
}

impl Validate for FemScene {
    fn validate(&self, v: &mut Validator) {
        self.run.validate(v);
        v.check(
            ["plate_hole", "shear_layer", "biaxial", "general", "bar"]
                .contains(&self.problem.as_str()),
            "problem",
            format!(
                "must be \"plate_hole\", \"shear_layer\", \"biaxial\", \"general\" or \"bar\" (got \"{}\")",
                self.problem
            ),
        );
        self.validate_conditions(v);
        let et = macro_fem::element::ElementType::parse(&self.mesh.element);
        v.check(
            et.is_some(),
            "mesh.element",
            format!(
                "unknown element \"{}\": use T3, T6, Q4, Q8, Q9 (classical), T6/T3, T6/T6, Q9/Q4, Q9/Q9, Q8/Q4, Q8/Q8, T3/T3, Q4/Q4 (micropolar), a `b` after the u shape for B̄, or Q9F5L1, Q8F5L1, T6F4L1 (second gradient)",
                self.mesh.element
            ),
        );
        let m = &self.material;
        let models = [
            "micropolar",
            "elastic",
            "micropolar_damage",
            "gradient_elastic",
            "calibrated",
        ];
        v.check(
            models.contains(&m.model.as_str()),
            "material.model",
            format!(
                "must be \"micropolar\", \"elastic\", \"micropolar_damage\", \"gradient_elastic\" or \"calibrated\" (got \"{}\")",
                m.model
            ),
        );
        if m.model == "calibrated" {
            if let Some(l) = &m.law {
                v.check(
                    l == "isotropic" || l == "anisotropic",
                    "material.law",
                    format!("must be \"isotropic\" or \"anisotropic\" (got \"{l}\")"),
                );
                v.check(
                    l != "anisotropic" || self.problem == "general",
                    "material.law",
                    "law = \"anisotropic\" runs with problem = \"general\" only",
                );
            }
            v.check(
                m.calibration.is_some(),
                "material.calibration",
                "model = \"calibrated\" needs calibration = \"path/to/calibration.json\" (written by `fedem calibrate`)",
            );
            for (key, given) in [
                ("material.E", m.e.is_some()),
                ("material.nu", m.nu.is_some()),
                ("material.N", m.n != 0.0),
                ("material.l_b", m.l_b != 0.0),
            ] {
                v.check(
                    !given,
                    key,
                    "model = \"calibrated\" takes λ, μ, μ_c, D from the calibration file: do not give E, nu, N or l_b",
                );
            }
        } else {
            v.check(
                m.calibration.is_none(),
                "material.calibration",
                "only used by model = \"calibrated\"",
            );
            v.check(
                m.law.is_none(),
                "material.law",
                "only used by model = \"calibrated\"",
            );
            match m.e {
                None => v.fail(
                    "material.E",
                    format!(
                        "required by model = \"{}\" (Young's modulus, kN/cm²)",
                        m.model
                    ),
                ),
                Some(e) => v.check(
                    e.is_finite() && (E_RANGE.0..=E_RANGE.1).contains(&e),
                    "material.E",
                    format!(
                        "must lie in [{:e}, {:e}] kN/cm² (got {}): from 10 Pa (soft gels) to about 10⁴ times steel's 2.1e4 kN/cm²; beyond it stiffness sums overflow or vanish in double precision",
                        E_RANGE.0,
                        E_RANGE.1,
                        num(e)
                    ),
                ),
            }
            match m.nu {
                None => v.fail(
                    "material.nu",
                    format!("required by model = \"{}\" (Poisson's ratio)", m.model),
                ),
                Some(nu) => v.check(
                    nu.is_finite() && nu > -1.0 && nu < 0.5,
                    "material.nu",
                    format!("must lie in (−1, 0.5) (got {nu})"),
                ),
            }
        }
        if self.is_gradient() {
            self.validate_gradient(v);
        } else if m.model != "elastic" {
            v.in_half_open("material.N", m.n, 0.0, 1.0);
            v.non_negative("material.l_b", m.l_b);
            if let Some(et) = et {
                v.check(
                    et.phi.is_some(),
                    "mesh.element",
                    format!(
                        "a micropolar material needs a micropolar element (u/φ, e.g. \"{}/{}\")",
                        self.mesh.element,
                        macro_fem::element::ElementType::parse(&self.mesh.element)
                            .map_or("Q4".into(), |e| format!("{:?}", e.u.linear()))
                    ),
                );
            }
        } else if let Some(et) = et {
            v.check(
                et.phi.is_none() && !et.is_gradient(),
                "mesh.element",
                "the classical \"elastic\" material needs a classical element (T3, T6, Q4, Q8, Q9)",
            );
        }
        if !self.is_gradient() {
            self.refuse_gradient_keys(v);
        }
        if self.is_damage() {
            match m.k0 {
                Some(k0) => v.positive("material.k0", k0),
                None => v.fail("material.k0", "required by micropolar_damage"),
            }
            match (m.k0, m.k_f) {
                (Some(k0), Some(kf)) => v.check(
                    kf.is_finite() && kf > k0,
                    "material.k_f",
                    format!("must be > k0 = {k0} (got {kf})"),
                ),
                (_, None) => v.fail("material.k_f", "required by micropolar_damage"),
                _ => {}
            }
            if let Some(s) = &m.softening {
                v.check(
                    s == "exponential" || s == "linear",
                    "material.softening",
                    "must be \"exponential\" or \"linear\"",
                );
            }
            if let Some(d) = m.d_max {
                v.in_half_open("material.d_max", d, 0.0, 1.0);
            }
            v.check(
                self.problem == "biaxial" || self.problem == "general",
                "material.model",
                "micropolar_damage runs with problem = \"biaxial\" or \"general\"",
            );
        } else {
            for (k, x) in [
                ("material.k0", m.k0),
                ("material.k_f", m.k_f),
                ("material.d_max", m.d_max),
            ] {
                v.check(x.is_none(), k, "only used by micropolar_damage");
            }
        }
        if self.problem == "biaxial" {
            v.check(
                self.is_damage(),
                "material.model",
                "problem = \"biaxial\" needs model = \"micropolar_damage\"",
            );
        }
        self.validate_geometry(v);
        if self.problem == "plate_hole" {
            v.check(
                self.plate_size() > self.hole_radius(),
                "geometry.plate_size",
                format!(
                    "must exceed the hole radius {} (got {})",
                    self.hole_radius(),
                    self.plate_size()
                ),
            );
            if let Some(mode) = &self.loading.mode {
                v.check(
                    mode == "exact" || mode == "traction",
                    "loading.mode",
                    "plate_hole: must be \"exact\" or \"traction\"",
                );
            }
        }
        if self.problem == "biaxial" {
            if let Some(mode) = &self.loading.mode {
                v.check(
                    mode == "compression" || mode == "shear",
                    "loading.mode",
                    "biaxial: must be \"compression\" or \"shear\"",
                );
            }
            if let Some(c) = self.loading.confinement {
                v.non_negative("loading.confinement", c);
            }
            if let Some(f) = self.loading.imperfection_factor {
                v.in_closed("loading.imperfection_factor", f, 0.0, 1.0);
            }
            if let Some(r) = self.loading.imperfection_radius {
                v.positive("loading.imperfection_radius", r);
            }
        }
        if let Some(c) = self.loading.imperfection_center {
            v.check(
                c.iter().all(|x| x.is_finite()),
                "loading.imperfection_center",
                format!(
                    "must be a finite point [x, y] (cm) (got [{}, {}])",
                    c[0], c[1]
                ),
            );
        }
        let e = self.material.e.filter(|e| e.is_finite() && *e > 0.0);
        if let Some(t) = self.loading.t {
            v.check(
                t.is_finite() && t != 0.0,
                "loading.T",
                format!(
                    "must be a finite, non-zero remote tension (kN/cm²; the SCF is σ_xx / T) (got {})",
                    num(t)
                ),
            );
            if let Some(e) = e {
                v.check(
                    t.is_nan() || t.abs() <= e,
                    "loading.T",
                    format!(
                        "|T| = {} exceeds E = {}: a remote strain beyond 1, outside the geometrically linear model",
                        num(t.abs()),
                        num(e)
                    ),
                );
            }
        }
        if let Some(u) = self.loading.top_displacement {
            v.check(
                u.is_finite() && u != 0.0,
                "loading.top_displacement",
                "must be a finite non-zero displacement",
            );
            let h = self.height();
            v.check(
                !(u.abs() > h && ["shear_layer", "bar", "biaxial"].contains(&self.problem.as_str())),
                "loading.top_displacement",
                format!(
                    "|{}| exceeds the height {} cm: a strain beyond 1, outside the geometrically linear model",
                    num(u),
                    num(h)
                ),
            );
        }
        let ms = &self.mesh;
        for (k, x) in [
            ("mesh.n_radial", ms.n_radial),
            ("mesh.n_theta", ms.n_theta),
            ("mesh.nx", ms.nx),
            ("mesh.ny", ms.ny),
        ] {
            if let Some(x) = x {
                v.check(
                    (1..=100_000).contains(&x),
                    k,
                    format!("must be in 1..=100000 (got {x})"),
                );
            }
        }
        if let (Some(et), None) = (et, &ms.file) {
            match self.problem.as_str() {
                "plate_hole" => check_grid_size(
                    v,
                    ["mesh.n_radial", "mesh.n_theta"],
                    [ms.n_radial.unwrap_or(32), ms.n_theta.unwrap_or(32)],
                    &et,
                ),
                "shear_layer" | "bar" => check_grid_size(
                    v,
                    ["mesh.nx", "mesh.ny"],
                    [ms.nx.unwrap_or(1), ms.ny.unwrap_or(32)],
                    &et,
                ),
                _ => check_grid_size(
                    v,
                    ["mesh.nx", "mesh.ny"],
                    [ms.nx.unwrap_or(12), ms.ny.unwrap_or(24)],
                    &et,
                ),
            }
        }
        if let Some(n) = ms.n_theta {
            v.check(
                n % 2 == 0,
                "mesh.n_theta",
                format!("must be even (got {n})"),
            );
        }
        for (k, x) in [
            ("mesh.radial_grading", ms.radial_grading),
            ("mesh.plate_grading", ms.plate_grading),
        ] {
            if let Some(x) = x {
                v.check(
                    x.is_finite() && (GRADING_RANGE.0..=GRADING_RANGE.1).contains(&x),
                    k,
                    format!(
                        "must lie in [{:e}, {:e}] (got {}): the ratio of the largest to the smallest cell; beyond it the smallest cell rounds away against the largest",
                        GRADING_RANGE.0,
                        GRADING_RANGE.1,
                        num(x)
                    ),
                );
            }
        }
        let s = &self.solver;
        if let Some(m) = &s.method {
            v.check(
                m == "newton" || m == "arclength",
                "solver.method",
                "must be \"newton\" or \"arclength\"",
            );
        }
        if let Some(n) = s.steps {
            v.check(n >= 1, "solver.steps", "must be ≥ 1");
        }
        if let Some(n) = s.max_iterations {
            v.check(n >= 1, "solver.max_iterations", "must be ≥ 1");
        }
        for (k, x) in [
            ("solver.tol_residual", s.tol_residual),
            ("solver.tol_increment", s.tol_increment),
        ] {
            if let Some(x) = x {
                v.check(
                    x > 0.0 && x < 1.0,
                    k,
                    format!("must lie in (0, 1) (got {x})"),
                );
            }
        }
        if let Some(f) = s.stop_fraction {
            v.in_half_open("solver.stop_fraction", f, 0.0, 1.0);
        }
        if let Some(x) = s.max_load_factor {
            v.positive("solver.max_load_factor", x);
        }
        if let Some(c) = &s.path_control {
            v.check(
                ["auto", "dissipation", "cylindrical"].contains(&c.as_str()),
                "solver.path_control",
                format!("must be \"auto\", \"dissipation\" or \"cylindrical\" (got \"{c}\")"),
            );
        }
        v.check(
            self.output.vtk_every >= 1,
            "output.vtk_every",
            "must be ≥ 1",
        );
    }
}

impl FemScene {
    /// `[geometry]`: every length the problem uses (given or default) in [`LENGTH_RANGE`];
    /// the plate at most 10⁴ hole radii, the layer's or specimen's sides within 10⁴ of each
    /// other (a cell of the structured mesh is then no flatter than 10⁻⁴ per cell count, far
    /// from the degenerate-element test); for the micropolar plate with a hole,
    /// a N / l_b ≤ [`MAX_HOLE_X`].
    fn validate_geometry(&self, v: &mut Validator) {
        let g = &self.geometry;
        let range = |v: &mut Validator, key: &str, given: Option<f64>, x: f64| {
            v.check(
                x.is_finite() && (LENGTH_RANGE.0..=LENGTH_RANGE.1).contains(&x),
                key,
                format!(
                    "must lie in [{:e}, {:e}] cm (got {}{}): a specimen from 10 nm to 10 km in fedem's units (kN, cm); beyond it element Jacobians (length²) under- or overflow",
                    LENGTH_RANGE.0,
                    LENGTH_RANGE.1,
                    num(x),
                    if given.is_some() { "" } else { ", the default" }
                ),
            );
        };
        let ok = |x: f64| x.is_finite() && x > 0.0;
        match self.problem.as_str() {
            "plate_hole" => {
                let (a, l) = (self.hole_radius(), self.plate_size());
                range(v, "geometry.hole_radius", g.hole_radius, a);
                range(v, "geometry.plate_size", g.plate_size, l);
                if ok(a) && ok(l) {
                    v.check(
                        l <= 1e4 * a,
                        "geometry.plate_size",
                        format!("must be at most 10⁴ hole radii (got L / a = {:e})", l / a),
                    );
                }
                let m = &self.material;
                let micropolar = !matches!(m.model.as_str(), "elastic" | "calibrated");
                if micropolar && m.n > 0.0 && m.n < 1.0 && m.l_b.is_finite() && ok(a) {
                    let x = a * m.n / m.l_b;
                    v.check(
                        x <= MAX_HOLE_X,
                        "material.l_b",
                        format!(
                            "a N / l_b = {x:e} exceeds {MAX_HOLE_X}: the hole's closed form and exact far field hold K_ν(a N / l_b), which underflows; the response is Kirsch's to 2e-5 there: use N = 0 (or l_b ≥ {:.4e} cm)",
                            a * m.n / MAX_HOLE_X
                        ),
                    );
                }
            }
            "general" => {
                for (k, x) in [("geometry.height", g.height), ("geometry.width", g.width)] {
                    if let Some(x) = x {
                        range(v, k, Some(x), x);
                    }
                }
            }
            _ => {
                let (h, w) = (self.height(), self.width());
                range(v, "geometry.height", g.height, h);
                range(v, "geometry.width", g.width, w);
                if ok(h) && ok(w) {
                    v.check(
                        (1e-4..=1e4).contains(&(w / h)),
                        "geometry.width",
                        format!(
                            "must lie within 10⁴ of the height (got w / h = {:e})",
                            w / h
                        ),
                    );
                }
            }
        }
    }

    /// Static checks of `[[bc]]`, `[[load]]`, `[[symmetry]]` and the monitor (the groups are
    /// checked against the mesh when it is built).
    fn validate_conditions(&self, v: &mut Validator) {
        // Without φ: the classical and the second-gradient materials.
        let classical = self.material.model == "elastic" || self.is_gradient();
        let components: &[&str] = if self.is_gradient() {
            &["ux", "uy", "dux_dx", "dux_dy", "duy_dx", "duy_dy"]
        } else {
            &["ux", "uy", "phi"]
        };
        for (i, b) in self.bc.iter().enumerate() {
            let k = |f: &str| format!("bc[{i}].{f}");
            v.check(
                !b.group.is_empty(),
                &k("group"),
                "must name a physical group",
            );
            v.check(
                components.contains(&b.component.as_str()),
                &k("component"),
                format!(
                    "must be one of {} for model = \"{}\" (got \"{}\")",
                    components.join(", "),
                    self.material.model,
                    b.component
                ),
            );
            v.finite(&k("value"), b.value);
            if classical {
                v.check(
                    b.component != "phi",
                    &k("component"),
                    "\"phi\" needs a micropolar material (model = \"elastic\" has no φ)",
                );
            }
        }
        for (i, l) in self.load.iter().enumerate() {
            let k = |f: &str| format!("load[{i}].{f}");
            v.check(
                !l.group.is_empty(),
                &k("group"),
                "must name a physical group",
            );
            let n = l.components.len();
            match l.kind.as_str() {
                "traction" => v.check(n == 2, &k("components"), "traction: [t_x, t_y]"),
                "couple_traction" => {
                    v.check(n == 1, &k("components"), "couple_traction: [m]");
                    v.check(
                        !classical,
                        &k("kind"),
                        "a couple traction needs a micropolar material",
                    );
                }
                "point" => {
                    v.check(
                        n == 2 || n == 3,
                        &k("components"),
                        "point: [f_x, f_y] or [f_x, f_y, moment]",
                    );
                    v.check(
                        !(classical && n == 3 && l.components[2] != 0.0),
                        &k("components"),
                        "a point moment needs a micropolar material",
                    );
                }
                "double_traction" => {
                    v.check(n == 2, &k("components"), "double_traction: [R_x, R_y]");
                    v.check(
                        self.is_gradient(),
                        &k("kind"),
                        "a double traction needs model = \"gradient_elastic\"",
                    );
                }
                other => v.fail(
                    &k("kind"),
                    format!(
                        "must be \"traction\", \"couple_traction\", \"point\" or \"double_traction\" (got \"{other}\")"
                    ),
                ),
            }
            v.check(
                l.components.iter().all(|x| x.is_finite()),
                &k("components"),
                "must be finite numbers",
            );
            v.check(
                !l.follower,
                &k("follower"),
                "follower loads need a finite-strain formulation; fedem's FE solver is geometrically linear, so loads are dead loads (follower = false)",
            );
        }
        for (i, s) in self.symmetry.iter().enumerate() {
            let k = |f: &str| format!("symmetry[{i}].{f}");
            v.check(
                !s.group.is_empty(),
                &k("group"),
                "must name a physical group",
            );
            v.check(
                s.normal == "x" || s.normal == "y",
                &k("normal"),
                format!("must be \"x\" or \"y\" (got \"{}\")", s.normal),
            );
        }
        if self.problem == "general" {
            v.check(
                !self.bc.is_empty() || !self.symmetry.is_empty(),
                "bc",
                "problem = \"general\" takes its supports from [[bc]] and [[symmetry]]: give at least one",
            );
        }
        if let Some(c) = &self.output.monitor_component {
            v.check(
                components.contains(&c.as_str()),
                "output.monitor_component",
                format!("must be one of {} (got \"{c}\")", components.join(", ")),
            );
        }
        v.check(
            self.output.monitor_group.is_some() == self.output.monitor_component.is_some(),
            "output.monitor_group",
            "monitor_group and monitor_component go together",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use macro_fem::bc::BoundaryConditions;
    use macro_fem::element::ElementType;
    use macro_fem::material::Formulation;

    /// The DOF estimate of the size cap is the asymptotic count of a structured grid: on
    /// 40 × 40 cells the true count exceeds it only by the extra row and column of nodes
    /// (≤ (41/40)² − 1 ≈ 5 %, plus the triangles' diagonals, which the estimate includes).
    #[test]
    fn grid_dofs_estimates_the_dofs_of_a_structured_mesh() {
        for name in [
            "Q4/Q4", "Q9/Q4", "Q9/Q9", "Q8/Q8", "T3/T3", "T6/T3", "T6/T6", "Q9", "Q9F5L1",
            "Q9F5L1g", "T6F4L1g",
        ] {
            let et = ElementType::parse(name).unwrap();
            let mesh = meshes::structured::rectangle(
                et.cell_kind(),
                [0.0; 2],
                [1.0, 1.0],
                [40, 40],
                [1.0, 1.0],
            )
            .unwrap();
            let f = if et.is_gradient() {
                Formulation::Gradient
            } else if et.phi.is_some() {
                Formulation::Micropolar
            } else {
                Formulation::Classical
            };
            let model = macro_fem::Model::new(mesh, et, f, &BoundaryConditions::default()).unwrap();
            let ratio = model.dofs.n_dofs as f64 / grid_dofs(&et, 1600.0);
            assert!(
                (1.0..1.06).contains(&ratio),
                "{name}: true/estimate {ratio}"
            );
        }
    }
}
