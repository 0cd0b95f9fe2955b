//! Linear verification against closed forms (reference-solutions.md): patch tests, the
//! manufactured Cosserat solution (convergence rates), the sheared layer, the MOOSE glide
//! solution, pure bending, the plate with a hole (SCF and hoop stress along the edge), and the
//! singular-system refusal.
#![allow(clippy::needless_range_loop)]

use macro_fem::analytic;
use macro_fem::bc::{BoundaryConditions, Component, Load};
use macro_fem::element::ElementType;
use macro_fem::material::{LinearElastic, LinearMicropolar, Material, MicropolarConstants};
use macro_fem::post;
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem, LayerProblem, solve_linear};
use macro_fem::{FemError, FillOrdering, Model, Solver, SolverOptions};
use meshes::structured::{self, Block, Side};
use meshes::{CellKind, Mesh};
use std::sync::Arc;

fn kind_of(e: &str) -> CellKind {
    ElementType::parse(e).unwrap().cell_kind()
}

/// A unit square with interior nodes moved by a deterministic pseudo-random field
/// (amplitude `amp` × node spacing). With `curved`, mid-nodes move independently (curved
/// isoparametric edges); otherwise they are reset to the midpoints of the moved corners
/// (straight-sided cells; Q9 face node at the bilinear centre).
fn distorted_square(kind: CellKind, n: usize, amp: f64, curved: bool) -> Mesh {
    let mut m = structured::rectangle(kind, [0.0; 2], [1.0, 1.0], [n, n], [1.0, 1.0]).unwrap();
    let quadratic = matches!(kind, CellKind::Tri6 | CellKind::Quad8 | CellKind::Quad9);
    let h = if quadratic { 0.5 } else { 1.0 } / n as f64;
    for p in &mut m.nodes {
        let on_boundary = p[0] < 1e-12 || p[1] < 1e-12 || p[0] > 1.0 - 1e-12 || p[1] > 1.0 - 1e-12;
        if !on_boundary {
            let (x, y) = (p[0], p[1]);
            p[0] += amp * h * (17.3 * x + 31.1 * y).sin();
            p[1] += amp * h * (23.7 * x - 13.9 * y).cos();
        }
    }
    if quadratic && !curved {
        let cells: Vec<Vec<usize>> = m.domain_cells().map(|c| c.nodes.clone()).collect();
        let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        for c in cells {
            let nc = if kind == CellKind::Tri6 { 3 } else { 4 };
            for k in 0..nc {
                let (a, b) = (m.nodes[c[k]], m.nodes[c[(k + 1) % nc]]);
                m.nodes[c[nc + k]] = mid(a, b);
            }
            if kind == CellKind::Quad9 {
                let ctr = mid(
                    mid(m.nodes[c[0]], m.nodes[c[1]]),
                    mid(m.nodes[c[2]], m.nodes[c[3]]),
                );
                m.nodes[c[8]] = ctr;
            }
        }
    }
    m
}

fn all_boundary(bc: &mut BoundaryConditions, comps: &[(Component, macro_fem::bc::Field)]) {
    for g in ["bottom", "right", "top", "left"] {
        for (c, f) in comps {
            bc.prescribe(g, *c, f.clone());
        }
    }
}

fn max_nodal_error(model: &Model, u: &[f64], exact: &dyn Fn([f64; 2]) -> [f64; 3]) -> f64 {
    let mut e: f64 = 0.0;
    for (n, p) in model.nodes.iter().enumerate() {
        let ex = exact(*p);
        if let Some(d) = model.dofs.u[n] {
            e = e.max((u[d[0]] - ex[0]).abs()).max((u[d[1]] - ex[1]).abs());
        }
        if let Some(d) = model.dofs.phi[n] {
            e = e.max((u[d] - ex[2]).abs());
        }
    }
    e
}

const MICROPOLAR: [&str; 8] = [
    "T3/T3", "T6/T3", "T6/T6", "Q4/Q4", "Q8/Q4", "Q8/Q8", "Q9/Q4", "Q9/Q9",
];

/// The B̄ (mixed dilatation) variants of the micropolar elements.
const MICROPOLAR_BBAR: [&str; 7] = [
    "T6b/T3", "T6b/T6", "Q4b/Q4", "Q8b/Q4", "Q8b/Q8", "Q9b/Q4", "Q9b/Q9",
];

/// Every classical element, plain and B̄.
const CLASSICAL: [&str; 9] = ["T3", "T6", "Q4", "Q8", "Q9", "T6b", "Q4b", "Q8b", "Q9b"];

