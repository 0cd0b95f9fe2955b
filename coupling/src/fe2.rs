//! The FE² driver: a micropolar macro specimen whose Gauss points are DEM RVEs
//! ([`crate::rve::RveMaterial`]), solved by macro_fem's Newton load stepping with cut-back or
//! arc-length path following (`fedem run` with `kind = "fe2"`).
//!
//! Per load step the macro Newton iteration hands every Gauss point its kinematics
//! (H = grad u, φ̄, κ); each RVE equilibrates from its committed state (breaking bonds one
//! event at a time) and returns T, M and the condensed tangent; the Gauss points run in
//! parallel in macro_fem's fixed partition (deterministic on any thread count). A converged
//! step commits every RVE; a rejected one (no convergence, an RVE that cannot equilibrate, an
//! avalanche of bond failures) leaves them untouched and the step is cut back.
//!
//! Outputs ([`run`]): `fe2.pvd` (u, φ at the nodes), `gauss.pvd` (T, M, ε̄, κ, the RVE damage
//! indicator = broken-bond fraction, broken bonds, energy density, fluctuation, fallback at the
//! Gauss points), `rve_<k>.pvd` (particle snapshots of chosen Gauss points' RVEs with their
//! fluctuation vectors and bonds), `load_curve.png`, `force_by_step.png`, `damage.png` (the element-mean damage:
//! the shear band), `summary.json`.

use crate::commands::SceneArgs;
use crate::error::{FedemError, Result};
use crate::output::{self, Curve, OutDir, StoppedBy, Summary, finite_json};
use crate::rve::material::{BreakingMode, Realizations, Weakening, elapsed_ns};
use crate::rve::{RveMaterial, RveState};
use crate::scene::fe2::Fe2Scene;
use crate::scene::{self, Loaded, SceneSource};
use macro_fem::bc::{BoundaryConditions, Component, Load};
use macro_fem::element::ElementType;
use macro_fem::localization::Localization;
use macro_fem::material::Formulation;
use macro_fem::solve::arclength::ArcLengthOptions;
use macro_fem::solve::newton::PathEnd;
use macro_fem::{FemError, Model, Solver, SolverOptions, StepReport};
use meshes::vtk::{CellType, Field, Grid, Series};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The macro problem: plane-strain compression of `[0, w] × [0, h]` between smooth platens
/// (bottom u_y = 0, u_x = 0 at the bottom-left corner, top u_y = −λ δ), side tractions
/// ±λ p on "left"/"right" (proportional to λ), microrotations free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biaxial {
    pub width: f64,
    pub height: f64,
    pub element: ElementType,
    pub nx: usize,
    pub ny: usize,
    /// δ (cm).
    pub top_displacement: f64,
    /// p (kN/cm²).
    pub confinement: f64,
}

impl Biaxial {
    /// The boundary conditions (type docs).
    pub fn bc(&self) -> BoundaryConditions {
        let mut bc = BoundaryConditions::default();
        bc.fix("bottom", Component::Uy, 0.0)
            .fix("bottom_left", Component::Ux, 0.0)
            .fix("top", Component::Uy, -self.top_displacement);
        if self.confinement != 0.0 {
            bc.loads.push(Load::Traction {
                group: "left".into(),
                t: [self.confinement, 0.0],
            });
            bc.loads.push(Load::Traction {
                group: "right".into(),
                t: [-self.confinement, 0.0],
            });
        }
        bc
    }

    /// The structured mesh and the model.
    pub fn model(&self) -> std::result::Result<Model, FemError> {
        let mesh = meshes::structured::rectangle(
            self.element.cell_kind(),
            [0.0, 0.0],
            [self.width, self.height],
            [self.nx, self.ny],
            [1.0, 1.0],
        )
        .map_err(|e| FemError::Input(e.0))?;
        // A mixed second-gradient element (relaxed gradient ψ) takes gradient RVEs.
        let formulation = if self.element.psi.is_some() {
            Formulation::Gradient
        } else {
            Formulation::Micropolar
        };
        Model::new(mesh, self.element, formulation, &self.bc())
    }

    /// The axial force −R_y on "top" (compression positive).
    pub fn force<M: macro_fem::material::Material>(&self, s: &Solver<'_, M>) -> f64 {
        -s.reaction("top").map_or(0.0, |r| r[1])
    }
}

/// How the load path is followed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadPath {
    /// Newton load stepping to λ = 1 in `steps` increments (with cut-back); RVEs break bonds as
    /// their mode says, no re-equilibration rounds.
    Newton { steps: usize },
    /// Displacement control, `Δλ = 1/steps`, with staggered breaking: after each converged
    /// step, break passes and macro re-equilibrations at the same λ until no bond is critical
    /// (at most `max_rounds`); until the force falls below `stop_fraction` of its peak or
    /// λ ≥ `max_lambda`.
    Staggered {
        steps: usize,
        max_lambda: f64,
        stop_fraction: f64,
        max_rounds: usize,
    },
    /// Event-driven (sequentially linear, lifted to the Gauss points): from the converged
    /// state, the load factor is scaled to where the next bond of any RVE becomes critical
    /// ([`critical_scale`], exact for the piecewise-linear beam RVE, an estimate once contacts
    /// carry load), overshooting by `tolerance`, but moving by at most `max_increment`; the
    /// macro problem is solved there (the step reported), the critical RVEs break their bonds
    /// (one event at a time inside each RVE) and the macro problem is re-equilibrated at that
    /// λ; then the next event is sought. λ may decrease: the path follows snap-backs of a
    /// brittle specimen that displacement control would jump across. Until the force of a
    /// step falls below `stop_fraction` of the peak or λ ≥ `max_lambda`.
    Events {
        max_increment: f64,
        tolerance: f64,
        max_lambda: f64,
        stop_fraction: f64,
    },
    /// Arc-length (breaking inside the RVE evaluations) until the force falls below
    /// `stop_fraction` of its peak or λ > `max_lambda`.
    ArcLength {
        opts: ArcLengthOptions,
        stop_fraction: f64,
        max_lambda: f64,
    },
}

