//! Shared helpers of the cohesion tests: run `fedem dem` on a shipped scene with overrides,
//! read its summary and CSV outputs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
        .display()
        .to_string()
}

/// A fresh output directory of this test process; unique per call (a counter), so that
/// tests running in parallel threads never share one.
pub fn tmp(tag: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("fedem-cohesion-{}-{tag}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `fedem dem <scene> --out <out> --set …` (progress bars off).
pub fn fedem_dem(scene_name: &str, out: &Path, set: &[&str]) -> Output {
    let s = scene(scene_name);
    let o = out.display().to_string();
    let mut args = vec!["dem", s.as_str(), "--out", o.as_str()];
    for e in set {
        args.push("--set");
        args.push(e);
    }
    Command::new(env!("CARGO_BIN_EXE_fedem"))
        .args(&args)
        .env("FEDEM_PROGRESS", "0")
        .output()
        .unwrap()
}

/// Runs and requires success; returns the output folder.
pub fn run_ok(scene_name: &str, tag: &str, set: &[&str]) -> PathBuf {
    let out = tmp(tag);
    let o = fedem_dem(scene_name, &out, set);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{scene_name} {set:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The columns of a CSV output by header name.
pub fn csv(dir: &Path, name: &str) -> std::collections::HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(dir.join(name)).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.to_string())
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); head.len()];
    for l in lines {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.push(v.parse().unwrap());
        }
    }
    head.into_iter().zip(cols).collect()
}

/// On the descending branch after the peak of `y`, the abscissa where `y` first falls to
/// `level` (linear interpolation), if it does.
pub fn descending_at(x: &[f64], y: &[f64], level: f64) -> Option<f64> {
    let k = (0..y.len()).max_by(|&a, &b| y[a].total_cmp(&y[b]))?;
    (k..y.len().saturating_sub(1)).find_map(|i| {
        (y[i] >= level && level >= y[i + 1]).then(|| {
            let t = if y[i] > y[i + 1] {
                (y[i] - level) / (y[i] - y[i + 1])
            } else {
                0.0
            };
            x[i] + t * (x[i + 1] - x[i])
        })
    })
}

pub fn f64_of(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number: {x}"))
}
