//! The per-pixel kernels (normalise, colour, lerp, node): the memo or i64 path, else the
//! checked kernel.

use super::*;

impl Math {
    /// [`Datapath::normalize_exact`]. Out of line, with only the default device's kernel
    /// (memo, half-even constant rounding) in its body: the other kernels are
    /// [`Math::normalize_other`], so the hot path is a few contiguous cache lines.
    #[inline]
    pub fn normalize(&mut self, n: [i64; 3], mm: &mut Memos) -> Result<[i64; 3], OverflowError> {
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) if self.uniform == Some(Rounding::HalfEven) => {
                k.normalize_memo::<ConstRound<HalfEven>>(n, m, &mut self.tally)
            }
            _ => return self.normalize_other(n, mm),
        };
        match fast {
            Some(u) => Ok(u),
            None => self.normalize_checked(n),
        }
    }

    /// [`Math::normalize`] for every kernel but the default device's.
    #[inline(never)]
    pub(super) fn normalize_other(
        &mut self,
        n: [i64; 3],
        mm: &mut Memos,
    ) -> Result<[i64; 3], OverflowError> {
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) => {
                let t = &mut self.tally;
                by_rounding!(self.uniform, k.normalize_memo(n, m, t))
            }
            (Some(k), None) => k.normalize(n, &mut self.fc),
            (None, _) => self.dp.normalize_fast(n, &mut self.fc),
        };
        match fast {
            Some(u) => Ok(u),
            None => self.normalize_checked(n),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn normalize_checked(&mut self, n: [i64; 3]) -> Result<[i64; 3], OverflowError> {
        self.dp.normalize_exact(n)
    }

    /// [`Datapath::pixel_color`] of normal `n` (by reference: the lighting stage passes the
    /// pixel's own, in place). Out of line, with only the default device's kernel (linear
    /// part proven, memo, half-even constant rounding) in its body: the other kernels are
    /// [`Math::color_other`], so the hot path is a few contiguous cache lines.
    #[inline]
    pub fn color(
        &mut self,
        n: &[i64; 3],
        fr: &Frame,
        mm: &mut Memos,
    ) -> Result<([u8; 3], bool), OverflowError> {
        let n = *n;
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) if self.uniform == Some(Rounding::HalfEven) && k.lin_safe() => {
                k.color_dev::<ConstRound<HalfEven>>(n, m, &mut self.tally)
            }
            _ => return self.color_other(n, fr, mm),
        };
        match fast {
            Some(r) => Ok(r),
            None => self.color_checked(n, fr),
        }
    }

    /// [`Math::color`] for every kernel but the default device's.
    #[inline(never)]
    pub(super) fn color_other(
        &mut self,
        n: [i64; 3],
        fr: &Frame,
        mm: &mut Memos,
    ) -> Result<([u8; 3], bool), OverflowError> {
        let fast = match (&self.kernel, &mut mm.phong) {
            (Some(k), Some(m)) if k.lin_safe() => {
                let t = &mut self.tally;
                by_rounding!(self.uniform, k.color_dev(n, m, t))
            }
            (Some(k), _) => k.color(n, &mut self.fc),
            (None, _) => self.dp.pixel_color_fast(n, fr, &mut self.fc),
        };
        match fast {
            Some(r) => Ok(r),
            None => self.color_checked(n, fr),
        }
    }

    #[cold]
    #[inline(never)]
    pub(super) fn color_checked(
        &mut self,
        n: [i64; 3],
        fr: &Frame,
    ) -> Result<([u8; 3], bool), OverflowError> {
        self.dp.pixel_color(n, fr)
    }

    /// [`crate::shade::znorm::lerp`].
    #[inline(always)]
    pub fn lerp(&mut self, nl: [i64; 3], nr: [i64; 3], u: i64) -> Result<[i64; 3], OverflowError> {
        let done = match self.lerp_mode {
            Some(Rounding::HalfEven) => self.lerp_const::<HalfEven>(nl, nr, u),
            Some(Rounding::HalfUp) => self.lerp_const::<HalfUp>(nl, nr, u),
            Some(Rounding::Truncate) => self.lerp_const::<Trunc>(nl, nr, u),
            None => None,
        };
        if let Some(out) = done {
            return Ok(out);
        }
        if let Some((m, a, sa, sb)) = &self.lerp_ops {
            // Wrapping: a value out of range has already cleared `ok`.
            let mut ok = true;
            let (mut e0, mut e1) = (0u64, 0u64);
            let mut out = [0i64; 3];
            for c in 0..3 {
                let d = m.apply(nr[c].wrapping_sub(nl[c]).wrapping_mul(u), &mut ok, &mut e0);
                out[c] = a.apply(
                    nl[c].wrapping_shl(*sa).wrapping_add(d.wrapping_shl(*sb)),
                    &mut ok,
                    &mut e1,
                );
            }
            if ok {
                self.zlerp.ops += 3;
                self.zlerp.inexact += e0;
                self.zadd.ops += 3;
                self.zadd.inexact += e1;
                return Ok(out);
            }
        }
        self.lerp_checked(nl, nr, u)
    }

    /// [`Math::lerp`]'s i64 path with the multiplier's shift and bias as constants and the
    /// exact adder as a plain add (its rounding is the identity, never inexact); counts as
    /// that path, `None` (nothing counted) where a stage leaves its range.
    #[inline(always)]
    pub(super) fn lerp_const<R: RoundMode>(
        &mut self,
        nl: [i64; 3],
        nr: [i64; 3],
        u: i64,
    ) -> Option<[i64; 3]> {
        let (m, a, _, _) = self.lerp_ops.as_ref()?;
        let (mspan, aspan) = (
            m.hi.wrapping_sub(m.lo) as u64,
            a.hi.wrapping_sub(a.lo) as u64,
        );
        // Wrapping as the run-time path: a value out of range clears `ok`.
        let mut ok = true;
        let mut e0 = 0u64;
        let mut out = [0i64; 3];
        for c in 0..3 {
            let (d, e) = round_const::<R, UNIT_SHIFT>(nr[c].wrapping_sub(nl[c]).wrapping_mul(u));
            e0 += e as u64;
            ok &= (d.wrapping_sub(m.lo) as u64) <= mspan;
            let o = nl[c].wrapping_add(d);
            ok &= (o.wrapping_sub(a.lo) as u64) <= aspan;
            out[c] = o;
        }
        if !ok {
            return None;
        }
        self.zlerp.ops += 3;
        self.zlerp.inexact += e0;
        self.zadd.ops += 3;
        Some(out)
    }

    #[cold]
    #[inline(never)]
    pub(super) fn lerp_checked(
        &mut self,
        nl: [i64; 3],
        nr: [i64; 3],
        u: i64,
    ) -> Result<[i64; 3], OverflowError> {
        znorm::lerp(&mut self.dp, nl, nr, u)
    }

    /// [`crate::shade::znorm::node`].
    #[inline]
    pub fn node(&mut self, l: [i64; 3], r: [i64; 3], w: i64) -> Result<[i64; 3], OverflowError> {
        if let Some(m) = &self.node_op {
            let mut ok = true;
            let mut e = 0u64;
            let out = node_fast(m, l, r, w, &mut ok, &mut e);
            if ok {
                self.znode.ops += 3;
                self.znode.inexact += e;
                return Ok(out);
            }
        }
        self.node_checked(l, r, w)
    }

    /// A span's nodes by [`Math::node`], level by level (`recips[level]` the level's
    /// reciprocal, `levels ≥ 1`, ends `nodes[0]` and `nodes[2^levels]` set): at each level
    /// the odd multiples of its step that pieces `j0..=j1` need ([`znorm::needed_nodes`]),
    /// in increasing order; `counts[level]` gets how many. The left parent of a node is the
    /// right parent of the one before, so it stays in registers, and the unit's constants
    /// are loaded once per span.
    #[inline(always)]
    pub fn span_nodes(
        &mut self,
        nodes: &mut [[i64; 3]],
        recips: &[i64; MAX_LEVELS + 1],
        levels: u32,
        j0: usize,
        j1: usize,
        counts: &mut [u32; MAX_LEVELS + 1],
    ) -> Result<(), OverflowError> {
        let n = 1usize << levels;
        let op = self.node_op;
        let mut fast = 0u64;
        let mut ie = 0u64;
        let mut res = Ok(());
        for level in 1..=levels {
            let step = 1usize << (levels - level);
            let w = recips[level as usize];
            let (first, last) = znorm::needed_nodes(j0, j1, step, n);
            let mut count = 0u32;
            if first <= last {
                let mut left = nodes[first - step];
                let mut pos = first;
                while pos <= last {
                    let right = nodes[pos + step];
                    let mut ok = op.is_some();
                    let mut e = 0u64;
                    let out = match &op {
                        Some(op) => node_fast(op, left, right, w, &mut ok, &mut e),
                        None => [0; 3],
                    };
                    nodes[pos] = if ok {
                        fast += 1;
                        ie += e;
                        out
                    } else {
                        // The pending counts first: an error leaves them as the per-node
                        // path did.
                        self.znode.ops += 3 * fast;
                        self.znode.inexact += ie;
                        (fast, ie) = (0, 0);
                        match self.node_checked(left, right, w) {
                            Ok(v) => v,
                            Err(err) => {
                                res = Err(err);
                                break;
                            }
                        }
                    };
                    left = right;
                    count += 1;
                    pos += 2 * step;
                }
            }
            counts[level as usize] = count;
            if res.is_err() {
                break;
            }
        }
        self.znode.ops += 3 * fast;
        self.znode.inexact += ie;
        res
    }

    #[cold]
    #[inline(never)]
    pub(super) fn node_checked(
        &mut self,
        l: [i64; 3],
        r: [i64; 3],
        w: i64,
    ) -> Result<[i64; 3], OverflowError> {
        znorm::node(&mut self.dp, l, r, w)
    }
}
