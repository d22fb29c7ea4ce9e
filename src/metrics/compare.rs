//! Image difference per SPEC §2: NMSE and its verdict, PSNR, max error, differing pixels, and a
//! difference heat-map. See docs/metrics.md for the verdict boundaries and the JSON schema.

use serde::Serialize;

use super::image::Image;

/// Errors from comparing two images.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The images have different dimensions, so there is no pixel-by-pixel correspondence.
    #[error(
        "size mismatch: the reference is {ref_w}x{ref_h} but the test image is {test_w}x{test_h}"
    )]
    SizeMismatch {
        /// Reference width.
        ref_w: u32,
        /// Reference height.
        ref_h: u32,
        /// Test width.
        test_w: u32,
        /// Test height.
        test_h: u32,
    },
    /// An image's pixel count does not match its dimensions.
    #[error("the {which} image is malformed: {w}x{h} needs {want} pixels but has {got}")]
    Malformed {
        /// "reference" or "test".
        which: &'static str,
        /// Declared width.
        w: u32,
        /// Declared height.
        h: u32,
        /// `w * h`.
        want: u64,
        /// `pixels.len()`.
        got: u64,
    },
}

/// How visible an NMSE is (SPEC §2). Boundaries: `≤ 1e-4`, `(1e-4, 2.5e-4)`, `[2.5e-4, 1e-3)`,
/// `≥ 1e-3`; see docs/metrics.md for why 1e-4 itself is indistinguishable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// NMSE ≤ 1e-4.
    Indistinguishable,
    /// 1e-4 < NMSE < 2.5e-4.
    Slight,
    /// 2.5e-4 ≤ NMSE < 1e-3.
    Visible,
    /// NMSE ≥ 1e-3.
    Substantial,
    /// No NMSE: a black reference against a non-black test image.
    Undefined,
}

impl Verdict {
    /// The verdict for an NMSE value (`None` = undefined).
    pub fn from_nmse(nmse: Option<f64>) -> Verdict {
        match nmse {
            None => Verdict::Undefined,
            Some(v) if v.is_nan() => Verdict::Undefined,
            Some(v) if v <= 1e-4 => Verdict::Indistinguishable,
            Some(v) if v < 2.5e-4 => Verdict::Slight,
            Some(v) if v < 1e-3 => Verdict::Visible,
            Some(_) => Verdict::Substantial,
        }
    }

    /// The verdict for the exact ratio `num / den`, decided in integers so that a ratio exactly on
    /// a boundary (e.g. 1/10000) never lands on the wrong side through rounding.
    pub fn from_sums(num: u64, den: u64) -> Verdict {
        if den == 0 {
            return if num == 0 {
                Verdict::Indistinguishable
            } else {
                Verdict::Undefined
            };
        }
        let (n, d) = (num as u128, den as u128);
        if n * 10_000 <= d {
            Verdict::Indistinguishable
        } else if n * 4_000 < d {
            Verdict::Slight
        } else if n * 1_000 < d {
            Verdict::Visible
        } else {
            Verdict::Substantial
        }
    }

    /// The lower-case word used in human and JSON output.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Indistinguishable => "indistinguishable",
            Verdict::Slight => "slight",
            Verdict::Visible => "visible",
            Verdict::Substantial => "substantial",
            Verdict::Undefined => "undefined",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Every figure SPEC §2 asks for when two images are compared.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Normalised mean squared error; `None` when the reference is black and the test is not.
    pub nmse: Option<f64>,
    /// Peak signal-to-noise ratio in dB over all channel samples; `f64::INFINITY` when identical.
    pub psnr_db: f64,
    /// Largest absolute difference of any channel of any pixel.
    pub max_abs_error: u8,
    /// Pixels where at least one channel differs.
    pub differing_pixels: u64,
    /// Pixels compared (all of them).
    pub pixels: u64,
    /// The NMSE band.
    pub verdict: Verdict,
    /// Whether background pixels were counted (always true: every pixel is compared).
    pub background_included: bool,
}

