//! `sweep`: a grid of device-file parameters, run over all cores, streamed to a resumable JSONL.
//!
//! A parameter is a dotted path into the device JSON (`timing.lanes`, `functional.formats.normal`;
//! bare `lanes` means `timing.lanes`) with a list of values. Each grid point's device file is the
//! base file with those fields replaced, re-validated by [`DeviceFile::parse`] (so a misspelt
//! field is an error naming it) before anything runs. The first parameter is the outermost loop.
//!
//! The JSONL holds a header line and one line per point, in grid order, keyed by the point's
//! parameter values. Workers take points in grid order; the writer buffers results that finish
//! early, so the file is always a prefix of the grid. No line holds a host time, so the file is
//! byte-identical whatever the thread count and however often the sweep was interrupted; host
//! times go to a separate `<stem>.host.jsonl`. Resuming reads the file, checks the header and the
//! keys, cuts a torn last line, and computes only the points not yet written.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Instant;

use serde::Serialize;
use serde_json::{json, Value};

use super::{screen_for, BenchError};
use crate::device::{self, RunOptions};
use crate::hw::DeviceFile;
use crate::metrics::{self, Image};
use crate::raster;
use crate::scene::Scene;
use crate::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

/// Version of the JSONL header.
pub const SWEEP_SCHEMA: u32 = 1;

/// One swept parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Full dotted path, e.g. `timing.lanes`.
    pub path: String,
    /// Values, in the order given.
    pub values: Vec<Value>,
}

impl Param {
    /// True for a field of the `functional` section (it can change pixels).
    pub fn functional(&self) -> bool {
        self.path.starts_with("functional.")
    }
}

/// Top-level fields of the `functional` section; a path starting with one of them is short for
/// `functional.PATH`, any other path without a section for `timing.PATH`.
pub const FUNCTIONAL_FIELDS: [&str; 10] = [
    "subpixel_bits",
    "guard_band_px",
    "gradient_extra_bits",
    "formats",
    "rounding",
    "overflow",
    "pow",
    "specular_skip",
    "znorm",
    "classifier",
];

/// Parses `PATH=v1,v2,…`. A value is JSON if it parses as JSON (numbers, `true`, quoted
/// strings), otherwise a string (`s1.14`, `midline`). Without a section, the path is completed
/// from [`FUNCTIONAL_FIELDS`] (`formats.normal`) or else with `timing.` (`lanes`, `fifos.pixel`).
pub fn parse_param(spec: &str) -> Result<Param, BenchError> {
    let (path, vals) = spec.split_once('=').ok_or_else(|| {
        BenchError::Invalid(format!(
            "--param {spec}: expected PATH=v1,v2,… (e.g. timing.lanes=1,2,4,8)"
        ))
    })?;
    let path = path.trim();
    if path.is_empty() || path.split('.').any(|s| s.is_empty()) {
        return Err(BenchError::Invalid(format!(
            "--param {spec}: `{path}` is not a dotted field path"
        )));
    }
    let head = path.split('.').next().unwrap_or("");
    let path = if head == "timing" || head == "functional" {
        path.to_string()
    } else if FUNCTIONAL_FIELDS.contains(&head) {
        format!("functional.{path}")
    } else {
        format!("timing.{path}")
    };
    let values: Vec<Value> = vals
        .split(',')
        .map(str::trim)
        .filter(|v| !v.is_empty())
        .map(|v| serde_json::from_str(v).unwrap_or_else(|_| Value::String(v.to_string())))
        .collect();
    if values.is_empty() {
        return Err(BenchError::Invalid(format!("--param {spec}: no values")));
    }
    Ok(Param { path, values })
}

/// Sets the field at dotted `path` in `v` (creating objects on the way, so that a misspelt
/// field reaches the validator, which names it).
pub fn set_path(v: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let mut cur = v;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let obj = cur
            .as_object_mut()
            .ok_or_else(|| format!("`{}` is not an object", parts[..i].join(".")))?;
        if i + 1 == parts.len() {
            obj.insert(p.to_string(), value);
            return Ok(());
        }
        cur = obj
            .entry(p.to_string())
            .or_insert_with(|| Value::Object(Default::default()));
    }
    Ok(())
}

