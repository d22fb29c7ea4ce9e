//! `shadesim vectors`: generate, check and regenerate golden vectors (docs/vectors.md).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

use shadesim::vectors::{self, SceneSpec};

use super::common::{check_output_dir, parse_size, refuse_slerp, ShadeArgs};

/// Arguments of `vectors`.
#[derive(Args, Debug)]
pub struct VectorsArgs {
    #[command(subcommand)]
    cmd: VCmd,
}

#[derive(Subcommand, Debug)]
enum VCmd {
    /// Run a scene on the device and write every unit's streams, the framebuffer and a manifest.
    Generate {
        /// Built-in scene name or scene/mesh file.
        #[arg(long, default_value = "teapot")]
        scene: String,
        /// Image size WxH.
        #[arg(long, value_name = "WxH", default_value = "64x64")]
        size: String,
        /// Device file.
        #[arg(long)]
        hw: PathBuf,
        #[command(flatten)]
        shade: ShadeArgs,
        /// Output directory (the set).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the unit-level corner-case and seeded random set.
    Units {
        /// Device file (its functional section).
        #[arg(long)]
        hw: PathBuf,
        /// Scene supplying the per-frame constants (light, material).
        #[arg(long, default_value = "teapot")]
        scene: String,
        /// RNG seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Regenerate DIR (a set or a directory of sets) and compare: exit 0 equal, 3 a value
    /// differs (or a file is missing or extra), 4 only timing differs, 2 an error.
    Check {
        /// A set, or a directory of sets.
        dir: PathBuf,
    },
    /// Rewrite every set under DIR in place from its manifest and embedded device.json.
    Regenerate {
        /// A set, or a directory of sets.
        dir: PathBuf,
    },
}

/// How an existing set is replaced, for the sentence about a file in the way of `--out`.
const REPLACE: &str =
    "`shadesim vectors regenerate DIR` rewrites an existing set in place from its manifest";

/// Runs `vectors`.
pub fn run(a: &VectorsArgs) -> Result<i32> {
    match &a.cmd {
        VCmd::Generate {
            scene,
            size,
            hw,
            shade,
            out,
        } => {
            check_output_dir(out, "--out", REPLACE)?;
            refuse_slerp(shade.normalize, "the device")?;
            let text = std::fs::read_to_string(hw)
                .with_context(|| format!("cannot read {}", hw.display()))?;
            let spec = SceneSpec {
                scene: scene.clone(),
                size: parse_size(size)?,
                cfg: shade.config(),
            };
            let m = vectors::generate_scene(&spec, &text, &hw.display().to_string(), out)?;
            println!(
                "{}: {} streams, {} cycles, {} fragments",
                out.display(),
                m.streams.len(),
                m.cycles.unwrap_or(0),
                m.fragments
            );
            Ok(0)
        }
        VCmd::Units {
            hw,
            scene,
            seed,
            out,
        } => {
            check_output_dir(out, "--out", REPLACE)?;
            let text = std::fs::read_to_string(hw)
                .with_context(|| format!("cannot read {}", hw.display()))?;
            let m = vectors::generate_units(&text, &hw.display().to_string(), scene, *seed, out)?;
            println!(
                "{}: {} streams, {} cases",
                out.display(),
                m.streams.len(),
                m.fragments
            );
            Ok(0)
        }
        VCmd::Check { dir } => {
            let o = vectors::check(dir)?;
            for d in &o.differences {
                println!("{d}");
            }
            let code = o.exit_code();
            println!(
                "{} set(s) checked, {} differ: {}",
                o.sets.len(),
                o.differences.len(),
                match code {
                    0 => "equal",
                    3 => "VALUE DIFFERENCE (exit 3)",
                    _ => "timing-only difference (exit 4)",
                }
            );
            Ok(code)
        }
        VCmd::Regenerate { dir } => {
            let sets = if dir.join("manifest.json").is_file() {
                vec![dir.clone()]
            } else {
                let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
                    .with_context(|| format!("cannot read {}", dir.display()))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.join("manifest.json").is_file())
                    .collect();
                v.sort();
                v
            };
            for s in &sets {
                vectors::regenerate(s, s)?;
                println!("regenerated {}", s.display());
            }
            Ok(0)
        }
    }
}
