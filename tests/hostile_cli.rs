//! The built binary on hostile inputs, as a subprocess (docs/stress.md, "Hostile files"): every
//! invalid model, truncations and bit-flips of the valid models, malformed scene files, absurd
//! options and bad device files. Each run must end within a time limit, under a 3 GiB
//! address-space limit (a file that claims 4 GB must not get it), with exit code 0 (and an
//! image) or 2 with one stderr line naming the file, never a panic, and never a partial output.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_shadesim");
const TIMEOUT: Duration = Duration::from_secs(60);
const MEM_LIMIT_KB: u64 = 3 << 20;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-hostile-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Exit code (None: killed by a signal), stderr, wall time.
fn run(args: &[&str]) -> (Option<i32>, String, Duration) {
    let t0 = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEM_LIMIT_KB}; exec \"$0\" \"$@\""))
        .arg(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn the binary");
    let mut err = String::new();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = stderr.read_to_end(&mut s);
        s
    });
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    err.push_str(&String::from_utf8_lossy(&reader.join().unwrap()));
    let code = status.and_then(|s| s.code());
    assert!(status.is_some(), "{args:?} hung for more than {TIMEOUT:?}");
    (code, err, t0.elapsed())
}

/// Renders `scene` to a fresh output path and checks the outcome; returns the exit code.
fn render_checked(scene: &Path, extra: &[&str], out_dir: &Path, allow_success: bool) -> i32 {
    let out = out_dir.join(format!(
        "{}.png",
        scene.file_name().unwrap().to_string_lossy()
    ));
    let _ = std::fs::remove_file(&out);
    let mut args = vec![
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (code, err, _) = run(&args);
    check_outcome(
        &args,
        code,
        &err,
        &scene.display().to_string(),
        allow_success,
    );
    if code == Some(0) {
        assert!(out.exists(), "{args:?}: exit 0 but no image");
        let _ = std::fs::remove_file(&out);
    } else {
        assert!(
            !out.exists(),
            "{args:?}: failed but left {} behind",
            out.display()
        );
    }
    code.unwrap_or(-1)
}

fn check_outcome(args: &[&str], code: Option<i32>, err: &str, names: &str, allow_success: bool) {
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    match code {
        Some(0) if allow_success => {}
        Some(2) => {
            let lines: Vec<&str> = err.lines().filter(|l| !l.starts_with("warning: ")).collect();
            assert_eq!(lines.len(), 1, "{args:?}: expected one error line, got {err:?}");
            assert!(lines[0].starts_with("error: "), "{args:?}: {err:?}");
            // `names` lists the acceptable names, separated by '|' (a path also matches by its
            // file name).
            let named = names.split('|').any(|n| {
                let file = Path::new(n).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
                lines[0].contains(n) || (!file.is_empty() && lines[0].contains(&file))
            });
            assert!(named, "{args:?}: the error does not name {names}: {err:?}");
        }
        other => panic!("{args:?}: exit {other:?} (killed by a signal, e.g. an allocation over the limit, when None): {err}"),
    }
}

#[test]
fn every_invalid_model_is_refused_with_one_line() {
    let dir = tmp_dir("invalid");
    let mut n = 0;
    for e in std::fs::read_dir(data("models/invalid")).unwrap() {
        let p = e.unwrap().path();
        assert_eq!(render_checked(&p, &["--size", "32x32"], &dir, false), 2);
        n += 1;
    }
    assert!(n >= 6, "only {n} invalid models found");
    let _ = std::fs::remove_dir_all(&dir);
}

const VALID: [&str; 10] = [
    "RotatingCube.3DS",
    "Wuson.ply",
    "WusonOBJ.obj",
    "box.obj",
    "cube.ply",
    "cube_binary.ply",
    "cubes_with_alpha.3DS",
    "fels.3ds",
    "spider.obj",
    "test1.3ds",
];

/// SplitMix64, seeded: the same corruptions on every run.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[test]
fn truncated_and_bit_flipped_models_never_panic() {
    let dir = tmp_dir("corrupt");
    let mut jobs = Vec::new();
    for (mi, name) in VALID.iter().enumerate() {
        let bytes = std::fs::read(data(&format!("models/{name}"))).unwrap();
        let ext = Path::new(name)
            .extension()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let len = bytes.len();
        for (k, cut) in [0, 1, 7, 64, len / 3, len / 2, len - 1]
            .into_iter()
            .enumerate()
        {
            let p = dir.join(format!("trunc{k}_{mi}.{ext}"));
            std::fs::write(&p, &bytes[..cut.min(len)]).unwrap();
            jobs.push(p);
        }
        for k in 0..6u64 {
            let mut b = bytes.clone();
            let r = mix(mi as u64 * 100 + k);
            for j in 0..(1 + k * 3) {
                let pos = (mix(r + j) % len as u64) as usize;
                b[pos] ^= 1 << (mix(r ^ j) % 8);
            }
            let p = dir.join(format!("flip{k}_{mi}.{ext}"));
            std::fs::write(&p, &b).unwrap();
            jobs.push(p);
        }
    }
    let outd = dir.join("out");
    std::fs::create_dir_all(&outd).unwrap();
    let half = jobs.len() / 2;
    let (a, b) = jobs.split_at(half);
    let (a, b) = (a.to_vec(), b.to_vec());
    let (o1, o2) = (outd.clone(), outd.clone());
    let t1 = std::thread::spawn(move || {
        a.iter()
            .map(|p| render_checked(p, &["--size", "32x32"], &o1, true))
            .collect::<Vec<_>>()
    });
    let t2 = std::thread::spawn(move || {
        b.iter()
            .map(|p| render_checked(p, &["--size", "32x32"], &o2, true))
            .collect::<Vec<_>>()
    });
    let codes: Vec<i32> = t1
        .join()
        .unwrap()
        .into_iter()
        .chain(t2.join().unwrap())
        .collect();
    let refused = codes.iter().filter(|&&c| c == 2).count();
    eprintln!(
        "{} corrupted models: {refused} refused, {} rendered",
        codes.len(),
        codes.len() - refused
    );
    assert!(refused > 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_scene_files_are_refused_with_one_line() {
    let dir = tmp_dir("scenes");
    let cases: [(&str, &[u8]); 13] = [
        ("newline_in_key", br#"{"object": {"primit\nive": "torus"}}"#),
        (
            "unknown_field",
            br#"{"object": {"primitive": "uv_sphere"}, "bogus": 1}"#,
        ),
        (
            "nan",
            br#"{"object": {"primitive": "uv_sphere"}, "light": [NaN, 0, 1]}"#,
        ),
        (
            "huge_translate",
            br#"{"object": {"primitive": "uv_sphere"}, "transform": {"translate": [1e308, 0, 0]}}"#,
        ),
        (
            "huge_eye",
            br#"{"object": {"primitive": "uv_sphere"}, "camera": {"eye": [1e308, 1e308, 1e308]}}"#,
        ),
        (
            "overflowing_number",
            br#"{"object": {"primitive": "uv_sphere"}, "light": [1e999, 0, 1]}"#,
        ),
        (
            "resolution_0",
            br#"{"object": {"primitive": "uv_sphere"}, "resolution": [0, 0]}"#,
        ),
        (
            "resolution_huge",
            br#"{"object": {"primitive": "uv_sphere"}, "resolution": [100000, 100000]}"#,
        ),
        (
            "n_0",
            br#"{"object": {"primitive": "uv_sphere"}, "material": {"n": 0}}"#,
        ),
        (
            "negative_ks",
            br#"{"object": {"primitive": "uv_sphere"}, "material": {"ks": -0.5}}"#,
        ),
        (
            "non_utf8",
            b"{\"object\": {\"primitive\": \"uv_sphere\"}, \"name\": \"\xff\xfe\"}",
        ),
        (
            "huge_level",
            br#"{"object": {"primitive": "teapot", "level": 100000}}"#,
        ),
        (
            "missing_mesh",
            br#"{"object": {"mesh": "no_such_file.obj"}}"#,
        ),
    ];
    for (name, text) in cases {
        let p = dir.join(format!("{name}.json"));
        std::fs::write(&p, text).unwrap();
        let out = dir.join(format!("{name}.png"));
        let args = [
            "render",
            "--scene",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        let (code, err, _) = run(&args);
        // A missing mesh is named itself; every other error names the scene file.
        let names = format!("{}|no_such_file.obj", p.display());
        check_outcome(&args, code, &err, &names, false);
        assert!(!out.exists(), "{name}: left {} behind", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn absurd_options_and_bad_device_files_are_refused() {
    let dir = tmp_dir("options");
    let out = dir.join("o.png");
    let o = out.to_str().unwrap();
    for size in [
        "--size=100000x100000",
        "--size=0x5",
        "--size=16384x16384",
        "--size=abc",
        "--size=-3x4",
    ] {
        let args = ["render", size, "--out", o];
        let (code, err, _) = run(&args);
        check_outcome(&args, code, &err, "--size", false);
        assert!(!out.exists());
    }
    let missing = dir.join("missing.json");
    let args = [
        "render",
        "--hw",
        missing.to_str().unwrap(),
        "--size",
        "16x16",
        "--out",
        o,
    ];
    let (code, err, _) = run(&args);
    check_outcome(&args, code, &err, missing.to_str().unwrap(), false);
    assert!(!out.exists());
    let good =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("hw/midline4.json"))
            .unwrap();
    let typo = dir.join("typo.json");
    std::fs::write(&typo, good.replace("subpixel_bits", "subpixel_bitz")).unwrap();
    for cmd in [
        vec!["render", "--size", "16x16", "--out", o],
        vec!["stress", "--case", "pow_n"],
    ] {
        let mut args = cmd.clone();
        args.extend(["--hw", typo.to_str().unwrap()]);
        let (code, err, _) = run(&args);
        check_outcome(&args, code, &err, typo.to_str().unwrap(), false);
        assert!(err.contains("subpixel_bitz"), "{err}");
    }
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stress_rejects_an_unknown_case() {
    let args = ["stress", "--case", "no_such_case"];
    let (code, err, _) = run(&args);
    check_outcome(&args, code, &err, "no_such_case", false);
}

/// A reader that closes the pipe before the output is written (`simulate --json | head -0`)
/// must not make the binary panic: it ends quietly, as other command-line tools do.
#[test]
fn a_closed_stdout_pipe_is_not_a_panic() {
    let mut child = Command::new(BIN)
        .args(["simulate", "--scene", "plane", "--size", "32x32", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn shadesim");
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .expect("stderr is piped")
        .read_to_string(&mut err)
        .expect("read stderr");
    let status = child.wait().expect("wait for shadesim");
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert!(status.code() != Some(101), "exit {status:?}, stderr: {err}");
}
