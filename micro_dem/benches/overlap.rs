//! Throughput of the narrow phase: the overlap of typical Voronoi-cell pairs (pressed
//! neighbours, disjoint pairs from a neighbour list with a skin, cells against a wall) and the
//! contact-law evaluation. Run: `cargo bench -p micro_dem --bench overlap`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use micro_dem::contact::{Body, ContactLaw};
use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::{
    OverlapScratch, OverlapWitness, Polygon, Vec2, bounding_box, overlap, overlap_witnessed,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

struct Pairs {
    touching: Vec<(Polygon, Polygon)>,
    disjoint: Vec<(Polygon, Polygon)>,
    wall: Vec<(Polygon, Polygon)>,
}

fn pairs() -> Pairs {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let region = Region::Rectangle {
        min: Vec2::zeros(),
        max: Vec2::new(40.0, 40.0),
    };
    let t = dense_specimen(&region, 1.0, 0.99, &mut rng).unwrap();
    let mut touching = Vec::new();
    let mut disjoint = Vec::new();
    for e in &t.neighbours {
        let a = &t.cells[e.i];
        let b = &t.cells[e.j];
        // Pressed together by about 1 % of the size, with a small rotation.
        let d = (b.centroid() - a.centroid()).normalize();
        let rot = 0.02 * (rng.random::<f64>() - 0.5);
        let pressed = a.transformed(rot, Vec2::zeros());
        let pressed = pressed.transformed(0.0, a.centroid() - pressed.centroid() + 0.01 * d);
        if overlap(pressed.vertices(), b.vertices()).is_some() {
            touching.push((pressed, b.clone()));
        }
        // The same pair pulled apart by 2 % of the size: inside a typical skin, no contact.
        let apart = a.transformed(0.0, -0.02 * d);
        if overlap(apart.vertices(), b.vertices()).is_none() {
            disjoint.push((apart, b.clone()));
        }
    }
    let wall = Polygon::rectangle(Vec2::new(-5.0, -3.0), Vec2::new(45.0, 0.0)).unwrap();
    let bottom: Vec<(Polygon, Polygon)> = t
        .cells
        .iter()
        .filter(|c| c.bbox().0.y < 1e-9)
        .map(|c| (wall.clone(), c.transformed(0.0, Vec2::new(0.0, -0.01))))
        .collect();
    Pairs {
        touching,
        disjoint,
        wall: bottom,
    }
}

fn bench(c: &mut Criterion) {
    let p = pairs();
    let mut g = c.benchmark_group("overlap");
    for (name, set) in [
        ("voronoi_touching", &p.touching),
        ("voronoi_disjoint", &p.disjoint),
        ("wall_cell", &p.wall),
    ] {
        g.throughput(Throughput::Elements(set.len() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut area = 0.0;
                for (x, y) in set {
                    if let Some(o) = overlap(black_box(x.vertices()), black_box(y.vertices())) {
                        area += o.area;
                    }
                }
                black_box(area)
            })
        });
    }
    // The witnessed path as the sim's narrow phase runs it between list rebuilds: each pair's
    // witness from the previous call handed back (warmed once before timing).
    let bx = |q: &Polygon| {
        let (lo, hi) = bounding_box(q.vertices());
        [lo.x, lo.y, hi.x, hi.y]
    };
    for (name, set) in [
        ("voronoi_touching_witnessed", &p.touching),
        ("voronoi_disjoint_witnessed", &p.disjoint),
        ("wall_cell_witnessed", &p.wall),
    ] {
        let boxes: Vec<_> = set.iter().map(|(x, y)| (bx(x), bx(y))).collect();
        let mut w = vec![OverlapWitness::Unknown; set.len()];
        let mut scratch = OverlapScratch::default();
        let mut run = |w: &mut [OverlapWitness]| {
            let mut area = 0.0;
            for (((x, y), (xb, yb)), w) in set.iter().zip(&boxes).zip(w) {
                let (xv, yv) = (black_box(x.vertices()), black_box(y.vertices()));
                if let Some(o) = overlap_witnessed(&mut scratch, xv, xb, yv, yb, w) {
                    area += o.area;
                }
            }
            area
        };
        run(&mut w);
        g.throughput(Throughput::Elements(set.len() as u64));
        g.bench_function(name, |b| b.iter(|| black_box(run(&mut w))));
    }
    g.finish();

    let law = ContactLaw {
        e_p: 100.0,
        gamma_n: 1e5,
        gamma_t: 1e5,
        mu: 0.5,
    };
    let evaluated: Vec<_> = p
        .touching
        .iter()
        .map(|(x, y)| {
            let body = |q: &Polygon, v: Vec2, w: f64| Body {
                x: q.centroid(),
                v,
                omega: w,
                mass: 5e-8 * q.area(),
                d: q.equivalent_diameter(),
            };
            (
                overlap(x.vertices(), y.vertices()).unwrap(),
                body(x, Vec2::new(0.1, -0.2), 0.3),
                body(y, Vec2::new(-0.05, 0.1), -0.2),
            )
        })
        .collect();
    let mut g = c.benchmark_group("contact_law");
    g.throughput(Throughput::Elements(evaluated.len() as u64));
    g.bench_function("force", |b| {
        b.iter(|| {
            let mut s = Vec2::zeros();
            for (ov, i, j) in &evaluated {
                s += law
                    .force(black_box(ov), black_box(i), black_box(j))
                    .force_on_j;
            }
            black_box(s)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
