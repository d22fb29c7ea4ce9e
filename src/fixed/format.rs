//! Run-time fixed-point formats (`s1.15`, `u8.8`), rounding modes and overflow policies.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::round::round_shift;

/// Widest raw value allowed: raw values fit an `i64` and any product of two fits an `i128`.
pub const MAX_WIDTH: u32 = 62;

/// A fixed-point format chosen at run time: value = raw · 2^−frac_bits.
///
/// `int_bits` excludes the sign bit; the total width is `signed + int_bits + frac_bits`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Format {
    /// Two's complement (true) or unsigned (false).
    pub signed: bool,
    /// Integer bits, not counting the sign bit.
    pub int_bits: u8,
    /// Fraction bits.
    pub frac_bits: u8,
}

/// Why a format string, a format or a unit configuration was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FormatError {
    /// The string is not `s<int>.<frac>` or `u<int>.<frac>`.
    #[error("bad fixed-point format \"{0}\": expected s<int>.<frac> or u<int>.<frac> (e.g. s1.14, u8.8) with a total width of 1 to 62 bits")]
    BadString(String),
    /// The format is wider than 62 bits or has no bits at all.
    #[error("fixed-point format {signed}{int}.{frac} has width {width}; widths must be 1 to 62 bits", signed = if *.signed { "s" } else { "u" })]
    BadWidth {
        /// Signedness of the rejected format.
        signed: bool,
        /// Integer bits of the rejected format.
        int: u32,
        /// Fraction bits of the rejected format.
        frac: u32,
        /// Its total width.
        width: u32,
    },
    /// A raw value lies outside its format's range.
    #[error("raw value {raw} is outside format {fmt} (range {min}..={max})")]
    OutOfRange {
        /// The rejected raw value.
        raw: i64,
        /// The format it was checked against.
        fmt: Format,
        /// The format's smallest raw value.
        min: i64,
        /// The format's largest raw value.
        max: i64,
    },
    /// A unit cannot be built with these formats (exact arithmetic would not fit 128 bits, etc.).
    #[error("{unit}: {detail}")]
    Unit {
        /// The unit being built.
        unit: &'static str,
        /// What is wrong with its configuration.
        detail: String,
    },
}

impl Format {
    /// Builds a format, rejecting widths of 0 or above 62 bits.
    pub fn new(signed: bool, int_bits: u32, frac_bits: u32) -> Result<Format, FormatError> {
        let width = signed as u32 + int_bits + frac_bits;
        if width == 0 || width > MAX_WIDTH {
            return Err(FormatError::BadWidth {
                signed,
                int: int_bits,
                frac: frac_bits,
                width,
            });
        }
        Ok(Format {
            signed,
            int_bits: int_bits as u8,
            frac_bits: frac_bits as u8,
        })
    }

    /// Unsigned format `u<int>.<frac>` for compile-time constants; panics on a bad width.
    pub const fn u(int_bits: u8, frac_bits: u8) -> Format {
        assert!(
            int_bits as u32 + frac_bits as u32 <= MAX_WIDTH
                && int_bits as u32 + frac_bits as u32 > 0
        );
        Format {
            signed: false,
            int_bits,
            frac_bits,
        }
    }

    /// Signed format `s<int>.<frac>` for compile-time constants; panics on a bad width.
    pub const fn s(int_bits: u8, frac_bits: u8) -> Format {
        assert!(1 + int_bits as u32 + frac_bits as u32 <= MAX_WIDTH);
        Format {
            signed: true,
            int_bits,
            frac_bits,
        }
    }

    /// Total width in bits, sign included.
    #[inline]
    pub const fn width(self) -> u32 {
        self.signed as u32 + self.int_bits as u32 + self.frac_bits as u32
    }

    /// Fraction bits as `u32`.
    #[inline]
    pub const fn frac(self) -> u32 {
        self.frac_bits as u32
    }

    /// Smallest raw value: −2^(int+frac) if signed, else 0.
    #[inline]
    pub const fn min_raw(self) -> i64 {
        if self.signed {
            -(1i64 << (self.int_bits as u32 + self.frac_bits as u32))
        } else {
            0
        }
    }

    /// Largest raw value: 2^(int+frac) − 1.
    #[inline]
    pub const fn max_raw(self) -> i64 {
        (1i64 << (self.int_bits as u32 + self.frac_bits as u32)) - 1
    }

    /// Weight of one LSB, 2^−frac (exact).
    #[inline]
    pub fn lsb(self) -> f64 {
        pow2(-(self.frac_bits as i32))
    }

    /// Raw value of 1.0, if the format can represent it.
    #[inline]
    pub fn one_raw(self) -> Option<i64> {
        let one = 1i64 << self.frac_bits;
        (one <= self.max_raw()).then_some(one)
    }

    /// True when `raw` lies in the format's range.
    #[inline]
    pub const fn contains(self, raw: i64) -> bool {
        raw >= self.min_raw() && raw <= self.max_raw()
    }

