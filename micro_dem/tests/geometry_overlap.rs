//! The overlap kernel (sect. 3.4.1) against an independent oracle: Sutherland–Hodgman clipping
//! of `b` by `a` (the opposite roles of the kernel, which clips `a` by `b`), written here
//! without edge labels, over thousands of random shapes and placements.
//!
//! Tolerances: the overlap is computed from O(1)-sized coordinates in a local frame, so both
//! algorithms are accurate to a few ulps of L² (L the polygon size). We assert
//! |A − A_oracle| ≤ 1e-12·A_oracle + 1e-14·L², i.e. relative error ≤ 1e-12 for every overlap
//! whose area is above 1e-2·L² and a round-off floor of 1e-14·L² (about 50 ulps) for grazing
//! contacts, where no algorithm can do better than the floor.

use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::{Polygon, Vec2, cross, overlap, overlap_detailed, perp};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;
use common::random_convex;

fn oracle_clip(subject: &[Vec2], clip: &[Vec2]) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = subject.to_vec();
    for k in 0..clip.len() {
        let a = clip[k];
        let b = clip[(k + 1) % clip.len()];
        let inside = |p: &Vec2| (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x) >= 0.0;
        let input = std::mem::take(&mut out);
        if input.is_empty() {
            break;
        }
        let mut s = input[input.len() - 1];
        for e in input {
            if inside(&e) {
                if !inside(&s) {
                    out.push(line_hit(s, e, a, b));
                }
                out.push(e);
            } else if inside(&s) {
                out.push(line_hit(s, e, a, b));
            }
            s = e;
        }
    }
    out
}

fn line_hit(s: Vec2, e: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let d = b - a;
    let ds = cross(d, s - a);
    let de = cross(d, e - a);
    s + (e - s) * (ds / (ds - de))
}

/// Area and centroid of the oracle intersection, in a frame centred at `o`.
fn oracle(a: &[Vec2], b: &[Vec2]) -> (f64, Vec2) {
    // Frame at a vertex of the smaller polygon (a wall's far corner would cost digits).
    let ext = |p: &[Vec2]| {
        let (lo, hi) = micro_dem::geometry::bounding_box(p);
        (hi - lo).amax()
    };
    let o = if ext(a) <= ext(b) { a[0] } else { b[0] };
    let al: Vec<Vec2> = a.iter().map(|p| p - o).collect();
    let bl: Vec<Vec2> = b.iter().map(|p| p - o).collect();
    let p = oracle_clip(&bl, &al);
    if p.len() < 3 {
        return (0.0, Vec2::zeros());
    }
    let mut ar = 0.0;
    let mut c = Vec2::zeros();
    for i in 0..p.len() {
        let (u, v) = (p[i], p[(i + 1) % p.len()]);
        let w = cross(u, v);
        ar += w;
        c += (u + v) * w;
    }
    let ar = 0.5 * ar;
    if ar <= 0.0 {
        return (0.0, Vec2::zeros());
    }
    (ar, c / (6.0 * ar) + o)
}