/// The breaking of one load step (staggered path).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepBreaks {
    /// Break passes that broke something (each followed by a macro re-equilibration).
    pub rounds: usize,
    pub bonds: usize,
    /// Gauss points whose RVE needed the dynamic-relaxation fallback in a break pass.
    pub fallbacks: usize,
    /// Newton iterations of the re-equilibrations.
    pub iterations: usize,
}

/// The factor by which the kinematics of every committed RVE can be scaled before its first
/// intact bond reaches the breaking rule (4.3): per bond `p(s) = a s² + b s` with
/// `a = (ε/ε_max)²`, `b = max(|θ_i|, |θ_j|)/φ_max` at the current deformation (linear beams
/// deform in proportion to g), so `s = 2/(b + √(b² + 4a))`; the minimum over points and bonds.
/// Bonds in compression that the rule cannot break are skipped ([`micro_dem::statics::Breaking::terms`]). `∞` when nothing is loaded.
pub fn critical_scale(material: &RveMaterial, states: &[RveState]) -> f64 {
    use rayon::prelude::*;
    let t0 = Instant::now();
    // The minimum is exact and independent of the order: the points in parallel.
    let smin = states
        .par_iter()
        .enumerate()
        .map(|(k, st)| {
            let Some(rule) = material.rule_at(st.out.x) else {
                return f64::INFINITY;
            };
            let real = material.realization(k);
            let mut smin = f64::INFINITY;
            for b in 0..real.model.bonds().len() {
                if st.config.broken[b] {
                    continue;
                }
                let Some((a, bb)) = rule.terms(&real.model.bond_deformation(b, &st.config.q))
                else {
                    continue;
                };
                let den = bb + (bb * bb + 4.0 * a).sqrt();
                if den > 0.0 {
                    smin = smin.min(2.0 / den);
                }
            }
            smin
        })
        .reduce(|| f64::INFINITY, f64::min);
    material
        .counters
        .critical_ns
        .fetch_add(elapsed_ns(t0), Ordering::Relaxed);
    smin
}

fn break_err(s: &Solver<'_, RveMaterial>, e: macro_fem::material::MaterialError) -> FemError {
    FemError::Numerical {
        what: e.0,
        location: "break pass".into(),
        when: format!(
            "after load step {} at λ = {:.6e}",
            s.reports.len(),
            s.lambda
        ),
    }
}

/// Follows `path`; `on_step` sees every converged step (after its break rounds; for
/// [`LoadPath::Events`] before the breaking it triggers, with the breaks of the previous event).
pub fn drive<'a>(
    problem: &Biaxial,
    model: &'a Model,
    material: &'a RveMaterial,
    options: SolverOptions,
    path: LoadPath,
    on_step: impl FnMut(&Solver<'_, RveMaterial>, &StepReport, &StepBreaks),
) -> std::result::Result<(Solver<'a, RveMaterial>, PathEnd), FemError> {
    drive_observed(problem, model, material, options, path, on_step, None)
}

