//! The region graph as overlay geometry, in screen space.
//!
//! - Node: a disc at the projected region position, tinted by the region entropy (white = known,
//!   orange = most uncertain), outlined, with its label (region index or name) on it.
//! - Edge `a -> b`: an arrow from disc to disc whose width grows linearly with the transition
//!   probability `P[b][a]` (1 px at 0+, 7 px at 1, times the UI scale). An edge the chain never takes
//!   (`P = 0`) is a thin dashed grey arrow: the move is allowed but unused, which is worth seeing
//!   (e.g. Metropolis-Hastings gives one-way edges 0). Without a chain every arrow is 2 px.
//! - A two-way pair is drawn as two arrows side by side (each offset to the left of its direction),
//!   a one-way edge as one arrow on the centre line: one-way edges stand out as single arrows.
//! - Self-loop: a small loop on the outer side of the node (away from the graph's centre) with an
//!   arrowhead, its width following `P[i][i]`.
//! - The robot's region: a magenta ring. The planned sequence: a magenta band under each planned
//!   move and a magenta badge with the step numbers (`1`, `2,5` when a move repeats).

use std::collections::BTreeMap;

use super::colormap::{Rgba8, entropy_tint, luminance};
use super::overlay::{Overlay, P2, add, length, normalise, perp, scale, sub};
use super::scene::GraphLayer;

pub const EDGE: Rgba8 = [45, 45, 45, 255];
pub const EDGE_UNUSED: Rgba8 = [125, 125, 125, 255];
pub const ROUTE: Rgba8 = [214, 39, 140, 255];
pub const NODE_OUTLINE: Rgba8 = [45, 45, 45, 255];
pub const NODE_NO_ENTROPY: Rgba8 = [228, 228, 228, 255];
const WHITE: Rgba8 = [255, 255, 255, 255];
const BLACK: Rgba8 = [20, 20, 20, 255];

/// What the graph drawing used, so the legend explains only that.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GraphLegend {
    pub probabilities: bool,
    pub unused_edges: bool,
    pub current: bool,
    pub route: bool,
    pub entropy: bool,
}

/// Sizes in pixels for UI scale `s`.
struct Sizes {
    s: f64,
    node_r: f64,
}

impl Sizes {
    fn width(&self, p: Option<f64>) -> f64 {
        match p {
            None => 2.0 * self.s,
            Some(p) if p <= 0.0 => 1.0 * self.s,
            Some(p) => self.s * (1.0 + 6.0 * p),
        }
    }
    fn head(&self, w: f64) -> (f64, f64) {
        (5.0 * self.s + 1.6 * w, 3.0 * self.s + 1.0 * w)
    }
}

/// Width in pixels of the arrow of an edge with probability `p` at UI scale `s`.
pub fn arrow_width(p: Option<f64>, s: u32) -> f64 {
    Sizes { s: s as f64, node_r: 0.0 }.width(p)
}