fn dist_to_boundary(p: Vec2, poly: &[Vec2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|k| {
            let a = poly[k];
            let b = poly[(k + 1) % n];
            let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            (a + t * (b - a) - p).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

struct Check {
    worst_rel: f64,
    some: usize,
    none: usize,
    two: usize,
    more: usize,
    zero: usize,
}

impl Check {
    fn new() -> Self {
        Check {
            worst_rel: 0.0,
            some: 0,
            none: 0,
            two: 0,
            more: 0,
            zero: 0,
        }
    }

    /// Asserts the kernel against the oracle for one pair; `l` is the size scale.
    fn pair(&mut self, a: &Polygon, b: &Polygon, l: f64) {
        let (av, bv) = (a.vertices(), b.vertices());
        let (ao, co) = oracle(av, bv);
        let floor = 1e-14 * l * l;
        let got = overlap_detailed(av, bv);
        let area = got.map_or(0.0, |d| d.overlap.area);
        assert!(
            (area - ao).abs() <= 1e-12 * ao + floor,
            "area {area} vs oracle {ao}\na = {av:?}\nb = {bv:?}"
        );
        if ao > 1e-2 * l * l {
            self.worst_rel = self.worst_rel.max((area - ao).abs() / ao);
        }
        let back = overlap_detailed(bv, av);
        let area_back = back.map_or(0.0, |d| d.overlap.area);
        assert!(
            (area_back - area).abs() <= 1e-12 * area + floor,
            "asymmetric area"
        );
        let Some(d) = got else {
            self.none += 1;
            return;
        };
        self.some += 1;
        let ov = d.overlap;
        if ao > 1e-6 * l * l {
            assert!(
                (ov.centroid - co).norm() <= 1e-9 * l,
                "centroid {:?} vs {:?}",
                ov.centroid,
                co
            );
        }
        let bd = back.expect("overlap(b, a) is None while overlap(a, b) is not");
        assert_eq!(d.crossings, bd.crossings);
        match d.crossings {
            0 => self.zero += 1,
            2 => self.two += 1,
            _ => self.more += 1,
        }
        if d.crossings == 2 {
            for p in [ov.p1, ov.p2] {
                assert!(dist_to_boundary(p, av) <= 1e-12 * l, "P off ∂a");
                assert!(dist_to_boundary(p, bv) <= 1e-12 * l, "P off ∂b");
            }
        }
        // Same shear line, opposite orientation: (a, b) → (b, a) swaps P1 and P2.
        let tol = 1e-9 * l;
        if ao > 1e-6 * l * l {
            assert!(
                (ov.p1 - bd.overlap.p2).norm() <= tol && (ov.p2 - bd.overlap.p1).norm() <= tol,
                "shear line differs under swap: {ov:?} vs {:?}",
                bd.overlap
            );
        }
        // The normal points from a into b: moving b along n reduces the overlap (energy
        // consistency) whenever the shear line is defined by crossings.
        if d.crossings >= 2 && ao > 1e-6 * l * l {
            let n = perp(ov.p2 - ov.p1).normalize();
            let h = 1e-6 * l;
            let moved: Vec<Vec2> = bv.iter().map(|p| p + h * n).collect();
            let (am, _) = oracle(av, &moved);
            let (ap, _) = oracle(av, &bv.iter().map(|p| p - h * n).collect::<Vec<_>>());
            // dA/ds along n is −|S|: strictly decreasing unless the area is stationary.
            assert!(am <= ap + floor, "overlap grows along n");
        }
    }
}

#[test]
fn random_convex_pairs_match_oracle() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut ck = Check::new();
    for _ in 0..6000 {
        let n = rng.random_range(3..=16);
        let m = rng.random_range(3..=16);
        let a = random_convex(&mut rng, n, Vec2::zeros(), 1.0);
        let off = Vec2::new(
            rng.random::<f64>() * 4.0 - 2.0,
            rng.random::<f64>() * 4.0 - 2.0,
        );
        let size = [0.05, 0.5, 1.0, 3.0][rng.random_range(0..4)];
        let b = random_convex(&mut rng, m, off, size);
        ck.pair(&a, &b, 1.0 + size);
    }
    assert!(
        ck.worst_rel <= 1e-12,
        "worst relative area error {}",
        ck.worst_rel
    );
    // The sample must exercise every branch it claims to.
    assert!(
        ck.some > 1500 && ck.none > 1000,
        "{} overlapping, {} disjoint",
        ck.some,
        ck.none
    );
    assert!(
        ck.two > 1000 && ck.more > 20 && ck.zero > 20,
        "{} / {} / {}",
        ck.two,
        ck.more,
        ck.zero
    );
}

#[test]
fn far_from_origin_keeps_precision() {
    // Particles 1000 cm from the origin: the local frame keeps the relative error at 1e-12.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut ck = Check::new();
    let far = Vec2::new(1000.0, -730.0);
    for _ in 0..2000 {
        let a = random_convex(&mut rng, 6, far, 0.6);
        let off = far + Vec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * 1.6;
        let b = random_convex(&mut rng, 6, off, 0.6);
        ck.pair(&a, &b, 1.0);
    }
    assert!(
        ck.worst_rel <= 1e-12,
        "worst relative area error {}",
        ck.worst_rel
    );
}

#[test]
fn voronoi_neighbours_under_small_rigid_motions() {
    // Typical DEM contacts: cells of a dense sample pressed into their neighbours.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let region = Region::Rectangle {
        min: Vec2::zeros(),
        max: Vec2::new(12.0, 12.0),
    };
    let t = dense_specimen(&region, 1.0, 0.9, &mut rng).unwrap();
    let mut ck = Check::new();
    for _ in 0..4 {
        for e in &t.neighbours {
            let a = &t.cells[e.i];
            let c = a.centroid();
            let rot = 0.05 * (rng.random::<f64>() - 0.5);
            let sh = Vec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * 0.1;
            // Rotate about the own centroid, then shift.
            let moved = a.transformed(rot, Vec2::zeros());
            let moved = moved.transformed(0.0, c - moved.centroid() + sh);
            ck.pair(&moved, &t.cells[e.j], 1.0);
        }
    }
    assert!(
        ck.worst_rel <= 1e-12,
        "worst relative area error {}",
        ck.worst_rel
    );
    assert!(ck.two > 500, "{}", ck.two);
}

#[test]
fn walls_against_cells() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let wall = Polygon::rectangle(Vec2::new(-50.0, -2.0), Vec2::new(50.0, 0.0)).unwrap();
    let mut ck = Check::new();
    for _ in 0..2000 {
        let c = Vec2::new(
            rng.random::<f64>() * 100.0 - 50.0,
            rng.random::<f64>() * 1.2 - 0.1,
        );
        let k = rng.random_range(3..=10);
        let p = random_convex(&mut rng, k, c, 0.5);
        ck.pair(&wall, &p, 1.0);
        ck.pair(&p, &wall, 1.0);
    }
    assert!(
        ck.worst_rel <= 1e-12,
        "worst relative area error {}",
        ck.worst_rel
    );
    assert!(ck.some > 500);
}

