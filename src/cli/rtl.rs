//! `shadesim rtl`: the Verilog side of a device file (docs/rtl.md).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

use shadesim::hw::DeviceFile;

/// Arguments of `rtl`.
#[derive(Args, Debug)]
pub struct RtlArgs {
    #[command(subcommand)]
    cmd: RCmd,
}

#[derive(Subcommand, Debug)]
enum RCmd {
    /// Write the Verilog parameter header (formats, rounding, widths, timings) of a device.
    Params {
        /// Device file.
        #[arg(long)]
        hw: PathBuf,
        /// Output file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Runs `rtl`.
pub fn run(a: &RtlArgs) -> Result<i32> {
    match &a.cmd {
        RCmd::Params { hw, out } => {
            let dev = DeviceFile::load(hw)?;
            let text = shadesim::rtl::params_header(&dev, &hw.display().to_string())?;
            match out {
                Some(p) => shadesim::util::write_atomic(p, text.as_bytes())
                    .with_context(|| format!("cannot write {}", p.display()))?,
                None => print!("{text}"),
            }
            Ok(0)
        }
    }
}
