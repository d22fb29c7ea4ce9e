//! The viewer's HTTP API (docs/viewer.md): query parameters to validated render jobs, the
//! renders themselves (cached, bounded, superseded), comparisons and uploads.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::Path;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use clap::ValueEnum;
use glam::DVec3;
use serde_json::{json, Value};

use shadesim::device::timeline::TimelineProbe;
use shadesim::device::{self, Probe, RunOptions, STATE_NAMES};
use shadesim::hw::{DeviceFile, PowConfig};
use shadesim::metrics::compare::{compare, diff_heatmap, ComparisonJson};
use shadesim::metrics::Image;
use shadesim::scene::file::{bounding_sphere, scene_from_loaded, validate_look, Look};
use shadesim::scene::load::{parse_mesh, MeshFormat};
use shadesim::scene::Scene;
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

use crate::cli::common::{parse_size, screen_of};
use crate::cli::render::{device_render_stats, Model};

/// Largest image the viewer renders (each side, and in all): a page is a few hundred pixels
/// wide, and one request must not occupy the machine for minutes.
pub const MAX_VIEW_SIDE: u32 = 2048;
/// Largest mesh upload in bytes.
pub const MAX_UPLOAD_BYTES: usize = 32 << 20;
/// Uploaded scenes kept (the oldest is dropped first).
pub const MAX_UPLOADS: usize = 16;
/// Bins of the activity timeline.
pub const TIMELINE_BINS: usize = 400;
/// Bytes of finished renders kept for reuse (the page asks for a render's image, its
/// statistics and its comparison separately).
pub const CACHE_BYTES: usize = 256 << 20;
/// Longest a request waits for a render slot before it is answered 503.
pub const SLOT_WAIT: Duration = Duration::from_secs(120);

/// An API failure: its HTTP status and one sentence.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: u16,
    /// One sentence.
    pub sentence: String,
}

fn bad(s: impl Into<String>) -> ApiError {
    ApiError {
        status: 400,
        sentence: s.into(),
    }
}

/// Decodes `%XX` and `+` of a query component.
fn decode(s: &str) -> Result<String, ApiError> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' => {
                let hex = b
                    .get(i + 1..i + 3)
                    .and_then(|h| std::str::from_utf8(h).ok())
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                    .ok_or_else(|| bad("the query has a malformed %-escape"))?;
                out.push(hex);
                i += 2;
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8(out).map_err(|_| bad("the query is not UTF-8 text"))
}

/// Parses a query string into names and values; a name given twice is an error.
pub fn parse_query(q: &str) -> Result<BTreeMap<String, String>, ApiError> {
    let mut m = BTreeMap::new();
    for part in q.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').unwrap_or((part, ""));
        let (k, v) = (decode(k)?, decode(v)?);
        if m.insert(k.clone(), v).is_some() {
            return Err(bad(format!("parameter `{k}` is given twice")));
        }
    }
    Ok(m)
}

/// A value shortened for an error message (a hostile query may be long).
fn shown(v: &str) -> String {
    let mut s: String = v.chars().take(40).collect();
    if v.chars().count() > 40 {
        s.push('…');
    }
    s.escape_default().to_string()
}

fn enum_param<T: ValueEnum>(name: &str, v: &str) -> Result<T, ApiError> {
    T::from_str(v, true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|x| x.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        bad(format!(
            "parameter `{name}` is `{}`, but it must be one of {}",
            shown(v),
            names.join(", ")
        ))
    })
}

fn num_param(name: &str, v: &str) -> Result<f64, ApiError> {
    match v.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(bad(format!(
            "parameter `{name}` is `{}`, but it must be a finite number",
            shown(v)
        ))),
    }
}

fn vec_param<const N: usize>(name: &str, v: &str) -> Result<[f64; N], ApiError> {
    let parts: Vec<&str> = v.split(',').collect();
    if parts.len() != N {
        return Err(bad(format!(
            "parameter `{name}` is `{}`, but it must be {N} comma-separated numbers",
            shown(v)
        )));
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = num_param(name, p)?;
    }
    Ok(out)
}

