//! Fill-reducing orderings of the block graph of a symmetric sparse matrix (the quotient
//! graph whose vertices are groups of unknowns with a common sparsity, e.g. the DOFs of one
//! node): approximate minimum degree (faer's AMD) and geometric nested dissection.
//!
//! Nested dissection (George 1973; the geometric variant of Miller, Teng, Thurston and
//! Vavasis) orders a vertex separator after the two parts it disconnects, recursively. On a
//! 2D mesh with n vertices and O(√n) separators the factor then has O(n log n) entries and
//! costs O(n^{3/2}) flops, the optimal orders; minimum degree has no such bound, but on the
//! meshes measured here it is as good or better (`linear::ND_LEAF`, `FillOrdering`).
//!
//! The separators come from straight cuts at several fractions (0.3 … 0.7) of the vertices
//! projected on 16 directions (graded meshes need more than the axes: a straight cut through
//! rings of small elements is long); the cut of least |S| / √(4 f (1 − f)) is taken, S being
//! the vertices on one side of the cut with a neighbour on the other (the smaller of the two
//! sides' boundaries; vertices on the cut line count to one side, so that a mesh line is
//! found as a separator). Subgraphs below a leaf size are ordered by AMD (a hybrid: the
//! dissection supplies the large top-level separators, AMD the rest).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymbolicCholeskyRaw};

/// The block graph of a symmetric CSC pattern: the blocks' unknowns and their adjacency.
pub struct BlockGraph {
    /// Unknowns of block b: `members[start[b]..start[b + 1]]`, in increasing order.
    pub start: Vec<usize>,
    pub members: Vec<usize>,
    /// Pattern of the block matrix (CSC, both triangles, diagonal included, rows sorted).
    pub ptr: Vec<usize>,
    pub idx: Vec<usize>,
}

impl BlockGraph {
    /// The block graph of the n × n pattern (`col_ptr`, `row_idx`) with unknown i in block
    /// `block[i]` (blocks numbered 0..n_blocks without gaps).
    pub fn new(n: usize, col_ptr: &[usize], row_idx: &[usize], block: &[usize]) -> Self {
        assert_eq!(block.len(), n, "one block per unknown");
        let (start, members) = block_members(block);
        let nb = start.len() - 1;
        // Block pattern: the union of the patterns of a block's columns, mapped to blocks.
        let (ptr, idx) = union_by_block(block, nb, |b, add| {
            for &j in &members[start[b]..start[b + 1]] {
                row_idx[col_ptr[j]..col_ptr[j + 1]]
                    .iter()
                    .for_each(|&i| add(i));
            }
        });
        BlockGraph {
            start,
            members,
            ptr,
            idx,
        }
    }

