//! The controller plane under a user's hands (egui_kittest pointer events): the design point
//! pressed, dragged and released moves the gains and every verdict to what the library says
//! for that controller; the lambda slider puts it back on the IMC-PD line; the hover readout
//! is the gain ray's robust gain margin; a snapshot of the view with what it shows asserted.
//! The region of robust controllers is a job started by the view (its progress shown on the
//! first frame), gives the library's region of the design's plane, is kept while the point is
//! dragged, and is computed again for another plane and for another family.

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use robust_servo_app::RobustServoApp;
use robust_servo_app::derived::{REGION_RAYS, RegionState};
use robust_servo_app::panels::Edit;
use robust_servo_app::panels::plane::LEGEND;
use robust_servo_app::panels::plane::{PlaneFrame, design_point, margin_text};
use robust_servo_app::platform::RectSink;
use robust_servo_app::session::{Design, Session, View};
use robust_servo_core::analysis::{Plane, Verdict, analyse_controller, gain_ray, region};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::{Controller, Family, ImcPd};

/// The two window sizes the view is driven at, points.
const SIZES: [(f32, f32); 2] = [(1280.0, 800.0), (1024.0, 768.0)];

fn plane_session() -> Session {
    Session {
        view: View::Plane,
        ..Session::default()
    }
}

pub(crate) fn harness_at(
    session: Session,
    size: (f32, f32),
    wgpu: bool,
) -> (Harness<'static, RobustServoApp>, RectSink) {
    let builder = Harness::builder().with_size(egui::vec2(size.0, size.1));
    let builder = if wgpu { builder.wgpu() } else { builder };
    let mut h = builder.build_eframe(move |cc| RobustServoApp::with_creation_context(cc, session));
    let sink = RectSink::install(&h.ctx);
    h.run();
    h.run();
    (h, sink)
}

/// The plane's frame as the last frame drew it.
pub(crate) fn frame(h: &Harness<'static, RobustServoApp>, sink: &RectSink) -> PlaneFrame {
    let rects = sink.take();
    let rect = rects
        .iter()
        .find(|(n, _)| *n == "plane_plot")
        .unwrap_or_else(|| panic!("the plane was not drawn: {rects:?}"))
        .1;
    let app = h.state();
    PlaneFrame::new(app.session(), app.derived(), rect)
}

/// Presses at `from`, moves to `to` in ten steps, releases there.
pub(crate) fn drag(h: &mut Harness<'static, RobustServoApp>, from: egui::Pos2, to: egui::Pos2) {
    h.drag_at(from);
    h.step();
    for i in 1..=10 {
        h.hover_at(from + (to - from) * (i as f32 / 10.0));
        h.step();
    }
    h.drop_at(to);
    h.run();
}

/// The verdicts' words in the design panel's rows.
fn verdict_word(v: Verdict) -> &'static str {
    match v {
        Verdict::Robust => "robust",
        Verdict::NotRobust => "not robust",
        Verdict::NominalUnstable => "nominal loop unstable",
    }
}

