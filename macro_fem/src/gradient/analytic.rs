//! Closed forms of the simplified gradient elasticity (reference-solutions.md §4): the 1D
//! layer/bar with its boundary layers of width l (§4.2), pure bending (§4.3) and the
//! manufactured field on the unit square (§4.4).

use crate::material::GradientConstants;

/// The higher-order conditions on the two plates y = 0 and y = h of a layer or bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlateGradient {
    /// u′ = 0 on both plates (§4.2 (a)).
    Clamped,
    /// u′ = 0 on the bottom plate, zero double traction (u″ = 0) on the top (§4.2 (b)).
    BottomClamped,
    /// Zero double traction on both plates (§4.2 (c)): homogeneous, no size effect.
    Free,
}

impl PlateGradient {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "clamped" => Some(PlateGradient::Clamped),
            "bottom_clamped" => Some(PlateGradient::BottomClamped),
            "free" => Some(PlateGradient::Free),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PlateGradient::Clamped => "clamped",
            PlateGradient::BottomClamped => "bottom_clamped",
            PlateGradient::Free => "free",
        }
    }
}

/// The 1D layer u(y) on 0 ≤ y ≤ h with u(0) = 0, u(h) = U and modulus m (μ for shear,
/// λ + 2μ for the uniaxial-strain bar): m(u″ − l²u⁗) = 0, total stress τ = m(u′ − l²u‴),
/// double traction R = l² m u″ on y = const. With `BottomClamped` the top may carry a
/// prescribed double traction R̄ (`top_double_traction`, 0 in reference §4.2 (b)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layer1d {
    pub h: f64,
    pub l: f64,
    pub top_u: f64,
    pub modulus: f64,
    pub ends: PlateGradient,
    pub top_double_traction: f64,
}

impl Layer1d {
    /// m_app / m = τ h / (m U): 1/[1 − (2l/h) tanh(h/2l)] (clamped), 1/[1 − (l/h) tanh(h/l)]
    /// (bottom clamped, R̄ = 0), 1 (free).
    pub fn stiffness_ratio(&self) -> f64 {
        self.stress() * self.h / (self.modulus * self.top_u)
    }

    /// A2 of the bottom-clamped solution u = A1 + A2 y − l A2 sinh(y/l) − A1 cosh(y/l):
    /// l²m u″(h) = R̄ gives A1 = −(R̄/m)/cosh(h/l) − l A2 tanh(h/l), and u(h) = U gives
    /// A2 = (U + (R̄/m)(1/cosh(h/l) − 1)) / (h − l tanh(h/l)).
    fn bottom_clamped(&self) -> f64 {
        let (h, l, m) = (self.h, self.l, self.modulus);
        let r = self.top_double_traction / m;
        (self.top_u + r * (1.0 / (h / l).cosh() - 1.0)) / (h - l * (h / l).tanh())
    }

    /// The total stress τ (constant through the layer).
    pub fn stress(&self) -> f64 {
        let (h, l, m) = (self.h, self.l, self.modulus);
        match self.ends {
            PlateGradient::Clamped => m * self.top_u / (h - 2.0 * l * (h / (2.0 * l)).tanh()),
            PlateGradient::BottomClamped => m * self.bottom_clamped(),
            PlateGradient::Free => m * self.top_u / h,
        }
    }