/// Exact integer sums over all pixels: (Σ squared channel differences, Σ squared reference
/// channels, max |diff|, differing pixels).
struct Sums {
    err: u64,
    energy: u64,
    max_abs: u8,
    differing: u64,
}

fn sums(reference: &Image, test: &Image) -> Sums {
    let mut s = Sums {
        err: 0,
        energy: 0,
        max_abs: 0,
        differing: 0,
    };
    for (a, b) in reference.pixels.iter().zip(&test.pixels) {
        let mut differs = false;
        for c in 0..3 {
            let d = a[c].abs_diff(b[c]);
            s.err += d as u64 * d as u64;
            s.energy += a[c] as u64 * a[c] as u64;
            s.max_abs = s.max_abs.max(d);
            differs |= d != 0;
        }
        s.differing += differs as u64;
    }
    s
}

fn check(reference: &Image, test: &Image) -> Result<(), CompareError> {
    for (which, im) in [("reference", reference), ("test", test)] {
        let want = im.width as u64 * im.height as u64;
        if im.pixels.len() as u64 != want {
            return Err(CompareError::Malformed {
                which,
                w: im.width,
                h: im.height,
                want,
                got: im.pixels.len() as u64,
            });
        }
    }
    if (reference.width, reference.height) != (test.width, test.height) {
        return Err(CompareError::SizeMismatch {
            ref_w: reference.width,
            ref_h: reference.height,
            test_w: test.width,
            test_h: test.height,
        });
    }
    Ok(())
}

fn nmse_from(s: &Sums) -> Option<f64> {
    match (s.err, s.energy) {
        (0, _) => Some(0.0),
        (_, 0) => None,
        (e, r) => Some(e as f64 / r as f64),
    }
}

/// Compares `test` against `reference` over all pixels (background included).
pub fn compare(reference: &Image, test: &Image) -> Result<Comparison, CompareError> {
    check(reference, test)?;
    let s = sums(reference, test);
    let pixels = reference.pixels.len() as u64;
    let psnr_db = if s.err == 0 {
        f64::INFINITY
    } else {
        // MSE = err / (3·pixels); PSNR = 10·log10(255² / MSE), rearranged to one division.
        10.0 * (255.0 * 255.0 * 3.0 * pixels as f64 / s.err as f64).log10()
    };
    Ok(Comparison {
        nmse: nmse_from(&s),
        psnr_db,
        max_abs_error: s.max_abs,
        differing_pixels: s.differing,
        pixels,
        verdict: Verdict::from_sums(s.err, s.energy),
        background_included: true,
    })
}

/// NMSE of `test` against `reference`: `None` if undefined or the images are not comparable.
pub fn nmse(reference: &Image, test: &Image) -> Option<f64> {
    check(reference, test).ok()?;
    nmse_from(&sums(reference, test))
}

/// Colour ramp stops (an approximation of matplotlib's perceptually uniform "inferno"), with
/// the first stop forced to pure black so that equal pixels stay black.
const RAMP: [[u8; 3]; 9] = [
    [0, 0, 0],
    [31, 12, 72],
    [85, 15, 109],
    [136, 34, 106],
    [186, 54, 85],
    [227, 89, 51],
    [249, 140, 10],
    [249, 201, 50],
    [252, 255, 164],
];

/// The ramp colour for `d` out of `max` (`0 < d ≤ max`), interpolated in integers.
fn ramp(d: u8, max: u8) -> [u8; 3] {
    let segments = (RAMP.len() - 1) as u32;
    // Position along the ramp in units of 1/max of a segment.
    let pos = d as u32 * segments;
    let max = max as u32;
    let seg = ((pos / max) as usize).min(RAMP.len() - 2);
    let frac = pos - seg as u32 * max; // 0..=max
    let (a, b) = (RAMP[seg], RAMP[seg + 1]);
    let mut out = [0u8; 3];
    for c in 0..3 {
        let (a, b) = (a[c] as i32, b[c] as i32);
        out[c] = (a + ((b - a) * frac as i32 + max as i32 / 2).div_euclid(max as i32)) as u8;
    }
    out
}

