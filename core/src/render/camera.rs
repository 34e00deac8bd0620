//! The camera: a look-at perspective camera, framed from the scene's bounds unless told otherwise.
//!
//! Conventions: the camera looks from `eye` at `target`; `up` (default `+z`) is the world's up.
//! In camera space `x` points right, `y` up and `z` is the distance in front of the eye. The
//! projection maps depth to `[0, 1]` (wgpu/WebGPU clip space). Screen positions are pixels of the
//! whole image with the origin at the top left and `y` down.
//!
//! Default framing: the target is the centre of the bounds, the eye looks down at it from the front
//! left (a 3/4 view: from `-x`, `-y`, `+z` for `up = +z`; the sim's and the sequencer's grids put
//! row `r` at `y = +1500 r`, so row 0 is in front, columns run left to right and later rows recede;
//! a scene much longer in `y` than in `x` is seen from the `+x` side instead, its long axis across
//! the picture), at the smallest distance that keeps all eight corners of the
//! bounds inside the picture with a margin, and the view is shifted so that they sit in its middle.

use nalgebra::{Matrix4, Vector3};

use super::error::RenderError;
use super::scene::CameraSpec;
use crate::math;

/// The default vertical field of view, degrees.
pub const DEFAULT_FOV_Y_DEG: f64 = 40.0;
/// The default viewing direction (from the target towards the eye) in the frame (`x'`, `y'`, up)
/// where `x'`, `y'` are the horizontal axes closest to `x`, `y`: from the front left and above.
pub const DEFAULT_DIRECTION: [f64; 3] = [-0.3, -1.0, 1.05];
/// Fraction of the half-width and half-height of the picture the framed bounds may fill.
pub const FRAME_FILL: f64 = 0.94;

/// A resolved camera: every part known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    pub up: [f64; 3],
    pub fov_y_deg: f64,
}

/// A camera looking at a rectangle of the image: projects points to pixels, for the GPU and for the
/// overlay drawn on the CPU.
#[derive(Clone, Debug)]
pub struct View {
    pub camera: Camera,
    /// The part of the image the scene is drawn in: x, y, width, height in pixels.
    pub viewport: [f64; 4],
    right: Vector3<f64>,
    up: Vector3<f64>,
    forward: Vector3<f64>,
    eye: Vector3<f64>,
    near: f64,
    far: f64,
    focal_y: f64,
    aspect: f64,
}

