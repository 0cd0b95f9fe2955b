//! Locating the localization zones of a run from its own data: the centre line of a straight
//! shear band in a field over the base particles (seed sect. 8.5.1, figs. 8.12–8.13), the
//! populations of base particles inside and outside it, and the line across which a crack is
//! profiled (sect. 9.5, fig. 9.4) with the output at which its tip has passed.
//!
//! Plain arrays in (positions, a scalar field, broken-bond midpoints and times), indices and
//! lines out, so that the DEM driver and the studies that read its VTK frames apply the same
//! rules. Every search is an exhaustive scan over a fixed grid of candidates in a fixed order:
//! the result is deterministic and does not depend on the order of ties beyond "first wins".

/// A straight line `n·x = s` with unit normal `n = (−sin θ, cos θ)`, θ its angle from the x
/// axis (CCW, degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub theta_deg: f64,
    pub offset: f64,
    /// Mean of the field over the points within the half-width of the line.
    pub score: f64,
    /// Number of points within the half-width.
    pub points: usize,
}

impl Line {
    /// Distance of `p` from the line.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let t = self.theta_deg.to_radians();
        (-t.sin() * p[0] + t.cos() * p[1] - self.offset).abs()
    }
}

/// The grid of candidate lines and the band width of [`strongest_line`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSearch {
    /// Points within this distance of a line are "on" it (cm).
    pub half_width: f64,
    /// A line needs at least this many points on it.
    pub min_points: usize,
    /// Angles `min_deg..=max_deg`, 1° apart.
    pub min_deg: i32,
    pub max_deg: i32,
    /// Offsets from the smallest to the largest projection of the points, this far apart (cm).
    pub offset_step: f64,
}

impl Default for LineSearch {
    /// 1 cm half-width (about one particle of `biaxial_dense` either side), 15 points,
    /// 15°…165° (a band in a biaxial test is inclined; horizontal lines would follow the
    /// platens), offsets 0.25 cm apart (a quarter particle).
    fn default() -> Self {
        LineSearch {
            half_width: 1.0,
            min_points: 15,
            min_deg: 15,
            max_deg: 165,
            offset_step: 0.25,
        }
    }
}

/// The line of the grid `search` along which the mean of `field` over the points of `pts`
/// within `search.half_width` of it (at least `search.min_points` of them, none flagged in
/// `exclude`) is largest: the centre line of a straight band of large `field`. `None` when no
/// line has enough points.
pub fn strongest_line(
    pts: &[[f64; 2]],
    field: &[f64],
    exclude: &[bool],
    search: &LineSearch,
) -> Option<Line> {
    assert_eq!(pts.len(), field.len());
    assert_eq!(pts.len(), exclude.len());
    let mut best: Option<Line> = None;
    let mut d = vec![0.0; pts.len()];
    for deg in search.min_deg..=search.max_deg {
        let t = (deg as f64).to_radians();
        for (di, p) in d.iter_mut().zip(pts) {
            *di = -t.sin() * p[0] + t.cos() * p[1];
        }
        let lo = d.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut s = lo;
        while s <= hi {
            let (mut sum, mut k) = (0.0, 0usize);
            for i in 0..pts.len() {
                if !exclude[i] && (d[i] - s).abs() <= search.half_width {
                    sum += field[i];
                    k += 1;
                }
            }
            if k >= search.min_points && best.is_none_or(|b| sum / k as f64 > b.score) {
                best = Some(Line {
                    theta_deg: deg as f64,
                    offset: s,
                    score: sum / k as f64,
                    points: k,
                });
            }
            s += search.offset_step;
        }
    }
    best
}

/// The rule for the populations inside and outside a shear band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandRule {
    pub search: LineSearch,
    /// The second band is searched among the points farther than this from the first (cm).
    pub second_band_clearance: f64,
    /// **Outside**: farther than this from both centre lines (cm); for the populations of
    /// `biaxial_dense` the RVE_19 radius + 1 cm, so that not even an RVE_19 reaches a centre.
    pub outside_distance: f64,
}

