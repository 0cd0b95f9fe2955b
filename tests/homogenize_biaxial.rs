//! The homogenization study of seed sect. 8.5.1 on `scenes/biaxial_dense.toml`: one run, every
//! assertion on its summary.json and its VTK frames.
//!
//! The run is the scene file itself — 40 × 64 cm, 2560 particles, the seed's material, side
//! pressure and platen speed — with Δt = 2e-6 s instead of 1e-6 s (velocity Verlet is stable to
//! ≈ 4e-6 s on this sample; the stress–strain curves agree to plotting accuracy, see
//! `dem_localization.rs`) and the end strain 5 % instead of 6 % (the first band has formed at
//! 3.5–4 %). `[homogenization] rve_sizes = [5, 9, 19], every = 1000`: 1620 base particles at
//! ≥ 5 cm inside the sample, 4860 RVEs per evaluation, 42 evaluations. About 42 000 steps:
//! ≈ 100 s of CPU on this machine (2–4 min of wall time when the machine is shared).
//!
//! Asserted (reference: seed figs. 8.7, 8.10, 8.12, 8.13, 8.16; tolerances from the seed's
//! statements, margins stated):
//!
//! 1. fig. 8.7 (a): without the volume adjustment the sample means ⟨⟨T22⟩⟩ of the three sizes
//!    differ, ordered RVE_5 > RVE_9 > RVE_19 > the specimen at the peak, RVE_5's peak 10–30 %
//!    over RVE_19's (the seed: about 20 %);
//! 2. fig. 8.7 (b): with it (the factor 1 + Δr/r of (8.36) measured on each RVE's contacts)
//!    they agree with one another and with the specimen's stress from the wall contacts within
//!    3 % at every output from 0.5 % strain on, through the peak and after it, T11 as well;
//! 3. fig. 8.10: the spread (standard deviation) of T22^i/⟨⟨T22⟩⟩ over the RVEs on the
//!    vertical mid-line falls as the RVE grows, before localization (stage a) and at the peak;
//! 4. figs. 8.12–8.13, after localization, from the VTK frames of every output
//!    (`output.vtk_every = 1000`). Populations, by rule, at each output from b2 (halfway
//!    between the peak and the end) to c, where the first band is well developed:
//!    * the band's centre line: the straight line (angle 15°–165°, 1° apart; offsets 0.25 cm
//!      apart) along which the mean particle-rotation increment since stage a, |φ − φ_a|, of
//!      the base particles within 1 cm of it (current positions) is largest; a second band the
//!      same way among the bases more than 6 cm from the first (measured: the first band at
//!      38–43°, the conjugate one at 126–130° or a parallel one at 69°);
//!    * **inside**: the bases within 1 cm of the first band's centre line (41–48 of them);
//!    * **outside**: the bases farther than 11 cm (the RVE_19 radius 10 cm + 1) from both
//!      lines, so that not even their RVE_19 reaches a band centre (570–740 of them).
//!
//!    Asserted on the means over the window (b2…c) of the population means: RVE_5 inside
//!    against outside, |⟨M̄⟩| ≥ 1.4× (measured 1.6), its change since stage a ≥ 2.2× (2.7),
//!    |T12 − T21| ≥ 1.4× (1.8), its change ≥ 2.2× (3.1); RVE_19 inside at most a third of
//!    RVE_5 inside (measured 0.26 for |⟨M̄⟩|, 0.16 for the asymmetry) and no band effect
//!    (inside/outside < 1.3 and < 1.5: measured 1.0 and 1.1); at stage a the same populations
//!    alike (ratios within 0.75–1.33: 0.88, 1.12); the band rotates (its mean |Δφ| ≥ 4× the
//!    outside's: 0.23–0.39 against 0.03–0.05 rad).
//!
//!    The seed's "≥ 5×" (single RVEs in fig. 8.12, where the outside one shows "no couple
//!    stresses") is *not* met, and cannot be with (8.25)₂ on this packing: outside any band an
//!    RVE_5 carries a structural couple stress. Even a perfectly uniform stress, no
//!    particle-scale fluctuation and no micropolar effect at all, gives an RVE_5 of this
//!    Voronoi packing |⟨M̄⟩| ≈ 0.043 |σ| d̄ through the reduction of the contact forces to the
//!    centres (fig. 8.3), because its boundary particles' outward contacts do not sit
//!    symmetrically about their centres (micro_dem `homogenize_couple_stress.rs`; zero for a
//!    centrally symmetric RVE, falling with the RVE size: 0.026 for RVE_9, 0.017 for RVE_19).
//!    Measured here outside: 0.037 |⟨⟨T⟩⟩| d̄ before localization and 0.050 after it (asserted
//!    within 30 % of 0.043, and below 0.07): ≈ 0.086 kN/cm at |⟨⟨T⟩⟩| ≈ 2 kN/cm². The band
//!    adds about √(0.137² − 0.086²) ≈ 0.11 kN/cm on top, so the ratio is ≈ 1.6; 5× would need
//!    a band couple stress of ≈ 0.43 kN/cm, four times what the band carries. The earlier
//!    version of this test measured 2.4 (4.7 for the change) with the top 5 % of the bases by
//!    shear strain as "inside": a population selected on a correlated variable.
//!    Couple stresses are referred to the centroid of the RVE polygon (micro_dem
//!    `micropolar` module doc); about the base particle, as before, the ratio was 1.7;
//! 5. figs. 8.16–8.17: the volume term (8.39) does not change the asymmetry of RVE_5 in the
//!    band: the mean |T12 − T21| of the complete stress T − T^vol (fig. 8.17) is within 10 % of
//!    that of T (fig. 8.13), window means of the band population. Printed: the volume term's
//!    own mean |T^vol_12 − T^vol_21| against the mean |T12 − T21| (fig. 8.16; it fluctuates
//!    about zero, so its part of the sum is smaller than its size).

