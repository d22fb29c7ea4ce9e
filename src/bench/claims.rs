//! `reproduce`: the thesis's three claims, each with the reading it tests, measured in device
//! cycles on the matching shipped devices and in reference host time, with a verdict.
//!
//! - **M1** "midline subdivision shades up to 4× faster": Gouraud, `midline4` against the 1-lane
//!   `baseline`, and against the equal-resource `parallel4` (same units, whole triangles), on
//!   large triangles (`plane`), the default teapot and fine meshes.
//! - **M2** "adaptive Gouraud/Phong is more than 2× faster, 25 % on average": adaptive against
//!   all-Phong (both with exact normalisation) on `baseline` and `midline4`, and in host time.
//! - **M3** "adaptive normalisation is 10 % faster": Phong with the z-recurrence against exact
//!   per-pixel normalisation, in cycles, host time and square roots per pixel.
//!
//! Verdicts: *holds* if the claimed factor is reached in every measured case, *holds under
//! conditions* if only in some (the conditions name them) or only in a weaker reading, *refuted*
//! if in none. The cycle counts are those `simulate --json` reports for the same scene, device
//! and method (tested).

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;

use super::{screen_for, shipped_device, time_reference, BenchError, Machine, Timing};
use crate::device::{self, RunOptions};
use crate::hw::DeviceFile;
use crate::metrics;
use crate::raster;
use crate::scene::Scene;
use crate::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimVerdict {
    /// Reached in every measured case.
    Holds,
    /// Reached only in some cases or in a weaker reading.
    HoldsUnderConditions,
    /// Reached in none.
    Refuted,
}

impl ClaimVerdict {
    /// As printed.
    pub fn as_str(self) -> &'static str {
        match self {
            ClaimVerdict::Holds => "holds",
            ClaimVerdict::HoldsUnderConditions => "holds under conditions",
            ClaimVerdict::Refuted => "refuted",
        }
    }
}

/// One device run as reproduced.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Run {
    /// Scene.
    pub scene: String,
    /// Device name.
    pub device: String,
    /// Method label as `simulate` prints it.
    pub method: String,
    /// Cycles.
    pub cycles: u64,
    /// Fragments per cycle.
    pub pixels_per_cycle: f64,
    /// The `shadesim simulate` arguments that reproduce this run.
    pub simulate_args: Vec<String>,
}

/// `simulate` arguments for a built-in scene, a shipped device and a method.
pub fn simulate_args(scene: &str, device: &str, c: &ShadeConfig) -> Vec<String> {
    let m = match c.method {
        Method::Flat => "flat",
        Method::Gouraud => "gouraud",
        Method::Phong => "phong",
        Method::Adaptive => "adaptive",
    };
    let n = match c.normalize {
        Normalize::Exact => "exact",
        Normalize::Znorm => "znorm",
        Normalize::Slerp => "slerp",
    };
    let k = match c.classifier {
        ClassifierKind::Thesis => "thesis",
        ClassifierKind::Cone => "cone",
    };
    [
        "--scene",
        scene,
        "--hw",
        &format!("hw/{device}.json"),
        "--method",
        m,
        "--normalize",
        n,
        "--classifier",
        k,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// One before/after comparison.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Comparison {
    /// Scene.
    pub scene: String,
    /// Triangles shaded (not culled) in the scene.
    pub triangles: u64,
    /// Mean fragments per shaded triangle.
    pub pixels_per_triangle: f64,
    /// What is compared, e.g. `midline4 vs baseline`.
    pub what: String,
    /// The "before" run.
    pub before: Run,
    /// The "after" run.
    pub after: Run,
    /// before.cycles / after.cycles.
    pub speedup_cycles: f64,
    /// Reference host time before / after (medians), where the change is functional.
    pub speedup_host: Option<f64>,
    /// Host timings (before, after).
    pub host: Option<(Timing, Timing)>,
    /// NMSE against exact Phong (before, after), where the method changes.
    pub nmse: Option<(Option<f64>, Option<f64>)>,
    /// Extra figures (Phong share, square roots per pixel).
    pub notes: String,
    /// Counted in the verdict (informational rows are not).
    pub counted: bool,
    /// Datapath area of the "before" and "after" devices, NAND2 equivalents (the committed
    /// synthesis table, docs/rtl.md; absent where an entry is missing).
    pub area_nand2: Option<(f64, f64)>,
    /// The cycle speed-up at equal area: speed-up × area before / area after (throughput per
    /// NAND2 after against before).
    pub speedup_per_area: Option<f64>,
}

/// One claim with its reading, measurements and verdict.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Claim {
    /// `M1a`, `M1b`, `M2`, `M3`.
    pub id: String,
    /// What the thesis says.
    pub claim: String,
    /// Which reading is tested.
    pub reading: String,
    /// Factor the claim needs.
    pub threshold: f64,
    /// Comparisons.
    pub comparisons: Vec<Comparison>,
    /// One-line summary of the measured numbers.
    pub measured: String,
    /// Conditions under which it holds or fails.
    pub conditions: String,
    /// Verdict.
    pub verdict: ClaimVerdict,
}

