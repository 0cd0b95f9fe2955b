//! The element library: isoparametric plane cells (T3, T6, Q4, Q8, Q9) carrying the
//! displacement u, and — for micropolar elements — the microrotation φ interpolated on the
//! same nodes or on the corner nodes only (one order lower).
//!
//! Names (FE_PROBLEMS.md): `"T6/T3"`, `"T6/T6"`, `"Q9/Q4"`, `"Q9/Q9"`, `"Q8/Q4"`, `"Q8/Q8"`,
//! `"T3/T3"`, `"Q4/Q4"` (u/φ, micropolar); `"T3"`, `"T6"`, `"Q4"`, `"Q8"`, `"Q9"` (classical).
//! A `b` after the u shape (`"Q9b/Q4"`, `"T6b"`, `"Q4b"`) selects the B̄ (mixed dilatation)
//! variant for near incompressibility: the dilatation tr H is replaced by its L2 projection
//! on a discontinuous pressure space — P1 {1, x, y} for Q8/Q9 (the inf-sup stable Q2–P1disc
//! pair), P0 for T6 (P2–P0) and Q4 (Q1–P0) — which works for any material because only the
//! kinematics change (Hughes 1980).
//!
//! Second-gradient elements (mixed C0, [`mixed_gradient`]) are named after the three fields
//! they interpolate, as in the literature (Matsushima et al.'s "Q8F4L1"): `"Q9F4L1"`,
//! `"Q8F4L1"`, `"T6F3L1"` — u on the 9/8/6 nodes of the cell, the relaxed displacement
//! gradient ψ ≈ ∇u on the 4/3 corner nodes (bilinear/linear, continuous), and the Lagrange
//! multiplier ρ that ties ψ to ∇u constant on the element (one "L" point). `"Q9F5L1"`,
//! `"Q8F5L1"`, `"T6F4L1"` add an element bubble to ψ (the stable choice, see
//! [`mixed_gradient`]).
//!
//! Geometry always uses the u interpolation of the cell (isoparametric); the Jacobian is
//! checked at every quadrature point and every node, and a non-positive or degenerate one is
//! an error naming the element.

pub mod mixed_gradient;
pub mod shape;

use crate::quadrature::{self, Rule};
use meshes::CellKind;
pub use shape::{MAX_NODES, Shape};

/// The interpolation of u and (optionally) φ on one cell kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ElementType {
    pub u: Shape,
    /// `None` for classical elements (no φ).
    pub phi: Option<Shape>,
    /// B̄ projection of the dilatation (module docs).
    pub bbar: bool,
    /// Second-gradient elements: the interpolation of the relaxed gradient ψ (the corner
    /// nodes' linear shape); `None` otherwise.
    pub psi: Option<Shape>,
    /// Second-gradient elements: ψ carries an element bubble besides the corner nodes.
    pub psi_bubble: bool,
    /// Second-gradient elements: modes of the element-wise multiplier ρ per component
    /// (1: constant); 0 otherwise.
    pub rho_modes: u8,
    /// Second-gradient elements: ρ (and the ψ bubble) are global DOFs (saddle point);
    /// otherwise they are eliminated element by element (`mixed_gradient`).
    pub rho_global: bool,
}

impl ElementType {
    /// Parses an element name (see the module docs).
    pub fn parse(name: &str) -> Option<Self> {
        if let Some(et) = mixed_gradient::parse(name) {
            return Some(et);
        }
        let (name, bbar) = match name.split_once('/') {
            Some((u, p)) if u.ends_with('b') => (format!("{}/{p}", &u[..u.len() - 1]), true),
            None if name.ends_with('b') => (name[..name.len() - 1].to_string(), true),
            _ => (name.to_string(), false),
        };
        let name = name.as_str();
        let shape = |s: &str| match s {
            "T3" => Some(Shape::T3),
            "T6" => Some(Shape::T6),
            "Q4" => Some(Shape::Q4),
            "Q8" => Some(Shape::Q8),
            "Q9" => Some(Shape::Q9),
            _ => None,
        };
        let et = match name.split_once('/') {
            None => ElementType {
                u: shape(name)?,
                phi: None,
                bbar,
                psi: None,
                psi_bubble: false,
                rho_modes: 0,
                rho_global: false,
            },
            Some((u, p)) => {
                let (u, p) = (shape(u)?, shape(p)?);
                let ok = p == u || p == u.linear();
                // Q8 φ on a Q9 cell (or the reverse) is not a sub-interpolation of the cell.
                if !ok {
                    return None;
                }
                ElementType {
                    u,
                    phi: Some(p),
                    bbar,
                    psi: None,
                    psi_bubble: false,
                    rho_modes: 0,
                    rho_global: false,
                }
            }
        };
        // T3's dilatation is already constant: B̄ would change nothing.
        (!(bbar && et.u == Shape::T3)).then_some(et)
    }

