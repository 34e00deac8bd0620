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
