//! Temporal coherence of the narrow phase: a pair's overlap changes little from one step to
//! the next, and so does its *topology*, the edges of the two polygons on which the two
//! boundary crossings lie. [`overlap_witnessed`] keeps that topology (or, for a listed pair
//! that does not touch, a separating edge) as an [`OverlapWitness`] per pair, and next step
//! first checks whether it still holds. The check is exact (below), so a stale witness costs a
//! fall-back to the general path, never a wrong result; nothing about the last step's
//! positions is trusted.
//!
//! # Why the check is exact
//! Take the subject `s` and clipper `c` of the general path and a candidate topology: P1 on
//! edge i1 of `s` and edge j1 of `c` (where the c-chain starts), P2 on edge i2 of `s` and edge
//! j2 of `c` (where it ends). The check asks that
//! * each crossing is proper: the endpoints of the edge of `s` lie strictly on opposite sides of
//!   the line of the edge of `c`, and vice versa, with the orientation of the crossing (at P1
//!   `s` leaves `c` and `c` enters `s`; at P2 the reverse); so P1 and P2 are interior points
//!   of both edges;
//! * the s-chain vertices s_{i2+1} … s_{i1} lie strictly inside `c` (all edge lines of `c`),
//!   and the c-chain vertices c_{j1+1} … c_{j2} strictly inside `s`;
//! * an empty chain (i1 = i2, or j1 = j2) has its two crossing points in the edge's
//!   direction (P2 before P1 along the edge of `s`, P1 before P2 along the edge of `c`).
//!
//! Then the arc A of ∂s from P2 to P1 lies in `c` and touches ∂c only at its ends, the arc B of
//! ∂c from P1 to P2 lies in `s` likewise, so A ∪ B is a simple closed curve inside ∂(s ∩ c);
//! the boundary of the convex set s ∩ c is itself a simple closed curve, and one simple closed
//! curve inside another is all of it: A ∪ B *is* the overlap's boundary, with exactly two
//! crossings and no shared edge — the normal case of the module doc of the overlap kernel, with
//! P1, P2 its crossing points. The signs are the floating-point side values the general path's
//! clipping also uses; only where one of them is within round-off of zero (a vertex on an
//! edge line, where the clipping itself is decided by round-off) can the witnessed path and the
//! general path see different topologies, and both results are then within round-off of the
//! exact one.
//!
//! The result is computed by [`from_chains`] from the topology alone, and the general path
//! finishes its normal outcome with the same function: whichever path a call takes, and
//! whatever witness it is handed, the result is bitwise the same (up to the round-off
//! ambiguity just described). A separating edge is checked against every vertex of the other
//! polygon (strictly outside: a separating axis, so the pair does not overlap).

// `!(x > 0.0)` rather than `x <= 0.0` throughout: a NaN side value must fail the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{
    OverlapDetail, OverlapScratch, Vec2, crossing, frame, general_out_of_line, mirrored,
    subject_first,
};
use crate::geometry::{MAX_VERTICES, Overlap};

/// What the overlap kernel learned about a pair of polygons, handed back to it on the next
/// call for the same pair (see [`overlap_witnessed`]). Indices are edges (edge k runs from
/// vertex k to vertex k + 1) of the call's first polygon `a` and second polygon `b`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OverlapWitness {
    /// Nothing known (a new pair, or a rare outcome: containment, shared edges, four or more
    /// crossings, a near-degenerate contact).
    #[default]
    Unknown,
    /// Two crossings: `[edge of a, edge of b]` at P1 (where the b-chain starts), then
    /// `[edge of a, edge of b]` at P2 (where it ends).
    Crossings([u8; 4]),
    /// The line of this edge of `a` has every vertex of `b` strictly outside.
    SeparatedByA(u8),
    /// The line of this edge of `b` has every vertex of `a` strictly outside.
    SeparatedByB(u8),
}

