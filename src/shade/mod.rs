//! The lighting model of SPEC §2 and the functional kernels of the shading datapath.
//!
//! Everything here that works on raw integers is a *functional kernel*: the arithmetic of one
//! hardware block (vertex lighting, plane setup, the normaliser, the z-recurrence's level and
//! node steps, per-pixel lighting), built from [`crate::fixed`] primitives. The reference
//! rasterizer and the cycle-level device both call these, as RTL shares a cell library; what
//! they do not share is the *algorithm* that decides which pixel gets which value (direct
//! per-pixel evaluation in the reference; incremental walks, lanes and scheduling in the device).

pub mod classify;
pub mod datapath;
pub mod frame;
pub mod ideal;
pub mod plane;
pub mod setup;
pub mod znorm;

use serde::{Deserialize, Serialize};

/// Shading method (SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// One colour per triangle from its face normal.
    Flat,
    /// Vertex lighting, intensities interpolated.
    Gouraud,
    /// Normals interpolated, normalised and lit per pixel.
    Phong,
    /// Per-triangle choice of flat, Gouraud or Phong (M2).
    Adaptive,
}

/// How Phong pixels get unit normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Normalize {
    /// Exact per-pixel normalisation (dot3, rsqrt, scale).
    Exact,
    /// The z-recurrence (M3): span ends exact, bisection in angle, linear inside pieces.
    Znorm,
    /// Angular (slerp) interpolation between the exact span-end normals; the ideal renderer's
    /// exact counterpart of `znorm`.
    Slerp,
}

/// Which M2 classifier decides Gouraud or Phong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ClassifierKind {
    /// The thesis's three tests (μ, q, ρ) on all vertex pairs.
    Thesis,
    /// The thesis's tests, plus Phong wherever the highlight over the normals' cone exceeds
    /// what the vertices show (docs/pipeline.md).
    Cone,
}

/// The per-triangle shading class chosen by the method (and the classifier for adaptive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    /// Constant colour.
    Flat,
    /// Interpolated intensities.
    Gouraud,
    /// Per-pixel normals and lighting.
    Phong,
}

/// Method choices of one render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ShadeConfig {
    /// Shading method.
    pub method: Method,
    /// Normalisation of Phong pixels.
    pub normalize: Normalize,
    /// Classifier for the adaptive method.
    pub classifier: ClassifierKind,
}

impl Default for ShadeConfig {
    fn default() -> Self {
        ShadeConfig {
            method: Method::Phong,
            normalize: Normalize::Exact,
            classifier: ClassifierKind::Thesis,
        }
    }
}

impl ShadeConfig {
    /// A short label such as `adaptive+znorm (cone)`.
    pub fn label(&self) -> String {
        let m = match self.method {
            Method::Flat => "flat",
            Method::Gouraud => "gouraud",
            Method::Phong => "phong",
            Method::Adaptive => "adaptive",
        };
        let uses_phong = matches!(self.method, Method::Phong | Method::Adaptive);
        let mut s = m.to_string();
        if uses_phong {
            s.push_str(match self.normalize {
                Normalize::Exact => "",
                Normalize::Znorm => "+znorm",
                Normalize::Slerp => "+slerp",
            });
        }
        if self.method == Method::Adaptive && self.classifier == ClassifierKind::Cone {
            s.push_str(" (cone)");
        }
        s
    }
}
