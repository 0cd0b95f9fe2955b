//! Verification of the mixed second-gradient elements against the closed forms of
//! reference-solutions.md §4: the sheared layer and the uniaxial-strain bar with their
//! boundary layers (§4.2), a prescribed double traction, the manufactured field (§4.4,
//! convergence rates of u, ψ and ρ), the element-wise elimination against the saddle point,
//! the classical limit l → 0, pure bending with clamped ends and with corner forces (§4.3).
#![allow(clippy::needless_range_loop)]

use macro_fem::bc::{BoundaryConditions, Component};
use macro_fem::element::ElementType;
use macro_fem::gradient::analytic::{Manufactured, PlateGradient};
use macro_fem::gradient::{
    BendingStrip, BendingSupport, GradientErrors, GradientLayer, LayerMode, body_load,
    element_multipliers, error_norms, layer_mesh,
};
use macro_fem::material::{Formulation, GradientConstants, GradientElastic, LinearElastic};
use macro_fem::{Model, Solver, SolverOptions};
use meshes::Mesh;

fn q9() -> ElementType {
    ElementType::parse("Q9F5L1").unwrap()
}

/// Plates at y = 0, h = 1 with `ny` cells refined towards the plates by `grading`.
fn layer(
    mode: LayerMode,
    ends: PlateGradient,
    h_over_l: f64,
    ny: usize,
    grading: f64,
    r: f64,
) -> macro_fem::problems::Solution {
    let k = GradientConstants::from_engineering(2600.0, 0.3, 1.0 / h_over_l);
    let p = GradientLayer {
        mode,
        ends,
        top_u: 0.01,
        top_double_traction: r,
        k,
    };
    let mesh = layer_mesh(q9().cell_kind(), 1.0, 0.1, 1, ny, grading).unwrap();
    p.solve(mesh, q9()).unwrap()
}

/// The sheared layer u′ = γ, γ − l²γ″ = τ/μ (reference §4.2): both plates clamped
/// (μ_app/μ = 1/[1 − (2l/h) tanh(h/2l)], 4.19453 at h/l = 2, 1.24997 at h/l = 10), bottom
/// clamped and top free of double traction (1/[1 − (l/h) tanh(h/l)]), both free (no size
/// effect). μ_app from the plate reaction (the total stress T − ρ) within 0.2 %; the
/// profiles u(y) (relative to U) and u′(y) = ψ_xy (relative to max u′) within 0.5 % at
/// every node. 32 cells across, graded ×4 towards the plates where the layer is thin
/// (h/l = 10): the errors are O(h²), 1e-4…4e-4 here.
#[test]
fn shear_layer_matches_the_closed_forms() {
    for (ends, hl, reference) in [
        (PlateGradient::Clamped, 2.0, 4.19453),
        (PlateGradient::Clamped, 10.0, 1.24997),
        (PlateGradient::BottomClamped, 2.0, 1.93055),
        (PlateGradient::BottomClamped, 10.0, 1.11111),
        (PlateGradient::Free, 2.0, 1.0),
        (PlateGradient::Free, 10.0, 1.0),
    ] {
        let grading = if hl > 5.0 { 4.0 } else { 1.0 };
        let s = layer(LayerMode::Shear, ends, hl, 32, grading, 0.0);
        let (ratio, exact) = (
            s.scalar("ratio").unwrap(),
            s.scalar("ratio_reference").unwrap(),
        );
        // The closed form itself against the table of reference §4.2 (5 digits).
        assert!(
            (exact / reference - 1.0).abs() < 1e-5,
            "{ends:?} {hl}: {exact}"
        );
        assert!(
            (ratio / exact - 1.0).abs() < 2e-3,
            "{ends:?} h/l = {hl}: μ_app/μ = {ratio} vs {exact}"
        );
        for key in ["u_error", "gamma_error"] {
            let e = s.scalar(key).unwrap();
            assert!(e < 5e-3, "{ends:?} h/l = {hl}: {key} = {e:e}");
        }
        if ends == PlateGradient::Free {
            // Homogeneous shear is in the discrete space: exact to round-off.
            assert!((ratio - 1.0).abs() < 1e-8, "{ratio}");
        }
    }
}

