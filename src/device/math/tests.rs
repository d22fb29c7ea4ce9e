//! The fast kernels against the checked ones: values and every counter.

use super::*;
use crate::fixed::Overflow;
use crate::hw::Functional;

/// A datapath and frame of the teapot scene for the default functional section as
/// edited by `edit`.
fn setup(edit: impl Fn(&mut Functional)) -> (Datapath, Frame) {
    setup_lit(edit, None)
}

/// [`setup`] with the light's intensity and the ambient intensity replaced (`white`).
fn setup_lit(edit: impl Fn(&mut Functional), white: Option<f64>) -> (Datapath, Frame) {
    let mut func = crate::hw::DeviceFile::builtin_default().functional;
    edit(&mut func);
    let mut scene = crate::scene::builtin::build("teapot").expect("builtin scene");
    if let Some(w) = white {
        scene.ii = [w; 3];
        scene.ia = [w / 4.0; 3];
    }
    let dp = Datapath::new(&func, scene.material.n);
    let fr = Frame::new(&scene, &func, &dp);
    (dp, fr)
}

use crate::util::SplitMix64 as Rng;

/// Normals in the normal format: near-unit ones (the common case, with repeats so that
/// the memo tables hit), arbitrary in-format ones and the format's extremes.
fn normals(dp: &Datapath, rng: &mut Rng, count: usize) -> Vec<[i64; 3]> {
    let f = dp.func.formats.normal;
    let one = (1i64 << f.frac()) as f64;
    let mut out: Vec<[i64; 3]> = Vec::new();
    for i in 0..count {
        let v = match i % 8 {
            0..=4 => {
                let d = [0; 3].map(|_| rng.unit() * 2.0 - 1.0);
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
                let s = one * (0.9 + 0.2 * rng.unit()) / l;
                d.map(|c| ((c * s) as i64).clamp(f.min_raw(), f.max_raw()))
            }
            5 if !out.is_empty() => out[rng.range(0, out.len() as i64 - 1) as usize],
            6 => [0; 3].map(|_| rng.range(f.min_raw(), f.max_raw())),
            _ => [0; 3].map(|_| [f.min_raw(), 0, f.max_raw(), 1][rng.range(0, 3) as usize]),
        };
        out.push(v);
    }
    out
}

fn assert_same_counts(fast: &Math, checked: &Datapath, what: &str) {
    assert_eq!(fast.dp.unit_counters(), checked.unit_counters(), "{what}");
    assert_eq!(fast.dp.roots, checked.roots, "{what}: roots");
}

/// An edit of the functional section.
type Edit = Box<dyn Fn(&mut Functional)>;

/// The functional variants the fast paths must agree under: the default (uniform
/// rounding, constant-shift kernels), each uniform mode, a mixed one (run-time shifts),
/// narrow formats (fallbacks to the checked units, saturating or erroring).
fn variants() -> Vec<(&'static str, Edit)> {
    let all = |r: Rounding| {
        move |f: &mut Functional| {
            let x = &mut f.rounding;
            (x.interp, x.normalize, x.lighting, x.output) = (r, r, r, r);
        }
    };
    vec![
        ("default", Box::new(|_: &mut Functional| {})),
        ("truncate", Box::new(all(Rounding::Truncate))),
        ("half_up", Box::new(all(Rounding::HalfUp))),
        (
            "mixed",
            Box::new(|f: &mut Functional| {
                f.rounding.lighting = Rounding::HalfUp;
                f.rounding.normalize = Rounding::Truncate;
            }),
        ),
        (
            "narrow",
            Box::new(|f: &mut Functional| {
                f.formats.accum = "u9.8".parse().expect("format");
                f.formats.rsqrt = "u2.16".parse().expect("format");
                f.formats.znorm_recip = "u1.20".parse().expect("format");
            }),
        ),
        (
            // The lerp's multiplier shifts by 12: the run-time lerp path.
            "u12",
            Box::new(|f: &mut Functional| {
                f.formats.znorm_u = "u0.12".parse().expect("format");
            }),
        ),
        (
            "narrow_error",
            Box::new(|f: &mut Functional| {
                f.formats.rsqrt = "u2.16".parse().expect("format");
                f.overflow = Overflow::Error;
            }),
        ),
    ]
}

