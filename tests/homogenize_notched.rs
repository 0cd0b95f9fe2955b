//! Gradient averages across a crack (seed sect. 9.5, fig. 9.4) on `scenes/notched_tension_beam`
//! (40 × 64 cm, 2559 particles, V-notch mid-right) with `[homogenization] rve_sizes = [5],
//! orders = [1, 3]`: RVE_5 on the vertical line x = 20 cm, run until the crack has crossed the
//! specimen (`tension.stop_below = 0.3`, ≈ 18 000 steps).
//!
//! Asserted from `homogenization_profile.csv` and `broken_bonds.csv` at the last output:
//! 1. the crack zone at the line is where the broken bonds within 2.5 cm of x = 20 lie;
//!    the largest |⟨F⟩| of the cubic fit along the line is inside that zone (fig. 9.4: one
//!    peak at the crack);
//! 2. |⟨G⟩| of the cubic fit in the zone is at least 10× its median more than 4 cm (an RVE_5
//!    radius plus a spacing) away from the zone: the second gradient lives at the crack only;
//! 3. before the crack reaches the line (stage b), the cubic fit's max |⟨w̃⟩| over all RVEs
//!    is below the linear fit's.
//!
//! Not asserted, and why: fig. 9.4's two |G| peaks beside a minimum at the crack. Here the
//! crack crosses x = 20 steeply (its broken bonds spread over y ≈ 27–34.5 cm), so the line
//! cuts it over several RVEs and |G| has more than one local minimum in the zone. After the
//! crack opens (stages b2, c) the cubic fit's max |w̃| is *above* the linear fit's (0.52 vs
//! 0.50 cm in the run this test was written on): the opening is a jump that neither polynomial
//! fits, so (9.4)'s fluctuation is dominated by it.

use std::path::Path;
use std::process::Command;

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

#[test]
fn gradient_averages_peak_at_the_crack() {
    let out = std::env::temp_dir().join(format!("fedem-hz-notched-{}", std::process::id()));
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/notched_tension_beam.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_fedem"))
        .args([
            "dem",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--set", "homogenization.rve_sizes=[5]"])
        .args(["--set", "homogenization.orders=[1,3]"])
        .args(["--set", "homogenization.every=2000"])
        .args(["--set", "homogenization.profile_x=20.0"])
        .args(["--set", "tension.stop_below=0.3"])
        .args(["--set", "output.png=false"])
        .env("FEDEM_PROGRESS", "0")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["stopped_by"], "completed",
        "{}",
        summary["stopped_by"]
    );

    // 1. The crack zone at the line.
    let (bh, bonds) = csv(&out.join("broken_bonds.csv"));
    let (bx, by) = (col(&bh, "x_mid"), col(&bh, "y_mid"));
    let ys: Vec<f64> = bonds
        .iter()
        .filter(|r| (num(&r[bx]) - 20.0).abs() < 2.5)
        .map(|r| num(&r[by]))
        .collect();
    assert!(
        ys.len() >= 5,
        "the crack crosses x = 20: {} broken bonds there",
        ys.len()
    );
    let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);

    let (ph, prof) = csv(&out.join("homogenization_profile.csv"));
    let (st, py) = (col(&ph, "stage"), col(&ph, "y"));
    let (f3, g3) = (col(&ph, "F_norm_order3"), col(&ph, "G_norm_order3"));
    let last: Vec<&Vec<String>> = prof.iter().filter(|r| r[st] == "c").collect();
    assert!(last.len() >= 40, "{} RVEs on the line", last.len());
    let peak = last
        .iter()
        .max_by(|a, b| num(&a[f3]).total_cmp(&num(&b[f3])))
        .unwrap();
    let y_peak = num(&peak[py]);
    println!("crack zone at x = 20: y ∈ [{lo:.2}, {hi:.2}] cm; max |F| at y = {y_peak:.2}");
    assert!(
        (lo..=hi).contains(&y_peak),
        "max |F| at y = {y_peak}, crack zone [{lo}, {hi}]"
    );

    // 2. |G| at the crack against far from it.
    let inside: Vec<f64> = last
        .iter()
        .filter(|r| (lo..=hi).contains(&num(&r[py])))
        .map(|r| num(&r[g3]))
        .collect();
    let mut far: Vec<f64> = last
        .iter()
        .filter(|r| {
            let y = num(&r[py]);
            y < lo - 4.0 || y > hi + 4.0
        })
        .map(|r| num(&r[g3]))
        .collect();
    far.sort_by(f64::total_cmp);
    let far_median = far[far.len() / 2];
    let in_max = inside.iter().copied().fold(0.0, f64::max);
    println!("|G| (cubic): max in the zone {in_max:.4}, median far away {far_median:.4} 1/cm");
    assert!(
        in_max >= 10.0 * far_median,
        "|G| in the zone {in_max} vs far {far_median}"
    );

    // 3. The fluctuation of the cubic fit before the crack reaches the line.
    let w = &summary["results"]["homogenization"]["gradient"];
    let at_b = |order: &str| {
        w[order]["RVE_5"]["max_w_mean_at"]["b"]
            .as_f64()
            .unwrap_or_else(|| panic!("{order}: {w}"))
    };
    let (w1, w3) = (at_b("order_1"), at_b("order_3"));
    println!("stage b: max |w| linear {w1:.3e}, cubic {w3:.3e} cm");
    assert!(w3 < w1, "cubic {w3} vs linear {w1}");
    let _ = std::fs::remove_dir_all(&out);
}