/// The uniaxial-strain bar u_y(y) is the same problem with μ → λ + 2μ (reference §4.2):
/// E_app/(λ+2μ) = 1/[1 − (2l/h) tanh(h/2l)] with both ends clamped in strain.
#[test]
fn uniaxial_strain_bar_matches_the_closed_form() {
    for ends in [PlateGradient::Clamped, PlateGradient::BottomClamped] {
        let s = layer(LayerMode::Uniaxial, ends, 4.0, 32, 1.0, 0.0);
        let (ratio, exact) = (
            s.scalar("ratio").unwrap(),
            s.scalar("ratio_reference").unwrap(),
        );
        assert!(
            (ratio / exact - 1.0).abs() < 2e-3,
            "{ends:?}: {ratio} vs {exact}"
        );
        assert!(s.scalar("u_error").unwrap() < 5e-3);
        assert!(s.scalar("gamma_error").unwrap() < 5e-3);
    }
}

/// A prescribed double traction R̄ on the top plate (natural condition R = n·Q·n = l²μu″,
/// applied as m̄ = R̄ ⊗ n on ψ) against the closed form with l²μ u″(h) = R̄: the stress and
/// the profiles follow, and R̄ = 0 gives back reference §4.2 (b). The size of R̄ is chosen
/// to change τ by tens of percent, so a wrong sign or normal would fail by far.
#[test]
fn double_traction_on_the_top_plate_matches_the_closed_form() {
    let k = GradientConstants::from_engineering(2600.0, 0.3, 0.5);
    for r in [-0.5, 0.5] {
        let rbar = r * k.mu * 0.01 * 0.5; // ~ l m U/h
        let s = layer(
            LayerMode::Shear,
            PlateGradient::BottomClamped,
            2.0,
            32,
            1.0,
            rbar,
        );
        let p = GradientLayer {
            mode: LayerMode::Shear,
            ends: PlateGradient::BottomClamped,
            top_u: 0.01,
            top_double_traction: rbar,
            k,
        };
        let exact = p.exact(1.0);
        let tau0 = GradientLayer {
            top_double_traction: 0.0,
            ..p
        }
        .exact(1.0)
        .stress();
        assert!((exact.stress() / tau0 - 1.0).abs() > 0.1, "R̄ must matter");
        let tau = s.scalar("tau").unwrap();
        assert!(
            (tau / exact.stress() - 1.0).abs() < 2e-3,
            "{tau} vs {}",
            exact.stress()
        );
        assert!(s.scalar("u_error").unwrap() < 5e-3);
        assert!(s.scalar("gamma_error").unwrap() < 5e-3);
    }
}

/// l ≫ specimen (l = 10 h): the layer stiffens as the closed form says, μ_app/μ ≈ 1201
/// clamped, 301 bottom-clamped (≈ 12 l²/h² and 3 l²/h²), within 0.2 %.
#[test]
fn large_internal_length_stiffens_as_the_closed_form_says() {
    for ends in [PlateGradient::Clamped, PlateGradient::BottomClamped] {
        let s = layer(LayerMode::Shear, ends, 0.1, 16, 1.0, 0.0);
        let (ratio, exact) = (
            s.scalar("ratio").unwrap(),
            s.scalar("ratio_reference").unwrap(),
        );
        assert!(exact > 300.0);
        assert!(
            (ratio / exact - 1.0).abs() < 2e-3,
            "{ends:?}: {ratio} vs {exact}"
        );
    }
}

