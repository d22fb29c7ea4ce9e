//! The width search (`shadesim stress --widths`): for each datapath in turn, the others at
//! their defaults, shrink its fraction bits until the image NMSE against the same method's
//! exact counterpart exceeds 1e-4 on any default scene, or a unit saturates more than at the
//! default width (docs/stress.md, "Widths").

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::fixed::Format;
use crate::hw::Functional;
use crate::metrics::{nmse, Image};
use crate::raster::{ideal, reference};
use crate::scene::file::{assemble, resolve, Look};
use crate::scene::primitives;
use crate::scene::screen::ScreenMesh;
use crate::scene::{Mesh, Scene};
use crate::shade::{Method, Normalize, ShadeConfig};

use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;

use super::bounds::NMSE_MAX;
use super::probe::ideal_znorm_with_fallbacks;
use super::util::{cfg, screen_of};

/// Image side of the search.
pub const SIDE: u32 = 256;

/// A datapath whose fraction bits the search shrinks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Field {
    /// formats.normal
    Normal,
    /// formats.dot
    Dot,
    /// formats.len2
    Len2,
    /// formats.rsqrt
    Rsqrt,
    /// formats.pow
    Pow,
    /// formats.color
    Color,
    /// formats.accum
    Accum,
    /// formats.depth
    Depth,
    /// formats.znorm_z
    ZnormZ,
    /// formats.znorm_recip
    ZnormRecip,
    /// formats.znorm_u
    ZnormU,
    /// gradient_extra_bits (not a format: the planes' extra fraction bits)
    GradientExtraBits,
}

/// Every field, in table order.
pub const FIELDS: [Field; 12] = [
    Field::Normal,
    Field::Dot,
    Field::Len2,
    Field::Rsqrt,
    Field::Pow,
    Field::Color,
    Field::Accum,
    Field::Depth,
    Field::ZnormZ,
    Field::ZnormRecip,
    Field::ZnormU,
    Field::GradientExtraBits,
];

impl Field {
    /// Device-file name of the field.
    pub fn name(self) -> &'static str {
        match self {
            Field::Normal => "normal",
            Field::Dot => "dot",
            Field::Len2 => "len2",
            Field::Rsqrt => "rsqrt",
            Field::Pow => "pow",
            Field::Color => "color",
            Field::Accum => "accum",
            Field::Depth => "depth",
            Field::ZnormZ => "znorm_z",
            Field::ZnormRecip => "znorm_recip",
            Field::ZnormU => "znorm_u",
            Field::GradientExtraBits => "gradient_extra_bits",
        }
    }

    fn format_mut(self, f: &mut Functional) -> Option<&mut Format> {
        let m = &mut f.formats;
        Some(match self {
            Field::Normal => &mut m.normal,
            Field::Dot => &mut m.dot,
            Field::Len2 => &mut m.len2,
            Field::Rsqrt => &mut m.rsqrt,
            Field::Pow => &mut m.pow,
            Field::Color => &mut m.color,
            Field::Accum => &mut m.accum,
            Field::Depth => &mut m.depth,
            Field::ZnormZ => &mut m.znorm_z,
            Field::ZnormRecip => &mut m.znorm_recip,
            Field::ZnormU => &mut m.znorm_u,
            Field::GradientExtraBits => return None,
        })
    }

    /// The field's fraction bits in `f`.
    pub fn frac(self, f: &Functional) -> u32 {
        let mut c = f.clone();
        match self.format_mut(&mut c) {
            Some(fm) => fm.frac(),
            None => f.gradient_extra_bits,
        }
    }

    /// `f` with the field's fraction bits set to `bits`, if that is a valid device.
    pub fn with_frac(self, f: &Functional, bits: u32) -> Option<Functional> {
        let mut c = f.clone();
        match self.format_mut(&mut c) {
            Some(fm) => *fm = Format::new(fm.signed, fm.int_bits as u32, bits).ok()?,
            None => c.gradient_extra_bits = bits,
        }
        c.validate("widths").ok()?;
        Some(c)
    }

    /// The methods whose images judge the field.
    pub fn methods(self) -> Vec<ShadeConfig> {
        let phong = cfg(Method::Phong, Normalize::Exact);
        let gouraud = cfg(Method::Gouraud, Normalize::Exact);
        match self {
            Field::Color | Field::Depth => vec![gouraud],
            Field::ZnormZ | Field::ZnormRecip | Field::ZnormU => {
                vec![cfg(Method::Phong, Normalize::Znorm)]
            }
            Field::GradientExtraBits => vec![phong, gouraud],
            _ => vec![phong],
        }
    }

    /// Smallest width tried (a format that cannot have it stops the search as invalid).
    fn min_bits(self) -> u32 {
        0
    }
}

/// One row of the width table.
#[derive(Debug, Clone, Serialize)]
pub struct WidthRow {
    /// The datapath.
    pub field: Field,
    /// Default fraction bits.
    pub default_bits: u32,
    /// Smallest fraction bits that keep every image within NMSE 1e-4 and add no saturation
    /// (None when even the default fails).
    pub smallest_safe: Option<u32>,
    /// Worst NMSE at the smallest safe width.
    pub nmse_at_safe: f64,
    /// What broke one bit below (or "reached the minimum").
    pub broke: String,
}

/// One test scene with its screen mesh and the ideal images of every method.
struct TestScene {
    name: String,
    scene: Scene,
    screen: ScreenMesh,
    ideal: Vec<(ShadeConfig, Image)>,
}

