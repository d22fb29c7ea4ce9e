//! `shadesim throughput`: times the reference rasterizer alone (SPEC §9).
//!
//! The scene is loaded and projected once; `raster::reference::render` then runs once as a
//! warm-up and `--repeat` times under the clock, on the calling thread only. The figure is
//! shaded fragments (covered pixels of shaded triangles, before the depth test) per second.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;

use super::common::{load_device, load_scene, screen_of, SceneArgs, ShadeArgs};

/// Which renderer to time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchModel {
    /// The fixed-point reference rasterizer.
    Reference,
}

/// Arguments of `throughput`.
#[derive(Args, Debug)]
pub struct ThroughputArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    shade: ShadeArgs,
    /// Renderer to time.
    #[arg(long, value_enum, default_value_t = BenchModel::Reference)]
    model: BenchModel,
    /// Device file (its functional section sets the formats).
    #[arg(long)]
    hw: Option<PathBuf>,
    /// Timed renders after one untimed warm-up.
    #[arg(long, default_value_t = 5)]
    repeat: u32,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// The result of `throughput --json`.
#[derive(Serialize)]
struct ThroughputJson {
    scene: String,
    model: BenchModel,
    method: String,
    width: u32,
    height: u32,
    repeat: u32,
    fragments: u64,
    seconds_median: f64,
    seconds_min: f64,
    seconds_max: f64,
    mfrag_per_s_median: f64,
    mfrag_per_s_min: f64,
    mfrag_per_s_max: f64,
    threads: u32,
    cores: usize,
}

/// Median of a non-empty list (mean of the middle two for an even count).
fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    }
}

/// Runs `throughput`.
pub fn run(a: &ThroughputArgs) -> Result<i32> {
    if a.repeat == 0 {
        bail!("--repeat 0: at least one timed render is needed");
    }
    let scene = load_scene(&a.scene)?;
    let dev = load_device(a.hw.as_ref())?;
    let cfg = a.shade.config();
    let screen = screen_of(&scene, &dev);
    let func = &dev.functional;
    // Warm-up: page in the code, and let the allocator settle on the framebuffer's size.
    let warm = shadesim::raster::reference::render(&scene, &screen, func, &cfg)?;
    let fragments = warm.stats.pixels;
    drop(warm);
    let mut secs = Vec::with_capacity(a.repeat as usize);
    for _ in 0..a.repeat {
        let t0 = Instant::now();
        let out = shadesim::raster::reference::render(&scene, &screen, func, &cfg)?;
        secs.push(t0.elapsed().as_secs_f64());
        std::hint::black_box(&out);
    }
    let (med, min, max) = (
        median(&secs),
        secs.iter().cloned().fold(f64::INFINITY, f64::min),
        secs.iter().cloned().fold(0.0, f64::max),
    );
    let rate = |s: f64| fragments as f64 / s.max(1e-12) / 1e6;
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let j = ThroughputJson {
        scene: scene.name.clone(),
        model: a.model,
        method: cfg.label(),
        width: scene.width,
        height: scene.height,
        repeat: a.repeat,
        fragments,
        seconds_median: med,
        seconds_min: min,
        seconds_max: max,
        mfrag_per_s_median: rate(med),
        // The fastest render gives the highest rate.
        mfrag_per_s_min: rate(max),
        mfrag_per_s_max: rate(min),
        threads: 1,
        cores,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        println!(
            "{} {}x{}, reference model, method {}, 1 thread ({} cores available)",
            j.scene, j.width, j.height, j.method, cores
        );
        println!("  fragments shaded per render: {}", fragments);
        println!(
            "  render seconds over {} runs: median {:.6}, min {:.6}, max {:.6}",
            a.repeat, med, min, max
        );
        println!(
            "  M fragments/s: median {:.2} (range {:.2} to {:.2})",
            j.mfrag_per_s_median, j.mfrag_per_s_min, j.mfrag_per_s_max
        );
    }
    Ok(0)
}