/// [`drive`] with `on_iteration` called after every macro Newton residual (the progress bar's
/// view into a long step).
pub fn drive_observed<'a>(
    problem: &Biaxial,
    model: &'a Model,
    material: &'a RveMaterial,
    options: SolverOptions,
    path: LoadPath,
    mut on_step: impl FnMut(&Solver<'_, RveMaterial>, &StepReport, &StepBreaks),
    on_iteration: Option<&'a (dyn Fn(macro_fem::Iteration) + Sync)>,
) -> std::result::Result<(Solver<'a, RveMaterial>, PathEnd), FemError> {
    let mut s = Solver::new(model, material, options)?;
    s.on_iteration = on_iteration;
    let none = StepBreaks::default();
    let end = match path {
        LoadPath::Newton { steps } => s.solve_to(1.0, steps, |s, r| on_step(s, r, &none))?,
        LoadPath::Events {
            max_increment,
            tolerance,
            max_lambda,
            stop_fraction,
        } => {
            if s.preload_constant_parts(|s, r| on_step(s, r, &none))? == PathEnd::MaxSteps {
                return Ok((s, PathEnd::MaxSteps));
            }
            let mut peak: f64 = 0.0;
            let mut br = StepBreaks::default();
            loop {
                if s.reports.len() >= options.max_steps {
                    break PathEnd::MaxSteps;
                }
                let scale = critical_scale(material, &s.committed);
                let mut target = s.lambda + max_increment;
                let scaled = s.lambda > 0.0 && scale.is_finite();
                if scaled {
                    target = target.min(s.lambda * scale * (1.0 + tolerance));
                }
                let target = target.min(max_lambda);
                // A step the scale could not aim (from λ = 0, or with no bond yet on its way to
                // failure) may pass the next failure: then it is taken again, from the state
                // before it, to that failure (the beams are linear up to it, so the scale
                // measured after the step is exact), instead of breaking every bond it passed
                // at once.
                let before = (!scaled).then(|| s.checkpoint());
                let t0 = Instant::now();
                s.solve_to(target, 1, |_, _| {})?;
                if let Some(before) = before {
                    let after = critical_scale(material, &s.committed);
                    if after * (1.0 + tolerance) < 1.0 {
                        let aimed = s.lambda * after * (1.0 + tolerance);
                        s.restore(before);
                        s.solve_to(aimed, 1, |_, _| {})?;
                    }
                }
                macro_time(material, t0);
                let rep = s.reports.last().cloned().expect("a step was taken");
                on_step(&s, &rep, &br);
                let f = problem.force(&s);
                peak = peak.max(f);
                if (peak > 0.0 && f < stop_fraction * peak) || s.lambda >= max_lambda - 1e-12 {
                    break PathEnd::Completed;
                }
                let pass = material
                    .break_pass(&mut s.committed)
                    .map_err(|e| break_err(&s, e))?;
                br = StepBreaks {
                    rounds: usize::from(pass.bonds > 0),
                    bonds: pass.bonds,
                    fallbacks: pass.fallbacks,
                    iterations: 0,
                };
                if pass.bonds > 0 {
                    let t0 = Instant::now();
                    br.iterations = s.reequilibrate()?.iterations;
                    macro_time(material, t0);
                }
            }
        }
        LoadPath::ArcLength {
            opts,
            stop_fraction,
            max_lambda,
        } => {
            let mut peak: f64 = 0.0;
            s.arclength(
                opts,
                |s| {
                    let f = problem.force(s);
                    peak = peak.max(f);
                    (peak > 0.0 && f < stop_fraction * peak) || s.lambda > max_lambda
                },
                |s, r| on_step(s, r, &none),
            )?
        }
        LoadPath::Staggered {
            steps,
            max_lambda,
            stop_fraction,
            max_rounds,
        } => {
            let dl = 1.0 / steps as f64;
            let mut peak: f64 = 0.0;
            loop {
                if s.reports.len() >= options.max_steps {
                    break PathEnd::MaxSteps;
                }
                let target = (s.lambda + dl).min(max_lambda);
                s.solve_to(target, 1, |_, _| {})?;
                let mut br = StepBreaks::default();
                loop {
                    let pass = material
                        .break_pass(&mut s.committed)
                        .map_err(|e| break_err(&s, e))?;
                    if pass.bonds == 0 {
                        break;
                    }
                    br.rounds += 1;
                    br.bonds += pass.bonds;
                    br.fallbacks += pass.fallbacks;
                    if br.rounds > max_rounds {
                        return Err(FemError::Numerical {
                            what: format!(
                                "bond failures did not settle in {max_rounds} break passes ({} bonds broken)",
                                br.bonds
                            ),
                            location: "RVEs of the whole specimen".into(),
                            when: format!("load step {} at λ = {:.6e}", s.reports.len(), s.lambda),
                        });
                    }
                    let rep = s.reequilibrate()?;
                    br.iterations += rep.iterations;
                }
                let rep = s.reports.last().cloned().expect("a step was taken");
                on_step(&s, &rep, &br);
                let f = problem.force(&s);
                peak = peak.max(f);
                if (peak > 0.0 && f < stop_fraction * peak) || s.lambda >= max_lambda - 1e-12 {
                    break PathEnd::Completed;
                }
            }
        }
    };
    Ok((s, end))
}

/// Adds the wall time since `t0` to the macro-solve counter.
fn macro_time(material: &RveMaterial, t0: Instant) {
    material
        .counters
        .macro_ns
        .fetch_add(elapsed_ns(t0), Ordering::Relaxed);
}

/// Total broken bonds over the committed RVEs.
pub fn broken_bonds(states: &[RveState]) -> usize {
    states.iter().map(|s| s.out.broken).sum()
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

fn vtk_io(e: meshes::vtk::VtkError) -> FedemError {
    FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    }
}

/// The Gauss-point cloud of the committed RVE states. With the localization indicator of
/// every point ([`RveMaterial::localization`]) it carries `acoustic_ratio` (min over the
/// normals of det Q(n)/det Q_elastic(n), ≤ 0 where a band may form) and
/// `critical_band_angle_deg` (the band line of that normal against the loading axis y, 90°
/// for a horizontal band).
pub fn gauss_grid(model: &Model, material: &RveMaterial, states: &[RveState]) -> Grid {
    let ngp = model.rule.len();
    let x: Vec<[f64; 2]> = states.iter().map(|s| s.out.x).collect();
    let ids: Vec<usize> = (0..states.len())
        .map(|i| model.elements[i / ngp].id)
        .collect();
    let local: Vec<usize> = (0..states.len()).map(|i| i % ngp).collect();
    let mut g = Grid::gauss_cloud(x, &ids, &local);
    let o = |f: &dyn Fn(&RveState) -> f64| states.iter().map(f).collect::<Vec<f64>>();
    // A 6-vector (11, 22, 12, 21, m1, m2) as the 2×2 tensor (row-major) and the vector.
    let mut add_pair = |tensor: &str, vector: &str, v: &dyn Fn(&RveState) -> [f64; 6]| {
        let (t, m): (Vec<[f64; 4]>, Vec<[f64; 2]>) = states
            .iter()
            .map(|s| {
                let a = v(s);
                ([a[0], a[2], a[3], a[1]], [a[4], a[5]])
            })
            .unzip();
        g.add_point_field(Field::tensor(tensor, 4, t.concat()));
        g.add_point_field(Field::vector2(vector, &m));
    };
    add_pair("T", "M", &|s| s.out.stress);
    add_pair("eps", "kappa", &|s| s.out.strain);
    if model.formulation == Formulation::Gradient {
        // (111, 112, 122, 211, 212, 222) per point.
        let six = |f: &dyn Fn(&RveState) -> [f64; 6]| states.iter().flat_map(f).collect();
        g.add_point_field(Field::tensor("Q", 6, six(&|s| s.out.double_stress)));
        g.add_point_field(Field::tensor("G", 6, six(&|s| s.out.strain_gradient)));
    }
    g.add_point_field(Field::scalar("damage", o(&|s| s.out.damage)));
    g.add_point_field(Field::scalar("broken_bonds", o(&|s| s.out.broken as f64)));
    g.add_point_field(Field::scalar(
        "energy_density",
        o(&|s| s.out.energy_density),
    ));
    g.add_point_field(Field::scalar("fluctuation", o(&|s| s.out.fluctuation_norm)));
    let loc: Option<Vec<Localization>> = states
        .par_iter()
        .enumerate()
        .map(|(k, s)| material.localization(k, s))
        .collect();
    if let Some(loc) = loc {
        g.add_point_field(Field::scalar(
            "acoustic_ratio",
            loc.iter().map(|l| l.ratio).collect(),
        ));
        g.add_point_field(Field::scalar(
            "critical_band_angle_deg",
            loc.iter().map(|l| l.band_angle_to_y_deg()).collect(),
        ));
    }
    g.add_point_field(Field::scalar(
        "fallback",
        o(&|s| f64::from(u8::from(s.out.fallback))),
    ));
    g
}

