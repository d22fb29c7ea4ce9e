//! The pipelines of a lane's per-pixel stages and its pixel FIFO as one ring of pixels.
//!
//! A lane's pixels pass in order through four pipelines, the interpolator's (0), the
//! normaliser stage's (1), the lighting stage's (2) and the pow stage's (3), and then the
//! lane's pixel FIFO (4), which the pixel-FIFO writer fills from the pow stage and the depth
//! unit empties. Every pixel passes through every one of them (a stage that does not need its
//! unit still holds the pixel a cycle), so at any time each holds a run of consecutive pixels,
//! older than the one before's. The chain numbers the pixels as the interpolator emits them
//! and keeps the five runs' bounds: a pixel stays in its slot of the ring from the
//! interpolator to the depth test, and a take moves only a bound and the pixel's leaving
//! cycle, not the pixel.
//!
//! Each keeps its own capacity (a pipeline's registers, `Pipe::regs` of its unit's timing; the
//! FIFO's depth), so the model is theirs; the ring holds all of them at once. The FIFO counts
//! its occupancy as `Fifo` does.

use super::ring::Ring;
use super::Pix;

/// Runs in a chain: the interpolator's and the three stages' pipelines, and the pixel FIFO.
pub const PIPES: usize = 5;

/// The pixel FIFO's run in a chain.
pub const FIFO: usize = PIPES - 1;

/// A lane's four pixel pipelines and its pixel FIFO over one ring of pixels.
#[derive(Debug, Clone)]
pub struct PixChain {
    /// Bounds: pipeline `j` holds the pixels numbered `b[j + 1]..b[j]` (oldest first), so
    /// `b[j]` is both pipeline `j`'s tail and pipeline `j − 1`'s head; `b[0]` numbers the next
    /// pixel the interpolator emits.
    b: [usize; PIPES + 1],
    /// Each pipeline's capacity.
    cap: [usize; PIPES],
    /// Pixels by number (modulo the ring's power-of-two length).
    pix: Ring<Pix>,
    /// Each pixel's leaving cycle from the pipeline that holds it (as long a ring as `pix`).
    ready: Ring<u64>,
    /// The FIFO's occupancy: the sum of its level over the cycles before `since`, and its
    /// largest level.
    occ: u64,
    since: u64,
    max: u32,
}

impl PixChain {
    /// Four empty pipelines and an empty FIFO of capacities `cap` (each at least 1).
    pub fn new(cap: [usize; PIPES]) -> PixChain {
        let cap = cap.map(|c| c.max(1));
        let size = cap.iter().sum::<usize>();
        PixChain {
            b: [0; PIPES + 1],
            cap,
            pix: Ring::new(size, Pix::default()),
            ready: Ring::new(size, 0),
            occ: 0,
            since: 0,
            max: 0,
        }
    }

    /// Pixels in pipeline `j`.
    #[inline(always)]
    pub fn len(&self, j: usize) -> usize {
        self.b[j] - self.b[j + 1]
    }

    /// True when pipeline `j` holds no pixel.
    #[inline(always)]
    pub fn is_empty(&self, j: usize) -> bool {
        self.b[j] == self.b[j + 1]
    }

    /// True when pipeline `j` holds its capacity.
    #[inline(always)]
    pub fn is_full(&self, j: usize) -> bool {
        self.len(j) == self.cap[j]
    }

    /// True when no pipeline holds a pixel (the FIFO may).
    #[inline(always)]
    pub fn pipes_empty(&self) -> bool {
        self.b[0] == self.b[FIFO]
    }

    /// Pipeline `j`'s capacity.
    pub fn cap(&self, j: usize) -> usize {
        self.cap[j]
    }

    /// Pipeline `j`'s oldest pixel with its leaving cycle.
    #[inline(always)]
    pub fn head(&self, j: usize) -> Option<(u64, &Pix)> {
        if self.is_empty(j) {
            None
        } else {
            let s = self.b[j + 1];
            Some((*self.ready.at(s), self.pix.at(s)))
        }
    }

    /// Pipeline `j`'s oldest pixel (it holds one).
    #[inline(always)]
    pub fn front(&self, j: usize) -> &Pix {
        debug_assert!(!self.is_empty(j));
        self.pix.at(self.b[j + 1])
    }

    /// The leaving cycle of pipeline `j`'s oldest pixel (`u64::MAX` when empty: never
    /// ready).
    #[inline(always)]
    pub fn head_at(&self, j: usize) -> u64 {
        self.head(j).map_or(u64::MAX, |h| h.0)
    }

    /// Pipeline `j`'s newest pixel (it holds one).
    #[inline(always)]
    pub fn back_mut(&mut self, j: usize) -> &mut Pix {
        debug_assert!(!self.is_empty(j));
        self.pix.at_mut(self.b[j].wrapping_sub(1))
    }

