//! Sparse linear solves with faer: Cholesky (LLᵀ) for symmetric tangents, LU with partial
//! pivoting otherwise. The symbolic analysis (ordering, elimination tree, supernodes) is done
//! once per pattern; each Newton iteration refactorizes numerically into the same storage.
//!
//! faer runs sequentially here (`Par::Seq`): its parallel kernels are not guaranteed to
//! round identically on different thread counts, and the element loop already uses the cores.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{self, LltRef, SymbolicCholesky};
use faer::sparse::linalg::lu::{self, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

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
}

/// A reusable sparse factorization of one pattern.
pub struct LinearSolver {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    kind: Kind,
    buffer: MemBuffer,
    factored: bool,
    /// Number of numeric factorizations done.
    pub factorizations: usize,
}

impl LinearSolver {
    /// Symbolic analysis of the CSC pattern (both triangles stored); `symmetric` selects
    /// Cholesky (reading the lower triangle) over LU.
    pub fn new(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        symmetric: bool,
    ) -> Result<Self, FactorError> {
        Self::with_blocks(n, col_ptr, row_idx, symmetric, None)
    }

    /// [`Self::new`] with the unknowns grouped into blocks (`block[i]` in 0..n_blocks, e.g.
    /// the node of a nodal DOF): the Cholesky fill-reducing ordering is then the approximate
    /// minimum degree ordering of the block graph (the quotient graph whose vertices are the
    /// blocks), each block's unknowns kept together in their order. The DOFs of one node share
    /// their sparsity, so this is the ordering AMD finds on the DOF graph up to ties, computed
    /// on a graph with (DOFs per node)² fewer edges.
    pub fn with_blocks(
        n: usize,
        col_ptr: &[usize],
        row_idx: &[usize],
        symmetric: bool,
        block: Option<&[usize]>,
    ) -> Result<Self, FactorError> {
        let sym = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
        let fail = |e: faer::sparse::FaerError| FactorError(format!("symbolic analysis: {e:?}"));
        let (kind, req) = if symmetric {
            let perm = match block {
                Some(b) => Some(block_amd(n, col_ptr, row_idx, b).map_err(fail)?),
                None => None,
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
            let req = s
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
                .or(s.solve_in_place_scratch::<f64>(1, Par::Seq));
            let values = vec![0.0; s.len_val()];
            (
                Kind::Llt {
                    symbolic: s,
                    values,
                },
                req,
            )
        } else {
            let s = lu::factorize_symbolic_lu(sym, Default::default()).map_err(fail)?;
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
            col_ptr: col_ptr.to_vec(),
            row_idx: row_idx.to_vec(),
            kind,
            buffer: MemBuffer::new(req),
            factored: false,
            factorizations: 0,
        })
    }

    /// Whether this solver uses Cholesky.
    pub fn is_cholesky(&self) -> bool {
        matches!(self.kind, Kind::Llt { .. })
    }

    /// Numeric factorization of the matrix with `values` in the analysed pattern.
    pub fn factorize(&mut self, values: &[f64]) -> Result<(), FactorError> {
        self.factored = false;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(FactorError("the tangent holds non-finite entries".into()));
        }
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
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
        }
        self.factored = true;
        self.factorizations += 1;
        Ok(())
    }

    /// Solves A x = rhs in place (after [`Self::factorize`]).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before factorization");
        let stack = MemStack::new(&mut self.buffer);
        let x = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        match &self.kind {
            Kind::Llt { symbolic, values } => {
                LltRef::new(symbolic, values).solve_in_place_with_conj(Conj::No, x, Par::Seq, stack)
            }
            Kind::Lu { symbolic, numeric } => LuRef::new_unchecked(symbolic, numeric)
                .solve_in_place_with_conj(Conj::No, x, Par::Seq, stack),
        }
    }
}

/// The permutation (forward: new position → unknown, and its inverse) that orders the
/// blocks of a symmetric CSC pattern by AMD on the block graph and keeps each block's
/// unknowns contiguous in increasing order.
fn block_amd(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
    block: &[usize],
) -> Result<(Vec<usize>, Vec<usize>), faer::sparse::FaerError> {
    assert_eq!(block.len(), n, "one block per unknown");
    let nb = block.iter().map(|&b| b + 1).max().unwrap_or(0);
    // Unknowns of each block (counting sort keeps them in increasing order).
    let mut start = vec![0usize; nb + 1];
    for &b in block {
        start[b + 1] += 1;
    }
    for b in 0..nb {
        start[b + 1] += start[b];
    }
    let mut members = vec![0usize; n];
    let mut next = start.clone();
    for (i, &b) in block.iter().enumerate() {
        members[next[b]] = i;
        next[b] += 1;
    }
    // Block pattern: the union of the patterns of a block's columns, mapped to blocks.
    let mut mark = vec![usize::MAX; nb];
    let mut bptr = Vec::with_capacity(nb + 1);
    let mut bidx = Vec::with_capacity(row_idx.len() / 4 + nb);
    bptr.push(0);
    for b in 0..nb {
        let first = bidx.len();
        for &j in &members[start[b]..start[b + 1]] {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                let bi = block[i];
                if mark[bi] != b {
                    mark[bi] = b;
                    bidx.push(bi);
                }
            }
        }
        bidx[first..].sort_unstable();
        bptr.push(bidx.len());
    }
    let bsym = SymbolicSparseColMatRef::new_checked(nb, nb, &bptr, None, &bidx);
    let (mut bperm, mut binv) = (vec![0usize; nb], vec![0usize; nb]);
    let mut mem = MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<usize>(
        nb,
        bidx.len(),
    ));
    faer::sparse::linalg::amd::order(
        &mut bperm,
        &mut binv,
        bsym,
        Default::default(),
        MemStack::new(&mut mem),
    )?;
    let mut fwd = Vec::with_capacity(n);
    for &b in &bperm {
        fwd.extend_from_slice(&members[start[b]..start[b + 1]]);
    }
    let mut inv = vec![0usize; n];
    for (k, &i) in fwd.iter().enumerate() {
        inv[i] = k;
    }
    Ok((fwd, inv))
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
                s.factorize(&v).unwrap();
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
        let mut s = LinearSolver::with_blocks(n, &col_ptr, &row_idx, true, Some(&block)).unwrap();
        s.factorize(&vals).unwrap();
        let mut x = b.clone();
        s.solve_in_place(&mut x);
        let mut r = vec![0.0; n];
        csc_matvec(&col_ptr, &row_idx, &vals, &x, &mut r);
        for i in 0..n {
            assert!((r[i] - b[i]).abs() < 1e-12);
        }
        // Indefinite → Cholesky refuses.
        let mut s = LinearSolver::new(n, &col_ptr, &row_idx, true).unwrap();
        let v: Vec<f64> = vals.iter().map(|x| -x).collect();
        assert!(s.factorize(&v).is_err());
    }
}
