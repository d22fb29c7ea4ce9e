//! Independent exact oracles for tests and the self-test: correctly rounded results found
//! by bisection with exact integer comparisons (a different algorithm from the units', so a
//! bug in one does not hide in the other).

use super::format::Rounding;

/// Correctly rounded sqrt(n/d) (as an integer, before any range check), d > 0; `None` if an
/// intermediate would overflow 128 bits.
pub fn sqrt_rational(n: u128, d: u128, r: Rounding) -> Option<i128> {
    if d == 0 || n >= 1u128 << 125 {
        return None;
    }
    // le(q): q² · d ≤ n, with overflow meaning "greater".
    let le = |q: u128| {
        q.checked_mul(q)
            .and_then(|s| s.checked_mul(d))
            .is_some_and(|v| v <= n)
    };
    let (mut lo, mut hi) = (0u128, 1u128 << 64); // le(lo) holds, le(hi) fails
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if le(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = lo;
    let exact = t * t * d == n;
    let out = match r {
        Rounding::Truncate => t,
        _ => {
            // Compare sqrt(n/d) with t + 1/2: 4n against (2t + 1)² d.
            let m = (2 * t + 1).checked_mul(2 * t + 1)?.checked_mul(d)?;
            let four_n = 4 * n;
            let tie = four_n == m;
            let up = !exact && (four_n > m || (tie && (r == Rounding::HalfUp || t & 1 == 1)));
            t + up as u128
        }
    };
    Some(out as i128)
}

/// Correctly rounded n/d, d ≠ 0, by bisection on the quotient (|n/d| < 2^100).
pub fn div_rational(n: i128, d: i128, r: Rounding) -> i128 {
    assert!(d != 0);
    let (n, d) = if d < 0 { (-n, -d) } else { (n, d) };
    // Largest t with t·d ≤ n.
    let (mut lo, mut hi) = (-(1i128 << 100), 1i128 << 100);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        let le = match mid.checked_mul(d) {
            Some(v) => v <= n,
            None => mid < 0,
        };
        if le {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = lo;
    let rem2 = 2 * (n - t * d);
    match r {
        Rounding::Truncate => t,
        Rounding::HalfUp => t + (rem2 >= d) as i128,
        Rounding::HalfEven => t + (rem2 > d || (rem2 == d && t & 1 == 1)) as i128,
    }
}

/// Clamps an unbounded result into `[min, max]`, saying whether it had to.
pub fn saturate(q: i128, min: i64, max: i64) -> (i64, bool) {
    if q > max as i128 {
        (max, true)
    } else if q < min as i128 {
        (min, true)
    } else {
        (q as i64, false)
    }
}
