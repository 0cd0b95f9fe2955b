//! Gradient averages of an RVE: least-squares Taylor fit of the particle displacements
//! (seed sect. 9.2, (9.2)–(9.17); fluctuations sect. 9.4, (9.4), (9.28)–(9.30)).
//!
//! # Which pairs (sect. 9.2.1)
//! The seed writes the Taylor expansion (9.2) for the pairs `(M, N^j)` of the RVE's base
//! particle `M` and each other particle `N^j` of the RVE, `Δx_0^j = X_j − X_M`,
//! `Δx_t^j = x_j − x_M`, and minimizes `J = Σ_j d^j·d^j` (9.5) with the deviation (9.3)
//! `d^j = Δx_t^j − F·Δx_0 − G:Δx_0⊗Δx_0 − K⋮Δx_0⊗Δx_0⊗Δx_0 − w̃`, where `w̃` is one constant
//! unknown vector (the mean fluctuation of (9.4)). "All particle pairs" in sect. 9.5
//! (`N_* = N_R`) are these base pairs. This is [`PairSet::Base`].
//!
//! Taking literally *all* unordered pairs `(i, j)` with a constant `G` would be ill-posed
//! (the even terms do not change sign when a pair is reversed). The consistent reading,
//! [`PairSet::All`], fits the *differences* of one global polynomial field `P(X)` about the
//! RVE centre, `u_j − u_i ≈ P(X_j) − P(X_i)`. Its pair sum reduces to single-particle sums:
//! with residuals `r_i = u_i − P(X_i)`,
//! `Σ_{i<j} |r_j − r_i|² = n Σ_i |r_i − r̄|²` (expand the square; the cross terms give
//! `−|Σ r_i|²`), which is the single-particle least-squares fit of `P` plus a free constant.
//! So no O(n²) pair list is ever built; the tests check both forms against their explicit
//! pair sums (for the base pairs: the normal equations (9.9) assembled from the moment
//! tensors (9.7)).
//!
//! # Unknowns and the symmetries (9.11)
//! Each displacement component is fitted separately (the design matrix is the same for both
//! components, the problems decouple). Per component the unknowns are the constant and the
//! monomial coefficients of degree ≤ p: 1 + 2 + 3 + 4 = 10 for the cubic order. In tensor
//! form, with `G` symmetric in its last two indices and `K` in its last three (9.11):
//!
//! | order | w̃ | F (H) | G | K | total |
//! |-------|---|-------|---|---|-------|
//! | linear | 2 | 4 | – | – | 6 |
//! | quadratic | 2 | 4 | 6 (G_i11, G_i12, G_i22) | – | 12 |
//! | cubic | 2 | 4 | 6 | 8 (K_i111, K_i112, K_i122, K_i222) | 20 |
//!
//! # Convention (differs from the printed (9.2))
//! The printed (9.2) absorbs the Taylor factorials into `G` and `K` while (9.18)
//! differentiates as if it had not; DESIGN.md's coupling uses `u = H·X + ½ G:(X ⊗ X)`. Here
//! `G` and `K` are the true gradients:
//! `u(X) ≈ w̃ + H·X + ½ G:(X⊗X) + ⅙ K⋮(X⊗X⊗X)`, `H_ij = ∂u_i/∂X_j`,
//! `G_ijk = ∂²u_i/∂X_j∂X_k`, `K_ijkl = ∂³u_i/∂X_j∂X_k∂X_l`, `⟨F⟩ = I + ⟨H⟩`.
//! The seed's tensors are `G^seed = G/2`, `K^seed = K/6` ([`GradientFit::g_seed`],
//! [`GradientFit::k_seed`]); the higher-order stresses (9.26) are work-conjugate to the
//! seed's tensors, so the stresses conjugate to `G` and `K` here are `Q/2` and `R/6`.
//! The gradients refer to the expansion point: `X_M` for base pairs, `X = 0` (the RVE
//! centre) for all pairs.
//!
//! # Solution
//! Coordinates are scaled by the largest pair distance, the design matrix (one row per pair,
//! ≤ 10 columns) is factorized by Householder QR with column pivoting, O(n m²) work and
//! O(n m) memory in a reusable [`GradientFitter`]; no normal equations are formed. The rank
//! is checked on the pivoted `R`: `|R_kk| ≤ 1e-10 |R_00|` means the positions do not
//! determine the order (fewer pairs than unknowns per component, particles on one line, or,
//! for the quadratic/cubic orders, on one conic/cubic curve, e.g. a single ring of
//! neighbours around the base) and the fit is refused with [`FitError`], naming the minimum
//! number of particles.

