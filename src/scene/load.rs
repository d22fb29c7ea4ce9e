//! Mesh file loading: format detection, reading, and the checks every loaded mesh passes.
//!
//! Each format parser returns a problem sentence on failure; this module attaches the file
//! name, so every [`LoadError`] reads "<file>: <problem>".

use std::path::Path;

use super::mesh::Mesh;
use super::{normals, obj, ply, tds, UpAxis};

/// Largest mesh file `load_mesh` reads, so a mistaken path to a huge file cannot exhaust memory.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (text).
    Obj,
    /// 3D Studio `.3ds` (binary chunks).
    ThreeDs,
    /// Stanford PLY (ASCII or binary, either byte order).
    Ply,
}

impl MeshFormat {
    /// The format named by a file's extension (case-insensitive), if it is one we read.
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(MeshFormat::Obj),
            "3ds" => Some(MeshFormat::ThreeDs),
            "ply" => Some(MeshFormat::Ply),
            _ => None,
        }
    }

    /// The up axis files of this format are written in: z for 3DS (3D Studio's world is
    /// z-up), y for OBJ and PLY (what most exporters write; a scene file can say otherwise).
    pub fn up_axis(self) -> UpAxis {
        match self {
            MeshFormat::ThreeDs => UpAxis::Z,
            MeshFormat::Obj | MeshFormat::Ply => UpAxis::Y,
        }
    }
}

/// A mesh as read from a file, with the quirks that were tolerated on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// The mesh; it passes [`Mesh::validate`], and its normals (if any) are unit length.
    pub mesh: Mesh,
    /// One sentence per tolerated quirk (missing material library, odd header line, ...).
    pub warnings: Vec<String>,
    /// The up axis of the file's format ([`MeshFormat::up_axis`]); coordinates are as stored.
    pub up: UpAxis,
}

/// Why a mesh file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read from disk.
    #[error("{file}: cannot be read: {source}")]
    Io {
        /// The file's name as given.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The extension is not one of the supported formats.
    #[error("{file}: the mesh format is unknown (the extension must be .obj, .3ds or .ply)")]
    UnknownFormat {
        /// The file's name as given.
        file: String,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error(
        "{file}: it is {size} bytes, more than the {MAX_FILE_BYTES}-byte limit for a mesh file"
    )]
    TooLarge {
        /// The file's name as given.
        file: String,
        /// Its size in bytes.
        size: u64,
    },
    /// The content is malformed, truncated, or describes an invalid mesh.
    #[error("{file}: {problem}")]
    Malformed {
        /// The file's name as given.
        file: String,
        /// One sentence saying what is wrong and where.
        problem: String,
    },
}

/// What a format parser hands back before the common checks.
pub(crate) struct Parsed {
    pub mesh: Mesh,
    pub warnings: Vec<String>,
}

/// Reads and parses a mesh file, choosing the format from its extension.
///
/// For OBJ files, material libraries named by `mtllib` are looked up beside the file (only to
/// tell whether `usemtl` names are defined; materials do not affect shadesim).
pub fn load_mesh(path: &Path) -> Result<LoadedMesh, LoadError> {
    let file = path.display().to_string();
    let format = MeshFormat::from_path(path)
        .ok_or_else(|| LoadError::UnknownFormat { file: file.clone() })?;
    let meta = std::fs::metadata(path).map_err(|source| LoadError::Io {
        file: file.clone(),
        source,
    })?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(LoadError::TooLarge {
            file,
            size: meta.len(),
        });
    }
    let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
        file: file.clone(),
        source,
    })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let resolver = move |name: &str| -> Option<Vec<u8>> {
        let p = dir.join(name);
        match std::fs::metadata(&p) {
            Ok(m) if m.is_file() && m.len() <= MAX_FILE_BYTES => std::fs::read(&p).ok(),
            _ => None,
        }
    };
    parse_with(&bytes, format, &file, &resolver)
}

/// Parses a mesh from memory; `name` is used in messages. OBJ material libraries cannot be
/// looked up here, so each `mtllib` gives a "not found" warning.
pub fn parse_mesh(bytes: &[u8], format: MeshFormat, name: &str) -> Result<LoadedMesh, LoadError> {
    parse_with(bytes, format, name, &|_| None)
}

fn parse_with(
    bytes: &[u8],
    format: MeshFormat,
    name: &str,
    mtl: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<LoadedMesh, LoadError> {
    let malformed = |problem: String| LoadError::Malformed {
        file: name.to_string(),
        problem,
    };
    if bytes.is_empty() {
        return Err(malformed("the file is empty".into()));
    }
    let parsed = match format {
        MeshFormat::Obj => obj::parse(bytes, mtl),
        MeshFormat::ThreeDs => tds::parse(bytes),
        MeshFormat::Ply => ply::parse(bytes),
    }
    .map_err(malformed)?;
    let Parsed {
        mut mesh,
        mut warnings,
    } = parsed;
    if mesh.positions.len() > u32::MAX as usize {
        return Err(malformed(format!(
            "it has {} vertices, more than 2^32 - 1",
            mesh.positions.len()
        )));
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(malformed(format!(
            "vertex {i} has a non-finite coordinate {:?}",
            mesh.positions[i]
        )));
    }
    // File normals are repaired below, so the structural check runs without them first.
    let file_normals = mesh.normals.take();
    mesh.validate()
        .map_err(|p| malformed(format!("the mesh is invalid: {p}")))?;
    mesh.normals = file_normals;
    if let Some(nrm) = &mesh.normals {
        let bad = nrm.iter().filter(|n| !usable_normal(**n)).count();
        if bad > 0 {
            warnings.push(format!(
                "{bad} of {} file normals were zero or not finite and were replaced by computed ones",
                nrm.len()
            ));
        }
        normals::sanitize_normals(&mut mesh);
    }
    mesh.validate()
        .map_err(|p| malformed(format!("the mesh is invalid: {p}")))?;
    Ok(LoadedMesh {
        mesh,
        warnings,
        up: format.up_axis(),
    })
}

/// A normal that can be scaled to unit length without overflow or division by zero.
pub(crate) fn usable_normal(n: glam::DVec3) -> bool {
    let l = n.length();
    n.is_finite() && l.is_finite() && l > 1e-300
}
