//! What the second-gradient continuum costs: wall time against error for the mixed
//! second-gradient element (Q9F5L1) on the clamped shear layer (reference §4.2) and on the
//! manufactured field (§4.4), next to the micropolar solver (Q9/Q4) on its own clamped layer
//! (FE_PROBLEMS.md S, reference §3) — one run, the same machine state.
//!
//! Each point is the median of `REPEAT` runs of the whole solve (model set-up, assembly,
//! factorization, the layers' post-processing); meshes are built and the manufactured field's
//! error norm is evaluated outside the timed region. Errors: the
//! layers' apparent moduli against their closed forms (relative), the manufactured field's
//! ‖u − u_h‖_L2 relative to ‖u‖_L2 (approximated by the finest mesh's ‖u_h‖).
//!
//! ```text
//! cargo run --release -p macro_fem --example gradient_cost -- [OUT_DIR] [REPEAT]
//! ```
//! (defaults `out/bench_gradient`, 5); writes `cost.csv`, `cost.md` and `cost.png`.

use macro_fem::analytic::layer_g_ratio;
use macro_fem::bc::{BoundaryConditions, Component};
use macro_fem::element::ElementType;
use macro_fem::gradient::analytic::{Manufactured, PlateGradient};
use macro_fem::gradient::{GradientLayer, LayerMode, body_load, error_norms, layer_mesh};
use macro_fem::material::{Formulation, GradientConstants, GradientElastic};
use macro_fem::problems::{Engineering, LayerProblem};
use macro_fem::{Model, Solver, SolverOptions};
use meshes::plot::{LinePlot, Series};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// One measured point: a problem on one mesh.
struct Point {
    problem: &'static str,
    element: &'static str,
    cells: usize,
    dofs: usize,
    error: f64,
    seconds: f64,
}

