//! Exhaustive tests of the fixed-point units over whole input domains (≤ 2^24 points):
//! every 16-bit input of sqrt, rsqrt and recip, every pair of 8-bit inputs of mul, add and
//! sub, for every rounding mode, against exact oracles.

use shadesim::fixed::oracle;
use shadesim::fixed::{
    AddUnit, Format, MulUnit, Overflow, PowExact, RecipUnit, Rounding, RsqrtUnit, SqrtUnit,
};

fn f(s: &str) -> Format {
    s.parse().unwrap()
}

/// Rounds the exact rational p / 2^s (p an integer) with IEEE-exact f64 operations — an
/// oracle independent of the integer rounding core (|p| < 2^52).
fn f64_round(p: i128, s: u32, r: Rounding) -> i128 {
    let x = p as f64 / (1u64 << s) as f64;
    let y = match r {
        Rounding::Truncate => x.floor(),
        Rounding::HalfUp => (x + 0.5).floor(),
        Rounding::HalfEven => x.round_ties_even(),
    };
    y as i128
}

#[test]
fn sqrt_every_16bit_input_is_correctly_rounded() {
    for (inp, out) in [
        ("u2.14", "u2.14"),
        ("u0.16", "u0.16"),
        ("u16.0", "u8.8"),
        ("s1.14", "u1.15"),
        ("u8.8", "u4.12"),
    ] {
        let (inp, out) = (f(inp), f(out));
        for r in Rounding::ALL {
            let mut u = SqrtUnit::new(inp, out, r, Overflow::Saturate).unwrap();
            let mut sats = 0;
            for x in inp.min_raw()..=inp.max_raw() {
                let got = u.sqrt(x).unwrap();
                let want = if x < 0 {
                    sats += 1;
                    0
                } else {
                    let n = (x as u128) << (2 * out.frac());
                    let v = oracle::sqrt_rational(n, 1u128 << inp.frac(), r).unwrap();
                    let (q, s) = oracle::saturate(v, out.min_raw(), out.max_raw());
                    sats += s as u64;
                    q
                };
                assert_eq!(got, want, "sqrt {inp}->{out} {r} x={x:#x}");
            }
            assert_eq!(
                u.counters().saturations,
                sats,
                "sqrt {inp}->{out} {r} saturation count"
            );
            assert_eq!(u.counters().ops, (inp.max_raw() - inp.min_raw() + 1) as u64);
        }
    }
}

#[test]
fn rsqrt_every_16bit_input_is_correctly_rounded() {
    for (inp, out) in [
        ("u2.14", "u2.14"),
        ("u0.16", "u4.12"),
        ("u16.0", "u0.16"),
        ("s1.14", "u3.13"),
    ] {
        let (inp, out) = (f(inp), f(out));
        for r in Rounding::ALL {
            let mut u = RsqrtUnit::new(inp, out, r, Overflow::Saturate).unwrap();
            let mut sats = 0;
            for x in inp.min_raw()..=inp.max_raw() {
                let got = u.rsqrt(x).unwrap();
                let want = if x == 0 {
                    sats += 1;
                    out.max_raw()
                } else if x < 0 {
                    sats += 1;
                    0
                } else {
                    let n = 1u128 << (2 * out.frac() + inp.frac());
                    let v = oracle::sqrt_rational(n, x as u128, r).unwrap();
                    let (q, s) = oracle::saturate(v, out.min_raw(), out.max_raw());
                    sats += s as u64;
                    q
                };
                assert_eq!(got, want, "rsqrt {inp}->{out} {r} x={x:#x}");
            }
            assert_eq!(
                u.counters().saturations,
                sats,
                "rsqrt {inp}->{out} {r} saturation count"
            );
        }
    }
}

