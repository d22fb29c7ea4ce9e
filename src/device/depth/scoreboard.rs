//! The per-pixel triangle-order scoreboard (SPEC §5): one entry per dispatched triangle,
//! and the order test a fragment passes before it may enter a write port.

use super::*;

/// Scoreboard entries at most (its masks are u64).
pub(super) const SB_MAX: usize = 64;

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
    pub(super) slots: [SbSlot; SB_MAX],
    /// Each entry's pixel box again, packed (`x_lo, x_hi, y_lo, y_hi`; clipped to the
    /// viewport, so i32): the order search scans these and touches an entry only on a hit.
    pub(super) boxes: [[i32; 4]; SB_MAX],
    /// Each entry's three edge functions at pixel centres, `a·px + b·py + c ≥ 0` inside (the
    /// top-left rule folded into `c`), so the order search's coverage test is three dot
    /// products.
    pub(super) edges: [[[i64; 3]; 3]; SB_MAX],
    /// Per entry: the entries (bit = ring index) that were in use when it was allocated (all
    /// older) whose boxes intersect its box and whose triangles no edge of either separates
    /// (a mesh's neighbours share an edge: their boxes meet, their pixels do not; dropping them
    /// cut the order searches of the default scene from 34 K to 0.8 K). Only these can ever
    /// block its fragments, so the order search visits them alone (set once per triangle at
    /// `alloc`). A retiring
    /// entry leaves every mask, and the search drops the candidates it finds finished, so a
    /// triangle whose older neighbours are all done has an empty mask.
    pub(super) overlap: [u64; SB_MAX],
    /// Each entry's three edges in sub-pixel units, `[a, b, c]` with `a·vx + b·vy + c < 0`
    /// exactly where a point lies outside the edge's closed half-plane as its top-left rule
    /// counts it (made once at `alloc`, so a candidate pair's separation test evaluates only).
    pub(super) sep: [[[i64; 3]; 3]; SB_MAX],
    /// The capacity less one (a power of two, so an index is a mask; below `SB_MAX`).
    pub(super) mask: usize,
    /// Oldest unretired sequence number.
    pub head: u32,
    /// Next sequence number.
    pub tail: u32,
    /// Sum over cycles of entries in use (occupancy).
    pub max_used: u32,
    /// Some entry may have finished since the last [`Scoreboard::retire`] (set by every
    /// change that can finish one: a write retired, an item done, the last item sent), so a
    /// cycle without one skips the head's test.
    pub(super) check: bool,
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
pub(super) fn edge_functions(v: &[(i64, i64); 3], bits: u32) -> [[i64; 3]; 3] {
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
pub(super) fn sep_edges(v: &[(i64, i64); 3]) -> [[i64; 3]; 3] {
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
pub(super) fn outside(e: &[[i64; 3]; 3], b: &[(i64, i64); 3]) -> bool {
    let mut sep = false;
    for f in e {
        let ev = |v: (i64, i64)| f[0] * v.0 + f[1] * v.1 + f[2];
        sep |= ev(b[0]).max(ev(b[1])).max(ev(b[2])) < 0;
    }
    sep
}

/// True when pixel (px, py)'s centre lies inside the triangle of edge functions `e`.
#[inline]
pub(super) fn covers(e: &[[i64; 3]; 3], px: i64, py: i64) -> bool {
    e.iter().all(|f| f[0] * px + f[1] * py + f[2] >= 0)
}

/// True while an older unfinished triangle covers the pixel of head fragment `f` (the
/// lane's memo remembers the last blocker, so a waiting fragment re-checks only that one).
#[inline]
pub(super) fn order_blocked(
    sb: &mut Scoreboard,
    memo: &mut ((u32, u32, u32), u32),
    f: &Pix,
) -> bool {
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
