//! Per-frame constants of the fixed-point pipeline: the light and half vectors, the material
//! products, the specular-skip threshold and the z-recurrence's ε, quantised once per frame.

use glam::DVec3;

use crate::fixed::{Format, Rounding};
use crate::hw::{Functional, PowConfig};
use crate::scene::{Scene, SpecularModel};

use super::datapath::{Datapath, PowUnit};

/// Quantises an f64 into a format with the given rounding, saturating.
#[inline]
pub fn quantize(x: f64, f: Format, r: Rounding) -> i64 {
    match f.from_f64_try(x, r) {
        Some(q) => q,
        None => f.from_f64(x, r).0,
    }
}

/// Quantises a vector component-wise.
#[inline]
pub fn quantize3(v: DVec3, f: Format, r: Rounding) -> [i64; 3] {
    [
        quantize(v.x, f, r),
        quantize(v.y, f, r),
        quantize(v.z, f, r),
    ]
}

/// The per-frame constants, all raw values in their documented formats.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The functional section they were derived with.
    pub func: Functional,
    /// Light direction L (normal format).
    pub l: [i64; 3],
    /// Half vector H (normal format).
    pub h: [i64; 3],
    /// ka·Ia per channel (accumulator format).
    pub amb: [i64; 3],
    /// kd·Ii per channel (colour format).
    pub kd_ii: [i64; 3],
    /// ks·Ii per channel (colour format).
    pub ks_ii: [i64; 3],
    /// Specular exponent.
    pub n: u32,
    /// Blinn or Phong specular.
    pub model: SpecularModel,
    /// Pow inputs x ≤ this raw value give a specular contribution that rounds to zero in every
    /// channel: the pow unit is skipped for them (None: no skip).
    pub skip_below: Option<i64>,
    /// The same threshold whether or not skipping is enabled: N·H at or below it gives a
    /// specular term of exactly zero (the classifier's q test clamps N·H here).
    pub spec_zero_below: i64,
    /// 255.0 in the accumulator format.
    pub accum_255: i64,
    /// ε of the z-recurrence, as 2ε in the znorm_z format: stop when 2 − z_(k+1) ≤ this.
    pub znorm_two_eps: i64,
    /// The f64 ε, for reports.
    pub znorm_eps: f64,
    /// cos ψ below which a span falls back to exact normalisation (dot format).
    pub fallback_cos: i64,
    /// Classifier thresholds μ, q, ρ (dot format).
    pub mu: i64,
    /// See `mu`.
    pub q: i64,
    /// See `mu`.
    pub rho: i64,
    /// max over channels of ks·Ii, f64 (cone test).
    pub ks_ii_max: f64,
}

impl Frame {
    /// Derives the constants; builds the pow unit's table and scans the skip threshold with
    /// the very pow unit the pixels will use, so the skip is exact.
    pub fn new(scene: &Scene, func: &Functional, dp: &Datapath) -> Frame {
        let f = &func.formats;
        let ri = func.rounding.input;
        let l = scene.light_dir.normalize_or_zero();
        let h = (l + DVec3::Z).normalize_or_zero();
        let m = scene.material;
        let amb = scene.ia.map(|c| quantize(m.ka * c, f.accum, ri));
        let kd_ii = scene.ii.map(|c| quantize(m.kd * c, f.color, ri));
        let ks_ii = scene.ii.map(|c| quantize(m.ks * c, f.color, ri));
        let accum_255 = quantize(255.0, f.accum, Rounding::HalfEven);
        let ks_ii_max_raw = ks_ii.iter().copied().max().unwrap_or(0);
        let spec_zero_below = skip_threshold(dp, ks_ii_max_raw);
        let skip_below = func.specular_skip.then_some(spec_zero_below);
        let ii_max = scene.ii.iter().cloned().fold(0.0, f64::max);
        let sens = ii_max * (m.kd + m.n as f64 * m.ks);
        let eps = if sens > 0.0 {
            func.znorm.target_lsb / sens
        } else {
            1.0
        };
        // Floor, so that the stopping test is never looser than ε.
        let two_eps = quantize(2.0 * eps, f.znorm_z, Rounding::Truncate);
        let q = |x: f64| quantize(x, f.dot, ri);
        Frame {
            func: func.clone(),
            l: quantize3(l, f.normal, ri),
            h: quantize3(h, f.normal, ri),
            amb,
            kd_ii,
            ks_ii,
            n: m.n,
            model: m.specular,
            skip_below,
            spec_zero_below,
            accum_255,
            znorm_two_eps: two_eps,
            znorm_eps: eps,
            fallback_cos: q(func.znorm.fallback_cos),
            mu: q(func.classifier.mu),
            q: q(func.classifier.q),
            rho: q(func.classifier.rho),
            ks_ii_max: scene.ii.iter().cloned().fold(0.0, f64::max) * m.ks,
        }
    }
}