    /// The canonical name.
    pub fn name(&self) -> String {
        if let Some(n) = mixed_gradient::name(self) {
            return n;
        }
        let b = if self.bbar { "b" } else { "" };
        match self.phi {
            None => format!("{:?}{b}", self.u),
            Some(p) => format!("{:?}{b}/{p:?}", self.u),
        }
    }

    /// The cell kind this element lives on.
    pub fn cell_kind(&self) -> CellKind {
        match self.u {
            Shape::T3 => CellKind::Tri3,
            Shape::T6 => CellKind::Tri6,
            Shape::Q4 => CellKind::Quad4,
            Shape::Q8 => CellKind::Quad8,
            Shape::Q9 => CellKind::Quad9,
            Shape::L2 => CellKind::Line2,
            Shape::L3 => CellKind::Line3,
        }
    }

    /// The boundary line kind of this cell kind.
    pub fn line_kind(&self) -> CellKind {
        if self.u.is_quadratic() {
            CellKind::Line3
        } else {
            CellKind::Line2
        }
    }

    /// Number of φ nodes of a cell (0 for classical elements); they are the first ones of the
    /// cell's node list.
    pub fn phi_nodes(&self) -> usize {
        self.phi.map_or(0, Shape::nodes)
    }

    /// Number of ψ nodes of a cell (0 unless second-gradient); the first ones of the cell.
    pub fn psi_nodes(&self) -> usize {
        self.psi.map_or(0, Shape::nodes)
    }

    /// Whether this is a mixed second-gradient element (u, ψ, ρ).
    pub fn is_gradient(&self) -> bool {
        self.psi.is_some()
    }

    /// The stiffness quadrature ("full" integration): exact for the stiffness of straight-sided
    /// (affine) cells including the μ_c φψ term. Triangles: degree 2 (T3), 4 (T6); quads:
    /// 2×2 (Q4), 3×3 (Q8, Q9). This is `quadrature_degree` 2 and 4 of FE_PROBLEMS.md.
    pub fn stiffness_rule(&self) -> Rule {
        match self.u {
            Shape::T3 => quadrature::triangle(2),
            Shape::T6 => quadrature::triangle(4),
            Shape::Q4 => quadrature::gauss_square(2),
            _ => quadrature::gauss_square(3),
        }
    }

    /// Number of B̄ pressure modes (0 without B̄).
    pub fn pressure_modes(&self) -> usize {
        match (self.bbar, self.u) {
            (false, _) => 0,
            (true, Shape::Q8 | Shape::Q9) => 3,
            (true, _) => 1,
        }
    }

    /// The quadrature degree of [`Self::stiffness_rule`] (the dolfinx `quadrature_degree`).
    pub fn quadrature_degree(&self) -> usize {
        if self.u.is_quadratic() { 4 } else { 2 }
    }

    /// A higher rule for body loads and error norms of smooth fields.
    pub fn load_rule(&self) -> Rule {
        if self.u.is_triangle() {
            quadrature::triangle(10)
        } else {
            quadrature::gauss_square(6)
        }
    }
}

/// Interpolation data at one point of a cell.
#[derive(Debug, Clone, Copy)]
pub struct PointData {
    /// Physical position.
    pub x: [f64; 2],
    /// det of the Jacobian ∂x/∂ξ.
    pub det_j: f64,
    /// u shape values and physical gradients.
    pub n: [f64; MAX_NODES],
    pub dn: [[f64; 2]; MAX_NODES],
    /// φ shape values and physical gradients (the first `phi_nodes` entries).
    pub m: [f64; MAX_NODES],
    pub dm: [[f64; 2]; MAX_NODES],
    /// ψ shape values and physical gradients (second-gradient elements): the corner nodes,
    /// then the element bubble if the element has one.
    pub p: [f64; mixed_gradient::MAX_PSI],
    pub dp: [[f64; 2]; mixed_gradient::MAX_PSI],
}

/// A cell with a non-positive or degenerate Jacobian.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "element {id} is inverted or degenerate: det J = {det_j:.3e} at reference point ({:.3}, {:.3}) (element area scale {scale:.3e})",
    xi[0],
    xi[1]
)]
pub struct JacobianError {
    /// The file's element id.
    pub id: usize,
    pub det_j: f64,
    pub xi: [f64; 2],
    pub scale: f64,
}

