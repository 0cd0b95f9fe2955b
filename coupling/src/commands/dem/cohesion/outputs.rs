//! What a cohesive DEM run writes besides the response curve: bond statistics (fig. 4.2),
//! broken-bond maps (sect. 4.5: midpoints of broken beams; fig. 7.2 (b): eliminated
//! interfaces as edges; figs. 5.10, 7.3: interface softening ⟨κ⟩ as colour) as PNG and VTK,
//! rosettes of the bond directions with their fabric-tensor approximations (figs. 6.9–6.11),
//! the histogram of distances between consecutive failures with the fitted correlation law
//! (figs. 6.12–6.13), and the phases and bond classes of a microstructure (fig. 7.1).

use super::super::output::write_csv;
use crate::error::{FedemError, Result};
use crate::output::{OutDir, finite_json};
use meshes::plot::{LinePlot, MapPlot, PolarPlot, Series as PlotSeries};
use meshes::vtk::{CellType, Field, Grid, Series};
use micro_dem::bond::network::{BondNetwork, BondStatistics};
use micro_dem::damage::correlation::{CorrelationFit, distance_histogram, fit_correlation};
use micro_dem::damage::fabric::{ApproxOrder, FirstKind, rosette};
use micro_dem::generate::Tessellation;
use micro_dem::generate::microstructure::{BondClass, Microstructure, Phase};
use micro_dem::geometry::Vec2;
use serde_json::{Map, Value, json};

fn io(path: &std::path::Path, e: impl std::fmt::Display) -> FedemError {
    FedemError::io(path, std::io::Error::other(e.to_string()))
}

use super::super::json_f as put;

/// A failed bond: which, when, and where it is drawn.
#[derive(Debug, Clone, Copy)]
pub struct Event {
    pub bond: usize,
    pub step: u64,
    pub time: f64,
}

/// Bond statistics (sect. 4.2, fig. 4.2): CSV of the distributions, PNG polar plot of the
/// orientation distribution normalized to its average and PNG of the length and height
/// densities; returns the summary numbers.
pub fn bond_statistics(out: &OutDir, net: &BondNetwork, png: bool) -> Result<Value> {
    let st: BondStatistics = net.statistics(30, 72);
    let mid = |e: &[f64]| -> Vec<f64> { e.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect() };
    let (lx, hx) = (
        mid(&st.length_histogram.edges),
        mid(&st.height_histogram.edges),
    );
    write_csv(
        out,
        "bond_lengths.csv",
        &["l_b_cm", "density_l_b", "h_b_cm", "density_h_b"],
        &[
            &lx,
            &st.length_histogram.density,
            &hx,
            &st.height_histogram.density,
        ],
    )?;
    write_csv(
        out,
        "bond_orientation.csv",
        &["angle_rad", "count_over_mean"],
        &[&st.orientation_theta, &st.orientation],
    )?;
    if png && !net.is_empty() {
        let ones = vec![1.0; st.orientation_theta.len()];
        let p = PolarPlot {
            title: format!("Bond orientation / average ({} bonds, fig. 4.2)", st.bonds),
            curves: vec![
                (
                    "measured".into(),
                    st.orientation_theta.clone(),
                    st.orientation.clone(),
                ),
                ("isotropic".into(), st.orientation_theta.clone(), ones),
            ],
        };
        let path = out.file("bond_orientation.png");
        p.write(&path, 700).map_err(|e| io(&path, e))?;
        let p = LinePlot {
            title: "Bond length l_b and height h_b (sect. 4.2)".into(),
            x_label: "cm".into(),
            y_label: "probability density (1/cm)".into(),
            series: vec![
                PlotSeries::line("l_b", &lx, &st.length_histogram.density),
                PlotSeries::line("h_b", &hx, &st.height_histogram.density),
            ],
            ..Default::default()
        };
        let path = out.file("bond_lengths.png");
        p.write(&path, (800, 550)).map_err(|e| io(&path, e))?;
    }
    let mut m = Map::new();
    m.insert("bonds".into(), json!(st.bonds));
    put(&mut m, "mean_coordination", st.mean_coordination)?;
    for (name, s) in [
        ("length", st.length),
        ("height", st.height),
        ("height_over_length", st.height_over_length),
    ] {
        let mut x = Map::new();
        put(&mut x, "mean", s.mean)?;
        put(&mut x, "std", s.std)?;
        put(&mut x, "min", s.min)?;
        put(&mut x, "max", s.max)?;
        m.insert(name.into(), Value::Object(x));
    }
    let mut coord = Map::new();
    for (k, c) in st.coordination.iter().enumerate() {
        if *c > 0 {
            coord.insert(k.to_string(), json!(c));
        }
    }
    m.insert("coordination".into(), Value::Object(coord));
    Ok(Value::Object(m))
}

