//! fedem's side of scripts/bench/fem_vs_dolfinx.sh: the plate with a hole (FE_PROBLEMS.md H,
//! traction variant) solved on each given gmsh mesh, timed, one JSON line per mesh.
//!
//! ```sh
//! cargo run --release --example bench_hole -- --element T6/T3 --loading exact --repeat 5 m1.msh m2.msh
//! ```
//!
//! Timed (`median_s`, `min_s`, `max_s` over `--repeat` runs): `Solution::solve_s` of
//! `macro_fem::problems::solve_linear`, i.e. everything from the read mesh to the solution
//! vector — the model build (`Model::new`: cell Jacobian checks, DOF numbering, evaluation of
//! the Dirichlet data, sparsity pattern and scatter maps), the solver set-up (node-graph AMD
//! ordering and symbolic Cholesky, the one assembly at the unloaded state with the rigid-mode
//! and stiffness checks), numeric factorization, solve and the residual assembly; not the mesh
//! reading and not the post-processing (SCF, reactions). `model_s` is the median time of
//! `Model::new` alone (measured in separate runs): the part dolfinx's timed region has no
//! counterpart for except the sparsity pattern (its DOF map and boundary-condition set-up are
//! outside its timers). Material: E = 2600, ν = 0.3, N = 0.5, l_b = a/1.063,
//! T = 1, a = 0.216 (the committed references' set). `--loading exact` (default) prescribes
//! the exact Cosserat far field on "right"/"top" (no finite-width error, so the SCF error
//! against the closed form is the discretization error); `traction` is the uniform traction.

use macro_fem::Model;
use macro_fem::element::ElementType;
use macro_fem::material::Formulation;
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem};
use std::path::PathBuf;

fn main() {
    let mut element = String::from("T6/T3");
    let mut repeat = 3usize;
    let mut loading = HoleLoading::Exact;
    let mut meshes = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--element" => element = args.next().expect("--element NAME"),
            "--repeat" => {
                repeat = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .expect("--repeat N")
            }
            "--loading" => {
                loading = match args.next().as_deref() {
                    Some("exact") => HoleLoading::Exact,
                    Some("traction") => HoleLoading::Traction,
                    other => {
                        eprintln!("--loading exact|traction, not {other:?}");
                        std::process::exit(2)
                    }
                }
            }
            _ => meshes.push(PathBuf::from(a)),
        }
    }
    let etype = ElementType::parse(&element).unwrap_or_else(|| {
        eprintln!("unknown element {element}");
        std::process::exit(2)
    });
    let a = 0.216;
    let problem = HoleProblem {
        a,
        t: 1.0,
        loading,
        material: Engineering {
            e: 2600.0,
            nu: 0.3,
            n: if etype.phi.is_some() { 0.5 } else { 0.0 },
            l_b: if etype.phi.is_some() { a / 1.063 } else { 0.0 },
        },
    };
    for path in meshes {
        let mesh = meshes::gmsh::read(&path).unwrap_or_else(|e| {
            eprintln!("{}: {e}", path.display());
            std::process::exit(2)
        });
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..repeat.max(1) {
            let sol = problem.solve(mesh.clone(), etype).unwrap_or_else(|e| {
                eprintln!("{}: {e}", path.display());
                std::process::exit(3)
            });
            times.push(sol.solve_s);
            last = Some(sol);
        }
        let sol = last.expect("at least one run");
        times.sort_by(f64::total_cmp);
        let formulation = if etype.phi.is_some() {
            Formulation::Micropolar
        } else {
            Formulation::Classical
        };
        let bc = problem.bc(formulation);
        let mut model_times: Vec<f64> = (0..repeat.max(1))
            .map(|_| {
                let m = mesh.clone();
                let t0 = std::time::Instant::now();
                let model = Model::new(m, etype, formulation, &bc).unwrap_or_else(|e| {
                    eprintln!("{}: {e}", path.display());
                    std::process::exit(3)
                });
                let dt = t0.elapsed().as_secs_f64();
                drop(model);
                dt
            })
            .collect();
        model_times.sort_by(f64::total_cmp);
        println!(
            "{{\"mesh\":\"{}\",\"element\":\"{}\",\"dofs\":{},\"elements\":{},\"median_s\":{},\"min_s\":{},\"max_s\":{},\"model_s\":{},\"scf\":{},\"threads\":\"{}\"}}",
            path.display(),
            element,
            sol.dofs,
            sol.elements,
            times[times.len() / 2],
            times[0],
            times[times.len() - 1],
            model_times[model_times.len() / 2],
            sol.scalar("scf").unwrap_or(f64::NAN),
            std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into())
        );
    }
}