/// The pow unit choice of a pane.
fn pow_param(v: &str, dev: &DeviceFile) -> Result<PowConfig, ApiError> {
    let v = v.trim().to_ascii_lowercase().replace('-', "_");
    let bits_of_dev = match dev.functional.pow {
        PowConfig::Table { table_bits } => table_bits,
        _ => 10,
    };
    match v.as_str() {
        "exact" => Ok(PowConfig::Exact),
        "square_multiply" => Ok(PowConfig::SquareMultiply),
        "table" => Ok(PowConfig::Table {
            table_bits: bits_of_dev,
        }),
        _ => match v.strip_prefix("table:").map(str::parse::<u32>) {
            Some(Ok(b)) => Ok(PowConfig::Table { table_bits: b }),
            _ => Err(bad(format!(
                "parameter `pow` is `{}`, but it must be exact, square_multiply, table or table:BITS",
                shown(&v)
            ))),
        },
    }
}

fn pow_name(p: PowConfig) -> String {
    match p {
        PowConfig::Exact => "exact".into(),
        PowConfig::SquareMultiply => "square_multiply".into(),
        PowConfig::Table { table_bits } => format!("table:{table_bits}"),
    }
}

/// One named scene the server can render.
pub struct SceneEntry {
    /// The id a query names it by.
    pub id: String,
    /// Shown name.
    pub name: String,
    /// Where it came from: built-in, the command line, or an upload.
    pub origin: &'static str,
    /// The scene.
    pub scene: Arc<Scene>,
}

fn scene_json(e: &SceneEntry) -> Value {
    let s = &e.scene;
    json!({
        "id": e.id,
        "name": e.name,
        "origin": e.origin,
        "triangles": s.mesh.triangles.len(),
        "size": format!("{}x{}", s.width, s.height),
        "n": s.material.n,
        "ka": s.material.ka,
        "kd": s.material.kd,
        "ks": s.material.ks,
        "ia": s.ia,
        "ii": s.ii,
        "light": s.light_dir.to_array(),
    })
}

/// A validated render request.
#[derive(Clone)]
pub struct Job {
    /// Canonical form of everything that changes the result (the cache key).
    pub key: String,
    model: Model,
    cfg: ShadeConfig,
    hw: String,
    dev: Arc<DeviceFile>,
    scene: Arc<Scene>,
    look: Look,
    rotate: [f64; 2],
    window: (u64, u64),
    /// The page's supersession tag and sequence number, if given.
    pub supersede: Option<(String, u64)>,
}

/// A finished render.
pub struct Rendered {
    /// The image.
    pub image: Image,
    /// Its PNG.
    pub png: Vec<u8>,
    /// `/api/stats` body.
    pub stats: Vec<u8>,
    /// FNV-1a of the pixels, hex.
    pub hash: String,
}

/// A render in progress or done; requests for the same job share it.
struct Slot {
    done: Mutex<Option<Result<Arc<Rendered>, ApiError>>>,
    cv: Condvar,
}

#[derive(Default)]
struct Cache {
    map: HashMap<String, Arc<Slot>>,
    order: VecDeque<(String, usize)>,
    bytes: usize,
}

/// The server's state.
pub struct State {
    scenes: Mutex<Vec<SceneEntry>>,
    next_upload: Mutex<u64>,
    default_scene: String,
    devices: Vec<(String, Arc<DeviceFile>)>,
    cache: Mutex<Cache>,
    running: Mutex<usize>,
    slot_cv: Condvar,
    slots: usize,
    latest: Mutex<HashMap<String, u64>>,
}

/// The device files compiled in, by name.
const BUILTIN_DEVICES: &[(&str, &str)] = &[
    ("midline4", include_str!("../../../hw/midline4.json")),
    ("parallel4", include_str!("../../../hw/parallel4.json")),
    ("pipelined", include_str!("../../../hw/pipelined.json")),
    ("iterative", include_str!("../../../hw/iterative.json")),
    ("baseline", include_str!("../../../hw/baseline.json")),
];

