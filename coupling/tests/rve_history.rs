//! History of an RVE material point: commit/restore is bitwise, an evaluation is a pure
//! function of (committed state, kinematics), and the results do not depend on the number of
//! rayon threads (realizations drawn in parallel, break passes in parallel).

mod rve_common;

use coupling::output::with_threads;
use coupling::rve::material::{BreakingMode, Realizations, RveMaterial, RveState, Weakening};
use macro_fem::material::{GaussPointId, Kinematics, Material};
use rayon::prelude::*;
use rve_common::*;

fn gp(index: usize) -> GaussPointId {
    GaussPointId {
        element: index / 4,
        element_id: index / 4 + 1,
        point: index % 4,
        index,
        x: [0.5 * index as f64, 0.0],
    }
}

/// Loads past first failure for point `k` (a different direction per point).
fn kin(k: usize, s: f64) -> Kinematics {
    let c = (k as f64 * 0.7).cos();
    Kinematics::Micropolar {
        h: [[s, 0.3 * s * c], [0.1 * s, -0.2 * s]],
        phi: 0.05 * s * c,
        kappa: [0.1 * s / 3.0, -0.07 * s * c / 3.0],
    }
}

/// Debug printing of f64 is the shortest round-trip form: equal strings ⇔ equal bits (no NaN
/// can occur: every evaluation checks finiteness).
fn bits<T: std::fmt::Debug + ?Sized>(x: &T) -> String {
    format!("{x:?}")
}

#[test]
fn commit_restore_and_retry_are_bitwise() {
    let spec = beam_spec(7);
    let mat = {
        let mut m = RveMaterial::new(spec, 7, Realizations::Shared, None).unwrap();
        m.breaking = BreakingMode::InSolve;
        m
    };
    let p = gp(0);
    // Drive the point into a damaged state over a few committed steps.
    let mut committed = mat.initial_state(&p);
    for step in 1..=26 {
        let mut trial = committed.clone();
        mat.evaluate(&p, &kin(0, 1e-3 * step as f64), &committed, &mut trial)
            .unwrap();
        committed = trial;
    }
    assert!(committed.out.broken > 0, "the committed state is damaged");
    let saved: RveState = committed.clone();
    // A trial that is rejected (a too large increment breaking many bonds)…
    let mut trial = committed.clone();
    let rejected = mat
        .evaluate(&p, &kin(0, 0.1), &committed, &mut trial)
        .unwrap();
    assert!(trial.out.broken > committed.out.broken);
    // …restored: the committed state is untouched and equal to the saved copy bit for bit.
    assert_eq!(bits(&committed), bits(&saved));
    trial.clone_from(&committed);
    assert_eq!(bits(&trial), bits(&saved));
    // The retry with a small increment gives the same as a point that never tried.
    let g = kin(0, 0.027);
    let mut t1 = trial.clone();
    let r1 = mat.evaluate(&p, &g, &committed, &mut t1).unwrap();
    let fresh = RveMaterial::new(spec, 7, Realizations::Shared, None).unwrap();
    let mut fresh = fresh;
    fresh.breaking = BreakingMode::InSolve;
    let mut t2 = saved.clone();
    let r2 = fresh.evaluate(&p, &g, &saved, &mut t2).unwrap();
    assert_eq!(bits(&r1), bits(&r2));
    assert_eq!(bits(&t1), bits(&t2));
    // Evaluating twice from the same committed state: bitwise identical, whatever came between.
    let mut t3 = rejected_state_like(&t1);
    let r3 = mat.evaluate(&p, &g, &committed, &mut t3).unwrap();
    assert_eq!(bits(&r3), bits(&r1));
    assert_eq!(bits(&t3), bits(&t1));
    assert_ne!(bits(&rejected), bits(&r1));
}

/// A trial buffer holding unrelated data (the evaluation must overwrite all of it).
fn rejected_state_like(s: &RveState) -> RveState {
    let mut t = s.clone();
    for q in &mut t.config.q {
        *q = 1.0;
    }
    t.config.broken.fill(true);
    t.out.energy_density = -1.0;
    t
}

/// Six Gauss points with their own realizations (drawn in parallel), evaluated in parallel
/// past first failure with breaking in the solve, then a staggered break pass (parallel):
/// every state and response is bitwise the same on 1 and 2 threads.
#[test]
fn results_are_bitwise_identical_on_one_and_two_threads() {
    let run = |threads: usize| {
        with_threads(threads, || {
            let spec = beam_spec(5);
            let weak = Weakening {
                center: [1.0, 0.0],
                radius: 0.6,
                factor: 0.8,
            };
            let mut mat = RveMaterial::new(spec, 3, Realizations::PerPoint(6), Some(weak)).unwrap();
            mat.breaking = BreakingMode::InSolve;
            let mut states: Vec<RveState> = (0..6).map(|k| mat.initial_state(&gp(k))).collect();
            let mut log = Vec::new();
            for step in 1..=30 {
                let out: Vec<_> = states
                    .par_iter()
                    .enumerate()
                    .map(|(k, st)| {
                        let mut tr = st.clone();
                        let r = mat
                            .evaluate(&gp(k), &kin(k, 1e-3 * step as f64), st, &mut tr)
                            .unwrap();
                        (r, tr)
                    })
                    .collect();
                for (k, (r, tr)) in out.into_iter().enumerate() {
                    log.push(bits(&r.stress[..6]));
                    states[k] = tr;
                }
            }
            // Staggered breaking at a larger load without breaking in the solve.
            mat.breaking = BreakingMode::Staggered;
            for (k, st) in states.iter_mut().enumerate() {
                let mut tr = st.clone();
                mat.evaluate(&gp(k), &kin(k, 0.04), st, &mut tr).unwrap();
                *st = tr;
            }
            let pass = mat.break_pass(&mut states).unwrap();
            (log, bits(&states), pass.bonds)
        })
    };
    let (l1, s1, b1) = run(1);
    let (l2, s2, b2) = run(2);
    println!(
        "break pass broke {b1} bonds; {} responses compared",
        l1.len()
    );
    assert!(b1 > 0, "the break pass must do something");
    assert_eq!(b1, b2);
    assert_eq!(l1, l2);
    assert_eq!(s1, s2);
}
