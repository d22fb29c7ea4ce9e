//! The Utah (Newell) teapot: 32 bicubic Bézier patches tessellated into triangles with analytic
//! normals.
//!
//! The patch data (`data/teapot.bpt`) is z-up; shadesim's objects are y-up, so the teapot is
//! rotated by −90° about x, (x, y, z) → (x, z, −y), a proper rotation that keeps the winding.
//! Only IEEE + − × ÷ √ are used, so the mesh is bit-identical on every machine.

use super::unit;
use super::Mesh;
use glam::DVec3;

/// The teapot's patches, embedded so the default scene needs no file.
pub const TEAPOT_BPT: &str = include_str!("../../data/teapot.bpt");

/// The tessellation level of the default teapot (8×8 quads per patch, 4,096 triangles).
pub const DEFAULT_LEVEL: u32 = 8;

/// Highest accepted level (32·2·256² = 4,194,304 triangles); higher levels are clamped.
pub const MAX_LEVEL: u32 = 256;

/// One bicubic Bézier patch: `p[i][j]`, row i along u, column j along v.
pub type Patch = [[DVec3; 4]; 4];

/// Parses a `.bpt` file: a patch count, then per patch a line `3 3` and 16 lines `x y z`.
///
/// The error is one sentence saying what is wrong and where (1-based line numbers).
pub fn parse_bpt(text: &str) -> Result<Vec<Patch>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let (ln, first) = lines.next().ok_or("it is empty")?;
    let count: usize = first
        .parse()
        .map_err(|_| format!("line {ln}: expected the patch count, found `{first}`"))?;
    if count == 0 || count > 100_000 {
        return Err(format!(
            "line {ln}: patch count {count} is not in 1..=100000"
        ));
    }
    let mut patches = Vec::with_capacity(count);
    for p in 0..count {
        let (ln, deg) = lines
            .next()
            .ok_or_else(|| format!("it ends before patch {p} of {count}"))?;
        let d: Vec<&str> = deg.split_whitespace().collect();
        if d != ["3", "3"] {
            return Err(format!(
                "line {ln}: patch {p} must start with `3 3` (bicubic), found `{deg}`"
            ));
        }
        let mut patch = [[DVec3::ZERO; 4]; 4];
        for k in 0..16 {
            let (ln, pt) = lines
                .next()
                .ok_or_else(|| format!("it ends inside patch {p} (point {k} of 16)"))?;
            let c: Vec<f64> = pt
                .split_whitespace()
                .map(|s| s.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("line {ln}: `{pt}` is not three numbers"))?;
            if c.len() != 3 || c.iter().any(|v| !v.is_finite()) {
                return Err(format!("line {ln}: `{pt}` is not three finite numbers"));
            }
            patch[k / 4][k % 4] = DVec3::new(c[0], c[2], -c[1]);
        }
        patches.push(patch);
    }
    if let Some((ln, extra)) = lines.next() {
        return Err(format!(
            "line {ln}: unexpected `{extra}` after the last of {count} patches"
        ));
    }
    Ok(patches)
}

/// The embedded teapot's patches (parsed once per call; the text is 546 lines).
pub fn teapot_patches() -> Vec<Patch> {
    // The embedded file is part of the program and covered by a test, so it always parses.
    parse_bpt(TEAPOT_BPT).unwrap_or_default()
}

/// The teapot tessellated at `level` (clamped to 1..=[`MAX_LEVEL`]): each patch becomes
/// level×level quads of two triangles, 64·level² triangles in all.
pub fn teapot(level: u32) -> Mesh {
    tessellate_patches(&teapot_patches(), level)
}

fn bernstein(t: f64) -> ([f64; 4], [f64; 4]) {
    let s = 1.0 - t;
    let b = [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t];
    let d = [
        -3.0 * s * s,
        3.0 * s * s - 6.0 * t * s,
        6.0 * t * s - 3.0 * t * t,
        3.0 * t * t,
    ];
    (b, d)
}

fn combine(p: &Patch, wu: &[f64; 4], wv: &[f64; 4]) -> DVec3 {
    let mut acc = DVec3::ZERO;
    for (i, row) in p.iter().enumerate() {
        let mut r = DVec3::ZERO;
        for (j, c) in row.iter().enumerate() {
            r += *c * wv[j];
        }
        acc += r * wu[i];
    }
    acc
}

