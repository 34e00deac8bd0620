//! Tests of the support neighbourhood: closed forms, a brute force, coverage, the sign of a dent.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::detector::{
    Detector, Neighbourhood, ReferenceModel, SUPPORT_SMOOTHING, ScanCovariance, ln_chi2_sf,
};

fn params(epsilon: f64, radius: Option<f64>, hypothesis: Hypothesis) -> DetectorParams {
    DetectorParams {
        epsilon,
        neighbourhood: Neighbourhood::Support,
        hypothesis,
        radius,
        ..DetectorParams::default()
    }
}

/// A square of `n × n` reference points, `spacing` apart, normals +z.
fn grid(n: usize, spacing: f64) -> ReferenceModel {
    let mut m = ReferenceModel::default();
    for i in 0..n {
        for j in 0..n {
            m.points.push([i as f64 * spacing, j as f64 * spacing, 0.0]);
            m.normals.push([0.0, 0.0, 1.0]);
        }
    }
    m
}

fn pooled_at(h: f64, sigma: f64, n: u32) -> PooledOffset {
    let mut p = PooledOffset::default();
    for _ in 0..n {
        p.add(h, sigma * sigma);
    }
    p
}

#[test]
fn a_known_plate_gives_the_closed_form_log_likelihood_ratio() {
    // n points at height h ≥ ε, noise σ: d̄ = h, S = σ²/n, D1 = 0 and
    // D0 = n h²/σ², so ln L1 − ln L0 = −ln P(χ²_1 > n h²/σ²) = −ln erfc(h √n / (σ √2)).
    let tail = ChiSquareTail::new(1.0).unwrap();
    for (h, sigma, n, eps) in [(0.006, 0.005, 20, 0.0048), (0.02, 0.005, 5, 0.016)] {
        let ll = pooled_log_likelihoods(&pooled_at(h, sigma, n), eps, Hypothesis::Outward, &tail)
            .unwrap();
        assert_eq!(ll.ln_l1, 0.0);
        let want = libm::erfc(h * (n as f64).sqrt() / (sigma * std::f64::consts::SQRT_2)).ln();
        assert!(
            (ll.ln_l0 - want).abs() < 1e-9 * want.abs(),
            "h {h}: {} vs {want}",
            ll.ln_l0
        );
        // The same plate seen as a dent's mirror image: inward reads −h as +h.
        let inward =
            pooled_log_likelihoods(&pooled_at(-h, sigma, n), eps, Hypothesis::Inward, &tail)
                .unwrap();
        assert_eq!(inward, ll);
        let two =
            pooled_log_likelihoods(&pooled_at(-h, sigma, n), eps, Hypothesis::TwoSided, &tail)
                .unwrap();
        assert_eq!(two, ll);
    }
    // No change, h = 0: D0 = 0 (ln L0 = 0) and D1 = n ε²/σ².
    let ll = pooled_log_likelihoods(&pooled_at(0.0, 0.005, 16), 0.01, Hypothesis::Outward, &tail)
        .unwrap();
    assert_eq!(ll.ln_l0, 0.0);
    let want = libm::erfc(0.01 * 4.0 / (0.005 * std::f64::consts::SQRT_2)).ln();
    assert!((ll.ln_l1 - want).abs() < 1e-9 * want.abs());
    assert_eq!(
        pooled_log_likelihoods(&PooledOffset::default(), 0.01, Hypothesis::Outward, &tail),
        None
    );
}

#[test]
fn pooling_weighs_by_inverse_variance() {
    let mut p = PooledOffset::default();
    p.add(1.0, 1.0);
    p.add(4.0, 4.0);
    // (1/1 + 4/4) / (1/1 + 1/4) = 2 / 1.25
    assert!((p.mean().unwrap() - 1.6).abs() < 1e-15);
    assert!((p.variance() - 0.8).abs() < 1e-15);
    let mut q = PooledOffset::default();
    q.merge(&p);
    q.merge(&p);
    assert_eq!(q.count, 4);
    assert!((q.mean().unwrap() - 1.6).abs() < 1e-15);
    assert!((q.variance() - 0.4).abs() < 1e-15);
}

