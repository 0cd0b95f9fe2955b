//! Newton's method for the equilibrium of the free DOFs, the breaking loop, and the
//! condensation of the stiffness onto the prescribed DOFs.
//!
//! # Newton
//! `K_ff Δq_f = −r_f` with the tangent of [`StaticModel::assemble`], followed by a
//! backtracking line search on the scaled residual 2-norm (moments divided by the mean
//! particle diameter, so forces and moments weigh alike). The tangent is factorized by
//! * the sparse LDLᵀ of [`super::sparse`] when only beams act (symmetric, the bond graph's
//!   pattern, symbolic analysis done once per model in a [`SparsePattern`] that the
//!   [`Workspace`] shares), and
//! * the sparse LU of [`super::sparse::LuPattern`] when contacts or interfaces act (their
//!   tangent is not symmetric) in a model of at least [`super::sparse::SPARSE_LU_MIN_DOFS`]
//!   free DOFs, and
//! * the sparse LU of [`super::tied`] for linear constraints that are mostly ties (a periodic
//!   cell's images following their members), with the ties eliminated, and
//! * a dense partial-pivoting LU otherwise: contacts in action in a smaller model, other
//!   linear constraints (a saddle-point system), or a singular stiffness (below).
//!
//! Both run sequentially, so the result does not depend on the thread count.
//!
//! With small-displacement beams and no contact the tangent depends only on the set of broken
//! bonds. The workspace remembers for which set its factorization was made; a later solve (a
//! Newton iteration, a condensation, the next evaluation of the same RVE) with the same set
//! reuses it instead of refactorizing. The reused factors are bitwise those a refactorization
//! would give (same matrix, same element order, same algorithm), so results do not depend on
//! what a pooled workspace did before. Such a linear RVE converges in one Newton step: the
//! line search's trial state already shows a residual below the tolerance, and the solve
//! returns there without another assembly.
//! Converged when `max |r_f| ≤ tol · F̄` (scaled the same way), `F̄` the mean force of the
//! active elements, or when `max |r_f|` is below the round-off floor of the element forces
//! ([`super::model::AssemblyStats::round_off`]): under a rigid motion `F̄` itself is round-off
//! and the relative criterion alone can never be met.
//!
//! A singular `K_ff` (a particle that lost every bond and touches nothing; a mechanism) shows
//! as a vanishing pivot; the step is then taken with `K_ff + μ I`, `μ` = [`REGULARIZATION`] of
//! the largest diagonal entry. The equations solved are unchanged (the residual is the true
//! one), only the step is damped; the free modes carry no force and stay where they are. Every
//! step is also held within a trust region ([`MAX_STEP`]): a mechanism pushed by an unbalanced
//! contact force moves step by step until a contact stops it.
//!
//! # Breaking one event at a time
//! [`break_one_at_a_time`] equilibrates, evaluates the breaking measure (4.3) of every intact
//! bond, removes the single most critical one with `p > 1` and `ε ≥ 0` (the lowest index on a
//! tie), and re-equilibrates, until no bond is critical. The seed removes every critical beam
//! after a time step; in a quasi-static solve that would break bonds that the redistribution
//! after the first event unloads.
//!
//! # Linear constraints
//! Besides prescribed (eliminated) DOFs, the free DOFs may be tied by linear constraints
//! `C q = b` (e.g. the minimal kinematic boundary conditions of an RVE, where only boundary
//! averages are prescribed). They enter by Lagrange multipliers: with `λ` the loads the
//! constraints exert (`r = Cᵀλ` in equilibrium), Newton solves the saddle-point system
//! `[K_ff  −C_fᵀ; C_f  0] [Δq_f; λ] = [−r_f; b − C q]` by the same dense LU (by the reduced
//! sparse LU of [`super::tied`] when the rows are mostly ties), and the unbalanced force is
//! `r_f − C_fᵀ λ` with the least-squares `λ` of the current state.
//!
//! # Condensation
//! With the prescribed DOFs `q_p = A_p g` and the constraint right-hand side `b = B g` driven
//! by a few generalized coordinates `g`, the equilibrium moves by `Y = ∂q/∂g`: `Y_p = A_p`,
//! and `Y_f` solves `K_ff Y_f = −K_fp A_p` (plus the multiplier rows `C_f Y_f = B − C_p A_p`
//! with constraints) — one factorization, `m` right-hand sides ([`condense`]). For the
//! "stress DOFs" `s` (an RVE's boundary particles) with their map `A_s`, the stiffness seen by
//! `g` is `Aᵀ_s ∂r_s/∂g = A_sᵀ (K Y)_s` — for purely prescribed boundaries exactly
//! `A (K_bb − K_bf K_ff⁻¹ K_fb) A`. It is returned split into the cohesive and the contact
//! elements' part, which a volume adjustment of the contact stress (8.37) needs.

use super::model::Breaking;
use super::model::{AssemblyStats, ElementKind, Sink, StaticModel};
use super::sparse::{LuPattern, SparseLdlt, SparseLu, SparsePattern};
use super::tied::{TiedLu, TiedPattern};
use crate::bond::interface::IpState;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{Mat, MatMut, MatRef, Par};
use nalgebra::Matrix6;
use std::sync::Arc;

/// Relative diagonal shift of a singular tangent (module docs).
pub const REGULARIZATION: f64 = 1e-10;
/// A pivot below this fraction of the largest one marks the tangent singular.
pub const SINGULAR_PIVOT: f64 = 1e-12;
/// Trust region of one Newton step: translations at most this fraction of the mean particle
/// diameter, rotations at most this many radians (a mechanism — a particle held by
/// frictionless contacts only — otherwise takes an unbounded step).
pub const MAX_STEP: f64 = 0.1;

/// Which DOFs are prescribed.
#[derive(Debug, Clone, PartialEq)]
pub struct Prescribed {
    fixed: Vec<bool>,
    /// Position of each DOF in `free` or in `fixed_dofs`.
    index: Vec<usize>,
    free: Vec<usize>,
    fixed_dofs: Vec<usize>,
}

impl Prescribed {
    /// From a per-DOF mask (`true` = prescribed).
    pub fn from_mask(mask: Vec<bool>) -> Self {
        let mut index = vec![0; mask.len()];
        let mut free = Vec::new();
        let mut fixed_dofs = Vec::new();
        for (d, &f) in mask.iter().enumerate() {
            if f {
                index[d] = fixed_dofs.len();
                fixed_dofs.push(d);
            } else {
                index[d] = free.len();
                free.push(d);
            }
        }
        Prescribed {
            fixed: mask,
            index,
            free,
            fixed_dofs,
        }
    }

    /// All three DOFs of `particles` prescribed, in a model of `n` particles.
    pub fn particles(n: usize, particles: &[usize]) -> Self {
        let mut mask = vec![false; 3 * n];
        for &p in particles {
            mask[3 * p..3 * p + 3].fill(true);
        }
        Self::from_mask(mask)
    }

    pub fn is_fixed(&self, d: usize) -> bool {
        self.fixed[d]
    }

    /// Position of DOF `d` in [`Self::free`] or [`Self::fixed`].
    pub fn index(&self, d: usize) -> usize {
        self.index[d]
    }

    /// The free DOFs, ascending.
    pub fn free(&self) -> &[usize] {
        &self.free
    }

    /// The prescribed DOFs, ascending.
    pub fn fixed(&self) -> &[usize] {
        &self.fixed_dofs
    }

    pub fn n_dofs(&self) -> usize {
        self.fixed.len()
    }
}

/// Newton and breaking-loop controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when `max |r_f| ≤ tol · F̄` (module docs).
    pub tol: f64,
    pub max_iterations: usize,
    /// Backtracking line search (halving, at most 8 times).
    pub line_search: bool,
    /// Bond failures one call may process before it reports an avalanche.
    pub max_events: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            tol: 1e-10,
            max_iterations: 30,
            line_search: true,
            max_events: 10_000,
        }
    }
}

/// How an equilibrium solve went.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EquilibriumReport {
    /// Newton iterations (dynamic relaxation: steps).
    pub iterations: usize,
    /// Relative residual `max |r_f| / F̄` at every iterate.
    pub residuals: Vec<f64>,
    /// Whether a singular tangent was regularized.
    pub regularized: bool,
    /// Totals of the final assembly.
    pub stats: AssemblyStats,
}

/// Why a solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticsError {
    #[error(
        "equilibrium not reached in {iterations} iterations (relative residual {residual:.3e})"
    )]
    NotConverged { iterations: usize, residual: f64 },
    #[error(
        "stalled: the residual did not halve in {window} steps (at step {iterations}: relative residual {residual:.3e}, best {best:.3e}; no equilibrium found near the start: a mechanism, or a rearrangement longer than the window)"
    )]
    Stalled {
        iterations: usize,
        residual: f64,
        best: f64,
        window: usize,
    },
    #[error("non-finite {what} at DOF {dof} (particle {})", dof / 3)]
    NonFinite { what: &'static str, dof: usize },
    #[error("avalanche: more than {limit} bond failures in one solve (the increment is too large)")]
    Avalanche { limit: usize },
}

