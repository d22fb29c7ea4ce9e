//! Scene-driven sets: run the cycle-level device with a transfer probe and write every unit
//! boundary's words, their cycle stamps, the framebuffer and the manifest.

use std::collections::HashMap;
use std::path::Path;

use crate::device::{self, Probe, RunOptions, Tap, Transfer};
use crate::hw::DeviceFile;
use crate::scene::screen::{project, ProjectConfig};
use crate::scene::{Scene, SpecularModel};
use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;
use crate::shade::znorm::{self, Fallback};
use crate::shade::ShadeConfig;

use super::layout::Widths;
use super::{write_file, FileInfo, Manifest, StreamInfo, VectorError, CHECKSUM, SCHEMA_VERSION};

/// What a scene-driven set is made from.
#[derive(Debug, Clone)]
pub struct SceneSpec {
    /// Built-in scene name or scene/mesh file.
    pub scene: String,
    /// Image size.
    pub size: (u32, u32),
    /// Method, normalisation, classifier.
    pub cfg: ShadeConfig,
}

/// Stream words: (cycle stamp, field values including the lane).
pub(crate) type Words = Vec<(u64, Vec<i128>)>;

#[derive(Default)]
struct Collect {
    t: Vec<Transfer>,
}

impl Probe for Collect {
    fn wants_transfers(&self) -> bool {
        true
    }
    fn transfer(&mut self, t: &Transfer) {
        self.t.push(*t);
    }
}

/// Loads a scene at a size.
pub(crate) fn load_scene(spec: &str, size: (u32, u32)) -> Result<Scene, VectorError> {
    let (mut scene, _) =
        crate::scene::file::resolve(spec).map_err(|e| VectorError::Scene(e.to_string()))?;
    scene.width = size.0;
    scene.height = size.1;
    Ok(scene)
}

/// Parses the embedded device file.
pub(crate) fn parse_device(text: &str, source: &str) -> Result<DeviceFile, VectorError> {
    DeviceFile::parse(text, source).map_err(|e| VectorError::Bad {
        path: source.to_string(),
        msg: e.to_string(),
    })
}

/// The pow unit's input for a unit normal: S = N·H (Blinn) or V·R, clamped to [0, 1]
/// (docs/pipeline.md §2), computed with the datapath's own units.
pub(crate) fn spec_x(dp: &mut Datapath, fr: &Frame, n: [i64; 3]) -> Result<i64, VectorError> {
    let s = match fr.model {
        SpecularModel::Blinn => dp.dot.dot(n, fr.h)?,
        SpecularModel::Phong => {
            let d = dp.dot.dot(n, fr.l)?;
            let t = dp.vr.mul(d, n[2])?;
            let fd = dp.func.formats.dot.frac();
            let fnm = dp.func.formats.normal.frac();
            let (a, b) = (2 * t as i128, fr.l[2] as i128);
            let (v, from) = if fd >= fnm {
                (a - (b << (fd - fnm)), fd)
            } else {
                ((a << (fnm - fd)) - b, fnm)
            };
            crate::fixed::round::requantize(
                "vr_sub",
                v,
                from,
                dp.func.formats.dot,
                dp.func.rounding.lighting,
                crate::fixed::Overflow::Saturate,
            )?
            .0
        }
    };
    Ok(s.clamp(0, dp.pow_one()))
}

/// The `frame.const` word: the per-frame constants the lighting and level units read
/// (light and half vectors, kd·Ii, ks·Ii, ambient, the pow skip, 255.0, 2ε, model, n).
pub(crate) fn frame_const(fr: &Frame) -> Words {
    let mut v: Vec<i128> = vec![0];
    v.extend(fr.l.iter().chain(&fr.h).map(|&c| c as i128));
    v.extend(
        fr.kd_ii
            .iter()
            .chain(&fr.ks_ii)
            .chain(&fr.amb)
            .map(|&c| c as i128),
    );
    v.push(fr.skip_below.is_some() as i128);
    v.push(fr.skip_below.unwrap_or(0) as i128);
    v.push(fr.accum_255 as i128);
    v.push(fr.znorm_two_eps as i128);
    v.push((fr.model == SpecularModel::Phong) as i128);
    v.push(fr.n as i128);
    vec![(0, v)]
}

/// Fallback code of a plan: 0 none, 1 ends only, 2 antiparallel, 3 depth limit.
pub(crate) fn fallback_code(f: Option<Fallback>) -> i128 {
    match f {
        None => 0,
        Some(Fallback::EndsOnly) => 1,
        Some(Fallback::Antiparallel) => 2,
        Some(Fallback::DepthLimit) => 3,
    }
}

