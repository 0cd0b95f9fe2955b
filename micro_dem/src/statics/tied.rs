//! Saddle-point systems whose constraints are mostly ties, solved on the sparse LU: a periodic
//! cell, whose images follow their members (`q_img − q_j = e`, one row per DOF), and a few
//! general rows (the members' mean displacement and rotation).
//!
//! The Newton step and the condensation solve `[K −Cᵀ; C 0] [d; λ] = [b; e]`. The dense LU of
//! that matrix costs `(n + k)³`, and a sparse LU of it fills: the general rows are dense over
//! the members. Here instead
//!
//! 1. the ties are eliminated: `d = T d_r + s` with `T` copying each image's DOFs from its
//!    member's and `s` the tie rows' right-hand side at the images, so the ties' multipliers
//!    drop out (`C_tie T = 0`) and `K_r = Tᵀ K T` has the pattern of the members with the
//!    cell's pairs wrapped around (`LuPattern::mapped`);
//! 2. `K_r` is singular by the two translations `N` (forces depend on relative positions only:
//!    `K_r N = 0`, and `Nᵀ K_r = 0` because every interaction's forces sum to zero). One kept
//!    particle's displacement is pinned instead: `d_r = P x + N c`, with `K_p = Pᵀ K_r P`
//!    factorized by the sparse LU;
//! 3. the general rows `G = C_g T` are bordered: `x = x₀ + Y λ` with `K_p x₀ = Pᵀ b_r` and
//!    `K_p Y = (G P)ᵀ`, and `(λ, c)` solve the `(k_g + 2)`-square system of the general rows
//!    and of the translations' equations `Nᵀ(K_r d_r − Gᵀλ − b_r) = 0`, i.e.
//!    `−(G N)ᵀ λ = Nᵀ b_r` and `G P Y λ + G N c = e_g − G P x₀`.
//!
//! That is the solution of the original system (exactly, up to the round-off in `K N = 0`),
//! for one sparse factorization and `k_g` extra solves per factorization. A system that does
//! not have this structure (a prescribed DOF, a row that ties two DOFs of different components,
//! an image tied to an image) gets no [`TiedPattern`] and keeps the dense LU; a factorization
//! that fails the sparse LU's check or a singular border system is refused, and the caller
//! takes the dense LU, which measures its pivots and regularizes.

use super::model::{ElementKind, StaticModel};
use super::newton::{Prescribed, SINGULAR_PIVOT};
use super::sparse::{LuPattern, SPARSE_LU_MIN_DOFS, SparseLu};
use faer::{MatMut, MatRef};
use nalgebra::{DMatrix, DVector, Matrix6};

/// A general (non-tie) constraint row: its entries `(DOF, value)`.
#[derive(Debug, Clone)]
struct General {
    row: usize,
    entries: Vec<(usize, f64)>,
}

/// The tie structure of a constraint matrix and the sparse LU pattern of the reduced,
/// pinned stiffness `K_p` (module docs).
#[derive(Debug, Clone)]
pub struct TiedPattern {
    lu: LuPattern,
    /// The unknowns of `K_p`: free = the kept DOFs but the pinned ones.
    pres: Prescribed,
    /// Per model DOF, the kept DOF it follows (itself for a kept DOF).
    share: Vec<usize>,
    /// Whether a DOF is eliminated (an image's).
    eliminated: Vec<bool>,
    /// The tie rows: (row of C, the DOF it eliminates).
    ties: Vec<(usize, usize)>,
    general: Vec<General>,
    n: usize,
    k: usize,
}

impl TiedPattern {
    /// The structure of `c` (`k × n_dofs`, every DOF of `model` free in `pres`) when its rows are
    /// ties `+1` at one particle's DOF and `−1` at the same component of another's, every
    /// DOF of a tied particle tied to one kept particle, plus general rows; `None` otherwise,
    /// or when the saddle-point system is below [`SPARSE_LU_MIN_DOFS`] rows (the dense LU is
    /// faster there).
    pub fn new(model: &StaticModel, pres: &Prescribed, c: MatRef<'_, f64>) -> Option<Self> {
        let n = model.n_dofs();
        let k = c.nrows();
        if !pres.fixed().is_empty() || c.ncols() != n || n + k < SPARSE_LU_MIN_DOFS {
            return None;
        }
        let mut share: Vec<usize> = (0..n).collect();
        let mut eliminated = vec![false; n];
        let mut ties = Vec::new();
        let mut general = Vec::new();
        for row in 0..k {
            let entries: Vec<(usize, f64)> = (0..n)
                .filter(|&d| c[(row, d)] != 0.0)
                .map(|d| (d, c[(row, d)]))
                .collect();
            let tie = match entries.as_slice() {
                [(a, va), (b, vb)] if *va == 1.0 && *vb == -1.0 => Some((*a, *b)),
                [(a, va), (b, vb)] if *va == -1.0 && *vb == 1.0 => Some((*b, *a)),
                _ => None,
            };
            match tie {
                Some((img, master)) if img % 3 == master % 3 && img / 3 != master / 3 => {
                    if eliminated[img] {
                        return None;
                    }
                    eliminated[img] = true;
                    share[img] = master;
                    ties.push((row, img));
                }
                _ => general.push(General { row, entries }),
            }
        }
        if ties.is_empty() {
            return None;
        }
        // A tied particle follows one kept particle with all three DOFs.
        for p in 0..model.len() {
            let e = (0..3).filter(|&c| eliminated[3 * p + c]).count();
            if e == 0 {
                continue;
            }
            let m = share[3 * p] / 3;
            if e != 3 || (0..3).any(|c| share[3 * p + c] != 3 * m + c || eliminated[3 * m + c]) {
                return None;
            }
        }
        let kept = (0..model.len()).find(|&p| !eliminated[3 * p])?;
        // The pinned DOFs: u_x, u_y of the first kept particle.
        let mut mask = eliminated.clone();
        mask[3 * kept] = true;
        mask[3 * kept + 1] = true;
        let pres = Prescribed::from_mask(mask);
        let lu = LuPattern::mapped(model, &pres, |p| share[3 * p] / 3)?;
        Some(TiedPattern {
            lu,
            pres,
            share,
            eliminated,
            ties,
            general,
            n,
            k,
        })
    }

