//! Every real model in tests/data/models loads as a scene and renders with the ideal and the
//! reference models; every invalid file is refused with its name in the message.

use shadesim::hw::Functional;
use shadesim::raster::{ideal, reference};
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/models")
}

#[test]
fn every_model_loads_and_renders() {
    let f = Functional::default();
    let mut n = 0;
    for entry in std::fs::read_dir(models_dir()).unwrap() {
        let p = entry.unwrap().path();
        let ext = p
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        if !["obj", "3ds", "ply"].contains(&ext.as_str()) {
            continue;
        }
        let (mut s, warnings) =
            resolve(p.to_str().unwrap()).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        s.width = 160;
        s.height = 120;
        let sm = project(
            &s,
            &ProjectConfig {
                subpixel_bits: f.subpixel_bits,
                guard_band_px: f.guard_band_px,
            },
        );
        assert!(!sm.tris.is_empty(), "{}: nothing on screen", p.display());
        for m in [Method::Flat, Method::Gouraud, Method::Phong] {
            let cfg = ShadeConfig {
                method: m,
                normalize: Normalize::Exact,
                classifier: ClassifierKind::Thesis,
            };
            let (img, _) = ideal::render(&s, &sm, &cfg).unwrap();
            let r = reference::render(&s, &sm, &f, &cfg).unwrap();
            let painted = r
                .image
                .pixels
                .iter()
                .filter(|&&c| c != s.background)
                .count();
            assert!(r.stats.writes > 0, "{}: {m:?} wrote no pixel", p.display());
            assert_eq!(img.pixels.len(), r.image.pixels.len());
            println!(
                "{} {m:?}: {} triangles on screen, {painted} lit pixels, warnings {warnings:?}",
                p.display(),
                sm.tris.len()
            );
        }
        n += 1;
    }
    assert_eq!(n, 10, "ten model files");
}

#[test]
fn every_invalid_model_is_refused_by_name() {
    for entry in std::fs::read_dir(models_dir().join("invalid")).unwrap() {
        let p = entry.unwrap().path();
        let e = resolve(p.to_str().unwrap())
            .err()
            .unwrap_or_else(|| panic!("{} was accepted", p.display()));
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            e.to_string().contains(&name),
            "message `{e}` does not name {name}"
        );
    }
}
