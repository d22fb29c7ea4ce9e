//! 3D Studio `.3ds` reader (SPEC §4).
//!
//! A 3DS file is a tree of chunks, each a u16 id and a u32 length that includes its 6-byte
//! header. Only the path MAIN 0x4D4D > EDITOR 0x3D3D > OBJECT 0x4000 > TRIMESH 0x4100 >
//! {vertices 0x4110, faces 0x4120 > smoothing 0x4150} is descended, so the recursion depth is
//! fixed by the code; every other chunk is skipped by its length. A length that overruns its
//! parent is an error, and every count is checked against the bytes present before anything is
//! allocated. Vertices are stored in world space: the local-axes chunk 0x4160 is deliberately
//! not applied.

use glam::DVec3;

use super::load::Parsed;
use super::mesh::Mesh;

const MAIN: u16 = 0x4D4D;
const EDITOR: u16 = 0x3D3D;
const OBJECT: u16 = 0x4000;
const TRIMESH: u16 = 0x4100;
const VERTICES: u16 = 0x4110;
const FACES: u16 = 0x4120;
const SMOOTHING: u16 = 0x4150;

/// One chunk: its id, where it starts in the file, and its payload (after the header).
struct Chunk<'a> {
    id: u16,
    offset: usize,
    data: &'a [u8],
}

/// Splits `data` (which starts at file offset `base`) into chunks.
fn chunks<'a>(data: &'a [u8], base: usize, parent: &str) -> Result<Vec<Chunk<'a>>, String> {
    let mut out = Vec::new();
    let mut pos = 0usize;
    // Fewer than 6 trailing bytes cannot hold a chunk; writers sometimes pad, so they are ignored.
    while data.len() - pos >= 6 {
        let id = u16::from_le_bytes([data[pos], data[pos + 1]]);
        let len =
            u32::from_le_bytes([data[pos + 2], data[pos + 3], data[pos + 4], data[pos + 5]]) as u64;
        let left = (data.len() - pos) as u64;
        if len < 6 || len > left {
            return Err(format!(
                "chunk 0x{id:04X} at offset {} claims {len} bytes, but its {parent} has only {left} bytes left",
                base + pos
            ));
        }
        let len = len as usize;
        out.push(Chunk {
            id,
            offset: base + pos,
            data: &data[pos + 6..pos + len],
        });
        pos += len;
    }
    Ok(out)
}

/// Reads a little-endian u16 count at the start of a chunk.
fn count16(c: &Chunk, what: &str) -> Result<usize, String> {
    match c.data {
        [a, b, ..] => Ok(u16::from_le_bytes([*a, *b]) as usize),
        _ => Err(format!(
            "the {what} chunk at offset {} is too short to hold its count",
            c.offset
        )),
    }
}

/// One mesh object's raw arrays.
#[derive(Default)]
struct Part {
    vertices: Vec<DVec3>,
    faces: Vec<[u32; 3]>,
    smoothing: Option<Vec<u32>>,
}

