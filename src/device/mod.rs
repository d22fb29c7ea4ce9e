//! The structural cycle-level device model (SPEC §6).
//!
//! ```text
//! host → triangle FIFO → vertex_light → setup & classify → dispatch ─┬→ lane FIFO[0] → lane 0
//!                                         (scoreboard entry per tri) ├→ …
//!                                                                    └→ lane FIFO[L−1] → lane L−1
//! lane: edge_walker → znorm sequencer → interpolator → normalizer → lighting → pow → pixel FIFO
//! pixel FIFOs → depth test & write arbiter (write_ports ports, order scoreboard) → framebuffer
//! ```
//!
//! Every unit is a struct with its registers, ports and a `tick`; FIFOs and pipelines between
//! them are bounded, so back-pressure, contention for shared units and write ports, bubbles
//! and the per-pixel order of SPEC §5 make the cycle count. The clock advances one cycle at a
//! time; with fast-forward on, a cycle in which nothing moved is followed by a jump to the
//! next cycle at which a latency or interval expires (identical results, tested). Within a
//! cycle, a unit whose last tick moved nothing naps until its own timer or a neighbour's port
//! change (each unit keeps its nap in its `tick`; `RunOptions::tick_every_unit` turns this
//! off, tested equal). The values are computed with the shared fixed-point kernels of
//! [`crate::shade`], by incremental walks; the device never calls the reference renderer.
//! docs/device.md describes every unit.

pub mod chain;
pub mod depth;
pub mod dispatch;
pub mod edge_walker;
pub mod fifo;
pub mod interp;
pub mod lighting;
pub mod math;
pub mod normalizer;
pub mod probe;
pub mod setup;
pub mod stats;
pub mod timeline;
pub mod vcd;

use std::time::Instant;

use crate::fixed::OverflowError;
use crate::hw::timing::UnitTiming;
use crate::hw::DeviceFile;
use crate::metrics::Image;
use crate::scene::screen::ScreenMesh;
use crate::scene::Scene;
use crate::shade::datapath::Datapath;
use crate::shade::frame::Frame;
use crate::shade::ShadeConfig;

use chain::{PixChain, FIFO};
use depth::{DepthUnit, Framebuffer, Scoreboard};
pub use depth::{WriterCycles, WriterRecord};
use dispatch::Dispatcher;
use edge_walker::EdgeWalker;
use fifo::Fifo;
use interp::Interp;
use lighting::{Kind, PixStage};

/// The pow stage's pipeline in a lane's [`PixChain`], which the pixel-FIFO writer reads.
const POW_PIPE: usize = Kind::Pow.pipe();
use normalizer::ZnormSeq;
pub use probe::{CycleView, PixelEvent, Probe, Tap, Transfer};
use setup::{Setup, VertexLight};
pub use stats::{DeviceStats, StatsJson};

/// True when the edge with direction `(dx, dy)` owns the pixel centres on its line: the
/// top-left rule of `raster::coverage::is_top_left`, written without branches (the device
/// does not depend on `raster`).
#[inline(always)]
pub(crate) fn top_left(dx: i64, dy: i64) -> bool {
    (dy < 0) | ((dy == 0) & (dx > 0))
}

/// Unit state: nothing to do.
pub const ST_IDLE: u8 = 0;
/// Unit state: working (issued this cycle or occupied by an iterative operation).
pub const ST_BUSY: u8 = 1;
/// Unit state: stalled, its output is full.
pub const ST_OUT_FULL: u8 = 2;
/// Unit state: stalled, a shared unit it needs is taken by another lane.
pub const ST_RESOURCE: u8 = 3;
/// Unit state: stalled on per-pixel triangle order (scoreboard).
pub const ST_ORDER: u8 = 4;
/// Number of unit states.
pub const N_STATES: usize = 5;

/// Pixel flag: normalise exactly at the normaliser stage.
pub const F_EXACT: u8 = 1;
/// Pixel flag: z-recurrence lerp at the normaliser stage.
pub const F_LERP: u8 = 2;
/// Pixel flag: light at the lighting stage.
pub const F_LIGHT: u8 = 4;
/// Pixel flag: the pow unit is needed (not skipped).
pub const F_POW: u8 = 8;

