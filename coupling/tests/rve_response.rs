//! The RVE's response (issue 7, "Must show"): the condensed tangent against central
//! differences of the RVE response (elastic and damaged, micropolar and gradient order),
//! rigid-body invariance and pure curvature.
//!
//! # The finite-difference step
//! Central differences `(Σ(g + h e_j) − Σ(g − h e_j)) / 2h` with `h = 1e-6` for the H (and φ̄)
//! columns and `h/R` for κ (`h/R²` for G), R the RVE radius, so every column moves the
//! boundary by about `1e-6 R`. The loads are strains of order 1e-2, so the error budget is:
//! truncation `O(h²)` times the relative third derivative (the contact forces vary on the
//! scale of the overlaps, ~1e-3 of a diameter: ≈ 1e-6 relative), round-off
//! `ε_mach |Σ| / (h |C|) ≈ 1e-16 · 1e-2 / 1e-6 = 1e-12`, the equilibrium tolerance
//! (Newton's `tol = 1e-10` of the mean force, but it converges quadratically and stops at
//! ≈ 1e-14), and the element contact tangents' own differences (1e-9, `statics::model`).
//! The step must also not change the set of contacts in action: a step 1e-3 does (measured
//! error 1e-4), 1e-5..1e-7 give 2e-11..5e-11. Hence the bound 1e-6 of the issue is met with
//! four orders to spare; a wrong tangent block (e.g. a missing contact part, a wrong volume
//! adjustment or boundary map) shows at O(1).

mod rve_common;

use coupling::rve::tangent::micropolar_g;
use coupling::rve::{Configuration, Order, Realization, RveSpec};
use micro_dem::statics::BondKinematics;
use rve_common::*;

/// A generic micropolar load (all seven coordinates non-zero), amplitude `s`.
fn generic_g(s: f64) -> [f64; 10] {
    micropolar_g(
        [[s, 0.3 * s], [0.1 * s, -0.2 * s]],
        0.05 * s,
        [0.1 * s, -0.07 * s],
    )
}

/// A generic gradient-order load.
fn generic_gradient(s: f64) -> [f64; 10] {
    let mut g = [0.0; 10];
    for (k, c) in [1.0, 0.3, 0.1, -0.2, 0.07, -0.03, 0.05, 0.03, 0.07, -0.02]
        .iter()
        .enumerate()
    {
        g[k] = s * c;
    }
    g
}

const H: f64 = 1e-6;
/// The bound.
const TOL: f64 = 1e-6;

fn check(real: &Realization, spec: &RveSpec, g: &[f64; 10], from: &Configuration, what: &str) {
    let (r, cfg) = eval(real, spec, None, g, from);
    // The reported T (and M) are the homogenization's averages (8.22), (8.25) of the same
    // reactions whose generalized stress Σ the tangent differentiates: they must agree.
    let tn = r.sigma[..4].iter().map(|x| x.abs()).fold(0.0, f64::max);
    let t = [r.t[0][0], r.t[0][1], r.t[1][0], r.t[1][1]];
    for k in 0..4 {
        assert!(
            (t[k] - r.sigma[k]).abs() <= 1e-12 * tn,
            "{what}: T vs Σ: {t:?} {:?}",
            r.sigma
        );
    }
    if real.order == Order::Micropolar {
        let mn = r.sigma[5].abs().max(r.sigma[6].abs()).max(tn * real.radius);
        assert!(
            (r.m[0] - r.sigma[5]).abs() <= 1e-12 * mn && (r.m[1] - r.sigma[6]).abs() <= 1e-12 * mn
        );
    }
    let sc = coordinate_scale(real);
    let c = fd_tangent(real, spec, g, &cfg, H, &sc);
    let e = rel_frobenius(&r.tangent, &c, &sc);
    let emax = rel_max(&r.tangent, &c, &sc);
    println!(
        "{what}: {} contacts, {} broken, relative error {e:.3e} (max entry {emax:.3e})",
        r.contacts, r.broken_total
    );
    assert!(
        e < TOL && emax < TOL,
        "{what}: condensed tangent vs central differences: {e:.3e} (max {emax:.3e})"
    );
}

