//! Sub-pixel, sliver and giant triangles, and vertices at the coordinate limits: reference
//! against ideal, and every plane's start value and gradients recomputed exactly in i128 to
//! catch a silent wrap of the i64 values `Plane::setup` stores.

use glam::DVec3;

use crate::fixed::round::div_round;
use crate::fixed::Rounding;
use crate::hw::Functional;
use crate::scene::file::{assemble, CameraSpec, Look, ProjectionSpec};
use crate::scene::primitives;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::datapath::Datapath;
use crate::shade::frame::{quantize, quantize3, Frame};
use crate::shade::plane::{Plane, TriGeom};
use crate::shade::setup::{setup, SetupCounters};
use crate::shade::{Method, Normalize};

use super::bounds::NMSE_MAX;
use super::util::{
    cfg, compare, g, image_cfgs, look_scene, mesh, normal_near_z, screen_of, tri, Rng,
};
use super::{Measured, Variant};

/// `(A0, gx, gy)` of the plane through `a`, exactly in i128 (the formula of `Plane::setup`).
pub fn exact_plane(t: &TriGeom, a: [i64; 3], g: u32, r: Rounding) -> [i128; 3] {
    let [(x0, y0), (x1, y1), (x2, y2)] = t.v;
    let (da1, da2) = ((a[1] - a[0]) as i128, (a[2] - a[0]) as i128);
    let numx = da1 * (y2 - y0) as i128 - da2 * (y1 - y0) as i128;
    let numy = da2 * (x1 - x0) as i128 - da1 * (x2 - x0) as i128;
    let d = t.area2 as i128;
    let s = t.sub_bits;
    let half = 1i64 << (s - 1);
    let (cx, cy) = ((t.anchor.0 << s) + half, (t.anchor.1 << s) + half);
    let gx = div_round(numx << (s + g), d, r).0;
    let gy = div_round(numy << (s + g), d, r).0;
    let a0 = div_round(
        (a[0] as i128 * d + numx * (cx - x0) as i128 + numy * (cy - y0) as i128) << g,
        d,
        r,
    )
    .0;
    [a0, gx, gy]
}

fn same(p: &Plane, e: [i128; 3]) -> bool {
    p.a0 as i128 == e[0] && p.gx as i128 == e[1] && p.gy as i128 == e[2]
}

/// The stored plane is the exact one clamped to the 64-bit plane registers (a counted
/// saturation of the setup unit, not a wrap).
fn saturated(p: &Plane, e: [i128; 3]) -> bool {
    let m = crate::shade::plane::PLANE_MAX as i128;
    let c = |v: i128| v.clamp(-m - 1, m);
    !same(p, e) && p.a0 as i128 == c(e[0]) && p.gx as i128 == c(e[1]) && p.gy as i128 == c(e[2])
}

/// Planes (depth, colour, normal) whose stored i64 values differ from the exact ones, and the
/// widest exact value in bits. Setup errors are returned as messages.
pub fn plane_wraps(
    scene: &Scene,
    sm: &ScreenMesh,
    f: &Functional,
) -> Result<(u64, u64, u32), String> {
    let mut dp = Datapath::new(f, scene.material.n);
    let fr = Frame::new(scene, f, &dp);
    let mut sc = SetupCounters::default();
    let (fm, ri, rs, gb) = (
        f.formats,
        f.rounding.input,
        f.rounding.setup,
        f.gradient_extra_bits,
    );
    let (mut wraps, mut sats, mut widest) = (0u64, 0u64, 0u32);
    for t in &sm.tris {
        let gs = setup(
            &mut dp,
            &fr,
            t,
            sm.subpixel_bits,
            &cfg(Method::Gouraud, Normalize::Exact),
            &mut sc,
        )
        .map_err(|e| e.to_string())?;
        let ps = setup(
            &mut dp,
            &fr,
            t,
            sm.subpixel_bits,
            &cfg(Method::Phong, Normalize::Exact),
            &mut sc,
        )
        .map_err(|e| e.to_string())?;
        let z = [0, 1, 2].map(|i| quantize(t.v[i].z, fm.depth, ri));
        let vn = [0, 1, 2].map(|i| quantize3(t.v[i].normal, fm.normal, ri));
        let mut cols = [[0i64; 3]; 3];
        for i in 0..3 {
            cols[i] = dp.vertex_color(vn[i], &fr).map_err(|e| e.to_string())?;
        }
        let mut check = |p: &Plane, a: [i64; 3]| {
            let e = exact_plane(&gs.geom, a, gb, rs);
            widest = widest.max(
                e.iter()
                    .map(|v| 128 - v.unsigned_abs().leading_zeros())
                    .max()
                    .unwrap_or(0),
            );
            let sat = saturated(p, e);
            sats += sat as u64;
            wraps += (!same(p, e) && !sat) as u64;
        };
        check(&gs.depth, z);
        for c in 0..3 {
            check(&gs.color[c], [cols[0][c], cols[1][c], cols[2][c]]);
            check(&ps.normal[c], [vn[0][c], vn[1][c], vn[2][c]]);
        }
    }
    Ok((wraps, sats, widest))
}

