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
    /// True when this probe wants [`Probe::transfer`] calls (the device taps its unit
    /// boundaries only if some probe does, so the fast path pays nothing otherwise).
    fn wants_transfers(&self) -> bool {
        false
    }
    /// Called for every word crossing a tapped unit boundary, after the cycle it crossed in.
    fn transfer(&mut self, _t: &Transfer) {}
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

/// Most fields a [`Transfer`] carries.
pub const MAX_FIELDS: usize = 24;

/// A unit boundary at which [`Probe::transfer`] sees words (golden vectors, docs/vectors.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Tap {
    /// A triangle accepted by setup.
    SetupIn,
    /// A set-up triangle accepted by dispatch.
    SetupOut,
    /// A span accepted by the interpolator.
    InterpIn,
    /// A pixel taken from the interpolator by the normaliser stage.
    InterpOut,
    /// A pixel issued to the normaliser unit (exact normalisation).
    NormIn,
    /// Its unit normal, taken by the lighting stage.
    NormOut,
    /// A span accepted by the z-recurrence sequencer, with its exact end normals.
    ZspanIn,
    /// The span leaving the sequencer for the interpolator.
    ZspanOut,
    /// A pixel issued to the lighting unit.
    LightIn,
    /// Its colour, taken by the pow stage.
    LightOut,
    /// A pixel issued to the pow unit.
    PowIn,
    /// A pixel leaving the pow unit for the pixel FIFO.
    PowOut,
    /// A fragment issued to a depth-test port.
    DepthIn,
    /// The same fragment's test result (and framebuffer write).
    DepthOut,
}

impl Tap {
    /// The unit whose boundary this is.
    pub fn unit(self) -> &'static str {
        match self {
            Tap::SetupIn | Tap::SetupOut => "setup",
            Tap::InterpIn | Tap::InterpOut => "interpolator",
            Tap::NormIn | Tap::NormOut => "normalizer",
            Tap::ZspanIn | Tap::ZspanOut => "znorm_span",
            Tap::LightIn | Tap::LightOut => "lighting",
            Tap::PowIn | Tap::PowOut => "pow",
            Tap::DepthIn | Tap::DepthOut => "depth",
        }
    }

    /// The field names, in the order of [`Transfer::v`].
    pub fn fields(self) -> &'static [&'static str] {
        match self {
            Tap::SetupIn => &[
                "tri", "x0", "y0", "z0", "nx0", "ny0", "nz0", "x1", "y1", "z1", "nx1", "ny1",
                "nz1", "x2", "y2", "z2", "nx2", "ny2", "nz2", "fnx", "fny", "fnz",
            ],
            Tap::SetupOut => &[
                "tri", "class", "flat_r", "flat_g", "flat_b", "z_a0", "z_gx", "z_gy", "p0_a0",
                "p0_gx", "p0_gy", "p1_a0", "p1_gx", "p1_gy", "p2_a0", "p2_gx", "p2_gy",
            ],
            Tap::InterpIn => &[
                "tri", "y", "xl", "xr", "last", "class", "start0", "start1", "start2", "start3",
                "gx0", "gx1", "gx2", "gx3",
            ],
            Tap::InterpOut => &[
                "tri", "x", "y", "z", "r", "g", "b", "nx", "ny", "nz", "flags",
            ],
            Tap::NormIn | Tap::NormOut | Tap::LightIn => &["tri", "x", "y", "nx", "ny", "nz"],
            Tap::ZspanIn => &[
                "tri", "y", "pxl", "pxr", "nax", "nay", "naz", "nbx", "nby", "nbz",
            ],
            Tap::ZspanOut => &["tri", "y", "pxl", "pxr"],
            Tap::LightOut => &["tri", "x", "y", "r", "g", "b", "pow"],
            Tap::PowIn | Tap::PowOut => &["tri", "x", "y"],
            Tap::DepthIn => &["tri", "x", "y", "z", "r", "g", "b"],
            Tap::DepthOut => &["tri", "x", "y", "z", "r", "g", "b", "write"],
        }
    }
}

/// One word crossing a unit boundary (a valid/ready handshake).
#[derive(Debug, Clone, Copy)]
pub struct Transfer {
    /// Which boundary.
    pub tap: Tap,
    /// Lane (the write port's lane for depth).
    pub lane: u16,
    /// Cycle of the handshake.
    pub cycle: u64,
    /// Field values in the order of [`Tap::fields`]; the rest are 0.
    pub v: [i128; MAX_FIELDS],
}
