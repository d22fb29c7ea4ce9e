//! Scene-level cases: the teapot's degenerate patches, zero and non-unit normals, and NaN at
//! the float/fixed boundary for built-in and hostile scenes.

use glam::DVec3;

use crate::hw::Functional;
use crate::raster::reference;
use crate::scene::file::{assemble, CameraSpec, Look, ProjectionSpec};
use crate::scene::primitives;
use crate::scene::{builtin, Mesh, Scene};
use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;
use crate::shade::{Method, Normalize};

use super::bounds::{e_exact, exact_valid, NMSE_MAX};
use super::probe::{check_screen, probe_ideal};
use super::util::{cfg, compare, g, image_cfgs, look_scene, normal_near_z, screen_of, Rng};
use super::{Measured, Variant};

/// Largest snapped coordinate the functional section allows, in sub-pixel units.
fn coord_limit(f: &Functional, sc: &Scene) -> i64 {
    (f.guard_band_px.max(sc.width.max(sc.height) as i64)) << f.subpixel_bits
}

/// Reference vs ideal, screen and probe checks for one scene; pushes problems, returns the
/// worst NMSE and a summary.
fn scene_checks(
    name: &str,
    sc: &Scene,
    f: &Functional,
    allow_rsqrt: bool,
    problems: &mut Vec<String>,
) -> (f64, String) {
    let sm = screen_of(sc, f);
    let (sc_nan, sp) = check_screen(&sm, coord_limit(f, sc));
    problems.extend(sp.into_iter().map(|p| format!("{name}: {p}")));
    let pr = probe_ideal(sc, &sm);
    if sc_nan.bad + pr.bad > 0 {
        problems.push(format!(
            "{name}: {} non-finite screen values, {} non-finite ideal values",
            sc_nan.bad, pr.bad
        ));
    }
    let mut worst = 0.0f64;
    let mut parts = vec![format!(
        "{name}: {} tris, {} f64 values probed",
        sm.tris.len(),
        pr.checked + sc_nan.checked
    )];
    for c in image_cfgs() {
        match compare(sc, &sm, f, &c) {
            Ok(r) => {
                let n = r.nmse.unwrap_or(0.0);
                worst = worst.max(n);
                let bad: Vec<_> = r
                    .saturations
                    .iter()
                    .filter(|(u, _)| !(allow_rsqrt && *u == "rsqrt"))
                    .collect();
                if !bad.is_empty() {
                    problems.push(format!("{name} {}: saturations {bad:?}", c.label()));
                }
                let rs: u64 = r
                    .saturations
                    .iter()
                    .filter(|(u, _)| *u == "rsqrt")
                    .map(|(_, n)| n)
                    .sum();
                parts.push(format!(
                    "{} {}{}",
                    c.label(),
                    g(n),
                    if rs > 0 {
                        format!(" (rsqrt sat {rs})")
                    } else {
                        String::new()
                    }
                ));
            }
            Err(e) => problems.push(format!("{name} {}: {e}", c.label())),
        }
    }
    (worst, parts.join(", "))
}

/// `teapot_degenerate`.
pub fn teapot_degenerate(v: &Variant) -> Measured {
    let f = &v.func;
    let mut problems = Vec::new();
    let mut worst = 0.0f64;
    let mut parts = Vec::new();
    for level in [1u32, 2, 3, 8, 32] {
        let mesh = primitives::teapot(level);
        let zero_area = primitives::zero_area_triangles(&mesh);
        if let Some(ns) = &mesh.normals {
            let bad = ns
                .iter()
                .filter(|n| {
                    !(n.is_finite() && (n.length() == 0.0 || (n.length() - 1.0).abs() < 1e-9))
                })
                .count();
            if bad > 0 {
                problems.push(format!(
                    "level {level}: {bad} mesh normals neither unit nor zero"
                ));
            }
        } else {
            problems.push(format!("level {level}: the teapot has no normals"));
        }
        let look = Look {
            resolution: [256, 256],
            ..Look::default()
        };
        match assemble("teapot", mesh, &look) {
            Ok(sc) => {
                let (w, p) = scene_checks(&format!("level {level}"), &sc, f, true, &mut problems);
                worst = worst.max(w);
                parts.push(format!("{p}, {zero_area} zero-area"));
            }
            Err(e) => problems.push(format!("level {level}: {e}")),
        }
    }
    problems.truncate(5);
    Measured::judge(worst, NMSE_MAX, "NMSE", problems, parts.join("; "))
}

