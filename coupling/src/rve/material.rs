//! The RVE as a `macro_fem::Material` of the micropolar or the second-gradient continuum, by
//! the RVE's order: micropolar RVEs take (H, φ̄, κ) and return (T, M) and the 6 × 6 tangent in
//! (ε̄, κ) (`tangent::reduce_micropolar`); gradient RVEs take (H, G) from a mixed gradient
//! element (G = sym ∇ψ) and return (T, Q) and the 10 × 10 tangent in macro_fem's stored
//! components, Q_ijk = ∂W/∂G_ijk (`tangent::reduce_gradient`). A mismatch of kinematics and
//! order is a material error.
//!
//! Each Gauss point owns one [`RveState`]: the DOFs of its RVE's particles, the broken bonds
//! and the kinematics it was last solved for (plus the output scalars of that solve). It is a
//! plain value: the macro solver's committed/trial vectors commit it on convergence and
//! restore it bitwise on rejection; [`Material::evaluate`] reads only the committed state and
//! overwrites the trial one (reusing its allocations). An evaluation is a deterministic
//! function of (committed state, kinematics), so a rejected and retried step ends in the same
//! state as one never tried, and the result does not depend on the thread that ran it.
//!
//! Realizations: one shared by all Gauss points (its linear response computed once and reused
//! by every intact point), or one per Gauss point drawn with the seed [`point_seed`]`(seed,
//! index)`. An optional [`Weakening`] scales the breaking thresholds of the points near a
//! position — the imperfection that selects one band.
//!
//! The counters (evaluations, linear ones, fallbacks, bond failures, and the time spent in
//! the stages of an FE² step) are statistics for the run's report and the benchmarks only;
//! they are atomics and never feed back into a result.

use super::tangent::{gradient_g, micropolar_g, reduce_gradient, reduce_micropolar};
use super::{Configuration, Order, Realization, RveResponse, RveSpec, SpecError, evaluate};
use macro_fem::localization::{Localization, scan};
use macro_fem::material::{
    Formulation, GaussPointId, Kinematics, MAX_STRAIN, Material, MaterialError, Response,
};
use micro_dem::statics::Breaking;
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Seed of the realization of Gauss point `index` (SplitMix64 of the scene seed and index).
pub fn point_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A spot of weaker RVEs: inside `radius` of `center` the breaking thresholds are multiplied
/// by `factor` (< 1 weakens).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weakening {
    pub center: [f64; 2],
    pub radius: f64,
    pub factor: f64,
}

impl Weakening {
    fn factor_at(&self, x: [f64; 2]) -> f64 {
        let r2 = (x[0] - self.center[0]).powi(2) + (x[1] - self.center[1]).powi(2);
        if r2 <= self.radius * self.radius {
            self.factor
        } else {
            1.0
        }
    }
}

/// The macro tangent of an RVE response in the formulation's variables (6 × 6 micropolar,
/// 10 × 10 second gradient; `tangent::reduce_micropolar`, `tangent::reduce_gradient`).
pub fn macro_tangent(order: Order, resp: &RveResponse) -> MacroTangent {
    match order {
        Order::Micropolar => {
            let mut c = [0.0; MAX_STRAIN * MAX_STRAIN];
            c[..36].copy_from_slice(&reduce_micropolar(&resp.sigma, &resp.tangent).1);
            MacroTangent(c)
        }
        Order::Gradient => MacroTangent(reduce_gradient(&resp.sigma, &resp.tangent).1),
    }
}

/// The macro tangent of the intact realization at zero kinematics (the implicit solve, or its
/// linear cache): the reference of the localization indicator. `None` where that solve fails
/// or its tangent had to be regularized (a mechanism, such as a granular RVE at rest).
pub fn elastic_tangent(real: &Realization, spec: &RveSpec) -> Option<MacroTangent> {
    let from = Configuration::virgin(real);
    let mut to = Configuration::virgin(real);
    let resp = evaluate(real, spec, None, &[0.0; 10], &from, &mut to).ok()?;
    if resp.regularized {
        return None;
    }
    let c = macro_tangent(real.order, &resp);
    c.0.iter().all(|x| x.is_finite()).then_some(c)
}

