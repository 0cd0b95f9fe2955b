//! The measurements behind each calibration method: the DEM solves (RVE probes, sheared and
//! compressed layers, control-volume averages of layer RVEs) and their fits, one function per
//! method, each returning the method's [`Estimates`], the data it fitted (for calibration.json)
//! and the curves of its PNG report.
//!
//! Realizations: method r uses the seeds `seed, seed + 1, …, seed + R − 1`. With R ≥ 2 and
//! `bootstrap > 0` the intervals are the 95 % percentile intervals of a bootstrap over the
//! realizations (resampled with replacement, seeded, refitted) — the scatter of the material,
//! not of the fit; otherwise the fit's linearized covariance (delta method).

use super::control_volume::{self, Band, RveAverage};
use super::dem_layer::{Layer, LayerError, LayerSpec};
use super::fit::{Fit, FitError};
use super::law::{Sample, anisotropy, fit_general, fit_isotropic};
use super::probes::{bond_fabric, linearity_defect, probe_set};
use super::shear_layer::{self, LayerProfile};
use super::size_effect::{self, LayerModulus};
use super::{Estimates, Method, Uncertainty, bootstrap_indices, mean4};
use crate::rve::tangent::{micropolar_g, reduce_micropolar};
use crate::rve::{Cohesion, Configuration, Realization, RveSpec, evaluate};
use meshes::plot::Series;
use micro_dem::bond::beam::BeamMaterial;
use serde_json::{Value, json};

/// What a method needs to know about the material and the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    pub spec: RveSpec,
    pub seed: u64,
    pub realizations: usize,
    pub bootstrap: usize,
    /// Shear (and compression) strain U/h of the layer solves.
    pub strain: f64,
}

impl Plan {
    /// The beam material of the assembly (the RVE must be beam-bonded; validated).
    pub fn beam(&self) -> BeamMaterial {
        match self.spec.cohesion {
            Cohesion::Beam { material, .. } => material,
            Cohesion::Interface { .. } | Cohesion::None => BeamMaterial::from_young(1.0),
        }
    }

    fn layer(&self, nx: usize, ny: usize, r: usize) -> LayerSpec {
        LayerSpec {
            spacing: self.spec.spacing,
            irregularity: self.spec.irregularity,
            nx,
            ny,
            beam: self.beam(),
            seed: self.seed + r as u64,
        }
    }

    fn seeds(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.realizations).map(|r| self.seed + r as u64)
    }
}

/// Why a measurement failed: bad input (a layer too small, a fit without data) or a numerical
/// failure of a DEM solve; `what` names the method and realization.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    #[error("{what}: {rule}")]
    Input { what: String, rule: String },
    #[error("{what}: {message}")]
    Numerical { what: String, message: String },
}

fn layer_err(what: String) -> impl Fn(LayerError) -> MeasureError {
    move |e| match e {
        LayerError::Input(rule) => MeasureError::Input {
            what: what.clone(),
            rule,
        },
        LayerError::Numerical(message) => MeasureError::Numerical {
            what: what.clone(),
            message,
        },
    }
}

fn fit_err(what: &str) -> impl Fn(FitError) -> MeasureError + '_ {
    move |e| MeasureError::Numerical {
        what: what.to_string(),
        message: e.to_string(),
    }
}

/// A curve of the method's PNG report.
#[derive(Debug, Clone)]
pub struct Figure {
    pub file: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// One method's outcome.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub estimates: Estimates,
    /// The measured data and diagnostics (calibration.json `methods.<name>.data`).
    pub data: Value,
    pub figures: Vec<Figure>,
    /// DEM particles and bonds solved (summed over all solves).
    pub particles: u64,
    pub bonds: u64,
    pub solves: u64,
}

