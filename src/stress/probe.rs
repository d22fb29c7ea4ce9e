//! A NaN probe for the ideal renderer and the float/fixed boundary.
//!
//! The ideal renderer turns a NaN into a black pixel silently (`to_u8`), so its image cannot
//! show one. The probe repeats the renderer's per-pixel f64 arithmetic — barycentric weights
//! from the integer edge functions, interpolated depth, colour and normal, `normalize_or_zero`,
//! `slerp_unit` and `IdealLight::shade` — on every covered pixel and counts every value that is
//! not finite. It also checks every value [`crate::scene::screen::project`] hands to the
//! fixed-point path.

use glam::DVec3;

use crate::raster::coverage::{area2, for_each_span};
use crate::raster::ideal::slerp_unit;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::ideal::IdealLight;

/// Non-finite values found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NanCount {
    /// Values checked.
    pub checked: u64,
    /// NaN or ±∞ among them.
    pub bad: u64,
}

impl NanCount {
    fn v(&mut self, x: f64) {
        self.checked += 1;
        self.bad += !x.is_finite() as u64;
    }

    fn v3(&mut self, x: DVec3) {
        self.v(x.x);
        self.v(x.y);
        self.v(x.z);
    }

    fn c3(&mut self, c: [f64; 3]) {
        c.iter().for_each(|&x| self.v(x));
    }
}

/// Every screen value is finite, snapped coordinates are within `limit` sub-pixel units and
/// normals are unit (to 1e-12) or exactly the face normal's stand-in. Returns (count, problems).
pub fn check_screen(sm: &ScreenMesh, limit: i64) -> (NanCount, Vec<String>) {
    let mut c = NanCount::default();
    let mut problems = Vec::new();
    for (i, t) in sm.tris.iter().enumerate() {
        c.v3(t.face_normal);
        for v in &t.v {
            c.v(v.z);
            c.v3(v.normal);
            if !(0.0..=1.0).contains(&v.z) {
                problems.push(format!("triangle {i}: depth {} outside [0, 1]", v.z));
            }
            let l = v.normal.length();
            if (l - 1.0).abs() > 1e-12 {
                problems.push(format!("triangle {i}: normal length {l}"));
            }
            if v.x.abs() > limit || v.y.abs() > limit {
                problems.push(format!(
                    "triangle {i}: vertex ({}, {}) beyond ±{limit}",
                    v.x, v.y
                ));
            }
        }
        if problems.len() > 4 {
            break;
        }
    }
    (c, problems)
}

/// Repeats the ideal renderer's f64 arithmetic on every covered pixel, for flat, Gouraud,
/// Phong (lerp-then-normalise) and slerp at once.
pub fn probe_ideal(scene: &Scene, sm: &ScreenMesh) -> NanCount {
    let light = IdealLight::new(scene);
    let mut c = NanCount::default();
    let sb = sm.subpixel_bits;
    for t in &sm.tris {
        let v = [
            (t.v[0].x, t.v[0].y),
            (t.v[1].x, t.v[1].y),
            (t.v[2].x, t.v[2].y),
        ];
        let d = area2(&v) as f64;
        c.v(d);
        let vc = [0, 1, 2].map(|i| light.shade(t.v[i].normal).map(|x| x.clamp(0.0, 255.0)));
        vc.iter().for_each(|x| c.c3(*x));
        c.c3(light.shade(t.face_normal));
        let weights = |px: i64, py: i64| {
            let (cx, cy) = ((px << sb) + (1 << (sb - 1)), (py << sb) + (1 << (sb - 1)));
            let e = |a: (i64, i64), b: (i64, i64)| {
                ((b.0 - a.0) * (cy - a.1) - (b.1 - a.1) * (cx - a.0)) as f64
            };
            [e(v[1], v[2]) / d, e(v[2], v[0]) / d, e(v[0], v[1]) / d]
        };
        for_each_span(&v, sb, sm.width, sm.height, |y, x0, x1| {
            let nat = |x: u32| {
                let b = weights(x as i64, y as i64);
                t.v[0].normal * b[0] + t.v[1].normal * b[1] + t.v[2].normal * b[2]
            };
            let na = nat(x0).normalize_or_zero();
            let nb = nat(x1 - 1).normalize_or_zero();
            let len = (x1 - x0 - 1) as f64;
            for x in x0..x1 {
                let b = weights(x as i64, y as i64);
                b.iter().for_each(|&w| c.v(w));
                c.v(t.v[0].z * b[0] + t.v[1].z * b[1] + t.v[2].z * b[2]);
                let g = |ch: usize| vc[0][ch] * b[0] + vc[1][ch] * b[1] + vc[2][ch] * b[2];
                c.c3([g(0), g(1), g(2)]);
                let n = nat(x);
                c.v3(n);
                c.c3(light.shade(n.normalize_or_zero()));
                let sl = if len == 0.0 {
                    na
                } else {
                    slerp_unit(na, nb, (x - x0) as f64 / len)
                };
                c.v3(sl);
                c.c3(light.shade(sl));
            }
        });
    }
    c
}

