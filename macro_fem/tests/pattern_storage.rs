//! The two storages of K_ff (`assembly::Storage`): the lower triangle in a permuted
//! elimination order holds exactly the lower triangle of the full matrix, and the solver
//! that factorizes it in place gives the solution of the full-pattern LU solve.

use macro_fem::assembly::{self, Assembled, MIRRORED, Pattern, Storage};
use macro_fem::bc::{BoundaryConditions, Component};
use macro_fem::element::ElementType;
use macro_fem::material::{LinearMicropolar, Material, MicropolarConstants};
use macro_fem::{Model, Solver, SolverOptions};
use meshes::structured;
use std::sync::Arc;

fn model(e: &str) -> (Model, LinearMicropolar) {
    let et = ElementType::parse(e).unwrap();
    let mesh =
        structured::rectangle(et.cell_kind(), [0.0; 2], [2.0, 1.0], [5, 3], [1.7, 1.0]).unwrap();
    let mut bc = BoundaryConditions::default();
    for c in [Component::Ux, Component::Uy, Component::Phi] {
        bc.prescribe("left", c, Arc::new(|_| 0.0));
    }
    bc.prescribe("right", Component::Ux, Arc::new(|p| 0.01 * p[1]));
    let mat = LinearMicropolar::new(MicropolarConstants::from_engineering(100.0, 0.3, 0.5, 0.2));
    let model = Model::new(mesh, et, mat.formulation(), &bc).unwrap();
    (model, mat)
}

fn assemble(model: &Model, mat: &LinearMicropolar, pattern: Pattern) -> Assembled {
    let mut asm = Assembled::with_pattern(model, pattern);
    let committed = vec![(); model.n_gauss()];
    let mut trial = committed.clone();
    let u = vec![0.0; model.dofs.n_dofs];
    assembly::assemble(model, mat, &u, &committed, &mut trial, true, &mut asm).unwrap();
    asm
}

#[test]
fn lower_permuted_pattern_holds_the_lower_triangle_of_the_full_matrix() {
    for e in ["Q9/Q4", "T6/T3", "Q8/Q4", "Q4/Q4"] {
        let (model, mat) = model(e);
        let n = model.n_free;
        // A scrambled elimination order (position → free DOF).
        let order: Vec<usize> = (0..n).map(|k| (k * 7919 + 13) % n).collect();
        let mut seen = vec![false; n];
        order.iter().for_each(|&j| seen[j] = true);
        assert!(
            seen.iter().all(|&s| s),
            "{e}: the test order is a permutation"
        );
        let full = assemble(&model, &mat, Pattern::new(&model, None));
        let low = assemble(&model, &mat, Pattern::new(&model, Some(&order)));
        let (pf, pl) = (&full.pattern, &low.pattern);
        assert_eq!(pf.storage, Storage::Full);
        assert_eq!(pl.storage, Storage::Lower);
        // Structure: rows sorted, unique, on or below the diagonal, diagonal present.
        for c in 0..n {
            let col = &pl.row_idx[pl.col_ptr[c]..pl.col_ptr[c + 1]];
            assert_eq!(
                col.first(),
                Some(&c),
                "{e}: column {c} starts at its diagonal"
            );
            assert!(
                col.windows(2).all(|w| w[0] < w[1]),
                "{e}: column {c} sorted"
            );
        }
        // Every full entry (i, j) with pos[i] ≥ pos[j] is stored, with the same value.
        let mut count = 0;
        for j in 0..n {
            for k in pf.col_ptr[j]..pf.col_ptr[j + 1] {
                let i = pf.row_idx[k];
                let (r, c) = (pl.pos[i], pl.pos[j]);
                if r < c {
                    continue;
                }
                count += 1;
                let col = &pl.row_idx[pl.col_ptr[c]..pl.col_ptr[c + 1]];
                let q = pl.col_ptr[c] + col.binary_search(&r).expect("stored");
                assert_eq!(
                    low.k_values[q], full.k_values[k],
                    "{e}: entry ({i}, {j}) bitwise equal"
                );
            }
        }
        assert_eq!(count, pl.row_idx.len(), "{e}: nothing else stored");
        assert!(
            pl.map.contains(&MIRRORED),
            "{e}: upper-triangle pairs are mirrored"
        );
        // Kᵀx of the two storages agree (the arc-length constraint's derivative).
        let x: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).sin()).collect();
        let (mut yf, mut yl) = (vec![0.0; n], vec![0.0; n]);
        pf.mul_transpose(&full.k_values, &x, &mut yf);
        pl.mul_transpose(&low.k_values, &x, &mut yl);
        let scale = yf.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in 0..n {
            // K symmetric to round-off: the two products differ by summation order only.
            assert!((yf[i] - yl[i]).abs() <= 1e-12 * scale, "{e}: (Kᵀx)_{i}");
        }
    }
}

#[test]
fn ordered_cholesky_solves_like_the_full_matrix() {
    for e in ["Q9/Q4", "T6/T3"] {
        let (model, mat) = model(e);
        let mut s = Solver::new(&model, &mat, SolverOptions::default()).unwrap();
        s.solve_to(1.0, 1, |_, _| {}).unwrap();
        // Reference: the full pattern, dense solve of K_ff u_f = f.
        let full = assemble(&model, &mat, Pattern::new(&model, None));
        let n = model.n_free;
        let mut k = nalgebra::DMatrix::zeros(n, n);
        let p = &full.pattern;
        for j in 0..n {
            for q in p.col_ptr[j]..p.col_ptr[j + 1] {
                k[(p.row_idx[q], j)] = full.k_values[q];
            }
        }
        // Right-hand side: −K_fd ū_d (no loads; the internal force at u = 0 vanishes).
        let f = nalgebra::DVector::from_iterator(n, full.k_fd_ud.iter().map(|v| -v));
        let uf = k.lu().solve(&f).unwrap();
        let mut err = 0.0f64;
        let mut scale = 0.0f64;
        for (d, j) in model.free.iter().enumerate() {
            if let Some(j) = j {
                err = err.max((s.u[d] - uf[*j]).abs());
                scale = scale.max(uf[*j].abs());
            }
        }
        assert!(
            err <= 1e-10 * scale,
            "{e}: |u − u_dense| = {err:e} (scale {scale:e})"
        );
    }
}
