//! Statistics (SPEC §6, §8): accumulated by a probe from the per-cycle views, then collected
//! with the units' counters into [`DeviceStats`]; [`StatsJson`] is the serialised form,
//! its schema in docs/stats.md.

use std::collections::BTreeMap;

use serde::Serialize;

use super::probe::{CycleView, Probe};
use super::{chain, Device, N_STATES};
use crate::fixed::Counters;

/// Accumulates per-unit state counts, handshakes and FIFO occupancy.
#[derive(Debug, Clone)]
pub struct StatsProbe {
    /// Per unit: cycles in each state.
    pub states: Vec<[u64; N_STATES]>,
    /// Per unit: handshakes.
    pub fires: Vec<u64>,
    /// Per FIFO: sum of level × cycles.
    pub occ_sum: Vec<u64>,
    /// Per FIFO: maximum level.
    pub occ_max: Vec<u32>,
    /// Per lane: cycles active.
    pub lane_active: Vec<u64>,
    /// Cycles observed.
    pub cycles: u64,
    /// Cycles covered by fast-forward jumps.
    pub skipped: u64,
}

impl StatsProbe {
    /// A probe for these units and FIFOs.
    pub fn new(units: &[String], fifos: &[String]) -> StatsProbe {
        StatsProbe {
            states: vec![[0; N_STATES]; units.len()],
            fires: vec![0; units.len()],
            occ_sum: vec![0; fifos.len()],
            occ_max: vec![0; fifos.len()],
            lane_active: Vec::new(),
            cycles: 0,
            skipped: 0,
        }
    }
}

impl Probe for StatsProbe {
    #[inline]
    fn cycle(&mut self, v: &CycleView) {
        let r = v.repeat;
        for (s, &st) in self.states.iter_mut().zip(v.states) {
            s[st as usize] += r;
        }
        for (f, &x) in self.fires.iter_mut().zip(v.fired) {
            *f += x as u64;
        }
        for (i, &l) in v.fifo_levels.iter().enumerate() {
            self.occ_sum[i] += l as u64 * r;
            if l > self.occ_max[i] {
                self.occ_max[i] = l;
            }
        }
        if self.lane_active.len() != v.lane_active.len() {
            self.lane_active = vec![0; v.lane_active.len()];
        }
        for (a, &x) in self.lane_active.iter_mut().zip(v.lane_active) {
            *a += x as u64 * r;
        }
        self.cycles += r;
        self.skipped += r - 1;
    }
}

/// One unit's cycle accounting: busy + stalled + idle = cycles.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct UnitStats {
    /// Working.
    pub busy: u64,
    /// Stalled, any reason.
    pub stalled: u64,
    /// Nothing to do.
    pub idle: u64,
    /// Stalled: output full (back-pressure).
    pub stalled_output_full: u64,
    /// Stalled: a shared unit was taken by another lane.
    pub stalled_resource: u64,
    /// Stalled: per-pixel triangle order (scoreboard).
    pub stalled_order: u64,
    /// Tokens accepted (valid and ready high).
    pub handshakes: u64,
    /// busy / cycles.
    pub utilisation: f64,
}

/// One lane's figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LaneStats {
    /// Items (triangles or pieces) walked.
    pub items: u64,
    /// Rows walked.
    pub rows: u64,
    /// Fragments interpolated.
    pub pixels: u64,
    /// Cycles holding work.
    pub active_cycles: u64,
    /// Interpolator busy cycles.
    pub interp_busy: u64,
    /// Interpolator stalled cycles.
    pub interp_stalled: u64,
    /// Pixels relative to the mean over lanes (1.0 = balanced).
    pub balance: f64,
    /// z-recurrence spans planned by this lane (duplicated work under midline).
    pub znorm_spans: u64,
}

/// One FIFO's occupancy.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct FifoStats {
    /// Entries.
    pub depth: u32,
    /// Mean level over cycles.
    pub mean: f64,
    /// Maximum level.
    pub max: u32,
}

/// Triangle counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct TriStats {
    /// Triangles in the mesh.
    pub input: u64,
    /// Culled: back faces.
    pub culled_backface: u64,
    /// Culled: off-screen.
    pub culled_offscreen: u64,
    /// Culled: zero area.
    pub culled_zero_area: u64,
    /// Culled in all.
    pub culled: u64,
    /// Set up (reached the device).
    pub setup: u64,
    /// Shaded flat.
    pub shaded_flat: u64,
    /// Shaded Gouraud.
    pub shaded_gouraud: u64,
    /// Shaded Phong.
    pub shaded_phong: u64,
    /// Work items sent to lanes.
    pub items: u64,
    /// Midline pieces dropped for holding no pixel centre.
    pub pieces_dropped: u64,
}

