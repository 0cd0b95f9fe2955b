//! The shared benchmark problems of FE_PROBLEMS.md, solvable on any given mesh from Rust:
//! the quarter plate with a hole (H) and the Cosserat shear layer (S). These are the
//! functions the FEniCSx comparison and the benchmarks call; the CLI scenes use them too.

use crate::analytic::HoleField;
use crate::assembly::Model;
use crate::bc::{Axis, BoundaryConditions, Component, Load, Symmetry};
use crate::element::ElementType;
use crate::error::FemError;
use crate::material::{
    Formulation, LinearElastic, LinearMicropolar, Material, MicropolarConstants,
};
use crate::post;
use crate::solve::{FillOrdering, Solver, SolverOptions};
use meshes::Mesh;
use std::sync::Arc;

/// Engineering constants of the linear micropolar law (DESIGN.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Engineering {
    pub e: f64,
    pub nu: f64,
    pub n: f64,
    pub l_b: f64,
}

impl Engineering {
    pub fn constants(&self) -> MicropolarConstants {
        MicropolarConstants::from_engineering(self.e, self.nu, self.n, self.l_b)
    }
}

/// A solved linear problem: nodal fields, reactions and energy.
#[derive(Debug, Clone)]
pub struct Solution {
    pub element: String,
    pub dofs: usize,
    pub elements: usize,
    /// u at every mesh node (zero at nodes without DOFs).
    pub u: Vec<[f64; 2]>,
    /// φ at every mesh node (interpolated at mid-nodes for lower-order φ; empty if classical).
    pub phi: Vec<f64>,
    /// Mesh nodes that carry a φ DOF.
    pub phi_nodes: Vec<usize>,
    /// (group, [R_x, R_y, R_φ]).
    pub reactions: Vec<(String, [f64; 3])>,
    pub energy: f64,
    /// Problem scalars (`scf`, `g_app`, ...).
    pub scalars: Vec<(String, f64)>,
    /// Wall time of the timed scope (s): [`StageTimes::timed`].
    pub solve_s: f64,
    /// Wall times of the stages.
    pub stages: StageTimes,
    /// Entries and flops of the Cholesky factor (None for LU).
    pub factor: Option<crate::solve::ordering::FactorStats>,
}

/// Wall times of the stages of [`solve_linear`] (s). The timed scope, the counterpart of a
/// FEniCSx run's assembly + solve timers (whose DOF map, boundary-condition set-up and form
/// creation come before them), is everything from the sparsity pattern on; the model build
/// before it is timed apart.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// Model build: cell Jacobian checks, DOF numbering, Dirichlet data, reference loads.
    pub model_s: f64,
    /// Sparsity pattern of K_ff and the element scatter maps.
    pub pattern_s: f64,
    /// Fill-reducing ordering and symbolic Cholesky.
    pub analysis_s: f64,
    /// Numeric factorization.
    pub factor_s: f64,
    /// Triangular solves.
    pub solve_s: f64,
    /// The rest of the timed scope: the assembly of K_ff and f (with the rigid-mode energies
    /// and the stiffness check of the unloaded state), the residual assembly that confirms
    /// convergence, and the vector work of the step.
    pub assembly_s: f64,
}

impl StageTimes {
    /// The timed scope: pattern + analysis + assembly + factorization + solve.
    pub fn timed(&self) -> f64 {
        self.pattern_s + self.analysis_s + self.assembly_s + self.factor_s + self.solve_s
    }
}

impl Solution {
    pub fn scalar(&self, name: &str) -> Option<f64> {
        self.scalars.iter().find(|(n, _)| n == name).map(|x| x.1)
    }
}

