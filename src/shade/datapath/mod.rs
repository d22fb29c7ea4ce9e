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

mod kernel;
mod memo;
mod round;
#[cfg(test)]
mod tests;

pub use kernel::PixelKernel;
use kernel::*;
use memo::*;
pub use memo::{KernelTally, PhongMemo};
pub use round::{round_const, ConstRound, DynRound, KernelRound, OUT_SHIFT, UNIT_SHIFT};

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
