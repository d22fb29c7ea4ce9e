//! The framebuffer, its depth buffer and the per-pixel writer record.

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
    /// ([`crate::device::RunOptions::writers`]).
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
            cycle: WriterCycles::Narrow(crate::device::written_plane(0u32, n)),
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
