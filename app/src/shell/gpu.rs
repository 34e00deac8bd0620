//! The GPU side of the app: the device, the window's surface, the scene renderer drawing the 3-D
//! view into a texture of its own (the format and pipeline of `ergoscan render`), that texture
//! copied onto the surface, egui's renderer painting the panels around it, and screenshots read
//! back from a texture.

use ergoscan_core::render::offscreen::{OFFSCREEN_FORMAT, padded_bytes_per_row, unpad_rows};
use ergoscan_core::render::{FrameInfo, Renderer, Scene, ViewBlit};

use crate::error::AppError;

/// Samples per pixel of the overlay pass: the same as `ergoscan render`'s default.
pub const VIEW_SAMPLES: u32 = 4;

/// The 3-D view's texture.
struct ViewTarget {
    _texture: wgpu::Texture,
    view: wgpu::TextureView,
    size: [u32; 2],
}

/// A pending read of a texture back to memory.
struct Readback {
    /// The pixels are B, G, R, A (a window surface's format) and must be swapped.
    bgra: bool,
    buffer: wgpu::Buffer,
    size: [u32; 2],
    padded_row: u32,
    ready: std::sync::Arc<std::sync::Mutex<Option<Result<(), String>>>>,
}

/// Everything on the GPU.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub surface: wgpu::Surface<'static>,
    pub config: wgpu::SurfaceConfiguration,
    pub adapter: wgpu::AdapterInfo,
    pub scene: Renderer,
    pub egui: egui_wgpu::Renderer,
    /// Copies the view's texture onto the surface (egui's image shader is far slower; see there).
    blit: ViewBlit,
    target: Option<ViewTarget>,
    shot_target: Option<(wgpu::Texture, [u32; 2])>,
    readback: Option<Readback>,
    max_dimension: u32,
}

/// The first format of the surface that is not sRGB (the scene's bytes are sRGB values already;
/// an sRGB surface would encode them twice), else the first.
pub fn surface_format(caps: &wgpu::SurfaceCapabilities) -> Option<wgpu::TextureFormat> {
    caps.formats
        .iter()
        .copied()
        .find(|f| !f.is_srgb())
        .or_else(|| caps.formats.first().copied())
}

