//! GPU side of the 3D viewport: each view's render target and scene buffers, and the
//! `egui_wgpu` paint callback (the pipelines are in `pipelines.rs`).
//!
//! egui's render pass may have no depth attachment (kittest's has none, eframe's only with
//! `NativeOptions::depth_buffer`), so [`ViewCallback::prepare`] renders the scene into the
//! view's own colour + depth target and [`ViewCallback::paint`] copies that target into
//! egui's pass with a depth-less pipeline in egui's `target_format`.
//!
//! The [`Renderer`] lives in `callback_resources`, shared by every [`super::Viewport`]; each
//! viewport has a [`View`] there under its id. A view re-uploads its voxel and line buffers
//! only when the scene's `generation` changes.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Mat4, Vec3};

use super::Scene;
use super::faces::{self, GpuVoxel};
use super::pipelines::{
    BlitUniform, COLOUR_FORMAT, DEPTH_FORMAT, LineVertex, Pipelines, SceneUniform,
};

/// Dark grey (gamma-encoded): light voxels, lines and labels all read against it.
const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.11,
    g: 0.11,
    b: 0.12,
    a: 1.0,
};
/// The three faces of a voxel that can look towards the eye, two triangles each.
const VERTICES_PER_VOXEL: u32 = 18;
/// Vertex buffers start at this size and double, so a growing scene reallocates rarely.
const MIN_BUFFER_BYTES: u64 = 64 * 1024;

/// Pipelines shared by all viewports, plus each viewport's [`View`].
pub struct Renderer {
    pipelines: Pipelines,
    views: HashMap<u64, View>,
}

/// Puts the [`Renderer`] into the render state's callback resources (once).
pub fn install(render_state: &egui_wgpu::RenderState) -> Result<(), String> {
    let mut egui_renderer = render_state.renderer.write();
    if egui_renderer.callback_resources.get::<Renderer>().is_none() {
        let pipelines = Pipelines::new(&render_state.device, render_state.target_format)?;
        egui_renderer.callback_resources.insert(Renderer {
            pipelines,
            views: HashMap::new(),
        });
    }
    Ok(())
}

/// Frees the GPU resources of view `id` (a dropped viewport).
pub fn forget_view(render_state: &egui_wgpu::RenderState, id: u64) {
    let mut egui_renderer = render_state.renderer.write();
    if let Some(renderer) = egui_renderer.callback_resources.get_mut::<Renderer>() {
        renderer.views.remove(&id);
    }
}

impl Renderer {
    /// Renders `frame` into its view's target (recorded into `encoder`).
    fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &ViewCallback,
        pixels_per_point: f32,
    ) {
        let max_side = device.limits().max_texture_dimension_2d;
        let (origin_px, size_px) = target_rect_px(frame.rect, pixels_per_point, max_side);
        let view = self
            .views
            .entry(frame.view_id)
            .or_insert_with(|| View::new(device, &self.pipelines.scene_layout));
        if view.target.as_ref().is_none_or(|t| t.size_px != size_px) {
            view.target = Some(Target::new(
                device,
                &self.pipelines.blit_layout,
                view,
                size_px,
            ));
        }
        view.upload_scene(device, queue, &frame.scene);

        let uniform = SceneUniform {
            clip_from_world: frame.clip_from_world.to_cols_array(),
            eye_cm: frame.eye_cm.extend(1.0).to_array(),
            origin_cm: [
                frame.scene.origin_cm[0],
                frame.scene.origin_cm[1],
                frame.scene.origin_cm[2],
                frame.scene.voxel_cm,
            ],
        };
        queue.write_buffer(&view.scene_uniform, 0, bytemuck::bytes_of(&uniform));
        let blit = BlitUniform {
            origin_px: [origin_px[0], origin_px[1], 0.0, 0.0],
        };
        queue.write_buffer(&view.blit_uniform, 0, bytemuck::bytes_of(&blit));

        let Some(target) = &view.target else {
            return;
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewport scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.colour_view,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(BACKGROUND),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_bind_group(0, &view.scene_bind, &[]);
        let opaque = view.opaque_count;
        let voxels = view.voxel_count;
        if let Some(buffer) = view.voxels.buffer.as_ref().filter(|_| voxels > 0) {
            pass.set_vertex_buffer(0, buffer.slice(..));
            if opaque > 0 {
                pass.set_pipeline(&self.pipelines.opaque);
                pass.draw(0..VERTICES_PER_VOXEL, 0..opaque);
            }
        }
        if let Some(buffer) = view
            .lines
            .buffer
            .as_ref()
            .filter(|_| view.line_vertices > 0)
        {
            pass.set_pipeline(&self.pipelines.lines);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..view.line_vertices, 0..1);
        }
        // Ghosts last, without depth writes, so opaque voxels and lines show through them.
        if let Some(buffer) = view.voxels.buffer.as_ref().filter(|_| voxels > opaque) {
            pass.set_pipeline(&self.pipelines.ghost);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..VERTICES_PER_VOXEL, opaque..voxels);
        }
    }
}

/// The target's top-left corner and size in physical px, rounded as egui rounds the
/// callback's viewport so the blit maps texels 1:1.
fn target_rect_px(rect: egui::Rect, pixels_per_point: f32, max_side: u32) -> ([f32; 2], [u32; 2]) {
    let min = (rect.min.to_vec2() * pixels_per_point).round();
    let max = (rect.max.to_vec2() * pixels_per_point).round();
    let side = |length: f32| {
        // Saturating float-to-int cast: negative or NaN lengths become 0, then 1.
        #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let px = length as u32;
        px.clamp(1, max_side.max(1))
    };
    ([min.x, min.y], [side(max.x - min.x), side(max.y - min.y)])
}

