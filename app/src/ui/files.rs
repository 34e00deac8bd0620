//! The Open dialog. In the window: a small file browser of its own (a folder listing and a path
//! field; no desktop portal or GTK needed, so it works the same under Xvfb and on every desktop).
//! In the browser the page's file picker is used instead (the web shell opens it).

use super::UiOutput;

/// The native Open dialog's state.
#[derive(Debug, Default)]
pub struct FileBrowser {
    pub open: bool,
    #[cfg(not(target_arch = "wasm32"))]
    dir: Option<std::path::PathBuf>,
    #[cfg(not(target_arch = "wasm32"))]
    path: String,
}

/// File names the viewer opens.
pub fn is_openable(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n.ends_with(".jsonl") || n.ends_with(".json") || n.ends_with(".ply")
}

impl FileBrowser {
    pub fn toggle(&mut self) {
        self.open = !self.open;
    }

    #[cfg(target_arch = "wasm32")]
    pub fn show(&mut self, _ctx: &egui::Context, _out: &mut UiOutput) {}

    #[cfg(not(target_arch = "wasm32"))]
    pub fn show(&mut self, ctx: &egui::Context, out: &mut UiOutput) {
        if !self.open {
            return;
        }
        let dir = self
            .dir
            .get_or_insert_with(|| std::env::current_dir().unwrap_or_else(|_| "/".into()))
            .clone();
        let mut open = true;
        let mut go: Option<std::path::PathBuf> = None;
        egui::Window::new("Open")
            .open(&mut open)
            .default_size([420.0, 360.0])
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    ui.label("path");
                    let r = ui.text_edit_singleline(&mut self.path);
                    let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                    if (ui.button("open").clicked() || enter) && !self.path.is_empty() {
                        out.open_path = Some(self.path.clone());
                    }
                });
                ui.label(dir.display().to_string());
                egui::ScrollArea::vertical()
                    .max_height(280.0)
                    .show(ui, |ui| {
                        if let Some(parent) = dir.parent()
                            && ui.selectable_label(false, "[up] ..").clicked()
                        {
                            go = Some(parent.to_path_buf());
                        }
                        let mut entries: Vec<(bool, String)> = std::fs::read_dir(&dir)
                            .map(|rd| {
                                rd.flatten()
                                    .filter_map(|e| {
                                        let name = e.file_name().to_string_lossy().into_owned();
                                        let is_dir = e.file_type().ok()?.is_dir();
                                        (!name.starts_with('.') && (is_dir || is_openable(&name)))
                                            .then_some((is_dir, name))
                                    })
                                    .collect()
                            })
                            .unwrap_or_default();
                        entries.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
                        for (is_dir, name) in entries {
                            let label = if is_dir {
                                format!("[dir] {name}")
                            } else {
                                name.clone()
                            };
                            if ui.selectable_label(false, label).clicked() {
                                let p = dir.join(&name);
                                if is_dir {
                                    go = Some(p);
                                } else {
                                    out.open_path = Some(p.display().to_string());
                                }
                            }
                        }
                    });
            });
        if let Some(d) = go {
            self.dir = Some(d);
        }
        if out.open_path.is_some() || !open {
            self.open = false;
        }
    }
}
