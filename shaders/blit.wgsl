// Copies the points image (drawn with one sample per pixel) into the multisampled overlay pass:
// one full-screen triangle, each pixel fetched from the same place (textureLoad: no sampler, no
// filtering, so the colours arrive unchanged).

@group(0) @binding(0) var points_image: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    // (-1, -1), (3, -1), (-1, 3): covers the whole target.
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(points_image, vec2<i32>(pixel.xy), 0);
}
