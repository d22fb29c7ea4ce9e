//! Rounding of wide interpolated values into the consumers' formats, on i64 where in range.

use super::*;

/// [`crate::fixed::round::requantize`] of `v · 2^−from` into `to` on i64, when the result is
/// in range: `(raw, inexact)`; `None` where the checked conversion would saturate or the
/// shift leaves the i64 path (then the checked conversion runs).
#[inline(always)]
pub(super) fn requant64(v: i64, from: u32, to: Format, r: Rounding) -> Option<(i64, bool)> {
    let tf = to.frac();
    let (q, inexact) = if tf >= from {
        let k = tf - from;
        if k >= 62 || v.unsigned_abs() >= (1u64 << 62) >> k {
            return None;
        }
        (v << k, false)
    } else {
        let s = from - tf;
        if s > 63 {
            return None;
        }
        (
            round_shift_i64(v, s, r),
            (v as u64) & ((1u64 << s) - 1) != 0,
        )
    };
    (q <= to.max_raw() && q >= to.min_raw()).then_some((q, inexact))
}

/// Rounding of a wide interpolated value into a consumer format: `round(v / 2^shift)`
/// clamped to `[lo, hi]` (a clamp counts a saturation).
#[derive(Debug, Clone, Copy)]
pub struct Conv {
    pub(super) shift: u32,
    pub(super) r: Rounding,
    /// The i64 rounder (used when `fast`).
    pub(super) rounder: Rounder,
    /// `shift ≤ 63`: the i64 rounder is `round_shift` for every i64 value.
    pub(super) fast: bool,
    /// `shift ≤ 62`: [`Conv::round_bare`] is the rounding for every |v| < 2^62.
    pub(super) bare: bool,
    /// The rounder's constants for [`Conv::round_bare`].
    pub(super) bias: i64,
    /// See `bias`.
    pub(super) lsb: i64,
    pub(super) lo: i64,
    pub(super) hi: i64,
}

impl Conv {
    /// The conversion by `shift` bits with `r` into `[lo, hi]`.
    pub fn new(shift: u32, r: Rounding, lo: i64, hi: i64) -> Conv {
        let rounder = Rounder::new(shift.min(63), r);
        let (bias, lsb) = rounder.bias_lsb();
        Conv {
            shift,
            r,
            rounder,
            fast: shift <= 63,
            bare: shift <= 62,
            bias,
            lsb,
            lo,
            hi,
        }
    }

    /// `round(v / 2^shift)` with no clamp: the converted value of a `v` proven in range
    /// ([`Math::tri_in_range`]), valid for |v| < 2^62 when `shift ≤ 62` (the bias is then
    /// below 2^61, so nothing wraps; [`Rounder::bias_lsb`]).
    #[inline(always)]
    pub fn round_bare(&self, v: i64) -> i64 {
        (v + self.bias + ((v >> self.shift) & self.lsb)) >> self.shift
    }

    /// True when every value of plane `p` (anchor `a`) over the pixel box `b` (x_lo, x_hi,
    /// y_lo, y_hi) has |v| < 2^62 and converts inside `[lo, hi]`: the plane is linear, so its
    /// extremes over the box are at corners, and the rounding is monotone, so no pixel of the
    /// box clamps (counts a saturation) and [`Conv::round_bare`] is its conversion.
    pub(super) fn plane_in_range(&self, p: &Plane, a: (i64, i64), b: (i64, i64, i64, i64)) -> bool {
        // Checked i64: a step that would overflow leaves the triangle unproven (its spans
        // take the clamping path, which gives the same pixels and counts).
        let (Some(dx0), Some(dx1), Some(dy0), Some(dy1)) = (
            b.0.checked_sub(a.0),
            b.1.checked_sub(a.0),
            b.2.checked_sub(a.1),
            b.3.checked_sub(a.1),
        ) else {
            return false;
        };
        if !(self.bare && dx0 <= dx1 && dy0 <= dy1) {
            return false;
        }
        // With dx0 ≤ dx1, g·d is smallest at dx0 for g ≥ 0 and at dx1 otherwise.
        let (xl, xh) = if p.gx >= 0 { (dx0, dx1) } else { (dx1, dx0) };
        let (yl, yh) = if p.gy >= 0 { (dy0, dy1) } else { (dy1, dy0) };
        let at = |x: i64, y: i64| {
            p.gx.checked_mul(x)?
                .checked_add(p.gy.checked_mul(y)?)?
                .checked_add(p.a0)
        };
        // Every value over the box lies in [vlo, vhi].
        let (Some(vlo), Some(vhi)) = (at(xl, yl), at(xh, yh)) else {
            return false;
        };
        let lim = 1i64 << 62;
        vlo > -lim
            && vhi < lim
            && self.round_bare(vlo) >= self.lo
            && self.round_bare(vhi) <= self.hi
    }

    /// The converted value; `sat` counts a clamp.
    #[inline(always)]
    pub fn apply(&self, v: i128, sat: &mut u64) -> i64 {
        let w = v as i64;
        if self.fast && w as i128 == v {
            // Branch-free clamp: lo ≤ hi for every conversion built by `Math::new`.
            let q = self.rounder.round(w).0;
            let c = q.max(self.lo).min(self.hi);
            *sat += (c != q) as u64;
            c
        } else {
            self.apply_wide(v, sat)
        }
    }

    /// [`Conv::apply`] for values beyond i64 (or shifts beyond 63 bits).
    #[cold]
    #[inline(never)]
    pub(super) fn apply_wide(&self, v: i128, sat: &mut u64) -> i64 {
        let q = round_shift(v, self.shift, self.r);
        if q < self.lo as i128 {
            *sat += 1;
            self.lo
        } else if q > self.hi as i128 {
            *sat += 1;
            self.hi
        } else {
            q as i64
        }
    }
}
