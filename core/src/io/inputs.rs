//! The detector's inputs from bytes, as `ergoscan detect` and the viewer both read them: a
//! reference (a mesh sampled into points, or a point cloud used as it is) and scans (a cloud in the
//! model's frame, or a scan manifest whose cloud is fetched through a callback: from the disk next
//! to the manifest, or from the files dropped with it).

use crate::detector::{ReferenceModel, Scan};

use super::error::{IoError, Location};
use super::manifest::{ScanFrame, parse_manifest};
use super::mesh::{MeshFormat, read_mesh};
use super::ply::ply_has_faces;
use super::read_point_cloud;
use super::sampling::{reference_from_cloud, sample_mesh};
use super::scan::{scan_from_cloud, scan_from_manifest};
use super::summary::ReferenceSummary;

/// Whether a reference file is a point cloud (PCD, or PLY without faces) rather than a mesh.
pub fn reference_is_cloud(name: &str, bytes: &[u8]) -> bool {
    let lower = name.to_ascii_lowercase();
    lower.ends_with(".pcd") || (lower.ends_with(".ply") && !ply_has_faces(bytes))
}

/// Whether a file is a scan manifest (JSON with `"format": "ergoscan-scan"`).
pub fn is_manifest(name: &str, bytes: &[u8]) -> bool {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(512)]);
    name.to_ascii_lowercase().ends_with(".json") && head.contains("\"ergoscan-scan\"")
}

/// The reference model of a file: a point cloud as it is, a mesh sampled uniformly by area into
/// `points` points from `seed`; with what was read, for the summary.
pub fn read_reference(
    bytes: &[u8],
    name: &str,
    points: usize,
    seed: u64,
) -> Result<(ReferenceModel, ReferenceSummary), IoError> {
    if reference_is_cloud(name, bytes) {
        let cloud = read_point_cloud(bytes, name)?;
        let model = reference_from_cloud(cloud, name)?;
        let summary = ReferenceSummary {
            file: name.to_owned(),
            kind: "points".into(),
            points: model.points.len(),
            triangles: None,
            degenerate_triangles: None,
            area: None,
            seed: None,
        };
        return Ok((model, summary));
    }
    let format = MeshFormat::detect(name, bytes)?;
    let mesh = read_mesh(bytes, name, format)?;
    let (model, rep) = sample_mesh(&mesh, points, seed, name)?;
    let summary = ReferenceSummary {
        file: name.to_owned(),
        kind: "mesh".into(),
        points: model.points.len(),
        triangles: Some(rep.triangles),
        degenerate_triangles: Some(rep.degenerate),
        area: Some(rep.area),
        seed: Some(seed),
    };
    Ok((model, summary))
}

/// A scan read from its file, and the frame its points were given in (`world` or `sensor`).
pub struct ScanInput {
    pub scan: Scan,
    pub frame: &'static str,
}

/// Reads one scan: a point cloud in the model's frame, or a manifest whose points file (its
/// `points` field, as written) `points_file` returns as (display name, bytes) or a reason it
/// cannot. `sigma` is the shared sensor covariance for points that have none.
pub fn read_scan(
    bytes: &[u8],
    name: &str,
    sigma: Option<[[f64; 3]; 3]>,
    points_file: impl FnOnce(&str) -> Result<(String, Vec<u8>), String>,
) -> Result<ScanInput, IoError> {
    if !name.to_ascii_lowercase().ends_with(".json") {
        let cloud = read_point_cloud(bytes, name)?;
        let scan = scan_from_cloud(cloud, sigma, name)?;
        return Ok(ScanInput {
            scan,
            frame: "world",
        });
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        IoError::invalid(
            name,
            Location::File,
            "a scan manifest must be UTF-8 JSON text",
        )
    })?;
    let manifest = parse_manifest(text, name)?;
    let (points_name, points_bytes) = points_file(&manifest.points)
        .map_err(|e| IoError::invalid(name, Location::Field("points".into()), e))?;
    let cloud = read_point_cloud(&points_bytes, &points_name)?;
    let frame = match manifest.frame {
        ScanFrame::World => "world",
        ScanFrame::Sensor { .. } => "sensor",
    };
    let scan = scan_from_manifest(&manifest, cloud, sigma, name, &points_name)?;
    Ok(ScanInput { scan, frame })
}

/// The points file a manifest names (its `points` field), or `None` when `bytes` is no manifest.
pub fn manifest_points(bytes: &[u8], name: &str) -> Option<String> {
    let text = std::str::from_utf8(bytes).ok()?;
    parse_manifest(text, name).ok().map(|m| m.points)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CLOUD: &[u8] = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    const MESH: &[u8] = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

    #[test]
    fn a_ply_with_faces_is_sampled_and_one_without_is_used_as_it_is() {
        let (m, s) = read_reference(MESH, "tri.ply", 50, 7).unwrap();
        assert_eq!((m.points.len(), s.kind.as_str()), (50, "mesh"));
        assert_eq!(s.area, Some(0.5));
        let with_normals = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n0 0 0 0 0 1\n1 0 0 0 0 1\n";
        let (m, s) = read_reference(with_normals, "pts.ply", 50, 7).unwrap();
        assert_eq!((m.points.len(), s.kind.as_str()), (2, "points"));
        let e = read_reference(CLOUD, "pts.ply", 50, 7)
            .err()
            .unwrap()
            .to_string();
        assert!(e.starts_with("pts.ply: ") && e.contains("nx"), "{e}");
    }

    #[test]
    fn a_manifest_takes_its_cloud_from_the_callback_and_names_the_field_when_it_cannot() {
        let manifest = br#"{"format":"ergoscan-scan","version":1,"points":"pts.ply","frame":"world","point_covariance":[[1,0,0],[0,1,0],[0,0,1]]}"#;
        assert!(is_manifest("s.json", manifest));
        assert!(!is_manifest(
            "s.json",
            b"{\"format\":\"ergoscan-scenario\"}"
        ));
        assert_eq!(
            manifest_points(manifest, "s.json").as_deref(),
            Some("pts.ply")
        );
        let scan = read_scan(manifest, "s.json", None, |p| {
            assert_eq!(p, "pts.ply");
            Ok(("dir/pts.ply".into(), CLOUD.to_vec()))
        })
        .unwrap();
        assert_eq!((scan.scan.len(), scan.frame), (3, "world"));
        let e = read_scan(manifest, "s.json", None, |_| {
            Err("not dropped with it".into())
        })
        .err()
        .unwrap()
        .to_string();
        assert_eq!(e, "s.json: field `points`: not dropped with it");
    }
}