/// Two interpenetrating spheres: depth differences near zero along their intersection.
pub fn overlap_scene() -> Result<Scene, String> {
    let a = primitives::uv_sphere(24);
    let mut m = Mesh {
        positions: a.positions.clone(),
        normals: a.normals.clone(),
        triangles: a.triangles.clone(),
        smoothing: None,
    };
    let off = m.positions.len() as u32;
    m.positions.extend(
        a.positions
            .iter()
            .map(|p| *p * 0.8 + DVec3::new(0.7, 0.1, 0.2)),
    );
    if let (Some(ns), Some(an)) = (m.normals.as_mut(), a.normals.as_ref()) {
        ns.extend(an.iter().copied());
    }
    m.triangles
        .extend(a.triangles.iter().map(|t| t.map(|i| i + off)));
    assemble(
        "overlap",
        m,
        &Look {
            resolution: [SIDE, SIDE],
            ..Look::default()
        },
    )
}

fn ideal_of(sc: &Scene, sm: &ScreenMesh, c: &ShadeConfig, base: &Functional) -> Image {
    if c.normalize == Normalize::Znorm {
        let dp = Datapath::new(base, sc.material.n);
        let fr = Frame::new(sc, base, &dp);
        return ideal_znorm_with_fallbacks(sc, sm, base.znorm.fallback_cos, fr.znorm_eps);
    }
    ideal::render(sc, sm, c)
        .map(|r| r.0)
        .unwrap_or_else(|_| Image::new(sm.width, sm.height, sc.background))
}

fn scenes_for(base: &Functional) -> Result<Vec<TestScene>, String> {
    let mut out = Vec::new();
    let all = [
        cfg(Method::Phong, Normalize::Exact),
        cfg(Method::Gouraud, Normalize::Exact),
        cfg(Method::Phong, Normalize::Znorm),
    ];
    let mut list = Vec::new();
    for name in ["teapot", "sphere", "torus"] {
        let (mut s, _) = resolve(name).map_err(|e| e.to_string())?;
        s.width = SIDE;
        s.height = SIDE;
        list.push((name.to_string(), s));
    }
    list.push(("overlap".into(), overlap_scene()?));
    for (name, scene) in list {
        let screen = screen_of(&scene, base);
        let ideal = all
            .par_iter()
            .map(|c| (*c, ideal_of(&scene, &screen, c, base)))
            .collect();
        out.push(TestScene {
            name,
            scene,
            screen,
            ideal,
        });
    }
    Ok(out)
}

/// Worst NMSE and total saturations of one functional section over the field's scenes and
/// methods (overlap only for depth).
fn evaluate(field: Field, f: &Functional, scenes: &[TestScene]) -> (f64, u64, String) {
    let methods = field.methods();
    let jobs: Vec<(&TestScene, ShadeConfig)> = scenes
        .iter()
        .filter(|s| s.name != "overlap" || field == Field::Depth)
        .flat_map(|s| methods.iter().map(move |m| (s, *m)))
        .collect();
    let res: Vec<(f64, u64, String)> = jobs
        .par_iter()
        .map(|(s, m)| {
            let ideal = &s
                .ideal
                .iter()
                .find(|(c, _)| c == m)
                .expect("every method has an ideal image")
                .1;
            match reference::render(&s.scene, &s.screen, f, m) {
                Ok(r) => (
                    nmse(ideal, &r.image).unwrap_or(0.0),
                    r.stats.saturations,
                    format!("{} {}", s.name, m.label()),
                ),
                Err(e) => (
                    f64::INFINITY,
                    u64::MAX / 4,
                    format!("{} {}: {e}", s.name, m.label()),
                ),
            }
        })
        .collect();
    let worst = res
        .iter()
        .cloned()
        .fold((0.0, 0u64, String::new()), |acc, r| {
            let sat = acc.1 + r.1;
            if r.0 > acc.0 {
                (r.0, sat, r.2)
            } else {
                (acc.0, sat, acc.2)
            }
        });
    worst
}

/// Runs the search on `base`, every field in parallel.
pub fn search(base: &Functional) -> Result<Vec<WidthRow>, String> {
    let scenes = scenes_for(base)?;
    Ok(FIELDS
        .par_iter()
        .map(|&field| {
            let default_bits = field.frac(base);
            let (n0, sat0, _) = evaluate(field, base, &scenes);
            if n0 > NMSE_MAX {
                return WidthRow {
                    field,
                    default_bits,
                    smallest_safe: None,
                    nmse_at_safe: n0,
                    broke: format!("the default already has NMSE {n0:.3e}"),
                };
            }
            let (mut safe, mut safe_nmse) = (default_bits, n0);
            let mut broke = "reached the minimum width".to_string();
            let mut bits = default_bits;
            while bits > field.min_bits() {
                bits -= 1;
                let Some(f) = field.with_frac(base, bits) else {
                    broke = format!("{bits} bits is not a valid device");
                    break;
                };
                let (n, sat, at) = evaluate(field, &f, &scenes);
                if n > NMSE_MAX {
                    broke = format!("{bits} bits: NMSE {n:.3e} ({at})");
                    break;
                }
                if sat > sat0 {
                    broke = format!("{bits} bits: {} saturations (default {sat0})", sat);
                    break;
                }
                safe = bits;
                safe_nmse = n;
            }
            WidthRow {
                field,
                default_bits,
                smallest_safe: Some(safe),
                nmse_at_safe: safe_nmse,
                broke,
            }
        })
        .collect())
}
