//! `ergoscan render --scenario` and `--episode` end to end: a recorded episode drawn at a step and by
//! default at its last, scenarios with their trial's priors, and bad input (exit 2, one line naming
//! the file or flag, no PNG written).

use ergoscan_tests::run_ergoscan;
use std::path::Path;

const SIZE: [&str; 4] = ["--width", "240", "--height", "160"];

/// Records a short episode (3 moves, Metropolis-Hastings, 100 rollouts) to `dir/ep.jsonl`.
fn record(dir: &Path) {
    let r = run_ergoscan(
        dir,
        &[
            "simulate",
            "--quiet",
            "--policy",
            "ergodic",
            "--method",
            "mh",
            "--rollouts",
            "100",
            "--steps",
            "3",
            "--record",
            "ep.jsonl",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

fn render(dir: &Path, args: &[&str]) -> ergoscan_tests::Run {
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    all.extend_from_slice(&SIZE);
    run_ergoscan(dir, &all)
}

fn png_size(path: &Path) -> (u32, u32) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (img.width(), img.height())
}

/// Exit 2, one line starting `error: ` and containing `needle`, and no `out.png`.
fn expect_error(dir: &Path, args: &[&str], needle: &str) {
    let _ = std::fs::remove_file(dir.join("out.png"));
    let mut all = args.to_vec();
    all.extend_from_slice(&["--out", "out.png"]);
    render(dir, &all).assert_one_line_error(&[needle], &format!("render {all:?}"));
    assert!(!dir.join("out.png").exists(), "a PNG was written");
}

#[test]
fn an_episode_renders_at_a_step_and_by_default_at_its_last() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    record(d);
    let r = render(
        d,
        &["--episode", "ep.jsonl", "--step", "1", "--out", "s1.png"],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stderr.contains("wrote s1.png (240x160, "), "{}", r.stderr);
    assert_eq!(png_size(&d.join("s1.png")), (240, 160));
    let r = render(d, &["--episode", "ep.jsonl", "--out", "last.png"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let r = render(
        d,
        &["--episode", "ep.jsonl", "--step", "3", "--out", "s3.png"],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    // The default is the last step (3): the same picture.
    assert!(
        std::fs::read(d.join("last.png")).unwrap() == std::fs::read(d.join("s3.png")).unwrap(),
        "the default step is not the last"
    );
    assert!(std::fs::read(d.join("s1.png")).unwrap() != std::fs::read(d.join("s3.png")).unwrap());
}

#[test]
fn scenarios_render_with_their_trials_priors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = render(d, &["--scenario", "paper-tank-directed", "--out", "a.png"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stderr.contains("4500 points"), "{}", r.stderr);
    let r = render(
        d,
        &[
            "--scenario",
            "paper-tank-directed",
            "--seed",
            "1",
            "--trial",
            "0",
            "--out",
            "b.png",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let r = render(
        d,
        &[
            "--scenario",
            "paper-tank-directed",
            "--trial",
            "4",
            "--out",
            "c.png",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let read = |f: &str| std::fs::read(d.join(f)).unwrap();
    // Seed 1, trial 0 are the defaults; another trial has other priors.
    assert!(read("a.png") == read("b.png"));
    assert!(read("a.png") != read("c.png"));
    // A scenario file, as `ergoscan simulate --dump-scenario` writes it.
    let r = run_ergoscan(
        d,
        &[
            "simulate",
            "--quiet",
            "--scenario",
            "paper-tank",
            "--dump-scenario",
            "tank.json",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let r = render(d, &["--scenario", "tank.json", "--out", "f.png"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert_eq!(png_size(&d.join("f.png")), (240, 160));
}

/// The water tank of `examples/water-tank.json` (a mesh scenario) with the shared CAD model.
#[test]
fn a_mesh_scenario_renders_with_its_model() {
    let Some(shared) = ergoscan_tests::shared_dir() else {
        eprintln!("skipping: ../shared/ (the water-tank model) is not there");
        return;
    };
    let model = shared.join("data/water-tank/generic_water_tank.stl");
    if !model.is_file() {
        eprintln!("skipping: {} is not there", model.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scenario = ergoscan_tests::repo_root().join("examples/water-tank.json");
    let r = render(
        dir.path(),
        &[
            "--scenario",
            scenario.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--out",
            "tank.png",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.contains("wrote tank.png (240x160, "),
        "{}",
        r.stderr
    );
    assert_eq!(png_size(&dir.path().join("tank.png")), (240, 160));
}

#[test]
fn bad_episodes_and_steps_are_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    record(d);
    expect_error(
        d,
        &["--episode", "ep.jsonl", "--step", "25"],
        "--step 25: the episode has steps 0..=3",
    );
    expect_error(
        d,
        &["--episode", "missing.jsonl"],
        "cannot read missing.jsonl",
    );
    std::fs::write(d.join("junk.jsonl"), "not json\n").unwrap();
    expect_error(
        d,
        &["--episode", "junk.jsonl"],
        "junk.jsonl: episode line 1:",
    );
    std::fs::write(d.join("empty.jsonl"), "").unwrap();
    expect_error(
        d,
        &["--episode", "empty.jsonl"],
        "empty.jsonl: episode: empty",
    );
    // Another version of the format is refused before the rest is read.
    let text = std::fs::read_to_string(d.join("ep.jsonl")).unwrap();
    assert!(text.contains("\"version\":1,"));
    std::fs::write(
        d.join("v9.jsonl"),
        text.replacen("\"version\":1,", "\"version\":9,", 1),
    )
    .unwrap();
    expect_error(
        d,
        &["--episode", "v9.jsonl"],
        "v9.jsonl: episode: version 9 is not supported (this build reads version 1)",
    );
    // A header without steps.
    let header = text.lines().next().unwrap();
    std::fs::write(d.join("header.jsonl"), format!("{header}\n")).unwrap();
    expect_error(
        d,
        &["--episode", "header.jsonl"],
        "header.jsonl: the episode has no steps",
    );
    // A step line cut short.
    let cut: String = text.lines().take(3).collect::<Vec<_>>().join("\n");
    std::fs::write(d.join("cut.jsonl"), &cut[..cut.len() - 10]).unwrap();
    expect_error(d, &["--episode", "cut.jsonl"], "cut.jsonl: episode line 3:");
}

#[test]
fn bad_scenarios_are_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    expect_error(
        d,
        &["--scenario", "paper-ship"],
        "--scenario paper-ship: no such built-in scenario (paper-tank, paper-tank-directed) or file",
    );
    expect_error(
        d,
        &["--scenario", "paper-tank", "--model", "tank.stl"],
        "--model: the scenario builtin:paper-tank builds its own I-beams",
    );
    std::fs::write(d.join("bad.json"), "{\"format\": \"ergoscan-scenario\"}").unwrap();
    expect_error(d, &["--scenario", "bad.json"], "bad.json");
    expect_error(
        d,
        &["--scenario", "paper-tank", "--point-size", "big"],
        "--point-size: expected",
    );
    expect_error(
        d,
        &["--scenario", "paper-tank", "--step", "3"],
        "--step N goes with --episode",
    );
    // The output is checked before anything is built.
    let r = render(d, &["--scenario", "paper-tank", "--out", "a.jpg"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr.contains("the output must be a .png file"),
        "{}",
        r.stderr
    );
}

#[test]
fn edl_strength_changes_the_picture_and_zero_turns_it_off() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (edl, out) in [
        (None, "default.png"),
        (Some("1"), "one.png"),
        (Some("0"), "off.png"),
    ] {
        let mut args = vec!["--scenario", "paper-tank", "--out", out];
        if let Some(e) = edl {
            args.extend_from_slice(&["--edl", e]);
        }
        let r = render(d, &args);
        assert_eq!(r.code, Some(0), "{}", r.stderr);
    }
    let read = |f: &str| std::fs::read(d.join(f)).unwrap();
    // On by default at strength 1; 0 is another picture.
    assert!(read("default.png") == read("one.png"));
    assert!(read("default.png") != read("off.png"));
    // Refused by the argument parser (exit 2, its usage message names the flag), no PNG.
    for bad in ["--edl=-1", "--edl=nan", "--edl=strong"] {
        let r = render(d, &["--scenario", "paper-tank", bad, "--out", "bad.png"]);
        assert_eq!(r.code, Some(2), "{bad}: {}", r.stderr);
        assert!(r.stderr.contains("--edl"), "{bad}: {}", r.stderr);
        assert!(!d.join("bad.png").exists());
    }
}

/// On a machine with no display session (a container, CI) a render says one line, its own: Mesa's
/// Vulkan device-selection layer would have libwayland print two `error:` lines about
/// `XDG_RUNTIME_DIR` before it (native/src/vulkan_env.rs).
#[test]
fn a_headless_render_says_only_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = std::process::Command::new(ergoscan_tests::ergoscan_bin());
    cmd.args(["render", "--scenario", "paper-tank", "--out", "s.png"])
        .args(SIZE)
        .current_dir(dir.path());
    for var in [
        "XDG_RUNTIME_DIR",
        "DISPLAY",
        "WAYLAND_DISPLAY",
        "NODEVICE_SELECT",
        "MESA_VK_DEVICE_SELECT",
        "DRI_PRIME",
    ] {
        cmd.env_remove(var);
    }
    let out = cmd.output().expect("run ergoscan");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(lines[0].starts_with("wrote s.png (240x160, "), "{stderr}");
}
