//! The pipelines of a lane's per-pixel stages as one ring of pixels.
//!
//! A lane's pixels pass in order through four pipelines: the interpolator's (0), then the
//! normaliser stage's (1), the lighting stage's (2) and the pow stage's (3), read by the
//! pixel-FIFO writer. Every pixel passes through every one of them (a stage that does not
//! need its unit still holds the pixel a cycle), so at any time pipeline `j` holds a run of
//! consecutive pixels, older than pipeline `j − 1`'s. The chain numbers the pixels as the
//! interpolator emits them and keeps the four runs' bounds: a pixel stays in its slot of the
//! ring from the interpolator to the writer, and a stage's take moves only a bound and the
//! pixel's leaving cycle, not the pixel.
//!
//! Each pipeline keeps its own capacity (its registers, `Pipe::regs` of its unit's timing),
//! so the model is the four pipelines'; the ring holds all of them at once.

use super::Pix;

/// Pipelines in a chain: the interpolator's and the three stages'.
pub const PIPES: usize = 4;

/// The four pipelines of a lane's pixel stages over one ring of pixels.
#[derive(Debug, Clone)]
pub struct PixChain {
    /// Bounds: pipeline `j` holds the pixels numbered `b[j + 1]..b[j]` (oldest first), so
    /// `b[j]` is both pipeline `j`'s tail and pipeline `j − 1`'s head; `b[0]` numbers the next
    /// pixel the interpolator emits.
    b: [usize; PIPES + 1],
    /// Each pipeline's capacity.
    cap: [usize; PIPES],
    /// Pixels by number (modulo the ring's power-of-two length).
    pix: Box<[Pix]>,
    /// Each pixel's leaving cycle from the pipeline that holds it.
    ready: Box<[u64]>,
    mask: usize,
}

impl PixChain {
    /// Four empty pipelines of capacities `cap` (each at least 1).
    pub fn new(cap: [usize; PIPES]) -> PixChain {
        let cap = cap.map(|c| c.max(1));
        let size = cap.iter().sum::<usize>().next_power_of_two();
        PixChain {
            b: [0; PIPES + 1],
            cap,
            pix: vec![Pix::default(); size].into_boxed_slice(),
            ready: vec![0; size].into_boxed_slice(),
            mask: size - 1,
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

    /// True when no pipeline holds a pixel.
    #[inline(always)]
    pub fn all_empty(&self) -> bool {
        self.b[0] == self.b[PIPES]
    }

    /// Pipeline `j`'s capacity.
    pub fn cap(&self, j: usize) -> usize {
        self.cap[j]
    }

    #[inline(always)]
    fn slot(&self, id: usize) -> usize {
        id & self.mask
    }

    /// Pipeline `j`'s oldest pixel with its leaving cycle.
    #[inline(always)]
    pub fn head(&self, j: usize) -> Option<(u64, &Pix)> {
        if self.is_empty(j) {
            None
        } else {
            let s = self.slot(self.b[j + 1]);
            // SAFETY: `slot` masks by the rings' common power-of-two length.
            unsafe { Some((*self.ready.get_unchecked(s), self.pix.get_unchecked(s))) }
        }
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
        let s = self.slot(self.b[j].wrapping_sub(1));
        // SAFETY: as in `head`.
        unsafe { self.pix.get_unchecked_mut(s) }
    }

    /// Emits pixel `p` into the interpolator's pipeline (which has room), leaving at `ready`.
    /// (Numbering on from the last pixel: starting again at 0 whenever the chain empties,
    /// which keeps a lane to the ring's first slots, measured no faster: A/B 0.998.)
    #[inline(always)]
    pub fn push(&mut self, ready: u64, p: Pix) {
        debug_assert!(!self.is_full(0));
        let s = self.slot(self.b[0]);
        // SAFETY: as in `head`.
        unsafe {
            *self.pix.get_unchecked_mut(s) = p;
            *self.ready.get_unchecked_mut(s) = ready;
        }
        self.b[0] += 1;
    }

    /// Moves pipeline `j − 1`'s oldest pixel (there is one, and pipeline `j` has room) into
    /// pipeline `j`, leaving at `ready`.
    #[inline(always)]
    pub fn take(&mut self, j: usize, ready: u64) {
        debug_assert!(j >= 1 && !self.is_empty(j - 1) && !self.is_full(j));
        let s = self.slot(self.b[j]);
        // SAFETY: as in `head`.
        unsafe { *self.ready.get_unchecked_mut(s) = ready };
        self.b[j] += 1;
    }

    /// Removes the last pipeline's oldest pixel (there is one) and returns it.
    #[inline(always)]
    pub fn pop_last(&mut self) -> Pix {
        debug_assert!(!self.is_empty(PIPES - 1));
        let s = self.slot(self.b[PIPES]);
        self.b[PIPES] += 1;
        // SAFETY: as in `head`.
        unsafe { *self.pix.get_unchecked(s) }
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
        let mut c = PixChain::new([2, 1, 3, 1]);
        assert!(c.all_empty() && c.head(0).is_none() && c.head_at(3) == u64::MAX);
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
            assert_eq!(
                c.head(2).map(|(r, p)| (r, p.x, p.y)),
                Some((31, round * 10 + 1, 7))
            );
            assert_eq!(c.pop_last().x, round * 10);
            c.take(3, 41);
            assert_eq!(c.head_at(3), 41);
            assert_eq!(c.pop_last().x, round * 10 + 1);
            assert!(c.all_empty());
        }
    }

    #[test]
    fn numbering_wraps_around_the_ring_while_the_chain_is_never_empty() {
        let mut c = PixChain::new([1, 1, 1, 1]);
        c.push(0, pix(0));
        for x in 1..40u32 {
            c.take(1, 0);
            c.take(2, 0);
            c.take(3, 0);
            c.push(0, pix(x));
            assert_eq!(c.pop_last().x, x - 1);
        }
    }
}
