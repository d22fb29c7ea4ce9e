//! Three-component dot product: three exact products summed exactly, one rounding.

use super::counters::Counters;
use super::format::{Format, Overflow, Rounding};
use super::mode::RoundMode;
use super::ops::unit_common;
use super::round::{OutStage, OverflowError};

/// Dot-product unit `x·y = x0·y0 + x1·y1 + x2·y2: (a³, b³) → out`.
#[derive(Clone, Debug)]
pub struct Dot3Unit {
    a: Format,
    b: Format,
    f: u32,
    fits64: bool,
    out: OutStage,
}

impl Dot3Unit {
    /// Builds the unit (the exact sum needs a.width + b.width + 2 ≤ 126 bits, always true).
    pub fn new(a: Format, b: Format, out: Format, r: Rounding, o: Overflow) -> Dot3Unit {
        Dot3Unit {
            a,
            b,
            f: a.frac() + b.frac(),
            fits64: a.width() + b.width() + 2 <= 63,
            out: OutStage::new("dot3", out, r, o),
        }
    }

    /// Input formats.
    pub fn in_formats(&self) -> (Format, Format) {
        (self.a, self.b)
    }

    /// The exact sum of products, at `a.frac + b.frac` fraction bits.
    #[inline]
    pub fn exact(x: [i64; 3], y: [i64; 3]) -> i128 {
        x[0] as i128 * y[0] as i128 + x[1] as i128 * y[1] as i128 + x[2] as i128 * y[2] as i128
    }

    /// `x·y`, rounded once and range-checked.
    #[inline]
    pub fn dot(&mut self, x: [i64; 3], y: [i64; 3]) -> Result<i64, OverflowError> {
        debug_assert!(
            x.iter().all(|&v| self.a.contains(v)) && y.iter().all(|&v| self.b.contains(v))
        );
        if self.fits64 {
            return self
                .out
                .finish64(x[0] * y[0] + x[1] * y[1] + x[2] * y[2], self.f);
        }
        self.out.finish(Self::exact(x, y), self.f)
    }

    /// The i64 output stage: `x·y` is `op.apply(x0·y0 + x1·y1 + x2·y2)`. `None` where the
    /// i64 path does not apply.
    pub fn fast_op(&self) -> Option<super::round::FastOp> {
        if !self.fits64 {
            return None;
        }
        self.out.fast_op(self.f)
    }

    /// `x·y` as `(raw, inexact)` when the checked [`Dot3Unit::dot`] would return it without
    /// saturating, nothing counted; `None` otherwise (then call `dot`).
    #[inline(always)]
    pub fn dot_try(&self, x: [i64; 3], y: [i64; 3]) -> Option<(i64, bool)> {
        if !self.fits64 {
            return None;
        }
        self.out
            .try64(x[0] * y[0] + x[1] * y[1] + x[2] * y[2], self.f)
    }

    /// `x·y` on a proven-safe path (no counters, no range check; i64 when it fits).
    #[inline(always)]
    pub fn dot_fast<R: RoundMode>(&self, x: [i64; 3], y: [i64; 3]) -> i64 {
        let of = self.out.fmt.frac();
        let q = if self.fits64 {
            let p = x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
            if of >= self.f {
                p << (of - self.f)
            } else {
                R::rs64(p, self.f - of)
            }
        } else {
            let p = Self::exact(x, y);
            (if of >= self.f {
                p << (of - self.f)
            } else {
                R::rs128(p, self.f - of)
            }) as i64
        };
        debug_assert!(self.out.fmt.contains(q), "dot_fast overflowed");
        q
    }
}
unit_common!(Dot3Unit);
