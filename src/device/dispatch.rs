//! Dispatch: gives each set-up triangle a sequence number and a scoreboard entry, and sends
//! work items to the lanes' FIFOs, at most one item per lane per cycle, lanes taken round-robin.
//!
//! - Triangle-parallel: the whole triangle is one item, sent to the next lane with room.
//! - Midline (M1): the triangle is split by its midpoints, recursively `midline_levels` times,
//!   into 4^levels sub-triangles whose vertices are exact on a grid with one more fraction bit
//!   per level (a midpoint is the sum of two doubled vertices). Each piece is an item walked
//!   with the PARENT's planes (one setup per parent). Pieces without a pixel centre in their
//!   box are dropped here.
//!
//! Ports `setup_in` (from setup) and `item_out[lane]` (lane FIFOs); no arithmetic latency.

use super::edge_walker::pixel_bounds;
use super::fifo::Pipe;
use super::nap::FrontNaps;
use super::{Ctx, LoopMode, WorkItem, ST_BUSY, ST_IDLE, ST_ORDER, ST_OUT_FULL};
use crate::hw::timing::Dispatch as Policy;
use crate::shade::setup::TriSetup;

/// Splits triangle `v` (grid of `bits` fraction bits) into its four midline pieces on the
/// grid of `bits + 1`: AKG, KBD, GDC, DGK, each counter-clockwise like the parent.
pub fn split4(v: &[(i64, i64); 3]) -> [[(i64, i64); 3]; 4] {
    let d = |p: (i64, i64)| (p.0 * 2, p.1 * 2);
    let s = |p: (i64, i64), q: (i64, i64)| (p.0 + q.0, p.1 + q.1);
    let (a, b, c) = (d(v[0]), d(v[1]), d(v[2]));
    let k = s(v[0], v[1]);
    let dd = s(v[1], v[2]);
    let g = s(v[0], v[2]);
    [[a, k, g], [k, b, dd], [g, dd, c], [dd, g, k]]
}

/// All pieces of `levels` recursive splits, appended to `out` with their grid bits.
pub fn subdivide(
    v: &[(i64, i64); 3],
    bits: u32,
    levels: u32,
    out: &mut Vec<([(i64, i64); 3], u32)>,
) {
    if levels == 0 {
        out.push((*v, bits));
        return;
    }
    for p in split4(v) {
        subdivide(&p, bits + 1, levels - 1, out);
    }
}

/// The dispatch unit.
#[derive(Debug, Clone)]
pub struct Dispatcher {
    policy: Policy,
    levels: u32,
    pieces: Vec<([(i64, i64); 3], u32)>,
    items: Vec<WorkItem>,
    next: usize,
    seq: u32,
    rr: usize,
    /// Statistics slot.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Items sent.
    pub sent: u64,
    /// Pieces dropped for having no pixel centre.
    pub dropped: u64,
}

impl Dispatcher {
    /// A dispatcher for `policy` with `levels` midline levels.
    pub fn new(policy: Policy, levels: u32, stat: usize) -> Dispatcher {
        let n = 4usize.pow(levels);
        Dispatcher {
            policy,
            levels,
            pieces: Vec::with_capacity(n),
            items: Vec::with_capacity(n),
            next: 0,
            seq: 0,
            rr: 0,
            stat,
            st: 0,
            sent: 0,
            dropped: 0,
        }
    }

    /// True when items of a triangle are still to be sent.
    pub fn active(&self) -> bool {
        self.next < self.items.len()
    }

    /// Queues piece `v` (grid of `bits`) as an item of the current triangle, or drops it
    /// when its box holds no pixel centre.
    #[inline]
    fn add_piece(&mut self, v: [(i64, i64); 3], bits: u32, w: u32, h: u32) {
        let b = pixel_bounds(&v, bits, w, h);
        if b.0 > b.1 || b.2 > b.3 {
            self.dropped += 1;
            return;
        }
        self.items.push(WorkItem {
            seq: self.seq,
            v,
            bits,
        });
    }