#[test]
fn color_and_normalize_match_the_checked_kernels() {
    let mut cases: Vec<_> = variants().into_iter().map(|(n, e)| (n, e, None)).collect();
    // A white light: the one-channel kernel.
    cases.push(("white", Box::new(|_: &mut Functional| {}), Some(200.0)));
    cases.push(("white_truncate", variants().swap_remove(1).1, Some(90.0)));
    for (name, edit, white) in cases {
        let (dp, fr) = setup_lit(edit, white);
        let mut m = Math::new(dp.clone(), &fr);
        let mut mm = Memos::new(&m, &fr);
        // The fast kernels under test are the ones these variants are meant to reach.
        match name {
            "default" | "white" => assert!(m.kernel.as_ref().is_some_and(|k| k.lin_safe())),
            _ => {}
        }
        match name {
            "mixed" => assert!(m.uniform.is_none()),
            "default" | "truncate" | "half_up" | "white" => assert!(m.uniform.is_some()),
            _ => {}
        }
        let mut checked = dp;
        let mut rng = Rng(0x5eed_0001);
        for n in normals(&m.dp, &mut rng, 6000) {
            assert_eq!(
                m.normalize(n, &mut mm),
                checked.normalize_exact(n),
                "{name} {n:?}"
            );
            assert_eq!(
                m.color(&n, &fr, &mut mm),
                checked.pixel_color(n, &fr),
                "{name} {n:?}"
            );
        }
        m.flush();
        assert_same_counts(&m, &checked, name);
    }
}

#[test]
fn lerp_node_and_plan_match_the_checked_recurrence() {
    for (name, edit) in variants() {
        let (dp, fr) = setup(edit);
        let mut m = Math::new(dp.clone(), &fr);
        let mut mm = Memos::new(&m, &fr);
        // Both lerp paths are reached: constant shifts for the 16-bit default, run-time
        // ones for the 12-bit parameter.
        match name {
            "default" | "truncate" | "half_up" | "mixed" => assert!(m.lerp_mode.is_some()),
            "u12" => assert!(m.lerp_mode.is_none() && m.lerp_ops.is_some()),
            _ => {}
        }
        let mut checked = dp;
        let mut rng = Rng(0x5eed_0002);
        let ub = checked.func.formats.znorm_u.frac();
        let ns = normals(&checked, &mut rng, 3000);
        // Exact unit ends as the sequencer has them, on a scratch datapath (ends that
        // error are skipped).
        let mut scratch = checked.clone();
        for w in ns.windows(2) {
            let (Ok(a), Ok(b)) = (scratch.normalize_exact(w[0]), scratch.normalize_exact(w[1]))
            else {
                continue;
            };
            let len = [1u32, 2, 3, 7, 16, 100, 511, 4000][rng.range(0, 7) as usize];
            let want = znorm::plan(&mut checked, &fr, a, b, len);
            assert_eq!(
                m.plan(&fr, a, b, len, &mut mm),
                want,
                "{name} plan {a:?} {b:?} {len}"
            );
            let u = rng.range(0, (1i64 << ub) - 1);
            let want = znorm::lerp(&mut checked, a, b, u);
            assert_eq!(m.lerp(a, b, u), want, "{name} lerp {a:?} {b:?} {u}");
            let r = rng.range(0, checked.func.formats.znorm_recip.max_raw());
            let want = znorm::node(&mut checked, a, b, r);
            assert_eq!(m.node(a, b, r), want, "{name} node {a:?} {b:?} {r}");
        }
        m.flush();
        assert_same_counts(&m, &checked, name);
    }
}

