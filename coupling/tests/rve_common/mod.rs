//! Shared helpers of the RVE tests.
#![allow(dead_code)]

use coupling::rve::{Cohesion, Configuration, Realization, RveResponse, RveSpec, evaluate};
use macro_fem::material::GaussPointId;
use micro_dem::statics::Breaking;

/// The first Gauss point of a one-element mesh at the origin (material-level tests).
pub fn first_gauss_point() -> GaussPointId {
    GaussPointId {
        element: 0,
        element_id: 1,
        point: 0,
        index: 0,
        x: [0.0, 0.0],
    }
}

/// The seed's beam RVE (`RveSpec::seed_beam`) at size `k`.
pub fn beam_spec(k: u32) -> RveSpec {
    RveSpec {
        size: k,
        ..RveSpec::seed_beam()
    }
}

/// The breaking rule of a spec (None when unbreakable or granular).
pub fn rule_of(spec: &RveSpec) -> Option<Breaking> {
    match spec.cohesion {
        Cohesion::Beam { breaking, .. } => breaking,
        Cohesion::Interface { .. } | Cohesion::None => None,
    }
}

/// Evaluates from `from` at `g`, returning the response and the new configuration.
pub fn eval(
    real: &Realization,
    spec: &RveSpec,
    rule: Option<&Breaking>,
    g: &[f64; 10],
    from: &Configuration,
) -> (RveResponse, Configuration) {
    let mut to = from.clone();
    let r = evaluate(real, spec, rule, g, from, &mut to)
        .unwrap_or_else(|e| panic!("evaluation at {g:?} failed: {e}"));
    (r, to)
}

/// Central differences of Σ(g) about `g` from `from` (no breaking), step `h` per coordinate
/// (`scale[j]` multiplies `h`: the κ and G columns are stepped by h/L so that every column
/// moves the boundary by about the same amount).
pub fn fd_tangent(
    real: &Realization,
    spec: &RveSpec,
    g: &[f64; 10],
    from: &Configuration,
    h: f64,
    scale: &[f64],
) -> Vec<f64> {
    let m = real.order.m();
    let mut c = vec![0.0; m * m];
    for j in 0..m {
        let hj = h * scale[j];
        let mut gp = *g;
        gp[j] += hj;
        let mut gm = *g;
        gm[j] -= hj;
        let (rp, _) = eval(real, spec, None, &gp, from);
        let (rm, _) = eval(real, spec, None, &gm, from);
        for i in 0..m {
            c[i * m + j] = (rp.sigma[i] - rm.sigma[i]) / (2.0 * hj);
        }
    }
    c
}

/// The 2-norm of `a − b` over that of `b`.
pub fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let n: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    n / b.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Frobenius norm of `a − b` over that of `b`, after scaling row i and column j by the
/// coordinate scales (so that the κ rows/columns, in kN and 1/cm, weigh like the H ones).
pub fn rel_frobenius(a: &[f64], b: &[f64], scale: &[f64]) -> f64 {
    let m = scale.len();
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..m {
        for j in 0..m {
            let s = scale[i] * scale[j];
            num += ((a[i * m + j] - b[i * m + j]) * s).powi(2);
            den += (b[i * m + j] * s).powi(2);
        }
    }
    (num / den).sqrt()
}

/// Largest entry-wise error relative to the largest scaled entry.
pub fn rel_max(a: &[f64], b: &[f64], scale: &[f64]) -> f64 {
    let m = scale.len();
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for i in 0..m {
        for j in 0..m {
            let s = scale[i] * scale[j];
            num = num.max(((a[i * m + j] - b[i * m + j]) * s).abs());
            den = den.max((b[i * m + j] * s).abs());
        }
    }
    num / den
}

/// Coordinate scales that make every column of g a boundary displacement of the same size:
/// 1 for H (and φ̄), 1/R for κ, 1/R² for G (R the RVE radius).
pub fn coordinate_scale(real: &Realization) -> Vec<f64> {
    let r = real.radius;
    match real.order {
        coupling::rve::Order::Micropolar => vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0 / r, 1.0 / r],
        coupling::rve::Order::Gradient => {
            let mut s = vec![1.0; 4];
            s.extend([1.0 / (r * r); 6]);
            s
        }
    }
}
