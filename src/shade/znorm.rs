//! The z-recurrence (M3): adaptive normalisation of a span's normals by half-angle bisection.
//!
//! For a span of covered pixels `xl..=xr` (`len = xr − xl`), the end normals are normalised
//! exactly; with `c = Na·Nb` (dot unit):
//!
//! - `z_1 = sqrt(2 + 2c)`, `z_(k+1) = sqrt(2 + z_k)` (sqrt unit, u3.Fz → znorm_z);
//! - stop at the smallest `k ≥ 0` with `2 − z_(k+1) ≤ 2ε` (i.e. `d_(k+1) ≤ ε`);
//! - spans of one or two pixels need no plan: both are span ends;
//! - fall back to exact per-pixel normalisation when `c < fallback_cos` (ψ → π, z_1 → 0) or
//!   when `k` would exceed `ceil(log2(len))` (pieces shorter than a pixel);
//! - level-k nodes sit at span parameter `t = j/2^k`: `N = (N_left + N_right)·(1/z_k)`
//!   (recip unit once per level, then the node multiplier);
//! - a pixel at offset `p` lies in piece `j = floor(p·2^k / len)` at
//!   `u = floor((p·2^k − j·len)·2^U / len)` (U = znorm_u fraction bits, always truncated so
//!   that `u < 1` and a DDA reproduces it); its normal is `N_j + round((N_(j+1) − N_j)·u)`,
//!   or `N_j` itself when the remainder is zero. No per-pixel square root.
//!
//! The reference evaluates these per span; the device's normaliser schedules the same level,
//! node and lerp steps over cycles.

use crate::fixed::round::requantize;
use crate::fixed::OverflowError;

use super::datapath::Datapath;
use super::frame::Frame;

/// Deepest recursion (spans up to 2^15 pixels).
pub const MAX_LEVELS: usize = 15;

/// Why a span is normalised exactly instead of by the recurrence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// A span of one or two pixels: every pixel is a span end, already exact.
    EndsOnly,
    /// cos ψ below `fallback_cos`: the end normals are nearly antiparallel.
    Antiparallel,
    /// ε not reached within ceil(log2(len)) levels.
    DepthLimit,
}

/// The recurrence's plan for one span (the default: no levels, no fallback, no reciprocals).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ZPlan {
    /// Levels of bisection (0: plain lerp between the ends).
    pub levels: u32,
    /// Set when the span is normalised exactly instead.
    pub fallback: Option<Fallback>,
    /// `recips[k]` = 1/z_k for k in 1..=levels (znorm_recip format).
    pub recips: [i64; MAX_LEVELS + 1],
}

/// ceil(log2(len)) for len ≥ 1.
#[inline]
pub fn max_levels(len: u32) -> u32 {
    (32 - (len.max(1) - 1).leading_zeros()).min(MAX_LEVELS as u32)
}

/// z_1 = sqrt(2 + 2c): one level-unit step.
pub fn z_first(dp: &mut Datapath, c: i64) -> Result<i64, OverflowError> {
    let fd = dp.func.formats.dot.frac();
    let v = (2i128 << fd) + 2 * c as i128;
    z_sqrt(dp, v.max(0), fd)
}

/// z_(k+1) = sqrt(2 + z_k): one level-unit step.
pub fn z_next(dp: &mut Datapath, z: i64) -> Result<i64, OverflowError> {
    let fz = dp.func.formats.znorm_z.frac();
    z_sqrt(dp, (2i128 << fz) + z as i128, fz)
}

fn z_sqrt(dp: &mut Datapath, v: i128, from: u32) -> Result<i64, OverflowError> {
    let zin = dp.zsqrt.in_format();
    let (arg, ev) = requantize(
        "znorm_arg",
        v,
        from,
        zin,
        dp.func.rounding.normalize,
        dp.func.overflow,
    )?;
    dp.convert.record(ev);
    dp.roots += 1;
    dp.zsqrt.sqrt(arg)
}

/// The stopping test `2 − z ≤ 2ε`.
#[inline]
pub fn reached(fr: &Frame, z: i64) -> bool {
    let two = 2i64 << fr.func.formats.znorm_z.frac();
    two - z <= fr.znorm_two_eps
}

/// Plans a span of `len` intervals between exact unit end normals `na`, `nb`.
pub fn plan(
    dp: &mut Datapath,
    fr: &Frame,
    na: [i64; 3],
    nb: [i64; 3],
    len: u32,
) -> Result<ZPlan, OverflowError> {
    let mut p = ZPlan {
        levels: 0,
        fallback: None,
        recips: [0; MAX_LEVELS + 1],
    };
    if len <= 1 {
        p.fallback = Some(Fallback::EndsOnly);
        return Ok(p);
    }
    let c = dp.dot.dot(na, nb)?;
    if c < fr.fallback_cos {
        p.fallback = Some(Fallback::Antiparallel);
        return Ok(p);
    }
    let kmax = max_levels(len);
    let mut z = z_first(dp, c)?;
    let mut k = 0u32;
    while !reached(fr, z) {
        if k == kmax {
            p.fallback = Some(Fallback::DepthLimit);
            return Ok(p);
        }
        k += 1;
        p.recips[k as usize] = dp.zrecip.recip(z)?;
        z = z_next(dp, z)?;
    }
    p.levels = k;
    Ok(p)
}

