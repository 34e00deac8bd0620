//! Bad input to `ergoscan detect`: every case exits with code 2, prints exactly one line on stderr
//! (`error: ` and then the file or flag at fault and what is wrong), does not panic, and leaves the
//! output file as it was (absent, or an older file untouched).

use std::path::Path;

use ergoscan_core::io::pcd::{PcdData, write_pcd};
use ergoscan_core::io::ply::write_cloud_ply;
use ergoscan_core::io::stl::write_binary_stl;
use ergoscan_core::io::{Mesh, PlyEncoding, PointCloud};
use ergoscan_tests::example::{beam_mesh, simulate_surface};
use ergoscan_tests::run_ergoscan;

const SENTINEL: &[u8] = b"an older output that must survive\n";

struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    /// A folder with a valid reference (`ref.stl`), a valid scan (`scan.ply`, 300 points) and an
    /// older output `out.ply`.
    fn new() -> Case {
        let dir = tempfile::tempdir().unwrap();
        let beam = beam_mesh(200.0, 300.0, 15.0, 400.0);
        std::fs::write(dir.path().join("ref.stl"), write_binary_stl(&beam, "beam")).unwrap();
        let pts = simulate_surface(&beam, 1.0 / 1000.0, 3.0, 5, |_| true);
        std::fs::write(
            dir.path().join("scan.ply"),
            write_cloud_ply(&cloud(pts), PlyEncoding::BinaryLittleEndian, false),
        )
        .unwrap();
        std::fs::write(dir.path().join("out.ply"), SENTINEL).unwrap();
        Case { dir }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    /// The points of the valid scan, `scan.ply`.
    fn scan_points(&self) -> Vec<[f64; 3]> {
        ergoscan_core::io::read_point_cloud(
            &std::fs::read(self.path().join("scan.ply")).unwrap(),
            "scan.ply",
        )
        .unwrap()
        .points
    }

    fn write(&self, name: &str, bytes: impl AsRef<[u8]>) {
        std::fs::write(self.path().join(name), bytes).unwrap();
    }

    /// Runs `detect` with the default valid files, `extra` flags appended (a later flag of the same
    /// name replaces nothing: we build the whole list here).
    fn fails(&self, args: &[&str], want: &[&str]) {
        let mut all = vec!["detect"];
        if !args.contains(&"--points") {
            all.extend(["--points", "500"]);
        }
        if !args.contains(&"--reference") {
            all.extend(["--reference", "ref.stl"]);
        }
        if !args.contains(&"--scan") {
            all.extend(["--scan", "scan.ply"]);
        }
        if !args.contains(&"--sigma") {
            all.extend(["--sigma", "9,9,9"]);
        }
        all.extend(args);
        all.extend(["--out", "out.ply", "--summary", "summary.json"]);
        let run = run_ergoscan(self.path(), &all);
        let ctx = format!(
            "args {all:?}\nstdout: {}\nstderr: {}",
            run.stdout, run.stderr
        );
        let line = run.assert_one_line_error(want, &format!("args {all:?}"));
        assert_eq!(
            std::fs::read(self.path().join("out.ply")).unwrap(),
            SENTINEL,
            "output touched: {ctx}"
        );
        assert!(!self.path().join("summary.json").exists(), "{ctx}");
        // No temporary file left behind.
        for e in std::fs::read_dir(self.path()).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.starts_with(".ergoscan-"), "left {name}: {ctx}");
        }
        println!("{line}");
    }
}

fn cloud(points: Vec<[f64; 3]>) -> PointCloud {
    PointCloud {
        points,
        normals: None,
        covariances: None,
    }
}

#[test]
fn the_valid_case_works() {
    let c = Case::new();
    let run = run_ergoscan(
        c.path(),
        &[
            "detect",
            "--reference",
            "ref.stl",
            "--points",
            "500",
            "--scan",
            "scan.ply",
            "--sigma",
            "9,9,9",
            "--out",
            "out.ply",
            "--json",
        ],
    );
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let s: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(s["reference"]["points"], 500);
    assert_ne!(std::fs::read(c.path().join("out.ply")).unwrap(), SENTINEL);
}

