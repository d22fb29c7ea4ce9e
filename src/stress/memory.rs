//! `mesh_1m`: a mesh of 1.3 M triangles rendered by the reference at 1024×1024, with peak
//! memory held to O(mesh + framebuffer) (SPEC §9).

use crate::raster::reference;
use crate::scene::file::{assemble, Look};
use crate::scene::primitives;
use crate::scene::screen::ScreenTri;
use crate::shade::{Method, Normalize};

use super::util::{cfg, g, screen_of};
use super::{Measured, Outcome, Variant};

/// Icosphere level of the case (20·4^8 = 1 310 720 triangles).
pub const LEVEL: u32 = 8;
/// Image side.
pub const SIDE: u32 = 1024;
/// Fixed allowance on top of twice the data (allocator arenas, thread stacks, rayon).
pub const SLACK_BYTES: u64 = 64 << 20;

/// A field of /proc/self/status in bytes (`VmRSS`, `VmHWM`).
pub fn status_bytes(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the peak-RSS mark (Linux: "5" to /proc/self/clear_refs); false where that fails.
pub fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Runs the case.
pub fn case(v: &Variant) -> Measured {
    let f = &v.func;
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
    let out = reference::render(&scene, &sm, f, &cfg(Method::Phong, Normalize::Exact));
    let peak = status_bytes("VmHWM");
    let mut problems = Vec::new();
    let writes = match &out {
        Ok(o) => o.stats.writes,
        Err(e) => {
            problems.push(format!("reference: {e}"));
            0
        }
    };
    let mesh_bytes = nv * 48 + nt * 12;
    let screen_bytes = nt * std::mem::size_of::<ScreenTri>() as u64;
    let fb_bytes = (SIDE as u64 * SIDE as u64) * 7;
    let bound = 2 * (mesh_bytes + screen_bytes + fb_bytes) + SLACK_BYTES;
    let mib = |b: u64| g(b as f64 / (1 << 20) as f64);
    let detail = |growth: &str| {
        format!(
            "{nt} triangles ({} emitted), {writes} px written; peak growth {growth} MiB ≤ 2·(mesh {} + screen {} + framebuffer {}) + 64 = {} MiB",
            sm.tris.len(),
            mib(mesh_bytes),
            mib(screen_bytes),
            mib(fb_bytes),
            mib(bound)
        )
    };
    judge_growth(base, peak, reset, bound, problems, detail)
}

/// The verdict of a memory case: peak growth over the baseline against `bound`, or a
/// documented limit where the system cannot measure it (no /proc/self/status or clear_refs).
pub fn judge_growth(
    base: Option<u64>,
    peak: Option<u64>,
    reset: bool,
    bound: u64,
    problems: Vec<String>,
    detail: impl Fn(&str) -> String,
) -> Measured {
    match (base, peak, reset) {
        (Some(b), Some(p), true) => {
            let growth = p.saturating_sub(b);
            let mib = g(growth as f64 / (1 << 20) as f64);
            Measured::judge(growth as f64, bound as f64, "bytes", problems, detail(&mib))
        }
        _ => {
            let mut m = Measured::judge(0.0, bound as f64, "bytes", problems, detail("unmeasured"));
            if m.outcome == Outcome::Pass {
                m.outcome = Outcome::Limit;
                m.detail = format!(
                    "no /proc/self/status or clear_refs on this system: memory not measured; {}",
                    m.detail
                );
            }
            m
        }
    }
}
