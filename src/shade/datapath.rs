//! The shading datapath's units (with their counters) and the kernels built from them:
//! vertex and pixel lighting, exact normalisation, and the colour conversions.
//!
//! Formats and rounding points are those of docs/pipeline.md; every kernel states them.

use crate::fixed::mode::RoundMode;
use crate::fixed::round::requantize;
use crate::fixed::{
    AddUnit, Counters, Dot3Unit, Format, MulUnit, OverflowError, PowExact, PowSquareMultiply,
    PowTable, RecipUnit, RsqrtUnit, SqrtUnit,
};
use crate::fixed::{FastOp, PowSmFast, Rounder, Rounding, RsqrtFast};
use crate::hw::{Functional, PowConfig};
use crate::scene::SpecularModel;

use super::frame::Frame;

/// The configured power unit.
#[derive(Debug, Clone)]
pub enum PowUnit {
    /// Correctly rounded.
    Exact(PowExact),
    /// Square-and-multiply.
    SquareMultiply(PowSquareMultiply),
    /// Table with linear interpolation.
    Table(PowTable),
}

impl PowUnit {
    /// Builds the unit for exponent `n`: input u1.F (F = the dot format's fraction bits),
    /// output the pow format, lighting rounding.
    pub fn new(func: &Functional, n: u32, cfg: PowConfig) -> PowUnit {
        let f = &func.formats;
        let inp = pow_in_format(func);
        let r = func.rounding.lighting;
        let o = func.overflow;
        let res = match cfg {
            PowConfig::Exact => PowExact::new(inp, f.pow, n, r, o).map(PowUnit::Exact),
            PowConfig::SquareMultiply => {
                let w = PowSquareMultiply::default_work_frac(inp, f.pow, n);
                PowSquareMultiply::new(inp, f.pow, n, w, r, o).map(PowUnit::SquareMultiply)
            }
            PowConfig::Table { table_bits } => {
                let tb = table_bits.min(inp.frac());
                PowTable::new(inp, f.pow, n, tb, PowTable::default_entry_frac(f.pow), r, o)
                    .map(PowUnit::Table)
            }
        };
        res.expect("pow unit formats are validated with the device file")
    }

    /// x^n; the overflow policy cannot trigger for x in [0,1] (the output holds 1.0).
    #[inline]
    pub fn pow(&mut self, x: i64) -> i64 {
        let r = match self {
            PowUnit::Exact(u) => u.pow(x),
            PowUnit::SquareMultiply(u) => u.pow(x),
            PowUnit::Table(u) => u.pow(x),
        };
        r.unwrap_or(0)
    }

    /// x^n as `(raw, inexact)` without counting, where the unit has an exact fast path
    /// (square-and-multiply, table); `None` otherwise (the exact unit always: use `pow`).
    #[inline(always)]
    pub fn pow_try(&self, x: i64) -> Option<(i64, bool)> {
        match self {
            PowUnit::Exact(_) => None,
            PowUnit::SquareMultiply(u) => u.pow_try(x),
            PowUnit::Table(u) => u.pow_try(x),
        }
    }

    /// Adds counts of fast-path evaluations.
    pub fn add_fast_counts(&mut self, c: &Counters) {
        match self {
            PowUnit::Exact(u) => u.add_fast_counts(c),
            PowUnit::SquareMultiply(u) => u.add_fast_counts(c),
            PowUnit::Table(u) => u.add_fast_counts(c),
        }
    }

    /// The unit's counters.
    pub fn counters(&self) -> Counters {
        match self {
            PowUnit::Exact(u) => u.counters(),
            PowUnit::SquareMultiply(u) => u.counters(),
            PowUnit::Table(u) => u.counters(),
        }
    }
}

/// Format of the pow unit's input: u1.F with F the dot format's fraction bits.
pub fn pow_in_format(func: &Functional) -> Format {
    Format::new(false, 1, func.formats.dot.frac()).expect("dot format validated")
}

/// A signed format one integer bit wider than `f` (sums and differences of two values).
pub fn widen(f: Format) -> Format {
    Format::new(true, f.int_bits as u32 + 1, f.frac()).expect("formats validated narrow enough")
}

/// Counts of the fast kernels ([`Datapath::normalize_fast`], [`Datapath::pixel_color_fast`]),
/// kept by the caller and added to the units by [`Datapath::add_fast_counts`], so that the
/// units' counters end up exactly as if the checked kernels had run.
#[derive(Debug, Clone, Copy, Default)]
pub struct FastCounts {
    /// See [`Datapath::dot`].
    pub dot: Counters,
    /// See [`Datapath::len2`].
    pub len2: Counters,
    /// See [`Datapath::rsqrt`].
    pub rsqrt: Counters,
    /// See [`Datapath::scale`].
    pub scale: Counters,
    /// See [`Datapath::vr`].
    pub vr: Counters,
    /// See [`Datapath::pow`].
    pub pow: Counters,
    /// See [`Datapath::kd_mul`].
    pub kd_mul: Counters,
    /// See [`Datapath::ks_mul`].
    pub ks_mul: Counters,
    /// See [`Datapath::acc`].
    pub acc: Counters,
    /// See [`Datapath::convert`].
    pub convert: Counters,
    /// See [`Datapath::roots`].
    pub roots: u64,
}

/// Adds one fast operation's count and rounding event.
#[inline(always)]
fn tally(c: &mut Counters, inexact: bool) {
    c.ops += 1;
    c.inexact += inexact as u64;
}

/// Every unit of the shading datapath, each with its own counters.
#[derive(Debug, Clone)]
pub struct Datapath {
    /// Formats and rounding.
    pub func: Functional,
    /// N·L, N·H and the classifier's dot products: normal × normal → dot.
    pub dot: Dot3Unit,
    /// |N|²: normal × normal → len2.
    pub len2: Dot3Unit,
    /// 1/|N|: len2 → rsqrt.
    pub rsqrt: RsqrtUnit,
    /// N·(1/|N|): normal × rsqrt → normal.
    pub scale: MulUnit,
    /// (N·L)·N.z for Phong's specular: dot × normal → dot.
    pub vr: MulUnit,
    /// x^n.
    pub pow: PowUnit,
    /// kd·Ii·max(0, N·L): colour × dot → accum.
    pub kd_mul: MulUnit,
    /// ks·Ii·pow: colour × pow → accum.
    pub ks_mul: MulUnit,
    /// Accumulator adds: accum + accum → accum.
    pub acc: AddUnit,
    /// z-recurrence square roots: u3.Fz → znorm_z.
    pub zsqrt: SqrtUnit,
    /// z-recurrence reciprocals: znorm_z → znorm_recip.
    pub zrecip: RecipUnit,
    /// z-recurrence nodes: (Nl + Nr) × 1/z → normal.
    pub znode: MulUnit,
    /// z-recurrence in-piece lerp: (Nr − Nl) × u → normal-fraction product.
    pub zlerp: MulUnit,
    /// Sum of the lerp: normal + product → normal.
    pub zadd: AddUnit,
    /// Conversions into the colour format and to 8 bits, plane-evaluation roundings.
    pub convert: Counters,
    /// Square roots and reciprocal square roots issued (both units), for "per pixel" figures.
    pub roots: u64,
}