    /// (u, u′, u″) at height y, in forms that neither overflow nor cancel for h ≫ l
    /// (only ratios cosh(a)/cosh(b), sinh(a)/cosh(b) with |a| ≤ b appear).
    pub fn at(&self, y: f64) -> [f64; 3] {
        let (h, l) = (self.h, self.l);
        let g0 = self.stress() / self.modulus;
        match self.ends {
            PlateGradient::Clamped => {
                let (z, zz) = ((y - 0.5 * h) / l, 0.5 * h / l);
                [
                    g0 * (y - l * (sh_ratio(z, zz) + zz.tanh())),
                    g0 * (1.0 - ch_ratio(z, zz)),
                    -g0 * sh_ratio(z, zz) / l,
                ]
            }
            PlateGradient::BottomClamped => {
                // u = (r/cosh H)(cosh Y − 1) + A2 [y − l tanh H + l sinh(H − Y)/cosh H],
                // Y = y/l, H = h/l, r = R̄/m (reference §4.2 (b) for r = 0).
                let (yy, hh) = (y / l, h / l);
                let a2 = self.bottom_clamped();
                let r = self.top_double_traction / self.modulus;
                [
                    r * (ch_ratio(yy, hh) - 1.0 / hh.cosh())
                        + a2 * (y - l * hh.tanh() + l * sh_ratio(hh - yy, hh)),
                    r * sh_ratio(yy, hh) / l + a2 * (1.0 - ch_ratio(hh - yy, hh)),
                    r * ch_ratio(yy, hh) / (l * l) + a2 * sh_ratio(hh - yy, hh) / l,
                ]
            }
            PlateGradient::Free => [g0 * y, g0, 0.0],
        }
    }
}

/// cosh(a)/cosh(b) for |a| ≤ b without overflow.
fn ch_ratio(a: f64, b: f64) -> f64 {
    let a = a.abs();
    (a - b).exp() * (1.0 + (-2.0 * a).exp()) / (1.0 + (-2.0 * b).exp())
}

/// sinh(a)/cosh(b) for |a| ≤ b without overflow.
fn sh_ratio(a: f64, b: f64) -> f64 {
    let s = a.signum();
    let a = a.abs();
    s * (a - b).exp() * (1.0 - (-2.0 * a).exp()) / (1.0 + (-2.0 * b).exp())
}

/// The pure bending field of §4.3: u_x = κxy, u_y = −κx²/2 − (ν/(1−ν))κy²/2 (constant ∇ε,
/// σ_xx = E′κy), its gradient, and D/D₀ = 1 + 12 (l/h)².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bending {
    pub kappa: f64,
    pub nu: f64,
}

impl Bending {
    /// u at p.
    pub fn u(&self, p: [f64; 2]) -> [f64; 2] {
        let (x, y, k) = (p[0], p[1], self.kappa);
        [
            k * x * y,
            -0.5 * k * x * x - 0.5 * self.nu / (1.0 - self.nu) * k * y * y,
        ]
    }

    /// ∇u at p, [i][j] = ∂u_i/∂x_j.
    pub fn grad(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        let (x, y, k) = (p[0], p[1], self.kappa);
        [[k * y, k * x], [-k * x, -self.nu / (1.0 - self.nu) * k * y]]
    }

    /// D/D₀ for thickness h.
    pub fn stiffness_ratio(l: f64, h: f64) -> f64 {
        1.0 + 12.0 * (l / h).powi(2)
    }

    /// The corner force magnitude |E_x| = l² E′ κ (E′ = 2μ/(1−ν)).
    pub fn corner_force(k: &GradientConstants, nu: f64, kappa: f64) -> f64 {
        k.l * k.l * 2.0 * k.mu / (1.0 - nu) * kappa
    }
}

/// The manufactured field of §4.4 on the unit square: u = (g, −g), g = sin²πx sin²πy
/// (u = ∂_n u = 0 on the boundary), with f = −(1 − l²Δ)[μΔu + (λ+μ)∇div u].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manufactured {
    pub k: GradientConstants,
}

impl Manufactured {
    /// g and its partial derivatives up to order 4, as a table d[a][b] = ∂x^a ∂y^b g
    /// (a + b ≤ 4).
    fn derivs(p: [f64; 2]) -> [[f64; 5]; 5] {
        use std::f64::consts::PI;
        // s(t) = sin²(πt) = (1 − cos 2πt)/2 and its derivatives.
        let one = |t: f64| {
            let c = (2.0 * PI * t).cos();
            let s = (2.0 * PI * t).sin();
            let w = 2.0 * PI;
            [
                0.5 * (1.0 - c),
                0.5 * w * s,
                0.5 * w * w * c,
                -0.5 * w.powi(3) * s,
                -0.5 * w.powi(4) * c,
            ]
        };
        let (sx, sy) = (one(p[0]), one(p[1]));
        let mut d = [[0.0; 5]; 5];
        for a in 0..5 {
            for b in 0..5 - a {
                d[a][b] = sx[a] * sy[b];
            }
        }
        d
    }

