//! Micropolar averages of an RVE (seed sect. 8.2–8.4): stress (8.22) with its contact and
//! cohesive parts and the volume adjustment (8.37), stress moment and couple stress (8.25)
//! with the boundary moments (8.16), the volume term (8.39), strains (8.26)–(8.27), curvature
//! (8.28), velocity and curvature-rate gradients (8.29)–(8.30) and the restricted Hill
//! condition (8.33)–(8.34) ([`super::hill`]).
//!
//! # Loads from outside (8.15)–(8.16)
//! For every member `i` of the RVE, every interaction with a particle that is not a member (or
//! with [`super::EXTERNAL`]) is an outward interaction. Its force `f` on `i` is reduced to the
//! centre `x_i` ("statically equivalent transfer", fig. 8.3): it contributes `f` to the
//! resultant `f^(i)` and `l × f` (`l` from `x_i` to the application point; zero for beams and
//! loads at the centres) plus its intrinsic moment (beam end moment) to `m̄^(i)`. These are the
//! boundary particles of the RVE; should a contact form later between an interior member and a
//! non-member (the composition is fixed, sect. 8.4.1), it is included as well, so that the
//! boundary sums always equal the corresponding volume sums of the member set.
//!
//! # Configuration and centre
//! The dynamic quantities (T, M̃, M̄, T^vol, the Hill powers) use the current positions,
//! `r = x_i − c` from the RVE centre `c`, and `V₂` of the current polygon through the boundary
//! centres: the Cauchy-type average, for which the angular-momentum balance (8.17) ties the
//! stress asymmetry to the boundary moments exactly, `V₂ (T_12 − T_21) = Σ m̄^(i)` in static
//! equilibrium. `⟨T⟩` does not depend on `c` when `Σ f^(i) = 0` (equilibrium); `⟨M̄⟩` changes
//! by `−(T_12 − T_21)(c' − c)` when `c` moves to `c'`, so it is independent of `c` only for a
//! symmetric stress; `⟨M̃⟩` always depends on it.
//!
//! The centre is the area centroid `x̄` of the current polygon `∂R₂` unless another point is
//! given. Why: (8.25)₂ comes from (8.21) with `A = M̃ + M̄`, whose divergence vanishes; split
//! "by reasons", the couple stress alone has `div M̄ = T_12 − T_21 ≠ 0` (8.14; DESIGN.md's
//! index order), and its volume average is `(1/V) ∮ (M̄·n) (x − c) da − (1/V) ∫ (x − c) div M̄
//! dv`. The boundary sum is (8.25)₂; the dropped volume term is `−(x̄ − c)(T_12 − T_21)` for
//! an asymmetry uniform over the RVE, and vanishes only for `c = x̄` (then the boundary sum
//! alone is the volume average, whatever the asymmetry). Measured from the base particle instead (the seed's "centre",
//! which may sit half a particle off the centroid of a small RVE), `⟨M̄⟩` of an RVE_5 in a shear
//! band picks up a spurious `|T_12 − T_21| |x_b − x̄|`: the asymmetry times a lever arm.
//!
//! The displacement-based kinematic quantities (8.26)–(8.28) are linear kinematics referred
//! to the reference configuration, as the seed stores `Δw^i`, `n^i` at the start (sect.
//! 8.3.2, 8.4.1): `⟨grad u⟩ = (1/V₂⁰) ∮₀ u ⊗ n dA` with `u = x − X`, exact for any affine
//! `u(X)`. The rates (8.29)–(8.30) are the seed's *spatial* gradients, on the current polygon.
//!
//! # The volume adjustment (8.36)–(8.37)
//! A contact force acts at its contact point `x_c`, about half a particle outside `∂R₂`. The
//! reduction to the centres (8.22) keeps the moments but refers the forces to the smaller
//! polygon: for a uniform stress σ the reduced sum is `Σ f_c ⊗ x_M ≈ σ π r_c r₂` (with `r_c`
//! the radius of the ring of contact points), so `(1/V₂) Σ f_c ⊗ x_M` overestimates σ by
//! `r_c/r₂ = 1 + Δr/r`, the more the smaller the RVE (fig. 8.7 (a): RVE_5 20 % over RVE_19).
//! The seed's derivation (8.36) starts from the traditional stress of the contact forces at
//! their points over the area they enclose, `(1/V₁) Σ f_c ⊗ x_c` (exact for a uniform stress:
//! the contact points lie on the outline of the members, whose enclosed area is `V₁`), and
//! approximates it by a scalar multiple of the reduced sum, `(1 + Δr/r)(1/V₁) Σ f_c ⊗ x_M`,
//! keeping the reduced sum's asymmetry (the couple stresses' counterpart, (8.14)). Two ways to
//! get the scalar ([`Adjustment`]):
//!
//! * [`Adjustment::ContactPoints`] (default): `1 + Δr/r` measured on the RVE's own outward
//!   contacts, the least-squares scalar `α` with `α Σ f_c ⊗ r_M ≈ Σ f_c ⊗ r_c`
//!   (`α = ⟨C, R⟩/⟨R, R⟩`, Frobenius products), i.e. (8.36) without its circle approximation.
//!   On `biaxial_dense` the sample means of RVE_5, RVE_9, RVE_19 then agree with each other and
//!   with the specimen's wall stress to about 1 % (the circle form leaves RVE_5 7 % low).
//! * [`Adjustment::Perimeter`]: the seed's (8.37), `1 + Δr/r = ∂R₁/∂R₂` from the circles of
//!   areas `V₁`, `V₂`, `∂R₁/∂R₂ = √(V₁/V₂)`, so `⟨T_c⟩ = √(V₂/V₁) (1/V₂) Σ f_c ⊗ r`.
//!
//! Erratum: the printed (8.36)–(8.37) divide by `V₂` where the derivation needs `V₁`
//! (`(∂R₁/∂R₂)/V₂` and `(∂R₂/∂R₁)/V₁`, not even equal to each other for circles); read literally
//! the factor would *raise* the contact stress of a small RVE, while fig. 8.7 shows the
//! adjustment lowering RVE_5 onto the macroscopic curve. The consistent form is
//! `(∂R₁/∂R₂)(1/V₁) = (∂R₂/∂R₁)(1/V₂)`. The cohesive and external parts, the couple stresses
//! and the kinematics use `V₂` unadjusted, as the seed prescribes (beams act at the centres).
//! That part is not exact either: on a regular beam lattice the cohesive (8.22) over `V₂`
//! exceeds the lattice stress by the strip of bonds along `∂R₂` that lies half outside (14 %
//! for RVE_5, 3 % for RVE_19; a test), while the traditional `t_cut` is exact. `V₁` follows
//! the deformation of the polygon, `V₁ = V₁⁰ V₂/V₂⁰` (rigid particles: the enclosed area
//! changes with the gaps between them).
//!
//! # The skew strain (8.27) — reading
//! The volume term of (8.27) is the volume average of the particle rotations. Printed as
//! `(1/V_R) Σ V^i φ^i` with `V_R = V₂` it would give `V₁/V₂ ≠ 1` times φ for a uniform
//! rotation; it is normalized by the members' own area, `⟨φ⟩ = Σ A_i φ_i / Σ A_i`, so that a
//! rigid rotation gives `⟨ε̄⟩ = 0` exactly.
//!
//! # Two cross-checks
//! * `t_cut`: the traditional Love–Weber form — every outward force at its cut point (the
//!   contact or spring point; a beam's midpoint; a load at the centre) over `V₁`. For a regular
//!   lattice in a uniform state it is exact for every member set (the cells' edges are the bond
//!   cuts), which the seed's reduction to the centres is not.
//! * `t_virial`: the volume form `−(1/V₂) Σ_internal f_i ⊗ (x_i − x_j)` over the interactions
//!   inside the RVE. In static equilibrium of every member it equals the unadjusted (8.22);
//!   with inertia `⟨T_c⟩ − ⟨T^vol⟩ = t_virial` (8.39).

