//! The fixed-point reference rasterizer: the golden functional model.
//!
//! Per triangle, in input order: the setup unit's function ([`crate::shade::setup`]); then
//! coverage solved per row ([`super::coverage`]) and every attribute evaluated *directly* at
//! each pixel from its plane (`A0 + gx·(x−ax) + gy·(y−ay)`, exact, one rounding into the
//! consumer's format). Depth test LESS. It knows nothing of lanes, subdivision or cycles; the
//! device must reproduce its framebuffer bit for bit.

use crate::fixed::round::{round_shift, Rounder};
use crate::fixed::{Counters, OverflowError};
use crate::hw::Functional;
use crate::metrics::Image;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::datapath::{
    round_const, ConstRound, Datapath, DynRound, FastCounts, KernelRound, KernelTally, PhongMemo,
    PixelKernel, UNIT_SHIFT,
};
use crate::shade::frame::Frame;
use crate::shade::plane::{Plane, TriGeom};
use crate::shade::setup::{setup_memo, setup_with, SetupCounters, TriSetup, VertexMemo};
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
    /// The i64 rounding by `shift` (valid for shift ≤ 63, the fast path's precondition).
    rounder: Rounder,
    /// `rounder`'s constants for the add-and-shift form (see [`Interp::round_fast`]).
    bias: i64,
    lsb: i64,
}

impl Interp {
    /// `round(v / 2^shift)`, the rounder's function written `(v + bias + ((v >> s) & lsb)) >> s`
    /// (`v = q·2^s + rem` gives `q + ((rem + bias + (q & lsb)) >> s)`, [`Rounder::round`]);
    /// valid for shift ≤ 62 and |v| < 2^62 (the fast path's proof), where the sum cannot
    /// overflow. No clamp: the caller proved the span in range.
    #[inline(always)]
    fn round_fast(&self, v: i64) -> i64 {
        (v + self.bias + ((v >> self.shift) & self.lsb)) >> self.shift
    }

    /// True when the plane's rounded values at pixels `xs` and `xl` (≥ xs) of row `y` both lie
    /// in `[lo, hi]`: then so does every pixel between, since the plane is linear along the
    /// row and the rounding is monotone — no pixel of the span clamps or saturates.
    #[inline(always)]
    fn span_in_range(&self, p: &Plane, a: (i64, i64), y: i64, xs: i64, xl: i64) -> bool {
        let v0 = self.round_fast(p.eval_i64(a, xs, y));
        let v1 = self.round_fast(p.eval_i64(a, xl, y));
        v0 >= self.lo && v0 <= self.hi && v1 >= self.lo && v1 <= self.hi
    }

