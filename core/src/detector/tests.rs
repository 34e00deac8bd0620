//! End-to-end tests of the detector against brute-force versions of SPEC 1.2-1.4 and on
//! synthetic geometry.
#![allow(clippy::needless_range_loop)] // the brute force reads like SPEC's sums

use std::sync::Arc;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;

fn plane(n: usize, spacing: f64) -> ReferenceModel {
    let mut m = ReferenceModel::default();
    for i in 0..n {
        for j in 0..n {
            m.points.push([i as f64 * spacing, j as f64 * spacing, 0.0]);
            m.normals.push([0.0, 0.0, 1.0]);
        }
    }
    m
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Brute force: the nearest point of `pts` to `p` and the `k` nearest (itself first when `p` is
/// `pts[me]`).
fn brute_knn(pts: &[[f64; 3]], me: usize, k: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..pts.len()).filter(|&j| j != me).collect();
    order.sort_by(|&a, &b| dist2(&pts[a], &pts[me]).total_cmp(&dist2(&pts[b], &pts[me])));
    let mut out = vec![me];
    out.extend(order.into_iter().take(k - 1));
    out
}

fn brute_nearest(pts: &[[f64; 3]], p: &[f64; 3]) -> usize {
    (0..pts.len())
        .min_by(|&a, &b| dist2(&pts[a], p).total_cmp(&dist2(&pts[b], p)))
        .unwrap()
}

/// SPEC 1.2-1.4 written out directly, O(n²).
fn brute_force(
    model: &ReferenceModel,
    scan: &Scan,
    priors: &[f64],
    p: &DetectorParams,
) -> Vec<f64> {
    let mut b = priors.to_vec();
    let n = scan.points.len();
    let nearest: Vec<usize> = scan
        .points
        .iter()
        .map(|q| brute_nearest(&model.points, q))
        .collect();
    let d: Vec<HalfspaceDistances> = (0..n)
        .map(|i| {
            let r = nearest[i];
            halfspace_distances(
                scan.points[i],
                model.points[r],
                model.normals[r],
                scan.covariance.of(i),
                p.epsilon,
            )
            .unwrap()
        })
        .collect();
    match p.neighbourhood {
        Neighbourhood::Scan => {
            for i in 0..n {
                let nb = brute_knn(&scan.points, i, p.k);
                let s0: f64 = nb.iter().map(|&j| d[j].d0).sum();
                let s1: f64 = nb.iter().map(|&j| d[j].d1).sum();
                let dof = p.dof_per_point * p.k as f64;
                let m = nearest[i];
                b[m] = bayes_update(b[m], ln_chi2_sf(dof, s0), ln_chi2_sf(dof, s1), p.smoothing);
            }
        }
        Neighbourhood::Reference => {
            let mut s0 = vec![0.0; model.points.len()];
            let mut s1 = vec![0.0; model.points.len()];
            let mut count = vec![0usize; model.points.len()];
            for i in 0..n {
                for m in brute_knn(&model.points, nearest[i], p.k) {
                    s0[m] += d[i].d0;
                    s1[m] += d[i].d1;
                    count[m] += 1;
                }
            }
            for m in 0..model.points.len() {
                if count[m] > 0 {
                    let dof = p.dof_per_point * count[m] as f64;
                    b[m] = bayes_update(
                        b[m],
                        ln_chi2_sf(dof, s0[m]),
                        ln_chi2_sf(dof, s1[m]),
                        p.smoothing,
                    );
                }
            }
        }
        Neighbourhood::Support => unreachable!("support mode has its own brute force"),
    }
    b
}

/// A random reference (points on a wavy sheet with tilted normals) and a noisy scan of it.
fn random_case(seed: u64, n_ref: usize, n_scan: usize, per_point: bool) -> (ReferenceModel, Scan) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut model = ReferenceModel::default();
    for _ in 0..n_ref {
        let (x, y): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
        model.points.push([x, y, 0.1 * (3.0 * x).sin()]);
        model.normals.push([-0.3 * (3.0 * x).cos(), 0.0, 1.0]);
    }
    let noise = Normal::new(0.0, 0.02).unwrap();
    let mut points = Vec::new();
    let mut covs = Vec::new();
    for i in 0..n_scan {
        let (x, y): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
        // a third of the points stand 0.1 proud of the sheet
        let bump = if i % 3 == 0 { 0.1 } else { 0.0 };
        points.push([x, y, 0.1 * (3.0 * x).sin() + bump + noise.sample(&mut rng)]);
        let s = rng.random_range(0.01..0.05);
        covs.push([[s * s, 0.0, 0.0], [0.0, s * s, 1e-5], [0.0, 1e-5, s * s]]);
    }
    let covariance = if per_point {
        ScanCovariance::PerPoint(covs)
    } else {
        ScanCovariance::isotropic(0.02)
    };
    (model, Scan { points, covariance })
}

