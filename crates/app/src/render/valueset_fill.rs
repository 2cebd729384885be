//! The exact value-set fill (shader: `shaders/valueset_fill.wgsl`).
//!
//! Each value set is one instance: a quad over its bounding box in the viewport's NDC, whose
//! fragments run the exact membership test of [`robust_servo_core::analysis::ValueSet::contains`] (ported
//! to WGSL), with 4 rotated-grid samples per fragment for anti-aliased edges. The main fill and
//! the translucent ribbon of value sets along the nominal Nyquist curve are instances of the
//! same draw.
//!
//! The CPU (f64) builds each instance in a well-conditioned frame: zr = z / G(jw) as an affine
//! function of NDC, theta arc start reduced mod 2 pi, so the GPU's f32 arithmetic only sees
//! quantities of order one.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};
use num_complex::Complex64;
use robust_servo_core::analysis::ValueSet;
use std::collections::HashMap;
use std::f64::consts::TAU;

/// What the GPU fill of one value set needs: the exact membership data, in f64. The renderer's
/// input type; [`GpuInstance`] is its f32 mirror in the viewport's frame. Keep in sync with
/// `Instance` and `Uniforms` in shaders/valueset_fill.wgsl (the layout test below checks the
/// sizes and [`MAX_INSTANCES`] against the WGSL).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillParams {
    pub omega_rad_s: f64,
    /// G(jw) = c(jw) / (jw): L(jw, q) = K e^{-j w theta} G / (1 + j w tau).
    pub g: Complex64,
    pub k_lo: f64,
    pub k_hi: f64,
    pub tau_lo: f64,
    pub tau_hi: f64,
    pub theta_lo: f64,
    pub theta_hi: f64,
    /// A box that contains the value set (Nyquist plane).
    pub bbox_min: Complex64,
    pub bbox_max: Complex64,
}

impl FillParams {
    /// The fill data of a value set and a box that contains it (all the maths is the
    /// library's; the box is the derived results', `crate::app::derived::value_set_bbox`).
    pub fn new(value_set: &ValueSet, (bbox_min, bbox_max): (Complex64, Complex64)) -> Self {
        let q = value_set.param_box();
        Self {
            omega_rad_s: value_set.omega_rad_s,
            g: value_set.loop_factor(),
            k_lo: q.k().lo(),
            k_hi: q.k().hi(),
            tau_lo: q.tau().lo(),
            tau_hi: q.tau().hi(),
            theta_lo: q.theta().lo(),
            theta_hi: q.theta().hi(),
            bbox_min,
            bbox_max,
        }
    }
}

/// Most value sets per draw (the WGSL array length; 80 bytes each, far below WebGL2's 16 KiB).
pub const MAX_INSTANCES: usize = 96;

/// One instance as the shader reads it (see `Instance` in the WGSL).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuInstance {
    pub zr_affine_a: [f32; 4],
    pub zr_affine_b_theta: [f32; 4],
    pub tau_k: [f32; 4],
    pub bbox_ndc: [f32; 4],
    pub color: [f32; 4],
}

/// The whole uniform block.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuUniforms {
    /// x: instance count, y: samples per fragment (1 or 4).
    pub header: [f32; 4],
    pub instances: [GpuInstance; MAX_INSTANCES],
}

/// The affine map from the Nyquist plane to the viewport: what the callback rect shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NyquistWindow {
    /// Nyquist-plane point at the centre of the viewport.
    pub center: Complex64,
    /// Half width and half height of the viewport in Nyquist units (imaginary axis up).
    pub half_extent_re: f64,
    pub half_extent_im: f64,
}

impl NyquistWindow {
    /// NDC (x right, y up, [-1, 1]) of a Nyquist point.
    pub fn ndc_from_nyquist(&self, z: Complex64) -> [f64; 2] {
        [
            (z.re - self.center.re) / self.half_extent_re,
            (z.im - self.center.im) / self.half_extent_im,
        ]
    }
}

/// A value set to fill, with its colour.
#[derive(Debug, Clone, Copy)]
pub struct FillItem {
    pub params: FillParams,
    pub color: egui::Color32,
}

/// Packs one value set for the GPU, or None when its box lies outside the viewport.
pub fn gpu_instance(item: &FillItem, window: &NyquistWindow) -> Option<GpuInstance> {
    let p = &item.params;
    let inv_g = 1.0 / p.g;
    if !(inv_g.re.is_finite() && inv_g.im.is_finite()) {
        return None;
    }
    let [x0, y0] = window.ndc_from_nyquist(p.bbox_min);
    let [x1, y1] = window.ndc_from_nyquist(p.bbox_max);
    // One pixel of margin is plenty: the quad only bounds the fragments tested.
    let margin = 0.02;
    let (x0, y0) = ((x0 - margin).max(-1.0), (y0 - margin).max(-1.0));
    let (x1, y1) = ((x1 + margin).min(1.0), (y1 + margin).min(1.0));
    if !(x0 < x1 && y0 < y1) {
        return None;
    }
    // zr(ndc) = inv_g (center + ndc_x hx + j ndc_y hy), evaluated in f64.
    let origin = inv_g * window.center;
    let per_x = inv_g * window.half_extent_re;
    let per_y = inv_g * Complex64::new(0.0, window.half_extent_im);
    let theta_start = (p.omega_rad_s * p.theta_lo).rem_euclid(TAU);
    let theta_width = p.omega_rad_s * (p.theta_hi - p.theta_lo);
    let c = super::unmultiplied(item.color);
    Some(GpuInstance {
        zr_affine_a: [
            origin.re as f32,
            origin.im as f32,
            per_x.re as f32,
            per_x.im as f32,
        ],
        zr_affine_b_theta: [
            per_y.re as f32,
            per_y.im as f32,
            theta_start as f32,
            theta_width as f32,
        ],
        tau_k: [
            (p.omega_rad_s * p.tau_lo) as f32,
            (p.omega_rad_s * p.tau_hi) as f32,
            p.k_lo as f32,
            p.k_hi as f32,
        ],
        bbox_ndc: [x0 as f32, y0 as f32, x1 as f32, y1 as f32],
        color: c,
    })
}