/// Every statistic of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceStats {
    /// Device name.
    pub device: String,
    /// Method label.
    pub method: String,
    /// Cycles to drain the frame.
    pub cycles: u64,
    /// Fragments shaded (covered, before the depth test).
    pub pixels: u64,
    /// Fragments written (depth passed).
    pub writes: u64,
    /// pixels / cycles.
    pub pixels_per_cycle: f64,
    /// Clock in MHz.
    pub clock_mhz: f64,
    /// Frames per second at the clock.
    pub frames_per_second: f64,
    /// Mpixels (fragments) per second at the clock.
    pub mpixels_per_second: f64,
    /// Host seconds of the simulation alone.
    pub host_seconds: f64,
    /// Simulated cycles per host second.
    pub sim_cycles_per_second: f64,
    /// Simulated fragments per host second.
    pub sim_pixels_per_second: f64,
    /// Clock ÷ simulated cycles per second.
    pub slowdown: f64,
    /// Fast-forward was on.
    pub fast_forward: bool,
    /// Cycles covered by fast-forward jumps.
    pub cycles_skipped: u64,
    /// Triangle counts.
    pub triangles: TriStats,
    /// Per unit.
    pub units: BTreeMap<String, UnitStats>,
    /// Per lane.
    pub lanes: Vec<LaneStats>,
    /// Per FIFO.
    pub fifos: BTreeMap<String, FifoStats>,
    /// Operation counts by datapath unit (all lanes and setup).
    pub operations: BTreeMap<String, u64>,
    /// Timing-unit operations issued (normaliser, level, node, lighting, pow, depth).
    pub unit_ops: BTreeMap<String, u64>,
    /// Saturations in all datapath units and the interpolators.
    pub saturations: u64,
    /// Results rounded with discarded bits, all units.
    pub rounding_events: u64,
    /// Lit fragments whose pow was skipped.
    pub specular_skipped: u64,
    /// Largest number of triangles in flight at once.
    pub scoreboard_max: u32,
}

/// Serialised statistics: the `simulate --json` object.
#[derive(Debug, Clone, Serialize)]
pub struct StatsJson<'a> {
    /// Schema version of this object.
    pub schema_version: u32,
    /// Scene name.
    pub scene: &'a str,
    /// The statistics.
    #[serde(flatten)]
    pub stats: &'a DeviceStats,
}

/// Schema version of [`StatsJson`].
pub const SCHEMA_VERSION: u32 = 1;

impl DeviceStats {
    /// The serialisable form.
    pub fn json<'a>(&'a self, scene: &'a str) -> StatsJson<'a> {
        StatsJson {
            schema_version: SCHEMA_VERSION,
            scene,
            stats: self,
        }
    }
}