use nalgebra::{Matrix2, Vector2};

type Vec2 = Vector2<f64>;

/// Order of the Taylor fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FitOrder {
    /// (9.12)–(9.14): F and w̃ (6 unknowns).
    Linear = 1,
    /// (9.15)–(9.17): F, G and w̃ (12 unknowns).
    Quadratic = 2,
    /// (9.2)–(9.11): F, G, K and w̃ (20 unknowns).
    Cubic = 3,
}

impl FitOrder {
    /// Unknowns per displacement component (constant + monomials): 3, 6, 10.
    pub fn per_component(self) -> usize {
        match self {
            FitOrder::Linear => 3,
            FitOrder::Quadratic => 6,
            FitOrder::Cubic => 10,
        }
    }

    /// Total unknowns after the symmetries (9.11): 6, 12, 20.
    pub fn unknowns(self) -> usize {
        2 * self.per_component()
    }

    /// Smallest particle count that can determine the fit (in general position).
    pub fn min_particles(self, pairs: PairSet) -> usize {
        match pairs {
            PairSet::Base(_) => self.per_component() + 1,
            PairSet::All => self.per_component(),
        }
    }

    fn name(self) -> &'static str {
        match self {
            FitOrder::Linear => "linear",
            FitOrder::Quadratic => "quadratic",
            FitOrder::Cubic => "cubic",
        }
    }
}

impl std::fmt::Display for FitOrder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (order {})", self.name(), *self as u8)
    }
}

/// Which particle pairs enter the least-squares sum (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairSet {
    /// The seed's pairs `(M, N^j)` of the base particle (index into the inputs) with every
    /// other particle; expansion about `X_M`.
    Base(usize),
    /// All unordered pairs, differences of one polynomial field about `X = 0`.
    All,
}

/// Why an RVE cannot be fitted at the requested order.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error(
        "RVE too small for a {order} gradient fit: {particles} particles, at least {minimum} \
         needed ({unknowns} unknowns)"
    )]
    TooFewParticles {
        order: FitOrder,
        particles: usize,
        minimum: usize,
        unknowns: usize,
    },
    #[error(
        "RVE geometry cannot determine a {order} gradient fit: rank {rank} of {needed} per \
         component (particles collinear, or on one conic/cubic curve); at least {minimum} \
         particles in general position needed"
    )]
    Degenerate {
        order: FitOrder,
        rank: usize,
        needed: usize,
        minimum: usize,
    },
    #[error("{positions} reference positions but {displacements} displacements")]
    LengthMismatch {
        positions: usize,
        displacements: usize,
    },
    #[error("base particle {base} out of range ({particles} particles)")]
    BaseOutOfRange { base: usize, particles: usize },
    #[error("non-finite position or displacement of particle {index}")]
    NonFinite { index: usize },
}

/// The fitted average kinematics of one RVE.
#[derive(Debug, Clone, PartialEq)]
pub struct GradientFit {
    pub order: FitOrder,
    pub pairs: PairSet,
    /// Expansion point (`X_M` for base pairs, 0 for all pairs).
    pub origin: Vec2,
    /// `⟨H⟩ = ⟨F⟩ − I`, `h[(i, j)] = ∂u_i/∂X_j`.
    pub h: Matrix2<f64>,
    /// `g[i][(j, k)] = G_ijk = ∂²u_i/∂X_j∂X_k` (symmetric matrices; zero below quadratic).
    pub g: [Matrix2<f64>; 2],
    /// `k[i] = [K_i111, K_i112, K_i122, K_i222]` (fully symmetric in the last three indices;
    /// zero below cubic).
    pub k: [[f64; 4]; 2],
    /// Base pairs: the constant part of the fluctuation `w̃ = ⟨w̃^j⟩` (9.4). All pairs: the
    /// fitted constant of the field, i.e. the translation `u(0)` of the RVE centre, which
    /// pair differences cannot tell from a constant fluctuation.
    pub w_mean: Vec2,
    /// Variable fluctuation `δw̃^j` (9.4) of every particle, in input order: the least-squares
    /// residual `Δu_j − P(ΔX_j) − w̃`. Zero for the base particle (not a pair).
    pub residuals: Vec<Vec2>,
    /// Reference position of every particle relative to the expansion point.
    pub dx: Vec<Vec2>,
    /// Measured relative displacement of every particle (`u_j − u_M`, or `u_j`).
    pub du: Vec<Vec2>,
}

