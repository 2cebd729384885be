// The region of robust controllers in a plane of gains: the triangles of three nested sets
// (the nominal plant's stabilising region, the box's robust region by the CDT, the disk
// test's), each vertex a point of the plane and the index of its set.
//
// The CPU builds the triangles once per region (render/region_fill.rs: one quad per pair of
// matching intervals of consecutive rays, a half wedge where they do not match) in the
// plane's own coordinates; the uniform block maps them to the viewport (ndc = (p - centre) *
// scale) and gives the three colours, so a theme change or a new view box uploads no mesh.
//
// WebGL2-compatible: one vertex buffer, a 64-byte uniform block, no storage buffers.

struct Uniforms {
    // centre.x, centre.y (the plane point at the viewport's centre), scale.x, scale.y (NDC
    // per unit of each axis)
    map: vec4<f32>,
    // premultiplied colour of each set: nominal, box (CDT), disk
    colors: array<vec4<f32>, 3>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) color: vec4<f32>,
};

@vertex
fn vs_main(@location(0) p: vec2<f32>, @location(1) set_index: f32) -> VsOut {
    var out: VsOut;
    let ndc = (p - u.map.xy) * u.map.zw;
    out.position = vec4<f32>(ndc, 0.0, 1.0);
    let i = u32(clamp(set_index, 0.0, 2.0) + 0.5);
    out.color = u.colors[min(i, 2u)];
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    return in.color;
}