/// Scoreboard entries (triangles in flight).
pub const SCOREBOARD: usize = 64;

/// A deliberate fault, for mutation tests of `verify`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// The edge walker starts every multi-pixel span one pixel late.
    EdgeWalkerOffByOne,
}

/// One lane's work item: a whole triangle or a midline piece, walked with its parent's planes.
#[derive(Debug, Clone, Copy, Default)]
pub struct WorkItem {
    /// The parent's sequence number.
    pub seq: u32,
    /// Vertices on the item's grid.
    pub v: [(i64, i64); 3],
    /// Fraction bits of that grid.
    pub bits: u32,
}

/// A span from the edge walker: row, own pixels, row-start accumulators, and the parent's
/// span on the row (for the z-recurrence).
#[derive(Debug, Clone, Copy, Default)]
pub struct SpanTok {
    /// Parent sequence number.
    pub seq: u32,
    /// Row.
    pub y: u32,
    /// First pixel (xl > xr: no pixels).
    pub xl: i32,
    /// Last pixel.
    pub xr: i32,
    /// Last span of its item.
    pub last: bool,
    /// Accumulators at (xl, y): depth and three colour or normal components.
    pub start: [i128; 4],
    /// Parent's first pixel on this row.
    pub pxl: i32,
    /// Parent's last pixel on this row.
    pub pxr: i32,
    /// Parent's normal accumulators at (pxl, y).
    pub pstart: [i128; 3],
    /// Span slot of the z-recurrence.
    pub slot: u8,
}

/// One lane's end-of-cycle activity and its sum (the FIFOs count their own occupancy).
#[derive(Debug, Clone, Copy, Default)]
struct LaneObs {
    active: bool,
    active_sum: u64,
}

/// A pixel in flight.
#[derive(Debug, Clone, Copy, Default)]
pub struct Pix {
    /// Parent sequence number.
    pub seq: u32,
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// Depth (depth format raw).
    pub z: u32,
    /// Colour (final once lit).
    pub color: [u8; 3],
    /// Normal (interpolated, then unit).
    pub n: [i64; 3],
    /// F_* flags.
    pub flags: u8,
}

/// Issue timing of one unit instance.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    /// Cycles to the result.
    pub latency: u32,
    /// Cycles between issues.
    pub interval: u32,
    /// First cycle at which it accepts again.
    pub next_issue: u64,
    /// Statistics slot of the last issuer.
    pub owner: u16,
}

impl Clock {
    fn new(t: UnitTiming) -> Clock {
        Clock {
            latency: t.latency,
            interval: t.interval,
            next_issue: 0,
            owner: u16::MAX,
        }
    }

    /// True when it can accept at `now`.
    #[inline]
    pub fn free(&self, now: u64) -> bool {
        now >= self.next_issue
    }

    /// Accepts one operation; returns the cycle its result is ready.
    #[inline]
    pub fn issue(&mut self, now: u64, owner: u16) -> u64 {
        self.next_issue = now + self.interval as u64;
        self.owner = owner;
        now + self.latency as u64
    }

    /// Accepts `n` ≥ 1 back-to-back operations; returns when the last result is ready.
    #[inline]
    pub fn issue_n(&mut self, now: u64, owner: u16, n: u32) -> u64 {
        self.next_issue = now + (n * self.interval) as u64;
        self.owner = owner;
        now + ((n - 1) * self.interval + self.latency) as u64
    }
}

/// Statistics slots the cycle loop's unit table holds (3 front units, 6 per lane for 16 lanes and
/// 16 write ports, the device file's limits, are 115).
pub const MAX_UNITS: usize = 256;

