//! Method research (SPEC §1 job 4): run time against error for every shading method, device
//! parameter sweeps, and the thesis's claims against measurement.
//!
//! - this module: the method set, the equal-cost baseline (Gouraud on a 4× finer mesh), host
//!   timings (medians of repeats with their spread), the machine, and `bench` itself;
//! - [`plot`]: hand-written SVG and PNG figures (Pareto plots, sweep plots);
//! - [`sweep`]: a grid of scenes, methods and device-file parameters over all cores, streamed to
//!   a resumable JSONL;
//! - [`jobs`]: the same sweep cut into chunks for Slurm or GNU parallel, merged byte for byte;
//! - [`claims`]: `reproduce`, the thesis's three claims with a verdict each.
//!
//! Host times are measured one run at a time (nothing else of ours running), device runs spread
//! over all cores: cycles are deterministic, so parallelism cannot change them.

pub mod claims;
pub mod jobs;
pub mod plot;
pub mod sweep;

use std::collections::HashMap;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::device::{self, DeviceError, RunOptions};
use crate::fixed::OverflowError;
use crate::hw::{DeviceFile, HwError};
use crate::metrics::{self, Image};
use crate::raster::ideal::IdealError;
use crate::raster::{self, RenderStats};
use crate::scene::file::SceneError;
use crate::scene::primitives::Primitive;
use crate::scene::screen::{project, ProjectConfig, ScreenMesh};
use crate::scene::{Mesh, Scene};
use crate::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

/// Why a benchmark, sweep or reproduction could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A scene could not be resolved.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A device file was refused.
    #[error(transparent)]
    Hw(#[from] HwError),
    /// The device failed.
    #[error("device run failed: {0}")]
    Device(#[from] DeviceError),
    /// The reference overflowed under the `error` overflow policy.
    #[error("reference render failed: {0}")]
    Overflow(#[from] OverflowError),
    /// The ideal renderer refused the configuration.
    #[error(transparent)]
    Ideal(#[from] IdealError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Bad input, described in one sentence.
    #[error("{0}")]
    Invalid(String),
}

/// The machine the timings were taken on.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Machine {
    /// CPU model (from /proc/cpuinfo), or "unknown".
    pub cpu: String,
    /// Cores available to this process.
    pub cores: usize,
    /// Operating system and architecture.
    pub os: String,
}

impl Machine {
    /// Describes this machine.
    pub fn this() -> Machine {
        Machine {
            cpu: crate::util::cpu_model(),
            cores: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            os: format!("{}-{}", std::env::consts::OS, std::env::consts::ARCH),
        }
    }

    /// One line for reports.
    pub fn line(&self) -> String {
        format!("{}, {} cores available, {}", self.cpu, self.cores, self.os)
    }
}

/// A host timing: median of repeated runs with the spread.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Timing {
    /// Median seconds.
    pub median: f64,
    /// Fastest run.
    pub min: f64,
    /// Slowest run.
    pub max: f64,
    /// Number of runs.
    pub repeats: usize,
}

impl Timing {
    /// From the seconds of each run (at least one).
    pub fn from_samples(mut s: Vec<f64>) -> Timing {
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n == 0 {
            0.0
        } else if n % 2 == 1 {
            s[n / 2]
        } else {
            (s[n / 2 - 1] + s[n / 2]) / 2.0
        };
        Timing {
            median,
            min: s.first().copied().unwrap_or(0.0),
            max: s.last().copied().unwrap_or(0.0),
            repeats: n,
        }
    }

    /// `12.3 ms (12.1–13.0)`.
    pub fn ms(&self) -> String {
        format!(
            "{:.2} ms ({:.2}–{:.2})",
            self.median * 1e3,
            self.min * 1e3,
            self.max * 1e3
        )
    }
}

/// Runs `f` `repeats` times (at least once) and times each run; returns the last result.
pub fn time_repeats<T, E>(
    repeats: usize,
    mut f: impl FnMut() -> Result<T, E>,
) -> Result<(T, Timing), E> {
    let mut samples = Vec::with_capacity(repeats.max(1));
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        let r = f()?;
        samples.push(t0.elapsed().as_secs_f64());
        last = Some(r);
    }
    match last {
        Some(r) => Ok((r, Timing::from_samples(samples))),
        None => unreachable!("at least one repeat runs"),
    }
}

