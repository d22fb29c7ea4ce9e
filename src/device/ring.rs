//! The one ring buffer under every bounded queue of the device ([`super::fifo::Fifo`],
//! [`super::fifo::Pipe`], [`super::chain::PixChain`] and the depth unit's write ring).
//!
//! Its length is a power of two fixed at construction, so a position wraps with one AND
//! instead of a compare and branch, and a masked index is in bounds by construction: the
//! bounds check the compiler would add is provably dead, and this is the one place in the
//! device that says so with `unsafe` (docs/performance.md, "rings").

/// A ring of `Copy` slots indexed by any position, taken modulo its power-of-two length.
#[derive(Debug, Clone)]
pub struct Ring<T: Copy> {
    /// `mask + 1` slots from [`Ring::new`] on: never replaced or resized.
    buf: Box<[T]>,
    mask: usize,
}

impl<T: Copy> Ring<T> {
    /// A ring of at least `min_len` (≥ 1) slots, every one `fill`.
    pub fn new(min_len: usize, fill: T) -> Ring<T> {
        let size = min_len.max(1).next_power_of_two();
        Ring {
            buf: vec![fill; size].into_boxed_slice(),
            mask: size - 1,
        }
    }

    /// Slots (a power of two).
    #[inline(always)]
    pub fn slots(&self) -> usize {
        self.mask + 1
    }

    /// Position `i` wrapped into the ring.
    #[inline(always)]
    pub fn wrap(&self, i: usize) -> usize {
        i & self.mask
    }

    /// The slot at position `i` (modulo the length).
    #[inline(always)]
    pub fn at(&self, i: usize) -> &T {
        let i = i & self.mask;
        debug_assert!(i < self.buf.len());
        // SAFETY: `buf.len() == mask + 1` (set in `new`; the box is never replaced or
        // resized), so `i & mask < buf.len()`.
        unsafe { self.buf.get_unchecked(i) }
    }

    /// The slot at position `i` (modulo the length), mutable.
    #[inline(always)]
    pub fn at_mut(&mut self, i: usize) -> &mut T {
        let i = i & self.mask;
        debug_assert!(i < self.buf.len());
        // SAFETY: as in `at`.
        unsafe { self.buf.get_unchecked_mut(i) }
    }
}

#[cfg(test)]
mod tests {
    use super::Ring;

    #[test]
    fn positions_wrap_modulo_a_power_of_two() {
        let mut r = Ring::new(5, 0u32);
        assert_eq!(r.slots(), 8);
        for i in 0..40 {
            *r.at_mut(i) = i as u32;
        }
        for i in 0..8 {
            assert_eq!(*r.at(i), 32 + i as u32);
            assert_eq!(*r.at(i + 8), *r.at(i));
        }
        assert_eq!(r.wrap(13), 5);
        assert_eq!(Ring::new(0, 1u8).slots(), 1);
    }
}