/// Tessellates the graph. `project` maps a node position to pixels (`None` when behind the camera)
/// and gives its depth, so farther nodes are painted first.
pub fn draw_graph(
    out: &mut Overlay,
    graph: &GraphLayer,
    project: impl Fn([f64; 3]) -> Option<(P2, f64)>,
    ui_scale: u32,
    edge_labels: bool,
) -> GraphLegend {
    let sz = Sizes { s: ui_scale as f64, node_r: 9.0 * ui_scale as f64 };
    let s = sz.s;
    let screen: Vec<Option<(P2, f64)>> = graph.nodes.iter().map(|n| project(n.position)).collect();
    let visible: Vec<P2> = screen.iter().flatten().map(|(p, _)| *p).collect();
    let centroid = if visible.is_empty() {
        [0.0, 0.0]
    } else {
        scale(visible.iter().fold([0.0, 0.0], |acc, p| add(acc, *p)), 1.0 / visible.len() as f64)
    };

    // Planned moves: (from, to) -> step numbers (1-based).
    let mut steps: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (k, w) in graph.planned.windows(2).enumerate() {
        steps.entry((w[0], w[1])).or_default().push(k + 1);
    }

    let mut legend = GraphLegend {
        current: graph.current.is_some(),
        route: !steps.is_empty(),
        entropy: graph.nodes.iter().any(|n| n.entropy.is_some()),
        ..Default::default()
    };

    let mut badges: Vec<(P2, String)> = Vec::new();
    let mut arrows = Overlay::default();
    let mut bands = Overlay::default();
    let mut seen = std::collections::BTreeSet::new();
    for e in &graph.edges {
        if !seen.insert((e.from, e.to)) {
            continue;
        }
        let (Some((pa, _)), Some((pb, _))) = (screen[e.from], screen[e.to]) else { continue };
        legend.probabilities |= e.probability.is_some();
        let unused = e.probability.is_some_and(|p| p <= 0.0);
        legend.unused_edges |= unused;
        let w = sz.width(e.probability);
        let colour = if unused { EDGE_UNUSED } else { EDGE };
        let planned = steps.get(&(e.from, e.to));
        let label = edge_labels.then(|| e.probability.map(format_probability)).flatten();
        if e.from == e.to {
            let outward = sub(pa, centroid);
            let u = if length(outward) > 1e-6 { normalise(outward) } else { [0.0, -1.0] };
            let (mid, label_at) = self_loop(&mut arrows, &mut bands, pa, u, &sz, w, colour, unused, planned.is_some());
            if let Some(st) = planned {
                badges.push((mid, join(st)));
            }
            if let Some(l) = label {
                text_on_box(&mut arrows, label_at, &l, ui_scale);
            }
            continue;
        }
        let two_way = graph.edges.iter().any(|r| r.from == e.to && r.to == e.from);
        let d = sub(pb, pa);
        if length(d) < 2.0 * sz.node_r + 4.0 * s {
            continue; // the nodes overlap on screen: no room for an arrow
        }
        let dir = normalise(d);
        let n = perp(dir);
        let offset = if two_way { w * 0.5 + 1.5 * s } else { 0.0 };
        let gap = sz.node_r + 2.0 * s;
        let start = add(add(pa, scale(dir, gap)), scale(n, offset));
        let tip = add(sub(pb, scale(dir, gap)), scale(n, offset));
        let (hl, hw) = sz.head(w);
        let shaft_end = sub(tip, scale(dir, hl * 0.9));
        if planned.is_some() {
            bands.segment(start, tip, w + 6.0 * s, ROUTE);
        }
        if length(sub(shaft_end, start)) > 0.0 && length(sub(tip, start)) > hl {
            if unused {
                arrows.dashed_segment(start, shaft_end, w, 4.0 * s, 3.0 * s, colour);
            } else {
                arrows.segment(start, shaft_end, w, colour);
            }
        }
        arrows.arrowhead(tip, dir, hl, hw, colour);
        let mid = scale(add(start, tip), 0.5);
        if let Some(st) = planned {
            badges.push((add(mid, scale(n, -(offset + w * 0.5 + 7.0 * s))), join(st)));
        }
        if let Some(l) = label {
            let side = if two_way { 1.0 } else { -1.0 };
            let (tw, _) = Overlay::text_size(&l, ui_scale);
            let away = offset + w * 0.5 + 4.0 * s + (tw * 0.5 * n[0].abs()).max(3.5 * s * n[1].abs());
            text_on_box(&mut arrows, add(mid, scale(n, side * away)), &l, ui_scale);
        }
    }

    out.vertices.extend(bands.vertices);
    out.vertices.extend(arrows.vertices);

    // Nodes, far to near.
    let mut order: Vec<usize> = (0..graph.nodes.len()).filter(|&i| screen[i].is_some()).collect();
    order.sort_by(|&a, &b| {
        let (da, db) = (screen[a].map(|x| x.1).unwrap_or(0.0), screen[b].map(|x| x.1).unwrap_or(0.0));
        db.total_cmp(&da).then(a.cmp(&b))
    });
    let r = sz.node_r;
    for i in order {
        let Some((c, _)) = screen[i] else { continue };
        let node = &graph.nodes[i];
        let fill = node.entropy.map(|h| entropy_tint(h, graph.entropy_max)).unwrap_or(NODE_NO_ENTROPY);
        if graph.current == Some(i) {
            out.disc(c, r + 4.5 * s, ROUTE);
        }
        out.disc(c, r, NODE_OUTLINE);
        out.disc(c, r - 1.5 * s, fill);
        let ink = if luminance(fill) > 0.5 { BLACK } else { WHITE };
        let (tw, _) = Overlay::text_size(&node.label, ui_scale);
        if tw <= 2.0 * r - 4.0 * s {
            out.text_centred(c, &node.label, ui_scale, ink);
        } else {
            out.label(add(c, [0.0, r + 9.0 * s]), &node.label, ui_scale, BLACK, [255, 255, 255, 220], 2.0 * s);
        }
    }
    for (p, text) in badges {
        out.label(p, &text, ui_scale, WHITE, ROUTE, 2.0 * s);
    }
    legend
}

