//! PNG encoding of rendered images, tuned for speed (a 1920×1080 frame in tens of milliseconds).
//!
//! The renderer's images are opaque, so they are written as 8-bit RGB (a quarter less data than
//! RGBA), with the `png` crate's fast deflate (`CompressionType::Fast`, fdeflate) and the adaptive
//! row filter: much faster than the default level and still several times smaller than raw pixels.

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::error::RenderError;

/// Encodes an RGBA8 image as an RGB PNG (alpha dropped: the renderer's output is opaque).
pub fn encode_png(image: &image::RgbaImage) -> Result<Vec<u8>, RenderError> {
    let rgb: Vec<u8> = image
        .as_raw()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut out = Vec::with_capacity(rgb.len() / 4);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            &rgb,
            image.width(),
            image.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| RenderError::Png(e.to_string()))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_the_pixels() {
        let mut img = image::RgbaImage::new(7, 3);
        for (x, y, p) in img.enumerate_pixels_mut() {
            *p = image::Rgba([x as u8 * 30, y as u8 * 70, 200, 255]);
        }
        let bytes = encode_png(&img).unwrap();
        let back = image::load_from_memory(&bytes).unwrap().to_rgba8();
        assert_eq!(back, img);
    }
}
