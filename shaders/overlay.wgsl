// The 2-D overlay: the graph, the legend and text, as coloured triangles in pixel coordinates
// (origin top left, y down), drawn over the points with alpha blending and no depth test.

struct Screen {
    // x, y: the target's size in pixels.
    size: vec4<f32>,
};

@group(0) @binding(0) var<uniform> screen: Screen;

struct OverlayIn {
    @location(0) position: vec2<f32>,
    @location(1) colour: vec4<f32>,
};

struct OverlayOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_main(in: OverlayIn) -> OverlayOut {
    var out: OverlayOut;
    let ndc = vec2<f32>(in.position.x / screen.size.x * 2.0 - 1.0, 1.0 - in.position.y / screen.size.y * 2.0);
    out.clip = vec4<f32>(ndc, 0.0, 1.0);
    out.colour = in.colour;
    return out;
}

@fragment
fn fs_main(in: OverlayOut) -> @location(0) vec4<f32> {
    return in.colour;
}
