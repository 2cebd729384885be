//! Presentation mode on a projector (1280 x 800 and 1024 x 768 pixels, the projector theme, the
//! built-in lesson open): every step of the lesson, reached by Page Down as a lecturer does,
//! is checked from the frame's own widget rectangles and painted shapes: no two interactive
//! widgets overlap, every widget lies in the window (or in a scroll area's viewport), no text
//! is under 14 px, the Overview's plots are at least 300 px on their short side at
//! 1280 x 800, and no legend covers a curve's last third. The scale applies in the frame after
//! the P key; a few snapshots at both sizes, with what they show asserted.

use eframe::egui::{self, Pos2, Rect, Shape};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use robust_servo_app::panels::{Edit, palette};
use robust_servo_app::platform::RectSink;
use robust_servo_app::session::{Session, ThemeChoice, View};
use robust_servo_app::{PRESENTATION_MIN_TEXT_PX, PRESENTATION_ZOOM, RobustServoApp};
use robust_servo_core::lesson::{LessonId, builtin};

/// The projectors' sizes, physical pixels.
const SIZES_PX: [(f32, f32); 2] = [(1280.0, 800.0), (1024.0, 768.0)];
/// The Overview's plots at 1280 x 800: at least this on their short side, physical pixels.
const OVERVIEW_MIN_PLOT_PX: f32 = 300.0;

fn presenting_session() -> Session {
    let mut s = Session {
        theme: ThemeChoice::Projector,
        ..Session::default()
    };
    s.options.presentation = true;
    s
}

/// The app presenting on a projector of `size_px` (its window in points is that over the
/// zoom, as a native window reports it), with a rectangle sink, at the lesson's first step.
fn projector(size_px: (f32, f32), wgpu: bool) -> (Harness<'static, RobustServoApp>, RectSink) {
    let session = presenting_session();
    let size_pt = egui::vec2(size_px.0, size_px.1) / PRESENTATION_ZOOM;
    let builder = Harness::builder().with_size(size_pt);
    let builder = if wgpu { builder.wgpu() } else { builder };
    let mut h = builder.build_eframe(move |cc| RobustServoApp::with_creation_context(cc, session));
    let sink = RectSink::install(&h.ctx);
    h.state_mut().apply(Edit::GoToLessonStep {
        lesson_id: LessonId::paper(),
        step: 0,
    });
    h.run();
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    (h, sink)
}

