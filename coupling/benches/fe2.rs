//! FE² benchmarks (issue 7, benchmark (b) and (c)); a bench binary, not criterion: one
//! measurement is a whole FE² run of seconds.
//!
//! (b) Wall time per load step against the Gauss-point count (macro mesh) and the RVE size, on
//!     1 and 2 threads in the same run (the micropolar coupling over five RVE sizes and three meshes,
//!     the second-gradient one, Q9F5L1 with RVE_7 and RVE_11, on two meshes), and the parallel efficiency t₁ / (2 t₂). The run is the
//!     default scene's event-driven path for a fixed number of steps (elastic steps, then the
//!     first bond failures: damaged RVEs solved by Newton), medians of `REPEATS` runs (and the efficiency of the fastest runs).
//! (c) Speed versus error, for the micropolar coupling (the default scene) and the
//!     second-gradient one (its Q9F5L1 twin, `scenes/fe2_gradient.toml`), over RVE size and
//!     macro mesh, each against a fine FE² reference of its own formulation (a finer mesh and a
//!     larger RVE than any row), with the wall time (2 threads, set-up included):
//!     - the elastic reaction at λ = `LAMBDA_C` (staggered Newton path in 12 steps): the
//!       specimen's stiffness, where the error is the RVE size effect alone (the elastic field
//!       is homogeneous: the imperfection only weakens bonds, so the mesh hardly matters);
//!     - the peak reaction (the scene's event-driven path, stopped once the force falls below
//!       `PEAK_STOP` of its peak): the first failures in the weakened disc, where the mesh
//!       (resolving the disc) and the RVE (its weakest bonds) both enter.
//!
//! `cargo bench -p coupling --bench fe2 -- OUT_DIR` writes `fe2_scaling.csv`,
//! `fe2_speed_error.csv`, `fe2.md` (both tables) and `fe2_scaling.png`,
//! `fe2_speed_error.png`, `fe2_speed_error_peak.png` to OUT_DIR (default `scripts/bench/results/fe2` relative to the working directory, which `cargo bench` sets to `coupling/`; the script passes an absolute path); with `--c-only` only
//! (c), its table in `fe2_c.md`; with `--b-only` only (b), its table in `fe2_b.md`.

use coupling::fe2::{self, LoadPath, Setup};
use coupling::output::with_threads;
use coupling::rve::material::TaskTime;
use coupling::scene::fe2::Fe2Scene;
use coupling::scene::{self, Override, SceneSource};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::Ordering::Relaxed;
use std::time::Instant;

const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");
const REPEATS: usize = 7;
const STEPS_B: usize = 12;
const LAMBDA_C: f64 = 0.03;
/// The peak runs stop once the force falls below this fraction of its peak.
const PEAK_STOP: f64 = 0.9;