#[test]
fn recip_every_16bit_input_is_correctly_rounded() {
    for (inp, out) in [
        ("u2.14", "u4.12"),
        ("u0.16", "u8.8"),
        ("s1.14", "s5.10"),
        ("s7.8", "u2.14"),
        ("u16.0", "u0.16"),
    ] {
        let (inp, out) = (f(inp), f(out));
        for r in Rounding::ALL {
            let mut u = RecipUnit::new(inp, out, r, Overflow::Saturate).unwrap();
            let mut sats = 0;
            for x in inp.min_raw()..=inp.max_raw() {
                let got = u.recip(x).unwrap();
                let want = if x == 0 {
                    sats += 1;
                    out.max_raw()
                } else {
                    let v = oracle::div_rational(1i128 << (out.frac() + inp.frac()), x as i128, r);
                    let (q, s) = oracle::saturate(v, out.min_raw(), out.max_raw());
                    sats += s as u64;
                    q
                };
                assert_eq!(got, want, "recip {inp}->{out} {r} x={x:#x}");
            }
            assert_eq!(
                u.counters().saturations,
                sats,
                "recip {inp}->{out} {r} saturation count"
            );
        }
    }
}

#[test]
fn rsqrt_and_recip_of_zero_saturate_or_error() {
    let mut r =
        RsqrtUnit::new(f("u2.14"), f("u2.14"), Rounding::HalfEven, Overflow::Error).unwrap();
    assert!(r.rsqrt(0).is_err());
    assert!(
        r.rsqrt(1).is_err(),
        "1/sqrt(2^-14) = 128 does not fit u2.14"
    );
    assert!(r.rsqrt(1 << 14).is_ok());
    let mut c =
        RecipUnit::new(f("u2.14"), f("u4.12"), Rounding::HalfEven, Overflow::Error).unwrap();
    assert!(c.recip(0).is_err());
    assert!(c.recip(1).is_err());
    let mut s = SqrtUnit::new(f("s1.14"), f("u1.15"), Rounding::HalfEven, Overflow::Error).unwrap();
    assert!(s.sqrt(-1).is_err());
}

/// Checks a two-input unit over every pair against `exact` (value at `from_frac`).
fn check_pairs(
    name: &str,
    a: Format,
    b: Format,
    out: Format,
    from_frac: u32,
    exact: impl Fn(i64, i64) -> i128,
    mut op: impl FnMut(Rounding, i64, i64) -> (i64, u64, u64),
) {
    for r in Rounding::ALL {
        let (mut sats, mut inexact) = (0u64, 0u64);
        let mut last = (0, 0);
        for x in a.min_raw()..=a.max_raw() {
            for y in b.min_raw()..=b.max_raw() {
                let p = exact(x, y);
                let v = if out.frac() >= from_frac {
                    p << (out.frac() - from_frac)
                } else {
                    let s = from_frac - out.frac();
                    inexact += (p % (1i128 << s) != 0) as u64;
                    f64_round(p, s, r)
                };
                let (want, s) = oracle::saturate(v, out.min_raw(), out.max_raw());
                sats += s as u64;
                let (got, cs, ci) = op(r, x, y);
                assert_eq!(got, want, "{name} {a},{b}->{out} {r} x={x:#x} y={y:#x}");
                last = (cs, ci);
            }
        }
        assert_eq!(last.0, sats, "{name} {a},{b}->{out} {r} saturation count");
        assert_eq!(
            last.1, inexact,
            "{name} {a},{b}->{out} {r} rounding-event count"
        );
    }
}

#[test]
fn mul_every_8bit_pair() {
    for (a, b, out) in [
        ("s1.6", "s1.6", "s1.6"),
        ("u4.4", "u4.4", "u4.4"),
        ("u0.8", "u0.8", "u0.8"),
        ("s3.4", "u2.6", "s1.6"),
        ("u0.8", "s0.7", "s0.15"),
    ] {
        let (a, b, out) = (f(a), f(b), f(out));
        let mut unit = None;
        let mut mode = None;
        check_pairs(
            "mul",
            a,
            b,
            out,
            a.frac() + b.frac(),
            |x, y| x as i128 * y as i128,
            |r, x, y| {
                if mode != Some(r) {
                    unit = Some(MulUnit::new(a, b, out, r, Overflow::Saturate));
                    mode = Some(r);
                }
                let u = unit.as_mut().unwrap();
                let q = u.mul(x, y).unwrap();
                (q, u.counters().saturations, u.counters().inexact)
            },
        );
    }
}

