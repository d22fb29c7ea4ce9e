//! How the memo kernels round: each unit's run-time rounder, or shifts and a mode fixed at
//! compile time.

use super::*;

/// How the memo kernels round: through each unit's run-time [`Rounder`] ([`DynRound`]), or
/// by shifts and a mode fixed at compile time ([`ConstRound`], for frames whose units all
/// shift by the same amounts with one mode: see [`PixelKernel::uniform_rounding`]). The same
/// function either way; the constant form keeps shifts and biases as immediates.
pub trait KernelRound {
    /// A normaliser or lighting unit's output stage ([`FastOp::apply`]).
    fn apply(op: &FastOp, v: i64, ok: &mut bool, inexact: &mut u64) -> i64;
    /// The 8-bit output rounding (no events).
    fn out(r: &Rounder, v: i64) -> i64;
}

/// Run-time shifts: each unit's own rounder.
#[derive(Debug, Clone, Copy)]
pub struct DynRound;

impl KernelRound for DynRound {
    #[inline(always)]
    fn apply(op: &FastOp, v: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        op.apply(v, ok, inexact)
    }
    #[inline(always)]
    fn out(r: &Rounder, v: i64) -> i64 {
        r.round(v).0
    }
}

/// Compile-time shifts: every unit shifts by [`UNIT_SHIFT`], the output by [`OUT_SHIFT`],
/// all with mode `R` (the caller checked [`PixelKernel::uniform_rounding`]).
#[derive(Debug, Clone, Copy)]
pub struct ConstRound<R>(std::marker::PhantomData<R>);

/// The shift of every unit under [`ConstRound`] (the default formats' 16 fraction bits).
pub const UNIT_SHIFT: u32 = 16;
/// The output shift under [`ConstRound`] (the default accumulator's 8 fraction bits).
pub const OUT_SHIFT: u32 = 8;

/// `round(v / 2^S)` with mode `R`, S ≥ 1: [`Rounder::round`] with constant shift and bias.
#[inline(always)]
pub fn round_const<R: RoundMode, const S: u32>(v: i64) -> (i64, bool) {
    let (bias, lsb) = match R::MODE {
        Rounding::Truncate => (0u64, 0u64),
        Rounding::HalfUp => (1u64 << (S - 1), 0),
        Rounding::HalfEven => ((1u64 << (S - 1)) - 1, 1),
    };
    let q = v >> S;
    let rem = (v as u64) & ((1u64 << S) - 1);
    let up = (rem + bias + ((q as u64) & lsb)) >> S;
    (q + up as i64, rem != 0)
}

impl<R: RoundMode> KernelRound for ConstRound<R> {
    #[inline(always)]
    fn apply(op: &FastOp, v: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        let (q, e) = round_const::<R, UNIT_SHIFT>(v);
        *inexact += e as u64;
        *ok &= (q.wrapping_sub(op.lo) as u64) <= (op.hi.wrapping_sub(op.lo) as u64);
        q
    }
    #[inline(always)]
    fn out(_: &Rounder, v: i64) -> i64 {
        round_const::<R, OUT_SHIFT>(v).0
    }
}