fn collect<M: Material>(s: &Solver<'_, M>, m: &Model) -> Solution {
    let phi_nodes: Vec<usize> = (0..m.nodes.len())
        .filter(|&n| m.dofs.phi[n].is_some())
        .collect();
    Solution {
        element: m.etype.name(),
        dofs: m.dofs.n_dofs,
        elements: m.elements.len(),
        u: m.nodal_u(&s.u),
        phi: if m.etype.phi.is_some() {
            m.nodal_phi(&s.u)
        } else {
            Vec::new()
        },
        phi_nodes,
        reactions: s.reactions(),
        energy: s.energy,
        scalars: Vec::new(),
        solve_s: 0.0,
        stages: StageTimes::default(),
        factor: s.lin.stats,
    }
}

/// Solves a linear problem in one load step and hands the solver to `post` for scalars.
pub fn solve_linear<M: Material>(
    mesh: Mesh,
    element: ElementType,
    material: &M,
    bc: &BoundaryConditions,
    post: impl FnOnce(&Solver<'_, M>, &Model) -> Vec<(String, f64)>,
) -> Result<Solution, FemError> {
    solve_linear_with(mesh, element, material, bc, FillOrdering::default(), post)
}

/// [`solve_linear`] with the fill-reducing `ordering` of the Cholesky factorization; the
/// stage times in [`Solution::stages`], the timed scope in [`Solution::solve_s`].
pub fn solve_linear_with<M: Material>(
    mesh: Mesh,
    element: ElementType,
    material: &M,
    bc: &BoundaryConditions,
    ordering: FillOrdering,
    post: impl FnOnce(&Solver<'_, M>, &Model) -> Vec<(String, f64)>,
) -> Result<Solution, FemError> {
    let (model, mt) = Model::new_timed(mesh, element, material.formulation(), bc)?;
    let t0 = std::time::Instant::now();
    let mut s = Solver::with_ordering(&model, material, SolverOptions::default(), ordering)?;
    s.solve_to(1.0, 1, |_, _| {})?;
    let dt = t0.elapsed().as_secs_f64();
    let lin = &s.lin;
    let stages = StageTimes {
        model_s: mt.build_s,
        pattern_s: s.pattern_s,
        analysis_s: lin.analysis_s,
        factor_s: lin.factor_s,
        solve_s: lin.solve_s,
        assembly_s: dt - s.pattern_s - lin.analysis_s - lin.factor_s - lin.solve_s,
    };
    let mut sol = collect(&s, &model);
    sol.scalars = post(&s, &model);
    sol.stages = stages;
    sol.solve_s = stages.timed();
    Ok(sol)
}

/// Loading of the plate with a hole.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoleLoading {
    /// Uniform traction (T, 0) on "right", "top" free (the FEniCSx reference variant).
    Traction,
    /// The exact Cosserat field (§2.4) as Dirichlet data on "right" and "top".
    Exact,
}

/// Problem H of FE_PROBLEMS.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoleProblem {
    pub a: f64,
    pub t: f64,
    pub loading: HoleLoading,
    pub material: Engineering,
}

impl HoleProblem {
    /// The boundary conditions: symmetry on "left" and "bottom" (u_n = 0, φ = 0), the hole
    /// free, and the loading on "right"/"top".
    pub fn bc(&self, formulation: Formulation) -> BoundaryConditions {
        let mut bc = BoundaryConditions {
            symmetry: vec![
                Symmetry {
                    group: "left".into(),
                    normal: Some(Axis::X),
                },
                Symmetry {
                    group: "bottom".into(),
                    normal: Some(Axis::Y),
                },
            ],
            ..Default::default()
        };
        match self.loading {
            HoleLoading::Traction => bc.loads.push(Load::Traction {
                group: "right".into(),
                t: [self.t, 0.0],
            }),
            HoleLoading::Exact => {
                let k = self.material.constants();
                let n = if formulation == Formulation::Classical {
                    0.0
                } else {
                    self.material.n
                };
                let f =
                    HoleField::new(k.mu, self.material.nu, n, self.material.l_b, self.a, self.t);
                for g in ["right", "top"] {
                    for (i, c) in [Component::Ux, Component::Uy].into_iter().enumerate() {
                        bc.prescribe(g, c, Arc::new(move |x| f.at(x)[i]));
                    }
                    if formulation == Formulation::Micropolar {
                        bc.prescribe(g, Component::Phi, Arc::new(move |x| f.at(x)[2]));
                    }
                }
            }
        }
        bc
    }

