//! `sweep`: a grid of device-file parameters, run over all cores, streamed to a resumable JSONL.
//!
//! A parameter is a dotted path into the device JSON (`timing.lanes`, `functional.formats.normal`;
//! bare `lanes` means `timing.lanes`) with a list of values. Each grid point's device file is the
//! base file with those fields replaced, re-validated by [`DeviceFile::parse`] (so a misspelt
//! field is an error naming it) before anything runs. The first parameter is the outermost loop.
//!
//! Scenes and methods are axes too, outside the device parameters (scene outermost, then method):
//! an axis with several values adds `scene` / `method` to every point's key and a column to the
//! CSV; with one value it is a constant of the sweep named in the header only, so a one-scene,
//! one-method sweep is written exactly as before the axes existed.
//!
//! The JSONL holds a header line and one line per point, in grid order, keyed by the point's
//! parameter values. Workers take points in grid order; the writer buffers results that finish
//! early, so the file is always a prefix of the grid. No line holds a host time, so the file is
//! byte-identical whatever the thread count and however often the sweep was interrupted; host
//! times go to a separate `<stem>.host.jsonl`. Resuming reads the file, checks the header and the
//! keys, cuts a torn last line, and computes only the points not yet written.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Instant;

use serde::Serialize;
use serde_json::{json, Value};

use crate::bench::{screen_for, BenchError};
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
    /// Scenes (the outermost axis), each with its name as given on the command line.
    pub scenes: Vec<(String, Scene)>,
    /// Methods (the next axis).
    pub cfgs: Vec<ShadeConfig>,
    /// Parameters, outermost first.
    pub params: Vec<Param>,
}

impl SweepPlan {
    /// A plan of one scene and one method.
    pub fn single(
        base: Value,
        base_name: String,
        scene_name: String,
        scene: Scene,
        cfg: ShadeConfig,
        params: Vec<Param>,
    ) -> Self {
        Self {
            base,
            base_name,
            scenes: vec![(scene_name, scene)],
            cfgs: vec![cfg],
            params,
        }
    }

    /// True when a point's pixels can differ from another's: a functional parameter, or
    /// several methods.
    pub fn functional(&self) -> bool {
        self.params.iter().any(Param::functional) || self.cfgs.len() > 1
    }

    /// Every axis with its key name and values, outermost first: `scene` and `method` when
    /// they have several values, then the parameters.
    pub fn axes(&self) -> Vec<(String, Vec<Value>)> {
        let mut v = Vec::new();
        if self.scenes.len() > 1 {
            let names = self.scenes.iter().map(|(n, _)| json!(n)).collect();
            v.push(("scene".to_string(), names));
        }
        if self.cfgs.len() > 1 {
            let names = self.cfgs.iter().map(|c| json!(c.label())).collect();
            v.push(("method".to_string(), names));
        }
        v.extend(
            self.params
                .iter()
                .map(|p| (p.path.clone(), p.values.clone())),
        );
        v
    }
}

/// Where one grid point is on the scene and method axes, and which device file it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GridPoint {
    /// Index into [`SweepPlan::scenes`].
    pub scene: usize,
    /// Index into [`SweepPlan::cfgs`].
    pub method: usize,
    /// Index into [`Grid::devices`].
    pub device: usize,
}

/// A validated grid: each point's axes, device file and key.
pub struct Grid {
    /// Per point, in grid order.
    pub points: Vec<GridPoint>,
    /// Per combination of the device parameters (the inner loops): its device file.
    pub devices: Vec<DeviceFile>,
    /// Per point: its key (`{"timing.lanes": 4, …}`), serialised.
    pub keys: Vec<String>,
}