/// A damaged, committed state: bonds broken by a tension–shear load, then the FD point is a
/// compression that closes contacts between the broken pairs (the nonlinear part).
fn damaged(real: &Realization, spec: &RveSpec, g_break: &[f64; 10]) -> Configuration {
    let rule = rule_of(spec);
    let v = Configuration::virgin(real);
    let (r, cfg) = eval(real, spec, rule.as_ref(), g_break, &v);
    assert!(
        r.events.len() >= 3,
        "the damaging load must break bonds (broke {})",
        r.events.len()
    );
    cfg
}

#[test]
fn condensed_tangent_equals_central_differences_micropolar() {
    let spec = beam_spec(5);
    let mut real = Realization::build(&spec, 7).unwrap();
    let v = Configuration::virgin(&real);
    // Elastic, from the linear cache and from the full path (which must agree exactly).
    let g = generic_g(0.01);
    let (lin, _) = eval(&real, &spec, None, &g, &v);
    assert!(lin.linear, "the intact RVE takes the linear-cache path");
    check(&real, &spec, &g, &v, "elastic (linear cache)");
    real.linear = None;
    let (full, _) = eval(&real, &spec, None, &g, &v);
    let sc = coordinate_scale(&real);
    let d = rel_max(&lin.tangent, &full.tangent, &sc);
    assert!(d < 1e-12, "linear cache vs condensation: {d:e}");
    check(&real, &spec, &g, &v, "elastic (condensation)");
    // Damaged, with contacts closed between broken pairs (three compressive loads).
    let cfg = damaged(&real, &spec, &generic_g(0.03));
    for (k, gc) in [
        generic_g(-0.01),
        micropolar_g([[-0.01, 0.0], [0.0, -0.01]], 0.0, [0.0, 0.0]),
        micropolar_g([[-0.005, 0.002], [0.001, -0.003]], 0.001, [0.001, 0.0]),
    ]
    .iter()
    .enumerate()
    {
        let (r, _) = eval(&real, &spec, None, gc, &cfg);
        assert!(r.contacts > 0, "load {k} must close contacts");
        check(
            &real,
            &spec,
            gc,
            &cfg,
            &format!("damaged + contact, load {k}"),
        );
    }
    // Geometric nonlinearity: co-rotational beams, intact.
    let spec_c = RveSpec {
        kinematics: BondKinematics::Corotational,
        ..spec
    };
    let real_c = Realization::build(&spec_c, 7).unwrap();
    let v = Configuration::virgin(&real_c);
    check(&real_c, &spec_c, &generic_g(0.01), &v, "co-rotational");
}

#[test]
fn condensed_tangent_equals_central_differences_minimal_boundary() {
    let spec = RveSpec {
        boundary: coupling::rve::Boundary::Minimal,
        ..beam_spec(5)
    };
    let real = Realization::build(&spec, 7).unwrap();
    let v = Configuration::virgin(&real);
    check(&real, &spec, &generic_g(0.01), &v, "minimal, elastic");
    let cfg = damaged(&real, &spec, &generic_g(0.03));
    check(&real, &spec, &generic_g(-0.01), &cfg, "minimal, damaged");
}

#[test]
fn condensed_tangent_equals_central_differences_gradient() {
    let spec = RveSpec {
        order: Order::Gradient,
        ..beam_spec(5)
    };
    let mut real = Realization::build(&spec, 7).unwrap();
    real.linear = None;
    let v = Configuration::virgin(&real);
    check(
        &real,
        &spec,
        &generic_gradient(0.01),
        &v,
        "gradient, elastic",
    );
    let cfg = damaged(&real, &spec, &generic_gradient(0.03));
    let (r, _) = eval(&real, &spec, None, &generic_gradient(-0.01), &cfg);
    assert!(r.contacts > 0);
    check(
        &real,
        &spec,
        &generic_gradient(-0.01),
        &cfg,
        "gradient, damaged",
    );
}

