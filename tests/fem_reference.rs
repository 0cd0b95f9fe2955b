//! fedem against FEniCSx (dolfinx 0.5.2) on the same gmsh meshes: the committed references
//! of tests/references/ (scripts/reference/make_references.sh) solve exactly the discrete
//! problems of FE_PROBLEMS.md, so fedem's fields must agree to round-off of the two direct
//! solvers. Tolerance 1e-8 relative (FE_PROBLEMS.md / issue 5): the systems have condition
//! numbers ≈ 1e6–1e8, so the two LU solutions differ by ≈ 1e-16 × cond.
//!
//! When `/usr/bin/python3 -c "import dolfinx"` works, one reference is also regenerated for
//! real in a temporary folder and compared with the committed one and with fedem.

use coupling::commands::compare::{
    Reference, compare_fields, compare_scalars, match_nodes, solution_scalars,
};
use macro_fem::element::ElementType;
use macro_fem::problems::{Engineering, HoleLoading, HoleProblem, LayerProblem, Solution};
use meshes::Mesh;
use std::path::{Path, PathBuf};
use std::process::Command;

const TOL: f64 = 1e-8;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn reference(name: &str) -> Reference {
    Reference::read(&root().join("tests/references").join(name)).unwrap()
}

fn load(r: &Reference, key: &str) -> f64 {
    r.load[key].as_f64().unwrap_or_else(|| panic!("load.{key}"))
}

/// Solves the reference's problem with fedem on the reference's mesh.
fn solve(r: &Reference, mesh_path: &Path) -> (Mesh, Solution) {
    let mesh = meshes::gmsh::read(mesh_path).unwrap();
    let etype = ElementType::parse(&r.element).unwrap();
    let material = Engineering {
        e: r.material.e,
        nu: r.material.nu,
        n: r.material.n,
        l_b: r.material.l_b,
    };
    let sol = match r.problem.as_str() {
        "plate_hole" => HoleProblem {
            a: load(r, "a"),
            t: load(r, "T"),
            loading: match r.variant.as_deref() {
                Some("exact") => HoleLoading::Exact,
                _ => HoleLoading::Traction,
            },
            material,
        }
        .solve(mesh.clone(), etype),
        "shear_layer" => LayerProblem {
            top_u: load(r, "U"),
            clamp_phi: true,
            material,
        }
        .solve(mesh.clone(), etype),
        p => panic!("unknown problem {p}"),
    }
    .unwrap();
    (mesh, sol)
}

/// Asserts that fedem's solution of the reference's problem equals the reference.
fn agree(r: &Reference, mesh_path: &Path, what: &str) {
    let (mesh, sol) = solve(r, mesh_path);
    let etype = ElementType::parse(&r.element).unwrap();
    let c = compare_fields(&mesh, &etype, r, &sol.u, &sol.phi, &sol.phi_nodes)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    println!(
        "{what}: {} nodes; u L2 {:.2e} H1 {:.2e} max {:.2e}; phi L2 {:?} H1 {:?}",
        c.nodes,
        c.u_l2.rel.unwrap(),
        c.u_h1.rel.unwrap(),
        c.u_max.rel.unwrap(),
        c.phi_l2.and_then(|n| n.rel),
        c.phi_h1.and_then(|n| n.rel)
    );
    assert!(c.worst_rel() < TOL, "{what}: fields differ: {c:#?}");
    let s = compare_scalars(r, &solution_scalars(&sol));
    let wanted: &[&str] = if r.variant.as_deref() == Some("exact") {
        &["scf", "energy", "reaction_x_left", "reaction_x_right"]
    } else if r.problem == "plate_hole" {
        &["scf", "energy", "reaction_x_left"]
    } else {
        &["g_app", "energy", "reaction_x_top"]
    };
    for name in wanted {
        let d = s
            .iter()
            .find(|d| d.name == *name)
            .unwrap_or_else(|| panic!("{what}: fedem does not report {name}"));
        println!(
            "{what}: {name} fedem {} reference {} (rel {:.1e})",
            d.fedem,
            d.reference,
            d.rel.unwrap()
        );
        assert!(d.rel.unwrap() < TOL, "{what}: {d:?}");
    }
}