/// The level unit's steps for a span, exactly as `znorm::plan` runs them:
/// (k, c, z_k, z_(k+1), recip(z_k), reached).
pub(crate) fn level_steps(
    dp: &mut Datapath,
    fr: &Frame,
    na: [i64; 3],
    nb: [i64; 3],
    len: u32,
) -> Result<Vec<[i128; 6]>, VectorError> {
    let mut out = Vec::new();
    if len <= 1 {
        return Ok(out);
    }
    let c = dp.dot.dot(na, nb)?;
    if c < fr.fallback_cos {
        return Ok(out);
    }
    let kmax = znorm::max_levels(len);
    let mut z = znorm::z_first(dp, c)?;
    out.push([0, c as i128, 0, z as i128, 0, znorm::reached(fr, z) as i128]);
    let mut k = 0u32;
    while !znorm::reached(fr, z) && k < kmax {
        k += 1;
        let r = dp.zrecip.recip(z)?;
        let zn = znorm::z_next(dp, z)?;
        out.push([
            k as i128,
            0,
            z as i128,
            zn as i128,
            r as i128,
            znorm::reached(fr, zn) as i128,
        ]);
        z = zn;
    }
    Ok(out)
}

/// Writes streams, the header and the manifest's file list; returns (streams, files).
pub(crate) fn write_streams(
    out: &Path,
    w: &Widths,
    streams: &[(String, Words, bool)],
) -> Result<(Vec<StreamInfo>, Vec<FileInfo>), VectorError> {
    let mut infos = Vec::new();
    let mut files = Vec::new();
    for (name, words, timed) in streams {
        let layout = w.layout(name).ok_or_else(|| VectorError::Bad {
            path: out.display().to_string(),
            msg: format!("no layout for stream {name}"),
        })?;
        let mut text = String::with_capacity(words.len() * (layout.hex_digits as usize + 1));
        let mut cyc = String::new();
        for (c, v) in words {
            text.push_str(&layout.pack(name, v)?);
            text.push('\n');
            if *timed {
                cyc.push_str(&format!("{c:x}\n"));
            }
        }
        let file = format!("{name}.hex");
        files.push(write_file(out, &file, "values", &text)?);
        let cycles_file = if *timed {
            let f = format!("{name}.cycles");
            files.push(write_file(out, &f, "timing", &cyc)?);
            Some(f)
        } else {
            None
        };
        infos.push(StreamInfo {
            name: name.clone(),
            file,
            cycles_file,
            words: words.len() as u64,
            layout,
        });
    }
    // Every known stream's layout, whether or not this set has it, so that one testbench
    // compiles against any set of these formats.
    let mut names: Vec<&str> = super::layout::ALL_STREAMS.to_vec();
    for s in streams {
        if !names.contains(&s.0.as_str()) {
            names.push(s.0.as_str());
        }
    }
    files.push(write_file(out, "fields.svh", "header", &w.header(&names))?);
    Ok((infos, files))
}

/// Creates `dir` and copies the device file text into it.
pub(crate) fn prepare_dir(out: &Path, dev_text: &str) -> Result<(), VectorError> {
    std::fs::create_dir_all(out).map_err(|source| VectorError::Io {
        path: out.display().to_string(),
        source,
    })?;
    write_file(out, "device.json", "input", dev_text)?;
    Ok(())
}

/// Writes the manifest.
pub(crate) fn write_manifest(out: &Path, m: &Manifest) -> Result<(), VectorError> {
    let text = serde_json::to_string_pretty(m).map_err(|e| VectorError::Bad {
        path: out.join("manifest.json").display().to_string(),
        msg: e.to_string(),
    })? + "\n";
    write_file(out, "manifest.json", "manifest", &text)?;
    Ok(())
}