impl Default for BandRule {
    fn default() -> Self {
        BandRule {
            search: LineSearch::default(),
            second_band_clearance: 6.0,
            outside_distance: 11.0,
        }
    }
}

/// The bands of one output and the two populations (indices into the points).
#[derive(Debug, Clone, PartialEq)]
pub struct Bands {
    /// The band with the largest mean field.
    pub first: Line,
    /// The strongest line among the points clear of the first (a conjugate or parallel band).
    pub second: Option<Line>,
    /// **Inside**: within the half-width of the first band's centre line.
    pub inside: Vec<usize>,
    /// **Outside**: farther than `outside_distance` from both centre lines.
    pub outside: Vec<usize>,
}

impl Bands {
    /// Mean of `field` over the outside population (0 when it is empty).
    pub fn outside_mean(&self, field: &[f64]) -> f64 {
        mean(self.outside.iter().map(|&i| field[i]))
    }
}

/// The first shear band, a second one, and the inside/outside populations under `rule`, for
/// points `pts` (current positions of the base particles) and `field` (their particle-rotation
/// increment `|φ − φ_a|` since a reference output, in the studies). `None` when no line has
/// enough points.
pub fn locate_bands(pts: &[[f64; 2]], field: &[f64], rule: &BandRule) -> Option<Bands> {
    let none = vec![false; pts.len()];
    let first = strongest_line(pts, field, &none, &rule.search)?;
    let near: Vec<bool> = pts
        .iter()
        .map(|p| first.distance(*p) < rule.second_band_clearance)
        .collect();
    let second = strongest_line(pts, field, &near, &rule.search);
    let inside = (0..pts.len())
        .filter(|&i| first.distance(pts[i]) <= rule.search.half_width)
        .collect();
    let outside = (0..pts.len())
        .filter(|&i| {
            first.distance(pts[i]) > rule.outside_distance
                && second.is_none_or(|l| l.distance(pts[i]) > rule.outside_distance)
        })
        .collect();
    Some(Bands {
        first,
        second,
        inside,
        outside,
    })
}

/// The rule for the vertical line across a crack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrackRule {
    /// Broken bonds within this horizontal distance of a candidate line count for it (cm).
    pub window: f64,
    /// Candidate lines this far apart (cm).
    pub step: f64,
    /// A candidate needs at least this many broken bonds.
    pub min_bonds: usize,
}

impl Default for CrackRule {
    fn default() -> Self {
        CrackRule {
            window: 2.0,
            step: 0.5,
            min_bonds: 3,
        }
    }
}

/// Where a crack crosses a vertical line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrackLine {
    /// The line `x = x0` (cm).
    pub x0: f64,
    /// Vertical spread (max − min y) of the broken bonds within the window of the line (cm).
    pub spread: f64,
    /// The crack's crossing: the mean y of those bonds (cm).
    pub y_c: f64,
    /// How many bonds.
    pub bonds: usize,
}

/// Among the vertical lines `x0 = from, from + step, … ≤ to`, the one where the crack is most
/// nearly horizontal: the smallest vertical spread of the broken-bond midpoints `mids` within
/// `rule.window` of it (at least `rule.min_bonds` of them; the first of equal spreads). `None`
/// when no line has enough bonds.
pub fn crack_line(mids: &[[f64; 2]], from: f64, to: f64, rule: &CrackRule) -> Option<CrackLine> {
    let near = |x0: f64| {
        mids.iter()
            .filter(move |m| (m[0] - x0).abs() <= rule.window)
    };
    let mut best: Option<CrackLine> = None;
    let mut x0 = from;
    while x0 <= to {
        let k = near(x0).count();
        if k >= rule.min_bonds {
            let lo = near(x0).map(|m| m[1]).fold(f64::INFINITY, f64::min);
            let hi = near(x0).map(|m| m[1]).fold(f64::NEG_INFINITY, f64::max);
            if best.is_none_or(|b| hi - lo < b.spread) {
                best = Some(CrackLine {
                    x0,
                    spread: hi - lo,
                    y_c: mean(near(x0).map(|m| m[1])),
                    bonds: k,
                });
            }
        }
        x0 += rule.step;
    }
    best
}