/// One unit's held state and statistics, kept on state change.
#[derive(Debug, Clone, Copy, Default)]
pub struct UnitAcc {
    /// Current state (`ST_*`, held until the unit sets another).
    pub state: u8,
    /// The cycle the current state began (earlier cycles are in `acc`).
    pub since: u64,
    /// Cycles spent in each state before `since` (8 slots: a masked index needs no check).
    pub acc: [u64; 8],
    /// 1 + the last cycle with a handshake (0: never).
    pub fire_at: u64,
    /// Cycles with a handshake.
    pub fires: u64,
}

/// A cycle loop's settings, fixed at compile time: each combination is its own loop, so
/// that a timed run carries none of the tests an observed run needs.
pub trait LoopMode {
    /// Fast-forward on: a cycle in which nothing moved jumps to the earliest wake-up.
    const FF: bool;
    /// The writer record is kept (`Framebuffer::writers`).
    const W: bool;
    /// The run may be observed: probes (transfers, per-cycle views), a followed pixel, every
    /// unit ticked every cycle, or an injected fault. Without it those fields of [`Ctx`] are
    /// known to be off, and their tests are not compiled in.
    const OBS: bool;
}

/// The [`LoopMode`] of fast-forward `FF`, writer record `W` and observation `OBS`.
pub struct Loop<const FF: bool, const W: bool, const OBS: bool>;

impl<const FF: bool, const W: bool, const OBS: bool> LoopMode for Loop<FF, W, OBS> {
    const FF: bool = FF;
    const W: bool = W;
    const OBS: bool = OBS;
}

/// What a unit's tick sees of the rest of the device.
pub struct Ctx<'a> {
    /// Current cycle.
    pub now: u64,
    /// Viewport.
    pub width: u32,
    /// Viewport.
    pub height: u32,
    /// Method choices.
    pub cfg: ShadeConfig,
    /// Injected fault.
    pub fault: Option<Fault>,
    /// Triangle-order scoreboard and the triangles' set-up values.
    pub sb: &'a mut Scoreboard,
    /// Per-frame constants.
    pub fr: &'a Frame,
    /// The lanes' shared memo tables.
    pub memos: &'a mut math::Memos,
    /// Per unit: its held state and its accounting (one record, one bounds check).
    pub units: &'a mut [UnitAcc; MAX_UNITS],
    /// Something moved this cycle.
    pub moved: bool,
    /// Earliest future cycle at which a latency or interval expires.
    pub wake_at: u64,
    /// The pixel to follow.
    pub debug: Option<(u32, u32)>,
    /// Its events this cycle.
    pub events: &'a mut Vec<PixelEvent>,
    /// Lit pixels whose pow was skipped.
    pub spec_skipped: u64,
    /// Some probe wants unit-boundary transfers (golden vectors).
    pub want_transfers: bool,
    /// Every unit ticks every cycle (no naps).
    pub every: bool,
    /// Probes read the units' states every cycle (no state may be set ahead of its cycle).
    pub probing: bool,
    /// Transfers this cycle.
    pub transfers: &'a mut Vec<Transfer>,
    /// The framebuffer's depth and colour planes and its width, for host prefetch hints only
    /// (never dereferenced: [`Ctx::prefetch_pixel`]).
    pub fb_hint: (*const u32, *const [u8; 3], usize),
}

impl Ctx<'_> {
    /// Asks the host to bring pixel `(x, y)`'s depth and colour into its cache: the walker
    /// hints each row's first pixel when it emits the row, some tens of cycles before the
    /// depth unit tests it (+0.7 % cycles/s, docs/performance.md). A hint only: the model
    /// never reads it.
    #[inline(always)]
    pub fn prefetch_pixel(&self, x: i64, y: i64) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (d, c, w) = self.fb_hint;
            let i = (y as usize).wrapping_mul(w).wrapping_add(x as usize);
            // SAFETY: SSE is part of the x86_64 baseline, and a prefetch reads nothing into
            // the program and cannot fault, whatever the address.
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(d.wrapping_add(i) as *const i8);
                _mm_prefetch::<_MM_HINT_T0>(c.wrapping_add(i) as *const i8);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (x, y);
    }
}

