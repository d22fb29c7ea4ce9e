//! `shadesim bench` and `shadesim reproduce` end to end.

use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shadesim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn json(c: &mut Command) -> serde_json::Value {
    let o = c.output().expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON")
}

#[test]
fn reproduce_agrees_with_simulate_and_gives_a_verdict_per_claim() {
    let r = json(bin().args(["reproduce", "--json", "--repeats", "3"]));
    let claims = r["claims"].as_array().expect("claims");
    let ids: Vec<&str> = claims
        .iter()
        .map(|c| c["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, ["M1a", "M1b", "M2", "M3"]);
    for c in claims {
        let v = c["verdict"].as_str().expect("verdict");
        assert!(
            ["holds", "holds_under_conditions", "refuted"].contains(&v),
            "{v}"
        );
        assert!(!c["reading"].as_str().expect("reading").is_empty());
    }
    // One comparison of each claim, both sides, against `simulate --json`.
    let mut checked = 0;
    for (ci, xi) in [(0usize, 1usize), (1, 0), (2, 4), (3, 1)] {
        let x = &claims[ci]["comparisons"][xi];
        for side in ["before", "after"] {
            let run = &x[side];
            let args: Vec<String> = run["simulate_args"]
                .as_array()
                .expect("args")
                .iter()
                .map(|a| a.as_str().expect("str").to_string())
                .collect();
            let s = json(bin().arg("simulate").args(&args).arg("--json"));
            assert_eq!(
                s["cycles"], run["cycles"],
                "reproduce and simulate {args:?} agree on cycles"
            );
            assert_eq!(s["device"], run["device"]);
            assert_eq!(s["method"], run["method"]);
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
    // The speed-ups are the ratios of the cycles shown.
    let x = &claims[0]["comparisons"][0];
    let ratio =
        x["before"]["cycles"].as_f64().expect("c") / x["after"]["cycles"].as_f64().expect("c");
    assert!((x["speedup_cycles"].as_f64().expect("s") - ratio).abs() < 1e-12);
}

#[test]
fn bench_measures_every_method_and_draws_both_plots() {
    let dir = std::env::temp_dir().join(format!("shadesim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let plot = dir.join("p.svg");
    let r = json(
        bin()
            .args([
                "bench",
                "--scene",
                "icosphere",
                "--hw",
                "hw/baseline.json",
                "--hw",
                "hw/midline4.json",
            ])
            .args(["--repeats", "3", "--json", "--plot"])
            .arg(&plot),
    );
    let rows = r["results"].as_array().expect("rows");
    let names: Vec<&str> = rows
        .iter()
        .map(|x| x["method"].as_str().expect("m"))
        .collect();
    assert_eq!(
        names,
        [
            "flat",
            "gouraud",
            "gouraud ×4 tris",
            "phong",
            "phong+znorm",
            "adaptive",
            "adaptive+znorm",
            "adaptive (cone)",
            "adaptive+znorm (cone)"
        ]
    );
    let nmse = |i: usize| rows[i]["nmse"].as_f64().expect("nmse");
    assert!(
        nmse(0) > nmse(1) && nmse(1) > nmse(3),
        "flat > gouraud > phong in error"
    );
    assert!(nmse(2) < nmse(1), "4× the triangles lowers Gouraud's error");
    assert_eq!(
        r["scenes"][0]["finer_triangles"],
        4 * r["scenes"][0]["triangles"].as_u64().expect("t")
    );
    for x in rows {
        let h = &x["host"];
        assert!(h["repeats"].as_u64().expect("n") >= 3);
        assert!(h["min"].as_f64().expect("min") <= h["median"].as_f64().expect("med"));
        assert!(h["median"].as_f64().expect("med") <= h["max"].as_f64().expect("max"));
        let devs = x["devices"].as_array().expect("devices");
        assert_eq!(devs.len(), 2);
        assert!(devs
            .iter()
            .all(|d| d["bit_exact"] == true && d["cycles"].as_u64().expect("c") > 0));
    }
    assert!(rows.iter().any(|x| x["pareto_host"] == true));
    let svg = std::fs::read_to_string(&plot).expect("svg");
    assert!(svg.contains("<svg") && svg.contains("Pareto front"));
    let png = std::fs::read(dir.join("p.png")).expect("png");
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&dir);
}
