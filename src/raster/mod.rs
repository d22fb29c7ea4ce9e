//! Coverage (the top-left fill rule on the snapped grid), the ideal f64 renderer and the
//! fixed-point reference rasterizer.

pub mod coverage;
pub mod ideal;
pub mod reference;
pub mod stats;

pub use stats::{RenderStats, TriangleCounts};
