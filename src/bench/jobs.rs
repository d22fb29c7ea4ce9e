//! Sweeps over many machines: a job manifest, chunks run anywhere, merged byte for byte.
//!
//! `sweep --emit-jobs DIR` cuts the grid into chunks of N consecutive points and writes
//! `DIR/manifest.json` ([`Manifest`]): how to rebuild the sweep, the FNV-1a hashes of the binary
//! and of every input, and the chunking. A chunk is run by [`run_chunk`] with the sweep's one
//! writer ([`super::sweep::run_range`]) into `chunks/chunk-K.partial.jsonl` (resumable, like a
//! local sweep), and only when complete renamed to `chunks/chunk-K.jsonl` with a last line that
//! hashes its point lines. [`merge`] checks every chunk against the manifest and the grid and
//! concatenates the point lines under the sweep's header: the bytes of a local sweep.

use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::sweep::{host_file, run_range, Grid, SweepPlan, SweepSummary};
use super::BenchError;

/// Version of `manifest.json`.
pub const JOBS_SCHEMA: u32 = 1;

/// One input of a sweep and its hash when the jobs were emitted.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Input {
    /// `hw` (the base device file) or `scene`.
    pub what: String,
    /// As named on the command line.
    pub name: String,
    /// The file read, absolute (absent for built-in inputs).
    pub path: Option<String>,
    /// FNV-1a of the file's bytes (`hw`) or of the resolved scene (`scene`: mesh, camera,
    /// light, material and size, so a mesh a scene file refers to is covered too).
    pub fnv: String,
}

/// `DIR/manifest.json`: everything a chunk needs, and what it must still match.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`JOBS_SCHEMA`].
    pub shadesim_jobs: u32,
    /// The shadesim binary the jobs run, absolute.
    pub binary: String,
    /// FNV-1a of that binary's bytes.
    pub binary_fnv: String,
    /// The directory relative input paths are resolved against, absolute.
    pub cwd: String,
    /// The sweep's arguments (scenes, size, device file, methods, parameters), as given.
    pub args: Vec<String>,
    /// The sweep's JSONL header line: the grid.
    pub header: String,
    /// Every input and its hash.
    pub inputs: Vec<Input>,
    /// Grid points.
    pub points: usize,
    /// Points per chunk (the last chunk may have fewer).
    pub chunk: usize,
    /// Chunks, numbered from 0.
    pub chunks: usize,
    /// FNV-1a of the grid's point keys, one a line.
    pub keys_fnv: String,
}

/// Formats a hash as the manifest writes it.
pub fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// FNV-1a of a grid's keys, one a line.
pub fn keys_fnv(keys: &[String]) -> String {
    let mut b = Vec::new();
    for k in keys {
        b.extend_from_slice(k.as_bytes());
        b.push(b'\n');
    }
    hex(crate::util::fnv1a64(&b))
}

fn io_err(p: &Path) -> impl Fn(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io {
        path: p.display().to_string(),
        source,
    }
}

/// `DIR/manifest.json`.
pub fn manifest_file(dir: &Path) -> PathBuf {
    dir.join("manifest.json")
}

/// Chunk K's finished results.
pub fn chunk_file(dir: &Path, k: usize) -> PathBuf {
    dir.join("chunks").join(format!("chunk-{k}.jsonl"))
}

/// Chunk K's results while it runs (resumed after a kill).
pub fn partial_file(dir: &Path, k: usize) -> PathBuf {
    dir.join("chunks").join(format!("chunk-{k}.partial.jsonl"))
}

