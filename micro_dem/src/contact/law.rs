//! The contact force law (3.1)–(3.3) of the seed (sect. 3.4.1).
//!
//! Given the overlap of particles i and j ([`crate::geometry::overlap`]):
//! * frame: t along the shear line P1P2, n = e_3 × t oriented from i to j (n·(x_j − x_i) ≥ 0;
//!   on a tie the overlap's own orientation, which is energy-consistent, decides), contact point
//!   c the midpoint of P1P2;
//! * normal force (3.2): f_n = E_p A_p / d^c − m_eff γ_n v_rel,n, positive = repulsive, with
//!   1/d^c = 1/d_i + 1/d_j (3.3) and d the equivalent diameter 2√(A/π) (DESIGN.md);
//! * tangential force (3.2): f_t = −min(m_eff γ_t |v_rel,t|, μ |f_n|) sign(v_rel,t);
//! * force on j: f_n n + f_t t; force on i: its negative; moments m = (c − x) × f (the
//!   eccentricity of sect. 3.4.1).
//!
//! Sign conventions differ from the seed's printed (3.2), whose minus signs belong to its
//! compression-negative convention: here f_n > 0 pushes j away from i.
//!
//! **Relative velocity.** (3.3) writes v_rel = v_j − v_i with centre velocities. We use the
//! velocities of the two material points at the contact point,
//! v_rel = (v_j + ω_j e_3 × (c − x_j)) − (v_i + ω_i e_3 × (c − x_i)).
//! The centre form is not objective: two particles in rigid rotation together (no relative
//! motion at all) would get a tangential (and normal) damping force from ω × (x_j − x_i), and a
//! particle spinning against a wall would feel no friction. With the contact-point form the
//! pair's force power is f_j · v_rel, so both dampers dissipate: P = −m_eff γ_n v_n² − |f_t||v_t|
//! ≤ 0 for the viscous parts.
//!
//! As in (3.2) the normal force is not clamped: when a pair separates faster than the elastic
//! part decays, the damper can make f_n momentarily attractive.
//!
//! Walls and platens are bodies with `mass = f64::INFINITY` (m_eff is then the other mass; two
//! infinite masses give m_eff = 0, no damping) and any `d` (an infinite d gives d^c = d_other).

use crate::geometry::{Overlap, Vec2, cross, perp};

/// Parameters of (3.2). Units: E_p in kN/cm (unit thickness, sect. 3.4.1), γ in 1/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// E_p, the contact stiffness per unit overlap area over length (kN/cm).
    pub e_p: f64,
    /// γ_n, normal viscous damping (1/s).
    pub gamma_n: f64,
    /// γ_t, tangential viscous damping (1/s).
    pub gamma_t: f64,
    /// μ, Coulomb friction coefficient.
    pub mu: f64,
}

/// The state of one particle that the contact law needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Centre of mass.
    pub x: Vec2,
    /// Velocity of the centre of mass.
    pub v: Vec2,
    /// Angular velocity (rad/s, counter-clockwise positive).
    pub omega: f64,
    /// Mass (kN s²/cm; `f64::INFINITY` for a wall).
    pub mass: f64,
    /// Equivalent diameter d = 2√(A/π).
    pub d: f64,
}

/// One evaluated contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Contact point c (midpoint of P1P2).
    pub point: Vec2,
    /// Unit normal, from i to j.
    pub normal: Vec2,
    /// Unit tangent, e_3 × t = n.
    pub tangent: Vec2,
    /// Normal component of the force on j (positive = repulsive).
    pub f_n: f64,
    /// Tangential component of the force on j.
    pub f_t: f64,
    /// Force on j; the force on i is `-force_on_j`.
    pub force_on_j: Vec2,
    /// Moment on i about its centre of mass: (c − x_i) × (−f_j).
    pub moment_on_i: f64,
    /// Moment on j about its centre of mass: (c − x_j) × f_j.
    pub moment_on_j: f64,
}

/// A rule of [`ContactLaw`] that its parameters break.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{param}: {rule}")]
pub struct ContactLawError {
    /// The parameter (field name).
    pub param: &'static str,
    /// The rule, in words, with the value.
    pub rule: String,
}

