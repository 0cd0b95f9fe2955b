//! Mixed C0 second-gradient elements (Shu, King & Fleck 1999; Kouznetsova et al. 2004;
//! Matsushima et al.'s Q8F4L1).
//!
//! A second-gradient energy W(∇u, ∇∇u) needs C1 displacements. The mixed formulation keeps
//! C0 interpolations by introducing the relaxed displacement gradient ψ ≈ ∇u as a field of
//! its own and a Lagrange multiplier ρ that ties the two weakly:
//!
//! Π(u, ψ, ρ) = ∫ W(H = ∇u, G = sym₂₃ ∇ψ) dA + ∫ ρ : (ψ − ∇u) dA − W_ext,
//!
//! with G_ijk = ½(∂_k ψ_ij + ∂_j ψ_ik) (ψ_ij ≈ ∂_j u_i). Its stationarity conditions are
//!
//! * δu:  ∫ (T − ρ) : ∇δu = ∫ f·δu + ∮ t̄·δu + Σ E·δu   (ρ acts as the relative stress),
//! * δψ:  ∫ Q ⋮ ∇δψ + ∫ ρ : δψ = ∮ m̄ : δψ,
//! * δρ:  ∫ δρ : (ψ − ∇u) = 0,
//!
//! so that in the continuum ρ = div Q (ρ_ij = ∂_k Q_ijk) and the total stress is
//! σ = T − ρ = T − div Q (Mindlin's Form II, reference-solutions.md §4.1). Reactions at
//! prescribed u DOFs are therefore total-stress resultants.
//!
//! **Orders** (the stable choice, shown in the tests `gradient_stability`). u on the
//! quadratic cell (Q9, Q8 or T6); ψ continuous on the corner nodes (Q4 or T3) plus one
//! element bubble b per component ((1 − ξ²)(1 − η²), 27λ₁λ₂λ₃); ρ constant per element
//! ("L1"). Names "Q9F5L1", "Q8F5L1", "T6F4L1" (5 or 4 ψ shapes, 1 multiplier point). The
//! bubble gives every element multiplier a ψ DOF of its own (∫_K ρ_K b ≠ 0), so the
//! multiplier is controlled element by element and the discrete inf–sup constant does not
//! decay under refinement. Without it ("Q9F4L1", Matsushima et al.'s Q8F4L1 on a Q9 cell,
//! kept for the stability study) a constant ρ_i1 alternating from element row to element
//! row is orthogonal to ∇u for u fixed on x = const edges and to every bilinear ψ that
//! vanishes on the edges: with clamped edges the matrix is singular, with only the normal
//! gradient clamped the multiplier is controlled from the boundary rows alone and grows
//! like 1/h (measured: the multiplier error of the manufactured solution diverges).
//!
//! **The multiplier eliminated element by element.** With a constant ρ per element the
//! constraint says ∫_K ψ = ∫_K ∇u, four equations per element, and the bubble amplitude
//! ψ_b enters them through ∫_K b > 0: ψ_b = (∫_K ∇u − Σ_a ψ_a ∫_K N_a) / ∫_K b, a linear
//! map of the element's u and corner-ψ DOFs that does not involve the material. Slaving ψ_b
//! this way solves the constraint exactly, so minimizing Π over (u, ψ_corner) alone gives
//! the same discrete u and ψ as the saddle point, with a symmetric positive definite
//! tangent (Cholesky instead of LU, about 40 % fewer unknowns, no zero diagonal); ρ is
//! recovered per element from the bubble's equation, ρ_K = −(1/∫_K b) ∫_K Q ⋮ ∇(b e_ij).
//! This is the default; the names with a `g` ("Q9F5L1g") keep ψ_b and ρ as global DOFs
//! and solve the symmetric indefinite system by LU (the tests check that both give the same
//! solution to round-off).
//!
//! **Boundary conditions** (Mindlin; reference §4.1). Essential: u, and the normal gradient
//! ∂_n u on the normal components ψ·n (on an axis-parallel edge x = const: ψ_i1; y = const:
//! ψ_i2). Where u_i is prescribed along the edge its tangential derivative is known and the
//! tangential component ψ_i·s is prescribed with it (`bc::NormalGradient`); otherwise the
//! multiplier of the continuum has a surface part −(Q n s) ⊗ s on that edge which the
//! constant ρ can only approximate by a boundary layer, and the rates drop (measured).
//! Natural: the traction P (work on u), the double traction R = n·Q·n (R_i = Q_ijk n_j n_k,
//! work on ∂_n u, applied as m̄ = R ⊗ n on ψ), and at a corner of a polygonal boundary the
//! corner force E = [[Q_ijk n_j s_k]] (work on u at the corner node, a point load). With
//! ψ = ∇u the mixed virtual work ∮ t̄·δu + ∮ (R⊗n):∇δu + Σ E·δu is exactly Mindlin's, so
//! the mixed element carries the corner force as a nodal force on u, and the tangential
//! part of Q·n on a free edge through the boundary layer of ρ (the surface part of the
//! continuum's multiplier, which in the δu equation integrates by parts along the edge into
//! P and the corner jumps). A corner whose u is prescribed takes its corner force as a
//! reaction.

