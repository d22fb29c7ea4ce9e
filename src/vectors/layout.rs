//! Word layouts: each stream's word is the concatenation of fixed-width two's-complement (or
//! unsigned) fields, most significant field first, written as `$readmemh` hex.

use serde::{Deserialize, Serialize};

use crate::fixed::{Format, Rounding};
use crate::hw::Functional;

use super::VectorError;

/// One field of a word.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Field {
    /// Name (unique in its word).
    pub name: String,
    /// Width in bits.
    pub width: u32,
    /// Bit position of the field's least significant bit in the word.
    pub offset: u32,
    /// Two's complement (true) or unsigned.
    pub signed: bool,
    /// What the raw value means: a fixed-point format (`s1.16`), or an integer kind.
    pub format: String,
}

/// The layout of one stream's words.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    /// Total width in bits.
    pub width: u32,
    /// Hex digits per line: ceil(width / 4).
    pub hex_digits: u32,
    /// Fields, most significant first.
    pub fields: Vec<Field>,
}

impl Layout {
    /// A layout from (name, width, signed, format) in most-significant-first order.
    pub fn new(spec: &[(&str, u32, bool, String)]) -> Layout {
        let width: u32 = spec.iter().map(|s| s.1).sum();
        let mut off = width;
        let fields = spec
            .iter()
            .map(|(n, w, s, f)| {
                off -= w;
                Field {
                    name: n.to_string(),
                    width: *w,
                    offset: off,
                    signed: *s,
                    format: f.clone(),
                }
            })
            .collect();
        Layout {
            width,
            hex_digits: width.div_ceil(4),
            fields,
        }
    }

    /// Index of a field by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|f| f.name == name)
    }

    /// Packs `values` (one per field) into a hex line; a value outside its field's range is
    /// an error naming `stream` and the field.
    pub fn pack(&self, stream: &str, values: &[i128]) -> Result<String, VectorError> {
        let mut bits: Vec<bool> = vec![false; (self.hex_digits * 4 - self.width) as usize];
        for (f, &v) in self.fields.iter().zip(values) {
            let (lo, hi) = range(f);
            if v < lo || v > hi {
                return Err(VectorError::FieldRange {
                    stream: stream.to_string(),
                    field: f.name.clone(),
                    value: v,
                    width: f.width,
                });
            }
            for b in (0..f.width).rev() {
                bits.push((v >> b) & 1 == 1);
            }
        }
        Ok(bits
            .chunks(4)
            .map(|c| {
                let d = c.iter().fold(0u32, |a, &b| (a << 1) | b as u32);
                char::from_digit(d, 16).unwrap_or('0')
            })
            .collect())
    }

    /// Unpacks a hex line into field values (sign-extended where signed); None if the line
    /// is not hex of this layout's width.
    pub fn unpack(&self, line: &str) -> Option<Vec<i128>> {
        let line = line.trim();
        if line.len() != self.hex_digits as usize {
            return None;
        }
        let mut bits = Vec::with_capacity(line.len() * 4);
        for c in line.chars() {
            let d = c.to_digit(16)?;
            for b in (0..4).rev() {
                bits.push((d >> b) & 1 == 1);
            }
        }
        let pad = (self.hex_digits * 4 - self.width) as usize;
        let mut pos = pad;
        let mut out = Vec::with_capacity(self.fields.len());
        for f in &self.fields {
            let mut v: i128 = 0;
            for i in 0..f.width as usize {
                v = (v << 1) | bits[pos + i] as i128;
            }
            if f.signed && f.width > 0 && bits[pos] {
                v -= 1i128 << f.width;
            }
            pos += f.width as usize;
            out.push(v);
        }
        Some(out)
    }
}

/// The raw range of a field.
fn range(f: &Field) -> (i128, i128) {
    if f.signed {
        (-(1i128 << (f.width - 1)), (1i128 << (f.width - 1)) - 1)
    } else {
        (0, (1i128 << f.width) - 1)
    }
}

