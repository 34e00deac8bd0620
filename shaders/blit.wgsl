// Copies the points image (drawn with one sample per pixel) into the multisampled overlay pass:
// one full-screen triangle, each pixel fetched from the same place (textureLoad: no sampler, no
// filtering, so the colours arrive unchanged), with eye-dome lighting (EDL) on the way.
//
// EDL (Boucheny's, as Potree and CloudCompare draw it): a pixel is darkened by how much nearer to
// the eye its neighbours are, in log2 of the distance, so a flange in front of a web, a step, or
// the far side of a silhouette gets a dark line, and surfaces turned away from the eye a soft shade:
//
//   response = sum over the N neighbours of max(0, log2 z(pixel) - log2 z(neighbour)) / N
//   shade    = exp(-strength * 300 * response)
//
// with one change: the neighbours are taken in opposite pairs and a pair responds to the second
// difference of log2 z (see fs_main), so a face seen at a slant is not darkened as a whole (plain
// EDL dims every face turned from the eye by up to a third, and the colours here carry beliefs);
// steps and silhouettes respond as in plain EDL, concave creases too.
//
// log2 differences are ratios of distances, so the same strength works for scenes in mm and in m.
//
// Depth: the points pass's own depth buffer (Depth32Float, `depth` below), read with textureLoad
// as an unfilterable-float `texture_2d<f32>`. That is WebGL2-safe where the alternatives are not:
// naga's GLSL backend cannot `textureLoad` a `texture_depth_2d` (it becomes a `sampler2DShadow`),
// but a depth texture read through a plain `sampler2D` with texelFetch is core GLSL ES 3.00; a
// float colour attachment for the distance (R32Float, R16Float) needs EXT_color_buffer_float, and
// packing it into a second RGBA8 attachment would cost every splat fragment another write. The
// stored value is the standard [0, 1] perspective depth d = k/(k-1) (1 - n/z) with k = far/near,
// so z/n = k / (k - d (k - 1)); with the near and far planes the camera picks (k of a few to a
// few thousand) Depth32Float resolves it to well under the differences EDL responds to.
// Background pixels (depth 1, the clear value) keep their colour unless a neighbour is a point:
// then they are darkened by exp(-outline * strength * such neighbours), the dark rim around an
// object (weaker than Potree's full black, which rings every lone splat of a sparse cloud).

struct Edl {
    // x: strength (0: off, plain copy); y: neighbour radius in pixels; z: k = far / near;
    // w: outline, the darkening exponent of a background pixel per neighbouring point pixel.
    params: vec4<f32>,
};

@group(0) @binding(0) var points_image: texture_2d<f32>;
@group(0) @binding(1) var depth_image: texture_2d<f32>;
@group(0) @binding(2) var<uniform> edl: Edl;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    // (-1, -1), (3, -1), (-1, 3): covers the whole target.
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The distance over the near plane's, from a stored depth below 1.
fn distance(d: f32) -> f32 {
    let k = edl.params.z;
    return k / max(k - d * (k - 1.0), 1e-30);
}

const NEIGHBOURS: u32 = 8u;

@fragment
fn fs_main(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pixel.xy);
    let colour = textureLoad(points_image, p, 0);
    let strength = edl.params.x;
    if (strength <= 0.0) {
        return colour;
    }
    let last = vec2<i32>(textureDimensions(depth_image)) - vec2<i32>(1, 1);
    let d = textureLoad(depth_image, p, 0).r;
    let background = d >= 1.0;
    let here = distance(min(d, 0.99999));
    let r = edl.params.y;
    // The neighbours in opposite pairs (a, b): a pair adds max(0, 2 log2 z - log2 z_a - log2 z_b),
    // the second difference, so a plain slope (a face turned away from the eye, whose depth is
    // linear across the pixel) stays its colour and only steps, creases and silhouettes darken; at
    // a step, where one of the pair is level with the pixel, it is the plain difference of the
    // other. A pair with a background member adds that of the other alone. The sum is the log2
    // of a product of distance ratios: one log2 per pixel (each factor is at most k^2 with
    // k = far / near <= 1e4, so the product of four stays inside f32).
    var product = 1.0;
    var points = 0.0;
    for (var i = 0u; i < NEIGHBOURS / 2u; i = i + 1u) {
        let angle = f32(i) * 0.7853982;
        let offset = vec2<i32>(round(vec2<f32>(cos(angle), sin(angle)) * r));
        let da = textureLoad(depth_image, clamp(p + offset, vec2<i32>(0, 0), last), 0).r;
        let db = textureLoad(depth_image, clamp(p - offset, vec2<i32>(0, 0), last), 0).r;
        if (da < 1.0 && db < 1.0) {
            points = points + 2.0;
            product = product * max(1.0, here * here / (distance(da) * distance(db)));
        } else if (da < 1.0) {
            points = points + 1.0;
            product = product * max(1.0, here / distance(da));
        } else if (db < 1.0) {
            points = points + 1.0;
            product = product * max(1.0, here / distance(db));
        }
    }
    var shade = 1.0;
    if (background) {
        shade = exp(-edl.params.w * strength * points);
    } else {
        shade = exp(-strength * 300.0 * log2(product) / f32(NEIGHBOURS));
    }
    return vec4<f32>(colour.rgb * shade, colour.a);
}
