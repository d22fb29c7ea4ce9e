//! The numerical stress suite (SPEC §10, docs/stress.md): named cases, each with a threshold
//! derived from the units' documented bounds, run against the functional section of every
//! shipped device; and the width search ([`widths`]).
//!
//! A case returns a [`Measured`]: pass, fail, or a documented limit of that device with its
//! reason — a case a device cannot meet by design is never silently passed.
//!
//! **Models.** [`run_case`] takes a [`Model`]: [`Model::Reference`] runs a case's reference
//! form on each distinct functional section; [`Model::Device`] runs its device form (the
//! cycle-level `device::run` against the reference) on each device file, for the cases whose
//! [`Case::device`] is set (`span_walk`, `mesh_1m`). A new device-level case (e.g. a per-device
//! limit from the timing section) is a `device: Some(f)` entry and `Model::Device` in `models`.

pub mod bounds;
pub mod device;
pub mod devices;
pub mod memory;
pub mod pow;
pub mod probe;
pub mod scenes;
pub mod tris;
pub mod util;
pub mod walk;
pub mod widths;
pub mod znorm;

use std::time::Instant;

use serde::Serialize;

use crate::hw::{DeviceFile, Functional, PowConfig};

/// What a case concluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Within the threshold.
    Pass,
    /// Outside the threshold: a bug or a broken bound.
    Fail,
    /// The device cannot meet the case by design; the detail says why.
    Limit,
}

impl Outcome {
    /// The word printed in the table.
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Pass => "PASS",
            Outcome::Fail => "FAIL",
            Outcome::Limit => "LIMIT",
        }
    }
}

/// What a case measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measured {
    /// Pass, fail or limit.
    pub outcome: Outcome,
    /// The worst value of the case's metric.
    pub worst: f64,
    /// The threshold it is held to (`worst ≤ threshold` passes).
    pub threshold: f64,
    /// What `worst` measures, e.g. "error/bound" or "NMSE".
    pub metric: &'static str,
    /// Numbers behind the verdict and, for a limit, its reason.
    pub detail: String,
}

impl Measured {
    /// A verdict from `worst ≤ threshold` plus any hard failures listed in `problems`.
    pub fn judge(
        worst: f64,
        threshold: f64,
        metric: &'static str,
        problems: Vec<String>,
        detail: String,
    ) -> Measured {
        let ok = problems.is_empty() && worst <= threshold && worst.is_finite();
        let mut d = detail;
        if !problems.is_empty() {
            d = format!("{}; {d}", problems.join("; "));
        }
        Measured {
            outcome: if ok { Outcome::Pass } else { Outcome::Fail },
            worst,
            threshold,
            metric,
            detail: d,
        }
    }
}

/// A functional section under test and the devices that share it.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Device names (or a pow-kind label) for the report.
    pub label: String,
    /// The functional section.
    pub func: Functional,
    /// The device files sharing it (empty for the pow-kind variants).
    pub devices: Vec<DeviceFile>,
}

/// Which model a case exercises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The fixed-point reference rasterizer and the shading kernels, against the ideal renderer.
    Reference,
    /// The cycle-level device (`device::run`) against the reference; one row per device file.
    Device,
}

impl Model {
    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Model::Reference => "reference",
            Model::Device => "device",
        }
    }
}

/// Which variants a case runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variants {
    /// Each distinct functional section of the devices under test.
    Devices,
    /// Those, plus each pow kind explicitly on the default functional section.
    DevicesAndPowKinds,
}

/// One named case.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// Name (`--case`).
    pub name: &'static str,
    /// One line for the table.
    pub about: &'static str,
    /// Variants it runs on.
    pub variants: Variants,
    /// Models it runs on.
    pub models: &'static [Model],
    /// The case on the reference model.
    pub reference: fn(&Variant) -> Measured,
    /// The case on the device model (its variant holds one device file).
    pub device: Option<fn(&Variant) -> Measured>,
}

/// One row of the report.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub case: &'static str,
    /// Devices (or variant label).
    pub variant: String,
    /// Model.
    pub model: Model,
    /// The measurement.
    #[serde(flatten)]
    pub measured: Measured,
    /// Wall time of the case.
    pub seconds: f64,
}

