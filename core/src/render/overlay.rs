//! 2-D overlay geometry: coloured triangles in pixel coordinates (origin top left, `y` down).
//!
//! The graph, the legend and all text are tessellated here on the CPU (they are a few thousand
//! triangles) and drawn after the points with one simple pipeline, with alpha blending and no depth
//! test: the graph is an annotation and is never hidden by the cloud. Drawing order is painting
//! order. With multisampling the edges of these triangles are antialiased.

use super::colormap::Rgba8;
use super::font;
use crate::math;

/// One overlay vertex (12 bytes): a position in pixels and an sRGB colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OverlayVertex {
    pub position: [f32; 2],
    pub colour: Rgba8,
}

/// A list of triangles, three vertices each.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    pub vertices: Vec<OverlayVertex>,
}

pub type P2 = [f64; 2];

pub fn add(a: P2, b: P2) -> P2 {
    [a[0] + b[0], a[1] + b[1]]
}
pub fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}
pub fn scale(a: P2, s: f64) -> P2 {
    [a[0] * s, a[1] * s]
}
pub fn length(a: P2) -> f64 {
    math::hypot(a[0], a[1])
}
/// `a` turned a quarter turn (to the left of travel on screen, where `y` is down).
pub fn perp(a: P2) -> P2 {
    [a[1], -a[0]]
}
pub fn normalise(a: P2) -> P2 {
    let l = length(a);
    if l > 0.0 {
        scale(a, 1.0 / l)
    } else {
        [1.0, 0.0]
    }
}

impl Overlay {
    pub fn triangle(&mut self, a: P2, b: P2, c: P2, colour: Rgba8) {
        for p in [a, b, c] {
            self.vertices.push(OverlayVertex {
                position: [p[0] as f32, p[1] as f32],
                colour,
            });
        }
    }

    /// A quadrilateral `a b c d` (in order around it).
    pub fn quad(&mut self, a: P2, b: P2, c: P2, d: P2, colour: Rgba8) {
        self.triangle(a, b, c, colour);
        self.triangle(a, c, d, colour);
    }

    /// An axis-aligned rectangle.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, colour: Rgba8) {
        self.quad([x, y], [x + w, y], [x + w, y + h], [x, y + h], colour);
    }

    /// A straight stroke of `width` pixels from `a` to `b` (butt ends).
    pub fn segment(&mut self, a: P2, b: P2, width: f64, colour: Rgba8) {
        let n = scale(perp(normalise(sub(b, a))), width * 0.5);
        self.quad(add(a, n), add(b, n), sub(b, n), sub(a, n), colour);
    }

    /// A dashed stroke: dashes of `dash` pixels with gaps of `gap`, starting with a dash at `a`.
    pub fn dashed_segment(&mut self, a: P2, b: P2, width: f64, dash: f64, gap: f64, colour: Rgba8) {
        let len = length(sub(b, a));
        let dir = normalise(sub(b, a));
        let mut s = 0.0;
        while s < len {
            let e = (s + dash).min(len);
            self.segment(add(a, scale(dir, s)), add(a, scale(dir, e)), width, colour);
            s = e + gap;
        }
    }

    /// A filled disc, with enough sides to look round at its size.
    pub fn disc(&mut self, c: P2, r: f64, colour: Rgba8) {
        let n = sides(r);
        for k in 0..n {
            let (a0, a1) = (angle(k, n), angle(k + 1, n));
            self.triangle(
                c,
                add(c, [r * math::cos(a0), r * math::sin(a0)]),
                add(c, [r * math::cos(a1), r * math::sin(a1)]),
                colour,
            );
        }
    }

    /// A ring between radii `r0 < r1`.
    pub fn ring(&mut self, c: P2, r0: f64, r1: f64, colour: Rgba8) {
        self.arc(
            c,
            (r0 + r1) * 0.5,
            0.0,
            std::f64::consts::TAU,
            r1 - r0,
            colour,
        );
    }

    /// A stroke of `width` along the circle of radius `r` around `c`, from angle `a0` to `a1`
    /// (radians, screen orientation: increasing angles turn clockwise on screen).
    pub fn arc(&mut self, c: P2, r: f64, a0: f64, a1: f64, width: f64, colour: Rgba8) {
        let n =
            ((sides(r) as f64 * (a1 - a0).abs() / std::f64::consts::TAU).ceil() as usize).max(2);
        let (ri, ro) = (r - width * 0.5, r + width * 0.5);
        for k in 0..n {
            let t0 = a0 + (a1 - a0) * k as f64 / n as f64;
            let t1 = a0 + (a1 - a0) * (k + 1) as f64 / n as f64;
            let u0 = [math::cos(t0), math::sin(t0)];
            let u1 = [math::cos(t1), math::sin(t1)];
            self.quad(
                add(c, scale(u0, ri)),
                add(c, scale(u0, ro)),
                add(c, scale(u1, ro)),
                add(c, scale(u1, ri)),
                colour,
            );
        }
    }

    /// An arrowhead with its tip at `tip`, pointing along `dir`.
    pub fn arrowhead(&mut self, tip: P2, dir: P2, length: f64, half_width: f64, colour: Rgba8) {
        let d = normalise(dir);
        let base = sub(tip, scale(d, length));
        let n = scale(perp(d), half_width);
        self.triangle(tip, add(base, n), sub(base, n), colour);
    }

    /// `text` with the top left of its first glyph cell at (`x`, `y`), rounded to whole pixels, each
    /// font pixel `scale` × `scale` image pixels.
    pub fn text(&mut self, x: f64, y: f64, text: &str, scale: u32, colour: Rgba8) {
        let (x, y, s) = (x.round(), y.round(), scale as f64);
        font::for_each_pixel(text, |px, py| {
            self.rect(x + px as f64 * s, y + py as f64 * s, s, s, colour);
        });
    }

    /// Width and height (cap height) of `text` at `scale`, in pixels.
    pub fn text_size(text: &str, scale: u32) -> (f64, f64) {
        (
            (font::text_width(text) * scale) as f64,
            (font::CAP_HEIGHT * scale) as f64,
        )
    }

    /// `text` centred (its capital letters) on `c`.
    pub fn text_centred(&mut self, c: P2, text: &str, scale: u32, colour: Rgba8) {
        let (w, h) = Self::text_size(text, scale);
        self.text(c[0] - w * 0.5, c[1] - h * 0.5, text, scale, colour);
    }

    /// `text` on a rounded-off box of `fill` with `pad` pixels around it, centred on `c`.
    pub fn label(&mut self, c: P2, text: &str, scale: u32, colour: Rgba8, fill: Rgba8, pad: f64) {
        let (w, h) = Self::text_size(text, scale);
        let (x, y) = ((c[0] - w * 0.5).round(), (c[1] - h * 0.5).round());
        self.rect(x - pad, y - pad, w + 2.0 * pad, h + 2.0 * pad, fill);
        self.text(x, y, text, scale, colour);
    }
}