impl Ctx<'_> {
    /// Sets unit `i`'s state for this cycle.
    #[inline]
    pub fn set(&mut self, i: usize, s: u8) {
        // Accounting on change only: a state held for many cycles (or over a fast-forward
        // jump) costs one compare per cycle, and the per-cycle totals are unchanged.
        let now = self.now;
        let u = &mut self.units[i & (MAX_UNITS - 1)];
        if u.state != s {
            u.acc[(u.state & 7) as usize] += now - u.since;
            u.since = now;
            u.state = s;
        }
    }

    /// Sets unit `i`'s state, `held` being the unit's own copy of it: a repeated state (the
    /// common case) costs one compare of a field the unit already has at hand.
    #[inline(always)]
    pub fn put(&mut self, held: &mut u8, i: usize, s: u8) {
        if *held != s {
            *held = s;
            self.set(i, s);
        }
    }

    /// Records a handshake on unit `i`'s input (and progress).
    #[inline]
    pub fn fire(&mut self, i: usize) {
        // A unit may fire twice in a cycle (take a span, emit a pixel): one handshake cycle.
        let stamp = self.now + 1;
        let u = &mut self.units[i & (MAX_UNITS - 1)];
        if u.fire_at != stamp {
            u.fire_at = stamp;
            u.fires += 1;
        }
        self.moved = true;
    }

    /// Records the handshake of unit `i`, which hands shakes at most once per cycle and owns its
    /// statistics slot: [`Ctx::fire`] without its once-per-cycle test.
    #[inline(always)]
    pub fn handshake(&mut self, i: usize, now: u64) {
        let u = &mut self.units[i & (MAX_UNITS - 1)];
        u.fire_at = now + 1;
        u.fires += 1;
        self.moved = true;
    }

    /// A tick that moved nothing and changed none of the unit's port levels: the unit naps
    /// (`nap`, its slot of a nap table) until `w`, its earliest timer (after `now`, or never),
    /// which a fast-forward jump (`FF`) also reads. Every unit ticking every cycle never naps.
    #[inline(always)]
    pub fn rest<M: LoopMode>(&mut self, nap: &mut u64, w: u64) {
        *nap = if M::OBS && self.every { 0 } else { w };
        if M::FF {
            self.wake(w);
        }
    }

    /// True when a unit's nap `nap` still holds at `now` (its tick would repeat the last one);
    /// only a fast-forward jump reads the wake-up.
    #[inline(always)]
    pub fn napping<M: LoopMode>(&mut self, nap: u64) -> bool {
        if self.now < nap {
            if M::FF {
                self.wake(nap);
            }
            return true;
        }
        false
    }

    /// Records progress without a handshake.
    #[inline]
    pub fn progress(&mut self) {
        self.moved = true;
    }

    /// Notes a future cycle at which something may change.
    #[inline]
    pub fn wake(&mut self, t: u64) {
        if t > self.now && t < self.wake_at {
            self.wake_at = t;
        }
    }

    /// Records a word crossing unit boundary `tap` (call only when `want_transfers`).
    #[cold]
    pub fn tap(&mut self, tap: Tap, lane: u16, v: &[i128]) {
        let mut t = Transfer {
            tap,
            lane,
            cycle: self.now,
            v: [0; probe::MAX_FIELDS],
        };
        t.v[..v.len()].copy_from_slice(v);
        self.transfers.push(t);
    }

    /// True when (x, y) is the followed pixel.
    #[inline]
    pub fn debug_hit(&self, x: u32, y: u32) -> bool {
        self.debug == Some((x, y))
    }

    /// Records an event of the followed pixel.
    pub fn event(
        &mut self,
        unit: &'static str,
        lane: u16,
        p: &Pix,
        values: [i64; 4],
        labels: &'static str,
    ) {
        self.events.push(PixelEvent {
            cycle: self.now,
            unit,
            lane,
            x: p.x,
            y: p.y,
            triangle: p.seq,
            values,
            labels,
            color: p.color,
        });
    }
}