    /// Number of model DOFs and of constraint rows it was built for.
    pub fn dims(&self) -> (usize, usize) {
        (self.n, self.k)
    }

    /// Number of unknowns of the factorized `K_p`.
    pub fn n_reduced(&self) -> usize {
        self.pres.free().len()
    }
}

/// Numeric storage of one [`TiedPattern`]: `K_p`, its sparse LU, `K`'s columns at the
/// eliminated DOFs (for `K s`), `Y` and the LU of the border system.
pub struct TiedLu {
    lu: SparseLu,
    /// `(row DOF, eliminated column DOF, value)` of the assembled `K`.
    k_elim: Vec<(usize, usize, f64)>,
    /// `Y = K_p⁻¹ (G P)ᵀ`, column `j` at `y[j * n_p..]`, unknowns in `pres.free()` order.
    y: Vec<f64>,
    /// `G P Y` and `G N` (row-major, `k_g × k_g` and `k_g × 2`).
    gn: Vec<[f64; 2]>,
    border: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    /// Scratch: two full vectors (`b`, then `d_r`; `s`), one in the LU's ordering.
    full: Vec<f64>,
    reduced: Vec<f64>,
    ordered: Vec<f64>,
}

impl TiedLu {
    pub fn new(p: &TiedPattern) -> Self {
        TiedLu {
            lu: SparseLu::new(&p.lu),
            k_elim: Vec::new(),
            y: Vec::new(),
            gn: Vec::new(),
            border: None,
            full: vec![0.0; p.n],
            reduced: vec![0.0; p.n],
            ordered: vec![0.0; p.n_reduced()],
        }
    }

    /// Clears the assembled matrix.
    pub(crate) fn clear(&mut self) {
        self.lu.a.fill(0.0);
        self.k_elim.clear();
        self.border = None;
    }

    /// Adds the tangent block `ke` of element `kind` at the model DOFs `dofs`.
    pub(crate) fn add_element(
        &mut self,
        p: &TiedPattern,
        kind: ElementKind,
        dofs: &[usize; 6],
        ke: &Matrix6<f64>,
    ) {
        self.lu.add_element(&p.lu, kind, ke);
        for (c, &dc) in dofs.iter().enumerate() {
            if p.eliminated[dc] {
                for (r, &dr) in dofs.iter().enumerate() {
                    self.k_elim.push((dr, dc, ke[(r, c)]));
                }
            }
        }
    }

    /// Solves `K_p x = v` in place (`v` in `pres.free()` order).
    fn solve_reduced(&mut self, p: &TiedPattern, v: &mut [f64]) {
        let np = v.len();
        for (i, &x) in v.iter().enumerate() {
            self.ordered[p.lu.position(i)] = x;
        }
        self.lu.solve(
            &p.lu,
            MatMut::from_column_major_slice_mut(&mut self.ordered, np, 1),
        );
        for (i, x) in v.iter_mut().enumerate() {
            *x = self.ordered[p.lu.position(i)];
        }
    }

