//! The nonlinear path: localization with the softening micropolar law (regularized by l_b),
//! arc-length through snap-back, Newton convergence, cut-back with bitwise history restore,
//! and determinism on 1 and 2 threads.
#![allow(clippy::needless_range_loop)]

use macro_fem::element::ElementType;
use macro_fem::problems::{
    BiaxialProblem, DamageParams, Engineering, HoleLoading, HoleProblem, Imperfection,
};
use macro_fem::{Model, Solver, SolverOptions};
use meshes::structured;

/// The biaxial specimen loaded in shear with 1D kinematics (u_y = 0 everywhere): a layer of
/// height 1 and width 0.1, bottom clamped, top moved along x, k0 weakened by 20 % around mid-height.
fn layer_problem(l_b: f64) -> BiaxialProblem {
    BiaxialProblem {
        shear: true,
        constrain_uy: true,
        top_displacement: 0.01,
        confinement: 0.0,
        material: Engineering {
            e: 1000.0,
            nu: 0.2,
            n: 0.5,
            l_b,
        },
        damage: DamageParams {
            k0: 1e-3,
            k_f: 1e-2,
            exponential: true,
            d_max: 0.99,
        },
        imperfection: Imperfection {
            center: [0.05, 0.5],
            radius: 0.05,
            factor: 0.8,
        },
    }
}

fn band(l_b: f64, n: usize) -> (f64, macro_fem::problems::LocalizationResult) {
    let et = ElementType::parse("Q4/Q4").unwrap();
    let mesh =
        structured::rectangle(et.cell_kind(), [0.0; 2], [0.1, 1.0], [1, n], [1.0, 1.0]).unwrap();
    let r = layer_problem(l_b)
        .run(
            mesh,
            et,
            SolverOptions {
                max_steps: 400,
                ..Default::default()
            },
            0.5,
            5.0,
            |_, _| {},
        )
        .unwrap();
    assert!(
        r.completed,
        "l_b = {l_b}, n = {n}: path did not reach half the peak"
    );
    (r.band_width, r)
}

/// The biaxial specimen (1 × 1.5, smooth platens, free sides, compression) with the damage
/// law and an imperfection at the bottom-left corner (k0 lowered by 10 % in a Gaussian spot
/// of radius 0.1): a single band forms from the corner and crosses to the right side.
fn biaxial(l_b: f64) -> BiaxialProblem {
    BiaxialProblem {
        shear: false,
        constrain_uy: false,
        top_displacement: 0.01,
        confinement: 0.0,
        material: Engineering {
            e: 1000.0,
            nu: 0.2,
            n: 0.5,
            l_b,
        },
        damage: DamageParams {
            k0: 1e-3,
            k_f: 1e-2,
            exponential: true,
            d_max: 0.99,
        },
        imperfection: Imperfection {
            center: [0.0, 0.0],
            radius: 0.1,
            factor: 0.9,
        },
    }
}

fn biaxial_band(l_b: f64, nx: usize) -> macro_fem::problems::LocalizationResult {
    let et = ElementType::parse("Q9/Q4").unwrap();
    let ny = 3 * nx / 2;
    let mesh =
        structured::rectangle(et.cell_kind(), [0.0; 2], [1.0, 1.5], [nx, ny], [1.0, 1.0]).unwrap();
    let p = biaxial(l_b);
    let r = p
        .run(
            mesh,
            et,
            SolverOptions {
                max_steps: 300,
                ..Default::default()
            },
            0.7,
            5.0,
            |_, _| {},
        )
        .unwrap();
    assert!(
        r.completed,
        "l_b = {l_b}, nx = {nx}: path did not reach 70 % of the peak"
    );
    r
}

