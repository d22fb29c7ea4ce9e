//! Unit-level sets: corner cases and seeded constrained-random stimulus for each unit, driven
//! through the shared fixed-point kernels directly (no device, so no cycle stamps). The words
//! use the same layouts as the scene-driven streams (lane 0; `tri` is the case number).

use std::path::Path;

use glam::DVec3;

use crate::fixed::round::round_shift;
use crate::scene::screen::{ScreenTri, ScreenVertex};
use crate::shade::datapath::{Datapath, PowUnit};
use crate::shade::frame::Frame;
use crate::shade::setup::{setup, SetupCounters};
use crate::shade::{znorm, Class, ClassifierKind, Method, Normalize, ShadeConfig};

use super::gen::{
    fallback_code, level_steps, load_scene, parse_device, prepare_dir, spec_x, write_manifest,
    write_streams, Words,
};
use super::layout::Widths;
use super::{Manifest, SplitMix64, VectorError, CHECKSUM, SCHEMA_VERSION};

/// Pixels of the longest unit-level span.
pub const LONGEST_SPAN: i64 = 4096;
/// The largest specular exponent exercised (the exact pow unit's documented limit).
pub const LARGEST_N: u32 = 1_000_000;
/// Node-unit cases taken from the planned spans (a few hundred spans' worth).
pub const NODE_CASES: usize = 2000;
/// Random cases per unit.
pub const RANDOM_CASES: usize = 200;

/// A setup case: snapped vertices, raw depths, normals.
type SetupCase = ([(i64, i64); 3], [i64; 3], [DVec3; 3]);

fn w(v: &[i64]) -> (u64, Vec<i128>) {
    (0, v.iter().map(|&x| x as i128).collect())
}

fn class_code(c: Class) -> i64 {
    match c {
        Class::Flat => 0,
        Class::Gouraud => 1,
        Class::Phong => 2,
    }
}

/// A random unit-ish direction (IEEE sqrt only).
fn dir(r: &mut SplitMix64, front: bool) -> DVec3 {
    loop {
        let v = DVec3::new(
            r.range(-1000, 1000) as f64,
            r.range(-1000, 1000) as f64,
            r.range(if front { 0 } else { -1000 }, 1000) as f64,
        );
        let l = v.length();
        if l > 100.0 && l <= 1000.0 {
            return v / l;
        }
    }
}