use super::hill::Hill;
use super::rve::{Assembly, Rve};
use super::{Application, EXTERNAL, InteractionKind, InteractionSet, State, Vec2};
use crate::geometry::cross;
use nalgebra::Matrix2;

/// How the contact part of the stress is referred to the traditional volume (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Adjustment {
    /// No adjustment: `(1/V₂) Σ f_c ⊗ r`.
    None,
    /// `1 + Δr/r` from the RVE's own contact points (8.36) (default).
    #[default]
    ContactPoints,
    /// `1 + Δr/r = ∂R₁/∂R₂ = √(V₁/V₂)` (8.37).
    Perimeter,
}

/// Options of the micropolar averages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MicropolarOptions {
    /// The volume adjustment of the contact part of the stress (default: from the contact
    /// points).
    pub adjustment: Adjustment,
    /// The point positions are measured from (current configuration); `None`: the area
    /// centroid of the current polygon `∂R₂` (module doc: the only choice for which (8.25)₂ is
    /// the volume average of the couple stress when the stress is not symmetric).
    pub centre: Option<Vec2>,
}

impl Default for MicropolarOptions {
    fn default() -> Self {
        MicropolarOptions {
            adjustment: Adjustment::ContactPoints,
            centre: None,
        }
    }
}

/// The micropolar averages of one RVE (units: kN, cm; stresses kN/cm², couple stresses kN/cm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MicropolarAverages {
    /// `⟨T⟩` (8.22): `contact_factor · t_contact + t_cohesive + t_external`.
    pub t: Matrix2<f64>,
    /// Contact part of (8.22) over `V₂`, before the adjustment.
    pub t_contact: Matrix2<f64>,
    /// Cohesive part (beams, interfaces) over `V₂`.
    pub t_cohesive: Matrix2<f64>,
    /// Part of the external loads (walls are contacts; this is prescribed loads and reactions).
    pub t_external: Matrix2<f64>,
    /// Multiplier of the contact part: `(1 + Δr/r) V₂/V₁` with the adjustment, 1 without.
    pub contact_factor: f64,
    /// `1 + Δr/r` measured on the outward contacts (module doc; `√(V₁/V₂)` when the RVE has
    /// no outward contact).
    pub lever_ratio: f64,
    /// `⟨T^vol⟩ = (1/V₂) Σ_members m ẍ ⊗ r` (8.39), if masses and accelerations were given;
    /// the complete stress is `t − t_vol`.
    pub t_vol: Option<Matrix2<f64>>,
    /// Traditional stress: forces at their cut points over `V₁` (module doc).
    pub t_cut: Matrix2<f64>,
    /// Volume (virial) form over the internal interactions (module doc).
    pub t_virial: Matrix2<f64>,
    /// `⟨M̄⟩ = (1/V₂) Σ m̄^(i) r^(i)` (8.25)₂.
    pub m_bar: Vec2,
    /// Contact part of `⟨M̄⟩` (the eccentricity moments of the contact forces).
    pub m_bar_contact: Vec2,
    /// `⟨M̃⟩ = (1/V₂) Σ (r^(i) × f^(i)) r^(i)` (8.25)₁.
    pub m_tilde: Vec2,
    /// `⟨ε̄_sym⟩` (8.26).
    pub eps_sym: Matrix2<f64>,
    /// `⟨ε̄_skw⟩` (8.27).
    pub eps_skw: Matrix2<f64>,
    /// `⟨ε̄⟩ = ⟨ε̄_sym⟩ + ⟨ε̄_skw⟩ = ⟨grad u⟩ + E·⟨φ⟩`.
    pub eps: Matrix2<f64>,
    /// Area-weighted mean rotation of the members.
    pub phi_mean: f64,
    /// `⟨κ̄⟩` (8.28).
    pub kappa: Vec2,
    /// `⟨L⟩` (8.29) on the current polygon, if velocities were given.
    pub l: Option<Matrix2<f64>>,
    /// `⟨κ̇⟩` (8.30), if angular velocities were given.
    pub kappa_dot: Option<Vec2>,
    /// Restricted Hill condition (8.33)–(8.34), if velocities and angular velocities were given.
    pub hill: Option<Hill>,
    /// Current `V₂`.
    pub v2: f64,
    /// Current `V₁ = V₁⁰ V₂/V₂⁰`.
    pub v1: f64,
    /// `Σ f^(i)`: the force balance of the RVE (zero in equilibrium).
    pub force_sum: Vec2,
    /// `Σ (r^(i) × f^(i) + m̄^(i))`: its moment balance about `c` (8.17).
    pub moment_sum: f64,
}

