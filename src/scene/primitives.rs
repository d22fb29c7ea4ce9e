//! Procedural objects with a tessellation knob and analytic unit normals.
//!
//! All objects are y-up, centred near the origin, outward normals, triangles counter-clockwise
//! seen from outside. Angles go through the pure-Rust `libm` crate, so meshes are bit-identical
//! on every machine. Each generator clamps its level into [`Primitive::level_range`]; scene
//! files reject out-of-range levels instead.

use super::teapot;
use super::unit;
use super::Mesh;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::f64::consts::PI;

/// A procedural object kind, as named in scene files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Primitive {
    /// The Utah teapot (64·level² triangles).
    Teapot,
    /// A UV sphere of radius 1 (4·level·(level−1) triangles).
    UvSphere,
    /// An icosphere of radius 1 (20·4^level triangles).
    IcoSphere,
    /// A torus about the y axis, radii 1 and 0.4 (4·level² triangles).
    Torus,
    /// The square [−1,1]² at z = 0 facing +z (2·level² triangles).
    Plane,
    /// The faceted cube [−1,1]³ (12·level² triangles).
    Cube,
}

impl Primitive {
    /// Every primitive, in documentation order.
    pub const ALL: [Primitive; 6] = [
        Primitive::Teapot,
        Primitive::UvSphere,
        Primitive::IcoSphere,
        Primitive::Torus,
        Primitive::Plane,
        Primitive::Cube,
    ];

    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            Primitive::Teapot => "teapot",
            Primitive::UvSphere => "uv_sphere",
            Primitive::IcoSphere => "ico_sphere",
            Primitive::Torus => "torus",
            Primitive::Plane => "plane",
            Primitive::Cube => "cube",
        }
    }

    /// The level used when a scene file gives none.
    pub fn default_level(self) -> u32 {
        match self {
            Primitive::Teapot => teapot::DEFAULT_LEVEL,
            Primitive::UvSphere => 16,
            Primitive::IcoSphere => 3,
            Primitive::Torus => 16,
            Primitive::Plane => 1,
            Primitive::Cube => 1,
        }
    }

    /// Accepted levels (inclusive); the upper ends keep meshes near 4 M triangles or fewer.
    pub fn level_range(self) -> (u32, u32) {
        match self {
            Primitive::Teapot => (1, teapot::MAX_LEVEL),
            Primitive::UvSphere => (2, 1024),
            Primitive::IcoSphere => (0, 8),
            Primitive::Torus => (3, 1024),
            Primitive::Plane => (1, 1024),
            Primitive::Cube => (1, 512),
        }
    }

    /// Number of triangles at `level` (after clamping), without building the mesh.
    pub fn triangle_count(self, level: u32) -> u64 {
        let (lo, hi) = self.level_range();
        let l = u64::from(level.clamp(lo, hi));
        match self {
            Primitive::Teapot => 64 * l * l,
            Primitive::UvSphere => 4 * l * (l - 1),
            Primitive::IcoSphere => 20 * 4u64.pow(l as u32),
            Primitive::Torus => 4 * l * l,
            Primitive::Plane => 2 * l * l,
            Primitive::Cube => 12 * l * l,
        }
    }

    /// Builds the mesh at `level` (clamped into [`Primitive::level_range`]).
    pub fn generate(self, level: u32) -> Mesh {
        match self {
            Primitive::Teapot => teapot::teapot(level),
            Primitive::UvSphere => uv_sphere(level),
            Primitive::IcoSphere => ico_sphere(level),
            Primitive::Torus => torus(level),
            Primitive::Plane => plane(level),
            Primitive::Cube => cube(level),
        }
    }
}

fn clamp_level(p: Primitive, level: u32) -> u32 {
    let (lo, hi) = p.level_range();
    level.clamp(lo, hi)
}

/// The Utah teapot at `level` (see [`teapot::teapot`]).
pub fn teapot(level: u32) -> Mesh {
    teapot::teapot(level)
}

