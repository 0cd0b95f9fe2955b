//! Exact overlap of two convex polygons (seed sect. 3.4.1, fig. 3.6): the overlap polygon's
//! area A_p and centroid, and the shear line P1P2 through the points where the two boundaries
//! cross. This is the hot kernel of the DEM: it works on fixed-capacity stack buffers and never
//! allocates.
//!
//! This is the only overlap kernel: the sim's narrow phase calls [`overlap_witnessed`] with the
//! bounding boxes it computes once per particle and step, a scratch buffer per rayon task and
//! a witness per listed pair, everything else calls [`overlap`] or [`overlap_with`]; all give
//! bitwise the same result (up to the round-off ambiguity of near-degenerate contacts that the
//! doc of [`overlap_witnessed`]'s module describes).
//!
//! # Algorithm
//! The general path: Sutherland–Hodgman clipping of `a` by the edge lines of `b`, in a local
//! frame centred on the overlap of the two bounding boxes (so that the result does not lose
//! digits to the distance of the particles from the origin), on struct-of-arrays rings; only
//! the edges of `b` near `a` cost a pass (see `clip` for the culling, none of which changes a
//! result). Every edge of the clipped polygon carries a label: the edge of `a` or of `b` it lies
//! on. The overlap boundary is therefore a cycle of *a-chains* and *b-chains*; the vertices
//! where the label switches from one polygon to the other are exactly the points where the two
//! boundaries cross. In the normal outcome (two crossings, no shared edge) the edges at the two
//! crossings — the *topology* — are all the result depends on: it is recomputed from them by
//! `witness::from_chains`, which checks exactly that they are the true topology and builds the
//! overlap polygon P1, b-chain, P2, a-chain directly. That is also the witnessed path: a pair's
//! topology rarely changes between steps, so the sim hands last step's back and the check and
//! the construction alone run (about half the clipping's instructions); a listed pair that does
//! not touch keeps a separating edge instead. See the `witness` module.
//!
//! # The shear line (P1, P2)
//! * **Two crossings** (the normal case): P1 is where the b-chain starts and P2 where it ends,
//!   both exactly on both boundaries. The b-chain is the part of ∂b inside `a`, so
//!   n = e_3 × (P2 − P1)/|P2 − P1| points from `a` into `b`.
//! * **Four or more crossings** (the rare case of sect. 3.4.1, e.g. a corner poking through an
//!   edge while the rest of the contact is normal). The rule follows from the energy argument
//!   of Feng & Owen that the seed cites for the two-point case: translating `b` by δ changes
//!   A_p by δ·∫ n_b ds over the b-chains (n_b the outward normal of `b`), and
//!   ∫ n_b ds = −e_3 × S with S = Σ_b-chains (end − start); rotating `b` about a point o
//!   changes A_p at the rate −Σ_b-chains ½(|end − o|² − |start − o|²) = o·S − K with
//!   K = Σ ½(|end|² − |start|²).
//!   So the repulsion acts along n ∥ e_3 × S, on the line {o : o·S = K} (where it exerts no
//!   moment that the area's rotation derivative does not ask for). For two crossings this is
//!   exactly the perpendicular bisector of P1P2 with S = P2 − P1 (Feng & Owen's result), so the
//!   rule is the continuous extension of the two-point rule: when a short chain is born or
//!   vanishes, S and the line of action change continuously. The reported P1, P2 are
//!   c ∓ S/2 with c the point of the line of action nearest to the mean of the crossing
//!   points; they keep |P1P2| = |S| but are not on the boundaries. (Only c's position along n,
//!   which is within the overlap depth, can jump when the number of crossings changes.)
//!   Swapping `a` and `b` turns S into −S (the a-chains close the cycle), so the line is the
//!   same and the orientation flips, as it must.
//! * **Shared edges** (an edge of the overlap lying exactly on both boundaries: squares of
//!   the a = 0 lattice pressed together, cells on a wall). The clipping alone would give such
//!   an edge to whichever polygon was clipped, and the result would depend on the argument
//!   order. Instead a shared edge counts half to each polygon in S and K (the mean of the
//!   one-sided derivatives of A_p: the edge leaves the other polygon when `b` moves one way
//!   and stays on its boundary the other way), and a run of shared edges between an a-chain
//!   and a b-chain holds a crossing point at its arc-length midpoint. P1, P2 then follow the
//!   general rule above; two unit squares pressed by δ touch at the centre of their overlap
//!   strip, whichever comes first. Only exactly collinear edges (side values exactly 0) are
//!   shared; nearly collinear ones cross at a true point near an end, the limit of a slight
//!   rotation.
//! * **No crossing** (one polygon inside the other) or |S| ≈ 0 (a symmetric crossing of two
//!   bars, where the area is stationary under translation): n is the unit vector from the
//!   centroid of `a` to the centroid of `b` (e_x if they coincide), the contact point is the
//!   overlap centroid, and P1P2 is the segment of length 2√(A_p/π) along t through it.

#![allow(clippy::needless_range_loop)] // index loops over paired arrays read clearer here

