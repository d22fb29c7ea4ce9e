//! Triangle geometry on the snapped sub-pixel grid: the definitions `shade`, `raster` and
//! `device` share, so that none of them reaches into another for them.
//!
//! Vertices are integers on a grid of `bits` fraction bits, ordered so that
//! [`area2`] `> 0` (screen y grows downward); pixel `(px, py)` has its centre at
//! `((px<<bits) + ½·2^bits, (py<<bits) + ½·2^bits)`. A centre exactly on an edge belongs to the
//! triangle only if the edge is top or left ([`is_top_left`]), so a closed mesh is covered
//! exactly once (`raster::coverage` states the rule in full and tests it).

/// True when the edge with direction `(dx, dy)` owns the pixel centres on its line: a top edge
/// (horizontal, interior below) or a left edge (interior to its right). Written without
/// branches, since the device's edge walker evaluates it per edge.
#[inline(always)]
pub fn is_top_left(dx: i64, dy: i64) -> bool {
    (dy < 0) | ((dy == 0) & (dx > 0))
}

/// Twice the signed area of a triangle in sub-pixel units squared (positive when the
/// vertices run clockwise on screen, i.e. front-facing here).
#[inline]
pub fn area2(v: &[(i64, i64); 3]) -> i64 {
    (v[1].0 - v[0].0) * (v[2].1 - v[0].1) - (v[2].0 - v[0].0) * (v[1].1 - v[0].1)
}

/// `(floor(n / d), n mod d)` for `d > 0`, one unsigned division.
///
/// For `n < 0`, `!n = −n − 1 ≥ 0` and `floor(n / d) = !floor(!n / d)`, with remainder
/// `d − 1 − (!n mod d)`: the dividend is never negative, so the compiler's 32-bit division
/// path (taken when both operands fit 32 bits) does not hinge on the dividend's sign, which
/// follows no pattern a predictor could learn (docs/performance.md).
#[inline(always)]
pub fn floor_div_rem(n: i64, d: i64) -> (i64, i64) {
    debug_assert!(d > 0);
    // `d > 0` already: the clamp (no change) lets the compiler drop the check for a zero
    // divisor.
    let d = d.max(1);
    let s = n >> 63;
    let (t, du) = ((n ^ s) as u64, d as u64);
    let (q, r) = ((t / du) as i64, (t % du) as i64);
    (q ^ s, (r ^ s) + (d & s))
}

/// `floor(n / d)` for `d > 0`.
#[inline(always)]
pub fn floor_div(n: i64, d: i64) -> i64 {
    floor_div_rem(n, d).0
}

/// Pixel bounding box of a triangle clipped to the `w × h` viewport: the pixels whose centres
/// lie in the vertices' box, as `(x_lo, x_hi, y_lo, y_hi)`, inclusive; empty when lo > hi.
pub fn pixel_bounds(v: &[(i64, i64); 3], bits: u32, w: u32, h: u32) -> (i64, i64, i64, i64) {
    let one = 1i64 << bits;
    let half = one >> 1;
    let (min_y, max_y) = (
        v[0].1.min(v[1].1).min(v[2].1),
        v[0].1.max(v[1].1).max(v[2].1),
    );
    let (min_x, max_x) = (
        v[0].0.min(v[1].0).min(v[2].0),
        v[0].0.max(v[1].0).max(v[2].0),
    );
    // Floor division by 2^bits is the arithmetic shift; centre = p·one + half.
    let y0 = ((min_y - half + one - 1) >> bits).max(0);
    let y1 = ((max_y - half) >> bits).min(h as i64 - 1);
    let x0 = ((min_x - half + one - 1) >> bits).max(0);
    let x1 = ((max_x - half) >> bits).min(w as i64 - 1);
    (x0, x1, y0, y1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::SplitMix64;

    #[test]
    fn floor_div_rem_is_euclid_for_positive_divisors() {
        let mut r = SplitMix64(0x6e0);
        for _ in 0..100_000 {
            let n = r.range(-(1 << 40), 1 << 40);
            let bits = r.range(1, 40);
            let d = r.range(1, 1 << bits);
            assert_eq!(
                floor_div_rem(n, d),
                (n.div_euclid(d), n.rem_euclid(d)),
                "{n} / {d}"
            );
        }
        for n in [i64::MIN + 1, -1, 0, 1, i64::MAX] {
            assert_eq!(floor_div(n, 7), n.div_euclid(7));
        }
    }

    #[test]
    fn top_left_is_the_branching_rule() {
        for dx in -2..=2 {
            for dy in -2..=2 {
                assert_eq!(is_top_left(dx, dy), dy < 0 || (dy == 0 && dx > 0));
            }
        }
    }
}
