//! Interface-bonded RVEs (seed ch. 5 interfaces in `micro_dem::statics`):
//! * the condensed tangent equals central differences of the RVE response Σ(g) — elastic, and
//!   on the softening branch from a committed softened state (the algorithmic tangent of the
//!   load step) — to 1e-6 relative;
//! * the reported T and M (the homogenization's (8.22), (8.25) of the boundary reactions)
//!   equal the rows of Σ, so they contain the interface forces and moments;
//! * Newton and dynamic relaxation agree along a loading path into softening and detachment,
//!   with the same detachment sequence;
//! * a linearized rigid rotation gives T = M = 0.

mod rve_common;

use coupling::rve::tangent::micropolar_g;
use coupling::rve::{
    Cohesion, Configuration, Order, Realization, RveResponse, RveSpec, SolverKind, SolverSpec,
};
use micro_dem::bond::interface::InterfaceParams;
use micro_dem::statics::{NewtonOptions, RelaxOptions};
use rve_common::*;

/// `RVE_k` of the sect. 5.5.2 interface parameters (σ^max/k_n = 1e-4 cm: a macro strain of
/// about 1e-4 reaches the peak), contacts E_p = 100, small-strain kinematics, Newton to
/// 1e-13 of the mean force.
fn interface_spec(k: u32) -> RveSpec {
    let base = RveSpec::seed_beam();
    RveSpec {
        size: k,
        cohesion: Cohesion::Interface {
            params: InterfaceParams::seed_standard(),
            n_ip: 4,
        },
        solver: SolverSpec {
            newton: NewtonOptions {
                tol: 1e-13,
                ..base.solver.newton
            },
            ..base.solver
        },
        ..base
    }
}

fn generic_g(s: f64) -> [f64; 10] {
    micropolar_g(
        [[s, 0.3 * s], [0.1 * s, 0.5 * s]],
        0.05 * s,
        [0.1 * s, -0.07 * s],
    )
}

/// T and M against Σ (they are the same reactions averaged by (8.22), (8.25)).
fn assert_measures_are_sigma(r: &RveResponse, real: &Realization, what: &str) {
    let tn = r.sigma[..4].iter().map(|x| x.abs()).fold(0.0, f64::max);
    let t = [r.t[0][0], r.t[0][1], r.t[1][0], r.t[1][1]];
    for k in 0..4 {
        assert!(
            (t[k] - r.sigma[k]).abs() <= 1e-12 * tn,
            "{what}: T vs Σ: {t:?} {:?}",
            r.sigma
        );
    }
    let mn = r.sigma[5].abs().max(r.sigma[6].abs()).max(tn * real.radius);
    assert!(
        (r.m[0] - r.sigma[5]).abs() <= 1e-12 * mn && (r.m[1] - r.sigma[6]).abs() <= 1e-12 * mn,
        "{what}: M vs Σ"
    );
}

/// Condensed tangent at `g` from `from` against central differences of Σ, step 1e-7 per
/// (scaled) coordinate: the response is piecewise linear in g (linearized kinematics, the
/// law's piecewise-linear return), so the differences are exact inside the regime of every
/// integration point, and Newton ends at machine precision (1e-13 F̄).
fn check(real: &Realization, spec: &RveSpec, g: &[f64; 10], from: &Configuration, what: &str) {
    let (r, cfg) = eval(real, spec, None, g, from);
    assert!(r.events.is_empty(), "{what}: no detachment in the check");
    assert_measures_are_sigma(&r, real, what);
    let sc = coordinate_scale(real);
    let c = fd_tangent(real, spec, g, from, 1e-7, &sc);
    let e = rel_frobenius(&r.tangent, &c, &sc);
    let emax = rel_max(&r.tangent, &c, &sc);
    println!(
        "{what}: {} contacts, relative error {e:.3e} (max entry {emax:.3e}), C11 = {:.4e}",
        r.contacts, r.tangent[0]
    );
    assert!(
        e < 1e-6 && emax < 1e-6,
        "{what}: condensed tangent vs central differences: {e:.3e} (max {emax:.3e})"
    );
    let _ = cfg;
}