impl MicropolarAverages {
    /// `|⟨M̄⟩| = √(M̄_31² + M̄_32²)` (fig. 8.12).
    pub fn couple_stress_norm(&self) -> f64 {
        self.m_bar.norm()
    }

    /// `⟨T_12⟩ − ⟨T_21⟩` (fig. 8.13).
    pub fn asymmetry(&self) -> f64 {
        self.t[(0, 1)] - self.t[(1, 0)]
    }

    /// The unadjusted stress `t_contact + t_cohesive + t_external`.
    pub fn t_unadjusted(&self) -> Matrix2<f64> {
        self.t_contact + self.t_cohesive + self.t_external
    }
}

/// Outward loads of the members of one RVE, filled by [`outward_loads`].
#[derive(Debug, Clone, Default)]
pub struct Loads {
    /// Per member (index in `Rve::members`): contact, cohesive, external resultant forces.
    pub f_contact: Vec<Vec2>,
    pub f_cohesive: Vec<Vec2>,
    pub f_external: Vec<Vec2>,
    /// Per member: boundary moments `m̄^(i)` of (8.16) by part.
    pub m_contact: Vec<f64>,
    pub m_cohesive: Vec<f64>,
    pub m_external: Vec<f64>,
    /// `Σ f ⊗ (x_cut − c)` over the outward interactions (not yet divided by V₁).
    pub cut_moment: Matrix2<f64>,
    /// `−Σ_internal f_i ⊗ (x_i − x_j)` (not yet divided by V₂).
    pub virial: Matrix2<f64>,
    /// `Σ f_c ⊗ (x_c − c)` over the outward contacts (their part of `cut_moment`).
    pub cut_contact: Matrix2<f64>,
    /// Membership stamps by particle (`stamp[k] == tag`: k is a member of the RVE being
    /// evaluated): O(1) lookups instead of a binary search of the member list per interaction,
    /// which was most of [`outward_loads`]' time. Scratch, reused across RVEs.
    stamp: Vec<u32>,
    tag: u32,
}

