//! What a Newton failure that names no Gauss point says about the material
//! (`Solver::with_tangent_diagnosis`): every point is evaluated at the iterate where Newton
//! stopped, and the report names the weakest tangent (`Response::weakest_mode`) and how many
//! points have lost their stiffness in some mode, or — out of iterations — where the last Newton
//! step's linearization failed; an attempt whose residuals alternate with period two is retried
//! once with the material's path-following evaluation (`Material::set_path_following`). The
//! load-step and re-equilibration reports of a tangent that is only inexact, and keeps its
//! stiffness, are checked in `reequilibration.rs`.

use macro_fem::bc::{BoundaryConditions, Component, Load};
use macro_fem::element::ElementType;
use macro_fem::material::{
    Formulation, GaussPointId, Kinematics, LinearMicropolar, Material, MaterialError,
    MicropolarConstants, Response,
};
use macro_fem::{Model, Solver, SolverOptions};
use meshes::structured;

/// The micropolar law of these tests.
fn law() -> LinearMicropolar {
    LinearMicropolar::new(MicropolarConstants {
        lambda: 500.0,
        mu: 400.0,
        mu_c: 100.0,
        d: 0.01,
    })
}

/// What acts on the top of [`column`].
enum Top {
    /// u_y prescribed (scaled by λ).
    Displacement(f64),
    /// A vertical traction (scaled by λ).
    Traction(f64),
}

/// A 1 × 2 column in 2 × 4 Q4/Q4 micropolar elements, clamped at the bottom (u and φ).
fn column(top: Top) -> Model {
    let et = ElementType::parse("Q4/Q4").unwrap();
    let mesh =
        structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 2.0], [2, 4], [1.0, 1.0]).unwrap();
    let mut bc = BoundaryConditions::default();
    bc.fix("bottom", Component::Ux, 0.0)
        .fix("bottom", Component::Uy, 0.0)
        .fix("bottom", Component::Phi, 0.0);
    match top {
        Top::Displacement(u) => {
            bc.fix("top", Component::Uy, u);
        }
        Top::Traction(t) => bc.loads.push(Load::Traction {
            group: "top".into(),
            t: [0.0, t],
        }),
    }
    Model::new(mesh, et, Formulation::Micropolar, &bc).unwrap()
}

/// A micropolar law that saturates: s = C e · min(1, e_y / ‖e‖_C) with ‖e‖_C = √(eᵀ C e).
/// Beyond e_y its tangent (e_y/‖e‖_C)(C − C e (C e)ᵀ/‖e‖²_C) has no stiffness along e, and
/// the stress it can carry is bounded, so a traction above that bound has no equilibrium.
struct Saturating {
    law: LinearMicropolar,
    e_y: f64,
}

impl Material for Saturating {
    type State = ();

    fn formulation(&self) -> Formulation {
        Formulation::Micropolar
    }

    fn initial_state(&self, _gp: &GaussPointId) {}

    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        _committed: &(),
        _trial: &mut (),
    ) -> Result<Response, MaterialError> {
        let mut r = self.law.evaluate(gp, kin, &(), &mut ())?;
        let n = r.n;
        let mut e = [0.0; macro_fem::material::MAX_STRAIN];
        kin.strain(&mut e);
        let ce: Vec<f64> = (0..n).map(|i| r.stress[i]).collect();
        let norm = (0..n).map(|i| e[i] * ce[i]).sum::<f64>().sqrt();
        if norm > self.e_y {
            let g = self.e_y / norm;
            for i in 0..n {
                r.stress[i] = g * ce[i];
                for j in 0..n {
                    let c = r.tangent[i * n + j];
                    r.tangent[i * n + j] = g * (c - ce[i] * ce[j] / (norm * norm));
                }
            }
            r.energy_density = self.e_y * (norm - 0.5 * self.e_y);
        }
        Ok(r)
    }
}