impl GradientFit {
    /// An empty result (zero gradients, no particles) to fill with
    /// [`GradientFitter::fit_into`].
    pub fn empty(order: FitOrder, pairs: PairSet) -> Self {
        GradientFit {
            order,
            pairs,
            origin: Vec2::zeros(),
            h: Matrix2::zeros(),
            g: [Matrix2::zeros(); 2],
            k: [[0.0; 4]; 2],
            w_mean: Vec2::zeros(),
            residuals: Vec::new(),
            dx: Vec::new(),
            du: Vec::new(),
        }
    }

    /// `⟨F⟩ = I + ⟨H⟩`.
    pub fn f(&self) -> Matrix2<f64> {
        Matrix2::identity() + self.h
    }

    /// `G_ijk` (true second gradient).
    pub fn g_ijk(&self, i: usize, j: usize, k: usize) -> f64 {
        self.g[i][(j, k)]
    }

    /// `K_ijkl` (true third gradient), any index order.
    pub fn k_ijkl(&self, i: usize, j: usize, k: usize, l: usize) -> f64 {
        self.k[i][j + k + l]
    }

    /// The seed's `G` of (9.2)/(9.26): `G/2`.
    pub fn g_seed(&self, i: usize, j: usize, k: usize) -> f64 {
        0.5 * self.g_ijk(i, j, k)
    }

    /// The seed's `K` of (9.2)/(9.26): `K/6`.
    pub fn k_seed(&self, i: usize, j: usize, k: usize, l: usize) -> f64 {
        self.k_ijkl(i, j, k, l) / 6.0
    }

    /// The fitted polynomial without its constant at `dx` (relative to the origin):
    /// `H·dx + ½ G:dx⊗dx + ⅙ K⋮dx⊗dx⊗dx`.
    pub fn eval(&self, dx: &Vec2) -> Vec2 {
        let (x, y) = (dx.x, dx.y);
        let mut out = self.h * dx;
        for i in 0..2 {
            let g = &self.g[i];
            let k = &self.k[i];
            out[i] += 0.5 * (g[(0, 0)] * x * x + 2.0 * g[(0, 1)] * x * y + g[(1, 1)] * y * y)
                + (k[0] * x * x * x
                    + 3.0 * k[1] * x * x * y
                    + 3.0 * k[2] * x * y * y
                    + k[3] * y * y * y)
                    / 6.0;
        }
        out
    }

    /// Displacement gradient `∂u_i/∂X_j` of the fitted field at `dx`.
    pub fn gradient_at(&self, dx: &Vec2) -> Matrix2<f64> {
        let (x, y) = (dx.x, dx.y);
        let mut out = self.h;
        for i in 0..2 {
            let g = &self.g[i];
            let k = &self.k[i];
            out[(i, 0)] += g[(0, 0)] * x
                + g[(0, 1)] * y
                + 0.5 * (k[0] * x * x + 2.0 * k[1] * x * y + k[2] * y * y);
            out[(i, 1)] += g[(1, 0)] * x
                + g[(1, 1)] * y
                + 0.5 * (k[1] * x * x + 2.0 * k[2] * x * y + k[3] * y * y);
        }
        out
    }

    /// Total fluctuation `w̃^j = w̃ + δw̃^j` (9.4) of particle `j` (base pairs; zero for the
    /// base particle). For all pairs the constant is a translation, not a fluctuation, and
    /// this is the residual `δw̃^j` alone.
    pub fn fluctuation(&self, j: usize) -> Vec2 {
        match self.pairs {
            PairSet::Base(b) if b == j => Vec2::zeros(),
            PairSet::Base(_) => self.w_mean + self.residuals[j],
            PairSet::All => self.residuals[j],
        }
    }

    fn is_base(&self, j: usize) -> bool {
        matches!(self.pairs, PairSet::Base(b) if b == j)
    }