#[test]
fn malformed_and_truncated_files() {
    let c = Case::new();
    let stl = std::fs::read(c.path().join("ref.stl")).unwrap();
    c.write("short.stl", &stl[..stl.len() - 30]);
    c.fails(
        &["--reference", "short.stl"],
        &["short.stl", "truncated", "triangle 35"],
    );
    c.write(
        "bad.stl",
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n",
    );
    c.fails(
        &["--reference", "bad.stl"],
        &["bad.stl: line 4", "expected a number"],
    );
    c.write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    c.fails(
        &["--reference", "bad.obj"],
        &["bad.obj: line 4", "out of range"],
    );
    c.write(
        "bad-ref.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 0\n",
    );
    c.fails(
        &["--reference", "bad-ref.ply"],
        &[
            "bad-ref.ply",
            "truncated",
            "3 `vertex` elements, the file holds 2",
        ],
    );
    let scan = std::fs::read(c.path().join("scan.ply")).unwrap();
    c.write("short.ply", &scan[..scan.len() - 7]);
    c.fails(&["--scan", "short.ply"], &["short.ply", "truncated"]);
    c.write(
        "text.ply",
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
         property float z\nend_header\n1 2 3\n4 five 6\n",
    );
    c.fails(&["--scan", "text.ply"], &["text.ply: line 9"]);
    c.write("garbage.ply", "plx\n\x00\x01");
    c.fails(&["--scan", "garbage.ply"], &["garbage.ply"]);
    let pts: Vec<[f64; 3]> = (0..50).map(|i| [i as f64, 0.0, 300.0]).collect();
    let pcd = write_pcd(&cloud(pts), PcdData::Binary, false);
    c.write("short.pcd", &pcd[..pcd.len() - 100]);
    c.fails(
        &["--scan", "short.pcd"],
        &["short.pcd", "truncated", "point 45 is incomplete"],
    );
    c.write(
        "missing-z.pcd",
        "FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n1 2\n",
    );
    c.fails(&["--scan", "missing-z.pcd"], &["missing-z.pcd", "`z`"]);
    c.fails(&["--scan", "nowhere.ply"], &["nowhere.ply: cannot read"]);
    c.write("scan.xyz", "1 2 3\n");
    c.fails(&["--scan", "scan.xyz"], &["scan.xyz: unknown file format"]);
}

#[test]
fn meshes_without_triangles() {
    let c = Case::new();
    c.write("empty.stl", write_binary_stl(&Mesh::default(), "empty"));
    c.fails(
        &["--reference", "empty.stl"],
        &["empty.stl", "no triangles"],
    );
    let flat = Mesh {
        vertices: vec![[0.0; 3], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]],
        triangles: vec![[0, 1, 2], [0, 0, 1]],
    };
    c.write("flat.stl", write_binary_stl(&flat, "flat"));
    c.fails(
        &["--reference", "flat.stl"],
        &["flat.stl", "no triangles of non-zero area", "2 triangles"],
    );
    c.write("points.obj", "v 0 0 0\nv 1 0 0\n");
    c.fails(
        &["--reference", "points.obj"],
        &["points.obj", "no triangles"],
    );
}