#[test]
fn containment_gives_the_inner_area() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..500 {
        let big = random_convex(&mut rng, 12, Vec2::zeros(), 3.0);
        let c = big.centroid();
        let small = random_convex(&mut rng, 5, c, 0.05);
        if !small.vertices().iter().all(|v| big.contains(*v)) {
            continue;
        }
        for (x, y) in [(&big, &small), (&small, &big)] {
            let d = overlap_detailed(x.vertices(), y.vertices()).unwrap();
            assert_eq!(d.crossings, 0);
            assert!(
                (d.overlap.area - small.area()).abs() <= 1e-13 * small.area(),
                "{} vs {} (rel {:e})",
                d.overlap.area,
                small.area(),
                (d.overlap.area - small.area()).abs() / small.area()
            );
            assert!((d.overlap.centroid - small.centroid()).norm() <= 1e-12);
            assert!((d.overlap.contact_point() - small.centroid()).norm() <= 1e-12);
            // n from the centroid of the first polygon to the second's.
            let n = perp(d.overlap.p2 - d.overlap.p1).normalize();
            let r = y.centroid() - x.centroid();
            if r.norm() > 1e-9 {
                assert!((n - r.normalize()).norm() < 1e-9);
            }
        }
    }
}

#[test]
fn grazing_touches_are_none_or_tiny() {
    let a = Polygon::regular(6, Vec2::zeros(), 1.0, 0.0).unwrap();
    let h = 3f64.sqrt() / 2.0;
    // Edge on edge, exactly touching: no overlap.
    let b = Polygon::regular(6, Vec2::new(0.0, 2.0 * h), 1.0, 0.0).unwrap();
    let d = overlap(a.vertices(), b.vertices());
    assert!(d.is_none_or(|o| o.area <= 1e-15), "{d:?}");
    // Vertex just touching an edge, then pressed in by 1e-9: area ∝ depth², frame finite.
    let tri = |depth: f64| {
        Polygon::new(vec![
            Vec2::new(0.0, h - depth),
            Vec2::new(0.5, h + 1.0),
            Vec2::new(-0.5, h + 1.0),
        ])
        .unwrap()
    };
    // (√3/2 and sin 60° may differ by an ulp: "touching" is only up to round-off.)
    let d = overlap(a.vertices(), tri(0.0).vertices());
    assert!(d.is_none_or(|o| o.area <= 1e-15), "{d:?}");
    for depth in [1e-9, 1e-6, 1e-3] {
        let t = tri(depth);
        let o = overlap(a.vertices(), t.vertices()).unwrap();
        // The tip below the edge is a triangle of height δ and half-width 0.5δ/(1 + δ).
        let exact = 0.5 * depth * depth / (1.0 + depth);
        assert!(
            (o.area - exact).abs() <= 1e-9 * exact + 1e-15,
            "{} vs {exact}",
            o.area
        );
        let n = perp(o.p2 - o.p1).normalize();
        assert!((n - Vec2::new(0.0, 1.0)).norm() < 1e-9, "{n:?}");
        assert!(o.p1.x.is_finite() && o.p2.y.is_finite());
    }
    // Identical polygons: containment both ways, centroids coincide → n = e_x, no NaN.
    let o = overlap(a.vertices(), a.vertices()).unwrap();
    assert!((o.area - a.area()).abs() < 1e-14);
    assert!(o.p1.x.is_finite() && o.p2.x.is_finite());
}

