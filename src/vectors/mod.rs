//! Golden vectors (SPEC §7, docs/vectors.md): per-unit and whole-device stimulus and expected
//! response streams as `$readmemh` hex, cycle stamps in files of their own, a manifest, and a
//! check that regenerates a set and reports the first differing word.
//!
//! Scene-driven streams come from the cycle-level device through its probe interface
//! ([`crate::device::Probe::transfer`]); unit-level corner-case and seeded constrained-random
//! streams drive the shared fixed-point kernels directly (no cycles).

pub mod check;
pub mod gen;
pub mod layout;
pub mod units;

use serde::{Deserialize, Serialize};

pub use check::{check, CheckOutcome, Difference};
pub use gen::{generate_scene, regenerate, SceneSpec};
pub use units::generate_units;

/// Schema version of `manifest.json`.
pub const SCHEMA_VERSION: u32 = 1;
/// Exit code of `vectors check`: every set equal.
pub const EXIT_EQUAL: i32 = 0;
/// Exit code: a usage, input or I/O error.
pub const EXIT_ERROR: i32 = 2;
/// Exit code: a value differs (or a file is missing or extra).
pub const EXIT_VALUE: i32 = 3;
/// Exit code: values are equal but a cycle stamp or cycle count differs.
pub const EXIT_TIMING: i32 = 4;
/// The checksum algorithm, as named in manifests.
pub const CHECKSUM: &str = "FNV-1a 64 over the file's bytes, 16 lower-case hex digits";

/// Why generating or checking vectors failed.
#[derive(Debug, thiserror::Error)]
pub enum VectorError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A manifest or device file is malformed.
    #[error("{path}: {msg}")]
    Bad {
        /// The file.
        path: String,
        /// What is wrong.
        msg: String,
    },
    /// A value does not fit its field.
    #[error("stream {stream}: field {field} value {value} does not fit {width} bits")]
    FieldRange {
        /// Stream.
        stream: String,
        /// Field.
        field: String,
        /// Value.
        value: i128,
        /// Field width.
        width: u32,
    },
    /// The device run failed.
    #[error("device run failed: {0}")]
    Device(#[from] crate::device::DeviceError),
    /// A kernel overflowed under the `error` policy.
    #[error("kernel overflow: {0}")]
    Overflow(#[from] crate::fixed::OverflowError),
    /// The scene could not be loaded.
    #[error("scene: {0}")]
    Scene(String),
}

pub use crate::util::{fnv1a64, SplitMix64};

/// One stream of a set, as listed in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamInfo {
    /// `unit.port`.
    pub name: String,
    /// Values file.
    pub file: String,
    /// Cycle-stamp file (scene-driven streams), one hex cycle per line.
    pub cycles_file: Option<String>,
    /// Words (lines).
    pub words: u64,
    /// The word layout.
    pub layout: layout::Layout,
}

/// One file of a set with its checksum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInfo {
    /// File name inside the set.
    pub file: String,
    /// `values`, `timing` or `header`.
    pub kind: String,
    /// Lines.
    pub lines: u64,
    /// FNV-1a 64 (see `checksum_algorithm`).
    pub checksum: String,
}

/// `manifest.json` of a set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// `scene` (device-driven) or `units` (kernel-driven corner and random cases).
    pub kind: String,
    /// The tool that wrote it.
    pub generator: String,
    /// Scene (built-in name or file), also the source of per-frame constants for `units`.
    pub scene: String,
    /// Image size.
    pub size: [u32; 2],
    /// Shading configuration (scene sets).
    pub method: Option<crate::shade::ShadeConfig>,
    /// Its label, e.g. `phong+znorm`.
    pub method_label: String,
    /// RNG seed (unit sets).
    pub seed: Option<u64>,
    /// The embedded device file (always `device.json`).
    pub device_file: String,
    /// The device's name.
    pub device_name: String,
    /// Where the device file was taken from when generated.
    pub device_source: String,
    /// The functional section (formats, rounding, …) the vectors were made with.
    pub functional: crate::hw::Functional,
    /// The device's cycle count for the scene (scene sets).
    pub cycles: Option<u64>,
    /// Triangles in and fragments tested.
    pub triangles: u64,
    /// Fragments (scene sets) or unit-level cases.
    pub fragments: u64,
    /// [`CHECKSUM`].
    pub checksum_algorithm: String,
    /// Streams.
    pub streams: Vec<StreamInfo>,
    /// Every file with its checksum.
    pub files: Vec<FileInfo>,
}

/// Writes `text` to `dir/name` atomically and returns its manifest entry.
pub(crate) fn write_file(
    dir: &std::path::Path,
    name: &str,
    kind: &str,
    text: &str,
) -> Result<FileInfo, VectorError> {
    let p = dir.join(name);
    crate::util::write_atomic(&p, text.as_bytes()).map_err(|source| VectorError::Io {
        path: p.display().to_string(),
        source,
    })?;
    Ok(FileInfo {
        file: name.to_string(),
        kind: kind.to_string(),
        lines: text.lines().count() as u64,
        checksum: format!("{:016x}", fnv1a64(text.as_bytes())),
    })
}
