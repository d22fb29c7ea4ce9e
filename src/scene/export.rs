//! Mesh export: a scene's world-space mesh to 3DS, OBJ (+ .mtl) or PLY (docs/export.md).
//!
//! Every format gets f32 positions and the triangles in the scene's order; OBJ and PLY get the
//! scene's normals, 3DS gets smoothing groups derived from them ([`smoothing_groups`]), since it
//! stores no normals. The mesh is rotated so that the scene camera's up vector becomes the
//! target format's up axis (3DS +z, OBJ and PLY +y). Nothing here touches the file system:
//! [`export_scene`] returns the files' bytes and [`write_files`] writes them atomically.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};

use super::normals::{self, NormalWeighting};
use super::{Mesh, Scene};

/// Most vertices or faces one 3DS object can hold (its counts are u16).
pub const MAX_3DS_OBJECT: usize = 65_535;
/// Bits of a 3DS smoothing-group mask.
pub const SMOOTHING_BITS: u32 = 32;
/// Tolerance of the smoothing-group check: a re-derived normal within this of the scene's counts
/// as reproduced.
pub const SMOOTHING_TOLERANCE_DEG: f64 = 1.0;
/// Corner normals at one position this close are taken as one smooth surface.
const SAME_NORMAL_DEG: f64 = 0.5;
/// A patch whose corner normals are all this close to their faces' normals is faceted (group 0).
const FLAT_DEG: f64 = 0.05;

/// A format `export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// 3D Studio `.3ds`, z-up.
    ThreeDs,
    /// Wavefront `.obj` with a `.mtl` beside it, y-up.
    Obj,
    /// Stanford `.ply` (binary little-endian, or ascii), y-up.
    Ply,
}

impl ExportFormat {
    /// The format named by a file's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Option<ExportFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "3ds" => Some(ExportFormat::ThreeDs),
            "obj" => Some(ExportFormat::Obj),
            "ply" => Some(ExportFormat::Ply),
            _ => None,
        }
    }

    /// The up axis of the format's usual convention.
    pub fn up_axis(self) -> DVec3 {
        match self {
            ExportFormat::ThreeDs => DVec3::Z,
            ExportFormat::Obj | ExportFormat::Ply => DVec3::Y,
        }
    }

    /// The name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            ExportFormat::ThreeDs => "3DS",
            ExportFormat::Obj => "OBJ",
            ExportFormat::Ply => "PLY",
        }
    }
}

/// Why a scene could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The output's extension is not one we write.
    #[error("{file}: the export format is unknown; the extension must be .3ds, .obj or .ply")]
    UnknownFormat {
        /// The output file as given.
        file: String,
    },
    /// The mesh is too large for the format.
    #[error("{file}: {problem}")]
    TooLarge {
        /// The output file as given.
        file: String,
        /// What does not fit.
        problem: String,
    },
    /// A file could not be written.
    #[error("{file}: cannot be written: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
}

/// Export options.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExportOptions {
    /// Write PLY as ascii instead of binary little-endian.
    pub ply_ascii: bool,
}

/// One output file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportFile {
    /// Where it goes.
    pub path: PathBuf,
    /// Its content.
    pub bytes: Vec<u8>,
}

/// How well the 3DS smoothing groups reproduce the scene's normals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothingReport {
    /// Triangle corners with a non-zero scene normal.
    pub corners: usize,
    /// Of those, corners whose normal re-derived from the groups is within
    /// [`SMOOTHING_TOLERANCE_DEG`] of the scene's.
    pub within: usize,
    /// Corners whose normal came from smoothing: the angle-weighted mean of the faces sharing
    /// it at its position is within [`SMOOTHING_TOLERANCE_DEG`] of it.
    pub smoothed: usize,
    /// Of those, corners reproduced within [`SMOOTHING_TOLERANCE_DEG`].
    pub smoothed_within: usize,
    /// Largest angle over the corners that came from smoothing, in degrees.
    pub max_smoothed_deg: f64,
    /// Largest angle between a re-derived and a scene normal over all corners, in degrees.
    pub max_deg: f64,
    /// Distinct group bits used.
    pub bits_used: u32,
    /// Whether the scene's own smoothing masks were kept (else they were derived from normals).
    pub kept_scene_masks: bool,
}

/// What [`export_scene`] produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Export {
    /// The files to write, the main one last (an OBJ's .mtl comes first).
    pub files: Vec<ExportFile>,
    /// The format.
    pub format: ExportFormat,
    /// The rotation applied to the world-space mesh (up → the format's up axis).
    pub rotation: DMat3,
    /// Triangles written.
    pub triangles: usize,
    /// Vertices written (3DS: summed over its objects; OBJ: distinct positions).
    pub vertices: usize,
    /// 3DS objects (1 for the other formats).
    pub objects: usize,
    /// 3DS only: the smoothing groups' fidelity.
    pub smoothing: Option<SmoothingReport>,
}

