//! Every model in tests/data/models loads with pinned counts and warnings; every file in
//! tests/data/models/invalid is refused with a message naming it; normals are sane.

use std::path::{Path, PathBuf};

use glam::DVec3;
use shadesim::scene::file::resolve;
use shadesim::scene::load::{load_mesh, parse_mesh, LoadError, MeshFormat};
use shadesim::scene::normals::{compute_normals, sanitize_normals, NormalWeighting};
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::scene::Mesh;

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/models")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("data folder readable")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.is_file() && MeshFormat::from_path(p).is_some())
        .collect();
    v.sort();
    v
}

fn name(p: &Path) -> String {
    p.file_name()
        .expect("file name")
        .to_string_lossy()
        .into_owned()
}

fn assert_normals_sane(what: &str, m: &Mesh) {
    let n = m
        .normals
        .as_ref()
        .unwrap_or_else(|| panic!("{what}: no normals"));
    assert_eq!(n.len(), m.positions.len(), "{what}");
    for (i, v) in n.iter().enumerate() {
        assert!(
            v.is_finite() && (*v == DVec3::ZERO || (v.length() - 1.0).abs() < 1e-9),
            "{what}: normal {i} = {v:?} is neither unit nor zero"
        );
    }
}

/// (file, vertices, triangles, file normals?, smoothing groups?, warnings that must appear).
type Row = (
    &'static str,
    usize,
    usize,
    bool,
    bool,
    &'static [&'static str],
);

const EXPECTED: &[Row] = &[
    ("RotatingCube.3DS", 26, 12, false, true, &[]),
    (
        "Wuson.ply",
        11184,
        3732,
        true,
        false,
        &["header line 3 ('Created by Blender3D"],
    ),
    ("WusonOBJ.obj", 2117, 3732, true, true, &[]),
    (
        "box.obj",
        8,
        12,
        false,
        false,
        &["material 'Default' is used but never defined"],
    ),
    ("cube.ply", 8, 12, false, false, &[]),
    ("cube_binary.ply", 8, 12, false, false, &[]),
    ("cubes_with_alpha.3DS", 130, 60, false, true, &[]),
    ("fels.3ds", 386, 768, false, false, &[]),
    (
        "spider.obj",
        918,
        1368,
        true,
        true,
        &[
            "material library 'spider.mtl' was not found",
            "32 of 918 file normals were zero or not finite",
        ],
    ),
    ("test1.3ds", 288, 108, false, true, &[]),
];

#[test]
fn every_model_loads_with_pinned_counts_and_warnings() {
    let files = files_in(&models());
    let names: Vec<String> = files.iter().map(|p| name(p)).collect();
    let expected: Vec<&str> = EXPECTED.iter().map(|r| r.0).collect();
    assert_eq!(
        names, expected,
        "the model folder changed; pin the new files"
    );
    for (p, &(file, nv, nt, has_n, has_s, warns)) in files.iter().zip(EXPECTED) {
        let l = load_mesh(p).unwrap_or_else(|e| panic!("{e}"));
        println!(
            "{file}: {} vertices, {} triangles, warnings {:?}",
            l.mesh.positions.len(),
            l.mesh.triangles.len(),
            l.warnings
        );
        l.mesh.validate().unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(l.mesh.positions.len(), nv, "{file} vertices");
        assert_eq!(l.mesh.triangles.len(), nt, "{file} triangles");
        assert_eq!(l.mesh.normals.is_some(), has_n, "{file} normals");
        assert_eq!(l.mesh.smoothing.is_some(), has_s, "{file} smoothing");
        assert_eq!(l.warnings.len(), warns.len(), "{file}: {:?}", l.warnings);
        for w in warns {
            assert!(
                l.warnings.iter().any(|x| x.contains(w)),
                "{file}: no warning {w:?} in {:?}",
                l.warnings
            );
        }
        if has_n {
            assert_normals_sane(file, &l.mesh);
        }
        // Computed normals, both weightings, with and without groups: unit or zero.
        for wgt in [NormalWeighting::Angle, NormalWeighting::Area] {
            let c = compute_normals(&l.mesh, wgt, 30.0);
            c.validate().unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!(c.triangles.len(), nt);
            assert!(c.positions.len() >= l.mesh.triangles.iter().flatten().max().map_or(0, |_| 1));
            assert_normals_sane(file, &c);
        }
        // In-memory parsing gives the same mesh (OBJ differs only in material look-ups).
        let bytes = std::fs::read(p).expect("readable");
        let fmt = MeshFormat::from_path(p).expect("known extension");
        let m = parse_mesh(&bytes, fmt, file).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.mesh, l.mesh, "{file}");
    }
}