use super::{ElementType, MAX_NODES, PointData, Shape};

/// Largest local DOF count of any element (Q9F5L1: 18 + 20 + 4).
pub const MAX_DOFS: usize = 2 * MAX_NODES + 20 + 4;

/// Largest number of ψ shape functions (4 corners + the bubble).
pub const MAX_PSI: usize = 5;

/// Parses "Q9F5L1", "Q8F5L1", "T6F4L1" (ψ on the corners plus an element bubble, ρ and
/// the bubble eliminated per element), the same with a trailing `g` (ρ and the bubble as
/// global DOFs, saddle point), and "Q9F4L1", "Q8F4L1", "T6F3L1" (no bubble, global ρ: the
/// unstable pairing of the stability study).
pub fn parse(name: &str) -> Option<ElementType> {
    let (u, psi, bubble, rest) = match name.get(..4)? {
        "Q9F4" => (Shape::Q9, Shape::Q4, false, &name[4..]),
        "Q8F4" => (Shape::Q8, Shape::Q4, false, &name[4..]),
        "T6F3" => (Shape::T6, Shape::T3, false, &name[4..]),
        "Q9F5" => (Shape::Q9, Shape::Q4, true, &name[4..]),
        "Q8F5" => (Shape::Q8, Shape::Q4, true, &name[4..]),
        "T6F4" => (Shape::T6, Shape::T3, true, &name[4..]),
        _ => return None,
    };
    let rho_global = match rest {
        "L1" => !bubble,
        "L1g" if bubble => true,
        _ => return None,
    };
    Some(ElementType {
        u,
        phi: None,
        bbar: false,
        psi: Some(psi),
        psi_bubble: bubble,
        rho_modes: 1,
        rho_global,
    })
}

/// The name of a mixed gradient element (None for the other kinds).
pub fn name(et: &ElementType) -> Option<String> {
    let psi = et.psi?;
    Some(format!(
        "{:?}F{}L{}{}",
        et.u,
        psi.nodes() + et.psi_bubble as usize,
        et.rho_modes,
        if et.psi_bubble && et.rho_global {
            "g"
        } else {
            ""
        }
    ))
}

/// The element bubble of the ψ space at reference point `xi`: value and reference
/// gradient; (1 − ξ²)(1 − η²) on the square, 27 λ₁λ₂λ₃ on the triangle (both 1 at the
/// centre, 0 on the element boundary).
pub fn bubble(u: Shape, xi: [f64; 2]) -> (f64, [f64; 2]) {
    let (x, y) = (xi[0], xi[1]);
    if u.is_triangle() {
        let l = 1.0 - x - y;
        (27.0 * l * x * y, [27.0 * y * (l - x), 27.0 * x * (l - y)])
    } else {
        (
            (1.0 - x * x) * (1.0 - y * y),
            [-2.0 * x * (1.0 - y * y), -2.0 * y * (1.0 - x * x)],
        )
    }
}

