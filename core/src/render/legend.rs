//! The page layout (scene on the left, legend panel on the right) and the legend itself: the
//! belief colour bar with its scale (`0`, `0.5`, `1`, caption `P(anomaly)`), the entropy tint of
//! the nodes, the graph's symbols and the solid-coloured point layers.

use super::colormap::{Rgba8, entropy_tint, viridis};
use super::graph::{EDGE, EDGE_UNUSED, GraphLegend, NODE_OUTLINE, ROUTE, arrow_width};
use super::overlay::Overlay;
use super::scene::{PointColour, Scene};

const INK: Rgba8 = [30, 30, 30, 255];
const CAPTION: &str = "P(anomaly)";
const ENTROPY_CAPTION: &str = "entropy";

/// Where things go in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// The rectangle the scene is drawn in: x, y, width, height (pixels).
    pub scene: [f64; 4],
    /// The legend panel, if any.
    pub panel: Option<[f64; 4]>,
    /// Integer size factor of text and lines.
    pub ui_scale: u32,
}

/// UI scale for an image: 1 up to 480×320, 2 from 960×640, 3 from 1440×960 ...
pub fn auto_ui_scale(width: u32, height: u32) -> u32 {
    let s = (width as f64 / 480.0).min(height as f64 / 320.0);
    (s.round() as u32).max(1)
}

/// Legend entries, in the order they are listed under the colour bar.
fn entries(scene: &Scene, graph: GraphLegend) -> Vec<Entry> {
    let mut out = Vec::new();
    for layer in &scene.points {
        if let PointColour::Solid(c) = layer.colour {
            out.push(Entry::Swatch(c, layer.label.clone()));
        }
    }
    if graph.current {
        out.push(Entry::Current);
    }
    if graph.route {
        out.push(Entry::Route);
    }
    if graph.probabilities {
        out.push(Entry::Width);
    }
    if graph.unused_edges {
        out.push(Entry::Unused);
    }
    out
}

enum Entry {
    Swatch(Rgba8, String),
    Current,
    Route,
    Width,
    Unused,
}

impl Entry {
    fn text(&self) -> &str {
        match self {
            Entry::Swatch(_, t) => t,
            Entry::Current => "robot",
            Entry::Route => "planned",
            Entry::Width => "width: P",
            Entry::Unused => "P = 0",
        }
    }
}

fn has_belief_layer(scene: &Scene) -> bool {
    scene
        .points
        .iter()
        .any(|l| matches!(l.colour, PointColour::Belief(_)))
}

/// Splits the image into the scene and the legend panel.
pub fn layout(scene: &Scene, graph: GraphLegend, width: u32, height: u32) -> Layout {
    let s = scene
        .style
        .ui_scale
        .unwrap_or_else(|| auto_ui_scale(width, height))
        .max(1);
    let (w, h) = (width as f64, height as f64);
    let entries = entries(scene, graph);
    let show =
        scene.style.legend && (has_belief_layer(scene) || !entries.is_empty() || graph.entropy);
    if !show {
        return Layout {
            scene: [0.0, 0.0, w, h],
            panel: None,
            ui_scale: s,
        };
    }
    let text_w = |t: &str| Overlay::text_size(t, s).0;
    let sf = s as f64;
    let mut inner = text_w(CAPTION);
    inner = inner.max(12.0 * sf + 7.0 * sf + text_w("0.5"));
    for e in &entries {
        inner = inner.max(16.0 * sf + text_w(e.text()));
    }
    if graph.entropy {
        inner = inner.max(text_w(ENTROPY_CAPTION));
    }
    let panel_w = (inner + 16.0 * sf).ceil().min(w * 0.4);
    Layout {
        scene: [0.0, 0.0, w - panel_w, h],
        panel: Some([w - panel_w, 0.0, panel_w, h]),
        ui_scale: s,
    }
}

