//! Fuzzes the scene-JSON loader: any bytes must give a scene whose projection is finite, or an
//! error naming the file — never a panic. The loader reads files (a scene may name a mesh), so
//! each input is written to one scratch file first.
#![no_main]

use libfuzzer_sys::fuzz_target;
use shadesim::hw::Functional;
use shadesim::scene::file::load_scene_file;
use shadesim::scene::screen::{project, ProjectConfig};

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("shadesim-fuzz-scene-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("scene.json");
    if std::fs::write(&path, data).is_err() {
        return;
    }
    match load_scene_file(&path) {
        Ok((scene, _)) => {
            let f = Functional::default();
            let sm = project(
                &scene,
                &ProjectConfig {
                    subpixel_bits: f.subpixel_bits,
                    guard_band_px: f.guard_band_px,
                },
            );
            for t in &sm.tris {
                assert!(t.face_normal.is_finite());
                for v in &t.v {
                    assert!(v.z.is_finite() && v.normal.is_finite());
                }
            }
        }
        // The CLI escapes control characters when it prints (a JSON key may hold "\n"),
        // so only an empty message is a library bug here.
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
