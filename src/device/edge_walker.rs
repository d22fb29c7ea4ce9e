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
use super::{Clock, Ctx, Fault, SpanTok, WorkItem, ST_BUSY, ST_IDLE, ST_OUT_FULL, ST_RESOURCE};
use crate::shade::plane::Plane;
use crate::shade::{Class, Normalize};

/// One edge's exact per-row bound.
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
    /// Per-row step of `q`.
    sq: i64,
    /// Per-row step of `r`.
    sr: i64,
}

impl EdgeDda {
    /// The edge a→b at pixel row `py`, grid of `bits` fraction bits.
    fn new(a: (i64, i64), b: (i64, i64), bits: u32, py: i64) -> EdgeDda {
        let one = 1i64 << bits;
        let half = one >> 1;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let bias = if dy < 0 || (dy == 0 && dx > 0) { 0 } else { -1 };
        let cy = py * one + half;
        let k = -dy * one;
        let c = dx * (cy - a.1) - dy * (half - a.0) + bias;
        if k == 0 {
            EdgeDda {
                kind: 2,
                q: c,
                r: 0,
                k: 1,
                sq: dx * one,
                sr: 0,
            }
        } else if k > 0 {
            let n = -c + k - 1;
            let s = -dx * one;
            EdgeDda {
                kind: 0,
                q: n.div_euclid(k),
                r: n.rem_euclid(k),
                k,
                sq: s.div_euclid(k),
                sr: s.rem_euclid(k),
            }
        } else {
            let kk = -k;
            let s = dx * one;
            EdgeDda {
                kind: 1,
                q: c.div_euclid(kk),
                r: c.rem_euclid(kk),
                k: kk,
                sq: s.div_euclid(kk),
                sr: s.rem_euclid(kk),
            }
        }
    }

    /// Advances one row.
    #[inline]
    fn step(&mut self) {
        self.q += self.sq;
        self.r += self.sr;
        if self.r >= self.k {
            self.r -= self.k;
            self.q += 1;
        }
    }
}

/// Pixel bounding box of a triangle clipped to the viewport: (x_lo, x_hi, y_lo, y_hi),
/// inclusive; empty when lo > hi.
pub fn pixel_bounds(v: &[(i64, i64); 3], bits: u32, w: u32, h: u32) -> (i64, i64, i64, i64) {
    let one = 1i64 << bits;
    let half = one >> 1;
    let (min_y, max_y) = (
        v[0].1.min(v[1].1).min(v[2].1),
        v[0].1.max(v[1].1).max(v[2].1),
    );
    let (min_x, max_x) = (
        v[0].0.min(v[1].0).min(v[2].0),
        v[0].0.max(v[1].0).max(v[2].0),
    );
    let y0 = (min_y - half + one - 1).div_euclid(one).max(0);
    let y1 = (max_y - half).div_euclid(one).min(h as i64 - 1);
    let x0 = (min_x - half + one - 1).div_euclid(one).max(0);
    let x1 = (max_x - half).div_euclid(one).min(w as i64 - 1);
    (x0, x1, y0, y1)
}

/// The three edges of a triangle walked row by row.
#[derive(Debug, Clone, Copy, Default)]
pub struct TriWalk {
    e: [EdgeDda; 3],
    /// Current row.
    pub y: i64,
    /// Last row (inclusive).
    pub y_end: i64,
    x_lo: i64,
    x_hi: i64,
}

impl TriWalk {
    /// Starts at row `y` (inside the triangle's clipped row range `bounds`).
    pub fn start(v: &[(i64, i64); 3], bits: u32, bounds: (i64, i64, i64, i64), y: i64) -> TriWalk {
        let e = [
            EdgeDda::new(v[0], v[1], bits, y),
            EdgeDda::new(v[1], v[2], bits, y),
            EdgeDda::new(v[2], v[0], bits, y),
        ];
        TriWalk {
            e,
            y,
            y_end: bounds.3,
            x_lo: bounds.0,
            x_hi: bounds.1,
        }
    }

