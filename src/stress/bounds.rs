//! Error bounds derived from the units' documented bounds (docs/stress.md, "Notation and the
//! bounds every case uses"). First-order in the LSB sizes; every term is one rounding step of a
//! unit (½ LSB, or 1 LSB under truncation) carried through the arithmetic that follows it.

use crate::fixed::{pow2, Rounding};
use crate::hw::Functional;

/// One rounding step of `r` in LSBs (½, or 1 for truncation).
fn step(r: Rounding) -> f64 {
    r.step_bound()
}

/// 2^-bits.
fn lsb(bits: u32) -> f64 {
    pow2(-(bits as i32))
}

/// The length error ||N'| − 1| of exact normalisation of a raw normal of length `len`:
/// len2 rounding (halved by the square root) + rsqrt rounding + three component roundings.
/// Valid where neither len2 nor rsqrt saturates ([`exact_valid`]).
pub fn e_exact(f: &Functional, len: f64) -> f64 {
    let fm = &f.formats;
    let s = 2.0 * step(f.rounding.normalize);
    s * (lsb(fm.len2.frac() + 2) / (len * len)
        + lsb(fm.rsqrt.frac() + 1) * len
        + 3f64.sqrt() / 2.0 * lsb(fm.normal.frac()))
}

/// Whether exact normalisation of a raw normal of length `len` stays inside the len2 and rsqrt
/// ranges (with a 2^-10 margin), so that [`e_exact`] applies.
pub fn exact_valid(f: &Functional, len: f64) -> bool {
    let fm = &f.formats;
    let min_len = pow2(-(fm.rsqrt.int_bits as i32)) * (1.0 + pow2(-10));
    let max_len2 = pow2(fm.len2.int_bits as i32) * (1.0 - pow2(-10));
    len >= min_len && len * len <= max_len2
}

/// The z-recurrence's bounds for one functional section and ε.
#[derive(Debug, Clone, Copy)]
pub struct ZBounds {
    /// E_exact(1): a span end.
    pub e_end: f64,
    /// Error of the dot unit's cos ψ.
    pub delta_c: f64,
    /// √(2 + 2·fallback_cos): the smallest z_1 the recurrence accepts.
    pub z1min: f64,
    /// Error of every z_k.
    pub d: f64,
    /// Length error added per level.
    pub per_level: f64,
    /// ε.
    pub eps: f64,
    /// Lerp rounding and u truncation terms of a pixel.
    pub pixel_extra: f64,
}

impl ZBounds {
    /// Derives the bounds (z1min = 0 gives infinite bounds: no antiparallel fallback).
    pub fn new(f: &Functional, eps: f64) -> ZBounds {
        let fm = &f.formats;
        let sn = 2.0 * step(f.rounding.normalize);
        let sl = 2.0 * step(f.rounding.lighting);
        let e_end = e_exact(f, 1.0);
        let delta_c = sl * lsb(fm.dot.frac() + 1) + 2.0 * e_end;
        let z1min = (2.0 + 2.0 * f.znorm.fallback_cos).max(0.0).sqrt();
        let d = delta_c / z1min + sn * 1.3 * lsb(fm.znorm_z.frac());
        let per_level =
            d / z1min + sn * lsb(fm.znorm_recip.frac()) + sn * 3f64.sqrt() * lsb(fm.normal.frac());
        let pixel_extra = sn * 3f64.sqrt() / 2.0 * lsb(fm.normal.frac())
            + 4.0 * eps * lsb(fm.znorm_u.frac())
            + d / 2.0;
        ZBounds {
            e_end,
            delta_c,
            z1min,
            d,
            per_level,
            eps,
            pixel_extra,
        }
    }

    /// B_node(k): a node at level k.
    pub fn node(&self, k: u32) -> f64 {
        self.e_end + k as f64 * self.per_level
    }

    /// B_px(k): a pixel of a span planned at k levels.
    pub fn pixel(&self, k: u32) -> f64 {
        self.node(k) + self.eps + self.pixel_extra
    }
}

/// How far a pow unit's bound can move the brightest channel, in output LSBs:
/// `bound · 2^-Fp · ks·Ii_max`.
pub fn pow_output_lsb(f: &Functional, bound_lsb: f64, ks_ii_max: f64) -> f64 {
    bound_lsb * lsb(f.formats.pow.frac()) * ks_ii_max
}

/// Largest output movement a pow unit may cause before it is a documented limit.
pub const POW_OUTPUT_BUDGET_LSB: f64 = 0.5;

/// The image threshold of every reference-vs-ideal comparison (SPEC §2, "indistinguishable").
pub const NMSE_MAX: f64 = 1e-4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_bounds_match_the_documented_figures() {
        let f = Functional::default();
        let e = e_exact(&f, 1.0);
        assert!((e / lsb(16) - 1.616).abs() < 0.01, "{}", e / lsb(16));
        let z = ZBounds::new(&f, 1.0 / (238.0 * 101.0));
        assert!((z.per_level - 8.6e-5).abs() < 0.3e-5, "{}", z.per_level);
        assert!((z.node(8) - 7.1e-4).abs() < 0.3e-4, "{}", z.node(8));
        let f1 = Functional {
            znorm: crate::hw::Znorm {
                fallback_cos: -1.0,
                ..f.znorm
            },
            ..f
        };
        assert!(ZBounds::new(&f1, 1e-4).node(1).is_infinite());
    }
}
