//! Stanford PLY reader: ascii, binary_little_endian and binary_big_endian.
//!
//! Reads the `vertex` element's x, y, z (and nx, ny, nz when all three are present) and the
//! `face` element's vertex-index list; every other element and property is read past. Each
//! element's claimed count is checked against the bytes that remain before anything is
//! reserved, so a lying header costs an error, not memory.

use glam::DVec3;

use super::load::Parsed;
use super::mesh::Mesh;
use super::polygon::Triangulator;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Scalar(Scalar),
    List(Scalar, Scalar),
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

impl Element {
    /// Fewest bytes one element can occupy (binary) or fewest tokens it has (ascii).
    fn min_units(&self, binary: bool) -> u64 {
        self.props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) if binary => s.size() as u64,
                Kind::List(c, _) if binary => c.size() as u64,
                _ => 1,
            })
            .sum()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Whitespace-separated words of ascii PLY data, as bytes: only numbers may stand there, so a
/// byte that is not ASCII is a parse error of the word it is in, not of the whole file.
type Tokens<'a> =
    std::iter::Filter<std::slice::Split<'a, u8, fn(&u8) -> bool>, fn(&&'a [u8]) -> bool>;

fn tokens(data: &[u8]) -> Tokens<'_> {
    let sep: fn(&u8) -> bool = u8::is_ascii_whitespace;
    let keep: fn(&&[u8]) -> bool = |t| !t.is_empty();
    data.split(sep).filter(keep)
}

/// Source of property values: whitespace-separated tokens, or raw bytes of one byte order.
enum Body<'a> {
    Ascii {
        tokens: Tokens<'a>,
        left: u64,
    },
    Binary {
        data: &'a [u8],
        pos: usize,
        big: bool,
    },
}

