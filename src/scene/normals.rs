//! Vertex normals: computed from faces (angle- or area-weighted, with smoothing groups or a
//! crease angle) and repair of normals read from files.
//!
//! Only IEEE arithmetic, `sqrt` and the `libm` crate are used, so results are the same on every
//! platform. Zero-area faces contribute nothing, and a normal that cannot be formed is zero,
//! never NaN.

use std::collections::HashMap;

use glam::DVec3;

use super::load::usable_normal;
use super::mesh::Mesh;

/// How face normals are weighted when summed at a vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalWeighting {
    /// By the face's interior angle at the vertex (independent of how faces are subdivided).
    Angle,
    /// By the face's area (large faces dominate).
    Area,
}

/// Per-face data: unit normal (zero if the face has no area) and each corner's weight.
struct Faces {
    normal: Vec<DVec3>,
    weight: Vec<[f64; 3]>,
}

fn unit_or_zero(v: DVec3) -> DVec3 {
    if usable_normal(v) {
        let u = v / v.length();
        if u.is_finite() && (u.length_squared() - 1.0).abs() < 1e-12 {
            return u;
        }
        // Components below ~1e-154 have subnormal squares, so `length` lost bits and `u` is
        // not unit (found by fuzzing). Scaling by the largest component first is exact; it is
        // only taken here, so every ordinary normal keeps its bits.
        let s = v / v.abs().max_element();
        let u = s / s.length();
        if u.is_finite() && (u.length_squared() - 1.0).abs() < 1e-12 {
            return u;
        }
    }
    DVec3::ZERO
}

fn face_data(mesh: &Mesh, weighting: NormalWeighting) -> Faces {
    let n = mesh.positions.len();
    let mut normal = Vec::with_capacity(mesh.triangles.len());
    let mut weight = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        if t.iter().any(|&i| i as usize >= n) {
            normal.push(DVec3::ZERO);
            weight.push([0.0; 3]);
            continue;
        }
        let p = t.map(|i| mesh.positions[i as usize]);
        let cross = (p[1] - p[0]).cross(p[2] - p[0]);
        let len = cross.length();
        let u = unit_or_zero(cross);
        if u == DVec3::ZERO {
            normal.push(DVec3::ZERO);
            weight.push([0.0; 3]);
            continue;
        }
        let w = match weighting {
            NormalWeighting::Area => [len; 3],
            NormalWeighting::Angle => {
                let mut w = [0.0; 3];
                for (k, wk) in w.iter_mut().enumerate() {
                    let e1 = p[(k + 1) % 3] - p[k];
                    let e2 = p[(k + 2) % 3] - p[k];
                    *wk = libm::atan2(e1.cross(e2).length(), e1.dot(e2));
                }
                w
            }
        };
        normal.push(u);
        weight.push(if w.iter().all(|x| x.is_finite()) {
            w
        } else {
            [0.0; 3]
        });
    }
    Faces { normal, weight }
}

/// Vertices at exactly the same position (files duplicate them at texture seams) form one
/// class, so faces on both sides of a seam are neighbours. Returns each vertex's class and
/// the number of classes.
fn position_classes(mesh: &Mesh) -> (Vec<u32>, usize) {
    let mut ids: HashMap<[u64; 3], u32> = HashMap::with_capacity(mesh.positions.len());
    let class = mesh
        .positions
        .iter()
        .map(|p| {
            // Adding 0.0 turns -0.0 into +0.0, so both spellings of zero are one position.
            let key = (*p + DVec3::ZERO).to_array().map(f64::to_bits);
            let next = ids.len() as u32;
            *ids.entry(key).or_insert(next)
        })
        .collect();
    (class, ids.len())
}

