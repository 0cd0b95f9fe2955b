//! `biaxial_dense` localizes (sect. 3.6.1): after the peak the shear strain concentrates in
//! narrow bands, whose inclination follows from the sample's own friction and dilatancy.
//!
//! The run is the scene file `scenes/biaxial_dense.toml` itself — 40 × 64 cm, 2560
//! particles, every material parameter of the seed (E_p = 100, γ_n = 1e5, γ_t = 0, μ = 0 also
//! against the platens, ρ = 5, p = 1 kN/cm², frictionless platens that overlap one another
//! without force) — with two changes to fit the test budget: Δt = 2e-6 s instead of 1e-6 s
//! (velocity Verlet is stable to Δt ≈ 4e-6 s on this sample; the stress–strain curves at
//! 1e-6 s and 2e-6 s agree to plotting accuracy) and platens at 40 cm/s instead of 20 cm/s.
//! The loading stays quasi-static: the inertial number I = ε̇ d √(ρ/p) = (2·40/64 1/s)
//! (1.13 cm)√(5e-8/1) ≈ 3e-4 is well below the 1e-3 usually taken as the quasi-static limit.
//! A 20 × 32 sample is not faithful: its band runs corner to corner, at the 32° of the
//! diagonal, whatever the material.
//!
//! # The measurement
//!
//! Two runs of the same deterministic trajectory: the state at the peak of the nominal axial
//! stress (the run stopped at `strain_at_peak` of the full run) and the final state at 6 %
//! axial strain (after the peak, the stress has dropped by > 10 %).
//! * Field: the local strain of the displacement between two states, the least-squares
//!   displacement gradient over the particles within 2.5 d̄ of each particle (an RVE of about
//!   five diameters, the size sect. 8.5 finds necessary), and from it the maximum shear strain
//!   γ = √(((ε₁₁ − ε₂₂)/2)² + ε₁₂²).
//! * The post-peak band is measured on the *increment* from the peak to the end, so the
//!   homogeneous pre-peak deformation does not blur it.
//! * Particles within 5 d̄ of the platens are left out: there the deformation is set by the
//!   boundary (particles sliding along the frictionless platens, the wedges meeting them), and
//!   the set near a platen would pull the fit towards the horizontal.
//! * The band set is the 15 % most sheared particles (a band about five particles wide, as
//!   sect. 8.5.1 finds, across the 40 cm sample at 35° to the axis covers about that fraction).
//! * Orientation: the 4 cm wide strip (about 3.5 diameters) that holds most of the band set,
//!   over all directions in 1° steps (a Hough-like scan); its angle to the loading axis
//!   (y, the direction the platens move in). For particles scattered uniformly, the best strip
//!   would hold about 4·75/(40·64) ≈ 12 % of them and the ratio to a typical direction would be
//!   the ratio of chord lengths, ≈ 1.35.
//!
//! # What is asserted, and why not 45°
//!
//! The seed reports 45° "as expected for the case of vanishing tangential forces" (sect. 8.5.1;
//! there for the pre-localization pattern of competing secondary bands in ⟨ε₂₂⟩; sect. 3.6.1
//! gives no number). That expectation takes the friction angle to be zero. But frictionless
//! polygons interlock: this sample mobilizes φ ≈ 19° at the peak, sin φ = (σ₁ − σ₃)/(σ₁ + σ₃),
//! and the Mohr–Coulomb failure plane makes 45° − φ/2 ≈ 35.5° with the major principal
//! (loading) axis. The band is measured at 38° (its conjugate at 34°). The samples of seeds
//! 2005, 2006, 2007 (same scene, `--set seed=…`, same measurement; the ignored study
//! `band_angle_over_four_samples`, its table and plot in scripts/bench/results/band_angle_seeds.*)
//! localize at 31°, 34° and 39°, against 45° − φ/2 = 35.4°, 35.3°, 35.4°: over the four samples the band is at
//! 35.5° ± 3.7° and the Coulomb angle at 35.4°; two of the four lie outside 45° ± 10°. The
//! Roscoe inclination 45° − ψ/2 of the post-peak dilatancy ψ (sin ψ = −(ε̇₁ + ε̇₃)/(ε̇₁ − ε̇₃)
//! of the affine fit of the post-peak displacement increments; printed) is 39°–43°: the bands
//! lie at the Coulomb end of the Coulomb–Roscoe range, not at Arthur's mean of the two. So:
//!
//! 1. after the peak the shear strain localizes: the best strip holds ≥ 20 % of the band set and
//!    ≥ 1.5 times as many as a strip in a typical direction;
//! 2. the band inclination is the Mohr–Coulomb 45° − φ/2 of this run's own peak within 5° (the
//!    scatter over samples, 4.4° at most, which covers the scan's 1° resolution and the ±3°
//!    spread of nearly equally good directions);
//! 3. for the shipped scene's sample, issue 2's 45° ± 10° (38° here). That is a statement about
//!    this sample only: the 45° expectation does not hold for interlocking polygons, and two of
//!    the four samples of the study lie outside it. The test prints both angles.