/// The periodic cell: its tangent is the condensation with the periodic constraints and the
/// mean-rotation row; a wrong constraint right-hand side (an image following its member
/// without `H s`, or `κ·s`) or a stress over the members only shows at O(1).
#[test]
fn condensed_tangent_equals_central_differences_periodic_boundary() {
    let spec = RveSpec {
        boundary: coupling::rve::Boundary::Periodic,
        ..beam_spec(5)
    };
    let mut real = Realization::build(&spec, 7).unwrap();
    let v = Configuration::virgin(&real);
    let g = generic_g(0.01);
    let (lin, _) = eval(&real, &spec, None, &g, &v);
    assert!(
        lin.linear,
        "the intact periodic cell takes the linear-cache path"
    );
    check(&real, &spec, &g, &v, "periodic, elastic (linear cache)");
    real.linear = None;
    let (full, cfg) = eval(&real, &spec, None, &g, &v);
    assert!(cfg.is_periodic(&real, 1e-14), "images follow their members");
    let sc = coordinate_scale(&real);
    let d = rel_max(&lin.tangent, &full.tangent, &sc);
    assert!(d < 1e-12, "linear cache vs condensation: {d:e}");
    check(&real, &spec, &g, &v, "periodic, elastic (condensation)");
    check_damaged_periodic(&real, &spec, "periodic, damaged + contact");
}

/// Breaks bonds of a periodic cell by a generic load, then checks the tangent in compression
/// with contacts closed; the images follow their members throughout.
fn check_damaged_periodic(real: &Realization, spec: &RveSpec, what: &str) {
    let cfg = damaged(real, spec, &generic_g(0.03));
    assert!(
        cfg.is_periodic(real, 1e-12),
        "damaged: images follow their members"
    );
    let (r, _) = eval(real, spec, None, &generic_g(-0.01), &cfg);
    assert!(r.contacts > 0, "the compression closes contacts");
    check(real, spec, &generic_g(-0.01), &cfg, what);
}

/// The same checks on a periodic RVE_11 (121 members, 510 saddle-point rows), whose systems go
/// to the sparse LU with the ties eliminated, the translations pinned and the mean rows
/// bordered (`micro_dem::statics::tied`): a wrong elimination (`K s`, `Tᵀ b`), a lost
/// translation or a wrong border row shows at O(1) in the tangent.
#[test]
fn condensed_tangent_equals_central_differences_large_periodic_cell() {
    let spec = RveSpec {
        boundary: coupling::rve::Boundary::Periodic,
        ..beam_spec(11)
    };
    let mut real = Realization::build(&spec, 7).unwrap();
    assert!(real.tied.is_some(), "the cell takes the tied sparse LU");
    real.linear = None;
    let v = Configuration::virgin(&real);
    let g = generic_g(0.01);
    let (_, cfg) = eval(&real, &spec, None, &g, &v);
    assert!(cfg.is_periodic(&real, 1e-14), "images follow their members");
    check(&real, &spec, &g, &v, "periodic RVE_11, elastic (tied)");
    check_damaged_periodic(&real, &spec, "periodic RVE_11, damaged + contact (tied)");
}

fn tnorm(t: &[[f64; 2]; 2]) -> f64 {
    (t[0][0].powi(2) + t[0][1].powi(2) + t[1][0].powi(2) + t[1][1].powi(2)).sqrt()
}