/// A UV sphere of radius 1 about the y axis: `level` stacks (≥ 2), 2·level slices, single
/// pole vertices (no zero-area triangles), 4·level·(level−1) triangles.
pub fn uv_sphere(level: u32) -> Mesh {
    let stacks = clamp_level(Primitive::UvSphere, level) as usize;
    let slices = 2 * stacks;
    let mut positions = vec![DVec3::Y];
    for i in 1..stacks {
        let theta = PI * i as f64 / stacks as f64;
        let (st, ct) = (libm::sin(theta), libm::cos(theta));
        for j in 0..slices {
            let phi = 2.0 * PI * j as f64 / slices as f64;
            positions.push(DVec3::new(st * libm::sin(phi), ct, st * libm::cos(phi)));
        }
    }
    positions.push(DVec3::NEG_Y);
    let south = (positions.len() - 1) as u32;
    // The seam wraps by index, so its vertices are shared exactly and the sphere is closed.
    let ring = |i: usize, j: usize| (1 + (i - 1) * slices + j % slices) as u32;
    let mut triangles = Vec::with_capacity(2 * slices * (stacks - 1));
    for j in 0..slices {
        triangles.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..stacks - 1 {
        for j in 0..slices {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i + 1, j),
                ring(i + 1, j + 1),
                ring(i, j + 1),
            );
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    for j in 0..slices {
        triangles.push([ring(stacks - 1, j), south, ring(stacks - 1, j + 1)]);
    }
    let normals = positions.iter().map(|p| unit(*p)).collect();
    Mesh {
        positions,
        normals: Some(normals),
        triangles,
        smoothing: None,
    }
}

/// An icosphere of radius 1: the icosahedron subdivided `level` times (0..=8) by edge
/// midpoints pushed onto the sphere, 20·4^level triangles.
pub fn ico_sphere(level: u32) -> Mesh {
    let level = clamp_level(Primitive::IcoSphere, level);
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let raw = [
        [-1.0, g, 0.0],
        [1.0, g, 0.0],
        [-1.0, -g, 0.0],
        [1.0, -g, 0.0],
        [0.0, -1.0, g],
        [0.0, 1.0, g],
        [0.0, -1.0, -g],
        [0.0, 1.0, -g],
        [g, 0.0, -1.0],
        [g, 0.0, 1.0],
        [-g, 0.0, -1.0],
        [-g, 0.0, 1.0],
    ];
    let mut positions: Vec<DVec3> = raw.iter().map(|p| unit(DVec3::from_array(*p))).collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3 / 2);
        let mut next = Vec::with_capacity(triangles.len() * 4);
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<DVec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let p = unit(positions[key.0 as usize] + positions[key.1 as usize]);
                positions.push(p);
                (positions.len() - 1) as u32
            })
        };
        for &[a, b, c] in &triangles {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let normals = positions.clone();
    Mesh {
        positions,
        normals: Some(normals),
        triangles,
        smoothing: None,
    }
}