impl Manifest {
    /// The manifest as written: pretty JSON and a newline.
    pub fn to_text(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Reads `DIR/manifest.json`; returns it and the FNV-1a of its bytes (which every chunk
    /// records, so that a chunk of other jobs is never merged).
    pub fn load(dir: &Path) -> Result<(Manifest, u64), BenchError> {
        let p = manifest_file(dir);
        let bytes = std::fs::read(&p).map_err(|e| {
            BenchError::Invalid(format!(
                "{}: cannot read it ({e}); write the jobs first with `shadesim sweep … --emit-jobs {}`",
                p.display(),
                dir.display()
            ))
        })?;
        let m: Manifest = serde_json::from_slice(&bytes).map_err(|e| {
            BenchError::Invalid(format!(
                "{}: not a shadesim job manifest ({e})",
                p.display()
            ))
        })?;
        if m.shadesim_jobs != JOBS_SCHEMA {
            return Err(BenchError::Invalid(format!(
                "{}: job manifest schema {} (this shadesim reads {JOBS_SCHEMA}); emit the jobs again",
                p.display(),
                m.shadesim_jobs
            )));
        }
        if m.chunk == 0 || m.chunks != m.points.div_ceil(m.chunk) {
            return Err(BenchError::Invalid(format!(
                "{}: {} points in chunks of {} cannot make {} chunks; the manifest was edited, emit the jobs again",
                p.display(),
                m.points,
                m.chunk,
                m.chunks
            )));
        }
        Ok((m, crate::util::fnv1a64(&bytes)))
    }

    /// The grid points of chunk `k`.
    pub fn chunk_range(&self, k: usize) -> Range<usize> {
        let lo = (k * self.chunk).min(self.points);
        lo..(lo + self.chunk).min(self.points)
    }

    /// Refuses to go on when the sweep rebuilt now differs from the one emitted: the binary
    /// (when `binary_fnv` is given), an input's hash, the header or the grid.
    pub fn check(
        &self,
        dir: &Path,
        binary_fnv: Option<&str>,
        inputs: &[Input],
        header: &str,
        keys: &[String],
    ) -> Result<(), BenchError> {
        let p = manifest_file(dir);
        let again = "emit the jobs again (into a new directory) to run this sweep";
        if let Some(b) = binary_fnv {
            if b != self.binary_fnv {
                return Err(BenchError::Invalid(format!(
                    "{}: the shadesim binary {} changed since the jobs were emitted (fnv {} then, {b} now); {again}",
                    p.display(),
                    self.binary,
                    self.binary_fnv
                )));
            }
        }
        for (then, now) in self.inputs.iter().zip(inputs) {
            if then != now {
                let at = then.path.as_deref().unwrap_or("built in");
                return Err(BenchError::Invalid(format!(
                    "{}: input {} {} ({at}) changed since the jobs were emitted (fnv {} then, {} now); {again}",
                    p.display(),
                    then.what,
                    then.name,
                    then.fnv,
                    now.fnv
                )));
            }
        }
        if self.inputs.len() != inputs.len() || header != self.header {
            return Err(BenchError::Invalid(format!(
                "{}: its arguments no longer make the sweep it describes; {again}",
                p.display()
            )));
        }
        if keys.len() != self.points || keys_fnv(keys) != self.keys_fnv {
            return Err(BenchError::Invalid(format!(
                "{}: this shadesim builds a different grid from its arguments ({} points, {} in the manifest); {again}",
                p.display(),
                keys.len(),
                self.points
            )));
        }
        Ok(())
    }
}

/// Chunk K's first line.
pub fn chunk_header(manifest_fnv: u64, k: usize, range: &Range<usize>) -> String {
    json!({
        "shadesim_chunk": k,
        "manifest_fnv": hex(manifest_fnv),
        "first": range.start,
        "points": range.len(),
    })
    .to_string()
}

/// Chunk K's last line: the hash of its point lines.
fn chunk_trailer(k: usize, lines: &[u8]) -> String {
    json!({"shadesim_chunk_end": k, "fnv": hex(crate::util::fnv1a64(lines))}).to_string()
}

/// What is on disk for one chunk.
#[derive(Debug, Clone, PartialEq)]
pub enum ChunkState {
    /// Finished and consistent with the manifest: its point lines.
    Done(Vec<u8>),
    /// Never started (or its partial file was removed).
    Missing,
    /// Started and not finished: points written so far.
    Incomplete(usize),
    /// Finished but not what the manifest expects: why.
    Corrupt(String),
}

/// Checks chunk `k` against the manifest (its hash) and the grid's keys.
pub fn chunk_state(dir: &Path, m: &Manifest, mfnv: u64, k: usize, keys: &[String]) -> ChunkState {
    let path = chunk_file(dir, k);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(_) => {
            return match std::fs::read(partial_file(dir, k)) {
                Ok(b) => {
                    let lines = b.iter().filter(|&&c| c == b'\n').count();
                    ChunkState::Incomplete(lines.saturating_sub(1))
                }
                Err(_) => ChunkState::Missing,
            }
        }
    };
    let range = m.chunk_range(k);
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return ChunkState::Corrupt("it is not UTF-8 text".into());
    };
    let Some(body) = text.strip_suffix('\n') else {
        return ChunkState::Corrupt("it does not end with a whole line".into());
    };
    let lines: Vec<&str> = body.split('\n').collect();
    if lines[0] != chunk_header(mfnv, k, &range) {
        return ChunkState::Corrupt(
            "its first line is not this manifest's chunk header (it belongs to other jobs)".into(),
        );
    }
    if lines.len() != range.len() + 2 {
        return ChunkState::Corrupt(format!(
            "it holds {} lines, a header, {} points and a checksum expected",
            lines.len(),
            range.len()
        ));
    }
    let mut points = Vec::new();
    for (i, l) in lines[1..=range.len()].iter().enumerate() {
        let key = serde_json::from_str::<Value>(l)
            .ok()
            .and_then(|v| v.get("params").map(Value::to_string));
        let want = &keys[range.start + i];
        match key {
            Some(key) if key == *want => {}
            Some(key) => {
                return ChunkState::Corrupt(format!(
                    "line {} holds point {key}, the grid expects {want}",
                    i + 2
                ))
            }
            None => return ChunkState::Corrupt(format!("line {} is not a point", i + 2)),
        }
        points.extend_from_slice(l.as_bytes());
        points.push(b'\n');
    }
    if lines[range.len() + 1] != chunk_trailer(k, &points) {
        return ChunkState::Corrupt(
            "its point lines do not match its checksum line (the file was changed after it was written)"
                .into(),
        );
    }
    ChunkState::Done(points)
}