/// A linearized rigid rotation θ (`H12 = −θ`, `H21 = θ`, `φ̄ = θ`) gives T = 0 and M = 0 to
/// round-off, intact and damaged (bonds broken, contacts closed and then unloaded), relative
/// to the stress of a strain of the same size (`H11 = θ`); small-displacement beams annihilate
/// the linearized rigid motion exactly (`statics::model`), so only round-off remains: the
/// bound 1e-12 is ~1e4 ε. A boundary map or stress average about the wrong centre, or a
/// rotation not applied to φ, shows at O(1).
#[test]
fn rigid_rotation_gives_zero_stress() {
    let th = 1e-3;
    let rigid = micropolar_g([[0.0, -th], [th, 0.0]], th, [0.0, 0.0]);
    let strain = micropolar_g([[th, 0.0], [0.0, 0.0]], 0.0, [0.0, 0.0]);
    for (size, seed, boundary) in [
        (5, 7, coupling::rve::Boundary::Affine),
        (7, 8, coupling::rve::Boundary::Affine),
        (7, 8, coupling::rve::Boundary::Minimal),
        (5, 7, coupling::rve::Boundary::Periodic),
        (7, 8, coupling::rve::Boundary::Periodic),
    ] {
        let spec = RveSpec {
            boundary,
            ..beam_spec(size)
        };
        let real = Realization::build(&spec, seed).unwrap();
        let v = Configuration::virgin(&real);
        let (re, _) = eval(&real, &spec, None, &strain, &v);
        let t_ref = tnorm(&re.t);
        // Damaged: break bonds, then unload to g = 0 (contacts open again).
        let cfg = damaged(&real, &spec, &generic_g(0.03));
        let (r0, c0) = eval(&real, &spec, None, &[0.0; 10], &cfg);
        // Unloaded, the contacts open to the equilibrium floor (round-off of the overlap areas,
        // `statics::model::AssemblyStats::round_off`, ≈ 5e-12 kN here): T at most 1e-10.
        assert!(
            tnorm(&r0.t) <= 1e-10 * t_ref,
            "unloaded damaged RVE: {:?}",
            r0.t
        );
        for (what, from) in [("intact", &v), ("damaged", &c0)] {
            let (r, _) = eval(&real, &spec, None, &rigid, from);
            let t = tnorm(&r.t) / t_ref;
            let m = r.m[0].hypot(r.m[1]) / real.radius / t_ref;
            println!(
                "RVE_{size} seed {seed} {boundary:?} {what}: |T|/|T_ref| = {t:.2e}, |M|/(R|T_ref|) = {m:.2e}"
            );
            assert!(t <= 1e-12 && m <= 1e-12, "{what}: T {:?} M {:?}", r.t, r.m);
            assert!(
                r.sigma
                    .iter()
                    .all(|s| s.abs() <= 1e-12 * t_ref * real.radius)
            );
        }
    }
}

/// A rigid translation plus rotation of the boundary particles (the full rigid motion, which
/// the macro kinematics g cannot express: u = H X has no translation) leaves the interior
/// rigid and every reaction zero, for small-displacement beams with the linearized rotation
/// and for co-rotational beams with the exact finite one (θ = 0.3 rad).
#[test]
fn rigid_motion_of_the_statics_model_has_no_reactions() {
    use micro_dem::statics::{NewtonOptions, Workspace, equilibrate};
    for (kin, th) in [
        (BondKinematics::Linear, 1e-3f64),
        (BondKinematics::Corotational, 0.3),
    ] {
        let spec = RveSpec {
            kinematics: kin,
            ..beam_spec(7)
        };
        let real = Realization::build(&spec, 7).unwrap();
        let c = [0.37, -1.3];
        let n = real.len();
        let mut q = vec![0.0; 3 * n];
        let (s, co) = th.sin_cos();
        for (p, x) in real.model.centres().iter().enumerate() {
            let (ux, uy) = match kin {
                BondKinematics::Linear => (-th * x.y, th * x.x),
                BondKinematics::Corotational => {
                    (co * x.x - s * x.y - x.x, s * x.x + co * x.y - x.y)
                }
            };
            q[3 * p] = c[0] + ux;
            q[3 * p + 1] = c[1] + uy;
            q[3 * p + 2] = th;
        }
        let exact = q.clone();
        // Disturb the interior; Newton must bring it back to the rigid placement.
        for d in real.pres.free() {
            q[*d] += 1e-4 * ((d % 7) as f64 - 3.0);
        }
        let mut ws = Workspace::new(&real.model, &real.pres, 0);
        let broken = vec![false; real.model.bonds().len()];
        let opts = NewtonOptions::default();
        equilibrate(
            &real.model,
            &mut q,
            &broken,
            &[],
            &real.pres,
            None,
            &opts,
            &mut ws,
        )
        .unwrap();
        // Reference: the boundary reactions of a strain θ·1e-3 on the same RVE.
        let r = ws.forces().to_vec();
        let reac = real
            .stress_dofs
            .iter()
            .map(|&d| r[d].abs())
            .fold(0.0, f64::max);
        let g = micropolar_g([[1e-3, 0.0], [0.0, 0.0]], 0.0, [0.0, 0.0]);
        let mut qs = vec![0.0; 3 * n];
        real.affine(&g, &mut qs);
        equilibrate(
            &real.model,
            &mut qs,
            &broken,
            &[],
            &real.pres,
            None,
            &opts,
            &mut ws,
        )
        .unwrap();
        let f_ref = real
            .stress_dofs
            .iter()
            .map(|&d| ws.forces()[d].abs())
            .fold(0.0, f64::max);
        let dq = q
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!(
            "{kin:?}: max reaction {:.2e} of the reference, interior off the rigid placement by {dq:.2e} cm",
            reac / f_ref
        );
        assert!(
            reac <= 1e-10 * f_ref,
            "{kin:?}: reactions {reac:e} vs {f_ref:e}"
        );
        assert!(dq <= 1e-10, "{kin:?}: interior {dq:e}");
    }
}