/// For each position class, the (triangle, corner) pairs that use it, in triangle order.
fn incidence(mesh: &Mesh, class: &[u32], n_class: usize) -> (Vec<usize>, Vec<(u32, u8)>) {
    let n = mesh.positions.len();
    let mut start = vec![0usize; n_class + 1];
    for t in &mesh.triangles {
        for &i in t {
            if (i as usize) < n {
                start[class[i as usize] as usize + 1] += 1;
            }
        }
    }
    for i in 0..n_class {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut list = vec![(0u32, 0u8); start[n_class]];
    for (ti, t) in mesh.triangles.iter().enumerate() {
        for (k, &i) in t.iter().enumerate() {
            if (i as usize) < n {
                let c = class[i as usize] as usize;
                list[fill[c]] = (ti as u32, k as u8);
                fill[c] += 1;
            }
        }
    }
    (start, list)
}

/// Returns a mesh whose `normals` is Some and unit (zero only where no normal can be formed),
/// splitting vertices where smoothing groups differ or the dihedral angle exceeds crease_deg.
///
/// With `smoothing` present, two faces share a vertex normal only if their group masks
/// intersect, and group 0 is faceted; otherwise faces within `crease_deg` of each other do.
/// Vertices at the same position are treated as one (seams do not crease). File normals in
/// `mesh` are ignored. Triangles with out-of-range indices are dropped.
pub fn compute_normals(mesh: &Mesh, weighting: NormalWeighting, crease_deg: f64) -> Mesh {
    let faces = face_data(mesh, weighting);
    let (class, n_class) = position_classes(mesh);
    let (start, list) = incidence(mesh, &class, n_class);
    let groups = mesh
        .smoothing
        .as_ref()
        .filter(|s| s.len() == mesh.triangles.len());
    // NaN counts as "no crease": smooth everything rather than split everything.
    let all_smooth = crease_deg >= 180.0 || crease_deg.is_nan();
    let cos_crease =
        libm::cos(crease_deg.clamp(0.0, 180.0) * (std::f64::consts::PI / 180.0)) - 1e-12;

    // The normal of each triangle corner.
    let mut corner = vec![[DVec3::ZERO; 3]; mesh.triangles.len()];
    let mut by_mask: HashMap<u32, DVec3> = HashMap::new();
    let mut by_normal: HashMap<[u64; 3], DVec3> = HashMap::new();
    for v in 0..n_class {
        let inc = &list[start[v]..start[v + 1]];
        let sum_where = |keep: &dyn Fn(usize) -> bool| -> DVec3 {
            let mut s = DVec3::ZERO;
            for &(g, k) in inc {
                let g = g as usize;
                if faces.normal[g] != DVec3::ZERO && keep(g) {
                    s += faces.normal[g] * faces.weight[g][k as usize];
                }
            }
            unit_or_zero(s)
        };
        by_mask.clear();
        by_normal.clear();
        let mut all: Option<DVec3> = None;
        for &(t, k) in inc {
            let t = t as usize;
            let n = match groups {
                Some(s) => {
                    let m = s[t];
                    if m == 0 {
                        faces.normal[t]
                    } else {
                        *by_mask
                            .entry(m)
                            .or_insert_with(|| sum_where(&|g| s[g] & m != 0))
                    }
                }
                None => {
                    let f = faces.normal[t];
                    if all_smooth || f == DVec3::ZERO {
                        *all.get_or_insert_with(|| sum_where(&|_| true))
                    } else {
                        // Faces with bitwise-equal normals get equal sums; caching them keeps
                        // stacks of coincident faces linear instead of quadratic.
                        *by_normal
                            .entry(f.to_array().map(f64::to_bits))
                            .or_insert_with(|| sum_where(&|g| f.dot(faces.normal[g]) >= cos_crease))
                    }
                }
            };
            corner[t][k as usize] = n;
        }
    }

    // One output vertex per distinct (input vertex, normal).
    let n = mesh.positions.len();
    let mut map: HashMap<(u32, [u64; 3]), u32> = HashMap::new();
    let mut out = Mesh {
        positions: Vec::with_capacity(n),
        normals: Some(Vec::with_capacity(n)),
        triangles: Vec::with_capacity(mesh.triangles.len()),
        smoothing: groups.map(|_| Vec::with_capacity(mesh.triangles.len())),
    };
    let mut normals = Vec::with_capacity(n);
    for (ti, t) in mesh.triangles.iter().enumerate() {
        if t.iter().any(|&i| i as usize >= n) {
            continue;
        }
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let nv = corner[ti][k];
            let key = (t[k], nv.to_array().map(f64::to_bits));
            let next = out.positions.len() as u32;
            tri[k] = *map.entry(key).or_insert_with(|| {
                out.positions.push(mesh.positions[t[k] as usize]);
                normals.push(nv);
                next
            });
        }
        out.triangles.push(tri);
        if let (Some(o), Some(s)) = (&mut out.smoothing, groups) {
            o.push(s[ti]);
        }
    }
    out.normals = Some(normals);
    out
}

