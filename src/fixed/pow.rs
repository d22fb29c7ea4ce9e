//! The power x^n for x ∈ [0, 1] in three forms: an exact (correctly rounded) reference,
//! square-and-multiply with a stated working format, and an interpolated table.

use super::counters::Counters;
use super::format::{Format, FormatError, Overflow, Rounding};
use super::ops::unit_common;
use super::round::{round_shift, OutStage, OverflowError};

/// Largest exponent the pow units accept.
pub const MAX_N: u32 = 1_000_000;

// ---------------------------------------------------------------------------------------
// A minimal unsigned big integer (little-endian u64 limbs, no leading zero limbs).

fn trim(mut v: Vec<u64>) -> Vec<u64> {
    while v.last() == Some(&0) {
        v.pop();
    }
    v
}

fn big_mul(a: &[u64], b: &[u64]) -> Vec<u64> {
    let mut out = vec![0u64; a.len() + b.len()];
    for (i, &x) in a.iter().enumerate() {
        let mut carry: u128 = 0;
        for (j, &y) in b.iter().enumerate() {
            let t = out[i + j] as u128 + x as u128 * y as u128 + carry;
            out[i + j] = t as u64;
            carry = t >> 64;
        }
        out[i + b.len()] = carry as u64;
    }
    trim(out)
}

fn big_bitlen(a: &[u64]) -> u64 {
    match a.last() {
        None => 0,
        Some(&top) => (a.len() as u64 - 1) * 64 + (64 - top.leading_zeros() as u64),
    }
}

fn big_bit(a: &[u64], i: u64) -> bool {
    let limb = (i / 64) as usize;
    limb < a.len() && (a[limb] >> (i % 64)) & 1 != 0
}

/// True if any bit below position `i` is set.
fn big_any_below(a: &[u64], i: u64) -> bool {
    let full = ((i / 64) as usize).min(a.len());
    if a[..full].iter().any(|&l| l != 0) {
        return true;
    }
    let rem = i % 64;
    full < a.len() && rem > 0 && a[full] & ((1u64 << rem) - 1) != 0
}

/// Bits `[i, i + 64)` as a u64.
fn big_bits64(a: &[u64], i: u64) -> u64 {
    let limb = (i / 64) as usize;
    let off = i % 64;
    let lo = a.get(limb).copied().unwrap_or(0);
    let hi = a.get(limb + 1).copied().unwrap_or(0);
    if off == 0 {
        lo
    } else {
        (lo >> off) | (hi << (64 - off))
    }
}

/// `a >> k` and whether non-zero bits were dropped.
fn big_shr(a: &[u64], k: u64) -> (Vec<u64>, bool) {
    let dropped = big_any_below(a, k);
    let limbs = (k / 64) as usize;
    if limbs >= a.len() {
        return (Vec::new(), dropped);
    }
    let off = k % 64;
    let src = &a[limbs..];
    let mut out = Vec::with_capacity(src.len());
    for i in 0..src.len() {
        let lo = src[i];
        let hi = src.get(i + 1).copied().unwrap_or(0);
        out.push(if off == 0 {
            lo
        } else {
            (lo >> off) | (hi << (64 - off))
        });
    }
    (trim(out), dropped)
}

fn big_inc(a: &mut Vec<u64>) {
    for l in a.iter_mut() {
        let (v, c) = l.overflowing_add(1);
        *l = v;
        if !c {
            return;
        }
    }
    a.push(1);
}

/// A bound m·2^e on a positive value.
#[derive(Clone, Debug, PartialEq)]
struct Bound {
    m: Vec<u64>,
    e: i64,
}

impl Bound {
    /// Keeps the top `p` bits of `m`, rounding down (`up = false`) or up.
    fn narrow(m: Vec<u64>, e: i64, p: u64, up: bool) -> Bound {
        let len = big_bitlen(&m);
        if len <= p {
            return Bound { m, e };
        }
        let k = len - p;
        let (mut s, dropped) = big_shr(&m, k);
        if up && dropped {
            big_inc(&mut s);
        }
        Bound {
            m: s,
            e: e + k as i64,
        }
    }

    fn mul(&self, other: &Bound, p: u64, up: bool) -> Bound {
        Bound::narrow(big_mul(&self.m, &other.m), self.e + other.e, p, up)
    }
}

