//! Triangle setup: the plane equation of an attribute in the direct form of SPEC §5,
//!
//! `A(x, y) = A0 + gx·(x − ax) + gy·(y − ay)`  (units: the attribute's LSB · 2^−G),
//!
//! where `(ax, ay)` is the anchor pixel (the pixel holding vertex 0), `A0` the plane's value at
//! the anchor's centre and `gx`, `gy` its change per pixel, each rounded once here (setup
//! rounding) with G = `gradient_extra_bits` extra fraction bits. Products and sums at a pixel
//! are exact; the consumer rounds once at the end.

use crate::fixed::round::div_round;
use crate::fixed::{Counters, Rounding};

/// Largest plane register value: A0, gx and gy are 64-bit signed registers.
pub const PLANE_MAX: i64 = i64::MAX;

/// Snapped triangle geometry shared by every attribute's plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TriGeom {
    /// Vertices in sub-pixel units, `area2 > 0`.
    pub v: [(i64, i64); 3],
    /// Sub-pixel fraction bits.
    pub sub_bits: u32,
    /// Twice the area, sub-pixel units squared.
    pub area2: i64,
    /// The anchor pixel: the pixel holding vertex 0.
    pub anchor: (i64, i64),
}

impl TriGeom {
    /// Geometry of a snapped triangle (caller guarantees `area2 > 0`).
    pub fn new(v: [(i64, i64); 3], sub_bits: u32) -> TriGeom {
        let area2 = crate::geom::area2(&v);
        let anchor = (v[0].0 >> sub_bits, v[0].1 >> sub_bits);
        TriGeom {
            v,
            sub_bits,
            area2,
            anchor,
        }
    }
}

/// [`div_round`] through an i64 division where numerator and (positive) divisor fit 62 bits:
/// the same quotient and event (floor quotient, remainder in [0, d), the same tie rules).
#[inline]
fn div_round_i64(n: i128, d: i128, r: Rounding) -> (i128, bool) {
    const LIM: i128 = 1 << 62;
    if !(1..LIM).contains(&d) || !(-LIM..LIM).contains(&n) {
        return div_round(n, d, r);
    }
    let (n, d) = (n as i64, d as i64);
    let q = n.div_euclid(d);
    let rem = n.rem_euclid(d);
    // rem < d < 2^62: 2·rem fits.
    let twice = 2 * rem;
    let up = match r {
        Rounding::Truncate => false,
        Rounding::HalfUp => twice >= d,
        Rounding::HalfEven => twice > d || (twice == d && q & 1 != 0),
    };
    ((q + up as i64) as i128, rem != 0)
}

/// One attribute's plane; values are raw attribute LSBs · 2^−G.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Plane {
    /// Value at the anchor pixel's centre.
    pub a0: i64,
    /// Change per pixel in x.
    pub gx: i64,
    /// Change per pixel in y.
    pub gy: i64,
}

