//! Cost against accuracy on the plate with a hole (FE_PROBLEMS.md H, exact far field on the
//! outer edges): assembly + factorization + solve wall time (median of `--repeat` runs) against
//! DOFs and against the SCF error, for T6/T3 and Q9/Q4 on the built-in structured meshes, or
//! on given gmsh meshes (traction variant, SCF error against the infinite-plate closed form):
//!
//! ```sh
//! cargo bench -p macro_fem --bench hole                       # built-in refinements
//! cargo bench -p macro_fem --bench hole -- --element Q9/Q4 /abs/m1.msh /abs/m2.msh
//! ```
//!
//! Timed: `Solution::solve_s` of `macro_fem::problems::solve_linear`, from the sparsity
//! pattern on (pattern and scatter maps, ordering and symbolic Cholesky, assembly with the
//! rigid-mode check, numeric factorization, solve, residual check); not the mesh generation or
//! reading and not the model build (DOF numbering, Jacobian checks, Dirichlet data).
//! Material: E = 2600, ν = 0.3, N = 0.5, a/l_b = 1.063, a = 0.216, T = 1 (closed-form SCF
//! 2.554820).

use macro_fem::analytic;
use macro_fem::element::ElementType;
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem};
use meshes::structured;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut elements = vec!["T6/T3".to_string(), "Q9/Q4".to_string()];
    let mut repeat = 3usize;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--element" => elements = vec![args.next().expect("--element NAME")],
            "--repeat" => {
                repeat = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .expect("--repeat N")
            }
            "--bench" => {}
            _ => files.push(a),
        }
    }
    let a = 0.216;
    let l_b = a / 1.063;
    let exact = analytic::hole_scf(0.3, 0.5, a, l_b);
    let problem = |loading| HoleProblem {
        a,
        t: 1.0,
        loading,
        material: Engineering {
            e: 2600.0,
            nu: 0.3,
            n: 0.5,
            l_b,
        },
    };
    println!("| element | mesh | DOFs | wall (ms, median of {repeat}) | SCF | SCF error |");
    println!("|---|---|---:|---:|---:|---:|");
    for e in &elements {
        let et = ElementType::parse(e).expect("element name");
        let meshes: Vec<(String, meshes::Mesh, HoleLoading)> = if files.is_empty() {
            [(8usize, 8usize), (16, 16), (32, 24), (48, 32), (64, 48)]
                .iter()
                .map(|&(nr, nt)| {
                    (
                        format!("structured {nr}×{nt}, L = 8a"),
                        structured::quarter_plate_with_hole(
                            et.cell_kind(),
                            a,
                            8.0 * a,
                            nr,
                            nt,
                            60.0,
                        )
                        .expect("mesh"),
                        HoleLoading::Exact,
                    )
                })
                .collect()
        } else {
            files
                .iter()
                .map(|f| {
                    (
                        f.clone(),
                        meshes::gmsh::read(std::path::Path::new(f)).unwrap_or_else(|e| {
                            // cargo bench runs in macro_fem/: give absolute paths.
                            eprintln!("{f}: {e}");
                            std::process::exit(2)
                        }),
                        HoleLoading::Traction,
                    )
                })
                .collect()
        };
        for (name, mesh, loading) in meshes {
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..repeat.max(1) {
                let sol = problem(loading).solve(mesh.clone(), et).expect("solve");
                times.push(sol.solve_s);
                last = Some(sol);
            }
            let sol = last.expect("at least one run");
            let scf = sol.scalar("scf").expect("scf");
            println!(
                "| {e} | {name} | {} | {:.1} | {scf:.5} | {:+.3e} |",
                sol.dofs,
                1e3 * median(times),
                scf / exact - 1.0
            );
        }
    }
}