impl OverlapWitness {
    /// The same witness with the roles of `a` and `b` exchanged. At P1 of (b, a) — where the
    /// a-chain starts, i.e. P2 of (a, b) — the edges are those of P2 in the other order.
    #[inline(always)]
    pub fn swapped(self) -> Self {
        match self {
            OverlapWitness::Unknown => OverlapWitness::Unknown,
            OverlapWitness::Crossings([a1, b1, a2, b2]) => {
                OverlapWitness::Crossings([b2, a2, b1, a1])
            }
            OverlapWitness::SeparatedByA(k) => OverlapWitness::SeparatedByB(k),
            OverlapWitness::SeparatedByB(k) => OverlapWitness::SeparatedByA(k),
        }
    }
}

/// As [`super::overlap_with`], for a caller that keeps one `witness` per pair of polygons
/// (initially [`OverlapWitness::Unknown`]) and hands it back on every call for that pair: the
/// witness is checked exactly (module doc) and, when it still holds, the overlap follows from
/// it at a fraction of the general path's cost; otherwise the general path runs and leaves a
/// new witness. The result does not depend on the witness (module doc: bitwise, but for
/// contacts decided by round-off), so the caller may reset or lose witnesses at any time; a
/// pair whose bounding boxes do not overlap returns `None` at once and leaves the witness as
/// it was. No heap allocation.
///
/// # Panics
/// If either slice has more than [`MAX_VERTICES`] vertices.
#[inline]
pub fn overlap_witnessed(
    scratch: &mut OverlapScratch,
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
    witness: &mut OverlapWitness,
) -> Option<Overlap> {
    let (n, m) = (a.len(), b.len());
    assert!(
        n <= MAX_VERTICES && m <= MAX_VERTICES,
        "overlap: polygons are limited to MAX_VERTICES = {MAX_VERTICES} vertices"
    );
    if n < 3 || m < 3 {
        return None;
    }
    // The general path's subject, clipper and frame (see `general`).
    let swap = subject_first(b_box, a_box);
    let (s, c) = if swap { (b, a) } else { (a, b) };
    let o = frame(a_box, b_box)?;
    let w = if swap { witness.swapped() } else { *witness };
    match w {
        OverlapWitness::Crossings(topo) => {
            if let Some(d) = from_chains(&mut scratch.chain, s, c, o, topo) {
                return Some(if swap { mirrored(d) } else { d }.overlap);
            }
        }
        OverlapWitness::SeparatedByA(k) => {
            if separates(s, k as usize, c, o) {
                return None;
            }
        }
        OverlapWitness::SeparatedByB(k) => {
            if separates(c, k as usize, s, o) {
                return None;
            }
        }
        OverlapWitness::Unknown => {}
    }
    let (r, w) = general_out_of_line(scratch, a, a_box, b, b_box);
    *witness = w;
    r.map(|d| d.overlap)
}

/// `p[k] − o` as a coordinate pair.
#[inline(always)]
fn local(p: &[Vec2], k: usize, (ox, oy): (f64, f64)) -> (f64, f64) {
    (p[k].x - ox, p[k].y - oy)
}

/// The index after `k` on a ring of `n`.
#[inline(always)]
fn next(k: usize, n: usize) -> usize {
    if k + 1 == n { 0 } else { k + 1 }
}

/// The side value of point (x, y) for the line from q along e (positive on the left: inside
/// a counter-clockwise polygon), the same expression as the clipping's.
#[inline(always)]
fn side(ex: f64, ey: f64, qx: f64, qy: f64, x: f64, y: f64) -> f64 {
    ex * (y - qy) - ey * (x - qx)
}

/// Whether the points `(x[t], y[t])` (local frame) lie strictly inside the convex polygon `q`:
/// strictly left of every edge line (`q` in world coordinates, shifted by `o` as the clipping
/// shifts it).
#[inline(always)]
fn strictly_inside(x: &[f64], y: &[f64], q: &[Vec2], (ox, oy): (f64, f64)) -> bool {
    let last = q[q.len() - 1];
    let q0 = (last.x - ox, last.y - oy);
    // One point at a time: the chains are short (one or two vertices, mostly), and the loop
    // over the edges then carries nothing but the previous vertex.
    for (&px, &py) in x.iter().zip(y) {
        let (mut qx, mut qy) = q0;
        for v in q {
            let (rx, ry) = (v.x - ox, v.y - oy);
            if !(side(rx - qx, ry - qy, qx, qy, px, py) > 0.0) {
                return false;
            }
            (qx, qy) = (rx, ry);
        }
    }
    true
}