/// The common verdict: plane wraps, then reference vs ideal for the three methods (NMSE and
/// saturations).
pub fn judge_mesh(scenes: &[(&str, &Scene, &ScreenMesh)], f: &Functional) -> Measured {
    let mut problems = Vec::new();
    let mut limits = Vec::new();
    let mut worst = 0.0f64;
    let mut parts = Vec::new();
    for (name, scene, sm) in scenes {
        match plane_wraps(scene, sm, f) {
            Ok((w, sat, bits)) => {
                if w > 0 {
                    problems.push(format!(
                        "{name}: {w} plane values wrapped in i64 (exact values need {bits} bits)"
                    ));
                }
                if sat > 0 {
                    limits.push(format!(
                        "{name}: {sat} planes saturate the 64-bit plane registers (exact values need {bits} bits at these sub-pixel, guard-band and gradient widths)"
                    ));
                }
                parts.push(format!(
                    "{name}: {} tris, planes ≤ {bits} bits",
                    sm.tris.len()
                ));
            }
            Err(e) => problems.push(format!("{name}: setup: {e}")),
        }
        for c in image_cfgs() {
            match compare(scene, sm, f, &c) {
                Ok(r) => {
                    if let Some(n) = r.nmse {
                        worst = worst.max(n);
                    }
                    if r.saturations.iter().all(|(u, _)| *u == "setup_div")
                        && !r.saturations.is_empty()
                    {
                        limits.push(format!(
                            "{name} {}: setup saturations {:?}",
                            c.label(),
                            r.saturations
                        ));
                    } else if !r.saturations.is_empty() {
                        problems.push(format!(
                            "{name} {}: saturations {:?}",
                            c.label(),
                            r.saturations
                        ));
                    }
                    parts.push(format!(
                        "{}: NMSE {} ({} px)",
                        c.label(),
                        r.nmse.map(g).unwrap_or("undefined".into()),
                        r.writes
                    ));
                }
                Err(e) => problems.push(format!("{name} {}: {e}", c.label())),
            }
        }
    }
    problems.truncate(5);
    let mut m = Measured::judge(worst, NMSE_MAX, "NMSE", problems, parts.join("; "));
    if !limits.is_empty() && m.outcome == super::Outcome::Pass {
        m.outcome = super::Outcome::Limit;
        m.detail = format!("limit: {}; {}", limits.join("; "), m.detail);
    }
    m
}

