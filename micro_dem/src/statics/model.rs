//! The quasi-static force model of a particle assembly: rigid convex polygons, beam bonds
//! (seed ch. 4) and contacts (sect. 3.4.1) in their quasi-static limit.
//!
//! # Beams: geometrically linear (default) or co-rotational
//! * [`BondKinematics::Linear`]: the small-displacement beam, `r = K₀ q_e` with `K₀` the
//!   co-rotational beam's tangent at the reference configuration
//!   ([`crate::bond::beam::Beam::tangent`]: there the axial force and end moments vanish, so it
//!   is the material part `Bᵀ D B` only — the classical Timoshenko stiffness (4.1)). The
//!   deformations of the breaking rule (4.3) are linearized the same way:
//!   `ε = e₀·(u_j − u_i)/l₀`, chord rotation `α = n₀·(u_j − u_i)/l₀`, `θ_i = φ_i − α`,
//!   `θ_j = φ_j − α`. The response is exactly linear in `q`, and `K₀` annihilates the
//!   infinitesimal rigid motions (`u = c + θ e₃ × X`, `φ = θ`). This is the kinematics of a
//!   small-strain macro theory: an FE² RVE built on it is an exactly linear material until a
//!   bond breaks or a contact closes.
//! * [`BondKinematics::Corotational`]: the co-rotational Timoshenko beam of
//!   [`crate::bond::beam`] with its consistent tangent (exact for finite rotations).
//!
//! # Contacts
//! The contact law (3.1)–(3.3) at rest: the normal force `f_n = E_p A_p / d^c` of the exact
//! overlap of the two polygons placed at `X + u` with rotation `φ`, acting at the midpoint of
//! the shear line. The seed's tangential force is viscous, `f_t = −min(m γ_t |v_t|, μ|f_n|)
//! sign v_t`, and its damping of `f_n` is viscous too: both vanish at rest, so the quasi-static
//! contact is frictionless and elastic (what the DEM of ch. 3 relaxes to). A contact acts
//! between every candidate pair that is not bonded or whose bond is broken (sect. 4.4: "after
//! which the pair interacts by contact"). Candidates are the pairs whose reference polygons
//! are closer than [`CONTACT_GAP`] mean diameters (the Voronoi neighbours and the
//! corner-touching cells): an RVE under small strain never brings farther particles together.
//!
//! The contact tangent is exact: the force is differentiated forward (six derivative lanes)
//! through the overlap's construction from its topology — the two boundary crossings P1, P2
//! where the edge lines named by the overlap witness meet, the shoelace area over P1, the
//! chain of the second polygon, P2, the chain of the first — with every vertex moving rigidly
//! with its particle. It agrees with central differences to their round-off, 1e-9 of the
//! largest entry (unit tests). Overlaps without a two-crossing topology (containment, shared
//! edges, four crossings, near-degenerate contacts) fall back to the central difference of the
//! force (step [`FD_STEP`] of the pair's diameter, resp. radians), accurate to about 1e-9
//! relative as well.

use super::dual::{DVec, Dual};
use crate::bond::InvalidParams;
use crate::bond::beam::{Beam, BeamDeformation, BeamEnds, BeamMaterial, BreakCheck, BreakingRule};
use crate::bond::interface::interaction::MAX_IP;
use crate::bond::interface::{InterfaceGeometry, InterfaceLaw, InterfaceParams, IpState, Pose};
use crate::contact::law::{Body, ContactLaw};
use crate::geometry::{
    MAX_VERTICES, OverlapScratch, OverlapWitness, Polygon, Vec2, bounding_box, overlap_in,
    overlap_witnessed,
};
use nalgebra::{Matrix2, Matrix2x6, Matrix6, SMatrix, Vector6};

/// Which beams in compression (`ε < 0`) the breaking rule may break.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CompressionBreaking {
    /// The seed's rule: "a breaking situation is attained solely in the case of elongation"
    /// (sect. 4.4), `ε ≥ 0`.
    #[default]
    Never,
    /// Compressed beams break by bending only: `p = max(|θ_i|, |θ_j|)/φ_max` (an extension;
    /// the contact across the shortened bond takes the compression, the rotation criterion
    /// still holds).
    Bending,
    /// (4.3) without its `ε ≥ 0` condition: shortening counts like elongation (an extension).
    Full,
}

/// The breaking rule (4.3) of the beams, `p = (ε/ε_max)² + max(|θ_i|, |θ_j|)/φ_max > 1`, with
/// the treatment of beams in compression chosen by `compression`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breaking {
    pub rule: BreakingRule,
    pub compression: CompressionBreaking,
}

impl Breaking {
    /// The seed's rule (4.3).
    pub fn seed_rule(rule: BreakingRule) -> Self {
        Breaking {
            rule,
            compression: CompressionBreaking::Never,
        }
    }

    /// The two terms `(a, b)` of `p = a + b` that count for `d` — `a = (ε/ε_max)²` (zero for a
    /// compressed beam that breaks by bending only), `b = max(|θ_i|, |θ_j|)/φ_max` — or `None`
    /// when the rule cannot break this beam in its present state. Both terms scale with the
    /// deformation as `a s²` and `b s`, which the event-driven path uses to find the load at
    /// which the beam becomes critical.
    #[inline]
    pub fn terms(&self, d: &BeamDeformation) -> Option<(f64, f64)> {
        let r = d.eps / self.rule.eps_max;
        let b = d.theta_i.abs().max(d.theta_j.abs()) / self.rule.phi_max;
        if d.eps >= 0.0 {
            return Some((r * r, b));
        }
        match self.compression {
            CompressionBreaking::Never => None,
            CompressionBreaking::Bending => Some((0.0, b)),
            CompressionBreaking::Full => Some((r * r, b)),
        }
    }

    /// Evaluates the rule for the deformation `d` (`p` of (4.3) itself for a beam the rule
    /// cannot break).
    #[inline]
    pub fn check(&self, d: &BeamDeformation) -> BreakCheck {
        match self.terms(d) {
            Some((a, b)) => BreakCheck {
                p: a + b,
                broken: a + b > 1.0,
            },
            None => BreakCheck {
                p: self.rule.check(d).p,
                broken: false,
            },
        }
    }

    /// Both thresholds scaled by `f` (a weaker or stronger material point).
    pub fn scaled(&self, f: f64) -> Self {
        Breaking {
            rule: BreakingRule {
                eps_max: self.rule.eps_max * f,
                phi_max: self.rule.phi_max * f,
            },
            compression: self.compression,
        }
    }
}

/// Contact candidates: reference polygons closer than this many mean diameters.
pub const CONTACT_GAP: f64 = 0.05;
/// Relative step of the contact tangent's central differences.
pub const FD_STEP: f64 = 1e-7;

/// How the beams deform (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BondKinematics {
    /// Small-displacement beams, `r = K₀ q` (default).
    Linear,
    /// Co-rotational beams.
    Corotational,
}

/// The physics of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticsParams {
    /// Beam material; `None` for a granular (non-cohesive) sample.
    pub beam: Option<BeamMaterial>,
    /// Contact stiffness `E_p` (kN/cm²); `None` switches contacts off.
    pub contact_stiffness: Option<f64>,
    pub kinematics: BondKinematics,
}

/// One beam bond of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticBond {
    pub i: usize,
    pub j: usize,
    pub beam: Beam,
    /// Reference centres.
    pub x_i0: Vec2,
    pub x_j0: Vec2,
    /// Tangent at the reference configuration (module docs).
    k0: Matrix6<f64>,
    /// Linearized `(ε, θ_i, θ_j) = B₀ q_e`.
    b0: SMatrix<f64, 3, 6>,
}