/// Pure curvature κ (H = 0, φ̄ = 0): M ≠ 0 with `M·κ > 0` (positive couple-stress modulus),
/// and sym(T) ≈ 0, measured against `|T_ref|`, the stress of the strain `ε̄11 = κR` that moves
/// the boundary as much as κ does. For a centrosymmetric RVE (regular lattice, a = 0, cut
/// about a lattice point) the ε–κ coupling vanishes by symmetry: bound 1e-6 (what remains is
/// the contact force of corner-touching cells, quadratic in κR = 1e-3: measured ~1e-8). A
/// random RVE is centrosymmetric only statistically; its coupling is the first moment of the
/// disorder, measured below 1 % for RVE_5..RVE_9; the bound is 5 % (a curvature applied about
/// a centre off by one cell couples at ~offset/R, tens of %).
#[test]
fn pure_curvature_gives_couple_stress_and_no_symmetric_stress() {
    for (a, size, seed, bound) in [
        (0.0, 5, 7, 1e-6),
        (0.0, 7, 7, 1e-6),
        (1.0, 5, 7, 0.05),
        (1.0, 7, 8, 0.05),
        (1.0, 9, 9, 0.05),
    ] {
        let spec = RveSpec {
            irregularity: a,
            ..beam_spec(size)
        };
        let real = Realization::build(&spec, seed).unwrap();
        let v = Configuration::virgin(&real);
        let rr = real.radius;
        let (re, _) = eval(
            &real,
            &spec,
            None,
            &micropolar_g([[1e-3, 0.0], [0.0, 0.0]], 0.0, [0.0; 2]),
            &v,
        );
        let t_ref = tnorm(&re.t);
        for dir in [[1.0, 0.0], [0.0, 1.0], [0.6, -0.8]] {
            let k = [1e-3 / rr * dir[0], 1e-3 / rr * dir[1]];
            let (r, _) = eval(&real, &spec, None, &micropolar_g([[0.0; 2]; 2], 0.0, k), &v);
            let mn = r.m[0].hypot(r.m[1]);
            let work = r.m[0] * k[0] + r.m[1] * k[1];
            let sym = [r.t[0][0], r.t[1][1], 0.5 * (r.t[0][1] + r.t[1][0])];
            let sn = (sym[0].powi(2) + sym[1].powi(2) + 2.0 * sym[2].powi(2)).sqrt();
            let ratio = sn / t_ref;
            println!(
                "a = {a}, RVE_{size}, κ ∥ {dir:?}: |M| = {mn:.3e}, |sym T|/|T_ref| = {ratio:.2e}"
            );
            assert!(work > 0.0 && mn > 0.0, "M·κ = {work:e}");
            assert!(
                ratio <= bound,
                "a = {a} RVE_{size}: sym T {sym:?} vs M {:?}",
                r.m
            );
        }
    }
}

