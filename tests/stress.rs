//! The stress suite (docs/stress.md) on every shipped device: no case fails, the documented
//! limits are the expected ones, the device matches the reference on long spans, and the width
//! search finds a safe width for every datapath.

use shadesim::stress::{self, devices, widths, Model, Outcome};

#[test]
fn every_case_passes_or_is_a_documented_limit_on_every_shipped_device() {
    // mesh_1m measures this process's peak memory, which parallel tests would disturb: it runs
    // in its own process below.
    let only: Vec<String> = stress::suite()
        .iter()
        .map(|c| c.name.to_string())
        .filter(|n| n != "mesh_1m")
        .collect();
    let rows = stress::run_suite(&devices::shipped().unwrap(), &only, |_| {});
    assert_eq!(
        rows.len(),
        only.len() + 3 + 5,
        "a row per case, per explicit pow kind, and span_walk per device"
    );
    for r in &rows {
        eprintln!(
            "{} {:?} {} {:?} {} {}",
            r.case, r.model, r.variant, r.measured.outcome, r.measured.worst, r.measured.detail
        );
        match r.model {
            Model::Reference => assert!(
                r.variant.contains("midline4") || r.variant.starts_with("pow="),
                "{}",
                r.variant
            ),
            Model::Device => assert_eq!(r.case, "span_walk"),
        }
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
    // All five shipped devices share one functional section: one reference row names them all.
    let walk = rows
        .iter()
        .find(|r| r.case == "span_walk" && r.model == Model::Reference)
        .unwrap();
    assert_eq!(walk.variant.split(',').count(), 5, "{}", walk.variant);
}

#[test]
fn the_million_triangle_mesh_stays_within_its_memory_bound() {
    // The fastest and the slowest shipped device: cycle counts 40× apart, one memory bound.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shadesim"))
        .args(["stress", "--case", "mesh_1m", "--json", "--hw"])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/hw/pipelined.json"))
        .arg("--hw")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/hw/iterative.json"))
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
    let rows = j["cases"].as_array().unwrap();
    assert_eq!(rows.len(), 3, "the reference, then the device on each file");
    for row in rows {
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
            "{} {}: {} MiB ≤ {} MiB; {}",
            row["model"],
            row["variant"],
            worst / 1048576.0,
            bound / 1048576.0,
            row["detail"]
        );
        assert!(worst <= bound);
    }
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
