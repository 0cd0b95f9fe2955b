//! `fedem rve SCENE.toml --H … [--phi …] [--kappa …] [--G …] [--json]`: one RVE probe.
//!
//! Builds the scene's RVE realization (seed `seed`), loads it from the unloaded, intact state
//! by the given macro kinematics in one increment (bonds breaking one event at a time) and
//! reports its response. With `--json` it prints one JSON object (DESIGN.md):
//! `T` ([[T11,T12],[T21,T22]]), `M` ([M1,M2]), `Q` (gradient order: `Q[i][j][k]` of (9.26)),
//! `tangent` (`∂Σ/∂g`, the generalized tangent over `coordinates`), `energy_density`,
//! `fluctuation_norm`, and the details `sigma`, `coordinates`, `tangent_6` (micropolar:
//! `∂(T11,T22,T12,T21,M1,M2)/∂(ε̄11,ε̄22,ε̄12,ε̄21,κ1,κ2)`), `broken_bonds`, `events`,
//! `contacts`, `particles`, `bonds`, `boundary_particles`, `volume`, `solver`, `iterations`,
//! `fallback`, `regularized`, `linear`, and `localization` (`acoustic_ratio`, the minimum over
//! the normals n of det Q(n)/det Q_intact(n) of the tangent's acoustic tensor,
//! `critical_normal_deg` and `band_angle_to_y_deg` of that normal; null where the intact RVE's
//! tangent is not strongly elliptic — `macro_fem::localization`).

use super::SceneArgs;
use crate::error::{FedemError, Result};
use crate::output::finite_json;
use crate::rve::material::{elastic_tangent, macro_tangent};
use crate::rve::tangent::reduce_micropolar;
use crate::rve::{Configuration, Order, Realization, RveSpec, SolverKind, evaluate};
use crate::scene::rve::RveScene;
use crate::scene::{self, Loaded};
use macro_fem::localization::scan;
use macro_fem::material::Formulation;
use serde_json::{Value, json};

/// The macro kinematics handed to one RVE.
#[derive(Debug, Clone, Default)]
pub struct RveArgs {
    pub scene: SceneArgs,
    /// Displacement gradient H = grad u, row-major h11,h12,h21,h22.
    pub h: [f64; 4],
    /// Microrotation φ̄.
    pub phi: f64,
    /// Curvature κ = grad φ.
    pub kappa: [f64; 2],
    /// Second gradient g111,g112,g122,g211,g212,g222.
    pub g: Option<[f64; 6]>,
    /// Print one JSON object on stdout.
    pub json: bool,
}

const MICROPOLAR_NAMES: [&str; 7] = ["H11", "H12", "H21", "H22", "phi", "kappa1", "kappa2"];
const GRADIENT_NAMES: [&str; 10] = [
    "H11", "H12", "H21", "H22", "G111", "G112", "G122", "G211", "G212", "G222",
];

/// The largest strain measure a probe may impose (see [`coordinates`]).
pub const MAX_PROBE_STRAIN: f64 = 1.0;

