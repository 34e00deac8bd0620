//! The renderer's speed target (issue 5): one million belief-coloured points plus the 9-region
//! graph at 1920×1080, offscreen, including the upload of the points, drawing, readback and PNG
//! encoding, with a renderer already created (device and pipelines reused between frames).
//! Target on lavapipe (2-core x86_64): median ≤ 1.5 s. Creating the renderer is measured apart.
//!
//! `cargo bench -p ergoscan-core --features render --bench render` (`-- 1280x720` for the viewer-sized
//! frames with and without a point budget alone).

use criterion::{Criterion, criterion_group, criterion_main};
use ergoscan_core::render::{
    OffscreenOptions, OffscreenRenderer, PointColour, PointSize, Scene, encode_png, simulation,
};
use ergoscan_core::sim::Scenario;
use ergoscan_core::sim::geometry::{IBeam, sample_faces};
use ergoscan_core::sim::scenario::paper_tank;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const POINTS: usize = 1_000_000;
const WIDTH: u32 = 1920;
const HEIGHT: u32 = 1080;

/// The paper's directed tank (its graph and step-0 scene) with a million points on its nine
/// I-beams, beliefs varying along each beam, a plan and entropies.
fn scene() -> Scene {
    let tank = Scenario::build(&paper_tank(true), "builtin:paper-tank-directed", None).unwrap();
    let mut scene = simulation::scenario_scene(&tank, 1, 0, Some(PointSize::Pixels(1.5)));
    let beam = IBeam::default();
    let per = POINTS / 9 + 1;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut points = Vec::with_capacity(POINTS);
    let mut normals = Vec::with_capacity(POINTS);
    for region in &tank.regions {
        let (p, n) = sample_faces(&beam.faces(region.position), per, &mut rng);
        points.extend(p);
        normals.extend(n);
    }
    points.truncate(POINTS);
    normals.truncate(POINTS);
    let beliefs: Vec<f64> = points
        .iter()
        .map(|p| ((p[0] / 700.0).sin() * 0.45 + 0.5 + 0.04 * rng.random::<f64>()).clamp(0.0, 1.0))
        .collect();
    let layer = &mut scene.points[0];
    layer.positions = points;
    layer.normals = Some(normals);
    layer.colour = PointColour::Belief(beliefs);
    let graph = scene.graph.as_mut().unwrap();
    graph.set_entropies(&[0.1, 0.6, 0.3, 0.69, 0.2, 0.5, 0.4, 0.05, 0.65]);
    graph.set_probabilities(|i, j| if i == j { 0.3 } else { 0.25 });
    graph.current = Some(4);
    graph.planned = vec![4, 5, 8, 7, 6, 3, 0, 1, 2, 5];
    scene.title = Some("1 000 000 points".into());
    scene
}

/// User + system CPU time of this process (all threads, lavapipe's included), Linux only (NaN
/// elsewhere).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

fn bench(c: &mut Criterion) {
    let scene = scene();
    let mut group = c.benchmark_group("render");
    group.sample_size(10);
    group.bench_function("create_renderer", |b| {
        b.iter(|| {
            black_box(
                pollster::block_on(OffscreenRenderer::new(OffscreenOptions::default())).unwrap(),
            )
        })
    });
    let mut renderer =
        pollster::block_on(OffscreenRenderer::new(OffscreenOptions::default())).unwrap();
    // Wall time depends on what else the machine runs; the process's CPU time per frame much
    // less: print both for three frames first.
    for _ in 0..3 {
        let (t, c) = (std::time::Instant::now(), cpu_seconds());
        let image = pollster::block_on(renderer.render(&scene, WIDTH, HEIGHT)).unwrap();
        black_box(encode_png(&image).unwrap());
        eprintln!(
            "one frame: wall {:.3} s, cpu {:.3} s",
            t.elapsed().as_secs_f64(),
            cpu_seconds() - c
        );
    }
    eprintln!(
        "adapter: {} ({:?})",
        renderer.adapter_info().name,
        renderer.adapter_info().backend
    );
    group.bench_function("frame_1M_points_1920x1080_png", |b| {
        b.iter(|| {
            let image = pollster::block_on(renderer.render(&scene, WIDTH, HEIGHT)).unwrap();
            black_box(encode_png(&image).unwrap())
        })
    });
    pollster::block_on(renderer.upload(&scene)).unwrap();
    group.bench_function("frame_1M_points_1920x1080_without_upload_or_png", |b| {
        b.iter(|| {
            black_box(pollster::block_on(renderer.render_uploaded(&scene, WIDTH, HEIGHT)).unwrap())
        })
    });
    // An interactive viewer's frame: 1280x720, the points already uploaded, with eye-dome
    // lighting (the default), all the million points or a budget of 200 000 (a stable subsample
    // with grown splats). Drawing and readback, no PNG.
    for (name, budget) in [
        ("frame_1M_points_1280x720_edl_no_budget", None),
        ("frame_1M_points_1280x720_edl_budget_200k", Some(200_000)),
    ] {
        renderer.renderer().set_point_budget(budget);
        group.bench_function(name, |b| {
            b.iter(|| {
                black_box(pollster::block_on(renderer.render_uploaded(&scene, 1280, 720)).unwrap())
            })
        });
    }
    let mut no_edl = scene.clone();
    no_edl.style.edl = 0.0;
    renderer.renderer().set_point_budget(None);
    group.bench_function("frame_1M_points_1280x720_no_edl_no_budget", |b| {
        b.iter(|| {
            black_box(pollster::block_on(renderer.render_uploaded(&no_edl, 1280, 720)).unwrap())
        })
    });
    let image = pollster::block_on(renderer.render(&scene, WIDTH, HEIGHT)).unwrap();
    group.bench_function("png_1920x1080", |b| {
        b.iter(|| black_box(encode_png(&image).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
