//! The choice of orders of the mixed second-gradient elements, shown numerically
//! (`element::mixed_gradient`, `gradient::stability`): zero-energy modes of single elements
//! and patches, and the discrete inf–sup constant of the multiplier under refinement.

use macro_fem::Model;
use macro_fem::bc::{BoundaryConditions, Component};
use macro_fem::element::ElementType;
use macro_fem::gradient::stability::{dense_tangent, inf_sup, zero_modes};
use macro_fem::material::{Formulation, GradientConstants, GradientElastic};

fn material() -> GradientElastic {
    GradientElastic::new(GradientConstants::from_engineering(2.6, 0.3, 0.25))
}

/// The unit square in n × n cells, free or with u = 0 and ∂_n u = 0 on every edge.
fn square(et: ElementType, n: usize, clamped: bool) -> Model {
    let mesh =
        meshes::structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 1.0], [n, n], [1.0, 1.0])
            .unwrap();
    let mut bc = BoundaryConditions::default();
    if clamped {
        for g in ["bottom", "right", "top", "left"] {
            bc.fix(g, Component::Ux, 0.0)
                .fix(g, Component::Uy, 0.0)
                .clamp_gradient(g);
        }
    }
    Model::new(mesh, et, Formulation::Gradient, &bc).unwrap()
}

/// Eigenvalues below 1e-10 of the largest count as zero: the tangent entries are O(1) and
/// its eigenvalues span ~1e-6…1e2 on these meshes, so a genuine zero (round-off ~1e-14)
/// is many decades below the smallest true one.
const ZERO: f64 = 1e-10;

/// Unconstrained, a single element and 2×2, 3×3 patches of every stable element (bubble
/// ψ, eliminated or global multiplier) have exactly the three rigid modes (two
/// translations, the rotation with ψ = ∇u): no spurious zero-energy kinematic mode and no
/// spurious multiplier mode. Clamped on all edges, none is left.
#[test]
fn stable_elements_have_only_the_rigid_modes() {
    let mat = material();
    for name in [
        "Q9F5L1", "Q9F5L1g", "Q8F5L1", "Q8F5L1g", "T6F4L1", "T6F4L1g",
    ] {
        let et = ElementType::parse(name).unwrap();
        for n in [1, 2, 3] {
            let k = dense_tangent(&square(et, n, false), &mat).unwrap();
            assert_eq!(zero_modes(&k, ZERO), 3, "{name} free {n}×{n}");
        }
        for n in [2, 4] {
            let k = dense_tangent(&square(et, n, true), &mat).unwrap();
            assert_eq!(zero_modes(&k, ZERO), 0, "{name} clamped {n}×{n}");
        }
    }
}

/// Without the bubble (ψ bilinear/linear only, Matsushima's Q8F4L1 pairing on these cells),
/// the clamped square has spurious multiplier modes: constant ρ_i1 alternating from
/// element row to element row (and ρ_i2 from column to column) is orthogonal to ∇u and to
/// every ψ that vanishes on the edges — 4 modes for Q9F4L1, more for T6F3L1. This is why
/// the stable elements carry the bubble.
#[test]
fn the_pairing_without_bubble_has_spurious_multiplier_modes() {
    let mat = material();
    for (name, expected) in [("Q9F4L1", Some(4)), ("T6F3L1", None)] {
        let et = ElementType::parse(name).unwrap();
        for n in [2, 4] {
            let k = dense_tangent(&square(et, n, true), &mat).unwrap();
            let z = zero_modes(&k, ZERO);
            match expected {
                Some(e) => assert_eq!(z, e, "{name} {n}×{n}"),
                None => assert!(z >= 4, "{name} {n}×{n}: {z} zero modes"),
            }
            // Unconstrained patches are fine: the defect needs the clamped edges.
            assert_eq!(
                zero_modes(&dense_tangent(&square(et, n, false), &mat).unwrap(), ZERO),
                3
            );
        }
    }
}

/// The discrete inf–sup constant of the multiplier (X = H1 × L2 on (u, ψ), L2 on ρ) stays
/// bounded under refinement for the stable pairings — it is the same on 2×2 … 8×8
/// meshes, to 1e-6 (the bubble gives each element multiplier a ψ DOF of its own, so the
/// Fortin operator is local) — while it is zero for the pairing without bubble.
#[test]
fn inf_sup_constant_is_bounded_under_refinement() {
    let mat = material();
    for name in ["Q9F5L1g", "Q8F5L1g", "T6F4L1g"] {
        let et = ElementType::parse(name).unwrap();
        let betas: Vec<f64> = [2, 4, 8]
            .iter()
            .map(|&n| inf_sup(&square(et, n, true), &mat).unwrap().0)
            .collect();
        assert!(betas[0] > 0.5, "{name}: β = {betas:?}");
        for b in &betas {
            assert!((b / betas[0] - 1.0).abs() < 1e-6, "{name}: β = {betas:?}");
        }
    }
    for name in ["Q9F4L1", "T6F3L1"] {
        let et = ElementType::parse(name).unwrap();
        for n in [2, 4, 8] {
            let (b, _) = inf_sup(&square(et, n, true), &mat).unwrap();
            assert!(b < 1e-6, "{name} {n}: β = {b}");
        }
    }
}
