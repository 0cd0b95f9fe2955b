//! `fedem compare`: a fedem solution against a reference (the FEniCSx JSON of FE_PROBLEMS.md,
//! written by scripts/reference/) on the same gmsh mesh.
//!
//! The reference's nodal values are matched to the mesh nodes by coordinates (tolerance
//! 1e-12 × mesh size, FE_PROBLEMS.md), so node numbering inside dolfinx does not matter. Both
//! solutions are then finite-element fields of the same space on the same mesh, and their
//! difference is too: its L2 norm and H1 seminorm are integrated cell by cell with the
//! element's high-order rule, for u and for φ, absolute and relative to the reference's own
//! norm. The scalars both sides report (SCF, G_app, reactions, energy) are compared as well.
//! A reference that does not belong to the mesh (node count, coordinates, the nodes φ lives
//! on) is bad input: exit 2, naming what differs. So is a reference field that is
//! identically zero while fedem's is not: its relative difference does not exist, and a zero
//! field is not the solution of a loaded problem (the absolute difference is in the message).

use super::SceneArgs;
use crate::error::{FedemError, Result, Violation};
use crate::output::{self, OutDir, Summary, finite_json};
use crate::scene::fem::FemScene;
use crate::scene::{self, Loaded};
use macro_fem::element::{self, ElementType};
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem, LayerProblem, Solution};
use meshes::Mesh;
use meshes::vtk::{Field, Grid, corner_field_to_nodes};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `fedem compare`.
#[derive(Debug, Clone)]
pub struct CompareArgs {
    pub scene: Option<PathBuf>,
    pub mesh: PathBuf,
    pub reference: PathBuf,
    pub set: Vec<String>,
    pub out: Option<PathBuf>,
    /// The command line as typed (recorded in summary.json).
    pub command_line: String,
}

/// Engineering and derived constants of a reference (FE_PROBLEMS.md).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
pub struct ReferenceMaterial {
    #[serde(rename = "E")]
    pub e: f64,
    pub nu: f64,
    #[serde(rename = "N")]
    pub n: f64,
    pub l_b: f64,
}

/// The largest magnitude a number of a reference may have: its square (the norms) stays far
/// from overflow, and no field or scalar of the reference problems comes near it.
pub const MAX_REFERENCE_VALUE: f64 = 1e100;

/// A reference solution: the JSON of FE_PROBLEMS.md ("Reference JSON").
#[derive(Debug, Clone, Deserialize)]
pub struct Reference {
    pub problem: String,
    #[serde(default)]
    pub variant: Option<String>,
    pub mesh: String,
    pub element: String,
    pub quadrature_degree: usize,
    pub material: ReferenceMaterial,
    #[serde(default)]
    pub load: serde_json::Map<String, serde_json::Value>,
    #[serde(default)]
    pub dolfinx_version: Option<String>,
    /// Mesh nodes (x, y) in .msh node-tag order.
    pub nodes: Vec<[f64; 2]>,
    /// u at `nodes`.
    pub u: Vec<[f64; 2]>,
    /// φ at `nodes[phi_nodes[k]]` (micropolar references only).
    #[serde(default)]
    pub phi: Option<Vec<f64>>,
    #[serde(default)]
    pub phi_nodes: Option<Vec<usize>>,
    #[serde(default)]
    pub scalars: serde_json::Map<String, serde_json::Value>,
    #[serde(default)]
    pub timing: serde_json::Map<String, serde_json::Value>,
}

