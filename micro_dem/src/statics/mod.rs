//! Quasi-static equilibrium of a particle assembly with prescribed particles: the force model
//! of an RVE (beams and contacts on a set of rigid polygons), its Newton solver with bond
//! breaking one event at a time, dynamic relaxation on the same forces, and the stiffness
//! condensed onto the prescribed particles.
//!
//! This is pure micro physics (no FE notion): the FE² coupling prescribes the boundary
//! particles of an RVE from the macro kinematics and reads back the reactions and the
//! condensed stiffness; a DEM homogenization can equilibrate any bonded sample the same way.
//!
//! * [`model`]: the force model — particles, beams (geometrically linear or co-rotational),
//!   interfaces (the Mohr–Coulomb softening law of [`crate::bond::interface`], ch. 5),
//!   quasi-static contacts — evaluated element by element into a [`model::Sink`];
//! * [`newton`]: Newton's method on the free DOFs with line search, the breaking loop
//!   (the most critical bond with `p > 1` first, re-equilibrate, repeat) and the condensation
//!   `K_bb − K_bf K_ff⁻¹ K_fb` projected onto a boundary map;
//! * [`relax`]: dynamic relaxation (damped leapfrog with fictitious masses) on the same model,
//!   the robust reference;
//! * [`sparse`] and [`tied`]: the sparse factorizations Newton and the condensation take (the
//!   LDLᵀ of the bond graph, the LU once contacts act, and the LU of a periodic cell's
//!   saddle-point system with its ties eliminated).
//!
//! # DOFs
//! `q = [u_1, u_2, φ]` per particle, interleaved (`q[3p + c]`): the displacement of the centre
//! from its reference position and the rotation from the reference orientation. Internal
//! forces are `r = ∂U/∂q` for the conservative parts (beams), and in general `r = −Σ F` with
//! `F` the interaction forces and moments on a particle; equilibrium of a free DOF is `r = 0`
//! and the reaction that holds a prescribed DOF (the load from outside) is `r` there.
//!
//! # Interfaces: path-dependent, evolving inside Newton
//! The interface law is plasticity with linear softening (5.8)–(5.13) whose return mapping is
//! continuous and piecewise linear in the relative displacement (exact one-step return,
//! app. C). Its damage therefore evolves *continuously inside* the equilibrium solve, not by
//! events: every force evaluation steps each integration point from its committed history
//! (the `history` argument, [`IpState`](crate::bond::interface::IpState) per point — the
//! state of the last converged load step, which the caller keeps and commits) to the relative
//! displacement at `q` by one backward-Euler return (5.3)–(5.6), and the tangent is the
//! law's algorithmic tangent — the exact derivative of that map, so Newton keeps its rate on
//! the softening branch, and the condensed tangent is the consistent one of the load step.
//! Only the *detachment* of a bond, ⟨κ⟩ = 1 at every point (5.16), is an event: the bond is
//! removed and its pair interacts by contact (sect. 5.4), one event at a time like a broken
//! beam ([`newton::break_one_at_a_time`]). Removing a fully softened interface changes no
//! force in tension (the residual surfaces pass through σ = 0); in compression its pair goes
//! over to contact.

mod dual;
pub mod model;
pub mod newton;
pub mod relax;
pub mod sparse;
pub mod tied;

pub use model::{AssemblyStats, ContactCandidate};
pub use model::{
    BondKinematics, Breaking, CompressionBreaking, ElementKind, ModelError, Sink, StaticBond,
    StaticModel, StaticsParams,
};
pub use model::{InterfaceEval, StaticInterface};
pub use newton::{
    BreakEvent, Condensed, Constraint, EquilibriumReport, NewtonOptions, Prescribed, StaticsError,
    Workspace,
};
pub use newton::{break_one_at_a_time, condense, equilibrate, internal_forces};
pub use relax::{RelaxOptions, relax};
pub use sparse::{SparseLdlt, SparsePattern};
pub use tied::TiedPattern;
