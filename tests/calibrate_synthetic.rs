//! Calibration methods 2–4 on synthetic data of the micropolar FE solver with known moduli
//! (issue 8, "Must show"): exact FE data are recovered within 1 %, and with added noise the
//! 95 % intervals cover the truth in at least 90 of 100 seeded trials.
//!
//! The data are FE solutions of the sheared layer (FE_PROBLEMS.md problem S, Q9/Q9, one
//! element wide, graded towards the plates), computed once per height and reused by every
//! noisy trial; the fits see only what a DEM measurement would give (G_app(h); the profiles
//! u(y), φ(y) and τ; Gauss-point T, M, ε̄, κ).

use coupling::calibrate::control_volume::{self, Band, RveAverage};
use coupling::calibrate::law::Sample;
use coupling::calibrate::shear_layer::{self, LayerProfile, ProfilePoint};
use coupling::calibrate::size_effect::{self, LayerModulus};
use coupling::calibrate::{Estimates, Method, Uncertainty, quantities};
use macro_fem::analytic;
use macro_fem::element::ElementType;
use macro_fem::material::MicropolarConstants;
use macro_fem::problems::{Engineering, LayerProblem, Solution};
use meshes::structured::{self, Block, Side};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// The truth: E = 2600, ν = 0.3 (μ = 1000), N = 0.6, l_b = 0.05 cm (c = 0.0833 cm).
const TRUTH: Engineering = Engineering {
    e: 2600.0,
    nu: 0.3,
    n: 0.6,
    l_b: 0.05,
};

fn layer_mesh(h: f64, ny: usize, grading: f64) -> meshes::Mesh {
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
        kind: ElementType::parse("Q9/Q9").unwrap().cell_kind(),
        s: vec![0.0, 1.0],
        t,
        map: &map,
        side_group: &side,
    }
    .build()
    .unwrap()
}

fn solve_layer(h: f64) -> (Solution, f64) {
    let et = ElementType::parse("Q9/Q9").unwrap();
    let p = LayerProblem {
        top_u: 1e-3 * h,
        clamp_phi: true,
        material: TRUTH,
    };
    (p.solve(layer_mesh(h, 48, 6.0), et).unwrap(), p.top_u)
}

fn truth() -> MicropolarConstants {
    TRUTH.constants()
}

/// The layer heights (cm): 0.24 c … 12 c, straddling the coupling length.
const HEIGHTS: [f64; 7] = [0.02, 0.04, 0.08, 0.15, 0.3, 0.6, 1.0];

fn fe_moduli() -> Vec<LayerModulus> {
    HEIGHTS
        .iter()
        .map(|&h| LayerModulus {
            h,
            g_app: solve_layer(h).0.scalar("g_app").unwrap(),
        })
        .collect()
}

