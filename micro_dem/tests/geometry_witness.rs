//! The witnessed overlap kernel (temporal coherence of the narrow phase) against the clipping
//! reference, on random convex polygons and on the degenerate cases the kernel's module doc
//! singles out: near-touching pairs, exactly collinear (shared) edges, containment, four or
//! more crossings, walls.
//!
//! * `kernel_matches_the_clipping_reference`: the kernel's result (the clipping, its normal
//!   outcome finished from the crossing topology) against the clipping alone, the kernel as it
//!   was before (`overlap_clipped_reference`): the same outcome (overlap or not, crossing and
//!   vertex count), area and centroid to round-off, P1 and P2 to round-off scaled by the
//!   conditioning of the crossing (tolerances below).
//! * `any_witness_gives_the_general_result`: whatever witness the kernel is handed — every
//!   candidate topology and separating edge of the pair, right or wrong — it returns bitwise
//!   the result of the general path, and a wrong witness is always refused (the caller's
//!   witness is replaced by the general path's). This is the exactness claim of the check.
//! * `witnessed_motion_is_bitwise_the_general_path`: a pair moved by small rigid motions over
//!   many steps with one persistent witness, as the sim's narrow phase keeps it: bitwise the
//!   general path at every step.
//!
//! Tolerances (kernel vs reference): both compute the same polygon in the same local frame,
//! with coordinates of size L (the larger box extent); they differ only in how the crossing
//! points are rounded. A crossing point of two edges meeting at angle θ is determined to
//! ε·L/sin θ (ε the unit round-off), so P1 and P2 are asserted to 64 ε L (1 + 1/sin θ) — a
//! few ulps of L for well-conditioned crossings. Area and centroid, as in the oracle test:
//! |ΔA| ≤ 1e-12 A + 1e-14 L² (relative 1e-12 above 1e-2 L², a round-off floor of about 50
//! ulps of L² for slivers) and |Δc| ≤ 1e-12 L + the P tolerance.

use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::{
    OverlapDetail, OverlapScratch, OverlapWitness, Polygon, Vec2, bounding_box, cross,
    overlap_clipped_reference, overlap_detailed, overlap_with, overlap_witnessed,
};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

mod common;
use common::random_convex;

fn bx(p: &[Vec2]) -> [f64; 4] {
    let (lo, hi) = bounding_box(p);
    [lo.x, lo.y, hi.x, hi.y]
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon {
    Polygon::rectangle(Vec2::new(x0, y0), Vec2::new(x1, y1)).unwrap()
}

/// A dense Voronoi sample (a = 1), built once.
fn tessellation() -> &'static micro_dem::generate::Tessellation {
    static T: OnceLock<micro_dem::generate::Tessellation> = OnceLock::new();
    T.get_or_init(|| {
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let region = Region::Rectangle {
            min: Vec2::zeros(),
            max: Vec2::new(8.0, 8.0),
        };
        dense_specimen(&region, 1.0, 1.0, &mut rng).unwrap()
    })
}

/// The kinds of pair the tests draw from.
const KINDS: u8 = 7;