/// The whole reproduction.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Reproduction {
    /// Machine.
    pub machine: Machine,
    /// Host repeats per timing.
    pub repeats: usize,
    /// Claims.
    pub claims: Vec<Claim>,
    /// Wall seconds.
    pub wall_seconds: f64,
}

fn cfg(method: Method, normalize: Normalize, classifier: ClassifierKind) -> ShadeConfig {
    ShadeConfig {
        method,
        normalize,
        classifier,
    }
}

/// Scenes of each claim.
pub const M1_SCENES: [&str; 4] = ["plane", "teapot", "sphere_fine", "teapot_fine"];
/// Scenes of M2.
pub const M2_SCENES: [&str; 2] = ["teapot", "sphere"];
/// Scenes of M3.
pub const M3_SCENES: [&str; 3] = ["teapot", "sphere", "teapot_hd"];

/// Devices of M2 and M3: the thesis's device, the default midline device, and the cheap device
/// with iterative units (where a per-pixel square root costs its interval).
pub const M23_DEVICES: [&str; 3] = ["baseline", "midline4", "iterative"];

type Key = (String, String, String);

struct Ctx {
    scenes: BTreeMap<String, Scene>,
    devices: BTreeMap<String, DeviceFile>,
    runs: BTreeMap<Key, (Run, u64)>,
    host: BTreeMap<(String, String), (Timing, Option<f64>, raster::RenderStats)>,
}

