//! Wavefront OBJ reader.
//!
//! Hand-written rather than `tobj`, because tobj reports errors without line numbers, reads
//! index 0 as "missing" instead of refusing it, and stores f32. Every object and group is merged
//! into one mesh; polygons are triangulated by [`Triangulator`] (a fan where convex, ear clipping
//! where concave); a vertex of the output is one distinct
//! (position, normal) pair, so positions and normals share indices.

use std::collections::{BTreeSet, HashMap, HashSet};

use glam::DVec3;

use super::load::Parsed;
use super::mesh::Mesh;
use super::polygon::Triangulator;

/// Marks a face corner without a normal reference.
const NO_NORMAL: u32 = u32::MAX;

/// Parses OBJ text; `mtl` returns the bytes of a material library by name, if it can be found.
pub(crate) fn parse(bytes: &[u8], mtl: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<Parsed, String> {
    let mut file_pos: Vec<DVec3> = Vec::new();
    let mut file_nrm: Vec<DVec3> = Vec::new();
    let mut map: HashMap<(u32, u32), u32> = HashMap::new();
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut smoothing: Vec<u32> = Vec::new();
    let mut any_smoothing = false;
    let mut group: u32 = 0;
    let mut big_group_line: Option<usize> = None;
    let mut corners_without_normal = 0usize;
    let mut corners_with_normal = 0usize;
    let mut ignored: BTreeSet<String> = BTreeSet::new();
    let mut libs: Vec<String> = Vec::new();
    let mut used_mtl: Vec<(String, usize)> = Vec::new();
    let mut seen_mtl: HashSet<String> = HashSet::new();
    let mut corner: Vec<u32> = Vec::new();
    let mut corner_pos: Vec<DVec3> = Vec::new();
    let mut local: Vec<[usize; 3]> = Vec::new();
    let mut tri = Triangulator::default();

    let mut lossy_line: Option<usize> = None;
    let mut decoded = String::new();
    for (ln, raw) in lines(bytes).enumerate() {
        let ln = ln + 1;
        // '#' (0x23) is never a trail byte of GBK or Shift-JIS, so a comment can be cut off
        // before decoding: whatever bytes it holds, it is dropped unread.
        let raw = match raw.iter().position(|&b| b == b'#') {
            Some(i) => &raw[..i],
            None => raw,
        };
        let (line, lossy): (&str, bool) = match std::str::from_utf8(raw) {
            Ok(t) => (t, false),
            Err(_) => {
                // A name in a locale's code page: keep it lossily; a keyword or number with
                // such a byte fails to parse below, naming this line.
                lossy_line.get_or_insert(ln);
                decoded.clear();
                decoded.push_str(&String::from_utf8_lossy(raw));
                (&decoded, true)
            }
        };
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        if lossy && key.contains(char::REPLACEMENT_CHARACTER) {
            return Err(format!(
                "line {ln}: the statement keyword holds a byte that is not UTF-8 text"
            ));
        }
        match key {
            "v" | "vn" => {
                let mut c = [0.0f64; 3];
                for (k, slot) in c.iter_mut().enumerate() {
                    let w = words.next().ok_or_else(|| {
                        format!("line {ln}: '{key}' needs 3 coordinates but has {k}")
                    })?;
                    let x: f64 = w
                        .parse()
                        .map_err(|_| format!("line {ln}: '{w}' is not a number{}", not_text(w)))?;
                    if !x.is_finite() {
                        return Err(format!("line {ln}: coordinate '{w}' is not finite"));
                    }
                    *slot = x;
                }
                let v = DVec3::from_array(c);
                if key == "v" {
                    file_pos.push(v);
                } else {
                    file_nrm.push(v);
                }
            }
            "f" => {
                corner.clear();
                let mut refs = 0usize;
                for w in words {
                    refs += 1;
                    let mut parts = w.split('/');
                    let vi = resolve(
                        parts.next().unwrap_or(""),
                        file_pos.len(),
                        ("vertex", "vertices"),
                        ln,
                    )?;
                    let _texcoord = parts.next();
                    let ni = match parts.next() {
                        Some(s) if !s.is_empty() => {
                            resolve(s, file_nrm.len(), ("normal", "normals"), ln)?
                        }
                        _ => NO_NORMAL,
                    };
                    if parts.next().is_some() {
                        return Err(format!(
                            "line {ln}: face vertex '{w}' has more than 3 parts"
                        ));
                    }
                    if ni == NO_NORMAL {
                        corners_without_normal += 1;
                    } else {
                        corners_with_normal += 1;
                    }
                    if positions.len() >= u32::MAX as usize {
                        return Err(format!(
                            "line {ln}: the mesh has more than 2^32 - 2 vertices"
                        ));
                    }
                    let next = positions.len() as u32;
                    let idx = *map.entry((vi, ni)).or_insert_with(|| {
                        positions.push(file_pos[vi as usize]);
                        normals.push(if ni == NO_NORMAL {
                            DVec3::ZERO
                        } else {
                            file_nrm[ni as usize]
                        });
                        next
                    });
                    corner.push(idx);
                }
                if refs < 3 {
                    return Err(format!(
                        "line {ln}: a face needs at least 3 vertices but has {refs}"
                    ));
                }
                if corner.len() == 3 {
                    triangles.push([corner[0], corner[1], corner[2]]);
                    smoothing.push(group);
                } else {
                    corner_pos.clear();
                    corner_pos.extend(corner.iter().map(|&c| positions[c as usize]));
                    local.clear();
                    tri.triangulate(&corner_pos, &mut local);
                    for t in &local {
                        triangles.push(t.map(|k| corner[k]));
                        smoothing.push(group);
                    }
                }
            }
            "s" => {
                any_smoothing = true;
                let w = words.next().unwrap_or("off");
                group = match w {
                    "off" | "0" => 0,
                    _ => match w.parse::<u32>() {
                        Ok(g) if (1..=32).contains(&g) => 1 << (g - 1),
                        _ => {
                            big_group_line.get_or_insert(ln);
                            0
                        }
                    },
                };
            }
            "mtllib" => {
                let rest = line.trim_start()[6..].trim();
                if !rest.is_empty() {
                    libs.push(rest.to_string());
                }
            }
            "usemtl" => {
                let name = line.trim_start()[6..].trim().to_string();
                if !name.is_empty() && seen_mtl.insert(name.clone()) {
                    used_mtl.push((name, ln));
                }
            }
            "vt" | "vp" | "o" | "g" => {}
            other => {
                ignored.insert(other.chars().take(24).collect());
            }
        }
    }

    let mut warnings = Vec::new();
    if let Some(ln) = lossy_line {
        warnings.push(format!(
            "line {ln} (and maybe others) holds names that are not UTF-8 (a Latin-1, GBK, Shift-JIS or Windows-1252 exporter?); they were kept with replacement characters"
        ));
    }
    warnings.extend(tri.warning());
    material_warnings(&libs, &used_mtl, mtl, &mut warnings);
    if !ignored.is_empty() {
        let list: Vec<&str> = ignored.iter().map(String::as_str).take(10).collect();
        warnings.push(format!(
            "unsupported statements were ignored: {}",
            list.join(", ")
        ));
    }
    if let Some(ln) = big_group_line {
        warnings.push(format!(
            "line {ln}: smoothing groups other than 1..32 cannot be represented and were treated as 'off'"
        ));
    }
    let normals = if corners_with_normal == 0 {
        None
    } else {
        if corners_without_normal > 0 {
            warnings.push(format!(
                "{corners_without_normal} face vertices have no normal; computed normals fill them in"
            ));
        }
        Some(normals)
    };
    if triangles.is_empty() {
        return Err(if file_pos.is_empty() {
            "it contains no vertices and no faces".to_string()
        } else {
            format!("it has {} vertices but no faces", file_pos.len())
        });
    }
    let mesh = Mesh {
        positions,
        normals,
        triangles,
        smoothing: if any_smoothing { Some(smoothing) } else { None },
    };
    Ok(Parsed { mesh, warnings })
}

/// The lines of `bytes`, split at `\n` with a trailing `\r` removed, as `str::lines` does.
fn lines(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    let body = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    body.split(|&b| b == b'\n')
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
}

/// Explains a replacement character in a word that had to be a number.
fn not_text(w: &str) -> &'static str {
    if w.contains(char::REPLACEMENT_CHARACTER) {
        " (it holds a byte that is not UTF-8 text)"
    } else {
        ""
    }
}

