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
    /// The i64 rounder (used when `fast`).
    rounder: Rounder,
    /// `shift ≤ 63`: the i64 rounder is `round_shift` for every i64 value.
    fast: bool,
    /// `shift ≤ 62`: [`Conv::round_bare`] is the rounding for every |v| < 2^62.
    bare: bool,
    /// The rounder's constants for [`Conv::round_bare`].
    bias: i64,
    /// See `bias`.
    lsb: i64,
    lo: i64,
    hi: i64,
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
    fn plane_in_range(&self, p: &Plane, a: (i64, i64), b: (i64, i64, i64, i64)) -> bool {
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
    fn apply_wide(&self, v: i128, sat: &mut u64) -> i64 {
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

/// The z-recurrence from z_1 on for one cosine `c`: everything a plan computes after the dot
/// product depends on `c` alone (the span length only caps the depth), so it is computed
/// once per frame and cosine, as deep as the spans so far needed ([`ZChain::advance`]).
#[derive(Debug, Clone, Copy)]
struct ZChain {
    /// The stopping level k* (the smallest k with `reached(z_(k+1))`), or [`NO_STOP`].
    stop: u8,
    /// Levels whose reciprocal and next square root are known. After an
    /// [`ZChain::advance`] that left `stop` unset, `reached` is false for z_1..=z_(known+1).
    known: u8,
    /// No deeper level can be added (MAX_LEVELS, or a step declined: plans needing it take
    /// the computing path).
    dead: bool,
    /// Rounding events of a plan of l levels, for l in 0..=known (the square roots'
    /// argument conversions of z_1..=z_(l+1) in bits 0..5, the roots in bits 5..10, the
    /// reciprocals of levels 1..=l from bit 10; each at most MAX_LEVELS + 1 = 16): counted
    /// once per level, not per plan. 16-bit, like `recips`, so a chain is 112 bytes, not
    /// 208: the chains' pages are first touched inside the run, each a page fault.
    events: [u16; MAX_LEVELS + 1],
    /// z_(known+1), where the next level starts.
    z: i64,
    /// `recips[k]` = 1/z_k for k in 1..=known, 0 elsewhere (a reciprocal that does not fit
    /// in a u32 ends the chain: deeper plans take the computing path).
    recips: [u32; MAX_LEVELS + 1],
}

/// [`ZChain::stop`] when ε is not reached within [`MAX_LEVELS`] levels (or a step declined).
const NO_STOP: u8 = u8::MAX;
/// [`ZMemo::index`] entry of a cosine whose first step declines (the checked plan runs).
const NO_CHAIN: u16 = u16::MAX;
/// Most chains a [`ZMemo`] holds (its 16-bit index numbers them from 1 below
/// [`NO_CHAIN`]); cosines beyond take the computing path.
const ZCHAINS_MAX: usize = NO_CHAIN as usize - 1;
/// Largest cosine range memoised (entries).
const ZMEMO_MAX: i64 = 1 << 20;

/// The frame's z-recurrence chains by cosine.
#[derive(Debug, Clone)]
struct ZMemo {
    /// The cosine of index 0: the frame's fallback cosine (smaller ones never plan).
    base: i64,
    /// The frame's 2ε the chains stop at.
    two_eps: i64,
    /// By `c − base`: 0 not yet computed, [`NO_CHAIN`], else the chain's index + 1.
    /// 16-bit: half the pages a run first touches (each a page fault, twice: a read maps
    /// the zero page, the write copies it).
    index: Vec<u16>,
    /// Reserved up front for every chain the index can number, so that a run never
    /// reallocates (and copies) it: only the pages the pushes reach are ever touched.
    chains: Vec<ZChain>,
    steps: ZSteps,
}

impl ZMemo {
    /// The memo for frame `fr`, where its cosine range is small enough.
    fn new(dp: &Datapath, fr: &Frame) -> Option<ZMemo> {
        let hi = dp.func.formats.dot.max_raw();
        let size = hi.checked_sub(fr.fallback_cos)?.checked_add(1)?;
        let steps = ZSteps::new(dp)?;
        (1..=ZMEMO_MAX).contains(&size).then(|| ZMemo {
            base: fr.fallback_cos,
            two_eps: fr.znorm_two_eps,
            index: vec![0; size as usize],
            chains: Vec::with_capacity((size as usize).min(ZCHAINS_MAX)),
            steps,
        })
    }
}

/// The arguments of the z-recurrence's square roots.
#[derive(Debug, Clone, Copy)]
struct ZSteps {
    fd: u32,
    fz: u32,
    zin: Format,
    rn: Rounding,
}

impl ZSteps {
    fn new(dp: &Datapath) -> Option<ZSteps> {
        let fd = dp.func.formats.dot.frac();
        let fz = dp.func.formats.znorm_z.frac();
        (fd <= 60 && fz <= 60).then(|| ZSteps {
            fd,
            fz,
            zin: dp.zsqrt.in_format(),
            rn: dp.func.rounding.normalize,
        })
    }

    /// sqrt of `v · 2^−from` by the unit's i64 path: `(z, conversion inexact, root inexact)`.
    #[inline(always)]
    fn root(&self, dp: &Datapath, v: i64, from: u32) -> Option<(i64, bool, bool)> {
        let (arg, ai) = requant64(v, from, self.zin, self.rn)?;
        let (z, zi) = dp.zsqrt.sqrt_try(arg)?;
        Some((z, ai, zi))
    }
}

impl ZChain {
    /// The chain of cosine `c ≥ fr.fallback_cos` before any level; `None` when the first
    /// square root declines.
    fn new(dp: &Datapath, st: &ZSteps, c: i64) -> Option<ZChain> {
        let (z, ai, zi) = st.root(dp, ((2i64 << st.fd) + 2 * c).max(0), st.fd)?;
        Some(ZChain {
            stop: NO_STOP,
            known: 0,
            dead: false,
            events: {
                let mut e = [0; MAX_LEVELS + 1];
                e[0] = ai as u16 | (zi as u16) << 5;
                e
            },
            z,
            recips: [0; MAX_LEVELS + 1],
        })
    }

    /// Adds levels in the checked plan's order until the stopping level is found, `target`
    /// levels are known, or no level can be added.
    fn advance(&mut self, dp: &Datapath, st: &ZSteps, fr: &Frame, target: u32) {
        while self.stop == NO_STOP && !self.dead {
            if znorm::reached(fr, self.z) {
                self.stop = self.known;
                return;
            }
            if self.known as u32 >= target {
                return;
            }
            if self.known as usize == MAX_LEVELS {
                self.dead = true;
                return;
            }
            let Some((r, ri)) = dp.zrecip.recip_try(self.z) else {
                self.dead = true;
                return;
            };
            let Ok(r) = u32::try_from(r) else {
                self.dead = true;
                return;
            };
            let Some((z, ai, zi)) = st.root(dp, (2i64 << st.fz) + self.z, st.fz) else {
                self.dead = true;
                return;
            };
            self.known += 1;
            let k = self.known as usize;
            self.recips[k] = r;
            self.events[k] =
                self.events[k - 1] + ai as u16 + ((zi as u16) << 5) + ((ri as u16) << 10);
            self.z = z;
        }
    }
}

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

/// The memo tables of the fast kernels, shared by every lane of a device: each entry is a pure
/// function of its key (a squared length, a pow input, an ends' cosine, a triangle) under the
/// device's functional section and the frame, so which lane filled it cannot change a value or
/// a count, and one set of tables is a quarter of four lanes' footprint with the hits of all.
#[derive(Debug, Clone)]
pub struct Memos {
    /// rsqrt and specular by input (present with the pixel kernel).
    phong: Option<PhongMemo>,
    /// z-recurrence chains by cosine.
    z: Option<ZMemo>,
    /// [`Math::tri_in_range`] by sequence number (`seq mod TRI_MEMO`): `(seq, proven)`, or
    /// `u64::MAX` for an empty entry. The scoreboard holds at most 64 triangles in flight,
    /// so those never evict each other.
    tri: [(u64, bool); TRI_MEMO],
    /// The sequencer's parent row spans by `(seq, y)` (direct-mapped, [`SPAN_MEMO`] entries;
    /// present with the default device's normalisation kernel, [`Math::span_memo_applies`]).
    span: Option<Box<[SpanMemo]>>,
}

/// Entries of [`Memos::tri`] (the scoreboard's largest capacity).
const TRI_MEMO: usize = 64;

/// Entries of [`Memos::span`]: lanes sharing a parent row plan it up to a few hundred spans
/// apart (256 entries keep 3,485 of the default scene's 3,513 repeats).
const SPAN_MEMO: usize = 256;

/// What a plan adds to a lane's pending counts (the dot product, the square roots with their
/// argument conversions, the reciprocals), kept so that a span memo hit replays them.
#[derive(Debug, Clone, Copy, Default)]
struct PlanCounts {
    dot_ops: u32,
    dot_ie: u32,
    conv_ie: u32,
    sq_ops: u32,
    sq_ie: u32,
    rc_ops: u32,
    rc_ie: u32,
}

/// One parent row span's exact end normals and plan with every count they added.
#[derive(Debug, Clone, Copy)]
struct SpanMemo {
    /// `seq << 32 | y`.
    key: u64,
    /// The parent's first and last pixel on the row (`(i32::MAX, i32::MIN)`: empty).
    px: (i32, i32),
    na: [i64; 3],
    nb: [i64; 3],
    plan: ZPlan,
    /// The end normalisations' counts.
    tally: KernelTally,
    pc: PlanCounts,
}

/// The parent row span a sequencer plans: its key in [`Memos::span`].
#[derive(Debug, Clone, Copy)]
pub struct SpanKey {
    /// Parent sequence number.
    pub seq: u32,
    /// Row.
    pub y: u32,
    /// Parent's first pixel on the row.
    pub pxl: i32,
    /// Parent's last pixel on the row.
    pub pxr: i32,
}

impl SpanKey {
    #[inline(always)]
    fn index(&self) -> usize {
        (self.seq.wrapping_mul(0x9E37_79B9) ^ self.y) as usize & (SPAN_MEMO - 1)
    }
}

/// The node unit's fast kernel on one node, `(l + r) · w` per component: `ok` is cleared
/// where the fast path declines, `e` counts its inexact roundings (one copy for
/// [`Math::node`] and [`Math::span_nodes`]).
#[inline(always)]
fn node_fast(
    op: &FastOp,
    l: [i64; 3],
    r: [i64; 3],
    w: i64,
    ok: &mut bool,
    e: &mut u64,
) -> [i64; 3] {
    // Written out: `[0, 1, 2].map` with this closure is an out-of-line `try_map`.
    [
        op.apply(l[0].wrapping_add(r[0]).wrapping_mul(w), ok, e),
        op.apply(l[1].wrapping_add(r[1]).wrapping_mul(w), ok, e),
        op.apply(l[2].wrapping_add(r[2]).wrapping_mul(w), ok, e),
    ]
}

impl Memos {
    /// Empty tables for the lanes of `m`'s datapath on frame `fr`.
    pub fn new(m: &Math, fr: &Frame) -> Memos {
        Memos {
            phong: m.kernel.as_ref().map(|k| k.memo_dev(&m.dp)),
            z: ZMemo::new(&m.dp, fr),
            tri: [(u64::MAX, false); TRI_MEMO],
            span: m.span_memo_applies().then(|| {
                let empty = SpanMemo {
                    key: 0,
                    px: (i32::MAX, i32::MIN),
                    na: [0; 3],
                    nb: [0; 3],
                    plan: ZPlan::default(),
                    tally: KernelTally::default(),
                    pc: PlanCounts::default(),
                };
                vec![empty; SPAN_MEMO].into_boxed_slice()
            }),
        }
    }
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

    /// [`Datapath::normalize_exact`]. Out of line, with only the default device's kernel
    /// (memo, half-even constant rounding) in its body: the other kernels are
    /// [`Math::normalize_other`], so the hot path is a few contiguous cache lines.
    #[inline]
    pub fn normalize(&mut self, n: [i64; 3], mm: &mut Memos) -> Result<[i64; 3], OverflowError> {
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) if self.uniform == Some(Rounding::HalfEven) => {
                k.normalize_memo::<ConstRound<HalfEven>>(n, m, &mut self.tally)
            }
            _ => return self.normalize_other(n, mm),
        };
        match fast {
            Some(u) => Ok(u),
            None => self.normalize_checked(n),
        }
    }

    /// [`Math::normalize`] for every kernel but the default device's.
    #[inline(never)]
    fn normalize_other(&mut self, n: [i64; 3], mm: &mut Memos) -> Result<[i64; 3], OverflowError> {
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) => {
                let t = &mut self.tally;
                by_rounding!(self.uniform, k.normalize_memo(n, m, t))
            }
            (Some(k), None) => k.normalize(n, &mut self.fc),
            (None, _) => self.dp.normalize_fast(n, &mut self.fc),
        };
        match fast {
            Some(u) => Ok(u),
            None => self.normalize_checked(n),
        }
    }

    #[cold]
    #[inline(never)]
    fn normalize_checked(&mut self, n: [i64; 3]) -> Result<[i64; 3], OverflowError> {
        self.dp.normalize_exact(n)
    }

    /// [`Datapath::pixel_color`] of normal `n` (by reference: the lighting stage passes the
    /// pixel's own, in place). Out of line, with only the default device's kernel (linear
    /// part proven, memo, half-even constant rounding) in its body: the other kernels are
    /// [`Math::color_other`], so the hot path is a few contiguous cache lines.
    #[inline]
    pub fn color(
        &mut self,
        n: &[i64; 3],
        fr: &Frame,
        mm: &mut Memos,
    ) -> Result<([u8; 3], bool), OverflowError> {
        let n = *n;
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) if self.uniform == Some(Rounding::HalfEven) && k.lin_safe() => {
                k.color_dev::<ConstRound<HalfEven>>(n, m, &mut self.tally)
            }
            _ => return self.color_other(n, fr, mm),
        };
        match fast {
            Some(r) => Ok(r),
            None => self.color_checked(n, fr),
        }
    }

    /// [`Math::color`] for every kernel but the default device's.
    #[inline(never)]
    fn color_other(
        &mut self,
        n: [i64; 3],
        fr: &Frame,
        mm: &mut Memos,
    ) -> Result<([u8; 3], bool), OverflowError> {
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) if k.lin_safe() => {
                let t = &mut self.tally;
                by_rounding!(self.uniform, k.color_dev(n, m, t))
            }
            (Some(k), _) => k.color(n, &mut self.fc),
            (None, _) => self.dp.pixel_color_fast(n, fr, &mut self.fc),
        };
        match fast {
            Some(r) => Ok(r),
            None => self.color_checked(n, fr),
        }
    }

    #[cold]
    #[inline(never)]
    fn color_checked(&mut self, n: [i64; 3], fr: &Frame) -> Result<([u8; 3], bool), OverflowError> {
        self.dp.pixel_color(n, fr)
    }

    /// [`crate::shade::znorm::lerp`].
    #[inline(always)]
    pub fn lerp(&mut self, nl: [i64; 3], nr: [i64; 3], u: i64) -> Result<[i64; 3], OverflowError> {
        let done = match self.lerp_mode {
            Some(Rounding::HalfEven) => self.lerp_const::<HalfEven>(nl, nr, u),
            Some(Rounding::HalfUp) => self.lerp_const::<HalfUp>(nl, nr, u),
            Some(Rounding::Truncate) => self.lerp_const::<Trunc>(nl, nr, u),
            None => None,
        };
        if let Some(out) = done {
            return Ok(out);
        }
        if let Some((m, a, sa, sb)) = &self.lerp_ops {
            // Wrapping: a value out of range has already cleared `ok`.
            let mut ok = true;
            let (mut e0, mut e1) = (0u64, 0u64);
            let mut out = [0i64; 3];
            for c in 0..3 {
                let d = m.apply(nr[c].wrapping_sub(nl[c]).wrapping_mul(u), &mut ok, &mut e0);
                out[c] = a.apply(
                    nl[c].wrapping_shl(*sa).wrapping_add(d.wrapping_shl(*sb)),
                    &mut ok,
                    &mut e1,
                );
            }
            if ok {
                self.zlerp.ops += 3;
                self.zlerp.inexact += e0;
                self.zadd.ops += 3;
                self.zadd.inexact += e1;
                return Ok(out);
            }
        }
        self.lerp_checked(nl, nr, u)
    }

    /// [`Math::lerp`]'s i64 path with the multiplier's shift and bias as constants and the
    /// exact adder as a plain add (its rounding is the identity, never inexact); counts as
    /// that path, `None` (nothing counted) where a stage leaves its range.
    #[inline(always)]
    fn lerp_const<R: RoundMode>(&mut self, nl: [i64; 3], nr: [i64; 3], u: i64) -> Option<[i64; 3]> {
        let (m, a, _, _) = self.lerp_ops.as_ref()?;
        let (mspan, aspan) = (
            m.hi.wrapping_sub(m.lo) as u64,
            a.hi.wrapping_sub(a.lo) as u64,
        );
        // Wrapping as the run-time path: a value out of range clears `ok`.
        let mut ok = true;
        let mut e0 = 0u64;
        let mut out = [0i64; 3];
        for c in 0..3 {
            let (d, e) = round_const::<R, UNIT_SHIFT>(nr[c].wrapping_sub(nl[c]).wrapping_mul(u));
            e0 += e as u64;
            ok &= (d.wrapping_sub(m.lo) as u64) <= mspan;
            let o = nl[c].wrapping_add(d);
            ok &= (o.wrapping_sub(a.lo) as u64) <= aspan;
            out[c] = o;
        }
        if !ok {
            return None;
        }
        self.zlerp.ops += 3;
        self.zlerp.inexact += e0;
        self.zadd.ops += 3;
        Some(out)
    }

    #[cold]
    #[inline(never)]
    fn lerp_checked(
        &mut self,
        nl: [i64; 3],
        nr: [i64; 3],
        u: i64,
    ) -> Result<[i64; 3], OverflowError> {
        znorm::lerp(&mut self.dp, nl, nr, u)
    }

    /// [`crate::shade::znorm::node`].
    #[inline]
    pub fn node(&mut self, l: [i64; 3], r: [i64; 3], w: i64) -> Result<[i64; 3], OverflowError> {
        if let Some(m) = &self.node_op {
            let mut ok = true;
            let mut e = 0u64;
            let out = node_fast(m, l, r, w, &mut ok, &mut e);
            if ok {
                self.znode.ops += 3;
                self.znode.inexact += e;
                return Ok(out);
            }
        }
        self.node_checked(l, r, w)
    }

    /// A span's nodes by [`Math::node`], level by level (`recips[level]` the level's
    /// reciprocal, `levels ≥ 1`, ends `nodes[0]` and `nodes[2^levels]` set): at each level
    /// the odd multiples of its step that pieces `j0..=j1` need ([`znorm::needed_nodes`]),
    /// in increasing order; `counts[level]` gets how many. The left parent of a node is the
    /// right parent of the one before, so it stays in registers, and the unit's constants
    /// are loaded once per span.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn span_nodes(
        &mut self,
        nodes: &mut [[i64; 3]],
        recips: &[i64; MAX_LEVELS + 1],
        levels: u32,
        j0: usize,
        j1: usize,
        counts: &mut [u32; MAX_LEVELS + 1],
    ) -> Result<(), OverflowError> {
        let n = 1usize << levels;
        let op = self.node_op;
        let mut fast = 0u64;
        let mut ie = 0u64;
        let mut res = Ok(());
        for level in 1..=levels {
            let step = 1usize << (levels - level);
            let w = recips[level as usize];
            let (first, last) = znorm::needed_nodes(j0, j1, step, n);
            let mut count = 0u32;
            if first <= last {
                let mut left = nodes[first - step];
                let mut pos = first;
                while pos <= last {
                    let right = nodes[pos + step];
                    let mut ok = op.is_some();
                    let mut e = 0u64;
                    let out = match &op {
                        Some(op) => node_fast(op, left, right, w, &mut ok, &mut e),
                        None => [0; 3],
                    };
                    nodes[pos] = if ok {
                        fast += 1;
                        ie += e;
                        out
                    } else {
                        // The pending counts first: an error leaves them as the per-node
                        // path did.
                        self.znode.ops += 3 * fast;
                        self.znode.inexact += ie;
                        (fast, ie) = (0, 0);
                        match self.node_checked(left, right, w) {
                            Ok(v) => v,
                            Err(err) => {
                                res = Err(err);
                                break;
                            }
                        }
                    };
                    left = right;
                    count += 1;
                    pos += 2 * step;
                }
            }
            counts[level as usize] = count;
            if res.is_err() {
                break;
            }
        }
        self.znode.ops += 3 * fast;
        self.znode.inexact += ie;
        res
    }

    #[cold]
    #[inline(never)]
    fn node_checked(
        &mut self,
        l: [i64; 3],
        r: [i64; 3],
        w: i64,
    ) -> Result<[i64; 3], OverflowError> {
        znorm::node(&mut self.dp, l, r, w)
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
        mm: &mut Memos,
    ) -> Result<ZPlan, OverflowError> {
        let mut p = ZPlan {
            levels: 0,
            fallback: None,
            recips: [0; MAX_LEVELS + 1],
        };
        self.plan_into(fr, na, nb, len, &mut p, mm)?;
        Ok(p)
    }

    /// [`Math::plan`] written into `out` (no plan is moved): the frame's chain for the ends'
    /// cosine where it is known deep enough (computed on first use), else the steps one by
    /// one ([`Math::plan`]'s paths). `out` is unspecified after an error.
    #[inline]
    pub fn plan_into(
        &mut self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        out: &mut ZPlan,
        mm: &mut Memos,
    ) -> Result<(), OverflowError> {
        let mut pc = PlanCounts::default();
        self.plan_counted(fr, na, nb, len, out, mm, &mut pc)?;
        self.add_plan_counts(&pc);
        Ok(())
    }

    /// [`Math::plan_into`] with the fast paths' counts in `pc` (not yet added): true, or false
    /// when the checked plan ran (its counts are in the units already).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn plan_counted(
        &mut self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        out: &mut ZPlan,
        mm: &mut Memos,
        pc: &mut PlanCounts,
    ) -> Result<bool, OverflowError> {
        if len <= 1 {
            // The checked plan's first step: nothing is computed or counted.
            out.levels = 0;
            out.fallback = Some(Fallback::EndsOnly);
            out.recips = [0; MAX_LEVELS + 1];
            return Ok(true);
        }
        if let Some((c, dot_ie)) = self.dp.dot.dot_try(na, nb) {
            if c < fr.fallback_cos {
                pc.dot_ops = 1;
                pc.dot_ie = dot_ie as u32;
                out.levels = 0;
                out.fallback = Some(Fallback::Antiparallel);
                out.recips = [0; MAX_LEVELS + 1];
                return Ok(true);
            }
            let kmax = znorm::max_levels(len);
            if let Some(i) = self.chain(fr, c, kmax, mm) {
                let zm = mm.z.as_ref().expect("a chain index comes from the memo");
                let ch = &zm.chains[i];
                let (l, fallback) = if ch.stop as u32 <= kmax {
                    (ch.stop as u32, None)
                } else if ch.known as u32 >= kmax {
                    (kmax, Some(Fallback::DepthLimit))
                } else {
                    (u32::MAX, None)
                };
                if l != u32::MAX {
                    // l ≤ known: the stopping level or a depth the chain reached.
                    let ev = ch.events[l as usize] as u32;
                    *pc = PlanCounts {
                        dot_ops: 1,
                        dot_ie: dot_ie as u32,
                        conv_ie: ev & 0x1f,
                        sq_ops: l + 1,
                        sq_ie: (ev >> 5) & 0x1f,
                        rc_ops: l,
                        rc_ie: ev >> 10,
                    };
                    out.levels = if fallback.is_none() { l } else { 0 };
                    out.fallback = fallback;
                    // Levels beyond l are zero in a plan (the chain's are beyond known).
                    out.recips = ch.recips.map(i64::from);
                    for r in &mut out.recips[l as usize + 1..=ch.known as usize] {
                        *r = 0;
                    }
                    return Ok(true);
                }
            }
        }
        if let Some(p) = self.plan_fast(fr, na, nb, len, pc) {
            *out = p;
            return Ok(true);
        }
        *out = znorm::plan(&mut self.dp, fr, na, nb, len)?;
        Ok(false)
    }

    /// Adds a plan's counts to the pending fast counts (the units take them at
    /// [`Math::flush`], as if the checked plan had counted them).
    #[inline(always)]
    fn add_plan_counts(&mut self, pc: &PlanCounts) {
        let fc = &mut self.fc;
        fc.dot.ops += pc.dot_ops as u64;
        fc.dot.inexact += pc.dot_ie as u64;
        fc.convert.inexact += pc.conv_ie as u64;
        fc.roots += pc.sq_ops as u64;
        self.zsqrt.ops += pc.sq_ops as u64;
        self.zsqrt.inexact += pc.sq_ie as u64;
        self.zrecip.ops += pc.rc_ops as u64;
        self.zrecip.inexact += pc.rc_ie as u64;
    }

    /// The index of the frame's chain for cosine `c ≥ fr.fallback_cos`, advanced to
    /// `target` levels (created on first use); `None` without a memo or where the chain's
    /// first step declines.
    #[inline]
    fn chain(&mut self, fr: &Frame, c: i64, target: u32, mm: &mut Memos) -> Option<usize> {
        let dp = &self.dp;
        let zm = mm.z.as_mut()?;
        if fr.fallback_cos != zm.base || fr.znorm_two_eps != zm.two_eps {
            return None;
        }
        let e = zm.index.get_mut(c.wrapping_sub(zm.base) as usize)?;
        let i = match *e {
            NO_CHAIN => return None,
            0 if zm.chains.len() == ZCHAINS_MAX => return None,
            0 => match ZChain::new(dp, &zm.steps, c) {
                Some(ch) => {
                    zm.chains.push(ch);
                    *e = zm.chains.len() as u16;
                    zm.chains.len() - 1
                }
                None => {
                    *e = NO_CHAIN;
                    return None;
                }
            },
            i => i as usize - 1,
        };
        let ch = &mut zm.chains[i];
        if ch.stop == NO_STOP && !ch.dead {
            ch.advance(dp, &zm.steps, fr, target);
        }
        Some(i)
    }

    /// The checked plan's steps in the same order, each by its unit's `*_try`; counts are
    /// gathered locally and written to `pc` only when every step succeeded.
    fn plan_fast(
        &self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        pc: &mut PlanCounts,
    ) -> Option<ZPlan> {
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
        *pc = PlanCounts {
            dot_ops: 1,
            dot_ie: dot_inexact as u32,
            conv_ie: conv_inexact as u32,
            sq_ops: sq.ops as u32,
            sq_ie: sq.inexact as u32,
            rc_ops: rc.ops as u32,
            rc_ie: rc.inexact as u32,
        };
        Some(p)
    }

    /// True when the sequencer's span memo applies: the default device's normalisation
    /// kernel (memo, half-even constant rounding), whose counts a [`KernelTally`] holds.
    fn span_memo_applies(&self) -> bool {
        self.kernel.is_some() && self.uniform == Some(Rounding::HalfEven)
    }

    /// A parent row span planned before (by any lane): its exact end normals and plan
    /// written into `na`, `nb`, `plan` and its counts added to this lane's, as if it had
    /// computed them ([`Math::span_plan`] stored it). False (nothing written) otherwise.
    #[inline]
    pub fn span_hit(
        &mut self,
        mm: &Memos,
        key: SpanKey,
        na: &mut [i64; 3],
        nb: &mut [i64; 3],
        plan: &mut ZPlan,
    ) -> bool {
        let Some(tab) = &mm.span else {
            return false;
        };
        let e = &tab[key.index()];
        if e.key != (key.seq as u64) << 32 | key.y as u64 || e.px != (key.pxl, key.pxr) {
            return false;
        }
        *na = e.na;
        *nb = e.nb;
        plan.levels = e.plan.levels;
        plan.fallback = e.plan.fallback;
        plan.recips = e.plan.recips;
        e.tally.commit(&mut self.fc);
        self.add_plan_counts(&e.pc);
        true
    }

    /// The sequencer's functional work for a parent row span: the exact unit normals of the
    /// rounded ends `nl`, `nr` (one when `len` is 0) and the plan over `len`, with their
    /// counts, exactly as [`Math::normalize`] twice and [`Math::plan_into`]; stored under
    /// `key` in `mm` for the other lanes when every step took a fast path (an error or a
    /// checked step is not stored, so each lane meets it as before).
    #[allow(clippy::too_many_arguments)]
    pub fn span_plan(
        &mut self,
        fr: &Frame,
        mm: &mut Memos,
        key: SpanKey,
        nl: [i64; 3],
        nr: [i64; 3],
        len: u32,
        na: &mut [i64; 3],
        nb: &mut [i64; 3],
        plan: &mut ZPlan,
    ) -> Result<(), OverflowError> {
        if mm.span.is_none() {
            *na = self.normalize(nl, mm)?;
            *nb = if len > 0 {
                self.normalize(nr, mm)?
            } else {
                *na
            };
            return self.plan_into(fr, *na, *nb, len, plan, mm);
        }
        let mut tally = KernelTally::default();
        let mut fast = true;
        *na = self.normalize_tallied(nl, mm, &mut tally, &mut fast)?;
        *nb = if len > 0 {
            self.normalize_tallied(nr, mm, &mut tally, &mut fast)?
        } else {
            *na
        };
        tally.commit(&mut self.fc);
        let mut pc = PlanCounts::default();
        fast &= self.plan_counted(fr, *na, *nb, len, plan, mm, &mut pc)?;
        self.add_plan_counts(&pc);
        if fast {
            if let Some(tab) = &mut mm.span {
                // Field by field: no entry is built on the stack and moved.
                let e = &mut tab[key.index()];
                e.key = (key.seq as u64) << 32 | key.y as u64;
                e.px = (key.pxl, key.pxr);
                e.na = *na;
                e.nb = *nb;
                e.plan.levels = plan.levels;
                e.plan.fallback = plan.fallback;
                e.plan.recips = plan.recips;
                e.tally = tally;
                e.pc = pc;
            }
        }
        Ok(())
    }

    /// [`Math::normalize`] by the default device's kernel with its counts in `t`; where the
    /// kernel declines, the checked normalisation (counting in the units) and `fast` cleared.
    #[inline(always)]
    fn normalize_tallied(
        &mut self,
        n: [i64; 3],
        mm: &mut Memos,
        t: &mut KernelTally,
        fast: &mut bool,
    ) -> Result<[i64; 3], OverflowError> {
        if let (Some(k), Some(m)) = (&self.kernel, &mut mm.phong) {
            if self.uniform == Some(Rounding::HalfEven) {
                if let Some(u) = k.normalize_memo::<ConstRound<HalfEven>>(n, m, t) {
                    return Ok(u);
                }
            }
        }
        *fast = false;
        self.normalize_checked(n)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::Overflow;
    use crate::hw::Functional;

    /// A datapath and frame of the teapot scene for the default functional section as
    /// edited by `edit`.
    fn setup(edit: impl Fn(&mut Functional)) -> (Datapath, Frame) {
        setup_lit(edit, None)
    }

    /// [`setup`] with the light's intensity and the ambient intensity replaced (`white`).
    fn setup_lit(edit: impl Fn(&mut Functional), white: Option<f64>) -> (Datapath, Frame) {
        let mut func = crate::hw::DeviceFile::builtin_default().functional;
        edit(&mut func);
        let mut scene = crate::scene::builtin::build("teapot").expect("builtin scene");
        if let Some(w) = white {
            scene.ii = [w; 3];
            scene.ia = [w / 4.0; 3];
        }
        let dp = Datapath::new(&func, scene.material.n);
        let fr = Frame::new(&scene, &func, &dp);
        (dp, fr)
    }

    use crate::util::SplitMix64 as Rng;

    /// Normals in the normal format: near-unit ones (the common case, with repeats so that
    /// the memo tables hit), arbitrary in-format ones and the format's extremes.
    fn normals(dp: &Datapath, rng: &mut Rng, count: usize) -> Vec<[i64; 3]> {
        let f = dp.func.formats.normal;
        let one = (1i64 << f.frac()) as f64;
        let mut out: Vec<[i64; 3]> = Vec::new();
        for i in 0..count {
            let v = match i % 8 {
                0..=4 => {
                    let d = [0; 3].map(|_| rng.unit() * 2.0 - 1.0);
                    let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
                    let s = one * (0.9 + 0.2 * rng.unit()) / l;
                    d.map(|c| ((c * s) as i64).clamp(f.min_raw(), f.max_raw()))
                }
                5 if !out.is_empty() => out[rng.range(0, out.len() as i64 - 1) as usize],
                6 => [0; 3].map(|_| rng.range(f.min_raw(), f.max_raw())),
                _ => [0; 3].map(|_| [f.min_raw(), 0, f.max_raw(), 1][rng.range(0, 3) as usize]),
            };
            out.push(v);
        }
        out
    }

    fn assert_same_counts(fast: &Math, checked: &Datapath, what: &str) {
        assert_eq!(fast.dp.unit_counters(), checked.unit_counters(), "{what}");
        assert_eq!(fast.dp.roots, checked.roots, "{what}: roots");
    }

    /// An edit of the functional section.
    type Edit = Box<dyn Fn(&mut Functional)>;

    /// The functional variants the fast paths must agree under: the default (uniform
    /// rounding, constant-shift kernels), each uniform mode, a mixed one (run-time shifts),
    /// narrow formats (fallbacks to the checked units, saturating or erroring).
    fn variants() -> Vec<(&'static str, Edit)> {
        let all = |r: Rounding| {
            move |f: &mut Functional| {
                let x = &mut f.rounding;
                (x.interp, x.normalize, x.lighting, x.output) = (r, r, r, r);
            }
        };
        vec![
            ("default", Box::new(|_: &mut Functional| {})),
            ("truncate", Box::new(all(Rounding::Truncate))),
            ("half_up", Box::new(all(Rounding::HalfUp))),
            (
                "mixed",
                Box::new(|f: &mut Functional| {
                    f.rounding.lighting = Rounding::HalfUp;
                    f.rounding.normalize = Rounding::Truncate;
                }),
            ),
            (
                "narrow",
                Box::new(|f: &mut Functional| {
                    f.formats.accum = "u9.8".parse().expect("format");
                    f.formats.rsqrt = "u2.16".parse().expect("format");
                    f.formats.znorm_recip = "u1.20".parse().expect("format");
                }),
            ),
            (
                // The lerp's multiplier shifts by 12: the run-time lerp path.
                "u12",
                Box::new(|f: &mut Functional| {
                    f.formats.znorm_u = "u0.12".parse().expect("format");
                }),
            ),
            (
                "narrow_error",
                Box::new(|f: &mut Functional| {
                    f.formats.rsqrt = "u2.16".parse().expect("format");
                    f.overflow = Overflow::Error;
                }),
            ),
        ]
    }

    #[test]
    fn color_and_normalize_match_the_checked_kernels() {
        let mut cases: Vec<_> = variants().into_iter().map(|(n, e)| (n, e, None)).collect();
        // A white light: the one-channel kernel.
        cases.push(("white", Box::new(|_: &mut Functional| {}), Some(200.0)));
        cases.push(("white_truncate", variants().swap_remove(1).1, Some(90.0)));
        for (name, edit, white) in cases {
            let (dp, fr) = setup_lit(edit, white);
            let mut m = Math::new(dp.clone(), &fr);
            let mut mm = Memos::new(&m, &fr);
            // The fast kernels under test are the ones these variants are meant to reach.
            match name {
                "default" | "white" => assert!(m.kernel.as_ref().is_some_and(|k| k.lin_safe())),
                _ => {}
            }
            match name {
                "mixed" => assert!(m.uniform.is_none()),
                "default" | "truncate" | "half_up" | "white" => assert!(m.uniform.is_some()),
                _ => {}
            }
            let mut checked = dp;
            let mut rng = Rng(0x5eed_0001);
            for n in normals(&m.dp, &mut rng, 6000) {
                assert_eq!(
                    m.normalize(n, &mut mm),
                    checked.normalize_exact(n),
                    "{name} {n:?}"
                );
                assert_eq!(
                    m.color(&n, &fr, &mut mm),
                    checked.pixel_color(n, &fr),
                    "{name} {n:?}"
                );
            }
            m.flush();
            assert_same_counts(&m, &checked, name);
        }
    }

    #[test]
    fn lerp_node_and_plan_match_the_checked_recurrence() {
        for (name, edit) in variants() {
            let (dp, fr) = setup(edit);
            let mut m = Math::new(dp.clone(), &fr);
            let mut mm = Memos::new(&m, &fr);
            // Both lerp paths are reached: constant shifts for the 16-bit default, run-time
            // ones for the 12-bit parameter.
            match name {
                "default" | "truncate" | "half_up" | "mixed" => assert!(m.lerp_mode.is_some()),
                "u12" => assert!(m.lerp_mode.is_none() && m.lerp_ops.is_some()),
                _ => {}
            }
            let mut checked = dp;
            let mut rng = Rng(0x5eed_0002);
            let ub = checked.func.formats.znorm_u.frac();
            let ns = normals(&checked, &mut rng, 3000);
            // Exact unit ends as the sequencer has them, on a scratch datapath (ends that
            // error are skipped).
            let mut scratch = checked.clone();
            for w in ns.windows(2) {
                let (Ok(a), Ok(b)) = (scratch.normalize_exact(w[0]), scratch.normalize_exact(w[1]))
                else {
                    continue;
                };
                let len = [1u32, 2, 3, 7, 16, 100, 511, 4000][rng.range(0, 7) as usize];
                let want = znorm::plan(&mut checked, &fr, a, b, len);
                assert_eq!(
                    m.plan(&fr, a, b, len, &mut mm),
                    want,
                    "{name} plan {a:?} {b:?} {len}"
                );
                let u = rng.range(0, (1i64 << ub) - 1);
                let want = znorm::lerp(&mut checked, a, b, u);
                assert_eq!(m.lerp(a, b, u), want, "{name} lerp {a:?} {b:?} {u}");
                let r = rng.range(0, checked.func.formats.znorm_recip.max_raw());
                let want = znorm::node(&mut checked, a, b, r);
                assert_eq!(m.node(a, b, r), want, "{name} node {a:?} {b:?} {r}");
            }
            m.flush();
            assert_same_counts(&m, &checked, name);
        }
    }

    #[test]
    fn plans_by_chain_match_for_every_cosine_and_depth() {
        // The chain memo answers every span length from one chain: sweep the cosines near 1
        // (where spans plan) at every depth limit, twice (the second pass hits the memo).
        let (dp, fr) = setup(|_| {});
        let mut m = Math::new(dp.clone(), &fr);
        let mut mm = Memos::new(&m, &fr);
        let mut checked = dp;
        let one = 1i64 << checked.func.formats.normal.frac();
        for pass in 0..2 {
            for i in 0..400i64 {
                // Two unit-ish normals at a growing angle in the x–z plane.
                let t = i as f64 * 0.004;
                let a = [0, 0, one];
                let b = [
                    (t.sin() * one as f64) as i64,
                    0,
                    (t.cos() * one as f64) as i64,
                ];
                for len in [2u32, 3, 5, 9, 17, 33, 65, 129, 257, 1025, 1 << 15] {
                    let want = znorm::plan(&mut checked, &fr, a, b, len);
                    assert_eq!(
                        m.plan(&fr, a, b, len, &mut mm),
                        want,
                        "pass {pass} i {i} len {len}"
                    );
                }
            }
        }
        m.flush();
        assert_same_counts(&m, &checked, "chains");
    }

    #[test]
    fn span_memo_hits_replay_the_values_and_counts() {
        // Two lanes sharing the memo plan the same spans: the second hits and ends with the
        // values and counters of a lane computing everything itself (the checked kernels).
        'variants: for (name, edit) in variants() {
            let (dp, fr) = setup(edit);
            let mut first = Math::new(dp.clone(), &fr);
            let mut mm = Memos::new(&first, &fr);
            let mut second = first.clone();
            let mut checked = dp;
            let mut rng = Rng(0x5eed_0005);
            let ns = normals(&checked, &mut rng, 2000);
            let mut hits = 0;
            for (i, w) in ns.windows(2).enumerate() {
                let len = [0u32, 1, 2, 5, 16, 100, 511][rng.range(0, 6) as usize];
                let key = SpanKey {
                    seq: i as u32,
                    y: (i % 7) as u32,
                    pxl: 3,
                    pxr: 3 + len as i32,
                };
                let want = (|| {
                    let a = checked.normalize_exact(w[0])?;
                    let b = if len > 0 {
                        checked.normalize_exact(w[1])?
                    } else {
                        a
                    };
                    Ok::<_, OverflowError>((a, b, znorm::plan(&mut checked, &fr, a, b, len)?))
                })();
                let mut got = Vec::new();
                for m in [&mut first, &mut second] {
                    let (mut a, mut b) = ([0; 3], [0; 3]);
                    let mut p = ZPlan {
                        levels: 9,
                        fallback: None,
                        recips: [7; MAX_LEVELS + 1],
                    };
                    let r = if m.span_hit(&mm, key, &mut a, &mut b, &mut p) {
                        hits += 1;
                        Ok(())
                    } else {
                        m.span_plan(&fr, &mut mm, key, w[0], w[1], len, &mut a, &mut b, &mut p)
                    };
                    got.push(r.map(|_| (a, b, p)));
                }
                assert_eq!(got[0], want, "{name} {i}");
                assert_eq!(got[1], want, "{name} {i}");
                if want.is_err() {
                    // Both lanes fail as the checked kernels do; the counts are not compared.
                    continue 'variants;
                }
            }
            // Some random ends decline the fast kernels: those spans are not stored.
            match name {
                "default" => assert!(hits > 1000, "{name}: {hits} hits"),
                "truncate" | "half_up" | "mixed" => assert_eq!(hits, 0, "{name}: no memo"),
                _ => {}
            }
            assert_eq!(hits > 0, first.span_memo_applies(), "{name}");
            first.flush();
            second.flush();
            assert_same_counts(&first, &checked, name);
            assert_same_counts(&second, &checked, name);
        }
    }

    #[test]
    fn a_proven_triangle_converts_every_pixel_of_its_box_in_range() {
        // Random planes over small boxes, near and across the formats' ends: where the proof
        // holds, every pixel converts by the bare rounding to the clamping conversion's value
        // with no saturation; both outcomes occur (the interpolator's two paths).
        let (dp, fr) = setup(|_| {});
        let m = Math::new(dp, &fr);
        let mut mm = Memos::new(&m, &fr);
        let mut rng = Rng(0x5eed_0004);
        let mut proven = [0u32; 2];
        for seq in 0..3000u32 {
            let mut s = crate::device::setup::blank_setup();
            s.class = [Class::Flat, Class::Gouraud, Class::Phong][seq as usize % 3];
            s.geom.anchor = (rng.range(0, 60), rng.range(0, 60));
            let (x0, y0) = (rng.range(0, 60), rng.range(0, 60));
            let b = (x0, x0 + rng.range(0, 12), y0, y0 + rng.range(0, 12));
            let plane = |rng: &mut Rng, conv: &Conv| {
                let span = conv.hi - conv.lo;
                let at = conv.lo + rng.range(-span / 8, span + span / 8);
                let g = rng.range(-(span >> 6), span >> 6) << conv.shift >> 4;
                Plane {
                    a0: (at << conv.shift) + rng.range(-999, 999),
                    gx: g + rng.range(-999, 999),
                    gy: -g / 2 + rng.range(-999, 999),
                }
            };
            s.depth = plane(&mut rng, &m.zconv);
            let conv = match s.class {
                Class::Gouraud => m.cconv,
                _ => m.nconv,
            };
            for k in 0..3 {
                s.color[k] = plane(&mut rng, &m.cconv);
                s.normal[k] = plane(&mut rng, &m.nconv);
            }
            let ok = m.tri_in_range(&mut mm, seq, &s, b);
            // A second ask is the memo's answer.
            assert_eq!(m.tri_in_range(&mut mm, seq, &s, b), ok);
            proven[ok as usize] += 1;
            if !ok {
                continue;
            }
            let attrs = match s.class {
                Class::Flat => vec![],
                Class::Gouraud => s.color.to_vec(),
                Class::Phong => s.normal.to_vec(),
            };
            for y in b.2..=b.3 {
                for x in b.0..=b.1 {
                    for (p, cv) in
                        std::iter::once((s.depth, m.zconv)).chain(attrs.iter().map(|&p| (p, conv)))
                    {
                        let v = p.eval(s.geom.anchor, x, y);
                        let mut sat = 0;
                        let want = cv.apply(v, &mut sat);
                        assert_eq!(sat, 0, "seq {seq} ({x}, {y})");
                        assert_eq!(cv.round_bare(v as i64), want, "seq {seq} ({x}, {y})");
                    }
                }
            }
        }
        assert!(proven[0] > 100 && proven[1] > 100, "{proven:?}");
    }

    #[test]
    fn conv_matches_the_wide_rounding() {
        let mut rng = Rng(0x5eed_0003);
        for r in Rounding::ALL {
            for (shift, lo, hi) in [(16, -65536, 65535), (24, 0, 255), (0, -5, 5), (70, -3, 3)] {
                let c = Conv::new(shift, r, lo, hi);
                let mut vals: Vec<i128> = vec![0, 1, -1, i64::MAX as i128, i64::MIN as i128];
                vals.push(i64::MAX as i128 + 1);
                vals.push(i64::MIN as i128 - 1);
                vals.push(i128::MAX >> 2);
                for _ in 0..20_000 {
                    let v = (rng.next_u64() as i64 >> rng.range(0, 63)) as i128;
                    vals.push(v);
                    vals.push(v << rng.range(0, 40));
                }
                for v in vals {
                    let q = round_shift(v, shift, r);
                    let want = q.clamp(lo as i128, hi as i128) as i64;
                    let mut sat = 0;
                    assert_eq!(c.apply(v, &mut sat), want, "{r} {shift} {v}");
                    assert_eq!(sat, (want as i128 != q) as u64, "{r} {shift} {v} sat");
                }
            }
        }
    }
}