/// Runs the reproduction with `repeats` host timings per measurement.
pub fn reproduce(
    repeats: usize,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<Reproduction, BenchError> {
    let t0 = std::time::Instant::now();
    let g = cfg(Method::Gouraud, Normalize::Exact, ClassifierKind::Thesis);
    let ph = cfg(Method::Phong, Normalize::Exact, ClassifierKind::Thesis);
    let pz = cfg(Method::Phong, Normalize::Znorm, ClassifierKind::Thesis);
    let ad = cfg(Method::Adaptive, Normalize::Exact, ClassifierKind::Thesis);
    let ac = cfg(Method::Adaptive, Normalize::Exact, ClassifierKind::Cone);
    let mut ctx = Ctx {
        scenes: BTreeMap::new(),
        devices: BTreeMap::new(),
        runs: BTreeMap::new(),
        host: BTreeMap::new(),
    };
    for n in M1_SCENES.iter().chain(&M2_SCENES).chain(&M3_SCENES) {
        if !ctx.scenes.contains_key(*n) {
            let (s, _) = crate::scene::file::resolve(n)?;
            ctx.scenes.insert(n.to_string(), s);
        }
    }
    for d in ["baseline", "midline4", "parallel4", "iterative"] {
        ctx.devices.insert(d.to_string(), shipped_device(d)?);
    }
    // Device jobs.
    let mut jobs: Vec<(String, String, ShadeConfig)> = Vec::new();
    for s in M1_SCENES {
        for d in ["baseline", "midline4", "parallel4"] {
            jobs.push((s.into(), d.into(), g));
        }
    }
    for s in M2_SCENES {
        for d in M23_DEVICES {
            for c in [ph, ad, ac] {
                jobs.push((s.into(), d.into(), c));
            }
        }
    }
    for s in M3_SCENES {
        for d in M23_DEVICES {
            for c in [ph, pz] {
                jobs.push((s.into(), d.into(), c));
            }
        }
    }
    jobs.sort_by(|a, b| (&a.0, &a.1, a.2.label()).cmp(&(&b.0, &b.1, b.2.label())));
    jobs.dedup_by(|a, b| a.0 == b.0 && a.1 == b.1 && a.2 == b.2);
    // Host jobs (reference), one at a time: timings must not share the cores.
    let mut hjobs: Vec<(String, ShadeConfig)> = Vec::new();
    for s in M2_SCENES {
        for c in [ph, ad, ac] {
            hjobs.push((s.into(), c));
        }
    }
    for s in M3_SCENES {
        for c in [ph, pz] {
            hjobs.push((s.into(), c));
        }
    }
    hjobs.sort_by(|a, b| (&a.0, a.1.label()).cmp(&(&b.0, b.1.label())));
    hjobs.dedup();
    let total = jobs.len() + hjobs.len();
    let base = &ctx.devices["baseline"];
    let mut ideal: BTreeMap<String, metrics::Image> = BTreeMap::new();
    for (i, (s, c)) in hjobs.iter().enumerate() {
        let scene = &ctx.scenes[s];
        let screen = screen_for(scene, base);
        if !ideal.contains_key(s) {
            let (img, _) = raster::ideal::render(scene, &screen, &ph)?;
            ideal.insert(s.clone(), img);
        }
        let (out, t) = time_reference(scene, &screen, base, c, repeats)?;
        let nmse = metrics::nmse(&ideal[s], &out.image);
        ctx.host
            .insert((s.clone(), c.label()), (t, nmse, out.stats));
        progress(i + 1, total, &format!("{s} {} (reference)", c.label()));
    }
    let done = std::sync::atomic::AtomicUsize::new(hjobs.len());
    let results: Vec<Result<(Key, Run, u64), BenchError>> = jobs
        .par_iter()
        .map(|(s, d, c)| {
            let scene = &ctx.scenes[s];
            let dev = &ctx.devices[d];
            let screen = screen_for(scene, dev);
            let out = device::run(scene, &screen, dev, c, &mut RunOptions::default())?;
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total, &format!("{s} {} on {d}", c.label()));
            let st = &out.stats;
            let shaded =
                st.triangles.shaded_flat + st.triangles.shaded_gouraud + st.triangles.shaded_phong;
            Ok((
                (s.clone(), d.clone(), c.label()),
                Run {
                    scene: s.clone(),
                    device: d.clone(),
                    method: c.label(),
                    cycles: st.cycles,
                    pixels_per_cycle: st.pixels_per_cycle,
                    simulate_args: simulate_args(s, d, c),
                },
                shaded,
            ))
        })
        .collect();
    for r in results {
        let (k, run, shaded) = r?;
        ctx.runs.insert(k, (run, shaded));
    }
    let claims = vec![
        m1(&ctx, "M1a", "baseline", g),
        m1(&ctx, "M1b", "parallel4", g),
        m2(&ctx, ph, ad, ac),
        m3(&ctx, ph, pz),
    ];
    Ok(Reproduction {
        machine: Machine::this(),
        repeats,
        claims,
        wall_seconds: t0.elapsed().as_secs_f64(),
    })
}

