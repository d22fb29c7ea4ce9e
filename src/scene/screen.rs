//! The float/fixed boundary: world → eye → screen in f64, clipping, and snapping to the
//! sub-pixel grid (SPEC §5). Every renderer consumes the [`ScreenMesh`] this produces.
//!
//! Only IEEE + − × ÷ √ and round-half-even are applied here (the one tangent, of a
//! perspective camera, comes from the `libm` crate), so the snapped output is bit-identical on
//! every machine. The conventions, step by step, are in docs/scene.md.

use super::unit;
use super::{Camera, Projection, Scene};
use glam::DVec3;

/// A snapped vertex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenVertex {
    /// x in sub-pixel units: pixel coordinate × 2^subpixel_bits, rounded half-even.
    pub x: i64,
    /// y in sub-pixel units, growing downward.
    pub y: i64,
    /// Depth in [0, 1], 0 at the near plane; linear in screen space.
    pub z: f64,
    /// Eye-space unit shading normal (the face normal where the mesh had none).
    pub normal: DVec3,
}

/// A snapped, front-facing screen triangle with area2 > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenTri {
    /// Vertices, ordered so that (x1−x0)(y2−y0) − (x2−x0)(y1−y0) > 0.
    pub v: [ScreenVertex; 3],
    /// Eye-space unit geometric normal of the source triangle.
    pub face_normal: DVec3,
    /// Index of the source triangle in the scene's mesh.
    pub source: u32,
}

/// What happened to the input triangles.
///
/// Every input triangle lands in exactly one of backface, offscreen, zero_area or "survived"
/// (at least one piece emitted); `clipped` counts input triangles that clipping changed, and
/// `emitted` counts output triangles (a clipped triangle may give several).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct CullCounts {
    /// Triangles in the scene's mesh.
    pub input: u64,
    /// Culled as facing away from the viewer (clockwise on screen after snapping).
    pub backface: u64,
    /// Culled as outside the near/far range or the viewport.
    pub offscreen: u64,
    /// Culled as having zero area after snapping.
    pub zero_area: u64,
    /// Changed by near/far or guard-band clipping.
    pub clipped: u64,
    /// Output triangles.
    pub emitted: u64,
}

/// The scene's triangles in screen space, in input order.
#[derive(Debug, Clone, PartialEq)]
pub struct ScreenMesh {
    /// Viewport width in pixels.
    pub width: u32,
    /// Viewport height in pixels.
    pub height: u32,
    /// Fractional bits of the vertex coordinates.
    pub subpixel_bits: u32,
    /// Emitted triangles.
    pub tris: Vec<ScreenTri>,
    /// Culling statistics.
    pub cull: CullCounts,
}

/// Parameters of the snapping stage (from the device file's functional section).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProjectConfig {
    /// Fractional bits of snapped coordinates (clamped to ≤ 24).
    pub subpixel_bits: u32,
    /// Guard band: snapped pixel coordinates satisfy |x|, |y| ≤ this (raised to at least the
    /// larger viewport side, and capped at 2^30).
    pub guard_band_px: i64,
}

impl Default for ProjectConfig {
    fn default() -> Self {
        ProjectConfig {
            subpixel_bits: 4,
            guard_band_px: 32768,
        }
    }
}

/// Largest accepted `subpixel_bits`.
pub const MAX_SUBPIXEL_BITS: u32 = 24;

/// The orthonormal eye basis (right, up, forward) of a camera.
///
/// Falls back to another up vector when `up` is parallel to the view direction, so it never
/// produces NaN for a finite camera with eye ≠ target.
pub fn view_basis(camera: &Camera) -> [DVec3; 3] {
    let f = unit(camera.target - camera.eye);
    let f = if f == DVec3::ZERO { DVec3::NEG_Z } else { f };
    let mut r = unit(f.cross(camera.up));
    if r == DVec3::ZERO {
        for alt in [DVec3::Y, DVec3::Z, DVec3::X] {
            r = unit(f.cross(alt));
            if r != DVec3::ZERO {
                break;
            }
        }
    }
    let u = r.cross(f);
    [r, u, f]
}

/// The world → eye transform of a camera: eye = (r·d, u·d, −f·d) with d = p − eye.
#[derive(Debug, Clone, Copy)]
pub struct View {
    basis: [DVec3; 3],
    eye: DVec3,
}

impl View {
    /// The view of `camera`.
    pub fn new(camera: &Camera) -> View {
        View {
            basis: view_basis(camera),
            eye: camera.eye,
        }
    }