/// What [`run_chunk`] did.
#[derive(Debug, Clone, Serialize)]
pub struct ChunkSummary {
    /// The chunk.
    pub chunk: usize,
    /// Its finished file.
    pub file: String,
    /// Already finished and consistent: nothing was run.
    pub already_done: bool,
    /// The run, when there was one.
    pub run: Option<SweepSummary>,
}

/// Runs chunk `k` (or finishes a killed run of it) and renames its results into place; a
/// finished, consistent chunk is left as it is. `note` hears why an existing result is redone.
#[allow(clippy::too_many_arguments)]
pub fn run_chunk(
    plan: &SweepPlan,
    g: &Grid,
    dir: &Path,
    m: &Manifest,
    mfnv: u64,
    k: usize,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    note: &dyn Fn(&str),
) -> Result<ChunkSummary, BenchError> {
    if k >= m.chunks {
        return Err(BenchError::Invalid(format!(
            "{}: chunk {k} does not exist (the jobs have chunks 0 to {})",
            manifest_file(dir).display(),
            m.chunks.saturating_sub(1)
        )));
    }
    let chunks = dir.join("chunks");
    std::fs::create_dir_all(&chunks).map_err(io_err(&chunks))?;
    // Two runs of one chunk at once (a requeue beside a rerun) would interleave their lines:
    // the second is refused. The lock dies with its process, so a killed run never blocks.
    let lock_path = chunks.join(format!("chunk-{k}.lock"));
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(io_err(&lock_path))?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(BenchError::Invalid(format!(
                "{}: chunk {k} is being run by another process now; wait for it to end",
                lock_path.display()
            )))
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io_err(&lock_path)(e)),
    }
    let r = run_locked(plan, g, dir, m, mfnv, k, threads, progress, note);
    // Removed while still locked: a run waiting on the old file finds the chunk done.
    let _ = std::fs::remove_file(&lock_path);
    drop(lock);
    r
}

#[allow(clippy::too_many_arguments)]
fn run_locked(
    plan: &SweepPlan,
    g: &Grid,
    dir: &Path,
    m: &Manifest,
    mfnv: u64,
    k: usize,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    note: &dyn Fn(&str),
) -> Result<ChunkSummary, BenchError> {
    let file = chunk_file(dir, k);
    match chunk_state(dir, m, mfnv, k, &g.keys) {
        ChunkState::Done(_) => {
            return Ok(ChunkSummary {
                chunk: k,
                file: file.display().to_string(),
                already_done: true,
                run: None,
            })
        }
        ChunkState::Corrupt(why) => {
            note(&format!(
                "{}: {why}; computing the chunk again",
                file.display()
            ));
            std::fs::remove_file(&file).map_err(io_err(&file))?;
        }
        ChunkState::Missing | ChunkState::Incomplete(_) => {}
    }
    let range = m.chunk_range(k);
    let part = partial_file(dir, k);
    let run = run_range(
        plan,
        g,
        range.clone(),
        &chunk_header(mfnv, k, &range),
        &part,
        threads,
        progress,
    )?;
    let bytes = std::fs::read(&part).map_err(io_err(&part))?;
    let body_start = bytes.iter().position(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut done = bytes.clone();
    writeln!(done, "{}", chunk_trailer(k, &bytes[body_start..])).map_err(io_err(&part))?;
    crate::util::write_atomic(&file, &done).map_err(io_err(&file))?;
    std::fs::remove_file(&part).map_err(io_err(&part))?;
    // Host times of every run of the chunk, killed ones too, in one file beside it.
    let (phost, host) = (host_file(&part), host_file(&file));
    if let Ok(times) = std::fs::read(&phost) {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&host)
            .map_err(io_err(&host))?;
        f.write_all(&times).map_err(io_err(&host))?;
        std::fs::remove_file(&phost).map_err(io_err(&phost))?;
    }
    Ok(ChunkSummary {
        chunk: k,
        file: file.display().to_string(),
        already_done: false,
        run: Some(run),
    })
}

