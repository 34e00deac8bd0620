//! What is drawn and how: the layer toggles of the viewer, applied to a scene built by
//! `ergoscan_core::render::simulation` (the same scene `ergoscan render` draws), so with the
//! defaults the window shows exactly the offscreen picture.

use ergoscan_core::render::{PointColour, PointLayer, PointSize, Rgba8, Scene};

/// How the reference points are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColourBy {
    /// `P(anomaly)` through viridis (the default; what `ergoscan render` draws).
    Belief,
    /// The point's entropy, `H / ln 2` through viridis (bright: still uncertain).
    Entropy,
    /// One neutral colour: the shape alone.
    Solid,
}

impl ColourBy {
    pub const ALL: [ColourBy; 3] = [ColourBy::Belief, ColourBy::Entropy, ColourBy::Solid];

    pub fn name(self) -> &'static str {
        match self {
            ColourBy::Belief => "belief",
            ColourBy::Entropy => "entropy",
            ColourBy::Solid => "solid",
        }
    }
}

/// The colour of the true anomalies' points ("reveal truth").
pub const TRUTH_RED: Rgba8 = [220, 40, 40, 255];
/// The solid colour of reference points.
pub const SOLID_TAN: Rgba8 = [196, 178, 150, 255];
/// The light and dark backgrounds.
pub const LIGHT_BACKGROUND: Rgba8 = [246, 246, 244, 255];
pub const DARK_BACKGROUND: Rgba8 = [28, 30, 34, 255];

/// The layer toggles.
#[derive(Clone, Debug, PartialEq)]
pub struct Layers {
    pub colour_by: ColourBy,
    pub latest_scan: bool,
    pub graph: bool,
    pub route: bool,
    pub truth: bool,
    pub legend: bool,
    pub title: bool,
    /// Multiplies every layer's splat radius.
    pub point_scale: f32,
    pub dark: bool,
    /// Eye-dome lighting strength (0: off).
    pub edl: f32,
}

impl Default for Layers {
    fn default() -> Self {
        Self {
            colour_by: ColourBy::Belief,
            latest_scan: true,
            graph: true,
            route: true,
            truth: false,
            legend: true,
            title: true,
            point_scale: 1.0,
            dark: false,
            edl: 1.0,
        }
    }
}

/// `H(p)` in nats (0 at 0 and 1).
pub fn entropy(p: f64) -> f64 {
    let h = |x: f64| if x > 0.0 { -x * x.ln() } else { 0.0 };
    h(p) + h(1.0 - p)
}

fn scaled(size: PointSize, k: f32) -> PointSize {
    match size {
        PointSize::Pixels(r) => PointSize::Pixels((r * k).max(0.5)),
        PointSize::World(r) => PointSize::World(r * k),
    }
}

impl Layers {
    /// Whether every toggle is as `ergoscan render` draws.
    pub fn is_offscreen_default(&self) -> bool {
        *self == Layers::default()
    }

    /// Applies the toggles to `scene`, whose first point layer is the reference cloud and whose
    /// layer labelled "latest scan" is the scan. `truth` holds the true anomalies' points.
    pub fn apply(&self, scene: &mut Scene, truth: &[[f64; 3]]) {
        if let Some(reference) = scene.points.first_mut() {
            match (&mut reference.colour, self.colour_by) {
                (PointColour::Belief(b), ColourBy::Entropy) => {
                    for v in b.iter_mut() {
                        *v = (entropy(*v) / std::f64::consts::LN_2).clamp(0.0, 1.0);
                    }
                }
                (c, ColourBy::Solid) => *c = PointColour::Solid(SOLID_TAN),
                _ => {}
            }
        }
        if !self.latest_scan {
            scene.points.retain(|l| l.label != "latest scan");
        }
        if self.truth && !truth.is_empty() {
            let size = scene
                .points
                .first()
                .map(|l| l.size)
                .unwrap_or(PointSize::Pixels(2.0));
            scene.points.push(PointLayer::solid(
                "true anomalies",
                truth.to_vec(),
                TRUTH_RED,
                size,
            ));
        }
        if (self.point_scale - 1.0).abs() > f32::EPSILON {
            for l in &mut scene.points {
                l.size = scaled(l.size, self.point_scale);
            }
        }
        if !self.graph {
            scene.graph = None;
        } else if !self.route
            && let Some(g) = &mut scene.graph
        {
            g.planned.clear();
        }
        scene.style.legend = self.legend;
        if !self.title {
            scene.title = None;
        }
        if self.dark {
            scene.style.background = DARK_BACKGROUND;
        }
        scene.style.edl = self.edl;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ergoscan_core::render::{GraphLayer, SCAN_GREY};

    fn scene() -> Scene {
        Scene {
            points: vec![
                PointLayer::beliefs(
                    "reference",
                    vec![[0.0; 3], [1.0, 0.0, 0.0]],
                    vec![0.5, 1.0],
                    PointSize::World(0.1),
                ),
                PointLayer::solid(
                    "latest scan",
                    vec![[0.0; 3]],
                    SCAN_GREY,
                    PointSize::World(0.08),
                ),
            ],
            graph: Some(GraphLayer {
                planned: vec![0, 1],
                ..Default::default()
            }),
            title: Some("t".into()),
            ..Default::default()
        }
    }

    #[test]
    fn defaults_leave_the_offscreen_scene_as_it_is() {
        let mut s = scene();
        Layers::default().apply(&mut s, &[[5.0; 3]]);
        let mut expected = scene();
        expected.style.edl = Layers::default().edl;
        assert_eq!(format!("{s:?}"), format!("{expected:?}"));
    }

    #[test]
    fn entropy_colouring_maps_half_to_one_and_certainty_to_zero() {
        let mut s = scene();
        Layers {
            colour_by: ColourBy::Entropy,
            ..Default::default()
        }
        .apply(&mut s, &[]);
        match &s.points[0].colour {
            PointColour::Belief(b) => {
                assert!((b[0] - 1.0).abs() < 1e-12);
                assert_eq!(b[1], 0.0);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn toggles_remove_and_add_layers() {
        let mut s = scene();
        Layers {
            latest_scan: false,
            truth: true,
            route: false,
            point_scale: 2.0,
            dark: true,
            ..Default::default()
        }
        .apply(&mut s, &[[5.0; 3]]);
        let labels: Vec<&str> = s.points.iter().map(|l| l.label.as_str()).collect();
        assert_eq!(labels, ["reference", "true anomalies"]);
        assert_eq!(s.points[0].size, PointSize::World(0.2));
        assert!(s.graph.as_ref().is_some_and(|g| g.planned.is_empty()));
        assert_eq!(s.style.background, DARK_BACKGROUND);
        let mut s = scene();
        Layers {
            graph: false,
            ..Default::default()
        }
        .apply(&mut s, &[]);
        assert!(s.graph.is_none());
    }

    #[test]
    fn entropy_is_ln2_at_one_half() {
        assert!((entropy(0.5) - std::f64::consts::LN_2).abs() < 1e-15);
        assert_eq!(entropy(0.0), 0.0);
        assert_eq!(entropy(1.0), 0.0);
    }
}
