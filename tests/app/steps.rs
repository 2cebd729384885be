//! The step-response view: the worst member's step in the raw view (cut at the plot's edge
//! and marked where it diverges), the band toggle, the metrics against the set point, the
//! plots' keys and legends off the curves' last third, and the margins' colour key.

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use egui_plot::PlotMemory;
use robust_servo_app::RobustServoApp;
use robust_servo_app::derived::{StepsData, StepsState};
use robust_servo_app::panels::curves::CURVES_PLOT_ID;
use robust_servo_app::panels::steps::STEP_PLOT_ID;
use robust_servo_app::platform::RectSink;
use robust_servo_app::session::{Session, View};

/// The two window sizes the layout is checked at, points.
const SIZES: [(f32, f32); 2] = [(1280.0, 800.0), (1024.0, 768.0)];

fn session(lambda_s: f64, view: View, normalised: bool) -> Session {
    let mut s = Session {
        lambda_s,
        view,
        ..Session::default()
    };
    s.options.normalised_steps = normalised;
    s
}

/// The app at a size, with a rectangle sink, two frames run (the plots' memories hold the
/// transform of the frame drawn).
fn harness_at(session: Session, size: (f32, f32)) -> (Harness<'static, RobustServoApp>, RectSink) {
    let mut h = Harness::builder()
        .with_size(egui::vec2(size.0, size.1))
        .build_eframe(move |cc| RobustServoApp::with_creation_context(cc, session));
    let sink = RectSink::install(&h.ctx);
    h.run();
    h.run();
    (h, sink)
}

fn steps(h: &Harness<'static, RobustServoApp>) -> StepsData {
    match &h.state().derived().steps {
        StepsState::Ready(d) => (**d).clone(),
        StepsState::NotAvailable(why) => panic!("no steps: {why}"),
    }
}

fn plot_transform(h: &Harness<'static, RobustServoApp>, id: &str) -> egui_plot::PlotTransform {
    PlotMemory::load(&h.ctx, egui::Id::unique(id))
        .unwrap_or_else(|| panic!("no memory for plot {id}"))
        .transform()
}

fn noted(rects: &[(&'static str, egui::Rect)], name: &str) -> egui::Rect {
    rects
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("{name} was not drawn: {rects:?}"))
        .1
}

/// The screen bounds of the points of every polyline whose x lies in the last third of
/// [x0, x1].
fn last_third_bounds(
    transform: &egui_plot::PlotTransform,
    curves: &[Vec<[f64; 2]>],
    (x0, x1): (f64, f64),
) -> egui::Rect {
    let from = x0 + 2.0 / 3.0 * (x1 - x0);
    let mut r = egui::Rect::NOTHING;
    for p in curves.iter().flatten().filter(|p| p[0] >= from) {
        r.extend_with(transform.position_from_point(&egui_plot::PlotPoint::new(p[0], p[1])));
    }
    assert!(r.is_positive(), "no points in the last third");
    r
}

/// Every curve the step plot draws in the current view, as plot points.
fn step_curves(d: &StepsData, normalised: bool) -> Vec<Vec<[f64; 2]>> {
    let zip = |t: &[f64], y: &[f64], a: f64| -> Vec<[f64; 2]> {
        t.iter().zip(y).map(|(t, y)| [*t, y * a]).collect()
    };
    let view = if normalised {
        &d.normalised_view
    } else {
        &d.raw_view
    };
    let mut out = Vec::new();
    for s in &d.nonlinear {
        let r = s.response.as_ref().unwrap();
        let y = if normalised {
            r.normalised()
        } else {
            r.signals.y_rev.clone()
        };
        out.push(zip(&r.signals.t_s, &y, 1.0));
        let lin = d.linear_nominal.as_ref().unwrap();
        let a = if normalised { 1.0 } else { s.amplitude_rev };
        out.push(zip(&lin.signals.t_s, &lin.signals.y_rev, a));
    }
    out.push(view.worst.clone());
    for b in &view.bands {
        out.push(zip(&d.band_t_s, &b.lo, 1.0));
        out.push(zip(&d.band_t_s, &b.hi, 1.0));
    }
    out
}

/// The lowest and highest value of the stable curves a view shows: the servo's and the
/// linear nominal loop's (scaled to each amplitude in the raw view).
fn stable_extent(d: &StepsData, normalised: bool) -> (f64, f64) {
    let mut curves = step_curves(d, normalised);
    // step_curves: servo and nominal pairs first, then the worst member and the bands.
    curves.truncate(2 * d.nonlinear.len());
    curves
        .iter()
        .flatten()
        .fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])))
}

