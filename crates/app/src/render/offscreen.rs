//! Headless rendering of egui frames (with our paint callbacks) to an RGBA image: used by
//! the `render` command, the renderer's coverage test and PNG export without a window.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};
use std::time::Duration;

/// How long to wait for the GPU (software rasterisers are slow on big frames).
const WAIT_TIMEOUT: Duration = Duration::from_secs(30);

/// A wgpu device with egui's renderer and our pipelines installed.
pub struct Offscreen {
    pub render_state: egui_wgpu::RenderState,
}

/// Why a headless frame could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OffscreenError {
    /// No wgpu adapter, not even a software one.
    #[error("no GPU adapter found (wgpu: {0})")]
    NoAdapter(String),
    /// The app ran no pass.
    #[error("no frame")]
    NoFrame,
    /// The GPU did not finish the frame.
    #[error("GPU wait failed: {0}")]
    GpuWait(String),
    /// The frame could not be copied back from the GPU.
    #[error("readback: {0}")]
    Readback(String),
}

/// An RGBA8 image, rows top to bottom.
pub struct RgbaFrame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Offscreen {
    /// Creates a headless device (no window, no surface). Errors when no adapter is found.
    pub fn new() -> Result<Self, OffscreenError> {
        let setup = egui_wgpu::WgpuSetup::without_display_handle();
        let instance = pollster::block_on(setup.new_instance());
        let config = egui_wgpu::WgpuConfiguration {
            wgpu_setup: setup,
            ..Default::default()
        };
        let render_state = pollster::block_on(egui_wgpu::RenderState::create(
            &config,
            &instance,
            None,
            egui_wgpu::RendererOptions::PREDICTABLE,
        ))
        .map_err(|e| OffscreenError::NoAdapter(e.to_string()))?;
        {
            let mut renderer = render_state.renderer.write();
            super::install(
                &render_state.device,
                render_state.target_format,
                &mut renderer.callback_resources,
            );
        }
        Ok(Self { render_state })
    }

    /// A short description of the adapter, e.g. "llvmpipe (Vulkan)".
    pub fn adapter_name(&self) -> String {
        let info = self.render_state.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }

    /// Uploads (and frees) the textures of a frame that is not rendered: every frame's
    /// texture delta must reach the renderer, the font atlas comes in the first one.
    pub fn upload_textures(&self, output: &mut egui::FullOutput) {
        let rs = &self.render_state;
        let mut renderer = rs.renderer.write();
        for (id, deltas) in output.textures_delta.set.drain() {
            for delta in deltas {
                renderer.update_texture(&rs.device, &rs.queue, id, &delta);
            }
        }
    }

    /// Frees the textures a frame's output releases (after it was rendered).
    fn free_textures(&self, output: &mut egui::FullOutput) {
        let mut renderer = self.render_state.renderer.write();
        for id in output.textures_delta.free.drain() {
            renderer.free_texture(&id);
        }
    }

    /// Runs the app headless for a few passes (layout settles) and renders the last one.
    /// `view`: one view alone, or None for the whole app.
    pub fn render_app(
        &self,
        app: &mut crate::RobustServoApp,
        view: Option<crate::session::View>,
        width_px: u32,
        height_px: u32,
    ) -> Result<RgbaFrame, OffscreenError> {
        let ctx = egui::Context::default();
        // The frame is width x height pixels whatever the app's zoom (presentation mode):
        // the screen in points is the pixels divided by the zoom the app set.
        let input = |ctx: &egui::Context| {
            let zoom = ctx.zoom_factor();
            egui::RawInput {
                screen_rect: Some(egui::Rect::from_min_size(
                    egui::Pos2::ZERO,
                    egui::vec2(width_px as f32 / zoom, height_px as f32 / zoom),
                )),
                ..Default::default()
            }
        };
        let mut last = None;
        for _ in 0..4 {
            if let Some(mut out) = last.take() {
                self.upload_textures(&mut out);
                self.free_textures(&mut out);
            }
            let out = ctx.run_ui(input(&ctx), |ui| match view {
                Some(v) => app.show_single_view(ui, v),
                None => app.show(ui),
            });
            last = Some(out);
        }
        let mut out = last.ok_or(OffscreenError::NoFrame)?;
        let bg = ctx
            .global_style()
            .visuals
            .panel_fill
            .to_normalized_gamma_f32();
        let clear = wgpu::Color {
            r: f64::from(bg[0]),
            g: f64::from(bg[1]),
            b: f64::from(bg[2]),
            a: 1.0,
        };
        self.render(&ctx, &mut out, clear)
    }

    /// Renders one egui frame's output (textures, shapes, paint callbacks) to an image.
    pub fn render(
        &self,
        ctx: &egui::Context,
        output: &mut egui::FullOutput,
        clear: wgpu::Color,
    ) -> Result<RgbaFrame, OffscreenError> {
        let rs = &self.render_state;
        self.upload_textures(output);
        let mut renderer = rs.renderer.write();
        let pixels_per_point = output.pixels_per_point;
        let size = ctx.content_rect().size() * pixels_per_point;
        let screen = egui_wgpu::ScreenDescriptor {
            pixels_per_point,
            size_in_pixels: [
                size.x.round().max(1.0) as u32,
                size.y.round().max(1.0) as u32,
            ],
        };
        let primitives = ctx.tessellate(output.shapes.clone(), pixels_per_point);
        let mut encoder = rs
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("offscreen"),
            });
        let user_buffers =
            renderer.update_buffers(&rs.device, &rs.queue, &mut encoder, &primitives, &screen);
        let texture = rs.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen target"),
            size: wgpu::Extent3d {
                width: screen.size_in_pixels[0],
                height: screen.size_in_pixels[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: rs.target_format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("offscreen egui pass"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(clear),
                            store: wgpu::StoreOp::Store,
                        },
                        depth_slice: None,
                    })],
                    ..Default::default()
                })
                .forget_lifetime();
            renderer.render(&mut pass, &primitives, &screen);
        }
        rs.queue.submit(
            user_buffers
                .into_iter()
                .chain(std::iter::once(encoder.finish())),
        );
        drop(renderer);
        self.free_textures(output);
        read_back(&rs.device, &rs.queue, &texture, rs.target_format)
    }
}

fn read_back(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    format: wgpu::TextureFormat,
) -> Result<RgbaFrame, OffscreenError> {
    let (width, height) = (texture.width(), texture.height());
    let unpadded = width as usize * 4;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;
    let padded = unpadded.div_ceil(align) * align;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("offscreen readback"),
        size: (padded * height as usize) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("offscreen readback"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded as u32),
                rows_per_image: None,
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    let index = queue.submit(std::iter::once(encoder.finish()));
    let slice = buffer.slice(..);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| drop(sender.send(r)));
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: Some(WAIT_TIMEOUT),
        })
        .map_err(|e| OffscreenError::GpuWait(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| OffscreenError::Readback(e.to_string()))?
        .map_err(|e| OffscreenError::Readback(e.to_string()))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| OffscreenError::Readback(e.to_string()))?;
    let bgra = matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    let mut rgba = Vec::with_capacity(unpadded * height as usize);
    for row in data.chunks_exact(padded) {
        for px in row[..unpadded].chunks_exact(4) {
            if bgra {
                rgba.extend_from_slice(&[px[2], px[1], px[0], px[3]]);
            } else {
                rgba.extend_from_slice(px);
            }
        }
    }
    Ok(RgbaFrame {
        width,
        height,
        rgba,
    })
}
