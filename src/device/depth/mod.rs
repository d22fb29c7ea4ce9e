//! The per-pixel triangle-order scoreboard, the depth test and write arbiter, and the
//! framebuffer ports.
//!
//! Order (SPEC §5): triangles may overlap, lanes run ahead of one another. Every dispatched
//! triangle holds a scoreboard entry (its clipped pixel bounding box, its snapped vertices,
//! items still walking, fragments still in flight) until its last fragment has left a write
//! port. A fragment of triangle t may enter a port only when no older, unfinished triangle
//! covers its pixel (box test, then the three edge functions at the pixel centre); otherwise
//! it waits at the head of its lane's pixel FIFO (stall reason `order`). A fragment may thus
//! wait for an older fragment that has not even been interpolated yet: the cost of keeping
//! order shows as `order` stalls. (A box-only test was tried first: neighbouring triangles'
//! boxes overlap, and the default scene took 81,928 cycles against 66,406 with the edge test.)
//!
//! Unit `depth_test`: `write_ports` ports, each with the file's latency and interval; ports
//! `pix_in[lane]` (pixel FIFOs) and the framebuffer. Each lane's FIFO has one read port, so a
//! lane feeds at most one write port per cycle; lanes are served round-robin. A port is never
//! output-full: its sink, the framebuffer, takes every write, and writes retire before the
//! cycle's issue, so a port holds at most ⌈latency / interval⌉ writes — fewer than its
//! pipeline registers (`Pipe::regs`) — and its in-flight count is not kept.

use crate::device::chain::FIFO;
use crate::device::fifo::Pipe;
use crate::device::ring::Ring;
use crate::device::{Ctx, Lane, LoopMode, Pix, ST_BUSY, ST_IDLE, ST_ORDER};
use crate::shade::setup::TriSetup;

mod framebuffer;
mod scoreboard;
#[cfg(test)]
mod tests;

pub use framebuffer::{Framebuffer, WriterCycles, WriterRecord};
pub use scoreboard::Scoreboard;
use scoreboard::*;

/// Lanes the arbiter can serve (its lane masks are u32).
const MAX_LANES: usize = 32;

/// Write ports at most (the port masks are u32).
const MAX_PORTS: usize = 32;

/// The depth-test and write-arbiter unit with its ports.
#[derive(Debug, Clone)]
pub struct DepthUnit {
    /// The write ports (one record each, in a fixed table indexed by mask: no bounds check).
    ports: [Port; MAX_PORTS],
    /// Every port (bit `p`).
    all: u32,
    /// Ports (bit `p`) that may be inside their issue interval: issued less than an interval
    /// ago (never set at interval 1, where a port that issued is free the next cycle).
    in_interval: u32,
    /// `all` if the interval exceeds one cycle, else 0 (what an issue adds to `in_interval`).
    long_ii: u32,
    /// Every port's latency (cycles from issue to the framebuffer write's retirement).
    lat: u32,
    /// Every port's issue interval.
    ii: u32,
    /// Every port's fragments in flight, in issue order. All ports share one latency, so
    /// issue order is ready order: retirement looks at the front only, and an idle unit
    /// costs one compare.
    inflight: Flights,
    /// The front write's leaving cycle (`u64::MAX`: none in flight), so that a cycle without
    /// a retirement costs one compare.
    next_retire: u64,
    rr: usize,
    /// Ports (bit `p`) whose state may not be idle: a port outside it and outside
    /// `in_interval` holds state idle and is free, so a cycle that offers it nothing leaves
    /// it as it is.
    unsettled: u32,
    /// The lanes whose pixel FIFO holds a fragment (bit `l`): set by the pixel-FIFO writer's
    /// push ([`DepthUnit::pushed`]), cleared by the pop that empties it. The mask, not the
    /// FIFOs' lengths, is what a cycle reads.
    nonempty: u32,
    /// Fragments tested.
    pub tested: u64,
    /// Fragments written (depth passed).
    pub writes: u64,
    /// Cycles a lane's head fragment waited on the scoreboard.
    pub order_waits: u64,
    /// Per lane: the head fragment (seq, x, y) last found blocked, and by which triangle.
    memo: [((u32, u32, u32), u32); MAX_LANES],
}

