//! `pow_n`: every pow input for n from 1 to 10 000, per pow unit, against x^n correctly rounded
//! with 24 extra bits; a unit that meets its bound but whose bound is too loose for a bright
//! highlight is a documented limit.

use rayon::prelude::*;

use crate::fixed::{pow_exact_raw, Format, PowExact, PowSquareMultiply, PowTable};
use crate::hw::{Functional, PowConfig};
use crate::shade::datapath::pow_in_format;

use super::bounds::{pow_output_lsb, POW_OUTPUT_BUDGET_LSB};
use super::util::{g, look_scene};
use super::{Measured, Outcome, Variant};

/// The exponents of the case.
pub const EXPONENTS: [u32; 7] = [1, 2, 3, 7, 100, 1000, 10_000];

/// Extra fraction bits of the oracle.
const ORACLE_EXTRA: u32 = 24;

/// One exponent's result.
#[derive(Debug, Clone)]
pub struct PowRow {
    /// Exponent.
    pub n: u32,
    /// Worst error in output LSBs.
    pub worst: f64,
    /// The unit's documented bound.
    pub bound: f64,
}

enum Unit {
    E(PowExact),
    S(PowSquareMultiply),
    T(PowTable),
}

fn build(f: &Functional, n: u32) -> Result<Unit, String> {
    let inp = pow_in_format(f);
    let (out, r, o) = (f.formats.pow, f.rounding.lighting, f.overflow);
    let e = |e: crate::fixed::FormatError| e.to_string();
    Ok(match f.pow {
        PowConfig::Exact => Unit::E(PowExact::new(inp, out, n, r, o).map_err(e)?),
        PowConfig::SquareMultiply => {
            let w = PowSquareMultiply::default_work_frac(inp, out, n);
            Unit::S(PowSquareMultiply::new(inp, out, n, w, r, o).map_err(e)?)
        }
        PowConfig::Table { table_bits } => Unit::T(
            PowTable::new(
                inp,
                out,
                n,
                table_bits.min(inp.frac()),
                PowTable::default_entry_frac(out),
                r,
                o,
            )
            .map_err(e)?,
        ),
    })
}

/// Measures one exponent over every input.
pub fn measure(f: &Functional, n: u32) -> Result<PowRow, String> {
    let inp: Format = pow_in_format(f);
    let fo = f.formats.pow.frac();
    let mut u = build(f, n)?;
    let bound = match &u {
        Unit::E(u) => u.bound_lsb(),
        Unit::S(u) => u.bound_lsb(),
        Unit::T(u) => u.bound_lsb(),
    };
    let one = 1i64 << inp.frac();
    let scale = (1u64 << ORACLE_EXTRA) as f64;
    let mut worst = 0.0f64;
    for x in 0..=one {
        let q = match &mut u {
            Unit::E(u) => u.pow(x),
            Unit::S(u) => u.pow(x),
            Unit::T(u) => u.pow(x),
        }
        .map_err(|e| e.to_string())?;
        let (o, _) = pow_exact_raw(
            x as u64,
            inp.frac(),
            n,
            fo + ORACLE_EXTRA,
            crate::fixed::Rounding::HalfEven,
        );
        let err = ((q as i128) << ORACLE_EXTRA) - o as i128;
        worst = worst.max(err.unsigned_abs() as f64 / scale);
    }
    Ok(PowRow { n, worst, bound })
}

/// Runs the case.
pub fn case(v: &Variant) -> Measured {
    let f = &v.func;
    let scene = look_scene(16, 16);
    let ks_ii_max = scene.ii.iter().cloned().fold(0.0, f64::max) * scene.material.ks;
    let rows: Vec<Result<PowRow, String>> = EXPONENTS.par_iter().map(|&n| measure(f, n)).collect();
    let mut problems = Vec::new();
    let mut worst = 0.0f64;
    let mut parts = Vec::new();
    let mut limits = Vec::new();
    for r in rows {
        match r {
            Err(e) => problems.push(e),
            Ok(r) => {
                // The oracle itself is within 2^-25 output LSB.
                let ratio = r.worst / r.bound.max(1e-300);
                if r.worst > r.bound + pow2m(ORACLE_EXTRA) {
                    problems.push(format!(
                        "n = {}: worst {} LSB exceeds the bound {}",
                        r.n,
                        g(r.worst),
                        g(r.bound)
                    ));
                }
                worst = worst.max(ratio);
                parts.push(format!("n={}: {}/{}", r.n, g(r.worst), g(r.bound)));
                let out = pow_output_lsb(f, r.bound, ks_ii_max);
                if out > POW_OUTPUT_BUDGET_LSB {
                    limits.push(format!(
                        "n = {}: bound {} pow LSB moves the brightest channel by up to {} output LSB (ks·Ii = {}), above the {} LSB budget",
                        r.n,
                        g(r.bound),
                        g(out),
                        g(ks_ii_max),
                        POW_OUTPUT_BUDGET_LSB
                    ));
                }
            }
        }
    }
    let mut m = Measured::judge(
        worst,
        1.0,
        "error/bound",
        problems,
        format!("worst/bound in pow LSBs: {}", parts.join(", ")),
    );
    if m.outcome == Outcome::Pass && !limits.is_empty() {
        m.outcome = Outcome::Limit;
        m.detail = format!("{} — {}", limits.join("; "), m.detail);
    }
    m
}

fn pow2m(b: u32) -> f64 {
    crate::fixed::pow2(-(b as i32))
}
