//! Simple solids for simulated structures: the paper's I-beam and boxes (the anomaly cube and placed
//! objects), as planar rectangles with outward normals, sampled uniformly by area.
//!
//! Hand-rolled on purpose: every face here is an exact rectangle, so sampling one is two uniform numbers
//! (no triangulation, no mesh). Real CAD models go through `io` (mesh readers and the area-uniform mesh
//! sampler) instead.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// A planar rectangle `origin + s u + t v`, `s, t ∈ [0, 1]`, with its outward unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub origin: [f64; 3],
    pub u: [f64; 3],
    pub v: [f64; 3],
    pub normal: [f64; 3],
}

impl Rect {
    /// The area `|u × v|`.
    pub fn area(&self) -> f64 {
        norm(cross(self.u, self.v))
    }

    /// The point at `(s, t)`.
    pub fn at(&self, s: f64, t: f64) -> [f64; 3] {
        [
            self.origin[0] + s * self.u[0] + t * self.v[0],
            self.origin[1] + s * self.u[1] + t * self.v[1],
            self.origin[2] + s * self.u[2] + t * self.v[2],
        ]
    }
}

/// The paper's I-beam (SPEC 3.3 **[choice]**): length along x, height along z, flanges across y.
/// Units are the scenario's (the paper's are unitless; read them as millimetres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IBeam {
    #[serde(default = "IBeam::default_length")]
    pub length: f64,
    #[serde(default = "IBeam::default_height")]
    pub height: f64,
    #[serde(default = "IBeam::default_flange_width")]
    pub flange_width: f64,
    #[serde(default = "IBeam::default_thickness")]
    pub flange_thickness: f64,
    #[serde(default = "IBeam::default_thickness")]
    pub web_thickness: f64,
}

impl Default for IBeam {
    fn default() -> Self {
        Self {
            length: Self::default_length(),
            height: Self::default_height(),
            flange_width: Self::default_flange_width(),
            flange_thickness: Self::default_thickness(),
            web_thickness: Self::default_thickness(),
        }
    }
}

impl IBeam {
    fn default_length() -> f64 {
        1000.0
    }
    fn default_height() -> f64 {
        300.0
    }
    fn default_flange_width() -> f64 {
        200.0
    }
    fn default_thickness() -> f64 {
        20.0
    }

    /// Checks that the dimensions describe a real I-beam; returns the offending field and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let fields = [
            ("length", self.length),
            ("height", self.height),
            ("flange_width", self.flange_width),
            ("flange_thickness", self.flange_thickness),
            ("web_thickness", self.web_thickness),
        ];
        for (name, value) in fields {
            if !(value.is_finite() && value > 0.0) {
                return Err((name, format!("must be a positive number, got {value}")));
            }
        }
        if 2.0 * self.flange_thickness >= self.height {
            return Err((
                "flange_thickness",
                format!(
                    "two flanges ({}) must be thinner than the height {}",
                    2.0 * self.flange_thickness,
                    self.height
                ),
            ));
        }
        if self.web_thickness >= self.flange_width {
            return Err((
                "web_thickness",
                format!(
                    "the web ({}) must be thinner than the flange width {}",
                    self.web_thickness, self.flange_width
                ),
            ));
        }
        Ok(())
    }

    /// The exposed surface of the solid I-beam whose bottom face is centred on `base` (the bay centre
    /// at floor level): 18 rectangles with outward normals, z from `base.z` to `base.z + height`.
    pub fn faces(&self, base: [f64; 3]) -> Vec<Rect> {
        let (l, h, b) = (self.length, self.height, self.flange_width);
        let (tf, tw) = (self.flange_thickness, self.web_thickness);
        let x0 = base[0] - l / 2.0;
        let (yc, z0) = (base[1], base[2]);
        let mut out = Vec::with_capacity(18);
        // A flange occupying z in [za, za + tf]; `outer` is the face away from the web (+1 top, -1 bottom).
        let mut flange = |za: f64, outer: f64| {
            let zo = if outer > 0.0 { za + tf } else { za };
            let zi = if outer > 0.0 { za } else { za + tf };
            // outer face, full width
            out.push(rect_xy(x0, yc - b / 2.0, zo, l, b, outer));
            // inner face, two strips either side of the web
            out.push(rect_xy(x0, yc - b / 2.0, zi, l, (b - tw) / 2.0, -outer));
            out.push(rect_xy(x0, yc + tw / 2.0, zi, l, (b - tw) / 2.0, -outer));
            // long sides (normals ±y)
            out.push(rect_xz(x0, yc - b / 2.0, za, l, tf, -1.0));
            out.push(rect_xz(x0, yc + b / 2.0, za, l, tf, 1.0));
            // ends (normals ±x)
            out.push(rect_yz(x0, yc - b / 2.0, za, b, tf, -1.0));
            out.push(rect_yz(x0 + l, yc - b / 2.0, za, b, tf, 1.0));
        };
        flange(z0, -1.0);
        flange(z0 + h - tf, 1.0);
        let (zw, hw) = (z0 + tf, h - 2.0 * tf);
        out.push(rect_xz(x0, yc - tw / 2.0, zw, l, hw, -1.0));
        out.push(rect_xz(x0, yc + tw / 2.0, zw, l, hw, 1.0));
        out.push(rect_yz(x0, yc - tw / 2.0, zw, tw, hw, -1.0));
        out.push(rect_yz(x0 + l, yc - tw / 2.0, zw, tw, hw, 1.0));
        out
    }

    /// The z of the top face of a beam based at `base`.
    pub fn top(&self, base: [f64; 3]) -> f64 {
        base[2] + self.height
    }
}

