//! The device's unit formats and the self-test behind `shadesim units`: every primitive run
//! over its whole input domain (≤ 2^24 points) or a seeded sample, measured against exact
//! oracles in LSBs of its output format.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::fixed::format::{pow2, Format, FormatError, Overflow, Rounding};
use crate::fixed::oracle;
use crate::fixed::{
    AddUnit, ClampUnit, CmpUnit, Counters, DivUnit, Dot3Unit, MulUnit, PowExact, PowSquareMultiply,
    PowTable, RecipUnit, RsqrtUnit, ShiftUnit, SqrtUnit,
};

/// Domains up to this many points are tested exhaustively.
pub const EXHAUSTIVE_LIMIT: u64 = 1 << 24;

mod formats;

pub use formats::UnitFormats;

/// What the self-test runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct SelftestOptions {
    /// Exponent of the pow units.
    pub n: u32,
    /// Address bits of the table pow unit.
    pub table_bits: u32,
    /// Samples per unit whose domain exceeds 2^24 points.
    pub samples: u64,
    /// Seed of the sample generator.
    pub seed: u64,
}

impl Default for SelftestOptions {
    fn default() -> Self {
        SelftestOptions {
            n: 100,
            table_bits: 12,
            samples: 1 << 20,
            seed: 0x5eed_5ade,
        }
    }
}

/// One row of the self-test: a primitive's measured error against its documented bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitReport {
    /// Primitive name.
    pub name: String,
    /// Its formats, "in × in → out".
    pub formats: String,
    /// Rounding mode.
    pub rounding: Rounding,
    /// Inputs (or input tuples) run.
    pub inputs_tested: u64,
    /// "exhaustive" or "sampled".
    pub coverage: &'static str,
    /// Worst |result − exact| in output LSBs over the non-saturating inputs.
    pub worst_err_lsb: f64,
    /// Mean |result − exact| in output LSBs over the non-saturating inputs.
    pub mean_err_lsb: f64,
    /// The documented bound in output LSBs (docs/arithmetic.md).
    pub bound_lsb: f64,
    /// The raw input(s) of the worst error, hex.
    pub worst_input: String,
    /// Results differing from the independent correctly rounded oracle, where one applies.
    pub oracle_mismatches: Option<u64>,
    /// The unit's counters after the run.
    pub counters: Counters,
    /// Worst within bound and no oracle mismatch.
    pub pass: bool,
    /// Unit parameters worth knowing (n, table size, working precision), if any.
    pub params: String,
}

use crate::util::SplitMix64 as Rng;

/// A uniform raw value of `f`.
fn raw(rng: &mut Rng, f: Format) -> i64 {
    let span = (f.max_raw() - f.min_raw()) as u64 + 1;
    f.min_raw() + (rng.next_u64() % span) as i64
}

/// Error accumulator for one unit.
struct Acc {
    n: u64,
    measured: u64,
    worst: f64,
    sum: f64,
    worst_input: Vec<i64>,
    mismatches: Option<u64>,
}

impl Acc {
    fn new(with_oracle: bool) -> Acc {
        Acc {
            n: 0,
            measured: 0,
            worst: 0.0,
            sum: 0.0,
            worst_input: Vec::new(),
            mismatches: with_oracle.then_some(0),
        }
    }

