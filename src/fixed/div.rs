//! Reciprocal and divider, correctly rounded for any run-time formats by exact integer
//! division with a remainder test.

use super::counters::Counters;
use super::format::{Format, FormatError, Overflow, Rounding};
use super::ops::unit_common;
use super::round::{div_round, OutStage, OverflowError};

/// Largest numerator or denominator width the exact i128 division allows.
const MAX_BITS: u32 = 126;

/// Reciprocal unit `1/x: inp → out`.
///
/// x = 0 and inputs so small that 1/x exceeds the output range saturate to the output
/// maximum (for x = 0 whatever the format's sign) or minimum (negative x), counted, or error
/// per the policy.
#[derive(Clone, Debug)]
pub struct RecipUnit {
    inp: Format,
    /// raw = round(2^e / a), e = out.frac + inp.frac.
    e: u32,
    out: OutStage,
}

impl RecipUnit {
    /// Builds the unit; rejects formats for which 2^(out.frac + inp.frac) exceeds 2^125.
    pub fn new(
        inp: Format,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<RecipUnit, FormatError> {
        let e = out.frac() + inp.frac();
        if e > MAX_BITS - 1 {
            return Err(FormatError::Unit {
                unit: "recip",
                detail: format!(
                    "{inp} -> {out} needs a 2^{e} dividend; at most 2^125 is supported"
                ),
            });
        }
        Ok(RecipUnit {
            inp,
            e,
            out: OutStage::new("recip", out, r, o),
        })
    }

    /// Input format.
    pub fn in_format(&self) -> Format {
        self.inp
    }

    /// Correctly rounded `1/x`.
    #[inline]
    pub fn recip(&mut self, x: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        if x == 0 {
            return self.out.special(f64::INFINITY, self.out.fmt.max_raw());
        }
        let (q, inexact) = div_round(1i128 << self.e, x as i128, self.out.r);
        self.out.finish_rounded(q, inexact)
    }
}
unit_common!(RecipUnit);

/// Divider `x / y: (a, b) → out`.
///
/// y = 0 saturates to the output maximum when x ≥ 0 and the minimum when x < 0, counted, or
/// errors per the policy; quotients beyond the range saturate as usual.
#[derive(Clone, Debug)]
pub struct DivUnit {
    a: Format,
    b: Format,
    /// raw = round(x·2^k / y) with k = out.frac + b.frac − a.frac; a negative k scales y.
    k: i32,
    out: OutStage,
}

impl DivUnit {
    /// Builds the unit; rejects formats whose scaled operands exceed 126 bits.
    pub fn new(
        a: Format,
        b: Format,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<DivUnit, FormatError> {
        let k = out.frac() as i32 + b.frac() as i32 - a.frac() as i32;
        let nb = a.width() as i32 + k.max(0);
        let db = b.width() as i32 + (-k).max(0);
        if nb > MAX_BITS as i32 || db > MAX_BITS as i32 {
            return Err(FormatError::Unit {
                unit: "div",
                detail: format!(
                    "{a} / {b} -> {out} needs {}-bit operands; at most 126 bits are supported",
                    nb.max(db)
                ),
            });
        }
        Ok(DivUnit {
            a,
            b,
            k,
            out: OutStage::new("div", out, r, o),
        })
    }

    /// Input formats.
    pub fn in_formats(&self) -> (Format, Format) {
        (self.a, self.b)
    }

    /// Correctly rounded `x / y`.
    #[inline]
    pub fn div(&mut self, x: i64, y: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.a.contains(x) && self.b.contains(y));
        if y == 0 {
            let (v, raw) = if x >= 0 {
                (f64::INFINITY, self.out.fmt.max_raw())
            } else {
                (f64::NEG_INFINITY, self.out.fmt.min_raw())
            };
            return self.out.special(v, raw);
        }
        let (n, d) = if self.k >= 0 {
            ((x as i128) << self.k, y as i128)
        } else {
            (x as i128, (y as i128) << (-self.k))
        };
        let (q, inexact) = div_round(n, d, self.out.r);
        self.out.finish_rounded(q, inexact)
    }
}
unit_common!(DivUnit);