    /// Emits pixel `p` into the interpolator's pipeline (which has room), leaving at `ready`.
    /// (Numbering on from the last pixel: starting again at 0 whenever the chain empties,
    /// which keeps a lane to the ring's first slots, measured no faster: A/B 0.998.)
    #[inline(always)]
    pub fn push(&mut self, ready: u64, p: Pix) {
        debug_assert!(!self.is_full(0));
        let s = self.b[0];
        *self.pix.at_mut(s) = p;
        *self.ready.at_mut(s) = ready;
        self.b[0] += 1;
    }

    /// Moves pipeline `j − 1`'s oldest pixel (there is one, and pipeline `j` has room) into
    /// pipeline `j`, leaving at `ready`.
    #[inline(always)]
    pub fn take(&mut self, j: usize, ready: u64) {
        debug_assert!(j >= 1 && !self.is_empty(j - 1) && !self.is_full(j));
        *self.ready.at_mut(self.b[j]) = ready;
        self.b[j] += 1;
    }

    /// Adds the FIFO's level since its last change to its occupancy, as of cycle `now`.
    #[inline(always)]
    fn account(&mut self, now: u64) {
        self.occ += self.len(FIFO) as u64 * (now - self.since);
        self.since = now;
    }

    /// Moves the pow stage's oldest pixel (there is one, and the FIFO has room) into the
    /// FIFO at cycle `now`.
    #[inline(always)]
    pub fn enter_fifo(&mut self, now: u64) {
        self.account(now);
        self.take(FIFO, now);
        self.max = self.max.max(self.len(FIFO) as u32);
    }

    /// Removes the FIFO's oldest pixel (there is one) at cycle `now`.
    #[inline(always)]
    pub fn pop_fifo(&mut self, now: u64) {
        debug_assert!(!self.is_empty(FIFO));
        self.account(now);
        self.b[PIPES] += 1;
    }

    /// The FIFO's occupancy up to cycle `end`: the sum of its level over the cycles, and its
    /// largest level.
    pub fn fifo_occupancy(&self, end: u64) -> (u64, u32) {
        (
            self.occ + self.len(FIFO) as u64 * (end - self.since),
            self.max,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pix(x: u32) -> Pix {
        Pix {
            x,
            ..Pix::default()
        }
    }

    #[test]
    fn pixels_move_through_the_pipelines_in_order_within_their_capacities() {
        let mut c = PixChain::new([2, 1, 3, 1, 2]);
        assert!(c.pipes_empty() && c.head(0).is_none() && c.head_at(3) == u64::MAX);
        for round in 0..5u32 {
            c.push(10, pix(round * 10));
            c.push(11, pix(round * 10 + 1));
            assert!(c.is_full(0) && c.len(0) == 2);
            assert_eq!(c.head(0).map(|(r, p)| (r, p.x)), Some((10, round * 10)));
            c.take(1, 20);
            assert!(c.is_full(1) && c.len(0) == 1);
            c.take(2, 30);
            c.take(1, 21);
            c.back_mut(1).y = 7;
            c.take(2, 31);
            c.take(3, 40);
            assert!(c.is_full(3) && c.len(2) == 1);
            let head = c.head(2).map(|(r, p)| (r, p.x, p.y));
            assert_eq!(head, Some((31, round * 10 + 1, 7)));
            let t = 100 * round as u64;
            c.enter_fifo(t + 50);
            assert_eq!(c.head(FIFO).map(|(_, p)| p.x), Some(round * 10));
            c.take(3, 41);
            assert_eq!(c.head_at(3), 41);
            c.enter_fifo(t + 51);
            assert!(c.pipes_empty() && c.is_full(FIFO));
            c.pop_fifo(t + 52);
            let head = c.head(FIFO).map(|(_, p)| (p.x, p.y));
            assert_eq!(head, Some((round * 10 + 1, 7)));
            c.pop_fifo(t + 54);
            assert!(c.is_empty(FIFO));
        }
        // Each round: one pixel over 50..51, two over 51..52, one over 52..54.
        assert_eq!(c.fifo_occupancy(600), (5 * (1 + 2 + 2), 2));
    }

    #[test]
    fn fifo_occupancy_counts_end_of_cycle_levels() {
        let mut c = PixChain::new([4, 4, 4, 4, 4]);
        for _ in 0..3 {
            c.push(0, pix(0));
            c.take(1, 0);
            c.take(2, 0);
            c.take(3, 0);
        }
        // The sequence of `fifo::tests::fifo_occupancy_counts_end_of_cycle_levels`.
        c.enter_fifo(2);
        c.enter_fifo(5);
        c.pop_fifo(6);
        c.pop_fifo(6);
        c.enter_fifo(6);
        c.pop_fifo(8);
        assert_eq!(c.fifo_occupancy(10), (1 + 1 + 1 + 2 + 1 + 1, 2));
    }

    #[test]
    fn numbering_wraps_around_the_ring() {
        let mut c = PixChain::new([1, 1, 1, 1, 1]);
        c.push(0, pix(0));
        for x in 1..40u32 {
            c.take(1, 0);
            c.take(2, 0);
            c.take(3, 0);
            c.enter_fifo(x as u64);
            c.push(0, pix(x));
            assert_eq!(c.head(FIFO).map(|(_, p)| p.x), Some(x - 1));
            c.pop_fifo(x as u64);
        }
    }
}
