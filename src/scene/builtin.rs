//! Built-in named scenes, usable with no file; `teapot` is the default scene.

use super::file::{assemble, CameraSpec, Look, ProjectionSpec};
use super::primitives::{self, Primitive};
use super::{Mesh, Scene};
use glam::DVec3;

/// The scene run when none is named.
pub const DEFAULT_SCENE: &str = "teapot";
/// Default image side in pixels.
pub const DEFAULT_SIDE: u32 = 512;
/// The thesis's ambient intensity Ia.
pub const DEFAULT_IA: [f64; 3] = [0.0, 0.0, 0.0];
/// The thesis's light intensity Ii.
pub const DEFAULT_II: [f64; 3] = [238.0, 138.0, 32.0];
/// Default background: black, so that background pixels add nothing to NMSE's denominator.
pub const DEFAULT_BACKGROUND: [u8; 3] = [0, 0, 0];
/// Default direction towards the light in eye space, before normalisation: from the upper
/// left, in front, which puts the default teapot's highlight on its body.
pub const DEFAULT_LIGHT: [f64; 3] = [-0.5, 0.3, 1.0];
/// Angle between each vertex normal and H in the `highlight` scene.
pub const HIGHLIGHT_TILT_DEG: f64 = 25.0;

/// The unit default light direction (eye space).
pub fn default_light() -> DVec3 {
    let l = DVec3::from_array(DEFAULT_LIGHT);
    l / l.dot(l).sqrt()
}

/// Built-in scenes as (name, description).
pub const NAMES: &[(&str, &str)] = &[
    (
        "teapot",
        "the default: Utah teapot, level 8, thesis lighting, 3/4 view",
    ),
    ("teapot_hd", "the default teapot at 1920×1080"),
    ("teapot_fine", "the teapot at level 32 (small triangles)"),
    (
        "teapot_ortho",
        "the default teapot through an orthographic camera",
    ),
    ("sphere", "UV sphere, level 24"),
    (
        "sphere_fine",
        "icosphere, level 6: triangles of a few pixels each",
    ),
    ("icosphere", "icosphere, level 3"),
    ("torus", "torus, level 24"),
    ("cube", "faceted cube, 3/4 view"),
    (
        "plane",
        "one square of 2 triangles filling a 1024×1024 image (throughput)",
    ),
    (
        "highlight",
        "one triangle whose highlight lies inside it while its vertex N·H are equal and low",
    ),
];

fn primitive_scene(name: &str, p: Primitive, level: u32, look: &Look) -> Option<Scene> {
    assemble(name, p.generate(level), look).ok()
}

/// The `highlight` triangle: an equilateral triangle facing +z whose vertex normals lean
/// [`HIGHLIGHT_TILT_DEG`] away from the half vector H in three directions 120° apart, so that
/// the vertex N·H are equal while the interpolated normal at the centroid is H itself.
pub fn highlight_mesh(light: DVec3) -> Mesh {
    let h = light + DVec3::Z;
    let h = h / h.dot(h).sqrt();
    let a = DVec3::Y.cross(h);
    let a = a / a.dot(a).sqrt();
    let b = h.cross(a);
    let half_sqrt3 = 3f64.sqrt() / 2.0;
    // The three tilt directions sum to zero, so the normals average to a multiple of H.
    let dirs = [a, -0.5 * a + half_sqrt3 * b, -0.5 * a - half_sqrt3 * b];
    let t = HIGHLIGHT_TILT_DEG * (std::f64::consts::PI / 180.0);
    let (st, ct) = (libm::sin(t), libm::cos(t));
    let normals = dirs
        .iter()
        .map(|d| {
            let n = h * ct + *d * st;
            n / n.dot(n).sqrt()
        })
        .collect();
    let r = 0.95;
    let positions = vec![
        DVec3::new(0.0, r, 0.0),
        DVec3::new(-r * half_sqrt3, -0.5 * r, 0.0),
        DVec3::new(r * half_sqrt3, -0.5 * r, 0.0),
    ];
    Mesh {
        positions,
        normals: Some(normals),
        triangles: vec![[0, 1, 2]],
        smoothing: None,
    }
}

/// A camera on +z looking at the origin, so that eye space is world space shifted along z.
fn front_ortho(half_height: f64) -> CameraSpec {
    CameraSpec {
        eye: Some([0.0, 0.0, 4.0]),
        target: Some([0.0, 0.0, 0.0]),
        up: Some([0.0, 1.0, 0.0]),
        direction: None,
        projection: Some(ProjectionSpec::Orthographic {
            half_height: Some(half_height),
        }),
        near: Some(1.0),
        far: Some(7.0),
    }
}

/// Builds the built-in scene `name`, or `None` if there is no such scene.
pub fn build(name: &str) -> Option<Scene> {
    let look = Look::default();
    match name {
        "teapot" => primitive_scene(name, Primitive::Teapot, 8, &look),
        "teapot_hd" => {
            let look = Look {
                resolution: [1920, 1080],
                ..look
            };
            primitive_scene(name, Primitive::Teapot, 8, &look)
        }
        "teapot_fine" => primitive_scene(name, Primitive::Teapot, 32, &look),
        "teapot_ortho" => {
            let look = Look {
                camera: CameraSpec {
                    projection: Some(ProjectionSpec::Orthographic { half_height: None }),
                    ..CameraSpec::default()
                },
                ..look
            };
            primitive_scene(name, Primitive::Teapot, 8, &look)
        }
        "sphere" => primitive_scene(name, Primitive::UvSphere, 24, &look),
        "sphere_fine" => primitive_scene(name, Primitive::IcoSphere, 6, &look),
        "icosphere" => primitive_scene(name, Primitive::IcoSphere, 3, &look),
        "torus" => primitive_scene(name, Primitive::Torus, 24, &look),
        "cube" => primitive_scene(name, Primitive::Cube, 1, &look),
        "plane" => {
            let look = Look {
                camera: front_ortho(1.02),
                resolution: [1024, 1024],
                ..look
            };
            assemble(name, primitives::plane(1), &look).ok()
        }
        "highlight" => {
            let look = Look {
                camera: front_ortho(1.0),
                ..look
            };
            assemble(name, highlight_mesh(default_light()), &look).ok()
        }
        _ => None,
    }
}
