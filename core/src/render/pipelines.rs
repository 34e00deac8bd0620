//! The render pipelines [`super::renderer::Renderer`] draws with, and the uniform layouts, bind
//! groups and buffers they read: the points (instanced splats into the points image, with depth),
//! the overlay (2-D triangles, alpha-blended, multisampled when asked) and the blit (the points
//! image onto the target with eye-dome lighting).

use super::overlay::OverlayVertex;
use super::renderer::{
    BLIT_WGSL, DEPTH_FORMAT, OVERLAY_WGSL, POINTS_FORMAT, POINTS_WGSL, PointInstance,
};

/// A layout of one uniform buffer at binding 0, seen by the `visibility` stages.
pub(super) fn uniform_layout(
    device: &wgpu::Device,
    label: &str,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

/// A fragment-stage 2-D texture read with `textureLoad` (no sampler, no filtering).
pub(super) fn image_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// A bind group of `buffer` in a [`uniform_layout`].
pub(super) fn uniform_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    buffer: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    })
}

/// A uniform buffer of `size` bytes, written by the queue.
pub(super) fn uniform_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The points pass: one instance a point, depth-tested, into the single-sample points image.
pub(super) fn points_pipeline(
    device: &wgpu::Device,
    frame_layout: &wgpu::BindGroupLayout,
    layer_layout: &wgpu::BindGroupLayout,
) -> wgpu::RenderPipeline {
    let points_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("points.wgsl"),
        source: wgpu::ShaderSource::Wgsl(POINTS_WGSL.into()),
    });
    let points_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("ergoscan points"),
        bind_group_layouts: &[Some(frame_layout), Some(layer_layout)],
        immediate_size: 0,
    });
    let point_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("ergoscan points"),
        layout: Some(&points_layout),
        vertex: wgpu::VertexState {
            module: &points_module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<PointInstance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &point_attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &points_module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: POINTS_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The overlay: screen-space triangles, alpha-blended onto a target of `format`.
pub(super) fn overlay_pipeline(
    device: &wgpu::Device,
    screen_layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
    multisample: wgpu::MultisampleState,
) -> wgpu::RenderPipeline {
    let overlay_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("overlay.wgsl"),
        source: wgpu::ShaderSource::Wgsl(OVERLAY_WGSL.into()),
    });
    let overlay_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("ergoscan overlay"),
        bind_group_layouts: &[Some(screen_layout)],
        immediate_size: 0,
    });
    let overlay_attributes = wgpu::vertex_attr_array![0 => Float32x2, 1 => Unorm8x4];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("ergoscan overlay"),
        layout: Some(&overlay_layout),
        vertex: wgpu::VertexState {
            module: &overlay_module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<OverlayVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &overlay_attributes,
            })],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample,
        fragment: Some(wgpu::FragmentState {
            module: &overlay_module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The blit: the points image and its depth (for eye-dome lighting) onto a target of `format`,
/// with the layout of its bind group (the images and the EDL uniform).
pub(super) fn blit_pipeline(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    multisample: wgpu::MultisampleState,
) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let blit_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("blit.wgsl"),
        source: wgpu::ShaderSource::Wgsl(BLIT_WGSL.into()),
    });
    let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ergoscan points image"),
        entries: &[
            image_entry(0),
            // The depth buffer as an unfilterable float texture (see blit.wgsl for why).
            image_entry(1),
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            },
        ],
    });
    let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("ergoscan blit"),
        bind_group_layouts: &[Some(&blit_layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("ergoscan blit"),
        layout: Some(&blit_pipeline_layout),
        vertex: wgpu::VertexState {
            module: &blit_module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample,
        fragment: Some(wgpu::FragmentState {
            module: &blit_module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, blit_layout)
}