/// What a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The base device file as JSON.
    pub base: Value,
    /// How the base file was named (for messages and the header).
    pub base_name: String,
    /// Scene.
    pub scene: Scene,
    /// Scene as named on the command line.
    pub scene_name: String,
    /// Method.
    pub cfg: ShadeConfig,
    /// Parameters, outermost first.
    pub params: Vec<Param>,
}

/// A validated grid: each point's values and device file.
pub struct Grid {
    /// Per point: the value index of each parameter.
    pub points: Vec<Vec<usize>>,
    /// Per point: its device file.
    pub devices: Vec<DeviceFile>,
    /// Per point: its key (`{"timing.lanes": 4, …}`), serialised.
    pub keys: Vec<String>,
}

/// Builds and validates every point of the grid before anything runs.
pub fn grid(plan: &SweepPlan) -> Result<Grid, BenchError> {
    let mut points: Vec<Vec<usize>> = vec![Vec::new()];
    for p in &plan.params {
        points = points
            .into_iter()
            .flat_map(|pt| {
                (0..p.values.len()).map(move |i| {
                    let mut q = pt.clone();
                    q.push(i);
                    q
                })
            })
            .collect();
    }
    let mut devices = Vec::with_capacity(points.len());
    let mut keys = Vec::with_capacity(points.len());
    for pt in &points {
        let mut v = plan.base.clone();
        let mut key = serde_json::Map::new();
        let mut desc = Vec::new();
        for (p, &i) in plan.params.iter().zip(pt) {
            let val = p.values[i].clone();
            set_path(&mut v, &p.path, val.clone()).map_err(|e| {
                BenchError::Invalid(format!("{}: --param {}: {e}", plan.base_name, p.path))
            })?;
            desc.push(format!("{}={}", p.path, val));
            key.insert(p.path.clone(), val);
        }
        let name = format!("{} with {}", plan.base_name, desc.join(", "));
        devices.push(DeviceFile::parse(&v.to_string(), &name)?);
        keys.push(Value::Object(key).to_string());
    }
    Ok(Grid {
        points,
        devices,
        keys,
    })
}

/// The header line: what the sweep is, so that a resume of a different sweep is refused.
pub fn header(plan: &SweepPlan) -> String {
    let params: Vec<Value> = plan
        .params
        .iter()
        .map(|p| json!({"path": p.path, "values": p.values}))
        .collect();
    json!({
        "shadesim_sweep": SWEEP_SCHEMA,
        "hw": plan.base_name,
        "base_fnv": format!("{:016x}", fnv(plan.base.to_string().as_bytes())),
        "scene": plan.scene_name,
        "method": plan.cfg.label(),
        "params": params,
    })
    .to_string()
}

fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
        (h ^ u64::from(x)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The result of one grid point (one JSONL line).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PointResult {
    /// The parameter values.
    pub params: Value,
    /// Cycles (absent when the run failed).
    pub cycles: Option<u64>,
    /// Fragments shaded.
    pub pixels: Option<u64>,
    /// Fragments per cycle.
    pub pixels_per_cycle: Option<f64>,
    /// Frames per second at the clock.
    pub frames_per_second: Option<f64>,
    /// Mpixels per second at the clock.
    pub mpixels_per_second: Option<f64>,
    /// NMSE of the reference image against the ideal image of the same method (functional
    /// sweeps; absent for adaptive, which has no ideal counterpart).
    pub nmse_vs_method_ideal: Option<f64>,
    /// NMSE of the reference image against the ideal exact-Phong image (functional sweeps).
    pub nmse_vs_exact_phong: Option<f64>,
    /// Device framebuffer equals the reference's (functional sweeps).
    pub bit_exact: Option<bool>,
    /// Why the point failed (an overflow under the `error` policy, a deadlock).
    pub error: Option<String>,
    /// The device's datapath area in NAND2 equivalents from the committed synthesis table
    /// (docs/rtl.md; absent when an entry is missing).
    pub area_nand2: Option<f64>,
    /// Throughput per cost: pixels per cycle per million NAND2 equivalents.
    pub pixels_per_cycle_per_mnand2: Option<f64>,
}

type IdealCache = Mutex<HashMap<(u32, i64), Arc<(Option<Image>, Image)>>>;

/// The ideal counterpart of a method, if it has one.
pub fn method_ideal(cfg: &ShadeConfig) -> Option<ShadeConfig> {
    match cfg.method {
        Method::Adaptive => None,
        _ => Some(*cfg),
    }
}

fn ideals(
    plan: &SweepPlan,
    dev: &DeviceFile,
    cache: &IdealCache,
) -> Result<Arc<(Option<Image>, Image)>, BenchError> {
    let k = (dev.functional.subpixel_bits, dev.functional.guard_band_px);
    if let Some(v) = cache.lock().ok().and_then(|c| c.get(&k).cloned()) {
        return Ok(v);
    }
    let screen = screen_for(&plan.scene, dev);
    let exact = ShadeConfig {
        method: Method::Phong,
        normalize: Normalize::Exact,
        classifier: ClassifierKind::Thesis,
    };
    let (ex, _) = raster::ideal::render(&plan.scene, &screen, &exact)?;
    let mi = match method_ideal(&plan.cfg) {
        Some(c) => Some(raster::ideal::render(&plan.scene, &screen, &c)?.0),
        None => None,
    };
    let v = Arc::new((mi, ex));
    if let Ok(mut c) = cache.lock() {
        c.insert(k, v.clone());
    }
    Ok(v)
}

/// Runs one grid point.
fn run_point(
    plan: &SweepPlan,
    dev: &DeviceFile,
    key: &str,
    functional: bool,
    cache: &IdealCache,
) -> Result<PointResult, BenchError> {
    let params: Value = serde_json::from_str(key).unwrap_or(Value::Null);
    let screen = screen_for(&plan.scene, dev);
    let mut r = PointResult {
        params,
        cycles: None,
        pixels: None,
        pixels_per_cycle: None,
        frames_per_second: None,
        mpixels_per_second: None,
        nmse_vs_method_ideal: None,
        nmse_vs_exact_phong: None,
        bit_exact: None,
        error: None,
        area_nand2: crate::rtl::area::table_area(dev).map(|a| a.total_nand2),
        pixels_per_cycle_per_mnand2: None,
    };
    let out = match device::run(
        &plan.scene,
        &screen,
        dev,
        &plan.cfg,
        &mut RunOptions::default(),
    ) {
        Ok(o) => o,
        Err(e) => {
            r.error = Some(e.to_string());
            return Ok(r);
        }
    };
    let s = &out.stats;
    r.cycles = Some(s.cycles);
    r.pixels = Some(s.pixels);
    r.pixels_per_cycle = Some(s.pixels_per_cycle);
    r.frames_per_second = Some(s.frames_per_second);
    r.mpixels_per_second = Some(s.mpixels_per_second);
    r.pixels_per_cycle_per_mnand2 = r
        .area_nand2
        .filter(|a| *a > 0.0)
        .map(|a| s.pixels_per_cycle / (a / 1e6));
    if functional {
        match raster::reference::render(&plan.scene, &screen, &dev.functional, &plan.cfg) {
            Ok(refo) => {
                let id = ideals(plan, dev, cache)?;
                r.nmse_vs_method_ideal = id.0.as_ref().and_then(|m| metrics::nmse(m, &refo.image));
                r.nmse_vs_exact_phong = metrics::nmse(&id.1, &refo.image);
                r.bit_exact = Some(refo.image == out.image);
            }
            Err(e) => r.error = Some(format!("reference: {e}")),
        }
    }
    Ok(r)
}

/// What a finished (or resumed) sweep did.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    /// Grid points.
    pub points: usize,
    /// Points found already done in the file.
    pub resumed: usize,
    /// Points computed now.
    pub computed: usize,
    /// Worker threads.
    pub threads: usize,
    /// Wall seconds of this invocation's computation.
    pub wall_seconds: f64,
    /// The JSONL.
    pub jsonl: String,
    /// Host times of the points computed now.
    pub host_file: String,
}