    /// The block graph of the sum of element matrices: unknown i in block `block[i]` (blocks
    /// numbered 0..n_blocks without gaps), element k coupling the unknowns
    /// `clique_idx[clique_ptr[k]..clique_ptr[k + 1]]` with each other. The same graph as
    /// [`Self::new`] of the assembled pattern, built without it: each block visits the
    /// elements of its unknowns, (unknowns per block)² less work than the unknowns' pattern.
    pub fn from_cliques(block: &[usize], clique_ptr: &[usize], clique_idx: &[usize]) -> Self {
        let (start, members) = block_members(block);
        let nb = start.len() - 1;
        let ne = clique_ptr.len() - 1;
        // Elements of each block (CSR; an element once per block).
        let mut mark = vec![usize::MAX; nb];
        let mut ep = vec![0usize; nb + 1];
        for k in 0..ne {
            for &i in &clique_idx[clique_ptr[k]..clique_ptr[k + 1]] {
                let b = block[i];
                if mark[b] != k {
                    mark[b] = k;
                    ep[b + 1] += 1;
                }
            }
        }
        for b in 0..nb {
            ep[b + 1] += ep[b];
        }
        let mut el = vec![0usize; ep[nb]];
        let mut fill = ep.clone();
        mark.iter_mut().for_each(|m| *m = usize::MAX);
        for k in 0..ne {
            for &i in &clique_idx[clique_ptr[k]..clique_ptr[k + 1]] {
                let b = block[i];
                if mark[b] != k {
                    mark[b] = k;
                    el[fill[b]] = k;
                    fill[b] += 1;
                }
            }
        }
        let (ptr, idx) = union_by_block(block, nb, |b, add| {
            for &k in &el[ep[b]..ep[b + 1]] {
                clique_idx[clique_ptr[k]..clique_ptr[k + 1]]
                    .iter()
                    .for_each(|&i| add(i));
            }
        });
        BlockGraph {
            start,
            members,
            ptr,
            idx,
        }
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// Whether the graph has no blocks.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The unknown permutation (forward: new position → unknown, and its inverse) of the
    /// block order `order` (position → block), each block's unknowns contiguous in
    /// increasing order.
    pub fn expand(&self, order: &[usize]) -> (Vec<usize>, Vec<usize>) {
        let n = self.members.len();
        let mut fwd = Vec::with_capacity(n);
        for &b in order {
            fwd.extend_from_slice(&self.members[self.start[b]..self.start[b + 1]]);
        }
        let mut inv = vec![0usize; n];
        for (k, &i) in fwd.iter().enumerate() {
            inv[i] = k;
        }
        (fwd, inv)
    }

    /// AMD order of the blocks (position → block).
    pub fn amd(&self) -> Result<Vec<usize>, faer::sparse::FaerError> {
        amd_order(self.len(), &self.ptr, &self.idx)
    }

    /// Geometric nested dissection order of the blocks (position → block) with block
    /// coordinates `x`; subgraphs of at most `leaf` blocks are ordered by AMD.
    pub fn nested_dissection(
        &self,
        x: &[[f64; 2]],
        leaf: usize,
    ) -> Result<Vec<usize>, faer::sparse::FaerError> {
        let nb = self.len();
        assert_eq!(x.len(), nb, "one coordinate per block");
        let mut nd = self.dissection(x, leaf);
        let mut out = Vec::with_capacity(nb);
        nd.order((0..nb).collect(), &mut out)?;
        debug_assert_eq!(out.len(), nb);
        Ok(out)
    }
}

/// A one-level dissection of a block graph (position → block): `order` holds the blocks of
/// part a (`order[..n_a]`), then of part b (`order[n_a..n_a + n_b]`), then the separator,
/// which disconnects a from b. Each part is ordered by itself (AMD or nested dissection).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bisection {
    pub order: Vec<usize>,
    pub n_a: usize,
    pub n_b: usize,
}

impl BlockGraph {
    /// The top-level separator of [`Self::nested_dissection`] with block coordinates `x`, the
    /// two parts ordered independently (both at once on two threads) by nested dissection
    /// with leaves of `leaf` blocks (`leaf` ≥ the part's size: AMD). None if no straight cut
    /// splits the graph.
    pub fn bisection(
        &self,
        x: &[[f64; 2]],
        leaf: usize,
    ) -> Result<Option<Bisection>, faer::sparse::FaerError> {
        let nb = self.len();
        assert_eq!(x.len(), nb, "one coordinate per block");
        let mut nd = self.dissection(x, leaf);
        let Some((a, b, sep)) = nd.split(&(0..nb).collect::<Vec<_>>()) else {
            return Ok(None);
        };
        // The parts' orderings only read the labels of their own part and of the separator
        // (set by the split), so each works on its own copy of the state; B's labels start
        // after any A could use, so no label is shared.
        let mut nd_b = nd.clone();
        nd_b.next_label += nb;
        let (n_a, n_b) = (a.len(), b.len());
        let mut order_a = Vec::with_capacity(n_a);
        let mut order_b = Vec::with_capacity(n_b);
        let (ra, rb) = rayon::join(|| nd.order(a, &mut order_a), || nd_b.order(b, &mut order_b));
        ra?;
        rb?;
        let mut order = order_a;
        order.append(&mut order_b);
        order.extend_from_slice(&sep);
        Ok(Some(Bisection { order, n_a, n_b }))
    }

