//! The periodic RVE: a square cell of `k × k` plaquettes of the vectorizable random lattice
//! (side `L = k d`, `k²` particles), tessellated periodically, whose fluctuations repeat from
//! one cell to the next — the second boundary condition the FE² issue welcomes, against the
//! cut circle of sect. 8.4.1 with affine boundary particles.
//!
//! # The cell
//! The `k²` generating points of one cell are repeated on the 3 × 3 tiling of cells and the
//! tiling is tessellated; the cells of the central copy's points are the *members*, exactly
//! the Voronoi cells of the infinite periodic point set (their areas sum to `L²`, and a generic
//! periodic Voronoi tessellation has `3k²` edges: on the torus `V − E + F = 0` with three edges
//! at every vertex). A member's neighbour across the cell boundary is the *image* of another
//! member `j` translated by a lattice vector `s = (p L, q L)`. Every pair across the boundary
//! is kept once, on the side where `s` points into the half-plane `p > 0` or `p = 0, q > 0`:
//! the images are the neighbours of the central copy in the tiles (1, 0), (0, 1), (1, 1) and
//! (1, −1) that share an edge with a member (a bond) or lie within contact reach of one, and
//! interactions between two images are dropped (the pair they stand for is already there
//! between a member and an image). So each bond and each contact of the periodic assembly acts
//! once, and the force model is the one of [`micro_dem::statics`] unchanged.
//!
//! # Kinematics and stress
//! With `u = H X + w̃`, `φ = φ̄ + κ·X + φ̃` and `(w̃, φ̃)` periodic, an image follows its member:
//! `u_img = u_j + H s`, `φ_img = φ_j + κ·s` — three linear constraints per image, `C q = B g`
//! with `B = C · affine` as for the minimal boundary conditions — and three more fix the
//! area-weighted mean of the members: mean displacement `H X̄ = 0` (about the members' area
//! centroid) and mean rotation `φ̄`, which a periodic fluctuation cannot fix by itself (a
//! uniform rotation is periodic; the micropolar continuum prescribes it as its own field).
//! The constraints enter by Lagrange multipliers ([`micro_dem::statics::Constraint`]).
//!
//! With `r` the internal forces at equilibrium (`r = Cᵀλ`: the forces the images need to
//! follow their members, and the members' uniform share of the mean-rotation multiplier), the
//! generalized stress is `Σ = (1/V) affineᵀ r` over every DOF, `V = L²`: `T_ij = (1/V) Σ f_i s_j`
//! over the images (the classical periodic average of the forces across the cell boundary),
//! `M_j = (1/V) Σ m s_j`, and the φ̄ row `T12 − T21` — work-conjugate to `g`, and its tangent is
//! the condensation with the constraints ([`micro_dem::statics::condense`]). There is no
//! volume adjustment: the particles fill the cell exactly (`V₁ = V₂ = L²`).
//!
//! # Limits
//! Micropolar order only: the quadratic field of the gradient order is not periodic-compatible
//! without further constraints on the fluctuation (refused with the key `boundary`). A linear
//! rotation field `κ·X` is imposed through the images' rotations as it is through the boundary
//! particles of an affine RVE; the displacement fluctuation it drives is periodic by
//! construction, so the curvature response of a periodic cell is a property of the cell size
//! (measured in `tests/rve_periodic.rs`).

use super::{
    Boundary, Configuration, Order, Realization, RveSpec, SpecError, affine_map, centred,
    check_rank, spec_err, static_model,
};
use faer::Mat;
use micro_dem::generate::{Region, random_lattice_points_at, tessellate};
use micro_dem::geometry::Vec2;
use micro_dem::homogenize::rve::Assembly;
use micro_dem::statics::Prescribed;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::sync::Mutex;

/// A particle of the model that stands for member `master` translated by `shift` (cm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Image {
    pub master: usize,
    pub shift: Vec2,
}

/// The tiles whose copies may be images: the half-plane `p > 0` or `p = 0, q > 0` (module doc).
const IMAGE_TILES: [(i32, i32); 4] = [(1, 0), (0, 1), (1, 1), (1, -1)];

/// Index of tile `(p, q)` ∈ {−1, 0, 1}² in the tiling.
fn tile(p: i32, q: i32) -> usize {
    ((q + 1) * 3 + (p + 1)) as usize
}

