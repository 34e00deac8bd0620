//! `ergoscan simulate` end to end: the study's files, the same bytes on any thread count, episodes,
//! scenario files, and bad input (exit 2, one line naming the field, nothing half-written).

use ergoscan_tests::run_ergoscan;
use std::path::Path;

const FAST: [&str; 6] = ["--trials", "6", "--method", "mh", "--rollouts", "100"];

fn study(dir: &Path, out: &str, extra: &[&str]) -> ergoscan_tests::Run {
    let mut args = vec!["simulate", "--quiet", "--out", out];
    args.extend_from_slice(&FAST);
    args.extend_from_slice(extra);
    run_ergoscan(dir, &args)
}

#[test]
fn a_study_writes_its_tables_json_and_plot_the_same_on_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let one = study(dir.path(), "one", &["--threads", "1"]);
    assert_eq!(one.code, Some(0), "{}", one.stderr);
    let two = study(dir.path(), "two", &["--threads", "2"]);
    assert_eq!(two.code, Some(0), "{}", two.stderr);
    for f in ["tables.md", "study.json", "bce_by_step.png"] {
        let a = std::fs::read(dir.path().join("one").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("two").join(f)).unwrap();
        assert!(a == b, "{f} differs between 1 and 2 threads");
    }
    let tables = std::fs::read_to_string(dir.path().join("one/tables.md")).unwrap();
    assert!(tables.contains("## Table I: BCE loss on the anomalous regions"));
    assert!(
        tables.contains("| Random |")
            && tables.contains("| 0.396 |")
            && tables.contains("| 0.622 |")
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("one/study.json")).unwrap()).unwrap();
    assert_eq!(json["format"], "ergoscan-study");
    assert_eq!(json["trials"], 6);
    let policies = json["policies"].as_array().unwrap();
    assert_eq!(policies.len(), 3);
    assert_eq!(policies[2]["label"], "ergodic-mh");
    assert_eq!(policies[0]["by_step"].as_array().unwrap().len(), 21);
    let png = image::open(dir.path().join("one/bce_by_step.png")).unwrap();
    // Three policies: two legend rows under the panels.
    assert_eq!((png.width(), png.height()), (1400, 608));
    // Another number of moves is not the paper's study: no paper column.
    let short = study(dir.path(), "short", &["--steps", "5"]);
    assert_eq!(short.code, Some(0), "{}", short.stderr);
    let tables = std::fs::read_to_string(dir.path().join("short/tables.md")).unwrap();
    assert!(
        !tables.contains("BCE (paper)") && tables.contains("| Random |"),
        "{tables}"
    );
}

#[test]
fn a_dumped_scenario_file_gives_the_built_in_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let dump = run_ergoscan(
        dir.path(),
        &[
            "simulate",
            "--scenario",
            "paper-tank-directed",
            "--dump-scenario",
            "tank.json",
            "--quiet",
        ],
    );
    assert_eq!(dump.code, Some(0), "{}", dump.stderr);
    let a = study(
        dir.path(),
        "builtin",
        &[
            "--scenario",
            "paper-tank-directed",
            "--policy",
            "random,greedy",
            "--steps",
            "5",
        ],
    );
    let b = study(
        dir.path(),
        "file",
        &[
            "--scenario",
            "tank.json",
            "--policy",
            "random,greedy",
            "--steps",
            "5",
        ],
    );
    assert_eq!(
        (a.code, b.code),
        (Some(0), Some(0)),
        "{}{}",
        a.stderr,
        b.stderr
    );
    assert_eq!(
        std::fs::read(dir.path().join("builtin/study.json")).unwrap(),
        std::fs::read(dir.path().join("file/study.json")).unwrap()
    );
}

