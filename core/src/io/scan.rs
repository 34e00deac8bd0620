//! From what was read (a point cloud, perhaps a manifest, perhaps a `--sigma`) to the detector's
//! world-frame [`Scan`].
//!
//! Which covariance a scan gets, first that applies: the manifest's `point_covariance`; the points
//! file's per-point `cxx … czz`; the shared covariance given on the command line (`--sigma`).
//! Sensor-frame scans are moved to the world frame by the detector's [`scan_to_world`]
//! (`Σ_p = J Σ_X Jᵀ + R Σ_{p/X} Rᵀ`).
//!
//! A planar (SE(2)) pose is handed to the SE(3) propagation as the rotation `R_z(θ)` and translation
//! `(x, y, 0)`, with its 3×3 covariance over `(x, y, θ)` mapped to the right-perturbation tangent
//! space by `ξ = A δ`, `A = [[R_zᵀ (first two columns), 0], [0, e_z]]`: `R_z(θ + δθ) p + t + δt =
//! R Exp(δθ e_z) p + t + R (Rᵀ δt)`, so the x and y rows give exactly the paper's equation (3), and z
//! (and the point covariance's z terms) pass through.

use nalgebra::{DMatrix, Matrix3};

use super::cloud::PointCloud;
use super::error::{IoError, Location};
use super::manifest::{Pose, ScanFrame, ScanManifest};
use crate::detector::{Perturbation, Pose3, Scan, ScanCovariance, scan_to_world};

fn detector_error(file: &str, e: impl std::fmt::Display) -> IoError {
    IoError::invalid(file, Location::File, e.to_string())
}

fn covariance(
    manifest_cov: Option<[[f64; 3]; 3]>,
    cloud: &mut PointCloud,
    shared: Option<[[f64; 3]; 3]>,
    file: &str,
) -> Result<ScanCovariance, IoError> {
    if let Some(c) = manifest_cov {
        return Ok(ScanCovariance::Shared(c));
    }
    if let Some(c) = cloud.covariances.take() {
        return Ok(ScanCovariance::PerPoint(c));
    }
    if let Some(c) = shared {
        return Ok(ScanCovariance::Shared(c));
    }
    Err(IoError::invalid(
        file,
        Location::File,
        "the scan has no covariance: give --sigma VX,VY,VZ, per-point properties cxx cxy cxz cyy \
         cyz czz, or a manifest with point_covariance",
    ))
}

/// A world-frame scan from a point cloud file (no manifest). `shared` is `--sigma`'s covariance.
pub fn scan_from_cloud(
    mut cloud: PointCloud,
    shared: Option<[[f64; 3]; 3]>,
    file: &str,
) -> Result<Scan, IoError> {
    if cloud.points.is_empty() {
        return Err(IoError::Empty {
            file: file.to_owned(),
            what: "the scan".into(),
        });
    }
    let cov = covariance(None, &mut cloud, shared, file)?;
    let scan = Scan::new(cloud.points, cov);
    scan.validate().map_err(|e| detector_error(file, e))?;
    Ok(scan)
}

/// A world-frame scan from a manifest and the point cloud it names. `manifest_name` and
/// `points_name` are display names for errors about the manifest and about the points.
pub fn scan_from_manifest(
    manifest: &ScanManifest,
    mut cloud: PointCloud,
    shared: Option<[[f64; 3]; 3]>,
    manifest_name: &str,
    points_name: &str,
) -> Result<Scan, IoError> {
    if cloud.points.is_empty() {
        return Err(IoError::Empty {
            file: points_name.to_owned(),
            what: "the scan".into(),
        });
    }
    let cov = covariance(manifest.point_covariance, &mut cloud, shared, points_name)?;
    match &manifest.frame {
        ScanFrame::World => {
            let scan = Scan::new(cloud.points, cov);
            scan.validate()
                .map_err(|e| detector_error(points_name, e))?;
            Ok(scan)
        }
        ScanFrame::Sensor {
            pose,
            pose_covariance,
        } => {
            let (pose3, cov6, convention) = pose_and_covariance(pose, pose_covariance.as_ref())
                .map_err(|e| detector_error(manifest_name, e))?;
            scan_to_world(&cloud.points, &cov, &pose3, &cov6, convention).map_err(|e| {
                // Pose problems belong to the manifest, point problems to the points file.
                let msg = e.to_string();
                if msg.contains("pose") {
                    detector_error(manifest_name, msg)
                } else {
                    detector_error(points_name, msg)
                }
            })
        }
    }
}

