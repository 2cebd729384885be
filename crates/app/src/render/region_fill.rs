//! The region fill of the controller plane (shader: `shaders/region_fill.wgsl`): the nominal
//! plant's stabilising region, the box's robustly stable region (CDT, exact) and the disk
//! test's robust region (conservative), filled in that order, each over the one before.
//!
//! The library gives each set as intervals of the gain g along N rays from the plane's origin
//! ([`robust_servo_core::analysis::RegionRay`]: the point g d, d the ray's unit direction); a
//! set is star-shaped along each ray but may hold several intervals there (stability
//! windows). The rays span the plane's first quadrant (a controller's gains are >= 0), from
//! the Kp axis to the other. Between two consecutive rays (in angle) the triangles of a set
//! are:
//!
//! * an interval of one ray that overlaps exactly one interval of the other, which overlaps
//!   it alone: the quad between their ends (two triangles; a triangle where both start at 0);
//! * any other interval (its partner ends, splits or merges between the rays): a half wedge
//!   from its ray to the rays' middle, at its own ends.
//!
//! An unbounded interval ends far outside the view: at 10 NDC units from the origin along its
//! ray, so that the chord between two such ends stays outside the viewport (within 147 degrees
//! of each other in NDC, which N >= 4 rays of the plane's spread give).
//!
//! The mesh depends on the region and on the view's box only, so the panel builds it once
//! per region ([`region_mesh`]) and the renderer uploads it once per key; each frame uploads
//! only the colours. Sample count 1, no depth or stencil: egui's own pass.

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};
use robust_servo_core::analysis::{GainInterval, Region, RegionRay, RegionSet};
use std::collections::HashMap;
use std::sync::Arc;

/// The plane's box the callback's rect shows (x right, y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneWindow {
    pub x_range: [f64; 2],
    pub y_range: [f64; 2],
}

impl PlaneWindow {
    /// NDC (x right, y up, [-1, 1]) of a plane point.
    pub fn ndc(&self, p: [f64; 2]) -> [f64; 2] {
        let f = |v: f64, r: [f64; 2]| 2.0 * (v - r[0]) / (r[1] - r[0]) - 1.0;
        [f(p[0], self.x_range), f(p[1], self.y_range)]
    }

    /// Whether the box is a real one (finite, positive extents).
    fn is_valid(&self) -> bool {
        let ok = |r: [f64; 2]| r[0].is_finite() && r[1].is_finite() && r[1] > r[0];
        ok(self.x_range) && ok(self.y_range)
    }
}

/// Distance from the origin, NDC units, at which an unbounded interval ends (module docs).
pub const FAR_NDC: f64 = 10.0;

/// One vertex: its NDC position and the index of its set (0 nominal, 1 box, 2 disk). Keep in
/// sync with `vs_main`'s inputs in shaders/region_fill.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    pub ndc: [f32; 2],
    pub set: f32,
}

/// The uniform block (see `Uniforms` in the WGSL): the map from the vertices' positions to the
/// viewport (centre, scale) and each set's colour.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuUniforms {
    pub map: [f32; 4],
    pub colors: [[f32; 4]; 3],
}

/// The index of a set in the vertices and the colours, in drawing order.
pub fn set_index(set: RegionSet) -> usize {
    match set {
        RegionSet::Nominal => 0,
        RegionSet::Box => 1,
        RegionSet::Disk => 2,
    }
}

fn intervals(ray: &RegionRay, set: RegionSet) -> &[GainInterval] {
    match set {
        RegionSet::Nominal => &ray.nominal_intervals,
        RegionSet::Box => &ray.box_intervals,
        RegionSet::Disk => &ray.disk_intervals,
    }
}

/// A ray as the mesh sees it: NDC of the origin, NDC per unit of g, and its far gain.
struct NdcRay {
    origin: [f64; 2],
    per_g: [f64; 2],
    far_g: f64,
}

impl NdcRay {
    fn new(window: &PlaneWindow, ray: &RegionRay) -> Option<Self> {
        let origin = window.ndc([0.0, 0.0]);
        let tip = window.ndc(ray.direction);
        let per_g = [tip[0] - origin[0], tip[1] - origin[1]];
        let len = per_g[0].hypot(per_g[1]);
        (len.is_finite() && len > 0.0).then(|| Self {
            origin,
            per_g,
            far_g: FAR_NDC / len,
        })
    }

    /// NDC of the point at gain g (None: unbounded, the far end).
    fn at(&self, g: Option<f64>) -> [f64; 2] {
        let g = g.map_or(self.far_g, |g| g.min(self.far_g));
        [
            self.origin[0] + g * self.per_g[0],
            self.origin[1] + g * self.per_g[1],
        ]
    }
}

/// A set's interval with its ends as the mesh takes them (hi None: unbounded).
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: Option<f64>,
}

