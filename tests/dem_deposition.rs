//! Porous samples by deposition (sect. 3.2, fig. 3.3, 3.10, 3.11), through `fedem dem`.

mod cli_common;

use std::path::{Path, PathBuf};

fn run(scene: &str, tag: &str, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let out = std::env::temp_dir().join(format!("fedem-dem-dep-{}-{tag}", std::process::id()));
    let s = cli_common::dem_ok(&cli_common::scene(scene), &out, extra);
    (out, s)
}

fn columns(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines {
        for (c, v) in l.split(',').enumerate() {
            cols[c].push(v.parse().unwrap());
        }
    }
    (header, cols)
}

fn col<'a>(h: &[String], c: &'a [Vec<f64>], name: &str) -> &'a [f64] {
    &c[h.iter().position(|x| x == name).unwrap()]
}

/// E[f²] of the normal distribution with mean (lo + hi)/2 and σ = (hi − lo)/4 truncated to
/// [lo, hi] (the scene's `distribution = "normal"`), by the midpoint rule.
fn truncated_normal_second_moment(lo: f64, hi: f64) -> f64 {
    let (m, s) = (0.5 * (lo + hi), 0.25 * (hi - lo));
    let n = 100_000;
    let (mut w, mut f2) = (0.0, 0.0);
    for k in 0..n {
        let f = lo + (hi - lo) * (k as f64 + 0.5) / n as f64;
        let p = (-0.5 * ((f - m) / s).powi(2)).exp();
        w += p;
        f2 += p * f * f;
    }
    f2 / w
}

/// The box of fig. 3.11 with 10 × 20 particles scaled to 30–60 % and dropped at 100 g (to fit
/// the test budget; times scale with 1/√g): the run ends at rest, every particle is inside the
/// box (up to the contact overlaps, < 1e-3 cm² here), the heap is lower than the dense sample
/// but not lower than its particles packed without pores, the overlap ratio (fig. 3.10) is of
/// the order of the weight-induced strain ρ g h / E_p, and the particle areas are the cell
/// areas (mean 1 cm²) scaled by E[f²].
#[test]
fn box_filling_comes_to_rest_inside_the_box() {
    let (w, h) = (10.0, 20.0);
    let (out, s) = run(
        "box_filling.toml",
        "box",
        &[
            "specimen.width=10",
            "specimen.height=20",
            "specimen.porous.gravity=98100",
            "output.vtk_every=0",
        ],
    );
    assert_eq!(s["stopped_by"], "completed");
    assert_eq!(s["deposition"]["at_rest"], true);
    let ke = s["deposition"]["final_kinetic_energy_over_Mgd"]
        .as_f64()
        .unwrap();
    assert!(ke < 1e-4, "at rest: E_k/(M g d) = {ke}");
    let (hd, c) = columns(&out.join("particles_final.csv"));
    let area = col(&hd, &c, "area");
    let n = area.len();
    assert_eq!(n, 200);
    let total: f64 = area.iter().sum();
    let mean = total / n as f64;
    let ef2 = truncated_normal_second_moment(0.3, 0.6);
    // Sampling error of the mean of f²A over 200 particles: std(f²A) ≲ 0.07 → 0.005; 4σ.
    assert!(
        (mean - ef2).abs() < 0.02,
        "mean area {mean} vs E[f²] = {ef2}"
    );
    let x = col(&hd, &c, "x");
    let y = col(&hd, &c, "y");
    for k in 0..n {
        assert!(
            x[k] > 0.0 && x[k] < w && y[k] > 0.0,
            "particle {k} at ({}, {})",
            x[k],
            y[k]
        );
    }
    let heap = s["results"]["heap_height"].as_f64().unwrap();
    assert!(
        heap < h,
        "the heap ({heap}) is lower than the dense sample ({h})"
    );
    assert!(
        heap > total / w,
        "not lower than without pores: {heap} vs {}",
        total / w
    );
    let ratio = s["results"]["final_overlap_ratio"].as_f64().unwrap();
    // Weight-induced strain at the bottom: ρ g h_heap / E_p (5e-8 · 98100 · 5 / 100 ≈ 2.5e-4).
    let strain = 5e-8 * 98100.0 * heap / 100.0;
    assert!(
        ratio > 0.1 * strain && ratio < 3.0 * strain,
        "{ratio} vs {strain}"
    );
    for f in [
        "grading.csv",
        "grading.png",
        "deposition.csv",
        "deposition.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let (hg, g) = columns(&out.join("grading.csv"));
    let passing = col(&hg, &g, "passing_fraction");
    assert!(passing.windows(2).all(|p| p[1] >= p[0]));
    assert!((passing.last().unwrap() - 1.0).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&out);
}

/// A porous biaxial sample: deposited, at rest, cut at the specimen height, then loaded. The
/// sample that is loaded is the cut one (fewer particles than were deposited, all below the
/// cut before loading), and it has pores.
#[test]
fn porous_biaxial_sample_is_deposited_and_cut() {
    let (out, s) = run(
        "biaxial_porous.toml",
        "bp",
        &[
            "specimen.width=8",
            "specimen.height=10",
            "specimen.porous.gravity=98100",
            "run.max_steps=500",
            "output.vtk_every=0",
            "output.png=false",
        ],
    );
    let d = &s["deposition"];
    assert_eq!(d["at_rest"], true);
    let kept = s["counts"]["particles"].as_u64().unwrap();
    let before = d["particles_before_cut"].as_u64().unwrap();
    assert!(kept < before, "{kept} of {before} kept");
    assert_eq!(d["cut_height"].as_f64(), Some(10.0));
    let h0 = s["results"]["initial_height"].as_f64().unwrap();
    // The top platen sits on the highest vertex of the kept particles, whose centroids are
    // below the cut: at most one particle size above it.
    assert!(h0 > 9.0 && h0 < 11.5, "initial height {h0}");
    let porosity = s["results"]["porosity"].as_f64().unwrap();
    assert!(porosity > 0.05 && porosity < 0.4, "porosity {porosity}");
    let _ = std::fs::remove_dir_all(&out);
}