    /// `⟨δw̃⟩_*` and `⟨δw̃_norm⟩_*` of (9.29) over the particles `subset` (all fitted ones when
    /// `None`; the base particle is never a pair and is skipped). `[Δx_t]^approx` includes the
    /// constant w̃, so the terms are the variable fluctuations δw̃ of (9.4); over the full fitted
    /// set the vector mean vanishes identically (the normal equation of the constant), it is
    /// informative on subsets such as the RVE boundary. The scalar form uses (9.30) in the
    /// equivalent, arccos-free form `|Δx_t^meas| − |Δx_t^approx| cos α =
    /// Δx_t^meas·δw̃/|Δx_t^meas|`; pairs with `Δx_t^meas = 0` are skipped.
    pub fn mean_fluctuation(&self, subset: Option<&[usize]>) -> (Vec2, f64) {
        let mut sv = Vec2::zeros();
        let mut sn = 0.0;
        let mut count = 0usize;
        let mut add = |j: usize| {
            if self.is_base(j) {
                return;
            }
            let meas = self.dx[j] + self.du[j];
            let r = self.residuals[j];
            let nm = meas.norm();
            if nm > 0.0 {
                sv += r;
                sn += meas.dot(&r) / nm;
                count += 1;
            }
        };
        match subset {
            Some(s) => s.iter().for_each(|&j| add(j)),
            None => (0..self.dx.len()).for_each(&mut add),
        }
        if count == 0 {
            return (Vec2::zeros(), 0.0);
        }
        (sv / count as f64, sn / count as f64)
    }

    /// `√(Σ_j |δw̃^j|² / p)` over the `p` fitted pairs (the base is not a pair): the RMS residual
    /// of the least-squares fit, `√(J/p)` of (9.5).
    pub fn residual_rms(&self) -> f64 {
        let (mut s, mut p) = (0.0, 0usize);
        for j in 0..self.residuals.len() {
            if !self.is_base(j) {
                s += self.residuals[j].norm_squared();
                p += 1;
            }
        }
        if p == 0 { 0.0 } else { (s / p as f64).sqrt() }
    }

    /// Micro-rotation fluctuation `φ_j − ω(X_j)` of every particle, with the continuum
    /// rotation of the fitted field `ω = ½(∂u_2/∂X_1 − ∂u_1/∂X_2)` evaluated at the particle.
    pub fn rotation_fluctuation(&self, rotations: &[f64]) -> Vec<f64> {
        self.dx
            .iter()
            .zip(rotations)
            .map(|(dx, phi)| {
                let gr = self.gradient_at(dx);
                phi - 0.5 * (gr[(1, 0)] - gr[(0, 1)])
            })
            .collect()
    }

    /// `⟨W̃⟩ = (1/V) Σ_i ½ Δw^i (w̃^i + w̃^{i+1}) ⊗ n^i` of (9.28)₁ over the closed boundary
    /// polygon through the particles `boundary` (in order; segment `i` joins `boundary[i]`
    /// and `boundary[i+1]`, the last one closes back to the first), with segment widths
    /// `widths[i]` and outward unit normals `normals[i]`.
    pub fn boundary_fluctuation_tensor(
        &self,
        boundary: &[usize],
        widths: &[f64],
        normals: &[Vec2],
        volume: f64,
    ) -> Matrix2<f64> {
        let nb = boundary.len();
        let mut w = Matrix2::zeros();
        for i in 0..nb {
            let a = self.fluctuation(boundary[i]);
            let b = self.fluctuation(boundary[(i + 1) % nb]);
            w += 0.5 * widths[i] * (a + b) * normals[i].transpose();
        }
        w / volume
    }
}

/// Reusable workspace of the fit (no allocation per RVE beyond the result's vectors).
#[derive(Debug, Clone, Default)]
pub struct GradientFitter {
    a: Vec<f64>,
    b: Vec<f64>,
    v: Vec<f64>,
    rows: Vec<usize>,
}

/// Relative pivot threshold of the rank check.
pub const RANK_TOL: f64 = 1e-10;

#[inline]
fn monomials(x: f64, y: f64, m: usize, out: &mut [f64; 10]) {
    out[0] = 1.0;
    out[1] = x;
    out[2] = y;
    if m > 3 {
        out[3] = x * x;
        out[4] = x * y;
        out[5] = y * y;
    }
    if m > 6 {
        out[6] = x * x * x;
        out[7] = x * x * y;
        out[8] = x * y * y;
        out[9] = y * y * y;
    }
}

