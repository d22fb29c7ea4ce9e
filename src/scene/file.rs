//! Scene files (JSON), camera framing, and [`resolve`]: a built-in name, a scene file or a mesh
//! file in, a fully resolved [`Scene`] out. The format is documented in docs/scene.md.

use super::builtin;
use super::load::{self, LoadError};
use super::normals::{self, NormalWeighting};
use super::primitives::Primitive;
use super::teapot;
use super::unit;
use super::{Camera, Material, Mesh, Projection, Scene, SpecularModel, UpAxis};
use glam::DVec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a scene could not be resolved; every message is one sentence naming the file.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// Neither a built-in name nor a file type shadesim reads.
    #[error("`{0}` is neither a built-in scene (see `shadesim scenes`) nor a .json, .obj, .3ds, .ply or .bpt file")]
    Unknown(String),
    /// The file could not be read.
    #[error("{path}: cannot read it ({reason})")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// The file was read but its content is wrong.
    #[error("{path}: {msg}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the field.
        msg: String,
    },
    /// The mesh loader rejected a mesh file.
    #[error(transparent)]
    Mesh(#[from] LoadError),
}

/// Largest scene file read (a scene file is a few hundred bytes; this stops a runaway read).
pub const MAX_SCENE_FILE_BYTES: u64 = 1 << 20;
/// Largest side of an image.
pub const MAX_SIDE: u32 = 16384;
/// Largest pixel count of an image (2^26).
pub const MAX_PIXELS: u64 = 1 << 26;
/// Largest specular exponent.
pub const MAX_EXPONENT: u32 = 100_000;

/// A scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    name: Option<String>,
    object: ObjectSpec,
    #[serde(default)]
    transform: TransformSpec,
    camera: Option<serde_json::Value>,
    light: Option<[f64; 3]>,
    material: Option<MaterialSpec>,
    ia: Option<[f64; 3]>,
    ii: Option<[f64; 3]>,
    resolution: Option<[u32; 2]>,
    background: Option<[u8; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectSpec {
    primitive: Option<Primitive>,
    level: Option<u32>,
    mesh: Option<String>,
    normals: Option<NormalsSpec>,
    crease_deg: Option<f64>,
    up_axis: Option<UpAxis>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum NormalsSpec {
    File,
    Angle,
    Area,
}

/// Object-to-world transform: scale, then rotate about x, y, z (in that order), then translate.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformSpec {
    /// Translation.
    #[serde(default)]
    pub translate: [f64; 3],
    /// Rotation angles in degrees about x, then y, then z (world axes).
    #[serde(default)]
    pub rotate_deg: [f64; 3],
    /// Scale: a number or one per axis.
    #[serde(default)]
    pub scale: Scale,
}

impl Default for TransformSpec {
    fn default() -> Self {
        TransformSpec {
            translate: [0.0; 3],
            rotate_deg: [0.0; 3],
            scale: Scale::Uniform(1.0),
        }
    }
}

/// A uniform or per-axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged, expecting = "a number or an array of three numbers")]
pub enum Scale {
    /// The same factor on every axis.
    Uniform(f64),
    /// One factor per axis.
    Axes([f64; 3]),
}

impl Default for Scale {
    fn default() -> Self {
        Scale::Uniform(1.0)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialSpec {
    ka: Option<f64>,
    kd: Option<f64>,
    ks: Option<f64>,
    n: Option<u32>,
    specular: Option<SpecularModel>,
}

/// A camera as a scene file gives it: every field optional, the rest framed automatically.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Eye position; default: on `direction` from the target, framing the bounding sphere.
    pub eye: Option<[f64; 3]>,
    /// Point looked at; default: the centre of the object's bounding box.
    pub target: Option<[f64; 3]>,
    /// Up vector; default the scene's up axis (+y, or +z for a z-up model).
    pub up: Option<[f64; 3]>,
    /// From the target towards the eye when `eye` is absent; default [`DEFAULT_VIEW_DIR`]
    /// (turned by [`UpAxis::from_y_up`] for a z-up model).
    pub direction: Option<[f64; 3]>,
    /// Projection; default perspective with a 30° vertical field of view.
    pub projection: Option<ProjectionSpec>,
    /// Near plane distance; default just in front of the bounding sphere.
    pub near: Option<f64>,
    /// Far plane distance; default just behind the bounding sphere.
    pub far: Option<f64>,
}

/// A projection with optional parameters (framed automatically when absent).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ProjectionSpec {
    /// Orthographic; `half_height` defaults to what frames the bounding sphere.
    Orthographic {
        /// World units from the view centre to the top edge.
        half_height: Option<f64>,
    },
    /// Perspective; `fov_y_deg` defaults to 30.
    Perspective {
        /// Vertical field of view in degrees, in (0, 180).
        fov_y_deg: Option<f64>,
    },
}

/// Direction from the target to the eye of an automatic camera: a 3/4 view from the front
/// right, above.
pub const DEFAULT_VIEW_DIR: [f64; 3] = [0.5, 0.45, 1.0];
/// Vertical field of view of an automatic perspective camera.
pub const DEFAULT_FOV_Y_DEG: f64 = 30.0;
/// How much room an automatic camera leaves around the bounding sphere.
const FRAME_MARGIN: f64 = 1.04;

fn finite3(field: &str, v: [f64; 3]) -> Result<DVec3, String> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(DVec3::from_array(v))
    } else {
        Err(format!("field `{field}` has a non-finite component {v:?}"))
    }
}

