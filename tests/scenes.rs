//! Scenes: the teapot, primitives, scene files, built-ins and projection to screen space.

use glam::DVec3;
use shadesim::scene::builtin;
use shadesim::scene::file::{builtin_names, resolve, SceneError};
use shadesim::scene::primitives::{self, zero_area_triangles, Primitive};
use shadesim::scene::screen::{area2, project, ProjectConfig, ScreenMesh};
use shadesim::scene::teapot;
use shadesim::scene::{Mesh, Projection, Scene};
use std::path::PathBuf;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-scenes-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn write(dir: &std::path::Path, file: &str, text: &str) -> String {
    let p = dir.join(file);
    std::fs::write(&p, text).expect("write");
    p.to_string_lossy().into_owned()
}

fn err_of(r: Result<(Scene, Vec<String>), SceneError>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn check_screen(sm: &ScreenMesh, what: &str) {
    let (wmax, hmax) = (
        i64::from(sm.width) << sm.subpixel_bits,
        i64::from(sm.height) << sm.subpixel_bits,
    );
    for (i, t) in sm.tris.iter().enumerate() {
        assert!(area2(t) > 0, "{what}: triangle {i} has area2 {}", area2(t));
        let (x0, x1) = (t.v.iter().map(|v| v.x).min(), t.v.iter().map(|v| v.x).max());
        let (y0, y1) = (t.v.iter().map(|v| v.y).min(), t.v.iter().map(|v| v.y).max());
        assert!(
            x1 > Some(0) && x0 < Some(wmax) && y1 > Some(0) && y0 < Some(hmax),
            "{what}: {i} off"
        );
        assert!(
            (t.face_normal.length() - 1.0).abs() < 1e-9,
            "{what}: face normal {i}"
        );
        for v in &t.v {
            assert!((0.0..=1.0).contains(&v.z), "{what}: depth {} of {i}", v.z);
            assert!(
                (v.normal.length() - 1.0).abs() < 1e-9,
                "{what}: normal of {i} not unit"
            );
        }
    }
    let c = sm.cull;
    let survived: std::collections::BTreeSet<u32> = sm.tris.iter().map(|t| t.source).collect();
    assert_eq!(
        c.input,
        c.backface + c.offscreen + c.zero_area + survived.len() as u64,
        "{what}: {c:?}"
    );
    assert_eq!(c.emitted, sm.tris.len() as u64);
    assert!(
        sm.tris.windows(2).all(|w| w[0].source <= w[1].source),
        "{what}: input order not kept"
    );
}

#[test]
fn default_teapot_has_4096_finite_triangles_and_unit_normals() {
    let (scene, warnings) = resolve(builtin::DEFAULT_SCENE).expect("default scene");
    assert!(warnings.is_empty());
    assert_eq!(scene.name, "teapot");
    assert_eq!(scene.mesh.triangles.len(), 4096);
    assert_eq!((scene.width, scene.height), (512, 512));
    assert_eq!(scene.material.n, 100);
    assert_eq!(
        (scene.material.ka, scene.material.kd, scene.material.ks),
        (1.0, 1.0, 1.0)
    );
    assert_eq!(scene.ia, [0.0, 0.0, 0.0]);
    assert_eq!(scene.ii, [238.0, 138.0, 32.0]);
    assert!(scene.mesh.validate().is_ok());
    let normals = scene.mesh.normals.as_ref().expect("normals");
    for (i, n) in normals.iter().enumerate() {
        assert!(n.is_finite(), "normal {i} is {n}");
        assert!(
            (n.length() - 1.0).abs() < 1e-12,
            "normal {i} has length {}",
            n.length()
        );
    }
    // The 8 pole patches each leave one zero-area triangle per quad on the collapsed row.
    assert_eq!(zero_area_triangles(&scene.mesh), 64);
    let sm = project(&scene, &ProjectConfig::default());
    check_screen(&sm, "teapot");
    assert!(sm
        .tris
        .iter()
        .all(|t| t.v.iter().all(|v| v.z.is_finite() && v.normal.is_finite())));
    assert!(sm.cull.zero_area >= 64, "{:?}", sm.cull);
    assert!(sm.cull.emitted > 1500, "{:?}", sm.cull);
}

#[test]
fn teapot_counts_follow_the_level_and_pole_normals_are_axial() {
    // At level 1 the spout's tip patches also flatten (their corners are collinear).
    assert_eq!(zero_area_triangles(&teapot::teapot(1)), 12);
    for level in [1, 2, 3, 8, 13] {
        let m = teapot::teapot(level);
        assert_eq!(m.triangles.len() as u32, 64 * level * level);
        if level > 1 {
            assert_eq!(zero_area_triangles(&m), 8 * level as usize);
        }
        let n = m.normals.as_ref().expect("normals");
        assert!(n
            .iter()
            .all(|v| v.is_finite() && (v.length() - 1.0).abs() < 1e-12));
        // Pole vertices (the knob's top, the bottom's centre) have the axis as their normal.
        for (p, nv) in m.positions.iter().zip(n) {
            if p.x == 0.0 && p.z == 0.0 && (p.y == 0.0 || (p.y - 3.15).abs() < 1e-12) {
                let axis = if p.y == 0.0 { DVec3::NEG_Y } else { DVec3::Y };
                assert!(nv.dot(axis) > 1.0 - 1e-9, "pole at {p} has normal {nv}");
            }
        }
    }
}

fn ray_hits(m: &Mesh, o: DVec3, d: DVec3) -> usize {
    m.triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let (e1, e2) = (b - a, c - a);
            let p = d.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-14 {
                return false;
            }
            let s = o - a;
            let u = s.dot(p) / det;
            let q = s.cross(e1);
            let v = d.dot(q) / det;
            let t = e2.dot(q) / det;
            u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 1e-9
        })
        .count()
}