/// The material's 6 × 6 tangent is the derivative of its response in the macro kinematics
/// (H, φ̄, κ), through `e = (ε̄11, ε̄22, ε̄12, ε̄21, κ1, κ2)` (`ε̄12 = H12 + φ̄`,
/// `ε̄21 = H21 − φ̄`), also where contacts act: a granular RVE_7 under compression, shear,
/// microrotation and curvature (about 80 contacts), central differences of `RveMaterial::
/// evaluate` in all seven inputs (step 1e-7 against strains of 1e-3, the RVE solved to 1e-14)
/// within 1e-6 of the largest entry; and a superposed rigid rotation (`H_skew` and `φ̄` by
/// θ = 1e-3) leaves the response unchanged (1e-10). Contacts turn their forces with the
/// polygons' exact rotation, so the RVE's own C₇ has a rigid-rotation direction that is not
/// null; evaluated with φ̄ as given (as it was before 2026-12-15), the φ̄ column of the
/// differences was off by about the contact stress (here 1.2e-3 of the largest entry; in the
/// nearly disintegrated RVEs of an FE² run with stiff contacts, 0.23 where the tangent had
/// −0.008) and the macro Newton converged linearly.
#[test]
fn material_tangent_is_the_derivative_in_the_macro_kinematics_where_contacts_act() {
    use coupling::rve::material::{Realizations, RveMaterial};
    use coupling::rve::{Cohesion, SolverSpec};
    use macro_fem::material::{Kinematics, Material};
    use micro_dem::statics::NewtonOptions;
    let base = RveSpec {
        cohesion: Cohesion::None,
        ..beam_spec(7)
    };
    let spec = RveSpec {
        solver: SolverSpec {
            newton: NewtonOptions {
                tol: 1e-14,
                ..base.solver.newton
            },
            ..base.solver
        },
        ..base
    };
    let mat = RveMaterial::new(spec, 7, Realizations::Shared, None).unwrap();
    let gp = first_gauss_point();
    let st0 = mat.initial_state(&gp);
    // x = (H11, H12, H21, H22, φ̄, κ1, κ2).
    let x0 = [-1e-3, 2e-4, 1e-4, -5e-4, 3e-4, 1e-3, -5e-4];
    let respond = |x: &[f64; 7]| {
        let kin = Kinematics::Micropolar {
            h: [[x[0], x[1]], [x[2], x[3]]],
            phi: x[4],
            kappa: [x[5], x[6]],
        };
        let mut st = st0.clone();
        let r = mat.evaluate(&gp, &kin, &st0, &mut st).unwrap();
        (r, st.out.contacts)
    };
    let (r0, contacts) = respond(&x0);
    assert!(contacts > 20, "{contacts} contacts");
    let c = &r0.tangent[..36];
    let cmax = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // ∂e/∂x, rows e, columns x.
    let mut de = [[0.0; 7]; 6];
    de[0][0] = 1.0;
    de[1][3] = 1.0;
    (de[2][1], de[2][4]) = (1.0, 1.0);
    (de[3][2], de[3][4]) = (1.0, -1.0);
    de[4][5] = 1.0;
    de[5][6] = 1.0;
    let h = 1e-7;
    let mut worst: f64 = 0.0;
    for j in 0..7 {
        let (mut xp, mut xm) = (x0, x0);
        xp[j] += h;
        xm[j] -= h;
        let (rp, _) = respond(&xp);
        let (rm, _) = respond(&xm);
        for i in 0..6 {
            let fd = (rp.stress[i] - rm.stress[i]) / (2.0 * h);
            let an: f64 = (0..6).map(|k| c[i * 6 + k] * de[k][j]).sum();
            worst = worst.max((fd - an).abs() / cmax);
        }
    }
    println!("{contacts} contacts: max |FD − C ∂e/∂x| / max |C| = {worst:.2e}");
    assert!(worst <= 1e-6, "{worst:e}");
    let th = 1e-3;
    let mut xr = x0;
    xr[1] -= th;
    xr[2] += th;
    xr[4] += th;
    let (rr, _) = respond(&xr);
    let smax = r0.stress[..6].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let d = (0..6)
        .map(|i| (rr.stress[i] - r0.stress[i]).abs())
        .fold(0.0f64, f64::max)
        / smax;
    println!("superposed rigid rotation θ = {th}: stress changed by {d:.2e} of its largest entry");
    assert!(d <= 1e-10, "{d:e}");
}
