//! The span interpolator of one lane: one pixel per interval, each attribute stepped from the
//! span's start value by `+= gx` in a wide accumulator (exactly the direct form), then rounded
//! once into its consumer's format with the reference's rounding and clamp. Depth for every
//! pixel; intensities (Gouraud) or normal components (Phong); for the z-recurrence it looks up
//! the pixel's piece and node values prepared by the sequencer.
//!
//! Host speed only: a triangle whose depth and attribute planes convert in range over its
//! whole pixel box (proved once per triangle, [`Math::tri_in_range`]) has its spans stepped in
//! i64 and rounded with no clamp (no pixel can saturate); other triangles take the i128 path
//! with the clamp and saturation count. Both give the same pixels and counts.
//!
//! Unit `interpolator`: latency and interval from the device file; ports `span_in` (from the
//! sequencer) and `pix_out` (to the normaliser stage).

use super::chain::PixChain;
use super::fifo::Pipe;
use super::math::Math;
use super::nap::{LaneNaps, LaneUnit};
use super::normalizer::{Slots, SpanSlot};
use super::{
    Clock, Ctx, LoopMode, Pix, SpanTok, F_EXACT, F_LERP, F_LIGHT, ST_BUSY, ST_IDLE, ST_OUT_FULL,
    ST_RESOURCE,
};
use crate::fixed::OverflowError;
use crate::shade::znorm::{self, Fallback};
use crate::shade::{Class, Normalize};

/// Records a pixel leaving the interpolator when it is one the debug filter selects.
#[cold]
#[inline(never)]
fn debug_pixel(cx: &mut Ctx, lane: u16, p: &Pix) {
    if cx.debug_hit(p.x, p.y) {
        cx.event(
            "interpolator",
            lane,
            p,
            [p.z as i64, p.n[0], p.n[1], p.n[2]],
            "depth, normal (raw)",
        );
    }
}

/// Records a span entering the interpolator, with the gradients it steps by.
#[cold]
#[inline(never)]
fn tap_span(cx: &mut Ctx, t: &SpanTok, lane: u16) {
    let s = &cx.sb.slot(t.seq).setup;
    let planes = match s.class {
        Class::Flat => [s.depth, s.depth, s.depth, s.depth],
        Class::Gouraud => [s.depth, s.color[0], s.color[1], s.color[2]],
        Class::Phong => [s.depth, s.normal[0], s.normal[1], s.normal[2]],
    };
    let class = super::setup::class_code(s.class);
    let mut v = [0i128; 14];
    v[..6].copy_from_slice(&[
        t.seq as i128,
        t.y as i128,
        t.xl as i128,
        t.xr as i128,
        t.last as i128,
        class,
    ]);
    for k in 0..4 {
        v[6 + k] = t.start[k];
        v[10 + k] = planes[k].gx as i128;
    }
    cx.tap(super::Tap::InterpIn, lane, &v);
}

/// How the current span's pixels are formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Mode {
    /// The triangle's flat colour.
    #[default]
    Flat,
    /// Intensities.
    Gouraud,
    /// Normals, normalised exactly downstream.
    PhongExact,
    /// Normals by the z-recurrence (nodes and in-piece lerps).
    PhongZnorm,
}

/// The span being interpolated: only what its pixels need (the token is not copied per
/// pixel).
#[derive(Debug, Clone, Copy, Default)]
struct Cur {
    seq: u32,
    y: u32,
    xr: i32,
    pxl: i32,
    pxr: i32,
    slot: u8,
    last: bool,
    mode: Mode,
    /// Fraction bits of the z-recurrence's in-piece parameter.
    ub: u32,
    /// The triangle is proven in range ([`Math::tri_in_range`]): values step in `v64`
    /// and round with no clamp.
    fast: bool,
    /// `xr` when its end frees a span slot (z-recurrence) or finishes its item (`last`),
    /// else `i32::MAX` (no end work: one compare finds the ends that have some).
    xr_work: i32,
}

