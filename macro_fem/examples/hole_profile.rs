//! Profiling driver for the plate-with-hole solve (FE_PROBLEMS.md H, exact far field): reads
//! one gmsh mesh and solves it `--repeat` times, printing the wall time of each solve
//! (`Solution::solve_s`), so that `perf record` sees many solves of one problem:
//!
//! ```sh
//! cargo build --release -p macro_fem --example hole_profile
//! perf record -g target/release/examples/hole_profile --element Q9/Q4 --repeat 5 m.msh
//! ```
use macro_fem::element::ElementType;
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem};

fn main() {
    let mut element = String::from("T6/T3");
    let mut repeat = 3usize;
    let mut path = None;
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
            _ => path = Some(a),
        }
    }
    let etype = ElementType::parse(&element).expect("element name");
    let path = path.expect("a .msh file");
    let mesh = meshes::gmsh::read(std::path::Path::new(&path)).expect("mesh");
    let a = 0.216;
    let problem = HoleProblem {
        a,
        t: 1.0,
        loading: HoleLoading::Exact,
        material: Engineering {
            e: 2600.0,
            nu: 0.3,
            n: if etype.phi.is_some() { 0.5 } else { 0.0 },
            l_b: if etype.phi.is_some() { a / 1.063 } else { 0.0 },
        },
    };
    for _ in 0..repeat.max(1) {
        let sol = problem.solve(mesh.clone(), etype).expect("solve");
        println!(
            "dofs {} solve_s {:.4} scf {:.9} stages {:?}",
            sol.dofs,
            sol.solve_s,
            sol.scalar("scf").unwrap_or(f64::NAN),
            sol.stages
        );
    }
}