/// Draws the legend into `out` (nothing when the layout has no panel).
pub fn draw_legend(
    out: &mut Overlay,
    scene: &Scene,
    graph: GraphLegend,
    layout: &Layout,
    entropy_max: f64,
) {
    let Some([px, _py, _pw, ph]) = layout.panel else {
        return;
    };
    let s = layout.ui_scale;
    let sf = s as f64;
    let line = 11.0 * sf;
    let x0 = (px + 8.0 * sf).round();
    let mut y = (10.0 * sf).round();
    let entries = entries(scene, graph);
    // Room below the bar for the other entries.
    let below =
        entries.len() as f64 * line + if graph.entropy { 3.0 * line } else { 0.0 } + 2.0 * line;

    if has_belief_layer(scene) {
        out.text(x0, y, CAPTION, s, INK);
        y += line + 2.0 * sf;
        let bar_w = 12.0 * sf;
        let bar_h = ((ph - y - below - 8.0 * sf).min(160.0 * sf))
            .max(24.0 * sf)
            .round();
        // One rectangle per pixel row, top = 1, bottom = 0.
        let rows = bar_h as usize;
        for r in 0..rows {
            let t = 1.0 - (r as f64 + 0.5) / bar_h;
            out.rect(x0, y + r as f64, bar_w, 1.0, viridis(t));
        }
        frame(out, x0, y, bar_w, bar_h, sf, INK);
        for (t, label) in [(1.0, "1"), (0.5, "0.5"), (0.0, "0")] {
            let ty = (y + (1.0 - t) * (bar_h - sf)).round();
            out.rect(x0 + bar_w, ty, 3.0 * sf, sf, INK);
            let (_, th) = Overlay::text_size(label, s);
            out.text(
                x0 + bar_w + 7.0 * sf,
                ty + sf * 0.5 - th * 0.5,
                label,
                s,
                INK,
            );
        }
        y += bar_h + line;
    }

    if graph.entropy {
        out.text(x0, y, ENTROPY_CAPTION, s, INK);
        y += line;
        let bar_w = (Overlay::text_size(CAPTION, s).0).round();
        let bar_h = 8.0 * sf;
        let cols = bar_w as usize;
        for c in 0..cols {
            let t = (c as f64 + 0.5) / bar_w;
            out.rect(
                x0 + c as f64,
                y,
                1.0,
                bar_h,
                entropy_tint(t * entropy_max, entropy_max),
            );
        }
        frame(out, x0, y, bar_w, bar_h, sf, INK);
        y += bar_h + 3.0 * sf;
        out.text(x0, y, "0", s, INK);
        let max_label = if (entropy_max - std::f64::consts::LN_2).abs() < 1e-9 {
            "ln 2".to_string()
        } else {
            format!("{entropy_max:.2}")
        };
        let (tw, _) = Overlay::text_size(&max_label, s);
        out.text(x0 + bar_w - tw, y, &max_label, s, INK);
        y += line + 4.0 * sf;
    }

    for e in &entries {
        let cy = y + 3.5 * sf;
        let icon_x = x0;
        match e {
            Entry::Swatch(c, _) => {
                out.disc([icon_x + 5.0 * sf, cy], 3.5 * sf, [c[0], c[1], c[2], 255]);
            }
            Entry::Current => {
                out.disc([icon_x + 5.0 * sf, cy], 5.5 * sf, ROUTE);
                out.disc([icon_x + 5.0 * sf, cy], 3.5 * sf, NODE_OUTLINE);
                out.disc([icon_x + 5.0 * sf, cy], 2.5 * sf, [255, 255, 255, 255]);
            }
            Entry::Route => {
                out.segment([icon_x, cy], [icon_x + 12.0 * sf, cy], 6.0 * sf, ROUTE);
                out.segment([icon_x, cy], [icon_x + 12.0 * sf, cy], 2.0 * sf, EDGE);
            }
            Entry::Width => {
                // A thin and a thick arrow.
                let w0 = arrow_width(Some(0.1), s);
                let w1 = arrow_width(Some(0.8), s);
                out.segment(
                    [icon_x, cy - 2.5 * sf],
                    [icon_x + 8.0 * sf, cy - 2.5 * sf],
                    w0,
                    EDGE,
                );
                out.arrowhead(
                    [icon_x + 12.0 * sf, cy - 2.5 * sf],
                    [1.0, 0.0],
                    4.0 * sf,
                    2.5 * sf,
                    EDGE,
                );
                out.segment(
                    [icon_x, cy + 3.0 * sf],
                    [icon_x + 7.0 * sf, cy + 3.0 * sf],
                    w1.min(5.0 * sf),
                    EDGE,
                );
                out.arrowhead(
                    [icon_x + 12.0 * sf, cy + 3.0 * sf],
                    [1.0, 0.0],
                    5.0 * sf,
                    4.0 * sf,
                    EDGE,
                );
            }
            Entry::Unused => {
                out.dashed_segment(
                    [icon_x, cy],
                    [icon_x + 9.0 * sf, cy],
                    sf,
                    3.0 * sf,
                    2.0 * sf,
                    EDGE_UNUSED,
                );
                out.arrowhead(
                    [icon_x + 13.0 * sf, cy],
                    [1.0, 0.0],
                    5.0 * sf,
                    3.0 * sf,
                    EDGE_UNUSED,
                );
            }
        }
        out.text(x0 + 16.0 * sf, y, e.text(), s, INK);
        y += line;
    }
}

