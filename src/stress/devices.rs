//! The shipped device files, embedded so that `shadesim stress` runs on every one of them
//! wherever the binary is.

use crate::hw::{DeviceFile, HwError};

/// (file name, text) of every shipped device file.
pub const SHIPPED: &[(&str, &str)] = &[
    ("hw/baseline.json", include_str!("../../hw/baseline.json")),
    ("hw/iterative.json", include_str!("../../hw/iterative.json")),
    ("hw/midline4.json", include_str!("../../hw/midline4.json")),
    ("hw/parallel4.json", include_str!("../../hw/parallel4.json")),
    ("hw/pipelined.json", include_str!("../../hw/pipelined.json")),
];

/// Parses every shipped device file.
pub fn shipped() -> Result<Vec<DeviceFile>, HwError> {
    SHIPPED
        .iter()
        .map(|(p, t)| DeviceFile::parse(t, p))
        .collect()
}