/// The unit square with u = ∂_n u = 0 on every edge (and hence ψ = 0 there) and the body
/// force of reference §4.4.
fn manufactured(et: ElementType, mesh: Mesh, k: GradientConstants) -> (Model, Vec<f64>) {
    let ex = Manufactured { k };
    let mut bc = BoundaryConditions::default();
    for g in ["bottom", "right", "top", "left"] {
        bc.fix(g, Component::Ux, 0.0)
            .fix(g, Component::Uy, 0.0)
            .clamp_gradient(g);
    }
    bc.loads.push(body_load(move |p| ex.body_force(p)));
    let model = Model::new(mesh, et, Formulation::Gradient, &bc).unwrap();
    let u = {
        let mat = GradientElastic::new(k);
        let mut s = Solver::new(&model, &mat, SolverOptions::default()).unwrap();
        s.solve_to(1.0, 1, |_, _| {}).unwrap();
        s.u.clone()
    };
    (model, u)
}

fn errors_of(
    model: &Model,
    u: &[f64],
    k: GradientConstants,
) -> (GradientErrors, Vec<[[f64; 2]; 2]>) {
    let mat = GradientElastic::new(k);
    let mut s = Solver::new(model, &mat, SolverOptions::default()).unwrap();
    s.u.copy_from_slice(u);
    s.lambda = 1.0;
    (
        error_norms(&s, &Manufactured { k }),
        element_multipliers(&s),
    )
}

fn square(et: ElementType, n: usize) -> Mesh {
    meshes::structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 1.0], [n, n], [1.0, 1.0]).unwrap()
}

/// Rates of the manufactured solution (λ = 2, μ = 1, l = 0.1, reference §4.4) on five
/// meshes n = 4 … 64 (four refinements). The optimal rates of this pairing are set by ψ
/// (bilinear + bubble): energy norm O(h), so ‖∇u − ∇u_h‖ and ‖∇∇u − ∇ψ_h‖ converge at 1,
/// ‖u − u_h‖ and ‖∇u − ψ_h‖ at 2 (duality), ‖ρ − ρ_h‖ at 1 (constant ρ). Asserted on the
/// last refinement with a margin of 0.1, except ρ: away from the boundary (elements not
/// touching it) its observed rate is 0.91 at h = 1/64, asserted > 0.85; over all elements it
/// is 0.83 there (the boundary row converges more slowly), asserted > 0.75. The errors must
/// fall monotonically.
#[test]
fn manufactured_solution_converges_at_the_optimal_rates() {
    let k = GradientConstants {
        lambda: 2.0,
        mu: 1.0,
        l: 0.1,
    };
    for (name, ns) in [
        ("Q9F5L1", vec![4, 8, 16, 32, 64]),
        ("Q8F5L1", vec![4, 8, 16, 32]),
    ] {
        let et = ElementType::parse(name).unwrap();
        let errs: Vec<GradientErrors> = ns
            .iter()
            .map(|&n| {
                let (m, u) = manufactured(et, square(et, n), k);
                errors_of(&m, &u, k).0
            })
            .collect();
        let field = |e: &GradientErrors| {
            [
                e.u_l2,
                e.u_h1,
                e.psi_l2,
                e.psi_h1,
                e.rho_l2,
                e.rho_l2_interior,
            ]
        };
        let optimal = [2.0, 1.0, 2.0, 1.0, 1.0, 1.0];
        let margin = [0.1, 0.1, 0.1, 0.1, 0.25, 0.15];
        let names = ["u L2", "u H1", "ψ L2", "ψ H1", "ρ L2", "ρ L2 interior"];
        for w in errs.windows(2) {
            for f in 0..6 {
                assert!(
                    field(&w[1])[f] < field(&w[0])[f],
                    "{name} {}: {errs:?}",
                    names[f]
                );
            }
        }
        let (a, b) = (&errs[errs.len() - 2], &errs[errs.len() - 1]);
        for f in 0..6 {
            let rate = (field(a)[f] / field(b)[f]).log2();
            assert!(
                rate > optimal[f] - margin[f],
                "{name} {}: rate {rate:.3} (optimal {})",
                names[f],
                optimal[f]
            );
        }
    }
}