fn frame(out: &mut Overlay, x: f64, y: f64, w: f64, h: f64, t: f64, c: Rgba8) {
    out.rect(x - t, y - t, w + 2.0 * t, t, c);
    out.rect(x - t, y + h, w + 2.0 * t, t, c);
    out.rect(x - t, y, t, h, c);
    out.rect(x + w, y, t, h, c);
}

/// The title at the top left of the scene, on a light box ([`title_box`]); `\n` starts another
/// line.
pub fn draw_title(out: &mut Overlay, title: &str, layout: &Layout) {
    let s = layout.ui_scale;
    let sf = s as f64;
    let [bx, by, bw, bh] = title_box(title, layout);
    out.rect(bx, by, bw, bh, [255, 255, 255, 200]);
    let (x, y) = (bx + 3.0 * sf, by + 3.0 * sf);
    for (k, line) in title.lines().enumerate() {
        out.text(x, y + title_pitch(s) * k as f64, line, s, INK);
    }
}

/// Cap height plus the descenders and a pixel of air between a title's lines.
fn title_pitch(s: u32) -> f64 {
    ((super::font::GLYPH_HEIGHT + 2) * s) as f64
}

/// The box [`draw_title`] draws the title on: `[x, y, width, height]` in pixels (what the graph's
/// edge labels keep clear of).
pub fn title_box(title: &str, layout: &Layout) -> [f64; 4] {
    let s = layout.ui_scale;
    let sf = s as f64;
    let lines: Vec<&str> = title.lines().collect();
    let (_, th) = Overlay::text_size("", s);
    let tw = lines
        .iter()
        .map(|l| Overlay::text_size(l, s).0)
        .fold(0.0, f64::max);
    let height = th + title_pitch(s) * lines.len().saturating_sub(1) as f64;
    let [x, y, _, _] = layout.scene;
    let (x, y) = ((x + 8.0 * sf).round(), (y + 8.0 * sf).round());
    [x - 3.0 * sf, y - 3.0 * sf, tw + 6.0 * sf, height + 6.0 * sf]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::{PointLayer, PointSize, SCAN_GREY};

    fn scene() -> Scene {
        Scene {
            points: vec![PointLayer::beliefs(
                "reference",
                vec![[0.0; 3]],
                vec![0.5],
                PointSize::Pixels(2.0),
            )],
            ..Default::default()
        }
    }

    #[test]
    fn ui_scale_grows_with_the_image() {
        assert_eq!(auto_ui_scale(480, 320), 1);
        assert_eq!(auto_ui_scale(200, 100), 1);
        assert_eq!(auto_ui_scale(960, 640), 2);
        assert_eq!(auto_ui_scale(1920, 1080), 3);
    }

    #[test]
    fn the_panel_takes_the_right_edge_and_fits_the_caption() {
        let l = layout(&scene(), GraphLegend::default(), 480, 320);
        let p = l.panel.unwrap();
        assert_eq!(p[0] + p[2], 480.0);
        assert_eq!(l.scene, [0.0, 0.0, p[0], 320.0]);
        assert!(p[2] >= Overlay::text_size(CAPTION, 1).0 + 16.0);
        let mut o = Overlay::default();
        draw_legend(&mut o, &scene(), GraphLegend::default(), &l, 0.69);
        assert!(
            o.vertices
                .iter()
                .all(|v| v.position[0] >= p[0] as f32 && v.position[0] <= 480.0)
        );
        assert!(
            o.vertices
                .iter()
                .all(|v| (0.0..=320.0).contains(&v.position[1]))
        );
    }

    #[test]
    fn no_legend_without_anything_to_explain_or_when_off() {
        let mut s = Scene::default();
        assert!(layout(&s, GraphLegend::default(), 100, 100).panel.is_none());
        s = scene();
        s.style.legend = false;
        assert!(layout(&s, GraphLegend::default(), 100, 100).panel.is_none());
        let mut s = Scene::default();
        s.points.push(PointLayer::solid(
            "latest scan",
            vec![[0.0; 3]],
            SCAN_GREY,
            PointSize::Pixels(1.0),
        ));
        assert!(layout(&s, GraphLegend::default(), 480, 320).panel.is_some());
    }
}
