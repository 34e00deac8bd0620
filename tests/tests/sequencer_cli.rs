//! `ergoscan chain`, `plan` and `slem-study` through the binary: output shapes, and bad input as one
//! line on stderr with exit code 2.

use std::path::Path;

use ergoscan_tests::{Run, run_ergoscan};

/// Runs `ergoscan` in this crate's folder (the working directory Cargo gives integration tests).
fn run(args: &[&str]) -> Run {
    run_ergoscan(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// Exit 2 and exactly one line `error: ...` containing `needle`.
fn assert_one_line_error(args: &[&str], needle: &str) {
    let out = run(args);
    out.assert_one_line_error(&[needle], &format!("args {args:?}"));
    assert!(out.stdout.is_empty(), "{args:?}: {}", out.stdout);
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn chain_json_has_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    let g = write(
        dir.path(),
        "path.json",
        r#"{"regions": [{"name": "a"}, {"name": "b"}, {"name": "c"}, {"name": "d"}],
            "undirected": [[0, 1], [1, 2], [2, 3]]}"#,
    );
    let out = run(&[
        "chain", "--graph", &g, "--target", "1,1,1,1", "--method", "fmrmc", "--json",
    ]);
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys.len(), 5, "{keys:?}");
    assert_eq!(v["method"], "fmrmc");
    let expected = (std::f64::consts::PI / 4.0).cos();
    assert!((v["slem"].as_f64().unwrap() - expected).abs() < 1e-6);
    assert!((v["objective"].as_f64().unwrap() - expected).abs() < 1e-6);
    assert!(v["solve_seconds"].as_f64().unwrap() >= 0.0);
    let p: Vec<Vec<f64>> = serde_json::from_value(v["P"].clone()).unwrap();
    assert_eq!(p.len(), 4);
    // Rows: P[i][j] = from j to i; columns sum to 1; no move 0 -> 2.
    for j in 0..4 {
        let sum: f64 = p.iter().map(|row| row[j]).sum();
        assert!((sum - 1.0).abs() < 1e-9);
    }
    assert_eq!(p[2][0], 0.0);
}

#[test]
fn chain_text_and_directed_builtin() {
    let out = run(&[
        "chain",
        "--graph",
        "builtin:tank-grid-directed",
        "--target",
        "1,2,3,4,5,6,7,8,9",
    ]);
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    assert!(out.stdout.contains("modified upper bound (mub)"));
    assert!(out.stdout.contains("SLEM"));
    let out = run(&[
        "chain",
        "--graph",
        "builtin:tank-grid",
        "--target",
        "uniform",
        "--method",
        "mh",
        "--no-self-loops",
    ]);
    // Metropolis-Hastings on the grid must stay put somewhere: without self-loops it cannot.
    assert_eq!(out.code, Some(2));
    assert!(out.stderr.contains("no self-loops"), "{}", out.stderr);
}