    /// Solves on `mesh` (groups "left", "bottom", "right", "top", "hole"). A classical element
    /// name (e.g. "Q9") solves classical elasticity with E, ν. Scalars: `scf` = σ_xx at the
    /// hole node nearest (0, a) / T (nodal average of the element stresses evaluated at the
    /// node), `reaction_x_right`, `reaction_x_top`, `energy`.
    pub fn solve(&self, mesh: Mesh, element: ElementType) -> Result<Solution, FemError> {
        self.solve_with(mesh, element, FillOrdering::default())
    }

    /// [`Self::solve`] with the fill-reducing `ordering` of the Cholesky factorization.
    pub fn solve_with(
        &self,
        mesh: Mesh,
        element: ElementType,
        ordering: FillOrdering,
    ) -> Result<Solution, FemError> {
        let (a, t) = (self.a, self.t);
        let post = |s: &dyn Fn(usize) -> Option<f64>, m: &Model| {
            let hole = m
                .mesh
                .group("hole", None)
                .map(|g| m.mesh.nodes_in(g))
                .unwrap_or_default();
            let node = post::nearest_node(m, [0.0, a], &hole);
            let mut v = vec![("scf".to_string(), s(node).unwrap_or(f64::NAN) / t)];
            v.push(("hole_node_y".into(), m.nodes[node][1]));
            v
        };
        let finish = |mut sol: Solution| {
            let get = |g: &str| sol.reactions.iter().find(|r| r.0 == g).map(|r| r.1[0]);
            let rr = get("right").unwrap_or(0.0);
            let rt = get("top").unwrap_or(0.0);
            sol.scalars.push(("reaction_x_right".into(), rr));
            sol.scalars.push(("reaction_x_top".into(), rt));
            sol.scalars.push(("energy".into(), sol.energy));
            sol
        };
        if element.phi.is_none() {
            let mat = LinearElastic::new(self.material.e, self.material.nu);
            let bc = self.bc(Formulation::Classical);
            solve_linear_with(mesh, element, &mat, &bc, ordering, |s, m| {
                post(&|n| post::stress_at_node(s, n).map(|x| x.0[0][0]), m)
            })
            .map(finish)
        } else {
            let mat = LinearMicropolar::new(self.material.constants());
            let bc = self.bc(Formulation::Micropolar);
            solve_linear_with(mesh, element, &mat, &bc, ordering, |s, m| {
                post(&|n| post::stress_at_node(s, n).map(|x| x.0[0][0]), m)
            })
            .map(finish)
        }
    }
}

/// Problem S of FE_PROBLEMS.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerProblem {
    /// Top displacement U.
    pub top_u: f64,
    /// φ = 0 on both plates (true) or free microrotation, m·n = 0 (false).
    pub clamp_phi: bool,
    pub material: Engineering,
}

impl LayerProblem {
    /// bottom: u = 0 (φ = 0); top: u_x = U, u_y = 0 (φ = 0); u_y = 0 on every node of "domain".
    pub fn bc(&self) -> BoundaryConditions {
        let mut bc = BoundaryConditions::default();
        bc.fix("bottom", Component::Ux, 0.0)
            .fix("bottom", Component::Uy, 0.0)
            .fix("top", Component::Ux, self.top_u)
            .fix("top", Component::Uy, 0.0)
            .fix("domain", Component::Uy, 0.0);
        if self.clamp_phi {
            bc.fix("bottom", Component::Phi, 0.0)
                .fix("top", Component::Phi, 0.0);
        }
        bc
    }