/// Rounds `m / 2^s` (s may be ≤ 0) to an integer with `r`; returns it and "inexact".
/// The caller guarantees the result fits 64 bits.
fn round_big(m: &[u64], s: i64, r: Rounding) -> (u64, bool) {
    if s <= 0 {
        return (big_bits64(m, 0) << (-s) as u32, false);
    }
    let s = s as u64;
    let q = big_bits64(m, s);
    let guard = big_bit(m, s - 1);
    let sticky = big_any_below(m, s - 1);
    let up = match r {
        Rounding::Truncate => false,
        Rounding::HalfUp => guard,
        Rounding::HalfEven => guard && (sticky || q & 1 != 0),
    };
    (q + up as u64, guard || sticky)
}

/// Lower and upper bounds on o^n, each kept to `p` bits (exact once p ≥ n·bits(o)).
fn pow_bounds(o: u64, n: u32, p: u64) -> (Bound, Bound) {
    let base = Bound { m: vec![o], e: 0 };
    let mut lo = base.clone();
    let mut hi = base.clone();
    let top = 31 - n.leading_zeros();
    for bit in (0..top).rev() {
        lo = lo.mul(&lo, p, false);
        hi = hi.mul(&hi, p, true);
        if (n >> bit) & 1 != 0 {
            lo = lo.mul(&base, p, false);
            hi = hi.mul(&base, p, true);
        }
    }
    (lo, hi)
}

/// Correctly rounded x^n · 2^out_frac for x = a · 2^−in_frac ∈ [0, 1] (a ≤ 2^in_frac);
/// returns the raw result and whether it is inexact. 0^0 = 1.
///
/// Interval square-and-multiply at `p` bits gives lo ≤ x^n ≤ hi; if both round to the same
/// integer that is the answer (rounding is monotone). Otherwise `p` grows ×4 until it does,
/// which it must: at p ≥ n·bits(a) the bounds are exact.
pub fn pow_exact_raw(a: u64, in_frac: u32, n: u32, out_frac: u32, r: Rounding) -> (u64, bool) {
    pow_exact_raw_from(a, in_frac, n, out_frac, r, 128)
}

/// [`pow_exact_raw`] starting at `p0` bits of precision: tests use a tiny `p0` to drive the
/// precision-raising path that 128 bits almost never needs.
#[doc(hidden)]
pub fn pow_exact_raw_from(
    a: u64,
    in_frac: u32,
    n: u32,
    out_frac: u32,
    r: Rounding,
    p0: u64,
) -> (u64, bool) {
    debug_assert!(in_frac <= 63 && (a as u128) <= 1u128 << in_frac && out_frac <= 62);
    if n == 0 {
        return (1u64 << out_frac, false);
    }
    if a == 0 {
        return (0, false);
    }
    let t = a.trailing_zeros();
    let o = a >> t;
    // x^n = o^n · 2^(n·(t − f)), and the raw result is that times 2^out_frac.
    let e0 = n as i64 * (t as i64 - in_frac as i64) + out_frac as i64;
    if o == 1 {
        return round_big(&[1], -e0, r);
    }
    let exact_bits = n as u64 * (64 - o.leading_zeros() as u64);
    let mut p: u64 = p0.max(2);
    loop {
        let (lo, hi) = pow_bounds(o, n, p);
        let (ql, il) = round_big(&lo.m, -(lo.e + e0), r);
        if lo == hi {
            return (ql, il);
        }
        let (qh, _) = round_big(&hi.m, -(hi.e + e0), r);
        if (ql == qh && p >= 64) || p >= exact_bits {
            // lo ≠ hi at p ≥ 64 means the value is not on the output's half-LSB grid: a grid
            // value x^n = o^n·2^−k has o^n < 2^64 and would have been computed exactly.
            return (ql, true);
        }
        p *= 4;
    }
}

/// Maps an input raw value into [0, 1] (raw `0..=one`), applying the unit's policy to
/// values outside; returns the clamped raw value.
fn clamp_unit_interval(
    out: &mut OutStage,
    inp: Format,
    one: i64,
    x: i64,
) -> Result<u64, OverflowError> {
    if (0..=one).contains(&x) {
        return Ok(x as u64);
    }
    match out.o {
        Overflow::Error => Err(OverflowError {
            unit: out.unit,
            value: inp.to_f64(x),
            fmt: inp,
            min: 0.0,
            max: 1.0,
        }),
        Overflow::Saturate => {
            out.counters.saturations += 1;
            Ok(if x < 0 { 0 } else { one as u64 })
        }
    }
}

