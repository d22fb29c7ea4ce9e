//! The sequencer's span plans: the z-recurrence on the units' i64 paths, the chain memo and
//! the span memo.

use super::*;

impl Math {
    /// [`crate::shade::znorm::plan`]: the same plan and counts on the units' i64 paths,
    /// else (some step would saturate, error or leave i64) the checked plan from scratch.
    #[inline]
    pub fn plan(
        &mut self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        mm: &mut Memos,
    ) -> Result<ZPlan, OverflowError> {
        let mut p = ZPlan {
            levels: 0,
            fallback: None,
            recips: [0; MAX_LEVELS + 1],
        };
        self.plan_into(fr, na, nb, len, &mut p, mm)?;
        Ok(p)
    }

    /// [`Math::plan`] written into `out` (no plan is moved): the frame's chain for the ends'
    /// cosine where it is known deep enough (computed on first use), else the steps one by
    /// one ([`Math::plan`]'s paths). `out` is unspecified after an error.
    #[inline]
    pub fn plan_into(
        &mut self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        out: &mut ZPlan,
        mm: &mut Memos,
    ) -> Result<(), OverflowError> {
        let mut pc = PlanCounts::default();
        self.plan_counted(fr, na, nb, len, out, mm, &mut pc)?;
        self.add_plan_counts(&pc);
        Ok(())
    }

