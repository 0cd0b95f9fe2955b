//! End to end: `fedem run` of the embedded default FE² scene (completes, peak then softening,
//! a localized band, the summary.json contract, VTK and PNG outputs), the hard cases (an
//! avalanche of bond failures inside one macro increment, Newton divergence → exit 3 with
//! `stopped_by = "failure: …"`), and bad input → exit 2.

mod cli_common;

use cli_common::tmp;
use std::process::Command;

/// `fedem run [args] --out DIR` → (exit code, stderr, summary.json or Null, DIR).
fn run(name: &str, args: &[&str]) -> (i32, String, serde_json::Value, cli_common::TempOut) {
    let out = tmp(name);
    let o = Command::new(env!("CARGO_BIN_EXE_fedem"))
        .env("FEDEM_PROGRESS", "0")
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let summary = std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or(serde_json::Value::Null);
    (o.status.code().unwrap_or(-1), err, summary, out)
}

/// The default scene with its `[rve.beam]` table replaced by `table` (a TOML table's text, or
/// nothing) and `rve.cohesion` set to `cohesion`, written to a scene file in a new temporary
/// folder: (the folder, the file).
fn default_with_cohesion(name: &str, cohesion: &str, table: &str) -> (cli_common::TempOut, String) {
    let default = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml"),
    )
    .unwrap();
    let (i, j) = section(&default, "[rve.beam]");
    let scene = format!("{}{}{}", &default[..i], table, &default[j..])
        .replace("cohesion = \"beam\"", &format!("cohesion = \"{cohesion}\""));
    let dir = tmp(name);
    std::fs::create_dir_all(&*dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, scene).unwrap();
    let path = path.to_string_lossy().to_string();
    (dir, path)
}

/// The byte range of the TOML table `name` (its header to the next table's) in `s`.
fn section(s: &str, name: &str) -> (usize, usize) {
    let i = s.find(name).unwrap_or_else(|| panic!("no {name}"));
    let j = s[i + name.len()..]
        .find("\n[")
        .map_or(s.len(), |j| i + name.len() + j + 1);
    (i, j)
}