fn check_n(unit: &'static str, n: u32) -> Result<(), FormatError> {
    if n > MAX_N {
        return Err(FormatError::Unit {
            unit,
            detail: format!("exponent {n} exceeds the supported maximum {MAX_N}"),
        });
    }
    Ok(())
}

/// Raw value of 1.0 in `inp`, or its maximum if 1.0 is not representable (then x < 1).
fn one_or_max(inp: Format) -> i64 {
    inp.one_raw().unwrap_or(inp.max_raw())
}

/// Exact power unit: x^n correctly rounded into `out` (the reference the others are
/// measured against). Inputs outside [0, 1] are clamped and counted, or error.
#[derive(Clone, Debug)]
pub struct PowExact {
    inp: Format,
    n: u32,
    one: i64,
    out: OutStage,
}

impl PowExact {
    /// Builds the unit for exponent `n` ≤ [`MAX_N`].
    pub fn new(
        inp: Format,
        out: Format,
        n: u32,
        r: Rounding,
        o: Overflow,
    ) -> Result<PowExact, FormatError> {
        check_n("pow_exact", n)?;
        Ok(PowExact {
            inp,
            n,
            one: one_or_max(inp),
            out: OutStage::new("pow_exact", out, r, o),
        })
    }

    /// The exponent.
    pub fn n(&self) -> u32 {
        self.n
    }

    /// Correctly rounded x^n.
    pub fn pow(&mut self, x: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        let a = clamp_unit_interval(&mut self.out, self.inp, self.one, x)?;
        let (q, inexact) =
            pow_exact_raw(a, self.inp.frac(), self.n, self.out.fmt.frac(), self.out.r);
        self.out.finish_rounded(q as i128, inexact)
    }

    /// Documented bound in output LSBs: one correct rounding.
    pub fn bound_lsb(&self) -> f64 {
        self.out.r.step_bound()
    }
}
unit_common!(PowExact);

/// Square-and-multiply power unit for integer n, MSB first: y = x; for each lower bit of n,
/// y = round(y·y), then y = round(y·x) if the bit is 1; each product is rounded with the
/// unit's mode into the working format u1.W (W = `work_frac` ≥ inp.frac), and y into `out`
/// at the end.
#[derive(Clone, Debug)]
pub struct PowSquareMultiply {
    inp: Format,
    n: u32,
    w: u32,
    one: i64,
    out: OutStage,
}

impl PowSquareMultiply {
    /// A working precision that keeps the propagated error ≤ δ/2 output LSB:
    /// out.frac + bits(n) + 1, at least inp.frac and at most 62.
    pub fn default_work_frac(inp: Format, out: Format, n: u32) -> u32 {
        (out.frac() + (32 - n.leading_zeros()) + 1)
            .max(inp.frac())
            .min(62)
    }

    /// Builds the unit; `work_frac` must lie in `inp.frac..=62`.
    pub fn new(
        inp: Format,
        out: Format,
        n: u32,
        work_frac: u32,
        r: Rounding,
        o: Overflow,
    ) -> Result<PowSquareMultiply, FormatError> {
        check_n("pow_sqmul", n)?;
        if work_frac < inp.frac() || work_frac > 62 {
            return Err(FormatError::Unit {
                unit: "pow_sqmul",
                detail: format!(
                    "working fraction {work_frac} must lie between the input's {} and 62",
                    inp.frac()
                ),
            });
        }
        Ok(PowSquareMultiply {
            inp,
            n,
            w: work_frac,
            one: one_or_max(inp),
            out: OutStage::new("pow_sqmul", out, r, o),
        })
    }

    /// The exponent.
    pub fn n(&self) -> u32 {
        self.n
    }

    /// The working format's fraction bits W.
    pub fn work_frac(&self) -> u32 {
        self.w
    }