    /// The recursion state of a dissection of this graph.
    fn dissection<'a>(&'a self, x: &'a [[f64; 2]], leaf: usize) -> Dissection<'a> {
        let nb = self.len();
        Dissection {
            ptr: &self.ptr,
            idx: &self.idx,
            x,
            leaf: leaf.max(8),
            label: vec![usize::MAX; nb],
            local: vec![0usize; nb],
            reach: (0..nb)
                .map(|v| {
                    self.idx[self.ptr[v]..self.ptr[v + 1]]
                        .iter()
                        .map(|&w| (x[w][0] - x[v][0]).hypot(x[w][1] - x[v][1]))
                        .fold(0.0, f64::max)
                })
                .collect(),
            next_label: 0,
        }
    }
}

/// faer's AMD on an n × n symmetric pattern (rows sorted), returning position → vertex.
fn amd_order(
    n: usize,
    ptr: &[usize],
    idx: &[usize],
) -> Result<Vec<usize>, faer::sparse::FaerError> {
    let sym = SymbolicSparseColMatRef::new_checked(n, n, ptr, None, idx);
    let (mut perm, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<usize>(
        n,
        idx.len(),
    ));
    faer::sparse::linalg::amd::order(
        &mut perm,
        &mut inv,
        sym,
        Default::default(),
        MemStack::new(&mut mem),
    )?;
    Ok(perm)
}

/// Cut positions tried along each direction (fraction of the subgraph below the cut).
const FRACTIONS: [f64; 5] = [0.3, 0.4, 0.5, 0.6, 0.7];

/// Subgraphs larger than this get the search over all directions and fractions.
const FULL_SEARCH: usize = 1024;

/// Keys sampled to place the cuts.
const SAMPLE: usize = 2048;

/// Unit vector of cut direction `d` (angle d · 180° / N_DIRECTIONS).
fn direction(d: usize) -> [f64; 2] {
    let t = std::f64::consts::PI * d as f64 / N_DIRECTIONS as f64;
    [t.cos(), t.sin()]
}

/// The block pattern (CSC, rows sorted) whose column b holds the blocks of the unknowns that
/// `neighbours(b, add)` passes to `add`, each once.
fn union_by_block(
    block: &[usize],
    nb: usize,
    mut neighbours: impl FnMut(usize, &mut dyn FnMut(usize)),
) -> (Vec<usize>, Vec<usize>) {
    let mut mark = vec![usize::MAX; nb];
    let mut ptr = Vec::with_capacity(nb + 1);
    let mut idx = Vec::new();
    ptr.push(0);
    for b in 0..nb {
        let first = idx.len();
        neighbours(b, &mut |i| {
            let bi = block[i];
            if mark[bi] != b {
                mark[bi] = b;
                idx.push(bi);
            }
        });
        idx[first..].sort_unstable();
        ptr.push(idx.len());
    }
    (ptr, idx)
}

/// The unknowns of each block of `block` (unknown → block, blocks 0..n_blocks without gaps):
/// block b holds `members[start[b]..start[b + 1]]`, in increasing order (a counting sort).
fn block_members(block: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let nb = block.iter().map(|&b| b + 1).max().unwrap_or(0);
    let mut start = vec![0usize; nb + 1];
    for &b in block {
        start[b + 1] += 1;
    }
    for b in 0..nb {
        start[b + 1] += start[b];
    }
    let mut members = vec![0usize; block.len()];
    let mut next = start.clone();
    for (i, &b) in block.iter().enumerate() {
        members[next[b]] = i;
        next[b] += 1;
    }
    (start, members)
}

/// The recursion state of [`BlockGraph::nested_dissection`].
#[derive(Clone)]
struct Dissection<'a> {
    ptr: &'a [usize],
    idx: &'a [usize],
    x: &'a [[f64; 2]],
    leaf: usize,
    /// Label of the subgraph a vertex currently belongs to.
    label: Vec<usize>,
    /// Local index of a vertex in its leaf.
    local: Vec<usize>,
    /// Longest edge at each vertex (Euclidean length).
    reach: Vec<f64>,
    next_label: usize,
}

/// Number of cut directions, spread evenly over 180°.
const N_DIRECTIONS: usize = 16;

/// One level of a nested dissection: the parts a and b that the separator disconnects.
type Split = (Vec<usize>, Vec<usize>, Vec<usize>);

