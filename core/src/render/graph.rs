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
//! - Self-loop: a small loop in the widest free angle between the node's edges, with an arrowhead,
//!   its width following `P[i][i]`.
//! - The robot's region: a magenta ring. The planned sequence: a magenta band under each planned
//!   move and a magenta badge with the step numbers (`1`, `2,5` when a move repeats).
//! - Dense graphs (1,000+ regions, issue 14): a node's disc is at most 0.4 of the screen distance to
//!   its nearest graph neighbour (9 px at most, 1.5 px at least), so discs never pile up; edges
//!   between shrunken nodes get thinner and fade (gone below a quarter of the full size), and labels
//!   and self-loops are drawn only on full-size nodes: near the camera the graph reads as in the small
//!   case, far away it thins to a faint mesh of dots. A graph whose nodes are all at full size is
//!   drawn exactly as before.

use std::collections::BTreeMap;

use super::colormap::{Rgba8, entropy_tint, luminance};
use super::labels::{LabelRequest, Rect, place};
use super::overlay::{Overlay, P2, add, length, normalise, perp, scale, sub};
use super::scene::{GraphEdge, GraphLayer};
use crate::math;

pub const EDGE: Rgba8 = [45, 45, 45, 255];
pub const EDGE_UNUSED: Rgba8 = [125, 125, 125, 255];
pub const ROUTE: Rgba8 = [214, 39, 140, 255];
pub const NODE_OUTLINE: Rgba8 = [45, 45, 45, 255];
pub const NODE_NO_ENTROPY: Rgba8 = [228, 228, 228, 255];
pub const STEM: Rgba8 = [110, 110, 110, 200];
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
    Sizes {
        s: s as f64,
        node_r: 0.0,
    }
    .width(p)
}

/// Tessellates the graph. `project` maps a node position to pixels (`None` when behind the camera)
/// and gives its depth, so farther nodes are painted first. The edge labels keep off the boxes of
/// `keep_clear` (the title, the legend panel) as well as off the nodes and each other where they
/// can ([`super::labels`]).
pub fn draw_graph(
    out: &mut Overlay,
    graph: &GraphLayer,
    project: impl Fn([f64; 3]) -> Option<(P2, f64)>,
    ui_scale: u32,
    edge_labels: bool,
    keep_clear: &[Rect],
) -> GraphLegend {
    let layout = Layout::new(graph, &project, ui_scale);
    let s = layout.sz.s;
    let mut legend = GraphLegend {
        current: graph.current.is_some(),
        route: !layout.steps.is_empty(),
        entropy: graph.nodes.iter().any(|n| n.entropy.is_some()),
        ..Default::default()
    };
    layout.draw_stems(out, &project);
    let mut edges = EdgeLayers::default();
    let mut seen = std::collections::BTreeSet::new();
    for e in &graph.edges {
        if seen.insert((e.from, e.to)) {
            layout.draw_edge(e, edge_labels, &mut edges, &mut legend);
        }
    }
    out.vertices.extend(edges.bands.vertices);
    out.vertices.extend(edges.arrows.vertices);
    layout.draw_nodes(out);
    layout.draw_labels(out, &edges.labels, keep_clear);
    for (p, text) in edges.badges {
        out.label(p, &text, ui_scale, WHITE, ROUTE, 2.0 * s);
    }
    if let Some((c, _)) = graph.robot.and_then(&project) {
        // The robot between regions: the ring of the current node, on its own.
        let r_full = layout.sz.node_r;
        out.disc(c, 0.6 * r_full + 4.5 * s, ROUTE);
        out.disc(c, 0.6 * r_full, WHITE);
    }
    legend
}

