//! The periodic RVE (issue 7: "a periodic RVE is a welcome second option; if added, compare
//! the two"; `coupling::rve::periodic`).
//!
//! * The cell is the Voronoi tessellation of the periodic point set: the members fill the
//!   cell (Σ A = L²), the images are exact translates of their members, and the bond graph is
//!   that of the torus — 3k² bonds for the random lattice (Euler: V − E + F = 0 with three
//!   edges at every vertex, so E = 3F), 2k² for the square lattice (a = 0, four at a vertex).
//! * The square lattice (a = 0) is the infinite lattice at every cell size: its tangent is the
//!   same for k = 3, 4 and 6, and a uniform H gives no fluctuation. The axial terms are the
//!   closed form of the beam lattice (below).
//! * Bound: on the same cell, affine boundary particles (the members bonded across the cell
//!   boundary and every image, all on the affine field) admit fewer fluctuations than
//!   periodicity does, so with φ̄ free (minimized: the periodic cell fixes the mean rotation,
//!   the affine one the boundary rotation) the affine tangent exceeds the periodic one:
//!   `C_aff − C_per ⪰ 0` on (H, κ).
//! * The images follow their members after bond failures and contact (checked through
//!   `Configuration::is_periodic` in `rve_response.rs`, where the tangent is checked against
//!   central differences and rigid rotations give T = M = 0).

mod rve_common;

use coupling::rve::tangent::micropolar_g;
use coupling::rve::{Boundary, Configuration, Realization, RveSpec};
use micro_dem::statics::{Prescribed, Workspace, condense};
use rve_common::*;

fn periodic(k: u32, a: f64) -> RveSpec {
    RveSpec {
        irregularity: a,
        boundary: Boundary::Periodic,
        ..beam_spec(k)
    }
}

/// The member a model particle stands for (itself for a member).
fn owner(real: &Realization, p: usize) -> usize {
    let nm = real.n_members();
    if p < nm {
        p
    } else {
        real.images[p - nm].master
    }
}

#[test]
fn the_cell_is_the_periodic_voronoi_tessellation() {
    for (k, a, per_cell) in [
        (3, 1.0, 3),
        (5, 1.0, 3),
        (7, 1.0, 3),
        (9, 1.0, 3),
        (4, 0.0, 2),
        (6, 0.0, 2),
    ] {
        for seed in 1..=3u64 {
            let spec = periodic(k, a);
            let real = Realization::build(&spec, seed).unwrap();
            let nm = real.n_members();
            let side = f64::from(k) * spec.spacing;
            assert_eq!(nm, (k * k) as usize);
            let area: f64 = real.model.areas()[..nm].iter().sum();
            assert!(
                ((area - side * side) / (side * side)).abs() < 1e-12,
                "k = {k}, seed {seed}: members cover {area} of {}",
                side * side
            );
            assert!((real.volume - side * side).abs() < 1e-15 * side * side);
            // Images: exact translates of their members.
            for (i, im) in real.images.iter().enumerate() {
                let p = nm + i;
                let dx = real.model.centres()[p] - real.model.centres()[im.master] - im.shift;
                assert!(
                    dx.norm() < 1e-12 * side,
                    "image {i} off its member by {dx:?}"
                );
                let (u, v) = (
                    real.model.local_vertices(p),
                    real.model.local_vertices(im.master),
                );
                assert_eq!(u.len(), v.len());
                let worst = u
                    .iter()
                    .map(|x| {
                        v.iter()
                            .map(|y| (x - y).norm())
                            .fold(f64::INFINITY, f64::min)
                    })
                    .fold(0.0, f64::max);
                assert!(
                    worst < 1e-12 * side,
                    "image {i}: vertex off by {worst:e}; {u:?} {v:?}"
                );
            }
            // The bond graph of the torus: E = 3F (2F for the square lattice), every bond once.
            let bonds = real.model.bonds();
            assert_eq!(
                bonds.len(),
                per_cell * nm,
                "k = {k}, a = {a}, seed {seed}: bonds"
            );
            let mut degree = vec![0usize; nm];
            let mut seen = std::collections::HashSet::new();
            for b in bonds {
                assert!(b.i < nm || b.j < nm, "a bond between two images");
                degree[owner(&real, b.i)] += 1;
                degree[owner(&real, b.j)] += 1;
                // The same physical pair (members and shift) must not appear twice.
                let s = |p: usize| {
                    if p < nm {
                        [0, 0]
                    } else {
                        let sh = real.images[p - nm].shift / side;
                        [sh.x.round() as i64, sh.y.round() as i64]
                    }
                };
                let (oi, oj, si, sj) = (owner(&real, b.i), owner(&real, b.j), s(b.i), s(b.j));
                let rel = [sj[0] - si[0], sj[1] - si[1]];
                let key = if (oi, rel) < (oj, [-rel[0], -rel[1]]) {
                    (oi, oj, rel)
                } else {
                    (oj, oi, [-rel[0], -rel[1]])
                };
                assert!(seen.insert(key), "pair {key:?} bonded twice");
            }
            let min = *degree.iter().min().unwrap();
            if a == 0.0 {
                assert!(degree.iter().all(|&d| d == 4), "square lattice: {degree:?}");
            } else {
                assert!(min >= 3, "a member with {min} bonds");
            }
            for c in real.model.contact_candidates() {
                assert!(
                    c.i < nm || c.j < nm,
                    "a contact candidate between two images"
                );
            }
            // Every image interacts with a member (no idle copies).
            for (i, _) in real.images.iter().enumerate() {
                let p = nm + i;
                let bonded = bonds.iter().any(|b| b.i == p || b.j == p);
                let near = real
                    .model
                    .contact_candidates()
                    .iter()
                    .any(|c| c.i == p || c.j == p);
                assert!(bonded || near, "image {i} interacts with nothing");
            }
        }
    }
}