fn join(steps: &[usize]) -> String {
    steps.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(",")
}

/// `0.25` -> ".25", `1` -> "1", `0` -> "0": short enough to sit next to an arrow.
pub fn format_probability(p: f64) -> String {
    if p >= 0.995 {
        "1".into()
    } else if p < 0.005 {
        "0".into()
    } else {
        format!("{:.2}", p).trim_start_matches('0').to_string()
    }
}

fn text_on_box(out: &mut Overlay, c: P2, text: &str, ui_scale: u32) {
    out.label(c, text, ui_scale, BLACK, [255, 255, 255, 210], ui_scale as f64);
}

/// Draws a self-loop on node `c` towards `u`; returns where its badge and its label go.
#[allow(clippy::too_many_arguments)]
fn self_loop(
    arrows: &mut Overlay,
    bands: &mut Overlay,
    c: P2,
    u: P2,
    sz: &Sizes,
    w: f64,
    colour: Rgba8,
    unused: bool,
    planned: bool,
) -> (P2, P2) {
    let r = sz.node_r;
    let rl = 0.85 * r;
    let d = r + 0.45 * rl;
    let lc = add(c, scale(u, d));
    // The loop circle meets the node's circle at angles phi ± beta (seen from the loop's centre).
    let phi = (-u[1]).atan2(-u[0]);
    let beta = ((rl * rl + d * d - r * r) / (2.0 * rl * d)).clamp(-1.0, 1.0).acos();
    let (a0, a1) = (phi + beta, phi + std::f64::consts::TAU - beta);
    let (hl, hw) = sz.head(w.min(3.0 * sz.s));
    let end = a1 - (hl * 0.8 / rl);
    if planned {
        bands.arc(lc, rl, a0, a1, w + 6.0 * sz.s, ROUTE);
    }
    if unused {
        let n = 6;
        for k in (0..n).step_by(2) {
            let t0 = a0 + (end - a0) * k as f64 / n as f64;
            let t1 = a0 + (end - a0) * (k + 1) as f64 / n as f64;
            arrows.arc(lc, rl, t0, t1, w, colour);
        }
    } else {
        arrows.arc(lc, rl, a0, end, w, colour);
    }
    let tip = add(lc, scale([a1.cos(), a1.sin()], rl));
    let tangent = [-a1.sin(), a1.cos()];
    arrows.arrowhead(tip, tangent, hl, hw, colour);
    let outer = add(lc, scale(u, rl + w * 0.5 + 8.0 * sz.s));
    (outer, add(outer, scale(u, 8.0 * sz.s)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::GraphLayer;

    fn grid() -> GraphLayer {
        let pos = [[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0]];
        GraphLayer::new(&pos, &[(0, 1), (1, 0), (0, 2), (0, 0)])
    }

    fn project(p: [f64; 3]) -> Option<(P2, f64)> {
        Some(([p[0] + 50.0, p[1] + 50.0], 1.0))
    }

    #[test]
    fn arrow_width_follows_probability() {
        assert_eq!(arrow_width(Some(0.0), 1), 1.0);
        assert_eq!(arrow_width(Some(1.0), 1), 7.0);
        assert_eq!(arrow_width(Some(0.5), 2), 8.0);
        assert_eq!(arrow_width(None, 1), 2.0);
        assert!(arrow_width(Some(0.2), 1) < arrow_width(Some(0.3), 1));
    }

    #[test]
    fn probabilities_format_short() {
        assert_eq!(format_probability(0.25), ".25");
        assert_eq!(format_probability(0.999), "1");
        assert_eq!(format_probability(0.0), "0");
        assert_eq!(format_probability(0.071), ".07");
    }

    #[test]
    fn legend_reports_what_was_drawn() {
        let mut g = grid();
        let mut o = Overlay::default();
        let l = draw_graph(&mut o, &g, project, 1, false);
        assert_eq!(l, GraphLegend::default());
        assert!(!o.vertices.is_empty());

        g.set_probabilities(|i, j| if (i, j) == (2, 0) { 0.0 } else { 0.5 });
        g.current = Some(0);
        g.planned = vec![0, 1, 0, 0];
        g.set_entropies(&[0.1, 0.2, 0.3]);
        let mut o2 = Overlay::default();
        let l = draw_graph(&mut o2, &g, project, 1, true);
        assert_eq!(l, GraphLegend { probabilities: true, unused_edges: true, current: true, route: true, entropy: true });
        assert!(o2.vertices.len() > o.vertices.len());
        // Everything stays near the three nodes (no stray geometry).
        assert!(o2.vertices.iter().all(|v| v.position.iter().all(|c| (-10.0..220.0).contains(c))));
    }

    #[test]
    fn nodes_behind_the_camera_and_their_edges_are_skipped() {
        let g = grid();
        let mut o = Overlay::default();
        draw_graph(&mut o, &g, |p| (p[0] < 50.0).then(|| ([p[0], p[1]], 1.0)), 1, false);
        // Only nodes 0 and 2 are visible: no vertex near node 1 at x = 100.
        assert!(o.vertices.iter().all(|v| v.position[0] < 60.0));
    }

    #[test]
    fn two_way_arrows_sit_side_by_side_and_one_way_on_the_centre_line() {
        // A horizontal two-way pair 0 <-> 1 at y = 50 and a vertical one-way 0 -> 2 at x = 50.
        let g = GraphLayer::new(&[[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0]], &[(0, 1), (1, 0), (0, 2)]);
        let mut o = Overlay::default();
        draw_graph(&mut o, &g, project, 1, false);
        // Geometry between the nodes horizontally (x in 70..80) lies off the centre line on both sides.
        let ys: Vec<f32> = o.vertices.iter().filter(|v| (70.0..80.0).contains(&v.position[0]) && v.position[1] < 60.0).map(|v| v.position[1]).collect();
        assert!(ys.iter().any(|&y| y < 49.0) && ys.iter().any(|&y| y > 51.0));
        assert!(!ys.iter().any(|&y| (49.9..50.1).contains(&y)), "two-way shafts leave the centre line free: {ys:?}");
        // The one-way edge is symmetric about x = 50.
        let xs: Vec<f32> = o.vertices.iter().filter(|v| (100.0..110.0).contains(&v.position[1]) && v.position[0] < 60.0).map(|v| v.position[0]).collect();
        let (lo, hi) = (xs.iter().copied().fold(f32::MAX, f32::min), xs.iter().copied().fold(f32::MIN, f32::max));
        assert!(((lo + hi) * 0.5 - 50.0).abs() < 1e-3, "{lo} {hi}");
    }
}