impl Loads {
    /// Resultant outward force `f^(i)` of member `l` (8.15).
    pub fn force(&self, l: usize) -> Vec2 {
        self.f_contact[l] + self.f_cohesive[l] + self.f_external[l]
    }

    /// Boundary moment `m̄^(i)` of member `l` (8.16).
    pub fn moment(&self, l: usize) -> f64 {
        self.m_contact[l] + self.m_cohesive[l] + self.m_external[l]
    }
}

/// Collects the loads from outside on every member of `rve` (module doc), and the
/// cut-point and virial sums about `c`.
pub fn outward_loads(
    rve: &Rve,
    state: &State<'_>,
    inter: &InteractionSet,
    c: Vec2,
    out: &mut Loads,
) {
    let n = rve.members.len();
    for v in [&mut out.f_contact, &mut out.f_cohesive, &mut out.f_external] {
        v.clear();
        v.resize(n, Vec2::zeros());
    }
    for v in [&mut out.m_contact, &mut out.m_cohesive, &mut out.m_external] {
        v.clear();
        v.resize(n, 0.0);
    }
    out.cut_moment = Matrix2::zeros();
    out.virial = Matrix2::zeros();
    out.cut_contact = Matrix2::zeros();
    let x = state.x;
    if out.stamp.len() < x.len() || out.tag == u32::MAX {
        out.stamp.clear();
        out.stamp.resize(x.len(), 0);
        out.tag = 0;
    }
    out.tag += 1;
    let tag = out.tag;
    for &m in &rve.members {
        out.stamp[m] = tag;
    }
    let stamp = &out.stamp;
    let is_member = |k: usize| k != EXTERNAL && stamp.get(k) == Some(&tag);
    for (l, &m) in rve.members.iter().enumerate() {
        let xm = x[m];
        for &e in inter.of(m) {
            let e = &inter.list[e as usize];
            let (on_i, partner) = if e.i == m { (true, e.j) } else { (false, e.i) };
            if on_i && e.j == m {
                continue;
            }
            let f = if on_i { e.force_on_i } else { -e.force_on_i };
            if is_member(partner) {
                // Internal: count once, from the `i` end.
                if on_i {
                    let xj = x[partner];
                    out.virial -= f * (xm - xj).transpose();
                }
                continue;
            }
            let intrinsic = if on_i { e.moment_on_i } else { e.moment_on_j };
            let (ecc, cut) = match e.application {
                Application::Point(p) => (cross(p - xm, f), p),
                Application::Centres => {
                    let cut = if partner == EXTERNAL || e.kind == InteractionKind::External {
                        xm
                    } else {
                        0.5 * (xm + x[partner])
                    };
                    (0.0, cut)
                }
            };
            let mom = ecc + intrinsic;
            match e.kind {
                InteractionKind::Contact => {
                    out.f_contact[l] += f;
                    out.m_contact[l] += mom;
                    out.cut_contact += f * (cut - c).transpose();
                }
                InteractionKind::Beam | InteractionKind::Interface => {
                    out.f_cohesive[l] += f;
                    out.m_cohesive[l] += mom;
                }
                InteractionKind::External => {
                    out.f_external[l] += f;
                    out.m_external[l] += mom;
                }
            }
            out.cut_moment += f * (cut - c).transpose();
        }
    }
}

