//! The DEM RVE as a material point (DESIGN.md, "The coupling"; seed sect. 8.3.1, 8.4, 9.2.3).
//!
//! # The RVE
//! A dense Voronoi sample of the vectorizable random lattice (spacing `d`, irregularity `a`)
//! is generated in a square around the origin; `RVE_k` is cut from it by the homogenization's
//! rule (`micro_dem::homogenize::rve`, sect. 8.4.1): the members lie inside the circle of
//! radius `(k + 1)/2 · d̄` about the base particle nearest the centre, the boundary particles
//! are the members with a neighbour outside, and `V = V₂` is the area of the polygon through
//! their centres. The members alone, bonded by beams or by interfaces (seed ch. 5) on their
//! shared edges (or not bonded: a granular RVE) and interacting by contact ([`micro_dem::statics`]), form the RVE.
//!
//! # Kinematics and boundary conditions
//! Positions `X` are measured from the members' area centroid. Micropolar order, generalized
//! coordinates `g = (H11, H12, H21, H22, φ̄, κ1, κ2)`; second-gradient order, `g = (H11, H12,
//! H21, H22, G111, G112, G122, G211, G212, G222)` (`G_ijk = ∂²u_i/∂x_j∂x_k`). The fluctuation
//! of a particle is its displacement (rotation) minus the affine field at its centre. Two
//! boundary conditions of sect. 9.2.3:
//! * [`Boundary::Affine`] — case b), `w̃ = 0` on ∂R: every boundary particle gets
//!   `u = H·X`, `φ = φ̄ + κ·X` (micropolar), or `u = H·X + ½ G:(X ⊗ X)` with free rotations
//!   (gradient); the interior relaxes.
//! * [`Boundary::Minimal`] — the weakest form (9.21) itself, `∮ w̃ ⊗ n da = 0`: only the
//!   boundary averages are prescribed, `Σ_b u_b ⊗ a_b = V H`, `Σ_b φ_b a_b = V κ` (the
//!   discrete (8.26)–(8.28) with the boundary particle's share `a_b = ½(Δw n)_{b−1} +
//!   ½(Δw n)_b` of the polygon ∂R₂), the perimeter-weighted mean boundary rotation
//!   `φ̄ + κ·X̄` and the mean boundary displacement `H X̄` (no rigid drift), by Lagrange
//!   multipliers ([`micro_dem::statics::Constraint`]); every particle relaxes. The boundary
//!   tractions come out uniform (`f_b = T a_b` for the H rows), so (8.22) returns exactly the
//!   multipliers. A band of broken bonds may cross the RVE and let its parts slide — the
//!   micro-mechanism of softening under compression, which affine boundaries suppress (with
//!   the seed's rule (4.3) a compressed beam never breaks, so under affine kinematics with a
//!   compressive principal strain a strut network always carries load).
//!
//! # Stress and Hill–Mandel
//! With the boundary DOFs `q_b = A g` and the reactions `f_b` (the loads from outside that
//! hold the boundary particles), the generalized stress is `Σ = (1/V) Aᵀ f_b`: its H rows are
//! `T_ij = (1/V) Σ f_i X_j` (8.22), its κ rows `M_j = (1/V) Σ m X_j` (8.25), its φ̄ row
//! `(1/V) Σ m = T_12 − T_21` by the moment balance of the RVE, and for the gradient order its G
//! rows are the higher-order stress `Q_ijk = (1/V) Σ f_i X_j X_k` of (9.26) (conjugate to
//! `G/2`, with `Q_i12` conjugate to the one independent `G_i12`). The boundary work is
//! `Σ f_b·q_b = V Σ·g`: Σ is work-conjugate to g (Hill–Mandel), and the tangent
//! `∂Σ/∂g = (1/V) Aᵀ K_cond A` is the condensed stiffness projected onto g ([`tangent`]).
//!
//! The reported T and M are the homogenization's micropolar averages
//! (`micro_dem::homogenize::micropolar`) of the reactions — split into cohesive and contact
//! parts, the contact part volume-adjusted by (8.37) when `adjust_volume` is set — on the
//! reference configuration (the small-strain macro theory's conjugate of H). The adjustment
//! scales the contact part of T only (sect. 8.4.2); with it T is no longer exactly conjugate to
//! H once contacts carry load (the tangent is still the exact derivative of what is returned).
//!
//! # Why geometrically linear bonds by default
//! The macro theory is small-strain: its strain is linear in the displacement gradient and the
//! RVE's rigid rotation is the linearized one (`H12 = −θ`, `H21 = θ`, `φ̄ = θ`). With
//! small-displacement beams ([`micro_dem::statics::BondKinematics::Linear`]) the RVE is then
//! an exactly linear material of the macro strain until a bond breaks or a contact closes,
//! invariant under that rigid rotation (so the 7×7 tangent reduces exactly to the 6×6 in
//! (ε̄, κ)), and an FE² solution in the elastic regime equals the macro solution with the
//! RVE's condensed moduli to round-off. Co-rotational beams are an option; they add the
//! geometric nonlinearity of the bonds, which a small-strain macro theory does not represent.

pub mod average;
pub mod implicit;
pub mod material;
pub mod periodic;
pub mod relax;
pub mod tangent;

pub use material::{RveMaterial, RveState};

