//! Property tests of every fixed-point primitive over random run-time formats and values,
//! against exact i128 / big-integer oracles or (for pow) f64, at the documented bounds.

use proptest::prelude::*;
use shadesim::fixed::oracle;
use shadesim::fixed::{
    pow2, pow_exact_raw_from, round_shift, round_shift_i64, AddUnit, ClampUnit, CmpUnit, DivUnit,
    Dot3Unit, Format, Fx, MulUnit, Overflow, PowExact, PowSquareMultiply, PowTable, RecipUnit,
    Rounding, RsqrtUnit, ShiftUnit, SqrtUnit,
};

fn rounding() -> impl Strategy<Value = Rounding> {
    prop_oneof![
        Just(Rounding::Truncate),
        Just(Rounding::HalfUp),
        Just(Rounding::HalfEven)
    ]
}

/// A format of at most `max_w` bits.
fn format(max_w: u32) -> impl Strategy<Value = Format> {
    (any::<bool>(), 1..=max_w, any::<u32>()).prop_map(|(s, w, split)| {
        let bits = w - s as u32;
        let int = split % (bits + 1);
        Format::new(s, int, bits - int).unwrap()
    })
}

/// A raw value of `f` from a uniform u64 (edges included often enough by proptest's bias).
fn raw_in(f: Format, u: u64) -> i64 {
    let span = (f.max_raw() - f.min_raw()) as u64 + 1;
    f.min_raw() + (u % span) as i64
}

/// The oracle's rounding of p / 2^s (s may be 0), then saturation.
fn expect(p: i128, from_frac: u32, out: Format, r: Rounding) -> (i64, bool) {
    let v = if out.frac() >= from_frac {
        p << (out.frac() - from_frac)
    } else {
        oracle::div_rational(p, 1i128 << (from_frac - out.frac()), r)
    };
    oracle::saturate(v, out.min_raw(), out.max_raw())
}

/// Tiny big-integer power a^n (little-endian u32 limbs), for the exact pow oracle.
fn big_pow(a: u64, n: u32) -> Vec<u32> {
    let mut v = vec![1u32];
    for _ in 0..n {
        let mut carry = 0u128;
        for l in v.iter_mut() {
            let t = *l as u128 * a as u128 + carry;
            *l = t as u32;
            carry = t >> 32;
        }
        while carry != 0 {
            v.push(carry as u32);
            carry >>= 32;
        }
    }
    v
}

