//! Area from synthesis (docs/rtl.md §Area): each RTL unit at a device's formats and latency,
//! mapped by Yosys to a generic gate library, counted in cells and in NAND2 equivalents by
//! [`NAND2_EQ`]. Results live in a committed table (`hw/rtl/area.json`) keyed by
//! (unit, variant, parameters), so `shadesim area` needs no Yosys for the shipped devices.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use crate::hw::timing::UnitTiming;
use crate::hw::DeviceFile;

/// NAND2 equivalents of Yosys's generic gates (`abc -g`): the usual static-CMOS
/// transistor-count ratios (NAND2 = 4 transistors = 1).
pub const NAND2_EQ: [(&str, f64); 10] = [
    ("$_NOT_", 0.67),
    ("$_NAND_", 1.0),
    ("$_NOR_", 1.0),
    ("$_AND_", 1.33),
    ("$_OR_", 1.33),
    ("$_ANDNOT_", 1.33),
    ("$_ORNOT_", 1.33),
    ("$_XOR_", 2.33),
    ("$_XNOR_", 2.33),
    ("$_MUX_", 2.33),
];

/// NAND2 equivalents of a D flip-flop; one more for a synchronous or asynchronous set/reset,
/// one more for an enable (the gate or mux each adds).
pub const DFF_NAND2: f64 = 4.33;

/// NAND2 equivalents of one cell type; None for a type the mapping does not know.
pub fn nand2_of(cell: &str) -> Option<f64> {
    if let Some(&(_, v)) = NAND2_EQ.iter().find(|(n, _)| cell == *n) {
        return Some(v);
    }
    // Flops: $_DFF_P_, $_DFFE_PP_, $_SDFF_PP0_, $_SDFFE_PP0P_, $_SDFFCE_PP1P_, $_ADFF_…, $_DFFSR_…
    let kind = cell.strip_prefix("$_")?.split('_').next()?;
    let (reset, rest) = if let Some(r) = kind.strip_prefix("SDFF") {
        (true, r)
    } else if let Some(r) = kind.strip_prefix("ADFF") {
        (true, r)
    } else if let Some(r) = kind.strip_prefix("DFFSR") {
        (true, r)
    } else {
        (false, kind.strip_prefix("DFF")?)
    };
    let enable = match rest {
        "" => false,
        "E" | "CE" => true,
        _ => return None,
    };
    Some(DFF_NAND2 + reset as u8 as f64 + enable as u8 as f64)
}

/// Why an area could not be given.
#[derive(Debug, thiserror::Error)]
pub enum AreaError {
    /// The table has no entry and Yosys is not there to make it.
    #[error("area table {table} has no entry for {key}; with Yosys installed, run `shadesim area --hw {hw} --synthesize` to add it")]
    Missing {
        /// The table file.
        table: String,
        /// The entry's key.
        key: String,
        /// The device file.
        hw: String,
    },
    /// Yosys failed or printed no statistics.
    #[error("yosys on {unit}: {msg}")]
    Yosys {
        /// The unit.
        unit: String,
        /// What went wrong.
        msg: String,
    },
    /// The table could not be read or written.
    #[error("{path}: {msg}")]
    Table {
        /// The file.
        path: String,
        /// What went wrong.
        msg: String,
    },
    /// The device's formats are outside the RTL's.
    #[error(transparent)]
    Rtl(#[from] super::RtlError),
}

/// One synthesized unit: its cells by type and their NAND2 equivalents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Cells by Yosys type.
    pub cells: BTreeMap<String, u64>,
    /// Total cells.
    pub total_cells: u64,
    /// NAND2 equivalents by [`NAND2_EQ`].
    pub nand2: f64,
    /// Flip-flop bits among the cells.
    pub flops: u64,
}

/// The committed table: key → entry.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Table {
    /// What made the entries.
    pub tool: String,
    /// Entries keyed `unit/variant/param=value,…`.
    pub entries: BTreeMap<String, Entry>,
}

/// The table's default place: `hw/rtl/area.json` beside the RTL.
pub fn default_table() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("hw/rtl/area.json")
}

/// The RTL directory the table was made from.
pub fn rtl_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("hw/rtl")
}