/// Integration points of a configuration whose κ rose in the step from `from`.
fn softened_in_step(from: &Configuration, to: &Configuration) -> usize {
    from.interface
        .iter()
        .zip(&to.interface)
        .filter(|(a, b)| b.kappa > a.kappa)
        .count()
}

#[test]
fn condensed_tangent_of_an_interface_rve_equals_central_differences() {
    let spec = interface_spec(5);
    let real = Realization::build(&spec, 7).unwrap();
    assert!(real.model.interfaces().len() > 20 && real.model.bonds().is_empty());
    let v = Configuration::virgin(&real);
    // Elastic.
    let g_el = generic_g(1e-5);
    let (r_el, c_el) = eval(&real, &spec, None, &g_el, &v);
    assert_eq!(softened_in_step(&v, &c_el), 0, "elastic");
    check(&real, &spec, &g_el, &v, "elastic");
    // Softening: commit a state past the peak, then load on from it.
    let (_, soft) = eval(&real, &spec, None, &generic_g(3e-4), &v);
    let n_soft = soft.interface.iter().filter(|s| s.kappa > 0.0).count();
    assert!(
        n_soft > 10,
        "the committed state is softened ({n_soft} points)"
    );
    let g = generic_g(4e-4);
    let (r, to) = eval(&real, &spec, None, &g, &soft);
    let k = softened_in_step(&soft, &to);
    println!("softening step: {k} integration points soften");
    assert!(k > 10, "the step is on the softening branch ({k} points)");
    check(&real, &spec, &g, &soft, "softening");
    // The softening tangent is markedly below the elastic one.
    assert!(
        r.tangent[0] < 0.9 * r_el.tangent[0],
        "C11 softening {} vs elastic {}",
        r.tangent[0],
        r_el.tangent[0]
    );
}

fn relax_spec(spec: &RveSpec) -> RveSpec {
    RveSpec {
        solver: SolverSpec {
            kind: SolverKind::Relax,
            relax: RelaxOptions {
                tol: 1e-9,
                ..spec.solver.relax
            },
            ..spec.solver
        },
        ..*spec
    }
}

/// One monotonic path (tension-dominated generic direction, every step from the previous
/// committed state) by Newton and by dynamic relaxation (1e-9 of the mean force): T and M
/// within 1e-4 relative up to the first detachment (5.16) — the elastic part and the
/// softening branch before it — and the same detachment sequence (bond ids in order).
#[test]
fn implicit_and_relaxation_agree_along_a_softening_path() {
    let spec = interface_spec(5);
    let rs = relax_spec(&spec);
    let real = Realization::build(&spec, 7).unwrap();
    let mut ci = Configuration::virgin(&real);
    let mut ce = ci.clone();
    let (mut seq_i, mut seq_e) = (Vec::new(), Vec::new());
    let mut first_failure = None;
    let mut first_softening = None;
    let mut worst = 0.0f64;
    for step in 1..=400 {
        let g = generic_g(5e-5 * step as f64);
        let (ri, ni) = eval(&real, &spec, None, &g, &ci);
        let (re, ne) = eval(&real, &rs, None, &g, &ce);
        assert!(!re.linear && !ri.linear);
        if first_softening.is_none() && ni.interface.iter().any(|s| s.kappa > 0.0) {
            first_softening = Some(step);
        }
        seq_i.extend(ri.events.iter().map(|e| e.bond));
        seq_e.extend(re.events.iter().map(|e| e.bond));
        if first_failure.is_none() && !ri.events.is_empty() {
            first_failure = Some(step);
        }
        if first_failure.is_none() {
            let ti = [
                ri.t[0][0], ri.t[0][1], ri.t[1][0], ri.t[1][1], ri.m[0], ri.m[1],
            ];
            let te = [
                re.t[0][0], re.t[0][1], re.t[1][0], re.t[1][1], re.m[0], re.m[1],
            ];
            let d = rel_l2(&te[..4], &ti[..4]).max(rel_l2(&te[4..], &ti[4..]));
            worst = worst.max(d);
        }
        ci = ni;
        ce = ne;
        if seq_i.len() >= 5 {
            break;
        }
    }
    let ff = first_failure.expect("the path reaches a detachment");
    let fs = first_softening.expect("the path softens");
    println!(
        "first softening at step {fs}, first detachment at step {ff}, {} detachments; T, M \
         relative difference before it {worst:.2e}; sequences {seq_i:?} / {seq_e:?}",
        seq_i.len()
    );
    assert!(
        1 < fs && fs < ff,
        "an elastic part, then softening, then detachment"
    );
    assert!(worst <= 1e-4, "T, M before the first failure: {worst:e}");
    assert_eq!(seq_i, seq_e, "detachment sequences");
}

