//! Per-unit event counters that the device's statistics report.

use serde::Serialize;

use super::round::Event;

/// Operations, saturations and rounding events of one unit since its last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counters {
    /// Operations performed (every call, including ones that saturated).
    pub ops: u64,
    /// Results clamped to the output range (or special cases such as 1/0).
    pub saturations: u64,
    /// Results where rounding discarded non-zero bits.
    pub inexact: u64,
}

impl Counters {
    /// Adds one result's events (not its operation).
    #[inline]
    pub fn record(&mut self, ev: Event) {
        self.saturations += ev.saturated as u64;
        self.inexact += ev.inexact as u64;
    }

    /// Adds another unit's (or lane's) counts, e.g. when replicated units are summed.
    pub fn merge(&mut self, other: &Counters) {
        self.ops += other.ops;
        self.saturations += other.saturations;
        self.inexact += other.inexact;
    }
}
