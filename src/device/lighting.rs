//! The per-pixel stages of a lane after the interpolator: the normaliser's per-pixel step
//! (exact: dot3 + rsqrt + scale; z-recurrence: the in-piece lerp), the lighting unit (dot
//! products and the colour sums) and the power unit. Each is an in-order stage with one issue
//! port; a pixel that does not need the stage's unit passes through its register in one cycle
//! without using the unit, so per-lane order is kept.
//!
//! Units `normalizer` (or `znorm_node` timing for the lerp), `lighting`, `pow`: latency and
//! interval from the device file; ports `pix_in` (valid/ready from the previous stage) and
//! `pix_out` (this stage's pipeline, read by the next).

use super::chain::PixChain;
use super::fifo::Pipe;
use super::math::Math;
use super::nap::{LaneNaps, LaneUnit};
use super::{
    Clock, Ctx, LoopMode, Pix, Tap, F_EXACT, F_LERP, F_LIGHT, F_POW, ST_BUSY, ST_IDLE, ST_OUT_FULL,
    ST_RESOURCE,
};
use crate::fixed::OverflowError;

/// A take by the stage in nap slot `i` that moved a pixel due at `ready` into its output: it
/// ticks again next cycle, the upstream stage reads only whether its output is full and the
/// downstream reader (a stage, or the pixel-FIFO writer, `LaneUnit::Writer`) only its input's head, so
/// a push into an empty output brings the reader's nap forward to `ready`.
#[inline(always)]
fn took(nap: &mut LaneNaps, i: LaneUnit, up_full: bool, out_empty: bool, ready: u64) {
    nap[i] = 0;
    if up_full {
        nap[i.up()] = 0;
    }
    // A select, not a branch: whether the output was empty depends on the pixel stream.
    let wake = if out_empty { ready } else { u64::MAX };
    nap[i.down()] = nap[i.down()].min(wake);
}

/// Records pixel `p` at boundary `tap` with that boundary's fields ([`Tap::fields`]).
pub fn tap_pix(cx: &mut Ctx, tap: Tap, p: &Pix, lane: u16) {
    let (s, x, y) = (p.seq as i128, p.x as i128, p.y as i128);
    let n = p.n.map(|c| c as i128);
    let c = p.color.map(|c| c as i128);
    let z = p.z as i128;
    match tap {
        Tap::InterpOut => cx.tap(
            tap,
            lane,
            &[
                s,
                x,
                y,
                z,
                c[0],
                c[1],
                c[2],
                n[0],
                n[1],
                n[2],
                p.flags as i128,
            ],
        ),
        Tap::NormIn | Tap::NormOut | Tap::LightIn => {
            cx.tap(tap, lane, &[s, x, y, n[0], n[1], n[2]])
        }
        Tap::LightOut => cx.tap(
            tap,
            lane,
            &[s, x, y, c[0], c[1], c[2], (p.flags & F_POW != 0) as i128],
        ),
        Tap::PowIn | Tap::PowOut => cx.tap(tap, lane, &[s, x, y]),
        Tap::DepthIn => cx.tap(tap, lane, &[s, x, y, z, c[0], c[1], c[2]]),
        _ => {}
    }
}

/// Which stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Per-pixel normalisation (exact) or lerp (z-recurrence).
    Norm,
    /// Dot products and colour sums.
    Light,
    /// x^n.
    Pow,
}

/// One per-pixel stage of a lane.
#[derive(Debug, Clone)]
pub struct PixStage {
    /// Which stage.
    pub kind: Kind,
    /// The unit's clock (shared units share it).
    pub clock: usize,
    /// The z-recurrence lerp multiplier's clock (Norm only).
    pub lerp_clock: usize,
    /// Statistics slot.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Registers of its pipeline (pipeline [`Kind::pipe`] of the lane's [`PixChain`]).
    pub regs: usize,
    /// Unit operations issued.
    pub ops: u64,
    /// `next_issue` of `clock` after this stage's last issue on it. Every issuer waits for a
    /// free clock, so nobody else can take it before then: the stage's own interval runs
    /// exactly while `now < busy_until` (the clock's `!free && owner == me`, without
    /// reading the clock).
    busy_until: u64,
}

impl Kind {
    /// The stage's slot in its lane's nap table.
    #[inline(always)]
    pub const fn nap_slot(self) -> LaneUnit {
        match self {
            Kind::Norm => LaneUnit::Norm,
            Kind::Light => LaneUnit::Light,
            Kind::Pow => LaneUnit::Pow,
        }
    }