/// Every case, in report order.
pub fn suite() -> Vec<Case> {
    const R: &[Model] = &[Model::Reference];
    const RD: &[Model] = &[Model::Reference, Model::Device];
    vec![
        Case {
            name: "znorm_antiparallel",
            about: "z-recurrence and its fallbacks, cos ψ from 1 to −1",
            variants: Variants::Devices,
            models: R,
            reference: znorm::case,
            device: None,
        },
        Case {
            name: "span_walk",
            about: "spans of 1..8192 px: incremental walk = direct evaluation",
            variants: Variants::Devices,
            models: RD,
            reference: walk::case,
            device: Some(device::span_walk),
        },
        Case {
            name: "pow_n",
            about: "pow units at n = 1..10000 against exact x^n",
            variants: Variants::DevicesAndPowKinds,
            models: R,
            reference: pow::case,
            device: None,
        },
        Case {
            name: "triangles_subpixel",
            about: "20 000 sub-pixel triangles",
            variants: Variants::Devices,
            models: R,
            reference: tris::subpixel,
            device: None,
        },
        Case {
            name: "triangles_sliver",
            about: "slivers 64..8192 px long, 1 sub-pixel unit to 2 px high",
            variants: Variants::Devices,
            models: R,
            reference: tris::sliver,
            device: None,
        },
        Case {
            name: "triangles_giant",
            about: "guard-band-sized triangles and a clipped ×10^6 plane",
            variants: Variants::Devices,
            models: R,
            reference: tris::giant,
            device: None,
        },
        Case {
            name: "coords_limit",
            about: "vertices at the coordinate limits, area2 = 1, depth 0→1",
            variants: Variants::Devices,
            models: R,
            reference: tris::coords_limit,
            device: None,
        },
        Case {
            name: "teapot_degenerate",
            about: "teapot poles and degenerate patches, levels 1..32",
            variants: Variants::Devices,
            models: R,
            reference: scenes::teapot_degenerate,
            device: None,
        },
        Case {
            name: "zero_normals",
            about: "zero and non-unit normals, fixed point and scene level",
            variants: Variants::Devices,
            models: R,
            reference: scenes::zero_normals,
            device: None,
        },
        Case {
            name: "mesh_1m",
            about: "1.3 M triangles at 1024×1024: memory O(mesh + framebuffer)",
            variants: Variants::Devices,
            models: RD,
            reference: memory::case,
            device: Some(device::mesh_1m),
        },
        Case {
            name: "no_nan",
            about: "built-in and hostile scenes: finite boundary, no NaN in f64",
            variants: Variants::Devices,
            models: R,
            reference: scenes::no_nan,
            device: None,
        },
    ]
}

/// Groups devices by functional section: one variant per distinct section, labelled with
/// every device name that shares it.
pub fn group_devices(devices: &[DeviceFile]) -> Vec<Variant> {
    let mut out: Vec<Variant> = Vec::new();
    for d in devices {
        match out.iter_mut().find(|v| v.func == d.functional) {
            Some(v) => {
                v.label.push(',');
                v.label.push_str(&d.name);
                v.devices.push(d.clone());
            }
            None => out.push(Variant {
                label: d.name.clone(),
                func: d.functional.clone(),
                devices: vec![d.clone()],
            }),
        }
    }
    out
}

/// The explicit pow-kind variants: the default functional section with each pow unit.
pub fn pow_kind_variants() -> Vec<Variant> {
    let kinds = [
        ("pow=exact", PowConfig::Exact),
        ("pow=square_multiply", PowConfig::SquareMultiply),
        ("pow=table(8)", PowConfig::Table { table_bits: 8 }),
        ("pow=table(16)", PowConfig::Table { table_bits: 16 }),
    ];
    kinds
        .iter()
        .map(|(l, p)| Variant {
            label: l.to_string(),
            func: Functional {
                pow: *p,
                ..Functional::default()
            },
            devices: Vec::new(),
        })
        .collect()
}

/// Runs one case on one model and variant.
pub fn run_case(case: &Case, model: Model, variant: &Variant) -> CaseResult {
    let t0 = Instant::now();
    let measured = match model {
        Model::Reference => (case.reference)(variant),
        Model::Device => match case.device {
            Some(d) => d(variant),
            None => Measured {
                outcome: Outcome::Fail,
                worst: f64::NAN,
                threshold: 0.0,
                metric: "-",
                detail: format!("case {} has no device form", case.name),
            },
        },
    };
    CaseResult {
        case: case.name,
        variant: variant.label.clone(),
        model,
        measured,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// Runs the named cases (all when `only` is empty) on every variant and model, calling
/// `progress` after each row.
pub fn run_suite(
    devices: &[DeviceFile],
    only: &[String],
    mut progress: impl FnMut(&CaseResult),
) -> Vec<CaseResult> {
    let groups = group_devices(devices);
    let mut rows = Vec::new();
    for case in suite() {
        if !only.is_empty() && !only.iter().any(|n| n == case.name) {
            continue;
        }
        let mut vs = groups.clone();
        if case.variants == Variants::DevicesAndPowKinds {
            for v in pow_kind_variants() {
                if !vs.iter().any(|g| g.func == v.func) {
                    vs.push(v);
                }
            }
        }
        let per_device: Vec<Variant> = devices
            .iter()
            .map(|d| Variant {
                label: d.name.clone(),
                func: d.functional.clone(),
                devices: vec![d.clone()],
            })
            .collect();
        for &m in case.models {
            let list = match m {
                Model::Reference => &vs,
                Model::Device => &per_device,
            };
            for v in list {
                let r = run_case(&case, m, v);
                progress(&r);
                rows.push(r);
            }
        }
    }
    rows
}