/// The multiplier modes of an element: ρ(x) = Σ_m r_m p_m(x) per component with
/// p = {1, (x − x_c)/L, (y − y_c)/L} (the first `n`), x_c the centroid of the corner nodes
/// and L the square root of the cell's size scale (so the modes are O(1)).
#[derive(Debug, Clone, Copy)]
pub struct RhoModes {
    pub n: usize,
    pub center: [f64; 2],
    pub len: f64,
}

impl RhoModes {
    pub fn new(et: &ElementType, xs: &[[f64; 2]], scale: f64) -> Self {
        let nc = et.u.corners();
        let mut c = [0.0; 2];
        for p in &xs[..nc] {
            c[0] += p[0] / nc as f64;
            c[1] += p[1] / nc as f64;
        }
        RhoModes {
            n: et.rho_modes as usize,
            center: c,
            len: scale.sqrt(),
        }
    }

    pub fn at(&self, x: [f64; 2]) -> [f64; 3] {
        [
            1.0,
            (x[0] - self.center[0]) / self.len,
            (x[1] - self.center[1]) / self.len,
        ]
    }
}

/// Local DOF layout of a mixed element: u pairs per node from 0, then (ψ11, ψ12, ψ21, ψ22)
/// per ψ shape carried as DOFs (the corner nodes, then the bubble if it is global) from
/// `psi`, then the multiplier (4 components per mode) from `rho` if it is global.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    pub nu: usize,
    /// ψ corner nodes.
    pub nc: usize,
    /// ψ shapes carried as DOFs (corners, plus the bubble if global).
    pub npsi: usize,
    /// Whether the element has a bubble (as DOFs or slaved).
    pub bubble: bool,
    pub psi: usize,
    pub rho: usize,
    /// Multiplier modes per component carried as DOFs (0 when eliminated).
    pub nrho: usize,
    pub nd: usize,
}

impl Layout {
    pub fn of(et: &ElementType) -> Self {
        let nu = et.u.nodes();
        let nc = et.psi_nodes();
        let global = et.rho_global;
        let npsi = nc + (et.psi_bubble && global) as usize;
        let psi = 2 * nu;
        let rho = psi + 4 * npsi;
        let nrho = if global { et.rho_modes as usize } else { 0 };
        Layout {
            nu,
            nc,
            npsi,
            bubble: et.psi_bubble,
            psi,
            rho,
            nrho,
            nd: rho + 4 * nrho,
        }
    }

    /// Whether the bubble is slaved to the constraint (ρ eliminated).
    pub fn condensed(&self) -> bool {
        self.bubble && self.nrho == 0
    }
}

/// A slaved edge bubble: on a boundary edge where the tangential part of ψ_i· is free,
/// ψ_ij gains β_e(x) a s̄_j with the amplitude a = row · x_e chosen so that
/// ∫_e ψ_ij s_j ds = ∫_e ∂_s u_i ds = u_i(end) − u_i(start) (an eliminated P0 edge
/// multiplier: it carries the surface part −(Q n s) of the continuum's multiplier).
#[derive(Debug, Clone, Copy)]
pub struct EdgeSlave {
    pub edge: usize,
    /// The displacement component i.
    pub comp: usize,
    /// Unit chord direction of the edge, start → end (counter-clockwise in the cell).
    pub sbar: [f64; 2],
    pub row: [f64; MAX_DOFS],
}

/// The per-element operators of a mixed element: its layout, the multiplier modes, the slave
/// map of the element-bubble amplitudes when ρ is eliminated (ψ_b = S x_e), and the slaved
/// edge bubbles of its free boundary edges.
#[derive(Debug, Clone)]
pub struct Mixed {
    pub lay: Layout,
    pub modes: RhoModes,
    /// Rows (ψ11, ψ12, ψ21, ψ22)_b over the element DOFs (condensed elements).
    pub slave: Option<[[f64; MAX_DOFS]; 4]>,
    /// ∫_K b dA.
    pub bubble_integral: f64,
    u: Shape,
    edges: [Option<EdgeSlave>; 8],
}