mod witness;

pub use witness::{OverlapWitness, overlap_witnessed};

use super::polygon::{bbox, centroid_of, perp, signed_area};
use super::{MAX_VERTICES, Vec2};

/// Labels ≥ this are edges of `b`.
const B: u8 = MAX_VERTICES as u8;
/// Flag on a label: the edge lies on the boundaries of both polygons.
const SHARED: u8 = 0x80;

/// The overlap of two convex polygons (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlap {
    /// A_p, the overlap area (> 0).
    pub area: f64,
    /// Centroid of the overlap polygon.
    pub centroid: Vec2,
    /// Start of the shear line (see the module doc for the orientation and the rare cases).
    pub p1: Vec2,
    /// End of the shear line; e_3 × (p2 − p1) points from the first polygon into the second.
    pub p2: Vec2,
}

impl Overlap {
    /// The contact point: the midpoint of P1P2 (sect. 3.4.1, fig. 3.7).
    pub fn contact_point(&self) -> Vec2 {
        0.5 * (self.p1 + self.p2)
    }
}

/// [`Overlap`] plus how it was classified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlapDetail {
    pub overlap: Overlap,
    /// Number of points where the boundaries cross (even; 0 for containment).
    pub crossings: usize,
    /// Vertex count of the overlap polygon.
    pub vertices: usize,
}

/// Exact intersection of two convex counter-clockwise polygons given in the world frame; `None`
/// if they do not overlap (area 0, including touching). No heap allocation.
///
/// # Panics
/// If either slice has more than [`MAX_VERTICES`] vertices (a [`super::Polygon`] never has).
#[inline]
pub fn overlap(a: &[Vec2], b: &[Vec2]) -> Option<Overlap> {
    overlap_detailed(a, b).map(|d| d.overlap)
}

/// As [`overlap`], with the number of boundary crossings and the overlap polygon's vertex count.
pub fn overlap_detailed(a: &[Vec2], b: &[Vec2]) -> Option<OverlapDetail> {
    let ab = bounds(a);
    let bb = bounds(b);
    overlap_detailed_with(&mut OverlapScratch::default(), a, &ab, b, &bb)
}

/// As [`overlap`], for a caller that already has the bounding boxes `[x_min, y_min, x_max,
/// y_max]` (exactly the min/max of the vertices; the sim computes them once per step when it
/// places the vertices). Bitwise the same result as [`overlap`].
#[inline]
pub fn overlap_bounded(
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
) -> Option<Overlap> {
    overlap_with(&mut OverlapScratch::default(), a, a_box, b, b_box)
}

/// [`overlap_bounded`] with caller-provided working memory (the sim keeps one per rayon
/// task, so that a call does not even clear its buffers). Bitwise the same result as
/// [`overlap`]: the scratch only holds intermediate values.
#[inline]
pub fn overlap_with(
    scratch: &mut OverlapScratch,
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
) -> Option<Overlap> {
    overlap_detailed_with(scratch, a, a_box, b, b_box).map(|d| d.overlap)
}

/// [`overlap`] with caller-provided working memory: bitwise the same result, without
/// clearing a fresh scratch (about 4 KB) at every call — for callers that test many pairs.
#[inline]
pub fn overlap_in(scratch: &mut OverlapScratch, a: &[Vec2], b: &[Vec2]) -> Option<Overlap> {
    let (ab, bb) = (bounds(a), bounds(b));
    overlap_with(scratch, a, &ab, b, &bb)
}

/// [`overlap_detailed`] with given bounding boxes and working memory.
#[inline]
pub fn overlap_detailed_with(
    scratch: &mut OverlapScratch,
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
) -> Option<OverlapDetail> {
    general(scratch, a, a_box, b, b_box).0
}

/// The general path: the clipping of [`clip`], whose normal outcome (two crossings, no shared
/// edge) is then finished by [`witness::from_chains`] from the crossing edges it found, so that
/// the result is a function of the two polygons and of that topology only (the same as the
/// witnessed path of [`overlap_witnessed`] computes). Also returns the witness for the next
/// call, in the caller's order of `a` and `b`.
#[inline]
fn general(
    scratch: &mut OverlapScratch,
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
) -> (Option<OverlapDetail>, OverlapWitness) {
    let (n, m) = (a.len(), b.len());
    assert!(
        n <= MAX_VERTICES && m <= MAX_VERTICES,
        "overlap: polygons are limited to MAX_VERTICES = {MAX_VERTICES} vertices"
    );
    if n < 3 || m < 3 {
        return (None, OverlapWitness::Unknown);
    }
    // Clip the smaller polygon by the larger one: its own vertices then stay exact and the
    // crossing points lie on its short edges (a cell inside a large cell, or against a wall,
    // keeps full relative precision). The choice depends only on the two boxes, with a
    // symmetric tie-break, so overlap(b, a) runs the same arithmetic as overlap(a, b) and is
    // its exact mirror image: the same area and centroid, P1 and P2 swapped.
    let swap = subject_first(b_box, a_box);
    let (s, sb, c, cb) = if swap {
        (b, b_box, a, a_box)
    } else {
        (a, a_box, b, b_box)
    };
    let Some(o) = frame(sb, cb) else {
        return (None, OverlapWitness::Unknown);
    };
    let r = match clip(&mut scratch.rings, &mut scratch.b, s, sb, c, cb) {
        Ok(r) => r,
        Err(Overflow) => overflowed(&mut scratch.b, s, sb, c, cb),
    };
    // Witnesses here are in the subject's terms (a = s, b = c).
    let (r, w) = match r {
        None => (None, witness::separation(s, c, o)),
        Some((d, Some(topo))) => match witness::from_chains(&mut scratch.chain, s, c, o, topo) {
            Some(e) => (Some(e), OverlapWitness::Crossings(topo)),
            // Round-off made the clipped topology fail the exact check (near-degenerate
            // contact): the clipping's own result stands.
            None => (Some(d), OverlapWitness::Unknown),
        },
        Some((d, None)) => (Some(d), OverlapWitness::Unknown),
    };
    if swap {
        (r.map(mirrored), w.swapped())
    } else {
        (r, w)
    }
}