use faer::Mat;
use micro_dem::bond::beam::{BeamMaterial, BreakingRule};
use micro_dem::bond::interface::{InterfaceParams, IpState};
use micro_dem::generate::{Region, dense_specimen};
use micro_dem::geometry::Vec2;
use micro_dem::homogenize::rve::{Assembly, Rve, RveSize};
use micro_dem::statics::Breaking;
use micro_dem::statics::{
    BondKinematics, BreakEvent, Constraint, EquilibriumReport, NewtonOptions, Prescribed,
    RelaxOptions, SparsePattern, StaticModel, StaticsError, StaticsParams, TiedPattern, Workspace,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::{Arc, Mutex};

/// The continuum the RVE feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Order {
    /// `g = (H, φ̄, κ)`, 7 coordinates.
    Micropolar,
    /// `g = (H, G)`, 10 coordinates.
    Gradient,
}

impl Order {
    /// Number of generalized coordinates.
    pub fn m(self) -> usize {
        match self {
            Order::Micropolar => 7,
            Order::Gradient => 10,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Order::Micropolar => "micropolar",
            Order::Gradient => "gradient",
        }
    }
}

/// Cohesion of the RVE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cohesion {
    /// Beams on every shared edge; breakable by (4.3) with `breaking`.
    Beam {
        material: BeamMaterial,
        breaking: Option<Breaking>,
    },
    /// Interfaces on every shared edge (seed ch. 5): the Mohr–Coulomb softening law
    /// `params` at `n_ip` spring sets each; a bond detaches when fully softened (5.16).
    Interface {
        params: InterfaceParams,
        n_ip: usize,
    },
    /// Granular: contacts only.
    None,
}

/// The RVE's boundary condition (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Boundary {
    /// Boundary particles follow the affine (or quadratic) field.
    Affine,
    /// Only the boundary averages (9.21) are prescribed.
    Minimal,
    /// A periodic cell ([`periodic`]): the fluctuations of the members and of their images
    /// across the cell boundary are equal.
    Periodic,
}

impl Boundary {
    pub fn name(self) -> &'static str {
        match self {
            Boundary::Affine => "affine",
            Boundary::Minimal => "minimal",
            Boundary::Periodic => "periodic",
        }
    }
}

/// Which quasi-static solver equilibrates the interior.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolverKind {
    /// Newton with line search ([`implicit`]).
    Implicit,
    /// Dynamic relaxation ([`relax`]).
    Relax,
}

/// Solver controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSpec {
    pub kind: SolverKind,
    pub newton: NewtonOptions,
    pub relax: RelaxOptions,
    /// Fall back to dynamic relaxation when Newton does not converge.
    pub fallback: bool,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            kind: SolverKind::Implicit,
            newton: NewtonOptions::default(),
            relax: RelaxOptions::default(),
            fallback: true,
        }
    }
}

/// Everything that defines an RVE material (one realization per seed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RveSpec {
    /// `RVE_k`: about k particles across.
    pub size: u32,
    /// Lattice spacing `d` (cm).
    pub spacing: f64,
    /// Lattice irregularity `a` ∈ [0, 1].
    pub irregularity: f64,
    pub cohesion: Cohesion,
    /// Contact stiffness `E_p` (kN/cm²); `None`: no contacts.
    pub contact_stiffness: Option<f64>,
    pub kinematics: BondKinematics,
    pub order: Order,
    pub boundary: Boundary,
    /// Volume adjustment of the contact stress (8.37).
    pub adjust_volume: bool,
    pub solver: SolverSpec,
}

impl RveSpec {
    /// The default scene's RVE: `RVE_7` of the seed's beam material (sect. 4.5.1: `E_b = 1000
    /// kN/cm²`, `ε_max = 3 %`, `φ_max = 3°`, `E_p = 100 kN/cm²`) on a lattice of spacing 1 cm,
    /// `a = 1`, small-displacement beams, micropolar order, volume adjustment, implicit solver.
    pub fn seed_beam() -> Self {
        RveSpec {
            size: 7,
            spacing: 1.0,
            irregularity: 1.0,
            cohesion: Cohesion::Beam {
                material: BeamMaterial::from_young(1000.0),
                breaking: Some(Breaking::seed_rule(BreakingRule::seed())),
            },
            contact_stiffness: Some(100.0),
            kinematics: BondKinematics::Linear,
            order: Order::Micropolar,
            boundary: Boundary::Affine,
            adjust_volume: true,
            solver: SolverSpec::default(),
        }
    }
}

/// Why an RVE cannot be built (bad input) — the key it concerns and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {rule}")]
pub struct SpecError {
    /// Scene key below `[rve]`, e.g. "size".
    pub key: &'static str,
    pub rule: String,
}

fn spec_err(key: &'static str, rule: impl Into<String>) -> SpecError {
    SpecError {
        key,
        rule: rule.into(),
    }
}

/// The smallest RVE size of the gradient order (two rings of particles about the base).
pub const MIN_GRADIENT_SIZE: u32 = 5;

/// The exactly linear response of an intact RVE (small-displacement beams, no contact):
/// `q = L g` for every DOF, `Σ = C g`, and the linearized deformation of every bond.
#[derive(Debug, Clone)]
pub struct LinearCache {
    /// `∂q/∂g` (all DOFs × m).
    pub l: Mat<f64>,
    /// `∂Σ/∂g` (row-major m × m).
    pub c: Vec<f64>,
    /// Per bond, rows (ε, θ_i, θ_j) of `∂d/∂g` (3 × m, row-major).
    pub bond_maps: Vec<Vec<f64>>,
}