fn params(neighbourhood: Neighbourhood) -> DetectorParams {
    DetectorParams {
        epsilon: 0.05,
        neighbourhood,
        ..DetectorParams::default()
    }
}

#[test]
fn matches_brute_force_in_both_modes() {
    for (seed, per_point) in [(1, false), (2, true), (3, true)] {
        let (model, scan) = random_case(seed, 300, 200, per_point);
        let priors: Vec<f64> = (0..300).map(|i| 0.1 + 0.8 * (i % 7) as f64 / 6.0).collect();
        let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
        for mode in [Neighbourhood::Scan, Neighbourhood::Reference] {
            let p = params(mode);
            let mut det = Detector::new(index.clone(), priors.clone(), p).unwrap();
            let report = det.update(&scan).unwrap();
            let want = brute_force(&model, &scan, &priors, &p);
            let mut changed = 0;
            for (m, (got, want)) in det.beliefs().iter().zip(&want).enumerate() {
                assert!(
                    (got - want).abs() < 1e-12,
                    "{mode:?} seed {seed} point {m}: {got} vs {want}"
                );
                if (want - priors[m]).abs() > 1e-9 {
                    changed += 1;
                    assert!(
                        report.updated.binary_search(&m).is_ok(),
                        "{m} changed but not reported"
                    );
                }
            }
            assert!(changed > 20, "{mode:?}: only {changed} beliefs moved");
            assert!(report.updated.windows(2).all(|w| w[0] < w[1]));
            match mode {
                Neighbourhood::Scan => assert_eq!(report.updates, 200),
                Neighbourhood::Reference | Neighbourhood::Support => {
                    assert_eq!(report.updates, report.updated.len())
                }
            }
        }
    }
}

#[test]
fn a_small_scan_on_a_large_reference_matches_brute_force() {
    // 20 scan points on 300 reference points: under an eighth, where the updated points are
    // listed from the updates themselves rather than from a flag a reference point
    let (model, scan) = random_case(4, 300, 20, false);
    let priors = vec![0.3; 300];
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let p = params(Neighbourhood::Scan);
    let mut det = Detector::new(index, priors.clone(), p).unwrap();
    let report = det.update(&scan).unwrap();
    let want = brute_force(&model, &scan, &priors, &p);
    for (m, (got, want)) in det.beliefs().iter().zip(&want).enumerate() {
        assert!((got - want).abs() < 1e-12, "point {m}: {got} vs {want}");
    }
    let mut nearest: Vec<usize> = scan
        .points
        .iter()
        .map(|q| brute_nearest(&model.points, q))
        .collect();
    nearest.sort_unstable();
    nearest.dedup();
    assert_eq!(report.updated, nearest);
    assert_eq!(report.updates, 20);
}