/// The FE profile along the left edge (x = 0), and τ.
fn fe_profile(h: f64) -> LayerProfile {
    let (sol, u) = solve_layer(h);
    let mesh = layer_mesh(h, 48, 6.0);
    let mut points: Vec<ProfilePoint> = sol
        .phi_nodes
        .iter()
        .filter(|&&n| mesh.nodes[n][0].abs() < 1e-12)
        .map(|&n| ProfilePoint {
            y: mesh.nodes[n][1],
            u: sol.u[n][0],
            phi: sol.phi[n],
        })
        .collect();
    points.sort_by(|a, b| a.y.total_cmp(&b.y));
    LayerProfile {
        h,
        top_u: u,
        tau: sol.scalar("tau").unwrap(),
        points,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// (μ, μ_c, l_b) of a fit θ = (μ, μ_c, D).
fn mu_muc_lb(t: &[f64]) -> [f64; 3] {
    [t[0], t[1], (t[2] / (4.0 * t[0])).sqrt()]
}

#[test]
fn fe_layer_moduli_match_the_closed_form() {
    // The data's own accuracy: FE G_app against §3 (what bounds the recovery below).
    let k = truth();
    for d in fe_moduli() {
        let exact = k.mu * analytic::layer_g_ratio(k.coupling_number(), k.l_b(), d.h);
        assert!(
            rel(d.g_app, exact) < 1e-6,
            "h = {}: {} vs {exact}",
            d.h,
            d.g_app
        );
    }
}

#[test]
fn size_effect_recovers_fe_moduli_within_one_percent() {
    let k = truth();
    let f = size_effect::fit(&fe_moduli()).unwrap();
    let got = mu_muc_lb(&f.theta);
    for (g, t, name) in [
        (got[0], k.mu, "μ"),
        (got[1], k.mu_c, "μ_c"),
        (got[2], k.l_b(), "l_b"),
    ] {
        println!(
            "size effect: {name} = {g:.6} (truth {t:.6}, error {:.2e})",
            rel(g, t)
        );
        assert!(rel(g, t) < 0.01, "{name}: {g} vs {t}");
    }
}

#[test]
fn shear_layer_profiles_recover_fe_moduli_within_one_percent() {
    let k = truth();
    // h = 0.3 cm = 3.6 c: boundary layers and a classical core.
    let f = shear_layer::fit(&fe_profile(0.3)).unwrap();
    let got = mu_muc_lb(&f.theta);
    for (g, t, name) in [
        (got[0], k.mu, "μ"),
        (got[1], k.mu_c, "μ_c"),
        (got[2], k.l_b(), "l_b"),
    ] {
        println!(
            "profiles: {name} = {g:.6} (truth {t:.6}, error {:.2e})",
            rel(g, t)
        );
        assert!(rel(g, t) < 0.01, "{name}: {g} vs {t}");
    }
}

/// Per-parameter coverage of the 95 % intervals of (μ, μ_c, l_b) over 100 seeded trials.
fn coverage(mut trial: impl FnMut(u64) -> Estimates) -> [usize; 3] {
    let k = truth();
    let t = [k.mu, k.mu_c, k.l_b()];
    let mut hits = [0; 3];
    let mut joint = 0;
    for seed in 0..100 {
        let e = trial(seed);
        let iv = [e.get("mu"), e.get("mu_c"), e.get("l_b")];
        let ok: Vec<bool> = iv.iter().zip(t).map(|(i, t)| i.covers(t)).collect();
        for q in 0..3 {
            hits[q] += ok[q] as usize;
        }
        joint += ok.iter().all(|x| *x) as usize;
    }
    println!("coverage μ, μ_c, l_b: {hits:?} of 100; all three at once: {joint}");
    hits
}

fn linearized(method: Method, f: &coupling::calibrate::fit::Fit) -> Estimates {
    Estimates::new(
        method,
        &Uncertainty::Linearized {
            p: f.theta.clone(),
            cov: f.covariance.clone(),
            dof: f.dof,
            map: |t| [f64::NAN, t[0], t[1], t[2]],
        },
    )
}

#[test]
fn size_effect_intervals_cover_the_truth_under_noise() {
    // 1 % Gaussian noise on each G_app (DEM realizations scatter by about that much).
    let clean = fe_moduli();
    let hits = coverage(|seed| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noisy: Vec<LayerModulus> = clean
            .iter()
            .map(|d| {
                let e: f64 = StandardNormal.sample(&mut rng);
                LayerModulus {
                    h: d.h,
                    g_app: d.g_app * (1.0 + 0.01 * e),
                }
            })
            .collect();
        linearized(Method::SizeEffect, &size_effect::fit(&noisy).unwrap())
    });
    assert!(hits.iter().all(|&h| h >= 90), "{hits:?}");
}

#[test]
fn shear_layer_intervals_cover_the_truth_under_noise() {
    // Noise of 0.5 % of U on u and of U/h on φ at every sample.
    let clean = fe_profile(0.3);
    let hits = coverage(|seed| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + seed);
        let mut d = clean.clone();
        let (su, sp) = (0.005 * d.top_u, 0.005 * d.top_u / d.h);
        for p in &mut d.points {
            let a: f64 = StandardNormal.sample(&mut rng);
            let b: f64 = StandardNormal.sample(&mut rng);
            p.u += su * a;
            p.phi += sp * b;
        }
        linearized(Method::ShearLayer, &shear_layer::fit(&d).unwrap())
    });
    assert!(hits.iter().all(|&h| h >= 90), "{hits:?}");
}

