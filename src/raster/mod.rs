//! Coverage (the top-left fill rule on the snapped grid), the ideal f64 renderer and the
//! fixed-point reference rasterizer.

pub mod coverage;
