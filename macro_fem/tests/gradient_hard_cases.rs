//! Hard cases of the second-gradient solver: near incompressibility, internal lengths from
//! 1e-4 to 10 times the specimen, lengths below what double precision resolves, bad input,
//! and determinism on 1 and 2 threads. Each one converges or is refused with a clear error.

use macro_fem::bc::{BoundaryConditions, Component, Load};
use macro_fem::element::ElementType;
use macro_fem::gradient::analytic::{Manufactured, PlateGradient};
use macro_fem::gradient::{
    GradientErrors, GradientLayer, LayerMode, body_load, error_norms, layer_mesh,
};
use macro_fem::material::{
    Formulation, GradientConstants, GradientElastic, LinearMicropolar, MicropolarConstants,
};
use macro_fem::{FemError, Model, Solver, SolverOptions};

fn q9() -> ElementType {
    ElementType::parse("Q9F5L1").unwrap()
}

fn clamped_square(et: ElementType, n: usize, k: GradientConstants) -> (Model, BoundaryConditions) {
    let ex = Manufactured { k };
    let mut bc = BoundaryConditions::default();
    for g in ["bottom", "right", "top", "left"] {
        bc.fix(g, Component::Ux, 0.0)
            .fix(g, Component::Uy, 0.0)
            .clamp_gradient(g);
    }
    bc.loads.push(body_load(move |p| ex.body_force(p)));
    let mesh =
        meshes::structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 1.0], [n, n], [1.0, 1.0])
            .unwrap();
    (
        Model::new(mesh, et, Formulation::Gradient, &bc).unwrap(),
        bc,
    )
}

fn solve_errors(et: ElementType, n: usize, k: GradientConstants) -> GradientErrors {
    let (m, _) = clamped_square(et, n, k);
    let mat = GradientElastic::new(k);
    let mut s = Solver::new(&m, &mat, SolverOptions::default()).unwrap();
    s.solve_to(1.0, 1, |_, _| {}).unwrap();
    error_norms(&s, &Manufactured { k })
}

/// ν = 0.499 (λ/μ ≈ 500): the quadratic u with full integration locks volumetrically on
/// coarse meshes (on Q9F5L1 the ∇u error even grows from n = 8 to 16), but the
/// manufactured solution converges: from n = 16 on every error falls under refinement and
/// the rates approach the optimal ones (observed 32 → 64: u 1.61, ∇ψ 1.07, ∇u 0.60). A B̄
/// projection of the dilatation of H does not help here (it was tried: every error grows
/// by 10–50 %), because ψ carries the same volumetric constraint through λ l² |∇ tr ε|².
#[test]
fn nearly_incompressible_material_converges() {
    let k = GradientConstants::from_engineering(2.6, 0.499, 0.1);
    for (name, ns) in [("Q9F5L1", [16, 32, 64]), ("T6F4L1", [8, 16, 32])] {
        let et = ElementType::parse(name).unwrap();
        let e: Vec<GradientErrors> = ns.iter().map(|&n| solve_errors(et, n, k)).collect();
        for w in e.windows(2) {
            assert!(
                w[1].u_l2 < w[0].u_l2 && w[1].u_h1 < w[0].u_h1,
                "{name}: {e:?}"
            );
            assert!(
                w[1].psi_l2 < w[0].psi_l2 && w[1].psi_h1 < w[0].psi_h1,
                "{name}: {e:?}"
            );
        }
        let rate = |a: f64, b: f64| (a / b).log2();
        assert!(rate(e[1].u_l2, e[2].u_l2) > 1.0, "{name}: {e:?}");
        assert!(rate(e[1].psi_h1, e[2].psi_h1) > 0.8, "{name}: {e:?}");
    }
}

fn layer(
    ends: PlateGradient,
    l: f64,
    ny: usize,
) -> Result<macro_fem::problems::Solution, FemError> {
    let k = GradientConstants::from_engineering(2600.0, 0.3, l);
    GradientLayer {
        mode: LayerMode::Shear,
        ends,
        top_u: 0.01,
        top_double_traction: 0.0,
        k,
    }
    .solve(
        layer_mesh(q9().cell_kind(), 1.0, 0.1, 1, ny, 1.0).unwrap(),
        q9(),
    )
}

/// l from 1e-4 to 10 times the height. At l = 1e-4 h the boundary layers are far thinner
/// than a cell: μ_app (1 + 2l/h) and u(y) still come out within 0.2 % and 0.5 %, only the
/// strain profile inside the unresolved layer is not resolved (not asserted). At l = 10 h with
/// free plates the system is badly conditioned (ψ stiffness 1e5 × the shear stiffness per
/// cell): the solve converges to its round-off floor and gives the homogeneous shear.
#[test]
fn extreme_internal_lengths_converge() {
    for ends in [PlateGradient::Clamped, PlateGradient::BottomClamped] {
        let s = layer(ends, 1e-4, 32).unwrap();
        let (r, e) = (
            s.scalar("ratio").unwrap(),
            s.scalar("ratio_reference").unwrap(),
        );
        assert!((r / e - 1.0).abs() < 2e-3, "{ends:?}: {r} vs {e}");
        assert!(s.scalar("u_error").unwrap() < 5e-3);
    }
    for l in [10.0, 1e-4] {
        let s = layer(PlateGradient::Free, l, 32).unwrap();
        assert!((s.scalar("ratio").unwrap() - 1.0).abs() < 1e-6, "l = {l}");
        assert!(s.scalar("u_error").unwrap() < 1e-9, "l = {l}");
    }
}