/// The element-wise elimination of ρ and the bubble is the same discretization as the saddle
/// point: u, ψ and ρ agree to round-off, with ~40 % fewer unknowns.
#[test]
fn eliminated_and_saddle_point_multipliers_give_the_same_solution() {
    let k = GradientConstants {
        lambda: 2.0,
        mu: 1.0,
        l: 0.1,
    };
    let (mc, uc) = manufactured(q9(), square(q9(), 8), k);
    let g = ElementType::parse("Q9F5L1g").unwrap();
    let (mg, ug) = manufactured(g, square(g, 8), k);
    assert!(mc.n_free < mg.n_free);
    assert!(!mc.is_saddle_point() && mg.is_saddle_point());
    let (pc, pg) = (mc.nodal_psi(&uc), mg.nodal_psi(&ug));
    let (vc, vg) = (mc.nodal_u(&uc), mg.nodal_u(&ug));
    let umax = vc
        .iter()
        .map(|v| v[0].abs().max(v[1].abs()))
        .fold(0.0, f64::max);
    let pmax = pc.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    for n in 0..vc.len() {
        for i in 0..2 {
            assert!((vc[n][i] - vg[n][i]).abs() < 1e-10 * umax);
        }
        for c in 0..4 {
            assert!((pc[n][c] - pg[n][c]).abs() < 1e-10 * pmax);
        }
    }
    let (ec, rc) = errors_of(&mc, &uc, k);
    let (eg, rg) = errors_of(&mg, &ug, k);
    let rmax = rg
        .iter()
        .flatten()
        .flatten()
        .fold(0.0f64, |a, v| a.max(v.abs()));
    for (a, b) in rc.iter().zip(&rg) {
        for i in 0..2 {
            for j in 0..2 {
                assert!((a[i][j] - b[i][j]).abs() < 1e-8 * rmax, "{a:?} vs {b:?}");
            }
        }
    }
    assert!((ec.rho_l2 / eg.rho_l2 - 1.0).abs() < 1e-8);
}

/// Distorted meshes: the unit square mapped smoothly (interior nodes moved by up to 0.03,
/// mid-nodes on the curved images, so cells are curved isoparametric quadrilaterals) keeps
/// the optimal rates on 8 → 16 → 32.
#[test]
fn distorted_meshes_keep_the_rates() {
    use std::f64::consts::PI;
    let k = GradientConstants::from_engineering(2.6, 0.3, 0.1);
    let distorted = |n: usize| {
        let mut m = square(q9(), n);
        for p in &mut m.nodes {
            let (x, y) = (p[0], p[1]);
            p[0] += 0.03 * (2.0 * PI * x).sin() * (PI * y).sin();
            p[1] += 0.03 * (PI * x).sin() * (2.0 * PI * y).sin();
        }
        m
    };
    let errs: Vec<GradientErrors> = [8, 16, 32]
        .iter()
        .map(|&n| {
            let (m, u) = manufactured(q9(), distorted(n), k);
            errors_of(&m, &u, k).0
        })
        .collect();
    let rate = |f: fn(&GradientErrors) -> f64| (f(&errs[1]) / f(&errs[2])).log2();
    assert!(rate(|e| e.u_l2) > 1.85, "{errs:?}");
    assert!(rate(|e| e.u_h1) > 0.9, "{errs:?}");
    assert!(rate(|e| e.psi_l2) > 1.85, "{errs:?}");
    assert!(rate(|e| e.psi_h1) > 0.9, "{errs:?}");
    assert!(rate(|e| e.rho_l2) > 0.75, "{errs:?}");
}