#[test]
fn mul_fast_path_equals_checked_path_where_nothing_saturates() {
    let (a, b, out) = (f("s1.6"), f("u0.8"), f("s1.6"));
    for r in Rounding::ALL {
        let mut u = MulUnit::new(a, b, out, r, Overflow::Saturate);
        for x in a.min_raw()..=a.max_raw() {
            for y in b.min_raw()..=b.max_raw() {
                let q = u.mul(x, y).unwrap();
                let fast = shadesim::with_rounding!(r, R => u.mul_fast::<R>(x, y));
                assert_eq!(q, fast, "{r} x={x} y={y}");
            }
        }
        assert_eq!(u.counters().saturations, 0);
    }
}

#[test]
fn add_and_sub_every_8bit_pair() {
    for (a, b, out) in [
        ("u4.4", "u4.4", "u4.4"),
        ("s3.4", "s1.6", "s3.4"),
        ("u8.0", "u4.4", "u8.0"),
        ("u0.8", "s0.7", "s1.6"),
    ] {
        let (a, b, out) = (f(a), f(b), f(out));
        let fm = a.frac().max(b.frac());
        let align = move |x: i64, fx: Format| (x as i128) << (fm - fx.frac());
        for sub in [false, true] {
            let mut unit = None;
            let mut mode = None;
            check_pairs(
                if sub { "sub" } else { "add" },
                a,
                b,
                out,
                fm,
                |x, y| {
                    if sub {
                        align(x, a) - align(y, b)
                    } else {
                        align(x, a) + align(y, b)
                    }
                },
                |r, x, y| {
                    if mode != Some(r) {
                        unit = Some(AddUnit::new(a, b, out, r, Overflow::Saturate));
                        mode = Some(r);
                    }
                    let u = unit.as_mut().unwrap();
                    let q = if sub { u.sub(x, y) } else { u.add(x, y) }.unwrap();
                    (q, u.counters().saturations, u.counters().inexact)
                },
            );
        }
    }
}

#[test]
fn add_error_policy_errors_exactly_where_saturate_clamps() {
    let c = f("u4.4");
    for r in Rounding::ALL {
        let mut s = AddUnit::new(c, c, c, r, Overflow::Saturate);
        let mut e = AddUnit::new(c, c, c, r, Overflow::Error);
        for x in 0..=c.max_raw() {
            for y in 0..=c.max_raw() {
                let before = s.counters().saturations;
                let q = s.add(x, y).unwrap();
                let sat = s.counters().saturations != before;
                match e.add(x, y) {
                    Ok(v) => assert!(!sat && v == q),
                    Err(err) => {
                        assert!(sat, "error without saturation at {x},{y}");
                        assert!(err.to_string().contains("u4.4"), "{err}");
                    }
                }
            }
        }
    }
}

#[test]
fn pow_exact_every_u1_15_input_matches_exact_integer_power() {
    // n = 7: a^7 < 2^106 fits an i128, so the oracle is a plain shift-and-round.
    let (inp, out) = (f("u1.15"), f("u1.15"));
    let n = 7u32;
    for r in Rounding::ALL {
        let mut u = PowExact::new(inp, out, n, r, Overflow::Saturate).unwrap();
        for a in 0..=(1i64 << 15) {
            let p = (a as i128).pow(n);
            let s = 15 * n - 15;
            let q = p >> s;
            let rem = p - (q << s);
            let half = 1i128 << (s - 1);
            let want = match r {
                Rounding::Truncate => q,
                Rounding::HalfUp => q + (rem >= half) as i128,
                Rounding::HalfEven => q + (rem > half || (rem == half && q & 1 == 1)) as i128,
            };
            assert_eq!(u.pow(a).unwrap() as i128, want, "{r} a={a}");
        }
        assert_eq!(u.counters().saturations, 0);
    }
}