/// Below lambda_min (CDT) a view draws the worst member's step: whole while it stays within
/// the stable curves' height beyond them, else up to the edge it leaves by; the range never
/// grows past that; the marker sits on the last point drawn. Returns whether it left.
fn assert_diverging_worst(h: &Harness<'static, RobustServoApp>, normalised: bool) -> bool {
    let worst = h.state().derived().worst.expect("a worst member");
    assert!(worst.destabilising, "{worst:?}");
    let d = steps(h);
    let unit = d.worst.as_ref().expect("its step").as_ref().unwrap();
    let view = if normalised {
        &d.normalised_view
    } else {
        &d.raw_view
    };
    let a = if normalised {
        1.0
    } else {
        d.worst_amplitude_rev
    };
    let at = view.worst_diverges_at.expect("marked as diverging");
    assert_eq!(view.worst.last(), Some(&at));
    assert!(
        view.worst
            .iter()
            .all(|p| p[1] >= view.y_min && p[1] <= view.y_max)
    );
    // The range: at most the stable height beyond the stable curves each side, plus headroom.
    let (lo, hi) = stable_extent(&d, normalised);
    let most = 3.0 * (hi - lo) * (1.0 + 2.0 * robust_servo_app::step_view::HEADROOM);
    assert!(view.y_max - view.y_min <= most + 1e-9, "{view:?}");
    assert!(view.y_max >= hi && view.y_min <= lo);
    // Up to where it stops, the polyline is the response itself.
    let response: Vec<[f64; 2]> = unit
        .signals
        .t_s
        .iter()
        .zip(&unit.signals.y_rev)
        .map(|(t, y)| [*t, y * a])
        .collect();
    let n = view.worst.len();
    assert_eq!(view.worst[..n - 1], response[..n - 1]);
    let leaves = response
        .iter()
        .any(|p| p[1] > view.y_max || p[1] < view.y_min);
    assert_eq!(view.worst_leaves_plot, leaves);
    if leaves {
        assert!(
            at[1] == view.y_max || at[1] == view.y_min,
            "{at:?} {view:?}"
        );
    } else {
        assert_eq!(view.worst, response);
    }
    // The plot shows that range (not one blown up by the diverging curve), and the marker's
    // point is inside its frame.
    let transform = plot_transform(h, STEP_PLOT_ID);
    let b = transform.bounds();
    assert!(
        (b.max()[1] - view.y_max).abs() < 1e-9 && (b.min()[1] - view.y_min).abs() < 1e-9,
        "plot bounds {b:?}, view {} .. {}",
        view.y_min,
        view.y_max
    );
    let marker = transform.position_from_point(&egui_plot::PlotPoint::new(at[0], at[1]));
    assert!(transform.frame().expand(0.5).contains(marker), "{marker:?}");
    // The table says it diverges, the key says how.
    assert!(h.query_by_label("diverges").is_some());
    let name = if normalised {
        "worst member (linear)".to_string()
    } else {
        format!("worst member (linear, {a} rev)")
    };
    let key = if leaves {
        format!("{name}: diverges, leaves the plot at t = {:.2} s", at[0])
    } else {
        format!("{name}: diverges (grows through the window)")
    };
    assert!(h.query_by_label(&key).is_some(), "no key entry {key}");
    leaves
}

#[test]
fn the_raw_view_draws_the_worst_member_below_lambda_min_cdt() {
    // lambda = 0.19, just below lambda_min (CDT) = 0.196: its slowly growing swing fits in the
    // plot; at 0.15 it grows out of it and is cut at the edge.
    let (h, _) = harness_at(session(0.19, View::Steps, false), SIZES[0]);
    assert_eq!(steps(&h).worst_amplitude_rev, 1.0);
    assert!(!assert_diverging_worst(&h, false));
    let (h, _) = harness_at(session(0.15, View::Steps, false), SIZES[0]);
    assert!(assert_diverging_worst(&h, false));
    let (h, _) = harness_at(session(0.15, View::Steps, true), SIZES[1]);
    assert!(assert_diverging_worst(&h, true));
}

#[test]
fn above_lambda_min_cdt_the_worst_step_is_drawn_whole() {
    let (h, _) = harness_at(session(0.265, View::Steps, false), SIZES[0]);
    assert!(!h.state().derived().worst.unwrap().destabilising);
    let d = steps(&h);
    let unit = d.worst.as_ref().unwrap().as_ref().unwrap();
    assert!(d.raw_view.worst_diverges_at.is_none());
    assert_eq!(d.raw_view.worst.len(), unit.signals.t_s.len());
    let top = unit.signals.y_rev.iter().cloned().fold(0.0, f64::max) * d.worst_amplitude_rev;
    assert!(d.raw_view.y_max >= top);
    assert!(h.query_by_label("worst member (linear, 1 rev)").is_some());
    assert!(h.query_by_label_contains("diverges").is_none());
}