/// A pair of polygons of the given kind (see the match), at most `max_n` vertices each.
fn pair(kind: u8, seed: u64, max_n: usize) -> (Polygon, Polygon) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    match kind {
        // Random shapes and placements: disjoint, two crossings, more, containment.
        0 => {
            let n = rng.random_range(3..=max_n);
            let m = rng.random_range(3..=max_n);
            let a = random_convex(&mut rng, n, Vec2::zeros(), 1.0);
            let off = Vec2::new(
                rng.random::<f64>() * 3.0 - 1.5,
                rng.random::<f64>() * 3.0 - 1.5,
            );
            let size = [0.05, 0.5, 1.0, 3.0][rng.random_range(0..4)];
            (a, random_convex(&mut rng, m, off, size))
        }
        // Voronoi neighbours pressed together by 1e-4 … 1e-2 of their size, slightly rotated,
        // far from the origin (the sim's common case).
        1 => {
            let t = tessellation();
            let e = &t.neighbours[rng.random_range(0..t.neighbours.len())];
            let (a, b) = (&t.cells[e.i], &t.cells[e.j]);
            let d = (b.centroid() - a.centroid()).normalize();
            let depth = 10f64.powf(-rng.random_range(2.0..4.0));
            let rot = 0.02 * (rng.random::<f64>() - 0.5);
            let p = a.transformed(rot, Vec2::zeros());
            let far = Vec2::new(300.0, -170.0);
            let p = p.transformed(0.0, a.centroid() - p.centroid() + depth * d + far);
            (p, b.transformed(0.0, far))
        }
        // Near-touching: b moved along a random direction to a depth of 1e-12 … 1e-6 of the
        // size past the first touch (found by bisection on the reference).
        2 => {
            let n = rng.random_range(3..=max_n);
            let m = rng.random_range(3..=max_n);
            let a = random_convex(&mut rng, n, Vec2::zeros(), 1.0);
            let (s, c) = (rng.random::<f64>() * std::f64::consts::TAU).sin_cos();
            let dir = Vec2::new(c, s);
            let b0 = random_convex(&mut rng, m, 5.0 * dir, 1.0);
            let at = |t: f64| b0.transformed(0.0, -t * dir);
            let (mut lo, mut hi) = (0.0, 10.0);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if overlap_clipped_reference(a.vertices(), at(mid).vertices()).is_some() {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let depth = 10f64.powf(-rng.random_range(6.0..12.0));
            (a, at(hi + depth))
        }
        // Exactly collinear (shared) edges: dyadic rectangles of the a = 0 lattice, sharing
        // both long edges, the lower one or the upper one (and the same turned by 90°).
        3 => {
            let k = rng.random_range(1..8);
            let d = 1.0 - 0.5f64.powi(k);
            let w = [1.0, 0.5, 2.0][rng.random_range(0..3)];
            let (y0, y1) = [(0.0, 1.0), (0.0, 0.5), (-0.5, 1.0)][rng.random_range(0..3)];
            let a = rect(0.0, 0.0, 1.0, 1.0);
            let b = if rng.random::<bool>() {
                rect(d, y0, d + w, y1)
            } else {
                rect(y0, d, y1, d + w)
            };
            (a, b)
        }
        // Containment, either way round.
        4 => {
            let big = random_convex(&mut rng, max_n, Vec2::zeros(), 3.0);
            let k = rng.random_range(3..=max_n);
            let small = random_convex(&mut rng, k, big.centroid(), 0.05);
            if rng.random::<bool>() {
                (big, small)
            } else {
                (small, big)
            }
        }
        // Four or more crossings: a regular k-gon against a rotated copy (2k crossings), or a
        // bar through a polygon (four).
        5 => {
            if rng.random::<bool>() {
                let k = rng.random_range(3..=max_n.min(8));
                let c = Vec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * 0.05;
                let a = Polygon::regular(k, Vec2::zeros(), 1.0, 0.0).unwrap();
                let b = Polygon::regular(k, c, 1.0, std::f64::consts::PI / k as f64).unwrap();
                (a, b)
            } else {
                let k = rng.random_range(3..=max_n);
                let a = random_convex(&mut rng, k, Vec2::zeros(), 0.6);
                let (s, c) = (rng.random::<f64>() * std::f64::consts::PI).sin_cos();
                let bar = rect(-3.0, -0.05, 3.0, 0.05);
                (
                    a,
                    bar.transformed(0.0, Vec2::zeros())
                        .transformed(s.atan2(c), Vec2::zeros()),
                )
            }
        }
        // A cell against a wall (a long platen), either way round.
        _ => {
            let wall = rect(-50.0, -2.0, 50.0, 0.0);
            let c = Vec2::new(
                rng.random::<f64>() * 80.0 - 40.0,
                rng.random::<f64>() * 0.6 - 0.05,
            );
            let k = rng.random_range(3..=max_n);
            let p = random_convex(&mut rng, k, c, 0.5);
            if rng.random::<bool>() {
                (wall, p)
            } else {
                (p, wall)
            }
        }
    }
}