#[test]
fn dragging_the_point_moves_the_gains_and_the_verdicts_to_the_library_s() {
    let plant = Family::table2().uncertain_plant();
    for size in SIZES {
        let (mut h, sink) = harness_at(plane_session(), size, false);
        // Two targets: half the gains of lambda_min (CDT) on the IMC line's side, robust; and
        // twice them, not robust.
        for (share, want_robust) in [(0.5, true), (2.0, false)] {
            let f = frame(&h, &sink);
            let limit = h.state().derived().imc_line.lambda_min_cdt.unwrap();
            let from = f.to_screen(design_point(h.state().session(), h.state().derived()));
            let to = f.to_screen([limit[0] * share, limit[1] * share * 0.8]);
            drag(&mut h, from, to);
            let app = h.state();
            assert!(app.error.is_none(), "{size:?}: {:?}", app.error);
            let Design::Free(free) = app.session().design else {
                panic!(
                    "{size:?}: the drag left the design at {:?}",
                    app.session().design
                );
            };
            // The point is where the pointer let go (the frame's own inverse, within a
            // hundredth of a point's worth of gain).
            let want = f.from_screen(to);
            let per_pt = [
                (f.x_range[1] - f.x_range[0]) / f64::from(f.plot.width()),
                (f.y_range[1] - f.y_range[0]) / f64::from(f.plot.height()),
            ];
            assert!(
                (free.controller().kp() - want[0]).abs() <= 0.01 * per_pt[0]
                    && (free.controller().kd() - want[1]).abs() <= 0.01 * per_pt[1],
                "{size:?}: {free:?} vs {want:?}"
            );
            // The readouts show those gains.
            for text in [
                format!("Kp = {:.4}", free.controller().kp()),
                format!("Kd (s) = {:.4}", free.controller().kd()),
            ] {
                assert!(h.query_by_label(&text).is_some(), "{size:?}: no {text}");
            }
            // The verdicts are the library's for that controller, and the panel says them.
            let c = Controller::pd(free.controller().kp(), free.controller().kd(), 0.0).unwrap();
            let a = analyse_controller(&plant, &c).unwrap();
            let v = app.derived().verdicts();
            assert_eq!(
                (v.nominal_stable, v.disk, v.cdt),
                (a.verdicts.nominal_stable, a.verdicts.disk, a.verdicts.cdt),
                "{size:?}"
            );
            assert_eq!(v.cdt.is_robust(), want_robust, "{size:?}: {c:?}");
            assert_eq!(app.derived().analysis.peaks, a.peaks);
            let worst = a.worst_member(&plant, None).unwrap();
            assert_eq!(app.derived().worst, Some(worst));
            let shown: Vec<_> = h.query_all_by_label(verdict_word(a.verdicts.cdt)).collect();
            assert!(
                !shown.is_empty(),
                "{size:?}: the CDT's verdict is not shown"
            );
            // The value set at w is the controller's.
            let at = robust_servo_core::analysis::FrequencyAnalysis::with_controller(
                &plant,
                &c,
                app.session().omega_rad_s,
            );
            assert_eq!(app.derived().at_omega, at);
        }
    }
}

/// A design point far outside the family's box (as a share link or a session file can place
/// it) is in view: the box doubles on each axis until the point lies inside with a fifth to
/// spare. The point dragged past the plot's edge stops at the edge of the frame it was pressed
/// in (the plane does not rescale under the pointer); a point held at the edge of the
/// family's own box leaves the box as it is.
#[test]
fn a_point_placed_outside_the_box_is_in_view_and_drags_in_its_frame() {
    use robust_servo_app::session::FreeController;
    use robust_servo_core::model::ControllerKind;
    for size in SIZES {
        let (h0, sink0) = harness_at(plane_session(), size, false);
        let home = frame(&h0, &sink0);
        let limit = h0.state().derived().imc_line.lambda_min_cdt.unwrap();
        // 7 and 3 times the gains of lambda_min (CDT); the box is 2.5 times them.
        let far = [7.0 * limit[0], 3.0 * limit[1]];
        let session = Session {
            design: Design::Free(
                FreeController::new(ControllerKind::Pd, far[0], 0.0, far[1], 0.0).unwrap(),
            ),
            ..plane_session()
        };
        let (mut h, sink) = harness_at(session, size, false);
        let f = frame(&h, &sink);
        assert_eq!(f.x_range[1] / home.x_range[1], 4.0, "{size:?}: {f:?}");
        assert_eq!(f.y_range[1] / home.y_range[1], 2.0, "{size:?}: {f:?}");
        assert_eq!(f.clamp(far), far, "{size:?}: the point is inside");
        let at = f.to_screen(far);
        assert!(f.plot.contains(at), "{size:?}: {at:?} in {:?}", f.plot);
        // Pressed on it, dragged past the right edge, released there.
        let past = egui::pos2(f.plot.right() + 60.0, at.y);
        drag(&mut h, at, past);
        let Design::Free(moved) = h.state().session().design else {
            panic!("{size:?}: {:?}", h.state().session().design);
        };
        assert_eq!(
            moved.controller().kp(),
            f.x_range[1],
            "{size:?}: held at the edge"
        );
        let after = frame(&h, &sink);
        assert!(after.x_range[1] >= f.x_range[1], "{size:?}: {after:?}");
        assert!(
            after
                .plot
                .contains(after.to_screen([moved.controller().kp(), moved.controller().kd()]))
        );

        // The family's own box: the point dragged past its right edge stays at the edge,
        // and the box is the same after the release.
        let (mut h, sink) = (h0, sink0);
        let from = home.to_screen(design_point(h.state().session(), h.state().derived()));
        drag(&mut h, from, egui::pos2(home.plot.right() + 60.0, from.y));
        let Design::Free(moved) = h.state().session().design else {
            panic!("{size:?}: {:?}", h.state().session().design);
        };
        assert_eq!(moved.controller().kp(), home.x_range[1], "{size:?}");
        assert_eq!(frame(&h, &sink), home, "{size:?}");
    }
}

