//! Stage times of FE² load steps of the default scene, for profiling the parallel efficiency
//! (`perf record` around it): RVE solves, macro Newton solves, break passes, critical-bond
//! search, and the macro factorizations and solves inside them, per step.
//!
//! `cargo run --release -p coupling --example fe2_stages -- NX RVE_SIZE THREADS STEPS REPEATS
//! [SETUP_THREADS [alternate]]`: an NX × 2NX Q4/Q4 mesh with RVE_SIZE RVEs, STEPS event-driven
//! steps REPEATS times on THREADS rayon threads (with `alternate`: 1 and 2 threads in turn).
//! `FE2_STAGES_SET` adds scene overrides (whitespace-separated `key=value`).
use coupling::fe2;
use coupling::output::with_threads;
use coupling::scene::fe2::Fe2Scene;
use coupling::scene::{self, Override, SceneSource};
use std::sync::atomic::Ordering::Relaxed;
use std::time::Instant;

const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");

fn arg<T: std::str::FromStr>(a: &[String], i: usize, what: &str) -> T {
    a.get(i).and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        eprintln!("usage: fe2_stages NX RVE_SIZE THREADS STEPS REPEATS [SETUP_THREADS [alternate]] ({what})");
        std::process::exit(2)
    })
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let nx: usize = arg(&a, 0, "NX");
    let size: u32 = arg(&a, 1, "RVE_SIZE");
    let threads: usize = arg(&a, 2, "THREADS");
    let steps: usize = arg(&a, 3, "STEPS");
    let reps: usize = arg(&a, 4, "REPEATS");
    let setup_threads: usize = if a.len() > 5 {
        arg(&a, 5, "SETUP_THREADS")
    } else {
        threads
    };
    let alternate = a.get(6).is_some_and(|s| s == "alternate");
    let mut sets = vec![
        format!("mesh.nx={nx}"),
        format!("mesh.ny={}", 2 * nx),
        format!("rve.size={size}"),
        "output.vtk=false".into(),
    ];
    // More `key=value` overrides of the scene, e.g. the second-gradient twin of bench (b):
    // FE2_STAGES_SET="mesh.element=Q9F5L1 rve.order=gradient".
    if let Ok(extra) = std::env::var("FE2_STAGES_SET") {
        sets.extend(extra.split_whitespace().map(String::from));
    }
    let ov = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let src = SceneSource::embedded(DEFAULT_SCENE, ov);
    let loaded = scene::load::<Fe2Scene>(&src, "fe2").unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let su = with_threads(setup_threads, || {
        fe2::setup(&loaded.scene, "default").unwrap()
    });
    let c = &su.material.counters;
    let read = || {
        [
            c.evaluation_ns.load(Relaxed),
            c.macro_ns.load(Relaxed),
            c.break_pass_ns.load(Relaxed),
            c.critical_ns.load(Relaxed),
        ]
    };
    for r in 0..reps {
        let threads = if alternate { 1 + r % 2 } else { threads };
        let c0 = read();
        with_threads(threads, || {
            let t = Instant::now();
            let (s, _) = su.drive_steps(steps, |_, _, _| {}).unwrap();
            let n = s.reports.len() as f64;
            let total = t.elapsed().as_secs_f64() / n * 1e3;
            let c1 = read();
            let d = |i: usize| (c1[i] - c0[i]) as f64 * 1e-6 / n;
            let l = s.linear_solver();
            println!(
                "run {r} ({threads} threads): {total:.3} ms/step; RVE solves {:.3}, macro Newton {:.3}, break passes {:.3}, critical search {:.3}; macro factorizations {:.3} ({} of them), solves {:.3} ms/step",
                d(0),
                d(1),
                d(2),
                d(3),
                l.factor_s * 1e3 / n,
                l.factorizations,
                l.solve_s * 1e3 / n,
            );
        });
    }
}
