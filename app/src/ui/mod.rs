//! The panels, drawn with egui from the state; every change a user makes comes back as an
//! [`Action`] (or a request the shell serves: open a file, take a screenshot, quit).
//!
//! Layout (rerun's): controls on the left (open, simulation, layers, camera), what is under
//! inspection on the right (the picked point or region, the regions table, the chain), the timeline
//! with the BCE curves at the bottom, a status line under it, and the 3-D view in the middle.

pub mod controls;
pub mod files;
pub mod inspect;
pub mod keys;
pub mod timeline;

use crate::state::{Action, AppState};

/// What the status line shows about the frames.
#[derive(Clone, Debug, Default)]
pub struct FrameStatus {
    /// Median frame time over the last frames, ms.
    pub frame_ms: f64,
    pub points_drawn: u64,
    pub points_total: u64,
    pub backend: String,
    pub adapter: String,
    /// Whether the last frame drew a subsample (the camera is moving).
    pub subsampled: bool,
    /// What the app last did that the user should know (a file saved).
    pub notice: Option<String>,
}

/// What the panels asked for this frame.
#[derive(Debug, Default)]
pub struct UiOutput {
    pub actions: Vec<Action>,
    /// The 3-D view's rectangle in points.
    pub view_rect: Option<egui::Rect>,
    /// Whether the camera is being moved (draw with the point budget).
    pub camera_moving: bool,
    pub screenshot: bool,
    /// Save the detector's beliefs of the step shown (a PLY, as `ergoscan detect` writes).
    pub save_beliefs: bool,
    pub open_dialog: bool,
    /// A path typed or chosen in the native Open dialog.
    pub open_path: Option<String>,
    pub quit: bool,
}

/// The background behind the panels, as the clear colour of the window.
pub fn clear_colour(state: &AppState) -> [f32; 3] {
    let bg = if state.layers.dark {
        crate::state::layers::DARK_BACKGROUND
    } else {
        crate::state::layers::LIGHT_BACKGROUND
    };
    [bg[0], bg[1], bg[2]].map(|v| v as f32 / 255.0)
}

/// Draws the whole UI into `ui` (the root) and returns what it asked for; the shell copies the 3-D
/// view into the rectangle it reports (`UiOutput::view_rect`), under the panels' windows.
pub fn show(
    ui: &mut egui::Ui,
    state: &AppState,
    status: &FrameStatus,
    browser: &mut files::FileBrowser,
) -> UiOutput {
    let mut out = UiOutput::default();
    let ctx = ui.ctx().clone();
    ctx.set_visuals(if state.layers.dark {
        egui::Visuals::dark()
    } else {
        egui::Visuals::light()
    });
    keys::handle(&ctx, state, &mut out);
    if state.panels {
        status_line(ui, state, status);
        timeline::panel(ui, state, &mut out);
        controls::panel(ui, state, &mut out);
        inspect::panel(ui, state, &mut out);
    }
    view_area(ui, state, &mut out);
    if let Some(e) = &state.error {
        error_banner(&ctx, e, &mut out);
    }
    if state.help {
        keys::help_window(&ctx, &mut out);
    }
    browser.show(&ctx, &mut out);
    out
}

fn status_line(ui: &mut egui::Ui, state: &AppState, s: &FrameStatus) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.label(format!("{:.1} ms", s.frame_ms));
            ui.separator();
            let pts = if s.subsampled {
                format!(
                    "{} of {} points (moving)",
                    group(s.points_drawn),
                    group(s.points_total)
                )
            } else {
                format!("{} points", group(s.points_drawn))
            };
            ui.label(pts);
            ui.separator();
            ui.label(format!("{} · {}", s.backend, s.adapter));
            if let Some(src) = state.content.source() {
                ui.separator();
                ui.label(src);
            }
            if state.is_running() {
                ui.separator();
                ui.spinner();
                ui.label(running_label(state));
            }
            for n in [&s.notice, &state.notice].into_iter().flatten() {
                ui.separator();
                ui.label(n);
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.label("H: keys");
            });
        });
    });
}

/// What the spinner says is running: the simulation, or the detector with its progress.
fn running_label(state: &AppState) -> String {
    match &state.content {
        crate::state::Content::DetectStarting { .. } => "detector: reading the reference".into(),
        crate::state::Content::Detection(d) => format!(
            "detector: scan {} of {}",
            (d.scans.len() + 1).min(d.scans_total()),
            d.scans_total()
        ),
        _ => "simulating".into(),
    }
}