    /// Solves on `mesh` (groups "bottom", "top", "domain"). Scalars: `g_app` = τ h / U with
    /// τ = (x-reaction on "top") / w, `tau`, `reaction_x_top`.
    pub fn solve(&self, mesh: Mesh, element: ElementType) -> Result<Solution, FemError> {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &mesh.nodes {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let mat = LinearMicropolar::new(self.material.constants());
        let u = self.top_u;
        let mut sol = solve_linear(mesh, element, &mat, &self.bc(), |_, _| Vec::new())?;
        let rx = sol
            .reactions
            .iter()
            .find(|r| r.0 == "top")
            .map_or(0.0, |r| r.1[0]);
        let tau = rx / w;
        sol.scalars = vec![
            ("g_app".into(), tau * h / u),
            ("tau".into(), tau),
            ("reaction_x_top".into(), rx),
            ("energy".into(), sol.energy),
        ];
        Ok(sol)
    }
}

/// Damage-law parameters of [`BiaxialProblem`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamageParams {
    pub k0: f64,
    pub k_f: f64,
    /// true: exponential softening; false: linear.
    pub exponential: bool,
    pub d_max: f64,
}

/// A Gaussian weakening of the damage threshold: k0 · (1 − (1 − factor) exp(−|x − c|²/r²)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imperfection {
    pub center: [f64; 2],
    pub radius: f64,
    pub factor: f64,
}

/// Plane-strain compression of a rectangular specimen [0, w] × [0, h] between smooth platens
/// (bottom: u_y = 0, u_x = 0 at "bottom_left"; top: u_y = −λ δ) with a confining traction p
/// on the sides ("left", "right"), the micropolar damage law, and an imperfection that
/// triggers a single shear band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiaxialProblem {
    /// Compression (top u_y = −λ δ, smooth platens) or shear (top u_x = λ δ, u_y = 0, bottom
    /// clamped, rough platens).
    pub shear: bool,
    /// u_y = 0 on every node of "domain" (1D shear kinematics, as problem S).
    pub constrain_uy: bool,
    pub top_displacement: f64,
    pub confinement: f64,
    pub material: Engineering,
    pub damage: DamageParams,
    pub imperfection: Imperfection,
}

/// Solver and path settings of a localization run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSettings {
    pub options: SolverOptions,
    pub arc: crate::solve::arclength::ArcLengthOptions,
    /// Stop once the force has fallen below this fraction of its peak (after the peak).
    pub stop_fraction: f64,
    /// Stop past this load factor.
    pub max_lambda: f64,
}

/// Whether `group` exists and every one of its nodes that carries `c` has it prescribed
/// (and at least one does).
pub fn prescribes(model: &Model, group: &str, c: Component) -> bool {
    let Some(g) = model.mesh.group(group, None) else {
        return false;
    };
    let dofs: Vec<usize> = model
        .mesh
        .nodes_in(g)
        .into_iter()
        .filter_map(|n| model.dofs.dof(n, c))
        .collect();
    !dofs.is_empty() && dofs.iter().all(|&d| model.free[d].is_none())
}

/// Result of a localization run.
#[derive(Debug, Clone, Default)]
pub struct LocalizationResult {
    /// (top displacement, axial force) after every converged step.
    pub curve: Vec<(f64, f64)>,
    pub peak_force: f64,
    /// Band width at the post-peak stage where the force is `stage_fraction` of its peak
    /// (linear interpolation between the two converged steps around it): the width of the
    /// region above half the peak equivalent strain across the band line fitted to the
    /// damage ([`measure_band`]; for the 1D shear kinematics [`band_width_across`]).
    pub band_width: f64,
    /// The same from the damage field (d above half its peak), which also counts the damage
    /// spread before the band formed.
    pub band_damage_width: f64,
    /// The band line at the last measured step.
    pub band: BandMeasure,
    /// Force / peak force at which the widths are given.
    pub stage_fraction: f64,
    pub max_damage: f64,
    pub steps: usize,
    pub reports: Vec<crate::solve::StepReport>,
    pub u: Vec<f64>,
    /// Gauss-point output at the end.
    pub gauss: crate::solve::GaussOutput,
    /// How the path ended.
    pub completed: bool,
}