/// The interpolator unit of one lane.
#[derive(Debug, Clone)]
pub struct Interp {
    /// The span being interpolated, if `x ≤ cur.xr` (a span's end needs no flag of its own).
    cur: Cur,
    x: i32,
    vals: [i128; 4],
    gx: [i128; 4],
    /// `vals` and `gx` of a proven span (every value it rounds has |v| < 2^62; the step
    /// past its end may wrap and is never rounded).
    v64: [i64; 4],
    g64: [i64; 4],
    flat: [u8; 3],
    /// Clock index.
    pub clock: usize,
    /// Statistics slot.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Registers of its pipeline to the normaliser stage (pipeline 0 of the lane's
    /// [`PixChain`]).
    pub regs: usize,
    /// Pixels emitted.
    pub pixels: u64,
    /// Saturations of the consumer-format conversion.
    pub saturations: u64,
}

impl Interp {
    /// An interpolator with its pipeline.
    pub fn new(clock: usize, stat: usize, lat: u32, ii: u32) -> Interp {
        Interp {
            // No span: `x` past `xr`.
            cur: Cur {
                xr: -1,
                xr_work: i32::MAX,
                ..Cur::default()
            },
            x: 0,
            vals: [0; 4],
            gx: [0; 4],
            v64: [0; 4],
            g64: [0; 4],
            flat: [0; 3],
            clock,
            stat,
            st: 0,
            regs: Pipe::<Pix>::regs(lat, ii),
            pixels: 0,
            saturations: 0,
        }
    }
    /// True when it holds a span.
    pub fn active(&self) -> bool {
        self.holds()
    }

    /// True when it holds a span (the next pixel lies in it).
    #[inline(always)]
    fn holds(&self) -> bool {
        self.x <= self.cur.xr
    }

    /// The state while the unit's issue port is taken, with the earliest timer besides the
    /// port's: `busy` in its own interval; with a shared unit taken by another lane, `idle`
    /// without a span to work on, else stalled on the full output or on the resource.
    #[inline]
    fn taken_state(
        &self,
        clk: &Clock,
        input: &Pipe<SpanTok>,
        out: &PixChain,
        now: u64,
    ) -> (u8, u64) {
        let mut w = u64::MAX;
        if !self.holds() {
            // A span arriving while the port is taken changes `idle` to `stalled_resource`.
            if let Some(r) = input.pending(now) {
                w = r;
            }
        }
        let st = if clk.owner == self.stat as u16 {
            ST_BUSY
        } else if !self.holds() && input.ready(now).is_none() {
            ST_IDLE
        } else if out.is_full(0) {
            ST_OUT_FULL
        } else {
            ST_RESOURCE
        };
        (st, w)
    }

