//! The bundled example (`examples/`): the committed files are what `ergoscan_tests::example` writes
//! (regenerate with `ERGOSCAN_REGENERATE_EXAMPLES=1 cargo test -p ergoscan-tests --test
//! detect_example`), the beam mesh is closed and wound outward, and `ergoscan detect` on it finds the
//! cube where it is and nothing elsewhere.

use ergoscan_core::io::{self, MeshFormat};
use ergoscan_tests::example::{beam, beam_mesh, box_mesh, bundled_example};
use ergoscan_tests::{repo_root, run_ergoscan};

/// Signed volume by the divergence theorem: positive iff the triangles face outward.
fn signed_volume(m: &io::Mesh) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.vertices[i as usize]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

#[test]
fn beam_and_box_are_closed_and_wound_outward() {
    let m = beam_mesh(200.0, 300.0, 15.0, 2000.0);
    // Cross-section: two flanges 200 × 15 and a web 15 × 270.
    let section = 2.0 * 200.0 * 15.0 + 15.0 * 270.0;
    assert!((signed_volume(&m) - section * 2000.0).abs() < 1e-6 * section * 2000.0);
    // Surface: 2 end caps + perimeter × length; perimeter = 2·200 + 4·15 + 4·(200 − 15)/2 + 2·270.
    let perimeter = 400.0 + 60.0 + 2.0 * 185.0 + 540.0;
    assert!((m.area() - (2.0 * section + perimeter * 2000.0)).abs() < 1e-6);
    let b = box_mesh([0.0; 3], [1.0, 2.0, 3.0], false);
    assert!((signed_volume(&b) - 6.0).abs() < 1e-12);
}

#[test]
fn committed_example_files_are_what_the_generator_writes() {
    let root = repo_root();
    let regenerate = std::env::var_os("ERGOSCAN_REGENERATE_EXAMPLES").is_some();
    for (path, bytes) in bundled_example() {
        let file = root.join(path);
        if regenerate {
            std::fs::create_dir_all(file.parent().unwrap()).unwrap();
            std::fs::write(&file, &bytes).unwrap();
            println!("wrote {path} ({} bytes)", bytes.len());
            continue;
        }
        let committed = std::fs::read(&file).unwrap_or_else(|e| {
            panic!("{path}: {e} (regenerate with ERGOSCAN_REGENERATE_EXAMPLES=1)")
        });
        assert!(
            committed == bytes,
            "{path} differs from what the generator writes (regenerate with \
             ERGOSCAN_REGENERATE_EXAMPLES=1)"
        );
    }
    // And they read: the mesh, both scans.
    let stl = std::fs::read(root.join("examples/beam.stl")).unwrap();
    let mesh = io::read_mesh(&stl, "beam.stl", MeshFormat::Stl).unwrap();
    assert_eq!(mesh.triangles.len(), 36);
}

#[test]
fn detect_on_the_example_finds_the_cube() {
    let root = repo_root();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("beliefs.ply");
    let summary = tmp.path().join("summary.json");
    let run = run_ergoscan(
        &root,
        &[
            "detect",
            "--reference",
            "examples/beam.stl",
            "--points",
            &beam::REFERENCE_POINTS.to_string(),
            "--scan",
            "examples/beam-scan-1.ply",
            "examples/beam-scan-2.json",
            "--sigma",
            "40,40,40",
            // detect's default, the support neighbourhood (issue 13). It once flagged two web
            // points 24 mm past the end of the first scan (x ≈ 1224 mm): their supports held the
            // one or two points at the scan's edge, one of them 3σ out. A scan now updates a
            // reference point only where it covers its support (core/src/detector/support.rs).
            "--regions",
            "examples/beam-regions.json",
            "--out",
            out.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ],
    );
    assert_eq!(run.code, Some(0), "{}\n{}", run.stdout, run.stderr);
    println!("{}", run.stdout);
    let cloud = io::read_belief_ply(&std::fs::read(&out).unwrap(), "beliefs.ply").unwrap();
    assert_eq!(cloud.points.len(), beam::REFERENCE_POINTS);
    // Under the cube (its footprint on the top flange, 10 mm in from the edges, about one reference
    // spacing: a point nearer the edge also collects the flange points just outside): anomalous.
    let (lo, hi) = (beam::CUBE_MIN, beam::CUBE_MAX);
    let mut under = Vec::new();
    let mut far = Vec::new();
    for (p, b) in cloud.points.iter().zip(&cloud.beliefs) {
        let inside = p[0] > lo[0] + 10.0
            && p[0] < hi[0] - 10.0
            && p[1] > lo[1] + 10.0
            && p[1] < hi[1] - 10.0
            && (p[2] - beam::HEIGHT).abs() < 1e-6;
        let dist = ((p[0] - 1000.0).powi(2) + p[1].powi(2) + (p[2] - beam::HEIGHT).powi(2)).sqrt();
        if inside {
            under.push(*b);
        } else if dist > 150.0 {
            far.push(*b);
        }
    }
    let min_under = under.iter().copied().fold(1.0, f64::min);
    // Far from it (> 150 mm): no point flagged, and all but a few of the points the scans reached
    // end below the prior (0.5). About 3 % are never any scan point's nearest reference point (the
    // detector updates nearest points only; random sampling leaves some Voronoi cells small).
    let far_above = far.iter().filter(|&&b| b > 0.5).count();
    let far_unseen = far.iter().filter(|&&b| b == 0.5).count();
    println!(
        "example: {} points under the cube, min belief {min_under:.4}; {} far points, {} above \
         the prior, {far_unseen} not reached by a scan, max belief {:.3e}",
        under.len(),
        far.len(),
        far_above,
        far.iter()
            .copied()
            .filter(|&b| b != 0.5)
            .fold(0.0, f64::max)
    );
    assert!(under.len() >= 3, "{}", under.len());
    assert!(min_under > 0.9, "{under:?}");
    let far_max = far.iter().copied().fold(0.0, f64::max);
    assert!(far_max < 0.9, "a far point is flagged: {far_max}");
    assert!(
        far_above * 500 < far.len(),
        "{far_above} of {} far points above the prior",
        far.len()
    );
    assert!(
        far_unseen * 20 < far.len(),
        "{far_unseen} of {} far points unseen",
        far.len()
    );
    // The summary: one cluster at the cube; bays 2 and 3 (the cube sits on their border) anomalous.
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
    assert_eq!(s["format"], "ergoscan-detect-summary");
    let clusters = s["beliefs"]["clusters"].as_array().unwrap();
    assert_eq!(clusters.len(), 1, "{clusters:?}");
    let c = clusters[0]["centroid"].as_array().unwrap();
    assert!((c[0].as_f64().unwrap() - 1000.0).abs() < 15.0, "{c:?}");
    assert!(c[1].as_f64().unwrap().abs() < 15.0, "{c:?}");
    let regions = s["regions"].as_array().unwrap();
    let p = |i: usize| regions[i]["anomaly_probability"].as_f64().unwrap();
    assert!(p(1) > 0.9 && p(2) > 0.9, "{regions:?}");
    // Bays 1 and 4 keep points no scan reached (at the prior 0.5), so their maximum is about 0.5.
    assert!(p(0) < 0.9 && p(3) < 0.9, "{regions:?}");
    assert_eq!(regions[0]["flagged"], 0);
    assert_eq!(regions[3]["flagged"], 0);
}
