//! `shadesim export`: a scene's mesh to a .3ds, .obj (+ .mtl) or .ply file (docs/export.md).

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use shadesim::scene::export::{
    export_scene, write_files, ExportFormat, ExportOptions, SMOOTHING_TOLERANCE_DEG,
};

/// Arguments of `export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// A built-in scene name (see `shadesim scenes`), a scene .json, or a mesh (.obj/.3ds/.ply).
    #[arg(long, default_value = "teapot")]
    scene: String,
    /// Output file: .3ds, .obj (its .mtl is written beside it) or .ply. Replaced if it exists.
    #[arg(long)]
    out: PathBuf,
    /// Write PLY as ascii instead of binary little-endian.
    #[arg(long)]
    ascii: bool,
}

/// Exports the scene's mesh; returns the exit code.
pub fn run(a: &ExportArgs) -> Result<i32> {
    // The cheap checks first, before a possibly large scene is built.
    let Some(format) = ExportFormat::from_path(&a.out) else {
        bail!(
            "--out {}: the export format is unknown; the extension must be .3ds, .obj or .ply",
            a.out.display()
        );
    };
    if a.ascii && format != ExportFormat::Ply {
        bail!(
            "--ascii applies only to .ply output, not to {} ({})",
            format.name(),
            a.out.display()
        );
    }
    let (scene, warnings) = shadesim::scene::file::resolve(&a.scene)?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let ex = export_scene(&scene, &a.out, &ExportOptions { ply_ascii: a.ascii })?;
    write_files(&ex)?;
    let up = scene.camera.up.normalize();
    let axis = match format {
        ExportFormat::ThreeDs => "+z",
        _ => "+y",
    };
    let files: Vec<String> = ex
        .files
        .iter()
        .map(|f| f.path.display().to_string())
        .collect();
    println!(
        "wrote {}: {} {} triangles, {} vertices, {} object{}; scene up ({:.3}, {:.3}, {:.3}) -> {axis}",
        files.join(" and "),
        format.name(),
        ex.triangles,
        ex.vertices,
        ex.objects,
        if ex.objects == 1 { "" } else { "s" },
        up.x,
        up.y,
        up.z,
    );
    if let Some(s) = ex.smoothing {
        println!(
            "smoothing groups ({}, {} bit{}): {} of the {} corners whose normals came from smoothing re-derive within {SMOOTHING_TOLERANCE_DEG}° (worst {:.2}°); {} of all {} corners do",
            if s.kept_scene_masks {
                "the scene's own"
            } else {
                "derived from the normals"
            },
            s.bits_used,
            if s.bits_used == 1 { "" } else { "s" },
            s.smoothed_within,
            s.smoothed,
            s.max_smoothed_deg,
            s.within,
            s.corners,
        );
    }
    Ok(0)
}