    /// Checks that `raw` lies in the format's range.
    pub fn check(self, raw: i64) -> Result<i64, FormatError> {
        if self.contains(raw) {
            Ok(raw)
        } else {
            Err(FormatError::OutOfRange {
                raw,
                fmt: self,
                min: self.min_raw(),
                max: self.max_raw(),
            })
        }
    }

    /// Converts an f64 exactly: x·2^frac is formed without error (the f64's own mantissa and
    /// exponent), then rounded with `r` by integer logic, then saturated to the range.
    ///
    /// Returns the raw value and whether it saturated. NaN converts to 0 and counts as
    /// saturated; ±∞ saturate to max/min.
    pub fn from_f64(self, x: f64, r: Rounding) -> (i64, bool) {
        if x.is_nan() {
            return (0, true);
        }
        if x.is_infinite() {
            return if x > 0.0 {
                (self.max_raw(), true)
            } else {
                (self.min_raw(), true)
            };
        }
        let bits = x.to_bits();
        let neg = bits >> 63 != 0;
        let exp = ((bits >> 52) & 0x7ff) as i32;
        let frac = bits & ((1u64 << 52) - 1);
        let (m, e) = if exp == 0 {
            (frac, -1074)
        } else {
            (frac | (1u64 << 52), exp - 1075)
        };
        let v: i128 = if neg { -(m as i128) } else { m as i128 };
        let k = e + self.frac_bits as i32;
        let scaled: i128 = if m == 0 {
            0
        } else if k >= 0 {
            if k > 70 {
                // Far beyond any 62-bit range: saturate without forming the value.
                return if neg {
                    (self.min_raw(), true)
                } else {
                    (self.max_raw(), true)
                };
            }
            v << k
        } else {
            round_shift(v, (-k) as u32, r)
        };
        if scaled > self.max_raw() as i128 {
            (self.max_raw(), true)
        } else if scaled < self.min_raw() as i128 {
            (self.min_raw(), true)
        } else {
            (scaled as i64, false)
        }
    }

    /// [`Format::from_f64`] where it neither saturates nor meets NaN or ±∞: `Some(raw)`,
    /// the same value; `None` otherwise (then call `from_f64`). x·2^frac is exact in f64
    /// (a power-of-two scaling that neither overflows nor, growing, underflows); below 2^62
    /// its integer part and fraction are exact (Sterbenz), and the rounding decides on them.
    #[inline]
    pub fn from_f64_try(self, x: f64, r: Rounding) -> Option<i64> {
        let y = x * pow2(self.frac_bits as i32);
        // NaN fails this test too.
        let in_range = y.abs() < 4_611_686_018_427_387_904.0;
        if !in_range {
            return None;
        }
        let i = y as i64;
        let f = y - i as f64;
        // round(y) from i = trunc(y) and f = y − i ∈ (−1, 1), same sign as y: an up-step
        // (only for f ≥ 0) minus a down-step (only for f < 0), with non-short-circuit `&`/`|`
        // so the sign of the value (data, not a pattern) costs no branch. HalfEven below
        // zero: floor = i − 1 with fraction f + 1 rounds back up unless f < −1/2, or
        // f = −1/2 with i − 1 even (i odd).
        let odd = i & 1 != 0;
        let q = match r {
            Rounding::Truncate => i - (f < 0.0) as i64,
            Rounding::HalfUp => i + (f >= 0.5) as i64 - (f < -0.5) as i64,
            Rounding::HalfEven => {
                i + ((f > 0.5) | ((f == 0.5) & odd)) as i64
                    - ((f < -0.5) | ((f == -0.5) & odd)) as i64
            }
        };
        self.contains(q).then_some(q)
    }

    /// Converts a raw value to f64: raw · 2^−frac, rounded to nearest-even by the IEEE
    /// integer-to-float conversion (exact for widths up to 53 bits).
    #[inline]
    pub fn to_f64(self, raw: i64) -> f64 {
        raw as f64 * self.lsb()
    }
}

/// 2^e as an f64, exact for −1074 ≤ e ≤ 1023 (no libm).
pub fn pow2(e: i32) -> f64 {
    if e >= -1022 {
        f64::from_bits(((e + 1023) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (e + 1074).max(0))
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}{}.{}",
            if self.signed { "s" } else { "u" },
            self.int_bits,
            self.frac_bits
        )
    }
}

impl FromStr for Format {
    type Err = FormatError;

    fn from_str(s: &str) -> Result<Format, FormatError> {
        let bad = || FormatError::BadString(s.to_string());
        let signed = match s.as_bytes().first() {
            Some(b's') | Some(b'S') => true,
            Some(b'u') | Some(b'U') => false,
            _ => return Err(bad()),
        };
        let (i, f) = s[1..].split_once('.').ok_or_else(bad)?;
        let digits =
            |t: &str| !t.is_empty() && t.len() <= 3 && t.bytes().all(|c| c.is_ascii_digit());
        if !digits(i) || !digits(f) {
            return Err(bad());
        }
        let int: u32 = i.parse().map_err(|_| bad())?;
        let frac: u32 = f.parse().map_err(|_| bad())?;
        Format::new(signed, int, frac).map_err(|_| bad())
    }
}

