//! End to end: `fedem run` on the FE scenes (summary.json contract, results against closed
//! forms, --set of the material keys, VTK and PNG outputs) and the exit-2 refusals.

mod cli_common;
mod homogenize_common;

use cli_common::{fedem, scene, tmp};
use std::path::{Path, PathBuf};

fn run(args: &[&str]) -> (i32, String, serde_json::Value, cli_common::TempOut) {
    // A short, unique folder name per argument list.
    let key = args.join("_");
    let mut h: u64 = 0xcbf29ce484222325;
    for b in key.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
    }
    let stem: String = key
        .replace(['/', '.', '=', ' ', '"', '[', ']', '{', '}', ','], "_")
        .chars()
        .rev()
        .take(60)
        .collect::<String>()
        .chars()
        .rev()
        .collect();
    let out = tmp(&format!("{stem}-{h:016x}"));
    let o = fedem()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let summary = std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or(serde_json::Value::Null);
    (o.status.code().unwrap_or(-1), err, summary, out)
}

/// The shipped hole scene: SCF within 1 % of (3 + F)/(1 + F) for N = 0.5 and 0.93 (via
/// --set), Kirsch for N = 0; summary.json carries the fixed keys.
#[test]
fn cosserat_hole_scene_gives_the_closed_form_scf() {
    let s = scene("cosserat_hole.toml");
    for (n, expect) in [("0.5", 2.554820), ("0.93", 2.135059), ("0", 3.0)] {
        let (code, err, sum, out) =
            run(&[s.to_str().unwrap(), "--set", &format!("material.N={n}")]);
        assert_eq!(code, 0, "{err}");
        let scf = sum["results"]["scf"].as_f64().unwrap();
        assert!(
            (scf / expect - 1.0).abs() < 0.01,
            "N = {n}: scf {scf} vs {expect}"
        );
        for k in [
            "fedem_version",
            "command",
            "scene",
            "scene_sha256",
            "seed",
            "threads",
            "wall_s",
            "stopped_by",
            "curve",
            "counts",
            "throughput",
            "results",
        ] {
            assert!(!sum[k].is_null(), "summary.json lacks {k}");
        }
        assert_eq!(sum["stopped_by"], "completed");
        assert!(sum["counts"]["dofs"].as_u64().unwrap() > 1000);
        assert!(out.join("fem.pvd").exists() && out.join("gauss.pvd").exists());
        assert!(out.join("load_curve.png").exists());
        let vtu = std::fs::read_to_string(out.join("gauss_00000.vtu")).unwrap();
        assert!(vtu.contains("\"T\"") && vtu.contains("\"M\""));
        let vtu = std::fs::read_to_string(out.join("fem_00000.vtu")).unwrap();
        assert!(vtu.contains("\"u\"") && vtu.contains("\"phi\""));
        if n == "0" {
            // The micropolar element with N = 0 reproduces Kirsch; the coupling length is
            // reported as undefined, not as a number.
            assert!(sum["material_constants"]["coupling_length_c"].is_null());
            assert!(sum["material_constants"]["seed_l_c"].is_null());
        }
    }
}

