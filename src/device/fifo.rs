//! Bounded FIFOs and in-order pipelines, preallocated so that a cycle step never allocates.

use super::ring::Ring;

/// A bounded first-in first-out queue of `Copy` tokens (a hardware FIFO of `cap` entries).
///
/// It keeps its own occupancy statistics, on change only: a push or pop at cycle `now` first
/// adds the level held since the last change for each cycle in between. The level so counted
/// is the one at the end of each cycle, which holds because every FIFO's reader ticks before
/// its writer within a cycle (downstream first): a push is a cycle's last change, so the
/// level after a push is that cycle's final level and the maximum is taken there.
#[derive(Debug, Clone)]
pub struct Fifo<T: Copy + Default> {
    /// At least `cap` slots.
    buf: Ring<T>,
    cap: usize,
    /// The oldest entry's position; 0 again whenever the FIFO empties, so that a FIFO that
    /// rarely holds more than a few entries keeps reusing the same cache lines instead of
    /// walking its whole ring (the pixel path's rings missed the L1 on a quarter of their
    /// writes before).
    head: usize,
    len: usize,
    /// Σ over cycles before `since` of the end-of-cycle level.
    occ: u64,
    /// The cycle from which `len` has been the end-of-cycle level.
    since: u64,
    /// Highest end-of-cycle level.
    max: u32,
}

impl<T: Copy + Default> Fifo<T> {
    /// An empty FIFO of `cap` ≥ 1 entries.
    pub fn new(cap: usize) -> Fifo<T> {
        let cap = cap.max(1);
        Fifo {
            buf: Ring::new(cap, T::default()),
            cap,
            head: 0,
            len: 0,
            occ: 0,
            since: 0,
            max: 0,
        }
    }

    /// The entry at ring position `i` (wrapped).
    #[inline(always)]
    fn at(&self, i: usize) -> &T {
        self.buf.at(i)
    }

    /// The entry at ring position `i` (wrapped), mutable.
    #[inline(always)]
    fn at_mut(&mut self, i: usize) -> &mut T {
        self.buf.at_mut(i)
    }

    /// Counts the level held since the last change up to cycle `now` (exclusive).
    #[inline(always)]
    fn account(&mut self, now: u64) {
        self.occ += self.len as u64 * (now - self.since);
        self.since = now;
    }

    /// Occupancy up to cycle `end` (exclusive): the sum over cycles of the end-of-cycle level,
    /// and its maximum.
    pub fn occupancy(&self, end: u64) -> (u64, u32) {
        (self.occ + self.len as u64 * (end - self.since), self.max)
    }

    /// Capacity in entries.
    #[inline]
    pub fn cap(&self) -> usize {
        self.cap
    }

    /// Entries held.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is held.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when no entry is free (ready low).
    #[inline]
    pub fn is_full(&self) -> bool {
        self.len == self.cap
    }

    /// Appends `t` at cycle `now`; the caller checked `!is_full()`.
    #[inline]
    pub fn push(&mut self, now: u64, t: T) {
        debug_assert!(!self.is_full());
        self.account(now);
        *self.at_mut(self.head + self.len) = t;
        self.len += 1;
        self.max = self.max.max(self.len as u32);
    }

    /// The oldest entry; the caller checked `!is_empty()`.
    #[inline]
    pub fn front(&self) -> &T {
        debug_assert!(!self.is_empty());
        self.at(self.head)
    }

    /// The oldest entry, mutable.
    #[inline]
    pub fn front_mut(&mut self) -> &mut T {
        debug_assert!(!self.is_empty());
        self.at_mut(self.head)
    }

    /// Removes and returns the oldest entry at cycle `now`; the caller checked `!is_empty()`.
    #[inline]
    pub fn pop(&mut self, now: u64) -> T {
        debug_assert!(!self.is_empty());
        self.account(now);
        let t = *self.at(self.head);
        self.len -= 1;
        self.head = if self.len == 0 {
            0
        } else {
            self.buf.wrap(self.head + 1)
        };
        t
    }

    /// The `i`-th oldest entry (0 = front); the caller checked `i < len()`.
    #[inline]
    pub fn get(&self, i: usize) -> &T {
        self.at(self.head + i)
    }

    /// The `i`-th oldest entry, mutable.
    #[inline]
    pub fn get_mut(&mut self, i: usize) -> &mut T {
        self.at_mut(self.head + i)
    }
}

/// An in-order pipeline: tokens enter with the cycle at which they leave the last register.
/// The head leaves only when its time has come and the consumer takes it, so a blocked
/// consumer fills the pipeline and then back-pressures the producer.
#[derive(Debug, Clone)]
pub struct Pipe<T: Copy + Default> {
    /// (leaving cycle, token), at least `cap` slots (every token moves through a pipeline:
    /// this is the hot ring).
    buf: Ring<(u64, T)>,
    cap: usize,
    /// The head's position; 0 again whenever the pipeline empties (as [`Fifo`]'s).
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Pipe<T> {
    /// A pipeline holding at most `cap` tokens in flight.
    pub fn new(cap: usize) -> Pipe<T> {
        let cap = cap.max(1);
        Pipe {
            buf: Ring::new(cap, (0, T::default())),
            cap,
            head: 0,
            len: 0,
        }
    }

    /// The slot at ring position `i` (wrapped).
    #[inline(always)]
    fn slot(&self, i: usize) -> &(u64, T) {
        self.buf.at(i)
    }

    /// The slot at ring position `i` (wrapped), mutable.
    #[inline(always)]
    fn slot_mut(&mut self, i: usize) -> &mut (u64, T) {
        self.buf.at_mut(i)
    }

    /// Pipeline registers for latency `lat` and interval `ii`: enough to keep it streaming.
    pub fn regs(lat: u32, ii: u32) -> usize {
        (lat.div_ceil(ii.max(1)) as usize).max(1) + 1
    }

    /// Tokens in flight.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when no more tokens can enter.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.len == self.cap
    }

