//! One RVE response, implicit (Newton) against explicit (dynamic relaxation), at equal stress
//! accuracy, in the bonded elastic regime; and the linear-cache path (the interior
//! factorization of the intact RVE reused: `q = L g`, `Σ = C g`).
//!
//! The RVE: `RveSpec::seed_beam()` (the default scene's RVE_7: 35 particles, 83 beams, 19 on
//! the boundary; small-displacement beams, contacts on, the seed's breaking rule) and RVE_11,
//! loaded from the unloaded state in one increment by a generic micropolar strain of 1e-3
//! (every coordinate non-zero, far below failure). Both solvers start from the affine guess
//! (`rve::evaluate`'s predictor).
//!
//! Accuracy: `max(|T − T_ref| / |T_ref|, |M − M_ref| / |M_ref|)` against a tightly converged
//! implicit reference (Newton tolerance 1e-14 of the mean force). Each solver runs at the
//! loosest tolerance of 1e-3, 1e-4, …, 1e-14 (of the mean force) whose error is at most
//! [`ACCURACY`] (the set-up prints the sweep): equal accuracy, and no solver does more work
//! than that accuracy needs. Dynamic relaxation keeps its own best settings (adaptive critical
//! damping of the lowest mode, kinetic damping, unit step with Gershgorin masses).
//!
//! Measured per RVE size: `solve` (equilibrium only, the breaking check included) and
//! `response` (`rve::evaluate`: equilibrium, stresses by (8.22)/(8.25), condensed tangent)
//! for both solvers. The implicit response comes three ways: `implicit` (the pooled workspace
//! keeps the sparse LDLᵀ of the intact RVE between evaluations: the topology's factorization
//! reused), `implicit_cold` (factorized afresh in every evaluation) and `implicit_dense`
//! (the dense LU of before, afresh each time). Stages at the converged state:
//! `stage/residual` (one force assembly; Newton needs two, DR one per step),
//! `stage/tangent_factor_condense` (element tangents, sparse LDLᵀ, 7 right-hand sides and the
//! projection), `stage/condense_warm` (the same reusing the held factorization, as after a
//! Newton solve) and `stage/dense_factor_condense` (with the dense LU). After the run the
//! medians and the ratios are read back from criterion's estimates and printed.
//!
//! `cargo bench -p coupling --bench rve`

use coupling::rve::tangent::{condensation_in, micropolar_g};
use coupling::rve::{
    Configuration, Realization, RveResponse, RveSpec, SolverKind, SolverSpec, equilibrate_breaking,
    evaluate,
};
mod common;

use common::median;
use criterion::{Criterion, criterion_group};
use micro_dem::statics::{Breaking, NewtonOptions, RelaxOptions, internal_forces};
use std::hint::black_box;
use std::time::Duration;

/// The stress accuracy both solvers are held to (relative to the tight reference).
const ACCURACY: f64 = 1e-6;

fn load() -> [f64; 10] {
    let s = 1e-3;
    micropolar_g(
        [[s, 0.3 * s], [0.1 * s, -0.2 * s]],
        0.05 * s,
        [0.1 * s / 3.0, -0.07 * s / 3.0],
    )
}

fn with_solver(spec: &RveSpec, kind: SolverKind, newton_tol: f64, relax_tol: f64) -> RveSpec {
    RveSpec {
        solver: SolverSpec {
            kind,
            newton: NewtonOptions {
                tol: newton_tol,
                ..spec.solver.newton
            },
            relax: RelaxOptions {
                tol: relax_tol,
                ..spec.solver.relax
            },
            fallback: false,
        },
        ..*spec
    }
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let n: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let d: f64 = b.iter().map(|y| y * y).sum();
    (n / d).sqrt()
}

/// `max` of the relative T and M errors.
fn error(r: &RveResponse, reference: &RveResponse) -> f64 {
    let t = |x: &RveResponse| [x.t[0][0], x.t[0][1], x.t[1][0], x.t[1][1]];
    rel(&t(r), &t(reference)).max(rel(&r.m, &reference.m))
}

struct Case {
    size: u32,
    real: Realization,
    dense: Realization,
    cached: Realization,
    implicit: RveSpec,
    relax: RveSpec,
    rule: Option<Breaking>,
}

