//! `shadesim render`: one image from the ideal, reference or device model.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::{Args, ValueEnum};
use serde::Serialize;

use shadesim::raster::RenderStats;

use super::common::{
    check_output_path, check_png_path, load_device, load_scene, refuse_slerp, screen_of, SceneArgs,
    ShadeArgs,
};

/// Which renderer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// f64 shading on the snapped geometry (ground truth).
    Ideal,
    /// The fixed-point reference rasterizer (golden model).
    Reference,
    /// The cycle-level device.
    Device,
}

/// Arguments of `render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    shade: ShadeArgs,
    /// Renderer.
    #[arg(long, value_enum, default_value_t = Model::Reference)]
    model: Model,
    /// Device file (functional formats for reference; everything for device).
    #[arg(long)]
    hw: Option<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// The serialized summary of `render --json`.
#[derive(Serialize)]
struct RenderJson<'a> {
    scene: &'a str,
    model: Model,
    method: String,
    width: u32,
    height: u32,
    out: String,
    render_seconds: f64,
    stats: &'a RenderStats,
    roots_per_phong_pixel: f64,
}

/// Runs `render`.
pub fn run(a: &RenderArgs) -> Result<i32> {
    // Before the work, so a bad path does not cost a whole render.
    check_output_path(&a.out, "--out")?;
    check_png_path(&a.out, "--out")?;
    match a.model {
        Model::Ideal => {}
        Model::Reference => refuse_slerp(a.shade.normalize, "the reference")?,
        Model::Device => refuse_slerp(a.shade.normalize, "the device")?,
    }
    let scene = load_scene(&a.scene)?;
    let dev = load_device(a.hw.as_ref())?;
    let cfg = a.shade.config();
    let screen = screen_of(&scene, &dev);
    let t0 = Instant::now();
    let (image, stats) = match a.model {
        Model::Ideal => shadesim::raster::ideal::render(&scene, &screen, &cfg)?,
        Model::Reference => {
            let out = shadesim::raster::reference::render(&scene, &screen, &dev.functional, &cfg)?;
            (out.image, out.stats)
        }
        Model::Device => render_device(&scene, &screen, &dev, &cfg)?,
    };
    let secs = t0.elapsed().as_secs_f64();
    // A write that fails despite the check above (disk full, a race) is reported after the
    // summary, so the render is not lost; the image error names the file itself.
    let written = image.save_png(&a.out);
    if a.json {
        let j = RenderJson {
            scene: &scene.name,
            model: a.model,
            method: cfg.label(),
            width: scene.width,
            height: scene.height,
            out: a.out.display().to_string(),
            render_seconds: secs,
            stats: &stats,
            roots_per_phong_pixel: stats.roots_per_phong_pixel(),
        };
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print_summary(
            &scene.name,
            a.model,
            &cfg.label(),
            scene.width,
            scene.height,
            &stats,
            secs,
        );
    }
    written?;
    if !a.json {
        println!("wrote {}", a.out.display());
    }
    Ok(0)
}

fn render_device(
    scene: &shadesim::scene::Scene,
    screen: &shadesim::scene::screen::ScreenMesh,
    dev: &shadesim::hw::DeviceFile,
    cfg: &shadesim::shade::ShadeConfig,
) -> Result<(shadesim::metrics::Image, RenderStats)> {
    let out = shadesim::device::run(
        scene,
        screen,
        dev,
        cfg,
        &mut shadesim::device::RunOptions::default(),
    )?;
    let d = &out.stats;
    eprintln!(
        "device {}: {} cycles, {:.3} pixels/cycle, {:.1} frames/s at {} MHz (shadesim simulate for the full statistics)",
        dev.name, d.cycles, d.pixels_per_cycle, d.frames_per_second, d.clock_mhz
    );
    let stats = device_render_stats(d, screen);
    Ok((out.image, stats))
}

/// The device's statistics in the form of a renderer's (triangles per class, fragments, skipped
/// work), so `render` and the viewer report every model alike.
pub fn device_render_stats(
    d: &shadesim::device::DeviceStats,
    screen: &shadesim::scene::screen::ScreenMesh,
) -> RenderStats {
    let t = &d.triangles;
    RenderStats {
        triangles: shadesim::raster::TriangleCounts {
            input: t.input,
            culled_backface: t.culled_backface,
            culled_offscreen: t.culled_offscreen,
            culled_zero_area: t.culled_zero_area,
            clipped: screen.cull.clipped,
            shaded_flat: t.shaded_flat,
            shaded_gouraud: t.shaded_gouraud,
            shaded_phong: t.shaded_phong,
        },
        pixels: d.pixels,
        writes: d.writes,
        specular_skipped: d.specular_skipped,
        saturations: d.saturations,
        ..RenderStats::default()
    }
}

/// Prints the human summary of a render.
pub fn print_summary(
    scene: &str,
    model: Model,
    method: &str,
    w: u32,
    h: u32,
    s: &RenderStats,
    secs: f64,
) {
    let t = &s.triangles;
    println!("{scene} {w}x{h}, {model:?} model, method {method}");
    println!(
        "  triangles: {} in; culled {} back-facing, {} off-screen, {} zero-area; {} from clipping",
        t.input, t.culled_backface, t.culled_offscreen, t.culled_zero_area, t.clipped
    );
    println!(
        "  shaded: {} flat, {} Gouraud, {} Phong",
        t.shaded_flat, t.shaded_gouraud, t.shaded_phong
    );
    if s.pixels_flat + s.pixels_gouraud + s.pixels_phong == s.pixels {
        println!(
            "  fragments: {} shaded ({} flat, {} Gouraud, {} Phong), {} written",
            s.pixels, s.pixels_flat, s.pixels_gouraud, s.pixels_phong, s.writes
        );
    } else {
        println!("  fragments: {} shaded, {} written", s.pixels, s.writes);
    }
    println!(
        "  skipped: {} pow evaluations (specular rounds to 0), {} triangles kept off Phong, {} flat triangles without interpolators",
        s.specular_skipped, s.phong_skipped_triangles, s.interp_skipped_triangles
    );
    let spans = s.znorm_spans_recurrence
        + s.znorm_spans_ends_only
        + s.znorm_spans_antiparallel
        + s.znorm_spans_depth_limit;
    if spans > 0 {
        println!(
            "  z-recurrence spans: {} recurred (mean {:.2} levels), {} one- or two-pixel, {} antiparallel fallback, {} depth-limit fallback",
            s.znorm_spans_recurrence,
            s.znorm_levels as f64 / s.znorm_spans_recurrence.max(1) as f64,
            s.znorm_spans_ends_only,
            s.znorm_spans_antiparallel,
            s.znorm_spans_depth_limit
        );
    }
    println!(
        "  square roots: {} ({:.3} per Phong fragment); saturations {}",
        s.roots,
        s.roots_per_phong_pixel(),
        s.saturations
    );
    println!(
        "  render time {:.3} s ({:.1} M fragments/s)",
        secs,
        s.pixels as f64 / secs.max(1e-9) / 1e6
    );
}
