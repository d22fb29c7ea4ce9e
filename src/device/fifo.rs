//! Bounded FIFOs and in-order pipelines, preallocated so that a cycle step never allocates.

/// A bounded first-in first-out queue of `Copy` tokens (a hardware FIFO of `cap` entries).
#[derive(Debug, Clone)]
pub struct Fifo<T: Copy + Default> {
    buf: Vec<T>,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Fifo<T> {
    /// An empty FIFO of `cap` ≥ 1 entries.
    pub fn new(cap: usize) -> Fifo<T> {
        Fifo {
            buf: vec![T::default(); cap.max(1)],
            head: 0,
            len: 0,
        }
    }

    /// Capacity in entries.
    #[inline]
    pub fn cap(&self) -> usize {
        self.buf.len()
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
        self.len == self.buf.len()
    }

    /// Appends `t`; the caller checked `!is_full()`.
    #[inline]
    pub fn push(&mut self, t: T) {
        debug_assert!(!self.is_full());
        let mut i = self.head + self.len;
        if i >= self.buf.len() {
            i -= self.buf.len();
        }
        self.buf[i] = t;
        self.len += 1;
    }

    /// The oldest entry; the caller checked `!is_empty()`.
    #[inline]
    pub fn front(&self) -> &T {
        debug_assert!(!self.is_empty());
        &self.buf[self.head]
    }

    /// The oldest entry, mutable.
    #[inline]
    pub fn front_mut(&mut self) -> &mut T {
        debug_assert!(!self.is_empty());
        &mut self.buf[self.head]
    }

    /// Removes and returns the oldest entry; the caller checked `!is_empty()`.
    #[inline]
    pub fn pop(&mut self) -> T {
        debug_assert!(!self.is_empty());
        let t = self.buf[self.head];
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        self.len -= 1;
        t
    }

    /// The `i`-th oldest entry (0 = front).
    #[inline]
    pub fn get(&self, i: usize) -> &T {
        let mut j = self.head + i;
        if j >= self.buf.len() {
            j -= self.buf.len();
        }
        &self.buf[j]
    }

    /// The `i`-th oldest entry, mutable.
    #[inline]
    pub fn get_mut(&mut self, i: usize) -> &mut T {
        let mut j = self.head + i;
        if j >= self.buf.len() {
            j -= self.buf.len();
        }
        &mut self.buf[j]
    }
}

/// An in-order pipeline: tokens enter with the cycle at which they leave the last register.
/// The head leaves only when its time has come and the consumer takes it, so a blocked
/// consumer fills the pipeline and then back-pressures the producer.
#[derive(Debug, Clone)]
pub struct Pipe<T: Copy + Default> {
    /// A ring of (leaving cycle, token) whose size is a power of two ≥ `cap`, so an index
    /// wraps with one AND (every token moves through a pipeline: this is the hot ring).
    buf: Vec<(u64, T)>,
    mask: usize,
    cap: usize,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Pipe<T> {
    /// A pipeline holding at most `cap` tokens in flight.
    pub fn new(cap: usize) -> Pipe<T> {
        let cap = cap.max(1);
        let size = cap.next_power_of_two();
        Pipe {
            buf: vec![(0, T::default()); size],
            mask: size - 1,
            cap,
            head: 0,
            len: 0,
        }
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
        let i = (self.head + self.len) & self.mask;
        self.buf[i] = (ready, t);
        self.len += 1;
    }

    /// Moves `src`'s head into this pipeline, leaving at cycle `ready` (slot to slot, no
    /// copy in between); the caller checked that `src` is not empty and this is not full.
    #[inline]
    pub fn push_from(&mut self, ready: u64, src: &mut Pipe<T>) {
        debug_assert!(!self.is_full() && !src.is_empty());
        let i = (self.head + self.len) & self.mask;
        // Field by field: the token goes from slot to slot without a copy on the stack.
        let slot = &mut self.buf[i];
        slot.0 = ready;
        slot.1 = src.buf[src.head].1;
        self.len += 1;
        src.head = (src.head + 1) & src.mask;
        src.len -= 1;
    }

    /// The newest token (the one pushed last), to finish it in place; the caller checked
    /// `!is_empty()`.
    #[inline]
    pub fn back_mut(&mut self) -> &mut T {
        debug_assert!(!self.is_empty());
        let i = (self.head + self.len - 1) & self.mask;
        &mut self.buf[i].1
    }

    /// The head, if its time has come at `now`.
    #[inline]
    pub fn ready(&self, now: u64) -> Option<&T> {
        if self.len != 0 {
            let (r, t) = &self.buf[self.head];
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
            Some(&self.buf[self.head])
        }
    }

    /// Removes the head; the caller checked `!is_empty()`.
    #[inline]
    pub fn pop(&mut self) -> T {
        debug_assert!(!self.is_empty());
        let t = self.buf[self.head].1;
        self.head = (self.head + 1) & self.mask;
        self.len -= 1;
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
            f.push(round * 10);
            f.push(round * 10 + 1);
            assert_eq!(f.pop(), round * 10);
            assert_eq!(f.pop(), round * 10 + 1);
        }
        f.push(1);
        f.push(2);
        f.push(3);
        assert!(f.is_full());
        assert_eq!(*f.get(2), 3);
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
