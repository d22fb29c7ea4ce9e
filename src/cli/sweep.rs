//! `shadesim sweep`: a grid of device parameters over all cores, resumable (docs/sweep.md).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use shadesim::bench::sweep::{self, SweepPlan};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

use super::common::{load_scene, SceneArgs};

/// Arguments of `sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Base device file (default: the built-in hw/midline4.json).
    #[arg(long)]
    hw: Option<PathBuf>,
    /// PATH=v1,v2,…: a dotted field of the device file and its values (repeatable; the first is
    /// the outermost loop). Bare `lanes` means `timing.lanes`.
    #[arg(long, required = true)]
    param: Vec<String>,
    /// Shading method.
    #[arg(long, value_enum, default_value_t = Method::Adaptive)]
    method: Method,
    /// How Phong pixels are normalised.
    #[arg(long, value_enum, default_value_t = Normalize::Znorm)]
    normalize: Normalize,
    /// Classifier of the adaptive method.
    #[arg(long, value_enum, default_value_t = ClassifierKind::Thesis)]
    classifier: ClassifierKind,
    /// Results, one JSON line per point; an existing file is resumed.
    #[arg(long, default_value = "sweep.jsonl")]
    out: PathBuf,
    /// CSV of the results (default: the --out path with .csv).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Plot (default: the --out path with .svg; a PNG is written beside it).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `sweep`.
pub fn run(a: &SweepArgs) -> Result<i32> {
    let scene = load_scene(&a.scene)?;
    let (base, base_name) = match &a.hw {
        Some(p) => {
            // Validate the base file first so that its own errors name it.
            shadesim::hw::DeviceFile::load(p)?;
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not JSON", p.display()))?;
            (v, p.display().to_string())
        }
        None => (
            serde_json::to_value(shadesim::hw::DeviceFile::builtin_default())?,
            "hw/midline4.json (built in)".to_string(),
        ),
    };
    let params = a
        .param
        .iter()
        .map(|p| sweep::parse_param(p))
        .collect::<Result<Vec<_>, _>>()?;
    let plan = SweepPlan {
        base,
        base_name,
        scene_name: a.scene.scene.clone(),
        scene,
        cfg: ShadeConfig {
            method: a.method,
            normalize: a.normalize,
            classifier: a.classifier,
        },
        params,
    };
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let pb = super::bench::bar(0, "sweep");
    let summary = sweep::run_sweep(&plan, &a.out, threads, &|done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    pb.finish_and_clear();
    let rows = sweep::read_results(&a.out)?;
    let csv = a.csv.clone().unwrap_or_else(|| a.out.with_extension("csv"));
    shadesim::util::write_atomic(&csv, sweep::to_csv(&plan, &rows).as_bytes())
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let plot = a
        .plot
        .clone()
        .unwrap_or_else(|| a.out.with_extension("svg"));
    let files = shadesim::bench::write_figure(&sweep::sweep_figure(&plan, &rows), &plot)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "sweep: {} points ({} already done, {} computed) on {} threads in {:.2} s",
            summary.points,
            summary.resumed,
            summary.computed,
            summary.threads,
            summary.wall_seconds
        );
        println!(
            "results {} (host times in {}); CSV {}; plot {}",
            summary.jsonl,
            summary.host_file,
            csv.display(),
            files.join(", ")
        );
    }
    Ok(0)
}
