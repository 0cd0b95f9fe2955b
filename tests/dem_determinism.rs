//! Determinism (DESIGN.md): the same scene and seed give bitwise identical particle states and
//! summaries on 1 and 2 threads and in two runs. Only what measures the machine differs:
//! wall time, throughput, stage timers, the thread count and the command line.

mod cli_common;

use std::path::{Path, PathBuf};

fn run(scene: &str, tag: &str, threads: usize, extra: &[&str]) -> PathBuf {
    let out = std::env::temp_dir().join(format!(
        "fedem-dem-det-{}-{tag}-{threads}",
        std::process::id()
    ));
    let sets: Vec<String> = std::iter::once(format!("run.threads={threads}"))
        .chain(extra.iter().map(|e| e.to_string()))
        .collect();
    cli_common::dem_ok(&cli_common::scene(scene), &out, &sets);
    out
}

/// summary.json without the fields that measure the machine. `scene_sha256` hashes the
/// effective scene, which includes `run.threads`: it is compared only between runs with the
/// same thread count.
fn comparable(dir: &Path, with_hash: bool) -> serde_json::Value {
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let o = s.as_object_mut().unwrap();
    for k in ["wall_s", "throughput", "timers_s", "threads", "command"] {
        o.remove(k);
    }
    if !with_hash {
        o.remove("scene_sha256");
    }
    if let Some(d) = o.get_mut("deposition").and_then(|d| d.as_object_mut()) {
        d.remove("wall_s");
    }
    s
}

fn assert_same(a: &Path, b: &Path, same_threads: bool) {
    let (x, y) = (comparable(a, same_threads), comparable(b, same_threads));
    for (k, v) in x.as_object().unwrap() {
        assert_eq!(
            Some(v),
            y.get(k),
            "summary field `{k}` differs: {a:?} vs {b:?}"
        );
    }
    assert_eq!(x, y);
    for f in ["particles_final.csv", "curve.csv"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(x == y, "{f} differs between {a:?} and {b:?}");
    }
}

/// A dense biaxial test of 16 × 26 particles for 1500 steps: several neighbour-list
/// rebuilds, hundreds of contacts per rayon task, walls under pressure. The CSV files are
/// written with 13 significant digits, so equality there and in summary.json (shortest
/// round-trip floats) means bitwise equal states.
#[test]
fn biaxial_is_bitwise_identical_on_1_and_2_threads_and_in_two_runs() {
    let extra = [
        "specimen.width=16",
        "specimen.height=26",
        "run.max_steps=1500",
        "output.png=false",
        "output.contacts=false",
        "biaxial.hold_time=0",
        "biaxial.ramp_time=1e-4",
        "biaxial.velocity=200",
    ];
    let a = run("biaxial_dense.toml", "bx", 1, &extra);
    let b = run("biaxial_dense.toml", "bx", 2, &extra);
    let c = run("biaxial_dense.toml", "bx2", 2, &extra);
    assert_same(&a, &b, false);
    assert_same(&b, &c, true);
    let s = comparable(&a, true);
    assert!(s["neighbour_list_builds"].as_u64().unwrap() >= 2);
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The porous path: random scale factors and rotations, then a deposition under gravity
/// (1000 g so that the heap forms within the 8000 steps; stopped by max_steps).
#[test]
fn deposition_is_bitwise_identical_on_1_and_2_threads() {
    let extra = [
        "specimen.width=12",
        "specimen.height=14",
        "run.max_steps=8000",
        "output.png=false",
        "output.contacts=false",
        "specimen.porous.check_every=100",
        "specimen.porous.gravity=1e6",
    ];
    let a = run("box_filling.toml", "dep", 1, &extra);
    let b = run("box_filling.toml", "dep", 2, &extra);
    assert_same(&a, &b, false);
    let s = comparable(&a, true);
    assert_eq!(s["stopped_by"], "max_steps");
    assert!(
        s["results"]["final_overlap_ratio"].as_f64().unwrap() > 0.0,
        "the particles must be in contact: {}",
        s["results"]
    );
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}