impl StaticBond {
    /// The model DOFs of the bond's two particles, `[u_i, φ_i, u_j, φ_j]` (3 per particle).
    #[inline]
    pub fn dofs(&self) -> [usize; 6] {
        dofs_of(self.i, self.j)
    }

    /// The small-displacement stiffness `K₀` (6×6, DOFs `[u_i, φ_i, u_j, φ_j]`).
    pub fn k0(&self) -> &Matrix6<f64> {
        &self.k0
    }

    /// The linearized deformation map `B₀` (rows ε, θ_i, θ_j).
    pub fn b0(&self) -> &SMatrix<f64, 3, 6> {
        &self.b0
    }
}

/// A pair that may touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactCandidate {
    pub i: usize,
    pub j: usize,
    /// The bond between them, if any (the contact is active only once it is broken).
    pub bond: Option<usize>,
}

/// What an element of the assembly is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// Beam `k` (cohesive).
    Beam(usize),
    /// Interface `k` (cohesive; bond index `bonds().len() + k` of the broken set).
    Interface(usize),
    /// Contact candidate `k` (in contact).
    Contact(usize),
}

impl ElementKind {
    pub fn is_cohesive(self) -> bool {
        matches!(self, ElementKind::Beam(_) | ElementKind::Interface(_))
    }
}

/// Receives every active element: its six DOFs `[3i, 3i+1, 3i+2, 3j, 3j+1, 3j+2]`, its
/// internal force vector `r_e` and (if requested) its tangent `∂r_e/∂q_e`.
pub trait Sink {
    fn element(
        &mut self,
        kind: ElementKind,
        dofs: &[usize; 6],
        r: &[f64; 6],
        k: Option<&Matrix6<f64>>,
    );
}

/// Totals of one assembly.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AssemblyStats {
    /// Stored energy: beams exactly, contacts `½ f_n A_p / L` (the energy of a straight-edge
    /// contact of length `L`, where `A_p = δ L`).
    pub energy: f64,
    /// Contacts in action.
    pub contacts: usize,
    /// `Σ |F|` over the active elements (beam end force, contact normal force).
    pub force_sum: f64,
    /// Active elements.
    pub elements: usize,
    /// The unbalanced force that round-off alone leaves at a DOF: [`ROUND_OFF_FACTOR`] `· ε ·`
    /// the largest `Σ_b |K_ab| |q_b|` of a beam (moment rows over the length scale, as in the
    /// residual norms of [`super::newton`]; for co-rotational beams `|q_b|` includes the
    /// reference position, from which the deformation is computed). Under a rigid motion the
    /// element forces are pure cancellation noise of this size, so a residual below it is
    /// equilibrium however small the mean force is. A contact in action contributes
    /// `ROUND_OFF_FACTOR · ε · E_p |x|` (its overlap area is known to `ε |x|` times its length):
    /// a contact closing to zero overlap (unloading a damaged RVE, where Newton on the
    /// vanishing tangent of a corner contact converges only linearly) ends there.
    pub round_off: f64,
}

/// A few elements meet at a DOF and each contributes a rounding error of `ε Σ|K||q|`.
pub const ROUND_OFF_FACTOR: f64 = 64.0;

impl AssemblyStats {
    /// Mean interaction force (0 if nothing acts).
    pub fn mean_force(&self) -> f64 {
        if self.elements == 0 {
            0.0
        } else {
            self.force_sum / self.elements as f64
        }
    }
}

/// Bad model input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("bond {index} ({i}, {j}): particle index out of range (0..{n})")]
    Index {
        index: usize,
        i: usize,
        j: usize,
        n: usize,
    },
    #[error("bond {index} ({i}, {j}): {source}")]
    Beam {
        index: usize,
        i: usize,
        j: usize,
        source: InvalidParams,
    },
    #[error("bonds are given but the model has no beam material")]
    NoBeamMaterial,
    #[error("contact stiffness E_p = {0} must be finite and > 0")]
    ContactStiffness(f64),
    #[error("the model has no particles")]
    Empty,
    #[error("interface {index} ({i}, {j}): {source}")]
    Interface {
        index: usize,
        i: usize,
        j: usize,
        source: InvalidParams,
    },
    #[error("interfaces: {0}")]
    InterfaceSetup(String),
}

/// One interface bond of the model (seed ch. 5): the Mohr–Coulomb softening law
/// ([`crate::bond::interface::law`]) at `n_ip` spring sets on the master edge, with the
/// kinematics of [`InterfaceGeometry`] (module docs of [`crate::bond::interface`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticInterface {
    /// Master (the lower index, sect. 5.4) and slave particle.
    pub i: usize,
    pub j: usize,
    pub geometry: InterfaceGeometry,
    pub law: InterfaceLaw,
    /// Distance of the reference centres.
    pub length0: f64,
    /// The elastic tangent at the reference configuration, `Σ_k (h/n_ip) J₀ₖᵀ K J₀ₖ`.
    k0: Matrix6<f64>,
}

impl StaticInterface {
    /// The model DOFs `[u_m, φ_m, u_s, φ_s]` of the bond's two particles.
    #[inline]
    pub fn dofs(&self) -> [usize; 6] {
        dofs_of(self.i, self.j)
    }

    /// The elastic tangent at the reference configuration.
    pub fn k0(&self) -> &Matrix6<f64> {
        &self.k0
    }
}

/// One interface evaluated at a configuration (see [`StaticModel::interface_element`]).
#[derive(Debug, Clone, Copy)]
pub struct InterfaceEval {
    /// Internal forces `r_e = −(loads on master, slave)`.
    pub r: [f64; 6],
    /// `∂r_e/∂q_e` (zero unless asked for).
    pub k: Matrix6<f64>,
    /// Elastic energy `Σ ½ σ·K⁻¹σ h/n_ip`.
    pub energy: f64,
    /// `|Σ p_k|`, the magnitude of the summed spring force.
    pub force: f64,
}

/// Rigid polygons with beams and contacts (module docs).
#[derive(Debug, Clone)]
pub struct StaticModel {
    x0: Vec<Vec2>,
    /// Body-frame vertices about the centroid, `stride` per particle.
    local: Vec<Vec2>,
    nv: Vec<u8>,
    stride: usize,
    /// Circumradius about the centroid.
    radius: Vec<f64>,
    /// Equivalent diameter `2√(A/π)`.
    d: Vec<f64>,
    area: Vec<f64>,
    bonds: Vec<StaticBond>,
    interfaces: Vec<StaticInterface>,
    /// Integration points per interface.
    n_ip: usize,
    /// Reference Jacobians `J₀ = ∂(u_n, u_t)/∂q_e` of every interface point (`n_ip` per
    /// interface), the kinematics of [`BondKinematics::Linear`].
    j0: Vec<Matrix2x6<f64>>,
    pairs: Vec<ContactCandidate>,
    law: Option<ContactLaw>,
    params: StaticsParams,
    length_scale: f64,
}

