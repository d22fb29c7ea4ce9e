//! The ideal renderer: f64 shading on the snapped geometry (SPEC §3).
//!
//! Coverage is the shared fill rule on the same snapped vertices, so every pixel the fixed-point
//! models shade is shaded here too and error figures measure shading arithmetic alone.
//! Attributes are interpolated linearly in screen space with barycentric weights taken at pixel
//! centres; depth test LESS on f64 depth, triangles in input order.

use glam::DVec3;

use crate::metrics::Image;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::ideal::{to_u8, IdealLight};
use crate::shade::{Method, Normalize, ShadeConfig};

use super::coverage::{area2, for_each_span};
use super::stats::RenderStats;

/// Why the ideal renderer cannot render a configuration.
#[derive(Debug, thiserror::Error)]
pub enum IdealError {
    /// The ideal renderer has no classifier.
    #[error("the ideal renderer has no adaptive method (it is the ground truth every method is measured against); use --method phong")]
    Adaptive,
}

/// Renders the scene in f64. `Normalize::Znorm` is rendered as its exact counterpart, angular
/// (slerp) interpolation between the exactly normalised span ends.
pub fn render(
    scene: &Scene,
    screen: &ScreenMesh,
    cfg: &ShadeConfig,
) -> Result<(Image, RenderStats), IdealError> {
    if cfg.method == Method::Adaptive {
        return Err(IdealError::Adaptive);
    }
    let light = IdealLight::new(scene);
    let (w, h) = (screen.width, screen.height);
    let mut image = Image::new(w, h, scene.background);
    let mut depth = vec![f64::INFINITY; (w as usize) * (h as usize)];
    let mut stats = RenderStats::default();
    stats.triangles.input = screen.cull.input;
    stats.triangles.culled_backface = screen.cull.backface;
    stats.triangles.culled_offscreen = screen.cull.offscreen;
    stats.triangles.culled_zero_area = screen.cull.zero_area;
    stats.triangles.clipped = screen.cull.clipped;
    let sb = screen.subpixel_bits;
    let one = (1i64 << sb) as f64;
    let slerp = matches!(cfg.normalize, Normalize::Znorm | Normalize::Slerp);
    let mut row_n: Vec<DVec3> = Vec::new();
    for t in &screen.tris {
        let v = [
            (t.v[0].x, t.v[0].y),
            (t.v[1].x, t.v[1].y),
            (t.v[2].x, t.v[2].y),
        ];
        let d = area2(&v) as f64;
        match cfg.method {
            Method::Flat => stats.triangles.shaded_flat += 1,
            Method::Gouraud => stats.triangles.shaded_gouraud += 1,
            _ => stats.triangles.shaded_phong += 1,
        }
        let vc = [0, 1, 2].map(|i| light.shade(t.v[i].normal).map(|c| c.clamp(0.0, 255.0)));
        let flat = light.shade(t.face_normal).map(to_u8);
        // Barycentric weights at a pixel centre from the exact integer edge functions.
        let weights = |px: i64, py: i64| {
            let (cx, cy) = ((px << sb) + (1 << (sb - 1)), (py << sb) + (1 << (sb - 1)));
            let e = |a: (i64, i64), b: (i64, i64)| {
                ((b.0 - a.0) * (cy - a.1) - (b.1 - a.1) * (cx - a.0)) as f64
            };
            [e(v[1], v[2]) / d, e(v[2], v[0]) / d, e(v[0], v[1]) / d]
        };
        let _ = one;
        for_each_span(&v, sb, w, h, |y, x0, x1| {
            let row = y as usize * w as usize;
            stats.pixels += (x1 - x0) as u64;
            if cfg.method == Method::Phong && slerp {
                row_n.clear();
                for x in x0..x1 {
                    let b = weights(x as i64, y as i64);
                    let n = t.v[0].normal * b[0] + t.v[1].normal * b[1] + t.v[2].normal * b[2];
                    row_n.push(n);
                }
            }
            for x in x0..x1 {
                let b = weights(x as i64, y as i64);
                let z = t.v[0].z * b[0] + t.v[1].z * b[1] + t.v[2].z * b[2];
                let idx = row + x as usize;
                if z >= depth[idx] {
                    continue;
                }
                let color = match cfg.method {
                    Method::Flat => flat,
                    Method::Gouraud => [0, 1, 2]
                        .map(|c| to_u8(vc[0][c] * b[0] + vc[1][c] * b[1] + vc[2][c] * b[2])),
                    _ => {
                        let n = if slerp {
                            let i = (x - x0) as usize;
                            let len = row_n.len() - 1;
                            let na = row_n[0].normalize_or_zero();
                            let nb = row_n[len].normalize_or_zero();
                            if len == 0 {
                                na
                            } else {
                                slerp_unit(na, nb, i as f64 / len as f64)
                            }
                        } else {
                            (t.v[0].normal * b[0] + t.v[1].normal * b[1] + t.v[2].normal * b[2])
                                .normalize_or_zero()
                        };
                        light.shade(n).map(to_u8)
                    }
                };
                depth[idx] = z;
                image.pixels[idx] = color;
                stats.writes += 1;
            }
        });
    }
    match cfg.method {
        Method::Flat => stats.pixels_flat = stats.pixels,
        Method::Gouraud => stats.pixels_gouraud = stats.pixels,
        _ => stats.pixels_phong = stats.pixels,
    }
    Ok((image, stats))
}

/// Spherical interpolation between unit vectors; falls back to normalised lerp where the
/// angle is tiny or the vectors are antiparallel.
pub fn slerp_unit(a: DVec3, b: DVec3, t: f64) -> DVec3 {
    let c = a.dot(b).clamp(-1.0, 1.0);
    let psi = libm::acos(c);
    let s = libm::sin(psi);
    if s < 1e-9 {
        return a.lerp(b, t).normalize_or_zero();
    }
    (a * (libm::sin((1.0 - t) * psi) / s) + b * (libm::sin(t * psi) / s)).normalize_or_zero()
}