#[test]
fn record_writes_an_episode_the_core_reads() {
    let dir = tempfile::tempdir().unwrap();
    let r = run_ergoscan(
        dir.path(),
        &[
            "simulate",
            "--policy",
            "ergodic",
            "--method",
            "mh",
            "--steps",
            "4",
            "--record",
            "ep/one.jsonl",
            "--trial",
            "2",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains("wrote ep/one.jsonl"), "{}", r.stdout);
    let ep = ergoscan_core::sim::episode::read(
        std::fs::File::open(dir.path().join("ep/one.jsonl")).unwrap(),
    )
    .unwrap();
    assert_eq!(
        (ep.header.trial, ep.header.steps, ep.steps.len()),
        (2, 4, 5)
    );
    assert_eq!(ep.header.policy, "ergodic-mh");
    let many = run_ergoscan(
        dir.path(),
        &["simulate", "--policy", "all", "--record", "x.jsonl"],
    );
    assert_eq!(many.code, Some(2));
    assert!(
        many.stderr.contains("--record records one policy"),
        "{}",
        many.stderr
    );
    assert!(!dir.path().join("x.jsonl").exists());
}

/// The paper's tank as a JSON value, to break.
fn tank() -> serde_json::Value {
    serde_json::from_str(&ergoscan_core::sim::scenario::paper_tank(false).to_json()).unwrap()
}

fn expect_error(dir: &Path, scenario: Option<serde_json::Value>, extra: &[&str], needle: &str) {
    let path = dir.join("bad.json");
    let mut args = vec!["simulate", "--quiet", "--out", "out"];
    for (flag, value) in [("--trials", "2"), ("--steps", "2")] {
        if !extra.contains(&flag) {
            args.extend_from_slice(&[flag, value]);
        }
    }
    if let Some(v) = scenario {
        std::fs::write(&path, v.to_string()).unwrap();
        args.extend_from_slice(&["--scenario", "bad.json"]);
    }
    args.extend_from_slice(extra);
    run_ergoscan(dir, &args).assert_one_line_error(&[needle], &format!("args {args:?}"));
    // The earlier study's tables are untouched.
    assert_eq!(
        std::fs::read_to_string(dir.join("out/tables.md")).unwrap(),
        "earlier\n"
    );
}

#[test]
fn bad_input_is_one_line_naming_the_field_and_exit_2() {
    use serde_json::json;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("out")).unwrap();
    std::fs::write(d.join("out/tables.md"), "earlier\n").unwrap();
    let with = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = tank();
        edit(&mut v);
        Some(v)
    };
    expect_error(
        d,
        with(&|v| v["sensor"]["noise_sd"] = json!(3)),
        &[],
        "unknown field `noise_sd`",
    );
    expect_error(
        d,
        with(&|v| {
            v.as_object_mut().unwrap().remove("regions");
        }),
        &[],
        "missing field `regions`",
    );
    expect_error(
        d,
        with(&|v| v["version"] = json!(7)),
        &[],
        "version 7 is not supported",
    );
    expect_error(
        d,
        with(&|v| v["graph"]["two_way"][0] = json!([0, 12])),
        &[],
        "graph.two_way[0]: region 12 does not exist",
    );
    expect_error(
        d,
        with(&|v| v["graph"]["two_way"] = json!([[0, 1], [1, 2], [3, 4]])),
        &[],
        "graph: the region graph is not strongly connected",
    );
    expect_error(
        d,
        with(&|v| v["sensor"]["noise_variances"] = json!([40, -40, 40])),
        &[],
        "sensor.noise_variances[1]: a variance must be positive",
    );
    expect_error(
        d,
        with(&|v| v["steps"] = json!(0)),
        &[],
        "steps: must be at least 1",
    );
    expect_error(
        d,
        with(&|v| v["detector"]["k"] = json!(251)),
        &[],
        "detector.k: 251 is larger than the scan size 250",
    );
    expect_error(
        d,
        with(&|v| v["trial"]["anomaly_probability"] = json!({"range": [-0.5, 0.5]})),
        &[],
        "trial.anomaly_probability.range[0]: -0.5 is not a probability",
    );
    expect_error(
        d,
        with(&|v| {
            v["trial"]["prior"] = json!({"values": [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 1.5]})
        }),
        &[],
        "trial.prior.values[8]",
    );
    expect_error(
        d,
        with(&|v| v["structure"]["points_per_region"] = json!(0)),
        &[],
        "structure.points_per_region",
    );
    expect_error(d, None, &["--steps", "0"], "--steps: must be at least 1");
    expect_error(d, None, &["--horizon", "0"], "horizon: 0 is too short");
    expect_error(
        d,
        None,
        &["--rollouts", "0"],
        "rollouts: must be at least 1",
    );
    expect_error(d, None, &["--trials", "0"], "trials: must be at least 1");
    expect_error(
        d,
        None,
        &["--policy", "sideways"],
        "unknown policy \"sideways\"",
    );
    expect_error(
        d,
        None,
        &["--scenario", "no-such-tank"],
        "no such built-in scenario",
    );
    expect_error(
        d,
        None,
        &["--threads", "0"],
        "--threads: must be at least 1",
    );
    std::fs::write(d.join("garbage.json"), "{ not json").unwrap();
    expect_error(d, None, &["--scenario", "garbage.json"], "garbage.json: ");
}

