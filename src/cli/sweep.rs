//! `shadesim sweep`: a grid of scenes, methods and device parameters over all cores, resumable;
//! or cut into chunks for Slurm / GNU parallel and merged (docs/sweep.md).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, ValueEnum};

use shadesim::bench::jobs::{self, hex, Input, Manifest, JOBS_SCHEMA};
use shadesim::bench::sweep::{self, SweepPlan};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

use super::common::load_scene_spec;

/// Arguments of `sweep`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Scenes, comma-separated (built-in names, scene .json files or meshes); several make the
    /// scene axis, the outermost loop.
    #[arg(long, default_value = "teapot", value_name = "SCENE[,SCENE…]")]
    scene: String,
    /// Image size WxH, overriding every scene's resolution.
    #[arg(long, value_name = "WxH")]
    size: Option<String>,
    /// Base device file (default: the built-in hw/midline4.json).
    #[arg(long)]
    hw: Option<PathBuf>,
    /// PATH=v1,v2,…: a dotted field of the device file and its values (repeatable; the first is
    /// the outermost loop after scene and method). Bare `lanes` means `timing.lanes`.
    #[arg(long, required_unless_present_any = ["run_chunk", "merge"])]
    param: Vec<String>,
    /// Shading methods, comma-separated; several make the method axis (inside the scene axis).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "adaptive")]
    method: Vec<Method>,
    /// How Phong pixels are normalised.
    #[arg(long, value_enum, default_value_t = Normalize::Znorm)]
    normalize: Normalize,
    /// Classifier of the adaptive method.
    #[arg(long, value_enum, default_value_t = ClassifierKind::Thesis)]
    classifier: ClassifierKind,
    /// Results, one JSON line per point; an existing file is resumed (default sweep.jsonl;
    /// with --merge, DIR/sweep.jsonl).
    #[arg(long)]
    out: Option<PathBuf>,
    /// CSV of the results (default: the --out path with .csv).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Plot (default: the --out path with .svg; a PNG is written beside it).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Instead of running: write the job manifest, a Slurm array script and a GNU parallel job
    /// list into DIR (docs/sweep.md, "Cluster sweeps").
    #[arg(long, value_name = "DIR", conflicts_with_all = ["run_chunk", "merge", "out", "csv", "plot", "threads"])]
    emit_jobs: Option<PathBuf>,
    /// Grid points per chunk, with --emit-jobs (default 16).
    #[arg(long, value_name = "N", requires = "emit_jobs")]
    chunk: Option<usize>,
    /// Run chunk K of the jobs in DIR (its sweep is the manifest's).
    #[arg(long, num_args = 2, value_names = ["DIR", "K"],
          conflicts_with_all = ["merge", "param", "hw", "scene", "size", "method", "normalize", "classifier", "out", "csv", "plot"])]
    run_chunk: Option<Vec<String>>,
    /// Merge the chunks' results in DIR into one JSONL, CSV and plot; simulates nothing.
    #[arg(long, value_name = "DIR",
          conflicts_with_all = ["param", "hw", "scene", "size", "method", "normalize", "classifier", "threads"])]
    merge: Option<PathBuf>,
}

/// A manifest's arguments, parsed again by the chunk that runs them.
#[derive(Parser, Debug)]
#[command(name = "sweep", no_binary_name = true)]
struct JobArgs {
    #[command(flatten)]
    a: SweepArgs,
}

/// Runs `sweep`.
pub fn run(a: &SweepArgs) -> Result<i32> {
    if let Some(dir) = &a.emit_jobs {
        return emit_jobs(a, dir);
    }
    if let Some(rc) = &a.run_chunk {
        return run_chunk(a, Path::new(&rc[0]), &rc[1]);
    }
    if let Some(dir) = &a.merge {
        return merge(a, dir);
    }
    let (plan, _) = build_plan(a, None)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("sweep.jsonl"));
    let pb = super::bench::bar(0, "sweep");
    let summary = sweep::run_sweep(&plan, &out, threads(a), &|done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    pb.finish_and_clear();
    let (csv, files) = write_tables(a, &plan, &out)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "sweep: {} points ({} already done, {} computed) on {} threads in {:.2} s",
            summary.points,
            summary.resumed,
            summary.computed,
            summary.threads,
            summary.wall_seconds
        );
        println!(
            "results {} (host times in {}); CSV {}; plot {}",
            summary.jsonl,
            summary.host_file,
            csv.display(),
            files.join(", ")
        );
    }
    Ok(0)
}

fn threads(a: &SweepArgs) -> usize {
    a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}