/// One entry of the method set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodSpec {
    /// Name in tables and plots.
    pub name: &'static str,
    /// Short label drawn beside plot points.
    pub short: &'static str,
    /// Method choices.
    pub cfg: ShadeConfig,
    /// Rendered on the 4× finer mesh (the equal-cost baseline).
    pub finer: bool,
}

fn cfg(method: Method, normalize: Normalize, classifier: ClassifierKind) -> ShadeConfig {
    ShadeConfig {
        method,
        normalize,
        classifier,
    }
}

/// Every method `bench` measures, in table order.
pub fn method_set() -> Vec<MethodSpec> {
    use ClassifierKind::{Cone, Thesis};
    use Method::*;
    use Normalize::{Exact, Znorm};
    let m = |name, short, c, finer| MethodSpec {
        name,
        short,
        cfg: c,
        finer,
    };
    vec![
        m("flat", "F", cfg(Flat, Exact, Thesis), false),
        m("gouraud", "G", cfg(Gouraud, Exact, Thesis), false),
        m("gouraud ×4 tris", "G4", cfg(Gouraud, Exact, Thesis), true),
        m("phong", "P", cfg(Phong, Exact, Thesis), false),
        m("phong+znorm", "Pz", cfg(Phong, Znorm, Thesis), false),
        m("adaptive", "A", cfg(Adaptive, Exact, Thesis), false),
        m("adaptive+znorm", "Az", cfg(Adaptive, Znorm, Thesis), false),
        m("adaptive (cone)", "Ac", cfg(Adaptive, Exact, Cone), false),
        m(
            "adaptive+znorm (cone)",
            "Acz",
            cfg(Adaptive, Znorm, Cone),
            false,
        ),
    ]
}

/// The shipped device files, built into the binary so that every command runs from anywhere.
pub fn shipped_devices() -> Vec<(&'static str, DeviceFile)> {
    let files = [
        ("hw/baseline.json", include_str!("../../hw/baseline.json")),
        ("hw/midline4.json", include_str!("../../hw/midline4.json")),
        ("hw/parallel4.json", include_str!("../../hw/parallel4.json")),
        ("hw/iterative.json", include_str!("../../hw/iterative.json")),
        ("hw/pipelined.json", include_str!("../../hw/pipelined.json")),
    ];
    files
        .iter()
        .filter_map(|(p, t)| DeviceFile::parse(t, p).ok().map(|d| (*p, d)))
        .collect()
}

/// The shipped device named `name` (`baseline`, `midline4`, …).
pub fn shipped_device(name: &str) -> Result<DeviceFile, BenchError> {
    shipped_devices()
        .into_iter()
        .find(|(_, d)| d.name == name)
        .map(|(_, d)| d)
        .ok_or_else(|| BenchError::Invalid(format!("no shipped device is named `{name}`")))
}

/// Built-in scenes that are a primitive at a known level (so a 4× finer one is the same
/// primitive at a finer level): name → (primitive, level, level giving ≈ 4× the triangles).
fn builtin_primitive(name: &str) -> Option<(Primitive, u32, u32)> {
    Some(match name {
        "teapot" | "teapot_hd" | "teapot_ortho" => (Primitive::Teapot, 8, 16),
        "teapot_fine" => (Primitive::Teapot, 32, 64),
        "sphere" => (Primitive::UvSphere, 24, 48),
        "sphere_fine" => (Primitive::IcoSphere, 6, 7),
        "icosphere" => (Primitive::IcoSphere, 3, 4),
        "torus" => (Primitive::Torus, 24, 48),
        _ => return None,
    })
}

