//! Implicit (Newton) and explicit (dynamic relaxation) RVE solvers on the same loading path;
//! the hard cases: a granular RVE at low confinement, a stalled Newton solve, an avalanche of
//! bond failures in one evaluation.

mod rve_common;

use coupling::rve::material::{Realizations, RveMaterial};
use coupling::rve::tangent::micropolar_g;
use coupling::rve::{
    Cohesion, Configuration, Realization, RveFailure, RveSpec, SolverKind, SolverSpec, evaluate,
    evaluate_along,
};
use macro_fem::material::{Kinematics, Material};
use micro_dem::statics::{NewtonOptions, RelaxOptions, StaticsError};
use rve_common::*;
use std::sync::atomic::Ordering;

fn relax_spec(spec: &RveSpec, tol: f64) -> RveSpec {
    RveSpec {
        solver: SolverSpec {
            kind: SolverKind::Relax,
            relax: RelaxOptions {
                tol,
                ..spec.solver.relax
            },
            ..spec.solver
        },
        ..*spec
    }
}

/// `|a − b| / |b|` over the given components of Σ.
fn rel(a: &[f64], b: &[f64], idx: &[usize]) -> f64 {
    let n: f64 = idx
        .iter()
        .map(|&k| (a[k] - b[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    let d: f64 = idx.iter().map(|&k| b[k].powi(2)).sum::<f64>().sqrt();
    n / d
}

const T_ROWS: [usize; 4] = [0, 1, 2, 3];
const M_ROWS: [usize; 2] = [5, 6];

/// The same monotonic path (40 steps of a generic micropolar direction, every step from the
/// previous committed state, bonds breaking one event at a time) by Newton and by dynamic
/// relaxation (tol 1e-9 of the mean force, the default). Up to the first failure T and M agree
/// within 1e-6 (the issue asks 1e-4: DR stops at a residual of 1e-9 F̄, so its stress error
/// is ~1e-9 times the condition of the interior stiffness — measured 3e-11..1e-10), and the
/// failure sequences — bond ids in order, over the whole path — are identical. After failures
/// the states stay within 1e-6 as well (measured ≤ 3e-10). The periodic cell (RVE_5, its
/// constraints in both solvers) the same way.
#[test]
fn implicit_and_relaxation_agree_along_a_loading_path() {
    use coupling::rve::Boundary;
    for (size, seed, boundary) in [
        (7, 7, Boundary::Affine),
        (7, 11, Boundary::Affine),
        (5, 7, Boundary::Periodic),
    ] {
        let spec = RveSpec {
            boundary,
            ..beam_spec(size)
        };
        let rs = relax_spec(&spec, 1e-9);
        let real = Realization::build(&spec, seed).unwrap();
        let rule = rule_of(&spec);
        let mut ci = Configuration::virgin(&real);
        let mut ce = ci.clone();
        let dir = [1.0, 0.3, 0.1, -0.2, 0.05, 0.1, -0.07];
        let (mut seq_i, mut seq_e) = (Vec::new(), Vec::new());
        let mut first_failure = None;
        let (mut worst_before, mut worst_after) = (0.0f64, 0.0f64);
        for step in 1..=40 {
            let mut g = [0.0; 10];
            for k in 0..7 {
                g[k] = 1e-3 * step as f64 * dir[k];
            }
            let (ri, ni) = eval(&real, &spec, rule.as_ref(), &g, &ci);
            let (re, ne) = eval(&real, &rs, rule.as_ref(), &g, &ce);
            assert!(
                !re.linear,
                "the explicit solver relaxes, never the linear cache"
            );
            seq_i.extend(ri.events.iter().map(|e| e.bond));
            seq_e.extend(re.events.iter().map(|e| e.bond));
            if first_failure.is_none() && !ri.events.is_empty() {
                first_failure = Some(step);
            }
            let d = rel(&re.sigma, &ri.sigma, &T_ROWS).max(rel(&re.sigma, &ri.sigma, &M_ROWS));
            let dt = {
                let ti = [ri.t[0][0], ri.t[0][1], ri.t[1][0], ri.t[1][1]];
                let te = [re.t[0][0], re.t[0][1], re.t[1][0], re.t[1][1]];
                rel(&te, &ti, &[0, 1, 2, 3])
            };
            let dm = rel(&re.m, &ri.m, &[0, 1]);
            let d = d.max(dt).max(dm);
            if first_failure.is_none() {
                worst_before = worst_before.max(d);
            } else {
                worst_after = worst_after.max(d);
            }
            ci = ni;
            ce = ne;
        }
        let ff = first_failure.expect("the path must reach bond failure");
        println!(
            "RVE_{size} seed {seed} {boundary:?}: first failure at step {ff}, {} failures; T, M relative difference {worst_before:.2e} before, {worst_after:.2e} after",
            seq_i.len()
        );
        assert!(
            ff > 5 && seq_i.len() >= 10,
            "a path with an elastic part and failures"
        );
        assert!(
            worst_before <= 1e-6,
            "before the first failure: {worst_before:e}"
        );
        assert!(worst_after <= 1e-6, "after: {worst_after:e}");
        assert_eq!(seq_i, seq_e, "failure sequences");
    }
}

/// A non-cohesive granular RVE (contacts only, frictionless at rest) at low confinement.
/// * In tension nothing touches: the stiffness vanishes. The answer is the exact one — T = 0,
///   M = 0, a zero tangent — with `regularized` set (the singular interior was solved with the
///   damped step of `statics::newton`), never NaN, from both solvers.
/// * Unloaded (the Voronoi cells touch with zero overlap): T = 0 to round-off.
/// * Under a small isotropic compression (1e-4) the contact network carries load: T11, T22 < 0,
///   a positive C11, both solvers agree within 1e-6.
#[test]
fn granular_rve_at_low_confinement() {
    let spec = RveSpec {
        cohesion: Cohesion::None,
        ..beam_spec(7)
    };
    let real = Realization::build(&spec, 7).unwrap();
    assert!(real.model.bonds().is_empty() && real.linear.is_none());
    let v = Configuration::virgin(&real);
    for sp in [spec, relax_spec(&spec, 1e-9)] {
        for g in [
            micropolar_g([[1e-3, 0.0], [0.0, 1e-3]], 0.0, [0.0; 2]),
            micropolar_g([[1e-3, 4e-4], [0.0, 2e-4]], 1e-4, [1e-4, 0.0]),
        ] {
            let (r, _) = eval(&real, &sp, None, &g, &v);
            assert_eq!(r.contacts, 0);
            assert!(r.regularized, "a floating interior is reported");
            assert!(r.sigma.iter().chain(&r.tangent).all(|x| *x == 0.0));
            assert!(r.t.iter().flatten().chain(&r.m).all(|x| *x == 0.0));
        }
        let (r0, _) = eval(&real, &sp, None, &[0.0; 10], &v);
        assert!(r0.t.iter().flatten().all(|x| x.abs() < 1e-12), "{:?}", r0.t);
    }
    let g = micropolar_g([[-1e-4, 0.0], [0.0, -1e-4]], 0.0, [0.0; 2]);
    let (ri, _) = eval(&real, &spec, None, &g, &v);
    let (re, _) = eval(&real, &relax_spec(&spec, 1e-9), None, &g, &v);
    let d = rel(&re.sigma, &ri.sigma, &T_ROWS);
    println!(
        "granular, compression 1e-4: T = {:?}, {} contacts, Newton {} iterations, DR {} steps, difference {d:.2e}",
        ri.t, ri.contacts, ri.iterations, re.iterations
    );
    assert!(ri.t[0][0] < 0.0 && ri.t[1][1] < 0.0 && ri.tangent[0] > 0.0);
    assert!(ri.sigma.iter().chain(&ri.tangent).all(|x| x.is_finite()));
    assert!(d <= 1e-6, "{d:e}");
}

/// The granular RVE_7 (seed 7) under the compression and shear of the fallback tests, where
/// Newton needs about 11 iterations from the predictor: its spec, realization, virgin state
/// and kinematics.
fn granular_compression() -> (RveSpec, Realization, Configuration, [f64; 10]) {
    let base = RveSpec {
        cohesion: Cohesion::None,
        ..beam_spec(7)
    };
    let real = Realization::build(&base, 7).unwrap();
    let v = Configuration::virgin(&real);
    let g = micropolar_g([[-1e-3, 2e-4], [0.0, -5e-4]], 0.0, [0.0; 2]);
    (base, real, v, g)
}

/// `spec` with Newton capped at `newton` iterations and, if given, the relaxation's options.
fn capped(spec: &RveSpec, newton: usize, relax: Option<RelaxOptions>) -> RveSpec {
    RveSpec {
        solver: SolverSpec {
            newton: NewtonOptions {
                max_iterations: newton,
                ..spec.solver.newton
            },
            relax: relax.unwrap_or(spec.solver.relax),
            ..spec.solver
        },
        ..*spec
    }
}

/// A Newton solve that stalls (here: the granular RVE's contact problem with the iteration
/// budget cut to 3, where it needs ~11) falls back to dynamic relaxation from the predictor:
/// the response says so (`fallback`), the material's `fallbacks` counter and the state's
/// `fallback` history value count it, and the answer equals the converged Newton one within
/// 1e-6. Without the fallback the evaluation fails with Newton's report (iterations, residual).
#[test]
fn stalled_newton_falls_back_to_relaxation() {
    let (base, real, v, g) = granular_compression();
    let stalling = capped(&base, 3, None);
    let (good, _) = eval(&real, &base, None, &g, &v);
    assert!(!good.fallback && good.iterations > 3);
    let (fb, _) = eval(&real, &stalling, None, &g, &v);
    assert!(fb.fallback, "the response reports the fallback");
    let d = rel(&fb.sigma, &good.sigma, &T_ROWS);
    println!(
        "fallback: difference to Newton {d:.2e} ({} DR steps)",
        fb.iterations
    );
    assert!(d <= 1e-6, "{d:e}");
    // Through the material: the counter and the history value.
    let mat = RveMaterial::new(stalling, 7, Realizations::Shared, None).unwrap();
    let gp = first_gauss_point();
    let st0 = mat.initial_state(&gp);
    let mut st1 = st0.clone();
    let kin = Kinematics::Micropolar {
        h: [[-1e-3, 2e-4], [0.0, -5e-4]],
        phi: 0.0,
        kappa: [0.0; 2],
    };
    mat.evaluate(&gp, &kin, &st0, &mut st1).unwrap();
    assert_eq!(mat.counters.fallbacks.load(Ordering::Relaxed), 1);
    let mut hist = Vec::new();
    mat.history_values(&st1, &mut hist);
    let k = mat
        .history_names()
        .iter()
        .position(|n| *n == "fallback")
        .unwrap();
    assert_eq!(hist[k], 1.0);
    // No fallback allowed: a clear failure.
    let strict = RveSpec {
        solver: SolverSpec {
            fallback: false,
            ..stalling.solver
        },
        ..stalling
    };
    let mut to = v.clone();
    let err = evaluate(&real, &strict, None, &g, &v, &mut to).unwrap_err();
    assert!(
        matches!(
            err,
            RveFailure::Statics {
                source: StaticsError::NotConverged { iterations: 3, .. },
                ..
            }
        ),
        "{err}"
    );
    println!("without fallback: {err}");
    // Fallback allowed but the relaxation cannot finish either: both reports.
    let hopeless = capped(
        &base,
        3,
        Some(RelaxOptions {
            max_steps: 10,
            ..base.solver.relax
        }),
    );
    let err = evaluate(&real, &hopeless, None, &g, &v, &mut to).unwrap_err();
    assert!(
        matches!(
            err,
            RveFailure::FallbackFailed {
                newton: StaticsError::NotConverged { iterations: 3, .. },
                relax: StaticsError::NotConverged { iterations: 10, .. },
                polish: Some(StaticsError::NotConverged { iterations: 3, .. }),
            }
        ),
        "{err}"
    );
    println!("fallback failing too: {err}");
}

/// A relaxation cut short (a step budget, or a stall on a plateau) hands its state to Newton,
/// which then finishes from there: the granular RVE of the test above with Newton capped at
/// 3 iterations (it needs ~11 from the predictor) and the relaxation capped at a budget where
/// it has not converged alone (after 100, 200, 400 of the 431 steps it needs, or stalled by
/// a 16-step window at a residual of 1.2e-4). The response is Newton's (at most its 3
/// iterations, not relaxation steps), reports the fallback, and equals the uncapped Newton
/// answer within 1e-10 relative (both solved to the same tolerance, to the same equilibrium;
/// measured ≤ 1.1e-13).
#[test]
fn newton_finishes_a_relaxation_cut_short() {
    let (base, real, v, g) = granular_compression();
    let cut = |(max_steps, stall_steps): (usize, usize)| RelaxOptions {
        max_steps,
        stall_steps,
        ..base.solver.relax
    };
    let (good, _) = eval(&real, &base, None, &g, &v);
    for budget in BUDGETS {
        // The relaxation alone does not get there within the budget …
        let alone = RveSpec {
            solver: SolverSpec {
                kind: SolverKind::Relax,
                relax: cut(budget),
                ..base.solver
            },
            ..base
        };
        let mut to = v.clone();
        let err = evaluate(&real, &alone, None, &g, &v, &mut to).unwrap_err();
        assert!(
            matches!(
                err,
                RveFailure::Statics {
                    source: StaticsError::NotConverged { .. } | StaticsError::Stalled { .. },
                    ..
                }
            ),
            "{err}"
        );
        // … and Newton finishes from where it stopped.
        let (fb, _) = eval(&real, &capped(&base, 3, Some(cut(budget))), None, &g, &v);
        let d = rel(&fb.sigma, &good.sigma, &T_ROWS);
        println!(
            "relaxation cut short by {budget:?} (steps, stall window): {err}; then Newton: {} iterations, difference {d:.2e}",
            fb.iterations
        );
        assert!(fb.fallback && fb.iterations <= 3, "{}", fb.iterations);
        assert!(d <= 1e-10, "{d:e}");
    }
}

/// (step budget, stall window) of the relaxation; it converges in 431 steps uncut.
const BUDGETS: [(usize, usize); 4] = [(100, 16_384), (200, 16_384), (400, 16_384), (2_000_000, 16)];

/// Newton converges quadratically on a geometrically nonlinear RVE (co-rotational beams,
/// strain 1e-2): once the relative residual is below 1e-2, each iterate is at most
/// `10 r_k²` until round-off (a quadratic rate with a modest constant; a wrong tangent gives
/// a linear rate, `r_{k+1}/r_k` ≈ const, and fails this).
#[test]
fn newton_converges_quadratically() {
    use micro_dem::statics::{Workspace, equilibrate};
    let spec = RveSpec {
        kinematics: micro_dem::statics::BondKinematics::Corotational,
        ..beam_spec(7)
    };
    let real = Realization::build(&spec, 7).unwrap();
    let g = micropolar_g([[0.01, 0.003], [0.001, -0.002]], 0.0005, [0.001, -0.0007]);
    let mut q = vec![0.0; real.model.n_dofs()];
    real.affine(&g, &mut q);
    let mut ws = Workspace::new(&real.model, &real.pres, 0);
    let broken = vec![false; real.model.bonds().len()];
    let opts = NewtonOptions {
        tol: 1e-15,
        ..NewtonOptions::default()
    };
    let rep = equilibrate(
        &real.model,
        &mut q,
        &broken,
        &[],
        &real.pres,
        None,
        &opts,
        &mut ws,
    )
    .unwrap();
    println!("Newton residuals: {:?}", rep.residuals);
    let r = &rep.residuals;
    assert!(r.len() >= 3 && r.len() <= 8, "{r:?}");
    let mut checked = 0;
    for k in 0..r.len() - 1 {
        if r[k] < 1e-2 && r[k + 1] > 1e-13 {
            assert!(r[k + 1] <= 10.0 * r[k] * r[k], "iterate {k}: {r:?}");
            checked += 1;
        }
    }
    assert!(checked >= 1, "{r:?}");
}

/// An avalanche: one evaluation of an intact RVE at a tension far past failure (H11 = 0.15,
/// five times the bonds' ε_max). Bonds break one event at a time with re-equilibration: each
/// event had p > 1 in elongation when it was removed, no intact bond is critical at the end,
/// the stress is finite and below the elastic prediction; the explicit solver breaks the same
/// bonds in the same order. With `max_events` below the count the evaluation stops with the
/// avalanche report instead of a partial result.
#[test]
fn avalanche_of_bond_failures_in_one_evaluation() {
    let spec = beam_spec(7);
    let real = Realization::build(&spec, 7).unwrap();
    let rule = rule_of(&spec).unwrap();
    let v = Configuration::virgin(&real);
    let g = micropolar_g([[0.15, 0.02], [0.0, 0.03]], 0.0, [0.0; 2]);
    let (r, cfg) = eval(&real, &spec, Some(&rule), &g, &v);
    let (re, _) = eval(&real, &relax_spec(&spec, 1e-10), Some(&rule), &g, &v);
    let nb = real.model.bonds().len();
    let lin = &real.linear.as_ref().unwrap().c;
    let t11_elastic: f64 = (0..7).map(|j| lin[j] * g[j]).sum();
    println!(
        "avalanche: {} of {nb} bonds broke in one evaluation; T11 = {:.4e} (elastic {t11_elastic:.4e}); DR broke {}",
        r.events.len(),
        r.t[0][0],
        re.events.len()
    );
    assert!(r.events.len() * 4 >= nb, "an avalanche: {}", r.events.len());
    assert!(r.events.iter().all(|e| e.p > 1.0 && e.eps >= 0.0));
    assert_eq!(r.broken_total, r.events.len());
    for b in 0..nb {
        if !cfg.broken[b] {
            assert!(
                !real.model.breaking(b, &cfg.q, &rule).broken,
                "bond {b} left critical"
            );
        }
    }
    assert!(r.sigma.iter().chain(&r.tangent).all(|x| x.is_finite()));
    assert!(
        r.t[0][0] < 0.5 * t11_elastic,
        "{} vs {t11_elastic}",
        r.t[0][0]
    );
    let seq: Vec<usize> = r.events.iter().map(|e| e.bond).collect();
    let seq_e: Vec<usize> = re.events.iter().map(|e| e.bond).collect();
    assert_eq!(seq, seq_e, "implicit and explicit failure sequences");
    let limited = RveSpec {
        solver: SolverSpec {
            newton: NewtonOptions {
                max_events: 5,
                ..spec.solver.newton
            },
            ..spec.solver
        },
        ..spec
    };
    let mut to = v.clone();
    let err = evaluate(&real, &limited, Some(&rule), &g, &v, &mut to).unwrap_err();
    assert!(
        matches!(
            err,
            RveFailure::Statics {
                source: StaticsError::Avalanche { limit: 5 },
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("avalanche"));
}

/// The sparse LDLᵀ of the interior stiffness against the dense LU (the realization without
/// its sparse pattern) along a loading path through bond failures (RVE_7, 30 steps of a
/// tensile-shear direction from the committed state, breaking one event at a time): the same
/// failure sequence, and Σ and the condensed tangent within 1e-9 relative (two exact
/// factorizations of the same matrix differ by round-off times the condition of the interior
/// stiffness, ~1e-12 here; 1e-9 leaves room for the damaged, softer states). And the
/// factorization a workspace keeps: evaluating again after it is forgotten gives bitwise the
/// same response (reuse is bitwise a refactorization).
#[test]
fn sparse_and_dense_factorizations_agree() {
    let spec = beam_spec(7);
    let sparse = Realization::build(&spec, 7).unwrap();
    let mut dense = Realization::build(&spec, 7).unwrap();
    assert!(sparse.pattern.is_some());
    dense.pattern = None;
    let rule = rule_of(&spec);
    let (mut cs, mut cd) = (
        Configuration::virgin(&sparse),
        Configuration::virgin(&dense),
    );
    let mut events = 0;
    for step in 1..=30 {
        let s = 1.5e-3 * step as f64;
        let g = micropolar_g([[s, 0.4 * s], [0.1 * s, 0.2 * s]], 0.0, [0.0, 0.0]);
        let (rs, ns) = eval(&sparse, &spec, rule.as_ref(), &g, &cs);
        let (rd, nd) = eval(&dense, &spec, rule.as_ref(), &g, &cd);
        let bs: Vec<usize> = rs.events.iter().map(|e| e.bond).collect();
        let bd: Vec<usize> = rd.events.iter().map(|e| e.bond).collect();
        assert_eq!(bs, bd, "step {step}: failure sequences");
        events += bs.len();
        let all: Vec<usize> = (0..7).collect();
        assert!(rel(&rs.sigma, &rd.sigma, &all) <= 1e-9, "step {step}: Σ");
        let all49: Vec<usize> = (0..49).collect();
        assert!(
            rel(&rs.tangent, &rd.tangent, &all49) <= 1e-9,
            "step {step}: tangent"
        );
        sparse.forget_factorizations();
        let (again, _) = eval(&sparse, &spec, rule.as_ref(), &g, &cs);
        assert_eq!(again.sigma, rs.sigma, "step {step}: cold Σ bitwise");
        assert_eq!(
            again.tangent, rs.tangent,
            "step {step}: cold tangent bitwise"
        );
        cs = ns;
        cd = nd;
    }
    assert!(events > 0, "the path reaches bond failures");
}

/// A linear elastic RVE (small-displacement beams, intact, no contact) is solved by one
/// Newton step: the residual after it is at round-off, and the solve stops there — two
/// residuals recorded, one iteration.
#[test]
fn linear_rve_converges_in_one_newton_step() {
    let spec = beam_spec(7);
    let mut real = Realization::build(&spec, 7).unwrap();
    real.linear = None;
    let g = micropolar_g([[1e-3, 3e-4], [1e-4, -2e-4]], 5e-5, [3e-5, -2e-5]);
    let v = Configuration::virgin(&real);
    let (r, _) = eval(&real, &spec, None, &g, &v);
    assert!(!r.linear && r.contacts == 0);
    assert_eq!(r.iterations, 1, "one Newton step");
}

/// A damaged RVE_17 with contacts in action (489 free DOFs: faer's sparse LU takes its tangent,
/// `micro_dem::statics::sparse::LuPattern`): its response equals that of the dense LU to
/// round-off, T, M and the condensed tangent, and the explicit solver agrees with it to 1e-4.
#[test]
fn large_damaged_rve_solves_by_the_sparse_lu_like_the_dense_lu_and_relaxation() {
    let spec = RveSpec {
        size: 17,
        ..RveSpec::seed_beam()
    };
    let rule = match spec.cohesion {
        Cohesion::Beam { breaking, .. } => breaking,
        _ => None,
    };
    let mut sparse = Realization::build(&spec, 7).unwrap();
    sparse.linear = None;
    let nf = sparse.pres.free().len();
    assert!(
        nf >= micro_dem::statics::sparse::SPARSE_LU_MIN_DOFS,
        "{nf} free DOFs"
    );
    assert!(sparse.pattern.as_ref().is_some_and(|p| p.lu().is_some()));
    let mut dense = Realization::build(&spec, 7).unwrap();
    dense.linear = None;
    dense.use_dense_lu();
    // Lateral expansion with axial compression breaks the lateral beams; their pairs press.
    let g = |s: f64| micropolar_g([[0.02 * s, 0.0], [0.0, -0.06 * s]], 0.0, [0.0, 0.0]);
    let v = Configuration::virgin(&sparse);
    let mut damaged = v.clone();
    let r0 = evaluate(&sparse, &spec, rule.as_ref(), &g(1.0), &v, &mut damaged).unwrap();
    let broken = damaged.broken.iter().filter(|b| **b).count();
    assert!(
        broken >= 20 && r0.contacts >= 10,
        "{broken} broken, {} contacts",
        r0.contacts
    );
    // One more increment without breaking, from the damaged state, by each path.
    let run = |real: &Realization, spec: &RveSpec| {
        let mut to = damaged.clone();
        evaluate(real, spec, None, &g(1.01), &damaged, &mut to).unwrap()
    };
    let tight = RveSpec {
        solver: SolverSpec {
            newton: NewtonOptions {
                tol: 1e-12,
                ..spec.solver.newton
            },
            ..spec.solver
        },
        ..spec
    };
    let (a, b) = (run(&sparse, &tight), run(&dense, &tight));
    assert!(a.contacts >= 10);
    let all: Vec<usize> = (0..a.sigma.len()).collect();
    let d_sigma = rel(&a.sigma, &b.sigma, &all);
    let tan: Vec<usize> = (0..a.tangent.len()).collect();
    let d_tan = rel(&a.tangent, &b.tangent, &tan);
    eprintln!(
        "RVE_17, {broken} bonds broken, {} contacts: sparse against dense LU Σ {d_sigma:.1e}, tangent {d_tan:.1e}",
        a.contacts
    );
    assert!(d_sigma <= 1e-12 && d_tan <= 1e-12);
    let dr = run(&sparse, &relax_spec(&spec, 1e-9));
    let d_dr = rel(&dr.sigma, &a.sigma, &all);
    eprintln!("dynamic relaxation against the sparse-LU Newton solve: Σ {d_dr:.1e}");
    assert!(d_dr <= 1e-4, "{d_dr:e}");
}

/// A granular RVE_17 (no bonds) pressed together: its contact tangent goes to the sparse LU as
/// well, with the same response as the dense LU to round-off and as dynamic relaxation to 1e-6.
#[test]
fn large_granular_rve_solves_by_the_sparse_lu_like_the_dense_lu_and_relaxation() {
    let spec = RveSpec {
        cohesion: Cohesion::None,
        ..beam_spec(17)
    };
    let sparse = Realization::build(&spec, 7).unwrap();
    assert!(sparse.model.bonds().is_empty());
    assert!(sparse.pattern.as_ref().is_some_and(|p| p.lu().is_some()));
    let mut dense = Realization::build(&spec, 7).unwrap();
    dense.use_dense_lu();
    let g = micropolar_g([[-1e-4, 2e-5], [0.0, -1.5e-4]], 0.0, [0.0; 2]);
    let v = Configuration::virgin(&sparse);
    let (a, _) = eval(&sparse, &spec, None, &g, &v);
    let (b, _) = eval(&dense, &spec, None, &g, &v);
    let (c, _) = eval(&sparse, &relax_spec(&spec, 1e-9), None, &g, &v);
    assert!(a.contacts >= 100, "{} contacts", a.contacts);
    assert!(!a.regularized && !a.fallback);
    let all: Vec<usize> = (0..a.sigma.len()).collect();
    let tan: Vec<usize> = (0..a.tangent.len()).collect();
    let (d_sigma, d_tan) = (
        rel(&a.sigma, &b.sigma, &all),
        rel(&a.tangent, &b.tangent, &tan),
    );
    let d_dr = rel(&c.sigma, &a.sigma, &T_ROWS);
    eprintln!(
        "granular RVE_17, {} contacts, Newton {} iterations: sparse against dense LU Σ {d_sigma:.1e}, tangent {d_tan:.1e}; dynamic relaxation {d_dr:.1e}",
        a.contacts, a.iterations
    );
    assert!(d_sigma <= 1e-10 && d_tan <= 1e-10);
    assert!(d_dr <= 1e-6, "{d_dr:e}");
}

/// Where the equilibrium is unique the path-following evaluation (`evaluate_along`, the macro
/// solver's retry after a period-two cycle) gives the single solve's answer: the bonded RVE_7
/// in its elastic range (linear, so to round-off) and the granular RVE_7 under compression,
/// its contacts closing on the way (frictionless and elastic, so path-independent: to the
/// solver tolerance). From a loaded state it follows on from that state's own strain.
#[test]
fn path_following_gives_the_single_solve_where_the_equilibrium_is_unique() {
    let spec = beam_spec(7);
    let real = Realization::build(&spec, 3).unwrap();
    let rule = rule_of(&spec);
    let v = Configuration::virgin(&real);
    let g = micropolar_g([[-4e-5, 1e-5], [5e-6, -8e-5]], 0.0, [2e-3, -1e-3]);
    let (one, _) = eval(&real, &spec, rule.as_ref(), &g, &v);
    assert!(one.events.is_empty() && one.broken_total == 0);
    let mut to = v.clone();
    let along = evaluate_along(&real, &spec, rule.as_ref(), &g, &v, &mut to, 4).unwrap();
    let d = rel_l2(&along.sigma, &one.sigma);
    println!("bonded, elastic: |Σ_along − Σ| / |Σ| = {d:.1e}");
    assert!(d < 1e-12, "{d:e}");
    assert_eq!(to.g[..7], g[..7]);

    let (base, real, v, g) = granular_compression();
    let (one, _) = eval(&real, &base, None, &g, &v);
    let mut to = v.clone();
    let along = evaluate_along(&real, &base, None, &g, &v, &mut to, 4).unwrap();
    let d = rel_l2(&along.sigma, &one.sigma);
    println!(
        "granular, {} contacts: |Σ_along − Σ| / |Σ| = {d:.1e}",
        along.contacts
    );
    assert!(along.contacts > 0 && along.contacts == one.contacts);
    assert!(d < 1e-8, "{d:e}");
    // On from the loaded state: the same answer as from the virgin one.
    let g2: Vec<f64> = g.iter().map(|x| 1.5 * x).collect();
    let mut g2a = [0.0; 10];
    g2a.copy_from_slice(&g2);
    let (from_v, _) = eval(&real, &base, None, &g2a, &v);
    let mut to2 = to.clone();
    let on = evaluate_along(&real, &base, None, &g2a, &to, &mut to2, 4).unwrap();
    let d = rel_l2(&on.sigma, &from_v.sigma);
    println!("granular, on from the loaded state: {d:.1e}");
    assert!(d < 1e-8, "{d:e}");
}
