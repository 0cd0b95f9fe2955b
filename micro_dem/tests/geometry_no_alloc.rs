//! The narrow phase and the contact law never touch the heap: a counting global allocator
//! sees no allocation while thousands of overlaps (all branches: two and four crossings, shared
//! edges, containment, disjoint; the general and the witnessed path, with right and wrong
//! witnesses) and force evaluations run.
//!
//! The count is per thread: the test harness's own threads (its reporter and timers) may
//! allocate at any moment, and a global counter would charge those to the kernel.

use micro_dem::contact::{Body, ContactLaw};
use micro_dem::geometry::{
    OverlapScratch, OverlapWitness, Polygon, Vec2, bounding_box, overlap, overlap_detailed,
    overlap_witnessed,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // const-initialized, so reading it never allocates (and never re-enters the allocator)
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs_on_this_thread() -> usize {
    ALLOCS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // try_with: during thread teardown the slot may be gone; those allocations are not ours
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, new_size) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn overlap_and_law_do_not_allocate() {
    let sq = |x0: f64, y0: f64, x1: f64, y1: f64| {
        Polygon::rectangle(Vec2::new(x0, y0), Vec2::new(x1, y1)).unwrap()
    };
    let hex = Polygon::regular(6, Vec2::zeros(), 1.0, 0.1).unwrap();
    let big = Polygon::regular(32, Vec2::zeros(), 1.0, 0.0).unwrap();
    let pairs: Vec<(Polygon, Polygon)> = vec![
        (sq(0.0, 0.0, 1.0, 1.0), sq(0.9, -0.5, 2.0, 1.5)), // two crossings
        (sq(0.0, 0.0, 1.0, 1.0), sq(0.875, 0.0, 1.875, 1.0)), // shared edges
        (sq(-2.0, -0.5, 2.0, 0.5), sq(-0.5, -2.0, 0.5, 2.0)), // four crossings, S = 0
        (sq(0.0, 0.0, 10.0, 10.0), sq(4.0, 4.0, 5.0, 5.0)), // containment
        (sq(0.0, 0.0, 1.0, 1.0), sq(2.0, 0.0, 3.0, 1.0)),  // disjoint
        (hex.clone(), hex.transformed(0.3, Vec2::new(1.5, 0.2))),
        (big.clone(), big.transformed(1e-3, Vec2::new(1e-3, 0.0))), // 32 + 32 vertices
    ];
    let law = ContactLaw {
        e_p: 100.0,
        gamma_n: 1e5,
        gamma_t: 1e5,
        mu: 0.5,
    };
    let body = |p: &Polygon| Body {
        x: p.centroid(),
        v: Vec2::new(0.1, -0.2),
        omega: 0.3,
        mass: 1.0,
        d: p.equivalent_diameter(),
    };
    let bodies: Vec<(Body, Body)> = pairs.iter().map(|(a, b)| (body(a), body(b))).collect();
    let boxes: Vec<([f64; 4], [f64; 4])> = pairs
        .iter()
        .map(|(a, b)| {
            let f = |p: &Polygon| {
                let (lo, hi) = bounding_box(p.vertices());
                [lo.x, lo.y, hi.x, hi.y]
            };
            (f(a), f(b))
        })
        .collect();
    // The witnessed path as the sim runs it: one witness per pair, kept across calls, and a
    // wrong witness every other round (its check fails and the general path runs).
    let mut witnesses = vec![OverlapWitness::Unknown; pairs.len()];
    let mut scratch = OverlapScratch::default();
    let before = allocs_on_this_thread();
    let mut acc = 0.0;
    for round in 0..1000 {
        for (((a, b), (ab, bb)), w) in pairs.iter().zip(&boxes).zip(&mut witnesses) {
            if round % 2 == 1 {
                *w = OverlapWitness::Crossings([0, 1, 2, 0]);
            }
            let (av, bv) = (a.vertices(), b.vertices());
            if let Some(o) = overlap_witnessed(&mut scratch, av, ab, bv, bb, w) {
                acc += o.area;
            }
        }
        for ((a, b), (bi, bj)) in pairs.iter().zip(&bodies) {
            if let Some(d) = overlap_detailed(a.vertices(), b.vertices()) {
                acc += d.overlap.area + d.crossings as f64;
                acc += law.force(&d.overlap, bi, bj).f_n;
            }
            if let Some(o) = overlap(b.vertices(), a.vertices()) {
                acc += o.area;
            }
        }
    }
    let after = allocs_on_this_thread();
    // the counter itself must work, or the zero below proves nothing
    let probe = std::hint::black_box(vec![acc; 3]);
    assert_eq!(
        allocs_on_this_thread(),
        after + 1,
        "the counting allocator saw no allocation"
    );
    drop(probe);
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "the hot path allocated {} times",
        after - before
    );
}
