//! `shadesim compare A.png B.png [--json] [--diff D.png]`: NMSE and the rest of SPEC §2.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use shadesim::metrics::{compare, diff_heatmap, ComparisonJson, Image};

/// Arguments of `compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The reference image (PNG).
    pub reference: PathBuf,
    /// The image to compare against the reference (PNG).
    pub test: PathBuf,
    /// Print the result as JSON (schema in docs/metrics.md).
    #[arg(long)]
    pub json: bool,
    /// Also write a difference heat-map PNG here.
    #[arg(long, value_name = "FILE")]
    pub diff: Option<PathBuf>,
}

/// Runs `compare`; any verdict is success (exit 0).
pub fn run(args: &CompareArgs) -> anyhow::Result<i32> {
    let a = Image::load_png(&args.reference)?;
    let b = Image::load_png(&args.test)?;
    let c = compare(&a, &b).with_context(|| {
        format!(
            "cannot compare {} with the reference {}",
            args.test.display(),
            args.reference.display()
        )
    })?;
    if let Some(path) = &args.diff {
        diff_heatmap(&a, &b).save_png(path)?;
    }
    if args.json {
        let doc = ComparisonJson::new(
            &c,
            &args.reference.display().to_string(),
            &args.test.display().to_string(),
            a.width,
            a.height,
        );
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        let nmse = match c.nmse {
            Some(v) => format!("{v:.4e}"),
            None => "undefined (black reference, non-black test)".to_string(),
        };
        let psnr = if c.psnr_db.is_finite() {
            format!("{:.2} dB", c.psnr_db)
        } else {
            "inf (identical)".to_string()
        };
        let share = if c.pixels == 0 {
            0.0
        } else {
            100.0 * c.differing_pixels as f64 / c.pixels as f64
        };
        println!("reference    {}", args.reference.display());
        println!(
            "test         {} ({}x{})",
            args.test.display(),
            a.width,
            a.height
        );
        println!("NMSE         {nmse}");
        println!("verdict      {}", c.verdict);
        println!("PSNR         {psnr}");
        println!(
            "max error    {} of 255 (largest channel difference)",
            c.max_abs_error
        );
        println!(
            "differing    {} of {} pixels ({share:.2} %)",
            c.differing_pixels, c.pixels
        );
        println!(
            "background   {}",
            if c.background_included {
                "included (every pixel counted)"
            } else {
                "excluded"
            }
        );
        if let Some(path) = &args.diff {
            println!("heat-map     {}", path.display());
        }
    }
    Ok(0)
}
