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
//! The same packing twice more: cohesionless (`granular_…`, RVE_15 and RVE_17: biaxial
//! compression from the unloaded state, every contact a Newton unknown of its own) and bonded
//! by interfaces (`interface_…`, RVE_15 and RVE_19: one load step on the softening branch,
//! seed ch. 5). And as periodic cells (`periodic_…`, RVE_11, 13, 19: bonds broken by a generic
//! load, then one response in compression with contacts), whose saddle-point systems take the
//! sparse LU with the ties eliminated (`micro_dem::statics::tied`) against the dense LU of the
//! whole saddle-point matrix.
//!
//! `cargo bench -p coupling --bench rve_contacts`

use coupling::rve::tangent::{condensation_in, micropolar_g};
use coupling::rve::{
    Boundary, Cohesion, Configuration, Realization, RveResponse, RveSpec, evaluate,
};
mod common;

use common::median;
use criterion::{Criterion, criterion_group};
use micro_dem::bond::interface::InterfaceParams;
use micro_dem::statics::Breaking;
use std::hint::black_box;
use std::time::Duration;

/// The beam-bonded sizes.
const SIZES: [u32; 5] = [13, 15, 17, 19, 25];
/// The granular sizes: at RVE_19 this compression from the unloaded state is not solved
/// (Newton stalls at a residual of 5e-3 after 30 iterations, relaxation too).
const GRANULAR_SIZES: [u32; 2] = [15, 17];
/// The interface-bonded sizes.
const INTERFACE_SIZES: [u32; 2] = [15, 19];
/// The periodic cells (their saddle-point systems: the tied sparse LU against the dense LU).
const PERIODIC_SIZES: [u32; 3] = [11, 13, 19];

fn load(scale: f64) -> [f64; 10] {
    micropolar_g(
        [[0.002 * scale, 0.0], [0.0, -0.006 * scale]],
        0.0,
        [0.0, 0.0],
    )
}