/// The output scalars of the last solve of a Gauss point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointOutput {
    /// (T11, T22, T12, T21, M1, M2).
    pub stress: [f64; 6],
    /// (ε̄11, ε̄22, ε̄12, ε̄21, κ1, κ2); for the gradient order (H11, H22, H12, H21, 0, 0).
    pub strain: [f64; 6],
    /// Gradient order: the double stress (Q111, Q112, Q122, Q211, Q212, Q222) in the macro
    /// convention (`tangent::reduce_gradient`) and the strain gradient (G111, G112, G122, G211,
    /// G212, G222); zero for the micropolar order.
    pub double_stress: [f64; 6],
    pub strain_gradient: [f64; 6],
    pub energy_density: f64,
    pub fluctuation_norm: f64,
    pub broken: usize,
    pub contacts: usize,
    /// Broken-bond fraction.
    pub damage: f64,
    /// Dynamic relaxation took over in the solve that produced this state.
    pub fallback: bool,
    /// Position of the Gauss point.
    pub x: [f64; 2],
    /// The macro tangent of the solve (row-major `n × n` of the formulation) — stale, like the
    /// stresses, after a break pass until the macro problem is re-equilibrated. Zero from
    /// [`RveMaterial::respond`] alone (a probe); [`Material::evaluate`] fills it.
    pub tangent: MacroTangent,
}

/// A macro tangent in a fixed-size buffer (6 × 6 or 10 × 10, row-major).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MacroTangent(pub [f64; MAX_STRAIN * MAX_STRAIN]);

impl Default for MacroTangent {
    fn default() -> Self {
        MacroTangent([0.0; MAX_STRAIN * MAX_STRAIN])
    }
}

/// The history of one Gauss point.
#[derive(Debug, Clone, PartialEq)]
pub struct RveState {
    pub config: Configuration,
    pub out: PointOutput,
    /// The macro response at `config.g`, while `config` is the Newton equilibrium that
    /// response came from (cleared when a break pass changes the configuration).
    pub cached: Option<CachedResponse>,
}

/// The macro stress, tangent and energy of a solved state ([`RveState::cached`]).
///
/// Evaluating a state again at its own kinematics — what a macro Newton step does first, at
/// the converged displacement — starts Newton at its own solution: the same configuration and
/// response come out, bitwise (the predictor adds an exactly zero affine increment, the first
/// residual is the one that passed the same test, the condensation is the same). The cache
/// returns them without the solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CachedResponse {
    pub g: [f64; 10],
    /// The macro stress vector and tangent (row-major `n × n`), `n` = 6 (micropolar) or 10
    /// (second gradient).
    pub n: usize,
    pub stress: [f64; MAX_STRAIN],
    pub tangent: [f64; MAX_STRAIN * MAX_STRAIN],
    pub energy_density: f64,
}

/// Run statistics.
#[derive(Debug, Default)]
pub struct Counters {
    pub evaluations: AtomicU64,
    pub linear: AtomicU64,
    pub fallbacks: AtomicU64,
    pub bond_failures: AtomicU64,
    pub failures: AtomicU64,
    /// Nanoseconds spent in RVE evaluations, summed over the threads (the parallel stage of
    /// a macro assembly).
    pub evaluation_ns: AtomicU64,
    /// Evaluations at a state's own kinematics answered from [`RveState::cached`].
    pub cached: AtomicU64,
    /// Evaluations followed along the path in substeps ([`super::evaluate_along`]), while the
    /// macro solver retried an attempt with `Material::set_path_following`.
    pub path_following: AtomicU64,
    /// Macro attempts retried that way.
    pub path_following_retries: AtomicU64,
    /// Wall nanoseconds of the FE² driver's stages (`crate::fe2::drive`): macro Newton
    /// solves (assembly with the RVE evaluations, factorization, solve, commit), break passes
    /// (parallel over the points), and the search for the next critical bond.
    pub macro_ns: AtomicU64,
    pub break_pass_ns: AtomicU64,
    pub critical_ns: AtomicU64,
    /// Per-task times of the parallel stages, kept only while recording is switched on
    /// ([`TaskTrace::record`]; benchmarks: the load balance a thread pool could reach at best).
    pub tasks: TaskTrace,
}

