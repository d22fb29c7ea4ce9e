//! The layering of the library: `geom` sits below `shade`, `raster` and `device`; the device
//! and the shading definitions never reach into the reference renderer (`raster`), and the
//! reference renderer never reaches into the device, so each can be read and changed alone.

use std::path::{Path, PathBuf};

/// The `.rs` files below `dir`, recursively.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("readable source folder") {
            let p = e.expect("dir entry").path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The code of `text` without its comments (line comments and doc comments).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The places in `text` that name module `module` as a path: `module::…`, or `module` in a
/// `use crate::{…}` list.
fn uses(text: &str, module: &str) -> Vec<String> {
    let code = code(text);
    let mut hits = Vec::new();
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let word_at = |s: &str, i: usize| {
        let before = s[..i].chars().next_back().is_none_or(|c| !is_ident(c));
        let after = s[i + module.len()..]
            .chars()
            .next()
            .is_none_or(|c| !is_ident(c));
        before && after
    };
    for (i, _) in code.match_indices(&format!("{module}::")) {
        if word_at(&code, i) {
            let line = code[..i].matches('\n').count() + 1;
            hits.push(format!("line {line}: `{module}::`"));
        }
    }
    for (start, _) in code.match_indices("use crate::{") {
        let end = code[start..].find(';').map_or(code.len(), |e| start + e);
        let list = &code[start..end];
        for (i, _) in list.match_indices(module) {
            if word_at(list, i) {
                let line = code[..start].matches('\n').count() + 1;
                hits.push(format!("line {line}: `{module}` in a use list"));
            }
        }
    }
    hits
}

fn offenders(dirs: &[&str], module: &str) -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut bad = Vec::new();
    for d in dirs {
        for f in rust_files(&src.join(d)) {
            let text = std::fs::read_to_string(&f).expect("readable source file");
            for h in uses(&text, module) {
                bad.push(format!("{}: {h}", f.display()));
            }
        }
    }
    bad
}

#[test]
fn the_checker_sees_paths_and_use_lists_but_not_comments() {
    assert_eq!(
        uses("let a = crate::raster::coverage::area2(&v);", "raster").len(),
        1
    );
    assert_eq!(uses("use crate::{fixed, raster};", "raster").len(), 1);
    assert!(!uses("use crate::{\n    device::Device,\n    x,\n};", "device").is_empty());
    assert!(uses("// raster::coverage states the rule", "raster").is_empty());
    assert!(uses("let rasterise = 1; my_raster::f();", "raster").is_empty());
}

#[test]
fn device_and_shade_do_not_use_raster() {
    let bad = offenders(&["device", "shade"], "raster");
    assert!(bad.is_empty(), "paths into raster:\n{}", bad.join("\n"));
}

#[test]
fn raster_does_not_use_device() {
    let bad = offenders(&["raster"], "device");
    assert!(bad.is_empty(), "paths into device:\n{}", bad.join("\n"));
}

#[test]
fn geom_uses_none_of_the_three() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/geom.rs");
    let text = std::fs::read_to_string(src).expect("src/geom.rs");
    for m in ["shade", "raster", "device"] {
        assert!(uses(&text, m).is_empty(), "geom names {m}");
    }
}