/// A torus about the y axis (major radius 1, minor 0.4): 2·level segments around the axis,
/// level (≥ 3) around the tube, 4·level² triangles.
pub fn torus(level: u32) -> Mesh {
    let minor = clamp_level(Primitive::Torus, level) as usize;
    let major = 2 * minor;
    let (big_r, small_r) = (1.0, 0.4);
    let mut positions = Vec::with_capacity(major * minor);
    let mut normals = Vec::with_capacity(major * minor);
    for i in 0..major {
        let u = 2.0 * PI * i as f64 / major as f64;
        let (su, cu) = (libm::sin(u), libm::cos(u));
        for j in 0..minor {
            let v = 2.0 * PI * j as f64 / minor as f64;
            let (sv, cv) = (libm::sin(v), libm::cos(v));
            let rr = big_r + small_r * cv;
            positions.push(DVec3::new(rr * su, small_r * sv, rr * cu));
            normals.push(unit(DVec3::new(cv * su, sv, cv * cu)));
        }
    }
    let idx = |i: usize, j: usize| ((i % major) * minor + j % minor) as u32;
    let mut triangles = Vec::with_capacity(2 * major * minor);
    for i in 0..major {
        for j in 0..minor {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Mesh {
        positions,
        normals: Some(normals),
        triangles,
        smoothing: None,
    }
}

/// Grid coordinate −1 + 2·i/l, exact at both ends.
fn grid(i: usize, l: usize) -> f64 {
    (2 * i) as f64 / l as f64 - 1.0
}

/// Appends an l×l grid over the square face `n + s·t + r·b`, s, r ∈ [−1, 1], with b = n × t
/// so that the triangles are counter-clockwise seen from the side `n` points to.
fn push_face(m: &mut Mesh, n: DVec3, t: DVec3, offset: DVec3, l: usize) {
    let b = n.cross(t);
    let base = m.positions.len() as u32;
    for i in 0..=l {
        for j in 0..=l {
            m.positions.push(offset + t * grid(j, l) + b * grid(i, l));
            if let Some(ns) = m.normals.as_mut() {
                ns.push(n);
            }
        }
    }
    let idx = |i: usize, j: usize| base + (i * (l + 1) + j) as u32;
    for i in 0..l {
        for j in 0..l {
            let (a, bb, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j));
            m.triangles.push([a, bb, c]);
            m.triangles.push([a, c, d]);
        }
    }
}

/// The square [−1,1]² at z = 0 facing +z, as level×level quads (2·level² triangles).
pub fn plane(level: u32) -> Mesh {
    let l = clamp_level(Primitive::Plane, level) as usize;
    let mut m = Mesh {
        normals: Some(Vec::new()),
        ..Mesh::default()
    };
    push_face(&mut m, DVec3::Z, DVec3::X, DVec3::ZERO, l);
    m
}

/// The faceted cube [−1,1]³: each face level×level quads with its own vertices and the face
/// normal (24 vertices, 12 triangles at level 1).
pub fn cube(level: u32) -> Mesh {
    let l = clamp_level(Primitive::Cube, level) as usize;
    let mut m = Mesh {
        normals: Some(Vec::new()),
        ..Mesh::default()
    };
    let faces = [
        (DVec3::X, DVec3::NEG_Z),
        (DVec3::NEG_X, DVec3::Z),
        (DVec3::Y, DVec3::X),
        (DVec3::NEG_Y, DVec3::X),
        (DVec3::Z, DVec3::X),
        (DVec3::NEG_Z, DVec3::NEG_X),
    ];
    for (n, t) in faces {
        push_face(&mut m, n, t, n, l);
    }
    m
}

/// Counts triangles whose three positions span exactly zero area (e.g. at the teapot's poles).
pub fn zero_area_triangles(mesh: &Mesh) -> usize {
    mesh.triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            (b - a).cross(c - a) == DVec3::ZERO
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_closed_outward(m: &Mesh, name: &str) {
        assert!(m.validate().is_ok(), "{name}");
        let n = m.normals.as_ref().expect("normals");
        for (t, tri) in m.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| m.positions[i as usize]);
            let f = (b - a).cross(c - a);
            assert!(f.length() > 0.0, "{name}: triangle {t} has zero area");
            let vn = n[tri[0] as usize] + n[tri[1] as usize] + n[tri[2] as usize];
            assert!(
                f.dot(vn) > 0.0,
                "{name}: triangle {t} winds against its normals"
            );
        }
        for (i, v) in n.iter().enumerate() {
            assert!(
                (v.length() - 1.0).abs() < 1e-12,
                "{name}: normal {i} is not unit"
            );
        }
    }

    #[test]
    fn primitives_wind_ccw_with_unit_normals_and_counts() {
        for p in Primitive::ALL {
            if p == Primitive::Teapot {
                continue;
            }
            for level in [p.level_range().0, p.default_level(), 5] {
                let m = p.generate(level);
                assert_eq!(
                    m.triangles.len() as u64,
                    p.triangle_count(level),
                    "{p:?} {level}"
                );
                check_closed_outward(&m, p.name());
            }
        }
    }

    #[test]
    fn sphere_normals_point_away_from_centre() {
        for m in [uv_sphere(7), ico_sphere(2)] {
            for t in &m.triangles {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
            }
        }
        assert_eq!(cube(1).positions.len(), 24);
        assert_eq!(plane(1).triangles.len(), 2);
    }
}
