//! Solution of the discrete problem: the solver state shared by Newton–Raphson load stepping
//! ([`newton`]) and arc-length path following ([`arclength`]), the linear solves ([`linear`])
//! and the singularity checks done before the first solve.
//!
//! History: `committed` holds the Gauss-point states of the last converged step, `trial` the
//! states of the current iterate. Every evaluation reads `committed`; a converged step swaps the
//! two vectors (no copy), a rejected step leaves `committed` untouched (bitwise restore).

pub mod arclength;
pub mod linear;
pub mod newton;
pub mod ordering;
mod schur;

use crate::assembly::{self, Assembled, GaussFailure, Model, Pattern};
use crate::error::FemError;
use crate::material::{Formulation, GaussPointId, Kinematics, MAX_STRAIN, Material};
use linear::{LinearSolver, Ordering};
use nalgebra::DMatrix;

/// Convergence and step control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Newton iterations per step before the step is cut back.
    pub max_iterations: usize,
    /// ‖R_free‖ ≤ tol_residual · max(‖λ f_ref‖, ‖f_int‖).
    pub tol_residual: f64,
    /// ‖δu‖ ≤ tol_increment · ‖Δu_step‖ (nonlinear materials).
    pub tol_increment: f64,
    /// Successive halvings of a failing step before giving up.
    pub max_cutbacks: usize,
    /// Hard cap on converged steps (`[run] max_steps`).
    pub max_steps: usize,
    /// Increments of the preload phase that applies the constant (not λ-scaled) conditions.
    pub preload_steps: usize,
}

/// Fill-reducing ordering of the node graph for the Cholesky factorization.
///
/// On the plate-with-hole meshes (n = 64, 1 thread) the nested dissection gives 25 % fewer
/// factor flops for Q9/Q4 than AMD (7.9e9 against 10.5e9) but a numeric factorization only
/// ~6 % faster (its large separator fronts run no faster in faer's supernodal kernel than
/// AMD's smaller ones), 7 % more flops for T6/T3, and costs ~0.15 s more to compute
/// (`ordering::BlockGraph::nested_dissection`), so it gains nothing in total. The split
/// (the top-level separator, each part ordered by AMD and factorized by itself, both at once
/// on two threads: [`schur`]) is what the default takes for large systems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FillOrdering {
    /// [`Self::Split`] from [`SPLIT_MIN_DOFS`] free DOFs on, [`Self::Amd`] below.
    #[default]
    Auto,
    /// Approximate minimum degree on the node graph.
    Amd,
    /// Geometric nested dissection of the node graph, AMD on its leaves.
    NestedDissection,
    /// The top-level separator of the nested dissection, AMD on both parts, the two parts
    /// factorized independently and the separator's Schur complement densely.
    Split,
}

/// Free DOFs from which [`FillOrdering::Auto`] splits the factorization. Measured on the hole
/// meshes on 2 threads (medians of 21–41 repeats): at 3.7k DOFs the split and AMD take the same
/// time (9.5 ms), at 14k the split is faster (Q9/Q4 38–42 ms against 44–46, T6/T3 35 against
/// 49).
pub const SPLIT_MIN_DOFS: usize = 10_000;

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            max_iterations: 25,
            tol_residual: 1e-9,
            tol_increment: 1e-8,
            max_cutbacks: 8,
            max_steps: 10_000,
            preload_steps: 1,
        }
    }
}

/// What one converged load step did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepReport {
    pub step: usize,
    pub load_factor: f64,
    /// Factor of the constant conditions (1 once the preload phase is done).
    pub preload: f64,
    pub iterations: usize,
    /// Relative residual norm after each assembly of the converged attempt.
    pub residuals: Vec<f64>,
    /// Relative correction norms of the converged attempt.
    pub increments: Vec<f64>,
    /// Cut-backs before this step converged.
    pub cutbacks: usize,
    /// How the step was controlled: "newton" (load factor), "preload", "arc-length"
    /// (Crisfield) or "dissipation".
    pub control: &'static str,
    /// Energy dissipated in the step, ½ (f₀ᵀu₁ − f₁ᵀu₀) (path-following steps of materials
    /// with secant unloading).
    pub dissipated: Option<f64>,
    /// Converged on the retry with the material's path-following evaluation
    /// ([`crate::material::Material::set_path_following`]) after an attempt whose residuals
    /// stalled or repeated with a period of two to four (or, in a re-equilibration, that met a
    /// point it could not evaluate).
    pub path_following: bool,
}

impl StepReport {
    pub(crate) fn new(step: usize, load_factor: f64, preload: f64, control: &'static str) -> Self {
        StepReport {
            step,
            load_factor,
            preload,
            iterations: 0,
            residuals: Vec::new(),
            increments: Vec::new(),
            cutbacks: 0,
            control,
            dissipated: None,
            path_following: false,
        }
    }
}

/// Why one attempt at a step failed (it is then cut back).
#[derive(Debug, Clone)]
pub(crate) struct AttemptFailure {
    pub what: String,
    pub gp: Option<GaussPointId>,
    /// No smaller increment can succeed: the failure lies in the converged state itself (its
    /// tangent is singular), which every cut-back starts from again. The stepping loops then
    /// stop at once instead of repeating the same failure `max_cutbacks` times.
    pub hopeless: bool,
}