#[test]
fn non_finite_coordinates() {
    let c = Case::new();
    let mut pts: Vec<[f64; 3]> = (0..50).map(|i| [i as f64, 0.0, 300.0]).collect();
    pts[17][1] = f64::NAN;
    c.write(
        "nan.ply",
        write_cloud_ply(&cloud(pts.clone()), PlyEncoding::BinaryBigEndian, false),
    );
    c.fails(
        &["--scan", "nan.ply"],
        &["nan.ply: vertex 17", "not finite"],
    );
    pts[17][1] = f64::INFINITY;
    c.write(
        "inf.pcd",
        write_pcd(&cloud(pts), PcdData::BinaryCompressed, false),
    );
    c.fails(&["--scan", "inf.pcd"], &["inf.pcd: point 17", "not finite"]);
    let mut beam = beam_mesh(200.0, 300.0, 15.0, 400.0);
    beam.vertices[5][2] = f64::INFINITY;
    c.write("inf.stl", write_binary_stl(&beam, "inf"));
    c.fails(
        &["--reference", "inf.stl"],
        &["inf.stl: triangle", "not finite"],
    );
    c.write("nan.obj", "v 0 0 0\nv 1 0 NaN\nv 0 1 0\nf 1 2 3\n");
    c.fails(
        &["--reference", "nan.obj"],
        &["nan.obj: line 2", "not finite"],
    );
}

#[test]
fn covariances_that_are_not_spd() {
    let c = Case::new();
    let n = 50;
    let pts: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, 0.0, 300.0]).collect();
    let mut covs = vec![[[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 4.0]]; n];
    covs[3] = [[1.0, 3.0, 0.0], [3.0, 1.0, 0.0], [0.0, 0.0, 1.0]]; // eigenvalues 4, -2, 1
    let bad = PointCloud {
        points: pts.clone(),
        normals: None,
        covariances: Some(covs),
    };
    c.write("cov.ply", write_cloud_ply(&bad, PlyEncoding::Ascii, false));
    c.fails(
        &["--scan", "cov.ply"],
        &["cov.ply: vertex 3", "not symmetric positive definite"],
    );
    c.fails(&["--sigma", "9,0,9"], &["--sigma", "> 0"]);
    c.fails(&["--sigma", "9,-1,9"], &["--sigma"]);
    c.fails(&["--sigma", "9,nan,9"], &["--sigma"]);
    c.write(
        "pts.ply",
        write_cloud_ply(&cloud(pts), PlyEncoding::Ascii, false),
    );
    c.write(
        "pose.json",
        r#"{"format": "ergoscan-scan", "version": 1, "points": "pts.ply", "frame": "sensor",
            "pose": {"type": "se2", "x": 0, "y": 0, "theta": 0},
            "pose_covariance": [[1, 2, 0], [2, 1, 0], [0, 0, 1]]}"#,
    );
    c.fails(
        &["--scan", "pose.json"],
        &["pose.json: field `pose_covariance`", "semidefinite"],
    );
    c.write(
        "pointcov.json",
        r#"{"format": "ergoscan-scan", "version": 1, "points": "pts.ply", "frame": "world",
            "point_covariance": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}"#,
    );
    c.fails(
        &["--scan", "pointcov.json"],
        &["pointcov.json: field `point_covariance`"],
    );
    c.write(
        "nocov.ply",
        write_cloud_ply(&cloud(vec![[0.0; 3]; 10]), PlyEncoding::Ascii, false),
    );
    let run = run_ergoscan(
        c.path(),
        &[
            "detect",
            "--reference",
            "ref.stl",
            "--scan",
            "nocov.ply",
            "--out",
            "out.ply",
        ],
    );
    assert_eq!(run.code, Some(2));
    assert!(
        run.stderr
            .contains("nocov.ply: the scan has no covariance: give --sigma"),
        "{}",
        run.stderr
    );
}

