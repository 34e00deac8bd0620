//! The GPU side: pipelines and buffers on any wgpu device, drawing into any colour target.
//!
//! [`Renderer`] owns nothing but GPU objects made from a `Device` it is given, so the same code draws
//! offscreen (see [`super::offscreen`]), into a window or into a web canvas. Everything fits
//! WebGL2: the device limits are `Limits::downlevel_webgl2_defaults()`, points come from instanced
//! vertex buffers (no storage buffers), the colour map is a uniform array (4 KiB of the 16 KiB a
//! WebGL2 uniform block may hold), no optional features are used.
//!
//! A frame is: [`Renderer::upload`] the point layers (once per scene; big), then
//! [`Renderer::prepare`] the view, uniforms and overlay (cheap; per camera or size change), then
//! [`Renderer::encode`] the two passes into a command encoder, drawing into the caller's texture
//! view (an offscreen texture, a window's or a canvas's surface texture).
//!
//! Two passes: the points go into an image of their own with one sample per pixel and a depth
//! buffer (splats are cut round by `discard`, which works per pixel, so more samples would cost
//! twice the time and smooth nothing); the second pass, multisampled when asked, copies that image
//! with eye-dome lighting read from the first pass's depth buffer (`Style::edl`, see
//! `shaders/blit.wgsl`) and draws the overlay over it, so arrows, discs and text get antialiased
//! edges (and no EDL outline: the overlay is not in the depth buffer).
//!
//! For interactive frames, [`Renderer::set_point_budget`] caps the points drawn: big layers are
//! stored in a fixed pseudo-random order ([`stable_order`]) so each frame draws a prefix, a stable
//! uniform subsample, with grown splats.

use wgpu::util::DeviceExt;

use super::camera::View;
use super::colormap::{viridis_index, viridis_uniform};
use super::error::RenderError;
use super::graph::{GraphLegend, draw_graph};
use super::legend::{Layout, draw_legend, draw_title, layout, title_box};
use super::overlay::{Overlay, OverlayVertex};
use super::pipelines::{
    blit_pipeline, overlay_pipeline, points_pipeline, uniform_buffer, uniform_group, uniform_layout,
};
use super::scene::{PointColour, PointLayer, PointSize, Scene};

/// The depth buffer's format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The format of the intermediate points image.
pub const POINTS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Layers with more points than this are uploaded in a fixed pseudo-random order ([`stable_order`]),
/// so that any prefix of them is a uniform subsample (what a point budget draws); smaller layers keep
/// their order.
pub const SHUFFLE_MIN_POINTS: usize = 100_000;

/// Points built and written to the GPU at a time (one vertex buffer each): 16 MB of instances.
pub const UPLOAD_CHUNK_POINTS: usize = 1 << 20;

/// The most a subsampled layer's splats grow (`sqrt(points / drawn)`, capped here) to keep its
/// surfaces closed.
pub const MAX_SPLAT_GROWTH: f32 = 3.0;

/// Eye-dome lighting: the neighbours' distance in pixels at UI scale 1 (times the UI scale).
pub const EDL_RADIUS_PX: f32 = 1.0;

/// Eye-dome lighting: a background pixel next to the points is darkened by
/// `exp(-EDL_OUTLINE * strength * neighbours that are points)` (of 8), the objects' outline.
pub const EDL_OUTLINE: f32 = 0.12;

/// The WGSL sources, as compiled into the crate (also what the shader validation test checks).
pub const POINTS_WGSL: &str = include_str!("../../../shaders/points.wgsl");
pub const OVERLAY_WGSL: &str = include_str!("../../../shaders/overlay.wgsl");
pub const BLIT_WGSL: &str = include_str!("../../../shaders/blit.wgsl");