impl GradientFitter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Fits the RVE with reference positions `x` (relative to the RVE centre) and
    /// displacements `u` at the given order over the given pairs.
    pub fn fit(
        &mut self,
        order: FitOrder,
        pairs: PairSet,
        x: &[Vec2],
        u: &[Vec2],
    ) -> Result<GradientFit, FitError> {
        let mut fit = GradientFit::empty(order, pairs);
        self.fit_into(order, pairs, x, u, &mut fit)?;
        Ok(fit)
    }

    /// [`GradientFitter::fit`] into an existing result, reusing its vectors (no allocation
    /// once they are large enough). On error `out` is left in an unspecified state.
    pub fn fit_into(
        &mut self,
        order: FitOrder,
        pairs: PairSet,
        x: &[Vec2],
        u: &[Vec2],
        out: &mut GradientFit,
    ) -> Result<(), FitError> {
        let n = x.len();
        if u.len() != n {
            return Err(FitError::LengthMismatch {
                positions: n,
                displacements: u.len(),
            });
        }
        if let Some(i) = (0..n).find(|&i| !(x[i].iter().chain(u[i].iter()).all(|v| v.is_finite())))
        {
            return Err(FitError::NonFinite { index: i });
        }
        let (origin, u0) = match pairs {
            PairSet::Base(b) if b >= n => {
                return Err(FitError::BaseOutOfRange {
                    base: b,
                    particles: n,
                });
            }
            PairSet::Base(b) => (x[b], u[b]),
            PairSet::All => (Vec2::zeros(), Vec2::zeros()),
        };
        let m = order.per_component();
        let minimum = order.min_particles(pairs);
        if n < minimum {
            return Err(FitError::TooFewParticles {
                order,
                particles: n,
                minimum,
                unknowns: order.unknowns(),
            });
        }
        self.rows.clear();
        self.rows
            .extend((0..n).filter(|&j| !matches!(pairs, PairSet::Base(b) if b == j)));
        let nr = self.rows.len();
        let mut dx = std::mem::take(&mut out.dx);
        let mut du = std::mem::take(&mut out.du);
        dx.clear();
        dx.extend(x.iter().map(|p| p - origin));
        du.clear();
        du.extend(u.iter().map(|p| p - u0));
        let rho = self.rows.iter().map(|&j| dx[j].norm()).fold(0.0, f64::max);
        let degenerate = FitError::Degenerate {
            order,
            rank: 0,
            needed: m,
            minimum,
        };
        if rho <= 0.0 {
            return Err(degenerate);
        }
        // Column-major design matrix and the two right-hand sides.
        self.a.clear();
        self.a.resize(nr * m, 0.0);
        self.b.clear();
        self.b.resize(2 * nr, 0.0);
        self.v.clear();
        self.v.resize(nr, 0.0);
        let mut mono = [0.0; 10];
        for (r, &j) in self.rows.iter().enumerate() {
            let s = dx[j] / rho;
            monomials(s.x, s.y, m, &mut mono);
            for (c, v) in mono.iter().take(m).enumerate() {
                self.a[c * nr + r] = *v;
            }
            self.b[r] = du[j].x;
            self.b[nr + r] = du[j].y;
        }
        let coef = match householder_lstsq(&mut self.a, &mut self.b, &mut self.v, nr, m) {
            Ok(c) => c,
            Err(rank) => {
                return Err(FitError::Degenerate {
                    order,
                    rank,
                    needed: m,
                    minimum,
                });
            }
        };
        // Unscale: c_α for the monomial ξ^α of ξ = ΔX/ρ (see the module docs).
        let (r1, r2, r3) = (rho, rho * rho, rho * rho * rho);
        let mut h = Matrix2::zeros();
        let mut g = [Matrix2::zeros(); 2];
        let mut k = [[0.0; 4]; 2];
        let mut w = Vec2::zeros();
        for i in 0..2 {
            let c = &coef[i];
            w[i] = c[0];
            h[(i, 0)] = c[1] / r1;
            h[(i, 1)] = c[2] / r1;
            if m > 3 {
                g[i] = Matrix2::new(2.0 * c[3] / r2, c[4] / r2, c[4] / r2, 2.0 * c[5] / r2);
            }
            if m > 6 {
                k[i] = [
                    6.0 * c[6] / r3,
                    2.0 * c[7] / r3,
                    2.0 * c[8] / r3,
                    6.0 * c[9] / r3,
                ];
            }
        }
        let mut residuals = std::mem::take(&mut out.residuals);
        residuals.clear();
        residuals.resize(n, Vec2::zeros());
        *out = GradientFit {
            order,
            pairs,
            origin,
            h,
            g,
            k,
            w_mean: w,
            residuals,
            dx,
            du,
        };
        for &j in &self.rows {
            let r = out.du[j] - out.w_mean - out.eval(&out.dx[j]);
            out.residuals[j] = r;
        }
        Ok(())
    }
}