/// One fragment in a write port's pipeline.
#[derive(Debug, Clone, Copy)]
struct Flight {
    /// The cycle it leaves the pipeline (`u64::MAX` in a free entry).
    ready: u64,
    /// Its triangle (all a retiring write needs, so the pipeline holds no pixel token).
    seq: u32,
}

/// The ring of in-flight writes.
#[derive(Debug, Clone)]
struct Flights {
    buf: Ring<Flight>,
    /// Front entry.
    head: usize,
    /// Entries in use.
    len: usize,
}

impl Flights {
    /// Enters a write (the newest: all ports share one latency, so also the last to leave).
    #[inline]
    fn push(&mut self, ready: u64, seq: u32) {
        debug_assert!(
            self.len == 0 || self.buf.at(self.head + self.len - 1).ready <= ready,
            "write ports share one latency"
        );
        debug_assert!(
            self.len < self.buf.slots(),
            "the ring holds every port's registers"
        );
        *self.buf.at_mut(self.head + self.len) = Flight { ready, seq };
        self.len += 1;
    }
}

/// One write port of the depth unit.
#[derive(Debug, Clone, Copy)]
struct Port {
    /// Statistics slot.
    stat: usize,
    /// Its copy of the state last set (u8::MAX: none yet), so that re-setting the same state
    /// costs one compare.
    held: u8,
    /// First cycle at which it accepts again. The port keeps its timing itself (no other unit
    /// issues on a write port or reads its timing, so it has no shared `Clock`).
    next_issue: u64,
}

impl DepthUnit {
    /// One port per statistics slot in `stats`.
    pub fn new(stats: Vec<usize>, lat: u32, ii: u32) -> DepthUnit {
        let ports_n = stats.len();
        assert!(ports_n <= MAX_PORTS, "the depth unit's port masks are u32");
        let mut ports = [Port {
            stat: 0,
            held: u8::MAX,
            next_issue: 0,
        }; MAX_PORTS];
        for (pt, &stat) in ports.iter_mut().zip(&stats) {
            pt.stat = stat;
        }
        let regs = Pipe::<u32>::regs(lat, ii);
        let cap = (ports_n * regs).max(1).next_power_of_two();
        let all = if ports_n >= 32 {
            u32::MAX
        } else {
            (1u32 << ports_n) - 1
        };
        DepthUnit {
            ports,
            all,
            in_interval: 0,
            long_ii: if ii > 1 { all } else { 0 },
            lat,
            ii,
            inflight: Flights {
                buf: Ring::new(
                    cap,
                    Flight {
                        ready: u64::MAX,
                        seq: 0,
                    },
                ),
                head: 0,
                len: 0,
            },
            next_retire: u64::MAX,
            rr: 0,
            unsettled: all,
            nonempty: 0,
            tested: 0,
            writes: 0,
            order_waits: 0,
            memo: [((u32::MAX, 0, 0), 0); MAX_LANES],
        }
    }