/// The shipped layer scene and --set of every material key and of the height.
#[test]
fn shear_layer_scene_gives_g_app_and_takes_set_overrides() {
    let s = scene("shear_layer.toml");
    let (code, err, sum, _) = run(&[s.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let g = sum["results"]["g_app_over_mu"].as_f64().unwrap();
    assert!((g / 1.32436 - 1.0).abs() < 2e-3, "{g}");
    let (code, err, sum, _) = run(&[
        s.to_str().unwrap(),
        "--set",
        "geometry.height=10",
        "--set",
        "mesh.plate_grading=8",
        "--set",
        "material.E=1300",
        "--set",
        "material.nu=0.25",
        "--set",
        "material.N=0.5",
        "--set",
        "material.l_b=1.0",
    ]);
    assert_eq!(code, 0, "{err}");
    let g = sum["results"]["g_app_over_mu"].as_f64().unwrap();
    assert!((g / 1.10946 - 1.0).abs() < 2e-3, "{g}");
    let mu = sum["material_constants"]["mu"].as_f64().unwrap();
    assert!((mu - 1300.0 / 2.5).abs() < 1e-9);
    // Free microrotation: no size effect.
    let (code, err, sum, _) = run(&[s.to_str().unwrap(), "--set", "loading.clamp_phi=false"]);
    assert_eq!(code, 0, "{err}");
    assert!((sum["results"]["g_app_over_mu"].as_f64().unwrap() - 1.0).abs() < 1e-9);
}

/// The localization scene (coarsened with --set to keep the test short) runs past the peak by
/// dissipation control, writes the damage field and reports a single inclined band; a run
/// that cannot converge stops with exit 3 and says where and when in summary.json.
#[test]
fn biaxial_localization_scene_runs_past_the_peak() {
    let s = scene("biaxial_localization.toml");
    let (code, err, sum, out) = run(&[
        s.to_str().unwrap(),
        "--set",
        "mesh.nx=8",
        "--set",
        "mesh.ny=12",
    ]);
    assert_eq!(code, 0, "{err}");
    let y = sum["curve"]["y"].as_array().unwrap();
    let peak = y.iter().filter_map(|v| v.as_f64()).fold(0.0, f64::max);
    let last = y.last().unwrap().as_f64().unwrap();
    assert!(
        last < 0.75 * peak,
        "not past the peak: last {last}, peak {peak}"
    );
    let res = &sum["results"];
    assert!(res["max_damage"].as_f64().unwrap() > 0.5);
    assert_eq!(res["band_stage_fraction"].as_f64().unwrap(), 0.7);
    let angle = res["band_angle_deg"].as_f64().unwrap();
    assert!((30.0..=50.0).contains(&angle), "band angle {angle}");
    assert!(out.join("damage.png").exists());
    let vtu = std::fs::read_to_string(out.join("gauss.pvd")).unwrap();
    assert!(vtu.contains("gauss_00000.vtu"));
    // The localization indicator of the loading tangent (macro_fem::localization): in the
    // band (damage above half its maximum) the critical band line lies along the fitted band,
    // and the Cosserat coupling keeps the acoustic tensor elliptic (ratio > 0: the band is a
    // regularized localization zone, not a discontinuity).
    let frames = homogenize_common::pvd(&out.join("gauss.pvd"));
    let last = homogenize_common::Frame::read(&frames.last().unwrap().1);
    let (ratio, critical, damage) = (
        &last.get("acoustic_ratio").1,
        &last.get("critical_band_angle_deg").1,
        &last.get("damage").1,
    );
    let dmax = damage.iter().copied().fold(0.0, f64::max);
    let mut band: Vec<f64> = (0..damage.len())
        .filter(|&k| damage[k] > 0.5 * dmax)
        .map(|k| critical[k])
        .collect();
    band.sort_by(f64::total_cmp);
    let median = band[band.len() / 2];
    let fitted = 90.0 - angle.abs();
    eprintln!(
        "critical band line in the band: median {median:.1}° over {} points; fitted band {fitted:.1}° to the axis; smallest ratio {:.3}",
        band.len(),
        ratio.iter().copied().fold(f64::INFINITY, f64::min)
    );
    assert!((median - fitted).abs() < 8.0, "{median} vs {fitted}");
    assert!(ratio.iter().all(|r| *r > 0.0 && *r <= 1.0 + 1e-12));
    let steps = sum["steps"].as_array().unwrap();
    assert!(steps.iter().any(|s| s["control"] == "dissipation"));
    assert!(
        steps
            .iter()
            .all(|s| s["dissipated"].as_f64().unwrap() > -1e-12)
    );
    // One Newton iteration and no cut-back cannot converge: exit 3, where and when.
    let (code, err, sum, _) = run(&[
        s.to_str().unwrap(),
        "--set",
        "mesh.nx=8",
        "--set",
        "mesh.ny=12",
        "--set",
        "solver.max_iterations=1",
        "--set",
        "solver.max_cutbacks=0",
    ]);
    assert_eq!(code, 3, "{err}");
    let why = sum["stopped_by"].as_str().unwrap();
    assert!(
        why.starts_with("failure:") && why.contains("where") && why.contains("when"),
        "{why}"
    );
}

/// Bad input: unknown key, non-physical values, wrong element for the material, missing
/// group in a gmsh mesh, fe2 not available — all exit 2 naming the key.
#[test]
fn bad_fem_scenes_are_exit_2_naming_the_key() {
    let s = scene("shear_layer.toml");
    let s = s.to_str().unwrap();
    for (set, key) in [
        ("material.Nu=0.3", "Nu"),
        ("material.nu=0.5", "material.nu"),
        ("material.N=1.0", "material.N"),
        ("material.l_b=-1", "material.l_b"),
        ("mesh.element=Q9", "mesh.element"),
        ("mesh.element=Q7/Q4", "mesh.element"),
        ("problem=plate", "problem"),
        ("solver.method=riks", "solver.method"),
    ] {
        let (code, err, _, _) = run(&[s, "--set", set]);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(err.contains(key), "{set}: {err}");
    }
    // The FE² schema refuses a micropolar-FE scene's tables, naming the key.
    let (code, err, _, _) = run(&[s, "--set", "kind=fe2"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("geometry"), "{err}");
    // A gmsh mesh without the groups of the problem.
    let (code, err, _, _) = run(&[
        scene("cosserat_hole.toml").to_str().unwrap(),
        "--set",
        &format!(
            "mesh.file=\"{}\"",
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/references/meshes/layer_q9_ny40.msh")
                .display()
        ),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("group"), "{err}");
}

/// A gmsh mesh named in the scene is read and solved (the committed reference mesh of the
/// plate with a hole, Q9/Q4).
#[test]
fn a_gmsh_mesh_named_in_the_scene_is_used() {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/references/meshes/hole_q9_n6.msh");
    let (code, err, sum, _) = run(&[
        scene("cosserat_hole.toml").to_str().unwrap(),
        "--set",
        &format!("mesh.file=\"{}\"", mesh.display()),
        "--set",
        "loading.mode=traction",
    ]);
    assert_eq!(code, 0, "{err}");
    let scf = sum["results"]["scf"].as_f64().unwrap();
    // Traction on a finite plate (L/a = 75) with the reference mesh: within 3 % of the
    // infinite-plate closed form (mesh resolution, not plate size, dominates).
    assert!((scf / 2.554820 - 1.0).abs() < 0.03, "{scf}");
}

/// Writes a scene file into a fresh temporary folder: the folder (removed when dropped, so
/// the caller keeps it while the file is used) and the file.
fn scene_file(name: &str, text: &str) -> (cli_common::TempOut, PathBuf) {
    let dir = tmp(&format!("scene-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    (dir, p)
}

/// The shear layer of problem S written with the generic lists (problem = "general") is the
/// same discrete problem as the preset scene: the x-reaction on "top" agrees to round-off,
/// and the lists are reported under summary.json `conditions`.
const LAYER_LISTS: &str = r#"
kind = "fem"
seed = 1
problem = "general"
[run]
max_steps = 10
[geometry]
width = 0.1
height = 1.0
[mesh]
element = "Q9/Q9"
nx = 1
ny = 32
[material]
model = "micropolar"
E = 2600.0
nu = 0.3
N = 0.5
l_b = 1.0
[[bc]]
group = "bottom"
component = "ux"
value = 0.0
[[bc]]
group = "bottom"
component = "uy"
value = 0.0
[[bc]]
group = "bottom"
component = "phi"
value = 0.0
[[bc]]
group = "top"
component = "ux"
value = 0.01
[[bc]]
group = "top"
component = "phi"
value = 0.0
[[bc]]
group = "domain"
component = "uy"
value = 0.0
"#;

#[test]
fn generic_lists_reproduce_the_preset_layer() {
    let (_dir, s) = scene_file("layer_lists", LAYER_LISTS);
    let (code, err, sum, _) = run(&[s.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let rx = sum["results"]["reaction_x_top"].as_f64().unwrap();
    assert_eq!(sum["conditions"].as_array().unwrap().len(), 6);
    assert_eq!(sum["conditions"][3]["source"], "bc[3]");
    assert_eq!(
        sum["conditions"][3]["condition"],
        "ux = 0.01 (× λ) on `top`"
    );
    // The preset scene on the same uniform mesh.
    let (code, err, pre, _) = run(&[
        scene("shear_layer.toml").to_str().unwrap(),
        "--set",
        "mesh.plate_grading=1.0",
    ]);
    assert_eq!(code, 0, "{err}");
    let tau = pre["results"]["tau"].as_f64().unwrap();
    assert!(
        (rx - tau * 0.1).abs() < 1e-12 * rx.abs(),
        "general {rx} vs preset {}",
        tau * 0.1
    );
    // The curve monitors the first scaled non-zero condition: the reaction on top.
    assert!(
        sum["curve"]["y_label"]
            .as_str()
            .unwrap()
            .contains("reaction ux on `top`")
    );
    // --set into the list: half the displacement, half the reaction (linear).
    let (code, err, half, _) = run(&[s.to_str().unwrap(), "--set", "bc.3.value=0.005"]);
    assert_eq!(code, 0, "{err}");
    let r2 = half["results"]["reaction_x_top"].as_f64().unwrap();
    assert!((r2 / rx - 0.5).abs() < 1e-12, "{r2} vs {rx}");
}

/// The plate with a hole on its gmsh reference mesh, written as a general problem with
/// [[symmetry]] on left/bottom and a [[load]] traction on right, equals the preset traction
/// variant (same stored energy to round-off).
#[test]
fn symmetry_and_traction_lists_reproduce_the_preset_hole() {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/references/meshes/hole_q9_n6.msh");
    let text = format!(
        r#"
kind = "fem"
seed = 1
problem = "general"
[run]
max_steps = 10
[mesh]
element = "Q9/Q4"
file = "{}"
[material]
model = "micropolar"
E = 2600.0
nu = 0.3
N = 0.5
l_b = 0.2032
[[symmetry]]
group = "left"
normal = "x"
[[symmetry]]
group = "bottom"
normal = "y"
[[load]]
group = "right"
kind = "traction"
components = [1.0, 0.0]
"#,
        mesh.display()
    );
    let (_dir, s) = scene_file("hole_lists", &text);
    let (code, err, sum, _) = run(&[s.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (code, err, pre, _) = run(&[
        scene("cosserat_hole.toml").to_str().unwrap(),
        "--set",
        &format!("mesh.file=\"{}\"", mesh.display()),
        "--set",
        "loading.mode=traction",
    ]);
    assert_eq!(code, 0, "{err}");
    let (e1, e2) = (
        sum["results"]["energy"].as_f64().unwrap(),
        pre["results"]["energy"].as_f64().unwrap(),
    );
    assert!((e1 - e2).abs() < 1e-12 * e2, "{e1} vs {e2}");
    // Global equilibrium: the symmetry reactions balance the traction T·L on "right".
    let rl = sum["results"]["reaction_x_left"].as_f64().unwrap();
    assert!((rl + 16.2).abs() < 1e-9 * 16.2, "left reaction {rl}");
}

/// Bad conditions: an unknown group (exit 2 naming the key and listing the mesh's groups), a
/// line load on a point group, conflicting values on one DOF, a follower load, a bad
/// component or normal, a missing support (the free rigid mode), and a preset scene whose
/// response loses its reaction.
#[test]
fn bad_conditions_are_exit_2_naming_the_key() {
    let (_dir, s) = scene_file("layer_lists_bad", LAYER_LISTS);
    let s = s.to_str().unwrap();
    let cases: [(&[&str], &[&str]); 6] = [
        (
            &["bc.0.group=bottm"],
            &[
                "bc[0].group",
                "`bottm` does not exist",
                "bottom (1D)",
                "domain (2D)",
                "top_left (0D)",
            ],
        ),
        (
            &["bc.3.component=phi"],
            &["conflicting conditions on phi", "bc", "`top`"],
        ),
        (&["bc.1.component=uz"], &["bc[1].component"]),
        (
            &["load=[{group=\"top_left\", kind=\"traction\", components=[1.0, 0.0]}]"],
            &["load[0].group", "line (1D) group"],
        ),
        (
            &["load=[{group=\"top\", kind=\"traction\", components=[1.0, 0.0], follower=true}]"],
            &["load[0].follower", "geometrically linear"],
        ),
        (
            &["symmetry=[{group=\"left\", normal=\"z\"}]"],
            &["symmetry[0].normal"],
        ),
    ];
    for (sets, want) in cases {
        let mut args = vec![s];
        for x in sets {
            args.push("--set");
            args.push(x);
        }
        let (code, err, _, _) = run(&args);
        assert_eq!(code, 2, "{sets:?}: {err}");
        for w in want {
            assert!(err.contains(w), "{sets:?}: `{w}` missing in {err}");
        }
    }
    // A missing support: only the top is held in x and the domain in y.
    let (code, err, _, _) = run(&[
        s,
        "--set",
        "bc=[{group=\"top\", component=\"ux\", value=0.01}, {group=\"top\", component=\"phi\", value=0.0}]",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("singular system") && err.contains("translation y"),
        "{err}"
    );
    // The preset layer without its conditions and without a top support.
    let (code, err, _, _) = run(&[
        scene("shear_layer.toml").to_str().unwrap(),
        "--set",
        "preset_conditions=false",
        "--set",
        "bc=[{group=\"bottom\", component=\"ux\", value=0.0}, {group=\"domain\", component=\"uy\", value=0.0}, {group=\"bottom\", component=\"phi\", value=0.0}]",
        "--set",
        "load=[{group=\"top\", kind=\"traction\", components=[0.01, 0.0]}]",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("preset_conditions") && err.contains("g_app"),
        "{err}"
    );
}

/// ν = 0.499 on an element that locks (Q9/Q4, no B̄): the run completes but warns on stderr and
/// in summary.json `notes`, naming the B̄ variant, and its SCF is visibly off (the locking the
/// warning is about); on that variant (Q9b/Q4) there is no warning and the SCF is within 1 %
/// of the closed form at the same ν.
#[test]
fn a_locking_element_near_incompressibility_is_warned_about() {
    let s = scene("cosserat_hole.toml");
    let s = s.to_str().unwrap();
    let (code, err, sum, _out) = run(&[s, "--set", "material.nu=0.499"]);
    assert_eq!(code, 0, "{err}");
    let note = sum["notes"][0].as_str().unwrap_or_default();
    assert!(err.contains("warning") && err.contains("Q9b/Q4"), "{err}");
    assert!(
        note.contains("B̄") && note.contains("Q9b/Q4"),
        "{}",
        sum["notes"]
    );
    let locked = sum["results"]["scf_rel_error"].as_f64().unwrap();
    let (code, err, sum, _out) = run(&[
        s,
        "--set",
        "material.nu=0.499",
        "--set",
        "mesh.element=\"Q9b/Q4\"",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        sum.get("notes").is_none() && !err.contains("warning"),
        "{err}"
    );
    let free = sum["results"]["scf_rel_error"].as_f64().unwrap();
    eprintln!("SCF error at ν = 0.499: Q9/Q4 {locked:.4}, Q9b/Q4 {free:.2e}");
    assert!(locked.abs() > 0.03 && free.abs() < 0.01, "{locked} {free}");
}

/// A built-in mesh beyond 2 M DOFs is refused before it is built (exit 2 giving the count
/// and the limit), for the layer grid (10¹⁰ cells used to abort on a 320 GB allocation), the
/// plate-hole grid, and a grid just over the cap (400 × 500 Q9/Q9 cells: 2.4 M DOFs).
#[test]
fn oversized_built_in_meshes_are_exit_2_with_the_count_and_the_limit() {
    for (s, sets) in [
        ("shear_layer.toml", ["mesh.nx=100000", "mesh.ny=100000"]),
        (
            "cosserat_hole.toml",
            ["mesh.n_radial=100000", "mesh.n_theta=100000"],
        ),
        // Q9/Q9: 12 DOFs per cell, 2 × 10⁵ cells = 2.4 M DOFs.
        ("shear_layer.toml", ["mesh.nx=400", "mesh.ny=500"]),
    ] {
        let (code, err, sum, _) = run(&[
            scene(s).to_str().unwrap(),
            "--set",
            sets[0],
            "--set",
            sets[1],
        ]);
        assert_eq!(code, 2, "{sets:?}: {err}");
        let key = format!(
            "{} × {}",
            sets[0].split('=').next().unwrap(),
            sets[1].split('=').next().unwrap()
        );
        assert!(
            err.contains(&key) && err.contains("DOFs; the limit is 2e6 DOFs"),
            "{sets:?}: {err}"
        );
        assert!(sum.is_null(), "no summary.json for refused input");
    }
}

/// A gmsh mesh must be the scene's geometry: the layer problem on the plate-hole mesh, the
/// plate-hole problem with a hole radius its mesh does not have, and a layer height its mesh
/// does not have are exit 2 naming the key, the mesh file and both values (they used to run:
/// exit 0 with g_app = 10716, or a wrong SCF).
#[test]
fn a_gmsh_mesh_of_another_geometry_is_exit_2_naming_the_key() {
    let meshes = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/references/meshes");
    let hole = meshes.join("hole_t6_n6.msh");
    let layer = meshes.join("layer_q9_ny40.msh");
    for (s, mesh, sets, key, values) in [
        (
            "shear_layer.toml",
            &hole,
            vec!["mesh.element=\"T6/T3\""],
            "geometry.height",
            ["is 1", "16.2"],
        ),
        (
            "cosserat_hole.toml",
            &hole,
            vec!["mesh.element=\"T6/T3\"", "geometry.hole_radius=5.0"],
            "geometry.hole_radius",
            ["is 5", "0.2159"],
        ),
        (
            "shear_layer.toml",
            &layer,
            vec!["geometry.height=5"],
            "geometry.height",
            ["is 5", "of 1"],
        ),
    ] {
        let file = format!("mesh.file=\"{}\"", mesh.display());
        let mut args = vec![scene(s).display().to_string(), "--set".into(), file];
        for x in &sets {
            args.push("--set".into());
            args.push(x.to_string());
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, err, _, _) = run(&args);
        assert_eq!(code, 2, "{sets:?}: {err}");
        let file_name = mesh.file_name().unwrap().to_str().unwrap();
        assert!(
            err.contains(&format!("key `{key}`")) && err.contains(file_name),
            "{sets:?}: {err}"
        );
        for v in values {
            assert!(err.contains(v), "{sets:?}: {v} missing in {err}");
        }
    }
    // The matching mesh runs (the layer mesh is h = 1, w = 0.1: the scene's defaults).
    let file = format!("mesh.file=\"{}\"", layer.display());
    let (code, err, sum, _) = run(&[scene("shear_layer.toml").to_str().unwrap(), "--set", &file]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(sum["stopped_by"], "completed");
}

/// Values that used to run into garbage are exit 2 naming the key: a NaN imperfection centre
/// (exit 0 with a meaningless band) and a zero remote tension (exit 3, "scf is NaN", after
/// the solve).
#[test]
fn nan_imperfection_and_zero_tension_are_exit_2() {
    for (s, set, key) in [
        (
            "biaxial_localization.toml",
            "loading.imperfection_center=[nan,0.0]",
            "loading.imperfection_center",
        ),
        ("cosserat_hole.toml", "loading.T=0", "loading.T"),
    ] {
        let (code, err, sum, _) = run(&[scene(s).to_str().unwrap(), "--set", set]);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(err.contains(&format!("key `{key}`")), "{set}: {err}");
        assert!(sum.is_null(), "{set}: no summary for refused input");
    }
}

/// Values outside the physical ranges are exit 2 naming the key they came from (they used to
/// name the wrong thing: "needs E and nu" for E = NaN, a singular system for E = 1e308, a
/// non-finite stress for l_b = 1e300, a degenerate element for a tiny height, "t breakpoints"
/// for a huge grading; l_b = 1e-300 on the plate with a hole hung in the Bessel function).
#[test]
fn non_physical_values_name_their_key() {
    for (s, set, key) in [
        ("shear_layer.toml", "material.E=nan", "material.E"),
        ("shear_layer.toml", "material.nu=nan", "material.nu"),
        ("shear_layer.toml", "material.E=1e308", "material.E"),
        ("shear_layer.toml", "material.l_b=1e300", "material.l_b"),
        (
            "shear_layer.toml",
            "geometry.height=1e-300",
            "geometry.height",
        ),
        (
            "shear_layer.toml",
            "geometry.height=1e300",
            "geometry.height",
        ),
        ("shear_layer.toml", "geometry.width=1e-5", "geometry.width"),
        (
            "shear_layer.toml",
            "mesh.plate_grading=1e300",
            "mesh.plate_grading",
        ),
        (
            "shear_layer.toml",
            "loading.top_displacement=2",
            "loading.top_displacement",
        ),
        ("cosserat_hole.toml", "material.l_b=1e-300", "material.l_b"),
        (
            "cosserat_hole.toml",
            "geometry.hole_radius=1e-7",
            "geometry.hole_radius",
        ),
        (
            "cosserat_hole.toml",
            "mesh.radial_grading=1e300",
            "mesh.radial_grading",
        ),
        ("cosserat_hole.toml", "loading.T=1e4", "loading.T"),
    ] {
        let (code, err, _, _) = run(&[scene(s).to_str().unwrap(), "--set", set]);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(err.contains(&format!("key `{key}`")), "{set}: {err}");
        for wrong in [
            "needs E and nu",
            "singular",
            "inverted",
            "breakpoints",
            "non-finite",
        ] {
            assert!(!err.contains(wrong), "{set}: {err}");
        }
    }
    // The ends of the ranges run, and the response is the scale-free one: G_app/μ of the
    // shipped layer (h/l_b = 1) does not depend on E.
    for set in ["material.E=1e-6", "material.E=2e8"] {
        let (code, err, sum, _) = run(&[scene("shear_layer.toml").to_str().unwrap(), "--set", set]);
        assert_eq!(code, 0, "{set}: {err}");
        let g = sum["results"]["g_app_over_mu"].as_f64().unwrap();
        assert!((g / 1.32436 - 1.0).abs() < 2e-3, "{set}: {g}");
    }
}

/// A run into a folder an earlier run wrote leaves no stale summary.json next to its own
/// scene.toml when it then fails: the earlier summary is removed as the run starts.
#[test]
fn a_failed_run_leaves_no_earlier_summary() {
    let s = scene("shear_layer.toml");
    let out = tmp("stale-summary");
    let go = |sets: &[&str]| {
        let mut c = fedem();
        c.arg("run").arg(&s).arg("--out").arg(&out);
        for x in sets {
            c.arg("--set").arg(x);
        }
        c.output().unwrap().status.code()
    };
    assert_eq!(go(&[]), Some(0));
    assert!(out.join("summary.json").exists());
    // Refused once the scene is written (the mesh file is checked after scene.toml).
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/references/meshes/hole_t6_n6.msh");
    let file = format!("mesh.file=\"{}\"", mesh.display());
    assert_eq!(go(&[&file, "mesh.element=\"T6/T3\""]), Some(2));
    assert!(out.join("scene.toml").exists());
    assert!(
        !out.join("summary.json").exists(),
        "stale summary.json left"
    );
}

/// model = "calibrated" takes its constants from the file: a given E (even NaN, which the
/// old "not given" sentinel let through silently) is refused naming `material.E`.
#[test]
fn a_calibrated_material_refuses_given_constants_by_key() {
    let (_dir, s) = scene_file(
        "calibrated_e",
        &LAYER_LISTS.replace(
            "model = \"micropolar\"\nE = 2600.0\nnu = 0.3\nN = 0.5\nl_b = 1.0",
            "model = \"calibrated\"\ncalibration = \"calibration.json\"",
        ),
    );
    for (set, key) in [
        ("material.E=nan", "material.E"),
        ("material.N=0.5", "material.N"),
    ] {
        let (code, err, _, _) = run(&[s.to_str().unwrap(), "--set", set]);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(
            err.contains(&format!("key `{key}`: model = \"calibrated\" takes")),
            "{set}: {err}"
        );
    }
}
