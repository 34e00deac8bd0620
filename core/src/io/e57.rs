//! E57 scans (ASTM E2807, as FARO, Leica and Trimble software writes them), through the pure-Rust
//! `e57` crate.
//!
//! An E57 file holds several scans (`data3D` entries), each with its own pose (a rotation
//! quaternion and a translation that take the scan's points to the file's common frame). Every
//! scan is read in file order, or those picked by index or name ([`E57File::select`]). Spherical
//! coordinates are turned into Cartesian ones by the crate; points without a valid Cartesian
//! position (no return, direction only) are skipped and counted. Colour is not read; intensity
//! only where a minimum is asked for ([`E57Chunks::keep_intensity_at_least`], a fraction of the
//! scan's intensity limits: weak returns dropped and counted).
//!
//! The pose is applied here, not by the crate, so that the same rotation also turns the sensor
//! noise into the model's frame: `p_world = R p + t`, `Σ_world = R Σ Rᵀ` ([`E57Scan::world_covariance`]).
//! A scan reads a chunk at a time ([`E57Chunks`]), so a 50-million-point station never needs to
//! be in memory whole.

use std::io::{Read, Seek};

use super::error::{IoError, Location};
use super::guard::guarded;
use crate::detector::Pose3;

/// Whether a name is an E57 file.
pub fn is_e57(name: &str) -> bool {
    name.to_ascii_lowercase().ends_with(".e57")
}

/// One scan of an E57 file, as its header describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct E57Scan {
    /// Its position among the file's scans (0-based).
    pub index: usize,
    /// Its name, when the file gives one.
    pub name: Option<String>,
    /// Points in the file's record count (invalid ones included).
    pub records: u64,
    /// `R` of the pose (rows), from the unit quaternion.
    pub rotation: [[f64; 3]; 3],
    /// `t` of the pose.
    pub translation: [f64; 3],
}

impl E57Scan {
    /// How the scan is shown in messages and summaries: `scan 1 "Station 2"`.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => format!("scan {} \"{n}\"", self.index),
            None => format!("scan {}", self.index),
        }
    }

    /// `p_world = R p + t`.
    #[inline]
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let (r, t) = (&self.rotation, &self.translation);
        [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])
    }

    /// `R Σ Rᵀ`, symmetrised: the sensor-frame noise `sigma` in the model's frame.
    #[allow(clippy::needless_range_loop)] // index loops read as the formula
    pub fn world_covariance(&self, sigma: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let r = &self.rotation;
        let mut rs = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rs[i][j] = (0..3).map(|k| r[i][k] * sigma[k][j]).sum();
            }
        }
        let mut out = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] = (0..3).map(|k| rs[i][k] * r[j][k]).sum();
            }
        }
        for i in 0..3 {
            for j in 0..i {
                let m = 0.5 * (out[i][j] + out[j][i]);
                out[i][j] = m;
                out[j][i] = m;
            }
        }
        out
    }
}

fn e57_error(name: &str, what: &str, e: impl std::fmt::Display) -> IoError {
    let msg: String = e
        .to_string()
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    IoError::malformed(name, Location::File, format!("{what}: {msg}"))
}

/// An open E57 file: its scans and their poses.
pub struct E57File<R: Read + Seek> {
    reader: e57::E57Reader<R>,
    clouds: Vec<e57::PointCloud>,
    scans: Vec<E57Scan>,
    name: String,
}

impl<R: Read + Seek> E57File<R> {
    /// Reads the file's header and XML section and checks every scan's pose (a quaternion of
    /// unit length to 1e-3, finite translation) and that it has Cartesian or spherical
    /// coordinates.
    pub fn new(source: R, name: &str) -> Result<Self, IoError> {
        let reader = guarded(name, "E57", || e57::E57Reader::new(source))?
            .map_err(|e| e57_error(name, "not a valid E57 file", e))?;
        let clouds = reader.pointclouds();
        let mut scans = Vec::with_capacity(clouds.len());
        for (index, pc) in clouds.iter().enumerate() {
            let at = || Location::Field(format!("data3D[{index}]"));
            let (q, t) = match &pc.transform {
                Some(tr) => (
                    [tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z],
                    [tr.translation.x, tr.translation.y, tr.translation.z],
                ),
                None => ([1.0, 0.0, 0.0, 0.0], [0.0; 3]),
            };
            let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm.is_nan() || (norm - 1.0).abs() > 1e-3 {
                return Err(IoError::invalid(
                    name,
                    at(),
                    format!("pose: the quaternion must have unit length (to 1e-3), not {norm}"),
                ));
            }
            let pose = Pose3::from_quaternion(q, t)
                .map_err(|e| IoError::invalid(name, at(), format!("pose: {e}")))?;
            if !(pc.has_cartesian() || pc.has_spherical()) {
                return Err(IoError::Unsupported {
                    file: name.to_owned(),
                    at: at(),
                    message: "the scan has neither Cartesian nor spherical coordinates".into(),
                });
            }
            scans.push(E57Scan {
                index,
                name: pc.name.clone(),
                records: pc.records,
                rotation: pose.rotation(),
                translation: t,
            });
        }
        if scans.is_empty() {
            return Err(IoError::Empty {
                file: name.to_owned(),
                what: "the E57 file (it has no scans)".into(),
            });
        }
        Ok(E57File {
            reader,
            clouds,
            scans,
            name: name.to_owned(),
        })
    }

