//! Adder/subtractor, multiplier, shifter, comparator and clamp, modelled as hardware blocks.
//!
//! Each checked method takes raw values already in the unit's input formats (debug-asserted),
//! forms the exact result in an i128, rounds once into the output format and applies the
//! overflow policy, counting events. The `*_fast` methods are for loops where the caller has
//! proven that nothing overflows: no counters, no range checks, rounding fixed at compile
//! time through a [`RoundMode`] type.

use std::cmp::Ordering;

use super::counters::Counters;
use super::format::{Format, FormatError, Overflow, Rounding};
use super::mode::RoundMode;
use super::round::{OutStage, OverflowError};

/// Implements `counters`, `reset_counters` and `out_format` for a unit with an `out` stage.
macro_rules! unit_common {
    ($t:ty) => {
        impl $t {
            /// Counts since construction or the last reset.
            pub fn counters(&self) -> Counters {
                self.out.counters
            }
            /// Zeroes the counters (e.g. at the start of a frame).
            pub fn reset_counters(&mut self) {
                self.out.counters = Counters::default();
            }
            /// Adds operations done on a fast path, so that counts stay complete.
            pub fn add_fast_ops(&mut self, n: u64) {
                self.out.counters.ops += n;
            }
            /// Adds the counts of operations done on a fast path (the `*_try` methods).
            pub fn add_fast_counts(&mut self, c: &Counters) {
                self.out.counters.merge(c);
            }
            /// The output format.
            pub fn out_format(&self) -> Format {
                self.out.fmt
            }
            /// The rounding mode.
            pub fn rounding(&self) -> Rounding {
                self.out.r
            }
        }
    };
}
pub(crate) use unit_common;

/// Adder/subtractor: operands aligned exactly to the finer fraction, one rounding at the end.
#[derive(Clone, Debug)]
pub struct AddUnit {
    a: Format,
    b: Format,
    sa: u32,
    sb: u32,
    f: u32,
    /// The aligned sum fits an i64.
    fits64: bool,
    out: OutStage,
}

impl AddUnit {
    /// Builds an adder `a ± b → out`.
    pub fn new(a: Format, b: Format, out: Format, r: Rounding, o: Overflow) -> AddUnit {
        let f = a.frac().max(b.frac());
        AddUnit {
            a,
            b,
            sa: f - a.frac(),
            sb: f - b.frac(),
            f,
            fits64: (a.width() + f - a.frac()).max(b.width() + f - b.frac()) < 63,
            out: OutStage::new("add", out, r, o),
        }
    }

    /// Input formats.
    pub fn in_formats(&self) -> (Format, Format) {
        (self.a, self.b)
    }

    /// `x + y`, rounded and range-checked.
    #[inline]
    pub fn add(&mut self, x: i64, y: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.a.contains(x) && self.b.contains(y));
        if self.fits64 {
            return self.out.finish64((x << self.sa) + (y << self.sb), self.f);
        }
        let v = ((x as i128) << self.sa) + ((y as i128) << self.sb);
        self.out.finish(v, self.f)
    }

    /// `x − y`, rounded and range-checked.
    #[inline]
    pub fn sub(&mut self, x: i64, y: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.a.contains(x) && self.b.contains(y));
        if self.fits64 {
            return self.out.finish64((x << self.sa) - (y << self.sb), self.f);
        }
        let v = ((x as i128) << self.sa) - ((y as i128) << self.sb);
        self.out.finish(v, self.f)
    }

    /// The i64 output stage and the operand alignments `(op, sa, sb)`: `x + y` is
    /// `op.apply((x << sa) + (y << sb))`. `None` where the i64 path does not apply.
    pub fn fast_op(&self) -> Option<(super::round::FastOp, u32, u32)> {
        if !self.fits64 {
            return None;
        }
        self.out.fast_op(self.f).map(|op| (op, self.sa, self.sb))
    }

    /// `x + y` as `(raw, inexact)` when the checked [`AddUnit::add`] would return it without
    /// saturating, nothing counted; `None` otherwise (then call `add`).
    #[inline(always)]
    pub fn add_try(&self, x: i64, y: i64) -> Option<(i64, bool)> {
        if !self.fits64 {
            return None;
        }
        self.out.try64((x << self.sa) + (y << self.sb), self.f)
    }

    /// `x + y` on a proven-safe path: no counters, no range check; the aligned operands must
    /// fit 63 bits (true for formats of up to 61 bits with equal fractions).
    #[inline(always)]
    pub fn add_fast<R: RoundMode>(&self, x: i64, y: i64) -> i64 {
        let v = (x << self.sa) + (y << self.sb);
        let of = self.out.fmt.frac();
        let q = if of >= self.f {
            v << (of - self.f)
        } else {
            R::rs64(v, self.f - of)
        };
        debug_assert!(self.out.fmt.contains(q), "add_fast overflowed");
        q
    }
}
unit_common!(AddUnit);

