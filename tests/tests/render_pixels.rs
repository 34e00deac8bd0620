//! What the renderer puts into pixels, checked exactly where it can be: colours of the colour map
//! and of solid layers, round splats of the requested size, the depth test, world-sized splats
//! shrinking with distance, orientation, sizes that need row padding, and errors.

mod render_support;

use ergoscan_core::render::{
    CameraSpec, OffscreenOptions, OffscreenRenderer, PointLayer, PointSize, RenderError, Scene,
    viridis,
};
use render_support::render;

const BG: [u8; 4] = [246, 246, 244, 255];

/// Looking along +y from (0, -10, 0) at the origin, 90° field of view, no legend, no EDL.
fn scene(layers: Vec<PointLayer>) -> Scene {
    let mut s = Scene {
        points: layers,
        camera: CameraSpec {
            eye: Some([0.0, -10.0, 0.0]),
            target: Some([0.0; 3]),
            fov_y_deg: Some(90.0),
            up: None,
        },
        ..Default::default()
    };
    s.style.legend = false;
    // Exact colours and splat outlines: no eye-dome lighting (its own tests turn it on).
    s.style.edl = 0.0;
    s
}

fn belief_point(p: [f64; 3], b: f64, size: PointSize) -> PointLayer {
    PointLayer::beliefs("p", vec![p], vec![b], size)
}

fn count(img: &image::RgbaImage, c: [u8; 4]) -> usize {
    img.pixels().filter(|p| p.0 == c).count()
}

#[test]
fn a_splat_has_the_colour_map_colour_and_its_pixel_radius() {
    for (b, r) in [(1.0, 10.0f32), (0.0, 6.0), (0.5, 15.0)] {
        let img = render(
            &scene(vec![belief_point([0.0; 3], b, PointSize::Pixels(r))]),
            101,
            101,
        );
        let c = viridis(b);
        assert_eq!(
            img.get_pixel(50, 50).0,
            c,
            "centre of the splat of belief {b}"
        );
        // Round: about π r² pixels fully inside, none outside the circle.
        let inside = count(&img, c) as f64;
        let area = std::f64::consts::PI * (r as f64).powi(2);
        assert!(
            (inside - area).abs() < 0.12 * area,
            "belief {b}, r {r}: {inside} px for {area}"
        );
        for (x, y, p) in img.enumerate_pixels() {
            let d = ((x as f64 + 0.5 - 50.5).powi(2) + (y as f64 + 0.5 - 50.5).powi(2)).sqrt();
            if d > r as f64 + 1.5 {
                assert_eq!(p.0, BG, "pixel {x},{y} outside the splat");
            }
        }
        // The corner of the quad (inside the square, outside the circle) is background.
        let k = (r * 0.85) as u32;
        assert_eq!(img.get_pixel(50 + k, 50 + k).0, BG);
    }
}

#[test]
fn a_solid_layer_has_its_colour() {
    let layer = PointLayer::solid(
        "scan",
        vec![[0.0; 3]],
        [10, 200, 30, 255],
        PointSize::Pixels(5.0),
    );
    let img = render(&scene(vec![layer]), 41, 41);
    assert_eq!(img.get_pixel(20, 20).0, [10, 200, 30, 255]);
}

#[test]
fn the_nearer_point_wins_whatever_the_order() {
    let near = belief_point([0.0, -5.0, 0.0], 0.0, PointSize::Pixels(8.0));
    let far = belief_point([0.0, 5.0, 0.0], 1.0, PointSize::Pixels(20.0));
    for layers in [vec![near.clone(), far.clone()], vec![far, near]] {
        let img = render(&scene(layers), 61, 61);
        assert_eq!(img.get_pixel(30, 30).0, viridis(0.0));
        // The far, bigger splat shows around the near one.
        assert_eq!(img.get_pixel(30 + 14, 30).0, viridis(1.0));
    }
}