#[test]
fn the_band_toggle_changes_the_raw_plot() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| {
            RobustServoApp::with_creation_context(cc, session(0.265, View::Steps, false))
        });
    h.run();
    let band_key = "family band (linear)";
    let amplitudes = h.state().session().options.step_amplitudes_rev.len();
    assert!(h.state().session().options.show_linear_band);
    assert_eq!(steps(&h).raw_view.bands.len(), amplitudes);
    assert!(h.query_by_label(band_key).is_some());
    let frame = plot_transform(&h, STEP_PLOT_ID).frame().shrink(2.0);
    let with_band = h.render().expect("rendered");
    h.get_by_label("linear family band").click();
    h.run();
    h.run();
    assert!(!h.state().session().options.show_linear_band);
    assert!(steps(&h).raw_view.bands.is_empty());
    assert!(h.query_by_label(band_key).is_none());
    let without = h.render().expect("rendered");
    // The pixels inside the plot frame differ where the band was filled.
    let ppp = h.ctx.pixels_per_point();
    let mut differing = 0usize;
    for y in (frame.top() * ppp) as u32..(frame.bottom() * ppp) as u32 {
        for x in (frame.left() * ppp) as u32..(frame.right() * ppp) as u32 {
            differing += usize::from(with_band.get_pixel(x, y) != without.get_pixel(x, y));
        }
    }
    assert!(differing > 500, "{differing} px differ");
    h.get_by_label("linear family band").click();
    h.run();
    assert_eq!(steps(&h).raw_view.bands.len(), amplitudes);
}

/// The table's rows: the final value as a fraction of the step and the settling time, as the
/// derived metrics say.
fn assert_table_rows(h: &Harness<'static, RobustServoApp>, want_settled: bool) {
    for s in &steps(h).nonlinear {
        let m = s.response.as_ref().unwrap().metrics;
        assert_eq!(m.settled, want_settled, "{}: {m:?}", s.amplitude_rev);
        let final_text = format!(
            "{:.4} rev, {:.1} %",
            m.final_value_rev,
            100.0 * m.final_fraction
        );
        assert!(h.query_by_label(&final_text).is_some(), "{final_text}");
    }
}

#[test]
fn at_lambda_2_s_the_table_says_not_settled_in_the_window() {
    let (h, _) = harness_at(session(2.0, View::Steps, false), SIZES[0]);
    assert_table_rows(&h, false);
    let d = steps(&h);
    let quarter = d.nonlinear[0].response.as_ref().unwrap();
    assert_eq!(d.nonlinear[0].amplitude_rev, 0.25);
    let y_end = *quarter.signals.y_rev.last().unwrap();
    assert!((y_end - 0.25).abs() > 0.02 * 0.25, "ends at {y_end}");
    // Three servo rows and the linear nominal loop's: none settles in 2.5 s.
    let rows = h.query_all_by_label("not settled in the window").count();
    assert!(rows >= 4, "{rows} rows");
}

#[test]
fn at_lambda_20_s_the_final_value_is_a_small_fraction_of_the_step() {
    let (h, _) = harness_at(session(20.0, View::Steps, false), SIZES[0]);
    assert_table_rows(&h, false);
    let m = steps(&h).nonlinear[0].response.as_ref().unwrap().metrics;
    assert!(m.final_fraction < 0.5, "{m:?}");
}

#[test]
fn at_the_papers_design_the_table_shows_settling_times() {
    let (h, _) = harness_at(session(0.265, View::Steps, false), SIZES[0]);
    assert_table_rows(&h, true);
    for s in &steps(&h).nonlinear {
        let m = s.response.as_ref().unwrap().metrics;
        let t = m.settling_time_s.unwrap();
        assert!(t < 2.5);
        assert!(h.query_all_by_label(&format!("{t:.3} s")).count() >= 1);
    }
}

#[test]
fn the_step_key_stays_off_the_curves_last_third() {
    for size in SIZES {
        for normalised in [false, true] {
            for lambda_s in [0.265, 0.19] {
                let (h, sink) = harness_at(session(lambda_s, View::Steps, normalised), size);
                let rects = sink.take();
                let key = noted(&rects, "steps_key");
                let transform = plot_transform(&h, STEP_PLOT_ID);
                let d = steps(&h);
                let t = &d.nonlinear[0].response.as_ref().unwrap().signals.t_s;
                let span = (t[0], *t.last().unwrap());
                let last = last_third_bounds(&transform, &step_curves(&d, normalised), span);
                assert!(
                    !key.intersects(last),
                    "{size:?}, normalised {normalised}, lambda {lambda_s}: key {key:?} over {last:?}"
                );
                assert!(transform.frame().intersects(last));
            }
        }
    }
}