#[test]
fn support_points_follow_the_noise_and_epsilon() {
    // (2 · 4 · 5 / 4.8)² = 69.44 → 70
    assert_eq!(support_points(0.005, 0.0048), 70.0);
    assert_eq!(support_points(0.005, 0.05), MIN_SUPPORT_POINTS);
    assert_eq!(support_points(0.005, 1e-5), MAX_SUPPORT_POINTS);
}

/// The coverage rule written out: the centroid of the distinct feet within `radius` of
/// reference point `m` (on its side) lies within `MAX_SUPPORT_OFFSET · radius` of the centroid of
/// all the reference points there.
fn covered_brute(model: &ReferenceModel, feet: &[usize], m: usize, radius: f64) -> bool {
    let mu = model.points[m];
    let near = |a: usize| {
        let p = model.points[a];
        let facing: f64 = (0..3)
            .map(|r| model.normals[a][r] * model.normals[m][r])
            .sum();
        (0..3).map(|r| (p[r] - mu[r]).powi(2)).sum::<f64>() <= radius * radius && facing >= 0.5
    };
    let centroid = |set: &[usize]| {
        let n = set.len() as f64;
        [0, 1, 2].map(|r| set.iter().map(|&a| model.points[a][r]).sum::<f64>() / n)
    };
    let mut seen: Vec<usize> = feet.iter().copied().filter(|&a| near(a)).collect();
    seen.sort_unstable();
    seen.dedup();
    let all: Vec<usize> = (0..model.points.len()).filter(|&a| near(a)).collect();
    let (c, w) = (centroid(&seen), centroid(&all));
    let off2: f64 = (0..3).map(|r| (c[r] - w[r]).powi(2)).sum();
    off2 <= (MAX_SUPPORT_OFFSET * radius).powi(2)
}

/// The support mode written out directly, O(n²).
fn brute_force(
    model: &ReferenceModel,
    scan: &Scan,
    priors: &[f64],
    p: &DetectorParams,
    radius: f64,
) -> (Vec<f64>, Vec<Option<f64>>) {
    let d2 = |a: &[f64; 3], b: &[f64; 3]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
    };
    let mut pooled = vec![PooledOffset::default(); model.points.len()];
    let mut feet = Vec::new();
    for (i, q) in scan.points.iter().enumerate() {
        let a = (0..model.points.len())
            .min_by(|&x, &y| {
                d2(&model.points[x], q)
                    .total_cmp(&d2(&model.points[y], q))
                    .then(x.cmp(&y))
            })
            .unwrap();
        feet.push(a);
        let (mu, n) = (model.points[a], model.normals[a]);
        let c = scan.covariance.of(i);
        let s: f64 = (0..3)
            .map(|r| (0..3).map(|k| n[r] * c[r][k] * n[k]).sum::<f64>())
            .sum();
        let d: f64 = (0..3).map(|r| n[r] * (q[r] - mu[r])).sum();
        for (m, pm) in pooled.iter_mut().enumerate() {
            let nm = model.normals[m];
            let facing: f64 = (0..3).map(|r| n[r] * nm[r]).sum();
            if d2(&model.points[m], &mu) <= radius * radius && facing >= 0.5 {
                pm.add(d, s);
            }
        }
    }
    for (m, pm) in pooled.iter_mut().enumerate() {
        if pm.count > 0 && !covered_brute(model, &feet, m, radius) {
            *pm = PooledOffset::default();
        }
    }
    let mut b = priors.to_vec();
    let mut change = Vec::new();
    for (m, pm) in pooled.iter().enumerate() {
        change.push(pm.mean());
        if let Some(mean) = pm.mean() {
            let dist = crate::detector::halfspace::hypothesis_distances(
                mean,
                pm.variance(),
                p.epsilon,
                p.hypothesis,
            );
            b[m] = crate::detector::bayes_update(
                b[m],
                ln_chi2_sf(1.0, dist.d0),
                ln_chi2_sf(1.0, dist.d1),
                p.smoothing,
            );
        }
    }
    (b, change)
}

