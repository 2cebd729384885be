//! Our own wgpu renderers, drawn inside egui panels through `egui_wgpu` paint callbacks.
//!
//! One renderer per primitive, its WGSL shader next to it in `shaders/`: the exact value-set
//! fill ([`valueset_fill`]) and the controller plane's region ([`region_fill`]). Pipelines are
//! created once ([`install`]) and kept in the renderer's `callback_resources`; every frame a
//! paint callback only uploads a small uniform block (and the region's mesh when it changed)
//! and issues one draw. Everything is WebGL2-compatible: uniforms and vertex buffers only, sample
//! count 1, no depth or stencil (egui's own pass).

#[cfg(not(target_arch = "wasm32"))]
pub mod offscreen;
pub mod region_fill;
pub mod valueset_fill;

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
pub(crate) const PREMULTIPLIED_BLEND: wgpu::BlendState = wgpu::BlendState {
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
pub(crate) fn uniform_layouts(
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
