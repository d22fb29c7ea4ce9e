//! A lane's arithmetic: the shared datapath with the per-frame fused kernels in front of it.
//!
//! Every kernel here returns exactly what the checked kernel of [`crate::shade`] returns and
//! leaves every counter as the checked kernel would: the fast path either proves its result
//! (every step in range on the i64 path; counts kept in [`FastCounts`] and local counters) or
//! declines having counted nothing, and then the checked kernel runs (saturating, counting or
//! erroring as configured). [`Math::flush`] adds the fast counts to the units before the
//! statistics are read.

use crate::fixed::round::{round_shift, round_shift_i64, Rounder};
use crate::fixed::{Counters, Format, OverflowError, Rounding};
use crate::shade::datapath::{Datapath, FastCounts, PixelKernel};
use crate::shade::frame::Frame;
use crate::shade::znorm::{self, Fallback, ZPlan, MAX_LEVELS};

/// [`crate::fixed::round::requantize`] of `v · 2^−from` into `to` on i64, when the result is
/// in range: `(raw, inexact)`; `None` where the checked conversion would saturate or the
/// shift leaves the i64 path (then the checked conversion runs).
#[inline(always)]
fn requant64(v: i64, from: u32, to: Format, r: Rounding) -> Option<(i64, bool)> {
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
    shift: u32,
    r: Rounding,
    /// The i64 rounder (valid when `shift ≤ 63`).
    rounder: Option<Rounder>,
    lo: i64,
    hi: i64,
}

impl Conv {
    /// The conversion by `shift` bits with `r` into `[lo, hi]`.
    pub fn new(shift: u32, r: Rounding, lo: i64, hi: i64) -> Conv {
        Conv {
            shift,
            r,
            rounder: (shift <= 63).then(|| Rounder::new(shift, r)),
            lo,
            hi,
        }
    }

    /// The converted value; `sat` counts a clamp.
    #[inline(always)]
    pub fn apply(&self, v: i128, sat: &mut u64) -> i64 {
        // The i64 rounder is `round_shift` for every i64, so only the width is checked.
        let q = match self.rounder {
            Some(rd) if v as i64 as i128 == v => rd.round(v as i64).0 as i128,
            _ => round_shift(v, self.shift, self.r),
        };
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

/// One lane's datapath with its fast kernels and their pending counts.
#[derive(Debug, Clone)]
pub struct Math {
    /// The checked units and their counters.
    pub dp: Datapath,
    kernel: Option<PixelKernel>,
    fc: FastCounts,
    zlerp: Counters,
    zadd: Counters,
    znode: Counters,
    /// Depth conversion.
    pub zconv: Conv,
    /// Gouraud colour conversion (to 8 bits).
    pub cconv: Conv,
    /// Normal-component conversion.
    pub nconv: Conv,
}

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
        Math {
            kernel: dp.pixel_kernel(fr),
            dp,
            fc: FastCounts::default(),
            zlerp: Counters::default(),
            zadd: Counters::default(),
            znode: Counters::default(),
            zconv,
            cconv,
            nconv,
        }
    }

    /// [`Datapath::normalize_exact`].
    #[inline]
    pub fn normalize(&mut self, n: [i64; 3]) -> Result<[i64; 3], OverflowError> {
        let fast = match &self.kernel {
            Some(k) => k.normalize(n, &mut self.fc),
            None => self.dp.normalize_fast(n, &mut self.fc),
        };
        match fast {
            Some(u) => Ok(u),
            None => self.dp.normalize_exact(n),
        }
    }

    /// [`Datapath::pixel_color`].
    #[inline]
    pub fn color(&mut self, n: [i64; 3], fr: &Frame) -> Result<([u8; 3], bool), OverflowError> {
        let fast = match &self.kernel {
            Some(k) => k.color(n, &mut self.fc),
            None => self.dp.pixel_color_fast(n, fr, &mut self.fc),
        };
        match fast {
            Some(r) => Ok(r),
            None => self.dp.pixel_color(n, fr),
        }
    }

    /// [`crate::shade::znorm::lerp`].
    #[inline]
    pub fn lerp(&mut self, nl: [i64; 3], nr: [i64; 3], u: i64) -> Result<[i64; 3], OverflowError> {
        let dp = &self.dp;
        let mut out = [0i64; 3];
        let (mut e0, mut e1) = (0u64, 0u64);
        let mut ok = true;
        for c in 0..3 {
            match dp.zlerp.mul_try(nr[c] - nl[c], u) {
                Some((d, i0)) => match dp.zadd.add_try(nl[c], d) {
                    Some((s, i1)) => {
                        out[c] = s;
                        e0 += i0 as u64;
                        e1 += i1 as u64;
                    }
                    None => ok = false,
                },
                None => ok = false,
            }
        }
        if ok {
            self.zlerp.ops += 3;
            self.zlerp.inexact += e0;
            self.zadd.ops += 3;
            self.zadd.inexact += e1;
            return Ok(out);
        }
        crate::shade::znorm::lerp(&mut self.dp, nl, nr, u)
    }

