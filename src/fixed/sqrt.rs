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

/// Largest `e` for which [`rsqrt_floor_seeded`] applies: 2^e fits a u64, the root is at most
/// 2^31, so (q + 1)² fits a u64 and q²·a a u128.
const RSQRT_SEED_MAX_E: u32 = 62;

/// `(q, sticky)` with `q = floor(sqrt(2^e / a))` and `sticky` = "q² · a ≠ 2^e" (the root is
/// not exact), for e ≤ [`RSQRT_SEED_MAX_E`], `a ≥ 1`: the same pair as `isqrt(floor(2^e/a))`
/// with its remainder test, since floor(sqrt(floor(y))) = floor(sqrt(y)) and q² = floor(2^e/a)
/// with no remainder exactly when q²·a = 2^e.
///
/// IEEE division and square root (correctly rounded, hence deterministic) give a seed with a
/// relative error below 2^−52, i.e. below 2^−21 absolute at q ≤ 2^31, so its floor is within
/// one of q: one conditional step each way fixes it, with exact integer comparisons. The
/// loops after them never iterate on that argument; they keep the result exact regardless.
#[inline(always)]
fn rsqrt_floor_seeded(e: u32, a: u64) -> (u64, bool) {
    let n = 1u64 << e;
    let sq_a = |q: u64| (q * q) as u128 * a as u128;
    let mut q = ((n as f64) / (a as f64)).sqrt() as u64;
    q -= (sq_a(q) > n as u128) as u64;
    q += (sq_a(q + 1) <= n as u128) as u64;
    while q > 0 && sq_a(q) > n as u128 {
        q -= 1;
    }
    while sq_a(q + 1) <= n as u128 {
        q += 1;
    }
    (q, sq_a(q) != n as u128)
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

    /// `sqrt(x)` as `(raw, inexact)` when the checked [`SqrtUnit::sqrt`] would return it
    /// without a special case or saturation, nothing counted; `None` otherwise (then call
    /// `sqrt`). Takes radicands `M < 2^62`: an IEEE f64 seed (correctly rounded, so
    /// deterministic) is within one of `floor(sqrt(M))` there, and exact integer comparisons
    /// fix it up.
    #[inline(always)]
    pub fn sqrt_try(&self, x: i64) -> Option<(i64, bool)> {
        if x < 0 {
            return None;
        }
        let a = x as u64;
        let (m, exact_m) = if self.e2 >= 0 {
            let e2 = self.e2 as u32;
            if e2 >= 62 || a >= (1u64 << 62) >> e2 {
                return None;
            }
            (a << e2, true)
        } else {
            let s = (-self.e2) as u32;
            if s >= 64 {
                (0, a == 0)
            } else {
                (a >> s, a & ((1u64 << s) - 1) == 0)
            }
        };
        if m >= 1u64 << 62 {
            return None;
        }
        // q ≤ 2^31, so (q + 1)² fits a u64.
        let mut q = (m as f64).sqrt() as u64;
        q -= (q * q > m) as u64;
        q += ((q + 1) * (q + 1) <= m) as u64;
        while q * q > m {
            q -= 1;
        }
        while (q + 1) * (q + 1) <= m {
            q += 1;
        }
        let sticky = !(exact_m && q * q == m);
        let q = q as i64;
        let up = match self.out.r {
            Rounding::Truncate => false,
            Rounding::HalfUp => q & 1 != 0,
            Rounding::HalfEven => q & 1 != 0 && (sticky || q & 2 != 0),
        };
        let v = (q >> 1) + up as i64;
        if v > self.out.fmt.max_raw() || v < self.out.fmt.min_raw() {
            return None;
        }
        Some((v, sticky || q & 1 != 0))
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
        let (q, sticky) = if self.e <= RSQRT_SEED_MAX_E {
            let (q, sticky) = rsqrt_floor_seeded(self.e, x as u64);
            (q as u128, sticky)
        } else {
            let m = n / a;
            let exact_m = n.is_multiple_of(a);
            let q = isqrt_u128(m);
            (q, !(exact_m && q * q == m))
        };
        let v = round_shift_sticky(q as i128, 1, sticky, self.out.r);
        self.out.finish_rounded(v, sticky || q & 1 != 0)
    }

    /// `1/sqrt(x)` as `(raw, inexact)` when the checked [`RsqrtUnit::rsqrt`] would return it
    /// without a special case or saturation, nothing counted; `None` otherwise.
    #[inline(always)]
    pub fn rsqrt_try(&self, x: i64) -> Option<(i64, bool)> {
        if x <= 0 || self.e > RSQRT_SEED_MAX_E {
            return None;
        }
        let (q, sticky) = rsqrt_floor_seeded(self.e, x as u64);
        // q ≤ 2^31: the guard-bit rounding of `round_shift_sticky` in i64.
        let q = q as i64;
        let up = match self.out.r {
            Rounding::Truncate => false,
            Rounding::HalfUp => q & 1 != 0,
            Rounding::HalfEven => q & 1 != 0 && (sticky || q & 2 != 0),
        };
        let v = (q >> 1) + up as i64;
        if v > self.out.fmt.max_raw() || v < self.out.fmt.min_raw() {
            return None;
        }
        Some((v, sticky || q & 1 != 0))
    }

    /// The unit's constants for fused kernels (`None` where the seeded path does not apply).
    pub fn fast_op(&self) -> Option<RsqrtFast> {
        (self.e <= RSQRT_SEED_MAX_E).then_some(RsqrtFast {
            e: self.e,
            lo: self.out.fmt.min_raw(),
            hi: self.out.fmt.max_raw(),
            r: self.out.r,
        })
    }
}
unit_common!(RsqrtUnit);