impl Dissection<'_> {
    fn order(
        &mut self,
        set: Vec<usize>,
        out: &mut Vec<usize>,
    ) -> Result<(), faer::sparse::FaerError> {
        if set.len() <= self.leaf {
            return self.leaf_order(&set, out);
        }
        match self.split(&set) {
            // No separator splits this subgraph (e.g. a clique): one leaf.
            None => self.leaf_order(&set, out),
            Some((a, b, sep)) => {
                drop(set);
                self.order(a, out)?;
                self.order(b, out)?;
                out.extend_from_slice(&sep);
                Ok(())
            }
        }
    }

    /// The best straight-cut separator of the subgraph `set` (module doc): the parts below
    /// and above the cut and the separator, or None if no cut splits it.
    fn split(&mut self, set: &[usize]) -> Option<Split> {
        let n = set.len();
        let lab = self.next_label;
        self.next_label += 1;
        for &v in set {
            self.label[v] = lab;
        }
        // Coordinates and reaches of the set, contiguous (the cut search reads them often).
        let xs: Vec<[f64; 2]> = set.iter().map(|&v| self.x[v]).collect();
        let reach: Vec<f64> = set.iter().map(|&v| self.reach[v]).collect();
        let mut keys = vec![0.0; n];
        let stride = n.div_ceil(SAMPLE);
        let mut sorted = Vec::with_capacity(SAMPLE + 1);
        // The best cut: (cost, separator size, direction, cut value, tolerance, which side's
        // boundary). The cost, |S| / √(4 f (1 − f)) with f the fraction below the cut, takes
        // an off-median cut only for a clearly smaller separator.
        let mut best: Option<(f64, usize, [f64; 2], f64, f64, bool)> = None;
        // The top levels hold the large separators that dominate the flops: they get the
        // full search; smaller subgraphs the axes and diagonals around the median.
        let (n_dir, fractions): (usize, &[f64]) = if n > FULL_SEARCH {
            (N_DIRECTIONS, &FRACTIONS)
        } else {
            (4, &FRACTIONS[1..4])
        };
        for d in 0..n_dir {
            let dir = direction(d * N_DIRECTIONS / n_dir);
            for (k, p) in keys.iter_mut().zip(&xs) {
                *k = p[0] * dir[0] + p[1] * dir[1];
            }
            // The cut values at the fractions from a sorted sample (every `stride`-th key);
            // the fraction below each cut is then counted exactly.
            sorted.clear();
            sorted.extend(keys.iter().step_by(stride));
            sorted.sort_unstable_by(f64::total_cmp);
            let m = sorted.len();
            let (lo, hi) = keys
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &k| {
                    (a.min(k), b.max(k))
                });
            let tol = 1e-9 * (hi - lo);
            for &f in fractions {
                let cut = sorted[((f * m as f64) as usize).clamp(1, m - 1)];
                let below = keys.iter().filter(|&&k| k < cut - tol).count();
                let mut size = [0usize; 2];
                for i in 0..n {
                    if (keys[i] - cut).abs() <= reach[i] {
                        let up = keys[i] >= cut - tol;
                        if self.crosses(set[i], up, dir, cut - tol, lab) {
                            size[usize::from(up)] += 1;
                        }
                    }
                }
                let fb = below as f64 / n as f64;
                let balance = (4.0 * fb * (1.0 - fb)).max(1e-3).sqrt();
                for up in [false, true] {
                    let sz = size[usize::from(up)];
                    let cost = sz as f64 / balance;
                    if best.is_none_or(|b| cost < b.0) {
                        best = Some((cost, sz, dir, cut, tol, up));
                    }
                }
            }
        }
        let (_, size, dir, cut, tol, sep_up) = best.expect("directions tried");
        let mut sep = Vec::with_capacity(size);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for (i, &v) in set.iter().enumerate() {
            let k = xs[i][0] * dir[0] + xs[i][1] * dir[1];
            let up = k >= cut - tol;
            if up == sep_up
                && (k - cut).abs() <= reach[i]
                && self.crosses(v, up, dir, cut - tol, lab)
            {
                sep.push(v);
            } else if up {
                b.push(v);
            } else {
                a.push(v);
            }
        }
        if a.is_empty() || b.is_empty() {
            return None;
        }
        Some((a, b, sep))
    }

    /// Whether `v` (of subgraph `lab`, on the side `up` of the cut x · dir = `cut`: up means
    /// x · dir ≥ cut) has a neighbour of that subgraph on the other side.
    fn crosses(&self, v: usize, up: bool, dir: [f64; 2], cut: f64, lab: usize) -> bool {
        self.idx[self.ptr[v]..self.ptr[v + 1]].iter().any(|&w| {
            self.label[w] == lab && ((self.x[w][0] * dir[0] + self.x[w][1] * dir[1]) >= cut) != up
        })
    }

    /// AMD on the subgraph induced by `set`, appended to `out`.
    fn leaf_order(
        &mut self,
        set: &[usize],
        out: &mut Vec<usize>,
    ) -> Result<(), faer::sparse::FaerError> {
        let lab = self.next_label;
        self.next_label += 1;
        let mut sorted = set.to_vec();
        sorted.sort_unstable();
        for (k, &v) in sorted.iter().enumerate() {
            self.label[v] = lab;
            self.local[v] = k;
        }
        let mut ptr = Vec::with_capacity(sorted.len() + 1);
        let mut idx = Vec::new();
        ptr.push(0);
        for &v in &sorted {
            let first = idx.len();
            for &w in &self.idx[self.ptr[v]..self.ptr[v + 1]] {
                if self.label[w] == lab {
                    idx.push(self.local[w]);
                }
            }
            idx[first..].sort_unstable();
            ptr.push(idx.len());
        }
        let perm = amd_order(sorted.len(), &ptr, &idx)?;
        out.extend(perm.iter().map(|&k| sorted[k]));
        Ok(())
    }
}