/// Runs `spec` on the device in `dev_text` and writes its set into `out`.
pub fn generate_scene(
    spec: &SceneSpec,
    dev_text: &str,
    dev_source: &str,
    out: &Path,
) -> Result<Manifest, VectorError> {
    let dev = parse_device(dev_text, dev_source)?;
    let scene = load_scene(&spec.scene, spec.size)?;
    let func = dev.functional.clone();
    let screen = project(
        &scene,
        &ProjectConfig {
            subpixel_bits: func.subpixel_bits,
            guard_band_px: func.guard_band_px,
        },
    );
    let mut col = Collect::default();
    let res = {
        let mut opts = RunOptions {
            probes: vec![&mut col],
            ..Default::default()
        };
        device::run(&scene, &screen, &dev, &spec.cfg, &mut opts)?
    };
    let mut dp = Datapath::new(&func, scene.material.n);
    let fr = Frame::new(&scene, &func, &dp);
    let mut by: HashMap<Tap, Vec<Transfer>> = HashMap::new();
    for t in col.t {
        by.entry(t.tap).or_default().push(t);
    }
    for v in by.values_mut() {
        v.sort_by_key(|t| (t.cycle, t.lane));
    }
    let get = |tap: Tap| by.get(&tap).cloned().unwrap_or_default();
    let plain = |tap: Tap| -> Words {
        let n = tap.fields().len();
        get(tap)
            .iter()
            .map(|t| {
                let mut v = vec![t.lane as i128];
                v.extend_from_slice(&t.v[..n]);
                (t.cycle, v)
            })
            .collect()
    };
    let mut streams: Vec<(String, Words, bool)> = Vec::new();
    for tap in [
        Tap::SetupIn,
        Tap::SetupOut,
        Tap::InterpIn,
        Tap::InterpOut,
        Tap::NormIn,
        Tap::NormOut,
    ] {
        let port = if matches!(tap, Tap::SetupIn | Tap::InterpIn | Tap::NormIn) {
            "in"
        } else {
            "out"
        };
        streams.push((format!("{}.{port}", tap.unit()), plain(tap), true));
    }
    // The z-recurrence: spans in, plans out, and the level unit's steps of each span.
    let zin = get(Tap::ZspanIn);
    let mut plans: HashMap<(u16, i128, i128), (i128, i128)> = HashMap::new();
    let mut lvl_in: Words = Vec::new();
    let mut lvl_out: Words = Vec::new();
    for t in &zin {
        let na = [t.v[4], t.v[5], t.v[6]].map(|c| c as i64);
        let nb = [t.v[7], t.v[8], t.v[9]].map(|c| c as i64);
        let len = (t.v[3] - t.v[2]) as u32;
        let plan = znorm::plan(&mut dp, &fr, na, nb, len)?;
        plans.insert(
            (t.lane, t.v[0], t.v[1]),
            (plan.levels as i128, fallback_code(plan.fallback)),
        );
        let l = t.lane as i128;
        for s in level_steps(&mut dp, &fr, na, nb, len)? {
            lvl_in.push((t.cycle, vec![l, t.v[0], t.v[1], s[0], s[1], s[2]]));
            lvl_out.push((t.cycle, vec![l, t.v[0], t.v[1], s[0], s[3], s[4], s[5]]));
        }
    }
    streams.push(("znorm_span.in".into(), plain(Tap::ZspanIn), true));
    let zout: Words = get(Tap::ZspanOut)
        .iter()
        .map(|t| {
            let (lv, fb) = plans
                .get(&(t.lane, t.v[0], t.v[1]))
                .copied()
                .unwrap_or((0, 0));
            let v = vec![t.lane as i128, t.v[0], t.v[1], t.v[2], t.v[3], lv, fb];
            (t.cycle, v)
        })
        .collect();
    streams.push(("znorm_span.out".into(), zout, true));
    streams.push(("znorm_level.in".into(), lvl_in, true));
    streams.push(("znorm_level.out".into(), lvl_out, true));
    streams.push(("lighting.in".into(), plain(Tap::LightIn), true));
    streams.push(("lighting.out".into(), plain(Tap::LightOut), true));
    // The pow unit: x and x^n of each pixel that used it, from its unit normal.
    let mut normals: HashMap<(i128, i128, i128), [i64; 3]> = HashMap::new();
    for t in get(Tap::LightIn) {
        normals.insert(
            (t.v[0], t.v[1], t.v[2]),
            [t.v[3], t.v[4], t.v[5]].map(|c| c as i64),
        );
    }
    let mut pow_x: HashMap<(i128, i128, i128), (i64, i64)> = HashMap::new();
    for t in get(Tap::PowIn) {
        let key = (t.v[0], t.v[1], t.v[2]);
        let n = normals.get(&key).copied().unwrap_or([0; 3]);
        let x = spec_x(&mut dp, &fr, n)?;
        pow_x.insert(key, (x, dp.pow.pow(x)));
    }
    let pw = |tap: Tap, out: bool| -> Words {
        get(tap)
            .iter()
            .map(|t| {
                let (x, p) = pow_x
                    .get(&(t.v[0], t.v[1], t.v[2]))
                    .copied()
                    .unwrap_or((0, 0));
                let mut v = vec![t.lane as i128, t.v[0], t.v[1], t.v[2]];
                if out {
                    v.push(p as i128);
                } else {
                    v.extend([fr.n as i128, x as i128]);
                }
                (t.cycle, v)
            })
            .collect()
    };
    streams.push(("pow.in".into(), pw(Tap::PowIn, false), true));
    streams.push(("pow.out".into(), pw(Tap::PowOut, true), true));
    streams.push(("frame.const".into(), frame_const(&fr), false));
    streams.push(("depth.in".into(), plain(Tap::DepthIn), true));
    streams.push(("depth.out".into(), plain(Tap::DepthOut), true));
    // The whole device: triangles in (input order), the framebuffer out.
    let mut dev_in: Words = plain(Tap::SetupIn)
        .into_iter()
        .map(|(_, v)| (0, v[1..].to_vec()))
        .collect();
    dev_in.sort_by_key(|w| w.1[0]);
    streams.push(("device.in".into(), dev_in, false));
    let fb: Words = res
        .image
        .pixels
        .iter()
        .map(|c| (0, c.iter().map(|&x| x as i128).collect()))
        .collect();
    streams.push(("framebuffer".into(), fb, false));
    prepare_dir(out, dev_text)?;
    let w = Widths::new(&func);
    let (infos, mut files) = write_streams(out, &w, &streams)?;
    files.push(write_file(
        out,
        "device.cycles",
        "timing",
        &format!("{:x}\n", res.stats.cycles),
    )?);
    let m = Manifest {
        schema_version: SCHEMA_VERSION,
        kind: "scene".into(),
        generator: format!("shadesim {}", env!("CARGO_PKG_VERSION")),
        scene: spec.scene.clone(),
        size: [spec.size.0, spec.size.1],
        method: Some(spec.cfg),
        method_label: spec.cfg.label(),
        seed: None,
        device_file: "device.json".into(),
        device_name: dev.name.clone(),
        device_source: dev_source.to_string(),
        functional: func,
        cycles: Some(res.stats.cycles),
        triangles: screen.tris.len() as u64,
        fragments: res.stats.pixels,
        checksum_algorithm: CHECKSUM.into(),
        streams: infos,
        files,
    };
    write_manifest(out, &m)?;
    Ok(m)
}