/// Builds the uniform block: up to [`MAX_INSTANCES`] sets, in drawing order.
pub fn gpu_uniforms(items: &[FillItem], window: &NyquistWindow, supersample: bool) -> GpuUniforms {
    let mut instances = [GpuInstance::default(); MAX_INSTANCES];
    let mut count = 0;
    for inst in items.iter().filter_map(|i| gpu_instance(i, window)) {
        if count == MAX_INSTANCES {
            break;
        }
        instances[count] = inst;
        count += 1;
    }
    GpuUniforms {
        header: [count as f32, if supersample { 4.0 } else { 1.0 }, 0.0, 0.0],
        instances,
    }
}

/// The pipeline and one uniform buffer per callback id, kept in the callback resources.
pub struct FillResources {
    pipeline: super::FillPipeline,
    buffers: HashMap<u64, super::UniformBuffer>,
}

impl FillResources {
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let pipeline = super::FillPipeline::new(
            device,
            target_format,
            "valueset_fill",
            include_str!("../../../../shaders/valueset_fill.wgsl"),
            std::mem::size_of::<GpuUniforms>(),
            &[],
        );
        Self {
            pipeline,
            buffers: HashMap::new(),
        }
    }
}

/// One fill draw: the packed uniforms and the id of the buffer it uses (one per view).
pub struct FillCallback {
    pub buffer_id: u64,
    pub uniforms: Box<GpuUniforms>,
}

impl FillCallback {
    /// The paint callback covering `rect`, with the sets of `items` (drawn in order).
    pub fn paint_callback(
        rect: egui::Rect,
        buffer_id: u64,
        items: &[FillItem],
        window: &NyquistWindow,
    ) -> egui::Shape {
        let uniforms = Box::new(gpu_uniforms(items, window, true));
        egui_wgpu::Callback::new_paint_callback(
            rect,
            FillCallback {
                buffer_id,
                uniforms,
            },
        )
        .into()
    }
}

impl egui_wgpu::CallbackTrait for FillCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        _egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = callback_resources.get_mut::<FillResources>() else {
            return Vec::new();
        };
        let mut uniforms = *self.uniforms;
        for inst in uniforms.instances.iter_mut() {
            inst.color = res.pipeline.premultiplied(inst.color);
        }
        let pipeline = &res.pipeline;
        let buffer = res
            .buffers
            .entry(self.buffer_id)
            .or_insert_with(|| pipeline.uniform_buffer(device));
        buffer.write(queue, bytemuck::bytes_of(&uniforms));
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(res) = callback_resources.get::<FillResources>() else {
            return;
        };
        let Some(uniforms) = res.buffers.get(&self.buffer_id) else {
            return;
        };
        let count = self.uniforms.header[0] as u32;
        if count == 0 {
            return;
        }
        res.pipeline.bind(render_pass, uniforms);
        render_pass.draw(0..6, 0..count);
    }
}

#[cfg(test)]
mod layout_tests {
    use super::*;

    /// The WGSL's `Instance` and `Uniforms` against [`GpuInstance`], [`GpuUniforms`] and
    /// [`MAX_INSTANCES`]: parsed by naga (wgpu's shader front end), so a change on one side only
    /// fails here instead of drawing garbage.
    #[test]
    fn uniform_layout_matches_the_wgsl() {
        let src = include_str!("../../../../shaders/valueset_fill.wgsl");
        let module = naga::front::wgsl::parse_str(src).expect("the shader parses");
        let find = |name: &str| {
            module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .map(|(_, t)| t.inner.clone())
                .unwrap_or_else(|| panic!("no struct {name} in the WGSL"))
        };
        let naga::TypeInner::Struct { members, span } = find("Instance") else {
            panic!("Instance is not a struct");
        };
        assert_eq!(span as usize, std::mem::size_of::<GpuInstance>());
        let names: Vec<_> = members.iter().filter_map(|m| m.name.clone()).collect();
        assert_eq!(
            names,
            [
                "zr_affine_a",
                "zr_affine_b_theta",
                "tau_k",
                "bbox_ndc",
                "color"
            ]
        );
        let naga::TypeInner::Struct { members, span } = find("Uniforms") else {
            panic!("Uniforms is not a struct");
        };
        assert_eq!(span as usize, std::mem::size_of::<GpuUniforms>());
        let instances = members
            .iter()
            .find(|m| m.name.as_deref() == Some("instances"))
            .expect("Uniforms.instances");
        let naga::TypeInner::Array { size, stride, .. } = &module.types[instances.ty].inner else {
            panic!("Uniforms.instances is not an array");
        };
        assert_eq!(*stride as usize, std::mem::size_of::<GpuInstance>());
        match size {
            naga::ArraySize::Constant(n) => assert_eq!(n.get() as usize, MAX_INSTANCES),
            other => panic!("instances: {other:?}, not a fixed-size array"),
        }
    }
}