/// A straight band fitted to a Gauss-point scalar field (damage) and its width measured
/// across it ([`measure_band`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BandMeasure {
    /// Width perpendicular to the band line.
    pub width: f64,
    /// Direction of the band line, degrees from the x axis in (−90°, 90°].
    pub angle_deg: f64,
    /// A point on the band line (the centroid of the fitted region).
    pub center: [f64; 2],
    /// Length of the part of the band the width was measured on.
    pub measured_length: f64,
}

/// Fits the band line to the region R = {f > ½ max f} of the field `fit` (damage) —
/// centroid and principal direction of its area (quadrature weight × det J per point, `area`),
/// refitted once on the points of R within three widths of the first line, which drops
/// damage away from the band — and measures the band width across that line from the field
/// `field` (damage or equivalent strain): in the central strip |s| ≤ s₀ along the line
/// (s₀ = `central` × the half length √(3 I₁/A) of R, I₁ its larger second moment: a strip of
/// length L has I₁ = A L²/12), among the points within two fitted widths of the line, the
/// area where `field` exceeds half its peak in that strip, divided by the strip length 2 s₀.
/// The band's ends (at free edges, platens, the imperfection) do not enter.
///
/// `None` when there is no band to measure: no point with `fit` > 0, or a region R of fewer
/// than two points or without extent (a single damaged point of a coarse mesh), where the
/// line, and with it the width, is undefined.
pub fn measure_band(
    x: &[[f64; 2]],
    fit: &[f64],
    field: &[f64],
    area: &[f64],
    central: f64,
) -> Option<BandMeasure> {
    let fmax = fit.iter().cloned().fold(0.0, f64::max);
    if fmax <= 0.0 {
        return None;
    }
    let inside: Vec<usize> = (0..x.len()).filter(|&i| fit[i] > 0.5 * fmax).collect();
    if inside.len() < 2 {
        return None;
    }
    let along =
        |i: usize, c: [f64; 2], t: [f64; 2]| (x[i][0] - c[0]) * t[0] + (x[i][1] - c[1]) * t[1];
    let across =
        |i: usize, c: [f64; 2], t: [f64; 2]| (x[i][0] - c[0]) * t[1] - (x[i][1] - c[1]) * t[0];
    // Line fit: (centroid, direction, strip half length s₀, width of R in the strip).
    let line = |pts: &[usize]| {
        let a: f64 = pts.iter().map(|&i| area[i]).sum();
        let mut c = [0.0; 2];
        for &i in pts {
            c[0] += area[i] * x[i][0] / a;
            c[1] += area[i] * x[i][1] / a;
        }
        let mut m = [0.0; 3];
        for &i in pts {
            let (dx, dy) = (x[i][0] - c[0], x[i][1] - c[1]);
            m[0] += area[i] * dx * dx;
            m[1] += area[i] * dx * dy;
            m[2] += area[i] * dy * dy;
        }
        let tr = 0.5 * (m[0] + m[2]);
        let det = m[0] * m[2] - m[1] * m[1];
        let i1 = tr + (tr * tr - det).max(0.0).sqrt();
        let t = if m[1].abs() > 1e-14 * tr {
            let v = [i1 - m[2], m[1]];
            let n = v[0].hypot(v[1]);
            [v[0] / n, v[1] / n]
        } else if m[0] >= m[2] {
            [1.0, 0.0]
        } else {
            [0.0, 1.0]
        };
        let s0 = central * (3.0 * i1 / a).sqrt();
        let in_strip: f64 = pts
            .iter()
            .filter(|&&i| along(i, c, t).abs() <= s0)
            .map(|&i| area[i])
            .sum();
        (c, t, s0, in_strip / (2.0 * s0))
    };
    let (c, t, _, w) = line(&inside);
    let near: Vec<usize> = inside
        .iter()
        .copied()
        .filter(|&i| across(i, c, t).abs() <= 3.0 * w)
        .collect();
    if near.len() < 2 {
        return None;
    }
    let (c, t, s0, w_fit) = line(&near);
    if !(s0 > 0.0 && w_fit.is_finite()) {
        return None;
    }
    let strip: Vec<usize> = (0..x.len())
        .filter(|&i| along(i, c, t).abs() <= s0 && across(i, c, t).abs() <= 2.0 * w_fit)
        .collect();
    let peak = strip.iter().map(|&i| field[i]).fold(0.0, f64::max);
    let width = strip
        .iter()
        .filter(|&&i| field[i] > 0.5 * peak)
        .map(|&i| area[i])
        .sum::<f64>()
        / (2.0 * s0);
    let mut angle = t[1].atan2(t[0]).to_degrees();
    if angle <= -90.0 {
        angle += 180.0;
    } else if angle > 90.0 {
        angle -= 180.0;
    }
    let m = BandMeasure {
        width,
        angle_deg: angle,
        center: c,
        measured_length: 2.0 * s0,
    };
    (m.width.is_finite() && m.angle_deg.is_finite() && c.iter().all(|v| v.is_finite())).then_some(m)
}

