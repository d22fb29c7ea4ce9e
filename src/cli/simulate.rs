//! `shadesim simulate`: run a scene through the cycle-level device and report its statistics.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use shadesim::device::probe::PixelTrace;
use shadesim::device::vcd::VcdProbe;
use shadesim::device::{self, DeviceStats, Probe, RunOptions};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

use super::common::{
    check_output_path, check_png_path, load_device, load_scene, refuse_slerp, screen_of, SceneArgs,
};

/// Arguments of `simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Device file (default: the built-in hw/midline4.json).
    #[arg(long)]
    hw: Option<PathBuf>,
    /// Shading method.
    #[arg(long, value_enum, default_value_t = Method::Adaptive)]
    method: Method,
    /// How Phong pixels are normalised.
    #[arg(long, value_enum, default_value_t = Normalize::Znorm)]
    normalize: Normalize,
    /// Classifier of the adaptive method.
    #[arg(long, value_enum, default_value_t = ClassifierKind::Thesis)]
    classifier: ClassifierKind,
    /// Step every cycle instead of jumping over cycles in which nothing can change.
    #[arg(long)]
    no_fast_forward: bool,
    /// Tick every unit every cycle (no naps of idle units): the plain schedule, the same
    /// results, slower. For checking the simulator itself.
    #[arg(long)]
    tick_every_unit: bool,
    /// Cycles without progress before the run ends as a deadlock (overrides the device file).
    #[arg(long)]
    watchdog: Option<u64>,
    /// Write a VCD waveform to this file.
    #[arg(long)]
    vcd: Option<PathBuf>,
    /// Cycle window of the VCD, FROM..TO (default 0..100000).
    #[arg(long, value_name = "FROM..TO", default_value = "0..100000")]
    vcd_window: String,
    /// Follow one pixel through every stage.
    #[arg(long, value_name = "X,Y")]
    debug_pixel: Option<String>,
    /// Write the device's framebuffer as PNG.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the statistics object as JSON (schema: docs/stats.md).
    #[arg(long)]
    json: bool,
}

/// Parses `X,Y`.
pub fn parse_xy(s: &str) -> Result<(u32, u32)> {
    let (x, y) = s
        .split_once(',')
        .with_context(|| format!("--debug-pixel {s}: expected X,Y"))?;
    let x = x
        .trim()
        .parse()
        .with_context(|| format!("--debug-pixel {s}: X is not a whole number"))?;
    let y = y
        .trim()
        .parse()
        .with_context(|| format!("--debug-pixel {s}: Y is not a whole number"))?;
    Ok((x, y))
}

