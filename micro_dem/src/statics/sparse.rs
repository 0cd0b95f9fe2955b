//! Sparse LDLᵀ of the free-free stiffness of a bonded assembly (faer's simplicial Cholesky).
//!
//! The beam stiffness is symmetric — `K₀ = Bᵀ D B` for small-displacement beams, the Hessian
//! of the beam energy for co-rotational ones — and couples only the two particles of a bond.
//! Without contacts in action (whose tangent is not symmetric) `K_ff` therefore has the
//! pattern of the bond graph over the free particles whatever bonds are broken: a broken bond
//! only zeroes its entries. [`SparsePattern`] does the symbolic analysis once per model and
//! set of prescribed DOFs — the fill-reducing ordering (approximate minimum degree on the
//! particle graph, each particle's three DOFs kept together), the elimination tree and the
//! structure of `L` — and records where every bond's 6 × 6 block goes; [`SparseLdlt`] refills
//! and refactorizes numerically in the same storage. An RVE of `n` free particles has about
//! `6n` bonds: `L` has `O(n log n)` entries against the `n²` of a dense factorization.
//!
//! The factorization is `P K_ff Pᵀ = L D Lᵀ` without pivoting (stable for the symmetric
//! positive definite stiffness of a bonded assembly held at its boundary). A zero, negative
//! or tiny pivot (`min |d| / max |d|` below [`super::newton::SINGULAR_PIVOT`]: a particle
//! that lost its bonds, a mechanism) is reported, and the caller takes the dense regularized
//! path instead.

use super::model::StaticModel;
use super::newton::Prescribed;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::simplicial::{
    self, SimplicialLdltRef, SymbolicSimplicialCholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};
use nalgebra::Matrix6;

/// Marks an entry of an element block that is not stored (a prescribed DOF or the lower
/// triangle).
const NONE: u32 = u32::MAX;

/// The symbolic analysis of `K_ff` for one model and set of prescribed DOFs (module docs).
#[derive(Debug, Clone)]
pub struct SparsePattern {
    n: usize,
    /// Position of free DOF `i` (in the order of [`Prescribed::free`]) in the factorized
    /// ordering.
    perm: Vec<usize>,
    /// Upper triangle of `P K_ff Pᵀ`, compressed columns, rows ascending.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicSimplicialCholesky<usize>,
    /// Per bond, the position in the values of each entry `(a, c)` of its 6 × 6 block
    /// (row-major), [`NONE`] where not stored.
    bond_pos: Vec<[u32; 36]>,
    req: StackReq,
}