/// Room for the vertices of an overlap polygon after P1 (the general path's ring capacity).
const CHAIN_CAP: usize = 2 * MAX_VERTICES + 2;

/// Working memory of [`from_chains`]: the overlap polygon's vertices after P1, local frame.
#[derive(Clone)]
pub(super) struct ChainBuf {
    x: [f64; CHAIN_CAP],
    y: [f64; CHAIN_CAP],
}

impl Default for ChainBuf {
    fn default() -> Self {
        ChainBuf {
            x: [0.0; CHAIN_CAP],
            y: [0.0; CHAIN_CAP],
        }
    }
}

/// The overlap of `s` and `c` (counter-clockwise, `s` the general path's subject) if the
/// candidate topology `[i1, j1, i2, j2]` (edges of `s` and `c` at P1, then at P2) is the true
/// one by the exact check of the module doc; `None` if it is not. The overlap polygon is
/// P1, c_{j1+1} … c_{j2}, P2, s_{i2+1} … s_{i1}, in the local frame centred at `o` (the
/// clipping's frame and side values; the crossing points interpolated as the clipping does,
/// along the edge of `s`); its area and centroid by the shoelace formula about P1.
#[inline(always)]
pub(super) fn from_chains(
    buf: &mut ChainBuf,
    s: &[Vec2],
    c: &[Vec2],
    o: (f64, f64),
    topo: [u8; 4],
) -> Option<OverlapDetail> {
    let (n, m) = (s.len(), c.len());
    let [i1, j1, i2, j2] = topo.map(usize::from);
    if i1 >= n || i2 >= n || j1 >= m || j2 >= m {
        return None;
    }
    // P1: s leaves c through edge j1, c enters s through edge i1.
    let (q1x, q1y) = local(c, j1, o);
    let (r1x, r1y) = local(c, next(j1, m), o);
    let (e1x, e1y) = (r1x - q1x, r1y - q1y);
    let (a0x, a0y) = local(s, i1, o);
    let (a1x, a1y) = local(s, next(i1, n), o);
    let sa0 = side(e1x, e1y, q1x, q1y, a0x, a0y);
    let sa1 = side(e1x, e1y, q1x, q1y, a1x, a1y);
    if !(sa0 > 0.0 && sa1 < 0.0) {
        return None;
    }
    let (f1x, f1y) = (a1x - a0x, a1y - a0y);
    if !(side(f1x, f1y, a0x, a0y, q1x, q1y) < 0.0 && side(f1x, f1y, a0x, a0y, r1x, r1y) > 0.0) {
        return None;
    }
    // P2: s enters c through edge j2, c leaves s through edge i2.
    let (q2x, q2y) = local(c, j2, o);
    let (r2x, r2y) = local(c, next(j2, m), o);
    let (e2x, e2y) = (r2x - q2x, r2y - q2y);
    let (b0x, b0y) = local(s, i2, o);
    let (b1x, b1y) = local(s, next(i2, n), o);
    let sb0 = side(e2x, e2y, q2x, q2y, b0x, b0y);
    let sb1 = side(e2x, e2y, q2x, q2y, b1x, b1y);
    if !(sb0 < 0.0 && sb1 > 0.0) {
        return None;
    }
    let (f2x, f2y) = (b1x - b0x, b1y - b0y);
    if !(side(f2x, f2y, b0x, b0y, q2x, q2y) > 0.0 && side(f2x, f2y, b0x, b0y, r2x, r2y) < 0.0) {
        return None;
    }
    let (x1, y1) = crossing(a0x, a0y, sa0, a1x, a1y, sa1);
    let (x2, y2) = crossing(b0x, b0y, sb0, b1x, b1y, sb1);
    // The chains; an empty one has its two crossing points in the edge's direction.
    let ns = if i1 >= i2 { i1 - i2 } else { i1 + n - i2 };
    let nc = if j2 >= j1 { j2 - j1 } else { j2 + m - j1 };
    if ns == 0 && !((x1 - x2) * f1x + (y1 - y2) * f1y > 0.0) {
        return None;
    }
    if nc == 0 && !((x2 - x1) * e1x + (y2 - y1) * e1y > 0.0) {
        return None;
    }
    if ns + nc == 0 {
        return None;
    }
    // The overlap polygon after P1: c_{j1+1} … c_{j2}, P2, s_{i2+1} … s_{i1}.
    let nq = nc + 1 + ns;
    let (qx, qy) = (&mut buf.x[..nq], &mut buf.y[..nq]);
    let mut k = j1;
    for t in 0..nc {
        k = next(k, m);
        (qx[t], qy[t]) = local(c, k, o);
    }
    (qx[nc], qy[nc]) = (x2, y2);
    let mut k = i2;
    for t in nc + 1..nq {
        k = next(k, n);
        (qx[t], qy[t]) = local(s, k, o);
    }
    // Containment (module doc).
    if !strictly_inside(&qx[nc + 1..], &qy[nc + 1..], c, o)
        || !strictly_inside(&qx[..nc], &qy[..nc], s, o)
    {
        return None;
    }

    // Shoelace area and centroid about P1 (as the clipping's, about its first vertex).
    let mut a2 = 0.0;
    let (mut sx, mut sy) = (0.0, 0.0);
    let (mut px, mut py) = (qx[0] - x1, qy[0] - y1);
    for (&x, &y) in qx[1..].iter().zip(&qy[1..]) {
        let (rx, ry) = (x - x1, y - y1);
        let cr = px * ry - py * rx;
        a2 += cr;
        sx += (px + rx) * cr;
        sy += (py + ry) * cr;
        (px, py) = (rx, ry);
    }
    let area = 0.5 * a2;
    if !(area > 0.0 && area.is_finite()) {
        return None;
    }
    let (ox, oy) = o;
    let o = Vec2::new(ox, oy);
    let centroid = Vec2::new(x1 + sx / (6.0 * area), y1 + sy / (6.0 * area));
    Some(OverlapDetail {
        overlap: Overlap {
            area,
            centroid: centroid + o,
            p1: Vec2::new(x1, y1) + o,
            p2: Vec2::new(x2, y2) + o,
        },
        crossings: 2,
        vertices: 1 + nq,
    })
}

