//! The triangle mesh every loader and procedural generator produces.

use glam::DVec3;

/// An indexed triangle mesh in object (or world) space.
///
/// Invariants (checked by [`Mesh::validate`]): every index is in range, every coordinate is
/// finite, `normals` (when present) has one entry per position, `smoothing` (when present) one
/// entry per triangle. Triangles are counter-clockwise when seen from their front side.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Per-vertex normals (same indexing as `positions`), if the file or generator gave them.
    pub normals: Option<Vec<DVec3>>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Per-triangle 3DS smoothing-group bit masks (0 = no group: faceted).
    pub smoothing: Option<Vec<u32>>,
}

impl Mesh {
    /// Checks the invariants above; the error says what is wrong in one sentence.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.triangles.is_empty() {
            return Err("it has no triangles".into());
        }
        if let Some((i, p)) = self
            .positions
            .iter()
            .enumerate()
            .find(|(_, p)| !p.is_finite())
        {
            return Err(format!("vertex {i} has a non-finite coordinate {p:?}"));
        }
        if let Some((t, tri)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(format!(
                "triangle {t} refers to vertex {tri:?} but there are only {n} vertices"
            ));
        }
        if let Some(nrm) = &self.normals {
            if nrm.len() != n {
                return Err(format!("it has {} normals for {n} vertices", nrm.len()));
            }
            if let Some(i) = nrm.iter().position(|v| !v.is_finite()) {
                return Err(format!("normal {i} is not finite"));
            }
        }
        if let Some(s) = &self.smoothing {
            if s.len() != self.triangles.len() {
                return Err(format!(
                    "it has {} smoothing groups for {} triangles",
                    s.len(),
                    self.triangles.len()
                ));
            }
        }
        Ok(())
    }

    /// Axis-aligned bounding box (min, max) of the positions.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for p in &self.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo, hi)
    }
}
