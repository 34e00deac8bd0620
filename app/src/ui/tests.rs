//! The panels driven by synthetic egui input (no window): what touch and mouse on the view ask for.

use super::{FrameStatus, UiOutput, files::FileBrowser, show};
use crate::options::ViewOptions;
use crate::state::{Action, AppState};

/// Runs one frame of the whole UI (panels hidden: the view fills 800x600) with `events`.
fn frame(ctx: &egui::Context, state: &AppState, events: Vec<egui::Event>) -> UiOutput {
    let raw = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(800.0, 600.0),
        )),
        events,
        ..Default::default()
    };
    let mut out = UiOutput::default();
    let mut browser = FileBrowser::default();
    let mut full = ctx.run_ui(raw, |ui| {
        out = show(ui, state, &FrameStatus::default(), &mut browser);
    });
    full.textures_delta.clear(); // no GPU to upload egui's font texture to
    out
}

fn touch(id: u64, phase: egui::TouchPhase, x: f32, y: f32) -> egui::Event {
    egui::Event::Touch {
        device_id: egui::TouchDeviceId(1),
        id: egui::TouchId(id),
        phase,
        pos: egui::pos2(x, y),
        force: None,
    }
}

/// What egui-winit adds for the first finger: the mouse following it.
fn pointer(x: f32, y: f32, pressed: Option<bool>) -> Vec<egui::Event> {
    let mut v = vec![egui::Event::PointerMoved(egui::pos2(x, y))];
    if let Some(pressed) = pressed {
        v.push(egui::Event::PointerButton {
            pos: egui::pos2(x, y),
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
    }
    v
}

/// Two fingers put down at (300, 300) and (500, 300), then a frame with them still: egui starts a
/// gesture once it knows where the pointer is.
fn two_fingers_down(ctx: &egui::Context, state: &AppState) {
    use egui::TouchPhase::Start;
    frame(ctx, state, vec![]);
    let mut start = vec![touch(0, Start, 300.0, 300.0), touch(1, Start, 500.0, 300.0)];
    start.extend(pointer(300.0, 300.0, Some(true)));
    frame(ctx, state, start);
    frame(ctx, state, vec![]);
}

fn hidden_panels() -> AppState {
    AppState::new(&ViewOptions {
        hide_panels: true,
        ..ViewOptions::default()
    })
}

#[test]
fn two_fingers_spreading_zoom_in_by_their_ratio_and_do_not_orbit() {
    use egui::TouchPhase::Move;
    let (ctx, state) = (egui::Context::default(), hidden_panels());
    two_fingers_down(&ctx, &state);
    let mut spread = vec![touch(0, Move, 250.0, 300.0), touch(1, Move, 550.0, 300.0)];
    spread.extend(pointer(250.0, 300.0, None));
    let out = frame(&ctx, &state, spread);
    let pinch: Vec<f64> = out
        .actions
        .iter()
        .filter_map(|a| match a {
            Action::Pinch(f) => Some(*f),
            _ => None,
        })
        .collect();
    assert_eq!(pinch.len(), 1, "{:?}", out.actions);
    assert!((pinch[0] - 1.5).abs() < 1e-6, "{pinch:?}");
    assert!(
        !out.actions
            .iter()
            .any(|a| matches!(a, Action::Orbit { .. })),
        "{:?}",
        out.actions
    );
    assert!(out.camera_moving);
}

#[test]
fn two_fingers_moving_together_pan_and_one_finger_orbits() {
    use egui::TouchPhase::{End, Move, Start};
    let (ctx, state) = (egui::Context::default(), hidden_panels());
    two_fingers_down(&ctx, &state);
    let mut slide = vec![touch(0, Move, 300.0, 340.0), touch(1, Move, 500.0, 340.0)];
    slide.extend(pointer(300.0, 340.0, None));
    let out = frame(&ctx, &state, slide);
    let pans: Vec<(f64, f64)> = out
        .actions
        .iter()
        .filter_map(|a| match a {
            Action::Pan { dx, dy, .. } => Some((*dx, *dy)),
            _ => None,
        })
        .collect();
    assert_eq!(pans, vec![(0.0, 40.0)], "{:?}", out.actions);
    let mut up = vec![touch(0, End, 300.0, 340.0), touch(1, End, 500.0, 340.0)];
    up.extend(pointer(300.0, 340.0, Some(false)));
    frame(&ctx, &state, up);

    // One finger: egui sees the mouse drag it simulates, and the view orbits.
    let ctx = egui::Context::default();
    frame(&ctx, &state, vec![]);
    let mut down = vec![touch(0, Start, 300.0, 300.0)];
    down.extend(pointer(300.0, 300.0, Some(true)));
    frame(&ctx, &state, down);
    let mut drag = vec![touch(0, Move, 330.0, 300.0)];
    drag.extend(pointer(330.0, 300.0, None));
    let out = frame(&ctx, &state, drag);
    assert!(
        out.actions
            .iter()
            .any(|a| matches!(a, Action::Orbit { dx, .. } if *dx > 0.0)),
        "{:?}",
        out.actions
    );
}