#[test]
fn a_press_away_from_the_point_does_not_move_it() {
    let (mut h, sink) = harness_at(plane_session(), SIZES[0], false);
    let f = frame(&h, &sink);
    let at = f.to_screen(design_point(h.state().session(), h.state().derived()));
    let away = at + egui::vec2(80.0, -60.0);
    drag(&mut h, away, away + egui::vec2(40.0, 0.0));
    assert_eq!(h.state().session().design, Design::ImcPd);
}

#[test]
fn the_lambda_slider_moves_the_point_onto_the_imc_line() {
    for size in SIZES {
        let (mut h, sink) = harness_at(plane_session(), size, false);
        let f = frame(&h, &sink);
        let from = f.to_screen(design_point(h.state().session(), h.state().derived()));
        drag(&mut h, from, from + egui::vec2(60.0, 30.0));
        assert!(matches!(h.state().session().design, Design::Free(_)));
        // A click on the lambda slider, 70 % along.
        let rect = h
            .get_by_role_and_label(egui::accesskit::Role::Slider, "lambda")
            .rect();
        let spot = egui::pos2(rect.left() + 0.7 * rect.width(), rect.center().y);
        h.drag_at(spot);
        h.step();
        h.drop_at(spot);
        h.run();
        let app = h.state();
        assert_eq!(app.session().design, Design::ImcPd, "{size:?}");
        let imc = ImcPd::design(
            &app.session().family.uncertain_plant().nominal(),
            app.session().lambda_s,
        )
        .unwrap();
        let p = design_point(app.session(), app.derived());
        assert_eq!(p, [imc.kc(), imc.kc() * imc.td_s()], "{size:?}");
        assert!(h.query_by_label(&format!("Kp = {:.4}", imc.kc())).is_some());
        // The lambda path's own numbers: the curves of the family's cache.
        assert_eq!(
            app.derived().curves,
            app.derived().search.cache().curves(app.session().lambda_s)
        );
    }
}

#[test]
fn the_hover_readout_is_the_gain_ray_s() {
    let plant = Family::table2().uncertain_plant();
    for size in SIZES {
        let (mut h, sink) = harness_at(plane_session(), size, false);
        let f = frame(&h, &sink);
        for rel in [(0.3, 0.6), (0.8, 0.2)] {
            let pos = egui::pos2(
                f.plot.left() + rel.0 * f.plot.width(),
                f.plot.top() + rel.1 * f.plot.height(),
            );
            h.hover_at(pos);
            h.run();
            let p = f.from_screen(pos);
            let c = Controller::pd(p[0], p[1], 0.0).unwrap();
            let margin = gain_ray(&plant, &c).unwrap().margin();
            let want = margin_text(&Ok(margin));
            assert!(
                h.query_by_label_contains(&want).is_some(),
                "{size:?}: no readout {want:?}"
            );
            assert!(margin.plant.is_some(), "a worst member on the boundary");
        }
    }
}

