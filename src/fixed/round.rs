//! The rounding core: exact right shifts with rounding, exact division with rounding, and
//! requantisation into a format with an overflow policy. Everything else is built on these.

use super::counters::Counters;
use super::format::{Format, Overflow, Rounding};
use mode::RoundMode;

/// A result did not fit its format and the unit's policy is [`Overflow::Error`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{unit}: value {value} does not fit format {fmt} (range {min}..={max})")]
pub struct OverflowError {
    /// The unit that overflowed.
    pub unit: &'static str,
    /// The exact result, approximately, in real units (∞ for a division by zero).
    pub value: f64,
    /// The output format.
    pub fmt: Format,
    /// The format's smallest real value.
    pub min: f64,
    /// The format's largest real value.
    pub max: f64,
}

impl OverflowError {
    /// Builds the error for an exact result `v · 2^−from_frac` that does not fit `fmt`.
    pub fn new(unit: &'static str, v: i128, from_frac: u32, fmt: Format) -> OverflowError {
        Self::with_value(
            unit,
            v as f64 * super::format::pow2(-(from_frac as i32)),
            fmt,
        )
    }

    /// Builds the error from a real value.
    pub fn with_value(unit: &'static str, value: f64, fmt: Format) -> OverflowError {
        OverflowError {
            unit,
            value,
            fmt,
            min: fmt.to_f64(fmt.min_raw()),
            max: fmt.to_f64(fmt.max_raw()),
        }
    }
}

/// What happened to one result on its way into a format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Event {
    /// The value was clamped to the format's range.
    pub saturated: bool,
    /// Non-zero bits were discarded by rounding (a rounding event).
    pub inexact: bool,
}

/// Exact `v / 2^s` rounded with `r` (`s` may be 0 or any size). The core of every unit.
///
/// Truncate is floor (arithmetic shift). HalfUp adds half and floors. HalfEven rounds up
/// when the dropped bits exceed half, or equal half and the kept LSB is 1.
#[inline]
pub fn round_shift(v: i128, s: u32, r: Rounding) -> i128 {
    round_shift_sticky(v, s, false, r)
}

/// As [`round_shift`], for the value `(v + δ) / 2^s` where `sticky` says that an unseen
/// δ ∈ (0, 1) lies below `v`'s LSB (e.g. the remainder of a square root).
///
/// Only HalfEven reads `sticky`: δ never moves a floor, and with HalfUp it cannot turn
/// "below half" into "half or more" because the dropped part is an integer plus δ < 1.
#[inline]
pub fn round_shift_sticky(v: i128, s: u32, sticky: bool, r: Rounding) -> i128 {
    if s == 0 {
        // Callers pass sticky only with s ≥ 1: at s = 0 the size of δ would matter.
        debug_assert!(!sticky, "round_shift_sticky needs s >= 1 when sticky");
        return v;
    }
    if s >= 128 {
        // |v / 2^s| ≤ 1/2, with equality only for v = i128::MIN at s = 128, a tie whose
        // even neighbour is 0; +δ moves it above the tie, which also rounds to 0.
        return match r {
            Rounding::Truncate => v >> 127,
            _ => 0,
        };
    }
    let q = v >> s;
    let rem = v.wrapping_sub(q.wrapping_shl(s)) as u128;
    let half = 1u128 << (s - 1);
    match r {
        Rounding::Truncate => q,
        Rounding::HalfUp => {
            if rem >= half {
                q + 1
            } else {
                q
            }
        }
        Rounding::HalfEven => {
            if rem > half || (rem == half && (sticky || q & 1 != 0)) {
                q + 1
            } else {
                q
            }
        }
    }
}

/// i64 version of [`round_shift`] for the per-pixel fast path; `s` ≤ 63.
#[inline]
pub fn round_shift_i64(v: i64, s: u32, r: Rounding) -> i64 {
    match r {
        Rounding::Truncate => mode::Trunc::rs64(v, s),
        Rounding::HalfUp => mode::HalfUp::rs64(v, s),
        Rounding::HalfEven => mode::HalfEven::rs64(v, s),
    }
}

