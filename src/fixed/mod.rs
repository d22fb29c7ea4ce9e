//! Run-time fixed-point formats and the hardware arithmetic primitives built on them.
//!
//! Layers: [`Format`] / [`Rounding`] / [`Overflow`] (what a number is and how it is rounded),
//! [`round_shift`] and [`requantize`] (the one rounding core), [`Fx`] (a tagged value for the
//! general API), and the units — hardware blocks on raw `i64` values holding their formats,
//! rounding, overflow policy and [`Counters`]. The bit-level definitions are in
//! docs/arithmetic.md.
//!
//! Speed: a unit's format checks are precomputed at construction; a per-pixel loop over a
//! triangle proven not to overflow calls the `*_fast::<R>` methods inside one
//! [`with_rounding!`](crate::with_rounding) dispatch and adds its operation count afterwards.

pub mod counters;
pub mod div;
pub mod dot;
pub mod format;
pub mod ops;
pub mod oracle;
pub mod pow;
pub mod round;
pub mod selftest;
pub mod sqrt;
pub mod value;

pub use counters::Counters;
pub use div::{DivUnit, RecipUnit};
pub use dot::Dot3Unit;
pub use format::{pow2, Format, FormatError, Overflow, Rounding, MAX_WIDTH};
pub use ops::{AddUnit, ClampUnit, CmpUnit, MulUnit, ShiftUnit};
pub use pow::{
    pow_exact_raw, pow_exact_raw_from, PowExact, PowSmFast, PowSquareMultiply, PowTable, MAX_N,
};
pub use round::{
    div_round, is_inexact, mode, requantize, round_shift, round_shift_i64, round_shift_sticky,
    Event, FastOp, OutStage, OverflowError, Rounder,
};
pub use selftest::{selftest, SelftestOptions, UnitFormats, UnitReport};
pub use sqrt::{isqrt_u128, RsqrtFast, RsqrtUnit, SqrtUnit};
pub use value::Fx;