#[test]
fn the_curve_legend_stays_off_the_curves_last_third() {
    for size in SIZES {
        let mut s = session(0.265, View::Curves, false);
        s.options.show_l_curve = true;
        s.options.show_t0_curve = true;
        let (h, _) = harness_at(s, size);
        let transform = plot_transform(&h, CURVES_PLOT_ID);
        let frame = transform.frame();
        // The legend's entries: checkboxes drawn inside the plot frame.
        let names = ["|T0| l (disk)", "k_N (CDT)", "l(w)", "|T0|", "unity", "w"];
        let mut legend = egui::Rect::NOTHING;
        for n in h.get_all_by_role(egui::accesskit::Role::CheckBox) {
            let label = n.accesskit_node().label().unwrap_or_default();
            if names.contains(&label.as_str()) && frame.contains_rect(n.rect()) {
                legend = legend.union(n.rect());
            }
        }
        assert!(legend.is_positive(), "{size:?}: no legend entries found");
        let d = &h.state().derived();
        let (w_lo, w_hi) = d.omega_range_rad_s();
        let curves: Vec<Vec<[f64; 2]>> = [
            |p: &robust_servo_core::analysis::CurvePoint| p.t0_l,
            |p: &robust_servo_core::analysis::CurvePoint| p.k_n,
            |p: &robust_servo_core::analysis::CurvePoint| p.l_mult,
            |p: &robust_servo_core::analysis::CurvePoint| p.t0_abs,
        ]
        .iter()
        .map(|f| {
            d.curves
                .points
                .iter()
                .filter(|p| p.omega_rad_s >= w_lo && p.omega_rad_s <= w_hi)
                .map(|p| [p.omega_rad_s.log10(), f(p)])
                .collect()
        })
        .collect();
        let last = last_third_bounds(&transform, &curves, (w_lo.log10(), w_hi.log10()));
        let last = last.intersect(*frame);
        assert!(
            !legend.intersects(last),
            "{size:?}: legend {legend:?} over {last:?}"
        );
    }
}

#[test]
fn the_margins_have_a_colour_key() {
    let (h, _) = harness_at(session(0.265, View::Overview, false), SIZES[1]);
    let rules = robust_servo_app::panels::worst::margin_rules();
    assert_eq!(rules, "GM >= 2, PM >= 45 deg, DM > 0, Ms <= 2, Mt <= 1.5");
    let key = h.get_by_label(&rules);
    let green = h.get_by_label("green");
    let red = h.get_by_label("red");
    // Under the margins' table (its last row is Mt), on screen.
    let mt = h.get_by_label("Mt");
    assert!(green.rect().top() >= mt.rect().bottom() - 0.5);
    assert!(key.rect().top() >= mt.rect().bottom() - 0.5 && red.rect().is_positive());
    assert!(h.ctx.content_rect().contains_rect(key.rect()));
}

#[test]
fn the_normalised_box_redraws_without_recomputing() {
    // Both views are computed with the step responses: switching views recomputes nothing.
    let mut h = harness_at(session(0.19, View::Steps, false), SIZES[0]).0;
    let before = steps(&h);
    h.get_by_label("normalised").click();
    h.run();
    assert!(h.state().session().options.normalised_steps);
    let after = steps(&h);
    assert_eq!(after.normalised_view, before.normalised_view);
    assert_eq!(after.raw_view, before.raw_view);
    let mut derived = robust_servo_app::derived::Derived::new(h.state().session()).unwrap();
    let mut s = h.state().session().clone();
    s.options.normalised_steps = false;
    assert!(!derived.update(&s).unwrap(), "nothing to recompute");
    // The normalised view draws the worst member's unit step.
    h.run();
    assert_diverging_worst(&h, true);
}

/// A free design point in the session, the step view open.
fn free_session(free: robust_servo_app::session::FreeController) -> Session {
    Session {
        design: robust_servo_app::session::Design::Free(free),
        view: View::Steps,
        ..Session::default()
    }
}

