//! `shadesim units`: one row per arithmetic primitive for the device's formats — measured
//! worst and mean error in output LSBs against exact oracles, and the documented bound.

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use shadesim::fixed::{selftest, Rounding, SelftestOptions, UnitFormats, UnitReport};

/// Arguments of `shadesim units`.
#[derive(Args, Debug)]
pub struct UnitsArgs {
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
    run_with(args, UnitFormats::default())
}