/// One point as the vertex shader reads it (16 bytes, instanced).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PointInstance {
    /// Position relative to the scene's origin (the centre of its bounds), so `f32` keeps precision
    /// for data far from zero.
    pub position: [f32; 3],
    /// `unorm8x4`: the unit normal's x, y, z mapped from `[-1, 1]` to `0..=255` (`[128; 3]`: no
    /// normal), then the belief's entry in the 256-entry colour map (from [`viridis_index`], so the
    /// CPU decides the rounding and the GPU only looks it up; 0 for solid layers).
    pub packed: [u8; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    viewport: [f32; 4],
    depth: [f32; 4],
    colormap: [[f32; 4]; 256],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LayerUniform {
    solid: [f32; 4],
    params: [f32; 4],
}

struct GpuLayer {
    chunks: Vec<(wgpu::Buffer, u32)>,
    /// Points in the layer (the sum of the chunks').
    len: u64,
    /// Uploaded in [`stable_order`] (more than [`SHUFFLE_MIN_POINTS`]): prefixes are subsamples.
    shuffled: bool,
    /// What [`Renderer::prepare`] last wrote, before the budget's splat growth.
    params: Option<LayerUniform>,
    uniform: wgpu::Buffer,
    group: wgpu::BindGroup,
    size: PointSize,
    colour: PointColour,
}

/// What [`Renderer::prepare`] decided: where the scene and legend went, and the camera.
#[derive(Clone, Debug)]
pub struct FrameInfo {
    pub view: View,
    pub layout: Layout,
    pub width: u32,
    pub height: u32,
    pub background: super::colormap::Rgba8,
}

/// The renderer's own textures for one target size.
struct Targets {
    width: u32,
    height: u32,
    _points: wgpu::Texture,
    points_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    blit_group: wgpu::BindGroup,
}

/// Pipelines and GPU buffers for drawing scenes.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    format: wgpu::TextureFormat,
    sample_count: u32,
    points_pipeline: wgpu::RenderPipeline,
    overlay_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    blit_layout: wgpu::BindGroupLayout,
    edl_buffer: wgpu::Buffer,
    targets: Option<Targets>,
    layer_layout: wgpu::BindGroupLayout,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    screen_buffer: wgpu::Buffer,
    screen_group: wgpu::BindGroup,
    layers: Vec<GpuLayer>,
    origin: [f64; 3],
    points_bounds: Option<([f64; 3], [f64; 3])>,
    overlay_buffer: Option<wgpu::Buffer>,
    overlay_len: u32,
    point_budget: Option<u64>,
    points_drawn: u64,
}

impl Renderer {
    /// Creates the pipelines for colour targets of `format` whose overlay pass has `sample_count`
    /// samples per pixel (1 or 4; anything else counts as 1).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let sample_count = if sample_count == 4 { 4 } else { 1 };
        let vs = wgpu::ShaderStages::VERTEX;
        let frame_layout =
            uniform_layout(device, "ergoscan frame", vs | wgpu::ShaderStages::FRAGMENT);
        let layer_layout = uniform_layout(device, "ergoscan layer", vs);
        let screen_layout = uniform_layout(device, "ergoscan screen", vs);
        let multisample = wgpu::MultisampleState {
            count: sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        };
        let points_pipeline = points_pipeline(device, &frame_layout, &layer_layout);
        let overlay_pipeline = overlay_pipeline(device, &screen_layout, format, multisample);
        let (blit_pipeline, blit_layout) = blit_pipeline(device, format, multisample);
        let frame_buffer = uniform_buffer(
            device,
            "ergoscan frame uniform",
            std::mem::size_of::<FrameUniform>() as u64,
        );
        let frame_group = uniform_group(device, &frame_layout, &frame_buffer);
        let screen_buffer = uniform_buffer(device, "ergoscan screen uniform", 16);
        let screen_group = uniform_group(device, &screen_layout, &screen_buffer);
        let edl_buffer = uniform_buffer(device, "ergoscan edl uniform", 16);