/// The clipping of the general path alone, without the finishing of its normal outcome by
/// [`witness::from_chains`]: the kernel as it was before the witnessed path existed (bitwise).
/// Kept only as the reference that the tests compare the kernel against; the results agree to
/// round-off (the crossing points are interpolated along edges that earlier clip passes may
/// have shortened, and the shoelace sum starts at another vertex).
#[doc(hidden)]
pub fn overlap_clipped_reference(a: &[Vec2], b: &[Vec2]) -> Option<OverlapDetail> {
    let (n, m) = (a.len(), b.len());
    assert!(n <= MAX_VERTICES && m <= MAX_VERTICES);
    if n < 3 || m < 3 {
        return None;
    }
    let (ab, bb) = (bounds(a), bounds(b));
    let swap = subject_first(&bb, &ab);
    let (s, sb, c, cb) = if swap {
        (b, &bb, a, &ab)
    } else {
        (a, &ab, b, &bb)
    };
    let mut scratch = OverlapScratch::default();
    let r = match clip(&mut scratch.rings, &mut scratch.b, s, sb, c, cb) {
        Ok(r) => r,
        Err(Overflow) => overflowed(&mut scratch.b, s, sb, c, cb),
    };
    r.map(|(d, _)| if swap { mirrored(d) } else { d })
}

/// The general path out of line, for the witnessed entry point's fall-back.
#[inline(never)]
fn general_out_of_line(
    scratch: &mut OverlapScratch,
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
) -> (Option<OverlapDetail>, OverlapWitness) {
    general(scratch, a, a_box, b, b_box)
}

/// The same overlap seen from the other polygon: P1 and P2 swapped.
#[inline(always)]
fn mirrored(mut d: OverlapDetail) -> OverlapDetail {
    std::mem::swap(&mut d.overlap.p1, &mut d.overlap.p2);
    d
}

/// The local frame's origin: the centre of the overlap of the two bounding boxes; `None` if
/// the boxes do not overlap (then neither do the polygons).
#[inline(always)]
fn frame(ab: &[f64; 4], bb: &[f64; 4]) -> Option<(f64, f64)> {
    // Plain comparisons (the boxes are finite): `f64::max` handles NaN at a cost.
    let lo_x = if ab[0] > bb[0] { ab[0] } else { bb[0] };
    let lo_y = if ab[1] > bb[1] { ab[1] } else { bb[1] };
    let hi_x = if ab[2] < bb[2] { ab[2] } else { bb[2] };
    let hi_y = if ab[3] < bb[3] { ab[3] } else { bb[3] };
    if !(lo_x < hi_x && lo_y < hi_y) {
        return None;
    }
    Some((0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)))
}

/// Whether the polygon with box `p` rather than the one with box `q` is clipped: the one whose
/// box has the smaller half-perimeter, ties broken by the box corner (x_min, then y_min).
#[inline(always)]
fn subject_first(p: &[f64; 4], q: &[f64; 4]) -> bool {
    let hp = (p[2] - p[0]) + (p[3] - p[1]);
    let hq = (q[2] - q[0]) + (q[3] - q[1]);
    hp < hq || (hp == hq && (p[0] < q[0] || (p[0] == q[0] && p[1] < q[1])))
}

/// The last-resort pass with the largest rings (module doc of [`clip`]); out of line, so that
/// its stack buffers cost nothing on the common path.
#[cold]
#[inline(never)]
fn overflowed(
    bl: &mut BLocal,
    a: &[Vec2],
    a_box: &[f64; 4],
    b: &[Vec2],
    b_box: &[f64; 4],
) -> Option<(OverlapDetail, Topology)> {
    let mut big = Rings::<BIG>::default();
    clip(&mut big, bl, a, a_box, b, b_box).unwrap_or_else(|_| {
        debug_assert!(false, "overlap: clip buffer overflow beyond {BIG}");
        None
    })
}