#[inline]
fn rot(s: f64, c: f64, v: &Vec2) -> Vec2 {
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

impl StaticModel {
    /// The model of `polygons` (their current placement is the reference, rotation 0) with a
    /// beam on every `(i, j, h_b)` of `bonds` (`h_b` the shared edge length).
    pub fn new(
        polygons: &[Polygon],
        bonds: &[(usize, usize, f64)],
        params: StaticsParams,
    ) -> Result<Self, ModelError> {
        let n = polygons.len();
        if n == 0 {
            return Err(ModelError::Empty);
        }
        let stride = polygons
            .iter()
            .map(|p| p.vertices().len())
            .max()
            .unwrap_or(3);
        let mut local = vec![Vec2::zeros(); n * stride];
        let mut nv = Vec::with_capacity(n);
        let mut x0 = Vec::with_capacity(n);
        let mut radius = Vec::with_capacity(n);
        for (k, p) in polygons.iter().enumerate() {
            let c = p.centroid();
            for (dst, v) in local[k * stride..].iter_mut().zip(p.vertices()) {
                *dst = v - c;
            }
            nv.push(p.vertices().len() as u8);
            x0.push(c);
            radius.push(p.circumradius(c));
        }
        let d: Vec<f64> = polygons.iter().map(|p| p.equivalent_diameter()).collect();
        let area: Vec<f64> = polygons.iter().map(|p| p.area()).collect();
        let length_scale = d.iter().sum::<f64>() / n as f64;
        let law = match params.contact_stiffness {
            None => None,
            Some(e) if e.is_finite() && e > 0.0 => Some(ContactLaw {
                e_p: e,
                gamma_n: 0.0,
                gamma_t: 0.0,
                mu: 0.0,
            }),
            Some(e) => return Err(ModelError::ContactStiffness(e)),
        };
        let mut sb = Vec::with_capacity(bonds.len());
        if !bonds.is_empty() && params.beam.is_none() {
            return Err(ModelError::NoBeamMaterial);
        }
        for (index, &(i, j, h)) in bonds.iter().enumerate() {
            if i >= n || j >= n || i == j {
                return Err(ModelError::Index { index, i, j, n });
            }
            let mat = params.beam.expect("checked above");
            let beam =
                Beam::new(&mat, x0[i], x0[j], h, 0.0, 0.0).map_err(|source| ModelError::Beam {
                    index,
                    i,
                    j,
                    source,
                })?;
            let ends = BeamEnds {
                x_i: x0[i],
                phi_i: 0.0,
                x_j: x0[j],
                phi_j: 0.0,
            };
            let k0 = beam.tangent(&ends);
            let dx = x0[j] - x0[i];
            let l0 = dx.norm();
            let e = dx / l0;
            let nn = Vec2::new(-e.y, e.x) / l0;
            let el = e / l0;
            let b0 = SMatrix::<f64, 3, 6>::from_row_slice(&[
                -el.x, -el.y, 0.0, el.x, el.y, 0.0, //
                nn.x, nn.y, 1.0, -nn.x, -nn.y, 0.0, //
                nn.x, nn.y, 0.0, -nn.x, -nn.y, 1.0,
            ]);
            sb.push(StaticBond {
                i,
                j,
                beam,
                x_i0: x0[i],
                x_j0: x0[j],
                k0,
                b0,
            });
        }
        // Contact candidates: reference polygons within CONTACT_GAP mean diameters.
        let mut pairs = Vec::new();
        if law.is_some() {
            let gap = CONTACT_GAP * length_scale;
            let mut bond_of = std::collections::HashMap::new();
            for (k, b) in sb.iter().enumerate() {
                bond_of.insert((b.i.min(b.j), b.i.max(b.j)), k);
            }
            for i in 0..n {
                for j in i + 1..n {
                    if (x0[j] - x0[i]).norm() > radius[i] + radius[j] + gap {
                        continue;
                    }
                    let near = polygon_distance(
                        &local[i * stride..i * stride + nv[i] as usize],
                        x0[i],
                        &local[j * stride..j * stride + nv[j] as usize],
                        x0[j],
                    ) <= gap;
                    if near {
                        pairs.push(ContactCandidate {
                            i,
                            j,
                            bond: bond_of.get(&(i, j)).copied(),
                        });
                    }
                }
            }
        }
        Ok(StaticModel {
            x0,
            local,
            nv,
            stride,
            radius,
            d,
            area,
            bonds: sb,
            interfaces: Vec::new(),
            n_ip: 0,
            j0: Vec::new(),
            pairs,
            law,
            params,
            length_scale,
        })
    }

    /// Adds an interface bond (seed ch. 5) on every `(i, j, a, b)` of `edges` — the shared
    /// edge of particles `i` and `j` from `a` to `b` (reference, global) — with the law
    /// `params[k]` and `n_ip` integration points each. The master of each is the lower index
    /// (sect. 5.4). A bonded pair has no contact while its interface is intact: the contact
    /// candidate between them refers to the interface (bond index `bonds().len() + k`).
    pub fn with_interfaces(
        mut self,
        edges: &[(usize, usize, Vec2, Vec2)],
        params: &[InterfaceParams],
        n_ip: usize,
    ) -> Result<Self, ModelError> {
        let n = self.x0.len();
        if !self.interfaces.is_empty() {
            return Err(ModelError::InterfaceSetup(
                "interfaces were added already".into(),
            ));
        }
        if !(1..=MAX_IP).contains(&n_ip) {
            return Err(ModelError::InterfaceSetup(format!(
                "n_ip = {n_ip} must be an integer in [1, {MAX_IP}]"
            )));
        }
        if params.len() != edges.len() {
            return Err(ModelError::InterfaceSetup(format!(
                "{} parameter sets for {} interfaces",
                params.len(),
                edges.len()
            )));
        }
        let nb = self.bonds.len();
        let mut index_of = std::collections::HashMap::new();
        for (index, (&(i, j, a, b), p)) in edges.iter().zip(params).enumerate() {
            if i >= n || j >= n || i == j {
                return Err(ModelError::Index { index, i, j, n });
            }
            let err = |source| ModelError::Interface {
                index,
                i,
                j,
                source,
            };
            let law = InterfaceLaw::new(p).map_err(err)?;
            let (geometry, [m, sl]) = InterfaceGeometry::for_pair(
                i,
                Pose::new(self.x0[i], 0.0),
                j,
                Pose::new(self.x0[j], 0.0),
                (a, b),
                n_ip,
            )
            .map_err(err)?;
            let (pm, ps) = (Pose::new(self.x0[m], 0.0), Pose::new(self.x0[sl], 0.0));
            let w = geometry.width() / n_ip as f64;
            let kel = law.elastic_stiffness();
            let mut k0 = Matrix6::zeros();
            for k in 0..n_ip {
                let jk = geometry.jacobian(&pm, &ps, k);
                k0 += w * jk.transpose() * kel * jk;
                self.j0.push(jk);
            }
            index_of.insert((m, sl), self.interfaces.len());
            self.interfaces.push(StaticInterface {
                i: m,
                j: sl,
                geometry,
                law,
                length0: (self.x0[sl] - self.x0[m]).norm(),
                k0,
            });
        }
        self.n_ip = n_ip;
        for p in &mut self.pairs {
            if let Some(&k) = index_of.get(&(p.i.min(p.j), p.i.max(p.j))) {
                p.bond = Some(nb + k);
            }
        }
        Ok(self)
    }

    /// The interface bonds.
    pub fn interfaces(&self) -> &[StaticInterface] {
        &self.interfaces
    }

    /// Integration points per interface (0 without interfaces).
    pub fn n_ip(&self) -> usize {
        self.n_ip
    }

    /// Number of bonds of either kind: the length of a broken set (beams first, then the
    /// interfaces).
    pub fn n_bonds(&self) -> usize {
        self.bonds.len() + self.interfaces.len()
    }

    /// Length of an interface history: `n_ip` integration-point states per interface.
    pub fn history_len(&self) -> usize {
        self.interfaces.len() * self.n_ip
    }

    /// Whether the forces are exactly linear in `q` until a bond breaks or a contact closes
    /// (small-displacement beams, no interfaces — whose law is plastic).
    pub fn is_piecewise_linear(&self) -> bool {
        self.params.kinematics == BondKinematics::Linear && self.interfaces.is_empty()
    }

    /// The relative displacements `(u_n, u_t)` of the integration points of interface `k` at
    /// `q` into `u`: linearized, `u = J₀ q_e`, for [`BondKinematics::Linear`] (a small-strain
    /// kinematics exactly invariant under infinitesimal rigid motions, like the linear
    /// beams), else those of [`InterfaceGeometry::relative_displacements`] in the rotating
    /// master frame.
    fn interface_kinematics(&self, k: usize, qe: &[f64; 6], u: &mut [Vec2]) {
        let f = &self.interfaces[k];
        match self.params.kinematics {
            BondKinematics::Linear => {
                let qv = Vector6::from_row_slice(qe);
                for (p, o) in u.iter_mut().enumerate() {
                    *o = self.j0[k * self.n_ip + p] * qv;
                }
            }
            BondKinematics::Corotational => {
                let (m, s) = self.interface_poses(f, qe);
                f.geometry.relative_displacements(&m, &s, u);
            }
        }
    }

    #[inline]
    fn interface_poses(&self, f: &StaticInterface, qe: &[f64; 6]) -> (Pose, Pose) {
        (
            Pose::new(self.x0[f.i] + Vec2::new(qe[0], qe[1]), qe[2]),
            Pose::new(self.x0[f.j] + Vec2::new(qe[3], qe[4]), qe[5]),
        )
    }

    /// Interface `k` at `q` from its committed history `history` (`n_ip` states; empty: the
    /// virgin bond): at each integration point the return mapping of the law
    /// ([`InterfaceLaw::update`], one backward-Euler step from the committed state to the
    /// relative displacement at `q`, (5.3)–(5.6)), the spring forces `p = σ h/n_ip` summed to
    /// the loads on both centres (fig. C.1), and with `with_tangent` the exact derivative of
    /// those forces: the law's algorithmic tangent ([`InterfaceLaw::tangent`]) through the
    /// kinematics — `Σ (h/n_ip) J₀ᵀ D J₀` for linear kinematics, [`InterfaceGeometry::tangent`]
    /// (rotating frame and lever arms included) otherwise. `updated`, if given, receives the
    /// new integration-point states (what a converged step commits).
    pub fn interface_element(
        &self,
        k: usize,
        q: &[f64],
        history: &[IpState],
        with_tangent: bool,
        updated: Option<&mut [IpState]>,
    ) -> InterfaceEval {
        let f = &self.interfaces[k];
        let n_ip = self.n_ip;
        let qe = gather(q, f.i, f.j);
        let mut u = [Vec2::zeros(); MAX_IP];
        let mut sigma = [Vec2::zeros(); MAX_IP];
        let mut d = [Matrix2::<f64>::zeros(); MAX_IP];
        self.interface_kinematics(k, &qe, &mut u[..n_ip]);
        let virgin = IpState::default();
        let kel = f.law.elastic_stiffness();
        let w = f.geometry.width() / n_ip as f64;
        let mut energy = 0.0;
        let mut total = Vec2::zeros();
        let mut updated = updated;
        for p in 0..n_ip {
            let old = history.get(p).unwrap_or(&virgin);
            let up = f.law.update(old, u[p]);
            sigma[p] = up.state.sigma;
            if with_tangent {
                d[p] = f.law.tangent(&up);
            }
            if let Some(out) = updated.as_deref_mut() {
                out[p] = up.state;
            }
            let sg = up.state.sigma;
            energy += 0.5 * w * (sg.x * sg.x / kel[(0, 0)] + sg.y * sg.y / kel[(1, 1)]);
            total += w * sg;
        }
        let (r, kk) = match self.params.kinematics {
            BondKinematics::Linear => {
                let mut r = Vector6::zeros();
                let mut kk = Matrix6::zeros();
                for p in 0..n_ip {
                    let jp = &self.j0[k * n_ip + p];
                    r += w * jp.transpose() * sigma[p];
                    if with_tangent {
                        kk += w * jp.transpose() * d[p] * jp;
                    }
                }
                (r.into(), kk)
            }
            BondKinematics::Corotational => {
                let (m, s) = self.interface_poses(f, &qe);
                let l = f.geometry.loads(&m, &s, &sigma[..n_ip]);
                let r = [
                    -l.on_master.force.x,
                    -l.on_master.force.y,
                    -l.on_master.moment,
                    -l.on_slave.force.x,
                    -l.on_slave.force.y,
                    -l.on_slave.moment,
                ];
                let kk = if with_tangent {
                    f.geometry.tangent(&m, &s, &sigma[..n_ip], &d[..n_ip])
                } else {
                    Matrix6::zeros()
                };
                (r, kk)
            }
        };
        InterfaceEval {
            r,
            k: kk,
            energy,
            force: total.norm(),
        }
    }

    /// The committed history of the intact interfaces after a converged solve at `q` from
    /// `history` (empty: virgin) into `out` (`history_len()` states); a detached interface
    /// keeps its states.
    pub fn interface_states(
        &self,
        q: &[f64],
        broken: &[bool],
        history: &[IpState],
        out: &mut Vec<IpState>,
    ) {
        let n_ip = self.n_ip;
        out.clear();
        out.resize(self.history_len(), IpState::default());
        if history.len() == out.len() {
            out.copy_from_slice(history);
        }
        let nb = self.bonds.len();
        for k in 0..self.interfaces.len() {
            if broken[nb + k] {
                continue;
            }
            let h = history.get(k * n_ip..(k + 1) * n_ip).unwrap_or(&[]);
            self.interface_element(k, q, h, false, Some(&mut out[k * n_ip..(k + 1) * n_ip]));
        }
    }

    /// Whether intact interface `k` would be fully softened at every integration point at
    /// `q` (⟨κ⟩ = 1, (5.16): detached), and its largest normal opening `u_n` then.
    pub fn interface_detached(&self, k: usize, q: &[f64], history: &[IpState]) -> Option<f64> {
        let n_ip = self.n_ip;
        let h = history.get(k * n_ip..(k + 1) * n_ip).unwrap_or(&[]);
        let mut st = [IpState::default(); MAX_IP];
        self.interface_element(k, q, h, false, Some(&mut st[..n_ip]));
        st[..n_ip].iter().all(IpState::fully_softened).then(|| {
            st[..n_ip]
                .iter()
                .fold(f64::NEG_INFINITY, |a, s| a.max(s.u.x))
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x0.is_empty()
    }

    /// Number of DOFs (3 per particle).
    pub fn n_dofs(&self) -> usize {
        3 * self.x0.len()
    }

    pub fn params(&self) -> &StaticsParams {
        &self.params
    }

    /// Reference centres.
    pub fn centres(&self) -> &[Vec2] {
        &self.x0
    }

    /// Particle areas.
    pub fn areas(&self) -> &[f64] {
        &self.area
    }

    /// Mean equivalent diameter (the length scale of moment residuals).
    pub fn length_scale(&self) -> f64 {
        self.length_scale
    }

    pub fn bonds(&self) -> &[StaticBond] {
        &self.bonds
    }

    pub fn contact_candidates(&self) -> &[ContactCandidate] {
        &self.pairs
    }

    /// Keeps the contact candidates `(i, j)` for which `keep(i, j)` holds and drops the
    /// others: a periodic cell, whose image particles stand in for members across the cell
    /// boundary, must not let two images (or a member and the image of a pair already
    /// represented the other way round) interact a second time.
    pub fn retain_contact_candidates(&mut self, keep: impl Fn(usize, usize) -> bool) {
        self.pairs.retain(|p| keep(p.i, p.j));
    }

    /// Body-frame vertices of particle `k` (about its centroid, rotation 0).
    pub fn local_vertices(&self, k: usize) -> &[Vec2] {
        &self.local[k * self.stride..k * self.stride + self.nv[k] as usize]
    }

    /// Vertices of particle `k` at displacement `u` and rotation `phi`, into `out`.
    pub fn placed_into(&self, k: usize, u: Vec2, phi: f64, out: &mut [Vec2]) -> usize {
        let (s, c) = phi.sin_cos();
        let x = self.x0[k] + u;
        let lv = self.local_vertices(k);
        for (o, v) in out.iter_mut().zip(lv) {
            *o = x + rot(s, c, v);
        }
        lv.len()
    }

    /// The deformation of bond `b` at `q` (linearized for [`BondKinematics::Linear`]).
    pub fn bond_deformation(&self, b: usize, q: &[f64]) -> BeamDeformation {
        let bd = &self.bonds[b];
        match self.params.kinematics {
            BondKinematics::Linear => {
                let qe = gather(q, bd.i, bd.j);
                let d = bd.b0 * nalgebra::Vector6::from_row_slice(&qe);
                let l0 = bd.beam.length0();
                BeamDeformation {
                    length: l0 * (1.0 + d[0]),
                    eps: d[0],
                    theta_i: d[1],
                    theta_j: d[2],
                    chord_rotation: q[3 * bd.i + 2] - d[1],
                }
            }
            BondKinematics::Corotational => bd.beam.deformation(&self.ends(bd, q)),
        }
    }

    /// Whether an assembly with the bonds `broken[k]` removed can produce a tangent outside the
    /// beams' pattern: an intact interface, or a contact law and a candidate pair that no intact
    /// bond holds (the pairs [`Self::assemble`] tests for contact). No geometry is evaluated.
    pub fn may_couple_beyond_beams(&self, broken: &[bool]) -> bool {
        let nb = self.bonds.len();
        (0..self.interfaces.len()).any(|k| !broken[nb + k])
            || self.law.is_some() && self.pairs.iter().any(|p| p.bond.is_none_or(|k| broken[k]))
    }

    /// Number of contacts in action at `q` with the bonds `broken[k]` removed (the contacts of
    /// [`Self::assemble`], without their forces).
    pub fn contacts_in_action(&self, q: &[f64], broken: &[bool]) -> usize {
        if self.law.is_none() {
            return 0;
        }
        let mut a = [Vec2::zeros(); MAX_VERTICES];
        let mut b = [Vec2::zeros(); MAX_VERTICES];
        let mut scratch = OverlapScratch::default();
        let mut n = 0;
        for p in &self.pairs {
            if let Some(k) = p.bond
                && !broken[k]
            {
                continue;
            }
            let ui = Vec2::new(q[3 * p.i], q[3 * p.i + 1]);
            let uj = Vec2::new(q[3 * p.j], q[3 * p.j + 1]);
            if (self.x0[p.j] + uj - self.x0[p.i] - ui).norm() >= self.radius[p.i] + self.radius[p.j]
            {
                continue;
            }
            let na = self.placed_into(p.i, ui, q[3 * p.i + 2], &mut a);
            let nb = self.placed_into(p.j, uj, q[3 * p.j + 2], &mut b);
            n += usize::from(overlap_in(&mut scratch, &a[..na], &b[..nb]).is_some());
        }
        n
    }

    /// The breaking measure (4.3) of bond `b` at `q` under `rule`.
    pub fn breaking(&self, b: usize, q: &[f64], rule: &Breaking) -> BreakCheck {
        rule.check(&self.bond_deformation(b, q))
    }

    fn ends(&self, b: &StaticBond, q: &[f64]) -> BeamEnds {
        BeamEnds {
            x_i: self.x0[b.i] + Vec2::new(q[3 * b.i], q[3 * b.i + 1]),
            phi_i: q[3 * b.i + 2],
            x_j: self.x0[b.j] + Vec2::new(q[3 * b.j], q[3 * b.j + 1]),
            phi_j: q[3 * b.j + 2],
        }
    }

    /// Evaluates every active element at `q` with the bonds `broken[k]` removed, handing each
    /// to `sink` (with its tangent if `with_tangent`). `history` is the committed state of the
    /// interfaces' integration points ([`Self::history_len`] entries; empty: virgin) from
    /// which their law steps to `q` ([`Self::interface_element`]).
    pub fn assemble(
        &self,
        q: &[f64],
        broken: &[bool],
        history: &[IpState],
        with_tangent: bool,
        sink: &mut impl Sink,
    ) -> AssemblyStats {
        debug_assert_eq!(q.len(), self.n_dofs());
        debug_assert_eq!(broken.len(), self.n_bonds());
        debug_assert!(history.is_empty() || history.len() == self.history_len());
        let mut st = AssemblyStats::default();
        for (k, b) in self.bonds.iter().enumerate() {
            if broken[k] {
                continue;
            }
            let dofs = dofs_of(b.i, b.j);
            let (r, kk, energy) = match self.params.kinematics {
                BondKinematics::Linear => {
                    let qe = nalgebra::Vector6::from_row_slice(&gather(q, b.i, b.j));
                    let r = b.k0 * qe;
                    (r, b.k0, 0.5 * qe.dot(&r))
                }
                BondKinematics::Corotational => {
                    let ends = self.ends(b, q);
                    let resp = b.beam.response(&ends);
                    let r = -resp.force_vector();
                    let kk = if with_tangent {
                        b.beam.tangent(&ends)
                    } else {
                        Matrix6::zeros()
                    };
                    (r, kk, resp.energy)
                }
            };
            let ra: [f64; 6] = r.into();
            let qe = gather(q, b.i, b.j);
            let mut mag = [0.0; 6];
            for (c, m) in mag.iter_mut().enumerate() {
                *m = qe[c].abs();
            }
            if self.params.kinematics == BondKinematics::Corotational {
                mag[0] += b.x_i0.x.abs();
                mag[1] += b.x_i0.y.abs();
                mag[3] += b.x_j0.x.abs();
                mag[4] += b.x_j0.y.abs();
            }
            for a in 0..6 {
                // Moment rows in the residual's scaling (divided by the length scale).
                let w = if a % 3 == 2 {
                    1.0 / self.length_scale
                } else {
                    1.0
                };
                let s: f64 = w * (0..6).map(|c| b.k0[(a, c)].abs() * mag[c]).sum::<f64>();
                st.round_off = st.round_off.max(ROUND_OFF_FACTOR * f64::EPSILON * s);
            }
            st.energy += energy;
            st.force_sum += (ra[0] * ra[0] + ra[1] * ra[1]).sqrt();
            st.elements += 1;
            sink.element(
                ElementKind::Beam(k),
                &dofs,
                &ra,
                with_tangent.then_some(&kk),
            );
        }
        let nb = self.bonds.len();
        let n_ip = self.n_ip;
        for (k, f) in self.interfaces.iter().enumerate() {
            if broken[nb + k] {
                continue;
            }
            let h = history.get(k * n_ip..(k + 1) * n_ip).unwrap_or(&[]);
            let e = self.interface_element(k, q, h, with_tangent, None);
            let qe = gather(q, f.i, f.j);
            let mut mag = [0.0; 6];
            for (c, m) in mag.iter_mut().enumerate() {
                *m = qe[c].abs();
            }
            if self.params.kinematics == BondKinematics::Corotational {
                mag[0] += self.x0[f.i].x.abs();
                mag[1] += self.x0[f.i].y.abs();
                mag[3] += self.x0[f.j].x.abs();
                mag[4] += self.x0[f.j].y.abs();
            }
            for a in 0..6 {
                let w = if a % 3 == 2 {
                    1.0 / self.length_scale
                } else {
                    1.0
                };
                let s: f64 = w * (0..6).map(|c| f.k0[(a, c)].abs() * mag[c]).sum::<f64>();
                st.round_off = st.round_off.max(ROUND_OFF_FACTOR * f64::EPSILON * s);
            }
            st.energy += e.energy;
            st.force_sum += e.force;
            st.elements += 1;
            sink.element(
                ElementKind::Interface(k),
                &dofs_of(f.i, f.j),
                &e.r,
                with_tangent.then_some(&e.k),
            );
        }
        let Some(law) = self.law else {
            return st;
        };
        // One working memory for every overlap of this assembly (clearing it per call was a
        // tenth of an FE² run).
        let mut scratch = OverlapScratch::default();
        for (k, p) in self.pairs.iter().enumerate() {
            if let Some(b) = p.bond
                && !broken[b]
            {
                continue;
            }
            let qe = gather(q, p.i, p.j);
            let mut witness = OverlapWitness::Unknown;
            let wanted = with_tangent.then_some(&mut witness);
            let Some(c) = self.contact(&law, p, &qe, &mut scratch, wanted) else {
                continue;
            };
            // The overlap comes from vertex positions known to ε|x|: its area, hence f_n, to
            // about ε |x| L E_p / d ≈ ε |x| E_p.
            let xs = (self.x0[p.i] + Vec2::new(qe[0], qe[1]))
                .norm()
                .max((self.x0[p.j] + Vec2::new(qe[3], qe[4])).norm())
                .max(self.length_scale);
            st.round_off = st
                .round_off
                .max(ROUND_OFF_FACTOR * f64::EPSILON * law.e_p * xs);
            st.energy += c.energy;
            st.force_sum += c.f_n.abs();
            st.elements += 1;
            st.contacts += 1;
            let dofs = dofs_of(p.i, p.j);
            if with_tangent {
                let kk = self.contact_tangent(&law, p, &qe, &mut scratch, witness);
                sink.element(ElementKind::Contact(k), &dofs, &c.r, Some(&kk));
            } else {
                sink.element(ElementKind::Contact(k), &dofs, &c.r, None);
            }
        }
        st
    }

    /// Internal forces of one contact for the pair DOFs `qe`, or `None` without overlap; with
    /// `witness`, also the overlap kernel's witness of the pair at `qe` (its topology), for
    /// [`Self::contact_tangent`] at the same `qe`. `witness` comes in as
    /// [`OverlapWitness::Unknown`], so the kernel takes its general path either way (bitwise
    /// the result of [`overlap_in`], which the residual-only calls use: it is inlined).
    fn contact(
        &self,
        law: &ContactLaw,
        p: &ContactCandidate,
        qe: &[f64; 6],
        scratch: &mut OverlapScratch,
        witness: Option<&mut OverlapWitness>,
    ) -> Option<PairForce> {
        let (ui, uj) = (Vec2::new(qe[0], qe[1]), Vec2::new(qe[3], qe[4]));
        let (xi, xj) = (self.x0[p.i] + ui, self.x0[p.j] + uj);
        if (xj - xi).norm() >= self.radius[p.i] + self.radius[p.j] {
            return None;
        }
        let mut a = [Vec2::zeros(); MAX_VERTICES];
        let mut b = [Vec2::zeros(); MAX_VERTICES];
        let na = self.placed_into(p.i, ui, qe[2], &mut a);
        let nb = self.placed_into(p.j, uj, qe[5], &mut b);
        let (a, b) = (&a[..na], &b[..nb]);
        let ov = match witness {
            Some(w) => overlap_witnessed(scratch, a, &boxed(a), b, &boxed(b), w)?,
            None => overlap_in(scratch, a, b)?,
        };
        Some(self.pair_force(law, p, xi, xj, &ov))
    }

    /// The pair force of (3.1)–(3.3) at rest for the overlap `ov` of the particles centred at
    /// `xi` and `xj`.
    fn pair_force(
        &self,
        law: &ContactLaw,
        p: &ContactCandidate,
        xi: Vec2,
        xj: Vec2,
        ov: &crate::geometry::Overlap,
    ) -> PairForce {
        let body = |x: Vec2, d: f64| Body {
            x,
            v: Vec2::zeros(),
            omega: 0.0,
            mass: 1.0,
            d,
        };
        let cf = law.force(ov, &body(xi, self.d[p.i]), &body(xj, self.d[p.j]));
        let f = cf.force_on_j;
        let len = (ov.p2 - ov.p1).norm().max(1e-300);
        // r = −(force and moment on the particle).
        PairForce {
            r: [f.x, f.y, -cf.moment_on_i, -f.x, -f.y, -cf.moment_on_j],
            f_n: cf.f_n,
            energy: 0.5 * cf.f_n * ov.area / len,
        }
    }

    /// Tangent of one contact, ∂r/∂q_e (module docs): exact, by forward differentiation of
    /// the force (3.1)–(3.3) at rest through the overlap's construction from its topology —
    /// P1 and P2 the crossings of the edge lines named by the overlap witness, the area the
    /// shoelace sum over P1, the chain of `b`, P2, the chain of `a` — with the vertices moving
    /// rigidly with their particles (∂x/∂u = I, ∂x/∂φ = e₃ × (x − x_c)). For an overlap without
    /// that topology (containment, shared edges, four crossings, a near-degenerate contact) the
    /// tangent is the central difference of [`Self::contact_tangent_differences`]. `witness`
    /// is what [`Self::contact`] left at the same `qe`.
    fn contact_tangent(
        &self,
        law: &ContactLaw,
        p: &ContactCandidate,
        qe: &[f64; 6],
        scratch: &mut OverlapScratch,
        witness: OverlapWitness,
    ) -> Matrix6<f64> {
        let (ui, uj) = (Vec2::new(qe[0], qe[1]), Vec2::new(qe[3], qe[4]));
        let (xi, xj) = (self.x0[p.i] + ui, self.x0[p.j] + uj);
        let mut ra = [Vec2::zeros(); MAX_VERTICES];
        let mut rb = [Vec2::zeros(); MAX_VERTICES];
        let na = self.rotated_into(p.i, qe[2], &mut ra);
        let nb = self.rotated_into(p.j, qe[5], &mut rb);
        let mut a = [Vec2::zeros(); MAX_VERTICES];
        let mut b = [Vec2::zeros(); MAX_VERTICES];
        shifted(xi, &ra[..na], &mut a);
        shifted(xj, &rb[..nb], &mut b);
        if let OverlapWitness::Crossings(topo) = witness {
            let pair = PairGeometry {
                xi,
                xj,
                a: &a[..na],
                b: &b[..nb],
                ra: &ra[..na],
                rb: &rb[..nb],
            };
            if let Some(k) = self.contact_tangent_exact(law, p, &pair, topo) {
                return k;
            }
        }
        self.contact_tangent_differences(law, p, qe, scratch)
    }

    /// Body-frame vertices of particle `k` rotated by `phi` (without the translation).
    fn rotated_into(&self, k: usize, phi: f64, out: &mut [Vec2; MAX_VERTICES]) -> usize {
        let (s, c) = phi.sin_cos();
        let lv = self.local_vertices(k);
        for (o, v) in out.iter_mut().zip(lv) {
            *o = rot(s, c, v);
        }
        lv.len()
    }

    /// The exact contact tangent of [`Self::contact_tangent`] for the two-crossing topology
    /// `[i1, j1, i2, j2]` (an [`OverlapWitness::Crossings`] of the call (a, b)); `None` if the
    /// construction degenerates (then the caller differentiates numerically).
    // `!(x > 0.0)` rather than `x <= 0.0`: a NaN must take the fall-back.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn contact_tangent_exact(
        &self,
        law: &ContactLaw,
        p: &ContactCandidate,
        g: &PairGeometry<'_>,
        topo: [u8; 4],
    ) -> Option<Matrix6<f64>> {
        let (n, m) = (g.a.len(), g.b.len());
        let [i1, j1, i2, j2] = topo.map(usize::from);
        if i1 >= n || i2 >= n || j1 >= m || j2 >= m {
            return None;
        }
        let next = |k: usize, len: usize| if k + 1 == len { 0 } else { k + 1 };
        // A vertex x = x_c + R(φ) l of the particle whose DOFs start at `lane`.
        let vertex = |lane: usize, x: Vec2, r: Vec2| {
            let mut dx = [0.0; 6];
            let mut dy = [0.0; 6];
            dx[lane] = 1.0;
            dx[lane + 2] = -r.y;
            dy[lane + 1] = 1.0;
            dy[lane + 2] = r.x;
            DVec {
                x: Dual { v: x.x, d: dx },
                y: Dual { v: x.y, d: dy },
            }
        };
        let va = |k: usize| vertex(0, g.a[k], g.ra[k]);
        let vb = |k: usize| vertex(3, g.b[k], g.rb[k]);
        // The crossing of the line a0 a1 with the line q r.
        let crossing = |a0: DVec, a1: DVec, q: DVec, r: DVec| -> Option<DVec> {
            let f = a1.sub(a0);
            let e = r.sub(q);
            let den = f.cross(e);
            if !(den.v != 0.0) {
                return None;
            }
            Some(a0.add(f.scale(q.sub(a0).cross(e) / den)))
        };
        let p1 = crossing(va(i1), va(next(i1, n)), vb(j1), vb(next(j1, m)))?;
        let p2 = crossing(va(i2), va(next(i2, n)), vb(j2), vb(next(j2, m)))?;
        // Shoelace about P1 over P1, b_{j1+1} … b_{j2}, P2, a_{i2+1} … a_{i1}.
        let ns = if i1 >= i2 { i1 - i2 } else { i1 + n - i2 };
        let nc = if j2 >= j1 { j2 - j1 } else { j2 + m - j1 };
        let mut twice = Dual::c(0.0);
        let mut prev = p1;
        let mut add = |v: DVec| {
            twice = twice + prev.sub(p1).cross(v.sub(p1));
            prev = v;
        };
        let mut k = j1;
        for _ in 0..nc {
            k = next(k, m);
            add(vb(k));
        }
        add(p2);
        let mut k = i2;
        for _ in 0..ns {
            k = next(k, n);
            add(va(k));
        }
        let area = 0.5 * twice;
        if !(area.v > 0.0) {
            return None;
        }
        // The force of ContactLaw::force at rest (no viscous or friction part).
        let chord = p2.sub(p1);
        let len = (chord.x * chord.x + chord.y * chord.y).sqrt();
        if !(len.v > 0.0) {
            return None;
        }
        let mut t = DVec {
            x: chord.x / len,
            y: chord.y / len,
        };
        let r = g.xj - g.xi;
        if -t.y.v * r.x + t.x.v * r.y < 0.0 {
            t = DVec { x: -t.x, y: -t.y };
        }
        let nrm = DVec { x: -t.y, y: t.x };
        let inv_dc = 1.0 / self.d[p.i] + 1.0 / self.d[p.j];
        let f_n = (law.e_p * inv_dc) * area;
        let f = nrm.scale(f_n);
        let mid = p1.add(p2).scale(Dual::c(0.5));
        let centre = |lane: usize, x: Vec2| DVec {
            x: Dual::with(x.x, lane, 1.0),
            y: Dual::with(x.y, lane + 1, 1.0),
        };
        let neg_f = DVec { x: -f.x, y: -f.y };
        let moment_i = mid.sub(centre(0, g.xi)).cross(neg_f);
        let moment_j = mid.sub(centre(3, g.xj)).cross(f);
        let res = [f.x, f.y, -moment_i, -f.x, -f.y, -moment_j];
        Some(Matrix6::from_fn(|row, col| res[row].d[col]))
    }

    /// Central-difference tangent of one contact: the fall-back of [`Self::contact_tangent`]
    /// where the overlap has no two-crossing topology to differentiate.
    ///
    /// The twelve perturbed evaluations give bitwise the forces [`Self::contact`] gives at
    /// the perturbed DOFs; they only share work: a translation moves a polygon without
    /// rotating it, so its rotated body-frame vertices are computed once per particle (the
    /// same `x + R v` sums as [`Self::placed_into`]), and the overlap kernel is handed the
    /// crossing topology of the previous evaluation as a witness ([`overlap_witnessed`]:
    /// checked exactly, a perturbation of 1e-7 diameters almost never changes it, and the
    /// result does not depend on the witness).
    fn contact_tangent_differences(
        &self,
        law: &ContactLaw,
        p: &ContactCandidate,
        qe: &[f64; 6],
        scratch: &mut OverlapScratch,
    ) -> Matrix6<f64> {
        let hx = FD_STEP * 0.5 * (self.d[p.i] + self.d[p.j]);
        let mut ra = [Vec2::zeros(); MAX_VERTICES];
        let mut rb = [Vec2::zeros(); MAX_VERTICES];
        let na = self.rotated_into(p.i, qe[2], &mut ra);
        let nb = self.rotated_into(p.j, qe[5], &mut rb);
        let mut witness = OverlapWitness::Unknown;
        let mut a = [Vec2::zeros(); MAX_VERTICES];
        let mut b = [Vec2::zeros(); MAX_VERTICES];
        let mut eval = |q: &[f64; 6], witness: &mut OverlapWitness| -> [f64; 6] {
            let (ui, uj) = (Vec2::new(q[0], q[1]), Vec2::new(q[3], q[4]));
            let (xi, xj) = (self.x0[p.i] + ui, self.x0[p.j] + uj);
            if (xj - xi).norm() >= self.radius[p.i] + self.radius[p.j] {
                return [0.0; 6];
            }
            // Rotation perturbations re-place that particle, translations shift the rotated
            // vertices: either way the vertices are those of `placed_into`, bitwise.
            if q[2] == qe[2] {
                shifted(xi, &ra[..na], &mut a);
            } else {
                self.placed_into(p.i, ui, q[2], &mut a);
            }
            if q[5] == qe[5] {
                shifted(xj, &rb[..nb], &mut b);
            } else {
                self.placed_into(p.j, uj, q[5], &mut b);
            }
            let (a, b) = (&a[..na], &b[..nb]);
            let (ab, bb) = (boxed(a), boxed(b));
            overlap_witnessed(scratch, a, &ab, b, &bb, witness)
                .map_or([0.0; 6], |ov| self.pair_force(law, p, xi, xj, &ov).r)
        };
        let mut k = Matrix6::zeros();
        for c in 0..6 {
            let h = if c % 3 == 2 { FD_STEP } else { hx };
            let mut qp = *qe;
            let mut qm = *qe;
            qp[c] += h;
            qm[c] -= h;
            let rp = eval(&qp, &mut witness);
            let rm = eval(&qm, &mut witness);
            for r in 0..6 {
                k[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
            }
        }
        k
    }
}

/// The placed polygons of a contact pair and their rotated body-frame vertices.
struct PairGeometry<'g> {
    xi: Vec2,
    xj: Vec2,
    a: &'g [Vec2],
    b: &'g [Vec2],
    ra: &'g [Vec2],
    rb: &'g [Vec2],
}

/// `x + r` for the rotated body-frame vertices `r`, into `out`: the vertices
/// [`StaticModel::placed_into`] gives (bitwise: the same sums) for a particle centred at `x`.
#[inline]
fn shifted(x: Vec2, r: &[Vec2], out: &mut [Vec2]) {
    for (o, r) in out.iter_mut().zip(r) {
        *o = x + r;
    }
}

/// Bounding box `[x_min, y_min, x_max, y_max]` of placed vertices, as the overlap kernel takes
/// it.
#[inline]
fn boxed(v: &[Vec2]) -> [f64; 4] {
    let (lo, hi) = bounding_box(v);
    [lo.x, lo.y, hi.x, hi.y]
}

struct PairForce {
    r: [f64; 6],
    f_n: f64,
    energy: f64,
}

#[inline]
fn dofs_of(i: usize, j: usize) -> [usize; 6] {
    [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2]
}

#[inline]
fn gather(q: &[f64], i: usize, j: usize) -> [f64; 6] {
    [
        q[3 * i],
        q[3 * i + 1],
        q[3 * i + 2],
        q[3 * j],
        q[3 * j + 1],
        q[3 * j + 2],
    ]
}

/// Distance between two convex polygons given by body-frame vertices and centres (0 when
/// they touch or overlap): the smallest vertex-to-edge distance either way.
fn polygon_distance(a: &[Vec2], ca: Vec2, b: &[Vec2], cb: Vec2) -> f64 {
    let seg = |p: Vec2, s0: Vec2, s1: Vec2| {
        let t = s1 - s0;
        let l2 = t.norm_squared();
        let u = if l2 > 0.0 {
            ((p - s0).dot(&t) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (s0 + u * t)).norm()
    };
    let mut d = f64::INFINITY;
    for (pv, pc, qv, qc) in [(a, ca, b, cb), (b, cb, a, ca)] {
        for v in pv {
            let p = pc + v;
            for k in 0..qv.len() {
                let s0 = qc + qv[k];
                let s1 = qc + qv[(k + 1) % qv.len()];
                d = d.min(seg(p, s0, s1));
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two irregular polygons with a contact law, and a sweep of relative placements and
    /// rotations (thin and deep overlaps, chains of every length) of which those in contact are
    /// handed to `check`; asserts that at least 100 of the 200 are.
    fn sweep(check: impl Fn(&StaticModel, &ContactLaw, &ContactCandidate, &[f64; 6], usize)) {
        let a = Polygon::regular(5, Vec2::new(0.0, 0.0), 1.0, 0.1).unwrap();
        let b = Polygon::regular(7, Vec2::new(1.8, 0.05), 0.9, 0.3).unwrap();
        let params = StaticsParams {
            beam: None,
            contact_stiffness: Some(2.0e4),
            kinematics: BondKinematics::Linear,
        };
        let m = StaticModel::new(&[a, b], &[], params).unwrap();
        let law = m.law.unwrap();
        let p = m.contact_candidates()[0];
        let mut scratch = OverlapScratch::default();
        let mut checked = 0;
        for k in 0..200 {
            let t = k as f64 * 0.37;
            let qe = [
                0.05 * t.sin(),
                0.2 * (1.3 * t).cos(),
                0.4 * (0.7 * t).sin(),
                -0.05 - 0.1 * (0.9 * t).sin().abs(),
                0.1 * (1.1 * t).sin(),
                -0.5 * (0.5 * t).cos(),
            ];
            if m.contact(&law, &p, &qe, &mut scratch, None).is_some() {
                checked += 1;
                check(&m, &law, &p, &qe, k);
            }
        }
        assert!(checked >= 100, "only {checked} placements in contact");
    }

    /// The plain central differences of the pair force: twelve independent
    /// [`StaticModel::contact`] calls at the perturbed DOFs.
    fn plain_differences(
        m: &StaticModel,
        law: &ContactLaw,
        p: &ContactCandidate,
        qe: &[f64; 6],
    ) -> Matrix6<f64> {
        let hx = FD_STEP * 0.5 * (m.d[p.i] + m.d[p.j]);
        let mut fresh = OverlapScratch::default();
        let mut k = Matrix6::zeros();
        for c in 0..6 {
            let h = if c % 3 == 2 { FD_STEP } else { hx };
            let (mut qp, mut qm) = (*qe, *qe);
            qp[c] += h;
            qm[c] -= h;
            let mut plain = |q: &[f64; 6]| {
                m.contact(law, p, q, &mut fresh, None)
                    .map_or([0.0; 6], |x| x.r)
            };
            let (rp, rm) = (plain(&qp), plain(&qm));
            for r in 0..6 {
                k[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
            }
        }
        k
    }

    /// The shared-work central differences (the fall-back) equal the plain ones bitwise.
    #[test]
    fn contact_differences_equal_plain_central_differences_bitwise() {
        sweep(|m, law, p, qe, k| {
            let fast = m.contact_tangent_differences(law, p, qe, &mut OverlapScratch::default());
            let plain = plain_differences(m, law, p, qe);
            for (r, c) in (0..6).flat_map(|r| (0..6).map(move |c| (r, c))) {
                assert_eq!(
                    fast[(r, c)].to_bits(),
                    plain[(r, c)].to_bits(),
                    "placement {k}, entry ({r}, {c}): {} vs {}",
                    fast[(r, c)],
                    plain[(r, c)]
                );
            }
        });
    }

    /// The exact contact tangent equals the central differences to their own accuracy: the
    /// truncation error O(h²) with h = 1e-7 diameters is ~1e-14, the round-off of the force
    /// over 2h about ε/h ≈ 1e-9 of the largest entry; bound 1e-7 of the largest entry. Every
    /// placement of the sweep takes the exact path (two-crossing overlaps), and the tangent is
    /// not symmetric in general (the moment arms move with the contact point) — so the check
    /// covers all 36 entries.
    #[test]
    fn exact_contact_tangent_equals_central_differences() {
        let worst = std::cell::Cell::new(0.0f64);
        sweep(|m, law, p, qe, k| {
            let mut scratch = OverlapScratch::default();
            let mut witness = OverlapWitness::Unknown;
            m.contact(law, p, qe, &mut scratch, Some(&mut witness));
            let exact = m.contact_tangent(law, p, qe, &mut scratch, witness);
            let plain = plain_differences(m, law, p, qe);
            let scale = plain.amax();
            let err = (exact - plain).amax() / scale;
            worst.set(worst.get().max(err));
            assert!(err <= 1e-7, "placement {k}: relative difference {err:.2e}");
            // The exact path was taken: the fall-back would equal the differences bitwise.
            assert!(exact != plain, "placement {k}: the fall-back was taken");
        });
        println!(
            "worst relative difference to central differences: {:.2e}",
            worst.get()
        );
    }
}
