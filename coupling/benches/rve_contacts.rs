//! RVE responses with contacts in action: the interior tangent (beams, contacts) factorized by
//! faer's sparse LU (`micro_dem::statics::sparse::LuPattern`, taken from
//! `SPARSE_LU_MIN_DOFS` free DOFs on) against the dense LU that took every tangent with
//! contacts before.
//!
//! The RVE: `RveSpec::seed_beam()` at RVE_13 … RVE_25 (the default scene's lattice; the seed's
//! breaking rule), first loaded from the unloaded state to H = diag(0.002, −0.006) (lateral
//! expansion, axial compression: the lateral beams break, the broken pairs press on each
//! other by contact). From that damaged state, with its broken bonds and contacts, one response
//! to a 1 % larger load — what an FE² Gauss point evaluates in a macro Newton iteration — is
//! measured (`response/…`), and the tangent, factorization and condensation at the converged
//! state alone (`stage/…`). The set-up prints the particles, free DOFs, broken bonds, contacts,
//! and the largest difference between the two paths' T, M and condensed tangents.
//!
//! `cargo bench -p coupling --bench rve_contacts`

use coupling::rve::tangent::{condensation_in, micropolar_g};
use coupling::rve::{Configuration, Realization, RveResponse, RveSpec, evaluate};
mod common;

use common::median;
use criterion::{Criterion, criterion_group};
use micro_dem::statics::Breaking;
use std::hint::black_box;
use std::time::Duration;

const SIZES: [u32; 5] = [13, 15, 17, 19, 25];

fn load(scale: f64) -> [f64; 10] {
    micropolar_g(
        [[0.002 * scale, 0.0], [0.0, -0.006 * scale]],
        0.0,
        [0.0, 0.0],
    )
}

struct Case {
    sparse: Realization,
    dense: Realization,
    spec: RveSpec,
    rule: Option<Breaking>,
    damaged: Configuration,
    scale: f64,
}

/// Largest difference of two responses' T, M and tangent, relative to the largest entry of
/// each.
fn difference(a: &RveResponse, b: &RveResponse) -> f64 {
    let d = |x: &[f64], y: &[f64]| {
        let s = y
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
            / s
    };
    let t = |r: &RveResponse| [r.t[0][0], r.t[0][1], r.t[1][0], r.t[1][1]];
    d(&t(a), &t(b))
        .max(d(&a.m, &b.m))
        .max(d(&a.tangent, &b.tangent))
}

fn case(size: u32) -> Case {
    let spec = RveSpec {
        size,
        ..RveSpec::seed_beam()
    };
    let rule = match spec.cohesion {
        coupling::rve::Cohesion::Beam { breaking, .. } => breaking,
        coupling::rve::Cohesion::Interface { .. } | coupling::rve::Cohesion::None => None,
    };
    let mut sparse = Realization::build(&spec, 7).unwrap();
    sparse.linear = None;
    let mut dense = Realization::build(&spec, 7).unwrap();
    dense.linear = None;
    dense.use_dense_lu();
    let v = Configuration::virgin(&sparse);
    // The smallest of the loads 1, 2, 3, … × H that breaks a twentieth of the bonds and sets
    // ten contacts in action.
    let nb = sparse.model.bonds().len();
    let (scale, damaged, r0) = (1..=16)
        .map(|k| {
            let mut to = v.clone();
            let r = evaluate(&sparse, &spec, rule.as_ref(), &load(k as f64), &v, &mut to).unwrap();
            (k as f64, to, r)
        })
        .find(|(_, to, r)| 20 * to.broken.iter().filter(|x| **x).count() >= nb && r.contacts >= 10)
        .expect("no load up to 16 H damages the RVE");
    let (mut a, mut b) = (damaged.clone(), damaged.clone());
    let g = load(1.01 * scale);
    let ra = evaluate(&sparse, &spec, rule.as_ref(), &g, &damaged, &mut a).unwrap();
    let rb = evaluate(&dense, &spec, rule.as_ref(), &g, &damaged, &mut b).unwrap();
    eprintln!(
        "RVE_{size}: {} particles, {} free DOFs (sparse LU: {}), at {scale} H {} of {nb} bonds broken, {} contacts; sparse against dense LU: T, M and tangent within {:.1e}",
        sparse.len(),
        sparse.pres.free().len(),
        sparse.pattern.as_ref().is_some_and(|p| p.lu().is_some()),
        damaged.broken.iter().filter(|x| **x).count(),
        r0.contacts,
        difference(&ra, &rb),
    );
    Case {
        sparse,
        dense,
        spec,
        rule,
        damaged,
        scale,
    }
}

fn bench(c: &mut Criterion) {
    for size in SIZES {
        let cs = case(size);
        let g = load(1.01 * cs.scale);
        let mut grp = c.benchmark_group(format!("contacts_{size}"));
        grp.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));
        for (name, real) in [("sparse_lu", &cs.sparse), ("dense_lu", &cs.dense)] {
            grp.bench_function(format!("response/{name}"), |b| {
                let mut to = cs.damaged.clone();
                b.iter(|| {
                    black_box(
                        evaluate(real, &cs.spec, cs.rule.as_ref(), &g, &cs.damaged, &mut to)
                            .unwrap(),
                    )
                })
            });
            let mut to = cs.damaged.clone();
            evaluate(real, &cs.spec, cs.rule.as_ref(), &g, &cs.damaged, &mut to).unwrap();
            grp.bench_function(format!("stage/{name}"), |b| {
                let mut ws = real.workspace();
                b.iter(|| {
                    ws.forget_factorization();
                    black_box(condensation_in(
                        real,
                        &to.q,
                        &to.broken,
                        &to.interface,
                        &mut ws,
                    ))
                })
            });
        }
        grp.finish();
    }
}

fn report() {
    let ms = |id: String| median(&id).map(|x| x / 1e6);
    let f = |x: Option<f64>| x.map_or("—".into(), |x| format!("{x:.2}"));
    let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => format!("{:.2}×", b / a),
        _ => "—".into(),
    };
    println!(
        "\n| RVE | response, sparse LU (ms) | response, dense LU (ms) | dense / sparse | tangent + factorization + condensation, sparse (ms) | dense (ms) | dense / sparse |"
    );
    println!("|---|---|---|---|---|---|---|");
    for size in SIZES {
        let (rs, rd) = (
            ms(format!("contacts_{size}/response_sparse_lu")),
            ms(format!("contacts_{size}/response_dense_lu")),
        );
        let (ss, sd) = (
            ms(format!("contacts_{size}/stage_sparse_lu")),
            ms(format!("contacts_{size}/stage_dense_lu")),
        );
        println!(
            "| RVE_{size} | {} | {} | {} | {} | {} | {} |",
            f(rs),
            f(rd),
            ratio(rs, rd),
            f(ss),
            f(sd),
            ratio(ss, sd)
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    report();
}