impl State {
    /// The state for `serve --scene S --hw FILE`; `start_scene` is already resolved.
    pub fn new(
        start: Option<(String, Scene)>,
        start_hw: Option<(String, DeviceFile)>,
    ) -> anyhow::Result<State> {
        let mut scenes = Vec::new();
        let mut default_scene = shadesim::scene::builtin::DEFAULT_SCENE.to_string();
        for (name, _) in shadesim::scene::file::builtin_names() {
            if let Some(s) = shadesim::scene::builtin::build(name) {
                scenes.push(SceneEntry {
                    id: name.to_string(),
                    name: name.to_string(),
                    origin: "built-in",
                    scene: Arc::new(s),
                });
            }
        }
        if let Some((name, s)) = start {
            if scenes.iter().any(|e| e.id == name) {
                default_scene = name;
            } else {
                default_scene = "start".into();
                scenes.push(SceneEntry {
                    id: "start".into(),
                    name: s.name.clone(),
                    origin: "command line",
                    scene: Arc::new(s),
                });
            }
        }
        let mut devices = Vec::new();
        if let Some((name, d)) = start_hw {
            devices.push((name, Arc::new(d)));
        }
        for (name, text) in BUILTIN_DEVICES {
            if devices.iter().any(|(n, _)| n == name) {
                continue;
            }
            let d = DeviceFile::parse(text, &format!("hw/{name}.json (built in)"))?;
            devices.push((name.to_string(), Arc::new(d)));
        }
        let slots = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .clamp(1, 4);
        Ok(State {
            scenes: Mutex::new(scenes),
            next_upload: Mutex::new(1),
            default_scene,
            devices,
            cache: Mutex::new(Cache::default()),
            running: Mutex::new(0),
            slot_cv: Condvar::new(),
            slots,
            latest: Mutex::new(HashMap::new()),
        })
    }

    /// `GET /api/scenes`: the scenes, the devices and the defaults the page starts from.
    pub fn scenes_json(&self) -> Value {
        let scenes = lock(&self.scenes);
        let list: Vec<Value> = scenes.iter().map(scene_json).collect();
        let devices: Vec<Value> = self
            .devices
            .iter()
            .map(|(n, d)| json!({"name": n, "device": d.name, "pow": pow_name(d.functional.pow)}))
            .collect();
        json!({
            "default_scene": self.default_scene,
            "scenes": list,
            "devices": devices,
            "max_side": MAX_VIEW_SIDE,
            "max_upload_bytes": MAX_UPLOAD_BYTES,
        })
    }

    fn scene(&self, id: &str) -> Result<Arc<Scene>, ApiError> {
        let scenes = lock(&self.scenes);
        scenes
            .iter()
            .find(|e| e.id == id)
            .map(|e| Arc::clone(&e.scene))
            .ok_or_else(|| {
                bad(format!(
                    "parameter `scene` is `{}`, which is neither a built-in scene nor an upload this server holds",
                    shown(id)
                ))
            })
    }

