//! `shadesim stress`: the numerical stress suite and the width table (docs/stress.md).

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use serde::Serialize;

use shadesim::hw::DeviceFile;
use shadesim::stress::widths::{self, WidthRow};
use shadesim::stress::{self, CaseResult, Outcome};

/// Arguments of `shadesim stress`.
#[derive(Args, Debug)]
pub struct StressArgs {
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Run only the width search.
    #[arg(long, conflicts_with = "no_widths")]
    pub widths: bool,
    /// Skip the width search.
    #[arg(long)]
    pub no_widths: bool,
    /// Run only these cases (repeatable).
    #[arg(long = "case", value_name = "NAME")]
    pub cases: Vec<String>,
    /// Device files to test (repeatable; default: every shipped device).
    #[arg(long, value_name = "FILE")]
    pub hw: Vec<PathBuf>,
}

/// The JSON document of `stress --json` (schema version 1).
#[derive(Serialize)]
struct StressJson<'a> {
    schema_version: u32,
    pass: bool,
    cases: &'a [CaseResult],
    widths: &'a [(String, Vec<WidthRow>)],
}

/// Runs `stress`.
pub fn run(a: &StressArgs) -> Result<i32> {
    let devices: Vec<DeviceFile> = if a.hw.is_empty() {
        stress::devices::shipped()?
    } else {
        a.hw.iter()
            .map(|p| DeviceFile::load(p))
            .collect::<Result<_, _>>()?
    };
    let known: Vec<&str> = stress::suite().iter().map(|c| c.name).collect();
    if let Some(bad) = a.cases.iter().find(|c| !known.contains(&c.as_str())) {
        bail!(
            "--case {bad}: no such case; the cases are {}",
            known.join(", ")
        );
    }
    let mut rows = Vec::new();
    if !a.widths {
        if !a.json {
            println!(
                "{:<20} {:<44} {:<6} {:>11} {:>11}  {:<18} detail",
                "case", "devices", "result", "worst", "threshold", "metric"
            );
        }
        rows = stress::run_suite(&devices, &a.cases, |r| {
            if !a.json {
                let m = &r.measured;
                println!(
                    "{:<20} {:<44} {:<6} {:>11} {:>11}  {:<18} {} [{:.1} s]",
                    r.case,
                    r.variant,
                    m.outcome.word(),
                    fmt(m.worst),
                    fmt(m.threshold),
                    m.metric,
                    m.detail,
                    r.seconds
                );
            }
        });
    }
    let mut tables = Vec::new();
    if !a.no_widths && a.cases.is_empty() {
        for v in stress::group_devices(&devices) {
            let t = widths::search(&v.func).map_err(anyhow::Error::msg)?;
            if !a.json {
                println!("\nsmallest safe fraction bits (NMSE ≤ 1e-4 against the exact counterpart, no new saturation), {}:", v.label);
                println!(
                    "{:<20} {:>7} {:>12} {:>12}  one bit below",
                    "datapath", "default", "smallest", "NMSE there"
                );
                for r in &t {
                    println!(
                        "{:<20} {:>7} {:>12} {:>12}  {}",
                        r.field.name(),
                        r.default_bits,
                        r.smallest_safe
                            .map(|b| b.to_string())
                            .unwrap_or("none".into()),
                        fmt(r.nmse_at_safe),
                        r.broke
                    );
                }
            }
            tables.push((v.label.clone(), t));
        }
    }
    let failed = rows
        .iter()
        .filter(|r| r.measured.outcome == Outcome::Fail)
        .count();
    if a.json {
        let j = StressJson {
            schema_version: 1,
            pass: failed == 0,
            cases: &rows,
            widths: &tables,
        };
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else if !rows.is_empty() {
        let limits = rows
            .iter()
            .filter(|r| r.measured.outcome == Outcome::Limit)
            .count();
        println!(
            "\n{} rows: {} pass, {} documented limits, {} fail",
            rows.len(),
            rows.len() - limits - failed,
            limits,
            failed
        );
    }
    Ok(if failed > 0 { 1 } else { 0 })
}

fn fmt(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-3 && x.abs() < 1e6 {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}