impl Reference {
    /// Reads and checks a reference file (exit 2 naming the file for anything malformed).
    pub fn read(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            FedemError::input(&name, None, format!("cannot read the reference: {e}"))
        })?;
        let r: Reference = serde_json::from_str(&text).map_err(|e| {
            FedemError::input(
                &name,
                None,
                format!("not a reference JSON of FE_PROBLEMS.md: {e}"),
            )
        })?;
        let bad = |rule: String| FedemError::input(&name, None, rule);
        if r.u.len() != r.nodes.len() {
            return Err(bad(format!(
                "`u` has {} entries for {} nodes",
                r.u.len(),
                r.nodes.len()
            )));
        }
        match (&r.phi, &r.phi_nodes) {
            (Some(p), Some(n)) if p.len() == n.len() => {
                if let Some(&k) = n.iter().find(|&&k| k >= r.nodes.len()) {
                    return Err(bad(format!(
                        "`phi_nodes` holds node {k} of {}",
                        r.nodes.len()
                    )));
                }
            }
            (None, None) => {}
            _ => {
                return Err(bad(
                    "`phi` and `phi_nodes` must both be present with equal lengths".into(),
                ));
            }
        }
        if let Some((key, x)) = r.first_unbounded() {
            return Err(FedemError::input(
                &name,
                Some(&key),
                format!(
                    "is {x}: every number of a reference must be finite with |x| < {MAX_REFERENCE_VALUE:e} (the norms square and integrate them; no solution of these problems comes near)"
                ),
            ));
        }
        Ok(r)
    }

    /// The first number (key and value) of the reference that is not finite or exceeds
    /// [`MAX_REFERENCE_VALUE`] in magnitude.
    fn first_unbounded(&self) -> Option<(String, f64)> {
        let bad = |x: f64| !(x.is_finite() && x.abs() < MAX_REFERENCE_VALUE);
        let pairs = |name: &'static str, v: &[[f64; 2]]| {
            v.iter()
                .enumerate()
                .flat_map(move |(k, p)| (0..2).map(move |i| (format!("{name}[{k}][{i}]"), p[i])))
                .collect::<Vec<_>>()
        };
        let m = &self.material;
        let mut all = pairs("nodes", &self.nodes);
        all.extend(pairs("u", &self.u));
        all.extend(
            self.phi
                .iter()
                .flatten()
                .enumerate()
                .map(|(k, &x)| (format!("phi[{k}]"), x)),
        );
        all.extend([
            ("material.E".to_string(), m.e),
            ("material.nu".to_string(), m.nu),
            ("material.N".to_string(), m.n),
            ("material.l_b".to_string(), m.l_b),
        ]);
        for (section, map) in [("load", &self.load), ("scalars", &self.scalars)] {
            for (k, v) in map {
                if let Some(x) = v.as_f64() {
                    all.push((format!("{section}.{k}"), x));
                }
            }
        }
        all.into_iter().find(|(_, x)| bad(*x))
    }

    /// The reference's element as fedem's element type.
    pub fn element_type(&self) -> Option<ElementType> {
        ElementType::parse(&self.element)
    }

    /// A numeric scalar of the reference.
    pub fn scalar(&self, name: &str) -> Option<f64> {
        self.scalars.get(name).and_then(|v| v.as_f64())
    }
}

/// A norm of the difference of two fields: absolute, the reference's own norm, and relative
/// (`None` when the reference norm is zero, e.g. φ ≡ 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NormDiff {
    pub abs: f64,
    pub reference: f64,
    pub rel: Option<f64>,
}

impl NormDiff {
    fn new(abs: f64, reference: f64) -> Self {
        NormDiff {
            abs,
            reference,
            rel: (reference > 0.0).then(|| abs / reference),
        }
    }
}

/// Field differences fedem − reference on the shared mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldComparison {
    /// ‖u_f − u_r‖_L2 and |u_f − u_r|_H1 over the domain.
    pub u_l2: NormDiff,
    pub u_h1: NormDiff,
    /// Largest nodal difference of a u component against the largest nodal |u_r| component.
    pub u_max: NormDiff,
    pub phi_l2: Option<NormDiff>,
    pub phi_h1: Option<NormDiff>,
    pub phi_max: Option<NormDiff>,
    /// Matched nodes and φ nodes.
    pub nodes: usize,
    pub phi_nodes: usize,
}

impl FieldComparison {
    /// Every norm present, by its summary.json name.
    pub fn norms(&self) -> Vec<(&'static str, NormDiff)> {
        [
            ("u_l2", Some(self.u_l2)),
            ("u_h1", Some(self.u_h1)),
            ("u_max", Some(self.u_max)),
            ("phi_l2", self.phi_l2),
            ("phi_h1", self.phi_h1),
            ("phi_max", self.phi_max),
        ]
        .into_iter()
        .filter_map(|(k, n)| n.map(|n| (k, n)))
        .collect()
    }

    /// The norms whose reference is zero while the difference is not: no relative difference
    /// exists, and the absolute one is not agreement.
    pub fn undefined(&self) -> Vec<(&'static str, NormDiff)> {
        self.norms()
            .into_iter()
            .filter(|(_, n)| n.rel.is_none() && n.abs > 0.0)
            .collect()
    }

