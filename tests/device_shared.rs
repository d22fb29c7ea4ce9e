//! Accounting of lane units that one instance serves for all lanes (`per_lane: false`): a
//! lane counts `busy` only for its own operations and intervals; a lane without work is
//! `idle` while another lane uses the unit, and a lane with work waits `stalled_resource`
//! (or `stalled_output_full`). Cycles, images and per-unit totals stay consistent with and
//! without fast-forward.

use shadesim::device::{self, RunOptions};
use shadesim::hw::timing::Dispatch;
use shadesim::hw::DeviceFile;
use shadesim::scene::file::resolve;
use shadesim::scene::screen::{project, ProjectConfig};
use shadesim::shade::{ClassifierKind, Method, Normalize, ShadeConfig};

#[test]
fn shared_walker_and_interpolator_count_only_their_own_lane_busy() {
    let mut d = DeviceFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw/midline4.json"),
    )
    .unwrap();
    d.timing.dispatch = Dispatch::TriangleParallel;
    let u = &mut d.timing.units;
    u.edge_walker.per_lane = false;
    u.edge_walker.interval = 2;
    u.interpolator.per_lane = false;
    u.interpolator.interval = 2;
    let (mut s, _) = resolve("teapot").unwrap();
    s.width = 96;
    s.height = 96;
    let f = &d.functional;
    let sm = project(
        &s,
        &ProjectConfig {
            subpixel_bits: f.subpixel_bits,
            guard_band_px: f.guard_band_px,
        },
    );
    let c = ShadeConfig {
        method: Method::Adaptive,
        normalize: Normalize::Znorm,
        classifier: ClassifierKind::Thesis,
    };
    let run = |no_ff: bool| {
        device::run(
            &s,
            &sm,
            &d,
            &c,
            &mut RunOptions {
                no_fast_forward: no_ff,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (a, b) = (run(true), run(false));
    assert_eq!(a.image, b.image);
    assert_eq!(
        a.stats.units, b.stats.units,
        "fast-forward changes no count"
    );
    let st = &a.stats;
    let (mut walker_busy, mut interp_busy, mut resource) = (0, 0, 0);
    for (l, lane) in st.lanes.iter().enumerate() {
        let w = st.units[&format!("lane{l}.edge_walker")];
        let i = st.units[&format!("lane{l}.interpolator")];
        for x in [w, i] {
            assert_eq!(x.busy + x.stalled + x.idle, st.cycles);
        }
        // Each row and each pixel holds the shared unit for its interval, on its own lane.
        assert_eq!(
            w.busy,
            2 * lane.rows,
            "lane {l}: walker busy = rows × interval"
        );
        assert_eq!(
            i.busy,
            2 * lane.pixels,
            "lane {l}: interpolator busy = pixels × ii"
        );
        walker_busy += w.busy;
        interp_busy += i.busy;
        resource += w.stalled_resource + i.stalled_resource;
    }
    // One instance each: the lanes' busy cycles never overlap.
    assert!(walker_busy <= st.cycles && interp_busy <= st.cycles);
    assert!(resource > 0, "lanes with work wait for the shared units");
}