/// The fabric tensors of the directions `angles` (rad) as JSON: N (first kind), F (second),
/// D (third) to fourth order and the Fourier coefficients (6.8).
pub fn fabric_json(angles: &[f64]) -> Result<Value> {
    let Ok(n) = FirstKind::from_angles(angles, None) else {
        return Ok(Value::Null);
    };
    let f = n.second_kind();
    let d = n.third_kind();
    let four = d.fourier();
    let mut m = Map::new();
    m.insert("count".into(), json!(angles.len()));
    let mut put_t = |key: &str, v: Vec<f64>| -> Result<()> {
        let vals: Result<Vec<Value>> = v.iter().map(|x| finite_json(*x, key)).collect();
        m.insert(key.into(), Value::Array(vals?));
        Ok(())
    };
    put_t(
        "N2_11_12_22",
        vec![n.n2[(0, 0)], n.n2[(0, 1)], n.n2[(1, 1)]],
    )?;
    put_t("N4_1111_1112_1122_1222_2222", n.n4.0.to_vec())?;
    put_t(
        "F2_11_12_22",
        vec![f.f2[(0, 0)], f.f2[(0, 1)], f.f2[(1, 1)]],
    )?;
    put_t("F4_1111_1112_1122_1222_2222", f.f4.0.to_vec())?;
    put_t(
        "D2_11_12_22",
        vec![d.d2[(0, 0)], d.d2[(0, 1)], d.d2[(1, 1)]],
    )?;
    put_t("D4_1111_1112_1122_1222_2222", d.d4.0.to_vec())?;
    put_t(
        "fourier_a2_b2_a4_b4",
        vec![four.a2, four.b2, four.a4, four.b4],
    )?;
    Ok(Value::Object(m))
}

/// Fraction of the directions within ±45° of the horizontal (bonds are axes: φ and φ + π).
pub fn fraction_horizontal(angles: &[f64]) -> f64 {
    if angles.is_empty() {
        return 0.0;
    }
    let h = angles
        .iter()
        .filter(|a| a.cos().abs() >= std::f64::consts::FRAC_1_SQRT_2)
        .count();
    h as f64 / angles.len() as f64
}