    /// Enters `t`, leaving at cycle `ready`; the caller checked `!is_full()`.
    #[inline]
    pub fn push(&mut self, ready: u64, t: T) {
        debug_assert!(!self.is_full());
        *self.slot_mut(self.head + self.len) = (ready, t);
        self.len += 1;
    }

    /// Moves `src`'s head into this pipeline, leaving at cycle `ready` (slot to slot, no
    /// copy in between); the caller checked that `src` is not empty and this is not full.
    #[inline]
    pub fn push_from(&mut self, ready: u64, src: &mut Pipe<T>) {
        debug_assert!(!self.is_full() && !src.is_empty());
        // Field by field: the token goes from slot to slot without a copy on the stack.
        let slot = self.slot_mut(self.head + self.len);
        slot.0 = ready;
        slot.1 = src.slot(src.head).1;
        self.len += 1;
        src.len -= 1;
        src.head = if src.len == 0 {
            0
        } else {
            src.buf.wrap(src.head + 1)
        };
    }

    /// The newest token (the one pushed last), to finish it in place; the caller checked
    /// `!is_empty()`.
    #[inline]
    pub fn back_mut(&mut self) -> &mut T {
        debug_assert!(!self.is_empty());
        &mut self.slot_mut(self.head + self.len - 1).1
    }

    /// The head, if its time has come at `now`.
    #[inline]
    pub fn ready(&self, now: u64) -> Option<&T> {
        if self.len != 0 {
            let (r, t) = self.slot(self.head);
            if *r <= now {
                return Some(t);
            }
        }
        None
    }

    /// The head regardless of time.
    #[inline]
    pub fn head(&self) -> Option<&(u64, T)> {
        if self.len == 0 {
            None
        } else {
            Some(self.slot(self.head))
        }
    }

    /// Removes the head; the caller checked `!is_empty()`.
    #[inline]
    pub fn pop(&mut self) -> T {
        debug_assert!(!self.is_empty());
        let t = self.slot(self.head).1;
        self.len -= 1;
        self.head = if self.len == 0 {
            0
        } else {
            self.buf.wrap(self.head + 1)
        };
        t
    }

    /// The head's leaving cycle when it lies after `now` (for fast-forward).
    #[inline]
    pub fn pending(&self, now: u64) -> Option<u64> {
        match self.head() {
            Some(&(r, _)) if r > now => Some(r),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_wraps_and_keeps_order() {
        let mut f: Fifo<u32> = Fifo::new(3);
        for round in 0..5u32 {
            f.push(round as u64, round * 10);
            f.push(round as u64, round * 10 + 1);
            assert_eq!(f.pop(round as u64), round * 10);
            assert_eq!(f.pop(round as u64), round * 10 + 1);
        }
        f.push(5, 1);
        f.push(5, 2);
        f.push(5, 3);
        assert!(f.is_full());
        assert_eq!(*f.get(2), 3);
    }

    #[test]
    fn fifo_occupancy_counts_end_of_cycle_levels() {
        // Levels at the end of cycles 0..10: 0 0 1 1 1 2 1 1 0 0 (a pop then a push at 6).
        let mut f: Fifo<u8> = Fifo::new(4);
        f.push(2, 1);
        f.push(5, 2);
        f.pop(6);
        f.pop(6);
        f.push(6, 3);
        f.pop(8);
        assert_eq!(f.occupancy(10), (1 + 1 + 1 + 2 + 1 + 1, 2));
        // A FIFO still holding entries counts them to the end.
        f.push(9, 4);
        assert_eq!(f.occupancy(12), (7 + 3, 2));
    }

    #[test]
    fn pipe_releases_at_ready_time() {
        let mut p: Pipe<u8> = Pipe::new(2);
        p.push(5, 7);
        assert!(p.ready(4).is_none());
        assert_eq!(p.pending(4), Some(5));
        assert_eq!(p.ready(5), Some(&7));
    }

    #[test]
    fn pipe_of_odd_capacity_fills_wraps_and_moves_in_order() {
        let mut a: Pipe<u32> = Pipe::new(3);
        let mut b: Pipe<u32> = Pipe::new(3);
        for round in 0..7u32 {
            for k in 0..3 {
                assert!(!a.is_full());
                a.push(round as u64, round * 10 + k);
            }
            assert!(a.is_full());
            assert_eq!(a.len(), 3);
            b.push_from(9, &mut a);
            assert_eq!(a.pop(), round * 10 + 1);
            b.push_from(9, &mut a);
            assert!(a.is_empty() && b.len() == 2);
            assert_eq!(b.head(), Some(&(9, round * 10)));
            *b.back_mut() += 1;
            assert_eq!(b.pop(), round * 10);
            assert_eq!(b.pop(), round * 10 + 3);
            assert!(b.is_empty() && b.head().is_none());
        }
    }
}
