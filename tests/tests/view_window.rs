//! `ergoscan view` in a real window: an X server (Xvfb) per test, the app drawing on lavapipe,
//! input sent by xdotool (XTEST), state read back from `--report`. The test command installs Xvfb
//! and xdotool (`scripts/setup --test`).
//!
//! - the frame the window shows after 5 steps, panels hidden, equals `ergoscan render --episode`
//!   of the same step within the golden tolerance;
//! - a live run's trajectory and scores equal `ergoscan simulate --record` of the same settings;
//! - dragging, the wheel and keys move the camera and the layers as documented;
//! - a bad file dropped on the window leaves it running with its error;
//! - without a display: one line naming the fix, exit code 2.

#[path = "render_support/mod.rs"]
mod render_support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use ergoscan_tests::{ergoscan_bin, run_ergoscan};

/// An X server of its own for one test, on the display number it picked (`-displayfd`).
struct Display {
    server: Child,
    display: String,
    runtime: tempfile::TempDir,
}

impl Display {
    fn start() -> Self {
        let mut server = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (scripts/setup --test installs it: apt-get install xvfb)");
        let mut line = String::new();
        BufReader::new(server.stdout.take().expect("stdout"))
            .read_line(&mut line)
            .expect("Xvfb prints its display number");
        let display = format!(":{}", line.trim());
        Self {
            server,
            display,
            runtime: tempfile::tempdir().expect("runtime dir"),
        }
    }

    fn command(&self, program: &Path) -> Command {
        let mut c = Command::new(program);
        c.env("DISPLAY", &self.display)
            .env_remove("WAYLAND_DISPLAY")
            .env("XDG_RUNTIME_DIR", self.runtime.path());
        c
    }

