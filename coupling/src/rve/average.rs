//! The RVE's stress measures from its boundary reactions, by the homogenization's averages.
//!
//! The reactions are the loads from outside on the boundary particles (what holds them at
//! their prescribed DOFs), split into the part that balances cohesive elements and the part
//! that balances contacts. They enter `micro_dem::homogenize::micropolar` as loads at the
//! particle centres from outside the RVE, of the matching kind, so that its contact/cohesive
//! split and the volume adjustment (8.37) apply exactly as for an RVE cut from a DEM sample.
//! The averages are taken on the reference configuration (positions `X`, `V = V₂⁰`) about the
//! members' centroid: the small-strain macro theory's stress conjugate to H (see
//! [`super`]). The gradient order's `T` and `Q` are the sums (9.26) of the same reactions.

use super::Realization;
use micro_dem::geometry::Vec2;
use micro_dem::homogenize::micropolar::{Adjustment, Loads, MicropolarOptions, micropolar};
use micro_dem::homogenize::rve::Rve;
use micro_dem::homogenize::{
    Application, EXTERNAL, InteractionKind, InteractionSet, PairInteraction, State,
};

/// `T` (`t[i][j] = T_ij`) and `M` of (8.22), (8.25) for the reactions `r_coh`, `r_con` (all
/// DOFs, three per particle; only the boundary particles' entries are read) of a realization
/// cut as `rve` (a periodic cell is not cut: its T and M are the rows of Σ).
pub fn micropolar_stress(
    real: &Realization,
    rve: &Rve,
    r_coh: &[f64],
    r_con: &[f64],
    adjust_volume: bool,
) -> ([[f64; 2]; 2], [f64; 2]) {
    let mut inter = InteractionSet::new();
    for &b in &real.boundary {
        let k = real.members[b];
        for (r, kind) in [
            (r_coh, InteractionKind::Beam),
            (r_con, InteractionKind::Contact),
        ] {
            let f = Vec2::new(r[3 * b], r[3 * b + 1]);
            let m = r[3 * b + 2];
            if f == Vec2::zeros() && m == 0.0 {
                continue;
            }
            inter.list.push(PairInteraction {
                i: k,
                j: EXTERNAL,
                kind,
                force_on_i: f,
                application: Application::Centres,
                moment_on_i: m,
                moment_on_j: 0.0,
            });
        }
    }
    let n = real.assembly.len();
    inter.index(n);
    let phi = vec![0.0; n];
    let state = State {
        x: real.assembly.centres(),
        phi: &phi,
        v: None,
        omega: None,
        inertia: None,
    };
    // The RVE's contact factor is the perimeter ratio (8.37) (`Realization::build`).
    let opts = MicropolarOptions {
        adjustment: if adjust_volume {
            Adjustment::Perimeter
        } else {
            Adjustment::None
        },
        centre: Some(real.centroid),
    };
    let mut loads = Loads::default();
    let avg = micropolar(rve, &real.assembly, &state, &inter, &opts, &mut loads);
    (
        [
            [avg.t[(0, 0)], avg.t[(0, 1)]],
            [avg.t[(1, 0)], avg.t[(1, 1)]],
        ],
        [avg.m_bar.x, avg.m_bar.y],
    )
}

/// `T_ij = (1/V) Σ f_i X_j` and `Q_ijk = (1/V) Σ f_i X_j X_k` of (9.26) for the total
/// reactions `r` at the boundary particles (reference positions from the centroid).
pub fn gradient_stress(real: &Realization, r: &[f64]) -> ([[f64; 2]; 2], [[[f64; 2]; 2]; 2]) {
    let mut t = [[0.0; 2]; 2];
    let mut q = [[[0.0; 2]; 2]; 2];
    for &b in &real.boundary {
        let x = [real.x[b].x, real.x[b].y];
        let f = [r[3 * b], r[3 * b + 1]];
        for i in 0..2 {
            for j in 0..2 {
                t[i][j] += f[i] * x[j] / real.volume;
                for k in 0..2 {
                    q[i][j][k] += f[i] * x[j] * x[k] / real.volume;
                }
            }
        }
    }
    (t, q)
}