fn run_of(ctx: &Ctx, s: &str, d: &str, c: &ShadeConfig) -> (Run, u64) {
    ctx.runs
        .get(&(s.to_string(), d.to_string(), c.label()))
        .cloned()
        .unwrap_or_else(|| {
            (
                Run {
                    scene: s.into(),
                    device: d.into(),
                    method: c.label(),
                    cycles: 0,
                    pixels_per_cycle: 0.0,
                    simulate_args: simulate_args(s, d, c),
                },
                0,
            )
        })
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

fn compare(
    ctx: &Ctx,
    s: &str,
    what: String,
    (d0, c0): (&str, &ShadeConfig),
    (d1, c1): (&str, &ShadeConfig),
    host: bool,
    counted: bool,
) -> Comparison {
    let (before, shaded) = run_of(ctx, s, d0, c0);
    let (after, _) = run_of(ctx, s, d1, c1);
    let pixels = before.pixels_per_cycle * before.cycles as f64;
    let h0 = ctx.host.get(&(s.to_string(), c0.label()));
    let h1 = ctx.host.get(&(s.to_string(), c1.label()));
    let (host_t, speedup_host, nmse) = match (host, h0, h1) {
        (true, Some(a), Some(b)) => (
            Some((a.0, b.0)),
            Some(a.0.median / b.0.median.max(1e-12)),
            Some((a.1, b.1)),
        ),
        _ => (None, None, None),
    };
    let area = |d: &str| {
        ctx.devices
            .get(d)
            .and_then(crate::rtl::area::table_area)
            .map(|a| a.total_nand2)
    };
    let area_nand2 = area(d0).zip(area(d1));
    let speedup_cycles = ratio(before.cycles, after.cycles);
    Comparison {
        scene: s.to_string(),
        triangles: shaded,
        pixels_per_triangle: if shaded == 0 {
            0.0
        } else {
            pixels / shaded as f64
        },
        what,
        speedup_cycles,
        before,
        after,
        speedup_host,
        host: host_t,
        nmse,
        notes: String::new(),
        counted,
        area_nand2,
        speedup_per_area: area_nand2
            .filter(|a| a.1 > 0.0)
            .map(|(a, b)| speedup_cycles * a / b),
    }
}

/// Verdict from the counted factors: all ≥ t holds, some ≥ t holds under conditions.
fn verdict_of(factors: &[(String, f64)], t: f64) -> (ClaimVerdict, String) {
    let hit: Vec<&str> = factors
        .iter()
        .filter(|f| f.1 >= t)
        .map(|f| f.0.as_str())
        .collect();
    let miss: Vec<String> = factors
        .iter()
        .filter(|f| f.1 < t)
        .map(|f| format!("{} {:.2}×", f.0, f.1))
        .collect();
    if !factors.is_empty() && miss.is_empty() {
        (ClaimVerdict::Holds, format!("≥ {t}× in every case"))
    } else if hit.is_empty() {
        let best = factors
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|f| format!("{:.2}× ({})", f.1, f.0))
            .unwrap_or_else(|| "nothing measured".into());
        (
            ClaimVerdict::Refuted,
            format!("below {t}× everywhere; best {best}"),
        )
    } else {
        (
            ClaimVerdict::HoldsUnderConditions,
            format!(
                "≥ {t}× only for {}; not for {}",
                hit.join(", "),
                miss.join(", ")
            ),
        )
    }
}

