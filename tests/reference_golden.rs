//! Bit-exactness guard of the reference rasterizer: 64-bit FNV-1a hashes of the framebuffer,
//! the depth buffer and the counts (render stats and per-unit counters) of small renders,
//! compared against `tests/golden/reference_hashes.json`.
//!
//! The hashes were generated from the unoptimised rasterizer; any optimisation must keep them.
//! After an *intended* change of the pipeline's bits, regenerate them with
//!
//! ```text
//! SHADESIM_BLESS=1 cargo test --release --test reference_golden
//! ```
//!
//! and say in the commit why the bits changed.

use std::collections::BTreeMap;

use shadesim::fixed::{Format, Overflow, Rounding};
use shadesim::hw::{DeviceFile, Functional, PowConfig};
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

const GOLDEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/golden/reference_hashes.json"
);

/// 64-bit FNV-1a.
fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn configs() -> Vec<(&'static str, ShadeConfig)> {
    let c = |method, normalize, classifier| ShadeConfig {
        method,
        normalize,
        classifier,
    };
    use ClassifierKind::*;
    use Method::*;
    use Normalize::*;
    vec![
        ("flat", c(Flat, Exact, Thesis)),
        ("gouraud", c(Gouraud, Exact, Thesis)),
        ("phong", c(Phong, Exact, Thesis)),
        ("phong+znorm", c(Phong, Znorm, Thesis)),
        ("adaptive", c(Adaptive, Exact, Thesis)),
        ("adaptive+znorm", c(Adaptive, Znorm, Thesis)),
        ("adaptive+cone", c(Adaptive, Exact, Cone)),
    ]
}

fn fmt(s: &str) -> Format {
    s.parse().expect("test formats are valid")
}

/// Functional sections that exercise every rounding mode, pow kind, the overflow policies and
/// narrow and wide formats (the fast paths must fall back exactly where their proofs fail).
fn variants() -> Vec<(&'static str, Functional)> {
    let base = DeviceFile::builtin_default().functional;
    let all = |r: Rounding| {
        let mut f = base.clone();
        let q = &mut f.rounding;
        (q.setup, q.interp, q.normalize, q.lighting, q.output) = (r, r, r, r, r);
        f
    };
    let mut pow_exact = base.clone();
    pow_exact.pow = PowConfig::Exact;
    let mut pow_table = base.clone();
    pow_table.pow = PowConfig::Table { table_bits: 8 };
    let mut no_skip = base.clone();
    no_skip.specular_skip = false;
    let mut error_policy = base.clone();
    error_policy.overflow = Overflow::Error;
    let mut narrow = base.clone();
    narrow.subpixel_bits = 2;
    narrow.gradient_extra_bits = 4;
    let f = &mut narrow.formats;
    (f.normal, f.dot, f.len2, f.rsqrt, f.pow) = (
        fmt("s1.8"),
        fmt("s1.8"),
        fmt("u2.8"),
        fmt("u4.8"),
        fmt("u1.8"),
    );
    (f.color, f.accum, f.depth) = (fmt("u8.2"), fmt("u8.2"), fmt("u0.12"));
    (f.znorm_z, f.znorm_recip, f.znorm_u) = (fmt("u2.10"), fmt("u4.10"), fmt("u0.8"));
    let mut narrow_error = narrow.clone();
    narrow_error.overflow = Overflow::Error;
    let mut wide = base.clone();
    wide.gradient_extra_bits = 24;
    let f = &mut wide.formats;
    (f.normal, f.dot, f.len2, f.rsqrt, f.pow) = (
        fmt("s1.24"),
        fmt("s1.24"),
        fmt("u2.24"),
        fmt("u4.24"),
        fmt("u1.24"),
    );
    (f.color, f.accum, f.depth) = (fmt("u8.12"), fmt("u10.12"), fmt("u0.30"));
    (f.znorm_z, f.znorm_recip, f.znorm_u) = (fmt("u2.28"), fmt("u4.28"), fmt("u0.24"));
    vec![
        ("trunc", all(Rounding::Truncate)),
        ("half_up", all(Rounding::HalfUp)),
        ("pow_exact", pow_exact),
        ("pow_table8", pow_table),
        ("no_skip", no_skip),
        ("error_policy", error_policy),
        ("narrow", narrow),
        ("narrow_error", narrow_error),
        ("wide", wide),
    ]
}