/// Zero-load patch (§1): u = (x + y/2, x + y), φ = ω = 1/4; and the loaded patch with linear
/// φ ≠ ω: φ = 1/4 + (x − y), f = 2μ_c (1, 1), c = 4μ_c (x − y). Both are in every element
/// space, so the discrete solution equals them to round-off on distorted meshes — for every
/// element type, plain and B̄ (the projected dilatation of a linear field is exact).
#[test]
fn patch_tests_constant_strain_and_curvature_on_distorted_meshes() {
    let k = MicropolarConstants::from_engineering(2.6, 0.3, 0.6, 0.05);
    let mat = LinearMicropolar::new(k);
    for e in MICROPOLAR.iter().chain(&MICROPOLAR_BBAR) {
        let e = *e;
        // The zero-load patch (constant stress) is exact on curved isoparametric cells for
        // equal-order elements (∂N/∂x · det J is polynomial, so the rule integrates it
        // exactly). A lower-order φ is linear in the reference coordinates, and the loaded
        // patch's φψ and load terms are rational on curved cells, so those run on
        // straight-sided distorted cells.
        let et = ElementType::parse(e).unwrap();
        for loaded in [false, true] {
            let curved = et.phi == Some(et.u) && !loaded;
            let mesh = distorted_square(kind_of(e), 4, 0.15, curved);
            let exact = move |p: [f64; 2]| {
                let phi = 0.25 + if loaded { p[0] - p[1] } else { 0.0 };
                [p[0] + 0.5 * p[1], p[0] + p[1], phi]
            };
            let mut bc = BoundaryConditions::default();
            all_boundary(
                &mut bc,
                &[
                    (Component::Ux, Arc::new(move |p| exact(p)[0])),
                    (Component::Uy, Arc::new(move |p| exact(p)[1])),
                    (Component::Phi, Arc::new(move |p| exact(p)[2])),
                ],
            );
            if loaded {
                let mc = k.mu_c;
                bc.loads.push(Load::Body(Arc::new(move |p| {
                    [2.0 * mc, 2.0 * mc, 4.0 * mc * (p[0] - p[1])]
                })));
            }
            let model = Model::new(mesh, et, mat.formulation(), &bc).unwrap();
            let mut s = Solver::new(&model, &mat, SolverOptions::default()).unwrap();
            s.solve_to(1.0, 1, |_, _| {}).unwrap();
            let err = max_nodal_error(&model, &s.u, &exact);
            // Round-off: entries O(1), condition of a 4×4 patch ~1e3.
            assert!(err < 1e-11, "{e} loaded={loaded}: max nodal error {err:e}");
            // Constant curvature: M = D κ exactly at every Gauss point.
            let g = s.gauss_output();
            let kap = if loaded { [1.0, -1.0] } else { [0.0, 0.0] };
            for i in 0..g.x.len() {
                for j in 0..2 {
                    assert!((g.couple[2 * i + j] - k.d * kap[j]).abs() < 1e-10);
                }
            }
        }
    }
    // Classical elements: linear u.
    let mat = LinearElastic::new(2.6, 0.3);
    for e in CLASSICAL {
        let mesh = distorted_square(kind_of(e), 4, 0.15, true);
        let exact = |p: [f64; 2]| [0.3 * p[0] - 0.2 * p[1] + 0.1, 0.5 * p[0] + 0.7 * p[1], 0.0];
        let mut bc = BoundaryConditions::default();
        all_boundary(
            &mut bc,
            &[
                (Component::Ux, Arc::new(move |p| exact(p)[0])),
                (Component::Uy, Arc::new(move |p| exact(p)[1])),
            ],
        );
        let sol = solve_linear(
            mesh.clone(),
            ElementType::parse(e).unwrap(),
            &mat,
            &bc,
            |s, m| vec![("err".into(), max_nodal_error(m, &s.u, &exact))],
        )
        .unwrap();
        assert!(
            sol.scalar("err").unwrap() < 1e-12,
            "{e}: {:e}",
            sol.scalar("err").unwrap()
        );
    }
}

/// §4.4 manufactured solution: u = ((1−y)y sin πx, (1−x)x sin πy), φ = sin πx sin πy.
#[allow(clippy::type_complexity)]
fn manufactured(
    lam: f64,
    mu: f64,
    mc: f64,
    g: f64,
) -> (
    impl Fn([f64; 2]) -> [f64; 3] + Send + Sync + Copy,
    impl Fn([f64; 2]) -> [f64; 3] + Copy,
    impl Fn([f64; 2]) -> [[f64; 2]; 3] + Copy,
) {
    use std::f64::consts::PI;
    let load = move |p: [f64; 2]| {
        let (x, y) = (p[0], p[1]);
        let (sx, cx, sy, cy) = (
            (PI * x).sin(),
            (PI * x).cos(),
            (PI * y).sin(),
            (PI * y).cos(),
        );
        let fx = PI * lam * (2.0 * x * cy - PI * y * y * sx + PI * y * sx - cy)
            + mu * (2.0 * PI * x * cy - 2.0 * PI * PI * y * y * sx
                + 2.0 * PI * PI * y * sx
                + 2.0 * sx
                - PI * cy)
            - mc * (2.0 * PI * x * cy + 2.0 * PI * sx * cy - 2.0 * sx - PI * cy);
        let fy = -PI * lam * (PI * x * x * sy - PI * x * sy - 2.0 * y * cx + cx)
            + mu * (-2.0 * PI * PI * x * x * sy
                + 2.0 * PI * PI * x * sy
                + 2.0 * PI * y * cx
                + 2.0 * sy
                - PI * cx)
            + mc * (-2.0 * PI * y * cx + 2.0 * PI * sy * cx + 2.0 * sy + PI * cx);
        let c = 2.0 * PI * PI * g * sx * sy
            + 2.0 * mc * (2.0 * x * sy - 2.0 * y * sx + 2.0 * sx * sy + sx - sy);
        [fx, fy, c]
    };
    let exact = |p: [f64; 2]| {
        let (x, y) = (p[0], p[1]);
        [
            (1.0 - y) * y * (PI * x).sin(),
            (1.0 - x) * x * (PI * y).sin(),
            (PI * x).sin() * (PI * y).sin(),
        ]
    };
    let grad = |p: [f64; 2]| {
        let (x, y) = (p[0], p[1]);
        [
            [
                PI * (1.0 - y) * y * (PI * x).cos(),
                (1.0 - 2.0 * y) * (PI * x).sin(),
            ],
            [
                (1.0 - 2.0 * x) * (PI * y).sin(),
                PI * (1.0 - x) * x * (PI * y).cos(),
            ],
            [
                PI * (PI * x).cos() * (PI * y).sin(),
                PI * (PI * x).sin() * (PI * y).cos(),
            ],
        ]
    };
    (load, exact, grad)
}

