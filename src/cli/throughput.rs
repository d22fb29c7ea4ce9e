//! `shadesim throughput`: host speed of the reference rasterizer (SPEC §9) or of the device.
//!
//! The scene is loaded and projected once. `--model reference` runs
//! `raster::reference::render` once as a warm-up and `--repeat` times under the clock, on the
//! calling thread only; the figure is shaded fragments (covered pixels of shaded triangles,
//! before the depth test) per second. `--model device` interleaves, in every round, the
//! reference render, the device without fast-forward and the device with it, and reports the
//! device's speed as ratios to the reference taken round by round (docs/performance.md).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;

use shadesim::device::{self, DeviceOutput, RunOptions};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

use super::common::{load_device, load_scene, screen_of, SceneArgs};

/// Which renderer to time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BenchModel {
    /// The fixed-point reference rasterizer.
    Reference,
    /// The cycle-level device, against the reference on the same scene and method.
    Device,
}

/// Arguments of `throughput`.
#[derive(Args, Debug)]
pub struct ThroughputArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Shading method (default: phong for the reference model; adaptive for the device, as
    /// `simulate`).
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// How Phong pixels are normalised (default: exact for the reference model; znorm for the
    /// device, as `simulate`).
    #[arg(long, value_enum)]
    normalize: Option<Normalize>,
    /// Classifier of the adaptive method.
    #[arg(long, value_enum, default_value_t = ClassifierKind::Thesis)]
    classifier: ClassifierKind,
    /// Renderer to time.
    #[arg(long, value_enum, default_value_t = BenchModel::Reference)]
    model: BenchModel,
    /// Device file (its functional section sets the formats; default: the built-in
    /// hw/midline4.json).
    #[arg(long)]
    hw: Option<PathBuf>,
    /// Timed renders (device model: rounds) after one untimed warm-up.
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

/// The shading configuration: the defaults of `render` for the reference model, of `simulate`
/// for the device model, so `throughput --model device` times what `simulate` runs.
fn shade_config(a: &ThroughputArgs) -> ShadeConfig {
    let (method, normalize) = match a.model {
        BenchModel::Reference => (Method::Phong, Normalize::Exact),
        BenchModel::Device => (Method::Adaptive, Normalize::Znorm),
    };
    ShadeConfig {
        method: a.method.unwrap_or(method),
        normalize: a.normalize.unwrap_or(normalize),
        classifier: a.classifier,
    }
}

/// Runs `throughput`.
pub fn run(a: &ThroughputArgs) -> Result<i32> {
    if a.repeat == 0 {
        bail!("--repeat 0: at least one timed render is needed");
    }
    let scene = load_scene(&a.scene)?;
    let dev = load_device(a.hw.as_ref())?;
    let cfg = shade_config(a);
    if a.model == BenchModel::Device {
        return run_device(a, &scene, &dev, &cfg);
    }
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

/// Median, minimum and maximum of one figure over the rounds.
#[derive(Serialize, Clone, Copy)]
struct Spread {
    median: f64,
    min: f64,
    max: f64,
}

impl Spread {
    /// The spread of a non-empty list.
    fn of(v: &[f64]) -> Spread {
        Spread {
            median: median(v),
            min: v.iter().cloned().fold(f64::INFINITY, f64::min),
            max: v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// The reference render's figures in `throughput --model device --json`.
#[derive(Serialize)]
struct ReferenceVariant {
    fragments: u64,
    seconds: Spread,
    mfrag_per_s: Spread,
}

/// One device variant's figures in `throughput --model device --json`.
#[derive(Serialize)]
struct DeviceVariant {
    fast_forward: bool,
    cycles_skipped: u64,
    /// `device::run` under the wall clock: `Device::new` and the loop.
    seconds: Spread,
    /// The loop alone, as the device measures it (`DeviceStats::host_seconds`).
    loop_seconds: Spread,
    mcycles_per_s: Spread,
    mcycles_per_s_loop: Spread,
    mfrag_per_s: Spread,
    mfrag_per_s_loop: Spread,
}

/// Device ÷ reference fragments per host second: the median of the per-round ratios.
#[derive(Serialize)]
struct Ratios {
    no_ff: f64,
    no_ff_loop: f64,
    ff: f64,
    ff_loop: f64,
}

/// The result of `throughput --model device --json` (fields: docs/performance.md).
#[derive(Serialize)]
struct DeviceThroughputJson {
    scene: String,
    model: BenchModel,
    device: String,
    method: String,
    width: u32,
    height: u32,
    repeat: u32,
    cycles: u64,
    fragments: u64,
    ff_identical: bool,
    reference: ReferenceVariant,
    device_no_ff: DeviceVariant,
    device_ff: DeviceVariant,
    ratio: Ratios,
    threads: u32,
    cores: usize,
    cpu_model: String,
}

/// One device run, timed end to end (`Device::new` included).
fn time_device(
    scene: &shadesim::scene::Scene,
    screen: &shadesim::scene::screen::ScreenMesh,
    dev: &shadesim::hw::DeviceFile,
    cfg: &ShadeConfig,
    no_fast_forward: bool,
) -> Result<(DeviceOutput, f64)> {
    let mut opts = RunOptions {
        no_fast_forward,
        watchdog: None,
        probes: Vec::new(),
        debug_pixel: None,
        fault: None,
        tick_every_unit: false,
        writers: false,
    };
    let t0 = Instant::now();
    let out = device::run(scene, screen, dev, cfg, &mut opts)?;
    Ok((out, t0.elapsed().as_secs_f64()))
}

/// Fails unless the fast-forward run drained in the same cycles to the same framebuffer.
fn check_same(no_ff: &DeviceOutput, ff: &DeviceOutput, when: &str) -> Result<()> {
    if no_ff.stats.cycles != ff.stats.cycles {
        bail!(
            "the device took {} cycles without fast-forward but {} with it ({when}), so fast-forward changes the timing",
            no_ff.stats.cycles,
            ff.stats.cycles
        );
    }
    if no_ff.image.pixels.len() != ff.image.pixels.len() || no_ff.depth.len() != ff.depth.len() {
        bail!("the device's framebuffer with fast-forward has a different size from the one without it ({when})");
    }
    let w = no_ff.image.width.max(1) as usize;
    let differs = no_ff
        .image
        .pixels
        .iter()
        .zip(&ff.image.pixels)
        .zip(no_ff.depth.iter().zip(&ff.depth))
        .position(|((a, b), (da, db))| a != b || da != db);
    if let Some(i) = differs {
        bail!(
            "the device's framebuffer with fast-forward differs from the one without it at pixel ({}, {}) ({when})",
            i % w,
            i / w
        );
    }
    Ok(())
}

/// Runs `throughput --model device`: reference, device without and with fast-forward,
/// interleaved in every round so that a change of machine load hits all three alike.
fn run_device(
    a: &ThroughputArgs,
    scene: &shadesim::scene::Scene,
    dev: &shadesim::hw::DeviceFile,
    cfg: &ShadeConfig,
) -> Result<i32> {
    let screen = screen_of(scene, dev);
    let func = &dev.functional;
    // Warm-up of each variant: code paged in, allocator settled; also the baseline outputs.
    let warm_ref = shadesim::raster::reference::render(scene, &screen, func, cfg)?;
    let ref_fragments = warm_ref.stats.pixels;
    drop(warm_ref);
    let (base, _) = time_device(scene, &screen, dev, cfg, true)?;
    let (warm_ff, _) = time_device(scene, &screen, dev, cfg, false)?;
    check_same(&base, &warm_ff, "warm-up")?;
    let skipped = warm_ff.stats.cycles_skipped;
    drop(warm_ff);
    let cycles = base.stats.cycles;
    let fragments = base.stats.pixels;
    let n = a.repeat as usize;
    let (mut ref_s, mut nf_s, mut nf_loop, mut ff_s, mut ff_loop) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for r in 0..a.repeat {
        let t0 = Instant::now();
        let out = shadesim::raster::reference::render(scene, &screen, func, cfg)?;
        ref_s.push(t0.elapsed().as_secs_f64());
        std::hint::black_box(&out);
        drop(out);
        let (nf, s) = time_device(scene, &screen, dev, cfg, true)?;
        nf_s.push(s);
        nf_loop.push(nf.stats.host_seconds);
        let when = format!("round {}", r + 1);
        check_same(&base, &nf, &when)?;
        drop(nf);
        let (ff, s) = time_device(scene, &screen, dev, cfg, false)?;
        ff_s.push(s);
        ff_loop.push(ff.stats.host_seconds);
        check_same(&base, &ff, &when)?;
        drop(ff);
    }
    let per_s = |count: u64, secs: &[f64]| -> Vec<f64> {
        secs.iter()
            .map(|&s| count as f64 / s.max(1e-12) / 1e6)
            .collect()
    };
    let ref_rate = per_s(ref_fragments, &ref_s);
    // Per round, so a load change between rounds cancels in the ratio.
    let ratio = |secs: &[f64]| -> f64 {
        let r: Vec<f64> = per_s(fragments, secs)
            .iter()
            .zip(&ref_rate)
            .map(|(d, r)| d / r)
            .collect();
        median(&r)
    };
    let variant = |ff: bool, secs: &[f64], loops: &[f64]| DeviceVariant {
        fast_forward: ff,
        cycles_skipped: if ff { skipped } else { 0 },
        seconds: Spread::of(secs),
        loop_seconds: Spread::of(loops),
        mcycles_per_s: Spread::of(&per_s(cycles, secs)),
        mcycles_per_s_loop: Spread::of(&per_s(cycles, loops)),
        mfrag_per_s: Spread::of(&per_s(fragments, secs)),
        mfrag_per_s_loop: Spread::of(&per_s(fragments, loops)),
    };
    let j = DeviceThroughputJson {
        scene: scene.name.clone(),
        model: a.model,
        device: base.stats.device.clone(),
        method: cfg.label(),
        width: scene.width,
        height: scene.height,
        repeat: a.repeat,
        cycles,
        fragments,
        ff_identical: true,
        reference: ReferenceVariant {
            fragments: ref_fragments,
            seconds: Spread::of(&ref_s),
            mfrag_per_s: Spread::of(&ref_rate),
        },
        device_no_ff: variant(false, &nf_s, &nf_loop),
        device_ff: variant(true, &ff_s, &ff_loop),
        ratio: Ratios {
            no_ff: ratio(&nf_s),
            no_ff_loop: ratio(&nf_loop),
            ff: ratio(&ff_s),
            ff_loop: ratio(&ff_loop),
        },
        threads: 1,
        cores: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        cpu_model: shadesim::util::cpu_model(),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print_device(&j);
    }
    Ok(0)
}

/// Prints the readable form of `throughput --model device`.
fn print_device(j: &DeviceThroughputJson) {
    println!(
        "{} {}x{} on device {}, method {}, 1 thread; {} rounds of reference, device, device with fast-forward",
        j.scene, j.width, j.height, j.device, j.method, j.repeat
    );
    println!("  machine: {} ({} cores available)", j.cpu_model, j.cores);
    println!(
        "  cycles {} ({} skipped by fast-forward; same cycles and framebuffer with and without it)",
        j.cycles, j.device_ff.cycles_skipped
    );
    println!(
        "  fragments: device {}, reference {}",
        j.fragments, j.reference.fragments
    );
    let s = |x: &Spread| format!("median {:.6}, min {:.6}, max {:.6}", x.median, x.min, x.max);
    let m = |x: &Spread| {
        format!(
            "median {:.3} (range {:.3} to {:.3})",
            x.median, x.min, x.max
        )
    };
    println!("  reference render seconds: {}", s(&j.reference.seconds));
    println!("  reference M fragments/s: {}", m(&j.reference.mfrag_per_s));
    for (name, v) in [
        ("no fast-forward", &j.device_no_ff),
        ("fast-forward", &j.device_ff),
    ] {
        println!("  device, {name}:");
        println!("    seconds, end to end: {}", s(&v.seconds));
        println!("    seconds, loop:       {}", s(&v.loop_seconds));
        println!("    M cycles/s, loop:       {}", m(&v.mcycles_per_s_loop));
        println!("    M cycles/s, end to end: {}", m(&v.mcycles_per_s));
        println!("    M fragments/s, loop:       {}", m(&v.mfrag_per_s_loop));
        println!("    M fragments/s, end to end: {}", m(&v.mfrag_per_s));
    }
    println!("  device ÷ reference fragments/s (median of per-round ratios):");
    println!(
        "    no fast-forward: {:.3} (loop), {:.3} (end to end)",
        j.ratio.no_ff_loop, j.ratio.no_ff
    );
    println!(
        "    fast-forward:    {:.3} (loop), {:.3} (end to end)",
        j.ratio.ff_loop, j.ratio.ff
    );
}