/// Size of a Cholesky factor: stored entries of L and the flop count
/// Σ_j (c_j + c_j (c_j + 1) / 2) over its columns (c_j the entries of column j, diagonal
/// included: the divisions and the multiply-subtract pairs of an LDLᵀ, faer's measure).
/// For a supernodal factor the columns are those of the stored (relaxed) supernodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FactorStats {
    pub nnz: usize,
    pub flops: f64,
    pub supernodal: bool,
}

impl FactorStats {
    /// The statistics of a symbolic factorization.
    pub fn of(s: &SymbolicCholesky<usize>) -> Self {
        let col = |c: usize| c as f64 + (c * (c + 1)) as f64 / 2.0;
        match s.raw() {
            SymbolicCholeskyRaw::Simplicial(t) => {
                let p = t.col_ptr();
                FactorStats {
                    nnz: s.len_val(),
                    flops: p.windows(2).map(|w| col(w[1] - w[0])).sum(),
                    supernodal: false,
                }
            }
            SymbolicCholeskyRaw::Supernodal(t) => {
                let mut flops = 0.0;
                for k in 0..t.n_supernodes() {
                    let ncols = t.supernode_end()[k] - t.supernode_begin()[k];
                    let below = t.supernode(k).pattern().len();
                    flops += (0..ncols).map(|j| col(ncols - j + below)).sum::<f64>();
                }
                FactorStats {
                    nnz: s.len_val(),
                    flops,
                    supernodal: true,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 5-point Laplacian pattern of an m × m grid (vertex = block) with coordinates.
    fn grid(m: usize) -> (Vec<usize>, Vec<usize>, Vec<[f64; 2]>) {
        let id = |i: usize, j: usize| i * m + j;
        let mut ptr = vec![0];
        let mut idx = Vec::new();
        let mut x = Vec::new();
        for i in 0..m {
            for j in 0..m {
                let mut col = vec![id(i, j)];
                if i > 0 {
                    col.push(id(i - 1, j));
                }
                if i + 1 < m {
                    col.push(id(i + 1, j));
                }
                if j > 0 {
                    col.push(id(i, j - 1));
                }
                if j + 1 < m {
                    col.push(id(i, j + 1));
                }
                col.sort_unstable();
                idx.extend(col);
                ptr.push(idx.len());
                x.push([j as f64, i as f64]);
            }
        }
        (ptr, idx, x)
    }

    fn stats(n: usize, ptr: &[usize], idx: &[usize], order: &[usize]) -> FactorStats {
        let mut inv = vec![0; n];
        for (k, &v) in order.iter().enumerate() {
            inv[v] = k;
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, ptr, None, idx);
        let s = faer::sparse::linalg::cholesky::factorize_symbolic_cholesky(
            sym,
            faer::Side::Lower,
            faer::sparse::linalg::cholesky::SymmetricOrdering::Custom(
                faer::perm::PermRef::new_checked(order, &inv, n),
            ),
            Default::default(),
        )
        .unwrap();
        FactorStats::of(&s)
    }

    /// On a 2D grid the dissection is a permutation, and its factor is far smaller than that
    /// of the natural (banded) order: O(m² log m) entries against m³ (here 3.8e5 against
    /// 1.2e6; flops 1.3e7 against 6.4e7). It is not smaller than AMD's on this small grid
    /// (2.1e5 entries): measured against AMD on the plate with a hole, see `linear::ND_LEAF`.
    #[test]
    fn nested_dissection_is_a_permutation_with_less_fill_than_the_band() {
        let m = 100;
        let (ptr, idx, x) = grid(m);
        let n = m * m;
        let block: Vec<usize> = (0..n).collect();
        let g = BlockGraph::new(n, &ptr, &idx, &block);
        let nd = g.nested_dissection(&x, 64).unwrap();
        let mut seen = vec![false; n];
        for &v in &nd {
            assert!(!seen[v], "vertex {v} ordered twice");
            seen[v] = true;
        }
        assert!(seen.iter().all(|&s| s));
        let natural: Vec<usize> = (0..n).collect();
        let (b, d) = (stats(n, &ptr, &idx, &natural), stats(n, &ptr, &idx, &nd));
        assert!(2 * d.nnz < b.nnz, "ND {} vs band {} entries", d.nnz, b.nnz);
        assert!(
            4.0 * d.flops < b.flops,
            "ND {} vs band {} flops",
            d.flops,
            b.flops
        );
    }

    /// A graph below the leaf size is ordered by AMD alone.
    #[test]
    fn small_graph_is_one_amd_leaf() {
        let (ptr, idx, x) = grid(5);
        let n = 25;
        let block: Vec<usize> = (0..n).collect();
        let g = BlockGraph::new(n, &ptr, &idx, &block);
        assert_eq!(g.nested_dissection(&x, 64).unwrap(), g.amd().unwrap());
    }

    /// The bisection of an m × m grid: a permutation with a separator of at most a grid line,
    /// balanced parts and no edge between them; the same order on one and two threads.
    #[test]
    fn bisection_separates_two_balanced_parts() {
        let m = 60;
        let (ptr, idx, x) = grid(m);
        let n = m * m;
        let block: Vec<usize> = (0..n).collect();
        let g = BlockGraph::new(n, &ptr, &idx, &block);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| g.bisection(&x, usize::MAX).unwrap().expect("a grid splits"))
        };
        let b = run(2);
        assert_eq!(b, run(1));
        let mut part = vec![usize::MAX; n];
        for (k, &v) in b.order.iter().enumerate() {
            assert_eq!(part[v], usize::MAX, "vertex {v} ordered twice");
            part[v] = if k < b.n_a {
                0
            } else if k < b.n_a + b.n_b {
                1
            } else {
                2
            };
        }
        let sep = n - b.n_a - b.n_b;
        // A straight cut's separator: at most a grid line (a diagonal cut off the median
        // can be shorter), with neither part below a fifth of the grid.
        assert!(sep > 0 && sep <= m, "separator of {sep}");
        assert!(5 * b.n_a.min(b.n_b) >= n, "balance: {} / {}", b.n_a, b.n_b);
        for v in 0..n {
            for &w in &idx[ptr[v]..ptr[v + 1]] {
                assert!(
                    !(part[v] == 0 && part[w] == 1),
                    "edge {v}–{w} joins the parts"
                );
            }
        }
    }
}