/// Slurm's `--array` list of chunks: runs of three or more as `a-b`.
pub fn array_spec(ks: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ks.len() {
        let mut j = i;
        while j + 1 < ks.len() && ks[j + 1] == ks[j] + 1 {
            j += 1;
        }
        if j >= i + 2 {
            parts.push(format!("{}-{}", ks[i], ks[j]));
        } else {
            parts.extend(ks[i..=j].iter().map(usize::to_string));
        }
        i = j + 1;
    }
    parts.join(",")
}

/// What [`merge`] wrote.
#[derive(Debug, Clone, Serialize)]
pub struct MergeSummary {
    /// Grid points.
    pub points: usize,
    /// Chunks merged.
    pub chunks: usize,
    /// The merged JSONL.
    pub jsonl: String,
}

/// Checks every chunk and writes the sweep's JSONL to `out` (atomically); simulates nothing.
/// Missing, incomplete and inconsistent chunks are named, all of them, in one error, with the
/// `--array` list that reruns them; nothing is written then.
pub fn merge(
    dir: &Path,
    m: &Manifest,
    mfnv: u64,
    keys: &[String],
    out: &Path,
) -> Result<MergeSummary, BenchError> {
    let mut body = Vec::new();
    let mut bad: Vec<usize> = Vec::new();
    let mut why: Vec<String> = Vec::new();
    for k in 0..m.chunks {
        match chunk_state(dir, m, mfnv, k, keys) {
            ChunkState::Done(lines) => body.extend_from_slice(&lines),
            ChunkState::Missing => {
                bad.push(k);
                why.push(format!("chunk {k} is missing"));
            }
            ChunkState::Incomplete(n) => {
                bad.push(k);
                why.push(format!(
                    "chunk {k} is incomplete ({n} of {} points)",
                    m.chunk_range(k).len()
                ));
            }
            ChunkState::Corrupt(w) => {
                bad.push(k);
                why.push(format!(
                    "chunk {k} ({}) does not match the manifest and is refused: {w}",
                    chunk_file(dir, k).display()
                ));
            }
        }
    }
    if !bad.is_empty() {
        let shown: Vec<String> = why.iter().take(20).cloned().collect();
        let more = if why.len() > shown.len() {
            format!(" and {} more", why.len() - shown.len())
        } else {
            String::new()
        };
        return Err(BenchError::Invalid(format!(
            "{}: {} of {} chunks are not done ({}{more}); run them again with `sbatch --array={} {}` or `shadesim sweep --run-chunk {} K`, then merge",
            dir.display(),
            bad.len(),
            m.chunks,
            shown.join("; "),
            array_spec(&bad),
            dir.join("sweep.sbatch").display(),
            dir.display()
        )));
    }
    let mut bytes = Vec::with_capacity(m.header.len() + 1 + body.len());
    bytes.extend_from_slice(m.header.as_bytes());
    bytes.push(b'\n');
    bytes.extend_from_slice(&body);
    crate::util::write_atomic(out, &bytes).map_err(io_err(out))?;
    Ok(MergeSummary {
        points: m.points,
        chunks: m.chunks,
        jsonl: out.display().to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_lists_compress_runs() {
        assert_eq!(array_spec(&[3, 17]), "3,17");
        assert_eq!(array_spec(&[0, 1, 2, 3, 7, 8, 10]), "0-3,7,8,10");
        assert_eq!(array_spec(&[]), "");
    }

    #[test]
    fn chunks_cover_the_grid_once() {
        let m = Manifest {
            shadesim_jobs: JOBS_SCHEMA,
            binary: String::new(),
            binary_fnv: String::new(),
            cwd: String::new(),
            args: Vec::new(),
            header: String::new(),
            inputs: Vec::new(),
            points: 10,
            chunk: 4,
            chunks: 3,
            keys_fnv: String::new(),
        };
        let r: Vec<_> = (0..3).map(|k| m.chunk_range(k)).collect();
        assert_eq!(r, vec![0..4, 4..8, 8..10]);
    }
}
