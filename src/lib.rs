//! shadesim: a cycle-level simulator of a hardware Gouraud/Phong shading unit.
//!
//! Module map (see docs/ARCHITECTURE.md):
//! - [`fixed`]: run-time fixed-point formats and hardware arithmetic primitives.
//! - [`scene`]: meshes, loaders, procedural objects, scene files, camera, screen-space setup.
//! - [`shade`]: the lighting model and the shading methods' shared definitions.
//! - [`raster`]: coverage (fill rule), the ideal (f64) renderer and the fixed-point reference.
//! - [`metrics`]: image comparison (NMSE, PSNR, heat-map) and image I/O.
//! - [`util`]: atomic file output and other small helpers.

pub mod bench;
pub mod device;
pub mod fixed;
pub mod hw;
pub mod metrics;
pub mod raster;
pub mod rtl;
pub mod scene;
pub mod shade;
pub mod stress;
pub mod util;
pub mod vectors;
