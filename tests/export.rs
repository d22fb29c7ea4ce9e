//! `shadesim export` (docs/export.md): every built-in scene and every test model, exported to
//! 3DS, OBJ and PLY (binary and ascii), loads back with the same triangles at the same f32
//! positions once the upright rotation is undone; OBJ and PLY keep the normals; the 3DS
//! smoothing groups re-derive the normals that came from smoothing within 1°; fine scenes are
//! split into 3DS objects of at most 65,535 vertices and faces; assimp (an independent reader)
//! reports the same face count and bounding box.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DMat3, DVec3};
use shadesim::scene::export::{
    export_scene, upright_rotation, write_files, ExportFormat, ExportOptions,
};
use shadesim::scene::file::{builtin_names, resolve};
use shadesim::scene::load::{load_mesh, MeshFormat};
use shadesim::scene::normals::{compute_normals, NormalWeighting};
use shadesim::scene::{Mesh, Scene};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/models")
}

/// Every scene the round trip covers: the built-ins, then the test models (not invalid/).
fn all_scenes() -> Vec<String> {
    let mut v: Vec<String> = builtin_names().iter().map(|(n, _)| n.to_string()).collect();
    let mut files: Vec<PathBuf> = std::fs::read_dir(models())
        .expect("tests/data/models is readable")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.is_file() && MeshFormat::from_path(p).is_some())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "the test models are missing: {files:?}");
    v.extend(files.iter().map(|p| p.display().to_string()));
    v
}

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-export-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn short(spec: &str) -> String {
    Path::new(spec)
        .file_name()
        .map(|n| n.to_string_lossy().replace('.', "_"))
        .unwrap_or_else(|| spec.to_string())
}

/// (extension, ascii PLY?) of every export variant.
const VARIANTS: [(&str, bool); 4] = [
    ("3ds", false),
    ("obj", false),
    ("ply", false),
    ("ply", true),
];

fn export_to(scene: &Scene, dir: &Path, stem: &str, ext: &str, ascii: bool) -> (PathBuf, DMat3) {
    let tag = if ascii { "_ascii" } else { "" };
    let out = dir.join(format!("{stem}{tag}.{ext}"));
    let ex = export_scene(scene, &out, &ExportOptions { ply_ascii: ascii })
        .unwrap_or_else(|e| panic!("{stem}.{ext}: {e}"));
    write_files(&ex).unwrap_or_else(|e| panic!("{stem}.{ext}: {e}"));
    (out, ex.rotation)
}

fn f32_of(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    let d = a.normalize().dot(b.normalize()).clamp(-1.0, 1.0);
    d.acos().to_degrees()
}

/// For each corner of `m`, whether its normal "came from smoothing": smoothing reproduces it,
/// that is, it is within 0.9° of the angle-weighted mean of the faces at its position whose
/// corner normal there is within 0.5° of its own, and no face creased from it here is smoothed
/// with it at another shared position (which no 3DS grouping can express). An oracle
/// independent of the exporter's grouping.
fn smoothed_corners(m: &Mesh) -> Vec<[bool; 3]> {
    use std::collections::HashMap;
    let nrm = m.normals.as_ref().expect("scene normals");
    let mut at: HashMap<[u64; 3], Vec<(usize, usize)>> = HashMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for (k, &i) in tri.iter().enumerate() {
            let key = (m.positions[i as usize] + DVec3::ZERO)
                .to_array()
                .map(f64::to_bits);
            at.entry(key).or_default().push((t, k));
        }
    }
    let face = |t: usize| {
        let p = m.triangles[t].map(|i| m.positions[i as usize]);
        let c = (p[1] - p[0]).cross(p[2] - p[0]);
        let l = c.length();
        if l > 0.0 {
            c / l
        } else {
            DVec3::ZERO
        }
    };
    let weight = |t: usize, k: usize| {
        let p = m.triangles[t].map(|i| m.positions[i as usize]);
        let e1 = p[(k + 1) % 3] - p[k];
        let e2 = p[(k + 2) % 3] - p[k];
        e1.cross(e2).length().atan2(e1.dot(e2))
    };
    // Same surface: both corner normals non-zero and within 0.5°.
    let same = |a: DVec3, b: DVec3| a != DVec3::ZERO && b != DVec3::ZERO && angle_deg(a, b) < 0.5;
    let normal_at = |t: usize, key: &[u64; 3]| {
        m.triangles[t]
            .iter()
            .find(|&&i| {
                (m.positions[i as usize] + DVec3::ZERO)
                    .to_array()
                    .map(f64::to_bits)
                    == *key
            })
            .map(|&i| nrm[i as usize])
    };
    let mut out = vec![[false; 3]; m.triangles.len()];
    for (key, corners) in &at {
        for &(t, k) in corners {
            let n = nrm[m.triangles[t][k] as usize];
            if n == DVec3::ZERO {
                continue;
            }
            let mut sum = DVec3::ZERO;
            let mut representable = true;
            for &(g, q) in corners {
                let ng = nrm[m.triangles[g][q] as usize];
                if same(n, ng) {
                    sum += face(g) * weight(g, q);
                } else if g != t {
                    // 3DS cannot crease two faces here and smooth them at another shared
                    // position: one common group bit smooths them at every shared corner.
                    for &i in &m.triangles[t] {
                        let other = (m.positions[i as usize] + DVec3::ZERO)
                            .to_array()
                            .map(f64::to_bits);
                        if other == *key {
                            continue;
                        }
                        if let Some(ng2) = normal_at(g, &other) {
                            if same(nrm[i as usize], ng2) {
                                representable = false;
                            }
                        }
                    }
                }
            }
            // 0.9°, not 1°: room for the f32 rounding of the written positions.
            out[t][k] = representable && sum.length() > 0.0 && angle_deg(sum, n) <= 0.9;
        }
    }
    out
}

