//! calibration.json and the PNG report of the fits.
//!
//! calibration.json (units kN, cm; the DESIGN.md convention is restated in the file):
//!
//! ```json
//! { "fedem_version": "…", "convention": "…", "units": {…},
//!   "method": "shear_layer",                      // whose constants are the calibrated law
//!   "lambda": {"value": …, "lo": …, "hi": …}, "mu": …, "mu_c": …, "D": …,
//!   "l_b": …, "N": …, "c": …, "l_c": …,         // l_c and c are null when μ_c = 0
//!   "rve": {"generator": …, "seed": …, "size": …, "particle_size": …, …},
//!   "methods": {"probes": {…same keys, "uncertainty", "notes", "wall_s"…}, …},
//!   "agreement": [ {"quantity": "mu", "a": "probes", "b": "size_effect", "overlap": true}, … ] }
//! ```
//!
//! An interval is `{"value", "lo", "hi"}` (95 %); a quantity a method does not measure, or an
//! undefined length (c, l_c for μ_c = 0), has `"value": null`; a value without an identified
//! interval has `"lo": null, "hi": null`.

use super::fit::Interval;
use super::{Estimates, Method, QUANTITIES, overlap};
use crate::error::{FedemError, Result};
use meshes::plot::{LinePlot, Series};
use serde_json::{Map, Value, json};
use std::path::Path;

fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn opt(x: Option<f64>) -> Value {
    x.map_or(Value::Null, num)
}

/// `{"value", "lo", "hi"}` of an interval (null where not finite or not identified).
pub fn interval_json(i: &Interval) -> Value {
    if !i.value.is_finite() {
        return json!({"value": Value::Null, "lo": Value::Null, "hi": Value::Null});
    }
    json!({"value": num(i.value), "lo": opt(i.lo), "hi": opt(i.hi)})
}

/// The quantities of one method as a JSON object (QUANTITIES order, key "D" for D).
pub fn constants_json(e: &Estimates) -> Map<String, Value> {
    let mut m = Map::new();
    for (k, q) in QUANTITIES.iter().enumerate() {
        m.insert((*q).to_string(), interval_json(&e.values[k]));
    }
    m
}

/// One method's section: constants, uncertainty, notes, wall time and its data.
pub fn method_json(e: &Estimates, wall_s: f64, data: Value) -> Value {
    let mut m = constants_json(e);
    m.insert("description".into(), json!(e.method.description()));
    m.insert("uncertainty".into(), json!(e.uncertainty));
    m.insert("notes".into(), json!(e.notes));
    m.insert("wall_s".into(), num(wall_s));
    m.insert("data".into(), data);
    Value::Object(m)
}

/// Pairwise interval overlaps of μ, μ_c, D, l_b and λ between the methods.
pub fn agreement(results: &[&Estimates]) -> Vec<Value> {
    let mut out = Vec::new();
    for q in ["lambda", "mu", "mu_c", "D", "l_b"] {
        for a in 0..results.len() {
            for b in a + 1..results.len() {
                let (ia, ib) = (results[a].get(q), results[b].get(q));
                if !(ia.value.is_finite() && ib.value.is_finite()) {
                    continue;
                }
                out.push(json!({
                    "quantity": q,
                    "a": results[a].method.name(),
                    "b": results[b].method.name(),
                    "a_value": num(ia.value),
                    "b_value": num(ib.value),
                    "ratio": num(ia.value / ib.value),
                    "overlap": overlap(&ia, &ib),
                }));
            }
        }
    }
    out
}

fn plot_err(e: meshes::plot::PlotError) -> FedemError {
    FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    }
}

/// Writes a line plot.
pub fn write_plot(plot: &LinePlot, path: &Path) -> Result<()> {
    plot.write(path, (900, 600)).map_err(plot_err)
}

