use micro_dem::geometry::{Polygon, Vec2, overlap_detailed};
fn main() {
    let a = Polygon::regular(6, Vec2::zeros(), 1.0, 0.0).unwrap();
    let h = 3f64.sqrt() / 2.0;
    for depth in [1e-9, 1e-6, 1e-3] {
        let t = Polygon::new(vec![
            Vec2::new(0.0, h - depth),
            Vec2::new(0.5, h + 1.0),
            Vec2::new(-0.5, h + 1.0),
        ])
        .unwrap();
        let d = overlap_detailed(a.vertices(), t.vertices()).unwrap();
        println!("{depth}: {:?} verts {:?}", d, t.vertices());
        println!("hex {:?}", a.vertices());
    }
}