/// The intact tangent ∂Σ/∂g (7 × 7, row-major).
fn tangent(real: &Realization, spec: &RveSpec) -> Vec<f64> {
    let v = Configuration::virgin(real);
    let (r, _) = eval(real, spec, None, &[0.0; 10], &v);
    assert!(!r.regularized);
    r.tangent
}

/// The square lattice of spacing d (a = 0): one horizontal and one vertical beam of length d
/// and height d per cell of area d². A strain H11 stretches the horizontal beams by H11 d:
/// the force E_b·d·1 · H11 (axial stiffness E_b h / l with h = l = d, unit thickness) across
/// each of the k horizontal beams that cross the cell's side, times the lever L, over L²:
/// T11 = E_b H11, and no lateral stress (the vertical beams are not stretched).
///
/// Every cell size is a multiple of the unit cell, so the response to (H, φ̄) is that of the
/// infinite lattice at every k (exactly affine, no fluctuation) and so is the coupling of H
/// and κ. The curvature modulus is not: a periodic cell imposes κ as a jump κ·s of the
/// rotation across its boundary (`periodic` module doc, "Limits"), carried by the k beams
/// that cross each side, and D grows with the cell — measured at d = 1 cm 232, 285, 340 and
/// 395 kN·cm for k = 3…6, 505 and 615 for k = 8 and 10 (55 per k; the affine circle cut of the
/// same lattice: 135, 599, 774, 1249, 1571 for RVE_3, 5, 7, 9, 13). Asserted: D grows with k at
/// a rate that settles (the step from k = 8 to 10 within 2 % of the one from 6 to 8).
#[test]
fn a_square_lattice_cell_gives_the_lattice_moduli_at_every_size() {
    let e_b = match beam_spec(3).cohesion {
        coupling::rve::Cohesion::Beam { material, .. } => material.young,
        _ => unreachable!(),
    };
    let c_of = |k: u32| {
        let spec = periodic(k, 0.0);
        let real = Realization::build(&spec, 1).unwrap();
        // A uniform strain and rotation leave the square lattice affine.
        let g = micropolar_g([[1e-3, 4e-4], [-2e-4, -7e-4]], 3e-4, [0.0, 0.0]);
        let (r, cfg) = eval(&real, &spec, None, &g, &Configuration::virgin(&real));
        assert!(
            r.fluctuation_norm < 1e-14 * spec.spacing,
            "k = {k}: w̃ = {:e}",
            r.fluctuation_norm
        );
        assert!(cfg.is_periodic(&real, 1e-15));
        tangent(&real, &spec)
    };
    let reference = c_of(3);
    let scale = reference.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(
        (reference[0] - e_b).abs() < 1e-10 * e_b,
        "C1111 = {}",
        reference[0]
    );
    assert!((reference[3 * 7 + 3] - e_b).abs() < 1e-10 * e_b);
    assert!(reference[3].abs() < 1e-10 * e_b && reference[3 * 7].abs() < 1e-10 * e_b);
    let mut d = vec![(3, reference[5 * 7 + 5])];
    for k in [4, 6, 8, 10] {
        let c = c_of(k);
        // Everything but the κκ block: (H, φ̄) and its coupling to κ.
        let off = (0..49)
            .filter(|&e| !(e / 7 >= 5 && e % 7 >= 5))
            .map(|e| (c[e] - reference[e]).abs())
            .fold(0.0f64, f64::max);
        println!(
            "square lattice, k = {k}: max |C − C(k = 3)| outside the κκ block {off:.2e} of {scale:.3e}; D11 = {:.4}, D22 = {:.4}",
            c[5 * 7 + 5],
            c[6 * 7 + 6]
        );
        assert!(off < 1e-10 * scale, "k = {k}: {off:e}");
        assert!(
            (c[5 * 7 + 5] - c[6 * 7 + 6]).abs() < 1e-10 * c[5 * 7 + 5],
            "D11 = D22 by symmetry"
        );
        d.push((k, c[5 * 7 + 5]));
    }
    for w in d.windows(2) {
        assert!(w[1].1 > w[0].1, "D grows with the cell: {d:?}");
    }
    let slope = |a: (u32, f64), b: (u32, f64)| (b.1 - a.1) / f64::from(b.0 - a.0);
    let (s1, s2) = (slope(d[2], d[3]), slope(d[3], d[4]));
    assert!(
        (s2 - s1).abs() < 0.02 * s1,
        "D's growth per k: {s1} then {s2}"
    );
}

