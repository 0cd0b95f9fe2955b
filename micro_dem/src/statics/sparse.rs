//! Sparse LDLᵀ of the free-free stiffness of a bonded assembly (faer's simplicial Cholesky),
//! and the sparse LU that takes it once contacts or interfaces act ([`LuPattern`]).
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
//!
//! Once a contact or an interface acts, `K_ff` is not symmetric and its pattern reaches the
//! contact candidates. [`LuPattern`] holds the pattern of every pair that can interact (bonds,
//! candidates, interfaces: one pattern for every state), ordered by minimum degree on that
//! graph, and faer's symbolic LU of it; [`SparseLu`] refactorizes numerically with partial
//! pivoting (faer's supernodal kernel where the factor's flops per entry exceed 20, the
//! simplicial one below). faer reports only structural singularity, so every
//! factorization is checked by solving `K x = K 1`: factors that miss `x = 1` by more than
//! 1e-8 (a vanishing pivot, a mechanism) are refused and the caller takes the dense LU, which
//! measures its pivots and regularizes. Models below [`SPARSE_LU_MIN_DOFS`] free DOFs keep the
//! dense LU, which is faster there.

use super::model::{ElementKind, StaticModel};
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
    /// The pattern of the sparse LU that takes a tangent with contacts or interfaces, for
    /// models of at least [`SPARSE_LU_MIN_DOFS`] free DOFs in which they can act.
    lu: Option<LuPattern>,
}

/// Free DOFs from which a tangent with contacts or interfaces is factorized by the sparse LU
/// instead of the dense one. Measured (`cargo bench -p coupling --bench rve_contacts`, one
/// damaged-RVE response with 10–24 contacts): at 252 free DOFs (RVE_13) the sparse LU takes
/// 1.35× the dense one's time, at 372 (RVE_15) 0.40×, where the dense matrix (1.1 MB) no
/// longer fits the core's cache; the dense LU's n³ grows on from there.
pub const SPARSE_LU_MIN_DOFS: usize = 320;

impl SparsePattern {
    /// The analysis for `model` with `pres` prescribed; `None` if there is no free DOF.
    pub fn new(model: &StaticModel, pres: &Prescribed) -> Option<Self> {
        let nf = pres.free().len();
        if nf == 0 {
            return None;
        }
        let bonds = model.bonds().iter().map(|b| (b.i, b.j));
        let ord = block_ordering(model.len(), pres, bonds)?;
        // Upper-triangle pattern in the new ordering: column j holds the rows i ≤ j coupled
        // to it (same particle or bonded particles).
        let (col_ptr, row_idx) = ord.pattern(true);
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
        let bond_pos = model
            .bonds()
            .iter()
            .map(|b| ord.positions(b.dofs(), pres, &col_ptr, &row_idx, true))
            .collect();
        let req = simplicial::factorize_simplicial_numeric_ldlt_scratch::<usize, f64>(nf);
        Some(SparsePattern {
            n: nf,
            perm: ord.perm,
            col_ptr,
            row_idx,
            symbolic,
            bond_pos,
            req,
            lu: (nf >= SPARSE_LU_MIN_DOFS
                && (model.params().contact_stiffness.is_some() || !model.interfaces().is_empty()))
            .then(|| LuPattern::new(model, pres))
            .flatten(),
        })
    }

    /// The sparse LU pattern, if the model has one.
    pub fn lu(&self) -> Option<&LuPattern> {
        self.lu.as_ref()
    }

