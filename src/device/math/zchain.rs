//! The frame's z-recurrence chains by cosine: the normaliser's plan after the dot product,
//! computed once per cosine.

use super::*;

/// The z-recurrence from z_1 on for one cosine `c`: everything a plan computes after the dot
/// product depends on `c` alone (the span length only caps the depth), so it is computed
/// once per frame and cosine, as deep as the spans so far needed ([`ZChain::advance`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct ZChain {
    /// The stopping level k* (the smallest k with `reached(z_(k+1))`), or [`NO_STOP`].
    pub(super) stop: u8,
    /// Levels whose reciprocal and next square root are known. After an
    /// [`ZChain::advance`] that left `stop` unset, `reached` is false for z_1..=z_(known+1).
    pub(super) known: u8,
    /// No deeper level can be added (MAX_LEVELS, or a step declined: plans needing it take
    /// the computing path).
    pub(super) dead: bool,
    /// Rounding events of a plan of l levels, for l in 0..=known (the square roots'
    /// argument conversions of z_1..=z_(l+1) in bits 0..5, the roots in bits 5..10, the
    /// reciprocals of levels 1..=l from bit 10; each at most MAX_LEVELS + 1 = 16): counted
    /// once per level, not per plan. 16-bit, like `recips`, so a chain is 112 bytes, not
    /// 208: the chains' pages are first touched inside the run, each a page fault.
    pub(super) events: [u16; MAX_LEVELS + 1],
    /// z_(known+1), where the next level starts.
    pub(super) z: i64,
    /// `recips[k]` = 1/z_k for k in 1..=known, 0 elsewhere (a reciprocal that does not fit
    /// in a u32 ends the chain: deeper plans take the computing path).
    pub(super) recips: [u32; MAX_LEVELS + 1],
}

/// [`ZChain::stop`] when ε is not reached within [`MAX_LEVELS`] levels (or a step declined).
pub(super) const NO_STOP: u8 = u8::MAX;
/// [`ZMemo::index`] entry of a cosine whose first step declines (the checked plan runs).
pub(super) const NO_CHAIN: u16 = u16::MAX;
/// Most chains a [`ZMemo`] holds (its 16-bit index numbers them from 1 below
/// [`NO_CHAIN`]); cosines beyond take the computing path.
pub(super) const ZCHAINS_MAX: usize = NO_CHAIN as usize - 1;
/// Largest cosine range memoised (entries).
pub(super) const ZMEMO_MAX: i64 = 1 << 20;

/// The frame's z-recurrence chains by cosine.
#[derive(Debug, Clone)]
pub(super) struct ZMemo {
    /// The cosine of index 0: the frame's fallback cosine (smaller ones never plan).
    pub(super) base: i64,
    /// The frame's 2ε the chains stop at.
    pub(super) two_eps: i64,
    /// By `c − base`: 0 not yet computed, [`NO_CHAIN`], else the chain's index + 1.
    /// 16-bit: half the pages a run first touches (each a page fault, twice: a read maps
    /// the zero page, the write copies it).
    pub(super) index: Vec<u16>,
    /// Reserved up front for every chain the index can number, so that a run never
    /// reallocates (and copies) it: only the pages the pushes reach are ever touched.
    pub(super) chains: Vec<ZChain>,
    pub(super) steps: ZSteps,
}

impl ZMemo {
    /// The memo for frame `fr`, where its cosine range is small enough.
    pub(super) fn new(dp: &Datapath, fr: &Frame) -> Option<ZMemo> {
        let hi = dp.func.formats.dot.max_raw();
        let size = hi.checked_sub(fr.fallback_cos)?.checked_add(1)?;
        let steps = ZSteps::new(dp)?;
        (1..=ZMEMO_MAX).contains(&size).then(|| ZMemo {
            base: fr.fallback_cos,
            two_eps: fr.znorm_two_eps,
            index: vec![0; size as usize],
            chains: Vec::with_capacity((size as usize).min(ZCHAINS_MAX)),
            steps,
        })
    }
}

/// The arguments of the z-recurrence's square roots.
#[derive(Debug, Clone, Copy)]
pub(super) struct ZSteps {
    pub(super) fd: u32,
    pub(super) fz: u32,
    pub(super) zin: Format,
    pub(super) rn: Rounding,
}

impl ZSteps {
    pub(super) fn new(dp: &Datapath) -> Option<ZSteps> {
        let fd = dp.func.formats.dot.frac();
        let fz = dp.func.formats.znorm_z.frac();
        (fd <= 60 && fz <= 60).then(|| ZSteps {
            fd,
            fz,
            zin: dp.zsqrt.in_format(),
            rn: dp.func.rounding.normalize,
        })
    }

    /// sqrt of `v · 2^−from` by the unit's i64 path: `(z, conversion inexact, root inexact)`.
    #[inline(always)]
    pub(super) fn root(&self, dp: &Datapath, v: i64, from: u32) -> Option<(i64, bool, bool)> {
        let (arg, ai) = requant64(v, from, self.zin, self.rn)?;
        let (z, zi) = dp.zsqrt.sqrt_try(arg)?;
        Some((z, ai, zi))
    }
}

impl ZChain {
    /// The chain of cosine `c ≥ fr.fallback_cos` before any level; `None` when the first
    /// square root declines.
    pub(super) fn new(dp: &Datapath, st: &ZSteps, c: i64) -> Option<ZChain> {
        let (z, ai, zi) = st.root(dp, ((2i64 << st.fd) + 2 * c).max(0), st.fd)?;
        Some(ZChain {
            stop: NO_STOP,
            known: 0,
            dead: false,
            events: {
                let mut e = [0; MAX_LEVELS + 1];
                e[0] = ai as u16 | (zi as u16) << 5;
                e
            },
            z,
            recips: [0; MAX_LEVELS + 1],
        })
    }

    /// Adds levels in the checked plan's order until the stopping level is found, `target`
    /// levels are known, or no level can be added.
    pub(super) fn advance(&mut self, dp: &Datapath, st: &ZSteps, fr: &Frame, target: u32) {
        while self.stop == NO_STOP && !self.dead {
            if znorm::reached(fr, self.z) {
                self.stop = self.known;
                return;
            }
            if self.known as u32 >= target {
                return;
            }
            if self.known as usize == MAX_LEVELS {
                self.dead = true;
                return;
            }
            let Some((r, ri)) = dp.zrecip.recip_try(self.z) else {
                self.dead = true;
                return;
            };
            let Ok(r) = u32::try_from(r) else {
                self.dead = true;
                return;
            };
            let Some((z, ai, zi)) = st.root(dp, (2i64 << st.fz) + self.z, st.fz) else {
                self.dead = true;
                return;
            };
            self.known += 1;
            let k = self.known as usize;
            self.recips[k] = r;
            self.events[k] =
                self.events[k - 1] + ai as u16 + ((zi as u16) << 5) + ((ri as u16) << 10);
            self.z = z;
        }
    }
}