/// One-shot convenience wrapper of [`GradientFitter::fit`].
pub fn fit_gradients(
    order: FitOrder,
    pairs: PairSet,
    x: &[Vec2],
    u: &[Vec2],
) -> Result<GradientFit, FitError> {
    GradientFitter::new().fit(order, pairs, x, u)
}

/// Least squares `min |A c − b|` for two right-hand sides by Householder QR with column
/// pivoting (LAPACK xGEQP3: partial column norms downdated after each reflection and
/// recomputed when cancellation has eaten half their digits). `a` is n×m column-major, `b`
/// n×2 column-major; both are overwritten. Returns the coefficients (first m entries per
/// right-hand side) or the numerical rank when a pivot falls below `RANK_TOL · |R_00|`.
fn householder_lstsq(
    a: &mut [f64],
    b: &mut [f64],
    v: &mut [f64],
    n: usize,
    m: usize,
) -> Result<[[f64; 10]; 2], usize> {
    let mut perm = [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 9];
    let col_norm2 = |a: &[f64], j: usize, k: usize| -> f64 {
        a[j * n + k..j * n + n].iter().map(|x| x * x).sum()
    };
    let mut norm2 = [0.0f64; 10];
    let mut norm2_ref = [0.0f64; 10];
    for j in 0..m {
        norm2[j] = col_norm2(a, j, 0);
        norm2_ref[j] = norm2[j];
    }
    let mut r00 = 0.0;
    for k in 0..m {
        // Pivot: the trailing column of largest remaining norm.
        let mut p = k;
        for j in k + 1..m {
            if norm2[j] > norm2[p] {
                p = j;
            }
        }
        if p != k {
            for r in 0..n {
                a.swap(k * n + r, p * n + r);
            }
            perm.swap(k, p);
            norm2.swap(k, p);
            norm2_ref.swap(k, p);
        }
        // Exact norm of the pivot column (the downdated value only chose it).
        let norm = col_norm2(a, k, k).sqrt();
        if k == 0 {
            r00 = norm;
        }
        if norm.is_nan() || norm <= RANK_TOL * r00 || r00 == 0.0 {
            return Err(k);
        }
        // Householder vector v = x − α e_1, α = −sign(x_0)|x|.
        let x0 = a[k * n + k];
        let alpha = if x0 >= 0.0 { -norm } else { norm };
        let len = n - k;
        v[..len].copy_from_slice(&a[k * n + k..k * n + n]);
        v[0] -= alpha;
        let vv: f64 = v[..len].iter().map(|x| x * x).sum();
        let beta = 2.0 / vv;
        for j in k + 1..m {
            let col = &mut a[j * n + k..j * n + n];
            let s = beta * col.iter().zip(&v[..len]).map(|(c, w)| c * w).sum::<f64>();
            col.iter_mut().zip(&v[..len]).for_each(|(c, w)| *c -= s * w);
            let top = col[0];
            norm2[j] -= top * top;
            if norm2[j] <= 1e-8 * norm2_ref[j] {
                norm2[j] = col_norm2(a, j, k + 1);
                norm2_ref[j] = norm2[j];
            }
        }
        for rhs in 0..2 {
            let col = &mut b[rhs * n + k..rhs * n + n];
            let s = beta * col.iter().zip(&v[..len]).map(|(c, w)| c * w).sum::<f64>();
            col.iter_mut().zip(&v[..len]).for_each(|(c, w)| *c -= s * w);
        }
        a[k * n + k] = alpha;
    }
    // Back substitution R c = Qᵀ b, then undo the column permutation.
    let mut out = [[0.0; 10]; 2];
    for rhs in 0..2 {
        let mut c = [0.0; 10];
        for k in (0..m).rev() {
            let mut s = b[rhs * n + k];
            for j in k + 1..m {
                s -= a[j * n + k] * c[j];
            }
            c[k] = s / a[k * n + k];
        }
        for k in 0..m {
            out[rhs][perm[k]] = c[k];
        }
    }
    Ok(out)
}
