//! The repository stands alone: nothing tracked names the development machine's shared folder
//! beside the checkout (a clone has no such folder), and the data the tests read is here.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The tracked files (by `git ls-files` when this is a git checkout), else every file outside
/// build output and `.git` (a source tarball).
fn tracked_files() -> Vec<PathBuf> {
    let git = Command::new("git")
        .arg("-C")
        .arg(root())
        .args(["ls-files", "-z"])
        .output();
    if let Ok(out) = git {
        if out.status.success() && !out.stdout.is_empty() {
            return out
                .stdout
                .split(|&b| b == 0)
                .filter(|s| !s.is_empty())
                .map(|s| root().join(String::from_utf8_lossy(s).as_ref()))
                .collect();
        }
    }
    let mut files = Vec::new();
    let mut stack = vec![root().to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).expect("readable folder") {
            let p = e.expect("dir entry").path();
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            if p.is_dir() {
                if name != "target" && name != ".git" {
                    stack.push(p);
                }
            } else {
                files.push(p);
            }
        }
    }
    files
}

#[test]
fn no_tracked_file_names_the_shared_folder() {
    // Built at run time so that this file does not name it either.
    let needle = format!("..{}shared", '/');
    let files = tracked_files();
    assert!(files.len() > 50, "only {} files found", files.len());
    let mut hits = Vec::new();
    for f in &files {
        // A file listed by git but deleted in the work tree is not read by anything.
        let Ok(bytes) = std::fs::read(f) else {
            continue;
        };
        if bytes.windows(needle.len()).any(|w| w == needle.as_bytes()) {
            hits.push(f.strip_prefix(root()).unwrap_or(f).display().to_string());
        }
    }
    assert!(
        hits.is_empty(),
        "these tracked files name {needle}, which a clone of the repository does not have: {hits:?}"
    );
}

#[test]
fn the_test_models_and_their_licence_are_in_the_repository() {
    let models = root().join("tests/data/models");
    assert!(
        models.join("LICENSE.assimp").is_file(),
        "tests/data/models/LICENSE.assimp is missing"
    );
    for m in [
        "WusonOBJ.obj",
        "Wuson.ply",
        "spider.obj",
        "box.obj",
        "cube.ply",
        "cube_binary.ply",
        "test1.3ds",
        "fels.3ds",
        "RotatingCube.3DS",
        "cubes_with_alpha.3DS",
        "invalid/empty.obj",
        "invalid/malformed.obj",
    ] {
        assert!(models.join(m).is_file(), "tests/data/models/{m} is missing");
    }
    assert!(root().join("data/teapot.bpt").is_file());
}