/// Localization on the biaxial specimen itself. The band line is fitted to the damage and its
/// width measured across it, in its central half, as the width of the region above half the
/// peak equivalent strain, at the post-peak stage where the force is 70 % of its peak
/// (`problems::measure_band`, interpolated between the two steps around that stage), on
/// three meshes (Q9/Q4, 16, 20 and 24 cells across). With l_b = 0.02 the band (≈ 0.20, i.e.
/// ≥ 3 Q9 elements = 6 node spacings on the coarsest mesh) changes by at most 10 % (observed
/// 1.6 %); with l_b = 1e-4 (local) it shrinks with the mesh (one element on every mesh:
/// 0.066, 0.053, 0.044). Both are single bands inclined at ≈ 42° from the x axis (asserted
/// within 30°–50°).
#[test]
fn biaxial_band_width_is_mesh_objective_with_l_b_and_shrinks_without() {
    let meshes = [16, 20, 24];
    let mut report = String::new();
    let mut widths = [Vec::new(), Vec::new()];
    for (k, l_b) in [0.02, 1e-4].into_iter().enumerate() {
        for nx in meshes {
            let r = biaxial_band(l_b, nx);
            report.push_str(&format!(
                "l_b = {l_b:e}, nx = {nx}: band width {:.4} ({:.1} elements; damage width {:.4}) at {:.0} % of the peak {:.4}, angle {:.1}°, {} steps\n",
                r.band_width,
                r.band_width * nx as f64,
                r.band_damage_width,
                100.0 * r.stage_fraction,
                r.peak_force,
                r.band.angle_deg,
                r.steps
            ));
            assert!(
                (30.0..=50.0).contains(&r.band.angle_deg),
                "not an inclined band\n{report}"
            );
            assert!((r.stage_fraction - 0.7).abs() < 1e-9, "{report}");
            widths[k].push(r.band_width);
        }
    }
    println!("{report}");
    let w = &widths[0];
    let (lo, hi) = (
        w.iter().cloned().fold(f64::MAX, f64::min),
        w.iter().cloned().fold(f64::MIN, f64::max),
    );
    assert!(
        (hi - lo) / lo <= 0.10,
        "regularized band widths {w:?}\n{report}"
    );
    assert!(
        w[0] * meshes[0] as f64 >= 3.0,
        "coarsest mesh does not resolve the band\n{report}"
    );
    let loc = &widths[1];
    assert!(
        loc[1] < 0.9 * loc[0] && loc[2] < 0.9 * loc[1],
        "local band widths {loc:?}\n{report}"
    );
    // The local band follows the mesh: its width in elements stays put while the element shrinks.
    let cells: Vec<f64> = loc.iter().zip(meshes).map(|(w, n)| w * n as f64).collect();
    assert!(
        cells.iter().cloned().fold(f64::MIN, f64::max)
            / cells.iter().cloned().fold(f64::MAX, f64::min)
            < 1.25,
        "{cells:?}\n{report}"
    );
    // The regularized band is wider than the local one on the finest mesh.
    assert!(w[2] > 1.5 * loc[2], "{report}");
}

/// The local run on the fine mesh snaps back: arc-length follows the displacement decreasing
/// after the peak, which displacement control cannot.
#[test]
fn arclength_traces_snap_back() {
    let (_, r) = band(1e-4, 40);
    let peak = r
        .curve
        .iter()
        .cloned()
        .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let after: Vec<&(f64, f64)> = r
        .curve
        .iter()
        .filter(|c| c.1 < 0.9 * peak.1 && c.0 > 0.0)
        .collect();
    assert!(!after.is_empty());
    let min_disp = after.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
    assert!(
        min_disp < peak.0,
        "no snap-back: peak at δ = {}, post-peak δ ≥ {min_disp}",
        peak.0
    );
}

/// The softening layer of `layer_problem(0.02)` on 1 × 20 Q4/Q4 elements: its law and model.
fn layer_of_20() -> (macro_fem::material::MicropolarDamage, Model) {
    let p = layer_problem(0.02);
    let et = ElementType::parse("Q4/Q4").unwrap();
    let mesh =
        structured::rectangle(et.cell_kind(), [0.0; 2], [0.1, 1.0], [1, 20], [1.0, 1.0]).unwrap();
    let model = Model::new(mesh, et, mat_formulation(), &p.bc()).unwrap();
    (p.material(), model)
}

/// Newton on the regularized softening layer: every step converges, and the residual drops
/// superlinearly once it is small (consistent tangent).
#[test]
fn newton_converges_fast_with_the_consistent_tangent() {
    let (mat, model) = layer_of_20();
    let mut s = Solver::new(&model, &mat, SolverOptions::default()).unwrap();
    // Pre-peak and into softening (displacement control; the regularized layer does not snap back here).
    s.solve_to(0.14, 28, |_, _| {}).unwrap();
    let damaged = s.committed.iter().filter(|st| st.d > 0.0).count();
    assert!(damaged > 0, "the load must reach the softening range");
    let mut superlinear = 0;
    for rep in &s.reports {
        let r = &rep.residuals;
        for w in r.windows(2) {
            // Above the round-off floor (~1e-14) the next residual is ≤ 10 r^1.5.
            if w[0] < 1e-4 && w[0] > 1e-10 {
                assert!(
                    w[1] < w[0].powf(1.5) * 10.0,
                    "step {}: residuals {r:?}",
                    rep.step
                );
                superlinear += 1;
            }
        }
        assert!(
            rep.iterations <= 12,
            "step {}: {} iterations {:?}",
            rep.step,
            rep.iterations,
            rep.residuals
        );
    }
    assert!(superlinear > 0);
}