/// A random wavy sheet and a noisy scan of part of it, a third of the points standing proud.
fn random_case(seed: u64, n_ref: usize, n_scan: usize) -> (ReferenceModel, Scan) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut model = ReferenceModel::default();
    for _ in 0..n_ref {
        let (x, y): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
        let nrm = [-0.3 * (3.0 * x).cos(), 0.0, 1.0];
        let len = (nrm[0] * nrm[0] + 1.0f64).sqrt();
        model.points.push([x, y, 0.1 * (3.0 * x).sin()]);
        model.normals.push([nrm[0] / len, 0.0, 1.0 / len]);
    }
    let noise = Normal::new(0.0, 0.02).unwrap();
    let mut points = Vec::new();
    let mut covs = Vec::new();
    for i in 0..n_scan {
        let (x, y): (f64, f64) = (rng.random_range(0.0..0.7), rng.random_range(0.0..1.0));
        let bump = if i % 3 == 0 { 0.06 } else { 0.0 };
        points.push([x, y, 0.1 * (3.0 * x).sin() + bump + noise.sample(&mut rng)]);
        let s = rng.random_range(0.01..0.05);
        covs.push([[s * s, 0.0, 0.0], [0.0, s * s, 1e-5], [0.0, 1e-5, s * s]]);
    }
    (
        model,
        Scan {
            points,
            covariance: ScanCovariance::PerPoint(covs),
        },
    )
}

#[test]
fn matches_brute_force_under_each_hypothesis() {
    for (seed, hypothesis) in [
        (1, Hypothesis::Outward),
        (2, Hypothesis::Inward),
        (3, Hypothesis::TwoSided),
    ] {
        let (model, scan) = random_case(seed, 400, 300);
        let priors: Vec<f64> = (0..400).map(|i| 0.1 + 0.8 * (i % 7) as f64 / 6.0).collect();
        let p = params(0.05, Some(0.12), hypothesis);
        let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
        let mut det = Detector::new(index, priors.clone(), p).unwrap();
        let report = det.update(&scan).unwrap();
        let (want, change) = brute_force(&model, &scan, &priors, &p, 0.12);
        for m in 0..400 {
            assert!(
                (det.beliefs()[m] - want[m]).abs() < 1e-12,
                "{hypothesis:?} point {m}: {} vs {}",
                det.beliefs()[m],
                want[m]
            );
            let got = det.change().unwrap()[m];
            match change[m] {
                Some(c) => assert!((got - c).abs() < 1e-12, "{got} vs {c}"),
                None => assert_eq!(got, 0.0),
            }
            assert_eq!(
                report.updated.binary_search(&m).is_ok(),
                change[m].is_some()
            );
        }
        // Some reference points are reached and some (x > 0.7 + r) are not.
        assert!(report.updated.len() > 100 && report.updated.len() < 400);
    }
}

#[test]
fn every_reference_point_within_the_support_of_a_foot_gets_evidence() {
    // A reference four times denser than the scan: in scan mode a reference point is updated
    // only when it is some scan point's nearest; with the support every reference point within
    // the radius of a foot is, and those are all reference points under the scanned area.
    let spacing = 0.01;
    let model = grid(100, spacing);
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let noise = Normal::new(0.0, 0.002).unwrap();
    let points: Vec<[f64; 3]> = (0..2500)
        .map(|_| {
            [
                rng.random_range(0.2..0.8),
                rng.random_range(0.2..0.8),
                noise.sample(&mut rng),
            ]
        })
        .collect();
    let scan = Scan::new(points.clone(), ScanCovariance::isotropic(0.002));
    let mut support = Detector::with_prior(
        Arc::clone(&index),
        0.5,
        params(0.01, None, Hypothesis::Outward),
    )
    .unwrap();
    let report = support.update(&scan).unwrap();
    let radius = support.support_sizing().unwrap().radius;
    // 2500 points on 0.36 m²: about 6944 per m²; 25 points need r ≈ 3.4 cm.
    let z = support.support_sizing().unwrap();
    assert!(
        (z.density / 6944.0 - 1.0).abs() < 0.3,
        "density {}",
        z.density
    );
    assert_eq!(z.target_points, MIN_SUPPORT_POINTS);
    assert!(radius > 0.028 && radius < 0.04, "{radius}");
    // The coverage property, against the feet found by brute force.
    let feet: Vec<usize> = points.iter().map(|q| index.nearest(q)).collect();
    for (m, mu) in model.points.iter().enumerate() {
        let reached = feet.iter().any(|&a| {
            let f = model.points[a];
            (f[0] - mu[0]).powi(2) + (f[1] - mu[1]).powi(2) <= radius * radius
        });
        let covered = reached && covered_brute(&model, &feet, m, radius);
        assert_eq!(
            report.updated.binary_search(&m).is_ok(),
            covered,
            "reference point {m}"
        );
        // Half a radius inside the scanned square a support disc holds about 25 feet on
        // average, all around its reference point; on the boundary itself only half as many,
        // off to one side, and beyond it the scan does not cover the support.
        let margin = 0.5 * radius;
        let outside = mu
            .iter()
            .take(2)
            .any(|&c| !(0.2 - margin..=0.8 + margin).contains(&c));
        if outside {
            assert!(!covered, "reference point {m} beyond the scan got evidence");
        }
        let inside = mu
            .iter()
            .take(2)
            .all(|&c| (0.2 + margin..=0.8 - margin).contains(&c));
        if inside {
            assert!(
                covered,
                "reference point {m} under the scan got no evidence"
            );
        }
    }
    // Scan mode leaves many of those same points at the prior.
    let mut scan_mode = Detector::with_prior(
        index,
        0.5,
        DetectorParams {
            epsilon: 0.01,
            ..DetectorParams::default()
        },
    )
    .unwrap();
    let old = scan_mode.update(&scan).unwrap();
    assert!(
        old.updated.len() * 10 < report.updated.len() * 9,
        "{} vs {}",
        old.updated.len(),
        report.updated.len()
    );
}