/// The same object with about 4× the triangles, same camera, light and material.
///
/// A built-in primitive scene is regenerated at the finer level (teapot level 16 for level 8);
/// any other mesh is split by its edge midpoints into four (positions on the flat triangle,
/// normals the renormalised average of the edge's end normals). Returns the scene and how.
pub fn finer_scene(scene: &Scene) -> (Scene, String) {
    if let Some((p, lvl, fine)) = builtin_primitive(&scene.name) {
        if p.triangle_count(lvl) == scene.mesh.triangles.len() as u64 {
            let mut mesh = p.generate(fine);
            if mesh.normals.is_none() {
                mesh = crate::scene::normals::compute_normals(
                    &mesh,
                    crate::scene::normals::NormalWeighting::Angle,
                    crate::scene::file::DEFAULT_CREASE_DEG,
                );
            }
            // The generators build the object at the same place and size; reuse the camera.
            let s = Scene {
                mesh,
                ..scene.clone()
            };
            if s.mesh.normals.is_some() {
                return (s, format!("{} level {fine} (from {lvl})", p.name()));
            }
        }
    }
    let s = Scene {
        mesh: subdivide(&scene.mesh),
        ..scene.clone()
    };
    (s, "midpoint subdivision of every triangle".into())
}

/// Splits every triangle into four by its edge midpoints; welded edges stay welded.
pub fn subdivide(mesh: &Mesh) -> Mesh {
    let mut positions = mesh.positions.clone();
    let mut normals = mesh.normals.clone();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut tris = Vec::with_capacity(mesh.triangles.len() * 4);
    let mut smoothing = mesh.smoothing.as_ref().map(|_| Vec::new());
    for (ti, t) in mesh.triangles.iter().enumerate() {
        let mut m = [0u32; 3];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            m[k] = *mid.entry(key).or_insert_with(|| {
                let (pa, pb) = (positions[a as usize], positions[b as usize]);
                positions.push((pa + pb) * 0.5);
                if let Some(n) = normals.as_mut() {
                    let s = n[a as usize] + n[b as usize];
                    let l2 = s.dot(s);
                    n.push(if l2 > 0.0 { s / l2.sqrt() } else { DVec3::ZERO });
                }
                (positions.len() - 1) as u32
            });
        }
        tris.push([t[0], m[0], m[2]]);
        tris.push([m[0], t[1], m[1]]);
        tris.push([m[2], m[1], t[2]]);
        tris.push([m[0], m[1], m[2]]);
        if let (Some(out), Some(src)) = (smoothing.as_mut(), mesh.smoothing.as_ref()) {
            out.extend(std::iter::repeat_n(src[ti], 4));
        }
    }
    Mesh {
        positions,
        normals,
        triangles: tris,
        smoothing,
    }
}

/// Projects `scene` with the snapping parameters of `dev`.
pub fn screen_for(scene: &Scene, dev: &DeviceFile) -> ScreenMesh {
    project(
        scene,
        &ProjectConfig {
            subpixel_bits: dev.functional.subpixel_bits,
            guard_band_px: dev.functional.guard_band_px,
        },
    )
}

/// FNV-1a over the pixels: compares device and reference images without keeping both.
pub fn image_hash(img: &Image) -> u64 {
    crate::util::fnv1a64(img.pixels.as_flattened())
}

/// What a bench measures of one device run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DeviceResult {
    /// Device name.
    pub device: String,
    /// Cycles until the last write.
    pub cycles: u64,
    /// Fragments per cycle.
    pub pixels_per_cycle: f64,
    /// Frames per second at the device's clock.
    pub frames_per_second: f64,
    /// The device's framebuffer equals the reference's.
    pub bit_exact: bool,
    /// Host seconds of the simulation (one run, taken while other runs share the cores).
    pub sim_seconds: f64,
}

