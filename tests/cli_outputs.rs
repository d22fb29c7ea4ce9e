//! Output paths and option errors of `simulate`, `render` and `vectors`, as a user meets them
//! (issue 26, "Outputs and errors"): each bad output is refused up front with one sentence and
//! exit 2, before any work and without leaving anything behind; `--normalize slerp` is refused
//! where no slerp unit exists.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_shadesim");

fn hw() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("hw/midline4.json")
        .display()
        .to_string()
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-outputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> (Output, Duration) {
    let t0 = Instant::now();
    let o = Command::new(BIN)
        .args(args)
        .output()
        .expect("run the binary");
    (o, t0.elapsed())
}

/// Runs `args`, expects exit 2 with one stderr line containing every string of `says`, and
/// nothing on stdout (the work did not start); returns the line.
fn refused(args: &[&str], says: &[&str]) -> String {
    let (o, _) = run(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: expected one line, got {err:?}");
    assert!(lines[0].starts_with("error: "), "{args:?}: {err:?}");
    for s in says {
        assert!(lines[0].contains(s), "{args:?}: {err:?} does not say {s:?}");
    }
    assert!(
        o.stdout.is_empty(),
        "{args:?}: printed before refusing: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    lines[0].to_string()
}

/// A directory, a missing folder and an unwritable place, for every output file option.
#[test]
fn bad_output_files_are_refused_before_the_work() {
    let dir = tmp_dir("files");
    let d = dir.to_str().unwrap().to_string();
    let missing = dir.join("no/such/folder/x.png");
    let missing = missing.to_str().unwrap();
    // /proc takes no new files, even for root (CI runs as root).
    let unwritable = "/proc/shadesim-cli-outputs.png";
    let hw = hw();
    // A large image: refusing must not wait for the simulation.
    let big = "--size=1024x1024";
    let cases: Vec<Vec<&str>> = vec![
        vec!["simulate", big, "--out"],
        vec!["simulate", big, "--vcd"],
        vec!["render", big, "--out"],
        vec!["render", big, "--model", "device", "--out"],
    ];
    for c in &cases {
        for (path, says) in [
            (d.as_str(), "is a directory"),
            (missing, "does not exist"),
            (unwritable, "cannot write in the folder /proc"),
        ] {
            let mut args = c.clone();
            args.push(path);
            let (o, t) = run(&args);
            assert!(t < Duration::from_secs(5), "{args:?} took {t:?}");
            drop(o);
            let line = refused(&args, &[path, says, c[c.len() - 1]]);
            // Said once, not "cannot write X: cannot write image X".
            assert_eq!(line.matches(path).count(), 1, "{line}");
        }
    }
    for sub in ["generate", "units"] {
        let file = dir.join(format!("{sub}-file"));
        std::fs::write(&file, "x").unwrap();
        let f = file.to_str().unwrap();
        refused(
            &["vectors", sub, "--hw", &hw, "--out", f],
            &[f, "already exists and is a file", "vectors regenerate"],
        );
        let inside = file.join("set");
        refused(
            &[
                "vectors",
                sub,
                "--hw",
                &hw,
                "--out",
                inside.to_str().unwrap(),
            ],
            &[f, "is a file, not a directory"],
        );
        refused(
            &["vectors", sub, "--hw", &hw, "--out", "/proc/shadesim-set"],
            &["cannot write in the folder /proc"],
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    }
    // Nothing left behind: no temp files, no probe files.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn image_outputs_other_than_png_are_refused() {
    let dir = tmp_dir("ext");
    for name in ["x.jpg", "x.JPEG", "x.bmp", "x"] {
        let p = dir.join(name);
        let p = p.to_str().unwrap();
        for cmd in ["render", "simulate"] {
            refused(&[cmd, "--size", "16x16", "--out", p], &[p, "PNG (.png)"]);
            assert!(!Path::new(p).exists());
        }
    }
    // Upper-case .PNG is PNG.
    let p = dir.join("x.PNG");
    let (o, _) = run(&["render", "--size", "16x16", "--out", p.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(std::fs::read(&p).unwrap().starts_with(b"\x89PNG"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn slerp_is_refused_where_it_is_not_modelled() {
    let dir = tmp_dir("slerp");
    let p = dir.join("x.png");
    let p = p.to_str().unwrap();
    for model in ["reference", "device"] {
        refused(
            &[
                "render",
                "--size",
                "16x16",
                "--model",
                model,
                "--normalize",
                "slerp",
                "--out",
                p,
            ],
            &[
                "--normalize slerp",
                "ideal renderer's counterpart of znorm",
                model,
            ],
        );
    }
    refused(
        &["simulate", "--size", "16x16", "--normalize", "slerp"],
        &["--normalize slerp", "counterpart of znorm", "device"],
    );
    let vdir = dir.join("vec");
    refused(
        &[
            "vectors",
            "generate",
            "--hw",
            concat!(env!("CARGO_MANIFEST_DIR"), "/hw/midline4.json"),
            "--size",
            "16x16",
            "--normalize",
            "slerp",
            "--out",
            vdir.to_str().unwrap(),
        ],
        &["--normalize slerp", "counterpart of znorm", "device"],
    );
    assert!(!vdir.exists());
    assert!(!Path::new(p).exists());
    let (o, _) = run(&[
        "render",
        "--size",
        "16x16",
        "--model",
        "ideal",
        "--normalize",
        "slerp",
        "--out",
        p,
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("phong+slerp"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A write that fails at the end despite the checks (here a full device) still prints the
/// statistics, then one sentence naming the file.
#[test]
fn a_late_write_failure_keeps_the_statistics() {
    let (o, _) = run(&["simulate", "--size", "32x32", "--vcd", "/dev/full"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    if err.contains("cannot write in the folder /dev") {
        // Not root: the up-front check already refuses /dev, which is also correct; CI runs as
        // root and must test the late failure.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but not root: {err}"
        );
        println!("skipped the late-failure half: /dev takes no new files for this user");
        return;
    }
    assert!(err.contains("cannot write the VCD /dev/full"), "{err}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("cycles") && out.contains("units (busy"),
        "{out}"
    );
}

/// `--help` states the defaults, says why `simulate`'s and `render`'s differ, and the stated
/// defaults are the ones clap applies (its "[default: …]" marks).
#[test]
fn help_states_the_defaults_and_why_they_differ() {
    for (cmd, stated, marks, why) in [
        (
            "simulate",
            "Defaults: --method adaptive --normalize znorm --classifier thesis",
            [
                "[default: adaptive]",
                "[default: znorm]",
                "[default: thesis]",
            ],
            "all three methods at once",
        ),
        (
            "render",
            "Defaults: --model reference --method phong --normalize exact --classifier thesis",
            [
                "[default: phong]",
                "[default: exact]",
                "[default: reference]",
            ],
            "quality baseline",
        ),
    ] {
        let (o, _) = run(&[cmd, "--help"]);
        assert_eq!(o.status.code(), Some(0));
        let h = String::from_utf8_lossy(&o.stdout);
        assert!(h.contains(stated), "{cmd} --help: {h}");
        assert!(h.contains(why), "{cmd} --help: {h}");
        for m in marks {
            assert!(h.contains(m), "{cmd} --help lacks {m}: {h}");
        }
    }
}
