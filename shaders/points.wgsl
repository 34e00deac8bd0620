// Point clouds as screen-space splats (the re_renderer way, laid out for WebGL2).
//
// Each point is one instance of a 3-vertex triangle around the unit circle. Its data comes from an
// instanced vertex buffer (no storage buffers: WebGL2 has none in vertex shaders), 16 bytes:
// position (f32x3, relative to the scene's centre) and `packed` (unorm8x4: the normal's x, y, z
// mapped from [-1, 1] to [0, 1], and the colour-map entry 0..255 chosen on the CPU; a normal of
// (0.5, 0.5, 0.5), i.e. zero, means "no normal"). The vertex shader expands the triangle around the
// projected centre by the splat radius (pixels, or scene units projected at the point's depth) and
// picks the colour: viridis through a 256-entry uniform table, or the layer's solid colour, dimmed
// by a diffuse light term when the point has a normal (so surfaces facing different ways differ).
// The fragment shader discards outside the unit circle: round, depth-tested splats. A splat with a
// normal takes the depth of its tangent plane at each fragment (the eye ray through the fragment
// meets the plane through the point), so overlapping splats of one surface do not stack up as
// terraces of flat discs, which the eye-dome lighting of the blit pass would draw as scales; one
// without a normal is flat, at the depth of its centre. Per vertex, the corner's ray meets the
// plane at distance w_c; 1 / w_c is affine in screen space for a plane, and the three corners have
// the same clip w, so its linear interpolation is exact at every fragment.

struct Frame {
    view_proj: mat4x4<f32>,
    // xyz: eye position.
    eye: vec4<f32>,
    // xyz: unit direction towards the light (above, left of and behind the camera).
    light: vec4<f32>,
    // x, y: scene viewport size in pixels; z: projection's vertical scale 1/tan(fov/2).
    viewport: vec4<f32>,
    // Stored depth = x + y / distance (x = f / (f - n), y = -n f / (f - n)).
    depth: vec4<f32>,
    // Viridis, entry i = colour of belief i/255 (sRGB values, alpha 1).
    colormap: array<vec4<f32>, 256>,
};

struct Layer {
    // Solid colour (sRGB), used when params.z == 1.
    solid: vec4<f32>,
    // x: radius; y: 0 = radius in pixels, 1 = in scene units; z: 0 = colour map, 1 = solid;
    // w: shading strength in [0, 1].
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> layer: Layer;

struct PointIn {
    @builtin(vertex_index) corner_index: u32,
    @location(0) position: vec3<f32>,
    @location(1) packed: vec4<f32>,
};

struct SplatOut {
    @builtin(position) clip: vec4<f32>,
    // The corner of the quad in [-1, 1]^2: the fragment's place on the splat.
    @location(0) corner: vec2<f32>,
    @location(1) colour: vec4<f32>,
    // 1 / distance of the splat's surface along the fragment's eye ray.
    @location(2) inv_depth: f32,
};

struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

// How far (in splat corner radii) a tilted splat's corner may leave the centre's depth: the tangent
// plane of a surface seen almost edge-on would reach arbitrarily far.
const MAX_TILT: f32 = 4.0;

const MIN_RADIUS_PX: f32 = 1.0;

@vertex
fn vs_main(in: PointIn) -> SplatOut {
    // One triangle around the unit circle (inradius 1): corners (0, 2), (-sqrt 3, -1), (sqrt 3, -1).
    var corner = vec2<f32>(0.0, 2.0);
    if (in.corner_index == 1u) {
        corner = vec2<f32>(-1.7320508, -1.0);
    } else if (in.corner_index == 2u) {
        corner = vec2<f32>(1.7320508, -1.0);
    }
    var clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    var radius_px = layer.params.x;
    if (layer.params.y > 0.5) {
        // Scene units to pixels at this depth (clip.w is the distance in front of the eye).
        radius_px = layer.params.x * frame.viewport.z * 0.5 * frame.viewport.y / max(clip.w, 1e-6);
    }
    radius_px = max(radius_px, MIN_RADIUS_PX);
    let offset = corner * radius_px * 2.0 / frame.viewport.xy;
    let w = max(clip.w, 1e-6);
    clip = vec4<f32>(clip.xy + offset * clip.w, clip.zw);
    let n = in.packed.xyz * 2.0 - 1.0;
    var inv_depth = 1.0 / w;
    if (dot(n, n) > 0.25) {
        // The corner on the view-parallel plane through the point (scene units: one pixel is
        // 2 w / (focal * height) there), then where its eye ray meets the tangent plane.
        let m = frame.view_proj;
        let right = normalize(vec3<f32>(m[0][0], m[1][0], m[2][0]));
        let up = normalize(vec3<f32>(m[0][1], m[1][1], m[2][1]));
        let reach = radius_px * 2.0 * w / (frame.viewport.z * frame.viewport.y);
        let p = in.position - frame.eye.xyz;
        let pc = p + (right * corner.x + up * corner.y) * reach;
        let nn = normalize(n);
        let den = dot(nn, pc);
        let num = dot(nn, p);
        // Distance along the ray relative to the centre's: t = num / den, kept within MAX_TILT
        // corner radii of the centre's depth (and away from a division by zero).
        let limit = MAX_TILT * 2.0 * reach / w;
        var t = 1.0;
        if (abs(den) > 1e-12) {
            t = clamp(num / den, 1.0 - limit, 1.0 + limit);
        }
        inv_depth = 1.0 / max(w * t, 1e-6);
    }

    var colour = layer.solid;
    if (layer.params.z < 0.5) {
        let index = min(u32(in.packed.w * 255.0 + 0.5), 255u);
        colour = frame.colormap[index];
    }
    if (dot(n, n) > 0.25) {
        // Two-sided diffuse light (thin structures are seen from both sides) plus ambient.
        let lambert = abs(dot(normalize(n), frame.light.xyz));
        let shade = mix(1.0, 0.45 + 0.55 * lambert, layer.params.w);
        colour = vec4<f32>(colour.rgb * shade, colour.a);
    }

    var out: SplatOut;
    out.clip = clip;
    out.corner = corner;
    out.colour = vec4<f32>(colour.rgb, 1.0);
    out.inv_depth = inv_depth;
    return out;
}

@fragment
fn fs_main(in: SplatOut) -> FragmentOut {
    if (dot(in.corner, in.corner) > 1.0) {
        discard;
    }
    var out: FragmentOut;
    out.colour = in.colour;
    // Below 1, the clear value, which the eye-dome lighting takes for background.
    out.depth = clamp(frame.depth.x + frame.depth.y * in.inv_depth, 0.0, 0.99999994);
    return out;
}