    /// The stage's own pipeline in its lane's [`PixChain`] (its input is the one before).
    #[inline(always)]
    pub const fn pipe(self) -> usize {
        match self {
            Kind::Norm => 1,
            Kind::Light => 2,
            Kind::Pow => 3,
        }
    }

    /// The pixel flags that make the stage use its unit.
    #[inline(always)]
    const fn need_mask(self) -> u8 {
        match self {
            Kind::Norm => F_EXACT | F_LERP,
            Kind::Light => F_LIGHT,
            Kind::Pow => F_POW,
        }
    }

    /// The pixel flags that send the stage's operation to its `lerp_clock` instead (Norm:
    /// the z-recurrence lerp; none for the others).
    #[inline(always)]
    const fn lerp_mask(self) -> u8 {
        match self {
            Kind::Norm => F_LERP,
            Kind::Light | Kind::Pow => 0,
        }
    }
}

impl PixStage {
    /// A stage whose pipeline suits latency `lat` and interval `ii`.
    pub fn new(
        kind: Kind,
        clock: usize,
        lerp_clock: usize,
        stat: usize,
        lat: u32,
        ii: u32,
    ) -> PixStage {
        PixStage {
            kind,
            clock,
            lerp_clock,
            stat,
            st: 0,
            regs: Pipe::<Pix>::regs(lat, ii),
            ops: 0,
            busy_until: 0,
        }
    }

    /// ST_IDLE / ST_BUSY by the stage's own interval (mirrored in `busy_until`), and the
    /// interval's end while it runs (`u64::MAX` otherwise).
    #[inline(always)]
    fn own(&self, now: u64) -> (u8, u64) {
        let busy = now < self.busy_until;
        (
            busy as u8 * ST_BUSY + !busy as u8 * ST_IDLE,
            if busy { self.busy_until } else { u64::MAX },
        )
    }

    /// Records the upstream unit's output word for the pixel this stage takes.
    fn tap_taken(&self, cx: &mut Ctx, p: &Pix, lane: u16) {
        let tap = match self.kind {
            Kind::Norm => Some(Tap::InterpOut),
            Kind::Light => (p.flags & F_EXACT != 0).then_some(Tap::NormOut),
            Kind::Pow => (p.flags & F_LIGHT != 0).then_some(Tap::LightOut),
        };
        if let Some(t) = tap {
            tap_pix(cx, t, p, lane);
        }
    }