#[test]
fn world_sized_splats_shrink_with_distance() {
    let size = PointSize::World(1.0);
    let near = render(&scene(vec![belief_point([0.0; 3], 1.0, size)]), 201, 201);
    let far = render(
        &scene(vec![belief_point([0.0, 10.0, 0.0], 1.0, size)]),
        201,
        201,
    );
    let (a_near, a_far) = (
        count(&near, viridis(1.0)) as f64,
        count(&far, viridis(1.0)) as f64,
    );
    // 90° fov on 201 px: 100.5 px per unit at distance 1, so r = 10.05 px at 10 and 5.03 at 20.
    let expect = |r: f64| std::f64::consts::PI * r * r;
    assert!(
        (a_near - expect(10.05)).abs() < 0.12 * expect(10.05),
        "{a_near}"
    );
    assert!(
        (a_far - expect(5.025)).abs() < 0.2 * expect(5.025),
        "{a_far}"
    );
}

#[test]
fn right_is_right_and_up_is_up() {
    // +x is right and +z up for this camera: the point lands in the top right quadrant.
    let img = render(
        &scene(vec![belief_point(
            [5.0, 0.0, 5.0],
            1.0,
            PointSize::Pixels(3.0),
        )]),
        100,
        60,
    );
    let hits: Vec<(u32, u32)> = img
        .enumerate_pixels()
        .filter(|(_, _, p)| p.0 == viridis(1.0))
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(!hits.is_empty());
    // Aspect 100/60, 90° vertical fov: x = 50 + 5/10 · 30 = 65, y = 30 − 15 = 15.
    for (x, y) in hits {
        assert!((61..=69).contains(&x) && (11..=19).contains(&y), "{x},{y}");
    }
}

#[test]
fn widths_that_need_row_padding_come_back_whole() {
    for (w, h) in [(333, 77), (1, 1), (65, 3), (257, 10)] {
        let img = render(
            &scene(vec![belief_point([0.0; 3], 0.3, PointSize::Pixels(2.0))]),
            w,
            h,
        );
        assert_eq!(img.dimensions(), (w, h));
        // The last column and row are background (nothing from the padding leaks in).
        if w > 8 && h > 8 {
            assert_eq!(img.get_pixel(w - 1, h / 2).0, BG);
            assert_eq!(img.get_pixel(0, h - 1).0, BG);
        }
    }
}

#[test]
fn bad_sizes_and_scenes_are_errors_not_panics() {
    let mut r = pollster::block_on(OffscreenRenderer::new(OffscreenOptions {
        sample_count: 1,
        backends: None,
    }))
    .unwrap();
    let good = scene(vec![belief_point([0.0; 3], 0.3, PointSize::Pixels(2.0))]);
    let e = pollster::block_on(r.render(&good, 0, 10)).unwrap_err();
    assert!(matches!(e, RenderError::ImageSize { width: 0, .. }), "{e}");
    let too_big = r.max_dimension() + 1;
    assert!(matches!(
        pollster::block_on(r.render(&good, too_big, 10)),
        Err(RenderError::ImageSize { .. })
    ));
    let bad = scene(vec![belief_point(
        [f64::NAN, 0.0, 0.0],
        0.3,
        PointSize::Pixels(2.0),
    )]);
    assert!(matches!(
        pollster::block_on(r.render(&bad, 10, 10)),
        Err(RenderError::NonFinitePoint { .. })
    ));
    // Without multisampling the colours are just as exact.
    let img = pollster::block_on(r.render(&good, 21, 21)).unwrap();
    assert_eq!(img.get_pixel(10, 10).0, viridis(0.3));
    // And the renderer still works after the errors.
    assert_eq!(pollster::block_on(r.render(&good, 21, 21)).unwrap(), img);
}

#[test]
fn an_empty_scene_is_background() {
    let img = render(&scene(Vec::new()), 32, 16);
    assert_eq!(count(&img, BG), 32 * 16);
}