#[test]
fn teapot_winds_ccw_seen_from_outside() {
    let m = teapot::teapot(8);
    let n = m.normals.as_ref().expect("normals");
    let (mut agree, mut outward, mut tested, mut nonzero) = (0, 0, 0, 0);
    for (k, t) in m.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let f = (b - a).cross(c - a);
        if f == DVec3::ZERO {
            continue;
        }
        nonzero += 1;
        let vn = n[t[0] as usize] + n[t[1] as usize] + n[t[2] as usize];
        if f.dot(vn) > 0.0 {
            agree += 1;
        }
        // Outward: a ray from the centroid along the face normal leaves the (nearly closed)
        // teapot after an even number of crossings.
        if k.is_multiple_of(7) {
            tested += 1;
            let centroid = (a + b + c) / 3.0;
            let d = f.normalize();
            if ray_hits(&m, centroid + d * 1e-7, d).is_multiple_of(2) {
                outward += 1;
            }
        }
    }
    assert_eq!(
        agree, nonzero,
        "every face must agree with its vertex normals"
    );
    assert!(
        outward * 100 >= tested * 95,
        "{outward} of {tested} face outward"
    );
}

#[test]
fn teapot_patch_seams_are_bit_identical() {
    // Positions closer than 1e-9 must be exactly equal, or the mesh would crack along seams.
    let m = teapot::teapot(8);
    let mut sorted: Vec<DVec3> = m.positions.clone();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x));
    for (i, p) in sorted.iter().enumerate() {
        for q in &sorted[i + 1..] {
            if q.x - p.x > 1e-9 {
                break;
            }
            if (*q - *p).length() < 1e-9 {
                assert_eq!(p, q, "near-coincident vertices {p} and {q} differ");
            }
        }
    }
}