/// True when `v / 2^s` discards non-zero bits.
#[inline]
pub fn is_inexact(v: i128, s: u32) -> bool {
    s > 0 && (s >= 128 || v & ((1i128 << s) - 1) != 0)
}

/// Exact `n / d` rounded with `r` (d ≠ 0), correct for every sign.
#[inline]
pub fn div_round(n: i128, d: i128, r: Rounding) -> (i128, bool) {
    let (n, d) = if d < 0 { (-n, -d) } else { (n, d) };
    let q = n.div_euclid(d);
    let rem = n.rem_euclid(d);
    let inexact = rem != 0;
    let twice = 2 * rem;
    let up = match r {
        Rounding::Truncate => false,
        Rounding::HalfUp => twice >= d,
        Rounding::HalfEven => twice > d || (twice == d && q & 1 != 0),
    };
    (if up { q + 1 } else { q }, inexact)
}

/// Puts an exact value `v · 2^−from_frac` into format `to`: one rounding with `r`, then the
/// overflow policy `o`. Returns the raw value and what happened.
#[inline]
pub fn requantize(
    unit: &'static str,
    v: i128,
    from_frac: u32,
    to: Format,
    r: Rounding,
    o: Overflow,
) -> Result<(i64, Event), OverflowError> {
    let to_frac = to.frac();
    let (q, inexact) = if to_frac >= from_frac {
        let k = to_frac - from_frac;
        if v != 0 && (k >= 127 || v.unsigned_abs().leading_zeros() <= k + 1) {
            // The exact value is far outside any 62-bit format.
            return saturate(unit, v, from_frac, to, o, false, v < 0);
        }
        (v << k, false)
    } else {
        let s = from_frac - to_frac;
        (round_shift(v, s, r), is_inexact(v, s))
    };
    if q > to.max_raw() as i128 {
        saturate(unit, v, from_frac, to, o, inexact, false)
    } else if q < to.min_raw() as i128 {
        saturate(unit, v, from_frac, to, o, inexact, true)
    } else {
        Ok((
            q as i64,
            Event {
                saturated: false,
                inexact,
            },
        ))
    }
}

#[cold]
fn saturate(
    unit: &'static str,
    v: i128,
    from_frac: u32,
    to: Format,
    o: Overflow,
    inexact: bool,
    low: bool,
) -> Result<(i64, Event), OverflowError> {
    match o {
        Overflow::Error => Err(OverflowError::new(unit, v, from_frac, to)),
        Overflow::Saturate => Ok((
            if low { to.min_raw() } else { to.max_raw() },
            Event {
                saturated: true,
                inexact,
            },
        )),
    }
}

/// A right shift by a fixed amount with a fixed rounding, branch-free:
/// `q = (v >> s) + ((rem + bias + ((v >> s) & lsb)) >> s)` with `rem` the dropped bits,
/// `bias`, `lsb` = (0, 0) for Truncate, (half, 0) for HalfUp, (half − 1, 1) for HalfEven
/// (half = 2^(s−1); all 0 for s = 0). The carry out of `rem + bias (+ lsb)` is exactly the
/// rounding increment: above half always, at half for HalfUp or an odd kept LSB for
/// HalfEven. `rem < 2^s ≤ 2^63` and `bias < 2^62`, so the sum never overflows a u64.
#[derive(Clone, Copy, Debug)]
pub struct Rounder {
    shift: u32,
    mask: u64,
    bias: u64,
    lsb: u64,
}