/// One RVE realization: geometry, force model, boundary map, and the linear response.
pub struct Realization {
    pub seed: u64,
    pub order: Order,
    pub model: StaticModel,
    /// The homogenization's view: the generated assembly and the RVE cut from it (`None` for
    /// a periodic cell, which is not cut; its assembly is the tessellation of the 3 × 3 tiling).
    pub assembly: Assembly,
    pub rve: Option<Rve>,
    /// Assembly index of every particle of the model (the model's particle k is
    /// `members[k]`): the members, then for a periodic cell the images.
    pub members: Vec<usize>,
    /// A periodic cell's images: model particle `len() - images.len() + i` is the member
    /// `images[i].master` translated by `images[i].shift` (empty otherwise).
    pub images: Vec<periodic::Image>,
    /// Radius of the RVE: the circle it is cut by, or half the side of a periodic cell (cm).
    pub radius: f64,
    /// Boundary particles (model indices), in polygon order.
    pub boundary: Vec<usize>,
    pub boundary_kind: Boundary,
    /// Prescribed (eliminated) DOFs: the boundary particles' for affine boundaries.
    pub pres: Prescribed,
    /// Map of the prescribed DOFs, `q_p = A_p g` (rows in the order of `pres.fixed()`).
    pub a_p: Mat<f64>,
    /// Minimal boundaries: the constraint matrix `C` (k × DOFs) and `B = C · affine` (k × m),
    /// `C q = B g`.
    pub constraints: Option<(Mat<f64>, Mat<f64>)>,
    /// The boundary particles' DOFs (the stress DOFs) and their affine map `A_s`.
    pub stress_dofs: Vec<usize>,
    pub a_s: Mat<f64>,
    /// Reference centres measured from `centroid`.
    pub x: Vec<Vec2>,
    /// Area centroid of the members.
    pub centroid: Vec2,
    /// `V = V₂` (cm²).
    pub volume: f64,
    /// The contact part's multiplier of (8.37), `√(V₂/V₁)` (1 without the adjustment).
    pub contact_factor: f64,
    /// Present for small-displacement beams when the intact RVE has no contact candidate
    /// without a bond.
    pub linear: Option<LinearCache>,
    /// Candidate pairs without a bond (they may touch even in the intact RVE).
    pub loose_pairs: Vec<usize>,
    /// The sparse symbolic analysis of the interior stiffness (affine boundaries with beams).
    pub pattern: Option<Arc<SparsePattern>>,
    /// A periodic cell's ties and the sparse LU pattern of its reduced stiffness
    /// (`micro_dem::statics::tied`); `None` keeps the dense saddle-point LU.
    pub tied: Option<Arc<TiedPattern>>,
    /// Solver workspaces, one per evaluation running at a time ([`Self::workspace`]).
    pool: Mutex<Vec<Workspace>>,
}

/// A workspace of a [`Realization`]'s pool, returned to it on drop.
pub struct PooledWorkspace<'a> {
    ws: Option<Workspace>,
    pool: &'a Mutex<Vec<Workspace>>,
}

impl std::ops::Deref for PooledWorkspace<'_> {
    type Target = Workspace;
    fn deref(&self) -> &Workspace {
        self.ws.as_ref().expect("held until drop")
    }
}

impl std::ops::DerefMut for PooledWorkspace<'_> {
    fn deref_mut(&mut self) -> &mut Workspace {
        self.ws.as_mut().expect("held until drop")
    }
}

impl Drop for PooledWorkspace<'_> {
    fn drop(&mut self) {
        if let Some(ws) = self.ws.take()
            && let Ok(mut p) = self.pool.lock()
        {
            p.push(ws);
        }
    }
}

impl std::fmt::Debug for Realization {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Realization")
            .field("seed", &self.seed)
            .field("particles", &self.model.len())
            .field("boundary", &self.boundary.len())
            .field("bonds", &self.model.bonds().len())
            .field("volume", &self.volume)
            .finish()
    }
}