impl Table {
    /// Reads a table (a missing file is an empty table).
    pub fn load(path: &Path) -> Result<Table, AreaError> {
        match std::fs::read_to_string(path) {
            Ok(t) => serde_json::from_str(&t).map_err(|e| AreaError::Table {
                path: path.display().to_string(),
                msg: e.to_string(),
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Table::default()),
            Err(e) => Err(AreaError::Table {
                path: path.display().to_string(),
                msg: e.to_string(),
            }),
        }
    }

    /// Writes the table atomically.
    pub fn save(&self, path: &Path) -> Result<(), AreaError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| AreaError::Table {
            path: path.display().to_string(),
            msg: e.to_string(),
        })? + "\n";
        crate::util::write_atomic(path, text.as_bytes()).map_err(|e| AreaError::Table {
            path: path.display().to_string(),
            msg: e.to_string(),
        })
    }
}

/// One RTL unit of a device: the module, its files and parameters, how many the device has.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitSpec {
    /// Report name.
    pub name: &'static str,
    /// Verilog module.
    pub module: &'static str,
    /// Files beside the shared `fx_*.v`.
    pub files: &'static [&'static str],
    /// Parameters (name, value), the latency last.
    pub params: Vec<(&'static str, i64)>,
    /// `pipelined` or `estimated:<latency>/<interval>` (see [`variant`]).
    pub variant: String,
    /// True when no RTL variant has the device's timing (docs/rtl.md's rule).
    pub estimated: bool,
    /// Instances in the device (per lane × lanes, or per port, or one).
    pub instances: u32,
}

impl UnitSpec {
    /// The table key: `unit/variant/p=v,…` (the variant is the RTL's: always pipelined).
    pub fn key(&self) -> String {
        let p: Vec<String> = self
            .params
            .iter()
            .map(|(n, v)| format!("{n}={v}"))
            .collect();
        format!("{}/pipelined/{}", self.module, p.join(","))
    }
}

/// The variant label of a timing and whether its area is estimated: interval 1 is the
/// pipelined RTL itself; any other interval (an iterative unit, or one accepting every few
/// cycles) has no RTL of its own and is given the pipelined unit's area at the same latency,
/// an upper bound, marked estimated.
pub fn variant(t: &UnitTiming) -> (String, bool) {
    if t.interval <= 1 {
        ("pipelined".into(), false)
    } else if t.interval == t.latency {
        (format!("iterative {}/{}", t.latency, t.interval), true)
    } else {
        (
            format!("interval {} (latency {})", t.interval, t.latency),
            true,
        )
    }
}