impl ContactLaw {
    /// Checks the parameters: E_p finite and > 0; γ_n, γ_t, μ finite and ≥ 0.
    pub fn validate(&self) -> Result<(), ContactLawError> {
        let pos = |param, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ContactLawError {
                    param,
                    rule: format!("must be > 0 (got {x})"),
                })
            }
        };
        let nonneg = |param, x: f64| {
            if x.is_finite() && x >= 0.0 {
                Ok(())
            } else {
                Err(ContactLawError {
                    param,
                    rule: format!("must be ≥ 0 (got {x})"),
                })
            }
        };
        pos("e_p", self.e_p)?;
        nonneg("gamma_n", self.gamma_n)?;
        nonneg("gamma_t", self.gamma_t)?;
        nonneg("mu", self.mu)
    }

    /// Evaluates (3.1)–(3.3) for the overlap `ov` of particles i and j (see the module doc).
    #[inline]
    pub fn force(&self, ov: &Overlap, i: &Body, j: &Body) -> ContactForce {
        let pair = PairConstants::of(i, j);
        self.force_with(
            ov,
            &Kinematics::of(i),
            &Kinematics::of(j),
            pair.m_eff,
            pair.inv_dc,
        )
    }

    /// [`Self::force`] with the pair's constants of (3.3) given: m_eff and 1/d^c (a pair keeps
    /// them while it is listed, so the sim computes them once per neighbour-list build).
    /// Bitwise the same as [`Self::force`] with the same constants.
    #[inline]
    pub fn force_with(
        &self,
        ov: &Overlap,
        i: &Kinematics,
        j: &Kinematics,
        m_eff: f64,
        inv_dc: f64,
    ) -> ContactForce {
        let c = 0.5 * (ov.p1 + ov.p2);
        let chord = ov.p2 - ov.p1;
        let len = chord.norm();
        let mut t = if len > 0.0 {
            chord / len
        } else {
            Vec2::new(1.0, 0.0)
        };
        let r = j.x - i.x;
        if perp(t).dot(&r) < 0.0 {
            t = -t;
        }
        let n = perp(t);

        let ai = c - i.x;
        let aj = c - j.x;
        let vi = i.v + i.omega * perp(ai);
        let vj = j.v + j.omega * perp(aj);
        let vrel = vj - vi;
        let vn = vrel.dot(&n);
        let vt = vrel.dot(&t);

        let f_n = self.e_p * ov.area * inv_dc - m_eff * self.gamma_n * vn;
        let f_t_mag = (m_eff * self.gamma_t * vt.abs()).min(self.mu * f_n.abs());
        let f_t = if vt > 0.0 {
            -f_t_mag
        } else if vt < 0.0 {
            f_t_mag
        } else {
            0.0
        };
        let f = f_n * n + f_t * t;
        let out = ContactForce {
            point: c,
            normal: n,
            tangent: t,
            f_n,
            f_t,
            force_on_j: f,
            moment_on_i: cross(ai, -f),
            moment_on_j: cross(aj, f),
        };
        debug_assert!({
            // Zero net moment about the contact point: the moments are those of ±f applied
            // at c, carried to the centres.
            let net = out.moment_on_i + out.moment_on_j + cross(i.x - c, -f) + cross(j.x - c, f);
            net.abs() <= 1e-9 * (f.norm() * (ai.norm() + aj.norm())).max(f64::MIN_POSITIVE)
        });
        out
    }
}

/// Where a body is and how it moves: what the contact law needs of it every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Centre of mass.
    pub x: Vec2,
    /// Velocity of the centre of mass.
    pub v: Vec2,
    /// Angular velocity (rad/s, counter-clockwise positive).
    pub omega: f64,
}

impl Kinematics {
    /// The kinematics of a [`Body`].
    #[inline]
    pub fn of(b: &Body) -> Self {
        Kinematics {
            x: b.x,
            v: b.v,
            omega: b.omega,
        }
    }
}

/// The constants of a pair in (3.2)–(3.3): m_eff and 1/d^c = 1/d_i + 1/d_j.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairConstants {
    pub m_eff: f64,
    pub inv_dc: f64,
}

impl PairConstants {
    /// The constants of bodies i and j (walls: infinite mass and diameter).
    #[inline]
    pub fn of(i: &Body, j: &Body) -> Self {
        Self::from_parts(i.mass, i.d, j.mass, j.d)
    }

    /// The constants from the masses and equivalent diameters.
    #[inline]
    pub fn from_parts(mi: f64, di: f64, mj: f64, dj: f64) -> Self {
        PairConstants {
            m_eff: effective_mass(mi, mj),
            inv_dc: 1.0 / di + 1.0 / dj,
        }
    }
}

/// m_eff = m_i m_j/(m_i + m_j) of (3.3), with an infinite mass (a wall) giving the other mass.
#[inline]
pub fn effective_mass(mi: f64, mj: f64) -> f64 {
    match (mi.is_finite(), mj.is_finite()) {
        (true, true) => mi * mj / (mi + mj),
        (false, true) => mj,
        (true, false) => mi,
        (false, false) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Polygon, overlap};

    #[test]
    fn head_on_squares_repel_along_x() {
        let a = Polygon::rectangle(Vec2::new(0.0, 0.0), Vec2::new(1.0, 1.0)).unwrap();
        let b = Polygon::rectangle(Vec2::new(0.9, 0.0), Vec2::new(1.9, 1.0)).unwrap();
        let ov = overlap(a.vertices(), b.vertices()).unwrap();
        let law = ContactLaw {
            e_p: 100.0,
            gamma_n: 0.0,
            gamma_t: 0.0,
            mu: 0.5,
        };
        law.validate().unwrap();
        let body = |p: &Polygon| Body {
            x: p.centroid(),
            v: Vec2::zeros(),
            omega: 0.0,
            mass: 1.0,
            d: p.equivalent_diameter(),
        };
        let f = law.force(&ov, &body(&a), &body(&b));
        let d = a.equivalent_diameter();
        let expect = 100.0 * 0.1 / (d / 2.0);
        assert!((f.f_n - expect).abs() < 1e-12 * expect);
        assert!((f.force_on_j - Vec2::new(expect, 0.0)).norm() < 1e-12 * expect);
        assert!(f.moment_on_i.abs() < 1e-12 && f.moment_on_j.abs() < 1e-12);
    }
}
