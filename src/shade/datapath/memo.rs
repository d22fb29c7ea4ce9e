//! The per-frame memo tables of a Phong pixel's single-input stages and the memo kernels'
//! per-span tallies.

use super::*;

/// Per-frame memo tables of the pure single-input stages of a Phong pixel: rsqrt (keyed by
/// |N|² in the len2 format: `(r << 2) | (inexact << 1) | 1`), the diffuse stage (keyed by
/// d = max(N·L, 0): the three `amb + round(kd·Ii·d)` and kd's rounding events) and the
/// specular stage (keyed by x: the three `round(ks·Ii·pow(x))`, pow's and ks's rounding
/// events). 0 means not yet computed. An entry caches the units' own outputs and events, so
/// a hit returns — and counts — exactly what computing them would. Filled lazily; only
/// results the fused kernel accepted are stored.
#[derive(Debug, Clone)]
pub struct PhongMemo {
    pub(super) rsqrt: Vec<u32>,
    pub(super) diffuse: Vec<u64>,
    pub(super) specular: Vec<u64>,
}

/// Per-span tallies of the memo kernels ([`PixelKernel::normalize_memo`],
/// [`PixelKernel::color_memo`]): operation counts follow from how many pixels took each path,
/// so only the rounding events are summed per pixel; [`KernelTally::commit`] adds them to a
/// [`FastCounts`] once per span.
#[derive(Debug, Clone, Copy, Default)]
pub struct KernelTally {
    pub(super) normalized: u64,
    pub(super) len2_ie: u64,
    pub(super) rsqrt_ie: u64,
    pub(super) scale_ie: u64,
    pub(super) colored: u64,
    pub(super) lit: u64,
    pub(super) dot_ie: u64,
    pub(super) pow_ie: u64,
    pub(super) kd_ie: u64,
    pub(super) ks_ie: u64,
}

impl KernelTally {
    /// Adds the tallies to `fc` as the per-pixel kernels would have counted them.
    pub fn commit(&self, fc: &mut FastCounts) {
        fc.len2.ops += self.normalized;
        fc.len2.inexact += self.len2_ie;
        fc.rsqrt.ops += self.normalized;
        fc.rsqrt.inexact += self.rsqrt_ie;
        fc.scale.ops += 3 * self.normalized;
        fc.scale.inexact += self.scale_ie;
        fc.roots += self.normalized;
        fc.dot.ops += 2 * self.colored;
        fc.dot.inexact += self.dot_ie;
        fc.pow.ops += self.lit;
        fc.pow.inexact += self.pow_ie;
        fc.ks_mul.ops += 3 * self.lit;
        fc.ks_mul.inexact += self.ks_ie;
        fc.kd_mul.ops += 3 * self.colored;
        fc.kd_mul.inexact += self.kd_ie;
        // The adds are exact on this path (shift 0): operations only.
        fc.acc.ops += 6 * self.colored;
    }
}

/// Three 20-bit channel values and a 4-bit event field in a memo word:
/// `(c2 << 44) | (c1 << 24) | (c0 << 4) | (events << 1) | 1`; 0 (do not store) when a value
/// does not fit.
#[inline(always)]
pub(super) fn memo_pack3(c: [i64; 3], events: u64) -> u64 {
    if c.iter().all(|v| (0..1 << 20).contains(v)) && events < 8 {
        ((c[2] as u64) << 44) | ((c[1] as u64) << 24) | ((c[0] as u64) << 4) | (events << 1) | 1
    } else {
        0
    }
}

/// The channel values of a [`memo_pack3`] word.
#[inline(always)]
pub(super) fn memo_unpack3(e: u64) -> [i64; 3] {
    let m = (1u64 << 20) - 1;
    [
        ((e >> 4) & m) as i64,
        ((e >> 24) & m) as i64,
        ((e >> 44) & m) as i64,
    ]
}

/// Largest memo table (entries): formats wider than this are computed every time.
pub(super) const MEMO_MAX: i64 = 1 << 20;

/// Packs a memo entry, or 0 (do not store) when the value does not fit.
#[inline(always)]
pub(super) fn memo_pack(v: i64, inexact: u64) -> u32 {
    if (0..1 << 29).contains(&v) {
        ((v as u32) << 2) | ((inexact as u32) << 1) | 1
    } else {
        0
    }
}
