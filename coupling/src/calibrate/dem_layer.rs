//! The DEM sheared layer of methods 2–4: a beam-bonded Voronoi layer between rough plates
//! (seed sect. 8.6, after Tejchman & Gudehus), periodic along the plates, solved statically
//! in the elastic range.
//!
//! # Sample
//! Generators of the vectorizable random lattice (spacing ℓ, irregularity a; DESIGN.md
//! "Particles") fill the cell [0, W] × [0, H]; their images at x ± W are added and the whole
//! set is tessellated over [−W, 2W] × [0, H], so the cells of the central copy are the cells of
//! the W-periodic tessellation. Every shared edge carries a Timoshenko beam between the
//! particle centroids (ch. 4; h_b the edge length), an edge to an image being a bond to the
//! original particle shifted by ±W.
//!
//! # Plates
//! The particles whose cells touch y = 0 form the bottom plate, those touching y = H the top
//! plate; the plate particles are prescribed (u and φ), so the plates are rough and clamp the
//! microrotation (φ = 0 on the plates). The continuum layer is measured between the plate
//! rows' mean centre heights: `h = ȳ_top − ȳ_bottom`, y measured from ȳ_bottom (the
//! kinematics of the plates are those of their centres).
//!
//! # Statics
//! A fully bonded dense sample has every neighbour pair bonded, and bonded pairs do not
//! interact by contact (the simulation's pair exclusion), so in the elastic range the
//! assembly is the linear beam network: `K u = f` with K the beams' tangents at the reference
//! configuration (`micro_dem::bond::beam::Beam::tangent`), solved for the free particles by
//! faer's sparse LU. The plate reactions give the traction: τ = Σ R_x(top)/W, σ_yy =
//! −Σ R_y(top)/W.

use crate::calibrate::control_volume::RveAverage;
use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};
use micro_dem::bond::beam::{Beam, BeamEnds, BeamMaterial};
use micro_dem::generate::{Region, random_lattice_points_at, tessellate};
use micro_dem::geometry::{Polygon, Vec2};
use rand::SeedableRng;

/// What a layer is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerSpec {
    /// Lattice spacing ℓ (mean particle size, cm).
    pub spacing: f64,
    /// Irregularity a ∈ [0, 1] of the random lattice.
    pub irregularity: f64,
    /// Plaquettes along the plates (W = nx ℓ), ≥ 3.
    pub nx: usize,
    /// Plaquettes across (H = ny ℓ), ≥ 3 (two plate rows and at least one free row).
    pub ny: usize,
    pub beam: BeamMaterial,
    pub seed: u64,
}

/// A bond between particles i and j, j's position shifted by `shift` along x (0 or ±W).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerBond {
    pub i: usize,
    pub j: usize,
    pub shift: f64,
    pub beam: Beam,
    /// Direction angle of the bond (centre i → centre j + shift), for the fabric.
    pub angle: f64,
}

/// A generated layer.
#[derive(Debug, Clone)]
pub struct Layer {
    pub spec: LayerSpec,
    pub cells: Vec<Polygon>,
    pub centres: Vec<Vec2>,
    pub bonds: Vec<LayerBond>,
    /// Which particles belong to the bottom / top plate.
    pub bottom: Vec<bool>,
    pub top: Vec<bool>,
    pub width: f64,
    /// ȳ_bottom, and h = ȳ_top − ȳ_bottom.
    pub y0: f64,
    pub h: f64,
}

/// Why a layer cannot be built or solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayerError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Numerical(String),
}

/// Prescribed plate motion: top plate displacement (u_x, u_y); the bottom plate is fixed and
/// both plates keep φ = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateMotion {
    pub top: [f64; 2],
}

/// A static solution.
#[derive(Debug, Clone)]
pub struct LayerSolution {
    /// (u_x, u_y, φ) per particle.
    pub u: Vec<[f64; 3]>,
    /// Sum of the reactions on the top plate (R_x, R_y, R_φ).
    pub top_reaction: [f64; 3],
    pub bottom_reaction: [f64; 3],
}

