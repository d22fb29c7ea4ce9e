//! The cycle loop: every unit ticked in the documented order until the last write.

use super::nap::FrontNaps;
use super::*;

impl Device<'_> {
    /// Runs to completion.
    pub fn run(&mut self, opts: &mut RunOptions) -> Result<DeviceOutput, DeviceError> {
        if opts.writers && self.fb.writers.is_none() {
            self.fb.writers = Some(WriterRecord::new(self.fb.depth.len()));
        }
        // One loop per fast-forward setting and writer record: a nap's fast-forward
        // bookkeeping is compiled in only where a jump reads it, the record's stores only
        // where it is kept.
        // A run with the record or anything observing it (probes, a followed pixel, every
        // unit ticked, an injected fault) takes the loop that tests for them; a plain run's
        // loop has none of those tests compiled in.
        let observed = !opts.probes.is_empty()
            || opts.debug_pixel.is_some()
            || opts.tick_every_unit
            || opts.fault.is_some();
        match (opts.no_fast_forward, self.fb.writers.is_some(), observed) {
            (true, false, false) => self.run_with::<Loop<false, false, false>>(opts),
            (true, false, true) => self.run_with::<Loop<false, false, true>>(opts),
            (true, true, _) => self.run_with::<Loop<false, true, true>>(opts),
            (false, false, false) => self.run_with::<Loop<true, false, false>>(opts),
            (false, false, true) => self.run_with::<Loop<true, false, true>>(opts),
            (false, true, _) => self.run_with::<Loop<true, true, true>>(opts),
        }
    }

    /// [`Device::run`] with fast-forward on (`FF`) or off, keeping the writer record (`W`,
    /// which `fb.writers` then holds) or not.
    pub(super) fn run_with<M: LoopMode>(
        &mut self,
        opts: &mut RunOptions,
    ) -> Result<DeviceOutput, DeviceError> {
        debug_assert_eq!(M::W, self.fb.writers.is_some());
        let t0 = Instant::now();
        let nu = self.names.len();
        let nl = self.lanes.len();
        // A fixed power-of-two table: a unit's masked index needs no bounds check.
        assert!(nu <= MAX_UNITS, "at most {MAX_UNITS} units");
        let mut units_all = Box::new([UnitAcc::default(); MAX_UNITS]);
        let mut states = vec![ST_IDLE; nu];
        // Only probes attached by the caller see per-cycle views; the statistics are kept in
        // plain counters (on state change, per handshake cycle, per FIFO level).
        let probing = !opts.probes.is_empty();
        let mut fired = vec![false; nu];
        let mut events: Vec<PixelEvent> = Vec::with_capacity(64);
        let want_transfers = opts.probes.iter().any(|p| p.wants_transfers());
        let mut transfers: Vec<Transfer> = Vec::new();
        let fifo_names = self.fifo_names();
        let mut levels = vec![0u32; fifo_names.len()];
        let mut lane_active = vec![false; nl];
        for lane in self.lanes.iter_mut() {
            lane.obs = LaneObs::default();
        }
        let mut st = stats::StatsProbe::new(&self.names, &fifo_names);
        st.lane_active = vec![0; nl];
        for p in opts.probes.iter_mut() {
            p.start(&self.names, &fifo_names, nl);
        }
        // The naps: per lane (`Lane::nap`), then dispatch, setup and vertex lighting (`front`).
        for lane in self.lanes.iter_mut() {
            lane.nap = LaneNaps::default();
        }
        let mut front = FrontNaps::default();
        let watchdog = opts.watchdog.unwrap_or(self.dev.timing.watchdog_cycles);
        let ff = M::FF;
        let mut now: u64 = 0;
        let mut last_progress: u64 = 0;
        let mut spec_skipped = 0u64;
        let sub_bits = self.screen.subpixel_bits;
        let (w, h) = (self.screen.width, self.screen.height);
        // One context for the whole run: a cycle resets only its per-cycle fields.
        let mut cx = Ctx {
            now,
            width: w,
            height: h,
            cfg: self.cfg,
            fault: opts.fault,
            sb: &mut self.sb,
            fr: &self.fr,
            memos: &mut self.memos,
            units: &mut units_all,
            moved: false,
            wake_at: u64::MAX,
            debug: opts.debug_pixel,
            events: &mut events,
            spec_skipped: 0,
            want_transfers,
            transfers: &mut transfers,
            every: opts.tick_every_unit,
            probing,
            fb_hint: (
                self.fb.depth.as_ptr(),
                self.fb.color.as_ptr(),
                self.fb.width as usize,
            ),
        };
        let ntris = self.screen.tris.len();
        // Lane priority for shared units rotates with the cycle: `now % nl`.
        let mut rot = 0usize;
        // Without a shared lane unit no lane's tick reads what another lane's tick of the same
        // cycle wrote (the scoreboard's counts commute, the memos hold pure functions of their
        // keys and replay their counts), so the lanes' order changes nothing and they tick in
        // a fixed one, whose branch history the predictor learns better (+1.8 % cycles/s,
        // docs/performance.md). Transfers and the followed pixel's events are recorded in
        // tick order, so an observed run keeps the rotation.
        let rotate = self.lanes_share_units || want_transfers || opts.debug_pixel.is_some();
        loop {
            // Done: every triangle fed and every unit drained (the scoreboard empties last).
            if self.next_tri == ntris
                && self.tri_fifo.is_empty()
                && self.vlight.pipe.is_empty()
                && self.setup.pipe.is_empty()
                && !self.dispatch.active()
                && cx.sb.used() == 0
            {
                break;
            }
            cx.now = now;
            cx.moved = false;
            cx.wake_at = u64::MAX;
            cx.spec_skipped = 0;
            let ov = |e: OverflowError| DeviceError::Overflow {
                cycle: now,
                source: e,
            };
            // Downstream first, so a slot freed this cycle is refilled next cycle.
            let head0 = cx.sb.head;
            // (The FIFOs it read need no wake-up: their writers tick every cycle.)
            self.depth.tick::<M>(&mut cx, &mut self.lanes, &mut self.fb);
            // A retired triangle frees a scoreboard entry that dispatch may be waiting for.
            if cx.sb.head != head0 {
                front.dispatch = 0;
            }
            // One lane's units, downstream first (`l`: its number, `lane`: it).
            macro_rules! lane_tick {
                ($l:ident, $lane:ident) => {{
                    let l: usize = $l;
                    let lane: &mut Lane = $lane;
                    let lu = l as u16;
                    let nap = &mut lane.nap;
                    // The pixel-FIFO writer naps in `LaneUnit::Writer` until the pow stage's head leaves (its
                    // leaving cycle, `u64::MAX` for an empty pipe: the pow stage's push into its
                    // empty pipe brings it forward); blocked by a full pixel FIFO it tries again
                    // every cycle.
                    {
                        let pow = &mut lane.chain;
                        if now >= nap[LaneUnit::Writer] {
                            if !pow.is_full(FIFO) {
                                match pow.head(POW_PIPE) {
                                    Some((r, p)) if r <= now => {
                                        if M::OBS && cx.want_transfers && p.flags & F_POW != 0 {
                                            let p = *p;
                                            lighting::tap_pix(&mut cx, Tap::PowOut, &p, lu);
                                        }
                                        // The pow stage reads only whether its output is full.
                                        let was_full = pow.is_full(POW_PIPE);
                                        pow.enter_fifo(now);
                                        self.depth.pushed(l);
                                        cx.progress();
                                        if was_full {
                                            // The pow stage's output has room again.
                                            nap[LaneUnit::Pow] = 0;
                                        }
                                        nap[LaneUnit::Writer] = pow.head_at(POW_PIPE);
                                    }
                                    _ => nap[LaneUnit::Writer] = pow.head_at(POW_PIPE),
                                }
                            }
                        } else if M::FF {
                            cx.wake(nap[LaneUnit::Writer]);
                        }
                    }
                    let [s0, s1, s2] = &mut lane.stages;
                    // The stages keep their naps themselves (`PixStage::tick`).
                    s2.tick::<M>(
                        Kind::Pow,
                        &mut cx,
                        &mut self.clocks,
                        &mut lane.chain,
                        &mut lane.dp,
                        lu,
                        nap,
                        now,
                    )
                    .map_err(ov)?;
                    s1.tick::<M>(
                        Kind::Light,
                        &mut cx,
                        &mut self.clocks,
                        &mut lane.chain,
                        &mut lane.dp,
                        lu,
                        nap,
                        now,
                    )
                    .map_err(ov)?;
                    let interp = &mut lane.interp;
                    s0.tick::<M>(
                        Kind::Norm,
                        &mut cx,
                        &mut self.clocks,
                        &mut lane.chain,
                        &mut lane.dp,
                        lu,
                        nap,
                        now,
                    )
                    .map_err(ov)?;
                    // The interpolator keeps its nap itself (`Interp::tick`); its input side
                    // includes the span slots it frees.
                    let seq = &mut lane.seq;
                    interp
                        .tick::<M>(
                            &mut cx,
                            &mut self.clocks,
                            &mut seq.out,
                            &mut seq.slots,
                            &mut lane.chain,
                            &mut lane.dp,
                            lu,
                            nap,
                            now,
                        )
                        .map_err(ov)?;
                    let walker = &mut lane.walker;
                    // The sequencer keeps its nap itself (`ZnormSeq::tick`).
                    seq.tick::<M>(
                        &mut cx,
                        &mut self.clocks,
                        &mut walker.out,
                        &mut lane.dp,
                        lu,
                        nap,
                        now,
                    )
                    .map_err(ov)?;
                    // The walker keeps its nap itself (`EdgeWalker::tick`).
                    if walker.tick::<M>(
                        &mut cx,
                        &mut self.clocks,
                        &mut lane.fifo,
                        &lane.dp,
                        nap,
                        now,
                    ) {
                        // An item entry freed: dispatch may send again.
                        front.dispatch = 0;
                    }
                    // Nothing else touches this lane's units this cycle, so its activity is final
                    // here, where the lane is in cache.
                    let active = lane.active();
                    let o = &mut lane.obs;
                    o.active = active;
                    o.active_sum += o.active as u64;
                }};
            }
            if rotate {
                // Lane priority for shared units rotates with the cycle (`rot` is `now % nl`,
                // kept by the loop: no division per cycle).
                let mut l = rot;
                for _ in 0..nl {
                    let lane = &mut self.lanes[l];
                    lane_tick!(l, lane);
                    l = if l + 1 == nl { 0 } else { l + 1 };
                }
            } else {
                // The fixed order by an iterator: the index loop with its wrap costs about 19
                // instructions a lane more (docs/performance.md).
                for (l, lane) in self.lanes.iter_mut().enumerate() {
                    lane_tick!(l, lane);
                }
            }
            // The front units keep their naps themselves (`Dispatcher::tick`, `Setup::tick`,
            // `VertexLight::tick`); dispatch's send wakes the lanes' edge walkers.
            {
                let mut lf = LaneFifos {
                    lanes: &mut self.lanes,
                };
                self.dispatch
                    .tick::<M>(&mut cx, &mut self.setup.pipe, &mut lf, &mut front);
            }
            self.setup
                .tick::<M>(
                    &mut cx,
                    &mut self.clocks,
                    &mut self.vlight.pipe,
                    &self.screen.tris,
                    sub_bits,
                    &mut front,
                )
                .map_err(ov)?;
            self.vlight
                .tick::<M>(&mut cx, &mut self.clocks, &mut self.tri_fifo, &mut front);
            if self.next_tri < self.screen.tris.len() && !self.tri_fifo.is_full() {
                self.tri_fifo.push(now, self.next_tri as u32);
                self.next_tri += 1;
                cx.progress();
                front.vlight = 0;
            }
            let moved = cx.moved;
            let wake_at = cx.wake_at;
            spec_skipped += cx.spec_skipped;
            // Observe.
            let repeat = if moved || !ff {
                1
            } else if wake_at == u64::MAX {
                watchdog.saturating_sub(now - last_progress).max(1)
            } else {
                wake_at - now
            };
            // (The FIFOs count their own occupancy, on change.)
            if M::FF && repeat > 1 {
                for lane in self.lanes.iter_mut() {
                    let o = &mut lane.obs;
                    o.active_sum += o.active as u64 * (repeat - 1);
                }
            }
            st.cycles += repeat;
            st.skipped += repeat - 1;
            if M::OBS && probing {
                levels[0] = self.tri_fifo.len() as u32;
                for (k, lane) in self.lanes.iter().enumerate() {
                    levels[1 + k] = lane.fifo.len() as u32;
                    levels[1 + nl + k] = lane.chain.len(FIFO) as u32;
                    lane_active[k] = lane.obs.active;
                }
                let stamp = now + 1;
                for ((f, s), u) in fired.iter_mut().zip(states.iter_mut()).zip(&cx.units[..nu]) {
                    *f = u.fire_at == stamp;
                    *s = u.state;
                }
                let view = CycleView {
                    cycle: now,
                    repeat,
                    states: &states,
                    fired: &fired,
                    fifo_levels: &levels,
                    lane_active: &lane_active,
                };
                for p in opts.probes.iter_mut() {
                    p.cycle(&view);
                    for e in cx.events.iter() {
                        p.pixel(e);
                    }
                    if want_transfers {
                        for t in cx.transfers.iter() {
                            p.transfer(t);
                        }
                    }
                }
            }
            cx.events.clear();
            cx.transfers.clear();
            if moved {
                last_progress = now;
            }
            now += repeat;
            rot = if repeat == 1 {
                if rot + 1 == nl {
                    0
                } else {
                    rot + 1
                }
            } else {
                (now % nl as u64) as usize
            };
            if !moved && now - last_progress >= watchdog {
                let units = self
                    .names
                    .iter()
                    .zip(&cx.units[..nu])
                    .map(|(n, u)| format!("{n}={}", STATE_NAMES[u.state as usize]))
                    .collect::<Vec<_>>()
                    .join(", ");
                return Err(DeviceError::Deadlock {
                    cycle: now,
                    idle: now - last_progress,
                    units,
                });
            }
        }
        let host = t0.elapsed().as_secs_f64();
        (st.occ_sum[0], st.occ_max[0]) = self.tri_fifo.occupancy(now);
        for (k, lane) in self.lanes.iter().enumerate() {
            st.lane_active[k] = lane.obs.active_sum;
            (st.occ_sum[1 + k], st.occ_max[1 + k]) = self.lanes[k].fifo.occupancy(now);
            (st.occ_sum[1 + nl + k], st.occ_max[1 + nl + k]) = lane.chain.fifo_occupancy(now);
        }
        for lane in &mut self.lanes {
            lane.dp.flush();
        }
        self.setup.flush();
        let units = &mut units_all[..nu];
        for u in units.iter_mut() {
            u.acc[(u.state & 7) as usize] += now - u.since;
        }
        st.states = units
            .iter()
            .map(|u| std::array::from_fn(|k| u.acc[k]))
            .collect();
        st.fires = units.iter().map(|u| u.fires).collect();
        for p in opts.probes.iter_mut() {
            p.finish(now);
        }
        let stats = stats::collect(self, st, now, host, spec_skipped, ff);
        let image = Image {
            width: w,
            height: h,
            pixels: std::mem::take(&mut self.fb.color),
        };
        Ok(DeviceOutput {
            image,
            depth: std::mem::take(&mut self.fb.depth),
            writers: self.fb.writers.take(),
            stats,
        })
    }
}
