//! The committed golden vectors regenerate bit for bit; a changed rounding mode is a value
//! difference (exit 3) naming the first differing word; a changed latency is timing-only (4).

use std::path::{Path, PathBuf};

use shadesim::vectors::{check, EXIT_EQUAL, EXIT_TIMING, EXIT_VALUE};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("vectors")
}

fn copy_set(name: &str, tag: &str) -> PathBuf {
    let src = root().join(name);
    let dst = std::env::temp_dir().join(format!("shadesim-vt-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dst);
    std::fs::create_dir_all(&dst).unwrap();
    for e in std::fs::read_dir(&src).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
    }
    dst
}

fn edit_device(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("device.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

#[test]
fn the_committed_set_regenerates_exactly() {
    let o = check(&root()).expect("check runs");
    assert!(o.sets.len() >= 11, "sets: {:?}", o.sets);
    for d in &o.differences {
        eprintln!("{d}");
    }
    assert_eq!(o.exit_code(), EXIT_EQUAL);
}

#[test]
fn a_changed_interp_rounding_is_a_value_difference_at_the_first_word() {
    let d = copy_set("cube-gouraud-baseline", "round");
    edit_device(&d, |v| {
        v["functional"]["rounding"]["interp"] = "truncate".into()
    });
    let o = check(&d).unwrap();
    assert_eq!(o.exit_code(), EXIT_VALUE);
    let x = &o.differences[0];
    assert!(!x.timing);
    assert_eq!(x.file, "interpolator.out.hex");
    assert_eq!(x.line, 3);
    assert_eq!(x.field, "z");
    assert_eq!(x.expected, "9044205");
    assert_eq!(x.got, "9044204");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_changed_latency_is_a_timing_only_difference() {
    let d = copy_set("cube-gouraud-baseline", "lat");
    edit_device(&d, |v| v["timing"]["units"]["setup"]["latency"] = 12.into());
    let o = check(&d).unwrap();
    assert_eq!(o.exit_code(), EXIT_TIMING);
    assert!(o.differences[0].timing);
    assert_eq!(o.differences[0].field, "cycle");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_missing_file_and_a_corrupted_word_are_value_differences() {
    let d = copy_set("units-baseline", "miss");
    std::fs::remove_file(d.join("pow.out.hex")).unwrap();
    assert_eq!(check(&d).unwrap().exit_code(), EXIT_VALUE);
    let _ = std::fs::remove_dir_all(&d);
    let d = copy_set("units-baseline", "word");
    let p = d.join("depth.out.hex");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // Flip the lowest bit (the `write` field) of word 2.
    let last = lines[1].pop().unwrap().to_digit(16).unwrap() ^ 1;
    lines[1].push(char::from_digit(last, 16).unwrap());
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let o = check(&d).unwrap();
    assert_eq!(o.exit_code(), EXIT_VALUE);
    assert_eq!(o.differences[0].file, "depth.out.hex");
    assert_eq!(o.differences[0].line, 2);
    assert_eq!(o.differences[0].field, "write");
    let _ = std::fs::remove_dir_all(&d);
}