impl Datapath {
    /// Builds every unit from the functional section, for specular exponent `n`.
    pub fn new(func: &Functional, n: u32) -> Datapath {
        let f = &func.formats;
        let (rl, rn) = (func.rounding.lighting, func.rounding.normalize);
        let o = func.overflow;
        let zin = Format::new(false, 3, f.znorm_z.frac()).expect("znorm_z validated");
        let wide_n = widen(f.normal);
        let e = "datapath formats are validated with the device file";
        Datapath {
            func: func.clone(),
            dot: Dot3Unit::new(f.normal, f.normal, f.dot, rl, o),
            len2: Dot3Unit::new(f.normal, f.normal, f.len2, rn, o),
            rsqrt: RsqrtUnit::new(f.len2, f.rsqrt, rn, o).expect(e),
            scale: MulUnit::new(f.normal, f.rsqrt, f.normal, rn, o),
            vr: MulUnit::new(f.dot, f.normal, f.dot, rl, o),
            pow: PowUnit::new(func, n, func.pow),
            kd_mul: MulUnit::new(f.color, f.dot, f.accum, rl, o),
            ks_mul: MulUnit::new(f.color, f.pow, f.accum, rl, o),
            acc: AddUnit::new(f.accum, f.accum, f.accum, rl, o),
            zsqrt: SqrtUnit::new(zin, f.znorm_z, rn, o).expect(e),
            zrecip: RecipUnit::new(f.znorm_z, f.znorm_recip, rn, o).expect(e),
            znode: MulUnit::new(wide_n, f.znorm_recip, f.normal, rn, o),
            zlerp: MulUnit::new(wide_n, f.znorm_u, wide_n, rn, o),
            zadd: AddUnit::new(f.normal, wide_n, f.normal, rn, o),
            convert: Counters::default(),
            roots: 0,
        }
    }

    /// Raw 1.0 of the pow unit's input.
    pub fn pow_one(&self) -> i64 {
        1i64 << self.func.formats.dot.frac()
    }

    /// ks·Ii·p rounded into the accumulator, without touching counters (skip analysis).
    pub fn spec_product(&self, ks_ii: i64, p: i64) -> i64 {
        let f = &self.func.formats;
        let v = ks_ii as i128 * p as i128;
        requantize(
            "ks_mul",
            v,
            f.color.frac() + f.pow.frac(),
            f.accum,
            self.func.rounding.lighting,
            crate::fixed::Overflow::Saturate,
        )
        .map(|(q, _)| q)
        .unwrap_or(0)
    }

    /// Every unit's counters by name, for statistics.
    pub fn unit_counters(&self) -> Vec<(&'static str, Counters)> {
        vec![
            ("dot3", self.dot.counters()),
            ("len2", self.len2.counters()),
            ("rsqrt", self.rsqrt.counters()),
            ("scale", self.scale.counters()),
            ("vr_mul", self.vr.counters()),
            ("pow", self.pow.counters()),
            ("kd_mul", self.kd_mul.counters()),
            ("ks_mul", self.ks_mul.counters()),
            ("accum_add", self.acc.counters()),
            ("znorm_sqrt", self.zsqrt.counters()),
            ("znorm_recip", self.zrecip.counters()),
            ("znorm_node", self.znode.counters()),
            ("znorm_lerp", self.zlerp.counters()),
            ("znorm_add", self.zadd.counters()),
            ("convert", self.convert),
        ]
    }

    /// Lights a normal (normal format, unit or nearly so): per channel
    /// `amb + round(kd·Ii·max(0,N·L)) + round(ks·Ii·max(0,S)^n)` in the accumulator format,
    /// S = N·H (Blinn) or V·R = 2(N·L)N.z − L.z (Phong). The pow unit is skipped where the
    /// frame proves its contribution rounds to zero. Returns (accumulator values, pow skipped).
    #[inline]
    #[allow(clippy::needless_range_loop)] // three channels indexed in parallel arrays
    pub fn light(&mut self, n: [i64; 3], fr: &Frame) -> Result<([i64; 3], bool), OverflowError> {
        let d = self.dot.dot(n, fr.l)?;
        let s = match fr.model {
            SpecularModel::Blinn => self.dot.dot(n, fr.h)?,
            SpecularModel::Phong => {
                let t = self.vr.mul(d, n[2])?;
                // 2t − L.z, exact, then into the dot format (saturating to its range).
                let fd = self.func.formats.dot.frac();
                let fnm = self.func.formats.normal.frac();
                let (v, from) = align_sub(2 * t as i128, fd, fr.l[2] as i128, fnm);
                let (q, ev) = requantize(
                    "vr_sub",
                    v,
                    from,
                    self.func.formats.dot,
                    self.func.rounding.lighting,
                    crate::fixed::Overflow::Saturate,
                )?;
                self.convert.record(ev);
                q
            }
        };
        let d = d.max(0);
        let one = self.pow_one();
        let x = s.clamp(0, one);
        let skipped = matches!(fr.skip_below, Some(t) if x <= t);
        let p = if skipped { 0 } else { self.pow.pow(x) };
        let mut out = [0i64; 3];
        for c in 0..3 {
            let a = self.kd_mul.mul(fr.kd_ii[c], d)?;
            let b = if skipped {
                0
            } else {
                self.ks_mul.mul(fr.ks_ii[c], p)?
            };
            let t = self.acc.add(fr.amb[c], a)?;
            out[c] = self.acc.add(t, b)?;
        }
        Ok((out, skipped))
    }

    /// A vertex colour: the lit value clamped to 0..255 and put in the colour format
    /// (lighting rounding).
    pub fn vertex_color(&mut self, n: [i64; 3], fr: &Frame) -> Result<[i64; 3], OverflowError> {
        let (acc, _) = self.light(n, fr)?;
        let f = &self.func.formats;
        let mut out = [0i64; 3];
        for c in 0..3 {
            let v = acc[c].clamp(0, fr.accum_255);
            let (q, ev) = requantize(
                "to_color",
                v as i128,
                f.accum.frac(),
                f.color,
                self.func.rounding.lighting,
                self.func.overflow,
            )?;
            self.convert.record(ev);
            out[c] = q;
        }
        Ok(out)
    }

