//! Per-frame constants of the fixed-point pipeline: the light and half vectors, the material
//! products, the specular-skip threshold and the z-recurrence's ε, quantised once per frame.

use glam::DVec3;

use crate::fixed::{Format, Rounding};
use crate::hw::{Functional, PowConfig};
use crate::scene::{Scene, SpecularModel};

use super::datapath::{Datapath, PowUnit};

/// Quantises an f64 into a format with the given rounding, saturating.
pub fn quantize(x: f64, f: Format, r: Rounding) -> i64 {
    f.from_f64(x, r).0
}

/// Quantises a vector component-wise.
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
/// found by scanning upward with a copy of the configured pow unit (so nothing is counted).
fn skip_threshold(dp: &Datapath, ks_ii_max: i64) -> i64 {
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
