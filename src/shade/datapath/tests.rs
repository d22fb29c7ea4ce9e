//! The fused kernels against the checked units: values and every counter.

use super::*;
use crate::fixed::mode::{HalfEven, HalfUp, Trunc};

#[test]
fn const_rounding_equals_the_rounder() {
    fn check<R: RoundMode>() {
        let (u, o) = (
            Rounder::new(UNIT_SHIFT, R::MODE),
            Rounder::new(OUT_SHIFT, R::MODE),
        );
        let mut vals: Vec<i64> = (-300_000..300_000).collect();
        for k in 0..62 {
            for d in -2..=2 {
                vals.push((1i64 << k) + d);
                vals.push(-(1i64 << k) + d);
                vals.push((3i64 << k) / 2 + d);
            }
        }
        for v in vals {
            assert_eq!(
                round_const::<R, UNIT_SHIFT>(v),
                u.round(v),
                "{} {v}",
                R::MODE
            );
            assert_eq!(
                round_const::<R, OUT_SHIFT>(v),
                o.round(v),
                "{} {v}",
                R::MODE
            );
        }
    }
    check::<Trunc>();
    check::<HalfUp>();
    check::<HalfEven>();
}

#[test]
fn memo_words_round_trip() {
    for c in [
        [0, 0, 0],
        [1, 2, 3],
        [(1 << 20) - 1, 0, 77],
        [5, (1 << 20) - 1, 1 << 19],
    ] {
        for ev in 0..8 {
            let e = memo_pack3(c, ev);
            assert_ne!(e, 0);
            assert_eq!(memo_unpack3(e), c);
            assert_eq!((e >> 1) & 7, ev);
        }
    }
    assert_eq!(memo_pack3([1 << 20, 0, 0], 0), 0);
    assert_eq!(memo_pack3([-1, 0, 0], 0), 0);
    assert_eq!(memo_pack(5, 1) >> 2, 5);
    assert_eq!(memo_pack(1 << 29, 0), 0);
}

#[test]
fn default_frame_kernel_is_uniform_and_linear_safe() {
    // The default device file takes the fastest path; the proof itself is exercised by the
    // golden renders with narrow formats (where it fails and the checked path runs).
    let func = crate::hw::DeviceFile::builtin_default().functional;
    let scene = crate::scene::builtin::build("teapot").expect("builtin scene");
    let dp = Datapath::new(&func, scene.material.n);
    let fr = Frame::new(&scene, &func, &dp);
    let k = dp
        .pixel_kernel(&fr)
        .expect("default formats have the fused kernel");
    assert!(k.lin_safe());
    assert_eq!(k.uniform_rounding(), Some(func.rounding.lighting));
}