/// Every stream with a layout, in pipeline order (the header of a set declares them all).
pub const ALL_STREAMS: [&str; 27] = [
    "setup.in",
    "setup.out",
    "div.in",
    "div.out",
    "interpolator.in",
    "interpolator.out",
    "normalizer.in",
    "normalizer.out",
    "znorm_span.in",
    "znorm_span.out",
    "znorm_level.in",
    "znorm_level.out",
    "znorm_node.in",
    "znorm_node.out",
    "frame.const",
    "lighting.in",
    "lighting.out",
    "diffuse.in",
    "diffuse.out",
    "specular.in",
    "specular.out",
    "pow.in",
    "pow.out",
    "depth.in",
    "depth.out",
    "device.in",
    "framebuffer",
];

/// Field widths shared by every stream of one functional section.
#[derive(Debug, Clone)]
pub struct Widths {
    func: Functional,
    vtx: u32,
}

/// Width of a plane value, gradient or accumulator field (the setup unit's i64).
pub const PLANE_W: u32 = 64;

impl Widths {
    /// Widths for `func`.
    pub fn new(func: &Functional) -> Widths {
        let max = (func.guard_band_px as u64) << func.subpixel_bits;
        Widths {
            func: func.clone(),
            vtx: 64 - max.leading_zeros() + 1,
        }
    }

    fn fmt(&self, name: &str, f: Format) -> (String, u32, bool, String) {
        (name.to_string(), f.width(), f.signed, f.to_string())
    }