    /// u at p.
    pub fn u(&self, p: [f64; 2]) -> [f64; 2] {
        let g = Self::derivs(p)[0][0];
        [g, -g]
    }

    /// ∇u at p, [i][j] = ∂u_i/∂x_j.
    pub fn grad(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        let d = Self::derivs(p);
        [[d[1][0], d[0][1]], [-d[1][0], -d[0][1]]]
    }

    /// ∇∇u at p, [i][j][k] = ∂_j∂_k u_i.
    pub fn hess(&self, p: [f64; 2]) -> [[[f64; 2]; 2]; 2] {
        let d = Self::derivs(p);
        let h = [[d[2][0], d[1][1]], [d[1][1], d[0][2]]];
        let mut out = [[[0.0; 2]; 2]; 2];
        for j in 0..2 {
            for k in 0..2 {
                out[0][j][k] = h[j][k];
                out[1][j][k] = -h[j][k];
            }
        }
        out
    }

    /// The double stress Q_ijk = ½ l² (∂_k τ_ij + ∂_j τ_ik) of the exact field at p.
    pub fn q(&self, p: [f64; 2]) -> [[[f64; 2]; 2]; 2] {
        let g = self.hess(p);
        let mut e = [0.0; 10];
        e[4..10].copy_from_slice(&crate::material::Kinematics::g_vector(&g));
        let (s, _) = self.k.response(&e);
        crate::material::Kinematics::g_tensor(&s[4..10])
    }