/// The edge bubble of local edge `e` at a point, from the cell's shape functions: the
/// serendipity/Lagrange mid-node shape that vanishes on the other edges — Q8 and T6: the
/// edge's mid-node shape; Q9: mid-node + ½ face-node shape (= ½(1 − ξ²)(1 − η) on edge 0).
fn edge_bubble(
    u: Shape,
    e: usize,
    n: &[f64; MAX_NODES],
    dn: &[[f64; 2]; MAX_NODES],
) -> (f64, [f64; 2]) {
    match u {
        Shape::Q9 => (
            n[4 + e] + 0.5 * n[8],
            [dn[4 + e][0] + 0.5 * dn[8][0], dn[4 + e][1] + 0.5 * dn[8][1]],
        ),
        Shape::Q8 => (n[4 + e], dn[4 + e]),
        _ => (n[3 + e], dn[3 + e]),
    }
}

impl Mixed {
    /// Builds the operators of the element with node coordinates `xs`, integrating with the
    /// element's stiffness rule (points with a degenerate Jacobian are skipped: the cell
    /// check refuses such cells before); `free_edges` as `assembly::Element::free_edges`.
    pub fn new(
        et: &ElementType,
        xs: &[[f64; 2]],
        rule: &crate::quadrature::Rule,
        id: usize,
        free_edges: u8,
    ) -> Self {
        let lay = Layout::of(et);
        let scale = super::size_scale(xs);
        let modes = RhoModes::new(et, xs, scale);
        let mut edges = [None; 8];
        let nc = et.u.corners();
        if free_edges != 0 {
            let psi_shape = et.psi.expect("mixed element");
            let corners = et.u.node_coords();
            let (gx, gw) = crate::quadrature::gauss_legendre(3);
            for e in 0..nc {
                if free_edges & (3 << (2 * e)) == 0 {
                    continue;
                }
                let (c0, c1) = (corners[e], corners[(e + 1) % nc]);
                let dxi = [0.5 * (c1[0] - c0[0]), 0.5 * (c1[1] - c0[1])];
                let (v0, v1) = (xs[e], xs[(e + 1) % nc]);
                let chord = [v1[0] - v0[0], v1[1] - v0[1]];
                let cl = chord[0].hypot(chord[1]);
                let sbar = [chord[0] / cl, chord[1] / cl];
                // ∫ β (s̄·s) ds and ∫ N^ψ_a s_j ds along the edge.
                let mut ib = 0.0;
                let mut ip = [[0.0; 2]; 4];
                for (t, w) in gx.iter().zip(&gw) {
                    let xi = [
                        0.5 * (1.0 - t) * c0[0] + 0.5 * (1.0 + t) * c1[0],
                        0.5 * (1.0 - t) * c0[1] + 0.5 * (1.0 + t) * c1[1],
                    ];
                    let mut n = [0.0; MAX_NODES];
                    let mut d = [[0.0; 2]; MAX_NODES];
                    et.u.eval(xi, &mut n, &mut d);
                    let mut tan = [0.0; 2];
                    for a in 0..et.u.nodes() {
                        for i in 0..2 {
                            tan[i] += xs[a][i] * (d[a][0] * dxi[0] + d[a][1] * dxi[1]);
                        }
                    }
                    let tl = tan[0].hypot(tan[1]);
                    let sv = [tan[0] / tl, tan[1] / tl];
                    let ds = tl * w;
                    let (beta, _) = edge_bubble(et.u, e, &n, &d);
                    ib += beta * (sbar[0] * sv[0] + sbar[1] * sv[1]) * ds;
                    let mut pn = [0.0; MAX_NODES];
                    psi_shape.eval(xi, &mut pn, &mut [[0.0; 2]; MAX_NODES]);
                    for a in 0..lay.nc {
                        for j in 0..2 {
                            ip[a][j] += pn[a] * sv[j] * ds;
                        }
                    }
                }
                for i in 0..2 {
                    if free_edges & (1 << (2 * e + i)) == 0 {
                        continue;
                    }
                    let mut row = [0.0; MAX_DOFS];
                    row[2 * ((e + 1) % nc) + i] += 1.0 / ib;
                    row[2 * e + i] -= 1.0 / ib;
                    for a in 0..lay.nc {
                        for j in 0..2 {
                            row[lay.psi + 4 * a + 2 * i + j] -= ip[a][j] / ib;
                        }
                    }
                    edges[2 * e + i] = Some(EdgeSlave {
                        edge: e,
                        comp: i,
                        sbar,
                        row,
                    });
                }
            }
        }
        let mut beta = 0.0;
        let mut slave = None;
        if lay.bubble {
            let mut s = [[0.0; MAX_DOFS]; 4];
            for (q, w) in rule.points.iter().zip(&rule.weights) {
                let Ok(pd) = super::eval_point(et, xs, *q, id, scale) else {
                    continue;
                };
                let dw = w * pd.det_j;
                beta += pd.p[lay.nc] * dw;
                if lay.condensed() {
                    for i in 0..2 {
                        for j in 0..2 {
                            let c = 2 * i + j;
                            for a in 0..lay.nu {
                                s[c][2 * a + i] += pd.dn[a][j] * dw;
                            }
                            for a in 0..lay.nc {
                                s[c][lay.psi + 4 * a + c] -= pd.p[a] * dw;
                            }
                        }
                    }
                    for es in edges.iter().flatten() {
                        let (b, _) = edge_bubble(et.u, es.edge, &pd.n, &pd.dn);
                        for j in 0..2 {
                            let c = 2 * es.comp + j;
                            let f = b * es.sbar[j] * dw;
                            for col in 0..lay.nd {
                                s[c][col] -= f * es.row[col];
                            }
                        }
                    }
                }
            }
            if lay.condensed() {
                for row in &mut s {
                    for v in row.iter_mut() {
                        *v /= beta;
                    }
                }
                slave = Some(s);
            }
        }
        Mixed {
            lay,
            modes,
            slave,
            bubble_integral: beta,
            u: et.u,
            edges,
        }
    }