/// Bounding box `[x_min, y_min, x_max, y_max]` of a vertex list.
#[inline]
fn bounds(v: &[Vec2]) -> [f64; 4] {
    let (lo, hi) = bbox(v);
    [lo.x, lo.y, hi.x, hi.y]
}

/// Ring capacity of the scratch: an intersection of convex polygons with n and m vertices
/// has at most n + m vertices (plus one slot for closing the ring); round-off on nearly
/// collinear edges can add a few, reported as [`Overflow`] and redone with [`BIG`].
const CAP: usize = 2 * MAX_VERTICES + 2;
/// The last-resort capacity (round-off growth on near-degenerate inputs).
const BIG: usize = 4 * MAX_VERTICES + 2;

/// The edges at the two crossings of the normal outcome of [`clip`] (see
/// [`OverlapWitness::Crossings`]), `None` for the rare outcomes.
type Topology = Option<[u8; 4]>;

/// A clip pass would have written past the ring capacity.
struct Overflow;

/// A clipped polygon in the local frame, struct of arrays: coordinates and, per vertex, the
/// label of its outgoing edge.
#[derive(Clone)]
struct Ring<const C: usize> {
    x: [f64; C],
    y: [f64; C],
    l: [u8; C],
    n: usize,
}

impl<const C: usize> Default for Ring<C> {
    fn default() -> Self {
        Ring {
            x: [0.0; C],
            y: [0.0; C],
            l: [0; C],
            n: 0,
        }
    }
}

/// The two rings a clip pass reads from and writes to, and the side values of a pass.
#[derive(Clone)]
struct Rings<const C: usize> {
    ra: Ring<C>,
    rb: Ring<C>,
    side: [f64; C],
}

impl<const C: usize> Default for Rings<C> {
    fn default() -> Self {
        Rings {
            ra: Ring::default(),
            rb: Ring::default(),
            side: [0.0; C],
        }
    }
}

/// `b` in the local frame, closed (vertex m = vertex 0).
#[derive(Clone)]
struct BLocal {
    x: [f64; MAX_VERTICES + 1],
    y: [f64; MAX_VERTICES + 1],
}

impl Default for BLocal {
    fn default() -> Self {
        BLocal {
            x: [0.0; MAX_VERTICES + 1],
            y: [0.0; MAX_VERTICES + 1],
        }
    }
}

/// Working memory of the overlap kernel (about 4 KB), reusable across calls: see
/// [`overlap_with`].
#[derive(Clone, Default)]
pub struct OverlapScratch {
    rings: Rings<CAP>,
    b: BLocal,
    chain: witness::ChainBuf,
}