#[test]
fn manufactured_load_matches_the_check_value() {
    let (load, _, _) = manufactured(1.0, 1.0, 0.5, 0.04);
    let f = load([0.3, 0.6]);
    let r = [9.54390039, 11.07687528, 1.60412614];
    for i in 0..3 {
        assert!((f[i] - r[i]).abs() < 1e-8, "{i}: {}", f[i]);
    }
}

/// Observed rates on n = 4, 8, 16, 32 (last two pairs averaged) within 0.2 of the optimal:
/// u of order p, φ of order q: u H1 p, φ L2 q+1, φ H1 q, and u L2 min(p, q)+1 (equal-order
/// pairs: p+1; for T6/T3, Q8/Q4, Q9/Q4 the coupling to the linear φ limits u's L2 rate to 2,
/// which is what the pair can give).
#[test]
fn manufactured_solution_converges_at_optimal_rates() {
    let (lam, mu, mc, g) = (1.0, 1.0, 0.5, 0.04);
    let (load, exact, grad) = manufactured(lam, mu, mc, g);
    let k = MicropolarConstants {
        lambda: lam,
        mu,
        mu_c: mc,
        d: g,
    };
    let mat = LinearMicropolar::new(k);
    let mut table = String::new();
    for e in MICROPOLAR.iter().chain(&MICROPOLAR_BBAR) {
        let e = *e;
        let et = ElementType::parse(e).unwrap();
        let pu: f64 = if et.u.is_quadratic() { 2.0 } else { 1.0 };
        let pp = if et.phi.unwrap().is_quadratic() {
            2.0
        } else {
            1.0
        };
        let mut errs = Vec::new();
        for n in [4, 8, 16, 32] {
            let mesh =
                structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 1.0], [n, n], [1.0, 1.0])
                    .unwrap();
            let mut bc = BoundaryConditions::default();
            for gname in ["bottom", "right", "top", "left"] {
                bc.fix(gname, Component::Ux, 0.0)
                    .fix(gname, Component::Uy, 0.0)
                    .fix(gname, Component::Phi, 0.0);
            }
            bc.loads.push(Load::Body(Arc::new(load)));
            let model = Model::new(mesh, et, mat.formulation(), &bc).unwrap();
            let mut s = Solver::new(&model, &mat, SolverOptions::default()).unwrap();
            s.solve_to(1.0, 1, |_, _| {}).unwrap();
            errs.push(post::error_norms(&model, &s.u, &exact, &grad));
        }
        let rate = |f: &dyn Fn(&post::ErrorNorms) -> f64| {
            let r: Vec<f64> = errs
                .windows(2)
                .map(|w| (f(&w[0]) / f(&w[1])).log2())
                .collect();
            0.5 * (r[1] + r[2])
        };
        let rates = [
            rate(&|e| e.u_l2),
            rate(&|e| e.u_h1),
            rate(&|e| e.phi_l2),
            rate(&|e| e.phi_h1),
        ];
        // Mixed pairs: the φ interpolation error (L2 ~ h^{q+1}) feeds the u equation through
        // the coupling term, so u converges in L2 at min(p, q) + 1.
        let mut optimal = [pu.min(pp) + 1.0, pu, pp + 1.0, pp];
        if et.bbar && et.u.is_triangle() {
            // T6b projects the dilatation on P0 (P2–P0): the O(h) consistency error of the
            // projected dilatation limits u to rate 1 in H1 and 2 in L2, and through the
            // coupling φ to 2 in L2 (a locking remedy, not an accuracy one; Q8b/Q9b use
            // P1disc and stay optimal, Q4b's P0 is the optimal order for Q1 already).
            optimal[0] = 2.0;
            optimal[1] = 1.0;
            optimal[2] = optimal[2].min(2.0);
        }
        table.push_str(&format!(
            "{e}: rates uL2 {:.2} uH1 {:.2} φL2 {:.2} φH1 {:.2} (optimal {:?}); finest errors {:.3e} {:.3e} {:.3e} {:.3e}\n",
            rates[0], rates[1], rates[2], rates[3], optimal, errs[3].u_l2, errs[3].u_h1, errs[3].phi_l2, errs[3].phi_h1
        ));
        for i in 0..4 {
            assert!(
                rates[i] > optimal[i] - 0.2,
                "{e}: rate {i} = {:.3} below optimal {}\n{table}",
                rates[i],
                optimal[i]
            );
        }
    }
    println!("{table}");
}