/// An internal length so small that the relaxed gradient has no stiffness in double
/// precision (l = 1e-9 h, ψ's energy 1e-18 of the elastic one) is refused before solving,
/// naming the DOF and the rule; so is l = 0 (use a classical element there).
#[test]
fn unresolvable_internal_length_is_refused() {
    for l in [1e-9, 0.0] {
        let e = layer(PlateGradient::Clamped, l, 8).unwrap_err();
        let FemError::Input(msg) = e else {
            panic!("expected an input error, got {e:?}")
        };
        assert!(
            msg.contains("no stiffness") && msg.contains("relaxed gradient l > 0"),
            "{msg}"
        );
        assert!(msg.contains("dux_d") || msg.contains("duy_d"), "{msg}");
    }
}

/// Bad input: every case is an input error naming what is wrong.
#[test]
fn bad_input_is_refused_with_a_message() {
    let k = GradientConstants::from_engineering(2.6, 0.3, 0.1);
    let mesh = || {
        meshes::structured::rectangle(q9().cell_kind(), [0.0; 2], [1.0, 1.0], [2, 2], [1.0, 1.0])
            .unwrap()
    };
    let err = |r: Result<Model, FemError>| match r {
        Err(FemError::Input(m)) => m,
        other => panic!("expected an input error, got {other:?}"),
    };
    // A gradient element with a micropolar material, a micropolar element with a gradient one.
    let m = err(Model::new(
        mesh(),
        q9(),
        Formulation::Micropolar,
        &BoundaryConditions::default(),
    ));
    assert!(m.contains("second-gradient element"), "{m}");
    let q94 = ElementType::parse("Q9/Q4").unwrap();
    let m = err(Model::new(
        mesh(),
        q94,
        Formulation::Gradient,
        &BoundaryConditions::default(),
    ));
    assert!(m.contains("Q9F5L1"), "{m}");
    // Gradient conditions on a micropolar model, a double traction too.
    let mut bc = BoundaryConditions::default();
    bc.clamp_gradient("left");
    let m = err(Model::new(mesh(), q94, Formulation::Micropolar, &bc));
    assert!(m.contains("normal-gradient") && m.contains("left"), "{m}");
    let mut bc = BoundaryConditions::default();
    bc.fix("left", Component::DuxDy, 0.0);
    let m = err(Model::new(mesh(), q94, Formulation::Micropolar, &bc));
    assert!(m.contains("dux_dy"), "{m}");
    let mut bc = BoundaryConditions::default();
    bc.loads.push(Load::DoubleTraction {
        group: "top".into(),
        r: [1.0, 0.0],
    });
    let m = err(Model::new(mesh(), q94, Formulation::Micropolar, &bc));
    assert!(m.contains("double traction"), "{m}");
    // A normal gradient on an edge that is not axis-parallel.
    let hole =
        meshes::structured::quarter_plate_with_hole(q9().cell_kind(), 0.2, 2.0, 4, 4, 2.0).unwrap();
    let mut bc = BoundaryConditions::default();
    bc.clamp_gradient("hole");
    let m = err(Model::new(hole, q9(), Formulation::Gradient, &bc));
    assert!(m.contains("axis") && m.contains("hole"), "{m}");
    // An inverted cell.
    let mut inv = mesh();
    let c = inv.cells.iter().position(|c| c.kind.dim() == 2).unwrap();
    inv.cells[c].nodes.swap(1, 3);
    let m = err(Model::new(
        inv,
        q9(),
        Formulation::Gradient,
        &BoundaryConditions::default(),
    ));
    assert!(m.contains("inverted or degenerate"), "{m}");
    // A micropolar material on a gradient model is refused by the solver.
    let (model, _) = clamped_square(q9(), 2, k);
    let mp = LinearMicropolar::new(MicropolarConstants::from_engineering(2.6, 0.3, 0.5, 0.1));
    assert!(matches!(
        Solver::new(&model, &mp, SolverOptions::default()),
        Err(FemError::Input(_))
    ));
}

/// The same scene on 1 and 2 threads gives bitwise the same solution (fixed element blocks,
/// serial scatter, sequential factorization), for the eliminated and the saddle-point
/// variants.
#[test]
fn results_are_bitwise_independent_of_the_thread_count() {
    let k = GradientConstants::from_engineering(2.6, 0.3, 0.1);
    for name in ["Q9F5L1", "Q9F5L1g"] {
        let et = ElementType::parse(name).unwrap();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let (m, _) = clamped_square(et, 24, k);
                    let mat = GradientElastic::new(k);
                    let mut s = Solver::new(&m, &mat, SolverOptions::default()).unwrap();
                    s.solve_to(1.0, 1, |_, _| {}).unwrap();
                    (s.u.clone(), s.energy)
                })
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.1.to_bits(), b.1.to_bits());
        assert!(
            a.0.iter()
                .zip(&b.0)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{name}"
        );
    }
}
