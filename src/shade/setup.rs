//! The setup-and-classify unit's function: from a snapped screen triangle to its class, its
//! attribute planes and, for flat triangles, its colour.

use crate::fixed::{Counters, OverflowError};
use crate::scene::screen::ScreenTri;

use super::classify::{classify, Decision};
use super::datapath::{Datapath, FastCounts, PixelKernel};
use super::frame::{quantize, quantize3, Frame};
use super::plane::{Plane, TriGeom};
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
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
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
    let mut vertex_color =
        |dp: &mut Datapath, n: [i64; 3]| match kernel.and_then(|k| k.vertex_color(n, fc)) {
            Some(c) => Ok(c),
            None => dp.vertex_color(n, fr),
        };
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
    let z = [0, 1, 2].map(|i| quantize(t.v[i].z, fmts.depth, ri));
    let depth = Plane::setup(&geom, z, g, rs, &mut counters.div);
    let vn = [0, 1, 2].map(|i| quantize3(t.v[i].normal, fmts.normal, ri));
    let mut out = TriSetup {
        geom,
        class: Class::Phong,
        decision: None,
        depth,
        color: [Plane::default(); 3],
        normal: [Plane::default(); 3],
        flat: [0; 3],
    };
    let mut colors = [[0i64; 3]; 3];
    let need_colors = matches!(cfg.method, Method::Gouraud | Method::Adaptive);
    if need_colors {
        for i in 0..3 {
            colors[i] = vertex_color(dp, vn[i])?;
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
                vertex_color(dp, face)?
            } else {
                colors[0]
            };
            out.flat = c.map(|v| dp.color_to_u8(v));
        }
        Class::Gouraud => {
            for c in 0..3 {
                out.color[c] = Plane::setup(
                    &geom,
                    [colors[0][c], colors[1][c], colors[2][c]],
                    g,
                    rs,
                    &mut counters.div,
                );
            }
        }
        Class::Phong => {
            for c in 0..3 {
                out.normal[c] = Plane::setup(
                    &geom,
                    [vn[0][c], vn[1][c], vn[2][c]],
                    g,
                    rs,
                    &mut counters.div,
                );
            }
        }
    }
    Ok(out)
}