/// Bootstrap replicates of `estimate` over R realizations: `refit` gets the resampled
/// realization indices.
fn bootstrap(
    plan: &Plan,
    n: usize,
    salt: u64,
    mut refit: impl FnMut(&[usize]) -> Option<[f64; 4]>,
) -> Vec<[f64; 4]> {
    bootstrap_indices(n, plan.bootstrap, plan.seed ^ salt)
        .iter()
        .filter_map(|idx| refit(idx))
        .collect()
}

fn uses_bootstrap(plan: &Plan) -> bool {
    plan.realizations >= 2 && plan.bootstrap > 0
}

fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// Method 1: RVE probes (module [`super::probes`]): the probe set at amplitude `amplitude`
/// on each realization of `RVE_k` (through [`crate::rve::evaluate`], i.e. the FE² material's
/// own solve: boundary particles affine, interior relaxed), the isotropic law fitted to all
/// samples; the anisotropy of the general law of each realization, its condensed 6 × 6 tangent
/// and the bond fabric.
pub fn probes(plan: &Plan, amplitude: f64) -> Result<Outcome, MeasureError> {
    let spec = &plan.spec;
    let rule = match spec.cohesion {
        Cohesion::Beam { breaking, .. } => breaking,
        Cohesion::Interface { .. } | Cohesion::None => None,
    };
    let set = probe_set(amplitude, spec.spacing);
    let mut per: Vec<Vec<Sample>> = Vec::new();
    let mut rows = Vec::new();
    let (mut particles, mut bonds, mut solves) = (0, 0, 0);
    let mut worst_linearity: f64 = 0.0;
    let mut broken = 0;
    for seed in plan.seeds() {
        let what = format!("probes, RVE_{} seed {seed}", spec.size);
        let real = Realization::build(spec, seed).map_err(|e| MeasureError::Input {
            what: what.clone(),
            rule: format!("rve.{}: {}", e.key, e.rule),
        })?;
        let from = Configuration::virgin(&real);
        let mut to = from.clone();
        let mut samples = Vec::with_capacity(set.len());
        let mut c6 = None;
        for p in &set {
            let g = micropolar_g(p.h, p.phi, p.kappa);
            let resp = evaluate(&real, spec, rule.as_ref(), &g, &from, &mut to).map_err(|e| {
                MeasureError::Numerical {
                    what: what.clone(),
                    message: e.to_string(),
                }
            })?;
            broken += resp.broken_total;
            if c6.is_none() {
                c6 = Some(reduce_micropolar(&resp.sigma, &resp.tangent).1);
            }
            samples.push(p.sample(resp.t, resp.m));
            solves += 1;
            particles += real.len() as u64;
            bonds += real.model.bonds().len() as u64;
        }
        worst_linearity = worst_linearity.max(linearity_defect(&samples));
        let f = fit_isotropic(&samples).map_err(fit_err(&what))?;
        let m = f.moduli();
        let angles: Vec<f64> = real
            .model
            .bonds()
            .iter()
            .map(|b| {
                let d = b.x_j0 - b.x_i0;
                d.y.atan2(d.x)
            })
            .collect();
        let fabric = bond_fabric(&angles);
        let an = fit_general(&samples).map(|(c, b)| anisotropy(&c, &b, m));
        rows.push(json!({
            "seed": seed,
            "particles": real.n_members(),
            "images": real.images.len(),
            "bonds": real.model.bonds().len(),
            "boundary_particles": real.boundary.len(),
            "volume": num(real.volume),
            "moduli": {"lambda": num(m[0]), "mu": num(m[1]), "mu_c": num(m[2]), "D": num(m[3])},
            "linearity_defect": num(linearity_defect(&samples)),
            "anisotropy": an.map(|a| json!({
                "stress_index": num(a.stress_index),
                "couple_index": num(a.couple_index),
                "p_modulus_ratio": num(a.p_modulus_ratio),
                "p_modulus_max_dir_deg": num(a.p_modulus_max_dir.to_degrees()),
                "asymmetry": num(a.asymmetry),
            })),
            "fabric": fabric.map(|f| json!({
                "n_max": num(f.n_max), "n_min": num(f.n_min),
                "deviator_D2": num(f.deviator), "fourth_order": num(f.fourth_order),
            })),
            "tangent_6": c6.map(|c| c.iter().map(|x| num(*x)).collect::<Vec<_>>()),
        }));
        per.push(samples);
    }
    let pooled: Vec<Sample> = per.iter().flatten().copied().collect();
    let fit = fit_isotropic(&pooled).map_err(fit_err("probes"))?;
    let est = fit.moduli();
    let mut estimates = if uses_bootstrap(plan) {
        let reps = bootstrap(plan, per.len(), 0x0001, |idx| {
            let s: Vec<Sample> = idx.iter().flat_map(|&i| per[i].iter().copied()).collect();
            fit_isotropic(&s).ok().map(|f| f.moduli())
        });
        Estimates::new(
            Method::Probes,
            &Uncertainty::Bootstrap {
                estimate: est,
                replicates: reps,
            },
        )
    } else {
        let (cov, dof) = fit.covariance();
        Estimates::new(
            Method::Probes,
            &Uncertainty::Linearized {
                p: est.to_vec(),
                cov,
                dof,
                map: |t| [t[0], t[1], t[2], t[3]],
            },
        )
    };
    if worst_linearity > 1e-6 {
        estimates.notes.push(format!(
            "± probe pairs differ by up to {:.2e} (relative): the response is not linear at amplitude {amplitude} (contacts closing or bonds breaking); lower probes.amplitude",
            worst_linearity
        ));
    }
    if broken > 0 {
        estimates
            .notes
            .push(format!("{broken} bonds broke during the probes"));
    }
    let an_max = rows
        .iter()
        .filter_map(|r| r["anisotropy"]["stress_index"].as_f64())
        .fold(0.0f64, f64::max);
    estimates.notes.push(format!(
        "RVE_{} with affine boundary particles (w̃ = 0 on ∂R, sect. 9.2.3 case b): an upper bound of the stiffness of the assembly; largest anisotropy index ‖C − C_iso‖/‖C‖ over the realizations {:.3}",
        spec.size, an_max
    ));
    // Figure: fitted vs measured stress components over the probes (realization-pooled).
    let mut meas = Vec::new();
    let mut pred = Vec::new();
    let c = super::law::isotropic_matrix(est[0], est[1], est[2]);
    for s in &pooled {
        let t = c * nalgebra::Vector4::from(s.strain);
        for i in 0..4 {
            if s.stress[i].abs() > 0.0 {
                meas.push(s.stress[i] / amplitude);
                pred.push(t[i] / amplitude);
            }
        }
        for j in 0..2 {
            if s.couple[j].abs() > 0.0 {
                meas.push(s.couple[j] / amplitude);
                pred.push(est[3] * s.kappa[j] / amplitude);
            }
        }
    }
    let lo = meas
        .iter()
        .chain(&pred)
        .copied()
        .fold(f64::INFINITY, f64::min);
    let hi = meas
        .iter()
        .chain(&pred)
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let figures = vec![Figure {
        file: "fit_probes.png".into(),
        title: format!(
            "RVE probes: isotropic fit vs RVE_{} response ({} realizations)",
            spec.size, plan.realizations
        ),
        x_label: "RVE response T or M / amplitude".into(),
        y_label: "isotropic law / amplitude".into(),
        series: vec![
            Series::points("probe components", &meas, &pred),
            Series::line("identity", &[lo, hi], &[lo, hi]),
        ],
    }];
    Ok(Outcome {
        estimates,
        data: json!({
            "amplitude": amplitude,
            "probes_per_realization": set.len(),
            "rve_size": spec.size,
            "boundary": spec.boundary.name(),
            "linearity_defect": num(worst_linearity),
            "realizations": rows,
        }),
        figures,
        particles,
        bonds,
        solves,
    })
}

