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

use super::chain::FIFO;
use super::fifo::Pipe;
use super::{Ctx, Lane, LoopMode, Pix, ST_BUSY, ST_IDLE, ST_ORDER};
use crate::shade::setup::TriSetup;

/// Scoreboard entries at most (its masks are u64).
const SB_MAX: usize = 64;

/// One in-flight triangle.
#[derive(Debug, Clone, Copy)]
pub struct SbSlot {
    /// Its set-up values (read by the lanes).
    pub setup: TriSetup,
    /// Clipped pixel box (x_lo, x_hi, y_lo, y_hi).
    pub bbox: (i64, i64, i64, i64),
    /// Items not yet fully interpolated.
    pub items: u32,
    /// Fragments emitted but not yet retired from a write port.
    pub frags: u32,
    /// All items sent to lanes.
    pub dispatched: bool,
}

impl SbSlot {
    #[inline]
    fn finished(&self) -> bool {
        // One test, not three: the head entry's finishing is rare, its fields' values are not.
        self.dispatched & ((self.items | self.frags) == 0)
    }
}

/// The scoreboard: a ring of in-flight triangles in sequence order.
#[derive(Debug, Clone)]
pub struct Scoreboard {
    slots: [SbSlot; SB_MAX],
    /// Each entry's pixel box again, packed (`x_lo, x_hi, y_lo, y_hi`; clipped to the
    /// viewport, so i32): the order search scans these and touches an entry only on a hit.
    boxes: [[i32; 4]; SB_MAX],
    /// Each entry's three edge functions at pixel centres, `a·px + b·py + c ≥ 0` inside (the
    /// top-left rule folded into `c`), so the order search's coverage test is three dot
    /// products.
    edges: [[[i64; 3]; 3]; SB_MAX],
    /// Per entry: the entries (bit = ring index) that were in use when it was allocated (all
    /// older) whose boxes intersect its box and whose triangles no edge of either separates
    /// (a mesh's neighbours share an edge: their boxes meet, their pixels do not; dropping them
    /// cut the order searches of the default scene from 34 K to 0.8 K). Only these can ever
    /// block its fragments, so the order search visits them alone (set once per triangle at
    /// `alloc`). A retiring
    /// entry leaves every mask, and the search drops the candidates it finds finished, so a
    /// triangle whose older neighbours are all done has an empty mask.
    overlap: [u64; SB_MAX],
    /// Each entry's three edges in sub-pixel units, `[a, b, c]` with `a·vx + b·vy + c < 0`
    /// exactly where a point lies outside the edge's closed half-plane as its top-left rule
    /// counts it (made once at `alloc`, so a candidate pair's separation test evaluates only).
    sep: [[[i64; 3]; 3]; SB_MAX],
    /// The capacity less one (a power of two, so an index is a mask; below `SB_MAX`).
    mask: usize,
    /// Oldest unretired sequence number.
    pub head: u32,
    /// Next sequence number.
    pub tail: u32,
    /// Sum over cycles of entries in use (occupancy).
    pub max_used: u32,
    /// Some entry may have finished since the last [`Scoreboard::retire`] (set by every
    /// change that can finish one: a write retired, an item done, the last item sent), so a
    /// cycle without one skips the head's test.
    check: bool,
}

impl Scoreboard {
    /// A scoreboard of `cap` entries.
    pub fn new(cap: usize, blank: TriSetup) -> Scoreboard {
        let s = SbSlot {
            setup: blank,
            bbox: (1, 0, 1, 0),
            items: 0,
            frags: 0,
            dispatched: false,
        };
        assert!(
            cap.is_power_of_two() && cap <= SB_MAX,
            "scoreboard capacity must be a power of two of at most 64 (a u64 mask)"
        );
        Scoreboard {
            slots: [s; SB_MAX],
            boxes: [[1, 0, 1, 0]; SB_MAX],
            edges: [[[0; 3]; 3]; SB_MAX],
            overlap: [0; SB_MAX],
            sep: [[[0; 3]; 3]; SB_MAX],
            mask: cap - 1,
            head: 0,
            tail: 0,
            max_used: 0,
            check: false,
        }
    }

    /// Entry of `seq`.
    #[inline]
    pub fn slot(&self, seq: u32) -> &SbSlot {
        &self.slots[seq as usize & self.mask & (SB_MAX - 1)]
    }