    /// One cycle of the interpolator in its slot of its lane's nap table `nap` (the nap
    /// rule of docs/device.md "Naps", applied with what only the interpolator knows): unless its
    /// nap holds, take a span from `input` if it holds none and emit the next pixel. Every
    /// change of its port levels comes with a handshake, so a tick that moved ticks again next
    /// cycle (its nap, which let it tick, is already ≤ `now`); a take from `input` (or a span
    /// slot freed) wakes the sequencer (slot `i + 1`, which also reads the slots) and a pixel
    /// pushed into an empty output brings the normaliser stage's nap (`LaneUnit::Norm`) forward to
    /// its leaving cycle; a tick that moved nothing naps until its earliest timer. `FF` is the
    /// loop's fast-forward; `now` is the cycle (`cx.now`, held in a register by the loop).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn tick<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<SpanTok>,
        slots: &mut Slots,
        out: &mut PixChain,
        m: &mut Math,
        lane: u16,
        nap: &mut LaneNaps,
        now: u64,
    ) -> Result<(), OverflowError> {
        debug_assert_eq!(now, cx.now);
        // A tick that moved leaves its own nap as it is: being awake, it is ≤ `now`, so the
        // next cycle ticks again, as the macro's nap of 0 says (nobody reads it otherwise;
        // neighbours only lower it).
        if now < nap[LaneUnit::Interp] {
            // Only a fast-forward jump reads the earliest wake-up.
            if M::FF {
                cx.wake(nap[LaneUnit::Interp]);
            }
            return Ok(());
        }
        let clk = &clocks[self.clock];
        if !clk.free(now) {
            // Both timers lie after `now`.
            let (st, w) = self.taken_state(clk, input, out, now);
            let w = w.min(clk.next_issue);
            cx.put(&mut self.st, self.stat, st);
            cx.rest::<M>(&mut nap[LaneUnit::Interp], w);
            return Ok(());
        }
        if !self.holds() {
            if input.is_empty() {
                cx.put(&mut self.st, self.stat, ST_IDLE);
                cx.rest::<M>(&mut nap[LaneUnit::Interp], u64::MAX);
                return Ok(());
            }
            if !self.start::<M>(cx, input, m, lane, nap, now) {
                return Ok(());
            }
            // Taken (the sequencer woken): stream its first pixel.
            if out.is_full(0) {
                cx.handshake(self.stat, now);
                cx.put(&mut self.st, self.stat, ST_OUT_FULL);
                return Ok(());
            }
        } else if out.is_full(0) {
            // Only the normaliser stage's take from the full pipe changes this.
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            cx.rest::<M>(&mut nap[LaneUnit::Interp], u64::MAX);
            return Ok(());
        }
        // Streaming a span (or the first pixel of the one just taken): one copy of the pixel
        // path for both, so the span start out of line holds none of it.
        self.emit::<M>(cx, clocks, slots, out, m, lane, nap, now)
    }

    /// Takes a span from the non-empty `input` (if its head is ready): true when it now
    /// holds one (whose first pixel the caller emits in the same cycle), false when the tick
    /// is done (nothing ready: a nap until the head leaves; or an empty span consumed). A
    /// take wakes the sequencer (slot `i + 1`).
    #[inline(never)]
    fn start<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        input: &mut Pipe<SpanTok>,
        m: &Math,
        lane: u16,
        nap: &mut LaneNaps,
        now: u64,
    ) -> bool {
        let t = match input.head() {
            Some((r, t)) if *r <= now => t,
            head => {
                let w = head.map_or(u64::MAX, |h| h.0);
                cx.put(&mut self.st, self.stat, ST_IDLE);
                cx.rest::<M>(&mut nap[LaneUnit::Interp], w);
                return false;
            }
        };
        // (Its own nap needs no clearing after a move: see `tick`.)
        nap[LaneUnit::Seq] = 0;
        // The token is read in place (not copied whole).
        let (seq, y, xl, xr, last) = (t.seq, t.y, t.xl, t.xr, t.last);
        if M::OBS && cx.want_transfers {
            let t = *t;
            tap_span(cx, &t, lane);
        }
        if xl > xr {
            input.pop();
            cx.handshake(self.stat, now);
            // An item's empty last row: the item is done.
            if last {
                cx.sb.item_done(seq);
            }
            cx.put(&mut self.st, self.stat, ST_IDLE);
            return false;
        }
        let (pxl, pxr, slot) = (t.pxl, t.pxr, t.slot);
        // (The take's handshake is the caller's: with its first pixel, or alone when the
        // output is full.)
        // The span's fragments are counted in flight at once: the scoreboard reads `frags`
        // only together with `items == 0`, which this item reaches at its last pixel.
        let slot_rec = cx.sb.slot_mut(seq);
        slot_rec.frags += (xr - xl + 1) as u32;
        let b = slot_rec.bbox;
        debug_assert!(
            b.0 <= xl as i64 && xr as i64 <= b.1 && b.2 <= y as i64 && y as i64 <= b.3,
            "span outside its triangle's pixel box"
        );
        let s = &slot_rec.setup;
        let fast = m.tri_in_range(cx.memos, seq, s, b);
        self.flat = s.flat;
        let (attrs, mode) = match s.class {
            Class::Flat => (None, Mode::Flat),
            Class::Gouraud => (Some(&s.color), Mode::Gouraud),
            Class::Phong => (
                Some(&s.normal),
                if cx.cfg.normalize == Normalize::Znorm {
                    Mode::PhongZnorm
                } else {
                    Mode::PhongExact
                },
            ),
        };
        let d = s.depth.gx;
        let g = match attrs {
            Some(pl) => [d, pl[0].gx, pl[1].gx, pl[2].gx],
            None => [d; 4],
        };
        // The start values straight from the token in place, which leaves the input after.
        if fast {
            // Proven: |start| < 2^62 (the span's first pixel is in the box).
            self.v64 = t.start.map(|v| v as i64);
            self.g64 = g;
        } else {
            self.vals = t.start;
            self.gx = g.map(|v| v as i128);
        }
        input.pop();
        self.x = xl;
        self.cur = Cur {
            seq,
            y,
            xr,
            pxl,
            pxr,
            slot,
            last,
            mode,
            ub: m.dp.func.formats.znorm_u.frac(),
            fast,
            xr_work: if last | (mode == Mode::PhongZnorm) {
                xr
            } else {
                i32::MAX
            },
        };
        true
    }

    /// Issues the current pixel at `now` (the port is free and the pipeline has room), the
    /// tick's one handshake (with the span's take, if it took one): a push into the empty pipe
    /// brings the normaliser stage's nap (`LaneUnit::Norm`, which reads only the head) forward to
    /// the pixel's leaving cycle, and a span slot freed wakes the sequencer (slot `i + 1`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn emit<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        slots: &mut Slots,
        out: &mut PixChain,
        m: &mut Math,
        lane: u16,
        nap: &mut LaneNaps,
        now: u64,
    ) -> Result<(), OverflowError> {
        let ready = clocks[self.clock].issue(now, self.stat as u16);
        // The downstream wake reads the level before the push; it is written after it, so a
        // pixel that fails leaves the nap table as it was.
        let was_empty = out.is_empty(0);
        // Each mode's arm pushes its own pixel and the step follows in the same branch: no
        // merged tail whose fields wait on the stack for the push.
        if self.cur.fast {
            self.push_fast(slots, out, m, ready)?;
            for k in 0..4 {
                self.v64[k] = self.v64[k].wrapping_add(self.g64[k]);
            }
        } else {
            self.push_exact(slots, out, m, ready)?;
            if self.cur.mode == Mode::Flat {
                self.vals[0] += self.gx[0];
            } else {
                for k in 0..4 {
                    self.vals[k] += self.gx[k];
                }
            }
        }
        if was_empty && ready < nap[LaneUnit::Norm] {
            nap[LaneUnit::Norm] = ready;
        }
        // Read back from the slot: a pixel that never escapes by reference is built in it.
        if M::OBS && cx.debug.is_some() {
            debug_pixel(cx, lane, out.back_mut(0));
        }
        self.pixels += 1;
        let c = &self.cur;
        cx.handshake(self.stat, now);
        cx.put(&mut self.st, self.stat, ST_BUSY);
        self.x += 1;
        // A span ends by `x` passing `xr` (no flag to clear); only an end with work (a span
        // slot to free, an item done) branches.
        if self.x > c.xr_work {
            if c.mode == Mode::PhongZnorm {
                slots.free();
                nap[LaneUnit::Seq] = 0;
            }
            if c.last {
                cx.sb.item_done(c.seq);
            }
        }
        Ok(())
    }

    /// [`Interp::push_exact`] for a proven span: the same values, no clamp and no saturation
    /// (none can occur), the normal rounded only where it is used.
    #[inline(always)]
    fn push_fast(
        &mut self,
        slots: &Slots,
        pipe: &mut PixChain,
        m: &mut Math,
        ready: u64,
    ) -> Result<(), OverflowError> {
        let Interp {
            cur: c,
            v64: v,
            x,
            flat,
            ..
        } = self;
        let x = *x;
        let z = m.zconv.round_bare(v[0]) as u32;
        match c.mode {
            Mode::Flat => put_pix(pipe, ready, c, x, z, *flat, [0; 3], 0),
            Mode::Gouraud => {
                let cv = &m.cconv;
                let color = [
                    cv.round_bare(v[1]) as u8,
                    cv.round_bare(v[2]) as u8,
                    cv.round_bare(v[3]) as u8,
                ];
                put_pix(pipe, ready, c, x, z, color, [0; 3], 0)
            }
            Mode::PhongExact => {
                let cv = &m.nconv;
                let n = [
                    cv.round_bare(v[1]),
                    cv.round_bare(v[2]),
                    cv.round_bare(v[3]),
                ];
                put_pix(pipe, ready, c, x, z, [0; 3], n, F_LIGHT | F_EXACT)
            }
            Mode::PhongZnorm => {
                let sl = &slots.s[c.slot as usize];
                let (n, flags) = znorm_normal(sl, c, x, m, |m| {
                    let cv = &m.nconv;
                    [
                        cv.round_bare(v[1]),
                        cv.round_bare(v[2]),
                        cv.round_bare(v[3]),
                    ]
                })?;
                put_pix(pipe, ready, c, x, z, [0; 3], n, flags)
            }
        }
        Ok(())
    }

    /// Pushes the pixel at `self.x`, leaving at `ready`.
    #[inline(always)]
    fn push_exact(
        &mut self,
        slots: &Slots,
        pipe: &mut PixChain,
        m: &mut Math,
        ready: u64,
    ) -> Result<(), OverflowError> {
        let Interp {
            cur: c,
            vals: v,
            saturations: sat,
            x,
            flat,
            ..
        } = self;
        let x = *x;
        let z = m.zconv.apply(v[0], sat) as u32;
        match c.mode {
            Mode::Flat => put_pix(pipe, ready, c, x, z, *flat, [0; 3], 0),
            Mode::Gouraud => {
                let cv = &m.cconv;
                let color = [
                    cv.apply(v[1], sat) as u8,
                    cv.apply(v[2], sat) as u8,
                    cv.apply(v[3], sat) as u8,
                ];
                put_pix(pipe, ready, c, x, z, color, [0; 3], 0)
            }
            Mode::PhongExact => {
                let cv = &m.nconv;
                let n = [
                    cv.apply(v[1], sat),
                    cv.apply(v[2], sat),
                    cv.apply(v[3], sat),
                ];
                put_pix(pipe, ready, c, x, z, [0; 3], n, F_LIGHT | F_EXACT)
            }
            Mode::PhongZnorm => {
                let cv = &m.nconv;
                let n = [
                    cv.apply(v[1], sat),
                    cv.apply(v[2], sat),
                    cv.apply(v[3], sat),
                ];
                let sl = &slots.s[c.slot as usize];
                let (n, flags) = znorm_normal(sl, c, x, m, |_| n)?;
                put_pix(pipe, ready, c, x, z, [0; 3], n, flags)
            }
        }
        Ok(())
    }
}

