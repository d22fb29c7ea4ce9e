//! The device responds as hardware would: accounting invariants, fast-forward equality,
//! parameter directions, a caught mutation, the VCD read back, midline coverage, and random
//! timing sections that never change the image.

use proptest::prelude::*;
use shadesim::device::dispatch::subdivide;
use shadesim::device::edge_walker::walk_rows;
use shadesim::device::vcd::VcdProbe;
use shadesim::device::{self, DeviceOutput, Fault, Probe, RunOptions};
use shadesim::hw::DeviceFile;
use shadesim::raster::coverage::covers;
use shadesim::raster::reference;
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig, ScreenMesh};
use shadesim::scene::Scene;
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

fn hw(name: &str) -> DeviceFile {
    DeviceFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("hw")
            .join(format!("{name}.json")),
    )
    .unwrap()
}

fn scene(name: &str, size: u32) -> (Scene, ScreenMesh) {
    let (mut s, _) = resolve(name).unwrap();
    s.width = size;
    s.height = size;
    let f = DeviceFile::builtin_default().functional;
    let sm = project(
        &s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    );
    (s, sm)
}

fn cfg(method: Method, normalize: Normalize) -> ShadeConfig {
    ShadeConfig {
        method,
        normalize,
        classifier: ClassifierKind::Thesis,
    }
}