/// One bond failure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BreakEvent {
    /// Index in the broken set (beams first, then interfaces: `bonds().len() + k`).
    pub bond: usize,
    /// Its breaking measure (4.3) when it was removed (an interface: ⟨κ⟩ = 1 of (5.16)).
    pub p: f64,
    /// Beam: axial strain; interface: largest normal opening `u_n` over the centre distance.
    pub eps: f64,
    /// `max(|θ_i|, |θ_j|)` (0 for an interface).
    pub theta: f64,
}

/// A dense LU factorization with reusable storage.
pub(crate) struct DenseLu {
    pub(crate) a: Mat<f64>,
    fwd: Vec<usize>,
    bwd: Vec<usize>,
    buf: MemBuffer,
}

impl DenseLu {
    pub(crate) fn new(n: usize) -> Self {
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 16, Par::Seq));
        DenseLu {
            a: Mat::zeros(n, n),
            fwd: vec![0; n],
            bwd: vec![0; n],
            buf: MemBuffer::new(req),
        }
    }

    fn n(&self) -> usize {
        self.a.nrows()
    }

    /// Factorizes `a` in place; returns the smallest over the largest pivot magnitude of the
    /// first `nk` columns (the stiffness block of a saddle-point matrix).
    pub(crate) fn factor(&mut self, nk: usize) -> f64 {
        let n = self.n();
        if n == 0 || nk == 0 {
            if n > 0 {
                factor::lu_in_place(
                    self.a.as_mut(),
                    &mut self.fwd,
                    &mut self.bwd,
                    Par::Seq,
                    MemStack::new(&mut self.buf),
                    Default::default(),
                );
            }
            return 1.0;
        }
        factor::lu_in_place(
            self.a.as_mut(),
            &mut self.fwd,
            &mut self.bwd,
            Par::Seq,
            MemStack::new(&mut self.buf),
            Default::default(),
        );
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for k in 0..nk.min(n) {
            let p = self.a[(k, k)].abs();
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if hi > 0.0 && lo.is_finite() {
            lo / hi
        } else {
            0.0
        }
    }

    /// Solves with the factorization for every column of `rhs` (at most 16 at a time).
    pub(crate) fn solve(&mut self, mut rhs: MatMut<'_, f64>) {
        let n = self.n();
        if n == 0 {
            return;
        }
        let ncols = rhs.ncols();
        let mut start = 0;
        while start < ncols {
            let end = (start + 16).min(ncols);
            let perm = PermRef::new_checked(&self.fwd, &self.bwd, n);
            solve::solve_in_place(
                self.a.as_ref(),
                self.a.as_ref(),
                perm,
                rhs.as_mut().subcols_mut(start, end - start),
                Par::Seq,
                MemStack::new(&mut self.buf),
            );
            start = end;
        }
    }
}

/// Linear constraints `C q = b` on the DOFs (module docs). `c` is `k × n_dofs`; it must not
/// involve prescribed DOFs.
#[derive(Debug, Clone, Copy)]
pub struct Constraint<'a> {
    pub c: MatRef<'a, f64>,
    pub rhs: &'a [f64],
}

impl Constraint<'_> {
    pub fn rows(&self) -> usize {
        self.c.nrows()
    }
}

/// Which factorization a [`Workspace`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Held {
    Nothing,
    Dense,
    Sparse,
    /// The sparse LU of a tangent with contacts or interfaces ([`super::sparse::LuPattern`]).
    SparseLu,
    /// The sparse LU of a saddle-point system with ties eliminated ([`super::tied`]).
    Tied,
}

/// Reusable buffers of the solvers for one model, one set of prescribed DOFs and `k`
/// constraint rows (module docs: it also keeps the last factorization).
pub struct Workspace {
    pub(crate) r: Vec<f64>,
    pub(crate) q_try: Vec<f64>,
    pub(crate) rhs: Mat<f64>,
    /// The Newton step at the free DOFs (in the order of [`Prescribed::free`]).
    step: Vec<f64>,
    /// Dense LU, allocated on first use.
    lu: Option<DenseLu>,
    pattern: Option<Arc<SparsePattern>>,
    sparse: Option<SparseLdlt>,
    sparse_lu: Option<SparseLu>,
    /// Constraints that are mostly ties (a periodic cell): their reduced sparse LU.
    tied: Option<(Arc<TiedPattern>, TiedLu)>,
    held: Held,
    /// The held factorization is of the state-independent tangent of this broken set.
    held_linear: bool,
    held_broken: Vec<bool>,
    /// Right-hand sides of a condensation.
    rhs_m: Mat<f64>,
    /// The condensation made with the held state-independent factorization (it depends on
    /// the broken set only, like the factorization).
    held_condensed: Option<Condensed>,
    pub(crate) elements: Vec<(ElementKind, [usize; 6], Matrix6<f64>)>,
    /// The element calls of the last sparse-or-dense assembly.
    record: Record,
    /// Dynamic relaxation: masses, velocities, previous residual.
    pub(crate) mass: Vec<f64>,
    pub(crate) vel: Vec<f64>,
    pub(crate) r_old: Vec<f64>,
    /// Least-squares multipliers of the current state.
    pub(crate) lambda: Vec<f64>,
    k: usize,
    nf: usize,
}

impl Workspace {
    /// Buffers for `model` with `pres` prescribed and `constraint_rows` constraints; does the
    /// sparse symbolic analysis itself (see [`Self::with_pattern`] to share one).
    pub fn new(model: &StaticModel, pres: &Prescribed, constraint_rows: usize) -> Self {
        let pattern = if constraint_rows == 0 && !model.bonds().is_empty() {
            SparsePattern::new(model, pres).map(Arc::new)
        } else {
            None
        };
        Self::with_pattern(model, pres, constraint_rows, pattern)
    }

    /// Buffers sharing the symbolic analysis `pattern` (of the same model and prescribed DOFs;
    /// `None`: dense factorizations only).
    pub fn with_pattern(
        model: &StaticModel,
        pres: &Prescribed,
        constraint_rows: usize,
        pattern: Option<Arc<SparsePattern>>,
    ) -> Self {
        let n = model.n_dofs();
        let nf = pres.free().len();
        let k = constraint_rows;
        let pattern = pattern.filter(|p| k == 0 && p.n() == nf);
        Workspace {
            r: vec![0.0; n],
            q_try: vec![0.0; n],
            rhs: Mat::zeros(nf + k, 1),
            step: vec![0.0; nf],
            lu: None,
            sparse: pattern.as_deref().map(SparseLdlt::new),
            sparse_lu: pattern.as_deref().and_then(|p| p.lu()).map(SparseLu::new),
            pattern,
            tied: None,
            held: Held::Nothing,
            held_linear: false,
            held_broken: Vec::new(),
            rhs_m: Mat::zeros(0, 0),
            held_condensed: None,
            elements: Vec::new(),
            record: Record::default(),
            mass: vec![0.0; n],
            vel: vec![0.0; n],
            r_old: vec![0.0; n],
            lambda: vec![0.0; k],
            k,
            nf,
        }
    }

    /// Solves the constrained systems through `tied` (built for this model and constraint
    /// matrix, [`TiedPattern::new`]) instead of the dense saddle-point LU.
    pub fn with_tied(mut self, tied: Option<Arc<TiedPattern>>) -> Self {
        self.tied = tied
            .filter(|t| t.dims() == (self.r.len(), self.k))
            .map(|t| {
                let lu = TiedLu::new(&t);
                (t, lu)
            });
        self
    }

    /// Internal forces of the last evaluation (all DOFs).
    pub fn forces(&self) -> &[f64] {
        &self.r
    }

    /// The constraint multipliers of the last solve (the loads the constraints exert).
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda
    }

    /// Forgets the held factorization (the next solve factorizes afresh).
    pub fn forget_factorization(&mut self) {
        self.held = Held::Nothing;
        self.held_linear = false;
        self.held_condensed = None;
    }

    /// Whether the next solve uses the sparse LDLᵀ when only beams act.
    pub fn is_sparse(&self) -> bool {
        self.pattern.is_some()
    }

    fn dense(&mut self) -> &mut DenseLu {
        let n = self.nf + self.k;
        self.lu.get_or_insert_with(|| DenseLu::new(n))
    }

    /// Whether the held factorization is that of the tangent at a state with `broken` and no
    /// contact in action (small-displacement beams).
    fn holds_linear(&self, model: &StaticModel, broken: &[bool]) -> bool {
        self.held != Held::Nothing
            && self.held_linear
            && model.is_piecewise_linear()
            && self.held_broken.as_slice() == broken
    }

    fn set_held(&mut self, held: Held, linear: bool, broken: &[bool]) {
        self.held_condensed = None;
        self.held = held;
        self.held_linear = linear;
        if linear {
            self.held_broken.clear();
            self.held_broken.extend_from_slice(broken);
        }
    }

    /// Solves with the held factorization for the columns of `x` (free-DOF order; the
    /// multiplier rows after them for a dense saddle-point system).
    fn solve_held(&mut self, x: MatMut<'_, f64>) {
        match self.held {
            Held::Nothing => unreachable!("solve without a factorization"),
            Held::Dense => self.lu.as_mut().expect("factorized").solve(x),
            Held::SparseLu => {
                let p = self
                    .pattern
                    .as_deref()
                    .and_then(|p| p.lu())
                    .expect("sparse LU");
                let sp = self.sparse_lu.as_mut().expect("sparse LU");
                solve_in_ordering(x, &mut self.step, |i| p.position(i), |y| sp.solve(p, y));
            }
            Held::Sparse => {
                let p = self.pattern.as_deref().expect("sparse");
                let sp = self.sparse.as_mut().expect("sparse");
                solve_in_ordering(x, &mut self.step, |i| p.position(i), |y| sp.solve(p, y));
            }
            Held::Tied => {
                let (p, lu) = self.tied.as_mut().expect("tied");
                lu.solve(p, x);
            }
        }
    }
}