/// A flat reference with a box standing on it: the points under the box end high, the rest low.
fn bump_case(mode: Neighbourhood) -> (Vec<f64>, Vec<bool>) {
    let spacing = 0.02;
    let model = plane(50, spacing); // 1 m × 1 m
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let p = DetectorParams {
        epsilon: 0.02,
        neighbourhood: mode,
        ..DetectorParams::default()
    };
    let mut det = Detector::with_prior(index, 0.5, p).unwrap();
    let under = |x: f64, y: f64| (0.4..0.6).contains(&x) && (0.4..0.6).contains(&y);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let sigma = 0.003;
    let noise = Normal::new(0.0, sigma).unwrap();
    for _ in 0..3 {
        let mut points = Vec::new();
        // cover every reference point's cell, edges included
        for _ in 0..8000 {
            let (x, y): (f64, f64) = (rng.random_range(-0.01..0.99), rng.random_range(-0.01..0.99));
            let h = if under(x, y) { 0.05 } else { 0.0 };
            points.push([x, y, h + noise.sample(&mut rng)]);
        }
        det.update(&Scan::new(points, ScanCovariance::isotropic(sigma)))
            .unwrap();
    }
    // Reference points well inside / well outside the box's footprint.
    let inside: Vec<bool> = model
        .points
        .iter()
        .map(|q| (0.43..0.57).contains(&q[0]) && (0.43..0.57).contains(&q[1]))
        .collect();
    let far: Vec<bool> = model
        .points
        .iter()
        .map(|q| !((0.33..0.67).contains(&q[0]) && (0.33..0.67).contains(&q[1])))
        .collect();
    let b = det.beliefs().to_vec();
    for (m, &bm) in b.iter().enumerate() {
        assert!((0.0..=1.0).contains(&bm));
        if inside[m] {
            assert!(
                bm > 0.9,
                "{mode:?}: under the box, point {m} has belief {bm}"
            );
        }
        if far[m] {
            assert!(
                bm < 0.5,
                "{mode:?}: far from the box, point {m} has belief {bm}"
            );
        }
    }
    (b, inside)
}

#[test]
fn plane_with_a_box_scan_mode() {
    let (b, inside) = bump_case(Neighbourhood::Scan);
    let mean_in = b
        .iter()
        .zip(&inside)
        .filter(|(_, i)| **i)
        .map(|(b, _)| b)
        .sum::<f64>()
        / inside.iter().filter(|i| **i).count() as f64;
    assert!(mean_in > 0.99, "{mean_in}");
}

#[test]
fn plane_with_a_box_reference_mode() {
    bump_case(Neighbourhood::Reference);
}

#[test]
fn a_point_halfway_carries_no_information() {
    // At d = ε/2 with an isotropic covariance D0 = D1, so L0 = L1 and the belief stays.
    let index = Arc::new(ReferenceIndex::new(plane(5, 1.0)).unwrap());
    let p = DetectorParams {
        epsilon: 0.5,
        k: 1,
        ..DetectorParams::default()
    };
    let mut det = Detector::with_prior(index, 0.3, p).unwrap();
    let r = det
        .update(&Scan::new(
            vec![[2.0, 2.0, 0.25]],
            ScanCovariance::isotropic(0.1),
        ))
        .unwrap();
    assert_eq!(r.updated, vec![12]);
    assert!((det.beliefs()[12] - 0.3).abs() < 1e-15);
    // and a point far outside raises it by the smoothing bound (1 + c)/c = 3 in odds
    det.update(&Scan::new(
        vec![[2.0, 2.0, 5.0]],
        ScanCovariance::isotropic(0.1),
    ))
    .unwrap();
    let odds = det.beliefs()[12] / (1.0 - det.beliefs()[12]);
    assert!((odds - 3.0 * 0.3 / 0.7).abs() < 1e-12, "{odds}");
}

#[test]
fn scan_order_does_not_matter() {
    let (model, scan) = random_case(11, 400, 500, true);
    let index = Arc::new(ReferenceIndex::new(model).unwrap());
    let mut a = Detector::with_prior(index.clone(), 0.4, params(Neighbourhood::Scan)).unwrap();
    a.update(&scan).unwrap();
    // reverse the scan (points and covariances together)
    let ScanCovariance::PerPoint(covs) = &scan.covariance else {
        unreachable!()
    };
    let rev = Scan::new(
        scan.points.iter().rev().cloned().collect(),
        ScanCovariance::PerPoint(covs.iter().rev().cloned().collect()),
    );
    for mode in [Neighbourhood::Scan, Neighbourhood::Reference] {
        let mut x = Detector::with_prior(index.clone(), 0.4, params(mode)).unwrap();
        let mut y = Detector::with_prior(index.clone(), 0.4, params(mode)).unwrap();
        x.update(&scan).unwrap();
        y.update(&rev).unwrap();
        for (u, v) in x.beliefs().iter().zip(y.beliefs()) {
            assert!((u - v).abs() < 1e-12, "{mode:?}: {u} vs {v}");
        }
    }
}