/// Every text the last frame paints where it can be seen.
fn painted_texts(h: &Harness<'static, RobustServoApp>) -> Vec<String> {
    fn collect(shape: &egui::Shape, clip: egui::Rect, out: &mut Vec<String>) {
        match shape {
            egui::Shape::Text(t) if clip.intersects(t.visual_bounding_rect()) => {
                out.push(t.galley.text().to_string());
            }
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| collect(s, clip, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    for c in &h.output().shapes {
        collect(&c.shape, c.clip_rect, &mut out);
    }
    out
}

#[test]
fn snapshot_plane_after_a_drag() {
    let (mut h, sink) = harness_at(plane_session(), SIZES[0], true);
    wait_for_region(&mut h);
    let f = frame(&h, &sink);
    let limit = h.state().derived().imc_line.lambda_min_cdt.unwrap();
    let from = f.to_screen(design_point(h.state().session(), h.state().derived()));
    // Snap the target to whole points: the snapshot's point lands on the same pixels.
    let to = f.to_screen([limit[0] * 0.6, limit[1] * 0.5]).round();
    drag(&mut h, from, to);
    h.run();
    crate::snapshots::mask_timing(&mut h);
    // What the view shows: the IMC line's ticks and both lambda_min, the axes' names, the
    // gains and the verdict of the point.
    let texts = painted_texts(&h);
    for want in [
        "lambda_min CDT",
        "lambda_min disk",
        "Kp",
        "Kd (s)",
        "lambda 0.2",
    ] {
        assert!(
            texts.iter().any(|t| t == want),
            "the frame does not show {want:?}: {texts:?}"
        );
    }
    let Design::Free(free) = h.state().session().design else {
        panic!("not moved");
    };
    assert!(
        h.query_by_label(&format!("Kp = {:.4}", free.controller().kp()))
            .is_some()
    );
    assert!(h.query_by_label("Free PD design").is_some());
    assert!(h.state().derived().verdicts().cdt.is_robust());
    h.snapshot("plane_free_pd_after_drag");
}

/// Steps the app until the region of its current plane is in and no region job runs (at most
/// 5 minutes); a failed region fails the test.
pub(crate) fn wait_for_region(h: &mut Harness<'static, RobustServoApp>) {
    let start = std::time::Instant::now();
    loop {
        let app = h.state();
        if let Some(RegionState::Failed(e)) = app.derived().region_state() {
            panic!("the region failed: {e}");
        }
        if app.derived().current_region().is_some() && !app.region_jobs.busy() {
            break;
        }
        assert!(
            start.elapsed().as_secs() < 300,
            "the region should come within 5 minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.step();
    }
    h.run();
}

#[test]
fn the_region_is_a_job_that_a_drag_keeps_and_a_plane_or_family_change_renews() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(move |cc| RobustServoApp::with_creation_context(cc, plane_session()));
    let sink = RectSink::install(&h.ctx);
    h.step();
    // The first frame started the job and says how far it is.
    assert!(h.state().region_jobs.busy());
    assert!(matches!(
        h.state().derived().region_state(),
        Some(RegionState::Computing { .. })
    ));
    assert!(
        painted_texts(&h)
            .iter()
            .any(|t| t.starts_with("Computing the region of robust controllers: ")),
        "no progress on the plane"
    );
    wait_for_region(&mut h);
    // The library's region of the PD plane over Table 2's box, with its legend.
    let plant = Family::table2().uncertain_plant();
    let cancel = CancelToken::new();
    let pd = region(&plant, &Plane::pd(0.0), REGION_RAYS, &cancel).unwrap();
    let (got, _, generation) = h.state().derived().current_region().unwrap();
    assert_eq!(*got, pd);
    let texts = painted_texts(&h);
    for want in LEGEND {
        assert!(texts.iter().any(|t| t == want), "no legend row {want:?}");
    }
    // Dragging the point (within the plane) starts no job and keeps the region.
    let f = frame(&h, &sink);
    let from = f.to_screen(design_point(h.state().session(), h.state().derived()));
    drag(&mut h, from, from + egui::vec2(-70.0, 40.0));
    assert!(matches!(h.state().session().design, Design::Free(_)));
    assert!(!h.state().region_jobs.busy(), "a drag started a region job");
    let (_, _, after) = h.state().derived().current_region().expect("kept");
    assert_eq!(after, generation, "the drag recomputed the region");
    // The PI plane: its own region.
    h.get_by_label("PI (Kp, Ki)").click();
    // The click's edit applies at the end of its frame; the next frame starts the job.
    h.step();
    h.step();
    assert!(matches!(
        h.state().derived().region_state(),
        Some(RegionState::Computing { .. })
    ));
    wait_for_region(&mut h);
    let pi = region(&plant, &Plane::pi(), REGION_RAYS, &cancel).unwrap();
    assert_eq!(*h.state().derived().current_region().unwrap().0, pi);
    // Another family: the region of its box (in the PI plane still).
    let family = Family::from_csv_str(
        "label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\nc,2.6,0.2,0.1\n",
        "three.csv",
    )
    .unwrap();
    h.state_mut().apply(Edit::SetFamily(family.clone()));
    h.step();
    wait_for_region(&mut h);
    let other = region(
        &family.uncertain_plant(),
        &Plane::pi(),
        REGION_RAYS,
        &cancel,
    )
    .unwrap();
    assert_eq!(*h.state().derived().current_region().unwrap().0, other);
    assert_ne!(other, pi);
}
