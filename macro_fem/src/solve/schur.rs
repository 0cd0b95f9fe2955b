//! Cholesky factorization of a matrix split by a vertex separator into two parts that it
//! disconnects (one level of nested dissection), the two parts factorized at once.
//!
//! In the elimination order [A | B | S] the lower triangle of K holds no entry coupling A and
//! B, and its Cholesky factor is
//!
//! ```text
//!     L = | L_A    0      0   |      L_A L_Aᵀ = K_AA,  W_Aᵀ = K_SA L_A⁻ᵀ (likewise B),
//!         | 0      L_B    0   |      L_S L_Sᵀ = S = K_SS − W_Aᵀ W_A − W_Bᵀ W_B,
//!         | W_Aᵀ   W_Bᵀ   L_S |
//! ```
//!
//! S being the Schur complement of the separator. Part P's matrix with the whole separator
//! block, M_P = [[K_PP, K_PS], [K_SP, K_SS]], has the factor [[L_P, 0], [W_Pᵀ, L_SP]] with
//! L_SP L_SPᵀ = Σ_P = K_SS − W_Pᵀ W_P. Σ_P is positive definite when K is (it is S plus the
//! other part's positive semi-definite W_Qᵀ W_Q), so both M_P are factorized by faer's
//! supernodal Cholesky, independently (on two threads when there are two), reading the values
//! of K in place; then S = Σ_A + Σ_B − K_SS, a dense m × m matrix (m the separator's
//! unknowns, O(√n) on a 2D mesh), is factorized densely. The solve uses the parts' forward and
//! backward substitutions with the separator's rows carried by L_SP (module
//! [`SplitCholesky::solve_in_place`]).
//!
//! Every step runs sequentially inside (`Par::Seq`), and the split does not depend on the
//! thread count, so the result is bitwise the same on one thread and on two.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::matmul::triangular::{BlockStructure, matmul};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    self, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    supernodal::SupernodalLltRef,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Accum, Conj, Mat, MatMut, Par, Side};

use super::linear::FactorError;
use super::ordering::FactorStats;

/// One part P with the separator: M_P = [[K_PP, K_PS], [K_SP, K_SS]], stored as a view of
/// the full lower triangle (its columns' entries at their places in K's value array).
struct Part {
    /// First unknown of the part in the full elimination order, and its unknowns.
    first: usize,
    len: usize,
    /// M_P's columns: start in K's entry arrays, entries, and the rows in M_P's numbering
    /// (an array as long as K's entries, meaningful at M_P's columns only).
    col_ptr: Vec<usize>,
    col_nnz: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    buffer: MemBuffer,
    /// L_SP (dense, lower; zero above the diagonal) and Σ_P = L_SP L_SPᵀ (lower triangle).
    l_sp: Mat<f64>,
    sigma: Mat<f64>,
    /// Work vector of M_P's size.
    work: Vec<f64>,
}

/// The two-part Cholesky factorization (module doc).
pub(super) struct SplitCholesky {
    parts: [Part; 2],
    /// First separator unknown (n_a + n_b) and the separator's unknowns m.
    s0: usize,
    m: usize,
    /// Dense Cholesky factor of the Schur complement S (lower).
    l_s: Mat<f64>,
    dense_buffer: MemBuffer,
    /// Entries and flops of the factorization as done: both parts (each with the dense
    /// separator block), the two products Σ_P and the dense factor of S.
    pub stats: FactorStats,
}