impl Span {
    fn overlaps(&self, other: &Span) -> bool {
        let hi = |s: &Span| s.hi.unwrap_or(f64::INFINITY);
        self.lo < hi(other) && other.lo < hi(self)
    }
}

/// The triangles of the three sets of `region` in `window` (module docs), in drawing order.
pub fn region_mesh(region: &Region, window: &PlaneWindow) -> Vec<GpuVertex> {
    let mut out = Vec::new();
    if !window.is_valid() {
        return out;
    }
    let rays: Vec<Option<NdcRay>> = region.rays.iter().map(|r| NdcRay::new(window, r)).collect();
    let n = region.rays.len();
    for set in RegionSet::ALL {
        let index = set_index(set) as f32;
        let spans: Vec<Vec<Span>> = region
            .rays
            .iter()
            .map(|r| {
                intervals(r, set)
                    .iter()
                    .filter(|i| i.hi.is_none_or(|h| h > i.lo))
                    .map(|i| Span { lo: i.lo, hi: i.hi })
                    .collect()
            })
            .collect();
        let mut push = |p: [f64; 2]| {
            out.push(GpuVertex {
                ndc: [p[0] as f32, p[1] as f32],
                set: index,
            })
        };
        for i in 0..n.saturating_sub(1) {
            let j = i + 1;
            let (Some(ri), Some(rj)) = (&rays[i], &rays[j]) else {
                continue;
            };
            let (a, b) = (&spans[i], &spans[j]);
            let partners = |x: &Span, ys: &[Span]| -> Vec<usize> {
                ys.iter()
                    .enumerate()
                    .filter(|(_, y)| x.overlaps(y))
                    .map(|(k, _)| k)
                    .collect()
            };
            let a_partners: Vec<Vec<usize>> = a.iter().map(|x| partners(x, b)).collect();
            let b_partners: Vec<Vec<usize>> = b.iter().map(|y| partners(y, a)).collect();
            let mut b_matched = vec![false; b.len()];
            let mut quad = |p: [[f64; 2]; 4]| {
                // p0 p1 p2, p0 p2 p3.
                for k in [0, 1, 2, 0, 2, 3] {
                    push(p[k]);
                }
            };
            let middle = |s: &Span, hi: bool| -> [f64; 2] {
                let g = if hi { s.hi } else { Some(s.lo) };
                let (p, q) = (ri.at(g), rj.at(g));
                [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]
            };
            for (ka, x) in a.iter().enumerate() {
                match a_partners[ka].as_slice() {
                    [kb] if b_partners[*kb].as_slice() == [ka] => {
                        let y = &b[*kb];
                        b_matched[*kb] = true;
                        quad([
                            ri.at(Some(x.lo)),
                            ri.at(x.hi),
                            rj.at(y.hi),
                            rj.at(Some(y.lo)),
                        ]);
                    }
                    _ => quad([
                        ri.at(Some(x.lo)),
                        ri.at(x.hi),
                        middle(x, true),
                        middle(x, false),
                    ]),
                }
            }
            for (kb, y) in b.iter().enumerate() {
                if !b_matched[kb] {
                    quad([
                        rj.at(Some(y.lo)),
                        rj.at(y.hi),
                        middle(y, true),
                        middle(y, false),
                    ]);
                }
            }
        }
    }
    out
}

/// The pipeline and each view's buffers, kept in the callback resources.
pub struct RegionResources {
    pipeline: super::FillPipeline,
    views: HashMap<u64, ViewBuffers>,
}

/// One view's uniform buffer and mesh.
struct ViewBuffers {
    uniforms: super::UniformBuffer,
    vertices: Option<wgpu::Buffer>,
    /// The key of the uploaded mesh and its vertex count.
    mesh_key: Option<u64>,
    count: u32,
}

impl RegionResources {
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let attributes = [
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x2,
                offset: 0,
                shader_location: 0,
            },
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32,
                offset: 8,
                shader_location: 1,
            },
        ];
        let pipeline = super::FillPipeline::new(
            device,
            target_format,
            "region_fill",
            include_str!("../../../../shaders/region_fill.wgsl"),
            std::mem::size_of::<GpuUniforms>(),
            &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<GpuVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        );
        Self {
            pipeline,
            views: HashMap::new(),
        }
    }
}

/// One region draw: the view's buffer id, its mesh (uploaded when `mesh_key` changes) and
/// the sets' colours.
pub struct RegionCallback {
    pub buffer_id: u64,
    pub mesh_key: u64,
    pub mesh: Arc<Vec<GpuVertex>>,
    pub colors: [egui::Color32; 3],
}