/// Solves for every column of `x` (free-DOF order) with `solve`, which works in a factorized
/// ordering (free DOF `i` at `position(i)`): into it and back, column by column through `step`.
fn solve_in_ordering(
    mut x: MatMut<'_, f64>,
    step: &mut [f64],
    position: impl Fn(usize) -> usize,
    mut solve: impl FnMut(MatMut<'_, f64>),
) {
    let nf = step.len();
    for c in 0..x.ncols() {
        for i in 0..nf {
            step[position(i)] = x[(i, c)];
        }
        solve(MatMut::from_column_major_slice_mut(step, nf, 1));
        for i in 0..nf {
            x[(i, c)] = step[position(i)];
        }
    }
}

/// Adds an element's internal forces `re` at its `dofs` into `r`.
#[inline]
fn add_forces(r: &mut [f64], dofs: &[usize; 6], re: &[f64; 6]) {
    for a in 0..6 {
        r[dofs[a]] += re[a];
    }
}

/// The sparse LDLᵀ of the bond graph as a [`BlockTarget`]: it takes the beams' blocks and
/// notes whether a contact or interface tangent came by, which its pattern cannot hold (and
/// which is not symmetric in general): the dense path.
struct BondTarget<'a> {
    p: &'a SparsePattern,
    m: &'a mut SparseLdlt,
    contact: bool,
}

impl BlockTarget for BondTarget<'_> {
    fn add_block(&mut self, kind: ElementKind, _: &[usize; 6], ke: &Matrix6<f64>) {
        match kind {
            ElementKind::Beam(b) => self.m.add_bond(self.p, b, ke),
            ElementKind::Contact(_) | ElementKind::Interface(_) => self.contact = true,
        }
    }
}

/// A sparse matrix that takes element tangent blocks: the bond graph's LDLᵀ, the sparse LU's
/// (pattern, values) and the reduced matrix of ties ([`super::tied`]).
trait BlockTarget {
    fn add_block(&mut self, kind: ElementKind, dofs: &[usize; 6], ke: &Matrix6<f64>);
}

impl BlockTarget for (&LuPattern, &mut SparseLu) {
    fn add_block(&mut self, kind: ElementKind, _: &[usize; 6], ke: &Matrix6<f64>) {
        self.1.add_element(self.0, kind, ke);
    }
}

impl BlockTarget for (&TiedPattern, &mut TiedLu) {
    fn add_block(&mut self, kind: ElementKind, dofs: &[usize; 6], ke: &Matrix6<f64>) {
        self.1.add_element(self.0, kind, dofs, ke);
    }
}

/// Adds internal forces into `r` and every element's tangent block into the sparse matrix `m`.
struct BlockSink<'a, T> {
    r: &'a mut [f64],
    m: T,
}

impl<T: BlockTarget> Sink for BlockSink<'_, T> {
    fn element(
        &mut self,
        kind: ElementKind,
        dofs: &[usize; 6],
        r: &[f64; 6],
        k: Option<&Matrix6<f64>>,
    ) {
        add_forces(self.r, dofs, r);
        if let Some(ke) = k {
            self.m.add_block(kind, dofs, ke);
        }
    }
}

/// Adds internal forces into `r` and, if given, free-free tangent entries into `k`.
struct TangentSink<'a> {
    r: &'a mut [f64],
    k: Option<MatMut<'a, f64>>,
    pres: &'a Prescribed,
}

impl Sink for TangentSink<'_> {
    fn element(
        &mut self,
        _kind: ElementKind,
        dofs: &[usize; 6],
        r: &[f64; 6],
        k: Option<&Matrix6<f64>>,
    ) {
        add_forces(self.r, dofs, r);
        if let (Some(km), Some(ke)) = (self.k.as_mut(), k) {
            for a in 0..6 {
                if self.pres.is_fixed(dofs[a]) {
                    continue;
                }
                let ia = self.pres.index(dofs[a]);
                for c in 0..6 {
                    if self.pres.is_fixed(dofs[c]) {
                        continue;
                    }
                    let ic = self.pres.index(dofs[c]);
                    km[(ia, ic)] += ke[(a, c)];
                }
            }
        }
    }
}

/// Gram matrix `C_f C_fᵀ` of the constraints over the free DOFs, factorized, and the nonzeros
/// of `C` by row and by column: a periodic cell's `C` has two entries in most of its rows
/// (its ties), so every product with `C` goes through them. The sums run over ascending DOFs
/// (rows) as over the dense matrix, skipping only zero terms.
pub(crate) struct Gram {
    lu: Option<nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    /// Per row, `(DOF, value)`; per DOF, `(row, value)`.
    rows: Vec<Vec<(usize, f64)>>,
    cols: Vec<Vec<(usize, f64)>>,
}

impl Gram {
    pub(crate) fn new(cons: Option<&Constraint<'_>>, pres: &Prescribed) -> Self {
        let Some(c) = cons else {
            return Gram {
                lu: None,
                rows: Vec::new(),
                cols: Vec::new(),
            };
        };
        let mut rows = vec![Vec::new(); c.rows()];
        let mut cols = vec![Vec::new(); c.c.ncols()];
        for (d, col) in cols.iter_mut().enumerate() {
            for (i, row) in rows.iter_mut().enumerate() {
                let v = c.c[(i, d)];
                if v != 0.0 {
                    row.push((d, v));
                    col.push((i, v));
                }
            }
        }
        let k = c.rows();
        let mut g = nalgebra::DMatrix::<f64>::zeros(k, k);
        for &d in pres.free() {
            for &(i, vi) in &cols[d] {
                for &(j, vj) in &cols[d] {
                    g[(i, j)] += vi * vj;
                }
            }
        }
        Gram {
            lu: Some(g.lu()),
            rows,
            cols,
        }
    }

    /// The least-squares multipliers `argmin ‖r_f − C_fᵀ λ‖` into `lambda`, and `r − Cᵀλ`
    /// written into `r` at the free DOFs.
    pub(crate) fn project(
        &self,
        cons: Option<&Constraint<'_>>,
        pres: &Prescribed,
        r: &mut [f64],
        lambda: &mut [f64],
    ) {
        let (Some(lu), Some(c)) = (&self.lu, cons) else {
            return;
        };
        let k = c.rows();
        let rhs = nalgebra::DVector::from_fn(k, |i, _| {
            self.rows[i]
                .iter()
                .filter(|(d, _)| !pres.is_fixed(*d))
                .map(|&(d, v)| v * r[d])
                .sum::<f64>()
        });
        let l = lu
            .solve(&rhs)
            .unwrap_or_else(|| nalgebra::DVector::zeros(k));
        lambda.copy_from_slice(l.as_slice());
        for &d in pres.free() {
            let mut s = 0.0;
            for &(i, v) in &self.cols[d] {
                s += v * l[i];
            }
            r[d] -= s;
        }
    }

    /// `(C q)_i` of row `i`.
    fn row_times(&self, i: usize, q: &[f64]) -> f64 {
        self.rows[i].iter().map(|&(d, v)| v * q[d]).sum()
    }

    /// Largest relative constraint violation `max |C q − b| / max(|b|, |C||q|)` (0 without
    /// constraints).
    pub(crate) fn violation(&self, cons: Option<&Constraint<'_>>, q: &[f64]) -> f64 {
        let Some(c) = cons else {
            return 0.0;
        };
        let (mut v, mut scale) = (0.0f64, f64::MIN_POSITIVE);
        for i in 0..c.rows() {
            let (mut s, mut a) = (0.0, 0.0);
            for &(d, cd) in &self.rows[i] {
                s += cd * q[d];
                a += (cd * q[d]).abs();
            }
            v = v.max((s - c.rhs[i]).abs());
            scale = scale.max(c.rhs[i].abs()).max(a);
        }
        v / scale
    }
}

/// Scaled residual measures over the free DOFs: (max norm, 2-norm), moments / `ls`.
pub(crate) fn residual_norms(r: &[f64], pres: &Prescribed, ls: f64) -> (f64, f64) {
    let mut mx = 0.0f64;
    let mut s2 = 0.0;
    for &d in pres.free() {
        let v = if d % 3 == 2 { r[d] / ls } else { r[d] };
        mx = mx.max(v.abs());
        s2 += v * v;
    }
    (mx, s2.sqrt())
}

/// The error for an internal force that is not finite, naming its first free DOF.
pub(crate) fn non_finite_force(r: &[f64], pres: &Prescribed) -> StaticsError {
    let dof = pres
        .free()
        .iter()
        .copied()
        .find(|&d| !r[d].is_finite())
        .unwrap_or(0);
    StaticsError::NonFinite {
        what: "internal force",
        dof,
    }
}