impl Rounder {
    /// The rounder for `v / 2^shift` with `r`, shift ≤ 63.
    pub fn new(shift: u32, r: Rounding) -> Rounder {
        assert!(shift <= 63, "Rounder shifts at most 63 bits");
        let (mask, half) = if shift == 0 {
            (0, 0)
        } else {
            ((1u64 << shift) - 1, 1u64 << (shift - 1))
        };
        let (bias, lsb) = match (shift, r) {
            (0, _) | (_, Rounding::Truncate) => (0, 0),
            (_, Rounding::HalfUp) => (half, 0),
            (_, Rounding::HalfEven) => (half - 1, 1),
        };
        Rounder {
            shift,
            mask,
            bias,
            lsb,
        }
    }

    /// The shift this rounder divides by (a power of two).
    pub fn shift(&self) -> u32 {
        self.shift
    }

    /// The constants of `round(v) = (v + bias + ((v >> shift) & lsb)) >> shift`, the same
    /// function for every `v` with `v + bias + 1` inside the i64 range: `(bias, lsb)`.
    pub fn bias_lsb(&self) -> (i64, i64) {
        (self.bias as i64, self.lsb as i64)
    }

    /// `(round(v / 2^shift), inexact)`: equal to `round_shift(v, shift, r)` and
    /// `is_inexact(v, shift)` for every i64 `v`.
    #[inline(always)]
    pub fn round(&self, v: i64) -> (i64, bool) {
        let q = v >> self.shift;
        let rem = (v as u64) & self.mask;
        let up = (rem + self.bias + ((q as u64) & self.lsb)) >> self.shift;
        (q + up as i64, rem != 0)
    }
}

/// The constants of one unit's output stage on the i64 path, for fused kernels that check
/// ranges once per kernel instead of once per operation: `round(v / 2^shift)` into
/// `[lo, hi]`.
#[derive(Clone, Copy, Debug)]
pub struct FastOp {
    /// The rounding of the exact value into the output's fraction.
    pub rounder: Rounder,
    /// Output minimum (raw).
    pub lo: i64,
    /// Output maximum (raw).
    pub hi: i64,
}

impl FastOp {
    /// Rounds the exact value `v` as the unit's `finish` would, counting a rounding event into
    /// `inexact` and clearing `ok` when the result is out of range (the kernel must then
    /// discard everything and take the checked path, which saturates or errors).
    #[inline(always)]
    pub fn apply(&self, v: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        let (q, e) = self.rounder.round(v);
        *inexact += e as u64;
        // lo ≤ q ≤ hi as one unsigned comparison.
        *ok &= (q.wrapping_sub(self.lo) as u64) <= (self.hi.wrapping_sub(self.lo) as u64);
        q
    }
}

/// An output stage shared by the units: format, rounding, policy and counters.
#[derive(Clone, Debug)]
pub struct OutStage {
    /// Unit name used in errors.
    pub unit: &'static str,
    /// Output format.
    pub fmt: Format,
    /// Rounding mode.
    pub r: Rounding,
    /// Overflow policy.
    pub o: Overflow,
    /// Event counters.
    pub counters: Counters,
}

impl OutStage {
    /// Builds the stage with zeroed counters.
    pub fn new(unit: &'static str, fmt: Format, r: Rounding, o: Overflow) -> OutStage {
        OutStage {
            unit,
            fmt,
            r,
            o,
            counters: Counters::default(),
        }
    }

    /// Requantises `v · 2^−from_frac` and counts the operation and its events.
    #[inline]
    pub fn finish(&mut self, v: i128, from_frac: u32) -> Result<i64, OverflowError> {
        self.counters.ops += 1;
        let (q, ev) = requantize(self.unit, v, from_frac, self.fmt, self.r, self.o)?;
        self.counters.record(ev);
        Ok(q)
    }