/// load(export(scene)) against the scene: same triangles, same f32 positions (in the exported
/// frame), normals kept (OBJ, PLY) or re-derived within 1° where they came from smoothing (3DS).
fn check_round_trip(spec: &str, scene: &Scene, dir: &Path) {
    let stem = short(spec);
    // Normals the scene computed (the file had none) all came from smoothing.
    let computed = !builtin_names().iter().any(|(n, _)| *n == spec)
        && load_mesh(Path::new(spec))
            .expect("loads")
            .mesh
            .normals
            .is_none();
    let smoothed = if computed {
        vec![[true; 3]; scene.mesh.triangles.len()]
    } else {
        smoothed_corners(&scene.mesh)
    };
    let src_n = scene.mesh.normals.as_ref().expect("scene normals");
    for (ext, ascii) in VARIANTS {
        let (path, rot) = export_to(scene, dir, &stem, ext, ascii);
        let what = path.display().to_string();
        let r = upright_rotation(
            scene.camera.up,
            ExportFormat::from_path(&path).unwrap().up_axis(),
        );
        assert_eq!(rot, r, "{what}: the rotation is the upright one");
        let got = load_mesh(&path)
            .unwrap_or_else(|e| panic!("{what}: {e}"))
            .mesh;
        assert_eq!(
            got.triangles.len(),
            scene.mesh.triangles.len(),
            "{what}: triangle count"
        );
        let mut distinct_src = std::collections::HashSet::new();
        let mut distinct_got = std::collections::HashSet::new();
        for (t, (a, b)) in scene.mesh.triangles.iter().zip(&got.triangles).enumerate() {
            for k in 0..3 {
                let want = f32_of(rot * scene.mesh.positions[a[k] as usize]);
                let have = f32_of(got.positions[b[k] as usize]);
                assert_eq!(
                    have.map(|c| (c + 0.0).to_bits()),
                    want.map(|c| (c + 0.0).to_bits()),
                    "{what}: triangle {t} corner {k}: {have:?}, expected {want:?}"
                );
                // And undoing the rotation gives the scene's position back, to f32 precision.
                let back = rot.transpose() * got.positions[b[k] as usize];
                let p = scene.mesh.positions[a[k] as usize];
                assert!(
                    (back - p).length() <= 1e-6 * p.length().max(1.0),
                    "{what}: triangle {t} corner {k}: {back:?} is not {p:?}"
                );
                distinct_src.insert(want.map(|c| (c + 0.0).to_bits()));
                distinct_got.insert(have.map(|c| (c + 0.0).to_bits()));
            }
        }
        assert_eq!(
            distinct_src.len(),
            distinct_got.len(),
            "{what}: distinct positions"
        );
        if ext == "3ds" {
            let derived = compute_normals(&got, NormalWeighting::Angle, 60.0);
            let dn = derived.normals.as_ref().expect("normals");
            let (mut checked, mut total, mut worst) = (0usize, 0usize, 0.0f64);
            for (t, tri) in scene.mesh.triangles.iter().enumerate() {
                for k in 0..3 {
                    let n = src_n[tri[k] as usize];
                    if n == DVec3::ZERO {
                        continue;
                    }
                    total += 1;
                    if !smoothed[t][k] {
                        continue;
                    }
                    checked += 1;
                    let have = dn[derived.triangles[t][k] as usize];
                    let d = if have == DVec3::ZERO {
                        180.0
                    } else {
                        angle_deg(have, rot * n)
                    };
                    worst = worst.max(d);
                    assert!(
                        d <= 1.0,
                        "{what}: triangle {t} corner {k}: re-derived normal {have:?} is {d:.3}° from {:?}",
                        rot * n
                    );
                }
            }
            eprintln!(
                "{what}: {checked} of {total} corners came from smoothing; re-derived within {worst:.3}°"
            );
            if computed {
                assert_eq!(checked, total, "{what}");
            }
        } else {
            let gn = got
                .normals
                .as_ref()
                .unwrap_or_else(|| panic!("{what}: no normals"));
            for (t, (a, b)) in scene.mesh.triangles.iter().zip(&got.triangles).enumerate() {
                for k in 0..3 {
                    let n = src_n[a[k] as usize];
                    if n == DVec3::ZERO {
                        continue;
                    }
                    let have = gn[b[k] as usize];
                    assert!(
                        (have - rot * n).length() < 1e-6,
                        "{what}: triangle {t} corner {k}: normal {have:?}, expected {:?}",
                        rot * n
                    );
                }
            }
        }
    }
}

