//! Scenes: meshes, loaders, procedural objects, scene files, the camera and screen-space setup.
//!
//! A [`Scene`] is fully resolved: its mesh is in world space with unit vertex normals, and every
//! parameter has its value. [`screen::project`] turns it into snapped screen-space triangles,
//! which every renderer (ideal, reference, device) consumes.

pub mod builtin;
pub mod export;
pub mod file;
pub mod load;
pub mod mesh;
pub mod normals;
pub mod obj;
pub mod ply;
pub mod polygon;
pub mod primitives;
pub mod screen;
pub mod tds;
pub mod teapot;

pub use mesh::Mesh;

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// `v` scaled to unit length (IEEE `sqrt`: the same bits on every machine), or zero for a
/// zero or non-finite `v`.
pub(crate) fn unit(v: DVec3) -> DVec3 {
    let l2 = v.dot(v);
    if l2 > 0.0 && l2.is_finite() {
        v / l2.sqrt()
    } else {
        DVec3::ZERO
    }
}

/// How the specular term is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SpecularModel {
    /// Blinn: (N·H)^n with H = (L+V)/|L+V|.
    #[default]
    Blinn,
    /// Phong: (V·R)^n with R = 2(N·L)N − L.
    Phong,
}

/// Surface material of the lighting model of SPEC §2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Ambient coefficient in [0,1].
    pub ka: f64,
    /// Diffuse coefficient in [0,1].
    pub kd: f64,
    /// Specular coefficient in [0,1].
    pub ks: f64,
    /// Specular exponent, an integer ≥ 1.
    pub n: u32,
    /// Blinn or Phong specular.
    #[serde(default)]
    pub specular: SpecularModel,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            ka: 1.0,
            kd: 1.0,
            ks: 1.0,
            n: 100,
            specular: SpecularModel::Blinn,
        }
    }
}

/// Which axis of world space is up: the convention of the format a model came from (3DS and
/// 3D Studio's heirs are z-up; OBJ and PLY are usually y-up, as are shadesim's primitives).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// +y is up; the front view looks along −z.
    #[default]
    Y,
    /// +z is up; the front view looks along +y (from −y), as in 3ds Max.
    Z,
}

impl UpAxis {
    /// The unit up vector.
    pub fn vector(self) -> DVec3 {
        match self {
            UpAxis::Y => DVec3::Y,
            UpAxis::Z => DVec3::Z,
        }
    }

    /// Maps a direction given in the y-up convention to this convention: the identity for y-up,
    /// and the proper rotation (x, y, z) → (x, −z, y) for z-up, which takes y-up's front (+z)
    /// to z-up's front (−y) and y-up's up to +z.
    pub fn from_y_up(self, v: DVec3) -> DVec3 {
        match self {
            UpAxis::Y => v,
            UpAxis::Z => DVec3::new(v.x, -v.z, v.y),
        }
    }
}

/// Camera projection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Projection {
    /// Orthographic: `half_height` world units from the view centre to the top edge.
    Orthographic { half_height: f64 },
    /// Perspective with a vertical field of view in degrees.
    Perspective { fov_y_deg: f64 },
}

/// A look-at camera. Eye space is right-handed with the viewer looking down −z, so the
/// direction to the viewer is V = (0,0,1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position in world space.
    pub eye: DVec3,
    /// Point looked at.
    pub target: DVec3,
    /// Up direction (need not be orthogonal to the view direction): the model's up in world
    /// space (+y, or +z for a z-up model such as a 3DS file) unless the scene gave another.
    pub up: DVec3,
    /// Near clipping distance (> 0).
    pub near: f64,
    /// Far clipping distance (> near).
    pub far: f64,
    /// Projection.
    pub projection: Projection,
}

/// A fully resolved scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Name, for reports (a built-in name or the file stem).
    pub name: String,
    /// The object in world space; `normals` is always `Some` and unit length (or zero where
    /// no normal could be formed, which the renderers treat as "unlit").
    pub mesh: Mesh,
    /// The camera.
    pub camera: Camera,
    /// Unit direction towards the light, in eye space (a directional light).
    pub light_dir: DVec3,
    /// Material.
    pub material: Material,
    /// Ambient intensity Ia, RGB in 0..255.
    pub ia: [f64; 3],
    /// Light intensity Ii, RGB in 0..255.
    pub ii: [f64; 3],
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Background colour.
    pub background: [u8; 3],
}
