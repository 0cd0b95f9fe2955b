//! fedem's macro scale: plane-strain micropolar and second-gradient finite elements, assembly,
//! nonlinear solvers, and the `Material` trait through which it sees every material.
//!
//! This crate knows nothing of particles.

// Index loops mirror the index notation of the tensor formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod bc;
pub mod element;
pub mod error;
pub mod gradient;
pub mod localization;
pub mod material;
pub mod quadrature;
pub mod solve;

pub use assembly::Model;
pub use error::FemError;
pub use solve::{FillOrdering, Iteration, STEADY_EXTENSION, Solver, SolverOptions, StepReport};
pub mod analytic;
pub mod post;
pub mod problems;