/// Whether the line of edge `k` of `p` has every vertex of `q` strictly outside (a separating
/// axis: the polygons do not overlap).
#[inline(always)]
fn separates(p: &[Vec2], k: usize, q: &[Vec2], o: (f64, f64)) -> bool {
    if k >= p.len() {
        return false;
    }
    let (ax, ay) = local(p, k, o);
    let (bx, by) = local(p, next(k, p.len()), o);
    let (ex, ey) = (bx - ax, by - ay);
    (0..q.len()).all(|i| {
        let (x, y) = local(q, i, o);
        side(ex, ey, ax, ay, x, y) < 0.0
    })
}

/// A separating edge for a pair the general path found disjoint, in the terms of `s` = a,
/// `c` = b; [`OverlapWitness::Unknown`] if no edge line separates strictly (touching pairs).
pub(super) fn separation(s: &[Vec2], c: &[Vec2], o: (f64, f64)) -> OverlapWitness {
    if let Some(k) = (0..c.len()).find(|&k| separates(c, k, s, o)) {
        return OverlapWitness::SeparatedByB(k as u8);
    }
    if let Some(k) = (0..s.len()).find(|&k| separates(s, k, c, o)) {
        return OverlapWitness::SeparatedByA(k as u8);
    }
    OverlapWitness::Unknown
}