#[test]
fn every_invalid_file_is_refused_naming_it() {
    let files = files_in(&models().join("invalid"));
    assert_eq!(files.len(), 6);
    for p in files {
        let file = name(&p);
        let e = load_mesh(&p).expect_err(&file).to_string();
        println!("{e}");
        assert!(e.contains(&file), "{e}");
        let bytes = std::fs::read(&p).expect("readable");
        let fmt = MeshFormat::from_path(&p).expect("known extension");
        let e2 = parse_mesh(&bytes, fmt, &file).expect_err(&file).to_string();
        assert!(e2.starts_with(&format!("{file}: ")), "{e2}");
    }
}

#[test]
fn invalid_obj_messages_say_what_and_where() {
    let dir = models().join("invalid");
    let e = load_mesh(&dir.join("malformed.obj"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("line 23") && e.contains("index 12 is out of range"),
        "{e}"
    );
    let e = load_mesh(&dir.join("malformed2.obj"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("line 23") && e.contains("at least 3 vertices but has 0"),
        "{e}"
    );
    let e = parse_mesh(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
        MeshFormat::Obj,
        "z.obj",
    )
    .expect_err("index 0")
    .to_string();
    assert!(e.contains("index 0 is invalid"), "{e}");
    let e = load_mesh(&dir.join("crash-30d6d0f7c529b3b66b4131700b7a4580cd7082df.ply"))
        .expect_err("refused")
        .to_string();
    assert!(e.contains("end_header"), "{e}");
    for f in ["empty.obj", "empty.ply", "empty.3ds"] {
        let e = load_mesh(&dir.join(f)).expect_err(f).to_string();
        assert!(e.ends_with("the file is empty"), "{e}");
    }
}

fn refuse(bytes: &[u8], fmt: MeshFormat, needle: &str) {
    let e = parse_mesh(bytes, fmt, "synthetic")
        .expect_err(needle)
        .to_string();
    assert!(e.starts_with("synthetic: ") && e.contains(needle), "{e}");
}

#[test]
fn obj_refusals_and_tolerances() {
    refuse(
        b"v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        MeshFormat::Obj,
        "not finite",
    );
    refuse(
        b"v 0 0 inf\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        MeshFormat::Obj,
        "not finite",
    );
    // Issue 20: a byte that is not UTF-8 where a number stands is refused, naming the line.
    refuse(
        b"v 0 0 0\nv 1 \xff 0\n",
        MeshFormat::Obj,
        "line 2: '\u{FFFD}' is not a number (it holds a byte that is not UTF-8 text)",
    );
    refuse(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
        MeshFormat::Obj,
        "index -4 is out of range",
    );
    refuse(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n",
        MeshFormat::Obj,
        "has 2",
    );
    refuse(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2 3\n",
        MeshFormat::Obj,
        "normal index 1 is out of range",
    );
    refuse(b"v 0 0 0\nv 1 0 0\n", MeshFormat::Obj, "no faces");
    refuse(
        b"# only a comment\n",
        MeshFormat::Obj,
        "no vertices and no faces",
    );
    refuse(b"v 0 0 x\n", MeshFormat::Obj, "'x' is not a number");
    // Relative indices, quads, groups, CRLF and comments are fine.
    let ok = parse_mesh(
        b"o a\r\nv 0 0 0\r\nv 1 0 0\r\nv 1 1 0 # c\r\nv 0 1 0\r\ng b\r\nf -4 -3 -2 -1\r\nl 1 2\r\n",
        MeshFormat::Obj,
        "ok.obj",
    )
    .expect("loads");
    assert_eq!(ok.mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(
        ok.warnings,
        vec!["unsupported statements were ignored: l".to_string()]
    );
}

fn ply_cube(format: &str, body: &[u8], vcount: &str) -> Vec<u8> {
    let mut v = format!(
        "ply\nformat {format} 1.0\nelement vertex {vcount}\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    v.extend_from_slice(body);
    v
}

#[test]
fn ply_refusals_and_byte_orders() {
    let tri = [[0.0f64, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    for (fmt, big) in [("binary_little_endian", false), ("binary_big_endian", true)] {
        let mut body = Vec::new();
        for p in tri {
            for c in p {
                body.extend(if big {
                    c.to_be_bytes()
                } else {
                    c.to_le_bytes()
                });
            }
        }
        body.push(3);
        for i in 0i32..3 {
            body.extend(if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
        let m = parse_mesh(&ply_cube(fmt, &body, "3"), MeshFormat::Ply, "t.ply").expect(fmt);
        assert_eq!(m.mesh.positions[1], DVec3::X, "{fmt}");
        assert_eq!(m.mesh.triangles, vec![[0, 1, 2]], "{fmt}");
        // Truncated by one byte.
        refuse(
            &ply_cube(fmt, &body[..body.len() - 1], "3"),
            MeshFormat::Ply,
            "ends early",
        );
    }
    let ok = b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    assert!(parse_mesh(&ply_cube("ascii", ok, "3"), MeshFormat::Ply, "a.ply").is_ok());
    refuse(
        &ply_cube("ascii", b"0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n", "3"),
        MeshFormat::Ply,
        "non-finite",
    );
    refuse(
        &ply_cube("ascii", b"0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "3"),
        MeshFormat::Ply,
        "refers to vertex 3",
    );
    refuse(
        &ply_cube("ascii", b"0 0 0\n1 0 0\n0 1 \xe9\n3 0 1 2\n", "3"),
        MeshFormat::Ply,
        "in property 'z' of vertex 2 is not a number (it holds a byte that is not ASCII)",
    );
    refuse(
        &ply_cube("ascii", ok, "1099511627776"),
        MeshFormat::Ply,
        "claims 1099511627776",
    );
    refuse(
        &ply_cube("ascii", b"0 0 0\n1 0 0\n0 1 0\n", "3"),
        MeshFormat::Ply,
        "",
    );
    refuse(
        b"ply\nformat ascii 1.0\nend_header\n",
        MeshFormat::Ply,
        "no vertex element",
    );
    refuse(b"plx\n", MeshFormat::Ply, "magic");
    refuse(
        b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nelement vertex 0\nend_header\n",
        MeshFormat::Ply,
        "a second 'vertex' element",
    );
}

/// A 3DS file with one object holding the given vertices and faces (+ optional smoothing).
fn tds(verts: &[[f32; 3]], faces: &[[u16; 3]], smooth: Option<&[u32]>) -> Vec<u8> {
    fn chunk(id: u16, body: &[u8]) -> Vec<u8> {
        let mut v = id.to_le_bytes().to_vec();
        v.extend(((body.len() + 6) as u32).to_le_bytes());
        v.extend_from_slice(body);
        v
    }
    let mut vb = (verts.len() as u16).to_le_bytes().to_vec();
    for v in verts {
        for c in v {
            vb.extend(c.to_le_bytes());
        }
    }
    let mut fb = (faces.len() as u16).to_le_bytes().to_vec();
    for f in faces {
        for i in f {
            fb.extend(i.to_le_bytes());
        }
        fb.extend(0u16.to_le_bytes());
    }
    if let Some(s) = smooth {
        let sb: Vec<u8> = s.iter().flat_map(|g| g.to_le_bytes()).collect();
        fb.extend(chunk(0x4150, &sb));
    }
    // A local-axes chunk that would move everything if applied.
    let axes: Vec<u8> = [1f32, 0., 0., 0., 1., 0., 0., 0., 1., 100., 100., 100.]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let mut tm = chunk(0x4110, &vb);
    tm.extend(chunk(0x4120, &fb));
    tm.extend(chunk(0x4160, &axes));
    let mut ob = b"box\0".to_vec();
    ob.extend(chunk(0x4100, &tm));
    chunk(0x4D4D, &chunk(0x3D3D, &chunk(0x4000, &ob)))
}

#[test]
fn tds_synthetic_reads_world_space_and_refuses_bad_indices() {
    let verts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let m = parse_mesh(
        &tds(&verts, &[[0, 1, 2]], Some(&[1])),
        MeshFormat::ThreeDs,
        "t.3ds",
    )
    .expect("loads");
    assert_eq!(m.mesh.positions[1], DVec3::X, "0x4160 must not be applied");
    assert_eq!(m.mesh.smoothing, Some(vec![1]));
    refuse(
        &tds(&verts, &[[0, 1, 3]], None),
        MeshFormat::ThreeDs,
        "refers to vertex [0, 1, 3]",
    );
    let nan = [[0.0, 0.0, f32::NAN], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    refuse(
        &tds(&nan, &[[0, 1, 2]], None),
        MeshFormat::ThreeDs,
        "non-finite",
    );
    refuse(&tds(&verts, &[], None), MeshFormat::ThreeDs, "has faces");
    let good = tds(&verts, &[[0, 1, 2]], None);
    refuse(&good[..good.len() - 1], MeshFormat::ThreeDs, "claims");
    refuse(
        b"\x01\x00\x06\x00\x00\x00",
        MeshFormat::ThreeDs,
        "not the 3DS main chunk",
    );
    refuse(b"MM\x06\x00", MeshFormat::ThreeDs, "too short");
}

#[test]
fn rotating_cube_3ds_corners_split_by_smoothing_groups() {
    let l = load_mesh(&models().join("RotatingCube.3DS")).expect("loads");
    let c = compute_normals(&l.mesh, NormalWeighting::Angle, 180.0);
    assert_normals_sane("RotatingCube.3DS", &c);
    // A box whose six sides are in six different groups: each of its 8 corner positions
    // (the file duplicates some at texture seams) ends up with exactly three normals.
    assert_eq!(
        l.mesh.smoothing,
        Some(vec![2, 2, 4, 4, 8, 8, 16, 16, 32, 32, 64, 64])
    );
    let mut per_pos: std::collections::BTreeMap<[u64; 3], std::collections::BTreeSet<[u64; 3]>> =
        Default::default();
    for (p, n) in c.positions.iter().zip(c.normals.as_ref().expect("normals")) {
        per_pos
            .entry(p.to_array().map(f64::to_bits))
            .or_default()
            .insert(n.to_array().map(f64::to_bits));
    }
    assert_eq!(per_pos.len(), 8);
    assert!(per_pos.values().all(|s| s.len() == 3), "{per_pos:?}");
    // Smoothed over everything instead, each corner has one normal.
    let mut smooth = l.mesh.clone();
    smooth.smoothing = None;
    let s = compute_normals(&smooth, NormalWeighting::Angle, 180.0);
    let mut normals_at: std::collections::BTreeMap<[u64; 3], std::collections::BTreeSet<[u64; 3]>> =
        Default::default();
    for (p, n) in s.positions.iter().zip(s.normals.as_ref().expect("normals")) {
        normals_at
            .entry(p.to_array().map(f64::to_bits))
            .or_default()
            .insert(n.to_array().map(f64::to_bits));
    }
    assert!(normals_at.values().all(|s| s.len() == 1), "{normals_at:?}");
}

#[test]
fn file_normals_are_unit_and_sanitize_is_idempotent() {
    let mut l = load_mesh(&models().join("Wuson.ply")).expect("loads");
    assert_normals_sane("Wuson.ply", &l.mesh);
    let before = l.mesh.clone();
    sanitize_normals(&mut l.mesh);
    for (a, b) in before
        .normals
        .iter()
        .flatten()
        .zip(l.mesh.normals.iter().flatten())
    {
        assert!((*a - *b).length() < 1e-15);
    }
}

#[test]
fn format_detection_and_file_errors() {
    assert_eq!(
        MeshFormat::from_path(Path::new("a/B.3DS")),
        Some(MeshFormat::ThreeDs)
    );
    assert_eq!(
        MeshFormat::from_path(Path::new("x.Obj")),
        Some(MeshFormat::Obj)
    );
    assert_eq!(
        MeshFormat::from_path(Path::new("x.PLY")),
        Some(MeshFormat::Ply)
    );
    assert_eq!(MeshFormat::from_path(Path::new("x.stl")), None);
    let e = load_mesh(Path::new("nowhere/x.stl")).expect_err("unknown");
    assert!(matches!(e, LoadError::UnknownFormat { .. }) && e.to_string().contains("x.stl"));
    let e = load_mesh(Path::new("nowhere/missing.obj")).expect_err("missing");
    assert!(
        matches!(e, LoadError::Io { .. }) && e.to_string().starts_with("nowhere/missing.obj: ")
    );
}

// ---- Issue 20: names and comments in other encodings -------------------------------------

const SQUARE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

#[test]
fn obj_names_and_comments_in_other_encodings_load() {
    let plain = parse_mesh(SQUARE_OBJ.as_bytes(), MeshFormat::Obj, "u.obj").expect("utf-8");
    // Latin-1 "café", GBK "你好" (C4 E3 BA C3), Shift-JIS "テスト" (83 65 83 58 83 67),
    // Windows-1252 curly quotes (93 94): in comments, object, group and material names.
    let mut f = b"# caf\xe9 \x93quoted\x94\no caf\xe9\ng \xc4\xe3\xba\xc3\n".to_vec();
    f.extend_from_slice(b"usemtl \x83\x65\x83\x58\x83\x67\n");
    f.extend_from_slice(SQUARE_OBJ.as_bytes());
    f.extend_from_slice(b"# \xc4\xe3 trailing comment\n");
    let l = parse_mesh(&f, MeshFormat::Obj, "names.obj").expect("loads");
    assert_eq!(l.mesh, plain.mesh);
    let enc: Vec<&String> = l
        .warnings
        .iter()
        .filter(|w| w.contains("not UTF-8"))
        .collect();
    assert_eq!(enc.len(), 1, "one warning per file: {:?}", l.warnings);
    assert!(enc[0].starts_with("line 2 "), "{}", enc[0]);
    // Bad bytes only in comments: nothing to warn about.
    let mut c = b"# \xe9\xe9\n".to_vec();
    c.extend_from_slice(SQUARE_OBJ.as_bytes());
    let l = parse_mesh(&c, MeshFormat::Obj, "c.obj").expect("loads");
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    // Where a keyword or a number must stand, the byte is an error naming the line.
    refuse(
        b"v 0 0 0\nv 1 0 0\nv\xe9 0 1 0\nf 1 2 3\n",
        MeshFormat::Obj,
        "line 3: the statement keyword holds a byte that is not UTF-8 text",
    );
    refuse(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\xb2\n",
        MeshFormat::Obj,
        "line 4: face vertex index '3\u{FFFD}' is not an integer (it holds a byte",
    );
}

#[test]
fn ply_and_3ds_names_in_other_encodings_load() {
    let body = b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    let mut h = b"ply\nformat ascii 1.0\ncomment Cr\xe9\xe9 par \x93me\x94\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n".to_vec();
    h.extend_from_slice(b"element face 1\nproperty list uchar int vertex_indices\n");
    h.extend_from_slice(b"element \xc4\xe3\xba\xc3 0\nproperty float caf\xe9\nend_header\n");
    h.extend_from_slice(body);
    let l = parse_mesh(&h, MeshFormat::Ply, "n.ply").expect("loads");
    assert_eq!(l.mesh.triangles, vec![[0, 1, 2]]);
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    assert!(
        l.warnings[0].starts_with("header line 10 "),
        "{:?}",
        l.warnings
    );
    refuse(
        b"ply\nformat ascii 1.0\nelement vertex 3\xb3\nend_header\n",
        MeshFormat::Ply,
        "header line 3: element 'vertex' has no valid count",
    );
    refuse(
        b"ply\nformat ascii 1.0\n\xe9lement vertex 3\nend_header\n",
        MeshFormat::Ply,
        "header line 3: the keyword holds a byte that is not UTF-8 text",
    );
    // 3DS object names are C strings in the exporter's code page.
    let verts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let one = tds(&verts, &[[0, 1, 2]], None);
    let named = tds_named(&[b"\xc4\xe3\xba\xc3", b"\x83\x65\x83\x58"], &verts);
    let m = parse_mesh(&named, MeshFormat::ThreeDs, "n.3ds").expect("loads");
    assert_eq!(m.mesh.triangles.len(), 2);
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(m.warnings[0].contains("not UTF-8"), "{:?}", m.warnings);
    let m = parse_mesh(&one, MeshFormat::ThreeDs, "one.3ds").expect("loads");
    assert!(m.warnings.is_empty());
}

/// A 3DS file of one triangle object per name.
fn tds_named(names: &[&[u8]], verts: &[[f32; 3]]) -> Vec<u8> {
    fn chunk(id: u16, body: &[u8]) -> Vec<u8> {
        let mut v = id.to_le_bytes().to_vec();
        v.extend(((body.len() + 6) as u32).to_le_bytes());
        v.extend_from_slice(body);
        v
    }
    let mut ed = Vec::new();
    for name in names {
        let mut vb = (verts.len() as u16).to_le_bytes().to_vec();
        vb.extend(verts.iter().flatten().flat_map(|c| c.to_le_bytes()));
        let mut fb = 1u16.to_le_bytes().to_vec();
        for i in [0u16, 1, 2, 0] {
            fb.extend(i.to_le_bytes());
        }
        let mut tm = chunk(0x4110, &vb);
        tm.extend(chunk(0x4120, &fb));
        let mut ob = name.to_vec();
        ob.push(0);
        ob.extend(chunk(0x4100, &tm));
        ed.extend(chunk(0x4000, &ob));
    }
    chunk(0x4D4D, &chunk(0x3D3D, &ed))
}

// ---- Issue 20: concave polygons -----------------------------------------------------------

/// An OBJ file of the given polygons over the given 2-D corners (z = 0).
fn obj_of(corners: &[(f64, f64)], faces: &[&[usize]]) -> String {
    let mut s = String::new();
    for (x, y) in corners {
        s += &format!("v {x} {y} 0\n");
    }
    for f in faces {
        s += "f";
        for i in *f {
            s += &format!(" {}", i + 1);
        }
        s += "\n";
    }
    s
}

/// An L listed from (2,0), a corner that does not see (1,2); and a comb of three teeth, from
/// whose corners none sees all the others.
const L_CORNERS: &[(f64, f64)] = &[(2., 0.), (2., 1.), (1., 1.), (1., 2.), (0., 2.), (0., 0.)];
const COMB_CORNERS: &[(f64, f64)] = &[
    (0., 0.),
    (5., 0.),
    (5., 3.),
    (4., 3.),
    (4., 1.),
    (3., 1.),
    (3., 3.),
    (2., 3.),
    (2., 1.),
    (1., 1.),
    (1., 3.),
    (0., 3.),
];

fn signed_area(m: &Mesh, t: &[u32; 3]) -> f64 {
    let p = t.map(|i| m.positions[i as usize]);
    (p[1] - p[0]).cross(p[2] - p[0]).z * 0.5
}

#[test]
fn concave_polygons_are_ear_clipped_not_fanned() {
    for (corners, area) in [(L_CORNERS, 3.0), (COMB_CORNERS, 11.0)] {
        let all: Vec<usize> = (0..corners.len()).collect();
        let text = obj_of(corners, &[&all]);
        let l = parse_mesh(text.as_bytes(), MeshFormat::Obj, "poly.obj").expect("loads");
        assert_eq!(l.mesh.triangles.len(), corners.len() - 2);
        assert!(l.warnings.is_empty(), "{:?}", l.warnings);
        let mut sum = 0.0;
        for t in &l.mesh.triangles {
            let a = signed_area(&l.mesh, t);
            assert!(a > 0.0, "triangle {t:?} is back-facing or empty");
            sum += a;
        }
        assert!((sum - area).abs() < 1e-12, "area {sum}, not {area}");
        // The same polygon as PLY gives the same triangles.
        let mut ply = format!(
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
            corners.len()
        );
        for (x, y) in corners {
            ply += &format!("{x} {y} 0\n");
        }
        ply += &format!("{}", corners.len());
        for i in &all {
            ply += &format!(" {i}");
        }
        ply += "\n";
        let p = parse_mesh(ply.as_bytes(), MeshFormat::Ply, "poly.ply").expect("loads");
        assert_eq!(p.mesh.triangles, l.mesh.triangles);
        // Slightly non-planar (±2% of the size along z): still every triangle faces +z.
        let bent: String = text
            .lines()
            .enumerate()
            .map(|(i, line)| match line.strip_suffix(" 0") {
                Some(v) => format!("{v} {}\n", if i % 2 == 0 { 0.05 } else { -0.05 }),
                None => format!("{line}\n"),
            })
            .collect();
        let b = parse_mesh(bent.as_bytes(), MeshFormat::Obj, "bent.obj").expect("loads");
        assert_eq!(b.mesh.triangles, l.mesh.triangles);
    }
    // Convex polygons keep the fan from the first corner.
    let l = parse_mesh(
        obj_of(
            &[(0., 0.), (2., 0.), (3., 1.), (2., 2.), (0., 2.)],
            &[&[0, 1, 2, 3, 4]],
        )
        .as_bytes(),
        MeshFormat::Obj,
        "convex.obj",
    )
    .expect("loads");
    assert_eq!(l.mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    // A bow tie and a polygon folded onto a line load without panic, with one warning.
    let l = parse_mesh(
        obj_of(
            &[(0., 0.), (1., 1.), (1., 0.), (0., 1.), (2., 0.), (3., 3.)],
            &[&[0, 1, 2, 3, 4, 5], &[0, 4, 2, 1]],
        )
        .as_bytes(),
        MeshFormat::Obj,
        "bad.obj",
    )
    .expect("loads");
    assert!(l.mesh.triangles.len() <= 6);
    assert!(l.warnings.len() <= 1, "{:?}", l.warnings);
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadesim-loaders-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Renders `obj` with the reference model, flat, Gouraud and Phong, through a camera looking
/// straight at z = 0 and through the automatic one; returns the images and asserts that no
/// triangle was culled as back-facing.
fn render_obj(dir: &Path, file: &str, obj: &str) -> Vec<Vec<[u8; 3]>> {
    use shadesim::hw::Functional;
    use shadesim::raster::reference;
    use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};
    std::fs::write(dir.join(file), obj).expect("write obj");
    let json = dir.join(format!("{file}.json"));
    std::fs::write(
        &json,
        format!(
            r#"{{"object": {{"mesh": "{file}"}}, "resolution": [96, 64],
                "camera": {{"eye": [2.5, 1.5, 10], "target": [2.5, 1.5, 0], "up": [0, 1, 0],
                            "projection": {{"type": "orthographic", "half_height": 1.75}}}}}}"#
        ),
    )
    .expect("write json");
    let f = Functional::default();
    let mut images = Vec::new();
    for spec in [json, dir.join(file)] {
        let (s, _) = resolve(&spec.to_string_lossy()).unwrap_or_else(|e| panic!("{e}"));
        let sm = project(
            &s,
            &ProjectConfig {
                subpixel_bits: f.subpixel_bits,
                guard_band_px: f.guard_band_px,
            },
        );
        assert_eq!(sm.cull.backface, 0, "{file}: a triangle faces away");
        for method in [Method::Flat, Method::Gouraud, Method::Phong] {
            let cfg = ShadeConfig {
                method,
                normalize: Normalize::Exact,
                classifier: ClassifierKind::Thesis,
            };
            let r = reference::render(&s, &sm, &f, &cfg).expect("renders");
            images.push(r.image.pixels);
        }
    }
    images
}

/// (name, corners, the polygon split by hand into convex pieces)
type Case = (
    &'static str,
    &'static [(f64, f64)],
    &'static [&'static [usize]],
);

#[test]
fn concave_polygons_render_as_their_convex_pieces() {
    let dir = scratch("concave");
    let cases: [Case; 2] = [
        ("l", L_CORNERS, &[&[5, 0, 1, 2], &[5, 2, 3, 4]]),
        (
            "comb",
            COMB_CORNERS,
            &[
                &[0, 9, 10, 11],
                &[0, 1, 4, 5, 8, 9],
                &[8, 5, 6, 7],
                &[1, 2, 3, 4],
            ],
        ),
    ];
    for (name, corners, pieces) in cases {
        let all: Vec<usize> = (0..corners.len()).collect();
        let whole = render_obj(&dir, &format!("{name}.obj"), &obj_of(corners, &[&all]));
        let split = render_obj(&dir, &format!("{name}_split.obj"), &obj_of(corners, pieces));
        let lit = whole[1].iter().filter(|c| **c != [0, 0, 0]).count();
        assert!(lit > 500, "{name}: only {lit} pixels lit");
        for (k, (a, b)) in whole.iter().zip(&split).enumerate() {
            let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
            assert_eq!(
                diff, 0,
                "{name}: image {k} differs from the hand split in {diff} pixels"
            );
        }
        // The fan from the first corner, the old triangulation, does differ.
        let fan: Vec<Vec<usize>> = (1..corners.len() - 1).map(|k| vec![0, k, k + 1]).collect();
        let fan: Vec<&[usize]> = fan.iter().map(Vec::as_slice).collect();
        std::fs::write(dir.join(format!("{name}_fan.obj")), obj_of(corners, &fan)).expect("w");
        let (s, _) = resolve(&dir.join(format!("{name}_fan.obj")).to_string_lossy()).expect("fan");
        let sm = project(&s, &ProjectConfig::default());
        assert!(
            sm.cull.backface > 0,
            "{name}: the fan should have a back-facing triangle"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