/// The kernel: Sutherland–Hodgman clipping of `a` by the edge lines of `b` in the local frame
/// centred on the overlap of the bounding boxes (module doc), on struct-of-arrays rings.
///
/// Cost-cutting that never changes a result:
/// * the bounding boxes reject most disjoint pairs before any vertex is touched;
/// * an edge line of `b` that misses the bounding disc of `a` either leaves all of `a` inside
///   (the pass would change nothing: skipped) or all of it outside (disjoint: `None`), so only
///   the one to three edges of `b` near the contact cost a pass; the disc is the circumcircle
///   of `a`'s box, enlarged by 1e-9 so that round-off cannot make the test wrong;
/// * clipping starts at the edge of `b` that faces `a` (the one whose line the centre of a's
///   disc lies farthest outside of, or least inside): for pressed neighbours it cuts `a` down
///   to the thin overlap at once, so later passes see few vertices, and for separated pairs it
///   finds the separation in the first pass;
/// * a pass whose side values are all ≥ 0 writes nothing; a convex ring is cut at most twice,
///   so the ring capacity is checked only when round-off could exceed it.
///
/// The rare outcomes (shared edges, four or more crossings, containment) are finished by
/// [`rare_shear_line`].
#[inline(always)]
fn clip<const C: usize>(
    w: &mut Rings<C>,
    bl: &mut BLocal,
    a: &[Vec2],
    ab: &[f64; 4],
    b: &[Vec2],
    bb: &[f64; 4],
) -> Result<Option<(OverlapDetail, Topology)>, Overflow> {
    let (n, m) = (a.len(), b.len());
    let Some((ox, oy)) = frame(ab, bb) else {
        return Ok(None);
    };
    let o = Vec2::new(ox, oy);
    // Bounding disc of `a` in the local frame.
    let cax = 0.5 * (ab[0] + ab[2]) - ox;
    let cay = 0.5 * (ab[1] + ab[3]) - oy;
    let (wa, ha) = (ab[2] - ab[0], ab[3] - ab[1]);
    let ra2 = 0.25 * (wa * wa + ha * ha) * (1.0 + 1e-9);

    // b in the local frame (closed), the edges that need a pass, and the edge facing a.
    let (bxs, bys) = (&mut bl.x[..=m], &mut bl.y[..=m]);
    let (mut qx, mut qy) = (b[0].x - ox, b[0].y - oy);
    bxs[0] = qx;
    bys[0] = qy;
    let mut active: u64 = 0;
    let mut first = 0;
    let mut best = f64::INFINITY;
    for k in 0..m {
        let (rx, ry) = if k + 1 < m {
            (b[k + 1].x - ox, b[k + 1].y - oy)
        } else {
            (bxs[0], bys[0])
        };
        bxs[k + 1] = rx;
        bys[k + 1] = ry;
        let (ex, ey) = (rx - qx, ry - qy);
        // sc = e × (c_a − q): the signed distance of a's disc centre from the edge line,
        // times |e|.
        let sc = ex * (cay - qy) - ey * (cax - qx);
        if sc * sc > ra2 * (ex * ex + ey * ey) {
            if sc < 0.0 {
                return Ok(None);
            }
        } else {
            active |= 1 << k;
        }
        // The edge facing a: the one its disc centre lies most outside of (measured in units
        // of the edge lengths, which are alike; only the clipping order depends on it).
        if sc < best {
            best = sc;
            first = k;
        }
        (qx, qy) = (rx, ry);
    }
    // The active edges in clipping order: bit j is edge (first + j) mod m.
    let mut order = if first == 0 {
        active
    } else {
        ((active >> first) | (active << (m - first))) & ((1u64 << m) - 1)
    };

    let Rings { ra, rb, side } = w;
    let (mut cur, mut nxt) = (ra, rb);
    for (((x, y), l), (k, p)) in cur.x[..n]
        .iter_mut()
        .zip(&mut cur.y[..n])
        .zip(&mut cur.l[..n])
        .zip(a.iter().enumerate())
    {
        *x = p.x - ox;
        *y = p.y - oy;
        *l = k as u8;
    }
    cur.n = n;

    while order != 0 {
        let j = order.trailing_zeros() as usize;
        order &= order - 1;
        let k = if first + j >= m {
            first + j - m
        } else {
            first + j
        };
        let (qx, qy) = (bxs[k], bys[k]);
        let (ex, ey) = (bxs[k + 1] - qx, bys[k + 1] - qy);
        let cn = cur.n;
        let mut mn = f64::INFINITY;
        let mut mx = f64::NEG_INFINITY;
        {
            let (xs, ys, sd) = (&cur.x[..cn], &cur.y[..cn], &mut side[..cn]);
            for i in 0..cn {
                let s = ex * (ys[i] - qy) - ey * (xs[i] - qx);
                sd[i] = s;
                mn = if s < mn { s } else { mn };
                mx = if s > mx { s } else { mx };
            }
        }
        if mn >= 0.0 {
            if mn == 0.0 {
                // An edge of the ring lying on this edge line of `b`: shared by both
                // boundaries.
                for i in 0..cn {
                    let j = if i + 1 == cn { 0 } else { i + 1 };
                    if side[i] == 0.0 && side[j] == 0.0 {
                        cur.l[i] |= SHARED;
                    }
                }
            }
            continue;
        }
        if mx <= 0.0 {
            return Ok(None);
        }
        // Output = kept vertices + crossing points ≤ cn + (runs of outside vertices) ≤ 1.5 cn,
        // and one more slot closes the ring; count exactly only if that could overflow.
        if cn + cn / 2 + 1 >= C {
            let mut out = 0;
            for i in 0..cn {
                let j = if i + 1 == cn { 0 } else { i + 1 };
                out += usize::from(side[i] >= 0.0)
                    + usize::from(
                        (side[i] > 0.0 && side[j] < 0.0) || (side[i] < 0.0 && side[j] > 0.0),
                    );
            }
            if out + 1 > C || cn + 1 > C {
                return Err(Overflow);
            }
        }
        // Close the ring (slot cn = slot 0) so that every edge is (i, i + 1).
        side[cn] = side[0];
        cur.x[cn] = cur.x[0];
        cur.y[cn] = cur.y[0];
        let lab = B + k as u8;
        let mut ko = 0;
        {
            let (xs, ys, ls, sd) = (&cur.x[..=cn], &cur.y[..=cn], &cur.l[..cn], &side[..=cn]);
            let (nx, ny, nl) = (&mut nxt.x, &mut nxt.y, &mut nxt.l);
            for i in 0..cn {
                let (sp, sq) = (sd[i], sd[i + 1]);
                let (px, py) = (xs[i], ys[i]);
                let li = ls[i];
                if sp > 0.0 {
                    nx[ko] = px;
                    ny[ko] = py;
                    nl[ko] = li;
                    ko += 1;
                    if sq < 0.0 {
                        let (x, y) = crossing(px, py, sp, xs[i + 1], ys[i + 1], sq);
                        nx[ko] = x;
                        ny[ko] = y;
                        nl[ko] = lab;
                        ko += 1;
                    }
                } else if sp == 0.0 {
                    // p is on the clip line: it leaves along the line if the edge goes
                    // outside; an edge along the line is shared by both boundaries.
                    nx[ko] = px;
                    ny[ko] = py;
                    nl[ko] = if sq < 0.0 {
                        lab
                    } else if sq == 0.0 {
                        li | SHARED
                    } else {
                        li
                    };
                    ko += 1;
                } else if sq > 0.0 {
                    let (x, y) = crossing(px, py, sp, xs[i + 1], ys[i + 1], sq);
                    nx[ko] = x;
                    ny[ko] = y;
                    nl[ko] = li;
                    ko += 1;
                }
            }
        }
        nxt.n = ko;
        std::mem::swap(&mut cur, &mut nxt);
        if ko < 3 {
            return Ok(None);
        }
    }

    // Shoelace area and centroid relative to the first vertex (as `polygon::signed_area`
    // and `polygon::centroid_of` do).
    let nv = cur.n;
    let (x0, y0) = (cur.x[0], cur.y[0]);
    let mut a2 = 0.0;
    let mut sx = 0.0;
    let mut sy = 0.0;
    for k in 1..nv - 1 {
        let (px, py) = (cur.x[k] - x0, cur.y[k] - y0);
        let (qx, qy) = (cur.x[k + 1] - x0, cur.y[k + 1] - y0);
        let c = px * qy - py * qx;
        a2 += c;
        sx += (px + qx) * c;
        sy += (py + qy) * c;
    }
    let area = 0.5 * a2;
    if area <= 0.0 || !area.is_finite() {
        return Ok(None);
    }
    let centroid = Vec2::new(x0 + sx / (6.0 * area), y0 + sy / (6.0 * area));

    // The boundary as chains of `a` and `b`: the points where the label class switches are
    // the crossings. The normal case (two crossings, no shared edge) is finished here.
    let mut any = 0u8;
    let mut crossings = 0;
    let (mut start, mut end) = (ZERO, ZERO);
    // The edges at the crossings: [a-edge, b-edge] where the b-chain starts and ends.
    let (mut at_start, mut at_end) = ([0u8; 2], [0u8; 2]);
    let mut prev = cur.l[nv - 1];
    for i in 0..nv {
        let li = cur.l[i];
        any |= li;
        let is_b = li >= B;
        if is_b != (prev >= B) {
            crossings += 1;
            if is_b {
                start = Vec2::new(cur.x[i], cur.y[i]);
                at_start = [prev, li - B];
            } else {
                end = Vec2::new(cur.x[i], cur.y[i]);
                at_end = [li, prev - B];
            }
        }
        prev = li;
    }
    let normal = any & SHARED == 0 && crossings == 2;
    let (crossings, p1, p2) = if normal {
        (2, start, end)
    } else {
        rare_shear_line(
            &cur.x[..nv],
            &cur.y[..nv],
            &cur.l[..nv],
            area,
            centroid,
            a,
            b,
            o,
        )
    };
    let detail = OverlapDetail {
        overlap: Overlap {
            area,
            centroid: centroid + o,
            p1: p1 + o,
            p2: p2 + o,
        },
        crossings,
        vertices: nv,
    };
    let topo = normal.then_some([at_start[0], at_start[1], at_end[0], at_end[1]]);
    Ok(Some((detail, topo)))
}