/// The generalized coordinates of the probe, or the input rule the arguments break.
///
/// Every measure of strain the kinematics impose on the RVE of radius R (the circle of
/// RVE_k, R = (k + 1)/2 · spacing, sect. 8.4.1) must stay below a strain of order one,
/// [`MAX_PROBE_STRAIN`]: |H_ij|, |φ̄|, |κ_j| R (the relative rotation across the RVE) and
/// |G_ijk| R (the strain G·X that u = ½ G:(X ⊗ X) adds at the boundary). Beyond it the
/// beams' small-strain (or co-rotational, moderate-rotation) kinematics mean nothing, and
/// huge values only overflow the stresses (H = 1e150 gave T ≈ 1e134, exit 0).
pub fn coordinates(args: &RveArgs, order: Order, radius: f64) -> Result<[f64; 10]> {
    let bad = |key: &str, rule: String| FedemError::input("<command line>", Some(key), rule);
    for (k, x) in args.h.iter().enumerate() {
        if !x.is_finite() {
            return Err(bad(
                "--H",
                format!("component {} is {x}: must be finite", k + 1),
            ));
        }
    }
    if !args.phi.is_finite() {
        return Err(bad("--phi", format!("is {}: must be finite", args.phi)));
    }
    if args.kappa.iter().any(|x| !x.is_finite()) {
        return Err(bad("--kappa", "every component must be finite".into()));
    }
    let limit = MAX_PROBE_STRAIN;
    let strain = |key: &str, what: &str, scale: f64, v: &[f64]| -> Result<()> {
        match v.iter().position(|x| (x * scale).abs() > limit) {
            Some(k) => Err(bad(
                key,
                format!(
                    "component {} is {}: {what} must be ≤ {limit} (a strain of order one; R = {} cm is the RVE's radius)",
                    k + 1,
                    crate::scene::validate::num(v[k]),
                    crate::scene::validate::num(radius)
                ),
            )),
            None => Ok(()),
        }
    };
    strain("--H", "|H_ij|", 1.0, &args.h)?;
    strain("--phi", "|φ̄| (rad)", 1.0, &[args.phi])?;
    strain("--kappa", "|κ_j| R", radius, &args.kappa)?;
    if let Some(gg) = &args.g
        && order == Order::Gradient
        && gg.iter().all(|x| x.is_finite())
    {
        strain("--G", "|G_ijk| R", radius, gg)?;
    }
    let mut g = [0.0; 10];
    g[..4].copy_from_slice(&args.h);
    match order {
        Order::Micropolar => {
            if args.g.is_some() {
                return Err(bad(
                    "--G",
                    "the scene's RVE has rve.order = \"micropolar\"; a second gradient needs rve.order = \"gradient\"".into(),
                ));
            }
            g[4] = args.phi;
            g[5] = args.kappa[0];
            g[6] = args.kappa[1];
        }
        Order::Gradient => {
            if args.phi != 0.0 || args.kappa != [0.0; 2] {
                return Err(bad(
                    if args.phi != 0.0 { "--phi" } else { "--kappa" },
                    "the scene's RVE has rve.order = \"gradient\" (no microrotation); use --H and --G, or rve.order = \"micropolar\"".into(),
                ));
            }
            let gg = args.g.unwrap_or([0.0; 6]);
            if gg.iter().any(|x| !x.is_finite()) {
                return Err(bad("--G", "every component must be finite".into()));
            }
            g[4..10].copy_from_slice(&gg);
        }
    }
    Ok(g)
}

/// Builds the realization of a scene's RVE, mapping a bad definition to exit 2.
pub fn realization(spec: &RveSpec, seed: u64, file: &str) -> Result<Realization> {
    Realization::build(spec, seed)
        .map_err(|e| FedemError::input(file, Some(&format!("rve.{}", e.key)), e.rule))
}