/// A linearized rigid rotation (H12 = −θ, H21 = θ, φ̄ = θ) of the intact
/// interface RVE: T = M = 0 to round-off (1e-10 of the stress of a strain θ), no softening.
#[test]
fn rigid_rotation_of_an_interface_rve_is_stress_free() {
    let spec = interface_spec(5);
    let real = Realization::build(&spec, 7).unwrap();
    assert_eq!(real.order, Order::Micropolar);
    let v = Configuration::virgin(&real);
    let th = 1e-3;
    let g = micropolar_g([[0.0, -th], [th, 0.0]], th, [0.0, 0.0]);
    let (r, cfg) = eval(&real, &spec, None, &g, &v);
    let (rs, _) = eval(
        &real,
        &spec,
        None,
        &micropolar_g([[th, 0.0], [0.0, 0.0]], 0.0, [0.0, 0.0]),
        &v,
    );
    let t_ref = rs.t[0][0].abs();
    let t_max = r.t.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    let m_max = r.m[0].abs().max(r.m[1].abs()) / real.radius;
    println!(
        "rigid rotation θ = {th}: |T| ≤ {t_max:.2e}, |M|/R ≤ {m_max:.2e}; T11 of ε = θ: {t_ref:.3e}"
    );
    assert!(t_max <= 1e-10 * t_ref && m_max <= 1e-10 * t_ref);
    assert!(cfg.interface.iter().all(|s| s.kappa == 0.0));
}

/// An interface-bonded RVE_15 (372 free DOFs): its tangent, interfaces acting, goes to the
/// sparse LU (`micro_dem::statics::sparse::LuPattern`). Elastic and on the softening branch
/// from a committed softened state, its response equals the dense LU's to round-off and
/// dynamic relaxation's to 1e-4.
#[test]
fn a_large_interface_rve_solves_by_the_sparse_lu_like_the_dense_lu_and_relaxation() {
    let spec = interface_spec(15);
    let sparse = Realization::build(&spec, 7).unwrap();
    assert!(
        sparse.pattern.as_ref().is_some_and(|p| p.lu().is_some()),
        "{} free DOFs",
        sparse.pres.free().len()
    );
    let mut dense = Realization::build(&spec, 7).unwrap();
    dense.use_dense_lu();
    let v = Configuration::virgin(&sparse);
    // Load steps along the generic direction until an interface has softened.
    let mut from = v.clone();
    let mut s = 0.0;
    while from.interface.iter().all(|st| st.kappa == 0.0) {
        s += 5e-5;
        assert!(s < 0.02, "no softening");
        from = eval(&sparse, &spec, None, &generic_g(s), &from).1;
    }
    for (what, c, g) in [
        ("elastic", &v, generic_g(2e-5)),
        ("softening", &from, generic_g(s + 5e-5)),
    ] {
        let (a, na) = eval(&sparse, &spec, None, &g, c);
        let (b, _) = eval(&dense, &spec, None, &g, c);
        let (e, _) = eval(&sparse, &relax_spec(&spec), None, &g, c);
        let softened = na.interface.iter().filter(|st| st.kappa > 0.0).count();
        let (d, dt, de) = (
            rel_l2(&a.sigma, &b.sigma),
            rel_l2(&a.tangent, &b.tangent),
            rel_l2(&e.sigma[..4], &a.sigma[..4]),
        );
        eprintln!(
            "interface RVE_15, {what} ({softened} integration points softened): sparse against dense LU Σ {d:.1e}, tangent {dt:.1e}; dynamic relaxation T {de:.1e}"
        );
        assert!(d <= 1e-10 && dt <= 1e-10, "{what}: {d:e} {dt:e}");
        assert!(de <= 1e-4, "{what}: {de:e}");
    }
}
