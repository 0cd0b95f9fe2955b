//! Affine against periodic RVEs (issue 7: "a periodic RVE is a welcome second option; if
//! added, compare the two"): the intact micropolar moduli of the seed's beam RVE
//! (`RveSpec::seed_beam`, d = 1 cm) over the RVE size for both boundary conditions, as the
//! sample mean and standard deviation over `SEEDS` realizations, and the wall time of one
//! realization (generation, symbolic set-up and the condensation of its linear response).
//!
//! The moduli are the isotropic projections of the 6 × 6 tangent in (ε̄11, ε̄22, ε̄12, ε̄21, κ1,
//! κ2): λ + 2μ = (C1111 + C2222)/2, λ = (C1122 + C2211)/2, μ + μ_c = (C1212 + C2121)/2,
//! μ − μ_c = (C1221 + C2112)/2, D = (D11 + D22)/2.
//!
//! `cargo run --release -p coupling --example rve_boundaries [OUT_DIR]` (default
//! `scripts/bench/results`): writes rve_boundaries.csv, rve_boundaries.md and
//! rve_boundaries.png.
use coupling::rve::tangent::reduce_micropolar;
use coupling::rve::{Boundary, Configuration, Realization, RveSpec, evaluate};
use std::fmt::Write as _;
use std::time::Instant;

const SIZES: [u32; 8] = [3, 5, 7, 9, 11, 13, 15, 19];
const SEEDS: u64 = 8;

/// (λ + 2μ, λ, μ, μ_c, D) of one realization, and its wall time (s).
fn moduli(spec: &RveSpec, seed: u64) -> ([f64; 5], f64) {
    let t = Instant::now();
    let real = Realization::build(spec, seed).unwrap_or_else(|e| panic!("{e}"));
    let v = Configuration::virgin(&real);
    let mut to = v.clone();
    let r = evaluate(&real, spec, None, &[0.0; 10], &v, &mut to).unwrap();
    let wall = t.elapsed().as_secs_f64();
    let (_, c) = reduce_micropolar(&r.sigma, &r.tangent);
    let at = |i: usize, j: usize| c[i * 6 + j];
    let l2m = 0.5 * (at(0, 0) + at(1, 1));
    let lam = 0.5 * (at(0, 1) + at(1, 0));
    let plus = 0.5 * (at(2, 2) + at(3, 3));
    let minus = 0.5 * (at(2, 3) + at(3, 2));
    let d = 0.5 * (at(4, 4) + at(5, 5));
    (
        [l2m, lam, 0.5 * (plus + minus), 0.5 * (plus - minus), d],
        wall,
    )
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (m, s)
}

fn main() {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "scripts/bench/results".into()),
    );
    std::fs::create_dir_all(&out).unwrap();
    let names = ["lambda+2mu", "lambda", "mu", "mu_c", "D"];
    let mut csv = String::from("boundary,size,particles,quantity,mean,sd,wall_s_median\n");
    let mut md = String::from(
        "| boundary | RVE | particles | λ + 2μ (kN/cm²) | λ | μ | μ_c | D (kN·cm) | s per realization |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut series = Vec::new();
    for boundary in [Boundary::Affine, Boundary::Periodic] {
        let mut xs = Vec::new();
        let mut ys: Vec<Vec<f64>> = vec![Vec::new(); 5];
        for &size in &SIZES {
            let spec = RveSpec {
                size,
                boundary,
                ..RveSpec::seed_beam()
            };
            let mut per = vec![Vec::new(); 5];
            let mut walls = Vec::new();
            let mut particles = 0;
            for seed in 1..=SEEDS {
                let (m, w) = moduli(&spec, seed);
                for k in 0..5 {
                    per[k].push(m[k]);
                }
                walls.push(w);
                particles = Realization::build(&spec, seed).unwrap().n_members();
            }
            walls.sort_by(f64::total_cmp);
            let wall = walls[walls.len() / 2];
            let stats: Vec<(f64, f64)> = per.iter().map(|v| mean_sd(v)).collect();
            for (k, (m, s)) in stats.iter().enumerate() {
                writeln!(
                    csv,
                    "{},{size},{particles},{},{m:.6},{s:.6},{wall:.6}",
                    boundary.name(),
                    names[k]
                )
                .unwrap();
                ys[k].push(*m);
            }
            xs.push(f64::from(size));
            let cell = |(m, s): (f64, f64)| format!("{m:.1} ± {s:.1}");
            writeln!(
                md,
                "| {} | RVE_{size} | {particles} | {} | {} | {} | {} | {} | {wall:.4} |",
                boundary.name(),
                cell(stats[0]),
                cell(stats[1]),
                cell(stats[2]),
                cell(stats[3]),
                cell(stats[4]),
            )
            .unwrap();
            eprintln!(
                "{} RVE_{size}: λ+2μ {:.1} ± {:.1}, μ {:.1}, μ_c {:.1}, D {:.1}, {wall:.4} s",
                boundary.name(),
                stats[0].0,
                stats[0].1,
                stats[2].0,
                stats[3].0,
                stats[4].0
            );
        }
        for (k, label) in ["λ + 2μ", "λ", "μ", "μ_c"].iter().enumerate() {
            series.push(meshes::plot::Series {
                name: format!("{label}, {}", boundary.name()),
                x: xs.clone(),
                y: ys[k].clone(),
                points: true,
            });
        }
    }
    std::fs::write(out.join("rve_boundaries.csv"), &csv).unwrap();
    std::fs::write(out.join("rve_boundaries.md"), &md).unwrap();
    let plot = meshes::plot::LinePlot {
        title: format!("intact RVE moduli against size, mean of {SEEDS} realizations"),
        x_label: "RVE size k".into(),
        y_label: "modulus (kN/cm²)".into(),
        series,
        log_x: false,
        log_y: false,
    };
    plot.write(&out.join("rve_boundaries.png"), (900, 600))
        .unwrap_or_else(|e| panic!("{}: {}", e.path, e.message));
    println!("{md}");
}
