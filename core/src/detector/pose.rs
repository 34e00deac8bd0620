//! Uncertainty of an observed point from the pose it was scanned at (SPEC 1.1, the paper's (1)-(4)).
//!
//! A point `p` measured in the sensor frame of pose `X` lies at `h(X, p) = R(X) p + t(X)` in the
//! world, with covariance `Σ_p = J Σ_X Jᵀ + R Σ_{p/X} Rᵀ`, `J = ∂h/∂X`.
//!
//! **2-D** (`X = (x, y, θ)`, [`Pose2`]): the paper's (2) with its typo fixed (the point is
//! `(p_x, p_y, 1)`), Jacobian (3) `J = [[1, 0, −p_x sin θ − p_y cos θ], [0, 1, p_x cos θ − p_y sin θ]]`
//! and rotation (4).
//!
//! **3-D** (`X ∈ SE(3)`, [`Pose3`]): the 6×6 covariance lives in the tangent space, ordered
//! **translation first, then rotation**: `ξ = (ρ, φ)`. Two perturbation conventions
//! ([`Perturbation`], **\[choice\]**, default `Right`):
//! - `Right` (body frame): `X ⊕ ξ = X · Exp(ξ)`, `J = [R, −R [p]×]`. This is what the seed
//!   authors' code uses and what most SLAM back ends report (GTSAM, for instance, uses the right
//!   perturbation but orders rotation first: swap the two 3×3 blocks before passing its
//!   marginals here).
//! - `Left` (world frame): `X ⊕ ξ = Exp(ξ) · X`, `J = [I, −[R p + t]×]`.
//!
//! `Exp` is the SE(3) exponential `Exp(ρ, φ) = (Exp_SO3(φ), V(φ) ρ)`; both Jacobians are tested
//! against central finite differences of `h(X ⊕ ξ, p)`.

use nalgebra::{Matrix2, Matrix3, Matrix3x6, Rotation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::covariance::{check_psd6, check_spd3, matrix3, matrix6, symmetric_array3};
use super::{CovarianceOf, DetectorError, Scan, ScanCovariance};
use crate::math;

/// A planar pose `(x, y, θ)` (θ in radians).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose2 {
    /// `h(X, p) = R(θ) p + (x, y)`, the paper's (2) with the point `(p_x, p_y, 1)`.
    pub fn transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = math::sin_cos(self.theta);
        [c * p[0] - s * p[1] + self.x, s * p[0] + c * p[1] + self.y]
    }

    /// `∂h/∂X` (2×3, rows x, y; columns x, y, θ), the paper's (3).
    pub fn jacobian(&self, p: [f64; 2]) -> [[f64; 3]; 2] {
        let (s, c) = math::sin_cos(self.theta);
        [
            [1.0, 0.0, -p[1] * c - p[0] * s],
            [0.0, 1.0, p[0] * c - p[1] * s],
        ]
    }

    /// The rotation `R(θ)`, the paper's (4).
    pub fn rotation(&self) -> [[f64; 2]; 2] {
        let (s, c) = math::sin_cos(self.theta);
        [[c, -s], [s, c]]
    }
}

/// The world position and covariance of a sensor-frame point `p` (covariance `point_cov`) seen
/// from pose `pose` (covariance `pose_cov` over `(x, y, θ)`): `Σ_p = J Σ_X Jᵀ + R Σ_{p/X} Rᵀ`.
/// The result is symmetrised. No validation (plain arithmetic on what is given).
pub fn propagate_2d(
    pose: &Pose2,
    pose_cov: &[[f64; 3]; 3],
    p: [f64; 2],
    point_cov: &[[f64; 2]; 2],
) -> ([f64; 2], [[f64; 2]; 2]) {
    let j = pose.jacobian(p);
    let r = pose.rotation();
    let jm = nalgebra::Matrix2x3::from_fn(|i, k| j[i][k]);
    let rm = Matrix2::from_fn(|i, k| r[i][k]);
    let sx = matrix3(pose_cov);
    let sp = Matrix2::from_fn(|i, k| point_cov[i][k]);
    let cov = jm * sx * jm.transpose() + rm * sp * rm.transpose();
    let off = 0.5 * (cov[(0, 1)] + cov[(1, 0)]);
    (
        pose.transform_point(p),
        [[cov[(0, 0)], off], [off, cov[(1, 1)]]],
    )
}