        Self {
            device: device.clone(),
            queue: queue.clone(),
            format,
            sample_count,
            points_pipeline,
            overlay_pipeline,
            blit_pipeline,
            blit_layout,
            edl_buffer,
            targets: None,
            layer_layout,
            frame_buffer,
            frame_group,
            screen_buffer,
            screen_group,
            layers: Vec::new(),
            origin: [0.0; 3],
            points_bounds: None,
            overlay_buffer: None,
            overlay_len: 0,
            point_budget: None,
            points_drawn: 0,
        }
    }

    /// The colour format this renderer draws.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// Samples per pixel of the overlay pass (the points are drawn with one).
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Draw at most `budget` points per frame (`None`: all). Over the budget, each layer draws a
    /// prefix proportional to its size; layers of more than [`SHUFFLE_MIN_POINTS`] points are
    /// stored in a fixed pseudo-random order, so their prefix is a uniform subsample, the same set
    /// every frame and every upload, and their splats grow by `sqrt(points / drawn)` (at most
    /// [`MAX_SPLAT_GROWTH`]) to keep surfaces closed. Smaller layers are drawn whole while the
    /// budget allows (see [`budget_counts`]). Takes effect at the next [`Renderer::encode`].
    pub fn set_point_budget(&mut self, budget: Option<u64>) {
        if self.point_budget != budget {
            self.point_budget = budget;
            self.write_layer_uniforms();
        }
    }

    /// The point budget set with [`Renderer::set_point_budget`].
    pub fn point_budget(&self) -> Option<u64> {
        self.point_budget
    }

    /// Points the last [`Renderer::encode`] drew (0 before the first).
    pub fn points_drawn(&self) -> u64 {
        self.points_drawn
    }

    /// Points of every layer of the last [`Renderer::upload`].
    pub fn points_uploaded(&self) -> u64 {
        self.layers.iter().map(|l| l.len).sum()
    }

    /// The axis-aligned bounds of the uploaded points (`None`: no points), in scene units.
    pub fn points_bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        self.points_bounds
    }

    /// How many points of each uploaded layer a frame draws under the current budget.
    fn draw_counts(&self) -> Vec<u64> {
        let layers: Vec<(u64, bool)> = self.layers.iter().map(|l| (l.len, l.shuffled)).collect();
        budget_counts(&layers, self.point_budget)
    }

    /// Writes each layer's uniform from what [`Renderer::prepare`] decided, with the splats of
    /// subsampled layers grown for the budget.
    fn write_layer_uniforms(&self) {
        let counts = self.draw_counts();
        for (layer, &drawn) in self.layers.iter().zip(&counts) {
            let Some(mut u) = layer.params else { continue };
            u.params[0] *= splat_growth(layer.len, drawn);
            self.queue
                .write_buffer(&layer.uniform, 0, bytemuck::bytes_of(&u));
        }
    }

    /// Validates `scene` and uploads its point layers (replacing the previous ones).
    pub fn upload(&mut self, scene: &Scene) -> Result<(), RenderError> {
        scene.validate()?;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in scene.points.iter().flat_map(|l| l.positions.iter()) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        self.points_bounds = lo[0].is_finite().then_some((lo, hi));
        self.origin = match self.points_bounds {
            Some((lo, hi)) => [0, 1, 2].map(|k| (lo[k] + hi[k]) * 0.5),
            None => [0.0; 3],
        };
        let max_per_buffer = (self.device.limits().max_buffer_size
            / std::mem::size_of::<PointInstance>() as u64)
            .max(1) as usize;
        self.layers = scene
            .points
            .iter()
            .map(|layer| self.upload_layer(layer, max_per_buffer))
            .collect();
        Ok(())
    }

    fn upload_layer(&self, layer: &PointLayer, max_per_buffer: usize) -> GpuLayer {
        let o = self.origin;
        let beliefs = match &layer.colour {
            PointColour::Belief(b) => Some(b.as_slice()),
            PointColour::Solid(_) => None,
        };
        let n = layer.positions.len();
        let shuffled = n > SHUFFLE_MIN_POINTS;
        let order: Vec<usize> = if shuffled {
            stable_order(n)
        } else {
            (0..n).collect()
        };
        let instance = |i: usize| {
            let p = &layer.positions[i];
            PointInstance {
                position: [
                    (p[0] - o[0]) as f32,
                    (p[1] - o[1]) as f32,
                    (p[2] - o[2]) as f32,
                ],
                packed: {
                    let [x, y, z] = layer
                        .normals
                        .as_ref()
                        .map(|n| encode_normal(n[i]))
                        .unwrap_or([128; 3]);
                    let index = beliefs.map(|b| viridis_index(b[i]) as u8).unwrap_or(0);
                    [x, y, z, index]
                },
            }
        };
        // Built and uploaded a chunk at a time, so a 10M-point layer never exists twice in memory.
        let per_chunk = max_per_buffer.min(UPLOAD_CHUNK_POINTS);
        let chunks = order
            .chunks(per_chunk)
            .map(|ids| {
                let chunk: Vec<PointInstance> = ids.iter().map(|&i| instance(i)).collect();
                let buffer = self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("ergoscan points"),
                        contents: bytemuck::cast_slice(&chunk),
                        usage: wgpu::BufferUsages::VERTEX,
                    });
                (buffer, chunk.len() as u32)
            })
            .collect();
        let uniform = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ergoscan layer uniform"),
            size: std::mem::size_of::<LayerUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = uniform_group(&self.device, &self.layer_layout, &uniform);
        GpuLayer {
            chunks,
            len: n as u64,
            shuffled,
            params: None,
            uniform,
            group,
            size: layer.size,
            colour: layer.colour_kind(),
        }
    }

    /// Lays out the picture, resolves the camera and writes uniforms and the overlay for a
    /// `width` × `height` target. `scene` must be the one last uploaded (its points are not read).
    pub fn prepare(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<FrameInfo, RenderError> {
        scene.camera_and_graph_valid()?;
        // The graph legend depends only on the graph, so lay out with a first pass of it.
        let graph_legend = scene.graph.as_ref().map(legend_of).unwrap_or_default();
        let layout = layout(scene, graph_legend, width, height);
        let mut bounds = self.points_bounds;
        if let Some(g) = &scene.graph {
            for n in &g.nodes {
                let (lo, hi) = bounds.get_or_insert((n.position, n.position));
                for k in 0..3 {
                    lo[k] = lo[k].min(n.position[k]);
                    hi[k] = hi[k].max(n.position[k]);
                }
            }
        }
        // Room for the graph around its nodes: disc, self-loop and badge reach ~3.5 node radii
        // from the node, and the bounds' corners usually lie outside the nodes.
        let margin = if scene.graph.is_some() {
            24.0 * layout.ui_scale as f64
        } else {
            0.0
        };
        let view = View::with_margin(&scene.camera, bounds, layout.scene, margin)?;

        let eye = view.eye();
        let o = self.origin;
        let frame = FrameUniform {
            view_proj: view.view_proj_from(o),
            eye: [
                (eye[0] - o[0]) as f32,
                (eye[1] - o[1]) as f32,
                (eye[2] - o[2]) as f32,
                1.0,
            ],
            light: {
                let l = view.light_direction();
                [l[0] as f32, l[1] as f32, l[2] as f32, 0.0]
            },
            viewport: [
                layout.scene[2] as f32,
                layout.scene[3] as f32,
                view.focal_y() as f32,
                0.0,
            ],
            depth: {
                let (n, f) = (view.near(), view.far());
                [(f / (f - n)) as f32, (-n * f / (f - n)) as f32, 0.0, 0.0]
            },
            colormap: viridis_uniform(),
        };
        self.queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&frame));
        for layer in &mut self.layers {
            let (radius, world) = match layer.size {
                PointSize::Pixels(r) => (r, 0.0),
                PointSize::World(r) => (r, 1.0),
            };
            let (solid, mode) = match layer.colour {
                PointColour::Solid(c) => ([c[0], c[1], c[2], 255].map(|v| v as f32 / 255.0), 1.0),
                PointColour::Belief(_) => ([0.0; 4], 0.0),
            };
            layer.params = Some(LayerUniform {
                solid,
                params: [radius, world, mode, scene.style.shading],
            });
        }
        self.write_layer_uniforms();
        let edl = [
            scene.style.edl,
            EDL_RADIUS_PX * layout.ui_scale as f32,
            (view.far() / view.near()) as f32,
            EDL_OUTLINE,
        ];
        self.queue
            .write_buffer(&self.edl_buffer, 0, bytemuck::bytes_of(&edl));
        self.queue.write_buffer(
            &self.screen_buffer,
            0,
            bytemuck::bytes_of(&[width as f32, height as f32, 0.0, 0.0]),
        );

        let mut overlay = Overlay::default();
        if let Some(g) = &scene.graph {
            let project = |p: [f64; 3]| {
                let c = view.to_camera(p);
                (c[2] >= view.near()).then(|| (view.camera_to_pixel(c), c[2]))
            };
            let keep_clear: Vec<[f64; 4]> = scene
                .title
                .as_deref()
                .map(|t| title_box(t, &layout))
                .into_iter()
                .chain(layout.panel)
                .collect();
            draw_graph(
                &mut overlay,
                g,
                project,
                layout.ui_scale,
                scene.style.edge_labels,
                &keep_clear,
            );
        }
        if let Some(title) = &scene.title {
            draw_title(&mut overlay, title, &layout);
        }
        if let Some(panel) = layout.panel {
            overlay.rect(panel[0], panel[1], panel[2], panel[3], [255, 255, 255, 255]);
            overlay.rect(panel[0], panel[1], 1.0, panel[3], [215, 215, 215, 255]);
            let h_max = scene
                .graph
                .as_ref()
                .map(|g| g.entropy_max)
                .unwrap_or(std::f64::consts::LN_2);
            draw_legend(&mut overlay, scene, graph_legend, &layout, h_max);
        }
        self.upload_overlay(&overlay.vertices);
        Ok(FrameInfo {
            view,
            layout,
            width,
            height,
            background: scene.style.background,
        })
    }

    fn upload_overlay(&mut self, vertices: &[OverlayVertex]) {
        self.overlay_len = vertices.len() as u32;
        if vertices.is_empty() {
            return;
        }
        let bytes: &[u8] = bytemuck::cast_slice(vertices);
        let fits = self
            .overlay_buffer
            .as_ref()
            .is_some_and(|b| b.size() >= bytes.len() as u64);
        if !fits {
            self.overlay_buffer = Some(self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ergoscan overlay"),
                size: (bytes.len() as u64).next_power_of_two().max(4096),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if let Some(b) = &self.overlay_buffer {
            self.queue.write_buffer(b, 0, bytes);
        }
    }

    fn ensure_targets(&mut self, width: u32, height: u32) {
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height)
        {
            return;
        }
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, format, sample_count, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let att = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let points = texture(
            "ergoscan points image",
            POINTS_FORMAT,
            1,
            att | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let points_view = points.create_view(&Default::default());
        // Sampled by the blit pass for eye-dome lighting.
        let depth_view = texture(
            "ergoscan depth",
            DEPTH_FORMAT,
            1,
            att | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&Default::default());
        let msaa_view = (self.sample_count > 1).then(|| {
            texture("ergoscan overlay msaa", self.format, self.sample_count, att)
                .create_view(&Default::default())
        });
        let blit_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ergoscan points image"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&points_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&depth_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.edl_buffer.as_entire_binding(),
                },
            ],
        });
        self.targets = Some(Targets {
            width,
            height,
            _points: points,
            points_view,
            depth_view,
            msaa_view,
            blit_group,
        });
    }

    /// Records the frame prepared by [`Renderer::prepare`] into `encoder`, drawing into `target`
    /// (a view of a texture of this renderer's format and of the frame's size, single-sampled).
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        info: &FrameInfo,
    ) {
        self.ensure_targets(info.width, info.height);
        let counts = self.draw_counts();
        self.points_drawn = 0;
        let Some(t) = &self.targets else { return };
        let bg = info.background;
        let clear = wgpu::Color {
            r: bg[0] as f64 / 255.0,
            g: bg[1] as f64 / 255.0,
            b: bg[2] as f64 / 255.0,
            a: 1.0,
        };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("ergoscan points"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &t.points_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(clear),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &t.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        // Kept: the blit pass reads it for eye-dome lighting.
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let [x, y, w, h] = info.layout.scene;
            if w >= 1.0 && h >= 1.0 {
                pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
                pass.set_pipeline(&self.points_pipeline);
                pass.set_bind_group(0, &self.frame_group, &[]);
                for (layer, &drawn) in self.layers.iter().zip(&counts) {
                    pass.set_bind_group(1, &layer.group, &[]);
                    let mut left = drawn;
                    for (buffer, count) in &layer.chunks {
                        let n = left.min(*count as u64) as u32;
                        if n == 0 {
                            break;
                        }
                        pass.set_vertex_buffer(0, buffer.slice(..));
                        pass.draw(0..3, 0..n);
                        left -= n as u64;
                        self.points_drawn += n as u64;
                    }
                }
            }
        }
        let (view, resolve_target) = match &t.msaa_view {
            Some(m) => (m, Some(target)),
            None => (target, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ergoscan overlay"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: if resolve_target.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.blit_pipeline);
        pass.set_bind_group(0, &t.blit_group, &[]);
        pass.draw(0..3, 0..1);
        if let (Some(buffer), true) = (&self.overlay_buffer, self.overlay_len > 0) {
            pass.set_pipeline(&self.overlay_pipeline);
            pass.set_bind_group(0, &self.screen_group, &[]);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..self.overlay_len, 0..1);
        }
    }
}