#[test]
fn a_reference_point_beyond_the_edge_of_a_scan_takes_no_support_from_its_last_points() {
    // Issue 13's false flag on the bundled beam, on a grid of spacing 1: a scan covers x ≤ 10
    // with points 0.25 apart on the surface, and one last point stands 3σ out above the
    // reference point (11, 10). The reference points at x = 13 are within the radius 2.5 of that
    // foot and of no other: their support is that one point (D0 = 9, D1 = 0), which alone
    // would flag them (belief 0.988 from 0.5 with c = 0.01). The scan does not cover their
    // supports (the one foot is 2 off their centre, more than r/2), so they keep the prior; the
    // covered points around, the outlier's own foot included, stay low.
    let model = grid(21, 1.0);
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let mut points: Vec<[f64; 3]> = (0..=40)
        .flat_map(|i| (0..=80).map(move |j| [i as f64 * 0.25, j as f64 * 0.25, 0.0]))
        .collect();
    points.push([11.0, 10.0, 3.0]);
    let scan = Scan::new(points, ScanCovariance::isotropic(1.0));
    let p = DetectorParams {
        smoothing: SUPPORT_SMOOTHING,
        ..params(3.0, Some(2.5), Hypothesis::Outward)
    };
    let mut d = Detector::with_prior(index, 0.5, p).unwrap();
    let report = d.update(&scan).unwrap();
    let at = |x: f64, y: f64| (x as usize) * 21 + y as usize;
    assert_eq!(model.points[at(13.0, 10.0)], [13.0, 10.0, 0.0]);
    for y in [9.0, 10.0, 11.0] {
        let m = at(13.0, y);
        assert!(
            report.updated.binary_search(&m).is_err(),
            "(13, {y}) updated"
        );
        assert_eq!(d.beliefs()[m], 0.5);
        assert_eq!(d.change().unwrap()[m], 0.0);
    }
    // What one point alone would have done to them.
    let tail = ChiSquareTail::new(1.0).unwrap();
    let ll =
        pooled_log_likelihoods(&pooled_at(3.0, 1.0, 1), 3.0, Hypothesis::Outward, &tail).unwrap();
    let alone = crate::detector::bayes_update(0.5, ll.ln_l0, ll.ln_l1, SUPPORT_SMOOTHING);
    assert!(alone > 0.98, "{alone}");
    // Everything the scan covers is updated and unflagged: x ≤ 10, and the outlier's own foot.
    for (m, q) in model.points.iter().enumerate() {
        if q[0] <= 10.0 || m == at(11.0, 10.0) {
            assert!(
                report.updated.binary_search(&m).is_ok(),
                "{q:?} not updated"
            );
        }
        assert!(d.beliefs()[m] < 0.9, "{q:?}: {}", d.beliefs()[m]);
    }
}