fn summary(cs: &[Comparison], host: bool) -> String {
    cs.iter()
        .filter(|c| c.counted)
        .map(|c| {
            let mut s = format!("{} {}: {:.2}×", c.scene, c.before.device, c.speedup_cycles);
            if c.before.device != c.after.device {
                s = format!(
                    "{} {} vs {}: {:.2}×",
                    c.scene, c.after.device, c.before.device, c.speedup_cycles
                );
            }
            if host {
                if let Some(h) = c.speedup_host {
                    s.push_str(&format!(" (host {h:.2}×)"));
                }
            }
            s
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn m1(ctx: &Ctx, id: &str, against: &str, g: ShadeConfig) -> Claim {
    let cs: Vec<Comparison> = M1_SCENES
        .iter()
        .map(|s| {
            let mut c = compare(
                ctx,
                s,
                format!("midline4 vs {against}"),
                (against, &g),
                ("midline4", &g),
                false,
                true,
            );
            c.notes = format!(
                "{:.3} → {:.3} pixels/cycle, {:.0} pixels per triangle",
                c.before.pixels_per_cycle, c.after.pixels_per_cycle, c.pixels_per_triangle
            );
            c
        })
        .collect();
    let factors: Vec<(String, f64)> = cs
        .iter()
        .map(|c| {
            (
                format!("{} ({:.0} px/tri)", c.scene, c.pixels_per_triangle),
                c.speedup_cycles,
            )
        })
        .collect();
    let (verdict, cond) = verdict_of(&factors, 3.5);
    let reading = if against == "baseline" {
        "cycles of Gouraud on the 4-lane midline device against the thesis's 1-lane device (more hardware and subdivision together)"
    } else {
        "cycles of Gouraud on the 4-lane midline device against the equal-resource 4-lane triangle-parallel device (what subdivision itself buys)"
    };
    Claim {
        id: id.into(),
        claim: "midline (Sierpinski) subdivision: up to 4× faster shading".into(),
        reading: reading.into(),
        threshold: 3.5,
        measured: summary(&cs, false),
        conditions: format!("{cond}; host time: not applicable (subdivision is a timing property; the reference is unchanged)"),
        comparisons: cs,
        verdict,
    }
}

fn m2(ctx: &Ctx, ph: ShadeConfig, ad: ShadeConfig, ac: ShadeConfig) -> Claim {
    let mut cs = Vec::new();
    for s in M2_SCENES {
        for d in M23_DEVICES {
            for (c, counted) in [(ad, true), (ac, false)] {
                let mut x = compare(
                    ctx,
                    s,
                    format!("{} vs phong on {d}", c.label()),
                    (d, &ph),
                    (d, &c),
                    true,
                    counted,
                );
                if let Some(h) = ctx.host.get(&(s.to_string(), c.label())) {
                    let t = &h.2.triangles;
                    let shaded = t.shaded_flat + t.shaded_gouraud + t.shaded_phong;
                    x.notes = format!(
                        "{:.0} % of the shaded triangles on Phong",
                        100.0 * ratio(t.shaded_phong, shaded)
                    );
                }
                cs.push(x);
            }
        }
    }
    let mut factors: Vec<(String, f64)> = Vec::new();
    for c in cs.iter().filter(|c| c.counted) {
        factors.push((
            format!("{} {} cycles", c.scene, c.before.device),
            c.speedup_cycles,
        ));
    }
    let mut seen = Vec::new();
    for c in cs.iter().filter(|c| c.counted) {
        if let (Some(h), false) = (c.speedup_host, seen.contains(&c.scene)) {
            factors.push((format!("{} host", c.scene), h));
            seen.push(c.scene.clone());
        }
    }
    let (mut verdict, mut cond) = verdict_of(&factors, 2.0);
    // The weaker reading: "25 % on average" as a mean time saving of at least 25 %.
    let saving: f64 = factors
        .iter()
        .map(|f| 1.0 - 1.0 / f.1.max(1e-12))
        .sum::<f64>()
        / factors.len().max(1) as f64;
    if verdict == ClaimVerdict::Refuted && saving >= 0.25 {
        verdict = ClaimVerdict::HoldsUnderConditions;
        cond = format!("{cond}; the weaker reading (25 % saving on average) holds");
    }
    cond = format!(
        "{cond}; mean time saving {:.0} % (the \"25 % on average\" reading needs ≥ 25 %); the cone classifier rows are informational",
        100.0 * saving
    );
    Claim {
        id: "M2".into(),
        claim: "adaptive Gouraud/Phong: more than 2× faster, 25 % on average".into(),
        reading: "adaptive (thesis classifier, exact normalisation) against all-Phong (exact normalisation): device cycles on baseline, midline4 and iterative, and reference host time; NMSE against exact Phong".into(),
        threshold: 2.0,
        measured: summary(&cs, true),
        conditions: cond,
        comparisons: cs,
        verdict,
    }
}

fn m3(ctx: &Ctx, ph: ShadeConfig, pz: ShadeConfig) -> Claim {
    let mut cs = Vec::new();
    for s in M3_SCENES {
        for d in M23_DEVICES {
            let mut x = compare(
                ctx,
                s,
                format!("phong+znorm vs phong on {d}"),
                (d, &ph),
                (d, &pz),
                true,
                true,
            );
            let r0 = ctx
                .host
                .get(&(s.to_string(), ph.label()))
                .map(|h| h.2.roots_per_phong_pixel());
            let r1 = ctx
                .host
                .get(&(s.to_string(), pz.label()))
                .map(|h| h.2.roots_per_phong_pixel());
            if let (Some(a), Some(b)) = (r0, r1) {
                x.notes = format!("square roots per Phong pixel {a:.3} → {b:.3}");
            }
            cs.push(x);
        }
    }
    let mut factors: Vec<(String, f64)> = cs
        .iter()
        .map(|c| {
            (
                format!("{} {} cycles", c.scene, c.before.device),
                c.speedup_cycles,
            )
        })
        .collect();
    let mut seen = Vec::new();
    for c in &cs {
        if let (Some(h), false) = (c.speedup_host, seen.contains(&c.scene)) {
            factors.push((format!("{} host", c.scene), h));
            seen.push(c.scene.clone());
        }
    }
    let (verdict, cond) = verdict_of(&factors, 1.1);
    Claim {
        id: "M3".into(),
        claim: "adaptive normalisation by the z-recurrence: 10 % faster".into(),
        reading: "Phong with the z-recurrence against exact per-pixel normalisation: device cycles on baseline, midline4 and iterative, reference host time, square roots per pixel".into(),
        threshold: 1.1,
        measured: summary(&cs, true),
        conditions: cond,
        comparisons: cs,
        verdict,
    }
}

fn nm(n: Option<(Option<f64>, Option<f64>)>) -> String {
    match n {
        Some((a, b)) => format!("{} → {}", super::fmt_nmse(a), super::fmt_nmse(b)),
        None => "—".into(),
    }
}

/// The claims table as plain text.
pub fn text_table(r: &Reproduction) -> String {
    let mut s = format!("machine: {}\n\n", r.machine.line());
    for c in &r.claims {
        s.push_str(&format!(
            "{}  {}\n    reading:    {}\n    measured:   {}\n    conditions: {}\n    verdict:    {}\n",
            c.id,
            c.claim,
            c.reading,
            c.measured,
            c.conditions,
            c.verdict.as_str().to_uppercase()
        ));
        s.push_str(&format!(
            "    {:<12} {:<32} {:>10} {:>10} {:>8} {:>9} {:>8}  {:<24} {}\n",
            "scene",
            "comparison",
            "before cyc",
            "after cyc",
            "cycles",
            "per area",
            "host",
            "NMSE (before → after)",
            "notes"
        ));
        for x in &c.comparisons {
            s.push_str(&format!(
                "    {:<12} {:<32} {:>10} {:>10} {:>7.2}× {:>9} {:>8}  {:<24} {}{}\n",
                x.scene,
                x.what,
                x.before.cycles,
                x.after.cycles,
                x.speedup_cycles,
                x.speedup_per_area
                    .map(|h| format!("{h:.2}×"))
                    .unwrap_or_else(|| "—".into()),
                x.speedup_host
                    .map(|h| format!("{h:.2}×"))
                    .unwrap_or_else(|| "—".into()),
                nm(x.nmse),
                x.notes,
                if x.counted { "" } else { " (informational)" }
            ));
        }
        s.push('\n');
    }
    s
}

/// The claims read against cost: each shipped device's datapath area (the committed synthesis
/// table, docs/rtl.md) and what each claim's hardware costs; empty when the table lacks an
/// entry.
pub fn cost_section(r: &Reproduction) -> String {
    let dev = |n: &str| crate::bench::shipped_device(n).ok();
    let area = |n: &str| dev(n).and_then(|d| crate::rtl::area::table_area(&d));
    let names = [
        "baseline",
        "parallel4",
        "midline4",
        "iterative",
        "pipelined",
    ];
    let mut s = String::from("\n## The claims against cost (area)\n\nDatapath area from Yosys synthesis of hw/rtl/ at each device's formats and latencies (`shadesim area --hw hw/D.json`; NAND2 equivalents by the mapping of docs/rtl.md; units whose timing has no RTL variant of its own are the pipelined RTL's upper bound, marked estimated; FIFO storage in bits, not in the total).\n\n| device | datapath NAND2 | estimated units | FIFO bits |\n|---|---:|---|---:|\n");
    for n in names {
        let Some(a) = area(n) else {
            return String::new();
        };
        let est: Vec<&str> = a
            .units
            .iter()
            .filter(|u| u.estimated)
            .map(|u| u.name.as_str())
            .collect();
        s.push_str(&format!(
            "| {n} | {:.0} | {} | {} |\n",
            a.total_nand2,
            if est.is_empty() {
                "none".to_string()
            } else {
                est.join(", ")
            },
            a.storage_bits
        ));
    }
    let unit = |d: &str, m: &str| {
        area(d).and_then(|a| {
            a.units
                .iter()
                .find(|u| u.name.starts_with(m))
                .map(|u| u.nand2)
        })
    };
    s.push_str("\nPer claim, the cycle speed-up at equal area is speed-up × area before / area after (throughput per NAND2):\n\n");
    for c in &r.claims {
        let rows: Vec<String> = c
            .comparisons
            .iter()
            .filter(|x| x.counted)
            .filter_map(|x| {
                x.speedup_per_area.map(|p| {
                    format!(
                        "{} {}: {:.2}× cycles, {:.2}× at equal area",
                        x.scene, x.what, x.speedup_cycles, p
                    )
                })
            })
            .collect();
        if !rows.is_empty() {
            s.push_str(&format!("- **{}**: {}.\n", c.id, rows.join("; ")));
        }
    }
    if let (Some(norm), Some(lvl), Some(node)) = (
        unit("baseline", "normalizer"),
        unit("baseline", "znorm_level"),
        unit("baseline", "znorm_node"),
    ) {
        s.push_str(&format!(
            "- **M3's hardware**: the exact normaliser (dot3, rsqrt, scale) is {norm:.0} NAND2 per lane; the z-recurrence adds a level unit (square root and reciprocal) of {lvl:.0} and a node unit of {node:.0} per lane — {:.0} % of the normaliser it is meant to relieve. The shipped devices carry both, so M3's cycle figures above are at equal area; a device built for the recurrence alone still needs the exact normaliser for span ends and fallbacks.\n",
            100.0 * (lvl + node) / norm
        ));
    }
    s
}

/// The claims as Markdown: the summary table, then each claim's measurements.
pub fn markdown(r: &Reproduction) -> String {
    let mut s = String::new();
    s.push_str("| claim | thesis says | reading tested | measured | conditions | verdict |\n|---|---|---|---|---|---|\n");
    for c in &r.claims {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | **{}** |\n",
            c.id,
            c.claim,
            c.reading,
            c.measured,
            c.conditions,
            c.verdict.as_str()
        ));
    }
    for c in &r.claims {
        s.push_str(&format!("\n### {} — {}\n\n", c.id, c.claim));
        s.push_str("| scene | comparison | before (device, method) | cycles before | cycles after | speed-up (cycles) | area before → after (NAND2) | speed-up at equal area | speed-up (host) | host before → after | NMSE before → after | notes |\n|---|---|---|---:|---:|---:|---|---:|---:|---|---|---|\n");
        for x in &c.comparisons {
            s.push_str(&format!(
                "| {} | {}{} | {}, {} | {} | {} | {:.2}× | {} | {} | {} | {} | {} | {} |\n",
                x.scene,
                x.what,
                if x.counted { "" } else { " (informational)" },
                x.before.device,
                x.before.method,
                x.before.cycles,
                x.after.cycles,
                x.speedup_cycles,
                x.area_nand2
                    .map(|(a, b)| format!("{a:.0} → {b:.0}"))
                    .unwrap_or_else(|| "—".into()),
                x.speedup_per_area
                    .map(|h| format!("{h:.2}×"))
                    .unwrap_or_else(|| "—".into()),
                x.speedup_host
                    .map(|h| format!("{h:.2}×"))
                    .unwrap_or_else(|| "—".into()),
                x.host
                    .map(|(a, b)| format!("{} → {}", a.ms(), b.ms()))
                    .unwrap_or_else(|| "—".into()),
                nm(x.nmse),
                x.notes
            ));
        }
    }
    s.push_str(&cost_section(r));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_the_counted_factors() {
        let f = |v: &[f64]| -> Vec<(String, f64)> {
            v.iter()
                .enumerate()
                .map(|(i, x)| (format!("s{i}"), *x))
                .collect()
        };
        assert_eq!(verdict_of(&f(&[3.9, 3.6]), 3.5).0, ClaimVerdict::Holds);
        let (v, c) = verdict_of(&f(&[3.9, 1.2]), 3.5);
        assert_eq!(v, ClaimVerdict::HoldsUnderConditions);
        assert!(c.contains("s0") && c.contains("s1 1.20×"), "{c}");
        assert_eq!(verdict_of(&f(&[0.9, 1.05]), 1.1).0, ClaimVerdict::Refuted);
    }
}
