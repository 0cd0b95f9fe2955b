//! Gradient averages across a crack (seed sect. 9.5, figs. 9.4–9.5) on
//! `scenes/notched_tension_beam` (40 × 64 cm, 2559 particles, V-notch mid-right) with
//! `[homogenization] rve_sizes = [5, 9], orders = [1, 3], every = 250` and a VTK frame per
//! evaluation, run until the crack has crossed the specimen (`tension.stop_below = 0.3`,
//! ≈ 18 000 steps).
//!
//! Rules, all from the data of the run:
//! * **The profile line** (fig. 9.4: "a vertical line ... between the center and the right
//!   border of the valid base particles"): among the vertical lines x₀ (0.5 cm apart) between
//!   the centre and the right border of the base particles, the one where the crack is most
//!   nearly horizontal: the smallest vertical spread (max − min y) of the broken bonds within
//!   2 cm of x₀ (at least 3 of them); the crack crosses it at y_c, the mean y of those bonds.
//!   (Measured: x₀ = 30.5 cm, spread 0.4 cm, y_c = 32.0 cm. At the centre, x = 20 cm, where
//!   the previous version of this test looked, the crack branches and its bonds spread over
//!   y ≈ 27–34 cm: a vertical line there cuts two cracks, and |G| has no clean profile.)
//! * **The RVEs**: the base particles within half a spacing of x₀ in the reference
//!   configuration, by their reference y (about one per cm).
//! * **The state** ("short after localization onset"): the first output at which the crack
//!   tip (the smallest x of the bonds broken so far; the crack runs from the notch leftwards)
//!   lies one RVE_9 diameter (10 cm) beyond x₀, so that the RVEs on the line see an open crack
//!   and not the crack tip. (One output earlier, 30 µs after the last bond at the line broke,
//!   the opening is still small and the mixed components ∂²u₂/∂x∂y, ∂²u₁/∂y² of the tip field
//!   fill the minimum of |G| at the crack.)
//!
//! Asserted at that state, for the cubic fit (as the seed), RVE_9 and RVE_5:
//! 1. |⟨F⟩ − I| has its maximum within 1.5 cm of y_c (one peak at the crack, fig. 9.4 (a));
//! 2. |⟨G⟩| (the full norm, all 8 components) has one maximum on each side of the crack within
//!    the RVE's circle radius + 1.5 cm of y_c, each at least 5× the median of |⟨G⟩| along the
//!    line farther away (measured: 66× for RVE_9); the lowest |⟨G⟩| between the two peaks lies
//!    within 1.5 cm of y_c and is at most 30 % (RVE_9; measured 16 %) or 75 % (RVE_5; measured
//!    54 %) of the lower peak (fig. 9.4 (b)). RVE_9's circle spans about ten RVEs of the line
//!    across the crack zone, RVE_5's only about four, hence its shallower minimum. The profile
//!    is carried by the crack-normal component G₂₂₂ = ∂²u₂/∂y², which changes sign at the
//!    crack (printed);
//! 3. fig. 9.5, per RVE: before the crack (stage a, half the peak strain) both the largest and
//!    the mean |⟨w̃⟩| over all RVEs are smaller for the cubic fit than for the linear one;
//!    after it, the mean over all RVEs is (measured for RVE_9: 7.9e-3 against 1.3e-2 cm); and
//!    in every fourth frame and every RVE the RMS residual of the cubic fit is at most the
//!    linear fit's (nested least squares: exact, to round-off).
//!
//! Reported, not asserted: after the crack has opened, the *largest* |⟨w̃⟩| over the RVEs
//! (those cut by the crack) is of the order of the opening for both orders and larger for the
//! cubic one (0.35 against 0.33 cm for RVE_9): |w̃| is the fitted constant of (9.4), not the
//! residual; the jump is fitted by neither polynomial, and the higher order moves the constant
//! rather than removing it. The residual RMS, which (9.5) minimizes, falls with the order there
//! too.

mod homogenize_common;

use homogenize_common::{Frame, pvd};
use micro_dem::homogenize::locate::{CrackRule, crack_line, crack_tip, mean, output_after_tip};
use std::path::Path;
use std::process::Command;

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|s| s.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