/// One task of a parallel stage: an RVE evaluation or one point's break pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskTime {
    pub stage: TaskStage,
    /// The Gauss point.
    pub index: usize,
    pub ns: u64,
}

/// Which parallel stage a [`TaskTime`] belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskStage {
    /// An RVE evaluation of a macro assembly ([`RveMaterial`] as a `Material`).
    Evaluation,
    /// One point of [`RveMaterial::break_pass`].
    BreakPass,
}

/// The recorder of [`TaskTime`]s: off unless switched on, and then one short lock per task.
#[derive(Debug, Default)]
pub struct TaskTrace {
    on: std::sync::atomic::AtomicBool,
    tasks: std::sync::Mutex<Vec<TaskTime>>,
}

impl TaskTrace {
    /// Starts (or stops) recording.
    pub fn record(&self, on: bool) {
        self.on.store(on, Ordering::Relaxed);
    }

    /// The tasks recorded so far, in completion order; clears the record.
    pub fn take(&self) -> Vec<TaskTime> {
        std::mem::take(&mut *self.tasks.lock().unwrap_or_else(|e| e.into_inner()))
    }

    fn push(&self, stage: TaskStage, index: usize, ns: u64) {
        if self.on.load(Ordering::Relaxed) {
            let mut t = self.tasks.lock().unwrap_or_else(|e| e.into_inner());
            t.push(TaskTime { stage, index, ns });
        }
    }
}

/// Nanoseconds since `t`, for the counters.
pub(crate) fn elapsed_ns(t: std::time::Instant) -> u64 {
    u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// When bonds break.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BreakingMode {
    /// Inside every evaluation (one event at a time at the trial kinematics): the response is
    /// the damaged one, but discontinuous in the kinematics, which a macro Newton iteration can
    /// cycle on.
    InSolve,
    /// Staggered: evaluations never break bonds; after a macro step converged the driver calls
    /// [`RveMaterial::break_pass`] on the committed states (each RVE breaks its critical bonds
    /// one event at a time at its converged kinematics) and re-equilibrates the macro problem at
    /// the same load, until no bond is critical — the quasi-static event-by-event scheme (the
    /// seed updates the beams after each time step, sect. 4.4) lifted to the macro scale.
    Staggered,
}

/// What one break pass did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BreakPass {
    /// Bonds broken over all points.
    pub bonds: usize,
    /// Points that broke at least one bond.
    pub points: usize,
    /// Points whose re-equilibration needed the dynamic-relaxation fallback.
    pub fallbacks: usize,
}

/// How the realizations are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Realizations {
    /// One RVE for every Gauss point.
    Shared,
    /// One per Gauss point (this many), seeded by its index.
    PerPoint(usize),
}

/// The RVE material (module docs).
#[derive(Debug)]
pub struct RveMaterial {
    pub spec: RveSpec,
    realizations: Vec<Arc<Realization>>,
    pub weakening: Option<Weakening>,
    pub breaking: BreakingMode,
    pub counters: Counters,
    /// The macro tangent of each intact realization at zero kinematics (the reference of the
    /// localization indicator, [`Self::localization`]); `None` where that solve fails.
    elastic: Vec<Option<MacroTangent>>,
    /// Solve along the path from the committed state ([`super::evaluate_along`]) rather than
    /// once from the affine predictor: switched by the macro solver for one retry
    /// (`Material::set_path_following`).
    path_following: std::sync::atomic::AtomicBool,
}