/// The bounding sphere (centre of the bounding box, largest distance to it) of a mesh.
pub fn bounding_sphere(mesh: &Mesh) -> (DVec3, f64) {
    let (lo, hi) = mesh.bounds();
    let c = (lo + hi) * 0.5;
    let r = mesh
        .positions
        .iter()
        .map(|p| (*p - c).length())
        .fold(0.0, f64::max);
    (c, if r > 0.0 { r } else { 1.0 })
}

/// Builds a camera from `spec`, framing `mesh`'s bounding sphere in a `width`×`height` image
/// where the spec leaves something out. The error names the camera field at fault.
pub fn frame_camera(
    mesh: &Mesh,
    spec: &CameraSpec,
    up_axis: UpAxis,
    width: u32,
    height: u32,
) -> Result<Camera, String> {
    let (centre, r) = bounding_sphere(mesh);
    let aspect = f64::from(width) / f64::from(height);
    let target = match spec.target {
        Some(t) => finite3("camera.target", t)?,
        None => centre,
    };
    let up = match spec.up {
        Some(u) => finite3("camera.up", u)?,
        None => up_axis.vector(),
    };
    if unit(up) == DVec3::ZERO {
        return Err("field `camera.up` must not be the zero vector".into());
    }
    let projection = spec
        .projection
        .unwrap_or(ProjectionSpec::Perspective { fov_y_deg: None });
    let fov = match projection {
        ProjectionSpec::Perspective { fov_y_deg } => {
            let f = fov_y_deg.unwrap_or(DEFAULT_FOV_Y_DEG);
            if !(f.is_finite() && f > 0.0 && f < 180.0) {
                return Err(format!(
                    "field `camera.projection.fov_y_deg` is {f}, but it must be in (0, 180)"
                ));
            }
            Some(f)
        }
        ProjectionSpec::Orthographic { .. } => None,
    };
    // Half the smaller field of view decides the distance at which the sphere fits.
    let eye = match spec.eye {
        Some(e) => finite3("camera.eye", e)?,
        None => {
            let d = match spec.direction {
                Some(d) => finite3("camera.direction", d)?,
                None => up_axis.from_y_up(DVec3::from_array(DEFAULT_VIEW_DIR)),
            };
            let d = unit(d);
            if d == DVec3::ZERO {
                return Err("field `camera.direction` must not be the zero vector".into());
            }
            let dist = match fov {
                Some(f) => {
                    let t = libm::tan(f * (std::f64::consts::PI / 360.0));
                    let t = t * aspect.min(1.0);
                    // sin(atan t) = t / sqrt(1 + t²)
                    r * FRAME_MARGIN * (1.0 + t * t).sqrt() / t
                }
                None => 3.0 * r,
            };
            target + d * dist
        }
    };
    let view = eye - target;
    if unit(view) == DVec3::ZERO {
        return Err("fields `camera.eye` and `camera.target` must differ".into());
    }
    if unit(view.cross(up)) == DVec3::ZERO {
        return Err("field `camera.up` must not be parallel to the view direction".into());
    }
    let dist_c = (eye - centre).length();
    let near = match spec.near {
        Some(n) => n,
        None => (dist_c - r * FRAME_MARGIN).max(r * 0.01),
    };
    let far = match spec.far {
        Some(f) => f,
        None => (dist_c + r * FRAME_MARGIN).max(near * 2.0),
    };
    if !(near.is_finite() && near > 0.0) {
        return Err(format!("field `camera.near` is {near}, but it must be > 0"));
    }
    if !(far.is_finite() && far > near) {
        return Err(format!(
            "field `camera.far` is {far}, but it must be greater than near ({near})"
        ));
    }
    let projection = match (projection, fov) {
        (_, Some(f)) => Projection::Perspective { fov_y_deg: f },
        (
            ProjectionSpec::Orthographic {
                half_height: Some(h),
            },
            None,
        ) => {
            if !(h.is_finite() && h > 0.0) {
                return Err(format!(
                    "field `camera.projection.half_height` is {h}, but it must be > 0"
                ));
            }
            Projection::Orthographic { half_height: h }
        }
        _ => Projection::Orthographic {
            half_height: r * FRAME_MARGIN / aspect.min(1.0),
        },
    };
    Ok(Camera {
        eye,
        target,
        up,
        near,
        far,
        projection,
    })
}

