//! `span_walk`: the incremental walk (`V += gx` per pixel, `V += gy` per row) against the
//! direct form `A0 + gx·(x−ax) + gy·(y−ay)` (SPEC §5), on every span length 1..8192, and a
//! framebuffer rendered by an incremental renderer against the reference's.

use glam::DVec3;

use crate::fixed::round::round_shift;
use crate::fixed::OverflowError;
use crate::hw::Functional;
use crate::metrics::Image;
use crate::raster::coverage::for_each_span;
use crate::raster::reference;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;
use crate::shade::plane::Plane;
use crate::shade::setup::{setup, SetupCounters};
use crate::shade::{Class, Method, Normalize, ShadeConfig};

use super::util::{cfg, look_scene, mesh, normal_near_z, tri, Rng};
use super::{Measured, Variant};

/// An edge-walker's view of one plane: the value at (x, y), moved one pixel at a time.
#[derive(Debug, Clone, Copy)]
pub struct Walker {
    /// Current value (i128: the walk itself never rounds or wraps).
    pub v: i128,
    x: i64,
    y: i64,
    gx: i128,
    gy: i128,
}

impl Walker {
    /// Starts at the anchor pixel with the plane's start value.
    pub fn new(p: &Plane, anchor: (i64, i64)) -> Walker {
        Walker {
            v: p.a0 as i128,
            x: anchor.0,
            y: anchor.1,
            gx: p.gx as i128,
            gy: p.gy as i128,
        }
    }

    /// Moves to (x, y) by single steps: rows first, then columns.
    pub fn move_to(&mut self, x: i64, y: i64) {
        while self.y < y {
            self.v += self.gy;
            self.y += 1;
        }
        while self.y > y {
            self.v -= self.gy;
            self.y -= 1;
        }
        while self.x < x {
            self.v += self.gx;
            self.x += 1;
        }
        while self.x > x {
            self.v -= self.gx;
            self.x -= 1;
        }
    }
}

fn bits(v: i128) -> u32 {
    128 - v.unsigned_abs().leading_zeros()
}

/// Part 1: every covered pixel of the 8192×8192 right triangle, seven planes, walk = direct.
/// Returns (pixels, mismatches, widest value in bits).
pub fn big_triangle(f: &Functional) -> Result<(u64, u64, u32), OverflowError> {
    let side = 8192u32;
    let s = f.subpixel_bits;
    let m = (side as i64) << s;
    let n = [
        DVec3::new(0.3, 0.1, 0.948_683_3).normalize(),
        DVec3::new(-0.2, 0.4, 0.894_427).normalize(),
        DVec3::Z,
    ];
    let t = tri([(0, 0), (m, 0), (0, m)], [0.1, 0.9, 0.5], n, 0).expect("non-degenerate");
    let scene = look_scene(side, side);
    let mut dp = Datapath::new(f, scene.material.n);
    let fr = Frame::new(&scene, f, &dp);
    let mut sc = SetupCounters::default();
    let gs = setup(
        &mut dp,
        &fr,
        &t,
        s,
        &cfg(Method::Gouraud, Normalize::Exact),
        &mut sc,
    )?;
    let ps = setup(
        &mut dp,
        &fr,
        &t,
        s,
        &cfg(Method::Phong, Normalize::Exact),
        &mut sc,
    )?;
    let planes = [
        gs.depth,
        gs.color[0],
        gs.color[1],
        gs.color[2],
        ps.normal[0],
        ps.normal[1],
        ps.normal[2],
    ];
    let a = gs.geom.anchor;
    let mut walkers = planes.map(|p| Walker::new(&p, a));
    let (mut pixels, mut bad, mut widest) = (0u64, 0u64, 0u32);
    for_each_span(&gs.geom.v, s, side, side, |y, x0, x1| {
        let (y, x0, x1) = (y as i64, x0 as i64, x1 as i64);
        pixels += (x1 - x0) as u64;
        for (wk, p) in walkers.iter_mut().zip(planes.iter()) {
            wk.move_to(x0, y);
            let mut v = wk.v;
            widest = widest.max(bits(v));
            for x in x0..x1 {
                if v != p.eval(a, x, y) {
                    bad += 1;
                }
                v += p.gx as i128;
            }
            widest = widest.max(bits(v - p.gx as i128));
        }
    });
    Ok((pixels, bad, widest))
}