/// Generates the unit-level set for the device in `dev_text` into `out`; `scene` supplies the
/// per-frame constants (light, material).
pub fn generate_units(
    dev_text: &str,
    dev_source: &str,
    scene_name: &str,
    seed: u64,
    out: &Path,
) -> Result<Manifest, VectorError> {
    let dev = parse_device(dev_text, dev_source)?;
    let func = dev.functional.clone();
    let scene = load_scene(scene_name, (64, 64))?;
    let mut dp = Datapath::new(&func, scene.material.n);
    let fr = Frame::new(&scene, &func, &dp);
    let f = func.formats;
    let g = func.gradient_extra_bits;
    let sb = func.subpixel_bits;
    let mut rng = SplitMix64(seed);
    let mut streams: Vec<(String, Words, bool)> = Vec::new();

    // Setup: random small triangles, a sliver, guard-band corners, flat and wide-normal ones.
    let (mut si, mut so): (Words, Words) = (Vec::new(), Vec::new());
    let cfg = ShadeConfig {
        method: Method::Adaptive,
        normalize: Normalize::Exact,
        classifier: ClassifierKind::Thesis,
    };
    let one = 1i64 << sb;
    let gb = func.guard_band_px << sb;
    let zmax = f.depth.max_raw();
    let zf = (1u64 << f.depth.frac()) as f64;
    let mut tris: Vec<SetupCase> = vec![
        (
            [(0, 0), (64 * one, one), (one, 2 * one)],
            [0, zmax / 2, zmax],
            [DVec3::Z; 3],
        ),
        (
            [(-gb, -gb), (gb, -gb), (gb, gb)],
            [zmax, 0, zmax / 3],
            [DVec3::X, DVec3::Y, DVec3::Z],
        ),
        (
            [
                (3 * one, 3 * one),
                (40 * one + 5, 9 * one + 3),
                (7 * one, 50 * one + 1),
            ],
            [100, 200, 300],
            [DVec3::new(0.6, 0.0, 0.8); 3],
        ),
        (
            [(0, 0), (20 * one, 0), (0, 20 * one)],
            [0, 0, 0],
            [
                DVec3::new(-0.8, 0.0, 0.6),
                DVec3::new(0.8, 0.0, 0.6),
                DVec3::Z,
            ],
        ),
    ];
    for _ in 0..RANDOM_CASES {
        let mut v = [0; 3].map(|_| (rng.range(0, 64 * one), rng.range(0, 64 * one)));
        let a2 = crate::geom::area2(&v);
        if a2 == 0 {
            continue;
        }
        if a2 < 0 {
            v.swap(1, 2);
        }
        let z = [0; 3].map(|_| rng.range(0, zmax));
        let n = [0; 3].map(|_| dir(&mut rng, true));
        tris.push((v, z, n));
    }
    let mut sc = SetupCounters::default();
    for (i, (v, z, n)) in tris.iter().enumerate() {
        let vx = |k: usize| ScreenVertex {
            x: v[k].0,
            y: v[k].1,
            z: z[k] as f64 / zf,
            normal: n[k],
        };
        let face = (n[0] + n[1] + n[2]).normalize_or_zero();
        let t = ScreenTri {
            v: [vx(0), vx(1), vx(2)],
            face_normal: if face == DVec3::ZERO { DVec3::Z } else { face },
            source: i as u32,
        };
        let q = |d: DVec3| crate::shade::frame::quantize3(d, f.normal, func.rounding.input);
        let mut word = vec![0, i as i64];
        for k in 0..3 {
            let nq = q(n[k]);
            word.extend([v[k].0, v[k].1, z[k], nq[0], nq[1], nq[2]]);
        }
        word.extend(q(t.face_normal));
        si.push(w(&word));
        let s = setup(&mut dp, &fr, &t, sb, &cfg, &mut sc)?;
        let planes = if s.class == Class::Phong {
            s.normal
        } else {
            s.color
        };
        let mut o = vec![0, i as i64, class_code(s.class)];
        o.extend(s.flat.map(|c| c as i64));
        for p in std::iter::once(s.depth).chain(planes) {
            o.extend([p.a0, p.gx, p.gy]);
        }
        so.push(w(&o));
    }
    streams.push(("setup.in".into(), si, false));
    streams.push(("setup.out".into(), so, false));

    // Interpolator: rounding ties, saturation at both ends, the longest span, random spans.
    let (mut ii, mut io): (Words, Words) = (Vec::new(), Vec::new());
    let (nmin, nmax) = (f.normal.min_raw(), f.normal.max_raw());
    let cmax = 255i64 << f.color.frac();
    let half = 1i64 << (g - 1);
    // (class, start[4], gx[4], len)
    let mut spans: Vec<(Class, [i64; 4], [i64; 4], i64)> = vec![
        (
            Class::Gouraud,
            [half, half, 3 * half, 5 * half],
            [1 << g; 4],
            16,
        ),
        (
            Class::Phong,
            [-half, -(1 << g) * 3, nmax << g, nmin << g],
            [1 << g, 1 << g, 1 << g, -(1 << g)],
            8,
        ),
        (
            Class::Gouraud,
            [(zmax - 4) << g, (cmax - 4) << g, 10 << g, 0],
            [1 << g, 1 << (g + 2), -(3 << g), 7],
            12,
        ),
        (
            Class::Phong,
            [0, nmin << g, 0, nmax << g],
            [
                (zmax << g) / LONGEST_SPAN + 1,
                ((nmax - nmin) << g) / LONGEST_SPAN + 3,
                1,
                -(((nmax - nmin) << g) / LONGEST_SPAN) - 3,
            ],
            LONGEST_SPAN,
        ),
    ];
    for _ in 0..RANDOM_CASES {
        let class = if rng.range(0, 1) == 0 {
            Class::Gouraud
        } else {
            Class::Phong
        };
        let len = rng.range(1, 24);
        let (lo, hi) = if class == Class::Gouraud {
            (0, cmax)
        } else {
            (nmin, nmax)
        };
        let margin = (hi - lo) / 16;
        let mut st = [0i64; 4];
        let mut gx = [0i64; 4];
        st[0] = rng.range(-(zmax / 16), zmax + zmax / 16) << g | rng.range(0, (1 << g) - 1);
        gx[0] = rng.range(-(zmax << g) / 64, (zmax << g) / 64);
        for k in 1..4 {
            st[k] = rng.range(lo - margin, hi + margin) << g | rng.range(0, (1 << g) - 1);
            gx[k] = rng.range(-((hi - lo) << g) / 32, ((hi - lo) << g) / 32);
        }
        spans.push((class, st, gx, len));
    }
    let ri = func.rounding.interp;
    let rc = |v: i128, s: u32, lo: i64, hi: i64| {
        round_shift(v, s, ri).clamp(lo as i128, hi as i128) as i64
    };
    for (i, (class, st, gx, len)) in spans.iter().enumerate() {
        let mut word = vec![0, i as i64, 0, 0, len - 1, 1, class_code(*class)];
        word.extend(st);
        word.extend(gx);
        ii.push(w(&word));
        for x in 0..*len {
            let v = [0, 1, 2, 3].map(|k| st[k] as i128 + gx[k] as i128 * x as i128);
            let z = rc(v[0], g, 0, zmax);
            let mut o = vec![0, i as i64, x, 0, z];
            if *class == Class::Gouraud {
                let c = [1, 2, 3].map(|k| rc(v[k], g + f.color.frac(), 0, 255));
                o.extend(c);
                o.extend([0, 0, 0, 0]);
            } else {
                o.extend([0, 0, 0]);
                o.extend([1, 2, 3].map(|k| rc(v[k], g, nmin, nmax)));
                o.push((crate::device::F_LIGHT | crate::device::F_EXACT) as i64);
            }
            io.push(w(&o));
        }
    }
    streams.push(("interpolator.in".into(), ii, false));
    streams.push(("interpolator.out".into(), io, false));

    // Normaliser: zero and extreme vectors (rsqrt saturation), axes, random lengths.
    let (mut ni, mut no): (Words, Words) = (Vec::new(), Vec::new());
    let onen = 1i64 << f.normal.frac();
    let mut ns: Vec<[i64; 3]> = vec![
        [0, 0, 0],
        [nmin, nmin, nmin],
        [nmax, nmax, nmax],
        [onen, 0, 0],
        [0, -onen, 0],
        [0, 0, 1],
        [1, 1, 1],
    ];
    for _ in 0..RANDOM_CASES {
        let d = dir(&mut rng, false);
        let s = rng.range(1, 8) as f64 / 4.0;
        ns.push(crate::shade::frame::quantize3(
            d * s,
            f.normal,
            func.rounding.input,
        ));
    }
    for (i, n) in ns.iter().enumerate() {
        ni.push(w(&[0, i as i64, 0, 0, n[0], n[1], n[2]]));
        let u = dp.normalize_exact(*n)?;
        no.push(w(&[0, i as i64, 0, 0, u[0], u[1], u[2]]));
    }
    streams.push(("normalizer.in".into(), ni, false));
    streams.push(("normalizer.out".into(), no, false));

    // z-recurrence: spans covering every fallback, and the level steps they run.
    let (mut zi, mut zo, mut li, mut lo_): (Words, Words, Words, Words) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let unit = |d: DVec3, dp: &mut Datapath| -> Result<[i64; 3], VectorError> {
        let q = crate::shade::frame::quantize3(d, f.normal, func.rounding.input);
        Ok(dp.normalize_exact(q)?)
    };
    let mut zs: Vec<(DVec3, DVec3, i64)> = vec![
        (DVec3::Z, DVec3::X, 0),
        (DVec3::Z, DVec3::X, 1),
        (DVec3::Z, -DVec3::Z, 40),
        (DVec3::Z, DVec3::X, 2),
        (DVec3::Z, DVec3::new(0.0, 1.0, 1.0).normalize(), 3),
        (DVec3::Z, DVec3::Z, 30),
        (DVec3::X, DVec3::new(-0.5, 0.0, 0.8660254037844386), 63),
        (
            DVec3::Z,
            DVec3::new(1.0, 0.0, 1.0).normalize(),
            LONGEST_SPAN - 1,
        ),
    ];
    for _ in 0..RANDOM_CASES {
        let a = dir(&mut rng, true);
        let b = dir(&mut rng, true);
        zs.push((a, b, rng.range(2, 255)));
    }
    for (i, (a, b, len)) in zs.iter().enumerate() {
        let (na, nb) = (unit(*a, &mut dp)?, unit(*b, &mut dp)?);
        let mut word = vec![0, i as i64, 0, 0, *len];
        word.extend(na);
        word.extend(nb);
        zi.push(w(&word));
        let plan = znorm::plan(&mut dp, &fr, na, nb, *len as u32)?;
        zo.push((
            0,
            vec![
                0,
                i as i128,
                0,
                0,
                *len as i128,
                plan.levels as i128,
                fallback_code(plan.fallback),
            ],
        ));
        for s in level_steps(&mut dp, &fr, na, nb, *len as u32)? {
            li.push((0, vec![0, i as i128, 0, s[0], s[1], s[2]]));
            lo_.push((0, vec![0, i as i128, 0, s[0], s[3], s[4], s[5]]));
        }
    }
    // Isolated level steps over the whole z range, including both ends.
    let zmaxr = f.znorm_z.max_raw();
    let mut lz: Vec<i64> = vec![
        0,
        1,
        zmaxr,
        2 << f.znorm_z.frac(),
        (2 << f.znorm_z.frac()) - 1,
    ];
    for _ in 0..RANDOM_CASES {
        lz.push(rng.range(0, zmaxr));
    }
    for (j, z) in lz.iter().enumerate() {
        let i = (zs.len() + j) as i128;
        let r = dp.zrecip.recip(*z)?;
        let zn = znorm::z_next(&mut dp, *z)?;
        li.push((0, vec![0, i, 0, 1, 0, *z as i128]));
        lo_.push((
            0,
            vec![
                0,
                i,
                0,
                1,
                zn as i128,
                r as i128,
                znorm::reached(&fr, zn) as i128,
            ],
        ));
    }
    // The node unit alone: every node (l + r)·(1/z_k) of the spans' plans, coarse to fine,
    // and sums at both ends of the normal range.
    let (mut ni_, mut no_): (Words, Words) = (Vec::new(), Vec::new());
    let mut node_case = |i: i128, k: i64, l: [i64; 3], r: [i64; 3], wv: i64, dp: &mut Datapath| {
        let n = znorm::node(dp, l, r, wv)?;
        let mut a = vec![0, i, 0, k as i128];
        a.extend(l.iter().chain(&r).map(|&c| c as i128));
        a.push(wv as i128);
        ni_.push((0, a));
        let mut b = vec![0, i, 0, k as i128];
        b.extend(n.iter().map(|&c| c as i128));
        no_.push((0, b));
        Ok::<(), VectorError>(())
    };
    let wmax = f.znorm_recip.max_raw();
    for (j, (l, r, wv)) in [
        ([nmax; 3], [nmax; 3], wmax),
        ([nmin; 3], [nmin; 3], wmax),
        ([nmax, nmin, 0], [nmax, nmin, 1], 1),
        ([0; 3], [0; 3], 0),
    ]
    .into_iter()
    .enumerate()
    {
        node_case(j as i128, 1, l, r, wv, &mut dp)?;
    }
    let mut taken = 0usize;
    for (i, (a, b, len)) in zs.iter().enumerate() {
        let (na, nb) = (unit(*a, &mut dp)?, unit(*b, &mut dp)?);
        let plan = znorm::plan(&mut dp, &fr, na, nb, *len as u32)?;
        // The longest span's thousands of nodes add nothing the shorter ones do not cover.
        if plan.fallback.is_some() || *len > 255 || taken > NODE_CASES {
            continue;
        }
        let k = plan.levels;
        let n = 1usize << k;
        let mut nodes = vec![[0i64; 3]; n + 1];
        nodes[0] = na;
        nodes[n] = nb;
        for level in 1..=k {
            let step = 1usize << (k - level);
            let wv = plan.recips[level as usize];
            let mut pos = step;
            while pos < n {
                let (l, r) = (nodes[pos - step], nodes[pos + step]);
                node_case(i as i128, level as i64, l, r, wv, &mut dp)?;
                taken += 1;
                nodes[pos] = znorm::node(&mut dp, l, r, wv)?;
                pos += 2 * step;
            }
        }
    }
    streams.push(("znorm_node.in".into(), ni_, false));
    streams.push(("znorm_node.out".into(), no_, false));
    streams.push(("znorm_span.in".into(), zi, false));
    streams.push(("znorm_span.out".into(), zo, false));
    streams.push(("znorm_level.in".into(), li, false));
    streams.push(("znorm_level.out".into(), lo_, false));

    // Lighting: the light and half vectors (largest specular), back-facing, random normals.
    let (mut gi, mut go): (Words, Words) = (Vec::new(), Vec::new());
    let mut ls: Vec<[i64; 3]> = vec![
        fr.l,
        fr.h,
        fr.l.map(|c| -c),
        [0, 0, onen],
        [0, 0, 0],
        [nmax, nmax, nmax],
    ];
    for _ in 0..RANDOM_CASES {
        ls.push(unit(dir(&mut rng, true), &mut dp)?);
    }
    for (i, n) in ls.iter().enumerate() {
        gi.push(w(&[0, i as i64, 0, 0, n[0], n[1], n[2]]));
        let (c, skipped) = dp.pixel_color(*n, &fr)?;
        go.push(w(&[
            0,
            i as i64,
            0,
            0,
            c[0] as i64,
            c[1] as i64,
            c[2] as i64,
            (!skipped) as i64,
        ]));
    }
    // Diffuse and specular apart, on the same normals.
    let (mut dfi, mut dfo, mut spi, mut spo): (Words, Words, Words, Words) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, n) in ls.iter().enumerate() {
        dfi.push(w(&[0, i as i64, 0, 0, n[0], n[1], n[2]]));
        spi.push(w(&[0, i as i64, 0, 0, n[0], n[1], n[2]]));
        let d = dp.dot.dot(*n, fr.l)?.max(0);
        let mut o = vec![0, i as i64, 0, 0, d];
        for c in 0..3 {
            let a = dp.kd_mul.mul(fr.kd_ii[c], d)?;
            o.push(dp.acc.add(fr.amb[c], a)?);
        }
        dfo.push(w(&o));
        let x = spec_x(&mut dp, &fr, *n)?;
        let skip = matches!(fr.skip_below, Some(t) if x <= t);
        spo.push(w(&[0, i as i64, 0, 0, x, skip as i64]));
    }
    streams.push(("diffuse.in".into(), dfi, false));
    streams.push(("diffuse.out".into(), dfo, false));
    streams.push(("specular.in".into(), spi, false));
    streams.push(("specular.out".into(), spo, false));
    streams.push(("frame.const".into(), super::gen::frame_const(&fr), false));
    streams.push(("lighting.in".into(), gi, false));
    streams.push(("lighting.out".into(), go, false));

    // Pow: n = 1, 2, the scene's n and the largest n; x at 0, 1, just below 1, random.
    let (mut pi, mut po): (Words, Words) = (Vec::new(), Vec::new());
    let pone = dp.pow_one();
    let mut case = 0i64;
    for n in [1, 2, scene.material.n, LARGEST_N] {
        let mut pu = PowUnit::new(&func, n, func.pow);
        let mut xs: Vec<i64> = vec![
            0,
            1,
            pone / 2,
            pone - 64,
            pone - 16,
            pone - 4,
            pone - 1,
            pone,
        ];
        for _ in 0..RANDOM_CASES / 4 {
            xs.push(rng.range(0, pone));
            xs.push(pone - rng.range(0, 256).min(pone));
        }
        for x in xs {
            pi.push(w(&[0, case, 0, 0, n as i64, x]));
            po.push(w(&[0, case, 0, 0, pu.pow(x)]));
            case += 1;
        }
    }
    // The scene's pow inputs, as the lighting unit forms them from the lighting cases.
    let mut pu = PowUnit::new(&func, scene.material.n, func.pow);
    for n in &ls {
        let x = spec_x(&mut dp, &fr, *n)?;
        pi.push(w(&[0, case, 0, 0, scene.material.n as i64, x]));
        po.push(w(&[0, case, 0, 0, pu.pow(x)]));
        case += 1;
    }
    streams.push(("pow.in".into(), pi, false));
    streams.push(("pow.out".into(), po, false));

    // Depth test: fragments on an 8×8 patch in order, ties (LESS rejects equal), 0 and max.
    let (mut di, mut dout): (Words, Words) = (Vec::new(), Vec::new());
    let mut buf = vec![u32::MAX; 64];
    let mut frags: Vec<(i64, i64, i64)> =
        vec![(0, 0, zmax), (0, 0, zmax), (0, 0, 0), (0, 0, 0), (7, 7, 1)];
    for _ in 0..RANDOM_CASES {
        let z = if rng.range(0, 3) == 0 {
            rng.range(0, 4)
        } else {
            rng.range(0, zmax)
        };
        frags.push((rng.range(0, 7), rng.range(0, 7), z));
    }
    for (i, (x, y, z)) in frags.iter().enumerate() {
        let c = [0; 3].map(|_| rng.range(0, 255));
        di.push(w(&[0, i as i64, *x, *y, *z, c[0], c[1], c[2]]));
        let idx = (*y * 8 + *x) as usize;
        let pass = (*z as u32) < buf[idx];
        if pass {
            buf[idx] = *z as u32;
        }
        dout.push(w(&[0, i as i64, *x, *y, *z, c[0], c[1], c[2], pass as i64]));
    }
    streams.push(("depth.in".into(), di, false));
    streams.push(("depth.out".into(), dout, false));

    // Setup's plane divider alone: ties of both signs, saturating quotients, the extreme
    // operands, random operands over the whole width and random realistic ones.
    let (nw, dwid) = crate::rtl::div_widths(&func);
    let (nlo, nhi) = (-(1i128 << (nw - 1)), (1i128 << (nw - 1)) - 1);
    let dhi = (1i128 << dwid) - 1;
    let mut divs: Vec<(i128, i128)> = vec![
        (0, 1),
        (1, 2),
        (3, 2),
        (5, 2),
        (-1, 2),
        (-3, 2),
        (-5, 2),
        (7, 14),
        (-7, 14),
        (nhi, 1),
        (nlo, 1),
        (nhi, dhi),
        (nlo, dhi),
        (i64::MAX as i128, 1),
        (i64::MIN as i128, 1),
        (i64::MAX as i128 + 1, 1),
        (i64::MIN as i128 - 1, 1),
    ];
    let wide = |r: &mut SplitMix64, bits: u32| -> i128 {
        let v = ((r.next_u64() as i128) << 64) | r.next_u64() as i128;
        v >> (128 - bits)
    };
    for k in 0..RANDOM_CASES {
        let den = (wide(&mut rng, dwid + 1).abs() >> rng.range(0, dwid as i64 - 1)).max(1);
        let num = wide(&mut rng, nw) >> rng.range(0, nw as i64 - 2);
        divs.push((num, den));
        if k % 4 == 0 {
            // A tie: an odd multiple of half an even divisor.
            let d = (den | 1) * 2;
            let q = (rng.range(-1000, 1000) * 2 + 1) as i128;
            divs.push((q * (d / 2), d.min(dhi & !1)));
        }
    }
    let (mut vi, mut vo): (Words, Words) = (Vec::new(), Vec::new());
    let pmax = crate::shade::plane::PLANE_MAX as i128;
    for (i, (n, d)) in divs.iter().enumerate() {
        if *d < 1 || *d > dhi || *n < nlo || *n > nhi {
            continue;
        }
        let (q, _) = crate::fixed::round::div_round(*n, *d, func.rounding.setup);
        vi.push((0, vec![0, i as i128, *n, *d]));
        vo.push((0, vec![0, i as i128, q.clamp(-pmax - 1, pmax)]));
    }
    streams.push(("div.in".into(), vi, false));
    streams.push(("div.out".into(), vo, false));

    prepare_dir(out, dev_text)?;
    let wd = Widths::new(&func);
    let (infos, files) = write_streams(out, &wd, &streams)?;
    let cases: u64 = infos
        .iter()
        .filter(|s| s.name.ends_with(".in"))
        .map(|s| s.words)
        .sum();
    let m = Manifest {
        schema_version: SCHEMA_VERSION,
        kind: "units".into(),
        generator: format!("shadesim {}", env!("CARGO_PKG_VERSION")),
        scene: scene_name.to_string(),
        size: [64, 64],
        method: None,
        method_label: String::new(),
        seed: Some(seed),
        device_file: "device.json".into(),
        device_name: dev.name.clone(),
        device_source: dev_source.to_string(),
        functional: func,
        cycles: None,
        triangles: tris.len() as u64,
        fragments: cases,
        checksum_algorithm: CHECKSUM.into(),
        streams: infos,
        files,
    };
    write_manifest(out, &m)?;
    Ok(m)
}