/// The sidecar file of host times: `sweep.jsonl` → `sweep.host.jsonl`.
pub fn host_file(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    out.with_file_name(format!("{stem}.host.jsonl"))
}

fn io_err(p: &Path) -> impl Fn(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io {
        path: p.display().to_string(),
        source,
    }
}

/// Reads an existing JSONL, cutting a torn last line; returns how many points are done.
pub fn resume_state(out: &Path, head: &str, keys: &[String]) -> Result<usize, BenchError> {
    let bytes = match std::fs::read(out) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(usize::MAX),
        Err(e) => return Err(io_err(out)(e)),
    };
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let text = String::from_utf8_lossy(&bytes[..keep]).into_owned();
    let mut lines = text.lines();
    let first = match lines.next() {
        Some(l) => l,
        None => {
            // Nothing complete (not even the header): start afresh.
            truncate(out, 0)?;
            return Ok(usize::MAX);
        }
    };
    if first != head {
        return Err(BenchError::Invalid(format!(
            "{}: it holds a different sweep (its header differs from this command's); delete it or choose another --out",
            out.display()
        )));
    }
    let mut done = 0usize;
    let mut good = first.len() + 1;
    for l in lines {
        let ok = serde_json::from_str::<Value>(l)
            .ok()
            .and_then(|v| v.get("params").map(|p| p.to_string()));
        match ok {
            Some(k) if done < keys.len() && k == keys[done] => {
                done += 1;
                good += l.len() + 1;
            }
            Some(k) => {
                return Err(BenchError::Invalid(format!(
                    "{}: line {} holds point {k}, but the grid expects {} there; delete the file or choose another --out",
                    out.display(),
                    done + 2,
                    keys.get(done).map(String::as_str).unwrap_or("no more points")
                )))
            }
            // A line that does not parse can only be a torn tail written before a crash.
            None => break,
        }
    }
    if good != bytes.len() {
        truncate(out, good as u64)?;
    }
    Ok(done)
}

fn truncate(out: &Path, len: u64) -> Result<(), BenchError> {
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(out)
        .map_err(io_err(out))?;
    f.set_len(len).map_err(io_err(out))
}

/// Runs (or resumes) the sweep into `out`; `progress(done, total)` after each written point.
pub fn run_sweep(
    plan: &SweepPlan,
    out: &Path,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepSummary, BenchError> {
    let g = grid(plan)?;
    let head = header(plan);
    let n = g.keys.len();
    let state = resume_state(out, &head, &g.keys)?;
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out)
        .map_err(io_err(out))?;
    let resumed = if state == usize::MAX {
        writeln!(file, "{head}").map_err(io_err(out))?;
        0
    } else {
        state
    };
    let hpath = host_file(out);
    let mut host = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&hpath)
        .map_err(io_err(&hpath))?;
    let functional = plan.params.iter().any(Param::functional);
    let threads = threads.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BenchError::Invalid(format!("cannot start {threads} threads: {e}")))?;
    let next = AtomicUsize::new(resumed);
    let cache: IdealCache = Mutex::new(HashMap::new());
    let t0 = Instant::now();
    progress(resumed, n);
    let (tx, rx) = mpsc::channel::<(usize, Result<PointResult, BenchError>, f64)>();
    let mut first_err: Option<BenchError> = None;
    std::thread::scope(|s| {
        let (next, cache, g) = (&next, &cache, &g);
        s.spawn(move || {
            pool.broadcast(|_| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n {
                    break;
                }
                let t = Instant::now();
                let r = run_point(plan, &g.devices[i], &g.keys[i], functional, cache);
                let failed = r.is_err();
                if tx.send((i, r, t.elapsed().as_secs_f64())).is_err() || failed {
                    // The writer stopped, or this point failed: take no more points.
                    next.store(n, Ordering::SeqCst);
                    break;
                }
            });
            drop(tx);
        });
        let mut pending: BTreeMap<usize, (Result<PointResult, BenchError>, f64)> = BTreeMap::new();
        let mut want = resumed;
        for (i, r, secs) in rx.iter() {
            pending.insert(i, (r, secs));
            while let Some((r, secs)) = pending.remove(&want) {
                if first_err.is_some() {
                    break;
                }
                let line = match r.and_then(|p| {
                    serde_json::to_string(&p).map_err(|e| BenchError::Invalid(e.to_string()))
                }) {
                    Ok(l) => l,
                    Err(e) => {
                        first_err = Some(e);
                        break;
                    }
                };
                if let Err(e) = writeln!(file, "{line}").and_then(|_| file.flush()) {
                    first_err = Some(io_err(out)(e));
                    break;
                }
                let _ = writeln!(
                    host,
                    "{}",
                    json!({"params": serde_json::from_str::<Value>(&g.keys[want]).unwrap_or(Value::Null), "host_seconds": secs, "threads": threads})
                );
                want += 1;
                progress(want, n);
            }
            if first_err.is_some() {
                next.store(n, Ordering::SeqCst);
            }
        }
    });
    if let Some(e) = first_err {
        return Err(e);
    }
    let wall = t0.elapsed().as_secs_f64();
    let _ = writeln!(
        host,
        "{}",
        json!({"summary": {"points": n, "resumed": resumed, "computed": n - resumed, "threads": threads, "wall_seconds": wall}})
    );
    Ok(SweepSummary {
        points: n,
        resumed,
        computed: n - resumed,
        threads,
        wall_seconds: wall,
        jsonl: out.display().to_string(),
        host_file: hpath.display().to_string(),
    })
}