#[test]
fn a_free_design_point_s_steps_are_the_core_s_simulation_of_it() {
    use robust_servo_app::derived::{STEP_DURATION_S, STEP_SEED};
    use robust_servo_app::session::FreeController;
    use robust_servo_core::analysis::analyse_controller;
    use robust_servo_core::model::ControllerKind;
    use robust_servo_core::sim::{
        Integration, ResponseBand, ServoParams, simulate_step_linear_controller,
        simulate_step_nonlinear_controller,
    };
    let plant = robust_servo_core::model::Family::table2().uncertain_plant();
    // A gentle PI, and a PD at three times the gains of lambda_min (CDT) with Kd/Kp below tau0,
    // which is not robust (its worst member diverges).
    for free in [
        FreeController::new(ControllerKind::Pi, 0.5, 0.2, 0.0, 0.0).unwrap(),
        FreeController::new(ControllerKind::Pd, 6.0, 0.0, 1.1, 0.0).unwrap(),
    ] {
        // Opened with the design in the session, and set by the edit a plane drag emits from
        // the IMC-PD.
        let (opened, _) = harness_at(free_session(free), SIZES[0]);
        let (mut h, _) = harness_at(session(0.265, View::Steps, false), SIZES[0]);
        h.state_mut()
            .apply(robust_servo_app::panels::Edit::SetDesign(
                robust_servo_app::session::Design::Free(free),
            ));
        h.run();
        let (d_opened, d_edited) = (steps(&opened), steps(&h));
        assert_eq!(d_opened.nonlinear.len(), d_edited.nonlinear.len());
        for (a, b) in d_opened.nonlinear.iter().zip(&d_edited.nonlinear) {
            assert_eq!(a.response, b.response);
        }
        assert_eq!(d_opened.raw_view, d_edited.raw_view);
        let app = h.state();
        assert!(app.error.is_none(), "{:?}", app.error);
        let d = steps(&h);
        let c = free.controller();
        let servo = ServoParams::default();
        for s in &d.nonlinear {
            let want = simulate_step_nonlinear_controller(
                &servo,
                &c,
                s.amplitude_rev,
                STEP_DURATION_S,
                STEP_SEED,
            );
            assert_eq!(s.response, want, "{free:?} at {} rev", s.amplitude_rev);
        }
        // The nominal at the display's fineness, within 5e-6 of the accurate integration.
        let nominal = simulate_step_linear_controller(
            &plant.nominal(),
            &c,
            1.0,
            STEP_DURATION_S,
            Integration::Display,
        );
        assert_eq!(d.linear_nominal, nominal);
        let accurate = simulate_step_linear_controller(
            &plant.nominal(),
            &c,
            1.0,
            STEP_DURATION_S,
            Integration::Accurate,
        )
        .unwrap();
        let shown = d.linear_nominal.as_ref().unwrap();
        for (a, b) in accurate.signals.y_rev.iter().zip(&shown.signals.y_rev) {
            assert!((a - b).abs() < 5e-6, "{free:?}: {a} against {b}");
        }
        // The family band (shown by default) and the worst member, under the same controller.
        let members: Vec<_> = robust_servo_core::model::Family::table2()
            .members()
            .iter()
            .map(|m| {
                simulate_step_linear_controller(
                    &m.params,
                    &c,
                    1.0,
                    STEP_DURATION_S,
                    Integration::Display,
                )
                .unwrap()
            })
            .collect();
        let band = ResponseBand::of(&members);
        assert_eq!((&d.band_lo, &d.band_hi), (&band.lo_rev, &band.hi_rev));
        let a = analyse_controller(&plant, &c).unwrap();
        let worst = a.worst_member(&plant, None).unwrap();
        let worst_step = simulate_step_linear_controller(
            &worst.plant,
            &c,
            1.0,
            STEP_DURATION_S,
            Integration::Accurate,
        );
        assert_eq!(d.worst.as_ref(), Some(&worst_step));
        assert_eq!(worst.destabilising, !a.verdicts.cdt.is_robust());
        // The panel: its title names the controller, the table shows the servo's metrics, and
        // no notice says the steps are not simulated.
        let title = format!(
            "Step responses under {} Kp = {:.4}, Ki = {:.4} 1/s, Kd = {:.4} s, Tf = {:.4} s",
            free.kind().name().to_uppercase(),
            free.controller().kp(),
            free.controller().ki(),
            free.controller().kd(),
            free.controller().tf_s()
        );
        assert!(h.query_by_label(&title).is_some(), "no title {title}");
        let first = d.nonlinear[0].response.as_ref().unwrap();
        let overshoot = format!("{:.2} %", first.metrics.overshoot_pct);
        assert!(
            h.query_all_by_label(&overshoot).next().is_some(),
            "no {overshoot}"
        );
        assert!(
            h.query_all_by_label_contains("no simulation")
                .next()
                .is_none()
        );
        if worst.destabilising {
            assert!(h.query_by_label("diverges").is_some());
        }
    }
}