/// One lane.
#[derive(Debug, Clone)]
pub struct Lane {
    /// Items waiting.
    pub fifo: Fifo<WorkItem>,
    /// Edge walker.
    pub walker: EdgeWalker,
    /// z-recurrence sequencer.
    pub seq: ZnormSeq,
    /// Span interpolator.
    pub interp: Interp,
    /// Normaliser, lighting and pow stages.
    pub stages: [PixStage; 3],
    /// The pipelines of the interpolator and the three stages, over one ring of pixels.
    pub chain: PixChain,
    /// The lane's datapath (its own counters) with its fast kernels.
    pub dp: math::Math,
    /// End-of-cycle activity, kept with the lane (in cache, no index of its own).
    obs: LaneObs,
    /// The lane units' naps, by slot: pixel-FIFO writer (0), pow, lighting, normaliser,
    /// interpolator, sequencer, edge walker (6; slot 7 is spare), downstream to upstream;
    /// kept with the lane (no index of its own).
    nap: [u64; 8],
}

impl Lane {
    fn active(&self) -> bool {
        self.walker.active()
            || !self.walker.out.is_empty()
            || self.seq.active()
            || !self.seq.out.is_empty()
            || self.interp.active()
            || !self.chain.pipes_empty()
    }
}

/// Run options.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Step every cycle (false) or jump over cycles in which nothing can change (true).
    pub no_fast_forward: bool,
    /// Overrides the device file's watchdog.
    pub watchdog: Option<u64>,
    /// Observers of every cycle and of the followed pixel.
    pub probes: Vec<&'a mut dyn Probe>,
    /// Follow this pixel through every stage.
    pub debug_pixel: Option<(u32, u32)>,
    /// An injected fault (mutation tests).
    pub fault: Option<Fault>,
    /// Tick every unit every cycle instead of letting a unit whose last tick moved nothing
    /// nap until its timer or a neighbour's move: the plain schedule the naps must equal
    /// (tests compare the two).
    pub tick_every_unit: bool,
    /// Keep the writer record (each pixel's last writing lane and cycle, which `verify`
    /// reports on a mismatch) in [`DeviceOutput::writers`]. No unit reads it, so a run
    /// without it skips two stores per framebuffer write; the image, depth and statistics
    /// are the same either way.
    pub writers: bool,
}

/// A device run's results.
#[derive(Debug, Clone)]
pub struct DeviceOutput {
    /// The framebuffer.
    pub image: Image,
    /// Depth buffer.
    pub depth: Vec<u32>,
    /// Each pixel's last writer (lane and cycle), if the run kept it ([`RunOptions::writers`]).
    pub writers: Option<WriterRecord>,
    /// Statistics.
    pub stats: DeviceStats,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// A datapath unit overflowed under the `error` overflow policy.
    #[error("cycle {cycle}: {source}")]
    Overflow {
        /// Cycle.
        cycle: u64,
        /// The unit's error.
        source: OverflowError,
    },
    /// No unit made progress for the watchdog's number of cycles.
    #[error("deadlock: no progress for {idle} cycles at cycle {cycle}; unit states: {units}")]
    Deadlock {
        /// Cycle.
        cycle: u64,
        /// Cycles without progress.
        idle: u64,
        /// Each unit's state.
        units: String,
    },
}

/// State names, indexed by the ST_* constants.
pub const STATE_NAMES: [&str; N_STATES] = [
    "idle",
    "busy",
    "stalled_output_full",
    "stalled_resource",
    "stalled_order",
];

/// Runs the device on `screen` and returns its framebuffer and statistics.
pub fn run(
    scene: &Scene,
    screen: &ScreenMesh,
    dev: &DeviceFile,
    cfg: &ShadeConfig,
    opts: &mut RunOptions,
) -> Result<DeviceOutput, DeviceError> {
    let mut d = Device::new(scene, screen, dev, cfg);
    d.run(opts)
}