    /// The layout of stream `name` (`unit.port`); None for an unknown stream.
    pub fn layout(&self, name: &str) -> Option<Layout> {
        let f = &self.func.formats;
        let int = |n: &str, w: u32, s: bool| {
            (
                n.to_string(),
                w,
                s,
                format!("{}{}.0", if s { "s" } else { "u" }, w - s as u32),
            )
        };
        let plane = |n: &str| {
            (
                n.to_string(),
                PLANE_W,
                true,
                format!("attribute LSB·2^-{}", self.func.gradient_extra_bits),
            )
        };
        let lane = int("lane", 4, false);
        let tri = int("tri", 32, false);
        let px = |n: &str| int(n, 16, false);
        let sx = |n: &str| int(n, 17, true);
        let n3 = |p: &str| {
            ["x", "y", "z"]
                .map(|c| self.fmt(&format!("n{c}{p}"), f.normal))
                .to_vec()
        };
        let rgb = || ["r", "g", "b"].map(|c| int(c, 8, false)).to_vec();
        let mut v: Vec<(String, u32, bool, String)> = Vec::new();
        let scene = !matches!(name, "device.in" | "framebuffer");
        if scene {
            v.push(lane);
        }
        match name {
            "setup.in" | "device.in" => {
                v.push(tri);
                for i in 0..3 {
                    let s = format!("sub-pixel s{}.{}", self.vtx - 1, 0);
                    v.push((format!("x{i}"), self.vtx, true, s.clone()));
                    v.push((format!("y{i}"), self.vtx, true, s));
                    v.push(self.fmt(&format!("z{i}"), f.depth));
                    v.extend(n3(&i.to_string()));
                }
                v.extend(["fnx", "fny", "fnz"].map(|c| self.fmt(c, f.normal)));
            }
            "setup.out" => {
                v.push(tri);
                v.push(int("class", 2, false));
                v.extend(["flat_r", "flat_g", "flat_b"].map(|c| int(c, 8, false)));
                for p in ["z", "p0", "p1", "p2"] {
                    for q in ["a0", "gx", "gy"] {
                        v.push(plane(&format!("{p}_{q}")));
                    }
                }
            }
            "interpolator.in" => {
                v.push(tri);
                v.push(px("y"));
                v.push(sx("xl"));
                v.push(sx("xr"));
                v.push(int("last", 1, false));
                v.push(int("class", 2, false));
                for i in 0..4 {
                    v.push(plane(&format!("start{i}")));
                }
                for i in 0..4 {
                    v.push(plane(&format!("gx{i}")));
                }
            }
            "interpolator.out" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.push(self.fmt("z", f.depth));
                v.extend(rgb());
                v.extend(n3(""));
                v.push(int("flags", 4, false));
            }
            "normalizer.in" | "normalizer.out" | "lighting.in" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.extend(n3(""));
            }
            "znorm_span.in" => {
                v.push(tri);
                v.push(px("y"));
                v.push(sx("pxl"));
                v.push(sx("pxr"));
                v.extend(["nax", "nay", "naz"].map(|c| self.fmt(c, f.normal)));
                v.extend(["nbx", "nby", "nbz"].map(|c| self.fmt(c, f.normal)));
            }
            "znorm_span.out" => {
                v.push(tri);
                v.push(px("y"));
                v.push(sx("pxl"));
                v.push(sx("pxr"));
                v.push(int("levels", 4, false));
                v.push(int("fallback", 2, false));
            }
            "znorm_level.in" => {
                v.push(tri);
                v.push(px("y"));
                v.push(int("k", 4, false));
                v.push(self.fmt("c", f.dot));
                v.push(self.fmt("z", f.znorm_z));
            }
            "znorm_level.out" => {
                v.push(tri);
                v.push(px("y"));
                v.push(int("k", 4, false));
                v.push(self.fmt("z_next", f.znorm_z));
                v.push(self.fmt("recip", f.znorm_recip));
                v.push(int("reached", 1, false));
            }
            "lighting.out" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.extend(rgb());
                v.push(int("pow", 1, false));
            }
            "pow.in" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.push(int("n", 20, false));
                let pin = crate::shade::datapath::pow_in_format(&self.func);
                v.push(self.fmt("xin", pin));
            }
            "pow.out" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.push(self.fmt("p", f.pow));
            }
            "depth.in" | "depth.out" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.push(self.fmt("z", f.depth));
                v.extend(rgb());
                if name == "depth.out" {
                    v.push(int("write", 1, false));
                }
            }
            "frame.const" => {
                v.extend(["lx", "ly", "lz", "hx", "hy", "hz"].map(|c| self.fmt(c, f.normal)));
                v.extend(
                    ["kd_r", "kd_g", "kd_b", "ks_r", "ks_g", "ks_b"].map(|c| self.fmt(c, f.color)),
                );
                v.extend(["amb_r", "amb_g", "amb_b"].map(|c| self.fmt(c, f.accum)));
                v.push(int("skip", 1, false));
                let pin = crate::shade::datapath::pow_in_format(&self.func);
                v.push(self.fmt("skip_below", pin));
                v.push(self.fmt("accum_255", f.accum));
                v.push(self.fmt("two_eps", f.znorm_z));
                v.push(int("model", 1, false));
                v.push(int("n", 20, false));
            }
            "znorm_node.in" => {
                v.push(tri);
                v.push(px("y"));
                v.push(int("k", 4, false));
                v.extend(["nlx", "nly", "nlz"].map(|c| self.fmt(c, f.normal)));
                v.extend(["nrx", "nry", "nrz"].map(|c| self.fmt(c, f.normal)));
                v.push(self.fmt("w", f.znorm_recip));
            }
            "znorm_node.out" => {
                v.push(tri);
                v.push(px("y"));
                v.push(int("k", 4, false));
                v.extend(n3(""));
            }
            "div.in" => {
                let (nw, dw) = crate::rtl::div_widths(&self.func);
                v.push(tri);
                v.push(int("num", nw, true));
                v.push(int("den", dw, false));
            }
            "div.out" => {
                v.push(tri);
                v.push(int("q", PLANE_W, true));
            }
            "diffuse.in" | "specular.in" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.extend(n3(""));
            }
            "diffuse.out" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                v.push(self.fmt("d", f.dot));
                v.extend(["ar", "ag", "ab"].map(|c| self.fmt(c, f.accum)));
            }
            "specular.out" => {
                v.push(tri);
                v.push(px("x"));
                v.push(px("y"));
                let pin = crate::shade::datapath::pow_in_format(&self.func);
                v.push(self.fmt("xin", pin));
                v.push(int("skip", 1, false));
            }
            "framebuffer" => v.extend(rgb()),
            _ => return None,
        }
        let spec: Vec<(&str, u32, bool, String)> = v
            .iter()
            .map(|(a, b, c, d)| (a.as_str(), *b, *c, d.clone()))
            .collect();
        Some(Layout::new(&spec))
    }

    /// A SystemVerilog/Verilog header of every stream's width and field offsets, and the
    /// functional constants a testbench needs (`localparam`s; include inside a module).
    pub fn header(&self, streams: &[&str]) -> String {
        let f = &self.func;
        let mut s = String::new();
        s.push_str(
            "// Generated by `shadesim vectors`; do not edit. Field widths and offsets of\n",
        );
        s.push_str("// every stream in this set (docs/vectors.md). Include inside a module.\n");
        let rmode = |r: Rounding| match r {
            Rounding::Truncate => 0,
            Rounding::HalfUp => 1,
            Rounding::HalfEven => 2,
        };
        s.push_str("// Rounding modes: 0 truncate, 1 half_up, 2 half_even.\n");
        let consts: Vec<(&str, i64)> = vec![
            ("G_BITS", f.gradient_extra_bits as i64),
            ("SUBPIXEL_BITS", f.subpixel_bits as i64),
            ("ROUND_INTERP", rmode(f.rounding.interp)),
            ("ROUND_SETUP", rmode(f.rounding.setup)),
            ("ROUND_NORMALIZE", rmode(f.rounding.normalize)),
            ("ROUND_LIGHTING", rmode(f.rounding.lighting)),
            ("ROUND_OUTPUT", rmode(f.rounding.output)),
            ("DEPTH_MAX", f.formats.depth.max_raw()),
            ("NORMAL_MIN", f.formats.normal.min_raw()),
            ("NORMAL_MAX", f.formats.normal.max_raw()),
            ("COLOR_FRAC", f.formats.color.frac() as i64),
            ("PLANE_W", PLANE_W as i64),
        ];
        for (n, v) in consts {
            s.push_str(&format!("localparam integer VEC_{n} = {v};\n"));
        }
        for name in streams {
            let Some(l) = self.layout(name) else { continue };
            let p = name.replace('.', "_").to_uppercase();
            s.push_str(&format!("// {name}\n"));
            s.push_str(&format!("localparam integer {p}_WIDTH = {};\n", l.width));
            for fl in &l.fields {
                let n = fl.name.to_uppercase();
                s.push_str(&format!(
                    "localparam integer {p}_{n}_LSB = {}; localparam integer {p}_{n}_W = {}; localparam integer {p}_{n}_SIGNED = {};\n",
                    fl.offset, fl.width, fl.signed as u8
                ));
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_and_unpack_round_trip_signed_fields() {
        let l = Layout::new(&[
            ("a", 4, false, "u4.0".into()),
            ("b", 18, true, "s1.16".into()),
            ("c", 1, false, "u1.0".into()),
        ]);
        assert_eq!(l.width, 23);
        assert_eq!(l.fields[1].offset, 1);
        let h = l.pack("t", &[0xA, -3, 1]).unwrap();
        assert_eq!(h.len(), 6);
        assert_eq!(l.unpack(&h).unwrap(), vec![0xA, -3, 1]);
        assert!(l.pack("t", &[16, 0, 0]).is_err());
        assert!(l.pack("t", &[0, 1 << 17, 0]).is_err());
    }
}