/// Correctly rounded big / 2^s.
fn big_round(v: &[u32], s: u64, r: Rounding) -> u64 {
    let bit = |i: u64| (i / 32) < v.len() as u64 && (v[(i / 32) as usize] >> (i % 32)) & 1 == 1;
    let len = v.len() as u64 * 32;
    let mut q: u128 = 0;
    for i in (s..len).rev() {
        q = (q << 1) | bit(i) as u128;
    }
    if s == 0 {
        return q as u64;
    }
    let guard = bit(s - 1);
    let sticky = (0..s - 1).any(bit);
    let up = match r {
        Rounding::Truncate => false,
        Rounding::HalfUp => guard,
        Rounding::HalfEven => guard && (sticky || q & 1 == 1),
    };
    (q + up as u128) as u64
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn round_shift_matches_exact_division(v in any::<i64>(), hi in any::<i32>(), s in 0u32..=100, r in rounding()) {
        let v = ((hi as i128) << 64) | (v as u64 as i128);
        let want = oracle::div_rational(v, 1i128 << s, r);
        prop_assert_eq!(round_shift(v, s, r), want);
    }

    #[test]
    fn round_shift_i64_matches_i128(v in any::<i64>(), s in 0u32..=63, r in rounding()) {
        prop_assert_eq!(round_shift_i64(v, s, r) as i128, round_shift(v as i128, s, r));
    }

    #[test]
    fn f64_round_trip_is_exact(fmt in format(53), u in any::<u64>(), r in rounding()) {
        let raw = raw_in(fmt, u);
        let x = fmt.to_f64(raw);
        prop_assert_eq!(fmt.from_f64(x, r), (raw, false));
        let v = Fx::new(raw, fmt).unwrap();
        prop_assert_eq!(Fx::from_f64(v.to_f64(), fmt, r).0, v);
    }

    #[test]
    fn from_f64_rounds_as_stated(fmt in format(48), x in -1e6f64..1e6, r in rounding()) {
        let (raw, sat) = fmt.from_f64(x, r);
        let lsb = fmt.lsb();
        let y = fmt.to_f64(raw);
        if sat {
            prop_assert!(raw == fmt.max_raw() || raw == fmt.min_raw());
            prop_assert!(x > fmt.to_f64(fmt.max_raw()) || x < fmt.to_f64(fmt.min_raw()));
        } else {
            // y ± lsb/2 and y + lsb are exact in f64 for widths ≤ 48 and |x| < 2^20.
            match r {
                Rounding::Truncate => prop_assert!(y <= x && x < y + lsb),
                Rounding::HalfUp => prop_assert!(y - lsb / 2.0 <= x && x < y + lsb / 2.0),
                Rounding::HalfEven => {
                    prop_assert!(y - lsb / 2.0 <= x && x <= y + lsb / 2.0);
                    if x == y - lsb / 2.0 || x == y + lsb / 2.0 {
                        prop_assert!(raw % 2 == 0, "tie must go to even");
                    }
                }
            }
        }
    }

    #[test]
    fn add_sub_mul_match_oracle(a in format(30), b in format(30), out in format(30), u in any::<(u64, u64)>(), r in rounding()) {
        let (x, y) = (raw_in(a, u.0), raw_in(b, u.1));
        let fm = a.frac().max(b.frac());
        let (xa, ya) = ((x as i128) << (fm - a.frac()), (y as i128) << (fm - b.frac()));
        let mut add = AddUnit::new(a, b, out, r, Overflow::Saturate);
        let (want, sat) = expect(xa + ya, fm, out, r);
        prop_assert_eq!(add.add(x, y).unwrap(), want);
        prop_assert_eq!(add.counters().saturations, sat as u64);
        let (want, _) = expect(xa - ya, fm, out, r);
        prop_assert_eq!(add.sub(x, y).unwrap(), want);
        let mut mul = MulUnit::new(a, b, out, r, Overflow::Saturate);
        let (want, sat) = expect(x as i128 * y as i128, a.frac() + b.frac(), out, r);
        prop_assert_eq!(mul.mul(x, y).unwrap(), want);
        prop_assert_eq!(mul.counters().saturations, sat as u64);
        // The Error policy errs exactly where Saturate clamps.
        let mut strict = MulUnit::new(a, b, out, r, Overflow::Error);
        prop_assert_eq!(strict.mul(x, y).is_err(), sat);
        // Bound: ≤ one rounding step when not saturated.
        if !sat {
            let exact = (x as f64) * (y as f64) * pow2(out.frac() as i32 - (a.frac() + b.frac()) as i32);
            prop_assert!((want as f64 - exact).abs() <= r.step_bound() * (1.0 + 1e-9));
        }
    }

    #[test]
    fn shifts_match_oracle(inp in format(40), out in format(40), u in any::<u64>(), k in 0u32..24, r in rounding()) {
        let x = raw_in(inp, u);
        let mut s = ShiftUnit::new(inp, out, r, Overflow::Saturate);
        let (want, _) = expect(x as i128, inp.frac() + k, out, r);
        prop_assert_eq!(s.shr(x, k).unwrap(), want);
        let (want, sat) = expect((x as i128) << k, inp.frac(), out, r);
        let before = s.counters().saturations;
        prop_assert_eq!(s.shl(x, k).unwrap(), want);
        prop_assert_eq!(s.counters().saturations - before, sat as u64);
    }

    #[test]
    fn cmp_and_clamp_are_exact(a in format(30), b in format(30), u in any::<(u64, u64)>(), r in rounding()) {
        let (x, y) = (raw_in(a, u.0), raw_in(b, u.1));
        let mut c = CmpUnit::new(a, b);
        let fm = a.frac().max(b.frac());
        let want = ((x as i128) << (fm - a.frac())).cmp(&((y as i128) << (fm - b.frac())));
        prop_assert_eq!(c.cmp(x, y), want);
        prop_assert_eq!(Fx::new(x, a).unwrap().cmp_value(Fx::new(y, b).unwrap()), want);
        let lo = b.min_raw() / 2;
        let hi = b.max_raw() / 2;
        let mut cl = ClampUnit::new(a, b, lo, hi, r).unwrap();
        let v = expect(x as i128, a.frac(), Format::new(true, 61 - b.frac(), b.frac()).unwrap(), r).0;
        let want = v.clamp(lo, hi);
        prop_assert_eq!(cl.clamp(x), want);
        prop_assert_eq!(cl.counters().saturations, (want != v) as u64);
    }

    #[test]
    fn sqrt_rsqrt_recip_are_correctly_rounded(inp in format(40), out in format(40), u in any::<u64>(), r in rounding()) {
        let x = raw_in(inp, u);
        if let Ok(mut s) = SqrtUnit::new(inp, out, r, Overflow::Saturate) {
            let want = if x < 0 { 0 } else {
                let n = (x as u128) << (2 * out.frac());
                oracle::saturate(oracle::sqrt_rational(n, 1u128 << inp.frac(), r).unwrap(), out.min_raw(), out.max_raw()).0
            };
            prop_assert_eq!(s.sqrt(x).unwrap(), want, "sqrt {} -> {} x={}", inp, out, x);
        }
        if let Ok(mut s) = RsqrtUnit::new(inp, out, r, Overflow::Saturate) {
            let want = if x < 0 { 0 } else if x == 0 { out.max_raw() } else {
                let n = 1u128 << (2 * out.frac() + inp.frac());
                oracle::saturate(oracle::sqrt_rational(n, x as u128, r).unwrap(), out.min_raw(), out.max_raw()).0
            };
            prop_assert_eq!(s.rsqrt(x).unwrap(), want, "rsqrt {} -> {} x={}", inp, out, x);
        }
        if let Ok(mut s) = RecipUnit::new(inp, out, r, Overflow::Saturate) {
            let want = if x == 0 { out.max_raw() } else {
                let v = oracle::div_rational(1i128 << (out.frac() + inp.frac()), x as i128, r);
                oracle::saturate(v, out.min_raw(), out.max_raw()).0
            };
            prop_assert_eq!(s.recip(x).unwrap(), want, "recip {} -> {} x={}", inp, out, x);
        }
    }

    #[test]
    fn div_is_correctly_rounded(a in format(36), b in format(36), out in format(36), u in any::<(u64, u64)>(), r in rounding()) {
        let (x, y) = (raw_in(a, u.0), raw_in(b, u.1));
        let mut d = DivUnit::new(a, b, out, r, Overflow::Saturate).unwrap();
        let got = d.div(x, y).unwrap();
        let want = if y == 0 {
            if x >= 0 { out.max_raw() } else { out.min_raw() }
        } else {
            let k = out.frac() as i32 + b.frac() as i32 - a.frac() as i32;
            let (n, dd) = if k >= 0 { ((x as i128) << k, y as i128) } else { (x as i128, (y as i128) << -k) };
            oracle::saturate(oracle::div_rational(n, dd, r), out.min_raw(), out.max_raw()).0
        };
        prop_assert_eq!(got, want);
        let mut strict = DivUnit::new(a, b, out, r, Overflow::Error).unwrap();
        prop_assert_eq!(strict.div(x, y).is_err(), d.counters().saturations == 1);
    }

    #[test]
    fn dot3_rounds_once(a in format(30), b in format(30), out in format(40), u in any::<[u64; 6]>(), r in rounding()) {
        let x = [raw_in(a, u[0]), raw_in(a, u[1]), raw_in(a, u[2])];
        let y = [raw_in(b, u[3]), raw_in(b, u[4]), raw_in(b, u[5])];
        let p: i128 = (0..3).map(|i| x[i] as i128 * y[i] as i128).sum();
        let (want, sat) = expect(p, a.frac() + b.frac(), out, r);
        let mut d = Dot3Unit::new(a, b, out, r, Overflow::Saturate);
        prop_assert_eq!(d.dot(x, y).unwrap(), want);
        prop_assert_eq!(d.counters().saturations, sat as u64);
        if !sat {
            prop_assert_eq!(shadesim::with_rounding!(r, R => d.dot_fast::<R>(x, y)), want);
        }
    }

    #[test]
    fn pow_exact_matches_big_integer_oracle(f in 1u32..=24, fo in 1u32..=40, u in any::<u64>(), n in 0u32..=40, r in rounding(), p0 in prop_oneof![Just(2u64), Just(16), Just(128)]) {
        let a = u % ((1u64 << f) + 1);
        let (got, _) = pow_exact_raw_from(a, f, n, fo, r, p0);
        // x^n·2^fo = a^n / 2^(f·n − fo)
        let big = big_pow(a, n);
        let s = f as i64 * n as i64 - fo as i64;
        let want = if s >= 0 {
            big_round(&big, s as u64, r)
        } else {
            big_round(&big, 0, r) << (-s)
        };
        prop_assert_eq!(got, want, "a={} f={} n={} fo={}", a, f, n, fo);
    }

    #[test]
    fn pow_units_within_bounds(f in 4u32..=20, fo in 4u32..=24, u in any::<u64>(), n in 1u32..=100_000, t in 1u32..=12, r in rounding()) {
        let inp = Format::new(false, 1, f).unwrap();
        let out = Format::new(false, 1, fo).unwrap();
        let a = (u % ((1u64 << f) + 1)) as i64;
        let exact = libm::pow(inp.to_f64(a), n as f64) * pow2(fo as i32);
        let mut pe = PowExact::new(inp, out, n, r, Overflow::Saturate).unwrap();
        let q = pe.pow(a).unwrap() as f64;
        match r {
            Rounding::Truncate => prop_assert!(q <= exact * (1.0 + 1e-12) && exact - q < 1.0 + 1e-9),
            _ => prop_assert!((q - exact).abs() <= 0.5 + 1e-9, "pow_exact err {}", (q - exact).abs()),
        }
        let w = PowSquareMultiply::default_work_frac(inp, out, n);
        let mut ps = PowSquareMultiply::new(inp, out, n, w, r, Overflow::Saturate).unwrap();
        let q = ps.pow(a).unwrap() as f64;
        prop_assert!((q - exact).abs() <= ps.bound_lsb() + 1e-6, "pow_sqmul err {} bound {}", (q - exact).abs(), ps.bound_lsb());
        let n_small = n % 300;
        let exact_small = libm::pow(inp.to_f64(a), n_small as f64) * pow2(fo as i32);
        let tb = t.min(f);
        let mut pt = PowTable::new(inp, out, n_small, tb, PowTable::default_entry_frac(out), r, Overflow::Saturate).unwrap();
        let q = pt.pow(a).unwrap() as f64;
        prop_assert!((q - exact_small).abs() <= pt.bound_lsb() + 1e-6, "pow_table err {} bound {}", (q - exact_small).abs(), pt.bound_lsb());
    }

    #[test]
    fn pow_sqmul_narrow_working_format_within_bound(f in 4u32..=12, fo in 4u32..=16, u in any::<u64>(), n in 1u32..=2000, extra in 0u32..=8, r in rounding()) {
        // A working format barely wider than the input: the propagated term dominates.
        let inp = Format::new(false, 1, f).unwrap();
        let out = Format::new(false, 1, fo).unwrap();
        let a = (u % ((1u64 << f) + 1)) as i64;
        let exact = libm::pow(inp.to_f64(a), n as f64) * pow2(fo as i32);
        let mut ps = PowSquareMultiply::new(inp, out, n, f + extra, r, Overflow::Saturate).unwrap();
        let q = ps.pow(a).unwrap() as f64;
        prop_assert!((q - exact).abs() <= ps.bound_lsb() + 1e-6);
    }

    #[test]
    fn pow_inputs_outside_unit_interval_saturate_or_error(f in 2u32..=15, u in any::<u64>()) {
        let inp = Format::new(true, 2, f).unwrap();
        let out = Format::new(false, 1, f).unwrap();
        let x = raw_in(inp, u);
        let outside = x < 0 || x > 1i64 << f;
        let mut s = PowExact::new(inp, out, 3, Rounding::HalfEven, Overflow::Saturate).unwrap();
        let q = s.pow(x).unwrap();
        prop_assert_eq!(s.counters().saturations, outside as u64);
        if outside {
            prop_assert_eq!(q, if x < 0 { 0 } else { 1i64 << f });
        }
        let mut e = PowTable::new(inp, out, 3, 1, f, Rounding::HalfEven, Overflow::Error).unwrap();
        prop_assert_eq!(e.pow(x).is_err(), outside);
    }

    #[test]
    fn format_strings_round_trip(fmt in format(62)) {
        let s = fmt.to_string();
        prop_assert_eq!(s.parse::<Format>().unwrap(), fmt);
        let json = serde_json::to_string(&fmt).unwrap();
        prop_assert_eq!(json, format!("\"{s}\""));
    }
}

