//! Offscreen rendering: a device of its own, a texture as the target, the pixels read back.
//!
//! The adapter is chosen the way wgpu's own tools do: the backends come from `WGPU_BACKEND`
//! (e.g. `vulkan`, `gl`; all by default), `WGPU_ADAPTER_NAME` picks an adapter by a substring of
//! its name, `WGPU_POWER_PREF` (`low`/`high`) the power preference. The device asks for the WebGL2
//! limits (`Limits::downlevel_webgl2_defaults()`) with the adapter's own texture size, and no
//! optional features, so a scene that renders here renders in a browser.
//!
//! Readback: the colour texture is copied into a buffer whose rows are padded to 256 bytes
//! (`COPY_BYTES_PER_ROW_ALIGNMENT`), the buffer is mapped, and the padding is dropped row by row.
//! Targets and the readback buffer are kept between frames of the same size.

use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll, Waker};

pub use wgpu::Backends;

use super::error::RenderError;
use super::renderer::{FrameInfo, Renderer};
use super::scene::Scene;

/// The colour format of offscreen images: 8-bit RGBA holding sRGB values as they are (the colour
/// map's bytes go into the PNG unchanged; no linear-space conversion anywhere).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// How the offscreen renderer draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OffscreenOptions {
    /// Samples per pixel of the overlay: 1 (aliased) or 4 (antialiased arrows, discs and lines).
    /// The points are drawn with one sample either way (see [`super::renderer`]).
    pub sample_count: u32,
    /// The backends to look at; `None`: `WGPU_BACKEND`, else all.
    pub backends: Option<Backends>,
}

impl Default for OffscreenOptions {
    fn default() -> Self {
        Self {
            sample_count: 4,
            backends: None,
        }
    }
}

struct Targets {
    width: u32,
    height: u32,
    colour: wgpu::Texture,
    readback: wgpu::Buffer,
    padded_row: u32,
}

/// A renderer with its own device that turns scenes into RGBA8 images.
pub struct OffscreenRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    renderer: Renderer,
    targets: Option<Targets>,
    max_dimension: u32,
}

fn backend_names(backends: wgpu::Backends) -> String {
    let mut names = Vec::new();
    for (flag, name) in [
        (wgpu::Backends::VULKAN, "vulkan"),
        (wgpu::Backends::METAL, "metal"),
        (wgpu::Backends::DX12, "dx12"),
        (wgpu::Backends::GL, "gl"),
        (wgpu::Backends::BROWSER_WEBGPU, "webgpu"),
    ] {
        if backends.contains(flag) {
            names.push(name);
        }
    }
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// Picks the adapter: `WGPU_ADAPTER_NAME` if set, else the default for `WGPU_POWER_PREF`.
async fn choose_adapter(
    instance: &wgpu::Instance,
    backends: wgpu::Backends,
) -> Result<wgpu::Adapter, RenderError> {
    if let Some(wanted) = std::env::var("WGPU_ADAPTER_NAME")
        .ok()
        .filter(|s| !s.is_empty())
    {
        let adapters = instance.enumerate_adapters(backends).await;
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        return adapters
            .into_iter()
            .find(|a| {
                a.get_info()
                    .name
                    .to_lowercase()
                    .contains(&wanted.to_lowercase())
            })
            .ok_or_else(|| RenderError::AdapterNotFound {
                wanted,
                available: if names.is_empty() {
                    "none".into()
                } else {
                    names.join(", ")
                },
            });
    }
    instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
            ..Default::default()
        })
        .await
        .map_err(|_| RenderError::NoAdapter {
            backends: backend_names(backends),
        })
}

/// Turns an error caught by an error scope into a [`RenderError`].
async fn check(scope: wgpu::ErrorScopeGuard, step: &'static str) -> Result<(), RenderError> {
    match scope.pop().await {
        None => Ok(()),
        Some(e) => Err(RenderError::Gpu {
            step,
            reason: e.to_string(),
        }),
    }
}