/// The symbolic supernodal Cholesky of an n × n matrix given by its lower triangle (column
/// j: rows `row_idx[col_ptr[j]..][..nnz(j)]`, sorted, ≥ j), in the identity order.
pub(super) fn symbolic_lower(
    n: usize,
    col_ptr: &[usize],
    col_nnz: Option<&[usize]>,
    row_idx: &[usize],
    threshold: SupernodalThreshold,
) -> Result<SymbolicCholesky<usize>, FactorError> {
    let nnz = |j: usize| col_nnz.map_or(col_ptr[j + 1] - col_ptr[j], |c| c[j]);
    // faer's symbolic analysis without a permutation reads the upper triangle whatever side
    // it is told (it converts only permuted input); its numeric supernodal factorization
    // reads the lower one in place. So the analysis gets the transposed pattern.
    let mut up_ptr = vec![0usize; n + 1];
    for j in 0..n {
        for &r in &row_idx[col_ptr[j]..][..nnz(j)] {
            up_ptr[r + 1] += 1;
        }
    }
    for c in 0..n {
        up_ptr[c + 1] += up_ptr[c];
    }
    let mut up_idx = vec![0usize; up_ptr[n]];
    let mut next = up_ptr.clone();
    for j in 0..n {
        for &r in &row_idx[col_ptr[j]..][..nnz(j)] {
            up_idx[next[r]] = j;
            next[r] += 1;
        }
    }
    drop(next);
    let sym = SymbolicSparseColMatRef::new_checked(n, n, &up_ptr, None, &up_idx);
    cholesky::factorize_symbolic_cholesky(
        sym,
        Side::Upper,
        cholesky::SymmetricOrdering::Identity,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        },
    )
    .map_err(|e| FactorError(format!("symbolic analysis: {e:?}")))
}

/// The supernodal factor of a part (checked supernodal in `Part::new`).
fn supernodal<'a>(
    symbolic: &'a SymbolicCholesky<usize>,
    values: &'a [f64],
) -> SupernodalLltRef<'a, usize, f64> {
    let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else {
        unreachable!("checked in Part::new")
    };
    SupernodalLltRef::new(sn, values)
}

impl Part {
    /// Part [first, first + len) of the lower triangle (`col_ptr`, `row_idx`, n × n) with
    /// the separator [s0, n).
    fn new(
        col_ptr: &[usize],
        row_idx: &[usize],
        first: usize,
        len: usize,
        s0: usize,
    ) -> Result<Self, FactorError> {
        let n = col_ptr.len() - 1;
        let m = n - s0;
        let nm = len + m;
        let cols = (first..first + len).chain(s0..n);
        let mut p_ptr = Vec::with_capacity(nm + 1);
        let mut p_nnz = Vec::with_capacity(nm);
        let mut p_row = vec![0usize; row_idx.len()];
        for j in cols {
            p_ptr.push(col_ptr[j]);
            p_nnz.push(col_ptr[j + 1] - col_ptr[j]);
            for p in col_ptr[j]..col_ptr[j + 1] {
                let r = row_idx[p];
                p_row[p] = if (first..first + len).contains(&r) {
                    r - first
                } else if r >= s0 {
                    len + r - s0
                } else {
                    return Err(FactorError(format!(
                        "the separator does not separate: unknown {j} couples to {r} of the other part"
                    )));
                };
            }
        }
        p_ptr.push(col_ptr[n]);
        let symbolic = symbolic_lower(
            nm,
            &p_ptr,
            Some(&p_nnz),
            &p_row,
            SupernodalThreshold::FORCE_SUPERNODAL,
        )?;
        // Validates the view once; the factorizations then build it unchecked.
        SymbolicSparseColMatRef::new_checked(nm, nm, &p_ptr, Some(&p_nnz), &p_row);
        let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else {
            return Err(FactorError("the part's factor is not supernodal".into()));
        };
        let req = StackReq::or(
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            sn.solve_in_place_scratch::<f64>(1, Par::Seq),
        );
        Ok(Part {
            first,
            len,
            values: vec![0.0; symbolic.len_val()],
            col_ptr: p_ptr,
            col_nnz: p_nnz,
            row_idx: p_row,
            symbolic,
            buffer: MemBuffer::new(req),
            l_sp: Mat::zeros(m, m),
            sigma: Mat::zeros(m, m),
            work: vec![0.0; nm],
        })
    }