fn parse_window(s: &str) -> Result<(u64, u64)> {
    let (a, b) = s
        .split_once("..")
        .with_context(|| format!("--vcd-window {s}: expected FROM..TO"))?;
    let a: u64 = a
        .trim()
        .parse()
        .with_context(|| format!("--vcd-window {s}: FROM is not a whole number"))?;
    let b: u64 = b
        .trim()
        .parse()
        .with_context(|| format!("--vcd-window {s}: TO is not a whole number"))?;
    if b <= a {
        bail!("--vcd-window {s}: TO must be greater than FROM");
    }
    Ok((a, b))
}

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> Result<i32> {
    // Before the work, so a bad path does not cost a whole simulation.
    if let Some(p) = &a.out {
        check_output_path(p, "--out")?;
        check_png_path(p, "--out")?;
    }
    if let Some(p) = &a.vcd {
        check_output_path(p, "--vcd")?;
    }
    refuse_slerp(a.normalize, "the device")?;
    let scene = load_scene(&a.scene)?;
    let dev = load_device(a.hw.as_ref())?;
    let screen = screen_of(&scene, &dev);
    let cfg = ShadeConfig {
        method: a.method,
        normalize: a.normalize,
        classifier: a.classifier,
    };
    let debug = a.debug_pixel.as_deref().map(parse_xy).transpose()?;
    if let Some((x, y)) = debug {
        if x >= scene.width || y >= scene.height {
            bail!(
                "--debug-pixel {x},{y} lies outside the {}x{} image",
                scene.width,
                scene.height
            );
        }
    }
    let (from, to) = parse_window(&a.vcd_window)?;
    let mut vcd = match &a.vcd {
        Some(p) => {
            let f = std::fs::File::create(p)
                .with_context(|| format!("cannot create {}", p.display()))?;
            Some(VcdProbe::new(std::io::BufWriter::new(f), from, to))
        }
        None => None,
    };
    let mut trace = PixelTrace::default();
    let mut probes: Vec<&mut dyn Probe> = Vec::new();
    if let Some(v) = vcd.as_mut() {
        probes.push(v);
    }
    if debug.is_some() {
        probes.push(&mut trace);
    }
    let mut opts = RunOptions {
        no_fast_forward: a.no_fast_forward,
        watchdog: a.watchdog,
        probes,
        debug_pixel: debug,
        fault: None,
        tick_every_unit: a.tick_every_unit,
        // Only `verify` reports the writer of a pixel.
        writers: false,
    };
    let out = device::run(&scene, &screen, &dev, &cfg, &mut opts)?;
    drop(opts);
    // A write that fails despite the checks above (disk full, a race) is reported after the
    // statistics, so the run is not lost.
    let mut write_error: Option<anyhow::Error> = None;
    if let Some(v) = vcd {
        if let Some(e) = v.error {
            let p = a.vcd.as_ref().map(|p| p.display().to_string());
            write_error = Some(anyhow::anyhow!(
                "cannot write the VCD {}: {e}",
                p.unwrap_or_default()
            ));
        }
    }
    if let (None, Some(p)) = (&write_error, &a.out) {
        // The image error names the file itself; no context, so it is said once.
        if let Err(e) = out.image.save_png(p) {
            write_error = Some(e.into());
        }
    }
    let area = shadesim::rtl::area::table_area(&dev);
    if a.json {
        let mut v = serde_json::to_value(out.stats.json(&scene.name))?;
        if let Some(o) = v.as_object_mut() {
            o.insert(
                "area_nand2".into(),
                area.as_ref().map(|r| r.total_nand2).into(),
            );
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_summary(&scene.name, scene.width, scene.height, &out.stats);
        match &area {
            Some(r) => println!(
                "  area {:.0} NAND2 equivalents ({} unit kinds{}; FIFOs {} bits), {:.3} pixels/cycle per M NAND2",
                r.total_nand2,
                r.units.len(),
                if r.units.iter().any(|u| u.estimated) {
                    ", some estimated"
                } else {
                    ""
                },
                r.storage_bits,
                out.stats.pixels_per_cycle / (r.total_nand2 / 1e6)
            ),
            None => println!(
                "  area: not in the synthesis table for this device (shadesim area --hw FILE --synthesize adds it)"
            ),
        }
        for l in trace.lines() {
            println!("  {l}");
        }
        if debug.is_some() && trace.events.is_empty() {
            println!("  the followed pixel was not covered by any triangle");
        }
    }
    if let Some(e) = write_error {
        return Err(e);
    }
    Ok(0)
}

/// Prints the readable summary.
pub fn print_summary(scene: &str, w: u32, h: u32, s: &DeviceStats) {
    let t = &s.triangles;
    println!(
        "{scene} {w}x{h} on device {}, method {}",
        s.device, s.method
    );
    println!(
        "  cycles {}  fragments {}  written {}  {:.3} pixels/cycle",
        s.cycles, s.pixels, s.writes, s.pixels_per_cycle
    );
    println!(
        "  at {} MHz: {:.1} frames/s, {:.1} Mpixels/s",
        s.clock_mhz, s.frames_per_second, s.mpixels_per_second
    );
    println!(
        "  triangles: {} in, {} culled; shaded {} flat, {} Gouraud, {} Phong; {} lane items ({} empty midline pieces dropped)",
        t.input, t.culled, t.shaded_flat, t.shaded_gouraud, t.shaded_phong, t.items, t.pieces_dropped
    );
    println!("  units (busy / stalled / idle cycles, utilisation):");
    for (n, u) in &s.units {
        let mut why = Vec::new();
        if u.stalled_output_full > 0 {
            why.push(format!("output full {}", u.stalled_output_full));
        }
        if u.stalled_resource > 0 {
            why.push(format!("resource {}", u.stalled_resource));
        }
        if u.stalled_order > 0 {
            why.push(format!("order {}", u.stalled_order));
        }
        let why = if why.is_empty() {
            String::new()
        } else {
            format!("  ({})", why.join(", "))
        };
        println!(
            "    {n:<22} {:>9} {:>9} {:>9}  {:>5.1}%{why}",
            u.busy,
            u.stalled,
            u.idle,
            100.0 * u.utilisation
        );
    }
    println!("  lanes (items, pixels, balance):");
    for (i, l) in s.lanes.iter().enumerate() {
        println!(
            "    lane{i}: {} items, {} pixels, balance {:.2}, znorm spans {}",
            l.items, l.pixels, l.balance, l.znorm_spans
        );
    }
    println!(
        "  saturations {}; pow skipped {}; scoreboard max {} triangles in flight",
        s.saturations, s.specular_skipped, s.scoreboard_max
    );
    println!(
        "  host {:.3} s, {:.2} M simulated cycles/s{}, slowdown {:.0}× against silicon",
        s.host_seconds,
        s.sim_cycles_per_second / 1e6,
        if s.fast_forward {
            " (fast-forward on)"
        } else {
            ""
        },
        s.slowdown
    );
}