/// Where a pose perturbation `ξ = (ρ, φ)` acts (SPEC 1.1 **\[choice\]**).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Perturbation {
    /// `X · Exp(ξ)`: the covariance is expressed in the body (sensor) frame. Default.
    #[default]
    Right,
    /// `Exp(ξ) · X`: the covariance is expressed in the world frame.
    Left,
}

/// A rigid pose in SE(3): `x ↦ R x + t`. The rotation is kept orthonormal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose3 {
    rotation: Rotation3<f64>,
    translation: Vector3<f64>,
}

impl Default for Pose3 {
    fn default() -> Self {
        Pose3::identity()
    }
}

impl Pose3 {
    pub fn identity() -> Self {
        Pose3 {
            rotation: Rotation3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// From a rotation matrix (row-major) and a translation. The matrix must be orthonormal with
    /// determinant +1 to within `1e-6`; it is re-orthonormalised.
    pub fn from_matrix(
        rotation: [[f64; 3]; 3],
        translation: [f64; 3],
    ) -> Result<Self, DetectorError> {
        check_finite(&translation)?;
        if rotation.iter().flatten().any(|v| !v.is_finite()) {
            return Err(DetectorError::BadPose("rotation has a non-finite entry"));
        }
        let m = matrix3(&rotation);
        if (m.transpose() * m - Matrix3::identity()).amax() > 1e-6 {
            return Err(DetectorError::BadPose("rotation matrix is not orthonormal"));
        }
        if m.determinant() < 0.0 {
            return Err(DetectorError::BadPose(
                "rotation matrix is a reflection (det < 0)",
            ));
        }
        let rotation = Rotation3::from_matrix_eps(&m, 1e-15, 100, Rotation3::identity());
        Ok(Pose3 {
            rotation,
            translation: translation.into(),
        })
    }

    /// From a unit quaternion `[w, x, y, z]` (normalised here; it must not be zero) and a
    /// translation.
    pub fn from_quaternion(wxyz: [f64; 4], translation: [f64; 3]) -> Result<Self, DetectorError> {
        check_finite(&translation)?;
        let q = nalgebra::Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
        let norm = q.norm();
        if !(norm.is_finite() && norm > 1e-12) {
            return Err(DetectorError::BadPose("quaternion is zero or not finite"));
        }
        Ok(Pose3 {
            rotation: UnitQuaternion::from_quaternion(q).to_rotation_matrix(),
            translation: translation.into(),
        })
    }

    /// The SE(3) exponential of `ξ = (ρ, φ)` (translation first): `(Exp_SO3(φ), V(φ) ρ)`.
    pub fn exp(xi: [f64; 6]) -> Self {
        let rho = Vector3::new(xi[0], xi[1], xi[2]);
        let phi = Vector3::new(xi[3], xi[4], xi[5]);
        let theta = phi.norm();
        let k = phi.cross_matrix();
        let v = if theta < 1e-6 {
            Matrix3::identity() + 0.5 * k + k * k / 6.0
        } else {
            let t2 = theta * theta;
            Matrix3::identity()
                + (1.0 - math::cos(theta)) / t2 * k
                + (theta - math::sin(theta)) / (t2 * theta) * k * k
        };
        Pose3 {
            rotation: Rotation3::from_scaled_axis(phi),
            translation: v * rho,
        }
    }

    /// `self · other` (apply `other` first).
    pub fn compose(&self, other: &Pose3) -> Pose3 {
        Pose3 {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// The pose perturbed by `ξ` under `convention`.
    pub fn perturbed(&self, xi: [f64; 6], convention: Perturbation) -> Pose3 {
        match convention {
            Perturbation::Right => self.compose(&Pose3::exp(xi)),
            Perturbation::Left => Pose3::exp(xi).compose(self),
        }
    }

    /// The rotation matrix (row-major).
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let m = self.rotation.matrix();
        [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ]
    }

    pub fn translation(&self) -> [f64; 3] {
        self.translation.into()
    }

    /// The rotation as an axis scaled by its angle (radians).
    pub fn scaled_axis(&self) -> [f64; 3] {
        self.rotation.scaled_axis().into()
    }

    /// Rotation about a unit axis (normalised here) by `angle` radians, then `translation`.
    pub fn from_axis_angle(
        axis: [f64; 3],
        angle: f64,
        translation: [f64; 3],
    ) -> Result<Self, DetectorError> {
        check_finite(&translation)?;
        let a = Vector3::from(axis);
        if !angle.is_finite() || a.iter().any(|v| !v.is_finite()) {
            return Err(DetectorError::BadPose("axis or angle is not finite"));
        }
        if angle == 0.0 {
            return Ok(Pose3 {
                rotation: Rotation3::identity(),
                translation: translation.into(),
            });
        }
        let axis =
            Unit::try_new(a, 1e-12).ok_or(DetectorError::BadPose("rotation axis is zero"))?;
        Ok(Pose3 {
            rotation: Rotation3::from_axis_angle(&axis, angle),
            translation: translation.into(),
        })
    }

    /// `h(X, p) = R p + t`.
    pub fn transform_point(&self, p: [f64; 3]) -> [f64; 3] {
        (self.rotation * Vector3::from(p) + self.translation).into()
    }

    /// `∂h(X ⊕ ξ, p)/∂ξ` at `ξ = 0` (3×6, columns `ρ` then `φ`).
    pub fn point_jacobian(&self, p: [f64; 3], convention: Perturbation) -> [[f64; 6]; 3] {
        let j = self.jacobian_matrix(&Vector3::from(p), convention);
        let mut out = [[0.0; 6]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                *v = j[(i, k)];
            }
        }
        out
    }

    fn jacobian_matrix(&self, p: &Vector3<f64>, convention: Perturbation) -> Matrix3x6<f64> {
        let r = self.rotation.matrix();
        let mut j = Matrix3x6::zeros();
        match convention {
            Perturbation::Right => {
                j.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
                j.fixed_view_mut::<3, 3>(0, 3)
                    .copy_from(&(-r * p.cross_matrix()));
            }
            Perturbation::Left => {
                j.fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&Matrix3::identity());
                let w = r * p + self.translation;
                j.fixed_view_mut::<3, 3>(0, 3)
                    .copy_from(&(-w.cross_matrix()));
            }
        }
        j
    }
}

fn check_finite(t: &[f64; 3]) -> Result<(), DetectorError> {
    if t.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DetectorError::BadPose("translation is not finite"))
    }
}