/// One (scene, method) row of the bench.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MethodResult {
    /// Scene name.
    pub scene: String,
    /// Method name.
    pub method: String,
    /// Short label.
    pub short: String,
    /// Label in `simulate`'s form, e.g. `adaptive+znorm (cone)`.
    pub label: String,
    /// Input triangles.
    pub triangles: u64,
    /// Reference (host) run time.
    pub host: Timing,
    /// Reference fragments shaded.
    pub pixels: u64,
    /// Fragments per host second (median).
    pub mpixels_per_second: f64,
    /// Share of shaded triangles on the Phong path.
    pub phong_share: f64,
    /// Square roots per Phong fragment.
    pub roots_per_phong_pixel: f64,
    /// NMSE against the ideal exact-Phong image of the same mesh (`None`: undefined).
    pub nmse: Option<f64>,
    /// SPEC §2 verdict of that NMSE.
    pub quality: String,
    /// On the Pareto front of (host time, NMSE) for its scene.
    pub pareto_host: bool,
    /// Device runs.
    pub devices: Vec<DeviceResult>,
}

/// A whole bench.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BenchReport {
    /// Machine.
    pub machine: Machine,
    /// Scenes with size and how the 4× finer mesh was made.
    pub scenes: Vec<SceneInfo>,
    /// Devices.
    pub devices: Vec<String>,
    /// Rows.
    pub results: Vec<MethodResult>,
    /// Wall seconds of the whole bench.
    pub wall_seconds: f64,
}

/// A scene of the bench.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SceneInfo {
    /// Name.
    pub name: String,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Triangles.
    pub triangles: u64,
    /// Triangles of the 4× finer mesh.
    pub finer_triangles: u64,
    /// How the finer mesh was made.
    pub finer: String,
}

/// What to bench.
pub struct BenchPlan {
    /// Scenes.
    pub scenes: Vec<Scene>,
    /// Devices.
    pub devices: Vec<DeviceFile>,
    /// Methods.
    pub methods: Vec<MethodSpec>,
    /// Host repeats per measurement (at least 3 for a median with spread).
    pub repeats: usize,
}

/// Called after each finished task with (done, total, what).
pub type Progress<'a> = &'a (dyn Fn(usize, usize, &str) + Sync);

/// Renders the reference and measures its host time.
pub fn time_reference(
    scene: &Scene,
    screen: &ScreenMesh,
    dev: &DeviceFile,
    cfg: &ShadeConfig,
    repeats: usize,
) -> Result<(raster::reference::RefOutput, Timing), BenchError> {
    let (out, t) = time_repeats(repeats, || {
        raster::reference::render(scene, screen, &dev.functional, cfg)
    })?;
    Ok((out, t))
}