/// The particles of one RVE in its committed state (RVE frame, centred on its centroid):
/// polygon cells with the fluctuation vector, rotation, boundary flag; then one line per
/// bond (cell field `broken`). Particle cells have `kind` 0, bonds `kind` 1, and the images of
/// a periodic cell (copies of members across its boundary) `kind` 2.
pub fn rve_grid(material: &RveMaterial, index: usize, state: &RveState) -> Grid {
    let real = material.realization(index);
    let m = real.order.m();
    let q = &state.config.q;
    let mut aff = vec![0.0; q.len()];
    real.affine(&state.config.g[..m], &mut aff);
    let mut g = Grid::default();
    let mut fl = Vec::new();
    let mut rot = Vec::new();
    let mut bnd = Vec::new();
    let mut broken = Vec::new();
    let mut kind = Vec::new();
    let mut buf = [micro_dem::geometry::Vec2::zeros(); micro_dem::geometry::MAX_VERTICES];
    let is_boundary: Vec<bool> = (0..real.len())
        .map(|p| real.boundary.contains(&p))
        .collect();
    for p in 0..real.len() {
        let u = micro_dem::geometry::Vec2::new(q[3 * p], q[3 * p + 1]);
        let nv = real.model.placed_into(p, u, q[3 * p + 2], &mut buf);
        let base = g.points.len();
        g.points.extend(
            buf[..nv]
                .iter()
                .map(|v| [v.x - real.centroid.x, v.y - real.centroid.y]),
        );
        g.cells
            .push((CellType::Polygon, (base..base + nv).collect()));
        fl.push([q[3 * p] - aff[3 * p], q[3 * p + 1] - aff[3 * p + 1]]);
        rot.push(q[3 * p + 2]);
        bnd.push(f64::from(u8::from(is_boundary[p])));
        broken.push(0.0);
        kind.push(if p < real.n_members() { 0.0 } else { 2.0 });
    }
    for (k, b) in real.model.bonds().iter().enumerate() {
        let base = g.points.len();
        for p in [b.i, b.j] {
            g.points
                .push([real.x[p].x + q[3 * p], real.x[p].y + q[3 * p + 1]]);
        }
        g.cells.push((CellType::Line, vec![base, base + 1]));
        fl.push([0.0; 2]);
        rot.push(0.0);
        bnd.push(0.0);
        broken.push(f64::from(u8::from(state.config.broken[k])));
        kind.push(1.0);
    }
    g.cell_data = vec![
        Field::vector2("fluctuation", &fl),
        Field::scalar("rotation", rot),
        Field::scalar("boundary", bnd),
        Field::scalar("broken", broken),
        Field::scalar("kind", kind),
    ];
    g
}

/// Everything a `kind = "fe2"` scene defines: the macro problem and model, the RVE material,
/// the solver options and the load path.
#[derive(Debug)]
pub struct Setup {
    pub problem: Biaxial,
    pub model: Model,
    pub material: RveMaterial,
    pub options: SolverOptions,
    pub path: LoadPath,
}