    /// A world point in eye space (the camera looks down −z).
    pub fn point(&self, p: DVec3) -> DVec3 {
        self.dir(p - self.eye)
    }

    /// A world direction in eye space.
    pub fn dir(&self, d: DVec3) -> DVec3 {
        let [r, u, f] = self.basis;
        DVec3::new(r.dot(d), u.dot(d), -f.dot(d))
    }
}

/// A polygon vertex during clipping: eye or screen position, depth and normal.
#[derive(Debug, Clone, Copy)]
struct PV {
    p: DVec3,
    n: DVec3,
}

fn lerp(a: PV, b: PV, t: f64) -> PV {
    PV {
        p: a.p + (b.p - a.p) * t,
        n: unit(a.n + (b.n - a.n) * t),
    }
}

/// Sutherland–Hodgman against the half-space `d(v) ≥ 0`; returns whether anything changed.
fn clip_plane(poly: &mut Vec<PV>, tmp: &mut Vec<PV>, d: impl Fn(&PV) -> f64) -> bool {
    if poly.iter().all(|v| d(v) >= 0.0) {
        return false;
    }
    tmp.clear();
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (da, db) = (d(&a), d(&b));
        if da >= 0.0 {
            tmp.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            // Interpolate from the inside vertex so the result is the same for either order.
            let (i0, i1, d0, d1) = if da >= 0.0 {
                (a, b, da, db)
            } else {
                (b, a, db, da)
            };
            let t = d0 / (d0 - d1);
            let mut v = lerp(i0, i1, t);
            if v.n == DVec3::ZERO {
                v.n = i0.n;
            }
            tmp.push(v);
        }
    }
    std::mem::swap(poly, tmp);
    true
}

/// Projection constants: screen = (cx + k·x/w, cy − k·y/w) with w = 1 (orthographic) or −z.
#[derive(Debug, Clone, Copy)]
struct Proj {
    perspective: bool,
    k: f64,
    cx: f64,
    cy: f64,
    near: f64,
    far: f64,
}

impl Proj {
    fn new(camera: &Camera, width: u32, height: u32) -> Proj {
        let h = f64::from(height);
        let k = match camera.projection {
            Projection::Orthographic { half_height } => h / (2.0 * half_height),
            Projection::Perspective { fov_y_deg } => {
                let half = fov_y_deg * (std::f64::consts::PI / 360.0);
                h / (2.0 * libm::tan(half))
            }
        };
        Proj {
            perspective: matches!(camera.projection, Projection::Perspective { .. }),
            k,
            cx: f64::from(width) / 2.0,
            cy: h / 2.0,
            near: camera.near,
            far: camera.far,
        }
    }

    /// Eye-space point → (screen x, screen y, depth).
    fn screen(&self, e: DVec3) -> DVec3 {
        let w = -e.z;
        if self.perspective {
            DVec3::new(
                self.cx + self.k * e.x / w,
                self.cy - self.k * e.y / w,
                self.far * (w - self.near) / ((self.far - self.near) * w),
            )
        } else {
            DVec3::new(
                self.cx + self.k * e.x,
                self.cy - self.k * e.y,
                (w - self.near) / (self.far - self.near),
            )
        }
    }
}

enum Outcome {
    Back,
    Off,
    Zero,
}