#[test]
fn plans_by_chain_match_for_every_cosine_and_depth() {
    // The chain memo answers every span length from one chain: sweep the cosines near 1
    // (where spans plan) at every depth limit, twice (the second pass hits the memo).
    let (dp, fr) = setup(|_| {});
    let mut m = Math::new(dp.clone(), &fr);
    let mut mm = Memos::new(&m, &fr);
    let mut checked = dp;
    let one = 1i64 << checked.func.formats.normal.frac();
    for pass in 0..2 {
        for i in 0..400i64 {
            // Two unit-ish normals at a growing angle in the x–z plane.
            let t = i as f64 * 0.004;
            let a = [0, 0, one];
            let b = [
                (t.sin() * one as f64) as i64,
                0,
                (t.cos() * one as f64) as i64,
            ];
            for len in [2u32, 3, 5, 9, 17, 33, 65, 129, 257, 1025, 1 << 15] {
                let want = znorm::plan(&mut checked, &fr, a, b, len);
                assert_eq!(
                    m.plan(&fr, a, b, len, &mut mm),
                    want,
                    "pass {pass} i {i} len {len}"
                );
            }
        }
    }
    m.flush();
    assert_same_counts(&m, &checked, "chains");
}

#[test]
fn span_memo_hits_replay_the_values_and_counts() {
    // Two lanes sharing the memo plan the same spans: the second hits and ends with the
    // values and counters of a lane computing everything itself (the checked kernels).
    'variants: for (name, edit) in variants() {
        let (dp, fr) = setup(edit);
        let mut first = Math::new(dp.clone(), &fr);
        let mut mm = Memos::new(&first, &fr);
        let mut second = first.clone();
        let mut checked = dp;
        let mut rng = Rng(0x5eed_0005);
        let ns = normals(&checked, &mut rng, 2000);
        let mut hits = 0;
        for (i, w) in ns.windows(2).enumerate() {
            let len = [0u32, 1, 2, 5, 16, 100, 511][rng.range(0, 6) as usize];
            let key = SpanKey {
                seq: i as u32,
                y: (i % 7) as u32,
                pxl: 3,
                pxr: 3 + len as i32,
            };
            let want = (|| {
                let a = checked.normalize_exact(w[0])?;
                let b = if len > 0 {
                    checked.normalize_exact(w[1])?
                } else {
                    a
                };
                Ok::<_, OverflowError>((a, b, znorm::plan(&mut checked, &fr, a, b, len)?))
            })();
            let mut got = Vec::new();
            for m in [&mut first, &mut second] {
                let (mut a, mut b) = ([0; 3], [0; 3]);
                let mut p = ZPlan {
                    levels: 9,
                    fallback: None,
                    recips: [7; MAX_LEVELS + 1],
                };
                let r = if m.span_hit(&mm, key, &mut a, &mut b, &mut p) {
                    hits += 1;
                    Ok(())
                } else {
                    m.span_plan(&fr, &mut mm, key, w[0], w[1], len, &mut a, &mut b, &mut p)
                };
                got.push(r.map(|_| (a, b, p)));
            }
            assert_eq!(got[0], want, "{name} {i}");
            assert_eq!(got[1], want, "{name} {i}");
            if want.is_err() {
                // Both lanes fail as the checked kernels do; the counts are not compared.
                continue 'variants;
            }
        }
        // Some random ends decline the fast kernels: those spans are not stored.
        match name {
            "default" => assert!(hits > 1000, "{name}: {hits} hits"),
            "truncate" | "half_up" | "mixed" => assert_eq!(hits, 0, "{name}: no memo"),
            _ => {}
        }
        assert_eq!(hits > 0, first.span_memo_applies(), "{name}");
        first.flush();
        second.flush();
        assert_same_counts(&first, &checked, name);
        assert_same_counts(&second, &checked, name);
    }
}

