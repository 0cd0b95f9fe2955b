//! The FE² driver (coupling::fe2) on small versions of the default scene: the elastic regime
//! against the closed-form law with the RVE's condensed moduli, the Newton rate, determinism on
//! 1 and 2 threads, bitwise restore of a rejected step, and a cut-back that recovers.

use coupling::fe2::{self, Setup, StepBreaks};
use coupling::output::with_threads;
use coupling::rve::RveMaterial;
use coupling::scene::fe2::Fe2Scene;
use coupling::scene::{self, Override, SceneSource};
use macro_fem::Solver;
use macro_fem::material::{
    Formulation, GaussPointId, Kinematics, MAX_STRAIN, Material, MaterialError, Response,
};

/// The embedded default scene (the file `fedem run` embeds).
const DEFAULT_SCENE: &str = include_str!("../scenes/default.toml");

/// The default scene with `--set` overrides, set up in a pool of `threads`.
fn setup(threads: usize, sets: &[&str]) -> Setup {
    let ov = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let src = SceneSource::embedded(DEFAULT_SCENE, ov);
    let loaded = scene::load::<Fe2Scene>(&src, "fe2").unwrap();
    with_threads(threads, || fe2::setup(&loaded.scene, "default").unwrap())
}

/// A small specimen: 4 × 8 elements (128 Gauss points), the default RVE.
const SMALL: &[&str] = &["mesh.nx=4", "mesh.ny=8", "output.vtk=false"];

/// A small second-gradient specimen: 2 × 4 Q9F5L1 elements (72 Gauss points), gradient RVEs.
const GRADIENT_SMALL: &[&str] = &[
    "mesh.element=Q9F5L1",
    "rve.order=gradient",
    "mesh.nx=2",
    "mesh.ny=4",
    "output.vtk=false",
];

/// A general (anisotropic) linear law stress = C · e with an n × n C (row-major): micropolar
/// (n = 6, e = (ε̄, κ)) or second gradient (n = 10, e = (H, G) in macro_fem's stored order).
struct Anisotropic {
    formulation: Formulation,
    c: Vec<f64>,
}