/// The exact counterpart of Phong+znorm *including its fallbacks*, in f64: per span, the same
/// decisions as `shade::znorm::plan` taken on the f64 end normals — one or two pixels: the
/// ends; cos ψ < fallback_cos, or ε not reached within ⌈log2 len⌉ levels: lerp then normalise
/// (what the fallback computes exactly); otherwise slerp (what the recurrence approximates).
/// The ideal renderer's `--normalize slerp` is this without the fallbacks, so on coarse
/// meshes, where many spans fall back, it is not znorm's counterpart (docs/stress.md).
pub fn ideal_znorm_with_fallbacks(
    scene: &Scene,
    sm: &ScreenMesh,
    fallback_cos: f64,
    eps: f64,
) -> crate::metrics::Image {
    use crate::shade::ideal::to_u8;
    let light = IdealLight::new(scene);
    let (w, h) = (sm.width, sm.height);
    let mut image = crate::metrics::Image::new(w, h, scene.background);
    let mut depth = vec![f64::INFINITY; w as usize * h as usize];
    let sb = sm.subpixel_bits;
    for t in &sm.tris {
        let v = [
            (t.v[0].x, t.v[0].y),
            (t.v[1].x, t.v[1].y),
            (t.v[2].x, t.v[2].y),
        ];
        let d = area2(&v) as f64;
        let weights = |px: i64, py: i64| {
            let (cx, cy) = ((px << sb) + (1 << (sb - 1)), (py << sb) + (1 << (sb - 1)));
            let e = |a: (i64, i64), b: (i64, i64)| {
                ((b.0 - a.0) * (cy - a.1) - (b.1 - a.1) * (cx - a.0)) as f64
            };
            [e(v[1], v[2]) / d, e(v[2], v[0]) / d, e(v[0], v[1]) / d]
        };
        for_each_span(&v, sb, w, h, |y, x0, x1| {
            let nat = |x: u32| {
                let b = weights(x as i64, y as i64);
                t.v[0].normal * b[0] + t.v[1].normal * b[1] + t.v[2].normal * b[2]
            };
            let len = x1 - x0 - 1;
            let (na, nb) = (nat(x0).normalize_or_zero(), nat(x1 - 1).normalize_or_zero());
            let c = na.dot(nb);
            let recur = len > 1 && c >= fallback_cos && {
                let kmax = crate::shade::znorm::max_levels(len);
                let mut z = (2.0 + 2.0 * c).max(0.0).sqrt();
                let mut k = 0;
                loop {
                    if 2.0 - z <= 2.0 * eps {
                        break true;
                    }
                    if k == kmax {
                        break false;
                    }
                    k += 1;
                    z = (2.0 + z).sqrt();
                }
            };
            for x in x0..x1 {
                let b = weights(x as i64, y as i64);
                let z = t.v[0].z * b[0] + t.v[1].z * b[1] + t.v[2].z * b[2];
                let idx = y as usize * w as usize + x as usize;
                if z >= depth[idx] {
                    continue;
                }
                let i = x - x0;
                let n = if len == 0 || i == 0 {
                    na
                } else if i == len {
                    nb
                } else if recur {
                    slerp_unit(na, nb, i as f64 / len as f64)
                } else {
                    nat(x).normalize_or_zero()
                };
                depth[idx] = z;
                image.pixels[idx] = light.shade(n).map(to_u8);
            }
        });
    }
    image
}
