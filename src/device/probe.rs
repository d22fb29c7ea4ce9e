//! The probe interface: one view of every simulated cycle, observed by the statistics, the
//! VCD writer and the pixel follower alike. The device itself does no I/O.

/// What every unit did in one cycle.
#[derive(Debug, Clone, Copy)]
pub struct CycleView<'a> {
    /// The cycle.
    pub cycle: u64,
    /// Cycles for which this view holds (> 1 after a fast-forward jump: nothing changes in
    /// between, and no handshake happens in the repeated cycles).
    pub repeat: u64,
    /// Per unit: its state (`ST_*`).
    pub states: &'a [u8],
    /// Per unit: a token entered it this cycle (valid and ready both high).
    pub fired: &'a [bool],
    /// FIFO levels, named by `Device::fifo_names`.
    pub fifo_levels: &'a [u32],
    /// Per lane: it holds work.
    pub lane_active: &'a [bool],
}

/// One stage's view of the followed pixel.
#[derive(Debug, Clone, Copy)]
pub struct PixelEvent {
    /// Cycle.
    pub cycle: u64,
    /// Unit.
    pub unit: &'static str,
    /// Lane (the pixel FIFO's lane at the depth unit).
    pub lane: u16,
    /// Pixel column.
    pub x: u32,
    /// Pixel row.
    pub y: u32,
    /// Triangle sequence number.
    pub triangle: u32,
    /// Values at this stage (see `labels`).
    pub values: [i64; 4],
    /// What `values` hold.
    pub labels: &'static str,
    /// The pixel's colour so far.
    pub color: [u8; 3],
}

/// An observer of the device.
pub trait Probe {
    /// Called once before the first cycle with the unit and FIFO names and the lane count.
    fn start(&mut self, _units: &[String], _fifos: &[String], _lanes: usize) {}
    /// Called after every simulated cycle (or fast-forward window).
    fn cycle(&mut self, _v: &CycleView) {}
    /// Called for each stage the followed pixel passes.
    fn pixel(&mut self, _e: &PixelEvent) {}
    /// Called once with the final cycle count.
    fn finish(&mut self, _cycles: u64) {}
}

/// Collects the followed pixel's events (`--debug-pixel`).
#[derive(Debug, Default, Clone)]
pub struct PixelTrace {
    /// Events in order.
    pub events: Vec<PixelEvent>,
}

impl Probe for PixelTrace {
    fn pixel(&mut self, e: &PixelEvent) {
        self.events.push(*e);
    }
}

impl PixelTrace {
    /// One line per event: cycle, unit, lane, triangle and values in hex and decimal.
    pub fn lines(&self) -> Vec<String> {
        self.events
            .iter()
            .map(|e| {
                let vals: Vec<String> = e.values.iter().map(|v| format!("{v} (0x{v:x})")).collect();
                format!(
                    "cycle {:>8}  {:<13} lane {}  tri {:>6}  ({},{})  [{}] = {}  rgb ({},{},{})",
                    e.cycle,
                    e.unit,
                    e.lane,
                    e.triangle,
                    e.x,
                    e.y,
                    e.labels,
                    vals.join(", "),
                    e.color[0],
                    e.color[1],
                    e.color[2]
                )
            })
            .collect()
    }
}
