//! shadesim: a cycle-level simulator of a hardware Gouraud/Phong shading unit.
//!
//! Module map (see docs/ARCHITECTURE.md):
//! - [`fixed`]: run-time fixed-point formats and hardware arithmetic primitives.
//! - [`hw`]: device files: the functional and timing sections.
//! - [`scene`]: meshes, loaders, procedural objects, scene files, camera, screen-space setup.
//! - [`geom`]: triangle geometry on the snapped grid (area, top-left rule, pixel bounds).
//! - [`shade`]: the lighting model and the shading methods' shared definitions.
//! - [`raster`]: coverage (fill rule), the ideal (f64) renderer and the fixed-point reference.
//! - [`device`]: the cycle-level structural model of the shading unit.
//! - [`vectors`]: golden vectors for RTL testbenches.
//! - [`bench`]: run time against error, sweeps, the thesis's claims.
//! - [`stress`]: the numerical stress suite.
//! - [`metrics`]: image comparison (NMSE, PSNR, heat-map) and image I/O.
//! - [`util`]: atomic file output, the one FNV-1a, seeded generator and CPU-model reader.

pub mod bench;
pub mod device;
pub mod fixed;
pub mod geom;
pub mod hw;
pub mod metrics;
pub mod raster;
pub mod rtl;
pub mod scene;
pub mod shade;
pub mod stress;
pub mod util;
pub mod vectors;