/// One measured response: from the state `from` to the kinematics `g`, by both paths.
struct Case {
    /// The criterion group, `{kind}_{size}`.
    group: String,
    sparse: Realization,
    dense: Realization,
    spec: RveSpec,
    rule: Option<Breaking>,
    from: Configuration,
    g: [f64; 10],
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

/// The beam breaking rule of `spec` (none for other cohesions).
fn rule_of(spec: &RveSpec) -> Option<Breaking> {
    match spec.cohesion {
        Cohesion::Beam { breaking, .. } => breaking,
        Cohesion::Interface { .. } | Cohesion::None => None,
    }
}

/// Both realizations of `spec` (seed 7), the linear response cache off so that every response
/// is a solve.
fn realizations(spec: &RveSpec) -> (Realization, Realization) {
    let mut sparse = Realization::build(spec, 7).unwrap();
    sparse.linear = None;
    let mut dense = Realization::build(spec, 7).unwrap();
    dense.linear = None;
    dense.use_dense_lu();
    (sparse, dense)
}

/// Solves the case by both paths once and prints what it measures.
fn announce(cs: &Case, state: &str) {
    let (mut a, mut b) = (cs.from.clone(), cs.from.clone());
    let ra = evaluate(
        &cs.sparse,
        &cs.spec,
        cs.rule.as_ref(),
        &cs.g,
        &cs.from,
        &mut a,
    )
    .unwrap();
    let rb = evaluate(
        &cs.dense,
        &cs.spec,
        cs.rule.as_ref(),
        &cs.g,
        &cs.from,
        &mut b,
    )
    .unwrap();
    eprintln!(
        "{}: {} particles, {} free DOFs (sparse LU: {}, tied: {}), {state}, {} contacts, {} Newton iterations; sparse against dense LU: T, M and tangent within {:.1e}",
        cs.group,
        cs.sparse.len(),
        cs.sparse.pres.free().len(),
        cs.sparse.pattern.as_ref().is_some_and(|p| p.lu().is_some()),
        cs.sparse.tied.is_some(),
        ra.contacts,
        ra.iterations,
        difference(&ra, &rb),
    );
}

/// The default scene's beam-bonded lattice, damaged (see the module doc).
fn beam_case(size: u32) -> Case {
    let spec = RveSpec {
        size,
        ..RveSpec::seed_beam()
    };
    let rule = rule_of(&spec);
    let (sparse, dense) = realizations(&spec);
    let v = Configuration::virgin(&sparse);
    // The smallest of the loads 1, 2, 3, … × H that breaks a twentieth of the bonds and sets
    // ten contacts in action.
    let nb = sparse.model.bonds().len();
    let (scale, damaged) = (1..=16)
        .map(|k| {
            let mut to = v.clone();
            let r = evaluate(&sparse, &spec, rule.as_ref(), &load(k as f64), &v, &mut to).unwrap();
            (k as f64, to, r)
        })
        .find(|(_, to, r)| 20 * to.broken.iter().filter(|x| **x).count() >= nb && r.contacts >= 10)
        .map(|(k, to, _)| (k, to))
        .expect("no load up to 16 H damages the RVE");
    let broken = damaged.broken.iter().filter(|x| **x).count();
    let cs = Case {
        group: format!("contacts_{size}"),
        sparse,
        dense,
        spec,
        rule,
        from: damaged,
        g: load(1.01 * scale),
    };
    announce(
        &cs,
        &format!("from {scale} H with {broken} of {nb} bonds broken"),
    );
    cs
}

/// A cohesionless RVE of the same packing under biaxial compression, from the unloaded state:
/// every response is a Newton solve on contacts alone (a granular FE² Gauss point).
fn granular_case(size: u32) -> Case {
    let spec = RveSpec {
        size,
        cohesion: Cohesion::None,
        ..RveSpec::seed_beam()
    };
    let (sparse, dense) = realizations(&spec);
    let cs = Case {
        group: format!("granular_{size}"),
        from: Configuration::virgin(&sparse),
        sparse,
        dense,
        spec,
        rule: None,
        g: micropolar_g([[-1e-4, 2e-5], [0.0, -1.5e-4]], 0.0, [0.0; 2]),
    };
    announce(&cs, "from the unloaded state");
    cs
}

/// The same packing bonded by interfaces (seed ch. 5), loaded along a generic direction in
/// steps of 5e-5 until an integration point has softened; the response is the next step's, on
/// the softening branch.
fn interface_case(size: u32) -> Case {
    let base = RveSpec::seed_beam();
    let spec = RveSpec {
        size,
        cohesion: Cohesion::Interface {
            params: InterfaceParams::seed_standard(),
            n_ip: 4,
        },
        ..base
    };
    let generic = |s: f64| {
        micropolar_g(
            [[s, 0.3 * s], [0.1 * s, 0.5 * s]],
            0.05 * s,
            [0.1 * s, -0.07 * s],
        )
    };
    let (sparse, dense) = realizations(&spec);
    let mut from = Configuration::virgin(&sparse);
    let mut s = 0.0;
    while from.interface.iter().all(|st| st.kappa == 0.0) {
        s += 5e-5;
        assert!(s < 0.02, "no softening");
        let mut to = from.clone();
        evaluate(&sparse, &spec, None, &generic(s), &from, &mut to).unwrap();
        from = to;
    }
    let softened = from.interface.iter().filter(|st| st.kappa > 0.0).count();
    let cs = Case {
        group: format!("interface_{size}"),
        sparse,
        dense,
        spec,
        rule: None,
        from,
        g: generic(s + 5e-5),
    };
    announce(
        &cs,
        &format!("from the state at {s:.2e} with {softened} integration points softened"),
    );
    cs
}

/// A periodic cell of the same lattice, its bonds broken by a generic load and then compressed
/// onto contacts; the response is the next one in compression (`micro_dem::statics::tied`
/// against the dense saddle-point LU).
fn periodic_case(size: u32) -> Case {
    let spec = RveSpec {
        size,
        boundary: Boundary::Periodic,
        ..RveSpec::seed_beam()
    };
    let rule = rule_of(&spec);
    let generic = |s: f64| {
        micropolar_g(
            [[s, 0.3 * s], [0.1 * s, -0.2 * s]],
            0.05 * s,
            [0.1 * s, -0.07 * s],
        )
    };
    let (sparse, dense) = realizations(&spec);
    assert!(sparse.tied.is_some(), "RVE_{size}: no tied sparse LU");
    let v = Configuration::virgin(&sparse);
    let mut broken = v.clone();
    evaluate(
        &sparse,
        &spec,
        rule.as_ref(),
        &generic(0.03),
        &v,
        &mut broken,
    )
    .unwrap();
    let mut from = broken.clone();
    evaluate(&sparse, &spec, None, &generic(-0.01), &broken, &mut from).unwrap();
    let nb = from.broken.iter().filter(|x| **x).count();
    let cs = Case {
        group: format!("periodic_{size}"),
        sparse,
        dense,
        spec,
        rule: None,
        from,
        g: generic(-0.0101),
    };
    announce(
        &cs,
        &format!(
            "{} images, from the damaged state ({nb} bonds broken) in compression",
            cs.sparse.images.len()
        ),
    );
    cs
}

fn cases() -> Vec<Case> {
    SIZES
        .into_iter()
        .map(beam_case)
        .chain(GRANULAR_SIZES.into_iter().map(granular_case))
        .chain(INTERFACE_SIZES.into_iter().map(interface_case))
        .chain(PERIODIC_SIZES.into_iter().map(periodic_case))
        .collect()
}

fn bench(c: &mut Criterion) {
    for cs in cases() {
        let mut grp = c.benchmark_group(&cs.group);
        grp.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));
        for (name, real) in [("sparse_lu", &cs.sparse), ("dense_lu", &cs.dense)] {
            grp.bench_function(format!("response/{name}"), |b| {
                let mut to = cs.from.clone();
                b.iter(|| {
                    black_box(
                        evaluate(real, &cs.spec, cs.rule.as_ref(), &cs.g, &cs.from, &mut to)
                            .unwrap(),
                    )
                })
            });
            let mut to = cs.from.clone();
            evaluate(real, &cs.spec, cs.rule.as_ref(), &cs.g, &cs.from, &mut to).unwrap();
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
        "\n| RVE | bonds | response, sparse LU (ms) | response, dense LU (ms) | dense / sparse | tangent + factorization + condensation, sparse (ms) | dense (ms) | dense / sparse |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let rows = SIZES
        .into_iter()
        .map(|k| ("contacts", "beams", k))
        .chain(GRANULAR_SIZES.into_iter().map(|k| ("granular", "none", k)))
        .chain(
            INTERFACE_SIZES
                .into_iter()
                .map(|k| ("interface", "interfaces", k)),
        )
        .chain(
            PERIODIC_SIZES
                .into_iter()
                .map(|k| ("periodic", "beams, periodic (tied)", k)),
        );
    for (group, bonds, size) in rows {
        let (rs, rd) = (
            ms(format!("{group}_{size}/response_sparse_lu")),
            ms(format!("{group}_{size}/response_dense_lu")),
        );
        let (ss, sd) = (
            ms(format!("{group}_{size}/stage_sparse_lu")),
            ms(format!("{group}_{size}/stage_dense_lu")),
        );
        println!(
            "| RVE_{size} | {bonds} | {} | {} | {} | {} | {} | {} |",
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