    /// Rows of ψ_c and ∂_k ψ_c (c = 2i + j, ψ_ij ≈ ∂_j u_i) over the element DOFs at a point:
    /// `psi[c]·x_e = ψ_c`, `dpsi[k][c]·x_e = ∂_k ψ_c`.
    pub fn psi_rows(
        &self,
        pd: &PointData,
        psi: &mut [[f64; MAX_DOFS]; 4],
        dpsi: &mut [[[f64; MAX_DOFS]; 4]; 2],
    ) {
        let lay = &self.lay;
        let nd = lay.nd;
        for c in 0..4 {
            psi[c][..nd].fill(0.0);
            dpsi[0][c][..nd].fill(0.0);
            dpsi[1][c][..nd].fill(0.0);
        }
        for a in 0..lay.npsi {
            for c in 0..4 {
                let col = lay.psi + 4 * a + c;
                psi[c][col] += pd.p[a];
                dpsi[0][c][col] += pd.dp[a][0];
                dpsi[1][c][col] += pd.dp[a][1];
            }
        }
        if let Some(s) = &self.slave {
            let (b, db) = (pd.p[lay.nc], pd.dp[lay.nc]);
            for c in 0..4 {
                for col in 0..nd {
                    psi[c][col] += b * s[c][col];
                    dpsi[0][c][col] += db[0] * s[c][col];
                    dpsi[1][c][col] += db[1] * s[c][col];
                }
            }
        }
        for es in self.edges.iter().flatten() {
            let (b, db) = edge_bubble(self.u, es.edge, &pd.n, &pd.dn);
            for j in 0..2 {
                let c = 2 * es.comp + j;
                let sj = es.sbar[j];
                for col in 0..nd {
                    let r = es.row[col] * sj;
                    psi[c][col] += b * r;
                    dpsi[0][c][col] += db[0] * r;
                    dpsi[1][c][col] += db[1] * r;
                }
            }
        }
    }