#[test]
fn every_builtin_resolves_and_projects_cleanly() {
    let names = builtin_names();
    assert!(names.len() >= 8);
    for must in [
        "teapot",
        "sphere",
        "sphere_fine",
        "torus",
        "cube",
        "plane",
        "highlight",
    ] {
        assert!(
            names.iter().any(|(n, _)| *n == must),
            "missing built-in {must}"
        );
    }
    for &(name, desc) in names {
        assert!(!desc.is_empty());
        let (scene, _) = resolve(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(scene.name, name);
        assert!(scene.mesh.validate().is_ok(), "{name}");
        assert!((scene.light_dir.length() - 1.0).abs() < 1e-12, "{name}");
        let sm = project(&scene, &ProjectConfig::default());
        check_screen(&sm, name);
        assert!(sm.cull.emitted > 0, "{name} shows nothing");
    }
}

#[test]
fn plane_fills_its_1024_image_and_sphere_fine_has_small_triangles() {
    let (scene, _) = resolve("plane").expect("plane");
    assert_eq!((scene.width, scene.height), (1024, 1024));
    assert_eq!(scene.mesh.triangles.len(), 2);
    let sm = project(&scene, &ProjectConfig::default());
    let area: i128 = sm.tris.iter().map(area2).sum();
    let px = area as f64 / 2.0 / f64::from(1u32 << (2 * sm.subpixel_bits));
    assert!(px > 0.9 * 1024.0 * 1024.0 && px <= 1024.0 * 1024.0, "{px}");

    let (fine, _) = resolve("sphere_fine").expect("sphere_fine");
    let sm = project(&fine, &ProjectConfig::default());
    let s2 = f64::from(1u32 << (2 * sm.subpixel_bits));
    let mean = sm
        .tris
        .iter()
        .map(|t| area2(t) as f64 / 2.0 / s2)
        .sum::<f64>()
        / sm.tris.len() as f64;
    assert!(mean > 1.0 && mean < 10.0, "mean triangle area {mean} px");
}

#[test]
fn closed_sphere_culls_about_half_as_back_faces() {
    let (mut scene, _) = resolve("sphere_fine").expect("sphere_fine");
    scene.camera.projection = Projection::Orthographic { half_height: 1.1 };
    let sm = project(&scene, &ProjectConfig::default());
    let frac = sm.cull.backface as f64 / sm.cull.input as f64;
    assert!(
        (0.46..=0.54).contains(&frac),
        "back-face fraction {frac}: {:?}",
        sm.cull
    );
    check_screen(&sm, "ortho sphere");
}

#[test]
fn highlight_centroid_normal_is_h_and_vertex_dots_are_equal_and_low() {
    let (scene, _) = resolve("highlight").expect("highlight");
    let h = (scene.light_dir + DVec3::Z).normalize();
    let sm = project(&scene, &ProjectConfig::default());
    assert_eq!(sm.tris.len(), 1);
    let t = sm.tris[0];
    let dots: Vec<f64> = t.v.iter().map(|v| v.normal.dot(h)).collect();
    assert!(dots.iter().all(|d| (d - dots[0]).abs() < 1e-12), "{dots:?}");
    // Low: the vertex specular term rounds to zero even on the brightest channel.
    let spec = dots[0].powi(scene.material.n as i32) * scene.material.ks * 238.0;
    assert!(spec < 0.5, "vertex specular {spec}");
    let centroid = (t.v[0].normal + t.v[1].normal + t.v[2].normal) / 3.0;
    let angle = centroid
        .normalize()
        .dot(h)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    assert!(angle < 1.0, "centroid normal is {angle}° from H");
    // The centroid lies inside the image, near its centre.
    let s = f64::from(1u32 << sm.subpixel_bits);
    let cx = t.v.iter().map(|v| v.x as f64).sum::<f64>() / 3.0 / s;
    let cy = t.v.iter().map(|v| v.y as f64).sum::<f64>() / 3.0 / s;
    assert!(
        (cx - 256.0).abs() < 2.0 && (cy - 256.0).abs() < 2.0,
        "{cx} {cy}"
    );
}

#[test]
fn misspelt_fields_are_rejected_by_name() {
    let d = tmp_dir("misspelt");
    let cases = [
        (
            "a.json",
            r#"{"object": {"primitive": "teapot", "lvel": 3}}"#,
            "lvel",
        ),
        (
            "b.json",
            r#"{"object": {"primitive": "cube"}, "materal": {}}"#,
            "materal",
        ),
        (
            "c.json",
            r#"{"object": {"primitive": "cube"}, "material": {"kss": 1}}"#,
            "kss",
        ),
        (
            "d.json",
            r#"{"object": {"primitive": "cube"}, "camera": {"eye": [0,0,5], "fov": 3}}"#,
            "fov",
        ),
        (
            "e.json",
            r#"{"object": {"primitive": "cube"}, "transform": {"rotate": [0,0,0]}}"#,
            "rotate",
        ),
        ("f.json", r#"{"object": {"primitive": "cub"}}"#, "cub"),
    ];
    for (file, text, field) in cases {
        let p = write(&d, file, text);
        let e = err_of(resolve(&p));
        assert!(e.contains(field) && e.contains(file), "{file}: {e}");
    }
}

#[test]
fn out_of_range_values_are_rejected_naming_file_and_field() {
    let d = tmp_dir("ranges");
    let cases = [
        (r#""material": {"ks": 1.5}"#, "material.ks"),
        (r#""material": {"n": 0}"#, "material.n"),
        (r#""material": {"n": 100001}"#, "material.n"),
        (r#""resolution": [20000, 10]"#, "resolution"),
        (r#""resolution": [16384, 16384]"#, "resolution"),
        (r#""resolution": [0, 10]"#, "resolution"),
        (r#""ii": [300, 0, 0]"#, "ii"),
        (r#""light": [0, 0, 0]"#, "light"),
        (r#""camera": {"near": -1}"#, "camera.near"),
        (
            r#""camera": {"eye": [0, 0, 0], "target": [0, 0, 0]}"#,
            "camera",
        ),
        (
            r#""camera": {"projection": {"type": "perspective", "fov_y_deg": 180}}"#,
            "fov_y_deg",
        ),
        (r#""transform": {"scale": 0}"#, "transform.scale"),
        (r#""camera": 3"#, "camera"),
    ];
    for (i, (extra, field)) in cases.iter().enumerate() {
        let file = format!("r{i}.json");
        let p = write(
            &d,
            &file,
            &format!(r#"{{"object": {{"primitive": "cube"}}, {extra}}}"#),
        );
        let e = err_of(resolve(&p));
        assert!(e.contains(field) && e.contains(&file), "{extra}: {e}");
    }
    let p = write(
        &d,
        "lvl.json",
        r#"{"object": {"primitive": "ico_sphere", "level": 9}}"#,
    );
    assert!(err_of(resolve(&p)).contains("object.level"));
    let p = write(
        &d,
        "both.json",
        r#"{"object": {"primitive": "cube", "mesh": "x.obj"}}"#,
    );
    assert!(err_of(resolve(&p)).contains("both"));
    let p = write(&d, "bad.json", "{\"object\": ");
    assert!(err_of(resolve(&p)).contains("bad.json"));
    let p = d.join("utf.json");
    std::fs::write(&p, b"{\"name\": \"\xff\"}").expect("write");
    assert!(err_of(resolve(&p.to_string_lossy())).contains("UTF-8"));
}

#[test]
fn unknown_specs_and_missing_files_are_clear_errors() {
    let e = err_of(resolve("no_such_scene"));
    assert!(
        e.contains("no_such_scene") && e.contains("shadesim scenes"),
        "{e}"
    );
    let e = err_of(resolve("/nonexistent/dir/x.json"));
    assert!(
        e.contains("/nonexistent/dir/x.json") && e.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn a_full_scene_file_loads_with_every_field() {
    let d = tmp_dir("full");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/data/teapot.bpt"),
        d.join("pot.bpt"),
    )
    .expect("copy");
    let p = write(
        &d,
        "full.json",
        r#"{
          "name": "mine",
          "object": {"mesh": "pot.bpt", "level": 4},
          "transform": {"translate": [1, 2, 3], "rotate_deg": [0, 90, 0], "scale": [2, 2, 2]},
          "camera": {"eye": [0, 4, 20], "target": [1, 3, 3], "up": [0, 1, 0],
                     "projection": {"type": "orthographic", "half_height": 6},
                     "near": 1, "far": 50},
          "light": [0, 0, 2],
          "material": {"ka": 0.1, "kd": 0.7, "ks": 0.5, "n": 20, "specular": "phong"},
          "ia": [10, 10, 10], "ii": [255, 255, 255],
          "resolution": [320, 200], "background": [1, 2, 3]
        }"#,
    );
    let (scene, _) = resolve(&p).expect("full scene");
    assert_eq!(scene.name, "mine");
    assert_eq!(scene.mesh.triangles.len(), 64 * 16);
    assert_eq!(scene.light_dir, DVec3::Z);
    assert_eq!(
        (scene.width, scene.height, scene.background),
        (320, 200, [1, 2, 3])
    );
    assert_eq!(
        scene.camera.projection,
        Projection::Orthographic { half_height: 6.0 }
    );
    assert_eq!(
        scene.material.specular,
        shadesim::scene::SpecularModel::Phong
    );
    let (lo, hi) = scene.mesh.bounds();
    // Scaled by 2, turned 90° about y and moved: the spout (+x) now points to −z.
    assert!(lo.z < -3.5 && hi.z > 8.5 && hi.y > 8.0, "{lo} {hi}");
    check_screen(&project(&scene, &ProjectConfig::default()), "full");
    // A bare .bpt path is a scene with the default look.
    let (bare, _) = resolve(&d.join("pot.bpt").to_string_lossy()).expect("bpt");
    assert_eq!(bare.mesh.triangles.len(), 4096);
}

#[test]
fn mirroring_transforms_keep_faces_outward() {
    let d = tmp_dir("mirror");
    let p = write(
        &d,
        "m.json",
        r#"{"object": {"primitive": "uv_sphere", "level": 12},
            "transform": {"scale": [-1, 1, 1]}, "camera": {"projection": {"type": "orthographic"}}}"#,
    );
    let (scene, _) = resolve(&p).expect("mirror");
    let m = &scene.mesh;
    let n = m.normals.as_ref().expect("normals");
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let vn = n[t[0] as usize] + n[t[1] as usize] + n[t[2] as usize];
        assert!((b - a).cross(c - a).dot(vn) > 0.0);
    }
    let sm = project(&scene, &ProjectConfig::default());
    let frac = sm.cull.backface as f64 / sm.cull.input as f64;
    assert!((0.4..0.6).contains(&frac), "{frac}");
}

#[test]
fn near_plane_and_guard_band_clipping_emit_valid_triangles() {
    // The eye inside a big sphere's shell: the near plane cuts it.
    let d = tmp_dir("clip");
    let p = write(
        &d,
        "near.json",
        r#"{"object": {"primitive": "ico_sphere", "level": 3},
            "camera": {"eye": [0, 0, 1.2], "target": [0, 0, 0], "near": 0.5, "far": 3}}"#,
    );
    let (scene, _) = resolve(&p).expect("near");
    let sm = project(&scene, &ProjectConfig::default());
    assert!(sm.cull.clipped > 0, "{:?}", sm.cull);
    check_screen(&sm, "near clip");
    // A plane seen nearly edge-on in perspective: huge screen coordinates, guard band clips.
    let p = write(
        &d,
        "guard.json",
        r#"{"object": {"primitive": "plane"}, "transform": {"scale": 1000, "rotate_deg": [-89, 0, 0]},
            "camera": {"eye": [0, 1, 5], "target": [0, 1, 0], "near": 0.01, "far": 3000}}"#,
    );
    let (scene, _) = resolve(&p).expect("guard");
    let cfg = ProjectConfig {
        subpixel_bits: 8,
        guard_band_px: 4096,
    };
    let sm = project(&scene, &cfg);
    assert!(sm.cull.clipped > 0 && sm.cull.emitted > 0, "{:?}", sm.cull);
    check_screen(&sm, "guard clip");
    let lim = 4096i64 << 8;
    assert!(sm
        .tris
        .iter()
        .all(|t| t.v.iter().all(|v| v.x.abs() <= lim && v.y.abs() <= lim)));
}

#[test]
fn zero_normals_are_replaced_by_the_face_normal() {
    let (mut scene, _) = resolve("cube").expect("cube");
    if let Some(ns) = scene.mesh.normals.as_mut() {
        ns.iter_mut().for_each(|n| *n = DVec3::ZERO);
    }
    let sm = project(&scene, &ProjectConfig::default());
    for t in &sm.tris {
        for v in &t.v {
            assert_eq!(v.normal, t.face_normal);
        }
    }
}

#[test]
fn snapping_rounds_half_to_even() {
    // A 2×2 image, half-height 2: the plane's corners ±1 land on pixels 0.5 and 1.5, exact
    // ties at 0 sub-pixel bits; half-even gives 0 and 2 (half-up would give 1 and 2).
    let (mut scene, _) = resolve("plane").expect("plane");
    scene.width = 2;
    scene.height = 2;
    scene.camera.projection = Projection::Orthographic { half_height: 2.0 };
    let cfg = ProjectConfig {
        subpixel_bits: 0,
        guard_band_px: 16,
    };
    let sm = project(&scene, &cfg);
    let xs: std::collections::BTreeSet<i64> = sm
        .tris
        .iter()
        .flat_map(|t| t.v.iter().flat_map(|v| [v.x, v.y]))
        .collect();
    assert_eq!(xs.into_iter().collect::<Vec<_>>(), vec![0, 2]);
}

#[test]
fn primitive_generators_match_their_names() {
    assert_eq!(primitives::teapot(8).triangles.len(), 4096);
    assert_eq!(primitives::cube(1).positions.len(), 24);
    assert_eq!(primitives::plane(1).triangles.len(), 2);
    assert_eq!(primitives::ico_sphere(0).triangles.len(), 20);
    assert_eq!(primitives::torus(4).triangles.len(), 64);
    assert_eq!(primitives::uv_sphere(4).triangles.len(), 48);
    for p in Primitive::ALL {
        let m = p.generate(p.default_level());
        assert_eq!(
            m.triangles.len() as u64,
            p.triangle_count(p.default_level())
        );
        assert!(m
            .normals
            .as_ref()
            .is_some_and(|n| n.iter().all(|v| v.is_finite())));
    }
}

fn model(name: &str) -> String {
    format!("{}/tests/data/models/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn mesh_files_resolve_with_the_default_look() {
    for m in ["box.obj", "cube.ply", "test1.3ds", "Wuson.ply"] {
        let (scene, _) = resolve(&model(m)).unwrap_or_else(|e| panic!("{m}: {e}"));
        assert_eq!((scene.width, scene.height), (512, 512));
        let n = scene.mesh.normals.as_ref().expect("normals");
        assert!(n.iter().all(|v| v.is_finite()), "{m}");
        let sm = project(&scene, &ProjectConfig::default());
        check_screen(&sm, m);
        assert!(sm.cull.emitted > 0, "{m}: {:?}", sm.cull);
    }
    // A scene file naming a mesh relative to itself, with computed normals.
    let d = tmp_dir("meshref");
    let rel = format!("{}/tests/data/models", env!("CARGO_MANIFEST_DIR"));
    let p = write(
        &d,
        "wuson.json",
        &format!(
            r#"{{"object": {{"mesh": "{rel}/WusonOBJ.obj", "normals": "area", "crease_deg": 45}}}}"#
        ),
    );
    let (scene, _) = resolve(&p).expect("wuson scene");
    assert_eq!(scene.name, "wuson");
    let e = err_of(resolve(&model("invalid/../nonexistent.obj")));
    assert!(e.contains("nonexistent.obj"), "{e}");
}

// ---- Issue 20: up axes and normals against the winding ------------------------------------

/// A box of the given size with a corner at the origin: 8 corners (index x + 2y + 4z) and six
/// outward quads, counter-clockwise seen from outside, with their outward normals.
const BOX_QUADS: [([usize; 4], [f64; 3]); 6] = [
    ([0, 4, 6, 2], [-1.0, 0.0, 0.0]),
    ([1, 3, 7, 5], [1.0, 0.0, 0.0]),
    ([0, 1, 5, 4], [0.0, -1.0, 0.0]),
    ([2, 6, 7, 3], [0.0, 1.0, 0.0]),
    ([0, 2, 3, 1], [0.0, 0.0, -1.0]),
    ([4, 5, 7, 6], [0.0, 0.0, 1.0]),
];

fn box_corners(size: [f64; 3]) -> Vec<[f64; 3]> {
    (0..8)
        .map(|i| {
            let b = |k: usize| ((i >> k) & 1) as f64;
            [b(0) * size[0], b(1) * size[1], b(2) * size[2]]
        })
        .collect()
}

/// The box as OBJ text; with `normal_sign` ±1, one `vn` per face (−1: pointing inward).
fn box_obj(size: [f64; 3], normal_sign: Option<f64>) -> String {
    let mut s = String::from("# a box\n");
    for c in box_corners(size) {
        s += &format!("v {} {} {}\n", c[0], c[1], c[2]);
    }
    for (f, (q, n)) in BOX_QUADS.iter().enumerate() {
        match normal_sign {
            Some(k) => {
                s += &format!("vn {} {} {}\n", k * n[0], k * n[1], k * n[2]);
                s += "f";
                for i in q {
                    s += &format!(" {}//{}", i + 1, f + 1);
                }
                s += "\n";
            }
            None => s += &format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1),
        }
    }
    s
}

/// The box as a 3DS file (one object, triangles, no smoothing groups).
fn box_3ds(size: [f64; 3]) -> Vec<u8> {
    fn chunk(id: u16, body: &[u8]) -> Vec<u8> {
        let mut v = id.to_le_bytes().to_vec();
        v.extend(((body.len() + 6) as u32).to_le_bytes());
        v.extend_from_slice(body);
        v
    }
    let mut vb = 8u16.to_le_bytes().to_vec();
    for c in box_corners(size) {
        vb.extend(c.iter().flat_map(|x| (*x as f32).to_le_bytes()));
    }
    let mut fb = 12u16.to_le_bytes().to_vec();
    for (q, _) in BOX_QUADS {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            for i in t {
                fb.extend((i as u16).to_le_bytes());
            }
            fb.extend(0u16.to_le_bytes());
        }
    }
    let mut tm = chunk(0x4110, &vb);
    tm.extend(chunk(0x4120, &fb));
    let mut ob = b"tall\0".to_vec();
    ob.extend(chunk(0x4100, &tm));
    chunk(0x4D4D, &chunk(0x3D3D, &chunk(0x4000, &ob)))
}

/// Renders a scene (reference model, Gouraud, 128×128); returns the image and the lit
/// pixels' bounding box as (width, height).
fn render_lit(spec: &str) -> (Vec<[u8; 3]>, (usize, usize), Scene) {
    use shadesim::hw::Functional;
    use shadesim::raster::reference;
    use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};
    let (mut s, _) = resolve(spec).unwrap_or_else(|e| panic!("{e}"));
    s.width = 128;
    s.height = 128;
    let f = Functional::default();
    let sm = project(
        &s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    );
    let cfg = ShadeConfig {
        method: Method::Gouraud,
        normalize: Normalize::Exact,
        classifier: ClassifierKind::Thesis,
    };
    let img = reference::render(&s, &sm, &f, &cfg).expect("renders").image;
    let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0, usize::MAX, 0);
    for (i, c) in img.pixels.iter().enumerate() {
        if *c != s.background {
            let (x, y) = (i % 128, i / 128);
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    }
    assert!(x1 >= x0, "{spec}: nothing lit");
    (img.pixels, (x1 - x0 + 1, y1 - y0 + 1), s)
}

#[test]
fn automatic_camera_keeps_each_formats_up_axis_up() {
    let d = tmp_dir("up");
    // A tall box along +z in a 3DS file (z-up) stands upright.
    std::fs::write(d.join("tall.3ds"), box_3ds([1.0, 1.0, 4.0])).expect("write");
    let (_, (w, h), s) = render_lit(&d.join("tall.3ds").to_string_lossy());
    assert_eq!(s.camera.up, DVec3::Z);
    assert!(h as f64 > 1.5 * w as f64, "3DS box {w}×{h} is not upright");
    // The same along +y in OBJ and PLY-like y-up: upright too.
    let tall_y = write(&d, "tall_y.obj", &box_obj([1.0, 4.0, 1.0], None));
    let (_, (w, h), s) = render_lit(&tall_y);
    assert_eq!(s.camera.up, DVec3::Y);
    assert!(h as f64 > 1.5 * w as f64, "OBJ box {w}×{h} is not upright");
    // A scene file overrides the format's convention with `object.up_axis`...
    write(&d, "tall_z.obj", &box_obj([1.0, 1.0, 4.0], None));
    let z = write(
        &d,
        "z.json",
        r#"{"object": {"mesh": "tall_z.obj", "up_axis": "z"}}"#,
    );
    let (_, (w, h), s) = render_lit(&z);
    assert_eq!(s.camera.up, DVec3::Z);
    assert!(
        h as f64 > 1.5 * w as f64,
        "z-up OBJ box {w}×{h} is not upright"
    );
    // ... and is then the same view as the 3DS file.
    let (a, _, _) = render_lit(&z);
    let (b, _, _) = render_lit(&d.join("tall.3ds").to_string_lossy());
    assert_eq!(a, b, "a z-up OBJ and the 3DS file of the same box differ");
    // A 3DS model read as y-up lies on its side: wider than tall.
    let y = write(
        &d,
        "y.json",
        r#"{"object": {"mesh": "tall.3ds", "up_axis": "y"}}"#,
    );
    let (_, (w, h), s) = render_lit(&y);
    assert_eq!(s.camera.up, DVec3::Y);
    assert!((h as f64) < 1.2 * w as f64, "3DS box read y-up is {w}×{h}");
    // `camera.up` still wins over both.
    let up = write(
        &d,
        "up.json",
        r#"{"object": {"mesh": "tall.3ds"}, "camera": {"up": [1, 0, 0]}}"#,
    );
    assert_eq!(resolve(&up).expect("up").0.camera.up, DVec3::X);
    let e = err_of(resolve(&write(
        &d,
        "bad.json",
        r#"{"object": {"mesh": "tall.3ds", "up_axis": "x"}}"#,
    )));
    assert!(
        e.contains("bad.json") && e.contains("expected `y` or `z`"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn normals_against_the_winding_are_flipped_with_a_warning() {
    let d = tmp_dir("flip");
    let outward = write(&d, "out.obj", &box_obj([1.0, 2.0, 1.5], Some(1.0)));
    let inward = write(&d, "in.obj", &box_obj([1.0, 2.0, 1.5], Some(-1.0)));
    let (good, _, _) = render_lit(&outward);
    let (flipped, _, s) = render_lit(&inward);
    let lit = flipped.iter().filter(|c| **c != [0, 0, 0]).count();
    assert!(lit > 1000, "only {lit} lit pixels");
    assert_eq!(
        flipped, good,
        "inward normals are not shown as outward ones"
    );
    for (p, n) in s.mesh.positions.iter().zip(s.mesh.normals.iter().flatten()) {
        assert!(
            n.dot(*p - DVec3::new(0.5, 1.0, 0.75)) > 0.0,
            "{n:?} at {p:?}"
        );
    }
    let (_, w) = resolve(&inward).expect("loads");
    assert!(
        w.iter()
            .any(|w| w.contains("24 of 24 file normals pointed away from the front side")),
        "{w:?}"
    );
    let (_, w) = resolve(&outward).expect("loads");
    assert!(w.is_empty(), "{w:?}");
    // Without the flip the box is dark: diffuse light needs N·L > 0, and only stray
    // specular (N·H > 0 on faces seen at a grazing angle) is left.
    let (mut s, _) = resolve(&inward).expect("loads");
    (s.width, s.height) = (128, 128);
    for n in s.mesh.normals.iter_mut().flatten() {
        *n = -*n;
    }
    let sm = project(&s, &ProjectConfig::default());
    let f = shadesim::hw::Functional::default();
    let cfg = shadesim::shade::ShadeConfig {
        method: shadesim::shade::Method::Gouraud,
        ..Default::default()
    };
    let img = shadesim::raster::reference::render(&s, &sm, &f, &cfg)
        .expect("renders")
        .image;
    let energy = |p: &[[u8; 3]]| p.iter().flatten().map(|&c| u64::from(c)).sum::<u64>();
    let (dark, bright) = (energy(&img.pixels), energy(&good));
    assert!(dark * 4 < bright, "unflipped {dark}, flipped {bright}");
    let _ = std::fs::remove_dir_all(&d);
}