mod homogenize_common;

use homogenize_common::{Frame, pvd};
use micro_dem::homogenize::locate::{BandRule, locate_bands, mean};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn series(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

#[test]
fn biaxial_dense_homogenization_study() {
    // `FEDEM_HZ_BIAXIAL_DIR=dir` keeps the run in `dir` and reuses it when it is there (for
    // working on the assertions); by default the run goes to a fresh temporary folder.
    let keep = std::env::var_os("FEDEM_HZ_BIAXIAL_DIR").map(std::path::PathBuf::from);
    let out = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("fedem-hz-biaxial-{}", std::process::id()))
    });
    if keep.is_none() || !out.join("summary.json").exists() {
        run(&out);
    }
    check(&out);
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&out);
    }
}

fn run(out: &Path) {
    let _ = std::fs::remove_dir_all(out);
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/biaxial_dense.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_fedem"))
        .args([
            "dem",
            &scene.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--set",
            "time.dt=2e-6",
            "--set",
            "biaxial.max_strain=0.05",
            "--set",
            "output.vtk_every=1000",
            "--set",
            "output.contacts=false",
            "--set",
            "homogenization={rve_sizes=[5, 9, 19], every=1000}",
        ])
        .env("FEDEM_PROGRESS", "0")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn check(out: &Path) {
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["stopped_by"], "completed");
    let h = &s["results"]["homogenization"];
    let sizes = ["RVE_5", "RVE_9", "RVE_19"];
    for z in sizes {
        println!(
            "{z}: mean members {:.1}, mean boundary particles {:.1}, V1/V2 {:.3}",
            f(&h["realized"][z]["mean_members"]),
            f(&h["realized"][z]["mean_boundary_particles"]),
            f(&h["realized"][z]["mean_V1_over_V2"])
        );
    }
    let hist = &h["history"];
    let nominal22 = series(&hist["nominal_T22"]);
    let nominal11 = series(&hist["nominal_T11"]);
    let stage = |k: &str| h["stages"][k]["output"].as_u64().unwrap() as usize;
    let (a, b, b2, c) = (stage("a"), stage("b"), stage("b2"), stage("c"));
    println!(
        "stages: a {a} (ε = {:.4}), b {b} (ε = {:.4}), b2 {b2}, c {c}",
        f(&h["stages"]["a"]["nominal_strain"]),
        f(&h["stages"]["b"]["nominal_strain"])
    );

    // 1. Without the adjustment (fig. 8.7 (a)).
    let peak_unadj: Vec<f64> = sizes
        .iter()
        .map(|z| -series(&hist["mean_T22_unadjusted"][z])[b])
        .collect();
    let peak_nom = -nominal22[b];
    println!("peak −T22: specimen {peak_nom:.4}, unadjusted {peak_unadj:.4?}");
    assert!(
        peak_unadj[0] > peak_unadj[1] && peak_unadj[1] > peak_unadj[2] && peak_unadj[2] > peak_nom
    );
    let over = peak_unadj[0] / peak_unadj[2] - 1.0;
    assert!(
        (0.1..=0.3).contains(&over),
        "RVE_5 over RVE_19 by {over:.3}"
    );

    // 2. With the adjustment (fig. 8.7 (b)): within 3 % of one another and of the specimen,
    // from 0.5 % strain on (before, in the hold and ramp of the first 4 ms, the side pressure
    // and the platens' start travel through the sample as waves and the interior lags the
    // walls).
    let strain = series(&hist["nominal_strain"]);
    let mut worst: f64 = 0.0;
    for z in sizes {
        let t22 = series(&hist["mean_T22"][z]);
        let t11 = series(&hist["mean_T11"][z]);
        for k in 0..nominal22.len() {
            if strain[k] >= 0.005 {
                let e22 = (t22[k] / nominal22[k] - 1.0).abs();
                let e11 = (t11[k] / nominal11[k] - 1.0).abs();
                worst = worst.max(e22.max(e11));
                assert!(
                    e22 <= 0.03 && e11 <= 0.03,
                    "{z} output {k}: T22 off by {e22:.4}, T11 by {e11:.4}"
                );
            }
        }
    }
    println!("adjusted: largest relative deviation from the specimen {worst:.4}");

    // 3. Fluctuations along the mid-line fall with the RVE size (fig. 8.10).
    for st in ["a", "b"] {
        let sp: Vec<f64> = sizes
            .iter()
            .map(|z| f(&h["profile"]["spread_T22_ratio"][z][st]))
            .collect();
        println!("mid-line spread of T22^i/<<T22>> at {st}: {sp:.4?}");
        assert!(sp[0] > sp[1] && sp[1] > sp[2], "stage {st}: {sp:?}");
    }
    assert!(h["profile"]["rves"].as_u64().unwrap() >= 40);

    // 4. Couple stresses and asymmetry inside and outside the band (figs. 8.12–8.13).
    band_study(out, &s);

    // 5. The volume term (fig. 8.16).
    let band = &h["band"];
    let g = |z: &str, pop: &str, key: &str| f(&band[z][pop][key]);
    let vol = g("RVE_5", "band", "abs_asymmetry_volume_term_post");
    let asym = g("RVE_5", "band", "abs_asymmetry_post");
    let complete = g("RVE_5", "band", "abs_asymmetry_complete_post");
    let change = (complete - asym).abs() / asym;
    println!(
        "RVE_5 band after localization: |T12 − T21| {asym:.4}, of the complete stress T − T^vol {complete:.4} (change {change:.3}), volume term alone {vol:.4} ({:.3} of the asymmetry)",
        vol / asym
    );
    assert!(
        change <= 0.1,
        "the volume term changes the asymmetry by {change:.3}: {asym:.4} → {complete:.4}"
    );

    // Timing of the passes (reported; the bench measures it properly).
    println!(
        "homogenization pass {:.3} s (median) vs DEM step {:.2e} s",
        f(&h["timing"]["pass_s_median"]),
        f(&h["timing"]["dem_step_s_median"])
    );
    for p in [
        "hz_mean_T22.png",
        "hz_fluctuation_a.png",
        "hz_couple_stress_history.png",
    ] {
        assert!(out.join(p).exists(), "{p}");
    }
}

