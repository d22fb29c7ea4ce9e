//! A real RTL simulator uses the vectors: hw/rtl/span_interp.v under Icarus Verilog, driven by
//! a set's interpolator.in.hex with $readmemh, every output word compared with
//! interpolator.out.hex; one corrupted expected word makes it fail.

use std::path::{Path, PathBuf};
use std::process::Command;

use shadesim::vectors::gen::read_manifest;

fn have_iverilog() -> bool {
    let ok = Command::new("iverilog").arg("-V").output().is_ok();
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "iverilog is not installed and CI is set: .ci/run installs it"
        );
        eprintln!("SKIP: iverilog not found (apt-get install iverilog); RTL vectors not run");
    }
    ok
}

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Compiles the testbench for a set and runs it on (stimulus, expected); returns (ok, output).
fn run_tb(set: &Path, input: &Path, expected: &Path, tag: &str) -> (bool, String) {
    let bin = std::env::temp_dir().join(format!("shadesim-tb-{tag}-{}", std::process::id()));
    let rtl = crate_dir().join("hw/rtl");
    let fields = format!("-DFIELDS=\"{}\"", set.join("fields.svh").display());
    let c = Command::new("iverilog")
        .args(["-g2012", &fields, "-o"])
        .arg(&bin)
        .arg(rtl.join("span_interp.v"))
        .arg(rtl.join("tb_span_interp.v"))
        .output()
        .expect("iverilog runs");
    assert!(
        c.status.success(),
        "iverilog: {}",
        String::from_utf8_lossy(&c.stderr)
    );
    let lines = |p: &Path| std::fs::read_to_string(p).unwrap().lines().count();
    let r = Command::new("vvp")
        .arg("-n")
        .arg(&bin)
        .arg(format!("+IN={}", input.display()))
        .arg(format!("+OUT={}", expected.display()))
        .arg(format!("+NIN={}", lines(input)))
        .arg(format!("+NOUT={}", lines(expected)))
        .output()
        .expect("vvp runs");
    let _ = std::fs::remove_file(&bin);
    let out = String::from_utf8_lossy(&r.stdout).into_owned() + &String::from_utf8_lossy(&r.stderr);
    (
        r.status.success() && out.contains("PASS") && !out.contains("FAIL"),
        out,
    )
}

#[test]
fn span_interpolator_rtl_matches_the_vectors_and_a_corrupted_word_fails() {
    if !have_iverilog() {
        return;
    }
    for name in [
        "highlight-phong_znorm-baseline",
        "cube-gouraud-baseline",
        "units-baseline",
    ] {
        let set = crate_dir().join("vectors").join(name);
        let (ok, out) = run_tb(
            &set,
            &set.join("interpolator.in.hex"),
            &set.join("interpolator.out.hex"),
            name,
        );
        eprintln!("{name}: {}", out.trim());
        assert!(ok, "{name}: {out}");
    }
    // Corrupt the z field of one expected word (word 100 of the unit-level set).
    let set = crate_dir().join("vectors/units-baseline");
    let m = read_manifest(&set).unwrap();
    let layout = &m
        .streams
        .iter()
        .find(|s| s.name == "interpolator.out")
        .unwrap()
        .layout;
    let text = std::fs::read_to_string(set.join("interpolator.out.hex")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v = layout.unpack(&lines[99]).unwrap();
    let zi = layout.index("z").unwrap();
    v[zi] ^= 1;
    lines[99] = layout.pack("interpolator.out", &v).unwrap();
    let bad = std::env::temp_dir().join(format!("shadesim-bad-{}.hex", std::process::id()));
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let (ok, out) = run_tb(&set, &set.join("interpolator.in.hex"), &bad, "bad");
    let _ = std::fs::remove_file(&bad);
    eprintln!("corrupted: {}", out.trim());
    assert!(!ok, "a corrupted expected word must fail: {out}");
    assert!(out.contains("line 100"), "{out}");
}