fn layer_mesh(kind: CellKind, h: f64, ny: usize, grading: f64) -> Mesh {
    // Symmetric grading towards both plates: two graded halves, `grading` = middle / plate
    // cell size.
    let half = structured::graded(ny / 2, grading);
    let mut t: Vec<f64> = half.iter().map(|s| 0.5 * s).collect();
    for s in half.iter().rev().skip(1) {
        t.push(1.0 - 0.5 * s);
    }
    let w = h / 10.0;
    let map = move |s: f64, tt: f64| [s * w, tt * h];
    let side = |sd: Side, _p: f64| match sd {
        Side::Bottom => "bottom",
        Side::Right => "right",
        Side::Top => "top",
        Side::Left => "left",
    };
    Block {
        kind,
        s: vec![0.0, 1.0],
        t,
        map: &map,
        side_group: &side,
    }
    .build()
    .unwrap()
}

/// §3: G_app within 0.2 % and the profiles u, φ and u′ within 0.5 % (of their max) for
/// h/l_b ∈ {1, 10}, N = 0.5,
/// on a 1-element-wide column graded towards the plates; the free-microrotation variant gives
/// G_app = μ.
#[test]
fn shear_layer_matches_the_closed_form() {
    for e in ["Q9/Q9", "Q9/Q4", "T6/T3", "Q8/Q8"] {
        for hl in [1.0, 10.0] {
            let l_b = 1.0;
            let h = hl * l_b;
            let mat = Engineering {
                e: 2.6,
                nu: 0.3,
                n: 0.5,
                l_b,
            };
            let k = mat.constants();
            let et = ElementType::parse(e).unwrap();
            let mesh = layer_mesh(et.cell_kind(), h, 32, if hl > 5.0 { 6.0 } else { 1.0 });
            let top_u = 0.01 * h;
            let p = LayerProblem {
                top_u,
                clamp_phi: true,
                material: mat,
            };
            let sol = p.solve(mesh.clone(), et).unwrap();
            let g = sol.scalar("g_app").unwrap() / k.mu;
            let exact = analytic::layer_g_ratio(0.5, l_b, h);
            assert!(
                ((g - exact) / exact).abs() < 2e-3,
                "{e} h/l_b={hl}: G_app/μ {g} vs {exact}"
            );
            // Profiles.
            let (mut umax, mut pmax, mut eu, mut ep) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for (n, x) in mesh.nodes.iter().enumerate() {
                let (ue, pe) = analytic::layer_profile(&k, h, top_u, x[1]);
                umax = umax.max(ue.abs());
                pmax = pmax.max(pe.abs());
                eu = eu.max((sol.u[n][0] - ue).abs());
                if sol.phi_nodes.contains(&n) {
                    ep = ep.max((sol.phi[n] - pe).abs());
                }
            }
            assert!(
                eu / umax < 5e-3 && ep / pmax < 5e-3,
                "{e} h/l_b={hl}: profile errors {} {}",
                eu / umax,
                ep / pmax
            );
            // u′ = τ/μ − (τN²/μ) cosh k(y − h/2)/cosh(kh/2) at the Gauss points of the
            // stiffness rule (the FE derivative, one order less accurate than u).
            let kk = 0.5 / l_b;
            let tau = k.mu * (top_u / h) * exact;
            let du_exact = |y: f64| {
                tau / k.mu * (1.0 - 0.25 * (kk * (y - h / 2.0)).cosh() / (kk * h / 2.0).cosh())
            };
            let (mut dmax, mut edu) = (0.0f64, 0.0f64);
            let rule = et.stiffness_rule();
            for c in mesh.domain_cells() {
                let xs: Vec<[f64; 2]> = c.nodes.iter().map(|&n| mesh.nodes[n]).collect();
                let sc = macro_fem::element::size_scale(&xs);
                for q in &rule.points {
                    let pd = macro_fem::element::eval_point(&et, &xs, *q, c.id, sc).unwrap();
                    let du: f64 = (0..et.u.nodes())
                        .map(|a| pd.dn[a][1] * sol.u[c.nodes[a]][0])
                        .sum();
                    let ex = du_exact(pd.x[1]);
                    dmax = dmax.max(ex.abs());
                    edu = edu.max((du - ex).abs());
                }
            }
            assert!(
                edu / dmax < 5e-3,
                "{e} h/l_b={hl}: u′ profile error {}",
                edu / dmax
            );
            if e == "Q9/Q9" {
                println!(
                    "layer {e} h/l_b = {hl}: G_app/μ = {g:.6} (exact {exact:.6}), profile errors u {:.2e} φ {:.2e} u′ {:.2e}",
                    eu / umax,
                    ep / pmax,
                    edu / dmax
                );
            }
        }
    }
    // Free microrotation: homogeneous shear, G_app = μ.
    let mat = Engineering {
        e: 2.6,
        nu: 0.3,
        n: 0.5,
        l_b: 1.0,
    };
    let p = LayerProblem {
        top_u: 0.01,
        clamp_phi: false,
        material: mat,
    };
    let sol = p
        .solve(
            layer_mesh(CellKind::Quad9, 1.0, 8, 1.0),
            ElementType::parse("Q9/Q9").unwrap(),
        )
        .unwrap();
    let g = sol.scalar("g_app").unwrap() / mat.constants().mu;
    assert!((g - 1.0).abs() < 1e-10, "free φ: {g}");
}