/// What the legend must explain about a graph, without drawing it.
fn legend_of(g: &super::scene::GraphLayer) -> GraphLegend {
    let mut moves = g.planned.windows(2);
    GraphLegend {
        probabilities: g.edges.iter().any(|e| e.probability.is_some()),
        unused_edges: g
            .edges
            .iter()
            .any(|e| e.probability.is_some_and(|p| p <= 0.0)),
        current: g.current.is_some(),
        route: moves.next().is_some(),
        entropy: g.nodes.iter().any(|n| n.entropy.is_some()),
    }
}

/// How many points of each layer (`(points, shuffled)`) a frame draws under `budget`, summing to
/// `min(budget, total)` exactly (largest remainders round):
///
/// - no budget, or everything fits: every layer whole;
/// - else, when the layers kept in their order (not shuffled: a prefix of them would be a biased
///   part of the picture) fit in the budget, they are drawn whole and the shuffled layers share
///   the rest in proportion to their sizes;
/// - else (a budget below the small layers' total) every layer gets its proportional prefix.
pub fn budget_counts(layers: &[(u64, bool)], budget: Option<u64>) -> Vec<u64> {
    let total: u64 = layers.iter().map(|l| l.0).sum();
    let full: Vec<u64> = layers.iter().map(|l| l.0).collect();
    let Some(budget) = budget.filter(|&b| b < total) else {
        return full;
    };
    let fixed: u64 = layers.iter().filter(|l| !l.1).map(|l| l.0).sum();
    let any_shuffled = layers.iter().any(|l| l.1 && l.0 > 0);
    let (share, pool, shared): (Vec<bool>, u64, u64) = if any_shuffled && fixed < budget {
        (
            layers.iter().map(|l| l.1).collect(),
            budget - fixed,
            total - fixed,
        )
    } else {
        (vec![true; layers.len()], budget, total)
    };
    let mut counts = full;
    let mut remainders = Vec::new();
    let mut given = 0u64;
    for (i, l) in layers.iter().enumerate() {
        if !share[i] {
            continue;
        }
        let exact = l.0 as u128 * pool as u128;
        counts[i] = (exact / shared as u128) as u64;
        given += counts[i];
        remainders.push((exact % shared as u128, i));
    }
    // Largest remainder first, ties to the earlier layer.
    remainders.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for &(_, i) in remainders.iter().take((pool - given) as usize) {
        counts[i] += 1;
    }
    counts
}

