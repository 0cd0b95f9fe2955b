//! Newton attempts that converge linearly (near a limit point the tangent is nearly singular).
//! A re-equilibration after a history update (`Solver::reequilibrate`, the FE² driver's step
//! after bonds broke) cannot cut back: it may run past `max_iterations` while the observed rate
//! reaches the tolerance within `STEADY_EXTENSION` times the cap; a slower one still fails at
//! the cap. A load step keeps the plain cap and is cut back.
//!
//! The material: the micropolar elastic law with a history factor on its stress (the
//! "history update" halves it in the lower half of the specimen) and a tangent `s` times the
//! true one. Newton then contracts the error by `|1 − 1/s|` per iteration: linear
//! convergence at a known rate, as near a limit point.

use macro_fem::bc::{BoundaryConditions, Component};
use macro_fem::element::ElementType;
use macro_fem::material::{
    Formulation, GaussPointId, Kinematics, LinearMicropolar, Material, MaterialError,
    MicropolarConstants, Response,
};
use macro_fem::{Model, STEADY_EXTENSION, Solver, SolverOptions};
use meshes::structured;

/// Stress `factor · C ε` with the history `factor`; tangent `s · factor · C` at the points
/// left of x = 0.5 (all points with `everywhere`), the true one elsewhere.
struct InexactTangent {
    law: LinearMicropolar,
    s: f64,
    everywhere: bool,
}

impl InexactTangent {
    fn new(s: f64, everywhere: bool) -> Self {
        InexactTangent {
            law: LinearMicropolar::new(MicropolarConstants {
                lambda: 500.0,
                mu: 400.0,
                mu_c: 100.0,
                d: 0.01,
            }),
            s,
            everywhere,
        }
    }
}

impl Material for InexactTangent {
    type State = f64;

    fn formulation(&self) -> Formulation {
        Formulation::Micropolar
    }

    fn initial_state(&self, _gp: &GaussPointId) -> f64 {
        1.0
    }

    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &f64,
        trial: &mut f64,
    ) -> Result<Response, MaterialError> {
        let mut r = self.law.evaluate(gp, kin, &(), &mut ())?;
        *trial = *committed;
        for v in &mut r.stress[..r.n] {
            *v *= committed;
        }
        let s = if self.everywhere || gp.x[0] < 0.5 {
            self.s
        } else {
            1.0
        };
        for v in &mut r.tangent[..r.n * r.n] {
            *v *= committed * s;
        }
        r.energy_density *= committed;
        Ok(r)
    }
}

fn model() -> Model {
    let et = ElementType::parse("Q4/Q4").unwrap();
    let mesh =
        structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 2.0], [2, 4], [1.0, 1.0]).unwrap();
    let mut bc = BoundaryConditions::default();
    bc.fix("bottom", Component::Ux, 0.0)
        .fix("bottom", Component::Uy, 0.0)
        .fix("bottom", Component::Phi, 0.0)
        .fix("top", Component::Ux, 0.01)
        .fix("top", Component::Uy, -0.01);
    Model::new(mesh, et, Formulation::Micropolar, &bc).unwrap()
}

/// Loads to λ = 1 with a generous cap, halves the stress factor of every point below
/// mid-height, and re-equilibrates with the cap `cap`: the report of the re-equilibration, or
/// its error.
fn reequilibrate(s: f64, cap: usize) -> Result<macro_fem::StepReport, String> {
    reequilibrate_with(s, cap, SolverOptions::default())
}

/// [`reequilibrate`] with the tolerances of `options`.
fn reequilibrate_with(
    s: f64,
    cap: usize,
    options: SolverOptions,
) -> Result<macro_fem::StepReport, String> {
    let m = model();
    let material = InexactTangent::new(s, true);
    let mut solver = Solver::new(&m, &material, options).unwrap();
    solver.options.max_iterations = 200;
    solver.solve_to(1.0, 1, |_, _| {}).unwrap();
    let ngp = m.rule.len();
    for (k, e) in m.elements.iter().enumerate() {
        let yc: f64 = e.nodes.iter().map(|&n| m.nodes[n][1]).sum::<f64>() / e.nodes.len() as f64;
        if yc < 1.0 {
            for q in 0..ngp {
                solver.committed[k * ngp + q] = 0.5;
            }
        }
    }
    solver.options.max_iterations = cap;
    solver.reequilibrate().map_err(|e| e.to_string())
}

