//! `shadesim bench`: run time against error for every shading method (docs/results.md).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use shadesim::bench::{self, BenchPlan, BenchReport};
use shadesim::hw::DeviceFile;
use shadesim::scene::Scene;

/// Arguments of `bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Add 1920×1080, the torus, a real model from tests/data/models and every shipped device.
    #[arg(long)]
    full: bool,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Pareto plot: an SVG at this path and a PNG beside it (or the reverse for a .png path).
    #[arg(long, default_value = "bench.svg")]
    plot: PathBuf,
    /// Host repeats per timing (median and min–max are reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Scenes instead of the default set (repeatable).
    #[arg(long)]
    scene: Vec<String>,
    /// Device files instead of the default set (repeatable).
    #[arg(long)]
    hw: Vec<PathBuf>,
}

/// The real model `--full` adds, looked up beside the crate and beside the working directory.
pub const FULL_MODEL: &str = "tests/data/models/WusonOBJ.obj";

fn find_model() -> Option<String> {
    let here = Path::new(FULL_MODEL);
    if here.exists() {
        return Some(FULL_MODEL.to_string());
    }
    let beside = Path::new(env!("CARGO_MANIFEST_DIR")).join(FULL_MODEL);
    beside.exists().then(|| beside.display().to_string())
}

fn load(spec: &str) -> Result<Scene> {
    let (s, warnings) = shadesim::scene::file::resolve(spec)?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    Ok(s)
}

/// The plan of `bench` for these arguments.
pub fn plan(a: &BenchArgs) -> Result<BenchPlan> {
    let mut names: Vec<String> = if a.scene.is_empty() {
        vec!["teapot".into(), "sphere".into()]
    } else {
        a.scene.clone()
    };
    if a.full && a.scene.is_empty() {
        names.push("teapot_hd".into());
        names.push("torus".into());
        match find_model() {
            Some(m) => names.push(m),
            None => eprintln!("warning: {FULL_MODEL} not found; the real model is left out"),
        }
    }
    let scenes = names.iter().map(|n| load(n)).collect::<Result<Vec<_>>>()?;
    let devices: Vec<DeviceFile> = if !a.hw.is_empty() {
        a.hw.iter()
            .map(|p| DeviceFile::load(p).map_err(anyhow::Error::from))
            .collect::<Result<_>>()?
    } else if a.full {
        bench::shipped_devices()
            .into_iter()
            .map(|(_, d)| d)
            .collect()
    } else {
        ["baseline", "midline4", "parallel4"]
            .iter()
            .map(|n| bench::shipped_device(n).map_err(anyhow::Error::from))
            .collect::<Result<_>>()?
    };
    Ok(BenchPlan {
        scenes,
        devices,
        methods: bench::method_set(),
        repeats: a.repeats.max(3),
    })
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub fn bar(total: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if let Ok(st) = ProgressStyle::with_template(&format!(
        "{what} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {{msg}}"
    )) {
        pb.set_style(st);
    }
    pb
}

/// Runs the bench with a progress bar.
pub fn run_plan(p: &BenchPlan) -> Result<BenchReport> {
    let total = p.scenes.len() * p.methods.len() * (1 + p.devices.len());
    let pb = bar(total as u64, "bench");
    let rep = bench::run_bench(p, &|done, _, what| {
        pb.set_position(done as u64);
        pb.set_message(what.to_string());
    })?;
    pb.finish_and_clear();
    Ok(rep)
}

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> Result<i32> {
    let p = plan(a)?;
    let rep = run_plan(&p)?;
    let files = bench::write_figure(&bench::pareto_figure(&rep), &a.plot)
        .with_context(|| "cannot write the Pareto plot".to_string())?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rep)?);
    } else {
        println!("machine: {}", rep.machine.line());
        print!("{}", bench::table(&rep));
        // Cycles beside cost: each device's datapath area (committed synthesis table).
        for d in &p.devices {
            match shadesim::rtl::area::table_area(d) {
                Some(r) => println!(
                    "area of {}: {:.0} NAND2 equivalents{} (docs/rtl.md)",
                    d.name,
                    r.total_nand2,
                    if r.units.iter().any(|u| u.estimated) {
                        ", some units estimated"
                    } else {
                        ""
                    }
                ),
                None => println!("area of {}: not in the synthesis table", d.name),
            }
        }
        println!(
            "bench wall time {:.1} s; plot: {}",
            rep.wall_seconds,
            files.join(", ")
        );
    }
    Ok(0)
}
