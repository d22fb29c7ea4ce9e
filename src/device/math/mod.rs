//! A lane's arithmetic: the shared datapath with the per-frame fused kernels in front of it.
//!
//! Every kernel here returns exactly what the checked kernel of [`crate::shade`] returns and
//! leaves every counter as the checked kernel would: the fast path either proves its result
//! (every step in range on the i64 path; counts kept in [`FastCounts`] and local counters) or
//! declines having counted nothing, and then the checked kernel runs (saturating, counting or
//! erroring as configured). [`Math::flush`] adds the fast counts to the units before the
//! statistics are read.

use crate::fixed::mode::RoundMode;
use crate::fixed::mode::{HalfEven, HalfUp, Trunc};
use crate::fixed::round::{round_shift, round_shift_i64, FastOp, Rounder};
use crate::fixed::{Counters, Format, OverflowError, Rounding};
use crate::shade::datapath::{
    round_const, ConstRound, Datapath, DynRound, FastCounts, KernelTally, PhongMemo, PixelKernel,
    UNIT_SHIFT,
};
use crate::shade::frame::Frame;
use crate::shade::plane::Plane;
use crate::shade::setup::TriSetup;
use crate::shade::znorm::{self, Fallback, ZPlan, MAX_LEVELS};
use crate::shade::Class;

mod conv;
mod kernels;
mod memo;
mod plan;
#[cfg(test)]
mod tests;
mod zchain;

pub use conv::Conv;
use conv::*;
use memo::*;
pub use memo::{Memos, SpanKey};
use zchain::*;

/// One lane's datapath with its fast kernels and their pending counts.
#[derive(Debug, Clone)]
pub struct Math {
    /// The checked units and their counters.
    pub dp: Datapath,
    kernel: Option<PixelKernel>,
    /// The kernel's rounding where [`ConstRound`] computes it.
    uniform: Option<Rounding>,
    /// The memo kernels' pending counts.
    tally: KernelTally,
    fc: FastCounts,
    zlerp: Counters,
    zadd: Counters,
    znode: Counters,
    zsqrt: Counters,
    zrecip: Counters,
    /// The lerp's multiplier and adder stages (with the adder's alignments), where both are
    /// on their i64 paths.
    lerp_ops: Option<(FastOp, FastOp, u32, u32)>,
    /// The multiplier's rounding where [`Math::lerp_const`] computes the lerp: the adder is
    /// exact (no alignment, no shift) and the multiplier shifts by [`UNIT_SHIFT`].
    lerp_mode: Option<Rounding>,
    /// The node multiplier's stage, where it is on its i64 path.
    node_op: Option<FastOp>,
    /// Depth conversion.
    pub zconv: Conv,
    /// Gouraud colour conversion (to 8 bits).
    pub cconv: Conv,
    /// Normal-component conversion.
    pub nconv: Conv,
}

/// Runs a memo kernel method with the kernel's rounding as compile-time constants where
/// [`PixelKernel::uniform_rounding`] allows it.
macro_rules! by_rounding {
    ($u:expr, $k:ident . $f:ident ( $($a:expr),* )) => {
        match $u {
            Some(Rounding::HalfEven) => $k.$f::<ConstRound<HalfEven>>($($a),*),
            Some(Rounding::HalfUp) => $k.$f::<ConstRound<HalfUp>>($($a),*),
            Some(Rounding::Truncate) => $k.$f::<ConstRound<Trunc>>($($a),*),
            None => $k.$f::<DynRound>($($a),*),
        }
    };
}
pub(super) use by_rounding;

impl Math {
    /// The lane's arithmetic for frame `fr`.
    pub fn new(dp: Datapath, fr: &Frame) -> Math {
        let f = &dp.func;
        let g = f.gradient_extra_bits;
        let ri = f.rounding.interp;
        let fm = f.formats;
        let zconv = Conv::new(g, ri, 0, fm.depth.max_raw());
        let cconv = Conv::new(g + fm.color.frac(), ri, 0, 255);
        let nconv = Conv::new(g, ri, fm.normal.min_raw(), fm.normal.max_raw());
        let kernel = dp.pixel_kernel(fr);
        let uniform = kernel.as_ref().and_then(|k| k.uniform_rounding());
        let lerp_ops = match (dp.zlerp.fast_op(), dp.zadd.fast_op()) {
            (Some(m), Some((a, sa, sb))) => Some((m, a, sa, sb)),
            _ => None,
        };
        let rn = f.rounding.normalize;
        let lerp_mode = lerp_ops.and_then(|(m, a, sa, sb)| {
            let r16 = Rounder::new(UNIT_SHIFT, rn);
            (m.rounder.shift() == UNIT_SHIFT
                && m.rounder.bias_lsb() == r16.bias_lsb()
                && a.rounder.shift() == 0
                && sa == 0
                && sb == 0)
                .then_some(rn)
        });
        Math {
            kernel,
            uniform,
            lerp_mode,
            tally: KernelTally::default(),
            fc: FastCounts::default(),
            zlerp: Counters::default(),
            zadd: Counters::default(),
            znode: Counters::default(),
            zsqrt: Counters::default(),
            zrecip: Counters::default(),
            lerp_ops,
            node_op: dp.znode.fast_op(),
            dp,
            zconv,
            cconv,
            nconv,
        }
    }

    /// True when every pixel of triangle `seq` (set-up `s`, pixel box `b`, which holds every
    /// pixel its items emit) converts its depth and its colour or normal components in
    /// range: then the interpolator rounds them with [`Conv::round_bare`] (no clamp, no
    /// saturation to count) and steps them in i64. Memoised by `seq` in `mm`.
    #[inline]
    pub fn tri_in_range(
        &self,
        mm: &mut Memos,
        seq: u32,
        s: &TriSetup,
        b: (i64, i64, i64, i64),
    ) -> bool {
        let e = &mut mm.tri[seq as usize % TRI_MEMO];
        if e.0 != seq as u64 {
            *e = (seq as u64, self.prove_tri(s, b));
        }
        e.1
    }

    #[inline(never)]
    fn prove_tri(&self, s: &TriSetup, b: (i64, i64, i64, i64)) -> bool {
        let a = s.geom.anchor;
        let attrs = match s.class {
            Class::Flat => return self.zconv.plane_in_range(&s.depth, a, b),
            Class::Gouraud => (&s.color, &self.cconv),
            Class::Phong => (&s.normal, &self.nconv),
        };
        self.zconv.plane_in_range(&s.depth, a, b)
            && attrs.0.iter().all(|p| attrs.1.plane_in_range(p, a, b))
    }

    /// Adds the pending fast counts to the units (idempotent: the pending counts are zeroed).
    pub fn flush(&mut self) {
        self.tally.commit(&mut self.fc);
        self.dp.add_fast_counts(&self.fc);
        self.dp.zlerp.add_fast_counts(&self.zlerp);
        self.dp.zadd.add_fast_counts(&self.zadd);
        self.dp.znode.add_fast_counts(&self.znode);
        self.dp.zsqrt.add_fast_counts(&self.zsqrt);
        self.dp.zrecip.add_fast_counts(&self.zrecip);
        self.tally = KernelTally::default();
        self.fc = FastCounts::default();
        self.zlerp = Counters::default();
        self.zadd = Counters::default();
        self.znode = Counters::default();
        self.zsqrt = Counters::default();
        self.zrecip = Counters::default();
    }
}
