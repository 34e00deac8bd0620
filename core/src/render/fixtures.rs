//! Built-in scenes: the paper's 3×3 tank of I-beams (SPEC 3.1 and 3.3), for `ergoscan render
//! --scenario paper-tank`, the image tests and the benchmark, without needing the simulation.
//!
//! Geometry (SPEC 3.3 **[choice]**s): each bay holds an I-beam 1000 long along `x`, 300 high (`z`,
//! standing on `z = 0`), flanges 200 wide (`y`) and 20 thick, web 20 thick, centred on the bay;
//! 500 reference points sampled uniformly by area over its whole surface (ends included) with the
//! face normals. Bays are 1500 apart, numbered row by row: region `i` is at
//! `x = 1500 (i mod 3)`, `y = −1500 ⌊i / 3⌋` (row 0 at the back in the default view).
//! The graph's nodes float above the beams (`z = 540`, a stem down to each beam's top) so arrows
//! do not cover the points.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::scene::{GraphLayer, PointLayer, PointSize, Scene};

/// The I-beam of SPEC 3.3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IBeam {
    pub length: f64,
    pub height: f64,
    pub flange_width: f64,
    pub flange_thickness: f64,
    pub web_thickness: f64,
}

impl Default for IBeam {
    fn default() -> Self {
        Self {
            length: 1000.0,
            height: 300.0,
            flange_width: 200.0,
            flange_thickness: 20.0,
            web_thickness: 20.0,
        }
    }
}

/// An axis-aligned rectangle of the surface: a corner, two edge vectors along axes, the normal.
struct Face {
    origin: [f64; 3],
    u: [f64; 3],
    v: [f64; 3],
    normal: [f64; 3],
}

impl Face {
    fn area(&self) -> f64 {
        let n = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        n(self.u) * n(self.v)
    }
}

impl IBeam {
    /// The boundary of the beam (centred on the origin in `x`, `y`; from `z = 0` to `height`) as
    /// rectangles with outward normals.
    fn faces(&self) -> Vec<Face> {
        let (hl, h, hb, tf, hw) = (
            self.length / 2.0,
            self.height,
            self.flange_width / 2.0,
            self.flange_thickness,
            self.web_thickness / 2.0,
        );
        let lx = [self.length, 0.0, 0.0];
        let mut f = Vec::new();
        let mut long = |origin: [f64; 3], v: [f64; 3], normal: [f64; 3]| {
            f.push(Face {
                origin,
                u: lx,
                v,
                normal,
            })
        };
        // Horizontal faces.
        long([-hl, -hb, 0.0], [0.0, 2.0 * hb, 0.0], [0.0, 0.0, -1.0]); // underside
        long([-hl, -hb, h], [0.0, 2.0 * hb, 0.0], [0.0, 0.0, 1.0]); // top
        for (y0, y1) in [(-hb, -hw), (hw, hb)] {
            long([-hl, y0, tf], [0.0, y1 - y0, 0.0], [0.0, 0.0, 1.0]); // top of the bottom flange
            long([-hl, y0, h - tf], [0.0, y1 - y0, 0.0], [0.0, 0.0, -1.0]); // underside of the top flange
        }
        // Vertical faces along the beam.
        for (y, ny) in [(-hb, -1.0), (hb, 1.0)] {
            long([-hl, y, 0.0], [0.0, 0.0, tf], [0.0, ny, 0.0]); // flange edges
            long([-hl, y, h - tf], [0.0, 0.0, tf], [0.0, ny, 0.0]);
        }
        for (y, ny) in [(-hw, -1.0), (hw, 1.0)] {
            long([-hl, y, tf], [0.0, 0.0, h - 2.0 * tf], [0.0, ny, 0.0]); // web
        }
        // The two I-shaped ends, three rectangles each.
        for (x, nx) in [(-hl, -1.0), (hl, 1.0)] {
            let n = [nx, 0.0, 0.0];
            f.push(Face {
                origin: [x, -hb, 0.0],
                u: [0.0, 2.0 * hb, 0.0],
                v: [0.0, 0.0, tf],
                normal: n,
            });
            f.push(Face {
                origin: [x, -hb, h - tf],
                u: [0.0, 2.0 * hb, 0.0],
                v: [0.0, 0.0, tf],
                normal: n,
            });
            f.push(Face {
                origin: [x, -hw, tf],
                u: [0.0, 2.0 * hw, 0.0],
                v: [0.0, 0.0, h - 2.0 * tf],
                normal: n,
            });
        }
        f
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.faces().iter().map(Face::area).sum()
    }