fn mat_formulation() -> macro_fem::material::Formulation {
    macro_fem::material::Formulation::Micropolar
}

/// A step that fails and is cut back leaves no trace: replaying only the accepted load
/// factors gives bitwise the same displacements and history.
#[test]
fn rejected_steps_restore_history_bitwise() {
    let (mat, model) = layer_of_20();
    let opts = SolverOptions {
        max_iterations: 4,
        ..Default::default()
    };
    let mut a = Solver::new(&model, &mat, opts).unwrap();
    a.solve_to(0.13, 2, |_, _| {}).unwrap();
    let cut: usize = a.reports.iter().map(|r| r.cutbacks).sum();
    assert!(cut > 0, "the big steps must be cut back");
    let mut b = Solver::new(&model, &mat, opts).unwrap();
    for rep in &a.reports {
        b.solve_to(rep.load_factor, 1, |_, _| {}).unwrap();
    }
    assert_eq!(b.reports.iter().map(|r| r.cutbacks).sum::<usize>(), 0);
    assert_eq!(a.u, b.u);
    assert_eq!(a.committed, b.committed);
}

/// A checkpoint restored after steps into the softening regime leaves no trace: the steps
/// taken again from it give bitwise the run that never left it, and the restored state is the
/// checkpoint's.
#[test]
fn a_restored_checkpoint_is_bitwise_the_state_it_saved() {
    let (mat, model) = layer_of_20();
    let opts = SolverOptions::default();
    let mut a = Solver::new(&model, &mat, opts).unwrap();
    a.solve_to(0.04, 4, |_, _| {}).unwrap();
    let (u, committed, steps) = (a.u.clone(), a.committed.clone(), a.reports.len());
    let c = a.checkpoint();
    a.solve_to(0.2, 4, |_, _| {}).unwrap();
    assert!(a.committed != committed, "the later steps damage the layer");
    a.restore(c);
    assert_eq!((a.u.clone(), a.committed.clone()), (u, committed));
    assert_eq!(a.reports.len(), steps);
    a.solve_to(0.1, 3, |_, _| {}).unwrap();
    let mut b = Solver::new(&model, &mat, opts).unwrap();
    b.solve_to(0.04, 4, |_, _| {}).unwrap();
    b.solve_to(0.1, 3, |_, _| {}).unwrap();
    assert_eq!(a.u, b.u);
    assert_eq!(a.committed, b.committed);
    assert_eq!(a.f_int, b.f_int);
    assert_eq!(a.reports.len(), b.reports.len());
}

/// Same problem on 1 and 2 threads: bitwise equal displacements (linear hole, damage layer).
#[test]
fn results_are_bitwise_independent_of_the_thread_count() {
    let run_hole = || {
        let p = HoleProblem {
            a: 0.216,
            t: 1.0,
            loading: HoleLoading::Exact,
            material: Engineering {
                e: 2600.0,
                nu: 0.3,
                n: 0.5,
                l_b: 0.1,
            },
        };
        let et = ElementType::parse("Q9/Q4").unwrap();
        let mesh =
            structured::quarter_plate_with_hole(et.cell_kind(), 0.216, 2.0, 24, 16, 20.0).unwrap();
        p.solve(mesh, et).unwrap()
    };
    let run_layer = || band(0.02, 20).1;
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let h1 = pool(1).install(run_hole);
    let h2 = pool(2).install(run_hole);
    assert_eq!(h1.u, h2.u);
    assert_eq!(h1.phi, h2.phi);
    let l1 = pool(1).install(run_layer);
    let l2 = pool(2).install(run_layer);
    assert_eq!(l1.u, l2.u);
    assert_eq!(l1.curve, l2.curve);
}