    /// The file's scans, in file order.
    pub fn scans(&self) -> &[E57Scan] {
        &self.scans
    }

    /// The indices of the scans `picks` names (each a 0-based index or a scan's name), in the
    /// order given; every scan in file order when `picks` is empty. An unknown pick is an error
    /// listing the scans there are.
    pub fn select(&self, picks: &[String]) -> Result<Vec<usize>, IoError> {
        if picks.is_empty() {
            return Ok((0..self.scans.len()).collect());
        }
        picks
            .iter()
            .map(|p| {
                let by_name = self
                    .scans
                    .iter()
                    .position(|s| s.name.as_deref() == Some(p.as_str()));
                let by_index = p.parse::<usize>().ok().filter(|&i| i < self.scans.len());
                by_name.or(by_index).ok_or_else(|| {
                    let have: Vec<String> = self.scans.iter().map(E57Scan::label).collect();
                    IoError::invalid(
                        &self.name,
                        Location::File,
                        format!("no scan `{p}`; the file has {}", have.join(", ")),
                    )
                })
            })
            .collect()
    }

    /// The points of scan `index` (from [`E57File::scans`]), a chunk at a time, in the model's
    /// frame.
    pub fn chunks(&mut self, index: usize) -> Result<E57Chunks<'_, R>, IoError> {
        let scan = self.scans[index].clone();
        let pc = &self.clouds[index];
        let name = self.name.clone();
        let mut points = guarded(&name, "E57", || self.reader.pointcloud_simple(pc))?
            .map_err(|e| e57_error(&name, &scan.label(), e))?;
        points.apply_pose(false);
        points.intensity_to_color(false);
        points.normalize_color(false);
        points.normalize_intensity(false);
        Ok(E57Chunks {
            points,
            scan,
            name,
            read: 0,
            skipped: 0,
            has_intensity: pc.has_intensity(),
            min_intensity: None,
            dropped: 0,
        })
    }
}

/// The points of one E57 scan in the model's frame, a chunk at a time.
pub struct E57Chunks<'a, R: Read + Seek> {
    points: e57::PointCloudReaderSimple<'a, R>,
    scan: E57Scan,
    name: String,
    read: u64,
    skipped: u64,
    has_intensity: bool,
    /// Keep only points whose normalised intensity is at least this.
    min_intensity: Option<f64>,
    dropped: u64,
}

