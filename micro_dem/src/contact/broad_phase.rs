//! Broad phase of the contact search (sect. 3.4.2): linked cells (Allen & Tildesley, sect.
//! 5.3.2) build Verlet neighbour lists with a skin, which are reused over many steps.
//!
//! # What is listed
//!
//! Every particle is inside its circumcircle about its centroid, of radius rᵢ (the largest
//! distance from the centroid to a vertex). At a rebuild, with centroids cᵢ⁰:
//!
//! * a particle pair (i, j) is listed iff |cᵢ⁰ − cⱼ⁰| < rᵢ + rⱼ + s (s: the skin);
//! * a particle–wall pair (i, w) is listed iff dist(cᵢ⁰, Bʷ⁰) < rᵢ + s, where Bʷ is the
//!   axis-aligned bounding box of wall w (walls translate, they never rotate, so Bʷ moves
//!   rigidly with the wall).
//!
//! Walls are large rectangles: they are kept out of the cell grid so that its cell size stays
//! set by the particles (2 r_max + s), and every particle is checked against every wall box.
//! Two walls are never paired: walls may overlap one another without force (fig. 3.12).
//!
//! # Why no contact is missed (the rebuild rule)
//!
//! Let Dᵢ = |cᵢ − cᵢ⁰| be the distance particle i's centroid has moved since the last rebuild
//! and D_w that of wall w. A rigid rotation about the centroid leaves the circumcircle where
//! it is, so rotation cannot bring a vertex outside the circle: only centroid translations
//! matter. (Were the lists built from a tighter, orientation-dependent test, e.g. vertex
//! boxes, rotation would enter through the chord bound 2 r sin(|Δφ|/2) per vertex; the
//! circumcircle test needs no such term.)
//!
//! For an unlisted particle pair, |cᵢ⁰ − cⱼ⁰| ≥ rᵢ + rⱼ + s, hence now
//! |cᵢ − cⱼ| ≥ rᵢ + rⱼ + s − Dᵢ − Dⱼ; the circles (and so the polygons) cannot overlap while
//! Dᵢ + Dⱼ ≤ s. For an unlisted particle–wall pair, dist(cᵢ, Bʷ) ≥ rᵢ + s − Dᵢ − D_w, so
//! no overlap while Dᵢ + D_w ≤ s. With D₁ ≥ D₂ the two largest particle displacements and
//! D_W the largest wall displacement, both hold for every pair while
//!
//! D₁ + max(D₂, D_W) ≤ s,
//!
//! and [`BroadPhase::needs_rebuild`] triggers a rebuild as soon as this fails. (This is
//! tighter than the common "max displacement > s/2" rule and equally safe.)
//!
//! `tests/dem_broad_phase.rs` compares the lists against a brute-force all-pairs overlap check
//! over a long random run.
//!
//! # Determinism
//!
//! Cells are filled in particle order, each particle's candidates are sorted, and the work is
//! split into fixed-size chunks whose results are concatenated in order, so the lists (and
//! their order) do not depend on the number of threads.

use rayon::prelude::*;

/// A set of particle pairs (i < j), e.g. bonded pairs that must not interact by contact.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairSet {
    /// Sorted keys (i << 32) | j with i < j.
    keys: Vec<u64>,
}

impl PairSet {
    fn key(i: usize, j: usize) -> u64 {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        ((a as u64) << 32) | b as u64
    }

    /// Builds a set from pairs in any order (duplicates are merged).
    pub fn from_pairs(pairs: impl IntoIterator<Item = (usize, usize)>) -> Self {
        let mut keys: Vec<u64> = pairs.into_iter().map(|(i, j)| Self::key(i, j)).collect();
        keys.sort_unstable();
        keys.dedup();
        PairSet { keys }
    }

    pub fn contains(&self, i: usize, j: usize) -> bool {
        self.keys.binary_search(&Self::key(i, j)).is_ok()
    }

    /// Adds a pair; returns whether it was new.
    pub fn insert(&mut self, i: usize, j: usize) -> bool {
        let k = Self::key(i, j);
        match self.keys.binary_search(&k) {
            Ok(_) => false,
            Err(p) => {
                self.keys.insert(p, k);
                true
            }
        }
    }

