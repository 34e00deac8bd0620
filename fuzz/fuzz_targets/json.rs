#![no_main]
//! Scan manifests and region files.
use ergoscan_core::io::{manifest, regions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = manifest::parse_manifest(&text, "m.json");
    if let Ok(r) = regions::parse_regions(&text, "r.json") {
        let _ = regions::region_members(&r, &[[0.0; 3], [1.0; 3]], "r.json");
    }
});