/// A unit square in the plane z = 0 (two triangles) and another at x = 10, as ASCII STL.
fn two_squares_stl() -> String {
    let mut s = String::from("solid squares\n");
    for x0 in [0.0, 10.0] {
        for [a, b, c] in [
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
            [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        ] {
            s.push_str("facet normal 0 0 1\nouter loop\n");
            for p in [a, b, c] {
                s.push_str(&format!("vertex {} {} 0\n", p[0] + x0, p[1]));
            }
            s.push_str("endloop\nendfacet\n");
        }
    }
    s.push_str("endsolid squares\n");
    s
}

#[test]
fn mesh_scenarios_read_their_mesh_and_name_an_empty_region() {
    use serde_json::json;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("meshes")).unwrap();
    std::fs::write(d.join("meshes/squares.stl"), two_squares_stl()).unwrap();
    let mut v = json!({
        "format": "ergoscan-scenario", "version": 1, "name": "squares", "units": "m",
        "structure": {"type": "mesh", "path": "../meshes/squares.stl", "points": 2000, "seed": 1},
        "regions": [
            {"name": "left", "box": {"min": [-0.1, -0.1, -0.1], "max": [1.1, 1.1, 0.5]}},
            {"name": "right", "box": {"min": [9.9, -0.1, -0.1], "max": [11.1, 1.1, 0.5]}}
        ],
        "graph": {"two_way": [[0, 1]]},
        "detector": {"epsilon": 0.02},
        "sensor": {"noise_variances": [4e-5, 4e-5, 4e-5], "points_per_visit": 400},
        "anomaly": {"type": "objects", "objects": [{"centre": [10.5, 0.5, 0.05], "size": [0.1, 0.1, 0.1], "points": 100}]},
        "steps": 4
    });
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    std::fs::write(d.join("scenarios/squares.json"), v.to_string()).unwrap();
    let ok = run_ergoscan(
        d,
        &[
            "simulate",
            "--quiet",
            "--scenario",
            "scenarios/squares.json",
            "--trials",
            "4",
            "--policy",
            "random",
            "--out",
            "o",
        ],
    );
    assert_eq!(ok.code, Some(0), "{}", ok.stderr);
    // The mesh path can also be given on the command line.
    v["structure"]["path"] = json!("missing.stl");
    std::fs::write(d.join("scenarios/squares.json"), v.to_string()).unwrap();
    let missing = run_ergoscan(
        d,
        &[
            "simulate",
            "--scenario",
            "scenarios/squares.json",
            "--trials",
            "2",
            "--out",
            "o",
        ],
    );
    assert_eq!(missing.code, Some(2));
    assert!(
        missing
            .stderr
            .contains("structure.path: cannot read the mesh"),
        "{}",
        missing.stderr
    );
    let given = run_ergoscan(
        d,
        &[
            "simulate",
            "--quiet",
            "--scenario",
            "scenarios/squares.json",
            "--model",
            "meshes/squares.stl",
            "--trials",
            "2",
            "--policy",
            "random",
            "--out",
            "o2",
        ],
    );
    assert_eq!(given.code, Some(0), "{}", given.stderr);
    // A region whose box holds no reference point.
    v["regions"][1]["box"] = json!({"min": [5, 5, 5], "max": [6, 6, 6]});
    std::fs::write(d.join("scenarios/squares.json"), v.to_string()).unwrap();
    let empty = run_ergoscan(
        d,
        &[
            "simulate",
            "--scenario",
            "scenarios/squares.json",
            "--model",
            "meshes/squares.stl",
            "--out",
            "o3",
        ],
    );
    assert_eq!(empty.code, Some(2));
    assert!(
        empty
            .stderr
            .contains("regions[1] (right).box: no reference points"),
        "{}",
        empty.stderr
    );
}