impl Setup {
    /// [`drive`] of this set-up's problem, model, material and load path, with its solver
    /// options but at most `max_steps` converged steps.
    pub fn drive_steps(
        &self,
        max_steps: usize,
        on_step: impl FnMut(&Solver<'_, RveMaterial>, &StepReport, &StepBreaks),
    ) -> std::result::Result<(Solver<'_, RveMaterial>, PathEnd), FemError> {
        let mut options = self.options;
        options.max_steps = max_steps;
        drive(
            &self.problem,
            &self.model,
            &self.material,
            options,
            self.path,
            on_step,
        )
    }
}

/// Builds the [`Setup`] of a validated scene (`name` for messages). Builds the RVE
/// realizations in the current rayon pool.
pub fn setup(sc: &Fe2Scene, name: &str) -> Result<Setup> {
    let problem = Biaxial {
        width: sc.geometry.width,
        height: sc.geometry.height,
        element: ElementType::parse(&sc.mesh.element).expect("validated"),
        nx: sc.mesh.nx,
        ny: sc.mesh.ny,
        top_displacement: sc.loading.top_displacement,
        confinement: sc.loading.confinement,
    };
    let model = problem.model().map_err(|e| fem_err(name, e))?;
    let spec = sc.rve.spec();
    let how = if sc.rve.realization.as_deref() == Some("per_point") {
        Realizations::PerPoint(model.n_gauss())
    } else {
        Realizations::Shared
    };
    let weakening = sc.imperfection.as_ref().map(|i| Weakening {
        center: i.center,
        radius: i.radius,
        factor: i.factor,
    });
    let mut material = RveMaterial::new(spec, sc.seed, how, weakening)
        .map_err(|e| FedemError::input(name, Some(&format!("rve.{}", e.key)), e.rule))?;
    material.breaking = if sc.solver.method != "arclength" {
        BreakingMode::Staggered
    } else {
        BreakingMode::InSolve
    };
    let options = SolverOptions {
        max_iterations: sc.solver.max_iterations,
        tol_residual: sc.solver.tol_residual,
        tol_increment: sc.solver.tol_increment,
        max_cutbacks: sc.solver.max_cutbacks,
        max_steps: sc.run.max_steps.min(usize::MAX as u64) as usize,
        ..Default::default()
    };
    let path = if sc.solver.method == "events" {
        LoadPath::Events {
            max_increment: 1.0 / sc.solver.steps as f64,
            tolerance: sc.solver.event_tolerance,
            max_lambda: sc.solver.max_load_factor,
            stop_fraction: sc.solver.stop_fraction,
        }
    } else if sc.solver.method == "newton" {
        LoadPath::Staggered {
            steps: sc.solver.steps,
            max_lambda: sc.solver.max_load_factor,
            stop_fraction: sc.solver.stop_fraction,
            max_rounds: sc.solver.max_break_rounds,
        }
    } else {
        LoadPath::ArcLength {
            opts: ArcLengthOptions {
                initial_load_factor: sc.solver.initial_load_factor,
                ..Default::default()
            },
            stop_fraction: sc.solver.stop_fraction,
            max_lambda: sc.solver.max_load_factor,
        }
    };
    Ok(Setup {
        problem,
        model,
        material,
        options,
        path,
    })
}

/// Runs a `kind = "fe2"` scene (module docs).
pub fn run(src: &SceneSource, args: &SceneArgs) -> Result<()> {
    let start = Instant::now();
    let loaded: Loaded<Fe2Scene> = scene::load(src, "fe2")?;
    let sc = &loaded.scene;
    let name = loaded.name.clone();
    let threads = sc.run.effective_threads();
    let out = OutDir::create_for_run(&args.out_dir(&loaded.stem))?;
    std::fs::write(out.file("scene.toml"), &loaded.effective_toml)
        .map_err(|e| FedemError::io(out.file("scene.toml"), e))?;
    let Setup {
        problem,
        model,
        material,
        options,
        path,
    } = output::with_threads(threads, || setup(sc, &name))?;
    let spec = material.spec;
    let dir = out.path().to_path_buf();
    let mut mesh_series = Series::default();
    let mut gauss_series = Series::default();
    let mut snap_series: Vec<Series> = vec![Series::default(); sc.output.snapshots.len()];
    let mut snap_points: Vec<usize> = Vec::new();
    let mut curve = Curve {
        x_label: "top displacement (cm)".into(),
        y_label: "axial force on top (kN)".into(),
        x: vec![0.0],
        y: vec![0.0],
    };
    let mut per_step: Vec<Value> = Vec::new();
    let mut io_err: Option<FedemError> = None;
    let pb = output::progress(options.max_steps as u64, "fe2");
    let mut last_evals = 0u64;
    let delta = problem.top_displacement;
    let write_step = |s: &Solver<'_, RveMaterial>,
                      mesh_series: &mut Series,
                      gauss_series: &mut Series,
                      snap_series: &mut [Series],
                      snap_points: &mut Vec<usize>,
                      snapshot: bool|
     -> Result<()> {
        let time = s.lambda * delta;
        let mut g = Grid::from_mesh(&s.model.mesh);
        g.add_point_field(Field::vector2("u", &s.model.nodal_u(&s.u)));
        g.add_point_field(Field::scalar("phi", s.model.nodal_phi(&s.u)));
        mesh_series.push(&dir, "fe2", time, &g).map_err(vtk_io)?;
        gauss_series
            .push(
                &dir,
                "gauss",
                time,
                &gauss_grid(s.model, s.material, &s.committed),
            )
            .map_err(vtk_io)?;
        if snap_points.is_empty() && !sc.output.snapshots.is_empty() {
            for p in &sc.output.snapshots {
                let k = (0..s.committed.len())
                    .min_by(|&a, &b| {
                        let da = dist(s.committed[a].out.x, *p);
                        let db = dist(s.committed[b].out.x, *p);
                        da.total_cmp(&db).then(a.cmp(&b))
                    })
                    .unwrap_or(0);
                snap_points.push(k);
            }
        }
        if snapshot {
            for (j, &k) in snap_points.iter().enumerate() {
                snap_series[j]
                    .push(
                        &dir,
                        &format!("rve_{j}"),
                        time,
                        &rve_grid(s.material, k, &s.committed[k]),
                    )
                    .map_err(vtk_io)?;
            }
        }
        Ok(())
    };
    // Inside a step (a long one: many RVE solves, dynamic-relaxation fallbacks) the bar shows
    // each macro Newton iteration as it happens.
    let step_start_evals = std::sync::atomic::AtomicU64::new(0);
    let on_iteration = |it: macro_fem::Iteration| {
        let c = &material.counters;
        pb.set_message(format!(
            "step {} towards λ = {:.4}: iteration {}, residual {:.1e}, {} RVE solves in the step, {} bond failures so far",
            it.step,
            it.load_factor,
            it.iteration,
            it.residual,
            c.evaluations.load(Ordering::Relaxed) - step_start_evals.load(Ordering::Relaxed),
            c.bond_failures.load(Ordering::Relaxed)
        ));
    };
    // The first committed step at which a damaged point's tangent loses ellipticity.
    let mut ellipticity_lost: Option<(usize, f64, f64)> = None;
    let result = output::with_threads(threads, || {
        let on_step = |s: &Solver<'_, RveMaterial>, rep: &StepReport, br: &StepBreaks| {
            let critical = critical_point(s.material, &s.committed);
            if let Some((_, l)) = critical
                && l.ratio <= 0.0
                && ellipticity_lost.is_none()
            {
                ellipticity_lost = Some((rep.step, s.lambda * delta, l.band_angle_to_y_deg()));
            }
            let evals = material.counters.evaluations.load(Ordering::Relaxed);
            step_start_evals.store(evals, Ordering::Relaxed);
            let broken = broken_bonds(&s.committed);
            let fallbacks = s.committed.iter().filter(|x| x.out.fallback).count();
            pb.inc(1);
            pb.set_message(format!(
                "step {} λ = {:.4}, {} it, residual {:.1e}, {} RVE solves, {} bonds broken ({} in {} rounds)",
                rep.step,
                rep.load_factor,
                rep.iterations,
                rep.residuals.last().copied().unwrap_or(0.0),
                evals - last_evals,
                broken,
                br.bonds,
                br.rounds
            ));
            let f = problem.force(s);
            curve.x.push(s.lambda * delta);
            curve.y.push(f);
            per_step.push(json!({
                "step": rep.step,
                "load_factor": rep.load_factor,
                "top_displacement": s.lambda * delta,
                "force": f,
                "iterations": rep.iterations,
                "residuals": rep.residuals,
                "cutbacks": rep.cutbacks,
                "rve_evaluations": evals - last_evals,
                "broken_bonds": broken,
                "dr_fallback_points": fallbacks,
                "break_rounds": br.rounds,
                "bonds_broken_in_step": br.bonds,
                "reequilibration_iterations": br.iterations,
                "path_following": rep.path_following,
                "path_following_retries": s.path_following_retries,
                "min_acoustic_ratio": critical.map(|(_, l)| l.ratio),
                "critical_band_angle_deg": critical.map(|(_, l)| l.band_angle_to_y_deg()),
            }));
            last_evals = evals;
            let n = s.reports.len() + 1;
            if sc.output.vtk && n.is_multiple_of(sc.output.vtk_every) && io_err.is_none() {
                let snap = n.is_multiple_of(sc.output.snapshot_every);
                if let Err(e) = write_step(
                    s,
                    &mut mesh_series,
                    &mut gauss_series,
                    &mut snap_series,
                    &mut snap_points,
                    snap,
                ) {
                    io_err = Some(e);
                }
            }
        };
        drive_observed(
            &problem,
            &model,
            &material,
            options,
            path,
            on_step,
            Some(&on_iteration),
        )
    });
    pb.finish_and_clear();
    let mut summary = Summary::new("run", &loaded, sc.seed, threads, start);
    summary.command = if args.command_line.is_empty() {
        "run".into()
    } else {
        args.command_line.clone()
    };
    let real = material.realization(0);
    let nreal = material.n_realizations() as u64;
    summary.counts.elements = Some(model.elements.len() as u64);
    summary.counts.dofs = Some(model.dofs.n_dofs as u64);
    summary.counts.gauss_points = Some(model.n_gauss() as u64);
    summary.counts.particles = Some(real.len() as u64 * nreal);
    summary.counts.bonds = Some(real.model.n_bonds() as u64 * model.n_gauss() as u64);
    let c = &material.counters;
    let counters = json!({
        "rve_evaluations": c.evaluations.load(Ordering::Relaxed),
        "linear_evaluations": c.linear.load(Ordering::Relaxed),
        "cached_evaluations": c.cached.load(Ordering::Relaxed),
        "dr_fallbacks": c.fallbacks.load(Ordering::Relaxed),
        "bond_failures_evaluated": c.bond_failures.load(Ordering::Relaxed),
        "rve_failures": c.failures.load(Ordering::Relaxed),
        "path_following_retries": c.path_following_retries.load(Ordering::Relaxed),
        "path_following_evaluations": c.path_following.load(Ordering::Relaxed),
    });
    summary.extra.insert("rve_statistics".into(), counters);
    summary.extra.insert(
        "rve".into(),
        json!({
            "size": spec.size,
            "particles": real.n_members(),
            "images": real.images.len(),
            "bonds": real.model.n_bonds(),
            "boundary_particles": real.boundary.len(),
            "volume_cm2": real.volume,
            "realizations": nreal,
            "seed": sc.seed,
            "kinematics": sc.rve.kinematics,
            "solver": sc.rve.solver,
            "boundary": spec.boundary.name(),
        }),
    );
    let fallbacks = c.fallbacks.load(Ordering::Relaxed);
    let retries = c.path_following_retries.load(Ordering::Relaxed);
    let mut notes = Vec::new();
    if fallbacks > 0 {
        notes.push(format!(
            "Newton stalled in {fallbacks} RVE solves; dynamic relaxation took over (see steps[].dr_fallback_points)"
        ));
    }
    if retries > 0 {
        notes.push(format!(
            "{retries} macro attempts (residuals that stalled or repeated with a period of two to four, or a re-equilibration that met an RVE it could not solve) were retried with the RVEs solved along the path from the committed state in {} substeps ({} RVE evaluations; rve_statistics)",
            crate::rve::PATH_SUBSTEPS,
            c.path_following.load(Ordering::Relaxed)
        ));
    }
    if !notes.is_empty() {
        summary.extra.insert("notes".into(), json!(notes));
    }
    summary
        .extra
        .insert("element".into(), json!(sc.mesh.element));
    summary.extra.insert("steps".into(), Value::Array(per_step));
    match result {
        Ok((s, end)) => {
            if let Some(e) = io_err {
                return Err(e);
            }
            if sc.output.vtk {
                write_step(
                    &s,
                    &mut mesh_series,
                    &mut gauss_series,
                    &mut snap_series,
                    &mut snap_points,
                    true,
                )?;
                mesh_series
                    .write_pvd(&dir.join("fe2.pvd"))
                    .map_err(vtk_io)?;
                gauss_series
                    .write_pvd(&dir.join("gauss.pvd"))
                    .map_err(vtk_io)?;
                for (j, ser) in snap_series.iter().enumerate() {
                    ser.write_pvd(&dir.join(format!("rve_{j}.pvd")))
                        .map_err(vtk_io)?;
                }
            }
            let broken = broken_bonds(&s.committed);
            summary.counts.steps = Some(s.reports.len() as u64);
            summary.counts.broken_bonds = Some(broken as u64);
            let (ipk, peak) =
                curve
                    .y
                    .iter()
                    .copied()
                    .enumerate()
                    .fold(
                        (0, f64::NEG_INFINITY),
                        |a, (i, y)| if y > a.1 { (i, y) } else { a },
                    );
            let dmg: Vec<f64> = s.committed.iter().map(|x| x.out.damage).collect();
            let xs: Vec<[f64; 2]> = s.committed.iter().map(|x| x.out.x).collect();
            let area = gauss_areas(&model);
            let band = macro_fem::problems::measure_band(&xs, &dmg, &dmg, &area, 0.5);
            let max_damage = dmg.iter().copied().fold(0.0, f64::max);
            let damaged = dmg.iter().filter(|d| **d > 0.0).count();
            let last = *curve.y.last().unwrap_or(&0.0);
            for (key, v) in [
                ("peak_force", peak),
                ("peak_top_displacement", curve.x[ipk]),
                ("final_force", last),
                (
                    "final_over_peak",
                    if peak > 0.0 { last / peak } else { 0.0 },
                ),
                ("max_damage", max_damage),
                ("damaged_gauss_points", damaged as f64),
                ("broken_bonds", broken as f64),
                ("dr_fallbacks", fallbacks as f64),
            ] {
                match finite_json(v, &format!("results.{key}")) {
                    Ok(v) => summary.results.insert(key.into(), v),
                    Err(e) => return Err(summary.fail(&out, start, e)),
                };
            }
            // No band to measure (no damage, or at fewer than two points: a coarse mesh):
            // null, not a number.
            let lost: Vec<f64> = s
                .committed
                .iter()
                .enumerate()
                .filter_map(|(k, st)| s.material.localization(k, st))
                .filter(|l| l.ratio <= 0.0)
                .map(|l| l.band_angle_to_y_deg())
                .collect();
            for (key, v) in [
                (
                    "ellipticity_lost_at_step",
                    ellipticity_lost.map(|e| e.0 as f64),
                ),
                (
                    "ellipticity_lost_at_top_displacement",
                    ellipticity_lost.map(|e| e.1),
                ),
                (
                    "ellipticity_lost_band_angle_to_axis_deg",
                    ellipticity_lost.map(|e| e.2),
                ),
                ("points_without_ellipticity", Some(lost.len() as f64)),
                ("critical_band_angle_median_deg", median(&lost)),
                ("band_width", band.map(|b| b.width)),
                // the band line's angle to the loading (y) axis, in [0°, 90°]
                (
                    "band_angle_to_axis_deg",
                    band.map(|b| 90.0 - b.angle_deg.abs()),
                ),
            ] {
                let v = match v.map(|v| finite_json(v, &format!("results.{key}"))) {
                    Some(Err(e)) => return Err(summary.fail(&out, start, e)),
                    Some(Ok(v)) => v,
                    None => serde_json::Value::Null,
                };
                summary.results.insert(key.into(), v);
            }
            summary.curve = curve.clone();
            summary.stopped_by = match end {
                PathEnd::Completed => StoppedBy::Completed,
                PathEnd::MaxSteps => StoppedBy::MaxSteps,
            };
            // A non-finite curve point is a failure: `write` records it, and nothing is plotted.
            if curve.x.iter().chain(&curve.y).any(|x| !x.is_finite()) {
                summary.write(&out)?;
            }
            plot_curve(
                &curve,
                &out.file("load_curve.png"),
                &out.file("force_by_step.png"),
                peak,
            )?;
            damage_map(&model, &s.committed, &out.file("damage.png"))?;
            localization_map(
                &model,
                &material,
                &s.committed,
                &out.file("localization.png"),
            )?;
            summary.wall_s = start.elapsed().as_secs_f64();
            summary.write(&out)?;
            eprintln!(
                "fedem run: {} (FE², {} elements, {} Gauss points with RVE_{} of {} particles, {} steps, peak {:.4} kN, {} bonds broken) → {}",
                name,
                model.elements.len(),
                model.n_gauss(),
                spec.size,
                real.n_members(),
                s.reports.len(),
                peak,
                broken,
                out.path().display()
            );
            Ok(())
        }
        Err(e) => {
            let e = fem_err(&name, e);
            if let FedemError::Numerical { .. } = &e {
                summary.curve = curve.clone();
                mesh_series.write_pvd(&dir.join("fe2.pvd")).ok();
                gauss_series.write_pvd(&dir.join("gauss.pvd")).ok();
                return Err(summary.fail(&out, start, e));
            }
            Err(e)
        }
    }
}

