//! Key bindings and the key help window. The same table is the help window, the README's list and
//! what [`handle`] does, so they cannot drift apart.

use super::UiOutput;
use crate::state::{Action, AppState, ColourBy, Preset};

/// Mouse bindings of the 3-D view.
pub const MOUSE: &[(&str, &str)] = &[
    ("left drag", "orbit (0.5° per pixel)"),
    ("right or middle drag, shift + left drag", "pan"),
    ("wheel, pinch", "zoom (×1.15 per notch)"),
    ("one finger", "orbit (touch)"),
    ("two fingers", "pinch: zoom, move together: pan (touch)"),
    ("click", "pick a point or a region"),
    ("double click", "frame all"),
    (
        "drop files",
        "open them (a mesh with its scans: run the detector)",
    ),
];

/// Key bindings.
pub const KEYS: &[(&str, &str)] = &[
    ("Space", "play / pause"),
    ("Left Right", "step back / forward"),
    ("Home End", "first / last step"),
    ("[ ]", "slower / faster"),
    ("F", "frame all"),
    ("R", "reset the camera"),
    ("1 2 3 4", "3/4, front, side, top view"),
    ("B", "colour by belief, entropy, solid"),
    ("T", "reveal truth (true anomalies in red)"),
    ("G", "region graph and chain"),
    ("S", "latest scan"),
    ("L", "legend"),
    ("+ -", "bigger / smaller points"),
    ("D", "dark / light background"),
    ("E", "eye-dome lighting"),
    ("Tab", "hide / show the panels"),
    ("P", "screenshot (PNG)"),
    ("O", "open a file"),
    ("H ?", "this help"),
    ("Esc", "close the help, dismiss an error"),
    ("Q", "quit (window only)"),
];

/// Turns key presses into actions (unless a text field has the keyboard).
pub fn handle(ctx: &egui::Context, state: &AppState, out: &mut UiOutput) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    use egui::Key;
    let pressed = |k: Key| ctx.input(|i| i.key_pressed(k));
    let typed = |c: &str| {
        ctx.input(|i| {
            i.events
                .iter()
                .any(|e| matches!(e, egui::Event::Text(t) if t == c))
        })
    };
    let a = &mut out.actions;
    if pressed(Key::Space) {
        a.push(Action::TogglePlay);
    }
    if pressed(Key::ArrowRight) {
        a.push(Action::Step(1));
    }
    if pressed(Key::ArrowLeft) {
        a.push(Action::Step(-1));
    }
    if pressed(Key::Home) {
        a.push(Action::First);
    }
    if pressed(Key::End) {
        a.push(Action::Last);
    }
    let speeds = crate::state::timeline::SPEEDS;
    let current = state.timeline.speed;
    if pressed(Key::OpenBracket) {
        let s = speeds.iter().rev().find(|&&s| s < current - 1e-9).copied();
        a.push(Action::Speed(s.unwrap_or(speeds[0])));
    }
    if pressed(Key::CloseBracket) {
        let s = speeds.iter().find(|&&s| s > current + 1e-9).copied();
        a.push(Action::Speed(s.unwrap_or(speeds[speeds.len() - 1])));
    }
    if pressed(Key::F) {
        a.push(Action::FrameAll);
    }
    if pressed(Key::R) {
        a.push(Action::ResetCamera);
    }
    for (k, p) in [
        (Key::Num1, Preset::ThreeQuarter),
        (Key::Num2, Preset::Front),
        (Key::Num3, Preset::Side),
        (Key::Num4, Preset::Top),
    ] {
        if pressed(k) {
            a.push(Action::Preset(p));
        }
    }
    let mut layers = state.layers.clone();
    let before = layers.clone();
    if pressed(Key::B) {
        let i = ColourBy::ALL
            .iter()
            .position(|&c| c == layers.colour_by)
            .unwrap_or(0);
        layers.colour_by = ColourBy::ALL[(i + 1) % ColourBy::ALL.len()];
    }
    if pressed(Key::T) {
        layers.truth = !layers.truth;
    }
    if pressed(Key::G) {
        layers.graph = !layers.graph;
    }
    if pressed(Key::S) {
        layers.latest_scan = !layers.latest_scan;
    }
    if pressed(Key::L) {
        layers.legend = !layers.legend;
    }
    if pressed(Key::D) {
        layers.dark = !layers.dark;
    }
    if pressed(Key::E) {
        layers.edl = if layers.edl > 0.0 { 0.0 } else { 1.0 };
    }
    if typed("+") || pressed(Key::Equals) || pressed(Key::Plus) {
        layers.point_scale = (layers.point_scale * 1.25).min(8.0);
    }
    if typed("-") || pressed(Key::Minus) {
        layers.point_scale = (layers.point_scale / 1.25).max(0.125);
    }
    if layers != before {
        a.push(Action::SetLayers(layers));
    }
    if pressed(Key::Tab) {
        a.push(Action::TogglePanels);
    }
    if pressed(Key::H) || typed("?") {
        a.push(Action::ToggleHelp);
    }
    if pressed(Key::Escape) {
        if state.help {
            a.push(Action::ToggleHelp);
        }
        if state.error.is_some() {
            a.push(Action::DismissError);
        }
    }
    if pressed(Key::P) {
        out.screenshot = true;
    }
    if pressed(Key::O) {
        out.open_dialog = true;
    }
    if pressed(Key::Q) && !cfg!(target_arch = "wasm32") {
        out.quit = true;
    }
}

/// The key help window.
pub fn help_window(ctx: &egui::Context, out: &mut UiOutput) {
    let mut open = true;
    egui::Window::new("Keys and mouse")
        .open(&mut open)
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
        .show(ctx, |ui| {
            egui::Grid::new("keys").striped(true).show(ui, |ui| {
                for (k, what) in MOUSE.iter().chain(KEYS) {
                    ui.strong(*k);
                    ui.label(*what);
                    ui.end_row();
                }
            });
        });
    if !open {
        out.actions.push(Action::ToggleHelp);
    }
}

#[cfg(test)]
mod tests {
    use super::{KEYS, MOUSE};

    #[test]
    fn the_readme_lists_every_binding_as_the_help_window_does() {
        let readme = include_str!("../../../README.md");
        for (k, what) in MOUSE.iter().chain(KEYS) {
            let row = format!("| {} | {what} |", k.replace('|', "\\|"));
            assert!(readme.contains(&row), "README lacks the row {row:?}");
        }
    }
}