/// Runs the bench. Host timings are taken one at a time; device runs spread over the cores.
pub fn run_bench(plan: &BenchPlan, progress: Progress) -> Result<BenchReport, BenchError> {
    let t0 = Instant::now();
    let first = plan
        .devices
        .first()
        .ok_or_else(|| BenchError::Invalid("the bench needs at least one device".into()))?;
    let cases: Vec<(Scene, Scene, String)> = plan
        .scenes
        .iter()
        .map(|s| {
            let (f, how) = finer_scene(s);
            (s.clone(), f, how)
        })
        .collect();
    let total = cases.len() * plan.methods.len() * (1 + plan.devices.len());
    let mut done = 0usize;
    let mut rows: Vec<MethodResult> = Vec::new();
    let mut ref_hash: Vec<u64> = Vec::new();
    let mut infos = Vec::new();
    for (scene, finer, how) in &cases {
        let screen = screen_for(scene, first);
        let fscreen = screen_for(finer, first);
        let exact = cfg(Method::Phong, Normalize::Exact, ClassifierKind::Thesis);
        let (ideal, _) = raster::ideal::render(scene, &screen, &exact)?;
        let (fideal, _) = raster::ideal::render(finer, &fscreen, &exact)?;
        infos.push(SceneInfo {
            name: scene.name.clone(),
            width: scene.width,
            height: scene.height,
            triangles: scene.mesh.triangles.len() as u64,
            finer_triangles: finer.mesh.triangles.len() as u64,
            finer: how.clone(),
        });
        let start = rows.len();
        for m in &plan.methods {
            let (sc, scr, id) = if m.finer {
                (finer, &fscreen, &fideal)
            } else {
                (scene, &screen, &ideal)
            };
            let (out, host) = time_reference(sc, scr, first, &m.cfg, plan.repeats)?;
            let nmse = metrics::nmse(id, &out.image);
            ref_hash.push(image_hash(&out.image));
            rows.push(row_of(sc, m, &out.stats, host, nmse));
            done += 1;
            progress(
                done,
                total,
                &format!("{} {} (reference)", scene.name, m.name),
            );
        }
        mark_pareto(&mut rows[start..]);
    }
    // Device runs: (row, device) jobs over all cores.
    let jobs: Vec<(usize, usize)> = (0..rows.len())
        .flat_map(|r| (0..plan.devices.len()).map(move |d| (r, d)))
        .collect();
    let counter = std::sync::atomic::AtomicUsize::new(done);
    let results: Vec<Result<DeviceResult, BenchError>> = jobs
        .par_iter()
        .map(|&(r, d)| {
            let ci = r / plan.methods.len();
            let m = &plan.methods[r % plan.methods.len()];
            let sc = if m.finer { &cases[ci].1 } else { &cases[ci].0 };
            let dev = &plan.devices[d];
            let screen = screen_for(sc, dev);
            let out = device::run(sc, &screen, dev, &m.cfg, &mut RunOptions::default())?;
            let n = counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total, &format!("{} {} on {}", sc.name, m.name, dev.name));
            Ok(DeviceResult {
                device: dev.name.clone(),
                cycles: out.stats.cycles,
                pixels_per_cycle: out.stats.pixels_per_cycle,
                frames_per_second: out.stats.frames_per_second,
                bit_exact: image_hash(&out.image) == ref_hash[r]
                    && dev.functional == first.functional,
                sim_seconds: out.stats.host_seconds,
            })
        })
        .collect();
    for (&(r, _), res) in jobs.iter().zip(results) {
        rows[r].devices.push(res?);
    }
    Ok(BenchReport {
        machine: Machine::this(),
        scenes: infos,
        devices: plan.devices.iter().map(|d| d.name.clone()).collect(),
        results: rows,
        wall_seconds: t0.elapsed().as_secs_f64(),
    })
}

fn row_of(
    scene: &Scene,
    m: &MethodSpec,
    s: &RenderStats,
    host: Timing,
    nmse: Option<f64>,
) -> MethodResult {
    let t = &s.triangles;
    let shaded = t.shaded_flat + t.shaded_gouraud + t.shaded_phong;
    MethodResult {
        scene: scene.name.clone(),
        method: m.name.to_string(),
        short: m.short.to_string(),
        label: m.cfg.label(),
        triangles: t.input,
        host,
        pixels: s.pixels,
        mpixels_per_second: s.pixels as f64 / host.median.max(1e-12) / 1e6,
        phong_share: if shaded == 0 {
            0.0
        } else {
            t.shaded_phong as f64 / shaded as f64
        },
        roots_per_phong_pixel: s.roots_per_phong_pixel(),
        nmse,
        quality: metrics::compare::Verdict::from_nmse(nmse)
            .as_str()
            .to_string(),
        pareto_host: false,
        devices: Vec::new(),
    }
}

/// Indices of the points not dominated in (x, y), both to be minimised; `None` y is worst.
pub fn pareto_front(points: &[(f64, Option<f64>)]) -> Vec<usize> {
    let y = |p: &(f64, Option<f64>)| p.1.unwrap_or(f64::INFINITY);
    (0..points.len())
        .filter(|&i| {
            !points.iter().enumerate().any(|(j, q)| {
                j != i
                    && q.0 <= points[i].0
                    && y(q) <= y(&points[i])
                    && (q.0 < points[i].0 || y(q) < y(&points[i]))
            })
        })
        .collect()
}

fn mark_pareto(rows: &mut [MethodResult]) {
    let pts: Vec<(f64, Option<f64>)> = rows.iter().map(|r| (r.host.median, r.nmse)).collect();
    for i in pareto_front(&pts) {
        rows[i].pareto_host = true;
    }
}