/// Applies `t` to the mesh in place: positions by scale·rotate·translate, normals by the
/// inverse transpose (then renormalised), and reversed winding if the transform mirrors.
pub fn apply_transform(mesh: &mut Mesh, t: &TransformSpec) -> Result<(), String> {
    let tr = finite3("transform.translate", t.translate)?;
    let rot = finite3("transform.rotate_deg", t.rotate_deg)?;
    let s = match t.scale {
        Scale::Uniform(s) => DVec3::splat(s),
        Scale::Axes(a) => DVec3::from_array(a),
    };
    if !s.is_finite() || s.x == 0.0 || s.y == 0.0 || s.z == 0.0 {
        return Err(format!(
            "field `transform.scale` is {:?}, but every factor must be finite and non-zero",
            s.to_array()
        ));
    }
    let rad = rot * (std::f64::consts::PI / 180.0);
    let (sx, cx) = (libm::sin(rad.x), libm::cos(rad.x));
    let (sy, cy) = (libm::sin(rad.y), libm::cos(rad.y));
    let (sz, cz) = (libm::sin(rad.z), libm::cos(rad.z));
    let rotate = |v: DVec3| {
        let v = DVec3::new(v.x, cx * v.y - sx * v.z, sx * v.y + cx * v.z);
        let v = DVec3::new(cy * v.x + sy * v.z, v.y, -sy * v.x + cy * v.z);
        DVec3::new(cz * v.x - sz * v.y, sz * v.x + cz * v.y, v.z)
    };
    for p in mesh.positions.iter_mut() {
        *p = rotate(*p * s) + tr;
    }
    // Say so here, rather than later as a camera or framing problem.
    if let Some(p) = mesh
        .positions
        .iter()
        .find(|p| !p.is_finite() || p.abs().max_element() > 1e150)
    {
        return Err(format!(
            "field `transform` takes a vertex to {:?}, beyond the ±1e150 that the camera and projection can handle",
            p.to_array()
        ));
    }
    if let Some(ns) = mesh.normals.as_mut() {
        for n in ns.iter_mut() {
            *n = unit(rotate(*n / s));
        }
    }
    if s.x * s.y * s.z < 0.0 {
        for tri in mesh.triangles.iter_mut() {
            tri.swap(1, 2);
        }
    }
    Ok(())
}

/// The remaining parameters of a scene, with the default scene's values as defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Look {
    /// Camera spec (framed automatically where empty).
    pub camera: CameraSpec,
    /// Direction towards the light in eye space (normalised on assembly).
    pub light: DVec3,
    /// Material.
    pub material: Material,
    /// Ambient intensity.
    pub ia: [f64; 3],
    /// Light intensity.
    pub ii: [f64; 3],
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Background colour.
    pub background: [u8; 3],
    /// Which world axis the automatic camera keeps up.
    pub up_axis: UpAxis,
}

