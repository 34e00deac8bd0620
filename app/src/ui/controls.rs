//! The left panel: open, the live simulation's settings, layers, camera.

use ergoscan_core::sim::MethodName;
use ergoscan_core::sim::policy::POLICY_NAMES;
use ergoscan_core::sim::scenario::BUILTIN_NAMES;

use super::UiOutput;
use crate::state::{Action, AppState, ColourBy, Preset};

const METHODS: [MethodName; 5] = [
    MethodName::Mh,
    MethodName::Fmrmc,
    MethodName::Ub,
    MethodName::Mub,
    MethodName::Demc,
];

pub fn panel(ui: &mut egui::Ui, state: &AppState, out: &mut UiOutput) {
    egui::Panel::left("controls")
        .resizable(true)
        .default_size(230.0)
        .max_size(320.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                open_section(ui, out);
                ui.separator();
                run_section(ui, state, out);
                ui.separator();
                layers_section(ui, state, out);
                ui.separator();
                camera_section(ui, out);
            });
        });
}

fn open_section(ui: &mut egui::Ui, out: &mut UiOutput) {
    ui.heading("Open");
    ui.horizontal_wrapped(|ui| {
        if ui.button("Open file…").on_hover_text("O").clicked() {
            out.open_dialog = true;
        }
        for name in BUILTIN_NAMES {
            if ui
                .button(name)
                .on_hover_text("built-in scenario: run it live")
                .clicked()
            {
                out.actions.push(Action::OpenBuiltin(name.to_string()));
            }
        }
    });
}

fn run_section(ui: &mut egui::Ui, state: &AppState, out: &mut UiOutput) {
    ui.heading("Simulation");
    let mut d = state.run_draft.clone();
    egui::Grid::new("run").num_columns(2).show(ui, |ui| {
        ui.label("policy");
        egui::ComboBox::from_id_salt("policy")
            .selected_text(d.policy.clone())
            .show_ui(ui, |ui| {
                for p in POLICY_NAMES {
                    ui.selectable_value(&mut d.policy, p.to_string(), p);
                }
            });
        ui.end_row();
        ui.label("chain");
        egui::ComboBox::from_id_salt("method")
            .selected_text(d.method.name().to_uppercase())
            .show_ui(ui, |ui| {
                for m in METHODS {
                    ui.selectable_value(&mut d.method, m, m.name().to_uppercase());
                }
            });
        ui.end_row();
        ui.label("seed");
        ui.add(egui::DragValue::new(&mut d.seed));
        ui.end_row();
        ui.label("trial");
        ui.add(egui::DragValue::new(&mut d.trial));
        ui.end_row();
        ui.label("steps");
        let mut steps = d.steps.unwrap_or(0);
        ui.add(egui::DragValue::new(&mut steps).range(0..=10_000))
            .on_hover_text("moves after the first observation; 0: the scenario's");
        d.steps = (steps > 0).then_some(steps);
        ui.end_row();
    });
    if d != state.run_draft {
        out.actions.push(Action::EditRun(d.clone()));
    }
    let can_run = state.can_rerun();
    if ui
        .add_enabled(can_run, egui::Button::new("Run live"))
        .on_hover_text("run the open scenario with these settings (the same trial as `ergoscan simulate --record`)")
        .clicked()
    {
        out.actions.push(Action::Run(d));
    }
}

fn layers_section(ui: &mut egui::Ui, state: &AppState, out: &mut UiOutput) {
    ui.heading("Layers");
    let mut l = state.layers.clone();
    ui.horizontal(|ui| {
        ui.label("colour");
        for c in ColourBy::ALL {
            ui.selectable_value(&mut l.colour_by, c, c.name());
        }
    });
    ui.checkbox(&mut l.latest_scan, "latest scan");
    ui.checkbox(&mut l.graph, "graph and chain");
    ui.add_enabled(l.graph, egui::Checkbox::new(&mut l.route, "planned route"));
    ui.checkbox(&mut l.truth, "reveal truth");
    ui.checkbox(&mut l.legend, "legend");
    ui.checkbox(&mut l.title, "title");
    ui.checkbox(&mut l.dark, "dark background");
    ui.add(
        egui::Slider::new(&mut l.point_scale, 0.125..=8.0)
            .logarithmic(true)
            .text("point size"),
    );
    ui.add(egui::Slider::new(&mut l.edl, 0.0..=3.0).text("eye-dome light"));
    if l != state.layers {
        out.actions.push(Action::SetLayers(l));
    }
}

fn camera_section(ui: &mut egui::Ui, out: &mut UiOutput) {
    ui.heading("Camera");
    ui.horizontal_wrapped(|ui| {
        for p in Preset::ALL {
            if ui.button(p.name()).clicked() {
                out.actions.push(Action::Preset(p));
            }
        }
    });
    ui.horizontal(|ui| {
        if ui.button("frame all").on_hover_text("F").clicked() {
            out.actions.push(Action::FrameAll);
        }
        if ui.button("reset").on_hover_text("R").clicked() {
            out.actions.push(Action::ResetCamera);
        }
        if ui.button("screenshot").on_hover_text("P").clicked() {
            out.screenshot = true;
        }
    });
}