    /// x^n by square-and-multiply.
    pub fn pow(&mut self, x: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        let a = clamp_unit_interval(&mut self.out, self.inp, self.one, x)?;
        let w = self.w;
        let r = self.out.r;
        if self.n == 0 {
            return self.out.finish(1i128 << w, w);
        }
        let top = 31 - self.n.leading_zeros();
        if w <= 30 {
            // y ≤ 2^W (x ≤ 1, and each rounded product of values ≤ 1 stays ≤ 1), so every
            // product is below 2^62: the same steps in i64.
            let xw = (a as i64) << (w - self.inp.frac());
            let (y, inexact) = sqmul_i64(self.n, xw, w, r);
            let before = self.out.counters.inexact;
            let res = self.out.finish64(y, w)?;
            if inexact && self.out.counters.inexact == before {
                self.out.counters.inexact += 1;
            }
            return Ok(res);
        }
        let xw = (a as i128) << (w - self.inp.frac());
        let mut y = xw;
        let mut inexact = false;
        for bit in (0..top).rev() {
            let p = y * y;
            inexact |= p & ((1i128 << w) - 1) != 0;
            y = round_shift(p, w, r);
            if (self.n >> bit) & 1 != 0 {
                let p = y * xw;
                inexact |= p & ((1i128 << w) - 1) != 0;
                y = round_shift(p, w, r);
            }
        }
        let before = self.out.counters.inexact;
        let res = self.out.finish(y, w)?;
        if inexact && self.out.counters.inexact == before {
            self.out.counters.inexact += 1;
        }
        Ok(res)
    }

    /// The unit's constants for fused kernels: W ≤ 30 and n ≥ 1 (`None` otherwise).
    pub fn fast_op(&self) -> Option<PowSmFast> {
        if self.w > 30 || self.n == 0 {
            return None;
        }
        Some(PowSmFast {
            n: self.n,
            w: self.w,
            in_shift: self.w - self.inp.frac(),
            one: self.one,
            step: super::round::Rounder::new(self.w, self.out.r),
            out: self.out.fast_op(self.w)?,
        })
    }

    /// x^n as `(raw, inexact)` exactly as the checked [`PowSquareMultiply::pow`] counts it,
    /// for x in [0, 1] and W ≤ 30 (i64 steps) with an in-range result; nothing counted.
    /// `None` otherwise (then call `pow`).
    #[inline(always)]
    pub fn pow_try(&self, x: i64) -> Option<(i64, bool)> {
        let w = self.w;
        if w > 30 || !(0..=self.one).contains(&x) {
            return None;
        }
        if self.n == 0 {
            return self.out.try64(1i64 << w, w);
        }
        let r = self.out.r;
        // As in `pow`: y ≤ 2^W, every product below 2^62.
        let xw = x << (w - self.inp.frac());
        let (y, inexact) = sqmul_i64(self.n, xw, w, r);
        let (q, last) = self.out.try64(y, w)?;
        Some((q, inexact || last))
    }

    /// Documented bound in output LSBs: (n − 1)·δ·2^(out.frac − W) + δ, δ the mode's step bound
    /// (the final δ only when W > out.frac).
    pub fn bound_lsb(&self) -> f64 {
        let d = self.out.r.step_bound();
        let fo = self.out.fmt.frac() as i32;
        let prop = self.n.saturating_sub(1) as f64 * d * super::format::pow2(fo - self.w as i32);
        prop + if self.w as i32 > fo { d } else { 0.0 }
    }
}
unit_common!(PowSquareMultiply);

/// Square-and-multiply of `xw` = x·2^W on i64, each product rounded back to W fraction bits:
/// `(y, any product inexact)`. The callers guarantee x ∈ [0, 1] and W ≤ 30, so y ≤ 2^W and
/// every product stays below 2^62.
#[inline(always)]
fn sqmul_i64(n: u32, xw: i64, w: u32, r: super::Rounding) -> (i64, bool) {
    let top = 31 - n.leading_zeros();
    let mask = (1i64 << w) - 1;
    let mut y = xw;
    let mut inexact = false;
    for bit in (0..top).rev() {
        let p = y * y;
        inexact |= p & mask != 0;
        y = super::round::round_shift_i64(p, w, r);
        if (n >> bit) & 1 != 0 {
            let p = y * xw;
            inexact |= p & mask != 0;
            y = super::round::round_shift_i64(p, w, r);
        }
    }
    (y, inexact)
}

/// [`PowSquareMultiply::pow`]'s i64 path for fused kernels.
#[derive(Clone, Copy, Debug)]
pub struct PowSmFast {
    n: u32,
    w: u32,
    in_shift: u32,
    one: i64,
    step: super::round::Rounder,
    out: super::round::FastOp,
}