fn case(size: u32) -> Case {
    let base = RveSpec {
        size,
        ..RveSpec::seed_beam()
    };
    let rule = match base.cohesion {
        coupling::rve::Cohesion::Beam { breaking, .. } => breaking,
        coupling::rve::Cohesion::Interface { .. } | coupling::rve::Cohesion::None => None,
    };
    let cached = Realization::build(&base, 7).unwrap();
    let mut real = Realization::build(&base, 7).unwrap();
    real.linear = None;
    let mut dense = Realization::build(&base, 7).unwrap();
    dense.linear = None;
    dense.pattern = None;
    let g = load();
    let v = Configuration::virgin(&real);
    let run = |spec: &RveSpec, real: &Realization| {
        let mut to = v.clone();
        evaluate(real, spec, rule.as_ref(), &g, &v, &mut to).unwrap()
    };
    let reference = run(
        &with_solver(&base, SolverKind::Implicit, 1e-14, 1e-9),
        &real,
    );
    // The loosest tolerance of each solver that meets ACCURACY.
    let pick = |kind: SolverKind| {
        for k in 3..=14 {
            let tol = 10f64.powi(-k);
            let spec = match kind {
                SolverKind::Implicit => with_solver(&base, kind, tol, 1e-9),
                SolverKind::Relax => with_solver(&base, kind, 1e-10, tol),
            };
            let r = run(&spec, &real);
            let e = error(&r, &reference);
            eprintln!(
                "RVE_{size}: {kind:?} tol {tol:.0e}: {} iterations, stress error {e:.2e}",
                r.iterations
            );
            if e <= ACCURACY {
                return (spec, tol, e, r.iterations);
            }
        }
        panic!("{kind:?} does not reach the accuracy {ACCURACY:e}");
    };
    let (implicit, ti, e_imp, it_imp) = pick(SolverKind::Implicit);
    let (relax, tr, e_dr, steps) = pick(SolverKind::Relax);
    let e_lin = error(&run(&implicit, &cached), &reference);
    eprintln!(
        "RVE_{size} ({} particles, {} beams, {} free DOFs, L: {} entries): stress error implicit {e_imp:.2e} at tol {ti:.0e} ({it_imp} Newton iterations), linear cache {e_lin:.2e}, DR {e_dr:.2e} at tol {tr:.0e} ({steps} steps)",
        real.len(),
        real.model.bonds().len(),
        real.pres.free().len(),
        real.pattern.as_ref().map_or(0, |p| p.factor_len()),
    );
    Case {
        size,
        real,
        dense,
        cached,
        implicit,
        relax,
        rule,
    }
}