    /// Numeric factorization of M_P with K's `values`; then L_SP and Σ_P.
    fn factorize(&mut self, values: &[f64]) -> Result<(), FactorError> {
        let nm = self.work.len();
        // SAFETY: the same arrays passed `new_checked` in `Part::new` and are not changed.
        let sym = unsafe {
            SymbolicSparseColMatRef::new_unchecked(
                nm,
                nm,
                &self.col_ptr,
                Some(&self.col_nnz),
                &self.row_idx,
            )
        };
        let a = SparseColMatRef::new(sym, values);
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.values,
                a,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.buffer),
                Default::default(),
            )
            .map_err(|e| {
                FactorError(format!(
                    "Cholesky factorization failed ({e:?}): the tangent is not positive definite"
                ))
            })?;
        // L_SP: the separator columns [len, nm) of the supernodes that hold them.
        let len = self.len;
        let l_sp = &mut self.l_sp;
        {
            let f = supernodal(&self.symbolic, &self.values);
            let ns = f.symbolic().n_supernodes();
            for s in (0..ns).rev() {
                let sn = f.supernode(s);
                let (begin, val) = (sn.start(), sn.val());
                let ncols = val.ncols();
                if begin + ncols <= len {
                    break;
                }
                for c in begin.max(len)..begin + ncols {
                    let jc = c - begin;
                    for i in jc..ncols {
                        l_sp[(begin + i - len, c - len)] = val[(i, jc)];
                    }
                    for (k, &r) in sn.pattern().iter().enumerate() {
                        l_sp[(r - len, c - len)] = val[(ncols + k, jc)];
                    }
                }
            }
        }
        let l_sp = self.l_sp.as_ref();
        matmul(
            self.sigma.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            l_sp,
            BlockStructure::TriangularLower,
            l_sp.transpose(),
            BlockStructure::TriangularUpper,
            1.0,
            Par::Seq,
        );
        Ok(())
    }

    /// Forward substitution of M_P's factor on [f_P; 0]: y_P stays in `work`; returns
    /// L_SP z, the separator's part z scaled back, which equals −W_Pᵀ y_P.
    fn forward(&mut self, f_p: &[f64], t: &mut Mat<f64>) {
        let len = self.len;
        self.work[..len].copy_from_slice(f_p);
        self.work[len..].iter_mut().for_each(|v| *v = 0.0);
        let nm = self.work.len();
        supernodal(&self.symbolic, &self.values).l_solve_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.work, nm, 1),
            Par::Seq,
            MemStack::new(&mut self.buffer),
        );
        let z = faer::MatRef::from_column_major_slice(&self.work[len..], nm - len, 1);
        matmul(
            t.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            self.l_sp.as_ref(),
            BlockStructure::TriangularLower,
            z,
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
    }

    /// Backward substitution of M_P's factor on [y_P; L_SPᵀ x_S], which gives [x_P; x_S];
    /// x_P is written to `x_p`.
    fn backward(&mut self, x_s: &Mat<f64>, x_p: &mut [f64]) {
        let len = self.len;
        let nm = self.work.len();
        {
            let v = MatMut::from_column_major_slice_mut(&mut self.work[len..], nm - len, 1);
            matmul(
                v,
                BlockStructure::Rectangular,
                Accum::Replace,
                self.l_sp.transpose(),
                BlockStructure::TriangularUpper,
                x_s.as_ref(),
                BlockStructure::Rectangular,
                1.0,
                Par::Seq,
            );
        }
        supernodal(&self.symbolic, &self.values).l_transpose_solve_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.work, nm, 1),
            Par::Seq,
            MemStack::new(&mut self.buffer),
        );
        x_p.copy_from_slice(&self.work[..len]);
    }
}

