//! The normaliser's span part: the z-recurrence sequencer (M3) of one lane.
//!
//! For every Phong span under `--normalize znorm` it works on the PARENT triangle's row span
//! (so that subdivision never changes a pixel): it normalises the two end normals exactly on
//! the `normalizer` unit, plans the levels on the `znorm_level` unit (the dot product and z_1,
//! then one recip + sqrt per level, each step waiting for the previous result) and computes
//! on the `znorm_node` unit only the nodes this lane's pixels need (a level waits for the
//! previous one). A lane that shades part of a row repeats this work: the cost of midline
//! subdivision for M3, visible in cycles.
//!
//! Operations issue one per tick, except where the level and node units are this lane's own
//! (`per_lane: true`): then every level and node operation of a span issues in the tick of
//! the last end normalisation, each at the cycle the one-at-a-time rule gives
//! (`ZnormSeq::issue_excl`). The normaliser is shared with the lane's normaliser pixel
//! stage, so the end normalisations always issue one at a time.
//!
//! Unit timings: `normalizer`, `znorm_level`, `znorm_node` from the device file; ports
//! `span_in` (from the edge walker) and `span_out` (to the interpolator). Other spans pass
//! through in one cycle.

use super::fifo::Pipe;
use super::math::{Math, SpanKey};
use super::nap::{LaneNaps, LaneUnit};
use super::{Clock, Ctx, LoopMode, SpanTok, ST_BUSY, ST_IDLE, ST_OUT_FULL, ST_RESOURCE};
use crate::fixed::OverflowError;
use crate::shade::znorm::{self, Fallback, ZPlan, MAX_LEVELS};
use crate::shade::{Class, Normalize};

/// Span slots per lane (double buffering between the sequencer and the interpolator).
pub const SLOTS: usize = 4;

/// The recurrence's results for one span.
#[derive(Debug, Clone)]
pub struct SpanSlot {
    /// Exact unit normal at the parent span's left end.
    pub na: [i64; 3],
    /// Exact unit normal at the right end.
    pub nb: [i64; 3],
    /// The plan.
    pub plan: ZPlan,
    /// Nodes by finest-level position (only the needed ones are valid).
    pub nodes: Vec<[i64; 3]>,
}

/// A ring of span slots.
#[derive(Debug, Clone)]
pub struct Slots {
    /// The slots.
    pub s: Vec<SpanSlot>,
    head: usize,
    len: usize,
}

impl Slots {
    fn new(max_nodes: usize) -> Slots {
        let slot = SpanSlot {
            na: [0; 3],
            nb: [0; 3],
            plan: ZPlan::default(),
            nodes: vec![[0; 3]; max_nodes],
        };
        Slots {
            s: vec![slot; SLOTS],
            head: 0,
            len: 0,
        }
    }