    /// A lit pixel: clamp to 0..255 and round to 8 bits (output rounding).
    #[inline]
    pub fn pixel_color(
        &mut self,
        n: [i64; 3],
        fr: &Frame,
    ) -> Result<([u8; 3], bool), OverflowError> {
        let (acc, skipped) = self.light(n, fr)?;
        let fa = self.func.formats.accum.frac();
        let r = self.func.rounding.output;
        let mut out = [0u8; 3];
        for c in 0..3 {
            let v = acc[c].clamp(0, fr.accum_255);
            // v ≥ 0 fits an i64 and fa ≤ 62: the i64 rounding is the same function.
            out[c] = crate::fixed::round::round_shift_i64(v, fa, r).clamp(0, 255) as u8;
        }
        Ok((out, skipped))
    }

    /// A colour-format value (flat, adaptive-flat) to 8 bits with the interp rounding, as a
    /// constant Gouraud plane would give.
    #[inline]
    pub fn color_to_u8(&self, c: i64) -> u8 {
        let fc = self.func.formats.color.frac();
        crate::fixed::round::round_shift(c as i128, fc, self.func.rounding.interp).clamp(0, 255)
            as u8
    }

    /// Exact normalisation: N·(1/sqrt(N·N)), all with the normalize rounding.
    #[inline]
    pub fn normalize_exact(&mut self, n: [i64; 3]) -> Result<[i64; 3], OverflowError> {
        let l2 = self.len2.dot(n, n)?;
        let r = self.rsqrt.rsqrt(l2)?;
        self.roots += 1;
        Ok([
            self.scale.mul(n[0], r)?,
            self.scale.mul(n[1], r)?,
            self.scale.mul(n[2], r)?,
        ])
    }
}