/// Every RTL unit of `dev` with its parameters (the params header's values).
pub fn units(dev: &DeviceFile) -> Result<Vec<UnitSpec>, AreaError> {
    super::params_header(dev, &dev.name)?;
    let func = &dev.functional;
    let f = &func.formats;
    let r = &func.rounding;
    let t = &dev.timing;
    let u = &t.units;
    let m = |x: crate::fixed::Rounding| super::rmode(x);
    let lanes = |ut: &UnitTiming| if ut.per_lane { t.lanes } else { 1 };
    let (nw, dw) = super::div_widths(func);
    let mk = |name, module, files, params: Vec<(&'static str, i64)>, ut: &UnitTiming, n| {
        let (variant, estimated) = variant(ut);
        UnitSpec {
            name,
            module,
            files,
            params,
            variant,
            estimated,
            instances: n,
        }
    };
    let w = |x: crate::fixed::Format| x.width() as i64;
    let fr = |x: crate::fixed::Format| x.frac() as i64;
    let light = UnitTiming {
        latency: u.lighting.latency + u.pow.latency,
        interval: u.lighting.interval.max(u.pow.interval),
        per_lane: u.lighting.per_lane,
    };
    Ok(vec![
        mk(
            "interpolator (depth channel)",
            "span_interp",
            &["span_interp.v"],
            vec![
                ("ACC_W", 64),
                ("SHIFT", func.gradient_extra_bits as i64),
                ("MODE", m(r.interp)),
                ("OW", w(f.depth)),
                ("OS", 0),
            ],
            &u.interpolator,
            lanes(&u.interpolator),
        ),
        mk(
            "interpolator (3 attribute channels)",
            "span_interp",
            &["span_interp.v"],
            vec![
                ("ACC_W", 64),
                ("SHIFT", func.gradient_extra_bits as i64),
                ("MODE", m(r.interp)),
                ("OW", w(f.normal)),
                ("OS", 1),
            ],
            &u.interpolator,
            3 * lanes(&u.interpolator),
        ),
        mk(
            "normalizer",
            "normalizer",
            &["normalizer.v"],
            vec![
                ("NW", w(f.normal)),
                ("NF", fr(f.normal)),
                ("L2W", w(f.len2)),
                ("L2F", fr(f.len2)),
                ("RW", w(f.rsqrt)),
                ("RF", fr(f.rsqrt)),
                ("MODE", m(r.normalize)),
                ("LAT", u.normalizer.latency as i64),
            ],
            &u.normalizer,
            lanes(&u.normalizer),
        ),
        mk(
            "znorm_level",
            "znorm_level",
            &["znorm_level.v"],
            vec![
                ("DW", w(f.dot)),
                ("DF", fr(f.dot)),
                ("ZW", w(f.znorm_z)),
                ("ZF", fr(f.znorm_z)),
                ("RW", w(f.znorm_recip)),
                ("RF", fr(f.znorm_recip)),
                ("MODE", m(r.normalize)),
                ("LAT", u.znorm_level.latency as i64),
            ],
            &u.znorm_level,
            lanes(&u.znorm_level),
        ),
        mk(
            "znorm_node",
            "znorm_node",
            &["znorm_node.v"],
            vec![
                ("NW", w(f.normal)),
                ("RW", w(f.znorm_recip)),
                ("RF", fr(f.znorm_recip)),
                ("MODE", m(r.normalize)),
                ("LAT", u.znorm_node.latency as i64),
            ],
            &u.znorm_node,
            lanes(&u.znorm_node),
        ),
        mk(
            "lighting + pow",
            "lighting",
            &["diffuse.v", "specular.v", "pow_sqmul.v", "lighting.v"],
            vec![
                ("NW", w(f.normal)),
                ("NF", fr(f.normal)),
                ("DW", w(f.dot)),
                ("DF", fr(f.dot)),
                ("CW", w(f.color)),
                ("CF", fr(f.color)),
                ("AW", w(f.accum)),
                ("AF", fr(f.accum)),
                ("PW", w(f.pow)),
                ("PF", fr(f.pow)),
                ("NB", super::POW_N_BITS as i64),
                ("WMAX", super::pow_work_max(func) as i64),
                ("MODE", m(r.lighting)),
                ("OMODE", m(r.output)),
                ("LAT", light.latency as i64),
            ],
            &light,
            lanes(&light),
        ),
        mk(
            "depth_test",
            "depth_test",
            &["depth_test.v"],
            vec![("ZW", w(f.depth)), ("LAT", u.depth_test.latency as i64)],
            &u.depth_test,
            if u.depth_test.per_lane {
                t.lanes
            } else {
                t.write_ports
            },
        ),
        mk(
            "setup plane divider",
            "plane_div",
            &["plane_div.v"],
            vec![
                ("NW", nw as i64),
                ("DW", dw as i64),
                ("MODE", m(r.setup)),
                ("LAT", u.setup.latency as i64),
            ],
            &u.setup,
            lanes(&u.setup),
        ),
    ])
}

/// Units the device times that have no RTL (not counted in the total).
pub const NOT_IN_RTL: [&str; 2] = ["vertex_light", "edge_walker"];

/// FIFO and buffer storage of `dev` in bits: triangle FIFO entries hold a `setup.in` word,
/// lane FIFO entries a `setup.out` word, pixel FIFO entries a `depth.in` word (lane fields
/// dropped).
pub fn storage_bits(dev: &DeviceFile) -> u64 {
    let wd = crate::vectors::layout::Widths::new(&dev.functional);
    let width = |s: &str| wd.layout(s).map(|l| l.width as u64 - 4).unwrap_or(0);
    let t = &dev.timing;
    let f = &t.fifos;
    f.triangle as u64 * width("setup.in")
        + t.lanes as u64 * (f.lane as u64 * width("setup.out") + f.pixel as u64 * width("depth.in"))
}

/// True when Yosys runs here.
pub fn have_yosys() -> bool {
    Command::new("yosys").arg("-V").output().is_ok()
}