/// The point where the segment from p (side value `sp`) to q (side value `sq`, of the other
/// sign) crosses the clip line, interpolated from the end nearer to the line: the
/// interpolation then moves less than half the segment, so its round-off stays at the size of
/// that short step (a sliver's crossing points keep their relative position even when the
/// segment is a thousand million times longer than the sliver is deep), and the same point is
/// found whichever way the segment is traversed.
#[inline(always)]
fn crossing(px: f64, py: f64, sp: f64, qx: f64, qy: f64, sq: f64) -> (f64, f64) {
    let (ax, ay, sa, bx, by, sb) = if sp.abs() <= sq.abs() {
        (px, py, sp, qx, qy, sq)
    } else {
        (qx, qy, sq, px, py, sp)
    };
    let t = sa / (sa - sb);
    (ax + t * (bx - ax), ay + t * (by - ay))
}

/// The shear line in the rare cases of the module doc (shared edges, four or more crossings,
/// containment), in the local frame centred at `o`: returns the crossing count, P1 and P2.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn rare_shear_line(
    x: &[f64],
    y: &[f64],
    l: &[u8],
    area: f64,
    centroid: Vec2,
    a: &[Vec2],
    b: &[Vec2],
    o: Vec2,
) -> (usize, Vec2, Vec2) {
    let nv = x.len();
    let mut vbuf = [ZERO; BIG];
    for i in 0..nv {
        vbuf[i] = Vec2::new(x[i], y[i]);
    }
    let v = &vbuf[..nv];
    // An edge on both boundaries (collinear edges) is given to the chains on either side,
    // split at its midpoint where they differ, so that the rule does not depend on which
    // polygon was clipped (see `resolve_shared`).
    let any_shared = l.iter().any(|&li| li & SHARED != 0);
    let ch = if any_shared {
        shared_chains(v, l)
    } else {
        let mut eb = [false; BIG];
        for i in 0..nv {
            eb[i] = l[i] >= B;
        }
        chains(v, &eb[..nv])
    };
    let Chains {
        crossings,
        start,
        end,
        mean,
    } = ch;
    if crossings == 2 && !any_shared {
        return (crossings, start, end);
    }
    let (s, kk, perim) = sums(v, l);
    let s2 = s.norm_squared();
    if crossings >= 2 && s2.sqrt() > 1e-9 * perim {
        let r = mean / crossings as f64;
        let c = r + ((kk - r.dot(&s)) / s2) * s;
        (crossings, c - 0.5 * s, c + 0.5 * s)
    } else {
        let ca = centroid_of_local(a, o);
        let cb = centroid_of_local(b, o);
        let d = cb - ca;
        let nn = if d.norm() > 1e-12 * perim {
            d.normalize()
        } else {
            Vec2::new(1.0, 0.0)
        };
        // t with e_3 × t = n.
        let t = -perp(nn);
        let h = (area / std::f64::consts::PI).sqrt();
        (crossings, centroid - h * t, centroid + h * t)
    }
}