impl Plane {
    /// Sets up the plane through the three vertex values `a` (raw, any format) with `g` extra
    /// fraction bits: `gx = round(numx·2^(S+G)/D)`, `gy = round(numy·2^(S+G)/D)`,
    /// `A0 = round((a0·D + numx·(cx−x0) + numy·(cy−y0))·2^G/D)`, where
    /// `numx = (a1−a0)(y2−y0) − (a2−a0)(y1−y0)`, `numy = (a2−a0)(x1−x0) − (a1−a0)(x2−x0)`,
    /// `D = area2` and `(cx, cy)` the anchor centre in sub-pixel units.
    pub fn setup(t: &TriGeom, a: [i64; 3], g: u32, r: Rounding, c: &mut Counters) -> Plane {
        let [(x0, y0), (x1, y1), (x2, y2)] = t.v;
        let (da1, da2) = ((a[1] - a[0]) as i128, (a[2] - a[0]) as i128);
        let numx = da1 * (y2 - y0) as i128 - da2 * (y1 - y0) as i128;
        let numy = da2 * (x1 - x0) as i128 - da1 * (x2 - x0) as i128;
        let d = t.area2 as i128;
        let s = t.sub_bits;
        let half = 1i64 << (s - 1);
        let cx = (t.anchor.0 << s) + half;
        let cy = (t.anchor.1 << s) + half;
        // Plane registers are 64-bit signed (PLANE_MAX): a quotient beyond them (a needle
        // triangle under extreme sub-pixel, guard-band and gradient widths) saturates and is
        // counted, never wraps.
        let mut div = |n: i128| {
            let (q, inexact) = div_round_i64(n, d, r);
            c.ops += 1;
            c.inexact += inexact as u64;
            if q > PLANE_MAX as i128 || q < -(PLANE_MAX as i128) - 1 {
                c.saturations += 1;
                q.clamp(-(PLANE_MAX as i128) - 1, PLANE_MAX as i128)
            } else {
                q
            }
        };
        let gx = div(numx << (s + g));
        let gy = div(numy << (s + g));
        let a0 = div((a[0] as i128 * d + numx * (cx - x0) as i128 + numy * (cy - y0) as i128) << g);
        Plane {
            a0: a0 as i64,
            gx: gx as i64,
            gy: gy as i64,
        }
    }

    /// A flat plane holding `a` (raw) everywhere, G extra bits.
    pub fn constant(a: i64, g: u32) -> Plane {
        Plane {
            a0: a << g,
            gx: 0,
            gy: 0,
        }
    }

    /// The exact wide value at pixel `(x, y)` (direct form).
    #[inline]
    pub fn eval(&self, anchor: (i64, i64), x: i64, y: i64) -> i128 {
        self.a0 as i128
            + self.gx as i128 * (x - anchor.0) as i128
            + self.gy as i128 * (y - anchor.1) as i128
    }

    /// True when every value over pixels with |x − ax| ≤ dx and |y − ay| ≤ dy fits an i64 with
    /// a bit to spare, so [`Plane::eval_i64`] is exact there (the per-triangle fast path).
    pub fn fits_i64(&self, dx: i64, dy: i64) -> bool {
        let m = self.a0.unsigned_abs() as u128
            + self.gx.unsigned_abs() as u128 * dx.unsigned_abs() as u128
            + self.gy.unsigned_abs() as u128 * dy.unsigned_abs() as u128;
        m < (1u128 << 62)
    }

    /// [`Plane::eval`] in i64, valid where [`Plane::fits_i64`] holds.
    #[inline]
    pub fn eval_i64(&self, anchor: (i64, i64), x: i64, y: i64) -> i64 {
        self.a0 + self.gx * (x - anchor.0) + self.gy * (y - anchor.1)
    }
}

/// The tie rules of [`div_round`] as one comparison: a floor quotient `q` with remainder `rem`
/// in [0, d) rounds up iff `2·rem + k + (q & odd) > d`, with `(k, odd)` = (−2^62, 0) for
/// Truncate (never), (1, 0) for HalfUp (`2·rem ≥ d`) and (0, 1) for HalfEven (`2·rem > d`,
/// or a tie from an odd `q`). d < 2^62 keeps the sum in range.
fn round_consts(r: Rounding) -> (i64, i64) {
    match r {
        Rounding::Truncate => (-(1 << 62), 0),
        Rounding::HalfUp => (1, 0),
        Rounding::HalfEven => (0, 1),
    }
}