    /// Takes set-up triangle `s`: its scoreboard entry and its items. True when it has no
    /// item (nothing to send). Out of line, so the cycles that only send keep a small frame.
    #[inline(never)]
    fn begin(&mut self, cx: &mut Ctx, s: &TriSetup) -> bool {
        let (w, h) = (cx.width, cx.height);
        let bbox = pixel_bounds(&s.geom.v, s.geom.sub_bits, w, h);
        self.seq = cx.sb.alloc(*s, bbox);
        if cx.want_transfers {
            let planes = match s.class {
                crate::shade::Class::Phong => s.normal,
                _ => s.color,
            };
            let mut v = [0i128; 17];
            v[0] = self.seq as i128;
            v[1] = super::setup::class_code(s.class);
            for k in 0..3 {
                v[2 + k] = s.flat[k] as i128;
            }
            for (k, p) in std::iter::once(s.depth).chain(planes).enumerate() {
                v[5 + 3 * k] = p.a0 as i128;
                v[6 + 3 * k] = p.gx as i128;
                v[7 + 3 * k] = p.gy as i128;
            }
            cx.tap(super::Tap::SetupOut, 0, &v);
        }
        self.items.clear();
        self.next = 0;
        let levels = if self.policy == Policy::Midline {
            self.levels
        } else {
            0
        };
        let (v0, b0) = (s.geom.v, s.geom.sub_bits);
        // Levels 0 and 1 (every shipped device) without the recursion's buffer; the
        // pieces come in `subdivide`'s order either way.
        match levels {
            0 => self.add_piece(v0, b0, w, h),
            1 => {
                for v in split4(&v0) {
                    self.add_piece(v, b0 + 1, w, h);
                }
            }
            _ => {
                self.pieces.clear();
                subdivide(&v0, b0, levels, &mut self.pieces);
                for k in 0..self.pieces.len() {
                    let (v, bits) = self.pieces[k];
                    self.add_piece(v, bits, w, h);
                }
            }
        }
        cx.sb.slot_mut(self.seq).items = self.items.len() as u32;
        if self.items.is_empty() {
            cx.sb.all_sent(self.seq);
            cx.put(&mut self.st, self.stat, ST_BUSY);
            return true;
        }
        false
    }

    /// One cycle of the unit napping in `front.dispatch` (the loop's nap rule,
    /// docs/device.md "Naps"): unless its nap holds, take a set-up triangle from `input` when
    /// none is being sent and a scoreboard entry is free, then send items to the lanes with
    /// room. A take clears its own nap and setup's (`front.setup`: its pipe has room again); a send
    /// clears its own and every lane's edge walker's (`LaneUnit::Walker`, which read the item
    /// FIFOs); a tick that moved nothing naps until the head's leaving cycle, or until a
    /// neighbour wakes it (setup's push, a retirement, a walker's take). `FF` is the loop's
    /// fast-forward.
    #[inline(always)]
    pub fn tick<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        input: &mut Pipe<super::setup::SetupTok>,
        lanes: &mut super::LaneFifos,
        front: &mut FrontNaps,
    ) {
        if cx.napping::<M>(front.dispatch) {
            return;
        }
        let now = cx.now;
        let mut took = false;
        if !self.active() {
            let Some(s) = input.ready(now) else {
                let w = input.pending(now).unwrap_or(u64::MAX);
                cx.put(&mut self.st, self.stat, ST_IDLE);
                cx.rest::<M>(&mut front.dispatch, w);
                return;
            };
            if !cx.sb.can_alloc() {
                cx.put(&mut self.st, self.stat, ST_ORDER);
                cx.rest::<M>(&mut front.dispatch, u64::MAX);
                return;
            }
            cx.fire(self.stat);
            let empty = self.begin(cx, &s.0);
            input.pop();
            front.dispatch = 0;
            front.setup = 0;
            if empty {
                return;
            }
            took = true;
        }
        let n = lanes.len();
        if (0..n).all(|l| lanes.fifo(l).is_full()) {
            // Nothing can be sent this cycle (the loop below would send nothing).
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            if !took {
                cx.rest::<M>(&mut front.dispatch, u64::MAX);
            }
            return;
        }
        let mut sent = false;
        for i in 0..n {
            if self.next >= self.items.len() {
                break;
            }
            // (rr + i) mod n, with rr < n and i < n: one compare instead of a division.
            let t = self.rr + i;
            let l = if t >= n { t - n } else { t };
            let f = lanes.fifo(l);
            if !f.is_full() {
                f.push(cx.now, self.items[self.next]);
                self.next += 1;
                self.sent += 1;
                sent = true;
                self.rr = if l + 1 == n { 0 } else { l + 1 };
            }
        }
        if self.next >= self.items.len() {
            cx.sb.all_sent(self.seq);
        }
        if sent {
            cx.progress();
            cx.put(&mut self.st, self.stat, ST_BUSY);
            front.dispatch = 0;
            lanes.wake_walkers();
        } else {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            if !took {
                cx.rest::<M>(&mut front.dispatch, u64::MAX);
            }
        }
    }
}
