//! Device files (`hw/*.json`): a functional section that both the reference and the device
//! read (anything that can change a pixel) and a timing section that only the device reads.
//!
//! Every struct denies unknown fields, so a misspelt field is an error naming it rather than a
//! silently ignored setting that would quietly ruin a sweep. Fields are documented in
//! docs/hw.md.

pub mod timing;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::fixed::{Format, Overflow, Rounding};
pub use timing::Timing;

/// Why a device file was refused.
#[derive(Debug, thiserror::Error)]
pub enum HwError {
    /// The file could not be read.
    #[error("{path}: cannot read the device file: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's reason (kept as text so the message says it once).
        reason: String,
    },
    /// The JSON is malformed or has an unknown, missing or mistyped field.
    #[error("{path}: {msg}")]
    Parse {
        /// The file.
        path: String,
        /// serde's description, which names the field and position.
        msg: String,
    },
    /// A field has a value outside its allowed range.
    #[error("{path}: field `{field}` {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// Dotted path of the field.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
}

/// A whole device file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceFile {
    /// Short name used in reports.
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// What can change a pixel: read by the reference and the device.
    pub functional: Functional,
    /// What changes only cycles: read by the device alone.
    pub timing: Timing,
}

/// Number formats of the datapaths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Formats {
    /// Vertex and interpolated normal components, light and half vectors.
    pub normal: Format,
    /// Dot products N·L, N·H, V·R and the classifier's dot products.
    pub dot: Format,
    /// Squared length of an interpolated normal (input of the rsqrt unit).
    pub len2: Format,
    /// Output of the reciprocal square root (1/|N|).
    pub rsqrt: Format,
    /// Output of the power unit, x^n.
    pub pow: Format,
    /// Vertex colours and interpolated intensities, per channel.
    pub color: Format,
    /// Lighting accumulator, per channel, before the clamp to 255.
    pub accum: Format,
    /// Screen-space depth.
    pub depth: Format,
    /// The z-recurrence's z_k values (in [0, 2]).
    pub znorm_z: Format,
    /// Reciprocals 1/z_k of the z-recurrence.
    pub znorm_recip: Format,
    /// The z-recurrence's in-piece lerp parameter u ∈ [0, 1).
    pub znorm_u: Format,
}

/// Rounding mode at each rounding point of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roundings {
    /// f64 → fixed conversion of vertex normals, depth, light vectors, material products.
    pub input: Rounding,
    /// Setup: plane gradients and start values (the divisions by the area).
    pub setup: Rounding,
    /// The one rounding of an interpolated attribute into its consumer's format.
    pub interp: Rounding,
    /// Normaliser: rsqrt, the scaling of components, the z-recurrence.
    pub normalize: Rounding,
    /// Lighting: dot products, pow, products with the light intensities.
    pub lighting: Rounding,
    /// Final colour to 8 bits.
    pub output: Rounding,
}

/// Which power unit computes x^n.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PowConfig {
    /// Correctly rounded x^n (a reference; costly in hardware).
    Exact,
    /// Square-and-multiply for integer n.
    SquareMultiply,
    /// Table of 2^table_bits entries with linear interpolation.
    Table {
        /// log2 of the table size.
        table_bits: u32,
    },
}

/// The z-recurrence (M3) parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Znorm {
    /// Target error of the specular term in output LSBs; ε = target_lsb / (n·ks·max Ii).
    pub target_lsb: f64,
    /// Spans with cos ψ below this fall back to exact per-pixel normalisation.
    pub fallback_cos: f64,
}

/// Thresholds of the adaptive Gouraud/Phong classifier (M2), in dot-product units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Classifier {
    /// Curvature test: |N_A·N − N_B·N| ≤ μ.
    pub mu: f64,
    /// Specular test: |N_A·H − N_B·H| ≤ q.
    pub q: f64,
    /// Diffuse test: |N_A·L − N_B·L| ≤ ρ.
    pub rho: f64,
}

