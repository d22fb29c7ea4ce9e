//! Image comparison (NMSE, PSNR, max error, differing pixels, heat-map) and image I/O.

pub mod compare;
pub mod image;

pub use self::compare::{
    compare, diff_heatmap, nmse, CompareError, Comparison, ComparisonJson, Verdict,
};
pub use self::image::{Image, ImageError};