/// The proper rotation taking `up` (any non-zero vector) to `axis` (a unit vector) along the
/// shortest arc; a half turn about a perpendicular axis when they are opposite. Axis-aligned
/// inputs give a matrix of exact 0s and ±1s.
pub fn upright_rotation(up: DVec3, axis: DVec3) -> DMat3 {
    let l = up.length();
    let u = if l > 0.0 && l.is_finite() {
        up / l
    } else {
        axis
    };
    let c = u.dot(axis);
    let v = u.cross(axis);
    let s2 = v.length_squared();
    if s2 == 0.0 {
        if c > 0.0 {
            return DMat3::IDENTITY;
        }
        // Opposite: a half turn about an axis perpendicular to `up`.
        let helper = if u.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
        let w = u.cross(helper).normalize();
        return DMat3::from_cols(
            w * (2.0 * w.x) - DVec3::X,
            w * (2.0 * w.y) - DVec3::Y,
            w * (2.0 * w.z) - DVec3::Z,
        );
    }
    // Rodrigues, R = c·I + [v]× + (1 − c)·v vᵀ/|v|², with v = up × axis (|v| = sin θ): no
    // division by 1 + c, so it stays accurate when up is nearly opposite to the axis.
    let k = DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    );
    let f = (1.0 - c) / s2;
    let outer = DMat3::from_cols(v * (v.x * f), v * (v.y * f), v * (v.z * f));
    DMat3::IDENTITY * c + k + outer
}

/// The scene's mesh as it is written: rotated, positions rounded to f32, normals rotated.
struct Prepared {
    positions: Vec<[f32; 3]>,
    normals: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

fn prepare(mesh: &Mesh, rot: DMat3) -> Prepared {
    let positions = mesh
        .positions
        .iter()
        .map(|p| {
            let q = rot * *p;
            // Adding 0.0 turns -0.0 into +0.0, so both zeros are one position.
            [q.x as f32 + 0.0, q.y as f32 + 0.0, q.z as f32 + 0.0]
        })
        .collect();
    let normals = match &mesh.normals {
        Some(n) => n.iter().map(|v| rot * *v).collect(),
        None => vec![DVec3::ZERO; mesh.positions.len()],
    };
    Prepared {
        positions,
        normals,
        triangles: mesh.triangles.clone(),
    }
}

fn f32_bits(p: [f32; 3]) -> [u32; 3] {
    p.map(f32::to_bits)
}

fn widen(p: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
}

/// Exports `scene`'s mesh to `out` (format from its extension). An OBJ brings its .mtl, named
/// like `out` with the extension `.mtl`.
pub fn export_scene(
    scene: &Scene,
    out: &Path,
    opts: &ExportOptions,
) -> Result<Export, ExportError> {
    let file = out.display().to_string();
    let format =
        ExportFormat::from_path(out).ok_or(ExportError::UnknownFormat { file: file.clone() })?;
    let rotation = upright_rotation(scene.camera.up, format.up_axis());
    let prep = prepare(&scene.mesh, rotation);
    let name = safe_name(&scene.name);
    let too_large = |problem: String| ExportError::TooLarge {
        file: file.clone(),
        problem,
    };
    let triangles = prep.triangles.len();
    let mut ex = Export {
        files: Vec::new(),
        format,
        rotation,
        triangles,
        vertices: 0,
        objects: 1,
        smoothing: None,
    };
    match format {
        ExportFormat::ThreeDs => {
            let (masks, report) = choose_smoothing(&prep, scene.mesh.smoothing.as_deref());
            let (bytes, objects, vertices) =
                write_3ds(&prep, &masks, &name, scene).ok_or_else(|| {
                    too_large("the mesh needs more than the 4 GiB a 3DS file can hold".into())
                })?;
            ex.objects = objects;
            ex.vertices = vertices;
            ex.smoothing = Some(report);
            ex.files.push(ExportFile {
                path: out.to_path_buf(),
                bytes,
            });
        }
        ExportFormat::Obj => {
            let mtl_path = out.with_extension("mtl");
            let mtl_file = mtl_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "material.mtl".into());
            let (text, vertices) = write_obj(&prep, &name, &mtl_file);
            ex.vertices = vertices;
            ex.files.push(ExportFile {
                path: mtl_path,
                bytes: write_mtl(&name, scene).into_bytes(),
            });
            ex.files.push(ExportFile {
                path: out.to_path_buf(),
                bytes: text.into_bytes(),
            });
        }
        ExportFormat::Ply => {
            if prep.positions.len() > i32::MAX as usize {
                return Err(too_large(format!(
                    "it has {} vertices, more than a PLY `int` index can name",
                    prep.positions.len()
                )));
            }
            ex.vertices = prep.positions.len();
            ex.files.push(ExportFile {
                path: out.to_path_buf(),
                bytes: write_ply(&prep, &name, opts.ply_ascii),
            });
        }
    }
    Ok(ex)
}