    /// Validates a render query: every parameter named like the CLI option, every value
    /// checked as the CLI checks it.
    pub fn job(&self, query: &str) -> Result<Job, ApiError> {
        let q = parse_query(query)?;
        const KNOWN: &[&str] = &[
            "scene",
            "model",
            "method",
            "normalize",
            "classifier",
            "hw",
            "size",
            "n",
            "ka",
            "kd",
            "ks",
            "ia",
            "ii",
            "light",
            "pow",
            "rotate",
            "vcd_window",
            "supersede",
            "seq",
        ];
        if let Some(k) = q.keys().find(|k| !KNOWN.contains(&k.as_str())) {
            return Err(bad(format!(
                "parameter `{}` is unknown (docs/viewer.md lists them)",
                shown(k)
            )));
        }
        let get = |k: &str| q.get(k).map(String::as_str);
        let scene_id = get("scene").unwrap_or(&self.default_scene).to_string();
        let scene = self.scene(&scene_id)?;
        let model = match get("model") {
            Some(v) => enum_param::<Model>("model", v)?,
            None => Model::Reference,
        };
        let cfg = ShadeConfig {
            method: get("method")
                .map(|v| enum_param::<Method>("method", v))
                .transpose()?
                .unwrap_or(Method::Phong),
            normalize: get("normalize")
                .map(|v| enum_param::<Normalize>("normalize", v))
                .transpose()?
                .unwrap_or(Normalize::Exact),
            classifier: get("classifier")
                .map(|v| enum_param::<ClassifierKind>("classifier", v))
                .transpose()?
                .unwrap_or(ClassifierKind::Thesis),
        };
        if model != Model::Ideal && cfg.normalize == Normalize::Slerp {
            return Err(bad(
                "normalize=slerp is the ideal renderer's counterpart of znorm and is not modelled by the reference or the device; use model=ideal for it, or normalize=znorm or exact",
            ));
        }
        if model == Model::Ideal && cfg.method == Method::Adaptive {
            return Err(bad(
                "the ideal model has no adaptive method (its classifier is a device decision); choose flat, gouraud or phong",
            ));
        }
        let (hw, base) = match get("hw") {
            None => self.devices[0].clone(),
            Some(v) => self
                .devices
                .iter()
                .find(|(n, _)| n == v)
                .cloned()
                .ok_or_else(|| {
                    let names: Vec<&str> = self.devices.iter().map(|(n, _)| n.as_str()).collect();
                    bad(format!(
                        "parameter `hw` is `{}`, but it must be one of {}",
                        shown(v),
                        names.join(", ")
                    ))
                })?,
        };
        let dev = match get("pow") {
            None => base,
            Some(v) => {
                let p = pow_param(v, &base)?;
                let mut d = (*base).clone();
                d.functional.pow = p;
                d.functional
                    .validate(&format!("device {hw} with pow {}", pow_name(p)))
                    .map_err(|e| bad(e.to_string()))?;
                Arc::new(d)
            }
        };
        let mut look = Look {
            light: scene.light_dir,
            material: scene.material,
            ia: scene.ia,
            ii: scene.ii,
            resolution: [scene.width, scene.height],
            background: scene.background,
            ..Look::default()
        };
        if let Some(v) = get("size") {
            let (w, h) = parse_size(v).map_err(|e| bad(format!("parameter `size`: {e}")))?;
            if w > MAX_VIEW_SIDE || h > MAX_VIEW_SIDE {
                return Err(bad(format!(
                    "parameter `size` is {w}x{h}, but the viewer renders at most {MAX_VIEW_SIDE} pixels a side (shadesim render has no such limit)"
                )));
            }
            look.resolution = [w, h];
        }
        let [w, h] = look.resolution;
        if w > MAX_VIEW_SIDE || h > MAX_VIEW_SIDE {
            // A large built-in (teapot_hd) shown at the largest size the viewer renders.
            let s = f64::from(MAX_VIEW_SIDE) / f64::from(w.max(h));
            look.resolution = [
                ((f64::from(w) * s) as u32).max(1),
                ((f64::from(h) * s) as u32).max(1),
            ];
        }
        if let Some(v) = get("n") {
            look.material.n = v.trim().parse().map_err(|_| {
                bad(format!(
                    "parameter `n` is `{}`, but it must be a whole number",
                    shown(v)
                ))
            })?;
        }
        for (k, slot) in [
            ("ka", &mut look.material.ka),
            ("kd", &mut look.material.kd),
            ("ks", &mut look.material.ks),
        ] {
            if let Some(v) = get(k) {
                *slot = num_param(k, v)?;
            }
        }
        if let Some(v) = get("ia") {
            look.ia = vec_param::<3>("ia", v)?;
        }
        if let Some(v) = get("ii") {
            look.ii = vec_param::<3>("ii", v)?;
        }
        if let Some(v) = get("light") {
            look.light = DVec3::from_array(vec_param::<3>("light", v)?);
        }
        validate_look(&look).map_err(|e| {
            bad(format!(
                "parameter {}",
                e.strip_prefix("field ")
                    .unwrap_or(&e)
                    .replace("material.", "")
            ))
        })?;
        let rotate = match get("rotate") {
            None => [0.0, 0.0],
            Some(v) => {
                let r = vec_param::<2>("rotate", v)?;
                if r.iter().any(|a| a.abs() > 3600.0) {
                    return Err(bad(format!(
                        "parameter `rotate` is `{}`, but each angle must be within ±3600 degrees",
                        shown(v)
                    )));
                }
                r
            }
        };
        let window = match get("vcd_window") {
            None => (0, u64::MAX),
            Some(v) => {
                let (a, b) = v.split_once("..").ok_or_else(|| {
                    bad(format!(
                        "parameter `vcd_window` is `{}`, but it must be FROM..TO",
                        shown(v)
                    ))
                })?;
                let a: u64 = a.trim().parse().map_err(|_| {
                    bad("parameter `vcd_window`: FROM is not a whole number".to_string())
                })?;
                let b: u64 = b.trim().parse().map_err(|_| {
                    bad("parameter `vcd_window`: TO is not a whole number".to_string())
                })?;
                if b <= a {
                    return Err(bad("parameter `vcd_window`: TO must be greater than FROM"));
                }
                (a, b)
            }
        };
        let supersede = match (get("supersede"), get("seq")) {
            (None, None) => None,
            (Some(t), Some(s)) if t.len() <= 64 => Some((
                t.to_string(),
                s.parse::<u64>().map_err(|_| {
                    bad(format!(
                        "parameter `seq` is `{}`, but it must be a whole number",
                        shown(s)
                    ))
                })?,
            )),
            _ => {
                return Err(bad(
                    "parameters `supersede` (at most 64 characters) and `seq` go together",
                ))
            }
        };
        let key = format!(
            "{scene_id}|{model:?}|{cfg:?}|{hw}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{rotate:?}|{window:?}",
            dev.functional.pow,
            look.resolution,
            look.material,
            look.ia,
            look.ii,
            look.light.to_array(),
        );
        Ok(Job {
            key,
            model,
            cfg,
            hw,
            dev,
            scene,
            look,
            rotate,
            window,
            supersede,
        })
    }

