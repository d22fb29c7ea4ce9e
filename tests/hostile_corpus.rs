//! Hostile inputs: the invalid files, truncations and single-bit flips of every valid model,
//! the fuzzers' saved inputs in tests/corpus/ and their minimised corpora in fuzz/corpus/, and
//! lying size fields. Every parse must finish quickly without panicking, and every mesh it
//! accepts must be valid with sane normals.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use shadesim::scene::load::{parse_mesh, MeshFormat};
use shadesim::scene::normals::{compute_normals, NormalWeighting};

const TRUNCATIONS: usize = 50;
const FLIPS: usize = 200;
const LIMIT: Duration = Duration::from_secs(1);

fn data(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(sub)
}

fn mesh_files(dir: &Path) -> Vec<(PathBuf, MeshFormat)> {
    let mut v: Vec<(PathBuf, MeshFormat)> = std::fs::read_dir(dir)
        .expect("folder readable")
        .map(|e| e.expect("dir entry").path())
        .filter_map(|p| {
            MeshFormat::from_path(&p)
                .filter(|_| p.is_file())
                .map(|f| (p, f))
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// SplitMix64: a tiny seeded generator, so every run flips the same bits.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// Parses one input; panics (failing the test) on a panic inside, a slow parse, or an
/// accepted mesh that is invalid or whose normals are not unit-or-zero. Returns Ok?
fn check(bytes: &[u8], fmt: MeshFormat, what: &str) -> bool {
    let t0 = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| parse_mesh(bytes, fmt, what)));
    let dt = t0.elapsed();
    let r = r.unwrap_or_else(|_| panic!("{what}: parse_mesh panicked"));
    assert!(dt < LIMIT, "{what}: parse took {dt:?}");
    match r {
        Err(e) => {
            assert!(e.to_string().starts_with(&format!("{what}: ")), "{e}");
            false
        }
        Ok(l) => {
            l.mesh
                .validate()
                .unwrap_or_else(|e| panic!("{what}: accepted an invalid mesh: {e}"));
            let c = catch_unwind(AssertUnwindSafe(|| {
                compute_normals(&l.mesh, NormalWeighting::Angle, 30.0)
            }))
            .unwrap_or_else(|_| panic!("{what}: compute_normals panicked"));
            c.validate()
                .unwrap_or_else(|e| panic!("{what}: computed normals invalid: {e}"));
            for m in [&l.mesh, &c] {
                for n in m.normals.iter().flatten() {
                    let len = n.length();
                    assert!(
                        n.is_finite() && (len == 0.0 || (len - 1.0).abs() < 1e-9),
                        "{what}: normal {n:?}"
                    );
                }
            }
            true
        }
    }
}

#[test]
fn invalid_files_are_refused_without_panic() {
    for (p, fmt) in mesh_files(&data("tests/data/models/invalid")) {
        let bytes = std::fs::read(&p).expect("readable");
        assert!(
            !check(&bytes, fmt, &p.display().to_string()),
            "{} was accepted",
            p.display()
        );
    }
}

#[test]
fn saved_fuzz_corpus_never_panics() {
    let dir = data("tests/corpus");
    let files = mesh_files(&dir);
    for (p, fmt) in &files {
        let bytes = std::fs::read(p).expect("readable");
        check(&bytes, *fmt, &p.display().to_string());
    }
    println!("{} saved corpus inputs checked", files.len());
}

/// The fuzzers' minimised corpora (`fuzz/corpus/<target>/`, written by `cargo fuzz cmin`;
/// docs/loaders.md, "Fuzzing"): every input replays without a panic, in bounded time.
#[test]
fn minimised_fuzz_corpus_replays() {
    let mut total = 0usize;
    let mut accepted = 0usize;
    for (target, fmt) in [
        ("obj", MeshFormat::Obj),
        ("tds", MeshFormat::ThreeDs),
        ("ply", MeshFormat::Ply),
    ] {
        let dir = data(&format!("fuzz/corpus/{target}"));
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.expect("dir entry").path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(
            files.len() >= 100,
            "{}: only {} inputs; the committed corpus is missing",
            dir.display(),
            files.len()
        );
        for p in &files {
            let bytes = std::fs::read(p).expect("readable");
            let name = format!(
                "{target}/{}",
                p.file_name().expect("name").to_string_lossy()
            );
            accepted += check(&bytes, fmt, &name) as usize;
            total += 1;
        }
    }
    println!("{total} fuzz corpus inputs replayed, {accepted} accepted");
}

#[test]
fn truncations_and_bit_flips_of_every_model() {
    let mut rng = Rng(0x5AD3_5111);
    let mut total = 0usize;
    let mut accepted = 0usize;
    let t0 = Instant::now();
    for (p, fmt) in mesh_files(&data("tests/data/models")) {
        let bytes = std::fs::read(&p).expect("readable");
        let name = p.file_name().expect("name").to_string_lossy().into_owned();
        for i in 0..TRUNCATIONS {
            let len = bytes.len() * i / TRUNCATIONS;
            accepted += check(&bytes[..len], fmt, &format!("{name}[..{len}]")) as usize;
            total += 1;
        }
        let mut m = bytes.clone();
        for _ in 0..FLIPS {
            let bit = (rng.next() % (bytes.len() as u64 * 8)) as usize;
            m[bit / 8] ^= 1 << (bit % 8);
            accepted += check(&m, fmt, &format!("{name}^bit{bit}")) as usize;
            m[bit / 8] ^= 1 << (bit % 8);
            total += 1;
        }
    }
    println!(
        "{total} hostile variants parsed in {:?}, {accepted} accepted",
        t0.elapsed()
    );
}

#[test]
fn lying_sizes_are_refused_quickly() {
    // A 3DS main chunk that claims 4 GB in a 12-byte file.
    let mut tds = 0x4D4Du16.to_le_bytes().to_vec();
    tds.extend(u32::MAX.to_le_bytes());
    tds.extend(0x3D3Du16.to_le_bytes());
    tds.extend(6u32.to_le_bytes());
    // A vertex chunk claiming 65535 vertices with none present, nested correctly.
    let mut tds2 = Vec::new();
    let chunk = |id: u16, body: &[u8]| {
        let mut v = id.to_le_bytes().to_vec();
        v.extend(((body.len() + 6) as u32).to_le_bytes());
        v.extend_from_slice(body);
        v
    };
    let tm = chunk(0x4100, &chunk(0x4110, &u16::MAX.to_le_bytes()));
    let mut ob = b"o\0".to_vec();
    ob.extend(tm);
    tds2.extend(chunk(0x4D4D, &chunk(0x3D3D, &chunk(0x4000, &ob))));
    // A PLY that claims 2^40 vertices (binary and ascii) and one with 2^32 - 1 faces.
    let ply = |fmt: &str, vcount: u64, fcount: u64| {
        let mut v = format!(
            "ply\nformat {fmt} 1.0\nelement vertex {vcount}\nproperty float x\nproperty float y\nproperty float z\nelement face {fcount}\nproperty list uint uint vertex_indices\nend_header\n"
        )
        .into_bytes();
        v.extend([0u8; 64]);
        v
    };
    let cases: Vec<(Vec<u8>, MeshFormat, &str)> = vec![
        (tds, MeshFormat::ThreeDs, "claims 4294967295 bytes"),
        (tds2, MeshFormat::ThreeDs, "claims 65535 vertices"),
        (
            ply("binary_little_endian", 1 << 40, 1),
            MeshFormat::Ply,
            "claims 1099511627776 vertices",
        ),
        (
            ply("ascii", 1 << 40, 1),
            MeshFormat::Ply,
            "claims 1099511627776 vertices",
        ),
        (
            ply("binary_little_endian", 1 << 31, 1),
            MeshFormat::Ply,
            "claims 2147483648 'vertex'",
        ),
        (
            ply("ascii", 1 << 31, 1),
            MeshFormat::Ply,
            "claims 2147483648 'vertex'",
        ),
        (
            ply("binary_big_endian", 3, u32::MAX as u64),
            MeshFormat::Ply,
            "claims 4294967295 'face'",
        ),
    ];
    for (bytes, fmt, needle) in cases {
        let t0 = Instant::now();
        let e = parse_mesh(&bytes, fmt, "liar")
            .expect_err(needle)
            .to_string();
        assert!(t0.elapsed() < Duration::from_millis(100), "{e}");
        assert!(e.contains(needle), "{e}");
        println!("{e}");
    }
}

#[test]
fn stacked_coincident_faces_stay_fast() {
    // 200,000 copies of one triangle: every vertex has valence 200,000.
    let mut obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n".to_vec();
    for _ in 0..200_000 {
        obj.extend_from_slice(b"f 1 2 3\n");
    }
    let t0 = Instant::now();
    let l = parse_mesh(&obj, MeshFormat::Obj, "stack.obj").expect("valid");
    let c = compute_normals(&l.mesh, NormalWeighting::Angle, 30.0);
    assert!(t0.elapsed() < LIMIT, "{:?}", t0.elapsed());
    assert_eq!(c.positions.len(), 3);
    assert!(check(&obj, MeshFormat::Obj, "stack.obj"));
}

#[test]
fn huge_concave_polygons_are_triangulated_in_bounded_time() {
    // One zig-zag face of 50,002 corners: ear clipping it fully would take ~10^9 steps, so
    // the file's work limit ends the clipping and the rest is fanned, with a warning.
    let n = 50_000usize;
    let mut obj = Vec::new();
    for i in 0..n {
        obj.extend(format!("v {i} {} 0\n", i % 2).bytes());
    }
    obj.extend(format!("v {n} -5 0\nv 0 -5 0\nf").bytes());
    for i in 1..=n + 2 {
        obj.extend(format!(" {i}").bytes());
    }
    obj.push(b'\n');
    let t0 = Instant::now();
    let l = parse_mesh(&obj, MeshFormat::Obj, "zigzag.obj").expect("loads");
    let dt = t0.elapsed();
    println!(
        "{} triangles in {dt:?}, warnings {:?}",
        l.mesh.triangles.len(),
        l.warnings
    );
    assert!(dt < LIMIT, "{dt:?}");
    assert!(l.mesh.triangles.len() <= n);
    assert!(
        l.warnings.iter().any(|w| w.contains("work limit")),
        "{:?}",
        l.warnings
    );
    assert!(check(&obj, MeshFormat::Obj, "zigzag.obj"));
}