/// Writes every file of `ex` atomically, in order (an OBJ's .mtl before the OBJ that names it).
/// An existing file is replaced, as every shadesim output is.
pub fn write_files(ex: &Export) -> Result<(), ExportError> {
    for f in &ex.files {
        crate::util::write_atomic(&f.path, &f.bytes).map_err(|source| ExportError::Io {
            file: f.path.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// A name safe in every format: ASCII letters, digits, `_` and `-`, at most 16 characters
/// (3DS's material-name limit).
fn safe_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(16)
        .collect();
    if s.is_empty() {
        "shadesim".into()
    } else {
        s
    }
}

/// The colours a viewer lit by white light should show: each coefficient times the light that
/// shadesim shines on it, over 255 (ambient by Ia, diffuse and specular by Ii).
fn colours(scene: &Scene) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let m = &scene.material;
    let scale = |k: f64, c: [f64; 3]| c.map(|v| (k * v / 255.0).clamp(0.0, 1.0));
    (
        scale(m.ka, scene.ia),
        scale(m.kd, scene.ii),
        scale(m.ks, scene.ii),
    )
}

// ---------------------------------------------------------------- smoothing groups

/// Position classes of the written (f32) positions, as the 3DS loader forms them.
fn classes(positions: &[[f32; 3]]) -> (Vec<u32>, usize) {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
    let class = positions
        .iter()
        .map(|p| {
            let next = ids.len() as u32;
            *ids.entry(f32_bits(*p)).or_insert(next)
        })
        .collect();
    (class, ids.len())
}

/// Which sets may explain a corner's normal when smoothing groups are derived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroupSets {
    /// Only the faces sharing its normal (within 0.5°): right for analytic and file normals.
    Shared,
    /// Also the faces within some angle of its own (what a crease-angle smoother makes), where
    /// the shared set does not reproduce the normal within [`SMOOTHING_TOLERANCE_DEG`].
    CreaseWhereNeeded,
    /// Also crease-angle sets, wherever one fits better than the shared set.
    CreaseWhereBetter,
}

/// Smoothing-group masks derived from the normals, one per triangle.
///
/// At each position (bitwise-equal f32 positions, as the loader groups them) every face corner
/// is explained by a set of faces there whose angle-weighted sum reproduces its normal: the
/// faces sharing its normal, or (see [`GroupSets`]) the faces within some angle of its own. Two
/// faces must share a group bit there when each is in the other's set, must not when not, and
/// may either way when both corners are flat and coplanar. Each position's must-share pairs are
/// covered by cliques (greedy); every clique is a label; labels whose faces must not share a
/// bit somewhere are neighbours; a greedy colouring (most neighbours first) gives each label one
/// of the 32 bits, and a face's mask is the union of its labels' bits. Faces that share with
/// nobody get group 0 (faceted). A label with 32 coloured neighbours takes the bit fewest of
/// them use, so some corners may then be smoothed too much.
pub fn smoothing_groups(
    positions: &[[f32; 3]],
    normals: &[DVec3],
    triangles: &[[u32; 3]],
    sets: GroupSets,
) -> Vec<u32> {
    let prep = Prepared {
        positions: positions.to_vec(),
        normals: normals.to_vec(),
        triangles: triangles.to_vec(),
    };
    derive_groups(&prep, sets).0
}

/// Positions with more faces than this use only the shared-normal sets, and their conflicts are
/// recorded between their own cliques only (bounding the quadratic work of a huge fan).
const MAX_STAR: usize = 128;

/// How two faces at a position relate.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pair {
    Smooth,
    Crease,
    Either,
}

fn unit_or_zero(n: DVec3) -> DVec3 {
    let l = n.length();
    if l > 0.0 && l.is_finite() {
        n / l
    } else {
        DVec3::ZERO
    }
}

