//! The scan manifest: a small JSON file that names a point cloud and says in which frame its points
//! are, with the sensor pose and its covariance when they are in the sensor frame (SPEC 1.1).
//!
//! ```json
//! {
//!   "format": "ergoscan-scan",
//!   "version": 1,
//!   "points": "scan-003.pcd",
//!   "frame": "sensor",
//!   "pose": { "type": "se3", "translation": [1.20, 0.40, 0.90], "quaternion": [0.9239, 0, 0, 0.3827] },
//!   "pose_covariance": [[1e-4, 0, 0, 0, 0, 0], [0, 1e-4, 0, 0, 0, 0], [0, 0, 1e-4, 0, 0, 0],
//!                       [0, 0, 0, 1e-5, 0, 0], [0, 0, 0, 0, 1e-5, 0], [0, 0, 0, 0, 0, 1e-5]],
//!   "point_covariance": [[4e-6, 0, 0], [0, 4e-6, 0], [0, 0, 4e-6]]
//! }
//! ```
//! - `points`: the point cloud (PLY or PCD), relative to the manifest's folder.
//! - `frame`: `"world"` (points already in the model's frame; no `pose`) or `"sensor"`.
//! - `pose` (sensor frame only): `{"type": "se3", "translation": [x, y, z], "quaternion": [w, x, y, z]}`
//!   or with `"rotation_vector": [rx, ry, rz]` (axis × angle, radians) instead of the quaternion; or
//!   the planar `{"type": "se2", "x": .., "y": .., "theta": ..}` (rotation about z, radians; z is kept).
//!   The quaternion must have unit length to 1e-3 and is normalised. An se3 pose may say
//!   `"perturbation": "right"` (default: `X · Exp(ξ)`, covariance in the sensor frame) or `"left"`
//!   (`Exp(ξ) · X`, covariance in the world frame).
//! - `pose_covariance` (optional; absent = pose known exactly): 6×6 for SE(3), rows and columns
//!   ordered translation then rotation, in the pose's perturbation convention; 3×3 for SE(2) in
//!   the order x, y, θ (world-frame x and y, heading θ: the paper's equation (3)). Symmetric positive
//!   semidefinite.
//! - `point_covariance` (optional): one 3×3 sensor-frame covariance for all points, symmetric positive
//!   definite. Without it the points file's per-point `cxx … czz` are used, else `--sigma`.
//!
//! Unknown fields are refused, so a typo is an error and not a silently ignored setting.

use nalgebra::DMatrix;
use serde::Deserialize;

use super::cloud::check_covariance;
use super::error::{IoError, Location};
use crate::detector::Perturbation;
use crate::math;

