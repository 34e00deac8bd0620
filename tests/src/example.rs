//! The bundled example (`examples/`) and the scan simulation the detector tests share.
//!
//! The example is an I-beam (millimetres, so the SPEC defaults ε = 20, σ² = 40 apply as they are)
//! with a 60 mm cube bolted onto its top flange, scanned twice: once in the world frame (PLY) and once
//! in a sensor frame with a pose (a manifest plus a binary-compressed PCD). Everything is generated
//! from fixed seeds; `detect_example.rs` checks that the committed files are what this code writes
//! (and rewrites them with `ERGOSCAN_REGENERATE_EXAMPLES=1`).

use ergoscan_core::detector::Pose3;
use ergoscan_core::io::pcd::{PcdData, write_pcd};
use ergoscan_core::io::ply::write_cloud_ply;
use ergoscan_core::io::{Mesh, PlyEncoding, PointCloud, sample_mesh};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A straight I-beam along +x from 0 to `length`: flanges `width` wide (y), `height` tall overall
/// (z, from 0), flanges and web `thickness` thick. Closed (end caps), outward winding.
pub fn beam_mesh(width: f64, height: f64, thickness: f64, length: f64) -> Mesh {
    let (w, h, t) = (width / 2.0, height, thickness);
    let tw = thickness / 2.0;
    // The profile in (y, z), counter-clockwise seen from +x.
    let profile = [
        (-w, 0.0),
        (w, 0.0),
        (w, t),
        (tw, t),
        (tw, h - t),
        (w, h - t),
        (w, h),
        (-w, h),
        (-w, h - t),
        (-tw, h - t),
        (-tw, t),
        (-w, t),
    ];
    let m = profile.len() as u32;
    let mut vertices = Vec::new();
    for x in [0.0, length] {
        for &(y, z) in &profile {
            vertices.push([x, y, z]);
        }
    }
    let mut triangles = Vec::new();
    for i in 0..m {
        let j = (i + 1) % m;
        // (i at x=0, j at x=0, j at x=L) and (i at 0, j at L, i at L): outward for a CCW profile.
        triangles.push([i, j, j + m]);
        triangles.push([i, j + m, i + m]);
    }
    // End caps: three rectangles of the profile (bottom flange, web, top flange), CCW in (y, z).
    let rects = [[0u32, 1, 2, 11], [10, 3, 4, 9], [8, 5, 6, 7]];
    for r in rects {
        // x = length faces +x: CCW as is.
        triangles.push([r[0] + m, r[1] + m, r[2] + m]);
        triangles.push([r[0] + m, r[2] + m, r[3] + m]);
        // x = 0 faces −x: reversed.
        triangles.push([r[0], r[2], r[1]]);
        triangles.push([r[0], r[3], r[2]]);
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// An axis-aligned box as a closed mesh, `min`..`max`, outward winding; `open_bottom` leaves out the
/// face at `z = min[2]` (the face a box standing on a surface hides).
pub fn box_mesh(min: [f64; 3], max: [f64; 3], open_bottom: bool) -> Mesh {
    let mut vertices = Vec::new();
    for k in 0..8 {
        vertices.push([
            if k & 1 == 0 { min[0] } else { max[0] },
            if k & 2 == 0 { min[1] } else { max[1] },
            if k & 4 == 0 { min[2] } else { max[2] },
        ]);
    }
    // Faces as quads with outward CCW order.
    let mut quads = vec![
        [4, 5, 7, 6], // +z
        [1, 3, 7, 5], // +x
        [0, 4, 6, 2], // −x
        [2, 6, 7, 3], // +y
        [0, 1, 5, 4], // −y
    ];
    if !open_bottom {
        quads.push([0, 2, 3, 1]); // −z
    }
    let mut triangles = Vec::new();
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// Points sampled uniformly by area on `mesh` (density `per_area` points per squared unit), with
/// isotropic Gaussian noise of standard deviation `sigma`, kept where `keep` says so.
pub fn simulate_surface(
    mesh: &Mesh,
    per_area: f64,
    sigma: f64,
    seed: u64,
    keep: impl Fn(&[f64; 3]) -> bool,
) -> Vec<[f64; 3]> {
    let n = (mesh.area() * per_area).round().max(1.0) as usize;
    let (model, _) = sample_mesh(mesh, n, seed, "simulated").expect("a mesh with area");
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let noise = Normal::new(0.0, sigma).expect("sigma >= 0");
    model
        .points
        .into_iter()
        .filter(|p| keep(p))
        .map(|p| {
            [
                p[0] + noise.sample(&mut rng),
                p[1] + noise.sample(&mut rng),
                p[2] + noise.sample(&mut rng),
            ]
        })
        .collect()
}

/// The bundled example's geometry, in millimetres.
pub mod beam {
    /// Flange width, overall height, thickness, length.
    pub const WIDTH: f64 = 200.0;
    pub const HEIGHT: f64 = 300.0;
    pub const THICKNESS: f64 = 15.0;
    pub const LENGTH: f64 = 2000.0;
    /// The foreign object: a 60 mm cube on the top flange, centred at x = 1000, y = 0.
    pub const CUBE_MIN: [f64; 3] = [970.0, -30.0, HEIGHT];
    pub const CUBE_MAX: [f64; 3] = [1030.0, 30.0, HEIGHT + 60.0];
    /// Scan noise variance per axis (mm²): SPEC 3.3's `diag(40, 40, 40)`.
    pub const VARIANCE: f64 = 40.0;
    /// Reference points the demo samples.
    pub const REFERENCE_POINTS: usize = 10_000;
    /// Scan density, points per mm².
    pub const SCAN_DENSITY: f64 = 1.0 / 50.0;
}

/// Whether `p` lies inside the cube's footprint on the flange (the hidden surface under the cube).
fn under_cube(p: &[f64; 3]) -> bool {
    use beam::*;
    p[0] >= CUBE_MIN[0]
        && p[0] <= CUBE_MAX[0]
        && p[1] >= CUBE_MIN[1]
        && p[1] <= CUBE_MAX[1]
        && (p[2] - HEIGHT).abs() < 1e-9
}

/// The sensor pose of the second example scan, `(quaternion [w, x, y, z], translation)`: 30° about
/// z, then 0.2 rad about x, at (1500, −800, 600) mm.
pub fn second_scan_pose() -> ([f64; 4], [f64; 3]) {
    let (sz, cz) = 15f64.to_radians().sin_cos();
    let (sx, cx) = 0.1f64.sin_cos();
    // q = q_z ⊗ q_x
    (
        [cz * cx, cz * sx, sz * sx, sz * cx],
        [1500.0, -800.0, 600.0],
    )
}

/// The files of `examples/`, as (path relative to the repository root, bytes).
pub fn bundled_example() -> Vec<(&'static str, Vec<u8>)> {
    use beam::*;
    let beam_m = beam_mesh(WIDTH, HEIGHT, THICKNESS, LENGTH);
    let cube = box_mesh(CUBE_MIN, CUBE_MAX, true);
    let sigma = VARIANCE.sqrt();
    // Scan 1, world frame: x in [0, 1200], the beam (less the hidden face under the cube) and the cube.
    let mut s1 = simulate_surface(&beam_m, SCAN_DENSITY, sigma, 11, |p| {
        p[0] <= 1200.0 && !under_cube(p)
    });
    s1.extend(simulate_surface(&cube, SCAN_DENSITY, sigma, 12, |_| true));
    // Scan 2, sensor frame: x in [900, 2000].
    let mut s2 = simulate_surface(&beam_m, SCAN_DENSITY, sigma, 21, |p| {
        p[0] >= 900.0 && !under_cube(p)
    });
    s2.extend(simulate_surface(&cube, SCAN_DENSITY, sigma, 22, |_| true));
    let (q, t) = second_scan_pose();
    let r = Pose3::from_quaternion(q, t)
        .expect("unit quaternion")
        .rotation();
    // p_sensor = Rᵀ (p_world − t)
    let s2_sensor: Vec<[f64; 3]> = s2
        .iter()
        .map(|p| {
            let d = [p[0] - t[0], p[1] - t[1], p[2] - t[2]];
            [0, 1, 2].map(|j| r[0][j] * d[0] + r[1][j] * d[1] + r[2][j] * d[2])
        })
        .collect();
    let manifest = format!(
        r#"{{
  "format": "ergoscan-scan",
  "version": 1,
  "points": "beam-scan-2.pcd",
  "frame": "sensor",
  "pose": {{
    "type": "se3",
    "translation": {:?},
    "quaternion": {:?},
    "perturbation": "right"
  }},
  "pose_covariance": [
    [1.0, 0, 0, 0, 0, 0],
    [0, 1.0, 0, 0, 0, 0],
    [0, 0, 1.0, 0, 0, 0],
    [0, 0, 0, 1e-6, 0, 0],
    [0, 0, 0, 0, 1e-6, 0],
    [0, 0, 0, 0, 0, 1e-6]
  ],
  "point_covariance": [[40.0, 0, 0], [0, 40.0, 0], [0, 0, 40.0]]
}}
"#,
        t, q
    );
    let regions = r#"{
  "format": "ergoscan-regions",
  "version": 1,
  "regions": [
    { "name": "bay 1 (x 0-500 mm)", "box": { "min": [0, -100, 0], "max": [500, 100, 300] } },
    { "name": "bay 2 (x 500-1000 mm)", "box": { "min": [500, -100, 0], "max": [1000, 100, 300] } },
    { "name": "bay 3 (x 1000-1500 mm)", "box": { "min": [1000, -100, 0], "max": [1500, 100, 300] } },
    { "name": "bay 4 (x 1500-2000 mm)", "box": { "min": [1500, -100, 0], "max": [2000, 100, 300] } }
  ]
}
"#;
    let cloud = |points: Vec<[f64; 3]>| PointCloud {
        points,
        normals: None,
        covariances: None,
    };
    vec![
        (
            "examples/beam.stl",
            ergoscan_core::io::stl::write_binary_stl(
                &beam_m,
                "ergoscan example I-beam, millimetres",
            ),
        ),
        (
            "examples/beam-scan-1.ply",
            write_cloud_ply(&cloud(s1), PlyEncoding::BinaryLittleEndian, true),
        ),
        (
            "examples/beam-scan-2.pcd",
            write_pcd(&cloud(s2_sensor), PcdData::BinaryCompressed, true),
        ),
        ("examples/beam-scan-2.json", manifest.into_bytes()),
        ("examples/beam-regions.json", regions.as_bytes().to_vec()),
    ]
}