/// The world position and covariance of a sensor-frame point: `h(X, p)` and
/// `Σ_p = J Σ_X Jᵀ + R Σ_{p/X} Rᵀ` (symmetrised). No validation.
pub fn propagate_3d(
    pose: &Pose3,
    pose_cov: &[[f64; 6]; 6],
    p: [f64; 3],
    point_cov: &[[f64; 3]; 3],
    convention: Perturbation,
) -> ([f64; 3], [[f64; 3]; 3]) {
    let sx = matrix6(pose_cov);
    let r = pose.rotation.matrix();
    let pv = Vector3::from(p);
    let j = pose.jacobian_matrix(&pv, convention);
    let cov = j * sx * j.transpose() + r * matrix3(point_cov) * r.transpose();
    (pose.transform_point(p), symmetric_array3(&cov))
}

/// A sensor-frame scan taken at `pose` (covariance `pose_cov`, 6×6, translation first), moved to
/// the world frame with per-point covariances `Σ_p = J Σ_X Jᵀ + R Σ_{p/X} Rᵀ`.
///
/// `sensor` holds `Σ_{p/X}` (shared or per point, in the sensor frame). Checks: finite points
/// (named by index), a symmetric positive definite sensor covariance (named), a finite,
/// symmetric, positive *semi*definite pose covariance (all zeros = a pose known exactly).
/// The world covariances are then positive definite by construction.
pub fn scan_to_world(
    points: &[[f64; 3]],
    sensor: &ScanCovariance,
    pose: &Pose3,
    pose_cov: &[[f64; 6]; 6],
    convention: Perturbation,
) -> Result<Scan, DetectorError> {
    check_psd6(pose_cov).map_err(|failure| DetectorError::NotSpd {
        of: CovarianceOf::Pose,
        failure,
    })?;
    if let Some(index) = points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(DetectorError::NonFiniteScanPoint {
            index,
            point: points[index],
        });
    }
    match sensor {
        ScanCovariance::Shared(c) => check_spd3(c).map_err(|failure| DetectorError::NotSpd {
            of: CovarianceOf::SharedScan,
            failure,
        })?,
        ScanCovariance::PerPoint(cs) => {
            if cs.len() != points.len() {
                return Err(DetectorError::CovarianceCount {
                    points: points.len(),
                    covariances: cs.len(),
                });
            }
            for (i, c) in cs.iter().enumerate() {
                check_spd3(c).map_err(|failure| DetectorError::NotSpd {
                    of: CovarianceOf::ScanPoint(i),
                    failure,
                })?;
            }
        }
    }
    let sx = matrix6(pose_cov);
    let r = *pose.rotation.matrix();
    let shared_rotated = match sensor {
        ScanCovariance::Shared(c) => Some(r * matrix3(c) * r.transpose()),
        ScanCovariance::PerPoint(_) => None,
    };
    let mut world = Vec::with_capacity(points.len());
    let mut covs = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        let pv = Vector3::from(p);
        let j = pose.jacobian_matrix(&pv, convention);
        let rotated = match (&shared_rotated, sensor) {
            (Some(m), _) => *m,
            (None, ScanCovariance::PerPoint(cs)) => r * matrix3(&cs[i]) * r.transpose(),
            (None, ScanCovariance::Shared(_)) => unreachable!("shared covariance is pre-rotated"),
        };
        let cov = j * sx * j.transpose() + rotated;
        world.push(pose.transform_point(p));
        covs.push(symmetric_array3(&cov));
    }
    Ok(Scan {
        points: world,
        covariance: ScanCovariance::PerPoint(covs),
    })
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the matrix algebra
mod tests {
    use super::*;

