//! `Fx`: a raw value tagged with its format, for the general API and tests (the units work
//! on bare raw values).

use std::cmp::Ordering;
use std::fmt;

use super::format::{Format, FormatError, Overflow, Rounding};
use super::round::{requantize, Event, OverflowError};

/// A fixed-point value: `raw · 2^−fmt.frac_bits`, with `raw` always inside `fmt`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Fx {
    raw: i64,
    fmt: Format,
}

impl Fx {
    /// Checked constructor: `raw` must lie in `fmt`.
    pub fn new(raw: i64, fmt: Format) -> Result<Fx, FormatError> {
        fmt.check(raw).map(|raw| Fx { raw, fmt })
    }

    /// Converts an f64 with rounding `r`, saturating; returns the value and "saturated".
    pub fn from_f64(x: f64, fmt: Format, r: Rounding) -> (Fx, bool) {
        let (raw, sat) = fmt.from_f64(x, r);
        (Fx { raw, fmt }, sat)
    }

    /// The raw two's complement integer.
    pub fn raw(self) -> i64 {
        self.raw
    }

    /// The format.
    pub fn fmt(self) -> Format {
        self.fmt
    }

    /// The value as f64 (exact up to 53 bits of width).
    pub fn to_f64(self) -> f64 {
        self.fmt.to_f64(self.raw)
    }

    /// Converts into another format with one rounding and the policy `o`.
    pub fn convert(
        self,
        to: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<(Fx, Event), OverflowError> {
        let (raw, ev) = requantize("convert", self.raw as i128, self.fmt.frac(), to, r, o)?;
        Ok((Fx { raw, fmt: to }, ev))
    }

    fn aligned(self, other: Fx) -> (i128, i128, u32) {
        let f = self.fmt.frac().max(other.fmt.frac());
        (
            (self.raw as i128) << (f - self.fmt.frac()),
            (other.raw as i128) << (f - other.fmt.frac()),
            f,
        )
    }

    /// Exact sum rounded once into `out`.
    pub fn add(
        self,
        other: Fx,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<(Fx, Event), OverflowError> {
        let (a, b, f) = self.aligned(other);
        let (raw, ev) = requantize("add", a + b, f, out, r, o)?;
        Ok((Fx { raw, fmt: out }, ev))
    }

    /// Exact difference rounded once into `out`.
    pub fn sub(
        self,
        other: Fx,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<(Fx, Event), OverflowError> {
        let (a, b, f) = self.aligned(other);
        let (raw, ev) = requantize("sub", a - b, f, out, r, o)?;
        Ok((Fx { raw, fmt: out }, ev))
    }

    /// Exact product rounded once into `out`.
    pub fn mul(
        self,
        other: Fx,
        out: Format,
        r: Rounding,
        o: Overflow,
    ) -> Result<(Fx, Event), OverflowError> {
        let p = self.raw as i128 * other.raw as i128;
        let (raw, ev) = requantize("mul", p, self.fmt.frac() + other.fmt.frac(), out, r, o)?;
        Ok((Fx { raw, fmt: out }, ev))
    }

    /// Exact comparison of the real values (formats may differ).
    pub fn cmp_value(self, other: Fx) -> Ordering {
        let (a, b, _) = self.aligned(other);
        a.cmp(&b)
    }
}

impl fmt::Display for Fx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({}:{:#x})", self.to_f64(), self.fmt, self.raw)
    }
}