    /// Removes a pair; returns whether it was present.
    pub fn remove(&mut self, i: usize, j: usize) -> bool {
        match self.keys.binary_search(&Self::key(i, j)) {
            Ok(p) => {
                self.keys.remove(p);
                true
            }
            Err(_) => false,
        }
    }

    pub fn len(&self) -> usize {
        self.keys.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The pairs in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.keys
            .iter()
            .map(|k| ((k >> 32) as usize, (k & 0xffff_ffff) as usize))
    }
}

/// The axis-aligned box of a wall: [x_min, y_min, x_max, y_max].
pub type WallBox = [f64; 4];

/// Distance from point (x, y) to an axis-aligned box (0 inside).
fn dist_to_box(x: f64, y: f64, b: &WallBox) -> f64 {
    let dx = (b[0] - x).max(0.0).max(x - b[2]);
    let dy = (b[1] - y).max(0.0).max(y - b[3]);
    dx.hypot(dy)
}

/// Particles per chunk of the parallel list build (fixed, so results do not depend on the
/// thread count).
const CHUNK: usize = 256;

/// Verlet lists of particle pairs and particle–wall pairs, with the per-particle incidence
/// (which pairs touch particle k, in pair order) needed for a fixed-order force reduction.
#[derive(Debug, Clone)]
pub struct BroadPhase {
    skin: f64,
    ref_x: Vec<f64>,
    ref_y: Vec<f64>,
    wall_ref: Vec<[f64; 2]>,
    pairs: Vec<[u32; 2]>,
    inc_offsets: Vec<u32>,
    /// (pair index << 1) | role, role 0: the particle is pair.i, 1: pair.j.
    inc: Vec<u32>,
    wall_pairs: Vec<(u32, u32)>,
    wall_offsets: Vec<u32>,
    builds: u64,
    cell_size: f64,
}

impl BroadPhase {
    /// An empty broad phase with skin `skin` (cm, > 0).
    pub fn new(skin: f64) -> Self {
        assert!(skin > 0.0 && skin.is_finite(), "the skin must be positive");
        BroadPhase {
            skin,
            ref_x: Vec::new(),
            ref_y: Vec::new(),
            wall_ref: Vec::new(),
            pairs: Vec::new(),
            inc_offsets: vec![0],
            inc: Vec::new(),
            wall_pairs: Vec::new(),
            wall_offsets: vec![0],
            builds: 0,
            cell_size: 0.0,
        }
    }

    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// How many times the lists have been built.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The cell size of the last build (2 r_max + s).
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Whether the lists may miss a contact at centroids (x, y) and wall reference points
    /// `walls` (module doc: rebuild when D₁ + max(D₂, D_W) > s). Always true before the first
    /// build or when the number of particles or walls changed.
    pub fn needs_rebuild(&self, x: &[f64], y: &[f64], walls: &[[f64; 2]]) -> bool {
        if self.builds == 0 || x.len() != self.ref_x.len() || walls.len() != self.wall_ref.len() {
            return true;
        }
        // The two largest squared displacements (a square root only for them); a
        // non-finite position compares false below and forces a rebuild.
        let (mut q1, mut q2) = (0.0_f64, 0.0_f64);
        let mut finite = true;
        for ((x, y), (rx, ry)) in x.iter().zip(y).zip(self.ref_x.iter().zip(&self.ref_y)) {
            let (dx, dy) = (x - rx, y - ry);
            let q = dx * dx + dy * dy;
            finite &= q.is_finite();
            if q > q2 {
                if q > q1 {
                    q2 = q1;
                    q1 = q;
                } else {
                    q2 = q;
                }
            }
        }
        if !finite {
            return true;
        }
        let dw = walls
            .iter()
            .zip(&self.wall_ref)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .fold(0.0_f64, f64::max);
        q1.sqrt() + q2.sqrt().max(dw) > self.skin
    }