    /// [`Interp::apply`] for a value that fits an i64 (`shift` ≤ 63): the same rounding (a
    /// branch-free [`Rounder`], equal to `round_shift`), the same clamp and saturation count;
    /// the caller adds the operation count.
    #[inline(always)]
    fn apply64(&self, v: i64, c: &mut Counters) -> i64 {
        let (q, _) = self.rounder.round(v);
        if q < self.lo {
            c.saturations += 1;
            self.lo
        } else if q > self.hi {
            c.saturations += 1;
            self.hi
        } else {
            q
        }
    }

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
    let interp = |shift: u32, lo: i64, hi: i64| {
        let rounder = Rounder::new(shift.min(63), ri);
        let (bias, lsb) = rounder.bias_lsb();
        Interp {
            shift,
            lo,
            hi,
            rounder,
            bias,
            lsb,
        }
    };
    let zi = interp(g, 0, fm.depth.max_raw());
    let ci = interp(g + fm.color.frac(), 0, 255);
    let ni = interp(g, fm.normal.min_raw(), fm.normal.max_raw());
    // Every consumer rounding is a right shift of at most 62 bits: the i64 fast path applies.
    let shifts_fit = zi.shift <= 62 && ci.shift <= 62 && ni.shift <= 62;
    let mut fc = FastCounts::default();
    let kernel = dp.pixel_kernel(&fr);
    let uses_phong = matches!(
        cfg.method,
        crate::shade::Method::Phong | crate::shade::Method::Adaptive
    );
    let uniform = kernel
        .as_ref()
        .and_then(|k| k.uniform_rounding())
        .filter(|&r| r == ri && ni.shift == UNIT_SHIFT && zi.shift == UNIT_SHIFT);
    let mut memo = kernel.as_ref().filter(|_| uses_phong).map(|k| k.memo(&dp));
    let mut nodes: Vec<[i64; 3]> = Vec::new();
    let mut row_normals: Vec<[i64; 3]> = Vec::new();
    // Shared vertices take their quantised values from the memo (the same values and
    // counts as computing them again), as in the device's setup unit.
    let mut vmemo = VertexMemo::default();
    for t in &screen.tris {
        let s = match kernel.as_ref() {
            Some(k) => setup_memo(
                &mut dp,
                &fr,
                t,
                screen.subpixel_bits,
                cfg,
                &mut sc,
                k,
                &mut fc,
                &mut vmemo,
            )?,
            None => setup_with(
                &mut dp,
                &fr,
                t,
                screen.subpixel_bits,
                cfg,
                &mut sc,
                None,
                &mut fc,
            )?,
        };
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
        // The per-triangle proof that every plane this class evaluates fits an i64 at every
        // pixel a covered centre can lie in (and the one after a span's end, where a walk
        // stops): then the i64 walk below gives the direct form's exact value.
        let (dx, dy) = pixel_extent(&geom);
        let fast = shifts_fit
            && s.depth.fits_i64(dx, dy)
            && match s.class {
                Class::Flat => true,
                Class::Gouraud => s.color.iter().all(|p| p.fits_i64(dx, dy)),
                Class::Phong => s.normal.iter().all(|p| p.fits_i64(dx, dy)),
            };
        let mut err: Option<OverflowError> = None;
        for_each_span(&geom.v, geom.sub_bits, w, h, |y, x0, x1| {
            if err.is_some() {
                return;
            }
            let n = (x1 - x0) as u64;
            stats.pixels += n;
            let row = y as usize * w as usize;
            let (yy, xs, xe) = (y as i64, x0 as i64, x1 as i64);
            let span = row + x0 as usize..row + x1 as usize;
            match s.class {
                Class::Flat if fast => {
                    stats.pixels_flat += n;
                    let (d, px) = (&mut depth[span.clone()], &mut image.pixels[span]);
                    stats.writes +=
                        flat_span(&s.depth, a, yy, xs, &zi, s.flat, d, px, &mut interp_c);
                }
                Class::Gouraud if fast => {
                    stats.pixels_gouraud += n;
                    let (d, px) = (&mut depth[span.clone()], &mut image.pixels[span]);
                    stats.writes += gouraud_span(
                        &s.depth,
                        &s.color,
                        a,
                        yy,
                        xs,
                        &zi,
                        &ci,
                        d,
                        px,
                        &mut interp_c,
                    );
                }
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
                Class::Phong
                    if fast && matches!(cfg.normalize, Normalize::Exact | Normalize::Slerp) =>
                {
                    stats.pixels_phong += n;
                    let (d, px) = (&mut depth[span.clone()], &mut image.pixels[span]);
                    let p = PhongSpan {
                        np: &s.normal,
                        zp: &s.depth,
                        a,
                        y: yy,
                        xs,
                        ni: &ni,
                        zi: &zi,
                        uniform,
                    };
                    let km = match (kernel.as_ref(), memo.as_mut()) {
                        (Some(k), Some(m)) => Some((k, m)),
                        _ => None,
                    };
                    let res = phong_exact_span(
                        &mut dp,
                        &fr,
                        km,
                        &p,
                        d,
                        px,
                        &mut interp_c,
                        &mut fc,
                        &mut stats,
                    );
                    if let Err(e) = res {
                        err = Some(e);
                    }
                }
                Class::Phong => {
                    stats.pixels_phong += n;
                    // The span's normals, per pixel, from their planes.
                    row_normals.clear();
                    if fast {
                        normal_span(
                            &s.normal,
                            a,
                            yy,
                            xs,
                            xe,
                            &ni,
                            &mut row_normals,
                            &mut interp_c,
                        );
                    } else {
                        for x in xs..xe {
                            row_normals.push(
                                [0, 1, 2].map(|k| {
                                    ni.apply(s.normal[k].eval(a, x, yy), ri, &mut interp_c)
                                }),
                            );
                        }
                    }
                    let zrow = if fast { s.depth.eval_i64(a, xs, yy) } else { 0 };
                    let res = shade_phong_span(
                        &mut dp,
                        &fr,
                        cfg.normalize,
                        &row_normals,
                        &mut nodes,
                        &mut stats,
                        kernel.as_ref(),
                        &mut fc,
                        memo.as_mut(),
                        |i, color| {
                            let x = xs + i as i64;
                            let z = if fast {
                                interp_c.ops += 1;
                                zi.apply64(zrow + s.depth.gx * i as i64, &mut interp_c) as u32
                            } else {
                                zi.apply(s.depth.eval(a, x, yy), ri, &mut interp_c) as u32
                            };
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
    }
    dp.add_fast_counts(&fc);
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

/// Largest |x − ax| and |y − ay| over the pixels whose centres can lie in the triangle, plus
/// one pixel on each side (a walk's last step lands one pixel past a span's end).
fn pixel_extent(g: &TriGeom) -> (i64, i64) {
    let s = g.sub_bits;
    let (xs, ys) = (g.v.map(|p| p.0), g.v.map(|p| p.1));
    let (x_lo, x_hi) = (
        (xs.iter().min().copied().unwrap_or(0) >> s) - 1,
        (xs.iter().max().copied().unwrap_or(0) >> s) + 2,
    );
    let (y_lo, y_hi) = (
        (ys.iter().min().copied().unwrap_or(0) >> s) - 1,
        (ys.iter().max().copied().unwrap_or(0) >> s) + 2,
    );
    let (ax, ay) = g.anchor;
    ((ax - x_lo).max(x_hi - ax), (ay - y_lo).max(y_hi - ay))
}

/// A flat span on the i64 path: depth walked from the span start, early depth test, the
/// triangle's constant colour. Returns the writes.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn flat_span(
    zp: &Plane,
    a: (i64, i64),
    y: i64,
    xs: i64,
    zi: &Interp,
    color: [u8; 3],
    depth: &mut [u32],
    px: &mut [[u8; 3]],
    c: &mut Counters,
) -> u64 {
    let mut v = zp.eval_i64(a, xs, y);
    let mut writes = 0;
    c.ops += depth.len() as u64;
    if zi.span_in_range(zp, a, y, xs, xs + depth.len() as i64 - 1) {
        for (d, p) in depth.iter_mut().zip(px.iter_mut()) {
            let z = zi.round_fast(v) as u32;
            if z < *d {
                *d = z;
                *p = color;
                writes += 1;
            }
            v += zp.gx;
        }
        return writes;
    }
    for (d, p) in depth.iter_mut().zip(px.iter_mut()) {
        let z = zi.apply64(v, c) as u32;
        if z < *d {
            *d = z;
            *p = color;
            writes += 1;
        }
        v += zp.gx;
    }
    writes
}

/// A Gouraud span on the i64 path: depth and the three intensities walked from the span
/// start; a fragment that fails the depth test cannot change the image, so its intensities
/// are not rounded (exactly what the checked loop counts). Returns the writes.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gouraud_span(
    zp: &Plane,
    cp: &[Plane; 3],
    a: (i64, i64),
    y: i64,
    xs: i64,
    zi: &Interp,
    ci: &Interp,
    depth: &mut [u32],
    px: &mut [[u8; 3]],
    c: &mut Counters,
) -> u64 {
    let mut v = zp.eval_i64(a, xs, y);
    let mut cv = [
        cp[0].eval_i64(a, xs, y),
        cp[1].eval_i64(a, xs, y),
        cp[2].eval_i64(a, xs, y),
    ];
    let cg = [cp[0].gx, cp[1].gx, cp[2].gx];
    let mut writes = 0u64;
    let xl = xs + depth.len() as i64 - 1;
    if zi.span_in_range(zp, a, y, xs, xl) && cp.iter().all(|p| ci.span_in_range(p, a, y, xs, xl)) {
        let gz = zp.gx;
        let [mut c0, mut c1, mut c2] = cv;
        for (d, p) in depth.iter_mut().zip(px.iter_mut()) {
            let z = zi.round_fast(v) as u32;
            if z < *d {
                *d = z;
                *p = [
                    ci.round_fast(c0) as u8,
                    ci.round_fast(c1) as u8,
                    ci.round_fast(c2) as u8,
                ];
                writes += 1;
            }
            v += gz;
            c0 += cg[0];
            c1 += cg[1];
            c2 += cg[2];
        }
        c.ops += depth.len() as u64 + 3 * writes;
        return writes;
    }
    for (d, p) in depth.iter_mut().zip(px.iter_mut()) {
        let z = zi.apply64(v, c) as u32;
        if z < *d {
            *d = z;
            // Written out: `[_; 3].map` with a closure is not inlined here.
            *p = [
                ci.apply64(cv[0], c) as u8,
                ci.apply64(cv[1], c) as u8,
                ci.apply64(cv[2], c) as u8,
            ];
            writes += 1;
        }
        v += zp.gx;
        for k in 0..3 {
            cv[k] += cg[k];
        }
    }
    c.ops += depth.len() as u64 + 3 * writes;
    writes
}

/// The interpolated normals of a Phong span on the i64 path.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn normal_span(
    np: &[Plane; 3],
    a: (i64, i64),
    y: i64,
    xs: i64,
    xe: i64,
    ni: &Interp,
    out: &mut Vec<[i64; 3]>,
    c: &mut Counters,
) {
    let mut nv = [
        np[0].eval_i64(a, xs, y),
        np[1].eval_i64(a, xs, y),
        np[2].eval_i64(a, xs, y),
    ];
    let ng = [np[0].gx, np[1].gx, np[2].gx];
    for _ in xs..xe {
        out.push([
            ni.apply64(nv[0], c),
            ni.apply64(nv[1], c),
            ni.apply64(nv[2], c),
        ]);
        for k in 0..3 {
            nv[k] += ng[k];
        }
    }
    c.ops += 3 * (xe - xs) as u64;
}

/// A Phong span's planes and position, for [`phong_exact_span`].
struct PhongSpan<'a> {
    np: &'a [Plane; 3],
    zp: &'a Plane,
    a: (i64, i64),
    y: i64,
    xs: i64,
    ni: &'a Interp,
    zi: &'a Interp,
    /// The frame's uniform rounding when it also covers the normal and depth
    /// interpolations (see [`PixelKernel::uniform_rounding`]).
    uniform: Option<crate::fixed::Rounding>,
}

/// A Phong span with exact normalisation on the i64 path: per pixel, the normals and depth
/// walked from the span start, the fused kernels with their memo tables (the checked ones
/// wherever those cannot prove their result), then the depth test. Every fragment is lit,
/// as in the checked loop, so the units' counts are the same. Where the span's end values
/// prove that no normal component and no depth clamps ([`Interp::span_in_range`]), the
/// interpolations are bare roundings.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn phong_exact_span(
    dp: &mut Datapath,
    fr: &Frame,
    km: Option<(&PixelKernel, &mut PhongMemo)>,
    p: &PhongSpan,
    depth: &mut [u32],
    px: &mut [[u8; 3]],
    ic: &mut Counters,
    fc: &mut FastCounts,
    stats: &mut RenderStats,
) -> Result<(), OverflowError> {
    let (np, a, y, xs) = (p.np, p.a, p.y, p.xs);
    let mut nv = [
        np[0].eval_i64(a, xs, y),
        np[1].eval_i64(a, xs, y),
        np[2].eval_i64(a, xs, y),
    ];
    let ng = [np[0].gx, np[1].gx, np[2].gx];
    let mut zv = p.zp.eval_i64(a, xs, y);
    let gz = p.zp.gx;
    let (mut skipped, mut writes) = (0u64, 0u64);
    ic.ops += 4 * depth.len() as u64;
    let xl = xs + depth.len() as i64 - 1;
    let clean = p.zi.span_in_range(p.zp, a, y, xs, xl)
        && np.iter().all(|q| p.ni.span_in_range(q, a, y, xs, xl));
    let mut tally = KernelTally::default();
    match km {
        Some((k, memo)) if clean && k.lin_safe() => {
            let mut st = CleanSpan {
                nv,
                ng,
                zv,
                gz,
                tally: &mut tally,
                skipped: &mut skipped,
                writes: &mut writes,
            };
            use crate::fixed::mode::{HalfEven, HalfUp, Trunc};
            use crate::fixed::Rounding as R;
            match p.uniform {
                Some(R::Truncate) => phong_clean::<ConstRound<Trunc>, ConstRound<Trunc>>(
                    dp, fr, k, memo, p, &mut st, depth, px,
                )?,
                Some(R::HalfUp) => phong_clean::<ConstRound<HalfUp>, ConstRound<HalfUp>>(
                    dp, fr, k, memo, p, &mut st, depth, px,
                )?,
                Some(R::HalfEven) => phong_clean::<ConstRound<HalfEven>, ConstRound<HalfEven>>(
                    dp, fr, k, memo, p, &mut st, depth, px,
                )?,
                None => phong_clean::<DynRound, DynRound>(dp, fr, k, memo, p, &mut st, depth, px)?,
            }
        }
        km => {
            let mut km = km;
            for (d, px) in depth.iter_mut().zip(px.iter_mut()) {
                let nrm = [
                    p.ni.apply64(nv[0], ic),
                    p.ni.apply64(nv[1], ic),
                    p.ni.apply64(nv[2], ic),
                ];
                // Fused kernel, else the per-unit fast kernels, else the checked ones: each
                // returns the checked kernel's value and counts, or declines having counted
                // nothing.
                let u = match km.as_mut() {
                    Some((k, m)) => k.normalize_memo::<DynRound>(nrm, m, &mut tally),
                    None => dp.normalize_fast(nrm, fc),
                };
                let u = match u {
                    Some(u) => u,
                    None => dp.normalize_exact(nrm)?,
                };
                let c = match km.as_mut() {
                    Some((k, m)) if k.lin_safe() => k.color_memo::<DynRound>(u, m, &mut tally),
                    Some((k, _)) => k.color(u, fc),
                    None => dp.pixel_color_fast(u, fr, fc),
                };
                let (c, sk) = match c {
                    Some(r) => r,
                    None => dp.pixel_color(u, fr)?,
                };
                skipped += sk as u64;
                let z = p.zi.apply64(zv, ic) as u32;
                if z < *d {
                    *d = z;
                    *px = c;
                    writes += 1;
                }
                for k in 0..3 {
                    nv[k] += ng[k];
                }
                zv += gz;
            }
        }
    }
    tally.commit(fc);
    stats.specular_skipped += skipped;
    stats.writes += writes;
    Ok(())
}

/// The walking state of a clean Phong span ([`phong_clean`]).
struct CleanSpan<'a> {
    nv: [i64; 3],
    ng: [i64; 3],
    zv: i64,
    gz: i64,
    tally: &'a mut KernelTally,
    skipped: &'a mut u64,
    writes: &'a mut u64,
}

/// Rounding of the span's interpolations: the interp's own constants, or (when the frame's
/// uniform rounding covers them too) compile-time ones.
trait InterpRound {
    /// `round(v / 2^shift)` of `i` (no clamp: the span is proven in range).
    fn interp(i: &Interp, v: i64) -> i64;
}

impl InterpRound for DynRound {
    #[inline(always)]
    fn interp(i: &Interp, v: i64) -> i64 {
        i.round_fast(v)
    }
}

impl<M: crate::fixed::mode::RoundMode> InterpRound for ConstRound<M> {
    #[inline(always)]
    fn interp(_: &Interp, v: i64) -> i64 {
        round_const::<M, UNIT_SHIFT>(v).0
    }
}

/// The per-pixel loop of a Phong span whose normals and depth are proven in range, with the
/// memo kernels (`P`: their rounding; `I`: the interpolations').
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn phong_clean<P: KernelRound, I: InterpRound>(
    dp: &mut Datapath,
    fr: &Frame,
    k: &PixelKernel,
    memo: &mut PhongMemo,
    p: &PhongSpan,
    st: &mut CleanSpan,
    depth: &mut [u32],
    px: &mut [[u8; 3]],
) -> Result<(), OverflowError> {
    let (mut nv, ng, mut zv, gz) = (st.nv, st.ng, st.zv, st.gz);
    let (mut skipped, mut writes) = (0u64, 0u64);
    let mut tally = *st.tally;
    for (d, px) in depth.iter_mut().zip(px.iter_mut()) {
        let nrm = [
            I::interp(p.ni, nv[0]),
            I::interp(p.ni, nv[1]),
            I::interp(p.ni, nv[2]),
        ];
        let u = match k.normalize_memo::<P>(nrm, memo, &mut tally) {
            Some(u) => u,
            None => dp.normalize_exact(nrm)?,
        };
        let (c, sk) = match k.color_memo::<P>(u, memo, &mut tally) {
            Some(r) => r,
            None => dp.pixel_color(u, fr)?,
        };
        skipped += sk as u64;
        let z = I::interp(p.zi, zv) as u32;
        if z < *d {
            *d = z;
            *px = c;
            writes += 1;
        }
        nv[0] += ng[0];
        nv[1] += ng[1];
        nv[2] += ng[2];
        zv += gz;
    }
    *st.tally = tally;
    *st.skipped += skipped;
    *st.writes += writes;
    Ok(())
}

/// The fast kernels' counting context of a Phong span: deferred counts, the memo tables
/// and the memo kernels' tally (committed at the span's end).
struct Cx<'a> {
    fc: &'a mut FastCounts,
    memo: Option<&'a mut PhongMemo>,
    tally: KernelTally,
}

