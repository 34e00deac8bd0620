//! Mutation fuzzing of every file reader: valid files of each format (and encoding) are mutated
//! (bit flips, interesting bytes, truncation, insertion, deletion, duplication, header numbers
//! replaced) with a seeded RNG, and every reader must return `Ok` or an `IoError` whose message starts
//! with the file's name: never panic, never hang.
//!
//! `ERGOSCAN_FUZZ_ITERS` sets the mutations per seed file (default 400, which keeps this test a few
//! seconds in debug builds); the count actually run is printed.
//!
//! The scanner formats (issue 12) have their own test: LAS 1.2, LAZ and the belief LAS 1.4 through
//! the LAS readers (one of them with `--min-intensity`'s filter, so the intensity is read too), and E57 files with two scans through the E57 reader, every scan read to the
//! end. E57 guards every 1024-byte page with a CRC-32C, so half the E57 mutants get their page
//! checksums recomputed: those reach the XML and the binary sections behind it.

use ergoscan_core::io::stl::write_binary_stl;
use ergoscan_core::io::{
    self, IoError, MeshFormat, PlyEncoding, PointCloud,
    pcd::{PcdData, write_pcd},
    ply::write_cloud_ply,
};
use ergoscan_tests::example::beam_mesh;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn iters() -> usize {
    std::env::var("ERGOSCAN_FUZZ_ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(400)
}

fn mutate(seed: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    let rounds = 1 + rng.random_range(0..4);
    for _ in 0..rounds {
        if b.is_empty() {
            b.push(rng.random());
            continue;
        }
        let at = rng.random_range(0..b.len());
        match rng.random_range(0..8) {
            0 => b[at] ^= 1 << rng.random_range(0..8),
            1 => {
                const INTERESTING: &[u8] = b"\0\xff\n \t-+.e9nN0:/#";
                b[at] = INTERESTING[rng.random_range(0..INTERESTING.len())];
            }
            2 => b.truncate(at),
            3 => {
                let n = rng.random_range(1..16);
                let ins: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                b.splice(at..at, ins);
            }
            4 => {
                let end = (at + rng.random_range(1..64)).min(b.len());
                b.drain(at..end);
            }
            5 => {
                let end = (at + rng.random_range(1..64)).min(b.len());
                let chunk = b[at..end].to_vec();
                let to = rng.random_range(0..b.len());
                b.splice(to..to, chunk);
            }
            6 => {
                // Replace a run of ASCII digits (header counts, sizes) by an extreme number.
                if let Some(s) = (at..b.len()).find(|&i| b[i].is_ascii_digit()) {
                    let e = (s..b.len())
                        .find(|&i| !b[i].is_ascii_digit())
                        .unwrap_or(b.len());
                    const NUMS: &[&[u8]] = &[
                        b"0",
                        b"1",
                        b"4294967295",
                        b"18446744073709551616",
                        b"-1",
                        b"99999999",
                    ];
                    b.splice(s..e, NUMS[rng.random_range(0..NUMS.len())].iter().copied());
                }
            }
            _ => {
                // Overwrite 4 bytes with an extreme little-endian u32 (binary counts and sizes).
                let v: u32 = [0, 1, u32::MAX, 0x7fff_ffff, 1 << 20][rng.random_range(0..5)];
                for (k, byte) in v.to_le_bytes().iter().enumerate() {
                    if at + k < b.len() {
                        b[at + k] = *byte;
                    }
                }
            }
        }
    }
    b
}

fn check<T>(result: Result<T, IoError>, name: &str) -> bool {
    match result {
        Ok(_) => true,
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with(name), "error does not name the file: {msg}");
            assert!(!msg.contains('\n'), "error is not one line: {msg}");
            false
        }
    }
}

fn cloud(n: usize) -> PointCloud {
    PointCloud {
        points: (0..n)
            .map(|i| [i as f64 * 0.25, (i % 7) as f64, -0.5 * i as f64])
            .collect(),
        normals: Some(vec![[0.0, 0.0, 1.0]; n]),
        covariances: Some(vec![[[2.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 1.5]]; n]),
    }
}