/// A square of points `half` across in x and z (spacing `step`), at `y`, in one solid colour;
/// `x0..x1` limits it in x.
fn wall(y: f64, x0: f64, x1: f64, half: f64, step: f64, colour: [u8; 4]) -> PointLayer {
    let mut positions = Vec::new();
    let mut x = x0;
    while x <= x1 + 1e-9 {
        let mut z = -half;
        while z <= half + 1e-9 {
            positions.push([x, y, z]);
            z += step;
        }
        x += step;
    }
    PointLayer::solid("wall", positions, colour, PointSize::Pixels(2.0))
}

fn with_edl(mut s: Scene, edl: f32) -> Scene {
    s.style.edl = edl;
    s
}

/// Eye-dome lighting on a step (a near wall on the left, a far one on the right, both facing the
/// camera): a dark line where the far wall meets the near one, the walls themselves untouched (a
/// plane facing the eye has no depth differences), a darker rim on the background around them,
/// and nothing at all with EDL off.
#[test]
fn edl_draws_a_dark_line_at_a_step_and_leaves_flat_walls_alone() {
    let grey = [200, 200, 200, 255];
    // Distances 4 and 8: the near wall spans pixels 25..50, the far one 50..76.
    let layers = vec![
        wall(-6.0, -2.0, 0.0, 2.0, 0.02, grey),
        wall(-2.0, 0.0, 4.0, 2.0, 0.02, grey),
    ];
    let on = render(&with_edl(scene(layers.clone()), 1.0), 101, 101);
    let off = render(&with_edl(scene(layers), 0.0), 101, 101);
    let row = 50;
    let lum = |img: &image::RgbaImage, x: u32| img.get_pixel(x, row).0[0] as i32;
    // Off: every wall pixel of the row is the walls' grey, the rest background.
    for x in 0..101 {
        let p = off.get_pixel(x, row).0;
        assert!(p == grey || p == BG, "EDL off changed pixel {x}: {p:?}");
    }
    // On: somewhere in the middle, where the far wall starts, a line much darker than the wall.
    let (darkest, at) = (40..61).map(|x| (lum(&on, x), x)).min().unwrap();
    assert!(
        darkest < 100,
        "darkest pixel at the step: {darkest} at x = {at}"
    );
    assert_eq!(lum(&off, at), 200, "the step is on the walls");
    // The walls away from the step and from their outer edges are untouched.
    for x in [30, 40, 56, 65, 70] {
        assert_eq!(on.get_pixel(x, row).0, grey, "wall pixel {x}");
    }
    // The background just outside the near wall's left edge is darker than the background.
    let edge = (0..50).find(|&x| off.get_pixel(x, row).0 == grey).unwrap();
    assert!(edge > 5, "{edge}");
    let rim = on.get_pixel(edge - 1, row).0;
    assert!(rim[0] < BG[0] - 10, "no outline at the left edge: {rim:?}");
    assert_eq!(on.get_pixel(edge - 4, row).0, BG, "the outline is thin");
}

/// The shader's shading is [`edl_shade`]'s: at a small step (distances 10 and 10.15, walls facing
/// the eye), the first pixel of the far wall has three nearer neighbours of eight.
#[test]
fn edl_shading_matches_the_formula() {
    use ergoscan_core::render::edl_shade;
    let grey = [200, 200, 200, 255];
    let (near, far) = (0.0, 0.15);
    for strength in [0.5f32, 1.0, 2.0] {
        // Pixels 30..50 and 50..70.
        let layers = vec![
            wall(near, -4.0, 0.0, 1.0, 0.02, grey),
            wall(far, 0.0, 4.0, 1.0, 0.02, grey),
        ];
        let img = render(&with_edl(scene(layers), strength), 101, 101);
        let (darkest, _) = (45..56)
            .map(|x| (img.get_pixel(x, 50).0[0] as f32, x))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        let (n, f) = (
            (10.0f32 + near as f32).log2(),
            (10.0f32 + far as f32).log2(),
        );
        let mut neighbours = [Some(f); 8];
        neighbours[3] = Some(n);
        neighbours[4] = Some(n);
        neighbours[5] = Some(n);
        let expected = 200.0 * edl_shade(strength, Some(f), &neighbours);
        assert!(
            (darkest - expected).abs() <= 4.0,
            "strength {strength}: {darkest} drawn, {expected} from the formula"
        );
    }
}

