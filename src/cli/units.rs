//! `shadesim units`: one row per arithmetic primitive for the device's formats — measured
//! worst and mean error in output LSBs against exact oracles, and the documented bound.

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use shadesim::fixed::{selftest, Rounding, SelftestOptions, UnitFormats, UnitReport};

/// Arguments of `shadesim units`.
#[derive(Args, Debug, Clone)]
pub struct UnitsArgs {
    /// Device file whose functional formats the units are tested in (default: the built-in
    /// device's formats).
    #[arg(long)]
    pub hw: Option<std::path::PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Rounding mode of every unit (default: the formats' own, half_even).
    #[arg(long)]
    pub rounding: Option<Rounding>,
    /// Exponent of the pow units.
    #[arg(long, default_value_t = 100)]
    pub n: u32,
    /// Address bits of the table pow unit.
    #[arg(long, default_value_t = 12)]
    pub table_bits: u32,
    /// Samples per unit whose input domain exceeds 2^24 points.
    #[arg(long, default_value_t = 1 << 20)]
    pub samples: u64,
    /// Seed of the sampled inputs.
    #[arg(long, default_value_t = 0x5eed_5ade)]
    pub seed: u64,
}

/// The JSON document `units --json` prints (schema version 1).
#[derive(Serialize)]
struct UnitsJson<'a> {
    schema_version: u32,
    formats: &'a UnitFormats,
    options: &'a SelftestOptions,
    pass: bool,
    units: &'a [UnitReport],
}

/// Runs the self-test on `formats` and prints it; exit code 1 if any unit exceeds its bound.
pub fn run_with(args: &UnitsArgs, mut formats: UnitFormats) -> anyhow::Result<i32> {
    if let Some(r) = args.rounding {
        formats.rounding = r;
    }
    let opts = SelftestOptions {
        n: args.n,
        table_bits: args.table_bits,
        samples: args.samples,
        seed: args.seed,
    };
    let rows = selftest(&formats, &opts).context("cannot build the arithmetic units")?;
    let pass = rows.iter().all(|r| r.pass);
    if args.json {
        let doc = UnitsJson {
            schema_version: 1,
            formats: &formats,
            options: &opts,
            pass,
            units: &rows,
        };
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{:<10} {:<28} {:<9} {:>9} {:<10} {:>9} {:>9} {:>9} {:>9} {:>9}  result",
            "unit",
            "formats",
            "rounding",
            "inputs",
            "coverage",
            "worst",
            "mean",
            "bound",
            "sat",
            "inexact"
        );
        for r in &rows {
            println!(
                "{:<10} {:<28} {:<9} {:>9} {:<10} {:>9.4} {:>9.4} {:>9.4} {:>9} {:>9}  {}{}",
                r.name,
                r.formats,
                r.rounding.name(),
                r.inputs_tested,
                r.coverage,
                r.worst_err_lsb,
                r.mean_err_lsb,
                r.bound_lsb,
                r.counters.saturations,
                r.counters.inexact,
                if r.pass { "pass" } else { "FAIL" },
                match (&r.params, r.oracle_mismatches) {
                    (p, Some(m)) if !p.is_empty() => format!("  {p}, {m} oracle mismatches"),
                    (_, Some(m)) => format!("  {m} oracle mismatches"),
                    (p, None) if !p.is_empty() => format!("  {p}"),
                    _ => String::new(),
                }
            );
        }
        println!("errors in output LSBs against the exact value, over non-saturating inputs");
    }
    Ok(if pass { 0 } else { 1 })
}

/// Runs `units` on the built-in default formats.
pub fn run(args: &UnitsArgs) -> anyhow::Result<i32> {
    let dev = super::common::load_device(args.hw.as_ref())?;
    let mut a = args.clone();
    if let shadesim::hw::PowConfig::Table { table_bits } = dev.functional.pow {
        if args.table_bits == 12 {
            a.table_bits = table_bits;
        }
    }
    run_with(&a, device_unit_formats(&dev.functional)?)
}

/// The formats each primitive has in the device's datapath (docs/pipeline.md): the rsqrt unit
/// reads len2 and writes rsqrt, the z-recurrence's sqrt reads u3.F and writes znorm_z, its
/// reciprocal reads znorm_z and writes znorm_recip, the pow unit reads u1.(dot.F). Every unit
/// is tested with the lighting rounding mode unless `--rounding` says otherwise.
pub fn device_unit_formats(f: &shadesim::hw::Functional) -> anyhow::Result<UnitFormats> {
    use std::collections::BTreeMap;
    let fm = &f.formats;
    let u = |i: u32, fr: u32| shadesim::fixed::Format::new(false, i, fr);
    let mut m = BTreeMap::new();
    m.insert("normal".to_string(), fm.normal);
    m.insert("dot".to_string(), fm.dot);
    m.insert("colour".to_string(), fm.color);
    m.insert("accum".to_string(), fm.accum);
    m.insert("depth".to_string(), fm.depth);
    m.insert("pow_in".to_string(), u(1, fm.dot.frac())?);
    m.insert("pow_out".to_string(), fm.pow);
    m.insert("rsqrt_in".to_string(), fm.len2);
    m.insert("rsqrt_out".to_string(), fm.rsqrt);
    m.insert("sqrt_in".to_string(), u(3, fm.znorm_z.frac())?);
    m.insert("sqrt_out".to_string(), fm.znorm_z);
    m.insert("recip_in".to_string(), fm.znorm_z);
    m.insert("recip_out".to_string(), fm.znorm_recip);
    Ok(UnitFormats::from_named(
        &m,
        f.rounding.lighting,
        f.overflow,
    )?)
}
