//! The reference rasterizer against the ideal renderer and the fill rule (issue 4's
//! correctness points). Figures are printed with `--nocapture`.

use shadesim::hw::{DeviceFile, Functional};
use shadesim::metrics::{nmse, Image};
use shadesim::raster::coverage::for_each_span;
use shadesim::raster::{ideal, reference};
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig, ScreenMesh};
use shadesim::scene::Scene;
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

fn scene(name: &str, size: Option<(u32, u32)>) -> Scene {
    let (mut s, _) = resolve(name).expect("built-in scene");
    if let Some((w, h)) = size {
        s.width = w;
        s.height = h;
    }
    s
}

fn screen(s: &Scene, f: &Functional) -> ScreenMesh {
    project(
        s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    )
}

fn cfg(method: Method, normalize: Normalize, classifier: ClassifierKind) -> ShadeConfig {
    ShadeConfig {
        method,
        normalize,
        classifier,
    }
}

fn ideal_img(s: &Scene, sm: &ScreenMesh, method: Method, normalize: Normalize) -> Image {
    ideal::render(s, sm, &cfg(method, normalize, ClassifierKind::Thesis))
        .unwrap()
        .0
}

#[test]
fn closed_mesh_is_watertight_under_the_fill_rule() {
    let f = Functional::default();
    for name in ["sphere", "icosphere", "cube"] {
        // Convex closed meshes: every pixel of the silhouette has exactly one front face. (Not
        // sphere_fine: there, edge-on triangles at the silhouette can flip orientation when
        // snapped, a property of snapping that the fill rule cannot undo.)
        let s = scene(name, Some((256, 256)));
        let front = screen(&s, &f);
        let mut back_scene = s.clone();
        for t in back_scene.mesh.triangles.iter_mut() {
            t.swap(1, 2);
        }
        let back = screen(&back_scene, &f);
        let count = |sm: &ScreenMesh| {
            let mut c = vec![0u32; 256 * 256];
            for t in &sm.tris {
                let v = [
                    (t.v[0].x, t.v[0].y),
                    (t.v[1].x, t.v[1].y),
                    (t.v[2].x, t.v[2].y),
                ];
                for_each_span(&v, sm.subpixel_bits, 256, 256, |y, x0, x1| {
                    for x in x0..x1 {
                        c[(y * 256 + x) as usize] += 1;
                    }
                });
            }
            c
        };
        let (cf, cb) = (count(&front), count(&back));
        let inside = cb.iter().filter(|&&b| b > 0).count();
        assert!(
            inside > 1000,
            "{name}: the silhouette covers {inside} pixels"
        );
        for i in 0..cf.len() {
            assert!(
                cf[i] <= 1,
                "{name}: pixel {} painted {} times by front faces",
                i,
                cf[i]
            );
            assert_eq!(
                cf[i] > 0,
                cb[i] > 0,
                "{name}: pixel ({}, {}) gap or overhang",
                i % 256,
                i / 256
            );
        }
    }
}

#[test]
fn reference_matches_ideal_gouraud_and_phong() {
    let f = Functional::default();
    for name in ["teapot", "sphere", "torus"] {
        let s = scene(name, None);
        assert_eq!((s.width, s.height), (512, 512));
        let sm = screen(&s, &f);
        for m in [Method::Gouraud, Method::Phong] {
            let r = reference::render(
                &s,
                &sm,
                &f,
                &cfg(m, Normalize::Exact, ClassifierKind::Thesis),
            )
            .unwrap();
            let i = ideal_img(&s, &sm, m, Normalize::Exact);
            let e = nmse(&i, &r.image).unwrap();
            println!("{name} {m:?}: reference vs ideal NMSE {e:.3e}");
            assert!(e <= 1e-5, "{name} {m:?}: NMSE {e:.3e} > 1e-5");
        }
    }
}

#[test]
fn znorm_meets_error_and_root_budget() {
    let f = Functional::default();
    for name in ["teapot", "sphere", "torus"] {
        let s = scene(name, None);
        let sm = screen(&s, &f);
        let r = reference::render(
            &s,
            &sm,
            &f,
            &cfg(Method::Phong, Normalize::Znorm, ClassifierKind::Thesis),
        )
        .unwrap();
        let exact = ideal_img(&s, &sm, Method::Phong, Normalize::Exact);
        let slerp = ideal_img(&s, &sm, Method::Phong, Normalize::Slerp);
        let (e1, e2) = (
            nmse(&exact, &r.image).unwrap(),
            nmse(&slerp, &r.image).unwrap(),
        );
        println!(
            "{name} znorm: NMSE {e1:.3e} vs exact Phong, {e2:.3e} vs slerp; {:.3} roots/px",
            r.stats.roots_per_phong_pixel()
        );
        assert!(
            e1 <= 1e-4,
            "{name}: znorm NMSE {e1:.3e} against exact Phong"
        );
        assert!(e2 <= 1e-4, "{name}: znorm NMSE {e2:.3e} against slerp");
    }
    let s = scene("teapot_hd", None);
    assert_eq!((s.width, s.height), (1920, 1080));
    let sm = screen(&s, &f);
    let r = reference::render(
        &s,
        &sm,
        &f,
        &cfg(Method::Phong, Normalize::Znorm, ClassifierKind::Thesis),
    )
    .unwrap();
    let exact = ideal_img(&s, &sm, Method::Phong, Normalize::Exact);
    let e = nmse(&exact, &r.image).unwrap();
    let rpp = r.stats.roots_per_phong_pixel();
    println!("teapot 1920x1080 znorm: NMSE {e:.3e}, {rpp:.3} square roots per shaded pixel");
    assert!(e <= 1e-4);
    assert!(rpp <= 0.5, "{rpp} roots per pixel");
    let ex = reference::render(
        &s,
        &sm,
        &f,
        &cfg(Method::Phong, Normalize::Exact, ClassifierKind::Thesis),
    )
    .unwrap();
    assert!(
        (ex.stats.roots_per_phong_pixel() - 1.0).abs() < 1e-12,
        "exact Phong takes one rsqrt per pixel"
    );
}

