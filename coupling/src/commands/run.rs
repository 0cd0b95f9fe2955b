//! `fedem run [SCENE.toml]`: a macro run, FE (kind = "fem") or FE² (kind = "fe2").
//!
//! The FE path builds the mesh (a gmsh file or the built-in structured mesh), the material
//! and the boundary conditions of the scene's problem (FE_PROBLEMS.md: plate with a hole,
//! shear layer; the biaxial localization specimen), solves it (Newton load stepping or
//! arc-length) and writes `summary.json`, the VTK series (`fem.pvd`: u, φ at the nodes;
//! `gauss.pvd`: T, M and the material history at the Gauss points) and `load_curve.png`.

use super::SceneArgs;
use crate::error::{FedemError, Result};
use crate::output::{self, Curve, OutDir, StoppedBy, Summary, finite_json};
use crate::scene::fem::FemScene;
use crate::scene::{self, Loaded, SceneSource};
use macro_fem::analytic;
use macro_fem::bc::{Axis, BoundaryConditions, Component, Load, Symmetry};
use macro_fem::element::ElementType;
use macro_fem::material::{
    Formulation, LinearElastic, LinearMicropolar, Material, MicropolarConstants,
};
use macro_fem::problems::{
    BiaxialProblem, DamageParams, Engineering, HoleLoading, HoleProblem, Imperfection,
    LayerProblem, PathSettings, prescribes,
};
use macro_fem::solve::arclength::{ArcLengthOptions, PathControl};
use macro_fem::solve::newton::PathEnd;
use macro_fem::{FemError, Model, Solver, SolverOptions, StepReport, post};
use meshes::Mesh;
use meshes::vtk::{Field, Grid, Series};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The second-gradient (`model = "gradient_elastic"`) runs.
mod gradient;

/// The embedded default scene (`fedem run` with no argument): FE² biaxial compression with
/// beam-bonded Voronoi RVEs at every Gauss point (`scenes/default.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../../scenes/default.toml");

/// Runs a macro scene; with no scene, the embedded default scene.
pub fn run(args: &SceneArgs) -> Result<()> {
    let src = args.source(Some(DEFAULT_SCENE))?;
    let kind = src.kind()?;
    match kind.as_str() {
        "fem" => run_fem(&src, args),
        "fe2" => crate::fe2::run(&src, args),
        other => Err(FedemError::input(
            &src.name(),
            Some("kind"),
            format!("is \"{other}\"; `fedem run` runs kind = \"fem\" or \"fe2\" scenes"),
        )),
    }
}

fn fem_err(name: &str, e: FemError) -> FedemError {
    match e {
        FemError::Input(m) => FedemError::input(name, None, m),
        FemError::Numerical {
            what,
            location,
            when,
        } => FedemError::numerical(what, location, when),
    }
}

/// The mesh of a scene: the gmsh file (relative to the scene's folder) or the built-in one.
pub fn scene_mesh(sc: &FemScene, scene_path: Option<&Path>, name: &str) -> Result<Mesh> {
    let et = ElementType::parse(&sc.mesh.element).expect("validated");
    if let Some(f) = &sc.mesh.file {
        let p = match scene_path.and_then(Path::parent) {
            Some(dir) if Path::new(f).is_relative() => dir.join(f),
            _ => PathBuf::from(f),
        };
        let mesh = meshes::gmsh::read(&p).map_err(|e| {
            FedemError::input(name, Some("mesh.file"), format!("{}: {e}", p.display()))
        })?;
        check_mesh_geometry(sc, &mesh, &p.display().to_string(), name)?;
        return Ok(mesh);
    }
    let bad = |e: meshes::structured::StructuredError| FedemError::input(name, Some("mesh"), e.0);
    match sc.problem.as_str() {
        "plate_hole" => {
            let a = sc.hole_radius();
            meshes::structured::quarter_plate_with_hole(
                et.cell_kind(),
                a,
                sc.plate_size(),
                sc.mesh.n_radial.unwrap_or(32),
                sc.mesh.n_theta.unwrap_or(32),
                sc.mesh.radial_grading.unwrap_or(60.0),
            )
            .map_err(bad)
        }
        "shear_layer" | "bar" => {
            let (h, w) = (sc.height(), sc.width());
            let ny = sc.mesh.ny.unwrap_or(32);
            let r = sc.mesh.plate_grading.unwrap_or(1.0);
            let half = meshes::structured::graded(ny.div_ceil(2), r);
            let mut t: Vec<f64> = half.iter().map(|s| 0.5 * s).collect();
            for s in half.iter().rev().skip(1) {
                t.push(1.0 - 0.5 * s);
            }
            let nx = sc.mesh.nx.unwrap_or(1);
            let map = move |s: f64, tt: f64| [s * w, tt * h];
            let side = |sd: meshes::structured::Side, _p: f64| match sd {
                meshes::structured::Side::Bottom => "bottom",
                meshes::structured::Side::Right => "right",
                meshes::structured::Side::Top => "top",
                meshes::structured::Side::Left => "left",
            };
            meshes::structured::Block {
                kind: et.cell_kind(),
                s: meshes::structured::graded(nx, 1.0),
                t,
                map: &map,
                side_group: &side,
            }
            .build()
            .map_err(bad)
        }
        _ => {
            let (h, w) = (sc.height(), sc.width());
            let nx = sc.mesh.nx.unwrap_or(12);
            let ny = sc.mesh.ny.unwrap_or(24);
            meshes::structured::rectangle(et.cell_kind(), [0.0; 2], [w, h], [nx, ny], [1.0, 1.0])
                .map_err(bad)
        }
    }
}