impl Gpu {
    /// Sets up the device for `surface` (async: on the web adapter and device come later).
    pub async fn new(
        instance: &wgpu::Instance,
        surface: wgpu::Surface<'static>,
        size: [u32; 2],
        vsync: bool,
    ) -> Result<Self, AppError> {
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
                compatible_surface: Some(&surface),
                ..Default::default()
            })
            .await
            .map_err(|e| {
                AppError::Gpu(format!(
                    "no graphics adapter for the window ({e}); on Linux install mesa-vulkan-drivers, or try WGPU_BACKEND=gl"
                ))
            })?;
        let info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("ergoscan view"),
                required_features: wgpu::Features::empty(),
                required_limits: limits,
                ..Default::default()
            })
            .await
            .map_err(|e| AppError::Gpu(format!("{}: cannot create a device: {e}", info.name)))?;
        let caps = surface.get_capabilities(&adapter);
        let format = surface_format(&caps).ok_or_else(|| {
            AppError::Gpu(format!("{}: the window has no surface format", info.name))
        })?;
        let present_mode = if vsync {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        };
        let max_dimension = device.limits().max_texture_dimension_2d;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size[0].clamp(1, max_dimension),
            height: size[1].clamp(1, max_dimension),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&device, &config);
        let scene = Renderer::new(&device, &queue, OFFSCREEN_FORMAT, VIEW_SAMPLES);
        let blit = ViewBlit::new(&device, format);
        let egui = egui_wgpu::Renderer::new(
            &device,
            format,
            egui_wgpu::RendererOptions {
                msaa_samples: 1,
                depth_stencil_format: None,
                dithering: false,
                predictable_texture_filtering: false,
            },
        );
        Ok(Self {
            device,
            queue,
            surface,
            config,
            adapter: info,
            scene,
            egui,
            blit,
            target: None,
            shot_target: None,
            readback: None,
            max_dimension,
        })
    }

    /// The backend's name, as the status line shows it.
    pub fn backend(&self) -> &'static str {
        match self.adapter.backend {
            wgpu::Backend::Vulkan => "Vulkan",
            wgpu::Backend::Metal => "Metal",
            wgpu::Backend::Dx12 => "DX12",
            wgpu::Backend::Gl => {
                if cfg!(target_arch = "wasm32") {
                    "WebGL2"
                } else {
                    "GL"
                }
            }
            wgpu::Backend::BrowserWebGpu => "WebGPU",
            _ => "other",
        }
    }

    /// Reconfigures the surface for a new window size (physical pixels).
    pub fn resize(&mut self, size: [u32; 2]) {
        let w = size[0].clamp(1, self.max_dimension);
        let h = size[1].clamp(1, self.max_dimension);
        if (w, h) != (self.config.width, self.config.height) {
            self.config.width = w;
            self.config.height = h;
            self.surface.configure(&self.device, &self.config);
        }
    }

    fn texture(&self, size: [u32; 2], copy: bool) -> wgpu::Texture {
        let mut usage =
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        if copy {
            usage |= wgpu::TextureUsages::COPY_SRC;
        }
        self.target_texture("ergoscan view", size, OFFSCREEN_FORMAT, usage)
    }

    /// A single-sampled 2-D texture to draw into.
    fn target_texture(
        &self,
        label: &'static str,
        size: [u32; 2],
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> wgpu::Texture {
        self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    }

    /// Makes the 3-D view's texture `size` (physical pixels) if it is not already.
    pub fn view_texture(&mut self, size: [u32; 2]) {
        let size = [
            size[0].clamp(1, self.max_dimension),
            size[1].clamp(1, self.max_dimension),
        ];
        if self.target.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let texture = self.texture(size, false);
        let view = texture.create_view(&Default::default());
        self.blit.set_source(&self.device, &view);
        self.target = Some(ViewTarget {
            _texture: texture,
            view,
            size,
        });
    }

    /// Draws `scene` into the view texture (`upload`: its points changed since the last frame).
    pub fn draw_view(&mut self, scene: &Scene, upload: bool) -> Result<FrameInfo, AppError> {
        let Some(t) = &self.target else {
            return Err(AppError::Gpu("no view texture".into()));
        };
        let (size, view) = (t.size, t.view.clone());
        if upload {
            self.scene
                .upload(scene)
                .map_err(|e| AppError::Gpu(e.to_string()))?;
        }
        let (encoder, info) = self.encode_scene(scene, &view, size, "ergoscan view")?;
        self.queue.submit([encoder.finish()]);
        Ok(info)
    }

    /// Lays out `scene` for `size` and records its passes into a new encoder drawing into `view`.
    fn encode_scene(
        &mut self,
        scene: &Scene,
        view: &wgpu::TextureView,
        size: [u32; 2],
        label: &'static str,
    ) -> Result<(wgpu::CommandEncoder, FrameInfo), AppError> {
        let info = self
            .scene
            .prepare(scene, size[0], size[1])
            .map_err(|e| AppError::Gpu(e.to_string()))?;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        self.scene.encode(&mut encoder, view, &info);
        Ok((encoder, info))
    }

    /// Renders `scene` at `size` into a texture of its own and starts reading it back; the pixels
    /// come from [`Gpu::take_screenshot`] once the GPU is done. The scene must be uploaded already.
    pub fn start_screenshot(&mut self, scene: &Scene, size: [u32; 2]) -> Result<(), AppError> {
        let size = [
            size[0].clamp(1, self.max_dimension),
            size[1].clamp(1, self.max_dimension),
        ];
        let fits = self.shot_target.as_ref().is_some_and(|(_, s)| *s == size);
        if !fits {
            self.shot_target = Some((self.texture(size, true), size));
        }
        let Some((texture, _)) = &self.shot_target else {
            return Err(AppError::Gpu("no screenshot texture".into()));
        };
        let texture = texture.clone();
        let view = texture.create_view(&Default::default());
        let (encoder, _) = self.encode_scene(scene, &view, size, "ergoscan screenshot")?;
        self.read_back(encoder, &texture, size, false);
        Ok(())
    }

    /// Copies `texture` into a buffer after `encoder`'s work, submits, and starts mapping it.
    fn read_back(
        &mut self,
        mut encoder: wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        size: [u32; 2],
        bgra: bool,
    ) {
        let padded_row = padded_bytes_per_row(size[0]);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ergoscan screenshot"),
            size: padded_row as u64 * size[1] as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(size[1]),
                },
            },
            wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        let ready = std::sync::Arc::new(std::sync::Mutex::new(None));
        let flag = ready.clone();
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            if let Ok(mut g) = flag.lock() {
                *g = Some(r.map_err(|e| e.to_string()));
            }
        });
        self.readback = Some(Readback {
            bgra,
            buffer,
            size,
            padded_row,
            ready,
        });
    }

    /// Whether a screenshot is being read back.
    pub fn screenshot_pending(&self) -> bool {
        self.readback.is_some()
    }

    /// The screenshot's pixels once read back (`wait`: block until then; native only).
    pub fn take_screenshot(&mut self, wait: bool) -> Option<Result<image::RgbaImage, AppError>> {
        let r = self.readback.as_ref()?;
        let _ = self.device.poll(if wait {
            wgpu::PollType::wait_indefinitely()
        } else {
            wgpu::PollType::Poll
        });
        let state = r.ready.lock().ok()?.clone()?;
        let r = self.readback.take()?;
        Some(match state {
            Err(e) => Err(AppError::Gpu(format!("reading the screenshot back: {e}"))),
            Ok(()) => {
                let data = match r.buffer.slice(..).get_mapped_range() {
                    Ok(view) => view.to_vec(),
                    Err(e) => return Some(Err(AppError::Gpu(format!("screenshot: {e}")))),
                };
                r.buffer.unmap();
                let mut pixels = unpad_rows(&data, r.size[0], r.size[1], r.padded_row);
                if r.bgra {
                    for p in pixels.chunks_exact_mut(4) {
                        p.swap(0, 2);
                    }
                }
                image::RgbaImage::from_raw(r.size[0], r.size[1], pixels)
                    .ok_or_else(|| AppError::Gpu("screenshot: wrong pixel count".into()))
            }
        })
    }

    /// Clears `view`, copies the 3-D view into `view_rect` (physical pixels) and paints egui over.
    fn window_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        primitives: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
        clear: [f32; 3],
        view_rect: Option<[f32; 4]>,
    ) {
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("ergoscan egui"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: clear[0] as f64,
                        g: clear[1] as f64,
                        b: clear[2] as f64,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let mut pass = pass.forget_lifetime();
        if let (Some(rect), Some(_)) = (view_rect, &self.target) {
            self.blit.draw(&mut pass, rect, screen.size_in_pixels);
        }
        self.egui.render(&mut pass, primitives, screen);
    }

    fn apply_textures<'a, D>(&mut self, set: impl IntoIterator<Item = (&'a egui::TextureId, &'a D)>)
    where
        D: std::ops::Deref<Target = [egui::epaint::ImageDelta]> + 'a,
    {
        for (id, deltas) in set {
            for delta in deltas.iter() {
                self.egui
                    .update_texture(&self.device, &self.queue, *id, delta);
            }
        }
    }

    /// Paints the 3-D view into `view_rect` (physical pixels) and egui's output (the panels) around
    /// it onto the window, and presents it.
    /// Returns false when no frame could be had (skip it; the surface is reconfigured).
    pub fn paint(
        &mut self,
        primitives: &[egui::ClippedPrimitive],
        mut textures: egui::TexturesDelta,
        pixels_per_point: f32,
        clear: [f32; 3],
        view_rect: Option<[f32; 4]>,
        capture: bool,
    ) -> bool {
        // Every delta is applied on every path (egui panics on dropping unapplied ones).
        let set = std::mem::take(&mut textures.set);
        let free = std::mem::take(&mut textures.free);
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                self.apply_textures(&set);
                for id in &free {
                    self.egui.free_texture(id);
                }
                return false;
            }
            _ => {
                self.apply_textures(&set);
                for id in &free {
                    self.egui.free_texture(id);
                }
                return false;
            }
        };
        self.apply_textures(&set);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.config.width, self.config.height],
            pixels_per_point,
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("ergoscan egui"),
            });
        let extra =
            self.egui
                .update_buffers(&self.device, &self.queue, &mut encoder, primitives, &screen);
        let view = frame.texture.create_view(&Default::default());
        self.window_pass(&mut encoder, &view, primitives, &screen, clear, view_rect);
        self.queue
            .submit(extra.into_iter().chain(std::iter::once(encoder.finish())));
        self.queue.present(frame);
        if capture {
            // The whole window, panels included: egui painted again into a texture read back.
            let size = [self.config.width, self.config.height];
            let texture = self.target_texture(
                "ergoscan window capture",
                size,
                self.config.format,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let view = texture.create_view(&Default::default());
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("ergoscan window capture"),
                });
            self.window_pass(&mut encoder, &view, primitives, &screen, clear, view_rect);
            let bgra = matches!(
                self.config.format,
                wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
            );
            self.read_back(encoder, &texture, size, bgra);
        }
        for id in &free {
            self.egui.free_texture(id);
        }
        true
    }
}
