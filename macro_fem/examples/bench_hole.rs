//! fedem's side of scripts/bench/fem_vs_dolfinx.sh: the plate with a hole (FE_PROBLEMS.md H)
//! solved on each given gmsh mesh, timed, one JSON line per mesh.
//!
//! ```sh
//! cargo run --release -p macro_fem --example bench_hole -- --element T6/T3 --loading exact \
//!     --repeat 5 [--ordering auto|amd|nd|split] m1.msh m2.msh
//! ```
//!
//! Timed (`median_s`, `min_s`, `max_s` over `--repeat` runs): `Solution::solve_s` of
//! `macro_fem::problems::solve_linear_with`, the stages that dolfinx's timers cover
//! (scripts/bench/fem_vs_dolfinx.py): the sparsity pattern and element scatter maps
//! (dolfinx: the sparsity pattern in `assemble_matrix`), the fill-reducing ordering and the
//! symbolic Cholesky (MUMPS analysis), the assembly of K_ff and f (matrix, vector, lifting and
//! BCs) with the rigid-mode and stiffness checks, the numeric Cholesky and the solve (MUMPS
//! factorization and solve), and fedem's residual assembly that confirms convergence (no
//! dolfinx counterpart inside its timer). Not timed: the mesh reading, the model build
//! (`model_s`: cell Jacobian checks, DOF numbering, evaluation of the Dirichlet data — the
//! counterparts of dolfinx's mesh, function space and boundary-condition set-up, all before its
//! timers), the post-processing (SCF, reactions). The medians of the stages are given too
//! (`stages`), and the factor's entries and flops (`factor_nnz`, `factor_flops`).
//!
//! Material: E = 2600, ν = 0.3, N = 0.5, l_b = a/1.063, T = 1, a = 0.216 (the committed
//! references' set). `--loading exact` (default) prescribes the exact Cosserat far field on
//! "right"/"top" (no finite-width error, so the SCF error against the closed form is the
//! discretization error); `traction` is the uniform traction. `--ordering` (default `amd`)
//! selects nested dissection or AMD for the Cholesky factorization.

use macro_fem::FillOrdering;
use macro_fem::element::ElementType;
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem, StageTimes};
use std::path::PathBuf;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut element = String::from("T6/T3");
    let mut repeat = 3usize;
    let mut loading = HoleLoading::Exact;
    let mut ordering = FillOrdering::default();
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
            "--ordering" => {
                ordering = match args.next().as_deref() {
                    Some("nd") => FillOrdering::NestedDissection,
                    Some("amd") => FillOrdering::Amd,
                    Some("split") => FillOrdering::Split,
                    Some("auto") => FillOrdering::Auto,
                    other => {
                        eprintln!("--ordering auto|amd|nd|split, not {other:?}");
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
        let mut runs: Vec<StageTimes> = Vec::new();
        let mut last = None;
        for _ in 0..repeat.max(1) {
            let sol = problem
                .solve_with(mesh.clone(), etype, ordering)
                .unwrap_or_else(|e| {
                    eprintln!("{}: {e}", path.display());
                    std::process::exit(3)
                });
            runs.push(sol.stages);
            last = Some(sol);
        }
        let sol = last.expect("at least one run");
        let times: Vec<f64> = runs.iter().map(StageTimes::timed).collect();
        let stage = |f: fn(&StageTimes) -> f64| median(runs.iter().map(f).collect());
        let (nnz, flops, supernodal) = sol
            .factor
            .map_or((0, 0.0, false), |f| (f.nnz, f.flops, f.supernodal));
        println!(
            "{{\"mesh\":\"{}\",\"element\":\"{}\",\"ordering\":\"{}\",\"dofs\":{},\"elements\":{},\"median_s\":{},\"min_s\":{},\"max_s\":{},\"model_s\":{},\"stages\":{{\"pattern_s\":{},\"analysis_s\":{},\"assembly_s\":{},\"factor_s\":{},\"solve_s\":{}}},\"factor_nnz\":{},\"factor_flops\":{:e},\"supernodal\":{},\"scf\":{},\"threads\":\"{}\"}}",
            path.display(),
            element,
            match ordering {
                FillOrdering::NestedDissection => "nd",
                FillOrdering::Amd => "amd",
                FillOrdering::Split => "split",
                FillOrdering::Auto => "auto",
            },
            sol.dofs,
            sol.elements,
            median(times.clone()),
            times.iter().cloned().fold(f64::INFINITY, f64::min),
            times.iter().cloned().fold(0.0, f64::max),
            stage(|s| s.model_s),
            stage(|s| s.pattern_s),
            stage(|s| s.analysis_s),
            stage(|s| s.assembly_s),
            stage(|s| s.factor_s),
            stage(|s| s.solve_s),
            nnz,
            flops,
            supernodal,
            sol.scalar("scf").unwrap_or(f64::NAN),
            std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "all".into())
        );
    }
}
