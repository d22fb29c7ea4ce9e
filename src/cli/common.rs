//! Options shared by the subcommands (SPEC §8), and their validation into library configs.

use std::path::{Path, PathBuf};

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

/// The folder a file path is written into ("." for a bare file name).
fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Refuses, before any work, an output file that could not be written at the end: a directory, a
/// missing folder, a folder without write permission or a read-only file. `what` names the
/// option (e.g. "--out"), so the sentence says which output is wrong.
pub fn check_output_path(path: &Path, what: &str) -> Result<()> {
    let shown = path.display();
    if path.as_os_str().is_empty() {
        bail!("{what}: the path is empty; give the name of a file to write");
    }
    if path.is_dir() {
        bail!("{what} {shown} is a directory; give the name of a file to write inside it");
    }
    let dir = parent_of(path);
    if !dir.is_dir() {
        bail!(
            "{what} {shown}: the folder {} does not exist; create it first",
            dir.display()
        );
    }
    // The outputs are written next to themselves and renamed, so the folder must take a new file.
    check_folder_takes_files(dir, what, &shown)?;
    if let Ok(m) = std::fs::metadata(path) {
        if m.permissions().readonly() {
            bail!("{what} {shown} exists and is read-only");
        }
    }
    Ok(())
}

/// Permission bits do not tell the whole story (root, read-only mounts, ACLs): try to create a
/// file in `dir`, as `util::write_atomic` will.
fn check_folder_takes_files(dir: &Path, what: &str, shown: &std::path::Display) -> Result<()> {
    let probe = dir.join(format!(".shadesim-check{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(e) => bail!(
            "{what} {shown}: cannot write in the folder {}: {e}",
            dir.display()
        ),
    }
    Ok(())
}

/// Refuses an image path whose extension names a format other than PNG, the one the `image`
/// dependency is built to write (its `png` feature only).
pub fn check_png_path(path: &Path, what: &str) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("png") => Ok(()),
        Some(e) => bail!(
            "{what} {}: cannot write .{e} images; the supported format is PNG (.png)",
            path.display()
        ),
        None => bail!(
            "{what} {}: the file name has no extension; the supported format is PNG (.png)",
            path.display()
        ),
    }
}

/// Refuses, before any work, an output directory that could not be created or written: an
/// existing file in its place, or no writable folder to create it in. `replace` says how an
/// existing set is replaced, for the sentence about a file in the way.
pub fn check_output_dir(path: &Path, what: &str, replace: &str) -> Result<()> {
    let shown = path.display();
    if path.as_os_str().is_empty() {
        bail!("{what}: the path is empty; give the name of a directory to write");
    }
    if path.exists() && !path.is_dir() {
        bail!("{what} {shown} already exists and is a file, not a directory; remove it or choose another path ({replace})");
    }
    // The nearest existing ancestor must take new entries (create_dir_all makes the rest).
    let mut dir = path;
    while !dir.is_dir() {
        let up = parent_of(dir);
        if up == dir {
            bail!("{what} {shown}: no existing folder to create it in");
        }
        dir = up;
        if dir.exists() && !dir.is_dir() {
            bail!(
                "{what} {shown}: {} is a file, not a directory",
                dir.display()
            );
        }
    }
    check_folder_takes_files(dir, what, &shown)?;
    Ok(())
}

/// Refuses `--normalize slerp` on a fixed-point model (`model`: "the reference", "the device"),
/// which has no slerp unit and would silently give the exact-normalisation image.
pub fn refuse_slerp(normalize: Normalize, model: &str) -> Result<()> {
    if normalize == Normalize::Slerp {
        bail!("--normalize slerp is the ideal renderer's counterpart of znorm and is not modelled by {model}; use --model ideal for it, or --normalize znorm or exact here");
    }
    Ok(())
}