mod cli_common;

use std::path::{Path, PathBuf};

/// Centroids, rotations and areas of the particles, in id order.
struct State {
    x: Vec<f64>,
    y: Vec<f64>,
    rotation: Vec<f64>,
    area: Vec<f64>,
}

fn read_state(dir: &Path) -> State {
    let text = std::fs::read_to_string(dir.join("particles_final.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (cx, cy, cr, ca) = (col("x"), col("y"), col("rotation"), col("area"));
    let mut s = State {
        x: Vec::new(),
        y: Vec::new(),
        rotation: Vec::new(),
        area: Vec::new(),
    };
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|t| t.parse().unwrap()).collect();
        s.x.push(v[cx]);
        s.y.push(v[cy]);
        s.rotation.push(v[cr]);
        s.area.push(v[ca]);
    }
    s
}

fn column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let c = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(c).unwrap().parse().unwrap())
        .collect()
}

/// Runs the scene (with the test's Δt and platen velocity) into `out` with extra `--set`s.
fn run(out: &Path, sets: &[String]) -> serde_json::Value {
    let sets: Vec<String> = [
        "time.dt=2e-6",
        "biaxial.velocity=40",
        "output.vtk_every=0",
        "output.png=false",
        "output.contacts=false",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(sets.iter().cloned())
    .collect();
    cli_common::dem_ok(&cli_common::scene("biaxial_dense.toml"), out, &sets)
}

/// The strip of width `w` that holds most of the `points`, over directions θ = 0°…179° (a
/// Hough-like scan): returns (θ in degrees from the x axis, points in the best strip) and the
/// count for every θ.
fn best_strip(points: &[(f64, f64)], w: f64) -> ((f64, usize), Vec<usize>) {
    let mut scores = Vec::with_capacity(180);
    let mut best = (0.0, 0);
    for deg in 0..180 {
        let t = (deg as f64).to_radians();
        let (nx, ny) = (-t.sin(), t.cos());
        let mut s: Vec<f64> = points.iter().map(|p| nx * p.0 + ny * p.1).collect();
        s.sort_by(f64::total_cmp);
        let mut most = 0;
        let mut lo = 0;
        for hi in 0..s.len() {
            while s[hi] - s[lo] > w {
                lo += 1;
            }
            most = most.max(hi - lo + 1);
        }
        scores.push(most);
        if most > best.1 {
            best = (deg as f64, most);
        }
    }
    (best, scores)
}

/// Least-squares gradient G (du = G dx, row-major [G11, G12, G21, G22]) of the displacements
/// `u` at points `p` relative to the point `c` with displacement `uc`, over the points within
/// `r` of `c`.
fn gradient(p: &[(f64, f64)], u: &[(f64, f64)], c: (f64, f64), uc: (f64, f64), r: f64) -> [f64; 4] {
    let (mut m, mut b) = ([0.0; 3], [0.0; 4]);
    for (q, v) in p.iter().zip(u) {
        let (dx, dy) = (q.0 - c.0, q.1 - c.1);
        if dx * dx + dy * dy > r * r {
            continue;
        }
        let (du, dv) = (v.0 - uc.0, v.1 - uc.1);
        m[0] += dx * dx;
        m[1] += dx * dy;
        m[2] += dy * dy;
        b[0] += du * dx;
        b[1] += du * dy;
        b[2] += dv * dx;
        b[3] += dv * dy;
    }
    // G = B M⁻¹ with B = Σ du dxᵀ, M = Σ dx dxᵀ.
    let det = m[0] * m[2] - m[1] * m[1];
    let inv = [m[2] / det, -m[1] / det, m[0] / det];
    [
        b[0] * inv[0] + b[1] * inv[1],
        b[0] * inv[1] + b[1] * inv[2],
        b[2] * inv[0] + b[3] * inv[1],
        b[2] * inv[1] + b[3] * inv[2],
    ]
}

/// Maximum shear strain √(((ε₁₁ − ε₂₂)/2)² + ε₁₂²) of a gradient.
fn max_shear(g: &[f64; 4]) -> f64 {
    let e12 = 0.5 * (g[1] + g[2]);
    (0.25 * (g[0] - g[3]).powi(2) + e12 * e12).sqrt()
}

/// What the band measurement of the module doc finds between states `a` and `b`.
struct Band {
    /// Angle of the best strip to the loading (y) axis, degrees.
    to_axis: f64,
    count: usize,
    /// Median count over directions.
    typical: usize,
    set: usize,
}

/// The band of the local shear strain from `a` to `b` (module doc), with `d` the mean
/// equivalent diameter.
fn band(a: &State, b: &State, d: f64) -> Band {
    let p: Vec<(f64, f64)> = a.x.iter().zip(&a.y).map(|(&x, &y)| (x, y)).collect();
    let u: Vec<(f64, f64)> = (0..p.len())
        .map(|k| (b.x[k] - a.x[k], b.y[k] - a.y[k]))
        .collect();
    let gamma: Vec<f64> = (0..p.len())
        .map(|i| max_shear(&gradient(&p, &u, p[i], u[i], 2.5 * d)))
        .collect();
    let y_lo = b.y.iter().copied().fold(f64::INFINITY, f64::min) + 5.0 * d;
    let y_hi = b.y.iter().copied().fold(f64::NEG_INFINITY, f64::max) - 5.0 * d;
    let core: Vec<usize> = (0..p.len())
        .filter(|&k| b.y[k] > y_lo && b.y[k] < y_hi)
        .collect();
    let mut g: Vec<f64> = core.iter().map(|&k| gamma[k]).collect();
    g.sort_by(f64::total_cmp);
    let thr = g[(0.85 * g.len() as f64) as usize];
    let set: Vec<(f64, f64)> = core
        .iter()
        .filter(|&&k| gamma[k] > thr)
        .map(|&k| (b.x[k], b.y[k]))
        .collect();
    let ((theta, count), mut scores) = best_strip(&set, 4.0);
    scores.sort_unstable();
    Band {
        to_axis: (90.0 - theta).abs(),
        count,
        typical: scores[scores.len() / 2],
        set: set.len(),
    }
}

/// Dilatancy angle ψ (degrees) of the displacement increment from `a` to `b`: the affine
/// least-squares fit of all displacements, sin ψ = (ε_I + ε_II)/(ε_I − ε_II) with the
/// principal strains of the fit (extension positive; positive ψ = dilation).
fn dilatancy(a: &State, b: &State) -> f64 {
    let n = a.x.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let ux: Vec<f64> = b.x.iter().zip(&a.x).map(|(p, q)| p - q).collect();
    let uy: Vec<f64> = b.y.iter().zip(&a.y).map(|(p, q)| p - q).collect();
    let p: Vec<(f64, f64)> = a.x.iter().zip(&a.y).map(|(&x, &y)| (x, y)).collect();
    let u: Vec<(f64, f64)> = ux.iter().zip(&uy).map(|(&x, &y)| (x, y)).collect();
    let centre = (mean(&a.x), mean(&a.y));
    let g = gradient(&p, &u, centre, (mean(&ux), mean(&uy)), f64::INFINITY);
    // Centre and radius of the Mohr circle of the strain: (ε_I + ε_II)/2 and (ε_I − ε_II)/2.
    let e12 = 0.5 * (g[1] + g[2]);
    let mid = 0.5 * (g[0] + g[3]);
    let radius = (0.25 * (g[0] - g[3]).powi(2) + e12 * e12).sqrt();
    (mid / radius).asin().to_degrees()
}

fn dir(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("fedem-dem-band-{tag}-{}", std::process::id()))
}