/// Projects, clips, snaps and culls the scene's triangles (see the module docs).
pub fn project(scene: &Scene, cfg: &ProjectConfig) -> ScreenMesh {
    let (width, height) = (scene.width, scene.height);
    let bits = cfg.subpixel_bits.min(MAX_SUBPIXEL_BITS);
    let guard = cfg
        .guard_band_px
        .max(i64::from(width.max(height)))
        .min(1 << 30) as f64;
    let scale = (1u64 << bits) as f64;
    let view = View::new(&scene.camera);
    let proj = Proj::new(&scene.camera, width, height);
    let mesh = &scene.mesh;
    let eye_pos: Vec<DVec3> = mesh.positions.iter().map(|p| view.point(*p)).collect();
    let eye_nrm: Vec<DVec3> = match &mesh.normals {
        Some(ns) => ns.iter().map(|n| unit(view.dir(*n))).collect(),
        None => vec![DVec3::ZERO; mesh.positions.len()],
    };
    let (wf, hf) = (f64::from(width), f64::from(height));
    let (wmax, hmax) = (i64::from(width) << bits, i64::from(height) << bits);
    let snap = |v: f64| (v * scale).round_ties_even() as i64;

    let mut cull = CullCounts {
        input: mesh.triangles.len() as u64,
        ..CullCounts::default()
    };
    let mut tris = Vec::with_capacity(mesh.triangles.len() / 2 + 1);
    let (mut poly, mut tmp) = (Vec::with_capacity(8), Vec::with_capacity(8));
    for (src, tri) in mesh.triangles.iter().enumerate() {
        let e = tri.map(|i| eye_pos[i as usize]);
        let mut face = unit((e[1] - e[0]).cross(e[2] - e[0]));
        if face == DVec3::ZERO {
            face = if proj.perspective {
                unit(-e[0])
            } else {
                DVec3::Z
            };
            if face == DVec3::ZERO {
                face = DVec3::Z;
            }
        }
        poly.clear();
        for (k, &i) in tri.iter().enumerate() {
            let n = eye_nrm[i as usize];
            poly.push(PV {
                p: e[k],
                n: if n == DVec3::ZERO { face } else { n },
            });
        }
        // Near/far in eye space (w = −z).
        let mut clipped = clip_plane(&mut poly, &mut tmp, |v| -v.p.z - proj.near);
        if poly.len() >= 3 {
            clipped |= clip_plane(&mut poly, &mut tmp, |v| proj.far + v.p.z);
        }
        if poly.len() < 3 {
            cull.offscreen += 1;
            if clipped {
                cull.clipped += 1;
            }
            continue;
        }
        for v in poly.iter_mut() {
            v.p = proj.screen(v.p);
        }
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for v in &poly {
            lo = lo.min(v.p);
            hi = hi.max(v.p);
        }
        if hi.x <= 0.0 || lo.x >= wf || hi.y <= 0.0 || lo.y >= hf {
            cull.offscreen += 1;
            if clipped {
                cull.clipped += 1;
            }
            continue;
        }
        if lo.x < -guard || lo.y < -guard || hi.x > guard || hi.y > guard {
            clipped |= clip_plane(&mut poly, &mut tmp, |v| v.p.x + guard);
            clipped |= clip_plane(&mut poly, &mut tmp, |v| guard - v.p.x);
            clipped |= clip_plane(&mut poly, &mut tmp, |v| v.p.y + guard);
            clipped |= clip_plane(&mut poly, &mut tmp, |v| guard - v.p.y);
        }
        if clipped {
            cull.clipped += 1;
        }
        let sv: Vec<ScreenVertex> = poly
            .iter()
            .map(|v| ScreenVertex {
                x: snap(v.p.x),
                y: snap(v.p.y),
                z: v.p.z.clamp(0.0, 1.0),
                normal: v.n,
            })
            .collect();
        let mut outcome = Outcome::Zero;
        let mut any = false;
        for k in 1..sv.len().saturating_sub(1) {
            let (a, mut b, mut c) = (sv[0], sv[k], sv[k + 1]);
            let area2 = (b.x - a.x) as i128 * (c.y - a.y) as i128
                - (c.x - a.x) as i128 * (b.y - a.y) as i128;
            if area2 == 0 {
                continue;
            }
            if area2 > 0 {
                // Counter-clockwise in y-down screen space is clockwise seen by the viewer.
                outcome = Outcome::Back;
                continue;
            }
            std::mem::swap(&mut b, &mut c);
            let (x0, x1) = (a.x.min(b.x).min(c.x), a.x.max(b.x).max(c.x));
            let (y0, y1) = (a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y));
            if x1 <= 0 || x0 >= wmax || y1 <= 0 || y0 >= hmax {
                if !matches!(outcome, Outcome::Back) {
                    outcome = Outcome::Off;
                }
                continue;
            }
            any = true;
            tris.push(ScreenTri {
                v: [a, b, c],
                face_normal: face,
                source: src as u32,
            });
        }
        if !any {
            match outcome {
                Outcome::Back => cull.backface += 1,
                Outcome::Off => cull.offscreen += 1,
                Outcome::Zero => cull.zero_area += 1,
            }
        }
    }
    cull.emitted = tris.len() as u64;
    ScreenMesh {
        width,
        height,
        subpixel_bits: bits,
        tris,
        cull,
    }
}

/// Twice the signed area of a screen triangle in sub-pixel units² (positive when emitted).
pub fn area2(t: &ScreenTri) -> i128 {
    let [a, b, c] = t.v;
    (b.x - a.x) as i128 * (c.y - a.y) as i128 - (c.x - a.x) as i128 * (b.y - a.y) as i128
}