/// The unit normal along ∂P/∂u × ∂P/∂v of `p` at (u, v), robust at collapsed rows and columns.
///
/// Where a boundary row collapses to a point, ∂P/∂v vanishes there and ∂P/∂v ≈ ±u·∂²P/∂u∂v
/// nearby, so the limit normal is ±∂P/∂u × ∂²P/∂u∂v (likewise for a collapsed column). If that
/// fails too (a cusp), the normal is taken a little way towards the patch's centre.
pub fn patch_normal(p: &Patch, u: f64, v: f64, scale: f64) -> DVec3 {
    let (mut u, mut v) = (u, v);
    for _ in 0..4 {
        let (bu, du) = bernstein(u);
        let (bv, dv) = bernstein(v);
        let pu = combine(p, &du, &bv);
        let pv = combine(p, &bu, &dv);
        let tiny = 1e-9 * scale;
        let n = pu.cross(pv);
        if pu.length() > tiny && pv.length() > tiny && n.length() > tiny * scale {
            return unit(n);
        }
        let puv = combine(p, &du, &dv);
        let limit = if pv.length() <= tiny && pu.length() > tiny {
            let n = pu.cross(puv);
            if u <= 0.5 {
                n
            } else {
                -n
            }
        } else if pu.length() <= tiny && pv.length() > tiny {
            let n = puv.cross(pv);
            if v <= 0.5 {
                n
            } else {
                -n
            }
        } else {
            DVec3::ZERO
        };
        if limit.length() > tiny * scale {
            return unit(limit);
        }
        u += (0.5 - u) * 1e-3;
        v += (0.5 - v) * 1e-3;
    }
    DVec3::ZERO
}

/// Tessellates bicubic patches at `level` (clamped to 1..=[`MAX_LEVEL`]) with analytic normals.
///
/// The teapot's patches have ∂P/∂u × ∂P/∂v pointing inward, so the outward normal is its
/// negation and quad (i, j) becomes triangles (i,j)(i+1,j+1)(i+1,j) and (i,j)(i,j+1)(i+1,j+1),
/// counter-clockwise seen from outside. Evaluated positions that agree to within rounding
/// (shared patch edges, collapsed rows) are then welded to one bit-identical value, so the
/// mesh is crack-free and pole triangles have exactly zero area; they keep separate indices
/// because their normals come from different patches.
pub fn tessellate_patches(patches: &[Patch], level: u32) -> Mesh {
    let l = level.clamp(1, MAX_LEVEL) as usize;
    let per = (l + 1) * (l + 1);
    let mut positions = Vec::with_capacity(patches.len() * per);
    let mut normals = Vec::with_capacity(patches.len() * per);
    let mut triangles = Vec::with_capacity(patches.len() * l * l * 2);
    let params: Vec<f64> = (0..=l).map(|i| i as f64 / l as f64).collect();
    for p in patches {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for c in p.iter().flatten() {
            lo = lo.min(*c);
            hi = hi.max(*c);
        }
        let scale = (hi - lo).length().max(f64::MIN_POSITIVE);
        let base = positions.len() as u32;
        for &u in &params {
            let (bu, _) = bernstein(u);
            for &v in &params {
                let (bv, _) = bernstein(v);
                positions.push(combine(p, &bu, &bv));
                normals.push(-patch_normal(p, u, v, scale));
            }
        }
        let idx = |i: usize, j: usize| base + (i * (l + 1) + j) as u32;
        for i in 0..l {
            for j in 0..l {
                let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                triangles.push([a, c, b]);
                triangles.push([a, d, c]);
            }
        }
    }
    weld_positions(&mut positions);
    Mesh {
        positions,
        normals: Some(normals),
        triangles,
        smoothing: None,
    }
}

/// Gives positions closer than 1e-9 of the model's size one value: that of the first in the
/// cluster (in index order), so the result does not depend on sorting ties.
pub fn weld_positions(positions: &mut [DVec3]) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in positions.iter() {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let tol = 1e-9 * (hi - lo).length();
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by(|&a, &b| positions[a].x.total_cmp(&positions[b].x).then(a.cmp(&b)));
    // Union-find whose root is always the smallest index of its cluster.
    let mut parent: Vec<usize> = (0..positions.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if positions[j].x - positions[i].x > tol {
                break;
            }
            if (positions[j] - positions[i]).length() <= tol {
                let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                parent[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    for i in 0..positions.len() {
        let r = find(&mut parent, i);
        positions[i] = positions[r];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_file_parses_to_32_patches() {
        assert_eq!(parse_bpt(TEAPOT_BPT).map(|p| p.len()), Ok(32));
    }

    #[test]
    fn bad_bpt_is_rejected_with_line() {
        let e = parse_bpt("1\n3 3\n1 2 3\n").unwrap_err();
        assert!(e.contains("patch 0"), "{e}");
        let e = parse_bpt("1\n3 3\n1 2 x\n").unwrap_err();
        assert!(e.contains("line 3"), "{e}");
        assert!(parse_bpt("").is_err());
        assert!(parse_bpt("0\n").is_err());
    }
}