/// A constant zero (`Vec2::zeros()` is not `const`).
const ZERO: Vec2 = Vec2::new(0.0, 0.0);

/// Crossing points of a chain boundary: where the class of consecutive edges switches.
#[derive(Clone, Copy)]
struct Chains {
    crossings: usize,
    /// Where a b-chain starts (the last one found).
    start: Vec2,
    /// Where a b-chain ends (the last one found).
    end: Vec2,
    /// Sum of all crossing points.
    mean: Vec2,
}

#[inline(always)]
fn chains(v: &[Vec2], is_b: &[bool]) -> Chains {
    let ne = v.len();
    let mut c = Chains {
        crossings: 0,
        start: ZERO,
        end: ZERO,
        mean: ZERO,
    };
    for i in 0..ne {
        let prev = if i == 0 { ne - 1 } else { i - 1 };
        if is_b[prev] != is_b[i] {
            c.crossings += 1;
            c.mean += v[i];
            if is_b[i] {
                c.start = v[i];
            } else {
                c.end = v[i];
            }
        }
    }
    c
}

/// S = Σ w_e (end − start) and K = Σ w_e ½(|end|² − |start|²) over the overlap's edges, with
/// w = 1 on edges of `b`, ½ on edges shared by both boundaries and 0 on edges of `a`, and the
/// perimeter. The half weight is the mean of the one-sided derivatives of the area (a shared
/// edge of `b` leaves `a` when `b` moves one way and stays on its boundary the other way).
fn sums(v: &[Vec2], l: &[u8]) -> (Vec2, f64, f64) {
    let ne = v.len();
    let mut s = ZERO;
    let mut kk = 0.0;
    let mut perim = 0.0;
    for i in 0..ne {
        let j = if i + 1 == ne { 0 } else { i + 1 };
        let d = v[j] - v[i];
        perim += d.norm();
        let w = if l[i] & SHARED != 0 {
            0.5
        } else if l[i] >= B {
            1.0
        } else {
            0.0
        };
        if w > 0.0 {
            s += w * d;
            kk += w * 0.5 * (v[j].norm_squared() - v[i].norm_squared());
        }
    }
    (s, kk, perim)
}

/// Room for the effective boundary of the rare shared-edge case (every run split adds one
/// vertex).
const SHARED_CAP: usize = 2 * CAP;

/// Crossings when some edges are shared, on the boundary of [`resolve_shared`].
fn shared_chains(v: &[Vec2], l: &[u8]) -> Chains {
    let mut ev = [ZERO; SHARED_CAP];
    let mut eb = [false; SHARED_CAP];
    let ne = resolve_shared(v, l, &mut ev, &mut eb);
    if ne == 0 {
        // Every edge shared: the polygons coincide; no crossing.
        return Chains {
            crossings: 0,
            start: ZERO,
            end: ZERO,
            mean: ZERO,
        };
    }
    chains(&ev[..ne], &eb[..ne])
}

/// Effective chain boundary when some edges lie on both boundaries: each maximal run of shared
/// edges takes the class (a or b) of its neighbours when they agree, and is split at its
/// arc-length midpoint when they differ, which puts the crossing point there. Writes the
/// vertices and the class of each outgoing edge (true = b) and returns their count, 0 if every
/// edge is shared.
fn resolve_shared(v: &[Vec2], l: &[u8], ev: &mut [Vec2], eb: &mut [bool]) -> usize {
    let nv = v.len();
    let class = |i: usize| (l[i] & !SHARED) >= B;
    let shared = |i: usize| l[i] & SHARED != 0;
    let Some(s0) = (0..nv).find(|&i| !shared(i)) else {
        return 0;
    };
    let mut ne = 0;
    let mut step = 0;
    let mut last = class(s0);
    while step < nv {
        let i = (s0 + step) % nv;
        if !shared(i) {
            last = class(i);
            ev[ne] = v[i];
            eb[ne] = last;
            ne += 1;
            step += 1;
            continue;
        }
        // The run of shared edges i .. i + len − 1.
        let mut len = 0;
        while step + len < nv && shared((s0 + step + len) % nv) {
            len += 1;
        }
        let after = class((s0 + step + len) % nv);
        if after == last {
            for r in 0..len {
                ev[ne] = v[(s0 + step + r) % nv];
                eb[ne] = last;
                ne += 1;
            }
        } else {
            let total: f64 = (0..len)
                .map(|r| {
                    let a = (s0 + step + r) % nv;
                    (v[(a + 1) % nv] - v[a]).norm()
                })
                .sum();
            let mut walked = 0.0;
            let mut split = false;
            for r in 0..len {
                let a = (s0 + step + r) % nv;
                let (p, q) = (v[a], v[(a + 1) % nv]);
                let el = (q - p).norm();
                ev[ne] = p;
                eb[ne] = if split { after } else { last };
                ne += 1;
                if !split && walked + el >= 0.5 * total {
                    let t = if el > 0.0 {
                        (0.5 * total - walked) / el
                    } else {
                        0.0
                    };
                    ev[ne] = p + t * (q - p);
                    eb[ne] = after;
                    ne += 1;
                    split = true;
                }
                walked += el;
            }
        }
        last = after;
        step += len;
    }
    ne
}

