//! Copies a rendered view onto another target (the viewer's window surface), into the rectangle
//! its panels leave.
//!
//! egui could show the texture as an image, but its shader converts every pixel between sRGB and
//! linear (the view's bytes are sRGB already), and on a CPU rasteriser that conversion of a
//! 1280x720 image cost more than drawing the scene (measured: about 100 ms of a 130 ms frame on
//! lavapipe). This pass reads the texture and writes it unchanged, scaled with the nearest texel
//! when the view is drawn at reduced resolution while the camera moves.

use super::pipelines::image_entry;

/// WGSL: a triangle covering the viewport, sampling the view with texture coordinates 0..1.
pub const VIEW_WGSL: &str = include_str!("../../../shaders/view.wgsl");

/// The pipeline of the copy, for one surface format.
pub struct ViewBlit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    group: Option<wgpu::BindGroup>,
}

impl ViewBlit {
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("ergoscan view blit"),
            source: wgpu::ShaderSource::Wgsl(VIEW_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ergoscan view blit"),
            entries: &[image_entry(0)],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("ergoscan view blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("ergoscan view blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        Self {
            pipeline,
            layout,
            group: None,
        }
    }

    /// Samples `view` from now on (call when the view's texture is made anew).
    pub fn set_source(&mut self, device: &wgpu::Device, view: &wgpu::TextureView) {
        self.group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ergoscan view blit"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(view),
            }],
        }));
    }

    /// Draws the view into `rect` (x, y, width, height in the target's pixels, clipped to
    /// `target`'s size) of the pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, rect: [f32; 4], target: [u32; 2]) {
        let Some(group) = &self.group else { return };
        let Some([x, y, w, h]) = clip(rect, target) else {
            return;
        };
        pass.set_viewport(x, y, w, h, 0.0, 1.0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
        pass.set_viewport(0.0, 0.0, target[0] as f32, target[1] as f32, 0.0, 1.0);
    }
}

/// `rect` clipped to a target of `size` pixels (a viewport must lie inside it); `None` if empty.
pub fn clip(rect: [f32; 4], size: [u32; 2]) -> Option<[f32; 4]> {
    let [x, y, w, h] = rect;
    let (x0, y0) = (x.max(0.0), y.max(0.0));
    let x1 = (x + w).min(size[0] as f32);
    let y1 = (y + h).min(size[1] as f32);
    (x1 - x0 >= 1.0 && y1 - y0 >= 1.0).then_some([x0, y0, x1 - x0, y1 - y0])
}

#[cfg(test)]
mod tests {
    use super::clip;

    #[test]
    fn a_rect_inside_stays_and_one_across_the_edge_is_cut() {
        assert_eq!(
            clip([10.0, 20.0, 100.0, 50.0], [200, 100]),
            Some([10.0, 20.0, 100.0, 50.0])
        );
        assert_eq!(
            clip([-5.0, 60.0, 300.0, 100.0], [200, 100]),
            Some([0.0, 60.0, 200.0, 40.0])
        );
        assert_eq!(clip([250.0, 0.0, 10.0, 10.0], [200, 100]), None);
    }
}
