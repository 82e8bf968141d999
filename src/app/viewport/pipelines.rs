//! The render pipelines of the 3D viewport and the shader interface types they share with
//! `viewport.wgsl`: opaque voxels, translucent ghost voxels, lines (all into the view's own
//! colour + depth target) and the blit of that target into egui's pass.

use std::future::Future;
use std::task::{Context, Poll, Waker};

use super::faces::GpuVoxel;

/// The scene target holds gamma-encoded colours, as egui's own textures do, so the blit can
/// copy them into egui's (non-sRGB) framebuffer unchanged.
pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Supported everywhere with render-attachment use; 32-bit float keeps far grid lines from
/// z-fighting at the few-metre distances of a capture volume.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// `viewport.wgsl`'s `SceneUniform`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SceneUniform {
    pub clip_from_world: [f32; 16],
    pub eye_cm: [f32; 4],
    pub origin_cm: [f32; 4],
}

/// `viewport.wgsl`'s `BlitUniform`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BlitUniform {
    pub origin_px: [f32; 4],
}

/// The vertex layout of `viewport.wgsl`'s `vs_line` (two per line).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LineVertex {
    pub position_cm: [f32; 3],
    pub rgba: u32,
}

/// The pipelines and bind group layouts, built once per wgpu device.
pub struct Pipelines {
    pub scene_layout: wgpu::BindGroupLayout,
    pub blit_layout: wgpu::BindGroupLayout,
    pub opaque: wgpu::RenderPipeline,
    pub ghost: wgpu::RenderPipeline,
    pub lines: wgpu::RenderPipeline,
    pub blit: wgpu::RenderPipeline,
}

impl Pipelines {
    /// Builds the pipelines; a validation error (an adapter that lacks something) is returned
    /// instead of reaching wgpu's uncaptured-error handler, which panics.
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Result<Self, String> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("viewport.wgsl").into()),
        });
        let scene_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport scene"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX)],
        });
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                uniform_entry(2, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let scene_pipeline_layout = pipeline_layout(device, &scene_layout);
        let kit = PipelineKit {
            device,
            module: &module,
            layout: &scene_pipeline_layout,
        };
        let voxel_attributes = wgpu::vertex_attr_array![0 => Uint32x3, 1 => Uint32, 2 => Uint32];
        let voxel_buffer = wgpu::VertexBufferLayout {
            array_stride: size_of::<GpuVoxel>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &voxel_attributes,
        };
        let line_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32];
        let line_buffer = wgpu::VertexBufferLayout {
            array_stride: size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attributes,
        };
        let opaque = kit.scene_pipeline("vs_voxel", &voxel_buffer, Pass::Opaque);
        let ghost = kit.scene_pipeline("vs_voxel", &voxel_buffer, Pass::Ghost);
        let lines = kit.scene_pipeline("vs_line", &line_buffer, Pass::Lines);
        let blit_pipeline_layout = pipeline_layout(device, &blit_layout);
        let blit = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport blit"),
            layout: Some(&blit_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_blit"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(if target_format.is_srgb() {
                    "fs_blit_linear"
                } else {
                    "fs_blit"
                }),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(target_format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(error) = ready(scope.pop()).flatten() {
            return Err(format!("cannot build the 3D view's pipelines: {error}"));
        }
        Ok(Self {
            scene_layout,
            blit_layout,
            opaque,
            ghost,
            lines,
            blit,
        })
    }
}

/// Which of the three scene pipelines to build.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    Opaque,
    Lines,
    Ghost,
}

struct PipelineKit<'a> {
    device: &'a wgpu::Device,
    module: &'a wgpu::ShaderModule,
    layout: &'a wgpu::PipelineLayout,
}

impl PipelineKit<'_> {
    fn scene_pipeline(
        &self,
        vertex_entry: &str,
        buffer: &wgpu::VertexBufferLayout<'_>,
        pass: Pass,
    ) -> wgpu::RenderPipeline {
        let (topology, blend, depth_write) = match pass {
            Pass::Opaque => (wgpu::PrimitiveTopology::TriangleList, None, true),
            Pass::Lines => (
                wgpu::PrimitiveTopology::LineList,
                Some(wgpu::BlendState::ALPHA_BLENDING),
                true,
            ),
            Pass::Ghost => (
                wgpu::PrimitiveTopology::TriangleList,
                Some(wgpu::BlendState::ALPHA_BLENDING),
                false,
            ),
        };
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(vertex_entry),
                layout: Some(self.layout),
                vertex: wgpu::VertexState {
                    module: self.module,
                    entry_point: Some(vertex_entry),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    buffers: &[Some(buffer.clone())],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    // Only eye-facing faces are emitted (see `vs_voxel`): nothing to cull.
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    // LessEqual: a line along a voxel edge wins over the face it lies on.
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: wgpu::StencilState::default(),
                    bias: wgpu::DepthBiasState::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: self.module,
                    entry_point: Some("fs_colour"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOUR_FORMAT,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }
}

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn pipeline_layout(device: &wgpu::Device, layout: &wgpu::BindGroupLayout) -> wgpu::PipelineLayout {
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    })
}

/// The value of a future that is already complete (native wgpu resolves error scopes at
/// once); None if it is still pending.
fn ready<T>(future: impl Future<Output = T>) -> Option<T> {
    let mut future = std::pin::pin!(future);
    match future
        .as_mut()
        .poll(&mut Context::from_waker(Waker::noop()))
    {
        Poll::Ready(value) => Some(value),
        Poll::Pending => None,
    }
}