impl Serialize for Format {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Format {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Format, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// How discarded low bits are rounded (defined on two's complement bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rounding {
    /// Drop the bits: floor, i.e. toward −∞ (not toward zero).
    Truncate,
    /// Nearest; a tie (dropped bits exactly 10…0) goes up, toward +∞.
    HalfUp,
    /// Nearest; a tie goes to the even neighbour (IEEE default).
    HalfEven,
}

impl Rounding {
    /// All three modes, for sweeps and tests.
    pub const ALL: [Rounding; 3] = [Rounding::Truncate, Rounding::HalfUp, Rounding::HalfEven];

    /// The serde/CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Rounding::Truncate => "truncate",
            Rounding::HalfUp => "half_up",
            Rounding::HalfEven => "half_even",
        }
    }

    /// Largest error of one rounding step in LSBs of the result (truncate: strictly below 1).
    pub fn step_bound(self) -> f64 {
        match self {
            Rounding::Truncate => 1.0,
            _ => 0.5,
        }
    }
}

impl fmt::Display for Rounding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Rounding {
    type Err = String;

    fn from_str(s: &str) -> Result<Rounding, String> {
        match s {
            "truncate" => Ok(Rounding::Truncate),
            "half_up" => Ok(Rounding::HalfUp),
            "half_even" => Ok(Rounding::HalfEven),
            _ => Err(format!(
                "bad rounding mode \"{s}\": expected truncate, half_up or half_even"
            )),
        }
    }
}

/// What a unit does when a result does not fit its output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Overflow {
    /// Clamp to the nearest representable value and count a saturation.
    Saturate,
    /// Return an [`OverflowError`](super::OverflowError).
    Error,
}

impl fmt::Display for Overflow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Overflow::Saturate => "saturate",
            Overflow::Error => "error",
        })
    }
}

impl FromStr for Overflow {
    type Err = String;

    fn from_str(s: &str) -> Result<Overflow, String> {
        match s {
            "saturate" => Ok(Overflow::Saturate),
            "error" => Ok(Overflow::Error),
            _ => Err(format!(
                "bad overflow policy \"{s}\": expected saturate or error"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_f64_try_equals_from_f64() {
        let formats: Vec<Format> = ["s1.16", "u0.24", "u8.8", "s1.14", "u1.0", "s20.40", "u2.60"]
            .iter()
            .map(|f| f.parse().expect("valid format"))
            .collect();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let (mut taken, mut declined) = (0u32, 0u32);
        let mut check = |f: Format, x: f64| {
            for r in Rounding::ALL {
                let (want, sat) = f.from_f64(x, r);
                match f.from_f64_try(x, r) {
                    Some(q) => {
                        assert!(!sat && q == want, "{f} {x:e} {r}: {q} vs {want}");
                        taken += 1;
                    }
                    None => {
                        // Declined only where the checked path saturates or meets NaN/±∞ or
                        // a value beyond 2^62 LSBs.
                        let y = x * pow2(f.frac() as i32);
                        let small = y.abs() < 4.6e18;
                        assert!(sat || !small, "{f} {x:e} {r} declined");
                        declined += 1;
                    }
                }
            }
        };
        let specials = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE / 3.0,
            1e-310,
            1.0,
            -1.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            1.0 - f64::EPSILON / 2.0,
            -(1.0 - f64::EPSILON / 2.0),
            4_611_686_018_427_387_904.0,
            -4_611_686_018_427_387_904.0,
            1e300,
        ];
        for &f in &formats {
            for &x in &specials {
                check(f, x);
                check(f, x * f.lsb());
            }
            // Ties and near-ties in LSBs: k/2 and k/2 ± the smallest step.
            for k in -40i64..=40 {
                let t = k as f64 * 0.5 * f.lsb();
                check(f, t);
                check(f, f64::from_bits(t.to_bits() + 1));
                if t != 0.0 {
                    check(f, f64::from_bits(t.to_bits() - 1));
                }
            }
            for _ in 0..20_000 {
                // Random magnitudes around the format's range, random mantissas and signs.
                let e = (next() % 80) as i32 - 70 + f.int_bits as i32;
                let m = 1.0 + (next() >> 11) as f64 / (1u64 << 53) as f64;
                let x = if next() & 1 == 0 { m } else { -m } * pow2(e);
                check(f, x);
                // Arbitrary bit patterns, including subnormals and NaNs.
                check(f, f64::from_bits(next()));
            }
        }
        assert!(taken > 100_000 && declined > 1_000, "{taken} {declined}");
    }
}
