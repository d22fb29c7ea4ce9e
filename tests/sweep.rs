//! `shadesim sweep`: resumable, byte-identical across thread counts and interruptions.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shadesim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// A grid of 16 timing points on the sphere: long enough to interrupt.
const GRID: [&str; 4] = [
    "--param",
    "lanes=1,2,3,4",
    "--param",
    "fifos.pixel=2,4,8,16",
];

fn sweep(out: &Path, threads: usize) -> std::process::Output {
    bin()
        .args([
            "sweep",
            "--scene",
            "sphere",
            "--hw",
            "hw/parallel4.json",
            "--method",
            "gouraud",
        ])
        .args(GRID)
        .arg("--out")
        .arg(out)
        .args(["--threads", &threads.to_string(), "--json"])
        .output()
        .expect("runs")
}

fn summary(o: &std::process::Output) -> serde_json::Value {
    assert!(
        o.status.success(),
        "sweep failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("summary JSON")
}

fn lines(p: &Path) -> usize {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

#[test]
fn an_interrupted_two_thread_sweep_resumes_to_the_same_bytes_as_one_thread() {
    let d = tmpdir("resume");
    let whole = d.join("whole.jsonl");
    let s = summary(&sweep(&whole, 1));
    assert_eq!(s["points"], 16);
    assert_eq!(s["computed"], 16);
    let reference = std::fs::read(&whole).expect("written");
    assert_eq!(lines(&whole), 17, "a header and 16 points");
    let first: serde_json::Value = serde_json::from_str(
        std::str::from_utf8(&reference)
            .expect("utf8")
            .lines()
            .nth(1)
            .expect("a point"),
    )
    .expect("json");
    assert_eq!(first["params"]["timing.lanes"], 1);
    assert!(first["cycles"].as_u64().expect("cycles") > 0);
    assert!(
        !String::from_utf8_lossy(&reference).contains("host_seconds"),
        "no host times in the compared file"
    );

    // Two threads, killed once a few points are written.
    let part = d.join("part.jsonl");
    let mut child = bin()
        .args([
            "sweep",
            "--scene",
            "sphere",
            "--hw",
            "hw/parallel4.json",
            "--method",
            "gouraud",
        ])
        .args(GRID)
        .arg("--out")
        .arg(&part)
        .args(["--threads", "2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawns");
    let t0 = Instant::now();
    while lines(&part) < 4 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().expect("kill");
    let _ = child.wait();
    let done = lines(&part);
    assert!(
        (4..17).contains(&done),
        "killed half-way: {done} lines written"
    );
    let r = summary(&sweep(&part, 2));
    let resumed = r["resumed"].as_u64().expect("resumed");
    assert!(
        resumed >= 3,
        "points already written are not recomputed ({resumed})"
    );
    assert_eq!(r["computed"].as_u64().expect("computed"), 16 - resumed);
    assert_eq!(
        std::fs::read(&part).expect("written"),
        reference,
        "resumed 2-thread sweep equals the uninterrupted 1-thread sweep byte for byte"
    );
    // Two threads, whole.
    let two = d.join("two.jsonl");
    summary(&sweep(&two, 2));
    assert_eq!(std::fs::read(&two).expect("written"), reference);

    // A torn last line (a crash mid-write) is cut and the point recomputed.
    let torn = d.join("torn.jsonl");
    let text = String::from_utf8(reference.clone()).expect("utf8");
    let keep: Vec<&str> = text.lines().take(6).collect();
    let sixth = text.lines().nth(6).expect("a line");
    std::fs::write(
        &torn,
        format!("{}\n{}", keep.join("\n"), &sixth[..sixth.len() / 2]),
    )
    .expect("write");
    let t = summary(&sweep(&torn, 1));
    assert_eq!(t["resumed"], 5);
    assert_eq!(std::fs::read(&torn).expect("written"), reference);

    // The CSV and the plots are written beside the JSONL.
    let csv = std::fs::read_to_string(d.join("whole.csv")).expect("csv");
    assert!(
        csv.starts_with("timing.lanes,timing.fifos.pixel,cycles,"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 17);
    assert!(d.join("whole.svg").exists() && d.join("whole.png").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_different_sweep_into_the_same_file_is_refused() {
    let d = tmpdir("other");
    let out = d.join("s.jsonl");
    let o = bin()
        .args(["sweep", "--scene", "cube", "--param", "lanes=1,2", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .args(["sweep", "--scene", "cube", "--param", "lanes=1,4", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("different sweep"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_misspelt_field_is_an_error_naming_it() {
    let d = tmpdir("typo");
    let o = bin()
        .args([
            "sweep",
            "--scene",
            "cube",
            "--param",
            "timing.fifos.pixle=2,4",
            "--out",
        ])
        .arg(d.join("t.jsonl"))
        .output()
        .expect("runs");
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("pixle") && e.lines().count() == 1, "{e}");
    assert!(
        !d.join("t.jsonl").exists(),
        "nothing runs before the grid is valid"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_functional_sweep_reports_nmse_and_stays_bit_exact() {
    let d = tmpdir("functional");
    let out = d.join("f.jsonl");
    let o = bin()
        .args([
            "sweep",
            "--scene",
            "icosphere",
            "--size",
            "128x128",
            "--method",
            "phong",
            "--normalize",
            "exact",
            "--param",
            "functional.formats.normal=s1.8,s1.16",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("written");
    let rows: Vec<serde_json::Value> = text
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(rows.len(), 2);
    let n: Vec<f64> = rows
        .iter()
        .map(|r| r["nmse_vs_method_ideal"].as_f64().expect("nmse"))
        .collect();
    assert!(n[0] > n[1], "8 fraction bits err more than 16: {n:?}");
    assert!(rows.iter().all(|r| r["bit_exact"] == true));
    let _ = std::fs::remove_dir_all(&d);
}

/// Scenes and methods as axes: in every key, in the CSV, and byte-identical across threads.
#[test]
fn scenes_and_methods_are_axes_identical_across_thread_counts() {
    let d = tmpdir("axes");
    let run = |out: &Path, threads: &str| {
        bin()
            .args([
                "sweep",
                "--scene",
                "cube,sphere",
                "--size",
                "64x64",
                "--method",
                "gouraud,phong",
                "--param",
                "lanes=1,2",
                "--threads",
                threads,
                "--json",
                "--out",
            ])
            .arg(out)
            .output()
            .expect("runs")
    };
    let (one, two) = (d.join("one.jsonl"), d.join("two.jsonl"));
    assert_eq!(summary(&run(&one, "1"))["points"], 8);
    summary(&run(&two, "2"));
    let text = std::fs::read_to_string(&one).expect("written");
    assert_eq!(text.as_bytes(), std::fs::read(&two).expect("written"));
    let head: serde_json::Value =
        serde_json::from_str(text.lines().next().expect("header")).expect("json");
    assert_eq!(head["scene"], serde_json::json!(["cube", "sphere"]));
    assert_eq!(
        head["method"],
        serde_json::json!(["gouraud", "phong+znorm"])
    );
    let rows: Vec<serde_json::Value> = text
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    // Scene outermost, then method, then the parameters.
    assert_eq!(rows[0]["params"]["scene"], "cube");
    assert_eq!(rows[0]["params"]["method"], "gouraud");
    assert_eq!(rows[2]["params"]["method"], "phong+znorm");
    assert_eq!(rows[4]["params"]["scene"], "sphere");
    // Several methods change pixels: each point is compared with the reference.
    assert!(rows.iter().all(|r| r["bit_exact"] == true));
    assert_ne!(rows[0]["cycles"], rows[4]["cycles"], "the scenes differ");
    let csv = std::fs::read_to_string(d.join("one.csv")).expect("csv");
    assert!(
        csv.starts_with("scene,method,timing.lanes,cycles,"),
        "{csv}"
    );
    // A scene named twice is refused before anything runs.
    let o = bin()
        .args([
            "sweep",
            "--scene",
            "cube,cube",
            "--param",
            "lanes=1",
            "--out",
        ])
        .arg(d.join("dup.jsonl"))
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cube twice"));
    assert!(!d.join("dup.jsonl").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A chunk refuses to run when an input or the binary changed after `--emit-jobs`.
#[test]
fn a_chunk_refuses_a_changed_input_or_binary() {
    let d = tmpdir("jobs-hash");
    let hw = d.join("dev.json");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("hw/parallel4.json"),
        &hw,
    )
    .expect("copy");
    // A copy of the binary, so that it can be changed.
    let exe = d.join("shadesim");
    std::fs::copy(env!("CARGO_BIN_EXE_shadesim"), &exe).expect("copy binary");
    let jobs = d.join("jobs");
    let emit = Command::new(&exe)
        .args([
            "sweep",
            "--scene",
            "cube",
            "--size",
            "32x32",
            "--param",
            "lanes=1,2,3",
        ])
        .arg("--hw")
        .arg(&hw)
        .arg("--emit-jobs")
        .arg(&jobs)
        .args(["--chunk", "2"])
        .output()
        .expect("runs");
    assert!(
        emit.status.success(),
        "{}",
        String::from_utf8_lossy(&emit.stderr)
    );
    let chunk = |k: &str| {
        Command::new(&exe)
            .args(["sweep", "--run-chunk"])
            .arg(&jobs)
            .arg(k)
            .output()
            .expect("runs")
    };
    let o = chunk("0");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bad = chunk("2");
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("chunk 2 does not exist"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );

    // The device file edited (same meaning, other bytes).
    let text = std::fs::read_to_string(&hw).expect("read");
    std::fs::write(&hw, format!("{text}\n")).expect("edit");
    let o = chunk("1");
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("input hw") && e.contains("changed since the jobs were emitted"),
        "{e}"
    );
    std::fs::write(&hw, text).expect("restore");
    assert!(chunk("1").status.success());

    // The binary changed (one byte appended: it still runs).
    use std::io::Write;
    std::fs::OpenOptions::new()
        .append(true)
        .open(&exe)
        .and_then(|mut f| f.write_all(b"\0"))
        .expect("append");
    std::fs::remove_file(jobs.join("chunks/chunk-1.jsonl")).expect("remove");
    let o = chunk("1");
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("the shadesim binary"), "{e}");
    assert!(!jobs.join("chunks/chunk-1.jsonl").exists());
    // Emitting other jobs into the same directory is refused.
    let o = Command::new(env!("CARGO_BIN_EXE_shadesim"))
        .args([
            "sweep",
            "--scene",
            "cube",
            "--param",
            "lanes=1",
            "--emit-jobs",
        ])
        .arg(&jobs)
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("jobs of another sweep"));
    let _ = std::fs::remove_dir_all(&d);
}
