//! The per-pixel stages of a lane after the interpolator: the normaliser's per-pixel step
//! (exact: dot3 + rsqrt + scale; z-recurrence: the in-piece lerp), the lighting unit (dot
//! products and the colour sums) and the power unit. Each is an in-order stage with one issue
//! port; a pixel that does not need the stage's unit passes through its register in one cycle
//! without using the unit, so per-lane order is kept.
//!
//! Units `normalizer` (or `znorm_node` timing for the lerp), `lighting`, `pow`: latency and
//! interval from the device file; ports `pix_in` (valid/ready from the previous stage) and
//! `pix_out` (this stage's pipeline, read by the next).

use super::fifo::Pipe;
use super::math::Math;
use super::{
    Clock, Ctx, Pix, Tap, F_EXACT, F_LERP, F_LIGHT, F_POW, ST_BUSY, ST_IDLE, ST_OUT_FULL,
    ST_RESOURCE,
};
use crate::fixed::OverflowError;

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
    /// Pixels in this stage.
    pub pipe: Pipe<Pix>,
    /// Unit operations issued.
    pub ops: u64,
    /// `next_issue` of `clock` after this stage's last issue on it. Every issuer waits for a
    /// free clock, so nobody else can take it before then: the stage's own interval runs
    /// exactly while `now < busy_until` (the clock's `!free && owner == me`, without
    /// reading the clock).
    busy_until: u64,
    /// The pixel flags that make this stage use its unit (fixed by `kind`; kept as a mask so
    /// the per-pixel test is one AND).
    need_mask: u8,
    /// The pixel flags that send this stage's operation to `lerp_clock` instead (Norm:
    /// the z-recurrence lerp; none for the others).
    lerp_mask: u8,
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
            pipe: Pipe::new(Pipe::<Pix>::regs(lat, ii)),
            ops: 0,
            busy_until: 0,
            need_mask: match kind {
                Kind::Norm => F_EXACT | F_LERP,
                Kind::Light => F_LIGHT,
                Kind::Pow => F_POW,
            },
            lerp_mask: match kind {
                Kind::Norm => F_LERP,
                Kind::Light | Kind::Pow => 0,
            },
        }
    }

    #[inline]
    fn needs(&self, flags: u8) -> bool {
        flags & self.need_mask != 0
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

    /// One cycle: take the head of `input` if it is ready and this stage can accept it.
    #[inline(always)]
    pub fn tick(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<Pix>,
        m: &mut Math,
        lane: u16,
    ) -> Result<(), OverflowError> {
        // Fast path, the same outcome as the full tick's: nothing ready at the input.
        let now = cx.now;
        let waiting = match input.head() {
            None => None,
            Some(&(r, _)) if r > now => Some(r),
            Some((_, h)) => {
                if cx.want_transfers || self.pipe.is_full() || self.needs(h.flags) {
                    return self.tick_full(cx, clocks, input, m, lane);
                }
                // A pixel passing through without the unit: the full tick's outcome, without
                // its (large) frame.
                let own_busy = now < self.busy_until;
                if own_busy {
                    cx.wake(self.busy_until);
                }
                self.pipe.push_from(now, input);
                cx.fire(self.stat);
                cx.put(
                    &mut self.st,
                    self.stat,
                    if own_busy { ST_BUSY } else { ST_IDLE },
                );
                return Ok(());
            }
        };
        let own_busy = now < self.busy_until;
        if own_busy {
            cx.wake(self.busy_until);
        }
        if let Some(r) = waiting {
            cx.wake(r);
        }
        cx.put(
            &mut self.st,
            self.stat,
            if own_busy { ST_BUSY } else { ST_IDLE },
        );
        Ok(())
    }

    #[inline(always)]
    fn tick_full(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<Pix>,
        m: &mut Math,
        lane: u16,
    ) -> Result<(), OverflowError> {
        let now = cx.now;
        let me = self.stat as u16;
        let own_busy = now < self.busy_until;
        if own_busy {
            cx.wake(self.busy_until);
        }
        let Some(head) = input.ready(now) else {
            if let Some(t) = input.pending(now) {
                cx.wake(t);
            }
            cx.put(
                &mut self.st,
                self.stat,
                if own_busy { ST_BUSY } else { ST_IDLE },
            );
            return Ok(());
        };
        if self.pipe.is_full() {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            return Ok(());
        }
        // Only the flags are read before the token moves: one copy per stage, not three.
        let flags = head.flags;
        if !self.needs(flags) {
            let p = input.pop();
            if cx.want_transfers {
                self.tap_taken(cx, &p, lane);
            }
            self.pipe.push(now, p);
            cx.fire(self.stat);
            cx.put(
                &mut self.st,
                self.stat,
                if own_busy { ST_BUSY } else { ST_IDLE },
            );
            return Ok(());
        }
        let lerp = flags & self.lerp_mask != 0;
        let ci = if lerp { self.lerp_clock } else { self.clock };
        let clk = &mut clocks[ci];
        if !clk.free(now) {
            cx.wake(clk.next_issue);
            cx.put(
                &mut self.st,
                self.stat,
                if clk.owner == me {
                    ST_BUSY
                } else {
                    ST_RESOURCE
                },
            );
            return Ok(());
        }
        let ready = clk.issue(now, me);
        if !lerp {
            self.busy_until = clk.next_issue;
        }
        let mut p = input.pop();
        self.ops += 1;
        if cx.want_transfers {
            self.tap_taken(cx, &p, lane);
            let tap = match self.kind {
                Kind::Norm => Tap::NormIn,
                Kind::Light => Tap::LightIn,
                Kind::Pow => Tap::PowIn,
            };
            tap_pix(cx, tap, &p, lane);
        }
        match self.kind {
            Kind::Norm => {
                if p.flags & F_EXACT != 0 {
                    p.n = m.normalize(p.n, cx.memos)?;
                }
            }
            Kind::Light => {
                let (c, skipped) = m.color(p.n, cx.fr, cx.memos)?;
                p.color = c;
                if !skipped {
                    p.flags |= F_POW;
                } else {
                    cx.spec_skipped += 1;
                }
            }
            Kind::Pow => {}
        }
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
        self.pipe.push(ready, p);
        cx.fire(self.stat);
        cx.put(&mut self.st, self.stat, ST_BUSY);
        Ok(())
    }
}