/// The 6 × 6 tangent on (H, κ) with φ̄ condensed out (minimized), of a 7 × 7 `c`.
fn without_phi(c: &[f64]) -> nalgebra::DMatrix<f64> {
    let idx = [0, 1, 2, 3, 5, 6];
    let cpp = c[4 * 7 + 4];
    nalgebra::DMatrix::from_fn(6, 6, |a, b| {
        let (i, j) = (idx[a], idx[b]);
        c[i * 7 + j] - c[i * 7 + 4] * c[4 * 7 + j] / cpp
    })
}

/// Affine boundary particles on the same periodic cell: the members bonded or near an image,
/// and every image, prescribed to the affine field; the tangent `(1/V) A_pᵀ K_cond A_p`.
fn affine_on_the_cell(real: &Realization) -> Vec<f64> {
    let nm = real.n_members();
    let n = real.model.len();
    let mut fixed = vec![false; n];
    for (i, im) in real.images.iter().enumerate() {
        fixed[nm + i] = true;
        fixed[im.master] = true;
    }
    for b in real.model.bonds() {
        if b.i.max(b.j) >= nm {
            fixed[b.i.min(b.j)] = true;
        }
    }
    for c in real.model.contact_candidates() {
        if c.i.max(c.j) >= nm {
            fixed[c.i.min(c.j)] = true;
        }
    }
    let particles: Vec<usize> = (0..n).filter(|&p| fixed[p]).collect();
    let pres = Prescribed::particles(n, &particles);
    let m = 7;
    let map = |dofs: &[usize]| {
        faer::Mat::<f64>::from_fn(dofs.len(), m, |r, c| {
            coupling::rve::affine_row(real.order, real.x[dofs[r] / 3], dofs[r] % 3)[c]
        })
    };
    let a_p = map(pres.fixed());
    let mut ws = Workspace::new(&real.model, &pres, 0);
    let q = vec![0.0; real.model.n_dofs()];
    let broken = vec![false; real.model.n_bonds()];
    let cond = condense(
        &real.model,
        &q,
        &broken,
        &[],
        &pres,
        a_p.as_ref(),
        None,
        pres.fixed(),
        a_p.as_ref(),
        &mut ws,
    );
    (0..m * m)
        .map(|k| (cond.cohesive[k] + cond.contact[k]) / real.volume)
        .collect()
}