/// Everything that can change a pixel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Functional {
    /// Fraction bits of the snapped vertex coordinates (1..=8).
    pub subpixel_bits: u32,
    /// Largest |x| or |y| in pixels a vertex may have; larger triangles are clipped.
    pub guard_band_px: i64,
    /// Extra fraction bits of plane gradients and start values beyond the attribute's own.
    pub gradient_extra_bits: u32,
    /// Number formats.
    pub formats: Formats,
    /// Rounding at each point.
    pub rounding: Roundings,
    /// What every unit does on overflow.
    pub overflow: Overflow,
    /// The power unit.
    pub pow: PowConfig,
    /// Skip the specular path where it provably rounds to zero (bit-exact-safe).
    pub specular_skip: bool,
    /// The z-recurrence.
    pub znorm: Znorm,
    /// The M2 classifier's thresholds.
    pub classifier: Classifier,
}

fn fmt(s: &str) -> Format {
    s.parse().expect("built-in format strings are valid")
}

impl Default for Functional {
    fn default() -> Self {
        Functional {
            subpixel_bits: 4,
            guard_band_px: 16384,
            gradient_extra_bits: 16,
            formats: Formats {
                normal: fmt("s1.16"),
                dot: fmt("s1.16"),
                len2: fmt("u2.16"),
                rsqrt: fmt("u4.16"),
                pow: fmt("u1.16"),
                color: fmt("u8.8"),
                accum: fmt("u10.8"),
                depth: fmt("u0.24"),
                znorm_z: fmt("u2.20"),
                znorm_recip: fmt("u4.20"),
                znorm_u: fmt("u0.16"),
            },
            rounding: Roundings {
                input: Rounding::HalfEven,
                setup: Rounding::HalfEven,
                interp: Rounding::HalfEven,
                normalize: Rounding::HalfEven,
                lighting: Rounding::HalfEven,
                output: Rounding::HalfEven,
            },
            overflow: Overflow::Saturate,
            pow: PowConfig::SquareMultiply,
            specular_skip: true,
            znorm: Znorm {
                target_lsb: 1.0,
                fallback_cos: -0.5,
            },
            classifier: Classifier {
                mu: 0.25,
                q: 0.01,
                rho: 0.25,
            },
        }
    }
}