    /// Registers this request as its tag's newest (a newer one supersedes it).
    pub fn announce(&self, job: &Job) {
        if let Some((tag, seq)) = &job.supersede {
            let mut l = lock(&self.latest);
            if l.len() > 4096 {
                l.clear();
            }
            let e = l.entry(tag.clone()).or_insert(0);
            *e = (*e).max(*seq);
        }
    }

    fn superseded(&self, job: &Job) -> bool {
        match &job.supersede {
            None => false,
            Some((tag, seq)) => lock(&self.latest).get(tag).is_some_and(|l| l > seq),
        }
    }

    /// Waits for one of the bounded render slots; gives up when superseded or after
    /// [`SLOT_WAIT`].
    fn acquire(&self, job: Option<&Job>) -> Result<SlotGuard<'_>, ApiError> {
        let t0 = Instant::now();
        let mut running = lock(&self.running);
        loop {
            if job.is_some_and(|j| self.superseded(j)) {
                return Err(superseded());
            }
            if *running < self.slots {
                *running += 1;
                return Ok(SlotGuard(self));
            }
            if t0.elapsed() > SLOT_WAIT {
                return Err(ApiError {
                    status: 503,
                    sentence: "the server is busy rendering; try again".into(),
                });
            }
            running = self
                .slot_cv
                .wait_timeout(running, Duration::from_millis(50))
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
    }

    /// The render of `job`: from the cache, shared with an identical request in flight, or
    /// made now.
    pub fn rendered(&self, job: &Job) -> Result<Arc<Rendered>, ApiError> {
        loop {
            match self.rendered_once(job) {
                // The render this request waited on was dropped for a newer request of
                // another sequence number; if this one is not stale, it renders itself.
                Err(e) if e.status == 409 && !self.superseded(job) => continue,
                r => return r,
            }
        }
    }

