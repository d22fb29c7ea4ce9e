//! Golden behaviour of the device model, pinned before any performance work: for a handful of
//! (scene at a small size × shipped device × method) cases, the cycle count, a hash of the
//! framebuffer (colour and depth) and a hash of the full `simulate --json` statistics object
//! minus its host-time fields (`host_seconds`, `sim_cycles_per_second`,
//! `sim_pixels_per_second`, `slowdown`), all stepped with `--no-fast-forward`. Each case is run
//! again with fast-forward on, and its statistics must equal the stepped ones except for
//! `fast_forward` and `cycles_skipped` (how far a jump goes may change; what it skips may not).
//!
//! The expected values live in `tests/golden/device.json`. A deliberate change of the model's
//! behaviour (and only that) regenerates them with
//!
//! ```text
//! SHADESIM_BLESS=1 cargo test --release --test device_golden
//! ```
//!
//! and the commit that does so says why. A speed-up must never need it.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::Value;
use shadesim::device::{self, DeviceOutput, RunOptions};
use shadesim::hw::DeviceFile;
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

/// Statistics that measure the host, not the model.
const HOST_FIELDS: [&str; 4] = [
    "host_seconds",
    "sim_cycles_per_second",
    "sim_pixels_per_second",
    "slowdown",
];

/// 64-bit FNV-1a: small, stable across platforms and Rust versions.
fn fnv(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn hw(name: &str) -> DeviceFile {
    DeviceFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("hw")
            .join(format!("{name}.json")),
    )
    .unwrap()
}

fn cfg(method: Method, normalize: Normalize, classifier: ClassifierKind) -> ShadeConfig {
    ShadeConfig {
        method,
        normalize,
        classifier,
    }
}

/// The cases: (scene, size, device, config).
fn cases() -> Vec<(&'static str, u32, &'static str, ShadeConfig)> {
    use ClassifierKind::{Cone, Thesis};
    use Method::*;
    use Normalize::{Exact, Znorm};
    let all = [
        cfg(Flat, Exact, Thesis),
        cfg(Gouraud, Exact, Thesis),
        cfg(Phong, Exact, Thesis),
        cfg(Phong, Znorm, Thesis),
        cfg(Adaptive, Exact, Cone),
        cfg(Adaptive, Znorm, Thesis),
    ];
    let mut v = Vec::new();
    for dev in [
        "baseline",
        "midline4",
        "parallel4",
        "iterative",
        "pipelined",
    ] {
        for c in all {
            v.push(("teapot", 96, dev, c));
        }
    }
    for c in [all[0], all[3], all[5]] {
        v.push(("plane", 128, "midline4", c));
        v.push(("sphere", 112, "parallel4", c));
        v.push(("torus", 80, "iterative", c));
    }
    // The benchmark case itself: the default scene, device and method at full size.
    v.push(("teapot", 512, "midline4", all[5]));
    v
}

fn run(scene: &str, size: u32, dev: &str, c: &ShadeConfig, no_ff: bool) -> (DeviceOutput, Value) {
    let (mut s, _) = resolve(scene).unwrap();
    s.width = size;
    s.height = size;
    let d = hw(dev);
    let f = &d.functional;
    let sm = project(
        &s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    );
    let out = device::run(
        &s,
        &sm,
        &d,
        c,
        &mut RunOptions {
            no_fast_forward: no_ff,
            ..Default::default()
        },
    )
    .unwrap();
    let mut j = serde_json::to_value(out.stats.json(scene)).unwrap();
    let m = j.as_object_mut().unwrap();
    for k in HOST_FIELDS {
        assert!(m.remove(k).is_some(), "statistics lost field {k}");
    }
    (out, j)
}

fn fb_hash(o: &DeviceOutput) -> u64 {
    let mut b = Vec::with_capacity(o.image.pixels.len() * 7);
    for p in &o.image.pixels {
        b.extend_from_slice(p);
    }
    for z in &o.depth {
        b.extend_from_slice(&z.to_le_bytes());
    }
    fnv(&b)
}

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/device.json")
}

#[test]
fn device_behaviour_matches_the_goldens() {
    let mut got: BTreeMap<String, Value> = BTreeMap::new();
    for (scene, size, dev, c) in cases() {
        let key = format!("{scene}@{size} {dev} {}", c.label());
        let (o, stats) = run(scene, size, dev, &c, true);
        let (of, mut fstats) = run(scene, size, dev, &c, false);
        assert_eq!(o.image.pixels, of.image.pixels, "{key}: fast-forward image");
        assert_eq!(o.depth, of.depth, "{key}: fast-forward depth");
        let fm = fstats.as_object_mut().unwrap();
        assert_eq!(
            fm.insert("fast_forward".into(), Value::Bool(false)),
            Some(Value::Bool(true))
        );
        fm.insert("cycles_skipped".into(), Value::from(0u64));
        assert_eq!(stats, fstats, "{key}: fast-forward statistics");
        let text = serde_json::to_string(&stats).unwrap();
        got.insert(
            key,
            serde_json::json!({
                "cycles": o.stats.cycles,
                "pixels": o.stats.pixels,
                "framebuffer_fnv1a64": format!("{:016x}", fb_hash(&o)),
                "stats_fnv1a64": format!("{:016x}", fnv(text.as_bytes())),
            }),
        );
    }
    let path = golden_path();
    if std::env::var_os("SHADESIM_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let text = serde_json::to_string_pretty(&got).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        return;
    }
    let want: BTreeMap<String, Value> = serde_json::from_str(
        &std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (bless with SHADESIM_BLESS=1)", path.display())),
    )
    .unwrap();
    let wk: Vec<_> = want.keys().collect();
    let gk: Vec<_> = got.keys().collect();
    assert_eq!(wk, gk, "golden cases differ from the test's cases");
    let mut bad = Vec::new();
    for (k, w) in &want {
        if &got[k] != w {
            bad.push(format!("{k}: want {w}, got {}", got[k]));
        }
    }
    assert!(
        bad.is_empty(),
        "device behaviour changed:\n{}",
        bad.join("\n")
    );
}
