//! `shadesim throughput` as a subprocess: the `--model device` JSON's field set and sanity,
//! its defaults being `simulate`'s, the `--model reference` JSON unchanged, and a bad `--hw`
//! failing with exit 2 and one line naming the file (docs/performance.md).

use std::collections::BTreeSet;
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_shadesim");

fn shadesim(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("spawn the binary")
}

/// Runs to exit 0 and parses stdout as JSON.
fn json(args: &[&str]) -> Value {
    let out = shadesim(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: stderr {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object()
        .expect("a JSON object")
        .keys()
        .cloned()
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number: {x}"))
}

const DEVICE_ARGS: [&str; 10] = [
    "throughput",
    "--model",
    "device",
    "--scene",
    "teapot",
    "--size",
    "64x64",
    "--repeat",
    "1",
    "--json",
];

#[test]
fn device_json_fields_and_sanity() {
    let j = json(&DEVICE_ARGS);
    assert_eq!(
        keys(&j),
        set(&[
            "scene",
            "model",
            "device",
            "method",
            "width",
            "height",
            "repeat",
            "cycles",
            "fragments",
            "ff_identical",
            "reference",
            "device_no_ff",
            "device_ff",
            "ratio",
            "threads",
            "cores",
            "cpu_model",
        ])
    );
    let spread = set(&["median", "min", "max"]);
    assert_eq!(
        keys(&j["reference"]),
        set(&["fragments", "seconds", "mfrag_per_s"])
    );
    for k in ["seconds", "mfrag_per_s"] {
        assert_eq!(keys(&j["reference"][k]), spread, "reference.{k}");
    }
    let dev_keys = [
        "seconds",
        "loop_seconds",
        "mcycles_per_s",
        "mcycles_per_s_loop",
        "mfrag_per_s",
        "mfrag_per_s_loop",
    ];
    for v in ["device_no_ff", "device_ff"] {
        let mut want = set(&dev_keys);
        want.insert("fast_forward".into());
        want.insert("cycles_skipped".into());
        assert_eq!(keys(&j[v]), want, "{v}");
        for k in dev_keys {
            assert_eq!(keys(&j[v][k]), spread, "{v}.{k}");
            for s in ["median", "min", "max"] {
                let x = num(&j, &[v, k, s]);
                assert!(x.is_finite() && x > 0.0, "{v}.{k}.{s} = {x}");
            }
            // One round: the three are the same figure.
            assert_eq!(num(&j, &[v, k, "min"]), num(&j, &[v, k, "max"]), "{v}.{k}");
        }
        // The loop is part of the end-to-end run.
        assert!(num(&j, &[v, "loop_seconds", "median"]) <= num(&j, &[v, "seconds", "median"]));
    }
    assert_eq!(j["device_no_ff"]["fast_forward"], false);
    assert_eq!(j["device_no_ff"]["cycles_skipped"], 0);
    assert_eq!(j["device_ff"]["fast_forward"], true);
    assert_eq!(
        keys(&j["ratio"]),
        set(&["no_ff", "no_ff_loop", "ff", "ff_loop"])
    );
    for k in ["no_ff", "no_ff_loop", "ff", "ff_loop"] {
        let x = num(&j, &["ratio", k]);
        assert!(x.is_finite() && x > 0.0, "ratio.{k} = {x}");
    }
    assert!(num(&j, &["cycles"]) > 0.0);
    assert!(num(&j, &["fragments"]) > 0.0);
    assert_eq!(j["fragments"], j["reference"]["fragments"]);
    assert!(num(&j, &["device_ff", "cycles_skipped"]) < num(&j, &["cycles"]));
    assert_eq!(j["ff_identical"], true);
    assert_eq!(j["model"], "device");
    assert_eq!(j["threads"], 1);
    assert!(num(&j, &["cores"]) >= 1.0);
    assert!(!j["cpu_model"].as_str().expect("a string").is_empty());
    assert_eq!(
        (j["width"].clone(), j["height"].clone()),
        (64.into(), 64.into())
    );
    // The end-to-end cycle rate is the cycle count over the end-to-end seconds.
    let cyc = num(&j, &["cycles"]);
    let secs = num(&j, &["device_no_ff", "seconds", "median"]);
    let rate = num(&j, &["device_no_ff", "mcycles_per_s", "median"]);
    assert!((rate - cyc / secs / 1e6).abs() <= 1e-9 * rate.max(1.0));
}

#[test]
fn device_defaults_are_simulates() {
    // No method or device given: what `simulate` runs with no arguments (same scene and size).
    let t = json(&DEVICE_ARGS);
    let s = json(&["simulate", "--scene", "teapot", "--size", "64x64", "--json"]);
    assert_eq!(t["method"], s["method"]);
    assert_eq!(t["method"], "adaptive+znorm");
    assert_eq!(t["device"], s["device"]);
    assert_eq!(t["cycles"], s["cycles"]);
    assert_eq!(t["fragments"], s["pixels"]);
    assert_eq!(t["device_ff"]["cycles_skipped"], s["cycles_skipped"]);
}

#[test]
fn reference_json_unchanged() {
    let j = json(&[
        "throughput",
        "--scene",
        "teapot",
        "--size",
        "64x64",
        "--repeat",
        "1",
        "--json",
    ]);
    assert_eq!(
        keys(&j),
        set(&[
            "scene",
            "model",
            "method",
            "width",
            "height",
            "repeat",
            "fragments",
            "seconds_median",
            "seconds_min",
            "seconds_max",
            "mfrag_per_s_median",
            "mfrag_per_s_min",
            "mfrag_per_s_max",
            "threads",
            "cores",
        ])
    );
    assert_eq!(j["model"], "reference");
    // The reference model's default method is unchanged.
    assert_eq!(j["method"], "phong");
}

#[test]
fn bad_hw_fails_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("shadesim-tput-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("missing-device.json");
    let broken = dir.join("broken-device.json");
    std::fs::write(&broken, "{ \"name\": ").unwrap();
    for p in [&missing, &broken] {
        let ps = p.to_str().unwrap();
        let out = shadesim(&[
            "throughput",
            "--model",
            "device",
            "--hw",
            ps,
            "--scene",
            "cube",
            "--size",
            "16x16",
            "--repeat",
            "1",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{ps}: stderr {err}");
        assert!(out.stdout.is_empty(), "{ps}: printed a result");
        assert_eq!(err.trim_end().lines().count(), 1, "{ps}: {err}");
        assert!(err.starts_with("error: "), "{ps}: {err}");
        assert!(
            err.contains(ps),
            "{ps}: the message does not name the file: {err}"
        );
        assert!(!err.contains("panicked"), "{ps}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
