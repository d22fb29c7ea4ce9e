//! The number formats of the device's datapath, as the device file names them.

use super::*;

/// The number formats of the device's datapath (read from the device file).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnitFormats {
    /// Normal-vector components.
    pub normal: Format,
    /// Dot products (N·L, N·H) and the lighting unit's direction inputs.
    pub dot: Format,
    /// Colours and intensities (0..255).
    pub colour: Format,
    /// Intensity accumulator before the clamp to `colour`.
    pub accum: Format,
    /// Screen-space depth.
    pub depth: Format,
    /// Power unit input (x ∈ [0, 1]).
    pub pow_in: Format,
    /// Power unit output.
    pub pow_out: Format,
    /// Square-root input.
    pub sqrt_in: Format,
    /// Square-root output.
    pub sqrt_out: Format,
    /// Reciprocal-square-root input (squared normal length).
    pub rsqrt_in: Format,
    /// Reciprocal-square-root output.
    pub rsqrt_out: Format,
    /// Reciprocal input.
    pub recip_in: Format,
    /// Reciprocal output.
    pub recip_out: Format,
    /// Divider numerator.
    pub div_num: Format,
    /// Divider denominator.
    pub div_den: Format,
    /// Divider quotient.
    pub div_out: Format,
    /// Rounding of every unit.
    pub rounding: Rounding,
    /// Overflow policy of every unit.
    pub overflow: Overflow,
}

impl Default for UnitFormats {
    fn default() -> Self {
        UnitFormats {
            normal: Format::s(1, 14),
            dot: Format::s(1, 14),
            colour: Format::u(8, 8),
            accum: Format::s(9, 8),
            depth: Format::u(0, 24),
            pow_in: Format::u(1, 15),
            pow_out: Format::u(1, 15),
            sqrt_in: Format::u(2, 14),
            sqrt_out: Format::u(2, 14),
            rsqrt_in: Format::u(2, 14),
            rsqrt_out: Format::u(2, 14),
            recip_in: Format::u(2, 14),
            recip_out: Format::u(4, 12),
            div_num: Format::s(1, 14),
            div_den: Format::u(2, 14),
            div_out: Format::s(4, 12),
            rounding: Rounding::HalfEven,
            overflow: Overflow::Saturate,
        }
    }
}

impl UnitFormats {
    /// The names [`UnitFormats::from_named`] accepts.
    pub const NAMES: [&'static str; 16] = [
        "normal",
        "dot",
        "colour",
        "accum",
        "depth",
        "pow_in",
        "pow_out",
        "sqrt_in",
        "sqrt_out",
        "rsqrt_in",
        "rsqrt_out",
        "recip_in",
        "recip_out",
        "div_num",
        "div_den",
        "div_out",
    ];

    /// Builds the formats from a device file's name → format map (missing names keep their
    /// defaults); an unknown name is an error naming it and the valid ones.
    pub fn from_named(
        formats: &BTreeMap<String, Format>,
        rounding: Rounding,
        overflow: Overflow,
    ) -> Result<UnitFormats, FormatError> {
        let mut u = UnitFormats {
            rounding,
            overflow,
            ..UnitFormats::default()
        };
        for (name, &f) in formats {
            let slot = match name.as_str() {
                "normal" => &mut u.normal,
                "dot" => &mut u.dot,
                "colour" | "color" => &mut u.colour,
                "accum" => &mut u.accum,
                "depth" => &mut u.depth,
                "pow_in" => &mut u.pow_in,
                "pow_out" => &mut u.pow_out,
                "sqrt_in" => &mut u.sqrt_in,
                "sqrt_out" => &mut u.sqrt_out,
                "rsqrt_in" => &mut u.rsqrt_in,
                "rsqrt_out" => &mut u.rsqrt_out,
                "recip_in" => &mut u.recip_in,
                "recip_out" => &mut u.recip_out,
                "div_num" => &mut u.div_num,
                "div_den" => &mut u.div_den,
                "div_out" => &mut u.div_out,
                other => {
                    return Err(FormatError::Unit {
                        unit: "formats",
                        detail: format!(
                            "unknown format name \"{other}\" (expected one of {})",
                            Self::NAMES.join(", ")
                        ),
                    })
                }
            };
            *slot = f;
        }
        Ok(u)
    }
}