/// Centroid of a polygon given in world coordinates, expressed relative to `o`.
fn centroid_of_local(p: &[Vec2], o: Vec2) -> Vec2 {
    let mut l = [Vec2::zeros(); MAX_VERTICES];
    for (k, q) in p.iter().enumerate() {
        l[k] = q - o;
    }
    let l = &l[..p.len()];
    let a = signed_area(l);
    centroid_of(l, a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Polygon;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon {
        Polygon::rectangle(Vec2::new(x0, y0), Vec2::new(x1, y1)).unwrap()
    }

    #[test]
    fn two_squares_side_by_side() {
        let a = rect(0.0, 0.0, 1.0, 1.0);
        let b = rect(0.9, -0.5, 2.0, 1.5);
        let d = overlap_detailed(a.vertices(), b.vertices()).unwrap();
        assert_eq!(d.crossings, 2);
        let o = d.overlap;
        assert!((o.area - 0.1).abs() < 1e-15);
        assert!((o.centroid - Vec2::new(0.95, 0.5)).norm() < 1e-15);
        assert!((o.p1 - Vec2::new(0.9, 1.0)).norm() < 1e-15);
        assert!((o.p2 - Vec2::new(0.9, 0.0)).norm() < 1e-15);
        let n = perp(o.p2 - o.p1).normalize();
        assert!((n - Vec2::new(1.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn disjoint_and_touching_are_none() {
        let a = rect(0.0, 0.0, 1.0, 1.0);
        assert!(overlap(a.vertices(), rect(1.5, 0.0, 2.0, 1.0).vertices()).is_none());
        assert!(overlap(a.vertices(), rect(1.0, 0.0, 2.0, 1.0).vertices()).is_none());
        assert!(overlap(a.vertices(), rect(1.0, 1.0, 2.0, 2.0).vertices()).is_none());
        // Bounding boxes overlap, polygons do not.
        let t = Polygon::new(vec![
            Vec2::new(0.8, 1.3),
            Vec2::new(1.3, 0.8),
            Vec2::new(1.5, 1.5),
        ])
        .unwrap();
        assert!(overlap(a.vertices(), t.vertices()).is_none());
    }

    #[test]
    fn containment_uses_centroid_line() {
        let big = rect(0.0, 0.0, 10.0, 10.0);
        let small = rect(6.0, 4.5, 7.0, 5.5);
        let d = overlap_detailed(big.vertices(), small.vertices()).unwrap();
        assert_eq!(d.crossings, 0);
        assert!((d.overlap.area - 1.0).abs() < 1e-14);
        let n = perp(d.overlap.p2 - d.overlap.p1).normalize();
        assert!((n - Vec2::new(1.0, 0.0)).norm() < 1e-14);
        assert!((d.overlap.contact_point() - Vec2::new(6.5, 5.0)).norm() < 1e-14);
        let e = overlap_detailed(small.vertices(), big.vertices()).unwrap();
        assert!((e.overlap.area - 1.0).abs() < 1e-14);
    }

    #[test]
    fn crossing_bars_four_points() {
        // A plus sign: the area is stationary under translation, S = 0 → centroid rule.
        let h = rect(-2.0, -0.5, 2.0, 0.5);
        let v = rect(-0.5, -2.0, 0.5, 2.0);
        let d = overlap_detailed(h.vertices(), v.vertices()).unwrap();
        assert_eq!(d.crossings, 4);
        assert!((d.overlap.area - 1.0).abs() < 1e-14);
        // A tilted bar over a wide block: b-chains are the two short edge pieces.
        let w = rect(-1.0, -1.0, 1.0, 0.0);
        let bar = Polygon::new(vec![
            Vec2::new(-0.6, -0.3),
            Vec2::new(-0.4, -0.3),
            Vec2::new(0.5, 2.0),
            Vec2::new(0.3, 2.0),
        ])
        .unwrap();
        let d = overlap_detailed(w.vertices(), bar.vertices()).unwrap();
        assert_eq!(d.crossings, 2);
        assert!(d.overlap.area > 0.0);
    }
}
