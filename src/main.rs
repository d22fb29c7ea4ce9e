//! The `shadesim` command line: clap arguments in, validated configs to the library, `anyhow`
//! errors out as one sentence and a non-zero exit.

use clap::{Parser, Subcommand};

mod cli;

/// Cycle-level simulator of a hardware Gouraud/Phong shading unit.
#[derive(Parser)]
#[command(name = "shadesim", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// Why `render`'s defaults are not `simulate`'s (issue 26: users expected the same image).
const RENDER_DEFAULTS: &str =
    "Defaults: --model reference --method phong --normalize exact --classifier thesis. \
`render` makes the quality baseline: plain Phong with an exact square root per pixel, the image \
the other methods are measured against. `simulate` defaults instead to the device's own mode \
(adaptive + znorm); pass --method adaptive --normalize znorm here for the same image. \
--normalize slerp exists only for --model ideal (the ideal renderer's counterpart of znorm).";

/// Why `simulate`'s defaults are not `render`'s.
const SIMULATE_DEFAULTS: &str =
    "Defaults: --method adaptive --normalize znorm --classifier thesis, on the built-in \
hw/midline4.json. `simulate` models the thesis's device, which runs all three methods at once \
(flat, Gouraud or Phong chosen per triangle) and normalises Phong pixels by the z-recurrence; \
`render` defaults instead to the quality baseline (phong + exact). --normalize slerp is refused: \
it is the ideal renderer's counterpart of znorm, with no unit in the device.";

#[derive(Subcommand)]
enum Cmd {
    /// Render one image with the ideal, reference or device model.
    #[command(after_help = RENDER_DEFAULTS)]
    Render(cli::render::RenderArgs),
    /// Compare two images (NMSE, PSNR, max error, differing pixels; optional heat-map).
    Compare(cli::compare::CompareArgs),
    /// Self-test every arithmetic unit: error in output LSBs against exact oracles.
    Units(cli::units::UnitsArgs),
    /// Run a scene through the cycle-level device and report its statistics.
    #[command(after_help = SIMULATE_DEFAULTS)]
    Simulate(Box<cli::simulate::SimulateArgs>),
    /// Check the device against the reference, bit for bit, for every method.
    Verify(cli::verify::VerifyArgs),
    /// Run time against error for every shading method, with a Pareto plot.
    Bench(cli::bench::BenchArgs),
    /// A grid of scenes, methods and device parameters over all cores, resumable; or cluster jobs.
    Sweep(Box<cli::sweep::SweepArgs>),
    /// The thesis's three claims against measurement, with a verdict each.
    Reproduce(cli::reproduce::ReproduceArgs),
    /// List the built-in scenes with their triangle counts and resolutions.
    Scenes(cli::scenes::Args),
    /// Time the reference, or the device against it, on one thread (`--model device`).
    Throughput(cli::throughput::ThroughputArgs),
    /// Numerical stress suite and bit-width search (docs/stress.md).
    Stress(cli::stress::StressArgs),
    /// The viewer: a local web page with two panes side by side and the device's activity.
    Serve(cli::serve::ServeArgs),
    /// Golden vectors: generate, check (exit 3 value, 4 timing-only difference), regenerate.
    Vectors(cli::vectors::VectorsArgs),
    /// Write a scene's mesh as .3ds, .obj (+ .mtl) or .ply, upright in that format's convention.
    Export(cli::export::ExportArgs),
    /// RTL support: the Verilog parameter header of a device file.
    Rtl(cli::rtl::RtlArgs),
    /// Per-unit area of a device from Yosys synthesis (committed table; NAND2 equivalents).
    Area(cli::area::AreaArgs),
}

fn main() {
    // A reader that closes the pipe early (`shadesim simulate --json | head`) ends the
    // process quietly, as it does other command-line tools, instead of a panic in `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread or output exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result: anyhow::Result<i32> = match cli.cmd {
        Cmd::Render(a) => cli::render::run(&a),
        Cmd::Compare(a) => cli::compare::run(&a),
        Cmd::Units(a) => cli::units::run(&a),
        Cmd::Scenes(a) => cli::scenes::run(&a),
        Cmd::Simulate(a) => cli::simulate::run(&a),
        Cmd::Verify(a) => cli::verify::run(&a),
        Cmd::Bench(a) => cli::bench::run(&a),
        Cmd::Sweep(a) => cli::sweep::run(&a),
        Cmd::Reproduce(a) => cli::reproduce::run(&a),
        Cmd::Throughput(a) => cli::throughput::run(&a),
        Cmd::Stress(a) => cli::stress::run(&a),
        Cmd::Vectors(a) => cli::vectors::run(&a),
        Cmd::Serve(a) => cli::serve::run(&a),
        Cmd::Export(a) => cli::export::run(&a),
        Cmd::Rtl(a) => cli::rtl::run(&a),
        Cmd::Area(a) => cli::area::run(&a),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {}", cli::one_sentence(&e));
            std::process::exit(2);
        }
    }
}
