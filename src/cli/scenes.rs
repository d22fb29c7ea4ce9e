//! `shadesim scenes`: the built-in scenes with their triangle counts and resolutions.

use anyhow::Context;
use clap::Args as ClapArgs;
use shadesim::scene::file::{builtin_names, resolve};

/// Arguments of `shadesim scenes`.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One row of the listing.
#[derive(serde::Serialize)]
struct Row {
    name: &'static str,
    description: &'static str,
    triangles: usize,
    width: u32,
    height: u32,
    default: bool,
}

/// Lists the built-in scenes; returns the exit code.
pub fn run(args: &Args) -> anyhow::Result<i32> {
    let mut rows = Vec::new();
    for &(name, description) in builtin_names() {
        let (scene, _) = resolve(name).with_context(|| format!("built-in scene `{name}`"))?;
        rows.push(Row {
            name,
            description,
            triangles: scene.mesh.triangles.len(),
            width: scene.width,
            height: scene.height,
            default: name == shadesim::scene::builtin::DEFAULT_SCENE,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "{:<14} {:>9} {:>11}  description",
            "name", "triangles", "resolution"
        );
        for r in &rows {
            let res = format!("{}x{}", r.width, r.height);
            let mark = if r.default { " (default)" } else { "" };
            println!(
                "{:<14} {:>9} {:>11}  {}{}",
                r.name, r.triangles, res, r.description, mark
            );
        }
    }
    Ok(0)
}