impl RveMaterial {
    /// Builds the realizations (in parallel, each from its own seed).
    pub fn new(
        spec: RveSpec,
        seed: u64,
        how: Realizations,
        weakening: Option<Weakening>,
    ) -> Result<Self, SpecError> {
        let realizations = match how {
            Realizations::Shared => vec![Arc::new(Realization::build(&spec, seed)?)],
            Realizations::PerPoint(n) => (0..n)
                .into_par_iter()
                .map(|k| Realization::build(&spec, point_seed(seed, k)).map(Arc::new))
                .collect::<Result<Vec<_>, _>>()?,
        };
        let elastic = realizations
            .par_iter()
            .map(|r| elastic_tangent(r, &spec))
            .collect();
        Ok(RveMaterial {
            spec,
            realizations,
            weakening,
            breaking: BreakingMode::Staggered,
            counters: Counters::default(),
            elastic,
            path_following: Default::default(),
        })
    }

    /// The localization indicator of a state's last solve ([`macro_fem::localization::scan`]):
    /// its macro tangent against the intact realization's. `None` where the intact RVE has no
    /// strongly elliptic, unregularized tangent (a granular RVE without contacts at rest) or
    /// the state's tangent is not finite. A damaged state's regularized floating particles
    /// are no such case: they add nothing to its condensed tangent.
    pub fn localization(&self, index: usize, state: &RveState) -> Option<Localization> {
        let reference = self.elastic[if self.elastic.len() == 1 { 0 } else { index }]?;
        scan(self.formulation(), &state.out.tangent.0, &reference.0).ok()
    }

    /// The realization of Gauss point `index`.
    pub fn realization(&self, index: usize) -> &Realization {
        let r = if self.realizations.len() == 1 {
            &self.realizations[0]
        } else {
            &self.realizations[index]
        };
        r.as_ref()
    }

    pub fn n_realizations(&self) -> usize {
        self.realizations.len()
    }

    /// The RVE's input `g` for the macro kinematics (H, φ̄, κ). The macro theory is
    /// geometrically linear: its stress and tangent are functions of the strain
    /// `e = (ε̄11, ε̄22, ε̄12, ε̄21, κ1, κ2)` with `ε̄12 = H12 + φ̄`, `ε̄21 = H21 − φ̄`
    /// ([`super::tangent`] module docs), and the 6 × 6 tangent is the sub-block of C₇ in the
    /// columns of `e` at `φ̄ = 0`. The RVE is therefore evaluated at `g(e)`, i.e. `φ̄ = 0` with
    /// `H`'s off-diagonal entries replaced by `ε̄12`, `ε̄21` (the RVE in the frame that turns
    /// with the microrotation): a function of `e` alone, whose 6 × 6 tangent is its exact
    /// derivative. Small-displacement beams alone would not need it (they see (H, φ̄) only
    /// through `e`), but two parts of the RVE do not: co-rotational beams, where the rigid
    /// rotation `H_skew = φ̄` enters at second order, and contacts, whose overlaps are those
    /// of the polygons turned exactly by their φ about centres moved by the linearized `H X`,
    /// so that `φ̄` with `H_skew` turns the contact forces with it (a first-order change of
    /// the order of the contact stress, `C₇ r ≠ 0` for the rigid rotation `r`). Given the
    /// kinematics as they are, the 6 × 6 tangent missed that dependence and the macro Newton
    /// converged linearly wherever contacts act (measured on the default scene: 175 load-step
    /// and 187 re-equilibration iterations, against 109 and 110 at `g(e)`; README, FE²).
    fn micropolar_input(&self, h: [[f64; 2]; 2], phi: f64, kappa: [f64; 2]) -> [f64; 10] {
        micropolar_g(
            [[h[0][0], h[0][1] + phi], [h[1][0] - phi, h[1][1]]],
            0.0,
            kappa,
        )
    }

    /// Drops the realizations' linear caches ([`super::tangent::linear_cache`]), so that every
    /// evaluation, intact RVEs included, runs the RVE solve: for tests and benchmarks that
    /// check the solve against the cached moduli. Returns false, changing nothing, while a
    /// realization is shared with another owner.
    pub fn drop_linear_cache(&mut self) -> bool {
        if self.realizations.iter().any(|r| Arc::strong_count(r) > 1) {
            return false;
        }
        for r in &mut self.realizations {
            match Arc::get_mut(r) {
                Some(r) => r.linear = None,
                None => return false,
            }
        }
        true
    }