/// The splat radius factor of a layer of `len` points drawing `drawn`: `sqrt(len / drawn)`, at
/// most [`MAX_SPLAT_GROWTH`] (1 when whole or not drawn at all).
pub fn splat_growth(len: u64, drawn: u64) -> f32 {
    if drawn == 0 || drawn >= len {
        return 1.0;
    }
    ((len as f64 / drawn as f64).sqrt() as f32).min(MAX_SPLAT_GROWTH)
}

/// The fixed pseudo-random order of a big layer's points: a Fisher-Yates shuffle of `0..n` driven
/// by SplitMix64 from a constant seed, so the same `n` always gives the same order (on any machine,
/// with any number of threads), and every prefix is a uniform random subsample.
pub fn stable_order(n: usize) -> Vec<usize> {
    let mut state: u64 = 0x5eed_e960_5ca1_2026;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        // Lemire's multiply-shift: uniform enough in 0..=i for a picture (bias < 2^-40).
        let j = ((next() as u128 * (i as u128 + 1)) >> 64) as usize;
        order.swap(i, j);
    }
    order
}

/// Eye-dome lighting as the blit shader computes it, for one pixel: `depth` and `neighbours` are
/// `log2` distances (`None`: background), neighbour `i` at `i × 45°`, so `i` and `i + 4` are
/// opposite. A point pixel gets `exp(-strength * 300 * sum / 8)` where each opposite pair adds
/// `max(0, 2 depth - a - b)` (the second difference: a plain slope adds 0), or `max(0, depth - a)`
/// when `b` is background (and nothing when both are); a background pixel gets
/// `exp(-EDL_OUTLINE * strength * point neighbours)`; 1 when `strength` is 0.
pub fn edl_shade(strength: f32, depth: Option<f32>, neighbours: &[Option<f32>; 8]) -> f32 {
    if strength <= 0.0 {
        return 1.0;
    }
    let points = neighbours.iter().flatten().count() as f32;
    match depth {
        None => (-EDL_OUTLINE * strength * points).exp(),
        Some(d) => {
            let sum: f32 = (0..4)
                .map(|i| match (neighbours[i], neighbours[i + 4]) {
                    (Some(a), Some(b)) => (2.0 * d - a - b).max(0.0),
                    (Some(a), None) | (None, Some(a)) => (d - a).max(0.0),
                    (None, None) => 0.0,
                })
                .sum();
            (-strength * 300.0 * sum / 8.0).exp()
        }
    }
}

