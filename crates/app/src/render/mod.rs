//! Our own wgpu renderers, drawn inside egui panels through `egui_wgpu` paint callbacks.
//!
//! One renderer per primitive, its WGSL shader next to it in `shaders/`: the exact value-set
//! fill ([`valueset_fill`]) and the controller plane's region ([`region_fill`]). Pipelines are
//! created once ([`install`]) and kept in the renderer's `callback_resources`; every frame a
//! paint callback only uploads a small uniform block (and the region's mesh when it changed)
//! and issues one draw. Everything is WebGL2-compatible: uniforms and vertex buffers only, sample
//! count 1, no depth or stencil (egui's own pass).
//!
//! What the renderers share lives here: the pipeline into egui's pass with its one uniform
//! block ([`FillPipeline`]: the shader's `vs_main` and `fs_main`, egui's blending, the
//! target's colour encoding) and a view's uniform buffer bound to it ([`UniformBuffer`], one
//! per paint callback id). Each renderer adds its own data: the value sets' instances, the
//! region's mesh.

#[cfg(not(target_arch = "wasm32"))]
pub mod offscreen;
pub mod region_fill;
pub mod valueset_fill;

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};

/// Creates every pipeline of the app and stores it in `callback_resources`.
pub fn install(
    device: &wgpu::Device,
    target_format: wgpu::TextureFormat,
    callback_resources: &mut egui_wgpu::CallbackResources,
) {
    callback_resources.insert(valueset_fill::FillResources::new(device, target_format));
    callback_resources.insert(region_fill::RegionResources::new(device, target_format));
}

/// egui's blending, premultiplied colour: a paint callback draws into egui's render pass and
/// blends as egui does.
const PREMULTIPLIED_BLEND: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
};

/// A renderer's layouts: one uniform buffer of `size` bytes at binding 0, seen by both
/// stages, and the pipeline layout over it.
fn uniform_layouts(
    device: &wgpu::Device,
    label: &str,
    size: usize,
) -> (wgpu::BindGroupLayout, wgpu::PipelineLayout) {
    let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: std::num::NonZeroU64::new(size as u64),
            },
            count: None,
        }],
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(&bind_group_layout)],
        immediate_size: 0,
    });
    (bind_group_layout, layout)
}

/// A renderer's pipeline into egui's render pass: its shader's `vs_main` (with
/// `vertex_buffers`) and `fs_main`, egui's blending, one uniform block of a fixed size at
/// binding 0, and whether the target encodes sRGB.
pub(crate) struct FillPipeline {
    label: &'static str,
    pipeline: wgpu::RenderPipeline,
    bind_group_layout: wgpu::BindGroupLayout,
    uniform_size: u64,
    /// The target is sRGB-encoding: colours must then be given linear.
    srgb_target: bool,
}

impl FillPipeline {
    /// The pipeline of the WGSL `source` drawing into `target_format`, with a uniform block
    /// of `uniform_size` bytes; `label` names its wgpu objects.
    pub(crate) fn new(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
        label: &'static str,
        source: &'static str,
        uniform_size: usize,
        vertex_buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    ) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let (bind_group_layout, layout) = uniform_layouts(device, label, uniform_size);
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                buffers: vertex_buffers,
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: Some(PREMULTIPLIED_BLEND),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        Self {
            label,
            pipeline,
            bind_group_layout,
            uniform_size: uniform_size as u64,
            srgb_target: target_format.is_srgb(),
        }
    }

    /// A view's uniform buffer, bound at binding 0 of this pipeline.
    pub(crate) fn uniform_buffer(&self, device: &wgpu::Device) -> UniformBuffer {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("{} uniforms", self.label)),
            size: self.uniform_size,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.label),
            layout: &self.bind_group_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        UniformBuffer { buffer, bind_group }
    }

    /// A colour as the shaders take it: premultiplied, and linear for an sRGB-encoding target;
    /// `color` is unmultiplied sRGB in [0, 1] ([`unmultiplied`]).
    pub(crate) fn premultiplied(&self, color: [f32; 4]) -> [f32; 4] {
        let to_linear = |c: f32| {
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        let [r, g, b, a] = color;
        let (r, g, b) = if self.srgb_target {
            (to_linear(r), to_linear(g), to_linear(b))
        } else {
            (r, g, b)
        };
        [r * a, g * a, b * a, a]
    }

    /// Sets this pipeline and the bind group of `uniforms` on `render_pass`, for a draw.
    pub(crate) fn bind(
        &self,
        render_pass: &mut wgpu::RenderPass<'static>,
        uniforms: &UniformBuffer,
    ) {
        render_pass.set_pipeline(&self.pipeline);
        render_pass.set_bind_group(0, &uniforms.bind_group, &[]);
    }
}

/// A view's uniform block on the GPU and its bind group ([`FillPipeline::uniform_buffer`]).
pub(crate) struct UniformBuffer {
    buffer: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl UniformBuffer {
    /// Uploads the block (the whole of it, `bytes` of the pipeline's uniform size).
    pub(crate) fn write(&self, queue: &wgpu::Queue, bytes: &[u8]) {
        queue.write_buffer(&self.buffer, 0, bytes);
    }
}

/// A colour's unmultiplied sRGB components in [0, 1].
pub(crate) fn unmultiplied(color: egui::Color32) -> [f32; 4] {
    color.to_srgba_unmultiplied().map(|v| f32::from(v) / 255.0)
}