    /// Entry of `seq`, mutable.
    /// One write of triangle `seq` has left its port.
    #[inline(always)]
    pub fn frag_done(&mut self, seq: u32) {
        self.slot_mut(seq).frags -= 1;
        self.check = true;
    }

    /// One item of triangle `seq` is done (its last span taken or its last pixel emitted).
    #[inline(always)]
    pub fn item_done(&mut self, seq: u32) {
        self.slot_mut(seq).items -= 1;
        self.check = true;
    }

    /// Every item of triangle `seq` has been sent.
    #[inline(always)]
    pub fn all_sent(&mut self, seq: u32) {
        self.slot_mut(seq).dispatched = true;
        self.check = true;
    }

    #[inline]
    pub fn slot_mut(&mut self, seq: u32) -> &mut SbSlot {
        &mut self.slots[seq as usize & self.mask & (SB_MAX - 1)]
    }

    /// True when an entry is free.
    #[inline]
    pub fn can_alloc(&self) -> bool {
        ((self.tail - self.head) as usize) <= self.mask
    }

    /// Entries in use.
    #[inline]
    pub fn used(&self) -> u32 {
        self.tail - self.head
    }

    /// Takes an entry for a new triangle; returns its sequence number. Inlined into its one
    /// call site, so `setup` goes to its entry without a copy on the stack.
    #[inline]
    pub fn alloc(&mut self, setup: TriSetup, bbox: (i64, i64, i64, i64)) -> u32 {
        let seq = self.tail;
        let c = |v: i64| v.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        let nb = [c(bbox.0), c(bbox.1), c(bbox.2), c(bbox.3)];
        // Inclusive boxes intersect when each range starts before the other ends (an empty
        // older box may pass: a superset is harmless, the pixel test rejects it).
        let mut ov = 0u64;
        for s in self.head..seq {
            let i = s as usize & self.mask;
            let b = self.boxes[i];
            // Four compares and no branch: whether boxes meet is data, not a pattern.
            let hit = (b[0] <= nb[1]) & (b[1] >= nb[0]) & (b[2] <= nb[3]) & (b[3] >= nb[2]);
            ov |= (hit as u64) << i;
        }
        // Boxes meet for every neighbour of a mesh; an edge of either triangle with the other
        // wholly on its outer side (pixel sets disjoint) drops the pair for good.
        let nv = &setup.geom.v;
        let ne = sep_edges(nv);
        let mut hits = ov;
        while hits != 0 {
            let i = hits.trailing_zeros() as usize & (SB_MAX - 1);
            hits &= hits - 1;
            let old = &self.slots[i].setup.geom.v;
            let apart = outside(&self.sep[i], nv) | outside(&ne, old);
            ov &= !((apart as u64) << i);
        }
        self.overlap[seq as usize & self.mask] = ov;
        self.sep[seq as usize & self.mask] = ne;
        self.boxes[seq as usize & self.mask] = nb;
        self.edges[seq as usize & self.mask] = edge_functions(&setup.geom.v, setup.geom.sub_bits);
        *self.slot_mut(seq) = SbSlot {
            setup,
            bbox,
            items: 0,
            frags: 0,
            dispatched: false,
        };
        self.tail += 1;
        self.max_used = self.max_used.max(self.used());
        seq
    }

    /// Retires finished triangles from the head; true if any retired.
    pub fn retire(&mut self) -> bool {
        // Finishing is final and only the calls below finish an entry, so without one since
        // the last retirement test the head is as it was.
        if !self.check {
            return false;
        }
        self.check = false;
        if !(self.head < self.tail && self.slot(self.head).finished()) {
            return false;
        }
        let h0 = self.head;
        while self.head < self.tail && self.slot(self.head).finished() {
            self.head += 1;
        }
        // The retired entries leave every live candidate mask (a free entry's mask is
        // written afresh at its `alloc`, so the pass covers the live range only).
        let mut gone = 0u64;
        for s in h0..self.head {
            gone |= 1u64 << (s as usize & self.mask & (SB_MAX - 1));
        }
        for s in self.head..self.tail {
            self.overlap[s as usize & self.mask & (SB_MAX - 1)] &= !gone;
        }
        true
    }

    /// True when some older triangle whose box meets `seq`'s is not yet known finished (false:
    /// no fragment of `seq` waits for order).
    #[inline]
    pub fn has_older(&self, seq: u32) -> bool {
        self.overlap[seq as usize & self.mask & (SB_MAX - 1)] != 0
    }