impl Functional {
    /// Checks ranges; `path` names the file in the error.
    pub fn validate(&self, path: &str) -> Result<(), HwError> {
        let bad = |field: &str, problem: String| HwError::Invalid {
            path: path.to_string(),
            field: format!("functional.{field}"),
            problem,
        };
        if !(1..=8).contains(&self.subpixel_bits) {
            return Err(bad(
                "subpixel_bits",
                format!("is {}; it must be 1 to 8", self.subpixel_bits),
            ));
        }
        if !(16..=(1 << 20)).contains(&self.guard_band_px) {
            return Err(bad(
                "guard_band_px",
                format!("is {}; it must be 16 to 1048576", self.guard_band_px),
            ));
        }
        if self.gradient_extra_bits > 24 {
            return Err(bad(
                "gradient_extra_bits",
                format!("is {}; it must be 0 to 24", self.gradient_extra_bits),
            ));
        }
        let f = &self.formats;
        let need = |name: &str, fm: Format, signed: bool, min_int: u8| {
            if fm.signed != signed || fm.int_bits < min_int {
                Err(bad(
                    &format!("formats.{name}"),
                    format!(
                        "is {fm}; it must be {} with at least {min_int} integer bit(s)",
                        if signed { "signed" } else { "unsigned" }
                    ),
                ))
            } else {
                Ok(())
            }
        };
        need("normal", f.normal, true, 1)?;
        need("dot", f.dot, true, 1)?;
        need("len2", f.len2, false, 2)?;
        need("rsqrt", f.rsqrt, false, 1)?;
        need("pow", f.pow, false, 1)?;
        need("color", f.color, false, 8)?;
        need("accum", f.accum, false, 8)?;
        need("depth", f.depth, false, 0)?;
        need("znorm_z", f.znorm_z, false, 2)?;
        need("znorm_recip", f.znorm_recip, false, 1)?;
        need("znorm_u", f.znorm_u, false, 0)?;
        if f.depth.int_bits != 0 {
            return Err(bad(
                "formats.depth",
                format!("is {}; depth must be u0.F", f.depth),
            ));
        }
        if let PowConfig::Table { table_bits } = self.pow {
            if !(2..=16).contains(&table_bits) {
                return Err(bad(
                    "pow.table_bits",
                    format!("is {table_bits}; it must be 2 to 16"),
                ));
            }
        }
        // The units whose exact arithmetic has width limits: refuse formats they cannot take
        // here, with the field's name, rather than at the first pixel.
        let unit = |field: &str, r: Result<(), crate::fixed::FormatError>| {
            r.map_err(|e| bad(&format!("formats.{field}"), format!("cannot be used: {e}")))
        };
        let rn = self.rounding.normalize;
        let o = self.overflow;
        unit(
            "rsqrt",
            crate::fixed::RsqrtUnit::new(f.len2, f.rsqrt, rn, o).map(|_| ()),
        )?;
        let zin = Format::new(false, 3, f.znorm_z.frac());
        let zin = zin.map_err(|e| bad("formats.znorm_z", format!("cannot be used: {e}")))?;
        unit(
            "znorm_z",
            crate::fixed::SqrtUnit::new(zin, f.znorm_z, rn, o).map(|_| ()),
        )?;
        unit(
            "znorm_recip",
            crate::fixed::RecipUnit::new(f.znorm_z, f.znorm_recip, rn, o).map(|_| ()),
        )?;
        if f.normal.width() >= crate::fixed::MAX_WIDTH {
            return Err(bad(
                "formats.normal",
                format!(
                    "is {}; sums of two normals need one more bit than 62 allows",
                    f.normal
                ),
            ));
        }
        if let PowConfig::Table { table_bits } = self.pow {
            if table_bits > f.dot.frac() {
                return Err(bad(
                    "pow.table_bits",
                    format!(
                        "is {table_bits}; it cannot exceed the dot format's {} fraction bits",
                        f.dot.frac()
                    ),
                ));
            }
        }
        if !(self.znorm.target_lsb > 0.0 && self.znorm.target_lsb <= 64.0) {
            return Err(bad("znorm.target_lsb", "must be in (0, 64]".into()));
        }
        if !(-1.0..=1.0).contains(&self.znorm.fallback_cos) {
            return Err(bad("znorm.fallback_cos", "must be in [-1, 1]".into()));
        }
        for (name, v) in [
            ("mu", self.classifier.mu),
            ("q", self.classifier.q),
            ("rho", self.classifier.rho),
        ] {
            if !(0.0..=2.0).contains(&v) {
                return Err(bad(
                    &format!("classifier.{name}"),
                    format!("is {v}; it must be in [0, 2]"),
                ));
            }
        }
        Ok(())
    }
}

impl DeviceFile {
    /// Reads and validates a device file.
    pub fn load(path: &Path) -> Result<DeviceFile, HwError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| HwError::Io {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        Self::parse(&text, &p)
    }

    /// Parses and validates device-file text; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<DeviceFile, HwError> {
        let dev: DeviceFile = serde_json::from_str(text).map_err(|e| HwError::Parse {
            path: path.to_string(),
            msg: e.to_string(),
        })?;
        dev.functional.validate(path)?;
        dev.timing.validate(path)?;
        Ok(dev)
    }

    /// The built-in default device (the same as hw/midline4.json), used when no file is given.
    pub fn builtin_default() -> DeviceFile {
        Self::parse(
            include_str!("../../hw/midline4.json"),
            "hw/midline4.json (built in)",
        )
        .expect("the built-in device file is valid")
    }
}