    /// `n` points uniformly by area over the surface, centred on `centre` (`x`, `y`; the beam stands
    /// on `z = centre[2]`), with their outward normals. Same `seed`, same points.
    pub fn sample(&self, centre: [f64; 3], n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let faces = self.faces();
        let total: f64 = faces.iter().map(Face::area).sum();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut points = Vec::with_capacity(n);
        let mut normals = Vec::with_capacity(n);
        for _ in 0..n {
            let mut pick = rng.random::<f64>() * total;
            let face = faces
                .iter()
                .find(|f| {
                    pick -= f.area();
                    pick <= 0.0
                })
                .unwrap_or(&faces[faces.len() - 1]);
            let (a, b): (f64, f64) = (rng.random(), rng.random());
            let p = [0, 1, 2].map(|k| centre[k] + face.origin[k] + a * face.u[k] + b * face.v[k]);
            points.push(p);
            normals.push(face.normal);
        }
        (points, normals)
    }
}

/// Bay spacing of SPEC 3.1.
pub const BAY_SPACING: f64 = 1500.0;
/// Reference points per beam (SPEC 3.3).
pub const POINTS_PER_BEAM: usize = 500;

/// Centre of bay `i` of the 3×3 tank (on the floor).
pub fn bay_centre(i: usize) -> [f64; 3] {
    [
        BAY_SPACING * (i % 3) as f64,
        -BAY_SPACING * (i / 3) as f64,
        0.0,
    ]
}

/// The edges of the 3×3 tank grid (SPEC 3.1) as directed pairs; `directed` makes `1 -> 4` and
/// `6 -> 7` one-way. With `self_loops`, every region also has its loop.
pub fn tank_edges(directed: bool, self_loops: bool) -> Vec<(usize, usize)> {
    let undirected = [
        (0, 1),
        (1, 2),
        (3, 4),
        (4, 5),
        (6, 7),
        (7, 8),
        (0, 3),
        (3, 6),
        (1, 4),
        (4, 7),
        (2, 5),
        (5, 8),
    ];
    let mut edges = Vec::new();
    for (a, b) in undirected {
        edges.push((a, b));
        if !(directed && ((a, b) == (1, 4) || (a, b) == (6, 7))) {
            edges.push((b, a));
        }
    }
    if self_loops {
        edges.extend((0..9).map(|i| (i, i)));
    }
    edges
}

/// The reference points of the tank: nine beams of [`POINTS_PER_BEAM`] points, region by region
/// (region `i` owns points `500 i .. 500 (i + 1)`), with normals. Deterministic for a `seed`.
pub fn tank_points(seed: u64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let beam = IBeam::default();
    let mut points = Vec::with_capacity(9 * POINTS_PER_BEAM);
    let mut normals = Vec::with_capacity(9 * POINTS_PER_BEAM);
    for i in 0..9 {
        let (p, n) = beam.sample(bay_centre(i), POINTS_PER_BEAM, seed.wrapping_add(i as u64));
        points.extend(p);
        normals.extend(n);
    }
    (points, normals)
}

/// The graph layer of the tank: nodes labelled `0..9` floating above the bays (anchored on the
/// beams' tops), the grid's edges.
pub fn tank_graph(directed: bool, self_loops: bool) -> GraphLayer {
    let beam = IBeam::default();
    let positions: Vec<[f64; 3]> = (0..9)
        .map(|i| {
            let c = bay_centre(i);
            [c[0], c[1], beam.height]
        })
        .collect();
    let mut g = GraphLayer::new(&positions, &tank_edges(directed, self_loops));
    let (hl, hb) = (beam.length / 2.0, beam.flange_width / 2.0);
    g.float_above((
        [-hl, -2.0 * BAY_SPACING - hb, 0.0],
        [2.0 * BAY_SPACING + hl, hb, beam.height],
    ));
    g
}

/// Splat radius for the tank's points: 0.3 of the mean spacing of 500 points on a beam's surface
/// (about 16 units): the dots stay apart and the beam's shape shows.
pub fn tank_point_size() -> PointSize {
    PointSize::World(((IBeam::default().area() / POINTS_PER_BEAM as f64).sqrt() * 0.3) as f32)
}