/// A normal as three bytes: each unit component mapped from `[-1, 1]` to `0..=255` (`[128; 3]`,
/// which reads back as almost zero, for a missing or degenerate normal: no shading).
fn encode_normal(n: [f64; 3]) -> [u8; 3] {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len.is_nan() || len <= 1e-12 {
        return [128; 3];
    }
    let q = |v: f64| (((v / len).clamp(-1.0, 1.0) + 1.0) * 127.5).round() as u8;
    [q(n[0]), q(n[1]), q(n[2])]
}

impl PointLayer {
    fn colour_kind(&self) -> PointColour {
        match self.colour {
            PointColour::Belief(_) => PointColour::Belief(Vec::new()),
            PointColour::Solid(c) => PointColour::Solid(c),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instance_layout_is_sixteen_bytes() {
        assert_eq!(std::mem::size_of::<PointInstance>(), 16);
        assert_eq!(std::mem::size_of::<OverlayVertex>(), 12);
        // The frame uniform fits a WebGL2 uniform block (16 KiB).
        assert!(std::mem::size_of::<FrameUniform>() <= 16 << 10);
        assert_eq!(std::mem::size_of::<FrameUniform>() % 16, 0);
    }

    #[test]
    fn budgets_split_in_proportion_and_sum_exactly() {
        let layers = [(300_000, true), (1_000, false), (150_000, true), (0, true)];
        assert_eq!(
            budget_counts(&layers, None),
            vec![300_000, 1_000, 150_000, 0]
        );
        assert_eq!(
            budget_counts(&layers, Some(451_000)),
            vec![300_000, 1_000, 150_000, 0]
        );
        // The small layer whole, the big ones 2:1 of the rest.
        assert_eq!(
            budget_counts(&layers, Some(91_000)),
            vec![60_000, 1_000, 30_000, 0]
        );
        for budget in [1u64, 2, 999, 1_001, 1_002, 12_345, 450_999] {
            let c = budget_counts(&layers, Some(budget));
            assert_eq!(c.iter().sum::<u64>(), budget, "{budget}: {c:?}");
            for (k, l) in c.iter().zip(&layers) {
                assert!(*k <= l.0);
            }
            if budget > 1_000 {
                assert_eq!(c[1], 1_000, "{budget}: the small layer is whole");
                // In proportion, to within one point.
                assert!((c[0] as i64 - 2 * c[2] as i64).abs() <= 2, "{c:?}");
            }
        }
        // Only small layers over the budget: each its share.
        assert_eq!(
            budget_counts(&[(100, false), (300, false)], Some(100)),
            vec![25, 75]
        );
        assert_eq!(budget_counts(&[], Some(10)), Vec::<u64>::new());
        assert_eq!(budget_counts(&[(5, true)], Some(0)), vec![0]);
    }

    #[test]
    fn the_stable_order_is_a_fixed_permutation_whose_prefixes_spread() {
        let a = stable_order(200_000);
        assert_eq!(a, stable_order(200_000), "the same every time");
        let mut sorted = a.clone();
        sorted.sort_unstable();
        assert!(
            sorted.iter().enumerate().all(|(i, &v)| i == v),
            "a permutation"
        );
        assert_ne!(&a[..10], &sorted[..10], "shuffled");
        // A 10 % prefix puts about 10 % of its points in each tenth of the input order.
        let prefix = &a[..20_000];
        for tenth in 0..10 {
            let n = prefix.iter().filter(|&&i| i / 20_000 == tenth).count();
            assert!((1_800..2_200).contains(&n), "tenth {tenth}: {n}");
        }
        assert_eq!(stable_order(0), Vec::<usize>::new());
        assert_eq!(stable_order(1), vec![0]);
    }

    #[test]
    fn splats_grow_with_the_square_root_of_the_thinning_and_at_most_thrice() {
        assert_eq!(splat_growth(100, 100), 1.0);
        assert_eq!(splat_growth(100, 0), 1.0);
        assert!((splat_growth(400, 100) - 2.0).abs() < 1e-6);
        assert_eq!(splat_growth(1_000_000, 10), MAX_SPLAT_GROWTH);
    }

    #[test]
    fn edl_shading_follows_the_formula() {
        let flat = [Some(3.0f32); 8];
        assert_eq!(edl_shade(1.0, Some(3.0), &flat), 1.0, "a flat patch");
        assert_eq!(edl_shade(0.0, Some(5.0), &flat), 1.0, "off");
        assert_eq!(edl_shade(0.0, None, &flat), 1.0, "off");
        // Nearer neighbours darken, farther ones do not.
        let mut n = [Some(3.0f32); 8];
        n[0] = Some(2.99);
        n[1] = Some(3.5);
        let s = edl_shade(1.0, Some(3.0), &n);
        assert!((s - (-300.0f32 * 0.01 / 8.0).exp()).abs() < 1e-4, "{s}");
        assert!(edl_shade(2.0, Some(3.0), &n) < s, "stronger is darker");
        // A slope (log2 distance linear across the pixel) is not darkened; a crease is.
        let slope: [Option<f32>; 8] = std::array::from_fn(|i| {
            Some(3.0 + 0.01 * (i as f32 * std::f32::consts::FRAC_PI_4).cos())
        });
        assert!((edl_shade(1.0, Some(3.0), &slope) - 1.0).abs() < 1e-5);
        let crease: [Option<f32>; 8] =
            std::array::from_fn(|i| slope[i].map(|v| 2.0 * 3.0 - v - 0.01));
        assert!(edl_shade(1.0, Some(3.0), &crease) < 0.5);
        // A background neighbour adds nothing to a point pixel.
        n[2] = None;
        assert!((edl_shade(1.0, Some(3.0), &n) - s).abs() < 1e-6);
        // A background pixel is darkened by its point neighbours: the outline.
        let mut b = [None; 8];
        assert_eq!(edl_shade(1.0, None, &b), 1.0, "plain background");
        b[0] = Some(1.0);
        b[1] = Some(9.0);
        let rim = edl_shade(1.0, None, &b);
        assert!((rim - (-2.0 * EDL_OUTLINE).exp()).abs() < 1e-6, "{rim}");
        // Scale-free: the same ratio of distances in mm and in m shades the same.
        let (mm, m) = (4000.0f32, 4.0f32);
        let mut a = [Some(mm.log2()); 8];
        let mut c = [Some(m.log2()); 8];
        a[4] = Some((mm * 0.99).log2());
        c[4] = Some((m * 0.99).log2());
        let (sa, sc) = (
            edl_shade(1.0, Some(mm.log2()), &a),
            edl_shade(1.0, Some(m.log2()), &c),
        );
        assert!((sa - sc).abs() < 1e-3, "{sa} {sc}");
    }

    #[test]
    fn normals_encode_to_snorm8() {
        assert_eq!(encode_normal([0.0, 0.0, 2.0]), [128, 128, 255]);
        assert_eq!(encode_normal([0.0, -1.0, 0.0]), [128, 0, 128]);
        assert_eq!(encode_normal([0.0; 3]), [128; 3]);
        assert_eq!(encode_normal([f64::NAN, 0.0, 0.0]), [128; 3]);
        // What the shader decodes (b / 255 * 2 - 1): within 1/255 of the normal, and "none" is
        // short enough (< 0.5) to switch shading off.
        let decode = |b: u8| b as f64 / 255.0 * 2.0 - 1.0;
        assert!((decode(encode_normal([0.6, 0.8, 0.0])[1]) - 0.8).abs() < 1.0 / 255.0);
        assert!(decode(128).abs() < 0.01);
    }
}