#[test]
fn gradient_averages_across_the_crack() {
    let keep = std::env::var_os("FEDEM_HZ_NOTCHED_DIR").map(std::path::PathBuf::from);
    let out = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("fedem-hz-notched-{}", std::process::id()))
    });
    if keep.is_none() || !out.join("summary.json").exists() {
        let _ = std::fs::remove_dir_all(&out);
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/notched_tension_beam.toml");
        let o = Command::new(env!("CARGO_BIN_EXE_fedem"))
            .args([
                "dem",
                scene.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--set", "homogenization.rve_sizes=[5, 9]"])
            .args(["--set", "homogenization.orders=[1, 3]"])
            .args(["--set", "homogenization.every=250"])
            .args(["--set", "output.vtk_every=250"])
            .args(["--set", "tension.stop_below=0.3"])
            .args(["--set", "output.png=false"])
            .env("FEDEM_PROGRESS", "0")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    check(&out);
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&out);
    }
}

fn check(out: &Path) {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["stopped_by"], "completed",
        "{}",
        summary["stopped_by"]
    );
    let h = &summary["results"]["homogenization"];
    let frames = pvd(&out.join("homogenization.pvd"));
    let first = Frame::read(&frames[0].1);
    let base: Vec<usize> = first.comp("base", 0).iter().map(|&b| b as usize).collect();
    let x0s = first.xy();

    // The profile line and the crack's crossing.
    let (bh, bonds) = csv(&out.join("broken_bonds.csv"));
    let (bt, bx, by) = (col(&bh, "time_s"), col(&bh, "x_mid"), col(&bh, "y_mid"));
    let xmin = x0s.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let xmax = x0s.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    // The rule (module doc) is `micro_dem::homogenize::locate`'s default, the driver's.
    let mids: Vec<[f64; 2]> = bonds.iter().map(|r| [r[bx], r[by]]).collect();
    let line = crack_line(&mids, 0.5 * (xmin + xmax), xmax, &CrackRule::default())
        .expect("the crack crosses the right half of the base particles");
    let (x0, spread, yc) = (line.x0, line.spread, line.y_c);
    println!(
        "profile line x0 = {x0:.1} cm (bases at x ∈ [{xmin:.1}, {xmax:.1}]): crack at y = {yc:.2} cm, spread {spread:.2} cm"
    );
    assert!(
        spread <= 2.0,
        "no locally horizontal crack: spread {spread}"
    );
    // The crack runs from the notch (right) to the left: its tip at time t is the smallest x
    // of the bonds broken by then.
    let diameter = 2.0 * f(&h["realized"]["RVE_9"]["radius_cm"]);
    let bt: Vec<f64> = bonds.iter().map(|r| r[bt]).collect();
    let bxs: Vec<f64> = mids.iter().map(|m| m[0]).collect();
    let tip = |t: f64| crack_tip(&bt, &bxs, t);
    let times: Vec<f64> = frames.iter().map(|(t, _)| *t).collect();
    let state = output_after_tip(&times, &bt, &bxs, x0, diameter)
        .expect("an output after the crack tip passed the line");
    println!(
        "state: output {state}, t = {:.5} s, crack tip at x = {:.1} cm",
        frames[state].0,
        tip(frames[state].0)
    );
    let fr = Frame::read(&frames[state].1);

    // The RVEs on the line, by reference y.
    let mut line: Vec<usize> = (0..base.len())
        .filter(|&i| (x0s[i][0] - x0).abs() <= 0.5)
        .collect();
    line.sort_by(|&i, &j| x0s[i][1].total_cmp(&x0s[j][1]));
    assert!(line.len() >= 40, "{} RVEs on the line", line.len());
    let _ = &base;

    let radius = |z: &str| f(&h["realized"][z]["radius_cm"]);
    // Largest minimum between the |G| peaks, as a fraction of the lower peak: RVE_9 spans
    // about 10 RVEs of the line across the crack zone; RVE_5 only about 4, so its minimum is
    // shallower (measured: 16 % and 54 %).
    for (z, depth) in [("RVE_9", 0.3), ("RVE_5", 0.75)] {
        let r = radius(z);
        let hn = |fr: &Frame, i: usize| {
            let t = format!("{z}_order3_F");
            let v = |k| fr.comp(&t, k)[i];
            ((v(0) - 1.0).powi(2) + v(1).powi(2) + v(2).powi(2) + (v(3) - 1.0).powi(2)).sqrt()
        };
        let g = fr.comp(&format!("{z}_order3_G_norm"), 0);
        let g222 = fr.comp(&format!("{z}_order3_G"), 5);
        let y: Vec<f64> = line.iter().map(|&i| x0s[i][1]).collect();
        println!("{z} (radius {r:.2} cm) along x0: y, |F − I|, |G|, |G222|");
        for (k, &i) in line.iter().enumerate() {
            if (y[k] - yc).abs() <= r + 4.0 {
                println!(
                    "  {:6.2} {:9.4} {:9.4} {:9.4}",
                    y[k],
                    hn(&fr, i),
                    g[i],
                    g222[i].abs()
                );
            }
        }
        // 1. One peak of |F − I| at the crack.
        let kmax = (0..line.len())
            .max_by(|&a, &b| hn(&fr, line[a]).total_cmp(&hn(&fr, line[b])))
            .unwrap();
        assert!(
            (y[kmax] - yc).abs() <= 1.5,
            "{z}: max |F − I| at y = {:.2}, crack at {yc:.2}",
            y[kmax]
        );
        // 2. Two |G| peaks beside the crack, a minimum at it.
        let zone = r + 1.5;
        let gk = |k: usize| g[line[k]];
        let side = |lo: f64, hi: f64| {
            (0..line.len())
                .filter(|&k| y[k] > lo && y[k] < hi)
                .max_by(|&a, &b| gk(a).total_cmp(&gk(b)))
                .unwrap()
        };
        let (p_lo, p_hi) = (side(yc - zone, yc), side(yc, yc + zone));
        let far: Vec<f64> = (0..line.len())
            .filter(|&k| (y[k] - yc).abs() > zone)
            .map(gk)
            .collect();
        let far_med = median(&far);
        let kmin = (p_lo + 1..p_hi)
            .min_by(|&a, &b| gk(a).total_cmp(&gk(b)))
            .expect("RVEs between the two peaks");
        let lower = gk(p_lo).min(gk(p_hi));
        println!(
            "{z}: |G| peaks {:.4} at y = {:.2} and {:.4} at y = {:.2}, minimum {:.4} at y = {:.2} ({:.0} % of the lower peak), far median {far_med:.4}",
            gk(p_lo),
            y[p_lo],
            gk(p_hi),
            y[p_hi],
            gk(kmin),
            y[kmin],
            100.0 * gk(kmin) / lower
        );
        assert!(lower >= 5.0 * far_med, "{z}: |G| peaks vs far {far_med}");
        assert!(
            (y[kmin] - yc).abs() <= 1.5,
            "{z}: |G| minimum at y = {}",
            y[kmin]
        );
        assert!(gk(kmin) <= depth * lower, "{z}: minimum not pronounced");
    }

    // 3. Fluctuations per RVE.
    let a = h["stages"]["a"]["output"].as_u64().unwrap() as usize;
    for z in ["RVE_9", "RVE_5"] {
        let at = |fr: &Frame, o: u32| fr.comp(&format!("{z}_order{o}_w_norm"), 0);
        let fa = Frame::read(&frames[a].1);
        let (w1, w3) = (at(&fa, 1), at(&fa, 3));
        let mx = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        println!(
            "{z} stage a: |w| linear max {:.3e} mean {:.3e}; cubic max {:.3e} mean {:.3e}",
            mx(&w1),
            mean(w1.iter().copied()),
            mx(&w3),
            mean(w3.iter().copied())
        );
        assert!(mx(&w3) < mx(&w1) && mean(w3.iter().copied()) < mean(w1.iter().copied()));
        let (w1, w3) = (at(&fr, 1), at(&fr, 3));
        println!(
            "{z} after the crack: |w| linear max {:.3e} mean {:.3e}; cubic max {:.3e} mean {:.3e}",
            mx(&w1),
            mean(w1.iter().copied()),
            mx(&w3),
            mean(w3.iter().copied())
        );
        assert!(mean(w3.iter().copied()) < mean(w1.iter().copied()));
    }
    for (_, path) in frames.iter().step_by(4) {
        let fr = Frame::read(path);
        for z in ["RVE_9", "RVE_5"] {
            let r1 = fr.comp(&format!("{z}_order1_dw_rms"), 0);
            let r3 = fr.comp(&format!("{z}_order3_dw_rms"), 0);
            for (a, b) in r1.iter().zip(&r3) {
                assert!(
                    *b <= a * (1.0 + 1e-9) + 1e-14,
                    "{z}: cubic residual {b} > linear {a}"
                );
            }
        }
    }
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}