/// [`Plane::setup`]'s geometry for one triangle, shared by all its attribute planes, with the
/// bit budget of an i64 fast path: where the attribute deltas are short enough that every
/// numerator fits an i64 (checked once per plane), the three divisions are single i64
/// divisions and A0's is split exactly as `a0·2^G + round((numx·ex + numy·ey)·2^G / D)`
/// (the `a0·D·2^G` part divides exactly); otherwise [`Plane::setup`] runs.
#[derive(Debug, Clone, Copy)]
pub struct PlaneSetup {
    geom: TriGeom,
    g: u32,
    r: Rounding,
    /// `(x1−x0, x2−x0, y1−y0, y2−y0)`.
    dv: [i64; 4],
    /// Anchor centre minus vertex 0, |·| ≤ 2^(S−1).
    ex: i64,
    /// See `ex`.
    ey: i64,
    /// Largest bit length of the attribute deltas the fast path takes (negative: none).
    max_abits: i32,
    /// Largest bit length of a0 it takes: the checked path's i128 `a0·D·2^G` must not wrap.
    max_a0bits: i32,
    /// The rounding as [`round_consts`].
    rk: i64,
    /// See `rk`.
    odd: i64,
}

impl PlaneSetup {
    /// The shared constants of `t`'s planes with `g` extra bits and setup rounding `r`.
    pub fn new(t: &TriGeom, g: u32, r: Rounding) -> PlaneSetup {
        let [(x0, y0), (x1, y1), (x2, y2)] = t.v;
        let s = t.sub_bits;
        // Deltas of coordinates inside the guard band never wrap; wrapping keeps this total
        // for any input (such a triangle fails the budget below and takes the checked path).
        let dv = [
            x1.wrapping_sub(x0),
            x2.wrapping_sub(x0),
            y1.wrapping_sub(y0),
            y2.wrapping_sub(y0),
        ];
        let geo_ok = (1..=30).contains(&s)
            && (1..1i64 << 62).contains(&t.area2)
            && dv.iter().all(|v| v.unsigned_abs() < 1 << 40)
            && t.anchor == (x0 >> s, y0 >> s);
        let (ex, ey, max_abits, max_a0bits) = if geo_ok {
            // cx − x0 with cx = (x0 >> S << S) + half: half minus x0's sub-pixel bits.
            let (half, mask) = (1i64 << (s - 1), (1i64 << s) - 1);
            let ex = half - (x0 & mask);
            let ey = half - (y0 & mask);
            let m = dv.iter().fold(0u64, |m, v| m | v.unsigned_abs());
            let bg = 64 - m.leading_zeros() as i32;
            // |numx|, |numy| < 2^(ba+bg+1); numx·2^(S+G) and (numx·ex + numy·ey)·2^G (|ex|,
            // |ey| ≤ 2^(S−1)) are then below 2^(ba+bg+1+S+G) ≤ 2^62.
            // |a0·D·2^G| < 2^(bits(a0) + bits(D) + G) ≤ 2^125, plus the 2^62 bound above.
            let bd = 64 - t.area2.leading_zeros() as i32;
            (ex, ey, 61 - bg - s as i32 - g as i32, 125 - bd - g as i32)
        } else {
            (0, 0, -1, -1)
        };
        PlaneSetup {
            geom: *t,
            g,
            r,
            dv,
            ex,
            ey,
            max_abits,
            max_a0bits,
            rk: round_consts(r).0,
            odd: round_consts(r).1,
        }
    }

    /// The plane through the vertex values `a`: exactly [`Plane::setup`]'s planes and counts.
    #[inline]
    pub fn plane(&self, a: [i64; 3], c: &mut Counters) -> Plane {
        match self.plane_try(a, c) {
            Some(p) => p,
            None => Plane::setup(&self.geom, a, self.g, self.r, c),
        }
    }