/// The `format` value every scan manifest carries.
pub const MANIFEST_FORMAT: &str = "ergoscan-scan";
/// The manifest version this build reads.
pub const MANIFEST_VERSION: u32 = 1;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    format: String,
    version: u32,
    points: String,
    frame: FrameDef,
    #[serde(default)]
    pose: Option<PoseDef>,
    #[serde(default)]
    pose_covariance: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    point_covariance: Option<[[f64; 3]; 3]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum FrameDef {
    World,
    Sensor,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum PoseDef {
    Se2 {
        x: f64,
        y: f64,
        theta: f64,
    },
    Se3 {
        translation: [f64; 3],
        #[serde(default)]
        quaternion: Option<[f64; 4]>,
        #[serde(default)]
        rotation_vector: Option<[f64; 3]>,
        #[serde(default)]
        perturbation: Perturbation,
    },
}

/// A sensor pose.
#[derive(Debug, Clone, PartialEq)]
pub enum Pose {
    /// Planar pose: position `(x, y)` and heading `theta` (radians) about z.
    Se2 { x: f64, y: f64, theta: f64 },
    /// Spatial pose: `p_world = R p_sensor + t`, with `R` from the unit quaternion `[w, x, y, z]`.
    Se3 {
        translation: [f64; 3],
        quaternion: [f64; 4],
        /// How the 6×6 pose covariance perturbs the pose (the detector's [`Perturbation`]).
        perturbation: Perturbation,
    },
}

impl Pose {
    /// The rotation matrix `R` (row-major).
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        match *self {
            Pose::Se2 { theta, .. } => {
                let (s, c) = math::sin_cos(theta);
                [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            }
            Pose::Se3 { quaternion: q, .. } => {
                let [w, x, y, z] = q;
                [
                    [
                        1.0 - 2.0 * (y * y + z * z),
                        2.0 * (x * y - w * z),
                        2.0 * (x * z + w * y),
                    ],
                    [
                        2.0 * (x * y + w * z),
                        1.0 - 2.0 * (x * x + z * z),
                        2.0 * (y * z - w * x),
                    ],
                    [
                        2.0 * (x * z - w * y),
                        2.0 * (y * z + w * x),
                        1.0 - 2.0 * (x * x + y * y),
                    ],
                ]
            }
        }
    }

    /// The translation `t` (for SE(2): `(x, y, 0)`).
    pub fn translation(&self) -> [f64; 3] {
        match *self {
            Pose::Se2 { x, y, .. } => [x, y, 0.0],
            Pose::Se3 { translation, .. } => translation,
        }
    }

    /// The dimension of the pose's tangent space (3 or 6), the size of its covariance.
    pub fn dof(&self) -> usize {
        match self {
            Pose::Se2 { .. } => 3,
            Pose::Se3 { .. } => 6,
        }
    }
}

/// The frame a manifest's points are in.
#[derive(Debug, Clone, PartialEq)]
pub enum ScanFrame {
    /// Already in the model's frame.
    World,
    /// In the sensor frame at `pose`, whose covariance (3×3 or 6×6, PSD) may be absent (exact pose).
    Sensor {
        pose: Pose,
        pose_covariance: Option<DMatrix<f64>>,
    },
}

/// A parsed, checked scan manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanManifest {
    /// The points file, as written in the manifest (relative to the manifest's folder).
    pub points: String,
    pub frame: ScanFrame,
    /// One covariance for all points (in the frame of the points), if the manifest gives one.
    pub point_covariance: Option<[[f64; 3]; 3]>,
}

fn field(name: &str, path: &str, message: impl Into<String>) -> IoError {
    IoError::invalid(name, Location::Field(path.into()), message)
}

/// Parses and checks a scan manifest. `name` is its display name, for errors.
pub fn parse_manifest(text: &str, name: &str) -> Result<ScanManifest, IoError> {
    let m: ManifestFile = serde_json::from_str(text).map_err(|e| IoError::json(name, &e))?;
    if m.format != MANIFEST_FORMAT {
        return Err(field(
            name,
            "format",
            format!(
                "expected \"{MANIFEST_FORMAT}\", found \"{}\" (is this a scan manifest?)",
                m.format
            ),
        ));
    }
    if m.version != MANIFEST_VERSION {
        return Err(field(
            name,
            "version",
            format!(
                "version {} is not supported (this ergoscan reads version {MANIFEST_VERSION})",
                m.version
            ),
        ));
    }
    if m.points.trim().is_empty() {
        return Err(field(name, "points", "names no file"));
    }
    if let Some(c) = &m.point_covariance {
        check_covariance(c).map_err(|msg| IoError::Covariance {
            file: name.to_owned(),
            at: Location::Field("point_covariance".into()),
            message: msg,
        })?;
    }
    let frame = match (m.frame, m.pose) {
        (FrameDef::World, None) => {
            if m.pose_covariance.is_some() {
                return Err(field(
                    name,
                    "pose_covariance",
                    "a world-frame scan has no pose, so no pose covariance",
                ));
            }
            ScanFrame::World
        }
        (FrameDef::World, Some(_)) => {
            return Err(field(
                name,
                "pose",
                "a world-frame scan has no pose (use \"frame\": \"sensor\")",
            ));
        }
        (FrameDef::Sensor, None) => {
            return Err(field(name, "pose", "a sensor-frame scan needs a pose"));
        }
        (FrameDef::Sensor, Some(p)) => {
            let pose = pose(p, name)?;
            let pose_covariance = match m.pose_covariance {
                None => None,
                Some(rows) => Some(pose_covariance(&rows, pose.dof(), name)?),
            };
            ScanFrame::Sensor {
                pose,
                pose_covariance,
            }
        }
    };
    Ok(ScanManifest {
        points: m.points,
        frame,
        point_covariance: m.point_covariance,
    })
}

