//! The stress suite (docs/stress.md) on every shipped device: no case fails, the documented
//! limits are the expected ones, and the width search finds a safe width for every datapath.

use shadesim::stress::{self, devices, widths, Outcome};

fn shipped() -> Vec<(String, shadesim::hw::Functional)> {
    devices::shipped()
        .unwrap()
        .into_iter()
        .map(|d| (d.name, d.functional))
        .collect()
}

#[test]
fn every_case_passes_or_is_a_documented_limit_on_every_shipped_device() {
    // mesh_1m measures this process's peak memory, which parallel tests would disturb: it runs
    // in its own process below.
    let only: Vec<String> = stress::suite()
        .iter()
        .map(|c| c.name.to_string())
        .filter(|n| n != "mesh_1m")
        .collect();
    let rows = stress::run_suite(&shipped(), &only, |_| {});
    assert_eq!(
        rows.len(),
        only.len() + 3,
        "one row per case, plus the three explicit pow kinds"
    );
    for r in &rows {
        eprintln!(
            "{} {} {:?} {} {}",
            r.case, r.variant, r.measured.outcome, r.measured.worst, r.measured.detail
        );
        assert!(
            r.variant.contains("midline4") || r.variant.starts_with("pow="),
            "{}",
            r.variant
        );
        if r.variant.starts_with("pow=table") {
            assert_eq!(
                r.measured.outcome,
                Outcome::Limit,
                "{}: a table pow cannot keep n = 10000 within ½ LSB",
                r.variant
            );
            assert!(
                r.measured.detail.contains("n = 10000"),
                "{}",
                r.measured.detail
            );
        } else {
            assert_eq!(
                r.measured.outcome,
                Outcome::Pass,
                "{} on {}: {}",
                r.case,
                r.variant,
                r.measured.detail
            );
        }
        assert!(
            r.measured.worst <= r.measured.threshold,
            "{} {}",
            r.case,
            r.variant
        );
    }
    // All five shipped devices share one functional section: one row names them all.
    let walk = rows.iter().find(|r| r.case == "span_walk").unwrap();
    assert_eq!(walk.variant.split(',').count(), 5, "{}", walk.variant);
}

#[test]
fn the_million_triangle_mesh_stays_within_its_memory_bound() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shadesim"))
        .args(["stress", "--case", "mesh_1m", "--json"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let row = &j["cases"][0];
    assert_eq!(row["case"], "mesh_1m");
    let outcome = row["outcome"].as_str().unwrap();
    assert!(
        outcome == "pass" || (outcome == "limit" && !cfg!(target_os = "linux")),
        "{row}"
    );
    let (worst, bound) = (
        row["worst"].as_f64().unwrap(),
        row["threshold"].as_f64().unwrap(),
    );
    eprintln!(
        "peak growth {} MiB, bound {} MiB",
        worst / 1048576.0,
        bound / 1048576.0
    );
    assert!(worst <= bound);
    assert!(
        j["widths"].as_array().unwrap().is_empty(),
        "--case skips the width search"
    );
}

#[test]
fn width_search_finds_a_safe_width_for_every_datapath() {
    let f = shadesim::hw::Functional::default();
    let rows = widths::search(&f).unwrap();
    assert_eq!(rows.len(), widths::FIELDS.len());
    for r in &rows {
        eprintln!(
            "{:<20} {:>3} {:?} {:.3e} {}",
            r.field.name(),
            r.default_bits,
            r.smallest_safe,
            r.nmse_at_safe,
            r.broke
        );
        let safe = r.smallest_safe.unwrap_or_else(|| {
            panic!(
                "{}: the default width already fails: {}",
                r.field.name(),
                r.broke
            )
        });
        assert!(safe <= r.default_bits);
        assert!(r.nmse_at_safe <= 1e-4);
    }
    // The lighting datapaths have slack at the defaults, so the search must get below them.
    for name in ["normal", "dot", "len2", "rsqrt", "pow", "depth"] {
        let r = rows.iter().find(|r| r.field.name() == name).unwrap();
        assert!(r.smallest_safe.unwrap() < r.default_bits, "{name}");
    }
}