/// Reads the finished JSONL's point lines.
pub fn read_results(out: &Path) -> Result<Vec<Value>, BenchError> {
    let text = std::fs::read_to_string(out).map_err(io_err(out))?;
    Ok(text
        .lines()
        .skip(1)
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect())
}

fn cell(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.clone()
            }
        }
        Some(v) => v.to_string(),
    }
}

/// The results as CSV: one column per parameter, then the measurements.
pub fn to_csv(plan: &SweepPlan, rows: &[Value]) -> String {
    const COLS: [&str; 11] = [
        "cycles",
        "pixels",
        "pixels_per_cycle",
        "frames_per_second",
        "mpixels_per_second",
        "nmse_vs_method_ideal",
        "nmse_vs_exact_phong",
        "bit_exact",
        "error",
        "area_nand2",
        "pixels_per_cycle_per_mnand2",
    ];
    let mut s = String::new();
    let head: Vec<String> = plan
        .params
        .iter()
        .map(|p| p.path.clone())
        .chain(COLS.iter().map(|c| c.to_string()))
        .collect();
    s.push_str(&head.join(","));
    s.push('\n');
    for r in rows {
        let mut cells: Vec<String> = plan
            .params
            .iter()
            .map(|p| cell(r.get("params").and_then(|q| q.get(&p.path))))
            .collect();
        cells.extend(COLS.iter().map(|c| cell(r.get(*c))));
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

fn label(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// The sweep figure: throughput (pixels/cycle) against each parameter, one line per value
/// combination of the others; for functional sweeps, NMSE against each parameter too.
pub fn sweep_figure(plan: &SweepPlan, rows: &[Value]) -> super::plot::Figure {
    use super::plot::*;
    let functional = plan.params.iter().any(Param::functional);
    let has_method_ideal = method_ideal(&plan.cfg).is_some();
    let nmse_field = if has_method_ideal {
        "nmse_vs_method_ideal"
    } else {
        "nmse_vs_exact_phong"
    };
    let mut legend: Vec<LegendEntry> = Vec::new();
    let mut panels = Vec::new();
    let mut metrics_: Vec<(&str, String, Scale)> =
        vec![("pixels_per_cycle", "pixels per cycle".into(), Scale::Linear)];
    if functional {
        metrics_.push((
            nmse_field,
            if has_method_ideal {
                "NMSE vs ideal of the method (log)".into()
            } else {
                "NMSE vs exact Phong (log)".into()
            },
            Scale::Log,
        ));
    }
    for (metric, ylabel, yscale) in &metrics_ {
        for (pi, p) in plan.params.iter().enumerate() {
            // Group rows by the values of the other parameters.
            let mut groups: Vec<(String, Vec<Point>)> = Vec::new();
            for r in rows {
                let params = r.get("params");
                let Some(v) = params.and_then(|q| q.get(&p.path)) else {
                    continue;
                };
                let Some(xi) = p.values.iter().position(|x| x == v) else {
                    continue;
                };
                let Some(y) = r.get(*metric).and_then(Value::as_f64) else {
                    continue;
                };
                let others: Vec<String> = plan
                    .params
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != pi)
                    .map(|(_, q)| {
                        format!(
                            "{}={}",
                            short_path(&q.path),
                            params
                                .and_then(|x| x.get(&q.path))
                                .map(label)
                                .unwrap_or_default()
                        )
                    })
                    .collect();
                let g = if others.is_empty() {
                    "all".to_string()
                } else {
                    others.join(" ")
                };
                let pt = Point {
                    x: xi as f64,
                    y,
                    label: None,
                };
                match groups.iter_mut().find(|(k, _)| *k == g) {
                    Some((_, v)) => v.push(pt),
                    None => groups.push((g, vec![pt])),
                }
            }
            let series = groups
                .into_iter()
                .map(|(g, points)| {
                    let style = match legend.iter().position(|e| e.text == g) {
                        Some(i) => i,
                        None => {
                            let i = legend.len();
                            legend.push(LegendEntry {
                                text: g,
                                color: PALETTE[i % PALETTE.len()],
                                marker: marker_of(i),
                            });
                            i
                        }
                    };
                    Series {
                        style,
                        points,
                        line: true,
                        markers: true,
                    }
                })
                .collect();
            panels.push(Panel {
                title: format!("{} against {}", short_metric(metric), short_path(&p.path)),
                x_label: p.path.clone(),
                y_label: ylabel.clone(),
                x_scale: Scale::Category(p.values.iter().map(label).collect()),
                y_scale: yscale.clone(),
                series,
                hlines: if *yscale == Scale::Log {
                    vec![(1e-4, "1e-4 indistinguishable".into())]
                } else {
                    Vec::new()
                },
            });
        }
    }
    Figure {
        title: format!(
            "shadesim sweep: {} on {} ({})",
            plan.scene_name,
            plan.base_name,
            plan.cfg.label()
        ),
        columns: plan.params.len().max(1),
        panels,
        legend,
    }
}

fn short_path(p: &str) -> String {
    p.trim_start_matches("timing.")
        .trim_start_matches("functional.")
        .to_string()
}

fn short_metric(m: &str) -> &str {
    match m {
        "pixels_per_cycle" => "throughput",
        _ => "NMSE",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_with_shorthand_and_types() {
        let p = parse_param("lanes=1,2,4").expect("valid");
        assert_eq!(p.path, "timing.lanes");
        assert_eq!(p.values, vec![json!(1), json!(2), json!(4)]);
        let f = parse_param("functional.formats.normal=s1.12,s1.16").expect("valid");
        assert!(f.functional());
        assert_eq!(f.values[0], json!("s1.12"));
        assert!(parse_param("lanes").is_err());
        assert_eq!(
            parse_param("fifos.pixel=2").expect("ok").path,
            "timing.fifos.pixel"
        );
        assert_eq!(
            parse_param("znorm.target_lsb=0.5").expect("ok").path,
            "functional.znorm.target_lsb"
        );
        assert!(parse_param("a..b=1").is_err());
    }

    #[test]
    fn a_misspelt_field_is_refused_by_name() {
        let base: Value =
            serde_json::from_str(include_str!("../../hw/baseline.json")).expect("json");
        let (scene, _) = crate::scene::file::resolve("cube").expect("built in");
        let plan = SweepPlan {
            base,
            base_name: "hw/baseline.json".into(),
            scene,
            scene_name: "cube".into(),
            cfg: ShadeConfig::default(),
            params: vec![parse_param("timing.lanez=1,2").expect("syntax")],
        };
        let e = grid(&plan).err().expect("refused").to_string();
        assert!(e.contains("lanez"), "{e}");
    }
}