/// Current area of the polygon through the boundary centres.
pub fn current_v2(rve: &Rve, x: &[Vec2]) -> f64 {
    let b = &rve.boundary;
    let nb = b.len();
    (0..nb)
        .map(|i| 0.5 * cross(x[b[i]], x[b[(i + 1) % nb]]))
        .sum()
}

/// Area centroid of the current polygon through the boundary centres (the default centre of
/// the dynamic averages, module doc).
pub fn current_centroid(rve: &Rve, x: &[Vec2]) -> Vec2 {
    let b = &rve.boundary;
    let nb = b.len();
    let (mut a, mut c) = (0.0, Vec2::zeros());
    for i in 0..nb {
        let (p, q) = (x[b[i]], x[b[(i + 1) % nb]]);
        let w = cross(p, q);
        a += w;
        c += w * (p + q);
    }
    c / (3.0 * a)
}

/// `(1/V) Σ_segments ½ (a_i + a_{i+1}) ⊗ (Δw n)_i` over the current polygon (`Δw n` = the
/// segment vector turned clockwise) for the per-boundary-particle vectors `a`.
fn current_boundary_gradient(rve: &Rve, x: &[Vec2], a: impl Fn(usize) -> Vec2) -> Matrix2<f64> {
    let b = &rve.boundary;
    let nb = b.len();
    let mut g = Matrix2::zeros();
    for i in 0..nb {
        let (p, q) = (b[i], b[(i + 1) % nb]);
        let t = x[q] - x[p];
        let wn = Vec2::new(t.y, -t.x);
        g += 0.5 * (a(p) + a(q)) * wn.transpose();
    }
    g
}

