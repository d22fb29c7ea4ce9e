//! `vectors check`: regenerate a set from its manifest and compare, values before timing.

use std::path::{Path, PathBuf};

use super::gen::{read_manifest, regenerate};
use super::layout::Layout;
use super::{Manifest, VectorError, EXIT_EQUAL, EXIT_TIMING, EXIT_VALUE};

/// The first difference found in a set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Difference {
    /// The set's directory.
    pub set: PathBuf,
    /// File inside the set.
    pub file: String,
    /// 1-based line (word) number; 0 for a missing or extra file.
    pub line: u64,
    /// Field name (`cycle` in timing files, `line` where no layout applies).
    pub field: String,
    /// Expected (committed) value.
    pub expected: String,
    /// Regenerated value.
    pub got: String,
    /// Only a cycle stamp or count differs.
    pub timing: bool,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = if self.timing { "timing-only" } else { "value" };
        write!(
            f,
            "{}: {kind} difference in file {} line {}: field {}: expected {}, got {}",
            self.set.display(),
            self.file,
            self.line,
            self.field,
            self.expected,
            self.got
        )
    }
}

/// The result of checking one directory (a set, or a directory of sets).
#[derive(Debug, Clone, Default)]
pub struct CheckOutcome {
    /// Sets checked.
    pub sets: Vec<PathBuf>,
    /// Per differing set: its first difference.
    pub differences: Vec<Difference>,
}

impl CheckOutcome {
    /// The exit code: 0 equal, 3 if any value differs, else 4 if any timing differs.
    pub fn exit_code(&self) -> i32 {
        if self.differences.iter().any(|d| !d.timing) {
            EXIT_VALUE
        } else if self.differences.is_empty() {
            EXIT_EQUAL
        } else {
            EXIT_TIMING
        }
    }
}

/// Checks `dir`: a set (holding manifest.json) or a directory whose subdirectories are sets.
pub fn check(dir: &Path) -> Result<CheckOutcome, VectorError> {
    let mut out = CheckOutcome::default();
    let sets = if dir.join("manifest.json").is_file() {
        vec![dir.to_path_buf()]
    } else {
        let rd = std::fs::read_dir(dir).map_err(|source| VectorError::Io {
            path: dir.display().to_string(),
            source,
        })?;
        let mut v: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("manifest.json").is_file())
            .collect();
        v.sort();
        if v.is_empty() {
            return Err(VectorError::Bad {
                path: dir.display().to_string(),
                msg: "holds no manifest.json and no set directories".into(),
            });
        }
        v
    };
    for s in sets {
        if let Some(d) = check_set(&s)? {
            out.differences.push(d);
        }
        out.sets.push(s);
    }
    Ok(out)
}

static TMP_SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn check_set(dir: &Path) -> Result<Option<Difference>, VectorError> {
    let m = read_manifest(dir)?;
    let n = TMP_SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = std::env::temp_dir().join(format!("shadesim-vectors-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let res = regenerate(dir, &tmp).and_then(|_| compare(dir, &tmp, &m));
    let _ = std::fs::remove_dir_all(&tmp);
    res
}

fn list(dir: &Path) -> Result<Vec<String>, VectorError> {
    let rd = std::fs::read_dir(dir).map_err(|source| VectorError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let mut v: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "manifest.json" && n != "device.json" && !n.starts_with('.'))
        .collect();
    v.sort();
    Ok(v)
}

fn read(p: &Path) -> Result<String, VectorError> {
    std::fs::read_to_string(p).map_err(|source| VectorError::Io {
        path: p.display().to_string(),
        source,
    })
}

/// Compares the committed set `want` with the regenerated `got`: missing or extra files and
/// value files first, then timing files.
fn compare(want: &Path, got: &Path, m: &Manifest) -> Result<Option<Difference>, VectorError> {
    let (a, b) = (list(want)?, list(got)?);
    let diff = |file: &str, line: u64, field: &str, e: String, g: String, timing| Difference {
        set: want.to_path_buf(),
        file: file.to_string(),
        line,
        field: field.to_string(),
        expected: e,
        got: g,
        timing,
    };
    for f in &b {
        if !a.contains(f) {
            return Ok(Some(diff(
                f,
                0,
                "file",
                "absent".into(),
                "present".into(),
                false,
            )));
        }
    }
    for f in &a {
        if !b.contains(f) {
            return Ok(Some(diff(
                f,
                0,
                "file",
                "present".into(),
                "absent".into(),
                false,
            )));
        }
    }
    // Pipeline order (the manifest's stream order), so the first difference is the upstream-most.
    let rank = |f: &str| {
        m.streams
            .iter()
            .position(|s| s.file == f || s.cycles_file.as_deref() == Some(f))
            .unwrap_or(usize::MAX)
    };
    let mut a = a;
    a.sort_by_key(|f| (rank(f), f.clone()));
    let timing = |f: &str| f.ends_with(".cycles");
    for pass_timing in [false, true] {
        for f in a.iter().filter(|f| timing(f) == pass_timing) {
            let (tw, tg) = (read(&want.join(f))?, read(&got.join(f))?);
            if tw == tg {
                continue;
            }
            let layout: Option<&Layout> =
                m.streams.iter().find(|s| &s.file == f).map(|s| &s.layout);
            let (lw, lg): (Vec<&str>, Vec<&str>) = (tw.lines().collect(), tg.lines().collect());
            for i in 0..lw.len().max(lg.len()) {
                let (x, y) = (lw.get(i).copied(), lg.get(i).copied());
                if x == y {
                    continue;
                }
                let line = i as u64 + 1;
                let (Some(x), Some(y)) = (x, y) else {
                    let s = |v: Option<&str>| v.map_or("end of file".into(), |s| s.to_string());
                    return Ok(Some(diff(f, line, "line", s(x), s(y), pass_timing)));
                };
                if pass_timing {
                    let h = |s: &str| {
                        u64::from_str_radix(s.trim(), 16).map_or(s.to_string(), |v| v.to_string())
                    };
                    return Ok(Some(diff(f, line, "cycle", h(x), h(y), true)));
                }
                if let Some(l) = layout {
                    if let (Some(vx), Some(vy)) = (l.unpack(x), l.unpack(y)) {
                        for (k, fl) in l.fields.iter().enumerate() {
                            if vx[k] != vy[k] {
                                return Ok(Some(diff(
                                    f,
                                    line,
                                    &fl.name,
                                    vx[k].to_string(),
                                    vy[k].to_string(),
                                    false,
                                )));
                            }
                        }
                    }
                }
                return Ok(Some(diff(f, line, "line", x.into(), y.into(), false)));
            }
        }
    }
    Ok(None)
}
