#![no_main]
//! PCD reader (ascii, binary, binary_compressed).
use ergoscan_core::io;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = io::read_point_cloud(data, "f.pcd");
});
