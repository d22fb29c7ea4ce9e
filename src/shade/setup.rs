//! The setup-and-classify unit's function: from a snapped screen triangle to its class, its
//! attribute planes and, for flat triangles, its colour.

use crate::fixed::{Counters, OverflowError};
use crate::scene::screen::ScreenTri;

use super::classify::{classify, Decision};
use super::datapath::{Datapath, FastCounts, PixelKernel};
use super::frame::{quantize, quantize3, Frame};
use super::plane::{Plane, PlaneSetup, TriGeom};
use super::{Class, Method, ShadeConfig};

/// Everything the rest of the pipeline needs about one triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriSetup {
    /// Snapped geometry.
    pub geom: TriGeom,
    /// The shading class.
    pub class: Class,
    /// The classifier's view (adaptive only).
    pub decision: Option<Decision>,
    /// Depth plane (depth format · 2^−G).
    pub depth: Plane,
    /// Intensity planes per channel (Gouraud; colour format · 2^−G).
    pub color: [Plane; 3],
    /// Normal component planes (Phong; normal format · 2^−G).
    pub normal: [Plane; 3],
    /// The constant colour (Flat), 8 bits.
    pub flat: [u8; 3],
}

/// Counters of the setup unit's divisions.
#[derive(Debug, Clone, Copy, Default)]
pub struct SetupCounters {
    /// Plane divisions.
    pub div: Counters,
}

/// Sets up one triangle for `cfg`. Vertex normals, face normal and depths are quantised with
/// the input rounding; vertex colours come from the vertex-lighting kernel.
#[allow(clippy::needless_range_loop)] // vertices × components, indexed in parallel
pub fn setup(
    dp: &mut Datapath,
    fr: &Frame,
    t: &ScreenTri,
    sub_bits: u32,
    cfg: &ShadeConfig,
    counters: &mut SetupCounters,
) -> Result<TriSetup, OverflowError> {
    setup_with(
        dp,
        fr,
        t,
        sub_bits,
        cfg,
        counters,
        None,
        &mut FastCounts::default(),
    )
}

/// [`setup`] with the frame's fused kernel for the vertex colours (the same values; the
/// kernel's counts go to `fc`, which the caller adds to the units with
/// [`Datapath::add_fast_counts`]; where the kernel declines, the checked kernel runs).
#[allow(clippy::too_many_arguments)]
pub fn setup_with(
    dp: &mut Datapath,
    fr: &Frame,
    t: &ScreenTri,
    sub_bits: u32,
    cfg: &ShadeConfig,
    counters: &mut SetupCounters,
    kernel: Option<&PixelKernel>,
    fc: &mut FastCounts,
) -> Result<TriSetup, OverflowError> {
    setup_impl(dp, fr, t, sub_bits, cfg, counters, kernel, fc, None)
}

/// [`setup_with`] remembering, per vertex, what its quantisation and the kernel gave: a
/// vertex shared with an earlier triangle (the same f64 normal and depth) takes its quantised
/// normal, depth and colour from `memo` and adds the counts the kernel made for it to `fc`,
/// so values and counters are those of [`setup_with`]. `memo` must serve one `dp`, `fr` and
/// `kernel` only (the owner keeps it with them).
#[allow(clippy::too_many_arguments)]
pub fn setup_memo(
    dp: &mut Datapath,
    fr: &Frame,
    t: &ScreenTri,
    sub_bits: u32,
    cfg: &ShadeConfig,
    counters: &mut SetupCounters,
    kernel: &PixelKernel,
    fc: &mut FastCounts,
    memo: &mut VertexMemo,
) -> Result<TriSetup, OverflowError> {
    setup_impl(
        dp,
        fr,
        t,
        sub_bits,
        cfg,
        counters,
        Some(kernel),
        fc,
        Some(memo),
    )
}

/// One remembered vertex: the f64 bits it came from and what they gave.
#[derive(Debug, Clone, Copy, Default)]
struct MemoEntry {
    /// Normal x, y, z and depth, as f64 bits.
    key: [u64; 4],
    /// The slot holds a vertex.
    valid: bool,
    /// Quantised depth.
    z: i64,
    /// Quantised normal.
    vn: [i64; 3],
    /// The kernel's vertex colour.
    color: [i64; 3],
    /// The kernel's counts for this vertex.
    fc: FastCounts,
    /// Uses of `fc` not yet added to the datapath (a deferring memo only).
    uses: u64,
}