fn committed(name: &str) {
    let r = reference(name);
    agree(&r, &root().join(&r.mesh), name);
}

#[test]
fn hole_t6_t3_micropolar() {
    committed("hole_T6-T3.json");
}

#[test]
fn hole_t6_t6_micropolar() {
    committed("hole_T6-T6.json");
}

#[test]
fn hole_q9_q4_micropolar() {
    committed("hole_Q9-Q4.json");
}

#[test]
fn hole_q9_q9_micropolar() {
    committed("hole_Q9-Q9.json");
}

/// The "exact" variant: the exact Cosserat field (reference-solutions.md §2.4) as nodal
/// Dirichlet data on "right" and "top" in both codes (fedem's `analytic::HoleField`,
/// the script's own implementation of the same formulas).
#[test]
fn hole_exact_far_field_t6_t3_and_q9_q4() {
    for name in ["hole_exact_T6-T3.json", "hole_exact_Q9-Q4.json"] {
        committed(name);
    }
}

#[test]
fn hole_classical_t6_q9_t3_q4() {
    for name in [
        "hole_T6.json",
        "hole_Q9.json",
        "hole_T3.json",
        "hole_Q4.json",
    ] {
        committed(name);
    }
}

#[test]
fn layer_micropolar_every_pair() {
    for name in [
        "layer_T6-T3.json",
        "layer_T6-T6.json",
        "layer_Q9-Q4.json",
        "layer_Q9-Q9.json",
        "layer_Q9-Q4_lb1.json",
    ] {
        committed(name);
    }
}

/// A reference on another mesh, with a moved node, or of another element order is refused,
/// naming what differs (what `fedem compare` turns into exit 2).
#[test]
fn mismatched_references_are_refused() {
    let r = reference("hole_T6-T3.json");
    let mesh = meshes::gmsh::read(&root().join(&r.mesh)).unwrap();
    // The T6 mesh solved as Q9/Q4: the cells are not the element's.
    let e = compare_fields(
        &mesh,
        &ElementType::parse("Q9/Q4").unwrap(),
        &r,
        &vec![[0.0; 2]; mesh.nodes.len()],
        &vec![0.0; mesh.nodes.len()],
        &[],
    )
    .unwrap_err();
    assert!(e.contains("is a Tri6, not the Quad9"), "{e}");
    let coarse = meshes::gmsh::read(&root().join("meshes/tests/data/hole_t6_41.msh")).unwrap();
    let e = match_nodes(&coarse, &r).unwrap_err();
    assert!(e.contains("925 nodes") && e.contains("117"), "{e}");
    let mut moved = r.clone();
    moved.nodes[17][0] += 1e-9;
    let e = match_nodes(&mesh, &moved).unwrap_err();
    assert!(e.contains("reference node 17"), "{e}");
    // The T6/T3 reference against a T6/T6 solution: φ lives on different nodes.
    let p2 = reference("hole_T6-T6.json");
    let (_, sol) = solve(&p2, &root().join(&p2.mesh));
    let e = compare_fields(
        &mesh,
        &ElementType::parse("T6/T6").unwrap(),
        &r,
        &sol.u,
        &sol.phi,
        &sol.phi_nodes,
    )
    .unwrap_err();
    assert!(
        e.contains("φ lives on 247 nodes in the reference and on 925"),
        "{e}"
    );
}