fn bench(c: &mut Criterion) {
    let g = load();
    for size in [7, 11] {
        let cs = case(size);
        let v = Configuration::virgin(&cs.real);
        let mut grp = c.benchmark_group(format!("rve_{}", cs.size));
        grp.sample_size(20)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));
        for (name, spec) in [("implicit", &cs.implicit), ("explicit", &cs.relax)] {
            grp.bench_function(format!("solve/{name}"), |b| {
                let mut q = vec![0.0; v.q.len()];
                let mut broken = v.broken.clone();
                let mut events = Vec::new();
                b.iter(|| {
                    cs.real.affine(&g, &mut q);
                    broken.fill(false);
                    events.clear();
                    equilibrate_breaking(
                        &cs.real,
                        spec,
                        cs.rule.as_ref(),
                        &g,
                        &mut q,
                        &mut broken,
                        &v.interface,
                        &mut events,
                    )
                    .unwrap();
                    black_box(&q);
                })
            });
            grp.bench_function(format!("response/{name}"), |b| {
                let mut to = v.clone();
                b.iter(|| {
                    black_box(evaluate(&cs.real, spec, cs.rule.as_ref(), &g, &v, &mut to).unwrap())
                })
            });
        }
        grp.bench_function("response/implicit_cold", |b| {
            let mut to = v.clone();
            b.iter(|| {
                cs.real.forget_factorizations();
                black_box(
                    evaluate(&cs.real, &cs.implicit, cs.rule.as_ref(), &g, &v, &mut to).unwrap(),
                )
            })
        });
        grp.bench_function("response/implicit_dense", |b| {
            let mut to = v.clone();
            b.iter(|| {
                cs.dense.forget_factorizations();
                black_box(
                    evaluate(&cs.dense, &cs.implicit, cs.rule.as_ref(), &g, &v, &mut to).unwrap(),
                )
            })
        });
        grp.bench_function("response/linear_cache", |b| {
            let mut to = v.clone();
            b.iter(|| {
                black_box(
                    evaluate(&cs.cached, &cs.implicit, cs.rule.as_ref(), &g, &v, &mut to).unwrap(),
                )
            })
        });
        // Stages of the cold sparse path at the converged state.
        let mut to = v.clone();
        evaluate(&cs.real, &cs.implicit, cs.rule.as_ref(), &g, &v, &mut to).unwrap();
        let qs = to.q.clone();
        grp.bench_function("stage/residual", |b| {
            let mut r = vec![0.0; qs.len()];
            b.iter(|| {
                black_box(internal_forces(
                    &cs.real.model,
                    &qs,
                    &v.broken,
                    &v.interface,
                    &cs.real.pres,
                    &mut r,
                ))
            })
        });
        grp.bench_function("stage/tangent_factor_condense", |b| {
            let mut ws = cs.real.workspace();
            b.iter(|| {
                ws.forget_factorization();
                black_box(condensation_in(
                    &cs.real,
                    &qs,
                    &v.broken,
                    &v.interface,
                    &mut ws,
                ))
            })
        });
        grp.bench_function("stage/condense_warm", |b| {
            let mut ws = cs.real.workspace();
            b.iter(|| {
                black_box(condensation_in(
                    &cs.real,
                    &qs,
                    &v.broken,
                    &v.interface,
                    &mut ws,
                ))
            })
        });
        grp.bench_function("stage/dense_factor_condense", |b| {
            let mut ws = cs.dense.workspace();
            b.iter(|| {
                ws.forget_factorization();
                black_box(condensation_in(
                    &cs.dense,
                    &qs,
                    &v.broken,
                    &v.interface,
                    &mut ws,
                ))
            })
        });
        grp.finish();
    }
}

fn report() {
    let us = |id: String| median(&id).map(|x| x / 1e3);
    let f = |x: Option<f64>| x.map_or("—".into(), |x| format!("{x:.1}"));
    println!(
        "\n| RVE | quantity | implicit, factorization reused (µs) | implicit, cold sparse (µs) | implicit, cold dense (µs) | explicit DR (µs) | DR / implicit reused | DR / implicit cold | linear cache (µs) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for size in [7, 11] {
        for what in ["solve", "response"] {
            let i = us(format!("rve_{size}/{what}_implicit"));
            let e = us(format!("rve_{size}/{what}_explicit"));
            let (ic, id, l) = if what == "response" {
                (
                    us(format!("rve_{size}/response_implicit_cold")),
                    us(format!("rve_{size}/response_implicit_dense")),
                    us(format!("rve_{size}/response_linear_cache")),
                )
            } else {
                (None, None, None)
            };
            let ratio = |a: Option<f64>| match (e, a) {
                (Some(e), Some(a)) => format!("{:.0}×", e / a),
                _ => "—".into(),
            };
            println!(
                "| RVE_{size} | {what} | {} | {} | {} | {} | {} | {} | {} |",
                f(i),
                f(ic),
                f(id),
                f(e),
                ratio(i),
                ratio(ic),
                l.map_or("—".into(), |l| format!("{l:.2}"))
            );
        }
    }
    println!(
        "\n| RVE | residual assembly (µs) | tangent + sparse LDLᵀ + condensation (µs) | condensation, factorization reused (µs) | tangent + dense LU + condensation (µs) |"
    );
    println!("|---|---|---|---|---|");
    for size in [7, 11] {
        println!(
            "| RVE_{size} | {} | {} | {} | {} |",
            f(us(format!("rve_{size}/stage_residual"))),
            f(us(format!("rve_{size}/stage_tangent_factor_condense"))),
            f(us(format!("rve_{size}/stage_condense_warm"))),
            f(us(format!("rve_{size}/stage_dense_factor_condense"))),
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    report();
}