fn v(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn a(v: Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Right, up, forward for a camera looking along `forward` with world up `up`.
fn basis(forward: Vector3<f64>, up: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let f = forward.normalize();
    let mut right = f.cross(&up);
    if right.norm() < 1e-9 * up.norm().max(1.0) {
        // Looking straight along `up`: any horizontal right will do.
        let other = if f.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        right = f.cross(&other);
    }
    let right = right.normalize();
    (right, right.cross(&f), f)
}

/// A structure whose horizontal extent along `y'` is this many times that along `x'` is seen from
/// the side (from `+x'`) instead of the front, so its long axis runs across the picture.
pub const LONG_AXIS_RATIO: f64 = 1.5;

/// The default direction from target to eye, expressed in world coordinates, for a scene within
/// `lo..hi`: [`DEFAULT_DIRECTION`], turned a quarter about `up` when the scene is long in `y'`.
fn default_direction(up: Vector3<f64>, lo: Vector3<f64>, hi: Vector3<f64>) -> Vector3<f64> {
    let up = up.normalize();
    // Horizontal axes: `x` and `y` projected onto the plane normal to `up` (or `z` when `up` ~ x).
    let project = |w: Vector3<f64>| w - up * w.dot(&up);
    let mut ex = project(Vector3::x());
    if ex.norm() < 0.3 {
        ex = project(Vector3::z());
    }
    let ex = ex.normalize();
    let ey = up.cross(&ex);
    let d = hi - lo;
    // The bounds' extent along a unit axis: the sum of the box's edges projected on it.
    let extent =
        |e: Vector3<f64>| d.x.abs() * e.x.abs() + d.y.abs() * e.y.abs() + d.z.abs() * e.z.abs();
    let [dx, dy, dz] = DEFAULT_DIRECTION;
    let (dx, dy) = if extent(ey) > LONG_AXIS_RATIO * extent(ex) {
        (-dy, dx)
    } else {
        (dx, dy)
    };
    (ex * dx + ey * dy + up * dz).normalize()
}

impl View {
    /// Resolves `spec` against the scene's bounds for a viewport `[x, y, w, h]` (pixels).
    pub fn new(
        spec: &CameraSpec,
        bounds: Option<([f64; 3], [f64; 3])>,
        viewport: [f64; 4],
    ) -> Result<Self, RenderError> {
        Self::with_margin(spec, bounds, viewport, 0.0)
    }

    /// Like [`View::new`], keeping the framed bounds a further `margin` pixels from every edge
    /// (room for what is drawn around the points: the graph's discs, loops and badges).
    pub fn with_margin(
        spec: &CameraSpec,
        bounds: Option<([f64; 3], [f64; 3])>,
        viewport: [f64; 4],
        margin: f64,
    ) -> Result<Self, RenderError> {
        let fov_y_deg = spec.fov_y_deg.unwrap_or(DEFAULT_FOV_Y_DEG);
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(RenderError::Camera(format!(
                "field of view {fov_y_deg}° is not in (0, 180)"
            )));
        }
        let up = v(spec.up.unwrap_or([0.0, 0.0, 1.0]));
        if up.norm() == 0.0 || !up.iter().all(|c| c.is_finite()) {
            return Err(RenderError::Camera(
                "up vector is zero or not finite".into(),
            ));
        }
        let up = up.normalize();
        let (lo, hi) = bounds.unwrap_or(([-1.0; 3], [1.0; 3]));
        let (lo, hi) = (v(lo), v(hi));
        let centre = (lo + hi) * 0.5;
        let corners: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                Vector3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let aspect = (viewport[2] / viewport[3]).max(1e-6);
        let tan_y = math::tan(fov_y_deg.to_radians() * 0.5);
        let tan_x = tan_y * aspect;
        let fill_x = (FRAME_FILL - 2.0 * margin / viewport[2].max(1.0)).max(0.3);
        let fill_y = (FRAME_FILL - 2.0 * margin / viewport[3].max(1.0)).max(0.3);

        let (eye, target) = match (spec.eye.map(v), spec.target.map(v)) {
            (Some(eye), Some(target)) => (eye, target),
            (Some(eye), None) => {
                let target = if (eye - centre).norm() > 0.0 {
                    centre
                } else {
                    centre + default_direction(up, lo, hi) * -1.0
                };
                (eye, target)
            }
            (None, target) => {
                let dir = default_direction(up, lo, hi);
                let (right, cam_up, forward) = basis(-dir, up);
                let mut target = target.unwrap_or(centre);
                let recentre = spec.target.is_none();
                let mut dist = 0.0;
                for pass in 0..3 {
                    // Smallest distance along `dir` that keeps every corner inside the picture.
                    dist = corners
                        .iter()
                        .map(|c| {
                            let d = c - target;
                            let (x, y, z) = (d.dot(&right), d.dot(&cam_up), d.dot(&forward));
                            (x.abs() / (tan_x * fill_x) - z).max(y.abs() / (tan_y * fill_y) - z)
                        })
                        .fold(0.0_f64, f64::max);
                    let extent = (hi - lo).norm().max(1e-9);
                    dist = dist.max(extent * 1e-3);
                    if !recentre || pass == 2 {
                        break;
                    }
                    // Shift the target sideways so the projected corners are centred.
                    let eye = target + dir * dist;
                    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                    for c in &corners {
                        let d = c - eye;
                        let z = d.dot(&forward).max(1e-9);
                        let (x, y) = (d.dot(&right) / z / tan_x, d.dot(&cam_up) / z / tan_y);
                        x0 = x0.min(x);
                        x1 = x1.max(x);
                        y0 = y0.min(y);
                        y1 = y1.max(y);
                    }
                    let depth = (centre - eye).dot(&forward).max(1e-9);
                    target += right * ((x0 + x1) * 0.5 * tan_x * depth)
                        + cam_up * ((y0 + y1) * 0.5 * tan_y * depth);
                }
                (target + dir * dist, target)
            }
        };
        if (eye - target).norm() == 0.0 {
            return Err(RenderError::Camera(format!(
                "eye and target are the same point {:?}",
                a(eye)
            )));
        }
        let (right, cam_up, forward) = basis(target - eye, up);
        // Near and far planes from the depths of the bounds' corners.
        let depths: Vec<f64> = corners.iter().map(|c| (c - eye).dot(&forward)).collect();
        let max_depth = depths.iter().copied().fold(f64::MIN, f64::max);
        let min_depth = depths.iter().copied().fold(f64::MAX, f64::min);
        let extent = (hi - lo).norm().max((eye - target).norm()).max(1e-6);
        let far = (max_depth * 1.05).max(extent * 1e-2);
        let near = (min_depth * 0.9).max(far * 1e-4);
        Ok(Self {
            camera: Camera {
                eye: a(eye),
                target: a(target),
                up: a(up),
                fov_y_deg,
            },
            viewport,
            right,
            up: cam_up,
            forward,
            eye,
            near,
            far,
            focal_y: 1.0 / tan_y,
            aspect,
        })
    }

    /// `p` in camera space: right, up, distance in front of the eye.
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let d = v(p) - self.eye;
        [d.dot(&self.right), d.dot(&self.up), d.dot(&self.forward)]
    }

    /// The near clipping distance.
    pub fn near(&self) -> f64 {
        self.near
    }

    /// The far clipping distance.
    pub fn far(&self) -> f64 {
        self.far
    }

    /// A camera-space point (in front of the near plane) to pixels of the image.
    pub fn camera_to_pixel(&self, c: [f64; 3]) -> [f64; 2] {
        let z = c[2].max(self.near * 1e-3);
        let nx = c[0] * self.focal_y / self.aspect / z;
        let ny = c[1] * self.focal_y / z;
        let [vx, vy, vw, vh] = self.viewport;
        [vx + (nx + 1.0) * 0.5 * vw, vy + (1.0 - ny) * 0.5 * vh]
    }

    /// A world point to pixels, `None` when it is behind the near plane.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let c = self.to_camera(p);
        (c[2] >= self.near).then(|| self.camera_to_pixel(c))
    }

    /// Pixels per scene unit at distance `depth` in front of the eye.
    pub fn pixels_per_unit(&self, depth: f64) -> f64 {
        self.focal_y * 0.5 * self.viewport[3] / depth.max(self.near)
    }

    /// The world-to-clip matrix, column-major `f32` for the GPU.
    pub fn view_proj(&self) -> [[f32; 4]; 4] {
        self.view_proj_from([0.0; 3])
    }

    /// The clip matrix for positions given relative to `origin` (computed in `f64`, so points far
    /// from zero keep their precision once the GPU gets them as `f32` offsets).
    pub fn view_proj_from(&self, origin: [f64; 3]) -> [[f32; 4]; 4] {
        let (r, u, f, e) = (self.right, self.up, self.forward, self.eye - v(origin));
        let view = Matrix4::new(
            r.x,
            r.y,
            r.z,
            -r.dot(&e), //
            u.x,
            u.y,
            u.z,
            -u.dot(&e), //
            f.x,
            f.y,
            f.z,
            -f.dot(&e), //
            0.0,
            0.0,
            0.0,
            1.0,
        );
        let (n, fa) = (self.near, self.far);
        let proj = Matrix4::new(
            self.focal_y / self.aspect,
            0.0,
            0.0,
            0.0, //
            0.0,
            self.focal_y,
            0.0,
            0.0, //
            0.0,
            0.0,
            fa / (fa - n),
            -n * fa / (fa - n), //
            0.0,
            0.0,
            1.0,
            0.0,
        );
        let m = proj * view;
        let mut out = [[0.0f32; 4]; 4];
        for (c, col) in out.iter_mut().enumerate() {
            for (r, x) in col.iter_mut().enumerate() {
                *x = m[(r, c)] as f32;
            }
        }
        out
    }

    /// `focal_y` = 1 / tan(fov_y / 2): the projection's vertical scale.
    pub fn focal_y(&self) -> f64 {
        self.focal_y
    }

    /// The direction towards the light used for shading: from above, the left and behind the
    /// camera (fixed to the camera, so every view is lit the same way).
    pub fn light_direction(&self) -> [f64; 3] {
        a((self.up * 0.75 - self.right * 0.35 - self.forward * 0.55).normalize())
    }

    /// The eye position.
    pub fn eye(&self) -> [f64; 3] {
        a(self.eye)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const VP: [f64; 4] = [0.0, 0.0, 400.0, 300.0];

    fn clip(view: &View, p: [f64; 3]) -> [f64; 4] {
        let m = view.view_proj();
        let mut out = [0.0; 4];
        for (r, o) in out.iter_mut().enumerate() {
            *o = (0..4)
                .map(|c| m[c][r] as f64 * [p[0], p[1], p[2], 1.0][c])
                .sum();
        }
        out
    }

    #[test]
    fn a_scene_long_in_y_is_seen_from_the_side_with_its_length_across() {
        let spec = CameraSpec::default();
        // The tank grid (about square): from the front (-y), +x to the right.
        let square = View::new(
            &spec,
            Some(([-500.0, -100.0, 0.0], [3500.0, 3100.0, 540.0])),
            VP,
        )
        .unwrap();
        assert!(square.camera.eye[1] < -100.0);
        let (a, b) = (
            square.project([0.0, 1500.0, 0.0]).unwrap(),
            square.project([3000.0, 1500.0, 0.0]).unwrap(),
        );
        assert!(b[0] > a[0] + 100.0, "{a:?} {b:?}");
        // Three times longer in y than in x: from +x, +y to the right.
        let long = View::new(&spec, Some(([0.0, 0.0, 0.0], [1.8, 5.4, 5.4])), VP).unwrap();
        assert!(long.camera.eye[0] > 1.8, "{:?}", long.camera);
        let (a, b) = (
            long.project([0.9, 0.0, 2.7]).unwrap(),
            long.project([0.9, 5.4, 2.7]).unwrap(),
        );
        assert!(b[0] > a[0] + 100.0, "{a:?} {b:?}");
    }

    #[test]
    fn explicit_camera_projects_target_to_the_centre() {
        let spec = CameraSpec {
            eye: Some([0.0, -10.0, 0.0]),
            target: Some([0.0; 3]),
            fov_y_deg: Some(90.0),
            up: None,
        };
        let view = View::new(&spec, Some(([-1.0; 3], [1.0; 3])), VP).unwrap();
        assert_eq!(view.project([0.0; 3]), Some([200.0, 150.0]));
        // fov 90°: at distance 10, a point 10 up is at the top edge; +x is to the right.
        let top = view.project([0.0, 0.0, 10.0]).unwrap();
        assert_relative_eq!(top[1], 0.0, epsilon = 1e-9);
        let right = view.project([1.0, 0.0, 0.0]).unwrap();
        assert!(right[0] > 200.0);
        assert!(view.project([0.0, -20.0, 0.0]).is_none(), "behind the eye");
        assert_relative_eq!(view.pixels_per_unit(10.0), 15.0, epsilon = 1e-9);
    }

    #[test]
    fn gpu_matrix_agrees_with_cpu_projection_and_depth_range() {
        let spec = CameraSpec {
            eye: Some([3.0, -8.0, 5.0]),
            target: Some([0.5, 0.2, 0.1]),
            ..Default::default()
        };
        let view = View::new(&spec, Some(([-1.0; 3], [1.0; 3])), VP).unwrap();
        for p in [
            [0.0, 0.0, 0.0],
            [1.0, -1.0, 1.0],
            [-1.0, 1.0, -1.0],
            [0.3, 0.9, -0.2],
        ] {
            let c = clip(&view, p);
            let (nx, ny, nz) = (c[0] / c[3], c[1] / c[3], c[2] / c[3]);
            let px = [(nx + 1.0) * 0.5 * VP[2], (1.0 - ny) * 0.5 * VP[3]];
            let cpu = view.project(p).unwrap();
            assert_relative_eq!(px[0], cpu[0], epsilon = 1e-3);
            assert_relative_eq!(px[1], cpu[1], epsilon = 1e-3);
            assert!((0.0..=1.0).contains(&nz), "depth {nz} of {p:?}");
        }
    }

    #[test]
    fn framing_keeps_every_corner_inside_and_fills_the_picture() {
        let bounds = ([0.0, -3000.0, 0.0], [3000.0, 0.0, 300.0]);
        for vp in [VP, [0.0, 0.0, 300.0, 400.0], [50.0, 10.0, 1000.0, 200.0]] {
            let view = View::new(&CameraSpec::default(), Some(bounds), vp).unwrap();
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for k in 0..8 {
                let p = [
                    if k & 1 == 0 { bounds.0[0] } else { bounds.1[0] },
                    if k & 2 == 0 { bounds.0[1] } else { bounds.1[1] },
                    if k & 4 == 0 { bounds.0[2] } else { bounds.1[2] },
                ];
                let [x, y] = view.project(p).unwrap();
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
            let [vx, vy, vw, vh] = vp;
            assert!(
                x0 >= vx && x1 <= vx + vw && y0 >= vy && y1 <= vy + vh,
                "{vp:?}: {x0} {x1} {y0} {y1}"
            );
            // One direction is filled to FRAME_FILL (within a pixel or so), and the box is centred.
            let fill = ((x1 - x0) / vw).max((y1 - y0) / vh);
            assert!(fill > FRAME_FILL - 0.02, "{vp:?}: fill {fill}");
            assert_relative_eq!((x0 + x1) * 0.5, vx + vw * 0.5, epsilon = 0.02 * vw);
            assert_relative_eq!((y0 + y1) * 0.5, vy + vh * 0.5, epsilon = 0.02 * vh);
            // 3/4 view: eye in front (-y), left (-x), above (+z) of the target.
            let c = view.camera;
            assert!(c.eye[0] < c.target[0] && c.eye[1] < c.target[1] && c.eye[2] > c.target[2]);
        }
    }

    #[test]
    fn a_margin_keeps_the_bounds_away_from_the_edges() {
        let bounds = ([0.0, -3000.0, 0.0], [3000.0, 0.0, 300.0]);
        let view = View::with_margin(&CameraSpec::default(), Some(bounds), VP, 40.0).unwrap();
        for k in 0..8 {
            let p = [
                if k & 1 == 0 { bounds.0[0] } else { bounds.1[0] },
                if k & 2 == 0 { bounds.0[1] } else { bounds.1[1] },
                if k & 4 == 0 { bounds.0[2] } else { bounds.1[2] },
            ];
            let [x, y] = view.project(p).unwrap();
            assert!(
                (40.0..=360.0).contains(&x) && (40.0..=260.0).contains(&y),
                "{x} {y}"
            );
        }
    }

    #[test]
    fn given_target_is_kept_and_given_eye_looks_at_the_centre() {
        let bounds = Some(([0.0; 3], [2.0; 3]));
        let view = View::new(
            &CameraSpec {
                target: Some([5.0, 5.0, 5.0]),
                ..Default::default()
            },
            bounds,
            VP,
        )
        .unwrap();
        assert_eq!(view.camera.target, [5.0, 5.0, 5.0]);
        let view = View::new(
            &CameraSpec {
                eye: Some([0.0, -9.0, 1.0]),
                ..Default::default()
            },
            bounds,
            VP,
        )
        .unwrap();
        assert_eq!(view.camera.target, [1.0, 1.0, 1.0]);
        assert_eq!(view.camera.fov_y_deg, DEFAULT_FOV_Y_DEG);
    }

    #[test]
    fn looking_straight_down_the_up_axis_works() {
        let spec = CameraSpec {
            eye: Some([0.0, 0.0, 10.0]),
            target: Some([0.0; 3]),
            ..Default::default()
        };
        let view = View::new(&spec, None, VP).unwrap();
        let [x, y] = view.project([0.0; 3]).unwrap();
        assert_relative_eq!(x, 200.0, epsilon = 1e-9);
        assert_relative_eq!(y, 150.0, epsilon = 1e-9);
        assert!(view.view_proj().iter().flatten().all(|v| v.is_finite()));
    }
}