    /// [`OutStage::finish`] for an exact value that fits an i64: the same result, events and
    /// counts, without i128 arithmetic when the output keeps at most as many fraction bits
    /// (a right shift of at most 63 bits) and the result is in range. Anything else (left
    /// shifts, out-of-range results: saturation or error) goes through [`OutStage::finish`].
    #[inline(always)]
    pub fn finish64(&mut self, v: i64, from_frac: u32) -> Result<i64, OverflowError> {
        match self.try64(v, from_frac) {
            Some((q, inexact)) => {
                self.counters.ops += 1;
                self.counters.inexact += inexact as u64;
                Ok(q)
            }
            None => self.finish_slow(v, from_frac),
        }
    }

    /// The stage's constants for exact values at `from_frac` fraction bits, when that is a
    /// right shift of at most 63 bits (`None` otherwise).
    pub fn fast_op(&self, from_frac: u32) -> Option<FastOp> {
        let to_frac = self.fmt.frac();
        if from_frac < to_frac || from_frac - to_frac > 63 {
            return None;
        }
        Some(FastOp {
            rounder: Rounder::new(from_frac - to_frac, self.r),
            lo: self.fmt.min_raw(),
            hi: self.fmt.max_raw(),
        })
    }

    /// What [`OutStage::finish`] would return for `v` when that is an in-range result reached
    /// by a right shift of at most 63 bits: `(raw, inexact)`, nothing counted. `None` in every
    /// other case (the caller then takes the checked path, which counts).
    #[inline(always)]
    pub fn try64(&self, v: i64, from_frac: u32) -> Option<(i64, bool)> {
        let to_frac = self.fmt.frac();
        if from_frac < to_frac || from_frac - to_frac > 63 {
            return None;
        }
        let s = from_frac - to_frac;
        let (q, inexact) = if s == 0 {
            (v, false)
        } else {
            (
                round_shift_i64(v, s, self.r),
                (v as u64) & ((1u64 << s) - 1) != 0,
            )
        };
        if q > self.fmt.max_raw() || q < self.fmt.min_raw() {
            return None;
        }
        Some((q, inexact))
    }

    #[cold]
    #[inline(never)]
    fn finish_slow(&mut self, v: i64, from_frac: u32) -> Result<i64, OverflowError> {
        self.finish(v as i128, from_frac)
    }

    /// Takes a result already rounded to the output's fraction (`inexact`: that rounding
    /// discarded something), range-checks it and counts it.
    #[inline]
    pub fn finish_rounded(&mut self, q: i128, inexact: bool) -> Result<i64, OverflowError> {
        if q <= self.fmt.max_raw() as i128 && q >= self.fmt.min_raw() as i128 {
            // In range: exactly what `finish(q, frac)` records (no shift, no event).
            self.counters.ops += 1;
            self.counters.inexact += inexact as u64;
            return Ok(q as i64);
        }
        let frac = self.fmt.frac();
        let res = self.finish(q, frac)?;
        self.counters.inexact += inexact as u64;
        Ok(res)
    }

    /// Handles a special-case saturation (division by zero, negative root): counts it and
    /// applies the policy, returning `result` when saturating.
    #[cold]
    pub fn special(&mut self, value: f64, result: i64) -> Result<i64, OverflowError> {
        self.counters.ops += 1;
        match self.o {
            Overflow::Error => Err(OverflowError::with_value(self.unit, value, self.fmt)),
            Overflow::Saturate => {
                self.counters.saturations += 1;
                Ok(result)
            }
        }
    }
}

/// Static rounding: zero-sized mode types so a per-pixel loop is monomorphised once per
/// triangle or frame (see [`with_rounding!`](crate::with_rounding)) instead of matching on
/// the mode per operation.
pub mod mode {
    use super::Rounding;