    /// (ψ, ∇ψ) at a point from the element DOF values: ψ[i][j] ≈ ∂_j u_i,
    /// dψ[i][j][k] = ∂_k ψ_ij.
    pub fn psi_values(&self, pd: &PointData, ue: &[f64]) -> ([[f64; 2]; 2], [[[f64; 2]; 2]; 2]) {
        let mut psi = [[0.0; MAX_DOFS]; 4];
        let mut dpsi = [[[0.0; MAX_DOFS]; 4]; 2];
        self.psi_rows(pd, &mut psi, &mut dpsi);
        let nd = self.lay.nd;
        let dot = |r: &[f64; MAX_DOFS]| r[..nd].iter().zip(ue).map(|(a, b)| a * b).sum::<f64>();
        let mut v = [[0.0; 2]; 2];
        let mut d = [[[0.0; 2]; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                v[i][j] = dot(&psi[2 * i + j]);
                for k in 0..2 {
                    d[i][j][k] = dot(&dpsi[k][2 * i + j]);
                }
            }
        }
        (v, d)
    }
}

/// Rows 4..10 of the generalized strain operator (G111, G112, G122, G211, G212, G222 from
/// G_ijk = ½(∂_kψ_ij + ∂_jψ_ik)) into `b` (row-major, stride `nd`, rows 0..4 untouched).
pub fn g_rows(mx: &Mixed, pd: &PointData, b: &mut [f64]) {
    let nd = mx.lay.nd;
    let mut psi = [[0.0; MAX_DOFS]; 4];
    let mut dpsi = [[[0.0; MAX_DOFS]; 4]; 2];
    mx.psi_rows(pd, &mut psi, &mut dpsi);
    for i in 0..2 {
        let r = 4 + 3 * i;
        let (c1, c2) = (2 * i, 2 * i + 1); // ψ_i1, ψ_i2
        for col in 0..nd {
            b[r * nd + col] = dpsi[0][c1][col];
            b[(r + 1) * nd + col] = 0.5 * (dpsi[1][c1][col] + dpsi[0][c2][col]);
            b[(r + 2) * nd + col] = dpsi[1][c2][col];
        }
    }
}

/// G = sym₂₃(∇ψ) at a point from the element DOF values.
pub fn g_at(mx: &Mixed, pd: &PointData, ue: &[f64]) -> [[[f64; 2]; 2]; 2] {
    let (_, d) = mx.psi_values(pd, ue);
    let mut g = [[[0.0; 2]; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                g[i][j][k] = 0.5 * (d[i][j][k] + d[i][k][j]);
            }
        }
    }
    g
}

/// ∇ψ at a point, [i][j][k] = ∂_k ψ_ij (for error norms).
pub fn grad_psi_at(mx: &Mixed, pd: &PointData, ue: &[f64]) -> [[[f64; 2]; 2]; 2] {
    mx.psi_values(pd, ue).1
}

/// ψ at a point from the element DOF values, ψ[i][j] ≈ ∂_j u_i.
pub fn psi_at(mx: &Mixed, pd: &PointData, ue: &[f64]) -> [[f64; 2]; 2] {
    mx.psi_values(pd, ue).0
}

/// ρ at a point from the element DOF values (global multipliers; zero when eliminated, see
/// `gradient::element_multipliers`).
pub fn rho_at(mx: &Mixed, pd: &PointData, ue: &[f64]) -> [[f64; 2]; 2] {
    let lay = &mx.lay;
    let p = mx.modes.at(pd.x);
    let mut r = [[0.0; 2]; 2];
    for m in 0..lay.nrho {
        for i in 0..2 {
            for j in 0..2 {
                r[i][j] += p[m] * ue[lay.rho + 4 * m + 2 * i + j];
            }
        }
    }
    r
}