impl<R: Read + Seek> E57Chunks<'_, R> {
    /// From now on, drops the points whose intensity is below `fraction` (in `[0, 1]`) of the
    /// scan's range: the crate normalises each intensity by the scan's `intensityLimits` (or, where
    /// the file gives none, by its intensity field's type range), and a point is kept when that is
    /// at least `fraction`. Points whose intensity is marked invalid are dropped too. A scan
    /// without intensity is an error naming it (a minimum it cannot check would drop nothing).
    pub fn keep_intensity_at_least(&mut self, fraction: f64) -> Result<(), IoError> {
        if !self.has_intensity {
            return Err(IoError::invalid(
                &self.name,
                Location::Field(format!("data3D[{}]", self.scan.index)),
                format!(
                    "{} has no intensity, so no intensity minimum can apply to it",
                    self.scan.label()
                ),
            ));
        }
        self.points.normalize_intensity(true);
        self.min_intensity = Some(fraction);
        Ok(())
    }

    /// Points dropped so far for an intensity below the minimum.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The scan being read.
    pub fn scan(&self) -> &E57Scan {
        &self.scan
    }

    /// Records read so far (valid points and skipped ones).
    pub fn position(&self) -> u64 {
        self.read
    }

    /// Records without a valid Cartesian position, skipped so far.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Replaces `out` by the next at most `max` valid points, moved to the model's frame; `false`
    /// when none remain.
    pub fn next_chunk(&mut self, max: usize, out: &mut Vec<[f64; 3]>) -> Result<bool, IoError> {
        out.clear();
        let max = max.max(1);
        while out.len() < max {
            let next = guarded(&self.name, "E57", || self.points.next())?;
            let Some(point) = next else { break };
            let point = point.map_err(|e| e57_error(&self.name, &self.scan.label(), e))?;
            self.read += 1;
            match point.cartesian {
                e57::CartesianCoordinate::Valid { x, y, z } => {
                    if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                        return Err(IoError::non_finite(
                            &self.name,
                            Location::item(
                                format!("{} point", self.scan.label()),
                                self.read as usize - 1,
                            ),
                            "a coordinate",
                        ));
                    }
                    let weak = self
                        .min_intensity
                        .is_some_and(|min| !point.intensity.is_some_and(|i| f64::from(i) >= min));
                    if weak {
                        self.dropped += 1;
                        continue;
                    }
                    out.push(self.scan.to_world([x, y, z]));
                }
                _ => self.skipped += 1,
            }
        }
        Ok(!out.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    /// An E57 file with two scans: `(name, quaternion wxyz, translation, points)`.
    #[allow(clippy::type_complexity)]
    pub(crate) fn e57_bytes(scans: &[(&str, [f64; 4], [f64; 3], Vec<[f64; 3]>)]) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut w = e57::E57Writer::new(&mut buf, "guid-file").unwrap();
            for (i, (name, q, t, pts)) in scans.iter().enumerate() {
                let proto = vec![
                    e57::Record::CARTESIAN_X_F64,
                    e57::Record::CARTESIAN_Y_F64,
                    e57::Record::CARTESIAN_Z_F64,
                ];
                let mut pc = w.add_pointcloud(&format!("guid-{i}"), proto).unwrap();
                pc.set_name(Some(name.to_string()));
                pc.set_transform(Some(e57::Transform {
                    rotation: e57::Quaternion {
                        w: q[0],
                        x: q[1],
                        y: q[2],
                        z: q[3],
                    },
                    translation: e57::Translation {
                        x: t[0],
                        y: t[1],
                        z: t[2],
                    },
                }));
                for p in pts {
                    pc.add_point(vec![
                        e57::RecordValue::Double(p[0]),
                        e57::RecordValue::Double(p[1]),
                        e57::RecordValue::Double(p[2]),
                    ])
                    .unwrap();
                }
                pc.finalize().unwrap();
            }
            w.finalize().unwrap();
        }
        buf.into_inner()
    }

    #[test]
    fn every_scan_in_order_with_its_pose_and_picks_by_index_or_name() {
        let a: Vec<[f64; 3]> = (0..300).map(|i| [i as f64, 1.0, 2.0]).collect();
        let b: Vec<[f64; 3]> = (0..5).map(|i| [1.0, i as f64 * 0.5, -1.0]).collect();
        // b: 180° about z, then moved by (10, 20, 30).
        let bytes = e57_bytes(&[
            ("west", [1.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0], a.clone()),
            ("east", [0.0, 0.0, 0.0, 1.0], [10.0, 20.0, 30.0], b.clone()),
        ]);
        let mut f = E57File::new(Cursor::new(bytes), "t.e57").unwrap();
        assert_eq!(f.scans().len(), 2);
        assert_eq!(f.scans()[1].name.as_deref(), Some("east"));
        assert_eq!(f.select(&[]).unwrap(), vec![0, 1]);
        assert_eq!(f.select(&["east".into(), "0".into()]).unwrap(), vec![1, 0]);
        let e = f.select(&["north".into()]).unwrap_err().to_string();
        assert_eq!(
            e,
            "t.e57: no scan `north`; the file has scan 0 \"west\", scan 1 \"east\""
        );
        let mut out = Vec::new();
        let mut all = Vec::new();
        let mut c = f.chunks(1).unwrap();
        while c.next_chunk(2, &mut out).unwrap() {
            assert!(out.len() <= 2);
            all.extend_from_slice(&out);
        }
        let want: Vec<[f64; 3]> = b
            .iter()
            .map(|p| [10.0 - p[0], 20.0 - p[1], 30.0 + p[2]])
            .collect();
        assert_eq!(all, want);
        let mut c = f.chunks(0).unwrap();
        let mut n = 0;
        while c.next_chunk(64, &mut out).unwrap() {
            for p in &out {
                assert_eq!(*p, [a[n][0] + 0.5, 1.0, 2.0]);
                n += 1;
            }
        }
        assert_eq!(n, 300);
        // The noise turns with the scanner: R diag(1, 4, 9) Rᵀ for 180° about z is itself.
        let s = [[1.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 9.0]];
        assert_eq!(f.scans()[1].world_covariance(&s), s);
        // 90° about z swaps x and y.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = Pose3::from_quaternion([h, 0.0, 0.0, h], [0.0; 3]).unwrap();
        let turned = E57Scan {
            rotation: q.rotation(),
            ..f.scans()[0].clone()
        };
        let w = turned.world_covariance(&s);
        assert!((w[0][0] - 4.0).abs() < 1e-12 && (w[1][1] - 1.0).abs() < 1e-12);
    }

    /// A scan with a 16-bit intensity: with a minimum of half its range, only the points at or
    /// above it come back (in order, posed, for any chunk size) and the rest are counted; a scan
    /// without intensity refuses a minimum, naming the scan.
    #[test]
    fn an_intensity_minimum_drops_the_weak_returns() {
        let levels = [1000i64, 30000, 40000, 65000];
        let mut buf = Cursor::new(Vec::new());
        {
            let mut w = e57::E57Writer::new(&mut buf, "guid-file").unwrap();
            let proto = vec![
                e57::Record::CARTESIAN_X_F64,
                e57::Record::CARTESIAN_Y_F64,
                e57::Record::CARTESIAN_Z_F64,
                e57::Record::INTENSITY_U16,
            ];
            let mut pc = w.add_pointcloud("guid-0", proto).unwrap();
            pc.set_transform(Some(e57::Transform {
                rotation: e57::Quaternion {
                    w: 1.0,
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                },
                translation: e57::Translation {
                    x: 1.0,
                    y: 0.0,
                    z: 0.0,
                },
            }));
            for i in 0..100 {
                pc.add_point(vec![
                    e57::RecordValue::Double(i as f64),
                    e57::RecordValue::Double(0.0),
                    e57::RecordValue::Double(0.0),
                    e57::RecordValue::Integer(levels[i % 4]),
                ])
                .unwrap();
            }
            pc.finalize().unwrap();
            w.finalize().unwrap();
        }
        let bytes = buf.into_inner();
        let want: Vec<[f64; 3]> = (0..100)
            .filter(|i| i % 4 >= 2)
            .map(|i| [i as f64 + 1.0, 0.0, 0.0])
            .collect();
        for chunk in [1, 7, 100] {
            let mut f = E57File::new(Cursor::new(bytes.clone()), "t.e57").unwrap();
            let mut c = f.chunks(0).unwrap();
            c.keep_intensity_at_least(0.5).unwrap();
            let (mut all, mut out) = (Vec::new(), Vec::new());
            while c.next_chunk(chunk, &mut out).unwrap() {
                assert!(out.len() <= chunk);
                all.extend_from_slice(&out);
            }
            assert_eq!(all, want, "chunk {chunk}");
            assert_eq!((c.dropped(), c.position()), (50, 100));
        }
        let plain = e57_bytes(&[("west", [1.0, 0.0, 0.0, 0.0], [0.0; 3], vec![[0.0; 3]])]);
        let mut f = E57File::new(Cursor::new(plain), "p.e57").unwrap();
        let e = f
            .chunks(0)
            .unwrap()
            .keep_intensity_at_least(0.5)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "p.e57: field `data3D[0]`: scan 0 \"west\" has no intensity, so no intensity minimum \
             can apply to it"
        );
    }

    #[test]
    fn bad_files_name_the_file() {
        for bytes in [&b""[..], b"ASTM-E57 not really", &[0u8; 2048][..]] {
            let e = E57File::new(Cursor::new(bytes.to_vec()), "t.e57")
                .err()
                .unwrap()
                .to_string();
            assert!(e.starts_with("t.e57: ") && !e.contains('\n'), "{e}");
        }
        let bytes = e57_bytes(&[("s", [2.0, 0.0, 0.0, 0.0], [0.0; 3], vec![[0.0; 3]])]);
        let e = E57File::new(Cursor::new(bytes), "t.e57")
            .err()
            .unwrap()
            .to_string();
        assert!(e.starts_with("t.e57: field `data3D[0]`: pose: "), "{e}");
    }
}