/// Parses a 3DS file.
pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, String> {
    if bytes.len() < 6 {
        return Err(format!(
            "it is {} bytes long, too short to be a 3DS file",
            bytes.len()
        ));
    }
    let top = chunks(bytes, 0, "file")?;
    let main = match top.first() {
        Some(c) if c.id == MAIN => c,
        Some(c) => {
            return Err(format!(
                "it starts with chunk 0x{:04X}, not the 3DS main chunk 0x4D4D",
                c.id
            ))
        }
        None => return Err("it holds no chunk".into()),
    };
    let mut warnings = Vec::new();
    let mut parts: Vec<(String, Part)> = Vec::new();
    let mut lossy_name: Option<usize> = None;
    for ed in chunks(main.data, main.offset + 6, "main chunk")? {
        if ed.id != EDITOR {
            continue;
        }
        for ob in chunks(ed.data, ed.offset + 6, "editor chunk")? {
            if ob.id != OBJECT {
                continue;
            }
            let nul = ob.data.iter().position(|&b| b == 0).ok_or(format!(
                "the object chunk at offset {} has an unterminated name",
                ob.offset
            ))?;
            // Names are C strings in the exporter's code page (Latin-1, GBK, Shift-JIS...).
            let raw_name = &ob.data[..nul];
            if std::str::from_utf8(raw_name).is_err() && lossy_name.is_none() {
                lossy_name = Some(ob.offset);
            }
            let name = String::from_utf8_lossy(raw_name).into_owned();
            let body = &ob.data[nul + 1..];
            for tm in chunks(body, ob.offset + 7 + nul, "object chunk")? {
                if tm.id == TRIMESH {
                    let part = read_trimesh(&tm, &name, &mut warnings)?;
                    parts.push((name.clone(), part));
                }
            }
        }
    }

    if let Some(off) = lossy_name {
        warnings.push(format!(
            "the name of the object at offset {off} (and maybe others) is not UTF-8; it was kept with replacement characters"
        ));
    }
    let total_v: usize = parts.iter().map(|(_, p)| p.vertices.len()).sum();
    let total_f: usize = parts.iter().map(|(_, p)| p.faces.len()).sum();
    let n_parts = parts.len();
    let any_smoothing = parts.iter().any(|(_, p)| p.smoothing.is_some());
    let mut mesh = Mesh {
        positions: Vec::with_capacity(total_v),
        normals: None,
        triangles: Vec::with_capacity(total_f),
        smoothing: if any_smoothing {
            Some(Vec::with_capacity(total_f))
        } else {
            None
        },
    };
    for (name, p) in parts {
        let base = mesh.positions.len() as u32;
        let n = p.vertices.len();
        if let Some((i, f)) = p
            .faces
            .iter()
            .enumerate()
            .find(|(_, f)| f.iter().any(|&v| v as usize >= n))
        {
            return Err(format!(
                "face {i} of object '{name}' refers to vertex {f:?} but the object has only {n} vertices"
            ));
        }
        mesh.positions.extend(p.vertices);
        mesh.triangles.extend(
            p.faces
                .iter()
                .map(|f| [f[0] + base, f[1] + base, f[2] + base]),
        );
        if let Some(s) = &mut mesh.smoothing {
            // An object without a smoothing chunk is faceted, as 3D Studio draws it.
            match p.smoothing {
                Some(g) => s.extend(g),
                None => s.extend(std::iter::repeat_n(0, p.faces.len())),
            }
        }
    }
    if mesh.triangles.is_empty() {
        return Err(if n_parts == 0 {
            "it contains no triangle-mesh object".to_string()
        } else {
            format!("none of its {n_parts} triangle-mesh objects has faces")
        });
    }
    Ok(Parsed { mesh, warnings })
}

fn read_trimesh(tm: &Chunk, name: &str, warnings: &mut Vec<String>) -> Result<Part, String> {
    let mut part = Part::default();
    let mut seen_vertices = false;
    for c in chunks(tm.data, tm.offset + 6, "triangle-mesh chunk")? {
        match c.id {
            VERTICES => {
                let n = count16(&c, "vertex")?;
                let need = 2 + n * 12;
                if c.data.len() < need {
                    return Err(format!(
                        "the vertex chunk at offset {} claims {n} vertices ({need} bytes) but holds {} bytes",
                        c.offset,
                        c.data.len()
                    ));
                }
                if seen_vertices {
                    warnings.push(format!(
                        "object '{name}' has more than one vertex list; the last is used"
                    ));
                }
                seen_vertices = true;
                part.vertices = c.data[2..need]
                    .chunks_exact(12)
                    .map(|b| {
                        let f = |k: usize| {
                            f32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]) as f64
                        };
                        DVec3::new(f(0), f(4), f(8))
                    })
                    .collect();
                if let Some(i) = part.vertices.iter().position(|v| !v.is_finite()) {
                    return Err(format!(
                        "vertex {i} of object '{name}' has a non-finite coordinate {:?}",
                        part.vertices[i]
                    ));
                }
            }
            FACES => {
                let n = count16(&c, "face")?;
                let need = 2 + n * 8;
                if c.data.len() < need {
                    return Err(format!(
                        "the face chunk at offset {} claims {n} faces ({need} bytes) but holds {} bytes",
                        c.offset,
                        c.data.len()
                    ));
                }
                part.faces = c.data[2..need]
                    .chunks_exact(8)
                    .map(|b| {
                        let u = |k: usize| u16::from_le_bytes([b[k], b[k + 1]]) as u32;
                        [u(0), u(2), u(4)]
                    })
                    .collect();
                part.smoothing = None;
                for sub in chunks(&c.data[need..], c.offset + 6 + need, "face chunk")? {
                    if sub.id != SMOOTHING {
                        continue;
                    }
                    if sub.data.len() < n * 4 {
                        return Err(format!(
                            "the smoothing-group chunk at offset {} holds {} bytes, too few for {n} faces",
                            sub.offset,
                            sub.data.len()
                        ));
                    }
                    part.smoothing = Some(
                        sub.data[..n * 4]
                            .chunks_exact(4)
                            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                            .collect(),
                    );
                }
            }
            _ => {}
        }
    }
    if !part.faces.is_empty() && !seen_vertices {
        return Err(format!("object '{name}' has faces but no vertex list"));
    }
    Ok(part)
}