    /// One cycle: retire finished writes, then issue up to one fragment per free port.
    #[inline(always)]
    pub fn tick<M: LoopMode>(&mut self, cx: &mut Ctx, lanes: &mut [Lane], fb: &mut Framebuffer) {
        let now = cx.now;
        // Every port's retirements, then the scoreboard, then issue (as the SPEC orders them).
        if now >= self.next_retire {
            self.retire_writes(cx);
        } else {
            // What `Ctx::wake` does for a later cycle (or none: `u64::MAX`), without a branch.
            cx.wake_at = cx.wake_at.min(self.next_retire);
        }
        if cx.sb.retire() {
            cx.progress();
        }
        if M::W && now > u32::MAX as u64 {
            // (One test per tick: a run reaches this only after 2^32 cycles.)
            if let Some(w) = &mut fb.writers {
                w.cycle.widen();
            }
        }
        let n = lanes.len().min(MAX_LANES);
        let lanes = &mut lanes[..n];
        let nonempty = self.nonempty;
        debug_assert_eq!(
            nonempty,
            (0..n).fold(0, |m, l| m | (!lanes[l].chain.is_empty(FIFO) as u32) << l),
            "the pixel FIFOs' mask"
        );
        // The ports past their interval. Only a port that issued within its interval can be
        // inside it (none at interval 1): those are busy this cycle, or free again.
        let mut free = self.all;
        let mut u = self.in_interval;
        while u != 0 {
            let pi = u.trailing_zeros() as usize;
            u &= u - 1;
            let pt = &mut self.ports[pi & (MAX_PORTS - 1)];
            if now < pt.next_issue {
                cx.wake(pt.next_issue);
                cx.put(&mut pt.held, pt.stat, ST_BUSY);
                free &= !(1 << pi);
            } else {
                self.in_interval &= !(1 << pi);
            }
        }
        let mut waiting = false;
        if nonempty != 0 {
            // The free ports, lowest first, take the lanes of one round-robin walk from `rr`
            // whose head fragment is not blocked (the same lanes, in the same order, as each
            // port searching from the lane after the previous port's pick). The walk is one
            // u64: lanes `rr..n` in their own bits, lanes `0..rr` 32 bits up, so a bit's
            // position modulo 32 is its lane (no rotation mask, no wrap-around subtraction).
            let rr = self.rr;
            let below = !(u32::MAX << (rr & 31));
            let mut walk = (nonempty & !below) as u64 | ((nonempty & below) as u64) << 32;
            // Taps and the followed pixel are off in a timed run: one test per cycle.
            let observing = M::OBS && (cx.want_transfers || cx.debug.is_some());
            // The four framebuffer planes cut to one length: one bounds check per write.
            let len = fb.depth.len();
            let width = fb.width as usize;
            let (depth, color) = (&mut fb.depth[..], &mut fb.color[..len]);
            // The writer record, if kept (`W`; `narrow`: 32-bit cycles until the run passes
            // `u32::MAX`; the planes not in use are empty).
            let (writer_lane, cycle32, cycle64, narrow): (&mut [u8], &mut [u32], &mut [u64], bool) =
                match &mut fb.writers {
                    Some(WriterRecord { lane, cycle }) if M::W => match cycle {
                        WriterCycles::Narrow(v) => (&mut lane[..len], &mut v[..len], &mut [], true),
                        WriterCycles::Wide(v) => (&mut lane[..len], &mut [], &mut v[..len], false),
                    },
                    _ => (&mut [], &mut [], &mut [], false),
                };
            let free0 = free;
            // The last lane served (`n`: none yet this cycle).
            let mut last = n;
            while walk != 0 && free != 0 {
                let l = walk.trailing_zeros() as usize & (MAX_LANES - 1);
                walk &= walk - 1;
                let chain = &mut lanes[l].chain;
                let f = chain.front(FIFO);
                // No older triangle meeting the head triangle's box is left (the common case).
                if cx.sb.has_older(f.seq)
                    && order_blocked(cx.sb, &mut self.memo[l & (MAX_LANES - 1)], f)
                {
                    waiting = true;
                    continue;
                }
                let pi = free.trailing_zeros() as usize;
                free &= free - 1;
                last = l;
                let pt = &mut self.ports[pi & (MAX_PORTS - 1)];
                pt.next_issue = now + self.ii as u64;
                self.tested += 1;
                // Only the fields written are read; the pop below discards its copy.
                let (seq, idx, z, rgb) = (f.seq, f.y as usize * width + f.x as usize, f.z, f.color);
                let pass = z < depth[idx];
                if observing {
                    Self::observe(cx, f, l, pass);
                }
                chain.pop_fifo(now);
                // (No branch: whether the lane's FIFO emptied follows the pixel stream.)
                self.nonempty &= !((chain.is_empty(FIFO) as u32) << l);
                if pass {
                    depth[idx] = z;
                    color[idx] = rgb;
                    if M::W {
                        writer_lane[idx] = l as u8;
                        if narrow {
                            cycle32[idx] = now as u32;
                        } else {
                            cycle64[idx] = now;
                        }
                    }
                }
                self.writes += pass as u64;
                self.inflight.push(now + self.lat as u64, seq);
                // A port issues at most once a cycle and owns its statistics slot.
                cx.handshake(pt.stat, now);
                cx.put(&mut pt.held, pt.stat, ST_BUSY);
            }
            if last != n {
                self.rr = if last + 1 == n { 0 } else { last + 1 };
                // Issued: busy now, and inside their interval if that is longer than a cycle.
                let issued = free0 & !free;
                self.unsettled |= issued;
                self.in_interval |= issued & self.long_ii;
                // The front leaves first (one latency): a push moves the cached time only
                // into an empty ring.
                self.next_retire = self.next_retire.min(now + self.lat as u64);
            }
        }
        // The free ports left find no lane: order-stalled if a head fragment waits, else idle.
        // Without a waiting fragment a settled port would stay idle, so only the others are
        // looked at.
        let mut rest = free & if waiting { u32::MAX } else { self.unsettled };
        if rest == 0 {
            return;
        }
        let fail = if waiting {
            self.order_waits += rest.count_ones() as u64;
            self.unsettled |= rest;
            ST_ORDER
        } else {
            self.unsettled &= !rest;
            ST_IDLE
        };
        while rest != 0 {
            let pi = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            let pt = &mut self.ports[pi & (MAX_PORTS - 1)];
            cx.put(&mut pt.held, pt.stat, fail);
        }
    }

