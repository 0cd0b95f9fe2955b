//! The breaking rule of the static (RVE) solvers and its three treatments of compressed beams:
//! the check and the terms the event-driven load path scales agree. For deformations that grow
//! in proportion to a load factor s, (ε s, θ s), the rule's p(s) = a s² + b s reaches 1 at
//! s* = 2/(b + √(b² + 4a)); the check must say "intact" just below s* and "broken" just above.

use micro_dem::bond::beam::{BeamDeformation, BreakingRule};
use micro_dem::statics::{Breaking, CompressionBreaking};

fn deformation(eps: f64, theta_i: f64, theta_j: f64) -> BeamDeformation {
    BeamDeformation {
        length: 1.0 + eps,
        eps,
        theta_i,
        theta_j,
        chord_rotation: 0.0,
    }
}

fn scaled(d: &BeamDeformation, s: f64) -> BeamDeformation {
    deformation(d.eps * s, d.theta_i * s, d.theta_j * s)
}

fn rule(compression: CompressionBreaking) -> Breaking {
    Breaking {
        rule: BreakingRule::from_degrees(0.003, 0.3),
        compression,
    }
}

/// s* from the terms, checked against the rule on both sides of it.
fn assert_breaks_at_predicted_scale(r: &Breaking, d: &BeamDeformation) -> f64 {
    let (a, b) = r.terms(d).expect("the rule can break this beam");
    let s = 2.0 / (b + (b * b + 4.0 * a).sqrt());
    let below = r.check(&scaled(d, s * (1.0 - 1e-9)));
    let above = r.check(&scaled(d, s * (1.0 + 1e-9)));
    assert!(
        !below.broken && above.broken,
        "{:?} {d:?}: s* = {s}",
        r.compression
    );
    assert!((below.p - 1.0).abs() < 1e-8, "p(s*) = {}", below.p);
    s
}

#[test]
fn elongated_beams_break_where_the_terms_predict_under_every_treatment() {
    let d = deformation(1e-3, 2e-4, -1e-3);
    let s: Vec<f64> = [
        CompressionBreaking::Never,
        CompressionBreaking::Bending,
        CompressionBreaking::Full,
    ]
    .iter()
    .map(|c| assert_breaks_at_predicted_scale(&rule(*c), &d))
    .collect();
    // ε ≥ 0: all three are the seed's (4.3)
    assert_eq!(s[0], s[1]);
    assert_eq!(s[0], s[2]);
}

#[test]
fn compressed_beams_never_break_by_the_seeds_rule() {
    let r = rule(CompressionBreaking::Never);
    let d = deformation(-2e-3, 1e-3, 0.0);
    assert!(r.terms(&d).is_none());
    for s in [1.0, 10.0, 1e3] {
        let c = r.check(&scaled(&d, s));
        assert!(!c.broken);
        assert!(c.p > 1.0 || s == 1.0, "p is still reported: {}", c.p);
    }
}

#[test]
fn compressed_beams_break_by_bending_alone_or_by_the_full_rule() {
    let d = deformation(-2e-3, 1e-3, -3e-4);
    let phi_max = 0.3f64.to_radians();
    let bending = rule(CompressionBreaking::Bending);
    let s = assert_breaks_at_predicted_scale(&bending, &d);
    // bending only: the shortening does not count, p = max|θ|/φ_max
    assert!((s - phi_max / 1e-3).abs() <= 1e-12 * s);
    let full = rule(CompressionBreaking::Full);
    let s_full = assert_breaks_at_predicted_scale(&full, &d);
    // the shortening adds to p, so the full rule breaks the beam earlier
    assert!(s_full < s);
}