/// Rosettes (figs. 6.9–6.11): `stages` = (label, angles of the bonds failed up to it);
/// `rosettes.csv` always, the PNGs if `png`:
///
/// * `rosette_stages.png` (fig. 6.9): all bonds (the limiting fracture distribution) and the
///   failed bonds of each stage, all normalized by the total number of bonds, so the inner
///   curves show the fraction failed per direction;
/// * `rosette_limit.png` (fig. 6.10): all bonds with the 0th, 2nd and 4th order
///   approximations (6.7);
/// * `rosette_<label>.png` (fig. 6.11 (b)) for the stage `approx_stage`: its failed bonds
///   with the three approximations.
pub fn rosettes(
    out: &OutDir,
    all: &[f64],
    stages: &[(String, Vec<f64>)],
    approx_stage: Option<&str>,
    bins: usize,
    png: bool,
) -> Result<()> {
    if all.is_empty() {
        return Ok(());
    }
    let n_all = all.len() as f64;
    let measured = |a: &[f64], scale: f64| -> Option<(Vec<f64>, Vec<f64>)> {
        let r = rosette(a, None, bins).ok()?;
        Some((r.theta, r.r.iter().map(|x| x * scale).collect()))
    };
    let mut curves = Vec::new();
    if let Some((t, r)) = measured(all, 1.0) {
        curves.push(("all bonds".to_string(), t, r));
    }
    let mut th_rows: Vec<Vec<f64>> = Vec::new();
    let mut labels = vec!["angle_rad".to_string(), "all".to_string()];
    if let Some((t, r)) = measured(all, 1.0) {
        th_rows.push(t);
        th_rows.push(r);
    }
    for (label, a) in stages {
        if let Some((t, r)) = measured(a, a.len() as f64 / n_all) {
            curves.push((format!("failed at {label} ({})", a.len()), t, r.clone()));
            th_rows.push(r);
            labels.push(format!("failed_{label}"));
        }
    }
    let cols: Vec<&[f64]> = th_rows.iter().map(|v| v.as_slice()).collect();
    let lab: Vec<&str> = labels.iter().map(|s| s.as_str()).collect();
    write_csv(out, "rosettes.csv", &lab[..cols.len()], &cols)?;
    if !png {
        return Ok(());
    }
    let p = PolarPlot {
        title: "Failed-bond rosettes, normalized by all bonds (fig. 6.9)".into(),
        curves,
    };
    let path = out.file("rosette_stages.png");
    p.write(&path, 800).map_err(|e| io(&path, e))?;
    approximations(
        out,
        "rosette_limit.png",
        "All bonds: approximations (fig. 6.10)",
        all,
        bins,
    )?;
    if let Some(label) = approx_stage
        && let Some((_, a)) = stages.iter().find(|(l, _)| l == label)
        && a.len() >= 2
    {
        approximations(
            out,
            &format!("rosette_{label}.png"),
            &format!("Failed bonds at stage {label}: approximations (fig. 6.11 (b))"),
            a,
            bins,
        )?;
    }
    Ok(())
}

fn approximations(out: &OutDir, name: &str, title: &str, a: &[f64], bins: usize) -> Result<()> {
    let (Ok(r), Ok(n)) = (rosette(a, None, bins), FirstKind::from_angles(a, None)) else {
        return Ok(());
    };
    let four = n.third_kind().fourier();
    let mut curves = vec![("measured".to_string(), r.theta, r.r)];
    for (label, order) in [
        ("0th order", ApproxOrder::Zeroth),
        ("2nd order", ApproxOrder::Second),
        ("4th order", ApproxOrder::Fourth),
    ] {
        let c = four.polar_curve(order, 180);
        curves.push((label.to_string(), c.theta, c.r));
    }
    let p = PolarPlot {
        title: title.to_string(),
        curves,
    };
    let path = out.file(name);
    p.write(&path, 800).map_err(|e| io(&path, e))
}

