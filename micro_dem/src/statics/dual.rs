//! Forward-mode derivatives in the six DOFs of a particle pair, `[u_i, φ_i, u_j, φ_j]`: a
//! value with its gradient, carried through the arithmetic of the contact force so that the
//! contact tangent comes out exact (for a fixed overlap topology) in one pass.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A value and its derivatives with respect to the six pair DOFs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Dual {
    pub v: f64,
    pub d: [f64; 6],
}

impl Dual {
    /// A constant.
    #[inline(always)]
    pub fn c(v: f64) -> Self {
        Dual { v, d: [0.0; 6] }
    }

    /// A value whose only non-zero derivative is `dv` in DOF `lane`.
    #[inline(always)]
    pub fn with(v: f64, lane: usize, dv: f64) -> Self {
        let mut d = [0.0; 6];
        d[lane] = dv;
        Dual { v, d }
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        let k = 0.5 / r;
        Dual {
            v: r,
            d: self.d.map(|x| k * x),
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline(always)]
    fn add(self, o: Dual) -> Dual {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x += y;
        }
        Dual { v: self.v + o.v, d }
    }
}

impl Sub for Dual {
    type Output = Dual;
    #[inline(always)]
    fn sub(self, o: Dual) -> Dual {
        let mut d = self.d;
        for (x, y) in d.iter_mut().zip(o.d) {
            *x -= y;
        }
        Dual { v: self.v - o.v, d }
    }
}

impl Mul for Dual {
    type Output = Dual;
    #[inline(always)]
    fn mul(self, o: Dual) -> Dual {
        let mut d = [0.0; 6];
        for (k, x) in d.iter_mut().enumerate() {
            *x = self.d[k] * o.v + self.v * o.d[k];
        }
        Dual { v: self.v * o.v, d }
    }
}

impl Mul<Dual> for f64 {
    type Output = Dual;
    #[inline(always)]
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self * o.v,
            d: o.d.map(|x| self * x),
        }
    }
}

impl Div for Dual {
    type Output = Dual;
    #[inline(always)]
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        let mut d = [0.0; 6];
        for (k, x) in d.iter_mut().enumerate() {
            *x = (self.d[k] - q * o.d[k]) / o.v;
        }
        Dual { v: q, d }
    }
}

impl Neg for Dual {
    type Output = Dual;
    #[inline(always)]
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            d: self.d.map(|x| -x),
        }
    }
}

/// A point of the plane with derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DVec {
    pub x: Dual,
    pub y: Dual,
}

impl DVec {
    #[inline(always)]
    pub fn sub(self, o: DVec) -> DVec {
        DVec {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }

    #[inline(always)]
    pub fn add(self, o: DVec) -> DVec {
        DVec {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }

    #[inline(always)]
    pub fn scale(self, s: Dual) -> DVec {
        DVec {
            x: self.x * s,
            y: self.y * s,
        }
    }

    /// The z-component of the cross product.
    #[inline(always)]
    pub fn cross(self, o: DVec) -> Dual {
        self.x * o.y - self.y * o.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivative rules against central differences of a composite expression.
    #[test]
    fn chain_rule_matches_central_differences() {
        let f = |a: Dual, b: Dual| ((a * b - 3.0 * a) / (b * b + Dual::c(1.0))).sqrt() + (-a);
        let (a0, b0) = (2.3, 3.7);
        let r = f(Dual::with(a0, 0, 1.0), Dual::with(b0, 4, 1.0));
        let plain = |a: f64, b: f64| f(Dual::c(a), Dual::c(b)).v;
        let h = 1e-6;
        let da = (plain(a0 + h, b0) - plain(a0 - h, b0)) / (2.0 * h);
        let db = (plain(a0, b0 + h) - plain(a0, b0 - h)) / (2.0 * h);
        assert!(
            (r.d[0] - da).abs() <= 1e-8 * da.abs().max(1.0),
            "{} vs {da}",
            r.d[0]
        );
        assert!(
            (r.d[4] - db).abs() <= 1e-8 * db.abs().max(1.0),
            "{} vs {db}",
            r.d[4]
        );
        assert_eq!([r.d[1], r.d[2], r.d[3], r.d[5]], [0.0; 4]);
    }
}