/// NMSE for display: `2.1e-7`, or `undefined`.
pub fn fmt_nmse(n: Option<f64>) -> String {
    match n {
        Some(0.0) => "0".into(),
        Some(v) => format!("{v:.2e}"),
        None => "undefined".into(),
    }
}

/// The bench as a plain-text table, one block per scene.
pub fn table(rep: &BenchReport) -> String {
    let mut s = String::new();
    for info in &rep.scenes {
        s.push_str(&format!(
            "{} {}×{}: {} triangles (×4 baseline: {} triangles, {})\n",
            info.name, info.width, info.height, info.triangles, info.finer_triangles, info.finer
        ));
        let mut head = format!(
            "  {:<22} {:>26} {:>9} {:>10} {:>6} {:>6}",
            "method", "reference host time", "Mpix/s", "NMSE", "phong", "√/px"
        );
        for d in &rep.devices {
            head.push_str(&format!(" {:>12}", format!("{d} cyc")));
        }
        s.push_str(&head);
        s.push_str("  exact\n");
        for r in rep.results.iter().filter(|r| r.scene == info.name) {
            let mut line = format!(
                "  {:<22} {:>26} {:>9.1} {:>10} {:>5.0}% {:>6.3}",
                format!("{}{}", r.method, if r.pareto_host { " *" } else { "" }),
                r.host.ms(),
                r.mpixels_per_second,
                fmt_nmse(r.nmse),
                100.0 * r.phong_share,
                r.roots_per_phong_pixel
            );
            for d in &r.devices {
                line.push_str(&format!(" {:>12}", d.cycles));
            }
            let exact = r.devices.iter().all(|d| d.bit_exact);
            line.push_str(if exact { "  yes" } else { "  NO" });
            s.push_str(&line);
            s.push('\n');
        }
        s.push('\n');
    }
    s.push_str("* on the Pareto front of (reference host time, NMSE) for its scene. NMSE against the ideal exact-Phong image of the same mesh; host time is the median of the repeats (min–max); exact: every device's framebuffer equals the reference's.\n");
    s
}

/// How a Pareto panel takes its x value from a row.
type XOf = Box<dyn Fn(&MethodResult) -> f64>;

/// The Pareto figure: per scene, NMSE against host time and against each device's cycles.
pub fn pareto_figure(rep: &BenchReport) -> plot::Figure {
    use plot::*;
    let names: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in &rep.results {
            if !v.contains(&r.method) {
                v.push(r.method.clone());
            }
        }
        v
    };
    let mut legend: Vec<LegendEntry> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let short = rep
                .results
                .iter()
                .find(|r| &r.method == n)
                .map(|r| r.short.clone())
                .unwrap_or_default();
            LegendEntry {
                text: format!("{short}: {n}"),
                color: PALETTE[i % PALETTE.len()],
                marker: marker_of(i),
            }
        })
        .collect();
    let front_style = legend.len();
    legend.push(LegendEntry {
        text: "Pareto front".into(),
        color: [150, 150, 150],
        marker: Marker::None,
    });
    let hl = vec![
        (1e-4, "1e-4 indistinguishable".to_string()),
        (1e-3, "1e-3 substantial".to_string()),
    ];
    let mut panels = Vec::new();
    let floor = 1e-9;
    for info in &rep.scenes {
        let rows: Vec<&MethodResult> = rep
            .results
            .iter()
            .filter(|r| r.scene == info.name)
            .collect();
        let mut xs: Vec<XOf> = vec![Box::new(|r: &MethodResult| r.host.median * 1e3)];
        let mut titles = vec![(
            format!("{} {}×{}: host", info.name, info.width, info.height),
            "reference host time, ms (median)".to_string(),
        )];
        for (di, d) in rep.devices.iter().enumerate() {
            xs.push(Box::new(move |r: &MethodResult| {
                r.devices.get(di).map(|x| x.cycles as f64).unwrap_or(0.0)
            }));
            titles.push((
                format!("{}: {d}", info.name),
                format!("device cycles on {d}"),
            ));
        }
        for (x, (title, xl)) in xs.iter().zip(titles) {
            let pts: Vec<(f64, Option<f64>)> = rows.iter().map(|r| (x(r), r.nmse)).collect();
            let mut front: Vec<usize> = pareto_front(&pts);
            front.sort_by(|a, b| pts[*a].0.total_cmp(&pts[*b].0));
            let mut series: Vec<Series> = rows
                .iter()
                .map(|r| Series {
                    style: names.iter().position(|n| n == &r.method).unwrap_or(0),
                    points: vec![Point {
                        x: x(r),
                        y: r.nmse.unwrap_or(floor).max(floor),
                        label: Some(r.short.clone()),
                    }],
                    line: false,
                    markers: true,
                })
                .collect();
            series.insert(
                0,
                Series {
                    style: front_style,
                    points: front
                        .iter()
                        .map(|&i| Point {
                            x: pts[i].0,
                            y: pts[i].1.unwrap_or(floor).max(floor),
                            label: None,
                        })
                        .collect(),
                    line: true,
                    markers: false,
                },
            );
            panels.push(Panel {
                title,
                x_label: xl,
                y_label: "NMSE vs exact Phong (log)".into(),
                x_scale: Scale::Linear,
                y_scale: Scale::Log,
                series,
                hlines: hl.clone(),
            });
        }
    }
    Figure {
        title: format!(
            "shadesim bench: error against cost (lower left is better) — {}",
            rep.machine.cpu
        ),
        columns: 1 + rep.devices.len(),
        panels,
        legend,
    }
}