#[test]
fn parameters_out_of_range() {
    let c = Case::new();
    c.write(
        "tiny.ply",
        write_cloud_ply(
            &cloud(vec![
                [0.0, 0.0, 300.0],
                [1.0, 0.0, 300.0],
                [2.0, 0.0, 300.0],
            ]),
            PlyEncoding::Ascii,
            false,
        ),
    );
    c.fails(
        &["--scan", "tiny.ply", "--neighbourhood", "scan", "--k", "5"],
        &[
            "tiny.ply",
            "`k` = 5 is larger than the scan, which has 3 points",
        ],
    );
    c.fails(&["--k", "0"], &["--k must be at least 1"]);
    c.fails(
        &["--radius", "0"],
        &["--radius must be a finite number > 0"],
    );
    c.fails(
        &["--neighbourhood", "scan", "--radius", "5"],
        &["--radius applies to --neighbourhood support"],
    );
    c.fails(
        &["--neighbourhood", "reference", "--hypothesis", "inward"],
        &["--hypothesis inward needs --neighbourhood support"],
    );
    c.fails(
        &["--epsilon", "0"],
        &["--epsilon must be a finite number > 0, got 0"],
    );
    c.fails(&["--epsilon", "-1.5"], &["--epsilon", "-1.5"]);
    c.fails(&["--epsilon", "inf"], &["--epsilon"]);
    c.fails(&["--prior", "1.5"], &["--prior must be in [0, 1], got 1.5"]);
    c.fails(&["--prior", "-0.1"], &["--prior", "-0.1"]);
    c.fails(&["--prior", "NaN"], &["--prior"]);
    c.fails(&["--smoothing", "-1"], &["--smoothing"]);
    c.fails(&["--dof-per-point", "0"], &["--dof-per-point"]);
    c.fails(&["--points", "0"], &["--points"]);
}

#[test]
fn manifests_and_region_files() {
    let c = Case::new();
    c.write(
        "typo.json",
        r#"{"format": "ergoscan-scan", "version": 1, "points": "scan.ply", "frame": "world",
            "point_covarience": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}"#,
    );
    c.fails(
        &["--scan", "typo.json"],
        &[
            "typo.json: line 2, column",
            "unknown field `point_covarience`",
        ],
    );
    c.write(
        "lost.json",
        r#"{"format": "ergoscan-scan", "version": 1, "points": "gone.pcd", "frame": "world"}"#,
    );
    c.fails(
        &["--scan", "lost.json"],
        &["lost.json: field `points`: cannot read", "gone.pcd"],
    );
    c.write(
        "regions.json",
        r#"{"format": "ergoscan-regions", "version": 1, "regions": [
            {"name": "far away", "box": {"min": [5000, 5000, 5000], "max": [6000, 6000, 6000]}}]}"#,
    );
    c.fails(
        &["--regions", "regions.json"],
        &["regions.json", "\"far away\" holds no reference points"],
    );
    c.write(
        "broken.json",
        r#"{"format": "ergoscan-regions", "version": 1, "regions": [ }"#,
    );
    c.fails(
        &["--regions", "broken.json"],
        &["broken.json: line 1, column"],
    );
}

/// Points as LAS 1.2, point format 0, on a grid of 0.001 (the beam is in millimetres).
fn las_file(points: &[[f64; 3]]) -> Vec<u8> {
    las_file_with(points, |_| 0)
}

/// [`las_file`] with point `i`'s intensity `intensity(i)`.
fn las_file_with(points: &[[f64; 3]], intensity: impl Fn(usize) -> u16) -> Vec<u8> {
    let mut b = las::Builder::from((1, 2));
    let t = las::Transform {
        scale: 0.001,
        offset: 0.0,
    };
    b.transforms = las::Vector { x: t, y: t, z: t };
    let mut w =
        las::Writer::new(std::io::Cursor::new(Vec::new()), b.into_header().unwrap()).unwrap();
    for (i, p) in points.iter().enumerate() {
        w.write_point(las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            intensity: intensity(i),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    w.into_inner().unwrap().into_inner()
}

/// The points as an E57 file with one scan named "north", identity pose.
fn e57_file(points: &[[f64; 3]]) -> Vec<u8> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = e57::E57Writer::new(&mut buf, "bad-input").unwrap();
        let proto = vec![
            e57::Record::CARTESIAN_X_F64,
            e57::Record::CARTESIAN_Y_F64,
            e57::Record::CARTESIAN_Z_F64,
        ];
        let mut pc = w.add_pointcloud("scan-0", proto).unwrap();
        pc.set_name(Some("north".into()));
        for p in points {
            pc.add_point(p.iter().map(|&v| e57::RecordValue::Double(v)).collect())
                .unwrap();
        }
        pc.finalize().unwrap();
        w.finalize().unwrap();
    }
    buf.into_inner()
}