    /// The largest relative difference over every norm. A norm whose reference is zero counts
    /// 0 if fedem's field is zero there too (both vanish), and +∞ if it is not (see
    /// [`Self::undefined`]: `fedem compare` refuses such a reference) — a zero reference
    /// never reads as agreement.
    pub fn worst_rel(&self) -> f64 {
        self.norms()
            .into_iter()
            .map(|(_, n)| match n.rel {
                Some(r) => r,
                None if n.abs > 0.0 => f64::INFINITY,
                None => 0.0,
            })
            .fold(0.0, f64::max)
    }
}

/// One scalar both sides report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalarDiff {
    pub name: String,
    pub fedem: f64,
    pub reference: f64,
    pub abs: f64,
    pub rel: Option<f64>,
}

/// For each reference node, the mesh node at the same coordinates (within 1e-12 × the mesh
/// size). The reference must hold exactly the nodes of the mesh's 2D cells.
pub fn match_nodes(mesh: &Mesh, reference: &Reference) -> std::result::Result<Vec<usize>, String> {
    let mut used = vec![false; mesh.nodes.len()];
    for c in mesh.domain_cells() {
        for &n in &c.nodes {
            used[n] = true;
        }
    }
    let n_used = used.iter().filter(|&&u| u).count();
    if n_used != reference.nodes.len() {
        return Err(format!(
            "the reference has {} nodes, the mesh {} (in its 2D cells): it was computed on another mesh",
            reference.nodes.len(),
            n_used
        ));
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (p, _) in mesh.nodes.iter().zip(&used).filter(|(_, u)| **u) {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
    let tol = 1e-12 * size;
    // Buckets of side `cell` ≫ tol: a match is in the bucket of the point or a neighbour.
    let cell = size * 1e-6;
    let key = |p: [f64; 2]| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        if used[i] {
            grid.entry(key(*p)).or_default().push(i);
        }
    }
    let mut taken = vec![false; mesh.nodes.len()];
    let mut out = Vec::with_capacity(reference.nodes.len());
    for (k, &p) in reference.nodes.iter().enumerate() {
        let (kx, ky) = key(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &i in grid.get(&(kx + dx, ky + dy)).into_iter().flatten() {
                    let d = (mesh.nodes[i][0] - p[0]).hypot(mesh.nodes[i][1] - p[1]);
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, i));
                    }
                }
            }
        }
        match best {
            Some((d, i)) if d <= tol => {
                if taken[i] {
                    return Err(format!(
                        "reference nodes {} and {k} both sit on mesh node {}",
                        out.iter().position(|&j| j == i).unwrap_or(0),
                        mesh.node_ids[i]
                    ));
                }
                taken[i] = true;
                out.push(i);
            }
            _ => {
                return Err(format!(
                    "reference node {k} at ({}, {}) is not a node of the mesh (tolerance {tol:.1e}): it was computed on another mesh",
                    p[0], p[1]
                ));
            }
        }
    }
    Ok(out)
}