    /// Slots in use.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no slot is in use.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Frees the oldest slot (the interpolator finished its span).
    pub fn free(&mut self) {
        self.head = (self.head + 1) % SLOTS;
        self.len -= 1;
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Phase {
    clock: usize,
    /// Which of the three units (normaliser, level, node) counts the operations.
    unit: u8,
    count: u32,
    chain: bool,
}

/// The z-recurrence sequencer of one lane.
#[derive(Debug, Clone)]
pub struct ZnormSeq {
    /// Span slots.
    pub slots: Slots,
    cur: Option<SpanTok>,
    /// The planned phases, none empty (an empty phase would only move `dep_ready` to
    /// `done_at`, which the next non-empty phase does anyway).
    phases: [Phase; MAX_LEVELS + 3],
    nphases: usize,
    /// The next phase to load into `ph`.
    phase: usize,
    /// The current phase with its operations left (none left: between phases or done).
    ph: Phase,
    dep_ready: u64,
    done_at: u64,
    /// While a span is held: before this cycle a tick only waits (`dep_ready` with an
    /// operation of the current phase left, `done_at` with none and no phase to load, 0
    /// when the next phase is to be loaded).
    wait: u64,
    /// Clocks of the normaliser, level and node units.
    pub clocks: [usize; 3],
    /// The level and node units are this lane's own (no other sequencer issues on them):
    /// their phases issue in one tick (see `ZnormSeq::issue_excl`).
    excl: bool,
    /// Statistics slot.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Spans to the interpolator.
    pub out: Pipe<SpanTok>,
    /// Operations issued per unit (normaliser, level, node).
    pub ops: [u64; 3],
    /// Spans planned (this lane), and of them fallbacks.
    pub spans: u64,
}

impl ZnormSeq {
    /// A sequencer; `width` bounds the span length and so the node count; `excl`: nothing
    /// but this sequencer issues on the level and node clocks.
    pub fn new(clocks: [usize; 3], excl: bool, stat: usize, width: u32) -> ZnormSeq {
        let k = znorm::max_levels(width.max(1));
        ZnormSeq {
            slots: Slots::new((1usize << k) + 1),
            cur: None,
            phases: [Phase::default(); MAX_LEVELS + 3],
            nphases: 0,
            phase: 0,
            ph: Phase::default(),
            dep_ready: 0,
            done_at: 0,
            wait: 0,
            clocks,
            excl,
            stat,
            st: 0,
            out: Pipe::new(SLOTS),
            ops: [0; 3],
            spans: 0,
        }
    }

    /// True when it holds a span.
    pub fn active(&self) -> bool {
        self.cur.is_some()
    }

    /// One cycle of the sequencer napping in `nap[LaneUnit::Seq]` (the nap rule
    /// of docs/device.md "Naps", applied with what only the sequencer knows): unless its nap
    /// holds, take a span from `input` (the walker's pipe) or step the held one. A take
    /// changes both ports: it wakes the walker (`LaneUnit::Walker`), which reads only whether its output
    /// is full, only from a full `input`, and clears the interpolator's nap (`LaneUnit::Interp`: it also
    /// reads the span slots). A span's output changes the output port only: the interpolator
    /// wakes. A tick that moved naps until `wait` while a span is held (a step's successor
    /// reads neither port before then), else not at all; one that moved nothing naps until
    /// its earliest timer (none: until a neighbour wakes it). `FF` is the loop's
    /// fast-forward: only then is a timer reported to the jump. `now` is the cycle.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn tick<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<SpanTok>,
        m: &mut Math,
        lane: u16,
        nap: &mut LaneNaps,
        now: u64,
    ) -> Result<(), OverflowError> {
        debug_assert_eq!(now, cx.now);
        if now < nap[LaneUnit::Seq] {
            // Only a fast-forward jump reads the earliest wake-up.
            if M::FF {
                cx.wake(nap[LaneUnit::Seq]);
            }
            return Ok(());
        }
        // Fast path, the same outcome as the full tick's: no span held, none arriving.
        if self.cur.is_none() {
            if input.is_empty() {
                cx.put(&mut self.st, self.stat, ST_IDLE);
                cx.rest::<M>(&mut nap[LaneUnit::Seq], u64::MAX);
                return Ok(());
            }
        } else if now < self.wait {
            // Waiting for a previous result (or the last one) with the next step known.
            cx.put(&mut self.st, self.stat, ST_BUSY);
            cx.rest::<M>(&mut nap[LaneUnit::Seq], self.wait);
            return Ok(());
        }
        self.tick_full::<M>(cx, clocks, input, m, lane, nap, now)
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn tick_full<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<SpanTok>,
        m: &mut Math,
        lane: u16,
        nap: &mut LaneNaps,
        now: u64,
    ) -> Result<(), OverflowError> {
        // A take or a phase load this tick (a move, so a stall that follows naps not at all).
        let mut fresh = false;
        if self.cur.is_none() {
            let Some(h) = input.ready(now) else {
                // (The fast path saw a head: it is still on its way.)
                let w = input.pending(now).unwrap_or(u64::MAX);
                cx.put(&mut self.st, self.stat, ST_IDLE);
                cx.rest::<M>(&mut nap[LaneUnit::Seq], w);
                return Ok(());
            };
            // Only the fields that decide are read before the token moves.
            let needs = h.xl <= h.xr
                && cx.cfg.normalize == Normalize::Znorm
                && cx.sb.slot(h.seq).setup.class == Class::Phong;
            if self.out.is_full() || (needs && self.slots.len == SLOTS) {
                cx.put(&mut self.st, self.stat, ST_OUT_FULL);
                cx.rest::<M>(&mut nap[LaneUnit::Seq], u64::MAX);
                return Ok(());
            }
            cx.fire(self.stat);
            // The take: the walker sees it only from a full pipe; the interpolator sees the
            // output token or the slot taken.
            if input.is_full() {
                nap[LaneUnit::Walker] = 0;
            }
            nap[LaneUnit::Interp] = 0;
            if !needs {
                // Slot to slot: the token is not copied through the stack.
                self.out.push_from(now, input);
                cx.put(&mut self.st, self.stat, ST_IDLE);
                nap[LaneUnit::Seq] = 0;
                return Ok(());
            }
            // Popped straight into the held place (no copy through the stack).
            let t = self.cur.insert(input.pop());
            t.slot = ((self.slots.head + self.slots.len) % SLOTS) as u8;
            self.slots.len += 1;
            self.plan_span(cx, m)?;
            if M::OBS && cx.want_transfers {
                let Some(t) = &self.cur else { unreachable!() };
                let sl = &self.slots.s[t.slot as usize];
                let (a, b) = (sl.na.map(|c| c as i128), sl.nb.map(|c| c as i128));
                let v = [
                    t.seq as i128,
                    t.y as i128,
                    t.pxl as i128,
                    t.pxr as i128,
                    a[0],
                    a[1],
                    a[2],
                    b[0],
                    b[1],
                    b[2],
                ];
                cx.tap(super::Tap::ZspanIn, lane, &v);
            }
            // Phase 0 (the end normalisations) is never empty.
            self.ph = self.phases[0];
            self.phase = 1;
            self.dep_ready = now;
            self.done_at = now;
            fresh = true;
        }
        // Sequence the micro-operations.
        if self.ph.count == 0 && self.phase < self.nphases {
            self.ph = self.phases[self.phase];
            self.phase += 1;
            self.dep_ready = self.done_at;
            cx.progress();
            fresh = true;
        }
        if self.ph.count != 0 {
            self.wait = self.dep_ready;
            if now < self.dep_ready {
                // (Moved or not, the nap is the same: the wait.)
                cx.put(&mut self.st, self.stat, ST_BUSY);
                cx.rest::<M>(&mut nap[LaneUnit::Seq], self.dep_ready);
                return Ok(());
            }
            let ph = &mut self.ph;
            let clk = &mut clocks[ph.clock];
            let me = self.stat as u16;
            if !clk.free(now) {
                let w = clk.next_issue;
                cx.put(
                    &mut self.st,
                    self.stat,
                    if clk.owner == me {
                        ST_BUSY
                    } else {
                        ST_RESOURCE
                    },
                );
                if fresh {
                    // A move: the wait (`dep_ready`, now) has passed.
                    if M::FF {
                        cx.wake(w);
                    }
                    nap[LaneUnit::Seq] = 0;
                } else {
                    cx.rest::<M>(&mut nap[LaneUnit::Seq], w);
                }
                return Ok(());
            }
            let r = clk.issue(now, me);
            self.ops[ph.unit as usize] += 1;
            ph.count -= 1;
            self.done_at = self.done_at.max(r);
            if ph.chain {
                self.dep_ready = r;
            }
            self.wait = if ph.count != 0 {
                self.dep_ready
            } else if self.phase < self.nphases {
                if self.excl {
                    // The per-operation path would load the next phase next cycle.
                    self.issue_excl(clocks, now + 1);
                    self.done_at
                } else {
                    0
                }
            } else {
                self.done_at
            };
            cx.progress();
            cx.put(&mut self.st, self.stat, ST_BUSY);
            // Until `wait` the next ticks only wait: neither port is read.
            nap[LaneUnit::Seq] = if M::OBS && cx.every { 0 } else { self.wait };
            return Ok(());
        }
        // (No phase was loaded or taken: phases are never empty.)
        self.wait = self.done_at;
        if now < self.done_at {
            cx.put(&mut self.st, self.stat, ST_BUSY);
            cx.rest::<M>(&mut nap[LaneUnit::Seq], self.done_at);
            return Ok(());
        }
        if self.out.is_full() {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            cx.rest::<M>(&mut nap[LaneUnit::Seq], u64::MAX);
            return Ok(());
        }
        if let Some(t) = self.cur.take() {
            if M::OBS && cx.want_transfers {
                let v = [t.seq as i128, t.y as i128, t.pxl as i128, t.pxr as i128];
                cx.tap(super::Tap::ZspanOut, lane, &v);
            }
            self.out.push(now, t);
            cx.progress();
            // The interpolator sees the new token.
            nap[LaneUnit::Interp] = 0;
        }
        cx.put(&mut self.st, self.stat, ST_BUSY);
        nap[LaneUnit::Seq] = 0;
        Ok(())
    }

    /// Issues every phase left, all on units only this sequencer issues on, in one tick: the
    /// schedule (issue cycles, results, the clocks' `next_issue`/`owner`, the counts) the
    /// per-operation path gives, with nobody else to see a clock before its last issue and
    /// the state `BUSY` throughout either way. `load` is the cycle the next phase would load
    /// at (one after the previous phase's last issue). A phase's first operation issues when
    /// the previous phases' results are in and its clock is free; the others follow at the
    /// clock's interval, or, chained, at max(latency, interval) after their predecessor.
    #[inline(always)]
    fn issue_excl(&mut self, clocks: &mut [Clock], mut load: u64) {
        let me = self.stat as u16;
        for ph in &self.phases[self.phase..self.nphases] {
            let clk = &mut clocks[ph.clock];
            let (lat, int) = (clk.latency as u64, clk.interval as u64);
            let t0 = load.max(self.done_at).max(clk.next_issue);
            let step = if ph.chain { lat.max(int) } else { int };
            let last = t0 + (ph.count as u64 - 1) * step;
            clk.next_issue = last + int;
            clk.owner = me;
            self.ops[ph.unit as usize] += ph.count as u64;
            // Every result of the phase is ready by the last one's (latencies are equal).
            self.done_at = self.done_at.max(last + lat);
            load = last + 1;
        }
        self.phase = self.nphases;
        self.dep_ready = self.done_at;
    }

    /// The functional work for the held span and its micro-operation schedule.
    fn plan_span(&mut self, cx: &mut Ctx, m: &mut Math) -> Result<(), OverflowError> {
        // Called only right after the take put the span in `cur`.
        let Some(t) = &self.cur else { unreachable!() };
        self.spans += 1;
        let ub = m.dp.func.formats.znorm_u.frac();
        let len = (t.pxr - t.pxl) as u32;
        let slot = &mut self.slots.s[t.slot as usize];
        // Every lane shading part of this parent row plans the same span: the functional
        // values (and the counts) of the first are reused; the schedule below is each lane's.
        let key = SpanKey {
            seq: t.seq,
            y: t.y,
            pxl: t.pxl,
            pxr: t.pxr,
        };
        if !m.span_hit(cx.memos, key, &mut slot.na, &mut slot.nb, &mut slot.plan) {
            let s = &cx.sb.slot(t.seq).setup;
            // The span ends' normals as the interpolator rounds them (a clamp here is not a
            // counted saturation: the interpolator counts its own).
            let nc = &m.nconv;
            let mut nl = [0i64; 3];
            let mut nr = [0i64; 3];
            if m.tri_in_range(cx.memos, t.seq, s, cx.sb.slot(t.seq).bbox) {
                // Both ends lie in the triangle's pixel box: in range, |v| < 2^62, no clamp.
                for k in 0..3 {
                    let v = t.pstart[k] as i64;
                    nl[k] = nc.round_bare(v);
                    nr[k] = nc.round_bare(v.wrapping_add(s.normal[k].gx.wrapping_mul(len as i64)));
                }
            } else {
                let mut no_count = 0;
                for k in 0..3 {
                    nl[k] = nc.apply(t.pstart[k], &mut no_count);
                    nr[k] = nc.apply(
                        t.pstart[k] + s.normal[k].gx as i128 * len as i128,
                        &mut no_count,
                    );
                }
            }
            m.span_plan(
                cx.fr,
                cx.memos,
                key,
                nl,
                nr,
                len,
                &mut slot.na,
                &mut slot.nb,
                &mut slot.plan,
            )?;
        }
        let (levels, fallback) = (slot.plan.levels, slot.plan.fallback);
        let [cn, cl, cnode] = self.clocks;
        self.phases[0] = Phase {
            clock: cn,
            unit: 0,
            count: if len > 0 { 2 } else { 1 },
            chain: false,
        };
        let level_ops = match fallback {
            Some(Fallback::EndsOnly) => 0,
            Some(Fallback::Antiparallel) => 1,
            Some(Fallback::DepthLimit) => 1 + znorm::max_levels(len),
            None => 1 + levels,
        };
        self.nphases = 1;
        if level_ops != 0 {
            self.phases[1] = Phase {
                clock: cl,
                unit: 1,
                count: level_ops,
                chain: true,
            };
            self.nphases = 2;
        }
        if fallback.is_some() {
            return Ok(());
        }
        slot.nodes[0] = slot.na;
        slot.nodes[1usize << levels] = slot.nb;
        if levels == 0 {
            return Ok(());
        }
        // Nodes this lane needs: its pixels' pieces and their ancestors.
        let k = levels;
        let n = 1usize << k;
        let (j0, _, _) = znorm::param((t.xl - t.pxl) as u32, len, k, ub);
        let (j1, rem1, _) = znorm::param((t.xr - t.pxl) as u32, len, k, ub);
        let j1 = (j1 as usize + (rem1 > 0) as usize).min(n);
        let mut counts = [0u32; MAX_LEVELS + 1];
        m.span_nodes(
            &mut slot.nodes,
            &slot.plan.recips,
            k,
            j0 as usize,
            j1,
            &mut counts,
        )?;
        for &count in &counts[1..=k as usize] {
            if count != 0 {
                self.phases[self.nphases] = Phase {
                    clock: cnode,
                    unit: 2,
                    count,
                    chain: false,
                };
                self.nphases += 1;
            }
        }
        Ok(())
    }
}
