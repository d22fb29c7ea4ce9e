//! The clock context every unit ticks in: issue timing of one unit instance ([`Clock`]),
//! the unit table's held states and statistics ([`UnitAcc`]), the loop's compile-time modes
//! ([`LoopMode`]) and the per-cycle context ([`Ctx`]) a unit's `tick` reads and reports to.

use super::*;

/// Issue timing of one unit instance.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    /// Cycles to the result.
    pub latency: u32,
    /// Cycles between issues.
    pub interval: u32,
    /// First cycle at which it accepts again.
    pub next_issue: u64,
    /// Statistics slot of the last issuer.
    pub owner: u16,
}

impl Clock {
    pub(super) fn new(t: UnitTiming) -> Clock {
        Clock {
            latency: t.latency,
            interval: t.interval,
            next_issue: 0,
            owner: u16::MAX,
        }
    }

    /// True when it can accept at `now`.
    #[inline]
    pub fn free(&self, now: u64) -> bool {
        now >= self.next_issue
    }

    /// Accepts one operation; returns the cycle its result is ready.
    #[inline]
    pub fn issue(&mut self, now: u64, owner: u16) -> u64 {
        self.next_issue = now + self.interval as u64;
        self.owner = owner;
        now + self.latency as u64
    }

    /// Accepts `n` ≥ 1 back-to-back operations; returns when the last result is ready.
    #[inline]
    pub fn issue_n(&mut self, now: u64, owner: u16, n: u32) -> u64 {
        self.next_issue = now + (n * self.interval) as u64;
        self.owner = owner;
        now + ((n - 1) * self.interval + self.latency) as u64
    }
}

/// Statistics slots the cycle loop's unit table holds (3 front units, 6 per lane for 16 lanes and
/// 16 write ports, the device file's limits, are 115).
pub const MAX_UNITS: usize = 256;

/// One unit's held state and statistics, kept on state change.
#[derive(Debug, Clone, Copy, Default)]
pub struct UnitAcc {
    /// Current state (`ST_*`, held until the unit sets another).
    pub state: u8,
    /// The cycle the current state began (earlier cycles are in `acc`).
    pub since: u64,
    /// Cycles spent in each state before `since` (8 slots: a masked index needs no check).
    pub acc: [u64; 8],
    /// 1 + the last cycle with a handshake (0: never).
    pub fire_at: u64,
    /// Cycles with a handshake.
    pub fires: u64,
}

/// A cycle loop's settings, fixed at compile time: each combination is its own loop, so
/// that a timed run carries none of the tests an observed run needs.
pub trait LoopMode {
    /// Fast-forward on: a cycle in which nothing moved jumps to the earliest wake-up.
    const FF: bool;
    /// The writer record is kept (`Framebuffer::writers`).
    const W: bool;
    /// The run may be observed: probes (transfers, per-cycle views), a followed pixel, every
    /// unit ticked every cycle, or an injected fault. Without it those fields of [`Ctx`] are
    /// known to be off, and their tests are not compiled in.
    const OBS: bool;
}

/// The [`LoopMode`] of fast-forward `FF`, writer record `W` and observation `OBS`.
pub struct Loop<const FF: bool, const W: bool, const OBS: bool>;

impl<const FF: bool, const W: bool, const OBS: bool> LoopMode for Loop<FF, W, OBS> {
    const FF: bool = FF;
    const W: bool = W;
    const OBS: bool = OBS;
}

/// What a unit's tick sees of the rest of the device.
pub struct Ctx<'a> {
    /// Current cycle.
    pub now: u64,
    /// Viewport.
    pub width: u32,
    /// Viewport.
    pub height: u32,
    /// Method choices.
    pub cfg: ShadeConfig,
    /// Injected fault.
    pub fault: Option<Fault>,
    /// Triangle-order scoreboard and the triangles' set-up values.
    pub sb: &'a mut Scoreboard,
    /// Per-frame constants.
    pub fr: &'a Frame,
    /// The lanes' shared memo tables.
    pub memos: &'a mut math::Memos,
    /// Per unit: its held state and its accounting (one record, one bounds check).
    pub units: &'a mut [UnitAcc; MAX_UNITS],
    /// Something moved this cycle.
    pub moved: bool,
    /// Earliest future cycle at which a latency or interval expires.
    pub wake_at: u64,
    /// The pixel to follow.
    pub debug: Option<(u32, u32)>,
    /// Its events this cycle.
    pub events: &'a mut Vec<PixelEvent>,
    /// Lit pixels whose pow was skipped.
    pub spec_skipped: u64,
    /// Some probe wants unit-boundary transfers (golden vectors).
    pub want_transfers: bool,
    /// Every unit ticks every cycle (no naps).
    pub every: bool,
    /// Probes read the units' states every cycle (no state may be set ahead of its cycle).
    pub probing: bool,
    /// Transfers this cycle.
    pub transfers: &'a mut Vec<Transfer>,
    /// The framebuffer's depth and colour planes and its width, for host prefetch hints only
    /// (never dereferenced: [`Ctx::prefetch_pixel`]).
    pub fb_hint: (*const u32, *const [u8; 3], usize),
}