/// The size scale: the larger box extent.
fn scale(a: &[Vec2], b: &[Vec2]) -> f64 {
    let e = |p: &[Vec2]| {
        let (lo, hi) = bounding_box(p);
        (hi - lo).amax()
    };
    e(a).max(e(b))
}

/// The general path's result and witness (a fresh witness always takes it).
fn general(a: &[Vec2], b: &[Vec2]) -> (Option<micro_dem::geometry::Overlap>, OverlapWitness) {
    let mut w = OverlapWitness::Unknown;
    let r = overlap_witnessed(&mut OverlapScratch::default(), a, &bx(a), b, &bx(b), &mut w);
    (r, w)
}

/// 1/sin of the angle between edge `i` of `p` and edge `j` of `q`.
fn inv_sin(p: &[Vec2], i: usize, q: &[Vec2], j: usize) -> f64 {
    let e = p[(i + 1) % p.len()] - p[i];
    let f = q[(j + 1) % q.len()] - q[j];
    e.norm() * f.norm() / cross(e, f).abs()
}

fn check_against_reference(a: &[Vec2], b: &[Vec2]) -> Result<(), TestCaseError> {
    let l = scale(a, b);
    let new = overlap_detailed(a, b);
    let old = overlap_clipped_reference(a, b);
    let (Some(d), Some(r)) = (new, old) else {
        prop_assert_eq!(
            new.is_some(),
            old.is_some(),
            "overlap or not: {:?} vs {:?}",
            new,
            old
        );
        return Ok(());
    };
    let OverlapDetail {
        overlap: o,
        crossings,
        vertices,
    } = d;
    prop_assert_eq!(crossings, r.crossings);
    prop_assert_eq!(vertices, r.vertices);
    let ro = r.overlap;
    prop_assert!(
        (o.area - ro.area).abs() <= 1e-12 * ro.area + 1e-14 * l * l,
        "area {} vs {}",
        o.area,
        ro.area
    );
    let eps = f64::EPSILON;
    // Both results are computed in a local frame and shifted back to world coordinates at the
    // end: that last sum rounds each coordinate to half an ulp of its magnitude, in each result
    // independently, so they may differ by ε |x| per component whatever the local accuracy
    // (a pair placed 350 cm from the origin: 7.7e-14, more than the local terms for a 3 cm
    // polygon).
    let far = a
        .iter()
        .chain(b)
        .map(|v| v.x.abs().max(v.y.abs()))
        .fold(0.0, f64::max);
    let world = 2.0 * eps * far;
    // P1 and P2 are the crossing points only in the normal case; elsewhere they come from the
    // same rare-case code in both (bitwise equal but for the area and centroid they use).
    let local = match general(a, b).1 {
        OverlapWitness::Crossings([a1, b1, a2, b2]) => {
            let k = inv_sin(a, a1 as usize, b, b1 as usize).max(inv_sin(
                a,
                a2 as usize,
                b,
                b2 as usize,
            ));
            64.0 * eps * l * (1.0 + k)
        }
        _ => {
            prop_assert!(crossings != 2 || vertices > 0);
            // Shoelace round-off through the centroid-based rules: of the centroid's order.
            64.0 * eps * l + 1e-14 * l * l * l / ro.area
        }
    };
    let tol_p = world + local;
    prop_assert!(
        (o.centroid - ro.centroid).norm() <= 1e-12 * l + tol_p + 1e-14 * l * l * l / ro.area,
        "centroid {:?} vs {:?}",
        o.centroid,
        ro.centroid
    );
    prop_assert!(
        (o.p1 - ro.p1).norm() <= tol_p,
        "P1 {:?} vs {:?} (tol {tol_p:e})",
        o.p1,
        ro.p1
    );
    prop_assert!(
        (o.p2 - ro.p2).norm() <= tol_p,
        "P2 {:?} vs {:?} (tol {tol_p:e})",
        o.p2,
        ro.p2
    );
    Ok(())
}