/// Builds and validates every point of the grid before anything runs.
pub fn grid(plan: &SweepPlan) -> Result<Grid, BenchError> {
    if plan.scenes.is_empty() || plan.cfgs.is_empty() {
        return Err(BenchError::Invalid(
            "a sweep needs at least one scene and one method".into(),
        ));
    }
    for (i, (n, _)) in plan.scenes.iter().enumerate() {
        if plan.scenes[..i].iter().any(|(m, _)| m == n) {
            return Err(BenchError::Invalid(format!(
                "--scene names {n} twice; each scene is one value of the scene axis"
            )));
        }
    }
    for (i, c) in plan.cfgs.iter().enumerate() {
        if plan.cfgs[..i].iter().any(|d| d.label() == c.label()) {
            return Err(BenchError::Invalid(format!(
                "--method names {} twice; each method is one value of the method axis",
                c.label()
            )));
        }
    }
    let mut combos: Vec<Vec<usize>> = vec![Vec::new()];
    for p in &plan.params {
        combos = combos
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
    let mut devices = Vec::with_capacity(combos.len());
    let mut dev_keys = Vec::with_capacity(combos.len());
    for pt in &combos {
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
        dev_keys.push(key);
    }
    let mut points = Vec::new();
    let mut keys = Vec::new();
    for (si, (sname, _)) in plan.scenes.iter().enumerate() {
        for (mi, cfg) in plan.cfgs.iter().enumerate() {
            for (di, dk) in dev_keys.iter().enumerate() {
                let mut key = dk.clone();
                if plan.scenes.len() > 1 {
                    key.insert("scene".into(), json!(sname));
                }
                if plan.cfgs.len() > 1 {
                    key.insert("method".into(), json!(cfg.label()));
                }
                points.push(GridPoint {
                    scene: si,
                    method: mi,
                    device: di,
                });
                keys.push(Value::Object(key).to_string());
            }
        }
    }
    Ok(Grid {
        points,
        devices,
        keys,
    })
}

/// The header line: what the sweep is, so that a resume of a different sweep is refused.
/// `scene` and `method` are a string for one value and a list for several.
pub fn header(plan: &SweepPlan) -> String {
    let one_or_list = |v: Vec<String>| {
        if v.len() == 1 {
            json!(v[0])
        } else {
            json!(v)
        }
    };
    let params: Vec<Value> = plan
        .params
        .iter()
        .map(|p| json!({"path": p.path, "values": p.values}))
        .collect();
    json!({
        "shadesim_sweep": SWEEP_SCHEMA,
        "hw": plan.base_name,
        "base_fnv": format!("{:016x}", crate::util::fnv1a64(plan.base.to_string().as_bytes())),
        "scene": one_or_list(plan.scenes.iter().map(|(n, _)| n.clone()).collect()),
        "method": one_or_list(plan.cfgs.iter().map(ShadeConfig::label).collect()),
        "params": params,
    })
    .to_string()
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

type IdealCache = Mutex<HashMap<(usize, usize, u32, i64), Arc<(Option<Image>, Image)>>>;

/// The ideal counterpart of a method, if it has one.
pub fn method_ideal(cfg: &ShadeConfig) -> Option<ShadeConfig> {
    match cfg.method {
        Method::Adaptive => None,
        _ => Some(*cfg),
    }
}

fn ideals(
    plan: &SweepPlan,
    at: GridPoint,
    dev: &DeviceFile,
    cache: &IdealCache,
) -> Result<Arc<(Option<Image>, Image)>, BenchError> {
    let k = (
        at.scene,
        at.method,
        dev.functional.subpixel_bits,
        dev.functional.guard_band_px,
    );
    if let Some(v) = cache.lock().ok().and_then(|c| c.get(&k).cloned()) {
        return Ok(v);
    }
    let scene = &plan.scenes[at.scene].1;
    let screen = screen_for(scene, dev);
    let exact = ShadeConfig {
        method: Method::Phong,
        normalize: Normalize::Exact,
        classifier: ClassifierKind::Thesis,
    };
    let (ex, _) = raster::ideal::render(scene, &screen, &exact)?;
    let mi = match method_ideal(&plan.cfgs[at.method]) {
        Some(c) => Some(raster::ideal::render(scene, &screen, &c)?.0),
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
    g: &Grid,
    i: usize,
    functional: bool,
    cache: &IdealCache,
) -> Result<PointResult, BenchError> {
    let at = g.points[i];
    let dev = &g.devices[at.device];
    let (scene, cfg) = (&plan.scenes[at.scene].1, &plan.cfgs[at.method]);
    let params: Value = serde_json::from_str(&g.keys[i]).unwrap_or(Value::Null);
    let screen = screen_for(scene, dev);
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
    let out = match device::run(scene, &screen, dev, cfg, &mut RunOptions::default()) {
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
        match raster::reference::render(scene, &screen, &dev.functional, cfg) {
            Ok(refo) => {
                let id = ideals(plan, at, dev, cache)?;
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
    let n = g.keys.len();
    run_range(plan, &g, 0..n, &header(plan), out, threads, progress)
}

/// Runs (or resumes) the points `range` of the grid into `out` under the first line `head`:
/// the one writer of both a whole sweep and a cluster chunk, so that their point lines are the
/// same bytes. `progress(done, total)` counts within the range.
pub fn run_range(
    plan: &SweepPlan,
    g: &Grid,
    range: Range<usize>,
    head: &str,
    out: &Path,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepSummary, BenchError> {
    let (lo, hi) = (range.start, range.end.min(g.keys.len()));
    let n = hi.saturating_sub(lo);
    let state = resume_state(out, head, &g.keys[lo..lo + n])?;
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
    let functional = plan.functional();
    let threads = threads.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BenchError::Invalid(format!("cannot start {threads} threads: {e}")))?;
    let next = AtomicUsize::new(lo + resumed);
    let cache: IdealCache = Mutex::new(HashMap::new());
    let t0 = Instant::now();
    progress(resumed, n);
    let (tx, rx) = mpsc::channel::<(usize, Result<PointResult, BenchError>, f64)>();
    let mut first_err: Option<BenchError> = None;
    std::thread::scope(|s| {
        let (next, cache) = (&next, &cache);
        s.spawn(move || {
            pool.broadcast(|_| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= hi {
                    break;
                }
                let t = Instant::now();
                let r = run_point(plan, g, i, functional, cache);
                let failed = r.is_err();
                if tx.send((i, r, t.elapsed().as_secs_f64())).is_err() || failed {
                    // The writer stopped, or this point failed: take no more points.
                    next.store(hi, Ordering::SeqCst);
                    break;
                }
            });
            drop(tx);
        });
        let mut pending: BTreeMap<usize, (Result<PointResult, BenchError>, f64)> = BTreeMap::new();
        let mut want = lo + resumed;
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
                progress(want - lo, n);
            }
            if first_err.is_some() {
                next.store(hi, Ordering::SeqCst);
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

/// The results as CSV: one column per axis (scene and method when swept, then the
/// parameters), then the measurements.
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
    let axes = plan.axes();
    let head: Vec<String> = axes
        .iter()
        .map(|(path, _)| path.clone())
        .chain(COLS.iter().map(|c| c.to_string()))
        .collect();
    s.push_str(&head.join(","));
    s.push('\n');
    for r in rows {
        let mut cells: Vec<String> = axes
            .iter()
            .map(|(path, _)| cell(r.get("params").and_then(|q| q.get(path))))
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
    use crate::bench::plot::*;
    let functional = plan.functional();
    let has_method_ideal = plan.cfgs.iter().all(|c| method_ideal(c).is_some());
    let axes = plan.axes();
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
        for (pi, (path, values)) in axes.iter().enumerate() {
            // Group rows by the values of the other parameters.
            let mut groups: Vec<(String, Vec<Point>)> = Vec::new();
            for r in rows {
                let params = r.get("params");
                let Some(v) = params.and_then(|q| q.get(path)) else {
                    continue;
                };
                let Some(xi) = values.iter().position(|x| x == v) else {
                    continue;
                };
                let Some(y) = r.get(*metric).and_then(Value::as_f64) else {
                    continue;
                };
                let others: Vec<String> = axes
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != pi)
                    .map(|(_, (q, _))| {
                        format!(
                            "{}={}",
                            short_path(q),
                            params.and_then(|x| x.get(q)).map(label).unwrap_or_default()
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
                title: format!("{} against {}", short_metric(metric), short_path(path)),
                x_label: path.clone(),
                y_label: ylabel.clone(),
                x_scale: Scale::Category(values.iter().map(label).collect()),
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
            plan.scenes
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            plan.base_name,
            plan.cfgs
                .iter()
                .map(ShadeConfig::label)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        columns: axes.len().max(1),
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
mod tests;
