//! The shading datapath's units (with their counters) and the kernels built from them:
//! vertex and pixel lighting, exact normalisation, and the colour conversions.
//!
//! Formats and rounding points are those of docs/pipeline.md; every kernel states them.

use crate::fixed::round::requantize;
use crate::fixed::{
    AddUnit, Counters, Dot3Unit, Format, MulUnit, OverflowError, PowExact, PowSquareMultiply,
    PowTable, RecipUnit, RsqrtUnit, SqrtUnit,
};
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
            out[c] = crate::fixed::round::round_shift(v as i128, fa, r).clamp(0, 255) as u8;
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

/// Aligns `a·2^−fa − b·2^−fb` to the finer fraction: (value, fraction bits).
fn align_sub(a: i128, fa: u32, b: i128, fb: u32) -> (i128, u32) {
    if fa >= fb {
        (a - (b << (fa - fb)), fa)
    } else {
        ((a << (fb - fa)) - b, fb)
    }
}
