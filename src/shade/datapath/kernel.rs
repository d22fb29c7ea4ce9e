//! The per-pixel Phong kernels fused for one frame: every unit's i64 constants, ranges
//! checked once per kernel, the memo and i64 paths; each declines to the checked kernel.

use super::*;

/// The per-pixel Phong kernels fused for one frame: every unit's i64 constants, with ranges
/// checked once per kernel. Built by [`Datapath::pixel_kernel`] only where it applies:
/// Blinn specular, square-and-multiply pow (W ≤ 30) and every unit on its i64 path.
#[derive(Debug, Clone)]
pub struct PixelKernel {
    pub(super) len2: FastOp,
    pub(super) rsqrt: RsqrtFast,
    pub(super) scale: FastOp,
    pub(super) dot: FastOp,
    pub(super) pow: PowSmFast,
    pub(super) kd: FastOp,
    pub(super) ks: FastOp,
    pub(super) acc: FastOp,
    pub(super) acc_sa: u32,
    pub(super) acc_sb: u32,
    pub(super) out: Rounder,
    pub(super) one: i64,
    pub(super) skip_below: Option<i64>,
    pub(super) accum_255: i64,
    pub(super) l: [i64; 3],
    pub(super) h: [i64; 3],
    pub(super) kd_ii: [i64; 3],
    pub(super) ks_ii: [i64; 3],
    pub(super) amb: [i64; 3],
    /// Vertex colours: accumulator → colour format (lighting rounding), where that is a
    /// right shift.
    pub(super) to_color: Option<FastOp>,
    /// The frame proves that the kd and ks products and both accumulator adds can never leave
    /// their ranges, and that the adds are exact (shift 0): [`PixelKernel::color_memo`] then
    /// skips their checks (see [`Datapath::pixel_kernel`]).
    pub(super) lin_safe: bool,
    /// kd·Ii, ks·Ii and the ambient term agree in all three channels (a white light): every
    /// channel computes the same value, so [`PixelKernel::color_dev`] computes one.
    pub(super) grey: bool,
}

impl Datapath {
    /// The fused kernels for frame `fr`, or `None` where they do not apply (then use
    /// [`Datapath::normalize_fast`] / [`Datapath::pixel_color_fast`] or the checked kernels).
    pub fn pixel_kernel(&self, fr: &Frame) -> Option<PixelKernel> {
        let rd = &self.func.rounding;
        if fr.model != SpecularModel::Blinn {
            return None;
        }
        let pow = match &self.pow {
            PowUnit::SquareMultiply(u) => u.fast_op()?,
            _ => return None,
        };
        let (acc, acc_sa, acc_sb) = self.acc.fast_op()?;
        let out_shift = self.func.formats.accum.frac();
        if out_shift > 62 {
            return None;
        }
        let f = &self.func.formats;
        let to_color = if f.accum.frac() >= f.color.frac() {
            Some(FastOp {
                rounder: Rounder::new((f.accum.frac() - f.color.frac()).min(63), rd.lighting),
                lo: f.color.min_raw(),
                hi: f.color.max_raw(),
            })
        } else {
            None
        };
        let kd = self.kd_mul.fast_op()?;
        let ks = self.ks_mul.fast_op()?;
        // The linear part's proof. d = max(N·L, 0) ∈ [0, dot max]; p ∈ [0, pow(1)] (every
        // pow unit is monotone on [0, 1], see `frame::skip_threshold`); the roundings are
        // monotone, so with kd·Ii, ks·Ii ≥ 0 each product lies in [0, round(k·max)]. With
        // amb ≥ 0, both adds stay in [amb, amb + a_max + b_max]; shift 0 makes them exact.
        let mut probe_ok = true;
        let mut probe_ev = 0;
        let p_max = pow.apply(self.pow_one(), &mut probe_ok, &mut probe_ev);
        let d_max = f.dot.max_raw();
        let in_range = |op: &FastOp, k: i64, m: i64| -> Option<i64> {
            let v = k.checked_mul(m)?;
            let mut ok = true;
            let mut e = 0;
            let q = op.apply(v, &mut ok, &mut e);
            (ok && op.lo <= 0 && k >= 0).then_some(q)
        };
        let mut lin_safe = probe_ok
            && acc_sa == 0
            && acc_sb == 0
            && acc.rounder.shift() == 0
            && acc.lo <= 0
            && d_max < 1 << 31
            && p_max < 1 << 31;
        for c in 0..3 {
            let (a, b) = (
                in_range(&kd, fr.kd_ii[c], d_max),
                in_range(&ks, fr.ks_ii[c], p_max),
            );
            lin_safe &= match (a, b) {
                (Some(a), Some(b)) => {
                    fr.amb[c] >= 0
                        && fr.amb[c] >= acc.lo
                        && fr.amb[c]
                            .checked_add(a)
                            .and_then(|t| t.checked_add(b))
                            .is_some_and(|v| v <= acc.hi)
                }
                _ => false,
            };
        }
        Some(PixelKernel {
            len2: self.len2.fast_op()?,
            rsqrt: self.rsqrt.fast_op()?,
            scale: self.scale.fast_op()?,
            dot: self.dot.fast_op()?,
            pow,
            kd,
            ks,
            acc,
            acc_sa,
            acc_sb,
            out: Rounder::new(out_shift, rd.output),
            one: self.pow_one(),
            skip_below: fr.skip_below,
            accum_255: fr.accum_255,
            l: fr.l,
            h: fr.h,
            kd_ii: fr.kd_ii,
            ks_ii: fr.ks_ii,
            amb: fr.amb,
            to_color,
            lin_safe,
            grey: [fr.kd_ii, fr.ks_ii, fr.amb]
                .iter()
                .all(|v| v[0] == v[1] && v[1] == v[2]),
        })
    }
}

