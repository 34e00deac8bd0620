//! The bottom panel: play controls, the step slider, and the BCE curves over the steps (the
//! quantities of the paper's tables I and II, step by step); a click on the curves seeks there.

use super::UiOutput;
use crate::state::timeline::SPEEDS;
use crate::state::{Action, AppState, Content};

const BCE_ALL: egui::Color32 = egui::Color32::from_rgb(40, 110, 200);
const BCE_ANOMALOUS: egui::Color32 = egui::Color32::from_rgb(230, 120, 30);

pub fn panel(ui: &mut egui::Ui, state: &AppState, out: &mut UiOutput) {
    let Content::Episode(e) = &state.content else {
        return;
    };
    let (available, finished) = state.steps();
    egui::Panel::bottom("timeline")
        .resizable(true)
        .default_size(150.0)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                if ui.button("|<").on_hover_text("first step (Home)").clicked() {
                    out.actions.push(Action::First);
                }
                if ui.button("<").on_hover_text("step back (←)").clicked() {
                    out.actions.push(Action::Step(-1));
                }
                let play = if state.timeline.playing {
                    "pause"
                } else {
                    "play"
                };
                if ui
                    .button(play)
                    .on_hover_text("play / pause (Space)")
                    .clicked()
                {
                    out.actions.push(Action::TogglePlay);
                }
                if ui.button(">").on_hover_text("step forward (→)").clicked() {
                    out.actions.push(Action::Step(1));
                }
                if ui.button(">|").on_hover_text("last step (End)").clicked() {
                    out.actions.push(Action::Last);
                }
                let mut speed = state.timeline.speed;
                egui::ComboBox::from_id_salt("speed")
                    .selected_text(format!("{speed} steps/s"))
                    .show_ui(ui, |ui| {
                        for s in SPEEDS {
                            ui.selectable_value(&mut speed, s, format!("{s} steps/s"));
                        }
                    });
                if speed != state.timeline.speed {
                    out.actions.push(Action::Speed(speed));
                }
                let last = available.saturating_sub(1);
                let mut step = state.timeline.step.min(last);
                let total = if finished {
                    last.to_string()
                } else {
                    format!(
                        "{last} (of {}, running)",
                        e.live.as_ref().map_or(last, |l| l.steps)
                    )
                };
                ui.label(format!("step {step} / {total}"));
                ui.spacing_mut().slider_width = (ui.available_width() - 20.0).max(80.0);
                if ui
                    .add(egui::Slider::new(&mut step, 0..=last.max(1)).show_value(false))
                    .changed()
                {
                    out.actions.push(Action::Seek(step));
                }
            });
            let (all, anomalous) = e.bce();
            let total_steps = e.live.as_ref().map_or(e.episode.header.steps, |l| l.steps);
            bce_plot(ui, &all, &anomalous, total_steps, state.timeline.step, out);
        });
}

fn bce_plot(
    ui: &mut egui::Ui,
    all: &[f64],
    anomalous: &[Option<f64>],
    steps: usize,
    current: usize,
    out: &mut UiOutput,
) {
    let size = egui::vec2(ui.available_width(), ui.available_height().max(60.0));
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 2.0, visuals.extreme_bg_color);
    let y_max = all
        .iter()
        .copied()
        .chain(anomalous.iter().flatten().copied())
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(0.1)
        * 1.1;
    let inner = rect.shrink2(egui::vec2(36.0, 14.0));
    let x_of = |s: usize| inner.left() + inner.width() * s as f32 / steps.max(1) as f32;
    let y_of = |v: f64| inner.bottom() - inner.height() * (v / y_max) as f32;
    let text = visuals.text_color();
    let font = egui::FontId::proportional(11.0);
    painter.text(
        egui::pos2(rect.left() + 2.0, inner.top()),
        egui::Align2::LEFT_CENTER,
        format!("{y_max:.2}"),
        font.clone(),
        text,
    );
    painter.text(
        egui::pos2(rect.left() + 2.0, inner.bottom()),
        egui::Align2::LEFT_CENTER,
        "0",
        font.clone(),
        text,
    );
    painter.text(
        egui::pos2(inner.right(), rect.bottom() - 2.0),
        egui::Align2::RIGHT_BOTTOM,
        format!("step {steps}"),
        font.clone(),
        text,
    );
    let line = |points: Vec<egui::Pos2>, colour| {
        if points.len() > 1 {
            painter.add(egui::Shape::line(points, egui::Stroke::new(2.0, colour)));
        }
    };
    line(
        all.iter()
            .enumerate()
            .map(|(s, &v)| egui::pos2(x_of(s), y_of(v)))
            .collect(),
        BCE_ALL,
    );
    line(
        anomalous
            .iter()
            .enumerate()
            .filter_map(|(s, v)| v.map(|v| egui::pos2(x_of(s), y_of(v))))
            .collect(),
        BCE_ANOMALOUS,
    );
    let x = x_of(current);
    painter.line_segment(
        [egui::pos2(x, inner.top()), egui::pos2(x, inner.bottom())],
        egui::Stroke::new(1.0, text),
    );
    painter.text(
        egui::pos2(inner.right(), inner.top()),
        egui::Align2::RIGHT_TOP,
        "BCE, all regions (table II)",
        font.clone(),
        BCE_ALL,
    );
    painter.text(
        egui::pos2(inner.right(), inner.top() + 13.0),
        egui::Align2::RIGHT_TOP,
        "BCE, anomalous regions (table I)",
        font,
        BCE_ANOMALOUS,
    );
    if (response.clicked() || response.dragged())
        && let Some(p) = response.interact_pointer_pos()
    {
        let f = ((p.x - inner.left()) / inner.width()).clamp(0.0, 1.0);
        out.actions
            .push(Action::Seek((f * steps as f32).round() as usize));
    }
}
