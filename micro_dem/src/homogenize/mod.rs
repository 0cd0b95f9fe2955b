//! Homogenization of particle assemblies to micropolar and gradient continua (seed ch. 8–9).
//!
//! * [`rve`]: the representative volume elements — members, ordered boundary particles, the
//!   boundary polygon `∂R₂` with its segment widths and normals, `V₁` and `V₂`
//!   (sect. 8.4.1–8.4.2), size names `RVE_k`, base particles;
//! * [`micropolar`]: stresses, couple stresses, the volume term and the kinematic averages of
//!   ch. 8, (8.22)–(8.30), (8.37), (8.39);
//! * [`hill`]: the restricted Hill condition (8.33)–(8.34);
//! * [`locate`]: the shear band's centre line, the populations inside and outside it, and
//!   the line across a crack, from the run's own data (figs. 8.12–8.13, 9.4);
//! * [`gradient`]: the least-squares Taylor fit (9.2)–(9.17) and the fluctuations (9.4),
//!   (9.28)₁, (9.29)–(9.30);
//! * [`gradient_stress`]: the higher-order stresses (9.26) and the work of the fluctuations
//!   (9.28)₂;
//! * [`pass`]: one evaluation of many RVEs (all sizes, micropolar and gradient) with reused
//!   buffers, in parallel and deterministic;
//! * [`statics`]: static equilibrium of a beam-bonded assembly with prescribed particles (the
//!   oracle of the tests; a starting point for the implicit RVE of the FE² coupling).
//!
//! # Plain data in, averages out
//! The averages are functions of plain data, so that a DEM scene and an FE² RVE use the same
//! code: an [`rve::Assembly`] (reference polygons and adjacency), the RVEs cut from it, the
//! current [`State`] of the particles, and an [`InteractionSet`]: one [`PairInteraction`] per
//! pair interaction — a contact, a beam, an interface bond, or an external load (a wall, a
//! prescribed particle's reaction). The simulation's contact records and bond records map
//! into it one to one.
//!
//! # Conventions (DESIGN.md)
//! `T_ij = (1/V) Σ f_i x_j` (T_ij the i-component of the force on a face of normal j);
//! `M_j = (1/V) Σ m x_j` (2D couple stress vector, `M_3j`); `κ_j = ∂φ/∂x_j`; micropolar
//! strain `ε̄ = grad u + E·φ` (`ε̄_12 = u_1,2 + φ`, `ε̄_21 = u_2,1 − φ`); rotations CCW positive;
//! `a × b = a_1 b_2 − a_2 b_1` in the plane.

pub mod gradient;
pub mod gradient_stress;
pub mod hill;
pub mod locate;
pub mod micropolar;
pub mod pass;
pub mod rve;
pub mod statics;

pub use crate::geometry::Vec2;

/// The partner index of an interaction with something that is not a particle (a wall, a
/// prescribed load or reaction): always outside every RVE.
pub const EXTERNAL: usize = usize::MAX;

/// What a pair interaction is. Contacts enter the volume-adjusted part of the stress (8.37);
/// cohesive components and external loads do not (sect. 8.4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InteractionKind {
    /// A contact (3.1)–(3.3), particle–particle or particle–wall.
    Contact,
    /// A beam bond (ch. 4): forces act at the particle centres, with end moments.
    Beam,
    /// An interface bond or one of its springs (ch. 5): forces at their application points.
    Interface,
    /// A load on particle `i` from outside the assembly (a prescribed force, the reaction of a
    /// prescribed particle); `j` is [`EXTERNAL`].
    External,
}

impl InteractionKind {
    /// Beams and interfaces (the cohesive part of (8.15)).
    pub fn is_cohesive(self) -> bool {
        matches!(self, InteractionKind::Beam | InteractionKind::Interface)
    }
}

/// Where the two forces of an interaction act.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Application {
    /// At the particle centres (beams, loads on particles).
    Centres,
    /// Both at this point (a contact point, an interface spring's point).
    Point(Vec2),
}