/// One render's hashes: image, depth, counts (or the error, hashed into `image`).
fn render_hashes(
    scene_name: &str,
    size: (u32, u32),
    func: &Functional,
    cfg: &ShadeConfig,
) -> BTreeMap<String, String> {
    let (mut scene, _) = shadesim::scene::file::resolve(scene_name).expect("built-in scene");
    (scene.width, scene.height) = size;
    let screen = project(
        &scene,
        &ProjectConfig {
            subpixel_bits: func.subpixel_bits,
            guard_band_px: func.guard_band_px,
        },
    );
    let mut m = BTreeMap::new();
    let hex = |h: u64| format!("{h:016x}");
    match shadesim::raster::reference::render(&scene, &screen, func, cfg) {
        Ok(out) => {
            m.insert(
                "image".into(),
                hex(fnv1a(out.image.pixels.iter().flatten().copied())),
            );
            m.insert(
                "depth".into(),
                hex(fnv1a(out.depth.iter().flat_map(|d| d.to_le_bytes()))),
            );
            let counts = serde_json::to_string(&(&out.stats, &out.units)).expect("stats serialise");
            m.insert("counts".into(), hex(fnv1a(counts.bytes())));
        }
        Err(e) => {
            m.insert("error".into(), hex(fnv1a(e.to_string().bytes())));
        }
    }
    m
}

/// Every case in a fixed order: (name, hashes).
fn all_cases() -> Vec<(String, BTreeMap<String, String>)> {
    let base = DeviceFile::builtin_default().functional;
    let mut out = Vec::new();
    for scene in ["teapot", "sphere", "torus", "highlight", "cube"] {
        for (label, cfg) in configs() {
            out.push((
                format!("{scene}@160x120/{label}"),
                render_hashes(scene, (160, 120), &base, &cfg),
            ));
        }
    }
    for (label, cfg) in configs() {
        out.push((
            format!("teapot@512x512/{label}"),
            render_hashes("teapot", (512, 512), &base, &cfg),
        ));
    }
    for (vname, func) in variants() {
        for (label, cfg) in configs() {
            out.push((
                format!("teapot@160x120[{vname}]/{label}"),
                render_hashes("teapot", (160, 120), &func, &cfg),
            ));
        }
    }
    out
}

#[test]
fn reference_renders_keep_their_golden_hashes() {
    let cases = all_cases();
    if std::env::var_os("SHADESIM_BLESS").is_some() {
        let map: BTreeMap<_, _> = cases.into_iter().collect();
        let text = serde_json::to_string_pretty(&map).expect("hashes serialise");
        std::fs::write(GOLDEN, text + "\n").expect("write the golden hashes");
        return;
    }
    let text = std::fs::read_to_string(GOLDEN)
        .unwrap_or_else(|e| panic!("{GOLDEN}: {e}; generate it with SHADESIM_BLESS=1 cargo test --release --test reference_golden"));
    let want: BTreeMap<String, BTreeMap<String, String>> =
        serde_json::from_str(&text).expect("golden file is JSON");
    assert_eq!(
        want.len(),
        cases.len(),
        "the golden file has {} cases, the test {}",
        want.len(),
        cases.len()
    );
    let mut failures = Vec::new();
    for (name, got) in &cases {
        match want.get(name) {
            None => failures.push(format!("{name}: not in the golden file")),
            Some(w) if w != got => {
                let what: Vec<&str> = got
                    .iter()
                    .filter(|(k, v)| w.get(*k) != Some(v))
                    .map(|(k, _)| k.as_str())
                    .chain(
                        w.keys()
                            .filter(|k| !got.contains_key(*k))
                            .map(|k| k.as_str()),
                    )
                    .collect();
                failures.push(format!("{name}: {} changed", what.join(", ")));
            }
            _ => {}
        }
    }
    assert!(
        failures.is_empty(),
        "first changed case: {}\nall {} changed: {:#?}",
        failures[0],
        failures.len(),
        failures
    );
}