    /// A rounding mode known at compile time.
    pub trait RoundMode: Copy + Default + Send + Sync + 'static {
        /// The run-time mode this type stands for.
        const MODE: Rounding;
        /// `v / 2^s` rounded; `s` ≤ 63.
        fn rs64(v: i64, s: u32) -> i64;
        /// `v / 2^s` rounded; any `s`.
        #[inline]
        fn rs128(v: i128, s: u32) -> i128 {
            super::round_shift(v, s, Self::MODE)
        }
    }

    /// Floor (drop bits).
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Trunc;
    /// Nearest, ties toward +∞.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct HalfUp;
    /// Nearest, ties to even.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct HalfEven;

    impl RoundMode for Trunc {
        const MODE: Rounding = Rounding::Truncate;
        #[inline(always)]
        fn rs64(v: i64, s: u32) -> i64 {
            if s >= 64 {
                return v >> 63;
            }
            v >> s
        }
    }

    impl RoundMode for HalfUp {
        const MODE: Rounding = Rounding::HalfUp;
        #[inline(always)]
        fn rs64(v: i64, s: u32) -> i64 {
            if s == 0 {
                return v;
            }
            if s >= 64 {
                return super::round_shift(v as i128, s, Rounding::HalfUp) as i64;
            }
            // (v >> s) plus the first dropped bit: no overflow even at i64::MAX.
            (v >> s) + ((v >> (s - 1)) & 1)
        }
    }

    impl RoundMode for HalfEven {
        const MODE: Rounding = Rounding::HalfEven;
        #[inline(always)]
        fn rs64(v: i64, s: u32) -> i64 {
            if s == 0 {
                return v;
            }
            if s >= 64 {
                return super::round_shift(v as i128, s, Rounding::HalfEven) as i64;
            }
            let q = v >> s;
            let rem = (v as u64) & ((1u64 << s).wrapping_sub(1));
            let half = 1u64 << (s - 1);
            q + (rem > half || (rem == half && q & 1 != 0)) as i64
        }
    }
}

/// Runs `$body` with `$R` bound to the zero-sized [`mode::RoundMode`] type for the run-time
/// rounding `$r`: one match per call site (triangle, frame), monomorphised code inside.
///
/// ```
/// use shadesim::fixed::{Rounding, mode::RoundMode};
/// fn halve<R: RoundMode>(v: i64) -> i64 { R::rs64(v, 1) }
/// let r = Rounding::HalfEven;
/// let y = shadesim::with_rounding!(r, R => halve::<R>(3));
/// assert_eq!(y, 2);
/// ```
#[macro_export]
macro_rules! with_rounding {
    ($r:expr, $R:ident => $body:expr) => {
        match $r {
            $crate::fixed::Rounding::Truncate => {
                type $R = $crate::fixed::mode::Trunc;
                $body
            }
            $crate::fixed::Rounding::HalfUp => {
                type $R = $crate::fixed::mode::HalfUp;
                $body
            }
            $crate::fixed::Rounding::HalfEven => {
                type $R = $crate::fixed::mode::HalfEven;
                $body
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounder_equals_round_shift() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for r in Rounding::ALL {
            for s in 0..=63u32 {
                let ro = Rounder::new(s, r);
                let check = |v: i64| {
                    let (q, e) = ro.round(v);
                    assert_eq!(q as i128, round_shift(v as i128, s, r), "{r} s={s} v={v}");
                    assert_eq!(e, is_inexact(v as i128, s), "{r} s={s} v={v} inexact");
                };
                for v in -4096..=4096 {
                    check(v);
                }
                for k in 0..64 {
                    for d in [-1i64, 0, 1] {
                        check((1i64 << k).wrapping_add(d));
                        check((-(1i128 << k) as i64).wrapping_add(d));
                        if s > 0 {
                            // Ties and their neighbours.
                            check(((3i64 << (s - 1)) << (k % 4)).wrapping_add(d));
                        }
                    }
                }
                for extreme in [i64::MIN, i64::MIN + 1, i64::MAX, i64::MAX - 1] {
                    check(extreme);
                }
                for _ in 0..2000 {
                    check(next() as i64);
                    check((next() >> (next() % 64)) as i64);
                }
            }
        }
    }
}