/// Median wall time of `repeat` calls of `f`, and the last result.
fn timed<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let t = Instant::now();
        last = Some(f());
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    (times[repeat / 2], last.expect("repeat ≥ 1"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().map_or("out/bench_gradient", |s| s.as_str()));
    let repeat: usize = args.get(1).map_or(Ok(5), |s| s.parse())?.max(1);
    std::fs::create_dir_all(&out)?;
    let mut points = Vec::new();

    // Gradient layer, both plates clamped, h/l = 10 (μ_app/μ = 1.24997).
    let q9g = ElementType::parse("Q9F5L1").ok_or("element")?;
    for ny in [4, 8, 16, 32, 64, 128] {
        let k = GradientConstants::from_engineering(2600.0, 0.3, 0.1);
        let p = GradientLayer {
            mode: LayerMode::Shear,
            ends: PlateGradient::Clamped,
            top_u: 0.01,
            top_double_traction: 0.0,
            k,
        };
        let mesh = layer_mesh(q9g.cell_kind(), 1.0, 0.1, 1, ny, 1.0)?;
        let (s, sol) = timed(repeat, || p.solve(mesh.clone(), q9g));
        let sol = sol?;
        let ratio = sol.scalar("ratio").ok_or("no ratio")?;
        let exact = sol.scalar("ratio_reference").ok_or("no reference")?;
        points.push(Point {
            problem: "gradient layer h/l = 10",
            element: "Q9F5L1",
            cells: ny,
            dofs: sol.dofs,
            error: (ratio / exact - 1.0).abs(),
            seconds: s,
        });
    }

    // Micropolar layer, φ = 0 on both plates, h/l_b = 10, N = 0.5 (G_app/μ = 1.1095).
    let q94 = ElementType::parse("Q9/Q4").ok_or("element")?;
    for ny in [4, 8, 16, 32, 64, 128] {
        let mat = Engineering {
            e: 2.6,
            nu: 0.3,
            n: 0.5,
            l_b: 1.0,
        };
        let h = 10.0;
        let p = LayerProblem {
            top_u: 0.01 * h,
            clamp_phi: true,
            material: mat,
        };
        let mesh = layer_mesh(q94.cell_kind(), h, 1.0, 1, ny, 1.0)?;
        let (s, sol) = timed(repeat, || p.solve(mesh.clone(), q94));
        let sol = sol?;
        let g = sol.scalar("g_app").ok_or("no g_app")? / mat.constants().mu;
        let exact = layer_g_ratio(0.5, 1.0, h);
        points.push(Point {
            problem: "micropolar layer h/l_b = 10",
            element: "Q9/Q4",
            cells: ny,
            dofs: sol.dofs,
            error: (g / exact - 1.0).abs(),
            seconds: s,
        });
    }

    // Gradient manufactured field on the unit square (λ = 2, μ = 1, l = 0.1).
    let k = GradientConstants {
        lambda: 2.0,
        mu: 1.0,
        l: 0.1,
    };
    let ex = Manufactured { k };
    let mut manufactured = Vec::new();
    for n in [4, 8, 16, 32, 64] {
        let mesh = meshes::structured::rectangle(
            q9g.cell_kind(),
            [0.0; 2],
            [1.0, 1.0],
            [n, n],
            [1.0, 1.0],
        )?;
        let mat = GradientElastic::new(k);
        let (s, res) = timed(repeat, || {
            let mut bc = BoundaryConditions::default();
            for g in ["bottom", "right", "top", "left"] {
                bc.fix(g, Component::Ux, 0.0)
                    .fix(g, Component::Uy, 0.0)
                    .clamp_gradient(g);
            }
            bc.loads.push(body_load(move |p| ex.body_force(p)));
            let model = Model::new(mesh.clone(), q9g, Formulation::Gradient, &bc)?;
            let mut solver = Solver::new(&model, &mat, SolverOptions::default())?;
            solver.solve_to(1.0, 1, |_, _| {})?;
            let u = std::mem::take(&mut solver.u);
            drop(solver);
            Ok::<_, macro_fem::FemError>((model, u))
        });
        // The error norm (a fine quadrature of the exact field) is not part of the cost.
        let (model, u) = res?;
        let mut solver = Solver::new(&model, &mat, SolverOptions::default())?;
        solver.u.copy_from_slice(&u);
        solver.lambda = 1.0;
        let (e, nd) = (error_norms(&solver, &ex).u_l2, u.len());
        manufactured.push((n, nd, e, s));
    }
    // Relative to ‖u‖: ‖u_h‖ ≈ ‖u‖ + O(e) on the finest mesh is enough for a cost table.
    let norm = {
        let mesh = meshes::structured::rectangle(
            q9g.cell_kind(),
            [0.0; 2],
            [1.0, 1.0],
            [64, 64],
            [1.0, 1.0],
        )?;
        let mut bc = BoundaryConditions::default();
        for g in ["bottom", "right", "top", "left"] {
            bc.fix(g, Component::Ux, 0.0)
                .fix(g, Component::Uy, 0.0)
                .clamp_gradient(g);
        }
        let model = Model::new(mesh, q9g, Formulation::Gradient, &bc)?;
        let mat = GradientElastic::new(k);
        let mut solver = Solver::new(&model, &mat, SolverOptions::default())?;
        // The error norm of the zero field is ‖u‖ itself.
        solver.lambda = 1.0;
        error_norms(&solver, &ex).u_l2
    };
    for (n, nd, e, s) in manufactured {
        points.push(Point {
            problem: "gradient manufactured",
            element: "Q9F5L1",
            cells: n * n,
            dofs: nd,
            error: e / norm,
            seconds: s,
        });
    }

    // Table, CSV and plot.
    let mut csv = std::fs::File::create(out.join("cost.csv"))?;
    writeln!(csv, "problem,element,cells,dofs,relative_error,seconds")?;
    let mut md = std::fs::File::create(out.join("cost.md"))?;
    writeln!(
        md,
        "| problem | element | cells | DOFs | relative error | wall time (ms, median of {repeat}) |"
    )?;
    writeln!(md, "|---|---|---:|---:|---:|---:|")?;
    for p in &points {
        writeln!(
            csv,
            "{},{},{},{},{:.6e},{:.6e}",
            p.problem, p.element, p.cells, p.dofs, p.error, p.seconds
        )?;
        writeln!(
            md,
            "| {} | {} | {} | {} | {:.2e} | {:.3} |",
            p.problem,
            p.element,
            p.cells,
            p.dofs,
            p.error,
            1e3 * p.seconds
        )?;
        println!(
            "{:<30} {:<7} cells {:>5} dofs {:>6}  error {:.3e}  {:.3} ms",
            p.problem,
            p.element,
            p.cells,
            p.dofs,
            p.error,
            1e3 * p.seconds
        );
    }
    let mut plot = LinePlot {
        title: "cost against error: second-gradient vs micropolar".into(),
        x_label: "wall time (s)".into(),
        y_label: "relative error".into(),
        log_x: true,
        log_y: true,
        ..Default::default()
    };
    for name in [
        "gradient layer h/l = 10",
        "micropolar layer h/l_b = 10",
        "gradient manufactured",
    ] {
        let (x, y): (Vec<f64>, Vec<f64>) = points
            .iter()
            .filter(|p| p.problem == name && p.error > 0.0)
            .map(|p| (p.seconds, p.error))
            .unzip();
        plot.series.push(Series::line(name, &x, &y));
    }
    plot.write(&out.join("cost.png"), (900, 600))?;
    println!("wrote {}", out.join("cost.md").display());
    Ok(())
}