#[test]
fn plan_rollouts_and_exact() {
    let args = [
        "plan",
        "--graph",
        "builtin:tank-grid-directed",
        "--target",
        "3,1,1,1,2,1,1,1,1",
        "--from",
        "0",
        "--horizon",
        "8",
        "--json",
    ];
    let a = run(&args);
    assert_eq!(a.code, Some(0), "{}", a.stderr);
    let b = run(&args);
    assert_eq!(a.stdout, b.stdout, "same seed, same plan");
    let v: serde_json::Value = serde_json::from_str(&a.stdout).unwrap();
    let seq: Vec<usize> = serde_json::from_value(v["sequence"].clone()).unwrap();
    assert_eq!(seq.len(), 8);
    assert_eq!(seq[0], 0);
    let mut exact_args = args.to_vec();
    exact_args.push("--exact");
    let e = run(&exact_args);
    assert_eq!(e.code, Some(0), "{}", e.stderr);
    let ve: serde_json::Value = serde_json::from_str(&e.stdout).unwrap();
    assert_eq!(ve["planner"], "exact");
    assert!(ve["tv"].as_f64().unwrap() <= v["tv"].as_f64().unwrap() + 1e-12);
    let text = run(&[
        "plan",
        "--graph",
        "builtin:tank-grid",
        "--target",
        "uniform",
        "--from",
        "4",
        "--horizon",
        "5",
        "--seed",
        "3",
    ]);
    assert_eq!(text.code, Some(0));
    assert!(text.stdout.starts_with("sequence  4 "), "{}", text.stdout);
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let t9 = "1,1,1,1,1,1,1,1,1";
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            &d.join("missing.json").to_string_lossy(),
            "--target",
            "1",
        ],
        "cannot read graph file",
    );
    let bad = write(
        d,
        "bad.json",
        r#"{"regions": 3, "undirected": [[0, 1], [1, 2]], "edgs": []}"#,
    );
    assert_one_line_error(
        &["chain", "--graph", &bad, "--target", "1,1,1"],
        "unknown field `edgs`",
    );
    let broken = write(
        d,
        "broken.json",
        "{\"regions\": 3,\n \"undirected\": [[0, 1], [1, 2]",
    );
    assert_one_line_error(
        &["chain", "--graph", &broken, "--target", "1,1,1"],
        "line 2",
    );
    let unknown = write(
        d,
        "unknown.json",
        r#"{"regions": 3, "undirected": [[0, 1], [1, 5]]}"#,
    );
    assert_one_line_error(
        &["chain", "--graph", &unknown, "--target", "1,1,1"],
        "names region 5",
    );
    let dup = write(
        d,
        "dup.json",
        r#"{"regions": 2, "undirected": [[0, 1]], "edges": [[1, 0]]}"#,
    );
    assert_one_line_error(
        &["chain", "--graph", &dup, "--target", "1,1"],
        "edge 1 -> 0 is given twice",
    );
    let oneway = write(
        d,
        "oneway.json",
        r#"{"regions": 3, "edges": [[0, 1]], "undirected": [[0, 2]]}"#,
    );
    assert_one_line_error(
        &["chain", "--graph", &oneway, "--target", "1,1,1"],
        "region 1 cannot reach region 0",
    );
    let empty = write(d, "empty.json", r#"{"regions": 0}"#);
    assert_one_line_error(&["chain", "--graph", &empty, "--target", "1"], "no regions");
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            "1,1,0,1,1,1,1,1,1",
        ],
        "target weight 2 is 0",
    );
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            "1,1,-1,1,1,1,1,1,1",
        ],
        "target weight 2 is -1",
    );
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            "1,1,nan,1,1,1,1,1,1",
        ],
        "target weight 2 is NaN",
    );
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            "1,1,x,1,1,1,1,1,1",
        ],
        "weight 2 (\"x\") is not a number",
    );
    assert_one_line_error(
        &["chain", "--graph", "builtin:tank-grid", "--target", "1,1"],
        "2 weights for 9 regions",
    );
    assert_one_line_error(
        &["chain", "--graph", "builtin:nope", "--target", "1"],
        "unknown built-in graph",
    );
    assert_one_line_error(
        &[
            "plan",
            "--graph",
            "builtin:tank-grid",
            "--target",
            t9,
            "--from",
            "9",
            "--horizon",
            "3",
        ],
        "--from: no region \"9\"",
    );
    assert_one_line_error(
        &[
            "plan",
            "--graph",
            "builtin:tank-grid",
            "--target",
            t9,
            "--from",
            "0",
            "--horizon",
            "0",
        ],
        "--horizon must be at least 1",
    );
    assert_one_line_error(
        &[
            "slem-study",
            "--trials",
            "0",
            "--out",
            &d.join("s").to_string_lossy(),
        ],
        "--trials must be at least 1",
    );
}

#[test]
fn slem_study_writes_its_outputs_and_is_thread_independent() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        let r = run(&[
            "slem-study",
            "--trials",
            "4",
            "--seed",
            "5",
            "--out",
            &out.to_string_lossy(),
            "--threads",
            threads,
        ]);
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        assert!(r.stdout.contains("modified upper bound"));
    }
    let csv = std::fs::read_to_string(one.join("slem_trials.csv")).unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(two.join("slem_trials.csv")).unwrap()
    );
    // Header + 4 trials × 2 graphs × 5 methods (the paper's four and DEMC).
    assert_eq!(csv.lines().count(), 1 + 40);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("slem_summary.json")).unwrap())
            .unwrap();
    let summary_two: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(two.join("slem_summary.json")).unwrap())
            .unwrap();
    // The running-average errors of the sampled walks: per design, after 10, 20, 50 visits, the
    // same on 1 and 2 threads, and falling with the visits.
    assert_eq!(summary["walk_error"], summary_two["walk_error"]);
    for graph in ["undirected", "directed"] {
        for m in ["mh", "fmrmc", "ub", "mub", "demc"] {
            let e: Vec<f64> = summary["walk_error"]["mean"][graph][m]
                .as_array()
                .unwrap_or_else(|| panic!("{graph} {m}"))
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(e.len(), 3);
            assert!(
                e[0] > e[1] && e[1] > e[2] && e[2] > 0.0,
                "{graph} {m}: {e:?}"
            );
        }
    }
    for graph in ["undirected", "directed"] {
        for m in ["mh", "fmrmc", "ub", "mub", "demc"] {
            let s = &summary["slem"][graph][m];
            assert_eq!(s["count"], 4, "{graph} {m}");
            assert!(s["mean"].as_f64().unwrap() > 0.0 && s["sd"].as_f64().unwrap() >= 0.0);
        }
    }
    let m = &summary["paired"]["undirected_mub_vs_fmrmc"];
    assert!(
        m["max_a_minus_b"].as_f64().unwrap() < 1e-7,
        "MUB never above FMRMC: {m}"
    );
    for graph in ["undirected", "directed"] {
        let png = image::open(one.join(format!("slem_{graph}.png"))).unwrap();
        assert_eq!((png.width(), png.height()), (960, 600));
    }
    // No temporary files left behind.
    assert_eq!(std::fs::read_dir(&one).unwrap().count(), 4);
}