/// The shared arithmetic files every unit reads.
const LIB: [&str; 8] = [
    "fx_requant.v",
    "fx_pipe.v",
    "fx_udiv.v",
    "fx_isqrt.v",
    "fx_rsqrt.v",
    "fx_sqrt.v",
    "fx_recip.v",
    "fx_dot3.v",
];

/// The Yosys script of a unit: read, set parameters, synthesize flat, map to the generic
/// gates with ABC, print statistics.
pub fn yosys_script(spec: &UnitSpec, rtl: &Path) -> String {
    let files: Vec<String> = LIB
        .iter()
        .chain(spec.files)
        .map(|f| rtl.join(f).display().to_string())
        .collect();
    let sets: Vec<String> = spec
        .params
        .iter()
        .map(|(n, v)| format!("-set {n} {v}"))
        .collect();
    format!(
        "read_verilog {}\nchparam {} {}\nsynth -flatten -noabc -top {}\nabc -fast -g AND,NAND,OR,NOR,XOR,XNOR,ANDNOT,ORNOT,MUX\nopt_clean\nstat\n",
        files.join(" "),
        sets.join(" "),
        spec.module,
        spec.module
    )
}

/// Runs Yosys on one unit (RTL from `rtl`) and parses its statistics.
pub fn synthesize(spec: &UnitSpec, rtl: &Path) -> Result<Entry, AreaError> {
    let err = |msg: String| AreaError::Yosys {
        unit: spec.key(),
        msg,
    };
    let out = Command::new("yosys")
        .arg("-p")
        .arg(yosys_script(spec, rtl).replace('\n', "; "))
        .output()
        .map_err(|e| err(format!("cannot run yosys: {e}")))?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let tail: Vec<&str> = text.lines().rev().take(5).collect();
        return Err(err(format!(
            "exit {:?}: {}",
            out.status.code(),
            tail.join(" | ")
        )));
    }
    let e = parse_stat(&text).ok_or_else(|| err("no cell statistics in its output".into()))?;
    if let Some(c) = e.cells.keys().find(|c| nand2_of(c).is_none()) {
        return Err(err(format!(
            "cell type {c} has no NAND2 equivalent in the mapping"
        )));
    }
    Ok(e)
}

/// The cell counts of the last `stat` in Yosys's output.
pub fn parse_stat(text: &str) -> Option<Entry> {
    let start = text.rfind("Number of cells:")?;
    let mut cells = BTreeMap::new();
    let mut lines = text[start..].lines();
    let total: u64 = lines.next()?.split(':').nth(1)?.trim().parse().ok()?;
    for l in lines {
        let mut it = l.split_whitespace();
        match (it.next(), it.next(), it.next()) {
            (Some(c), Some(n), None) if c.starts_with('$') => {
                cells.insert(c.to_string(), n.parse().ok()?);
            }
            _ if l.trim().is_empty() => continue,
            _ => break,
        }
    }
    let mut nand2 = 0.0;
    let mut flops = 0;
    for (c, n) in &cells {
        nand2 += nand2_of(c).unwrap_or(f64::NAN) * *n as f64;
        if c.contains("DFF") {
            flops += n;
        }
    }
    Some(Entry {
        cells,
        total_cells: total,
        nand2: (nand2 * 100.0).round() / 100.0,
        flops,
    })
}

/// The key without its trailing latency parameter, and that latency.
fn split_lat(key: &str) -> Option<(&str, i64)> {
    let (head, lat) = key.rsplit_once(",LAT=")?;
    Some((head, lat.parse().ok()?))
}

/// A unit's (cells, NAND2) of one instance from the table: its own entry, or — for an
/// estimated timing — the entry of the same unit and formats at the nearest latency plus the
/// registers of the stages in between (that entry's flops per stage, as D flip-flops).
pub fn lookup(table: &Table, spec: &UnitSpec) -> Option<(u64, f64)> {
    let key = spec.key();
    if let Some(e) = table.entries.get(&key) {
        return Some((e.total_cells, e.nand2));
    }
    if !spec.estimated {
        return None;
    }
    let (head, lat) = split_lat(&key)?;
    let (e, l) = table
        .entries
        .iter()
        .filter_map(|(k, e)| {
            let (h, l) = split_lat(k)?;
            (h == head && l > 0).then_some((e, l))
        })
        .min_by_key(|(_, l)| (l - lat).abs())?;
    let per_stage = e.flops as f64 / l as f64;
    let extra = (lat - l) as f64 * per_stage;
    Some((
        (e.total_cells as f64 + extra).max(0.0).round() as u64,
        ((e.nand2 + extra * DFF_NAND2) * 100.0).round() / 100.0,
    ))
}