#[cfg(feature = "parallel")]
#[test]
fn thread_count_does_not_change_a_bit() {
    let (model, scan) = random_case(5, 5000, 20_000, true);
    let index = Arc::new(ReferenceIndex::new(model).unwrap());
    for mode in [Neighbourhood::Scan, Neighbourhood::Reference] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut d = Detector::with_prior(index.clone(), 0.5, params(mode)).unwrap();
                d.update(&scan).unwrap();
                d.update(&scan).unwrap();
                d.beliefs().to_vec()
            })
        };
        let one = run(1);
        assert_eq!(one, run(2), "{mode:?}");
        assert_eq!(one, run(4), "{mode:?}");
    }
}

#[test]
fn bad_input_is_named_and_leaves_beliefs_alone() {
    let index = Arc::new(ReferenceIndex::new(plane(4, 1.0)).unwrap());
    let mut det = Detector::with_prior(index.clone(), 0.5, DetectorParams::default()).unwrap();
    let cov = ScanCovariance::isotropic(0.1);
    let e = det
        .update(&Scan::new(vec![[0.0; 3]; 4], cov.clone()))
        .unwrap_err();
    assert_eq!(e, DetectorError::KLargerThanScan { k: 5, points: 4 });
    assert!(e.to_string().contains("`k` = 5") && e.to_string().contains("4 points"));
    let mut pts = vec![[1.0, 1.0, 0.0]; 6];
    pts[3][0] = f64::NAN;
    let e = det.update(&Scan::new(pts, cov.clone())).unwrap_err();
    assert!(e.to_string().contains("scan point 3"), "{e}");
    let e = det
        .update(&Scan::new(
            vec![[0.0; 3]; 6],
            ScanCovariance::diagonal([1.0, -1.0, 1.0]),
        ))
        .unwrap_err();
    assert!(
        matches!(
            e,
            DetectorError::NotSpd {
                of: CovarianceOf::SharedScan,
                ..
            }
        ),
        "{e}"
    );
    assert!(det.update(&Scan::new(vec![], cov.clone())).is_err());
    assert!(det.beliefs().iter().all(|&b| b == 0.5));

    let e = Detector::new(index.clone(), vec![0.5; 3], DetectorParams::default()).unwrap_err();
    assert_eq!(
        e,
        DetectorError::PriorCount {
            priors: 3,
            points: 16
        }
    );
    let mut pri = vec![0.5; 16];
    pri[9] = 1.5;
    let e = Detector::new(index.clone(), pri, DetectorParams::default()).unwrap_err();
    assert!(e.to_string().contains("reference point 9"), "{e}");
    let e = Detector::with_prior(index.clone(), f64::NAN, DetectorParams::default()).unwrap_err();
    assert!(matches!(e, DetectorError::InvalidPrior { .. }));
    let bad = DetectorParams {
        epsilon: -1.0,
        ..DetectorParams::default()
    };
    assert!(matches!(
        Detector::with_prior(index.clone(), 0.5, bad),
        Err(DetectorError::InvalidEpsilon(_))
    ));
    let big_k = DetectorParams {
        k: 17,
        neighbourhood: Neighbourhood::Reference,
        ..DetectorParams::default()
    };
    assert_eq!(
        Detector::with_prior(index, 0.5, big_k).unwrap_err(),
        DetectorError::KLargerThanReference { k: 17, points: 16 }
    );
}

