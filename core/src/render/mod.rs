//! The wgpu renderer (feature `render`): belief-coloured point clouds and the region graph,
//! offscreen to RGBA8/PNG now, into a window or a web canvas with the same pipelines later.
//!
//! - [`scene`]: the plain-data description of a picture ([`Scene`]: point layers with beliefs or a
//!   solid colour, the graph layer, the camera, the style). An episode step maps onto it directly.
//! - [`camera`]: look-at perspective camera, default 3/4 framing from the bounds.
//! - [`colormap`]: viridis for beliefs, white-to-orange for region entropy.
//! - [`renderer`]: pipelines and buffers on any `wgpu::Device` (WebGL2 limits, no storage buffers);
//!   its three pipelines (points, overlay, blit) are made in `pipelines`.
//! - [`offscreen`]: its own device (respecting `WGPU_BACKEND`), render to a texture, read back.
//! - [`graph`], [`legend`], [`overlay`], [`font`]: the 2-D annotation layer, tessellated on the CPU.
//! - [`simulation`]: scenes of the simulation: a scenario at step 0, a recorded episode at step `N`.
//! - [`present`]: copies a rendered view into a rectangle of a window's surface (the viewer).
//! - [`png`]: fast PNG encoding.
//!
//! ```no_run
//! # async fn demo() -> Result<(), ergoscan_core::render::RenderError> {
//! use ergoscan_core::render::{OffscreenOptions, OffscreenRenderer, encode_png, simulation};
//! use ergoscan_core::sim::{Scenario, scenario::paper_tank};
//! let tank = Scenario::build(&paper_tank(false), "builtin:paper-tank", None).unwrap();
//! // Step 0 with the priors of trial 0 drawn from seed 1.
//! let scene = simulation::scenario_scene(&tank, 1, 0, None);
//! let mut renderer = OffscreenRenderer::new(OffscreenOptions::default()).await?;
//! let image = renderer.render(&scene, 960, 640).await?;
//! let png: Vec<u8> = encode_png(&image)?;
//! # Ok(()) }
//! ```

pub mod adapters;
pub mod camera;
pub mod colormap;
pub mod error;
pub mod font;
pub mod graph;
pub mod inputs;
pub mod labels;
pub mod legend;
pub mod offscreen;
pub mod overlay;
mod pipelines;
pub mod png;
pub mod present;
pub mod renderer;
pub mod scene;
pub mod simulation;

pub use camera::{Camera, View};
pub use colormap::{Rgba8, viridis};
pub use error::RenderError;
pub use offscreen::{OffscreenOptions, OffscreenRenderer};
pub use png::encode_png;
pub use present::{VIEW_WGSL, ViewBlit};
pub use renderer::{
    BLIT_WGSL, FrameInfo, OVERLAY_WGSL, POINTS_WGSL, Renderer, budget_counts, edl_shade,
    stable_order,
};
pub use scene::{
    CameraSpec, GraphEdge, GraphLayer, GraphNode, PointColour, PointLayer, PointSize, SCAN_GREY,
    Scene, Style,
};

/// Every WGSL module of the renderer with its file name (for the shader validation test).
pub const SHADERS: &[(&str, &str)] = &[
    ("points.wgsl", POINTS_WGSL),
    ("overlay.wgsl", OVERLAY_WGSL),
    ("blit.wgsl", BLIT_WGSL),
    ("view.wgsl", VIEW_WGSL),
];