    /// Runs `ergoscan view ARGS` to the end (a scripted run that exits by itself).
    fn view(&self, dir: &Path, args: &[&str]) -> std::process::Output {
        let mut child = self
            .command(ergoscan_bin())
            .arg("view")
            .args(args)
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run ergoscan view");
        let start = Instant::now();
        loop {
            if child.try_wait().expect("wait").is_some() {
                break;
            }
            if start.elapsed() > Duration::from_secs(120) {
                let _ = child.kill();
                panic!("ergoscan view {args:?} did not exit within 120 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        child.wait_with_output().expect("output")
    }

    /// Runs xdotool (at most 30 s: `search --sync` waits for a window that may never come).
    fn xdotool(&self, args: &[&str]) -> String {
        let out = self
            .command(Path::new("timeout"))
            .arg("30")
            .arg("xdotool")
            .args(args)
            .output()
            .expect("xdotool (scripts/setup --test installs it)");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Display {
    fn drop(&mut self) {
        let _ = self.server.kill();
        let _ = self.server.wait();
    }
}

fn record(dir: &Path, extra: &[&str]) -> PathBuf {
    let mut args = vec![
        "simulate", "--quiet", "--policy", "ergodic", "--record", "ep.jsonl",
    ];
    args.extend_from_slice(extra);
    let r = run_ergoscan(dir, &args);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    dir.join("ep.jsonl")
}

fn report(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("report JSON")
}

fn ok(out: &std::process::Output, what: &str) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{what}\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn compare_with_render(dir: &Path, shot: &Path, episode: &Path, step: usize, size: [u32; 2]) {
    let r = run_ergoscan(
        dir,
        &[
            "render",
            "--episode",
            episode.to_str().unwrap(),
            "--step",
            &step.to_string(),
            "--width",
            &size[0].to_string(),
            "--height",
            &size[1].to_string(),
            "--out",
            "render.png",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let window = image::open(shot).expect("screenshot").to_rgba8();
    let offscreen = image::open(dir.join("render.png"))
        .expect("render")
        .to_rgba8();
    assert_eq!(window.dimensions(), (size[0], size[1]));
    let c = render_support::compare(&window, &offscreen);
    assert!(
        c.differing <= render_support::MAX_DIFFERING,
        "the window's frame differs from `ergoscan render` on {:.3} % of pixels",
        100.0 * c.differing
    );
}

#[test]
fn the_window_after_five_steps_equals_the_offscreen_render() {
    let dir = tempfile::tempdir().unwrap();
    let ep = record(dir.path(), &["--steps", "8"]);
    let x = Display::start();
    let out = x.view(
        dir.path(),
        &[
            "--episode",
            "ep.jsonl",
            "--play",
            "--speed",
            "30",
            "--steps",
            "5",
            "--hide-panels",
            "--size",
            "640x400",
            "--screenshot",
            "shot.png",
            "--exit",
            "--report",
            "report.json",
        ],
    );
    ok(&out, "view --episode --play --steps 5 --screenshot --exit");
    let r = report(&dir.path().join("report.json"));
    assert_eq!(r["step"], 5);
    assert_eq!(r["kind"], "episode");
    assert!(r["first_frame_s"].as_f64().is_some_and(|t| t < 10.0), "{r}");
    compare_with_render(dir.path(), &dir.path().join("shot.png"), &ep, 5, [640, 400]);
}

#[test]
fn a_live_run_follows_the_recorded_episode() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "--method", "mh", "--seed", "3", "--trial", "2", "--steps", "12",
    ];
    let ep = record(dir.path(), &args);
    let recorded = ergoscan_core::sim::episode::from_bytes(&std::fs::read(&ep).unwrap()).unwrap();
    let x = Display::start();
    let out = x.view(
        dir.path(),
        &[
            "--scenario",
            "paper-tank",
            "--policy",
            "ergodic",
            "--method",
            "mh",
            "--seed",
            "3",
            "--trial",
            "2",
            "--moves",
            "12",
            "--play",
            "--speed",
            "60",
            "--steps",
            "12",
            "--hide-panels",
            "--size",
            "480x320",
            "--screenshot",
            "live.png",
            "--exit",
            "--report",
            "report.json",
        ],
    );
    ok(&out, "view --scenario --play");
    let r = report(&dir.path().join("report.json"));
    assert_eq!(r["kind"], "live");
    assert_eq!(r["step"], 12);
    let path: Vec<u64> = recorded.steps.iter().map(|s| s.region as u64).collect();
    let live: Vec<u64> = r["path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(live, path, "the live trajectory is the recorded one");
    let bce: Vec<f64> = r["bce_all"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let recorded_bce: Vec<f64> = recorded.steps.iter().map(|s| s.bce_all).collect();
    assert_eq!(
        bce, recorded_bce,
        "the live scores are the recorded ones, to the bit"
    );
    compare_with_render(
        dir.path(),
        &dir.path().join("live.png"),
        &ep,
        12,
        [480, 320],
    );
}

#[test]
fn drag_wheel_and_keys_move_the_camera_as_documented() {
    let dir = tempfile::tempdir().unwrap();
    record(dir.path(), &["--steps", "3", "--method", "mh"]);
    let x = Display::start();
    let mut app = x
        .command(ergoscan_bin())
        .args([
            "view",
            "--episode",
            "ep.jsonl",
            "--size",
            "1000x700",
            "--report",
            "report.json",
        ])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run ergoscan view");
    let wid = x.xdotool(&["search", "--sync", "--name", "ergoscan"]);
    let Some(wid) = wid.lines().next().map(str::to_string) else {
        let _ = app.kill();
        let out = app.wait_with_output().unwrap();
        panic!("no window: {}", String::from_utf8_lossy(&out.stderr));
    };
    std::thread::sleep(Duration::from_millis(1500));
    x.xdotool(&["windowfocus", "--sync", &wid]);
    // The 3-D view lies between the panels (at most 320 and 420 points wide): x from 420 to 700
    // is inside it, before and after the drag.
    x.xdotool(&["mousemove", "--window", &wid, "500", "300"]);
    std::thread::sleep(Duration::from_millis(300));
    x.xdotool(&["mousedown", "1"]);
    std::thread::sleep(Duration::from_millis(200));
    for _ in 0..10 {
        x.xdotool(&["mousemove_relative", "--", "10", "0"]);
        std::thread::sleep(Duration::from_millis(60));
    }
    x.xdotool(&["mouseup", "1"]);
    std::thread::sleep(Duration::from_millis(300));
    for _ in 0..3 {
        x.xdotool(&["click", "4"]);
        std::thread::sleep(Duration::from_millis(150));
    }
    x.xdotool(&["key", "d"]);
    std::thread::sleep(Duration::from_millis(300));
    x.xdotool(&["key", "q"]);
    let start = Instant::now();
    while app.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            let _ = app.kill();
            panic!("Q did not quit the viewer");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(app.wait().unwrap().success());
    let r = report(&dir.path().join("report.json"));
    let framed = &r["framed"];
    let orbit = &r["orbit"];
    assert!(orbit.is_object(), "the camera did not move: {r}");
    // Left drag to the right: the azimuth falls by 0.5° per pixel (100 px; egui starts counting
    // after the press, so the first step of 10 px may be lost, and on a loaded machine X
    // coalesces the motion of the first two steps: 40° was seen with both cores busy).
    let turned = framed["azimuth_deg"].as_f64().unwrap() - orbit["azimuth_deg"].as_f64().unwrap();
    let turned = turned.rem_euclid(360.0);
    assert!((39.0..=50.5).contains(&turned), "turned {turned}°: {r}");
    assert!(
        (orbit["elevation_deg"].as_f64().unwrap() - framed["elevation_deg"].as_f64().unwrap())
            .abs()
            < 1e-6,
        "a horizontal drag keeps the elevation: {r}"
    );
    // The wheel: each notch divides the distance by 1.15 (Xvfb reports a click as one or two
    // notches: the button and its smooth-scroll valuator), and never pans.
    let ratio = framed["distance"].as_f64().unwrap() / orbit["distance"].as_f64().unwrap();
    let notches = ratio.ln() / 1.15f64.ln();
    assert!(
        (notches - notches.round()).abs() < 1e-6 && (3.0..=6.0).contains(&notches.round()),
        "zoom by {ratio}: {notches} notches"
    );
    assert_eq!(
        framed["target"], orbit["target"],
        "orbit and zoom keep the target"
    );
    // D: dark background.
    assert!(r["layers"].as_str().unwrap().contains("dark: true"), "{r}");
}

#[test]
fn a_bad_dropped_file_leaves_the_app_running_with_its_error() {
    let dir = tempfile::tempdir().unwrap();
    record(dir.path(), &["--steps", "3", "--method", "mh"]);
    std::fs::write(
        dir.path().join("bad.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float belief\nend_header\n1\n",
    )
    .unwrap();
    let x = Display::start();
    let out = x.view(
        dir.path(),
        &[
            "--episode",
            "ep.jsonl",
            "--drop",
            "bad.ply",
            "--steps",
            "2",
            "--size",
            "900x600",
            "--window-screenshot",
            "window.png",
            "--exit",
            "--report",
            "report.json",
        ],
    );
    ok(&out, "view --drop bad.ply");
    // The window, panels and the error banner included (its dark red fill, 120 20 20).
    let window = image::open(dir.path().join("window.png"))
        .expect("window screenshot")
        .to_rgba8();
    assert_eq!(window.dimensions(), (900, 600));
    let red = window
        .pixels()
        .filter(|p| p.0[..3] == [120, 20, 20])
        .count();
    assert!(
        red > 2000,
        "no error banner in the window: {red} banner pixels"
    );
    let r = report(&dir.path().join("report.json"));
    let e = r["error"].as_str().expect("the error is shown");
    assert!(e.starts_with("bad.ply"), "{e}");
    assert!(!e.contains('\n'));
    assert_eq!(r["kind"], "episode", "what was open stays open");
    assert_eq!(r["source"], "ep.jsonl");
    assert_eq!(r["step"], 2);
}

#[test]
fn the_detector_in_the_window_writes_the_beliefs_detect_writes() {
    let dir = tempfile::tempdir().unwrap();
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let arg = |f: &str| examples.join(f).display().to_string();
    let (stl, scan1, scan2) = (
        arg("beam.stl"),
        arg("beam-scan-1.ply"),
        arg("beam-scan-2.json"),
    );
    let files = [
        "--reference",
        &stl,
        "--points",
        "6000",
        "--scan",
        &scan1,
        &scan2,
        "--sigma",
        "40,40,40",
    ];
    let mut detect = vec!["detect", "--out", "detect.ply"];
    detect.extend_from_slice(&files);
    let r = run_ergoscan(dir.path(), &detect);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let x = Display::start();
    let mut view = files.to_vec();
    view.extend_from_slice(&[
        "--save-beliefs",
        "view.ply",
        "--exit",
        "--report",
        "report.json",
        "--size",
        "640x400",
    ]);
    let out = x.view(dir.path(), &view);
    ok(&out, "view --reference --scan --save-beliefs");
    let (a, b) = (
        std::fs::read(dir.path().join("view.ply")).expect("the viewer wrote the beliefs"),
        std::fs::read(dir.path().join("detect.ply")).unwrap(),
    );
    assert!(a == b, "the viewer's beliefs differ from detect's");
    let r = report(&dir.path().join("report.json"));
    assert_eq!(r["kind"], "detection");
    assert_eq!(
        (r["step"].as_u64(), r["steps"].as_u64()),
        (Some(2), Some(3))
    );
    assert_eq!(r["error"], serde_json::Value::Null);
}

#[test]
fn without_a_display_it_names_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(ergoscan_bin())
        .args(["view", "--scenario", "paper-tank"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .current_dir(dir.path())
        .output()
        .unwrap();
    let run = ergoscan_tests::Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    run.assert_one_line_error(&["xvfb-run", "ergoscan render"], "view without a display");
}