impl Realization {
    /// Generates and cuts the RVE of `spec` with the seeded generator `seed`.
    pub fn build(spec: &RveSpec, seed: u64) -> Result<Self, SpecError> {
        if spec.size < 3 {
            return Err(spec_err(
                "size",
                format!("RVE_{} is too small: RVE_k needs k ≥ 3", spec.size),
            ));
        }
        if spec.order == Order::Gradient && spec.size < MIN_GRADIENT_SIZE {
            return Err(spec_err(
                "size",
                format!(
                    "RVE_{} is too small for the gradient order: it needs RVE_{MIN_GRADIENT_SIZE} or larger (two particle rings about the base, so that the quadratic boundary field is resolved)",
                    spec.size
                ),
            ));
        }
        if !(spec.spacing.is_finite() && spec.spacing > 0.0) {
            return Err(spec_err("spacing", "must be a finite length > 0"));
        }
        if spec.boundary == Boundary::Periodic {
            return periodic::build(spec, seed);
        }
        let nside = spec.size as f64 + 4.0;
        let half = 0.5 * nside * spec.spacing;
        let region = Region::Rectangle {
            min: Vec2::new(-half, -half),
            max: Vec2::new(half, half),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let tess = dense_specimen(&region, spec.spacing, spec.irregularity, &mut rng)
            .map_err(|e| spec_err("irregularity", e.to_string()))?;
        // The lattice is the spacing's: a tessellation that is not an assembly (no cell left
        // after the clipping, as when d² overflows) is a spacing outside the geometry's range.
        let assembly = Assembly::from_tessellation(&tess).map_err(|e| {
            spec_err(
                "spacing",
                format!(
                    "a lattice of spacing {} cm gives no valid particle assembly ({e})",
                    spec.spacing
                ),
            )
        })?;
        let base = (0..tess.cells.len())
            .min_by(|&a, &b| {
                let da = tess.cells[a].centroid().norm_squared();
                let db = tess.cells[b].centroid().norm_squared();
                da.total_cmp(&db).then(a.cmp(&b))
            })
            .expect("a dense specimen has particles");
        let rve = Rve::build(&assembly, base, RveSize(spec.size))
            .map_err(|e| spec_err("size", e.to_string()))?;
        let members = rve.members.clone();
        let local_of = |k: usize| members.binary_search(&k).ok();
        let polys: Vec<_> = members.iter().map(|&k| tess.cells[k].clone()).collect();
        let mut bonds = Vec::new();
        let mut edges = Vec::new();
        for e in &tess.neighbours {
            if let (Some(i), Some(j)) = (local_of(e.i), local_of(e.j)) {
                match spec.cohesion {
                    Cohesion::Beam { .. } => bonds.push((i.min(j), i.max(j), e.length())),
                    Cohesion::Interface { .. } => edges.push((i, j, e.a, e.b)),
                    Cohesion::None => {}
                }
            }
        }
        let model = static_model(spec, &polys, &bonds, &edges)?;
        let boundary: Vec<usize> = rve.boundary_local.clone();
        let (centroid, x) = centred(&model, model.len());
        let n = model.len();
        let map_of = |dofs: &[usize]| affine_map(spec.order, &x, dofs);
        let (pres, constraints) = match (spec.boundary, spec.order) {
            (Boundary::Affine, Order::Micropolar) => (Prescribed::particles(n, &boundary), None),
            (Boundary::Affine, Order::Gradient) => {
                let mut mask = vec![false; 3 * n];
                for &b in &boundary {
                    mask[3 * b] = true;
                    mask[3 * b + 1] = true;
                }
                (Prescribed::from_mask(mask), None)
            }
            (Boundary::Minimal, Order::Micropolar) => {
                let c = minimal_constraints(&rve, &boundary, &x, n);
                let all: Vec<usize> = (0..3 * n).collect();
                let aff = map_of(&all);
                let b = &c * &aff;
                (Prescribed::from_mask(vec![false; 3 * n]), Some((c, b)))
            }
            (Boundary::Minimal, Order::Gradient) => {
                return Err(spec_err(
                    "boundary",
                    "minimal boundary conditions are implemented for the micropolar order only; use boundary = \"affine\" with order = \"gradient\"",
                ));
            }
            (Boundary::Periodic, _) => unreachable!("built by periodic::build"),
        };
        let a_p = map_of(pres.fixed());
        let stress_dofs: Vec<usize> = boundary
            .iter()
            .flat_map(|&b| [3 * b, 3 * b + 1, 3 * b + 2])
            .collect();
        let a_s = map_of(&stress_dofs);
        check_rank(&a_s, spec, rve.radius)?;
        let contact_factor = if spec.adjust_volume && spec.order == Order::Micropolar {
            1.0 / rve.perimeter_ratio()
        } else {
            1.0
        };
        let mut r = Realization {
            seed,
            order: spec.order,
            volume: rve.v2,
            model,
            assembly,
            radius: rve.radius,
            rve: Some(rve),
            members,
            images: Vec::new(),
            boundary,
            boundary_kind: spec.boundary,
            pres,
            a_p,
            constraints,
            stress_dofs,
            a_s,
            x,
            centroid,
            contact_factor,
            linear: None,
            loose_pairs: Vec::new(),
            pattern: None,
            tied: None,
            pool: Mutex::new(Vec::new()),
        };
        r.finish(spec);
        Ok(r)
    }

    /// The candidate pairs without a bond, the sparse interior pattern (affine boundaries) and the linear response of the intact realization (small-displacement beams).
    fn finish(&mut self, spec: &RveSpec) {
        self.loose_pairs = self
            .model
            .contact_candidates()
            .iter()
            .enumerate()
            .filter(|(_, p)| p.bond.is_none())
            .map(|(k, _)| k)
            .collect();
        // Granular and interface-bonded RVEs too: their tangents go to the sparse LU when
        // contacts or interfaces act in a large RVE (the bond pattern itself is then empty).
        match &self.constraints {
            None => self.pattern = SparsePattern::new(&self.model, &self.pres).map(Arc::new),
            Some((c, _)) => {
                self.tied = TiedPattern::new(&self.model, &self.pres, c.as_ref()).map(Arc::new)
            }
        }
        if spec.kinematics == BondKinematics::Linear && !self.model.bonds().is_empty() {
            self.linear = tangent::linear_cache(self);
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.model.len()
    }

    /// A solver workspace from the pool (a new one if all are in use). Which one an
    /// evaluation gets does not change its result: a workspace carries scratch and a
    /// factorization that is reused only when it is bitwise the one the evaluation would
    /// compute (`micro_dem::statics::newton`, module docs).
    pub fn workspace(&self) -> PooledWorkspace<'_> {
        let ws = self.pool.lock().ok().and_then(|mut p| p.pop());
        let ws = ws.unwrap_or_else(|| {
            let k = self.constraints.as_ref().map_or(0, |(c, _)| c.nrows());
            Workspace::with_pattern(&self.model, &self.pres, k, self.pattern.clone())
                .with_tied(self.tied.clone())
        });
        PooledWorkspace {
            ws: Some(ws),
            pool: &self.pool,
        }
    }

    /// Replaces the sparse interior pattern (e.g. by one without the sparse LU, to compare
    /// the dense path) and drops the pooled workspaces built on the old one.
    pub fn set_pattern(&mut self, pattern: Option<Arc<SparsePattern>>) {
        self.pattern = pattern;
        if let Ok(mut p) = self.pool.lock() {
            p.clear();
        }
    }

    /// Makes every tangent with contacts or interfaces, and every periodic cell's
    /// saddle-point system, take the dense LU whatever the RVE's size (the reference of
    /// comparisons and benchmarks of the sparse LU).
    pub fn use_dense_lu(&mut self) {
        let without = self
            .pattern
            .as_ref()
            .map(|p| Arc::new(SparsePattern::clone(p).without_lu()));
        self.tied = None;
        self.set_pattern(without);
    }

    /// Drops the factorizations the pooled workspaces hold (benchmarks of the cold path).
    pub fn forget_factorizations(&self) {
        if let Ok(mut p) = self.pool.lock() {
            for ws in p.iter_mut() {
                ws.forget_factorization();
            }
        }
    }

    /// The constraint right-hand side `B g` (empty for affine boundaries).
    pub fn constraint_rhs(&self, g: &[f64]) -> Vec<f64> {
        match &self.constraints {
            None => Vec::new(),
            Some((_, b)) => (0..b.nrows())
                .map(|i| (0..b.ncols()).map(|j| b[(i, j)] * g[j]).sum())
                .collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.model.is_empty()
    }

    /// The affine DOFs of every particle for the generalized coordinates `g` (the boundary
    /// field extended over the RVE; for the gradient order the rotation is the continuum's
    /// `ω = ½(u_2,1 − u_1,2)` at the centre).
    pub fn affine(&self, g: &[f64], out: &mut [f64]) {
        for (p, x) in self.x.iter().enumerate() {
            for c in 0..3 {
                let row = affine_row(self.order, *x, c);
                out[3 * p + c] = row.iter().zip(g).map(|(a, b)| a * b).sum();
            }
        }
    }

    /// RMS over the particles of the displacement fluctuation `|u − u_affine|` (cm).
    pub fn fluctuation_norm(&self, q: &[f64], g: &[f64]) -> f64 {
        let mut s = 0.0;
        let n = self.n_members();
        for (p, x) in self.x.iter().enumerate().take(n) {
            let u1: f64 = affine_row(self.order, *x, 0)
                .iter()
                .zip(g)
                .map(|(a, b)| a * b)
                .sum();
            let u2: f64 = affine_row(self.order, *x, 1)
                .iter()
                .zip(g)
                .map(|(a, b)| a * b)
                .sum();
            s += (q[3 * p] - u1).powi(2) + (q[3 * p + 1] - u2).powi(2);
        }
        (s / n as f64).sqrt()
    }
}

/// The force model of the particles `polys` with the beams `bonds` (`(i, j, h_b)`) or the
/// interfaces on `edges` (`(i, j, a, b)`), as the cohesion of `spec` says, and its contacts.
pub(crate) fn static_model(
    spec: &RveSpec,
    polys: &[micro_dem::geometry::Polygon],
    bonds: &[(usize, usize, f64)],
    edges: &[(usize, usize, Vec2, Vec2)],
) -> Result<StaticModel, SpecError> {
    let params = StaticsParams {
        beam: match spec.cohesion {
            Cohesion::Beam { material, .. } => Some(material),
            Cohesion::Interface { .. } | Cohesion::None => None,
        },
        contact_stiffness: spec.contact_stiffness,
        kinematics: spec.kinematics,
    };
    let model_err = |e: micro_dem::statics::ModelError| {
        spec_err(
            match e {
                micro_dem::statics::ModelError::ContactStiffness(_) => "contact.E_p",
                micro_dem::statics::ModelError::Interface { .. }
                | micro_dem::statics::ModelError::InterfaceSetup(_) => "interface",
                _ => "beam",
            },
            e.to_string(),
        )
    };
    let mut model = StaticModel::new(polys, bonds, params).map_err(model_err)?;
    if let Cohesion::Interface { params, n_ip } = spec.cohesion {
        model = model
            .with_interfaces(edges, &vec![params; edges.len()], n_ip)
            .map_err(model_err)?;
    }
    Ok(model)
}

/// The area centroid of the first `nm` particles of `model` (the members) and every
/// particle's reference centre measured from it.
fn centred(model: &StaticModel, nm: usize) -> (Vec2, Vec<Vec2>) {
    let areas = &model.areas()[..nm];
    let area: f64 = areas.iter().sum();
    let centroid = model.centres()[..nm]
        .iter()
        .zip(areas)
        .fold(Vec2::zeros(), |s, (c, a)| s + *a * c)
        / area;
    let x = model.centres().iter().map(|c| c - centroid).collect();
    (centroid, x)
}

/// The rows of the affine map `q_d = A g` of the DOFs `dofs` of particles at `x` (from the
/// centroid).
fn affine_map(order: Order, x: &[Vec2], dofs: &[usize]) -> Mat<f64> {
    let m = order.m();
    let mut a = Mat::<f64>::zeros(dofs.len(), m);
    for (row, &d) in dofs.iter().enumerate() {
        let aff = affine_row(order, x[d / 3], d % 3);
        for (col, v) in aff.iter().enumerate().take(m) {
            a[(row, col)] = *v;
        }
    }
    a
}

/// Row of the affine map for DOF component `c` (0: u1, 1: u2, 2: φ) of a particle at `x`.
pub fn affine_row(order: Order, x: Vec2, c: usize) -> [f64; 10] {
    let (x1, x2) = (x.x, x.y);
    let mut r = [0.0; 10];
    match (order, c) {
        (Order::Micropolar, 0) => {
            r[0] = x1;
            r[1] = x2;
        }
        (Order::Micropolar, 1) => {
            r[2] = x1;
            r[3] = x2;
        }
        (Order::Micropolar, _) => {
            r[4] = 1.0;
            r[5] = x1;
            r[6] = x2;
        }
        (Order::Gradient, 0) => {
            r[0] = x1;
            r[1] = x2;
            r[4] = 0.5 * x1 * x1;
            r[5] = x1 * x2;
            r[6] = 0.5 * x2 * x2;
        }
        (Order::Gradient, 1) => {
            r[2] = x1;
            r[3] = x2;
            r[7] = 0.5 * x1 * x1;
            r[8] = x1 * x2;
            r[9] = 0.5 * x2 * x2;
        }
        (Order::Gradient, _) => {
            // ω = ½(u2,1 − u1,2): u2,1 = H21 + G211 x1 + G212 x2, u1,2 = H12 + G112 x1 + G122 x2.
            r[2] = 0.5;
            r[1] = -0.5;
            r[7] = 0.5 * x1;
            r[8] = 0.5 * x2;
            r[5] = -0.5 * x1;
            r[6] = -0.5 * x2;
        }
    }
    r
}

/// The minimal boundary conditions (module docs) as rows over all DOFs: H (4, order of g),
/// φ̄, κ (2), mean boundary displacement (2), each normalized to an average.
fn minimal_constraints(rve: &Rve, boundary: &[usize], x: &[Vec2], n: usize) -> Mat<f64> {
    let nb = boundary.len();
    let mut c = Mat::<f64>::zeros(9, 3 * n);
    let v = rve.v2;
    let perimeter: f64 = rve.widths.iter().sum();
    for (i, &b) in boundary.iter().enumerate() {
        let prev = (i + nb - 1) % nb;
        let a = 0.5 * (rve.widths[prev] * rve.normals[prev] + rve.widths[i] * rve.normals[i]);
        let w = 0.5 * (rve.widths[prev] + rve.widths[i]);
        let (du1, du2, dphi) = (3 * b, 3 * b + 1, 3 * b + 2);
        // Σ u_i a_j = V H_ij: rows H11, H12, H21, H22.
        c[(0, du1)] = a.x / v;
        c[(1, du1)] = a.y / v;
        c[(2, du2)] = a.x / v;
        c[(3, du2)] = a.y / v;
        // Perimeter-weighted mean boundary rotation.
        c[(4, dphi)] = w / perimeter;
        // Σ φ a_j = V κ_j.
        c[(5, dphi)] = a.x / v;
        c[(6, dphi)] = a.y / v;
        // Mean boundary displacement.
        c[(7, du1)] = w / perimeter;
        c[(8, du2)] = w / perimeter;
    }
    let _ = x;
    c
}

/// Refuses a boundary map that cannot resolve every generalized coordinate (an RVE too small
/// for the order): the columns of `A`, scaled by the RVE radius, must be independent.
fn check_rank(a: &Mat<f64>, spec: &RveSpec, radius: f64) -> Result<(), SpecError> {
    let m = a.ncols();
    let scale: Vec<f64> = (0..m)
        .map(|j| match (spec.order, j) {
            (Order::Micropolar, 4) => 1.0,
            (Order::Micropolar, 5 | 6) | (_, 0..=3) => radius,
            _ => radius * radius,
        })
        .collect();
    let g = nalgebra::DMatrix::from_fn(m, m, |i, j| {
        (0..a.nrows())
            .map(|r| a[(r, i)] * a[(r, j)] / (scale[i] * scale[j]))
            .sum::<f64>()
    });
    let eig = g.symmetric_eigen().eigenvalues;
    let (lo, hi) = eig
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &e| (l.min(e), h.max(e)));
    // A NaN eigenvalue must fail too, hence not `lo <= 1e-10 * hi`.
    if lo.partial_cmp(&(1e-10 * hi)) != Some(std::cmp::Ordering::Greater) {
        return Err(spec_err(
            "size",
            format!(
                "RVE_{} is too small for the {} order: its {} boundary-DOF map has rank below {m} (eigenvalue ratio {:.2e}); use a larger RVE",
                spec.size,
                spec.order.name(),
                a.nrows(),
                lo / hi
            ),
        ));
    }
    Ok(())
}

/// The history of one RVE: DOFs, broken bonds (beams, then interfaces), the interfaces'
/// integration-point states, and the coordinates it was last solved for.
#[derive(Debug, Clone, PartialEq)]
pub struct Configuration {
    pub q: Vec<f64>,
    pub broken: Vec<bool>,
    /// The interface law's history (`micro_dem::statics::StaticModel::history_len` states;
    /// empty without interfaces): an evaluation steps from it, and its result carries the
    /// new one (module docs of `micro_dem::statics`).
    pub interface: Vec<IpState>,
    pub g: [f64; 10],
}

impl Configuration {
    /// The unloaded, intact RVE.
    pub fn virgin(real: &Realization) -> Self {
        Configuration {
            q: vec![0.0; real.model.n_dofs()],
            broken: vec![false; real.model.n_bonds()],
            interface: vec![IpState::default(); real.model.history_len()],
            g: [0.0; 10],
        }
    }