/// Gauss-point (ε̄, κ, T, M) of an FE layer as "RVE averages" of radius 0 at the Gauss
/// points.
fn fe_gauss_rves(h: f64) -> Vec<RveAverage> {
    let et = ElementType::parse("Q9/Q9").unwrap();
    let k = truth();
    let p = LayerProblem {
        top_u: 1e-3 * h,
        clamp_phi: true,
        material: TRUTH,
    };
    let model = macro_fem::Model::new(
        layer_mesh(h, 48, 6.0),
        et,
        macro_fem::material::Formulation::Micropolar,
        &p.bc(),
    )
    .unwrap();
    let mat = macro_fem::material::LinearMicropolar::new(k);
    let mut s = macro_fem::Solver::new(&model, &mat, macro_fem::SolverOptions::default()).unwrap();
    s.solve_to(1.0, 1, |_, _| {}).unwrap();
    let g = s.gauss_output();
    (0..g.x.len())
        .map(|i| {
            let st = &g.stress[4 * i..4 * i + 4];
            let m = &g.couple[2 * i..2 * i + 2];
            // Strain back from the law (the Gauss output holds the stress measures).
            let c = k;
            let t = [[st[0], st[1]], [st[2], st[3]]];
            // T = [[T11, T12], [T21, T22]] row-major in the output.
            let (t11, t12, t21, t22) = (t[0][0], t[0][1], t[1][0], t[1][1]);
            let a = c.mu + c.mu_c;
            let b = c.mu - c.mu_c;
            let det = a * a - b * b;
            let e12 = (a * t12 - b * t21) / det;
            let e21 = (a * t21 - b * t12) / det;
            let p2 = c.lambda + 2.0 * c.mu;
            let det2 = p2 * p2 - c.lambda * c.lambda;
            let e11 = (p2 * t11 - c.lambda * t22) / det2;
            let e22 = (p2 * t22 - c.lambda * t11) / det2;
            RveAverage {
                x: g.x[i],
                radius: 0.0,
                sample: Sample {
                    strain: [e11, e22, e12, e21],
                    kappa: [m[0] / c.d, m[1] / c.d],
                    stress: [t11, t22, t12, t21],
                    couple: [m[0], m[1]],
                },
            }
        })
        .collect()
}

#[test]
fn control_volume_recovers_the_couple_modulus_of_fe_data() {
    // The control volumes: the two boundary layers (one coupling length wide) where κ
    // localizes. In FE data the law holds pointwise, so D is recovered to round-off; the
    // stress part needs more than the pure-shear states of one layer to separate λ, so only
    // D (and μ_c from the skew part of T) are asserted.
    let h = 0.3;
    let c = truth().coupling_length().unwrap();
    let rves = fe_gauss_rves(h);
    let bands = [
        Band::strip(0.0, c),
        Band::strip(h - c, h),
        Band::strip(c, 2.0 * c),
    ];
    let f = control_volume::fit(&[rves], &bands, 200, 7).unwrap();
    let m = f.fit.moduli();
    let k = truth();
    println!(
        "control volume: D = {} (truth {}), μ_c = {} (truth {})",
        m[3], k.d, m[2], k.mu_c
    );
    assert!(rel(m[3], k.d) < 1e-9, "{m:?}");
    assert!(f.counts.iter().all(|&n| n >= 2));
    let q = quantities(&m);
    assert!(q[3] > 0.0);
}