/// An axis-aligned box given by its centre and size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    pub centre: [f64; 3],
    pub size: [f64; 3],
}

impl BoxShape {
    /// The faces of the box with outward normals; `skip_bottom` leaves out the face at the lowest z
    /// (the box rests on something there, so no sensor sees it).
    pub fn faces(&self, skip_bottom: bool) -> Vec<Rect> {
        let [sx, sy, sz] = self.size;
        let (x0, y0, z0) = (
            self.centre[0] - sx / 2.0,
            self.centre[1] - sy / 2.0,
            self.centre[2] - sz / 2.0,
        );
        let mut out = vec![
            rect_xy(x0, y0, z0 + sz, sx, sy, 1.0),
            rect_xz(x0, y0, z0, sx, sz, -1.0),
            rect_xz(x0, y0 + sy, z0, sx, sz, 1.0),
            rect_yz(x0, y0, z0, sy, sz, -1.0),
            rect_yz(x0 + sx, y0, z0, sy, sz, 1.0),
        ];
        if !skip_bottom {
            out.push(rect_xy(x0, y0, z0, sx, sy, -1.0));
        }
        out
    }

    /// Whether `p` lies inside the box (boundary included).
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|i| (p[i] - self.centre[i]).abs() <= self.size[i] / 2.0)
    }
}

/// Draws `count` points uniformly by area over `faces` (each point on one face, with that face's
/// normal). Returns `(points, normals)`. The draw is a pure function of the RNG state.
pub fn sample_faces(
    faces: &[Rect],
    count: usize,
    rng: &mut impl Rng,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut cdf = Vec::with_capacity(faces.len());
    let mut total = 0.0;
    for f in faces {
        total += f.area();
        cdf.push(total);
    }
    let mut points = Vec::with_capacity(count);
    let mut normals = Vec::with_capacity(count);
    if faces.is_empty() || total <= 0.0 {
        return (points, normals);
    }
    for _ in 0..count {
        let r = rng.random::<f64>() * total;
        let i = cdf.partition_point(|&c| c <= r).min(faces.len() - 1);
        let (s, t) = (rng.random::<f64>(), rng.random::<f64>());
        points.push(faces[i].at(s, t));
        normals.push(faces[i].normal);
    }
    (points, normals)
}

fn rect_xy(x: f64, y: f64, z: f64, dx: f64, dy: f64, nz: f64) -> Rect {
    Rect {
        origin: [x, y, z],
        u: [dx, 0.0, 0.0],
        v: [0.0, dy, 0.0],
        normal: [0.0, 0.0, nz],
    }
}