#[test]
fn four_crossings_use_the_energy_consistent_line() {
    // A corner of b pokes through the far edge of a thin a: four crossings. Check the rule of
    // the module doc: the normal is ⟂ S and the reported line is the line of action
    // {o : o·S = K}, with K from finite differences of the area under rotation.
    let a = Polygon::rectangle(Vec2::new(-1.0, -0.1), Vec2::new(1.0, 0.1)).unwrap();
    let b = Polygon::new(vec![
        Vec2::new(0.2, -0.15),
        Vec2::new(0.6, 0.3),
        Vec2::new(0.1, 0.9),
        Vec2::new(-0.3, 0.3),
    ])
    .unwrap();
    let d = overlap_detailed(a.vertices(), b.vertices()).unwrap();
    assert_eq!(d.crossings, 4);
    let ov = d.overlap;
    let n = perp(ov.p2 - ov.p1).normalize();
    let area = |bb: &[Vec2]| oracle(a.vertices(), bb).0;
    let h = 1e-6;
    // Translation: ∇A = −|S| n.
    let g = Vec2::new(
        (area(&shift(b.vertices(), Vec2::new(h, 0.0)))
            - area(&shift(b.vertices(), Vec2::new(-h, 0.0))))
            / (2.0 * h),
        (area(&shift(b.vertices(), Vec2::new(0.0, h)))
            - area(&shift(b.vertices(), Vec2::new(0.0, -h))))
            / (2.0 * h),
    );
    let s_len = (ov.p2 - ov.p1).norm();
    assert!(
        (g + s_len * n).norm() < 1e-6,
        "∇A = {g:?}, −|S|n = {:?}",
        -s_len * n
    );
    // Rotation about the contact point: dA/dθ = 0 (the force line passes through it).
    let c = ov.contact_point();
    let da = (area(&rotate(b.vertices(), c, h)) - area(&rotate(b.vertices(), c, -h))) / (2.0 * h);
    assert!(da.abs() < 1e-6, "dA/dθ about c = {da}");
}

fn shift(v: &[Vec2], d: Vec2) -> Vec<Vec2> {
    v.iter().map(|p| p + d).collect()
}

fn rotate(v: &[Vec2], c: Vec2, t: f64) -> Vec<Vec2> {
    let (s, co) = t.sin_cos();
    v.iter()
        .map(|p| {
            let d = p - c;
            c + Vec2::new(co * d.x - s * d.y, s * d.x + co * d.y)
        })
        .collect()
}

#[test]
fn two_crossings_force_line_through_midpoint() {
    // Feng & Owen: for two crossings dA/dθ about the midpoint of P1P2 vanishes.
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut checked = 0;
    for _ in 0..300 {
        let a = random_convex(&mut rng, 7, Vec2::zeros(), 1.0);
        let b = random_convex(&mut rng, 7, Vec2::new(1.2, 0.3), 1.0);
        let Some(d) = overlap_detailed(a.vertices(), b.vertices()) else {
            continue;
        };
        if d.crossings != 2 || d.overlap.area < 1e-3 {
            continue;
        }
        let c = d.overlap.contact_point();
        let h = 1e-6;
        let da = (oracle(a.vertices(), &rotate(b.vertices(), c, h)).0
            - oracle(a.vertices(), &rotate(b.vertices(), c, -h)).0)
            / (2.0 * h);
        assert!(da.abs() < 1e-6, "dA/dθ = {da}");
        checked += 1;
    }
    assert!(checked > 50, "{checked}");
}

