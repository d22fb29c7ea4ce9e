//! What a render counted: triangles per class and culled, fragments, skipped work, roots.

use serde::Serialize;

/// Triangle counts of one render.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct TriangleCounts {
    /// Triangles in the mesh.
    pub input: u64,
    /// Culled as back faces.
    pub culled_backface: u64,
    /// Culled as off-screen.
    pub culled_offscreen: u64,
    /// Culled as zero-area after snapping.
    pub culled_zero_area: u64,
    /// Triangles produced by clipping (near/far/guard band).
    pub clipped: u64,
    /// Shaded flat.
    pub shaded_flat: u64,
    /// Shaded Gouraud.
    pub shaded_gouraud: u64,
    /// Shaded Phong.
    pub shaded_phong: u64,
}

/// Work counted by a renderer.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RenderStats {
    /// Triangle counts.
    pub triangles: TriangleCounts,
    /// Fragments shaded (covered pixels of shaded triangles, before the depth test).
    pub pixels: u64,
    /// Fragments that passed the depth test and were written.
    pub writes: u64,
    /// Fragments per class.
    pub pixels_flat: u64,
    /// See `pixels_flat`.
    pub pixels_gouraud: u64,
    /// See `pixels_flat`.
    pub pixels_phong: u64,
    /// Lit fragments whose pow unit was skipped (contribution provably zero).
    pub specular_skipped: u64,
    /// Triangles the classifier kept off the Phong path.
    pub phong_skipped_triangles: u64,
    /// Flat triangles whose colour interpolators were skipped.
    pub interp_skipped_triangles: u64,
    /// Square roots and reciprocal square roots issued.
    pub roots: u64,
    /// z-recurrence spans by outcome.
    pub znorm_spans_recurrence: u64,
    /// See `znorm_spans_recurrence`.
    pub znorm_spans_ends_only: u64,
    /// See `znorm_spans_recurrence`.
    pub znorm_spans_antiparallel: u64,
    /// See `znorm_spans_recurrence`.
    pub znorm_spans_depth_limit: u64,
    /// Sum of the recurrence levels over recurrence spans.
    pub znorm_levels: u64,
    /// Saturations in all units (interpolation included).
    pub saturations: u64,
}

impl RenderStats {
    /// Square roots (and rsqrt) per shaded Phong fragment.
    pub fn roots_per_phong_pixel(&self) -> f64 {
        if self.pixels_phong == 0 {
            0.0
        } else {
            self.roots as f64 / self.pixels_phong as f64
        }
    }
}