/// Pushes pixel `x` of span `c` into the chain's pipeline 0 (the caller checked it has room).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn put_pix(
    pipe: &mut PixChain,
    ready: u64,
    c: &Cur,
    x: i32,
    z: u32,
    color: [u8; 3],
    n: [i64; 3],
    flags: u8,
) {
    pipe.push(
        ready,
        Pix {
            seq: c.seq,
            x: x as u32,
            y: c.y,
            z,
            color,
            n,
            flags,
        },
    );
}

/// The normal and flags of pixel `x` of z-recurrence span `c` from its slot `sl`: an end
/// normal, a node, a node-to-node lerp, or (in a fallback's interior) the interpolated normal
/// `exact` gives (called only there, so a proven span rounds it only where it is used).
#[inline(always)]
fn znorm_normal(
    sl: &SpanSlot,
    c: &Cur,
    x: i32,
    m: &mut Math,
    exact: impl FnOnce(&Math) -> [i64; 3],
) -> Result<([i64; 3], u8), OverflowError> {
    Ok(match sl.plan.fallback {
        Some(Fallback::EndsOnly) => (if x == c.pxl { sl.na } else { sl.nb }, F_LIGHT),
        Some(_) => {
            if x == c.pxl {
                (sl.na, F_LIGHT)
            } else if x == c.pxr {
                (sl.nb, F_LIGHT)
            } else {
                (exact(m), F_LIGHT | F_EXACT)
            }
        }
        None => {
            let len = (c.pxr - c.pxl) as u32;
            let (j, rem, u) = znorm::param((x - c.pxl) as u32, len, sl.plan.levels, c.ub);
            let j = j as usize;
            if rem == 0 {
                (sl.nodes[j], F_LIGHT)
            } else {
                // One bounds check for the pair.
                let pair = &sl.nodes[j..j + 2];
                (m.lerp(pair[0], pair[1], u)?, F_LIGHT | F_LERP)
            }
        }
    })
}
