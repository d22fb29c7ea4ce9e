//! The edge walker: per lane, it walks a (sub-)triangle's rows with exact integer DDAs (adds
//! only after a per-item start), producing one span (row, first and last covered pixel) per
//! interval, with the row-start values of the attribute accumulators.
//!
//! Unit `edge_walker`: latency and interval from the device file; ports `item_in` (valid/ready
//! from the lane FIFO) and `span_out` (to the span pipeline).
//!
//! Coverage is the top-left rule on the item's own grid: a sub-triangle of level L has
//! `subpixel_bits + L` fraction bits, its vertices exact there (midpoints are sums). For each
//! edge a→b the covered pixels of a row satisfy `c + k·px ≥ 0` with `k = −dy·2^S` fixed and `c`
//! growing by `dx·2^S` per row, so the bound `ceil(−c/k)` (or `floor(c/−k)`) is kept as a
//! quotient and remainder that a row step advances with two adds and a compare.

use super::fifo::{Fifo, Pipe};
use super::math::Math;
use super::nap::{LaneNaps, LaneUnit};
use super::{
    Clock, Ctx, Fault, LoopMode, SpanTok, WorkItem, MAX_UNITS, ST_BUSY, ST_IDLE, ST_OUT_FULL,
    ST_RESOURCE,
};
use crate::shade::plane::Plane;
use crate::shade::{Class, Normalize};

/// One edge's exact per-row bound.
///
/// The row step is branch-free (the carries of a lane's successive items, and of the lanes
/// sharing the walker's code, follow no pattern a predictor could learn): the remainder's
/// carry is a sign.
#[derive(Debug, Clone, Copy, Default)]
pub struct EdgeDda {
    /// 0: lower bound on x, 1: upper bound on x, 2: horizontal (row in or out).
    kind: u8,
    /// The bound (kinds 0, 1) or the edge value c (kind 2).
    q: i64,
    /// Remainder of the bound's division, in [0, k).
    r: i64,
    /// Divisor (> 0).
    k: i64,
    /// Per-row step of `q` plus one (the carry's `+1`, taken back when there is none).
    sq1: i64,
    /// Per-row step of `r` less `k` (in [−k, 0)).
    srk: i64,
}

impl EdgeDda {
    /// The edge a→b at pixel row `py`, grid of `bits` fraction bits.
    ///
    /// Divisor `k = |dy|·2^bits` and step `s = ∓dx·2^bits` share the factor `2^bits`, so the
    /// step's quotient and remainder come from `dx / |dy|` (the remainder scaled back).
    #[inline(always)]
    fn new(a: (i64, i64), b: (i64, i64), bits: u32, py: i64) -> EdgeDda {
        let one = 1i64 << bits;
        let half = one >> 1;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let top_left = is_top_left(dx, dy);
        let bias = top_left as i64 - 1;
        let cy = py * one + half;
        let c = dx * (cy - a.1) - dy * (half - a.0) + bias;
        // The kinds as masks (the third edge's kind follows no pattern a predictor could
        // learn): a horizontal edge divides by one, `q = c` and a step of `dx·2^bits`.
        let sm = dy >> 63;
        let hz = (dy == 0) as i64;
        let ady = dy.abs() | hz;
        let k = (dy.abs() << bits) | hz;
        // dy < 0: k = −dy·2^bits > 0, lower bound ceil(−c / k); dy > 0: floor(c / k).
        let (q, r) = floor_div_rem((c ^ sm) - sm + ((k - 1) & sm), k);
        let (sq, sr) = floor_div_rem(((dx ^ sm) - sm) << (bits & (hz as u32).wrapping_neg()), ady);
        EdgeDda {
            kind: (1 + sm + hz) as u8,
            q,
            r,
            k,
            sq1: sq + 1,
            srk: sr * one - k,
        }
    }

