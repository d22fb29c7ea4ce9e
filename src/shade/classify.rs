//! The adaptive Gouraud/Phong classifier (M2) and its cone extension.

use crate::fixed::OverflowError;

use super::datapath::Datapath;
use super::frame::Frame;
use super::{Class, ClassifierKind};

/// What the classifier saw, for reports and debugging.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decision {
    /// The class chosen.
    pub class: Class,
    /// The nine thesis inequalities all held.
    pub thesis_gouraud: bool,
    /// The cone test asked for Phong (only evaluated with [`ClassifierKind::Cone`]).
    pub cone_phong: bool,
}

/// Classifies one triangle.
///
/// `vn` are the quantised vertex normals, `face` the quantised unit face normal, `colors` the
/// three vertex colours (colour format). Flat if the colours are identical; else Gouraud if
/// for every vertex pair |Ni·N − Nj·N| ≤ μ, |Ni·H − Nj·H| ≤ q and |Ni·L − Nj·L| ≤ ρ (dot
/// products in the dot format; N·H clamped from below at the frame's zero-specular threshold,
/// since every N·H under it gives the same, zero, specular term); else Phong. The cone variant also sends a triangle to Phong
/// when [`cone_gain`] shows a highlight inside the normals' cone that the vertices miss.
pub fn classify(
    dp: &mut Datapath,
    fr: &Frame,
    vn: &[[i64; 3]; 3],
    face: [i64; 3],
    colors: &[[i64; 3]; 3],
    kind: ClassifierKind,
) -> Result<Decision, OverflowError> {
    if colors[0] == colors[1] && colors[1] == colors[2] {
        return Ok(Decision {
            class: Class::Flat,
            thesis_gouraud: true,
            cone_phong: false,
        });
    }
    let (a, b, c) = match dots_try(dp, fr, vn, face) {
        Some(v) => v,
        None => dots(dp, fr, vn, face)?,
    };
    let ok = |v: &[i64; 3], t: i64| {
        (v[0] - v[1]).abs() <= t && (v[0] - v[2]).abs() <= t && (v[1] - v[2]).abs() <= t
    };
    let thesis_gouraud = ok(&a, fr.mu) && ok(&b, fr.q) && ok(&c, fr.rho);
    let cone_phong = kind == ClassifierKind::Cone && cone_gain(dp, fr, vn) >= 0.5;
    let class = if thesis_gouraud && !cone_phong {
        Class::Gouraud
    } else {
        Class::Phong
    };
    Ok(Decision {
        class,
        thesis_gouraud,
        cone_phong,
    })
}

/// The classifier's nine dot products N·F, max(N·H, zero threshold), N·L on the checked unit.
type Dots = ([i64; 3], [i64; 3], [i64; 3]);

/// [`classify`]'s dot products through the checked unit (counted per operation).
fn dots(
    dp: &mut Datapath,
    fr: &Frame,
    vn: &[[i64; 3]; 3],
    face: [i64; 3],
) -> Result<Dots, OverflowError> {
    let mut a = [0i64; 3];
    let mut b = [0i64; 3];
    let mut c = [0i64; 3];
    for i in 0..3 {
        a[i] = dp.dot.dot(vn[i], face)?;
        // N·H as the specular path sees it: at or below the zero threshold the term is 0.
        b[i] = dp.dot.dot(vn[i], fr.h)?.max(fr.spec_zero_below);
        c[i] = dp.dot.dot(vn[i], fr.l)?;
    }
    Ok((a, b, c))
}

/// [`dots`] on the unit's i64 output stage: where all nine results are in range (the checked
/// unit neither saturates nor errors), the same values, with the same counts added to the unit
/// at once; `None`, with nothing counted, otherwise.
#[inline]
fn dots_try(dp: &mut Datapath, fr: &Frame, vn: &[[i64; 3]; 3], face: [i64; 3]) -> Option<Dots> {
    let op = dp.dot.fast_op()?;
    let (mut ok, mut inexact) = (true, 0u64);
    let mut dot = |x: [i64; 3], y: [i64; 3]| {
        op.apply(
            x[0] * y[0] + x[1] * y[1] + x[2] * y[2],
            &mut ok,
            &mut inexact,
        )
    };
    let mut a = [0i64; 3];
    let mut b = [0i64; 3];
    let mut c = [0i64; 3];
    for i in 0..3 {
        a[i] = dot(vn[i], face);
        b[i] = dot(vn[i], fr.h).max(fr.spec_zero_below);
        c[i] = dot(vn[i], fr.l);
    }
    if !ok {
        return None;
    }
    dp.dot.add_fast_counts(&crate::fixed::Counters {
        ops: 9,
        saturations: 0,
        inexact,
    });
    Some((a, b, c))
}

