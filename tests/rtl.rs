//! Every datapath unit's RTL (hw/rtl/) against the golden vectors, under Icarus Verilog and
//! Verilator, through `scripts/rtl-check.sh`: the committed sets, a freshly seeded unit-level
//! set, and corrupted copies (an RTL with one rounding mode changed, one with a bit dropped,
//! a set with one expected word changed) that must fail naming the stream, line and field.
//! The testbench is built once per simulator and shared by every run here (one cache).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// True when `tool` runs; otherwise a skip message, or a failure under CI=true.
fn have(tool: &str, pkg: &str) -> bool {
    let ok = Command::new(tool).arg("--version").output().is_ok()
        || Command::new(tool).arg("-V").output().is_ok();
    if !ok {
        assert!(
            std::env::var("CI").map(|v| v != "true").unwrap_or(true),
            "{tool} is not installed and CI=true: .ci/run installs {pkg}"
        );
        eprintln!("SKIP: {tool} not found (apt-get install {pkg}); RTL not run with it");
    }
    ok
}

/// The testbench cache shared by this test binary's runs (one build per simulator and RTL).
fn build_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("shadesim-rtl-test-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

/// Runs rtl-check.sh on `dir` with `sim`, RTL from `rtl`; returns (exit code, output).
fn check(dir: &Path, sim: &str, rtl: &Path) -> (i32, String) {
    let out = Command::new("bash")
        .arg(crate_dir().join("scripts/rtl-check.sh"))
        .arg(dir)
        .arg(sim)
        .env("RTL_BUILD", build_dir())
        .env("RTL_DIR", rtl)
        .env("SHADESIM", env!("CARGO_BIN_EXE_shadesim"))
        .output()
        .expect("bash runs");
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap_or(-1), text)
}

fn sims() -> Vec<&'static str> {
    let mut v = Vec::new();
    if have("iverilog", "iverilog") {
        v.push("icarus");
    }
    if have("verilator", "verilator") {
        v.push("verilator");
    }
    v
}

/// A copy of hw/rtl with `from` replaced by `to` (once) in `file`.
fn corrupted(tag: &str, file: &str, from: &str, to: &str) -> PathBuf {
    let d = build_dir().join(format!("rtl-{tag}"));
    std::fs::create_dir_all(&d).unwrap();
    for e in std::fs::read_dir(crate_dir().join("hw/rtl")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, d.join(p.file_name().unwrap())).unwrap();
    }
    let p = d.join(file);
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.matches(from).count(), 1, "{file}: {from}");
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    d
}

#[test]
fn every_unit_matches_the_committed_and_a_fresh_seeded_set_in_both_simulators() {
    let rtl = crate_dir().join("hw/rtl");
    let fresh = build_dir().join("units-seed-7");
    let g = Command::new(env!("CARGO_BIN_EXE_shadesim"))
        .args(["vectors", "units", "--hw"])
        .arg(crate_dir().join("hw/baseline.json"))
        .args(["--seed", "7", "--out"])
        .arg(&fresh)
        .output()
        .unwrap();
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    for sim in sims() {
        for dir in [crate_dir().join("vectors"), fresh.clone()] {
            let (code, out) = check(&dir, sim, &rtl);
            eprintln!(
                "{sim} {}: {}",
                dir.display(),
                out.lines().last().unwrap_or("")
            );
            assert_eq!(code, 0, "{sim} {}:\n{out}", dir.display());
            for unit in [
                "normalizer.out",
                "znorm_level.out",
                "znorm_node.out",
                "diffuse.out",
                "specular.out",
                "pow.out",
                "lighting.out",
                "depth.out",
                "div.out",
                "interpolator.out",
            ] {
                assert!(
                    out.contains(&format!("PASS: {unit}:")),
                    "{sim}: {unit} not run:\n{out}"
                );
            }
        }
    }
}

#[test]
fn a_changed_rounding_mode_and_a_dropped_bit_fail_naming_stream_line_and_field() {
    let set = crate_dir().join("vectors/units-baseline");
    // The normaliser's x component truncates instead of rounding to nearest even.
    let mode = corrupted(
        "mode",
        "normalizer.v",
        "fx_requant #(.IW(NW + RW + 1), .IS(1), .SH(RF), .MODE(MODE), .OW(NW), .OS(1))\n        u_x",
        "fx_requant #(.IW(NW + RW + 1), .IS(1), .SH(RF), .MODE(0), .OW(NW), .OS(1))\n        u_x",
    );
    // The plane divider loses its quotient's least significant bit.
    let bit = corrupted(
        "bit",
        "plane_div.v",
        ".in_data(qs[63:0])",
        ".in_data(qs[63:0] & ~64'd1)",
    );
    for sim in sims() {
        let (code, out) = check(&set, sim, &mode);
        assert_ne!(code, 0, "{sim}: a changed rounding mode must fail:\n{out}");
        assert!(
            out.contains("FAIL: normalizer.out line") && out.contains("field nx"),
            "{sim}:\n{out}"
        );
        assert!(
            out.contains("PASS: div.out:"),
            "{sim}: only the normaliser is wrong:\n{out}"
        );
        // One corrupted build per simulator is enough to show Verilator fails too (its builds
        // are the slow part of this file); Icarus runs both.
        if sim != "icarus" {
            continue;
        }
        let (code, out) = check(&set, sim, &bit);
        assert_ne!(code, 0, "{sim}: a dropped bit must fail:\n{out}");
        assert!(
            out.contains("FAIL: div.out line") && out.contains("field q"),
            "{sim}:\n{out}"
        );
    }
}

#[test]
fn a_corrupted_expected_word_fails_at_its_line() {
    if !have("iverilog", "iverilog") {
        return;
    }
    let src = crate_dir().join("vectors/units-baseline");
    let set = build_dir().join("units-bad-word");
    std::fs::create_dir_all(&set).unwrap();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, set.join(p.file_name().unwrap())).unwrap();
    }
    let m = shadesim::vectors::gen::read_manifest(&set).unwrap();
    let layout = &m
        .streams
        .iter()
        .find(|s| s.name == "interpolator.out")
        .unwrap()
        .layout;
    let p = set.join("interpolator.out.hex");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v = layout.unpack(&lines[99]).unwrap();
    v[layout.index("z").unwrap()] ^= 1;
    lines[99] = layout.pack("interpolator.out", &v).unwrap();
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let (code, out) = check(&set, "icarus", &crate_dir().join("hw/rtl"));
    assert_ne!(code, 0, "{out}");
    assert!(
        out.contains("FAIL: interpolator.out line 100: field z"),
        "{out}"
    );
}

#[test]
fn unit_files_are_plain_synthesizable_verilog_without_lint_pragmas() {
    for e in std::fs::read_dir(crate_dir().join("hw/rtl")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if !name.ends_with(".v") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(!text.contains("lint_off"), "{name}: a lint_off pragma");
        if name.starts_with("tb_") {
            continue;
        }
        assert_eq!(
            text.matches("module ").count(),
            1,
            "{name}: one module per file"
        );
        for bad in ["initial", "$readmem"] {
            assert!(!text.contains(bad), "{name}: {bad} in a unit file");
        }
    }
}
