//! Square root and reciprocal square root, correctly rounded for any run-time formats.
//!
//! Both reduce to `Q = floor(sqrt(M))` of one integer `M` that carries one guard bit, plus a
//! sticky bit "the root was not exact"; [`round_shift_sticky`] then rounds `Q` by one bit.
//! One guard bit and a sticky bit decide every rounding mode exactly.

use super::counters::Counters;
use super::format::{Format, FormatError, Overflow, Rounding};
use super::ops::unit_common;
use super::round::{round_shift_sticky, OutStage, OverflowError};

/// Largest `M` the units allow: `isqrt` works on `u128` and squares `Q < 2^64`.
const MAX_M_BITS: u32 = 126;

/// `floor(sqrt(m))`, exact: an IEEE f64 seed, one integer Newton step, then ±1 fix-ups
/// with exact integer comparisons.
#[inline]
pub fn isqrt_u128(m: u128) -> u128 {
    if m < 2 {
        return m;
    }
    // sqrt is correctly rounded in IEEE 754, so the seed is deterministic.
    let mut q = (m as f64).sqrt() as u128;
    if m >> 100 != 0 && q != 0 {
        // The seed's relative error is ~2^-53; one Newton step makes it a few units at most.
        q = (q + m / q) / 2;
    }
    while q * q > m {
        q -= 1;
    }
    while (q + 1) * (q + 1) <= m {
        q += 1;
    }
    q
}

/// Square-root unit `sqrt(x): inp → out`.
///
/// Negative inputs saturate to 0 (counted) or error, per the overflow policy.
#[derive(Clone, Debug)]
pub struct SqrtUnit {
    inp: Format,
    /// `M = a · 2^e2`, e2 = 2·out.frac − inp.frac + 2 (may be negative: a right shift).
    e2: i32,
    out: OutStage,
}

impl SqrtUnit {
    /// Builds the unit; rejects formats for which `M` would exceed 126 bits.
    pub fn new(
        inp: Format,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<SqrtUnit, FormatError> {
        let e2 = 2 * out.frac() as i32 - inp.frac() as i32 + 2;
        let bits = inp.width() as i32 + e2.max(0);
        if bits > MAX_M_BITS as i32 {
            return Err(FormatError::Unit {
                unit: "sqrt",
                detail: format!(
                    "{inp} -> {out} needs a {bits}-bit radicand; at most 126 bits are supported"
                ),
            });
        }
        Ok(SqrtUnit {
            inp,
            e2,
            out: OutStage::new("sqrt", out, r, o),
        })
    }

    /// Input format.
    pub fn in_format(&self) -> Format {
        self.inp
    }

    /// Correctly rounded `sqrt(x)`.
    #[inline]
    pub fn sqrt(&mut self, x: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        if x < 0 {
            return self.out.special(self.inp.to_f64(x), 0);
        }
        let a = x as u128;
        let (m, exact_m) = if self.e2 >= 0 {
            (a << self.e2, true)
        } else {
            let s = (-self.e2) as u32;
            if s >= 128 {
                (0, a == 0)
            } else {
                (a >> s, a & ((1u128 << s) - 1) == 0)
            }
        };
        let q = isqrt_u128(m);
        let sticky = !(exact_m && q * q == m);
        let v = round_shift_sticky(q as i128, 1, sticky, self.out.r);
        self.out.finish_rounded(v, sticky || q & 1 != 0)
    }
}
unit_common!(SqrtUnit);

/// Reciprocal-square-root unit `1/sqrt(x): inp → out`.
///
/// 0 and inputs so small that 1/sqrt(x) exceeds the output range saturate to the output
/// maximum; negative inputs saturate to 0; both are counted (or error, per the policy).
#[derive(Clone, Debug)]
pub struct RsqrtUnit {
    inp: Format,
    /// `M = floor(2^e / a)`, e = 2·out.frac + inp.frac + 2.
    e: u32,
    out: OutStage,
}

impl RsqrtUnit {
    /// Builds the unit; rejects formats for which `2^e` would exceed 126 bits.
    pub fn new(
        inp: Format,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<RsqrtUnit, FormatError> {
        let e = 2 * out.frac() + inp.frac() + 2;
        if e > MAX_M_BITS {
            return Err(FormatError::Unit {
                unit: "rsqrt",
                detail: format!(
                    "{inp} -> {out} needs a 2^{e} dividend; at most 2^126 is supported"
                ),
            });
        }
        Ok(RsqrtUnit {
            inp,
            e,
            out: OutStage::new("rsqrt", out, r, o),
        })
    }

    /// Input format.
    pub fn in_format(&self) -> Format {
        self.inp
    }

    /// Correctly rounded `1/sqrt(x)`.
    #[inline]
    pub fn rsqrt(&mut self, x: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        if x <= 0 {
            return if x == 0 {
                self.out.special(f64::INFINITY, self.out.fmt.max_raw())
            } else {
                self.out.special(f64::NAN, 0)
            };
        }
        let a = x as u128;
        let n = 1u128 << self.e;
        let m = n / a;
        let exact_m = n.is_multiple_of(a);
        let q = isqrt_u128(m);
        let sticky = !(exact_m && q * q == m);
        let v = round_shift_sticky(q as i128, 1, sticky, self.out.r);
        self.out.finish_rounded(v, sticky || q & 1 != 0)
    }
}
unit_common!(RsqrtUnit);