pub(super) fn collect(
    d: &Device,
    st: StatsProbe,
    cycles: u64,
    host: f64,
    spec_skipped: u64,
    ff: bool,
) -> DeviceStats {
    let mut units = BTreeMap::new();
    for (i, n) in d.names.iter().enumerate() {
        let s = st.states[i];
        let stalled = s[2] + s[3] + s[4];
        units.insert(
            n.clone(),
            UnitStats {
                busy: s[1],
                stalled,
                idle: s[0],
                stalled_output_full: s[2],
                stalled_resource: s[3],
                stalled_order: s[4],
                handshakes: st.fires[i],
                utilisation: if cycles > 0 {
                    s[1] as f64 / cycles as f64
                } else {
                    0.0
                },
            },
        );
    }
    let pixels: u64 = d.lanes.iter().map(|l| l.interp.pixels).sum();
    let nl = d.lanes.len();
    let mean = pixels as f64 / nl as f64;
    let lanes = d
        .lanes
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let s = st.states[l.interp.stat];
            LaneStats {
                items: l.walker.items,
                rows: l.walker.rows,
                pixels: l.interp.pixels,
                active_cycles: st.lane_active.get(i).copied().unwrap_or(0),
                interp_busy: s[1],
                interp_stalled: s[2] + s[3] + s[4],
                balance: if mean > 0.0 {
                    l.interp.pixels as f64 / mean
                } else {
                    1.0
                },
                znorm_spans: l.seq.spans,
            }
        })
        .collect();
    let names = d.fifo_names();
    let mut depths = vec![d.tri_fifo.cap() as u32];
    depths.extend(d.lanes.iter().map(|l| l.fifo.cap() as u32));
    depths.extend(d.lanes.iter().map(|l| l.chain.cap(chain::FIFO) as u32));
    let fifos = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let mean = if cycles > 0 {
                st.occ_sum[i] as f64 / cycles as f64
            } else {
                0.0
            };
            (
                n.clone(),
                FifoStats {
                    depth: depths[i],
                    mean,
                    max: st.occ_max[i],
                },
            )
        })
        .collect();
    let mut ops: BTreeMap<String, Counters> = BTreeMap::new();
    let mut add = |name: &str, c: Counters| {
        let e = ops.entry(name.to_string()).or_default();
        e.ops += c.ops;
        e.saturations += c.saturations;
        e.inexact += c.inexact;
    };
    for (n, c) in d.setup.dp.unit_counters() {
        add(n, c);
    }
    add("setup_div", d.setup.sc.div);
    for l in &d.lanes {
        for (n, c) in l.dp.dp.unit_counters() {
            add(n, c);
        }
    }
    let interp_sat: u64 = d.lanes.iter().map(|l| l.interp.saturations).sum();
    let saturations = ops.values().map(|c| c.saturations).sum::<u64>() + interp_sat;
    let rounding_events = ops.values().map(|c| c.inexact).sum();
    let operations = ops.into_iter().map(|(k, c)| (k, c.ops)).collect();
    let mut unit_ops = BTreeMap::new();
    let sum = |f: &dyn Fn(&super::Lane) -> u64| d.lanes.iter().map(f).sum::<u64>();
    unit_ops.insert("vertex_light".into(), d.vlight.ops);
    unit_ops.insert("setup".into(), d.setup.classes.iter().sum());
    unit_ops.insert("normalizer_span_ends".into(), sum(&|l| l.seq.ops[0]));
    unit_ops.insert("znorm_level".into(), sum(&|l| l.seq.ops[1]));
    unit_ops.insert("znorm_node".into(), sum(&|l| l.seq.ops[2]));
    unit_ops.insert("normalizer_pixels".into(), sum(&|l| l.stages[0].ops));
    unit_ops.insert("lighting".into(), sum(&|l| l.stages[1].ops));
    unit_ops.insert("pow".into(), sum(&|l| l.stages[2].ops));
    unit_ops.insert("depth_test".into(), d.depth.tested);
    let c = &d.screen.cull;
    let culled = c.backface + c.offscreen + c.zero_area;
    let clock = d.dev.timing.clock_mhz;
    let cps = if host > 0.0 {
        cycles as f64 / host
    } else {
        0.0
    };
    DeviceStats {
        device: d.dev.name.clone(),
        method: d.cfg.label(),
        cycles,
        pixels,
        writes: d.depth.writes,
        pixels_per_cycle: if cycles > 0 {
            pixels as f64 / cycles as f64
        } else {
            0.0
        },
        clock_mhz: clock,
        frames_per_second: if cycles > 0 {
            clock * 1e6 / cycles as f64
        } else {
            0.0
        },
        mpixels_per_second: if cycles > 0 {
            pixels as f64 / cycles as f64 * clock
        } else {
            0.0
        },
        host_seconds: host,
        sim_cycles_per_second: cps,
        sim_pixels_per_second: if host > 0.0 {
            pixels as f64 / host
        } else {
            0.0
        },
        slowdown: if cps > 0.0 { clock * 1e6 / cps } else { 0.0 },
        fast_forward: ff,
        cycles_skipped: st.skipped,
        triangles: TriStats {
            input: c.input,
            culled_backface: c.backface,
            culled_offscreen: c.offscreen,
            culled_zero_area: c.zero_area,
            culled,
            setup: d.setup.classes.iter().sum(),
            shaded_flat: d.setup.classes[0],
            shaded_gouraud: d.setup.classes[1],
            shaded_phong: d.setup.classes[2],
            items: d.dispatch.sent,
            pieces_dropped: d.dispatch.dropped,
        },
        units,
        lanes,
        fifos,
        operations,
        unit_ops,
        saturations,
        rounding_events,
        specular_skipped: spec_skipped,
        scoreboard_max: d.sb.max_used,
    }
}
