#![no_main]
//! PLY readers: mesh, point cloud, belief PLY.
use ergoscan_core::io::{self, MeshFormat};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = io::read_mesh(data, "f.ply", MeshFormat::Ply) {
        let _ = io::sample_mesh(&mesh, 16, 1, "f.ply");
    }
    let _ = io::read_point_cloud(data, "f.ply");
    let _ = io::read_belief_ply(data, "f.ply");
});