    /// [`EdgeDda::new`] for an edge known to have `dy < 0` (a lower bound, top-left).
    #[inline(always)]
    fn lower(a: (i64, i64), b: (i64, i64), bits: u32, py: i64) -> EdgeDda {
        let one = 1i64 << bits;
        let half = one >> 1;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let c = dx * (py * one + half - a.1) - dy * (half - a.0);
        let k = -dy * one;
        let (q, r) = floor_div_rem(-c + k - 1, k);
        let (sq, sr) = floor_div_rem(-dx, -dy);
        EdgeDda {
            kind: 0,
            q,
            r,
            k,
            sq1: sq + 1,
            srk: sr * one - k,
        }
    }

    /// [`EdgeDda::new`] for an edge known to have `dy > 0` (an upper bound, not top-left).
    #[inline(always)]
    fn upper(a: (i64, i64), b: (i64, i64), bits: u32, py: i64) -> EdgeDda {
        let one = 1i64 << bits;
        let half = one >> 1;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let c = dx * (py * one + half - a.1) - dy * (half - a.0) - 1;
        let k = dy * one;
        let (q, r) = floor_div_rem(c, k);
        let (sq, sr) = floor_div_rem(dx, dy);
        EdgeDda {
            kind: 1,
            q,
            r,
            k,
            sq1: sq + 1,
            srk: sr * one - k,
        }
    }

    /// A lower bound that never admits a pixel (`q` stays `i64::MAX`).
    const NONE: EdgeDda = EdgeDda {
        kind: 0,
        q: i64::MAX,
        r: 0,
        k: 1,
        sq1: 1,
        srk: -1,
    };

    /// Advances one row: `q += sq`, `r += sr`, and a carry from `r` into `q` at `r ≥ k`.
    #[inline]
    fn step(&mut self) {
        let t = self.r + self.srk;
        // t < 0: no carry (r + sr < k); the sign mask takes back the carry and adds k back.
        let m = t >> 63;
        self.r = t + (self.k & m);
        self.q += self.sq1 + m;
    }
}

/// `(floor(n / d), n mod d)` for `d > 0`: one unsigned division.
///
pub use crate::geom::pixel_bounds;
use crate::geom::{floor_div_rem, is_top_left};

/// The three edges of a triangle walked row by row.
#[derive(Debug, Clone, Copy, Default)]
pub struct TriWalk {
    /// A lower bound, an upper bound, and the third edge (of any kind), so that only the
    /// third one's kind is looked at per row, as masks.
    e: [EdgeDda; 3],
    /// −1 when the third edge is a lower bound, else 0.
    lo_m: i64,
    /// `i64::MIN` unless the third edge is a lower bound.
    lo_fill: i64,
    /// −1 when the third edge is an upper bound, else 0.
    hi_m: i64,
    /// `i64::MAX` unless the third edge is an upper bound.
    hi_fill: i64,
    /// −1 when the third edge is horizontal (row in while its `q ≥ 0`), else 0.
    hz_m: i64,
    /// Current row.
    pub y: i64,
    /// Last row (inclusive).
    pub y_end: i64,
    x_lo: i64,
    x_hi: i64,
}