/// `res / F̄` with the conventions of the module docs (0 when nothing is unbalanced beyond
/// round-off, [`AssemblyStats::round_off`]).
pub(crate) fn relative(res: f64, stats: &AssemblyStats) -> f64 {
    let f = stats.mean_force();
    // Below the round-off floor (e.g. a rigid motion, where every force is cancellation
    // noise) the state is in equilibrium to working precision.
    if res <= stats.round_off {
        0.0
    } else if f > 0.0 {
        res / f
    } else {
        f64::INFINITY
    }
}

/// Internal forces `r` at `q` (all DOFs), and the assembly totals.
pub fn internal_forces(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    r: &mut [f64],
) -> AssemblyStats {
    r.fill(0.0);
    model.assemble(
        q,
        broken,
        history,
        false,
        &mut TangentSink { r, k: None, pres },
    )
}

/// The unbalanced force at `q` into `ws.r` (internal forces minus the least-squares
/// constraint loads at the free DOFs; the internal forces themselves into `ws.r_old`): returns
/// the assembly totals and the scaled norms.
#[allow(clippy::too_many_arguments)]
fn unbalanced(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    cons: Option<&Constraint<'_>>,
    gram: &Gram,
    ws: &mut Workspace,
) -> (AssemblyStats, f64, f64) {
    // Through the record when the next assembly would take its elements from one: an
    // accepted trial is the next iterate (whose assembly then reuses the record) and a
    // converged one the state that is condensed ([`condense`]). The forces are bitwise those
    // of [`internal_forces`].
    let st = if recorded(model, broken, cons, ws) {
        let st = ws.record.evaluate(model, q, broken, history);
        ws.record.forces_into(&mut ws.r, pres);
        st
    } else {
        internal_forces(model, q, broken, history, pres, &mut ws.r)
    };
    ws.r_old.copy_from_slice(&ws.r);
    gram.project(cons, pres, &mut ws.r, &mut ws.lambda);
    let (mx, n2) = residual_norms(&ws.r, pres, model.length_scale());
    (st, mx, n2)
}