#[test]
fn reference_mode_accepts_scans_smaller_than_k() {
    let index = Arc::new(ReferenceIndex::new(plane(4, 1.0)).unwrap());
    let p = DetectorParams {
        epsilon: 0.5,
        neighbourhood: Neighbourhood::Reference,
        ..DetectorParams::default()
    };
    let mut det = Detector::with_prior(index, 0.5, p).unwrap();
    let r = det
        .update(&Scan::new(
            vec![[1.0, 1.0, 3.0]],
            ScanCovariance::isotropic(0.1),
        ))
        .unwrap();
    assert_eq!(r.updated.len(), 5);
    assert!(r.updated.contains(&5));
    for &m in &r.updated {
        assert!(det.beliefs()[m] > 0.7);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn beliefs_stay_in_the_unit_interval_for_any_finite_input(
        pts in prop::collection::vec(prop::array::uniform3(-1e6f64..1e6), 5..40),
        sigma in 1e-6f64..1e3, eps in 1e-6f64..1e4, prior in 0.0f64..=1.0, c in 0.0f64..3.0,
        reference in any::<bool>()
    ) {
        let index = Arc::new(ReferenceIndex::new(plane(6, 10.0)).unwrap());
        let p = DetectorParams {
            epsilon: eps, smoothing: c,
            neighbourhood: if reference { Neighbourhood::Reference } else { Neighbourhood::Scan },
            ..DetectorParams::default()
        };
        let mut det = Detector::with_prior(index, prior, p).unwrap();
        det.update(&Scan::new(pts.clone(), ScanCovariance::isotropic(sigma))).unwrap();
        det.update(&Scan::new(pts, ScanCovariance::isotropic(sigma * 0.5))).unwrap();
        for &b in det.beliefs() {
            prop_assert!((0.0..=1.0).contains(&b), "{}", b);
        }
    }
}

/// The same beliefs, to the bit, with and without the `parallel` feature: this test passes under
/// both `cargo test -p ergoscan-core` and `cargo test -p ergoscan-core --no-default-features`.
/// The constant is the bitwise checksum of this case; if the algorithm changes on purpose, record
/// the new value (it is printed). (Recorded with the finite sums' `Q` of half-whole degrees of
/// freedom as `e^{−y} (erfcx(√y) + √y Σ)`, and `sf` taking that `Q` below `y = a + 1` too; with
/// `erfc(√y) + e^{−y} √y Σ` and `1 − P` there, the sums were 7_056_926_784_839_065_251 and
/// 707_359_020_735_735_781. Recorded with the scan mode's weights from the tail's
/// probabilities, `ChiSquareTail::sf`; from `exp(ln_sf)` the scan sum was
/// 7_056_926_784_839_030_769. Recorded with `crate::math`'s libm functions; with std's `exp`
/// and `ln`, glibc's, the sums were 7_056_926_784_839_441_797 and 707_359_020_735_605_091; before the χ² tail's
/// finite sums for whole degrees of freedom, 7_056_926_784_845_577_324 and
/// 707_359_020_735_749_954.)
#[test]
fn parallel_feature_does_not_change_a_bit() {
    let (model, scan) = random_case(9, 3000, 9000, true);
    let index = Arc::new(ReferenceIndex::new(model).unwrap());
    let mut sums = Vec::new();
    for mode in [Neighbourhood::Scan, Neighbourhood::Reference] {
        let mut d = Detector::with_prior(index.clone(), 0.5, params(mode)).unwrap();
        d.update(&scan).unwrap();
        d.update(&scan).unwrap();
        let sum = d.beliefs().iter().enumerate().fold(0u64, |acc, (i, b)| {
            acc.wrapping_add(b.to_bits().wrapping_mul(i as u64 + 1))
        });
        sums.push(sum);
    }
    eprintln!("checksums {sums:?}");
    assert_eq!(sums, GOLDEN_CHECKSUMS);
}

const GOLDEN_CHECKSUMS: [u64; 2] = [7_056_926_784_839_162_344, 707_359_020_735_753_662];

/// The seed code's normal tail (`ReferenceTail::Normal`): three points above reference point 4 of a
/// plane (variance 0.25, so `s = 0.25`), `k = 1`: reference point 4 alone gets
/// `L0 = P(Z > Σ (d/σ) / √3)`, `L1 = P(Z > Σ ((ε − d)/σ) / √3)` and one update. Signed distances:
/// the point below the plane (d = −0.2) lowers the sum instead of counting 0. Expected value from
/// Python's `math.erfc`.
#[test]
fn reference_mode_normal_tail_closed_form() {
    let index = Arc::new(ReferenceIndex::new(plane(3, 10.0)).unwrap());
    let p = DetectorParams {
        epsilon: 1.0,
        k: 1,
        smoothing: 0.5,
        neighbourhood: Neighbourhood::Reference,
        tail: ReferenceTail::Normal,
        ..DetectorParams::default()
    };
    let mut det = Detector::with_prior(index, 0.3, p).unwrap();
    let scan = Scan::new(
        vec![[10.0, 10.0, 0.5], [10.1, 9.9, -0.2], [9.9, 10.1, 1.1]],
        ScanCovariance::isotropic(0.5),
    );
    let r = det.update(&scan).unwrap();
    assert_eq!(r.updated, vec![4]);
    assert_eq!(r.updates, 1);
    let want = 0.2920697176820395;
    assert!(
        (det.beliefs()[4] - want).abs() < 1e-12,
        "{} vs {want}",
        det.beliefs()[4]
    );
    // The χ² tail on the same scan counts the point below the plane as 0 and squares the others.
    let chi = DetectorParams {
        tail: ReferenceTail::Chi2,
        ..p
    };
    let index = Arc::new(ReferenceIndex::new(plane(3, 10.0)).unwrap());
    let mut det = Detector::with_prior(index, 0.3, chi).unwrap();
    det.update(&scan).unwrap();
    let (d0, d1): (f64, f64) = ((0.25 + 0.0 + 1.21) / 0.25, (0.25 + 1.44 + 0.0) / 0.25);
    let (l0, l1) = (ln_chi2_sf(9.0, d0).exp(), ln_chi2_sf(9.0, d1).exp());
    let want = (l1 + 0.5) * 0.3 / ((l1 + 0.5) * 0.3 + (l0 + 0.5) * 0.7);
    assert!((det.beliefs()[4] - want).abs() < 1e-12);
}

#[test]
fn an_owned_scan_updates_as_a_borrowed_one_in_every_mode() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let noise = Normal::new(0.0, 0.01).unwrap();
    let index = Arc::new(ReferenceIndex::new(plane(30, 0.1)).unwrap());
    let scan = Scan::new(
        (0..2000)
            .map(|i| {
                let bump = if i % 7 == 0 { 0.05 } else { 0.0 };
                [
                    rng.random_range(0.0..2.9),
                    rng.random_range(0.0..2.9),
                    bump + noise.sample(&mut rng),
                ]
            })
            .collect(),
        ScanCovariance::isotropic(0.01),
    );
    for neighbourhood in [
        Neighbourhood::Scan,
        Neighbourhood::Reference,
        Neighbourhood::Support,
    ] {
        let params = DetectorParams {
            neighbourhood,
            epsilon: 0.02,
            ..DetectorParams::default()
        };
        let mut a = Detector::with_prior(index.clone(), 0.5, params).unwrap();
        let mut b = Detector::with_prior(index.clone(), 0.5, params).unwrap();
        for _ in 0..2 {
            let ra = a.update(&scan).unwrap();
            let rb = b.update_owned(scan.clone()).unwrap();
            assert_eq!(ra, rb, "{neighbourhood:?}");
        }
        let bits = |d: &Detector| d.beliefs().iter().map(|b| b.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b), "{neighbourhood:?}");
        assert!(
            a.beliefs().iter().any(|&x| x > 0.6),
            "{neighbourhood:?}: nothing seen"
        );
    }
    // Errors are the same too, and leave the beliefs alone.
    let params = DetectorParams {
        neighbourhood: Neighbourhood::Scan,
        epsilon: 0.02,
        ..DetectorParams::default()
    };
    let mut a = Detector::with_prior(index.clone(), 0.5, params).unwrap();
    let few = Scan::new(scan.points[..3].to_vec(), ScanCovariance::isotropic(0.01));
    let ea = a.update(&few).unwrap_err();
    assert_eq!(a.update_owned(few).unwrap_err(), ea);
    assert!(
        matches!(ea, DetectorError::KLargerThanScan { k: 5, points: 3 }),
        "{ea}"
    );
    assert!(a.beliefs().iter().all(|&b| b == 0.5));
}
