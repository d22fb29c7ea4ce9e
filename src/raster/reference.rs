//! The fixed-point reference rasterizer: the golden functional model.
//!
//! Per triangle, in input order: the setup unit's function ([`crate::shade::setup`]); then
//! coverage solved per row ([`super::coverage`]) and every attribute evaluated *directly* at
//! each pixel from its plane (`A0 + gx·(x−ax) + gy·(y−ay)`, exact, one rounding into the
//! consumer's format). Depth test LESS. It knows nothing of lanes, subdivision or cycles; the
//! device must reproduce its framebuffer bit for bit.

use crate::fixed::round::round_shift;
use crate::fixed::{Counters, OverflowError};
use crate::hw::Functional;
use crate::metrics::Image;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;
use crate::shade::plane::{Plane, TriGeom};
use crate::shade::setup::{setup, SetupCounters, TriSetup};
use crate::shade::znorm::{self, Fallback};
use crate::shade::{Class, Normalize, ShadeConfig};

use super::coverage::for_each_span;
use super::stats::RenderStats;

/// A reference render: the image, its depth buffer and what it counted.
#[derive(Debug, Clone)]
pub struct RefOutput {
    /// Framebuffer.
    pub image: Image,
    /// Depth buffer (depth-format raw values; `u32::MAX` where nothing was written).
    pub depth: Vec<u32>,
    /// Counts.
    pub stats: RenderStats,
    /// Per-unit counters by name.
    pub units: Vec<(&'static str, Counters)>,
}

/// Interpolation into a consumer format: `round(V / 2^shift)` clamped to `[lo, hi]`,
/// counting saturations and rounding events.
#[derive(Debug, Clone, Copy)]
struct Interp {
    shift: u32,
    lo: i64,
    hi: i64,
}

impl Interp {
    #[inline]
    fn apply(&self, v: i128, r: crate::fixed::Rounding, c: &mut Counters) -> i64 {
        let q = round_shift(v, self.shift, r);
        c.ops += 1;
        if q < self.lo as i128 {
            c.saturations += 1;
            self.lo
        } else if q > self.hi as i128 {
            c.saturations += 1;
            self.hi
        } else {
            q as i64
        }
    }
}

/// Renders `screen` with the functional section `func` and the method choices `cfg`.
pub fn render(
    scene: &Scene,
    screen: &ScreenMesh,
    func: &Functional,
    cfg: &ShadeConfig,
) -> Result<RefOutput, OverflowError> {
    let (w, h) = (screen.width, screen.height);
    let mut dp = Datapath::new(func, scene.material.n);
    let fr = Frame::new(scene, func, &dp);
    let mut image = Image::new(w, h, scene.background);
    let mut depth = vec![u32::MAX; (w as usize) * (h as usize)];
    let mut stats = RenderStats::default();
    let c = &screen.cull;
    stats.triangles.input = c.input;
    stats.triangles.culled_backface = c.backface;
    stats.triangles.culled_offscreen = c.offscreen;
    stats.triangles.culled_zero_area = c.zero_area;
    stats.triangles.clipped = c.clipped;
    let mut sc = SetupCounters::default();
    let mut interp_c = Counters::default();
    let fm = func.formats;
    let g = func.gradient_extra_bits;
    let ri = func.rounding.interp;
    let zi = Interp {
        shift: g,
        lo: 0,
        hi: fm.depth.max_raw(),
    };
    let ci = Interp {
        shift: g + fm.color.frac(),
        lo: 0,
        hi: 255,
    };
    let ni = Interp {
        shift: g,
        lo: fm.normal.min_raw(),
        hi: fm.normal.max_raw(),
    };
    let mut nodes: Vec<[i64; 3]> = Vec::new();
    let mut row_normals: Vec<[i64; 3]> = Vec::new();
    for t in &screen.tris {
        let s = setup(&mut dp, &fr, t, screen.subpixel_bits, cfg, &mut sc)?;
        match s.class {
            Class::Flat => {
                stats.triangles.shaded_flat += 1;
                stats.interp_skipped_triangles += 1;
            }
            Class::Gouraud => stats.triangles.shaded_gouraud += 1,
            Class::Phong => stats.triangles.shaded_phong += 1,
        }
        if cfg.method == crate::shade::Method::Adaptive && s.class != Class::Phong {
            stats.phong_skipped_triangles += 1;
        }
        let TriSetup { geom, .. } = s;
        let a = geom.anchor;
        let mut err: Option<OverflowError> = None;
        for_each_span(&geom.v, geom.sub_bits, w, h, |y, x0, x1| {
            if err.is_some() {
                return;
            }
            let n = (x1 - x0) as u64;
            stats.pixels += n;
            let row = y as usize * w as usize;
            let (yy, xs, xe) = (y as i64, x0 as i64, x1 as i64);
            match s.class {
                Class::Flat => {
                    stats.pixels_flat += n;
                    for x in xs..xe {
                        let z = zi.apply(s.depth.eval(a, x, yy), ri, &mut interp_c) as u32;
                        let idx = row + x as usize;
                        if z < depth[idx] {
                            depth[idx] = z;
                            image.pixels[idx] = s.flat;
                            stats.writes += 1;
                        }
                    }
                }
                Class::Gouraud => {
                    stats.pixels_gouraud += n;
                    for x in xs..xe {
                        let z = zi.apply(s.depth.eval(a, x, yy), ri, &mut interp_c) as u32;
                        let idx = row + x as usize;
                        if z < depth[idx] {
                            let c = [0, 1, 2].map(|k| {
                                ci.apply(s.color[k].eval(a, x, yy), ri, &mut interp_c) as u8
                            });
                            depth[idx] = z;
                            image.pixels[idx] = c;
                            stats.writes += 1;
                        }
                    }
                }
                Class::Phong => {
                    stats.pixels_phong += n;
                    let normal_at = |x: i64, c: &mut Counters| {
                        [0, 1, 2].map(|k| ni.apply(s.normal[k].eval(a, x, yy), ri, c))
                    };
                    // The span's normals, per pixel, from their planes.
                    row_normals.clear();
                    for x in xs..xe {
                        row_normals.push(normal_at(x, &mut interp_c));
                    }
                    let res = shade_phong_span(
                        &mut dp,
                        &fr,
                        cfg.normalize,
                        &row_normals,
                        &mut nodes,
                        &mut stats,
                        |i, color| {
                            let x = xs + i as i64;
                            let z = zi.apply(s.depth.eval(a, x, yy), ri, &mut interp_c) as u32;
                            let idx = row + x as usize;
                            if z < depth[idx] {
                                depth[idx] = z;
                                image.pixels[idx] = color;
                                true
                            } else {
                                false
                            }
                        },
                    );
                    if let Err(e) = res {
                        err = Some(e);
                    }
                }
            }
        });
        if let Some(e) = err {
            return Err(e);
        }
        let _ = TriGeom::new;
        let _ = Plane::default;
    }
    stats.roots = dp.roots;
    let mut units = dp.unit_counters();
    units.push(("setup_div", sc.div));
    units.push(("interp", interp_c));
    stats.saturations = units.iter().map(|(_, c)| c.saturations).sum();
    Ok(RefOutput {
        image,
        depth,
        stats,
        units,
    })
}

/// Shades one Phong span from its per-pixel interpolated normals (`normals[i]` is pixel
/// `xl + i`), exact or by the z-recurrence, calling `write(i, colour)`, which does the depth
/// test and returns whether it wrote.
fn shade_phong_span(
    dp: &mut Datapath,
    fr: &Frame,
    mode: Normalize,
    normals: &[[i64; 3]],
    nodes: &mut Vec<[i64; 3]>,
    stats: &mut RenderStats,
    mut write: impl FnMut(usize, [u8; 3]) -> bool,
) -> Result<(), OverflowError> {
    let n = normals.len();
    let mut emit = |dp: &mut Datapath,
                    stats: &mut RenderStats,
                    i: usize,
                    nrm: [i64; 3]|
     -> Result<(), OverflowError> {
        let (c, skipped) = dp.pixel_color(nrm, fr)?;
        stats.specular_skipped += skipped as u64;
        stats.writes += write(i, c) as u64;
        Ok(())
    };
    match mode {
        Normalize::Exact | Normalize::Slerp => {
            for (i, &nv) in normals.iter().enumerate() {
                let u = dp.normalize_exact(nv)?;
                emit(dp, stats, i, u)?;
            }
            Ok(())
        }
        Normalize::Znorm => {
            let len = (n - 1) as u32;
            let na = dp.normalize_exact(normals[0])?;
            let nb = if n > 1 {
                dp.normalize_exact(normals[n - 1])?
            } else {
                na
            };
            let plan = znorm::plan(dp, fr, na, nb, len)?;
            match plan.fallback {
                Some(Fallback::EndsOnly) => {
                    stats.znorm_spans_ends_only += 1;
                    emit(dp, stats, 0, na)?;
                    if n > 1 {
                        emit(dp, stats, 1, nb)?;
                    }
                    Ok(())
                }
                Some(f) => {
                    match f {
                        Fallback::Antiparallel => stats.znorm_spans_antiparallel += 1,
                        _ => stats.znorm_spans_depth_limit += 1,
                    }
                    // The ends are already normalised; the interior is normalised exactly.
                    emit(dp, stats, 0, na)?;
                    for (i, &nv) in normals.iter().enumerate().take(n - 1).skip(1) {
                        let u = dp.normalize_exact(nv)?;
                        emit(dp, stats, i, u)?;
                    }
                    emit(dp, stats, n - 1, nb)
                }
                None => {
                    stats.znorm_spans_recurrence += 1;
                    stats.znorm_levels += plan.levels as u64;
                    znorm::all_nodes(dp, &plan, na, nb, nodes)?;
                    let ub = dp.func.formats.znorm_u.frac();
                    for i in 0..n {
                        let (j, rem, u) = znorm::param(i as u32, len, plan.levels, ub);
                        let nrm = if rem == 0 {
                            nodes[j as usize]
                        } else {
                            znorm::lerp(dp, nodes[j as usize], nodes[j as usize + 1], u)?
                        };
                        emit(dp, stats, i, nrm)?;
                    }
                    Ok(())
                }
            }
        }
    }
}