/// `localization.png`: per element the smallest `log10` acoustic ratio of its points (the
/// loss of acoustic stiffness against the intact RVE, [`RveMaterial::localization`]; a ratio
/// ≤ 0 is drawn at the floor of the scale), and at every point below a ratio of 0.1 a tick
/// along its critical band line (perpendicular to the normal of the minimum). Written only
/// when every point has the indicator.
fn localization_map(
    model: &Model,
    material: &RveMaterial,
    states: &[RveState],
    path: &Path,
) -> Result<()> {
    const FLOOR: f64 = -8.0;
    let Some(loc) = states
        .iter()
        .enumerate()
        .map(|(k, st)| material.localization(k, st))
        .collect::<Option<Vec<Localization>>>()
    else {
        return Ok(());
    };
    let ngp = model.rule.len();
    let ncorner = match model.etype.cell_kind() {
        meshes::CellKind::Tri3 | meshes::CellKind::Tri6 => 3,
        _ => 4,
    };
    let level = |r: f64| if r > 0.0 { r.log10().max(FLOOR) } else { FLOOR };
    let area = gauss_areas(model);
    let lowest = loc.iter().map(|l| l.ratio).fold(f64::INFINITY, f64::min);
    let polygons = model
        .elements
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let v = (0..ngp)
                .map(|q| level(loc[k * ngp + q].ratio))
                .fold(f64::INFINITY, f64::min);
            (
                e.nodes[..ncorner].iter().map(|&n| model.nodes[n]).collect(),
                Some(v),
            )
        })
        .collect();
    let segments = loc
        .iter()
        .zip(states)
        .zip(&area)
        .filter(|((l, _), _)| l.ratio < 0.1)
        .map(|((l, st), a)| {
            let half = 0.45 * (a * ngp as f64).sqrt() / (ngp as f64).sqrt();
            let (sn, cs) = (l.normal_deg + 90.0).to_radians().sin_cos();
            let x = st.out.x;
            (
                [x[0] - half * cs, x[1] - half * sn],
                [x[0] + half * cs, x[1] + half * sn],
                None,
                2,
            )
        })
        .collect();
    let map = meshes::plot::MapPlot {
        title: format!(
            "acoustic ratio min det Q/det Q_el (lowest {lowest:.1e}), ticks: band lines"
        ),
        polygons,
        segments,
        range: Some((FLOOR, 0.0)),
        value_label: "log10 acoustic ratio".into(),
        ..Default::default()
    };
    map.write(path, 500).map_err(|e| FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    })
}

