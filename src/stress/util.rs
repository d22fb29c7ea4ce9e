//! Helpers shared by the cases: scenes for hand-built screen meshes, reference-vs-ideal
//! comparison, saturation accounting, a seeded generator.

use glam::DVec3;

use crate::fixed::Counters;
use crate::hw::Functional;
use crate::metrics::nmse;
use crate::raster::{ideal, reference};
use crate::scene::file::{assemble, Look};
use crate::scene::primitives;
use crate::scene::screen::{project, ProjectConfig, ScreenMesh, ScreenTri, ScreenVertex};
use crate::scene::Scene;
use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;
use crate::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

/// The crate's seeded generator under the stress tests' name.
pub use crate::util::SplitMix64 as Rng;

/// A unit vector within `max_deg` degrees of +z (IEEE and libm only).
pub fn normal_near_z(rng: &mut Rng, max_deg: f64) -> DVec3 {
    let t = rng.unit() * max_deg.to_radians();
    let p = rng.unit() * std::f64::consts::TAU;
    let (st, ct) = (libm::sin(t), libm::cos(t));
    DVec3::new(st * libm::cos(p), st * libm::sin(p), ct)
}

/// A scene with the default look (light, material, intensities) at `w × h`, for screen meshes
/// built by hand: the renderers read only its lighting, material and background.
pub fn look_scene(w: u32, h: u32) -> Scene {
    let look = Look {
        resolution: [w, h],
        ..Look::default()
    };
    assemble("stress", primitives::plane(1), &look).expect("the default look is valid")
}

/// Projects with the functional section's snapping parameters.
pub fn screen_of(scene: &Scene, f: &Functional) -> ScreenMesh {
    project(
        scene,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    )
}

/// A screen triangle from sub-pixel vertices, depths and normals, ordered so that area2 > 0;
/// `None` when it has zero area.
pub fn tri(v: [(i64, i64); 3], z: [f64; 3], n: [DVec3; 3], source: u32) -> Option<ScreenTri> {
    let a2 = (v[1].0 - v[0].0) as i128 * (v[2].1 - v[0].1) as i128
        - (v[2].0 - v[0].0) as i128 * (v[1].1 - v[0].1) as i128;
    if a2 == 0 {
        return None;
    }
    let mk = |i: usize| ScreenVertex {
        x: v[i].0,
        y: v[i].1,
        z: z[i],
        normal: n[i],
    };
    let (a, mut b, mut c) = (mk(0), mk(1), mk(2));
    if a2 < 0 {
        std::mem::swap(&mut b, &mut c);
    }
    Some(ScreenTri {
        v: [a, b, c],
        face_normal: DVec3::Z,
        source,
    })
}

/// A screen mesh of hand-built triangles.
pub fn mesh(w: u32, h: u32, sub_bits: u32, tris: Vec<ScreenTri>) -> ScreenMesh {
    let mut sm = ScreenMesh {
        width: w,
        height: h,
        subpixel_bits: sub_bits,
        tris,
        cull: Default::default(),
    };
    sm.cull.input = sm.tris.len() as u64;
    sm.cull.emitted = sm.tris.len() as u64;
    sm
}

/// A shading configuration.
pub fn cfg(method: Method, normalize: Normalize) -> ShadeConfig {
    ShadeConfig {
        method,
        normalize,
        classifier: ClassifierKind::Thesis,
    }
}

/// The three method configurations every image case runs: Phong exact, Gouraud, Phong+znorm.
pub fn image_cfgs() -> [ShadeConfig; 3] {
    [
        cfg(Method::Phong, Normalize::Exact),
        cfg(Method::Gouraud, Normalize::Exact),
        cfg(Method::Phong, Normalize::Znorm),
    ]
}

/// Saturations of a reference render by unit.
pub fn saturations(units: &[(&'static str, Counters)]) -> Vec<(&'static str, u64)> {
    units
        .iter()
        .filter(|(_, c)| c.saturations > 0)
        .map(|(n, c)| (*n, c.saturations))
        .collect()
}

/// Reference against ideal for one configuration.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// NMSE (None when the ideal image is black).
    pub nmse: Option<f64>,
    /// Saturating units and their counts.
    pub saturations: Vec<(&'static str, u64)>,
    /// Pixels written by the reference.
    pub writes: u64,
}

/// Renders with the reference and the exact counterpart (the ideal renderer; for Phong+znorm,
/// [`super::probe::ideal_znorm_with_fallbacks`]) and compares them.
pub fn compare(
    scene: &Scene,
    screen: &ScreenMesh,
    f: &Functional,
    c: &ShadeConfig,
) -> Result<Comparison, String> {
    let r = reference::render(scene, screen, f, c).map_err(|e| format!("reference: {e}"))?;
    let im = if c.normalize == Normalize::Znorm && c.method == Method::Phong {
        let dp = Datapath::new(f, scene.material.n);
        let fr = Frame::new(scene, f, &dp);
        super::probe::ideal_znorm_with_fallbacks(scene, screen, f.znorm.fallback_cos, fr.znorm_eps)
    } else {
        ideal::render(scene, screen, c)
            .map_err(|e| format!("ideal: {e}"))?
            .0
    };
    Ok(Comparison {
        nmse: nmse(&im, &r.image),
        saturations: saturations(&r.units),
        writes: r.stats.writes,
    })
}

/// Formats a float for the table.
pub fn g(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-3 && x.abs() < 1e4 {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}
