//! `fedem rve`: the JSON contract, the hard cases it reports, and bad input → exit 2 naming the
//! key and the rule.

use std::process::{Command, Output};

fn fedem(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fedem"))
        .args(args)
        .output()
        .unwrap()
}

fn scene(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// `fedem rve SCENE --set rve.order="gradient"` followed by `rest`.
fn gradient_probe<'a>(scene: &'a str, rest: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["rve", scene, "--set", "rve.order=\"gradient\""];
    a.extend_from_slice(rest);
    a
}

/// `fedem rve SCENE --H 0.001,0,0,0 --json --set KEY=VALUE`.
fn probe_with<'a>(scene: &'a str, set: &'a str) -> [&'a str; 7] {
    ["rve", scene, "--H", "0.001,0,0,0", "--json", "--set", set]
}

fn json(out: &Output) -> serde_json::Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn exit2(args: &[&str], must_name: &[&str]) {
    let out = fedem(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        out.stdout.is_empty(),
        "{args:?}: no partial result on stdout"
    );
    for s in must_name {
        assert!(
            err.contains(s),
            "{args:?}: the message must name `{s}`: {err}"
        );
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn json_probe_has_the_contract_fields() {
    let beam = scene("rve_beam.toml");
    let v = json(&fedem(&[
        "rve",
        &beam,
        "--H",
        "0.001,0,0,-0.0005",
        "--kappa",
        "0.001,0",
        "--json",
    ]));
    for key in [
        "T",
        "M",
        "tangent",
        "energy_density",
        "fluctuation_norm",
        "fallback",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let t = v["tangent"].as_array().unwrap();
    assert_eq!(t.len(), 7);
    assert!(t.iter().all(|r| r.as_array().unwrap().len() == 7));
    // σ = C g for the intact (linear) RVE: T11 from the tangent's first row.
    let g = [0.001, 0.0, 0.0, -0.0005, 0.0, 0.001, 0.0];
    let row: Vec<f64> = t[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let t11: f64 = row.iter().zip(&g).map(|(a, b)| a * b).sum();
    let t11_out = v["T"][0][0].as_f64().unwrap();
    assert!(
        (t11 - t11_out).abs() <= 1e-12 * t11_out.abs(),
        "{t11} vs {t11_out}"
    );
    assert_eq!(v["linear"], true);
    // The intact RVE in its linear regime: the tangent is the reference of the localization
    // indicator itself.
    let r = v["localization"]["acoustic_ratio"].as_f64().unwrap();
    assert!((r - 1.0).abs() < 1e-12, "acoustic ratio {r}");
    // Crushed by a vertical compression (the default rule breaks compressed beams too): the
    // acoustic stiffness is nearly gone and the critical band line is across the load
    // (measured 0.027 and 83.6°, 26 bonds broken).
    let v = json(&fedem(&["rve", &beam, "--H", "0,0,0,-0.004", "--json"]));
    assert!(v["broken_bonds"].as_u64().unwrap() > 0);
    let l = &v["localization"];
    let (r, a) = (
        l["acoustic_ratio"].as_f64().unwrap(),
        l["band_angle_to_y_deg"].as_f64().unwrap(),
    );
    assert!(r > 0.0 && r < 0.1, "acoustic ratio {r}");
    assert!(a > 70.0, "critical band line at {a}° to the load");
    // The gradient order reports Q and a 10 × 10 tangent.
    let v = json(&fedem(&[
        "rve",
        &beam,
        "--set",
        "rve.order=\"gradient\"",
        "--H",
        "0.001,0,0,0",
        "--G",
        "0,0.001,0,0,0,0",
        "--json",
    ]));
    assert_eq!(v["tangent"].as_array().unwrap().len(), 10);
    assert!(v.get("Q").is_some());
}

#[test]
fn granular_tension_and_stalled_newton_are_reported() {
    let gran = scene("rve_granular.toml");
    // Tension: nothing touches, the stiffness vanishes: exact zeros, flagged, no NaN.
    let v = json(&fedem(&["rve", &gran, "--H", "0.001,0,0,0.001", "--json"]));
    assert_eq!(v["regularized"], true);
    assert_eq!(v["contacts"], 0);
    assert_eq!(v["T"][0][0].as_f64(), Some(0.0));
    // The intact granular RVE at rest has no stiffness to measure a loss against.
    assert!(v["localization"].is_null(), "{}", v["localization"]);
    // Compression with Newton's budget cut: dynamic relaxation takes over and says so.
    let v = json(&fedem(&[
        "rve",
        &gran,
        "--H",
        "-0.001,0.0002,0,-0.0005",
        "--set",
        "rve.newton.max_iterations=3",
        "--json",
    ]));
    assert_eq!(v["fallback"], true);
    assert!(v["T"][0][0].as_f64().unwrap() < 0.0);
    // …and without the fallback it is a numerical failure (exit 3) saying where.
    let out = fedem(&[
        "rve",
        &gran,
        "--H",
        "-0.001,0.0002,0,-0.0005",
        "--set",
        "rve.newton.max_iterations=3",
        "--set",
        "rve.fallback=false",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("not reached") && err.contains("rve_granular.toml"),
        "{err}"
    );
}

/// A frictionless granular RVE stretched sideways at zero confinement (the kinematics an FE²
/// Newton iterate handed to one Gauss point of the unconfined granular specimen: H11 = 5e-3
/// against H22 = −1e-3): Newton fails and dynamic relaxation has to rearrange the particles into
/// a new contact network, with plateaus of its residual thousands of steps long. With the default
/// stall window (16 384 steps without a halving) it gets there: exit 0, `fallback`, more than
/// 4 096 relaxation steps, a compressive T22. With a window of 4 096 the relaxation is reported
/// as stalled (exit 3, naming the RVE and the window) instead of running on towards
/// `max_steps` = 2·10⁶ — which an assembly with a true mechanism would, for minutes per RVE.
#[test]
fn a_long_rearrangement_converges_and_a_stall_is_reported() {
    let gran = scene("rve_granular.toml");
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "rve",
            gran.as_str(),
            "--H",
            "0.005115375654532566,0.0004444233910043252,-3.554800519295207e-6,-0.0010100009202467963",
            "--phi",
            "-0.00012041919577699642",
            "--kappa",
            "0.00025102734735950864,-4.2117323596656487e-5",
            "--set",
            "rve.spacing=0.1",
            "--set",
            "seed=2004",
            "--json",
        ];
        a.extend_from_slice(extra);
        a
    };
    let v = json(&fedem(&args(&[])));
    assert_eq!(v["fallback"], true);
    let it = v["iterations"].as_u64().unwrap();
    assert!(it > 4096 && it < 16_384 * 4, "relaxation steps {it}");
    assert!(v["T"][1][1].as_f64().unwrap() < 0.0, "{}", v["T"]);
    let out = fedem(&args(&["--set", "rve.relax.stall_steps=4096"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("stalled: the residual did not halve in 4096 steps")
            && err.contains("seed 2004"),
        "{err}"
    );
    exit2(
        &args(&["--set", "rve.relax.stall_steps=10"]),
        &["rve.relax.stall_steps", "≥ 256"],
    );
}

#[test]
fn rve_too_small_for_the_order_is_exit_2() {
    let beam = scene("rve_beam.toml");
    for size in ["3", "4"] {
        exit2(
            &[
                "rve",
                &beam,
                "--H",
                "0.001,0,0,0",
                "--set",
                "rve.order=\"gradient\"",
                "--set",
                &format!("rve.size={size}"),
            ],
            &[
                "rve_beam.toml",
                "rve.size",
                "too small for the gradient order",
            ],
        );
    }
    exit2(
        &["rve", &beam, "--H", "0.001,0,0,0", "--set", "rve.size=2"],
        &["rve.size"],
    );
}

#[test]
fn non_finite_kinematics_is_exit_2() {
    let beam = scene("rve_beam.toml");
    exit2(&["rve", &beam, "--H", "0.001,NaN,0,0"], &["--H", "finite"]);
    exit2(
        &["rve", &beam, "--H", "0.001,0,0,0", "--phi", "NaN"],
        &["--phi", "finite"],
    );
    exit2(
        &["rve", &beam, "--H", "0.001,0,0,0", "--kappa", "0,inf"],
        &["--kappa", "finite"],
    );
    exit2(
        &gradient_probe(&beam, &["--H", "0,0,0,0", "--G", "0,0,0,0,0,NaN"]),
        &["--G", "finite"],
    );
}

#[test]
fn mismatched_formulation_and_rve_type_is_exit_2() {
    let beam = scene("rve_beam.toml");
    // A second gradient handed to a micropolar RVE, a microrotation to a gradient RVE.
    exit2(
        &["rve", &beam, "--H", "0.001,0,0,0", "--G", "0,0.001,0,0,0,0"],
        &["--G", "micropolar"],
    );
    exit2(
        &gradient_probe(&beam, &["--H", "0.001,0,0,0", "--phi", "0.001"]),
        &["--phi", "gradient"],
    );
    exit2(
        &gradient_probe(&beam, &["--H", "0.001,0,0,0", "--kappa", "0.001,0"]),
        &["--kappa", "gradient"],
    );
    // Minimal and periodic boundary conditions exist for the micropolar order only.
    for boundary in ["minimal", "periodic"] {
        exit2(
            &[
                "rve",
                &beam,
                "--set",
                "rve.order=\"gradient\"",
                "--set",
                &format!("rve.boundary=\"{boundary}\""),
                "--H",
                "0.001,0,0,0",
            ],
            &["rve.boundary", boundary, "micropolar"],
        );
    }
    // A micropolar macro formulation with gradient RVEs (`fedem run`, kind = "fe2").
    exit2(
        &[
            "run",
            &scene("default.toml"),
            "--set",
            "rve.order=\"gradient\"",
            "--out",
            &std::env::temp_dir()
                .join(format!("fedem-rve-cli-{}", std::process::id()))
                .to_string_lossy(),
        ],
        &["rve.order", "micropolar"],
    );
}

#[test]
fn rve_beam_is_the_default_scenes_rve() {
    // The default scene's `[rve]` section and seed as an `rve` scene (without `realization`,
    // an FE² key) must probe to bitwise the same response as scenes/rve_beam.toml, which the
    // README and its header call the default scene's RVE; the strain breaks bonds, so the
    // breaking thresholds and the contact law enter too.
    let default: toml::Table = std::fs::read_to_string(scene("default.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let mut rve = default["rve"].as_table().unwrap().clone();
    rve.remove("realization");
    let mut probe = toml::Table::new();
    probe.insert("kind".into(), "rve".into());
    probe.insert("seed".into(), default["seed"].clone());
    let mut run = toml::Table::new();
    run.insert("max_steps".into(), 1.into());
    probe.insert("run".into(), toml::Value::Table(run));
    probe.insert("rve".into(), toml::Value::Table(rve));
    let dir = std::env::temp_dir().join(format!("fedem-rve-default-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("default_rve.toml");
    std::fs::write(&file, toml::to_string(&probe).unwrap()).unwrap();
    let args = |s: &str| {
        json(&fedem(&[
            "rve",
            s,
            "--H",
            "0.001,0.0005,0,-0.004",
            "--kappa",
            "0.01,0",
            "--json",
        ]))
    };
    let a = args(&scene("rve_beam.toml"));
    let b = args(file.to_str().unwrap());
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        a["broken_bonds"].as_u64().unwrap_or(0) > 0,
        "the probe strain must break bonds: {a}"
    );
    for key in [
        "particles",
        "T",
        "M",
        "tangent",
        "energy_density",
        "broken_bonds",
        "events",
    ] {
        assert_eq!(a[key], b[key], "{key} differs from the default scene's RVE");
    }
}

/// The shipped interface-bonded RVE (`scenes/rve_interface.toml`): a probe past the peak
/// opening (H11 = 2e-4, H22 = 1e-4; σ_n^max/k_n = 1e-4 cm on cells of 1 cm) returns finite T,
/// M and a 7 × 7 tangent, T = Σ's H rows (the interfaces' reactions by (8.22)), a softened
/// response (T11 below the elastic C₁₁·H11 + C₁₄·H22 of a tiny probe) and a positive C₁₁;
/// a bad interface parameter is exit 2 naming its key.
#[test]
fn interface_rve_probe_is_finite_and_softened() {
    let sc = scene("rve_interface.toml");
    let v = json(&fedem(&["rve", &sc, "--H", "0.0002,0,0,0.0001", "--json"]));
    let num = |x: &serde_json::Value| x.as_f64().expect("a finite number");
    let t: Vec<f64> = v["T"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(num).collect::<Vec<_>>())
        .collect();
    let m: Vec<f64> = v["M"].as_array().unwrap().iter().map(num).collect();
    let c: Vec<Vec<f64>> = v["tangent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(num).collect())
        .collect();
    assert_eq!((t.len(), m.len(), c.len()), (4, 2, 7));
    assert!(c.iter().all(|r| r.len() == 7));
    assert!(
        t.iter()
            .chain(&m)
            .chain(c.iter().flatten())
            .all(|x| x.is_finite())
    );
    assert!(
        v["bonds"].as_u64().unwrap() > 50,
        "interfaces are the bonds"
    );
    assert_eq!(v["linear"], false);
    let sigma: Vec<f64> = v["sigma"].as_array().unwrap().iter().map(num).collect();
    for (a, b) in t.iter().zip(&sigma[..4]) {
        assert!(
            (a - b).abs() <= 1e-12 * t[0].abs(),
            "T vs Σ: {t:?} {sigma:?}"
        );
    }
    // Elastic reference: a probe 100 times smaller, scaled up.
    let e = json(&fedem(&[
        "rve",
        &sc,
        "--H",
        "0.000002,0,0,0.000001",
        "--json",
    ]));
    let t11_el = 100.0 * num(&e["T"][0][0]);
    let t11 = t[0];
    eprintln!(
        "interface RVE: T11 = {t11:.4e} (elastic extrapolation {t11_el:.4e}), C11 = {:.4e}",
        c[0][0]
    );
    assert!(
        t11 > 0.0 && t11 < 0.95 * t11_el,
        "softened: {t11} vs {t11_el}"
    );
    assert!(c[0][0] > 0.0);
    exit2(
        &[
            "rve",
            &sc,
            "--set",
            "rve.interface.g_fn=1e-9",
            "--H",
            "0.0002,0,0,0",
        ],
        &["rve.interface.g_fn"],
    );
    exit2(
        &[
            "rve",
            &sc,
            "--set",
            "rve.cohesion=\"beam\"",
            "--H",
            "0.0002,0,0,0",
        ],
        &["rve.interface", "rve.beam"],
    );
}

/// A lattice spacing outside the physical range (10 nm to 100 m) is exit 2 naming
/// `rve.spacing` — for the probe and for an FE² run — not a panic in the generator (d = 1e300
/// overflows d²) nor a message blaming `rve.irregularity` (d = 1e-300).
#[test]
fn spacing_outside_the_physical_range_is_exit_2() {
    let beam = scene("rve_beam.toml");
    for d in ["1e300", "1e-300", "1e5"] {
        exit2(
            &probe_with(&beam, &format!("rve.spacing={d}")),
            &["rve.spacing", "must lie in"],
        );
    }
    let out = std::env::temp_dir().join(format!("fedem-rve-cli-spacing-{}", std::process::id()));
    exit2(
        &[
            "run",
            "--set",
            "rve.spacing=1e300",
            "--set",
            "mesh.nx=2",
            "--set",
            "mesh.ny=4",
            "--set",
            "run.max_steps=3",
            "--out",
            &out.to_string_lossy(),
        ],
        &["rve.spacing"],
    );
    std::fs::remove_dir_all(&out).ok();
}

/// Kinematics beyond a strain of order one (|H_ij|, |φ̄|, |κ_j| R, |G_ijk| R with R the RVE's
/// radius) are exit 2 naming the argument: --H 1e150 gave T ≈ 1e134 with exit 0, --H 1e300
/// a JSON with "p": null on every event; a breaking strain of 1e-300 (events "p": null) is
/// exit 2 naming rve.beam.eps_max. A probe at the bound runs and every event number is a
/// finite number.
#[test]
fn kinematics_beyond_a_strain_of_order_one_are_exit_2() {
    let beam = scene("rve_beam.toml");
    for (args, key) in [
        (vec!["--H", "1e150,0,0,0"], "--H"),
        (vec!["--H", "1e300,0,0,0"], "--H"),
        (vec!["--H", "0,0,0,0", "--phi", "2"], "--phi"),
        // RVE_7 of spacing 0.1: R = 0.4 cm, |κ| R = 1.2.
        (vec!["--H", "0,0,0,0", "--kappa", "0,3"], "--kappa"),
    ] {
        let mut a = vec!["rve", &beam, "--json"];
        a.extend(args);
        exit2(&a, &[key, "a strain of order one"]);
    }
    exit2(
        &gradient_probe(&beam, &["--H", "0,0,0,0", "--G", "0,3,0,0,0,0"]),
        &["--G", "a strain of order one"],
    );
    exit2(
        &probe_with(&beam, "rve.beam.eps_max=1e-300"),
        &["rve.beam.eps_max"],
    );
    let j = json(&fedem(&["rve", &beam, "--H", "0.2,0,0,0", "--json"]));
    let events = j["events"].as_array().unwrap();
    assert!(!events.is_empty(), "a 20 % stretch breaks bonds");
    for e in events {
        for k in ["p", "eps", "theta"] {
            assert!(e[k].is_f64(), "event {k} is {}", e[k]);
        }
    }
}

/// `scenes/rve_periodic.toml`: the default scene's RVE material as a periodic cell — 7 × 7
/// members (side 0.7 cm), the 3k² = 147 bonds of the periodic Voronoi tessellation, T and M the
/// rows of Σ, a symmetric intact tangent (the beams are hyperelastic), and bitwise the probe of
/// `rve_beam.toml` with `rve.boundary = "periodic"` (the scenes differ only there and in the
/// volume adjustment, which a periodic cell does not use).
#[test]
fn rve_periodic_scene_is_the_default_rve_material_as_a_periodic_cell() {
    let per = scene("rve_periodic.toml");
    let v = json(&fedem(&[
        "rve",
        &per,
        "--H",
        "0.001,0.0003,0,-0.0004",
        "--json",
    ]));
    assert_eq!(v["particles"], 49);
    assert_eq!(v["bonds"], 147);
    assert!(v["images"].as_u64().unwrap() > 0);
    assert!((v["volume"].as_f64().unwrap() - 0.49).abs() < 1e-12);
    let sigma: Vec<f64> = serde_json::from_value(v["sigma"].clone()).unwrap();
    let t: Vec<Vec<f64>> = serde_json::from_value(v["T"].clone()).unwrap();
    let m: Vec<f64> = serde_json::from_value(v["M"].clone()).unwrap();
    assert_eq!(
        [t[0][0], t[0][1], t[1][0], t[1][1]],
        [sigma[0], sigma[1], sigma[2], sigma[3]]
    );
    assert_eq!([m[0], m[1]], [sigma[5], sigma[6]]);
    let c: Vec<Vec<f64>> = serde_json::from_value(v["tangent"].clone()).unwrap();
    let big = c.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    for (i, row) in c.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            assert!(
                (x - c[j][i]).abs() <= 1e-10 * big,
                "C[{i}][{j}] = {x} against {}",
                c[j][i]
            );
        }
    }
    let beam = scene("rve_beam.toml");
    let w = json(&fedem(&[
        "rve",
        &beam,
        "--H",
        "0.001,0.0003,0,-0.0004",
        "--json",
        "--set",
        "rve.boundary=\"periodic\"",
    ]));
    assert_eq!(v["T"], w["T"]);
    assert_eq!(v["tangent"], w["tangent"]);
}