/// The CSV and the plot of a finished JSONL, beside it unless named.
fn write_tables(a: &SweepArgs, plan: &SweepPlan, out: &Path) -> Result<(PathBuf, Vec<String>)> {
    let rows = sweep::read_results(out)?;
    let csv = a.csv.clone().unwrap_or_else(|| out.with_extension("csv"));
    shadesim::util::write_atomic(&csv, sweep::to_csv(plan, &rows).as_bytes())
        .with_context(|| format!("cannot write {}", csv.display()))?;
    let plot = a.plot.clone().unwrap_or_else(|| out.with_extension("svg"));
    let files = shadesim::bench::write_figure(&sweep::sweep_figure(plan, &rows), &plot)?;
    Ok((csv, files))
}

fn value_name<T: ValueEnum>(v: &T) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// Builds the plan; relative file names are read under `cwd` when given (a chunk running
/// elsewhere) but keep the name as given, so that the header is a local sweep's. Returns the
/// inputs with their hashes too.
fn build_plan(a: &SweepArgs, cwd: Option<&Path>) -> Result<(SweepPlan, Vec<Input>)> {
    let at = |p: &Path| match cwd {
        Some(c) if p.is_relative() => c.join(p),
        _ => p.to_path_buf(),
    };
    let absolute = |p: &Path| {
        let p = at(p);
        std::fs::canonicalize(&p).unwrap_or(p).display().to_string()
    };
    let mut inputs = Vec::new();
    let (base, base_name) = match &a.hw {
        Some(p) => {
            let file = at(p);
            // Validate the base file first so that its own errors name it.
            shadesim::hw::DeviceFile::load(&file)?;
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not JSON", file.display()))?;
            inputs.push(Input {
                what: "hw".into(),
                name: p.display().to_string(),
                path: Some(absolute(p)),
                fnv: hex(shadesim::util::fnv1a64(text.as_bytes())),
            });
            (v, p.display().to_string())
        }
        None => {
            let v = serde_json::to_value(shadesim::hw::DeviceFile::builtin_default())?;
            let name = "hw/midline4.json (built in)".to_string();
            inputs.push(Input {
                what: "hw".into(),
                name: name.clone(),
                path: None,
                fnv: hex(shadesim::util::fnv1a64(v.to_string().as_bytes())),
            });
            (v, name)
        }
    };
    let builtin = shadesim::scene::file::builtin_names();
    let mut scenes = Vec::new();
    for name in a.scene.split(',').map(str::trim) {
        if name.is_empty() {
            bail!("--scene {}: an empty scene name", a.scene);
        }
        let is_builtin = builtin.iter().any(|(n, _)| *n == name);
        let spec = if is_builtin {
            name.to_string()
        } else {
            at(Path::new(name)).display().to_string()
        };
        let scene = load_scene_spec(&spec, a.size.as_deref())?;
        inputs.push(Input {
            what: "scene".into(),
            name: name.to_string(),
            path: (!is_builtin).then(|| absolute(Path::new(name))),
            fnv: hex(shadesim::util::fnv1a64(format!("{scene:?}").as_bytes())),
        });
        scenes.push((name.to_string(), scene));
    }
    let params = a
        .param
        .iter()
        .map(|p| sweep::parse_param(p))
        .collect::<Result<Vec<_>, _>>()?;
    let cfgs = a
        .method
        .iter()
        .map(|&method| ShadeConfig {
            method,
            normalize: a.normalize,
            classifier: a.classifier,
        })
        .collect();
    let plan = SweepPlan {
        base,
        base_name,
        scenes,
        cfgs,
        params,
    };
    Ok((plan, inputs))
}

/// The sweep's own arguments, as the manifest records them.
fn job_args(a: &SweepArgs) -> Vec<String> {
    let mut v = vec!["--scene".to_string(), a.scene.clone()];
    if let Some(s) = &a.size {
        v.extend(["--size".to_string(), s.clone()]);
    }
    if let Some(h) = &a.hw {
        v.extend(["--hw".to_string(), h.display().to_string()]);
    }
    let methods: Vec<String> = a.method.iter().map(value_name).collect();
    v.extend(["--method".to_string(), methods.join(",")]);
    v.extend(["--normalize".to_string(), value_name(&a.normalize)]);
    v.extend(["--classifier".to_string(), value_name(&a.classifier)]);
    for p in &a.param {
        v.extend(["--param".to_string(), p.clone()]);
    }
    v
}

/// This binary and the FNV-1a of its bytes.
fn binary() -> Result<(PathBuf, String)> {
    let exe = std::env::current_exe().context("cannot find the shadesim binary's path")?;
    let bytes = std::fs::read(&exe).with_context(|| format!("cannot read {}", exe.display()))?;
    Ok((exe, hex(shadesim::util::fnv1a64(&bytes))))
}