/// A column (1 × 2, 2 × 4 elements) under a top traction ten times what the saturated law can
/// carry: the step is cut back towards the limit load and fails there, and the report says
/// that the material has lost its stiffness — at every point evaluated, the weakest with a
/// ratio at round-off, in the axial strain ε̄22 — the same on one and two threads.
#[test]
fn a_failure_beyond_the_limit_load_reports_the_points_without_stiffness() {
    let law = law();
    // ‖e‖_C = e_y in uniaxial strain ε̄22 = ε carries T22 = √(λ + 2μ) e_y: 10.8 at e_y = 0.3.
    let e_y = 0.3;
    let limit = (500.0f64 + 800.0).sqrt() * e_y;
    let m = column(Top::Traction(-10.0 * limit));
    let material = Saturating { law, e_y };
    let mut reports = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let e = pool.install(|| {
            let options = SolverOptions {
                max_cutbacks: 6,
                ..Default::default()
            };
            let mut solver = Solver::new(&m, &material, options).unwrap();
            let e = solver.solve_to(1.0, 1, |_, _| {}).unwrap_err().to_string();
            // The failure is near the limit load, which the cut-backs approach from below.
            assert!(solver.lambda > 0.0 && solver.lambda < 0.1 + 1e-12, "{e}");
            e
        });
        reports.push(e);
    }
    let e = &reports[0];
    println!("{e}");
    let n_points = 2 * 4 * 4;
    let lost: usize = e
        .split("lost its stiffness in some mode at ")
        .nth(1)
        .and_then(|t| t.split(" of ").next())
        .unwrap_or_else(|| panic!("no lost-stiffness report in {e}"))
        .parse()
        .unwrap();
    assert!(e.contains(&format!("of {n_points} Gauss points")), "{e}");
    assert!(lost >= 1 && lost <= n_points, "{e}");
    let ratio: f64 = e
        .split("the weakest: element ")
        .nth(1)
        .and_then(|t| t.split("): ").nth(1))
        .and_then(|t| t.split(' ').next())
        .unwrap_or_else(|| panic!("no weakest point in {e}"))
        .parse()
        .unwrap();
    assert!(ratio < 1e-12, "{e}");
    assert!(e.contains("(mostly ε̄22)"), "{e}");
    assert_eq!(
        reports[0], reports[1],
        "the report depends on the thread count"
    );
}

/// The micropolar law with a stress jump at one Gauss point: T22 gains −j once ε̄22 < e_c
/// (`Some(e_c)`; `None`: never, `Some(+∞)`: always). A discontinuous response such as an RVE
/// that jumps to another equilibrium.
struct Jump {
    law: LinearMicropolar,
    point: usize,
    e_c: Option<f64>,
    j: f64,
    /// The point's ε̄22 at its last evaluation.
    seen: std::sync::Mutex<f64>,
    /// Whether the law has a path-following evaluation (`Material::set_path_following`), and
    /// whether it is on: it then stays on the branch of the committed state, which has no
    /// jump (a bistable point followed from where it was).
    can_follow: bool,
    following: std::sync::atomic::AtomicBool,
}

impl Material for Jump {
    type State = ();

    fn formulation(&self) -> Formulation {
        Formulation::Micropolar
    }

    fn initial_state(&self, _gp: &GaussPointId) {}

    fn set_path_following(&self, on: bool) -> bool {
        if self.can_follow {
            self.following
                .store(on, std::sync::atomic::Ordering::Relaxed);
        }
        self.can_follow
    }

    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        _committed: &(),
        _trial: &mut (),
    ) -> Result<Response, MaterialError> {
        let mut r = self.law.evaluate(gp, kin, &(), &mut ())?;
        let mut e = [0.0; macro_fem::material::MAX_STRAIN];
        kin.strain(&mut e);
        if gp.index == self.point {
            *self.seen.lock().unwrap() = e[1];
            let follow = self.following.load(std::sync::atomic::Ordering::Relaxed);
            if !follow && self.e_c.is_some_and(|c| e[1] < c) {
                r.stress[1] -= self.j;
            }
        }
        Ok(r)
    }
}

/// Newton on a response with a jump at one point, placed between the equilibria of its two
/// branches (without the jump the point's ε̄22 is below e_c, with it above): no state is in
/// equilibrium, each Newton step lands on the other branch's equilibrium, and the residual
/// alternates with period two. The report names that point as holding all the departure from
/// the linearization (1 point of 32 holding 90 %), and the tangents as sound. A law with a
/// path-following evaluation is retried once with it, and converges.
#[test]
fn a_period_two_cycle_is_traced_to_the_point_whose_response_jumps_and_retried_along_the_path() {
    let m = column(Top::Displacement(-0.01));
    let law = law();
    // Element 3 (second row from the bottom, right), its first point.
    let point = 3 * 4;
    let j = 0.5;
    let options = SolverOptions {
        max_cutbacks: 0,
        ..Default::default()
    };
    let strain_at = |e_c: Option<f64>| {
        let material = Jump {
            law,
            point,
            e_c,
            j,
            seen: Default::default(),
            can_follow: false,
            following: Default::default(),
        };
        let mut s = Solver::new(&m, &material, options).unwrap();
        s.solve_to(1.0, 1, |_, _| {}).unwrap();
        // The last evaluation is the converged state's residual check.
        *material.seen.lock().unwrap()
    };
    let (below, above) = (strain_at(None), strain_at(Some(f64::INFINITY)));
    assert!(below < above, "{below} {above}");
    let e_c = 0.5 * (below + above);
    let material = Jump {
        law,
        point,
        e_c: Some(e_c),
        j,
        seen: Default::default(),
        can_follow: false,
        following: Default::default(),
    };
    let mut s = Solver::new(&m, &material, options).unwrap();
    let e = s.solve_to(1.0, 1, |_, _| {}).unwrap_err().to_string();
    println!("{e}");
    assert!(
        e.contains("no convergence")
            && e.contains("they repeat with period 2, as across a jump in the response"),
        "{e}"
    );
    assert!(
        e.contains("every material tangent keeps its stiffness"),
        "{e}"
    );
    assert!(
        e.contains("failed most at element 4 Gauss point 0")
            && e.contains("with 100 % of the points' work")
            && e.contains("(1 of 32 points hold 90 %)"),
        "{e}"
    );
    assert_eq!(s.path_following_retries, 0);
    // A law that can follow its committed branch is retried once that way, and the retry
    // converges to the jump-free equilibrium (the point's ε̄22 where it was without the jump).
    let material = Jump {
        law,
        point,
        e_c: Some(e_c),
        j,
        seen: Default::default(),
        can_follow: true,
        following: Default::default(),
    };
    let mut s = Solver::new(&m, &material, options).unwrap();
    s.solve_to(1.0, 1, |_, _| {}).unwrap();
    assert_eq!(
        (s.path_following_retries, s.path_following_successes),
        (1, 1)
    );
    let rep = s.reports.last().unwrap();
    assert!(rep.path_following && rep.iterations <= 3, "{rep:?}");
    assert!(
        !material
            .following
            .load(std::sync::atomic::Ordering::Relaxed)
    );
    assert!((*material.seen.lock().unwrap() - below).abs() <= 1e-12 * below.abs());
}