/// `zero_normals`.
pub fn zero_normals(v: &Variant) -> Measured {
    let f = &v.func;
    let mut problems = Vec::new();
    let scene = look_scene(64, 64);
    let mut dp = Datapath::new(f, scene.material.n);
    let fr = Frame::new(&scene, f, &dp);
    // Fixed point: the zero normal.
    match dp.normalize_exact([0, 0, 0]) {
        Ok([0, 0, 0]) => {}
        Ok(z) => problems.push(format!("normalize_exact(0) = {z:?}, not 0")),
        Err(e) => problems.push(format!("normalize_exact(0): {e}")),
    }
    if dp.rsqrt.counters().saturations != 1 {
        problems.push(format!(
            "rsqrt(0) counted {} saturations, expected 1",
            dp.rsqrt.counters().saturations
        ));
    }
    match dp.light([0, 0, 0], &fr) {
        Ok((acc, _)) if acc == fr.amb => {}
        Ok((acc, _)) => problems.push(format!(
            "a zero normal lights to {acc:?}, not the ambient {:?}",
            fr.amb
        )),
        Err(e) => problems.push(format!("light(0): {e}")),
    }
    // Non-unit raw normals of every length the units accept.
    let fnm = f.formats.normal;
    let mut rng = Rng(0x2e_0001);
    let mut worst = 0.0f64;
    let mut worst_len = 0.0;
    let mut tested = 0u64;
    for i in 0..20_000 {
        let len = 1.0 / 16.0 + (2.0 - 1.0 / 16.0) * (i as f64 + rng.unit()) / 20_000.0;
        let d = normal_near_z(&mut rng, 180.0);
        let raw = [d.x, d.y, d.z].map(|c| fnm.from_f64(c * len, f.rounding.input).0);
        let rl = (raw.iter().map(|&c| fnm.to_f64(c).powi(2)).sum::<f64>()).sqrt();
        if !exact_valid(f, rl) {
            continue;
        }
        tested += 1;
        match dp.normalize_exact(raw) {
            Ok(n) => {
                let e =
                    ((n.iter().map(|&c| fnm.to_f64(c).powi(2)).sum::<f64>()).sqrt() - 1.0).abs();
                let r = e / e_exact(f, rl);
                if r > worst {
                    worst = r;
                    worst_len = rl;
                }
            }
            Err(e) => problems.push(format!("normalize_exact at |N| = {rl}: {e}")),
        }
    }
    // Scene level: zero, tiny, short, long and huge normals on a sphere.
    let mut m: Mesh = primitives::uv_sphere(16);
    if let Some(ns) = m.normals.as_mut() {
        for (i, n) in ns.iter_mut().enumerate() {
            *n *= [0.0, 1e-300, 0.5, 2.0, 1e300][i % 5];
        }
    }
    let mut nm = 0.0;
    let mut summary = String::new();
    match assemble(
        "zero_normals",
        m,
        &Look {
            resolution: [256, 256],
            ..Look::default()
        },
    ) {
        Ok(sc) => {
            let (w, p) = scene_checks("sphere", &sc, f, false, &mut problems);
            nm = w;
            summary = p;
        }
        Err(e) => problems.push(format!("sphere: {e}")),
    }
    problems.truncate(5);
    let mut out = Measured::judge(
        worst,
        1.0,
        "error/bound",
        problems,
        format!("zero normal → 0 → ambient; {tested} raw normals 1/16 < |N| < 2: worst error/E_exact {} at |N| = {}; {summary}", g(worst), g(worst_len)),
    );
    if nm > NMSE_MAX {
        out = Measured::judge(
            out.worst,
            1.0,
            "error/bound",
            vec![format!("sphere NMSE {} > {NMSE_MAX}", g(nm))],
            out.detail,
        );
    }
    out
}