    /// True while an older unfinished triangle's box holds pixel (x, y).
    #[inline]
    pub fn blocked(&mut self, seq: u32, x: u32, y: u32) -> bool {
        self.blocker(seq, x, y, self.head).is_some()
    }

    /// The oldest unfinished triangle in `from..seq` that covers pixel (x, y), if any.
    ///
    /// Coverage is fixed and finishing is final, so a triangle found not to cover (or
    /// finished) never blocks that pixel later: a waiting fragment resumes its search after
    /// its last blocker instead of from the head.
    #[inline]
    pub fn blocker(&mut self, seq: u32, x: u32, y: u32, from: u32) -> Option<u32> {
        let s0 = from.max(self.head);
        if s0 >= seq {
            return None;
        }
        // The candidates as offsets from `s0` (bit k: triangle s0 + k), oldest first, limited
        // to `s0..seq` (at most 63 entries: `seq` holds one of at most 64).
        // The tables hold `SB_MAX` entries and `mask < SB_MAX`: masking once more by
        // `SB_MAX - 1` changes no index and lets the compiler drop the bounds checks.
        let m = self.mask & (SB_MAX - 1);
        let ov = self.overlap[seq as usize & m];
        let sh = s0 as usize & m;
        let rot = if m == 63 {
            ov.rotate_right(sh as u32)
        } else {
            (ov | ov << (m + 1)) >> sh
        };
        let mut cand = rot & ((1u64 << (seq - s0)) - 1);
        // Pixel coordinates are below 16384 (the viewport limit), so i32 holds them.
        let (xi, yi) = (x as i32, y as i32);
        while cand != 0 {
            let s = s0 + cand.trailing_zeros();
            cand &= cand - 1;
            let i = s as usize & m;
            let b = self.boxes[i];
            if xi >= b[0] && xi <= b[1] && yi >= b[2] && yi <= b[3] {
                if self.slots[i].finished() {
                    // Finishing is final: it never blocks `seq` again.
                    self.overlap[seq as usize & m] &= !(1u64 << i);
                } else if covers(&self.edges[i], x as i64, y as i64) {
                    return Some(s);
                }
            }
        }
        None
    }

    /// True while triangle `seq` (older than a waiting fragment's) still holds its entry.
    #[inline]
    fn unfinished(&self, seq: u32) -> bool {
        seq >= self.head && seq < self.tail && !self.slot(seq).finished()
    }
}

/// The scoreboard's coverage test of an older triangle at pixel centres: the three edge
/// functions with the top-left rule (the same rule the edge walker's DDAs implement), as
/// `a·px + b·py + c` per edge. With `one = 2^bits` and the centre `(px·one + one/2, …)`,
/// `dx·(cy − ay) − dy·(cx − ax)` expands exactly (no term leaves i64 for snapped vertices
/// inside the guard band) to `−dy·one·px + dx·one·py + dx·(one/2 − ay) − dy·(one/2 − ax)`;
/// an edge that is not top-left excludes `e = 0`, which is `e − 1 ≥ 0`.
fn edge_functions(v: &[(i64, i64); 3], bits: u32) -> [[i64; 3]; 3] {
    let one = 1i64 << bits;
    let h = one >> 1;
    let mut out = [[0; 3]; 3];
    for (k, (a, b)) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])]
        .into_iter()
        .enumerate()
    {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let top_left = crate::geom::is_top_left(dx, dy);
        out[k] = [
            -dy * one,
            dx * one,
            dx * (h - a.1) - dy * (h - a.0) - !top_left as i64,
        ];
    }
    out
}

/// Triangle `v`'s three edges as `[a, b, c]` for `outside`'s test: with `(p, q)` an edge,
/// `e = dx·(vy − py) − dy·(vx − px)` is `−dy·vx + dx·vy + (dy·px − dx·py)`, and the edge's
/// exclusion threshold (`e < 0` for a top-left edge, which covers `e = 0`; `e ≤ 0`, which is
/// `e − 1 < 0`, for any other) is folded into `c`. Coordinates inside the guard band (below
/// 2^28 sub-pixel units) keep every product and sum inside i64.
fn sep_edges(v: &[(i64, i64); 3]) -> [[i64; 3]; 3] {
    let mut out = [[0; 3]; 3];
    for (k, (p, q)) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])]
        .into_iter()
        .enumerate()
    {
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let top_left = crate::geom::is_top_left(dx, dy);
        out[k] = [-dy, dx, dy * p.0 - dx * p.1 - !top_left as i64];
    }
    out
}