/// Energy dissipated per unit area by a Gauss point of the local law (l_b → 0) that loaded
/// monotonically to k: ∫ W_dev ḋ dt with W_dev = (μ/2) ε_eq² = (μ/2) k on the loading
/// surface, i.e. ∫_{k0}^{k} (μ/2) s² d′(s) ds (Simpson, 2000 intervals).
fn point_dissipation(m: &macro_fem::material::MicropolarDamage, k0: f64, k: f64) -> f64 {
    if k <= k0 {
        return 0.0;
    }
    let n = 2000;
    let h = (k - k0) / n as f64;
    let f = |s: f64| 0.5 * m.constants.mu * s * s * m.damage(s, k0).1;
    let mut sum = f(k0 + 1e-15 * k0) + f(k);
    for i in 1..n {
        sum += f(k0 + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

/// The local (l_b → 0) softening layer on the fine meshes (80 and 160 elements) where the
/// cylindrical arc-length stalls at the bifurcation: the dissipation-based control traces the
/// snap-back to half the peak, every step dissipates the energy it was asked to, and the
/// dissipation summed over the steps (from forces and displacements, ½(f₀ᵀu₁ − f₁ᵀu₀)) equals
/// the energy the damaged Gauss points dissipated according to the law (from their history
/// alone) within 0.1 % — an equilibrium path on the softening branch, not an elastic
/// unloading one. The cylindrical run either stops with a numerical failure that says where
/// and when, or — if it completes — agrees (never a wrong result).
#[test]
fn dissipation_control_traces_the_local_snap_back_on_fine_meshes() {
    use macro_fem::problems::PathSettings;
    use macro_fem::solve::arclength::{ArcLengthOptions, PathControl};
    for n in [80, 160] {
        let p = layer_problem(1e-4);
        let et = ElementType::parse("Q4/Q4").unwrap();
        let mesh = structured::rectangle(et.cell_kind(), [0.0; 2], [0.1, 1.0], [1, n], [1.0, 1.0])
            .unwrap();
        let settings = |control| PathSettings {
            options: SolverOptions {
                max_steps: 400,
                ..Default::default()
            },
            arc: ArcLengthOptions {
                control,
                // Steps of at most ¼ of the initial arc length: the path's dissipation
                // ½(f₀ᵀu₁ − f₁ᵀu₀) is a second-order estimate per step, and the band points'
                // strain grows by large factors per step after the peak (default steps:
                // 1.8 %; ¼: 0.02 %; 1/16: < 0.01 %).
                max_ratio: 0.25,
                ..Default::default()
            },
            stop_fraction: 0.5,
            max_lambda: 5.0,
        };
        let mut dissipated = Vec::new();
        let r = p
            .run_with(
                mesh.clone(),
                et,
                &p.bc(),
                &settings(PathControl::Auto),
                |_, rep| dissipated.push((rep.control, rep.dissipated.unwrap())),
            )
            .unwrap();
        assert!(r.completed, "n = {n}");
        // Snap-back: after the peak the displacement decreases while the force drops.
        let ipk = (0..r.curve.len())
            .max_by(|&a, &b| r.curve[a].1.total_cmp(&r.curve[b].1))
            .unwrap();
        let back = r.curve[ipk..]
            .iter()
            .map(|c| c.0)
            .fold(f64::INFINITY, f64::min);
        assert!(
            back < 0.99 * r.curve[ipk].0,
            "n = {n}: no snap-back {:?}",
            r.curve
        );
        assert!(r.curve.last().unwrap().1 < 0.5 * r.peak_force);
        assert!(dissipated.iter().any(|d| d.0 == "dissipation"));
        assert!(
            dissipated
                .iter()
                .all(|d| d.1 > -1e-12 * r.peak_force * 0.01),
            "negative dissipation {dissipated:?}"
        );
        // Energy balance against the law.
        let mat = p.material();
        let nh = r.gauss.history_names.len();
        let mut law = 0.0;
        for i in 0..r.gauss.x.len() {
            let k = r.gauss.history[i * nh + 1];
            let k0 = mat.k0 * (mat.k0_factor)(r.gauss.x[i]);
            law += r.gauss.area[i] * point_dissipation(&mat, k0, k);
        }
        let path: f64 = dissipated.iter().map(|d| d.1).sum();
        println!(
            "n = {n}: {} steps, peak {:.5}, snap-back to δ = {back:.3e} (peak at {:.3e}); dissipation path {path:.5e} vs law {law:.5e} ({:+.2} %)",
            r.steps,
            r.peak_force,
            r.curve[ipk].0,
            100.0 * (path / law - 1.0)
        );
        assert!(
            (path / law - 1.0).abs() < 1e-3,
            "n = {n}: path dissipation {path} vs law {law}"
        );
        // The cylindrical arc-length on the same mesh.
        match p.run_with(
            mesh,
            et,
            &p.bc(),
            &settings(PathControl::Cylindrical),
            |_, _| {},
        ) {
            Err(macro_fem::FemError::Numerical {
                what,
                location,
                when,
            }) => {
                println!("n = {n}, cylindrical: {what} ({location}; {when})");
                assert!(when.contains("arc-length step") && !location.is_empty());
            }
            Err(e) => panic!("n = {n}: cylindrical: {e}"),
            Ok(c) => {
                assert!(c.completed);
                assert!((c.peak_force / r.peak_force - 1.0).abs() < 1e-3);
            }
        }
    }
}