/// Newton's method on the free DOFs of `q` under the constraints `cons` (module docs); the
/// prescribed entries of `q` are kept. On return `ws.forces()` holds the internal forces at
/// the solution (the reactions at prescribed and constrained DOFs) and `ws.multipliers()` the
/// constraint loads. Allocation-free for a workspace that has factorized once (without
/// constraints).
#[allow(clippy::too_many_arguments)]
pub fn equilibrate(
    model: &StaticModel,
    q: &mut [f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    cons: Option<&Constraint<'_>>,
    opts: &NewtonOptions,
    ws: &mut Workspace,
) -> Result<EquilibriumReport, StaticsError> {
    let ls = model.length_scale();
    let nf = pres.free().len();
    let k = cons.map_or(0, |c| c.rows());
    debug_assert_eq!(k, ws.k);
    let gram = Gram::new(cons, pres);
    let mut rep = EquilibriumReport::default();
    for it in 0..=opts.max_iterations {
        // With a reusable factorization only the forces are needed.
        let reuse = ws.holds_linear(model, broken);
        let with_k = it < opts.max_iterations && !reuse;
        let (stats, mut target) =
            assemble_system(model, q, broken, history, pres, cons, with_k, ws);
        ws.r_old.copy_from_slice(&ws.r);
        gram.project(cons, pres, &mut ws.r, &mut ws.lambda);
        let (mx, n2) = residual_norms(&ws.r, pres, ls);
        if !mx.is_finite() {
            return Err(non_finite_force(&ws.r, pres));
        }
        let rel = relative(mx, &stats);
        rep.residuals.push(rel);
        rep.stats = stats;
        rep.iterations = it;
        if (rel <= opts.tol && gram.violation(cons, q) <= 1e-10) || nf == 0 {
            ws.r.copy_from_slice(&ws.r_old);
            return Ok(rep);
        }
        if it == opts.max_iterations {
            break;
        }
        if !with_k && stats.contacts > 0 {
            // A contact closed: the held beam-only factorization does not apply.
            target = assemble_system(model, q, broken, history, pres, cons, true, ws).1;
            ws.r.copy_from_slice(&ws.r_old);
        }
        if target != Held::Nothing {
            factorize_system(
                model,
                q,
                broken,
                history,
                pres,
                cons,
                target,
                stats.contacts,
                &mut rep.regularized,
                ws,
            );
        }
        for (row, &d) in pres.free().iter().enumerate() {
            ws.rhs[(row, 0)] = -ws.r_old[d];
        }
        if let Some(c) = cons {
            for i in 0..k {
                ws.rhs[(nf + i, 0)] = c.rhs[i] - gram.row_times(i, q);
            }
        }
        let mut rhs = std::mem::replace(&mut ws.rhs, Mat::zeros(0, 0));
        ws.solve_held(rhs.as_mut());
        ws.rhs = rhs;
        if let Some(row) = (0..nf).find(|&row| !ws.rhs[(row, 0)].is_finite()) {
            return Err(StaticsError::NonFinite {
                what: "Newton update",
                dof: pres.free()[row],
            });
        }
        // Trust region, then backtracking on the scaled 2-norm of the unbalanced force.
        let mut big = 0.0f64;
        for (row, &d) in pres.free().iter().enumerate() {
            let lim = if d % 3 == 2 { MAX_STEP } else { MAX_STEP * ls };
            big = big.max(ws.rhs[(row, 0)].abs() / lim);
        }
        let mut alpha = if big > 1.0 { 1.0 / big } else { 1.0 };
        let tries = if opts.line_search { 8 } else { 0 };
        let mut converged = None;
        for t in 0..=tries {
            ws.q_try.copy_from_slice(q);
            for (row, &d) in pres.free().iter().enumerate() {
                ws.q_try[d] += alpha * ws.rhs[(row, 0)];
            }
            if t == tries {
                break;
            }
            let q_try = std::mem::take(&mut ws.q_try);
            let (st, mx_t, n2_t) =
                unbalanced(model, &q_try, broken, history, pres, cons, &gram, ws);
            let rel_t = relative(mx_t, &st);
            if mx_t.is_finite() && rel_t <= opts.tol && gram.violation(cons, &q_try) <= 1e-10 {
                converged = Some((st, rel_t));
            }
            ws.q_try = q_try;
            if n2_t <= (1.0 - 1e-4 * alpha) * n2 || rel_t <= opts.tol {
                break;
            }
            alpha *= 0.5;
        }
        q.copy_from_slice(&ws.q_try);
        if let Some((st, rel_t)) = converged {
            // The trial state is the solution: its forces are at hand (`unbalanced` kept them).
            rep.residuals.push(rel_t);
            rep.stats = st;
            rep.iterations = it + 1;
            ws.r.copy_from_slice(&ws.r_old);
            return Ok(rep);
        }
    }
    Err(StaticsError::NotConverged {
        iterations: opts.max_iterations,
        residual: rep.residuals.last().copied().unwrap_or(f64::NAN),
    })
}

/// Assembles the internal forces at `q` into `ws.r` and, with `with_k`, the tangent: into the
/// sparse matrix if only beams act (no constraints, a pattern, no contact turning up), else
/// into the dense one with the constraint rows. Returns the assembly totals and where the
/// tangent went ([`Held::Nothing`] without it). The held factorization is void afterwards.
#[allow(clippy::too_many_arguments)]
fn assemble_system(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    cons: Option<&Constraint<'_>>,
    with_k: bool,
    ws: &mut Workspace,
) -> (AssemblyStats, Held) {
    ws.r.fill(0.0);
    if !with_k {
        if recorded(model, broken, cons, ws) && ws.record.holds(model, q, broken, history) {
            ws.record.forces_into(&mut ws.r, pres);
            return (ws.record.stats, Held::Nothing);
        }
        let st = model.assemble(
            q,
            broken,
            history,
            false,
            &mut TangentSink {
                r: &mut ws.r,
                k: None,
                pres,
            },
        );
        return (st, Held::Nothing);
    }
    ws.forget_factorization();
    if cons.is_none()
        && !model.may_couple_beyond_beams(broken)
        && let (Some(p), Some(m)) = (ws.pattern.as_deref(), ws.sparse.as_mut())
    {
        m.a.fill(0.0);
        let mut sink = BlockSink {
            r: &mut ws.r,
            m: BondTarget {
                p,
                m,
                contact: false,
            },
        };
        let st = model.assemble(q, broken, history, true, &mut sink);
        debug_assert!(!sink.m.contact);
        return (st, Held::Sparse);
    }
    if recorded(model, broken, cons, ws) {
        // Whether the tangent fits the sparse bond pattern is known only once the contacts
        // have been evaluated, and they are most of an assembly's cost: the elements are
        // evaluated once into a record (or taken from the one the line search left at this
        // `q`) and replayed into the target, call for call, so that the sums are those of a
        // direct assembly, bitwise.
        let mut record = std::mem::take(&mut ws.record);
        let st = record.evaluate(model, q, broken, history);
        let held = match (ws.pattern.as_deref(), ws.sparse.as_mut()) {
            (Some(p), Some(m)) if !record.contact => {
                m.a.fill(0.0);
                record.replay(&mut BlockSink {
                    r: &mut ws.r,
                    m: BondTarget {
                        p,
                        m,
                        contact: false,
                    },
                });
                Held::Sparse
            }
            (Some(p), _) if p.lu().is_some() && ws.sparse_lu.is_some() => {
                let (p, m) = (
                    p.lu().expect("checked"),
                    ws.sparse_lu.as_mut().expect("checked"),
                );
                m.a.fill(0.0);
                record.replay(&mut BlockSink {
                    r: &mut ws.r,
                    m: (p, m),
                });
                Held::SparseLu
            }
            _ => {
                let nf = pres.free().len();
                let n = nf + ws.k;
                let lu = ws.lu.get_or_insert_with(|| DenseLu::new(n));
                lu.a.fill(0.0);
                record.replay(&mut TangentSink {
                    r: &mut ws.r,
                    k: Some(lu.a.as_mut().submatrix_mut(0, 0, nf, nf)),
                    pres,
                });
                Held::Dense
            }
        };
        ws.record = record;
        return (st, held);
    }
    if cons.is_some()
        && let Some((p, m)) = ws.tied.as_mut()
    {
        m.clear();
        let st = model.assemble(
            q,
            broken,
            history,
            true,
            &mut BlockSink {
                r: &mut ws.r,
                m: (&**p, m),
            },
        );
        return (st, Held::Tied);
    }
    let st = assemble_dense(model, q, broken, history, pres, cons, ws, false);
    (st, Held::Dense)
}

/// One [`Sink::element`] call: kind, DOFs, forces, tangent.
type RecordedCall = (ElementKind, [usize; 6], [f64; 6], Option<Matrix6<f64>>);

/// The element calls of one assembly, in order, to be replayed into the sink that the
/// presence of a contact tangent selects ([`assemble_system`]).
#[derive(Debug, Default)]
pub(crate) struct Record {
    calls: Vec<RecordedCall>,
    /// A contact or interface tangent was recorded (not in the bond pattern).
    contact: bool,
    /// The totals of the recorded assembly.
    stats: AssemblyStats,
    /// What it was evaluated at: the model's address, `q` (bit patterns), the broken set and
    /// the interface history. The assembly is a function of these alone.
    key: Option<RecordKey>,
}

/// The model's address, `q` as bit patterns, the broken set, the interface history.
type RecordKey = (usize, Vec<u64>, Vec<bool>, Vec<IpState>);

/// Whether [`assemble_system`] goes through the [`Record`]: no constraints, a bond pattern,
/// and a model in which something other than a beam can act (else it assembles straight into
/// the pattern).
fn recorded(
    model: &StaticModel,
    broken: &[bool],
    cons: Option<&Constraint<'_>>,
    ws: &Workspace,
) -> bool {
    cons.is_none()
        && ws.pattern.is_some()
        && ws.sparse.is_some()
        && model.may_couple_beyond_beams(broken)
}

impl Sink for Record {
    fn element(
        &mut self,
        kind: ElementKind,
        dofs: &[usize; 6],
        r: &[f64; 6],
        k: Option<&Matrix6<f64>>,
    ) {
        self.contact |= k.is_some() && !matches!(kind, ElementKind::Beam(_));
        self.calls.push((kind, *dofs, *r, k.copied()));
    }
}

impl Record {
    /// Whether the record is of the assembly at exactly these inputs.
    fn holds(&self, model: &StaticModel, q: &[f64], broken: &[bool], history: &[IpState]) -> bool {
        self.key.as_ref().is_some_and(|(m, kq, kb, kh)| {
            *m == std::ptr::from_ref(model) as usize
                && kq.len() == q.len()
                && kq.iter().zip(q).all(|(a, b)| *a == b.to_bits())
                && kb.as_slice() == broken
                && kh.as_slice() == history
        })
    }

    /// Evaluates every element at the inputs, with its tangent, unless the record already
    /// holds them; returns the assembly totals.
    fn evaluate(
        &mut self,
        model: &StaticModel,
        q: &[f64],
        broken: &[bool],
        history: &[IpState],
    ) -> AssemblyStats {
        if !self.holds(model, q, broken, history) {
            self.calls.clear();
            self.contact = false;
            self.key = None;
            self.stats = model.assemble(q, broken, history, true, self);
            self.key = Some((
                std::ptr::from_ref(model) as usize,
                q.iter().map(|x| x.to_bits()).collect(),
                broken.to_vec(),
                history.to_vec(),
            ));
        }
        self.stats
    }

    /// The recorded internal forces into `r` (zeroed first), summed as [`internal_forces`]
    /// sums them.
    fn forces_into(&self, r: &mut [f64], pres: &Prescribed) {
        r.fill(0.0);
        self.replay(&mut TangentSink { r, k: None, pres });
    }

    fn replay(&self, sink: &mut impl Sink) {
        for (kind, dofs, r, k) in &self.calls {
            sink.element(*kind, dofs, r, k.as_ref());
        }
    }
}

/// The tangent at `q` into the dense matrix (with the constraint rows), the forces into `ws.r`
/// (or, with `scratch`, into `ws.q_try`, keeping `ws.r`).
#[allow(clippy::too_many_arguments)]
fn assemble_dense(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    cons: Option<&Constraint<'_>>,
    ws: &mut Workspace,
    scratch: bool,
) -> AssemblyStats {
    let nf = pres.free().len();
    let n = nf + ws.k;
    let lu = ws.lu.get_or_insert_with(|| DenseLu::new(n));
    lu.a.fill(0.0);
    let r = if scratch { &mut ws.q_try } else { &mut ws.r };
    r.fill(0.0);
    let st = model.assemble(
        q,
        broken,
        history,
        true,
        &mut TangentSink {
            r,
            k: Some(lu.a.as_mut().submatrix_mut(0, 0, nf, nf)),
            pres,
        },
    );
    fill_constraints(&mut lu.a.as_mut(), cons, pres);
    st
}

/// The constraint rows and columns `[· −C_fᵀ; C_f ·]` of the dense saddle-point matrix.
fn fill_constraints(a: &mut MatMut<'_, f64>, cons: Option<&Constraint<'_>>, pres: &Prescribed) {
    if let Some(c) = cons {
        let nf = pres.free().len();
        for i in 0..c.rows() {
            for (col, &d) in pres.free().iter().enumerate() {
                a[(nf + i, col)] = c.c[(i, d)];
                a[(col, nf + i)] = -c.c[(i, d)];
            }
        }
    }
}

/// Factorizes the tangent [`assemble_system`] put into `target` (`contacts` in action at
/// `q`): the sparse LDLᵀ if its pivots are sound, else the dense LU, regularized if
/// singular (module docs). Records in `ws` what it holds; uses `ws.q_try` as scratch.
#[allow(clippy::too_many_arguments)]
fn factorize_system(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    cons: Option<&Constraint<'_>>,
    target: Held,
    contacts: usize,
    regularized: &mut bool,
    ws: &mut Workspace,
) {
    let nf = pres.free().len();
    let linear = model.is_piecewise_linear() && contacts == 0;
    if target == Held::SparseLu {
        let p = ws
            .pattern
            .as_deref()
            .and_then(|p| p.lu())
            .expect("sparse LU");
        let ratio = ws.sparse_lu.as_mut().expect("sparse LU").factor(p);
        if ratio > SINGULAR_PIVOT {
            ws.set_held(Held::SparseLu, linear, broken);
            return;
        }
        // Singular: the dense path decides, and regularizes.
        assemble_dense(model, q, broken, history, pres, cons, ws, true);
    }
    if target == Held::Sparse {
        let p = ws.pattern.as_deref().expect("sparse");
        let ratio = ws.sparse.as_mut().expect("sparse").factor(p);
        if ratio > SINGULAR_PIVOT {
            ws.set_held(Held::Sparse, linear, broken);
            return;
        }
        // Singular or indefinite: the dense path decides, and regularizes.
        assemble_dense(model, q, broken, history, pres, cons, ws, true);
    }
    if target == Held::Tied {
        let (p, m) = ws.tied.as_mut().expect("tied");
        if m.factor(p) {
            ws.set_held(Held::Tied, linear, broken);
            return;
        }
        // Singular: the dense saddle-point path decides, and regularizes.
        assemble_dense(model, q, broken, history, pres, cons, ws, true);
    }
    let mut reg = false;
    let mut scratch = std::mem::take(&mut ws.q_try);
    let lu = ws.dense();
    factor_regularized(lu, nf, &mut reg, |mut a| {
        a.fill(0.0);
        scratch.fill(0.0);
        model.assemble(
            q,
            broken,
            history,
            true,
            &mut TangentSink {
                r: &mut scratch,
                k: Some(a.as_mut().submatrix_mut(0, 0, nf, nf)),
                pres,
            },
        );
        fill_constraints(&mut a, cons, pres);
    });
    ws.q_try = scratch;
    *regularized |= reg;
    ws.set_held(Held::Dense, linear && !reg, broken);
}

/// Factorizes `lu.a`; if it is singular, refills it with `refill` and factorizes it with `μ`
/// added to the first `nk` diagonal entries (the stiffness block, module docs).
fn factor_regularized(
    lu: &mut DenseLu,
    nk: usize,
    regularized: &mut bool,
    refill: impl FnOnce(MatMut<'_, f64>),
) {
    let dmax = (0..nk).fold(0.0f64, |m, k| m.max(lu.a[(k, k)].abs()));
    let ratio = lu.factor(nk);
    if ratio > SINGULAR_PIVOT {
        return;
    }
    *regularized = true;
    refill(lu.a.as_mut());
    let mu = REGULARIZATION * dmax.max(f64::MIN_POSITIVE);
    for k in 0..nk {
        lu.a[(k, k)] += mu;
    }
    lu.factor(nk);
}

/// Equilibrates with `solve`, then breaks the most critical bond and repeats (module docs).
/// Beams are breakable only with a `rule`; an interface detaches by its own law, when every
/// integration point is fully softened at the solution (⟨κ⟩ = 1, (5.16)), stepping from the
/// committed `history` — the lowest such index first, after any critical beam. Appends the
/// failures to `events`.
#[allow(clippy::too_many_arguments)]
pub fn break_one_at_a_time(
    model: &StaticModel,
    q: &mut [f64],
    broken: &mut [bool],
    history: &[IpState],
    rule: Option<&Breaking>,
    max_events: usize,
    events: &mut Vec<BreakEvent>,
    mut solve: impl FnMut(&mut [f64], &[bool]) -> Result<EquilibriumReport, StaticsError>,
) -> Result<EquilibriumReport, StaticsError> {
    let mut count = 0;
    let nb = model.bonds().len();
    loop {
        let rep = solve(q, broken)?;
        let mut worst: Option<BreakEvent> = None;
        if let Some(rule) = rule {
            for (b, _) in broken[..nb].iter().enumerate().filter(|(_, gone)| !**gone) {
                let d = model.bond_deformation(b, q);
                let c = rule.check(&d);
                if c.broken && worst.is_none_or(|w| c.p > w.p) {
                    worst = Some(BreakEvent {
                        bond: b,
                        p: c.p,
                        eps: d.eps,
                        theta: d.theta_i.abs().max(d.theta_j.abs()),
                    });
                }
            }
        }
        if worst.is_none() {
            for k in 0..model.interfaces().len() {
                if broken[nb + k] {
                    continue;
                }
                if let Some(un) = model.interface_detached(k, q, history) {
                    worst = Some(BreakEvent {
                        bond: nb + k,
                        p: 1.0,
                        eps: un / model.interfaces()[k].length0,
                        theta: 0.0,
                    });
                    break;
                }
            }
        }
        let Some(ev) = worst else {
            return Ok(rep);
        };
        if count >= max_events {
            return Err(StaticsError::Avalanche { limit: max_events });
        }
        broken[ev.bond] = true;
        events.push(ev);
        count += 1;
    }
}

/// The stiffness seen by the generalized coordinates (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Condensed {
    /// Number of generalized coordinates.
    pub m: usize,
    /// Row-major `m × m`: the cohesive and the contact elements' part of `A_sᵀ (K Y)_s`.
    pub cohesive: Vec<f64>,
    pub contact: Vec<f64>,
    /// `Y = ∂q/∂g` (all DOFs × m).
    pub y: Mat<f64>,
    /// Whether the tangent was singular and regularized.
    pub regularized: bool,
}

impl Condensed {
    /// `C_ij = C_coh + C_con`.
    pub fn total(&self, i: usize, j: usize) -> f64 {
        self.cohesive[i * self.m + j] + self.contact[i * self.m + j]
    }
}

/// The response of the equilibrium at `q` to the generalized coordinates `g` (module docs):
/// the prescribed DOFs move by `a_p` (rows in the order of [`Prescribed::fixed`]), the
/// constraint right-hand side by `b` (`k × m`, with `cons`); the stiffness is projected onto
/// the stress DOFs `stress_dofs` with their map `a_s`. The interior stiffness is factorized
/// once (or the factorization `ws` holds from the Newton solve at `q` is reused, module docs)
/// and solved for the `m` right-hand sides `−K_fp A_p`, not for every boundary DOF. With
/// small-displacement beams and no contact the result depends on the broken set only: it is
/// kept with the factorization and returned again while that holds (bitwise the same).
#[allow(clippy::too_many_arguments)]
pub fn condense(
    model: &StaticModel,
    q: &[f64],
    broken: &[bool],
    history: &[IpState],
    pres: &Prescribed,
    a_p: MatRef<'_, f64>,
    cons: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    stress_dofs: &[usize],
    a_s: MatRef<'_, f64>,
    ws: &mut Workspace,
) -> Condensed {
    let m = a_s.ncols();
    let n = model.n_dofs();
    let nf = pres.free().len();
    let k = cons.map_or(0, |c| c.0.nrows());
    debug_assert_eq!(k, ws.k);
    if ws.held_condensed.as_ref().is_some_and(|c| c.m == m)
        && ws.holds_linear(model, broken)
        && model.contacts_in_action(q, broken) == 0
    {
        return ws.held_condensed.clone().expect("checked");
    }
    // The element list from the record: the one the equilibrium solve left at this state
    // (its last evaluation), or a fresh evaluation; the same elements in the same order.
    ws.record.evaluate(model, q, broken, history);
    ws.elements.clear();
    let mut contacts = 0;
    for (kind, dofs, _, k) in &ws.record.calls {
        if let Some(k) = k {
            ws.elements.push((*kind, *dofs, *k));
            contacts += usize::from(!kind.is_cohesive());
        }
    }
    let mut regularized = false;
    if !(contacts == 0 && ws.holds_linear(model, broken)) {
        // Refill from the element list (the same elements in the same order as an assembly).
        let rhs_k = cons.map(|(c, _)| c);
        let target = {
            let elements = std::mem::take(&mut ws.elements);
            // The bond pattern holds beams only (an interface's tangent is cohesive, but not
            // in it).
            let beams_only = elements
                .iter()
                .all(|(kind, _, _)| matches!(kind, ElementKind::Beam(_)));
            let target = if rhs_k.is_none()
                && beams_only
                && let (Some(p), Some(sp)) = (ws.pattern.as_deref(), ws.sparse.as_mut())
            {
                sp.a.fill(0.0);
                for (kind, _, ke) in &elements {
                    if let ElementKind::Beam(b) = kind {
                        sp.add_bond(p, *b, ke);
                    }
                }
                Held::Sparse
            } else if rhs_k.is_none()
                && let (Some(p), Some(sp)) = (
                    ws.pattern.as_deref().and_then(|p| p.lu()),
                    ws.sparse_lu.as_mut(),
                )
            {
                sp.a.fill(0.0);
                for (kind, _, ke) in &elements {
                    sp.add_element(p, *kind, ke);
                }
                Held::SparseLu
            } else if rhs_k.is_some()
                && let Some((p, m)) = ws.tied.as_mut()
            {
                m.clear();
                for (kind, dofs, ke) in &elements {
                    m.add_element(p, *kind, dofs, ke);
                }
                Held::Tied
            } else {
                let lu = ws.dense();
                lu.a.fill(0.0);
                fill_dense(&mut lu.a.as_mut(), &elements, pres, rhs_k);
                Held::Dense
            };
            ws.elements = elements;
            target
        };
        ws.forget_factorization();
        let linear = model.is_piecewise_linear() && contacts == 0;
        // A sparse factorization that fails its check leaves the matrix to the dense LU.
        let factored = match target {
            Held::SparseLu => {
                let p = ws
                    .pattern
                    .as_deref()
                    .and_then(|p| p.lu())
                    .expect("sparse LU");
                Some(ws.sparse_lu.as_mut().expect("sparse LU").factor(p) > SINGULAR_PIVOT)
            }
            Held::Tied => {
                let (p, m) = ws.tied.as_mut().expect("tied");
                Some(m.factor(p))
            }
            Held::Sparse => {
                let p = ws.pattern.as_deref().expect("sparse");
                Some(ws.sparse.as_mut().expect("sparse").factor(p) > SINGULAR_PIVOT)
            }
            Held::Dense | Held::Nothing => None,
        };
        let done = factored == Some(true);
        if done {
            ws.set_held(target, linear, broken);
        } else if factored == Some(false) {
            let elements = std::mem::take(&mut ws.elements);
            let lu = ws.dense();
            lu.a.fill(0.0);
            fill_dense(&mut lu.a.as_mut(), &elements, pres, rhs_k);
            ws.elements = elements;
        }
        if !done {
            let elements = std::mem::take(&mut ws.elements);
            let lu = ws.dense();
            factor_regularized(lu, nf, &mut regularized, |mut a| {
                a.fill(0.0);
                fill_dense(&mut a, &elements, pres, rhs_k);
            });
            ws.elements = elements;
            ws.set_held(Held::Dense, linear && !regularized, broken);
        }
    }
    // Right-hand sides: −K_fp A_p, and B − C_p A_p for the multiplier rows.
    let mut y = Mat::<f64>::zeros(n, m);
    for (row, &d) in pres.fixed().iter().enumerate() {
        for g in 0..m {
            y[(d, g)] = a_p[(row, g)];
        }
    }
    let mut rhs = std::mem::replace(&mut ws.rhs_m, Mat::zeros(0, 0));
    rhs.resize_with(nf + k, m, |_, _| 0.0);
    rhs.fill(0.0);
    for (_, dofs, ke) in &ws.elements {
        for c in 0..6 {
            if !pres.is_fixed(dofs[c]) {
                continue;
            }
            let ac = pres.index(dofs[c]);
            for r in 0..6 {
                if pres.is_fixed(dofs[r]) {
                    continue;
                }
                let fr = pres.index(dofs[r]);
                for g in 0..m {
                    rhs[(fr, g)] -= ke[(r, c)] * a_p[(ac, g)];
                }
            }
        }
    }
    if let Some((c, b)) = cons {
        for i in 0..k {
            for g in 0..m {
                let cp: f64 = pres
                    .fixed()
                    .iter()
                    .enumerate()
                    .map(|(row, &d)| c[(i, d)] * a_p[(row, g)])
                    .sum();
                rhs[(nf + i, g)] = b[(i, g)] - cp;
            }
        }
    }
    if nf + k > 0 {
        ws.solve_held(rhs.as_mut());
    }
    for (row, &d) in pres.free().iter().enumerate() {
        for g in 0..m {
            y[(d, g)] = rhs[(row, g)];
        }
    }
    ws.rhs_m = rhs;
    // A_sᵀ (K Y)_s per kind.
    let mut srow = vec![usize::MAX; n];
    for (i, &d) in stress_dofs.iter().enumerate() {
        srow[d] = i;
    }
    let mut ky = [
        Mat::<f64>::zeros(stress_dofs.len(), m),
        Mat::<f64>::zeros(stress_dofs.len(), m),
    ];
    for (kind, dofs, ke) in &ws.elements {
        let part = &mut ky[usize::from(!kind.is_cohesive())];
        for r in 0..6 {
            let sr = srow[dofs[r]];
            if sr == usize::MAX {
                continue;
            }
            for c in 0..6 {
                for g in 0..m {
                    part[(sr, g)] += ke[(r, c)] * y[(dofs[c], g)];
                }
            }
        }
    }
    let mut parts = [vec![0.0; m * m], vec![0.0; m * m]];
    for (p, out) in parts.iter_mut().enumerate() {
        for i in 0..m {
            for j in 0..m {
                out[i * m + j] = (0..stress_dofs.len())
                    .map(|s| a_s[(s, i)] * ky[p][(s, j)])
                    .sum();
            }
        }
    }
    let [cohesive, contact] = parts;
    let out = Condensed {
        m,
        cohesive,
        contact,
        y,
        regularized,
    };
    if contacts == 0 && ws.holds_linear(model, broken) {
        ws.held_condensed = Some(out.clone());
    }
    out
}

/// The free-free element blocks into the dense matrix `a`, with the constraint rows of `c`.
fn fill_dense(
    a: &mut MatMut<'_, f64>,
    elements: &[(ElementKind, [usize; 6], Matrix6<f64>)],
    pres: &Prescribed,
    c: Option<MatRef<'_, f64>>,
) {
    for (_, dofs, ke) in elements {
        for r in 0..6 {
            if pres.is_fixed(dofs[r]) {
                continue;
            }
            let ir = pres.index(dofs[r]);
            for cc in 0..6 {
                if !pres.is_fixed(dofs[cc]) {
                    a[(ir, pres.index(dofs[cc]))] += ke[(r, cc)];
                }
            }
        }
    }
    if let Some(c) = c {
        let nf = pres.free().len();
        for i in 0..c.nrows() {
            for (col, &d) in pres.free().iter().enumerate() {
                a[(nf + i, col)] = c[(i, d)];
                a[(col, nf + i)] = -c[(i, d)];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bond::beam::BeamMaterial;
    use crate::geometry::{Polygon, Vec2};
    use crate::statics::model::{BondKinematics, StaticsParams};

    /// A 2 × 2 block of unit squares, beams along the bottom row, the left column and the top
    /// row; the right column's pair (1, 3) touches by contact only. Particle 0 is prescribed.
    fn block() -> (StaticModel, Prescribed) {
        let polys = [sq(0.0, 0.0), sq(1.0, 0.0), sq(0.0, 1.0), sq(1.0, 1.0)];
        let bonds = [(0, 1, 1.0), (0, 2, 1.0), (2, 3, 1.0)];
        let m = StaticModel::new(&polys, &bonds, params()).unwrap();
        (m, Prescribed::particles(4, &[0]))
    }

    /// The unit square with its lower left corner at (x, y).
    fn sq(x: f64, y: f64) -> Polygon {
        Polygon::rectangle(Vec2::new(x, y), Vec2::new(x + 1.0, y + 1.0)).unwrap()
    }

    /// Beams of E_b = 1000 and contacts of E_p = 100, linear kinematics.
    fn params() -> StaticsParams {
        StaticsParams {
            beam: Some(BeamMaterial::from_young(1000.0)),
            contact_stiffness: Some(100.0),
            kinematics: BondKinematics::Linear,
        }
    }

    /// An n × n grid of unit squares bonded to their right and upper neighbours; the outer
    /// ring is prescribed.
    fn grid(n: usize) -> (StaticModel, Prescribed) {
        let polys: Vec<Polygon> = (0..n * n)
            .map(|k| sq((k % n) as f64, (k / n) as f64))
            .collect();
        let mut bonds = Vec::new();
        for k in 0..n * n {
            if k % n + 1 < n {
                bonds.push((k, k + 1, 1.0));
            }
            if k / n + 1 < n {
                bonds.push((k, k + n, 1.0));
            }
        }
        let m = StaticModel::new(&polys, &bonds, params()).unwrap();
        let ring: Vec<usize> = (0..n * n)
            .filter(|k| k % n == 0 || k / n == 0 || k % n == n - 1 || k / n == n - 1)
            .collect();
        (m, Prescribed::particles(n * n, &ring))
    }

    /// A large model with contacts in action goes through the sparse LU (from
    /// [`super::super::sparse::SPARSE_LU_MIN_DOFS`] free DOFs on): the equilibrium and the
    /// condensed stiffness equal those of the dense LU to round-off, and a singular matrix
    /// fails the factorization's check (so the dense path regularizes it).
    #[test]
    fn sparse_lu_solves_like_the_dense_lu_with_contacts() {
        let n = 14;
        let (m, pres) = grid(n);
        assert!(pres.free().len() >= super::super::sparse::SPARSE_LU_MIN_DOFS);
        // The bonds across the vertical line between columns 6 and 7 are broken: compressed
        // sideways, those pairs press on each other by contact.
        let broken: Vec<bool> = m
            .bonds()
            .iter()
            .map(|b| b.j == b.i + 1 && b.i % n == 6)
            .collect();
        let h = [[-1e-3, 2e-4], [1e-4, -5e-4]];
        let mut q0 = vec![0.0; m.n_dofs()];
        for (k, c) in m.centres().iter().enumerate() {
            q0[3 * k] = h[0][0] * c.x + h[0][1] * c.y;
            q0[3 * k + 1] = h[1][0] * c.x + h[1][1] * c.y;
        }
        let opts = NewtonOptions {
            tol: 1e-12,
            ..Default::default()
        };
        let mut ws_lu = Workspace::new(&m, &pres, 0);
        assert!(ws_lu.sparse_lu.is_some());
        let dense_pattern = SparsePattern::new(&m, &pres).unwrap().without_lu();
        let mut ws_dense = Workspace::with_pattern(&m, &pres, 0, Some(Arc::new(dense_pattern)));
        assert!(ws_dense.sparse_lu.is_none());
        let (mut q_lu, mut q_dense) = (q0.clone(), q0.clone());
        let rep = equilibrate(&m, &mut q_lu, &broken, &[], &pres, None, &opts, &mut ws_lu).unwrap();
        assert!(
            rep.stats.contacts >= n - 2,
            "{} contacts",
            rep.stats.contacts
        );
        assert_eq!(ws_lu.held, Held::SparseLu);
        equilibrate(
            &m,
            &mut q_dense,
            &broken,
            &[],
            &pres,
            None,
            &opts,
            &mut ws_dense,
        )
        .unwrap();
        assert_eq!(ws_dense.held, Held::Dense);
        let scale = q_dense.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = q_lu
            .iter()
            .zip(&q_dense)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        eprintln!(
            "sparse against dense LU: equilibrium {:.1e} of max |q|",
            diff / scale
        );
        assert!(
            diff <= 1e-10 * scale,
            "equilibria differ by {diff:e} of {scale:e}"
        );
        // Condensed onto H11, H22, H12 of the ring.
        let a_p = Mat::<f64>::from_fn(pres.fixed().len(), 3, |row, g| {
            let d = pres.fixed()[row];
            let c = m.centres()[d / 3];
            match (d % 3, g) {
                (0, 0) => c.x,
                (1, 1) => c.y,
                (0, 2) => c.y,
                _ => 0.0,
            }
        });
        let stress: Vec<usize> = pres.fixed().to_vec();
        let c_lu = condense(
            &m,
            &q_lu,
            &broken,
            &[],
            &pres,
            a_p.as_ref(),
            None,
            &stress,
            a_p.as_ref(),
            &mut ws_lu,
        );
        let c_dense = condense(
            &m,
            &q_dense,
            &broken,
            &[],
            &pres,
            a_p.as_ref(),
            None,
            &stress,
            a_p.as_ref(),
            &mut ws_dense,
        );
        assert_eq!(ws_lu.held, Held::SparseLu);
        let k = |c: &Condensed, i: usize| c.cohesive[i] + c.contact[i];
        let big = (0..9).fold(0.0f64, |a, i| a.max(k(&c_dense, i).abs()));
        assert!(big > 0.0);
        let dc = (0..9).fold(0.0f64, |a, i| a.max((k(&c_lu, i) - k(&c_dense, i)).abs()));
        eprintln!("condensed stiffness {:.1e} of its largest entry", dc / big);
        assert!(
            dc <= 1e-9 * big,
            "condensed stiffness differs by {dc:e} of {big:e}"
        );
        // The same matrix without the elements of one interior particle: its block is zero,
        // the matrix singular, and the check refuses the factors.
        struct Without<'a>(BlockSink<'a, (&'a LuPattern, &'a mut SparseLu)>, usize);
        impl Sink for Without<'_> {
            fn element(
                &mut self,
                kind: ElementKind,
                dofs: &[usize; 6],
                r: &[f64; 6],
                k: Option<&Matrix6<f64>>,
            ) {
                if dofs[0] / 3 != self.1 && dofs[3] / 3 != self.1 {
                    self.0.element(kind, dofs, r, k);
                }
            }
        }
        let p = ws_lu.pattern.clone().unwrap();
        let (lp, sp) = (p.lu().unwrap(), ws_lu.sparse_lu.as_mut().unwrap());
        let mut r = vec![0.0; m.n_dofs()];
        sp.a.fill(0.0);
        m.assemble(
            &q_lu,
            &broken,
            &[],
            true,
            &mut BlockSink {
                r: &mut r,
                m: (lp, &mut *sp),
            },
        );
        assert_eq!(sp.factor(lp), 1.0, "the full matrix passes the check");
        sp.a.fill(0.0);
        let lonely = (n / 2) * n + 2;
        let sink = BlockSink {
            r: &mut r,
            m: (lp, &mut *sp),
        };
        m.assemble(&q_lu, &broken, &[], true, &mut Without(sink, lonely));
        assert_eq!(sp.factor(lp), 0.0, "a zero block passed the check");
    }

    /// The single recorded assembly of [`assemble_system`] fills the sparse bond-pattern matrix
    /// when no contact acts and the dense one when one does, each bitwise as a direct assembly
    /// into that matrix would.
    #[test]
    fn recorded_assembly_equals_direct_assembly_bitwise() {
        let (m, pres) = block();
        let broken = vec![false; m.bonds().len()];
        // Apart: no contact in action. Pressed together (3 moved down onto 1, and turned):
        // the contact acts.
        let apart = vec![
            0.0, 0.0, 0.0, 1e-3, 2e-4, 1e-4, 0.0, 0.0, 0.0, 3e-4, 1e-2, 0.0,
        ];
        let pressed = vec![
            0.0, 0.0, 0.0, 1e-3, 2e-4, 1e-4, 0.0, 0.0, 0.0, 3e-4, -1e-2, 2e-3,
        ];
        for (q, contact) in [(apart, false), (pressed, true)] {
            let mut ws = Workspace::new(&m, &pres, 0);
            assert!(ws.sparse.is_some(), "the block has a bond pattern");
            let (st, held) = assemble_system(&m, &q, &broken, &[], &pres, None, true, &mut ws);
            assert_eq!(st.contacts > 0, contact);
            let mut direct = Workspace::new(&m, &pres, 0);
            if contact {
                assert_eq!(held, Held::Dense);
                let st_d = assemble_dense(&m, &q, &broken, &[], &pres, None, &mut direct, false);
                assert_eq!(st, st_d);
                let (a, b) = (&ws.lu.as_ref().unwrap().a, &direct.lu.as_ref().unwrap().a);
                for i in 0..a.nrows() {
                    for j in 0..a.ncols() {
                        assert_eq!(a[(i, j)].to_bits(), b[(i, j)].to_bits(), "K[{i}, {j}]");
                    }
                }
                assert!((0..a.nrows()).any(|i| a[(i, i)] != 0.0));
            } else {
                assert_eq!(held, Held::Sparse);
                direct.r.fill(0.0);
                let (p, sp) = (
                    direct.pattern.clone().unwrap(),
                    direct.sparse.as_mut().unwrap(),
                );
                sp.a.fill(0.0);
                let mut sink = BlockSink {
                    r: &mut direct.r,
                    m: BondTarget {
                        p: &p,
                        m: sp,
                        contact: false,
                    },
                };
                let st_d = m.assemble(&q, &broken, &[], true, &mut sink);
                assert!(!sink.m.contact);
                assert_eq!(st, st_d);
                let (a, b) = (
                    &ws.sparse.as_ref().unwrap().a,
                    &direct.sparse.as_ref().unwrap().a,
                );
                assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
                assert!(a.iter().any(|&x| x != 0.0));
            }
            assert!(
                ws.r.iter()
                    .zip(&direct.r)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
            assert!(ws.r.iter().any(|&x| x != 0.0));
        }
    }

    /// Only a pair that no intact bond holds can come into contact: with its one pair bonded
    /// a two-particle model assembles straight into the bond pattern, breaking the bond opens
    /// the pair, and a model without a contact law never leaves the pattern.
    #[test]
    fn only_pairs_without_an_intact_bond_may_couple_beyond_the_beams() {
        let (m, _) = block();
        assert!(m.may_couple_beyond_beams(&vec![false; m.bonds().len()]));
        let pair =
            StaticModel::new(&[sq(0.0, 0.0), sq(1.0, 0.0)], &[(0, 1, 1.0)], params()).unwrap();
        assert_eq!(pair.contact_candidates().len(), 1);
        assert!(!pair.may_couple_beyond_beams(&[false]));
        assert!(pair.may_couple_beyond_beams(&[true]));
        let without_contacts = StaticModel::new(
            &[sq(0.0, 0.0), sq(1.0, 0.0)],
            &[(0, 1, 1.0)],
            StaticsParams {
                contact_stiffness: None,
                ..params()
            },
        )
        .unwrap();
        assert!(!without_contacts.may_couple_beyond_beams(&[true]));
    }

    /// The record that the equilibrium solve leaves at its solution is what [`condense`] takes
    /// its elements from: the condensation equals, bitwise, that of a fresh workspace, which
    /// assembles the state itself; and the forces replayed from a record are bitwise those of
    /// [`internal_forces`].
    #[test]
    fn condensation_from_the_solves_record_equals_a_fresh_assembly_bitwise() {
        let (m, _) = block();
        let broken = vec![false; m.bonds().len()];
        // Particles 0 and 3 prescribed, 3 pressed down onto 1 and turned: the contact acts.
        let pres = Prescribed::particles(4, &[0, 3]);
        let mut q = vec![0.0; 12];
        q[9] = 3e-4;
        q[10] = -1e-2;
        q[11] = 2e-3;
        let mut ws = Workspace::new(&m, &pres, 0);
        let rep = equilibrate(
            &m,
            &mut q,
            &broken,
            &[],
            &pres,
            None,
            &NewtonOptions::default(),
            &mut ws,
        )
        .unwrap();
        assert!(rep.stats.contacts > 0 && rep.iterations > 0);
        assert!(
            ws.record.holds(&m, &q, &broken, &[]),
            "the solve's last evaluation"
        );
        let mut forces = vec![0.0; 12];
        internal_forces(&m, &q, &broken, &[], &pres, &mut forces);
        let mut replayed = vec![0.0; 12];
        ws.record.replay(&mut TangentSink {
            r: &mut replayed,
            k: None,
            pres: &pres,
        });
        assert!(
            forces
                .iter()
                .zip(&replayed)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        // Two generalized coordinates on the six prescribed DOFs.
        let a_p = Mat::<f64>::from_fn(6, 2, |i, j| ((i + 2 * j) as f64 * 0.37).sin());
        let fixed = pres.fixed().to_vec();
        let condensed = |ws: &mut Workspace| {
            condense(
                &m,
                &q,
                &broken,
                &[],
                &pres,
                a_p.as_ref(),
                None,
                &fixed,
                a_p.as_ref(),
                ws,
            )
        };
        let with_record = condensed(&mut ws);
        let mut fresh = Workspace::new(&m, &pres, 0);
        assert!(!fresh.record.holds(&m, &q, &broken, &[]));
        let direct = condensed(&mut fresh);
        let bits = |c: &Condensed| -> Vec<u64> {
            let mut v: Vec<u64> = c
                .cohesive
                .iter()
                .chain(&c.contact)
                .map(|x| x.to_bits())
                .collect();
            for j in 0..c.y.ncols() {
                for i in 0..c.y.nrows() {
                    v.push(c.y[(i, j)].to_bits());
                }
            }
            v
        };
        assert_eq!(bits(&with_record), bits(&direct));
        assert!(with_record.contact.iter().any(|&x| x != 0.0));
    }
}
