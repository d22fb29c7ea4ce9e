//! Image metrics (SPEC §2) and the `compare` subcommand (SPEC §8).

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::Command;

use shadesim::metrics::{compare, diff_heatmap, nmse, CompareError, Image, Verdict};

/// A seeded 64-bit LCG (Knuth's MMIX constants), so the random cases are reproducible.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn byte(&mut self) -> u8 {
        (self.next() & 0xff) as u8
    }
}

fn random_image(rng: &mut Lcg, w: u32, h: u32) -> Image {
    let mut im = Image::new(w, h, [0, 0, 0]);
    for p in &mut im.pixels {
        *p = [rng.byte(), rng.byte(), rng.byte()];
    }
    im
}

/// Independent reference: straightforward f64 accumulation over channels.
fn nmse_f64(a: &Image, b: &Image) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let d = p[c] as f64 - q[c] as f64;
            num += d * d;
            den += p[c] as f64 * p[c] as f64;
        }
    }
    num / den
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("metrics-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

fn shadesim(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shadesim"))
        .args(args)
        .output()
        .expect("run shadesim")
}

#[test]
fn image_against_itself_is_indistinguishable() {
    let im = random_image(&mut Lcg(1), 17, 9);
    let c = compare(&im, &im).expect("same size");
    assert_eq!(c.nmse, Some(0.0));
    assert_eq!(c.psnr_db, f64::INFINITY);
    assert_eq!(c.verdict, Verdict::Indistinguishable);
    assert_eq!(c.verdict.as_str(), "indistinguishable");
    assert_eq!(c.max_abs_error, 0);
    assert_eq!(c.differing_pixels, 0);
    assert_eq!(c.pixels, 17 * 9);
    assert!(c.background_included);
}

#[test]
fn nmse_and_psnr_agree_with_independent_f64() {
    let mut rng = Lcg(0x5eed);
    for case in 0..200 {
        let w = 1 + rng.next() % 40;
        let h = 1 + rng.next() % 40;
        let a = random_image(&mut rng, w, h);
        // Half the cases are small perturbations, to exercise the low-NMSE bands too.
        let b = if case % 2 == 0 {
            random_image(&mut rng, w, h)
        } else {
            let mut b = a.clone();
            for p in &mut b.pixels {
                for ch in p.iter_mut() {
                    let step = (rng.next() % 5) as i32 - 2;
                    *ch = (*ch as i32 + step).clamp(0, 255) as u8;
                }
            }
            b
        };
        let want = nmse_f64(&a, &b);
        let c = compare(&a, &b).expect("same size");
        let got = c.nmse.expect("random reference is not black");
        if want == 0.0 {
            assert_eq!(got, 0.0);
        } else {
            assert!(
                ((got - want) / want).abs() < 1e-12,
                "case {case}: {got} vs {want}"
            );
        }
        assert_eq!(nmse(&a, &b), c.nmse);
        let mut sse = 0.0f64;
        let mut max = 0u8;
        let mut differing = 0u64;
        for (p, q) in a.pixels.iter().zip(&b.pixels) {
            let mut any = false;
            for ch in 0..3 {
                let d = (p[ch] as f64 - q[ch] as f64).abs();
                sse += d * d;
                max = max.max(d as u8);
                any |= d != 0.0;
            }
            differing += any as u64;
        }
        assert_eq!(c.max_abs_error, max);
        assert_eq!(c.differing_pixels, differing);
        if sse > 0.0 {
            let mse = sse / (3.0 * (w * h) as f64);
            let psnr = 10.0 * (255.0f64 * 255.0 / mse).log10();
            assert!((c.psnr_db - psnr).abs() < 1e-9, "case {case}");
        }
    }
}

#[test]
fn black_against_black_is_zero() {
    let k = Image::new(4, 4, [0, 0, 0]);
    let c = compare(&k, &k).expect("same size");
    assert_eq!(c.nmse, Some(0.0));
    assert_eq!(c.verdict, Verdict::Indistinguishable);
    assert_eq!(c.psnr_db, f64::INFINITY);
}

#[test]
fn black_reference_against_non_black_is_undefined() {
    let k = Image::new(4, 4, [0, 0, 0]);
    let mut t = k.clone();
    t.set(3, 2, [0, 1, 0]);
    let c = compare(&k, &t).expect("same size");
    assert_eq!(c.nmse, None);
    assert_eq!(nmse(&k, &t), None);
    assert_eq!(c.verdict, Verdict::Undefined);
    assert!(c.psnr_db.is_finite() && c.psnr_db > 0.0);
    assert_eq!(c.differing_pixels, 1);
    // The reverse direction is defined: the non-black image is now the reference.
    assert_eq!(compare(&t, &k).expect("same size").nmse, Some(1.0));
}

/// NMSE and verdict of two one-pixel images.
fn verdict_of(reference: [u8; 3], test: [u8; 3]) -> (Option<f64>, Verdict) {
    let c = compare(&Image::new(1, 1, reference), &Image::new(1, 1, test)).expect("1x1");
    (c.nmse, c.verdict)
}

#[test]
fn verdict_boundaries() {
    // Reference energy 10000: NMSE = Σ Δ² / 1e4.
    assert_eq!(
        verdict_of([100, 0, 0], [101, 0, 0]),
        (Some(1e-4), Verdict::Indistinguishable)
    );
    // 2e-4
    assert_eq!(verdict_of([100, 0, 0], [101, 1, 0]).1, Verdict::Slight);
    // Energy 40000: 9/4e4 = 2.25e-4, 10/4e4 = 2.5e-4 exactly.
    assert_eq!(verdict_of([200, 0, 0], [203, 0, 0]).1, Verdict::Slight);
    assert_eq!(
        verdict_of([200, 0, 0], [203, 1, 0]),
        (Some(2.5e-4), Verdict::Visible)
    );
    // Energy 10000: 9e-4 visible, 1e-3 exactly substantial.
    assert_eq!(verdict_of([100, 0, 0], [103, 0, 0]).1, Verdict::Visible);
    assert_eq!(
        verdict_of([100, 0, 0], [103, 1, 0]),
        (Some(1e-3), Verdict::Substantial)
    );

    // Exact integer decisions on either side of each boundary.
    let d = 100_000_000u64;
    assert_eq!(Verdict::from_sums(10_000, d), Verdict::Indistinguishable);
    assert_eq!(Verdict::from_sums(10_001, d), Verdict::Slight);
    assert_eq!(Verdict::from_sums(24_999, d), Verdict::Slight);
    assert_eq!(Verdict::from_sums(25_000, d), Verdict::Visible);
    assert_eq!(Verdict::from_sums(99_999, d), Verdict::Visible);
    assert_eq!(Verdict::from_sums(100_000, d), Verdict::Substantial);
    assert_eq!(Verdict::from_sums(0, 0), Verdict::Indistinguishable);
    assert_eq!(Verdict::from_sums(1, 0), Verdict::Undefined);

    // The f64 form agrees at the boundaries.
    assert_eq!(Verdict::from_nmse(Some(1e-4)), Verdict::Indistinguishable);
    assert_eq!(Verdict::from_nmse(Some(1.0000001e-4)), Verdict::Slight);
    assert_eq!(Verdict::from_nmse(Some(2.4999999e-4)), Verdict::Slight);
    assert_eq!(Verdict::from_nmse(Some(2.5e-4)), Verdict::Visible);
    assert_eq!(Verdict::from_nmse(Some(9.999999e-4)), Verdict::Visible);
    assert_eq!(Verdict::from_nmse(Some(1e-3)), Verdict::Substantial);
    assert_eq!(Verdict::from_nmse(None), Verdict::Undefined);
    assert_eq!(Verdict::from_nmse(Some(f64::NAN)), Verdict::Undefined);
}

#[test]
fn size_mismatch_is_an_error() {
    let a = Image::new(4, 3, [9, 9, 9]);
    let b = Image::new(3, 4, [9, 9, 9]);
    let e = compare(&a, &b).expect_err("sizes differ");
    assert!(matches!(
        e,
        CompareError::SizeMismatch {
            ref_w: 4,
            ref_h: 3,
            test_w: 3,
            test_h: 4
        }
    ));
    assert!(e.to_string().contains("4x3") && e.to_string().contains("3x4"));
    assert_eq!(nmse(&a, &b), None);
}

#[test]
fn png_round_trip() {
    let dir = scratch("roundtrip");
    let im = random_image(&mut Lcg(42), 23, 11);
    let path = dir.join("r.png");
    im.save_png(&path).expect("save");
    assert_eq!(Image::load_png(&path).expect("load"), im);
    assert_eq!(
        Image::decode_png(&im.encode_png(), &path).expect("decode"),
        im
    );
    // No temporary file is left beside the output.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("r.png")]);
}

#[test]
fn heatmap_marks_differences_only() {
    let a = random_image(&mut Lcg(7), 8, 8);
    let mut b = a.clone();
    let p = a.get(5, 6);
    b.set(5, 6, [p[0] ^ 0x80, p[1], p[2]]);
    let h = diff_heatmap(&a, &b);
    assert_eq!((h.width, h.height), (8, 8));
    for y in 0..8 {
        for x in 0..8 {
            assert_eq!(h.get(x, y) == [0, 0, 0], (x, y) != (5, 6), "({x}, {y})");
        }
    }
}

const PINNED_KEYS: [&str; 11] = [
    "background_included",
    "differing_pixels",
    "height",
    "max_abs_error",
    "nmse",
    "pixels",
    "psnr_db",
    "reference",
    "test",
    "verdict",
    "width",
];

#[test]
fn cli_json_has_pinned_keys() {
    let dir = scratch("cli-json");
    let a = random_image(&mut Lcg(3), 16, 12);
    let mut b = a.clone();
    b.set(0, 0, [a.get(0, 0)[0].wrapping_add(50), 0, 0]);
    let (pa, pb, pd) = (dir.join("a.png"), dir.join("b.png"), dir.join("d.png"));
    a.save_png(&pa).expect("save a");
    b.save_png(&pb).expect("save b");

    let out = shadesim(&[
        "compare".as_ref(),
        pa.as_os_str(),
        pb.as_os_str(),
        "--json".as_ref(),
        "--diff".as_ref(),
        pd.as_os_str(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    let obj = v.as_object().expect("a JSON object");
    let keys: BTreeSet<&str> = obj.keys().map(|k| k.as_str()).collect();
    assert_eq!(keys, PINNED_KEYS.into_iter().collect::<BTreeSet<_>>());
    let c = compare(&a, &b).expect("same size");
    assert_eq!(v["nmse"].as_f64(), c.nmse);
    assert_eq!(v["psnr_db"].as_f64(), Some(c.psnr_db));
    assert_eq!(v["verdict"], c.verdict.as_str());
    assert_eq!(v["max_abs_error"], c.max_abs_error);
    assert_eq!(v["pixels"], 16 * 12);
    assert_eq!(v["differing_pixels"], 1);
    assert_eq!(v["background_included"], true);
    assert_eq!(v["width"], 16);
    assert_eq!(v["height"], 12);
    assert_eq!(v["reference"], pa.display().to_string());
    assert_eq!(v["test"], pb.display().to_string());
    let heat = Image::load_png(&pd).expect("heat-map written");
    assert_eq!(heat, diff_heatmap(&a, &b));

    // Identical images: PSNR is the string "inf".
    let out = shadesim(&[
        "compare".as_ref(),
        pa.as_os_str(),
        pa.as_os_str(),
        "--json".as_ref(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["psnr_db"], "inf");
    assert_eq!(v["nmse"], 0.0);
    assert_eq!(v["verdict"], "indistinguishable");

    // Black reference against a non-black test: NMSE null, still exit 0.
    let pk = dir.join("black.png");
    Image::new(16, 12, [0, 0, 0])
        .save_png(&pk)
        .expect("save black");
    let out = shadesim(&[
        "compare".as_ref(),
        pk.as_os_str(),
        pa.as_os_str(),
        "--json".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert!(v["nmse"].is_null());
    assert_eq!(v["verdict"], "undefined");

    // Human output mentions every figure.
    let out = shadesim(&["compare".as_ref(), pa.as_os_str(), pb.as_os_str()]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for word in [
        "NMSE",
        "verdict",
        "PSNR",
        "dB",
        "max error",
        "differing",
        "background",
        "included",
    ] {
        assert!(text.contains(word), "missing {word:?} in:\n{text}");
    }
    assert!(text.contains(&format!("{:.4e}", c.nmse.expect("defined"))));
    assert!(text.contains(c.verdict.as_str()));
}

#[test]
fn cli_errors_exit_2_and_name_the_file() {
    let dir = scratch("cli-err");
    let good = dir.join("good.png");
    Image::new(4, 4, [1, 2, 3]).save_png(&good).expect("save");
    let missing = dir.join("no-such-image.png");
    let text = dir.join("not-a-png.png");
    std::fs::write(&text, b"hello").expect("write");
    let small = dir.join("small.png");
    Image::new(2, 4, [1, 2, 3]).save_png(&small).expect("save");

    for (a, b, named) in [
        (&missing, &good, &missing),
        (&good, &missing, &missing),
        (&good, &text, &text),
        (&good, &small, &small),
    ] {
        let out = shadesim(&[
            "compare".as_ref(),
            a.as_os_str(),
            b.as_os_str(),
            "--json".as_ref(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&named.display().to_string()), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
        assert!(out.stdout.is_empty());
    }
}