/// The micropolar averages of `rve` in `state` (module doc). `loads` is a reusable buffer.
pub fn micropolar(
    rve: &Rve,
    asm: &Assembly,
    state: &State<'_>,
    inter: &InteractionSet,
    opts: &MicropolarOptions,
    loads: &mut Loads,
) -> MicropolarAverages {
    let x = state.x;
    let c = opts.centre.unwrap_or_else(|| current_centroid(rve, x));
    outward_loads(rve, state, inter, c, loads);
    let v2 = current_v2(rve, x);
    let v1 = rve.v1 * v2 / rve.v2;

    // --- dynamic quantities (8.15)–(8.25), (8.39) ---------------------------------------
    let (mut tc, mut tb, mut te) = (Matrix2::zeros(), Matrix2::zeros(), Matrix2::zeros());
    let (mut mb, mut mbc, mut mt) = (Vec2::zeros(), Vec2::zeros(), Vec2::zeros());
    let mut fsum = Vec2::zeros();
    let mut msum = 0.0;
    for (l, &m) in rve.members.iter().enumerate() {
        let f = loads.force(l);
        let mm = loads.moment(l);
        if f == Vec2::zeros() && mm == 0.0 {
            continue;
        }
        let r = x[m] - c;
        tc += loads.f_contact[l] * r.transpose();
        tb += loads.f_cohesive[l] * r.transpose();
        te += loads.f_external[l] * r.transpose();
        mb += mm * r;
        mbc += loads.m_contact[l] * r;
        mt += cross(r, f) * r;
        fsum += f;
        msum += cross(r, f) + mm;
    }
    // (8.36): the scalar that best maps the reduced contact sum onto the contact-point sum.
    let rr = tc.norm_squared();
    let lever_ratio = if rr > 0.0 {
        loads.cut_contact.dot(&tc) / rr
    } else {
        (v1 / v2).sqrt()
    };
    let contact_factor = match opts.adjustment {
        Adjustment::None => 1.0,
        Adjustment::ContactPoints => lever_ratio * v2 / v1,
        Adjustment::Perimeter => (v2 / v1).sqrt(),
    };
    let (tc, tb, te) = (tc / v2, tb / v2, te / v2);
    let t_vol = state.inertia.map(|(mass, acc)| {
        let mut s = Matrix2::zeros();
        for &m in &rve.members {
            s += mass[m] * acc[m] * (x[m] - c).transpose();
        }
        s / v2
    });

    // --- kinematic quantities (8.26)–(8.28), reference polygon ----------------------------
    let xr = asm.centres();
    let b = &rve.boundary;
    let nb = b.len();
    let mut gu = Matrix2::zeros();
    let mut kap = Vec2::zeros();
    for i in 0..nb {
        let (p, q) = (b[i], b[(i + 1) % nb]);
        let wn = rve.widths[i] * rve.normals[i];
        let u = (x[p] - xr[p]) + (x[q] - xr[q]);
        gu += 0.5 * u * wn.transpose();
        kap += 0.5 * (state.phi[p] + state.phi[q]) * wn;
    }
    gu /= rve.v2;
    kap /= rve.v2;
    let areas = asm.areas();
    let phi_mean = rve
        .members
        .iter()
        .map(|&m| areas[m] * state.phi[m])
        .sum::<f64>()
        / rve.solid_area;
    let eps_sym = 0.5 * (gu + gu.transpose());
    let eps_skw = 0.5 * (gu - gu.transpose()) + Matrix2::new(0.0, phi_mean, -phi_mean, 0.0);

    // --- rates (8.29)–(8.30) and Hill (8.33)–(8.34), current polygon -----------------------
    let l = state
        .v
        .map(|v| current_boundary_gradient(rve, x, |k| v[k]) / v2);
    let kappa_dot = state.omega.map(|w| {
        let g = current_boundary_gradient(rve, x, |k| Vec2::new(w[k], 0.0)) / v2;
        Vec2::new(g[(0, 0)], g[(0, 1)])
    });
    let t_un = tc + tb + te;
    let hill = match (state.v, state.omega, l, kappa_dot) {
        (Some(v), Some(w), Some(lg), Some(kd)) => {
            let (mut p1s, mut p2s) = (0.0, 0.0);
            for (li, &m) in rve.members.iter().enumerate() {
                p1s += loads.force(li).dot(&v[m]);
                p2s += loads.moment(li) * w[m];
            }
            Some(Hill {
                p1: t_un.component_mul(&lg).sum(),
                p2: (mb / v2).dot(&kd),
                p1_star: p1s / v2,
                p2_star: p2s / v2,
            })
        }
        _ => None,
    };

    MicropolarAverages {
        t: contact_factor * tc + tb + te,
        t_contact: tc,
        t_cohesive: tb,
        t_external: te,
        contact_factor,
        lever_ratio,
        t_vol,
        t_cut: loads.cut_moment / v1,
        t_virial: loads.virial / v2,
        m_bar: mb / v2,
        m_bar_contact: mbc / v2,
        m_tilde: mt / v2,
        eps_sym,
        eps_skw,
        eps: eps_sym + eps_skw,
        phi_mean,
        kappa: kap,
        l,
        kappa_dot,
        hill,
        v2,
        v1,
        force_sum: fsum,
        moment_sum: msum,
    }
}