    /// Adds one input: its result `q` (which must lie in `fmt`: a result outside its format
    /// is a silent wrap and counts as an infinite error), its error (None if it saturated)
    /// and oracle agreement.
    fn add(
        &mut self,
        fmt: Format,
        q: i64,
        input: &[i64],
        err: Option<f64>,
        oracle_ok: Option<bool>,
    ) {
        let err = if fmt.contains(q) {
            err
        } else {
            Some(f64::INFINITY)
        };
        self.n += 1;
        if let Some(e) = err {
            self.measured += 1;
            self.sum += e;
            if e > self.worst || self.worst_input.is_empty() {
                self.worst = self.worst.max(e);
                self.worst_input = input.to_vec();
            }
        }
        if let (Some(m), Some(false)) = (self.mismatches.as_mut(), oracle_ok) {
            *m += 1;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn report(
        self,
        name: &str,
        formats: String,
        rounding: Rounding,
        exhaustive: bool,
        bound: f64,
        counters: Counters,
        params: String,
    ) -> UnitReport {
        let pass = self.worst <= bound + 1e-6 && self.mismatches.unwrap_or(0) == 0;
        UnitReport {
            name: name.to_string(),
            formats,
            rounding,
            inputs_tested: self.n,
            coverage: if exhaustive { "exhaustive" } else { "sampled" },
            worst_err_lsb: self.worst,
            mean_err_lsb: if self.measured > 0 {
                self.sum / self.measured as f64
            } else {
                0.0
            },
            bound_lsb: bound,
            worst_input: self
                .worst_input
                .iter()
                .map(|v| format!("{v:#x}"))
                .collect::<Vec<_>>()
                .join(","),
            oracle_mismatches: self.mismatches,
            counters,
            pass,
            params,
        }
    }
}

/// |q − v·2^(fo − from)| in LSBs of the output, exactly (for |difference| < 2^53).
fn err_exact(q: i64, v: i128, from_frac: u32, fo: u32) -> f64 {
    if fo >= from_frac {
        ((q as i128) - (v << (fo - from_frac))).unsigned_abs() as f64
    } else {
        let s = from_frac - fo;
        let d = ((q as i128) << s) - v;
        d.unsigned_abs() as f64 * pow2(-(s as i32))
    }
}

/// Runs `f` on every raw value of `fmt` (exhaustive) or on `samples` seeded ones.
fn for_inputs1(fmt: Format, opts: &SelftestOptions, salt: u64, mut f: impl FnMut(i64)) -> bool {
    let span = (fmt.max_raw() - fmt.min_raw()) as u64 + 1;
    if span <= EXHAUSTIVE_LIMIT {
        for x in fmt.min_raw()..=fmt.max_raw() {
            f(x);
        }
        true
    } else {
        let mut rng = Rng(opts.seed ^ salt);
        for _ in 0..opts.samples {
            f(raw(&mut rng, fmt));
        }
        false
    }
}

/// Runs `f` on every pair (exhaustive) or on `samples` seeded pairs.
fn for_inputs2(
    a: Format,
    b: Format,
    opts: &SelftestOptions,
    salt: u64,
    mut f: impl FnMut(i64, i64),
) -> bool {
    let sa = (a.max_raw() - a.min_raw()) as u64 + 1;
    let sb = (b.max_raw() - b.min_raw()) as u64 + 1;
    if sa.checked_mul(sb).is_some_and(|s| s <= EXHAUSTIVE_LIMIT) {
        for x in a.min_raw()..=a.max_raw() {
            for y in b.min_raw()..=b.max_raw() {
                f(x, y);
            }
        }
        true
    } else {
        let mut rng = Rng(opts.seed ^ salt);
        for _ in 0..opts.samples {
            let x = raw(&mut rng, a);
            f(x, raw(&mut rng, b));
        }
        false
    }
}

fn bound_if(rounds: bool, r: Rounding) -> f64 {
    if rounds {
        r.step_bound()
    } else {
        0.0
    }
}

/// Runs every primitive on `f`'s formats and reports its error against exact oracles.
pub fn selftest(f: &UnitFormats, opts: &SelftestOptions) -> Result<Vec<UnitReport>, FormatError> {
    let r = f.rounding;
    let o = Overflow::Saturate;
    let mut out = Vec::new();

    // add / sub: colour ± colour → colour.
    for (name, is_sub, salt) in [("add", false, 1u64), ("sub", true, 2)] {
        let c = f.colour;
        let mut u = AddUnit::new(c, c, c, r, o);
        let mut acc = Acc::new(false);
        let ex = for_inputs2(c, c, opts, salt, |x, y| {
            let before = u.counters().saturations;
            let q = if is_sub { u.sub(x, y) } else { u.add(x, y) }.unwrap_or(0);
            let v = if is_sub {
                x as i128 - y as i128
            } else {
                x as i128 + y as i128
            };
            let sat = u.counters().saturations != before;
            acc.add(
                c,
                q,
                &[x, y],
                (!sat).then(|| err_exact(q, v, c.frac(), c.frac())),
                None,
            );
        });
        let op = if is_sub { "-" } else { "+" };
        out.push(acc.report(
            name,
            format!("{c} {op} {c} -> {c}"),
            r,
            ex,
            0.0,
            u.counters(),
            String::new(),
        ));
    }

    // mul: dot × colour → colour (the lighting unit's kd·Ii·(N·L)).
    {
        let (a, b, c) = (f.dot, f.colour, f.colour);
        let mut u = MulUnit::new(a, b, c, r, o);
        let mut acc = Acc::new(false);
        let ex = for_inputs2(a, b, opts, 3, |x, y| {
            let before = u.counters().saturations;
            let q = u.mul(x, y).unwrap_or(0);
            let sat = u.counters().saturations != before;
            let e = err_exact(q, x as i128 * y as i128, a.frac() + b.frac(), c.frac());
            acc.add(c, q, &[x, y], (!sat).then_some(e), None);
        });
        let bound = bound_if(a.frac() + b.frac() > c.frac(), r);
        out.push(acc.report(
            "mul",
            format!("{a} x {b} -> {c}"),
            r,
            ex,
            bound,
            u.counters(),
            String::new(),
        ));
    }

    // shifts: dot >> 3 and dot << 1, dot → dot.
    for (name, left, k, salt) in [("shr", false, 3u32, 4u64), ("shl", true, 1, 5)] {
        let d = f.dot;
        let mut u = ShiftUnit::new(d, d, r, o);
        let mut acc = Acc::new(false);
        let ex = for_inputs1(d, opts, salt, |x| {
            let before = u.counters().saturations;
            let (q, v, from) = if left {
                let q = u.shl(x, k).unwrap_or(0);
                (q, (x as i128) << k, d.frac())
            } else {
                (u.shr(x, k).unwrap_or(0), x as i128, d.frac() + k)
            };
            let sat = u.counters().saturations != before;
            acc.add(
                d,
                q,
                &[x],
                (!sat).then(|| err_exact(q, v, from, d.frac())),
                None,
            );
        });
        let bound = bound_if(!left, r);
        let op = if left { "<<" } else { ">>" };
        out.push(acc.report(
            name,
            format!("{d} {op} {k} -> {d}"),
            r,
            ex,
            bound,
            u.counters(),
            String::new(),
        ));
    }

    // cmp: depth against depth (the depth test).
    {
        let z = f.depth;
        let mut u = CmpUnit::new(z, z);
        let mut acc = Acc::new(true);
        let ex = for_inputs2(z, z, opts, 6, |x, y| {
            let ok = u.cmp(x, y) == x.cmp(&y);
            acc.add(z, 0, &[x, y], Some(if ok { 0.0 } else { 1.0 }), Some(ok));
        });
        out.push(acc.report(
            "cmp",
            format!("{z} <=> {z}"),
            r,
            ex,
            0.0,
            u.counters(),
            String::new(),
        ));
    }

    // clamp: accumulator → colour, [0, max].
    {
        let (a, c) = (f.accum, f.colour);
        let mut u = ClampUnit::new(a, c, 0, c.max_raw(), r)?;
        let mut acc = Acc::new(false);
        let ex = for_inputs1(a, opts, 7, |x| {
            let before = u.counters().saturations;
            let q = u.clamp(x);
            let sat = u.counters().saturations != before;
            acc.add(
                c,
                q,
                &[x],
                (!sat).then(|| err_exact(q, x as i128, a.frac(), c.frac())),
                None,
            );
        });
        let bound = bound_if(a.frac() > c.frac(), r);
        out.push(acc.report(
            "clamp",
            format!("{a} -> {c} [0, max]"),
            r,
            ex,
            bound,
            u.counters(),
            String::new(),
        ));
    }

    // sqrt.
    {
        let (a, c) = (f.sqrt_in, f.sqrt_out);
        let mut u = SqrtUnit::new(a, c, r, o)?;
        let mut acc = Acc::new(true);
        let ex = for_inputs1(a, opts, 8, |x| {
            let before = u.counters().saturations;
            let q = u.sqrt(x).unwrap_or(0);
            let sat = u.counters().saturations != before;
            let orc = (x >= 0)
                .then(|| {
                    let n = (x as u128).checked_shl(2 * c.frac())?;
                    oracle::sqrt_rational(n, 1u128 << a.frac(), r)
                })
                .flatten()
                .map(|v| oracle::saturate(v, c.min_raw(), c.max_raw()).0);
            let exact = (x as f64 * pow2(2 * c.frac() as i32 - a.frac() as i32)).sqrt();
            acc.add(
                c,
                q,
                &[x],
                (!sat).then(|| (q as f64 - exact).abs()),
                orc.map(|v| v == q),
            );
        });
        out.push(acc.report(
            "sqrt",
            format!("{a} -> {c}"),
            r,
            ex,
            r.step_bound(),
            u.counters(),
            String::new(),
        ));
    }

    // rsqrt.
    {
        let (a, c) = (f.rsqrt_in, f.rsqrt_out);
        let mut u = RsqrtUnit::new(a, c, r, o)?;
        let mut acc = Acc::new(true);
        let ex = for_inputs1(a, opts, 9, |x| {
            let before = u.counters().saturations;
            let q = u.rsqrt(x).unwrap_or(0);
            let sat = u.counters().saturations != before;
            let orc = (x > 0)
                .then(|| {
                    let n = 1u128.checked_shl(2 * c.frac() + a.frac())?;
                    oracle::sqrt_rational(n, x as u128, r)
                })
                .flatten()
                .map(|v| oracle::saturate(v, c.min_raw(), c.max_raw()).0);
            let exact = (pow2(2 * c.frac() as i32 + a.frac() as i32) / x as f64).sqrt();
            acc.add(
                c,
                q,
                &[x],
                (!sat).then(|| (q as f64 - exact).abs()),
                orc.map(|v| v == q),
            );
        });
        out.push(acc.report(
            "rsqrt",
            format!("{a} -> {c}"),
            r,
            ex,
            r.step_bound(),
            u.counters(),
            String::new(),
        ));
    }

    // recip.
    {
        let (a, c) = (f.recip_in, f.recip_out);
        let mut u = RecipUnit::new(a, c, r, o)?;
        let mut acc = Acc::new(true);
        let ex = for_inputs1(a, opts, 10, |x| {
            let before = u.counters().saturations;
            let q = u.recip(x).unwrap_or(0);
            let sat = u.counters().saturations != before;
            let orc = (x != 0).then(|| {
                let v = oracle::div_rational(1i128 << (c.frac() + a.frac()), x as i128, r);
                oracle::saturate(v, c.min_raw(), c.max_raw()).0
            });
            let exact = pow2((c.frac() + a.frac()) as i32) / x as f64;
            acc.add(
                c,
                q,
                &[x],
                (!sat).then(|| (q as f64 - exact).abs()),
                orc.map(|v| v == q),
            );
        });
        out.push(acc.report(
            "recip",
            format!("{a} -> {c}"),
            r,
            ex,
            r.step_bound(),
            u.counters(),
            String::new(),
        ));
    }

    // div.
    {
        let (a, b, c) = (f.div_num, f.div_den, f.div_out);
        let mut u = DivUnit::new(a, b, c, r, o)?;
        let k = c.frac() as i32 + b.frac() as i32 - a.frac() as i32;
        let mut acc = Acc::new(true);
        let ex = for_inputs2(a, b, opts, 11, |x, y| {
            let before = u.counters().saturations;
            let q = u.div(x, y).unwrap_or(0);
            let sat = u.counters().saturations != before;
            let orc = (y != 0).then(|| {
                let (n, d) = if k >= 0 {
                    ((x as i128) << k, y as i128)
                } else {
                    (x as i128, (y as i128) << -k)
                };
                oracle::saturate(oracle::div_rational(n, d, r), c.min_raw(), c.max_raw()).0
            });
            let exact = x as f64 * pow2(k) / y as f64;
            acc.add(
                c,
                q,
                &[x, y],
                (!sat).then(|| (q as f64 - exact).abs()),
                orc.map(|v| v == q),
            );
        });
        out.push(acc.report(
            "div",
            format!("{a} / {b} -> {c}"),
            r,
            ex,
            r.step_bound(),
            u.counters(),
            String::new(),
        ));
    }

    // dot3: normal · dot-format direction → dot.
    {
        let (a, b, c) = (f.normal, f.dot, f.dot);
        let mut u = Dot3Unit::new(a, b, c, r, o);
        let mut acc = Acc::new(false);
        let mut rng = Rng(opts.seed ^ 12);
        for _ in 0..opts.samples {
            let x = [raw(&mut rng, a), raw(&mut rng, a), raw(&mut rng, a)];
            let y = [raw(&mut rng, b), raw(&mut rng, b), raw(&mut rng, b)];
            let before = u.counters().saturations;
            let q = u.dot(x, y).unwrap_or(0);
            let sat = u.counters().saturations != before;
            let e = err_exact(q, Dot3Unit::exact(x, y), a.frac() + b.frac(), c.frac());
            acc.add(
                c,
                q,
                &[x[0], x[1], x[2], y[0], y[1], y[2]],
                (!sat).then_some(e),
                None,
            );
        }
        let bound = bound_if(a.frac() + b.frac() > c.frac(), r);
        out.push(acc.report(
            "dot3",
            format!("{a}^3 . {b}^3 -> {c}"),
            r,
            false,
            bound,
            u.counters(),
            String::new(),
        ));
    }

    // pow: the three forms on pow_in → pow_out, against the real x^n.
    {
        let (a, c, n) = (f.pow_in, f.pow_out, opts.n);
        let exact = |x: i64| libm::pow(a.to_f64(x), n as f64) * pow2(c.frac() as i32);
        let mut pe = PowExact::new(a, c, n, r, o)?;
        let w = PowSquareMultiply::default_work_frac(a, c, n);
        let mut ps = PowSquareMultiply::new(a, c, n, w, r, o)?;
        let tb = opts.table_bits.min(a.frac());
        let mut pt = PowTable::new(a, c, n, tb, PowTable::default_entry_frac(c), r, o)?;
        let fm = format!("{a} -> {c}");
        let run = |name: &str,
                   bound: f64,
                   params: String,
                   op: &mut dyn FnMut(i64) -> (i64, bool, Counters)| {
            let mut acc = Acc::new(false);
            let mut last = Counters::default();
            let ex = for_inputs1(a, opts, 13, |x| {
                let (q, sat, cn) = op(x);
                last = cn;
                acc.add(
                    c,
                    q,
                    &[x],
                    (!sat).then(|| (q as f64 - exact(x)).abs()),
                    None,
                );
            });
            acc.report(name, fm.clone(), r, ex, bound, last, params)
        };
        let be = pe.bound_lsb();
        out.push(run("pow_exact", be, format!("n={n}"), &mut |x| {
            let before = pe.counters().saturations;
            let q = pe.pow(x).unwrap_or(0);
            (q, pe.counters().saturations != before, pe.counters())
        }));
        let bs = ps.bound_lsb();
        out.push(run(
            "pow_sqmul",
            bs,
            format!("n={n} work=u1.{w}"),
            &mut |x| {
                let before = ps.counters().saturations;
                let q = ps.pow(x).unwrap_or(0);
                (q, ps.counters().saturations != before, ps.counters())
            },
        ));
        let bt = pt.bound_lsb();
        let we = pt.entry_frac();
        out.push(run(
            "pow_table",
            bt,
            format!("n={n} table=2^{tb}+1 entries u1.{we}"),
            &mut |x| {
                let before = pt.counters().saturations;
                let q = pt.pow(x).unwrap_or(0);
                (q, pt.counters().saturations != before, pt.counters())
            },
        ));
    }

    Ok(out)
}