/// One drawing's view of the graph: where each node is on screen, its disc's radius, and the
/// planned moves.
struct Layout<'a> {
    graph: &'a GraphLayer,
    sz: Sizes,
    ui_scale: u32,
    screen: Vec<Option<(P2, f64)>>,
    touching: Vec<Vec<usize>>,
    radius: Vec<f64>,
    directed: std::collections::HashSet<(usize, usize)>,
    /// Of the visible nodes on screen (self-loops turn away from it when nothing else decides).
    centroid: P2,
    /// Planned moves: (from, to) -> step numbers (1-based).
    steps: BTreeMap<(usize, usize), Vec<usize>>,
}

/// The edges' geometry, kept apart until the nodes are drawn: the route bands go under the arrows,
/// and the step badges over everything.
#[derive(Default)]
struct EdgeLayers {
    arrows: Overlay,
    bands: Overlay,
    badges: Vec<(P2, String)>,
    /// The probabilities to write, placed once every edge and node is known.
    labels: Vec<LabelRequest>,
}

impl<'a> Layout<'a> {
    fn new(
        graph: &'a GraphLayer,
        project: &impl Fn([f64; 3]) -> Option<(P2, f64)>,
        ui_scale: u32,
    ) -> Self {
        let sz = Sizes {
            s: ui_scale as f64,
            node_r: 9.0 * ui_scale as f64,
        };
        let screen: Vec<Option<(P2, f64)>> =
            graph.nodes.iter().map(|n| project(n.position)).collect();
        let touching = touching_lists(graph);
        let radius = (0..graph.nodes.len())
            .map(|i| node_radius(&screen, &touching[i], i, &sz))
            .collect();
        let directed = graph.edges.iter().map(|e| (e.from, e.to)).collect();
        let visible: Vec<P2> = screen.iter().flatten().map(|(p, _)| *p).collect();
        let centroid = if visible.is_empty() {
            [0.0, 0.0]
        } else {
            scale(
                visible.iter().fold([0.0, 0.0], |acc, p| add(acc, *p)),
                1.0 / visible.len() as f64,
            )
        };
        let mut steps: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
        for (k, w) in graph.planned.windows(2).enumerate() {
            steps.entry((w[0], w[1])).or_default().push(k + 1);
        }
        Layout {
            graph,
            sz,
            ui_scale,
            screen,
            touching,
            radius,
            directed,
            centroid,
            steps,
        }
    }

    /// Stems from floating nodes down to their structure.
    fn draw_stems(&self, out: &mut Overlay, project: &impl Fn([f64; 3]) -> Option<(P2, f64)>) {
        let s = self.sz.s;
        for (i, node) in self.graph.nodes.iter().enumerate() {
            if let (Some(anchor), Some((c, _))) = (node.anchor, self.screen[i])
                && let Some((a, _)) = project(anchor)
            {
                out.segment(c, a, s, STEM);
                out.disc(a, 2.0 * s, STEM);
            }
        }
    }

    /// One edge (the first of its kind): a self-loop or an arrow, with its route band, badge and
    /// label; nothing where its ends are off screen, too small or overlapping.
    fn draw_edge(
        &self,
        e: &GraphEdge,
        edge_labels: bool,
        layers: &mut EdgeLayers,
        legend: &mut GraphLegend,
    ) {
        let (Some((pa, _)), Some((pb, _))) = (self.screen[e.from], self.screen[e.to]) else {
            return;
        };
        let sz = &self.sz;
        // How far the ends shrank (1: full size): thinner, fainter edges between small nodes.
        let shrink = self.radius[e.from].min(self.radius[e.to]) / sz.node_r;
        let fade = ((shrink - 0.25) / 0.5).clamp(0.0, 1.0);
        if fade <= 0.0 {
            return;
        }
        legend.probabilities |= e.probability.is_some();
        let unused = e.probability.is_some_and(|p| p <= 0.0);
        legend.unused_edges |= unused;
        let style = EdgeStyle {
            width: sz.width(e.probability) * shrink.max(0.3),
            colour: {
                let mut c = if unused { EDGE_UNUSED } else { EDGE };
                c[3] = (c[3] as f64 * fade).round() as u8;
                c
            },
            unused,
            planned: self.steps.get(&(e.from, e.to)),
            label: (edge_labels && shrink >= 1.0)
                .then(|| e.probability.map(format_probability))
                .flatten(),
        };
        if e.from == e.to {
            if shrink >= 1.0 {
                // (no room for a loop on a shrunken node)
                self.draw_self_loop(e.from, pa, &style, layers);
            }
        } else {
            self.draw_arrow(e, pa, pb, &style, layers);
        }
    }

