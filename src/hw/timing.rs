//! The timing section of a device file: read by the cycle-level device only. Nothing here may
//! change a pixel (property-tested).

use serde::{Deserialize, Serialize};

use super::HwError;

/// How triangles are spread over the lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dispatch {
    /// Midline (Sierpinski) subdivision: the pieces of one parent run on parallel lanes.
    Midline,
    /// Whole triangles to lanes, per-pixel triangle order kept.
    TriangleParallel,
}

/// Latency and initiation interval of one unit, and how many there are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitTiming {
    /// Cycles from accepting an input to presenting its result.
    pub latency: u32,
    /// Cycles between accepted inputs (1 = fully pipelined; = latency for an iterative unit).
    pub interval: u32,
    /// Replicated once per lane (false: one instance shared by all lanes).
    #[serde(default = "yes")]
    pub per_lane: bool,
}

fn yes() -> bool {
    true
}

/// Per-unit timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Units {
    /// Triangle setup and classification (shared).
    pub setup: UnitTiming,
    /// Vertex lighting for Gouraud and flat.
    pub vertex_light: UnitTiming,
    /// Edge walker: emits one span per row.
    pub edge_walker: UnitTiming,
    /// Span interpolators: one pixel per interval.
    pub interpolator: UnitTiming,
    /// Exact normaliser (dot3 + rsqrt + scale).
    pub normalizer: UnitTiming,
    /// z-recurrence: one level (a sqrt and a reciprocal) per interval.
    pub znorm_level: UnitTiming,
    /// z-recurrence: one node (add and scale) per interval.
    pub znorm_node: UnitTiming,
    /// Per-pixel lighting dot products.
    pub lighting: UnitTiming,
    /// Power unit.
    pub pow: UnitTiming,
    /// Depth test and write.
    pub depth_test: UnitTiming,
}

/// FIFO depths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fifos {
    /// Triangles waiting for setup.
    pub triangle: u32,
    /// Set-up (sub-)triangles waiting per lane.
    pub lane: u32,
    /// Shaded pixels waiting for the depth test, per lane.
    pub pixel: u32,
}

/// The timing section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Clock frequency, for frames/s and Mpixels/s.
    pub clock_mhz: f64,
    /// Number of lanes (1..=16).
    pub lanes: u32,
    /// Dispatch policy.
    pub dispatch: Dispatch,
    /// Midline recursion depth (1: 4 pieces, 2: 16, …); ignored for triangle-parallel dispatch.
    #[serde(default = "one")]
    pub midline_levels: u32,
    /// Framebuffer write ports.
    pub write_ports: u32,
    /// FIFO depths.
    pub fifos: Fifos,
    /// Unit timings.
    pub units: Units,
    /// Cycles without progress after which the run ends with a deadlock error.
    #[serde(default = "watchdog")]
    pub watchdog_cycles: u64,
}

fn one() -> u32 {
    1
}

fn watchdog() -> u64 {
    100_000
}

impl Timing {
    /// Checks ranges; `path` names the file in the error.
    pub fn validate(&self, path: &str) -> Result<(), HwError> {
        let bad = |field: &str, problem: String| HwError::Invalid {
            path: path.to_string(),
            field: format!("timing.{field}"),
            problem,
        };
        if !(self.clock_mhz > 0.0 && self.clock_mhz <= 100_000.0) {
            return Err(bad(
                "clock_mhz",
                format!("is {}; it must be in (0, 100000]", self.clock_mhz),
            ));
        }
        if !(1..=16).contains(&self.lanes) {
            return Err(bad(
                "lanes",
                format!("is {}; it must be 1 to 16", self.lanes),
            ));
        }
        if !(1..=4).contains(&self.midline_levels) {
            return Err(bad(
                "midline_levels",
                format!("is {}; it must be 1 to 4", self.midline_levels),
            ));
        }
        if !(1..=16).contains(&self.write_ports) {
            return Err(bad(
                "write_ports",
                format!("is {}; it must be 1 to 16", self.write_ports),
            ));
        }
        for (name, d) in [
            ("triangle", self.fifos.triangle),
            ("lane", self.fifos.lane),
            ("pixel", self.fifos.pixel),
        ] {
            if !(1..=4096).contains(&d) {
                return Err(bad(
                    &format!("fifos.{name}"),
                    format!("is {d}; it must be 1 to 4096"),
                ));
            }
        }
        let u = &self.units;
        for (name, t) in [
            ("setup", u.setup),
            ("vertex_light", u.vertex_light),
            ("edge_walker", u.edge_walker),
            ("interpolator", u.interpolator),
            ("normalizer", u.normalizer),
            ("znorm_level", u.znorm_level),
            ("znorm_node", u.znorm_node),
            ("lighting", u.lighting),
            ("pow", u.pow),
            ("depth_test", u.depth_test),
        ] {
            if !(1..=1024).contains(&t.latency) || !(1..=1024).contains(&t.interval) {
                return Err(bad(
                    &format!("units.{name}"),
                    format!(
                        "has latency {} and interval {}; both must be 1 to 1024",
                        t.latency, t.interval
                    ),
                ));
            }
        }
        if self.watchdog_cycles < 1000 {
            return Err(bad("watchdog_cycles", "must be at least 1000".into()));
        }
        Ok(())
    }
}