/// One pair interaction `(i, j)` in the current configuration. The force on `j` is
/// `−force_on_i`; the moments are the intrinsic moments on each particle (beam end moments),
/// *not* including the moment of the forces about the centres, which follows from the
/// application point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairInteraction {
    pub i: usize,
    /// The partner particle, or [`EXTERNAL`].
    pub j: usize,
    pub kind: InteractionKind,
    pub force_on_i: Vec2,
    pub application: Application,
    pub moment_on_i: f64,
    pub moment_on_j: f64,
}

impl PairInteraction {
    /// A contact with force `force_on_j` on `j` at `point` (the sign convention of
    /// [`crate::contact::law::ContactForce`]). Its moments about the centres follow from the
    /// point; it has no intrinsic moment.
    pub fn contact(i: usize, j: usize, point: Vec2, force_on_j: Vec2) -> Self {
        PairInteraction {
            i,
            j,
            kind: InteractionKind::Contact,
            force_on_i: -force_on_j,
            application: Application::Point(point),
            moment_on_i: 0.0,
            moment_on_j: 0.0,
        }
    }

    /// A beam with the end loads of [`crate::bond::beam::BeamResponse`].
    pub fn beam(i: usize, j: usize, force_on_i: Vec2, moment_on_i: f64, moment_on_j: f64) -> Self {
        PairInteraction {
            i,
            j,
            kind: InteractionKind::Beam,
            force_on_i,
            application: Application::Centres,
            moment_on_i,
            moment_on_j,
        }
    }

    /// A load (force and moment) on particle `i` from outside, acting at its centre.
    pub fn external(i: usize, force: Vec2, moment: f64) -> Self {
        PairInteraction {
            i,
            j: EXTERNAL,
            kind: InteractionKind::External,
            force_on_i: force,
            application: Application::Centres,
            moment_on_i: moment,
            moment_on_j: 0.0,
        }
    }
}

/// The interactions of one configuration with their incidence (which interactions touch which
/// particle). Rebuilding reuses the buffers.
#[derive(Debug, Clone, Default)]
pub struct InteractionSet {
    /// The interactions; after changing them call [`InteractionSet::index`].
    pub list: Vec<PairInteraction>,
    start: Vec<u32>,
    items: Vec<u32>,
    fill: Vec<u32>,
}

impl InteractionSet {
    pub fn new() -> Self {
        Self::default()
    }

    /// Builds the incidence for `n` particles (an interaction with a particle index ≥ n other
    /// than [`EXTERNAL`] is ignored).
    pub fn index(&mut self, n: usize) {
        self.start.clear();
        self.start.resize(n + 1, 0);
        let ok = |k: usize| k < n;
        for e in &self.list {
            if ok(e.i) {
                self.start[e.i + 1] += 1;
            }
            if ok(e.j) {
                self.start[e.j + 1] += 1;
            }
        }
        for k in 0..n {
            self.start[k + 1] += self.start[k];
        }
        self.items.clear();
        self.items.resize(self.start[n] as usize, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.start[..n]);
        for (idx, e) in self.list.iter().enumerate() {
            for k in [e.i, e.j] {
                if ok(k) {
                    self.items[self.fill[k] as usize] = idx as u32;
                    self.fill[k] += 1;
                }
            }
        }
    }

    /// Indices into `list` of the interactions of particle k, in list order.
    pub fn of(&self, k: usize) -> &[u32] {
        if k + 1 >= self.start.len() {
            return &[];
        }
        &self.items[self.start[k] as usize..self.start[k + 1] as usize]
    }
}

/// The current state of the particles. Displacements and rotations are measured from the
/// reference configuration of the [`rve::Assembly`] (rotations from 0).
#[derive(Debug, Clone, Copy)]
pub struct State<'a> {
    /// Current centres `x`.
    pub x: &'a [Vec2],
    /// Current rotations `φ` (accumulated, CCW positive).
    pub phi: &'a [f64],
    /// Velocities (needed for `⟨L⟩`, `⟨κ̇⟩` and the Hill condition).
    pub v: Option<&'a [Vec2]>,
    /// Angular velocities.
    pub omega: Option<&'a [f64]>,
    /// Masses and accelerations (needed for the volume term (8.39)).
    pub inertia: Option<(&'a [f64], &'a [Vec2])>,
}
