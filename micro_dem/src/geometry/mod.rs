//! Plane geometry of the particles (seed sect. 3.2–3.4): convex polygons with their exact mass
//! properties, and the exact overlap of two convex polygons, the narrow phase of the contact
//! search (sect. 3.4.1, fig. 3.6).

mod overlap;
mod polygon;

#[doc(hidden)]
pub use overlap::overlap_clipped_reference;
pub use overlap::{
    Overlap, OverlapDetail, OverlapScratch, OverlapWitness, overlap, overlap_bounded,
    overlap_detailed, overlap_detailed_with, overlap_in, overlap_with, overlap_witnessed,
};
pub use polygon::{Polygon, convex_hull, cross, perp};
pub use polygon::{
    bbox as bounding_box, centroid_of as polygon_centroid, signed_area as polygon_area,
};

/// Points and vectors of the plane (cm).
pub type Vec2 = nalgebra::Vector2<f64>;

/// The largest vertex count of a particle. Larger polygons are refused by [`Polygon::new`];
/// it sizes the fixed stack buffers of [`overlap`] (an intersection has at most
/// `2 * MAX_VERTICES` vertices), which is what keeps the narrow phase allocation-free.
pub const MAX_VERTICES: usize = 32;

/// Why a vertex list is not an admissible particle polygon.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    #[error("a polygon needs at least 3 distinct vertices (got {0})")]
    TooFewVertices(usize),
    #[error("a polygon may have at most {max} vertices after merging (got {got})")]
    TooManyVertices { got: usize, max: usize },
    #[error("vertex {0} is not a finite point")]
    NonFinite(usize),
    #[error("the polygon is degenerate (area {area:e} relative to its size {scale:e}²)")]
    Degenerate { area: f64, scale: f64 },
    #[error("the polygon is not convex (turns the wrong way at vertex {0})")]
    NotConvex(usize),
    #[error("the polygon is not simple: its boundary winds {0:.3} times")]
    NotSimple(f64),
}