fn run(s: &Scene, sm: &ScreenMesh, d: &DeviceFile, c: &ShadeConfig, no_ff: bool) -> DeviceOutput {
    device::run(
        s,
        sm,
        d,
        c,
        &mut RunOptions {
            no_fast_forward: no_ff,
            writers: true,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn wide_writer_cycles_record_the_same_cycles() {
    // A run past cycle u32::MAX widens the plane to 64 bits; starting wide takes that path.
    let (s, sm) = scene("teapot", 96);
    let d = hw("midline4");
    let c = cfg(Method::Adaptive, Normalize::Znorm);
    let narrow = run(&s, &sm, &d, &c, false);
    let mut dev = device::Device::new(&s, &sm, &d, &c);
    dev.widen_writer_cycles();
    let wide = dev.run(&mut RunOptions::default()).unwrap();
    let (n, w) = (narrow.writers.unwrap(), wide.writers.unwrap());
    assert!(matches!(n.cycle, device::WriterCycles::Narrow(_)));
    assert!(matches!(w.cycle, device::WriterCycles::Wide(_)));
    assert!(n.cycle.to_vec().iter().any(|&c| c > 0));
    assert_eq!(n.cycle.to_vec(), w.cycle.to_vec());
    assert_eq!(n.lane, w.lane);
    assert_eq!(
        (narrow.image, narrow.stats.cycles),
        (wide.image, wide.stats.cycles)
    );
}

#[test]
fn a_run_without_the_writer_record_is_the_same_run() {
    // No unit reads the record: leaving it out changes nothing but the record itself.
    let (s, sm) = scene("teapot", 128);
    let c = cfg(Method::Adaptive, Normalize::Znorm);
    for dev in ["midline4", "parallel4"] {
        let d = hw(dev);
        for no_ff in [false, true] {
            let with = run(&s, &sm, &d, &c, no_ff);
            let without = device::run(
                &s,
                &sm,
                &d,
                &c,
                &mut RunOptions {
                    no_fast_forward: no_ff,
                    ..Default::default()
                },
            )
            .unwrap();
            let rec = with.writers.as_ref().expect("asked for");
            assert!(
                without.writers.is_none(),
                "{dev}: a record nobody asked for"
            );
            assert_eq!(with.image, without.image, "{dev}: image");
            assert_eq!(with.depth, without.depth, "{dev}: depth");
            assert_eq!(with.stats.cycles, without.stats.cycles, "{dev}: cycles");
            assert_eq!(
                with.stats.units, without.stats.units,
                "{dev}: per-unit accounting"
            );
            // Every written pixel has a writer, and only those.
            for (i, &z) in with.depth.iter().enumerate() {
                assert_eq!(
                    z == u32::MAX,
                    rec.lane[i] == u8::MAX,
                    "{dev}: pixel {i}'s writer"
                );
            }
        }
    }
}

#[test]
fn the_lanes_order_within_a_cycle_changes_nothing_without_shared_lane_units() {
    // Without a shared lane unit the lanes tick in a fixed order; a run following a pixel
    // keeps the rotating order (its events are recorded in tick order). Both give the same
    // run: every statistic but the host's timing, the image and the depth buffer.
    let (s, sm) = scene("teapot", 128);
    for dev in ["midline4", "parallel4", "pipelined"] {
        let d = hw(dev);
        for (m, z) in [
            (Method::Adaptive, Normalize::Znorm),
            (Method::Phong, Normalize::Exact),
        ] {
            let c = cfg(m, z);
            let fixed = run(&s, &sm, &d, &c, true);
            let rotating = device::run(
                &s,
                &sm,
                &d,
                &c,
                &mut RunOptions {
                    no_fast_forward: true,
                    writers: true,
                    debug_pixel: Some((64, 64)),
                    ..Default::default()
                },
            )
            .unwrap();
            let (mut a, mut b) = (fixed.stats.clone(), rotating.stats.clone());
            for st in [&mut a, &mut b] {
                st.host_seconds = 0.0;
                st.sim_cycles_per_second = 0.0;
                st.sim_pixels_per_second = 0.0;
                st.slowdown = 0.0;
            }
            assert!(
                a.lanes.iter().filter(|l| l.pixels > 0).count() > 1,
                "{dev}: lanes in use"
            );
            assert_eq!(a, b, "{dev} {}: statistics", c.label());
            assert_eq!(fixed.image, rotating.image, "{dev} {}: image", c.label());
            assert_eq!(fixed.depth, rotating.depth, "{dev} {}: depth", c.label());
            assert_eq!(
                fixed.writers,
                rotating.writers,
                "{dev} {}: writers",
                c.label()
            );
        }
    }
}

#[test]
fn busy_stalled_idle_add_up_and_fast_forward_is_identical() {
    let (s, sm) = scene("teapot", 160);
    for dev in ["midline4", "iterative", "parallel4"] {
        let d = hw(dev);
        let c = cfg(Method::Adaptive, Normalize::Znorm);
        let a = run(&s, &sm, &d, &c, false);
        let b = run(&s, &sm, &d, &c, true);
        assert_eq!(
            a.image, b.image,
            "{dev}: image with and without fast-forward"
        );
        assert_eq!(a.stats.cycles, b.stats.cycles, "{dev}: cycles");
        assert_eq!(a.stats.units, b.stats.units, "{dev}: per-unit accounting");
        assert_eq!(a.writers, b.writers, "{dev}: writer records");
        assert_eq!(b.stats.cycles_skipped, 0);
        for st in [&a.stats, &b.stats] {
            for (n, u) in &st.units {
                assert_eq!(u.busy + u.stalled + u.idle, st.cycles, "{dev} {n}");
            }
            assert_eq!(st.pixels, st.lanes.iter().map(|l| l.pixels).sum::<u64>());
            assert_eq!(
                st.unit_ops["depth_test"], st.pixels,
                "pixels out = pixels shaded"
            );
        }
        eprintln!(
            "{dev}: {} cycles, {} skipped by fast-forward",
            a.stats.cycles, a.stats.cycles_skipped
        );
    }
}

fn with(mut d: DeviceFile, f: impl FnOnce(&mut DeviceFile)) -> DeviceFile {
    f(&mut d);
    d
}

#[test]
fn parameters_move_the_cycle_count_the_expected_way() {
    let (s, sm) = scene("teapot", 192);
    let c = cfg(Method::Phong, Normalize::Exact);
    let base = hw("midline4");
    let cyc = |d: &DeviceFile| run(&s, &sm, d, &c, false).stats.cycles;
    let f1 = cyc(&with(base.clone(), |d| {
        d.timing.fifos.pixel = 1;
        d.timing.fifos.lane = 1;
    }));
    let f64_ = cyc(&with(base.clone(), |d| {
        d.timing.fifos.pixel = 64;
        d.timing.fifos.lane = 64;
    }));
    assert!(
        f1 > f64_,
        "FIFO depth 1 ({f1}) must be slower than 64 ({f64_})"
    );
    let (ps, pb) = scene("plane", 128);
    let cp = |d: &DeviceFile| run(&ps, &pb, d, &c, false).stats.cycles;
    let w1 = cp(&with(base.clone(), |d| d.timing.write_ports = 1));
    let w4 = cp(&with(base.clone(), |d| d.timing.write_ports = 4));
    assert!(w1 > w4, "1 write port ({w1}) must be slower than 4 ({w4})");
    let p1 = cp(&with(base.clone(), |d| d.timing.units.pow.interval = 1));
    let p8 = cp(&with(base.clone(), |d| d.timing.units.pow.interval = 8));
    assert!(
        p8 > p1,
        "pow interval 8 ({p8}) must be slower than 1 ({p1})"
    );
    eprintln!("fifo 1/64: {f1}/{f64_}; ports 1/4: {w1}/{w4}; pow ii 1/8: {p1}/{p8}");
}

#[test]
fn an_edge_walker_off_by_one_is_caught() {
    let (s, sm) = scene("sphere", 96);
    let d = hw("midline4");
    let c = cfg(Method::Gouraud, Normalize::Exact);
    let r = reference::render(&s, &sm, &d.functional, &c).unwrap();
    let good = run(&s, &sm, &d, &c, false);
    assert_eq!(good.image, r.image);
    let bad = device::run(
        &s,
        &sm,
        &d,
        &c,
        &mut RunOptions {
            fault: Some(Fault::EdgeWalkerOffByOne),
            ..Default::default()
        },
    )
    .unwrap();
    assert_ne!(
        bad.image, r.image,
        "the injected fault must change the image"
    );
}

#[test]
fn midline_speedup_on_a_large_plane() {
    let (s, sm) = scene("plane", 256);
    let c = cfg(Method::Gouraud, Normalize::Exact);
    let b = run(&s, &sm, &hw("baseline"), &c, false)
        .stats
        .pixels_per_cycle;
    let m = run(&s, &sm, &hw("midline4"), &c, false)
        .stats
        .pixels_per_cycle;
    let p = run(&s, &sm, &hw("parallel4"), &c, false)
        .stats
        .pixels_per_cycle;
    assert!(m >= 3.5 * b, "midline4 {m} px/cycle against baseline {b}");
    eprintln!("plane 256²: baseline {b:.3}, midline4 {m:.3}, parallel4 {p:.3} px/cycle");
}

/// Parses a VCD: per signal name, cycles with value 1 (for 1-bit fire wires).
fn vcd_ones(text: &str, end: u64) -> std::collections::HashMap<String, u64> {
    let mut names = std::collections::HashMap::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.len() >= 5 && w[0] == "$var" {
            names.insert(w[3].to_string(), w[4].to_string());
        }
    }
    let mut val: std::collections::HashMap<String, (u64, u64)> = std::collections::HashMap::new();
    let mut ones: std::collections::HashMap<String, u64> = std::collections::HashMap::new();
    let mut t = 0u64;
    for line in text.lines() {
        if let Some(ts) = line.strip_prefix('#') {
            t = ts.parse().unwrap();
        } else if line.starts_with('0') || line.starts_with('1') {
            let (v, id) = line.split_at(1);
            let e = val.entry(id.to_string()).or_insert((0, t));
            if e.0 == 1 {
                *ones.entry(names[id].clone()).or_default() += t - e.1;
            }
            *e = (v.parse().unwrap(), t);
        }
    }
    for (id, (v, since)) in val {
        if v == 1 {
            *ones.entry(names[&id].clone()).or_default() += end - since;
        }
    }
    ones
}

#[test]
fn vcd_handshakes_equal_the_statistics_and_show_lane_activity() {
    let (s, sm) = scene("teapot", 128);
    let d = hw("midline4");
    let c = cfg(Method::Adaptive, Normalize::Znorm);
    let mut vcd = VcdProbe::new(Vec::new(), 0, u64::MAX);
    let out = {
        let probes: Vec<&mut dyn Probe> = vec![&mut vcd];
        device::run(
            &s,
            &sm,
            &d,
            &c,
            &mut RunOptions {
                probes,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let text = String::from_utf8(vcd.into_inner()).unwrap();
    assert!(text.contains("$enddefinitions"));
    let ones = vcd_ones(&text, out.stats.cycles);
    for (n, u) in &out.stats.units {
        let key = format!("{}_fire", n.replace('.', "_"));
        assert_eq!(ones.get(&key).copied().unwrap_or(0), u.handshakes, "{n}");
    }
    for l in 0..4 {
        let a = ones.get(&format!("lane{l}_active")).copied().unwrap_or(0);
        assert_eq!(a, out.stats.lanes[l].active_cycles, "lane {l}");
        assert!(a > 0, "lane {l} shows activity");
    }
}

fn tri_strategy() -> impl Strategy<Value = [(i64, i64); 3]> {
    prop::array::uniform3((-200i64..1200, -200i64..1200))
}

fn area2(v: &[(i64, i64); 3]) -> i64 {
    (v[1].0 - v[0].0) * (v[2].1 - v[0].1) - (v[2].0 - v[0].0) * (v[1].1 - v[0].1)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn midline_pieces_cover_exactly_the_parent(mut v in tri_strategy(), levels in 1u32..3) {
        if area2(&v) < 0 { v.swap(1, 2); }
        prop_assume!(area2(&v) > 0);
        let (w, h, sb) = (72u32, 72u32, 4u32);
        let mut hits = vec![0u8; (w * h) as usize];
        let mut pieces = Vec::new();
        subdivide(&v, sb, levels, &mut pieces);
        for (p, bits) in &pieces {
            prop_assert!(area2(p) > 0);
            walk_rows(p, *bits, w, h, |y, lo, hi| {
                for x in lo..=hi { hits[(y as u32 * w + x as u32) as usize] += 1; }
            });
        }
        for y in 0..h {
            for x in 0..w {
                let want = covers(&v, sb, x as i64, y as i64) as u8;
                prop_assert_eq!(hits[(y * w + x) as usize], want, "pixel ({}, {})", x, y);
            }
        }
    }

    #[test]
    fn random_timing_never_changes_the_image(
        lanes in 1u32..=8, midline in any::<bool>(), levels in 1u32..=2,
        lat in prop::array::uniform10(1u32..12), ii in prop::array::uniform10(1u32..6),
        fifo in prop::array::uniform3(1u32..=64), ports in 1u32..=4, seed in 0u64..1000, m in 0usize..7,
    ) {
        let mut d = hw("midline4");
        let t = &mut d.timing;
        t.lanes = lanes;
        t.dispatch = if midline { shadesim::hw::timing::Dispatch::Midline } else { shadesim::hw::timing::Dispatch::TriangleParallel };
        t.midline_levels = levels;
        t.write_ports = ports;
        t.fifos.triangle = fifo[0];
        t.fifos.lane = fifo[1];
        t.fifos.pixel = fifo[2];
        let u = &mut t.units;
        for (i, ut) in [&mut u.setup, &mut u.vertex_light, &mut u.edge_walker, &mut u.interpolator, &mut u.normalizer,
            &mut u.znorm_level, &mut u.znorm_node, &mut u.lighting, &mut u.pow, &mut u.depth_test].into_iter().enumerate() {
            ut.latency = lat[i];
            ut.interval = ii[i];
            ut.per_lane = (seed >> i) & 1 == 0 || i == 0 || i == 1 || i == 9;
        }
        let name = ["sphere", "teapot", "torus", "cube"][(seed % 4) as usize];
        let (s, sm) = scene(name, 48 + (seed % 3) as u32 * 16);
        let c = shadesim_methods()[m];
        let r = reference::render(&s, &sm, &d.functional, &c).unwrap();
        let mut sums = LevelSums::default();
        let out = device::run(&s, &sm, &d, &c, &mut RunOptions { probes: vec![&mut sums], writers: true, ..Default::default() }).unwrap();
        prop_assert!(out.image == r.image, "{} {}", name, c.label());
        // The FIFOs' on-change occupancy and the lanes' activity equal what a probe sees each cycle.
        let cy = out.stats.cycles as f64;
        prop_assert_eq!(out.stats.fifos.len(), sums.names.len());
        for (i, n) in sums.names.iter().enumerate() {
            let f = &out.stats.fifos[n];
            prop_assert!(f.mean == sums.occ[i] as f64 / cy && f.max == sums.max[i], "{} {}: FIFO {} occupancy {:?} against the per-cycle levels {} {}", name, c.label(), i, f, sums.occ[i], sums.max[i]);
        }
        for (k, l) in out.stats.lanes.iter().enumerate() {
            prop_assert_eq!(l.active_cycles, sums.active[k], "{} {}: lane {} activity", name, c.label(), k);
        }
        // Naps and fast-forward skip work, never change it: every unit ticking every cycle
        // gives the same cycles, per-unit accounting and write cycles.
        let plain = device::run(&s, &sm, &d, &c, &mut RunOptions {
            no_fast_forward: true,
            tick_every_unit: true,
            writers: true,
            ..Default::default()
        }).unwrap();
        prop_assert_eq!(plain.stats.cycles, out.stats.cycles, "{} {}: cycles", name, c.label());
        prop_assert!(plain.stats.units == out.stats.units, "{} {}: per-unit accounting", name, c.label());
        prop_assert!(plain.writers == out.writers, "{} {}: writer records", name, c.label());
        prop_assert!(plain.image == out.image, "{} {}: image", name, c.label());
        prop_assert!(plain.stats.fifos == out.stats.fifos, "{} {}: FIFO occupancy", name, c.label());
        prop_assert!(plain.stats.lanes == out.stats.lanes, "{} {}: lane activity", name, c.label());
        // Naps without fast-forward (the `--no-fast-forward` loop) give the same as well.
        let napped = device::run(&s, &sm, &d, &c, &mut RunOptions {
            no_fast_forward: true,
            writers: true,
            ..Default::default()
        }).unwrap();
        prop_assert_eq!(plain.stats.cycles, napped.stats.cycles, "{} {}: cycles (no fast-forward)", name, c.label());
        prop_assert!(plain.stats.units == napped.stats.units, "{} {}: per-unit accounting (no fast-forward)", name, c.label());
        prop_assert!(plain.writers == napped.writers, "{} {}: writer records (no fast-forward)", name, c.label());
        prop_assert!(plain.stats.fifos == napped.stats.fifos, "{} {}: FIFO occupancy (no fast-forward)", name, c.label());
        prop_assert!(plain.stats.lanes == napped.stats.lanes, "{} {}: lane activity (no fast-forward)", name, c.label());
    }
}

/// Sums what a probe sees each cycle: FIFO levels and lane activity weighted by the cycles
/// each view stands for (the oracle for the loop's own on-change accounting).
#[derive(Default)]
struct LevelSums {
    names: Vec<String>,
    occ: Vec<u64>,
    max: Vec<u32>,
    active: Vec<u64>,
}

impl Probe for LevelSums {
    fn start(&mut self, _units: &[String], fifos: &[String], _lanes: usize) {
        self.names = fifos.to_vec();
    }

    fn cycle(&mut self, v: &device::CycleView) {
        self.occ.resize(v.fifo_levels.len(), 0);
        self.max.resize(v.fifo_levels.len(), 0);
        self.active.resize(v.lane_active.len(), 0);
        for (i, &l) in v.fifo_levels.iter().enumerate() {
            self.occ[i] += l as u64 * v.repeat;
            self.max[i] = self.max[i].max(l);
        }
        for (a, &x) in self.active.iter_mut().zip(v.lane_active) {
            *a += x as u64 * v.repeat;
        }
    }
}

fn shadesim_methods() -> Vec<ShadeConfig> {
    let c = |method, normalize, classifier| ShadeConfig {
        method,
        normalize,
        classifier,
    };
    vec![
        c(Method::Flat, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Gouraud, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Phong, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Phong, Normalize::Znorm, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Exact, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Znorm, ClassifierKind::Thesis),
        c(Method::Adaptive, Normalize::Exact, ClassifierKind::Cone),
    ]
}