/// Adds the constraint terms ∫ ρ : (ψ − ∇u) of one quadrature point (weight × det J = `dw`)
/// to the element internal forces `fe` and — if `ke` is given — to the element matrix
/// (row-major `nd × nd`): the rows and columns of ρ against u and ψ, symmetric. Nothing for
/// an element whose multiplier is eliminated.
pub fn add_constraint(
    mx: &Mixed,
    pd: &PointData,
    dw: f64,
    ue: &[f64],
    fe: &mut [f64],
    ke: Option<&mut [f64]>,
) {
    let lay = &mx.lay;
    if lay.nrho == 0 {
        return;
    }
    let nd = lay.nd;
    let p = mx.modes.at(pd.x);
    // D_c = ψ_c − ∂_j u_i as rows over the element DOFs, c = 2i + j.
    let mut d = [[0.0; MAX_DOFS]; 4];
    let mut dpsi = [[[0.0; MAX_DOFS]; 4]; 2];
    mx.psi_rows(pd, &mut d, &mut dpsi);
    for i in 0..2 {
        for j in 0..2 {
            for a in 0..lay.nu {
                d[2 * i + j][2 * a + i] -= pd.dn[a][j];
            }
        }
    }
    let mut gap = [0.0; 4];
    for c in 0..4 {
        gap[c] = d[c][..nd].iter().zip(ue).map(|(a, b)| a * b).sum();
    }
    let rho = rho_at(mx, pd, ue);
    for m in 0..lay.nrho {
        for c in 0..4 {
            fe[lay.rho + 4 * m + c] += p[m] * gap[c] * dw;
        }
    }
    for c in 0..4 {
        let rr = rho[c / 2][c % 2] * dw;
        for col in 0..nd {
            fe[col] += rr * d[c][col];
        }
    }
    let Some(ke) = ke else { return };
    for m in 0..lay.nrho {
        let pm = p[m] * dw;
        for c in 0..4 {
            let row = lay.rho + 4 * m + c;
            for col in 0..nd {
                let v = pm * d[c][col];
                if v != 0.0 {
                    ke[row * nd + col] += v;
                    ke[col * nd + row] += v;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for n in [
            "Q9F4L1", "Q8F4L1", "T6F3L1", "Q9F5L1", "Q8F5L1", "T6F4L1", "Q9F5L1g", "T6F4L1g",
        ] {
            let et = ElementType::parse(n).unwrap();
            assert_eq!(et.name(), n);
            assert!(et.is_gradient());
        }
        for n in [
            "Q9F4", "Q9F3L1", "T6F5L1", "Q4F4L1", "Q9F4L2", "Q9F4L3", "T6F3L3", "Q9F4L1g",
        ] {
            assert!(ElementType::parse(n).is_none(), "{n}");
        }
        let lay = Layout::of(&ElementType::parse("Q9F4L1").unwrap());
        assert_eq!((lay.psi, lay.rho, lay.nd), (18, 34, 38));
        let lay = Layout::of(&ElementType::parse("Q9F5L1g").unwrap());
        assert_eq!((lay.psi, lay.rho, lay.nd), (18, 38, 42));
        let lay = Layout::of(&ElementType::parse("Q9F5L1").unwrap());
        assert_eq!((lay.psi, lay.nd), (18, 34));
        assert!(lay.condensed());
        // The bubble vanishes on the element boundary and its gradient matches differences.
        for u in [Shape::Q9, Shape::T6] {
            // Corner and edge nodes (Q9's face node, the last, is interior: b = 1 there).
            let nb = if u == Shape::Q9 { 8 } else { 6 };
            for &c in &u.node_coords()[..nb] {
                assert!(bubble(u, c).0.abs() < 1e-15);
            }
            if u == Shape::Q9 {
                assert_eq!(bubble(u, [0.0, 0.0]).0, 1.0);
            }
            let (p, d) = ([0.21, 0.33], 1e-6);
            let g = bubble(u, p).1;
            for k in 0..2 {
                let (mut a, mut b) = (p, p);
                a[k] += d;
                b[k] -= d;
                let fd = (bubble(u, a).0 - bubble(u, b).0) / (2.0 * d);
                assert!((fd - g[k]).abs() < 1e-8);
            }
        }
    }
}