/// True when an edge of a triangle (its `sep_edges`) has all of triangle `b` on its outer side,
/// so that no pixel centre is covered by both. Both are wound with `area2 > 0` (inside is
/// `e ≥ 0`) and every fragment of either lies in its closed triangle, covered by its own
/// top-left rule, so an edge whose exclusion test holds at `b`'s three vertices holds on
/// `b`'s hull (an affine function is at most its largest vertex value there).
#[inline]
fn outside(e: &[[i64; 3]; 3], b: &[(i64, i64); 3]) -> bool {
    let mut sep = false;
    for f in e {
        let ev = |v: (i64, i64)| f[0] * v.0 + f[1] * v.1 + f[2];
        sep |= ev(b[0]).max(ev(b[1])).max(ev(b[2])) < 0;
    }
    sep
}

/// True when pixel (px, py)'s centre lies inside the triangle of edge functions `e`.
#[inline]
fn covers(e: &[[i64; 3]; 3], px: i64, py: i64) -> bool {
    e.iter().all(|f| f[0] * px + f[1] * py + f[2] >= 0)
}

/// True while an older unfinished triangle covers the pixel of head fragment `f` (the
/// lane's memo remembers the last blocker, so a waiting fragment re-checks only that one).
#[inline]
fn order_blocked(sb: &mut Scoreboard, memo: &mut ((u32, u32, u32), u32), f: &Pix) -> bool {
    let key = (f.seq, f.x, f.y);
    let from = if memo.0 == key {
        if sb.unfinished(memo.1) {
            return true;
        }
        memo.1 + 1
    } else {
        0
    };
    match sb.blocker(f.seq, f.x, f.y, from) {
        Some(b) => {
            *memo = (key, b);
            true
        }
        None => false,
    }
}

/// The framebuffer with its depth buffer and per-pixel writer record.
#[derive(Debug, Clone)]
pub struct Framebuffer {
    /// Width.
    pub width: u32,
    /// Colours.
    pub color: Vec<[u8; 3]>,
    /// Depth (u32::MAX where never written).
    pub depth: Vec<u32>,
    /// Each pixel's last writer, kept only for a run that asks for it
    /// ([`super::RunOptions::writers`]).
    pub writers: Option<WriterRecord>,
}

/// Which lane wrote each pixel last, and at which cycle: what `verify` reports on a mismatch.
/// No unit reads it, so a run that does not ask for it skips its two stores per write.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriterRecord {
    /// Lane that last wrote each pixel (u8::MAX: none).
    pub lane: Vec<u8>,
    /// Cycle of that write.
    pub cycle: WriterCycles,
}

impl WriterRecord {
    /// A record of `n` pixels none of which is written yet, every page of it mapped now (its
    /// page faults would otherwise land inside the cycle loop).
    pub fn new(n: usize) -> WriterRecord {
        WriterRecord {
            lane: vec![u8::MAX; n],
            cycle: WriterCycles::Narrow(super::written_plane(0u32, n)),
        }
    }
}

/// The cycle of each pixel's last write: 32 bits a pixel while the run's cycles fit in them
/// (a quarter less framebuffer traffic per depth write than 64), 64 bits from the first cycle
/// past `u32::MAX` on: [`WriterCycles::widen`] then copies the plane once, the run's only
/// allocation after its first cycle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WriterCycles {
    /// Every cycle written so far fits 32 bits.
    Narrow(Vec<u32>),
    /// The run has passed cycle `u32::MAX`.
    Wide(Vec<u64>),
}

impl Default for WriterCycles {
    fn default() -> WriterCycles {
        WriterCycles::Narrow(Vec::new())
    }
}

impl WriterCycles {
    /// The cycle of pixel `i`'s last write (0: never written).
    pub fn get(&self, i: usize) -> u64 {
        match self {
            WriterCycles::Narrow(v) => v[i] as u64,
            WriterCycles::Wide(v) => v[i],
        }
    }

    /// Pixels.
    pub fn len(&self) -> usize {
        match self {
            WriterCycles::Narrow(v) => v.len(),
            WriterCycles::Wide(v) => v.len(),
        }
    }

    /// True for an empty frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every cycle as 64 bits.
    pub fn to_vec(&self) -> Vec<u64> {
        (0..self.len()).map(|i| self.get(i)).collect()
    }

