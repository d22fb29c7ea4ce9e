//! Building a device from its device file: every unit, its ports and its timing.

use super::*;

impl<'s> Device<'s> {
    /// Builds every unit from the device file.
    pub fn new(
        scene: &Scene,
        screen: &'s ScreenMesh,
        dev: &DeviceFile,
        cfg: &ShadeConfig,
    ) -> Device<'s> {
        let t = &dev.timing;
        let u = t.units;
        let dp = Datapath::new(&dev.functional, scene.material.n);
        let fr = Frame::new(scene, &dev.functional, &dp);
        let mut clocks = Vec::new();
        let mut names: Vec<String> = Vec::new();
        let mut clock = |ut: UnitTiming| {
            clocks.push(Clock::new(ut));
            clocks.len() - 1
        };
        let mut stat = |n: String| {
            names.push(n);
            names.len() - 1
        };
        let c_vl = clock(u.vertex_light);
        let vlight = VertexLight::new(
            c_vl,
            stat("vertex_light".into()),
            u.vertex_light.latency,
            u.vertex_light.interval,
        );
        let c_su = clock(u.setup);
        let setup = Setup::new(
            c_su,
            stat("setup".into()),
            u.setup.latency,
            u.setup.interval,
            dp.clone(),
        );
        let dispatch = Dispatcher::new(t.dispatch, t.midline_levels, stat("dispatch".into()));
        let shared = |ut: UnitTiming, clock: &mut dyn FnMut(UnitTiming) -> usize| {
            if ut.per_lane {
                None
            } else {
                Some(clock(ut))
            }
        };
        let s_ew = shared(u.edge_walker, &mut clock);
        let s_in = shared(u.interpolator, &mut clock);
        let s_no = shared(u.normalizer, &mut clock);
        let s_zl = shared(u.znorm_level, &mut clock);
        let s_zn = shared(u.znorm_node, &mut clock);
        let s_li = shared(u.lighting, &mut clock);
        let s_po = shared(u.pow, &mut clock);
        let lanes_share_units = [s_ew, s_in, s_no, s_zl, s_zn, s_li, s_po]
            .iter()
            .any(Option::is_some);
        let lerp_t = UnitTiming {
            latency: u.znorm_node.latency,
            interval: 1,
            per_lane: true,
        };
        let lane_math = math::Math::new(dp.clone(), &fr);
        let memos = math::Memos::new(&lane_math, &fr);
        let mut lanes = Vec::new();
        for l in 0..t.lanes {
            let mut pick = |s: Option<usize>, ut: UnitTiming| s.unwrap_or_else(|| clock(ut));
            let ew = pick(s_ew, u.edge_walker);
            let inn = pick(s_in, u.interpolator);
            let no = pick(s_no, u.normalizer);
            let zl = pick(s_zl, u.znorm_level);
            let zn = pick(s_zn, u.znorm_node);
            let li = pick(s_li, u.lighting);
            let po = pick(s_po, u.pow);
            let le = clock(lerp_t);
            let walker = EdgeWalker::new(
                ew,
                stat(format!("lane{l}.edge_walker")),
                u.edge_walker.latency,
                u.edge_walker.interval,
            );
            let seq = ZnormSeq::new(
                [no, zl, zn],
                s_zl.is_none() && s_zn.is_none(),
                stat(format!("lane{l}.znorm_seq")),
                screen.width,
            );
            let interp = Interp::new(
                inn,
                stat(format!("lane{l}.interpolator")),
                u.interpolator.latency,
                u.interpolator.interval,
            );
            let stages = [
                PixStage::new(
                    Kind::Norm,
                    no,
                    le,
                    stat(format!("lane{l}.normalizer")),
                    u.normalizer.latency.max(u.znorm_node.latency),
                    1,
                ),
                PixStage::new(
                    Kind::Light,
                    li,
                    li,
                    stat(format!("lane{l}.lighting")),
                    u.lighting.latency,
                    u.lighting.interval,
                ),
                PixStage::new(
                    Kind::Pow,
                    po,
                    po,
                    stat(format!("lane{l}.pow")),
                    u.pow.latency,
                    u.pow.interval,
                ),
            ];
            let chain = PixChain::new([
                interp.regs,
                stages[0].regs,
                stages[1].regs,
                stages[2].regs,
                t.fifos.pixel as usize,
            ]);
            lanes.push(Lane {
                fifo: Fifo::new(t.fifos.lane as usize),
                walker,
                seq,
                interp,
                stages,
                chain,
                dp: lane_math.clone(),
                obs: LaneObs::default(),
                nap: LaneNaps::default(),
            });
        }
        let mut ps = Vec::new();
        for p in 0..t.write_ports {
            ps.push(stat(format!("depth.port{p}")));
        }
        let depth = DepthUnit::new(ps, u.depth_test.latency, u.depth_test.interval);
        let blank = setup::blank_setup();
        let n = screen.width as usize * screen.height as usize;
        // Every framebuffer plane is written here, before the first cycle: a plane of zeros
        // (a black background) comes from the allocator unmapped, and its page faults would
        // otherwise land inside the cycle loop, one per 4 KB first written. (The writer record
        // is made by the run that asks for it, [`RunOptions::writers`].)
        let color = written_plane(scene.background, n);
        Device {
            screen,
            dev: dev.clone(),
            cfg: *cfg,
            fr,
            clocks,
            names,
            tri_fifo: Fifo::new(t.fifos.triangle as usize),
            next_tri: 0,
            vlight,
            setup,
            dispatch,
            lanes,
            depth,
            memos,
            sb: Scoreboard::new(SCOREBOARD, blank),
            fb: Framebuffer {
                width: screen.width,
                color,
                depth: vec![u32::MAX; n],
                writers: None,
            },
            lanes_share_units,
        }
    }

    /// Starts the writer record now with its cycle plane at 64 bits, as a run does once past
    /// cycle `u32::MAX` (so that tests can check that path without running 2^32 cycles); the
    /// next run keeps it whatever its [`RunOptions::writers`].
    pub fn widen_writer_cycles(&mut self) {
        let n = self.fb.depth.len();
        self.fb
            .writers
            .get_or_insert_with(|| WriterRecord::new(n))
            .cycle
            .widen();
    }

    /// Unit (statistics slot) names.
    pub fn unit_names(&self) -> &[String] {
        &self.names
    }

    /// FIFO names in the order of [`CycleView::fifo_levels`].
    pub fn fifo_names(&self) -> Vec<String> {
        let nl = self.lanes.len();
        let mut v = vec!["triangle".to_string()];
        v.extend((0..nl).map(|l| format!("lane{l}.items")));
        v.extend((0..nl).map(|l| format!("lane{l}.pixels")));
        v
    }
}