impl Material for Anisotropic {
    type State = ();
    fn formulation(&self) -> Formulation {
        self.formulation
    }
    fn initial_state(&self, _gp: &GaussPointId) {}
    fn evaluate(
        &self,
        _gp: &GaussPointId,
        kin: &Kinematics,
        _c: &(),
        _t: &mut (),
    ) -> Result<Response, MaterialError> {
        let mut e = [0.0; MAX_STRAIN];
        let n = kin.strain(&mut e);
        assert_eq!(n * n, self.c.len(), "kinematics of the law's formulation");
        let mut r = Response::zero(n);
        r.tangent[..n * n].copy_from_slice(&self.c);
        for i in 0..n {
            r.stress[i] = (0..n).map(|j| self.c[n * i + j] * e[j]).sum();
        }
        Ok(r)
    }
    fn symmetric_tangent(&self) -> bool {
        false
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// The condensed moduli of the intact RVE (6×6 micropolar, 10×10 second gradient), from the
/// material itself at zero kinematics.
fn condensed_moduli(m: &RveMaterial) -> Anisotropic {
    let gp = GaussPointId {
        element: 0,
        element_id: 0,
        point: 0,
        index: 0,
        x: [1.0, 1.0],
    };
    let st = m.initial_state(&gp);
    let mut tr = st.clone();
    let formulation = m.formulation();
    let kin = match formulation {
        Formulation::Gradient => Kinematics::Gradient {
            h: [[0.0; 2]; 2],
            g: [[[0.0; 2]; 2]; 2],
        },
        _ => Kinematics::Micropolar {
            h: [[0.0; 2]; 2],
            phi: 0.0,
            kappa: [0.0; 2],
        },
    };
    let r = m.evaluate(&gp, &kin, &st, &mut tr).unwrap();
    Anisotropic {
        formulation,
        c: r.tangent[..r.n * r.n].to_vec(),
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// FE² with the set-up's RVEs against the macro solution with the linear law `lin`, both to
/// λ = `lam` in 2 steps below the first bond failure (asserted through the critical scale):
/// (max |Δu| / max |u|, relative reaction difference, the law's reaction).
fn fe2_against_law(su: &Setup, lin: &Anisotropic, lam: f64) -> (f64, f64, f64) {
    let (u_fe2, r_fe2) = with_threads(2, || {
        let mut s = Solver::new(&su.model, &su.material, su.options).unwrap();
        s.solve_to(lam, 2, |_, _| {}).unwrap();
        let scale = fe2::critical_scale(&su.material, &s.committed);
        assert!(
            scale > 1.0,
            "a bond is critical at λ = {lam}: scale {scale}"
        );
        assert_eq!(fe2::broken_bonds(&s.committed), 0);
        (s.u.clone(), su.problem.force(&s))
    });
    let mut s = Solver::new(&su.model, lin, su.options).unwrap();
    s.solve_to(lam, 2, |_, _| {}).unwrap();
    let du: Vec<f64> = u_fe2.iter().zip(&s.u).map(|(a, b)| a - b).collect();
    let r_lin = su.problem.force(&s);
    (
        max_abs(&du) / max_abs(&s.u),
        (r_fe2 - r_lin).abs() / r_lin.abs(),
        r_lin,
    )
}

/// Elastic regime (issue 7): the FE² solution with bonded RVEs at every Gauss point equals the
/// macro solution with the RVE's condensed linear moduli as a closed-form law, to 1e-8 relative
/// (both are exact linear solves of the same discrete problem; the bound leaves room for the
/// round-off of two different factorizations). The load stays below the first bond failure
/// (asserted through the critical scale).
#[test]
fn elastic_fe2_equals_the_condensed_linear_law() {
    let su = setup(2, SMALL);
    let lam = 0.03;
    let lin = condensed_moduli(&su.material);
    let c = &lin.c;
    // The moduli are anisotropic in general: report the deviation from the isotropic pattern.
    eprintln!(
        "condensed C: C11 {:.4e} C22 {:.4e} C12 {:.4e} C33 {:.4e} C34 {:.4e} C55 {:.4e} C66 {:.4e}",
        c[0], c[7], c[1], c[14], c[15], c[28], c[35]
    );
    let (err, err_r, r_lin) = fe2_against_law(&su, &lin, lam);
    eprintln!("elastic FE² vs condensed law: max |Δu|/max |u| = {err:.3e}, reaction {err_r:.3e}");
    assert!(err <= 1e-8, "displacements differ by {err:.3e}");
    assert!(err_r <= 1e-8, "reactions differ by {err_r:.3e}");
    // And the law is not trivially isotropic-diagonal: the check compares a full 6×6.
    assert!(r_lin > 0.0);
}

/// The same with every RVE solved (the linear cache dropped): the FE² macro solve then calls
/// the implicit RVE solver (Newton on the interior DOFs, the condensed tangent from its
/// factorization) at every Gauss point, so the comparison with the cached moduli as a law checks
/// the RVE solve and its condensation, not only the coupling's plumbing. Bound 1e-8 as above:
/// the RVE Newton solves converge to round-off in the elastic regime.
#[test]
fn elastic_fe2_with_solved_rves_equals_the_condensed_linear_law() {
    let mut su = setup(2, SMALL);
    let lam = 0.03;
    let lin = condensed_moduli(&su.material);
    assert!(su.material.drop_linear_cache());
    let before = su
        .material
        .counters
        .linear
        .load(std::sync::atomic::Ordering::Relaxed);
    let (err, err_r, _) = fe2_against_law(&su, &lin, lam);
    let c = &su.material.counters;
    let cached = c.linear.load(std::sync::atomic::Ordering::Relaxed) - before;
    let solved = c.evaluations.load(std::sync::atomic::Ordering::Relaxed);
    eprintln!(
        "elastic FE² with solved RVEs vs condensed law: max |Δu|/max |u| = {err:.3e}, reaction \
         {err_r:.3e} ({solved} evaluations, {cached} from a cache)"
    );
    assert_eq!(cached, 0, "no evaluation may take the linear cache");
    assert!(solved > 0);
    assert!(err <= 1e-8, "displacements differ by {err:.3e}");
    assert!(err_r <= 1e-8, "reactions differ by {err_r:.3e}");
}

/// The same for the second-gradient coupling: a mixed gradient macro mesh (Q9F5L1: u, the
/// relaxed gradient ψ and the multiplier ρ) with gradient-order RVEs (boundary particles at
/// u = H·X + ½ G:(X ⊗ X)) equals the macro solution with the RVE's condensed 10×10 moduli as a
/// closed-form law, to 1e-8 relative. The law couples T and Q (the RVE is not centrally
/// symmetric), which the comparison includes.
#[test]
fn elastic_gradient_fe2_equals_the_condensed_linear_law() {
    let su = setup(2, GRADIENT_SMALL);
    assert_eq!(su.model.formulation, Formulation::Gradient);
    let lam = 0.03;
    let lin = condensed_moduli(&su.material);
    assert_eq!(lin.c.len(), 100);
    let c = &lin.c;
    let (tq, tt) = (
        (0..4)
            .flat_map(|i| (4..10).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(c[10 * i + j].abs())),
        (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(c[10 * i + j].abs())),
    );
    eprintln!("condensed 10×10: max |∂T/∂H| {tt:.4e}, max |∂T/∂G| {tq:.4e}");
    let (err, err_r, r_lin) = fe2_against_law(&su, &lin, lam);
    eprintln!(
        "elastic gradient FE² vs condensed law: max |Δu|/max |u| = {err:.3e}, reaction {err_r:.3e}"
    );
    assert!(err <= 1e-8, "displacements differ by {err:.3e}");
    assert!(err_r <= 1e-8, "reactions differ by {err_r:.3e}");
    assert!(r_lin > 0.0);
}

/// Runs the event path for at most `steps` steps, returning the curve and the solver state.
fn events_run(
    su: &Setup,
    steps: usize,
) -> (Vec<(f64, f64)>, Vec<coupling::rve::RveState>, Vec<f64>) {
    let mut curve = Vec::new();
    let (s, _) = su
        .drive_steps(steps, |s, _, _: &StepBreaks| {
            curve.push((s.lambda, su.problem.force(s)))
        })
        .unwrap();
    (curve, s.committed.clone(), s.u.clone())
}

/// Same scene on 1 and 2 threads: bitwise the same curve, DOFs and RVE histories, through the
/// damaged regime (bonds broken).
#[test]
fn one_and_two_threads_give_bitwise_the_same_run() {
    bitwise_on_one_and_two_threads(SMALL);
}

/// The same with periodic RVE_5 cells (their constrained solves and the images).
#[test]
fn one_and_two_threads_give_bitwise_the_same_run_with_periodic_rves() {
    let mut sets = SMALL.to_vec();
    sets.extend(["rve.boundary=periodic", "rve.size=5"]);
    bitwise_on_one_and_two_threads(&sets);
}

/// The same with RVE_15 cells on a 2 × 4 mesh, whose damaged tangents go to the sparse LU
/// (372 free DOFs: `micro_dem::statics::sparse::LuPattern`).
#[test]
fn one_and_two_threads_give_bitwise_the_same_run_with_large_rves() {
    let sets = ["mesh.nx=2", "mesh.ny=4", "output.vtk=false", "rve.size=15"];
    let su = setup(1, &sets);
    let real = su.material.realization(0);
    assert!(
        real.pattern.as_ref().is_some_and(|p| p.lu().is_some()),
        "{} free DOFs",
        real.pres.free().len()
    );
    bitwise_on_one_and_two_threads(&sets);
}

/// The same with periodic RVE_11 cells (121 members, 510 saddle-point rows), whose systems go
/// to the sparse LU with the ties eliminated (`micro_dem::statics::tied`).
#[test]
fn one_and_two_threads_give_bitwise_the_same_run_with_large_periodic_rves() {
    let sets = [
        "mesh.nx=2",
        "mesh.ny=4",
        "output.vtk=false",
        "rve.size=11",
        "rve.boundary=periodic",
    ];
    let su = setup(1, &sets);
    assert!(
        su.material.realization(0).tied.is_some(),
        "the cells take the tied sparse LU"
    );
    bitwise_on_one_and_two_threads(&sets);
}

fn bitwise_on_one_and_two_threads(sets: &[&str]) {
    let a = setup(1, sets);
    let b = setup(2, sets);
    let ra = with_threads(1, || events_run(&a, 14));
    let rb = with_threads(2, || events_run(&b, 14));
    let broken = fe2::broken_bonds(&ra.1);
    eprintln!("{} steps, {} bonds broken", ra.0.len(), broken);
    assert!(broken > 0, "the comparison must reach the damaged regime");
    assert_eq!(ra.0.len(), rb.0.len());
    for (x, y) in ra.0.iter().zip(&rb.0) {
        assert_eq!(x.0.to_bits(), y.0.to_bits());
        assert_eq!(x.1.to_bits(), y.1.to_bits());
    }
    assert!(
        ra.2.iter()
            .zip(&rb.2)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    assert!(ra.1 == rb.1, "RVE histories differ");
}

/// Drives the event path to the first state with broken bonds (then re-equilibrated), and
/// returns the solver there.
fn to_damaged<'a>(su: &'a Setup, steps: usize) -> Solver<'a, RveMaterial> {
    let (mut s, _) = su.drive_steps(steps, |_, _, _| {}).unwrap();
    // Break what the last step made critical and re-equilibrate (as the next event would).
    su.material.break_pass(&mut s.committed).unwrap();
    s.reequilibrate().unwrap();
    assert!(fe2::broken_bonds(&s.committed) > 0);
    s.options = su.options;
    s
}

/// A rejected step (Newton capped at 0 iterations, no cut-back, so the damaged step cannot
/// converge) leaves λ, u and every RVE history bitwise as they were; retrying it with the
/// normal options ends bitwise where a run that never tried ends.
#[test]
fn a_rejected_and_retried_step_equals_never_having_tried() {
    let su = setup(2, SMALL);
    with_threads(2, || {
        let mut tried = to_damaged(&su, 8);
        let mut fresh = to_damaged(&su, 8);
        let lam0 = tried.lambda;
        let target = lam0 * 1.05;
        let before = (
            tried.committed.clone(),
            tried.u.clone(),
            tried.f_int.clone(),
        );
        tried.options.max_iterations = 0;
        tried.options.max_cutbacks = 0;
        let err = tried.solve_to(target, 1, |_, _| {});
        assert!(err.is_err(), "the capped step must be rejected");
        assert_eq!(tried.lambda.to_bits(), lam0.to_bits());
        assert!(tried.committed == before.0, "RVE histories changed");
        assert!(
            tried
                .u
                .iter()
                .zip(&before.1)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert!(
            tried
                .f_int
                .iter()
                .zip(&before.2)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        tried.options = su.options;
        tried.solve_to(target, 1, |_, _| {}).unwrap();
        fresh.solve_to(target, 1, |_, _| {}).unwrap();
        assert!(tried.committed == fresh.committed, "retried ≠ never tried");
        assert!(
            tried
                .u
                .iter()
                .zip(&fresh.u)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    });
}

/// The first damaged step: from the state of 10 event steps plus one break pass
/// ([`to_damaged`]), a 60 % load increment solved to a relative residual of 1e-13; its
/// residual sequence and the bonds broken.
fn first_damaged_step(su: &Setup) -> (Vec<f64>, usize) {
    let mut s = to_damaged(su, 10);
    let target = s.lambda * 1.6;
    s.options.tol_residual = 1e-12;
    let mut res = Vec::new();
    s.solve_to(target, 1, |_, r| res = r.residuals.clone())
        .unwrap();
    (res, fe2::broken_bonds(&s.committed))
}

/// Newton's rate. In the elastic regime the small-displacement-beam RVE is exactly linear and
/// the tangent predictor solves each step exactly (0 iterations, asserted). The first damaged
/// step (after the first bond failures, a macro increment of 60 %) from the damaged state:
/// * without contacts (E_p = 0) the damaged RVE is linear again and the condensed tangent
///   exact, so the tangent predictor alone lands at round-off (≤ 1e-12 relative, asserted);
/// * with the scene's contacts the freed particles touch: the step starts out of balance and
///   converges quadratically, `r_{k+1} ≤ 0.1 r_k²` while above the floor (measured 2.4e-5 →
///   1.1e-12 = 1.9e-3 r₀² → 1.6e-15). Before 2026-12-15 the rate was linear, ≈ 1e-4 … 1e-3
///   per iteration (2.4e-5 → 1.1e-9 → 1.0e-12): the RVEs saw φ̄ apart from H, and the 6 × 6
///   tangent missed the contacts' dependence on it (`RveMaterial::micropolar_input`).
#[test]
fn newton_rate_elastic_and_first_damaged_step() {
    let su = setup(2, SMALL);
    with_threads(2, || {
        let mut s = Solver::new(&su.model, &su.material, su.options).unwrap();
        let mut its = Vec::new();
        s.solve_to(0.03, 3, |_, r| its.push(r.iterations)).unwrap();
        assert!(its.iter().all(|&i| i == 0), "elastic steps: {its:?}");
    });
    for (contacts, floor) in [(false, 1e-12), (true, 1e-11)] {
        let mut sets: Vec<&str> = SMALL.to_vec();
        sets.push("rve.newton.tol=1e-14");
        if !contacts {
            sets.push("rve.contact.E_p=0.0");
        }
        let su = setup(2, &sets);
        with_threads(2, || {
            let (res, _) = first_damaged_step(&su);
            eprintln!("contacts {contacts}: damaged step residuals {res:?}");
            if contacts {
                assert!(res[0] > 1e-8, "the step must start out of balance: {res:?}");
                assert!(res.len() >= 2, "{res:?}");
                for w in res.windows(2).take_while(|w| w[0] > floor) {
                    assert!(
                        w[1] <= (0.1 * w[0] * w[0]).max(floor),
                        "not quadratic: {res:?}"
                    );
                }
            } else {
                // The tangent predictor with the damaged RVEs' condensed tangent is the exact
                // solution of the (again linear) problem: an inexact tangent would leave a
                // residual of the order of its error times the increment.
                assert!(res[0] <= floor, "{res:?}");
            }
        });
    }
}

/// Newton's rate where the elastic regime is nonlinear: co-rotational beams make the intact
/// RVE geometrically nonlinear, so the macro step to λ = 0.03 (below the first bond failure)
/// needs iterations, and with the exact condensed tangent they converge quadratically:
/// `r₁ ≤ 0.1 r₀²` (measured r₀ = 6.6e-5, r₁ = 8.2e-12 = 1.9e-3 r₀², then the round-off floor
/// 2e-13 of the RVE solves). Before the RVEs were evaluated at the macro strain alone
/// (`RveMaterial::micropolar_input`), the 6 × 6 tangent missed the rigid-rotation terms of
/// the co-rotational response and Newton was linear, 8.3e-5 → 1.5e-7 → 4.0e-10 → 1.1e-12
/// (r₁ = 22 r₀²).
#[test]
fn newton_is_quadratic_with_corotational_rves() {
    let su = setup(
        2,
        &[
            "mesh.nx=4",
            "mesh.ny=8",
            "output.vtk=false",
            "rve.kinematics=corotational",
            "rve.newton.tol=1e-14",
        ],
    );
    with_threads(2, || {
        let mut s = Solver::new(&su.model, &su.material, su.options).unwrap();
        s.options.tol_residual = 1e-12;
        let mut res = Vec::new();
        s.solve_to(0.03, 1, |_, r| res = r.residuals.clone())
            .unwrap();
        eprintln!("co-rotational elastic step residuals {res:?}");
        assert_eq!(fe2::broken_bonds(&s.committed), 0);
        assert!(
            res.len() >= 2 && res[0] > 1e-6,
            "the step must need iterations: {res:?}"
        );
        assert!(res[1] <= 0.1 * res[0] * res[0], "not quadratic: {res:?}");
        assert!(res.len() <= 3, "{res:?}");
    });
}

/// The same for the second-gradient coupling: gradient RVEs on a Q9F5L1 mesh, no contacts,
/// the first damaged step (a 60 % increment from the damaged state). The damaged RVEs are
/// linear again, but in two of them (Gauss points 24 and 36) broken bonds leave a particle free
/// to rotate — the gradient order prescribes no boundary rotations — and the RVE solver
/// regularizes that mechanism, so the condensed tangent is exact only to that regularization:
/// the tangent predictor leaves 2.3e-9 (asserted ≤ 1e-7) and one Newton iteration reaches
/// round-off (2.4e-15, asserted ≤ 1e-12). A wrong Q scaling or a tangent in the wrong
/// variables would leave a residual of the order of its error times the increment (≈ 1e-3).
#[test]
fn gradient_damaged_step_is_solved_by_the_predictor_without_contacts() {
    let mut sets = GRADIENT_SMALL.to_vec();
    sets.extend(["rve.newton.tol=1e-14", "rve.contact.E_p=0.0"]);
    let su = setup(2, &sets);
    with_threads(2, || {
        let (res, broken) = first_damaged_step(&su);
        eprintln!("gradient, no contacts: {broken} bonds broken, damaged step residuals {res:?}");
        assert!(res[0] <= 1e-7, "{res:?}");
        assert!(res.len() <= 2 && res[res.len() - 1] <= 1e-12, "{res:?}");
    });
}

/// A macro increment too large for the RVE: with the RVE Newton capped at 2 iterations and no
/// dynamic-relaxation fallback, the RVEs whose freed particles come into contact cannot follow
/// a 200 % increment from the damaged state in one go; the step is cut back (reported) and
/// recovers. Bonds do not break inside the evaluations (staggered mode) and the contacts are
/// frictionless, so the end state is path-independent: it equals the state reached in 8 small
/// steps to 1e-8 relative in u and in the reaction (both converged to 1e-11 relative residual;
/// the bound allows the conditioning of the damaged system).
#[test]
fn a_too_large_increment_is_cut_back_and_recovers_the_small_step_state() {
    let mut sets: Vec<&str> = SMALL.to_vec();
    sets.push("solver.tol_residual=1e-11");
    let su = setup(2, &sets);
    sets.extend(["rve.newton.max_iterations=2", "rve.fallback=false"]);
    let capped = setup(2, &sets);
    with_threads(2, || {
        // The damaged state, reached with the normal RVE solver, handed to solvers that use
        // the capped one (the same realization: same seed and geometry).
        let damaged = to_damaged(&su, 10);
        let start = |s: &mut Solver<'_, RveMaterial>| {
            s.committed.clone_from(&damaged.committed);
            s.u.clone_from(&damaged.u);
            s.f_int.clone_from(&damaged.f_int);
            s.lambda = damaged.lambda;
        };
        let mut big = Solver::new(&capped.model, &capped.material, capped.options).unwrap();
        let mut small = Solver::new(&su.model, &su.material, su.options).unwrap();
        start(&mut big);
        start(&mut small);
        let target = damaged.lambda * 3.0;
        let mut cut = Vec::new();
        big.solve_to(target, 1, |_, r| cut.push(r.cutbacks))
            .unwrap();
        small.solve_to(target, 8, |_, _| {}).unwrap();
        eprintln!("large increment: cut-backs per step {cut:?}");
        assert!(cut[0] > 0, "the large increment was not cut back: {cut:?}");
        assert!(cut.len() > 1);
        assert_eq!(big.lambda.to_bits(), small.lambda.to_bits());
        let du: Vec<f64> = big.u.iter().zip(&small.u).map(|(a, b)| a - b).collect();
        let err = max_abs(&du) / max_abs(&small.u);
        let (fb, fs) = (su.problem.force(&big), su.problem.force(&small));
        let err_f = (fb - fs).abs() / fs.abs();
        eprintln!("cut-back vs small steps: u {err:.3e}, reaction {err_f:.3e}");
        assert!(
            err <= 1e-8 && err_f <= 1e-8,
            "u {err:.3e}, reaction {err_f:.3e}"
        );
    });
}

/// The progress hook (`fe2::drive_observed`, `Solver::on_iteration`) sees every macro Newton
/// residual as it is computed: for each converged step, the step's residual sequence is the
/// tail of the residuals the hook saw for that step (earlier, cut-back attempts come before it).
#[test]
fn the_iteration_hook_sees_every_residual() {
    let su = setup(1, SMALL);
    let seen = std::sync::Mutex::new(Vec::<macro_fem::Iteration>::new());
    let hook = |it: macro_fem::Iteration| seen.lock().unwrap().push(it);
    let mut opts = su.options;
    opts.max_steps = 14;
    let (s, _) = with_threads(1, || {
        fe2::drive_observed(
            &su.problem,
            &su.model,
            &su.material,
            opts,
            su.path,
            |_, _, _| {},
            Some(&hook),
        )
    })
    .unwrap();
    let reports = s.reports.clone();
    drop(s);
    let seen = seen.into_inner().unwrap();
    assert!(!reports.is_empty());
    for rep in &reports {
        let mine: Vec<f64> = seen
            .iter()
            .filter(|i| i.step == rep.step)
            .map(|i| i.residual)
            .collect();
        assert!(
            mine.ends_with(&rep.residuals),
            "step {}: hook {mine:?}, report {:?}",
            rep.step,
            rep.residuals
        );
        let last = seen.iter().rfind(|i| i.step == rep.step).unwrap();
        assert_eq!(last.load_factor, rep.load_factor);
        assert_eq!(last.iteration + 1, rep.residuals.len());
    }
}

/// The same with periodic RVEs (`rve.boundary = "periodic"`), every RVE solved: the constraints
/// of the periodic cell and its stress from the images' forces drive the macro solve exactly as
/// their condensed moduli do as a law.
#[test]
fn elastic_fe2_with_periodic_rves_equals_the_condensed_linear_law() {
    let mut sets = SMALL.to_vec();
    sets.push("rve.boundary=periodic");
    let mut su = setup(2, &sets);
    let lam = 0.03;
    let lin = condensed_moduli(&su.material);
    assert!(su.material.drop_linear_cache());
    let (err, err_r, _) = fe2_against_law(&su, &lin, lam);
    eprintln!(
        "elastic FE² with periodic RVEs vs condensed law: max |Δu|/max |u| = {err:.3e}, reaction {err_r:.3e}"
    );
    assert!(err <= 1e-8, "displacements differ by {err:.3e}");
    assert!(err_r <= 1e-8, "reactions differ by {err_r:.3e}");
}
