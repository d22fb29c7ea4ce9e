//! The device against the reference: bit-exact images on every shipped device, every method.

use shadesim::device::{self, RunOptions};
use shadesim::hw::DeviceFile;
use shadesim::raster::reference;
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

fn hw(name: &str) -> DeviceFile {
    DeviceFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("hw")
            .join(format!("{name}.json")),
    )
    .unwrap()
}

pub fn methods() -> Vec<ShadeConfig> {
    let c = |method, normalize, classifier| ShadeConfig {
        method,
        normalize,
        classifier,
    };
    vec![
        c(Method::Flat, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Gouraud, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Phong, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Phong, Normalize::Znorm, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Znorm, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Exact, ClassifierKind::Cone),
    ]
}

fn check(scene: &str, size: u32, dev: &str) {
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
    for cfg in methods() {
        let r = reference::render(&s, &sm, f, &cfg).unwrap();
        let out = device::run(
            &s,
            &sm,
            &d,
            &cfg,
            &mut RunOptions {
                writers: true,
                ..Default::default()
            },
        )
        .unwrap();
        let rec = out.writers.as_ref().expect("asked for");
        let diff = r
            .image
            .pixels
            .iter()
            .zip(&out.image.pixels)
            .position(|(a, b)| a != b);
        if let Some(i) = diff {
            let (x, y) = (i as u32 % size, i as u32 / size);
            panic!(
                "{scene} on {dev}, {}: pixel ({x},{y}) reference {:?} device {:?} (lane {}, cycle {})",
                cfg.label(),
                r.image.pixels[i],
                out.image.pixels[i],
                rec.lane[i],
                rec.cycle.get(i)
            );
        }
        assert_eq!(
            r.depth,
            out.depth,
            "{scene} {dev} {}: depth buffers",
            cfg.label()
        );
        assert_eq!(
            r.stats.pixels,
            out.stats.pixels,
            "{scene} {dev} {}: fragments",
            cfg.label()
        );
        assert_eq!(
            r.stats.writes,
            out.stats.writes,
            "{scene} {dev} {}: writes",
            cfg.label()
        );
        eprintln!(
            "{scene:>10} {dev:>10} {:<24} cycles {:>9} px/cycle {:.3}",
            cfg.label(),
            out.stats.cycles,
            out.stats.pixels_per_cycle
        );
    }
}

#[test]
fn baseline_teapot() {
    check("teapot", 128, "baseline");
}

#[test]
fn midline4_teapot() {
    check("teapot", 128, "midline4");
}

#[test]
fn parallel4_sphere() {
    check("sphere", 128, "parallel4");
}