impl AttemptFailure {
    /// The cut-back loops' error: the failure `f` of the step `when`, after `cut` attempts.
    pub(crate) fn into_error(self, cut: usize, when: String) -> FemError {
        let what = if self.hopeless {
            format!(
                "{} (no cut-back tried: every one would start from the same state)",
                self.what
            )
        } else {
            format!("{} after {} cut-backs", self.what, cut - 1)
        };
        FemError::Numerical {
            what,
            location: self.location(),
            when,
        }
    }

    /// Where the attempt failed: the Gauss point (element id, point, position) or the global
    /// system.
    pub(crate) fn location(&self) -> String {
        match self.gp {
            Some(g) => format!(
                "element {} Gauss point {} at ({:.4e}, {:.4e})",
                g.element_id, g.point, g.x[0], g.x[1]
            ),
            None => "global system".into(),
        }
    }
}

impl From<GaussFailure> for AttemptFailure {
    fn from(g: GaussFailure) -> Self {
        AttemptFailure {
            hopeless: false,
            what: format!("material failure: {}", g.message),
            gp: Some(g.gp),
        }
    }
}

/// A converged state of a [`Solver`] ([`Solver::checkpoint`], [`Solver::restore`]).
#[derive(Clone)]
pub struct Checkpoint<S> {
    committed: Vec<S>,
    u: Vec<f64>,
    lambda: f64,
    preload: f64,
    steps: usize,
    f_int: Vec<f64>,
    energy: f64,
}

/// Solver state over a load path.
pub struct Solver<'a, M: Material> {
    pub model: &'a Model,
    pub material: &'a M,
    pub options: SolverOptions,
    pub committed: Vec<M::State>,
    pub(crate) trial: Vec<M::State>,
    /// Converged full DOF vector.
    pub u: Vec<f64>,
    /// Converged load factor.
    pub lambda: f64,
    /// Factor of the constant (not λ-scaled) conditions at the converged state: 0 before the
    /// preload phase, 1 after it (always 1 if there are none).
    pub preload: f64,
    pub(crate) lin: LinearSolver,
    pub(crate) asm: Assembled,
    /// Wall time of the sparsity pattern and the element scatter maps (s).
    pub pattern_s: f64,
    /// Factorization valid for the current tangent (linear materials keep it).
    pub(crate) factor_valid: bool,
    pub reports: Vec<StepReport>,
    /// Internal forces at the converged state (all DOFs; reactions at prescribed DOFs).
    pub f_int: Vec<f64>,
    /// Stored energy at the converged state.
    pub energy: f64,
    /// `asm` holds the assembly (with the tangent) at `u` from the committed history, done by
    /// the singularity checks of [`Solver::new`]: the first [`Solver::assemble_at`] at the
    /// same `u` reuses it instead of repeating it.
    pub(crate) fresh_assembly: bool,
    /// Let a Newton attempt go past `max_iterations` while it converges steadily (set by
    /// [`Solver::reequilibrate`], which cannot cut back; [`STEADY_EXTENSION`]).
    pub(crate) steady_extension: bool,
    /// Called after every residual of a Newton attempt (progress display of long steps).
    pub on_iteration: Option<&'a (dyn Fn(Iteration) + Sync)>,
    /// The iterate at which the last Newton attempt stopped without converging (for
    /// [`Solver::with_tangent_diagnosis`]); `None` after a success or a material failure.
    pub(crate) failed_iterate: Option<Vec<f64>>,
    /// The iterate before it, when the attempt ran out of iterations.
    pub(crate) failed_previous: Option<Vec<f64>>,
    /// The period (1: a stall) with which the residuals of the last attempt repeated when it
    /// ran out of iterations ([`newton::residual_cycle`]).
    pub(crate) failed_cycle: Option<usize>,
    /// Attempts retried with the material's path-following evaluation
    /// ([`Material::set_path_following`]; [`StepReport::path_following`] says when), and how
    /// many of them converged.
    pub path_following_retries: usize,
    pub path_following_successes: usize,
}

/// Below this ratio of [`crate::material::Response::weakest_mode`] a failure report says the
/// material tangent has (almost) no stiffness in a mode: a dozen digits above round-off, far
/// below any sound law (a plane-strain isotropic law gives 1 − 2ν, 0.4 at ν = 0.3; only one
/// within 1e-6 of incompressibility reads as one that has lost a mode).
pub const LOST_STIFFNESS_RATIO: f64 = 1e-6;

/// How far past `max_iterations` a steadily converging re-equilibration may go (a multiple of
/// the cap; [`Solver::reequilibrate`]): near a limit point the tangent is nearly singular and
/// Newton converges only linearly, and a re-equilibration cannot cut back.
pub const STEADY_EXTENSION: usize = 4;

/// One Newton iteration of an attempt at a load step, for [`Solver::on_iteration`].
#[derive(Debug, Clone, Copy)]
pub struct Iteration {
    /// The load step being attempted (1-based) and its target load factor.
    pub step: usize,
    pub load_factor: f64,
    /// The iteration (0: the residual after the predictor) and its relative residual.
    pub iteration: usize,
    pub residual: f64,
}