#[test]
fn affine_boundaries_on_the_same_cell_are_stiffer_than_periodic_ones() {
    for (k, seed) in [(5, 1), (5, 2), (7, 3), (9, 4)] {
        let spec = periodic(k, 1.0);
        let real = Realization::build(&spec, seed).unwrap();
        let c_per = tangent(&real, &spec);
        let c_aff = affine_on_the_cell(&real);
        let (p, a) = (without_phi(&c_per), without_phi(&c_aff));
        // Scaled so that the κ rows weigh like the H ones (κ·R is a boundary rotation).
        let r = real.radius;
        let s = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[
            1.0,
            1.0,
            1.0,
            1.0,
            1.0 / r,
            1.0 / r,
        ]));
        let diff = &s * (&a - &p) * &s;
        let sym = 0.5 * (&diff + diff.transpose());
        let eig = sym.symmetric_eigen().eigenvalues;
        let lo = eig.min();
        let hi = (&s * &p * &s).symmetric_eigen().eigenvalues.max();
        println!(
            "RVE_{k} seed {seed}: eigenvalues of C_aff − C_per from {lo:.3e} to {:.3e} (C_per up to {hi:.3e}); C11 {:.1} vs {:.1}, C22 {:.1} vs {:.1}",
            eig.max(),
            a[(0, 0)],
            p[(0, 0)],
            a[(3, 3)],
            p[(3, 3)]
        );
        assert!(
            lo > -1e-10 * hi,
            "RVE_{k} seed {seed}: C_aff − C_per has eigenvalue {lo:e}"
        );
        assert!(eig.max() > 1e-3 * hi, "the bound is not trivial");
    }
}

/// (λ + 2μ, μ_c) of the intact tangent (isotropic projections; `examples/rve_boundaries.rs`).
fn stiffness_and_coupling(spec: &RveSpec, seed: u64) -> (f64, f64) {
    let real = Realization::build(spec, seed).unwrap();
    let c = tangent(&real, spec);
    let (_, c6) = coupling::rve::tangent::reduce_micropolar(&[0.0; 7], &c);
    let at = |i: usize, j: usize| c6[i * 6 + j];
    let plus = 0.5 * (at(2, 2) + at(3, 3));
    let minus = 0.5 * (at(2, 3) + at(3, 2));
    (0.5 * (at(0, 0) + at(1, 1)), 0.5 * (plus - minus))
}

