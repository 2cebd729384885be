//! Our own wgpu renderers, drawn inside egui panels through `egui_wgpu` paint callbacks.
//!
//! One renderer per primitive, its WGSL shader next to it in `shaders/`. Pipelines are created
//! once ([`install`]) and kept in the renderer's `callback_resources`; every frame a paint
//! callback only uploads a small uniform block and issues one instanced draw. Everything is
//! WebGL2-compatible: uniforms only, sample count 1, no depth or stencil (egui's own pass).

#[cfg(not(target_arch = "wasm32"))]
pub mod offscreen;
pub mod valueset_fill;

use eframe::egui_wgpu::{self, wgpu};

/// Creates every pipeline of the app and stores it in `callback_resources`.
pub fn install(
    device: &wgpu::Device,
    target_format: wgpu::TextureFormat,
    callback_resources: &mut egui_wgpu::CallbackResources,
) {
    callback_resources.insert(valueset_fill::FillResources::new(device, target_format));
}