#[test]
fn shared_collinear_edges_are_symmetric_and_energy_consistent() {
    // Axis-parallel rectangles on a grid of 1/8 cm (exact in binary): edges lie exactly on
    // each other's lines, as in the a = 0 square lattice pressed together or cells on walls.
    // The shared edges are split between the chains (module doc), so overlap(a, b) and
    // overlap(b, a) give the same shear line, and the shear line gives the central-difference
    // gradient of the area (the mean of the one-sided derivatives).
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let g = |r: &mut ChaCha8Rng, k: i32| (r.random_range(0..k) as f64) / 8.0;
    let mut shared_cases = 0;
    let mut energy_checked = 0;
    for _ in 0..3000 {
        let a = Polygon::rectangle(
            Vec2::zeros(),
            Vec2::new(1.0 + g(&mut rng, 8), 1.0 + g(&mut rng, 8)),
        )
        .unwrap();
        let lo = Vec2::new(g(&mut rng, 16) - 0.5, g(&mut rng, 16) - 0.5);
        let b = Polygon::rectangle(
            lo,
            lo + Vec2::new(0.25 + g(&mut rng, 12), 0.25 + g(&mut rng, 12)),
        )
        .unwrap();
        let (av, bv) = (a.vertices(), b.vertices());
        let Some(d) = overlap_detailed(av, bv) else {
            continue;
        };
        let back = overlap_detailed(bv, av).unwrap();
        let (o, ob) = (d.overlap, back.overlap);
        assert!((o.area - oracle(av, bv).0).abs() < 1e-15);
        assert_eq!(d.crossings, back.crossings);
        let collinear = av
            .iter()
            .any(|p| bv.iter().any(|q| p.x == q.x || p.y == q.y));
        if collinear {
            shared_cases += 1;
        }
        if d.crossings == 0 {
            continue;
        }
        assert!(
            (o.p1 - ob.p2).norm() < 1e-15 && (o.p2 - ob.p1).norm() < 1e-15,
            "swap changes the shear line: {o:?} vs {ob:?}\na = {av:?}\nb = {bv:?}"
        );
        // ∂A/∂x_b = R₋₉₀(P2 − P1) = (S_y, −S_x), by central differences of step 1/64.
        let s = o.p2 - o.p1;
        let h = 1.0 / 64.0;
        let area_at = |dx: Vec2| oracle(av, &bv.iter().map(|p| p + dx).collect::<Vec<_>>()).0;
        let gx = (area_at(Vec2::new(h, 0.0)) - area_at(Vec2::new(-h, 0.0))) / (2.0 * h);
        let gy = (area_at(Vec2::new(0.0, h)) - area_at(Vec2::new(0.0, -h))) / (2.0 * h);
        if gx.abs() + gy.abs() < 1e-12 {
            // Area stationary (a symmetric cross): the centroid-line fallback sets n.
            continue;
        }
        assert!(
            (gx - s.y).abs() < 1e-12 && (gy + s.x).abs() < 1e-12,
            "∇A = ({gx}, {gy}) vs ({}, {})\na = {av:?}\nb = {bv:?}",
            s.y,
            -s.x
        );
        if collinear {
            energy_checked += 1;
        }
    }
    assert!(
        shared_cases > 500 && energy_checked > 300,
        "{shared_cases} {energy_checked}"
    );
}

#[test]
fn square_lattice_pressed_contacts_sit_mid_strip() {
    // a = 0 lattice: unit squares; a neighbour pressed by δ along x or y makes a strip
    // overlap with two shared edges: contact point at the strip's centre either way round.
    let a = Polygon::rectangle(Vec2::zeros(), Vec2::new(1.0, 1.0)).unwrap();
    for (shift, n) in [
        (Vec2::new(0.875, 0.0), Vec2::new(1.0, 0.0)),
        (Vec2::new(0.0, 0.9375), Vec2::new(0.0, 1.0)),
        (Vec2::new(-0.875, 0.0), Vec2::new(-1.0, 0.0)),
    ] {
        let b = a.transformed(0.0, shift);
        for (x, y, sign) in [(&a, &b, 1.0), (&b, &a, -1.0)] {
            let o = overlap(x.vertices(), y.vertices()).unwrap();
            assert!((o.contact_point() - o.centroid).norm() < 1e-15, "{o:?}");
            let nn = perp(o.p2 - o.p1).normalize();
            assert!((nn - sign * n).norm() < 1e-15);
        }
    }
}

#[test]
fn nearly_coincident_many_sided_polygons_do_not_break_the_buffers() {
    // Two 32-gons whose boundaries nearly coincide everywhere: every side test is at the
    // round-off level, the worst case for the fixed clip buffers. The kernel must neither
    // panic nor lose the area.
    let mut rng = ChaCha8Rng::seed_from_u64(123);
    for _ in 0..2000 {
        let r = 0.5 + rng.random::<f64>();
        let c = Vec2::new(rng.random::<f64>() * 100.0, rng.random::<f64>() * 100.0);
        let a = Polygon::regular(32, c, r, 0.1).unwrap();
        let eps = 10f64.powf(-15.0 + 6.0 * rng.random::<f64>());
        let b = Polygon::regular(
            32,
            c + eps * Vec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5),
            r * (1.0 + eps * (rng.random::<f64>() - 0.5)),
            0.1 + eps * (rng.random::<f64>() - 0.5),
        )
        .unwrap();
        for (x, y) in [(&a, &b), (&b, &a)] {
            let o = overlap(x.vertices(), y.vertices()).expect("coincident polygons overlap");
            // The true overlap differs from A by at most perimeter × displacement ~ 2πr·ε·r.
            let tol = 1e-12 * a.area() + 10.0 * std::f64::consts::TAU * r * r * eps;
            assert!(
                (o.area - a.area().min(b.area())).abs() <= tol,
                "{} vs {}",
                o.area,
                a.area()
            );
            assert!(o.p1.x.is_finite() && o.p2.y.is_finite() && o.centroid.x.is_finite());
        }
    }
}