#[test]
fn adaptive_keeps_error_low_with_half_the_triangles_off_phong() {
    let f = Functional::default();
    let s = scene("teapot", None);
    let sm = screen(&s, &f);
    let exact = ideal_img(&s, &sm, Method::Phong, Normalize::Exact);
    for n in [Normalize::Exact, Normalize::Znorm] {
        let r = reference::render(
            &s,
            &sm,
            &f,
            &cfg(Method::Adaptive, n, ClassifierKind::Thesis),
        )
        .unwrap();
        let t = r.stats.triangles;
        let shaded = t.shaded_flat + t.shaded_gouraud + t.shaded_phong;
        let cheap = (t.shaded_flat + t.shaded_gouraud) as f64 / shaded as f64;
        let e = nmse(&exact, &r.image).unwrap();
        println!(
            "teapot adaptive {n:?}: {} flat, {} Gouraud, {} Phong ({:.1} % off Phong), NMSE {e:.3e}",
            t.shaded_flat, t.shaded_gouraud, t.shaded_phong, cheap * 100.0
        );
        assert!(e <= 1e-4, "NMSE {e:.3e}");
        assert!(
            cheap >= 0.5,
            "only {:.1} % of shaded triangles took Gouraud or flat",
            cheap * 100.0
        );
    }
}

#[test]
fn cone_test_keeps_a_highlight_the_thesis_tests_lose() {
    let f = Functional::default();
    let s = scene("highlight", None);
    let sm = screen(&s, &f);
    let exact = ideal_img(&s, &sm, Method::Phong, Normalize::Exact);
    let thesis = reference::render(
        &s,
        &sm,
        &f,
        &cfg(Method::Adaptive, Normalize::Exact, ClassifierKind::Thesis),
    )
    .unwrap();
    let cone = reference::render(
        &s,
        &sm,
        &f,
        &cfg(Method::Adaptive, Normalize::Exact, ClassifierKind::Cone),
    )
    .unwrap();
    let (et, ec) = (
        nmse(&exact, &thesis.image).unwrap(),
        nmse(&exact, &cone.image).unwrap(),
    );
    println!(
        "highlight: thesis classifier NMSE {et:.3e} ({} Phong), cone NMSE {ec:.3e} ({} Phong)",
        thesis.stats.triangles.shaded_phong, cone.stats.triangles.shaded_phong
    );
    assert_eq!(
        thesis.stats.triangles.shaded_phong, 0,
        "the thesis tests pass the triangle to Gouraud"
    );
    assert!(et >= 1e-3, "the lost highlight is a substantial error");
    assert_eq!(cone.stats.triangles.shaded_phong, 1);
    assert!(ec <= 1e-4);
}

#[test]
fn specular_skip_is_bit_exact() {
    let mut f = Functional::default();
    let s = scene("teapot", Some((256, 256)));
    let sm = screen(&s, &f);
    for m in [Method::Gouraud, Method::Phong, Method::Adaptive] {
        let c = cfg(m, Normalize::Znorm, ClassifierKind::Thesis);
        f.specular_skip = true;
        let a = reference::render(&s, &sm, &f, &c).unwrap();
        f.specular_skip = false;
        let b = reference::render(&s, &sm, &f, &c).unwrap();
        assert_eq!(
            a.image, b.image,
            "{m:?}: skipping the specular path changed the image"
        );
        if m == Method::Phong {
            assert!(
                a.stats.specular_skipped > a.stats.pixels / 2,
                "most teapot pixels have no specular term"
            );
        }
        assert_eq!(b.stats.specular_skipped, 0);
    }
}

#[test]
fn shipped_device_files_load_and_typos_are_named() {
    for p in [
        "baseline",
        "midline4",
        "parallel4",
        "iterative",
        "pipelined",
    ] {
        let path = format!("{}/hw/{p}.json", env!("CARGO_MANIFEST_DIR"));
        DeviceFile::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    }
    let text =
        include_str!("../hw/midline4.json").replace("\"subpixel_bits\"", "\"subpixel_bitz\"");
    let e = DeviceFile::parse(&text, "typo.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("typo.json") && e.contains("subpixel_bitz"),
        "{e}"
    );
    let text = include_str!("../hw/midline4.json").replace("\"lanes\": 4", "\"lanes\": 0");
    let e = DeviceFile::parse(&text, "zero.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("timing.lanes"), "{e}");
}