    fn draw_self_loop(&self, node: usize, at: P2, style: &EdgeStyle, layers: &mut EdgeLayers) {
        let u = loop_direction_with(&self.touching[node], &self.screen, node, self.centroid);
        let (mid, label_at) = self_loop(
            &mut layers.arrows,
            &mut layers.bands,
            at,
            u,
            &self.sz,
            style.width,
            style.colour,
            style.unused,
            style.planned.is_some(),
        );
        if let Some(st) = style.planned {
            layers.badges.push((mid, join(st)));
        }
        if let Some(l) = &style.label {
            // beyond the loop, else turned a little either way about the node, else farther out
            let (r, s) = (length(sub(label_at, at)), self.sz.s);
            let around = |turn: f64, by: f64| {
                let a = math::atan2(u[1], u[0]) + turn;
                add(at, scale([math::cos(a), math::sin(a)], r + by))
            };
            let candidates = vec![
                label_at,
                around(0.6, 0.0),
                around(-0.6, 0.0),
                around(1.2, 0.0),
                around(-1.2, 0.0),
                around(0.0, 10.0 * s),
            ];
            layers
                .labels
                .push(label_request(l, self.ui_scale, candidates));
        }
    }

    /// An arrow from disc to disc: on the centre line when one-way, beside its twin when two-way.
    fn draw_arrow(
        &self,
        e: &GraphEdge,
        pa: P2,
        pb: P2,
        style: &EdgeStyle,
        layers: &mut EdgeLayers,
    ) {
        let (s, w) = (self.sz.s, style.width);
        let two_way = self.directed.contains(&(e.to, e.from));
        let d = sub(pb, pa);
        if length(d) < self.radius[e.from] + self.radius[e.to] + 4.0 * s {
            return; // the nodes overlap on screen: no room for an arrow
        }
        let dir = normalise(d);
        let n = perp(dir);
        let offset = if two_way { w * 0.5 + 1.5 * s } else { 0.0 };
        let start = add(
            add(pa, scale(dir, self.radius[e.from] + 2.0 * s)),
            scale(n, offset),
        );
        let tip = add(
            sub(pb, scale(dir, self.radius[e.to] + 2.0 * s)),
            scale(n, offset),
        );
        let (hl, hw) = self.sz.head(w);
        let shaft_end = sub(tip, scale(dir, hl * 0.9));
        if style.planned.is_some() {
            layers.bands.segment(start, tip, w + 6.0 * s, ROUTE);
        }
        if length(sub(shaft_end, start)) > 0.0 && length(sub(tip, start)) > hl {
            if style.unused {
                layers
                    .arrows
                    .dashed_segment(start, shaft_end, w, 4.0 * s, 3.0 * s, style.colour);
            } else {
                layers.arrows.segment(start, shaft_end, w, style.colour);
            }
        }
        layers.arrows.arrowhead(tip, dir, hl, hw, style.colour);
        let mid = scale(add(start, tip), 0.5);
        if let Some(st) = style.planned {
            layers
                .badges
                .push((add(mid, scale(n, -(offset + w * 0.5 + 7.0 * s))), join(st)));
        }
        if let Some(l) = &style.label {
            // Beside the middle of the arrow (a two-way arrow's on its own outer side), else
            // nearer either end; a one-way arrow's also on its other side, a two-way one's
            // farther out.
            let side = if two_way { 1.0 } else { -1.0 };
            let (tw, th) = Overlay::text_size(l, self.ui_scale);
            let away =
                offset + w * 0.5 + 4.0 * s + (tw * 0.5 * n[0].abs()).max(3.5 * s * n[1].abs());
            let at = |t: f64, side: f64, away: f64| {
                add(add(start, scale(sub(tip, start), t)), scale(n, side * away))
            };
            let other = if two_way {
                (side, away + th + 4.0 * s)
            } else {
                (-side, away)
            };
            let mut candidates = Vec::with_capacity(6);
            for (side, away) in [(side, away), other] {
                for t in [0.5, 0.32, 0.68] {
                    candidates.push(at(t, side, away));
                }
            }
            layers
                .labels
                .push(label_request(l, self.ui_scale, candidates));
        }
    }

