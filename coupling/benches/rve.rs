//! One RVE response, implicit (Newton) against explicit (dynamic relaxation), at equal stress
//! accuracy, in the bonded elastic regime; and the linear-cache path (the interior
//! factorization of the intact RVE reused: `q = L g`, `Σ = C g`).
//!
//! The RVE: `RveSpec::seed_beam()` (the default scene's RVE_7: 35 particles, 83 beams, 19 on
//! the boundary; small-displacement beams, contacts on, the seed's breaking rule) and RVE_11,
//! loaded from the unloaded state in one increment by a generic micropolar strain of 1e-3
//! (every coordinate non-zero, far below failure). Accuracy: the relative error
//! `|T − T_ref| / |T_ref|` (Frobenius) against a tightly converged implicit reference (Newton
//! tolerance 1e-14 of the mean force, full path). The implicit solve meets it to round-off
//! (the RVE is linear: one Newton step); the DR tolerance is the largest of 1e-8, 1e-9, …,
//! 1e-14 whose error is within 10× the implicit one or below 1e-12 (the set-up prints both).
//!
//! Measured per RVE size: `solve` (equilibrium only, the breaking check included) and
//! `response` (`rve::evaluate`: equilibrium, stresses by (8.22)/(8.25), condensed tangent)
//! for both solvers, and `response/linear_cache`. After the run the medians and the ratios
//! are read back from criterion's estimates and printed.
//!
//! `cargo bench -p coupling --bench rve`

use coupling::rve::tangent::micropolar_g;
use coupling::rve::{
    Configuration, Realization, RveSpec, SolverKind, SolverSpec, equilibrate_breaking, evaluate,
};
use criterion::{Criterion, criterion_group};
use micro_dem::statics::{Breaking, NewtonOptions, RelaxOptions};
use std::hint::black_box;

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

fn t_error(t: &[[f64; 2]; 2], r: &[[f64; 2]; 2]) -> f64 {
    let (mut n, mut d) = (0.0, 0.0);
    for i in 0..2 {
        for j in 0..2 {
            n += (t[i][j] - r[i][j]).powi(2);
            d += r[i][j].powi(2);
        }
    }
    (n / d).sqrt()
}

struct Case {
    size: u32,
    real: Realization,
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
        coupling::rve::Cohesion::None => None,
    };
    let cached = Realization::build(&base, 7).unwrap();
    let mut real = Realization::build(&base, 7).unwrap();
    real.linear = None;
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
    let implicit = with_solver(&base, SolverKind::Implicit, base.solver.newton.tol, 1e-9);
    let ri = run(&implicit, &real);
    let e_imp = t_error(&ri.t, &reference.t);
    let e_lin = t_error(&run(&implicit, &cached).t, &reference.t);
    let mut chosen = None;
    for k in 8..=14 {
        let tol = 10f64.powi(-k);
        let spec = with_solver(&base, SolverKind::Relax, 1e-10, tol);
        let r = run(&spec, &real);
        let e = t_error(&r.t, &reference.t);
        eprintln!(
            "RVE_{size}: DR tol {tol:.0e}: {} steps, T error {e:.2e}",
            r.iterations
        );
        if e <= (10.0 * e_imp).max(1e-12) {
            chosen = Some((spec, tol, e, r.iterations));
            break;
        }
    }
    let (relax, tol, e_dr, steps) = chosen.expect("DR reaches the implicit accuracy");
    eprintln!(
        "RVE_{size} ({} particles, {} beams): T error implicit {e_imp:.2e} ({} Newton iterations), linear cache {e_lin:.2e}, DR {e_dr:.2e} at tol {tol:.0e} ({steps} steps)",
        real.len(),
        real.model.bonds().len(),
        ri.iterations
    );
    Case {
        size,
        real,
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
        grp.sample_size(20);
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
        grp.bench_function("response/linear_cache", |b| {
            let mut to = v.clone();
            b.iter(|| {
                black_box(
                    evaluate(&cs.cached, &cs.implicit, cs.rule.as_ref(), &g, &v, &mut to).unwrap(),
                )
            })
        });
        grp.finish();
    }
}

/// Median (ns) of a benchmark from criterion's estimates of this run.
fn median(id: &str) -> Option<f64> {
    let dir = std::env::var("CARGO_TARGET_DIR")
        .unwrap_or_else(|_| format!("{}/../target", env!("CARGO_MANIFEST_DIR")));
    let path = format!("{dir}/criterion/{id}/new/estimates.json");
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["median"]["point_estimate"].as_f64()
}

fn report() {
    println!(
        "\n| RVE | quantity | implicit (µs) | explicit DR (µs) | explicit / implicit | linear cache (µs) |"
    );
    println!("|---|---|---|---|---|---|");
    for size in [7, 11] {
        for what in ["solve", "response"] {
            let i = median(&format!("rve_{size}/{what}_implicit"));
            let e = median(&format!("rve_{size}/{what}_explicit"));
            let l = (what == "response")
                .then(|| median(&format!("rve_{size}/response_linear_cache")))
                .flatten();
            if let (Some(i), Some(e)) = (i, e) {
                println!(
                    "| RVE_{size} | {what} | {:.1} | {:.1} | {:.0}× | {} |",
                    i / 1e3,
                    e / 1e3,
                    e / i,
                    l.map_or("—".into(), |l| format!("{:.2}", l / 1e3))
                );
            }
        }
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    report();
}