/// The comparison of the two boundary conditions (`examples/rve_boundaries.rs` over RVE_3 …
/// RVE_19 and 8 seeds, README): the periodic cell's mean moduli do not depend on its size
/// (λ + 2μ = 773 kN/cm² from RVE_5 to RVE_19, μ_c = 97–99), while the affine RVE converges from
/// above (λ + 2μ = 1019 at RVE_5, 845 at RVE_13, 823 at RVE_19) and its μ_c is a boundary layer
/// that falls like 1/k (91, 28.5, 17.8): its interior rotates with the continuum, and only
/// the prescribed boundary rotations resist φ̄ − ω, whereas the periodic cell prescribes the
/// mean rotation of all its particles — the micropolar φ̄ itself. Asserted on seeds 1–6,
/// RVE_5 against RVE_13 (measured: periodic λ + 2μ 772.1 and 772.5, μ_c 95.9 and 98.1; affine
/// λ + 2μ 1024.0 and 846.8, μ_c 91.6 and 28.0): periodic λ + 2μ within 3 % and μ_c within 5 %
/// across the sizes (the sample noise of six seeds: μ_c's standard deviation 2.7 at RVE_5);
/// affine λ + 2μ
/// at least 10 % higher at RVE_5 than at RVE_13 and above the periodic value at both sizes;
/// affine μ_c at least twice as high at RVE_5 as at RVE_13.
#[test]
fn periodic_moduli_do_not_depend_on_the_size_and_affine_ones_converge_from_above() {
    let mean = |boundary: Boundary, size: u32| {
        let spec = RveSpec {
            size,
            boundary,
            ..RveSpec::seed_beam()
        };
        let v: Vec<(f64, f64)> = (1..=6).map(|s| stiffness_and_coupling(&spec, s)).collect();
        let n = v.len() as f64;
        (
            v.iter().map(|x| x.0).sum::<f64>() / n,
            v.iter().map(|x| x.1).sum::<f64>() / n,
        )
    };
    let (p5, p13) = (mean(Boundary::Periodic, 5), mean(Boundary::Periodic, 13));
    let (a5, a13) = (mean(Boundary::Affine, 5), mean(Boundary::Affine, 13));
    println!(
        "λ + 2μ: periodic {:.1} / {:.1}, affine {:.1} / {:.1} (RVE_5 / RVE_13); μ_c: periodic {:.1} / {:.1}, affine {:.1} / {:.1}",
        p5.0, p13.0, a5.0, a13.0, p5.1, p13.1, a5.1, a13.1
    );
    assert!((p5.0 - p13.0).abs() < 0.03 * p13.0);
    assert!((p5.1 - p13.1).abs() < 0.05 * p13.1);
    assert!(a5.0 > 1.1 * a13.0);
    assert!(a5.0 > p5.0 && a13.0 > p13.0);
    assert!(a5.1 > 2.0 * a13.1);
}

/// Largest difference of two responses' Σ and tangent, relative to the largest entry of each.
fn difference(a: &coupling::rve::RveResponse, b: &coupling::rve::RveResponse) -> f64 {
    let d = |x: &[f64], y: &[f64]| {
        let s = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
            / s
    };
    d(&a.sigma, &b.sigma).max(d(&a.tangent, &b.tangent))
}

/// A periodic RVE_13 (169 members, 28 images: 678 saddle-point rows) solves its Newton steps and
/// its condensation on the sparse LU with the ties eliminated (`micro_dem::statics::tied`):
/// intact, breaking bonds, and from that damaged state compressed onto contacts, its response
/// equals
/// the dense saddle-point LU's to round-off (bound 1e-10: the two eliminations differ in the
/// order of their operations only) with the same bonds broken, and dynamic relaxation's to 1e-4.
#[test]
fn a_large_periodic_cell_solves_by_the_tied_sparse_lu_like_the_dense_lu() {
    let spec = periodic(13, 1.0);
    let rule = rule_of(&spec);
    let mut tied = Realization::build(&spec, 7).unwrap();
    tied.linear = None;
    assert!(tied.tied.is_some(), "the cell takes the tied sparse LU");
    let mut dense = Realization::build(&spec, 7).unwrap();
    dense.linear = None;
    dense.use_dense_lu();
    assert!(dense.tied.is_none());
    let mut relax_spec = spec;
    relax_spec.solver.kind = coupling::rve::SolverKind::Relax;
    relax_spec.solver.relax.tol = 1e-9;
    let v = Configuration::virgin(&tied);
    let generic = |s: f64| {
        micropolar_g(
            [[s, 0.3 * s], [0.1 * s, -0.2 * s]],
            0.05 * s,
            [0.1 * s, -0.07 * s],
        )
    };
    // Elastic; breaking bonds; from the damaged state, compressed onto contacts.
    let (_, broken) = eval(&tied, &spec, rule.as_ref(), &generic(0.03), &v);
    for (what, g, rule, from) in [
        ("elastic", generic(0.01), None, &v),
        ("breaking", generic(0.03), rule.as_ref(), &v),
        ("damaged, contacts", generic(-0.01), None, &broken),
    ] {
        let (a, ca) = eval(&tied, &spec, rule, &g, from);
        let (b, cb) = eval(&dense, &spec, rule, &g, from);
        assert_eq!(ca.broken, cb.broken, "{what}: the same bonds break");
        assert!(!a.regularized && !a.fallback, "{what}");
        assert!(
            ca.is_periodic(&tied, 1e-12),
            "{what}: images follow their members"
        );
        let d = difference(&a, &b);
        // Relaxation with the tied solution's broken set: the same equilibrium.
        let mut from = from.clone();
        from.broken.clone_from(&ca.broken);
        let (c, _) = eval(&tied, &relax_spec, None, &g, &from);
        let t = |r: &coupling::rve::RveResponse| [r.t[0][0], r.t[0][1], r.t[1][0], r.t[1][1]];
        let tn = t(&a).iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let dr = t(&a)
            .iter()
            .zip(t(&c))
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / tn;
        eprintln!(
            "periodic RVE_13, {what}: {} bonds broken, {} contacts; tied against dense LU Σ and tangent {d:.1e}; relaxation T {dr:.1e}",
            ca.broken.iter().filter(|x| **x).count(),
            a.contacts
        );
        assert!(d <= 1e-10, "{what}: {d:e}");
        assert!(dr <= 1e-4, "{what}: {dr:e}");
    }
}