/// The paper's tank at step 0: every point at the uniform prior `prior`, region entropies
/// `H(prior)`, the robot in region 0, the directed grid with self-loops (no chain yet).
pub fn paper_tank_step0(prior: f64, seed: u64) -> Scene {
    let (points, normals) = tank_points(seed);
    let n = points.len();
    let mut graph = tank_graph(true, true);
    let h = binary_entropy(prior);
    graph.set_entropies(&[h; 9]);
    graph.current = Some(0);
    Scene {
        points: vec![
            PointLayer::beliefs("reference", points, vec![prior; n], tank_point_size())
                .with_normals(normals),
        ],
        graph: Some(graph),
        title: Some("paper tank, step 0".into()),
        ..Default::default()
    }
}

/// `H(b) = −b ln b − (1 − b) ln(1 − b)` in nats (SPEC 1.5), `H(0) = H(1) = 0`.
pub fn binary_entropy(b: f64) -> f64 {
    let term = |p: f64| if p > 0.0 { -p * p.ln() } else { 0.0 };
    term(b) + term(1.0 - b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_area_is_the_closed_form() {
        // Long faces: 2·200 + 4·90 + 4·20 + 2·260 = 1360 per unit length; ends: 2·(2·200·20 + 20·260).
        assert!((IBeam::default().area() - (1360.0 * 1000.0 + 2.0 * 13200.0)).abs() < 1e-6);
    }

    #[test]
    fn samples_lie_on_the_surface_with_outward_normals() {
        let beam = IBeam::default();
        let (p, n) = beam.sample([1500.0, -3000.0, 0.0], 2000, 7);
        assert_eq!(p.len(), 2000);
        for (p, n) in p.iter().zip(&n) {
            let (x, y, z) = (p[0] - 1500.0, p[1] + 3000.0, p[2]);
            assert!(
                x.abs() <= 500.0 + 1e-9 && y.abs() <= 100.0 + 1e-9 && (0.0..=300.0).contains(&z)
            );
            // Inside the I profile (flanges or web).
            let in_flange = z <= 20.0 + 1e-9 || z >= 280.0 - 1e-9;
            assert!(in_flange || y.abs() <= 10.0 + 1e-9, "{p:?}");
            // On a face: the coordinate along the normal is at that face's plane.
            let k = n.iter().position(|c| c.abs() == 1.0).unwrap();
            let planes: &[f64] = match k {
                0 => &[-500.0, 500.0],
                1 => &[-100.0, -10.0, 10.0, 100.0],
                _ => &[0.0, 20.0, 280.0, 300.0],
            };
            let c = [x, y, z][k];
            assert!(planes.iter().any(|q| (c - q).abs() < 1e-9), "{p:?} {n:?}");
        }
        // Uniform by area: the top face (200 × 1000 of 1.3864e6) gets about 14.4 % of the points.
        let top = p.iter().filter(|q| (q[2] - 300.0).abs() < 1e-9).count() as f64 / 2000.0;
        assert!((top - 200_000.0 / 1_386_400.0).abs() < 0.025, "{top}");
    }

    #[test]
    fn sampling_is_deterministic() {
        assert_eq!(tank_points(3), tank_points(3));
        assert_ne!(tank_points(3).0, tank_points(4).0);
    }

    #[test]
    fn the_grid_has_the_specified_edges() {
        let e = tank_edges(false, false);
        assert_eq!(e.len(), 24);
        let d = tank_edges(true, true);
        assert_eq!(d.len(), 22 + 9);
        assert!(d.contains(&(1, 4)) && !d.contains(&(4, 1)));
        assert!(d.contains(&(6, 7)) && !d.contains(&(7, 6)));
        assert_eq!(bay_centre(5), [3000.0, -1500.0, 0.0]);
    }

    #[test]
    fn step0_scene_is_valid() {
        let s = paper_tank_step0(0.5, 1);
        s.validate().unwrap();
        assert_eq!(s.points[0].positions.len(), 4500);
        let g = s.graph.as_ref().unwrap();
        assert!((g.nodes[3].entropy.unwrap() - std::f64::consts::LN_2).abs() < 1e-12);
        assert_eq!(g.nodes[4].position, [1500.0, -1500.0, 540.0]);
        assert_eq!(g.nodes[4].anchor, Some([1500.0, -1500.0, 300.0]));
        assert_eq!(binary_entropy(0.0), 0.0);
        assert_eq!(binary_entropy(1.0), 0.0);
    }
}