/// One sample's localization, measured as the module docs say.
struct Localization {
    post: Band,
    phi: f64,
    coulomb: f64,
    roscoe: f64,
}

/// Runs the sample (with `--set seed=…` if given) to the end and to its peak and measures the
/// post-peak band; prints the measurement.
fn measure(seed: Option<u64>) -> Localization {
    let tag = seed.map_or("scene".to_string(), |s| s.to_string());
    let (d_full, d_peak) = (dir(&format!("full-{tag}")), dir(&format!("peak-{tag}")));
    let seed_set: Vec<String> = seed.map(|s| format!("seed={s}")).into_iter().collect();
    let s = run(&d_full, &seed_set);
    assert_eq!(s["stopped_by"], "completed", "the run reaches max_strain");
    let curve = d_full.join("curve.csv");
    let y = column(&curve, "y");
    let lateral = column(&curve, "lateral");
    let k = (0..y.len()).max_by(|&a, &b| y[a].total_cmp(&y[b])).unwrap();
    let (s1, s3) = (y[k], lateral[k]);
    let last = *y.last().unwrap();
    assert!(
        last < 0.9 * s1,
        "the band is measured after the peak: final stress {last} vs peak {s1}"
    );
    let e_peak = s["results"]["strain_at_peak"].as_f64().unwrap();
    let mut peak_sets = seed_set.clone();
    peak_sets.push(format!("biaxial.max_strain={e_peak}"));
    run(&d_peak, &peak_sets);
    let (peak, fin) = (read_state(&d_peak), read_state(&d_full));
    let d = fin
        .area
        .iter()
        .map(|a| 2.0 * (a / std::f64::consts::PI).sqrt())
        .sum::<f64>()
        / fin.area.len() as f64;

    let phi = ((s1 - s3) / (s1 + s3)).asin().to_degrees();
    let psi = dilatancy(&peak, &fin);
    let (coulomb, roscoe) = (45.0 - 0.5 * phi, 45.0 - 0.5 * psi);
    let post = band(&peak, &fin, d);
    // The rotation-based estimate (the particles that rotated most after the peak), printed
    // for comparison only.
    let mut rot: Vec<(f64, (f64, f64))> = (0..fin.x.len())
        .map(|k| {
            (
                (fin.rotation[k] - peak.rotation[k]).abs(),
                (fin.x[k], fin.y[k]),
            )
        })
        .collect();
    rot.sort_by(|a, b| b.0.total_cmp(&a.0));
    let top: Vec<(f64, f64)> = rot[..post.set].iter().map(|r| r.1).collect();
    let ((theta_rot, _), _) = best_strip(&top, 4.0);
    eprintln!(
        "sample {tag}: post-peak band {:.0}° to the loading axis ({} of {} in the best strip, \
         median over directions {}), rotation-based {:.0}°; peak σ₁ = {s1:.3}, σ₃ = {s3:.3}: \
         φ = {phi:.1}°, Mohr–Coulomb 45° − φ/2 = {coulomb:.1}°; post-peak ψ = {psi:.1}°, Roscoe \
         45° − ψ/2 = {roscoe:.1}°; seed sect. 8.5.1: 45° ± 10°",
        post.to_axis,
        post.count,
        post.set,
        post.typical,
        (90.0 - theta_rot).abs()
    );
    for p in [&d_full, &d_peak] {
        let _ = std::fs::remove_dir_all(p);
    }
    Localization {
        post,
        phi,
        coulomb,
        roscoe,
    }
}

