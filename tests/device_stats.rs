//! Pins the `simulate --json` schema (docs/stats.md).

use shadesim::device::{self, RunOptions};
use shadesim::hw::DeviceFile;
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

#[test]
fn stats_json_has_the_documented_fields() {
    let (mut s, _) = resolve("teapot").unwrap();
    s.width = 64;
    s.height = 64;
    let d = DeviceFile::builtin_default();
    let f = &d.functional;
    let sm = project(
        &s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    );
    let c = ShadeConfig {
        method: Method::Adaptive,
        normalize: Normalize::Znorm,
        classifier: ClassifierKind::Thesis,
    };
    let out = device::run(&s, &sm, &d, &c, &mut RunOptions::default()).unwrap();
    let v = serde_json::to_value(out.stats.json(&s.name)).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "clock_mhz",
            "cycles",
            "cycles_skipped",
            "device",
            "fast_forward",
            "fifos",
            "frames_per_second",
            "host_seconds",
            "lanes",
            "method",
            "mpixels_per_second",
            "operations",
            "pixels",
            "pixels_per_cycle",
            "rounding_events",
            "saturations",
            "scene",
            "schema_version",
            "scoreboard_max",
            "sim_cycles_per_second",
            "sim_pixels_per_second",
            "slowdown",
            "specular_skipped",
            "triangles",
            "unit_ops",
            "units",
            "writes"
        ]
    );
    assert_eq!(v["schema_version"], 1);
    let u = &v["units"]["lane0.interpolator"];
    for k in [
        "busy",
        "stalled",
        "idle",
        "stalled_output_full",
        "stalled_resource",
        "stalled_order",
        "handshakes",
        "utilisation",
    ] {
        assert!(u.get(k).is_some(), "units.*.{k}");
    }
    for k in [
        "input",
        "culled",
        "shaded_flat",
        "shaded_gouraud",
        "shaded_phong",
    ] {
        assert!(v["triangles"].get(k).is_some(), "triangles.{k}");
    }
    assert_eq!(v["lanes"].as_array().unwrap().len(), 4);
}

#[test]
fn the_watchdog_reports_every_unit_state() {
    let (mut s, _) = resolve("teapot").unwrap();
    s.width = 64;
    s.height = 64;
    let d = DeviceFile::parse(include_str!("../hw/iterative.json"), "hw/iterative.json").unwrap();
    let f = &d.functional;
    let sm = project(
        &s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    );
    let c = ShadeConfig {
        method: Method::Gouraud,
        normalize: Normalize::Exact,
        classifier: ClassifierKind::Thesis,
    };
    // The iterative vertex-light unit waits 30+ cycles with nothing else moving: a 5-cycle
    // watchdog must fire, naming the units.
    let e = device::run(
        &s,
        &sm,
        &d,
        &c,
        &mut RunOptions {
            watchdog: Some(5),
            ..Default::default()
        },
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("deadlock") && msg.contains("vertex_light=") && msg.contains("depth.port0="),
        "{msg}"
    );
}