#[test]
fn a_dent_has_a_negative_change_and_is_found_inward_only() {
    // A 1 m square floor, 2 cm spacing; a 3 mm-noise scan with a 2 cm deep dent of 0.3 m.
    let model = grid(51, 0.02);
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let noise = Normal::new(0.0, 0.003).unwrap();
    let in_dent = |x: f64, y: f64| (0.35..0.65).contains(&x) && (0.35..0.65).contains(&y);
    let points: Vec<[f64; 3]> = (0..20_000)
        .map(|_| {
            let (x, y): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
            let depth = if in_dent(x, y) { -0.02 } else { 0.0 };
            [x, y, depth + noise.sample(&mut rng)]
        })
        .collect();
    let scan = Scan::new(points, ScanCovariance::isotropic(0.003));
    let run = |hypothesis| {
        let mut d =
            Detector::with_prior(Arc::clone(&index), 0.5, params(0.016, None, hypothesis)).unwrap();
        d.update(&scan).unwrap();
        d
    };
    let inward = run(Hypothesis::Inward);
    let outward = run(Hypothesis::Outward);
    let two = run(Hypothesis::TwoSided);
    let change = inward.change().unwrap();
    let radius = inward.support_sizing().unwrap().radius;
    let (mut deep, mut flat) = (0, 0);
    for (m, p) in model.points.iter().enumerate() {
        let deep_inside = (0.35 + radius..0.65 - radius).contains(&p[0])
            && (0.35 + radius..0.65 - radius).contains(&p[1]);
        let far = !(0.3 - radius..0.7 + radius).contains(&p[0])
            || !(0.3 - radius..0.7 + radius).contains(&p[1]);
        if deep_inside {
            deep += 1;
            assert!((change[m] + 0.02).abs() < 0.004, "{}", change[m]);
            assert!(inward.beliefs()[m] > 0.74, "{}", inward.beliefs()[m]);
            assert!(two.beliefs()[m] > 0.74, "{}", two.beliefs()[m]);
            assert!(outward.beliefs()[m] < 0.26, "{}", outward.beliefs()[m]);
        } else if far {
            flat += 1;
            assert!(change[m].abs() < 0.004, "{}", change[m]);
            assert!(inward.beliefs()[m] < 0.5, "{}", inward.beliefs()[m]);
            assert!(two.beliefs()[m] < 0.5, "{}", two.beliefs()[m]);
        }
    }
    assert!(deep > 50 && flat > 1000, "{deep} {flat}");
    // The same change whatever the hypothesis.
    assert_eq!(outward.change(), inward.change());
}

#[test]
fn pooling_counts_the_points_whose_feet_lie_within_the_radius() {
    // A 6 × 6 grid of spacing 1 and one scan point 0.25 above each reference point: each point's
    // foot is the reference point below it. With radius 1.5 a reference point pools its own
    // point and those of its neighbours at 1 and √2: 9 inside, 6 on a side, 4 at a corner, and
    // the pooled offset is 0.25 with variance s / count.
    let model = grid(6, 1.0);
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let points: Vec<[f64; 3]> = model.points.iter().map(|p| [p[0], p[1], 0.25]).collect();
    let scan = Scan::new(points, ScanCovariance::isotropic(0.1));
    let mut d =
        Detector::with_prior(index, 0.5, params(0.2, Some(1.5), Hypothesis::Outward)).unwrap();
    let report = d.update(&scan).unwrap();
    assert_eq!(report.updated, (0..36).collect::<Vec<_>>());
    let pooled = d.pooled_offsets().unwrap();
    let edge = |c: f64| c == 0.0 || c == 5.0;
    let mut counts = [0usize; 10];
    for (m, p) in model.points.iter().enumerate() {
        let want = match (edge(p[0]), edge(p[1])) {
            (true, true) => 4,
            (true, false) | (false, true) => 6,
            (false, false) => 9,
        };
        assert_eq!(pooled[m].count, want, "point {m} at {p:?}");
        counts[want as usize] += 1;
        assert!((pooled[m].mean().unwrap() - 0.25).abs() < 1e-15);
        assert!((pooled[m].variance() - 0.01 / f64::from(want)).abs() < 1e-15);
    }
    assert_eq!((counts[4], counts[6], counts[9]), (4, 16, 16));
    // 4 × 4 + 6 × 16 + 9 × 16 point-to-support contributions.
    assert_eq!(pooled.iter().map(|p| p.count).sum::<u32>(), 256);
}

