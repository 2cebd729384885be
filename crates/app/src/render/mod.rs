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