/// The masks, and per corner whether its shared-normal set reproduces its normal within
/// [`SMOOTHING_TOLERANCE_DEG`] (the corners whose normals came from smoothing).
fn derive_groups(prep: &Prepared, sets: GroupSets) -> (Vec<u32>, Vec<[bool; 3]>) {
    let nt = prep.triangles.len();
    let (class, n_class) = classes(&prep.positions);
    // Corners by position class, one per face (a degenerate face may touch a position twice).
    let mut start = vec![0usize; n_class + 1];
    for t in &prep.triangles {
        for &i in t {
            start[class[i as usize] as usize + 1] += 1;
        }
    }
    for i in 0..n_class {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut list = vec![(u32::MAX, 0u8); start[n_class]];
    for (ti, t) in prep.triangles.iter().enumerate() {
        for (k, &i) in t.iter().enumerate() {
            let c = class[i as usize] as usize;
            if list[start[c]..fill[c]].iter().any(|&(g, _)| g == ti as u32) {
                continue;
            }
            list[fill[c]] = (ti as u32, k as u8);
            fill[c] += 1;
        }
    }
    // Face normals and corner angles of the written geometry, as the loader will form them.
    let mut fnorm = Vec::with_capacity(nt);
    let mut weight = Vec::with_capacity(nt);
    for t in &prep.triangles {
        let p = t.map(|i| widen(prep.positions[i as usize]));
        fnorm.push(unit_or_zero((p[1] - p[0]).cross(p[2] - p[0])));
        let mut w = [0.0; 3];
        for (k, wk) in w.iter_mut().enumerate() {
            let e1 = p[(k + 1) % 3] - p[k];
            let e2 = p[(k + 2) % 3] - p[k];
            let a = libm::atan2(e1.cross(e2).length(), e1.dot(e2));
            *wk = if a.is_finite() { a } else { 0.0 };
        }
        weight.push(w);
    }
    let corner_normal =
        |t: u32, k: u8| unit_or_zero(prep.normals[prep.triangles[t as usize][k as usize] as usize]);
    let cos_same = libm::cos(SAME_NORMAL_DEG.to_radians());
    let cos_flat = libm::cos(FLAT_DEG.to_radians());
    let cos_tol = libm::cos(SMOOTHING_TOLERANCE_DEG.to_radians());

    let mut smoothable = vec![[false; 3]; nt];
    let mut labels_of: Vec<Vec<u32>> = vec![Vec::new(); nt];
    let mut n_labels = 0u32;
    let mut face_conflicts: Vec<(u32, u32)> = Vec::new();
    let mut label_conflicts: Vec<(u32, u32)> = Vec::new();
    let mut pair: Vec<Pair> = Vec::new();
    let mut member: Vec<bool> = Vec::new();
    let mut order: Vec<usize> = Vec::new();
    for c in 0..n_class {
        let star: &[(u32, u8)] = &list[start[c]..fill[c]];
        let k = star.len();
        if k < 2 {
            continue;
        }
        let n: Vec<DVec3> = star.iter().map(|&(t, q)| corner_normal(t, q)).collect();
        let f: Vec<DVec3> = star.iter().map(|&(t, _)| fnorm[t as usize]).collect();
        let w: Vec<f64> = star
            .iter()
            .map(|&(t, q)| weight[t as usize][q as usize])
            .collect();
        let flat: Vec<bool> = (0..k)
            .map(|i| f[i] != DVec3::ZERO && n[i].dot(f[i]) >= cos_flat)
            .collect();
        if k > MAX_STAR {
            // Shared-normal classes only; each class is one clique.
            let mut reps: Vec<(DVec3, u32, usize)> = Vec::new();
            for i in 0..k {
                if n[i] == DVec3::ZERO || flat[i] {
                    continue;
                }
                let t = star[i].0;
                match reps.iter().position(|(r, _, _)| r.dot(n[i]) >= cos_same) {
                    Some(j) => {
                        let l = reps[j].1;
                        labels_of[t as usize].push(l);
                        reps[j].2 += 1;
                    }
                    None => {
                        let l = n_labels;
                        n_labels += 1;
                        labels_of[t as usize].push(l);
                        reps.push((n[i], l, 1));
                    }
                }
            }
            for a in 0..reps.len() {
                for b in a + 1..reps.len() {
                    label_conflicts.push((reps[a].1, reps[b].1));
                }
            }
            continue;
        }
        // member[i*k + j]: face j is in the set explaining corner i.
        member.clear();
        member.resize(k * k, false);
        for i in 0..k {
            member[i * k + i] = true;
            if n[i] == DVec3::ZERO {
                continue;
            }
            let mut class_sum = DVec3::ZERO;
            for j in 0..k {
                if n[j].dot(n[i]) >= cos_same {
                    member[i * k + j] = true;
                    class_sum += f[j] * w[j];
                }
            }
            let class_err = unit_or_zero(class_sum).dot(n[i]);
            if class_err >= cos_tol {
                smoothable[star[i].0 as usize][star[i].1 as usize] = true;
            }
            let try_crease = match sets {
                GroupSets::Shared => false,
                GroupSets::CreaseWhereNeeded => class_err < cos_tol,
                GroupSets::CreaseWhereBetter => true,
            };
            if !try_crease || f[i] == DVec3::ZERO {
                continue;
            }
            // Nested sets by angle to this face: the best-fitting prefix.
            order.clear();
            order.extend(0..k);
            order.sort_by(|&a, &b| {
                f[b].dot(f[i])
                    .partial_cmp(&f[a].dot(f[i]))
                    .unwrap_or(std::cmp::Ordering::Equal)
                    .then(a.cmp(&b))
            });
            let mut sum = DVec3::ZERO;
            let mut best = (class_err, None);
            for (p, &j) in order.iter().enumerate() {
                sum += f[j] * w[j];
                let tie = order
                    .get(p + 1)
                    .is_some_and(|&nx| f[nx].dot(f[i]) == f[j].dot(f[i]));
                if tie {
                    continue;
                }
                let d = unit_or_zero(sum).dot(n[i]);
                if d > best.0 + 1e-12 {
                    best = (d, Some(p));
                }
            }
            if let (_, Some(p)) = best {
                for j in 0..k {
                    member[i * k + j] = false;
                }
                for &j in &order[..=p] {
                    member[i * k + j] = true;
                }
                member[i * k + i] = true;
            }
        }
        pair.clear();
        pair.resize(k * k, Pair::Crease);
        for i in 0..k {
            for j in 0..k {
                pair[i * k + j] = if i == j {
                    Pair::Smooth
                } else if flat[i] && flat[j] && f[i].dot(f[j]) >= cos_flat {
                    Pair::Either
                } else if member[i * k + j] && member[j * k + i] {
                    Pair::Smooth
                } else {
                    Pair::Crease
                };
            }
        }
        // Cover the must-share pairs with cliques, greedily in star order.
        let mut covered = vec![false; k * k];
        for i in 0..k {
            for j in i + 1..k {
                if pair[i * k + j] != Pair::Smooth || covered[i * k + j] {
                    continue;
                }
                let mut clique = vec![i, j];
                for h in 0..k {
                    if h != i && h != j && clique.iter().all(|&m| pair[h * k + m] != Pair::Crease) {
                        clique.push(h);
                    }
                }
                for &a in &clique {
                    for &b in &clique {
                        covered[a * k + b] = true;
                    }
                }
                let l = n_labels;
                n_labels += 1;
                for &m in &clique {
                    labels_of[star[m].0 as usize].push(l);
                }
            }
        }
        for i in 0..k {
            for j in i + 1..k {
                if pair[i * k + j] == Pair::Crease {
                    face_conflicts.push((star[i].0, star[j].0));
                }
            }
        }
    }
    let mut edges = label_conflicts;
    for &(t, g) in &face_conflicts {
        for &a in &labels_of[t as usize] {
            for &b in &labels_of[g as usize] {
                if a != b {
                    edges.push((a.min(b), a.max(b)));
                }
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut deg = vec![0u32; n_labels as usize];
    for &(a, b) in &edges {
        deg[a as usize] += 1;
        deg[b as usize] += 1;
    }
    let mut adj_start = vec![0usize; n_labels as usize + 1];
    for l in 0..n_labels as usize {
        adj_start[l + 1] = adj_start[l] + deg[l] as usize;
    }
    let mut adj_fill = adj_start.clone();
    let mut adj = vec![0u32; adj_start[n_labels as usize]];
    for &(a, b) in &edges {
        adj[adj_fill[a as usize]] = b;
        adj_fill[a as usize] += 1;
        adj[adj_fill[b as usize]] = a;
        adj_fill[b as usize] += 1;
    }
    // Welsh–Powell order: most neighbours first, then by label number, for determinism.
    let mut by_degree: Vec<u32> = (0..n_labels).collect();
    by_degree.sort_by(|&a, &b| deg[b as usize].cmp(&deg[a as usize]).then(a.cmp(&b)));
    let mut colour = vec![u32::MAX; n_labels as usize];
    for &l in &by_degree {
        let mut used = [0usize; SMOOTHING_BITS as usize];
        for &q in &adj[adj_start[l as usize]..adj_start[l as usize + 1]] {
            if let Some(u) = used.get_mut(colour[q as usize] as usize) {
                *u += 1;
            }
        }
        let c = match used.iter().position(|&u| u == 0) {
            Some(c) => c,
            None => (0..used.len()).min_by_key(|&c| used[c]).unwrap_or_default(),
        };
        colour[l as usize] = c as u32;
    }
    let masks = labels_of
        .iter()
        .map(|ls| {
            ls.iter()
                .fold(0u32, |m, &l| m | (1u32 << colour[l as usize]))
        })
        .collect();
    (masks, smoothable)
}

/// Re-derives normals from `masks` as the 3DS loader does, against the written normals.
fn smoothing_fidelity(prep: &Prepared, masks: &[u32], smoothable: &[[bool; 3]]) -> SmoothingReport {
    let mesh = Mesh {
        positions: prep.positions.iter().map(|p| widen(*p)).collect(),
        normals: None,
        triangles: prep.triangles.clone(),
        smoothing: Some(masks.to_vec()),
    };
    let out = normals::compute_normals(&mesh, NormalWeighting::Angle, 180.0);
    let got = out.normals.as_deref().unwrap_or_default();
    let cos_tol = libm::cos(SMOOTHING_TOLERANCE_DEG.to_radians());
    let mut report = SmoothingReport {
        corners: 0,
        within: 0,
        smoothed: 0,
        smoothed_within: 0,
        max_deg: 0.0,
        max_smoothed_deg: 0.0,
        bits_used: masks.iter().fold(0u32, |a, m| a | m).count_ones(),
        kept_scene_masks: false,
    };
    for (t, tri) in prep.triangles.iter().enumerate() {
        for k in 0..3 {
            let want = prep.normals[tri[k] as usize];
            let l = want.length();
            if !(l > 0.0 && l.is_finite()) {
                continue;
            }
            let want = want / l;
            let have = got[out.triangles[t][k] as usize];
            report.corners += 1;
            let d = want.dot(have).clamp(-1.0, 1.0);
            let ok = have != DVec3::ZERO && d >= cos_tol;
            let deg = if have == DVec3::ZERO {
                180.0
            } else {
                libm::acos(d).to_degrees()
            };
            report.within += usize::from(ok);
            report.max_deg = report.max_deg.max(deg);
            if smoothable[t][k] {
                report.smoothed += 1;
                report.smoothed_within += usize::from(ok);
                report.max_smoothed_deg = report.max_smoothed_deg.max(deg);
            }
        }
    }
    report
}

/// The best candidate: the scene's own masks (from a 3DS, or an OBJ with `s`), then masks
/// derived with each [`GroupSets`]. Best means the most corners that came from smoothing
/// reproduced, then the most corners reproduced; ties go to the earlier candidate.
fn choose_smoothing(prep: &Prepared, scene_masks: Option<&[u32]>) -> (Vec<u32>, SmoothingReport) {
    let (shared, smoothable) = derive_groups(prep, GroupSets::Shared);
    let mut cands: Vec<(Vec<u32>, bool)> = Vec::new();
    if let Some(m) = scene_masks.filter(|m| m.len() == prep.triangles.len()) {
        cands.push((m.to_vec(), true));
    }
    cands.push((shared, false));
    for sets in [GroupSets::CreaseWhereNeeded, GroupSets::CreaseWhereBetter] {
        cands.push((derive_groups(prep, sets).0, false));
    }
    let mut best: Option<(Vec<u32>, SmoothingReport)> = None;
    for (m, kept) in cands {
        let mut r = smoothing_fidelity(prep, &m, &smoothable);
        r.kept_scene_masks = kept;
        let better = match &best {
            None => true,
            Some((_, b)) => (r.smoothed_within, r.within) > (b.smoothed_within, b.within),
        };
        if better {
            best = Some((m, r));
        }
    }
    best.unwrap_or_else(|| {
        (
            vec![0; prep.triangles.len()],
            smoothing_fidelity(prep, &vec![0; prep.triangles.len()], &smoothable),
        )
    })
}

// ---------------------------------------------------------------- 3DS

fn chunk(id: u16, body: &[u8]) -> Option<Vec<u8>> {
    let len = u32::try_from(body.len() + 6).ok()?;
    let mut out = Vec::with_capacity(body.len() + 6);
    out.extend_from_slice(&id.to_le_bytes());
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(body);
    Some(out)
}

fn cstr(s: &str) -> Vec<u8> {
    let mut v = s.as_bytes().to_vec();
    v.push(0);
    v
}

fn rgb24(c: [f64; 3]) -> [u8; 3] {
    c.map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
}

fn colour_chunk(id: u16, c: [f64; 3]) -> Option<Vec<u8>> {
    chunk(id, &chunk(0x0011, &rgb24(c))?)
}

fn percent_chunk(id: u16, pct: f64) -> Option<Vec<u8>> {
    let v = pct.round().clamp(0.0, 100.0) as u16;
    chunk(id, &chunk(0x0030, &v.to_le_bytes())?)
}

/// The 3DS material block: name, ambient, diffuse and specular colours, shininess.
fn material_3ds(name: &str, scene: &Scene) -> Option<Vec<u8>> {
    let (ka, kd, ks) = colours(scene);
    let mut body = chunk(0xA000, &cstr(name))?;
    body.extend(colour_chunk(0xA010, ka)?);
    body.extend(colour_chunk(0xA020, kd)?);
    body.extend(colour_chunk(0xA030, ks)?);
    // lib3ds's convention: shininess 100 % is the exponent 128 of OpenGL's range.
    body.extend(percent_chunk(
        0xA040,
        f64::from(scene.material.n) * 100.0 / 128.0,
    )?);
    chunk(0xAFFF, &body)
}

/// One 3DS object: local vertices (distinct f32 positions) and faces into them.
struct Object3ds {
    vertices: Vec<[f32; 3]>,
    faces: Vec<[u16; 3]>,
    masks: Vec<u32>,
}

/// Splits the triangles, in order, into objects of at most [`MAX_3DS_OBJECT`] vertices and faces.
fn split_objects(prep: &Prepared, masks: &[u32]) -> Vec<Object3ds> {
    let mut objects = Vec::new();
    let mut cur = Object3ds {
        vertices: Vec::new(),
        faces: Vec::new(),
        masks: Vec::new(),
    };
    let mut local: HashMap<[u32; 3], u16> = HashMap::new();
    for (t, tri) in prep.triangles.iter().enumerate() {
        let pts = tri.map(|i| prep.positions[i as usize]);
        let new = {
            let mut keys: Vec<[u32; 3]> = pts
                .iter()
                .map(|p| f32_bits(*p))
                .filter(|k| !local.contains_key(k))
                .collect();
            keys.sort_unstable();
            keys.dedup();
            keys.len()
        };
        if cur.faces.len() + 1 > MAX_3DS_OBJECT || cur.vertices.len() + new > MAX_3DS_OBJECT {
            objects.push(std::mem::replace(
                &mut cur,
                Object3ds {
                    vertices: Vec::new(),
                    faces: Vec::new(),
                    masks: Vec::new(),
                },
            ));
            local.clear();
        }
        let face = pts.map(|p| {
            let next = cur.vertices.len() as u16;
            *local.entry(f32_bits(p)).or_insert_with(|| {
                cur.vertices.push(p);
                next
            })
        });
        cur.faces.push(face);
        cur.masks.push(masks[t]);
    }
    if !cur.faces.is_empty() {
        objects.push(cur);
    }
    objects
}

/// The whole 3DS file, its object count and its vertex count; `None` past 4 GiB.
fn write_3ds(
    prep: &Prepared,
    masks: &[u32],
    name: &str,
    scene: &Scene,
) -> Option<(Vec<u8>, usize, usize)> {
    let objects = split_objects(prep, masks);
    let mut editor = chunk(0x3D3E, &3u32.to_le_bytes())?;
    editor.extend(material_3ds(name, scene)?);
    editor.extend(chunk(0x0100, &1f32.to_le_bytes())?);
    let mut vertices = 0;
    for (i, o) in objects.iter().enumerate() {
        vertices += o.vertices.len();
        let mut v = Vec::with_capacity(2 + 12 * o.vertices.len());
        v.extend_from_slice(&(o.vertices.len() as u16).to_le_bytes());
        for p in &o.vertices {
            for c in p {
                v.extend_from_slice(&c.to_le_bytes());
            }
        }
        let mut trimesh = chunk(0x4110, &v)?;
        // Local axes: identity at the origin (vertices are already in world space).
        let mut axes = Vec::with_capacity(48);
        for c in [1f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0] {
            axes.extend_from_slice(&c.to_le_bytes());
        }
        trimesh.extend(chunk(0x4160, &axes)?);
        let mut f = Vec::with_capacity(2 + 8 * o.faces.len());
        f.extend_from_slice(&(o.faces.len() as u16).to_le_bytes());
        for face in &o.faces {
            for &ix in face {
                f.extend_from_slice(&ix.to_le_bytes());
            }
            // Edge flags: all three edges visible.
            f.extend_from_slice(&7u16.to_le_bytes());
        }
        let mut mat = cstr(name);
        mat.extend_from_slice(&(o.faces.len() as u16).to_le_bytes());
        for k in 0..o.faces.len() as u16 {
            mat.extend_from_slice(&k.to_le_bytes());
        }
        f.extend(chunk(0x4130, &mat)?);
        let mut sm = Vec::with_capacity(4 * o.masks.len());
        for m in &o.masks {
            sm.extend_from_slice(&m.to_le_bytes());
        }
        f.extend(chunk(0x4150, &sm)?);
        trimesh.extend(chunk(0x4120, &f)?);
        // Object names: at most 10 characters, as 3D Studio allows.
        let mut ob = cstr(&format!("part{}", i + 1));
        ob.extend(chunk(0x4100, &trimesh)?);
        editor.extend(chunk(0x4000, &ob)?);
    }
    let mut main = chunk(0x0002, &3u32.to_le_bytes())?;
    main.extend(chunk(0x3D3D, &editor)?);
    Some((chunk(0x4D4D, &main)?, objects.len(), vertices))
}

// ---------------------------------------------------------------- OBJ and MTL

/// f32 printed in the shortest form that reads back as the same f32.
fn num(x: f32) -> String {
    format!("{x}")
}

fn write_obj(prep: &Prepared, name: &str, mtl_file: &str) -> (String, usize) {
    use std::fmt::Write;
    let mut vi: HashMap<[u32; 3], u32> = HashMap::new();
    let mut ni: HashMap<[u32; 3], u32> = HashMap::new();
    let mut v_lines = String::new();
    let mut n_lines = String::new();
    let mut f_lines = String::new();
    let mut v_of = vec![0u32; prep.positions.len()];
    let mut n_of = vec![0u32; prep.positions.len()];
    for (i, p) in prep.positions.iter().enumerate() {
        let next = vi.len() as u32 + 1;
        v_of[i] = *vi.entry(f32_bits(*p)).or_insert_with(|| {
            let _ = writeln!(v_lines, "v {} {} {}", num(p[0]), num(p[1]), num(p[2]));
            next
        });
        let n = prep.normals[i];
        let n32 = [n.x as f32 + 0.0, n.y as f32 + 0.0, n.z as f32 + 0.0];
        let next = ni.len() as u32 + 1;
        n_of[i] = *ni.entry(f32_bits(n32)).or_insert_with(|| {
            let _ = writeln!(
                n_lines,
                "vn {} {} {}",
                num(n32[0]),
                num(n32[1]),
                num(n32[2])
            );
            next
        });
    }
    for t in &prep.triangles {
        let [a, b, c] = t.map(|i| (v_of[i as usize], n_of[i as usize]));
        let _ = writeln!(
            f_lines,
            "f {}//{} {}//{} {}//{}",
            a.0, a.1, b.0, b.1, c.0, c.1
        );
    }
    let text = format!(
        "# shadesim export of scene {name}: {} triangles, y up\nmtllib {mtl_file}\no {name}\n{v_lines}{n_lines}usemtl {name}\n{f_lines}",
        prep.triangles.len()
    );
    (text, vi.len())
}

fn write_mtl(name: &str, scene: &Scene) -> String {
    let (ka, kd, ks) = colours(scene);
    let c = |v: [f64; 3]| format!("{} {} {}", v[0] as f32, v[1] as f32, v[2] as f32);
    format!(
        "# shadesim export: each colour is the coefficient times shadesim's light over 255\nnewmtl {name}\nKa {}\nKd {}\nKs {}\nNs {}\nillum 2\n",
        c(ka),
        c(kd),
        c(ks),
        scene.material.n
    )
}

// ---------------------------------------------------------------- PLY

fn write_ply(prep: &Prepared, name: &str, ascii: bool) -> Vec<u8> {
    use std::fmt::Write;
    let encoding = if ascii {
        "ascii"
    } else {
        "binary_little_endian"
    };
    let header = format!(
        "ply\nformat {encoding} 1.0\ncomment shadesim export of scene {name}, y up\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        prep.positions.len(),
        prep.triangles.len()
    );
    let mut out = header.into_bytes();
    let normal32 = |n: DVec3| [n.x as f32 + 0.0, n.y as f32 + 0.0, n.z as f32 + 0.0];
    if ascii {
        let mut s = String::new();
        for (p, n) in prep.positions.iter().zip(&prep.normals) {
            let n = normal32(*n);
            let _ = writeln!(
                s,
                "{} {} {} {} {} {}",
                num(p[0]),
                num(p[1]),
                num(p[2]),
                num(n[0]),
                num(n[1]),
                num(n[2])
            );
        }
        for t in &prep.triangles {
            let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
        }
        out.extend_from_slice(s.as_bytes());
    } else {
        out.reserve(24 * prep.positions.len() + 13 * prep.triangles.len());
        for (p, n) in prep.positions.iter().zip(&prep.normals) {
            for c in p.iter().chain(&normal32(*n)) {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        for t in &prep.triangles {
            out.push(3);
            for &i in t {
                out.extend_from_slice(&(i as i32).to_le_bytes());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(m: DMat3) -> f64 {
        m.determinant()
    }

    #[test]
    fn upright_rotation_is_proper_and_maps_up_to_the_axis() {
        let ups = [
            DVec3::Y,
            DVec3::Z,
            DVec3::X,
            -DVec3::Y,
            -DVec3::Z,
            DVec3::new(0.3, -2.0, 0.7),
            DVec3::new(1e-3, 0.0, -5.0),
        ];
        for up in ups {
            for axis in [DVec3::Y, DVec3::Z] {
                let r = upright_rotation(up, axis);
                assert!(
                    (det(r) - 1.0).abs() < 1e-12,
                    "{up:?} -> {axis:?}: det {}",
                    det(r)
                );
                assert!(
                    (r * up.normalize() - axis).length() < 1e-12,
                    "{up:?} -> {axis:?}"
                );
                assert!((r.transpose() * r - DMat3::IDENTITY).abs_diff_eq(DMat3::ZERO, 1e-12));
            }
        }
        // y-up to z-up is the exact quarter turn about x: front (+z) goes to −y.
        let r = upright_rotation(DVec3::Y, DVec3::Z);
        assert_eq!(r * DVec3::Z, -DVec3::Y);
        assert_eq!(r * DVec3::Y, DVec3::Z);
        assert_eq!(upright_rotation(DVec3::Y, DVec3::Y), DMat3::IDENTITY);
    }

    #[test]
    fn unit_cube_is_faceted_and_a_smooth_strip_gets_one_bit() {
        // Two coplanar triangles with their face normal: faceted, group 0.
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let tris = [[0, 1, 2], [0, 2, 3]];
        assert_eq!(
            smoothing_groups(&pos, &[DVec3::Z; 4], &tris, GroupSets::Shared),
            vec![0, 0]
        );
        // The same with bent normals: one smooth patch, one bit.
        let bent = [
            DVec3::new(-0.3, 0.0, 1.0),
            DVec3::new(0.3, 0.0, 1.0),
            DVec3::new(0.3, 0.0, 1.0),
            DVec3::new(-0.3, 0.0, 1.0),
        ];
        let g = smoothing_groups(&pos, &bent, &tris, GroupSets::Shared);
        assert_eq!(g[0], g[1]);
        assert_eq!(g[0].count_ones(), 1);
    }

    #[test]
    fn patches_meeting_at_a_crease_get_different_bits() {
        // A roof: two smooth-ish halves meeting at a ridge, each with its own normal there.
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 2.0, 0.0],
            [1.0, 2.0, 0.0],
            // The ridge again, for the second half's normals.
            [0.0, 1.0, 1.0],
            [1.0, 1.0, 1.0],
        ];
        let a = DVec3::new(0.1, -1.0, 1.0).normalize();
        let b = DVec3::new(0.1, 1.0, 1.0).normalize();
        let nrm = [a, a, a, a, b, b, b, b];
        let tris = [[0, 1, 3], [0, 3, 2], [6, 7, 5], [6, 5, 4]];
        let g = smoothing_groups(&pos, &nrm, &tris, GroupSets::CreaseWhereBetter);
        assert_eq!(g[0], g[1]);
        assert_eq!(g[2], g[3]);
        assert_eq!(g[0] & g[2], 0, "{g:?}");
        assert!(g[0] != 0 && g[2] != 0);
    }
}
