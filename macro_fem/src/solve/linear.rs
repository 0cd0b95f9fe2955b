//! Sparse linear solves with faer: Cholesky (LLᵀ) for symmetric tangents, LU with partial
//! pivoting otherwise. The symbolic analysis (ordering, elimination tree, supernodes) is done
//! once per pattern; each Newton iteration refactorizes numerically into the same storage.
//!
//! The FE solver orders the unknowns itself (node-graph AMD or nested dissection,
//! [`super::ordering`]) and assembles the lower triangle of K_ff directly in that elimination
//! order ([`LinearSolver::cholesky_ordered`], `assembly::Storage::Lower`), so the numeric
//! factorization reads the assembled values in place. [`LinearSolver::with_ordering`] takes a
//! full pattern in any numbering and orders it ([`Ordering`]): LU, and Cholesky for callers
//! without an elimination order of their own.
//!
//! faer runs sequentially here (`Par::Seq`): its parallel kernels are not guaranteed to
//! round identically on different thread counts, and the element loop already uses the cores.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{self, LltRef, SymbolicCholesky};
use faer::sparse::linalg::lu::{self, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use super::ordering::{BlockGraph, FactorStats};
use super::schur::{SplitCholesky, symbolic_lower};

/// A failed factorization.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct FactorError(pub String);

enum Kind {
    Llt {
        symbolic: SymbolicCholesky<usize>,
        values: Vec<f64>,
    },
    Lu {
        symbolic: SymbolicLu<usize>,
        numeric: NumericLu<usize, f64>,
    },
    /// Cholesky in two parts and a separator ([`super::schur`]).
    Split(Box<SplitCholesky>),
}

/// The fill-reducing ordering of a Cholesky factorization.
#[derive(Debug, Clone, Copy)]
pub enum Ordering<'a> {
    /// faer's approximate minimum degree ordering of the unknowns' graph.
    Amd,
    /// AMD on the block graph (`block[i]` in 0..n_blocks, e.g. the node of a nodal DOF; the
    /// quotient graph whose vertices are the blocks), each block's unknowns kept together in
    /// their order. The DOFs of one node share their sparsity, so this is the ordering AMD
    /// finds on the DOF graph up to ties, computed on a graph with (DOFs per node)² fewer
    /// edges.
    BlockAmd { block: &'a [usize] },
    /// Geometric nested dissection of the block graph ([`super::ordering`]) with block
    /// coordinates `x` (the node position of a nodal block), leaves of at most `leaf`
    /// blocks ordered by AMD: less fill and fewer flops than AMD on 2D meshes.
    BlockNestedDissection {
        block: &'a [usize],
        x: &'a [[f64; 2]],
        leaf: usize,
    },
}

/// Leaf size of the nested dissection (blocks). Measured on the Q9/Q4 plate-with-hole mesh
/// n = 64 (98 688 nodes): leaves of 64 nodes give 7.6e9 factor flops (AMD: 10.5e9) but a
/// factor with as many entries as AMD's and an ordering that costs more than it saves;
/// leaves of 2048 give 7.9e9 flops and 3 % fewer entries than AMD at a third of the cost.
/// On the T6/T3 mesh of the same n it gives 11 % more entries and 7 % more flops than AMD.
pub const ND_LEAF: usize = 2048;

/// When the sparse LU takes faer's supernodal factorization instead of its simplicial one:
/// at a flop-per-entry ratio of the factors above half of faer's default (0.5 × 40). The
/// faer default keeps the simplicial kernel for the FE² macro tangents (440 free DOFs of Q4/Q4,
/// flops/nnz between 20 and 40), where the supernodal one is 2.9× faster: the default scene's
/// 546 factorizations take 0.25 s instead of 0.73 s (1.34 → 0.46 ms each).
const LU_SUPERNODAL_THRESHOLD: SupernodalThreshold = SupernodalThreshold(0.5);

/// A reusable sparse factorization of one pattern.
pub struct LinearSolver {
    n: usize,
    /// Entries of the analysed pattern (the pattern itself is the caller's).
    nnz: usize,
    kind: Kind,
    buffer: MemBuffer,
    /// Pre-ordered Cholesky ([`Self::cholesky_ordered`]): the matrix index of each unknown,
    /// and the right-hand side in matrix order.
    pos: Option<(Vec<usize>, Vec<f64>)>,
    factored: bool,
    /// Number of numeric factorizations done.
    pub factorizations: usize,
    /// Entries and flops of the Cholesky factor (None for LU).
    pub stats: Option<FactorStats>,
    /// Wall time of the symbolic analysis (ordering, elimination tree, supernodes), of all
    /// numeric factorizations and of all solves (s).
    pub analysis_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
}

impl LinearSolver {
    /// Symbolic analysis of the CSC pattern (both triangles stored); `symmetric` selects
    /// Cholesky (reading the lower triangle, AMD ordering) over LU.
    pub fn new(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        symmetric: bool,
    ) -> Result<Self, FactorError> {
        Self::with_ordering(n, col_ptr, row_idx, symmetric, Ordering::Amd)
    }

    /// [`Self::new`] with the Cholesky fill-reducing `ordering` (LU orders by itself).
    pub fn with_ordering(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        symmetric: bool,
        ordering: Ordering<'_>,
    ) -> Result<Self, FactorError> {
        let t0 = std::time::Instant::now();
        let sym = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
        let fail = |e: faer::sparse::FaerError| FactorError(format!("symbolic analysis: {e:?}"));
        let mut stats = None;
        let (kind, req) = if symmetric {
            let perm = match ordering {
                Ordering::Amd => None,
                Ordering::BlockAmd { block } => {
                    let g = BlockGraph::new(n, col_ptr, row_idx, block);
                    Some(g.expand(&g.amd().map_err(fail)?))
                }
                Ordering::BlockNestedDissection { block, x, leaf } => {
                    let g = BlockGraph::new(n, col_ptr, row_idx, block);
                    Some(g.expand(&g.nested_dissection(x, leaf).map_err(fail)?))
                }
            };
            let ordering = match &perm {
                Some((fwd, inv)) => cholesky::SymmetricOrdering::Custom(
                    faer::perm::PermRef::new_checked(fwd, inv, n),
                ),
                None => cholesky::SymmetricOrdering::Amd,
            };
            let s = cholesky::factorize_symbolic_cholesky(
                sym,
                Side::Lower,
                ordering,
                Default::default(),
            )
            .map_err(fail)?;
            stats = Some(FactorStats::of(&s));
            llt(s)
        } else {
            let params = lu::LuSymbolicParams {
                supernodal_flop_ratio_threshold: LU_SUPERNODAL_THRESHOLD,
                ..Default::default()
            };
            let s = lu::factorize_symbolic_lu(sym, params).map_err(fail)?;
            let req = s
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default())
                .or(s.solve_in_place_scratch::<f64>(1, Par::Seq));
            (
                Kind::Lu {
                    symbolic: s,
                    numeric: NumericLu::new(),
                },
                req,
            )
        };
        Ok(LinearSolver {
            n,
            nnz: row_idx.len(),
            kind,
            buffer: MemBuffer::new(req),
            pos: None,
            factored: false,
            factorizations: 0,
            stats,
            analysis_s: t0.elapsed().as_secs_f64(),
            factor_s: 0.0,
            solve_s: 0.0,
        })
    }

    /// Cholesky of a matrix stored as its lower triangle already in elimination order
    /// (`col_ptr`, `row_idx`: rows sorted, row ≥ column), unknown i of the caller's
    /// numbering at row and column `pos[i]`. The factorization then reads the values in
    /// place (no permuted copy per factorization); [`Self::solve_in_place`] takes and returns
    /// vectors in the caller's numbering. `analysis_s` includes `ordering_s`, the wall time
    /// the caller spent on the ordering. With `split = Some((n_a, n_b))` the order is
    /// [A | B | S], two parts of n_a and n_b unknowns that the rest S separates, factorized
    /// at once ([`super::schur`]).
    pub fn cholesky_ordered(
        col_ptr: &[usize],
        row_idx: &[usize],
        pos: Vec<usize>,
        ordering_s: f64,
        split: Option<(usize, usize)>,
    ) -> Result<Self, FactorError> {
        let t0 = std::time::Instant::now();
        let n = pos.len();
        let (kind, stats, req) = match split {
            Some((n_a, n_b)) => {
                let s = SplitCholesky::new(col_ptr, row_idx, n_a, n_b)?;
                let stats = s.stats;
                (Kind::Split(Box::new(s)), stats, StackReq::EMPTY)
            }
            None => {
                let s = symbolic_lower(n, col_ptr, None, row_idx, Default::default())?;
                let stats = FactorStats::of(&s);
                let (kind, req) = llt(s);
                (kind, stats, req)
            }
        };
        Ok(LinearSolver {
            n,
            nnz: row_idx.len(),
            kind,
            buffer: MemBuffer::new(req),
            pos: Some((pos, vec![0.0; n])),
            factored: false,
            factorizations: 0,
            stats: Some(stats),
            analysis_s: ordering_s + t0.elapsed().as_secs_f64(),
            factor_s: 0.0,
            solve_s: 0.0,
        })
    }

    /// Whether this solver uses Cholesky.
    pub fn is_cholesky(&self) -> bool {
        matches!(self.kind, Kind::Llt { .. } | Kind::Split(_))
    }

    /// Numeric factorization of the matrix with `values` in the analysed pattern
    /// (`col_ptr`, `row_idx`: the pattern given to the analysis, not copied by it).
    pub fn factorize(
        &mut self,
        col_ptr: &[usize],
        row_idx: &[usize],
        values: &[f64],
    ) -> Result<(), FactorError> {
        let t0 = std::time::Instant::now();
        self.factored = false;
        assert!(
            col_ptr.len() == self.n + 1 && row_idx.len() == self.nnz && values.len() == self.nnz,
            "factorize: not the analysed pattern"
        );
        if values.iter().any(|v| !v.is_finite()) {
            return Err(FactorError("the tangent holds non-finite entries".into()));
        }
        let sym = SymbolicSparseColMatRef::new_checked(self.n, self.n, col_ptr, None, row_idx);
        let a = SparseColMatRef::new(sym, values);
        let stack = MemStack::new(&mut self.buffer);
        match &mut self.kind {
            Kind::Llt { symbolic, values } => {
                symbolic
                    .factorize_numeric_llt::<f64>(
                        values,
                        a,
                        Side::Lower,
                        Default::default(),
                        Par::Seq,
                        stack,
                        Default::default(),
                    )
                    .map_err(|e| {
                        FactorError(format!(
                            "Cholesky factorization failed ({e:?}): the tangent is not positive definite"
                        ))
                    })?;
            }
            Kind::Lu { symbolic, numeric } => {
                symbolic
                    .factorize_numeric_lu::<f64>(numeric, a, Par::Seq, stack, Default::default())
                    .map_err(|e| {
                        FactorError(format!("LU factorization failed ({e:?}): singular tangent"))
                    })?;
            }
            Kind::Split(s) => s.factorize(col_ptr, row_idx, values)?,
        }
        self.factored = true;
        self.factorizations += 1;
        self.factor_s += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Solves A x = rhs in place (after [`Self::factorize`]).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before factorization");
        let t0 = std::time::Instant::now();
        match &mut self.pos {
            Some((pos, xp)) => {
                for (i, &p) in pos.iter().enumerate() {
                    xp[p] = rhs[i];
                }
                solve_raw(&mut self.kind, &mut self.buffer, xp);
                for (i, &p) in pos.iter().enumerate() {
                    rhs[i] = xp[p];
                }
            }
            None => solve_raw(&mut self.kind, &mut self.buffer, rhs),
        }
        self.solve_s += t0.elapsed().as_secs_f64();
    }
}

