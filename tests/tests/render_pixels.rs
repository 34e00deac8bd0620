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

/// Looking along +y from (0, -10, 0) at the origin, 90° field of view, no legend.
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