    /// The edge labels, each where it covers no node, no box of `keep_clear` and no label before
    /// it if one of its places allows (on top of the nodes, under the route's step badges).
    fn draw_labels(&self, out: &mut Overlay, labels: &[LabelRequest], keep_clear: &[Rect]) {
        if labels.is_empty() {
            return;
        }
        let s = self.sz.s;
        let mut clear: Vec<Rect> = keep_clear.to_vec();
        for (i, at) in self.screen.iter().enumerate() {
            if let Some((c, _)) = at {
                let r = self.radius[i] + 1.5 * s;
                clear.push([c[0] - r, c[1] - r, 2.0 * r, 2.0 * r]);
            }
        }
        for (req, at) in labels.iter().zip(place(labels, &clear)) {
            if let Some(c) = at {
                text_on_box(out, c, &req.text, self.ui_scale);
            }
        }
    }

    /// The nodes, far to near: discs tinted by entropy, the current one ringed, labels on the
    /// full-size ones (inside the disc where they fit, below it where not).
    fn draw_nodes(&self, out: &mut Overlay) {
        let (s, ui_scale) = (self.sz.s, self.ui_scale);
        let graph = self.graph;
        let screen = &self.screen;
        let mut order: Vec<usize> = (0..graph.nodes.len())
            .filter(|&i| screen[i].is_some())
            .collect();
        order.sort_by(|&a, &b| {
            let (da, db) = (
                screen[a].map(|x| x.1).unwrap_or(0.0),
                screen[b].map(|x| x.1).unwrap_or(0.0),
            );
            db.total_cmp(&da).then(a.cmp(&b))
        });
        for i in order {
            let Some((c, _)) = screen[i] else { continue };
            let r = self.radius[i];
            let node = &graph.nodes[i];
            let fill = node
                .entropy
                .map(|h| entropy_tint(h, graph.entropy_max))
                .unwrap_or(NODE_NO_ENTROPY);
            if graph.current == Some(i) && graph.robot.is_none() {
                out.disc(c, r + 4.5 * s, ROUTE);
            }
            out.disc(c, r, NODE_OUTLINE);
            out.disc(c, (r - 1.5 * s).max(0.5 * r), fill);
            if r < self.sz.node_r {
                continue; // labels only on full-size nodes
            }
            let ink = if luminance(fill) > 0.5 { BLACK } else { WHITE };
            let (tw, _) = Overlay::text_size(&node.label, ui_scale);
            if tw <= 2.0 * r - 4.0 * s {
                out.text_centred(c, &node.label, ui_scale, ink);
            } else {
                out.label(
                    add(c, [0.0, r + 9.0 * s]),
                    &node.label,
                    ui_scale,
                    BLACK,
                    [255, 255, 255, 220],
                    2.0 * s,
                );
            }
        }
    }
}

/// How one edge is drawn.
struct EdgeStyle<'a> {
    width: f64,
    colour: Rgba8,
    unused: bool,
    /// The step numbers of the route's moves along it.
    planned: Option<&'a Vec<usize>>,
    label: Option<String>,
}

/// Per node, the other end of every edge at it (self-loops left out), in edge order.
fn touching_lists(graph: &GraphLayer) -> Vec<Vec<usize>> {
    let mut lists = vec![Vec::new(); graph.nodes.len()];
    for e in graph.edges.iter().filter(|e| e.from != e.to) {
        if e.from < lists.len() && e.to < lists.len() {
            lists[e.from].push(e.to);
            lists[e.to].push(e.from);
        }
    }
    lists
}