#[test]
fn the_far_face_of_a_thin_wall_stays_out_of_the_near_faces_supports() {
    // A 4 mm sheet: the near face z = 0 (normal +z) on a 2 cm grid, the far face z = −4 mm
    // (normal −z) on the same grid shifted by 1 cm. Scan points 6 mm above the near face, off
    // its grid: many have their nearest reference point on the far face (d = −10 mm along
    // −z), which must not pool into the near face.
    let mut model = grid(20, 0.02);
    for i in 0..20 {
        for j in 0..20 {
            model
                .points
                .push([0.01 + i as f64 * 0.02, 0.01 + j as f64 * 0.02, -0.004]);
            model.normals.push([0.0, 0.0, -1.0]);
        }
    }
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    // On a 1 cm grid: the points above the far face's grid (a quarter) have their foot there.
    let points: Vec<[f64; 3]> = (1..39)
        .flat_map(|i| (1..39).map(move |j| [i as f64 * 0.01, j as f64 * 0.01, 0.006]))
        .collect();
    let far_feet = points.iter().filter(|q| index.nearest(q) >= 400).count();
    assert!(far_feet > 100, "{far_feet}");
    let scan = Scan::new(points, ScanCovariance::isotropic(0.003));
    let mut d =
        Detector::with_prior(index, 0.5, params(0.005, Some(0.03), Hypothesis::Outward)).unwrap();
    d.update(&scan).unwrap();
    let change = d.change().unwrap();
    let near: Vec<f64> = change[..400]
        .iter()
        .copied()
        .filter(|&c| c != 0.0)
        .collect();
    assert!(near.len() > 300, "{}", near.len());
    for c in near {
        assert!((c - 0.006).abs() < 1e-12, "{c}");
    }
    for &c in &change[400..] {
        assert!(c == 0.0 || (c + 0.010).abs() < 1e-12, "{c}");
    }
}

#[test]
fn a_reset_forgets_the_gathered_change() {
    let index = Arc::new(ReferenceIndex::new(grid(5, 1.0)).unwrap());
    let mut d =
        Detector::with_prior(index, 0.5, params(0.5, Some(1.5), Hypothesis::Outward)).unwrap();
    let ok = Scan::new(vec![[1.0, 1.0, 0.3]], ScanCovariance::isotropic(0.1));
    let report = d.update(&ok).unwrap();
    // The foot (1, 1) reaches its 8 neighbours within 1.5 (the diagonals at √2), but covers
    // only the supports centred within 0.75 of it: its own (centroid (1, 1)), those of (0, 1)
    // and (1, 0) (centroids 0.5 off) and of the corner (0, 0) (centroid (0.5, 0.5)).
    assert_eq!(report.updated, vec![0, 1, 5, 6]);
    let change = d.change().unwrap();
    assert!((change[6] - 0.3).abs() < 1e-15 && change[24] == 0.0);
    assert_eq!(d.support_sizing().unwrap().radius, 1.5);
    d.reset(vec![0.5; 25]).unwrap();
    assert!(d.change().unwrap().iter().all(|&c| c == 0.0));
    assert_eq!(d.support_sizing(), None);
}

/// Issue 13's floor at a quarter of its area (2 m square: 10,000 reference points, scans of
/// 7,500 points, the same densities), 5 mm noise, a 0.3 m plate (`sign` +1) or dent (−1) of
/// depth `h` in the middle. Returns the model, the scans and the truth (reference points under
/// the plate).
fn floor_case(
    h: f64,
    sign: f64,
    scans: usize,
    seed: u64,
) -> (ReferenceModel, Vec<Scan>, Vec<bool>) {
    const SIDE: f64 = 2.0;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let under = |x: f64, y: f64| (x - 1.0).abs() < 0.15 && (y - 1.0).abs() < 0.15;
    let mut model = ReferenceModel::default();
    let mut truth = Vec::new();
    for _ in 0..10_000 {
        let (x, y): (f64, f64) = (rng.random_range(0.0..SIDE), rng.random_range(0.0..SIDE));
        model.points.push([x, y, 0.0]);
        model.normals.push([0.0, 0.0, 1.0]);
        truth.push(under(x, y));
    }
    let noise = Normal::new(0.0, 0.005).unwrap();
    let scans = (0..scans)
        .map(|_| {
            let points = (0..7_500)
                .map(|_| {
                    let (x, y): (f64, f64) =
                        (rng.random_range(0.0..SIDE), rng.random_range(0.0..SIDE));
                    let z = if under(x, y) { sign * h } else { 0.0 };
                    [
                        x + noise.sample(&mut rng),
                        y + noise.sample(&mut rng),
                        z + noise.sample(&mut rng),
                    ]
                })
                .collect();
            Scan::new(points, ScanCovariance::isotropic(0.005))
        })
        .collect();
    (model, scans, truth)
}

