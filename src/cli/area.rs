//! `shadesim area`: per-unit area of a device from synthesis (docs/rtl.md).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use shadesim::hw::DeviceFile;
use shadesim::rtl::area;

/// Arguments of `area`.
#[derive(Args, Debug)]
pub struct AreaArgs {
    /// Device file.
    #[arg(long)]
    hw: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Re-run Yosys for every unit of the device and refresh the table's entries.
    #[arg(long)]
    synthesize: bool,
    /// The area table (default: hw/rtl/area.json of this build).
    #[arg(long)]
    table: Option<PathBuf>,
}

/// Runs `area`.
pub fn run(a: &AreaArgs) -> Result<i32> {
    let dev = DeviceFile::load(&a.hw)?;
    let table = a.table.clone().unwrap_or_else(area::default_table);
    let hw = a.hw.display().to_string();
    let (r, changed) = area::area(&dev, &hw, &table, a.synthesize)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "area of {} ({}), NAND2 equivalents (docs/rtl.md):",
            dev.name, hw
        );
        println!(
            "  {:<38} {:<24} {:>9} {:>9} {:>12}",
            "unit", "variant", "instances", "cells", "NAND2"
        );
        for u in &r.units {
            println!(
                "  {:<38} {:<24} {:>9} {:>9} {:>12.0}{}",
                u.name,
                u.variant,
                u.instances,
                u.cells,
                u.nand2,
                if u.estimated { "  estimated" } else { "" }
            );
        }
        println!("  total: {:.0} NAND2", r.total_nand2);
        println!(
            "  FIFO storage: {} bits (not in the total); no RTL, not counted: {}",
            r.storage_bits,
            area::NOT_IN_RTL.join(", ")
        );
        if changed {
            println!(
                "  (synthesized with Yosys; table {} updated)",
                table.display()
            );
        }
    }
    Ok(0)
}