/// An incremental renderer: the reference's per-pixel function, with every attribute taken
/// from an edge walker instead of the direct form. Gouraud and Phong (exact) only.
pub fn walk_render(
    scene: &Scene,
    screen: &ScreenMesh,
    f: &Functional,
    c: &ShadeConfig,
) -> Result<(Image, Vec<u32>), OverflowError> {
    let (w, h) = (screen.width, screen.height);
    let mut dp = Datapath::new(f, scene.material.n);
    let fr = Frame::new(scene, f, &dp);
    let mut image = Image::new(w, h, scene.background);
    let mut depth = vec![u32::MAX; w as usize * h as usize];
    let mut sc = SetupCounters::default();
    let fm = f.formats;
    let (g, ri) = (f.gradient_extra_bits, f.rounding.interp);
    for t in &screen.tris {
        let s = setup(&mut dp, &fr, t, screen.subpixel_bits, c, &mut sc)?;
        let a = s.geom.anchor;
        let mut zw = Walker::new(&s.depth, a);
        let mut cw = s.color.map(|p| Walker::new(&p, a));
        let mut nw = s.normal.map(|p| Walker::new(&p, a));
        let mut err = None;
        for_each_span(&s.geom.v, s.geom.sub_bits, w, h, |y, x0, x1| {
            let (yy, xs) = (y as i64, x0 as i64);
            zw.move_to(xs, yy);
            cw.iter_mut()
                .chain(nw.iter_mut())
                .for_each(|k| k.move_to(xs, yy));
            let (mut z, mut cv, mut nv) = (zw.v, cw.map(|k| k.v), nw.map(|k| k.v));
            for x in x0..x1 {
                let idx = y as usize * w as usize + x as usize;
                let zq = round_shift(z, g, ri).clamp(0, fm.depth.max_raw() as i128) as u32;
                let color = match s.class {
                    Class::Gouraud => Some(
                        cv.map(|v| round_shift(v, g + fm.color.frac(), ri).clamp(0, 255) as u8),
                    ),
                    _ => {
                        let n = nv.map(|v| {
                            round_shift(v, g, ri)
                                .clamp(fm.normal.min_raw() as i128, fm.normal.max_raw() as i128)
                                as i64
                        });
                        match dp.normalize_exact(n).and_then(|u| dp.pixel_color(u, &fr)) {
                            Ok((col, _)) => Some(col),
                            Err(e) => {
                                err = Some(e);
                                None
                            }
                        }
                    }
                };
                if let Some(col) = color {
                    if zq < depth[idx] {
                        depth[idx] = zq;
                        image.pixels[idx] = col;
                    }
                }
                z += s.depth.gx as i128;
                for k in 0..3 {
                    cv[k] += s.color[k].gx as i128;
                    nv[k] += s.normal[k].gx as i128;
                }
            }
        });
        if let Some(e) = err {
            return Err(e);
        }
    }
    Ok((image, depth))
}

/// Eight overlapping slivers across an 8192×64 image.
pub fn slivers(f: &Functional) -> ScreenMesh {
    let s = f.subpixel_bits;
    let one = 1i64 << s;
    let mut rng = Rng(0x57a1_0001);
    let mut tris = Vec::new();
    for i in 0..8i64 {
        let y0 = i * 7 * one + rng.range(0, one - 1);
        let v = [
            (rng.range(0, 4 * one), y0),
            (
                8192 * one - rng.range(0, 4 * one),
                y0 + rng.range(1, 8 * one),
            ),
            (rng.range(0, 64 * one), y0 + one * (1 + i) + 3),
        ];
        let n = [0, 1, 2].map(|_| normal_near_z(&mut rng, 30.0));
        let z = [0, 1, 2].map(|_| rng.unit());
        tris.extend(tri(v, z, n, i as u32));
    }
    mesh(8192, 64, s, tris)
}

/// Runs the case.
pub fn case(v: &Variant) -> Measured {
    let f = &v.func;
    let mut problems = Vec::new();
    let (pixels, bad, widest) = match big_triangle(f) {
        Ok(r) => r,
        Err(e) => {
            return Measured::judge(
                f64::INFINITY,
                0.0,
                "mismatches",
                vec![format!("setup overflow: {e}")],
                String::new(),
            )
        }
    };
    if widest > 63 {
        problems.push(format!(
            "walk values need {widest} bits: an i64 accumulator would wrap"
        ));
    }
    let sm = slivers(f);
    let scene = look_scene(sm.width, sm.height);
    let mut fb_bad = 0u64;
    for c in [
        cfg(Method::Gouraud, Normalize::Exact),
        cfg(Method::Phong, Normalize::Exact),
    ] {
        match (
            reference::render(&scene, &sm, f, &c),
            walk_render(&scene, &sm, f, &c),
        ) {
            (Ok(r), Ok((im, dep))) => {
                fb_bad += r
                    .image
                    .pixels
                    .iter()
                    .zip(im.pixels.iter())
                    .filter(|(a, b)| a != b)
                    .count() as u64;
                fb_bad += r
                    .depth
                    .iter()
                    .zip(dep.iter())
                    .filter(|(a, b)| a != b)
                    .count() as u64;
            }
            (Err(e), _) | (_, Err(e)) => problems.push(format!("{}: overflow {e}", c.label())),
        }
    }
    Measured::judge(
        (bad + fb_bad) as f64,
        0.0,
        "mismatches",
        problems,
        format!(
            "8192² right triangle: {pixels} px × 7 planes, {bad} walk≠direct, widest value {widest} bits (i64 holds 63); 8 slivers at 8192×64: {fb_bad} framebuffer/depth differences (Gouraud, Phong)"
        ),
    )
}