/// `triangles_subpixel`: 20 000 triangles, each with its three vertices inside its own pixel.
pub fn subpixel(v: &Variant) -> Measured {
    let f = &v.func;
    let s = f.subpixel_bits;
    let one = 1i64 << s;
    let mut rng = Rng(0x5b_0001);
    let mut tris = Vec::new();
    for i in 0..20_000i64 {
        let p = (i * 3) % 65536;
        let (px, py) = (p % 256, p / 256);
        let vtx = |r: &mut Rng| {
            (
                px * one + r.range(0, one - 1),
                py * one + r.range(0, one - 1),
            )
        };
        let vv = [vtx(&mut rng), vtx(&mut rng), vtx(&mut rng)];
        let n = [0, 1, 2].map(|_| normal_near_z(&mut rng, 30.0));
        let z = [0, 1, 2].map(|_| rng.unit());
        tris.extend(tri(vv, z, n, i as u32));
    }
    let sm = mesh(256, 256, s, tris);
    let scene = look_scene(256, 256);
    judge_mesh(&[("subpixel", &scene, &sm)], f)
}

fn sliver_mesh(f: &Functional, w: u32, h: u32, count: u32, max_len: f64, seed: u64) -> ScreenMesh {
    let s = f.subpixel_bits;
    let one = (1i64 << s) as f64;
    let mut rng = Rng(seed);
    let mut tris = Vec::new();
    for i in 0..count {
        let len = 64.0 + rng.unit() * (max_len - 64.0);
        let th = rng.unit() * std::f64::consts::TAU;
        let (c, sn) = (libm::cos(th), libm::sin(th));
        // Height from one sub-pixel unit to 2 px.
        let ht = (1.0 + rng.unit() * (2.0 * one - 1.0)) / one;
        let x0 = rng.unit() * w as f64;
        let y0 = rng.unit() * h as f64;
        let p = |x: f64, y: f64| ((x * one).round() as i64, (y * one).round() as i64);
        let vv = [
            p(x0, y0),
            p(x0 + len * c, y0 + len * sn),
            p(x0 + 0.5 * len * c - ht * sn, y0 + 0.5 * len * sn + ht * c),
        ];
        let n = [0, 1, 2].map(|_| normal_near_z(&mut rng, 30.0));
        // Disjoint depth bands: no two slivers cross in depth, so f64 and fixed point agree
        // on visibility.
        let z = [0, 1, 2].map(|_| (i as f64 + 0.5 * rng.unit()) / count as f64);
        tris.extend(tri(vv, z, n, i));
    }
    mesh(w, h, s, tris)
}

/// `triangles_sliver`.
pub fn sliver(v: &Variant) -> Measured {
    let f = &v.func;
    let a = sliver_mesh(f, 8192, 256, 500, 8192.0, 0x511_0001);
    let b = sliver_mesh(f, 1024, 1024, 500, 1400.0, 0x511_0002);
    let (sa, sb) = (look_scene(8192, 256), look_scene(1024, 1024));
    judge_mesh(&[("8192x256", &sa, &a), ("1024x1024", &sb, &b)], f)
}

/// A fixed camera on +z looking at the origin.
fn front_camera(perspective: bool) -> CameraSpec {
    CameraSpec {
        eye: Some([0.0, 0.0, 4.0]),
        target: Some([0.0, 0.0, 0.0]),
        up: Some([0.0, 1.0, 0.0]),
        direction: None,
        projection: Some(if perspective {
            ProjectionSpec::Perspective {
                fov_y_deg: Some(60.0),
            }
        } else {
            ProjectionSpec::Orthographic {
                half_height: Some(1.0),
            }
        }),
        near: Some(1.0),
        far: Some(7.0),
    }
}

/// A plane scaled ×10^6, facing the camera (orthographic) or as a floor through the near and
/// far planes (perspective): clipped in f64 against near, far and the guard band.
pub fn huge_plane_scene(perspective: bool) -> Result<Scene, String> {
    let mut m = primitives::plane(4);
    for p in m.positions.iter_mut() {
        *p = if perspective {
            DVec3::new(p.x * 1e6, -0.5, -p.y * 1e6)
        } else {
            *p * 1e6
        };
    }
    if let Some(ns) = m.normals.as_mut() {
        for n in ns.iter_mut() {
            *n = if perspective { DVec3::Y } else { DVec3::Z };
        }
    }
    let look = Look {
        camera: front_camera(perspective),
        resolution: [256, 256],
        ..Look::default()
    };
    assemble("huge_plane", m, &look)
}

