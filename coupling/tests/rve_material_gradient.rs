//! The RVE as a second-gradient material (`RveMaterial` with `Order::Gradient`, macro_fem's
//! `Formulation::Gradient`): the conversion of the RVE's generalized stress Σ (conjugate to its
//! coordinates g) into the macro vectors (T, Q) with Q_i12 counted twice by the macro work
//! weights (`tangent::reduce_gradient`), checked against quantities the conversion does not
//! produce: the bonds' stored energy, central differences of the returned stress, the
//! symmetry of a hyperelastic law, and a rigid rotation.

mod rve_common;

use coupling::rve::material::Realizations;
use coupling::rve::tangent::{gradient_g, reduce_gradient};
use coupling::rve::{Configuration, Order, Realization, RveMaterial, RveSpec, evaluate};
use macro_fem::material::{Formulation, GaussPointId, Kinematics, Material, Response};
use rve_common::beam_spec;

fn material() -> RveMaterial {
    let spec = RveSpec {
        order: Order::Gradient,
        ..beam_spec(7)
    };
    RveMaterial::new(spec, 11, Realizations::Shared, None).unwrap()
}

fn gp() -> GaussPointId {
    GaussPointId {
        element: 0,
        element_id: 0,
        point: 0,
        index: 0,
        x: [0.0; 2],
    }
}

/// The response from the intact state at the macro strain `e` = (H11, H22, H12, H21, G111,
/// G112, G122, G211, G212, G222).
fn respond(m: &RveMaterial, e: &[f64; 10]) -> Response {
    let kin = Kinematics::Gradient {
        h: [[e[0], e[2]], [e[3], e[1]]],
        g: Kinematics::g_tensor(&e[4..]),
    };
    let st = m.initial_state(&gp());
    let mut tr = st.clone();
    m.evaluate(&gp(), &kin, &st, &mut tr).unwrap()
}

/// A generic small strain: every component nonzero, the G part of the size that moves the
/// RVE boundary (radius R) as much as the H part.
fn generic(r: f64) -> [f64; 10] {
    let mut e = [
        1.0e-3, -6.0e-4, 4.0e-4, -2.0e-4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    for (k, v) in [7.0e-4, -5.0e-4, 3.0e-4, 6.0e-4, 8.0e-4, -4.0e-4]
        .iter()
        .enumerate()
    {
        e[4 + k] = v / r;
    }
    e
}

#[test]
fn gradient_rve_material_is_work_conjugate_and_its_tangent_is_the_derivative() {
    let m = material();
    assert_eq!(m.formulation(), Formulation::Gradient);
    let r = m.realization(0).radius;
    let w = Formulation::Gradient.work_weights();
    let e = generic(r);
    let resp = respond(&m, &e);
    assert_eq!(resp.n, 10);
    // 1. The stored energy of the intact bonds (summed over the bonds by the full Newton
    //    path, the linear cache switched off) is half the work of the macro stress that
    //    `reduce_gradient` makes of the same response: W = ½ Σ_k w_k s_k e_k. Dropping the ½
    //    of Q_i12 (or its weight 2) breaks it by the Q_i12 G_i12 terms.
    let spec = RveSpec {
        order: Order::Gradient,
        ..beam_spec(7)
    };
    let mut real = Realization::build(&spec, 11).unwrap();
    real.linear = None;
    let g = gradient_g(
        [[e[0], e[2]], [e[3], e[1]]],
        &[e[4], e[5], e[6], e[7], e[8], e[9]],
    );
    let virgin = Configuration::virgin(&real);
    let mut to = virgin.clone();
    let full = evaluate(&real, &spec, None, &g, &virgin, &mut to).unwrap();
    assert!(!full.linear && full.events.is_empty() && full.contacts == 0);
    let (s_full, _) = reduce_gradient(&full.sigma, &full.tangent);
    let work: f64 = 0.5 * (0..10).map(|k| w[k] * s_full[k] * e[k]).sum::<f64>();
    let rel = (work - full.energy_density).abs() / full.energy_density;
    eprintln!(
        "bond energy W = {:.6e}, ½ w·s·e = {work:.6e} (rel {rel:.2e})",
        full.energy_density
    );
    assert!(rel <= 1e-9, "energy {} vs work {work}", full.energy_density);
    // The Q_i12 terms matter in that balance (otherwise the check would not see a wrong ½).
    let q12: f64 = [5, 8].iter().map(|&k| (s_full[k] * e[k]).abs()).sum();
    assert!(q12 > 1e-3 * full.energy_density, "Q_i12 G_i12 = {q12:e}");
    // What the material hands the macro solver (through the linear cache) is that stress.
    let smax = s_full.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    for (k, (a, b)) in resp.stress[..10].iter().zip(&s_full).enumerate() {
        assert!((a - b).abs() <= 1e-10 * smax, "component {k}: {a} vs {b}");
    }
    // 2. The tangent is the derivative of the returned stress in the stored components
    //    (central differences; the intact RVE is linear, so only round-off remains).
    let scale: Vec<f64> = (0..10).map(|k| if k < 4 { 1.0 } else { 1.0 / r }).collect();
    let mut worst = 0.0f64;
    let mut big = 0.0f64;
    for l in 0..10 {
        let h = 1e-6 * scale[l];
        let (mut ep, mut em) = (e, e);
        ep[l] += h;
        em[l] -= h;
        let (sp, sm) = (respond(&m, &ep), respond(&m, &em));
        for k in 0..10 {
            let fd = (sp.stress[k] - sm.stress[k]) / (2.0 * h);
            let s = scale[l] / scale[k];
            worst = worst.max(((fd - resp.tangent[10 * k + l]) * s).abs());
            big = big.max((resp.tangent[10 * k + l] * s).abs());
        }
    }
    eprintln!(
        "tangent vs central differences: {:.2e} of the largest entry",
        worst / big
    );
    assert!(worst <= 1e-6 * big, "tangent error {:.3e}", worst / big);
    // 3. Weighted by the work weights it is symmetric (a hyperelastic RVE).
    let (mut asym, mut amax) = (0.0f64, 0.0f64);
    for k in 0..10 {
        for l in 0..10 {
            let s = scale[k] * scale[l];
            let a = w[k] * resp.tangent[10 * k + l] * s;
            let b = w[l] * resp.tangent[10 * l + k] * s;
            asym = asym.max((a - b).abs());
            amax = amax.max(a.abs());
        }
    }
    eprintln!("asymmetry of w∘C: {:.2e} of the largest entry", asym / amax);
    assert!(
        asym <= 1e-10 * amax,
        "w∘C asymmetric by {:.3e}",
        asym / amax
    );
}

/// A linearized rigid rotation (H12 = −θ, H21 = θ, G = 0) gives T = 0 and Q = 0 to round-off
/// (the boundary particles' rotations are free in the gradient order), relative to the stress
/// of a stretch of the same size.
#[test]
fn gradient_rve_material_rigid_rotation_gives_zero_stress() {
    let m = material();
    let th = 1e-3;
    let rot = respond(&m, &[0.0, 0.0, -th, th, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let str = respond(&m, &[th, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let norm = |s: &Response| s.stress[..10].iter().map(|x| x * x).sum::<f64>().sqrt();
    eprintln!(
        "rigid rotation: |s| = {:.2e} against {:.2e} for a stretch",
        norm(&rot),
        norm(&str)
    );
    assert!(norm(&rot) <= 1e-12 * norm(&str));
}