/// A path the job scripts can hold unquoted in `#SBATCH` lines and a shell command.
fn script_safe(p: &Path, what: &str) -> Result<String> {
    let s = p.display().to_string();
    if s.chars()
        .any(|c| c.is_whitespace() || "'\"\\$`;&|<>()*?[]#~!{}".contains(c))
    {
        bail!("{s}: the {what} path holds a space or shell character, which the Slurm script cannot carry; choose a plain path");
    }
    Ok(s)
}

fn emit_jobs(a: &SweepArgs, dir: &Path) -> Result<i32> {
    let chunk = a.chunk.unwrap_or(16);
    if chunk == 0 {
        bail!("--chunk 0: a chunk holds at least one point");
    }
    let (plan, inputs) = build_plan(a, None)?;
    let g = sweep::grid(&plan)?;
    let points = g.keys.len();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir =
        std::fs::canonicalize(dir).with_context(|| format!("cannot resolve {}", dir.display()))?;
    let (exe, binary_fnv) = binary()?;
    let d = script_safe(&dir, "--emit-jobs")?;
    let bin = script_safe(&exe, "shadesim binary")?;
    let cwd = std::env::current_dir().context("cannot read the working directory")?;
    let m = Manifest {
        shadesim_jobs: JOBS_SCHEMA,
        binary: bin.clone(),
        binary_fnv,
        cwd: cwd.display().to_string(),
        args: job_args(a),
        header: sweep::header(&plan),
        inputs,
        points,
        chunk,
        chunks: points.div_ceil(chunk),
        keys_fnv: jobs::keys_fnv(&g.keys),
    };
    let text = m.to_text();
    let mpath = jobs::manifest_file(&dir);
    if let Ok(old) = std::fs::read_to_string(&mpath) {
        if old != text {
            bail!(
                "{}: it holds the jobs of another sweep (or of another shadesim build); delete {d} or choose another --emit-jobs directory",
                mpath.display()
            );
        }
    }
    for sub in ["chunks", "logs"] {
        let p = dir.join(sub);
        std::fs::create_dir_all(&p).with_context(|| format!("cannot create {}", p.display()))?;
    }
    let write = |name: &str, body: &str, exec: bool| -> Result<()> {
        let p = dir.join(name);
        shadesim::util::write_atomic(&p, body.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
        #[cfg(unix)]
        if exec {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
                .with_context(|| format!("cannot make {} executable", p.display()))?;
        }
        #[cfg(not(unix))]
        let _ = exec;
        Ok(())
    };
    write("manifest.json", &text, false)?;
    let last = m.chunks - 1;
    let (n, c, k) = (m.points, m.chunks, m.chunk);
    write(
        "sweep.sbatch",
        &format!(
            r#"#!/bin/bash
# shadesim sweep, {n} points in {c} chunks of {k}: array task K runs chunk K.
# Written by `shadesim sweep --emit-jobs`. Submit with {d}/submit.sh (this array, then
# merge.sbatch after it), or alone: sbatch {d}/sweep.sbatch; rerun chunks with
# sbatch --array=3,17 {d}/sweep.sbatch. A chunk refuses to run if the binary or an input
# changed since the jobs were emitted.
#
# {d} and {bin} must be on a file system every node sees.
# Resources: one single-threaded chunk per task. Edit these lines, or override them at
# submission (sbatch --partition=long --time=4:00:00 …); --cpus-per-task=N gives each chunk
# N threads.
#SBATCH --job-name=shadesim-sweep
#SBATCH --array=0-{last}
#SBATCH --output={d}/logs/chunk-%a.out
#SBATCH --error={d}/logs/chunk-%a.err
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=01:00:00
set -euo pipefail
exec {bin} sweep --run-chunk {d} "$SLURM_ARRAY_TASK_ID" --threads "${{SLURM_CPUS_PER_TASK:-1}}"
"#
        ),
        false,
    )?;
    write(
        "merge.sbatch",
        &format!(
            r#"#!/bin/bash
# shadesim sweep: merges the {c} chunks into {d}/sweep.jsonl (+ .csv, .svg, .png).
# Submitted by {d}/submit.sh with --dependency=afterok on the array: it runs only when every
# task succeeded. It simulates nothing.
#SBATCH --job-name=shadesim-merge
#SBATCH --output={d}/logs/merge.out
#SBATCH --error={d}/logs/merge.err
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:30:00
set -euo pipefail
exec {bin} sweep --merge {d}
"#
        ),
        false,
    )?;
    write(
        "submit.sh",
        &format!(
            r#"#!/bin/bash
# Submits the array of {d}/sweep.sbatch, then the merge job after it (afterok: it runs when
# every task succeeded, and is cancelled if one failed). Extra arguments go to the array's
# sbatch, e.g. --array=3,17 to rerun chunks, or --partition=…
set -euo pipefail
array=$(sbatch --parsable "$@" {d}/sweep.sbatch)
array=${{array%%;*}}
merge=$(sbatch --parsable --dependency=afterok:"$array" --kill-on-invalid-dep=yes {d}/merge.sbatch)
merge=${{merge%%;*}}
echo "array job $array, merge job $merge"
"#
        ),
        true,
    )?;
    let mut list = String::new();
    for k in 0..m.chunks {
        list.push_str(&format!(
            "{bin} sweep --run-chunk {d} {k} --threads 1 > {d}/logs/chunk-{k}.out 2> {d}/logs/chunk-{k}.err\n"
        ));
    }
    write("jobs.txt", &list, false)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&m)?);
    } else {
        println!(
            "jobs: {n} points in {c} chunks of {k} in {d}\n  Slurm: {d}/submit.sh   (or sbatch {d}/sweep.sbatch, then shadesim sweep --merge {d})\n  GNU parallel: parallel -j J --sshloginfile FILE < {d}/jobs.txt, then shadesim sweep --merge {d}"
        );
    }
    Ok(0)
}

