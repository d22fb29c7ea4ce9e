//! Options shared by the subcommands (SPEC §8), and their validation into library configs.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use shadesim::hw::DeviceFile;
use shadesim::scene::screen::{project, ProjectConfig, ScreenMesh};
use shadesim::scene::Scene;
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

/// `--scene` and `--size`.
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    /// A built-in scene name (see `shadesim scenes`), a scene .json, or a mesh (.obj/.3ds/.ply).
    #[arg(long, default_value = "teapot")]
    pub scene: String,
    /// Image size WxH, overriding the scene's resolution.
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
}

/// `--method`, `--normalize`, `--classifier`.
#[derive(Args, Debug, Clone)]
pub struct ShadeArgs {
    /// Shading method.
    #[arg(long, value_enum, default_value_t = Method::Phong)]
    pub method: Method,
    /// How Phong pixels are normalised.
    #[arg(long, value_enum, default_value_t = Normalize::Exact)]
    pub normalize: Normalize,
    /// Classifier of the adaptive method.
    #[arg(long, value_enum, default_value_t = ClassifierKind::Thesis)]
    pub classifier: ClassifierKind,
}

impl ShadeArgs {
    /// The validated configuration.
    pub fn config(&self) -> ShadeConfig {
        ShadeConfig {
            method: self.method,
            normalize: self.normalize,
            classifier: self.classifier,
        }
    }
}

/// Parses `WxH` with the limits of docs/scene.md.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WxH, e.g. 1920x1080"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("--size {s}: the width is not a whole number"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("--size {s}: the height is not a whole number"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 || (w as u64 * h as u64) > (1 << 26) {
        bail!("--size {s}: each side must be 1 to 16384 pixels and the image at most 2^26 pixels");
    }
    Ok((w, h))
}

/// Resolves the scene (printing its warnings to stderr) and applies `--size`.
pub fn load_scene(a: &SceneArgs) -> Result<Scene> {
    load_scene_spec(&a.scene, a.size.as_deref())
}

/// Resolves one scene spec (a built-in name, a scene file or a mesh file), printing its
/// warnings to stderr, and applies a `--size` value if given.
pub fn load_scene_spec(spec: &str, size: Option<&str>) -> Result<Scene> {
    let (mut scene, warnings) = shadesim::scene::file::resolve(spec)?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if let Some(s) = size {
        let (w, h) = parse_size(s)?;
        scene.width = w;
        scene.height = h;
    }
    Ok(scene)
}

/// Loads `--hw FILE`, or the built-in default device.
pub fn load_device(hw: Option<&PathBuf>) -> Result<DeviceFile> {
    Ok(match hw {
        Some(p) => DeviceFile::load(p)?,
        None => DeviceFile::builtin_default(),
    })
}

/// Projects the scene with the device's snapping parameters.
pub fn screen_of(scene: &Scene, dev: &DeviceFile) -> ScreenMesh {
    project(
        scene,
        &ProjectConfig {
            subpixel_bits: dev.functional.subpixel_bits,
            guard_band_px: dev.functional.guard_band_px,
        },
    )
}
