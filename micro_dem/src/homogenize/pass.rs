//! One homogenization pass: the micropolar averages and the gradient averages of the requested
//! orders for every RVE of a state.
//!
//! The RVEs are processed in fixed chunks, each with its own persistent buffers
//! ([`Homogenizer`]), in parallel with rayon; every RVE's result depends only on its own data,
//! so the pass is bitwise identical on any number of threads. After the first pass no buffer
//! grows again (no allocation per RVE; one result vector per pass).
//!
//! [`Homogenizer::prepare`] factorizes the gradient fits of a set of RVEs once
//! ([`PreparedFit`]: their design matrices depend on the reference geometry only); the passes
//! over that set then solve each fit by two matrix–vector products instead of a QR
//! factorization. Without it (or for another set of RVEs) a pass uses the QR of
//! [`super::gradient::GradientFitter`]; both give the same least-squares solution to
//! round-off.

use super::gradient::{FitError, FitOrder};
use super::gradient_stress::{
    GradientAverages, GradientScratch, PreparedFit, gradient, gradient_prepared,
};
use super::micropolar::{Loads, MicropolarAverages, MicropolarOptions, micropolar};
use super::rve::{Assembly, Rve};
use super::{InteractionSet, State};
use rayon::prelude::*;

/// RVEs per chunk of work (and per set of buffers).
const CHUNK: usize = 32;

/// What a pass computes.
#[derive(Debug, Clone, PartialEq)]
pub struct PassOptions {
    pub micropolar: MicropolarOptions,
    /// Gradient fit orders (each at most once).
    pub orders: Vec<FitOrder>,
}

/// The averages of one RVE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RveResult {
    pub micropolar: MicropolarAverages,
    /// Indexed by `order as usize − 1`; `None` for orders not requested.
    pub gradients: [Option<GradientAverages>; 3],
}

impl RveResult {
    /// The gradient averages of `order`, if requested.
    pub fn gradient(&self, order: FitOrder) -> Option<&GradientAverages> {
        self.gradients[order as usize - 1].as_ref()
    }
}

/// A gradient fit that failed in a pass.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("RVE_{size} around particle {base}: {error}")]
pub struct PassError {
    pub size: u32,
    pub base: usize,
    pub error: FitError,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    loads: Loads,
    grad: GradientScratch,
}

/// Persistent buffers of the passes, and the prepared fits of one set of RVEs.
#[derive(Debug, Clone, Default)]
pub struct Homogenizer {
    scratch: Vec<Scratch>,
    /// `(base, size)` of every RVE the fits were prepared for.
    planned: Vec<(usize, u32)>,
    plans: Vec<[Option<PreparedFit>; 3]>,
}

impl Homogenizer {
    pub fn new() -> Self {
        Self::default()
    }

    /// Prepares the gradient fits of `orders` for every RVE of `rves` (in parallel). Errors: the
    /// first RVE (in order) whose geometry cannot carry a fit.
    pub fn prepare(
        &mut self,
        rves: &[Rve],
        asm: &Assembly,
        orders: &[FitOrder],
    ) -> Result<(), PassError> {
        self.plans = rves
            .par_iter()
            .map(|rve| {
                let mut p: [Option<PreparedFit>; 3] = [None, None, None];
                for &o in orders {
                    p[o as usize - 1] =
                        Some(PreparedFit::new(rve, asm, o).map_err(|error| PassError {
                            size: rve.size.0,
                            base: rve.base,
                            error,
                        })?);
                }
                Ok(p)
            })
            .collect::<Result<_, _>>()?;
        self.planned = rves.iter().map(|r| (r.base, r.size.0)).collect();
        Ok(())
    }

    fn planned_for(&self, rves: &[Rve]) -> bool {
        self.planned.len() == rves.len()
            && rves
                .iter()
                .zip(&self.planned)
                .all(|(r, p)| (r.base, r.size.0) == *p)
    }

    /// Evaluates every RVE of `rves` in `state` (results in the order of `rves`).
    pub fn evaluate(
        &mut self,
        rves: &[Rve],
        asm: &Assembly,
        state: &State<'_>,
        inter: &InteractionSet,
        opts: &PassOptions,
    ) -> Result<Vec<RveResult>, PassError> {
        let chunks = rves.len().div_ceil(CHUNK);
        if self.scratch.len() < chunks {
            self.scratch.resize_with(chunks, Scratch::default);
        }
        let plans: Option<&[[Option<PreparedFit>; 3]]> =
            self.planned_for(rves).then_some(&self.plans[..]);
        rves.par_chunks(CHUNK)
            .enumerate()
            .zip(self.scratch.par_iter_mut())
            .flat_map_iter(|((c, chunk), s)| {
                chunk.iter().enumerate().map(move |(k, rve)| {
                    let plan = plans.map(|p| &p[c * CHUNK + k]);
                    evaluate_one(rve, asm, state, inter, opts, plan, s)
                })
            })
            .collect()
    }
}

fn evaluate_one(
    rve: &Rve,
    asm: &Assembly,
    state: &State<'_>,
    inter: &InteractionSet,
    opts: &PassOptions,
    plan: Option<&[Option<PreparedFit>; 3]>,
    s: &mut Scratch,
) -> Result<RveResult, PassError> {
    let mp = micropolar(rve, asm, state, inter, &opts.micropolar, &mut s.loads);
    let mut gradients = [None; 3];
    for &order in &opts.orders {
        let g = match plan.and_then(|p| p[order as usize - 1].as_ref()) {
            Some(pf) => gradient_prepared(rve, asm, state, &s.loads, pf, &mut s.grad),
            None => gradient(rve, asm, state, &s.loads, order, &mut s.grad).map_err(|error| {
                PassError {
                    size: rve.size.0,
                    base: rve.base,
                    error,
                }
            })?,
        };
        gradients[order as usize - 1] = Some(g);
    }
    Ok(RveResult {
        micropolar: mp,
        gradients,
    })
}