/// The whole device.
pub struct Device<'s> {
    screen: &'s ScreenMesh,
    dev: DeviceFile,
    cfg: ShadeConfig,
    fr: Frame,
    clocks: Vec<Clock>,
    names: Vec<String>,
    tri_fifo: Fifo<u32>,
    next_tri: usize,
    vlight: VertexLight,
    setup: Setup,
    dispatch: Dispatcher,
    lanes: Vec<Lane>,
    depth: DepthUnit,
    memos: math::Memos,
    sb: Scoreboard,
    fb: Framebuffer,
    /// Some lane unit is one instance shared by the lanes (`per_lane: false`), so the lanes'
    /// order within a cycle is its priority.
    lanes_share_units: bool,
}

/// A plane of `n` copies of `v`, every page of it written (so mapped) now.
pub(crate) fn written_plane<T: Copy>(v: T, n: usize) -> Vec<T> {
    // `black_box` hides that a zero-filled allocation is already zero, so the fill is kept.
    let mut p = std::hint::black_box(vec![v; n]);
    p.fill(v);
    p
}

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
                nap: [0; 8],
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
    fn run_with<M: LoopMode>(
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
            lane.nap = [0; 8];
        }
        let mut front = [0u64; 4];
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
                front[0] = 0;
            }
            // One lane's units, downstream first (`l`: its number, `lane`: it).
            macro_rules! lane_tick {
                ($l:ident, $lane:ident) => {{
                    let l: usize = $l;
                    let lane: &mut Lane = $lane;
                    let lu = l as u16;
                    let nap = &mut lane.nap;
                    // The pixel-FIFO writer naps in slot 0 until the pow stage's head leaves (its
                    // leaving cycle, `u64::MAX` for an empty pipe: the pow stage's push into its
                    // empty pipe brings it forward); blocked by a full pixel FIFO it tries again
                    // every cycle.
                    {
                        let pow = &mut lane.chain;
                        if now >= nap[0] {
                            if !pow.is_full(FIFO) {
                                match pow.head(POW_PIPE) {
                                    Some((r, p)) if r <= now => {
                                        if M::OBS && cx.want_transfers && p.flags & F_POW != 0 {
                                            let p = *p;
                                            lighting::tap_pix(&mut cx, Tap::PowOut, &p, lu);
                                        }
                                        // The pow stage reads only whether its output is full.
                                        let was_full = pow.is_full(POW_PIPE);
                                        pow.to_fifo(now);
                                        self.depth.pushed(l);
                                        cx.progress();
                                        if was_full {
                                            // The pow stage's output has room again.
                                            nap[1] = 0;
                                        }
                                        nap[0] = pow.head_at(POW_PIPE);
                                    }
                                    _ => nap[0] = pow.head_at(POW_PIPE),
                                }
                            }
                        } else if M::FF {
                            cx.wake(nap[0]);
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
                        1,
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
                        2,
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
                        3,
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
                            4,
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
                        front[0] = 0;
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
                front[2] = 0;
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

    /// FIFO names in the order of [`CycleView::fifo_levels`].
    pub fn fifo_names(&self) -> Vec<String> {
        let nl = self.lanes.len();
        let mut v = vec!["triangle".to_string()];
        v.extend((0..nl).map(|l| format!("lane{l}.items")));
        v.extend((0..nl).map(|l| format!("lane{l}.pixels")));
        v
    }
}

/// The lanes' item FIFOs as dispatch's output ports.
pub struct LaneFifos<'a> {
    lanes: &'a mut Vec<Lane>,
}

impl LaneFifos<'_> {
    /// Number of lanes.
    pub fn len(&self) -> usize {
        self.lanes.len()
    }

    /// True when there are no lanes.
    pub fn is_empty(&self) -> bool {
        self.lanes.is_empty()
    }

    /// Lane `l`'s item FIFO.
    pub fn fifo(&mut self, l: usize) -> &mut Fifo<WorkItem> {
        &mut self.lanes[l].fifo
    }

    /// Ends every edge walker's nap (a send changes their input FIFOs' levels).
    pub fn wake_walkers(&mut self) {
        for lane in self.lanes.iter_mut() {
            lane.nap[6] = 0;
        }
    }
}