impl<'a, M: Material> Solver<'a, M> {
    /// Prepares the solver: initial history, symbolic factorization, and the checks that the
    /// constraints remove every rigid mode and that no free DOF lacks stiffness. A free rigid
    /// mode is an input error naming it.
    pub fn new(
        model: &'a Model,
        material: &'a M,
        options: SolverOptions,
    ) -> Result<Self, FemError> {
        Self::with_ordering(model, material, options, FillOrdering::default())
    }

    /// [`Self::new`] with the fill-reducing `ordering` of the Cholesky factorization.
    pub fn with_ordering(
        model: &'a Model,
        material: &'a M,
        options: SolverOptions,
        ordering: FillOrdering,
    ) -> Result<Self, FemError> {
        if material.formulation() != model.formulation {
            return Err(FemError::Input(format!(
                "the material is {:?} but the model was built for {:?}",
                material.formulation(),
                model.formulation
            )));
        }
        let ngp = model.rule.len();
        let mut committed = Vec::with_capacity(model.n_gauss());
        for (k, e) in model.elements.iter().enumerate() {
            for q in 0..ngp {
                committed.push(material.initial_state(&GaussPointId {
                    element: k,
                    element_id: e.id,
                    point: q,
                    index: k * ngp + q,
                    x: [0.0; 2],
                }));
            }
        }
        let trial = committed.clone();
        // The fill-reducing ordering works on nodes (the DOFs of a node share their sparsity);
        // element DOFs form one block per element.
        let nn = model.nodes.len();
        let mut block = vec![0usize; model.n_free];
        for (d, f) in model.free.iter().enumerate() {
            if let Some(i) = f {
                block[*i] = match model.dofs.owner[d] {
                    assembly::DofOwner::Node { node, .. } => node,
                    assembly::DofOwner::Element { element, .. } => nn + element,
                };
            }
        }
        // Compact the block ids to 0..n_blocks (nodes without free DOFs leave gaps).
        let mut id = vec![usize::MAX; nn + model.elements.len()];
        let mut nb = 0;
        for b in block.iter_mut() {
            if id[*b] == usize::MAX {
                id[*b] = nb;
                nb += 1;
            }
            *b = id[*b];
        }
        // Block coordinates for the nested dissection: the node, or the element centroid.
        let mut bx = vec![[0.0; 2]; nb];
        for (d, f) in model.free.iter().enumerate() {
            if let Some(i) = f {
                bx[block[*i]] = match model.dofs.owner[d] {
                    assembly::DofOwner::Node { node, .. } => model.nodes[node],
                    assembly::DofOwner::Element { element, .. } => {
                        let e = &model.elements[element].nodes;
                        let mut c = [0.0; 2];
                        for &n in e {
                            c[0] += model.nodes[n][0] / e.len() as f64;
                            c[1] += model.nodes[n][1] / e.len() as f64;
                        }
                        c
                    }
                };
            }
        }
        // A multiplier field makes the system indefinite: LU with pivoting.
        let cholesky = material.symmetric_tangent() && !model.is_saddle_point();
        let t_pattern = std::time::Instant::now();
        let (pattern, lin, pattern_s) = if cholesky {
            // The elimination order from the node graph of the element cliques, then the
            // pattern as the lower triangle in that order (`assembly::Storage::Lower`).
            let t0 = std::time::Instant::now();
            let mut cp = Vec::with_capacity(model.elements.len() + 1);
            let mut ci = Vec::with_capacity(model.elements.len() * model.nd());
            cp.push(0);
            for e in &model.elements {
                ci.extend(e.dofs.iter().filter_map(|&d| model.free[d]));
                cp.push(ci.len());
            }
            let g = ordering::BlockGraph::from_cliques(&block, &cp, &ci);
            let fail = |e| FemError::Input(format!("fill-reducing ordering: {e:?}"));
            let ordering = match ordering {
                FillOrdering::Auto if model.n_free >= SPLIT_MIN_DOFS => FillOrdering::Split,
                FillOrdering::Auto => FillOrdering::Amd,
                o => o,
            };
            let (order, split) = match ordering {
                FillOrdering::Split => match g.bisection(&bx, usize::MAX).map_err(fail)? {
                    Some(b) => {
                        // The parts' DOFs: the unknowns of their blocks.
                        let dofs = |blocks: &[usize]| -> usize {
                            blocks.iter().map(|&b| g.start[b + 1] - g.start[b]).sum()
                        };
                        let n_a = dofs(&b.order[..b.n_a]);
                        let n_b = dofs(&b.order[b.n_a..b.n_a + b.n_b]);
                        (b.order, Some((n_a, n_b)))
                    }
                    None => (g.amd().map_err(fail)?, None),
                },
                FillOrdering::NestedDissection => (
                    g.nested_dissection(&bx, linear::ND_LEAF).map_err(fail)?,
                    None,
                ),
                _ => (g.amd().map_err(fail)?, None),
            };
            let (fwd, inv) = g.expand(&order);
            let ordering_s = t0.elapsed().as_secs_f64();
            let t1 = std::time::Instant::now();
            let pattern = Pattern::new(model, Some(&fwd));
            let pattern_s = t1.elapsed().as_secs_f64();
            let lin = LinearSolver::cholesky_ordered(
                &pattern.col_ptr,
                &pattern.row_idx,
                inv,
                ordering_s,
                split,
            )
            .map_err(|e| FemError::Input(e.0))?;
            (pattern, lin, pattern_s)
        } else {
            let pattern = Pattern::new(model, None);
            let pattern_s = t_pattern.elapsed().as_secs_f64();
            let lin = LinearSolver::with_ordering(
                model.n_free,
                &pattern.col_ptr,
                &pattern.row_idx,
                false,
                Ordering::Amd,
            )
            .map_err(|e| FemError::Input(e.0))?;
            (pattern, lin, pattern_s)
        };
        let mut s = Solver {
            model,
            material,
            options,
            committed,
            trial,
            u: vec![0.0; model.dofs.n_dofs],
            lambda: 0.0,
            preload: if model.has_constant_part() { 0.0 } else { 1.0 },
            lin,
            asm: Assembled::with_pattern(model, pattern),
            pattern_s,
            factor_valid: false,
            reports: Vec::new(),
            f_int: vec![0.0; model.dofs.n_dofs],
            energy: 0.0,
            fresh_assembly: false,
            steady_extension: false,
            failed_iterate: None,
            failed_previous: None,
            failed_cycle: None,
            path_following_retries: 0,
            path_following_successes: 0,
            on_iteration: None,
        };
        // One assembly at the unloaded state serves both checks (the mode Gram matrix is
        // accumulated from the same element tangents) and the first Newton predictor.
        let cand = model.rigid_candidates();
        let mut modes: Vec<Vec<f64>> = cand.iter().map(|c| c.1.clone()).collect();
        // A uniform stretch u_x = (x − x_c)/ext as the energy scale of a deformation mode
        // (the rotation candidate's y-row holds (x − x_c)/ext).
        let mut stretch = vec![0.0; model.dofs.n_dofs];
        for d in model.dofs.u.iter().flatten() {
            stretch[d[0]] = modes[2][d[1]];
        }
        modes.push(stretch);
        let g = assembly::assemble_with_modes(
            model,
            material,
            &s.u,
            &s.committed,
            &mut s.trial,
            true,
            &modes,
            &mut s.asm,
        )
        .map_err(|f| FemError::Input(format!("material at the unloaded state: {}", f.message)))?;
        modes.pop();
        s.check_rigid_modes(&cand, &modes, &g)?;
        s.check_stiffness()?;
        s.fresh_assembly = true;
        Ok(s)
    }