/// [`RsqrtUnit::rsqrt`]'s seeded path for fused kernels.
#[derive(Clone, Copy, Debug)]
pub struct RsqrtFast {
    e: u32,
    lo: i64,
    hi: i64,
    r: Rounding,
}

impl RsqrtFast {
    /// `1/sqrt(x)` as the unit computes it, counting a rounding event into `inexact`; clears
    /// `ok` where the unit would take a special case (x ≤ 0) or saturate.
    #[inline(always)]
    pub fn apply(&self, x: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        *ok &= x > 0;
        let (q, sticky) = rsqrt_floor_seeded(self.e, x.max(1) as u64);
        let q = q as i64;
        let up = match self.r {
            Rounding::Truncate => false,
            Rounding::HalfUp => q & 1 != 0,
            Rounding::HalfEven => q & 1 != 0 && (sticky || q & 2 != 0),
        };
        let v = (q >> 1) + up as i64;
        *ok &= (v.wrapping_sub(self.lo) as u64) <= (self.hi.wrapping_sub(self.lo) as u64);
        *inexact += (sticky || q & 1 != 0) as u64;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sqrt_try` agrees with `sqrt` (value and inexact count) wherever it answers, and
    /// answers for every in-range input of formats whose radicand fits.
    #[test]
    fn sqrt_try_matches_sqrt() {
        let cases = [
            ((false, 3, 16), (false, 2, 16)),
            ((false, 3, 10), (false, 2, 12)),
            ((true, 4, 8), (false, 3, 6)),
            ((false, 3, 24), (false, 2, 8)),
        ];
        for (i, o) in cases {
            let inp = Format::new(i.0, i.1, i.2).unwrap();
            let out = Format::new(o.0, o.1, o.2).unwrap();
            for r in [Rounding::Truncate, Rounding::HalfUp, Rounding::HalfEven] {
                let mut u = SqrtUnit::new(inp, out, r, Overflow::Saturate).unwrap();
                let (lo, hi) = (inp.min_raw(), inp.max_raw());
                let step = ((hi - lo) / 200_000).max(1);
                let mut x = lo;
                while x <= hi {
                    let before = u.counters();
                    let want = u.sqrt(x).unwrap();
                    let c = u.counters();
                    match u.sqrt_try(x) {
                        Some((v, inexact)) => {
                            assert_eq!(v, want, "{inp}->{out} {r:?} x={x}");
                            assert_eq!(c.saturations, before.saturations);
                            assert_eq!(inexact as u64, c.inexact - before.inexact);
                        }
                        None => {
                            assert!(x < 0 || c.saturations > before.saturations, "declined {x}")
                        }
                    }
                    x += step;
                }
            }
        }
    }
}