/// x·y of two 3-vectors, plain i64 (the units' fits64 proves it exact for in-range inputs;
/// wrapping keeps garbage from out-of-range inputs harmless, as `ok` is already false then).
#[inline(always)]
pub(super) fn dot3(x: [i64; 3], y: [i64; 3]) -> i64 {
    x[0].wrapping_mul(y[0])
        .wrapping_add(x[1].wrapping_mul(y[1]))
        .wrapping_add(x[2].wrapping_mul(y[2]))
}

impl PixelKernel {
    /// [`Datapath::normalize_exact`]: the same value when the kernel proves it (counts into
    /// `fc`), else `None` with nothing counted.
    #[inline(always)]
    pub fn normalize(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<[i64; 3]> {
        let mut ok = true;
        let mut ev = [0u64; 3];
        let l2 = self.len2.apply(dot3(n, n), &mut ok, &mut ev[0]);
        let r = self.rsqrt.apply(l2, &mut ok, &mut ev[1]);
        let a = self.scale.apply(n[0].wrapping_mul(r), &mut ok, &mut ev[2]);
        let b = self.scale.apply(n[1].wrapping_mul(r), &mut ok, &mut ev[2]);
        let c = self.scale.apply(n[2].wrapping_mul(r), &mut ok, &mut ev[2]);
        if !ok {
            return None;
        }
        fc.len2.ops += 1;
        fc.len2.inexact += ev[0];
        fc.rsqrt.ops += 1;
        fc.rsqrt.inexact += ev[1];
        fc.scale.ops += 3;
        fc.scale.inexact += ev[2];
        fc.roots += 1;
        Some([a, b, c])
    }

    /// [`Datapath::pixel_color`]: the same colour and skip flag when the kernel proves them
    /// (counts into `fc`), else `None` with nothing counted.
    #[inline(always)]
    pub fn color(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<([u8; 3], bool)> {
        let mut ok = true;
        // Rounding events: dot, pow, kd, ks, acc.
        let mut ev = [0u64; 5];
        let d = self.dot.apply(dot3(n, self.l), &mut ok, &mut ev[0]);
        let s = self.dot.apply(dot3(n, self.h), &mut ok, &mut ev[0]);
        let d = d.max(0);
        let x = s.clamp(0, self.one);
        let skipped = matches!(self.skip_below, Some(t) if x <= t);
        let mut out = [0u8; 3];
        let (sa, sb) = (self.acc_sa, self.acc_sb);
        if skipped {
            for (c, o) in out.iter_mut().enumerate() {
                let a = self
                    .kd
                    .apply(self.kd_ii[c].wrapping_mul(d), &mut ok, &mut ev[2]);
                let t = self.acc.apply(
                    (self.amb[c] << sa).wrapping_add(a << sb),
                    &mut ok,
                    &mut ev[4],
                );
                // + 0: the adder still runs (and rounds) in the checked kernel.
                let v = self.acc.apply(t << sa, &mut ok, &mut ev[4]);
                *o = self.out.round(v.clamp(0, self.accum_255)).0.clamp(0, 255) as u8;
            }
        } else {
            let p = self.pow.apply(x, &mut ok, &mut ev[1]);
            for (c, o) in out.iter_mut().enumerate() {
                let a = self
                    .kd
                    .apply(self.kd_ii[c].wrapping_mul(d), &mut ok, &mut ev[2]);
                let b = self
                    .ks
                    .apply(self.ks_ii[c].wrapping_mul(p), &mut ok, &mut ev[3]);
                let t = self.acc.apply(
                    (self.amb[c] << sa).wrapping_add(a << sb),
                    &mut ok,
                    &mut ev[4],
                );
                let v = self
                    .acc
                    .apply((t << sa).wrapping_add(b << sb), &mut ok, &mut ev[4]);
                *o = self.out.round(v.clamp(0, self.accum_255)).0.clamp(0, 255) as u8;
            }
        }
        if !ok {
            return None;
        }
        tally_light(fc, &ev, skipped);
        Some((out, skipped))
    }
}

impl PixelKernel {
    /// Empty memo tables for this kernel's frame (sized by the len2 and pow input formats;
    /// a format too wide for a table gets none and is computed every time).
    pub fn memo(&self, dp: &Datapath) -> PhongMemo {
        let l2max = dp.func.formats.len2.max_raw();
        let size = |m: i64| {
            if (0..MEMO_MAX).contains(&m) {
                m as usize + 1
            } else {
                0
            }
        };
        let lin = |m: i64| if self.lin_safe { size(m) } else { 0 };
        PhongMemo {
            rsqrt: vec![0; size(l2max)],
            diffuse: vec![0; lin(self.dot.hi)],
            specular: vec![0; lin(self.one)],
        }
    }

    /// [`PixelKernel::memo`] without the diffuse table, which [`PixelKernel::color_dev`] does
    /// not use.
    pub fn memo_dev(&self, dp: &Datapath) -> PhongMemo {
        let l2max = dp.func.formats.len2.max_raw();
        let size = |m: i64| {
            if (0..MEMO_MAX).contains(&m) {
                m as usize + 1
            } else {
                0
            }
        };
        PhongMemo {
            rsqrt: vec![0; size(l2max)],
            diffuse: Vec::new(),
            specular: vec![0; if self.lin_safe { size(self.one) } else { 0 }],
        }
    }

    /// True when [`PixelKernel::color_memo`] applies (the frame proved the linear part safe).
    pub fn lin_safe(&self) -> bool {
        self.lin_safe
    }

    /// [`PixelKernel::normalize`] with the rsqrt memo: the same value; the counts go to the
    /// span's tally.
    #[inline(always)]
    pub fn normalize_memo<P: KernelRound>(
        &self,
        n: [i64; 3],
        memo: &mut PhongMemo,
        t: &mut KernelTally,
    ) -> Option<[i64; 3]> {
        let mut ok = true;
        let mut ev = [0u64; 3];
        let l2 = P::apply(&self.len2, dot3(n, n), &mut ok, &mut ev[0]);
        let r = match memo.rsqrt.get_mut(l2 as usize) {
            Some(e) if ok => {
                if *e != 0 {
                    ev[1] += ((*e >> 1) & 1) as u64;
                    (*e >> 2) as i64
                } else {
                    let (mut ok1, mut e1) = (true, 0u64);
                    let r = self.rsqrt.apply(l2, &mut ok1, &mut e1);
                    if ok1 {
                        *e = memo_pack(r, e1);
                    }
                    ok &= ok1;
                    ev[1] += e1;
                    r
                }
            }
            _ => self.rsqrt.apply(l2, &mut ok, &mut ev[1]),
        };
        let a = P::apply(&self.scale, n[0].wrapping_mul(r), &mut ok, &mut ev[2]);
        let b = P::apply(&self.scale, n[1].wrapping_mul(r), &mut ok, &mut ev[2]);
        let c = P::apply(&self.scale, n[2].wrapping_mul(r), &mut ok, &mut ev[2]);
        if !ok {
            return None;
        }
        t.normalized += 1;
        t.len2_ie += ev[0];
        t.rsqrt_ie += ev[1];
        t.scale_ie += ev[2];
        Some([a, b, c])
    }

    /// The two dot products of a lin_safe frame's colour kernels: `(max(N·L, 0), N·H clamped
    /// to [0, 1], pow skipped, the dot unit's rounding events)`; `None` where a dot product
    /// leaves its range.
    #[inline(always)]
    fn dots_safe<P: KernelRound>(&self, n: [i64; 3]) -> Option<(i64, i64, bool, u64)> {
        let mut ok = true;
        let mut ev_dot = 0u64;
        let d = P::apply(&self.dot, dot3(n, self.l), &mut ok, &mut ev_dot);
        let s = P::apply(&self.dot, dot3(n, self.h), &mut ok, &mut ev_dot);
        if !ok {
            return None;
        }
        let x = s.clamp(0, self.one);
        let skipped = matches!(self.skip_below, Some(t) if x <= t);
        Some((d.max(0), x, skipped, ev_dot))
    }

    /// [`PixelKernel::color`] where the frame proved the linear part safe
    /// ([`PixelKernel::lin_safe`]; the caller checks): the kd and ks products and the adds
    /// without range checks, the diffuse and specular stages from the memo. The same colour
    /// and skip flag; the counts go to the span's tally.
    #[inline(always)]
    pub fn color_memo<P: KernelRound>(
        &self,
        n: [i64; 3],
        memo: &mut PhongMemo,
        t: &mut KernelTally,
    ) -> Option<([u8; 3], bool)> {
        debug_assert!(self.lin_safe);
        let (d, x, skipped, ev_dot) = self.dots_safe::<P>(n)?;
        // amb + round(kd·Ii·d) per channel and kd's rounding events.
        let diffuse = |k: &Self| {
            let mut ie = 0u64;
            let v = [0, 1, 2].map(|c| {
                let (a, e) = k.kd.rounder.round(k.kd_ii[c] * d);
                ie += e as u64;
                k.amb[c] + a
            });
            (v, ie)
        };
        let (tv, kd_ie) = match memo.diffuse.get_mut(d as usize) {
            Some(e) if *e != 0 => (memo_unpack3(*e), (*e >> 1) & 7),
            Some(e) => {
                let (v, ie) = diffuse(self);
                *e = memo_pack3(v, ie);
                (v, ie)
            }
            None => diffuse(self),
        };
        t.colored += 1;
        t.dot_ie += ev_dot;
        t.kd_ie += kd_ie;
        // The output stage: v ∈ [0, acc max] here, so clamping to 255.0 and rounding gives
        // 0..=255 directly.
        let out8 = |v: i64| P::out(&self.out, v.min(self.accum_255)) as u8;
        if skipped {
            return Some(([out8(tv[0]), out8(tv[1]), out8(tv[2])], true));
        }
        // round(ks·Ii·pow(x)) per channel; pow's event (bit 0) and ks's events (bits 1..).
        let specular = |k: &Self| {
            let (mut ok1, mut pe) = (true, 0u64);
            let p = k.pow.apply(x, &mut ok1, &mut pe);
            let mut ie = 0u64;
            let v = [0, 1, 2].map(|c| {
                let (b, e) = k.ks.rounder.round(k.ks_ii[c] * p);
                ie += e as u64;
                b
            });
            (v, pe | (ie << 1), ok1)
        };
        let (bv, sev) = match memo.specular.get_mut(x as usize) {
            Some(e) if *e != 0 => (memo_unpack3(*e), (*e >> 1) & 7),
            Some(e) => {
                let (v, ev, ok1) = specular(self);
                if !ok1 {
                    t.colored -= 1;
                    t.dot_ie -= ev_dot;
                    t.kd_ie -= kd_ie;
                    return None;
                }
                *e = memo_pack3(v, ev);
                (v, ev)
            }
            None => {
                let (v, ev, ok1) = specular(self);
                if !ok1 {
                    t.colored -= 1;
                    t.dot_ie -= ev_dot;
                    t.kd_ie -= kd_ie;
                    return None;
                }
                (v, ev)
            }
        };
        t.lit += 1;
        t.pow_ie += sev & 1;
        t.ks_ie += sev >> 1;
        Some((
            [
                out8(tv[0] + bv[0]),
                out8(tv[1] + bv[1]),
                out8(tv[2] + bv[2]),
            ],
            false,
        ))
    }

    /// [`PixelKernel::color_memo`] for the device's lighting stage (the same colour, skip flag
    /// and tally; the caller checks [`PixelKernel::lin_safe`]): the diffuse stage is computed
    /// (at a device's pixel counts its memo rarely hits), the specular stage comes from the
    /// memo, and where the three channels' constants agree one channel is computed and its
    /// rounding events counted three times.
    #[inline(always)]
    pub fn color_dev<P: KernelRound>(
        &self,
        n: [i64; 3],
        memo: &mut PhongMemo,
        t: &mut KernelTally,
    ) -> Option<([u8; 3], bool)> {
        debug_assert!(self.lin_safe);
        let (d, x, skipped, ev_dot) = self.dots_safe::<P>(n)?;
        // v ∈ [0, acc max] (lin_safe): clamping to 255.0 and rounding gives 0..=255.
        let out8 = |v: i64| P::out(&self.out, v.min(self.accum_255)) as u8;
        let kd = &self.kd.rounder;
        let (tv, kd_ie) = if self.grey {
            let (a, e) = kd.round(self.kd_ii[0] * d);
            ([self.amb[0] + a; 3], 3 * e as u64)
        } else {
            let (a0, e0) = kd.round(self.kd_ii[0] * d);
            let (a1, e1) = kd.round(self.kd_ii[1] * d);
            let (a2, e2) = kd.round(self.kd_ii[2] * d);
            (
                [self.amb[0] + a0, self.amb[1] + a1, self.amb[2] + a2],
                e0 as u64 + e1 as u64 + e2 as u64,
            )
        };
        let out = if skipped {
            [out8(tv[0]), out8(tv[1]), out8(tv[2])]
        } else {
            let (bv, sev) = self.specular_memo(x, memo)?;
            t.lit += 1;
            t.pow_ie += sev & 1;
            t.ks_ie += sev >> 1;
            if self.grey {
                [out8(tv[0] + bv[0]); 3]
            } else {
                [
                    out8(tv[0] + bv[0]),
                    out8(tv[1] + bv[1]),
                    out8(tv[2] + bv[2]),
                ]
            }
        };
        t.colored += 1;
        t.dot_ie += ev_dot;
        t.kd_ie += kd_ie;
        Some((out, skipped))
    }

    /// The specular stage for pow input `x` ∈ [0, 1] (lin_safe frames): the three
    /// `round(ks·Ii·pow(x))` and the events (bit 0: pow's; bits 1..: ks's count), from the
    /// memo or computed and stored; `None` where the pow unit would leave its range.
    #[inline(always)]
    fn specular_memo(&self, x: i64, memo: &mut PhongMemo) -> Option<([i64; 3], u64)> {
        let slot = memo.specular.get_mut(x as usize);
        if let Some(&e) = slot.as_deref() {
            if e != 0 {
                return Some((memo_unpack3(e), (e >> 1) & 7));
            }
        }
        let (mut ok, mut pe) = (true, 0u64);
        let p = self.pow.apply_lean(x, &mut ok, &mut pe);
        if !ok {
            return None;
        }
        let ks = &self.ks.rounder;
        let (v, ie) = if self.grey {
            let (b, e) = ks.round(self.ks_ii[0] * p);
            ([b; 3], 3 * e as u64)
        } else {
            let (b0, e0) = ks.round(self.ks_ii[0] * p);
            let (b1, e1) = ks.round(self.ks_ii[1] * p);
            let (b2, e2) = ks.round(self.ks_ii[2] * p);
            ([b0, b1, b2], e0 as u64 + e1 as u64 + e2 as u64)
        };
        let ev = pe | (ie << 1);
        if let Some(e) = slot {
            *e = memo_pack3(v, ev);
        }
        Some((v, ev))
    }

    /// [`Datapath::vertex_color`]: the same colour-format values and counts when the kernel
    /// proves them (counts into `fc`), else `None` with nothing counted.
    #[inline]
    pub fn vertex_color(&self, n: [i64; 3], fc: &mut FastCounts) -> Option<[i64; 3]> {
        let tc = self.to_color.as_ref()?;
        let mut ok = true;
        // Rounding events: dot, pow, kd, ks, acc, conversion.
        let mut ev = [0u64; 6];
        let d = self.dot.apply(dot3(n, self.l), &mut ok, &mut ev[0]);
        let s = self.dot.apply(dot3(n, self.h), &mut ok, &mut ev[0]);
        let d = d.max(0);
        let x = s.clamp(0, self.one);
        let skipped = matches!(self.skip_below, Some(t) if x <= t);
        let (sa, sb) = (self.acc_sa, self.acc_sb);
        let p = if skipped {
            0
        } else {
            self.pow.apply(x, &mut ok, &mut ev[1])
        };
        let mut out = [0i64; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let a = self
                .kd
                .apply(self.kd_ii[c].wrapping_mul(d), &mut ok, &mut ev[2]);
            let b = if skipped {
                0
            } else {
                self.ks
                    .apply(self.ks_ii[c].wrapping_mul(p), &mut ok, &mut ev[3])
            };
            let t = self.acc.apply(
                (self.amb[c] << sa).wrapping_add(a << sb),
                &mut ok,
                &mut ev[4],
            );
            let v = self
                .acc
                .apply((t << sa).wrapping_add(b << sb), &mut ok, &mut ev[4]);
            *o = tc.apply(v.clamp(0, self.accum_255), &mut ok, &mut ev[5]);
        }
        if !ok {
            return None;
        }
        tally_light(fc, &ev, skipped);
        // As in `vertex_color`: the conversion records its events, not an operation.
        fc.convert.inexact += ev[5];
        Some(out)
    }
}

impl PixelKernel {
    /// The mode `r` when len2, scale and dot all round by [`UNIT_SHIFT`] with `r` and the
    /// output by [`OUT_SHIFT`] with `r`: then [`ConstRound`] computes the same function.
    pub fn uniform_rounding(&self) -> Option<Rounding> {
        let r = Rounding::ALL.into_iter().find(|&r| {
            let u = Rounder::new(UNIT_SHIFT, r);
            let same = |x: &Rounder| x.shift() == UNIT_SHIFT && x.bias_lsb() == u.bias_lsb();
            same(&self.len2.rounder) && same(&self.scale.rounder) && same(&self.dot.rounder)
        })?;
        let o = Rounder::new(OUT_SHIFT, r);
        (self.out.shift() == OUT_SHIFT && self.out.bias_lsb() == o.bias_lsb()).then_some(r)
    }
}

/// Aligns `a·2^−fa − b·2^−fb` to the finer fraction: (value, fraction bits).
pub(super) fn align_sub(a: i128, fa: u32, b: i128, fb: u32) -> (i128, u32) {
    if fa >= fb {
        (a - (b << (fa - fb)), fa)
    } else {
        ((a << (fb - fa)) - b, fb)
    }
}

/// Adds one lit fragment's operations and rounding events (`ev`: dot, pow, kd, ks, accumulator)
/// to the fast counts, exactly as the checked lighting kernel would count them.
#[inline(always)]
pub(super) fn tally_light(fc: &mut FastCounts, ev: &[u64], skipped: bool) {
    fc.dot.ops += 2;
    fc.dot.inexact += ev[0];
    if !skipped {
        fc.pow.ops += 1;
        fc.pow.inexact += ev[1];
        fc.ks_mul.ops += 3;
        fc.ks_mul.inexact += ev[3];
    }
    fc.kd_mul.ops += 3;
    fc.kd_mul.inexact += ev[2];
    fc.acc.ops += 6;
    fc.acc.inexact += ev[4];
}
