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

mod build;
pub(crate) mod chain;
mod clock;
pub(crate) mod depth;
pub mod dispatch;
pub mod edge_walker;
pub(crate) mod fifo;
pub(crate) mod interp;
pub(crate) mod lighting;
pub(crate) mod math;
pub(crate) mod nap;
pub(crate) mod normalizer;
pub mod probe;
pub(crate) mod ring;
mod run;
pub(crate) mod setup;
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
pub use clock::{Clock, Ctx, Loop, LoopMode, UnitAcc, MAX_UNITS};
use nap::{LaneNaps, LaneUnit};
use normalizer::ZnormSeq;
pub use probe::{CycleView, PixelEvent, Probe, Tap, Transfer};
use setup::{Setup, VertexLight};
pub use stats::{DeviceStats, StatsJson};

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
    /// The lane units' naps, kept with the lane (no index of its own).
    nap: LaneNaps,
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
            lane.nap[LaneUnit::Walker] = 0;
        }
    }
}
