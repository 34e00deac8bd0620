// The viewer's copy of the 3-D view onto the window (core/src/render/present.rs): a triangle covering
// the viewport, sampling the view's texture unchanged (its bytes are sRGB already).
struct Out {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs(@builtin(vertex_index) i: u32) -> Out {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    var out: Out;
    out.position = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@group(0) @binding(0) var view: texture_2d<f32>;

// The nearest texel, read with textureLoad (no sampler: the renderer's shaders keep to uniform
// blocks and sampled textures, as WebGL2 allows).
@fragment
fn fs(in: Out) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(view));
    let texel = vec2<i32>(clamp(floor(in.uv * size), vec2<f32>(0.0), size - 1.0));
    return vec4<f32>(textureLoad(view, texel, 0).rgb, 1.0);
}