impl TriWalk {
    /// Starts at row `y` (inside the triangle's clipped row range `bounds`).
    #[inline(always)]
    pub fn start(v: &[(i64, i64); 3], bits: u32, bounds: (i64, i64, i64, i64), y: i64) -> TriWalk {
        // Edge i runs from v[i] to v[NEXT[i]]. The edges' dy sum to zero: either all three
        // are horizontal (zero area: their dx sum to zero too, so on no row do all three
        // tests pass), or there is a lower (dy < 0) and an upper (dy > 0) bound among them,
        // set up without looking at their kinds.
        const NEXT: [usize; 3] = [1, 2, 0];
        let (dy0, dy1) = (v[1].1 - v[0].1, v[2].1 - v[1].1);
        let e = if dy0 == 0 && dy1 == 0 {
            [
                EdgeDda::NONE,
                EdgeDda::new(v[1], v[2], bits, y),
                EdgeDda::new(v[2], v[0], bits, y),
            ]
        } else {
            let ia = (dy0 >= 0) as usize + ((dy0 >= 0) & (dy1 >= 0)) as usize;
            let ib = (dy0 <= 0) as usize + ((dy0 <= 0) & (dy1 <= 0)) as usize;
            let ic = 3 - ia - ib;
            [
                EdgeDda::lower(v[ia], v[NEXT[ia]], bits, y),
                EdgeDda::upper(v[ib], v[NEXT[ib]], bits, y),
                EdgeDda::new(v[ic], v[NEXT[ic]], bits, y),
            ]
        };
        // Masks of the third edge's kind: lo, lo fill, hi, hi fill, horizontal.
        const M: [[i64; 5]; 3] = [
            [-1, 0, 0, i64::MAX, 0],
            [0, i64::MIN, -1, 0, 0],
            [0, i64::MIN, 0, i64::MAX, -1],
        ];
        let m = M[e[2].kind as usize % 3];
        TriWalk {
            e,
            lo_m: m[0],
            lo_fill: m[1],
            hi_m: m[2],
            hi_fill: m[3],
            hz_m: m[4],
            y,
            y_end: bounds.3,
            x_lo: bounds.0,
            x_hi: bounds.1,
        }
    }

    /// The current row's covered pixels `lo..=hi` (empty when lo > hi).
    #[inline]
    pub fn span(&self) -> (i64, i64) {
        let c = self.e[2].q;
        let lo = self
            .x_lo
            .max(self.e[0].q)
            .max((c & self.lo_m) | self.lo_fill);
        let hi = self
            .x_hi
            .min(self.e[1].q)
            .min((c & self.hi_m) | self.hi_fill);
        // A horizontal third edge with c < 0 leaves the row out: lo = i64::MAX > hi.
        (lo.max(i64::MIN ^ ((c & self.hz_m) >> 63)), hi)
    }

    /// Advances to the next row.
    #[inline]
    pub fn next_row(&mut self) {
        self.y += 1;
        for e in &mut self.e {
            e.step();
        }
    }
}

/// Calls `row(y, lo, hi)` for every row of the triangle with covered pixels (inclusive hi);
/// the walker's algorithm on its own, for tests against the fill-rule definition.
pub fn walk_rows(
    v: &[(i64, i64); 3],
    bits: u32,
    w: u32,
    h: u32,
    mut row: impl FnMut(i64, i64, i64),
) {
    let b = pixel_bounds(v, bits, w, h);
    if b.0 > b.1 || b.2 > b.3 {
        return;
    }
    let mut t = TriWalk::start(v, bits, b, b.2);
    loop {
        let (lo, hi) = t.span();
        if lo <= hi {
            row(t.y, lo, hi);
        }
        if t.y == t.y_end {
            break;
        }
        t.next_row();
    }
}

/// A walk's attribute accumulators in one width: i64 where the triangle's proof holds (the
/// same bits as i128 at a fraction of the cost), else i128.
#[derive(Debug, Clone, Copy, Default)]
struct Accs<T> {
    /// Attribute accumulators at (xref, y): depth, then three colour or normal components
    /// (zero with zero gradients for a flat triangle, which has depth only).
    acc: [T; 4],
    /// Parent normal accumulators at (pxref, y).
    pacc: [T; 3],
    /// Per-row steps, widened once per item (a row adds them with no sign extension).
    gy: [T; 4],
}

/// An accumulator width.
trait Acc: Copy {
    /// The exact value (which fits, for i64, where the triangle's proof holds).
    fn of(v: i128) -> Self;
    /// `self + g·d`: wrapping in i64, exact where every value the walk reaches fits.
    fn mac(self, g: i64, d: i64) -> Self;
    /// `self + g`.
    fn add(self, g: Self) -> Self;
    /// The value, widened for the span token.
    fn wide(self) -> i128;
    /// The walk's accumulators of this width.
    fn pick<'a>(n: &'a mut Accs<i64>, w: &'a mut Accs<i128>) -> &'a mut Accs<Self>;
}