    /// One cycle of the stage napping in `nap[kind.nap_slot()]` (the nap rule
    /// of docs/device.md "Naps", applied with what only the stage knows): unless its nap holds,
    /// take the head of `input` if it is ready and this stage can accept it. The stage's port
    /// levels change only by a take, which is also its only move, so a take clears its own
    /// nap, wakes the upstream stage (`i.up()`) only from a full input and brings the
    /// downstream reader's nap (`i.down()`: for the pow stage, the pixel-FIFO
    /// writer's) forward to the new head's leaving cycle only if its output was empty; a
    /// tick without a take naps until its earliest timer. `kind` is this stage's
    /// [`PixStage::kind`], given by the call site as a constant so that each inlined tick
    /// holds only its own stage's datapath and flag tests; `FF` is the loop's fast-forward.
    /// `now` is the cycle (`cx.now`, held in a register by the loop).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn tick<M: LoopMode>(
        &mut self,
        kind: Kind,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        chain: &mut PixChain,
        m: &mut Math,
        lane: u16,
        nap: &mut LaneNaps,
        now: u64,
    ) -> Result<(), OverflowError> {
        debug_assert_eq!(kind, self.kind);
        let i = kind.nap_slot();
        let j = kind.pipe();
        debug_assert_eq!(now, cx.now);
        if now < nap[i] {
            // Only a fast-forward jump reads the earliest wake-up.
            if M::FF {
                cx.wake(nap[i]);
            }
            return Ok(());
        }
        // The head's leaving cycle and flags (`u64::MAX` for an empty input: never ready).
        let (r, flags) = match chain.head(j - 1) {
            Some((r, h)) => (r, h.flags),
            None => (u64::MAX, 0),
        };
        if r > now {
            // Every timer noted lies after `now`: the head's leaving cycle, the interval's end.
            let (own, own_wake) = self.own(now);
            cx.put(&mut self.st, self.stat, own);
            cx.rest::<M>(&mut nap[i], r.min(own_wake));
            return Ok(());
        }
        if chain.is_full(j) {
            let (_, own_wake) = self.own(now);
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            cx.rest::<M>(&mut nap[i], own_wake);
            return Ok(());
        }
        let up_full = chain.is_full(j - 1);
        let out_empty = chain.is_empty(j);
        if flags & kind.need_mask() == 0 {
            // A pixel passing through without the unit: moved slot to slot.
            if M::OBS && cx.want_transfers {
                if let Some((_, h)) = chain.head(j - 1) {
                    self.tap_taken(cx, h, lane);
                }
            }
            chain.take(j, now);
            cx.handshake(self.stat, now);
            let (own, _) = self.own(now);
            cx.put(&mut self.st, self.stat, own);
            took(nap, i, up_full, out_empty, now);
            return Ok(());
        }
        // The head (ready, needing the unit, room at the output) enters the unit if its
        // clock is free.
        let me = self.stat as u16;
        let lerp = flags & kind.lerp_mask() != 0;
        let ci = if lerp { self.lerp_clock } else { self.clock };
        let clk = &mut clocks[ci];
        if !clk.free(now) {
            let (_, own_wake) = self.own(now);
            let w = clk.next_issue.min(own_wake);
            let s = if clk.owner == me {
                ST_BUSY
            } else {
                ST_RESOURCE
            };
            cx.put(&mut self.st, self.stat, s);
            cx.rest::<M>(&mut nap[i], w);
            return Ok(());
        }
        let ready = clk.issue(now, me);
        if !lerp {
            self.busy_until = clk.next_issue;
        }
        self.issue::<M>(kind, cx, chain, m, lane, flags, now, ready)?;
        took(nap, i, up_full, out_empty, ready);
        Ok(())
    }

    /// The head (ready, needing the unit, room at the output), issued on its clock at this
    /// cycle with its result due at `ready`, is computed and moves into the pipeline.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn issue<M: LoopMode>(
        &mut self,
        kind: Kind,
        cx: &mut Ctx,
        chain: &mut PixChain,
        m: &mut Math,
        lane: u16,
        flags: u8,
        now: u64,
        ready: u64,
    ) -> Result<(), OverflowError> {
        self.ops += 1;
        let j = kind.pipe();
        // (The tick checked that the head is there.)
        let Some((_, head)) = chain.head(j - 1) else {
            return Ok(());
        };
        if M::OBS && cx.want_transfers {
            self.tap_taken(cx, head, lane);
            let tap = match kind {
                Kind::Norm => Tap::NormIn,
                Kind::Light => Tap::LightIn,
                Kind::Pow => Tap::PowIn,
            };
            tap_pix(cx, tap, head, lane);
        }
        // The result is computed from the head in place, then the pixel moves to this
        // stage's pipeline (it keeps its slot of the chain) and only the changed fields are
        // written.
        match kind {
            Kind::Norm => {
                if flags & F_EXACT != 0 {
                    let n = m.normalize(head.n, cx.memos)?;
                    chain.take(j, ready);
                    chain.back_mut(j).n = n;
                } else {
                    chain.take(j, ready);
                }
            }
            Kind::Light => {
                let (c, skipped) = m.color(&head.n, cx.fr, cx.memos)?;
                chain.take(j, ready);
                let p = chain.back_mut(j);
                p.color = c;
                if !skipped {
                    p.flags |= F_POW;
                } else {
                    cx.spec_skipped += 1;
                }
            }
            Kind::Pow => chain.take(j, ready),
        }
        if M::OBS && cx.debug.is_some() {
            self.debug_event(cx, chain, lane);
        }
        cx.handshake(self.stat, now);
        cx.put(&mut self.st, self.stat, ST_BUSY);
        Ok(())
    }

    /// The followed pixel's event, if the pixel just issued is it.
    #[cold]
    #[inline(never)]
    fn debug_event(&mut self, cx: &mut Ctx, chain: &mut PixChain, lane: u16) {
        let p = *chain.back_mut(self.kind.pipe());
        if cx.debug_hit(p.x, p.y) {
            let name = match self.kind {
                Kind::Norm => "normalizer",
                Kind::Light => "lighting",
                Kind::Pow => "pow",
            };
            cx.event(
                name,
                lane,
                &p,
                [p.n[0], p.n[1], p.n[2], 0],
                "unit normal | colour",
            );
        }
    }
}
