//! The state's logic without a window: opening, live runs equal to the recording, camera actions.

use super::*;
use crate::options::{RunSettings, ViewOptions};

fn state() -> AppState {
    AppState::new(&ViewOptions::default())
}

#[test]
fn a_bad_file_keeps_what_was_open_and_shows_one_line() {
    let mut s = state();
    s.apply(Action::OpenBuiltin("paper-tank".into()));
    assert!(s.is_running() || matches!(s.content, Content::Episode(_)));
    let before = s.content_version;
    s.open_bytes(
        NamedBytes {
            name: "broken.ply".into(),
            bytes: b"ply\nformat ascii 1.0\nend_header\n".to_vec(),
        },
        &|_| Err("none".into()),
    );
    let e = s.error.clone().expect("an error");
    assert!(e.starts_with("broken.ply"), "{e}");
    assert!(!e.contains('\n'));
    assert_eq!(s.content_version, before, "content kept");
    assert_eq!(s.content.source(), Some("builtin:paper-tank"));
}

fn live_state(settings: RunSettings) -> AppState {
    let mut s = state();
    s.run_draft = settings;
    s.apply(Action::OpenBuiltin("paper-tank".into()));
    let start = std::time::Instant::now();
    while s.is_running() {
        s.poll_live();
        assert!(
            start.elapsed().as_secs() < 60,
            "the live run did not finish"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    s.poll_live();
    s
}

#[test]
fn a_live_run_is_the_recorded_episode() {
    let settings = RunSettings {
        policy: "greedy".into(),
        seed: 4,
        trial: 3,
        steps: Some(6),
        ..RunSettings::default()
    };
    let s = live_state(settings);
    let Content::Episode(e) = &s.content else {
        panic!("no episode: {:?}", s.error)
    };
    let scenario = e.scenario.clone().unwrap();
    let recorded = ergoscan_core::sim::episode::record(
        &scenario,
        &ergoscan_core::sim::PolicySpec::Greedy,
        4,
        3,
        6,
    )
    .unwrap();
    assert_eq!(
        ergoscan_core::sim::episode::to_bytes(&e.episode),
        ergoscan_core::sim::episode::to_bytes(&recorded)
    );
    assert_eq!(s.steps(), (7, true));
}

#[test]
fn camera_actions_start_from_the_camera_last_drawn_and_reset_to_framing() {
    let mut s = state();
    s.apply(Action::Orbit { dx: 10.0, dy: 0.0 });
    assert!(s.orbit.is_none(), "nothing drawn yet: nothing to orbit");
    let framed = ergoscan_core::render::Camera {
        eye: [0.0, -10.0, 10.0],
        target: [0.0; 3],
        up: [0.0, 0.0, 1.0],
        fov_y_deg: 40.0,
    };
    s.resolved = Some(framed);
    s.framed = Some(framed);
    s.apply(Action::Zoom(2.0));
    let o = s.orbit.expect("an orbit");
    assert!((o.distance - 200f64.sqrt() / orbit::ZOOM_PER_NOTCH.powi(2)).abs() < 1e-9);
    s.apply(Action::Preset(Preset::Top));
    assert_eq!(s.orbit.unwrap().elevation, orbit::MAX_ELEVATION);
    assert!(
        (s.orbit.unwrap().distance - 200f64.sqrt()).abs() < 1e-9,
        "presets keep the framed distance"
    );
    s.apply(Action::ResetCamera);
    assert!(s.orbit.is_none());
}

#[test]
fn scenes_follow_the_timeline_and_the_layers() {
    let mut s = live_state(RunSettings {
        policy: "random".into(),
        steps: Some(3),
        ..RunSettings::default()
    });
    s.apply(Action::Seek(2));
    let scene = s.scene().unwrap().unwrap();
    assert!(
        scene.title.as_deref().unwrap().contains("step 2/3"),
        "{:?}",
        scene.title
    );
    assert_eq!(scene.points.len(), 2, "reference and latest scan");
    let mut l = s.layers.clone();
    l.latest_scan = false;
    l.truth = true;
    s.apply(Action::SetLayers(l));
    let scene = s.scene().unwrap().unwrap();
    let labels: Vec<&str> = scene.points.iter().map(|p| p.label.as_str()).collect();
    let truth = matches!(&s.content, Content::Episode(e) if !e.truth_points.is_empty());
    assert_eq!(labels.len(), if truth { 2 } else { 1 }, "{labels:?}");
    s.apply(Action::Step(5));
    assert_eq!(s.timeline.step, 3, "clamped to the last step");
}

#[test]
fn while_playing_the_robot_travels_the_edge_to_the_next_region() {
    let mut s = live_state(RunSettings {
        policy: "random".into(),
        seed: 2,
        steps: Some(6),
        ..RunSettings::default()
    });
    let Content::Episode(e) = &s.content else {
        panic!("no episode")
    };
    // A step whose next region differs (a random walk moves most of the time).
    let regions: Vec<usize> = e.episode.steps.iter().map(|st| st.region).collect();
    let k = (0..regions.len() - 1)
        .find(|&k| regions[k] != regions[k + 1])
        .expect("a move");
    s.timeline.seek(k, regions.len());
    let scene = s.scene().unwrap().unwrap();
    let g = scene.graph.as_ref().unwrap();
    let (a, b) = (
        g.nodes[regions[k]].position,
        g.nodes[regions[k + 1]].position,
    );
    assert_eq!(g.current, Some(regions[k]));
    assert_eq!(s.robot(&scene), None, "paused: at its region");
    s.timeline.playing = true;
    s.timeline.phase = 0.5;
    let mid = s.robot(&scene).expect("moving");
    for i in 0..3 {
        assert!((mid[i] - 0.5 * (a[i] + b[i])).abs() < 1e-9, "{mid:?}");
    }
    // Eased: a quarter of the time covers less than a quarter of the way.
    s.timeline.phase = 0.25;
    let q = s.robot(&scene).unwrap();
    let along = |p: [f64; 3]| {
        let d: Vec<f64> = (0..3).map(|i| b[i] - a[i]).collect();
        let t: f64 = (0..3).map(|i| (p[i] - a[i]) * d[i]).sum();
        t / d.iter().map(|x| x * x).sum::<f64>()
    };
    assert!((along(q) - 0.15625).abs() < 1e-9, "{}", along(q));
    // At the last step there is nowhere to go.
    s.timeline.seek(regions.len() - 1, regions.len());
    s.timeline.playing = true;
    s.timeline.phase = 0.5;
    let last = s.scene().unwrap().unwrap();
    assert_eq!(s.robot(&last), None);
}
