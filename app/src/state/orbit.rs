//! The orbit camera: a target, a distance and two angles about the world's `+z`, turned by the
//! mouse the way CloudCompare, Potree and rerun do it.
//!
//! Bindings (documented in the README and the key help): left drag orbits, [`ORBIT_RAD_PER_PX`]
//! radians per pixel (right drag turns the view to the right: the azimuth falls; drag up looks from
//! higher up); right or middle drag, or shift + left drag, pans so the point under the cursor stays
//! under it; each wheel notch moves [`ZOOM_PER_NOTCH`] closer (or back), and a pinch divides the
//! distance by its scale.
//!
//! `None` for the camera means "frame everything" (the renderer's default framing, the same picture
//! `ergoscan render` draws), so reset and frame-all give exactly the offscreen camera.

use ergoscan_core::render::{Camera, CameraSpec};

/// Radians of orbit per pixel dragged (0.5° per pixel: a 720-pixel drag turns a full circle).
pub const ORBIT_RAD_PER_PX: f64 = std::f64::consts::PI / 360.0;
/// The distance is divided by this per wheel notch towards the scene.
pub const ZOOM_PER_NOTCH: f64 = 1.15;
/// The highest elevation (radians) the orbit reaches: just short of straight down, so `up` stays
/// defined.
pub const MAX_ELEVATION: f64 = 89.0 * std::f64::consts::PI / 180.0;

/// Preset views, from where the eye looks at the target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// From the front (`-y`), level.
    Front,
    /// From the right side (`+x`), level.
    Side,
    /// From above.
    Top,
    /// The renderer's default 3/4 view (the same as reset).
    ThreeQuarter,
}

impl Preset {
    pub const ALL: [Preset; 4] = [
        Preset::ThreeQuarter,
        Preset::Front,
        Preset::Side,
        Preset::Top,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Front => "front",
            Preset::Side => "side",
            Preset::Top => "top",
            Preset::ThreeQuarter => "3/4",
        }
    }
}

/// An orbit about `target`: the eye at `distance` in the direction of `azimuth` (from `+x` towards
/// `+y`) and `elevation` (above the horizontal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub target: [f64; 3],
    pub distance: f64,
    pub azimuth: f64,
    pub elevation: f64,
    pub fov_y_deg: f64,
}

impl Orbit {
    /// The orbit through a resolved camera (its `up` is taken to be `+z`).
    pub fn from_camera(c: &Camera) -> Self {
        let d = [0, 1, 2].map(|k| c.eye[k] - c.target[k]);
        let distance = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
        Self {
            target: c.target,
            distance,
            azimuth: d[1].atan2(d[0]),
            elevation: (d[2] / distance)
                .clamp(-1.0, 1.0)
                .asin()
                .clamp(-MAX_ELEVATION, MAX_ELEVATION),
            fov_y_deg: c.fov_y_deg,
        }
    }

    /// The eye's position.
    pub fn eye(&self) -> [f64; 3] {
        let (se, ce) = self.elevation.sin_cos();
        let (sa, ca) = self.azimuth.sin_cos();
        [
            self.target[0] + self.distance * ce * ca,
            self.target[1] + self.distance * ce * sa,
            self.target[2] + self.distance * se,
        ]
    }

    /// The camera the renderer takes.
    pub fn spec(&self) -> CameraSpec {
        CameraSpec {
            eye: Some(self.eye()),
            target: Some(self.target),
            fov_y_deg: Some(self.fov_y_deg),
            up: Some([0.0, 0.0, 1.0]),
        }
    }