impl OffscreenRenderer {
    /// Finds an adapter (see the module docs for the environment variables), creates the device
    /// and the pipelines. This is the slow part (shader compilation); reuse the renderer.
    pub async fn new(options: OffscreenOptions) -> Result<Self, RenderError> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if let Some(b) = options.backends {
            descriptor.backends = b;
        }
        let backends = descriptor.backends;
        let instance = wgpu::Instance::new(descriptor);
        let adapter = choose_adapter(&instance, backends).await?;
        let info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("ergoscan offscreen"),
                required_features: wgpu::Features::empty(),
                required_limits: limits,
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::RequestDevice {
                adapter: info.name.clone(),
                reason: e.to_string(),
            })?;
        let sample_count = if options.sample_count >= 4 { 4 } else { 1 };
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let renderer = Renderer::new(&device, &queue, OFFSCREEN_FORMAT, sample_count);
        check(scope, "creating the pipelines").await?;
        let max_dimension = device.limits().max_texture_dimension_2d;
        Ok(Self {
            device,
            queue,
            info,
            renderer,
            targets: None,
            max_dimension,
        })
    }

    /// The adapter in use (name, backend, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The largest width or height this device can render.
    pub fn max_dimension(&self) -> u32 {
        self.max_dimension
    }

    /// The renderer inside (its device, pipelines and buffers).
    pub fn renderer(&mut self) -> &mut Renderer {
        &mut self.renderer
    }

    /// Renders `scene` at `width` × `height` and reads the pixels back (rows top to bottom).
    pub async fn render(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        self.upload(scene).await?;
        self.render_uploaded(scene, width, height)
            .await
            .map(|(image, _)| image)
    }

    /// Uploads the point layers of `scene` (validating it first).
    pub async fn upload(&mut self, scene: &Scene) -> Result<(), RenderError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let result = self.renderer.upload(scene);
        check(scope, "uploading the points").await?;
        check(oom, "uploading the points").await?;
        result
    }

    /// Renders the scene last uploaded with [`OffscreenRenderer::upload`] (camera, graph, legend and
    /// title are taken from `scene`), returning the pixels and the resolved frame (camera, layout).
    pub async fn render_uploaded(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<(image::RgbaImage, FrameInfo), RenderError> {
        if width == 0 || height == 0 || width > self.max_dimension || height > self.max_dimension {
            return Err(RenderError::ImageSize {
                width,
                height,
                max: self.max_dimension,
            });
        }
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let frame = self.renderer.prepare(scene, width, height);
        let frame = match frame {
            Ok(f) => f,
            Err(e) => {
                // Pop the scopes before returning (their errors, if any, come second).
                check(scope, "preparing the frame").await?;
                check(oom, "preparing the frame").await?;
                return Err(e);
            }
        };
        self.ensure_targets(width, height);
        let Some(t) = &self.targets else {
            return Err(RenderError::Gpu {
                step: "creating the targets",
                reason: "no targets".into(),
            });
        };
        let target_view = t.colour.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("ergoscan frame"),
            });
        self.renderer.encode(&mut encoder, &target_view, &frame);
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &t.colour,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &t.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(t.padded_row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        check(scope, "drawing the frame").await?;
        check(oom, "drawing the frame").await?;

        let slice = t.readback.slice(..);
        let mapped = MapFuture::default();
        let done = mapped.shared.clone();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            let mut s = done.lock().unwrap_or_else(|e| e.into_inner());
            s.result = Some(result.map_err(|e| e.to_string()));
            if let Some(w) = s.waker.take() {
                w.wake();
            }
        });
        // Native: blocks until the copy is done and the callback has run. Web: returns at once and
        // the browser completes the mapping while we wait on the future.
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        mapped.await.map_err(RenderError::Readback)?;
        let pixels = slice
            .get_mapped_range()
            .map(|data| unpad_rows(&data, width, height, t.padded_row))
            .map_err(|e| RenderError::Readback(e.to_string()));
        t.readback.unmap();
        let pixels = pixels?;
        let image = image::RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| RenderError::Readback("pixel buffer has the wrong length".into()))?;
        Ok((image, frame))
    }

    fn ensure_targets(&mut self, width: u32, height: u32) {
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height)
        {
            return;
        }
        let colour = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("ergoscan image"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let padded_row = padded_bytes_per_row(width);
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ergoscan readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        self.targets = Some(Targets {
            width,
            height,
            colour,
            readback,
            padded_row,
        });
    }
}

/// Bytes per row of an RGBA8 image of `width` pixels, padded to wgpu's 256-byte copy alignment.
pub fn padded_bytes_per_row(width: u32) -> u32 {
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    (width * 4).div_ceil(align) * align
}

/// Drops the padding at the end of each row: `height` rows of `padded_row` bytes -> tight RGBA8.
pub fn unpad_rows(data: &[u8], width: u32, height: u32, padded_row: u32) -> Vec<u8> {
    let row = width as usize * 4;
    let mut out = Vec::with_capacity(row * height as usize);
    for r in 0..height as usize {
        let start = r * padded_row as usize;
        out.extend_from_slice(&data[start..start + row]);
    }
    out
}

#[derive(Default)]
struct MapState {
    result: Option<Result<(), String>>,
    waker: Option<Waker>,
}

/// Resolves when the buffer mapping callback has run (a one-shot channel without a dependency).
#[derive(Default)]
struct MapFuture {
    shared: Arc<Mutex<MapState>>,
}

impl Future for MapFuture {
    type Output = Result<(), String>;
    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let mut s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        match s.result.take() {
            Some(r) => Poll::Ready(r),
            None => {
                s.waker = Some(cx.waker().clone());
                Poll::Pending
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_padded_to_256_bytes() {
        assert_eq!(padded_bytes_per_row(64), 256);
        assert_eq!(padded_bytes_per_row(65), 512);
        assert_eq!(padded_bytes_per_row(480), 1920 + 128);
        assert_eq!(padded_bytes_per_row(1920), 7680);
        assert_eq!(padded_bytes_per_row(1), 256);
    }

    #[test]
    fn unpadding_keeps_each_row_and_drops_the_rest() {
        // 3 pixels wide (12 bytes), rows padded to 16 bytes.
        let mut data = Vec::new();
        for r in 0..2u8 {
            data.extend((0..12).map(|i| r * 100 + i));
            data.extend([255; 4]);
        }
        let out = unpad_rows(&data, 3, 2, 16);
        assert_eq!(out.len(), 24);
        assert_eq!(&out[..12], &(0..12).collect::<Vec<u8>>()[..]);
        assert_eq!(out[12], 100);
        assert!(!out.contains(&255));
    }

    #[test]
    fn backend_names_are_listed() {
        assert_eq!(
            backend_names(wgpu::Backends::VULKAN | wgpu::Backends::GL),
            "vulkan, gl"
        );
        assert_eq!(backend_names(wgpu::Backends::empty()), "none");
    }
}