    /// [`crate::shade::znorm::node`].
    #[inline]
    pub fn node(&mut self, l: [i64; 3], r: [i64; 3], w: i64) -> Result<[i64; 3], OverflowError> {
        let dp = &self.dp;
        let mut out = [0i64; 3];
        let mut e = 0u64;
        let mut ok = true;
        for c in 0..3 {
            match dp.znode.mul_try(l[c] + r[c], w) {
                Some((v, i)) => {
                    out[c] = v;
                    e += i as u64;
                }
                None => ok = false,
            }
        }
        if ok {
            self.znode.ops += 3;
            self.znode.inexact += e;
            return Ok(out);
        }
        crate::shade::znorm::node(&mut self.dp, l, r, w)
    }

    /// [`crate::shade::znorm::plan`]: the same plan and counts on the units' i64 paths,
    /// else (some step would saturate, error or leave i64) the checked plan from scratch.
    #[inline]
    pub fn plan(
        &mut self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
    ) -> Result<ZPlan, OverflowError> {
        if len > 1 {
            if let Some(p) = self.plan_fast(fr, na, nb, len) {
                return Ok(p);
            }
        }
        znorm::plan(&mut self.dp, fr, na, nb, len)
    }

    /// The checked plan's steps in the same order, each by its unit's `*_try`; counts are
    /// gathered locally and committed only when every step succeeded.
    fn plan_fast(&mut self, fr: &Frame, na: [i64; 3], nb: [i64; 3], len: u32) -> Option<ZPlan> {
        let dp = &self.dp;
        let (c, dot_inexact) = dp.dot.dot_try(na, nb)?;
        let mut p = ZPlan {
            levels: 0,
            fallback: None,
            recips: [0; MAX_LEVELS + 1],
        };
        let mut conv_inexact = 0u64;
        let mut sq = Counters::default();
        let mut rc = Counters::default();
        if c < fr.fallback_cos {
            p.fallback = Some(Fallback::Antiparallel);
        } else {
            let fd = dp.func.formats.dot.frac();
            let fz = dp.func.formats.znorm_z.frac();
            if fd > 60 || fz > 60 {
                return None;
            }
            let zin = dp.zsqrt.in_format();
            let rn = dp.func.rounding.normalize;
            let zs = &dp.zsqrt;
            #[inline(always)]
            fn zstep(
                zs: &crate::fixed::SqrtUnit,
                zin: Format,
                rn: Rounding,
                v: i64,
                from: u32,
                conv_inexact: &mut u64,
                sq: &mut Counters,
            ) -> Option<i64> {
                let (arg, ai) = requant64(v, from, zin, rn)?;
                let (z, zi) = zs.sqrt_try(arg)?;
                *conv_inexact += ai as u64;
                sq.ops += 1;
                sq.inexact += zi as u64;
                Some(z)
            }
            let kmax = znorm::max_levels(len);
            let mut z = zstep(
                zs,
                zin,
                rn,
                ((2i64 << fd) + 2 * c).max(0),
                fd,
                &mut conv_inexact,
                &mut sq,
            )?;
            let mut k = 0u32;
            while !znorm::reached(fr, z) {
                if k == kmax {
                    p.fallback = Some(Fallback::DepthLimit);
                    break;
                }
                k += 1;
                let (r, ri) = dp.zrecip.recip_try(z)?;
                rc.ops += 1;
                rc.inexact += ri as u64;
                p.recips[k as usize] = r;
                z = zstep(
                    zs,
                    zin,
                    rn,
                    (2i64 << fz) + z,
                    fz,
                    &mut conv_inexact,
                    &mut sq,
                )?;
            }
            if p.fallback.is_none() {
                p.levels = k;
            }
        }
        let dp = &mut self.dp;
        dp.dot.add_fast_counts(&Counters {
            ops: 1,
            saturations: 0,
            inexact: dot_inexact as u64,
        });
        dp.convert.inexact += conv_inexact;
        dp.roots += sq.ops;
        dp.zsqrt.add_fast_counts(&sq);
        dp.zrecip.add_fast_counts(&rc);
        Some(p)
    }

    /// Adds the pending fast counts to the units (idempotent: the pending counts are zeroed).
    pub fn flush(&mut self) {
        self.dp.add_fast_counts(&self.fc);
        self.dp.zlerp.add_fast_counts(&self.zlerp);
        self.dp.zadd.add_fast_counts(&self.zadd);
        self.dp.znode.add_fast_counts(&self.znode);
        self.fc = FastCounts::default();
        self.zlerp = Counters::default();
        self.zadd = Counters::default();
        self.znode = Counters::default();
    }
}
