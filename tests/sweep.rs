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