/// Everything one viewport keeps on the GPU.
struct View {
    scene_uniform: wgpu::Buffer,
    scene_bind: wgpu::BindGroup,
    blit_uniform: wgpu::Buffer,
    target: Option<Target>,
    voxels: GrowBuffer,
    lines: GrowBuffer,
    /// `(generation, voxel count, line count)` of the uploaded scene.
    uploaded: Option<(u64, usize, usize)>,
    opaque_count: u32,
    voxel_count: u32,
    line_vertices: u32,
}

impl View {
    fn new(device: &wgpu::Device, scene_layout: &wgpu::BindGroupLayout) -> Self {
        let scene_uniform = uniform_buffer::<SceneUniform>(device, "viewport scene uniform");
        let scene_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport scene"),
            layout: scene_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: scene_uniform.as_entire_binding(),
            }],
        });
        Self {
            scene_uniform,
            scene_bind,
            blit_uniform: uniform_buffer::<BlitUniform>(device, "viewport blit uniform"),
            target: None,
            voxels: GrowBuffer::new("viewport voxels"),
            lines: GrowBuffer::new("viewport lines"),
            uploaded: None,
            opaque_count: 0,
            voxel_count: 0,
            line_vertices: 0,
        }
    }

    /// Uploads the scene's visible voxels and its lines if the scene changed.
    fn upload_scene(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, scene: &Scene) {
        let key = (scene.generation, scene.voxels.len(), scene.lines.len());
        if self.uploaded == Some(key) {
            return;
        }
        self.uploaded = Some(key);
        let max_bytes = device.limits().max_buffer_size;

        let (mut voxels, opaque) = faces::visible_voxels(&scene.voxels);
        voxels.truncate(max_items::<GpuVoxel>(max_bytes));
        self.voxels
            .write(device, queue, bytemuck::cast_slice(&voxels));
        self.voxel_count = u32::try_from(voxels.len()).unwrap_or(u32::MAX);
        self.opaque_count = u32::try_from(opaque.min(voxels.len())).unwrap_or(u32::MAX);

        let mut vertices: Vec<LineVertex> = scene
            .lines
            .iter()
            .flat_map(|line| {
                [line.a_cm, line.b_cm].map(|position_cm| LineVertex {
                    position_cm,
                    rgba: line.rgba,
                })
            })
            .collect();
        // Whole lines only: an odd count would join the last line's end to nothing.
        vertices.truncate(max_items::<LineVertex>(max_bytes) & !1);
        self.lines
            .write(device, queue, bytemuck::cast_slice(&vertices));
        self.line_vertices = u32::try_from(vertices.len()).unwrap_or(u32::MAX);
    }
}

fn max_items<T>(max_bytes: u64) -> usize {
    usize::try_from(max_bytes / size_of::<T>() as u64).unwrap_or(usize::MAX)
}

/// A view's colour + depth target and the blit bind group that reads it.
struct Target {
    size_px: [u32; 2],
    colour_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    blit_bind: wgpu::BindGroup,
}

impl Target {
    fn new(
        device: &wgpu::Device,
        blit_layout: &wgpu::BindGroupLayout,
        view: &View,
        size_px: [u32; 2],
    ) -> Self {
        let texture = |label, format, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: size_px[0],
                        height: size_px[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let colour_view = texture(
            "viewport colour",
            COLOUR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth_view = texture(
            "viewport depth",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let blit_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport blit"),
            layout: blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&colour_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: view.blit_uniform.as_entire_binding(),
                },
            ],
        });
        Self {
            size_px,
            colour_view,
            depth_view,
            blit_bind,
        }
    }
}

/// A vertex buffer that is rewritten in place and reallocated (doubling) when too small.
struct GrowBuffer {
    label: &'static str,
    buffer: Option<wgpu::Buffer>,
}

impl GrowBuffer {
    fn new(label: &'static str) -> Self {
        Self {
            label,
            buffer: None,
        }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        let needed = bytes.len() as u64;
        if self.buffer.as_ref().is_none_or(|b| b.size() < needed) {
            let max = device.limits().max_buffer_size;
            let size = needed
                .max(MIN_BUFFER_BYTES)
                .checked_next_power_of_two()
                .map_or(max, |size| size.min(max));
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if let Some(buffer) = &self.buffer
            && !bytes.is_empty()
        {
            queue.write_buffer(buffer, 0, bytes);
        }
    }
}

/// The per-frame values of one viewport; the scene is shared, not copied.
pub struct ViewCallback {
    pub view_id: u64,
    pub scene: Arc<Scene>,
    pub clip_from_world: Mat4,
    pub eye_cm: Vec3,
    /// Where the view is on screen, points (the callback's rect).
    pub rect: egui::Rect,
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<Renderer>() {
            renderer.render(device, queue, encoder, self, screen.pixels_per_point);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(renderer) = resources.get::<Renderer>() else {
            return;
        };
        let Some(target) = renderer
            .views
            .get(&self.view_id)
            .and_then(|view| view.target.as_ref())
        else {
            return;
        };
        pass.set_pipeline(&renderer.pipelines.blit);
        pass.set_bind_group(0, &target.blit_bind, &[]);
        pass.draw(0..3, 0..1);
    }
}

fn uniform_buffer<T>(device: &wgpu::Device, label: &str) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size_of::<T>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}