/// `1234567` as `1,234,567`.
pub fn group(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

fn error_banner(ctx: &egui::Context, error: &str, out: &mut UiOutput) {
    egui::Area::new(egui::Id::unique("ergoscan error banner"))
        .anchor(egui::Align2::CENTER_TOP, [0.0, 8.0])
        .fade_in(false)
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style())
                .fill(egui::Color32::from_rgb(120, 20, 20))
                .show(ui, |ui| {
                    ui.horizontal(|ui| {
                        ui.colored_label(egui::Color32::WHITE, format!("error: {error}"));
                        if ui.button("dismiss").clicked() {
                            out.actions.push(Action::DismissError);
                        }
                    });
                });
        });
}

/// The 3-D view: the rectangle the panels leave (the shell copies the renderer's texture there),
/// and the mouse on it.
fn view_area(ui: &mut egui::Ui, state: &AppState, out: &mut UiOutput) {
    let rect = ui.available_rect_before_wrap();
    out.view_rect = Some(rect);
    let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
    let hint = match state.content {
        crate::state::Content::Empty => Some(
            "Drop an episode (.jsonl), a scenario (.json), a belief cloud (.ply) or a mesh with its scans here, or press O",
        ),
        crate::state::Content::DetectStarting { .. } => {
            Some("reading and sampling the reference model…")
        }
        crate::state::Content::Starting { .. } => Some("simulating the first step…"),
        _ => None,
    };
    if let Some(text) = hint {
        ui.painter().text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            text,
            egui::FontId::proportional(16.0),
            ui.visuals().text_color(),
        );
    }
    camera_input(ui, &response, rect, out);
}

/// Mouse and touch on the view: drag orbits (right, middle or shift-drag pans), the wheel and a
/// pinch zoom; with two fingers down, their pinch zooms and their common move pans, and the first
/// finger (which egui also reports as the mouse) does not orbit.
fn camera_input(ui: &egui::Ui, response: &egui::Response, rect: egui::Rect, out: &mut UiOutput) {
    let d = response.drag_delta();
    let shift = ui.input(|i| i.modifiers.shift);
    let two_fingers = ui
        .input(|i| i.multi_touch())
        .filter(|t| t.num_touches >= 2 && rect.contains(t.center_pos));
    if let Some(t) = &two_fingers {
        let m = t.translation_delta;
        if m != egui::Vec2::ZERO {
            out.actions.push(Action::Pan {
                dx: m.x as f64,
                dy: m.y as f64,
                height: rect.height() as f64,
            });
        }
        out.camera_moving = true;
    } else if d != egui::Vec2::ZERO {
        let pan = response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (shift && response.dragged_by(egui::PointerButton::Primary));
        if pan {
            out.actions.push(Action::Pan {
                dx: d.x as f64,
                dy: d.y as f64,
                height: rect.height() as f64,
            });
        } else if response.dragged_by(egui::PointerButton::Primary) {
            out.actions.push(Action::Orbit {
                dx: d.x as f64,
                dy: d.y as f64,
            });
        }
    }
    if response.dragged() {
        out.camera_moving = true;
    }
    // The pointer over the view (egui's own hover test can stay false for a while after a drag).
    let over = ui
        .input(|i| i.pointer.hover_pos())
        .is_some_and(|p| rect.contains(p))
        && ui
            .ctx()
            .layer_id_at(ui.input(|i| i.pointer.hover_pos()).unwrap_or_default())
            == Some(ui.layer_id());
    let mut zoom = 1.0f64;
    if over {
        let (notches, wheel_zoom) = ui.input(|i| {
            let mut notches = 0.0f64;
            let mut zoom = 1.0f64;
            for e in &i.events {
                match e {
                    egui::Event::MouseWheel {
                        unit,
                        delta,
                        modifiers,
                        ..
                    } if !modifiers.ctrl => {
                        notches += match unit {
                            egui::MouseWheelUnit::Line => delta.y as f64,
                            egui::MouseWheelUnit::Point => delta.y as f64 / 50.0,
                            egui::MouseWheelUnit::Page => delta.y as f64 * 10.0,
                        };
                    }
                    egui::Event::Zoom(f) => zoom *= *f as f64,
                    _ => {}
                }
            }
            (notches, zoom)
        });
        if notches != 0.0 {
            out.actions.push(Action::Zoom(notches));
            out.camera_moving = true;
        }
        zoom = wheel_zoom;
    }
    let pinch = two_fingers.map_or(zoom, |t| zoom * t.zoom_delta as f64);
    if (pinch - 1.0).abs() > 1e-6 {
        out.actions.push(Action::Pinch(pinch));
        out.camera_moving = true;
    }
    if response.double_clicked() {
        out.actions.push(Action::FrameAll);
    } else if response.clicked() {
        let at = response.interact_pointer_pos().map(|p| {
            let ppp = ui.ctx().pixels_per_point() as f64;
            [
                ((p.x - rect.min.x) as f64) * ppp,
                ((p.y - rect.min.y) as f64) * ppp,
            ]
        });
        out.actions.push(Action::Pick(at));
    }
}

#[cfg(test)]
mod tests;