/// l → 0 recovers classical elasticity on the same mesh: a square fixed on two edges,
/// loaded by a body force, no gradient condition (∂_n u free). The nodal difference to the
/// classical Q9 solution falls with l (like l for l > h, like l² for l < h: the relaxed
/// gradient's energy vanishes and the bubbles let ψ follow ∇u exactly): below 1e-6 of the
/// displacement at l = 1e-4.
#[test]
fn vanishing_internal_length_recovers_classical_elasticity() {
    let f = |p: [f64; 2]| [(std::f64::consts::PI * p[0]).sin() * p[1], p[0] * p[0]];
    let mut bc = BoundaryConditions::default();
    for g in ["bottom", "left"] {
        bc.fix(g, Component::Ux, 0.0).fix(g, Component::Uy, 0.0);
    }
    bc.loads.push(body_load(f));
    let q9c = ElementType::parse("Q9").unwrap();
    let mc = Model::new(square(q9c, 16), q9c, Formulation::Classical, &bc).unwrap();
    let matc = LinearElastic::new(2.6, 0.3);
    let mut sc = Solver::new(&mc, &matc, SolverOptions::default()).unwrap();
    sc.solve_to(1.0, 1, |_, _| {}).unwrap();
    let uc = mc.nodal_u(&sc.u);
    let umax = uc
        .iter()
        .map(|v| v[0].abs().max(v[1].abs()))
        .fold(0.0, f64::max);
    let mut last = f64::INFINITY;
    for l in [0.1, 0.01, 1e-3, 1e-4] {
        let mat = GradientElastic::new(GradientConstants::from_engineering(2.6, 0.3, l));
        let m = Model::new(square(q9(), 16), q9(), Formulation::Gradient, &bc).unwrap();
        let mut s = Solver::new(&m, &mat, SolverOptions::default()).unwrap();
        s.solve_to(1.0, 1, |_, _| {}).unwrap();
        let d = m
            .nodal_u(&s.u)
            .iter()
            .zip(&uc)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0, f64::max)
            / umax;
        assert!(d < 0.5 * last, "l = {l}: {d:e} (previous {last:e})");
        last = d;
    }
    assert!(last < 1e-6, "{last:e}");
}

fn strip(et: ElementType, n: usize) -> Mesh {
    meshes::structured::rectangle(
        et.cell_kind(),
        [0.0, -0.5],
        [2.0, 1.0],
        [2 * n, n],
        [1.0, 1.0],
    )
    .unwrap()
}

/// Pure bending of a strip with clamped ends (u and ∂_x u of the exact field on x = 0, L):
/// D/D₀ = 1 + 12 (l/h)² (reference §4.3) from the stored energy. The field (quadratic u,
/// linear ψ, constant Q) lies in the discrete space once the free faces' tangential double
/// stress is carried by the edge bubbles, so the ratio is exact to round-off — far inside
/// the 1 % asked — on the coarsest mesh; the corner forces are reactions here.
#[test]
fn bending_with_clamped_ends_gives_the_gradient_stiffness() {
    for name in ["Q9F5L1", "Q8F5L1", "T6F4L1", "Q9F5L1g"] {
        let et = ElementType::parse(name).unwrap();
        for lh in [0.05, 0.3, 1.0] {
            let p = BendingStrip {
                kappa: 1e-3,
                k: GradientConstants::from_engineering(2600.0, 0.3, lh),
                support: BendingSupport::ClampedEnds,
            };
            let s = p.solve(strip(et, 2), et).unwrap();
            let (r, e) = (
                s.scalar("stiffness_ratio").unwrap(),
                s.scalar("stiffness_ratio_reference").unwrap(),
            );
            assert!((r / e - 1.0).abs() < 1e-9, "{name} l/h = {lh}: {r} vs {e}");
            assert!(s.scalar("u_error").unwrap() < 1e-9);
            // The end moment of the reactions (u and the double forces on the prescribed ψ)
            // is D κ. Its gradient part l²E′κh = E h comes from the corner jump E = l²E′κ of
            // Q·n·s: the top face's half (the tangential double stress q = ½l²E′κ carried by
            // the edge bubbles) arrives as a force on u at the corner, the end's half as the
            // double-force reaction of its prescribed tangential gradient. So
            // R_x(top-right) = E′κ a h/12 (the consistent share of the linear traction on the
            // corner's 3-node edge of length a) + ½ l²E′κ.
            let ep = 2.0 * p.k.mu / (1.0 - p.nu());
            let d0 = ep / 12.0;
            let m = s.scalar("end_moment").unwrap();
            assert!(
                (m / (d0 * e * p.kappa) - 1.0).abs() < 1e-9,
                "{name}: M = {m}"
            );
            let a = 0.5; // 2 cells across h = 1
            let expected = ep * p.kappa * a / 12.0 + 0.5 * lh * lh * ep * p.kappa;
            let rc = s.scalar("corner_reaction").unwrap();
            assert!(
                (rc / expected - 1.0).abs() < 1e-9,
                "{name}: {rc} vs {expected}"
            );
        }
    }
}

