//! Coverage test of the wgpu value-set fill: the fill is rendered offscreen and compared
//! pixel by pixel with an exact membership oracle (tests/common:
//! `in_value_set_by_tau_interval`), written independently of the library's `ValueSet::contains`: intersection over union >= 0.98 at several w, including
//! frequencies where the set wraps around the origin (w (theta+ - theta-) > 2 pi).
//!
//! Oracle (reference notes): z is in V(jw) iff for some tau in [tau-, tau+] the number
//! r = z jw (1 + j w tau) / c(jw) has |r| in [K-, K+] and arg r = -w theta (mod 2 pi) for some
//! theta in [theta-, theta+]. With a = z jw / c(jw): |r| = |a| sqrt(1 + (w tau)^2) gives the
//! tau interval directly; arg r = arg a + atan(w tau) then sweeps [phi0, phi1], and the test
//! is whether some integer k puts [-w theta+, -w theta-] + 2 pi k across [phi0, phi1].

use crate::common;
use eframe::egui;
use num_complex::Complex64;
use robust_servo_app::render::offscreen::Offscreen;
use robust_servo_app::render::valueset_fill::FillParams;
use robust_servo_app::render::valueset_fill::{FillCallback, FillItem, NyquistWindow};
use robust_servo_core::analysis::ValueSet;
use robust_servo_core::model::{Family, ImcPd};
use std::f64::consts::PI;

const SIZE_PX: u32 = 480;

/// Renders one value set filling most of a square frame; returns (gpu mask, oracle mask).
fn render(offscreen: &Offscreen, w: f64) -> (Vec<bool>, Vec<bool>, (i64, i64)) {
    let plant = Family::table2().uncertain_plant();
    let c = ImcPd::design(&plant.nominal(), 0.265).unwrap();
    let vs = ValueSet::new(&plant, &c, w);
    let params = FillParams::new(&vs, robust_servo_app::derived::value_set_bbox(&vs));
    let span = params.bbox_max - params.bbox_min;
    let half = 0.55 * span.re.max(span.im);
    let center = (params.bbox_min + params.bbox_max) * 0.5;
    let window = NyquistWindow {
        center,
        half_extent_re: half,
        half_extent_im: half,
    };
    let item = FillItem {
        params,
        color: egui::Color32::WHITE,
    };
    let ctx = egui::Context::default();
    let input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(SIZE_PX as f32, SIZE_PX as f32),
        )),
        ..Default::default()
    };
    let mut out = ctx.run_ui(input, |ui| {
        let rect = ui.ctx().content_rect();
        ui.painter()
            .add(FillCallback::paint_callback(rect, 99, &[item], &window));
    });
    let frame = offscreen
        .render(&ctx, &mut out, eframe::egui_wgpu::wgpu::Color::TRANSPARENT)
        .expect("rendered");
    assert_eq!((frame.width, frame.height), (SIZE_PX, SIZE_PX));
    let upp = 2.0 * half / f64::from(SIZE_PX);
    let mut gpu = Vec::new();
    let mut exact = Vec::new();
    for py in 0..SIZE_PX {
        for px in 0..SIZE_PX {
            let i = ((py * SIZE_PX + px) * 4 + 3) as usize;
            gpu.push(frame.rgba[i] >= 128);
            let z = Complex64::new(
                center.re + (f64::from(px) + 0.5 - f64::from(SIZE_PX) / 2.0) * upp,
                center.im - (f64::from(py) + 0.5 - f64::from(SIZE_PX) / 2.0) * upp,
            );
            exact.push(common::in_value_set_by_tau_interval(&plant, &c, w, z));
        }
    }
    let origin_px = (
        ((0.0 - center.re) / upp + f64::from(SIZE_PX) / 2.0).floor() as i64,
        ((center.im - 0.0) / upp + f64::from(SIZE_PX) / 2.0).floor() as i64,
    );
    (gpu, exact, origin_px)
}

#[test]
fn fill_matches_the_exact_membership_oracle() {
    let offscreen = Offscreen::new().expect("a wgpu adapter (lavapipe is enough)");
    let theta_width = {
        let q = Family::table2().param_box();
        q.theta().width()
    };
    for w in [0.5, 2.0, 5.0, 13.0, 40.0, 100.0, 120.0, 250.0] {
        let (gpu, exact, (ox, oy)) = render(&offscreen, w);
        let inter = gpu.iter().zip(&exact).filter(|(a, b)| **a && **b).count();
        let union = gpu.iter().zip(&exact).filter(|(a, b)| **a || **b).count();
        let area = exact.iter().filter(|b| **b).count();
        assert!(area > 2000, "w = {w}: the set covers {area} pixels only");
        let iou = inter as f64 / union as f64;
        let wraps = w * theta_width > 2.0 * PI;
        eprintln!("w = {w:6.1} rad/s: IoU = {iou:.5} over {area} px (wraps: {wraps})");
        assert!(iou >= 0.98, "w = {w}: IoU {iou} < 0.98");
        if wraps {
            // A wrapped set surrounds the origin: along the origin's row and column the GPU
            // fill is present on both sides, and absent at the origin itself.
            let n = i64::from(SIZE_PX);
            assert!(
                (0..n).contains(&ox) && (0..n).contains(&oy),
                "origin in the frame"
            );
            let at = |x: i64, y: i64| gpu[(y * n + x) as usize];
            assert!(!at(ox, oy), "w = {w}: the hole at the origin");
            assert!(
                (0..ox).any(|x| at(x, oy)) && (ox + 1..n).any(|x| at(x, oy)),
                "w = {w}: left and right"
            );
            assert!(
                (0..oy).any(|y| at(ox, y)) && (oy + 1..n).any(|y| at(ox, y)),
                "w = {w}: above and below"
            );
        }
    }
}
