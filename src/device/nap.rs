//! The nap tables: the cycle before which a unit's tick would move nothing, so the fast
//! executor skips it (docs/performance.md, "naps"). Each unit keeps its own nap in its
//! `tick`; a unit that changes a neighbour's port clears that neighbour's nap.

use std::ops::{Index, IndexMut};

/// A lane unit's slot in its lane's nap table, downstream to upstream: a pixel stage's
/// upstream neighbour ([`LaneUnit::up`]) is the next slot, its reader ([`LaneUnit::down`]) the
/// one before.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaneUnit {
    /// The pixel-FIFO writer (pow stage → pixel FIFO).
    Writer,
    /// The pow stage.
    Pow,
    /// The lighting stage.
    Light,
    /// The normaliser stage.
    Norm,
    /// The span interpolator.
    Interp,
    /// The z-recurrence sequencer.
    Seq,
    /// The edge walker.
    Walker,
}

impl LaneUnit {
    /// The unit feeding this one (the walker has none and names itself).
    #[inline(always)]
    pub const fn up(self) -> LaneUnit {
        match self {
            LaneUnit::Writer => LaneUnit::Pow,
            LaneUnit::Pow => LaneUnit::Light,
            LaneUnit::Light => LaneUnit::Norm,
            LaneUnit::Norm => LaneUnit::Interp,
            LaneUnit::Interp => LaneUnit::Seq,
            LaneUnit::Seq | LaneUnit::Walker => LaneUnit::Walker,
        }
    }

    /// The unit reading this one's output (the writer has none and names itself).
    #[inline(always)]
    pub const fn down(self) -> LaneUnit {
        match self {
            LaneUnit::Writer | LaneUnit::Pow => LaneUnit::Writer,
            LaneUnit::Light => LaneUnit::Pow,
            LaneUnit::Norm => LaneUnit::Light,
            LaneUnit::Interp => LaneUnit::Norm,
            LaneUnit::Seq => LaneUnit::Interp,
            LaneUnit::Walker => LaneUnit::Seq,
        }
    }
}

/// One lane's naps by unit (a cycle: the unit's tick does nothing before it; 0 = awake).
/// Eight words, one cache line, of which the last is spare.
#[derive(Debug, Clone, Copy, Default)]
pub struct LaneNaps([u64; 8]);

impl Index<LaneUnit> for LaneNaps {
    type Output = u64;
    #[inline(always)]
    fn index(&self, u: LaneUnit) -> &u64 {
        &self.0[u as usize]
    }
}

impl IndexMut<LaneUnit> for LaneNaps {
    #[inline(always)]
    fn index_mut(&mut self, u: LaneUnit) -> &mut u64 {
        &mut self.0[u as usize]
    }
}

/// The front units' naps (dispatch, setup and vertex lighting; 0 = awake).
#[derive(Debug, Clone, Copy, Default)]
pub struct FrontNaps {
    /// The dispatcher.
    pub dispatch: u64,
    /// Setup & classify.
    pub setup: u64,
    /// Vertex lighting.
    pub vlight: u64,
}

#[cfg(test)]
mod tests {
    use super::LaneUnit::*;

    #[test]
    fn neighbours_are_the_adjacent_slots() {
        let all = [Writer, Pow, Light, Norm, Interp, Seq, Walker];
        for w in all.windows(2) {
            assert_eq!(w[0].up(), w[1]);
            assert_eq!(w[1].down(), w[0]);
            assert_eq!(w[1] as usize, w[0] as usize + 1);
        }
    }
}