fn big_scene(points: usize) -> Scene {
    // A wall of `points` points facing the camera, and a small layer of 1000 in front of it.
    let side = (points as f64).sqrt().ceil() as usize;
    let mut positions = Vec::with_capacity(points);
    for i in 0..points {
        let (a, b) = ((i % side) as f64, (i / side) as f64);
        positions.push([
            -4.0 + 8.0 * a / side as f64,
            -6.0,
            -4.0 + 8.0 * b / side as f64,
        ]);
    }
    let wall = PointLayer::beliefs(
        "wall",
        positions,
        (0..points).map(|i| (i % 7) as f64 / 6.0).collect(),
        PointSize::Pixels(1.0),
    );
    let small = PointLayer::solid(
        "small",
        (0..1000)
            .map(|i| [-1.0 + i as f64 * 0.002, -8.0, 0.0])
            .collect(),
        [255, 0, 0, 255],
        PointSize::Pixels(2.0),
    );
    scene(vec![wall, small])
}

#[test]
fn a_point_budget_draws_that_many_points_the_same_ones_every_upload() {
    let mut r = pollster::block_on(OffscreenRenderer::new(OffscreenOptions {
        sample_count: 1,
        backends: None,
    }))
    .unwrap();
    let s = big_scene(150_000);
    let frame = |r: &mut OffscreenRenderer| {
        pollster::block_on(r.render_uploaded(&s, 160, 120))
            .unwrap()
            .0
    };
    pollster::block_on(r.upload(&s)).unwrap();
    assert_eq!(r.renderer().points_uploaded(), 151_000);
    assert_eq!(r.renderer().points_drawn(), 0);
    let full = frame(&mut r);
    assert_eq!(
        r.renderer().points_drawn(),
        151_000,
        "no budget: everything"
    );
    r.renderer().set_point_budget(Some(1_000_000));
    frame(&mut r);
    assert_eq!(r.renderer().points_drawn(), 151_000, "under the budget");
    for budget in [40_000u64, 75_001, 150_999] {
        r.renderer().set_point_budget(Some(budget));
        frame(&mut r);
        assert_eq!(r.renderer().points_drawn(), budget);
    }
    r.renderer().set_point_budget(Some(40_000));
    let a = frame(&mut r);
    assert!(a != full, "the budget changed nothing");
    // Uploaded again (a new scene object, the same points): the same subsample, the same pixels.
    pollster::block_on(r.upload(&s.clone())).unwrap();
    let b = frame(&mut r);
    assert!(a == b, "the subsample differs between uploads");
    // The subsample is spread over the whole wall and the splats grow: it stays closed.
    let covered = |img: &image::RgbaImage| img.pixels().filter(|p| p.0 != BG).count() as f64;
    assert!(
        covered(&a) > 0.97 * covered(&full),
        "{} of {} pixels covered",
        covered(&a),
        covered(&full)
    );
    // The small layer is drawn whole.
    assert_eq!(count(&a, [255, 0, 0, 255]), count(&full, [255, 0, 0, 255]));
    // Back to no budget: the full picture again.
    r.renderer().set_point_budget(None);
    assert!(frame(&mut r) == full);
    assert_eq!(r.renderer().points_drawn(), 151_000);
    let bounds = r.renderer().points_bounds().unwrap();
    assert_eq!((bounds.0[1], bounds.1[1]), (-8.0, -6.0));
}