    /// The i64 path: `Some` (counted into `c`) where the deltas of `a` fit the budget,
    /// `None` with nothing counted otherwise.
    #[inline]
    pub fn plane_try(&self, a: [i64; 3], c: &mut Counters) -> Option<Plane> {
        let da1 = a[1].checked_sub(a[0])?;
        let da2 = a[2].checked_sub(a[0])?;
        let ba = 64 - (da1.unsigned_abs() | da2.unsigned_abs()).leading_zeros() as i32;
        let b0 = 64 - a[0].unsigned_abs().leading_zeros() as i32;
        if ba > self.max_abits || b0 > self.max_a0bits {
            return None;
        }
        let [dx1, dx2, dy1, dy2] = self.dv;
        let numx = da1 * dy2 - da2 * dy1;
        let numy = da2 * dx1 - da1 * dx2;
        let (d, g, rk, odd) = (self.geom.area2, self.g, self.rk, self.odd);
        // The budget above already declines D < 1; saying so here lets the compiler drop
        // the divisions' zero and overflow checks.
        if d < 1 {
            return None;
        }
        let sg = self.geom.sub_bits + g;
        let mut inexact = 0u64;
        // `low`: what the full quotient adds to `q` (its parity decides a HalfEven tie).
        let mut div = |n: i64, low: i64| {
            let (q, rem) = crate::geom::floor_div_rem(n, d);
            inexact += (rem != 0) as u64;
            q + (2 * rem + rk + (low.wrapping_add(q) & odd) > d) as i64
        };
        let gx = div(numx << sg, 0);
        let gy = div(numy << sg, 0);
        // A0 = a0·2^G + round((numx·ex + numy·ey)·2^G / D): the a0·D·2^G part divides exactly.
        let base = (a[0] as i128) << g;
        let a0 = base + div((numx * self.ex + numy * self.ey) << g, base as i64) as i128;
        c.ops += 3;
        c.inexact += inexact;
        // |gx|, |gy| < 2^62 by the budget; only A0 (a large a0 shifted by G) can saturate.
        let a0 = if a0 > PLANE_MAX as i128 || a0 < -(PLANE_MAX as i128) - 1 {
            c.saturations += 1;
            a0.clamp(-(PLANE_MAX as i128) - 1, PLANE_MAX as i128)
        } else {
            a0
        };
        Some(Plane {
            a0: a0 as i64,
            gx,
            gy,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn i64_division_equals_div_round() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let lim = 1i128 << 62;
        for r in Rounding::ALL {
            let check = |n: i128, d: i128| {
                assert_eq!(div_round_i64(n, d, r), div_round(n, d, r), "{r} {n}/{d}");
            };
            for n in -40..=40 {
                for d in 1..=12 {
                    check(n, d);
                }
            }
            for (n, d) in [
                (lim - 1, 1),
                (-lim, 3),
                (lim, 7),
                (-lim - 1, 2),
                (5, lim - 1),
            ] {
                check(n, d);
                check(n, lim);
            }
            for _ in 0..20_000 {
                let n = (next() as i64 >> (next() % 63)) as i128;
                let d = (next() >> (1 + next() % 63)).max(1) as i128;
                check(n, d);
                // Exact ties (operands narrowed so the tie's numerator stays in range).
                let (n, d) = (n >> 34, (d >> 34).max(1));
                check(2 * n * d + d, 2 * d);
            }
        }
    }

    /// Runs both paths on one case: same plane and counts; returns whether the fast path took
    /// it.
    fn compare(t: &TriGeom, a: [i64; 3], g: u32, r: Rounding) -> bool {
        let mut c0 = Counters::default();
        let want = Plane::setup(t, a, g, r, &mut c0);
        let ps = PlaneSetup::new(t, g, r);
        let mut c1 = Counters::default();
        assert_eq!(ps.plane(a, &mut c1), want, "{t:?} {a:?} g={g} {r}");
        assert_eq!(c1, c0, "{t:?} {a:?} g={g} {r}");
        let mut c2 = Counters::default();
        let fast = ps.plane_try(a, &mut c2);
        if fast.is_none() {
            assert_eq!(
                c2,
                Counters::default(),
                "a declined fast path counts nothing"
            );
        }
        fast.is_some()
    }

    #[test]
    fn fast_plane_setup_equals_the_checked_setup() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let (mut taken, mut declined, mut saturated) = (0, 0, 0);
        for k in 0..60_000u32 {
            let s = 1 + (next() % 8) as u32;
            let g = [0, 1, 8, 16, 24, 40][(next() % 6) as usize];
            let r = Rounding::ALL[(next() % 3) as usize];
            // Coordinates from tiny to guard-band sized, some negative.
            let cb = 2 + (next() % 22) as u32;
            let mut coord = || (next() as i64) >> (64 - cb);
            let v = [(coord(), coord()), (coord(), coord()), (coord(), coord())];
            let mut t = TriGeom::new(v, s);
            if t.area2 <= 0 {
                t = TriGeom::new([v[0], v[2], v[1]], s);
                if t.area2 <= 0 {
                    continue;
                }
            }
            // Attribute values of every width up to 61 bits, and equal or near-equal ones.
            let ab = 1 + (next() % 61) as u32;
            let mut val = || (next() as i64) >> (64 - ab);
            let a = match k % 4 {
                0 => [val(), val(), val()],
                1 => {
                    let b = val();
                    [b, b, b]
                }
                2 => {
                    let b = val() >> 1;
                    [b, b + 1, b - 1]
                }
                _ => [val(), 0, val()],
            };
            let mut c = Counters::default();
            Plane::setup(&t, a, g, r, &mut c);
            saturated += c.saturations;
            if compare(&t, a, g, r) {
                taken += 1;
            } else {
                declined += 1;
            }
        }
        assert!(taken > 10_000 && declined > 1_000, "{taken} {declined}");
        assert!(saturated > 0, "some cases must saturate");
    }

    #[test]
    fn fast_plane_setup_edge_cases() {
        let s = 4;
        for r in Rounding::ALL {
            // Exact ties: D = 2, odd numerators (HalfEven vs HalfUp differ).
            let t = TriGeom::new([(0, 0), (2, 0), (0, 1)], s);
            assert_eq!(t.area2, 2);
            for a0 in -3..=3 {
                for a1 in -3..=3 {
                    for a2 in -3..=3 {
                        for g in [0, 1, 2] {
                            assert!(compare(&t, [a0, a1, a2], g, r));
                        }
                    }
                }
            }
            // A0 saturating on the fast path: a large a0 shifted by G.
            let t = TriGeom::new([(5, 7), (900, 30), (40, 700)], s);
            let big = (1i64 << 60) - 3;
            assert!(compare(&t, [big, big, big], 16, r));
            assert!(compare(&t, [-big, -big, -big + 1], 16, r));
            // Past the budget: the checked path.
            assert!(!compare(&t, [0, 1 << 50, -(1 << 50)], 16, r));
            // An anchor that is not vertex 0's pixel (hand-built geometry): the checked path.
            let mut odd = t;
            odd.anchor = (odd.anchor.0 + 1, odd.anchor.1);
            assert!(!compare(&odd, [1, 2, 3], 16, r));
            // Negative sub-pixel coordinates.
            let t = TriGeom::new([(-37, -5), (-3, -40), (20, 30)], s);
            assert!(t.area2 > 0);
            assert!(compare(&t, [1000, -2000, 77], 16, r));
        }
    }

    #[test]
    fn plane_reproduces_vertex_values_at_pixel_centres() {
        // Vertices on pixel centres: the plane must give the vertex values exactly.
        let s = 4;
        let c = |p: i64| (p << s) + 8;
        let t = TriGeom::new([(c(1), c(1)), (c(9), c(2)), (c(3), c(7))], s);
        assert!(t.area2 > 0);
        let a = [100 << 8, 30 << 8, 250 << 8];
        let mut cnt = Counters::default();
        let p = Plane::setup(&t, a, 16, Rounding::HalfEven, &mut cnt);
        for (i, &(px, py)) in [(1, 1), (9, 2), (3, 7)].iter().enumerate() {
            let v = p.eval(t.anchor, px, py);
            let got = crate::fixed::round::round_shift(v, 16, Rounding::HalfEven);
            assert!(
                (got - a[i] as i128).abs() <= 1,
                "vertex {i}: {got} vs {}",
                a[i]
            );
        }
    }
}