impl Datapath {
    /// [`Datapath::normalize_exact`] without Results or per-unit counting: the same value
    /// whenever every step stays in range on its i64 path (then the counts go to `fc`);
    /// `None`, with nothing counted, otherwise — the caller then runs `normalize_exact`.
    #[inline(always)]
    pub fn normalize_fast(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<[i64; 3]> {
        let (l2, i0) = self.len2.dot_try(n, n)?;
        let (r, i1) = self.rsqrt.rsqrt_try(l2)?;
        let (a, i2) = self.scale.mul_try(n[0], r)?;
        let (b, i3) = self.scale.mul_try(n[1], r)?;
        let (c, i4) = self.scale.mul_try(n[2], r)?;
        tally(&mut fc.len2, i0);
        tally(&mut fc.rsqrt, i1);
        tally(&mut fc.scale, i2);
        tally(&mut fc.scale, i3);
        tally(&mut fc.scale, i4);
        fc.roots += 1;
        Some([a, b, c])
    }

    /// [`Datapath::pixel_color`] without Results or per-unit counting: the same colour and
    /// skip flag whenever every step stays in range on its i64 path (then the counts go to
    /// `fc`); `None`, with nothing counted, otherwise — the caller then runs `pixel_color`.
    #[inline(always)]
    pub fn pixel_color_fast(
        &self,
        n: [i64; 3],
        fr: &Frame,
        fc: &mut FastCounts,
    ) -> Option<([u8; 3], bool)> {
        // Rounding events are gathered in locals and committed to `fc` only once nothing can
        // fail; operation counts follow from the path taken.
        let (d, e_d) = self.dot.dot_try(n, fr.l)?;
        let (s, e_s, vr_ev) = match fr.model {
            SpecularModel::Blinn => {
                let (s, e) = self.dot.dot_try(n, fr.h)?;
                (s, e as u64, None)
            }
            SpecularModel::Phong => {
                let (t, e) = self.vr.mul_try(d, n[2])?;
                let fd = self.func.formats.dot.frac();
                let fnm = self.func.formats.normal.frac();
                let (v, from) = align_sub(2 * t as i128, fd, fr.l[2] as i128, fnm);
                let (q, ev) = requantize(
                    "vr_sub",
                    v,
                    from,
                    self.func.formats.dot,
                    self.func.rounding.lighting,
                    crate::fixed::Overflow::Saturate,
                )
                .ok()?;
                (q, 0, Some((e, ev)))
            }
        };
        let d = d.max(0);
        let x = s.clamp(0, self.pow_one());
        let skipped = matches!(fr.skip_below, Some(t) if x <= t);
        let (p, e_p) = if skipped {
            (0, false)
        } else {
            self.pow.pow_try(x)?
        };
        let (a0, ea0) = self.kd_mul.mul_try(fr.kd_ii[0], d)?;
        let (a1, ea1) = self.kd_mul.mul_try(fr.kd_ii[1], d)?;
        let (a2, ea2) = self.kd_mul.mul_try(fr.kd_ii[2], d)?;
        let ((b0, eb0), (b1, eb1), (b2, eb2)) = if skipped {
            ((0, false), (0, false), (0, false))
        } else {
            (
                self.ks_mul.mul_try(fr.ks_ii[0], p)?,
                self.ks_mul.mul_try(fr.ks_ii[1], p)?,
                self.ks_mul.mul_try(fr.ks_ii[2], p)?,
            )
        };
        let (t0, et0) = self.acc.add_try(fr.amb[0], a0)?;
        let (t1, et1) = self.acc.add_try(fr.amb[1], a1)?;
        let (t2, et2) = self.acc.add_try(fr.amb[2], a2)?;
        let (v0, ev0) = self.acc.add_try(t0, b0)?;
        let (v1, ev1) = self.acc.add_try(t1, b1)?;
        let (v2, ev2) = self.acc.add_try(t2, b2)?;
        let fa = self.func.formats.accum.frac();
        let r = self.func.rounding.output;
        let out8 = |v: i64| {
            crate::fixed::round::round_shift_i64(v.clamp(0, fr.accum_255), fa, r).clamp(0, 255)
                as u8
        };
        let out = [out8(v0), out8(v1), out8(v2)];
        fc.dot.ops += 1;
        fc.dot.inexact += e_d as u64;
        match vr_ev {
            None => {
                fc.dot.ops += 1;
                fc.dot.inexact += e_s;
            }
            Some((e, ev)) => {
                fc.vr.ops += 1;
                fc.vr.inexact += e as u64;
                // As in `light`: the conversion records its events, not an operation.
                fc.convert.record(ev);
            }
        }
        if !skipped {
            fc.pow.ops += 1;
            fc.pow.inexact += e_p as u64;
            fc.ks_mul.ops += 3;
            fc.ks_mul.inexact += eb0 as u64 + eb1 as u64 + eb2 as u64;
        }
        fc.kd_mul.ops += 3;
        fc.kd_mul.inexact += ea0 as u64 + ea1 as u64 + ea2 as u64;
        fc.acc.ops += 6;
        fc.acc.inexact +=
            et0 as u64 + et1 as u64 + et2 as u64 + ev0 as u64 + ev1 as u64 + ev2 as u64;
        Some((out, skipped))
    }

    /// Adds the fast kernels' counts to the units (once, at the end of a frame or span).
    pub fn add_fast_counts(&mut self, fc: &FastCounts) {
        self.dot.add_fast_counts(&fc.dot);
        self.len2.add_fast_counts(&fc.len2);
        self.rsqrt.add_fast_counts(&fc.rsqrt);
        self.scale.add_fast_counts(&fc.scale);
        self.vr.add_fast_counts(&fc.vr);
        self.pow.add_fast_counts(&fc.pow);
        self.kd_mul.add_fast_counts(&fc.kd_mul);
        self.ks_mul.add_fast_counts(&fc.ks_mul);
        self.acc.add_fast_counts(&fc.acc);
        self.convert.merge(&fc.convert);
        self.roots += fc.roots;
    }
}

/// The per-pixel Phong kernels fused for one frame: every unit's i64 constants, with ranges
/// checked once per kernel. Built by [`Datapath::pixel_kernel`] only where it applies:
/// Blinn specular, square-and-multiply pow (W ≤ 30) and every unit on its i64 path.
#[derive(Debug, Clone)]
pub struct PixelKernel {
    len2: FastOp,
    rsqrt: RsqrtFast,
    scale: FastOp,
    dot: FastOp,
    pow: PowSmFast,
    kd: FastOp,
    ks: FastOp,
    acc: FastOp,
    acc_sa: u32,
    acc_sb: u32,
    out: Rounder,
    one: i64,
    skip_below: Option<i64>,
    accum_255: i64,
    l: [i64; 3],
    h: [i64; 3],
    kd_ii: [i64; 3],
    ks_ii: [i64; 3],
    amb: [i64; 3],
    /// Vertex colours: accumulator → colour format (lighting rounding), where that is a
    /// right shift.
    to_color: Option<FastOp>,
    /// The frame proves that the kd and ks products and both accumulator adds can never leave
    /// their ranges, and that the adds are exact (shift 0): [`PixelKernel::color_memo`] then
    /// skips their checks (see [`Datapath::pixel_kernel`]).
    lin_safe: bool,
    /// kd·Ii, ks·Ii and the ambient term agree in all three channels (a white light): every
    /// channel computes the same value, so [`PixelKernel::color_dev`] computes one.
    grey: bool,
}

/// Per-frame memo tables of the pure single-input stages of a Phong pixel: rsqrt (keyed by
/// |N|² in the len2 format: `(r << 2) | (inexact << 1) | 1`), the diffuse stage (keyed by
/// d = max(N·L, 0): the three `amb + round(kd·Ii·d)` and kd's rounding events) and the
/// specular stage (keyed by x: the three `round(ks·Ii·pow(x))`, pow's and ks's rounding
/// events). 0 means not yet computed. An entry caches the units' own outputs and events, so
/// a hit returns — and counts — exactly what computing them would. Filled lazily; only
/// results the fused kernel accepted are stored.
#[derive(Debug, Clone)]
pub struct PhongMemo {
    rsqrt: Vec<u32>,
    diffuse: Vec<u64>,
    specular: Vec<u64>,
}

/// Per-span tallies of the memo kernels ([`PixelKernel::normalize_memo`],
/// [`PixelKernel::color_memo`]): operation counts follow from how many pixels took each path,
/// so only the rounding events are summed per pixel; [`KernelTally::commit`] adds them to a
/// [`FastCounts`] once per span.
#[derive(Debug, Clone, Copy, Default)]
pub struct KernelTally {
    normalized: u64,
    len2_ie: u64,
    rsqrt_ie: u64,
    scale_ie: u64,
    colored: u64,
    lit: u64,
    dot_ie: u64,
    pow_ie: u64,
    kd_ie: u64,
    ks_ie: u64,
}

impl KernelTally {
    /// Adds the tallies to `fc` as the per-pixel kernels would have counted them.
    pub fn commit(&self, fc: &mut FastCounts) {
        fc.len2.ops += self.normalized;
        fc.len2.inexact += self.len2_ie;
        fc.rsqrt.ops += self.normalized;
        fc.rsqrt.inexact += self.rsqrt_ie;
        fc.scale.ops += 3 * self.normalized;
        fc.scale.inexact += self.scale_ie;
        fc.roots += self.normalized;
        fc.dot.ops += 2 * self.colored;
        fc.dot.inexact += self.dot_ie;
        fc.pow.ops += self.lit;
        fc.pow.inexact += self.pow_ie;
        fc.ks_mul.ops += 3 * self.lit;
        fc.ks_mul.inexact += self.ks_ie;
        fc.kd_mul.ops += 3 * self.colored;
        fc.kd_mul.inexact += self.kd_ie;
        // The adds are exact on this path (shift 0): operations only.
        fc.acc.ops += 6 * self.colored;
    }
}

/// Three 20-bit channel values and a 4-bit event field in a memo word:
/// `(c2 << 44) | (c1 << 24) | (c0 << 4) | (events << 1) | 1`; 0 (do not store) when a value
/// does not fit.
#[inline(always)]
fn memo_pack3(c: [i64; 3], events: u64) -> u64 {
    if c.iter().all(|v| (0..1 << 20).contains(v)) && events < 8 {
        ((c[2] as u64) << 44) | ((c[1] as u64) << 24) | ((c[0] as u64) << 4) | (events << 1) | 1
    } else {
        0
    }
}

/// The channel values of a [`memo_pack3`] word.
#[inline(always)]
fn memo_unpack3(e: u64) -> [i64; 3] {
    let m = (1u64 << 20) - 1;
    [
        ((e >> 4) & m) as i64,
        ((e >> 24) & m) as i64,
        ((e >> 44) & m) as i64,
    ]
}

/// Largest memo table (entries): formats wider than this are computed every time.
const MEMO_MAX: i64 = 1 << 20;

/// Packs a memo entry, or 0 (do not store) when the value does not fit.
#[inline(always)]
fn memo_pack(v: i64, inexact: u64) -> u32 {
    if (0..1 << 29).contains(&v) {
        ((v as u32) << 2) | ((inexact as u32) << 1) | 1
    } else {
        0
    }
}

impl Datapath {
    /// The fused kernels for frame `fr`, or `None` where they do not apply (then use
    /// [`Datapath::normalize_fast`] / [`Datapath::pixel_color_fast`] or the checked kernels).
    pub fn pixel_kernel(&self, fr: &Frame) -> Option<PixelKernel> {
        let rd = &self.func.rounding;
        if fr.model != SpecularModel::Blinn {
            return None;
        }
        let pow = match &self.pow {
            PowUnit::SquareMultiply(u) => u.fast_op()?,
            _ => return None,
        };
        let (acc, acc_sa, acc_sb) = self.acc.fast_op()?;
        let out_shift = self.func.formats.accum.frac();
        if out_shift > 62 {
            return None;
        }
        let f = &self.func.formats;
        let to_color = if f.accum.frac() >= f.color.frac() {
            Some(FastOp {
                rounder: Rounder::new((f.accum.frac() - f.color.frac()).min(63), rd.lighting),
                lo: f.color.min_raw(),
                hi: f.color.max_raw(),
            })
        } else {
            None
        };
        let kd = self.kd_mul.fast_op()?;
        let ks = self.ks_mul.fast_op()?;
        // The linear part's proof. d = max(N·L, 0) ∈ [0, dot max]; p ∈ [0, pow(1)] (every
        // pow unit is monotone on [0, 1], see `frame::skip_threshold`); the roundings are
        // monotone, so with kd·Ii, ks·Ii ≥ 0 each product lies in [0, round(k·max)]. With
        // amb ≥ 0, both adds stay in [amb, amb + a_max + b_max]; shift 0 makes them exact.
        let mut probe_ok = true;
        let mut probe_ev = 0;
        let p_max = pow.apply(self.pow_one(), &mut probe_ok, &mut probe_ev);
        let d_max = f.dot.max_raw();
        let in_range = |op: &FastOp, k: i64, m: i64| -> Option<i64> {
            let v = k.checked_mul(m)?;
            let mut ok = true;
            let mut e = 0;
            let q = op.apply(v, &mut ok, &mut e);
            (ok && op.lo <= 0 && k >= 0).then_some(q)
        };
        let mut lin_safe = probe_ok
            && acc_sa == 0
            && acc_sb == 0
            && acc.rounder.shift() == 0
            && acc.lo <= 0
            && d_max < 1 << 31
            && p_max < 1 << 31;
        for c in 0..3 {
            let (a, b) = (
                in_range(&kd, fr.kd_ii[c], d_max),
                in_range(&ks, fr.ks_ii[c], p_max),
            );
            lin_safe &= match (a, b) {
                (Some(a), Some(b)) => {
                    fr.amb[c] >= 0
                        && fr.amb[c] >= acc.lo
                        && fr.amb[c]
                            .checked_add(a)
                            .and_then(|t| t.checked_add(b))
                            .is_some_and(|v| v <= acc.hi)
                }
                _ => false,
            };
        }
        Some(PixelKernel {
            len2: self.len2.fast_op()?,
            rsqrt: self.rsqrt.fast_op()?,
            scale: self.scale.fast_op()?,
            dot: self.dot.fast_op()?,
            pow,
            kd,
            ks,
            acc,
            acc_sa,
            acc_sb,
            out: Rounder::new(out_shift, rd.output),
            one: self.pow_one(),
            skip_below: fr.skip_below,
            accum_255: fr.accum_255,
            l: fr.l,
            h: fr.h,
            kd_ii: fr.kd_ii,
            ks_ii: fr.ks_ii,
            amb: fr.amb,
            to_color,
            lin_safe,
            grey: [fr.kd_ii, fr.ks_ii, fr.amb]
                .iter()
                .all(|v| v[0] == v[1] && v[1] == v[2]),
        })
    }
}

/// x·y of two 3-vectors, plain i64 (the units' fits64 proves it exact for in-range inputs;
/// wrapping keeps garbage from out-of-range inputs harmless, as `ok` is already false then).
#[inline(always)]
fn dot3(x: [i64; 3], y: [i64; 3]) -> i64 {
    x[0].wrapping_mul(y[0])
        .wrapping_add(x[1].wrapping_mul(y[1]))
        .wrapping_add(x[2].wrapping_mul(y[2]))
}

impl PixelKernel {
    /// [`Datapath::normalize_exact`]: the same value when the kernel proves it (counts into
    /// `fc`), else `None` with nothing counted.
    #[inline(always)]
    pub fn normalize(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<[i64; 3]> {
        let mut ok = true;
        let mut ev = [0u64; 3];
        let l2 = self.len2.apply(dot3(n, n), &mut ok, &mut ev[0]);
        let r = self.rsqrt.apply(l2, &mut ok, &mut ev[1]);
        let a = self.scale.apply(n[0].wrapping_mul(r), &mut ok, &mut ev[2]);
        let b = self.scale.apply(n[1].wrapping_mul(r), &mut ok, &mut ev[2]);
        let c = self.scale.apply(n[2].wrapping_mul(r), &mut ok, &mut ev[2]);
        if !ok {
            return None;
        }
        fc.len2.ops += 1;
        fc.len2.inexact += ev[0];
        fc.rsqrt.ops += 1;
        fc.rsqrt.inexact += ev[1];
        fc.scale.ops += 3;
        fc.scale.inexact += ev[2];
        fc.roots += 1;
        Some([a, b, c])
    }

    /// [`Datapath::pixel_color`]: the same colour and skip flag when the kernel proves them
    /// (counts into `fc`), else `None` with nothing counted.
    #[inline(always)]
    pub fn color(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<([u8; 3], bool)> {
        let mut ok = true;
        // Rounding events: dot, pow, kd, ks, acc.
        let mut ev = [0u64; 5];
        let d = self.dot.apply(dot3(n, self.l), &mut ok, &mut ev[0]);
        let s = self.dot.apply(dot3(n, self.h), &mut ok, &mut ev[0]);
        let d = d.max(0);
        let x = s.clamp(0, self.one);
        let skipped = matches!(self.skip_below, Some(t) if x <= t);
        let mut out = [0u8; 3];
        let (sa, sb) = (self.acc_sa, self.acc_sb);
        if skipped {
            for (c, o) in out.iter_mut().enumerate() {
                let a = self
                    .kd
                    .apply(self.kd_ii[c].wrapping_mul(d), &mut ok, &mut ev[2]);
                let t = self.acc.apply(
                    (self.amb[c] << sa).wrapping_add(a << sb),
                    &mut ok,
                    &mut ev[4],
                );
                // + 0: the adder still runs (and rounds) in the checked kernel.
                let v = self.acc.apply(t << sa, &mut ok, &mut ev[4]);
                *o = self.out.round(v.clamp(0, self.accum_255)).0.clamp(0, 255) as u8;
            }
        } else {
            let p = self.pow.apply(x, &mut ok, &mut ev[1]);
            for (c, o) in out.iter_mut().enumerate() {
                let a = self
                    .kd
                    .apply(self.kd_ii[c].wrapping_mul(d), &mut ok, &mut ev[2]);
                let b = self
                    .ks
                    .apply(self.ks_ii[c].wrapping_mul(p), &mut ok, &mut ev[3]);
                let t = self.acc.apply(
                    (self.amb[c] << sa).wrapping_add(a << sb),
                    &mut ok,
                    &mut ev[4],
                );
                let v = self
                    .acc
                    .apply((t << sa).wrapping_add(b << sb), &mut ok, &mut ev[4]);
                *o = self.out.round(v.clamp(0, self.accum_255)).0.clamp(0, 255) as u8;
            }
        }
        if !ok {
            return None;
        }
        tally_light(fc, &ev, skipped);
        Some((out, skipped))
    }
}

impl PixelKernel {
    /// Empty memo tables for this kernel's frame (sized by the len2 and pow input formats;
    /// a format too wide for a table gets none and is computed every time).
    pub fn memo(&self, dp: &Datapath) -> PhongMemo {
        let l2max = dp.func.formats.len2.max_raw();
        let size = |m: i64| {
            if (0..MEMO_MAX).contains(&m) {
                m as usize + 1
            } else {
                0
            }
        };
        let lin = |m: i64| if self.lin_safe { size(m) } else { 0 };
        PhongMemo {
            rsqrt: vec![0; size(l2max)],
            diffuse: vec![0; lin(self.dot.hi)],
            specular: vec![0; lin(self.one)],
        }
    }

    /// [`PixelKernel::memo`] without the diffuse table, which [`PixelKernel::color_dev`] does
    /// not use.
    pub fn memo_dev(&self, dp: &Datapath) -> PhongMemo {
        let l2max = dp.func.formats.len2.max_raw();
        let size = |m: i64| {
            if (0..MEMO_MAX).contains(&m) {
                m as usize + 1
            } else {
                0
            }
        };
        PhongMemo {
            rsqrt: vec![0; size(l2max)],
            diffuse: Vec::new(),
            specular: vec![0; if self.lin_safe { size(self.one) } else { 0 }],
        }
    }

    /// True when [`PixelKernel::color_memo`] applies (the frame proved the linear part safe).
    pub fn lin_safe(&self) -> bool {
        self.lin_safe
    }

    /// [`PixelKernel::normalize`] with the rsqrt memo: the same value; the counts go to the
    /// span's tally.
    #[inline(always)]
    pub fn normalize_memo<P: KernelRound>(
        &self,
        n: [i64; 3],
        memo: &mut PhongMemo,
        t: &mut KernelTally,
    ) -> Option<[i64; 3]> {
        let mut ok = true;
        let mut ev = [0u64; 3];
        let l2 = P::apply(&self.len2, dot3(n, n), &mut ok, &mut ev[0]);
        let r = match memo.rsqrt.get_mut(l2 as usize) {
            Some(e) if ok => {
                if *e != 0 {
                    ev[1] += ((*e >> 1) & 1) as u64;
                    (*e >> 2) as i64
                } else {
                    let (mut ok1, mut e1) = (true, 0u64);
                    let r = self.rsqrt.apply(l2, &mut ok1, &mut e1);
                    if ok1 {
                        *e = memo_pack(r, e1);
                    }
                    ok &= ok1;
                    ev[1] += e1;
                    r
                }
            }
            _ => self.rsqrt.apply(l2, &mut ok, &mut ev[1]),
        };
        let a = P::apply(&self.scale, n[0].wrapping_mul(r), &mut ok, &mut ev[2]);
        let b = P::apply(&self.scale, n[1].wrapping_mul(r), &mut ok, &mut ev[2]);
        let c = P::apply(&self.scale, n[2].wrapping_mul(r), &mut ok, &mut ev[2]);
        if !ok {
            return None;
        }
        t.normalized += 1;
        t.len2_ie += ev[0];
        t.rsqrt_ie += ev[1];
        t.scale_ie += ev[2];
        Some([a, b, c])
    }

    /// The two dot products of a lin_safe frame's colour kernels: `(max(N·L, 0), N·H clamped
    /// to [0, 1], pow skipped, the dot unit's rounding events)`; `None` where a dot product
    /// leaves its range.
    #[inline(always)]
    fn dots_safe<P: KernelRound>(&self, n: [i64; 3]) -> Option<(i64, i64, bool, u64)> {
        let mut ok = true;
        let mut ev_dot = 0u64;
        let d = P::apply(&self.dot, dot3(n, self.l), &mut ok, &mut ev_dot);
        let s = P::apply(&self.dot, dot3(n, self.h), &mut ok, &mut ev_dot);
        if !ok {
            return None;
        }
        let x = s.clamp(0, self.one);
        let skipped = matches!(self.skip_below, Some(t) if x <= t);
        Some((d.max(0), x, skipped, ev_dot))
    }

    /// [`PixelKernel::color`] where the frame proved the linear part safe
    /// ([`PixelKernel::lin_safe`]; the caller checks): the kd and ks products and the adds
    /// without range checks, the diffuse and specular stages from the memo. The same colour
    /// and skip flag; the counts go to the span's tally.
    #[inline(always)]
    pub fn color_memo<P: KernelRound>(
        &self,
        n: [i64; 3],
        memo: &mut PhongMemo,
        t: &mut KernelTally,
    ) -> Option<([u8; 3], bool)> {
        debug_assert!(self.lin_safe);
        let (d, x, skipped, ev_dot) = self.dots_safe::<P>(n)?;
        // amb + round(kd·Ii·d) per channel and kd's rounding events.
        let diffuse = |k: &Self| {
            let mut ie = 0u64;
            let v = [0, 1, 2].map(|c| {
                let (a, e) = k.kd.rounder.round(k.kd_ii[c] * d);
                ie += e as u64;
                k.amb[c] + a
            });
            (v, ie)
        };
        let (tv, kd_ie) = match memo.diffuse.get_mut(d as usize) {
            Some(e) if *e != 0 => (memo_unpack3(*e), (*e >> 1) & 7),
            Some(e) => {
                let (v, ie) = diffuse(self);
                *e = memo_pack3(v, ie);
                (v, ie)
            }
            None => diffuse(self),
        };
        t.colored += 1;
        t.dot_ie += ev_dot;
        t.kd_ie += kd_ie;
        // The output stage: v ∈ [0, acc max] here, so clamping to 255.0 and rounding gives
        // 0..=255 directly.
        let out8 = |v: i64| P::out(&self.out, v.min(self.accum_255)) as u8;
        if skipped {
            return Some(([out8(tv[0]), out8(tv[1]), out8(tv[2])], true));
        }
        // round(ks·Ii·pow(x)) per channel; pow's event (bit 0) and ks's events (bits 1..).
        let specular = |k: &Self| {
            let (mut ok1, mut pe) = (true, 0u64);
            let p = k.pow.apply(x, &mut ok1, &mut pe);
            let mut ie = 0u64;
            let v = [0, 1, 2].map(|c| {
                let (b, e) = k.ks.rounder.round(k.ks_ii[c] * p);
                ie += e as u64;
                b
            });
            (v, pe | (ie << 1), ok1)
        };
        let (bv, sev) = match memo.specular.get_mut(x as usize) {
            Some(e) if *e != 0 => (memo_unpack3(*e), (*e >> 1) & 7),
            Some(e) => {
                let (v, ev, ok1) = specular(self);
                if !ok1 {
                    t.colored -= 1;
                    t.dot_ie -= ev_dot;
                    t.kd_ie -= kd_ie;
                    return None;
                }
                *e = memo_pack3(v, ev);
                (v, ev)
            }
            None => {
                let (v, ev, ok1) = specular(self);
                if !ok1 {
                    t.colored -= 1;
                    t.dot_ie -= ev_dot;
                    t.kd_ie -= kd_ie;
                    return None;
                }
                (v, ev)
            }
        };
        t.lit += 1;
        t.pow_ie += sev & 1;
        t.ks_ie += sev >> 1;
        Some((
            [
                out8(tv[0] + bv[0]),
                out8(tv[1] + bv[1]),
                out8(tv[2] + bv[2]),
            ],
            false,
        ))
    }

    /// [`PixelKernel::color_memo`] for the device's lighting stage (the same colour, skip flag
    /// and tally; the caller checks [`PixelKernel::lin_safe`]): the diffuse stage is computed
    /// (at a device's pixel counts its memo rarely hits), the specular stage comes from the
    /// memo, and where the three channels' constants agree one channel is computed and its
    /// rounding events counted three times.
    #[inline(always)]
    pub fn color_dev<P: KernelRound>(
        &self,
        n: [i64; 3],
        memo: &mut PhongMemo,
        t: &mut KernelTally,
    ) -> Option<([u8; 3], bool)> {
        debug_assert!(self.lin_safe);
        let (d, x, skipped, ev_dot) = self.dots_safe::<P>(n)?;
        // v ∈ [0, acc max] (lin_safe): clamping to 255.0 and rounding gives 0..=255.
        let out8 = |v: i64| P::out(&self.out, v.min(self.accum_255)) as u8;
        let kd = &self.kd.rounder;
        let (tv, kd_ie) = if self.grey {
            let (a, e) = kd.round(self.kd_ii[0] * d);
            ([self.amb[0] + a; 3], 3 * e as u64)
        } else {
            let (a0, e0) = kd.round(self.kd_ii[0] * d);
            let (a1, e1) = kd.round(self.kd_ii[1] * d);
            let (a2, e2) = kd.round(self.kd_ii[2] * d);
            (
                [self.amb[0] + a0, self.amb[1] + a1, self.amb[2] + a2],
                e0 as u64 + e1 as u64 + e2 as u64,
            )
        };
        let out = if skipped {
            [out8(tv[0]), out8(tv[1]), out8(tv[2])]
        } else {
            let (bv, sev) = self.specular_memo(x, memo)?;
            t.lit += 1;
            t.pow_ie += sev & 1;
            t.ks_ie += sev >> 1;
            if self.grey {
                [out8(tv[0] + bv[0]); 3]
            } else {
                [
                    out8(tv[0] + bv[0]),
                    out8(tv[1] + bv[1]),
                    out8(tv[2] + bv[2]),
                ]
            }
        };
        t.colored += 1;
        t.dot_ie += ev_dot;
        t.kd_ie += kd_ie;
        Some((out, skipped))
    }

    /// The specular stage for pow input `x` ∈ [0, 1] (lin_safe frames): the three
    /// `round(ks·Ii·pow(x))` and the events (bit 0: pow's; bits 1..: ks's count), from the
    /// memo or computed and stored; `None` where the pow unit would leave its range.
    #[inline(always)]
    fn specular_memo(&self, x: i64, memo: &mut PhongMemo) -> Option<([i64; 3], u64)> {
        let slot = memo.specular.get_mut(x as usize);
        if let Some(&e) = slot.as_deref() {
            if e != 0 {
                return Some((memo_unpack3(e), (e >> 1) & 7));
            }
        }
        let (mut ok, mut pe) = (true, 0u64);
        let p = self.pow.apply_lean(x, &mut ok, &mut pe);
        if !ok {
            return None;
        }
        let ks = &self.ks.rounder;
        let (v, ie) = if self.grey {
            let (b, e) = ks.round(self.ks_ii[0] * p);
            ([b; 3], 3 * e as u64)
        } else {
            let (b0, e0) = ks.round(self.ks_ii[0] * p);
            let (b1, e1) = ks.round(self.ks_ii[1] * p);
            let (b2, e2) = ks.round(self.ks_ii[2] * p);
            ([b0, b1, b2], e0 as u64 + e1 as u64 + e2 as u64)
        };
        let ev = pe | (ie << 1);
        if let Some(e) = slot {
            *e = memo_pack3(v, ev);
        }
        Some((v, ev))
    }

    /// [`Datapath::vertex_color`]: the same colour-format values and counts when the kernel
    /// proves them (counts into `fc`), else `None` with nothing counted.
    #[inline]
    pub fn vertex_color(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<[i64; 3]> {
        let tc = self.to_color.as_ref()?;
        let mut ok = true;
        // Rounding events: dot, pow, kd, ks, acc, conversion.
        let mut ev = [0u64; 6];
        let d = self.dot.apply(dot3(n, self.l), &mut ok, &mut ev[0]);
        let s = self.dot.apply(dot3(n, self.h), &mut ok, &mut ev[0]);
        let d = d.max(0);
        let x = s.clamp(0, self.one);
        let skipped = matches!(self.skip_below, Some(t) if x <= t);
        let (sa, sb) = (self.acc_sa, self.acc_sb);
        let p = if skipped {
            0
        } else {
            self.pow.apply(x, &mut ok, &mut ev[1])
        };
        let mut out = [0i64; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let a = self
                .kd
                .apply(self.kd_ii[c].wrapping_mul(d), &mut ok, &mut ev[2]);
            let b = if skipped {
                0
            } else {
                self.ks
                    .apply(self.ks_ii[c].wrapping_mul(p), &mut ok, &mut ev[3])
            };
            let t = self.acc.apply(
                (self.amb[c] << sa).wrapping_add(a << sb),
                &mut ok,
                &mut ev[4],
            );
            let v = self
                .acc
                .apply((t << sa).wrapping_add(b << sb), &mut ok, &mut ev[4]);
            *o = tc.apply(v.clamp(0, self.accum_255), &mut ok, &mut ev[5]);
        }
        if !ok {
            return None;
        }
        tally_light(fc, &ev, skipped);
        // As in `vertex_color`: the conversion records its events, not an operation.
        fc.convert.inexact += ev[5];
        Some(out)
    }
}

/// How the memo kernels round: through each unit's run-time [`Rounder`] ([`DynRound`]), or
/// by shifts and a mode fixed at compile time ([`ConstRound`], for frames whose units all
/// shift by the same amounts with one mode: see [`PixelKernel::uniform_rounding`]). The same
/// function either way; the constant form keeps shifts and biases as immediates.
pub trait KernelRound {
    /// A normaliser or lighting unit's output stage ([`FastOp::apply`]).
    fn apply(op: &FastOp, v: i64, ok: &mut bool, inexact: &mut u64) -> i64;
    /// The 8-bit output rounding (no events).
    fn out(r: &Rounder, v: i64) -> i64;
}

/// Run-time shifts: each unit's own rounder.
#[derive(Debug, Clone, Copy)]
pub struct DynRound;

impl KernelRound for DynRound {
    #[inline(always)]
    fn apply(op: &FastOp, v: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        op.apply(v, ok, inexact)
    }
    #[inline(always)]
    fn out(r: &Rounder, v: i64) -> i64 {
        r.round(v).0
    }
}

/// Compile-time shifts: every unit shifts by [`UNIT_SHIFT`], the output by [`OUT_SHIFT`],
/// all with mode `R` (the caller checked [`PixelKernel::uniform_rounding`]).
#[derive(Debug, Clone, Copy)]
pub struct ConstRound<R>(std::marker::PhantomData<R>);

/// The shift of every unit under [`ConstRound`] (the default formats' 16 fraction bits).
pub const UNIT_SHIFT: u32 = 16;
/// The output shift under [`ConstRound`] (the default accumulator's 8 fraction bits).
pub const OUT_SHIFT: u32 = 8;

/// `round(v / 2^S)` with mode `R`, S ≥ 1: [`Rounder::round`] with constant shift and bias.
#[inline(always)]
pub fn round_const<R: RoundMode, const S: u32>(v: i64) -> (i64, bool) {
    let (bias, lsb) = match R::MODE {
        Rounding::Truncate => (0u64, 0u64),
        Rounding::HalfUp => (1u64 << (S - 1), 0),
        Rounding::HalfEven => ((1u64 << (S - 1)) - 1, 1),
    };
    let q = v >> S;
    let rem = (v as u64) & ((1u64 << S) - 1);
    let up = (rem + bias + ((q as u64) & lsb)) >> S;
    (q + up as i64, rem != 0)
}

impl<R: RoundMode> KernelRound for ConstRound<R> {
    #[inline(always)]
    fn apply(op: &FastOp, v: i64, ok: &mut bool, inexact: &mut u64) -> i64 {
        let (q, e) = round_const::<R, UNIT_SHIFT>(v);
        *inexact += e as u64;
        *ok &= (q.wrapping_sub(op.lo) as u64) <= (op.hi.wrapping_sub(op.lo) as u64);
        q
    }
    #[inline(always)]
    fn out(_: &Rounder, v: i64) -> i64 {
        round_const::<R, OUT_SHIFT>(v).0
    }
}

impl PixelKernel {
    /// The mode `r` when len2, scale and dot all round by [`UNIT_SHIFT`] with `r` and the
    /// output by [`OUT_SHIFT`] with `r`: then [`ConstRound`] computes the same function.
    pub fn uniform_rounding(&self) -> Option<Rounding> {
        let r = Rounding::ALL.into_iter().find(|&r| {
            let u = Rounder::new(UNIT_SHIFT, r);
            let same = |x: &Rounder| x.shift() == UNIT_SHIFT && x.bias_lsb() == u.bias_lsb();
            same(&self.len2.rounder) && same(&self.scale.rounder) && same(&self.dot.rounder)
        })?;
        let o = Rounder::new(OUT_SHIFT, r);
        (self.out.shift() == OUT_SHIFT && self.out.bias_lsb() == o.bias_lsb()).then_some(r)
    }
}

/// Aligns `a·2^−fa − b·2^−fb` to the finer fraction: (value, fraction bits).
fn align_sub(a: i128, fa: u32, b: i128, fb: u32) -> (i128, u32) {
    if fa >= fb {
        (a - (b << (fa - fb)), fa)
    } else {
        ((a << (fb - fa)) - b, fb)
    }
}

/// Adds one lit fragment's operations and rounding events (`ev`: dot, pow, kd, ks, accumulator)
/// to the fast counts, exactly as the checked lighting kernel would count them.
#[inline(always)]
fn tally_light(fc: &mut FastCounts, ev: &[u64], skipped: bool) {
    fc.dot.ops += 2;
    fc.dot.inexact += ev[0];
    if !skipped {
        fc.pow.ops += 1;
        fc.pow.inexact += ev[1];
        fc.ks_mul.ops += 3;
        fc.ks_mul.inexact += ev[3];
    }
    fc.kd_mul.ops += 3;
    fc.kd_mul.inexact += ev[2];
    fc.acc.ops += 6;
    fc.acc.inexact += ev[4];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::mode::{HalfEven, HalfUp, Trunc};

    #[test]
    fn const_rounding_equals_the_rounder() {
        fn check<R: RoundMode>() {
            let (u, o) = (
                Rounder::new(UNIT_SHIFT, R::MODE),
                Rounder::new(OUT_SHIFT, R::MODE),
            );
            let mut vals: Vec<i64> = (-300_000..300_000).collect();
            for k in 0..62 {
                for d in -2..=2 {
                    vals.push((1i64 << k) + d);
                    vals.push(-(1i64 << k) + d);
                    vals.push((3i64 << k) / 2 + d);
                }
            }
            for v in vals {
                assert_eq!(
                    round_const::<R, UNIT_SHIFT>(v),
                    u.round(v),
                    "{} {v}",
                    R::MODE
                );
                assert_eq!(
                    round_const::<R, OUT_SHIFT>(v),
                    o.round(v),
                    "{} {v}",
                    R::MODE
                );
            }
        }
        check::<Trunc>();
        check::<HalfUp>();
        check::<HalfEven>();
    }

    #[test]
    fn memo_words_round_trip() {
        for c in [
            [0, 0, 0],
            [1, 2, 3],
            [(1 << 20) - 1, 0, 77],
            [5, (1 << 20) - 1, 1 << 19],
        ] {
            for ev in 0..8 {
                let e = memo_pack3(c, ev);
                assert_ne!(e, 0);
                assert_eq!(memo_unpack3(e), c);
                assert_eq!((e >> 1) & 7, ev);
            }
        }
        assert_eq!(memo_pack3([1 << 20, 0, 0], 0), 0);
        assert_eq!(memo_pack3([-1, 0, 0], 0), 0);
        assert_eq!(memo_pack(5, 1) >> 2, 5);
        assert_eq!(memo_pack(1 << 29, 0), 0);
    }

    #[test]
    fn default_frame_kernel_is_uniform_and_linear_safe() {
        // The default device file takes the fastest path; the proof itself is exercised by the
        // golden renders with narrow formats (where it fails and the checked path runs).
        let func = crate::hw::DeviceFile::builtin_default().functional;
        let scene = crate::scene::builtin::build("teapot").expect("builtin scene");
        let dp = Datapath::new(&func, scene.material.n);
        let fr = Frame::new(&scene, &func, &dp);
        let k = dp
            .pixel_kernel(&fr)
            .expect("default formats have the fused kernel");
        assert!(k.lin_safe());
        assert_eq!(k.uniform_rounding(), Some(func.rounding.lighting));
    }
}