/// `--reading`: one folder per reading and `readings.md`; the `paper` reading is the plain study
/// byte for byte (defaults unchanged); `authors-code` turns on the seed code's options (its dumped
/// scenario says so) and changes the numbers; the flags work alone too.
#[test]
fn readings_run_side_by_side_and_the_paper_reading_is_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let policies = [
        "--policy",
        "random,greedy,ergodic,ergodic-chain:demc",
        "--steps",
        "4",
    ];
    let plain = study(dir.path(), "plain", &policies);
    assert_eq!(plain.code, Some(0), "{}", plain.stderr);
    let mut args = policies.to_vec();
    args.extend(["--reading", "paper,authors-code"]);
    let both = study(dir.path(), "readings", &args);
    assert_eq!(both.code, Some(0), "{}", both.stderr);
    let read = |p: &str| std::fs::read(dir.path().join(p)).unwrap();
    assert_eq!(read("plain/study.json"), read("readings/paper/study.json"));
    let code: serde_json::Value =
        serde_json::from_slice(&read("readings/authors-code/study.json")).unwrap();
    let paper: serde_json::Value =
        serde_json::from_slice(&read("readings/paper/study.json")).unwrap();
    assert_ne!(code["policies"][0]["all"], paper["policies"][0]["all"]);
    assert_eq!(code["policies"][3]["label"], "ergodic-chain-demc");
    let md = String::from_utf8(read("readings/readings.md")).unwrap();
    assert!(
        md.contains("| policy | paper (SPEC) | authors' code (1-4) |"),
        "{md}"
    );
    assert!(
        md.contains("| authors' code (1-4) | ergodic-chain-demc |"),
        "{md}"
    );
    let json: serde_json::Value = serde_json::from_slice(&read("readings/readings.json")).unwrap();
    assert_eq!(json["readings"].as_array().unwrap().len(), 2);
    // (FAST's --method mh makes `ergodic` ergodic-mh.) Margins are paired differences: table II's
    // margin of the paper reading's ergodic row is
    // its mean minus the better baseline's.
    let r0 = &json["readings"][0];
    let m = r0["margins"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["policy"] == "ergodic-mh")
        .unwrap();
    let mean = |label: &str| {
        r0["study"]["policies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["label"] == label)
            .unwrap()["all"]["mean"]
            .as_f64()
            .unwrap()
    };
    let base = m["baseline_all"].as_str().unwrap();
    let want = mean("ergodic-mh") - mean(base);
    assert!((m["all"]["mean"].as_f64().unwrap() - want).abs() < 1e-12);
    assert!(mean(base) <= mean("random").min(mean("greedy")) + 1e-15);
    // The reading's scenario options, as a dumped scenario file.
    let dump = run_ergoscan(
        dir.path(),
        &[
            "simulate",
            "--reading",
            "authors-code",
            "--dump-scenario",
            "code.json",
        ],
    );
    assert_eq!(dump.code, Some(0), "{}", dump.stderr);
    let f: serde_json::Value = serde_json::from_slice(&read("code.json")).unwrap();
    assert_eq!(f["detector"]["neighbourhood"], "reference");
    assert_eq!(f["detector"]["tail"], "normal");
    assert_eq!(
        f["planner"],
        serde_json::json!({"region_weight": "sum", "target_floor": "add", "stay": true})
    );
    // The same options as flags on a plain run give the authors-code numbers.
    let mut flags = policies.to_vec();
    flags.extend([
        "--neighbourhood",
        "reference",
        "--tail",
        "normal",
        "--region-weight",
        "sum",
        "--target-floor",
        "add",
        "--stay",
    ]);
    let by_flags = study(dir.path(), "flags", &flags);
    assert_eq!(by_flags.code, Some(0), "{}", by_flags.stderr);
    let flagged: serde_json::Value = serde_json::from_slice(&read("flags/study.json")).unwrap();
    assert_eq!(flagged["policies"], code["policies"]);
    let bad = study(dir.path(), "bad", &["--reading", "paper,code"]);
    assert_eq!(bad.code, Some(2));
    assert!(
        bad.stderr.contains("unknown reading \"code\""),
        "{}",
        bad.stderr
    );
}