/// Multiplier: exact product at `a.frac + b.frac` fraction bits, one rounding into `out`.
#[derive(Clone, Debug)]
pub struct MulUnit {
    a: Format,
    b: Format,
    f: u32,
    fits64: bool,
    out: OutStage,
}

impl MulUnit {
    /// Builds a multiplier `a × b → out`.
    pub fn new(a: Format, b: Format, out: Format, r: Rounding, o: Overflow) -> MulUnit {
        MulUnit {
            a,
            b,
            f: a.frac() + b.frac(),
            fits64: a.width() + b.width() <= 63,
            out: OutStage::new("mul", out, r, o),
        }
    }

    /// Input formats.
    pub fn in_formats(&self) -> (Format, Format) {
        (self.a, self.b)
    }

    /// `x · y`, rounded and range-checked.
    #[inline]
    pub fn mul(&mut self, x: i64, y: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.a.contains(x) && self.b.contains(y));
        if self.fits64 {
            return self.out.finish64(x * y, self.f);
        }
        self.out.finish(x as i128 * y as i128, self.f)
    }

    /// The i64 output stage: `x · y` is `op.apply(x * y)`. `None` where the i64 path does not
    /// apply.
    pub fn fast_op(&self) -> Option<super::round::FastOp> {
        if !self.fits64 {
            return None;
        }
        self.out.fast_op(self.f)
    }

    /// `x · y` as `(raw, inexact)` when the checked [`MulUnit::mul`] would return it without
    /// saturating, nothing counted; `None` otherwise (then call `mul`).
    #[inline(always)]
    pub fn mul_try(&self, x: i64, y: i64) -> Option<(i64, bool)> {
        if !self.fits64 {
            return None;
        }
        self.out.try64(x * y, self.f)
    }

    /// `x · y` on a proven-safe path: no counters, no range check, i64 arithmetic when the
    /// product fits 63 bits.
    #[inline(always)]
    pub fn mul_fast<R: RoundMode>(&self, x: i64, y: i64) -> i64 {
        let of = self.out.fmt.frac();
        let q = if self.fits64 {
            let p = x * y;
            if of >= self.f {
                p << (of - self.f)
            } else {
                R::rs64(p, self.f - of)
            }
        } else {
            let p = x as i128 * y as i128;
            (if of >= self.f {
                p << (of - self.f)
            } else {
                R::rs128(p, self.f - of)
            }) as i64
        };
        debug_assert!(self.out.fmt.contains(q), "mul_fast overflowed");
        q
    }
}
unit_common!(MulUnit);

/// Shifter: multiplies by 2^k (left) or 2^−k (right) into `out`, rounding what a right
/// shift drops and saturating what a left shift pushes out.
#[derive(Clone, Debug)]
pub struct ShiftUnit {
    inp: Format,
    out: OutStage,
}

impl ShiftUnit {
    /// Builds a shifter `inp → out`.
    pub fn new(inp: Format, out: Format, r: Rounding, o: Overflow) -> ShiftUnit {
        ShiftUnit {
            inp,
            out: OutStage::new("shift", out, r, o),
        }
    }

    /// Input format.
    pub fn in_format(&self) -> Format {
        self.inp
    }