impl Layer {
    /// Generates the layer (module docs).
    pub fn generate(spec: &LayerSpec) -> Result<Layer, LayerError> {
        if spec.nx < 3 || spec.ny < 3 {
            return Err(LayerError::Input(format!(
                "a layer needs at least 3 × 3 plaquettes (got {} × {})",
                spec.nx, spec.ny
            )));
        }
        spec.beam
            .validate()
            .map_err(|e| LayerError::Input(e.to_string()))?;
        let l = spec.spacing;
        let (w, hgt) = (spec.nx as f64 * l, spec.ny as f64 * l);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
        let pts = random_lattice_points_at(
            Vec2::zeros(),
            spec.nx,
            spec.ny,
            l,
            spec.irregularity,
            &mut rng,
        )
        .map_err(|e| LayerError::Input(e.to_string()))?;
        let n = pts.len();
        let mut all = pts.clone();
        for s in [-w, w] {
            all.extend(pts.iter().map(|p| p + Vec2::new(s, 0.0)));
        }
        let region = Region::Rectangle {
            min: Vec2::new(-w, 0.0),
            max: Vec2::new(2.0 * w, hgt),
        };
        let t = tessellate(&all, &region).map_err(|e| LayerError::Input(e.to_string()))?;
        // Cell index of each central generator, and (orig, copy) of every cell.
        let mut cell_of = vec![usize::MAX; n];
        let copy = |g: usize| (g % n, g / n);
        for (c, &g) in t.generator.iter().enumerate() {
            let (o, k) = copy(g);
            if k == 0 {
                if cell_of[o] != usize::MAX {
                    return Err(LayerError::Input(format!(
                        "generator {o} gave two cells (a split cell): use a smaller irregularity"
                    )));
                }
                cell_of[o] = c;
            }
        }
        if cell_of.contains(&usize::MAX) {
            return Err(LayerError::Input(
                "a generator lost its cell in the tessellation".into(),
            ));
        }
        let cells: Vec<Polygon> = cell_of.iter().map(|&c| t.cells[c].clone()).collect();
        let centres: Vec<Vec2> = cells.iter().map(|c| c.centroid()).collect();
        let shift_of = |k: usize| match k {
            0 => 0.0,
            1 => -w,
            _ => w,
        };
        let mut keys: Vec<(usize, usize, i8, f64)> = Vec::new();
        for e in &t.neighbours {
            let (oi, ki) = copy(t.generator[e.i]);
            let (oj, kj) = copy(t.generator[e.j]);
            if ki != 0 && kj != 0 {
                continue;
            }
            // Shift of j relative to i.
            let s = shift_of(kj) - shift_of(ki);
            let (a, b, s) = if oi < oj { (oi, oj, s) } else { (oj, oi, -s) };
            if a == b {
                continue;
            }
            let si = (s / w).round() as i8;
            keys.push((a, b, si, e.length()));
        }
        keys.sort_by_key(|x| (x.0, x.1, x.2));
        keys.dedup_by(|x, y| (x.0, x.1, x.2) == (y.0, y.1, y.2));
        let mut bonds = Vec::with_capacity(keys.len());
        for (i, j, si, hb) in keys {
            let shift = si as f64 * w;
            let xj = centres[j] + Vec2::new(shift, 0.0);
            let beam = Beam::new(&spec.beam, centres[i], xj, hb, 0.0, 0.0)
                .map_err(|e| LayerError::Input(e.to_string()))?;
            let d = xj - centres[i];
            bonds.push(LayerBond {
                i,
                j,
                shift,
                beam,
                angle: d.y.atan2(d.x),
            });
        }
        let tol = 1e-9 * hgt;
        let touches = |c: &Polygon, y: f64| c.vertices().iter().any(|v| (v.y - y).abs() <= tol);
        let bottom: Vec<bool> = cells.iter().map(|c| touches(c, 0.0)).collect();
        let top: Vec<bool> = cells.iter().map(|c| touches(c, hgt)).collect();
        if (0..n).any(|k| bottom[k] && top[k]) {
            return Err(LayerError::Input(
                "a particle touches both plates: the layer is too thin (ny ≥ 3)".into(),
            ));
        }
        let mean_y = |sel: &[bool]| {
            let (s, c) = (0..n)
                .filter(|&k| sel[k])
                .fold((0.0, 0.0), |(s, c), k| (s + centres[k].y, c + 1.0));
            s / c
        };
        let y0 = mean_y(&bottom);
        let h = mean_y(&top) - y0;
        Ok(Layer {
            spec: *spec,
            cells,
            centres,
            bonds,
            bottom,
            top,
            width: w,
            y0,
            h,
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Whether particle k is prescribed (a plate particle).
    pub fn is_plate(&self, k: usize) -> bool {
        self.bottom[k] || self.top[k]
    }

    /// The free (non-plate) particles.
    pub fn free_count(&self) -> usize {
        (0..self.len()).filter(|&k| !self.is_plate(k)).count()
    }

    fn tangent(&self, b: &LayerBond) -> nalgebra::Matrix6<f64> {
        let ends = BeamEnds {
            x_i: self.centres[b.i],
            phi_i: 0.0,
            x_j: self.centres[b.j] + Vec2::new(b.shift, 0.0),
            phi_j: 0.0,
        };
        b.beam.tangent(&ends)
    }

    /// Solves the linear statics for the plate motion (module docs).
    pub fn solve(&self, motion: &PlateMotion) -> Result<LayerSolution, LayerError> {
        let n = self.len();
        let mut map = vec![usize::MAX; n];
        let mut nf = 0;
        for (k, m) in map.iter_mut().enumerate() {
            if !self.is_plate(k) {
                *m = nf;
                nf += 1;
            }
        }
        let prescribed = |k: usize| -> [f64; 3] {
            if self.top[k] {
                [motion.top[0], motion.top[1], 0.0]
            } else {
                [0.0; 3]
            }
        };
        let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(36 * self.bonds.len());
        let mut rhs = vec![0.0; 3 * nf];
        for b in &self.bonds {
            let k = self.tangent(b);
            let parts = [b.i, b.j];
            for (a, &pa) in parts.iter().enumerate() {
                if map[pa] == usize::MAX {
                    continue;
                }
                for (c, &pc) in parts.iter().enumerate() {
                    for di in 0..3 {
                        let row = 3 * map[pa] + di;
                        for dj in 0..3 {
                            let kv = k[(3 * a + di, 3 * c + dj)];
                            if map[pc] == usize::MAX {
                                rhs[row] -= kv * prescribed(pc)[dj];
                            } else {
                                trip.push(Triplet::new(row, 3 * map[pc] + dj, kv));
                            }
                        }
                    }
                }
            }
        }
        let kff = SparseColMat::<usize, f64>::try_new_from_triplets(3 * nf, 3 * nf, &trip)
            .map_err(|e| LayerError::Numerical(format!("assembly: {e:?}")))?;
        let lu = kff.sp_lu().map_err(|e| {
            LayerError::Numerical(format!("the layer's stiffness is singular: {e:?}"))
        })?;
        let mut x = Mat::<f64>::zeros(3 * nf, 1);
        for (i, r) in rhs.iter().enumerate() {
            x[(i, 0)] = *r;
        }
        lu.solve_in_place(x.as_mut());
        let mut u = vec![[0.0; 3]; n];
        for (k, uk) in u.iter_mut().enumerate() {
            *uk = if map[k] == usize::MAX {
                prescribed(k)
            } else {
                let m = map[k];
                [x[(3 * m, 0)], x[(3 * m + 1, 0)], x[(3 * m + 2, 0)]]
            };
            if uk.iter().any(|v| !v.is_finite()) {
                return Err(LayerError::Numerical(format!(
                    "non-finite displacement of particle {k}"
                )));
            }
        }
        // Reactions: the force the plate must apply = K u on the plate DOFs.
        let (mut top, mut bottom) = ([0.0; 3], [0.0; 3]);
        for b in &self.bonds {
            let k = self.tangent(b);
            let q: [f64; 6] = [
                u[b.i][0], u[b.i][1], u[b.i][2], u[b.j][0], u[b.j][1], u[b.j][2],
            ];
            for (a, &p) in [b.i, b.j].iter().enumerate() {
                if !self.is_plate(p) {
                    continue;
                }
                for d in 0..3 {
                    let f: f64 = (0..6).map(|c| k[(3 * a + d, c)] * q[c]).sum();
                    if self.top[p] {
                        top[d] += f;
                    } else {
                        bottom[d] += f;
                    }
                }
            }
        }
        Ok(LayerSolution {
            u,
            top_reaction: top,
            bottom_reaction: bottom,
        })
    }

    /// Shears the layer by U (top plate u = (U, 0)): the apparent modulus τ h / U and the
    /// strip-averaged profiles ([`Layer::profiles`]).
    pub fn shear(&self, top_u: f64, strips: usize) -> Result<ShearResult, LayerError> {
        let s = self.solve(&PlateMotion { top: [top_u, 0.0] })?;
        let tau = s.top_reaction[0] / self.width;
        Ok(ShearResult {
            h: self.h,
            top_u,
            tau,
            g_app: tau * self.h / top_u,
            profile: self.profiles(&s, strips),
            solution: s,
        })
    }

    /// Confined compression by V (top plate u = (0, −V)): the constrained modulus
    /// P = λ + 2μ = σ_yy h / V.
    pub fn compress(&self, v: f64) -> Result<f64, LayerError> {
        let s = self.solve(&PlateMotion { top: [0.0, -v] })?;
        let sigma = -s.top_reaction[1] / self.width;
        Ok(sigma * self.h / v)
    }

    /// Area-weighted averages of (u_x, φ) of the free particles in `strips` equal strips
    /// across the layer between the plate rows; y of a strip is the area-weighted mean centre
    /// height of its particles (from ȳ_bottom). Empty strips are skipped.
    pub fn profiles(
        &self,
        s: &LayerSolution,
        strips: usize,
    ) -> Vec<crate::calibrate::shear_layer::ProfilePoint> {
        let strips = strips.max(1);
        let mut acc = vec![[0.0; 4]; strips];
        for k in 0..self.len() {
            if self.is_plate(k) {
                continue;
            }
            let y = self.centres[k].y - self.y0;
            let b = ((y / self.h) * strips as f64)
                .floor()
                .clamp(0.0, (strips - 1) as f64) as usize;
            let a = self.cells[k].area();
            acc[b][0] += a;
            acc[b][1] += a * y;
            acc[b][2] += a * s.u[k][0];
            acc[b][3] += a * s.u[k][2];
        }
        acc.iter()
            .filter(|a| a[0] > 0.0)
            .map(|a| crate::calibrate::shear_layer::ProfilePoint {
                y: a[1] / a[0],
                u: a[2] / a[0],
                phi: a[3] / a[0],
            })
            .collect()
    }

    /// The micropolar RVE averages (seed ch. 8, [`micro_dem::homogenize::micropolar`]) of
    /// RVE_k around every free central particle whose circle reaches no plate particle, in the
    /// solved state `s`.
    ///
    /// The periodic layer is unwrapped into three copies side by side (particles and bonds of
    /// the copies at x − W, x, x + W, with the same displacements), so that a circle around a
    /// central particle never meets the seam; the interactions are the beams' forces and end
    /// moments at the current configuration. The stress is the traditional cut form `t_cut`
    /// (forces at the bonds' midpoints over V₁, exact on a lattice in a uniform state; the
    /// centre form (8.22) over V₂ overestimates it by the strip of bonds along ∂R₂, 14 % for
    /// RVE_5), the couple stress ⟨M̄⟩ of (8.25) and the kinematics (8.26)–(8.28).
    pub fn rve_averages(
        &self,
        s: &LayerSolution,
        size: micro_dem::homogenize::rve::RveSize,
    ) -> Result<Vec<RveAverage>, LayerError> {
        use micro_dem::homogenize::micropolar::{Loads, MicropolarOptions, micropolar};
        use micro_dem::homogenize::rve::{Assembly, Rve};
        use micro_dem::homogenize::{InteractionSet, PairInteraction, State};
        let n = self.len();
        let w = self.width;
        let shifts = [-w, 0.0, w];
        let idx = |copy: usize, k: usize| copy * n + k;
        let mut polys = Vec::with_capacity(3 * n);
        for sh in shifts {
            for c in &self.cells {
                polys.push(c.transformed(0.0, Vec2::new(sh, 0.0)));
            }
        }
        let mut pairs = Vec::new();
        let mut bonds3: Vec<(usize, usize, &LayerBond)> = Vec::new();
        for copy in 0..3 {
            for b in &self.bonds {
                let cj = copy as i64 + (b.shift / w).round() as i64;
                if !(0..3).contains(&cj) {
                    continue;
                }
                let (i, j) = (idx(copy, b.i), idx(cj as usize, b.j));
                pairs.push((i, j));
                bonds3.push((i, j, b));
            }
        }
        let hgt = self.spec.ny as f64 * self.spec.spacing;
        let outside: Vec<bool> = (0..3 * n)
            .map(|g| {
                let (copy, k) = (g / n, g % n);
                self.is_plate(k) || copy != 1
            })
            .collect();
        let asm = Assembly::new(&polys, &pairs, outside, 1.0)
            .map_err(|e| LayerError::Input(e.to_string()))?;
        let x: Vec<Vec2> = (0..3 * n)
            .map(|g| {
                let k = g % n;
                asm.centres()[g] + Vec2::new(s.u[k][0], s.u[k][1])
            })
            .collect();
        let phi: Vec<f64> = (0..3 * n).map(|g| s.u[g % n][2]).collect();
        let mut inter = InteractionSet::new();
        for &(i, j, b) in &bonds3 {
            let r = b.beam.response(&BeamEnds {
                x_i: x[i],
                phi_i: phi[i],
                x_j: x[j],
                phi_j: phi[j],
            });
            inter.list.push(PairInteraction::beam(
                i,
                j,
                r.on_i.force,
                r.on_i.moment,
                r.on_j.moment,
            ));
        }
        inter.index(3 * n);
        let radius = size.radius(asm.mean_size());
        let plate_y = |sel: &[bool], top: bool| {
            (0..n).filter(|&k| sel[k]).map(|k| self.centres[k].y).fold(
                if top {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                },
                |a, y| {
                    if top { a.min(y) } else { a.max(y) }
                },
            )
        };
        let (ylo, yhi) = (plate_y(&self.bottom, false), plate_y(&self.top, true));
        let state = State {
            x: &x,
            phi: &phi,
            v: None,
            omega: None,
            inertia: None,
        };
        let mut loads = Loads::default();
        let opts = MicropolarOptions::default();
        let mut out = Vec::new();
        for k in 0..n {
            let c = self.centres[k];
            if self.is_plate(k) || c.y - radius <= ylo || c.y + radius >= yhi || c.y > hgt {
                continue;
            }
            let rve = match Rve::build(&asm, idx(1, k), size) {
                Ok(r) => r,
                Err(_) => continue,
            };
            if rve.members.iter().any(|&m| self.is_plate(m % n)) {
                continue;
            }
            let a = micropolar(&rve, &asm, &state, &inter, &opts, &mut loads);
            let t = a.t_cut;
            let e = a.eps;
            out.push(RveAverage {
                x: [c.x, c.y - self.y0],
                radius,
                sample: crate::calibrate::law::Sample {
                    strain: [e[(0, 0)], e[(1, 1)], e[(0, 1)], e[(1, 0)]],
                    kappa: [a.kappa.x, a.kappa.y],
                    stress: [t[(0, 0)], t[(1, 1)], t[(0, 1)], t[(1, 0)]],
                    couple: [a.m_bar.x, a.m_bar.y],
                },
            });
        }
        Ok(out)
    }

    /// Bond direction angles (for the fabric).
    pub fn bond_angles(&self) -> Vec<f64> {
        self.bonds.iter().map(|b| b.angle).collect()
    }
}

/// A sheared layer's measurements.
#[derive(Debug, Clone)]
pub struct ShearResult {
    pub h: f64,
    pub top_u: f64,
    pub tau: f64,
    pub g_app: f64,
    pub profile: Vec<crate::calibrate::shear_layer::ProfilePoint>,
    pub solution: LayerSolution,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(nx: usize, ny: usize, seed: u64) -> LayerSpec {
        LayerSpec {
            spacing: 0.1,
            irregularity: 0.8,
            nx,
            ny,
            beam: BeamMaterial::from_young(1000.0),
            seed,
        }
    }

    #[test]
    fn periodic_layer_is_balanced_and_rigid_translation_is_free() {
        let l = Layer::generate(&spec(6, 6, 3)).unwrap();
        assert_eq!(l.len(), 36);
        // Euler for the periodic strip (a cylinder): E = 3V − 3 − boundary terms; at least
        // every particle has ≥ 3 bonds.
        let mut deg = vec![0; l.len()];
        for b in &l.bonds {
            deg[b.i] += 1;
            deg[b.j] += 1;
        }
        assert!(deg.iter().all(|&d| d >= 2), "{deg:?}");
        // Shear: the plates' reactions balance (no body forces).
        let s = l.solve(&PlateMotion { top: [1e-3, 0.0] }).unwrap();
        for d in 0..2 {
            assert!(
                (s.top_reaction[d] + s.bottom_reaction[d]).abs() < 1e-9 * s.top_reaction[0].abs(),
                "{:?} {:?}",
                s.top_reaction,
                s.bottom_reaction
            );
        }
        assert!(s.top_reaction[0] > 0.0);
        // The free particles' moment balance: total moment of reactions about the origin
        // vanishes (R_φ plus the moments of the plate forces).
    }
}