/// A direct-mapped memo of vertex quantisations and kernel colours for [`setup_memo`].
#[derive(Debug, Clone)]
pub struct VertexMemo {
    entries: Vec<MemoEntry>,
    /// Counts uses per entry instead of adding the entry's counts to `fc` at each use: they
    /// reach the datapath, multiplied, when the entry is replaced or at [`VertexMemo::flush`].
    defer: bool,
}

/// log2 of the memo's slots: a few rows of a tessellated mesh.
const MEMO_BITS: u32 = 10;

impl Default for VertexMemo {
    fn default() -> Self {
        VertexMemo {
            entries: vec![MemoEntry::default(); 1 << MEMO_BITS],
            defer: false,
        }
    }
}

impl VertexMemo {
    /// A memo that defers its counts: [`setup_memo`] adds nothing to `fc` for the vertices
    /// it serves; their counts go to the `dp` of the calls (the one datapath the memo serves)
    /// when an entry is replaced, and the rest at [`VertexMemo::flush`], which the owner must
    /// call before reading that datapath's counters. One multiply-add per entry instead of
    /// 31 adds per use.
    pub fn deferred() -> VertexMemo {
        VertexMemo {
            defer: true,
            ..VertexMemo::default()
        }
    }

    /// Adds every pending use's counts to `dp` (a deferring memo; nothing otherwise).
    pub fn flush(&mut self, dp: &mut Datapath) {
        for e in self.entries.iter_mut().filter(|e| e.uses != 0) {
            dp.add_fast_counts(&scaled_fast(&e.fc, e.uses));
            e.uses = 0;
        }
    }

    /// The slot of `key`.
    #[inline]
    fn slot(key: &[u64; 4]) -> usize {
        let h = key[0] ^ key[1].rotate_left(21) ^ key[2].rotate_left(42) ^ key[3].rotate_left(7);
        (h.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> (64 - MEMO_BITS)) as usize
    }
}

/// Adds every count of `b` to `a` (exhaustive: a new field fails to compile here).
#[inline]
fn merge_fast(a: &mut FastCounts, b: &FastCounts) {
    let FastCounts {
        dot,
        len2,
        rsqrt,
        scale,
        vr,
        pow,
        kd_mul,
        ks_mul,
        acc,
        convert,
        roots,
    } = b;
    a.dot.merge(dot);
    a.len2.merge(len2);
    a.rsqrt.merge(rsqrt);
    a.scale.merge(scale);
    a.vr.merge(vr);
    a.pow.merge(pow);
    a.kd_mul.merge(kd_mul);
    a.ks_mul.merge(ks_mul);
    a.acc.merge(acc);
    a.convert.merge(convert);
    a.roots += roots;
}

/// `b` taken `k` times (exhaustive, as [`merge_fast`]).
fn scaled_fast(b: &FastCounts, k: u64) -> FastCounts {
    let FastCounts {
        dot,
        len2,
        rsqrt,
        scale,
        vr,
        pow,
        kd_mul,
        ks_mul,
        acc,
        convert,
        roots,
    } = b;
    let m = |c: &Counters| Counters {
        ops: c.ops * k,
        saturations: c.saturations * k,
        inexact: c.inexact * k,
    };
    FastCounts {
        dot: m(dot),
        len2: m(len2),
        rsqrt: m(rsqrt),
        scale: m(scale),
        vr: m(vr),
        pow: m(pow),
        kd_mul: m(kd_mul),
        ks_mul: m(ks_mul),
        acc: m(acc),
        convert: m(convert),
        roots: roots * k,
    }
}