    /// The same analysis without the sparse LU: a tangent with contacts then goes to the
    /// dense LU whatever the size (the reference of comparisons and benchmarks).
    pub fn without_lu(mut self) -> Self {
        self.lu = None;
        self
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

/// The full pattern of `K_ff` when contacts or interfaces act, for a sparse LU: every pair
/// that can interact (bonds, contact candidates, interfaces) couples its particles' DOFs, so
/// one pattern serves every state of the model. The free DOFs are ordered by approximate
/// minimum degree on the graph of those pairs (each particle's DOFs together), and every
/// element's 6 × 6 block has its positions recorded, as for [`SparsePattern`].
#[derive(Debug, Clone)]
pub struct LuPattern {
    n: usize,
    /// Position of free DOF `i` in the factorized ordering.
    perm: Vec<usize>,
    /// `P K_ff Pᵀ`, compressed columns, rows ascending (both triangles).
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Per bond, contact candidate and interface, the value position of each entry `(a, c)`
    /// of its 6 × 6 block (row-major), [`NONE`] at a prescribed DOF.
    bond_pos: Vec<[u32; 36]>,
    pair_pos: Vec<[u32; 36]>,
    interface_pos: Vec<[u32; 36]>,
    /// faer's symbolic LU of the pattern (column ordering, supernodes) and the scratch its
    /// factorization and a 16-column solve need.
    symbolic: faer::sparse::linalg::lu::SymbolicLu<usize>,
    req: StackReq,
}

/// The free particles of a model and a fill-reducing order of its free DOFs
/// ([`block_ordering`]).
struct BlockOrdering {
    /// Position of free DOF `i` (in the order of [`Prescribed::free`]).
    perm: Vec<usize>,
    /// Per free particle, its free DOFs.
    blocks: Vec<Vec<usize>>,
    /// Per free particle, the free particles it is paired with (itself included), sorted.
    adj: Vec<Vec<usize>>,
}

impl BlockOrdering {
    /// The pattern of the matrix in the new ordering (compressed columns, rows ascending):
    /// every pair of free DOFs of paired (or the same) particles, the upper triangle only
    /// with `upper`.
    fn pattern(&self, upper: bool) -> (Vec<usize>, Vec<usize>) {
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); self.perm.len()];
        for (b, a) in self.adj.iter().enumerate() {
            for &i in &self.blocks[b] {
                for &nbk in a {
                    for &k in &self.blocks[nbk] {
                        let (r, c) = (self.perm[k], self.perm[i]);
                        if !upper || r <= c {
                            cols[c].push(r);
                        }
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(cols.len() + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len());
        }
        (col_ptr, row_idx)
    }

    /// The value position in [`Self::pattern`]'s (`col_ptr`, `row_idx`) of each entry
    /// `(a, c)` of the 6 × 6 block of `dofs` (row-major), [`NONE`] at a prescribed DOF (and
    /// below the diagonal with `upper`).
    fn positions(
        &self,
        dofs: [usize; 6],
        pres: &Prescribed,
        col_ptr: &[usize],
        row_idx: &[usize],
        upper: bool,
    ) -> [u32; 36] {
        let mut out = [NONE; 36];
        for a in 0..6 {
            if pres.is_fixed(dofs[a]) {
                continue;
            }
            let ra = self.perm[pres.index(dofs[a])];
            for c in 0..6 {
                if pres.is_fixed(dofs[c]) {
                    continue;
                }
                let rc = self.perm[pres.index(dofs[c])];
                if upper && ra > rc {
                    continue;
                }
                let rows = &row_idx[col_ptr[rc]..col_ptr[rc + 1]];
                let k = rows.binary_search(&ra).expect("in the pattern");
                out[a * 6 + c] = (col_ptr[rc] + k) as u32;
            }
        }
        out
    }
}

/// The free particles of `pres` (blocks of their free DOFs, in the order of
/// [`Prescribed::free`]), the graph of `pairs` between them, and an approximate minimum
/// degree position of every free DOF (each particle's DOFs kept together).
fn block_ordering(
    n_particles: usize,
    pres: &Prescribed,
    pairs: impl Iterator<Item = (usize, usize)>,
) -> Option<BlockOrdering> {
    let nf = pres.free().len();
    let mut block_of = vec![usize::MAX; n_particles];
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
    for (i, j) in pairs {
        let (bi, bj) = (block_of[i], block_of[j]);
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
    Some(BlockOrdering { perm, blocks, adj })
}

impl LuPattern {
    /// The pattern for `model` with `pres` prescribed; `None` without a free DOF.
    pub fn new(model: &StaticModel, pres: &Prescribed) -> Option<Self> {
        Self::mapped(model, pres, |p| p)
    }

    /// The pattern of `model` with every particle `p` standing in for `share(p)`: a pair
    /// `(i, j)` couples the DOFs of `share(i)` and `share(j)`, so an element block adds
    /// `Tᵀ K_e T` for the map `T` that copies a particle's DOFs from the one it shares
    /// ([`super::tied`]). `pres` prescribes (excludes) the DOFs of the particles that stand in
    /// for another. `None` without a free DOF.
    pub(crate) fn mapped(
        model: &StaticModel,
        pres: &Prescribed,
        share: impl Fn(usize) -> usize,
    ) -> Option<Self> {
        let nf = pres.free().len();
        if nf == 0 {
            return None;
        }
        let pairs = model
            .bonds()
            .iter()
            .map(|b| (b.i, b.j))
            .chain(model.contact_candidates().iter().map(|p| (p.i, p.j)))
            .chain(model.interfaces().iter().map(|f| (f.i, f.j)))
            .map(|(i, j)| (share(i), share(j)));
        let ord = block_ordering(model.len(), pres, pairs)?;
        let (col_ptr, row_idx) = ord.pattern(false);
        let block = |i: usize, j: usize| {
            let (i, j) = (share(i), share(j));
            let dofs = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2];
            ord.positions(dofs, pres, &col_ptr, &row_idx, false)
        };
        let bond_pos = model.bonds().iter().map(|b| block(b.i, b.j)).collect();
        let pair_pos = model
            .contact_candidates()
            .iter()
            .map(|p| block(p.i, p.j))
            .collect();
        let interface_pos = model.interfaces().iter().map(|f| block(f.i, f.j)).collect();
        let sym = SymbolicSparseColMatRef::new_checked(nf, nf, &col_ptr, None, &row_idx);
        let params = faer::sparse::linalg::lu::LuSymbolicParams {
            supernodal_flop_ratio_threshold: faer::sparse::linalg::SupernodalThreshold(0.5),
            ..Default::default()
        };
        let symbolic = faer::sparse::linalg::lu::factorize_symbolic_lu(sym, params).ok()?;
        let req = symbolic
            .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(16, Par::Seq));
        Some(LuPattern {
            symbolic,
            req,
            n: nf,
            perm: ord.perm,
            col_ptr,
            row_idx,
            bond_pos,
            pair_pos,
            interface_pos,
        })
    }

    /// Number of free DOFs.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Position of free DOF `i` in the factorized ordering.
    #[inline]
    pub fn position(&self, i: usize) -> usize {
        self.perm[i]
    }
}

/// Numeric storage of one [`LuPattern`]: the matrix values and faer's LU with partial
/// pivoting.
pub struct SparseLu {
    pub(crate) a: Vec<f64>,
    numeric: faer::sparse::linalg::lu::NumericLu<usize, f64>,
    buf: MemBuffer,
    /// The check solve's vector.
    check: Vec<f64>,
}

impl SparseLu {
    pub fn new(p: &LuPattern) -> Self {
        SparseLu {
            a: vec![0.0; p.row_idx.len()],
            numeric: faer::sparse::linalg::lu::NumericLu::new(),
            buf: MemBuffer::new(p.req),
            check: Vec::new(),
        }
    }

    #[inline]
    fn add(&mut self, pos: &[u32; 36], ke: &Matrix6<f64>) {
        for a in 0..6 {
            for c in 0..6 {
                let at = pos[a * 6 + c];
                if at != NONE {
                    self.a[at as usize] += ke[(a, c)];
                }
            }
        }
    }

    /// Adds the tangent block of element `kind`.
    pub(crate) fn add_element(&mut self, p: &LuPattern, kind: ElementKind, ke: &Matrix6<f64>) {
        match kind {
            ElementKind::Beam(k) => self.add(&p.bond_pos[k], ke),
            ElementKind::Contact(k) => self.add(&p.pair_pos[k], ke),
            ElementKind::Interface(k) => self.add(&p.interface_pos[k], ke),
        }
    }

    /// Factorizes the assembled matrix. Returns 1 if the factors solve `K x = K 1` to 1e-8
    /// relative, 0 otherwise (a singular or nearly singular matrix: faer's LU reports only
    /// structural singularity, a vanishing pivot shows as a failed check), so the caller
    /// takes the dense path, which measures its pivots and regularizes.
    pub(crate) fn factor(&mut self, p: &LuPattern) -> f64 {
        let sym = SymbolicSparseColMatRef::new_checked(p.n, p.n, &p.col_ptr, None, &p.row_idx);
        let a = SparseColMatRef::new(sym, &self.a);
        let ok = p.symbolic.factorize_numeric_lu::<f64>(
            &mut self.numeric,
            a,
            Par::Seq,
            MemStack::new(&mut self.buf),
            Default::default(),
        );
        if ok.is_err() {
            return 0.0;
        }
        self.check.clear();
        self.check.resize(p.n, 0.0);
        for j in 0..p.n {
            for k in p.col_ptr[j]..p.col_ptr[j + 1] {
                self.check[p.row_idx[k]] += self.a[k];
            }
        }
        let mut x = std::mem::take(&mut self.check);
        self.solve(p, MatMut::from_column_major_slice_mut(&mut x, p.n, 1));
        // A NaN fails the comparison, hence the check.
        let ok = x.iter().all(|v| (v - 1.0).abs() <= 1e-8);
        self.check = x;
        if ok { 1.0 } else { 0.0 }
    }

    pub(crate) fn solve(&mut self, p: &LuPattern, x: MatMut<'_, f64>) {
        faer::sparse::linalg::lu::LuRef::new_unchecked(&p.symbolic, &self.numeric)
            .solve_in_place_with_conj(Conj::No, x, Par::Seq, MemStack::new(&mut self.buf));
    }
}