impl RegionCallback {
    /// The paint callback covering `rect` (the rect [`region_mesh`]'s window is drawn in).
    pub fn paint_callback(
        rect: egui::Rect,
        buffer_id: u64,
        mesh_key: u64,
        mesh: Arc<Vec<GpuVertex>>,
        colors: [egui::Color32; 3],
    ) -> egui::Shape {
        egui_wgpu::Callback::new_paint_callback(
            rect,
            RegionCallback {
                buffer_id,
                mesh_key,
                mesh,
                colors,
            },
        )
        .into()
    }
}

impl egui_wgpu::CallbackTrait for RegionCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        _egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = callback_resources.get_mut::<RegionResources>() else {
            return Vec::new();
        };
        let pipeline = &res.pipeline;
        let view = res
            .views
            .entry(self.buffer_id)
            .or_insert_with(|| ViewBuffers {
                uniforms: pipeline.uniform_buffer(device),
                vertices: None,
                mesh_key: None,
                count: 0,
            });
        if view.mesh_key != Some(self.mesh_key) {
            let bytes: &[u8] = bytemuck::cast_slice(self.mesh.as_slice());
            let fits = view
                .vertices
                .as_ref()
                .is_some_and(|b| b.size() >= bytes.len() as u64);
            if !fits && !bytes.is_empty() {
                view.vertices = Some(device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("region_fill vertices"),
                    size: bytes.len() as u64,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }));
            }
            if let Some(buffer) = &view.vertices
                && !bytes.is_empty()
            {
                queue.write_buffer(buffer, 0, bytes);
            }
            view.count = self.mesh.len() as u32;
            view.mesh_key = Some(self.mesh_key);
        }
        let uniforms = GpuUniforms {
            map: [0.0, 0.0, 1.0, 1.0],
            colors: self
                .colors
                .map(|c| pipeline.premultiplied(super::unmultiplied(c))),
        };
        view.uniforms.write(queue, bytemuck::bytes_of(&uniforms));
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(res) = callback_resources.get::<RegionResources>() else {
            return;
        };
        let Some(view) = res.views.get(&self.buffer_id) else {
            return;
        };
        let Some(vertices) = &view.vertices else {
            return;
        };
        if view.count == 0 {
            return;
        }
        res.pipeline.bind(render_pass, &view.uniforms);
        render_pass.set_vertex_buffer(0, vertices.slice(..));
        render_pass.draw(0..view.count, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robust_servo_core::analysis::Plane;
    use robust_servo_core::model::ControllerKind;

    /// The WGSL's `Uniforms` against [`GpuUniforms`] (parsed by naga, wgpu's front end).
    #[test]
    fn uniform_layout_matches_the_wgsl() {
        let src = include_str!("../../../../shaders/region_fill.wgsl");
        let module = naga::front::wgsl::parse_str(src).expect("the shader parses");
        let (_, t) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Uniforms"))
            .expect("struct Uniforms");
        let naga::TypeInner::Struct { members, span } = &t.inner else {
            panic!("Uniforms is not a struct");
        };
        assert_eq!(*span as usize, std::mem::size_of::<GpuUniforms>());
        let names: Vec<_> = members.iter().filter_map(|m| m.name.clone()).collect();
        assert_eq!(names, ["map", "colors"]);
        assert_eq!(std::mem::size_of::<GpuVertex>(), 12);
    }

    fn interval(lo: f64, hi: Option<f64>) -> GainInterval {
        GainInterval {
            lo,
            hi,
            lo_at: None,
            hi_at: None,
        }
    }

    /// A region of `n` rays over the first quadrant (both axes included) whose box set is the
    /// quarter disk of radius 1 (every ray (0, 1)), the nominal set a window [2, 3] on each ray
    /// and the disk set empty.
    fn rings(n: usize) -> Region {
        let rays = (0..n)
            .map(|i| {
                let phi = std::f64::consts::FRAC_PI_2 * i as f64 / (n - 1) as f64;
                RegionRay {
                    direction: [phi.cos(), phi.sin()],
                    box_intervals: vec![interval(0.0, Some(1.0))],
                    nominal_intervals: vec![interval(2.0, Some(3.0))],
                    disk_intervals: Vec::new(),
                    boundary: Vec::new(),
                }
            })
            .collect();
        Region {
            plane: Plane {
                kind: ControllerKind::Pd,
                ki: 0.0,
                tf_s: 0.0,
            },
            rays,
            imc_line: None,
        }
    }

    /// Whether NDC point q lies in some triangle of `set` (barycentric signs).
    fn covered(mesh: &[GpuVertex], set: usize, q: [f64; 2]) -> bool {
        mesh.chunks_exact(3)
            .filter(|t| t[0].set as usize == set)
            .any(|t| {
                let p = |k: usize| [f64::from(t[k].ndc[0]), f64::from(t[k].ndc[1])];
                let (a, b, c) = (p(0), p(1), p(2));
                let cross = |o: [f64; 2], u: [f64; 2], v: [f64; 2]| {
                    (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])
                };
                let (d1, d2, d3) = (cross(a, b, q), cross(b, c, q), cross(c, a, q));
                let neg = d1 < 0.0 || d2 < 0.0 || d3 < 0.0;
                let pos = d1 > 0.0 || d2 > 0.0 || d3 > 0.0;
                !(neg && pos)
            })
    }

    #[test]
    fn the_mesh_covers_each_set_and_leaves_its_holes() {
        // The window [-4, 4]^2: NDC = plane / 4.
        let window = PlaneWindow {
            x_range: [-4.0, 4.0],
            y_range: [-4.0, 4.0],
        };
        let mesh = region_mesh(&rings(17), &window);
        for k in 0..16 {
            let phi = 0.05 + 1.47 * k as f64 / 15.0;
            let at = |r: f64| [r * phi.cos() / 4.0, r * phi.sin() / 4.0];
            // Inside the box's disk (a chord of rays 5.6 degrees apart cuts the circle by
            // 0.12 %).
            assert!(covered(&mesh, 1, at(0.5)), "box at 0.5, phi {phi}");
            assert!(covered(&mesh, 1, at(0.99)), "box at 0.99, phi {phi}");
            assert!(!covered(&mesh, 1, at(1.01)), "box at 1.01, phi {phi}");
            // The nominal window: the ring [2, 3], its hole left open.
            assert!(covered(&mesh, 0, at(2.5)), "nominal at 2.5, phi {phi}");
            assert!(
                !covered(&mesh, 0, at(1.5)),
                "nominal hole at 1.5, phi {phi}"
            );
            assert!(!covered(&mesh, 0, at(3.1)), "nominal past 3, phi {phi}");
        }
        assert!(mesh.iter().all(|v| v.set != 2.0), "the disk set is empty");
        // Nothing past the quadrant's axes: no ray there, no controller there (points off the
        // rays' lines, on which the triangles from the origin are degenerate).
        for q in [[-0.1, 0.07], [0.07, -0.1], [-0.1, -0.13], [-0.6, 0.01]] {
            for set in 0..3 {
                assert!(!covered(&mesh, set, q), "{q:?} in set {set}");
            }
        }
    }

    #[test]
    fn an_unbounded_interval_reaches_past_the_view() {
        let mut region = rings(32);
        for r in &mut region.rays {
            r.box_intervals = vec![interval(0.5, None)];
        }
        let window = PlaneWindow {
            x_range: [-4.0, 4.0],
            y_range: [-4.0, 4.0],
        };
        let mesh = region_mesh(&region, &window);
        // The viewport's corners in the quadrant are covered, the others not; the inner
        // quarter disk of radius 0.5 is not.
        for q in [[0.99, 0.99], [0.99, 0.05], [0.05, 0.99]] {
            assert!(covered(&mesh, 1, q), "{q:?}");
        }
        for q in [[-0.99, -0.99], [0.99, -0.99], [-0.99, 0.99]] {
            assert!(!covered(&mesh, 1, q), "{q:?}");
        }
        assert!(!covered(&mesh, 1, [0.1 / 4.0, 0.01]));
    }

    #[test]
    fn an_interval_that_splits_between_rays_is_drawn_to_the_middle() {
        // Ray 0 holds (1, 3); ray 1 holds (1, 1.8) and (2.2, 3): the first matches two, so
        // each is drawn as a half wedge, and the gap (1.8, 2.2) stays open near ray 1.
        let mut region = rings(4);
        region.rays[0].box_intervals = vec![interval(1.0, Some(3.0))];
        region.rays[1].box_intervals = vec![interval(1.0, Some(1.8)), interval(2.2, Some(3.0))];
        let window = PlaneWindow {
            x_range: [-4.0, 4.0],
            y_range: [-4.0, 4.0],
        };
        let mesh = region_mesh(&region, &window);
        let d1 = region.rays[1].direction;
        let d0 = region.rays[0].direction;
        // On ray 1 just inside the sector: the gap is open, the intervals are covered.
        let near1 = |g: f64| {
            let d = [0.95 * d1[0] + 0.05 * d0[0], 0.95 * d1[1] + 0.05 * d0[1]];
            [g * d[0] / 4.0, g * d[1] / 4.0]
        };
        assert!(!covered(&mesh, 1, near1(2.0)));
        assert!(covered(&mesh, 1, near1(1.5)));
        assert!(covered(&mesh, 1, near1(2.6)));
        // Near ray 0, its whole interval is covered.
        let near0 = |g: f64| {
            let d = [0.95 * d0[0] + 0.05 * d1[0], 0.95 * d0[1] + 0.05 * d1[1]];
            [g * d[0] / 4.0, g * d[1] / 4.0]
        };
        assert!(covered(&mesh, 1, near0(2.0)));
    }
}