impl Acc for i64 {
    #[inline(always)]
    fn of(v: i128) -> i64 {
        v as i64
    }
    #[inline(always)]
    fn mac(self, g: i64, d: i64) -> i64 {
        self.wrapping_add(g.wrapping_mul(d))
    }
    #[inline(always)]
    fn add(self, g: i64) -> i64 {
        self.wrapping_add(g)
    }
    #[inline(always)]
    fn wide(self) -> i128 {
        self as i128
    }
    #[inline(always)]
    fn pick<'a>(n: &'a mut Accs<i64>, _: &'a mut Accs<i128>) -> &'a mut Accs<i64> {
        n
    }
}

impl Acc for i128 {
    #[inline(always)]
    fn of(v: i128) -> i128 {
        v
    }
    #[inline(always)]
    fn mac(self, g: i64, d: i64) -> i128 {
        self + g as i128 * d as i128
    }
    #[inline(always)]
    fn add(self, g: i128) -> i128 {
        self + g
    }
    #[inline(always)]
    fn wide(self) -> i128 {
        self
    }
    #[inline(always)]
    fn pick<'a>(_: &'a mut Accs<i64>, w: &'a mut Accs<i128>) -> &'a mut Accs<i128> {
        w
    }
}

impl<T: Acc> Accs<T> {
    /// Loads the item's first-row values and row steps.
    #[inline(always)]
    fn load(&mut self, acc: [i128; 4], gy: [i64; 4], has_p: bool) {
        self.load_as(acc.map(T::of), gy, has_p);
    }

    /// [`Accs::load`] with the first-row values already in this width.
    #[inline(always)]
    fn load_as(&mut self, acc: [T; 4], gy: [i64; 4], has_p: bool) {
        self.acc = acc;
        self.gy = gy.map(|g| T::of(g as i128));
        if has_p {
            self.pacc = [self.acc[1], self.acc[2], self.acc[3]];
        }
    }

    /// Moves the accumulators `d` pixels along the row (the parent's `pd`, when `has_p`), and
    /// returns the span token's start values.
    #[inline(always)]
    fn span(&mut self, gx: &[i64; 4], d: i64, pd: i64, has_p: bool) -> ([i128; 4], [i128; 3]) {
        for (a, &g) in self.acc.iter_mut().zip(gx) {
            *a = a.mac(g, d);
        }
        let start = self.acc.map(T::wide);
        if has_p {
            for i in 0..3 {
                self.pacc[i] = self.pacc[i].mac(gx[i + 1], pd);
            }
            (start, self.pacc.map(T::wide))
        } else {
            (start, [start[1], start[2], start[3]])
        }
    }

    /// Steps to the next row.
    #[inline(always)]
    fn next_row(&mut self, has_p: bool) {
        for i in 0..4 {
            self.acc[i] = self.acc[i].add(self.gy[i]);
        }
        if has_p {
            for i in 0..3 {
                self.pacc[i] = self.pacc[i].add(self.gy[i + 1]);
            }
        }
    }
}

/// The walk of the current item, kept in place between items (valid while
/// [`EdgeWalker::busy`]): a start overwrites every field a row reads.
#[derive(Debug, Clone, Copy, Default)]
struct Current {
    seq: u32,
    walk: TriWalk,
    /// The parent's edges on the same rows (z-recurrence spans of a sub-triangle), when
    /// `has_p`.
    pwalk: TriWalk,
    has_p: bool,
    /// The accumulators are `w` (the triangle's planes are not proven to fit an i64 over its
    /// box), else `n`.
    wide: bool,
    n: Accs<i64>,
    w: Accs<i128>,
    xref: i64,
    pxref: i64,
    gx: [i64; 4],
}