    pub fn n_broken(&self) -> usize {
        self.broken.iter().filter(|b| **b).count()
    }
}

/// What one RVE evaluation returns.
#[derive(Debug, Clone, PartialEq)]
pub struct RveResponse {
    pub order: Order,
    /// Generalized stress `Σ = (1/V) Aᵀ f_b` (module docs), `m` entries.
    pub sigma: Vec<f64>,
    /// `T` (row i, column j: `T_ij`), from the homogenization's averages.
    pub t: [[f64; 2]; 2],
    /// `M = (M1, M2)` (micropolar order).
    pub m: [f64; 2],
    /// `Q_ijk = q[i][j][k]` of (9.26) (gradient order).
    pub q: Option<[[[f64; 2]; 2]; 2]>,
    /// `∂Σ/∂g`, row-major `m × m`.
    pub tangent: Vec<f64>,
    /// Stored energy / V (kN/cm).
    pub energy_density: f64,
    /// RMS displacement fluctuation (cm).
    pub fluctuation_norm: f64,
    /// Bonds broken in this evaluation, in order.
    pub events: Vec<BreakEvent>,
    pub broken_total: usize,
    pub contacts: usize,
    /// Newton iterations (or relaxation steps) of the last equilibrium solve.
    pub iterations: usize,
    /// Dynamic relaxation took over from a stalled Newton solve.
    pub fallback: bool,
    /// A singular interior stiffness was regularized (floating particles or a mechanism).
    pub regularized: bool,
    /// Solved by the precomputed linear response.
    pub linear: bool,
}

/// Why an evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RveFailure {
    #[error("non-finite macro kinematics (component {0} of g)")]
    NonFinite(usize),
    #[error("{solver}: {source}")]
    Statics {
        solver: &'static str,
        source: StaticsError,
    },
    /// Newton stalled, the dynamic relaxation it fell back to failed too, and so did Newton
    /// restarted from where the relaxation stopped (`polish`; `None`: not tried, the
    /// relaxation ended in a non-finite state or an avalanche).
    #[error(
        "implicit RVE solver (Newton): {newton}; its dynamic-relaxation fallback: {relax}{}",
        polish_note(.polish)
    )]
    FallbackFailed {
        newton: StaticsError,
        relax: StaticsError,
        polish: Option<StaticsError>,
    },
}