/// The tip of a crack that runs towards −x at time `t`: the smallest x of the bonds broken by
/// then (`+∞` before the first).
pub fn crack_tip(break_times: &[f64], break_x: &[f64], t: f64) -> f64 {
    break_times
        .iter()
        .zip(break_x)
        .filter(|(bt, _)| **bt <= t)
        .map(|(_, x)| *x)
        .fold(f64::INFINITY, f64::min)
}

/// The first of the outputs at `times` at which the tip of a crack running towards −x
/// ([`crack_tip`]) lies at least `beyond` past the line `x = x0`, so that the RVEs on the line
/// see an open crack and not its tip. `None` if it never gets there.
pub fn output_after_tip(
    times: &[f64],
    break_times: &[f64],
    break_x: &[f64],
    x0: f64,
    beyond: f64,
) -> Option<usize> {
    times
        .iter()
        .position(|&t| crack_tip(break_times, break_x, t) <= x0 - beyond)
}

/// Arithmetic mean (0 for no values).
pub fn mean(xs: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut k) = (0.0, 0usize);
    for x in xs {
        s += x;
        k += 1;
    }
    s / k.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A jittered lattice of 1 cm spacing over `w × h`.
    fn cloud(w: f64, h: f64, seed: u64) -> Vec<[f64; 2]> {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let mut p = Vec::new();
        let (nx, ny) = (w as usize, h as usize);
        for i in 0..nx {
            for j in 0..ny {
                p.push([
                    i as f64 + 0.5 + r.random_range(-0.3..0.3),
                    j as f64 + 0.5 + r.random_range(-0.3..0.3),
                ]);
            }
        }
        p
    }

    /// A band at `deg` through `c` of half-width 1.5 cm: field 1 inside (plus noise), 0.05
    /// outside (plus noise).
    fn band_field(p: &[[f64; 2]], deg: f64, c: [f64; 2], seed: u64) -> Vec<f64> {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let t = deg.to_radians();
        p.iter()
            .map(|x| {
                let d = -t.sin() * (x[0] - c[0]) + t.cos() * (x[1] - c[1]);
                let base = if d.abs() <= 1.5 { 1.0 } else { 0.05 };
                base + r.random_range(0.0..0.1)
            })
            .collect()
    }

    #[test]
    fn a_planted_band_is_found_within_one_degree() {
        // 40 × 64 like biaxial_dense; angles off the 1° grid too.
        let p = cloud(40.0, 64.0, 1);
        for (k, deg) in [38.0, 41.5, 57.3, 128.0, 140.6].into_iter().enumerate() {
            let c = [20.0, 32.0];
            let f = band_field(&p, deg, c, 10 + k as u64);
            let b = locate_bands(&p, &f, &BandRule::default()).expect("a band");
            assert!(
                (b.first.theta_deg - deg).abs() <= 1.0,
                "planted {deg}°, found {}°",
                b.first.theta_deg
            );
            // The centre passes through the planted point (within the band's half-width).
            assert!(b.first.distance(c) <= 1.5, "{:?}", b.first);
            // Every inside point lies in the planted band; no outside point does.
            let t = deg.to_radians();
            let dist = |x: [f64; 2]| (-t.sin() * (x[0] - c[0]) + t.cos() * (x[1] - c[1])).abs();
            assert!(b.inside.len() >= 20);
            assert!(b.inside.iter().all(|&i| dist(p[i]) <= 1.5 + 1e-12));
            assert!(b.outside.iter().all(|&i| dist(p[i]) > 1.5));
            assert!(b.outside.iter().all(|&i| b.first.distance(p[i]) > 11.0));
            assert!(b.first.score >= 4.0 * b.outside_mean(&f));
        }
    }

    #[test]
    fn a_second_band_is_found_clear_of_the_first() {
        let p = cloud(40.0, 64.0, 2);
        let f1 = band_field(&p, 40.0, [20.0, 20.0], 3);
        let f2 = band_field(&p, 130.0, [20.0, 46.0], 4);
        // The first band is stronger.
        let f: Vec<f64> = f1.iter().zip(&f2).map(|(a, b)| a.max(0.8 * b)).collect();
        let b = locate_bands(&p, &f, &BandRule::default()).unwrap();
        assert!((b.first.theta_deg - 40.0).abs() <= 1.0, "{:?}", b.first);
        let s = b.second.expect("second band");
        assert!((s.theta_deg - 130.0).abs() <= 1.0, "{s:?}");
        assert!(s.distance([20.0, 46.0]) <= 1.5);
        assert!(
            b.outside
                .iter()
                .all(|&i| b.first.distance(p[i]) > 11.0 && s.distance(p[i]) > 11.0)
        );
    }

    #[test]
    fn too_few_points_locate_nothing() {
        let p = cloud(4.0, 3.0, 5);
        let f = vec![1.0; p.len()];
        assert!(locate_bands(&p, &f, &BandRule::default()).is_none());
        assert!(crack_line(&[[1.0, 1.0], [2.0, 1.0]], 0.0, 4.0, &CrackRule::default()).is_none());
    }

    /// Broken-bond midpoints of a crack from the notch at x = 40 leftwards: horizontal at
    /// y = 32 for x ∈ [26, 40], then branching (two arms y = 32 ± (26 − x)/2) to x = 10; times
    /// increasing leftwards.
    fn crack() -> (Vec<[f64; 2]>, Vec<f64>) {
        let mut r = ChaCha8Rng::seed_from_u64(7);
        let (mut m, mut t) = (Vec::new(), Vec::new());
        let mut x = 40.0;
        while x >= 10.0 {
            let j = r.random_range(-0.1..0.1);
            if x >= 26.0 {
                m.push([x, 32.0 + j]);
                t.push(40.0 - x);
            } else {
                m.push([x, 32.0 + 0.5 * (26.0 - x) + j]);
                m.push([x, 32.0 - 0.5 * (26.0 - x) + j]);
                t.push(40.0 - x);
                t.push(40.0 - x);
            }
            x -= 0.5;
        }
        (m, t)
    }

    #[test]
    fn a_planted_crack_line_is_found() {
        let (m, t) = crack();
        let c = crack_line(&m, 20.0, 39.0, &CrackRule::default()).expect("a line");
        // In the straight part, at least a window clear of the branching point.
        assert!(c.x0 >= 28.0 && c.x0 <= 39.0, "{c:?}");
        assert!(c.spread <= 0.2, "{c:?}");
        assert!((c.y_c - 32.0).abs() <= 0.1, "{c:?}");
        assert!(c.bonds >= 3);
        // Outputs 1 apart in time; the tip (x = 40 − t) passes x0 − 10 at t = x0 − 30 + 10.
        let x: Vec<f64> = m.iter().map(|p| p[0]).collect();
        let times: Vec<f64> = (0..40).map(|k| k as f64).collect();
        let o = output_after_tip(&times, &t, &x, c.x0, 10.0).expect("passes");
        assert!(crack_tip(&t, &x, times[o]) <= c.x0 - 10.0);
        assert!(o == 0 || crack_tip(&t, &x, times[o - 1]) > c.x0 - 10.0);
        assert_eq!(o as f64, (50.0 - c.x0).ceil());
        assert!(output_after_tip(&times, &t, &x, c.x0, 40.0).is_none());
        assert_eq!(crack_tip(&t, &x, -1.0), f64::INFINITY);
    }
}