#[test]
fn bad_format_strings_are_rejected_with_a_clear_message() {
    for bad in [
        "", "s", "x1.15", "s1", "s1.", "s.15", "u40.40", "s-1.4", "u1.15x", "u0.0",
    ] {
        let e = bad.parse::<Format>().unwrap_err().to_string();
        assert!(e.contains("bad fixed-point format"), "{bad}: {e}");
    }
    assert!(serde_json::from_str::<Format>("\"q3.4\"").is_err());
    assert!(Fx::new(256, "u4.4".parse().unwrap()).is_err());
    assert!(Fx::new(-1, "u4.4".parse().unwrap()).is_err());
    assert!(Fx::new(-256, "s3.4".parse().unwrap()).is_err());
    assert!(Fx::new(-128, "s3.4".parse().unwrap()).is_ok());
}

#[test]
fn pow_exact_resolves_ties_exactly() {
    // (3/4)^2 = 9/16 = 4.5 LSB of u1.3: a tie.
    let inp: Format = "u1.15".parse().unwrap();
    let out: Format = "u1.3".parse().unwrap();
    let x = 3i64 << 13;
    let got = |r| {
        PowExact::new(inp, out, 2, r, Overflow::Saturate)
            .unwrap()
            .pow(x)
            .unwrap()
    };
    assert_eq!(got(Rounding::Truncate), 4);
    assert_eq!(got(Rounding::HalfUp), 5);
    assert_eq!(got(Rounding::HalfEven), 4);
    // n = 100000 on 1 − 2^−15: e^−3.05… correctly rounded, and 1^n = 1, 0^n = 0.
    let out: Format = "u1.15".parse().unwrap();
    let mut p = PowExact::new(inp, out, 100_000, Rounding::HalfEven, Overflow::Saturate).unwrap();
    let want = libm::pow(1.0 - pow2(-15), 100_000.0) * 32768.0;
    assert!((p.pow((1 << 15) - 1).unwrap() as f64 - want).abs() <= 0.5);
    assert_eq!(p.pow(1 << 15).unwrap(), 1 << 15);
    assert_eq!(p.pow(0).unwrap(), 0);
}