    fn pose() -> Pose3 {
        Pose3::from_axis_angle([0.3, -0.2, 0.9], 0.7, [1.0, -2.0, 0.5]).unwrap()
    }

    #[test]
    fn jacobian_2d_matches_finite_differences() {
        let x = Pose2 {
            x: 0.4,
            y: -1.2,
            theta: 0.83,
        };
        let p = [2.5, -0.7];
        let j = x.jacobian(p);
        let h = 1e-6;
        for k in 0..3 {
            let mut plus = x;
            let mut minus = x;
            match k {
                0 => {
                    plus.x += h;
                    minus.x -= h;
                }
                1 => {
                    plus.y += h;
                    minus.y -= h;
                }
                _ => {
                    plus.theta += h;
                    minus.theta -= h;
                }
            }
            let (a, b) = (plus.transform_point(p), minus.transform_point(p));
            for i in 0..2 {
                let fd = (a[i] - b[i]) / (2.0 * h);
                assert!(
                    (fd - j[i][k]).abs() < 1e-8,
                    "J[{i}][{k}] = {} vs {fd}",
                    j[i][k]
                );
            }
        }
        // The point is (p_x, p_y, 1), not (cos p_x, sin p_y, 1): at θ = 0 it is a translation.
        let t = Pose2 {
            x: 1.0,
            y: 2.0,
            theta: 0.0,
        }
        .transform_point([3.0, 4.0]);
        assert_eq!(t, [4.0, 6.0]);
    }

    #[test]
    fn propagation_2d_closed_form() {
        // Pure heading uncertainty σ_θ² on a point at distance r along x from a pose at θ = 0:
        // the world covariance is σ_θ² r² along y, plus the rotated point covariance.
        let x = Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let pose_cov = [[0.0; 3], [0.0; 3], [0.0, 0.0, 0.01]];
        let (w, c) = propagate_2d(&x, &pose_cov, [10.0, 0.0], &[[0.04, 0.0], [0.0, 0.09]]);
        assert_eq!(w, [10.0, 0.0]);
        assert!((c[0][0] - 0.04).abs() < 1e-15 && (c[1][1] - (1.0 + 0.09)).abs() < 1e-12);
        assert!(c[0][1].abs() < 1e-15);
        // At θ = 90° the point covariance's axes swap.
        let x = Pose2 {
            x: 0.0,
            y: 0.0,
            theta: std::f64::consts::FRAC_PI_2,
        };
        let (_, c) = propagate_2d(&x, &[[0.0; 3]; 3], [1.0, 0.0], &[[0.04, 0.0], [0.0, 0.09]]);
        assert!((c[0][0] - 0.09).abs() < 1e-15 && (c[1][1] - 0.04).abs() < 1e-15);
    }