    /// [`Math::plan_into`] with the fast paths' counts in `pc` (not yet added): true, or false
    /// when the checked plan ran (its counts are in the units already).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn plan_counted(
        &mut self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        out: &mut ZPlan,
        mm: &mut Memos,
        pc: &mut PlanCounts,
    ) -> Result<bool, OverflowError> {
        if len <= 1 {
            // The checked plan's first step: nothing is computed or counted.
            out.levels = 0;
            out.fallback = Some(Fallback::EndsOnly);
            out.recips = [0; MAX_LEVELS + 1];
            return Ok(true);
        }
        if let Some((c, dot_ie)) = self.dp.dot.dot_try(na, nb) {
            if c < fr.fallback_cos {
                pc.dot_ops = 1;
                pc.dot_ie = dot_ie as u32;
                out.levels = 0;
                out.fallback = Some(Fallback::Antiparallel);
                out.recips = [0; MAX_LEVELS + 1];
                return Ok(true);
            }
            let kmax = znorm::max_levels(len);
            if let Some(i) = self.chain(fr, c, kmax, mm) {
                let zm = mm.z.as_ref().expect("a chain index comes from the memo");
                let ch = &zm.chains[i];
                let (l, fallback) = if ch.stop as u32 <= kmax {
                    (ch.stop as u32, None)
                } else if ch.known as u32 >= kmax {
                    (kmax, Some(Fallback::DepthLimit))
                } else {
                    (u32::MAX, None)
                };
                if l != u32::MAX {
                    // l ≤ known: the stopping level or a depth the chain reached.
                    let ev = ch.events[l as usize] as u32;
                    *pc = PlanCounts {
                        dot_ops: 1,
                        dot_ie: dot_ie as u32,
                        conv_ie: ev & 0x1f,
                        sq_ops: l + 1,
                        sq_ie: (ev >> 5) & 0x1f,
                        rc_ops: l,
                        rc_ie: ev >> 10,
                    };
                    out.levels = if fallback.is_none() { l } else { 0 };
                    out.fallback = fallback;
                    // Levels beyond l are zero in a plan (the chain's are beyond known).
                    out.recips = ch.recips.map(i64::from);
                    for r in &mut out.recips[l as usize + 1..=ch.known as usize] {
                        *r = 0;
                    }
                    return Ok(true);
                }
            }
        }
        if let Some(p) = self.plan_fast(fr, na, nb, len, pc) {
            *out = p;
            return Ok(true);
        }
        *out = znorm::plan(&mut self.dp, fr, na, nb, len)?;
        Ok(false)
    }

    /// Adds a plan's counts to the pending fast counts (the units take them at
    /// [`Math::flush`], as if the checked plan had counted them).
    #[inline(always)]
    pub(super) fn add_plan_counts(&mut self, pc: &PlanCounts) {
        let fc = &mut self.fc;
        fc.dot.ops += pc.dot_ops as u64;
        fc.dot.inexact += pc.dot_ie as u64;
        fc.convert.inexact += pc.conv_ie as u64;
        fc.roots += pc.sq_ops as u64;
        self.zsqrt.ops += pc.sq_ops as u64;
        self.zsqrt.inexact += pc.sq_ie as u64;
        self.zrecip.ops += pc.rc_ops as u64;
        self.zrecip.inexact += pc.rc_ie as u64;
    }

    /// The index of the frame's chain for cosine `c ≥ fr.fallback_cos`, advanced to
    /// `target` levels (created on first use); `None` without a memo or where the chain's
    /// first step declines.
    #[inline]
    pub(super) fn chain(
        &mut self,
        fr: &Frame,
        c: i64,
        target: u32,
        mm: &mut Memos,
    ) -> Option<usize> {
        let dp = &self.dp;
        let zm = mm.z.as_mut()?;
        if fr.fallback_cos != zm.base || fr.znorm_two_eps != zm.two_eps {
            return None;
        }
        let e = zm.index.get_mut(c.wrapping_sub(zm.base) as usize)?;
        let i = match *e {
            NO_CHAIN => return None,
            0 if zm.chains.len() == ZCHAINS_MAX => return None,
            0 => match ZChain::new(dp, &zm.steps, c) {
                Some(ch) => {
                    zm.chains.push(ch);
                    *e = zm.chains.len() as u16;
                    zm.chains.len() - 1
                }
                None => {
                    *e = NO_CHAIN;
                    return None;
                }
            },
            i => i as usize - 1,
        };
        let ch = &mut zm.chains[i];
        if ch.stop == NO_STOP && !ch.dead {
            ch.advance(dp, &zm.steps, fr, target);
        }
        Some(i)
    }

    /// The checked plan's steps in the same order, each by its unit's `*_try`; counts are
    /// gathered locally and written to `pc` only when every step succeeded.
    pub(super) fn plan_fast(
        &self,
        fr: &Frame,
        na: [i64; 3],
        nb: [i64; 3],
        len: u32,
        pc: &mut PlanCounts,
    ) -> Option<ZPlan> {
        let dp = &self.dp;
        let (c, dot_inexact) = dp.dot.dot_try(na, nb)?;
        let mut p = ZPlan {
            levels: 0,
            fallback: None,
            recips: [0; MAX_LEVELS + 1],
        };
        let mut conv_inexact = 0u64;
        let mut sq = Counters::default();
        let mut rc = Counters::default();
        if c < fr.fallback_cos {
            p.fallback = Some(Fallback::Antiparallel);
        } else {
            let fd = dp.func.formats.dot.frac();
            let fz = dp.func.formats.znorm_z.frac();
            if fd > 60 || fz > 60 {
                return None;
            }
            let zin = dp.zsqrt.in_format();
            let rn = dp.func.rounding.normalize;
            let zs = &dp.zsqrt;
            #[inline(always)]
            fn zstep(
                zs: &crate::fixed::SqrtUnit,
                zin: Format,
                rn: Rounding,
                v: i64,
                from: u32,
                conv_inexact: &mut u64,
                sq: &mut Counters,
            ) -> Option<i64> {
                let (arg, ai) = requant64(v, from, zin, rn)?;
                let (z, zi) = zs.sqrt_try(arg)?;
                *conv_inexact += ai as u64;
                sq.ops += 1;
                sq.inexact += zi as u64;
                Some(z)
            }
            let kmax = znorm::max_levels(len);
            let mut z = zstep(
                zs,
                zin,
                rn,
                ((2i64 << fd) + 2 * c).max(0),
                fd,
                &mut conv_inexact,
                &mut sq,
            )?;
            let mut k = 0u32;
            while !znorm::reached(fr, z) {
                if k == kmax {
                    p.fallback = Some(Fallback::DepthLimit);
                    break;
                }
                k += 1;
                let (r, ri) = dp.zrecip.recip_try(z)?;
                rc.ops += 1;
                rc.inexact += ri as u64;
                p.recips[k as usize] = r;
                z = zstep(
                    zs,
                    zin,
                    rn,
                    (2i64 << fz) + z,
                    fz,
                    &mut conv_inexact,
                    &mut sq,
                )?;
            }
            if p.fallback.is_none() {
                p.levels = k;
            }
        }
        *pc = PlanCounts {
            dot_ops: 1,
            dot_ie: dot_inexact as u32,
            conv_ie: conv_inexact as u32,
            sq_ops: sq.ops as u32,
            sq_ie: sq.inexact as u32,
            rc_ops: rc.ops as u32,
            rc_ie: rc.inexact as u32,
        };
        Some(p)
    }

    /// True when the sequencer's span memo applies: the default device's normalisation
    /// kernel (memo, half-even constant rounding), whose counts a [`KernelTally`] holds.
    pub(super) fn span_memo_applies(&self) -> bool {
        self.kernel.is_some() && self.uniform == Some(Rounding::HalfEven)
    }

    /// A parent row span planned before (by any lane): its exact end normals and plan
    /// written into `na`, `nb`, `plan` and its counts added to this lane's, as if it had
    /// computed them ([`Math::span_plan`] stored it). False (nothing written) otherwise.
    #[inline]
    pub fn span_hit(
        &mut self,
        mm: &Memos,
        key: SpanKey,
        na: &mut [i64; 3],
        nb: &mut [i64; 3],
        plan: &mut ZPlan,
    ) -> bool {
        let Some(tab) = &mm.span else {
            return false;
        };
        let e = &tab[key.index()];
        if e.key != (key.seq as u64) << 32 | key.y as u64 || e.px != (key.pxl, key.pxr) {
            return false;
        }
        *na = e.na;
        *nb = e.nb;
        plan.levels = e.plan.levels;
        plan.fallback = e.plan.fallback;
        plan.recips = e.plan.recips;
        e.tally.commit(&mut self.fc);
        self.add_plan_counts(&e.pc);
        true
    }

    /// The sequencer's functional work for a parent row span: the exact unit normals of the
    /// rounded ends `nl`, `nr` (one when `len` is 0) and the plan over `len`, with their
    /// counts, exactly as [`Math::normalize`] twice and [`Math::plan_into`]; stored under
    /// `key` in `mm` for the other lanes when every step took a fast path (an error or a
    /// checked step is not stored, so each lane meets it as before).
    #[allow(clippy::too_many_arguments)]
    pub fn span_plan(
        &mut self,
        fr: &Frame,
        mm: &mut Memos,
        key: SpanKey,
        nl: [i64; 3],
        nr: [i64; 3],
        len: u32,
        na: &mut [i64; 3],
        nb: &mut [i64; 3],
        plan: &mut ZPlan,
    ) -> Result<(), OverflowError> {
        if mm.span.is_none() {
            *na = self.normalize(nl, mm)?;
            *nb = if len > 0 {
                self.normalize(nr, mm)?
            } else {
                *na
            };
            return self.plan_into(fr, *na, *nb, len, plan, mm);
        }
        let mut tally = KernelTally::default();
        let mut fast = true;
        *na = self.normalize_tallied(nl, mm, &mut tally, &mut fast)?;
        *nb = if len > 0 {
            self.normalize_tallied(nr, mm, &mut tally, &mut fast)?
        } else {
            *na
        };
        tally.commit(&mut self.fc);
        let mut pc = PlanCounts::default();
        fast &= self.plan_counted(fr, *na, *nb, len, plan, mm, &mut pc)?;
        self.add_plan_counts(&pc);
        if fast {
            if let Some(tab) = &mut mm.span {
                // Field by field: no entry is built on the stack and moved.
                let e = &mut tab[key.index()];
                e.key = (key.seq as u64) << 32 | key.y as u64;
                e.px = (key.pxl, key.pxr);
                e.na = *na;
                e.nb = *nb;
                e.plan.levels = plan.levels;
                e.plan.fallback = plan.fallback;
                e.plan.recips = plan.recips;
                e.tally = tally;
                e.pc = pc;
            }
        }
        Ok(())
    }

    /// [`Math::normalize`] by the default device's kernel with its counts in `t`; where the
    /// kernel declines, the checked normalisation (counting in the units) and `fast` cleared.
    #[inline(always)]
    pub(super) fn normalize_tallied(
        &mut self,
        n: [i64; 3],
        mm: &mut Memos,
        t: &mut KernelTally,
        fast: &mut bool,
    ) -> Result<[i64; 3], OverflowError> {
        if let (Some(k), Some(m)) = (&self.kernel, &mut mm.phong) {
            if self.uniform == Some(Rounding::HalfEven) {
                if let Some(u) = k.normalize_memo::<ConstRound<HalfEven>>(n, m, t) {
                    return Ok(u);
                }
            }
        }
        *fast = false;
        self.normalize_checked(n)
    }
}