/// Loads one RVE by the given kinematics.
pub fn rve(args: &RveArgs) -> Result<()> {
    let src = args.scene.source(None)?;
    let loaded: Loaded<RveScene> = scene::load(&src, "rve")?;
    let sc = &loaded.scene;
    let spec = sc.rve.spec();
    let g = coordinates(
        args,
        spec.order,
        0.5 * (f64::from(spec.size) + 1.0) * spec.spacing,
    )?;
    let threads = sc.run.effective_threads();
    let real = realization(&spec, sc.seed, &loaded.name)?;
    let from = Configuration::virgin(&real);
    let mut to = from.clone();
    let rule = match spec.cohesion {
        crate::rve::Cohesion::Beam { breaking, .. } => breaking,
        crate::rve::Cohesion::Interface { .. } | crate::rve::Cohesion::None => None,
    };
    let resp = crate::output::with_threads(threads, || {
        evaluate(&real, &spec, rule.as_ref(), &g, &from, &mut to)
    })
    .map_err(|e| {
        FedemError::numerical(
            e.to_string(),
            format!("RVE of {} (seed {})", loaded.name, sc.seed),
            "the probe's single increment from the unloaded state",
        )
    })?;
    let m = spec.order.m();
    let names: &[&str] = match spec.order {
        Order::Micropolar => &MICROPOLAR_NAMES,
        Order::Gradient => &GRADIENT_NAMES,
    };
    let num = |x: f64, what: &str| finite_json(x, what);
    let mat = |v: &[f64], n: usize, what: &str| -> Result<Value> {
        let rows: Result<Vec<Value>> = (0..n)
            .map(|i| {
                let r: Result<Vec<Value>> = (0..n).map(|j| num(v[i * n + j], what)).collect();
                r.map(Value::Array)
            })
            .collect();
        rows.map(Value::Array)
    };
    let mut out = serde_json::Map::new();
    out.insert(
        "T".into(),
        json!([
            [num(resp.t[0][0], "T")?, num(resp.t[0][1], "T")?],
            [num(resp.t[1][0], "T")?, num(resp.t[1][1], "T")?]
        ]),
    );
    out.insert(
        "M".into(),
        json!([num(resp.m[0], "M")?, num(resp.m[1], "M")?]),
    );
    if let Some(q) = resp.q {
        let mut qv = Vec::new();
        for qi in &q {
            let mut rows = Vec::new();
            for qij in qi {
                rows.push(json!([num(qij[0], "Q")?, num(qij[1], "Q")?]));
            }
            qv.push(Value::Array(rows));
        }
        out.insert("Q".into(), Value::Array(qv));
    }
    out.insert("tangent".into(), mat(&resp.tangent, m, "tangent")?);
    out.insert("coordinates".into(), json!(names));
    out.insert(
        "sigma".into(),
        Value::Array(
            resp.sigma
                .iter()
                .map(|x| num(*x, "sigma"))
                .collect::<Result<_>>()?,
        ),
    );
    if spec.order == Order::Micropolar {
        let (_, c6) = reduce_micropolar(&resp.sigma, &resp.tangent);
        out.insert("tangent_6".into(), mat(&c6, 6, "tangent_6")?);
    }
    out.insert(
        "energy_density".into(),
        num(resp.energy_density, "energy_density")?,
    );
    out.insert(
        "fluctuation_norm".into(),
        num(resp.fluctuation_norm, "fluctuation_norm")?,
    );
    // The localization indicator of the tangent against the intact RVE's (null where the
    // intact one is regularized or not strongly elliptic).
    let formulation = match spec.order {
        Order::Micropolar => Formulation::Micropolar,
        Order::Gradient => Formulation::Gradient,
    };
    let loc = elastic_tangent(&real, &spec).and_then(|reference| {
        scan(
            formulation,
            &macro_tangent(spec.order, &resp).0,
            &reference.0,
        )
        .ok()
    });
    out.insert(
        "localization".into(),
        match loc {
            Some(l) => json!({
                "acoustic_ratio": num(l.ratio, "localization.acoustic_ratio")?,
                "critical_normal_deg": num(l.normal_deg, "localization.critical_normal_deg")?,
                "band_angle_to_y_deg": num(l.band_angle_to_y_deg(), "localization.band_angle_to_y_deg")?,
            }),
            None => Value::Null,
        },
    );
    out.insert("broken_bonds".into(), json!(resp.broken_total));
    // Through the finite check like every other number (`json!` writes NaN/∞ as null).
    let events: Result<Vec<Value>> = resp
        .events
        .iter()
        .enumerate()
        .map(|(k, e)| {
            Ok(json!({
                "bond": e.bond,
                "p": num(e.p, &format!("events[{k}].p"))?,
                "eps": num(e.eps, &format!("events[{k}].eps"))?,
                "theta": num(e.theta, &format!("events[{k}].theta"))?,
            }))
        })
        .collect();
    out.insert("events".into(), Value::Array(events?));
    out.insert("contacts".into(), json!(resp.contacts));
    out.insert("particles".into(), json!(real.n_members()));
    out.insert("images".into(), json!(real.images.len()));
    out.insert("bonds".into(), json!(real.model.n_bonds()));
    out.insert("boundary_particles".into(), json!(real.boundary.len()));
    out.insert("volume".into(), num(real.volume, "volume")?);
    out.insert("order".into(), json!(spec.order.name()));
    out.insert(
        "solver".into(),
        json!(match spec.solver.kind {
            SolverKind::Implicit => "implicit",
            SolverKind::Relax => "relax",
        }),
    );
    out.insert("iterations".into(), json!(resp.iterations));
    out.insert("fallback".into(), json!(resp.fallback));
    out.insert("regularized".into(), json!(resp.regularized));
    out.insert("linear".into(), json!(resp.linear));
    out.insert("seed".into(), json!(sc.seed));
    if args.json {
        println!("{}", Value::Object(out));
    } else {
        println!(
            "RVE_{} of {} (seed {}): {} particles, {} bonds, {} on the boundary, V = {:.6} cm²",
            spec.size,
            loaded.name,
            sc.seed,
            real.n_members(),
            real.model.n_bonds(),
            real.boundary.len(),
            real.volume
        );
        println!(
            "  T = [[{:.6e}, {:.6e}], [{:.6e}, {:.6e}]] kN/cm²",
            resp.t[0][0], resp.t[0][1], resp.t[1][0], resp.t[1][1]
        );
        match resp.q {
            None => println!("  M = [{:.6e}, {:.6e}] kN/cm", resp.m[0], resp.m[1]),
            Some(q) => println!("  Q = {q:?} kN/cm"),
        }
        println!(
            "  energy density {:.6e} kN/cm, fluctuation (RMS) {:.3e} cm, {} bonds broken, {} contacts, {} iterations{}",
            resp.energy_density,
            resp.fluctuation_norm,
            resp.broken_total,
            resp.contacts,
            resp.iterations,
            if resp.fallback {
                " (Newton stalled: dynamic relaxation)"
            } else {
                ""
            }
        );
        println!("  tangent ∂Σ/∂g over ({}):", names.join(", "));
        for i in 0..m {
            let row: Vec<String> = (0..m)
                .map(|j| format!("{:12.5e}", resp.tangent[i * m + j]))
                .collect();
            println!("    {}", row.join(" "));
        }
    }
    Ok(())
}