/// One unit's line of the area report.
#[derive(Debug, Clone, Serialize)]
pub struct UnitArea {
    /// Unit.
    pub name: String,
    /// Timing variant.
    pub variant: String,
    /// Instances in the device.
    pub instances: u32,
    /// Cells of one instance.
    pub cells: u64,
    /// NAND2 equivalents of all instances.
    pub nand2: f64,
    /// True when no RTL variant has the device's timing.
    pub estimated: bool,
}

/// `shadesim area`'s report.
#[derive(Debug, Clone, Serialize)]
pub struct AreaReport {
    /// Per unit.
    pub units: Vec<UnitArea>,
    /// FIFO and buffer storage, bits.
    pub storage_bits: u64,
    /// Sum of the units' NAND2 equivalents (storage not included).
    pub total_nand2: f64,
}

/// The area of `dev` from the table at `table`; entries missing from it are synthesized
/// when `synthesize` is set or Yosys is installed (and added to the table), otherwise an
/// error names the first missing entry. Returns the report and whether the table changed.
pub fn area(
    dev: &DeviceFile,
    hw: &str,
    table_path: &Path,
    refresh: bool,
) -> Result<(AreaReport, bool), AreaError> {
    let mut table = Table::load(table_path)?;
    let mut changed = false;
    let mut out = Vec::new();
    let rtl = rtl_dir();
    for spec in units(dev)? {
        let key = spec.key();
        let found = if refresh { None } else { lookup(&table, &spec) };
        let (cells, nand2) = match found {
            Some(v) => v,
            None => {
                if !have_yosys() {
                    return Err(AreaError::Missing {
                        table: table_path.display().to_string(),
                        key,
                        hw: hw.to_string(),
                    });
                }
                let e = synthesize(&spec, &rtl)?;
                table.tool = yosys_version();
                let v = (e.total_cells, e.nand2);
                table.entries.insert(key, e);
                changed = true;
                v
            }
        };
        out.push(UnitArea {
            name: spec.name.to_string(),
            variant: spec.variant.clone(),
            instances: spec.instances,
            cells,
            nand2: (nand2 * spec.instances as f64 * 100.0).round() / 100.0,
            estimated: spec.estimated,
        });
    }
    if changed {
        table.save(table_path)?;
    }
    let total = out.iter().map(|u| u.nand2).sum::<f64>();
    Ok((
        AreaReport {
            units: out,
            storage_bits: storage_bits(dev),
            total_nand2: (total * 100.0).round() / 100.0,
        },
        changed,
    ))
}

/// The installed Yosys's version line.
pub fn yosys_version() -> String {
    Command::new("yosys")
        .arg("-V")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|_| "yosys".into())
}

/// The committed table as built into this binary (so a copied binary still knows the shipped
/// devices' areas).
const BUILT_IN: &str = include_str!("../../hw/rtl/area.json");

/// The table-only area of `dev` (no Yosys): None when an entry is missing. Reads the table
/// file when it is there (entries added since the build), else the built-in copy.
pub fn table_area(dev: &DeviceFile) -> Option<AreaReport> {
    let table = match std::fs::read_to_string(default_table()) {
        Ok(t) => serde_json::from_str::<Table>(&t).ok()?,
        Err(_) => serde_json::from_str::<Table>(BUILT_IN).ok()?,
    };
    let mut out = Vec::new();
    for spec in units(dev).ok()? {
        let (cells, nand2) = lookup(&table, &spec)?;
        out.push(UnitArea {
            name: spec.name.to_string(),
            variant: spec.variant.clone(),
            instances: spec.instances,
            cells,
            nand2: (nand2 * spec.instances as f64 * 100.0).round() / 100.0,
            estimated: spec.estimated,
        });
    }
    let total = out.iter().map(|u| u.nand2).sum::<f64>();
    Some(AreaReport {
        units: out,
        storage_bits: storage_bits(dev),
        total_nand2: (total * 100.0).round() / 100.0,
    })
}