/// The same for an interface-bonded periodic RVE_11 (seed ch. 5; its interfaces across the
/// cell boundary join a member and an image, so their blocks go through the tie map too):
/// elastic, and one load step on the softening branch from a committed softened state, the
/// tied sparse LU equals the dense saddle-point LU to round-off (bound 1e-10).
#[test]
fn an_interface_bonded_periodic_cell_solves_by_the_tied_sparse_lu_like_the_dense_lu() {
    let base = RveSpec::seed_beam();
    let spec = RveSpec {
        cohesion: coupling::rve::Cohesion::Interface {
            params: micro_dem::bond::interface::InterfaceParams::seed_standard(),
            n_ip: 4,
        },
        solver: coupling::rve::SolverSpec {
            newton: micro_dem::statics::NewtonOptions {
                tol: 1e-13,
                ..base.solver.newton
            },
            ..base.solver
        },
        ..periodic(11, 1.0)
    };
    let tied = Realization::build(&spec, 7).unwrap();
    assert!(tied.tied.is_some(), "the cell takes the tied sparse LU");
    assert!(!tied.model.interfaces().is_empty());
    let mut dense = Realization::build(&spec, 7).unwrap();
    dense.use_dense_lu();
    let generic = |s: f64| {
        micropolar_g(
            [[s, 0.3 * s], [0.1 * s, 0.5 * s]],
            0.05 * s,
            [0.1 * s, -0.07 * s],
        )
    };
    let v = Configuration::virgin(&tied);
    let mut from = v.clone();
    let mut s = 0.0;
    while from.interface.iter().all(|st| st.kappa == 0.0) {
        s += 5e-5;
        assert!(s < 0.02, "no softening");
        from = eval(&tied, &spec, None, &generic(s), &from).1;
    }
    for (what, c, g) in [
        ("elastic", &v, generic(2e-5)),
        ("softening", &from, generic(s + 5e-5)),
    ] {
        let (a, ca) = eval(&tied, &spec, None, &g, c);
        let (b, _) = eval(&dense, &spec, None, &g, c);
        assert!(!a.regularized && !a.fallback, "{what}");
        assert!(
            ca.is_periodic(&tied, 1e-12),
            "{what}: images follow their members"
        );
        let softened = ca.interface.iter().filter(|st| st.kappa > 0.0).count();
        let d = difference(&a, &b);
        eprintln!(
            "interface-bonded periodic RVE_11, {what} ({softened} integration points softened): tied against dense LU Σ and tangent {d:.1e}"
        );
        assert!(d <= 1e-10, "{what}: {d:e}");
    }
}
