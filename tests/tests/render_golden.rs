//! Golden images of fixed scenes, rendered headless (lavapipe in CI) and compared perceptually
//! (see `render_support`). `UPDATE_GOLDEN=1 cargo test -p ergoscan-tests --test render_golden`
//! rewrites them; look at them before committing.

mod render_support;

use render_support::scenes::{self, HEIGHT, WIDTH};
use render_support::{check_golden, compare, render};

#[test]
fn golden_tank_step0() {
    check_golden("tank_step0", &scenes::tank_step0(), WIDTH, HEIGHT);
}

#[test]
fn golden_tank_after_episode() {
    check_golden("tank_episode", &scenes::tank_episode(), WIDTH, HEIGHT);
}

#[test]
fn golden_belief_ply() {
    let dir = tempfile::tempdir().unwrap();
    check_golden(
        "belief_ply",
        &scenes::belief_ply_scene(dir.path()),
        WIDTH,
        HEIGHT,
    );
}

#[test]
fn golden_directed_chain() {
    check_golden("directed_chain", &scenes::directed_chain(), WIDTH, HEIGHT);
}

#[test]
fn the_same_scene_renders_to_the_same_bytes() {
    let scene = scenes::tank_episode();
    let a = render(&scene, WIDTH, HEIGHT);
    let b = render(&scene, WIDTH, HEIGHT);
    assert!(a == b, "two renders of one scene differ");
}

#[test]
fn the_comparison_catches_real_changes_and_forgives_a_pixel_shift() {
    let base = render(&scenes::tank_episode(), WIDTH, HEIGHT);
    // Shifted right by one pixel: every edge moves, the neighbourhood search forgives it.
    let mut shifted = base.clone();
    for y in 0..HEIGHT {
        for x in (1..WIDTH).rev() {
            shifted.put_pixel(x, y, *base.get_pixel(x - 1, y));
        }
    }
    assert!(compare(&shifted, &base).differing < render_support::MAX_DIFFERING);
    // Another belief for the whole scene: a real change that must fail.
    let mut scene = scenes::tank_episode();
    if let ergoscan_core::render::PointColour::Belief(b) = &mut scene.points[0].colour {
        b.iter_mut().for_each(|v| *v = 1.0 - *v);
    }
    let changed = render(&scene, WIDTH, HEIGHT);
    assert!(compare(&changed, &base).differing > 10.0 * render_support::MAX_DIFFERING);
    // One region's node missing its label: small but must fail too.
    let mut scene = scenes::tank_episode();
    scene.graph.as_mut().unwrap().planned.clear();
    let no_plan = render(&scene, WIDTH, HEIGHT);
    assert!(compare(&no_plan, &base).differing > render_support::MAX_DIFFERING);
}

/// The OpenGL ES backend (what WebGL2 runs on, here through EGL and Mesa) draws the same picture
/// as Vulkan. Skipped, with a message, where no GL adapter exists.
#[test]
fn the_gl_backend_matches_the_golden() {
    use ergoscan_core::render::{OffscreenOptions, OffscreenRenderer};
    let options = OffscreenOptions {
        backends: Some(wgpu_backends_gl()),
        ..Default::default()
    };
    let mut r = match pollster::block_on(OffscreenRenderer::new(options)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("skipping: no OpenGL ES adapter ({e})");
            return;
        }
    };
    let actual = pollster::block_on(r.render(&scenes::tank_step0(), WIDTH, HEIGHT)).unwrap();
    let golden = image::open(render_support::golden_dir().join("tank_step0.png"))
        .unwrap()
        .to_rgba8();
    let c = compare(&actual, &golden);
    assert!(
        c.differing <= render_support::MAX_DIFFERING,
        "GL differs from the Vulkan golden on {:.3} % of pixels",
        100.0 * c.differing
    );
}

fn wgpu_backends_gl() -> ergoscan_core::render::offscreen::Backends {
    ergoscan_core::render::offscreen::Backends::GL
}