fn setup(threads: usize, sets: &[String]) -> Setup {
    let ov = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let src = SceneSource::embedded(DEFAULT_SCENE, ov);
    let loaded = scene::load::<Fe2Scene>(&src, "fe2").unwrap();
    with_threads(threads, || fe2::setup(&loaded.scene, "default").unwrap())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Time per step in the stages of an FE² step (`RveMaterial::counters`), seconds.
#[derive(Debug, Clone, Copy, Default)]
struct Stages {
    total: f64,
    /// RVE evaluations (summed over threads; on 1 thread their wall time).
    evaluation: f64,
    /// Macro Newton solves without the RVE evaluations: assembly scatter, factorization,
    /// solve, commit (serial).
    macro_other: f64,
    /// Break passes (parallel over the points).
    break_pass: f64,
    /// Search for the next critical bond (parallel over the points).
    critical: f64,
    /// The least time per step two threads could take (`balanced_bound`).
    best_two: f64,
}

/// The least wall time two threads could take for the parallel stages of a 1-thread run,
/// from its task times: each parallel region (an RVE evaluation pass of one macro assembly,
/// one break pass) takes at least half its work and at least its longest task, whatever the
/// scheduling. On one thread rayon runs a region's tasks in index order, so a region ends
/// where the Gauss-point index stops increasing (or the stage changes). The critical-bond
/// search (about 3 % of a step) is not traced and counted as perfectly balanced.
fn balanced_bound(tasks: &[TaskTime]) -> f64 {
    let mut total = 0.0;
    let mut k = 0;
    while k < tasks.len() {
        let (mut sum, mut max) = (0u64, 0u64);
        let mut e = k;
        while e < tasks.len()
            && tasks[e].stage == tasks[k].stage
            && (e == k || tasks[e].index > tasks[e - 1].index)
        {
            sum += tasks[e].ns;
            max = max.max(tasks[e].ns);
            e += 1;
        }
        total += (0.5 * sum as f64).max(max as f64);
        k = e;
    }
    total * 1e-9
}

impl Stages {
    /// The serial remainder: everything but the RVE evaluations, break passes and the
    /// critical-bond search.
    fn serial(&self) -> f64 {
        (self.total - self.evaluation - self.break_pass - self.critical).max(0.0)
    }
}

fn counters(su: &Setup) -> [u64; 4] {
    let c = &su.material.counters;
    [
        c.evaluation_ns.load(Relaxed),
        c.macro_ns.load(Relaxed),
        c.break_pass_ns.load(Relaxed),
        c.critical_ns.load(Relaxed),
    ]
}

/// Wall time per step of `STEPS_B` event-driven steps (setup excluded), the broken bonds, and
/// the stage times per step; with `trace` (on one thread) also the balanced bound, from a run
/// whose task recording makes it slightly slower than the timed ones.
fn time_per_step(su: &Setup, threads: usize, trace: bool) -> (f64, usize, Stages) {
    let c0 = counters(su);
    let tasks = &su.material.counters.tasks;
    tasks.take();
    tasks.record(trace);
    with_threads(threads, || {
        let t = Instant::now();
        let (s, _) = su.drive_steps(STEPS_B, |_, _, _| {}).unwrap();
        let n = s.reports.len() as f64;
        let total = t.elapsed().as_secs_f64() / n;
        let c1 = counters(su);
        let d = |i: usize| (c1[i] - c0[i]) as f64 * 1e-9 / n;
        tasks.record(false);
        let parallel_best = balanced_bound(&tasks.take()) / n;
        let mut st = Stages {
            total,
            evaluation: d(0),
            macro_other: (d(1) - d(0)).max(0.0),
            break_pass: d(2),
            critical: d(3),
            best_two: 0.0,
        };
        st.best_two = st.serial() + parallel_best + 0.5 * st.critical;
        (total, fe2::broken_bonds(&s.committed), st)
    })
}

/// Time per step of each of two independent 1-thread runs (`a` and its twin `b`, the same
/// configuration) side by side on two OS threads: the mean of the two.
fn concurrent_pair(a: &Setup, b: &Setup) -> f64 {
    std::thread::scope(|sc| {
        let h = sc.spawn(|| time_per_step(b, 1, false).0);
        let ta = time_per_step(a, 1, false).0;
        0.5 * (ta + h.join().expect("twin run"))
    })
}

/// Reaction at λ = LAMBDA_C (staggered path, 12 steps) and wall time (setup included).
fn reaction(sets: &[String], threads: usize) -> (f64, f64, usize) {
    let t = Instant::now();
    let su = setup(threads, sets);
    let path = LoadPath::Staggered {
        steps: (12.0 / LAMBDA_C).round() as usize,
        max_lambda: LAMBDA_C,
        stop_fraction: 1e-9,
        max_rounds: 200,
    };
    let (f, nb) = with_threads(threads, || {
        let (s, _) = fe2::drive(
            &su.problem,
            &su.model,
            &su.material,
            su.options,
            path,
            |_, _, _| {},
        )
        .unwrap();
        (su.problem.force(&s), fe2::broken_bonds(&s.committed))
    });
    (f, t.elapsed().as_secs_f64(), nb)
}

fn sets(nx: usize, size: u32) -> Vec<String> {
    vec![
        format!("mesh.nx={nx}"),
        format!("mesh.ny={}", 2 * nx),
        format!("rve.size={size}"),
        "output.vtk=false".into(),
    ]
}

/// Peak reaction of the scene's event-driven path, stopped once the force falls below
/// `PEAK_STOP` of its peak; wall time (setup included) and the bonds broken at the end.
fn peak(sets: &[String], threads: usize) -> (f64, f64, usize) {
    let t = Instant::now();
    let mut sets = sets.to_vec();
    sets.push(format!("solver.stop_fraction={PEAK_STOP}"));
    let su = setup(threads, &sets);
    let (p, nb) = with_threads(threads, || {
        let mut p: f64 = 0.0;
        let (s, _) = su
            .drive_steps(su.options.max_steps, |s, _, _| {
                p = p.max(su.problem.force(s))
            })
            .unwrap();
        (p, fe2::broken_bonds(&s.committed))
    });
    (p, t.elapsed().as_secs_f64(), nb)
}

/// The macro formulation of a (c) configuration: the default scene (micropolar Q4/Q4, RVEs
/// with prescribed boundary rotations) or its second-gradient twin `scenes/fe2_gradient.toml`
/// (Q9F5L1, gradient RVEs), each with its own meshes, RVE sizes and fine reference.
#[derive(Debug, Clone, Copy)]
enum Formulation {
    Micropolar,
    Gradient,
    /// The micropolar coupling with periodic RVE cells (`rve.boundary = "periodic"`;
    /// `--c-periodic`), against a fine reference with periodic cells.
    MicropolarPeriodic,
}

impl Formulation {
    fn name(self) -> &'static str {
        match self {
            Formulation::Micropolar => "micropolar",
            Formulation::Gradient => "second gradient",
            Formulation::MicropolarPeriodic => "micropolar, periodic RVEs",
        }
    }

    fn element(self) -> &'static str {
        match self {
            Formulation::Micropolar | Formulation::MicropolarPeriodic => "Q4/Q4",
            Formulation::Gradient => "Q9F5L1",
        }
    }

    fn sets(self, nx: usize, size: u32) -> Vec<String> {
        let mut v = sets(nx, size);
        match self {
            Formulation::Gradient => {
                v.push("mesh.element=Q9F5L1".into());
                v.push("rve.order=gradient".into());
            }
            Formulation::MicropolarPeriodic => v.push("rve.boundary=periodic".into()),
            Formulation::Micropolar => {}
        }
        v
    }

    /// Macro meshes (nx; ny = 2 nx) of the table.
    fn meshes(self) -> &'static [usize] {
        match self {
            Formulation::Micropolar | Formulation::MicropolarPeriodic => &[4, 8, 16],
            Formulation::Gradient => &[2, 4, 8],
        }
    }

    fn sizes(self) -> &'static [u32] {
        match self {
            Formulation::Micropolar => &[5, 7, 9, 11, 13],
            Formulation::Gradient => &[5, 7, 9, 11],
            // From RVE_9 on the periodic cells' saddle-point systems take the tied sparse LU
            // (`micro_dem::statics::tied`), which makes RVE_11 cells practical; a reference
            // with RVE_19 cells on 32 × 64 did not reach its peak in 20 min (README, FE² RVE).
            Formulation::MicropolarPeriodic => &[3, 5, 7, 9, 11],
        }
    }

    /// The fine reference: (nx, RVE size).
    fn reference(self) -> (usize, u32) {
        match self {
            Formulation::Micropolar => (32, 19),
            Formulation::Gradient => (16, 19),
            Formulation::MicropolarPeriodic => (32, 13),
        }
    }
}

