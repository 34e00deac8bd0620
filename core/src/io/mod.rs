//! Readers and writers of the files users have (issue 2). Bytes in, data out: nothing here touches
//! the filesystem, so the crate builds for WASM; the command line reads the files and passes their
//! bytes with a display name, which every error starts with.
//!
//! - Meshes ([`mesh`]): STL binary/ASCII ([`stl`]), OBJ ([`obj`]), PLY ([`ply`]) → [`Mesh`]; sampled
//!   uniformly by area into the detector's reference points ([`sampling`]).
//! - Point clouds ([`cloud`]): PLY and PCD ([`pcd`]) → [`PointCloud`] with optional normals and
//!   per-point covariances (`cxx cxy cxz cyy cyz czz`).
//! - Scanner formats (feature `lidar`, issue 12): LAS/LAZ ([`las`]) and E57 ([`e57`], several
//!   scans per file, each with its pose), read a chunk at a time from any `Read + Seek`; the
//!   beliefs also go out as LAS ([`las::write_belief_las`]).
//! - The scan manifest ([`manifest`]): a scan in the sensor frame with its pose and pose covariance;
//!   [`scan`] turns clouds and manifests into the detector's world-frame scans.
//! - The detector's inputs from bytes ([`inputs`]): a reference file (mesh or cloud) and scans (clouds
//!   or manifests, whose cloud comes from a callback), as `detect` and the viewer read them.
//! - The belief PLY ([`ply::write_belief_ply`], [`ply::read_belief_ply`]), written from a
//!   [`BeliefCloud`] or straight from the reference index ([`belief_rows`]), and the region file
//!   and summaries ([`regions`]), and the run summary ([`summary`]).

pub mod belief_rows;
pub mod cloud;
#[cfg(feature = "lidar")]
pub mod e57;
pub mod error;
#[cfg(feature = "lidar")]
pub mod guard;
pub mod inputs;
#[cfg(feature = "lidar")]
pub mod las;
pub mod manifest;
pub mod mesh;
pub mod obj;
pub mod pcd;
pub mod ply;
mod ply_records;
pub mod regions;
pub mod sampling;
pub mod scan;
pub mod stl;
pub mod summary;

pub use belief_rows::{BeliefRows, ReferenceBeliefs};
pub use cloud::{PointCloud, check_covariance, diagonal_covariance, read_point_cloud};
pub use error::{IoError, Location};
pub use mesh::{Mesh, MeshFormat, read_mesh};
pub use ply::{BeliefCloud, PlyEncoding, read_belief_ply, write_belief_ply};
pub use sampling::{SamplingReport, reference_from_cloud, sample_mesh};
pub use scan::{scan_from_cloud, scan_from_manifest};