/// The noted rectangle `name` of the last frames.
fn noted(rects: &[(&'static str, Rect)], name: &str) -> Option<Rect> {
    rects.iter().find(|(n, _)| *n == name).map(|(_, r)| *r)
}

/// Every text the frame painted: its size in physical pixels, its clip rectangle and text.
fn painted_texts(h: &Harness<'static, RobustServoApp>) -> Vec<(f32, Rect, String)> {
    fn walk(shape: &Shape, clip: Rect, ppp: f32, out: &mut Vec<(f32, Rect, String)>) {
        match shape {
            Shape::Vec(v) => v.iter().for_each(|s| walk(s, clip, ppp, out)),
            Shape::Text(t) => {
                let job = &t.galley.job;
                for section in &job.sections {
                    let text = &job.text[section.byte_range.start.0..section.byte_range.end.0];
                    if text.trim().is_empty() {
                        continue;
                    }
                    let rect = t.galley.rect.translate(t.pos.to_vec2());
                    if !rect.intersects(clip) {
                        continue; // clipped away whole (scrolled out of a viewport)
                    }
                    out.push((section.format.font_id.size * ppp, rect, text.to_string()));
                }
            }
            _ => {}
        }
    }
    let out = h.output();
    let mut texts = Vec::new();
    for cs in &out.shapes {
        walk(&cs.shape, cs.clip_rect, out.pixels_per_point, &mut texts);
    }
    texts
}

/// The open paths the frame painted in `color`, points.
fn painted_paths(h: &Harness<'static, RobustServoApp>, color: egui::Color32) -> Vec<Vec<Pos2>> {
    fn walk(shape: &Shape, color: egui::Color32, out: &mut Vec<Vec<Pos2>>) {
        match shape {
            Shape::Vec(v) => v.iter().for_each(|s| walk(s, color, out)),
            Shape::Path(p)
                if !p.closed && p.stroke.color == egui::epaint::ColorMode::Solid(color) =>
            {
                out.push(p.points.clone())
            }
            _ => {}
        }
    }
    let mut paths = Vec::new();
    for cs in &h.output().shapes {
        walk(&cs.shape, color, &mut paths);
    }
    paths
}

/// The frame's widgets (egui's own record of the last pass), in screen points: the full
/// rectangle, the visible (clipped) one, and whether it takes clicks or drags.
fn widgets(h: &Harness<'static, RobustServoApp>) -> Vec<(egui::Id, Rect, Rect, bool)> {
    h.ctx.viewport(|v| {
        v.prev_pass
            .widgets
            .layers()
            .filter(|(layer, _)| {
                matches!(layer.order, egui::Order::Background | egui::Order::Middle)
            })
            .flat_map(|(_, ws)| ws.iter())
            .filter(|w| w.visible)
            .map(|w| (w.id, w.rect, w.interact_rect, w.sense.interactive()))
            .collect()
    })
}

/// What went wrong in the frame on the screen, one line each (empty: the layout holds).
fn layout_faults(
    h: &Harness<'static, RobustServoApp>,
    rects: &[(&'static str, Rect)],
) -> Vec<String> {
    let mut faults = Vec::new();
    let window = h.ctx.content_rect();
    let tol = 0.5;
    // A panel's frame may draw its stroke (at most 2 points) over the window's edge.
    let frame_stroke = 2.0;
    let viewports: Vec<Rect> = rects
        .iter()
        .filter(|(n, _)| n.ends_with("scroll"))
        .map(|(_, r)| *r)
        .collect();
    // The viewports that scroll sideways too.
    let side_viewports: Vec<Rect> = rects
        .iter()
        .filter(|(n, _)| n.ends_with("_hscroll"))
        .map(|(_, r)| *r)
        .collect();
    let ws = widgets(h);
    for &(id, rect, visible, _) in &ws {
        if !rect.is_positive() || !visible.is_positive() {
            continue; // nothing of it is on the screen (scrolled out of a viewport)
        }
        let in_window = window.expand(frame_stroke).contains_rect(rect);
        // A widget cut off is fine only by a scroll area's viewport inside the window.
        let side_scrolled = side_viewports
            .iter()
            .any(|v| window.contains_rect(*v) && v.expand(frame_stroke).contains_rect(visible));
        let scrolled = side_scrolled
            || viewports.iter().any(|v| {
                window.expand(tol).contains_rect(*v)
                    && v.x_range().expand(tol).contains(rect.left())
                    && v.x_range().expand(tol).contains(rect.right())
                    && v.intersects(visible)
            });
        if !in_window && !scrolled {
            faults.push(format!(
                "widget {id:?} at {rect:?} leaves the window {window:?}"
            ));
        }
        // Outside the viewports that scroll sideways, a widget cut at the side is cut off.
        if visible.width() < rect.width() - frame_stroke && !side_scrolled {
            faults.push(format!("widget {id:?} at {rect:?} is cut to {visible:?}"));
        }
    }
    let interactive: Vec<_> = ws
        .iter()
        .filter(|w| w.3 && w.2.width() > 1.0 && w.2.height() > 1.0)
        .collect();
    for (i, a) in interactive.iter().enumerate() {
        for b in &interactive[i + 1..] {
            let overlap = a.2.intersect(b.2);
            let nested = a.2.expand(tol).contains_rect(b.2) || b.2.expand(tol).contains_rect(a.2);
            if overlap.width() > tol && overlap.height() > tol && !nested {
                faults.push(format!(
                    "interactive widgets overlap: {:?} at {:?} and {:?} at {:?}",
                    a.0, a.2, b.0, b.2
                ));
            }
        }
    }
    for (px, rect, text) in painted_texts(h) {
        if px < PRESENTATION_MIN_TEXT_PX - 0.01 {
            faults.push(format!("text {text:?} at {rect:?} is {px:.1} px"));
        }
    }
    // Legends: the Nyquist legend covers none of the plane (presentation: a strip under it).
    if let (Some(plot), Some(legend)) =
        (noted(rects, "nyquist_plot"), noted(rects, "nyquist_legend"))
    {
        let o = plot.intersect(legend);
        if o.is_positive() {
            faults.push(format!(
                "the Nyquist legend {legend:?} covers the plane {plot:?}"
            ));
        }
    }
    // Each curve's last third is clear of any legend entry drawn inside its plot.
    for (plot_name, colors) in [
        (
            "nyquist_plot",
            vec![
                palette::K_EDGE,
                palette::TAU_EDGE,
                palette::THETA_EDGE,
                palette::WORST,
            ],
        ),
        (
            "curves_plot",
            vec![palette::T0_L, palette::K_N, palette::L_MULT],
        ),
    ] {
        let Some(plot) = noted(rects, plot_name) else {
            continue;
        };
        // egui_plot's legend entries are clickable widgets inside the plot.
        let legend: Vec<Rect> = ws
            .iter()
            .filter(|w| w.3 && plot.contains_rect(w.2) && w.2.area() < plot.area() * 0.5)
            .map(|w| w.2)
            .chain(noted(rects, "nyquist_legend").filter(|_| plot_name == "nyquist_plot"))
            .collect();
        for color in colors {
            for path in painted_paths(h, color) {
                let tail = &path[path.len() * 2 / 3..];
                for l in &legend {
                    if let Some(p) = tail.iter().find(|p| plot.contains(**p) && l.contains(**p)) {
                        faults.push(format!(
                            "a legend at {l:?} covers the last third of a curve ({color:?}) at {p:?} in {plot_name}"
                        ));
                    }
                }
            }
        }
    }
    faults
}

/// Every step of the built-in lesson, by Page Down, at both projector sizes: the layout holds,
/// and the Overview's plots are large enough at 1280 x 800.
#[test]
fn presentation_fits_both_projectors_at_every_lesson_step() {
    let lesson = builtin("paper").unwrap();
    let mut faults = Vec::new();
    for size in SIZES_PX {
        let (mut h, sink) = projector(size, false);
        let mut views = Vec::new();
        for i in 0..lesson.steps.len() {
            if i > 0 {
                h.key_press(egui::Key::PageDown);
                h.run();
            }
            let app = h.state();
            assert_eq!(app.session().lesson.active.as_ref().unwrap().step, i);
            assert!(app.session().options.presentation);
            assert_eq!(h.output().pixels_per_point, PRESENTATION_ZOOM);
            // The window is the projector's size in pixels.
            let window_px = h.ctx.content_rect().size() * PRESENTATION_ZOOM;
            assert!((window_px.x - size.0).abs() < 1.0 && (window_px.y - size.1).abs() < 1.0);
            let view = app.session().view;
            views.push(view);
            // The lesson panel is open and shows the step.
            assert!(h.query_by_label(&lesson.steps[i].title).is_some());
            // Two frames' notes: the last frame draws them all.
            sink.take();
            h.step();
            let rects = sink.take();
            if std::env::var("LAYOUT_DEBUG").is_ok() {
                eprintln!("{size:?} step {} {view:?}: {rects:?}", i + 1);
            }
            for f in layout_faults(&h, &rects) {
                faults.push(format!("{size:?} step {} ({view:?}): {f}", i + 1));
            }
            if view == View::Overview && size == SIZES_PX[0] {
                for name in ["nyquist_plot", "curves_plot", "steps_plot"] {
                    let r = noted(&rects, name).unwrap_or_else(|| panic!("no {name}"));
                    let short_px = r.width().min(r.height()) * PRESENTATION_ZOOM;
                    if short_px < OVERVIEW_MIN_PLOT_PX {
                        faults.push(format!(
                            "Overview: {name} is {short_px:.0} px on its short side"
                        ));
                    }
                }
            }
        }
        // The lesson went through every view.
        for v in [
            View::Overview,
            View::Nyquist,
            View::Curves,
            View::Steps,
            View::Family,
        ] {
            assert!(views.contains(&v), "{v:?} not in the lesson");
        }
    }
    assert!(faults.is_empty(), "{}", faults.join("\n"));
}

/// The P key scales the UI in the very frame that follows it: the frame is drawn at the
/// presentation zoom, with the presentation design panel and no text under 14 px.
#[test]
fn the_p_key_scales_the_ui_in_the_same_frame() {
    let mut h = crate::harness::app(Session::default());
    let sink = RectSink::install(&h.ctx);
    h.state_mut().apply(Edit::GoToLessonStep {
        lesson_id: LessonId::paper(),
        step: 3,
    });
    h.run();
    sink.take();
    h.step();
    let before = noted(&sink.take(), "design_scroll").expect("the design panel");
    assert_eq!(h.output().pixels_per_point, 1.0);
    assert!(before.width() > 250.0, "{before:?}");
    // One frame: the key goes down (a press is a down and an up, two frames in kittest).
    h.key_down(egui::Key::P);
    h.step();
    assert!(h.state().session().options.presentation);
    assert_eq!(h.ctx.zoom_factor(), PRESENTATION_ZOOM);
    assert_eq!(h.output().pixels_per_point, PRESENTATION_ZOOM);
    let after = noted(&sink.take(), "design_scroll").expect("the design panel");
    assert!(after.width() < 250.0, "{after:?}");
    let small: Vec<_> = painted_texts(&h)
        .into_iter()
        .filter(|(px, _, _)| *px < PRESENTATION_MIN_TEXT_PX - 0.01)
        .collect();
    assert!(small.is_empty(), "{small:?}");
    h.key_up(egui::Key::P);
    h.step();
    sink.take();
    // And back, in the same frame too.
    h.key_down(egui::Key::P);
    h.step();
    assert_eq!(h.output().pixels_per_point, 1.0);
    let back = noted(&sink.take(), "design_scroll").expect("the design panel");
    assert_eq!(back.width(), before.width());
}

/// Snapshots of the Overview and the family view on both projectors, presenting with the
/// lesson open, rendered by wgpu; each asserts the layout and what the frame shows.
#[test]
fn snapshot_presentation_on_both_projectors() {
    let lesson = builtin("paper").unwrap();
    let mut failures = Vec::new();
    for size in SIZES_PX {
        let (mut h, sink) = projector(size, true);
        for id in ["rig", "disk"] {
            let i = lesson.find_step(id).unwrap();
            h.state_mut().apply(Edit::GoToLessonStep {
                lesson_id: LessonId::paper(),
                step: i,
            });
            h.run();
            sink.take();
            h.step();
            let rects = sink.take();
            let faults = layout_faults(&h, &rects);
            assert!(faults.is_empty(), "{id} at {size:?}: {faults:?}");
            assert!(h.query_by_label(&lesson.steps[i].title).is_some());
            // The essentials of the design panel, and not the rest.
            assert!(h.query_by_label("IMC-PD design").is_some());
            assert!(h.query_by_label_contains("Last recompute").is_none());
            match h.state().session().view {
                View::Family => {
                    assert!(h.query_by_label("Family of plants").is_some());
                    assert!(noted(&rects, "open_record").is_some());
                }
                View::Overview => {
                    for name in [
                        "nyquist_plot",
                        "curves_plot",
                        "steps_plot",
                        "nyquist_legend",
                    ] {
                        assert!(noted(&rects, name).is_some(), "{name}");
                    }
                    // The legends: the plane's strip and the curves' coloured caption.
                    assert!(h.query_by_label("k_N (CDT)").is_some());
                }
                v => panic!("{id}: {v:?}"),
            }
            let name = format!("presentation_{}x{}_{id}", size.0, size.1);
            if let Err(e) = h.try_snapshot(name) {
                failures.push(e.to_string());
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