    fn rendered_once(&self, job: &Job) -> Result<Arc<Rendered>, ApiError> {
        let (slot, owner) = {
            let mut c = lock(&self.cache);
            match c.map.get(&job.key) {
                Some(s) => (Arc::clone(s), false),
                None => {
                    let s = Arc::new(Slot {
                        done: Mutex::new(None),
                        cv: Condvar::new(),
                    });
                    c.map.insert(job.key.clone(), Arc::clone(&s));
                    (s, true)
                }
            }
        };
        if !owner {
            let mut d = lock(&slot.done);
            loop {
                if let Some(r) = d.as_ref() {
                    return r.clone();
                }
                d = slot.cv.wait(d).unwrap_or_else(|e| e.into_inner());
            }
        }
        let result = self
            .acquire(Some(job))
            .and_then(|_guard| render(job).map(Arc::new));
        {
            let mut c = lock(&self.cache);
            match &result {
                Ok(r) => {
                    let size = 3 * r.image.pixels.len() + r.png.len() + r.stats.len();
                    c.order.push_back((job.key.clone(), size));
                    c.bytes += size;
                    while c.bytes > CACHE_BYTES && c.order.len() > 1 {
                        if let Some((k, s)) = c.order.pop_front() {
                            c.map.remove(&k);
                            c.bytes -= s;
                        }
                    }
                }
                // Failures are not kept: a superseded or busy request may succeed later.
                Err(_) => {
                    c.map.remove(&job.key);
                }
            }
        }
        *lock(&slot.done) = Some(result.clone());
        slot.cv.notify_all();
        result
    }

    /// `POST /api/scene?name=FILE.EXT`: parses the body with the mesh loaders.
    pub fn upload(&self, query: &str, body: &[u8]) -> Result<Value, ApiError> {
        let q = parse_query(query)?;
        if let Some(k) = q.keys().find(|k| k.as_str() != "name") {
            return Err(bad(format!(
                "parameter `{}` is unknown; an upload takes only `name`",
                shown(k)
            )));
        }
        let name = q.get("name").ok_or_else(|| {
            bad("an upload needs parameter `name` (the file's name, for its format)")
        })?;
        // Only the last path component: the name is a label and a format, never a path.
        let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
        if base.is_empty() || base.len() > 200 {
            return Err(bad(
                "parameter `name` must be a file name of 1 to 200 characters",
            ));
        }
        let format = MeshFormat::from_path(Path::new(base)).ok_or_else(|| {
            bad(format!(
                "{}: the mesh format is unknown (the extension must be .obj, .3ds or .ply)",
                shown(base)
            ))
        })?;
        if body.len() > MAX_UPLOAD_BYTES {
            return Err(ApiError {
                status: 413,
                sentence: format!(
                    "{base}: it is {} bytes, more than the {MAX_UPLOAD_BYTES} an upload may have",
                    body.len()
                ),
            });
        }
        let _guard = self.acquire(None)?;
        let loaded = parse_mesh(body, format, base).map_err(|e| bad(e.to_string()))?;
        let stem = Path::new(base)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "upload".into());
        let (scene, warnings) = scene_from_loaded(base, &stem, loaded).map_err(bad)?;
        let id = {
            let mut n = lock(&self.next_upload);
            let id = format!("upload{n}");
            *n += 1;
            id
        };
        let entry = SceneEntry {
            id: id.clone(),
            name: stem,
            origin: "upload",
            scene: Arc::new(scene),
        };
        let mut j = scene_json(&entry);
        j["warnings"] = json!(warnings);
        let mut scenes = lock(&self.scenes);
        let uploads = scenes.iter().filter(|e| e.origin == "upload").count();
        if uploads >= MAX_UPLOADS {
            if let Some(i) = scenes.iter().position(|e| e.origin == "upload") {
                scenes.remove(i);
            }
        }
        scenes.push(entry);
        Ok(j)
    }

    /// `GET /api/compare?a=QUERY&b=QUERY`: the two panes' renders compared (A is the
    /// reference image); with `diff`, the heat-map PNG instead.
    pub fn compare(&self, query: &str, heatmap: bool) -> Result<Vec<u8>, ApiError> {
        let q = parse_query(query)?;
        if let Some(k) = q.keys().find(|k| !["a", "b"].contains(&k.as_str())) {
            return Err(bad(format!(
                "parameter `{}` is unknown; a comparison takes `a` and `b`",
                shown(k)
            )));
        }
        let (Some(qa), Some(qb)) = (q.get("a"), q.get("b")) else {
            return Err(bad(
                "a comparison needs parameters `a` and `b`, each a render query",
            ));
        };
        let ja = self
            .job(qa)
            .map_err(|e| bad(format!("pane A: {}", e.sentence)))?;
        let jb = self
            .job(qb)
            .map_err(|e| bad(format!("pane B: {}", e.sentence)))?;
        let ra = self.rendered(&ja)?;
        let rb = self.rendered(&jb)?;
        if heatmap {
            if (ra.image.width, ra.image.height) != (rb.image.width, rb.image.height) {
                return Err(bad("the two panes' images differ in size"));
            }
            return diff_heatmap(&ra.image, &rb.image)
                .try_encode_png()
                .map_err(internal);
        }
        let c = compare(&ra.image, &rb.image).map_err(|e| bad(e.to_string()))?;
        let j = ComparisonJson::new(&c, "A", "B", ra.image.width, ra.image.height);
        serde_json::to_vec(&j).map_err(internal)
    }
}