/// How much brighter, in output LSBs of the brightest channel, the specular term can get
/// inside the triangle than at its brightest vertex: `ks·Ii_max·(m^n − b^n)`, where `b` is the
/// largest vertex N·H and `m` the largest N·H over the cone of directions spanned by the three
/// vertex normals (1 when H lies inside the cone; otherwise the best point of its three
/// boundary arcs). Evaluated in IEEE f64 on the quantised vectors (+ − × ÷ √ and the pure-Rust
/// `libm` pow only), so it is the same on every machine. Blinn only; with Phong specular the
/// reflection vector takes H's role.
pub fn cone_gain(dp: &Datapath, fr: &Frame, vn: &[[i64; 3]; 3]) -> f64 {
    let fnm = dp.func.formats.normal;
    let to = |v: [i64; 3]| [fnm.to_f64(v[0]), fnm.to_f64(v[1]), fnm.to_f64(v[2])];
    let unit = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if l > 0.0 {
            [v[0] / l, v[1] / l, v[2] / l]
        } else {
            v
        }
    };
    let n = [unit(to(vn[0])), unit(to(vn[1])), unit(to(vn[2]))];
    let h = unit(to(fr.h));
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let b = dot(n[0], h).max(dot(n[1], h)).max(dot(n[2], h));
    // H inside the cone: H = αNa + βNb + γNc with α, β, γ ≥ 0 (Cramer's rule).
    let det = dot(n[0], cross(n[1], n[2]));
    let inside = if det.abs() > 1e-12 {
        let al = dot(h, cross(n[1], n[2])) / det;
        let be = dot(n[0], cross(h, n[2])) / det;
        let ga = dot(n[0], cross(n[1], h)) / det;
        al >= 0.0 && be >= 0.0 && ga >= 0.0
    } else {
        false
    };
    let m = if inside {
        1.0
    } else {
        let mut m = b;
        for (p, q) in [(n[0], n[1]), (n[1], n[2]), (n[2], n[0])] {
            // Best point of the arc p→q: H projected on span(p, q), if it falls between them.
            let c = dot(p, q);
            let den = 1.0 - c * c;
            if den <= 1e-12 {
                continue;
            }
            let (hp, hq) = (dot(h, p), dot(h, q));
            let s = (hp - c * hq) / den;
            let t = (hq - c * hp) / den;
            if s >= 0.0 && t >= 0.0 {
                let v = [
                    s * p[0] + t * q[0],
                    s * p[1] + t * q[1],
                    s * p[2] + t * q[2],
                ];
                let len = dot(v, v).sqrt();
                if len > 0.0 {
                    m = m.max(dot(v, h) / len);
                }
            }
        }
        m
    };
    let n_exp = fr.n as f64;
    let b = b.clamp(0.0, 1.0);
    let m = m.clamp(0.0, 1.0);
    fr.ks_ii_max * (libm::pow(m, n_exp) - libm::pow(b, n_exp))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::Counters;
    use crate::hw::Functional;
    use crate::scene::builtin::build;

    #[test]
    fn fused_dots_equal_the_checked_dots() {
        let scene = build("teapot").expect("built-in scene");
        let err = Functional {
            overflow: crate::fixed::Overflow::Error,
            ..Functional::default()
        };
        for func in [Functional::default(), err] {
            let dp = Datapath::new(&func, scene.material.n);
            let fr = Frame::new(&scene, &func, &dp);
            let fnm = func.formats.normal;
            let mut seed = 0x1234_5678_9abc_def1u64;
            let mut next = || {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                seed
            };
            let (mut fast, mut slow) = (0, 0);
            for k in 0..20_000 {
                // Unit-ish normals (in range), and raw values over the whole normal format
                // (dot products beyond the dot format: saturation or error).
                let span = if k % 2 == 0 {
                    fnm.one_raw().expect("normal format holds 1") / 2
                } else {
                    fnm.max_raw()
                };
                let mut comp = || (next() % (2 * span as u64 + 1)) as i64 - span;
                let vn = [
                    [comp(), comp(), comp()],
                    [comp(), comp(), comp()],
                    [comp(), comp(), comp()],
                ];
                let face = [comp(), comp(), comp()];
                let (mut a, mut b) = (dp.clone(), dp.clone());
                let want = dots(&mut a, &fr, &vn, face);
                match dots_try(&mut b, &fr, &vn, face) {
                    Some(got) => {
                        assert_eq!(Ok(got), want);
                        fast += 1;
                    }
                    None => {
                        assert_eq!(b.dot.counters(), Counters::default());
                        slow += 1;
                    }
                }
                if want.is_ok() {
                    // A declined fused path is followed by the checked one: same counts.
                    if b.dot.counters() == Counters::default() {
                        dots(&mut b, &fr, &vn, face).expect("same as the first run");
                    }
                    assert_eq!(a.dot.counters(), b.dot.counters());
                }
            }
            assert!(fast > 1_000 && slow > 1_000, "{fast} {slow}");
        }
    }
}
