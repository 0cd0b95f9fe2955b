//! The cost of a DEM step and of its narrow-phase kernel on the dense biaxial sample of the
//! seed (40 × 64 cm, 2560 Voronoi particles, a = 1, confined by four platens under
//! p = 1 kN/cm² so that every Voronoi neighbour pair is in contact).
//!
//!   cargo bench -p micro_dem --bench dem_step
//!
//! `step/1thread` and `step/2threads` time one `Sim::step` (throughput in particles, so
//! criterion reports particle-steps per second); `narrow/*` time the overlap of every listed
//! pair with the sim's kernel and with the reference `geometry::overlap`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use micro_dem::boundary::setup::{Biaxial, BiaxialParams};
use micro_dem::contact::ContactLaw;
use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::{OverlapScratch, overlap_with};
use micro_dem::geometry::{Vec2, overlap};
use micro_dem::integrate::Scheme;
use micro_dem::sim::{G_PER_CM3, ParticleSet, Sim, SimConfig};
use rand::SeedableRng;
use std::hint::black_box;

fn confined_sample() -> Sim {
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
        dt: 1e-6,
        scheme: Scheme::Verlet,
        skin: 0.1,
        gravity: Vec2::zeros(),
        blowup_overlap: 0.2,
    };
    let mut sim = Sim::new(
        ParticleSet::from_polygons(&t.cells, 5.0 * G_PER_CM3),
        bx.walls,
        cfg,
    );
    // Consolidate under the side pressure first.
    for _ in 0..1500 {
        sim.step().unwrap();
    }
    sim
}

fn bench(c: &mut Criterion) {
    let mut sim = confined_sample();
    let n = sim.len() as u64;
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut g = c.benchmark_group("step");
        g.throughput(Throughput::Elements(n));
        g.bench_function(format!("{threads}thread"), |b| {
            pool.install(|| b.iter(|| sim.step().unwrap()))
        });
        g.finish();
    }
    let polys = sim.polygons_now();
    let boxes: Vec<[f64; 4]> = polys
        .iter()
        .map(|p| {
            p.iter()
                .fold([f64::MAX, f64::MAX, f64::MIN, f64::MIN], |b, v| {
                    [b[0].min(v.x), b[1].min(v.y), b[2].max(v.x), b[3].max(v.y)]
                })
        })
        .collect();
    let pairs: Vec<(usize, usize)> = sim.contacts().map(|c| (c.i, c.j)).collect();
    let mut g = c.benchmark_group("narrow");
    g.throughput(Throughput::Elements(pairs.len() as u64));
    let mut scratch = OverlapScratch::default();
    g.bench_function("sim_kernel", |b| {
        b.iter(|| {
            let mut a = 0.0;
            for &(i, j) in &pairs {
                if let Some(o) =
                    overlap_with(&mut scratch, &polys[i], &boxes[i], &polys[j], &boxes[j])
                {
                    a += o.area;
                }
            }
            black_box(a)
        })
    });
    g.bench_function("geometry_overlap", |b| {
        b.iter(|| {
            let mut a = 0.0;
            for &(i, j) in &pairs {
                if let Some(o) = overlap(&polys[i], &polys[j]) {
                    a += o.area;
                }
            }
            black_box(a)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