fn superseded() -> ApiError {
    ApiError {
        status: 409,
        sentence: "superseded by a newer request from the same pane".into(),
    }
}

fn internal(e: impl std::fmt::Display) -> ApiError {
    ApiError {
        status: 500,
        sentence: e.to_string(),
    }
}

struct SlotGuard<'a>(&'a State);

impl Drop for SlotGuard<'_> {
    fn drop(&mut self) {
        *lock(&self.0.running) -= 1;
        self.0.slot_cv.notify_all();
    }
}

/// Locks a mutex, recovering it if a holder panicked (release builds abort instead).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Rotates the object about its bounding sphere's centre: `yaw` about the camera's up axis,
/// then `pitch` about its right axis (degrees), so dragging turns it as seen.
fn rotate_scene(scene: &mut Scene, yaw: f64, pitch: f64) {
    if yaw == 0.0 && pitch == 0.0 {
        return;
    }
    let cam = &scene.camera;
    let fwd = (cam.target - cam.eye).normalize_or_zero();
    let right = fwd.cross(cam.up).normalize_or_zero();
    let up = right.cross(fwd).normalize_or_zero();
    if right == DVec3::ZERO || up == DVec3::ZERO {
        return;
    }
    let (centre, _) = bounding_sphere(&scene.mesh);
    let rot = |axis: DVec3, deg: f64, v: DVec3| {
        // Rodrigues' formula with libm's sin and cos: the same bits on every machine.
        let a = deg.to_radians();
        let (s, c) = (libm::sin(a), libm::cos(a));
        v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
    };
    let turn = |v: DVec3| rot(right, pitch, rot(up, yaw, v));
    for p in scene.mesh.positions.iter_mut() {
        *p = centre + turn(*p - centre);
    }
    if let Some(ns) = scene.mesh.normals.as_mut() {
        for n in ns.iter_mut() {
            *n = turn(*n);
            let l = n.length();
            if l > 0.0 {
                *n /= l;
            }
        }
    }
}

fn fnv1a(bytes: &[u8]) -> String {
    format!("{:016x}", shadesim::util::fnv1a64(bytes))
}