/// A sheared layer with the RVE averages of its shear and confined-compression states (the
/// control volume's data).
#[derive(Debug, Clone)]
pub struct SolvedLayer {
    pub layer: Layer,
    pub shear: Vec<RveAverage>,
    pub compression: Vec<RveAverage>,
}

/// One realization of the shear-layer method: the profile fit θ = (μ, μ_c, D) and the
/// constrained modulus P = λ + 2μ of the same layer.
struct LayerFit {
    seed: u64,
    layer_h: f64,
    g_app: f64,
    p: f64,
    fit: Fit,
    profile: LayerProfile,
}

fn moduli_of(theta: &[f64], p: f64) -> [f64; 4] {
    [p - 2.0 * theta[0], theta[0], theta[1], theta[2]]
}

/// Method 2: the sheared layer (module [`super::shear_layer`]) of `nx × ny` plaquettes, the
/// strip profiles (`strips_per_particle` strips per plaquette row) fitted to the closed form
/// per realization; λ from the confined compression of the same layer. The estimate is the
/// mean of the realizations' moduli.
pub fn shear_layer(
    plan: &Plan,
    nx: usize,
    ny: usize,
    strips_per_particle: usize,
) -> Result<(Outcome, Vec<SolvedLayer>), MeasureError> {
    shear_layer_with(plan, nx, ny, strips_per_particle, None)
}