fn pose(p: PoseDef, name: &str) -> Result<Pose, IoError> {
    match p {
        PoseDef::Se2 { x, y, theta } => {
            if ![x, y, theta].iter().all(|v| v.is_finite()) {
                return Err(IoError::non_finite(
                    name,
                    Location::Field("pose".into()),
                    "a pose value",
                ));
            }
            Ok(Pose::Se2 { x, y, theta })
        }
        PoseDef::Se3 {
            translation,
            quaternion,
            rotation_vector,
            perturbation,
        } => {
            if !translation.iter().all(|v| v.is_finite()) {
                return Err(IoError::non_finite(
                    name,
                    Location::Field("pose.translation".into()),
                    "a coordinate",
                ));
            }
            let q = match (quaternion, rotation_vector) {
                (Some(q), None) => {
                    if !q.iter().all(|v| v.is_finite()) {
                        return Err(IoError::non_finite(
                            name,
                            Location::Field("pose.quaternion".into()),
                            "a component",
                        ));
                    }
                    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if (n - 1.0).abs() > 1e-3 {
                        return Err(field(
                            name,
                            "pose.quaternion",
                            format!(
                                "has length {n:.6}; a rotation needs a unit quaternion [w, x, y, z]"
                            ),
                        ));
                    }
                    q.map(|v| v / n)
                }
                (None, Some(r)) => {
                    if !r.iter().all(|v| v.is_finite()) {
                        return Err(IoError::non_finite(
                            name,
                            Location::Field("pose.rotation_vector".into()),
                            "a component",
                        ));
                    }
                    let angle = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if angle < 1e-300 {
                        [1.0, 0.0, 0.0, 0.0]
                    } else {
                        let s = math::sin(angle / 2.0) / angle;
                        [math::cos(angle / 2.0), r[0] * s, r[1] * s, r[2] * s]
                    }
                }
                _ => {
                    return Err(field(
                        name,
                        "pose",
                        "an se3 pose needs exactly one of \"quaternion\" and \"rotation_vector\"",
                    ));
                }
            };
            Ok(Pose::Se3 {
                translation,
                quaternion: q,
                perturbation,
            })
        }
    }
}