fn polish_note(polish: &Option<StaticsError>) -> String {
    polish
        .as_ref()
        .map(|p| format!("; Newton from the relaxed state: {p}"))
        .unwrap_or_default()
}

/// One quasi-static solver of the RVE interior (the breaking loop calls it after every event).
pub trait RveSolver {
    fn name(&self) -> &'static str;
    #[allow(clippy::too_many_arguments)]
    fn equilibrate(
        &self,
        model: &StaticModel,
        q: &mut [f64],
        broken: &[bool],
        history: &[IpState],
        pres: &Prescribed,
        cons: Option<&Constraint<'_>>,
        ws: &mut Workspace,
    ) -> Result<EquilibriumReport, StaticsError>;
}

/// Equilibrates the interior of `q` (prescribed entries kept) with the scene's solver —
/// Newton falling back to dynamic relaxation when it stalls, if allowed — breaking bonds one
/// event at a time under `rule` (interfaces detach by their law, stepping from the committed
/// `history`). Returns the last solve's report and whether the fallback was used; appends the
/// failures to `events`.
///
/// The fallback relaxes from the predictor. A relaxation that stalls or runs out of steps has
/// usually come close to the equilibrium that Newton could not reach from the predictor (the
/// contact set there differs from the predictor's); Newton is then restarted from where the
/// relaxation stopped, and only if that fails too does the evaluation fail, with all three
/// reports.
#[allow(clippy::too_many_arguments)]
pub fn equilibrate_breaking(
    real: &Realization,
    spec: &RveSpec,
    rule: Option<&Breaking>,
    g: &[f64],
    q: &mut [f64],
    broken: &mut [bool],
    history: &[IpState],
    events: &mut Vec<BreakEvent>,
) -> Result<(EquilibriumReport, bool), RveFailure> {
    let mut ws = real.workspace();
    equilibrate_breaking_in(real, spec, rule, g, q, broken, history, events, &mut ws)
}