/// Compares fedem's nodal fields with the reference on `mesh`.
///
/// `u[n]` and `phi[n]` are fedem's values at mesh node n (φ may hold interpolated values at
/// nodes without a φ DOF; only `phi_nodes` count); `etype` is the element both used.
pub fn compare_fields(
    mesh: &Mesh,
    etype: &ElementType,
    reference: &Reference,
    u: &[[f64; 2]],
    phi: &[f64],
    phi_nodes: &[usize],
) -> std::result::Result<FieldComparison, String> {
    if let Some(c) = mesh.domain_cells().find(|c| c.kind != etype.cell_kind()) {
        return Err(format!(
            "mesh element {} is a {:?}, not the {:?} of element {}",
            c.id,
            c.kind,
            etype.cell_kind(),
            etype.name()
        ));
    }
    let map = match_nodes(mesh, reference)?;
    let nn = mesh.nodes.len();
    let mut ru = vec![[0.0; 2]; nn];
    for (k, &i) in map.iter().enumerate() {
        ru[i] = reference.u[k];
    }
    let (mut rphi, mut has_rphi) = (vec![0.0; nn], vec![false; nn]);
    let micropolar = etype.phi.is_some();
    match (micropolar, &reference.phi, &reference.phi_nodes) {
        (true, Some(p), Some(pn)) => {
            for (&k, &v) in pn.iter().zip(p) {
                rphi[map[k]] = v;
                has_rphi[map[k]] = true;
            }
            let mut mine: Vec<usize> = phi_nodes.to_vec();
            mine.sort_unstable();
            let mut theirs: Vec<usize> = pn.iter().map(|&k| map[k]).collect();
            theirs.sort_unstable();
            if mine != theirs {
                return Err(format!(
                    "φ lives on {} nodes in the reference and on {} in fedem's {}: the element orders differ",
                    theirs.len(),
                    mine.len(),
                    etype.name()
                ));
            }
        }
        (false, None, _) => {}
        (true, _, _) => {
            return Err(format!(
                "the reference has no φ but fedem's element {} is micropolar",
                etype.name()
            ));
        }
        (false, Some(_), _) => {
            return Err(format!(
                "the reference has φ but fedem's element {} is classical",
                etype.name()
            ));
        }
    }
    if u.len() != nn || (micropolar && phi.len() != nn) {
        return Err("fedem's nodal fields do not match the mesh".into());
    }

    let rule = etype.load_rule();
    let nu = etype.u.nodes();
    let np = etype.phi_nodes();
    // [diff u L2², ref u L2², diff u H1², ref u H1², same for φ].
    let mut acc = [0.0_f64; 8];
    for c in mesh.domain_cells() {
        let xs: Vec<[f64; 2]> = c.nodes.iter().map(|&n| mesh.nodes[n]).collect();
        let scale = element::size_scale(&xs);
        for (p, w) in rule.points.iter().zip(&rule.weights) {
            let pd = element::eval_point(etype, &xs, *p, c.id, scale).map_err(|e| e.to_string())?;
            let dw = w * pd.det_j;
            for (field, off) in [(0usize, 0usize), (1, 1)] {
                // field 0: difference, field 1: reference.
                let val = |n: usize, i: usize| {
                    if field == 0 {
                        u[n][i] - ru[n][i]
                    } else {
                        ru[n][i]
                    }
                };
                for i in 0..2 {
                    let (mut v, mut g) = (0.0, [0.0; 2]);
                    for a in 0..nu {
                        let x = val(c.nodes[a], i);
                        v += pd.n[a] * x;
                        g[0] += pd.dn[a][0] * x;
                        g[1] += pd.dn[a][1] * x;
                    }
                    acc[off] += v * v * dw;
                    acc[2 + off] += (g[0] * g[0] + g[1] * g[1]) * dw;
                }
                if micropolar {
                    let val = |n: usize| {
                        if field == 0 {
                            phi[n] - rphi[n]
                        } else {
                            rphi[n]
                        }
                    };
                    let (mut v, mut g) = (0.0, [0.0; 2]);
                    for b in 0..np {
                        let x = val(c.nodes[b]);
                        v += pd.m[b] * x;
                        g[0] += pd.dm[b][0] * x;
                        g[1] += pd.dm[b][1] * x;
                    }
                    acc[4 + off] += v * v * dw;
                    acc[6 + off] += (g[0] * g[0] + g[1] * g[1]) * dw;
                }
            }
        }
    }
    let mut umax = (0.0_f64, 0.0_f64);
    for &i in &map {
        for k in 0..2 {
            umax.0 = umax.0.max((u[i][k] - ru[i][k]).abs());
            umax.1 = umax.1.max(ru[i][k].abs());
        }
    }
    let pmax = micropolar.then(|| {
        phi_nodes.iter().fold((0.0_f64, 0.0_f64), |m, &i| {
            (m.0.max((phi[i] - rphi[i]).abs()), m.1.max(rphi[i].abs()))
        })
    });
    let nd = |d: f64, r: f64| NormDiff::new(d.sqrt(), r.sqrt());
    Ok(FieldComparison {
        u_l2: nd(acc[0], acc[1]),
        u_h1: nd(acc[2], acc[3]),
        u_max: NormDiff::new(umax.0, umax.1),
        phi_l2: micropolar.then(|| nd(acc[4], acc[5])),
        phi_h1: micropolar.then(|| nd(acc[6], acc[7])),
        phi_max: pmax.map(|(d, r)| NormDiff::new(d, r)),
        nodes: map.len(),
        phi_nodes: if micropolar { phi_nodes.len() } else { 0 },
    })
}