    /// Refuses a system in which a rigid mode (translation, rotation, constant φ when μ_c = 0)
    /// is not removed by the prescribed DOFs: `g` is the energy Gram matrix of the candidates
    /// `modes` (named in `cand`) plus, last, a uniform stretch as the energy scale.
    fn check_rigid_modes(
        &self,
        cand: &[(&'static str, Vec<f64>)],
        modes: &[Vec<f64>],
        g: &[Vec<f64>],
    ) -> Result<(), FemError> {
        let k = modes.len();
        let scale = g[k][k].max(1e-300);
        let gm = DMatrix::from_fn(k, k, |i, j| g[i][j]);
        let norm2: Vec<f64> = modes
            .iter()
            .map(|m| m.iter().map(|x| x * x).sum())
            .collect();
        let eig = gm.clone().symmetric_eigen();
        let mut free_modes = Vec::new();
        for (i, &ev) in eig.eigenvalues.iter().enumerate() {
            if ev.abs() > 1e-10 * scale {
                continue;
            }
            // A zero-energy mode: is it blocked by the prescribed DOFs?
            let z = eig.eigenvectors.column(i);
            let mut blocked = 0.0;
            let mut total = 0.0;
            let mut v = vec![0.0; self.model.dofs.n_dofs];
            for (a, m) in modes.iter().enumerate() {
                for (vi, mi) in v.iter_mut().zip(m) {
                    *vi += z[a] * mi;
                }
            }
            for x in &v {
                total += x * x;
            }
            for p in &self.model.prescribed {
                blocked += v[p.dof] * v[p.dof];
            }
            if blocked <= 1e-12 * total {
                free_modes.push(describe_mode(
                    cand,
                    &z.iter().cloned().collect::<Vec<_>>(),
                    &norm2,
                ));
            }
        }
        // Several zero modes may be blocked only in combination: check the rank of their
        // restriction to the prescribed DOFs.
        let zero: Vec<usize> = (0..k)
            .filter(|&i| eig.eigenvalues[i].abs() <= 1e-10 * scale)
            .collect();
        if free_modes.is_empty() && zero.len() > 1 {
            let vs: Vec<Vec<f64>> = zero
                .iter()
                .map(|&i| {
                    let z = eig.eigenvectors.column(i);
                    self.model
                        .prescribed
                        .iter()
                        .map(|p| (0..k).map(|a| z[a] * modes[a][p.dof]).sum())
                        .collect()
                })
                .collect();
            let r = vs.len();
            let c = DMatrix::from_fn(r, r, |i, j| {
                vs[i].iter().zip(&vs[j]).map(|(a, b)| a * b).sum::<f64>()
            });
            let ce = c.clone().symmetric_eigen();
            let cmax = ce
                .eigenvalues
                .iter()
                .cloned()
                .fold(0.0, f64::max)
                .max(1e-300);
            for (i, &ev) in ce.eigenvalues.iter().enumerate() {
                if ev <= 1e-12 * cmax {
                    let w = ce.eigenvectors.column(i);
                    let mut z = vec![0.0; k];
                    for (j, &zi) in zero.iter().enumerate() {
                        let col = eig.eigenvectors.column(zi);
                        for a in 0..k {
                            z[a] += w[j] * col[a];
                        }
                    }
                    free_modes.push(describe_mode(cand, &z, &norm2));
                }
            }
        }
        if !free_modes.is_empty() {
            return Err(FemError::Input(format!(
                "singular system: the boundary conditions leave the rigid mode(s) {} free; prescribe them (e.g. fix ux/uy on a group{})",
                free_modes.join(" and "),
                if self.model.formulation == crate::material::Formulation::Micropolar {
                    ", or phi where μ_c = 0"
                } else {
                    ""
                }
            )));
        }
        Ok(())
    }

    /// Refuses free DOFs without stiffness (e.g. φ with N = 0 and l_b = 0), from the tangent
    /// of the last assembly.
    fn check_stiffness(&self) -> Result<(), FemError> {
        let p = &self.asm.pattern;
        let scale = self.asm.diag_scale.max(1e-300);
        for (dof, j) in self.model.free.iter().enumerate() {
            // Multipliers have no stiffness of their own (zero diagonal by construction).
            let Some(j) = *j else { continue };
            if self.model.dofs.is_multiplier(dof) {
                continue;
            }
            let d = p.diagonal(j).map_or(0.0, |k| self.asm.k_values[k]);
            if d.abs() <= 1e-13 * scale {
                let (node, comp) = self.describe_dof(dof);
                return Err(FemError::Input(format!(
                    "singular system: {comp} at node {node} has no stiffness (a microrotation needs N > 0 or l_b > 0, a relaxed gradient l > 0, or a prescribed value)"
                )));
            }
        }
        Ok(())
    }

    /// The linear solver of the tangent, with its factorization counts and timings.
    pub fn linear_solver(&self) -> &LinearSolver {
        &self.lin
    }

    /// (node id, component name) of a DOF (element id for a multiplier).
    pub fn describe_dof(&self, dof: usize) -> (usize, String) {
        let m = self.model;
        let ids: Vec<usize> = m.elements.iter().map(|e| e.id).collect();
        m.dofs.describe(dof, &m.mesh, &ids)
    }

    /// Reactions summed over each group with prescribed DOFs: (group, Σ R_x, Σ R_y, Σ moment
    /// R_φ), R = f_int − λ f_ref − f_fixed at the prescribed DOFs of the converged state.
    pub fn reactions(&self) -> Vec<(String, [f64; 3])> {
        let m = self.model;
        let mut comp = vec![3usize; m.dofs.n_dofs];
        for d in m.dofs.u.iter().flatten() {
            comp[d[0]] = 0;
            comp[d[1]] = 1;
        }
        for d in m.dofs.phi.iter().flatten() {
            comp[*d] = 2;
        }
        m.reaction_groups
            .iter()
            .map(|(g, dofs)| {
                let mut r = [0.0; 3];
                for &d in dofs {
                    if comp[d] < 3 {
                        r[comp[d]] +=
                            self.f_int[d] - self.lambda * m.f_ref[d] - self.preload * m.f_fixed[d];
                    }
                }
                (g.clone(), r)
            })
            .collect()
    }

    /// The reaction sum of one group.
    pub fn reaction(&self, group: &str) -> Option<[f64; 3]> {
        self.reactions()
            .into_iter()
            .find(|(g, _)| g == group)
            .map(|(_, r)| r)
    }

    /// Free part of the full vector `u`.
    pub(crate) fn free_part(&self, u: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; self.model.n_free];
        for (d, f) in self.model.free.iter().enumerate() {
            if let Some(i) = f {
                v[*i] = u[d];
            }
        }
        v
    }

    /// Accepts the trial state: history swap, converged vectors.
    /// The converged state (history, DOFs, load factors, step reports, internal forces and
    /// energy), for [`Self::restore`].
    pub fn checkpoint(&self) -> Checkpoint<M::State> {
        Checkpoint {
            committed: self.committed.clone(),
            u: self.u.clone(),
            lambda: self.lambda,
            preload: self.preload,
            steps: self.reports.len(),
            f_int: self.f_int.clone(),
            energy: self.energy,
        }
    }

    /// Returns to a [`Self::checkpoint`] of this solver: the converged state is the
    /// checkpoint's bit for bit, the steps taken since are dropped from the reports, and the
    /// assembly and factorization held for the later state are discarded.
    pub fn restore(&mut self, c: Checkpoint<M::State>) {
        self.committed = c.committed;
        self.u = c.u;
        self.lambda = c.lambda;
        self.preload = c.preload;
        self.reports.truncate(c.steps);
        self.f_int = c.f_int;
        self.energy = c.energy;
        self.factor_valid = false;
        self.fresh_assembly = false;
    }

    pub(crate) fn commit(&mut self, u: Vec<f64>, lambda: f64) {
        std::mem::swap(&mut self.committed, &mut self.trial);
        self.u = u;
        self.lambda = lambda;
        self.f_int.copy_from_slice(&self.asm.f_int);
        self.energy = self.asm.energy;
    }

    /// Residual on free DOFs at load factor λ from the last assembly; returns its norm and the
    /// force scale.
    pub(crate) fn residual(&self, lambda: f64, r: &mut [f64]) -> (f64, f64) {
        let m = self.model;
        let mut n2 = 0.0;
        let mut fext2 = 0.0;
        for (d, f) in m.free.iter().enumerate() {
            if let Some(i) = f {
                let fe = lambda * m.f_ref[d] + self.preload * m.f_fixed[d];
                r[*i] = self.asm.f_int[d] - fe;
                n2 += r[*i] * r[*i];
                fext2 += fe * fe;
            }
        }
        let fint2: f64 = self.asm.f_int.iter().map(|x| x * x).sum();
        (n2.sqrt(), fext2.sqrt().max(fint2.sqrt()).max(1e-300))
    }

    /// Assembles at `u` (tangent if needed and not reusable).
    pub(crate) fn assemble_at(&mut self, u: &[f64], with_k: bool) -> Result<(), AttemptFailure> {
        // The checks' assembly is at `self.u` from `committed` with the tangent: the same
        // result, bitwise, as assembling again (unless `u` differs).
        if std::mem::take(&mut self.fresh_assembly) && u == self.u.as_slice() {
            return Ok(());
        }
        assembly::assemble(
            self.model,
            self.material,
            u,
            &self.committed,
            &mut self.trial,
            with_k,
            &mut self.asm,
        )?;
        Ok(())
    }

    /// Factorizes the last assembled tangent unless the existing factorization still holds.
    pub(crate) fn factorize(&mut self) -> Result<(), AttemptFailure> {
        if self.factor_valid && self.material.is_linear() {
            return Ok(());
        }
        let p = &self.asm.pattern;
        self.lin
            .factorize(&p.col_ptr, &p.row_idx, &self.asm.k_values)
            .map_err(|e| AttemptFailure {
                hopeless: false,
                what: e.0,
                gp: None,
            })?;
        self.factor_valid = true;
        Ok(())
    }

    /// Whether the next assembly must produce the tangent.
    pub(crate) fn need_tangent(&self) -> bool {
        !(self.factor_valid && self.material.is_linear())
    }

    /// Calls `f` with every Gauss point of the converged state whose geometry evaluates: the
    /// point, its data and its kinematics at `u` (in element and quadrature order, the index
    /// of the history vectors).
    fn for_each_point(
        &self,
        f: impl FnMut(&GaussPointId, &crate::element::PointData, &Kinematics),
    ) {
        self.for_each_point_at(&self.u, f);
    }

    /// [`Self::for_each_point`] with the kinematics at the DOF vector `u` instead.
    fn for_each_point_at(
        &self,
        u: &[f64],
        mut f: impl FnMut(&GaussPointId, &crate::element::PointData, &Kinematics),
    ) {
        let m = self.model;
        let ngp = m.rule.len();
        let mut ue = vec![0.0; m.nd()];
        for (k, e) in m.elements.iter().enumerate() {
            let xs: Vec<[f64; 2]> = e.nodes.iter().map(|&n| m.nodes[n]).collect();
            let scale = crate::element::size_scale(&xs);
            let bbar = assembly::bbar_operator(m, k, &xs);
            for (o, &d) in ue.iter_mut().zip(&e.dofs) {
                *o = u[d];
            }
            for q in 0..ngp {
                let Ok(pd) =
                    crate::element::eval_point(&m.etype, &xs, m.rule.points[q], e.id, scale)
                else {
                    continue;
                };
                let gp = GaussPointId {
                    element: k,
                    element_id: e.id,
                    point: q,
                    index: k * ngp + q,
                    x: pd.x,
                };
                let kin = assembly::kinematics(m, &pd, &ue, bbar.as_ref());
                f(&gp, &pd, &kin);
            }
        }
    }

    /// Adds to a failed attempt that names no Gauss point whether the material has lost its
    /// stiffness where Newton stopped: every point is evaluated at that iterate (from the
    /// committed history, in parallel, without touching the solver's state) and the report
    /// gives the weakest tangent ([`crate::material::Response::weakest_mode`]), where it is,
    /// and how many points fall below [`LOST_STIFFNESS_RATIO`]. A singular global tangent
    /// whose points are all regular points to the structure (a mechanism, a free mode) instead.
    /// An attempt that ran out of iterations also gets where its last step's linearization
    /// failed ([`Self::linearization_mismatch`]).
    pub(crate) fn with_tangent_diagnosis(&mut self, mut f: AttemptFailure) -> AttemptFailure {
        let Some(u) = self.failed_iterate.take() else {
            return f;
        };
        if f.gp.is_some() || u.iter().any(|x| !x.is_finite()) {
            return f;
        }
        let mut points = Vec::with_capacity(self.model.n_gauss());
        self.for_each_point_at(&u, |gp, _, kin| points.push((*gp, *kin)));
        let formulation = self.material.formulation();
        let modes: Vec<_> = {
            use rayon::prelude::*;
            points
                .par_iter()
                .map(|(gp, kin)| {
                    let mut trial = self.committed[gp.index].clone();
                    self.material
                        .evaluate(gp, kin, &self.committed[gp.index], &mut trial)
                        .ok()
                        .map(|r| r.weakest_mode(formulation))
                })
                .collect()
        };
        let failed = modes.iter().filter(|m| m.is_none()).count();
        // The first weakest point in element order, so that the report is the same on any
        // thread count; NaN (a non-finite tangent) counts as weakest.
        let key = |r: f64| if r.is_nan() { -1.0 } else { r };
        let mut weakest: Option<(usize, crate::material::WeakestMode)> = None;
        let mut lost = 0;
        for (i, m) in modes.iter().enumerate() {
            let Some(m) = m else { continue };
            if m.ratio.is_nan() || m.ratio <= LOST_STIFFNESS_RATIO {
                lost += 1;
            }
            if weakest.is_none_or(|(_, w)| key(m.ratio) < key(w.ratio)) {
                weakest = Some((i, *m));
            }
        }
        let Some((i, w)) = weakest else {
            f.what += &format!(
                "; at the last iterate none of the {} Gauss points could be evaluated",
                points.len()
            );
            return f;
        };
        let g = points[i].0;
        let at = format!(
            "element {} Gauss point {} at ({:.4e}, {:.4e}): {:.1e} (mostly {})",
            g.element_id, g.point, g.x[0], g.x[1], w.ratio, w.component
        );
        f.what += &if lost > 0 {
            format!(
                "; at the last iterate the material has lost its stiffness in some mode at {} of \
                 {} Gauss points (scaled tangent's smallest/largest singular value below {:.0e}; \
                 the weakest: {})",
                lost,
                points.len(),
                LOST_STIFFNESS_RATIO,
                at
            )
        } else {
            format!(
                "; at the last iterate every material tangent keeps its stiffness (the weakest, \
                 scaled tangent's smallest/largest singular value: {at})"
            )
        };
        if failed > 0 {
            f.what += &format!(" ({failed} points could not be evaluated there)");
        }
        if let Some(prev) = self.failed_previous.take()
            && let Some(text) = self.linearization_mismatch(&prev, &u)
        {
            f.what += &text;
        }
        f
    }

    /// Where Newton's linearization failed between its last two iterates `a` and `b` (the step
    /// a → b solved K(a) δ = −R(a)): for every point, the work of the stress's departure from
    /// its linear prediction, |(s(b) − s(a) − C(a) Δe) · Δe| dA (the work weights of the
    /// formulation), and the report names the point with the largest share and how many points
    /// hold nine tenths of the total. A share concentrated in a few points is a local
    /// non-smoothness (an RVE switching contacts, a bond at its threshold) that a residual
    /// repeating with a short period points to; a spread one is a global nonlinearity.
    fn linearization_mismatch(&self, a: &[f64], b: &[f64]) -> Option<String> {
        if a.iter().chain(b).any(|x| !x.is_finite()) {
            return None;
        }
        let m = self.model;
        let collect = |u: &[f64]| {
            let mut out = Vec::with_capacity(m.n_gauss());
            self.for_each_point_at(u, |gp, pd, kin| {
                out.push((*gp, *kin, m.rule.weights[gp.point] * pd.det_j))
            });
            out
        };
        let (pa, pb) = (collect(a), collect(b));
        if pa.len() != pb.len() || pa.is_empty() {
            return None;
        }
        let w = self.material.formulation().work_weights();
        let shares: Vec<Option<f64>> = {
            use rayon::prelude::*;
            pa.par_iter()
                .zip(&pb)
                .map(|((gp, ka, area), (_, kb, _))| {
                    let c = &self.committed[gp.index];
                    let mut trial = c.clone();
                    let ra = self.material.evaluate(gp, ka, c, &mut trial).ok()?;
                    let rb = self.material.evaluate(gp, kb, c, &mut trial).ok()?;
                    let (mut ea, mut eb) = ([0.0; MAX_STRAIN], [0.0; MAX_STRAIN]);
                    let n = ka.strain(&mut ea);
                    kb.strain(&mut eb);
                    let mut work = 0.0;
                    for i in 0..n {
                        let de_i = eb[i] - ea[i];
                        let lin: f64 = (0..n).map(|j| ra.c(i, j) * (eb[j] - ea[j])).sum();
                        work += w[i] * (rb.stress[i] - ra.stress[i] - lin) * de_i;
                    }
                    let d = work.abs() * area;
                    d.is_finite().then_some(d)
                })
                .collect()
        };
        let total: f64 = shares.iter().flatten().sum();
        if total.is_nan() || total <= 0.0 {
            return None;
        }
        let (worst, dmax) = shares
            .iter()
            .enumerate()
            .filter_map(|(i, d)| d.map(|d| (i, d)))
            .fold(
                (0, -1.0),
                |acc, (i, d)| if d > acc.1 { (i, d) } else { acc },
            );
        let mut sorted: Vec<f64> = shares.iter().flatten().copied().collect();
        sorted.sort_by(|x, y| y.total_cmp(x));
        let mut acc = 0.0;
        let mut holding = 0;
        for d in &sorted {
            acc += d;
            holding += 1;
            if acc >= 0.9 * total {
                break;
            }
        }
        let g = pa[worst].0;
        Some(format!(
            "; the linearization of the last Newton step failed most at element {} Gauss point {} \
             at ({:.4e}, {:.4e}), with {:.0} % of the points' work departing from the tangent's \
             prediction ({} of {} points hold 90 %)",
            g.element_id,
            g.point,
            g.x[0],
            g.x[1],
            100.0 * dmax / total,
            holding,
            shares.len()
        ))
    }

    /// Per-Gauss-point output at the converged state: positions, stress T (4), couple stress
    /// M (2) and the history scalars.
    pub fn gauss_output(&self) -> GaussOutput {
        let m = self.model;
        let mut out = GaussOutput {
            history_names: self.material.history_names(),
            ..Default::default()
        };
        let mut trial = self.committed.clone();
        self.for_each_point(|gp, pd, kin| {
            let i = gp.index;
            let Ok(r) = self
                .material
                .evaluate(gp, kin, &self.committed[i], &mut trial[i])
            else {
                return;
            };
            out.x.push(pd.x);
            out.element_id.push(gp.element_id);
            out.point.push(gp.point);
            out.area.push(m.rule.weights[gp.point] * pd.det_j);
            let t = r.t();
            out.stress
                .extend_from_slice(&[t[0][0], t[0][1], t[1][0], t[1][1]]);
            let mm = r.m();
            out.couple.extend_from_slice(&mm);
            if r.n == 10 {
                // Second gradient: Q and G = sym₂₃ ∇ψ (stored components).
                let mut e = [0.0; crate::material::MAX_STRAIN];
                kin.strain(&mut e);
                out.double_stress.extend_from_slice(&r.stress[4..10]);
                out.strain_gradient.extend_from_slice(&e[4..10]);
            }
            self.material
                .history_values(&self.committed[i], &mut out.history);
        });
        out
    }

    /// The localization indicator of every Gauss point at the converged state, in the order
    /// of [`Self::gauss_output`] ([`Self::localization_at`]); empty unless every point has one.
    pub fn localization(&self) -> Vec<crate::localization::Localization> {
        let mut out = Vec::with_capacity(self.model.n_gauss());
        let mut complete = true;
        self.for_each_point(|gp, _, kin| {
            if !complete {
                return;
            }
            match self.localization_at(gp, kin, &self.committed[gp.index]) {
                Some(l) => out.push(l),
                None => complete = false,
            }
        });
        if complete { out } else { Vec::new() }
    }

    /// The localization indicator ([`crate::localization::scan`]) of point `gp` at the
    /// kinematics `kin` of its `committed` state: its bifurcation tangent
    /// ([`Material::bifurcation_response`]) against its tangent at zero strain from its initial
    /// history (the elastic one); `None` where either is not available or the elastic one is
    /// not strongly elliptic.
    fn localization_at(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &M::State,
    ) -> Option<crate::localization::Localization> {
        let f = self.material.formulation();
        let zero = match f {
            Formulation::Classical => Kinematics::Classical { h: [[0.0; 2]; 2] },
            Formulation::Micropolar => Kinematics::Micropolar {
                h: [[0.0; 2]; 2],
                phi: 0.0,
                kappa: [0.0; 2],
            },
            Formulation::Gradient => Kinematics::Gradient {
                h: [[0.0; 2]; 2],
                g: [[[0.0; 2]; 2]; 2],
            },
        };
        let init = self.material.initial_state(gp);
        let mut scratch = init.clone();
        let elastic = self
            .material
            .evaluate(gp, &zero, &init, &mut scratch)
            .ok()?;
        let r = self
            .material
            .bifurcation_response(gp, kin, committed)
            .ok()?;
        crate::localization::scan(f, &r.tangent, &elastic.tangent).ok()
    }
}

/// Gauss-point fields for output.
#[derive(Debug, Clone, Default)]
pub struct GaussOutput {
    pub x: Vec<[f64; 2]>,
    /// The file's id of the element holding each point, and the point's index in it.
    pub element_id: Vec<usize>,
    pub point: Vec<usize>,
    /// Quadrature weight × det J of each point (its share of the area).
    pub area: Vec<f64>,
    /// T11, T12, T21, T22 per point.
    pub stress: Vec<f64>,
    /// M1, M2 per point.
    pub couple: Vec<f64>,
    /// Second gradient: Q111, Q112, Q122, Q211, Q212, Q222 per point (empty otherwise).
    pub double_stress: Vec<f64>,
    /// Second gradient: G111, G112, G122, G211, G212, G222 per point (empty otherwise).
    pub strain_gradient: Vec<f64>,
    pub history_names: Vec<&'static str>,
    /// History values, `history_names.len()` per point.
    pub history: Vec<f64>,
}

fn describe_mode(cand: &[(&'static str, Vec<f64>)], z: &[f64], _norm2: &[f64]) -> String {
    // Name the dominant candidates; a rotation with φ = θ (micropolar rigid rotation) shows
    // as rotation + microrotation.
    let zmax = z.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let parts: Vec<&str> = cand
        .iter()
        .zip(z)
        .filter(|(_, zi)| zi.abs() > 0.2 * zmax)
        .map(|(c, _)| c.0)
        .collect();
    let s = parts.join(" + ");
    match s.as_str() {
        "rotation + microrotation" => "rotation (u = θ e_z × x with φ = θ)".to_string(),
        "microrotation" => "constant microrotation φ (μ_c = 0 decouples φ)".to_string(),
        _ => s,
    }
}