/// A Cholesky factorization of the analysed `symbolic` (its values still to be computed) and
/// the scratch space of its factorization and solves.
fn llt(symbolic: SymbolicCholesky<usize>) -> (Kind, StackReq) {
    let req = symbolic
        .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
        .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
    let values = vec![0.0; symbolic.len_val()];
    (Kind::Llt { symbolic, values }, req)
}

/// The triangular solves of a factorization, in its own numbering.
fn solve_raw(kind: &mut Kind, buffer: &mut MemBuffer, rhs: &mut [f64]) {
    let n = rhs.len();
    let stack = MemStack::new(buffer);
    match kind {
        Kind::Llt { symbolic, values } => LltRef::new(symbolic, values).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            stack,
        ),
        Kind::Lu { symbolic, numeric } => LuRef::new_unchecked(symbolic, numeric)
            .solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(rhs, n, 1),
                Par::Seq,
                stack,
            ),
        Kind::Split(s) => s.solve_in_place(rhs),
    }
}

/// y = A x for a CSC matrix (pattern + values).
pub fn csc_matvec(col_ptr: &[usize], row_idx: &[usize], values: &[f64], x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..col_ptr.len() - 1 {
        let xj = x[j];
        for p in col_ptr[j]..col_ptr[j + 1] {
            y[row_idx[p]] += values[p] * xj;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1D Laplacian with a Dirichlet end: solved by both factorizations, refactorized.
    #[test]
    fn cholesky_and_lu_solve_and_refactorize() {
        let n: usize = 50;
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        let mut vals = Vec::new();
        for j in 0..n {
            for i in j.saturating_sub(1)..(j + 2).min(n) {
                row_idx.push(i);
                vals.push(if i == j { 2.0 } else { -1.0 });
            }
            col_ptr.push(row_idx.len());
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        for sym in [true, false] {
            let mut s = LinearSolver::new(n, &col_ptr, &row_idx, sym).unwrap();
            for scale in [1.0, 3.0] {
                let v: Vec<f64> = vals.iter().map(|x| x * scale).collect();
                s.factorize(&col_ptr, &row_idx, &v).unwrap();
                let mut x = b.clone();
                s.solve_in_place(&mut x);
                let mut r = vec![0.0; n];
                csc_matvec(&col_ptr, &row_idx, &v, &x, &mut r);
                for i in 0..n {
                    assert!((r[i] - b[i]).abs() < 1e-12);
                }
            }
            assert_eq!(s.factorizations, 2);
        }
        // Blocks of two unknowns: the block ordering solves the same system.
        let block: Vec<usize> = (0..n).map(|i| i / 2).collect();
        let x1: Vec<[f64; 2]> = (0..n / 2).map(|b| [b as f64, 0.0]).collect();
        for ordering in [
            Ordering::BlockAmd { block: &block },
            Ordering::BlockNestedDissection {
                block: &block,
                x: &x1,
                leaf: 8,
            },
        ] {
            let mut s = LinearSolver::with_ordering(n, &col_ptr, &row_idx, true, ordering).unwrap();
            s.factorize(&col_ptr, &row_idx, &vals).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&mut x);
            let mut r = vec![0.0; n];
            csc_matvec(&col_ptr, &row_idx, &vals, &x, &mut r);
            for i in 0..n {
                assert!((r[i] - b[i]).abs() < 1e-12);
            }
        }
        // Indefinite → Cholesky refuses.
        let mut s = LinearSolver::new(n, &col_ptr, &row_idx, true).unwrap();
        let v: Vec<f64> = vals.iter().map(|x| -x).collect();
        assert!(s.factorize(&col_ptr, &row_idx, &v).is_err());
    }
}