fn rect_xz(x: f64, y: f64, z: f64, dx: f64, dz: f64, ny: f64) -> Rect {
    Rect {
        origin: [x, y, z],
        u: [dx, 0.0, 0.0],
        v: [0.0, 0.0, dz],
        normal: [0.0, ny, 0.0],
    }
}

fn rect_yz(x: f64, y: f64, z: f64, dy: f64, dz: f64, nx: f64) -> Rect {
    Rect {
        origin: [x, y, z],
        u: [0.0, dy, 0.0],
        v: [0.0, 0.0, dz],
        normal: [nx, 0.0, 0.0],
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn total_area(faces: &[Rect]) -> f64 {
        faces.iter().map(Rect::area).sum()
    }

    #[test]
    fn ibeam_surface_area_is_the_closed_form() {
        let beam = IBeam::default();
        // Each flange: outer 1000x200, inner 2 x 1000x90, sides 2 x 1000x20, ends 2 x 200x20.
        let flange = 200_000.0 + 180_000.0 + 40_000.0 + 8_000.0;
        // Web: sides 2 x 1000x260, ends 2 x 20x260.
        let web = 520_000.0 + 10_400.0;
        let faces = beam.faces([0.0, 0.0, 0.0]);
        assert_eq!(faces.len(), 18);
        assert!((total_area(&faces) - (2.0 * flange + web)).abs() < 1e-6);
    }

    #[test]
    fn ibeam_normals_point_outward() {
        // For a convex-by-parts solid, each face's centre moved a little along its normal must leave
        // the solid (the union of three boxes).
        let beam = IBeam::default();
        let parts = [
            BoxShape {
                centre: [0.0, 0.0, 10.0],
                size: [1000.0, 200.0, 20.0],
            },
            BoxShape {
                centre: [0.0, 0.0, 290.0],
                size: [1000.0, 200.0, 20.0],
            },
            BoxShape {
                centre: [0.0, 0.0, 150.0],
                size: [1000.0, 20.0, 260.0],
            },
        ];
        for f in beam.faces([0.0, 0.0, 0.0]) {
            let c = f.at(0.5, 0.5);
            let out = [c[0] + f.normal[0], c[1] + f.normal[1], c[2] + f.normal[2]];
            let inn = [c[0] - f.normal[0], c[1] - f.normal[1], c[2] - f.normal[2]];
            assert!(
                !parts.iter().any(|p| p.contains(out)),
                "face {f:?}: outside is inside"
            );
            assert!(
                parts.iter().any(|p| p.contains(inn)),
                "face {f:?}: inside is outside"
            );
        }
    }

    #[test]
    fn samples_lie_on_their_faces_and_follow_area() {
        let cube = BoxShape {
            centre: [0.0, 0.0, 50.0],
            size: [100.0, 100.0, 100.0],
        };
        let faces = cube.faces(true);
        assert_eq!(faces.len(), 5);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (points, normals) = sample_faces(&faces, 20_000, &mut rng);
        let mut top = 0;
        for (p, n) in points.iter().zip(&normals) {
            assert!(cube.contains(*p));
            // on the face its normal names
            let axis = (0..3).find(|&i| n[i] != 0.0).unwrap();
            let expected = cube.centre[axis] + n[axis] * cube.size[axis] / 2.0;
            assert!((p[axis] - expected).abs() < 1e-9);
            if n[2] > 0.0 {
                top += 1;
            }
        }
        // 5 equal faces: the top holds 1/5 of the points (binomial sd ~ 57).
        assert!((top as f64 - 4000.0).abs() < 300.0, "top {top}");
    }

    #[test]
    fn bad_beam_dimensions_are_named() {
        let beam = IBeam {
            flange_thickness: 150.0,
            ..IBeam::default()
        };
        assert_eq!(beam.check().unwrap_err().0, "flange_thickness");
        let beam = IBeam {
            length: -1.0,
            ..IBeam::default()
        };
        assert_eq!(beam.check().unwrap_err().0, "length");
    }
}