/// `triangles_giant`.
pub fn giant(v: &Variant) -> Measured {
    let f = &v.func;
    let s = f.subpixel_bits;
    let m = f.guard_band_px << s;
    let mut rng = Rng(0x61a_0001);
    let mut tris = Vec::new();
    for i in 0..8u32 {
        let r = |rng: &mut Rng| rng.range(-m, m);
        let vv = [(r(&mut rng), -m), (m, r(&mut rng)), (r(&mut rng), m)];
        let n = [0, 1, 2].map(|_| normal_near_z(&mut rng, 30.0));
        let z = [0, 1, 2].map(|_| (i as f64 + 0.5 * rng.unit()) / 8.0);
        tris.extend(tri(vv, z, n, i));
    }
    let sm = mesh(256, 256, s, tris);
    let scene = look_scene(256, 256);
    let mut list: Vec<(String, Scene, ScreenMesh)> = vec![("guard-band".into(), scene, sm)];
    let mut problems = Vec::new();
    for persp in [false, true] {
        match huge_plane_scene(persp) {
            Ok(sc) => {
                let sm = screen_of(&sc, f);
                if sm.tris.is_empty() {
                    problems.push(format!(
                        "huge plane ({}) projected to nothing",
                        if persp { "perspective" } else { "orthographic" }
                    ));
                }
                list.push((
                    format!("×1e6 plane{}", if persp { " (perspective)" } else { "" }),
                    sc,
                    sm,
                ));
            }
            Err(e) => problems.push(format!("huge plane: {e}")),
        }
    }
    let refs: Vec<(&str, &Scene, &ScreenMesh)> =
        list.iter().map(|(n, a, b)| (n.as_str(), a, b)).collect();
    let mut out = judge_mesh(&refs, f);
    if !problems.is_empty() {
        out = Measured::judge(out.worst, out.threshold, out.metric, problems, out.detail);
    }
    out
}

/// `coords_limit`: area2 = 1 slivers corner to corner of the coordinate range with depth 0 → 1
/// and axis normals, plus the largest triangle the range holds.
pub fn coords_limit(v: &Variant) -> Measured {
    let f = &v.func;
    let s = f.subpixel_bits;
    let m = f.guard_band_px << s;
    let axes = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z];
    let mut tris = Vec::new();
    // v1 − v0 = (2m−1, 2m−2), v2 − v0 = (2m, 2m−1): area2 = ±1 with edges spanning the range.
    let base = [(-m, -m), (m - 1, m - 2), (m, m - 1)];
    let depths = [
        [0.0, 1.0, 0.5],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    ];
    let mut src = 0;
    for z in depths {
        for (i, &a) in axes.iter().enumerate() {
            let n = [a, axes[(i + 1) % 5], axes[(i + 2) % 5]];
            for vv in [base, [(-m, m), (m - 2, -(m - 1)), (m - 1, -m)]] {
                tris.extend(tri(vv, z, n, src));
                src += 1;
            }
        }
    }
    let n_sliver = tris.len();
    // The largest triangles: corners of the range, depth 0 → 1 and normals from the z cone.
    let big = [[(-m, -m), (m, -m), (-m, m)], [(m, m), (-m, m), (m, -m)]];
    for (i, vv) in big.into_iter().enumerate() {
        let z = if i == 0 {
            [0.0, 0.3, 0.6]
        } else {
            [0.7, 0.85, 1.0]
        };
        tris.extend(tri(
            vv,
            z,
            [
                DVec3::Z,
                DVec3::new(0.6, 0.0, 0.8),
                DVec3::new(0.0, -0.6, 0.8),
            ],
            100 + i as u32,
        ));
    }
    let sm = mesh(256, 256, s, tris);
    let scene = look_scene(256, 256);
    let mut out = judge_mesh(&[("limits", &scene, &sm)], f);
    out.detail = format!(
        "{n_sliver} area2 = 1 slivers over ±{m} sub-pixel units, 2 range-sized triangles; {}",
        out.detail
    );
    out
}
