//! The lighting model in f64: the ideal renderer's ground truth (SPEC §2, §3).

use glam::DVec3;

use crate::scene::{Scene, SpecularModel};

/// Per-frame constants of the f64 lighting model.
#[derive(Debug, Clone, Copy)]
pub struct IdealLight {
    /// Unit direction towards the light (eye space).
    pub l: DVec3,
    /// Unit half vector (L+V)/|L+V| with V = (0,0,1).
    pub h: DVec3,
    /// ka·Ia per channel.
    pub amb: [f64; 3],
    /// kd·Ii per channel.
    pub kd_ii: [f64; 3],
    /// ks·Ii per channel.
    pub ks_ii: [f64; 3],
    /// Specular exponent.
    pub n: i32,
    /// Blinn or Phong specular.
    pub model: SpecularModel,
}

impl IdealLight {
    /// Derives the constants from a scene.
    pub fn new(scene: &Scene) -> IdealLight {
        let l = scene.light_dir.normalize_or_zero();
        let h = (l + DVec3::Z).normalize_or_zero();
        let m = scene.material;
        IdealLight {
            l,
            h,
            amb: scene.ia.map(|c| m.ka * c),
            kd_ii: scene.ii.map(|c| m.kd * c),
            ks_ii: scene.ii.map(|c| m.ks * c),
            n: m.n as i32,
            model: m.specular,
        }
    }

    /// Intensity per channel for a normal (unit, or zero for "unlit": ambient only),
    /// not clamped.
    pub fn shade(&self, n: DVec3) -> [f64; 3] {
        let d = n.dot(self.l).max(0.0);
        let s = match self.model {
            SpecularModel::Blinn => n.dot(self.h),
            SpecularModel::Phong => 2.0 * n.dot(self.l) * n.z - self.l.z,
        }
        .clamp(0.0, 1.0);
        let p = s.powi(self.n);
        [0, 1, 2].map(|c| self.amb[c] + self.kd_ii[c] * d + self.ks_ii[c] * p)
    }
}

/// Clamps to 0..255 and rounds half-even to 8 bits.
#[inline]
pub fn to_u8(v: f64) -> u8 {
    v.clamp(0.0, 255.0).round_ties_even() as u8
}
