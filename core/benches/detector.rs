//! The detector end to end on a 1,000,000-point scan against a 1,000,000-point reference, k = 5
//! (issue 2 "Speed": target ≥ 2 million scan points per second on the 2-core machine).
//!
//! The reference is the inside of a 10 m × 5 m × 3 m tank (six walls, points sampled uniformly
//! by area, normals pointing in); the scan samples the same walls with 3 mm noise along the
//! normal and a 10 cm box standing on one wall. `update` covers everything a scan costs: input
//! validation, one nearest-reference query per point, `D0`/`D1`, the scan's k-d tree, the k-NN
//! sums, two log-space χ² tails per point and the Bayes updates.
//!
//! `cargo bench -p ergoscan-core --bench detector`

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group};
use ergoscan_core::detector::{
    ChiSquareTail, Detector, DetectorParams, Neighbourhood, ReferenceIndex, ReferenceModel, Scan,
    ScanCovariance, likelihood,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The allocator the `ergoscan` binary runs the detector with (native/src/main.rs), so that the
/// benchmark measures what a user gets, not the system allocator's page faults.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Points in the reference and in the scan; `ERGOSCAN_BENCH_POINTS` overrides it (e.g. 100000
/// to compare variants under `valgrind --tool=callgrind`, which is ~50× slower).
fn points() -> usize {
    std::env::var("ERGOSCAN_BENCH_POINTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000)
}
const SIZE: [f64; 3] = [10.0, 5.0, 3.0];
const SIGMA: f64 = 0.003;

/// A point uniformly on the tank's walls, with its inward normal.
fn wall_point(rng: &mut ChaCha8Rng) -> ([f64; 3], [f64; 3]) {
    let [a, b, c] = SIZE;
    let areas = [b * c, b * c, a * c, a * c, a * b, a * b];
    let total: f64 = areas.iter().sum();
    let mut u = rng.random_range(0.0..total);
    let mut face = 0;
    while u >= areas[face] && face < 5 {
        u -= areas[face];
        face += 1;
    }
    let (s, t): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
    match face {
        0 => ([0.0, s * b, t * c], [1.0, 0.0, 0.0]),
        1 => ([a, s * b, t * c], [-1.0, 0.0, 0.0]),
        2 => ([s * a, 0.0, t * c], [0.0, 1.0, 0.0]),
        3 => ([s * a, b, t * c], [0.0, -1.0, 0.0]),
        4 => ([s * a, t * b, 0.0], [0.0, 0.0, 1.0]),
        _ => ([s * a, t * b, c], [0.0, 0.0, -1.0]),
    }
}

fn reference(n: usize) -> ReferenceModel {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut m = ReferenceModel::default();
    for _ in 0..n {
        let (p, n) = wall_point(&mut rng);
        m.points.push(p);
        m.normals.push(n);
    }
    m
}

fn scan(n: usize) -> Scan {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let noise = Normal::new(0.0, SIGMA).unwrap();
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        let (p, n) = wall_point(&mut rng);
        // a 10 cm box on the floor near (5, 2.5)
        let on_box = n[2] == 1.0 && (p[0] - 5.0).abs() < 0.05 && (p[1] - 2.5).abs() < 0.05;
        let h = if on_box { 0.1 } else { 0.0 } + noise.sample(&mut rng);
        points.push([p[0] + h * n[0], p[1] + h * n[1], p[2] + h * n[2]]);
    }
    Scan::new(points, ScanCovariance::isotropic(SIGMA))
}

fn bench(c: &mut Criterion) {
    let n = points();
    let index = Arc::new(ReferenceIndex::new(reference(n)).expect("valid reference"));
    let scan = scan(n);
    let params = DetectorParams {
        epsilon: 0.02,
        ..DetectorParams::default()
    };
    let mut g = c.benchmark_group("detector_1M_scan_1M_reference_k5");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(12))
        .warm_up_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(n as u64));

    let mut det = Detector::with_prior(index.clone(), 0.5, params).expect("valid params");
    g.bench_function("update_scan_mode", |b| {
        b.iter(|| black_box(det.update(&scan).expect("valid scan")))
    });

    let mut det = Detector::with_prior(
        index.clone(),
        0.5,
        DetectorParams {
            neighbourhood: Neighbourhood::Reference,
            ..params
        },
    )
    .expect("valid params");
    g.bench_function("update_reference_mode", |b| {
        b.iter(|| black_box(det.update(&scan).expect("valid scan")))
    });

    // The phases of scan mode on their own, to see where the time goes.
    g.bench_function("phase_point_evidence", |b| {
        b.iter(|| black_box(likelihood::point_evidence(&index, &scan, 0.02).expect("ok")))
    });
    let evidence = likelihood::point_evidence(&index, &scan, 0.02).expect("ok");
    let tail = ChiSquareTail::new(15.0).expect("dof");
    g.bench_function("phase_scan_neighbourhood", |b| {
        b.iter(|| {
            black_box(
                likelihood::scan_neighbourhood(&scan.points, &evidence, 5, &tail).expect("ok"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);

/// `ERGOSCAN_BENCH_UPDATES=u` skips criterion: it builds the same case, runs `u` scan-mode
/// updates and exits, so that `valgrind --tool=callgrind` can count the instructions of an
/// update as the difference between `u = 2` and `u = 0`, independent of the machine's load.
fn main() {
    if let Some(updates) = std::env::var("ERGOSCAN_BENCH_UPDATES")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        let n = points();
        let index = Arc::new(ReferenceIndex::new(reference(n)).expect("valid reference"));
        let scan = scan(n);
        let params = DetectorParams {
            epsilon: 0.02,
            ..DetectorParams::default()
        };
        let mut det = Detector::with_prior(index, 0.5, params).expect("valid params");
        for _ in 0..updates {
            black_box(det.update(&scan).expect("valid scan"));
        }
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
