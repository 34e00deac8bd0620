#![no_main]
//! STL reader, then the sampler on whatever it accepts.
use ergoscan_core::io::{self, MeshFormat};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = io::read_mesh(data, "f.stl", MeshFormat::Stl) {
        let _ = io::sample_mesh(&mesh, 16, 1, "f.stl");
    }
});