/// The largest pow input x such that `round(ks_ii_max · pow(x'))` is 0 for every x' ≤ x,
/// found with a copy of the configured pow unit (so nothing is counted).
///
/// Binary search is exact because the predicate "the specular product is non-zero at x" is
/// monotone in x: `spec_product` is a monotone rounding of `ks_ii_max · p` with
/// `ks_ii_max ≥ 0`, and every pow unit is monotone non-decreasing on [0, 1]:
/// - exact: x ↦ x^n is non-decreasing for x ≥ 0 and correct rounding is monotone;
/// - square-and-multiply: each step rounds (monotonically) a product of non-negative values
///   that are themselves non-decreasing functions of x, so by induction every intermediate,
///   and the final rounding into the output, is non-decreasing in x;
/// - table: the entries are correctly rounded values of a non-decreasing function, hence
///   non-decreasing, and linear interpolation `e_i·2^s + (e_(i+1) − e_i)·rem` with
///   `e_(i+1) ≥ e_i` grows with `rem` and meets `e_(i+1)·2^s` at the next entry; the final
///   rounding is monotone.
///
/// `pow_units_are_monotone` checks this exhaustively for the default formats.
fn skip_threshold(dp: &Datapath, ks_ii_max: i64) -> i64 {
    let one = dp.pow_one();
    if ks_ii_max == 0 {
        return one;
    }
    let mut pow = dp.pow.clone();
    let mut nonzero = |x: i64| dp.spec_product(ks_ii_max, pow.pow(x)) != 0;
    // Invariant: every x ≤ lo gives zero (lo = −1: none known), hi gives non-zero
    // (hi = one + 1: none known).
    let (mut lo, mut hi) = (-1i64, one + 1);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if nonzero(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// The linear scan that [`skip_threshold`]'s binary search replaces (tests).
#[cfg(test)]
fn skip_threshold_scan(dp: &Datapath, ks_ii_max: i64) -> i64 {
    let mut pow = dp.pow.clone();
    let one = dp.pow_one();
    let mut last_zero = -1i64;
    if ks_ii_max == 0 {
        last_zero = one;
    } else {
        for x in 0..=one {
            let p = pow.pow(x);
            if dp.spec_product(ks_ii_max, p) != 0 {
                break;
            }
            last_zero = x;
        }
    }
    last_zero
}

/// Builds the pow unit that the functional section names for exponent `n`.
pub fn build_pow(func: &Functional, n: u32) -> PowUnit {
    PowUnit::new(func, n, func.pow)
}

/// Whether a pow configuration is the table unit (reports).
pub fn is_table(p: PowConfig) -> bool {
    matches!(p, PowConfig::Table { .. })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn units(n: u32) -> Vec<(String, Datapath)> {
        let base = Functional::default();
        [
            PowConfig::Exact,
            PowConfig::SquareMultiply,
            PowConfig::Table { table_bits: 8 },
            PowConfig::Table { table_bits: 12 },
        ]
        .into_iter()
        .map(|p| {
            let mut f = base.clone();
            f.pow = p;
            (format!("{p:?} n={n}"), Datapath::new(&f, n))
        })
        .collect()
    }

    #[test]
    fn pow_units_are_monotone() {
        // Every input of the default pow input format u1.16 in [0, 1], every pow kind.
        for n in [1, 2, 7, 40, 100, 1000] {
            for (name, dp) in units(n) {
                let mut pow = dp.pow.clone();
                let mut last = pow.pow(0);
                for x in 1..=dp.pow_one() {
                    let p = pow.pow(x);
                    assert!(
                        p >= last,
                        "{name}: pow({x}) = {p} < pow({}) = {last}",
                        x - 1
                    );
                    last = p;
                }
            }
        }
    }

    #[test]
    fn binary_search_threshold_equals_the_scan() {
        for n in [1, 2, 7, 40, 100, 1000] {
            for (name, dp) in units(n) {
                for ks in [0, 1, 2, 3, 17, 200, 1 << 8, 100 << 8, (255 << 8) + 255] {
                    assert_eq!(
                        skip_threshold(&dp, ks),
                        skip_threshold_scan(&dp, ks),
                        "{name} ks={ks}"
                    );
                }
            }
        }
    }
}