/// The scalars present on both sides (numeric reference entries whose name fedem reports).
///
/// A relative difference is given only where the reference value is not zero up to
/// round-off: |reference| > 1e-10 × the largest |reference| of the scalars of its family
/// (the part of the name before the first `_`, so a y-reaction that vanishes in theory is
/// measured against the x-reactions).
pub fn compare_scalars(reference: &Reference, fedem: &[(String, f64)]) -> Vec<ScalarDiff> {
    let pairs: Vec<(String, f64, f64)> = fedem
        .iter()
        .filter_map(|(name, f)| Some((name.clone(), *f, reference.scalar(name)?)))
        .collect();
    let family = |n: &str| n.split('_').next().unwrap_or(n).to_string();
    pairs
        .iter()
        .map(|(name, f, r)| {
            let scale = pairs
                .iter()
                .filter(|p| family(&p.0) == family(name))
                .map(|p| p.2.abs())
                .fold(0.0, f64::max);
            let abs = (f - r).abs();
            ScalarDiff {
                name: name.clone(),
                fedem: *f,
                reference: *r,
                abs,
                rel: (r.abs() > 1e-10 * scale).then(|| abs / r.abs()),
            }
        })
        .collect()
}

/// Scene and reference disagree on the problem: the messages name the key to `--set`.
fn check_scene(sc: &FemScene, r: &Reference) -> std::result::Result<(), Vec<(String, String)>> {
    let mut bad: Vec<(String, String)> = Vec::new();
    let mut differ = |key: &str, ours: String, theirs: String| {
        bad.push((
            key.to_string(),
            format!("is {ours} but the reference has {theirs}"),
        ));
    };
    if sc.problem != r.problem {
        differ(
            "problem",
            format!("\"{}\"", sc.problem),
            format!("\"{}\"", r.problem),
        );
    }
    let same_element = ElementType::parse(&sc.mesh.element) == r.element_type();
    if !same_element {
        differ(
            "mesh.element",
            format!("\"{}\"", sc.mesh.element),
            format!("\"{}\"", r.element),
        );
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    // Lengths go through gmsh and dolfinx (a = 0.21599999999999994 for 0.216): the mesh
    // check's tolerance.
    let close_geometry =
        |a: f64, b: f64| (a - b).abs() <= super::run::GEOMETRY_TOL * a.abs().max(b.abs());
    let m = &sc.material;
    let classical = m.model == "elastic" || r.element_type().is_some_and(|e| e.phi.is_none());
    let rm = &r.material;
    for (key, ours, theirs) in [("material.E", m.e, rm.e), ("material.nu", m.nu, rm.nu)] {
        match ours {
            Some(x) if close(x, theirs) => {}
            Some(x) => differ(key, format!("{x}"), format!("{theirs}")),
            None => differ(
                key,
                format!("not given (model = \"{}\")", m.model),
                format!("{theirs}"),
            ),
        }
    }
    if !classical {
        for (key, ours, theirs) in [("material.N", m.n, rm.n), ("material.l_b", m.l_b, rm.l_b)] {
            if !close(ours, theirs) {
                differ(key, format!("{ours}"), format!("{theirs}"));
            }
        }
    }
    if m.model == "micropolar_damage" {
        differ(
            "material.model",
            "\"micropolar_damage\"".into(),
            "a linear law".into(),
        );
    }
    let load = |k: &str| r.load.get(k).and_then(|v| v.as_f64());
    match r.problem.as_str() {
        "plate_hole" => {
            let variant = r.variant.as_deref().unwrap_or("traction");
            let mode = sc.loading.mode.as_deref().unwrap_or("exact");
            if mode != variant {
                differ(
                    "loading.mode",
                    format!("\"{mode}\""),
                    format!("the \"{variant}\" variant"),
                );
            }
            if let Some(t) = load("T") {
                let ours = sc.loading.t.unwrap_or(1.0);
                if !close(ours, t) {
                    differ("loading.T", format!("{ours}"), format!("{t}"));
                }
            }
            for (key, ours, theirs) in [
                ("geometry.hole_radius", sc.hole_radius(), load("a")),
                ("geometry.plate_size", sc.plate_size(), load("L")),
            ] {
                if let Some(r) = theirs
                    && !close_geometry(ours, r)
                {
                    differ(key, format!("{ours}"), format!("{r}"));
                }
            }
        }
        "shear_layer" => {
            if let Some(u) = load("U") {
                let ours = sc.loading.top_displacement.unwrap_or(0.01 * sc.height());
                if !close(ours, u) {
                    differ(
                        "loading.top_displacement",
                        format!("{ours}"),
                        format!("{u}"),
                    );
                }
            }
            for (key, ours, theirs) in [
                ("geometry.height", sc.height(), load("h")),
                ("geometry.width", sc.width(), load("w")),
            ] {
                if let Some(r) = theirs
                    && !close_geometry(ours, r)
                {
                    differ(key, format!("{ours}"), format!("{r}"));
                }
            }
            if !sc.loading.clamp_phi.unwrap_or(true) {
                differ(
                    "loading.clamp_phi",
                    "false".into(),
                    "φ = 0 on the plates".into(),
                );
            }
        }
        _ => {}
    }
    if bad.is_empty() { Ok(()) } else { Err(bad) }
}

fn fem_err(name: &str, e: macro_fem::FemError) -> FedemError {
    match e {
        macro_fem::FemError::Input(m) => FedemError::input(name, None, m),
        macro_fem::FemError::Numerical {
            what,
            location,
            when,
        } => FedemError::numerical(what, location, when),
    }
}

/// fedem's scalars under the reference's names: the problem's scalars and the reactions of
/// every constrained group as `reaction_x_<group>`, `reaction_y_<group>`.
pub fn solution_scalars(sol: &Solution) -> Vec<(String, f64)> {
    let mut s = sol.scalars.clone();
    for (g, r) in &sol.reactions {
        for (name, v) in [
            (format!("reaction_x_{g}"), r[0]),
            (format!("reaction_y_{g}"), r[1]),
        ] {
            if !s.iter().any(|(n, _)| *n == name) {
                s.push((name, v));
            }
        }
    }
    s
}

/// Solves the scene's problem (a linear plate with a hole or shear layer) on `mesh`.
fn solve(sc: &FemScene, mesh: Mesh, etype: ElementType, name: &str) -> Result<Solution> {
    let material = Engineering {
        e: sc.material.young(),
        nu: sc.material.poisson(),
        n: sc.material.n,
        l_b: sc.material.l_b,
    };
    let sol = match sc.problem.as_str() {
        "plate_hole" => HoleProblem {
            a: sc.hole_radius(),
            t: sc.loading.t.unwrap_or(1.0),
            loading: if sc.loading.mode.as_deref() == Some("traction") {
                HoleLoading::Traction
            } else {
                HoleLoading::Exact
            },
            material,
        }
        .solve(mesh, etype),
        "shear_layer" => LayerProblem {
            top_u: sc.loading.top_displacement.unwrap_or(0.01 * sc.height()),
            clamp_phi: sc.loading.clamp_phi.unwrap_or(true),
            material,
        }
        .solve(mesh, etype),
        p => {
            return Err(FedemError::input(
                name,
                Some("problem"),
                format!("\"{p}\" has no FEniCSx reference (plate_hole and shear_layer do)"),
            ));
        }
    };
    sol.map_err(|e| fem_err(name, e))
}

fn fmt_rel(r: Option<f64>) -> String {
    r.map_or("—".into(), |x| format!("{x:.3e}"))
}

/// `fedem compare SCENE.toml --mesh M.msh --reference R.json [--out DIR] [--set ...]`:
/// solves the scene's problem on `M.msh`, compares with the reference, prints a table and
/// writes `DIR/summary.json` (`results`: the norms of the differences and the scalar
/// differences) and `DIR/compare.vtu` (both fields and their difference).
pub fn compare(args: &CompareArgs) -> Result<()> {
    let start = Instant::now();
    let scene_args = SceneArgs {
        scene: args.scene.clone(),
        out: args.out.clone(),
        set: args.set.clone(),
        command_line: args.command_line.clone(),
    };
    let src = scene_args.source(None)?;
    let loaded: Loaded<FemScene> = scene::load(&src, "fem")?;
    let sc = &loaded.scene;
    let ref_name = args.reference.display().to_string();
    let mesh_name = args.mesh.display().to_string();
    let reference = Reference::read(&args.reference)?;
    if let Err(bad) = check_scene(sc, &reference) {
        return Err(FedemError::Input(
            bad.into_iter()
                .map(|(key, rule)| Violation {
                    file: loaded.name.clone(),
                    key: Some(key),
                    line: None,
                    rule: format!("{rule} ({ref_name})"),
                })
                .collect(),
        ));
    }
    let etype = reference.element_type().ok_or_else(|| {
        FedemError::input(
            &ref_name,
            None,
            format!("unknown element \"{}\"", reference.element),
        )
    })?;
    let mesh = meshes::gmsh::read(&args.mesh)
        .map_err(|e| FedemError::input(&mesh_name, None, e.to_string()))?;
    // The reference must belong to this mesh before anything is solved.
    if let Some(c) = mesh.domain_cells().find(|c| c.kind != etype.cell_kind()) {
        return Err(FedemError::input(
            &mesh_name,
            None,
            format!(
                "element {} is a {:?}, but the reference's element {} needs {:?} cells",
                c.id,
                c.kind,
                reference.element,
                etype.cell_kind()
            ),
        ));
    }
    match_nodes(&mesh, &reference).map_err(|e| FedemError::input(&ref_name, None, e))?;
    super::run::check_mesh_geometry(sc, &mesh, &mesh_name, &loaded.name)?;
    super::run::check_material_lengths(sc, &mesh, &loaded.name)?;

    let threads = sc.run.effective_threads();
    let sol = output::with_threads(threads, || solve(sc, mesh.clone(), etype, &loaded.name))?;
    let fields = compare_fields(&mesh, &etype, &reference, &sol.u, &sol.phi, &sol.phi_nodes)
        .map_err(|e| FedemError::input(&ref_name, None, e))?;
    let undefined = fields.undefined();
    if !undefined.is_empty() {
        return Err(FedemError::Input(
            undefined
                .iter()
                .map(|(what, n)| Violation {
                    file: ref_name.clone(),
                    key: Some(if what.starts_with("phi") { "phi" } else { "u" }.into()),
                    line: None,
                    rule: format!(
                        "is identically zero ({what}: reference norm 0) but fedem's solution is not (absolute difference {:e}): no relative difference exists; a zero field is not the solution of the loaded problem",
                        n.abs
                    ),
                })
                .collect(),
        ));
    }
    let scalars = compare_scalars(&reference, &solution_scalars(&sol));

    // Table.
    println!(
        "fedem compare: {} ({} {}, {} DOFs) against {} (dolfinx {})",
        loaded.name,
        sc.problem,
        etype.name(),
        sol.dofs,
        ref_name,
        reference.dolfinx_version.as_deref().unwrap_or("?")
    );
    println!(
        "{:<16} {:>14} {:>14} {:>12}",
        "field norm", "|difference|", "|reference|", "relative"
    );
    let mut rows = vec![
        ("u L2", Some(fields.u_l2)),
        ("u H1-seminorm", Some(fields.u_h1)),
        ("u max nodal", Some(fields.u_max)),
        ("phi L2", fields.phi_l2),
        ("phi H1-seminorm", fields.phi_h1),
        ("phi max nodal", fields.phi_max),
    ];
    rows.retain(|r| r.1.is_some());
    for (what, n) in &rows {
        let n = n.expect("retained");
        println!(
            "{what:<16} {:>14.4e} {:>14.4e} {:>12}",
            n.abs,
            n.reference,
            fmt_rel(n.rel)
        );
    }
    println!(
        "{:<22} {:>22} {:>22} {:>12}",
        "scalar", "fedem", "reference", "relative"
    );
    for d in &scalars {
        println!(
            "{:<22} {:>22.15e} {:>22.15e} {:>12}",
            d.name,
            d.fedem,
            d.reference,
            fmt_rel(d.rel)
        );
    }

    // Outputs.
    let out = OutDir::create_for_run(&scene_args.out_dir(&format!("compare_{}", loaded.stem)))?;
    let mut summary = Summary::new("compare", &loaded, sc.seed, threads, start);
    summary.command = if args.command_line.is_empty() {
        "compare".into()
    } else {
        args.command_line.clone()
    };
    summary.counts.elements = Some(sol.elements as u64);
    summary.counts.dofs = Some(sol.dofs as u64);
    let mut values: Vec<(String, Option<f64>)> = Vec::new();
    for (what, n) in fields.norms() {
        values.push((format!("{what}_abs"), Some(n.abs)));
        values.push((format!("{what}_rel"), n.rel));
    }
    values.push(("worst_field_rel".into(), Some(fields.worst_rel())));
    for d in &scalars {
        values.push((d.name.clone(), Some(d.fedem)));
        values.push((format!("{}_reference", d.name), Some(d.reference)));
        values.push((format!("{}_rel_diff", d.name), d.rel));
    }
    // A non-finite value (fedem's solution blew up) fails the comparison: summary.json says
    // so, naming the value.
    for (key, x) in values {
        let v = match x.map(|x| finite_json(x, &format!("results.{key}"))) {
            Some(Ok(v)) => v,
            Some(Err(e)) => return Err(summary.fail(&out, start, e)),
            None => serde_json::Value::Null,
        };
        summary.results.insert(key, v);
    }
    summary.extra.insert(
        "reference".into(),
        json!({
            "file": ref_name,
            "mesh": mesh_name,
            "element": reference.element,
            "problem": reference.problem,
            "variant": reference.variant,
            "dolfinx_version": reference.dolfinx_version,
            "timing": reference.timing,
        }),
    );
    match finite_json(sol.solve_s, "fedem_solve_s") {
        Ok(v) => summary.extra.insert("fedem_solve_s".into(), v),
        Err(e) => return Err(summary.fail(&out, start, e)),
    };
    summary.extra.insert("element".into(), json!(etype.name()));
    summary.wall_s = start.elapsed().as_secs_f64();

    // Both fields and their difference on the mesh (φ lifted from its nodes to every node).
    let map = match_nodes(&mesh, &reference).map_err(|e| FedemError::input(&ref_name, None, e))?;
    let mut ru = vec![[0.0; 2]; mesh.nodes.len()];
    for (k, &i) in map.iter().enumerate() {
        ru[i] = reference.u[k];
    }
    let du: Vec<[f64; 2]> = sol
        .u
        .iter()
        .zip(&ru)
        .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
        .collect();
    let mut grid = Grid::from_mesh(&mesh);
    grid.add_point_field(Field::vector2("u", &sol.u))
        .add_point_field(Field::vector2("u_reference", &ru))
        .add_point_field(Field::vector2("u_difference", &du));
    if let (Some(p), Some(pn)) = (&reference.phi, &reference.phi_nodes) {
        let mut rp = vec![0.0; mesh.nodes.len()];
        for (&k, &v) in pn.iter().zip(p) {
            rp[map[k]] = v;
        }
        let rp = corner_field_to_nodes(&mesh, &rp);
        let dp: Vec<f64> = sol.phi.iter().zip(&rp).map(|(a, b)| a - b).collect();
        grid.add_point_field(Field::scalar("phi", sol.phi.clone()))
            .add_point_field(Field::scalar("phi_reference", rp))
            .add_point_field(Field::scalar("phi_difference", dp));
    }
    let vtu = out.file("compare.vtu");
    grid.write_vtu(&vtu).map_err(|e| FedemError::Io {
        path: e.path.clone(),
        source: std::io::Error::other(e.message),
    })?;
    let path = summary.write(&out)?;
    println!("wrote {} and {}", path.display(), vtu.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fields(u_ref: f64, u_diff: f64) -> FieldComparison {
        let n = NormDiff::new(u_diff, u_ref);
        let small = NormDiff::new(1e-9, 1.0);
        FieldComparison {
            u_l2: n,
            u_h1: n,
            u_max: n,
            phi_l2: Some(small),
            phi_h1: Some(small),
            phi_max: Some(small),
            nodes: 1,
            phi_nodes: 1,
        }
    }

    /// A zero reference norm with a non-zero difference is an infinite relative difference
    /// (and listed as undefined), never agreement; with a zero difference too it counts 0.
    #[test]
    fn a_zero_reference_never_reads_as_agreement() {
        let zeroed = fields(0.0, 0.3);
        assert_eq!(zeroed.worst_rel(), f64::INFINITY);
        let names: Vec<&str> = zeroed.undefined().iter().map(|x| x.0).collect();
        assert_eq!(names, ["u_l2", "u_h1", "u_max"]);
        let both_zero = fields(0.0, 0.0);
        assert_eq!(both_zero.worst_rel(), 1e-9);
        assert!(both_zero.undefined().is_empty());
        assert_eq!(fields(2.0, 0.5).worst_rel(), 0.25);
    }
}
