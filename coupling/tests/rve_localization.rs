//! The localization indicator of RVE tangents (`RveMaterial::localization`, the acoustic
//! tensor of `macro_fem::localization`): 1 for an intact RVE in its linear regime, and for an
//! RVE cracked by uniaxial tension a loss of acoustic stiffness whose critical band line is
//! perpendicular to the tension — it turns with the loading direction.

mod rve_common;

use coupling::rve::material::{BreakingMode, Realizations, RveMaterial};
use macro_fem::material::{Kinematics, Material};
use rve_common::*;

fn material(size: u32) -> RveMaterial {
    let mut m = RveMaterial::new(beam_spec(size), 11, Realizations::Shared, None).unwrap();
    m.breaking = BreakingMode::InSolve;
    m
}

/// Uniaxial strain `s` along the direction at `deg` from x: H = s a ⊗ a.
fn uniaxial(deg: f64, s: f64) -> Kinematics {
    let (sn, c) = deg.to_radians().sin_cos();
    Kinematics::Micropolar {
        h: [[s * c * c, s * c * sn], [s * sn * c, s * sn * sn]],
        phi: 0.0,
        kappa: [0.0, 0.0],
    }
}

#[test]
fn an_intact_rve_in_its_linear_regime_has_ratio_one() {
    let mat = material(9);
    let p = first_gauss_point();
    let committed = mat.initial_state(&p);
    let mut trial = committed.clone();
    mat.evaluate(&p, &uniaxial(30.0, 1e-4), &committed, &mut trial)
        .unwrap();
    assert_eq!(trial.out.broken, 0);
    let l = mat.localization(0, &trial).unwrap();
    assert!((l.ratio - 1.0).abs() < 1e-12, "{l:?}");
}

#[test]
fn a_crack_by_uniaxial_tension_is_critical_across_the_tension() {
    let mat = material(9);
    let p = first_gauss_point();
    for deg in [0.0, 90.0, 45.0, 135.0] {
        let mut committed = mat.initial_state(&p);
        let mut s = 0.0;
        while committed.out.broken < 8 {
            s += 2e-4;
            assert!(s < 0.05, "{deg}°: no bond broke by ε = {s}");
            let mut trial = committed.clone();
            mat.evaluate(&p, &uniaxial(deg, s), &committed, &mut trial)
                .unwrap();
            committed = trial;
        }
        let l = mat.localization(0, &committed).unwrap();
        let off = (l.normal_deg - deg).rem_euclid(180.0);
        let off = off.min(180.0 - off);
        println!(
            "tension at {deg}°: ε = {s:.4}, {} bonds broken, ratio {:.3e}, critical normal {:.1}° ({off:.1}° off)",
            committed.out.broken, l.ratio, l.normal_deg
        );
        assert!(l.ratio < 0.9, "{deg}°: {l:?}");
        assert!(off < 20.0, "{deg}°: {l:?}");
    }
}