#[test]
fn scanner_formats() {
    let c = Case::new();
    let scan = c.scan_points();
    let las = las_file(&scan);
    let e57 = e57_file(&scan);
    c.write("scan.las", &las);
    c.write("scan.e57", &e57);
    let n = scan.len();
    // The valid files work, with the LAS output beside the PLY.
    for (scan, extra) in [("scan.las", None), ("scan.e57", Some("north"))] {
        let mut args = vec!["detect", "--reference", "ref.stl", "--points", "500"];
        args.extend([
            "--scan",
            scan,
            "--sigma",
            "9",
            "--out",
            "ok.ply",
            "--out-las",
            "ok.las",
        ]);
        if let Some(pick) = extra {
            args.extend(["--e57-scan", pick]);
        }
        let run = run_ergoscan(c.path(), &args);
        assert_eq!(run.code, Some(0), "{scan}: {}", run.stderr);
        assert!(
            run.stdout.contains(&format!("{n} points")),
            "{}",
            run.stdout
        );
        let back = ergoscan_core::io::las::read_belief_las(
            &std::fs::read(c.path().join("ok.las")).unwrap(),
            "ok.las",
        )
        .unwrap();
        assert_eq!(back.beliefs.len(), 500);
    }
    c.write("short.las", &las[..las.len() - 11]);
    c.fails(&["--scan", "short.las"], &["short.las", "truncated"]);
    c.write("garbage.las", "LASF and then nothing a reader could use");
    c.fails(&["--scan", "garbage.las"], &["garbage.las"]);
    c.write("empty.laz", "");
    c.fails(&["--scan", "empty.laz"], &["empty.laz"]);
    c.write("short.e57", &e57[..e57.len() / 2]);
    c.fails(&["--scan", "short.e57"], &["short.e57"]);
    c.write("garbage.e57", [0u8; 4096]);
    c.fails(&["--scan", "garbage.e57"], &["garbage.e57"]);
    c.fails(
        &["--scan", "scan.e57", "--e57-scan", "south"],
        &["scan.e57: no scan `south`; the file has scan 0 \"north\""],
    );
    c.fails(
        &["--e57-scan", "0"],
        &["--e57-scan", "no --scan file ends in .e57"],
    );
    c.fails(
        &["--scan", "scan.las", "--out-las", "b.txt"],
        &["--out-las b.txt", ".las"],
    );
    c.fails(&["--scan", "scan.las", "--chunk", "0"], &["--chunk"]);
    c.fails(
        &["--scan", "scan.las", "--min-intensity", "1.5"],
        &["--min-intensity must be in [0, 1], got 1.5"],
    );
    c.fails(
        &["--min-intensity", "0.5"],
        &["scan.ply: --min-intensity reads the intensity of LAS, LAZ and E57 scans"],
    );
    c.fails(
        &["--scan", "scan.e57", "--min-intensity", "0.5"],
        &["scan.e57", "scan 0 \"north\" has no intensity"],
    );
    // LAS and E57 carry no covariance: --sigma is needed.
    for scan in ["scan.las", "scan.e57"] {
        let run = run_ergoscan(
            c.path(),
            &[
                "detect",
                "--reference",
                "ref.stl",
                "--points",
                "500",
                "--scan",
                scan,
                "--out",
                "out.ply",
            ],
        );
        run.assert_one_line_error(&[scan, "--sigma"], scan);
        assert_eq!(std::fs::read(c.path().join("out.ply")).unwrap(), SENTINEL);
    }
}