/// Item 4 of the module doc, from the VTK frames of every output (module doc for the rules).
fn band_study(out: &Path, s: &Value) {
    let h = &s["results"]["homogenization"];
    let stage = |k: &str| h["stages"][k]["output"].as_u64().unwrap() as usize;
    let (a, b2, c) = (stage("a"), stage("b2"), stage("c"));
    let hz = pvd(&out.join("homogenization.pvd"));
    let parts = pvd(&out.join("particles.pvd"));
    let steps = h["history"]["step"].as_array().unwrap().len();
    assert_eq!(hz.len(), steps, "one homogenization frame per output");
    let frame_at = |t: f64| {
        let (_, f) = parts
            .iter()
            .find(|(tp, _)| (tp - t).abs() <= 1e-9)
            .unwrap_or_else(|| panic!("no particle frame at t = {t}"));
        Frame::read(f)
    };
    let hf: Vec<Frame> = hz.iter().map(|(_, f)| Frame::read(f)).collect();
    let base: Vec<usize> = hf[0].comp("base", 0).iter().map(|&b| b as usize).collect();
    let rotation = |o: usize| -> Vec<f64> {
        let p = frame_at(hz[o].0);
        let r = p.comp("rotation", 0);
        base.iter().map(|&b| r[b]).collect()
    };
    let phi_a = rotation(a);
    let m = |o: usize, z: &str| -> Vec<[f64; 2]> {
        let (x, y) = (
            hf[o].comp(&format!("{z}_M"), 0),
            hf[o].comp(&format!("{z}_M"), 1),
        );
        x.into_iter().zip(y).map(|(x, y)| [x, y]).collect()
    };
    let asym = |o: usize, z: &str| -> Vec<f64> {
        let t = format!("{z}_T");
        let (t12, t21) = (hf[o].comp(&t, 1), hf[o].comp(&t, 2));
        t12.iter().zip(&t21).map(|(a, b)| a - b).collect()
    };
    let norm = |v: [f64; 2]| v[0].hypot(v[1]);
    let sizes = ["RVE_5", "RVE_19"];
    // Per size: window sums of the population means of |M|, |ΔM|, |A|, |ΔA|, inside and outside.
    let mut sums = [[0.0f64; 8]; 2];
    let mut windows = 0.0;
    let (mut inside_c, mut outside_c) = (Vec::new(), Vec::new());
    for (o, frame) in hf.iter().enumerate().take(c + 1).skip(b2) {
        let x = frame.xy();
        let phi = rotation(o);
        let field: Vec<f64> = phi.iter().zip(&phi_a).map(|(p, q)| (p - q).abs()).collect();
        // The rule (module doc) is `micro_dem::homogenize::locate`'s default, the driver's.
        let bands = locate_bands(&x, &field, &BandRule::default()).expect("a band");
        let (l1, l2) = (bands.first, bands.second.expect("a second band"));
        let (inside, outside) = (bands.inside, bands.outside);
        println!(
            "output {o}: band 1 at {:.0}° (mean |Δφ| {:.3}), band 2 at {:.0}° ({:.3}); {} bases inside, {} outside, mean |Δφ| outside {:.3}",
            l1.theta_deg,
            l1.score,
            l2.theta_deg,
            l2.score,
            inside.len(),
            outside.len(),
            mean(outside.iter().map(|&i| field[i]))
        );
        assert!(inside.len() >= 20 && outside.len() >= 200);
        // The band is a shear band: its particles rotate several times more than the outside.
        assert!(l1.score >= 4.0 * mean(outside.iter().map(|&i| field[i])));
        for (k, z) in sizes.iter().enumerate() {
            let (mo, ma) = (m(o, z), m(a, z));
            let (ao, aa) = (asym(o, z), asym(a, z));
            let q: [&dyn Fn(usize) -> f64; 4] = [
                &|i| norm(mo[i]),
                &|i| norm([mo[i][0] - ma[i][0], mo[i][1] - ma[i][1]]),
                &|i| ao[i].abs(),
                &|i| (ao[i] - aa[i]).abs(),
            ];
            for (j, f) in q.iter().enumerate() {
                sums[k][2 * j] += mean(inside.iter().map(|&i| f(i)));
                sums[k][2 * j + 1] += mean(outside.iter().map(|&i| f(i)));
            }
        }
        windows += 1.0;
        if o == c {
            (inside_c, outside_c) = (inside, outside);
        }
    }
    let w: Vec<[f64; 8]> = sums.iter().map(|r| r.map(|v| v / windows)).collect();
    for (k, z) in sizes.iter().enumerate() {
        println!(
            "{z} after localization (window means): |M| inside {:.4} outside {:.4} kN/cm (ratio {:.2}), change since a ratio {:.2}; |T12 − T21| inside {:.4} outside {:.4} kN/cm² (ratio {:.2}), change ratio {:.2}",
            w[k][0],
            w[k][1],
            w[k][0] / w[k][1],
            w[k][2] / w[k][3],
            w[k][4],
            w[k][5],
            w[k][4] / w[k][5],
            w[k][6] / w[k][7]
        );
    }
    let r5 = &w[0];
    let r19 = &w[1];
    // RVE_5 in the band against outside. Margins: the values printed by the run this test was
    // written on were 1.7 (|M|), 2.8 (its change), 1.8 (|A|), 3.0 (its change); the bounds lie
    // about 20 % below them.
    assert!(
        r5[0] >= 1.4 * r5[1],
        "RVE_5 |M| inside/outside {:.2}",
        r5[0] / r5[1]
    );
    assert!(
        r5[2] >= 2.2 * r5[3],
        "RVE_5 |ΔM| inside/outside {:.2}",
        r5[2] / r5[3]
    );
    assert!(
        r5[4] >= 1.4 * r5[5],
        "RVE_5 |A| inside/outside {:.2}",
        r5[4] / r5[5]
    );
    assert!(
        r5[6] >= 2.2 * r5[7],
        "RVE_5 |ΔA| inside/outside {:.2}",
        r5[6] / r5[7]
    );
    // Fig. 8.12–8.13 (a): RVE_19 in the band at most a third of RVE_5, and no band effect.
    assert!(
        r19[0] <= r5[0] / 3.0,
        "RVE_19/RVE_5 |M| {:.2}",
        r19[0] / r5[0]
    );
    assert!(
        r19[4] <= r5[4] / 3.0,
        "RVE_19/RVE_5 |A| {:.2}",
        r19[4] / r5[4]
    );
    assert!(r19[0] < 1.3 * r19[1] && r19[4] < 1.5 * r19[5]);
    // Before localization (stage a) the same two populations are alike.
    let m5a = m(a, "RVE_5");
    let a5a = asym(a, "RVE_5");
    let before_m = mean(inside_c.iter().map(|&i| norm(m5a[i])))
        / mean(outside_c.iter().map(|&i| norm(m5a[i])));
    let before_a = mean(inside_c.iter().map(|&i| a5a[i].abs()))
        / mean(outside_c.iter().map(|&i| a5a[i].abs()));
    println!("stage a, the same populations: |M| ratio {before_m:.2}, |A| ratio {before_a:.2}");
    assert!((0.75..=1.33).contains(&before_m) && (0.75..=1.33).contains(&before_a));
    // The outside couple stress is structural: before localization it is the fraction of
    // |T| d̄ that a perfectly uniform stress gives on this packing through the reduction to the
    // centres (micro_dem's homogenize_couple_stress.rs: 0.043 for RVE_5), within 30 %; after
    // it the outside has rearranged a little (|Δφ| ≈ 0.03 rad) and the fraction has grown by
    // about a third, still below 0.07.
    let d = f(&h["mean_particle_size_cm"]);
    let t_norm = |o: usize| {
        let g = |k: &str| series(&h["history"][k]["RVE_5"])[o];
        [g("mean_T11"), g("mean_T12"), g("mean_T21"), g("mean_T22")]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
    };
    let frac = |o: usize| {
        let mo = m(o, "RVE_5");
        mean(outside_c.iter().map(|&i| norm(mo[i]))) / (t_norm(o) * d)
    };
    let (fa, fc) = (frac(a), frac(c));
    println!("outside RVE_5: |M| / (|<<T>>| d) = {fa:.4} at stage a, {fc:.4} at c");
    assert!((0.7 * 0.043..=1.3 * 0.043).contains(&fa), "stage a: {fa}");
    assert!((0.7 * 0.043..=0.07).contains(&fc), "stage c: {fc}");
}