fn sides(r: f64) -> usize {
    ((r * 2.0).ceil() as usize).clamp(12, 64)
}

fn angle(k: usize, n: usize) -> f64 {
    std::f64::consts::TAU * k as f64 / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed area of every triangle, summed (positive either way round: we take absolute values).
    fn area(o: &Overlay) -> f64 {
        o.vertices
            .chunks(3)
            .map(|t| {
                let [a, b, c] = [t[0].position, t[1].position, t[2].position]
                    .map(|p| [p[0] as f64, p[1] as f64]);
                ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs() * 0.5
            })
            .sum()
    }

    #[test]
    fn shapes_have_the_areas_they_should() {
        let mut o = Overlay::default();
        o.rect(1.0, 2.0, 10.0, 4.0, [0; 4]);
        assert!((area(&o) - 40.0).abs() < 1e-6);

        let mut o = Overlay::default();
        o.segment([0.0, 0.0], [30.0, 40.0], 2.0, [0; 4]);
        assert!((area(&o) - 100.0).abs() < 1e-4);

        let mut o = Overlay::default();
        o.disc([5.0, 5.0], 20.0, [0; 4]);
        let a = area(&o);
        assert!(
            a < std::f64::consts::PI * 400.0 && a > 0.99 * std::f64::consts::PI * 400.0,
            "{a}"
        );

        let mut o = Overlay::default();
        o.ring([0.0, 0.0], 9.0, 11.0, [0; 4]);
        let a = area(&o);
        let exact = std::f64::consts::PI * (121.0 - 81.0);
        assert!((a - exact).abs() < 0.02 * exact, "{a} vs {exact}");

        let mut o = Overlay::default();
        o.arrowhead([10.0, 0.0], [1.0, 0.0], 6.0, 3.0, [0; 4]);
        assert!((area(&o) - 18.0).abs() < 1e-6);
        assert!(o.vertices.iter().all(|v| v.position[0] <= 10.0));
    }

    #[test]
    fn dashes_cover_about_the_dash_fraction() {
        let mut o = Overlay::default();
        o.dashed_segment([0.0, 0.0], [100.0, 0.0], 1.0, 4.0, 6.0, [0; 4]);
        assert!((area(&o) - 40.0).abs() < 1e-6);
    }

    #[test]
    fn text_is_one_square_per_lit_pixel_on_whole_pixels() {
        let mut o = Overlay::default();
        o.text(10.4, 20.6, "1", 2, [0; 4]);
        assert_eq!(o.vertices.len(), 10 * 6);
        assert!((area(&o) - 40.0).abs() < 1e-6);
        assert!(
            o.vertices
                .iter()
                .all(|v| v.position[0].fract() == 0.0 && v.position[1].fract() == 0.0)
        );
        assert_eq!(
            o.vertices
                .iter()
                .map(|v| v.position[1])
                .fold(f32::MAX, f32::min),
            21.0
        );
    }
}