/// `--min-intensity` on a real LAS file: the scan's own points at a strong intensity and, among
/// them, 40 weak returns 20 mm outside the beam (stray points that would flag it). With a minimum
/// of half the range the weak ones are dropped and counted, and the beliefs are those of the scan
/// without them, to the byte; without the minimum they count, and the beliefs differ.
#[test]
fn an_intensity_minimum_drops_weak_returns_from_a_las_scan() {
    let c = Case::new();
    let scan = c.scan_points();
    let mut mixed = Vec::new();
    let mut weak = Vec::new();
    for (i, p) in scan.iter().enumerate() {
        mixed.push(*p);
        weak.push(false);
        if i % 7 == 0 && weak.iter().filter(|&&w| w).count() < 40 {
            mixed.push([p[0], p[1], p[2] + 20.0]);
            weak.push(true);
        }
    }
    assert_eq!(weak.iter().filter(|&&w| w).count(), 40);
    c.write("clean.las", las_file_with(&scan, |_| 60_000));
    c.write(
        "mixed.las",
        las_file_with(&mixed, |i| if weak[i] { 900 } else { 60_000 }),
    );
    let detect = |scan: &str, out: &str, extra: &[&str]| {
        let mut args = vec![
            "detect",
            "--reference",
            "ref.stl",
            "--points",
            "500",
            "--sigma",
            "9",
            "--scan",
            scan,
            "--out",
            out,
            "--summary",
            "summary.json",
        ];
        args.extend_from_slice(extra);
        let run = run_ergoscan(c.path(), &args);
        assert_eq!(run.code, Some(0), "{scan} {extra:?}: {}", run.stderr);
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(c.path().join("summary.json")).unwrap()).unwrap();
        let bytes = std::fs::read(c.path().join(out)).unwrap();
        (run.stdout, summary["scans"][0].clone(), bytes)
    };
    let (_, clean_scan, clean) = detect("clean.las", "clean.ply", &[]);
    assert!(clean_scan.get("below_min_intensity").is_none());
    let (stdout, kept_scan, kept) = detect("mixed.las", "kept.ply", &["--min-intensity", "0.5"]);
    assert_eq!(kept_scan["below_min_intensity"], 40);
    assert_eq!(kept_scan["points"], scan.len());
    assert!(
        stdout.contains(&format!(
            "{} points (40 below --min-intensity dropped)",
            scan.len()
        )),
        "{stdout}"
    );
    assert!(
        kept == clean,
        "the weak returns dropped: the clean scan's beliefs"
    );
    let (_, all_scan, all) = detect("mixed.las", "all.ply", &[]);
    assert_eq!(all_scan["points"], mixed.len());
    assert!(all != clean, "counted, the weak returns change the beliefs");
}

/// `ergoscan detect ... | head -1`: when the reader of its output has gone, the run goes on,
/// writes its file and exits 0 without a word (as `chain` did already), instead of a panic and
/// its backtrace at the first line printed. A full disk on stdout is still an error.
#[cfg(unix)]
#[test]
fn a_closed_output_pipe_is_not_an_error() {
    use std::process::{Command, Stdio};
    let c = Case::new();
    let args = [
        "detect",
        "--reference",
        "ref.stl",
        "--points",
        "500",
        "--scan",
        "scan.ply",
        "--sigma",
        "9",
        "--out",
        "piped.ply",
    ];
    let mut child = Command::new(ergoscan_tests::ergoscan_bin())
        .args(args)
        .current_dir(c.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the read end closes before the run prints anything
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    assert!(c.path().join("piped.ply").exists());
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(ergoscan_tests::ergoscan_bin())
            .args(args)
            .current_dir(c.path())
            .stdout(full)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.starts_with("error: cannot write to stdout: ") && stderr.lines().count() == 1,
            "{stderr}"
        );
    }
}