/// Width of a band that crosses a specimen of width `length` (e.g. the horizontal band of the
/// sheared specimen): the area of {d > ½ max d} divided by `length`.
pub fn band_width_across(d: &[f64], area: &[f64], length: f64) -> f64 {
    let dmax = d.iter().cloned().fold(0.0, f64::max);
    let a: f64 = d
        .iter()
        .zip(area)
        .filter(|(d, _)| **d > 0.5 * dmax)
        .map(|(_, a)| a)
        .sum();
    a / length
}

impl BiaxialProblem {
    /// The damage material of this problem.
    pub fn material(&self) -> crate::material::MicropolarDamage {
        let imp = self.imperfection;
        crate::material::MicropolarDamage {
            constants: self.material.constants(),
            k0: self.damage.k0,
            softening: if self.damage.exponential {
                crate::material::Softening::Exponential {
                    k_f: self.damage.k_f,
                }
            } else {
                crate::material::Softening::Linear {
                    k_f: self.damage.k_f,
                }
            },
            d_max: self.damage.d_max,
            k0_factor: Box::new(move |x| {
                let r2 = (x[0] - imp.center[0]).powi(2) + (x[1] - imp.center[1]).powi(2);
                1.0 - (1.0 - imp.factor) * (-r2 / (imp.radius * imp.radius)).exp()
            }),
        }
    }

    pub fn bc(&self) -> BoundaryConditions {
        let mut bc = BoundaryConditions::default();
        if self.shear {
            bc.fix("bottom", Component::Ux, 0.0)
                .fix("bottom", Component::Uy, 0.0)
                .fix("top", Component::Ux, self.top_displacement)
                .fix("top", Component::Uy, 0.0);
        } else {
            bc.fix("bottom", Component::Uy, 0.0)
                .fix("bottom_left", Component::Ux, 0.0)
                .fix("top", Component::Uy, -self.top_displacement);
        }
        if self.constrain_uy {
            bc.fix("domain", Component::Uy, 0.0);
        }
        if self.confinement != 0.0 {
            bc.loads.push(Load::Traction {
                group: "left".into(),
                t: [self.confinement, 0.0],
            });
            bc.loads.push(Load::Traction {
                group: "right".into(),
                t: [-self.confinement, 0.0],
            });
        }
        bc
    }

