//! Coverage of a snapped triangle under the top-left fill rule, solved per row.
//!
//! Vertices are integers on a sub-pixel grid of `sub_bits` fraction bits, ordered so that
//! `area2 = (x1−x0)(y2−y0) − (x2−x0)(y1−y0) > 0` (screen y grows downward). Pixel `(px, py)`
//! has its centre at `((px<<S) + ½·2^S, (py<<S) + ½·2^S)`, which is an integer for `S ≥ 1`.
//!
//! For the edge `a→b` the edge function is `E(p) = (b.x−a.x)(p.y−a.y) − (b.y−a.y)(p.x−a.x)`;
//! the interior has `E > 0` on all three edges. A centre exactly on an edge is covered only if
//! the edge is *top* (horizontal, interior below) or *left* (interior to its right): with
//! `d = b − a`, that is `d.y < 0 || (d.y == 0 && d.x > 0)`. A shared edge appears with opposite
//! directions in its two triangles, so exactly one of them owns the centres on it: a closed mesh
//! is covered once, and the four midline sub-triangles (same lines, same directions on the
//! parent's edges; opposite directions on the midlines) cover exactly the parent's pixels.
//!
//! This is the definition every renderer shares; the device's incremental edge walker is a
//! different algorithm that must reproduce it (tested).

pub use crate::geom::{area2, is_top_left};
use crate::geom::{floor_div as div_floor, pixel_bounds};

/// Calls `row(y, x_begin, x_end)` for every row with covered pixels, `x_end` exclusive, rows
/// top to bottom, clipped to the `width × height` viewport.
///
/// Requires `area2(v) > 0` and `sub_bits ≥ 1`; coordinates up to ±2^28 keep every product
/// inside `i64`.
pub fn for_each_span(
    v: &[(i64, i64); 3],
    sub_bits: u32,
    width: u32,
    height: u32,
    mut row: impl FnMut(u32, u32, u32),
) {
    debug_assert!(area2(v) > 0 && sub_bits >= 1);
    let one = 1i64 << sub_bits;
    let half = one >> 1;
    let (px_lo, px_hi, py0, py1) = pixel_bounds(v, sub_bits, width, height);
    if py0 > py1 || px_lo > px_hi {
        return;
    }
    // Each edge: E(px) = c + k·px at a fixed row, with bias −1 for non-top-left edges so that
    // "covered" is E + bias ≥ 0 everywhere.
    let edges = [(0usize, 1usize), (1, 2), (2, 0)];
    for py in py0..=py1 {
        let cy = py * one + half;
        let mut lo = px_lo;
        let mut hi = px_hi; // inclusive
        for &(ia, ib) in &edges {
            let (ax, ay) = v[ia];
            let (bx, by) = v[ib];
            let (dx, dy) = (bx - ax, by - ay);
            let bias = if is_top_left(dx, dy) { 0 } else { -1 };
            // E(px) = dx·(cy−ay) − dy·(px·one + half − ax) = c + k·px
            let k = -dy * one;
            let c = dx * (cy - ay) - dy * (half - ax) + bias;
            if k == 0 {
                if c < 0 {
                    lo = 1;
                    hi = 0;
                }
            } else if k > 0 {
                // c + k·px ≥ 0  ⇔  px ≥ ceil(−c / k)
                lo = lo.max(div_floor(-c + k - 1, k));
            } else {
                // c + k·px ≥ 0  ⇔  px ≤ floor(c / −k)
                hi = hi.min(div_floor(c, -k));
            }
        }
        if lo <= hi {
            row(py as u32, lo as u32, (hi + 1) as u32);
        }
    }
}

/// Whether the centre of pixel `(px, py)` is covered; the per-pixel statement of the same rule,
/// used by tests as an oracle for [`for_each_span`].
pub fn covers(v: &[(i64, i64); 3], sub_bits: u32, px: i64, py: i64) -> bool {
    let one = 1i64 << sub_bits;
    let (cx, cy) = (px * one + (one >> 1), py * one + (one >> 1));
    [(0usize, 1usize), (1, 2), (2, 0)].iter().all(|&(ia, ib)| {
        let (ax, ay) = v[ia];
        let (bx, by) = v[ib];
        let (dx, dy) = (bx - ax, by - ay);
        let e = dx * (cy - ay) - dy * (cx - ax);
        e > 0 || (e == 0 && is_top_left(dx, dy))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(s: &mut u64) -> u64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *s >> 33
    }

    #[test]
    fn spans_equal_per_pixel_rule_on_random_triangles() {
        let mut s = 7u64;
        let (w, h, sb) = (40u32, 30u32, 4u32);
        for _ in 0..3000 {
            let mut v = [(0i64, 0i64); 3];
            for p in v.iter_mut() {
                *p = (
                    (lcg(&mut s) % (60 << sb)) as i64 - (10 << sb),
                    (lcg(&mut s) % (50 << sb)) as i64 - (10 << sb),
                );
            }
            if area2(&v) == 0 {
                continue;
            }
            if area2(&v) < 0 {
                v.swap(1, 2);
            }
            let mut got = vec![false; (w * h) as usize];
            for_each_span(&v, sb, w, h, |y, x0, x1| {
                for x in x0..x1 {
                    got[(y * w + x) as usize] = true;
                }
            });
            for y in 0..h {
                for x in 0..w {
                    assert_eq!(
                        got[(y * w + x) as usize],
                        covers(&v, sb, x as i64, y as i64),
                        "triangle {v:?} pixel ({x},{y})"
                    );
                }
            }
        }
    }

    #[test]
    fn shared_edges_are_owned_once() {
        // A grid of quads split into triangles with jittered shared vertices: every pixel
        // centre is covered exactly once.
        let (w, h, sb) = (64u32, 64u32, 4u32);
        let n = 8i64;
        let mut s = 99u64;
        let mut grid = vec![(0i64, 0i64); ((n + 1) * (n + 1)) as usize];
        for j in 0..=n {
            for i in 0..=n {
                let jit = |s: &mut u64, edge: bool| {
                    if edge {
                        0
                    } else {
                        (lcg(s) % 64) as i64 - 32
                    }
                };
                let ex = i == 0 || i == n;
                let ey = j == 0 || j == n;
                grid[(j * (n + 1) + i) as usize] = (
                    i * (8 << sb) + jit(&mut s, ex),
                    j * (8 << sb) + jit(&mut s, ey),
                );
            }
        }
        let mut hits = vec![0u8; (w * h) as usize];
        for j in 0..n {
            for i in 0..n {
                let g = |a: i64, b: i64| grid[(b * (n + 1) + a) as usize];
                for mut t in [
                    [g(i, j), g(i + 1, j), g(i + 1, j + 1)],
                    [g(i, j), g(i + 1, j + 1), g(i, j + 1)],
                ] {
                    if area2(&t) < 0 {
                        t.swap(1, 2);
                    }
                    for_each_span(&t, sb, w, h, |y, x0, x1| {
                        for x in x0..x1 {
                            hits[(y * w + x) as usize] += 1;
                        }
                    });
                }
            }
        }
        assert!(hits.iter().all(|&c| c == 1), "every pixel exactly once");
    }
}