fn pose_covariance(rows: &[Vec<f64>], dof: usize, name: &str) -> Result<DMatrix<f64>, IoError> {
    let path = "pose_covariance";
    if rows.len() != dof || rows.iter().any(|r| r.len() != dof) {
        return Err(field(
            name,
            path,
            format!(
                "must be {dof}×{dof} for this pose, found {} rows of lengths {:?}",
                rows.len(),
                rows.iter().map(Vec::len).collect::<Vec<_>>()
            ),
        ));
    }
    let m = DMatrix::from_fn(dof, dof, |i, j| rows[i][j]);
    let cov_err = |message: String| IoError::Covariance {
        file: name.to_owned(),
        at: Location::Field(path.into()),
        message,
    };
    if !m.iter().all(|v| v.is_finite()) {
        return Err(IoError::non_finite(
            name,
            Location::Field(path.into()),
            "an entry",
        ));
    }
    let scale = m.amax();
    for i in 0..dof {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                return Err(cov_err(format!(
                    "entry ({i},{j}) = {} differs from ({j},{i}) = {}",
                    m[(i, j)],
                    m[(j, i)]
                )));
            }
        }
    }
    let eig = m.clone().symmetric_eigenvalues();
    if eig.min() < -1e-12 * scale.max(f64::MIN_POSITIVE) {
        return Err(IoError::Covariance {
            file: name.to_owned(),
            at: Location::Field(path.into()),
            message: format!(
                "smallest eigenvalue {:.3e} (a pose covariance must be positive semidefinite)",
                eig.min()
            ),
        });
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SE3: &str = r#"{"format": "ergoscan-scan", "version": 1, "points": "s.pcd",
      "frame": "sensor",
      "pose": {"type": "se3", "translation": [1, 2, 3], "rotation_vector": [0, 0, 1.5707963267948966]},
      "pose_covariance": [[1e-4,0,0,0,0,0],[0,1e-4,0,0,0,0],[0,0,1e-4,0,0,0],
                          [0,0,0,1e-5,0,0],[0,0,0,0,1e-5,0],[0,0,0,0,0,0]],
      "point_covariance": [[4e-6,0,0],[0,4e-6,0],[0,0,4e-6]]}"#;

    #[test]
    fn se3_manifest() {
        let m = parse_manifest(SE3, "m.json").unwrap();
        assert_eq!(m.points, "s.pcd");
        let ScanFrame::Sensor {
            pose,
            pose_covariance,
        } = &m.frame
        else {
            panic!("sensor frame expected");
        };
        // 90° about z: x → y.
        let r = pose.rotation();
        let expect = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((r[i][j] - expect[i][j]).abs() < 1e-12);
            }
        }
        assert_eq!(pose.translation(), [1.0, 2.0, 3.0]);
        assert_eq!(pose_covariance.as_ref().unwrap()[(3, 3)], 1e-5);
    }

    #[test]
    fn quaternion_and_rotation_vector_agree() {
        let q = SE3.replace(
            "\"rotation_vector\": [0, 0, 1.5707963267948966]",
            "\"quaternion\": [0.7071067811865476, 0, 0, 0.7071067811865476]",
        );
        let a = parse_manifest(SE3, "m.json").unwrap();
        let b = parse_manifest(&q, "m.json").unwrap();
        let (ScanFrame::Sensor { pose: pa, .. }, ScanFrame::Sensor { pose: pb, .. }) =
            (&a.frame, &b.frame)
        else {
            panic!("sensor frames expected");
        };
        let (ra, rb) = (pa.rotation(), pb.rotation());
        for i in 0..3 {
            for j in 0..3 {
                assert!((ra[i][j] - rb[i][j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn se2_and_world() {
        let t = r#"{"format":"ergoscan-scan","version":1,"points":"a.ply","frame":"sensor",
                    "pose":{"type":"se2","x":1,"y":2,"theta":0.5},
                    "pose_covariance":[[0.01,0,0],[0,0.01,0],[0,0,0.001]]}"#;
        let m = parse_manifest(t, "m.json").unwrap();
        assert!(matches!(
            m.frame,
            ScanFrame::Sensor {
                pose: Pose::Se2 { .. },
                ..
            }
        ));
        let w = r#"{"format":"ergoscan-scan","version":1,"points":"a.ply","frame":"world"}"#;
        assert_eq!(parse_manifest(w, "m.json").unwrap().frame, ScanFrame::World);
    }

    #[test]
    fn refusals() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "\"frame\": \"sensor\"",
                "\"frame\": \"sensor\", \"colour\": 1",
                "unknown field `colour`",
            ),
            (
                "\"version\": 1",
                "\"version\": 3",
                "field `version`: version 3 is not supported",
            ),
            ("[1, 2, 3]", "[1, 2]", "line 3"),
            (
                "\"type\": \"se3\"",
                "\"type\": \"se3\", \"quaternion\": [1,0,0,0]",
                "exactly one of",
            ),
            ("[0,0,0,0,0,0]]", "[0,0,0,0,0,-1]]", "positive semidefinite"),
            (
                "[0,4e-6,0]",
                "[0,-4e-6,0]",
                "field `point_covariance`: covariance is not symmetric positive definite",
            ),
            (
                "[1e-4,0,0,0,0,0],[0,1e-4",
                "[1e-4,0,0,0,0,0],[0,1e-4,0,0,0,0],[0,1e-4",
                "must be 6×6",
            ),
            (
                "\"frame\": \"sensor\"",
                "\"frame\": \"world\"",
                "a world-frame scan has no pose",
            ),
        ];
        for (from, to, want) in cases {
            let text = SE3.replace(from, to);
            assert_ne!(text, SE3, "case {to} did not apply");
            let msg = parse_manifest(&text, "m.json").unwrap_err().to_string();
            assert!(
                msg.starts_with("m.json: ") && msg.contains(want),
                "{to}: {msg}"
            );
        }
        let q = SE3.replace(
            "\"rotation_vector\": [0, 0, 1.5707963267948966]",
            "\"quaternion\": [2, 0, 0, 0]",
        );
        let msg = parse_manifest(&q, "m.json").unwrap_err().to_string();
        assert!(msg.contains("unit quaternion"), "{msg}");
        // A quoted value with a newline in it stays on one line (found by fuzzing).
        let t = SE3.replace("\"sensor\"", "\"sen\\nsor\"");
        let msg = parse_manifest(&t, "m.json").unwrap_err().to_string();
        assert!(
            msg.contains("unknown variant `sen\\nsor`") && !msg.contains('\n'),
            "{msg}"
        );
    }
}