/// The micropolar law scaled by its history factor, which fails to evaluate at one point once
/// that point's |ε̄22| exceeds `e_max` — unless its path-following evaluation is on (an RVE
/// whose single solve fails where the solve in substeps succeeds).
struct Fragile {
    law: LinearMicropolar,
    point: usize,
    e_max: std::sync::Mutex<f64>,
    following: std::sync::atomic::AtomicBool,
    seen: std::sync::Mutex<f64>,
}

impl Material for Fragile {
    type State = f64;

    fn formulation(&self) -> Formulation {
        Formulation::Micropolar
    }

    fn initial_state(&self, _gp: &GaussPointId) -> f64 {
        1.0
    }

    fn set_path_following(&self, on: bool) -> bool {
        self.following
            .store(on, std::sync::atomic::Ordering::Relaxed);
        true
    }

    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &f64,
        trial: &mut f64,
    ) -> Result<Response, MaterialError> {
        let mut e = [0.0; macro_fem::material::MAX_STRAIN];
        kin.strain(&mut e);
        if gp.index == self.point {
            *self.seen.lock().unwrap() = e[1];
            let e_max = *self.e_max.lock().unwrap();
            if e[1].abs() > e_max && !self.following.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(MaterialError("cannot equilibrate".into()));
            }
        }
        let mut r = self.law.evaluate(gp, kin, &(), &mut ())?;
        *trial = *committed;
        for v in r.stress[..r.n]
            .iter_mut()
            .chain(&mut r.tangent[..r.n * r.n])
        {
            *v *= committed;
        }
        r.energy_density *= committed;
        Ok(r)
    }
}

/// A re-equilibration cannot cut back: when a point cannot be evaluated there, the attempt is
/// retried once with the path-following evaluation, and converges. The lower half is softened
/// after the load step, so that the point (in it) strains more than it may in one solve.
#[test]
fn a_reequilibration_whose_point_fails_is_retried_along_the_path() {
    let m = column(Top::Displacement(-0.01));
    let point = 3 * 4;
    let material = Fragile {
        law: law(),
        point,
        e_max: std::sync::Mutex::new(f64::INFINITY),
        following: Default::default(),
        seen: Default::default(),
    };
    let mut s = Solver::new(&m, &material, SolverOptions::default()).unwrap();
    s.solve_to(1.0, 1, |_, _| {}).unwrap();
    let loaded = material.seen.lock().unwrap().abs();
    let ngp = m.rule.len();
    for (k, e) in m.elements.iter().enumerate() {
        let yc: f64 = e.nodes.iter().map(|&n| m.nodes[n][1]).sum::<f64>() / e.nodes.len() as f64;
        if yc < 1.0 {
            for q in 0..ngp {
                s.committed[k * ngp + q] = 0.5;
            }
        }
    }
    // The point may strain 1 % more than it did: the softening takes it further.
    *material.e_max.lock().unwrap() = 1.01 * loaded;
    let rep = s.reequilibrate().unwrap();
    assert!(rep.path_following, "{rep:?}");
    assert_eq!(
        (s.path_following_retries, s.path_following_successes),
        (1, 1)
    );
    let after = material.seen.lock().unwrap().abs();
    assert!(after > 1.01 * loaded, "{after} against {loaded}");
    assert!(
        !material
            .following
            .load(std::sync::atomic::Ordering::Relaxed)
    );
    // A load step is cut back instead: no retry, and the failure names the point.
    *material.e_max.lock().unwrap() = 0.5 * loaded;
    let mut s = Solver::new(
        &m,
        &material,
        SolverOptions {
            max_cutbacks: 0,
            ..Default::default()
        },
    )
    .unwrap();
    let e = s.solve_to(1.0, 1, |_, _| {}).unwrap_err().to_string();
    assert!(
        e.contains("cannot equilibrate") && e.contains("Gauss point 0"),
        "{e}"
    );
    assert_eq!(s.path_following_retries, 0);
}