/// Exact normalisation: the fast kernel, or the checked one wherever the fast kernel cannot
/// prove its result (same value, same counts either way).
#[inline(always)]
fn normalize(
    dp: &mut Datapath,
    k: Option<&PixelKernel>,
    n: [i64; 3],
    cx: &mut Cx,
) -> Result<[i64; 3], OverflowError> {
    let fast = match (k, cx.memo.as_deref_mut()) {
        (Some(k), Some(m)) => k.normalize_memo::<DynRound>(n, m, &mut cx.tally),
        (Some(k), None) => k.normalize(n, cx.fc),
        (None, _) => dp.normalize_fast(n, cx.fc),
    };
    match fast {
        Some(u) => Ok(u),
        None => dp.normalize_exact(n),
    }
}

/// Shades one Phong span from its per-pixel interpolated normals (`normals[i]` is pixel
/// `xl + i`), exact or by the z-recurrence, calling `write(i, colour)`, which does the depth
/// test and returns whether it wrote.
#[allow(clippy::too_many_arguments)]
fn shade_phong_span(
    dp: &mut Datapath,
    fr: &Frame,
    mode: Normalize,
    normals: &[[i64; 3]],
    nodes: &mut Vec<[i64; 3]>,
    stats: &mut RenderStats,
    kernel: Option<&PixelKernel>,
    fc: &mut FastCounts,
    memo: Option<&mut PhongMemo>,
    mut write: impl FnMut(usize, [u8; 3]) -> bool,
) -> Result<(), OverflowError> {
    let n = normals.len();
    let cx = &mut Cx {
        fc,
        memo,
        tally: KernelTally::default(),
    };
    let res = (|| -> Result<(), OverflowError> {
        let mut emit = |dp: &mut Datapath,
                        cx: &mut Cx,
                        i: usize,
                        nrm: [i64; 3]|
         -> Result<(), OverflowError> {
            let fast = match (kernel, cx.memo.as_deref_mut()) {
                (Some(k), Some(m)) if k.lin_safe() => {
                    k.color_memo::<DynRound>(nrm, m, &mut cx.tally)
                }
                (Some(k), _) => k.color(nrm, cx.fc),
                (None, _) => dp.pixel_color_fast(nrm, fr, cx.fc),
            };
            let (c, skipped) = match fast {
                Some(r) => r,
                None => dp.pixel_color(nrm, fr)?,
            };
            stats.specular_skipped += skipped as u64;
            stats.writes += write(i, c) as u64;
            Ok(())
        };
        match mode {
            Normalize::Exact | Normalize::Slerp => {
                for (i, &nv) in normals.iter().enumerate() {
                    let u = normalize(dp, kernel, nv, cx)?;
                    emit(dp, cx, i, u)?;
                }
                Ok(())
            }
            Normalize::Znorm => {
                let len = (n - 1) as u32;
                let na = normalize(dp, kernel, normals[0], cx)?;
                let nb = if n > 1 {
                    normalize(dp, kernel, normals[n - 1], cx)?
                } else {
                    na
                };
                // The plan's units are counted by the units themselves, in program order with the
                // fast kernels' deferred counts: only totals are reported.
                let plan = znorm::plan(dp, fr, na, nb, len)?;
                match plan.fallback {
                    Some(Fallback::EndsOnly) => {
                        stats.znorm_spans_ends_only += 1;
                        emit(dp, cx, 0, na)?;
                        if n > 1 {
                            emit(dp, cx, 1, nb)?;
                        }
                        Ok(())
                    }
                    Some(f) => {
                        match f {
                            Fallback::Antiparallel => stats.znorm_spans_antiparallel += 1,
                            _ => stats.znorm_spans_depth_limit += 1,
                        }
                        // The ends are already normalised; the interior is normalised exactly.
                        emit(dp, cx, 0, na)?;
                        for (i, &nv) in normals.iter().enumerate().take(n - 1).skip(1) {
                            let u = normalize(dp, kernel, nv, cx)?;
                            emit(dp, cx, i, u)?;
                        }
                        emit(dp, cx, n - 1, nb)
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
                            emit(dp, cx, i, nrm)?;
                        }
                        Ok(())
                    }
                }
            }
        }
    })();
    cx.tally.commit(cx.fc);
    res
}