/// [`equilibrate_breaking`] in the workspace `ws` (of `real`).
#[allow(clippy::too_many_arguments)]
pub fn equilibrate_breaking_in(
    real: &Realization,
    spec: &RveSpec,
    rule: Option<&Breaking>,
    g: &[f64],
    q: &mut [f64],
    broken: &mut [bool],
    history: &[IpState],
    events: &mut Vec<BreakEvent>,
    ws: &mut Workspace,
) -> Result<(EquilibriumReport, bool), RveFailure> {
    let rhs = real.constraint_rhs(g);
    let cons = real.constraints.as_ref().map(|(c, _)| Constraint {
        c: c.as_ref(),
        rhs: &rhs,
    });
    let cons = cons.as_ref();
    let mut q0 = Vec::new();
    let mut fallback = false;
    let mut relax_error = None;
    let implicit = implicit::Implicit(spec.solver.newton);
    let relax = relax::Relax(spec.solver.relax);
    let max_events = spec.solver.newton.max_events;
    let rep = micro_dem::statics::break_one_at_a_time(
        &real.model,
        q,
        broken,
        history,
        rule,
        max_events,
        events,
        |q, broken| match spec.solver.kind {
            SolverKind::Relax => {
                relax.equilibrate(&real.model, q, broken, history, &real.pres, cons, ws)
            }
            SolverKind::Implicit => {
                q0.clear();
                q0.extend_from_slice(q);
                match implicit.equilibrate(&real.model, q, broken, history, &real.pres, cons, ws) {
                    Ok(r) => Ok(r),
                    Err(e @ StaticsError::NotConverged { .. }) if spec.solver.fallback => {
                        // Restart from the predictor, not from where Newton stalled.
                        q.copy_from_slice(&q0);
                        fallback = true;
                        match relax.equilibrate(
                            &real.model,
                            q,
                            broken,
                            history,
                            &real.pres,
                            cons,
                            ws,
                        ) {
                            Ok(r) => Ok(r),
                            Err(
                                r @ (StaticsError::Stalled { .. }
                                | StaticsError::NotConverged { .. }),
                            ) => implicit
                                .equilibrate(&real.model, q, broken, history, &real.pres, cons, ws)
                                .map_err(|p| {
                                    relax_error = Some((r, Some(p)));
                                    e
                                }),
                            Err(r) => {
                                relax_error = Some((r, None));
                                Err(e)
                            }
                        }
                    }
                    Err(e) => Err(e),
                }
            }
        },
    )
    .map_err(|source| match relax_error.take() {
        Some((relax, polish)) => RveFailure::FallbackFailed {
            newton: source,
            relax,
            polish,
        },
        None => RveFailure::Statics {
            solver: match spec.solver.kind {
                SolverKind::Implicit => implicit.name(),
                SolverKind::Relax => relax.name(),
            },
            source,
        },
    })?;
    Ok((rep, fallback))
}