/// Node `i`'s disc radius: the full size, or 0.4 of the screen distance to its nearest graph
/// neighbour when that is less (at least 1.5 px times the UI scale).
fn node_radius(screen: &[Option<(P2, f64)>], others: &[usize], i: usize, sz: &Sizes) -> f64 {
    let Some((c, _)) = screen[i] else {
        return sz.node_r;
    };
    let nearest = others
        .iter()
        .filter_map(|&o| screen[o])
        .map(|(p, _)| length(sub(p, c)))
        .fold(f64::INFINITY, f64::min);
    (0.4 * nearest).min(sz.node_r).max(1.5 * sz.s)
}

/// Where node `i`'s self-loop goes: the middle of the widest angle between its edges on screen
/// (so the loop sits in free space), or away from the graph's centre when it has no edges.
#[cfg(test)]
fn loop_direction(graph: &GraphLayer, screen: &[Option<(P2, f64)>], i: usize, centroid: P2) -> P2 {
    loop_direction_with(&touching_lists(graph)[i], screen, i, centroid)
}

/// [`loop_direction`] from the list of node `i`'s edges' other ends.
fn loop_direction_with(
    others: &[usize],
    screen: &[Option<(P2, f64)>],
    i: usize,
    centroid: P2,
) -> P2 {
    let Some((c, _)) = screen[i] else {
        return [0.0, -1.0];
    };
    let mut angles: Vec<f64> = others
        .iter()
        .filter_map(|&o| screen[o])
        .map(|(p, _)| sub(p, c))
        .filter(|d| length(*d) > 1e-6)
        .map(|d| math::atan2(d[1], d[0]))
        .collect();
    if angles.is_empty() {
        let outward = sub(c, centroid);
        return if length(outward) > 1e-6 {
            normalise(outward)
        } else {
            [0.0, -1.0]
        };
    }
    angles.sort_by(f64::total_cmp);
    let tau = std::f64::consts::TAU;
    let mut best = (
        angles[0] + tau - angles[angles.len() - 1],
        angles[angles.len() - 1],
    );
    for w in angles.windows(2) {
        if w[1] - w[0] > best.0 + 1e-9 {
            best = (w[1] - w[0], w[0]);
        }
    }
    let mid = best.1 + best.0 * 0.5;
    [math::cos(mid), math::sin(mid)]
}