/// Turns a 1-based (or negative, relative) OBJ index into a 0-based one, checking its range.
fn resolve(s: &str, defined: usize, (what, whats): (&str, &str), ln: usize) -> Result<u32, String> {
    if s.is_empty() {
        return Err(format!("line {ln}: a face vertex has no {what} index"));
    }
    let i: i64 = s.parse().map_err(|_| {
        format!(
            "line {ln}: face {what} index '{s}' is not an integer{}",
            not_text(s)
        )
    })?;
    let abs = if i == 0 {
        return Err(format!(
            "line {ln}: face {what} index 0 is invalid (OBJ indices start at 1)"
        ));
    } else if i > 0 {
        i - 1
    } else {
        defined as i64 + i
    };
    if abs < 0 || abs >= defined as i64 {
        return Err(format!(
            "line {ln}: face {what} index {i} is out of range (only {defined} {whats} are defined before it)"
        ));
    }
    Ok(abs as u32)
}

/// Warns about material libraries that cannot be read and materials they do not define.
fn material_warnings(
    libs: &[String],
    used: &[(String, usize)],
    mtl: &dyn Fn(&str) -> Option<Vec<u8>>,
    warnings: &mut Vec<String>,
) {
    let mut defined: HashSet<String> = HashSet::new();
    let mut all_read = true;
    for lib in libs {
        // A file name may contain spaces; try the whole rest of the line, then each word.
        let candidates: Vec<&str> = if mtl(lib).is_some() {
            vec![lib.as_str()]
        } else {
            lib.split_whitespace().collect()
        };
        for name in candidates {
            match mtl(name) {
                Some(bytes) => {
                    let text = String::from_utf8_lossy(&bytes);
                    for l in text.lines() {
                        let mut w = l.split_whitespace();
                        if w.next() == Some("newmtl") {
                            defined.insert(l.trim_start()[6..].trim().to_string());
                        }
                    }
                }
                None => {
                    all_read = false;
                    warnings.push(format!(
                        "material library '{name}' was not found; materials are not used by shadesim"
                    ));
                }
            }
        }
    }
    if all_read {
        for (name, ln) in used {
            if !defined.contains(name) {
                warnings.push(format!(
                    "line {ln}: material '{name}' is used but never defined"
                ));
            }
        }
    }
}