impl PowSmFast {
    /// x^n as the unit computes it; clears `ok` outside [0, 1] or where the result would not
    /// fit; counts one rounding event into `inexact` when any step or the output rounded.
    #[inline(always)]
    pub fn apply(&self, x: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        *ok &= (0..=self.one).contains(&x);
        let top = 31 - self.n.leading_zeros();
        // y ≤ 2^W: every product is below 2^62 (see `PowSquareMultiply::pow`).
        let xw = x.clamp(0, self.one) << self.in_shift;
        let mut y = xw;
        let mut dropped = false;
        for bit in (0..top).rev() {
            let (q, e) = self.step.round(y * y);
            dropped |= e;
            y = q;
            if (self.n >> bit) & 1 != 0 {
                let (q, e) = self.step.round(y * xw);
                dropped |= e;
                y = q;
            }
        }
        let mut last = 0u64;
        let q = self.out.apply(y, ok, &mut last);
        *inexact += (dropped || last != 0) as u64;
        let _ = self.w;
        q
    }
}

impl PowSmFast {
    /// [`PowSmFast::apply`] with fewer operations per step: the same value, `ok` and event.
    /// Every step's product p lies in [0, 2^62) (y ≤ 2^W, W ≤ 30), so the rounding is one add
    /// and shift, `(p + bias + ((p >> W) & lsb)) >> W` (the rounder's function wherever
    /// p + bias + 1 fits an i64), and the dropped bits of all steps are collected by OR and
    /// tested once.
    #[inline(always)]
    pub fn apply_lean(&self, x: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        *ok &= (0..=self.one).contains(&x);
        let xw = x.max(0).min(self.one) << self.in_shift;
        let (bias, lsb) = self.step.bias_lsb();
        let s = self.step.shift();
        let mask = ((1u64 << s) - 1) as i64;
        let mut y = xw;
        let mut dropped = 0i64;
        let mut bit = 31 - self.n.leading_zeros();
        while bit > 0 {
            bit -= 1;
            let p = y * y;
            dropped |= p;
            y = (p + bias + ((p >> s) & lsb)) >> s;
            if (self.n >> bit) & 1 != 0 {
                let p = y * xw;
                dropped |= p;
                y = (p + bias + ((p >> s) & lsb)) >> s;
            }
        }
        let mut last = 0u64;
        let q = self.out.apply(y, ok, &mut last);
        *inexact += (dropped & mask != 0 || last != 0) as u64;
        q
    }
}

/// Table power unit: 2^T + 1 entries e_i = x_i^n at x_i = i/2^T, each correctly rounded to
/// `entry_frac` fraction bits, built once per n; a lookup interpolates linearly between
/// the two neighbours of x exactly and rounds once into `out`.
#[derive(Clone, Debug)]
pub struct PowTable {
    inp: Format,
    n: u32,
    t: u32,
    we: u32,
    one: i64,
    table: Vec<u64>,
    out: OutStage,
}

impl PowTable {
    /// Default entry precision: out.frac + 4 guard bits, at most 62.
    pub fn default_entry_frac(out: Format) -> u32 {
        (out.frac() + 4).min(62)
    }

    /// Builds the unit and its table; needs 1 ≤ table_bits ≤ min(inp.frac, 20).
    pub fn new(
        inp: Format,
        out: Format,
        n: u32,
        table_bits: u32,
        entry_frac: u32,
        r: Rounding,
        o: Overflow,
    ) -> Result<PowTable, FormatError> {
        check_n("pow_table", n)?;
        if table_bits == 0 || table_bits > inp.frac() || table_bits > 20 {
            return Err(FormatError::Unit {
                unit: "pow_table",
                detail: format!(
                    "table bits {table_bits} must lie between 1 and min({}, 20)",
                    inp.frac()
                ),
            });
        }
        if entry_frac > 62 || entry_frac + inp.frac() > 120 {
            return Err(FormatError::Unit {
                unit: "pow_table",
                detail: format!("entry fraction {entry_frac} is too wide (at most 62, and 120 with the input's)"),
            });
        }
        let table = (0..=(1u64 << table_bits))
            .map(|i| pow_exact_raw(i, table_bits, n, entry_frac, r).0)
            .collect();
        Ok(PowTable {
            inp,
            n,
            t: table_bits,
            we: entry_frac,
            one: one_or_max(inp),
            table,
            out: OutStage::new("pow_table", out, r, o),
        })
    }