fn join(steps: &[usize]) -> String {
    steps
        .iter()
        .map(|k| k.to_string())
        .collect::<Vec<_>>()
        .join(",")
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

/// A label of `text` in a [`text_on_box`], to be placed at one of `candidates`.
fn label_request(text: &str, ui_scale: u32, candidates: Vec<P2>) -> LabelRequest {
    let (tw, th) = Overlay::text_size(text, ui_scale);
    let pad = 2.0 * ui_scale as f64;
    LabelRequest {
        text: text.to_string(),
        size: (tw + pad, th + pad),
        candidates,
    }
}

fn text_on_box(out: &mut Overlay, c: P2, text: &str, ui_scale: u32) {
    out.label(
        c,
        text,
        ui_scale,
        BLACK,
        [255, 255, 255, 210],
        ui_scale as f64,
    );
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
    let phi = math::atan2(-u[1], -u[0]);
    let beta = math::acos(((rl * rl + d * d - r * r) / (2.0 * rl * d)).clamp(-1.0, 1.0));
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
    let tip = add(lc, scale([math::cos(a1), math::sin(a1)], rl));
    let tangent = [-math::sin(a1), math::cos(a1)];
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

    /// Whether any triangle covers `p`.
    fn covered(o: &Overlay, p: P2) -> bool {
        o.vertices.chunks(3).any(|t| {
            let [a, b, c] =
                [t[0].position, t[1].position, t[2].position].map(|v| [v[0] as f64, v[1] as f64]);
            let side = |u: P2, v: P2| (v[0] - u[0]) * (p[1] - u[1]) - (v[1] - u[1]) * (p[0] - u[0]);
            let (d1, d2, d3) = (side(a, b), side(b, c), side(c, a));
            !((d1 < 0.0 || d2 < 0.0 || d3 < 0.0) && (d1 > 0.0 || d2 > 0.0 || d3 > 0.0))
        })
    }

    fn project(p: [f64; 3]) -> Option<(P2, f64)> {
        Some(([p[0] + 50.0, p[1] + 50.0], 1.0))
    }

    #[test]
    fn self_loops_go_where_there_are_no_edges() {
        // Node 0 at the centre with edges to the right, left and below: the loop goes up.
        let pos = [
            [50.0, 50.0, 0.0],
            [100.0, 50.0, 0.0],
            [0.0, 50.0, 0.0],
            [50.0, 100.0, 0.0],
        ];
        let g = GraphLayer::new(&pos, &[(0, 1), (2, 0), (0, 3), (0, 0)]);
        let screen: Vec<_> = g.nodes.iter().map(|n| project(n.position)).collect();
        let u = loop_direction(&g, &screen, 0, [0.0, 0.0]);
        assert!((u[0]).abs() < 1e-9 && (u[1] + 1.0).abs() < 1e-9, "{u:?}");
        // A corner with edges right and down: the loop points up-left, between them the long way.
        let u = loop_direction(&g, &screen, 2, [0.0, 0.0]);
        assert!(u[0] < -0.99, "{u:?}"); // only one edge (to the right): straight opposite
        // No edges at all: away from the centre.
        let lone = GraphLayer::new(&[[0.0; 3], [10.0, 0.0, 0.0]], &[]);
        let screen: Vec<_> = lone.nodes.iter().map(|n| project(n.position)).collect();
        let u = loop_direction(&lone, &screen, 1, [55.0, 50.0]);
        assert!(u[0] > 0.99, "{u:?}");
    }

    #[test]
    fn dense_graphs_shrink_their_nodes_and_drop_labels_and_far_edges() {
        // A row of nodes 10 px apart (a far-away part of a big graph): discs of 4 px, no labels, no
        // self-loops; a pair 100 px apart keeps the full 9 px disc and its label.
        let mut pos: Vec<[f64; 3]> = (0..5).map(|k| [10.0 * k as f64, 0.0, 0.0]).collect();
        pos.push([0.0, 120.0, 0.0]);
        pos.push([100.0, 120.0, 0.0]);
        let mut edges: Vec<(usize, usize)> =
            (0..4).flat_map(|k| [(k, k + 1), (k + 1, k)]).collect();
        edges.extend([(5, 6), (6, 5), (1, 1), (5, 5)]);
        let g = GraphLayer::new(&pos, &edges);
        let mut o = Overlay::default();
        draw_graph(&mut o, &g, project, 1, false, &[]);
        // Far row: nothing beyond 4 px around node 2 (at 70, 50), except towards its neighbours.
        assert!(covered(&o, [70.0, 50.0]));
        assert!(!covered(&o, [70.0, 55.5]) && !covered(&o, [70.0, 44.5]));
        // The near pair: full discs (9 px) and arrows between them.
        assert!(covered(&o, [50.0, 178.0]));
        assert!(covered(&o, [100.0, 167.5]) || covered(&o, [100.0, 172.5]));
        let sz = Sizes {
            s: 1.0,
            node_r: 9.0,
        };
        let screen: Vec<_> = g.nodes.iter().map(|n| project(n.position)).collect();
        let touching = touching_lists(&g);
        assert_eq!(node_radius(&screen, &touching[2], 2, &sz), 4.0);
        assert_eq!(node_radius(&screen, &touching[5], 5, &sz), 9.0);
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
        let l = draw_graph(&mut o, &g, project, 1, false, &[]);
        assert_eq!(l, GraphLegend::default());
        assert!(!o.vertices.is_empty());

        g.set_probabilities(|i, j| if (i, j) == (2, 0) { 0.0 } else { 0.5 });
        g.current = Some(0);
        g.planned = vec![0, 1, 0, 0];
        g.set_entropies(&[0.1, 0.2, 0.3]);
        let mut o2 = Overlay::default();
        let l = draw_graph(&mut o2, &g, project, 1, true, &[]);
        assert_eq!(
            l,
            GraphLegend {
                probabilities: true,
                unused_edges: true,
                current: true,
                route: true,
                entropy: true
            }
        );
        assert!(o2.vertices.len() > o.vertices.len());
        // Everything stays near the three nodes (no stray geometry).
        assert!(
            o2.vertices
                .iter()
                .all(|v| v.position.iter().all(|c| (-10.0..220.0).contains(c)))
        );
    }

    /// The colour of the last triangle covering `p` (what is painted on top there).
    fn colour_at(o: &Overlay, p: P2) -> Option<[u8; 4]> {
        let mut one = Overlay::default();
        o.vertices.chunks(3).rev().find_map(|t| {
            one.vertices = t.to_vec();
            covered(&one, p).then_some(t[0].colour)
        })
    }

    #[test]
    fn a_robot_between_regions_is_a_ring_of_its_own_and_the_node_loses_its_ring() {
        let mut g = GraphLayer::new(&[[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]], &[(0, 1), (1, 0)]);
        g.current = Some(0);
        let ring_at = |o: &Overlay, c: P2| colour_at(o, [c[0] + 9.0 + 2.0, c[1]]);
        let mut at_node = Overlay::default();
        draw_graph(&mut at_node, &g, project, 1, false, &[]);
        assert_eq!(ring_at(&at_node, [50.0, 50.0]), Some(ROUTE));
        // A third of the way along the edge.
        g.robot = Some([100.0 / 3.0, 0.0, 0.0]);
        let mut moving = Overlay::default();
        draw_graph(&mut moving, &g, project, 1, false, &[]);
        assert_ne!(ring_at(&moving, [50.0, 50.0]), Some(ROUTE));
        let c = [50.0 + 100.0 / 3.0, 50.0];
        assert_eq!(colour_at(&moving, c), Some(WHITE));
        assert_eq!(
            colour_at(&moving, [c[0] + 0.6 * 9.0 + 2.0, c[1]]),
            Some(ROUTE)
        );
    }

    #[test]
    fn nodes_behind_the_camera_and_their_edges_are_skipped() {
        let g = grid();
        let mut o = Overlay::default();
        draw_graph(
            &mut o,
            &g,
            |p| (p[0] < 50.0).then(|| ([p[0], p[1]], 1.0)),
            1,
            false,
            &[],
        );
        // Only nodes 0 and 2 are visible: no vertex near node 1 at x = 100.
        assert!(o.vertices.iter().all(|v| v.position[0] < 60.0));
    }

    #[test]
    fn two_way_arrows_sit_side_by_side_and_one_way_on_the_centre_line() {
        // A horizontal two-way pair 0 <-> 1 at y = 50 and a vertical one-way 0 -> 2 at x = 50.
        let g = GraphLayer::new(
            &[[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0]],
            &[(0, 1), (1, 0), (0, 2)],
        );
        let mut o = Overlay::default();
        draw_graph(&mut o, &g, project, 1, false, &[]);
        // Midway between 0 and 1 (x = 100): the centre line is free, both sides are covered.
        assert!(
            !covered(&o, [100.0, 50.0]),
            "two-way shafts leave the centre line free"
        );
        assert!(covered(&o, [100.0, 47.5]) && covered(&o, [100.0, 52.5]));
        // The one-way edge 0 -> 2 runs down the centre line x = 50 (2 px wide).
        assert!(covered(&o, [50.0, 100.0]));
        assert!(!covered(&o, [52.0, 100.0]) && !covered(&o, [48.0, 100.0]));
    }
}