fn hostile_scenes() -> Vec<(&'static str, Result<Scene, String>)> {
    let sphere = || primitives::uv_sphere(12);
    let scaled = |k: f64| {
        let mut m = sphere();
        m.positions.iter_mut().for_each(|p| *p *= k);
        m
    };
    let shifted = |d: f64| {
        let mut m = sphere();
        m.positions.iter_mut().for_each(|p| *p += DVec3::splat(d));
        m
    };
    let look = Look {
        resolution: [64, 64],
        ..Look::default()
    };
    let cam =
        |eye: [f64; 3], target: [f64; 3], projection: ProjectionSpec, near: f64, far: f64| Look {
            camera: CameraSpec {
                eye: Some(eye),
                target: Some(target),
                up: Some([0.0, 1.0, 0.0]),
                direction: None,
                projection: Some(projection),
                near: Some(near),
                far: Some(far),
            },
            ..look.clone()
        };
    let persp = |deg: f64| ProjectionSpec::Perspective {
        fov_y_deg: Some(deg),
    };
    vec![
        ("coordinates ×1e300", assemble("big", scaled(1e300), &look)),
        (
            "coordinates ×1e-300",
            assemble("tiny", scaled(1e-300), &look),
        ),
        (
            "translated by 1e308",
            assemble("far", shifted(1e308), &look),
        ),
        (
            "camera inside the object",
            assemble(
                "inside",
                sphere(),
                &cam([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], persp(60.0), 0.01, 10.0),
            ),
        ),
        (
            "fov 0.001°",
            assemble(
                "narrow",
                sphere(),
                &Look {
                    camera: CameraSpec {
                        projection: Some(persp(0.001)),
                        ..CameraSpec::default()
                    },
                    ..look.clone()
                },
            ),
        ),
        (
            "fov 179.9°",
            assemble(
                "wide",
                sphere(),
                &Look {
                    camera: CameraSpec {
                        projection: Some(persp(179.9)),
                        ..CameraSpec::default()
                    },
                    ..look.clone()
                },
            ),
        ),
        (
            "eye at the target",
            assemble(
                "eye",
                sphere(),
                &cam([0.0; 3], [0.0; 3], persp(30.0), 0.1, 10.0),
            ),
        ),
        (
            "near plane 1e-300",
            assemble(
                "near",
                sphere(),
                &cam([0.0, 0.0, 4.0], [0.0; 3], persp(30.0), 1e-300, 10.0),
            ),
        ),
        (
            "light 1e-300",
            assemble(
                "light",
                sphere(),
                &Look {
                    light: DVec3::splat(1e-300),
                    ..look.clone()
                },
            ),
        ),
        (
            "light 1e300",
            assemble(
                "light",
                sphere(),
                &Look {
                    light: DVec3::splat(1e300),
                    ..look.clone()
                },
            ),
        ),
    ]
}

/// `no_nan`.
pub fn no_nan(v: &Variant) -> Measured {
    let f = &v.func;
    let mut problems = Vec::new();
    let (mut checked, mut bad) = (0u64, 0u64);
    let mut names = Vec::new();
    for (name, _) in builtin::NAMES {
        let Some(mut sc) = builtin::build(name) else {
            problems.push(format!("built-in {name} failed to build"));
            continue;
        };
        sc.width = 128;
        sc.height = 128;
        let sm = screen_of(&sc, f);
        let (a, p) = check_screen(&sm, coord_limit(f, &sc));
        let b = probe_ideal(&sc, &sm);
        problems.extend(p.into_iter().map(|p| format!("{name}: {p}")));
        checked += a.checked + b.checked;
        bad += a.bad + b.bad;
    }
    let mut refused = 0;
    for (name, r) in hostile_scenes() {
        match r {
            Err(e) => {
                refused += 1;
                if e.is_empty() {
                    problems.push(format!("{name}: refused with an empty message"));
                }
                names.push(format!("{name}: refused ({e})"));
            }
            Ok(sc) => {
                let sm = screen_of(&sc, f);
                let (a, p) = check_screen(&sm, coord_limit(f, &sc));
                let b = probe_ideal(&sc, &sm);
                problems.extend(p.into_iter().map(|p| format!("{name}: {p}")));
                checked += a.checked + b.checked;
                bad += a.bad + b.bad;
                if let Err(e) =
                    reference::render(&sc, &sm, f, &cfg(Method::Phong, Normalize::Znorm))
                {
                    problems.push(format!("{name}: reference: {e}"));
                }
                names.push(format!("{name}: {} tris", sm.tris.len()));
            }
        }
    }
    problems.truncate(5);
    Measured::judge(
        bad as f64,
        0.0,
        "non-finite values",
        problems,
        format!("{} built-in scenes and {} hostile ones ({refused} refused with a message); {checked} f64 values checked; {}", builtin::NAMES.len(), names.len(), names.join("; ")),
    )
}