impl Default for Look {
    fn default() -> Self {
        Look {
            camera: CameraSpec::default(),
            light: builtin::default_light(),
            material: Material::default(),
            ia: builtin::DEFAULT_IA,
            ii: builtin::DEFAULT_II,
            resolution: [builtin::DEFAULT_SIDE, builtin::DEFAULT_SIDE],
            background: builtin::DEFAULT_BACKGROUND,
            up_axis: UpAxis::Y,
        }
    }
}

/// Checks the ranges of every parameter; the error names the field.
pub fn validate_look(look: &Look) -> Result<(), String> {
    let [w, h] = look.resolution;
    if !(1..=MAX_SIDE).contains(&w) || !(1..=MAX_SIDE).contains(&h) {
        return Err(format!(
            "field `resolution` is {w}×{h}, but each side must be in 1..={MAX_SIDE}"
        ));
    }
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(format!(
            "field `resolution` is {w}×{h}, more than the {MAX_PIXELS} pixels allowed"
        ));
    }
    let m = &look.material;
    for (name, k) in [("ka", m.ka), ("kd", m.kd), ("ks", m.ks)] {
        if !(k.is_finite() && (0.0..=1.0).contains(&k)) {
            return Err(format!(
                "field `material.{name}` is {k}, but it must be in [0, 1]"
            ));
        }
    }
    if !(1..=MAX_EXPONENT).contains(&m.n) {
        return Err(format!(
            "field `material.n` is {}, but it must be in 1..={MAX_EXPONENT}",
            m.n
        ));
    }
    for (name, c) in [("ia", look.ia), ("ii", look.ii)] {
        if !c.iter().all(|v| v.is_finite() && (0.0..=255.0).contains(v)) {
            return Err(format!(
                "field `{name}` is {c:?}, but each channel must be in [0, 255]"
            ));
        }
    }
    let l = finite3("light", look.light.to_array())?;
    if unit(l) == DVec3::ZERO {
        return Err("field `light` must not be the zero vector".into());
    }
    Ok(())
}

/// Builds a scene from a world-space mesh and its parameters, validating everything.
pub fn assemble(name: &str, mut mesh: Mesh, look: &Look) -> Result<Scene, String> {
    validate_look(look)?;
    mesh.validate()
        .map_err(|e| format!("the object is unusable: {e}"))?;
    if mesh.normals.is_none() {
        mesh = normals::compute_normals(&mesh, NormalWeighting::Angle, DEFAULT_CREASE_DEG);
    }
    let [w, h] = look.resolution;
    let camera = frame_camera(&mesh, &look.camera, look.up_axis, w, h)?;
    Ok(Scene {
        name: name.to_string(),
        mesh,
        camera,
        light_dir: unit(look.light),
        material: look.material,
        ia: look.ia,
        ii: look.ii,
        width: w,
        height: h,
        background: look.background,
    })
}

/// Crease angle used when computing normals and none is given.
pub const DEFAULT_CREASE_DEG: f64 = 60.0;