#[test]
fn a_target_from_a_file_equals_the_same_list_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    // commas, spaces and new lines all separate weights
    let file = write(dir.path(), "w.txt", "1, 2\n3\t4\n\n5 6 7,8\n9\n");
    let list = "1,2,3,4,5,6,7,8,9";
    let from = |target: &str| {
        let out = run(&[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            target,
            "--method",
            "mh",
            "--json",
        ]);
        assert_eq!(out.code, Some(0), "{}", out.stderr);
        let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
        (v["P"].clone(), v["slem"].clone())
    };
    assert_eq!(from(&format!("@{file}")), from(list));
    // a bad weight names the file and the weight; a missing file names the file
    let bad = write(dir.path(), "bad.txt", "1 2 3 4 x 6 7 8 9");
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            &format!("@{bad}"),
        ],
        "bad.txt: --target: weight 4 (\"x\") is not a number",
    );
    assert_one_line_error(
        &[
            "chain",
            "--graph",
            "builtin:tank-grid",
            "--target",
            "@/no/such/weights.txt",
        ],
        "cannot read weights file /no/such/weights.txt",
    );
}

/// Whether process `pid` is blocked reading a pipe (x86-64 Linux: system call 0, `read`, whose
/// first argument is a descriptor that `/proc` shows as a pipe).
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
fn reading_a_pipe(pid: u32) -> bool {
    let Ok(call) = std::fs::read_to_string(format!("/proc/{pid}/syscall")) else {
        return false;
    };
    let mut fields = call.split_whitespace();
    if fields.next() != Some("0") {
        return false;
    }
    let Some(fd) = fields
        .next()
        .and_then(|a| u64::from_str_radix(a.trim_start_matches("0x"), 16).ok())
    else {
        return false;
    };
    std::fs::read_link(format!("/proc/{pid}/fd/{fd}"))
        .is_ok_and(|l| l.to_string_lossy().starts_with("pipe:"))
}

/// OpenBLAS (which Clarabel links) starts a worker thread per extra core when it loads, and each
/// spins before it sleeps; the binary stops them at the start of `main` (native/src/blas.rs). So
/// while `chain` waits for its graph on a pipe, before any work, the process has one thread (on
/// the 2-core CI machine it had two before the fix); and Clarabel, whose BLAS starts its workers
/// again when it wants them, still solves: the 4-path's fastest-mixing SLEM is cos(π/4).
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
#[test]
fn no_blas_worker_runs_beside_a_command_and_clarabel_still_solves() {
    use std::io::Write;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    let mut child = Command::new(ergoscan_tests::ergoscan_bin())
        .args([
            "chain",
            "--graph",
            "/dev/stdin",
            "--target",
            "uniform",
            "--method",
            "fmrmc",
            "--solver",
            "clarabel",
            "--json",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run ergoscan");
    let pid = child.id();
    let deadline = Instant::now() + Duration::from_secs(60);
    while !reading_a_pipe(pid) {
        assert!(
            Instant::now() < deadline,
            "ergoscan never read its graph from the pipe"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let threads: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/task"))
        .expect("/proc/PID/task")
        .map(|t| {
            t.expect("a task")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    assert_eq!(threads.len(), 1, "threads {threads:?}");
    let graph = r#"{"regions": [{"name": "a"}, {"name": "b"}, {"name": "c"}, {"name": "d"}],
        "undirected": [[0, 1], [1, 2], [2, 3]]}"#;
    let mut stdin = child.stdin.take().expect("stdin");
    stdin.write_all(graph.as_bytes()).expect("write the graph");
    drop(stdin);
    let out = child.wait_with_output().expect("ergoscan ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let slem = v["slem"].as_f64().expect("slem");
    let expected = (std::f64::consts::PI / 4.0).cos();
    assert!((slem - expected).abs() < 1e-6, "SLEM {slem} vs {expected}");
}