#[test]
fn every_scene_and_model_round_trips_in_every_format() {
    let dir = tmp_dir("roundtrip");
    for spec in all_scenes() {
        let (scene, _) = resolve(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
        check_round_trip(&spec, &scene, &dir);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn smoothed_normals_are_checked_almost_everywhere_on_smooth_scenes() {
    // The oracle is not vacuous: on the smooth primitives nearly every corner is checked.
    for name in ["sphere", "sphere_fine", "torus", "icosphere"] {
        let (scene, _) = resolve(name).expect("built-in");
        let s = smoothed_corners(&scene.mesh);
        let n = s.iter().flatten().filter(|b| **b).count();
        assert!(
            n * 100 >= s.len() * 3 * 99,
            "{name}: only {n} of {} corners",
            s.len() * 3
        );
    }
}

/// Each 3DS object's (vertex count, face count), read with a chunk walker of our own.
fn objects_3ds(bytes: &[u8]) -> Vec<(usize, usize)> {
    fn walk(data: &[u8], f: &mut dyn FnMut(u16, &[u8])) {
        let mut p = 0;
        while p + 6 <= data.len() {
            let id = u16::from_le_bytes([data[p], data[p + 1]]);
            let len =
                u32::from_le_bytes([data[p + 2], data[p + 3], data[p + 4], data[p + 5]]) as usize;
            assert!(
                len >= 6 && p + len <= data.len(),
                "chunk 0x{id:04X} overruns"
            );
            f(id, &data[p + 6..p + len]);
            p += len;
        }
    }
    let mut out = Vec::new();
    walk(bytes, &mut |id, main| {
        assert_eq!(id, 0x4D4D);
        walk(main, &mut |id, ed| {
            if id != 0x3D3D {
                return;
            }
            walk(ed, &mut |id, ob| {
                if id != 0x4000 {
                    return;
                }
                let nul = ob.iter().position(|&b| b == 0).expect("object name");
                assert!(nul <= 10, "object names fit 3D Studio's 10 characters");
                walk(&ob[nul + 1..], &mut |id, tm| {
                    if id != 0x4100 {
                        return;
                    }
                    let (mut v, mut f) = (0, 0);
                    walk(tm, &mut |id, c| match id {
                        0x4110 => v = u16::from_le_bytes([c[0], c[1]]) as usize,
                        0x4120 => f = u16::from_le_bytes([c[0], c[1]]) as usize,
                        _ => {}
                    });
                    out.push((v, f));
                });
            });
        });
    });
    out
}

#[test]
fn fine_scenes_split_into_3ds_objects_within_the_u16_limits() {
    let dir = tmp_dir("split");
    for name in ["teapot_fine", "sphere_fine"] {
        let (scene, _) = resolve(name).expect("built-in");
        assert!(
            scene.mesh.triangles.len() > 65_535,
            "{name} is fine enough to need a split"
        );
        let (path, _) = export_to(&scene, &dir, name, "3ds", false);
        let objs = objects_3ds(&std::fs::read(&path).expect("written"));
        assert!(objs.len() >= 2, "{name}: {objs:?}");
        for &(v, f) in &objs {
            assert!(v <= 65_535 && f <= 65_535 && f > 0, "{name}: {objs:?}");
        }
        let faces: usize = objs.iter().map(|o| o.1).sum();
        assert_eq!(faces, scene.mesh.triangles.len(), "{name}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn exports_stand_upright_in_the_target_convention() {
    let dir = tmp_dir("upright");
    // Built-ins are y-up: 3DS puts their height on z, OBJ keeps it on y.
    let (scene, _) = resolve("teapot").expect("built-in");
    let (lo, hi) = scene.mesh.bounds();
    let (p3, _) = export_to(&scene, &dir, "teapot", "3ds", false);
    let (l3, h3) = load_mesh(&p3).expect("loads").mesh.bounds();
    assert!(
        (h3.z - l3.z - (hi.y - lo.y)).abs() < 1e-5,
        "3DS z extent is the teapot's height"
    );
    assert!(
        (l3.z - lo.y).abs() < 1e-5,
        "the teapot stands on z = its lowest y"
    );
    let (po, _) = export_to(&scene, &dir, "teapot", "obj", false);
    let (lo_o, hi_o) = load_mesh(&po).expect("loads").mesh.bounds();
    assert!((hi_o - hi).abs().max_element() < 1e-5 && (lo_o - lo).abs().max_element() < 1e-5);
    // A z-up scene (camera.up = +z): 3DS is unrotated, OBJ rotates its z onto y.
    let json = dir.join("zup.json");
    std::fs::write(
        &json,
        r#"{"object": {"primitive": "teapot"}, "transform": {"rotate_deg": [90, 0, 0]}, "camera": {"up": [0, 0, 1], "direction": [0.5, -1, 0.45]}}"#,
    )
    .expect("write scene");
    let (z, _) = resolve(json.to_str().expect("utf-8")).expect("z-up scene");
    let (zlo, zhi) = z.mesh.bounds();
    let (p3, r3) = export_to(&z, &dir, "zup", "3ds", false);
    assert_eq!(r3, DMat3::IDENTITY);
    let (l3, h3) = load_mesh(&p3).expect("loads").mesh.bounds();
    assert!((h3 - zhi).abs().max_element() < 1e-5 && (l3 - zlo).abs().max_element() < 1e-5);
    let (po, _) = export_to(&z, &dir, "zup", "obj", false);
    let (lo_o, hi_o) = load_mesh(&po).expect("loads").mesh.bounds();
    assert!(
        (hi_o.y - lo_o.y - (zhi.z - zlo.z)).abs() < 1e-5,
        "OBJ height is the scene's z extent"
    );
    // ... and it is the built-in teapot again, upright (same box as the y-up export).
    assert!((hi_o - hi).abs().max_element() < 1e-5 && (lo_o - lo).abs().max_element() < 1e-5);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn material_colours_are_written() {
    let dir = tmp_dir("material");
    let (scene, _) = resolve("teapot").expect("built-in");
    let (po, _) = export_to(&scene, &dir, "teapot", "obj", false);
    let obj = std::fs::read_to_string(&po).expect("obj");
    assert!(
        obj.contains("mtllib teapot.mtl\n") && obj.contains("usemtl teapot\n"),
        "{}",
        &obj[..200]
    );
    let mtl = std::fs::read_to_string(dir.join("teapot.mtl")).expect("the .mtl beside the .obj");
    let kd: Vec<f64> = mtl
        .lines()
        .find_map(|l| l.strip_prefix("Kd "))
        .expect("Kd line")
        .split_whitespace()
        .map(|w| w.parse().expect("number"))
        .collect();
    for (c, ii) in kd.iter().zip(scene.ii) {
        assert!((c - scene.material.kd * ii / 255.0).abs() < 1e-6, "{mtl}");
    }
    assert!(mtl.contains(&format!("Ns {}\n", scene.material.n)), "{mtl}");
    // The loader finds the library and the material: no material warning.
    let loaded = load_mesh(&po).expect("loads");
    assert!(
        loaded.warnings.iter().all(|w| !w.contains("material")),
        "{:?}",
        loaded.warnings
    );
    // 3DS: the material block 0xAFFF with its diffuse colour 0xA020 > 0x0011, and 0x4130.
    let (p3, _) = export_to(&scene, &dir, "teapot", "3ds", false);
    let b = std::fs::read(&p3).expect("3ds");
    let find = |id: u16| b.windows(2).position(|w| w == id.to_le_bytes());
    let d = find(0xA020).expect("diffuse chunk");
    let rgb = &b[d + 12..d + 15];
    let want: Vec<u8> = scene
        .ii
        .iter()
        .map(|v| (scene.material.kd * v).round() as u8)
        .collect();
    assert_eq!(rgb, &want[..]);
    assert!(find(0xAFFF).is_some() && find(0x4130).is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

fn have_assimp() -> bool {
    let ok = Command::new("assimp")
        .arg("version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "assimp is not installed and CI=true: .ci/run installs assimp-utils"
        );
        eprintln!("SKIP: assimp not found (apt-get install assimp-utils); the independent reader was not run");
    }
    ok
}

/// (faces, min, max) from `assimp info -r` (raw import, no post-processing).
fn assimp_info(path: &Path) -> (usize, DVec3, DVec3) {
    let o = Command::new("assimp")
        .arg("info")
        .arg(path)
        .arg("-r")
        .output()
        .expect("assimp runs");
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "assimp info {}: {text}", path.display());
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.trim_start().strip_prefix(key))
            .unwrap_or_else(|| panic!("assimp info {}: no `{key}` in {text}", path.display()))
            .trim()
            .to_string()
    };
    let point = |key: &str| {
        let v: Vec<f64> = field(key)
            .trim_matches(|c| c == '(' || c == ')')
            .split_whitespace()
            .map(|w| w.parse().expect("number"))
            .collect();
        DVec3::new(v[0], v[1], v[2])
    };
    let faces = field("Faces:").parse().expect("face count");
    (faces, point("Minimum point"), point("Maximum point"))
}

#[test]
fn assimp_reads_the_same_faces_and_bounding_box() {
    if !have_assimp() {
        return;
    }
    let dir = tmp_dir("assimp");
    for spec in all_scenes() {
        let (scene, _) = resolve(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
        for (ext, ascii) in VARIANTS {
            let (path, rot) = export_to(&scene, &dir, &short(&spec), ext, ascii);
            let (faces, lo, hi) = assimp_info(&path);
            let what = path.display().to_string();
            assert_eq!(
                faces,
                scene.mesh.triangles.len(),
                "{what}: assimp's face count"
            );
            // The box of the written f32 positions; assimp turns 3DS's z-up into its own y-up,
            // (x, y, z) -> (x, z, -y), so a 3DS export must come back as the OBJ one does.
            let mut wlo = DVec3::splat(f64::INFINITY);
            let mut whi = DVec3::splat(f64::NEG_INFINITY);
            for p in &scene.mesh.positions {
                let q = f32_of(rot * *p).map(f64::from);
                let q = if ext == "3ds" {
                    DVec3::new(q[0], q[2], -q[1])
                } else {
                    DVec3::from_array(q)
                };
                wlo = wlo.min(q);
                whi = whi.max(q);
            }
            let tol = 1e-5 * whi.abs().max(wlo.abs()).max_element().max(1.0);
            assert!(
                (lo - wlo).abs().max_element() <= tol && (hi - whi).abs().max_element() <= tol,
                "{what}: assimp's box {lo:?}..{hi:?}, expected {wlo:?}..{whi:?}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_exports_and_refuses_what_it_cannot_write() {
    let bin = env!("CARGO_BIN_EXE_shadesim");
    let dir = tmp_dir("cli");
    let out = dir.join("cube.obj");
    let o = Command::new(bin)
        .args(["export", "--scene", "cube", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.is_file() && dir.join("cube.mtl").is_file());
    for (args, needle) in [
        (
            vec!["--out", "x.stl"],
            "the extension must be .3ds, .obj or .ply",
        ),
        (
            vec!["--out", "x.obj", "--ascii"],
            "--ascii applies only to .ply",
        ),
        (
            vec!["--scene", "no_such_scene", "--out", "x.ply"],
            "neither a built-in scene",
        ),
    ] {
        let o = Command::new(bin)
            .arg("export")
            .args(&args)
            .current_dir(&dir)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle) && err.lines().count() == 1,
            "{args:?}: {err}"
        );
        assert!(
            !dir.join("x.obj").exists()
                && !dir.join("x.ply").exists()
                && !dir.join("x.stl").exists()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn invalid_models_are_refused_with_one_line_and_nothing_written() {
    let bin = env!("CARGO_BIN_EXE_shadesim");
    let dir = tmp_dir("invalid");
    let mut n = 0;
    for e in std::fs::read_dir(models().join("invalid")).expect("invalid models") {
        let path = e.expect("entry").path();
        if MeshFormat::from_path(&path).is_none() {
            continue;
        }
        n += 1;
        let out = dir.join("out.obj");
        let o = Command::new(bin)
            .args(["export", "--scene"])
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        let name = path
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        let last = err.lines().last().unwrap_or_default();
        assert!(
            last.starts_with("error: ") && last.contains(&name),
            "{name}: {err}"
        );
        assert!(
            !out.exists() && !dir.join("out.mtl").exists(),
            "{name}: output written"
        );
    }
    assert!(n >= 5, "only {n} invalid models");
    let _ = std::fs::remove_dir_all(&dir);
}
