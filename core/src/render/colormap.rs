//! Colour maps: beliefs through viridis, region entropy through a white-to-orange ramp.
//!
//! Beliefs `b ∈ [0, 1]` are drawn with matplotlib's **viridis**, a perceptually uniform sequential
//! map (equal steps in belief look like equal steps in colour, lightness rises monotonically, it
//! reads in grey scale and for the common colour-vision deficiencies). The 256-entry table is the
//! reference one; `b` picks entry `round(255 b)` (no interpolation, so the GPU, the colour bar and
//! this module agree to the byte). The GPU gets the same table as a uniform array.
//!
//! Region entropy (nats, `0 ≤ H ≤ ln 2`) tints the graph's nodes from white (known) to a deep
//! orange (most uncertain), a hue that viridis does not use, so node tints never read as beliefs.

#[path = "viridis_data.rs"]
mod viridis_data;

pub(crate) use viridis_data::VIRIDIS;

/// An sRGB colour with alpha, 8 bits per channel (what the PNG stores).
pub type Rgba8 = [u8; 4];

/// Index into the 256-entry table for a value in `[0, 1]` (clamped; NaN maps to 0).
pub fn viridis_index(t: f64) -> usize {
    if t.is_nan() {
        return 0;
    }
    (t.clamp(0.0, 1.0) * 255.0).round() as usize
}

/// The viridis colour of `t ∈ [0, 1]` (clamped), as 8-bit sRGB.
pub fn viridis(t: f64) -> Rgba8 {
    let [r, g, b] = VIRIDIS[viridis_index(t)];
    [to_u8(r), to_u8(g), to_u8(b), 255]
}

/// The table as `vec4<f32>` entries (alpha 1), laid out for the shaders' uniform array.
pub(crate) fn viridis_uniform() -> [[f32; 4]; 256] {
    let mut out = [[0.0; 4]; 256];
    for (o, [r, g, b]) in out.iter_mut().zip(VIRIDIS.iter()) {
        // Round through 8 bits so the GPU's output bytes equal `viridis()`.
        *o = [quantise(*r), quantise(*g), quantise(*b), 1.0];
    }
    out
}

/// White for `h = 0` to deep orange for `h = h_max` (linear in sRGB; `h` clamped to `[0, h_max]`).
pub fn entropy_tint(h: f64, h_max: f64) -> Rgba8 {
    const LOW: [f64; 3] = [255.0, 255.0, 255.0];
    const HIGH: [f64; 3] = [230.0, 110.0, 20.0];
    let t = if h_max > 0.0 && h.is_finite() {
        (h / h_max).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mix = |i: usize| (LOW[i] + (HIGH[i] - LOW[i]) * t).round() as u8;
    [mix(0), mix(1), mix(2), 255]
}

/// Relative luminance (sRGB coefficients on the encoded values; enough to pick black or white text).
pub fn luminance(c: Rgba8) -> f64 {
    (0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64) / 255.0
}

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn quantise(v: f32) -> f32 {
    to_u8(v) as f32 / 255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_the_reference_colours() {
        // matplotlib: viridis(0) = #440154, viridis(1) = #fde725, viridis(0.5) = #21918c.
        assert_eq!(viridis(0.0), [0x44, 0x01, 0x54, 255]);
        assert_eq!(viridis(1.0), [0xfd, 0xe7, 0x25, 255]);
        assert_eq!(viridis(128.0 / 255.0), [0x21, 0x91, 0x8c, 255]);
    }

    #[test]
    fn clamps_and_handles_nan() {
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis_index(f64::NAN), 0);
        assert_eq!(viridis_index(0.5), 128);
    }

    #[test]
    fn lightness_rises_monotonically() {
        // Viridis is sequential: luminance never falls along the table (within rounding).
        let mut last = -1.0;
        for i in 0..256 {
            let l = luminance(viridis(i as f64 / 255.0));
            assert!(l >= last - 0.004, "entry {i}: {l} after {last}");
            last = l;
        }
    }

    #[test]
    fn uniform_table_matches_bytes() {
        let u = viridis_uniform();
        for (i, e) in u.iter().enumerate() {
            let c = viridis(i as f64 / 255.0);
            for k in 0..3 {
                assert_eq!((e[k] * 255.0).round() as u8, c[k]);
            }
            assert_eq!(e[3], 1.0);
        }
    }

    #[test]
    fn entropy_tint_ends() {
        assert_eq!(
            entropy_tint(0.0, std::f64::consts::LN_2),
            [255, 255, 255, 255]
        );
        assert_eq!(
            entropy_tint(1.0, std::f64::consts::LN_2),
            [230, 110, 20, 255]
        );
        assert_eq!(entropy_tint(f64::NAN, 1.0), [255, 255, 255, 255]);
        assert!(luminance(entropy_tint(0.3, 0.6)) < 1.0);
    }
}