/// The damaged point (a broken bond or a contact) with the smallest acoustic ratio, the lowest
/// index on a tie; `None` without one.
fn critical_point(material: &RveMaterial, states: &[RveState]) -> Option<(usize, Localization)> {
    states
        .par_iter()
        .enumerate()
        .filter(|(_, st)| st.out.broken > 0 || st.out.contacts > 0)
        .filter_map(|(k, st)| material.localization(k, st).map(|l| (k, l)))
        .min_by(|a, b| a.1.ratio.total_cmp(&b.1.ratio).then(a.0.cmp(&b.0)))
}

fn median(v: &[f64]) -> Option<f64> {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    (n > 0).then(|| 0.5 * (v[(n - 1) / 2] + v[n / 2]))
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Quadrature weight × det J of every Gauss point.
pub fn gauss_areas(model: &Model) -> Vec<f64> {
    let ngp = model.rule.len();
    let mut area = Vec::with_capacity(model.n_gauss());
    for e in &model.elements {
        let xs: Vec<[f64; 2]> = e.nodes.iter().map(|&n| model.nodes[n]).collect();
        let sc = macro_fem::element::size_scale(&xs);
        for q in 0..ngp {
            let a =
                macro_fem::element::eval_point(&model.etype, &xs, model.rule.points[q], e.id, sc)
                    .map(|pd| model.rule.weights[q] * pd.det_j)
                    .unwrap_or(0.0);
            area.push(a);
        }
    }
    area
}

/// The load–displacement curve (the path in step order as a line, the converged states as
/// markers) to `path`, and the force against the step number to `by_step` (the event-driven
/// path goes back and forth in displacement after the peak; by step it reads as a curve).
fn plot_curve(c: &Curve, path: &Path, by_step: &Path, peak: f64) -> Result<()> {
    let io = |e: meshes::plot::PlotError| FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    };
    let plot = meshes::plot::LinePlot {
        title: format!("FE² load curve (peak {peak:.4} kN)"),
        x_label: c.x_label.clone(),
        y_label: c.y_label.clone(),
        series: vec![
            meshes::plot::Series {
                name: "path (step order)".into(),
                x: c.x.clone(),
                y: c.y.clone(),
                points: false,
            },
            meshes::plot::Series {
                name: "converged steps".into(),
                x: c.x.clone(),
                y: c.y.clone(),
                points: true,
            },
        ],
        log_x: false,
        log_y: false,
    };
    plot.write(path, (900, 600)).map_err(io)?;
    let steps: Vec<f64> = (0..c.y.len()).map(|i| i as f64).collect();
    let plot = meshes::plot::LinePlot {
        title: format!("FE² force by load step (peak {peak:.4} kN)"),
        x_label: "load step".into(),
        y_label: c.y_label.clone(),
        series: vec![meshes::plot::Series {
            name: "FE² (DEM RVEs)".into(),
            x: steps,
            y: c.y.clone(),
            points: true,
        }],
        log_x: false,
        log_y: false,
    };
    plot.write(by_step, (900, 600)).map_err(io)
}

/// The element-mean RVE damage (broken-bond fraction) over the reference mesh.
fn damage_map(model: &Model, states: &[RveState], path: &Path) -> Result<()> {
    let ngp = model.rule.len();
    let ncorner = match model.etype.cell_kind() {
        meshes::CellKind::Tri3 | meshes::CellKind::Tri6 => 3,
        _ => 4,
    };
    let dmax = states.iter().map(|s| s.out.damage).fold(0.0, f64::max);
    let polygons = model
        .elements
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let d: f64 = (0..ngp)
                .map(|q| states[k * ngp + q].out.damage)
                .sum::<f64>()
                / ngp as f64;
            (
                e.nodes[..ncorner].iter().map(|&n| model.nodes[n]).collect(),
                Some(d),
            )
        })
        .collect();
    let map = meshes::plot::MapPlot {
        title: format!("RVE damage (broken-bond fraction, element mean; max {dmax:.3})"),
        polygons,
        range: Some((0.0, dmax.max(1e-12))),
        value_label: "broken-bond fraction".into(),
        ..Default::default()
    };
    map.write(path, 500).map_err(|e| FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    })
}
