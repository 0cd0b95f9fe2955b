//! Exploratory runs of the biaxial localization problem on a few meshes: band width and angle
//! (`problems::measure_band`) at a post-peak stage, peak force, cost. Parameters from the
//! environment (defaults in brackets):
//!
//! `LB` bending length [0.02], `N` coupling number [0.8], `KF` softening end [3e-3],
//! `LIN` linear softening [1], `EL` element [Q4/Q4], `NS` meshes as nx list [16,24,32],
//! `W`, `H` specimen [1, 2], `CX`, `CY`, `RAD`, `FAC` imperfection [0, 1.5, 0.1, 0.9],
//! `CONF` confinement [0], `STOP` post-peak force fraction [0.8], `CONTROL` auto|cylindrical.
//!
//! `cargo run --release -p macro_fem --example localization_probe`; damage maps go to
//! `/tmp/loc_<lb>_<nx>.png`.
use macro_fem::SolverOptions;
use macro_fem::element::ElementType;
use macro_fem::problems::{
    BiaxialProblem, DamageParams, Engineering, Imperfection, PathSettings, measure_band,
};
use macro_fem::solve::arclength::{ArcLengthOptions, PathControl};
use meshes::structured;

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name).map_or(default, |s| s.parse().expect(name))
}

fn main() {
    let l_b = env("LB", 0.02);
    let el = std::env::var("EL").unwrap_or("Q4/Q4".into());
    let et = ElementType::parse(&el).unwrap();
    let ns: Vec<usize> = std::env::var("NS").map_or(vec![16, 24, 32], |s| {
        s.split(',').map(|x| x.parse().unwrap()).collect()
    });
    let (w, h) = (env("W", 1.0), env("H", 2.0));
    for nx in ns {
        let ny = (nx as f64 * h / w).round() as usize;
        let mesh =
            structured::rectangle(et.cell_kind(), [0.0; 2], [w, h], [nx, ny], [1.0, 1.0]).unwrap();
        let p = BiaxialProblem {
            shear: false,
            constrain_uy: false,
            top_displacement: 0.01,
            confinement: env("CONF", 0.0),
            material: Engineering {
                e: 1000.0,
                nu: 0.2,
                n: env("N", 0.8),
                l_b,
            },
            damage: DamageParams {
                k0: 1e-3,
                k_f: env("KF", 3e-3),
                exponential: env("LIN", 1.0) == 0.0,
                d_max: 0.99,
            },
            imperfection: Imperfection {
                center: [env("CX", 0.0), env("CY", 1.5)],
                radius: env("RAD", 0.1),
                factor: env("FAC", 0.9),
            },
        };
        let control = match std::env::var("CONTROL").as_deref() {
            Ok("cylindrical") => PathControl::Cylindrical,
            _ => PathControl::Auto,
        };
        let settings = PathSettings {
            options: SolverOptions {
                max_steps: env("MAXSTEPS", 600.0) as usize,
                ..Default::default()
            },
            arc: ArcLengthOptions {
                control,
                ..Default::default()
            },
            stop_fraction: env("STOP", 0.8),
            max_lambda: 5.0,
        };
        let t = std::time::Instant::now();
        let r = p.run_with(mesh, et, &p.bc(), &settings, |s, rep| {
            if rep.step % 20 == 0 {
                eprintln!(
                    "  step {} {} λ {:.5} it {}",
                    rep.step, rep.control, s.lambda, rep.iterations
                );
            }
        });
        match r {
            Ok(r) => {
                let nh = r.gauss.history_names.len();
                let d: Vec<f64> = (0..r.gauss.x.len())
                    .map(|i| r.gauss.history[i * nh])
                    .collect();
                let b = measure_band(&r.gauss.x, &d, &d, &r.gauss.area, 0.5).unwrap_or_default();
                let kap: Vec<f64> = (0..r.gauss.x.len())
                    .map(|i| r.gauss.history[i * nh + 1])
                    .collect();
                let bk = measure_band(&r.gauss.x, &d, &kap, &r.gauss.area, 0.5).unwrap_or_default();
                println!(
                    "   strain band: width {:.4} ({:.1} el) angle {:.1}° centre ({:.3}, {:.3}) length {:.3}",
                    bk.width,
                    bk.width * nx as f64 / w,
                    bk.angle_deg,
                    bk.center[0],
                    bk.center[1],
                    bk.measured_length
                );
                let plot = meshes::plot::MapPlot {
                    title: format!(
                        "damage l_b = {l_b} nx = {nx}: width {:.4} at {:.1}°",
                        b.width, b.angle_deg
                    ),
                    points: r
                        .gauss
                        .x
                        .iter()
                        .zip(&d)
                        .map(|(x, d)| (*x, Some(*d), 2))
                        .collect(),
                    range: Some((0.0, 1.0)),
                    value_label: "d".into(),
                    ..Default::default()
                };
                plot.write(
                    std::path::Path::new(&format!("/tmp/loc_{l_b}_{nx}.png")),
                    400,
                )
                .unwrap();
                let last = r.curve.last().copied().unwrap_or_default();
                println!(
                    "nx = {nx}: steps {} peak {:.4} end ({:.5}, {:.4}) band width {:.4} ({:.1} el) angle {:.1}° centre ({:.3}, {:.3}) length {:.3}, max d {:.3}, completed {} ({:.1} s)",
                    r.steps,
                    r.peak_force,
                    last.0,
                    last.1,
                    b.width,
                    b.width * nx as f64 / w,
                    b.angle_deg,
                    b.center[0],
                    b.center[1],
                    b.measured_length,
                    r.max_damage,
                    r.completed,
                    t.elapsed().as_secs_f64()
                );
            }
            Err(e) => println!("nx = {nx}: {e} ({:.1} s)", t.elapsed().as_secs_f64()),
        }
    }
}