#[test]
fn a_proven_triangle_converts_every_pixel_of_its_box_in_range() {
    // Random planes over small boxes, near and across the formats' ends: where the proof
    // holds, every pixel converts by the bare rounding to the clamping conversion's value
    // with no saturation; both outcomes occur (the interpolator's two paths).
    let (dp, fr) = setup(|_| {});
    let m = Math::new(dp, &fr);
    let mut mm = Memos::new(&m, &fr);
    let mut rng = Rng(0x5eed_0004);
    let mut proven = [0u32; 2];
    for seq in 0..3000u32 {
        let mut s = crate::device::setup::blank_setup();
        s.class = [Class::Flat, Class::Gouraud, Class::Phong][seq as usize % 3];
        s.geom.anchor = (rng.range(0, 60), rng.range(0, 60));
        let (x0, y0) = (rng.range(0, 60), rng.range(0, 60));
        let b = (x0, x0 + rng.range(0, 12), y0, y0 + rng.range(0, 12));
        let plane = |rng: &mut Rng, conv: &Conv| {
            let span = conv.hi - conv.lo;
            let at = conv.lo + rng.range(-span / 8, span + span / 8);
            let g = rng.range(-(span >> 6), span >> 6) << conv.shift >> 4;
            Plane {
                a0: (at << conv.shift) + rng.range(-999, 999),
                gx: g + rng.range(-999, 999),
                gy: -g / 2 + rng.range(-999, 999),
            }
        };
        s.depth = plane(&mut rng, &m.zconv);
        let conv = match s.class {
            Class::Gouraud => m.cconv,
            _ => m.nconv,
        };
        for k in 0..3 {
            s.color[k] = plane(&mut rng, &m.cconv);
            s.normal[k] = plane(&mut rng, &m.nconv);
        }
        let ok = m.tri_in_range(&mut mm, seq, &s, b);
        // A second ask is the memo's answer.
        assert_eq!(m.tri_in_range(&mut mm, seq, &s, b), ok);
        proven[ok as usize] += 1;
        if !ok {
            continue;
        }
        let attrs = match s.class {
            Class::Flat => vec![],
            Class::Gouraud => s.color.to_vec(),
            Class::Phong => s.normal.to_vec(),
        };
        for y in b.2..=b.3 {
            for x in b.0..=b.1 {
                for (p, cv) in
                    std::iter::once((s.depth, m.zconv)).chain(attrs.iter().map(|&p| (p, conv)))
                {
                    let v = p.eval(s.geom.anchor, x, y);
                    let mut sat = 0;
                    let want = cv.apply(v, &mut sat);
                    assert_eq!(sat, 0, "seq {seq} ({x}, {y})");
                    assert_eq!(cv.round_bare(v as i64), want, "seq {seq} ({x}, {y})");
                }
            }
        }
    }
    assert!(proven[0] > 100 && proven[1] > 100, "{proven:?}");
}

#[test]
fn conv_matches_the_wide_rounding() {
    let mut rng = Rng(0x5eed_0003);
    for r in Rounding::ALL {
        for (shift, lo, hi) in [(16, -65536, 65535), (24, 0, 255), (0, -5, 5), (70, -3, 3)] {
            let c = Conv::new(shift, r, lo, hi);
            let mut vals: Vec<i128> = vec![0, 1, -1, i64::MAX as i128, i64::MIN as i128];
            vals.push(i64::MAX as i128 + 1);
            vals.push(i64::MIN as i128 - 1);
            vals.push(i128::MAX >> 2);
            for _ in 0..20_000 {
                let v = (rng.next_u64() as i64 >> rng.range(0, 63)) as i128;
                vals.push(v);
                vals.push(v << rng.range(0, 40));
            }
            for v in vals {
                let q = round_shift(v, shift, r);
                let want = q.clamp(lo as i128, hi as i128) as i64;
                let mut sat = 0;
                assert_eq!(c.apply(v, &mut sat), want, "{r} {shift} {v}");
                assert_eq!(sat, (want as i128 != q) as u64, "{r} {shift} {v} sat");
            }
        }
    }
}
