//! Determinism of bonded scenes (DESIGN.md): the same scene and seed give bitwise the same
//! particles, broken bonds and summary on 1 and 2 threads — beams (breaking after the step)
//! and interfaces (integration-point history, detachment), with disorder.

mod cohesion_common;
use cohesion_common::*;
use std::path::Path;

fn comparable(dir: &Path) -> serde_json::Value {
    let mut s = summary(dir);
    let o = s.as_object_mut().unwrap();
    for k in [
        "wall_s",
        "throughput",
        "timers_s",
        "threads",
        "command",
        "scene_sha256",
    ] {
        o.remove(k);
    }
    s
}

fn same_on_1_and_2_threads(scene_name: &str, set: &[&str]) {
    let tag = scene_name.trim_end_matches(".toml");
    let mut dirs = Vec::new();
    for t in [1, 2] {
        let th = format!("run.threads={t}");
        let mut s: Vec<&str> = set.to_vec();
        s.push(&th);
        dirs.push(run_ok(scene_name, &format!("det-{tag}-{t}"), &s));
    }
    let s1 = comparable(&dirs[0]);
    assert!(
        s1["counts"]["broken_bonds"].as_u64().unwrap() > 0,
        "the run breaks bonds"
    );
    assert_eq!(
        s1,
        comparable(&dirs[1]),
        "summary differs between 1 and 2 threads"
    );
    for f in [
        "particles_final.csv",
        "broken_bonds.csv",
        "curve.csv",
        "rosettes.csv",
    ] {
        let a = std::fs::read(dirs[0].join(f)).unwrap();
        let b = std::fs::read(dirs[1].join(f)).unwrap();
        assert!(a == b, "{f} differs between 1 and 2 threads");
    }
    for d in dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn beam_compression_is_thread_count_independent() {
    same_on_1_and_2_threads(
        "compression_beam.toml",
        &[
            "specimen.width=12",
            "specimen.height=20",
            "output.png=false",
            // Past the peak but short of the crushing stage: at ε ≈ 8 % the driven rows
            // press fragments into one another until the blow-up guard (overlap > 20 % of a
            // particle) stops the run as a numerical failure.
            "compression.max_strain=0.06",
        ],
    );
}

#[test]
fn interface_tension_with_disorder_is_thread_count_independent() {
    same_on_1_and_2_threads(
        "tension_interface.toml",
        &[
            "specimen.width=14",
            "specimen.height=14",
            "output.png=false",
        ],
    );
}