/// One node: `(l + r)·w` into the normal format (node multiplier).
#[inline]
pub fn node(
    dp: &mut Datapath,
    l: [i64; 3],
    r: [i64; 3],
    w: i64,
) -> Result<[i64; 3], OverflowError> {
    Ok([
        dp.znode.mul(l[0] + r[0], w)?,
        dp.znode.mul(l[1] + r[1], w)?,
        dp.znode.mul(l[2] + r[2], w)?,
    ])
}

/// Fills `nodes[0..=2^levels]` (index = position at the finest level) from the ends, level by
/// level, coarse to fine.
pub fn all_nodes(
    dp: &mut Datapath,
    plan: &ZPlan,
    na: [i64; 3],
    nb: [i64; 3],
    nodes: &mut Vec<[i64; 3]>,
) -> Result<(), OverflowError> {
    let k = plan.levels;
    let n = 1usize << k;
    nodes.clear();
    nodes.resize(n + 1, [0; 3]);
    nodes[0] = na;
    nodes[n] = nb;
    for level in 1..=k {
        let step = 1usize << (k - level);
        let w = plan.recips[level as usize];
        let mut pos = step;
        while pos < n {
            nodes[pos] = node(dp, nodes[pos - step], nodes[pos + step], w)?;
            pos += 2 * step;
        }
    }
    Ok(())
}

/// Piece index and in-piece parameter of the pixel at offset `p` (0..=len):
/// `(j, rem, u)`; `rem == 0` means the pixel sits exactly on node `j`.
#[inline]
pub fn param(p: u32, len: u32, levels: u32, u_bits: u32) -> (u32, u64, i64) {
    let num = (p as u64) << levels;
    let j = num / len as u64;
    let rem = num - j * len as u64;
    let u = ((rem << u_bits) / len as u64) as i64;
    (j as u32, rem, u)
}

/// The nodes of one level (spacing `step`, a power of two below `n = 2^levels`) that pixels
/// in pieces `j0..=j1` (finest-level positions, `j0 ≤ j1 ≤ n`) need, ancestors included:
/// the odd multiples of `step` in `first..=last` (none when `first > last`).
///
/// A node's parents are the interval ends around it (`pos ± lowbit(pos)`), so the closure of
/// `j0..=j1` is that range plus `j0` rounded down and `j1` rounded up to every power of two,
/// ends 0 and `n` excluded; at one level that is every odd multiple of `step` between
/// `j0` rounded down and `j1` rounded up to a multiple of `step`.
#[inline]
pub fn needed_nodes(j0: usize, j1: usize, step: usize, n: usize) -> (usize, usize) {
    let lo = j0 & !(step - 1);
    let hi = ((j1 + step - 1) & !(step - 1)).min(n - 1);
    let first = if (lo / step) & 1 == 1 { lo } else { lo + step };
    (first, hi)
}

/// The pixel's normal inside piece (nl, nr) at parameter u: `nl + round((nr − nl)·u)`.
#[inline]
pub fn lerp(
    dp: &mut Datapath,
    nl: [i64; 3],
    nr: [i64; 3],
    u: i64,
) -> Result<[i64; 3], OverflowError> {
    let mut out = [0i64; 3];
    for c in 0..3 {
        let d = dp.zlerp.mul(nr[c] - nl[c], u)?;
        out[c] = dp.zadd.add(nl[c], d)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_levels_is_ceil_log2() {
        assert_eq!(max_levels(1), 0);
        assert_eq!(max_levels(2), 1);
        assert_eq!(max_levels(3), 2);
        assert_eq!(max_levels(4), 2);
        assert_eq!(max_levels(5), 3);
        assert_eq!(max_levels(8192), 13);
    }

    #[test]
    fn needed_nodes_is_the_ancestor_closure() {
        fn need(mark: &mut [bool], pos: usize, n: usize) {
            if pos == 0 || pos == n || mark[pos] {
                return;
            }
            mark[pos] = true;
            let step = 1usize << pos.trailing_zeros();
            need(mark, pos - step, n);
            need(mark, pos + step, n);
        }
        for k in 1..=7u32 {
            let n = 1usize << k;
            for j0 in 0..=n {
                for j1 in j0..=n {
                    let mut mark = vec![false; n + 1];
                    for pos in j0..=j1 {
                        need(&mut mark, pos, n);
                    }
                    let mut got = vec![false; n + 1];
                    for level in 1..=k {
                        let step = 1usize << (k - level);
                        let (first, last) = needed_nodes(j0, j1, step, n);
                        let mut pos = first;
                        while pos <= last {
                            assert_eq!((pos / step) % 2, 1);
                            got[pos] = true;
                            pos += 2 * step;
                        }
                    }
                    assert_eq!(got, mark, "n={n} j0={j0} j1={j1}");
                }
            }
        }
    }

    #[test]
    fn param_walks_pieces_in_order() {
        let (len, k) = (10u32, 2u32);
        let mut last = (0u32, 0i64);
        for p in 0..=len {
            let (j, rem, u) = param(p, len, k, 16);
            assert!(u < 1 << 16);
            assert!((j, u) >= last || p == 0);
            if rem == 0 {
                assert_eq!(u, 0);
            }
            last = (j, u);
        }
        assert_eq!(param(len, len, k, 16).0, 4);
    }
}