/// M3C2's distance (Lague et al. 2013) with the reference points as core points and their
/// normals, written out for this test (not py4dgeo): the mean offset along the normal of the
/// scan points in a cylinder of radius `r` and half-length `r` around the normal, minus that
/// of the reference points (0 here: the reference is the plane). NaN for an empty cylinder.
fn cylinder_mean(model: &ReferenceModel, scans: &[Scan], r: f64) -> Vec<f64> {
    let points: Vec<[f64; 3]> = scans.iter().flat_map(|s| s.points.clone()).collect();
    let cloud = ReferenceIndex::new(ReferenceModel {
        normals: vec![[0.0, 0.0, 1.0]; points.len()],
        points: points.clone(),
    })
    .unwrap();
    model
        .points
        .iter()
        .map(|c| {
            let near = cloud.within(c, r * std::f64::consts::SQRT_2);
            let along: Vec<f64> = near
                .iter()
                .map(|&i| points[i])
                .filter(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) <= r * r)
                .filter(|p| (p[2] - c[2]).abs() <= r)
                .map(|p| p[2] - c[2])
                .collect();
            along.iter().sum::<f64>() / along.len() as f64
        })
        .collect()
}

fn support_beliefs(model: &ReferenceModel, scans: &[Scan], p: DetectorParams) -> Vec<f64> {
    let index = Arc::new(ReferenceIndex::new(model.clone()).unwrap());
    let mut d = Detector::with_prior(index, 0.5, p).unwrap();
    for s in scans {
        d.update(s).unwrap();
    }
    d.beliefs().to_vec()
}

#[test]
fn on_the_issues_floor_the_support_ranks_plates_and_dents_as_well_as_a_cylinder_mean() {
    use crate::detector::roc::Roc;
    // 2 σ plates and dents, three scans and one: the sized support against M3C2's distance
    // (5 cm cylinder) and against the paper's scan mode (k = 5), by ROC AUC and recall at 1 %
    // false positives over all reference points.
    for (sign, hypothesis, scans, seed) in [
        (1.0, Hypothesis::Outward, 3, 11),
        (-1.0, Hypothesis::Inward, 3, 12),
        (1.0, Hypothesis::Outward, 1, 13),
    ] {
        let h = 0.01;
        let (model, scans, truth) = floor_case(h, sign, scans, seed);
        let support = DetectorParams {
            hypothesis,
            ..DetectorParams::support(0.8 * h)
        };
        let ours = Roc::new(&support_beliefs(&model, &scans, support), &truth).unwrap();
        let m3c2: Vec<f64> = cylinder_mean(&model, &scans, 0.05)
            .into_iter()
            .map(|d| {
                if d.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    sign * d
                }
            })
            .collect();
        let m3c2 = Roc::new(&m3c2, &truth).unwrap();
        let paper = DetectorParams {
            epsilon: 0.8 * h,
            ..DetectorParams::default()
        };
        let paper = Roc::new(&support_beliefs(&model, &scans, paper), &truth).unwrap();
        let (a, r) = (ours.auc, ours.recall_at(0.01));
        println!(
            "sign {sign}, {} scans: support {a:.4} / {r:.3}, cylinder mean {:.4} / {:.3}, \
             scan mode {:.4} / {:.3}",
            scans.len(),
            m3c2.auc,
            m3c2.recall_at(0.01),
            paper.auc,
            paper.recall_at(0.01)
        );
        assert!(a >= m3c2.auc - 1e-3, "AUC {a} vs {}", m3c2.auc);
        assert!(r >= m3c2.recall_at(0.01) - 0.01, "recall {r}");
        assert!(a > 0.99 && r > 0.9, "{a} {r}");
        if sign > 0.0 {
            assert!(a > paper.auc && r > paper.recall_at(0.01));
        }
    }
}