/// Builds the periodic RVE of `spec` (module doc) with the seeded generator `seed`.
pub(super) fn build(spec: &RveSpec, seed: u64) -> Result<Realization, SpecError> {
    if spec.order != Order::Micropolar {
        return Err(spec_err(
            "boundary",
            "periodic boundary conditions are implemented for the micropolar order only (a quadratic field is not periodic-compatible); use boundary = \"affine\" with order = \"gradient\"",
        ));
    }
    let k = spec.size as usize;
    let d = spec.spacing;
    let side = k as f64 * d;
    if !(side.is_finite() && (3.0 * side).is_finite() && side * side < f64::MAX / 16.0) {
        return Err(spec_err(
            "spacing",
            format!("a periodic cell of {k} × {k} spacings of {d} cm is not representable"),
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let origin = Vec2::new(-0.5 * side, -0.5 * side);
    let cell_points = random_lattice_points_at(origin, k, k, d, spec.irregularity, &mut rng)
        .map_err(|e| spec_err("irregularity", e.to_string()))?;
    let n0 = cell_points.len();
    let mut points = Vec::with_capacity(9 * n0);
    for q in -1..=1 {
        for p in -1..=1 {
            let s = Vec2::new(f64::from(p) * side, f64::from(q) * side);
            points.extend(cell_points.iter().map(|x| x + s));
        }
    }
    let region = Region::Rectangle {
        min: Vec2::new(-1.5 * side, -1.5 * side),
        max: Vec2::new(1.5 * side, 1.5 * side),
    };
    let tess = tessellate(&points, &region).map_err(|e| spec_err("spacing", e.to_string()))?;
    let mut cell_of = vec![usize::MAX; points.len()];
    for (c, &g) in tess.generator.iter().enumerate() {
        cell_of[g] = c;
    }
    let centre = tile(0, 0);
    let members: Vec<usize> = (0..n0).map(|i| cell_of[centre * n0 + i]).collect();
    if members.contains(&usize::MAX) {
        return Err(spec_err(
            "irregularity",
            "a generating point of the periodic cell has no Voronoi cell",
        ));
    }
    let member_area: f64 = members.iter().map(|&c| tess.cells[c].area()).sum();
    if ((member_area - side * side) / (side * side)).abs() > 1e-9 {
        return Err(spec_err(
            "spacing",
            format!(
                "the periodic tessellation does not fill its cell: the members cover {member_area:.12e} cm² of {:.12e}",
                side * side
            ),
        ));
    }
    // Candidate images: every copy in the image tiles whose centre lies within 2.5 spacings
    // of the cell (a neighbour of a member, or near enough to touch one); those without a bond
    // or a contact candidate to a member are dropped by the second pass.
    let mut candidates = Vec::new();
    for &(p, q) in &IMAGE_TILES {
        let t = tile(p, q);
        let s = Vec2::new(f64::from(p) * side, f64::from(q) * side);
        for i in 0..n0 {
            let c = cell_of[t * n0 + i];
            if c == usize::MAX {
                continue;
            }
            let x = tess.cells[c].centroid();
            let out = Vec2::new(
                (x.x.abs() - 0.5 * side).max(0.0),
                (x.y.abs() - 0.5 * side).max(0.0),
            );
            if out.norm() <= 2.5 * d {
                candidates.push((
                    c,
                    Image {
                        master: i,
                        shift: s,
                    },
                ));
            }
        }
    }
    let (model, cells, images) = {
        let first = model_of(spec, &tess, &members, &candidates)?;
        let nm = members.len();
        let mut needed = vec![false; candidates.len()];
        for (_, j) in member_image_pairs(&first.0, nm, true) {
            needed[j - nm] = true;
        }
        let kept: Vec<_> = candidates
            .iter()
            .zip(&needed)
            .filter(|(_, n)| **n)
            .map(|(c, _)| *c)
            .collect();
        model_of(spec, &tess, &members, &kept)?
    };
    let n = model.len();
    let nm = members.len();
    let (centroid, x) = centred(&model, nm);
    let m = spec.order.m();
    let all: Vec<usize> = (0..3 * n).collect();
    let aff = affine_map(spec.order, &x, &all);
    let c = constraints(&model, &images, nm);
    let b = &c * &aff;
    // The members that interact with an image: the cell's boundary particles.
    let mut on_boundary = vec![false; nm];
    for (i, j) in member_image_pairs(&model, nm, false) {
        on_boundary[i] = true;
        on_boundary[images[j - nm].master] = true;
    }
    let boundary: Vec<usize> = (0..nm).filter(|&i| on_boundary[i]).collect();
    let a_s = aff.clone();
    check_rank(&a_s, spec, 0.5 * side)?;
    let assembly = Assembly::from_tessellation(&tess).map_err(|e| {
        spec_err(
            "spacing",
            format!("the periodic tiling gives no valid particle assembly ({e})"),
        )
    })?;
    let mut r = Realization {
        seed,
        order: spec.order,
        volume: side * side,
        model,
        assembly,
        radius: 0.5 * side,
        rve: None,
        members: cells,
        images,
        boundary,
        boundary_kind: Boundary::Periodic,
        pres: Prescribed::from_mask(vec![false; 3 * n]),
        a_p: Mat::zeros(0, m),
        constraints: Some((c, b)),
        stress_dofs: all,
        a_s,
        x,
        centroid,
        contact_factor: 1.0,
        linear: None,
        loose_pairs: Vec::new(),
        pattern: None,
        tied: None,
        pool: Mutex::new(Vec::new()),
    };
    r.finish(spec);
    Ok(r)
}

/// The force model of the members (model particles `0..members.len()`, in generator order)
/// and the `images` (after them): bonds and interfaces on the tessellation's shared edges
/// between two members or a member and an image, contacts likewise.
#[allow(clippy::type_complexity)]
fn model_of(
    spec: &RveSpec,
    tess: &micro_dem::generate::Tessellation,
    members: &[usize],
    images: &[(usize, Image)],
) -> Result<(micro_dem::statics::StaticModel, Vec<usize>, Vec<Image>), SpecError> {
    let cells: Vec<usize> = members
        .iter()
        .copied()
        .chain(images.iter().map(|(c, _)| *c))
        .collect();
    let nm = members.len();
    let local: HashMap<usize, usize> = cells.iter().enumerate().map(|(k, &c)| (c, k)).collect();
    let polys: Vec<_> = cells.iter().map(|&c| tess.cells[c].clone()).collect();
    let mut bonds = Vec::new();
    let mut edges = Vec::new();
    for e in &tess.neighbours {
        let (Some(&i), Some(&j)) = (local.get(&e.i), local.get(&e.j)) else {
            continue;
        };
        if i >= nm && j >= nm {
            continue;
        }
        match spec.cohesion {
            super::Cohesion::Beam { .. } => bonds.push((i.min(j), i.max(j), e.length())),
            super::Cohesion::Interface { .. } => edges.push((i, j, e.a, e.b)),
            super::Cohesion::None => {}
        }
    }
    let mut model = static_model(spec, &polys, &bonds, &edges)?;
    model.retain_contact_candidates(|i, j| i < nm || j < nm);
    Ok((model, cells, images.iter().map(|(_, im)| *im).collect()))
}

/// The pairs `(member, image)` of `model` (members `0..nm`) joined by a bond (beam or
/// interface) or, with `contacts`, by a contact candidate.
fn member_image_pairs(
    model: &micro_dem::statics::StaticModel,
    nm: usize,
    contacts: bool,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    let bonds = model.bonds().iter().map(|b| (b.i, b.j));
    let interfaces = model.interfaces().iter().map(|e| (e.i, e.j));
    let candidates = model
        .contact_candidates()
        .iter()
        .filter(move |_| contacts)
        .map(|p| (p.i, p.j));
    bonds
        .chain(interfaces)
        .chain(candidates)
        .map(|(i, j)| (i.min(j), i.max(j)))
        .filter(move |&(i, j)| i < nm && j >= nm)
}

/// The periodic constraints (module doc) as rows over all DOFs: per image its three DOFs minus
/// its member's, then the members' area-weighted mean displacement (2) and rotation.
fn constraints(model: &micro_dem::statics::StaticModel, images: &[Image], nm: usize) -> Mat<f64> {
    let n = model.len();
    let ni = images.len();
    let mut c = Mat::<f64>::zeros(3 * ni + 3, 3 * n);
    for (i, im) in images.iter().enumerate() {
        let g = nm + i;
        for comp in 0..3 {
            c[(3 * i + comp, 3 * g + comp)] = 1.0;
            c[(3 * i + comp, 3 * im.master + comp)] = -1.0;
        }
    }
    let areas = &model.areas()[..nm];
    let total: f64 = areas.iter().sum();
    for (p, a) in areas.iter().enumerate() {
        for comp in 0..3 {
            c[(3 * ni + comp, 3 * p + comp)] = a / total;
        }
    }
    c
}

impl Realization {
    /// Number of members (the particles of the RVE; a periodic cell's images excluded).
    pub fn n_members(&self) -> usize {
        self.model.len() - self.images.len()
    }
}

impl Configuration {
    /// Whether every image of a periodic cell follows its member at `g` to `tol` (cm, rad):
    /// `u_img − u_j = H s`, `φ_img − φ_j = κ·s` (always true without images).
    pub fn is_periodic(&self, real: &Realization, tol: f64) -> bool {
        let nm = real.n_members();
        real.images.iter().enumerate().all(|(i, im)| {
            let (a, b) = (3 * (nm + i), 3 * im.master);
            let s = im.shift;
            let g = &self.g;
            let du = [
                g[0] * s.x + g[1] * s.y,
                g[2] * s.x + g[3] * s.y,
                g[5] * s.x + g[6] * s.y,
            ];
            (0..3).all(|c| (self.q[a + c] - self.q[b + c] - du[c]).abs() <= tol)
        })
    }
}