/// §3.1 (MOOSE cosserat_glide): μ = 2, μ_c = 3, γ_c = 1.2 on 0 ≤ y ≤ 1 with u_x(1) and φ(1)
/// prescribed; exact φ = sinh 2y, u_x = 0.6(1 − cosh 2y), m_y = 2.4 cosh 2y.
#[test]
fn moose_glide_profile() {
    let k = MicropolarConstants {
        lambda: 1.0,
        mu: 2.0,
        mu_c: 3.0,
        d: 1.2,
    };
    let mat = LinearMicropolar::new(k);
    let mesh = layer_mesh(CellKind::Quad9, 1.0, 16, 1.0);
    let mut bc = BoundaryConditions::default();
    bc.fix("bottom", Component::Ux, 0.0)
        .fix("bottom", Component::Phi, 0.0)
        .fix("top", Component::Ux, -1.65731741465)
        .fix("top", Component::Phi, 3.626860407847)
        .fix("domain", Component::Uy, 0.0);
    let sol = solve_linear(
        mesh.clone(),
        ElementType::parse("Q9/Q9").unwrap(),
        &mat,
        &bc,
        |_, _| vec![],
    )
    .unwrap();
    let mut e: f64 = 0.0;
    for (n, x) in mesh.nodes.iter().enumerate() {
        let y = x[1];
        e = e.max((sol.phi[n] - (2.0 * y).sinh()).abs() / 3.63);
        e = e.max((sol.u[n][0] - 0.6 * (1.0 - (2.0 * y).cosh())).abs() / 1.66);
    }
    // Q9 on 16 elements: nodal error of the exponential profile ~h⁴ ≈ 1e-6.
    assert!(e < 1e-5, "glide max relative nodal error {e:e}");
    // Couple reaction at the top: m_y(1) = 2.4 cosh 2 per unit width (w = 0.1).
    let r = sol.reactions.iter().find(|r| r.0 == "top").unwrap().1;
    assert!(
        ((r[2] / 0.1) - 2.4 * 2f64.cosh()).abs() / (2.4 * 2f64.cosh()) < 1e-4,
        "m_y = {}",
        r[2] / 0.1
    );
}

/// §3.2: exact bending field imposed on the ends; the energy per unit length equals
/// ½ D κ_b² with D/D₀ = 1 + 24(1 − ν)(l_b/h)² (P2/P1 and Q2/Q1 reproduce the field exactly).
#[test]
fn pure_bending_stiffness_ratio() {
    let (nu, h, kb, len) = (0.3, 1.0, 1e-3, 4.0);
    for l_b in [0.1, 0.3] {
        for e in ["Q9/Q4", "T6/T3", "Q9/Q9"] {
            let mat = Engineering {
                e: 2.6,
                nu,
                n: 0.5,
                l_b,
            };
            let k = mat.constants();
            let et = ElementType::parse(e).unwrap();
            let mesh = structured::rectangle(
                et.cell_kind(),
                [0.0, -h / 2.0],
                [len, h],
                [8, 4],
                [1.0, 1.0],
            )
            .unwrap();
            let f = move |p: [f64; 2]| {
                let (x, y) = (p[0], p[1]);
                [
                    kb * x * y,
                    -kb * x * x / 2.0 - nu / (1.0 - nu) * kb * y * y / 2.0,
                    -kb * x,
                ]
            };
            let mut bc = BoundaryConditions::default();
            for g in ["left", "right"] {
                bc.prescribe(g, Component::Ux, Arc::new(move |p| f(p)[0]))
                    .prescribe(g, Component::Uy, Arc::new(move |p| f(p)[1]))
                    .prescribe(g, Component::Phi, Arc::new(move |p| f(p)[2]));
            }
            let m = LinearMicropolar::new(k);
            let sol = solve_linear(mesh, et, &m, &bc, |_, _| vec![]).unwrap();
            let e_prime = 2.0 * k.mu / (1.0 - nu);
            let d0 = e_prime * h.powi(3) / 12.0;
            let ratio = 2.0 * sol.energy / (kb * kb * len) / d0;
            let exact = analytic::bending_ratio(nu, l_b, h);
            assert!(
                ((ratio - exact) / exact).abs() < 1e-9,
                "{e} l_b={l_b}: {ratio} vs {exact}"
            );
        }
    }
}

fn hole_mesh(kind: CellKind, a: f64, l: f64, nr: usize, nt: usize, ratio: f64) -> Mesh {
    structured::quarter_plate_with_hole(kind, a, l, nr, nt, ratio).unwrap()
}

/// The hole cases of issue 5 (a/l_b, N, the §2.5 SCF), ν = 0.3; N = 0 is Kirsch.
const HOLE_CASES: [(f64, f64, f64); 5] = [
    (1.063, 0.5, 2.554820),
    (1.063, 0.93, 2.135059),
    (10.63, 0.5, 2.935482),
    (10.63, 0.93, 2.922762),
    (10.63, 0.0, 3.0),
];

/// The hole problem of a [`HOLE_CASES`] entry (a/l_b = `al`, `n`) with the exact far field
/// on the outer edges, and its mesh for element `e`: 8a wide, radially graded so that the
/// first ring is ≪ the coupling length c = l_b/N.
fn hole_case(a: f64, al: f64, n: f64, e: &str) -> (HoleProblem, ElementType, Mesh) {
    let p = HoleProblem {
        a,
        t: 1.0,
        loading: HoleLoading::Exact,
        material: Engineering {
            e: 2600.0,
            nu: 0.3,
            n,
            l_b: a / al,
        },
    };
    let et = ElementType::parse(e).unwrap();
    let mesh = hole_mesh(et.cell_kind(), a, 8.0 * a, 40, 32, 60.0);
    (p, et, mesh)
}