/// The defect correlation length (sect. 6.4): distances between consecutive failures (time
/// order; bond order within a step) at the bonds' reference midpoints, their histogram on
/// [d_min, L/2] with the maximum-likelihood fit of (6.12) (DESIGN.md normalization), CSV and
/// PNG; returns τ, ξ_d and the fit statistics (or why there is no fit).
pub fn correlation(
    out: &OutDir,
    net: &BondNetwork,
    events: &[Event],
    d_min: f64,
    system_length: f64,
    bins: usize,
    png: bool,
) -> Result<Value> {
    let pos: Vec<Vec2> = events.iter().map(|e| net.bond(e.bond).midpoint()).collect();
    let d: Vec<f64> = pos.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let mut m = Map::new();
    m.insert("distances".into(), json!(d.len()));
    put(&mut m, "d_min", d_min)?;
    put(&mut m, "system_length", system_length)?;
    let h = distance_histogram(&d, d_min, system_length, bins);
    let mid: Vec<f64> = h.edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    let fit: Option<CorrelationFit> = match fit_correlation(&d, d_min, system_length) {
        Ok(f) => Some(f),
        Err(e) => {
            m.insert("fit".into(), json!(format!("no fit: {e}")));
            None
        }
    };
    let model: Vec<f64> = match &fit {
        Some(f) => mid.iter().map(|&x| f.law.density(x)).collect(),
        None => vec![0.0; mid.len()],
    };
    write_csv(
        out,
        "correlation.csv",
        &["distance_cm", "density", "fitted_density"],
        &[&mid, &h.density, &model],
    )?;
    if let Some(f) = &fit {
        put(&mut m, "tau", f.law.tau)?;
        put(&mut m, "xi_d", f.law.xi)?;
        put(&mut m, "likelihood_ratio", f.likelihood_ratio)?;
        m.insert("used".into(), json!(f.used));
        m.insert("excluded".into(), json!(f.excluded));
    }
    if png && !d.is_empty() {
        let mut series = vec![PlotSeries::points("measured", &mid, &h.density)];
        if let Some(f) = &fit {
            let xs: Vec<f64> = (0..=200)
                .map(|k| d_min + (0.5 * system_length - d_min) * k as f64 / 200.0)
                .collect();
            let ys: Vec<f64> = xs.iter().map(|&x| f.law.density(x)).collect();
            series.push(PlotSeries::line(
                &format!("(6.12): τ = {:.3}, ξ_d = {:.2} cm", f.law.tau, f.law.xi),
                &xs,
                &ys,
            ));
        }
        let p = LinePlot {
            title: "Distances of consecutive failures (fig. 6.13 (a))".into(),
            x_label: "d_{i,i+1} (cm)".into(),
            y_label: "h(d) (1/cm)".into(),
            series,
            ..Default::default()
        };
        let path = out.file("correlation.png");
        p.write(&path, (800, 550)).map_err(|e| io(&path, e))?;
    }
    Ok(Value::Object(m))
}

/// The specimen outline as map segments.
fn outline_segments(outline: &[Vec2]) -> Vec<meshes::plot::Segment> {
    (0..outline.len())
        .map(|k| {
            let a = outline[k];
            let b = outline[(k + 1) % outline.len()];
            ([a.x, a.y], [b.x, b.y], None, 1)
        })
        .collect()
}

/// Broken beams (sect. 4.5): their reference midpoints inside the initial specimen outline,
/// coloured by the time of breaking.
pub fn broken_beams_png(
    out: &OutDir,
    name: &str,
    title: &str,
    net: &BondNetwork,
    events: &[Event],
    outline: &[Vec2],
) -> Result<()> {
    let points = events
        .iter()
        .map(|e| {
            let p = net.bond(e.bond).midpoint();
            ([p.x, p.y], Some(e.time), 3)
        })
        .collect();
    let m = MapPlot {
        title: title.to_string(),
        segments: outline_segments(outline),
        points,
        value_label: "t of failure (s)".into(),
        ..Default::default()
    };
    let path = out.file(name);
    m.write(&path, 800).map_err(|e| io(&path, e))
}

/// Eliminated interfaces (fig. 7.2 (b)): the reference edges of the detached bonds, coloured
/// by the time of detachment, inside the specimen outline.
pub fn eliminated_interfaces_png(
    out: &OutDir,
    name: &str,
    title: &str,
    net: &BondNetwork,
    events: &[Event],
    outline: &[Vec2],
) -> Result<()> {
    let mut segments = outline_segments(outline);
    segments.extend(events.iter().map(|e| {
        let b = net.bond(e.bond);
        (
            [b.edge[0].x, b.edge[0].y],
            [b.edge[1].x, b.edge[1].y],
            Some(e.time),
            2,
        )
    }));
    let m = MapPlot {
        title: title.to_string(),
        segments,
        value_label: "t of detachment (s)".into(),
        ..Default::default()
    };
    let path = out.file(name);
    m.write(&path, 800).map_err(|e| io(&path, e))
}