/// Corner forces: the strip clamped at x = 0 and loaded at x = L by the exact traction
/// P = (E′κy, 0) with R = 0. The bending field is the solution only with the corner forces
/// E_x = ±l²E′κ at the two loaded corners (reference §4.3), applied as nodal forces on u:
/// with them the nodal error is round-off on every mesh; without them it is 40 % and does
/// not decrease under refinement (the discrete problem converges to another field). Scaling
/// the corner forces by 0.9 or 1.1 leaves an error of ~4 %: the error is linear in the
/// mismatch, so the forces are carried exactly, not approximately.
#[test]
fn corner_forces_are_carried_as_nodal_forces() {
    for name in ["Q9F5L1", "T6F4L1"] {
        let et = ElementType::parse(name).unwrap();
        let k = GradientConstants::from_engineering(2600.0, 0.3, 0.3);
        let mut without = Vec::new();
        for n in [2, 4, 8] {
            let with = BendingStrip {
                kappa: 1e-3,
                k,
                support: BendingSupport::LoadedEnd {
                    corner_forces: true,
                },
            }
            .solve(strip(et, n), et)
            .unwrap();
            assert!(with.scalar("u_error").unwrap() < 1e-8, "{name} {n}");
            let no = BendingStrip {
                kappa: 1e-3,
                k,
                support: BendingSupport::LoadedEnd {
                    corner_forces: false,
                },
            }
            .solve(strip(et, n), et)
            .unwrap();
            without.push(no.scalar("u_error").unwrap());
        }
        for e in &without {
            assert!(*e > 0.3, "{name}: {without:?}");
        }
        assert!(
            (without[2] / without[0] - 1.0).abs() < 0.1,
            "{name}: {without:?}"
        );
    }
    // Mismatched corner forces: the error is proportional to the mismatch.
    let et = q9();
    let k = GradientConstants::from_engineering(2600.0, 0.3, 0.3);
    let p = BendingStrip {
        kappa: 1e-3,
        k,
        support: BendingSupport::LoadedEnd {
            corner_forces: false,
        },
    };
    let e = macro_fem::gradient::analytic::Bending::corner_force(&k, p.nu(), p.kappa);
    let err = |fac: f64| {
        let mut bc = p.bc();
        for (g, s) in [("top_right", 1.0), ("bottom_right", -1.0)] {
            bc.loads.push(macro_fem::bc::Load::Point {
                group: g.into(),
                f: [s * fac * e, 0.0, 0.0],
            });
        }
        let f = p.field();
        macro_fem::problems::solve_linear(
            strip(et, 4),
            et,
            &GradientElastic::new(k),
            &bc,
            |s, m| {
                let (mut d, mut umax) = (0.0f64, 0.0f64);
                for (n, x) in m.nodes.iter().enumerate() {
                    if let Some(dd) = m.dofs.u[n] {
                        for i in 0..2 {
                            d = d.max((s.u[dd[i]] - f.u(*x)[i]).abs());
                            umax = umax.max(f.u(*x)[i].abs());
                        }
                    }
                }
                vec![("e".into(), d / umax)]
            },
        )
        .unwrap()
        .scalar("e")
        .unwrap()
    };
    let (e0, e9, e11) = (err(0.0), err(0.9), err(1.1));
    assert!(
        (e9 / e0 - 0.1).abs() < 1e-6 && (e11 / e0 - 0.1).abs() < 1e-6,
        "{e0} {e9} {e11}"
    );
}
