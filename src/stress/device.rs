//! The device-level forms of `span_walk` and `mesh_1m`: the cycle-level device
//! (`device::run`) against the reference, one row per device file (docs/stress.md).

use crate::device::{self, RunOptions};
use crate::raster::reference;
use crate::scene::file::{assemble, Look};
use crate::scene::primitives;
use crate::scene::screen::ScreenTri;
use crate::shade::{Method, Normalize};

use super::memory::{judge_growth, reset_peak, status_bytes, LEVEL, SIDE, SLACK_BYTES};
use super::util::{cfg, g, look_scene, screen_of};
use super::walk::slivers;
use super::{Measured, Variant};

/// `span_walk` on the device: the eight 8192-px slivers through the device's incremental
/// walkers, bit-identical image and depth buffer to the reference's direct evaluation, for
/// Gouraud, Phong and Phong+znorm.
pub fn span_walk(v: &Variant) -> Measured {
    let Some(dev) = v.devices.first() else {
        return Measured::judge(
            f64::NAN,
            0.0,
            "mismatches",
            vec!["no device file".into()],
            String::new(),
        );
    };
    let f = &dev.functional;
    let sm = slivers(f);
    let scene = look_scene(sm.width, sm.height);
    let mut problems = Vec::new();
    let mut bad = 0u64;
    let mut parts = Vec::new();
    for c in [
        cfg(Method::Gouraud, Normalize::Exact),
        cfg(Method::Phong, Normalize::Exact),
        cfg(Method::Phong, Normalize::Znorm),
    ] {
        let r = reference::render(&scene, &sm, f, &c);
        let d = device::run(&scene, &sm, dev, &c, &mut RunOptions::default());
        match (r, d) {
            (Ok(r), Ok(d)) => {
                let n = r
                    .image
                    .pixels
                    .iter()
                    .zip(d.image.pixels.iter())
                    .filter(|(a, b)| a != b)
                    .count() as u64
                    + r.depth
                        .iter()
                        .zip(d.depth.iter())
                        .filter(|(a, b)| a != b)
                        .count() as u64;
                bad += n;
                parts.push(format!(
                    "{}: {n} differences in {} cycles",
                    c.label(),
                    d.stats.cycles
                ));
            }
            (Err(e), _) => problems.push(format!("{}: reference: {e}", c.label())),
            (_, Err(e)) => problems.push(format!("{}: device: {e}", c.label())),
        }
    }
    Measured::judge(
        bad as f64,
        0.0,
        "mismatches",
        problems,
        format!(
            "8 slivers at 8192×64 (spans up to 8192 px): {}",
            parts.join(", ")
        ),
    )
}

/// `mesh_1m` through the device: peak memory O(mesh + framebuffer) whatever the cycle count
/// (the five shipped devices take from one to many cycles per pixel; the bound is the same).
pub fn mesh_1m(v: &Variant) -> Measured {
    let Some(dev) = v.devices.first() else {
        return Measured::judge(
            f64::NAN,
            0.0,
            "bytes",
            vec!["no device file".into()],
            String::new(),
        );
    };
    let f = &dev.functional;
    let base = status_bytes("VmRSS");
    let reset = reset_peak();
    let mesh = primitives::ico_sphere(LEVEL);
    let (nv, nt) = (mesh.positions.len() as u64, mesh.triangles.len() as u64);
    let look = Look {
        resolution: [SIDE, SIDE],
        ..Look::default()
    };
    let scene = match assemble("mesh_1m", mesh, &look) {
        Ok(s) => s,
        Err(e) => return Measured::judge(f64::INFINITY, 0.0, "bytes", vec![e], String::new()),
    };
    let sm = screen_of(&scene, f);
    let c = cfg(Method::Phong, Normalize::Exact);
    let mut problems = Vec::new();
    let (cycles, same) = match (
        device::run(&scene, &sm, dev, &c, &mut RunOptions::default()),
        reference::render(&scene, &sm, f, &c),
    ) {
        (Ok(d), Ok(r)) => (d.stats.cycles, d.image == r.image),
        (Err(e), _) => {
            problems.push(format!("device: {e}"));
            (0, false)
        }
        (_, Err(e)) => {
            problems.push(format!("reference: {e}"));
            (0, false)
        }
    };
    if problems.is_empty() && !same {
        problems.push("device image differs from the reference".into());
    }
    let peak = status_bytes("VmHWM");
    let mesh_bytes = nv * 48 + nt * 12;
    let screen_bytes = nt * std::mem::size_of::<ScreenTri>() as u64;
    // Image and depth, and the reference's copy (7 B/px each; the run keeps no writer record,
    // `RunOptions::writers`).
    let fb_bytes = (SIDE as u64 * SIDE as u64) * (7 + 7);
    let bound = 2 * (mesh_bytes + screen_bytes + fb_bytes) + SLACK_BYTES;
    let mib = |b: u64| g(b as f64 / (1 << 20) as f64);
    let detail = |growth: &str| {
        format!(
            "{cycles} cycles; peak growth {growth} MiB ≤ {} MiB (same bound for every cycle count)",
            mib(bound)
        )
    };
    judge_growth(base, peak, reset, bound, problems, detail)
}