/// The bounding box (lower, upper corner) of the nodes of the mesh's 2D cells.
fn bounding_box(mesh: &Mesh) -> ([f64; 2], [f64; 2]) {
    let mut used = vec![false; mesh.nodes.len()];
    for c in mesh.domain_cells() {
        for &n in &c.nodes {
            used[n] = true;
        }
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (p, _) in mesh.nodes.iter().zip(&used).filter(|(_, u)| **u) {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    (lo, hi)
}

/// The material's lengths against the specimen (the mesh's larger side L): the bending
/// length l_b (micropolar models) and the internal length l (gradient_elastic) at most
/// [`scene::fem::MAX_LENGTH_RATIO`] × L. Beyond it the response is the rigid-rotation (or
/// rigid-gradient) limit and the constants D = 4 μ l_b² only head for overflow (l_b = 1e300
/// gave "material returned a non-finite stress" with no key).
pub fn check_material_lengths(sc: &FemScene, mesh: &Mesh, name: &str) -> Result<()> {
    let (lo, hi) = bounding_box(mesh);
    let l = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let limit = scene::fem::MAX_LENGTH_RATIO * l;
    let m = &sc.material;
    let mut bad = Vec::new();
    for (key, x) in [
        ("material.l_b", (m.model != "elastic").then_some(m.l_b)),
        ("material.l", m.l),
    ] {
        if let Some(x) = x
            && (x.is_nan() || x > limit)
        {
            bad.push(crate::error::Violation {
                file: name.to_string(),
                key: Some(key.to_string()),
                line: None,
                rule: format!(
                    "is {} cm, more than {:e} times the specimen's size {} cm (limit {limit:e} cm): the response is the limit of an infinite internal length there to six digits, and the stiffness D ∝ length² heads for overflow",
                    scene::validate::num(x),
                    scene::fem::MAX_LENGTH_RATIO,
                    scene::validate::num(l)
                ),
            });
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(FedemError::Input(bad))
    }
}

/// Relative tolerance (of the mesh's extent) within which a gmsh mesh must reproduce the
/// scene's geometry: far above the 16 digits gmsh writes, far below any intended change.
pub const GEOMETRY_TOL: f64 = 1e-6;

/// Checks a gmsh mesh against the geometry the scene's problem uses (`geometry.*`, given or
/// default): the plate with a hole spans [0, L]² with the hole's nodes at distance a from
/// the origin (the exact far field, the SCF node and the reference all use a and the origin);
/// the layer and the biaxial specimen span w × h (g_app = τ h / U with τ = R_x / w; the
/// biaxial imperfection sits at a point of [0, w] × [0, h]). A mismatch is bad input naming
/// the key, the mesh file and both values; `problem = "general"` takes its geometry from
/// the mesh alone.
pub fn check_mesh_geometry(sc: &FemScene, mesh: &Mesh, file: &str, name: &str) -> Result<()> {
    let (lo, hi) = bounding_box(mesh);
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(extent.is_finite() && extent > 0.0) {
        return Err(FedemError::input(
            name,
            Some("mesh.file"),
            format!("{file}: the mesh's 2D cells span no area"),
        ));
    }
    let tol = GEOMETRY_TOL * extent;
    let g = &sc.geometry;
    let mut bad: Vec<crate::error::Violation> = Vec::new();
    let mut push = |key: &str, rule: String| {
        bad.push(crate::error::Violation {
            file: name.to_string(),
            key: Some(key.to_string()),
            line: None,
            rule,
        })
    };
    let mut expect = |key: &str, given: Option<f64>, ours: f64, mesh_value: f64, what: &str| {
        if (ours - mesh_value).abs() > tol {
            push(
                key,
                format!(
                    "is {ours}{} but the mesh {file} has {what} {mesh_value} (they must agree within {GEOMETRY_TOL:e} of the mesh's extent): set {key} to the mesh's value or use a mesh of this geometry",
                    if given.is_some() { "" } else { " (default)" }
                ),
            );
        }
    };
    let origin_expected = match sc.problem.as_str() {
        "plate_hole" => {
            let l = sc.plate_size();
            for (i, axis) in ["x", "y"].iter().enumerate() {
                expect(
                    "geometry.plate_size",
                    g.plate_size,
                    l,
                    hi[i],
                    &format!("its outer edge at {axis} ="),
                );
            }
            if let Some(hole) = mesh.group("hole", None) {
                let r = mesh
                    .nodes_in(hole)
                    .iter()
                    .map(|&n| mesh.nodes[n][0].hypot(mesh.nodes[n][1]))
                    .fold(f64::INFINITY, f64::min);
                expect(
                    "geometry.hole_radius",
                    g.hole_radius,
                    sc.hole_radius(),
                    r,
                    "the nodes of its group \"hole\" at a distance from the origin of",
                );
            } else {
                push(
                    "mesh.file",
                    format!("{file} has no physical group \"hole\" (problem = \"plate_hole\")"),
                );
            }
            Some("the quarter plate [0, L]² about the hole's centre at the origin")
        }
        "shear_layer" | "bar" | "biaxial" => {
            expect(
                "geometry.width",
                g.width,
                sc.width(),
                hi[0] - lo[0],
                "a width (x extent) of",
            );
            expect(
                "geometry.height",
                g.height,
                sc.height(),
                hi[1] - lo[1],
                "a height (y extent) of",
            );
            (sc.problem == "biaxial").then_some(
                "the specimen [0, w] × [0, h] (the imperfection is placed in these coordinates)",
            )
        }
        _ => None,
    };
    if let Some(what) = origin_expected
        && (lo[0].abs() > tol || lo[1].abs() > tol)
    {
        push(
            "mesh.file",
            format!(
                "{file} starts at ({}, {}); problem = \"{}\" is {what}",
                lo[0], lo[1], sc.problem
            ),
        );
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(FedemError::Input(bad))
    }
}

fn options(sc: &FemScene) -> SolverOptions {
    let d = SolverOptions::default();
    SolverOptions {
        max_iterations: sc.solver.max_iterations.unwrap_or(d.max_iterations),
        tol_residual: sc.solver.tol_residual.unwrap_or(d.tol_residual),
        tol_increment: sc.solver.tol_increment.unwrap_or(d.tol_increment),
        max_cutbacks: sc.solver.max_cutbacks.unwrap_or(d.max_cutbacks),
        max_steps: sc.run.max_steps.min(usize::MAX as u64) as usize,
        preload_steps: d.preload_steps,
    }
}

/// VTK output of one converged step.
struct VtkOut {
    dir: PathBuf,
    mesh_series: Series,
    gauss_series: Series,
    every: usize,
    enabled: bool,
}

impl VtkOut {
    fn write<M: Material>(&mut self, s: &Solver<'_, M>, time: f64, force: bool) -> Result<()> {
        if !self.enabled || (!force && !s.reports.len().is_multiple_of(self.every)) {
            return Ok(());
        }
        let m = s.model;
        let mut g = Grid::from_mesh(&m.mesh);
        g.add_point_field(Field::vector2("u", &m.nodal_u(&s.u)));
        if m.formulation == Formulation::Micropolar {
            g.add_point_field(Field::scalar("phi", m.nodal_phi(&s.u)));
        }
        let io = |e: meshes::vtk::VtkError| FedemError::Io {
            path: e.path.clone(),
            source: std::io::Error::other(e.message),
        };
        if m.formulation == Formulation::Gradient {
            gradient::add_nodal_fields(s, &mut g);
        }
        self.mesh_series
            .push(&self.dir, "fem", time, &g)
            .map_err(io)?;
        let go = s.gauss_output();
        let mut c = Grid::gauss_cloud(go.x.clone(), &go.element_id, &go.point);
        c.add_point_field(Field::tensor("T", 4, go.stress.clone()));
        if m.formulation == Formulation::Gradient {
            gradient::add_gauss_fields(s, &go, &mut c);
        }
        if m.formulation == Formulation::Micropolar {
            let mv: Vec<[f64; 2]> = go.couple.chunks(2).map(|c| [c[0], c[1]]).collect();
            c.add_point_field(Field::vector2("M", &mv));
        }
        let loc = s.localization();
        if loc.len() == go.x.len() {
            c.add_point_field(Field::scalar(
                "acoustic_ratio",
                loc.iter().map(|l| l.ratio).collect(),
            ));
            c.add_point_field(Field::scalar(
                "critical_band_angle_deg",
                loc.iter().map(|l| l.band_angle_to_y_deg()).collect(),
            ));
        }
        let nh = go.history_names.len();
        for (k, name) in go.history_names.iter().enumerate() {
            c.add_point_field(Field::scalar(
                name,
                (0..go.x.len()).map(|i| go.history[i * nh + k]).collect(),
            ));
        }
        self.gauss_series
            .push(&self.dir, "gauss", time, &c)
            .map_err(io)?;
        Ok(())
    }

    fn finish(&self) -> Result<()> {
        if !self.enabled {
            return Ok(());
        }
        let io = |e: meshes::vtk::VtkError| FedemError::Io {
            path: e.path.clone(),
            source: std::io::Error::other(e.message),
        };
        self.mesh_series
            .write_pvd(&self.dir.join("fem.pvd"))
            .map_err(io)?;
        self.gauss_series
            .write_pvd(&self.dir.join("gauss.pvd"))
            .map_err(io)
    }
}

/// What a run produced, before it is written.
struct Outcome {
    /// The conditions that applied: (source, description).
    conditions: Vec<(String, String)>,
    curve: Curve,
    results: Vec<(String, Option<f64>)>,
    reports: Vec<StepReport>,
    end: PathEnd,
    elements: usize,
    dofs: usize,
    gauss_points: usize,
}

fn run_fem(src: &SceneSource, args: &SceneArgs) -> Result<()> {
    let start = Instant::now();
    let mut loaded: Loaded<FemScene> = scene::load(src, "fem")?;
    let calibration = resolve_calibrated(&mut loaded.scene, src.path.as_deref(), &loaded.name)?;
    let sc = &loaded.scene;
    let threads = sc.run.effective_threads();
    let out = OutDir::create_for_run(&args.out_dir(&loaded.stem))?;
    std::fs::write(out.file("scene.toml"), &loaded.effective_toml)
        .map_err(|e| FedemError::io(out.file("scene.toml"), e))?;
    let name = loaded.name.clone();
    let mesh = scene_mesh(sc, src.path.as_deref(), &name)?;
    check_material_lengths(sc, &mesh, &name)?;
    let mut vtk = VtkOut {
        dir: out.path().to_path_buf(),
        mesh_series: Series::default(),
        gauss_series: Series::default(),
        every: sc.output.vtk_every,
        enabled: sc.output.vtk,
    };
    let result = output::with_threads(threads, || solve_scene(sc, mesh, &name, &mut vtk));
    let mut summary = Summary::new("run", &loaded, sc.seed, threads, start);
    summary.command = if args.command_line.is_empty() {
        "run".into()
    } else {
        args.command_line.clone()
    };
    let k = constants(sc);
    let mut material = serde_json::Map::new();
    material.insert("model".into(), json!(sc.material.model));
    for (key, v) in [
        ("lambda", Some(k.lambda)),
        ("mu", Some(k.mu)),
        ("mu_c", Some(k.mu_c)),
        ("D", Some(k.d)),
        ("l_b", Some(k.l_b())),
        ("N", Some(k.coupling_number())),
        ("coupling_length_c", k.coupling_length()),
        ("seed_l_c", k.seed_l_c()),
    ] {
        material.insert(
            key.into(),
            v.map_or(Value::Null, |x| finite_json(x, key).unwrap_or(Value::Null)),
        );
    }
    if sc.is_gradient() {
        gradient::material_constants(sc, &mut material);
    }
    summary
        .extra
        .insert("material_constants".into(), Value::Object(material));
    summary
        .extra
        .insert("element".into(), json!(sc.mesh.element));
    if let Some(note) = sc
        .material
        .nu
        .and_then(|nu| locking_note(&sc.mesh.element, nu))
    {
        eprintln!("fedem: warning: {note}");
        summary.extra.insert("notes".into(), json!([note]));
    }
    if let Some(p) = &calibration {
        summary.extra.insert("calibration".into(), json!(p));
        let law = sc.material.law.as_deref().unwrap_or("isotropic");
        summary.extra.insert("calibrated_law".into(), json!(law));
    }
    match result {
        Ok(o) => {
            summary.curve = o.curve.clone();
            summary.counts.steps = Some(o.reports.len() as u64);
            summary.counts.elements = Some(o.elements as u64);
            summary.counts.dofs = Some(o.dofs as u64);
            summary.counts.gauss_points = Some(o.gauss_points as u64);
            for (key, v) in &o.results {
                let val = match v.map(|x| finite_json(x, &format!("results.{key}"))) {
                    Some(Ok(x)) => x,
                    Some(Err(e)) => return Err(summary.fail(&out, start, e)),
                    None => Value::Null,
                };
                summary.results.insert(key.clone(), val);
            }
            summary.extra.insert(
                "steps".into(),
                serde_json::to_value(&o.reports).unwrap_or(Value::Null),
            );
            summary.extra.insert(
                "conditions".into(),
                Value::Array(
                    o.conditions
                        .iter()
                        .map(|(src, c)| json!({"source": src, "condition": c}))
                        .collect(),
                ),
            );
            summary.stopped_by = match o.end {
                PathEnd::Completed => StoppedBy::Completed,
                PathEnd::MaxSteps => StoppedBy::MaxSteps,
            };
            summary.wall_s = start.elapsed().as_secs_f64();
            vtk.finish()?;
            // A non-finite curve point is a failure: `write` records it, and nothing is plotted.
            if o.curve.x.iter().chain(&o.curve.y).any(|x| !x.is_finite()) {
                summary.write(&out)?;
            }
            plot_curve(&o.curve, &out.file("load_curve.png"))?;
            summary.write(&out)?;
            eprintln!(
                "fedem run: {} ({}; {} elements, {} DOFs, {} steps) → {}",
                name,
                sc.problem,
                o.elements,
                o.dofs,
                o.reports.len(),
                out.path().display()
            );
            for (key, v) in &o.results {
                if let Some(x) = v {
                    eprintln!("  {key} = {x:.6}");
                }
            }
            Ok(())
        }
        Err(e) => {
            if let FedemError::Numerical { .. } = &e {
                vtk.finish().ok();
                return Err(summary.fail(&out, start, e));
            }
            Err(e)
        }
    }
}

/// model = "calibrated": reads the law from the calibration file and turns the scene into the
/// equivalent model = "micropolar" one (E, ν, N, l_b from λ, μ, μ_c, D, which
/// `MicropolarConstants::from_engineering` maps back to round-off). Returns the file's path.
fn resolve_calibrated(
    sc: &mut FemScene,
    scene_path: Option<&Path>,
    name: &str,
) -> Result<Option<String>> {
    if sc.material.model != "calibrated" {
        return Ok(None);
    }
    let f = sc.material.calibration.clone().expect("validated");
    let p = match scene_path.and_then(Path::parent) {
        Some(dir) if Path::new(&f).is_relative() => dir.join(&f),
        _ => PathBuf::from(&f),
    };
    let law = crate::calibrate::report::read_law(&p).map_err(|(key, rule)| {
        let k = if key.is_empty() {
            "material.calibration".to_string()
        } else {
            format!("material.calibration ({key})")
        };
        FedemError::input(name, Some(&k), rule)
    })?;
    if sc.material.law.as_deref() == Some("anisotropic") {
        let c = crate::calibrate::report::read_tangent(&p).map_err(|(key, rule)| {
            FedemError::input(name, Some(&format!("material.calibration ({key})")), rule)
        })?;
        sc.material.calibrated_tangent = Some(c);
    }
    let [e, nu, n, l_b] = crate::calibrate::report::engineering(&law);
    let m = &mut sc.material;
    (m.e, m.nu, m.n, m.l_b) = (Some(e), Some(nu), n, l_b);
    m.model = "micropolar".into();
    Ok(Some(p.display().to_string()))
}

fn constants(sc: &FemScene) -> MicropolarConstants {
    let m = &sc.material;
    let n = if m.model == "elastic" { 0.0 } else { m.n };
    let l_b = if m.model == "elastic" { 0.0 } else { m.l_b };
    MicropolarConstants::from_engineering(m.young(), m.poisson(), n, l_b)
}

fn engineering(sc: &FemScene) -> Engineering {
    Engineering {
        e: sc.material.young(),
        nu: sc.material.poisson(),
        n: sc.material.n,
        l_b: sc.material.l_b,
    }
}

fn progress_step(pb: &indicatif::ProgressBar, rep: &StepReport) {
    pb.inc(1);
    pb.set_message(format!(
        "λ = {:.4}, {} it, residual {:.1e}",
        rep.load_factor,
        rep.iterations,
        rep.residuals.last().copied().unwrap_or(0.0)
    ));
}

/// Newton load stepping of a linear-material problem with VTK output per step.
fn run_newton<'a, M: Material>(
    model: &'a Model,
    mat: &'a M,
    sc: &FemScene,
    name: &str,
    vtk: &mut VtkOut,
    mut point: impl FnMut(&Solver<'_, M>) -> (f64, f64),
) -> Result<(Solver<'a, M>, Curve, PathEnd)> {
    let mut s = Solver::new(model, mat, options(sc)).map_err(|e| fem_err(name, e))?;
    let steps = sc.solver.steps.unwrap_or(1);
    let pb = output::progress(steps as u64, "fem");
    let mut curve = Curve::default();
    curve.x.push(0.0);
    curve.y.push(0.0);
    let mut io_err = None;
    let end = s
        .solve_to(1.0, steps, |s, rep| {
            progress_step(&pb, rep);
            let (x, y) = point(s);
            curve.x.push(x);
            curve.y.push(y);
            if let Err(e) = vtk.write(s, s.lambda, false) {
                io_err.get_or_insert(e);
            }
        })
        .map_err(|e| fem_err(name, e))?;
    pb.finish_and_clear();
    if let Some(e) = io_err {
        return Err(e);
    }
    vtk.write(
        &s,
        s.lambda,
        vtk.mesh_series
            .entries
            .last()
            .is_none_or(|l| l.0 != s.lambda),
    )?;
    Ok((s, curve, end))
}

/// The conditions of the scene's `[[bc]]`, `[[load]]` and `[[symmetry]]` lists, each checked
/// against the mesh (a group that does not exist is an input error naming the key and listing
/// the mesh's groups; line loads need a line group), with their sources for summary.json.
fn listed_conditions(
    sc: &FemScene,
    mesh: &Mesh,
    name: &str,
) -> Result<(BoundaryConditions, Vec<(String, String)>)> {
    let groups = || {
        let v: Vec<String> = mesh
            .groups
            .iter()
            .map(|g| {
                format!(
                    "{} ({}D)",
                    g.name.clone().unwrap_or_else(|| format!("tag {}", g.tag)),
                    g.dim
                )
            })
            .collect();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let need = |key: String, group: &str, dim: Option<u8>| -> Result<()> {
        match mesh.group(group, dim) {
            Some(_) => Ok(()),
            None => {
                let what = match (dim, mesh.group(group, None)) {
                    (Some(1), Some(g)) => format!(
                        "group `{group}` is {}D; a line load needs a line (1D) group",
                        g.dim
                    ),
                    _ => format!("physical group `{group}` does not exist in the mesh"),
                };
                Err(FedemError::input(
                    name,
                    Some(&key),
                    format!("{what} (groups: {})", groups()),
                ))
            }
        }
    };
    let mut bc = BoundaryConditions::default();
    let mut list = Vec::new();
    for (i, b) in sc.bc.iter().enumerate() {
        need(format!("bc[{i}].group"), &b.group, None)?;
        let c = Component::parse(&b.component).expect("validated");
        bc.fix(&b.group, c, b.value);
        if let Some(d) = bc.dirichlet.last_mut() {
            d.scaled = b.scaled;
            list.push((format!("bc[{i}]"), d.describe()));
            d.source = Some(format!("bc[{i}]"));
        }
    }
    for (i, s) in sc.symmetry.iter().enumerate() {
        need(format!("symmetry[{i}].group"), &s.group, None)?;
        bc.symmetry.push(Symmetry {
            group: s.group.clone(),
            normal: Axis::parse(&s.normal),
        });
        list.push((
            format!("symmetry[{i}]"),
            format!(
                "symmetry on `{}` (normal {}: u_{} = 0, phi = 0)",
                s.group, s.normal, s.normal
            ),
        ));
    }
    for (i, l) in sc.load.iter().enumerate() {
        let c = &l.components;
        let load = match l.kind.as_str() {
            "traction" => {
                need(format!("load[{i}].group"), &l.group, Some(1))?;
                Load::Traction {
                    group: l.group.clone(),
                    t: [c[0], c[1]],
                }
            }
            "couple_traction" => {
                need(format!("load[{i}].group"), &l.group, Some(1))?;
                Load::CoupleTraction {
                    group: l.group.clone(),
                    m: c[0],
                }
            }
            "double_traction" => {
                need(format!("load[{i}].group"), &l.group, Some(1))?;
                Load::DoubleTraction {
                    group: l.group.clone(),
                    r: [c[0], c[1]],
                }
            }
            _ => {
                need(format!("load[{i}].group"), &l.group, None)?;
                Load::Point {
                    group: l.group.clone(),
                    f: [c[0], c[1], c.get(2).copied().unwrap_or(0.0)],
                }
            }
        };
        list.push((
            format!("load[{i}]"),
            format!(
                "{load:?}{}",
                if l.scaled { " (× λ)" } else { " (constant)" }
            ),
        ));
        if l.scaled {
            bc.loads.push(load);
        } else {
            bc.constant_loads.push(load);
        }
    }
    Ok((bc, list))
}

/// The problem's preset (if the scene keeps it) followed by the scene's lists.
fn merged_conditions(
    sc: &FemScene,
    preset: BoundaryConditions,
    listed: (BoundaryConditions, Vec<(String, String)>),
) -> (BoundaryConditions, Vec<(String, String)>) {
    let mut bc = BoundaryConditions::default();
    let mut list = Vec::new();
    if sc.preset_conditions {
        for (_, what) in preset.groups() {
            list.push((format!("preset {}", sc.problem), what));
        }
        bc.extend(preset);
    }
    bc.extend(listed.0);
    list.extend(listed.1);
    (bc, list)
}

/// Refuses a named problem whose response needs a reaction the conditions do not produce
/// (possible with `preset_conditions = false`).
fn require_reaction(
    model: &Model,
    group: &str,
    c: Component,
    what: &str,
    name: &str,
) -> Result<()> {
    if prescribes(model, group, c) {
        Ok(())
    } else {
        Err(FedemError::input(
            name,
            Some("preset_conditions"),
            format!(
                "{what} comes from the {} reaction on `{group}`: the conditions must prescribe {} on every node of `{group}`",
                c.name(),
                c.name()
            ),
        ))
    }
}

/// Path-following settings of the scene.
fn path_settings(sc: &FemScene) -> PathSettings {
    PathSettings {
        options: options(sc),
        arc: ArcLengthOptions {
            control: match sc.solver.path_control.as_deref() {
                Some("cylindrical") => PathControl::Cylindrical,
                Some("dissipation") => PathControl::Dissipation,
                _ => PathControl::Auto,
            },
            ..Default::default()
        },
        stop_fraction: sc.solver.stop_fraction.unwrap_or(0.5),
        max_lambda: sc.solver.max_load_factor.unwrap_or(5.0),
    }
}

fn solve_scene(sc: &FemScene, mesh: Mesh, name: &str, vtk: &mut VtkOut) -> Result<Outcome> {
    let et = ElementType::parse(&sc.mesh.element).expect("validated");
    let k = constants(sc);
    let listed = listed_conditions(sc, &mesh, name)?;
    if sc.is_gradient() {
        return gradient::solve_scene(sc, mesh, et, listed, name, vtk);
    }
    match sc.problem.as_str() {
        "plate_hole" => {
            let a = sc.hole_radius();
            let t = sc.loading.t.unwrap_or(1.0);
            let exact = sc.loading.mode.as_deref() != Some("traction");
            let p = HoleProblem {
                a,
                t,
                loading: if exact {
                    HoleLoading::Exact
                } else {
                    HoleLoading::Traction
                },
                material: engineering(sc),
            };
            let formulation = if et.phi.is_some() {
                Formulation::Micropolar
            } else {
                Formulation::Classical
            };
            let (bc, conditions) = merged_conditions(sc, p.bc(formulation), listed);
            let model = Model::new(mesh, et, formulation, &bc).map_err(|e| fem_err(name, e))?;
            let hole_nodes = model
                .mesh
                .group("hole", None)
                .map(|g| model.mesh.nodes_in(g))
                .ok_or_else(|| {
                    FedemError::input(
                        name,
                        Some("mesh.file"),
                        "the mesh has no physical group \"hole\"",
                    )
                })?;
            let node = post::nearest_node(&model, [0.0, a], &hole_nodes);
            let n_eff = if formulation == Formulation::Classical {
                0.0
            } else {
                sc.material.n
            };
            let reference = if n_eff == 0.0 {
                3.0
            } else {
                analytic::hole_scf(sc.material.poisson(), n_eff, a, sc.material.l_b)
            };
            let mut o = if formulation == Formulation::Micropolar {
                hole_run(
                    &model,
                    &LinearMicropolar::new(k),
                    sc,
                    name,
                    vtk,
                    node,
                    t,
                    reference,
                )?
            } else {
                let mat = LinearElastic::new(sc.material.young(), sc.material.poisson());
                hole_run(&model, &mat, sc, name, vtk, node, t, reference)?
            };
            o.conditions = conditions;
            Ok(o)
        }
        "shear_layer" => {
            let h = sc.height();
            let w = sc.width();
            let u = sc.loading.top_displacement.unwrap_or(0.01 * h);
            let clamp = sc.loading.clamp_phi.unwrap_or(true);
            let p = LayerProblem {
                top_u: u,
                clamp_phi: clamp,
                material: engineering(sc),
            };
            if et.phi.is_none() {
                return Err(FedemError::input(
                    name,
                    Some("mesh.element"),
                    "the shear layer needs a micropolar element",
                ));
            }
            let (bc, conditions) = merged_conditions(sc, p.bc(), listed);
            let model =
                Model::new(mesh, et, Formulation::Micropolar, &bc).map_err(|e| fem_err(name, e))?;
            require_reaction(&model, "top", Component::Ux, "g_app", name)?;
            let mat = LinearMicropolar::new(k);
            let (s, mut curve, end) = run_newton(&model, &mat, sc, name, vtk, |s| {
                (s.lambda * u, s.reaction("top").map_or(0.0, |r| r[0]) / w)
            })?;
            curve.x_label = "top displacement U (cm)".into();
            curve.y_label = "shear stress τ = R_x(top)/w (kN/cm²)".into();
            let tau = s.reaction("top").map_or(f64::NAN, |r| r[0]) / w;
            let lam = s.lambda;
            let g_app = tau * h / (lam * u);
            let reference = if clamp {
                k.mu * analytic::layer_g_ratio(k.coupling_number(), k.l_b(), h)
            } else {
                k.mu
            };
            Ok(Outcome {
                conditions,
                curve,
                results: vec![
                    ("g_app".into(), Some(g_app)),
                    ("g_app_reference".into(), Some(reference)),
                    ("g_app_rel_error".into(), Some(g_app / reference - 1.0)),
                    ("g_app_over_mu".into(), Some(g_app / k.mu)),
                    ("tau".into(), Some(tau)),
                    ("energy".into(), Some(s.energy)),
                ],
                reports: s.reports.clone(),
                end,
                elements: model.elements.len(),
                dofs: model.dofs.n_dofs,
                gauss_points: model.n_gauss(),
            })
        }
        "general" => general_run(sc, mesh, et, listed, name, vtk),
        _ => {
            let l = &sc.loading;
            let (w, h) = (sc.width(), sc.height());
            let shear = l.mode.as_deref() == Some("shear");
            let p = BiaxialProblem {
                shear,
                constrain_uy: l.constrain_uy.unwrap_or(false),
                top_displacement: l.top_displacement.unwrap_or(0.01),
                confinement: l.confinement.unwrap_or(0.0),
                material: engineering(sc),
                damage: damage_params(sc),
                imperfection: Imperfection {
                    center: l.imperfection_center.unwrap_or([0.0, 0.75 * h]),
                    radius: l.imperfection_radius.unwrap_or(0.05 * w.min(h)),
                    factor: l.imperfection_factor.unwrap_or(0.9),
                },
            };
            if et.phi.is_none() {
                return Err(FedemError::input(
                    name,
                    Some("mesh.element"),
                    "the damage law needs a micropolar element",
                ));
            }
            let (bc, conditions) = merged_conditions(sc, p.bc(), listed);
            let settings = path_settings(sc);
            let pb = output::progress(settings.options.max_steps as u64, "fem");
            let mut io_err = None;
            let delta = p.top_displacement;
            let r = p
                .run_with(mesh, et, &bc, &settings, |s, rep| {
                    progress_step(&pb, rep);
                    if let Err(e) = vtk.write(s, s.lambda * delta, false) {
                        io_err.get_or_insert(e);
                    }
                })
                .map_err(|e| fem_err(name, e))?;
            pb.finish_and_clear();
            if let Some(e) = io_err {
                return Err(e);
            }
            let mut curve = Curve {
                x_label: "top displacement (cm)".into(),
                y_label: if shear {
                    "shear force on top (kN)".into()
                } else {
                    "axial force on top (kN)".into()
                },
                x: vec![0.0],
                y: vec![0.0],
            };
            for (x, y) in &r.curve {
                curve.x.push(*x);
                curve.y.push(*y);
            }
            let n_el = r
                .gauss
                .element_id
                .iter()
                .collect::<std::collections::BTreeSet<_>>()
                .len();
            let band = (!p.constrain_uy).then_some((&r.band, r.band_width, r.stage_fraction));
            damage_map(&r.gauss, band, &vtk.dir.join("damage.png"))?;
            Ok(Outcome {
                conditions,
                curve,
                results: vec![
                    ("peak_force".into(), Some(r.peak_force)),
                    ("band_width".into(), Some(r.band_width)),
                    ("band_damage_width".into(), Some(r.band_damage_width)),
                    ("band_angle_deg".into(), Some(r.band.angle_deg)),
                    ("band_stage_fraction".into(), Some(r.stage_fraction)),
                    ("max_damage".into(), Some(r.max_damage)),
                ],
                reports: r.reports.clone(),
                end: if r.completed {
                    PathEnd::Completed
                } else {
                    PathEnd::MaxSteps
                },
                elements: n_el,
                dofs: r.u.len(),
                gauss_points: r.gauss.x.len(),
            })
        }
    }
}

fn damage_params(sc: &FemScene) -> DamageParams {
    let m = &sc.material;
    DamageParams {
        k0: m.k0.expect("validated"),
        k_f: m.k_f.expect("validated"),
        exponential: m.softening.as_deref() != Some("linear"),
        d_max: m.d_max.unwrap_or(0.99),
    }
}

/// The damage field at the end, as a picture of the band; with a measured band, its fitted
/// centre line and the edges of the measured width over the measured length.
fn damage_map(
    g: &macro_fem::solve::GaussOutput,
    band: Option<(&macro_fem::problems::BandMeasure, f64, f64)>,
    path: &Path,
) -> Result<()> {
    let nh = g.history_names.len();
    let mut segments = Vec::new();
    let title = match band {
        Some((b, width, stage)) => {
            let t = [
                b.angle_deg.to_radians().cos(),
                b.angle_deg.to_radians().sin(),
            ];
            let nrm = [-t[1], t[0]];
            let half = 0.5 * b.measured_length;
            for off in [-0.5 * width, 0.0, 0.5 * width] {
                let c = [b.center[0] + off * nrm[0], b.center[1] + off * nrm[1]];
                segments.push((
                    [c[0] - half * t[0], c[1] - half * t[1]],
                    [c[0] + half * t[0], c[1] + half * t[1]],
                    Some(0.0),
                    if off == 0.0 { 1 } else { 2 },
                ));
            }
            format!(
                "damage; band {width:.3} cm at {:.0} % of peak, {:.0}°",
                100.0 * stage,
                b.angle_deg
            )
        }
        None => "damage at the end".to_string(),
    };
    let map = meshes::plot::MapPlot {
        title,
        segments,
        points: g
            .x
            .iter()
            .enumerate()
            .map(|(i, x)| (*x, Some(g.history[i * nh]), 3))
            .collect(),
        range: Some((0.0, 1.0)),
        value_label: "damage d".into(),
        ..Default::default()
    };
    map.write(path, 500).map_err(|e| FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    })
}

/// What the curve of a general problem monitors: a group and a component; `reaction` if the
/// group prescribes the component (then y is the reaction sum), else y is its mean nodal value.
struct Monitor {
    group: String,
    component: Component,
    nodes: Vec<usize>,
    reaction: bool,
}

impl Monitor {
    fn of(sc: &FemScene, model: &Model, name: &str) -> Result<Option<Self>> {
        let pick = match (&sc.output.monitor_group, &sc.output.monitor_component) {
            (Some(g), Some(c)) => Some((g.clone(), Component::parse(c).expect("validated"))),
            _ => sc
                .bc
                .iter()
                .find(|b| b.scaled && b.value != 0.0)
                .map(|b| {
                    (
                        b.group.clone(),
                        Component::parse(&b.component).expect("validated"),
                    )
                })
                .or_else(|| {
                    sc.load.iter().find(|l| l.scaled).map(|l| {
                        let c = &l.components;
                        let comp = match l.kind.as_str() {
                            "couple_traction" => Component::Phi,
                            _ if c[1].abs() > c[0].abs() => Component::Uy,
                            _ => Component::Ux,
                        };
                        (l.group.clone(), comp)
                    })
                }),
        };
        let Some((group, component)) = pick else {
            return Ok(None);
        };
        let Some(g) = model.mesh.group(&group, None) else {
            return Err(FedemError::input(
                name,
                Some("output.monitor_group"),
                format!("physical group `{group}` does not exist in the mesh"),
            ));
        };
        let nodes: Vec<usize> = model
            .mesh
            .nodes_in(g)
            .into_iter()
            .filter(|&n| model.dofs.dof(n, component).is_some())
            .collect();
        if nodes.is_empty() {
            return Err(FedemError::input(
                name,
                Some("output.monitor_component"),
                format!("no node of `{group}` carries {}", component.name()),
            ));
        }
        let reaction = prescribes(model, &group, component);
        Ok(Some(Monitor {
            group,
            component,
            nodes,
            reaction,
        }))
    }

    fn value<M: Material>(&self, s: &Solver<'_, M>) -> f64 {
        let i = match self.component {
            Component::Ux => 0,
            Component::Uy => 1,
            Component::Phi => 2,
            // A relaxed-gradient component (second-gradient elements): its mean, or the sum
            // of the double-force reactions at its prescribed DOFs.
            _ => {
                let m = s.model;
                let dofs = self
                    .nodes
                    .iter()
                    .map(|&n| m.dofs.dof(n, self.component).expect("filtered"));
                return if self.reaction {
                    dofs.map(|d| s.f_int[d] - s.lambda * m.f_ref[d] - s.preload * m.f_fixed[d])
                        .sum()
                } else {
                    dofs.map(|d| s.u[d]).sum::<f64>() / self.nodes.len() as f64
                };
            }
        };
        if self.reaction {
            s.reaction(&self.group).map_or(0.0, |r| r[i])
        } else {
            let m = s.model;
            self.nodes
                .iter()
                .map(|&n| s.u[m.dofs.dof(n, self.component).expect("filtered")])
                .sum::<f64>()
                / self.nodes.len() as f64
        }
    }

    fn label(&self) -> String {
        if self.reaction {
            format!(
                "reaction {} on `{}` (kN{})",
                self.component.name(),
                self.group,
                if self.component == Component::Phi {
                    "·cm"
                } else {
                    ""
                }
            )
        } else {
            format!(
                "mean {} on `{}` ({})",
                self.component.name(),
                self.group,
                if self.component == Component::Phi {
                    "rad"
                } else {
                    "cm"
                }
            )
        }
    }
}

/// problem = "general": the conditions of the lists only, on the scene's mesh; linear
/// materials by Newton load stepping, the damage law by path following. Results: the reaction
/// sums of every group with prescribed DOFs and the stored energy.
fn general_run(
    sc: &FemScene,
    mesh: Mesh,
    et: ElementType,
    listed: (BoundaryConditions, Vec<(String, String)>),
    name: &str,
    vtk: &mut VtkOut,
) -> Result<Outcome> {
    let (bc, conditions) = listed;
    let k = constants(sc);
    let formulation = if et.phi.is_some() {
        Formulation::Micropolar
    } else {
        Formulation::Classical
    };
    let model = Model::new(mesh, et, formulation, &bc).map_err(|e| fem_err(name, e))?;
    let monitor = Monitor::of(sc, &model, name)?;
    let results_of = |reactions: Vec<(String, [f64; 3])>, energy: f64| {
        let mut v = Vec::new();
        for (g, r) in reactions {
            v.push((format!("reaction_x_{g}"), Some(r[0])));
            v.push((format!("reaction_y_{g}"), Some(r[1])));
            if formulation == Formulation::Micropolar {
                v.push((format!("reaction_moment_{g}"), Some(r[2])));
            }
        }
        v.push(("energy".into(), Some(energy)));
        v
    };
    let y_label = monitor
        .as_ref()
        .map_or("stored energy (kN·cm)".to_string(), Monitor::label);
    if sc.is_damage() {
        let p = BiaxialProblem {
            shear: false,
            constrain_uy: false,
            top_displacement: 1.0,
            confinement: 0.0,
            material: engineering(sc),
            damage: damage_params(sc),
            imperfection: Imperfection {
                center: sc.loading.imperfection_center.unwrap_or([0.0, 0.0]),
                radius: sc.loading.imperfection_radius.unwrap_or(1.0),
                factor: sc.loading.imperfection_factor.unwrap_or(1.0),
            },
        };
        let mat = p.material();
        let settings = path_settings(sc);
        let mut s = Solver::new(&model, &mat, settings.options).map_err(|e| fem_err(name, e))?;
        let pb = output::progress(settings.options.max_steps as u64, "fem");
        let mut curve = Curve {
            x_label: "load factor λ".into(),
            y_label,
            x: vec![0.0],
            y: vec![0.0],
        };
        let mut io_err = None;
        let mut peak: f64 = 0.0;
        let (frac, max_lam) = (settings.stop_fraction, settings.max_lambda);
        let value = |s: &Solver<'_, _>| monitor.as_ref().map_or(s.energy, |m| m.value(s));
        let end = s
            .arclength(
                settings.arc,
                |s| {
                    let f = value(s).abs();
                    peak = peak.max(f);
                    (peak > 0.0 && f < frac * peak) || s.lambda > max_lam
                },
                |s, rep| {
                    progress_step(&pb, rep);
                    curve.x.push(s.lambda);
                    curve.y.push(value(s));
                    if let Err(e) = vtk.write(s, s.lambda, false) {
                        io_err.get_or_insert(e);
                    }
                },
            )
            .map_err(|e| fem_err(name, e))?;
        pb.finish_and_clear();
        if let Some(e) = io_err {
            return Err(e);
        }
        vtk.write(&s, s.lambda, true)?;
        let g = s.gauss_output();
        damage_map(&g, None, &vtk.dir.join("damage.png"))?;
        let nh = g.history_names.len();
        let dmax = (0..g.x.len())
            .map(|i| g.history[i * nh])
            .fold(0.0, f64::max);
        let mut results = results_of(s.reactions(), s.energy);
        results.push(("max_damage".into(), Some(dmax)));
        results.push((
            "peak_monitor".into(),
            Some(curve.y.iter().fold(0.0f64, |a, b| a.max(b.abs()))),
        ));
        return Ok(Outcome {
            conditions,
            curve,
            results,
            reports: s.reports.clone(),
            end,
            elements: model.elements.len(),
            dofs: model.dofs.n_dofs,
            gauss_points: model.n_gauss(),
        });
    }
    let (reactions, energy, mut curve, reports, end) = if formulation == Formulation::Micropolar {
        if let Some(c) = sc.material.calibrated_tangent {
            let mat = crate::calibrate::law::GeneralMicropolar { c };
            let (s, c, e) = run_newton(&model, &mat, sc, name, vtk, |s| {
                (s.lambda, monitor.as_ref().map_or(s.energy, |m| m.value(s)))
            })?;
            (s.reactions(), s.energy, c, s.reports.clone(), e)
        } else {
            let mat = LinearMicropolar::new(k);
            let (s, c, e) = run_newton(&model, &mat, sc, name, vtk, |s| {
                (s.lambda, monitor.as_ref().map_or(s.energy, |m| m.value(s)))
            })?;
            (s.reactions(), s.energy, c, s.reports.clone(), e)
        }
    } else {
        let mat = LinearElastic::new(sc.material.young(), sc.material.poisson());
        let (s, c, e) = run_newton(&model, &mat, sc, name, vtk, |s| {
            (s.lambda, monitor.as_ref().map_or(s.energy, |m| m.value(s)))
        })?;
        (s.reactions(), s.energy, c, s.reports.clone(), e)
    };
    curve.x_label = "load factor λ".into();
    curve.y_label = y_label;
    Ok(Outcome {
        conditions,
        curve,
        results: results_of(reactions, energy),
        reports,
        end,
        elements: model.elements.len(),
        dofs: model.dofs.n_dofs,
        gauss_points: model.n_gauss(),
    })
}

/// The plate with a hole for one material: SCF = σ_xx at the hole node nearest (0, a) / (λT),
/// σ_xx recovered as the average over the adjacent elements of each element's stress at the
/// node.
#[allow(clippy::too_many_arguments)]
fn hole_run<M: Material>(
    model: &Model,
    mat: &M,
    sc: &FemScene,
    name: &str,
    vtk: &mut VtkOut,
    node: usize,
    t: f64,
    reference: f64,
) -> Result<Outcome> {
    let (s, mut curve, end) = run_newton(model, mat, sc, name, vtk, |s| {
        (
            s.lambda,
            post::stress_at_node(s, node).map_or(0.0, |x| x.0[0][0]),
        )
    })?;
    curve.x_label = "load factor λ".into();
    curve.y_label = "σ_xx at (0, a) (kN/cm²)".into();
    let sxx = post::stress_at_node(&s, node).map_or(f64::NAN, |x| x.0[0][0]);
    let scf = sxx / (s.lambda * t);
    Ok(Outcome {
        conditions: Vec::new(),
        curve,
        results: vec![
            ("scf".into(), Some(scf)),
            ("scf_reference".into(), Some(reference)),
            ("scf_rel_error".into(), Some(scf / reference - 1.0)),
            ("reaction_x_right".into(), s.reaction("right").map(|r| r[0])),
            ("energy".into(), Some(s.energy)),
        ],
        reports: s.reports.clone(),
        end,
        elements: model.elements.len(),
        dofs: model.dofs.n_dofs,
        gauss_points: model.n_gauss(),
    })
}

fn plot_curve(c: &Curve, path: &Path) -> Result<()> {
    let plot = meshes::plot::LinePlot {
        title: "load curve".into(),
        x_label: c.x_label.clone(),
        y_label: c.y_label.clone(),
        series: vec![meshes::plot::Series {
            name: "fedem".into(),
            x: c.x.clone(),
            y: c.y.clone(),
            points: c.x.len() < 4,
        }],
        log_x: false,
        log_y: false,
    };
    plot.write(path, (900, 600)).map_err(|e| FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    })
}

/// A warning for a nearly incompressible material (ν ≥ 0.49) on an element without the B̄
/// dilatation projection: those lock (macro_fem/tests/hard_cases.rs,
/// `near_incompressibility_locking_and_the_bbar_elements`: at ν = 0.499 the hole's SCF is
/// off by +23 % (T3) to +850 % (Q4), +29 % to +134 % for the full-integration quadratic
/// elements on its 16 × 16 mesh, +6.7 % for Q9/Q4 on `scenes/cosserat_hole.toml`), while the
/// `b` variants (Q9b, Q8b, T6b, Q9b/Q4, …) stay within 1 %.
fn locking_note(element: &str, nu: f64) -> Option<String> {
    let et = ElementType::parse(element)?;
    (nu.is_finite() && nu >= 0.49 && !et.bbar).then(|| {
        let alt = bbar_name(element);
        let alt = if ElementType::parse(&alt).is_some() {
            format!("its B̄ variant \"{alt}\"")
        } else {
            "a B̄ element (Q9b, Q8b, T6b, Q9b/Q4, …)".to_string()
        };
        format!(
            "ν = {nu} on {element}, an element without the B̄ projection: its stresses lock near \
             incompressibility (at ν = 0.499 the hole's SCF is off by 7 % to over 100 %, \
             depending on the element and the mesh); use {alt}"
        )
    })
}

/// The B̄ variant's name of an element name: a `b` after the u shape ("Q9/Q4" → "Q9b/Q4").
fn bbar_name(element: &str) -> String {
    match element.split_once('/') {
        Some((u, phi)) => format!("{u}b/{phi}"),
        None => format!("{element}b"),
    }
}