/// [`shear_layer`], also returning the RVE averages of each layer's shear and compression
/// states at `RVE_k` (the control-volume method's data) when `cv_size` is given.
pub fn shear_layer_with(
    plan: &Plan,
    nx: usize,
    ny: usize,
    strips_per_particle: usize,
    cv_size: Option<u32>,
) -> Result<(Outcome, Vec<SolvedLayer>), MeasureError> {
    let mut fits = Vec::new();
    let mut layers = Vec::new();
    let (mut particles, mut bonds, mut solves) = (0, 0, 0);
    for r in 0..plan.realizations {
        let spec = plan.layer(nx, ny, r);
        let what = format!("shear layer {nx}×{ny}, seed {}", spec.seed);
        let layer = Layer::generate(&spec).map_err(layer_err(what.clone()))?;
        let u = plan.strain * layer.h;
        let sh = layer
            .shear(u, strips_per_particle * ny)
            .map_err(layer_err(what.clone()))?;
        let p = layer.compress(u).map_err(layer_err(what.clone()))?;
        solves += 2;
        particles += 2 * layer.len() as u64;
        bonds += 2 * layer.bonds.len() as u64;
        let profile = LayerProfile {
            h: sh.h,
            top_u: sh.top_u,
            tau: sh.tau,
            points: sh.profile.clone(),
        };
        let fit = shear_layer::fit(&profile).map_err(fit_err(&what))?;
        if let Some(k) = cv_size {
            let size = micro_dem::homogenize::rve::RveSize(k);
            let shear_rves = layer
                .rve_averages(&sh.solution, size)
                .map_err(layer_err(what.clone()))?;
            let comp = layer
                .solve(&super::dem_layer::PlateMotion { top: [0.0, -u] })
                .map_err(layer_err(what.clone()))?;
            let comp_rves = layer
                .rve_averages(&comp, size)
                .map_err(layer_err(what.clone()))?;
            layers.push(SolvedLayer {
                layer: layer.clone(),
                shear: shear_rves,
                compression: comp_rves,
            });
        }
        fits.push(LayerFit {
            seed: spec.seed,
            layer_h: sh.h,
            g_app: sh.g_app,
            p,
            fit,
            profile,
        });
    }
    let per: Vec<[f64; 4]> = fits.iter().map(|f| moduli_of(&f.fit.theta, f.p)).collect();
    let est = mean4(&per);
    let mut estimates = if uses_bootstrap(plan) {
        let reps = bootstrap(plan, per.len(), 0x0002, |idx| {
            let s: Vec<[f64; 4]> = idx.iter().map(|&i| per[i]).collect();
            Some(mean4(&s))
        });
        Estimates::new(
            Method::ShearLayer,
            &Uncertainty::Bootstrap {
                estimate: est,
                replicates: reps,
            },
        )
    } else {
        let f = &fits[0];
        let mut p = f.fit.theta.clone();
        p.push(f.p);
        let cov = f.fit.covariance.as_ref().map(|c| {
            let mut m = nalgebra::DMatrix::zeros(4, 4);
            m.view_mut((0, 0), (3, 3)).copy_from(c);
            m
        });
        let mut e = Estimates::new(
            Method::ShearLayer,
            &Uncertainty::Linearized {
                p,
                cov,
                dof: f.fit.dof,
                map: |t| [t[3] - 2.0 * t[0], t[0], t[1], t[2]],
            },
        );
        e.notes
            .push("one realization: intervals from the profile fit's covariance; λ's interval ignores the scatter of the compression modulus".into());
        e
    };
    if fits.iter().any(|f| f.fit.active.iter().any(|a| *a)) {
        estimates
            .notes
            .push("a bound (μ_c ≥ 0 or D ≥ 0) is active in some realization's fit".into());
    }
    let mut series = Vec::new();
    let mut series_phi = Vec::new();
    for f in fits.iter().take(3) {
        let ys: Vec<f64> = f.profile.points.iter().map(|p| p.y / f.profile.h).collect();
        let us: Vec<f64> = f
            .profile
            .points
            .iter()
            .map(|p| p.u / f.profile.top_u)
            .collect();
        let ph: Vec<f64> = f
            .profile
            .points
            .iter()
            .map(|p| p.phi * f.profile.h / f.profile.top_u)
            .collect();
        series.push(Series::points(&format!("DEM seed {}", f.seed), &ys, &us));
        series_phi.push(Series::points(&format!("DEM seed {}", f.seed), &ys, &ph));
        let t = &f.fit.theta;
        let fine: Vec<f64> = (0..=200).map(|k| k as f64 / 200.0).collect();
        let (fu, fp): (Vec<f64>, Vec<f64>) = fine
            .iter()
            .map(|&s| {
                let (u, p) = shear_layer::profile(
                    t[0],
                    t[1],
                    t[2],
                    f.profile.h,
                    f.profile.tau,
                    s * f.profile.h,
                );
                (u / f.profile.top_u, p * f.profile.h / f.profile.top_u)
            })
            .unzip();
        series.push(Series::line(&format!("fit seed {}", f.seed), &fine, &fu));
        series_phi.push(Series::line(&format!("fit seed {}", f.seed), &fine, &fp));
    }
    let figures = vec![
        Figure {
            file: "fit_shear_layer_u.png".into(),
            title: "sheared layer: u profile and the closed-form Cosserat layer".into(),
            x_label: "y / h".into(),
            y_label: "u / U".into(),
            series,
        },
        Figure {
            file: "fit_shear_layer_phi.png".into(),
            title: "sheared layer: φ profile and the closed-form Cosserat layer".into(),
            x_label: "y / h".into(),
            y_label: "φ h / U".into(),
            series: series_phi,
        },
    ];
    let data = json!({
        "width_plaquettes": nx,
        "height_plaquettes": ny,
        "strain": plan.strain,
        "realizations": fits.iter().map(|f| json!({
            "seed": f.seed,
            "h": num(f.layer_h),
            "g_app": num(f.g_app),
            "p_modulus": num(f.p),
            "theta_mu_muc_D": f.fit.theta.iter().map(|x| num(*x)).collect::<Vec<_>>(),
            "rss": num(f.fit.rss),
            "g_app_predicted": num(shear_layer::predicted_g_app(&f.fit.theta, f.layer_h)),
            "profile": f.profile.points.iter().map(|p| [num(p.y), num(p.u), num(p.phi)]).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    Ok((
        Outcome {
            estimates,
            data,
            figures,
            particles,
            bonds,
            solves,
        },
        layers,
    ))
}

/// Method 3: the size effect (module [`super::size_effect`]): G_app = τh/U of layers of
/// `heights` plaquettes (width `nx`), averaged over the realizations at each height, fitted to
/// G_app(h; μ, μ_c, D); λ = P − 2μ with P the constrained modulus of the tallest layer.
pub fn size_effect(plan: &Plan, nx: usize, heights: &[usize]) -> Result<Outcome, MeasureError> {
    // g[r][i], h[r][i], p[r].
    let mut g = Vec::new();
    let mut hs = Vec::new();
    let mut ps = Vec::new();
    let (mut particles, mut bonds, mut solves) = (0, 0, 0);
    let tallest = *heights.iter().max().expect("validated: ≥ 4 heights");
    for r in 0..plan.realizations {
        let (mut gr, mut hr) = (Vec::new(), Vec::new());
        for &ny in heights {
            let spec = plan.layer(nx, ny, r);
            let what = format!("size-effect layer {nx}×{ny}, seed {}", spec.seed);
            let layer = Layer::generate(&spec).map_err(layer_err(what.clone()))?;
            let u = plan.strain * layer.h;
            let sh = layer.shear(u, 1).map_err(layer_err(what.clone()))?;
            solves += 1;
            particles += layer.len() as u64;
            bonds += layer.bonds.len() as u64;
            gr.push(sh.g_app);
            hr.push(sh.h);
            if ny == tallest {
                ps.push(layer.compress(u).map_err(layer_err(what.clone()))?);
                solves += 1;
            }
        }
        g.push(gr);
        hs.push(hr);
    }
    let data_of = |idx: &[usize]| -> Vec<LayerModulus> {
        (0..heights.len())
            .map(|i| {
                let n = idx.len() as f64;
                LayerModulus {
                    h: idx.iter().map(|&r| hs[r][i]).sum::<f64>() / n,
                    g_app: idx.iter().map(|&r| g[r][i]).sum::<f64>() / n,
                }
            })
            .collect()
    };
    let all: Vec<usize> = (0..plan.realizations).collect();
    let data = data_of(&all);
    let fit = size_effect::fit(&data).map_err(fit_err("size effect"))?;
    let pmean = ps.iter().sum::<f64>() / ps.len() as f64;
    let est = moduli_of(&fit.theta, pmean);
    let mut estimates = if uses_bootstrap(plan) {
        let reps = bootstrap(plan, plan.realizations, 0x0003, |idx| {
            let d = data_of(idx);
            let p = idx.iter().map(|&r| ps[r]).sum::<f64>() / idx.len() as f64;
            size_effect::fit(&d).ok().map(|f| moduli_of(&f.theta, p))
        });
        Estimates::new(
            Method::SizeEffect,
            &Uncertainty::Bootstrap {
                estimate: est,
                replicates: reps,
            },
        )
    } else {
        let mut p = fit.theta.clone();
        p.push(pmean);
        let cov = fit.covariance.as_ref().map(|c| {
            let mut m = nalgebra::DMatrix::zeros(4, 4);
            m.view_mut((0, 0), (3, 3)).copy_from(c);
            m
        });
        Estimates::new(
            Method::SizeEffect,
            &Uncertainty::Linearized {
                p,
                cov,
                dof: fit.dof,
                map: |t| [t[3] - 2.0 * t[0], t[0], t[1], t[2]],
            },
        )
    };
    if fit.active.iter().any(|a| *a) {
        estimates.notes.push(
            "a bound (μ_c ≥ 0 or D ≥ 0) is active: the heights do not resolve the size effect"
                .into(),
        );
    }
    let inv_h: Vec<f64> = data.iter().map(|d| 1.0 / d.h).collect();
    let gs: Vec<f64> = data.iter().map(|d| d.g_app).collect();
    let hmin = data.iter().map(|d| d.h).fold(f64::INFINITY, f64::min);
    let fine: Vec<f64> = (0..=200).map(|k| (k as f64 / 200.0) * 1.1 / hmin).collect();
    let fg: Vec<f64> = fine
        .iter()
        .map(|&ih| {
            if ih == 0.0 {
                fit.theta[0]
            } else {
                size_effect::g_app(fit.theta[0], fit.theta[1], fit.theta[2], 1.0 / ih)
            }
        })
        .collect();
    let mut series = vec![
        Series::points("DEM, realization mean", &inv_h, &gs),
        Series::line("G_app/μ = 1/[1 − (2N²/kh) tanh(kh/2)]", &fine, &fg),
    ];
    for (r, (gr, hr)) in g.iter().zip(&hs).enumerate().take(4) {
        let ih: Vec<f64> = hr.iter().map(|h| 1.0 / h).collect();
        series.push(Series::points(
            &format!("seed {}", plan.seed + r as u64),
            &ih,
            gr,
        ));
    }
    let figures = vec![Figure {
        file: "fit_size_effect.png".into(),
        title: "size effect of the apparent shear modulus".into(),
        x_label: "1 / h (1/cm)".into(),
        y_label: "G_app = τ h / U (kN/cm²)".into(),
        series,
    }];
    let data_json = json!({
        "width_plaquettes": nx,
        "heights_plaquettes": heights,
        "strain": plan.strain,
        "h": data.iter().map(|d| num(d.h)).collect::<Vec<_>>(),
        "g_app_mean": gs.iter().map(|x| num(*x)).collect::<Vec<_>>(),
        "g_app_per_realization": g.iter().map(|r| r.iter().map(|x| num(*x)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "p_modulus_tallest": ps.iter().map(|x| num(*x)).collect::<Vec<_>>(),
        "theta_mu_muc_D": fit.theta.iter().map(|x| num(*x)).collect::<Vec<_>>(),
        "relative_rms_misfit": num((fit.rss / data.len() as f64).sqrt()),
    });
    Ok(Outcome {
        estimates,
        data: data_json,
        figures,
        particles,
        bonds,
        solves,
    })
}

/// Method 4: the control volume (module [`super::control_volume`]) on the sheared and the
/// compressed layers of method 2: RVE_k averages around the free particles, the control
/// volumes the strips of width `band ℓ` along each plate (where κ is concentrated — the
/// boundary layer is the only zone of an elastic layer where the rotation gradient localizes),
/// one sample per (load state, strip, realization); intervals by the bootstrap over the RVEs
/// inside every control volume.
pub fn control_volume(
    plan: &Plan,
    layers: &[SolvedLayer],
    rve_k: u32,
    band: f64,
) -> Result<Outcome, MeasureError> {
    let ell = plan.spec.spacing;
    let mut samples = Vec::new();
    let mut counts = Vec::new();
    let mut per_real = Vec::new();
    for (r, sl) in layers.iter().enumerate() {
        let (layer, sh, co) = (&sl.layer, &sl.shear, &sl.compression);
        let h = layer.h;
        let bands = [Band::strip(0.0, band * ell), Band::strip(h - band * ell, h)];
        let states = [sh.clone(), co.clone()];
        for s in &states {
            for b in &bands {
                let idx: Vec<usize> = (0..s.len()).filter(|&i| b.contains(&s[i])).collect();
                counts.push(idx.len());
                if idx.len() >= 2 {
                    samples.push(control_volume::average(s, &idx));
                }
            }
        }
        let f = control_volume::fit(
            &states,
            &bands,
            if plan.bootstrap > 0 { plan.bootstrap } else { 1000 },
            plan.seed ^ (0x0004 + r as u64),
        )
        .map_err(|e| MeasureError::Input {
            what: format!("control volume, layer seed {}", plan.seed + r as u64),
            rule: format!(
                "{e} (RVE_{rve_k} circles of radius {:.3} cm inside strips of width {band} ℓ along the plates of a layer of h = {:.3} cm: {} RVEs in the layer at y = {:.3}…{:.3} cm, counts {counts:?}; widen control_volume.band or use a smaller control_volume.rve_radius)"
            , sh.first().map_or(0.0, |r| r.radius), h, sh.len(),
            sh.iter().map(|r| r.x[1]).fold(f64::INFINITY, f64::min),
            sh.iter().map(|r| r.x[1]).fold(f64::NEG_INFINITY, f64::max)),
        })?;
        per_real.push(f);
    }
    // Replicate k: the realization mean of every realization's k-th bootstrap moduli.
    let nrep = per_real
        .iter()
        .map(|f| f.bootstrap.len())
        .min()
        .unwrap_or(0);
    let reps: Vec<[f64; 4]> = (0..nrep)
        .map(|k| mean4(&per_real.iter().map(|f| f.bootstrap[k]).collect::<Vec<_>>()))
        .collect();
    let per_moduli: Vec<[f64; 4]> = per_real.iter().map(|f| f.fit.moduli()).collect();
    let mut estimates = Estimates::new(
        Method::ControlVolume,
        &Uncertainty::Bootstrap {
            estimate: mean4(&per_moduli),
            replicates: reps,
        },
    );
    let est = estimates.moduli();
    estimates.notes.push(format!(
        "elastic layer: the control volumes are the boundary layers along the plates (no shear band forms in the elastic range); RVE_{rve_k} circles ({} per control volume on average) are barely smaller than the boundary layer, so ⟨⟨κ⟩⟩* and ⟨⟨M̄⟩⟩* are smeared; the interval is the bootstrap over the RVEs inside the control volumes, which ignores that neighbouring RVEs overlap",
        counts.iter().sum::<usize>() / counts.len().max(1)
    ));
    let ks: Vec<f64> = samples.iter().map(|s| s.kappa[1] * ell).collect();
    let ms: Vec<f64> = samples.iter().map(|s| s.couple[1]).collect();
    let kmax = ks.iter().map(|x| x.abs()).fold(0.0f64, f64::max);
    let fine = [-kmax, kmax];
    let figures = vec![Figure {
        file: "fit_control_volume.png".into(),
        title: "control volume: ⟨⟨M̄₂⟩⟩* against ⟨⟨κ₂⟩⟩* along the plates".into(),
        x_label: "⟨⟨κ₂⟩⟩* ℓ".into(),
        y_label: "⟨⟨M̄₂⟩⟩* (kN/cm)".into(),
        series: vec![
            Series::points("control volumes", &ks, &ms),
            Series::line(
                "M = D κ (realization mean)",
                &fine,
                &[-kmax / ell * est[3], kmax / ell * est[3]],
            ),
        ],
    }];
    Ok(Outcome {
        estimates,
        data: json!({
            "rve_size": rve_k,
            "band_particle_sizes": band,
            "rves_per_control_volume": counts,
            "moduli": est.iter().map(|x| num(*x)).collect::<Vec<_>>(),
            "per_realization_moduli": per_moduli.iter().map(|m| m.iter().map(|x| num(*x)).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "samples": samples.iter().map(|s| json!({
                "strain": s.strain.iter().map(|x| num(*x)).collect::<Vec<_>>(),
                "kappa": s.kappa.iter().map(|x| num(*x)).collect::<Vec<_>>(),
                "stress": s.stress.iter().map(|x| num(*x)).collect::<Vec<_>>(),
                "couple": s.couple.iter().map(|x| num(*x)).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        }),
        figures,
        particles: 0,
        bonds: 0,
        solves: 0,
    })
}