/// A heat-map of the per-pixel largest channel difference: black where equal, the hottest ramp
/// colour (pale yellow) at the image's maximum difference. Sizes should match; otherwise the
/// overlapping top-left region is mapped.
pub fn diff_heatmap(reference: &Image, test: &Image) -> Image {
    let w = reference.width.min(test.width);
    let h = reference.height.min(test.height);
    let diff = |x: u32, y: u32| -> u8 {
        let ia = y as usize * reference.width as usize + x as usize;
        let ib = y as usize * test.width as usize + x as usize;
        match (reference.pixels.get(ia), test.pixels.get(ib)) {
            (Some(a), Some(b)) => (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0),
            _ => 0,
        }
    };
    let mut max = 0u8;
    for y in 0..h {
        for x in 0..w {
            max = max.max(diff(x, y));
        }
    }
    let mut out = Image::new(w, h, [0, 0, 0]);
    if max == 0 {
        return out;
    }
    for y in 0..h {
        for x in 0..w {
            let d = diff(x, y);
            if d != 0 {
                out.set(x, y, ramp(d, max));
            }
        }
    }
    out
}

/// PSNR as JSON: a number, or the string `"inf"` for identical images.
fn serialize_psnr<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_str("inf")
    }
}

/// The `compare --json` document (schema in docs/metrics.md); kept apart from [`Comparison`] so
/// the wire format can stay stable while the library type evolves.
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonJson {
    /// Path of the reference image as given.
    pub reference: String,
    /// Path of the test image as given.
    pub test: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// NMSE, or null when undefined.
    pub nmse: Option<f64>,
    /// PSNR in dB, or "inf".
    #[serde(serialize_with = "serialize_psnr")]
    pub psnr_db: f64,
    /// Largest absolute channel difference (0..=255).
    pub max_abs_error: u8,
    /// Pixels with any channel different.
    pub differing_pixels: u64,
    /// Pixels compared.
    pub pixels: u64,
    /// Verdict word.
    pub verdict: Verdict,
    /// Whether background pixels were counted.
    pub background_included: bool,
}

impl ComparisonJson {
    /// Builds the JSON document for a comparison of `reference` and `test` of the given size.
    pub fn new(c: &Comparison, reference: &str, test: &str, width: u32, height: u32) -> Self {
        ComparisonJson {
            reference: reference.to_string(),
            test: test.to_string(),
            width,
            height,
            nmse: c.nmse,
            psnr_db: c.psnr_db,
            max_abs_error: c.max_abs_error,
            differing_pixels: c.differing_pixels,
            pixels: c.pixels,
            verdict: c.verdict,
            background_included: c.background_included,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends() {
        assert_eq!(ramp(255, 255), RAMP[8]);
        assert_eq!(ramp(1, 1), RAMP[8]);
        assert_ne!(ramp(1, 255), [0, 0, 0]);
        assert_eq!(ramp(0, 7), [0, 0, 0]);
    }

    #[test]
    fn ramp_is_monotone_in_brightness() {
        let lum = |c: [u8; 3]| 2 * c[0] as u32 + 7 * c[1] as u32 + c[2] as u32;
        for d in 1..255u8 {
            assert!(lum(ramp(d + 1, 255)) >= lum(ramp(d, 255)), "d = {d}");
        }
    }

    #[test]
    fn heatmap_black_where_equal_hottest_at_max() {
        let a = Image::new(3, 1, [10, 10, 10]);
        let mut b = a.clone();
        b.set(1, 0, [10, 14, 10]);
        b.set(2, 0, [30, 10, 10]);
        let h = diff_heatmap(&a, &b);
        assert_eq!(h.get(0, 0), [0, 0, 0]);
        assert_eq!(h.get(2, 0), RAMP[8]);
        assert_ne!(h.get(1, 0), [0, 0, 0]);
        assert_eq!(diff_heatmap(&a, &a), Image::new(3, 1, [0, 0, 0]));
    }
}