    /// The breaking rule at position `x` (`None`: unbreakable bonds).
    pub fn rule_at(&self, x: [f64; 2]) -> Option<Breaking> {
        let base = match self.spec.cohesion {
            super::Cohesion::Beam { breaking, .. } => breaking?,
            super::Cohesion::Interface { .. } | super::Cohesion::None => return None,
        };
        let f = self.weakening.map_or(1.0, |w| w.factor_at(x));
        Some(base.scaled(f))
    }

    /// Evaluates Gauss point `gp` and returns the full RVE response (for probes and output).
    pub fn respond(
        &self,
        gp: &GaussPointId,
        g: &[f64; 10],
        committed: &RveState,
        trial: &mut RveState,
    ) -> Result<RveResponse, MaterialError> {
        let real = self.realization(gp.index);
        let rule = match self.breaking {
            BreakingMode::InSolve => self.rule_at(gp.x),
            BreakingMode::Staggered => None,
        };
        self.counters.evaluations.fetch_add(1, Ordering::Relaxed);
        trial.cached = None;
        let t0 = std::time::Instant::now();
        let resp = if self.path_following.load(Ordering::Relaxed) {
            self.counters.path_following.fetch_add(1, Ordering::Relaxed);
            super::evaluate_along(
                real,
                &self.spec,
                rule.as_ref(),
                g,
                &committed.config,
                &mut trial.config,
                super::PATH_SUBSTEPS,
            )
        } else {
            evaluate(
                real,
                &self.spec,
                rule.as_ref(),
                g,
                &committed.config,
                &mut trial.config,
            )
        }
        .inspect(|_| {
            let ns = elapsed_ns(t0);
            self.counters.evaluation_ns.fetch_add(ns, Ordering::Relaxed);
            self.counters
                .tasks
                .push(TaskStage::Evaluation, gp.index, ns);
        })
        .map_err(|e| {
            self.counters.failures.fetch_add(1, Ordering::Relaxed);
            MaterialError(format!("RVE (seed {}): {e}", real.seed))
        })?;
        if resp.linear {
            self.counters.linear.fetch_add(1, Ordering::Relaxed);
        }
        if resp.fallback {
            self.counters.fallbacks.fetch_add(1, Ordering::Relaxed);
        }
        self.counters
            .bond_failures
            .fetch_add(resp.events.len() as u64, Ordering::Relaxed);
        let nb = real.model.n_bonds().max(1);
        let (strain, double_stress, strain_gradient) = match real.order {
            Order::Micropolar => (
                [g[0], g[3], g[1] + g[4], g[2] - g[4], g[5], g[6]],
                [0.0; 6],
                [0.0; 6],
            ),
            Order::Gradient => {
                let (s, _) = reduce_gradient(&resp.sigma, &resp.tangent);
                let mut q = [0.0; 6];
                q.copy_from_slice(&s[4..]);
                let mut gv = [0.0; 6];
                gv.copy_from_slice(&g[4..]);
                ([g[0], g[3], g[1], g[2], 0.0, 0.0], q, gv)
            }
        };
        trial.out = PointOutput {
            stress: [
                resp.t[0][0],
                resp.t[1][1],
                resp.t[0][1],
                resp.t[1][0],
                resp.m[0],
                resp.m[1],
            ],
            strain,
            double_stress,
            strain_gradient,
            energy_density: resp.energy_density,
            fluctuation_norm: resp.fluctuation_norm,
            broken: resp.broken_total,
            contacts: resp.contacts,
            damage: resp.broken_total as f64 / nb as f64,
            fallback: resp.fallback,
            x: gp.x,
            tangent: MacroTangent::default(),
        };
        debug_assert!(resp.sigma.iter().all(|s| s.is_finite()));
        Ok(resp)
    }
}