impl Ctx<'_> {
    /// Asks the host to bring pixel `(x, y)`'s depth and colour into its cache: the walker
    /// hints each row's first pixel when it emits the row, some tens of cycles before the
    /// depth unit tests it (+0.7 % cycles/s, docs/performance.md). A hint only: the model
    /// never reads it.
    #[inline(always)]
    pub fn prefetch_pixel(&self, x: i64, y: i64) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (d, c, w) = self.fb_hint;
            let i = (y as usize).wrapping_mul(w).wrapping_add(x as usize);
            // SAFETY: SSE is part of the x86_64 baseline, and a prefetch reads nothing into
            // the program and cannot fault, whatever the address.
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(d.wrapping_add(i) as *const i8);
                _mm_prefetch::<_MM_HINT_T0>(c.wrapping_add(i) as *const i8);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (x, y);
    }
}

impl Ctx<'_> {
    /// Sets unit `i`'s state for this cycle.
    #[inline]
    pub fn set(&mut self, i: usize, s: u8) {
        // Accounting on change only: a state held for many cycles (or over a fast-forward
        // jump) costs one compare per cycle, and the per-cycle totals are unchanged.
        let now = self.now;
        let u = &mut self.units[i & (MAX_UNITS - 1)];
        if u.state != s {
            u.acc[(u.state & 7) as usize] += now - u.since;
            u.since = now;
            u.state = s;
        }
    }

    /// Sets unit `i`'s state, `held` being the unit's own copy of it: a repeated state (the
    /// common case) costs one compare of a field the unit already has at hand.
    #[inline(always)]
    pub fn put(&mut self, held: &mut u8, i: usize, s: u8) {
        if *held != s {
            *held = s;
            self.set(i, s);
        }
    }

    /// Records a handshake on unit `i`'s input (and progress).
    #[inline]
    pub fn fire(&mut self, i: usize) {
        // A unit may fire twice in a cycle (take a span, emit a pixel): one handshake cycle.
        let stamp = self.now + 1;
        let u = &mut self.units[i & (MAX_UNITS - 1)];
        if u.fire_at != stamp {
            u.fire_at = stamp;
            u.fires += 1;
        }
        self.moved = true;
    }

    /// Records the handshake of unit `i`, which hands shakes at most once per cycle and owns its
    /// statistics slot: [`Ctx::fire`] without its once-per-cycle test.
    #[inline(always)]
    pub fn handshake(&mut self, i: usize, now: u64) {
        let u = &mut self.units[i & (MAX_UNITS - 1)];
        u.fire_at = now + 1;
        u.fires += 1;
        self.moved = true;
    }

    /// A tick that moved nothing and changed none of the unit's port levels: the unit naps
    /// (`nap`, its slot of a nap table) until `w`, its earliest timer (after `now`, or never),
    /// which a fast-forward jump (`FF`) also reads. Every unit ticking every cycle never naps.
    #[inline(always)]
    pub fn rest<M: LoopMode>(&mut self, nap: &mut u64, w: u64) {
        *nap = if M::OBS && self.every { 0 } else { w };
        if M::FF {
            self.wake(w);
        }
    }

    /// True when a unit's nap `nap` still holds at `now` (its tick would repeat the last one);
    /// only a fast-forward jump reads the wake-up.
    #[inline(always)]
    pub fn napping<M: LoopMode>(&mut self, nap: u64) -> bool {
        if self.now < nap {
            if M::FF {
                self.wake(nap);
            }
            return true;
        }
        false
    }

    /// Records progress without a handshake.
    #[inline]
    pub fn progress(&mut self) {
        self.moved = true;
    }

    /// Notes a future cycle at which something may change.
    #[inline]
    pub fn wake(&mut self, t: u64) {
        if t > self.now && t < self.wake_at {
            self.wake_at = t;
        }
    }

    /// Records a word crossing unit boundary `tap` (call only when `want_transfers`).
    #[cold]
    pub fn tap(&mut self, tap: Tap, lane: u16, v: &[i128]) {
        let mut t = Transfer {
            tap,
            lane,
            cycle: self.now,
            v: [0; probe::MAX_FIELDS],
        };
        t.v[..v.len()].copy_from_slice(v);
        self.transfers.push(t);
    }

    /// True when (x, y) is the followed pixel.
    #[inline]
    pub fn debug_hit(&self, x: u32, y: u32) -> bool {
        self.debug == Some((x, y))
    }

    /// Records an event of the followed pixel.
    pub fn event(
        &mut self,
        unit: &'static str,
        lane: u16,
        p: &Pix,
        values: [i64; 4],
        labels: &'static str,
    ) {
        self.events.push(PixelEvent {
            cycle: self.now,
            unit,
            lane,
            x: p.x,
            y: p.y,
            triangle: p.seq,
            values,
            labels,
            color: p.color,
        });
    }
}