impl Body<'_> {
    /// Bytes still unread (for ascii, plus one for a final token without a separator).
    fn remaining(&self) -> u64 {
        match self {
            Body::Ascii { left, .. } => *left,
            Body::Binary { data, pos, .. } => (data.len() - pos) as u64,
        }
    }

    fn read(&mut self, s: Scalar, what: &dyn Fn() -> String) -> Result<f64, String> {
        match self {
            Body::Ascii { tokens, left } => {
                let t = tokens
                    .next()
                    .ok_or_else(|| format!("the file ends early, in {}", what()))?;
                *left = left.saturating_sub(t.len() as u64 + 1);
                let Ok(t) = std::str::from_utf8(t) else {
                    return Err(format!(
                        "'{}' in {} is not a number (it holds a byte that is not ASCII)",
                        clip(&String::from_utf8_lossy(t)),
                        what()
                    ));
                };
                if s.is_float() {
                    let v: f64 = t
                        .parse()
                        .map_err(|_| format!("'{}' in {} is not a number", clip(t), what()))?;
                    Ok(if s == Scalar::F32 { v as f32 as f64 } else { v })
                } else {
                    let v: i64 = t
                        .parse()
                        .map_err(|_| format!("'{}' in {} is not an integer", clip(t), what()))?;
                    let (lo, hi) = match s {
                        Scalar::I8 => (i8::MIN as i64, i8::MAX as i64),
                        Scalar::U8 => (0, u8::MAX as i64),
                        Scalar::I16 => (i16::MIN as i64, i16::MAX as i64),
                        Scalar::U16 => (0, u16::MAX as i64),
                        Scalar::I32 => (i32::MIN as i64, i32::MAX as i64),
                        _ => (0, u32::MAX as i64),
                    };
                    if v < lo || v > hi {
                        return Err(format!("{v} in {} is out of range for its type", what()));
                    }
                    Ok(v as f64)
                }
            }
            Body::Binary { data, pos, big } => {
                let n = s.size();
                let b = data
                    .get(*pos..*pos + n)
                    .ok_or_else(|| format!("the file ends early, in {}", what()))?;
                *pos += n;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if *big {
                    a[..n].reverse();
                }
                Ok(match s {
                    Scalar::I8 => a[0] as i8 as f64,
                    Scalar::U8 => a[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }
}

fn clip(s: &str) -> String {
    s.chars().take(32).collect()
}

/// Parses a PLY file.
pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, String> {
    let mut warnings = Vec::new();
    let (encoding, elements, body_start) = parse_header(bytes, &mut warnings)?;
    let body = &bytes[body_start..];
    let mut body = match encoding {
        Encoding::Ascii => Body::Ascii {
            // Each token is at least one byte plus a separator (the last may lack it).
            tokens: tokens(body),
            left: body.len() as u64 + 1,
        },
        Encoding::Little => Body::Binary {
            data: body,
            pos: 0,
            big: false,
        },
        Encoding::Big => Body::Binary {
            data: body,
            pos: 0,
            big: true,
        },
    };
    let binary = encoding != Encoding::Ascii;

    let vcount = elements
        .iter()
        .find(|e| e.name == "vertex")
        .map(|e| e.count)
        .ok_or("the header declares no vertex element")?;
    if vcount > u32::MAX as u64 {
        return Err(format!(
            "the header claims {vcount} vertices, more than 2^32 - 1"
        ));
    }
    if !elements.iter().any(|e| e.name == "face") {
        return Err("the header declares no face element (point clouds cannot be shaded)".into());
    }

    let mut positions: Vec<DVec3> = Vec::new();
    let mut normals: Vec<DVec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut has_normals = false;
    let mut short_faces = 0u64;
    let mut list_buf: Vec<u32> = Vec::new();
    // (triangles before it, first corner in `corners`, corner count) of each polygon.
    let mut polygons: Vec<(usize, usize, usize)> = Vec::new();
    let mut corners: Vec<u32> = Vec::new();

    for el in &elements {
        if el.count == 0 {
            continue;
        }
        // An ascii value takes at least one character and a separator.
        let min = el.min_units(binary) * if binary { 1 } else { 2 };
        let need = el.count.saturating_mul(min.max(1));
        if el.props.is_empty() || need > body.remaining() {
            return Err(format!(
                "the header claims {} '{}' elements, which need at least {need} bytes, but only {} bytes remain",
                el.count,
                el.name,
                body.remaining().min((bytes.len() - body_start) as u64)
            ));
        }
        let find = |n: &str| el.props.iter().position(|p| p.name == n);
        match el.name.as_str() {
            "vertex" => {
                let (x, y, z) = match (find("x"), find("y"), find("z")) {
                    (Some(x), Some(y), Some(z)) => (x, y, z),
                    _ => return Err("the vertex element lacks an x, y or z property".into()),
                };
                let nidx = match (find("nx"), find("ny"), find("nz")) {
                    (Some(a), Some(b), Some(c)) => Some((a, b, c)),
                    _ => None,
                };
                let used = [
                    Some(x),
                    Some(y),
                    Some(z),
                    nidx.map(|t| t.0),
                    nidx.map(|t| t.1),
                    nidx.map(|t| t.2),
                ];
                for p in used.into_iter().flatten() {
                    if !matches!(el.props[p].kind, Kind::Scalar(_)) {
                        return Err(format!(
                            "vertex property '{}' is a list, not a number",
                            el.props[p].name
                        ));
                    }
                }
                has_normals = nidx.is_some();
                positions.reserve_exact(el.count as usize);
                if has_normals {
                    normals.reserve_exact(el.count as usize);
                }
                let mut vals = vec![0.0f64; el.props.len()];
                for vi in 0..el.count {
                    for (k, p) in el.props.iter().enumerate() {
                        let what = || format!("property '{}' of vertex {vi}", p.name);
                        vals[k] = read_prop(&mut body, p.kind, &what)?;
                    }
                    let pos = DVec3::new(vals[x], vals[y], vals[z]);
                    if !pos.is_finite() {
                        return Err(format!("vertex {vi} has a non-finite coordinate {pos:?}"));
                    }
                    positions.push(pos);
                    if let Some((a, b, c)) = nidx {
                        normals.push(DVec3::new(vals[a], vals[b], vals[c]));
                    }
                }
            }
            "face" => {
                let li = el
                    .props
                    .iter()
                    .position(|p| {
                        (p.name == "vertex_indices" || p.name == "vertex_index")
                            && matches!(p.kind, Kind::List(..))
                    })
                    .ok_or("the face element has no vertex_indices list")?;
                triangles.reserve(el.count as usize);
                for fi in 0..el.count {
                    for (k, p) in el.props.iter().enumerate() {
                        if k != li {
                            let what = || format!("property '{}' of face {fi}", p.name);
                            read_prop(&mut body, p.kind, &what)?;
                            continue;
                        }
                        let Kind::List(ct, it) = p.kind else { continue };
                        let what = || format!("the vertex list of face {fi}");
                        let n = to_index(body.read(ct, &what)?, &what)?;
                        list_buf.clear();
                        for _ in 0..n {
                            let v = to_index(body.read(it, &what)?, &what)?;
                            if v as u64 >= vcount {
                                return Err(format!(
                                    "face {fi} refers to vertex {v} but there are only {vcount} vertices"
                                ));
                            }
                            list_buf.push(v);
                        }
                        if list_buf.len() < 3 {
                            short_faces += 1;
                            continue;
                        }
                        if list_buf.len() == 3 {
                            triangles.push([list_buf[0], list_buf[1], list_buf[2]]);
                        } else {
                            // Polygons are triangulated once every position is known (the
                            // face element may come before the vertex element).
                            polygons.push((triangles.len(), corners.len(), list_buf.len()));
                            corners.extend_from_slice(&list_buf);
                        }
                    }
                }
            }
            _ => {
                for i in 0..el.count {
                    for p in &el.props {
                        let what = || format!("property '{}' of {} {i}", p.name, el.name);
                        read_prop(&mut body, p.kind, &what)?;
                    }
                }
            }
        }
    }
    if positions.len() as u64 != vcount {
        return Err(format!(
            "the header claims {vcount} vertices but {} were read",
            positions.len()
        ));
    }
    if !polygons.is_empty() {
        triangles = insert_polygons(&triangles, &polygons, &corners, &positions, &mut warnings);
    }
    if short_faces > 0 {
        warnings.push(format!(
            "{short_faces} faces with fewer than 3 vertices were skipped"
        ));
    }
    let leftover = match &mut body {
        Body::Ascii { tokens, .. } => tokens.next().is_some(),
        Body::Binary { data, pos, .. } => *pos < data.len(),
    };
    if leftover {
        warnings.push("data after the last element was ignored".into());
    }
    let mesh = Mesh {
        positions,
        normals: if has_normals { Some(normals) } else { None },
        triangles,
        smoothing: None,
    };
    Ok(Parsed { mesh, warnings })
}

/// Merges the triangulated polygons into the triangles, each at its place in face order.
fn insert_polygons(
    triangles: &[[u32; 3]],
    polygons: &[(usize, usize, usize)],
    corners: &[u32],
    positions: &[DVec3],
    warnings: &mut Vec<String>,
) -> Vec<[u32; 3]> {
    let mut tri = Triangulator::default();
    let mut out = Vec::with_capacity(triangles.len() + corners.len());
    let mut pos = Vec::new();
    let mut local = Vec::new();
    let mut done = 0usize;
    for &(before, first, n) in polygons {
        out.extend_from_slice(&triangles[done..before]);
        done = before;
        let c = &corners[first..first + n];
        pos.clear();
        pos.extend(c.iter().map(|&v| positions[v as usize]));
        local.clear();
        tri.triangulate(&pos, &mut local);
        out.extend(local.iter().map(|t| t.map(|k| c[k])));
    }
    out.extend_from_slice(&triangles[done..]);
    warnings.extend(tri.warning());
    out
}

fn read_prop(body: &mut Body, kind: Kind, what: &dyn Fn() -> String) -> Result<f64, String> {
    match kind {
        Kind::Scalar(s) => body.read(s, what),
        Kind::List(c, it) => {
            let n = to_index(body.read(c, what)?, what)?;
            for _ in 0..n {
                body.read(it, what)?;
            }
            Ok(0.0)
        }
    }
}

/// A list length or vertex index: a non-negative integer that fits in u32.
fn to_index(v: f64, what: &dyn Fn() -> String) -> Result<u32, String> {
    if v.fract() != 0.0 || !(0.0..=u32::MAX as f64).contains(&v) {
        return Err(format!(
            "{} has {v}, which is not a valid count or index",
            what()
        ));
    }
    Ok(v as u32)
}

/// Reads the header; returns the encoding, the elements and where the body starts.
fn parse_header(
    bytes: &[u8],
    warnings: &mut Vec<String>,
) -> Result<(Encoding, Vec<Element>, usize), String> {
    if !(bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n")) {
        return Err("it does not start with the 'ply' magic line".into());
    }
    let mut pos = 0usize;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut ln = 0usize;
    let mut lossy_line: Option<usize> = None;
    loop {
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|i| pos + i)
            .ok_or("the header ends without an end_header line")?;
        ln += 1;
        let raw = &bytes[pos..end];
        pos = end + 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        if ln == 1 {
            continue;
        }
        let decoded;
        let line = match std::str::from_utf8(raw) {
            Ok(t) => t,
            Err(_) => {
                if raw.starts_with(b"comment") || raw.starts_with(b"obj_info") {
                    continue;
                }
                // An element or property name in a locale's code page: kept lossily; a
                // keyword or count with such a byte is refused below, naming the line.
                lossy_line.get_or_insert(ln);
                decoded = String::from_utf8_lossy(raw).into_owned();
                let key = decoded.split_whitespace().next().unwrap_or("");
                if key.contains(char::REPLACEMENT_CHARACTER) {
                    return Err(format!(
                        "header line {ln}: the keyword holds a byte that is not UTF-8 text"
                    ));
                }
                &decoded
            }
        };
        let mut w = line.split_whitespace();
        match w.next() {
            Some("end_header") => break,
            Some("comment") | Some("obj_info") | None => {}
            Some("format") => {
                encoding = Some(match w.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(format!(
                            "header line {ln}: format '{}' is not ascii, binary_little_endian or binary_big_endian",
                            clip(other.unwrap_or(""))
                        ))
                    }
                });
                if w.next() != Some("1.0") {
                    warnings.push(format!("header line {ln}: the format version is not 1.0"));
                }
            }
            Some("element") => {
                let name = w
                    .next()
                    .ok_or(format!("header line {ln}: an element has no name"))?;
                let count: u64 = w.next().and_then(|c| c.parse().ok()).ok_or(format!(
                    "header line {ln}: element '{}' has no valid count",
                    clip(name)
                ))?;
                if (name == "vertex" || name == "face") && elements.iter().any(|e| e.name == name) {
                    return Err(format!(
                        "header line {ln}: a second '{name}' element is declared"
                    ));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let el = elements.last_mut().ok_or(format!(
                    "header line {ln}: a property comes before any element"
                ))?;
                let bad = || format!("header line {ln}: '{}' is not a valid property", clip(line));
                let t = w.next().ok_or_else(bad)?;
                let kind = if t == "list" {
                    let c = w.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    let i = w.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    if c.is_float() {
                        return Err(format!(
                            "header line {ln}: a list count must have an integer type"
                        ));
                    }
                    Kind::List(c, i)
                } else {
                    Kind::Scalar(Scalar::parse(t).ok_or_else(bad)?)
                };
                let name = w.next().ok_or_else(bad)?;
                el.props.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            Some(_) => {
                warnings.push(format!(
                    "header line {ln} ('{}') has no known keyword and was skipped",
                    clip(line.trim())
                ));
            }
        }
    }
    let encoding = encoding.ok_or("the header has no format line")?;
    if let Some(ln) = lossy_line {
        warnings.push(format!(
            "header line {ln} (and maybe others) holds names that are not UTF-8; they were kept with replacement characters"
        ));
    }
    Ok((encoding, elements, pos))
}