    /// Rebuilds the lists for centroids (x, y), circumradii `r`, wall boxes `wall_boxes` with
    /// reference points `wall_pos` (any point moving with the wall), leaving out `excluded`
    /// particle pairs.
    pub fn rebuild(
        &mut self,
        x: &[f64],
        y: &[f64],
        r: &[f64],
        wall_boxes: &[WallBox],
        wall_pos: &[[f64; 2]],
        excluded: &PairSet,
    ) {
        let n = x.len();
        assert!(y.len() == n && r.len() == n);
        assert_eq!(wall_boxes.len(), wall_pos.len());
        self.builds += 1;
        self.ref_x.clear();
        self.ref_x.extend_from_slice(x);
        self.ref_y.clear();
        self.ref_y.extend_from_slice(y);
        self.wall_ref.clear();
        self.wall_ref.extend_from_slice(wall_pos);
        let s = self.skin;
        self.pairs.clear();
        if n > 0 {
            self.build_pairs(x, y, r, excluded);
        }
        self.build_incidence(n);
        // Particle–wall candidates, grouped by particle, walls in order.
        let lists: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut out = Vec::new();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    for (w, b) in wall_boxes.iter().enumerate() {
                        if dist_to_box(x[i], y[i], b) < r[i] + s {
                            out.push((i as u32, w as u32));
                        }
                    }
                }
                out
            })
            .collect();
        self.wall_pairs.clear();
        for l in lists {
            self.wall_pairs.extend(l);
        }
        self.wall_offsets.clear();
        self.wall_offsets.resize(n + 1, 0);
        for &(i, _) in &self.wall_pairs {
            self.wall_offsets[i as usize + 1] += 1;
        }
        for k in 0..n {
            self.wall_offsets[k + 1] += self.wall_offsets[k];
        }
    }

    fn build_pairs(&mut self, x: &[f64], y: &[f64], r: &[f64], excluded: &PairSet) {
        let n = x.len();
        let s = self.skin;
        let r_max = r.iter().copied().fold(0.0_f64, f64::max);
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for i in 0..n {
            x0 = x0.min(x[i]);
            x1 = x1.max(x[i]);
            y0 = y0.min(y[i]);
            y1 = y1.max(y[i]);
        }
        // Cells of side ≥ 2 r_max + s: every listed pair lies in adjacent cells. If the
        // particles are spread very thin (a particle flying away), grow the cells so that the
        // grid stays O(N).
        let mut h = 2.0 * r_max + s;
        let max_cells = (4 * n).max(64) as f64;
        while ((x1 - x0) / h + 1.0) * ((y1 - y0) / h + 1.0) > max_cells {
            h *= 2.0;
        }
        self.cell_size = h;
        let nx = ((x1 - x0) / h) as usize + 1;
        let ny = ((y1 - y0) / h) as usize + 1;
        let cell_of = |i: usize| -> (usize, usize) {
            let cx = (((x[i] - x0) / h) as usize).min(nx - 1);
            let cy = (((y[i] - y0) / h) as usize).min(ny - 1);
            (cx, cy)
        };
        // Linked cells as a counting sort: particles of each cell contiguous, in index order.
        let mut count = vec![0u32; nx * ny + 1];
        let mut cells = Vec::with_capacity(n);
        for i in 0..n {
            let (cx, cy) = cell_of(i);
            let c = cy * nx + cx;
            cells.push(c as u32);
            count[c + 1] += 1;
        }
        for c in 0..nx * ny {
            count[c + 1] += count[c];
        }
        let start = count.clone();
        let mut fill = count;
        let mut sorted = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            let c = c as usize;
            sorted[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        let chunks: Vec<Vec<[u32; 2]>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut out = Vec::new();
                let mut cand: Vec<u32> = Vec::new();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let (cx, cy) = cell_of(i);
                    cand.clear();
                    for gy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                        for gx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                            let g = gy * nx + gx;
                            for &j in &sorted[start[g] as usize..start[g + 1] as usize] {
                                let ju = j as usize;
                                if ju <= i {
                                    continue;
                                }
                                let lim = r[i] + r[ju] + s;
                                let dx = x[ju] - x[i];
                                let dy = y[ju] - y[i];
                                if dx * dx + dy * dy < lim * lim && !excluded.contains(i, ju) {
                                    cand.push(j);
                                }
                            }
                        }
                    }
                    cand.sort_unstable();
                    out.extend(cand.iter().map(|&j| [i as u32, j]));
                }
                out
            })
            .collect();
        for c in chunks {
            self.pairs.extend(c);
        }
    }

    fn build_incidence(&mut self, n: usize) {
        self.inc_offsets.clear();
        self.inc_offsets.resize(n + 1, 0);
        for p in &self.pairs {
            self.inc_offsets[p[0] as usize + 1] += 1;
            self.inc_offsets[p[1] as usize + 1] += 1;
        }
        for k in 0..n {
            self.inc_offsets[k + 1] += self.inc_offsets[k];
        }
        let mut fill: Vec<u32> = self.inc_offsets[..n].to_vec();
        self.inc.clear();
        self.inc.resize(2 * self.pairs.len(), 0);
        for (p, pair) in self.pairs.iter().enumerate() {
            for (role, &k) in pair.iter().enumerate() {
                let f = &mut fill[k as usize];
                self.inc[*f as usize] = ((p as u32) << 1) | role as u32;
                *f += 1;
            }
        }
    }

    /// Listed particle pairs [i, j], i < j, sorted.
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }

    /// The pairs touching particle k, in pair order, as (pair index, role) with role 0 when k
    /// is the pair's first particle and 1 when it is the second.
    pub fn incident(&self, k: usize) -> impl Iterator<Item = (usize, u32)> + '_ {
        let a = self.inc_offsets[k] as usize;
        let b = self.inc_offsets[k + 1] as usize;
        self.inc[a..b].iter().map(|e| ((e >> 1) as usize, e & 1))
    }

    /// Listed particle–wall pairs (particle, wall), grouped by particle.
    pub fn wall_pairs(&self) -> &[(u32, u32)] {
        &self.wall_pairs
    }

    /// Indices into [`Self::wall_pairs`] of particle k's wall candidates.
    pub fn wall_range(&self, k: usize) -> std::ops::Range<usize> {
        self.wall_offsets[k] as usize..self.wall_offsets[k + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The cell-built list equals the all-pairs list of the listing rule, and the incidence
    /// covers every pair twice in pair order.
    #[test]
    fn cells_equal_all_pairs() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 700;
        let x: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..30.0)).collect();
        let y: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..20.0)).collect();
        let r: Vec<f64> = (0..n).map(|_| rng.random_range(0.2..0.9)).collect();
        let excl = PairSet::from_pairs([(3, 5), (10, 2)]);
        let mut bp = BroadPhase::new(0.3);
        let walls = [[-5.0, -5.0, 0.5, 25.0]];
        bp.rebuild(&x, &y, &r, &walls, &[[0.0, 0.0]], &excl);
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let d = (x[i] - x[j]).hypot(y[i] - y[j]);
                if d < r[i] + r[j] + 0.3 && !excl.contains(i, j) {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(bp.pairs(), &brute[..]);
        let mut seen = vec![0; brute.len()];
        for k in 0..n {
            let mut last = None;
            for (p, role) in bp.incident(k) {
                assert_eq!(bp.pairs()[p][role as usize] as usize, k);
                assert!(last.is_none_or(|l| l < p));
                last = Some(p);
                seen[p] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 2));
        for &(i, w) in bp.wall_pairs() {
            assert_eq!(w, 0);
            assert!(x[i as usize] < 0.5 + r[i as usize] + 0.3);
        }
        let listed = bp.wall_pairs().len();
        let brute_w = (0..n).filter(|&i| x[i] - 0.5 < r[i] + 0.3).count();
        assert_eq!(listed, brute_w);
    }

    #[test]
    fn rebuild_rule() {
        let x = vec![0.0, 5.0, 10.0];
        let y = vec![0.0; 3];
        let r = vec![1.0; 3];
        let mut bp = BroadPhase::new(0.4);
        bp.rebuild(&x, &y, &r, &[], &[], &PairSet::default());
        assert!(!bp.needs_rebuild(&x, &y, &[]));
        // D1 + D2 = 0.25 + 0.1 ≤ 0.4: no rebuild; 0.25 + 0.2 > 0.4: rebuild.
        assert!(!bp.needs_rebuild(&[0.25, 5.1, 10.0], &y, &[]));
        assert!(bp.needs_rebuild(&[0.25, 5.2, 10.0], &y, &[]));
        assert!(bp.needs_rebuild(&[f64::NAN, 5.0, 10.0], &y, &[]));
    }

    #[test]
    fn pair_set() {
        let mut s = PairSet::from_pairs([(4, 1), (1, 4), (0, 9)]);
        assert_eq!(s.len(), 2);
        assert!(s.contains(1, 4) && s.contains(4, 1) && s.contains(9, 0));
        assert!(s.insert(2, 3) && !s.insert(3, 2));
        assert!(s.remove(4, 1) && !s.contains(1, 4));
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![(0, 9), (2, 3)]);
    }
}