    /// The response force: −R_y (compression) or R_x (shear) on "top".
    pub fn force<M: Material>(&self, s: &Solver<'_, M>) -> f64 {
        let r = s.reaction("top").unwrap_or([0.0; 3]);
        if self.shear { r[0] } else { -r[1] }
    }

    /// Runs by arc-length until the axial force has fallen below `stop_fraction` of its peak
    /// (after the peak) or λ exceeds `max_lambda`; `on_step` sees every converged step.
    pub fn run(
        &self,
        mesh: Mesh,
        element: ElementType,
        options: SolverOptions,
        stop_fraction: f64,
        max_lambda: f64,
        on_step: impl FnMut(&Solver<'_, crate::material::MicropolarDamage>, &crate::solve::StepReport),
    ) -> Result<LocalizationResult, FemError> {
        let settings = PathSettings {
            options,
            arc: crate::solve::arclength::ArcLengthOptions::default(),
            stop_fraction,
            max_lambda,
        };
        self.run_with(mesh, element, &self.bc(), &settings, on_step)
    }

    /// [`Self::run`] with the conditions `bc` (e.g. [`Self::bc`] plus a scene's own) and the
    /// path settings. The response force is the reaction on "top" (−R_y, or R_x in shear),
    /// so "top" must prescribe that component.
    pub fn run_with(
        &self,
        mesh: Mesh,
        element: ElementType,
        bc: &BoundaryConditions,
        settings: &PathSettings,
        mut on_step: impl FnMut(
            &Solver<'_, crate::material::MicropolarDamage>,
            &crate::solve::StepReport,
        ),
    ) -> Result<LocalizationResult, FemError> {
        let mat = self.material();
        let model = Model::new(mesh, element, Formulation::Micropolar, bc)?;
        let comp = if self.shear {
            Component::Ux
        } else {
            Component::Uy
        };
        if !prescribes(&model, "top", comp) {
            return Err(FemError::Input(format!(
                "the response force of the biaxial problem is the {} reaction on `top`: the conditions must prescribe {} on `top`",
                comp.name(),
                comp.name()
            )));
        }
        let mut s = Solver::new(&model, &mat, settings.options)?;
        let mut curve = Vec::new();
        let peak = std::cell::Cell::new(0.0f64);
        let delta = self.top_displacement;
        let (stop_fraction, max_lambda) = (settings.stop_fraction, settings.max_lambda);
        // Post-peak states near the stage: (force, band, damage width).
        let mut states: Vec<(f64, BandMeasure, f64)> = Vec::new();
        let end = s.arclength(
            settings.arc,
            |s| {
                let f = self.force(s);
                let pk = peak.get();
                (pk > 0.0 && f < stop_fraction * pk && f < pk) || s.lambda > max_lambda
            },
            |s, rep| {
                let f = self.force(s);
                peak.set(peak.get().max(f));
                curve.push((s.lambda * delta, f));
                let pk = peak.get();
                if pk > 0.0 && f < pk && f <= (stop_fraction + 0.1) * pk {
                    let g = s.gauss_output();
                    let (b, dw) = self.band_of(&g, &s.model.nodes);
                    states.push((f, b, dw));
                }
                on_step(s, rep);
            },
        )?;
        let g = s.gauss_output();
        let nh = g.history_names.len();
        let d_max = (0..g.x.len())
            .map(|i| g.history[i * nh])
            .fold(0.0, f64::max);
        let pk = peak.get();
        let target = stop_fraction * pk;
        let (band, width, dwidth, stage) = match states.len() {
            0 => {
                let (b, dw) = self.band_of(&g, &model.nodes);
                let f = self.force(&s);
                (b, b.width, dw, f / pk.max(1e-300))
            }
            n => {
                let (fb, bb, db) = states[n - 1];
                match states[..n - 1].last() {
                    Some(&(fa, ba, da)) if fa >= target && fb < target && fa > fb => {
                        let t = (fa - target) / (fa - fb);
                        (
                            bb,
                            ba.width + t * (bb.width - ba.width),
                            da + t * (db - da),
                            stop_fraction,
                        )
                    }
                    _ => (bb, bb.width, db, fb / pk.max(1e-300)),
                }
            }
        };
        Ok(LocalizationResult {
            peak_force: pk,
            curve,
            band_width: width,
            band_damage_width: dwidth,
            band,
            stage_fraction: stage,
            max_damage: d_max,
            steps: s.reports.len(),
            reports: s.reports.clone(),
            u: s.u.clone(),
            gauss: g,
            completed: end == crate::solve::newton::PathEnd::Completed,
        })
    }

    /// The band of a Gauss-point output: the line fitted to the damage, the width from the
    /// equivalent strain (returned in the measure) and from the damage; with the 1D shear
    /// kinematics, the areas above half the peak divided by the specimen width.
    fn band_of(&self, g: &crate::solve::GaussOutput, nodes: &[[f64; 2]]) -> (BandMeasure, f64) {
        let nh = g.history_names.len();
        let d: Vec<f64> = (0..g.x.len()).map(|i| g.history[i * nh]).collect();
        let k: Vec<f64> = (0..g.x.len()).map(|i| g.history[i * nh + 1]).collect();
        if self.constrain_uy {
            let (lo, hi) = nodes
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p[0]), b.max(p[0]))
                });
            let b = BandMeasure {
                width: band_width_across(&k, &g.area, hi - lo),
                angle_deg: 0.0,
                center: [0.5 * (lo + hi), 0.0],
                measured_length: hi - lo,
            };
            (b, band_width_across(&d, &g.area, hi - lo))
        } else {
            // No band yet (no damage, or at one point only): width 0, as before any damage.
            let b = measure_band(&g.x, &d, &k, &g.area, 0.5).unwrap_or_default();
            let dw = measure_band(&g.x, &d, &d, &g.area, 0.5).map_or(0.0, |m| m.width);
            (b, dw)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points of a 40 × 40 grid over [0, 4]² with unit-area weights.
    fn grid() -> (Vec<[f64; 2]>, Vec<f64>) {
        let x: Vec<[f64; 2]> = (0..1600)
            .map(|k| [0.05 + 0.1 * (k % 40) as f64, 0.05 + 0.1 * (k / 40) as f64])
            .collect();
        let area = vec![0.01; x.len()];
        (x, area)
    }

    /// A planted band at 30° to the x axis through the centre, 0.6 wide: its angle within a
    /// degree and its width within the grid spacing.
    #[test]
    fn a_planted_band_is_measured() {
        let (x, area) = grid();
        let t = 30f64.to_radians();
        let d: Vec<f64> = x
            .iter()
            .map(|p| {
                let across = (p[0] - 2.0) * t.sin() - (p[1] - 2.0) * t.cos();
                if across.abs() < 0.3 { 1.0 } else { 0.0 }
            })
            .collect();
        let b = measure_band(&x, &d, &d, &area, 0.5).expect("a band");
        assert!((b.angle_deg - 30.0).abs() < 1.0, "{b:?}");
        assert!((b.width - 0.6).abs() < 0.1, "{b:?}");
    }

    /// Nothing to measure: no damage, or damage above half its peak at one point only.
    #[test]
    fn no_band_without_a_damaged_region() {
        let (x, area) = grid();
        let zero = vec![0.0; x.len()];
        assert_eq!(measure_band(&x, &zero, &zero, &area, 0.5), None);
        let mut one = zero.clone();
        one[820] = 0.3;
        one[100] = 0.1;
        assert_eq!(measure_band(&x, &one, &one, &area, 0.5), None);
        let nan = vec![f64::NAN; x.len()];
        assert_eq!(measure_band(&x, &nan, &nan, &area, 0.5), None);
    }
}