/// §2.5 SCFs with the exact far field on the outer edges (no finite-plate error): within
/// 1 % (observed far below, printed). N = 0 gives Kirsch.
#[test]
fn plate_with_hole_scf() {
    let a = 0.216;
    for e in ["Q9/Q4", "T6/T3"] {
        for (al, n, scf) in HOLE_CASES {
            let (p, et, mesh) = hole_case(a, al, n, e);
            let l_b = p.material.l_b;
            let sol = p.solve(mesh, et).unwrap();
            let got = sol.scalar("scf").unwrap();
            let exact = if n == 0.0 {
                3.0
            } else {
                analytic::hole_scf(0.3, n, a, l_b)
            };
            assert!((exact - scf).abs() < 1e-6);
            let rel = (got - exact) / exact;
            println!(
                "hole {e} a/l_b = {al} N = {n}: SCF {got:.5} vs {exact:.5} ({:+.3} %), {} dofs",
                100.0 * rel,
                sol.dofs
            );
            assert!(
                rel.abs() < 1e-2,
                "{e} a/l_b = {al} N = {n}: SCF {got} vs {exact}"
            );
        }
    }
}

/// The split factorization (`FillOrdering::Split`: the top-level separator, the two parts
/// factorized independently, the separator's Schur complement densely; the default from
/// `SPLIT_MIN_DOFS` on) solves the hole problem as the single AMD factorization does: the
/// nodal u and φ agree to 1e-10 of their largest value and the SCF to 1e-10 (measured: about
/// 1e-13, rounding), bitwise alike on one and two threads; `Auto` takes it on a mesh of more
/// than `SPLIT_MIN_DOFS` free DOFs (bitwise the split's answer).
#[test]
fn split_factorization_solves_the_hole_problem_like_amd_on_any_thread_count() {
    let a = 0.216;
    for e in ["Q9/Q4", "T6/T3"] {
        let (p, et, _) = hole_case(a, 1.063, 0.5, e);
        let mesh = hole_mesh(et.cell_kind(), a, 8.0 * a, 72, 56, 60.0);
        let with = |ordering: FillOrdering, threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| p.solve_with(mesh.clone(), et, ordering).unwrap())
        };
        let amd = with(FillOrdering::Amd, 2);
        assert!(
            amd.dofs > macro_fem::solve::SPLIT_MIN_DOFS,
            "{} dofs",
            amd.dofs
        );
        let split1 = with(FillOrdering::Split, 1);
        let split2 = with(FillOrdering::Split, 2);
        let auto = with(FillOrdering::Auto, 2);
        assert_eq!(split1.u, split2.u, "{e}: bitwise on 1 and 2 threads");
        assert_eq!(split1.phi, split2.phi);
        assert_eq!(auto.u, split2.u, "{e}: Auto splits");
        let max = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, |m, x| m.max(x.abs()));
        let u_scale = max(&mut amd.u.iter().flatten().copied());
        let du = max(&mut amd
            .u
            .iter()
            .flatten()
            .zip(split2.u.iter().flatten())
            .map(|(x, y)| x - y));
        let p_scale = max(&mut amd.phi.iter().copied());
        let dp = max(&mut amd.phi.iter().zip(&split2.phi).map(|(x, y)| x - y));
        let (s_amd, s_split) = (amd.scalar("scf").unwrap(), split2.scalar("scf").unwrap());
        println!(
            "{e}: {} dofs, |Δu| {:.1e}, |Δφ| {:.1e} (relative), SCF {s_amd} vs {s_split}",
            amd.dofs,
            du / u_scale,
            dp / p_scale
        );
        assert!(
            du <= 1e-10 * u_scale && dp <= 1e-10 * p_scale,
            "{e}: {du:e} {dp:e}"
        );
        assert!((s_amd - s_split).abs() <= 1e-10 * s_amd);
    }
}

