//! fedem's coupling crate: the only crate that knows both scales.
//!
//! * [`scene`] — scene files (schema per kind, `--set` overrides, validation);
//! * [`output`] — `summary.json`, output folders, progress bars;
//! * [`error`] — the exit-status contract;
//! * [`calibrate`] — the micropolar law and its internal length from DEM results;
//! * [`commands`] — one entry point per CLI subcommand.

pub mod calibrate;
pub mod commands;
pub mod error;
pub mod fe2;
pub mod output;
pub mod rve;
pub mod scene;

pub use error::{FedemError, Result};