    #[test]
    fn jacobian_3d_matches_finite_differences_both_conventions() {
        let x = pose();
        let p = [0.8, 1.5, -2.2];
        for conv in [Perturbation::Right, Perturbation::Left] {
            let j = x.point_jacobian(p, conv);
            let h = 1e-6;
            for k in 0..6 {
                let mut xi = [0.0; 6];
                xi[k] = h;
                let a = x.perturbed(xi, conv).transform_point(p);
                xi[k] = -h;
                let b = x.perturbed(xi, conv).transform_point(p);
                for i in 0..3 {
                    let fd = (a[i] - b[i]) / (2.0 * h);
                    assert!(
                        (fd - j[i][k]).abs() < 1e-8,
                        "{conv:?} J[{i}][{k}] = {} vs {fd}",
                        j[i][k]
                    );
                }
            }
        }
    }

    #[test]
    fn conventions_agree_once_the_covariance_is_moved_by_the_adjoint() {
        // Right perturbation ξ_r relates to left ξ_l = Ad_X ξ_r, Ad = [[R, [t]× R], [0, R]]
        // (translation first). So Σ_l = Ad Σ_r Adᵀ must give the same point covariance.
        let x = pose();
        let r = matrix3(&x.rotation());
        let t = Vector3::from(x.translation());
        let mut ad = nalgebra::Matrix6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        ad.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(t.cross_matrix() * r));
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        let a = nalgebra::Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.01);
        let sr = a * a.transpose() + nalgebra::Matrix6::identity() * 1e-3;
        let sl = ad * sr * ad.transpose();
        let arr = |m: &nalgebra::Matrix6<f64>| {
            let mut o = [[0.0; 6]; 6];
            for i in 0..6 {
                for j in 0..6 {
                    o[i][j] = m[(i, j)];
                }
            }
            o
        };
        let pc = [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.03]];
        let p = [0.8, 1.5, -2.2];
        let (_, cr) = propagate_3d(&x, &arr(&sr), p, &pc, Perturbation::Right);
        let (_, cl) = propagate_3d(&x, &arr(&sl), p, &pc, Perturbation::Left);
        for i in 0..3 {
            for j in 0..3 {
                assert!((cr[i][j] - cl[i][j]).abs() < 1e-12, "{cr:?} vs {cl:?}");
            }
        }
    }

    #[test]
    fn propagation_3d_closed_form_and_seed_code_agreement() {
        // Identity pose, only yaw uncertainty σ², point at (r, 0, 0): variance σ² r² along y.
        let mut pose_cov = [[0.0; 6]; 6];
        pose_cov[5][5] = 0.0004;
        let pc = [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]];
        let (w, c) = propagate_3d(
            &Pose3::identity(),
            &pose_cov,
            [5.0, 0.0, 0.0],
            &pc,
            Perturbation::Right,
        );
        assert_eq!(w, [5.0, 0.0, 0.0]);
        assert!((c[1][1] - (0.0004 * 25.0 + 1e-4)).abs() < 1e-15);
        assert!((c[0][0] - 1e-4).abs() < 1e-18 && (c[2][2] - 1e-4).abs() < 1e-18);
        // Translation uncertainty alone, right convention: R Σ_t Rᵀ.
        let x = pose();
        let mut pose_cov = [[0.0; 6]; 6];
        for i in 0..3 {
            pose_cov[i][i] = [0.01, 0.02, 0.03][i];
        }
        let (_, c) = propagate_3d(
            &x,
            &pose_cov,
            [0.3, 0.2, 0.1],
            &[[0.0; 3]; 3],
            Perturbation::Right,
        );
        let r = matrix3(&x.rotation());
        let want = r * Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.03)) * r.transpose();
        for i in 0..3 {
            for j in 0..3 {
                assert!((c[i][j] - want[(i, j)]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn scan_to_world_checks_and_transforms() {
        let x = pose();
        let pts = vec![[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]];
        let sensor = ScanCovariance::Shared([[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 4e-4]]);
        let mut pose_cov = [[0.0; 6]; 6];
        for (i, row) in pose_cov.iter_mut().enumerate() {
            row[i] = 1e-3 * (i + 1) as f64;
        }
        let scan = scan_to_world(&pts, &sensor, &x, &pose_cov, Perturbation::Right).unwrap();
        assert_eq!(scan.points.len(), 2);
        let ScanCovariance::PerPoint(cs) = &scan.covariance else {
            panic!("per point")
        };
        for (i, &p) in pts.iter().enumerate() {
            assert_eq!(scan.points[i], x.transform_point(p));
            let (_, want) = propagate_3d(
                &x,
                &pose_cov,
                p,
                &[[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 4e-4]],
                Perturbation::Right,
            );
            assert_eq!(cs[i], want);
            assert_eq!(check_spd3(&cs[i]), Ok(()));
        }
        let bad = [[f64::NAN; 6]; 6];
        assert!(matches!(
            scan_to_world(&pts, &sensor, &x, &bad, Perturbation::Right),
            Err(DetectorError::NotSpd {
                of: CovarianceOf::Pose,
                ..
            })
        ));
        let err = scan_to_world(
            &[[0.0, f64::NAN, 0.0]],
            &sensor,
            &x,
            &pose_cov,
            Perturbation::Right,
        )
        .unwrap_err();
        assert!(err.to_string().contains("scan point 0"), "{err}");
        let per = ScanCovariance::PerPoint(vec![
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[0.0; 3]; 3],
        ]);
        let err = scan_to_world(&pts, &per, &x, &pose_cov, Perturbation::Right).unwrap_err();
        assert!(err.to_string().contains("scan point 1"), "{err}");
    }

    proptest::proptest! {
        #[test]
        fn world_covariances_are_positive_definite(
            xi in proptest::array::uniform6(-3.0f64..3.0), p in proptest::array::uniform3(-50.0f64..50.0),
            sd in proptest::array::uniform6(0.0f64..0.5), sp in proptest::array::uniform3(1e-4f64..0.1),
            left in proptest::bool::ANY
        ) {
            let x = Pose3::exp(xi);
            let mut pose_cov = [[0.0; 6]; 6];
            for i in 0..6 { pose_cov[i][i] = sd[i] * sd[i]; }
            pose_cov[0][4] = 0.3 * sd[0] * sd[4];
            pose_cov[4][0] = pose_cov[0][4];
            let sensor = ScanCovariance::diagonal([sp[0] * sp[0], sp[1] * sp[1], sp[2] * sp[2]]);
            let conv = if left { Perturbation::Left } else { Perturbation::Right };
            let scan = scan_to_world(&[p], &sensor, &x, &pose_cov, conv).unwrap();
            proptest::prop_assert_eq!(scan.validate(), Ok(()));
        }
    }

    #[test]
    fn pose_constructors_validate() {
        assert!(Pose3::from_quaternion([0.0; 4], [0.0; 3]).is_err());
        let q = Pose3::from_quaternion([2.0, 0.0, 0.0, 0.0], [1.0, 2.0, 3.0]).unwrap();
        assert_eq!(q.transform_point([1.0, 1.0, 1.0]), [2.0, 3.0, 4.0]);
        // 90° about z: x → y
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let q = Pose3::from_quaternion([s, 0.0, 0.0, s], [0.0; 3]).unwrap();
        let p = q.transform_point([1.0, 0.0, 0.0]);
        assert!((p[0]).abs() < 1e-15 && (p[1] - 1.0).abs() < 1e-15);
        let m = Pose3::from_matrix(q.rotation(), [0.0; 3]).unwrap();
        assert!((m.transform_point([1.0, 0.0, 0.0])[1] - 1.0).abs() < 1e-15);
        assert!(
            Pose3::from_matrix(
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
                [0.0; 3]
            )
            .is_err()
        );
        assert!(
            Pose3::from_matrix(
                [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                [0.0; 3]
            )
            .is_err()
        );
        assert!(
            Pose3::from_matrix(
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                [f64::NAN; 3]
            )
            .is_err()
        );
        assert!(Pose3::from_axis_angle([0.0; 3], 1.0, [0.0; 3]).is_err());
        // exp/scaled_axis round trip
        let e = Pose3::exp([0.1, 0.2, 0.3, 0.4, -0.5, 0.6]);
        let a = e.scaled_axis();
        assert!(
            (a[0] - 0.4).abs() < 1e-14 && (a[1] + 0.5).abs() < 1e-14 && (a[2] - 0.6).abs() < 1e-14
        );
    }
}