    /// Factorizes `K_p`, solves for `Y` and factorizes the border system. `false` if the
    /// sparse LU's check fails or the border system is singular (module docs).
    pub(crate) fn factor(&mut self, p: &TiedPattern) -> bool {
        self.border = None;
        if self.lu.factor(&p.lu) <= SINGULAR_PIVOT {
            return false;
        }
        let np = p.n_reduced();
        let kg = p.general.len();
        self.y.clear();
        self.y.resize(np * kg, 0.0);
        self.gn.clear();
        let mut col = vec![0.0; np];
        for (j, g) in p.general.iter().enumerate() {
            col.fill(0.0);
            let mut gn = [0.0; 2];
            for &(d, v) in &g.entries {
                let kd = p.share[d];
                if kd % 3 < 2 {
                    gn[kd % 3] += v;
                }
                if !p.pres.is_fixed(kd) {
                    col[p.pres.index(kd)] += v;
                }
            }
            self.gn.push(gn);
            self.solve_reduced(p, &mut col);
            self.y[j * np..(j + 1) * np].copy_from_slice(&col);
        }
        // Unknowns (λ, c); rows: the translations' equations, then the general rows.
        let mut b = DMatrix::<f64>::zeros(kg + 2, kg + 2);
        for (j, gn) in self.gn.iter().enumerate() {
            for a in 0..2 {
                b[(a, j)] = -gn[a];
                b[(2 + j, kg + a)] = gn[a];
            }
        }
        for (i, g) in p.general.iter().enumerate() {
            for j in 0..kg {
                let y = &self.y[j * np..(j + 1) * np];
                b[(2 + i, j)] = g
                    .entries
                    .iter()
                    .filter(|(d, _)| !p.pres.is_fixed(p.share[*d]))
                    .map(|&(d, v)| v * y[p.pres.index(p.share[d])])
                    .sum();
            }
        }
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let lu = b.lu();
        let u = lu.u();
        let pivot = (0..kg + 2).fold(f64::INFINITY, |m, i| m.min(u[(i, i)].abs()));
        // A NaN pivot refuses too.
        if pivot.is_nan() || pivot <= SINGULAR_PIVOT * scale {
            return false;
        }
        self.border = Some(lu);
        true
    }

    /// Solves the saddle-point system for every column of `x` (`n` DOF rows, then the `k`
    /// constraint rows, as the dense saddle-point matrix takes them). On return the DOF rows
    /// hold `d`, the general rows their multipliers and the tie rows zero (their multipliers
    /// are not formed: no caller reads them).
    pub(crate) fn solve(&mut self, p: &TiedPattern, mut x: MatMut<'_, f64>) {
        let (n, np, kg) = (p.n, p.n_reduced(), p.general.len());
        let border = self.border.take().expect("factorized");
        let (mut s, mut b) = (
            std::mem::take(&mut self.reduced),
            std::mem::take(&mut self.full),
        );
        let mut x0 = vec![0.0; np];
        let mut rhs_b = DVector::<f64>::zeros(kg + 2);
        for col in 0..x.ncols() {
            // s at the images, and b − K s.
            s.fill(0.0);
            for &(row, img) in &p.ties {
                s[img] = x[(n + row, col)];
            }
            for (d, v) in b.iter_mut().enumerate() {
                *v = x[(d, col)];
            }
            for &(r, c, v) in &self.k_elim {
                b[r] -= v * s[c];
            }
            // b_r = Tᵀ b, in place at the kept DOFs; Nᵀ b_r.
            for d in 0..n {
                if p.eliminated[d] {
                    let v = b[d];
                    b[p.share[d]] += v;
                }
            }
            let mut nb = [0.0; 2];
            for (d, v) in b.iter().enumerate() {
                if !p.eliminated[d] && d % 3 < 2 {
                    nb[d % 3] += v;
                }
            }
            for (xi, &d) in x0.iter_mut().zip(p.pres.free()) {
                *xi = b[d];
            }
            self.solve_reduced(p, &mut x0);
            rhs_b[0] = nb[0];
            rhs_b[1] = nb[1];
            for (i, g) in p.general.iter().enumerate() {
                let mut e = x[(n + g.row, col)];
                for &(d, v) in &g.entries {
                    let kd = p.share[d];
                    if p.eliminated[d] {
                        e -= v * s[d];
                    }
                    if !p.pres.is_fixed(kd) {
                        e -= v * x0[p.pres.index(kd)];
                    }
                }
                rhs_b[2 + i] = e;
            }
            let sol = border
                .solve(&rhs_b)
                .unwrap_or_else(|| DVector::from_element(kg + 2, f64::NAN));
            for j in 0..kg {
                let y = &self.y[j * np..(j + 1) * np];
                for (xi, yi) in x0.iter_mut().zip(y) {
                    *xi += sol[j] * yi;
                }
            }
            let c = [sol[kg], sol[kg + 1]];
            // d_r = P x + N c at the kept DOFs (in b), then d = T d_r + s.
            for d in 0..n {
                if p.eliminated[d] {
                    continue;
                }
                let t = if d % 3 < 2 { c[d % 3] } else { 0.0 };
                b[d] = if p.pres.is_fixed(d) {
                    t
                } else {
                    x0[p.pres.index(d)] + t
                };
            }
            for d in 0..n {
                x[(d, col)] = if p.eliminated[d] {
                    b[p.share[d]] + s[d]
                } else {
                    b[d]
                };
            }
            for &(row, _) in &p.ties {
                x[(n + row, col)] = 0.0;
            }
            for (i, g) in p.general.iter().enumerate() {
                x[(n + g.row, col)] = sol[i];
            }
        }
        self.reduced = s;
        self.full = b;
        self.border = Some(border);
    }
}