/// Edge-walker unit of one lane.
#[derive(Debug, Clone)]
pub struct EdgeWalker {
    /// An item is being walked (`cur` holds it).
    busy: bool,
    cur: Current,
    /// Clock index.
    pub clock: usize,
    /// Statistics index.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Output: spans to the z-recurrence sequencer.
    pub out: Pipe<SpanTok>,
    /// Items started.
    pub items: u64,
    /// Rows walked (including empty ones).
    pub rows: u64,
}

impl EdgeWalker {
    /// A walker using clock `clock`, statistics slot `stat`.
    pub fn new(clock: usize, stat: usize, lat: u32, ii: u32) -> EdgeWalker {
        EdgeWalker {
            busy: false,
            cur: Current::default(),
            clock,
            stat,
            st: 0,
            out: Pipe::new(Pipe::<SpanTok>::regs(lat, ii)),
            items: 0,
            rows: 0,
        }
    }

    /// True when it holds an item.
    pub fn active(&self) -> bool {
        self.busy
    }

    /// One cycle of the walker napping in `nap[LaneUnit::Walker]` (the nap rule of
    /// docs/device.md "Naps", applied with what only the walker knows): unless its nap holds,
    /// start an item from `input` or walk one row of the current one. True when it took an
    /// item (dispatch, which reads whether the FIFO is full, may send again). A tick that
    /// takes or issues ticks again next cycle (nothing upstream to wake),
    /// unless its row filled the output of a held item (then it naps at once, the next
    /// cycle's `out_full` state set ahead where no probe reads the states per cycle);
    /// a row pushed into an empty output brings the sequencer's nap (`LaneUnit::Seq`, which reads only
    /// its input's head) forward to the row's leaving cycle. A tick that does neither naps
    /// until its earliest timer (none: until a neighbour wakes it). `FF` is the loop's
    /// fast-forward: only then is a timer reported to the jump. `now` is the cycle.
    #[inline(always)]
    pub fn tick<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Fifo<WorkItem>,
        m: &Math,
        nap: &mut LaneNaps,
        now: u64,
    ) -> bool {
        debug_assert_eq!(now, cx.now);
        if now < nap[LaneUnit::Walker] {
            // Only a fast-forward jump reads the earliest wake-up.
            if M::FF {
                cx.wake(nap[LaneUnit::Walker]);
            }
            return false;
        }
        // Fast paths, the same outcomes as the full tick's: interval running, or no item.
        let clk = &mut clocks[self.clock];
        if !clk.free(now) {
            let w = clk.next_issue;
            let st = self.taken_state(clk, input);
            cx.put(&mut self.st, self.stat, st);
            nap[LaneUnit::Walker] = if M::OBS && cx.every { 0 } else { w };
            if M::FF {
                cx.wake(w);
            }
            return false;
        }
        if !self.busy {
            if input.is_empty() {
                cx.put(&mut self.st, self.stat, ST_IDLE);
                nap[LaneUnit::Walker] = if M::OBS && cx.every { 0 } else { u64::MAX };
                return false;
            }
        } else if self.out.is_full() {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            nap[LaneUnit::Walker] = if M::OBS && cx.every { 0 } else { u64::MAX };
            return false;
        }
        let took = !self.busy;
        self.tick_full::<M>(cx, clk, input, m, nap, now);
        took
    }

    /// The rest of [`EdgeWalker::tick`], which has checked that the clock is free and that
    /// there is work: an item held with room at the output, or one at the input; it takes or
    /// issues, so it ticks again next cycle. `clk` is the walker's clock (indexed once, by
    /// the caller).
    #[inline(never)]
    fn tick_full<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clk: &mut Clock,
        input: &mut Fifo<WorkItem>,
        m: &Math,
        nap: &mut LaneNaps,
        now: u64,
    ) {
        nap[LaneUnit::Walker] = 0;
        if !self.busy {
            self.start(cx, m, input.front());
            input.pop(now);
            self.items += 1;
            if self.out.is_full() {
                cx.put(&mut self.st, self.stat, ST_OUT_FULL);
                return;
            }
        }
        let ready = clk.issue(now, self.stat as u16);
        // `busy`, set without a test (half of the issues follow another state, in no
        // pattern a predictor could learn): closing the held state's run at `now` also when
        // it is `busy` already leaves every total as it was.
        let u = &mut cx.units[self.stat & (MAX_UNITS - 1)];
        u.acc[(u.state & 7) as usize] += now - u.since;
        u.since = now;
        u.state = ST_BUSY;
        self.st = ST_BUSY;
        // The handshake (`Ctx::handshake`) on the same record: the walker's slot is its own
        // and it takes or issues once per cycle.
        u.fire_at = now + 1;
        u.fires += 1;
        cx.moved = true;
        let was_empty = self.out.is_empty();
        self.emit_row::<M>(cx, ready);
        // A row that fills the output of a held item, with the walker's own interval over
        // next cycle: that cycle's tick would only find the output full (the sequencer,
        // ticking first, wakes it when it takes from the full pipe). Its state is set now,
        // from next cycle on (the same totals), and the walker naps at once; not under
        // probes, which read every cycle's state.
        if self.busy & self.out.is_full() & (clk.next_issue <= now + 1) & !(M::OBS && cx.probing) {
            let u = &mut cx.units[self.stat & (MAX_UNITS - 1)];
            u.acc[ST_BUSY as usize] += 1;
            u.since = now + 1;
            u.state = ST_OUT_FULL;
            self.st = ST_OUT_FULL;
            nap[LaneUnit::Walker] = if M::OBS && cx.every { 0 } else { u64::MAX };
        }
        // The sequencer reads only its input's head: a new head wakes it when it leaves.
        if was_empty && !self.out.is_empty() && ready < nap[LaneUnit::Seq] {
            nap[LaneUnit::Seq] = ready;
        }
    }

    /// The state while the unit's issue port is taken: `busy` in its own interval; with a
    /// shared unit taken by another lane, `idle` without work, else stalled on the full
    /// output or on the resource.
    #[inline]
    fn taken_state(&self, clk: &Clock, input: &Fifo<WorkItem>) -> u8 {
        if clk.owner == self.stat as u16 {
            ST_BUSY
        } else if !self.busy && input.is_empty() {
            ST_IDLE
        } else if self.out.is_full() {
            ST_OUT_FULL
        } else {
            ST_RESOURCE
        }
    }

    /// Loads `item` into `cur` in place: its first row's edges and accumulators, and the
    /// parent's edges on that row when the z-recurrence needs the parent's spans.
    fn start(&mut self, cx: &mut Ctx, m: &Math, item: &WorkItem) {
        let slot = cx.sb.slot(item.seq);
        let s = &slot.setup;
        let b = pixel_bounds(&item.v, item.bits, cx.width, cx.height);
        // The parent's clipped box, as dispatch computed it for the scoreboard: it holds
        // every item's box (a piece lies inside its parent).
        let pb = slot.bbox;
        // The interpolator's proof (memoised by sequence number, over the same box): every
        // plane value the walk reaches (at pixels of the box) has |v| < 2^62, so the i64
        // accumulators and their moves (differences of two of them) are exact.
        let narrow = m.tri_in_range(cx.memos, item.seq, s, pb);
        let c = &mut self.cur;
        self.busy = true;
        c.seq = item.seq;
        c.walk = TriWalk::start(&item.v, item.bits, b, b.2);
        let a = s.geom.anchor;
        let depth = &s.depth;
        let mut gy = [depth.gy, 0, 0, 0];
        c.gx = [depth.gx, 0, 0, 0];
        let attrs = match s.class {
            Class::Flat => None,
            Class::Gouraud => Some(&s.color),
            Class::Phong => Some(&s.normal),
        };
        if let Some(pl) = attrs {
            for (i, p) in pl.iter().enumerate() {
                c.gx[i + 1] = p.gx;
                gy[i + 1] = p.gy;
            }
        }
        c.xref = b.0;
        let sub = item.bits != s.geom.sub_bits;
        c.has_p = s.class == Class::Phong && cx.cfg.normalize == Normalize::Znorm && sub;
        c.wide = !narrow;
        // The first row's values at (b.0, b.2).
        if c.wide {
            let mut acc = [depth.eval(a, b.0, b.2), 0, 0, 0];
            if let Some(pl) = attrs {
                for (i, p) in pl.iter().enumerate() {
                    acc[i + 1] = p.eval(a, b.0, b.2);
                }
            }
            c.w.load(acc, gy, c.has_p);
        } else {
            // The direct form modulo 2^64: the same bits as the i128 value cast to i64, and
            // exact where the proof holds (no i128 products).
            let ev = |p: &Plane| {
                p.a0.wrapping_add(p.gx.wrapping_mul(b.0 - a.0))
                    .wrapping_add(p.gy.wrapping_mul(b.2 - a.1))
            };
            let mut acc = [ev(depth), 0, 0, 0];
            if let Some(pl) = attrs {
                for (i, p) in pl.iter().enumerate() {
                    acc[i + 1] = ev(p);
                }
            }
            c.n.load_as(acc, gy, c.has_p);
        }
        if c.has_p {
            c.pwalk = TriWalk::start(&s.geom.v, s.geom.sub_bits, pb, b.2);
            c.pxref = b.0;
        }
    }

    /// Walks one row of the current item, its two per-item flags tested once.
    fn emit_row<M: LoopMode>(&mut self, cx: &mut Ctx, ready: u64) {
        // The flags vary from item to item (and from lane to lane in the shared code): one
        // test per row, not one per use.
        match (self.cur.wide, self.cur.has_p) {
            (false, false) => self.emit_row_as::<M, i64, false>(cx, ready),
            (false, true) => self.emit_row_as::<M, i64, true>(cx, ready),
            (true, false) => self.emit_row_as::<M, i128, false>(cx, ready),
            (true, true) => self.emit_row_as::<M, i128, true>(cx, ready),
        }
    }

    /// [`EdgeWalker::emit_row`] for accumulators of width `T` and `P` = `has_p`.
    #[inline(always)]
    fn emit_row_as<M: LoopMode, T: Acc, const P: bool>(&mut self, cx: &mut Ctx, ready: u64) {
        self.rows += 1;
        let c = &mut self.cur;
        let (mut lo, hi) = c.walk.span();
        if M::OBS && cx.fault == Some(Fault::EdgeWalkerOffByOne) && lo < hi {
            lo += 1;
        }
        let y = c.walk.y;
        let last = y >= c.walk.y_end;
        if lo <= hi {
            cx.prefetch_pixel(lo, y);
            let d = lo - c.xref;
            c.xref = lo;
            let (pxl, pxr, pd) = if P {
                let (plo, phi) = c.pwalk.span();
                let pd = plo - c.pxref;
                c.pxref = plo;
                (plo, phi, pd)
            } else {
                (lo, hi, 0)
            };
            let (start, pstart) = T::pick(&mut c.n, &mut c.w).span(&c.gx, d, pd, P);
            self.out.push(
                ready,
                SpanTok {
                    seq: c.seq,
                    y: y as u32,
                    xl: lo as i32,
                    xr: hi as i32,
                    last,
                    start,
                    pxl: pxl as i32,
                    pxr: pxr as i32,
                    pstart,
                    slot: 0,
                },
            );
        } else if last {
            // The item's end marker: no pixels.
            self.out.push(
                ready,
                SpanTok {
                    seq: c.seq,
                    y: y as u32,
                    xl: 1,
                    xr: 0,
                    last,
                    start: [0; 4],
                    pxl: 0,
                    pxr: 0,
                    pstart: [0; 3],
                    slot: 0,
                },
            );
        }
        if last {
            self.busy = false;
            return;
        }
        c.walk.next_row();
        if P {
            c.pwalk.next_row();
        }
        T::pick(&mut c.n, &mut c.w).next_row(P);
    }
}