/// Tangent twice the true one: the error halves per iteration. From a relative residual of
/// order 0.1 the tolerance 1e-9 takes about 27 iterations — past a cap of 10, within
/// `STEADY_EXTENSION` × 10 — and the run converges there at the rate 0.5.
#[test]
fn a_steadily_converging_reequilibration_runs_past_the_cap() {
    let cap = 10;
    let rep = reequilibrate(2.0, cap).unwrap();
    let r = &rep.residuals;
    println!(
        "{} iterations: {:.3e} … {:.3e}",
        rep.iterations,
        r[0],
        r[r.len() - 1]
    );
    assert!(
        rep.iterations > cap && rep.iterations <= STEADY_EXTENSION * cap,
        "{} iterations",
        rep.iterations
    );
    assert!(*r.last().unwrap() <= SolverOptions::default().tol_residual);
    for k in 3..r.len() {
        let rate = r[k] / r[k - 1];
        assert!((0.4..=0.6).contains(&rate), "rate {rate} at iteration {k}");
    }
}

/// Within the cap nothing changes: the exact tangent converges quadratically in a few
/// iterations.
#[test]
fn an_exact_tangent_reequilibrates_within_the_cap() {
    let rep = reequilibrate(1.0, 10).unwrap();
    assert!(rep.iterations <= 3, "{} iterations", rep.iterations);
}

/// A rate of 0.95 (tangent 20 times the true one) would need far more than the extension: the
/// re-equilibration fails at the cap and says so, with the residuals that show the slow rate.
#[test]
fn a_slow_reequilibration_still_fails_at_the_cap() {
    let e = reequilibrate(20.0, 10).unwrap_err();
    assert!(
        e.contains("re-equilibration after a history update: no convergence in 10 iterations"),
        "{e}"
    );
    // The message shows how it stalled: the last five residuals, each 0.95 of the one before.
    let tail: Vec<f64> = e
        .split("the last five: ")
        .nth(1)
        .and_then(|t| t.split(')').next())
        .unwrap_or_else(|| panic!("no residual tail in {e}"))
        .split(", ")
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(tail.len(), 5, "{e}");
    for w in tail.windows(2) {
        assert!((0.93..=0.97).contains(&(w[1] / w[0])), "{e}");
    }
    // The tangent is stiff everywhere (only too stiff): the report says the material kept its
    // stiffness, so the slow rate is not a lost mode.
    assert!(
        e.contains("at the last iterate every material tangent keeps its stiffness"),
        "{e}"
    );
}

/// A load step keeps the plain cap: at the rate 0.5 it runs out of iterations and is cut back
/// (the increments of the FE² event path are another path when cut, which measured better
/// than iterating on); with a linear response every cut-back starts the same rate again, so
/// the step fails after its cut-backs. The tangent is twice the true one in the left half only
/// (a uniformly scaled tangent predicts the linear response exactly).
#[test]
fn a_load_step_is_cut_back_rather_than_extended() {
    let m = model();
    let material = InexactTangent::new(2.0, false);
    let options = SolverOptions {
        max_iterations: 10,
        max_cutbacks: 2,
        ..Default::default()
    };
    let mut solver = Solver::new(&m, &material, options).unwrap();
    let e = solver.solve_to(1.0, 1, |_, _| {}).unwrap_err().to_string();
    assert!(
        e.contains("no convergence in 10 iterations") && e.contains("after 2 cut-backs"),
        "{e}"
    );
    assert!(
        e.contains("at the last iterate every material tangent keeps its stiffness"),
        "{e}"
    );
    // With room for the rate the same step converges, in more than 10 iterations.
    let mut solver = Solver::new(
        &m,
        &material,
        SolverOptions {
            max_iterations: 40,
            ..Default::default()
        },
    )
    .unwrap();
    solver.solve_to(1.0, 1, |_, _| {}).unwrap();
    assert!(solver.reports.last().unwrap().iterations > 10);
}

/// Below the residual tolerance an attempt is accepted once the increments meet theirs or the
/// residual is a thousand times below it. With the FE² scenes' residual tolerance (1e-8) and
/// an increment tolerance out of reach, the rate 0.5 brings the residual below 1e-8 past the
/// cap of 10, and the steady rate then carries the attempt on to 1e-11 (the increments alone,
/// needing ~1000 more iterations, would not).
#[test]
fn below_the_tolerance_a_steady_residual_is_followed_to_the_thousandth() {
    let options = SolverOptions {
        tol_residual: 1e-8,
        tol_increment: 1e-300,
        ..Default::default()
    };
    let rep = reequilibrate_with(2.0, 10, options).unwrap();
    let r = &rep.residuals;
    let below = r.iter().position(|&v| v <= 1e-8).unwrap();
    println!(
        "{} iterations: below 1e-8 at iteration {below} ({:.3e}), last {:.3e}",
        rep.iterations,
        r[below],
        r[r.len() - 1]
    );
    assert!(below > 10, "below the tolerance within the cap: {below}");
    assert!(rep.iterations > below + 3, "{} iterations", rep.iterations);
    assert!(*r.last().unwrap() <= 1e-11);
    assert!(r[r.len() - 2] > 1e-11);
}