fn invalid(path: &Path, msg: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

fn ext_of(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

fn read_text(path: &Path, what: &str) -> Result<String, SceneError> {
    let io = |e: std::io::Error| SceneError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > MAX_SCENE_FILE_BYTES {
        return Err(invalid(
            path,
            format!(
                "it is {} bytes, too large for a {what} (limit {MAX_SCENE_FILE_BYTES})",
                meta.len()
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    String::from_utf8(bytes).map_err(|e| {
        invalid(
            path,
            format!(
                "it is not UTF-8 text (bad byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Loads a mesh file in object space with usable normals, following `normals` and `crease`.
fn load_object_mesh(
    path: &Path,
    mode: NormalsSpec,
    crease: f64,
    level: Option<u32>,
    warnings: &mut Vec<String>,
) -> Result<(Mesh, UpAxis), SceneError> {
    if ext_of(path) == "bpt" {
        let text = read_text(path, "patch file")?;
        let patches = teapot::parse_bpt(&text).map_err(|e| invalid(path, e))?;
        let l = level.unwrap_or(teapot::DEFAULT_LEVEL);
        if !(1..=teapot::MAX_LEVEL).contains(&l) {
            return Err(invalid(
                path,
                format!(
                    "field `object.level` is {l}, but it must be in 1..={}",
                    teapot::MAX_LEVEL
                ),
            ));
        }
        // The patches are turned to y-up as they are read.
        return Ok((teapot::tessellate_patches(&patches, l), UpAxis::Y));
    }
    let loaded = load::load_mesh(path)?;
    warnings.extend(loaded.warnings);
    let mesh = finish_normals(
        loaded.mesh,
        mode,
        crease,
        &path.display().to_string(),
        warnings,
    );
    Ok((mesh, loaded.up))
}

/// The normals a scene uses for a loaded mesh, as `mode` asks: the file's, turned toward the
/// front side of their faces where they point away, or computed. `what` names the file in the
/// warnings.
fn finish_normals(
    mut mesh: Mesh,
    mode: NormalsSpec,
    crease: f64,
    what: &str,
    warnings: &mut Vec<String>,
) -> Mesh {
    mesh = match mode {
        NormalsSpec::File if mesh.normals.is_some() => {
            // Only f64 normals change here: the fixed-point path sees ordinary unit normals.
            let flipped = normals::orient_normals_to_winding(&mut mesh);
            if flipped > 0 {
                warnings.push(format!(
                    "{what}: {flipped} of {} file normals pointed away from the front side of their faces (against the winding) and were flipped toward it",
                    mesh.positions.len()
                ));
            }
            mesh
        }
        NormalsSpec::File => {
            warnings.push(format!(
                "{what}: the file has no normals; computed angle-weighted normals (crease {crease}°)"
            ));
            normals::compute_normals(&mesh, NormalWeighting::Angle, crease)
        }
        NormalsSpec::Angle => normals::compute_normals(&mesh, NormalWeighting::Angle, crease),
        NormalsSpec::Area => normals::compute_normals(&mesh, NormalWeighting::Area, crease),
    };
    normals::sanitize_normals(&mut mesh);
    mesh
}

/// The scene a mesh already read from memory makes (the viewer's uploads), exactly as
/// [`load_mesh_scene`] makes it from a file: the file's normals (or computed ones), upright in
/// the format's convention, with the default look. `file` names it in the warnings and the
/// error; returns the scene and every warning (the loader's first).
pub fn scene_from_loaded(
    file: &str,
    name: &str,
    loaded: load::LoadedMesh,
) -> Result<(Scene, Vec<String>), String> {
    let mut warnings = loaded.warnings;
    let mesh = finish_normals(
        loaded.mesh,
        NormalsSpec::File,
        DEFAULT_CREASE_DEG,
        file,
        &mut warnings,
    );
    let look = Look {
        up_axis: loaded.up,
        ..Look::default()
    };
    let scene = assemble(name, mesh, &look).map_err(|e| format!("{file}: {e}"))?;
    Ok((scene, warnings))
}

/// Builds the object of a scene file and says which axis is up: `object.up_axis` if given,
/// else the convention of the mesh's format (y for primitives).
fn build_object(
    path: &Path,
    obj: &ObjectSpec,
    warnings: &mut Vec<String>,
) -> Result<(Mesh, UpAxis), SceneError> {
    match (&obj.primitive, &obj.mesh) {
        (Some(_), Some(_)) => Err(invalid(
            path,
            "field `object` gives both `primitive` and `mesh`; give one",
        )),
        (None, None) => Err(invalid(path, "field `object` needs `primitive` or `mesh`")),
        (Some(p), None) => {
            if obj.normals.is_some() || obj.crease_deg.is_some() {
                return Err(invalid(
                    path,
                    "fields `object.normals` and `object.crease_deg` apply only to `mesh` objects",
                ));
            }
            let level = obj.level.unwrap_or(p.default_level());
            let (lo, hi) = p.level_range();
            if !(lo..=hi).contains(&level) {
                return Err(invalid(
                    path,
                    format!(
                        "field `object.level` is {level}, but a {} takes {lo}..={hi}",
                        p.name()
                    ),
                ));
            }
            Ok((p.generate(level), obj.up_axis.unwrap_or_default()))
        }
        (None, Some(m)) => {
            let is_bpt = ext_of(Path::new(m)) == "bpt";
            if obj.level.is_some() && !is_bpt {
                return Err(invalid(
                    path,
                    "field `object.level` applies only to primitives and .bpt patch files",
                ));
            }
            let crease = obj.crease_deg.unwrap_or(DEFAULT_CREASE_DEG);
            if !(crease.is_finite() && (0.0..=180.0).contains(&crease)) {
                return Err(invalid(
                    path,
                    format!("field `object.crease_deg` is {crease}, but it must be in [0, 180]"),
                ));
            }
            let base = path.parent().unwrap_or(Path::new(""));
            let mesh_path = base.join(m);
            let (mesh, up) = load_object_mesh(
                &mesh_path,
                obj.normals.unwrap_or(NormalsSpec::File),
                crease,
                obj.level,
                warnings,
            )?;
            Ok((mesh, obj.up_axis.unwrap_or(up)))
        }
    }
}

/// Loads a scene JSON file (see docs/scene.md); returns the scene and any warnings.
pub fn load_scene_file(path: &Path) -> Result<(Scene, Vec<String>), SceneError> {
    let text = read_text(path, "scene file")?;
    let file: SceneFile = serde_json::from_str(&text).map_err(|e| invalid(path, format!("{e}")))?;
    let mut warnings = Vec::new();
    let mut look = Look::default();
    if let Some(cam) = file.camera {
        look.camera = match cam {
            serde_json::Value::String(s) if s == "auto" => CameraSpec::default(),
            v @ serde_json::Value::Object(_) => serde_json::from_value(v)
                .map_err(|e| invalid(path, format!("field `camera`: {e}")))?,
            other => {
                return Err(invalid(
                    path,
                    format!("field `camera` must be \"auto\" or an object, not {other}"),
                ))
            }
        };
    }
    if let Some(l) = file.light {
        look.light = finite3("light", l).map_err(|e| invalid(path, e))?;
    }
    if let Some(m) = file.material {
        let d = Material::default();
        look.material = Material {
            ka: m.ka.unwrap_or(d.ka),
            kd: m.kd.unwrap_or(d.kd),
            ks: m.ks.unwrap_or(d.ks),
            n: m.n.unwrap_or(d.n),
            specular: m.specular.unwrap_or(d.specular),
        };
    }
    if let Some(v) = file.ia {
        look.ia = v;
    }
    if let Some(v) = file.ii {
        look.ii = v;
    }
    if let Some(v) = file.resolution {
        look.resolution = v;
    }
    if let Some(v) = file.background {
        look.background = v;
    }
    // Check the cheap parameters before building a possibly large object.
    validate_look(&look).map_err(|e| invalid(path, e))?;
    let (mut mesh, up) = build_object(path, &file.object, &mut warnings)?;
    look.up_axis = up;
    apply_transform(&mut mesh, &file.transform).map_err(|e| invalid(path, e))?;
    let name = file.name.unwrap_or_else(|| stem(path));
    let scene = assemble(&name, mesh, &look).map_err(|e| invalid(path, e))?;
    Ok((scene, warnings))
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into())
}

/// Loads a mesh file (.obj/.3ds/.ply/.bpt) as a scene with the default camera, light and
/// material.
pub fn load_mesh_scene(path: &Path) -> Result<(Scene, Vec<String>), SceneError> {
    let mut warnings = Vec::new();
    let (mesh, up_axis) = load_object_mesh(
        path,
        NormalsSpec::File,
        DEFAULT_CREASE_DEG,
        None,
        &mut warnings,
    )?;
    let look = Look {
        up_axis,
        ..Look::default()
    };
    let scene = assemble(&stem(path), mesh, &look).map_err(|e| invalid(path, e))?;
    Ok((scene, warnings))
}

/// Resolves `spec`: a built-in scene name, a scene `.json` file, or a mesh file
/// (`.obj`, `.3ds`, `.ply`, or `.bpt` patches) shown with the default camera, light and
/// material. Returns the scene and the loader's warnings.
pub fn resolve(spec: &str) -> Result<(Scene, Vec<String>), SceneError> {
    if let Some(scene) = builtin::build(spec) {
        return Ok((scene, Vec::new()));
    }
    let path = Path::new(spec);
    match ext_of(path).as_str() {
        "json" => load_scene_file(path),
        "obj" | "3ds" | "ply" | "bpt" => load_mesh_scene(path),
        _ => Err(SceneError::Unknown(spec.to_string())),
    }
}

/// The built-in scenes as (name, description) pairs (see [`builtin::NAMES`]).
pub fn builtin_names() -> &'static [(&'static str, &'static str)] {
    builtin::NAMES
}