/// Every candidate witness of the pair: all topologies (a1, b1, a2, b2) and separating edges.
fn all_witnesses(n: usize, m: usize) -> Vec<OverlapWitness> {
    let mut v = vec![OverlapWitness::Unknown];
    for a1 in 0..n as u8 {
        for b1 in 0..m as u8 {
            for a2 in 0..n as u8 {
                for b2 in 0..m as u8 {
                    v.push(OverlapWitness::Crossings([a1, b1, a2, b2]));
                }
            }
        }
    }
    v.extend((0..n as u8).map(OverlapWitness::SeparatedByA));
    v.extend((0..m as u8).map(OverlapWitness::SeparatedByB));
    v
}

fn check_all_witnesses(a: &[Vec2], b: &[Vec2]) -> Result<(), TestCaseError> {
    let (ab, bb) = (bx(a), bx(b));
    let (want, g) = general(a, b);
    // The general path without a witness, through the plain entry point.
    let plain = overlap_with(&mut OverlapScratch::default(), a, &ab, b, &bb);
    prop_assert_eq!(plain, want);
    // Disjoint boxes end the call before the witness is looked at (and leave it alone).
    let boxes_meet = ab[0].max(bb[0]) < ab[2].min(bb[2]) && ab[1].max(bb[1]) < ab[3].min(bb[3]);
    let mut scratch = OverlapScratch::default();
    let mut accepted = 0;
    for w0 in all_witnesses(a.len(), b.len()) {
        let mut w = w0;
        let got = overlap_witnessed(&mut scratch, a, &ab, b, &bb, &mut w);
        prop_assert_eq!(got, want, "witness {:?} (general {:?})", w0, g);
        if !boxes_meet {
            prop_assert!(want.is_none() && w == w0);
            continue;
        }
        if w0 != g && w == w0 {
            // Kept: the check accepted it. Only a true separating edge may be kept besides
            // the general path's own witness.
            match w0 {
                OverlapWitness::SeparatedByA(_) | OverlapWitness::SeparatedByB(_) => {
                    prop_assert!(want.is_none());
                }
                _ => prop_assert!(false, "wrong witness {:?} accepted (general {:?})", w0, g),
            }
        } else if w0 != g {
            prop_assert_eq!(w, g);
        }
        if matches!(w0, OverlapWitness::Crossings(_)) && w == w0 {
            accepted += 1;
        }
    }
    // Exactly one topology holds if the general path found one (its own), none otherwise.
    if boxes_meet {
        prop_assert_eq!(
            accepted,
            usize::from(matches!(g, OverlapWitness::Crossings(_)))
        );
    }
    Ok(())
}

/// The pair on which the comparison with the reference once failed (a fresh-clone CI run):
/// 350 cm from the origin, where rounding the results back to world coordinates alone differs
/// by 5.7e-14, above the local-frame tolerance of a 3 cm polygon. Kept as a fixed case: the
/// proptest regression file is not read for integration tests.
#[test]
fn kernel_matches_the_reference_far_from_the_origin() {
    reference_both_ways(1, 11_360_684_191_680_271_893).unwrap();
}

