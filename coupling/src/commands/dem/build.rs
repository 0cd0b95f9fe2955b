//! From a DEM scene to a ready simulation: the specimen (dense, or porous by deposition), the
//! walls and loading of the test, and the checks that need the particles (critical time step).

use crate::error::{FedemError, Result, Violation};
use crate::scene::dem::{DemScene, ScaleKind, Shape, TestKind};
use micro_dem::boundary::setup::{Biaxial, BiaxialParams, Layer, LayerParams};
use micro_dem::boundary::{Motion, Wall};
use micro_dem::contact::ContactLaw;
use micro_dem::deposit::{Deposited, DepositionParams, deposit, random_rotations};
use micro_dem::generate::{
    GenerateError, Region, ScaleDistribution, cut_above, dense_specimen, scale_particles,
};
use micro_dem::geometry::{Polygon, Vec2};
use micro_dem::integrate::Scheme;
use micro_dem::sim::{Dof, G_PER_CM3, ParticleSet, Sim, SimConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The stability limit γΔt of Gear's six-value predictor–corrector on ẍ = −γẋ (spectral
/// radius of its amplification matrix; `micro_dem::integrate::gear`). A single contact damps
/// the relative motion of its pair at the rate γ_n, so γ_n Δt below this bound is necessary.
pub const GEAR_DAMPING_LIMIT: f64 = 0.16;

/// The test's boundary setup.
#[derive(Debug, Clone)]
pub enum Setup {
    Biaxial(Biaxial),
    Layer(Layer, LayerParams),
    BoxFilling,
}

/// A porous preparation that was run.
#[derive(Debug, Clone)]
pub struct Preparation {
    pub deposited: Deposited,
    /// Particles before the cut.
    pub before_cut: usize,
    /// Height the heap was cut to (cm), and the box width.
    pub cut_height: f64,
    pub width: f64,
    /// Polygons kept after the cut.
    pub kept: Vec<Polygon>,
}

/// Everything the run needs.
pub struct Built {
    pub sim: Sim,
    pub setup: Setup,
    pub particles: Vec<Polygon>,
    pub preparation: Option<Preparation>,
    pub dt_crit: f64,
    /// Steps the main run may take.
    pub max_steps: u64,
}

fn input(file: &str, key: &str, rule: impl Into<String>) -> FedemError {
    FedemError::Input(vec![Violation {
        file: file.to_string(),
        key: Some(key.to_string()),
        line: None,
        rule: rule.into(),
    }])
}

fn generate_error(file: &str, e: GenerateError) -> FedemError {
    let key = match &e {
        GenerateError::Invalid { param, .. } => match *param {
            "a" => "specimen.lattice_a",
            "spacing" => "specimen.spacing",
            "scale" => "specimen.porous.scale_min",
            _ => "specimen",
        },
        GenerateError::Geometry(_) => "specimen",
    };
    input(file, key, e.to_string())
}

/// The contact law of the scene.
pub fn contact_law(s: &DemScene) -> ContactLaw {
    ContactLaw {
        e_p: s.material.e_p,
        gamma_n: s.material.gamma_n,
        gamma_t: s.material.gamma_t,
        mu: s.material.mu,
    }
}

/// The simulation settings of the scene with gravity `g` (cm/s², −y).
pub fn sim_config(s: &DemScene, g: f64) -> SimConfig {
    SimConfig {
        law: contact_law(s),
        dt: s.time.dt,
        scheme: s.time.integrator,
        skin: s.skin(),
        gravity: Vec2::new(0.0, -g),
        blowup_overlap: s.contact.blowup_overlap,
    }
}

/// Refuses Δt above the critical step √(m_min/k*) of app. B (k* = E_p, non-cohesive), and for
/// Gear a damping rate at or above its stability limit; returns Δt_crit.
pub fn check_time_step(file: &str, s: &DemScene, masses: &[f64]) -> Result<f64> {
    let c = micro_dem::integrate::critical_time_step(masses, s.material.e_p).ok_or_else(|| {
        input(
            file,
            "specimen",
            "the specimen has no particle of positive finite mass",
        )
    })?;
    let dt = s.time.dt;
    if dt > c.dt_crit {
        return Err(input(
            file,
            "time.dt",
            format!(
                "Δt = {dt:e} s exceeds the critical time step Δt_crit = √(m_min/k*) = {:.6e} s \
                 (app. B; m_min = {:.6e} kN s²/cm, particle {}; k* = E_p = {} kN/cm)",
                c.dt_crit, c.m_min, c.body, c.k_star
            ),
        ));
    }
    if s.time.integrator == Scheme::Gear {
        let g = s.material.gamma_n.max(s.material.gamma_t);
        if g * dt >= GEAR_DAMPING_LIMIT {
            return Err(input(
                file,
                "time.dt",
                format!(
                    "Δt = {dt:e} s: max(γ_n, γ_t) Δt = {:.4} is at or above {GEAR_DAMPING_LIMIT}, \
                     the stability limit of Gear's predictor–corrector for viscous forces \
                     (use Δt < {:.4e} s or integrator = \"verlet\")",
                    g * dt,
                    GEAR_DAMPING_LIMIT / g
                ),
            ));
        }
    }
    Ok(c.dt_crit)
}

/// The region of `[specimen]` (a disc is centred at (r, r)).
pub fn region(s: &DemScene) -> Region {
    let sp = &s.specimen;
    match sp.shape {
        Shape::Rectangle => Region::Rectangle {
            min: Vec2::zeros(),
            max: Vec2::new(sp.width.expect("validated"), sp.height.expect("validated")),
        },
        Shape::Disc => {
            let r = sp.radius.expect("validated");
            let segments = sp.segments.unwrap_or_else(|| {
                ((std::f64::consts::TAU * r / sp.spacing).ceil() as usize).clamp(16, 100_000)
            });
            Region::Disc {
                center: Vec2::new(r, r),
                radius: r,
                segments,
            }
        }
        Shape::Polygon => Region::Polygon(
            sp.vertices
                .as_ref()
                .expect("validated")
                .iter()
                .map(|p| Vec2::new(p[0], p[1]))
                .collect(),
        ),
    }
}

/// The dense sample of `[specimen]` (or, for porous samples, the tessellation of height
/// `fill_height` that is scaled and dropped).
fn dense(file: &str, s: &DemScene, rng: &mut ChaCha8Rng) -> Result<Vec<Polygon>> {
    let sp = &s.specimen;
    let region = match (&sp.shape, &sp.porous) {
        (Shape::Rectangle, Some(p)) if s.test != TestKind::BoxFilling => Region::Rectangle {
            min: Vec2::zeros(),
            max: Vec2::new(
                sp.width.expect("validated"),
                p.fill_height.unwrap_or_else(|| default_fill_height(s)),
            ),
        },
        _ => region(s),
    };
    let t = dense_specimen(&region, sp.spacing, sp.lattice_a, rng)
        .map_err(|e| generate_error(file, e))?;
    Ok(t.cells)
}

/// Fill height for a porous sample: `height` at a packing fraction of 0.75 of particles whose
/// area is scaled by E[f²], plus 15 %.
pub fn default_fill_height(s: &DemScene) -> f64 {
    let p = s.specimen.porous.as_ref().expect("porous");
    let h = s.specimen.height.expect("validated");
    let (a, b) = (p.scale_min, p.scale_max);
    let mean = 0.5 * (a + b);
    let var = match p.distribution {
        ScaleKind::Uniform => (b - a) * (b - a) / 12.0,
        ScaleKind::Normal => (0.25 * (b - a)).powi(2),
    };
    1.15 * h / (0.75 * (mean * mean + var))
}

/// Builds the specimen, runs the porous deposition if asked (`on_deposit` sees the deposition
/// at every rest check), sets up the test and checks the time step. For `box_filling` the
/// deposition is the test: the returned simulation is the deposition in its final state.
pub fn build(file: &str, s: &DemScene, on_deposit: impl FnMut(&Sim)) -> Result<Built> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let rho = s.material.rho * G_PER_CM3;
    let cells = dense(file, s, &mut rng)?;
    let mut preparation = None;
    let particles = match &s.specimen.porous {
        None => cells,
        Some(p) => {
            let dist = match p.distribution {
                ScaleKind::Normal => ScaleDistribution::normal_in(p.scale_min, p.scale_max),
                ScaleKind::Uniform => ScaleDistribution::Uniform {
                    lo: p.scale_min,
                    hi: p.scale_max,
                },
            };
            let scaled = scale_particles(&cells, &dist, false, &mut rng)
                .map_err(|e| generate_error(file, e))?;
            let w = s.specimen.width.expect("validated");
            let scaled = if p.rotate {
                random_rotations(&scaled, [0.0, 0.0, w, f64::INFINITY], &mut rng, 20).0
            } else {
                scaled
            };
            let masses: Vec<f64> = scaled.iter().map(|q| rho * q.area()).collect();
            check_time_step(file, s, &masses)?;
            let h = s.specimen.height.expect("validated");
            let max_steps = if s.test == TestKind::BoxFilling {
                p.max_steps.min(s.run.max_steps)
            } else {
                p.max_steps
            };
            let params = DepositionParams {
                gravity: p.gravity,
                ke_tol: p.ke_tol,
                max_steps,
                check_every: p.check_every,
                wall_thickness: s.walls.thickness,
                wall_density: s.walls.density * G_PER_CM3,
            };
            let cfg = sim_config(s, params.gravity);
            let (dep, dep_sim) = deposit(&scaled, rho, [0.0, w, 0.0], &cfg, &params, on_deposit)
                .map_err(|f| {
                    FedemError::numerical(
                        format!("deposition: {}", f.what),
                        f.location,
                        format!("deposition step {}, t = {:.6e} s", f.step, f.time),
                    )
                })?;
            if s.test == TestKind::BoxFilling {
                let kept = dep.settled.clone();
                let dt_crit = check_time_step(file, s, &dep_sim.particles().mass)?;
                let max_steps = dep.steps;
                return Ok(Built {
                    sim: dep_sim,
                    setup: Setup::BoxFilling,
                    preparation: Some(Preparation {
                        before_cut: kept.len(),
                        cut_height: kept
                            .iter()
                            .flat_map(|q| q.vertices().iter().map(|v| v.y))
                            .fold(0.0, f64::max),
                        width: w,
                        kept: kept.clone(),
                        deposited: dep,
                    }),
                    particles: kept,
                    dt_crit,
                    max_steps,
                });
            } else {
                if !dep.at_rest {
                    return Err(input(
                        file,
                        "specimen.porous.max_steps",
                        format!(
                            "the deposition was not at rest after {} steps (kinetic energy {:.3e} \
                             of M g d̄, tolerance {:e}); raise max_steps or ke_tol",
                            dep.steps,
                            dep.history.last().map_or(f64::NAN, |h| h.kinetic),
                            p.ke_tol
                        ),
                    ));
                }
                let top = dep
                    .settled
                    .iter()
                    .map(|q| q.centroid().y)
                    .fold(0.0, f64::max);
                if top < h {
                    return Err(input(
                        file,
                        "specimen.porous.fill_height",
                        format!(
                            "the deposited heap reaches {top:.3} cm (highest centroid), below \
                             specimen.height = {h}: give more material"
                        ),
                    ));
                }
                let keep = cut_above(&dep.settled, h);
                let kept: Vec<Polygon> = keep.iter().map(|&k| dep.settled[k].clone()).collect();
                preparation = Some(Preparation {
                    before_cut: dep.settled.len(),
                    cut_height: h,
                    width: w,
                    kept: kept.clone(),
                    deposited: dep,
                });
                kept
            }
        }
    };
    if particles.is_empty() {
        return Err(input(file, "specimen", "the specimen holds no particle"));
    }
    let bbox = particles
        .iter()
        .fold([f64::MAX, f64::MAX, f64::MIN, f64::MIN], |b, q| {
            let (lo, hi) = q.bbox();
            [
                b[0].min(lo.x),
                b[1].min(lo.y),
                b[2].max(hi.x),
                b[3].max(hi.y),
            ]
        });
    let wall_density = s.walls.density * G_PER_CM3;
    let (setup, walls): (Setup, Vec<Wall>) = match s.test {
        TestKind::Biaxial => {
            let b = s.biaxial.as_ref().expect("validated");
            let bx = Biaxial::new(
                bbox,
                &BiaxialParams {
                    pressure: b.pressure,
                    velocity: b.velocity,
                    ramp_time: b.ramp_time,
                    hold_time: b.hold_time,
                    thickness: s.walls.thickness,
                    density: wall_density,
                    damping: s.walls.damping,
                },
            );
            let walls = bx.walls.clone();
            (Setup::Biaxial(bx), walls)
        }
        TestKind::LayerExtension => {
            let l = s.layer_extension.as_ref().expect("validated");
            let lp = LayerParams {
                velocity: l.velocity,
                ramp_time: l.ramp_time,
                thickness: s.walls.thickness,
                density: wall_density,
                freeboard: 0.5 * (bbox[3] - bbox[1]),
            };
            let layer = Layer::new(bbox, &lp);
            let walls = layer.walls.clone();
            (Setup::Layer(layer, lp), walls)
        }
        TestKind::BoxFilling => {
            return Err(input(
                file,
                "specimen.porous",
                "required for test = \"box_filling\"",
            ));
        }
        // The tests of ch. 4–7 run with the cohesion driver (`super::cohesion`).
        _ => {
            return Err(input(
                file,
                "test",
                format!("test = \"{}\" is run by the cohesion driver", s.test.name()),
            ));
        }
    };
    let set = ParticleSet::from_polygons(&particles, rho);
    let dt_crit = check_time_step(file, s, &set.mass)?;
    let mut sim = Sim::new(set, walls, sim_config(s, s.test_gravity()));
    if let Setup::Layer(layer, lp) = &setup {
        // The particles resting on the elastic strip move with it (sect. 3.6.2).
        let tol = 0.25 * s.specimen.spacing;
        for (k, q) in particles.iter().enumerate() {
            if q.bbox().0.y < bbox[1] + tol {
                let c = q.centroid();
                sim.prescribe(k, Dof::X, layer.strip_motion(c.x, lp));
                sim.prescribe(k, Dof::Y, Motion::Fixed { x0: c.y });
                sim.prescribe(k, Dof::Phi, Motion::Fixed { x0: 0.0 });
            }
        }
    }
    let max_steps = s.run.max_steps;
    Ok(Built {
        sim,
        setup,
        particles,
        preparation,
        dt_crit,
        max_steps,
    })
}
