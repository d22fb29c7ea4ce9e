//! `shadesim verify`: the device against the reference, bit for bit, for every method.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use rayon::prelude::*;

use shadesim::device::{self, Fault, RunOptions};
use shadesim::hw::DeviceFile;
use shadesim::raster::reference;
use shadesim::scene::screen::ScreenMesh;
use shadesim::scene::Scene;
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

use super::common::{parse_size, screen_of};

/// Arguments of `verify`.
#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// Scenes to check (repeatable; default: the default scene).
    #[arg(long)]
    scene: Vec<String>,
    /// Check every built-in scene.
    #[arg(long)]
    suite: bool,
    /// Device files (repeatable; default: every shipped device).
    #[arg(long)]
    hw: Vec<PathBuf>,
    /// Image size WxH overriding each scene's.
    #[arg(long, value_name = "WxH")]
    size: Option<String>,
}

/// The shipped device files, built in.
pub fn shipped() -> Vec<DeviceFile> {
    let files = [
        ("hw/baseline.json", include_str!("../../hw/baseline.json")),
        ("hw/midline4.json", include_str!("../../hw/midline4.json")),
        ("hw/parallel4.json", include_str!("../../hw/parallel4.json")),
        ("hw/iterative.json", include_str!("../../hw/iterative.json")),
        ("hw/pipelined.json", include_str!("../../hw/pipelined.json")),
    ];
    files
        .iter()
        .map(|(p, t)| DeviceFile::parse(t, p).expect("shipped device files are valid"))
        .collect()
}

/// Every method verify checks.
pub fn methods() -> Vec<ShadeConfig> {
    let c = |method, normalize, classifier| ShadeConfig {
        method,
        normalize,
        classifier,
    };
    vec![
        c(Method::Flat, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Gouraud, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Phong, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Phong, Normalize::Znorm, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Znorm, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Exact, ClassifierKind::Cone),
    ]
}

/// Runs `verify`; exit code 1 on the first mismatch.
pub fn run(a: &VerifyArgs) -> Result<i32> {
    let mut names: Vec<String> = if a.suite {
        shadesim::scene::file::builtin_names()
            .iter()
            .map(|(n, _)| n.to_string())
            .collect()
    } else {
        a.scene.clone()
    };
    if names.is_empty() {
        names.push("teapot".into());
    }
    let devs: Vec<DeviceFile> = if a.hw.is_empty() {
        shipped()
    } else {
        a.hw.iter()
            .map(|p| DeviceFile::load(p))
            .collect::<Result<_, _>>()?
    };
    let size = a.size.as_deref().map(parse_size).transpose()?;
    let mut scenes = Vec::new();
    for n in &names {
        let (mut s, _) = shadesim::scene::file::resolve(n)?;
        if let Some((w, h)) = size {
            s.width = w;
            s.height = h;
        }
        scenes.push(s);
    }
    let mut jobs = Vec::new();
    for (si, _) in scenes.iter().enumerate() {
        for (di, _) in devs.iter().enumerate() {
            for cfg in methods() {
                jobs.push((si, di, cfg));
            }
        }
    }
    let results: Vec<Result<Option<String>>> = jobs
        .par_iter()
        .map(|&(si, di, cfg)| {
            let (s, d) = (&scenes[si], &devs[di]);
            let screen = screen_of(s, d);
            Ok(match compare(s, &screen, d, &cfg, None)? {
                Err(m) => Some(m),
                Ok((cycles, ppc)) => {
                    println!(
                        "ok  {:<14} {:<10} {:<24} {:>10} cycles {:>6.3} px/cycle",
                        s.name,
                        d.name,
                        cfg.label(),
                        cycles,
                        ppc
                    );
                    None
                }
            })
        })
        .collect();
    let mut bad = 0;
    for r in results {
        if let Some(m) = r? {
            println!("MISMATCH {m}");
            bad += 1;
        }
    }
    if bad > 0 {
        println!("{bad} of {} runs differ from the reference", jobs.len());
        return Ok(1);
    }
    println!("all {} runs bit-exact", jobs.len());
    if scenes.is_empty() {
        bail!("no scene to verify");
    }
    Ok(0)
}

/// One device run against the reference: its cycles and pixels per cycle when the images are
/// equal, else the first differing pixel with the lane and cycle of its last write. `fault` is
/// injected into the device (mutation tests).
fn compare(
    s: &Scene,
    screen: &ScreenMesh,
    d: &DeviceFile,
    cfg: &ShadeConfig,
    fault: Option<Fault>,
) -> Result<std::result::Result<(u64, f64), String>> {
    let r = reference::render(s, screen, &d.functional, cfg)?;
    let mut opts = RunOptions {
        fault,
        ..Default::default()
    };
    let out = device::run(s, screen, d, cfg, &mut opts)?;
    let first = r
        .image
        .pixels
        .iter()
        .zip(&out.image.pixels)
        .position(|(x, y)| x != y);
    let Some(i) = first else {
        return Ok(Ok((out.stats.cycles, out.stats.pixels_per_cycle)));
    };
    // The run is deterministic: the same run again, keeping the writer record (which the
    // bit-exact runs do without), names the lane and cycle of the pixel's last write.
    let mut opts = RunOptions {
        fault,
        writers: true,
        ..Default::default()
    };
    let again = device::run(s, screen, d, cfg, &mut opts)?;
    let (lane, cycle) = match &again.writers {
        Some(rec) if again.image == out.image => (rec.lane[i], rec.cycle.get(i)),
        _ => bail!(
            "{} on {}, {}: a second run of the device gave a different image",
            s.name,
            d.name,
            cfg.label()
        ),
    };
    let w = s.width as usize;
    Ok(Err(format!(
        "{} on {}, {}: first differing pixel ({},{}): reference {:?}, device {:?}, written by lane {} at cycle {}",
        s.name,
        d.name,
        cfg.label(),
        i % w,
        i / w,
        r.image.pixels[i],
        out.image.pixels[i],
        if lane == u8::MAX { "none".to_string() } else { lane.to_string() },
        cycle
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mismatch_names_the_pixel_lane_and_cycle_of_the_last_write() {
        let (mut s, _) = shadesim::scene::file::resolve("sphere").unwrap();
        (s.width, s.height) = (96, 96);
        let d = shipped()
            .into_iter()
            .find(|d| d.name == "midline4")
            .unwrap();
        let screen = screen_of(&s, &d);
        let cfg = methods()[1];
        assert!(compare(&s, &screen, &d, &cfg, None).unwrap().is_ok());
        let m = compare(&s, &screen, &d, &cfg, Some(Fault::EdgeWalkerOffByOne))
            .unwrap()
            .expect_err("the injected off-by-one must be caught");
        // The pixel named is the first that differs, and its writer is the record's.
        let at = m.split("first differing pixel (").nth(1).unwrap();
        let (x, y) = at.split_once(')').unwrap().0.split_once(',').unwrap();
        let i = y.parse::<usize>().unwrap() * 96 + x.parse::<usize>().unwrap();
        let mut opts = RunOptions {
            fault: Some(Fault::EdgeWalkerOffByOne),
            writers: true,
            ..Default::default()
        };
        let bad = device::run(&s, &screen, &d, &cfg, &mut opts).unwrap();
        let rec = bad.writers.unwrap();
        let lane = match rec.lane[i] {
            u8::MAX => "none".to_string(),
            l => l.to_string(),
        };
        let tail = format!("written by lane {lane} at cycle {}", rec.cycle.get(i));
        assert!(m.ends_with(&tail), "{m} (expected ...{tail})");
    }
}