/// The hoop stress along the whole hole edge, not only its peak: σ_θθ(a, θ) =
/// T(1 − 2 cos 2θ/(1 + F)) (§2.2; θ from the loading axis x, so σ_θθ(a, 0) = T(F − 1)/(F + 1)
/// and σ_θθ(a, 90°) = SCF·T) at every node of the hole, for the cases, mesh, elements,
/// exact far field and stress recovery of [`plate_with_hole_scf`] (σ at a node = the mean over
/// the elements that hold it of each element's σ at the node, [`post::stress_at_node`];
/// σ_θθ = e_θ·σ·e_θ, e_θ = (−sin θ, cos θ)).
///
/// Tolerance: max over the 65 hole nodes (θ every 90°/64) of |σ_θθ − exact| ≤ 2e-3 T·SCF.
/// Measured: ≤ 1.2e-4 (Q9/Q4) and ≤ 7.5e-4 (T6/T3, largest at θ ≈ 0, where the triangles'
/// nodal average is poorest); the bound is below 4.3e-3, the smallest difference between two
/// of the cases' exact curves (a/l_b = 10.63, N = 0.5 against 0.93, at θ = 0), so a wrong F, a
/// wrong angle or sign convention, or Kirsch's curve in a Cosserat case (2.2e-2 off at
/// a/l_b = 10.63, N = 0.5) would fail.
#[test]
fn hoop_stress_around_the_hole() {
    let a = 0.216;
    for e in ["Q9/Q4", "T6/T3"] {
        for (al, n, _) in HOLE_CASES {
            let (p, et, mesh) = hole_case(a, al, n, e);
            let l_b = p.material.l_b;
            let mat = LinearMicropolar::new(p.material.constants());
            let bc = p.bc(mat.formulation());
            let mut hoop: Vec<(f64, f64)> = Vec::new();
            solve_linear(mesh, et, &mat, &bc, |s, m| {
                let g = m.mesh.group("hole", None).expect("a hole group");
                for node in m.mesh.nodes_in(g) {
                    let x = m.nodes[node];
                    let th = x[1].atan2(x[0]);
                    let (t, _) = post::stress_at_node(s, node).expect("a hole node");
                    let et = [-th.sin(), th.cos()];
                    let mut stt = 0.0;
                    for i in 0..2 {
                        for j in 0..2 {
                            stt += et[i] * t[i][j] * et[j];
                        }
                    }
                    hoop.push((th, stt));
                }
                Vec::new()
            })
            .unwrap();
            let f = analytic::hole_f(0.3, n, a, l_b);
            let scf = (3.0 + f) / (1.0 + f);
            let exact = |th: f64| p.t * (1.0 - 2.0 * (2.0 * th).cos() / (1.0 + f));
            let (mut worst, mut at) = (0.0f64, 0.0);
            for &(th, stt) in &hoop {
                let d = (stt - exact(th)).abs() / (p.t * scf);
                if d > worst {
                    (worst, at) = (d, th.to_degrees());
                }
            }
            let end = |deg: f64| {
                hoop.iter()
                    .find(|h| (h.0.to_degrees() - deg).abs() < 1e-9)
                    .map(|h| h.1)
                    .expect("a node on the symmetry line")
            };
            println!(
                "hoop {e} a/l_b = {al} N = {n}: {} nodes, max |σ_θθ − exact|/(T·SCF) {:.3e} at θ = {at:.1}°; θ = 0: {:.5} vs {:.5}, θ = 90°: {:.5} vs {:.5}",
                hoop.len(),
                worst,
                end(0.0),
                exact(0.0),
                end(90.0),
                exact(std::f64::consts::FRAC_PI_2)
            );
            assert_eq!(hoop.len(), 65, "{e}: hole nodes");
            assert!(
                worst < 2e-3,
                "{e} a/l_b = {al} N = {n}: σ_θθ off by {worst:.3e} T·SCF at θ = {at:.1}°"
            );
        }
    }
}

/// The free rigid modes a singular-system message names: the list between "rigid mode(s) "
/// and " free;", one entry per independent mode.
fn free_modes(msg: &str) -> Vec<String> {
    let start = msg.find("rigid mode(s) ").expect("a rigid-mode message") + "rigid mode(s) ".len();
    let end = start + msg[start..].find(" free;").expect("a rigid-mode message");
    msg[start..end].split(" and ").map(str::to_string).collect()
}

