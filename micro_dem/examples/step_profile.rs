//! A fixed DEM workload for instruction-level profiling (callgrind) and quick timing of the
//! step: the seed's dense biaxial sample (40 × 64 cm, 2560 Voronoi particles, a = 1) confined
//! by four platens under p = 1 kN/cm², consolidated, then `STEPS` further steps in
//! [`window`].
//!
//!   cargo build --release -p micro_dem --example step_profile
//!   for s in 200 0; do RAYON_NUM_THREADS=1 valgrind --tool=callgrind \
//!       --callgrind-out-file=cg_$s.out target/release/examples/step_profile 500 $s; done
//!
//! Instructions per particle-step = (I refs of `500 200` − I refs of `500 0`) / (200 · 2560):
//! the two runs differ by the window alone. (Collecting only inside `window` with
//! `--toggle-collect` undercounts: the step's parallel loops run on rayon's worker thread even
//! with one thread, where `window` is not on the stack.) Per overlap call: the difference of
//! the inclusive cost of `overlap_witnessed` over the difference of its call count
//! (`callgrind_annotate --inclusive=yes`, `--tree=caller`).
//!
//! Arguments: consolidation steps (default 1500), measured steps (default 1000), scheme
//! (`verlet` | `gear`), Δt. Prints the contacts, the pairs listed and the wall time of the
//! window.

use micro_dem::boundary::setup::{Biaxial, BiaxialParams};
use micro_dem::contact::ContactLaw;
use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::Vec2;
use micro_dem::integrate::Scheme;
use micro_dem::sim::{G_PER_CM3, ParticleSet, Sim, SimConfig};
use rand::SeedableRng;
use std::time::Instant;

#[inline(never)]
fn window(sim: &mut Sim, steps: usize) {
    for _ in 0..steps {
        sim.step().expect("stable");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let pre: usize = args.get(1).map_or(1500, |s| s.parse().unwrap());
    let steps: usize = args.get(2).map_or(1000, |s| s.parse().unwrap());
    let scheme = match args.get(3).map(String::as_str) {
        Some("gear") => Scheme::Gear,
        _ => Scheme::Verlet,
    };
    let dt: f64 = args.get(4).map_or(1e-6, |s| s.parse().unwrap());
    let (w, h) = (40.0, 64.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2004);
    let t = dense_specimen(
        &Region::Rectangle {
            min: Vec2::zeros(),
            max: Vec2::new(w, h),
        },
        1.0,
        1.0,
        &mut rng,
    )
    .unwrap();
    let bx = Biaxial::new(
        [0.0, 0.0, w, h],
        &BiaxialParams {
            pressure: 1.0,
            velocity: 20.0,
            ramp_time: 0.002,
            hold_time: 0.002,
            thickness: 2.0,
            density: 7.85 * G_PER_CM3,
            damping: 0.05,
        },
    );
    let cfg = SimConfig {
        law: ContactLaw {
            e_p: 100.0,
            gamma_n: 1e5,
            gamma_t: 0.0,
            mu: 0.0,
        },
        dt,
        scheme,
        skin: 0.1,
        gravity: Vec2::zeros(),
        blowup_overlap: 0.2,
    };
    let mut sim = Sim::new(
        ParticleSet::from_polygons(&t.cells, 5.0 * G_PER_CM3),
        bx.walls,
        cfg,
    );
    for _ in 0..pre {
        sim.step().expect("stable");
    }
    let builds = sim.list_builds();
    let t0 = Instant::now();
    window(&mut sim, steps);
    let el = t0.elapsed().as_secs_f64();
    println!(
        "{} particles, {} contacts, {} list builds in the window, {:.3} s, {:.3e} particle-steps/s",
        sim.len(),
        sim.contacts().count(),
        sim.list_builds() - builds,
        el,
        sim.len() as f64 * steps as f64 / el
    );
    let tm = sim.timers();
    println!(
        "timers (whole run): broad {:.3} narrow {:.3} forces {:.3} integration {:.3} boundary {:.3}",
        tm.broad_phase, tm.narrow_phase, tm.forces, tm.integration, tm.boundary
    );
}