    /// The current row's covered pixels `lo..=hi` (empty when lo > hi).
    #[inline]
    pub fn span(&self) -> (i64, i64) {
        let (mut lo, mut hi) = (self.x_lo, self.x_hi);
        for e in &self.e {
            match e.kind {
                0 => lo = lo.max(e.q),
                1 => hi = hi.min(e.q),
                _ => {
                    if e.q < 0 {
                        return (1, 0);
                    }
                }
            }
        }
        (lo, hi)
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

/// The walk of the current item.
#[derive(Debug, Clone, Copy, Default)]
struct Current {
    item: WorkItem,
    walk: TriWalk,
    /// The parent's edges on the same rows (z-recurrence spans of a sub-triangle).
    pwalk: Option<TriWalk>,
    /// Attribute accumulators at (xref, y): depth, then three colour or normal components.
    acc: [i128; 4],
    xref: i64,
    /// Parent normal accumulators at (pxref, y).
    pacc: [i128; 3],
    pxref: i64,
    gx: [i64; 4],
    gy: [i64; 4],
    nattr: usize,
    /// Last non-empty span emitted on a row before the final one.
    any: bool,
}

/// Edge-walker unit of one lane.
#[derive(Debug, Clone)]
pub struct EdgeWalker {
    cur: Option<Current>,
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
            cur: None,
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
        self.cur.is_some()
    }

    /// One cycle: start an item from `input` or walk one row of the current one.
    #[inline]
    pub fn tick(&mut self, cx: &mut Ctx, clocks: &mut [Clock], input: &mut Fifo<WorkItem>) {
        // Fast paths, the same outcomes as the full tick's: interval running, or no item.
        let clk = &clocks[self.clock];
        if !clk.free(cx.now) {
            cx.wake(clk.next_issue);
            let st = self.taken_state(clk, input);
            cx.put(&mut self.st, self.stat, st);
            return;
        }
        match self.cur {
            None if input.is_empty() => {
                cx.put(&mut self.st, self.stat, ST_IDLE);
                return;
            }
            Some(_) if self.out.is_full() => {
                cx.put(&mut self.st, self.stat, ST_OUT_FULL);
                return;
            }
            _ => {}
        }
        self.tick_full(cx, clocks, input)
    }

    #[inline(never)]
    fn tick_full(&mut self, cx: &mut Ctx, clocks: &mut [Clock], input: &mut Fifo<WorkItem>) {
        let now = cx.now;
        let clk = &mut clocks[self.clock];
        if !clk.free(now) {
            cx.wake(clk.next_issue);
            let st = self.taken_state(clk, input);
            cx.put(&mut self.st, self.stat, st);
            return;
        }
        if self.cur.is_none() {
            if input.is_empty() {
                cx.put(&mut self.st, self.stat, ST_IDLE);
                return;
            }
            let item = input.pop();
            self.start(cx, item);
            self.items += 1;
        }
        if self.out.is_full() {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            return;
        }
        let ready = clk.issue(now, self.stat as u16);
        cx.put(&mut self.st, self.stat, ST_BUSY);
        cx.fire(self.stat);
        self.emit_row(cx, ready);
    }

    /// The state while the unit's issue port is taken: `busy` in its own interval; with a
    /// shared unit taken by another lane, `idle` without work, else stalled on the full
    /// output or on the resource.
    #[inline]
    fn taken_state(&self, clk: &Clock, input: &Fifo<WorkItem>) -> u8 {
        if clk.owner == self.stat as u16 {
            ST_BUSY
        } else if self.cur.is_none() && input.is_empty() {
            ST_IDLE
        } else if self.out.is_full() {
            ST_OUT_FULL
        } else {
            ST_RESOURCE
        }
    }

    fn start(&mut self, cx: &mut Ctx, item: WorkItem) {
        let s = &cx.sb.slot(item.seq).setup;
        let b = pixel_bounds(&item.v, item.bits, cx.width, cx.height);
        let walk = TriWalk::start(&item.v, item.bits, b, b.2);
        let (planes, nattr): ([Plane; 4], usize) = match s.class {
            Class::Flat => (
                [
                    s.depth,
                    Plane::default(),
                    Plane::default(),
                    Plane::default(),
                ],
                1,
            ),
            Class::Gouraud => ([s.depth, s.color[0], s.color[1], s.color[2]], 4),
            Class::Phong => ([s.depth, s.normal[0], s.normal[1], s.normal[2]], 4),
        };
        let a = s.geom.anchor;
        let mut acc = [0i128; 4];
        for i in 0..nattr {
            acc[i] = planes[i].eval(a, b.0, b.2);
        }
        let sub = item.bits != s.geom.sub_bits;
        let pwalk = if s.class == Class::Phong && cx.cfg.normalize == Normalize::Znorm && sub {
            let pb = pixel_bounds(&s.geom.v, s.geom.sub_bits, cx.width, cx.height);
            Some(TriWalk::start(&s.geom.v, s.geom.sub_bits, pb, b.2))
        } else {
            None
        };
        let pacc = [acc[1], acc[2], acc[3]];
        self.cur = Some(Current {
            item,
            walk,
            pwalk,
            acc,
            xref: b.0,
            pacc,
            pxref: b.0,
            gx: planes.map(|p| p.gx),
            gy: planes.map(|p| p.gy),
            nattr,
            any: false,
        });
    }

    fn emit_row(&mut self, cx: &mut Ctx, ready: u64) {
        let Some(c) = self.cur.as_mut() else { return };
        self.rows += 1;
        let (mut lo, hi) = c.walk.span();
        if cx.fault == Some(Fault::EdgeWalkerOffByOne) && lo < hi {
            lo += 1;
        }
        let last = c.walk.y >= c.walk.y_end;
        let y = c.walk.y;
        if lo <= hi || (last) {
            let mut t = SpanTok {
                seq: c.item.seq,
                y: y as u32,
                last,
                ..Default::default()
            };
            if lo <= hi {
                for i in 0..c.nattr {
                    c.acc[i] += c.gx[i] as i128 * (lo - c.xref) as i128;
                }
                c.xref = lo;
                t.xl = lo as i32;
                t.xr = hi as i32;
                t.start = c.acc;
                match c.pwalk.as_ref() {
                    Some(pw) => {
                        let (plo, phi) = pw.span();
                        for i in 0..3 {
                            c.pacc[i] += c.gx[i + 1] as i128 * (plo - c.pxref) as i128;
                        }
                        c.pxref = plo;
                        t.pxl = plo as i32;
                        t.pxr = phi as i32;
                        t.pstart = c.pacc;
                    }
                    None => {
                        t.pxl = t.xl;
                        t.pxr = t.xr;
                        t.pstart = [c.acc[1], c.acc[2], c.acc[3]];
                    }
                }
                c.any = true;
            } else {
                t.xl = 1;
                t.xr = 0;
            }
            self.out.push(ready, t);
        }
        if last {
            self.cur = None;
            return;
        }
        c.walk.next_row();
        for i in 0..c.nattr {
            c.acc[i] += c.gy[i] as i128;
        }
        if let Some(pw) = c.pwalk.as_mut() {
            pw.next_row();
            for i in 0..3 {
                c.pacc[i] += c.gy[i + 1] as i128;
            }
        }
    }
}