    /// The exponent.
    pub fn n(&self) -> u32 {
        self.n
    }

    /// Table address bits T (2^T + 1 entries).
    pub fn table_bits(&self) -> u32 {
        self.t
    }

    /// Entry fraction bits.
    pub fn entry_frac(&self) -> u32 {
        self.we
    }

    /// The table's entries (raw, `entry_frac` fraction bits), for golden vectors.
    pub fn entries(&self) -> &[u64] {
        &self.table
    }

    /// x^n by table lookup and linear interpolation.
    #[inline]
    pub fn pow(&mut self, x: i64) -> Result<i64, OverflowError> {
        debug_assert!(self.inp.contains(x));
        let a = clamp_unit_interval(&mut self.out, self.inp, self.one, x)?;
        let s = self.inp.frac() - self.t;
        let i = (a >> s) as usize;
        let rem = (a & ((1u64 << s) - 1)) as i128;
        let e0 = self.table[i] as i128;
        let v = if rem == 0 {
            e0 << s
        } else {
            (e0 << s) + (self.table[i + 1] as i128 - e0) * rem
        };
        self.out.finish(v, self.we + s)
    }

    /// x^n as `(raw, inexact)` exactly as the checked [`PowTable::pow`] counts it, for x in
    /// [0, 1] when the interpolation fits an i64 and the result is in range; nothing counted.
    /// `None` otherwise (then call `pow`).
    #[inline(always)]
    pub fn pow_try(&self, x: i64) -> Option<(i64, bool)> {
        let s = self.inp.frac() - self.t;
        if self.we + s > 60 || !(0..=self.one).contains(&x) {
            return None;
        }
        let a = x as u64;
        let i = (a >> s) as usize;
        let rem = (a & ((1u64 << s) - 1)) as i64;
        let e0 = self.table[i] as i64;
        // Entries are ≤ 2^we (x ≤ 1), so the sum stays below 2^(we + s + 1).
        let v = if rem == 0 {
            e0 << s
        } else {
            (e0 << s) + (self.table[i + 1] as i64 - e0) * rem
        };
        self.out.try64(v, self.we + s)
    }

    /// Documented bound in output LSBs: n(n−1)/8·2^(−2T)·2^out.frac (interpolation of a
    /// function with |f''| ≤ n(n−1)) + δ·2^(out.frac − entry_frac) (entries) + δ (output).
    pub fn bound_lsb(&self) -> f64 {
        let d = self.out.r.step_bound();
        let fo = self.out.fmt.frac() as i32;
        let n = self.n as f64;
        let interp = n * (n - 1.0).max(0.0) / 8.0 * super::format::pow2(fo - 2 * self.t as i32);
        let entries = d * super::format::pow2(fo - self.we as i32);
        let last = if (self.we + self.inp.frac() - self.t) as i32 > fo {
            d
        } else {
            0.0
        };
        interp + entries + last
    }
}
unit_common!(PowTable);

#[cfg(test)]
mod tests {
    use super::*;

    /// `apply_lean` is `apply`: value, `ok` and event, for every input of several units.
    #[test]
    fn lean_square_multiply_equals_apply() {
        let inp = Format::new(false, 1, 12).expect("format");
        for (out, n) in [
            ("u1.16", 1),
            ("u1.16", 2),
            ("u1.16", 7),
            ("u1.12", 64),
            ("u1.10", 97),
        ] {
            let out: Format = out.parse().expect("format");
            for r in Rounding::ALL {
                let w0 = PowSquareMultiply::default_work_frac(inp, out, n);
                for w in [w0, w0 + 3, 30] {
                    let u = PowSquareMultiply::new(inp, out, n, w, r, Overflow::Saturate)
                        .expect("unit");
                    let Some(f) = u.fast_op() else { continue };
                    for x in -3..=(1i64 << 12) + 3 {
                        let (mut ok0, mut e0, mut ok1, mut e1) = (true, 0, true, 0);
                        let want = f.apply(x, &mut ok0, &mut e0);
                        assert_eq!(f.apply_lean(x, &mut ok1, &mut e1), want, "{n} {w} {r} {x}");
                        assert_eq!((ok1, e1), (ok0, e0), "{n} {w} {r} {x}");
                    }
                }
            }
        }
    }
}