fn ascii_stl(mesh: &io::Mesh) -> Vec<u8> {
    let mut s = String::from("solid beam\n");
    for t in mesh.triangles.iter().take(12) {
        s.push_str(" facet normal 0 0 0\n  outer loop\n");
        for &v in t {
            let p = mesh.vertices[v as usize];
            s.push_str(&format!("   vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        s.push_str("  endloop\n endfacet\n");
    }
    s.push_str("endsolid beam\n");
    s.into_bytes()
}

fn obj(mesh: &io::Mesh) -> Vec<u8> {
    let mut s = String::from("# beam\n");
    for p in &mesh.vertices {
        s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for t in &mesh.triangles {
        s.push_str(&format!("f {}/1 {}//2 {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    s.into_bytes()
}

fn ply_mesh(mesh: &io::Mesh, binary: bool) -> Vec<u8> {
    let mut s = format!(
        "ply\nformat {} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        if binary { "binary_little_endian" } else { "ascii" },
        mesh.vertices.len(),
        mesh.triangles.len()
    )
    .into_bytes();
    for p in &mesh.vertices {
        if binary {
            for c in p {
                s.extend_from_slice(&(*c as f32).to_le_bytes());
            }
        } else {
            s.extend_from_slice(format!("{} {} {}\n", p[0], p[1], p[2]).as_bytes());
        }
    }
    for t in &mesh.triangles {
        if binary {
            s.push(3);
            for v in t {
                s.extend_from_slice(&(*v as i32).to_le_bytes());
            }
        } else {
            s.extend_from_slice(format!("3 {} {} {}\n", t[0], t[1], t[2]).as_bytes());
        }
    }
    s
}

#[test]
fn readers_never_panic_on_mutated_files() {
    let mut beam = beam_mesh(0.2, 0.1, 0.01, 1.0);
    beam.triangles.truncate(16);
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        ("b.stl", write_binary_stl(&beam, "fuzz")),
        ("a.stl", ascii_stl(&beam)),
        ("m.obj", obj(&beam)),
        ("ma.ply", ply_mesh(&beam, false)),
        ("mb.ply", ply_mesh(&beam, true)),
        (
            "ca.ply",
            write_cloud_ply(&cloud(6), PlyEncoding::Ascii, false),
        ),
        (
            "cl.ply",
            write_cloud_ply(&cloud(6), PlyEncoding::BinaryLittleEndian, true),
        ),
        (
            "cb.ply",
            write_cloud_ply(&cloud(6), PlyEncoding::BinaryBigEndian, false),
        ),
        ("pa.pcd", write_pcd(&cloud(6), PcdData::Ascii, false)),
        ("pb.pcd", write_pcd(&cloud(6), PcdData::Binary, true)),
        (
            "pc.pcd",
            write_pcd(&cloud(40), PcdData::BinaryCompressed, false),
        ),
    ];
    // `ERGOSCAN_FUZZ_CORPUS=DIR` also writes the seeds as a cargo-fuzz corpus (fuzz/README.md).
    if let Some(dir) = std::env::var_os("ERGOSCAN_FUZZ_CORPUS") {
        for (name, seed) in &seeds {
            let target = match name.rsplit_once('.').map(|x| x.1) {
                Some(ext) => ext,
                None => continue,
            };
            let d = std::path::Path::new(&dir).join(target);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join(name), seed).unwrap();
        }
    }
    let n = iters();
    let mut rng = ChaCha8Rng::seed_from_u64(0x0e5c);
    let (mut tried, mut accepted) = (0usize, 0usize);
    for (name, seed) in &seeds {
        // The seeds themselves are valid.
        let ok = match name.rsplit_once('.').map(|x| x.1) {
            Some("pcd") => io::read_point_cloud(seed, name).is_ok(),
            Some(_) if name.starts_with('c') => io::read_point_cloud(seed, name).is_ok(),
            _ => io::read_mesh(seed, name, MeshFormat::from_name(name).unwrap()).is_ok(),
        };
        assert!(ok, "seed {name} does not read");
        for _ in 0..n {
            let bytes = mutate(seed, &mut rng);
            tried += 1;
            let mut any = false;
            any |= check(io::read_point_cloud(&bytes, name), name);
            any |= check(io::read_belief_ply(&bytes, name), name);
            for f in [MeshFormat::Stl, MeshFormat::Obj, MeshFormat::Ply] {
                let mesh = io::read_mesh(&bytes, name, f);
                if let Ok(m) = &mesh {
                    // Whatever a reader accepts, the sampler must take or refuse cleanly.
                    check(io::sample_mesh(m, 50, 1, name), name);
                }
                any |= check(mesh, name);
            }
            accepted += any as usize;
        }
    }
    println!(
        "fuzzed {tried} mutated files ({n} per seed, {} seeds) through 6 readers: {accepted} read \
         by at least one, the rest refused with a one-line error",
        seeds.len()
    );
    assert!(tried == n * seeds.len());
}

#[test]
fn json_readers_never_panic_on_mutated_documents() {
    let manifest = br#"{"format": "ergoscan-scan", "version": 1, "points": "s.pcd", "frame": "sensor",
      "pose": {"type": "se3", "translation": [1, 2, 3], "quaternion": [1, 0, 0, 0]},
      "pose_covariance": [[1,0,0,0,0,0],[0,1,0,0,0,0],[0,0,1,0,0,0],[0,0,0,1,0,0],[0,0,0,0,1,0],[0,0,0,0,0,1]],
      "point_covariance": [[1,0,0],[0,1,0],[0,0,1]]}"#;
    let regions = br#"{"format": "ergoscan-regions", "version": 1, "regions": [
      {"name": "a", "box": {"min": [0, 0, 0], "max": [1, 1, 1]}}, {"name": "b", "indices": [0, 1]}]}"#;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = iters();
    for _ in 0..n {
        let m = mutate(manifest, &mut rng);
        let text = String::from_utf8_lossy(&m);
        check(io::manifest::parse_manifest(&text, "m.json"), "m.json");
        let r = mutate(regions, &mut rng);
        let text = String::from_utf8_lossy(&r);
        if let Ok(rs) = io::regions::parse_regions(&text, "r.json") {
            check(
                io::regions::region_members(&rs, &[[0.5; 3], [2.0; 3]], "r.json"),
                "r.json",
            );
        }
    }
    println!("fuzzed {} mutated JSON documents", 2 * n);
}

fn las_seed(compressed: bool, points: usize) -> Vec<u8> {
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(if compressed { 1 } else { 3 }).unwrap();
    b.point_format.is_compressed = compressed;
    let t = las::Transform {
        scale: 0.001,
        offset: -5.0,
    };
    b.transforms = las::Vector { x: t, y: t, z: t };
    let mut w =
        las::Writer::new(std::io::Cursor::new(Vec::new()), b.into_header().unwrap()).unwrap();
    for i in 0..points {
        w.write_point(las::Point {
            x: i as f64 * 0.01,
            y: (i % 5) as f64,
            z: -1.0 + i as f64 * 0.002,
            intensity: i as u16,
            gps_time: Some(i as f64),
            color: (!compressed).then_some(las::Color::new(1, 2, 3)),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    w.into_inner().unwrap().into_inner()
}

fn e57_seed() -> Vec<u8> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = e57::E57Writer::new(&mut buf, "fuzz-file").unwrap();
        for (s, (q, n)) in [([1.0, 0.0, 0.0, 0.0], 40), ([0.0, 0.0, 0.0, 1.0], 25)]
            .into_iter()
            .enumerate()
        {
            let proto = vec![
                e57::Record::CARTESIAN_X_F64,
                e57::Record::CARTESIAN_Y_F64,
                e57::Record::CARTESIAN_Z_F64,
                e57::Record::CARTESIAN_INVALID_STATE,
            ];
            let mut pc = w.add_pointcloud(&format!("fuzz-{s}"), proto).unwrap();
            pc.set_name(Some(format!("station {s}")));
            pc.set_transform(Some(e57::Transform {
                rotation: e57::Quaternion {
                    w: q[0],
                    x: q[1],
                    y: q[2],
                    z: q[3],
                },
                translation: e57::Translation {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
            }));
            for i in 0..n {
                pc.add_point(vec![
                    e57::RecordValue::Double(i as f64 * 0.1),
                    e57::RecordValue::Double(s as f64),
                    e57::RecordValue::Double(-(i as f64)),
                    e57::RecordValue::Integer(if i % 9 == 4 { 2 } else { 0 }),
                ])
                .unwrap();
            }
            pc.finalize().unwrap();
        }
        w.finalize().unwrap();
    }
    buf.into_inner()
}

/// CRC-32C (Castagnoli), as E57 pages carry it.
fn crc32c(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0x82F6_3B78
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Recomputes the checksum (big endian, as E57 writers store it) of every whole 1024-byte page.
fn fix_e57_pages(b: &mut [u8]) {
    for page in b.chunks_mut(1024) {
        if page.len() == 1024 {
            let c = crc32c(&page[..1020]);
            page[1020..].copy_from_slice(&c.to_be_bytes());
        }
    }
}

/// Every scan of an E57 file read to the end; `Ok(valid points)` or the first error.
fn read_e57(bytes: &[u8], name: &str) -> Result<usize, IoError> {
    let mut f = io::e57::E57File::new(std::io::Cursor::new(bytes.to_vec()), name)?;
    let mut n = 0;
    let mut buf = Vec::new();
    for i in f.select(&[])? {
        let mut c = f.chunks(i)?;
        while c.next_chunk(16, &mut buf)? {
            n += buf.len();
        }
    }
    Ok(n)
}

/// A LAS/LAZ file read in chunks with `--min-intensity 0.0002`'s filter (kept: intensity ≥
/// 13.1, so its intensity is read too); `Ok(points kept)` or the first error.
fn read_las_strong(bytes: &[u8], name: &str) -> Result<usize, IoError> {
    let mut c = io::las::LasChunks::new(std::io::Cursor::new(bytes.to_vec()), name)?;
    c.keep_intensity_at_least(0.0002);
    let (mut n, mut buf) = (0, Vec::new());
    while c.next_chunk(16, &mut buf)? {
        n += buf.len();
    }
    Ok(n)
}

#[test]
fn scanner_readers_never_panic_on_mutated_files() {
    // a panic the readers catch prints nothing, as in the binary
    io::guard::install_quiet_panic_hook();
    let belief = io::BeliefCloud {
        points: vec![[0.0, 1.0, 2.0], [3.0, -4.0, 5.5], [1e3, 0.0, -1e3]],
        normals: vec![[0.0, 0.0, 1.0]; 3],
        beliefs: vec![0.5, 0.01, 0.99],
        entropies: vec![0.69, 0.05, 0.05],
    };
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        ("s.las", las_seed(false, 30)),
        ("s.laz", las_seed(true, 60)),
        ("b.las", io::las::write_belief_las(&belief).unwrap()),
        ("s.e57", e57_seed()),
    ];
    if let Some(dir) = std::env::var_os("ERGOSCAN_FUZZ_CORPUS") {
        for (name, seed) in &seeds {
            let target = if name.ends_with(".e57") { "e57" } else { "las" };
            let d = std::path::Path::new(&dir).join(target);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join(name), seed).unwrap();
        }
    }
    assert_eq!(
        io::read_point_cloud(&seeds[0].1, "s.las")
            .unwrap()
            .points
            .len(),
        30
    );
    assert_eq!(
        io::read_point_cloud(&seeds[1].1, "s.laz")
            .unwrap()
            .points
            .len(),
        60
    );
    assert_eq!(
        io::las::read_belief_las(&seeds[2].1, "b.las")
            .unwrap()
            .beliefs,
        belief.beliefs
    );
    // intensities 0, 1, ..., 29 and 0, ..., 59: those from 14 are kept
    assert_eq!(read_las_strong(&seeds[0].1, "s.las").unwrap(), 16);
    assert_eq!(read_las_strong(&seeds[1].1, "s.laz").unwrap(), 46);
    // 65 records, 7 of them without a valid position (cartesianInvalidState 2)
    assert_eq!(read_e57(&seeds[3].1, "s.e57").unwrap(), 65 - 7);
    let n = iters();
    let mut rng = ChaCha8Rng::seed_from_u64(0x1a5);
    let (mut tried, mut accepted) = (0usize, 0usize);
    for (name, seed) in &seeds {
        for m in 0..n {
            let mut bytes = mutate(seed, &mut rng);
            tried += 1;
            let ok = if name.ends_with(".e57") {
                if m % 2 == 0 {
                    fix_e57_pages(&mut bytes);
                }
                check(read_e57(&bytes, name), name)
            } else {
                let a = check(io::read_point_cloud(&bytes, name), name);
                let b = check(io::las::read_belief_las(&bytes, name), name);
                let c = check(read_las_strong(&bytes, name), name);
                a || b || c
            };
            accepted += ok as usize;
        }
    }
    println!(
        "fuzzed {tried} mutated scanner files ({n} per seed: LAS 1.2, LAZ, belief LAS 1.4, E57 \
         with two scans) through 4 readers (LAS also with an intensity minimum): {accepted} read, the rest refused with a one-line error"
    );
    assert_eq!(tried, n * seeds.len());
}