fn plot(path: PathBuf, title: &str, xl: &str, yl: &str, series: Vec<meshes::plot::Series>) {
    let p = meshes::plot::LinePlot {
        title: title.into(),
        x_label: xl.into(),
        y_label: yl.into(),
        series,
        log_x: true,
        log_y: true,
    };
    p.write(&path, (900, 600))
        .unwrap_or_else(|e| panic!("{}: {}", e.path, e.message));
}

fn main() {
    let out = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("scripts/bench/results/fe2"));
    std::fs::create_dir_all(&out).unwrap();
    let mut md = String::new();
    let periodic = std::env::args().any(|a| a == "--c-periodic");
    let c_only = periodic || std::env::args().any(|a| a == "--c-only");
    let suffix = if periodic { "_periodic" } else { "" };
    // (b)
    let mut csv = String::from(
        "element,nx,ny,gauss_points,rve_size,rve_particles,t_step_1thread_s,t_step_2threads_s,speedup,efficiency,efficiency_fastest,broken_bonds,rve_eval_s,macro_other_s,break_pass_s,critical_s,serial_fraction,predicted_efficiency,attainable_efficiency,two_core_throughput\n",
    );
    if !c_only {
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        writeln!(md, "### (b) FE² wall time per load step ({STEPS_B} event-driven steps of the default scene and of its second-gradient twin, medians of {REPEATS}; load average at the start: {})\n", load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")).unwrap();
        md.push_str("Stages on 1 thread (ms per step): RVE evaluations (parallel), the rest of the macro Newton solves (assembly scatter, factorization, solve, commit: serial), break passes and the critical-bond search (parallel); serial fraction s = the remainder over the total, predicted 2-thread efficiency 1/(1 + s) (Amdahl, perfect balance of the parallel part); attainable efficiency t₁ / (2 t₂*) with t₂* the serial remainder plus, for every parallel region (one macro assembly's RVE evaluations, one break pass), the larger of half its work and its longest task (the 1-thread run's task times: the best any scheduler could do with one Gauss point per task); two-core throughput t₁ / t_pair, with t_pair the time per step of each of two independent 1-thread runs of the same configuration side by side (one per core): what the machine's two cores give this code when both are busy, the ceiling of any 2-thread efficiency.\n\n");
        md.push_str("| element | mesh | Gauss points | RVE | particles | s/step 1 thread | s/step 2 threads | speed-up | efficiency | efficiency, fastest runs | bonds broken | RVE eval (ms) | macro rest (ms) | break passes (ms) | critical search (ms) | serial fraction | predicted efficiency | attainable efficiency | two-core throughput |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    }
    let mut scaling: Vec<meshes::plot::Series> = Vec::new();
    // RVE_11 and RVE_13 (90 and 123 particles) are where the RVE solves dominate a step, as in
    // production FE²; the small RVEs show the serial macro solve's share.
    let configs: [(Formulation, u32, &[usize]); 7] = [
        (Formulation::Micropolar, 5, &[2, 4, 8]),
        (Formulation::Micropolar, 7, &[2, 4, 8]),
        (Formulation::Micropolar, 9, &[2, 4, 8]),
        (Formulation::Micropolar, 11, &[2, 4, 8]),
        (Formulation::Micropolar, 13, &[2, 4, 8]),
        (Formulation::Gradient, 7, &[2, 4]),
        (Formulation::Gradient, 11, &[2, 4]),
    ];
    for (form, size, meshes) in configs {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for &nx in meshes {
            if c_only {
                break;
            }
            let su = setup(2, &form.sets(nx, size));
            let ngp = su.model.n_gauss();
            let np = su.material.realization(0).len();
            let mut t1 = Vec::new();
            let mut t2 = Vec::new();
            let mut stages = Vec::new();
            let mut nb = 0;
            // Warm-up: the realization's pool gets a solver workspace per thread (symbolic
            // analyses, held factorizations) on first use, which no timed run should pay.
            time_per_step(&su, 2, false);
            // A twin of the set-up for the throughput reference: two 1-thread runs at once.
            let twin = setup(1, &form.sets(nx, size));
            time_per_step(&twin, 1, false);
            let mut tc = Vec::new();
            for _ in 0..REPEATS {
                let r1 = time_per_step(&su, 1, false);
                t1.push(r1.0);
                stages.push(r1.2);
                let r = time_per_step(&su, 2, false);
                t2.push(r.0);
                nb = r.1;
                tc.push(concurrent_pair(&su, &twin));
            }
            // The stage split of the median 1-thread run.
            stages.sort_by(|a, b| a.total.total_cmp(&b.total));
            let st = stages[stages.len() / 2];
            // The fastest runs are the least disturbed by the rest of the machine (a VM whose
            // timings scatter by ±20 %); both efficiencies are reported.
            let fastest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
            let eff_fastest = fastest(&t1) / (2.0 * fastest(&t2));
            let (m1, m2) = (median(t1), median(t2));
            let eff = m1 / (2.0 * m2);
            let sf = st.serial() / st.total;
            let pred = 1.0 / (1.0 + sf);
            // What two busy cores give this code at all: the 1-thread time over the time of
            // each of two independent 1-thread runs side by side.
            let throughput = m1 / median(tc);
            let traced = time_per_step(&su, 1, true).2;
            let attainable = traced.total / (2.0 * traced.best_two);
            eprintln!(
                "(b) {} {nx}x{} RVE_{size}: {m1:.4} s / {m2:.4} s per step, efficiency {eff:.3} (fastest runs {eff_fastest:.3}); 1 thread: {st:?}, serial fraction {sf:.3}, predicted efficiency {pred:.3}, attainable {attainable:.3}, two-core throughput {throughput:.3}",
                form.name(),
                2 * nx
            );
            writeln!(
                csv,
                "{},{nx},{},{ngp},{size},{np},{m1:.6},{m2:.6},{:.4},{eff:.4},{eff_fastest:.4},{nb},{:.6},{:.6},{:.6},{:.6},{sf:.4},{pred:.4},{attainable:.4},{throughput:.4}",
                form.element(),
                2 * nx,
                m1 / m2,
                st.evaluation,
                st.macro_other,
                st.break_pass,
                st.critical
            )
            .unwrap();
            let ms = |x: f64| format!("{:.2}", 1e3 * x);
            writeln!(
                md,
                "| {} | {nx}×{} | {ngp} | RVE_{size} | {np} | {m1:.4} | {m2:.4} | {:.2} | {:.0} % | {:.0} % | {nb} | {} | {} | {} | {} | {:.2} | {:.0} % | {:.0} % | {:.0} % |",
                form.element(),
                2 * nx,
                m1 / m2,
                100.0 * eff,
                100.0 * eff_fastest,
                ms(st.evaluation),
                ms(st.macro_other),
                ms(st.break_pass),
                ms(st.critical),
                sf,
                100.0 * pred,
                100.0 * attainable,
                100.0 * throughput
            )
            .unwrap();
            xs.push(ngp as f64);
            ys.push(m2);
        }
        scaling.push(meshes::plot::Series {
            name: format!("{} RVE_{size}, 2 threads", form.element()),
            x: xs,
            y: ys,
            points: true,
        });
    }
    if !c_only {
        std::fs::write(out.join("fe2_scaling.csv"), &csv).unwrap();
        plot(
            out.join("fe2_scaling.png"),
            "FE² wall time per load step (2 threads)",
            "Gauss points",
            "s per step",
            scaling,
        );
    }
    if std::env::args().any(|a| a == "--b-only") {
        std::fs::write(out.join("fe2_b.md"), &md).unwrap();
        println!("{md}");
        return;
    }
    // (c)
    let mut csv = String::from(
        "formulation,element,nx,ny,rve_size,reaction_kN,reaction_rel_error,reaction_wall_s,peak_kN,peak_rel_error,peak_wall_s,peak_broken_bonds\n",
    );
    writeln!(md, "\n### (c) speed versus error, 2 threads: the elastic reaction at λ = {LAMBDA_C} (top displacement {:.4} cm; staggered path, 12 steps) and the peak reaction (event-driven path until the force falls below {PEAK_STOP} of its peak), each against a fine FE² reference (finer mesh and larger RVE) of the same formulation; wall times include the set-up\n", LAMBDA_C * 0.16).unwrap();
    md.push_str("| formulation | mesh | RVE | reaction (kN) | error | wall (s) | peak (kN) | error | wall (s) | bonds broken at the end |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let mut se_elastic: Vec<meshes::plot::Series> = Vec::new();
    let mut se_peak: Vec<meshes::plot::Series> = Vec::new();
    let forms: &[Formulation] = if periodic {
        &[Formulation::MicropolarPeriodic]
    } else {
        &[Formulation::Micropolar, Formulation::Gradient]
    };
    for &form in forms {
        let (rnx, rsize) = form.reference();
        let rs = form.sets(rnx, rsize);
        let (f_ref, t_ref, _) = reaction(&rs, 2);
        let (p_ref, tp_ref, nb_ref) = peak(&rs, 2);
        eprintln!(
            "(c) {} reference {rnx}x{} RVE_{rsize}: reaction {f_ref:.6} kN ({t_ref:.1} s), peak {p_ref:.6} kN ({tp_ref:.1} s, {nb_ref} bonds)",
            form.name(),
            2 * rnx
        );
        writeln!(
            csv,
            "{},{},{rnx},{},{rsize},{f_ref:.8},0,{t_ref:.3},{p_ref:.8},0,{tp_ref:.3},{nb_ref}",
            form.name(),
            form.element(),
            2 * rnx
        )
        .unwrap();
        writeln!(
            md,
            "| {} ({}) | **{rnx}×{}** | **RVE_{rsize}** | {f_ref:.5} | reference | {t_ref:.2} | {p_ref:.5} | reference | {tp_ref:.2} | {nb_ref} |",
            form.name(),
            form.element(),
            2 * rnx
        )
        .unwrap();
        for &nx in form.meshes() {
            let mut xs = Vec::new();
            let mut ys = Vec::new();
            let mut xp = Vec::new();
            let mut yp = Vec::new();
            for &size in form.sizes() {
                let cs = form.sets(nx, size);
                let (f, t, _) = reaction(&cs, 2);
                let (p, tp, nb) = peak(&cs, 2);
                let err = (f - f_ref).abs() / f_ref.abs();
                let perr = (p - p_ref).abs() / p_ref.abs();
                eprintln!(
                    "(c) {} {nx}x{} RVE_{size}: reaction {f:.6} kN, error {err:.3e}, {t:.2} s; peak {p:.6} kN, error {perr:.3e}, {tp:.2} s",
                    form.name(),
                    2 * nx
                );
                writeln!(
                    csv,
                    "{},{},{nx},{},{size},{f:.8},{err:.6e},{t:.3},{p:.8},{perr:.6e},{tp:.3},{nb}",
                    form.name(),
                    form.element(),
                    2 * nx
                )
                .unwrap();
                writeln!(
                    md,
                    "| {} | {nx}×{} | RVE_{size} | {f:.5} | {err:.2e} | {t:.2} | {p:.5} | {perr:.2e} | {tp:.2} | {nb} |",
                    form.name(),
                    2 * nx
                )
                .unwrap();
                xs.push(t);
                ys.push(err.max(1e-16));
                xp.push(tp);
                yp.push(perr.max(1e-16));
            }
            let name = format!("{} {nx}×{}, RVE_{:?}", form.name(), 2 * nx, form.sizes());
            se_elastic.push(meshes::plot::Series {
                name: name.clone(),
                x: xs,
                y: ys,
                points: true,
            });
            se_peak.push(meshes::plot::Series {
                name,
                x: xp,
                y: yp,
                points: true,
            });
        }
    }
    std::fs::write(out.join(format!("fe2_speed_error{suffix}.csv")), &csv).unwrap();
    plot(
        out.join(format!("fe2_speed_error{suffix}.png")),
        &format!(
            "FE² elastic reaction (λ = {LAMBDA_C}) error vs wall time, against the fine reference"
        ),
        "wall time (s)",
        "relative reaction error",
        se_elastic,
    );
    plot(
        out.join(format!("fe2_speed_error_peak{suffix}.png")),
        "FE² peak reaction error vs wall time, against the fine reference",
        "wall time (s)",
        "relative peak error",
        se_peak,
    );
    let name = match (periodic, c_only) {
        (true, _) => "fe2_c_periodic.md",
        (false, true) => "fe2_c.md",
        (false, false) => "fe2.md",
    };
    std::fs::write(out.join(name), &md).unwrap();
    println!("{md}");
}