/// Normalises file normals in place; zero / non-finite ones are replaced by the computed normal.
///
/// The replacement is the angle-weighted average of the faces around the vertex (vertices are
/// not split here, so smoothing groups cannot be honoured). Missing or wrongly sized normals
/// are computed for every vertex.
pub fn sanitize_normals(mesh: &mut Mesh) {
    let n = mesh.positions.len();
    let mut normals = match mesh.normals.take() {
        Some(v) if v.len() == n => v,
        _ => vec![DVec3::ZERO; n],
    };
    let mut computed: Option<Vec<DVec3>> = None;
    for (i, nrm) in normals.iter_mut().enumerate() {
        let u = unit_or_zero(*nrm);
        *nrm = if u != DVec3::ZERO {
            u
        } else {
            computed.get_or_insert_with(|| smooth_vertex_normals(mesh))[i]
        };
    }
    mesh.normals = Some(normals);
}

/// Flips every vertex normal that points away from the front side of the faces using that
/// vertex (the side their counter-clockwise winding faces), and returns how many were flipped.
///
/// The front side at a vertex is the angle-weighted sum of the unit normals of the faces that
/// use that very vertex (not merely its position, so normals split at a crease are judged by
/// their own faces). A vertex whose faces cancel out, or that no face uses, is left alone, as
/// is a zero normal. Exporters write normals and winding from separate data, and a normal
/// against the winding would light a visible face as if from behind: black.
pub fn orient_normals_to_winding(mesh: &mut Mesh) -> usize {
    let faces = face_data(mesh, NormalWeighting::Angle);
    let n = mesh.positions.len();
    let Some(normals) = mesh.normals.as_mut() else {
        return 0;
    };
    let mut front = vec![DVec3::ZERO; n];
    for (ti, t) in mesh.triangles.iter().enumerate() {
        for (k, &i) in t.iter().enumerate() {
            if (i as usize) < n {
                front[i as usize] += faces.normal[ti] * faces.weight[ti][k];
            }
        }
    }
    let mut flipped = 0;
    for (nrm, f) in normals.iter_mut().zip(&front) {
        if nrm.dot(*f) < 0.0 {
            *nrm = -*nrm;
            flipped += 1;
        }
    }
    flipped
}