/// `curve.x` or `curve.y` of a summary.
fn curve(s: &serde_json::Value, axis: &str) -> Vec<f64> {
    s["curve"][axis]
        .as_array()
        .unwrap_or_else(|| panic!("curve.{axis} missing"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

fn f(v: &serde_json::Value, k: &str) -> f64 {
    v["results"][k]
        .as_f64()
        .unwrap_or_else(|| panic!("results.{k} missing"))
}

/// The default scene: completes, its force peaks and then softens over several steps (the
/// peak is neither the first nor the last point, at least 10 steps after it, final/peak < 0.6),
/// λ decreases at least once (the snap-back is followed, not jumped), damage is localized in a
/// band much narrower than the specimen (width < 1/4 of 4 cm, fewer than 15 % of the Gauss
/// points damaged), and the outputs exist.
#[test]
fn default_scene_peaks_softens_and_localizes() {
    let (code, err, s, out) = run("default", &["--set", "run.threads=2"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["stopped_by"], "completed");
    for k in [
        "fedem_version",
        "command",
        "scene",
        "scene_sha256",
        "seed",
        "threads",
        "wall_s",
        "curve",
        "counts",
        "results",
    ] {
        assert!(!s[k].is_null(), "summary.json lacks {k}");
    }
    assert_eq!(s["threads"], 2);
    let y = curve(&s, "y");
    let x = curve(&s, "x");
    let (ipk, peak) = y
        .iter()
        .copied()
        .enumerate()
        .fold((0, 0.0), |a, (i, v)| if v > a.1 { (i, v) } else { a });
    assert!((peak - f(&s, "peak_force")).abs() <= 1e-12 * peak);
    assert!(
        ipk > 1 && ipk + 10 < y.len(),
        "peak at {ipk} of {}",
        y.len()
    );
    let ratio = f(&s, "final_over_peak");
    assert!(ratio < 0.6, "final/peak {ratio}");
    assert!(
        x.windows(2).any(|w| w[1] < w[0]),
        "the top displacement never decreases: no snap-back followed"
    );
    let band = f(&s, "band_width");
    assert!(band > 0.0 && band < 1.0, "band width {band} cm");
    let ngp = s["counts"]["gauss_points"].as_f64().unwrap();
    let damaged = f(&s, "damaged_gauss_points");
    assert!(
        damaged > 0.0 && damaged < 0.15 * ngp,
        "{damaged} of {ngp} points damaged"
    );
    assert!(s["counts"]["broken_bonds"].as_u64().unwrap() > 0);
    for file in [
        "load_curve.png",
        "force_by_step.png",
        "damage.png",
        "localization.png",
        "fe2.pvd",
        "gauss.pvd",
        "rve_0.pvd",
    ] {
        assert!(out.join(file).exists(), "{file} missing");
    }
    // The fields issue 7 asks for, in the last frame of each series: the macro mesh (u, φ),
    // the Gauss points (T, M, ε̄, κ, the damage indicator) and the RVE snapshots (particles
    // with their fluctuation vectors and broken bonds); every frame a .pvd lists exists.
    for (series, fields) in [
        ("fe2", &["u", "phi"][..]),
        (
            "gauss",
            &[
                "T",
                "M",
                "eps",
                "kappa",
                "damage",
                "broken_bonds",
                "acoustic_ratio",
                "critical_band_angle_deg",
            ][..],
        ),
        (
            "rve_0",
            &["fluctuation", "rotation", "broken", "boundary"][..],
        ),
    ] {
        let pvd = std::fs::read_to_string(out.join(format!("{series}.pvd"))).unwrap();
        let frames: Vec<&str> = pvd
            .split("file=\"")
            .skip(1)
            .map(|t| &t[..t.find('"').unwrap()])
            .collect();
        assert!(frames.len() >= 2, "{series}.pvd lists {frames:?}");
        for f in &frames {
            assert!(out.join(f).exists(), "{series}.pvd lists a missing {f}");
        }
        let last = std::fs::read_to_string(out.join(frames[frames.len() - 1])).unwrap();
        for name in fields {
            assert!(
                last.contains(&format!("Name=\"{name}\"")),
                "{series}: the last frame lacks the field {name}"
            );
        }
    }
    let steps = s["steps"].as_array().unwrap();
    assert_eq!(steps.len() as u64, s["counts"]["steps"].as_u64().unwrap());
    // The localization indicator of the damaged RVEs' tangents at the peak: they have lost
    // most of their acoustic stiffness, and the critical band line of the most degraded one
    // lies along the band the macro solution formed (measured 84.4° against 86.0°).
    let at_peak = &steps[ipk - 1];
    critical_line_along_the_band(&s, at_peak, 1e-2);
}

/// At the step `st` of the run `s`: the smallest acoustic ratio of the damaged RVEs lies in
/// (0, `below`), and their critical band line within 10° of the band the run fitted.
fn critical_line_along_the_band(s: &serde_json::Value, st: &serde_json::Value, below: f64) {
    let ratio = st["min_acoustic_ratio"].as_f64().unwrap();
    let critical = st["critical_band_angle_deg"].as_f64().unwrap();
    let fitted = f(s, "band_angle_to_axis_deg");
    assert!(ratio > 0.0 && ratio < below, "acoustic ratio {ratio}");
    assert!(
        (critical - fitted).abs() < 10.0,
        "critical band line {critical}° against the band {fitted}°"
    );
}

/// The event path's first increment is blind (λ = 0 gives no scale to aim with). With
/// `phi_max_deg = 0.05` the first bond fails at a sixth of the default's strain, before that
/// increment ends: the step is taken again from λ = 0 to the first failure instead of breaking
/// every bond it passed (before the fix: 8878 bonds in the first pass, at λ = 0.05). The first
/// failure then lies where small elastic increments (Δλ ≤ 0.0005, 40 steps to reach it) find it, and the same number of bonds break there
/// (measured: λ_c = 0.019551 against the small increments' (0.0195, 0.0200], 8 bonds each).
#[test]
fn a_first_increment_past_the_first_failure_is_aimed_back() {
    let first_break = |s: &serde_json::Value| {
        let st = s["steps"]
            .as_array()
            .unwrap()
            .iter()
            .position(|st| st["bonds_broken_in_step"].as_u64().unwrap() > 0)
            .expect("a bond breaks");
        let steps = s["steps"].as_array().unwrap();
        (
            st,
            // bonds_broken_in_step reports the pass after the step before it.
            steps[st - 1]["load_factor"].as_f64().unwrap(),
            steps[st]["bonds_broken_in_step"].as_u64().unwrap(),
            steps[st]["broken_bonds"].as_u64().unwrap(),
        )
    };
    let sets = |inc: &'static str| {
        [
            "--set",
            "rve.beam.phi_max_deg=0.05",
            "--set",
            inc,
            "--set",
            "output.vtk=false",
            "--set",
            "run.max_steps=60",
        ]
    };
    let (code, err, blind, _) = run("aimed_back", &sets("solver.steps=20"));
    assert_eq!(code, 0, "{err}");
    let (code, err, small, _) = run("small_increments", &sets("solver.steps=2000"));
    assert_eq!(code, 0, "{err}");
    let (a, b) = (first_break(&blind), first_break(&small));
    eprintln!("first failure (step, λ, bonds, total): blind {a:?}, small increments {b:?}");
    assert_eq!(a.0, 1, "the blind step was not taken again: {a:?}");
    assert!(a.1 < 0.05, "{a:?}");
    assert!(
        b.0 > 10,
        "the small increments reach the failure in many steps: {b:?}"
    );
    // The aimed step lands `event_tolerance` (10 %) past the first failure λ_c; the small
    // increments break at the first λ past it, so λ_c lies inside their last increment.
    let lambda_c = a.1 / 1.1;
    assert!(
        lambda_c > b.1 - 0.0005 && lambda_c <= b.1,
        "first failure at λ = {lambda_c} from the aimed step, in ({}, {}] by small increments",
        b.1 - 0.0005,
        b.1
    );
    assert_eq!((a.2, a.3), (b.2, b.3), "{a:?} vs {b:?}");
    let ngp = blind["counts"]["gauss_points"].as_u64().unwrap();
    let damaged_after = a.3;
    assert!(
        damaged_after < 100 && ngp == 512,
        "{damaged_after} bonds broken in the first pass"
    );
}

/// An avalanche inside one macro increment: the staggered Newton path with coarse steps jumps
/// past the peak, the bonds of a whole band fail at one λ; the run handles it by break passes
/// and macro re-equilibrations and reports it in steps[] (bonds_broken_in_step, break_rounds).
/// Capping the break passes at 2 turns the same avalanche into exit 3 naming the step.
#[test]
fn an_avalanche_inside_one_increment_is_handled_and_reported() {
    let sets = [
        "--set",
        "solver.method=\"newton\"",
        "--set",
        "solver.steps=10",
        "--set",
        "mesh.nx=4",
        "--set",
        "mesh.ny=8",
        "--set",
        "output.vtk=false",
    ];
    let (code, err, s, _) = run("avalanche", &sets);
    assert_eq!(code, 0, "{err}");
    let steps = s["steps"].as_array().unwrap();
    let big = steps
        .iter()
        .map(|st| {
            (
                st["bonds_broken_in_step"].as_u64().unwrap(),
                st["break_rounds"].as_u64().unwrap(),
            )
        })
        .max()
        .unwrap();
    let bonds = s["counts"]["bonds"].as_u64().unwrap();
    eprintln!(
        "largest step: {} bonds in {} rounds (of {bonds})",
        big.0, big.1
    );
    assert!(big.0 as f64 > 0.01 * bonds as f64 && big.1 >= 3, "{big:?}");
    let mut capped = sets.to_vec();
    capped.extend(["--set", "solver.max_break_rounds=2"]);
    let (code, err, s, _) = run("avalanche_capped", &capped);
    assert_eq!(code, 3, "{err}");
    let why = s["stopped_by"].as_str().unwrap();
    assert!(
        why.starts_with("failure: ") && why.contains("did not settle") && why.contains("load step"),
        "{why}"
    );
}

/// Newton divergence: iterations capped at 1 and no cut-back, the first damaged step (which
/// needs 2) fails: exit 3, summary.json written with stopped_by "failure: …" naming the load
/// step, and the curve up to the failure.
#[test]
fn newton_divergence_exits_3_naming_the_step() {
    let (code, err, s, _) = run(
        "diverge",
        &[
            "--set",
            "solver.max_iterations=1",
            "--set",
            "solver.max_cutbacks=0",
            "--set",
            "mesh.nx=4",
            "--set",
            "mesh.ny=8",
            "--set",
            "output.vtk=false",
        ],
    );
    assert_eq!(code, 3, "{err}");
    let why = s["stopped_by"].as_str().unwrap();
    assert!(
        why.starts_with("failure: ") && why.contains("no convergence") && why.contains("load step"),
        "{why}"
    );
    assert!(s["curve"]["x"].as_array().unwrap().len() >= 2);
}

/// A stalled RVE Newton solve (iterations capped at 2, so every damaged RVE with contacts
/// stalls) falls back to dynamic relaxation and summary.json says so: `results.dr_fallbacks`
/// counts the fallback solves, `notes` names them, `steps[].dr_fallback_points` the points
/// whose committed solve relaxed. The relaxed solves converge to the same equilibrium: the
/// load curve equals the uncapped run's to 1e-6 relative (measured 2e-10), with the same
/// broken bonds, and the uncapped run reports no fallback.
#[test]
fn a_stalled_rve_newton_falls_back_to_relaxation_and_says_so() {
    let sets = [
        "--set",
        "mesh.nx=2",
        "--set",
        "mesh.ny=4",
        "--set",
        "output.vtk=false",
    ];
    let (code, err, plain, _) = run("dr_plain", &sets);
    assert_eq!(code, 0, "{err}");
    let mut capped = sets.to_vec();
    capped.extend(["--set", "rve.newton.max_iterations=2"]);
    let (code, err, s, _) = run("dr_capped", &capped);
    assert_eq!(code, 0, "{err}");
    let n = f(&s, "dr_fallbacks");
    eprintln!("{n} fallback solves");
    assert!(n > 0.0);
    assert_eq!(f(&plain, "dr_fallbacks"), 0.0);
    assert!(plain.get("notes").is_none(), "{}", plain["notes"]);
    let note = s["notes"][0].as_str().unwrap();
    assert!(
        note.contains(&format!("{n}")) && note.contains("dynamic relaxation"),
        "{note}"
    );
    let steps = s["steps"].as_array().unwrap();
    assert!(
        steps
            .iter()
            .any(|st| st["dr_fallback_points"].as_u64().unwrap() > 0)
    );
    assert_eq!(f(&s, "broken_bonds"), f(&plain, "broken_bonds"));
    let (a, b) = (
        plain["curve"]["y"].as_array().unwrap(),
        s["curve"]["y"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len());
    let peak = f(&plain, "peak_force");
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        assert!((x - y).abs() <= 1e-6 * peak, "{x} vs {y}");
    }
}

/// Hard case: a non-cohesive granular RVE (frictionless contacts, no bonds) in an unconfined
/// specimen. Under uniaxial compression such a material has no strength: no state of the first
/// load step converges (the residual oscillates about 0.3–0.6 through every cut-back), and the
/// run stops with exit 3 and a summary naming the step, the residuals and why: at the iterate
/// where Newton stopped every Gauss point's RVE tangent has lost its stiffness in a mode (the
/// macro solver's diagnosis of a failure that names no point; measured: 8 of 8 points, the
/// weakest at 5e-15, mostly ε̄12 — frictionless contacts at zero confinement carry no shear).
/// (Before 2026-12-15 the RVEs saw φ̄ apart from H, and the contacts' dependence on it, which
/// the tangent missed, let the first step converge, and the next predictor met the singular
/// tangent.) With a small confinement the same RVEs carry load: the run completes its steps
/// with a rising force.
#[test]
fn an_unconfined_granular_rve_loses_its_stiffness_and_says_so() {
    let (_scene, file) = default_with_cohesion("granular", "none", "");
    let file = file.as_str();
    let sets = |confinement: &str, size: &str, extra: &[&str]| {
        let mut v = vec![file.to_string()];
        let c = format!("loading.confinement={confinement}");
        let z = format!("rve.size={size}");
        let kvs = [
            c.as_str(),
            z.as_str(),
            "run.max_steps=5",
            "output.vtk=false",
        ];
        for kv in kvs.iter().chain(extra) {
            v.push("--set".into());
            v.push(kv.to_string());
        }
        v
    };
    let one_by_two = ["mesh.nx=1", "mesh.ny=2"];
    let args = sets("0.0", "5", &one_by_two);
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let (code, err, s, _) = run("granular_free", &args);
    assert_eq!(code, 3, "{err}");
    let why = s["stopped_by"].as_str().unwrap();
    assert!(
        why.starts_with("failure: ")
            && why.contains("no convergence")
            && why.contains("the last five")
            && why.contains("load step 1 from λ = 0.000000e0")
            && why.contains(
                "the material has lost its stiffness in some mode at 8 of 8 Gauss points"
            ),
        "{why}"
    );
    let steps = s["steps"].as_array().unwrap();
    assert!(steps.is_empty(), "{} steps converged", steps.len());
    let args = sets("0.01", "5", &one_by_two);
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let (code, err, s, _) = run("granular_confined", &args);
    assert_eq!(code, 0, "{err}");
    let y = curve(&s, "y");
    assert!(y.len() >= 5, "{y:?}");
    assert!(y.windows(2).all(|w| w[1] > w[0]), "{y:?}");
    // With the default scene's RVE_7 the unconfined RVEs' Newton solves fail before any state
    // converges (the macro iterates stretch them sideways), and dynamic relaxation finds no new
    // contact network: it is reported as stalled at a named Gauss point after the cut-backs.
    // Here on 2 × 4 elements with a stall window of 4 096 steps (5.6 s on 2 threads, 7.7 s on
    // 1). A failing assembly skips the elements after its first failure, so the report names
    // the same point on 1 and 2 threads (the lowest failing one); relaxing on towards
    // max_steps (2·10⁶) did not finish the default 8 × 16 mesh in 5 min, which now takes 26 s.
    let mut whys = Vec::new();
    for threads in ["run.threads=2", "run.threads=1"] {
        let args = sets(
            "0.0",
            "7",
            &[
                "mesh.nx=2",
                "mesh.ny=4",
                "rve.relax.stall_steps=4096",
                threads,
            ],
        );
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let (code, err, s, _) = run("granular_free_rve7", &args);
        assert_eq!(code, 3, "{err}");
        let why = s["stopped_by"].as_str().unwrap().to_string();
        assert!(
            why.starts_with("failure: ")
                && why.contains("stalled: the residual did not halve in 4096 steps")
                && why.contains("element 1 Gauss point 0")
                && why.contains("load step 1"),
            "{why}"
        );
        whys.push(why);
    }
    assert_eq!(whys[0], whys[1], "the report depends on the thread count");
}

/// A macro mesh too coarse for a band (1 × 2 elements, RVE_9): the damage above half its
/// peak sits at one Gauss point, so there is no band line to measure. The run completes and
/// reports `band_width` and `band_angle_to_axis_deg` as null, every other result a number
/// (before, it failed at output with exit 3, "band_width is NaN").
#[test]
fn a_mesh_too_coarse_for_a_band_reports_no_band() {
    let (code, err, s, _) = run(
        "no_band",
        &[
            "--set",
            "mesh.nx=1",
            "--set",
            "mesh.ny=2",
            "--set",
            "rve.size=9",
            "--set",
            "output.vtk=false",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["stopped_by"], "completed");
    let r = &s["results"];
    assert!(
        r["band_width"].is_null() && r["band_angle_to_axis_deg"].is_null(),
        "{r}"
    );
    assert!(f(&s, "damaged_gauss_points") >= 1.0 && f(&s, "final_over_peak") < 1.0);
    // Null as well: where no tangent lost its ellipticity, the step, displacement and angle of
    // that loss and the median angle of the points that lost it.
    let lost =
        f(&s, "points_without_ellipticity") > 0.0 || !r["ellipticity_lost_at_step"].is_null();
    for (k, v) in r.as_object().unwrap() {
        let may_be_null = k.starts_with("band_")
            || (!lost
                && (k.starts_with("ellipticity_lost_") || k == "critical_band_angle_median_deg"));
        assert!(v.is_null() == may_be_null, "results.{k} = {v}");
    }
}

/// The second-gradient coupling through the command line: a Q9F5L1 macro mesh (2 × 4) with
/// gradient-order RVE_7s runs past the peak; the Gauss-point output carries the double stress Q
/// and the strain gradient G, nonzero (the RVE is not centrally symmetric, so even the uniform
/// compression of the elastic steps gives Q ≠ 0).
#[test]
fn second_gradient_fe2_runs_and_writes_q() {
    // A 2 × 4 Q9F5L1 mesh with gradient RVEs, 60 steps, and `extra` settings.
    let gradient_run = |name: &str, extra: &[&str]| {
        let mut args = Vec::new();
        for set in [
            "mesh.element=\"Q9F5L1\"",
            "rve.order=\"gradient\"",
            "mesh.nx=2",
            "mesh.ny=4",
            "run.max_steps=60",
        ]
        .iter()
        .chain(extra)
        {
            args.extend(["--set", set]);
        }
        let (code, err, s, out) = run(name, &args);
        assert_eq!(code, 0, "{err}");
        (s, out)
    };
    let (s, out) = gradient_run("gradient", &["output.vtk_every=1000"]);
    assert_eq!(s["element"], "Q9F5L1");
    let (peak, last) = (f(&s, "peak_force"), f(&s, "final_force"));
    eprintln!(
        "gradient FE²: peak {peak:.4} kN, final {last:.4} kN, {} bonds",
        f(&s, "broken_bonds")
    );
    assert!(
        peak > 0.0 && last < peak,
        "no softening: peak {peak}, final {last}"
    );
    assert!(f(&s, "broken_bonds") > 0.0);
    let vtu: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("gauss_")
        })
        .collect();
    assert!(
        !vtu.is_empty(),
        "no Gauss-point frames in {}",
        out.display()
    );
    let text = std::fs::read_to_string(&vtu[0]).unwrap();
    for name in ["Name=\"Q\"", "Name=\"G\"", "Name=\"T\""] {
        assert!(text.contains(name), "{} lacks {name}", vtu[0].display());
    }
    // Bitwise the same curve on 1 and 2 threads.
    let curve = |threads: &str| {
        gradient_run("gradient_threads", &["output.vtk=false", threads]).0["curve"].clone()
    };
    assert_eq!(curve("run.threads=1"), curve("run.threads=2"));
}

/// The shipped second-gradient scene (`scenes/fe2_gradient.toml`, 4 × 8 Q9F5L1, 288 Gauss
/// points with gradient RVE_7s) runs to completion past the peak and localizes its damage in a
/// band narrower than a quarter of the specimen (about 3 s).
#[test]
fn shipped_gradient_scene_peaks_and_localizes() {
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fe2_gradient.toml");
    let (code, err, s, _) = run(
        "gradient_scene",
        &[scene.to_str().unwrap(), "--set", "output.vtk=false"],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(s["stopped_by"], "completed");
    assert_eq!(s["element"], "Q9F5L1");
    let (width, final_over_peak) = (f(&s, "band_width"), f(&s, "final_over_peak"));
    eprintln!(
        "fe2_gradient: peak {:.4} kN, final/peak {final_over_peak:.3}, band width {width:.3} cm, {} damaged points",
        f(&s, "peak_force"),
        f(&s, "damaged_gauss_points")
    );
    assert!(final_over_peak < 0.6, "no softening: {final_over_peak}");
    assert!(width < 1.0, "band {width} cm wide across a 4 cm specimen");
    // The localization indicator of the gradient RVEs' first-gradient block at the peak: as in
    // the micropolar default, the most degraded tangent's band line lies along the band
    // (measured 84.8° against the fitted 87.2°, ratio 5.2e-3).
    let steps = s["steps"].as_array().unwrap();
    let peak = steps
        .iter()
        .max_by(|a, b| {
            a["force"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["force"].as_f64().unwrap())
        })
        .unwrap();
    critical_line_along_the_band(&s, peak, 0.05);
}

/// Bad input → exit 2 naming the key: a macro formulation that does not match the RVEs (a
/// second-gradient RVE on a micropolar element, micropolar RVEs on a second-gradient element),
/// a classical element, NaN and non-positive values, an unknown method.
#[test]
fn bad_input_exits_2_naming_the_key() {
    for (set, key) in [
        (
            "rve.order=\"gradient\"",
            "key `mesh.element`: \"Q4/Q4\" is not a second-gradient element, but rve.order = \"gradient\"",
        ),
        (
            "mesh.element=\"Q9F5L1\"",
            "key `mesh.element`: \"Q9F5L1\" is not a micropolar element",
        ),
        ("mesh.element=\"Q4\"", "mesh.element"),
        ("loading.top_displacement=nan", "loading.top_displacement"),
        ("geometry.width=-1.0", "geometry.width"),
        ("imperfection.factor=nan", "imperfection.factor"),
        ("solver.event_tolerance=0.9", "solver.event_tolerance"),
        ("solver.method=\"dynamic\"", "solver.method"),
        ("rve.size=2", "rve.size"),
        ("solver.bogus=1", "bogus"),
    ] {
        let (code, err, _, _) = run("bad", &["--set", set]);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(
            err.contains(key),
            "{set}: message does not name {key}: {err}"
        );
    }
}

/// FE² with interface-bonded RVEs (`rve.cohesion = "interface"`): the default scene with its
/// `[rve.beam]` table replaced by the `[rve.interface]` of `scenes/rve_interface.toml`, on a
/// 2 × 4 mesh with RVE_5, 60 steps to λ = 3. It ends with exit 0 (or a clean exit 3 with
/// `stopped_by = "failure: …"`); the summary is finite, the interfaces soften — the final
/// secant stiffness of the load–displacement curve is below that of the first step — and
/// interfaces detach ((5.16), one event at a time inside the RVE solves; measured 87 of 1120
/// at 20 of the 32 Gauss points), so the detachment path runs inside the macro Newton.
#[test]
fn interface_bonded_rves_run_in_fe2() {
    let probe = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/rve_interface.toml"),
    )
    .unwrap();
    let (i, j) = section(&probe, "[rve.interface]");
    let (_dir, path) = default_with_cohesion("fe2_interface", "interface", &probe[i..j]);
    let mut args = vec![path.as_str()];
    for set in [
        "mesh.nx=2",
        "mesh.ny=4",
        "rve.size=5",
        "run.max_steps=60",
        "solver.max_load_factor=3.0",
        "output.vtk=false",
    ] {
        args.extend(["--set", set]);
    }
    let mut args1 = args.clone();
    args.extend(["--set", "run.threads=2"]);
    args1.extend(["--set", "run.threads=1"]);
    let (code, err, s, _out) = run("fe2_interface", &args);
    assert!(code == 0 || code == 3, "exit {code}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    if code == 3 {
        let why = s["stopped_by"].as_str().unwrap();
        assert!(why.starts_with("failure: "), "{why}");
    }
    let (peak, last) = (f(&s, "peak_force"), f(&s, "final_force"));
    assert!(peak.is_finite() && last.is_finite() && peak > 0.0);
    assert!(s["counts"]["bonds"].as_u64().unwrap() > 0);
    let xs = curve(&s, "x");
    let ys = curve(&s, "y");
    assert!(xs.len() >= 3 && xs.iter().chain(&ys).all(|v| v.is_finite()));
    let (first, end) = (ys[1] / xs[1], ys[ys.len() - 1] / xs[xs.len() - 1]);
    eprintln!(
        "interface FE²: exit {code}, peak {peak:.4} kN, final {last:.4} kN, secant {first:.4} → {end:.4}"
    );
    assert!(
        end < 0.99 * first,
        "the interfaces soften: secant {first} → {end}"
    );
    let detached = s["counts"]["broken_bonds"].as_u64().unwrap();
    assert!(detached > 0, "no interface detached");
    assert!(f(&s, "damaged_gauss_points") > 0.0);
    // Softening and detachment inside the RVE solves do not depend on the thread count.
    let (code1, err1, s1, _out1) = run("fe2_interface_1thread", &args1);
    assert_eq!(code1, code, "{err1}");
    assert_eq!(curve(&s1, "y"), ys, "1 and 2 threads differ");
    assert_eq!(s1["counts"]["broken_bonds"], s["counts"]["broken_bonds"]);
}

/// A snapshot point outside the specimen is exit 2 naming `output.snapshots` (it used to be
/// mapped silently to the nearest Gauss point).
#[test]
fn a_snapshot_outside_the_specimen_is_exit_2() {
    let (code, err, sum, _) = run(
        "snapshot-outside",
        &["--set", "output.snapshots=[[100.0, 100.0]]"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("key `output.snapshots`") && err.contains("outside the specimen"),
        "{err}"
    );
    assert!(sum.is_null());
}

/// Hard case: stiff contacts (E_p = 100), `compression = "full"`, confinement 10, φ_max 1°. After
/// load step 114 the re-equilibration's residual alternated with period two (2.58e-6, 2.63e-6)
/// and the run stopped with exit 3: one RVE (element 65, Gauss point 0; the failure report's
/// linearization check put all of the departure there) holds two equilibria at the macro
/// strain of the iterates, and its solve from the committed state landed on one or the other
/// depending on the strain (probed along the last Newton step: a parallel branch beyond 0.375 of
/// it, stress offset 7e-5). The macro solver now retries such an attempt once with the RVEs
/// followed along the path from the committed state in four substeps
/// (`Material::set_path_following`), and the run goes on past step 114 — to its 400-step limit,
/// measured (61 s on 2 threads). Checked here to step 120, on 1 and 2 threads, bitwise alike.
#[test]
fn a_bistable_rve_is_followed_along_the_path_and_the_run_goes_on() {
    let mut curves = Vec::new();
    for threads in ["run.threads=1", "run.threads=2"] {
        let mut args = Vec::new();
        for kv in [
            "rve.beam.compression=\"full\"",
            "loading.confinement=10",
            "rve.beam.phi_max_deg=1.0",
            "rve.contact.E_p=100",
            "run.max_steps=120",
            "output.vtk=false",
            threads,
        ] {
            args.push("--set");
            args.push(kv);
        }
        let (code, err, s, _) = run("bistable", &args);
        assert_eq!(code, 0, "{err}");
        assert_eq!(s["stopped_by"], "max_steps", "{}", s["stopped_by"]);
        assert_eq!(s["steps"].as_array().unwrap().len(), 120);
        let st = &s["rve_statistics"];
        let retries = st["path_following_retries"].as_u64().unwrap();
        assert!(
            retries >= 1 && st["path_following_evaluations"].as_u64().unwrap() > 0,
            "{st}"
        );
        let last = &s["steps"].as_array().unwrap()[119];
        assert_eq!(
            last["path_following_retries"].as_u64(),
            Some(retries),
            "{last}"
        );
        let notes = s["notes"].to_string();
        assert!(
            notes.contains("were retried with the RVEs solved along the path"),
            "{notes}"
        );
        curves.push((s["curve"].clone(), s["results"].clone()));
    }
    assert_eq!(curves[0], curves[1], "the run depends on the thread count");
}