    /// The multiplier of the continuum, ρ = div Q (ρ_ij = ∂_k Q_ijk), Q_ijk =
    /// ½ l² (∂_k τ_ij + ∂_j τ_ik).
    pub fn rho(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        let d = Self::derivs(p);
        let (lam, mu, l2) = (self.k.lambda, self.k.mu, self.k.l * self.k.l);
        // ∂^α of u_i: u_x = g, u_y = −g. ∂_a∂_b τ_ij for a, b ∈ {x, y}.
        let du = |i: usize, ax: usize, ay: usize| if i == 0 { d[ax][ay] } else { -d[ax][ay] };
        // ∂_j u_i with extra derivatives (ex, ey).
        let grad_u = |i: usize, j: usize, ex: usize, ey: usize| {
            if j == 0 {
                du(i, ex + 1, ey)
            } else {
                du(i, ex, ey + 1)
            }
        };
        let tau = |i: usize, j: usize, ex: usize, ey: usize| {
            let eps = 0.5 * (grad_u(i, j, ex, ey) + grad_u(j, i, ex, ey));
            let tr = grad_u(0, 0, ex, ey) + grad_u(1, 1, ex, ey);
            2.0 * mu * eps + if i == j { lam * tr } else { 0.0 }
        };
        let e = |k: usize| if k == 0 { (1, 0) } else { (0, 1) };
        let mut r = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let mut s = 0.0;
                for k in 0..2 {
                    // ∂_k Q_ijk = ½ l² (∂_k∂_k τ_ij + ∂_k∂_j τ_ik).
                    let (kx, ky) = e(k);
                    let (jx, jy) = e(j);
                    s += 0.5 * l2 * (tau(i, j, 2 * kx, 2 * ky) + tau(i, k, kx + jx, ky + jy));
                }
                r[i][j] = s;
            }
        }
        r
    }

    /// The body force f = −(1 − l²Δ)[μΔu + (λ+μ)∇div u].
    pub fn body_force(&self, p: [f64; 2]) -> [f64; 2] {
        let d = Self::derivs(p);
        let (lam, mu, l2) = (self.k.lambda, self.k.mu, self.k.l * self.k.l);
        // L(u)_i = μΔu_i + (λ+μ)∂_i div u with (ex, ey) extra derivatives applied.
        let lu = |i: usize, ex: usize, ey: usize| {
            let s = if i == 0 { 1.0 } else { -1.0 };
            let lap = s * (d[2 + ex][ey] + d[ex][2 + ey]);
            // div u = g_x − g_y; ∂_x div = g_xx − g_xy, ∂_y div = g_xy − g_yy.
            let gdiv = if i == 0 {
                d[2 + ex][ey] - d[1 + ex][1 + ey]
            } else {
                d[1 + ex][1 + ey] - d[ex][2 + ey]
            };
            mu * lap + (lam + mu) * gdiv
        };
        let mut f = [0.0; 2];
        for i in 0..2 {
            f[i] = -(lu(i, 0, 0) - l2 * (lu(i, 2, 0) + lu(i, 0, 2)));
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference-solutions.md §4.2 table and §4.4 check value.
    #[test]
    fn closed_forms_match_the_reference_tables() {
        let lay = |h: f64, ends| Layer1d {
            h,
            l: 1.0,
            top_u: 1.0,
            modulus: 1.0,
            ends,
            top_double_traction: 0.0,
        };
        for (h, a, b) in [
            (0.5, 49.1996, 13.1986),
            (2.0, 4.19453, 1.93055),
            (10.0, 1.24997, 1.11111),
            (100.0, 1.02041, 1.01010),
        ] {
            let ra = lay(h, PlateGradient::Clamped).stiffness_ratio();
            let rb = lay(h, PlateGradient::BottomClamped).stiffness_ratio();
            assert!((ra / a - 1.0).abs() < 2e-5, "{h}: {ra}");
            assert!((rb / b - 1.0).abs() < 2e-5, "{h}: {rb}");
        }
        // Profiles satisfy their boundary conditions and γ − l²γ″ = τ/m.
        for ends in [PlateGradient::Clamped, PlateGradient::BottomClamped] {
            let p = lay(3.0, ends);
            let [u0, g0, _] = p.at(0.0);
            let [uh, gh, kh] = p.at(3.0);
            assert!(u0.abs() < 1e-14 && g0.abs() < 1e-14 && (uh - 1.0).abs() < 1e-13);
            match ends {
                PlateGradient::Clamped => assert!(gh.abs() < 1e-13),
                _ => assert!(kh.abs() < 1e-13),
            }
            let (y, d) = (1.3, 1e-4);
            let gpp = (p.at(y + d)[1] - 2.0 * p.at(y)[1] + p.at(y - d)[1]) / (d * d);
            assert!((p.at(y)[1] - gpp - p.stress()).abs() < 1e-6);
            let up = (p.at(y + d)[0] - p.at(y - d)[0]) / (2.0 * d);
            assert!((up - p.at(y)[1]).abs() < 1e-8);
        }
        // h/l = 1e4: no overflow, the boundary layer is at the plates only.
        for ends in [PlateGradient::Clamped, PlateGradient::BottomClamped] {
            let p = lay(1e4, ends);
            for y in [0.0, 1.0, 5e3, 1e4 - 1.0, 1e4] {
                assert!(p.at(y).iter().all(|v| v.is_finite()), "{ends:?} {y}");
            }
            assert!((p.at(5e3)[1] - p.stress()).abs() < 1e-12);
        }
        // A top double traction: R̄ = l² m u″(h) and the clamped bottom hold.
        let p = Layer1d {
            top_double_traction: 0.3,
            ..lay(2.5, PlateGradient::BottomClamped)
        };
        let [u0, g0, _] = p.at(0.0);
        let [uh, _, kh] = p.at(2.5);
        assert!(u0.abs() < 1e-14 && g0.abs() < 1e-14 && (uh - 1.0).abs() < 1e-13);
        assert!((kh - 0.3).abs() < 1e-13);
        let m = Manufactured {
            k: GradientConstants {
                lambda: 2.0,
                mu: 1.0,
                l: 0.1,
            },
        };
        let f = m.body_force([0.3, 0.6]);
        assert!((f[0] - 20.6098582570734).abs() < 1e-10, "{f:?}");
        assert!((f[1] + 41.2588103207475).abs() < 1e-10, "{f:?}");
    }
}