/// Angle-weighted normal per vertex over all faces using its position, without splitting.
fn smooth_vertex_normals(mesh: &Mesh) -> Vec<DVec3> {
    let faces = face_data(mesh, NormalWeighting::Angle);
    let (class, n_class) = position_classes(mesh);
    let n = mesh.positions.len();
    let mut sum = vec![DVec3::ZERO; n_class];
    for (ti, t) in mesh.triangles.iter().enumerate() {
        for (k, &i) in t.iter().enumerate() {
            if (i as usize) < n {
                sum[class[i as usize] as usize] += faces.normal[ti] * faces.weight[ti][k];
            }
        }
    }
    class
        .iter()
        .map(|&c| unit_or_zero(sum[c as usize]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube with 8 shared corners and 12 triangles, counter-clockwise from outside.
    pub(crate) fn cube(groups: Option<[u32; 6]>) -> Mesh {
        let positions = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let quads: [[u32; 4]; 6] = [
            [0, 2, 3, 1], // z = 0, normal -z
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let mut triangles = Vec::new();
        let mut smoothing = Vec::new();
        for (f, q) in quads.iter().enumerate() {
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
            if let Some(g) = groups {
                smoothing.extend([g[f], g[f]]);
            }
        }
        Mesh {
            positions,
            normals: None,
            triangles,
            smoothing: groups.map(|_| smoothing),
        }
    }

    fn corner_normals(m: &Mesh, p: DVec3) -> Vec<DVec3> {
        let nrm = m.normals.as_ref().expect("normals computed");
        let mut v: Vec<DVec3> = m
            .positions
            .iter()
            .zip(nrm)
            .filter(|(q, _)| **q == p)
            .map(|(_, n)| *n)
            .collect();
        v.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).expect("finite"));
        v
    }

    #[test]
    fn tiny_face_normals_are_unit() {
        // A face whose cross product has components near 1e-160: their squares are
        // subnormal (the fuzzer's input had a vertex at 1e166 beside ordinary ones).
        let v = DVec3::new(3e-160, -4e-161, 1e-170);
        let u = unit_or_zero(v);
        assert!((u.length() - 1.0).abs() < 1e-12, "{u:?}");
        assert!(
            u.x > 0.991 && u.x < 0.992 && u.y < -0.132 && u.y > -0.133,
            "{u:?}"
        );
        assert_eq!(
            unit_or_zero(DVec3::new(0.0, 3.0, 4.0)),
            DVec3::new(0.0, 0.6, 0.8)
        );
    }

    #[test]
    fn smoothing_groups_split_cube_corners_into_three_normals() {
        let m = compute_normals(
            &cube(Some([1, 2, 4, 8, 16, 32])),
            NormalWeighting::Angle,
            180.0,
        );
        m.validate().expect("valid");
        assert_eq!(m.positions.len(), 24);
        let c = corner_normals(&m, DVec3::ZERO);
        assert_eq!(c, vec![DVec3::NEG_X, DVec3::NEG_Y, DVec3::NEG_Z]);
        // Every normal is one of the six axis directions.
        for n in m.normals.as_ref().expect("normals") {
            assert!(
                (n.length() - 1.0).abs() < 1e-12 && n.abs().max_element() == 1.0,
                "{n:?}"
            );
        }
    }

    #[test]
    fn shared_group_smooths_and_group_zero_is_faceted() {
        let m = compute_normals(&cube(Some([1; 6])), NormalWeighting::Angle, 0.0);
        assert_eq!(m.positions.len(), 8);
        let c = corner_normals(&m, DVec3::ZERO);
        let d = -DVec3::ONE / 3f64.sqrt();
        assert_eq!(c.len(), 1);
        assert!((c[0] - d).length() < 1e-12, "{:?}", c[0]);
        let f = compute_normals(&cube(Some([0; 6])), NormalWeighting::Area, 180.0);
        assert_eq!(f.positions.len(), 24);
    }

    #[test]
    fn crease_angle_splits_without_groups() {
        let sharp = compute_normals(&cube(None), NormalWeighting::Angle, 30.0);
        assert_eq!(sharp.positions.len(), 24);
        assert_eq!(
            corner_normals(&sharp, DVec3::ONE),
            vec![DVec3::Z, DVec3::Y, DVec3::X]
        );
        let smooth = compute_normals(&cube(None), NormalWeighting::Angle, 180.0);
        assert_eq!(smooth.positions.len(), 8);
        // Area weighting is lopsided at a cube corner (two triangles on some faces meet
        // there, one on others) while angle weighting is symmetric.
        let a = corner_normals(
            &compute_normals(&cube(None), NormalWeighting::Area, 180.0),
            DVec3::X,
        );
        let sym = DVec3::new(1.0, -1.0, -1.0) / 3f64.sqrt();
        assert!((a[0] - sym).length() > 1e-3, "{:?}", a[0]);
    }

    #[test]
    fn degenerate_faces_give_zero_not_nan() {
        let m = Mesh {
            positions: vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0, DVec3::Y],
            normals: None,
            triangles: vec![[0, 1, 2], [0, 1, 3]],
            smoothing: None,
        };
        let out = compute_normals(&m, NormalWeighting::Angle, 45.0);
        let nrm = out.normals.as_ref().expect("normals");
        assert!(nrm.iter().all(|n| n.is_finite()));
        // Vertex 2 is only in the collinear face: no normal can be formed.
        let i2 = out
            .positions
            .iter()
            .position(|p| *p == DVec3::X * 2.0)
            .expect("kept");
        assert_eq!(nrm[i2], DVec3::ZERO);
        // Vertex 0's corner of the degenerate face borrows the usable face's normal.
        assert!(nrm.iter().filter(|n| **n == DVec3::Z).count() >= 3);
    }

    #[test]
    fn sanitize_repairs_bad_normals_only() {
        let mut m = cube(None);
        let mut n: Vec<DVec3> = vec![DVec3::new(0.0, 0.0, 2.0); 8];
        n[0] = DVec3::ZERO;
        n[1] = DVec3::new(f64::NAN, 0.0, 0.0);
        m.normals = Some(n);
        sanitize_normals(&mut m);
        let n = m.normals.as_ref().expect("normals");
        assert_eq!(n[7], DVec3::Z);
        let d = -DVec3::ONE / 3f64.sqrt();
        assert!((n[0] - d).length() < 1e-12, "{:?}", n[0]);
        assert!((n[1].length() - 1.0).abs() < 1e-12);
    }
}