/// The regeneration path: with dolfinx on /usr/bin/python3, the hole T6/T3 reference is
/// recomputed in a temporary folder and must equal the committed one (same dolfinx, same
/// mesh: 1e-10) and fedem (1e-8). Without dolfinx the committed reference alone is used.
#[test]
fn regenerated_reference_matches_committed_and_fedem() {
    let dolfinx = Command::new("/usr/bin/python3")
        .args(["-c", "import dolfinx, gmsh, scipy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !dolfinx {
        println!(
            "################ FEniCSx: dolfinx is NOT importable on /usr/bin/python3: the \
             committed references of tests/references/ are used, nothing was regenerated \
             ################"
        );
        eprintln!("FEniCSx: dolfinx not available, committed references only");
        return;
    }
    let committed = reference("hole_T6-T3.json");
    let dir = std::env::temp_dir().join(format!("fedem-fenicsx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("hole_T6-T3.json");
    let mesh = root().join(&committed.mesh);
    let m = &committed.material;
    let status = Command::new("/usr/bin/python3")
        .arg(root().join("scripts/reference/plate_hole.py"))
        .args(["--mesh", mesh.to_str().unwrap()])
        .args(["--element", &committed.element])
        .args(["--E", &m.e.to_string(), "--nu", &m.nu.to_string()])
        .args(["--N", &m.n.to_string(), "--l_b", &m.l_b.to_string()])
        .args(["--T", &load(&committed, "T").to_string()])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "plate_hole.py failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let fresh = Reference::read(&out).unwrap();
    println!(
        "################ FEniCSx: regenerated hole_T6-T3 with dolfinx {} in {} ################",
        fresh.dolfinx_version.as_deref().unwrap_or("?"),
        dir.display()
    );
    eprintln!("FEniCSx: reference regenerated with dolfinx");
    // Fresh against committed: the same program on the same mesh.
    let umax = committed
        .u
        .iter()
        .flatten()
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    let du = committed
        .u
        .iter()
        .zip(&fresh.u)
        .flat_map(|(a, b)| [(a[0] - b[0]).abs(), (a[1] - b[1]).abs()])
        .fold(0.0_f64, f64::max);
    assert_eq!(fresh.nodes, committed.nodes);
    assert!(
        du <= 1e-10 * umax,
        "fresh vs committed u: {du:e} of {umax:e}"
    );
    let ds = (fresh.scalar("scf").unwrap() - committed.scalar("scf").unwrap()).abs();
    assert!(ds < 1e-10, "scf {ds:e}");
    agree(&fresh, &mesh, "regenerated hole_T6-T3");
    std::fs::remove_dir_all(&dir).ok();
}

fn fedem_compare(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fedem"))
        .current_dir(root())
        .arg("compare")
        .args(args)
        .output()
        .unwrap()
}

/// `fedem compare` end to end: agreement in summary.json, exit 2 for a reference of another
/// mesh, another element, another material.
#[test]
fn compare_command_reports_agreement_and_refuses_mismatches() {
    let out = std::env::temp_dir().join(format!("fedem-compare-{}", std::process::id()));
    let o = fedem_compare(&[
        "tests/references/shear_layer.toml",
        "--mesh",
        "tests/references/meshes/layer_q9_ny40.msh",
        "--reference",
        "tests/references/layer_Q9-Q4.json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("u H1-seminorm") && stdout.contains("g_app"),
        "{stdout}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let r = &s["results"];
    assert!(r["worst_field_rel"].as_f64().unwrap() < TOL, "{r}");
    assert!(r["g_app_rel_diff"].as_f64().unwrap() < TOL, "{r}");
    assert!(r["phi_h1_rel"].as_f64().unwrap() < TOL, "{r}");
    assert_eq!(
        s["command"].as_str().map(|c| c.contains("compare")),
        Some(true)
    );
    assert!(out.join("compare.vtu").exists());

    // A reference computed on another mesh.
    let o = fedem_compare(&[
        "tests/references/plate_hole_traction.toml",
        "--mesh",
        "meshes/tests/data/hole_t6_41.msh",
        "--reference",
        "tests/references/hole_T6-T3.json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("hole_T6-T3.json") && err.contains("925 nodes"),
        "{err}"
    );

    // Scene and reference disagree on the element and a material constant: both named.
    let o = fedem_compare(&[
        "tests/references/plate_hole_traction.toml",
        "--mesh",
        "tests/references/meshes/hole_t6_n6.msh",
        "--reference",
        "tests/references/hole_T6-T3.json",
        "--set",
        "mesh.element=\"T6/T6\"",
        "--set",
        "material.N=0.6",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`mesh.element`") && err.contains("`material.N`"),
        "{err}"
    );
    std::fs::remove_dir_all(&out).ok();
}

/// `fedem compare` refuses a scene whose geometry is not the reference's: the hole radius
/// (a = 1.0 against the reference's 0.216 used to compare fields of two different problems,
/// exit 0 with worst_field_rel 1.19) and the layer height, each exit 2 naming the key and
/// both values.
#[test]
fn compare_refuses_a_scene_of_another_geometry() {
    let out = std::env::temp_dir().join(format!("fedem-compare-geom-{}", std::process::id()));
    for (scene, mesh, reference, sets, key, values) in [
        (
            "tests/references/plate_hole_traction.toml",
            "tests/references/meshes/hole_t6_n6.msh",
            "tests/references/hole_exact_T6-T3.json",
            ["loading.mode=exact", "geometry.hole_radius=1.0"],
            "geometry.hole_radius",
            ["is 1 but the reference has 0.2159"],
        ),
        (
            "tests/references/shear_layer.toml",
            "tests/references/meshes/layer_q9_ny40.msh",
            "tests/references/layer_Q9-Q4.json",
            ["loading.clamp_phi=true", "geometry.height=2.0"],
            "geometry.height",
            ["is 2 but the reference has 1"],
        ),
    ] {
        let o = fedem_compare(&[
            scene,
            "--mesh",
            mesh,
            "--reference",
            reference,
            "--set",
            sets[0],
            "--set",
            sets[1],
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {err}");
        assert!(err.contains(&format!("key `{key}`")), "{sets:?}: {err}");
        for v in values {
            assert!(err.contains(v), "{sets:?}: {v} missing: {err}");
        }
    }
    std::fs::remove_dir_all(&out).ok();
}

/// A reference whose u and φ are zeroed (a degenerate file) is refused, exit 2 naming the
/// file, the field and the absolute difference; it used to report worst_field_rel = 0.
#[test]
fn compare_refuses_an_all_zero_reference() {
    let dir = std::env::temp_dir().join(format!("fedem-compare-zero-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/references/layer_Q9-Q4.json")).unwrap(),
    )
    .unwrap();
    for u in r["u"].as_array_mut().unwrap() {
        *u = serde_json::json!([0.0, 0.0]);
    }
    for p in r["phi"].as_array_mut().unwrap() {
        *p = serde_json::json!(0.0);
    }
    let zeroed = dir.join("layer_zeroed.json");
    std::fs::write(&zeroed, r.to_string()).unwrap();
    let o = fedem_compare(&[
        "tests/references/shear_layer.toml",
        "--mesh",
        "tests/references/meshes/layer_q9_ny40.msh",
        "--reference",
        zeroed.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for s in [
        "layer_zeroed.json",
        "key `u`",
        "key `phi`",
        "is identically zero",
    ] {
        assert!(err.contains(s), "{s} missing: {err}");
    }
    assert!(!dir.join("out/summary.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// A reference holding a number whose square overflows (u = 1e308) is refused when it is
/// read, exit 2 naming the file and the entry; it used to print `inf` in the table and end
/// with exit 3 "u_l2_abs is inf".
#[test]
fn compare_refuses_an_overflowing_reference() {
    let dir = std::env::temp_dir().join(format!("fedem-compare-huge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/references/layer_Q9-Q4.json")).unwrap(),
    )
    .unwrap();
    r["u"][5][1] = serde_json::json!(1e308);
    let huge = dir.join("layer_huge.json");
    std::fs::write(&huge, r.to_string()).unwrap();
    let o = fedem_compare(&[
        "tests/references/shear_layer.toml",
        "--mesh",
        "tests/references/meshes/layer_q9_ny40.msh",
        "--reference",
        huge.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("layer_huge.json") && err.contains("key `u[5][1]`"),
        "{err}"
    );
    assert!(o.stdout.is_empty(), "no table for a refused reference");
    std::fs::remove_dir_all(&dir).ok();
}
