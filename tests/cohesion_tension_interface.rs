//! `tension_interface` (seed sect. 5.5.2, fig. 5.9): plates 40 cm wide and 10, 20, 30, 40, 64
//! and 72 cm high, interface-bonded, pulled by their end rows.
//!
//! Fig. 5.9 (a): the stress–strain curves are not objective — after the peak the strain at a
//! given stress falls with the height (the crack opening is spread over the height). Fig. 5.9
//! (b): the stress against the crack opening Δw over the fixed gauge l_me = 5 cm is the same
//! for all heights.
//!
//! Measure of "the same": on the descending branch, at 80, 60 and 40 % of the smallest peak,
//! the coefficient of variation of Δw over the six heights must stay below 12 % and every
//! height within 20 % of the mean; the strains at the same levels vary with a coefficient of
//! variation above 30 %, and the 10 cm plate's strain exceeds the 72 cm plate's by a factor
//! of more than 2 (the crack's share Δw/H falls by 7.2 from 10 to 72 cm; the elastic strain
//! σ/E that all heights share dilutes that to ≈ 2.4 at 80 % of the peak and ≈ 3.4 at 50 %).
//! The tolerance is the statistics of single realizations: each height is
//! its own random sample, and at one height (20 cm) three seeds give Δw at 60 % of the peak of
//! 0.0046, 0.0050 and 0.0066 cm (±18 %), so a single realization cannot be held to 10 % of
//! another one.

mod cohesion_common;
use cohesion_common::*;

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    let dev = v.iter().map(|x| (x - m).abs() / m).fold(0.0, f64::max);
    (m, sd / m, dev)
}

#[test]
fn crack_opening_curves_coincide_and_strain_curves_do_not() {
    let heights = [10, 20, 30, 40, 64, 72];
    let mut curves = Vec::new();
    for h in heights {
        let hs = format!("specimen.height={h}");
        // The descending branch down to 30 % of the peak is all that is compared.
        let dir = run_ok(
            "tension_interface.toml",
            &format!("h{h}"),
            &[&hs, "tension.stop_below=0.3", "output.png=false"],
        );
        let s = summary(&dir);
        assert_eq!(s["stopped_by"], "completed", "{h}: {}", s["stopped_by"]);
        let c = csv(&dir, "curve.csv");
        let peak = f64_of(&s, &["results", "peak_stress"]);
        // The peak is set by the weakest cross-section: within the ±10 % of the yield stress.
        assert!(peak > 0.10 && peak < 0.135, "{h}: peak {peak}");
        // summary.json's curve is stress against the crack opening.
        assert_eq!(
            s["curve"]["x"].as_array().unwrap().len(),
            c["crack_opening_cm"].len()
        );
        curves.push((
            h,
            peak,
            c["crack_opening_cm"].clone(),
            c["x"].clone(),
            c["stress"].clone(),
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
    let pmin = curves.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    for f in [0.8, 0.6, 0.4] {
        let lev = f * pmin;
        let dw: Vec<f64> = curves
            .iter()
            .map(|c| descending_at(&c.2, &c.4, lev).expect("reaches the level"))
            .collect();
        let eps: Vec<f64> = curves
            .iter()
            .map(|c| descending_at(&c.3, &c.4, lev).unwrap())
            .collect();
        let (mw, cw, dev_w) = stats(&dw);
        let (_, ce, _) = stats(&eps);
        println!(
            "σ = {f} σ_peak: Δw {dw:.5?} (mean {mw:.5}, cv {cw:.3}, max deviation {dev_w:.3}); \
             strain {eps:.6?} (cv {ce:.3})"
        );
        assert!(cw < 0.12, "Δw scatter {cw} at {f}");
        assert!(dev_w < 0.20, "Δw deviation {dev_w} at {f}");
        assert!(
            ce > 0.30,
            "strain scatter {ce} at {f}: the strain curves coincide"
        );
        assert!(
            eps[0] > 2.0 * eps[5],
            "strain at 10 cm {} vs 72 cm {}",
            eps[0],
            eps[5]
        );
    }
}