/// Intact bonds as lines between the current centres coloured by `value` (⟨κ⟩ for interfaces,
/// figs. 5.10, 7.3; the failure measure p of (4.3) for beams), over the particles in grey.
#[allow(clippy::too_many_arguments)]
pub fn bond_value_png(
    out: &OutDir,
    name: &str,
    title: &str,
    label: &str,
    net: &BondNetwork,
    intact: &[bool],
    value: &[f64],
    centres: (&[f64], &[f64]),
    polygons: &[Vec<Vec2>],
    range: (f64, f64),
) -> Result<()> {
    let (x, y) = centres;
    let segments = net
        .bonds()
        .iter()
        .enumerate()
        .filter(|(k, _)| intact[*k])
        .map(|(k, b)| ([x[b.i], y[b.i]], [x[b.j], y[b.j]], Some(value[k]), 1))
        .collect();
    let polys = polygons
        .iter()
        .map(|p| (p.iter().map(|v| [v.x, v.y]).collect(), None))
        .collect();
    let m = MapPlot {
        title: title.to_string(),
        polygons: polys,
        segments,
        range: Some(range),
        value_label: label.to_string(),
        ..Default::default()
    };
    let path = out.file(name);
    m.write(&path, 900).map_err(|e| io(&path, e))
}

/// The phases of a microstructure (fig. 7.1 (a)) and the classes of its bonds (fig. 7.1 (b)).
pub fn microstructure_pngs(
    out: &OutDir,
    tess: &Tessellation,
    micro: &Microstructure,
    net: &BondNetwork,
    classes: &[BondClass],
) -> Result<()> {
    let polygons: Vec<(Vec<[f64; 2]>, Option<f64>)> = tess
        .cells
        .iter()
        .zip(&micro.phase)
        .map(|(c, p)| {
            (
                c.vertices().iter().map(|v| [v.x, v.y]).collect(),
                Some(if *p == Phase::Aggregate { 1.0 } else { 0.0 }),
            )
        })
        .collect();
    let m = MapPlot {
        title: format!(
            "Phases: {} aggregate / {} matrix particles, fraction {:.3} (fig. 7.1 (a))",
            micro.aggregate_particles(),
            micro.phase.len() - micro.aggregate_particles(),
            micro.fraction
        ),
        polygons,
        range: Some((0.0, 1.0)),
        value_label: "0 matrix, 1 aggregate".into(),
        ..Default::default()
    };
    let path = out.file("microstructure_phases.png");
    m.write(&path, 900).map_err(|e| io(&path, e))?;
    let polys = tess
        .cells
        .iter()
        .map(|c| (c.vertices().iter().map(|v| [v.x, v.y]).collect(), None))
        .collect();
    let segments = net
        .bonds()
        .iter()
        .zip(classes)
        .map(|(b, c)| {
            (
                [b.x_i.x, b.x_i.y],
                [b.x_j.x, b.x_j.y],
                Some(c.code() as f64),
                2,
            )
        })
        .collect();
    let m = MapPlot {
        title: "Bond classes (fig. 7.1 (b))".into(),
        polygons: polys,
        segments,
        range: Some((0.0, 2.0)),
        value_label: "0 matrix, 1 layer, 2 aggregate".into(),
        ..Default::default()
    };
    let path = out.file("microstructure_bonds.png");
    m.write(&path, 900).map_err(|e| io(&path, e))
}