impl RveMaterial {
    /// Breaks the critical bonds of every committed state at its converged kinematics, one event
    /// at a time with re-equilibration of the RVE ([`BreakingMode::Staggered`]); the points in
    /// parallel (each independent, so the result does not depend on the thread count). The
    /// states' output stresses are stale afterwards until the macro problem is re-equilibrated.
    pub fn break_pass(&self, states: &mut [RveState]) -> Result<BreakPass, MaterialError> {
        let t0 = std::time::Instant::now();
        // In tasks of at most four points: the few points that break bonds lie together in
        // the band, and rayon's adaptive ranges kept them in one thread's range (a pass of the
        // default scene on two threads: 1.34 → 1.04 ms, 1.7 ms on one).
        let results: Vec<Result<(usize, bool), MaterialError>> = states
            .par_iter_mut()
            .enumerate()
            .with_max_len(4)
            .map(|(k, st)| {
                let t = std::time::Instant::now();
                let r = self.break_point(k, st);
                self.counters
                    .tasks
                    .push(TaskStage::BreakPass, k, elapsed_ns(t));
                r
            })
            .collect();
        let mut pass = BreakPass::default();
        for r in results {
            let (n, fb) = r?;
            pass.bonds += n;
            pass.points += usize::from(n > 0);
            pass.fallbacks += usize::from(fb);
        }
        self.counters
            .break_pass_ns
            .fetch_add(elapsed_ns(t0), Ordering::Relaxed);
        Ok(pass)
    }

    fn break_point(&self, index: usize, st: &mut RveState) -> Result<(usize, bool), MaterialError> {
        let Some(rule) = self.rule_at(st.out.x) else {
            return Ok((0, false));
        };
        let real = self.realization(index);
        let cfg = &mut st.config;
        let critical = (0..real.model.bonds().len())
            .any(|b| !cfg.broken[b] && real.model.breaking(b, &cfg.q, &rule).broken);
        if !critical {
            return Ok((0, false));
        }
        st.cached = None;
        let cfg = &mut st.config;
        let mut events = Vec::new();
        let g = cfg.g;
        let (_, fallback) = super::equilibrate_breaking(
            real,
            &self.spec,
            Some(&rule),
            &g,
            &mut cfg.q,
            &mut cfg.broken,
            &cfg.interface,
            &mut events,
        )
        .map_err(|e| {
            self.counters.failures.fetch_add(1, Ordering::Relaxed);
            MaterialError(format!(
                "RVE (seed {}) at ({:.4e}, {:.4e}) breaking bonds: {e}",
                real.seed, st.out.x[0], st.out.x[1]
            ))
        })?;
        self.counters
            .bond_failures
            .fetch_add(events.len() as u64, Ordering::Relaxed);
        if fallback {
            self.counters.fallbacks.fetch_add(1, Ordering::Relaxed);
        }
        st.out.broken = cfg.n_broken();
        st.out.damage = st.out.broken as f64 / real.model.n_bonds().max(1) as f64;
        st.out.fallback |= fallback;
        Ok((events.len(), fallback))
    }
}

impl Material for RveMaterial {
    type State = RveState;

    fn formulation(&self) -> Formulation {
        match self.spec.order {
            Order::Micropolar => Formulation::Micropolar,
            Order::Gradient => Formulation::Gradient,
        }
    }

    fn initial_state(&self, gp: &GaussPointId) -> RveState {
        RveState {
            config: Configuration::virgin(self.realization(gp.index)),
            out: PointOutput::default(),
            cached: None,
        }
    }

