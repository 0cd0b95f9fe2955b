//! Helpers shared by the geometry integration tests.

use micro_dem::geometry::{Polygon, Vec2};
use rand::{Rng, RngExt};

/// A random convex polygon with `n` vertices: points at sorted random angles on the unit circle
/// under a random affine map (so shapes range from regular to skinny).
pub fn random_convex<R: Rng>(rng: &mut R, n: usize, center: Vec2, size: f64) -> Polygon {
    loop {
        let mut t: Vec<f64> = (0..n)
            .map(|_| rng.random::<f64>() * std::f64::consts::TAU)
            .collect();
        t.sort_by(f64::total_cmp);
        let sx = size * (0.3 + rng.random::<f64>());
        let sy = size * (0.3 + rng.random::<f64>());
        let sh = rng.random::<f64>() - 0.5;
        let rot = rng.random::<f64>() * std::f64::consts::TAU;
        let (s, c) = rot.sin_cos();
        let v: Vec<Vec2> = t
            .iter()
            .map(|&a| {
                let p = Vec2::new(sx * a.cos() + sh * sy * a.sin(), sy * a.sin());
                center + Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y)
            })
            .collect();
        if let Ok(p) = Polygon::new(v) {
            return p;
        }
    }
}