/// The per-unit activity timeline as JSON: per bin, busy and stalled per mille.
fn timeline_json(t: &TimelineProbe) -> Value {
    let units: Vec<Value> = t
        .units
        .iter()
        .enumerate()
        .map(|(u, name)| {
            let mut busy = Vec::with_capacity(t.bins.len());
            let mut stalled = Vec::with_capacity(t.bins.len());
            let mut why = Vec::with_capacity(t.bins.len());
            for b in &t.bins {
                let s = b[u];
                let total: u64 = s.iter().sum();
                let pm = |x: u64| (x * 1000 + total / 2).checked_div(total).unwrap_or(0);
                busy.push(pm(s[device::ST_BUSY as usize]));
                let st = s[device::ST_OUT_FULL as usize]
                    + s[device::ST_RESOURCE as usize]
                    + s[device::ST_ORDER as usize];
                stalled.push(pm(st));
                // The bin's main stall reason (0 none): what the colour of a stall shows.
                let reasons = [
                    s[device::ST_OUT_FULL as usize],
                    s[device::ST_RESOURCE as usize],
                    s[device::ST_ORDER as usize],
                ];
                let top = (0..3).max_by_key(|&i| (reasons[i], 3 - i)).unwrap_or(0);
                why.push(if st == 0 { 0 } else { top as u64 + 1 });
            }
            json!({"name": name, "busy": busy, "stalled": stalled, "reason": why})
        })
        .collect();
    json!({
        "from": t.from,
        "to": t.end.min(t.to).max(t.from),
        "bin_cycles": t.bin_cycles,
        "bins": t.bins.len(),
        "states": STATE_NAMES,
        "reasons": ["none", "output full", "resource", "order"],
        "units": units,
    })
}

/// Makes one render.
fn render(job: &Job) -> Result<Rendered, ApiError> {
    let mut scene = (*job.scene).clone();
    // The camera was framed for the scene's own aspect; a new size keeps the framing.
    scene.width = job.look.resolution[0];
    scene.height = job.look.resolution[1];
    scene.material = job.look.material;
    scene.ia = job.look.ia;
    scene.ii = job.look.ii;
    scene.light_dir = job.look.light.normalize();
    rotate_scene(&mut scene, job.rotate[0], job.rotate[1]);
    let dev = &*job.dev;
    let screen = screen_of(&scene, dev);
    let t0 = Instant::now();
    let mut device_json = Value::Null;
    let (image, stats) = match job.model {
        Model::Ideal => shadesim::raster::ideal::render(&scene, &screen, &job.cfg)
            .map_err(|e| bad(e.to_string()))?,
        Model::Reference => {
            let out =
                shadesim::raster::reference::render(&scene, &screen, &dev.functional, &job.cfg)
                    .map_err(internal)?;
            (out.image, out.stats)
        }
        Model::Device => {
            let mut tl = TimelineProbe::new(job.window.0, job.window.1, TIMELINE_BINS);
            let probes: Vec<&mut dyn Probe> = vec![&mut tl];
            let mut opts = RunOptions {
                probes,
                ..RunOptions::default()
            };
            let out = device::run(&scene, &screen, dev, &job.cfg, &mut opts).map_err(internal)?;
            drop(opts);
            let stats = device_render_stats(&out.stats, &screen);
            device_json = json!({
                "stats": out.stats,
                "timeline": timeline_json(&tl),
            });
            (out.image, stats)
        }
    };
    let secs = t0.elapsed().as_secs_f64();
    let png = image.try_encode_png().map_err(internal)?;
    let hash = fnv1a(image.pixels.as_flattened());
    let stats = json!({
        "scene": scene.name,
        "model": job.model,
        "method": job.cfg.label(),
        "hw": job.hw,
        "pow": pow_name(dev.functional.pow),
        "width": image.width,
        "height": image.height,
        "render_seconds": secs,
        "image_hash": hash,
        "stats": stats,
        "roots_per_phong_pixel": stats.roots_per_phong_pixel(),
        "device": device_json,
    });
    let stats = serde_json::to_vec(&stats).map_err(internal)?;
    Ok(Rendered {
        image,
        png,
        stats,
        hash,
    })
}