    /// Switches to 64-bit cycles, keeping the values (nothing to do when already wide).
    #[cold]
    #[inline(never)]
    pub fn widen(&mut self) {
        if let WriterCycles::Narrow(v) = self {
            *self = WriterCycles::Wide(v.iter().map(|&c| c as u64).collect());
        }
    }
}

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

/// The ring of in-flight writes (its length is a power of two, so an index is a mask).
#[derive(Debug, Clone)]
struct Flights {
    buf: Vec<Flight>,
    /// Front entry.
    head: usize,
    /// Entries in use.
    len: usize,
}

impl Flights {
    /// Enters a write (the newest: all ports share one latency, so also the last to leave).
    #[inline]
    fn push(&mut self, ready: u64, seq: u32) {
        let mask = self.buf.len() - 1;
        debug_assert!(
            self.len == 0 || self.buf[(self.head + self.len - 1) & mask].ready <= ready,
            "write ports share one latency"
        );
        debug_assert!(
            self.len < self.buf.len(),
            "the ring holds every port's registers"
        );
        // SAFETY: masked by the ring's power-of-two length.
        unsafe {
            *self.buf.get_unchecked_mut((self.head + self.len) & mask) = Flight { ready, seq }
        };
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
                buf: vec![
                    Flight {
                        ready: u64::MAX,
                        seq: 0
                    };
                    cap
                ],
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
        let mask = q.buf.len() - 1;
        // Consecutive writes of one triangle are counted off together.
        // Called when the front's time has come: at least one write leaves. A free entry
        // reads as never ready (`u64::MAX`), so the loop's one exit test also ends it at an
        // empty ring; each write counts itself off (no branch on a change of triangle).
        loop {
            // SAFETY: `head` is kept masked by the ring's power-of-two length.
            let e = unsafe { *q.buf.get_unchecked(q.head) };
            if e.ready > now {
                self.next_retire = e.ready;
                cx.wake(e.ready);
                break;
            }
            // SAFETY: as above.
            unsafe { q.buf.get_unchecked_mut(q.head).ready = u64::MAX };
            q.head = (q.head + 1) & mask;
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
            super::lighting::tap_pix(cx, super::Tap::DepthIn, p, l as u16);
            let c = p.color.map(|c| c as i128);
            let (s, x, y, z) = (p.seq as i128, p.x as i128, p.y as i128, p.z as i128);
            let v = [s, x, y, z, c[0], c[1], c[2], pass as i128];
            cx.tap(super::Tap::DepthOut, l as u16, &v);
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

#[cfg(test)]
mod tests {
    use super::{outside, sep_edges, WriterCycles};

    #[test]
    fn writer_cycles_widen_keeping_their_values() {
        let mut w = WriterCycles::Narrow(vec![0, 7, u32::MAX]);
        assert_eq!(w.to_vec(), [0, 7, u32::MAX as u64]);
        w.widen();
        assert_eq!(w, WriterCycles::Wide(vec![0, 7, u32::MAX as u64]));
        w.widen();
        assert_eq!((w.len(), w.get(2)), (3, u32::MAX as u64));
    }

    fn separated(a: &[(i64, i64); 3], b: &[(i64, i64); 3]) -> bool {
        outside(&sep_edges(a), b)
    }

    #[test]
    fn shared_edge_separates_and_overlap_does_not() {
        // Counter-clockwise in the `e ≥ 0` sense (area2 > 0), sharing the edge (16,0)-(0,16).
        let a = [(0, 0), (16, 0), (0, 16)];
        let b = [(16, 0), (16, 16), (0, 16)];
        assert!(separated(&a, &b) | separated(&b, &a));
        // `c` overlaps `a`'s interior: no edge of either separates them.
        let c = [(4, 4), (32, 4), (4, 32)];
        assert!(!separated(&a, &c) && !separated(&c, &a));
        // `d` touches `a` at (8,8) from the outer side of `a`'s edge (16,0)->(0,16), which is
        // not top-left (it excludes e = 0): separated.
        let d = [(8, 8), (24, 8), (8, 24)];
        assert!(separated(&a, &d));
        // `f` touches `a` at (0,8) from the outer side of the top-left edge (0,16)->(0,0),
        // which covers e = 0: that edge alone does not separate them (nor does any other).
        let f = [(0, 8), (-16, 16), (-16, 0)];
        assert!(!separated(&a, &f) && !separated(&f, &a));
    }
}
