//! `znorm_antiparallel`: spans built directly from unit end normals at angles ψ from 0 to
//! 179.9°, through the z-recurrence's kernels and its exact fallbacks, checked against the
//! bounds of [`super::bounds::ZBounds`].

use glam::DVec3;

use crate::fixed::Format;
use crate::shade::datapath::Datapath;
use crate::shade::frame::{quantize3, Frame};
use crate::shade::znorm::{self, Fallback};

use super::bounds::{e_exact, exact_valid, ZBounds};
use super::util::{g, look_scene};
use super::{Measured, Outcome, Variant};

/// The angles of the case, degrees.
pub fn angles() -> Vec<f64> {
    let mut a = vec![0.0, 0.001, 0.01, 0.1, 0.5];
    a.extend((1..=179).map(f64::from));
    a.extend([179.5, 179.9]);
    a
}

/// Span lengths in intervals (pixels − 1).
pub const LENGTHS: [u32; 6] = [1, 2, 7, 100, 1024, 8191];

fn len_of(f: Format, v: [i64; 3]) -> f64 {
    let c = v.map(|x| f.to_f64(x));
    (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
}

/// Finest-level node index → its level (0 for the ends).
fn node_level(j: usize, k: u32) -> u32 {
    if j == 0 || j == 1 << k {
        0
    } else {
        k - j.trailing_zeros()
    }
}

/// Runs the case on one functional section.
pub fn case(v: &Variant) -> Measured {
    let f = &v.func;
    let scene = look_scene(64, 64);
    let mut dp = Datapath::new(f, scene.material.n);
    let fr = Frame::new(&scene, f, &dp);
    let zb = ZBounds::new(f, fr.znorm_eps);
    if !zb.node(1).is_finite() {
        return Measured {
            outcome: Outcome::Limit,
            worst: f64::INFINITY,
            threshold: 1.0,
            metric: "error/bound",
            detail: format!("fallback_cos = {}: no antiparallel fallback, so z_1 → 0 and the recurrence's error is unbounded", f.znorm.fallback_cos),
        };
    }
    let fnm = f.formats.normal;
    let ri = f.rounding.input;
    let ub = f.formats.znorm_u.frac();
    // Three planes of rotation: (u, w) orthonormal, N(ψ) = cos ψ·u + sin ψ·w.
    let planes = [
        (DVec3::Z, DVec3::X),
        (DVec3::new(0.6, 0.0, 0.8), DVec3::new(0.0, 1.0, 0.0)),
        (DVec3::new(0.48, 0.6, 0.64), DVec3::new(0.8, 0.0, -0.6)),
    ];
    let mut problems: Vec<String> = Vec::new();
    let mut worst = 0.0f64;
    let mut worst_at = String::new();
    let (mut spans, mut rec, mut anti, mut depth, mut ends) = (0u64, 0u64, 0u64, 0u64, 0u64);
    let mut max_k = 0u32;
    let mut short = 0u64;
    let mut raw = Vec::new();
    let mut nodes = Vec::new();
    let note = |ratio: f64, at: String, worst: &mut f64, worst_at: &mut String| {
        if ratio > *worst {
            *worst = ratio;
            *worst_at = at;
        }
    };
    for (pi, &(u, w)) in planes.iter().enumerate() {
        for &deg in &angles() {
            let psi = deg.to_radians();
            let a = quantize3(u, fnm, ri);
            let b = quantize3(u * libm::cos(psi) + w * libm::sin(psi), fnm, ri);
            for &len in &LENGTHS {
                spans += 1;
                // The span's interpolated raw normals, as a plane would give them.
                raw.clear();
                for p in 0..=len as i64 {
                    raw.push([0, 1, 2].map(|c| {
                        a[c] + ((b[c] - a[c]) * p * 2 + len as i64).div_euclid(2 * len as i64)
                    }));
                }
                let before = dp.unit_counters();
                let res = (|| -> Result<(), crate::fixed::OverflowError> {
                    let na = dp.normalize_exact(raw[0])?;
                    let nb = dp.normalize_exact(raw[len as usize])?;
                    let c = dp.dot.clone().dot(na, nb)?;
                    let plan = znorm::plan(&mut dp, &fr, na, nb, len)?;
                    let at = |what: &str| format!("{what} at ψ = {deg}°, plane {pi}, len {len}");
                    match plan.fallback {
                        Some(Fallback::EndsOnly) => {
                            ends += 1;
                            if len > 1 {
                                problems.push(at("ends-only plan for a long span"));
                            }
                        }
                        Some(Fallback::Antiparallel) => {
                            anti += 1;
                            if c >= fr.fallback_cos {
                                problems
                                    .push(at("antiparallel fallback with cos ψ ≥ fallback_cos"));
                            }
                        }
                        Some(Fallback::DepthLimit) | None if c < fr.fallback_cos => {
                            problems.push(at("no antiparallel fallback with cos ψ < fallback_cos"));
                        }
                        Some(Fallback::DepthLimit) => depth += 1,
                        None => {
                            rec += 1;
                            let k = plan.levels;
                            max_k = max_k.max(k);
                            if k > znorm::max_levels(len) {
                                problems.push(at(&format!("{k} levels exceed ⌈log2 len⌉")));
                            }
                            znorm::all_nodes(&mut dp, &plan, na, nb, &mut nodes)?;
                            for (j, n) in nodes.iter().enumerate() {
                                let lv = node_level(j, k);
                                let e = (len_of(fnm, *n) - 1.0).abs();
                                note(
                                    e / zb.node(lv),
                                    at(&format!("node {j} (level {lv}, error {})", g(e))),
                                    &mut worst,
                                    &mut worst_at,
                                );
                            }
                            for p in 0..=len {
                                let (j, rem, uu) = znorm::param(p, len, k, ub);
                                let n = if rem == 0 {
                                    nodes[j as usize]
                                } else {
                                    znorm::lerp(
                                        &mut dp,
                                        nodes[j as usize],
                                        nodes[j as usize + 1],
                                        uu,
                                    )?
                                };
                                let e = (len_of(fnm, n) - 1.0).abs();
                                note(
                                    e / zb.pixel(k),
                                    at(&format!("pixel {p} (error {})", g(e))),
                                    &mut worst,
                                    &mut worst_at,
                                );
                            }
                        }
                    }
                    if matches!(
                        plan.fallback,
                        Some(Fallback::Antiparallel) | Some(Fallback::DepthLimit)
                    ) {
                        for r in &raw[1..len as usize] {
                            let l = len_of(fnm, *r);
                            let n = dp.normalize_exact(*r)?;
                            if exact_valid(f, l) {
                                let e = (len_of(fnm, n) - 1.0).abs();
                                note(
                                    e / e_exact(f, l),
                                    at(&format!("exact pixel |N| = {} (error {})", g(l), g(e))),
                                    &mut worst,
                                    &mut worst_at,
                                );
                            } else {
                                short += 1;
                            }
                        }
                    }
                    Ok(())
                })();
                if let Err(e) = res {
                    problems.push(format!("overflow error at ψ = {deg}°, len {len}: {e}"));
                }
                // Saturations in this span: only rsqrt on normals shorter than its range allows.
                for ((name, c1), (_, c0)) in dp.unit_counters().iter().zip(before.iter()) {
                    let s = c1.saturations - c0.saturations;
                    if s > 0 && *name != "rsqrt" {
                        problems.push(format!("{name} saturated {s}× at ψ = {deg}°, len {len}"));
                    }
                }
            }
        }
    }
    let rs = dp.rsqrt.counters().saturations;
    if rs > short {
        problems.push(format!(
            "rsqrt saturated {rs}× but only {short} interior normals were too short for its range"
        ));
    }
    problems.truncate(5);
    let mut m = Measured::judge(
        worst,
        1.0,
        "error/bound",
        problems,
        format!(
            "{spans} spans: {rec} recurrence (≤ {max_k} levels), {anti} antiparallel, {depth} depth-limit, {ends} ends-only; ε = {}; worst {worst_at}; B_node(8) = {}, B_px(8) = {}",
            g(zb.eps),
            g(zb.node(8)),
            g(zb.pixel(8))
        ),
    );
    if short > 0 {
        m.detail.push_str(&format!(
            "; note: {short} interior normals of antiparallel spans are shorter than 2^-{} and saturate rsqrt (by design: the pixel is dim, as 1/|N| does not fit {})",
            f.formats.rsqrt.int_bits, f.formats.rsqrt
        ));
    }
    m
}