/// Writes the figure as SVG to `path` and as PNG beside it (same stem, `.png`).
pub fn write_figure(fig: &plot::Figure, path: &std::path::Path) -> Result<Vec<String>, BenchError> {
    let io = |p: &std::path::Path, e| BenchError::Io {
        path: p.display().to_string(),
        source: e,
    };
    let (svg, png) = match path.extension().and_then(|e| e.to_str()) {
        Some("png") => (path.with_extension("svg"), path.to_path_buf()),
        _ => (path.to_path_buf(), path.with_extension("png")),
    };
    crate::util::write_atomic(&svg, fig.to_svg().as_bytes()).map_err(|e| io(&svg, e))?;
    let bytes = fig
        .to_image()
        .try_encode_png()
        .map_err(|e| BenchError::Invalid(format!("{}: {e}", png.display())))?;
    crate::util::write_atomic(&png, &bytes).map_err(|e| io(&png, e))?;
    Ok(vec![svg.display().to_string(), png.display().to_string()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_spread() {
        let t = Timing::from_samples(vec![3.0, 1.0, 2.0, 10.0]);
        assert_eq!((t.median, t.min, t.max, t.repeats), (2.5, 1.0, 10.0, 4));
        assert_eq!(Timing::from_samples(vec![5.0, 1.0, 2.0]).median, 2.0);
    }

    #[test]
    fn pareto_keeps_only_undominated_points() {
        let p = [
            (1.0, Some(1e-3)),
            (2.0, Some(1e-5)),
            (3.0, Some(1e-4)),
            (0.5, None),
        ];
        assert_eq!(pareto_front(&p), vec![0, 1, 3]);
    }

    #[test]
    fn subdivision_quadruples_and_welds() {
        let m = crate::scene::primitives::Primitive::IcoSphere.generate(1);
        let s = subdivide(&m);
        assert_eq!(s.triangles.len(), 4 * m.triangles.len());
        // A closed mesh: V − E + F = 2, each new vertex shared by its two faces.
        let (v, f) = (s.positions.len() as i64, s.triangles.len() as i64);
        assert_eq!(v - 3 * f / 2 + f, 2);
        assert!(s.validate().is_ok());
    }

    #[test]
    fn the_teapot_baseline_is_level_16() {
        let (teapot, _) = crate::scene::file::resolve("teapot").expect("built in");
        let (f, how) = finer_scene(&teapot);
        assert_eq!(f.mesh.triangles.len(), 4 * teapot.mesh.triangles.len());
        assert!(how.contains("level 16"), "{how}");
        assert_eq!(f.camera, teapot.camera);
    }
}