    /// Turns the orbit by a drag of `dx`, `dy` pixels (right, down).
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.azimuth -= dx * ORBIT_RAD_PER_PX;
        self.azimuth = self.azimuth.rem_euclid(std::f64::consts::TAU);
        self.elevation =
            (self.elevation + dy * ORBIT_RAD_PER_PX).clamp(-MAX_ELEVATION, MAX_ELEVATION);
    }

    /// Scene units per pixel at the target's depth in a view `height` pixels high.
    pub fn units_per_pixel(&self, height: f64) -> f64 {
        2.0 * self.distance * (self.fov_y_deg.to_radians() * 0.5).tan() / height.max(1.0)
    }

    /// Moves the target so the scene follows a drag of `dx`, `dy` pixels in a view `height` high.
    pub fn pan(&mut self, dx: f64, dy: f64, height: f64) {
        let s = self.units_per_pixel(height);
        let (sa, ca) = self.azimuth.sin_cos();
        let (se, ce) = self.elevation.sin_cos();
        // Camera right and up in world coordinates (forward = -eye direction).
        let right = [-sa, ca, 0.0];
        let up = [-se * ca, -se * sa, ce];
        for k in 0..3 {
            self.target[k] += s * (-dx * right[k] + dy * up[k]);
        }
    }

    /// Moves `notches` wheel notches closer (negative: away).
    pub fn zoom_notches(&mut self, notches: f64) {
        self.zoom_factor(ZOOM_PER_NOTCH.powf(notches));
    }

    /// Divides the distance by `factor` (a pinch's scale; > 1 comes closer).
    pub fn zoom_factor(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance / factor).max(1e-9);
        }
    }

    /// The same target and distance seen from `preset`.
    pub fn preset(&mut self, preset: Preset, default_azimuth: f64, default_elevation: f64) {
        let (az, el) = match preset {
            Preset::Front => (-std::f64::consts::FRAC_PI_2, 0.0),
            Preset::Side => (0.0, 0.0),
            Preset::Top => (-std::f64::consts::FRAC_PI_2, MAX_ELEVATION),
            Preset::ThreeQuarter => (default_azimuth, default_elevation),
        };
        self.azimuth = az.rem_euclid(std::f64::consts::TAU);
        self.elevation = el;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn camera() -> Camera {
        Camera {
            eye: [0.0, -10.0, 0.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            fov_y_deg: 40.0,
        }
    }

    #[test]
    fn a_camera_round_trips_through_the_orbit() {
        let c = Camera {
            eye: [3.0, -4.0, 5.0],
            target: [1.0, 1.0, 1.0],
            ..camera()
        };
        let o = Orbit::from_camera(&c);
        let e = o.eye();
        for (a, b) in e.iter().zip(c.eye) {
            assert_relative_eq!(*a, b, epsilon = 1e-12);
        }
        assert_relative_eq!(o.distance, (4.0f64 + 25.0 + 16.0).sqrt(), epsilon = 1e-12);
    }

    #[test]
    fn dragging_720_pixels_turns_a_full_circle_and_up_raises_the_eye() {
        let mut o = Orbit::from_camera(&camera());
        let az = o.azimuth;
        o.orbit(360.0, 0.0);
        assert_relative_eq!(
            (o.azimuth - az).rem_euclid(std::f64::consts::TAU),
            std::f64::consts::PI,
            epsilon = 1e-12
        );
        o.orbit(360.0, 0.0);
        assert_relative_eq!(o.eye()[1], -10.0, epsilon = 1e-9);
        o.orbit(0.0, 90.0); // 45° up
        assert_relative_eq!(o.elevation, std::f64::consts::FRAC_PI_4, epsilon = 1e-12);
        assert_relative_eq!(
            o.eye()[2],
            10.0 * std::f64::consts::FRAC_1_SQRT_2,
            epsilon = 1e-9
        );
        o.orbit(0.0, 10_000.0);
        assert_eq!(o.elevation, MAX_ELEVATION);
    }

    #[test]
    fn a_wheel_notch_divides_the_distance_and_back_restores_it() {
        let mut o = Orbit::from_camera(&camera());
        o.zoom_notches(1.0);
        assert_relative_eq!(o.distance, 10.0 / ZOOM_PER_NOTCH, epsilon = 1e-12);
        o.zoom_notches(-1.0);
        assert_relative_eq!(o.distance, 10.0, epsilon = 1e-12);
        o.zoom_factor(2.0);
        assert_relative_eq!(o.distance, 5.0, epsilon = 1e-12);
        o.zoom_factor(f64::NAN);
        assert_relative_eq!(o.distance, 5.0, epsilon = 1e-12);
    }

    #[test]
    fn panning_moves_the_target_by_the_pixels_at_its_depth() {
        // Looking along +y from -y: right is +x, up is +z.
        let mut o = Orbit::from_camera(&camera());
        let h = 500.0;
        let s = o.units_per_pixel(h);
        assert_relative_eq!(
            s,
            2.0 * 10.0 * 20f64.to_radians().tan() / h,
            epsilon = 1e-12
        );
        o.pan(100.0, 0.0, h);
        // The scene follows the cursor to the right: the target moves left.
        assert_relative_eq!(o.target[0], -100.0 * s, epsilon = 1e-12);
        o.pan(0.0, 50.0, h);
        assert_relative_eq!(o.target[2], 50.0 * s, epsilon = 1e-12);
        assert_relative_eq!(o.target[1], 0.0, epsilon = 1e-12);
        // The eye keeps its offset from the target.
        assert_relative_eq!(o.eye()[0] - o.target[0], 0.0, epsilon = 1e-9);
    }

    #[test]
    fn presets_keep_target_and_distance() {
        let mut o = Orbit::from_camera(&Camera {
            eye: [5.0, 5.0, 5.0],
            ..camera()
        });
        let d = o.distance;
        o.preset(Preset::Top, 0.0, 0.0);
        assert_relative_eq!(o.distance, d);
        assert!(o.eye()[2] > 0.99 * d);
        o.preset(Preset::Front, 0.0, 0.0);
        let e = o.eye();
        assert_relative_eq!(e[1], -d, epsilon = 1e-9);
        assert_relative_eq!(e[2], 0.0, epsilon = 1e-9);
        o.preset(Preset::Side, 0.0, 0.0);
        assert_relative_eq!(o.eye()[0], d, epsilon = 1e-9);
    }
}