/// A missing boundary condition is refused before solving, naming the free rigid modes:
/// their number is the dimension of the null space the supports leave (3 with none: two
/// translations and the rigid rotation with φ = θ; 1 with u_y = 0 on an edge: translation
/// x; 2 with u_x = 0 on an edge: translation y and the rotation about a point of that edge;
/// 1 with u_x = u_y = 0 at one point: the rotation about that point), and the unique ones
/// are named. The rotation about a corner is the candidate rotation about the centroid plus
/// translations (all three named, with the microrotation φ = θ of a micropolar rigid
/// rotation); about the centroid it is the candidate itself.
#[test]
fn singular_systems_name_the_free_rigid_mode() {
    let k = MicropolarConstants::from_engineering(1.0, 0.3, 0.5, 0.1);
    let mat = LinearMicropolar::new(k);
    let mut mesh =
        structured::rectangle(CellKind::Quad9, [0.0; 2], [1.0, 1.0], [2, 2], [1.0, 1.0]).unwrap();
    // A point group at the centre node (0.5, 0.5), the centroid of the nodes.
    let centre = mesh
        .nodes
        .iter()
        .position(|p| (p[0] - 0.5).abs() < 1e-12 && (p[1] - 0.5).abs() < 1e-12)
        .unwrap();
    mesh.groups.push(meshes::PhysicalGroup {
        dim: 0,
        tag: 99,
        name: Some("centre".into()),
    });
    mesh.cells.push(meshes::Cell {
        kind: CellKind::Point1,
        nodes: vec![centre],
        id: 999,
        physical: vec![99],
    });
    let et = ElementType::parse("Q9/Q4").unwrap();
    let rigid_rotation = "rotation (u = θ e_z × x with φ = θ)";
    // (supports, number of free modes, the unique mode's exact name or a part every mode
    // list must name).
    type Case<'a> = (&'a [(&'a str, Component)], usize, &'a [&'a str]);
    let cases: [Case; 5] = [
        (&[], 3, &["translation x", "translation y", "rotation"]),
        (&[("bottom", Component::Uy)], 1, &["translation x"]),
        (
            &[("bottom", Component::Ux)],
            2,
            &["translation y", "rotation"],
        ),
        (
            &[
                ("bottom_left", Component::Ux),
                ("bottom_left", Component::Uy),
            ],
            1,
            &[
                "translation x",
                "translation y",
                "rotation",
                "microrotation",
            ],
        ),
        (
            &[("centre", Component::Ux), ("centre", Component::Uy)],
            1,
            &[rigid_rotation],
        ),
    ];
    for (fixes, count, names) in cases {
        let mut bc = BoundaryConditions::default();
        for (g, c) in fixes {
            bc.fix(g, *c, 0.0);
        }
        let model =
            Model::new(mesh.clone(), et, mat.formulation(), &bc).unwrap_or_else(|e| panic!("{e}"));
        let err = match Solver::new(&model, &mat, SolverOptions::default()) {
            Err(e) => e,
            Ok(_) => panic!("{fixes:?} accepted"),
        };
        let FemError::Input(msg) = &err else {
            panic!("{err}")
        };
        assert!(msg.contains("singular system"), "{fixes:?}: {msg}");
        let modes = free_modes(msg);
        assert_eq!(modes.len(), count, "{fixes:?}: {msg}");
        for name in names {
            assert!(msg.contains(name), "{fixes:?}: {name} not named in {msg}");
        }
        if count == 1 && names.len() == 1 {
            assert_eq!(modes[0], names[0], "{fixes:?}: {msg}");
        }
    }
    // Fixing u on one whole edge leaves no rigid mode; then φ with N = 0 (μ_c = 0: φ
    // decoupled from u) must be fixed somewhere.
    let mut bc = BoundaryConditions::default();
    bc.fix("left", Component::Ux, 0.0)
        .fix("left", Component::Uy, 0.0);
    let model = Model::new(mesh.clone(), et, mat.formulation(), &bc).unwrap();
    assert!(Solver::new(&model, &mat, SolverOptions::default()).is_ok());
    let mat0 = LinearMicropolar::new(MicropolarConstants::from_engineering(1.0, 0.3, 0.0, 0.1));
    let err = Solver::new(&model, &mat0, SolverOptions::default())
        .err()
        .unwrap();
    let msg = err.to_string();
    assert_eq!(
        free_modes(&msg),
        ["constant microrotation φ (μ_c = 0 decouples φ)"],
        "{msg}"
    );
}

/// Natural conditions: the glide solution driven by the couple traction m̄ = m_y(1) =
/// 2.4 cosh 2 on "top" instead of a prescribed φ(1) gives φ = sinh 2y; a point force and
/// a point moment at a corner are balanced by the support reactions (global equilibrium).
#[test]
fn couple_traction_and_point_loads() {
    let k = MicropolarConstants {
        lambda: 1.0,
        mu: 2.0,
        mu_c: 3.0,
        d: 1.2,
    };
    let mat = LinearMicropolar::new(k);
    let mesh = layer_mesh(CellKind::Quad9, 1.0, 16, 1.0);
    let mut bc = BoundaryConditions::default();
    bc.fix("bottom", Component::Ux, 0.0)
        .fix("bottom", Component::Phi, 0.0)
        .fix("top", Component::Ux, -1.65731741465)
        .fix("domain", Component::Uy, 0.0);
    bc.loads.push(Load::CoupleTraction {
        group: "top".into(),
        m: 2.4 * 2f64.cosh(),
    });
    let sol = solve_linear(
        mesh.clone(),
        ElementType::parse("Q9/Q9").unwrap(),
        &mat,
        &bc,
        |_, _| vec![],
    )
    .unwrap();
    let mut e: f64 = 0.0;
    for (n, x) in mesh.nodes.iter().enumerate() {
        e = e.max((sol.phi[n] - (2.0 * x[1]).sinh()).abs() / 3.63);
    }
    assert!(
        e < 1e-5,
        "couple-traction glide: max relative φ error {e:e}"
    );

    let mesh =
        structured::rectangle(CellKind::Quad9, [0.0; 2], [2.0, 1.0], [4, 2], [1.0, 1.0]).unwrap();
    let mut bc = BoundaryConditions::default();
    bc.fix("bottom", Component::Ux, 0.0)
        .fix("bottom", Component::Uy, 0.0);
    let f = [0.3, -0.7, 0.05];
    bc.loads.push(Load::Point {
        group: "top_right".into(),
        f,
    });
    let mat = LinearMicropolar::new(MicropolarConstants::from_engineering(10.0, 0.3, 0.5, 0.1));
    let corner = mesh
        .nodes
        .iter()
        .position(|p| (p[0] - 2.0).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12)
        .unwrap();
    let sol = solve_linear(
        mesh,
        ElementType::parse("Q9/Q4").unwrap(),
        &mat,
        &bc,
        |_, _| vec![],
    )
    .unwrap();
    let r = sol.reactions.iter().find(|r| r.0 == "bottom").unwrap().1;
    assert!(
        (r[0] + f[0]).abs() < 1e-12 && (r[1] + f[1]).abs() < 1e-12,
        "{r:?}"
    );
    // Clapeyron: the stored energy is half the work of the point loads on their displacements.
    let w = 0.5 * (f[0] * sol.u[corner][0] + f[1] * sol.u[corner][1] + f[2] * sol.phi[corner]);
    assert!(
        (sol.energy - w).abs() < 1e-10 * w.abs(),
        "energy {} vs ½ f·u {w}",
        sol.energy
    );
}