/// Evaluates the interpolation of `et` on a cell with node coordinates `xs` at reference
/// point `xi`. `scale` is a characteristic squared size of the cell; det J ≤ 1e-10·scale
/// (relative to the reference measure) is degenerate.
pub fn eval_point(
    et: &ElementType,
    xs: &[[f64; 2]],
    xi: [f64; 2],
    id: usize,
    scale: f64,
) -> Result<PointData, JacobianError> {
    let mut n = [0.0; MAX_NODES];
    let mut dr = [[0.0; 2]; MAX_NODES];
    et.u.eval(xi, &mut n, &mut dr);
    let nn = et.u.nodes();
    let mut x = [0.0; 2];
    let mut j = [[0.0; 2]; 2];
    for a in 0..nn {
        for i in 0..2 {
            x[i] += n[a] * xs[a][i];
            for k in 0..2 {
                j[i][k] += xs[a][i] * dr[a][k];
            }
        }
    }
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let ref_area = if et.u.is_triangle() { 2.0 } else { 0.25 };
    if det.is_nan() || det * ref_area <= 1e-10 * scale {
        return Err(JacobianError {
            id,
            det_j: det,
            xi,
            scale,
        });
    }
    let inv = [
        [j[1][1] / det, -j[0][1] / det],
        [-j[1][0] / det, j[0][0] / det],
    ];
    let phys = |d: &[[f64; 2]; MAX_NODES], k: usize| {
        let mut o = [[0.0; 2]; MAX_NODES];
        for a in 0..k {
            o[a] = [
                d[a][0] * inv[0][0] + d[a][1] * inv[1][0],
                d[a][0] * inv[0][1] + d[a][1] * inv[1][1],
            ];
        }
        o
    };
    let dn = phys(&dr, nn);
    let (m, dm) = match et.phi {
        None => ([0.0; MAX_NODES], [[0.0; 2]; MAX_NODES]),
        Some(p) if p == et.u => (n, dn),
        Some(p) => {
            let mut m = [0.0; MAX_NODES];
            let mut d = [[0.0; 2]; MAX_NODES];
            p.eval(xi, &mut m, &mut d);
            (m, phys(&d, p.nodes()))
        }
    };
    let (mut p, mut dp) = (
        [0.0; mixed_gradient::MAX_PSI],
        [[0.0; 2]; mixed_gradient::MAX_PSI],
    );
    if let Some(ps) = et.psi {
        let k = ps.nodes();
        let mut v = [0.0; MAX_NODES];
        let mut d = [[0.0; 2]; MAX_NODES];
        ps.eval(xi, &mut v, &mut d);
        if et.psi_bubble {
            let (b, db) = mixed_gradient::bubble(et.u, xi);
            v[k] = b;
            d[k] = db;
        }
        let n = k + et.psi_bubble as usize;
        let g = phys(&d, n);
        p[..n].copy_from_slice(&v[..n]);
        dp[..n].copy_from_slice(&g[..n]);
    }
    Ok(PointData {
        x,
        det_j: det,
        n,
        dn,
        m,
        dm,
        p,
        dp,
    })
}

/// A characteristic squared size of a cell: the squared diagonal of its corner bounding box.
pub fn size_scale(xs: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in xs {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2)
}

/// Checks the Jacobian of a cell at its quadrature points and at its nodes.
pub fn check_cell(
    et: &ElementType,
    xs: &[[f64; 2]],
    rule: &Rule,
    id: usize,
) -> Result<(), JacobianError> {
    let scale = size_scale(xs);
    for p in rule.points.iter().chain(et.u.node_coords()) {
        eval_point(et, xs, *p, id, scale)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_pairs_are_refused() {
        for n in [
            "T3", "T6", "Q4", "Q8", "Q9", "T6/T3", "T6/T6", "Q9/Q4", "Q9/Q9", "Q8/Q4", "Q8/Q8",
            "T3/T3", "Q4/Q4", "Q9b/Q4", "T6b", "Q4b",
        ] {
            assert_eq!(ElementType::parse(n).unwrap().name(), n);
        }
        for n in ["Q9/Q8", "T6/Q4", "T3/T6", "P2", "", "T3b", "Q9/Q4b"] {
            assert!(ElementType::parse(n).is_none(), "{n}");
        }
    }

    #[test]
    fn inverted_and_degenerate_cells_are_reported_with_their_id() {
        let et = ElementType::parse("Q4").unwrap();
        let good = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        check_cell(&et, &good, &et.stiffness_rule(), 7).unwrap();
        let inverted = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        let e = check_cell(&et, &inverted, &et.stiffness_rule(), 7).unwrap_err();
        assert_eq!(e.id, 7);
        assert!(e.to_string().contains("element 7"));
        let flat = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert!(check_cell(&et, &flat, &et.stiffness_rule(), 9).is_err());
        // A bow-tie Q4 is fine at some points and inverted at a corner.
        let bowtie = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        assert!(check_cell(&et, &bowtie, &et.stiffness_rule(), 3).is_err());
    }
}