impl SparsePattern {
    /// The analysis for `model` with `pres` prescribed; `None` if there is no free DOF.
    pub fn new(model: &StaticModel, pres: &Prescribed) -> Option<Self> {
        let nf = pres.free().len();
        if nf == 0 {
            return None;
        }
        let np = model.len();
        // Free particles (blocks) and the bond graph between them.
        let mut block_of = vec![usize::MAX; np];
        let mut blocks: Vec<Vec<usize>> = Vec::new();
        for (i, &d) in pres.free().iter().enumerate() {
            let p = d / 3;
            if block_of[p] == usize::MAX {
                block_of[p] = blocks.len();
                blocks.push(Vec::new());
            }
            blocks[block_of[p]].push(i);
        }
        let nb = blocks.len();
        let mut adj: Vec<Vec<usize>> = (0..nb).map(|b| vec![b]).collect();
        for b in model.bonds() {
            let (bi, bj) = (block_of[b.i], block_of[b.j]);
            if bi != usize::MAX && bj != usize::MAX {
                adj[bi].push(bj);
                adj[bj].push(bi);
            }
        }
        for a in &mut adj {
            a.sort_unstable();
            a.dedup();
        }
        let mut bptr = Vec::with_capacity(nb + 1);
        let mut bidx = Vec::new();
        bptr.push(0);
        for a in &adj {
            bidx.extend_from_slice(a);
            bptr.push(bidx.len());
        }
        let (mut bperm, mut binv) = (vec![0usize; nb], vec![0usize; nb]);
        let mut mem = MemBuffer::new(amd::order_scratch::<usize>(nb, bidx.len()));
        amd::order(
            &mut bperm,
            &mut binv,
            SymbolicSparseColMatRef::new_checked(nb, nb, &bptr, None, &bidx),
            Default::default(),
            MemStack::new(&mut mem),
        )
        .ok()?;
        let mut perm = vec![0usize; nf];
        let mut next = 0;
        for &b in &bperm {
            for &i in &blocks[b] {
                perm[i] = next;
                next += 1;
            }
        }
        // Upper-triangle pattern in the new ordering: column j holds the rows i ≤ j coupled
        // to it (same particle or bonded particles).
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); nf];
        for (b, a) in adj.iter().enumerate() {
            for &i in &blocks[b] {
                for &nbk in a {
                    for &k in &blocks[nbk] {
                        let (r, c) = (perm[k], perm[i]);
                        if r <= c {
                            cols[c].push(r);
                        }
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(nf + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len());
        }
        let sym = SymbolicSparseColMatRef::new_checked(nf, nf, &col_ptr, None, &row_idx);
        let mut etree = vec![0isize; nf];
        let mut counts = vec![0usize; nf];
        let mut mem = MemBuffer::new(
            simplicial::prefactorize_symbolic_cholesky_scratch::<usize>(nf, row_idx.len())
                .or(simplicial::factorize_simplicial_symbolic_cholesky_scratch::<usize>(nf)),
        );
        let tree = simplicial::prefactorize_symbolic_cholesky(
            &mut etree,
            &mut counts,
            sym,
            MemStack::new(&mut mem),
        );
        let symbolic = simplicial::factorize_simplicial_symbolic_cholesky(
            sym,
            tree,
            &counts,
            MemStack::new(&mut mem),
        )
        .ok()?;
        let pos = |r: usize, c: usize| -> u32 {
            let rows = &row_idx[col_ptr[c]..col_ptr[c + 1]];
            let k = rows.binary_search(&r).expect("in the pattern");
            (col_ptr[c] + k) as u32
        };
        let bond_pos = model
            .bonds()
            .iter()
            .map(|b| {
                let dofs = b.dofs();
                let mut out = [NONE; 36];
                for a in 0..6 {
                    if pres.is_fixed(dofs[a]) {
                        continue;
                    }
                    let ra = perm[pres.index(dofs[a])];
                    for c in 0..6 {
                        if pres.is_fixed(dofs[c]) {
                            continue;
                        }
                        let rc = perm[pres.index(dofs[c])];
                        if ra <= rc {
                            out[a * 6 + c] = pos(ra, rc);
                        }
                    }
                }
                out
            })
            .collect();
        let req = simplicial::factorize_simplicial_numeric_ldlt_scratch::<usize, f64>(nf);
        Some(SparsePattern {
            n: nf,
            perm,
            col_ptr,
            row_idx,
            symbolic,
            bond_pos,
            req,
        })
    }

    /// Number of free DOFs.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Entries of `L` (the diagonal `D` included).
    pub fn factor_len(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Position of free DOF `i` in the factorized ordering.
    #[inline]
    pub fn position(&self, i: usize) -> usize {
        self.perm[i]
    }
}

/// Numeric storage of one [`SparsePattern`]: the matrix values, `L D Lᵀ`, scratch.
pub struct SparseLdlt {
    pub(crate) a: Vec<f64>,
    l: Vec<f64>,
    buf: MemBuffer,
}

impl SparseLdlt {
    pub fn new(p: &SparsePattern) -> Self {
        SparseLdlt {
            a: vec![0.0; p.row_idx.len()],
            l: vec![0.0; p.symbolic.len_val()],
            buf: MemBuffer::new(p.req),
        }
    }

    /// Adds bond `k`'s block `ke` (DOFs `[u_i, φ_i, u_j, φ_j]`) to the matrix.
    #[inline]
    pub(crate) fn add_bond(&mut self, p: &SparsePattern, k: usize, ke: &Matrix6<f64>) {
        let pos = &p.bond_pos[k];
        for a in 0..6 {
            for c in 0..6 {
                let at = pos[a * 6 + c];
                if at != NONE {
                    self.a[at as usize] += ke[(a, c)];
                }
            }
        }
    }

    /// Factorizes the assembled matrix; returns `min |d| / max |d|` over the pivots, 0 for a
    /// zero or negative pivot (module docs).
    pub(crate) fn factor(&mut self, p: &SparsePattern) -> f64 {
        let sym = SymbolicSparseColMatRef::new_checked(p.n, p.n, &p.col_ptr, None, &p.row_idx);
        let a = SparseColMatRef::new(sym, &self.a);
        let ok = simplicial::factorize_simplicial_numeric_ldlt::<usize, f64>(
            &mut self.l,
            a,
            LdltRegularization::default(),
            &p.symbolic,
            MemStack::new(&mut self.buf),
        );
        if ok.is_err() {
            return 0.0;
        }
        let (lp, li) = (p.symbolic.col_ptr(), p.symbolic.row_idx());
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for j in 0..p.n {
            debug_assert_eq!(li[lp[j]], j, "the diagonal leads each column of L");
            let d = self.l[lp[j]];
            if d <= 0.0 || !d.is_finite() {
                return 0.0;
            }
            lo = lo.min(d);
            hi = hi.max(d);
        }
        if hi > 0.0 { lo / hi } else { 0.0 }
    }

    /// Solves `K_ff x = b` for every column of `x` (in the factorized ordering).
    pub(crate) fn solve(&mut self, p: &SparsePattern, x: MatMut<'_, f64>) {
        SimplicialLdltRef::new(&p.symbolic, &self.l).solve_in_place_with_conj(
            Conj::No,
            x,
            Par::Seq,
            MemStack::new(&mut self.buf),
        );
    }
}