/// The bond network of the current state as a VTK grid: one line per bond between the
/// current centres, cell data `intact`, `value` (⟨κ⟩ or p), `normal_force`, `class`.
pub fn bonds_grid(
    net: &BondNetwork,
    centres: (&[f64], &[f64]),
    intact: &[bool],
    value: &[f64],
    normal_force: &[f64],
    classes: Option<&[BondClass]>,
) -> Grid {
    let (x, y) = centres;
    let mut g = Grid::default();
    for b in net.bonds() {
        let p = g.points.len();
        g.points.push([x[b.i], y[b.i]]);
        g.points.push([x[b.j], y[b.j]]);
        g.cells.push((CellType::Line, vec![p, p + 1]));
    }
    g.cell_data = vec![
        Field::scalar(
            "intact",
            intact.iter().map(|&a| if a { 1.0 } else { 0.0 }).collect(),
        ),
        Field::scalar("value", value.to_vec()),
        Field::scalar("normal_force", normal_force.to_vec()),
        Field::scalar(
            "class",
            (0..net.len())
                .map(|k| classes.map_or(0.0, |c| c[k].code() as f64))
                .collect(),
        ),
    ];
    g
}

/// The failed bonds as one VTK grid: beams as vertices at their reference midpoints,
/// interfaces as their reference edges; cell data step, time, angle of the bond direction.
pub fn broken_vtu(out: &OutDir, net: &BondNetwork, events: &[Event], edges: bool) -> Result<()> {
    let mut g = Grid::default();
    let (mut step, mut time, mut angle) = (Vec::new(), Vec::new(), Vec::new());
    for e in events {
        let b = net.bond(e.bond);
        let p = g.points.len();
        if edges {
            g.points.push([b.edge[0].x, b.edge[0].y]);
            g.points.push([b.edge[1].x, b.edge[1].y]);
            g.cells.push((CellType::Line, vec![p, p + 1]));
        } else {
            let m = b.midpoint();
            g.points.push([m.x, m.y]);
            g.cells.push((CellType::Vertex, vec![p]));
        }
        step.push(e.step as f64);
        time.push(e.time);
        angle.push(b.angle());
    }
    g.cell_data = vec![
        Field::scalar("step", step),
        Field::scalar("time", time),
        Field::scalar("angle", angle),
    ];
    let path = out.file("broken_bonds.vtu");
    g.write_vtu(&path).map_err(|e| io(&path, e))
}

/// The broken bonds as CSV.
pub fn broken_csv(out: &OutDir, net: &BondNetwork, events: &[Event]) -> Result<()> {
    let col = |f: &dyn Fn(&Event) -> f64| events.iter().map(f).collect::<Vec<f64>>();
    let bond = col(&|e| e.bond as f64);
    let i = col(&|e| net.bond(e.bond).i as f64);
    let j = col(&|e| net.bond(e.bond).j as f64);
    let step = col(&|e| e.step as f64);
    let time = col(&|e| e.time);
    let mx = col(&|e| net.bond(e.bond).midpoint().x);
    let my = col(&|e| net.bond(e.bond).midpoint().y);
    let ang = col(&|e| net.bond(e.bond).angle());
    write_csv(
        out,
        "broken_bonds.csv",
        &[
            "bond",
            "i",
            "j",
            "step",
            "time_s",
            "x_mid",
            "y_mid",
            "angle_rad",
        ],
        &[&bond, &i, &j, &step, &time, &mx, &my, &ang],
    )
}

/// A VTK series of the bond network.
#[derive(Default)]
pub struct BondFrames {
    series: Series,
}

impl BondFrames {
    pub fn push(&mut self, out: &OutDir, t: f64, g: &Grid) -> Result<()> {
        self.series
            .push(out.path(), "bonds", t, g)
            .map(|_| ())
            .map_err(|e| io(&out.file("bonds.pvd"), e))
    }

    pub fn finish(&self, out: &OutDir) -> Result<()> {
        let p = out.file("bonds.pvd");
        self.series.write_pvd(&p).map_err(|e| io(&p, e))
    }
}