/// Loads the manifest and rebuilds its sweep; checks the binary too when `check_binary`.
fn load_jobs(dir: &Path, check_binary: bool) -> Result<(Manifest, u64, SweepPlan, sweep::Grid)> {
    let (m, mfnv) = Manifest::load(dir)?;
    let mpath = jobs::manifest_file(dir);
    let ja = JobArgs::try_parse_from(&m.args).map_err(|e| {
        let first = e.to_string();
        let first = first.lines().next().unwrap_or("").to_string();
        anyhow::anyhow!("{}: its arguments do not parse ({first})", mpath.display())
    })?;
    let binary_fnv = if check_binary {
        Some(binary()?.1)
    } else {
        None
    };
    let (plan, inputs) = build_plan(&ja.a, Some(Path::new(&m.cwd)))
        .with_context(|| format!("{}: cannot rebuild its sweep", mpath.display()))?;
    let g = sweep::grid(&plan)?;
    m.check(
        dir,
        binary_fnv.as_deref(),
        &inputs,
        &sweep::header(&plan),
        &g.keys,
    )?;
    Ok((m, mfnv, plan, g))
}

/// A test's stand-in for a node dying half-way: `SHADESIM_SWEEP_KILL_CHUNK=K:N` kills this
/// process (SIGKILL, no clean-up) once chunk K has N points written.
fn kill_point(k: usize) -> Option<usize> {
    let v = std::env::var("SHADESIM_SWEEP_KILL_CHUNK").ok()?;
    let (c, n) = v.split_once(':')?;
    (c.trim().parse::<usize>().ok()? == k).then_some(())?;
    n.trim().parse().ok()
}

fn die() {
    #[cfg(unix)]
    // SAFETY: kill(2) on our own pid has no memory effects; the process ends here.
    unsafe {
        libc::kill(libc::getpid(), libc::SIGKILL);
    }
    std::process::exit(137);
}

fn run_chunk(a: &SweepArgs, dir: &Path, k: &str) -> Result<i32> {
    let k: usize = k.trim().parse().map_err(|_| {
        anyhow::anyhow!(
            "--run-chunk {} {k}: K is a chunk number (0, 1, …)",
            dir.display()
        )
    })?;
    let (m, mfnv, plan, g) = load_jobs(dir, true)?;
    let kill_at = kill_point(k);
    let s = jobs::run_chunk(
        &plan,
        &g,
        dir,
        &m,
        mfnv,
        k,
        threads(a),
        &|done, _| {
            if kill_at.is_some_and(|n| done >= n && done > 0) {
                die();
            }
        },
        &|note| eprintln!("warning: {note}"),
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else if s.already_done {
        println!("chunk {k}: already done ({})", s.file);
    } else if let Some(r) = &s.run {
        println!(
            "chunk {k}: {} points ({} already done, {} computed) on {} threads in {:.2} s; results {}",
            r.points, r.resumed, r.computed, r.threads, r.wall_seconds, s.file
        );
    }
    Ok(0)
}

fn merge(a: &SweepArgs, dir: &Path) -> Result<i32> {
    let (m, mfnv, plan, g) = load_jobs(dir, false)?;
    let out = a.out.clone().unwrap_or_else(|| dir.join("sweep.jsonl"));
    let s = jobs::merge(dir, &m, mfnv, &g.keys, &out)?;
    let (csv, files) = write_tables(a, &plan, &out)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        println!(
            "merge: {} points from {} chunks; results {}; CSV {}; plot {}",
            s.points,
            s.chunks,
            s.jsonl,
            csv.display(),
            files.join(", ")
        );
    }
    Ok(0)
}