/// The SE(3) pose, 6×6 covariance and perturbation convention that a manifest pose stands for.
pub fn pose_and_covariance(
    pose: &Pose,
    cov: Option<&DMatrix<f64>>,
) -> Result<(Pose3, [[f64; 6]; 6], Perturbation), crate::detector::DetectorError> {
    match *pose {
        Pose::Se3 {
            translation,
            quaternion,
            perturbation,
        } => {
            let p = Pose3::from_quaternion(quaternion, translation)?;
            let mut c = [[0.0; 6]; 6];
            if let Some(m) = cov {
                for (i, row) in c.iter_mut().enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = m[(i, j)];
                    }
                }
            }
            Ok((p, c, perturbation))
        }
        Pose::Se2 { x, y, theta } => {
            let r = pose.rotation();
            let p = Pose3::from_matrix(r, [x, y, 0.0])?;
            let mut c = [[0.0; 6]; 6];
            if let Some(m) = cov {
                // A (6×3): ρ = Rᵀ (δx, δy, 0), φ = (0, 0, δθ).
                let rt = Matrix3::from_fn(|i, j| r[j][i]);
                let mut a = DMatrix::<f64>::zeros(6, 3);
                for i in 0..3 {
                    a[(i, 0)] = rt[(i, 0)];
                    a[(i, 1)] = rt[(i, 1)];
                }
                a[(5, 2)] = 1.0;
                let s = &a * m * a.transpose();
                for (i, row) in c.iter_mut().enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = 0.5 * (s[(i, j)] + s[(j, i)]);
                    }
                }
            }
            let _ = theta;
            Ok((p, c, Perturbation::Right))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::{Pose2, propagate_2d};
    use crate::io::manifest::parse_manifest;

    #[test]
    fn se2_pose_matches_the_papers_2d_propagation() {
        let text = r#"{"format":"ergoscan-scan","version":1,"points":"a.ply","frame":"sensor",
            "pose":{"type":"se2","x":1.5,"y":-2.0,"theta":0.7},
            "pose_covariance":[[0.04,0.01,0.002],[0.01,0.09,-0.003],[0.002,-0.003,0.0025]]}"#;
        let m = parse_manifest(text, "m.json").unwrap();
        let sensor = [[0.01, 0.002, 0.001], [0.002, 0.02, 0.0], [0.001, 0.0, 0.03]];
        let pts = vec![[3.0, 1.0, 0.5], [-1.0, 4.0, 2.0]];
        let cloud = PointCloud {
            points: pts.clone(),
            normals: None,
            covariances: None,
        };
        let scan = scan_from_manifest(&m, cloud, Some(sensor), "m.json", "a.ply").unwrap();
        let pose = Pose2 {
            x: 1.5,
            y: -2.0,
            theta: 0.7,
        };
        let pc = [
            [0.04, 0.01, 0.002],
            [0.01, 0.09, -0.003],
            [0.002, -0.003, 0.0025],
        ];
        for (i, p) in pts.iter().enumerate() {
            let s2 = [[sensor[0][0], sensor[0][1]], [sensor[1][0], sensor[1][1]]];
            let (w, c) = propagate_2d(&pose, &pc, [p[0], p[1]], &s2);
            let got = scan.covariance.of(i);
            assert!((scan.points[i][0] - w[0]).abs() < 1e-12);
            assert!((scan.points[i][1] - w[1]).abs() < 1e-12);
            assert!((scan.points[i][2] - p[2]).abs() < 1e-12);
            for a in 0..2 {
                for b in 0..2 {
                    assert!((got[a][b] - c[a][b]).abs() < 1e-12, "{i} {a} {b}");
                }
            }
            // z: only the sensor covariance (rotation about z leaves the z variance alone).
            assert!((got[2][2] - sensor[2][2]).abs() < 1e-12);
        }
    }

    #[test]
    fn covariance_sources_in_order() {
        let cloud = PointCloud {
            points: vec![[0.0; 3]; 2],
            normals: None,
            covariances: Some(vec![[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]; 2]),
        };
        let shared = Some([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let s = scan_from_cloud(cloud.clone(), shared, "s.ply").unwrap();
        assert!(matches!(s.covariance, ScanCovariance::PerPoint(_)));
        let mut bare = cloud;
        bare.covariances = None;
        let s = scan_from_cloud(bare.clone(), shared, "s.ply").unwrap();
        assert!(matches!(s.covariance, ScanCovariance::Shared(_)));
        let e = scan_from_cloud(bare, None, "s.ply")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.ply: the scan has no covariance: give --sigma"),
            "{e}"
        );
    }
}