/// [`check_against_reference`] on the generated pair of `kind` and `seed`, in both orders.
fn reference_both_ways(kind: u8, seed: u64) -> Result<(), TestCaseError> {
    let (a, b) = pair(kind, seed, 16);
    check_against_reference(a.vertices(), b.vertices())?;
    check_against_reference(b.vertices(), a.vertices())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10000, .. ProptestConfig::default() })]

    #[test]
    fn kernel_matches_the_clipping_reference(kind in 0..KINDS, seed in any::<u64>()) {
        reference_both_ways(kind, seed)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, .. ProptestConfig::default() })]

    #[test]
    fn any_witness_gives_the_general_result(kind in 0..KINDS, seed in any::<u64>()) {
        let (a, b) = pair(kind, seed, 7);
        check_all_witnesses(a.vertices(), b.vertices())?;
        check_all_witnesses(b.vertices(), a.vertices())?;
    }

    #[test]
    fn witnessed_motion_is_bitwise_the_general_path(kind in 0..KINDS, seed in any::<u64>()) {
        let (a, b) = pair(kind, seed, 12);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let l = scale(a.vertices(), b.vertices());
        let mut scratch = OverlapScratch::default();
        let (mut wab, mut wba) = (OverlapWitness::Unknown, OverlapWitness::Unknown);
        let mut p = b.clone();
        for _ in 0..40 {
            // A small rigid motion of b about its centroid (1e-3 of the size per step).
            let rot = 2e-3 * (rng.random::<f64>() - 0.5);
            let sh = Vec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * 1e-3 * l;
            let c = p.centroid();
            let q = p.transformed(rot, Vec2::zeros());
            p = q.transformed(0.0, c - q.centroid() + sh);
            let (av, pv) = (a.vertices(), p.vertices());
            let (ab, pb) = (bx(av), bx(pv));
            let want = overlap_with(&mut OverlapScratch::default(), av, &ab, pv, &pb);
            let got = overlap_witnessed(&mut scratch, av, &ab, pv, &pb, &mut wab);
            prop_assert_eq!(got, want);
            let want = overlap_with(&mut OverlapScratch::default(), pv, &pb, av, &ab);
            let got = overlap_witnessed(&mut scratch, pv, &pb, av, &ab, &mut wba);
            prop_assert_eq!(got, want);
        }
    }
}

/// The witness of (b, a) is that of (a, b) with the roles exchanged.
#[test]
fn witness_of_the_swapped_pair_is_the_swapped_witness() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut seen = 0;
    for _ in 0..2000 {
        let (a, b) = pair(rng.random_range(0..KINDS), rng.random(), 10);
        let (_, w) = general(a.vertices(), b.vertices());
        let (_, v) = general(b.vertices(), a.vertices());
        if matches!(w, OverlapWitness::Crossings(_)) {
            seen += 1;
        }
        assert_eq!(v, w.swapped());
    }
    assert!(seen > 400, "{seen} two-crossing pairs");
}

/// The pair generator covers what the property tests claim to test: per kind, how often the
/// overlap is a normal two-crossing one (with a witness), a rare one (shared edges,
/// containment, four or more crossings), or none.
#[test]
fn the_generated_pairs_cover_every_case() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for kind in 0..KINDS {
        let (mut two, mut rare, mut none, mut four, mut zero) = (0, 0, 0, 0, 0);
        for _ in 0..300 {
            let (a, b) = pair(kind, rng.random(), 12);
            let (r, w) = general(a.vertices(), b.vertices());
            let d = overlap_detailed(a.vertices(), b.vertices());
            match (r, w) {
                (None, _) => none += 1,
                (Some(_), OverlapWitness::Crossings(_)) => two += 1,
                (Some(_), _) => rare += 1,
            }
            match d.map(|d| d.crossings) {
                Some(0) => zero += 1,
                Some(c) if c >= 4 => four += 1,
                _ => {}
            }
        }
        let ok = match kind {
            0 => two > 100 && none > 50 && four > 3 && zero > 3,
            1 | 2 => two > 280,
            3 => rare == 300,
            4 => zero == 300,
            5 => four > 250,
            _ => two > 100 && none > 30,
        };
        assert!(
            ok,
            "kind {kind}: {two} two-crossing, {rare} rare, {none} none, {four} ≥4, {zero} contained"
        );
    }
}
