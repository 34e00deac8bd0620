//! Shared by the renderer's image tests: one offscreen renderer per test binary, the perceptual
//! image comparison against goldens, and the fixed scenes.
//!
//! Comparison: both images are converted to CIELAB (D65); a pixel *differs* when the smallest
//! colour difference ΔE*ab between it and the 3×3 neighbourhood around the same place in the other
//! image exceeds [`DELTA_E`], in either direction. The neighbourhood forgives edges that moved by a
//! pixel (rasterisation on another LLVM or CPU), the threshold forgives antialiasing shades; a
//! recoloured region, a missing arrow or a moved label do not pass. At most [`MAX_DIFFERING`] of
//! the pixels may differ. A failure writes `NAME.actual.png` and `NAME.diff.png` (differing pixels
//! red over a faded golden) next to the golden; `UPDATE_GOLDEN=1` rewrites the goldens instead.

#![allow(dead_code)]

pub mod scenes;

use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use ergoscan_core::render::{OffscreenOptions, OffscreenRenderer, RenderError, Scene};

/// ΔE*ab above which a pixel counts as different (about "clearly visible at a glance").
pub const DELTA_E: f64 = 12.0;
/// Fraction of pixels allowed to differ.
pub const MAX_DIFFERING: f64 = 0.002;

static RENDERER: OnceLock<Mutex<OffscreenRenderer>> = OnceLock::new();

fn create() -> OffscreenRenderer {
    match pollster::block_on(OffscreenRenderer::new(OffscreenOptions::default())) {
        Ok(r) => r,
        Err(e @ RenderError::NoAdapter { .. }) => panic!(
            "the renderer's image tests need a graphics adapter: {e}\n(`scripts/setup --test` installs mesa-vulkan-drivers)"
        ),
        Err(e) => panic!("cannot create the offscreen renderer: {e}"),
    }
}

/// Renders `scene` with the one renderer of this test binary.
pub fn render(scene: &Scene, width: u32, height: u32) -> image::RgbaImage {
    let lock = RENDERER.get_or_init(|| Mutex::new(create()));
    let mut r = lock.lock().unwrap_or_else(|e| e.into_inner());
    pollster::block_on(r.render(scene, width, height))
        .unwrap_or_else(|e| panic!("render failed: {e}"))
}

pub fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden")
}

/// sRGB (8 bit) to CIELAB (D65).
pub fn lab(p: [u8; 3]) -> [f64; 3] {
    let lin = |c: u8| {
        let c = c as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let (r, g, b) = (lin(p[0]), lin(p[1]), lin(p[2]));
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f64| {
        if t > 216.0 / 24389.0 {
            t.cbrt()
        } else {
            (24389.0 / 27.0 * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

fn lab_image(img: &image::RgbaImage) -> Vec<[f64; 3]> {
    img.pixels().map(|p| lab([p[0], p[1], p[2]])).collect()
}

fn delta(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Per pixel: the smallest ΔE from `a`'s pixel to the 3×3 neighbourhood in `b`.
fn nearest_delta(a: &[[f64; 3]], b: &[[f64; 3]], w: usize, h: usize) -> Vec<f64> {
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut best = f64::MAX;
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                        best = best.min(delta(a[y * w + x], b[ny as usize * w + nx as usize]));
                    }
                }
            }
            out[y * w + x] = best;
        }
    }
    out
}

/// The outcome of comparing two images of the same size.
pub struct Comparison {
    /// Fraction of pixels that differ.
    pub differing: f64,
    /// The largest per-pixel difference (ΔE after the neighbourhood search).
    pub worst: f64,
    /// Differing pixels in red over a faded copy of `expected`.
    pub diff: image::RgbaImage,
}

/// Compares `actual` with `expected` (same size).
pub fn compare(actual: &image::RgbaImage, expected: &image::RgbaImage) -> Comparison {
    assert_eq!(
        actual.dimensions(),
        expected.dimensions(),
        "image sizes differ"
    );
    let (w, h) = (actual.width() as usize, actual.height() as usize);
    let (la, le) = (lab_image(actual), lab_image(expected));
    let ab = nearest_delta(&la, &le, w, h);
    let ba = nearest_delta(&le, &la, w, h);
    let mut diff = image::RgbaImage::new(w as u32, h as u32);
    let mut count = 0usize;
    let mut worst = 0.0f64;
    for (i, p) in diff.pixels_mut().enumerate() {
        let d = ab[i].max(ba[i]);
        worst = worst.max(d);
        if d > DELTA_E {
            count += 1;
            *p = image::Rgba([255, 0, 0, 255]);
        } else {
            let e = expected.as_raw();
            let grey = (0.3 * e[4 * i] as f64
                + 0.59 * e[4 * i + 1] as f64
                + 0.11 * e[4 * i + 2] as f64) as u8;
            let faded = 255 - (255 - grey) / 3;
            *p = image::Rgba([faded, faded, faded, 255]);
        }
    }
    Comparison {
        differing: count as f64 / (w * h) as f64,
        worst,
        diff,
    }
}

/// The image as the smallest PNG the encoder makes (goldens live in the repository).
pub fn small_png(img: &image::RgbaImage) -> Vec<u8> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let rgb = image::DynamicImage::ImageRgba8(img.clone()).to_rgb8();
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive)
        .write_image(
            rgb.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .unwrap_or_else(|e| panic!("{e}"));
    out
}

/// Renders `scene` and checks it against `tests/golden/NAME.png` (see the module docs).
pub fn check_golden(name: &str, scene: &Scene, width: u32, height: u32) {
    let actual = render(scene, width, height);
    let dir = golden_dir();
    let golden = dir.join(format!("{name}.png"));
    let actual_path = dir.join(format!("{name}.actual.png"));
    let diff_path = dir.join(format!("{name}.diff.png"));
    let write = |path: &PathBuf, img: &image::RgbaImage| {
        std::fs::write(path, small_png(img))
            .unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    };
    if std::env::var("UPDATE_GOLDEN").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(&dir)
            .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
        write(&golden, &actual);
        let _ = std::fs::remove_file(&actual_path);
        let _ = std::fs::remove_file(&diff_path);
        eprintln!("rewrote {}", golden.display());
        return;
    }
    let expected = match image::open(&golden) {
        Ok(img) => img.to_rgba8(),
        Err(e) => {
            write(&actual_path, &actual);
            panic!(
                "no golden image {} ({e}); the rendered image is at {}. Run with UPDATE_GOLDEN=1 to create the golden",
                golden.display(),
                actual_path.display()
            );
        }
    };
    if expected.dimensions() != actual.dimensions() {
        write(&actual_path, &actual);
        panic!(
            "{name}: golden {} is {:?}, rendered {:?} (actual at {}); UPDATE_GOLDEN=1 rewrites it",
            golden.display(),
            expected.dimensions(),
            actual.dimensions(),
            actual_path.display()
        );
    }
    let c = compare(&actual, &expected);
    if c.differing > MAX_DIFFERING {
        write(&actual_path, &actual);
        write(&diff_path, &c.diff);
        panic!(
            "{name}: {:.3} % of pixels differ from the golden by more than ΔE {DELTA_E} (allowed {:.3} %, worst ΔE {:.1}).\n  golden: {}\n  actual: {}\n  diff:   {}\nIf the change is intended, rerun with UPDATE_GOLDEN=1.",
            100.0 * c.differing,
            100.0 * MAX_DIFFERING,
            c.worst,
            golden.display(),
            actual_path.display(),
            diff_path.display()
        );
    }
    let _ = std::fs::remove_file(&actual_path);
    let _ = std::fs::remove_file(&diff_path);
}