/// Reads `dir/manifest.json`.
pub fn read_manifest(dir: &Path) -> Result<Manifest, VectorError> {
    let p = dir.join("manifest.json");
    let text = std::fs::read_to_string(&p).map_err(|source| VectorError::Io {
        path: p.display().to_string(),
        source,
    })?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| VectorError::Bad {
        path: p.display().to_string(),
        msg: e.to_string(),
    })?;
    if m.schema_version != SCHEMA_VERSION {
        return Err(VectorError::Bad {
            path: p.display().to_string(),
            msg: format!(
                "schema version {} is not the supported {SCHEMA_VERSION}",
                m.schema_version
            ),
        });
    }
    Ok(m)
}

/// Regenerates the set in `dir` (from its manifest and embedded device.json) into `out`.
pub fn regenerate(dir: &Path, out: &Path) -> Result<Manifest, VectorError> {
    let m = read_manifest(dir)?;
    let dp = dir.join(&m.device_file);
    let dev_text = std::fs::read_to_string(&dp).map_err(|source| VectorError::Io {
        path: dp.display().to_string(),
        source,
    })?;
    let size = (m.size[0], m.size[1]);
    match m.kind.as_str() {
        "scene" => {
            let cfg = m.method.ok_or_else(|| VectorError::Bad {
                path: dir.join("manifest.json").display().to_string(),
                msg: "a scene set needs `method`".into(),
            })?;
            let spec = SceneSpec {
                scene: m.scene.clone(),
                size,
                cfg,
            };
            generate_scene(&spec, &dev_text, &m.device_source, out)
        }
        "units" => super::units::generate_units(
            &dev_text,
            &m.device_source,
            &m.scene,
            m.seed.unwrap_or(1),
            out,
        ),
        k => Err(VectorError::Bad {
            path: dir.join("manifest.json").display().to_string(),
            msg: format!("unknown set kind `{k}` (expected scene or units)"),
        }),
    }
}