#[test]
fn dense_biaxial_forms_shear_bands_at_the_mohr_coulomb_angle() {
    let Localization { post, coulomb, .. } = measure(None);
    assert!(
        post.count as f64 >= 0.2 * post.set as f64,
        "localized: {} of {} sheared particles in the best strip",
        post.count,
        post.set
    );
    assert!(
        post.count as f64 >= 1.5 * post.typical as f64,
        "localized: {} vs {} in a typical direction",
        post.count,
        post.typical
    );
    assert!(
        (post.to_axis - coulomb).abs() <= 5.0,
        "band at {}° to the loading axis, Mohr–Coulomb 45° − φ/2 = {coulomb:.1}°",
        post.to_axis
    );
    // Issue 2's statement for the shipped scene (seed 2004): the band lies within 45° ± 10°
    // of the loading axis. It holds for this sample (38°) but is not a property of the
    // material: two of the four samples of `band_angle_over_four_samples` (31°, 34°) lie
    // below 35°, all four within 5° of their Coulomb angle.
    assert!(
        (post.to_axis - 45.0).abs() <= 10.0,
        "band at {}° to the loading axis, outside 45° ± 10°",
        post.to_axis
    );
}

/// The study behind the 5° bound: the samples of seeds 2004–2007 (2004 is the scene's own),
/// the same measurement, a table (Markdown) and a plot (PNG) of the band angle against the
/// Mohr–Coulomb and Roscoe angles and the seed's 45° ± 10°. About 4 × 2 runs of the scene
/// (≈ 10 min on 2 cores):
///
///   FEDEM_BAND_STUDY_OUT=scripts/bench/results cargo test --release --test dem_localization \
///       -- --ignored band_angle_over_four_samples
#[test]
#[ignore = "long validation study (≈ 10 min); run by the documented command"]
fn band_angle_over_four_samples() {
    let seeds = [2004u64, 2005, 2006, 2007];
    let mut md = String::from(
        "# Post-peak band inclination of `biaxial_dense` over four samples\n\n\
         Command: `FEDEM_BAND_STUDY_OUT=scripts/bench/results cargo test --release --test \
         dem_localization -- --ignored band_angle_over_four_samples` (measurement: \
         tests/dem_localization.rs module docs).\n\n\
         | seed | band to the loading axis (°) | best strip / band set | typical strip | φ at the peak (°) | Mohr–Coulomb 45° − φ/2 (°) | Roscoe 45° − ψ/2 (°) | within 45° ± 10° |\n\
         |---:|---:|---:|---:|---:|---:|---:|:---:|\n",
    );
    let (mut xs, mut band, mut mc, mut ro) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for seed in seeds {
        let m = measure(Some(seed));
        md.push_str(&format!(
            "| {seed} | {:.0} | {} / {} | {} | {:.1} | {:.1} | {:.1} | {} |\n",
            m.post.to_axis,
            m.post.count,
            m.post.set,
            m.post.typical,
            m.phi,
            m.coulomb,
            m.roscoe,
            if (m.post.to_axis - 45.0).abs() <= 10.0 {
                "yes"
            } else {
                "no"
            }
        ));
        xs.push(seed as f64);
        band.push(m.post.to_axis);
        mc.push(m.coulomb);
        ro.push(m.roscoe);
        // Every sample localizes and lies within 5° of its own Coulomb angle.
        assert!(
            m.post.count as f64 >= 1.5 * m.post.typical as f64,
            "seed {seed} localizes"
        );
        assert!(
            (m.post.to_axis - m.coulomb).abs() <= 5.0,
            "seed {seed}: {}°",
            m.post.to_axis
        );
    }
    let mean = band.iter().sum::<f64>() / band.len() as f64;
    let sd =
        (band.iter().map(|b| (b - mean).powi(2)).sum::<f64>() / (band.len() - 1) as f64).sqrt();
    md.push_str(&format!(
        "\nBand angle over the samples: {mean:.1}° ± {sd:.1}° (mean ± standard deviation); \
         Mohr–Coulomb angle {:.1}°.\n",
        mc.iter().sum::<f64>() / mc.len() as f64
    ));
    eprintln!("{md}");
    if let Ok(out) = std::env::var("FEDEM_BAND_STUDY_OUT") {
        let out = PathBuf::from(out);
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("band_angle_seeds.md"), &md).unwrap();
        let lo: Vec<f64> = xs.iter().map(|_| 35.0).collect();
        let hi: Vec<f64> = xs.iter().map(|_| 55.0).collect();
        let plot = meshes::plot::LinePlot {
            title: "biaxial_dense: post-peak band inclination to the loading axis".into(),
            x_label: "seed".into(),
            y_label: "angle (°)".into(),
            series: vec![
                meshes::plot::Series::points("band (measured)", &xs, &band),
                meshes::plot::Series::line("Mohr–Coulomb 45° − φ/2", &xs, &mc),
                meshes::plot::Series::line("Roscoe 45° − ψ/2", &xs, &ro),
                meshes::plot::Series::line("seed: 45° − 10°", &xs, &lo),
                meshes::plot::Series::line("seed: 45° + 10°", &xs, &hi),
            ],
            log_x: false,
            log_y: false,
        };
        plot.write(&out.join("band_angle_seeds.png"), (800, 500))
            .unwrap_or_else(|e| panic!("{}: {}", e.path, e.message));
    }
}