    /// Notes the push of a fragment into lane `l`'s pixel FIFO.
    #[inline(always)]
    pub fn pushed(&mut self, l: usize) {
        self.nonempty |= 1 << (l & (MAX_LANES - 1));
    }

    /// Retires the writes whose time has come (they leave in issue order) and wakes the
    /// unit for the next one.
    #[inline(always)]
    fn retire_writes(&mut self, cx: &mut Ctx) {
        let now = cx.now;
        let q = &mut self.inflight;
        // Consecutive writes of one triangle are counted off together.
        // Called when the front's time has come: at least one write leaves. A free entry
        // reads as never ready (`u64::MAX`), so the loop's one exit test also ends it at an
        // empty ring; each write counts itself off (no branch on a change of triangle).
        loop {
            let e = *q.buf.at(q.head);
            if e.ready > now {
                self.next_retire = e.ready;
                cx.wake(e.ready);
                break;
            }
            q.buf.at_mut(q.head).ready = u64::MAX;
            q.head = q.buf.wrap(q.head + 1);
            q.len -= 1;
            cx.sb.frag_done(e.seq);
        }
        cx.progress();
    }

    /// The transfer taps and the followed pixel's event of one tested fragment.
    #[cold]
    #[inline(never)]
    fn observe(cx: &mut Ctx, p: &Pix, l: usize, pass: bool) {
        if cx.want_transfers {
            crate::device::lighting::tap_pix(cx, crate::device::Tap::DepthIn, p, l as u16);
            let c = p.color.map(|c| c as i128);
            let (s, x, y, z) = (p.seq as i128, p.x as i128, p.y as i128, p.z as i128);
            let v = [s, x, y, z, c[0], c[1], c[2], pass as i128];
            cx.tap(crate::device::Tap::DepthOut, l as u16, &v);
        }
        if cx.debug_hit(p.x, p.y) {
            let c = p.color;
            cx.event(
                "depth_test",
                l as u16,
                p,
                [
                    p.z as i64,
                    pass as i64,
                    c[0] as i64,
                    ((c[1] as i64) << 8) | c[2] as i64,
                ],
                "z, written, r, g<<8|b",
            );
        }
    }
}