    fn evaluate(
        &self,
        gp: &GaussPointId,
        kin: &Kinematics,
        committed: &RveState,
        trial: &mut RveState,
    ) -> Result<Response, MaterialError> {
        let (g, n) = match (*kin, self.spec.order) {
            (Kinematics::Micropolar { h, phi, kappa }, Order::Micropolar) => {
                (self.micropolar_input(h, phi, kappa), 6)
            }
            (Kinematics::Gradient { h, g }, Order::Gradient) => {
                (gradient_g(h, &Kinematics::g_vector(&g)), 10)
            }
            _ => {
                return Err(MaterialError(format!(
                    "the RVEs are of {} order and need {} kinematics",
                    self.spec.order.name(),
                    match self.spec.order {
                        Order::Micropolar => "micropolar (u, φ)",
                        Order::Gradient => "second-gradient (u, ∇∇u)",
                    }
                )));
            }
        };
        let mut r = Response::zero(n);
        if let Some(c) = &committed.cached
            && c.g == g
        {
            self.counters.cached.fetch_add(1, Ordering::Relaxed);
            trial.config.q.clone_from(&committed.config.q);
            trial.config.broken.clone_from(&committed.config.broken);
            trial
                .config
                .interface
                .clone_from(&committed.config.interface);
            trial.config.g = committed.config.g;
            trial.out = committed.out;
            trial.cached = committed.cached;
            r.stress[..n].copy_from_slice(&c.stress[..n]);
            r.tangent[..n * n].copy_from_slice(&c.tangent[..n * n]);
            r.energy_density = c.energy_density;
            return Ok(r);
        }
        let resp = self.respond(gp, &g, committed, trial)?;
        if n == 6 {
            let (s, c) = reduce_micropolar(&resp.sigma, &resp.tangent);
            r.stress[..6].copy_from_slice(&s);
            r.tangent[..36].copy_from_slice(&c);
        } else {
            let (s, c) = reduce_gradient(&resp.sigma, &resp.tangent);
            r.stress[..10].copy_from_slice(&s);
            r.tangent[..100].copy_from_slice(&c);
        }
        r.energy_density = resp.energy_density;
        trial.out.tangent = MacroTangent(r.tangent);
        // Only a Newton (or linear) equilibrium reproduces itself (a relaxed one is looser).
        trial.cached = (!resp.fallback && resp.events.is_empty()).then_some(CachedResponse {
            g,
            n,
            stress: r.stress,
            tangent: r.tangent,
            energy_density: resp.energy_density,
        });
        if r.stress[..n]
            .iter()
            .chain(&r.tangent[..n * n])
            .any(|x| !x.is_finite())
        {
            return Err(MaterialError(format!(
                "RVE (seed {}): non-finite stress or tangent",
                self.realization(gp.index).seed
            )));
        }
        Ok(r)
    }

    fn symmetric_tangent(&self) -> bool {
        // Contacts (finite-difference tangents, volume adjustment) make it non-symmetric.
        self.spec.contact_stiffness.is_none()
    }

    /// An RVE with a broken bond is a Newton solve (with bond events), against a matrix
    /// product for an intact one in the linear regime: an element with two or more of them
    /// is split into one task per point (the split costs more than it saves for cheap points).
    fn parallel_points(&self, committed: &[RveState]) -> bool {
        committed
            .iter()
            .filter(|s| s.config.broken.iter().any(|b| *b))
            .count()
            >= 2
    }

    /// The RVEs then solve along the path from their committed states
    /// ([`super::evaluate_along`], [`super::PATH_SUBSTEPS`] substeps); each switch-on counts a
    /// retry.
    fn set_path_following(&self, on: bool) -> bool {
        if on {
            self.counters
                .path_following_retries
                .fetch_add(1, Ordering::Relaxed);
        }
        self.path_following.store(on, Ordering::Relaxed);
        true
    }

    /// A damaged RVE is a Newton solve, an intact one a matrix product: in the default scene
    /// one element task each takes a step on two threads from 20.8 to 19.3 ms (1 thread:
    /// 32.4 ms), against rayon's ranges that kept the band's elements in one thread's range.
    fn uneven_elements(&self) -> bool {
        true
    }

    fn history_names(&self) -> Vec<&'static str> {
        vec![
            "damage",
            "broken_bonds",
            "energy_density",
            "fluctuation",
            "fallback",
        ]
    }

    fn history_values(&self, state: &RveState, out: &mut Vec<f64>) {
        let o = &state.out;
        out.extend_from_slice(&[
            o.damage,
            o.broken as f64,
            o.energy_density,
            o.fluctuation_norm,
            f64::from(u8::from(o.fallback)),
        ]);
    }
}