    /// `x · 2^k`.
    #[inline]
    pub fn shl(&mut self, x: i64, k: u32) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        let f = self.inp.frac();
        if k <= f {
            self.out.finish(x as i128, f - k)
        } else if k - f <= 64 {
            self.out.finish((x as i128) << (k - f), 0)
        } else if x == 0 {
            self.out.finish(0, 0)
        } else {
            // Any non-zero value shifted this far is outside every format.
            self.out.finish(
                if x > 0 {
                    i128::MAX >> 1
                } else {
                    i128::MIN >> 1
                },
                0,
            )
        }
    }

    /// `x · 2^−k`, rounded.
    #[inline]
    pub fn shr(&mut self, x: i64, k: u32) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        let f = self.inp.frac().saturating_add(k);
        self.out.finish(x as i128, f)
    }

    /// `x · 2^−k` on a proven-safe path (input and output fractions equal, k ≤ 63).
    #[inline(always)]
    pub fn shr_fast<R: RoundMode>(&self, x: i64, k: u32) -> i64 {
        let f = self.inp.frac() + k;
        let of = self.out.fmt.frac();
        if of >= f {
            x << (of - f)
        } else {
            R::rs64(x, f - of)
        }
    }
}
unit_common!(ShiftUnit);

/// Comparator: exact comparison of values in two formats (aligned, no rounding).
#[derive(Clone, Debug)]
pub struct CmpUnit {
    a: Format,
    b: Format,
    sa: u32,
    sb: u32,
    counters: Counters,
}

impl CmpUnit {
    /// Builds a comparator of `a` against `b`.
    pub fn new(a: Format, b: Format) -> CmpUnit {
        let f = a.frac().max(b.frac());
        CmpUnit {
            a,
            b,
            sa: f - a.frac(),
            sb: f - b.frac(),
            counters: Counters::default(),
        }
    }

    /// Orders the real values of `x` and `y`.
    #[inline]
    pub fn cmp(&mut self, x: i64, y: i64) -> Ordering {
        debug_assert!(self.a.contains(x) && self.b.contains(y));
        self.counters.ops += 1;
        ((x as i128) << self.sa).cmp(&((y as i128) << self.sb))
    }

    /// Counts since construction or the last reset (comparisons never round or saturate).
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Zeroes the counters.
    pub fn reset_counters(&mut self) {
        self.counters = Counters::default();
    }
}

/// Clamp: rounds `inp` into `out`, then clamps to `[lo, hi]` (raw values of `out`).
///
/// Clamping is the unit's purpose, so it never errors; every clamped result counts as a
/// saturation.
#[derive(Clone, Debug)]
pub struct ClampUnit {
    inp: Format,
    lo: i64,
    hi: i64,
    out: OutStage,
}

impl ClampUnit {
    /// Builds a clamp; `lo ≤ hi` must both be raw values of `out`.
    pub fn new(
        inp: Format,
        out: Format,
        lo: i64,
        hi: i64,
        r: Rounding,
    ) -> Result<ClampUnit, FormatError> {
        if lo > hi || !out.contains(lo) || !out.contains(hi) {
            return Err(FormatError::Unit {
                unit: "clamp",
                detail: format!(
                    "bounds {lo}..={hi} are not an ordered range of raw values of {out}"
                ),
            });
        }
        Ok(ClampUnit {
            inp,
            lo,
            hi,
            out: OutStage::new("clamp", out, r, Overflow::Saturate),
        })
    }

    /// Input format.
    pub fn in_format(&self) -> Format {
        self.inp
    }

    /// The clamp bounds (raw, output format).
    pub fn bounds(&self) -> (i64, i64) {
        (self.lo, self.hi)
    }

    /// Rounds and clamps `x`.
    #[inline]
    pub fn clamp(&mut self, x: i64) -> i64 {
        debug_assert!(self.inp.contains(x));
        let before = self.out.counters.saturations;
        // Overflow::Saturate never errors; fall back to the range bound if it ever did.
        let q = self
            .out
            .finish(x as i128, self.inp.frac())
            .unwrap_or(self.hi);
        let c = q.clamp(self.lo, self.hi);
        if c != q && self.out.counters.saturations == before {
            self.out.counters.saturations += 1;
        }
        c
    }
}
unit_common!(ClampUnit);