impl SplitCholesky {
    /// Symbolic analysis of the lower triangle (`col_ptr`, `row_idx`, rows sorted) of a
    /// matrix in the elimination order [A | B | S] with `n_a` and `n_b` unknowns in A and B.
    /// Fails if an entry couples A and B.
    pub(super) fn new(
        col_ptr: &[usize],
        row_idx: &[usize],
        n_a: usize,
        n_b: usize,
    ) -> Result<Self, FactorError> {
        let n = col_ptr.len() - 1;
        let s0 = n_a + n_b;
        assert!(s0 <= n && n_a > 0 && n_b > 0, "two non-empty parts");
        let m = n - s0;
        let (a, b) = rayon::join(
            || Part::new(col_ptr, row_idx, 0, n_a, s0),
            || Part::new(col_ptr, row_idx, n_a, n_b, s0),
        );
        let parts = [a?, b?];
        let (sa, sb) = (
            FactorStats::of(&parts[0].symbolic),
            FactorStats::of(&parts[1].symbolic),
        );
        let mf = m as f64;
        let stats = FactorStats {
            // The separator block once (it is in both parts' factors).
            nnz: sa.nnz + sb.nnz - m * (m + 1) / 2,
            // Both parts, the two products Σ_P (m³/3 multiply-adds each) and S's factor.
            flops: sa.flops + sb.flops + 2.0 * mf.powi(3) / 3.0 + mf.powi(3) / 6.0,
            supernodal: true,
        };
        let dense_req = faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
            m,
            Par::Seq,
            Default::default(),
        );
        Ok(SplitCholesky {
            parts,
            s0,
            m,
            l_s: Mat::zeros(m, m),
            dense_buffer: MemBuffer::new(dense_req),
            stats,
        })
    }

    /// Numeric factorization with the values of the analysed lower triangle (in K's entry
    /// order; `col_ptr`, `row_idx` as analysed).
    pub(super) fn factorize(
        &mut self,
        col_ptr: &[usize],
        row_idx: &[usize],
        values: &[f64],
    ) -> Result<(), FactorError> {
        let [pa, pb] = &mut self.parts;
        let (ra, rb) = rayon::join(|| pa.factorize(values), || pb.factorize(values));
        ra?;
        rb?;
        // S = Σ_A + Σ_B − K_SS (lower triangle).
        let (s0, m) = (self.s0, self.m);
        let (sa, sb) = (&self.parts[0].sigma, &self.parts[1].sigma);
        for j in 0..m {
            for i in j..m {
                self.l_s[(i, j)] = sa[(i, j)] + sb[(i, j)];
            }
            for p in col_ptr[s0 + j]..col_ptr[s0 + j + 1] {
                self.l_s[(row_idx[p] - s0, j)] -= values[p];
            }
        }
        faer::linalg::cholesky::llt::factor::cholesky_in_place(
            self.l_s.as_mut(),
            Default::default(),
            Par::Seq,
            MemStack::new(&mut self.dense_buffer),
            Default::default(),
        )
        .map_err(|e| {
            FactorError(format!(
                "Cholesky factorization of the separator's Schur complement failed ({e:?}): the tangent is not positive definite"
            ))
        })?;
        Ok(())
    }

    /// Solves K x = rhs in place (rhs in the elimination order):
    /// forward in each part on [f_P; 0] (y_P, and t_P = L_SP z_P = −W_Pᵀ y_P), then
    /// x_S = S⁻¹ (f_S + t_A + t_B), then backward in each part on [y_P; L_SPᵀ x_S].
    pub(super) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let (s0, m) = (self.s0, self.m);
        let [pa, pb] = &mut self.parts;
        let (ra, rest) = rhs.split_at_mut(pa.len);
        let (rb, rs) = rest.split_at_mut(pb.len);
        debug_assert_eq!((pa.first, pb.first, rs.len()), (0, pa.len, m));
        debug_assert_eq!(s0, pa.len + pb.len);
        let mut ta = Mat::zeros(m, 1);
        let mut tb = Mat::zeros(m, 1);
        rayon::join(|| pa.forward(ra, &mut ta), || pb.forward(rb, &mut tb));
        let mut x_s = Mat::from_fn(m, 1, |i, _| rs[i] + ta[(i, 0)] + tb[(i, 0)]);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            self.l_s.as_ref(),
            x_s.as_mut(),
            Par::Seq,
        );
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            self.l_s.transpose(),
            x_s.as_mut(),
            Par::Seq,
        );
        rayon::join(|| pa.backward(&x_s, ra), || pb.backward(&x_s, rb));
        for (i, v) in rs.iter_mut().enumerate() {
            *v = x_s[(i, 0)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::linear::{LinearSolver, csc_matvec};

    /// A grid of nx × ny nodes with two unknowns each: K = graph Laplacian ⊗ C + 0.1 I with
    /// C = [[2, 0.5], [0.5, 1]] (symmetric positive definite), as (row, col, value) triplets.
    fn grid(nx: usize, ny: usize) -> Vec<(usize, usize, f64)> {
        let node = |i: usize, j: usize| i + nx * j;
        let c = [[2.0, 0.5], [0.5, 1.0]];
        let mut t = Vec::new();
        let mut edge = |p: usize, q: usize| {
            for a in 0..2 {
                for b in 0..2 {
                    let k = c[a][b];
                    t.push((2 * p + a, 2 * p + b, k));
                    t.push((2 * q + a, 2 * q + b, k));
                    t.push((2 * p + a, 2 * q + b, -k));
                    t.push((2 * q + a, 2 * p + b, -k));
                }
            }
        };
        for j in 0..ny {
            for i in 0..nx {
                if i + 1 < nx {
                    edge(node(i, j), node(i + 1, j));
                }
                if j + 1 < ny {
                    edge(node(i, j), node(i, j + 1));
                }
            }
        }
        t.extend((0..2 * nx * ny).map(|d| (d, d, 0.1)));
        t
    }

    /// The lower triangle of the triplets in the order `pos` (unknown → position): CSC with
    /// sorted rows, duplicates summed.
    fn lower(
        n: usize,
        t: &[(usize, usize, f64)],
        pos: &[usize],
    ) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut cols: Vec<std::collections::BTreeMap<usize, f64>> = vec![Default::default(); n];
        for &(i, j, v) in t {
            let (r, c) = (pos[i], pos[j]);
            if r >= c {
                *cols[c].entry(r).or_insert(0.0) += v;
            }
        }
        let (mut ptr, mut idx, mut val) = (vec![0], Vec::new(), Vec::new());
        for col in &cols {
            for (&r, &v) in col {
                idx.push(r);
                val.push(v);
            }
            ptr.push(idx.len());
        }
        (ptr, idx, val)
    }

    /// Grid positions [A | B | S]: A the nodes left of column `mid`, B those right of it, S the
    /// column itself (each part in its natural order).
    fn split_order(nx: usize, ny: usize, mid: usize) -> (Vec<usize>, usize, usize) {
        let mut order: Vec<usize> = Vec::new();
        for side in 0..3 {
            for j in 0..ny {
                for i in 0..nx {
                    let s = if i < mid {
                        0
                    } else if i > mid {
                        1
                    } else {
                        2
                    };
                    if s == side {
                        order.extend([2 * (i + nx * j), 2 * (i + nx * j) + 1]);
                    }
                }
            }
        }
        let n_a = 2 * mid * ny;
        let n_b = 2 * (nx - mid - 1) * ny;
        let mut pos = vec![0; order.len()];
        for (k, &u) in order.iter().enumerate() {
            pos[u] = k;
        }
        (pos, n_a, n_b)
    }

    /// The grid system of [`grid`] in the split order of [`split_order`]: (n, pos, n_a, n_b)
    /// and the lower triangle (col_ptr, row_idx, values).
    #[allow(clippy::type_complexity)]
    fn system(
        nx: usize,
        ny: usize,
        mid: usize,
    ) -> (
        usize,
        Vec<usize>,
        usize,
        usize,
        Vec<usize>,
        Vec<usize>,
        Vec<f64>,
    ) {
        let n = 2 * nx * ny;
        let (pos, n_a, n_b) = split_order(nx, ny, mid);
        let (ptr, idx, val) = lower(n, &grid(nx, ny), &pos);
        (n, pos, n_a, n_b, ptr, idx, val)
    }

    fn solve(
        ptr: &[usize],
        idx: &[usize],
        val: &[f64],
        pos: &[usize],
        split: Option<(usize, usize)>,
        b: &[f64],
    ) -> Vec<f64> {
        let mut s = LinearSolver::cholesky_ordered(ptr, idx, pos.to_vec(), 0.0, split).unwrap();
        s.factorize(ptr, idx, val).unwrap();
        let mut x = b.to_vec();
        s.solve_in_place(&mut x);
        x
    }

    /// The two-part factorization solves the system as the single factorization does (to
    /// rounding), through a refactorization with new values, and bitwise alike on one and
    /// two threads.
    #[test]
    fn split_cholesky_solves_like_the_single_factorization_on_any_thread_count() {
        let (n, pos, n_a, n_b, ptr, idx, val) = system(23, 17, 9);
        // The right-hand side in the caller's numbering.
        let b: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).sin() + 0.1).collect();
        let single = solve(&ptr, &idx, &val, &pos, None, &b);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| solve(&ptr, &idx, &val, &pos, Some((n_a, n_b)), &b))
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two, "bitwise on 1 and 2 threads");
        let scale = single.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = one
            .iter()
            .zip(&single)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff < 1e-12 * scale,
            "split vs single: {diff:e} of {scale:e}"
        );
        // The residual in matrix order (K x = b with x, b permuted), for the split solution
        // after a refactorization with doubled values: x/2.
        let mut s =
            LinearSolver::cholesky_ordered(&ptr, &idx, pos.clone(), 0.0, Some((n_a, n_b))).unwrap();
        let val2: Vec<f64> = val.iter().map(|v| 2.0 * v).collect();
        s.factorize(&ptr, &idx, &val).unwrap();
        s.factorize(&ptr, &idx, &val2).unwrap();
        let mut x = b.clone();
        s.solve_in_place(&mut x);
        // K_lower in matrix order → full symmetric product.
        let mut xp = vec![0.0; n];
        let mut bp = vec![0.0; n];
        for i in 0..n {
            xp[pos[i]] = x[i];
            bp[pos[i]] = b[i];
        }
        let mut y = vec![0.0; n];
        csc_matvec(&ptr, &idx, &val2, &xp, &mut y);
        for c in 0..n {
            for p in ptr[c]..ptr[c + 1] {
                if idx[p] != c {
                    y[c] += val2[p] * xp[idx[p]];
                }
            }
        }
        let r = y
            .iter()
            .zip(&bp)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(r < 1e-11, "residual {r:e}");
        assert_eq!(s.factorizations, 2);
        let st = s.stats.unwrap();
        assert!(st.nnz > 0 && st.flops > 0.0);
    }

    /// A separator that does not separate (the parts coupled) is refused at the analysis;
    /// an indefinite matrix at the factorization.
    #[test]
    fn split_cholesky_refuses_a_coupled_split_and_an_indefinite_matrix() {
        let (n, pos, n_a, n_b, ptr, idx, val) = system(11, 7, 5);
        // Half the separator counted to B: B's first unknowns are no longer separated from A.
        let m = n - n_a - n_b;
        let e =
            LinearSolver::cholesky_ordered(&ptr, &idx, pos.clone(), 0.0, Some((n_a, n_b + m / 2)))
                .err()
                .expect("a coupled split is refused");
        assert!(e.0.contains("does not separate"), "{}", e.0);
        let mut s = LinearSolver::cholesky_ordered(&ptr, &idx, pos, 0.0, Some((n_a, n_b))).unwrap();
        let neg: Vec<f64> = val.iter().map(|v| -v).collect();
        let e = s.factorize(&ptr, &idx, &neg).unwrap_err();
        assert!(e.0.contains("not positive definite"), "{}", e.0);
    }

    /// Two disconnected grids: an empty separator (m = 0) solves as two independent systems.
    #[test]
    fn split_cholesky_with_an_empty_separator_solves_both_parts() {
        let (nx, ny) = (6, 5);
        let half = 2 * nx * ny;
        let mut t = grid(nx, ny);
        let second: Vec<_> = t
            .iter()
            .map(|&(i, j, v)| (i + half, j + half, 2.0 * v))
            .collect();
        t.extend(second);
        let n = 2 * half;
        let pos: Vec<usize> = (0..n).collect();
        let (ptr, idx, val) = lower(n, &t, &pos);
        let b: Vec<f64> = (0..n).map(|i| (0.7 * i as f64).cos()).collect();
        let single = solve(&ptr, &idx, &val, &pos, None, &b);
        let split = solve(&ptr, &idx, &val, &pos, Some((half, half)), &b);
        let diff = single
            .iter()
            .zip(&split)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff < 1e-12, "{diff:e}");
    }
}