/// The side-by-side comparison: for each of μ, μ_c, D (normalized by the primary method's
/// value) every method's value and 95 % interval as a vertical bar at x = method index.
pub fn comparison_plot(results: &[&Estimates], primary: Method, path: &Path) -> Result<()> {
    let Some(p) = results.iter().find(|e| e.method == primary) else {
        return Ok(());
    };
    let mut series = Vec::new();
    for (qi, q) in ["mu", "mu_c", "D", "lambda"].iter().enumerate() {
        let r = p.get(q).value;
        if !(r.is_finite() && r != 0.0) {
            continue;
        }
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for (mi, e) in results.iter().enumerate() {
            let i = e.get(q);
            if !i.value.is_finite() {
                continue;
            }
            let x = mi as f64 + 0.15 * qi as f64;
            xs.push(x);
            ys.push(i.value / r);
            if let (Some(lo), Some(hi)) = (i.lo, i.hi) {
                series.push(Series {
                    name: String::new(),
                    x: vec![x, x],
                    y: vec![lo / r, hi / r],
                    points: false,
                });
            }
        }
        series.push(Series::points(
            &format!("{q} / {q}[{}]", primary.name()),
            &xs,
            &ys,
        ));
    }
    let names: Vec<&str> = results.iter().map(|e| e.method.name()).collect();
    write_plot(
        &LinePlot {
            title: "calibrated moduli by method (95 % intervals)".into(),
            x_label: format!("method: {}", names.join(", ")),
            y_label: format!("value / value of {}", primary.name()),
            series,
            log_x: false,
            log_y: false,
        },
        path,
    )
}

/// The linear micropolar law (λ, μ, μ_c, D) of a calibration.json (its top-level constants,
/// those of the primary method), checked admissible: μ > 0, λ + μ > 0, μ_c ≥ 0, D ≥ 0, and
/// 3λ + 2μ > 0 so that it has engineering constants E > 0, −1 < ν < ½ (plane strain). The error
/// names the key and the rule.
pub fn read_law(path: &Path) -> std::result::Result<[f64; 4], (String, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        (
            String::new(),
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    let v: Value = serde_json::from_str(&text).map_err(|e| {
        (
            String::new(),
            format!("{} is not JSON: {e}", path.display()),
        )
    })?;
    let mut m = [0.0; 4];
    for (i, k) in ["lambda", "mu", "mu_c", "D"].iter().enumerate() {
        m[i] = v[*k]["value"].as_f64().ok_or_else(|| {
            (
                (*k).to_string(),
                format!(
                    "{}: `{k}.value` must be a number (a calibration.json of `fedem calibrate`)",
                    path.display()
                ),
            )
        })?;
    }
    let [l, mu, mc, d] = m;
    let ok = mu > 0.0 && l + mu > 0.0 && mc >= 0.0 && d >= 0.0 && 3.0 * l + 2.0 * mu > 0.0;
    if !ok || m.iter().any(|x| !x.is_finite()) {
        return Err((
            "lambda".into(),
            format!(
                "{}: (λ, μ, μ_c, D) = {m:?} is not an admissible law (μ > 0, λ + μ > 0, 3λ + 2μ > 0, μ_c ≥ 0, D ≥ 0)",
                path.display()
            ),
        ));
    }
    Ok(m)
}

/// Plane-strain engineering constants (E, ν, N, l_b) of (λ, μ, μ_c, D), the inverse of
/// `MicropolarConstants::from_engineering`: E = μ(3λ + 2μ)/(λ + μ), ν = λ/(2(λ + μ)).
pub fn engineering(m: &[f64; 4]) -> [f64; 4] {
    let [l, mu, mc, d] = *m;
    [
        mu * (3.0 * l + 2.0 * mu) / (l + mu),
        l / (2.0 * (l + mu)),
        (mc / (mu + mc)).sqrt(),
        (d / (4.0 * mu)).sqrt(),
    ]
}

/// The anisotropic law of a calibration.json: its `tangent_6.C` (36 numbers, row-major), the
/// probes' mean condensed tangent. The error names the key and the rule.
pub fn read_tangent(path: &Path) -> std::result::Result<[f64; 36], (String, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        (
            String::new(),
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    let v: Value = serde_json::from_str(&text).map_err(|e| {
        (
            String::new(),
            format!("{} is not JSON: {e}", path.display()),
        )
    })?;
    let c: Vec<f64> = serde_json::from_value(v["tangent_6"]["C"].clone()).map_err(|_| {
        (
            "tangent_6".to_string(),
            format!(
                "{} has no `tangent_6.C` (36 numbers): run `fedem calibrate` with the \"probes\" method",
                path.display()
            ),
        )
    })?;
    let ok = c.len() == 36 && c.iter().all(|x| x.is_finite()) && (0..6).all(|i| c[i * 7] > 0.0);
    if !ok {
        return Err((
            "tangent_6".into(),
            format!(
                "{}: `tangent_6.C` must be 36 finite numbers with a positive diagonal",
                path.display()
            ),
        ));
    }
    let mut out = [0.0; 36];
    out.copy_from_slice(&c);
    Ok(out)
}