/// Evaluates the RVE at `g` starting from the configuration `from`, writing the new
/// configuration into `to` (whose buffers are reused). `rule` is the breaking rule of this
/// material point (`None`: unbreakable).
pub fn evaluate(
    real: &Realization,
    spec: &RveSpec,
    rule: Option<&Breaking>,
    g: &[f64],
    from: &Configuration,
    to: &mut Configuration,
) -> Result<RveResponse, RveFailure> {
    let m = real.order.m();
    if let Some(k) = g.iter().take(m).position(|x| !x.is_finite()) {
        return Err(RveFailure::NonFinite(k));
    }
    to.q.clone_from(&from.q);
    to.broken.clone_from(&from.broken);
    to.interface.clone_from(&from.interface);
    to.g = [0.0; 10];
    to.g[..m].copy_from_slice(&g[..m]);
    // The linear cache is the implicit solver's factorization reused; the explicit solver
    // (the reference it is measured against) always relaxes.
    if let Some(lin) = &real.linear
        && spec.solver.kind == SolverKind::Implicit
        && !from.broken.iter().any(|b| *b)
        && let Some(resp) = tangent::linear_response(real, lin, rule, g, &mut to.q)
    {
        return Ok(resp);
    }
    // Predictor: the previous configuration plus the affine increment; boundary exact.
    let mut aff_new = vec![0.0; real.model.n_dofs()];
    let mut aff_old = vec![0.0; real.model.n_dofs()];
    real.affine(g, &mut aff_new);
    real.affine(&from.g[..m], &mut aff_old);
    for d in 0..to.q.len() {
        if real.pres.is_fixed(d) {
            to.q[d] = aff_new[d];
        } else {
            to.q[d] += aff_new[d] - aff_old[d];
        }
    }
    let mut events = Vec::new();
    let mut ws = real.workspace();
    let (rep, fallback) = equilibrate_breaking_in(
        real,
        spec,
        rule,
        g,
        &mut to.q,
        &mut to.broken,
        &from.interface,
        &mut events,
        &mut ws,
    )?;
    let resp = tangent::full_response(
        real,
        g,
        to,
        &from.interface,
        &rep,
        events,
        fallback,
        &mut ws,
    );
    if real.model.history_len() > 0 {
        real.model
            .interface_states(&to.q, &to.broken, &from.interface, &mut to.interface);
    }
    Ok(resp)
}

/// Substeps of [`evaluate_along`].
pub const PATH_SUBSTEPS: usize = 4;

/// [`evaluate`] followed along the straight path from `from.g` to `g` in `n` equal substeps,
/// each solved from the equilibrium of the one before: the equilibrium connected to the
/// committed one, where a single solve from the affine predictor may land on another (an RVE
/// with contacts can hold two equilibria at one macro strain, and which one Newton finds then
/// depends on the strain: a jump in the response; `macro_fem`'s
/// `Material::set_path_following`). Bonds that break on the way break in order; the response
/// is the last substep's, with the events and fallbacks of all.
pub fn evaluate_along(
    real: &Realization,
    spec: &RveSpec,
    rule: Option<&Breaking>,
    g: &[f64],
    from: &Configuration,
    to: &mut Configuration,
    n: usize,
) -> Result<RveResponse, RveFailure> {
    // A non-finite g makes every substep's non-finite in the same component, which
    // `evaluate` refuses.
    let m = real.order.m();
    let n = n.max(1);
    let mut at = from.clone();
    let mut events = Vec::new();
    let mut fallback = false;
    for k in 1..=n {
        let s = k as f64 / n as f64;
        let mut gk = [0.0; 10];
        for i in 0..m {
            gk[i] = if k == n {
                g[i]
            } else {
                from.g[i] + s * (g[i] - from.g[i])
            };
        }
        let mut resp = evaluate(real, spec, rule, &gk[..m], &at, to)?;
        events.append(&mut resp.events);
        fallback |= resp.fallback;
        if k == n {
            resp.events = events;
            resp.fallback = fallback;
            return Ok(resp);
        }
        at.clone_from(to);
    }
    unreachable!("the loop returns at its last substep")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spacing so large that d² overflows leaves the generator no particle: the build
    /// fails naming `spacing` (exit 2 upstream), it does not panic.
    #[test]
    fn an_overflowing_spacing_is_a_spec_error() {
        let spec = RveSpec {
            spacing: 1e300,
            ..RveSpec::seed_beam()
        };
        let e = Realization::build(&spec, 1).unwrap_err();
        assert_eq!(e.key, "spacing", "{}", e.rule);
        assert!(e.rule.contains("no particles"), "{}", e.rule);
    }
}
