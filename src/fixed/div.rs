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

    /// `1/x` as `(raw, inexact)` when the checked [`RecipUnit::recip`] would return it
    /// without a special case or saturation, nothing counted; `None` otherwise (then call
    /// `recip`). The same quotient and tie rules as [`div_round`], in i64 (2^e ≤ 2^61 and
    /// |x| < 2^62, so neither the negations nor twice the remainder overflow).
    #[inline(always)]
    pub fn recip_try(&self, x: i64) -> Option<(i64, bool)> {
        if x == 0 || self.e > 61 || x.unsigned_abs() >= 1u64 << 62 {
            return None;
        }
        let (n, d) = if x < 0 {
            (-(1i64 << self.e), -x)
        } else {
            (1i64 << self.e, x)
        };
        let q = n.div_euclid(d);
        let rem = n.rem_euclid(d);
        let twice = 2 * rem;
        let up = match self.out.r {
            Rounding::Truncate => false,
            Rounding::HalfUp => twice >= d,
            Rounding::HalfEven => twice > d || (twice == d && q & 1 != 0),
        };
        let v = q + up as i64;
        if v > self.out.fmt.max_raw() || v < self.out.fmt.min_raw() {
            return None;
        }
        Some((v, rem != 0))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `recip_try` agrees with `recip` (value and inexact count) wherever it answers, and
    /// declines only where `recip` saturates.
    #[test]
    fn recip_try_matches_recip() {
        let cases = [
            ((false, 2, 16), (false, 2, 16)),
            ((true, 3, 12), (true, 4, 14)),
            ((false, 2, 20), (false, 1, 24)),
        ];
        for (i, o) in cases {
            let inp = Format::new(i.0, i.1, i.2).unwrap();
            let out = Format::new(o.0, o.1, o.2).unwrap();
            for r in [Rounding::Truncate, Rounding::HalfUp, Rounding::HalfEven] {
                let mut u = RecipUnit::new(inp, out, r, Overflow::Saturate).unwrap();
                let (lo, hi) = (inp.min_raw(), inp.max_raw());
                let step = ((hi - lo) / 200_000).max(1);
                let mut x = lo;
                while x <= hi {
                    let before = u.counters();
                    let want = u.recip(x).unwrap();
                    let c = u.counters();
                    match u.recip_try(x) {
                        Some((v, inexact)) => {
                            assert_eq!(v, want, "{inp}->{out} {r:?} x={x}");
                            assert_eq!(c.saturations, before.saturations);
                            assert_eq!(inexact as u64, c.inexact - before.inexact);
                        }
                        None => assert!(c.saturations > before.saturations, "declined {x}"),
                    }
                    x += step;
                }
            }
        }
    }
}
