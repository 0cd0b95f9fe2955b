//! fedem's micro scale: the polygonal discrete element method of the seed (ch. 3–7) and the
//! homogenization of particle assemblies (ch. 8–9).
//!
//! This crate never sees the FE side; it knows particles, their interactions, and averages.

pub mod bond;
pub mod boundary;
pub mod contact;
pub mod damage;
pub mod deposit;
pub mod generate;
pub mod geometry;
pub mod homogenize;
pub mod integrate;
pub mod sim;
pub mod statics;
