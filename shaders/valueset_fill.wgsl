// Exact value-set fill: one screen-aligned quad per value set, each fragment tests membership.
//
// A point z of the Nyquist plane is in V(jw) iff for some tau in [tau-, tau+] the number
// r = z (1 + j w tau) / G(jw) has |r| in [K-, K+] and -arg r in w [theta-, theta+] (mod 2 pi),
// G = c(jw) / (jw). With zr = z / G: |r| = |zr| sqrt(1 + x^2), x = w tau, is monotone in x, so
// the K bounds give the x interval in closed form, and arg r = arg zr + atan x sweeps an arc
// that is compared with the theta arc on the circle (that handles wrapped sets).
//
// Precision: the CPU (f64) hands over zr as an affine function of the viewport's NDC, so the
// GPU (f32) only evaluates well-scaled quantities: |zr| ~ K / sqrt(1 + x^2) and angles in
// [0, 2 pi) (the theta arc start is reduced mod 2 pi on the CPU).
//
// WebGL2-compatible: uniforms only (16-byte aligned vec4s), no storage buffers, no compute.

const TAU: f32 = 6.283185307179586;
const MAX_INSTANCES: u32 = 96u;

struct Instance {
    // zr_origin.re, zr_origin.im, zr_per_ndc_x.re, zr_per_ndc_x.im
    zr_affine_a: vec4<f32>,
    // zr_per_ndc_y.re, zr_per_ndc_y.im, theta arc start (rad, in [0, 2 pi)), theta arc width (rad)
    zr_affine_b_theta: vec4<f32>,
    // w tau-, w tau+, K-, K+
    tau_k: vec4<f32>,
    // quad: min ndc x, min ndc y, max ndc x, max ndc y
    bbox_ndc: vec4<f32>,
    // premultiplied colour
    color: vec4<f32>,
};

struct Uniforms {
    // x: instance count, y: samples per fragment (1 or 4), z, w: unused
    header: vec4<f32>,
    instances: array<Instance, MAX_INSTANCES>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) zr: vec2<f32>,
    @location(1) @interpolate(flat) theta: vec4<f32>,
    @location(2) @interpolate(flat) tau_k: vec4<f32>,
    @location(3) @interpolate(flat) color: vec4<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32, @builtin(instance_index) instance_index: u32) -> VsOut {
    let inst = u.instances[min(instance_index, MAX_INSTANCES - 1u)];
    // Two triangles: (0,0) (1,0) (0,1) / (0,1) (1,0) (1,1).
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 1.0),
        vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
    );
    let c = corners[vertex_index % 6u];
    let ndc = mix(inst.bbox_ndc.xy, inst.bbox_ndc.zw, c);
    var out: VsOut;
    out.position = vec4<f32>(ndc, 0.0, 1.0);
    out.zr = inst.zr_affine_a.xy + ndc.x * inst.zr_affine_a.zw + ndc.y * inst.zr_affine_b_theta.xy;
    out.theta = vec4<f32>(inst.zr_affine_b_theta.zw, 0.0, 0.0);
    out.tau_k = inst.tau_k;
    out.color = inst.color;
    return out;
}

fn rem_tau(x: f32) -> f32 {
    return x - TAU * floor(x / TAU);
}

// Whether the arcs [a, a + wa] and [b, b + wb] (widths >= 0) meet on the circle.
fn arcs_overlap(a: f32, wa: f32, b: f32, wb: f32) -> bool {
    let tol = 2e-6;
    let ba = rem_tau(b - a);
    let ab = rem_tau(a - b);
    return wa + wb >= TAU - tol || ba <= wa + tol || ab <= wb + tol || ba >= TAU - tol;
}

// The membership test, zr = z / G.
fn inside(zr: vec2<f32>, theta: vec2<f32>, tau_k: vec4<f32>) -> bool {
    let m = length(zr);
    if (m <= 0.0) {
        return false;
    }
    let ratio_lo = tau_k.z / m;
    let ratio_hi = tau_k.w / m;
    var x_k_lo = 0.0;
    if (ratio_lo > 1.0) {
        x_k_lo = sqrt(ratio_lo * ratio_lo - 1.0);
    }
    if (ratio_hi < 1.0) {
        return false;
    }
    let x_k_hi = sqrt(ratio_hi * ratio_hi - 1.0);
    let xa = max(tau_k.x, x_k_lo);
    let xb = min(tau_k.y, x_k_hi);
    if (xb < xa) {
        return false;
    }
    let atan_a = atan(xa);
    let atan_b = atan(xb);
    let lo_angle = -(atan2(zr.y, zr.x) + atan_b);
    let width = max(atan_b - atan_a, 0.0);
    return arcs_overlap(lo_angle, width, theta.x, theta.y);
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let dx = dpdx(in.zr);
    let dy = dpdy(in.zr);
    var covered = 0.0;
    var samples = 1.0;
    if (u.header.y > 1.5) {
        // Rotated-grid supersampling, 4 points per fragment.
        samples = 4.0;
        let offsets = array<vec2<f32>, 4>(
            vec2<f32>(-0.375, -0.125), vec2<f32>(0.125, -0.375),
            vec2<f32>(0.375, 0.125), vec2<f32>(-0.125, 0.375),
        );
        for (var i = 0u; i < 4u; i = i + 1u) {
            let p = in.zr + offsets[i].x * dx + offsets[i].y * dy;
            if (inside(p, in.theta.xy, in.tau_k)) {
                covered = covered + 1.0;
            }
        }
    } else if (inside(in.zr, in.theta.xy, in.tau_k)) {
        covered = 1.0;
    }
    return in.color * (covered / samples);
}