#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn setup_impl(
    dp: &mut Datapath,
    fr: &Frame,
    t: &ScreenTri,
    sub_bits: u32,
    cfg: &ShadeConfig,
    counters: &mut SetupCounters,
    kernel: Option<&PixelKernel>,
    fc: &mut FastCounts,
    mut memo: Option<&mut VertexMemo>,
) -> Result<TriSetup, OverflowError> {
    let func = &dp.func;
    let (fmts, ri, rs, g) = (
        func.formats,
        func.rounding.input,
        func.rounding.setup,
        func.gradient_extra_bits,
    );
    let geom = TriGeom::new(
        [
            (t.v[0].x, t.v[0].y),
            (t.v[1].x, t.v[1].y),
            (t.v[2].x, t.v[2].y),
        ],
        sub_bits,
    );
    let need_colors = matches!(cfg.method, Method::Gouraud | Method::Adaptive);
    // The memo only holds what the kernel computed, so it serves methods with vertex colours.
    if !need_colors || kernel.is_none() {
        memo = None;
    }
    let mut z = [0i64; 3];
    let mut vn = [[0i64; 3]; 3];
    let mut colors = [[0i64; 3]; 3];
    // Per vertex: its memo key and slot (filled on a miss), and whether it hit.
    let mut keys = [[0u64; 4]; 3];
    let mut slots = [0usize; 3];
    let mut hit = [false; 3];
    for i in 0..3 {
        let v = &t.v[i];
        if let Some(m) = memo.as_deref_mut() {
            let key = [
                v.normal.x.to_bits(),
                v.normal.y.to_bits(),
                v.normal.z.to_bits(),
                v.z.to_bits(),
            ];
            let k = VertexMemo::slot(&key);
            keys[i] = key;
            let defer = m.defer;
            let e = &mut m.entries[k];
            if e.valid && e.key == key {
                (z[i], vn[i], colors[i]) = (e.z, e.vn, e.color);
                if defer {
                    e.uses += 1;
                } else {
                    merge_fast(fc, &e.fc);
                }
                hit[i] = true;
                continue;
            }
            slots[i] = k;
        }
        z[i] = quantize(v.z, fmts.depth, ri);
        vn[i] = quantize3(v.normal, fmts.normal, ri);
    }
    let ps = PlaneSetup::new(&geom, g, rs);
    let depth = ps.plane(z, &mut counters.div);
    let mut out = TriSetup {
        geom,
        class: Class::Phong,
        decision: None,
        depth,
        color: [Plane::default(); 3],
        normal: [Plane::default(); 3],
        flat: [0; 3],
    };
    let vertex_color = |dp: &mut Datapath, n: [i64; 3], fc: &mut FastCounts| match kernel
        .and_then(|k| k.vertex_color(n, fc))
    {
        Some(c) => Ok(c),
        None => dp.vertex_color(n, fr),
    };
    if need_colors {
        for i in 0..3 {
            if hit[i] {
                continue;
            }
            match (memo.as_deref_mut(), kernel) {
                (Some(m), Some(k)) => {
                    let mut own = FastCounts::default();
                    colors[i] = match k.vertex_color(vn[i], &mut own) {
                        Some(c) => {
                            let old = &m.entries[slots[i]];
                            if !m.defer {
                                merge_fast(fc, &own);
                            } else if old.uses != 0 {
                                dp.add_fast_counts(&scaled_fast(&old.fc, old.uses));
                            }
                            m.entries[slots[i]] = MemoEntry {
                                key: keys[i],
                                valid: true,
                                z: z[i],
                                vn: vn[i],
                                color: c,
                                fc: own,
                                uses: m.defer as u64,
                            };
                            c
                        }
                        None => dp.vertex_color(vn[i], fr)?,
                    };
                }
                _ => colors[i] = vertex_color(dp, vn[i], fc)?,
            }
        }
    }
    out.class = match cfg.method {
        Method::Flat => Class::Flat,
        Method::Gouraud => Class::Gouraud,
        Method::Phong => Class::Phong,
        Method::Adaptive => {
            let face = quantize3(t.face_normal, fmts.normal, ri);
            let d = classify(dp, fr, &vn, face, &colors, cfg.classifier)?;
            out.decision = Some(d);
            d.class
        }
    };
    match out.class {
        Class::Flat => {
            let c = if cfg.method == Method::Flat {
                let face = quantize3(t.face_normal, fmts.normal, ri);
                vertex_color(dp, face, fc)?
            } else {
                colors[0]
            };
            out.flat = c.map(|v| dp.color_to_u8(v));
        }
        Class::Gouraud => {
            for c in 0..3 {
                out.color[c] = ps.plane(
                    [colors[0][c], colors[1][c], colors[2][c]],
                    &mut counters.div,
                );
            }
        }
        Class::Phong => {
            for c in 0..3 {
                out.normal[c] = ps.plane([vn[0][c], vn[1][c], vn[2][c]], &mut counters.div);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::Rounding;
    use crate::hw::Functional;
    use crate::scene::builtin::build;
    use crate::scene::screen::{project, ProjectConfig};
    use crate::shade::{ClassifierKind, Normalize};

    /// Sets up every triangle of `scene` twice over (the second pass all memo hits) with
    /// [`setup_with`] and [`setup_memo`]: the same set-ups, unit counters and division counts.
    fn memo_equals_setup_with(scene: &str, func: &Functional, cfg: &ShadeConfig) {
        let scene = build(scene).expect("built-in scene");
        let screen = project(
            &scene,
            &ProjectConfig {
                subpixel_bits: func.subpixel_bits,
                guard_band_px: func.guard_band_px,
            },
        );
        let dp = Datapath::new(func, scene.material.n);
        let fr = Frame::new(&scene, func, &dp);
        let k = dp.pixel_kernel(&fr).expect("the kernel applies");
        let (mut da, mut db, mut dc) = (dp.clone(), dp.clone(), dp.clone());
        let (mut sa, mut sb) = (SetupCounters::default(), SetupCounters::default());
        let mut sc = SetupCounters::default();
        let mut memo = VertexMemo::default();
        let mut deferred = VertexMemo::deferred();
        let sub = screen.subpixel_bits;
        assert!(screen.tris.len() > 100);
        for _ in 0..2 {
            for t in &screen.tris {
                let (mut fa, mut fb) = (FastCounts::default(), FastCounts::default());
                let a = setup_with(&mut da, &fr, t, sub, cfg, &mut sa, Some(&k), &mut fa);
                let b = setup_memo(&mut db, &fr, t, sub, cfg, &mut sb, &k, &mut fb, &mut memo);
                assert_eq!(a, b, "{cfg:?}");
                da.add_fast_counts(&fa);
                db.add_fast_counts(&fb);
                let mut fc = FastCounts::default();
                let c = setup_memo(
                    &mut dc,
                    &fr,
                    t,
                    sub,
                    cfg,
                    &mut sc,
                    &k,
                    &mut fc,
                    &mut deferred,
                );
                assert_eq!(a, c, "{cfg:?}");
                dc.add_fast_counts(&fc);
            }
        }
        assert_eq!(da.unit_counters(), db.unit_counters(), "{cfg:?}");
        // The deferring memo's counts arrive at the flush (a second flush adds nothing).
        deferred.flush(&mut dc);
        deferred.flush(&mut dc);
        assert_eq!(da.unit_counters(), dc.unit_counters(), "{cfg:?} deferred");
        assert_eq!(sa.div, sc.div, "{cfg:?} deferred");
        assert_eq!(sa.div, sb.div, "{cfg:?}");
        assert!(sa.div.ops > 0);
    }

    #[test]
    fn vertex_memo_changes_nothing() {
        let mut trunc = Functional::default();
        (trunc.rounding.input, trunc.rounding.setup) = (Rounding::Truncate, Rounding::HalfUp);
        for func in [Functional::default(), trunc] {
            for method in [
                Method::Adaptive,
                Method::Gouraud,
                Method::Phong,
                Method::Flat,
            ] {
                for classifier in [ClassifierKind::Thesis, ClassifierKind::Cone] {
                    let cfg = ShadeConfig {
                        method,
                        normalize: Normalize::Znorm,
                        classifier,
                    };
                    for scene in ["teapot", "sphere"] {
                        memo_equals_setup_with(scene, &func, &cfg);
                    }
                }
            }
        }
    }

    #[test]
    fn merge_fast_adds_every_count() {
        let c = |k: u64| Counters {
            ops: k,
            saturations: k + 1,
            inexact: k + 2,
        };
        let b = FastCounts {
            dot: c(1),
            len2: c(2),
            rsqrt: c(3),
            scale: c(4),
            vr: c(5),
            pow: c(6),
            kd_mul: c(7),
            ks_mul: c(8),
            acc: c(9),
            convert: c(10),
            roots: 11,
        };
        let mut a = b;
        merge_fast(&mut a, &b);
        let twice = |x: Counters| Counters {
            ops: 2 * x.ops,
            saturations: 2 * x.saturations,
            inexact: 2 * x.inexact,
        };
        assert_eq!(
            format!("{a:?}"),
            format!(
                "{:?}",
                FastCounts {
                    dot: twice(b.dot),
                    len2: twice(b.len2),
                    rsqrt: twice(b.rsqrt),
                    scale: twice(b.scale),
                    vr: twice(b.vr),
                    pow: twice(b.pow),
                    kd_mul: twice(b.kd_mul),
                    ks_mul: twice(b.ks_mul),
                    acc: twice(b.acc),
                    convert: twice(b.convert),
                    roots: 22,
                }
            )
        );
    }
}
