//! The controller plane: the design point among the gains of a PD (axes Kp, Kd), a PI (Kp, Ki)
//! or a PID ((Kp, Kd) at its fixed Ki) controller, with the IMC-PD line (its lambda ticks and
//! both lambda_min) in the PD plane.
//!
//! * Press on the design point and drag it anywhere in the plane: every view follows live, as
//!   with the lambda slider (each move is an [`Edit::SetDesign`]); the lambda slider puts the
//!   point back on the IMC-PD line.
//! * Hover any point of the plane: the robust gain margin along the ray through it and the
//!   member of the box on the boundary there (the library's gain ray, through
//!   [`Derived::ray_margin`]).
//!
//! * The plane is filled with the region of robust controllers ([`Derived::current_region`],
//!   the library's [`robust_servo_core::analysis::region`], computed by a job while this view
//!   is shown): the nominal plant's stabilising region, the box's robustly stable region (CDT,
//!   exact) over it and the disk test's robust region (conservative) over that, drawn by our
//!   wgpu renderer ([`crate::render::region_fill`]), with the CDT region's boundary outlined,
//!   a legend, and the IMC-PD line over them. While the region computes, the plane says how
//!   far it is; dragging the point never recomputes it.
//!
//! The view's box depends on the family only (the IMC-PD line's scale), never on the point, so
//! that it holds still under a drag; a drag is held inside it.

use super::{Actions, Edit, label_tip, palette};
use crate::derived::{Derived, RegionState, design_plane};
use crate::render::region_fill::{GpuVertex, PlaneWindow, RegionCallback, region_mesh};
use crate::session::{Design, FreeController, Session};
use eframe::egui::{self, Color32, RichText, Stroke};
use robust_servo_core::analysis::{Plane, RegionSet, RobustGainMargin, Verdict};
use robust_servo_core::model::{ControllerError, ControllerKind};
use std::sync::Arc;

/// The id of the plane's buffers in the region renderer.
pub const REGION_FILL_BUFFER: u64 = 2;
/// The legend's rows: each set's name, in the fills' order.
pub const LEGEND: [&str; 3] = [
    "nominal plant stable",
    "robust: box (CDT, exact)",
    "robust: disk test",
];

/// How far (points) from the design point a press picks it up.
pub const PICK_RADIUS_PT: f32 = 12.0;
/// The design point's radius, points.
const POINT_RADIUS_PT: f32 = 6.0;
/// The view's box: this many times the gains of the IMC-PD at lambda_min (CDT).
const BOX_OVER_LIMIT: f64 = 2.5;
/// The box's margin below 0 on each axis, as a share of its extent.
const BOX_BELOW_ZERO: f64 = 0.06;
/// Inner padding of the plot inside its rect for the tick labels, points.
const AXIS_ROOM_PT: (f32, f32) = (52.0, 28.0);

/// The plane the design lives in: PD unless a free PI or PID point is chosen.
pub fn plane_kind(session: &Session) -> ControllerKind {
    session
        .design
        .free()
        .map_or(ControllerKind::Pd, |f| f.kind())
}

/// The plane's axis names ([`Plane::axes`]) with units.
pub fn axis_names(plane: &Plane) -> (&'static str, &'static str) {
    let with_unit = |name: &'static str| match name {
        "Ki" => "Ki (1/s)",
        "Kd" => "Kd (s)",
        other => other,
    };
    let [x, y] = plane.axes();
    (with_unit(x), with_unit(y))
}

/// The plane's coordinates of the design in effect ([`Plane::point_of`]): (Kp, Kd), or
/// (Kp, Ki) in the PI plane.
pub fn design_point(session: &Session, derived: &Derived) -> [f64; 2] {
    design_plane(&session.design).point_of(&derived.design_controller())
}

/// The free design point at plane coordinates `p` of the design's plane, the plane's other
/// terms kept (Tf, and the PID plane's Ki): [`Plane::controller_at`], or why it is refused.
pub fn free_at(session: &Session, p: [f64; 2]) -> Result<FreeController, ControllerError> {
    FreeController::at(&design_plane(&session.design), p)
}

/// The map between the plane's gains and the screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame {
    /// Where the axes' box is drawn (inside the view's rect, room left for the labels).
    pub plot: egui::Rect,
    pub x_range: [f64; 2],
    pub y_range: [f64; 2],
}

impl PlaneFrame {
    /// The frame of the design's plane in the view's rect `rect`: the family's box
    /// ([`box_extent`]), doubled on an axis as often as it takes to hold a design point that
    /// lies outside it (one placed by a link, a session or a lesson), with a fifth of the
    /// extent to spare. A point inside the box never widens it, so a drag held to the box's
    /// edge stays at the edge.
    pub fn new(session: &Session, derived: &Derived, rect: egui::Rect) -> Self {
        let point = design_point(session, derived);
        let (x_max, y_max) = box_extent(derived, &design_plane(&session.design));
        let range = |max: f64| [-BOX_BELOW_ZERO * max, max];
        Self {
            plot: plot_rect(rect),
            x_range: range(fit_extent(x_max, point[0])),
            y_range: range(fit_extent(y_max, point[1])),
        }
    }

    /// The screen position of plane point `p`.
    pub fn to_screen(&self, p: [f64; 2]) -> egui::Pos2 {
        let fx = (p[0] - self.x_range[0]) / (self.x_range[1] - self.x_range[0]);
        let fy = (p[1] - self.y_range[0]) / (self.y_range[1] - self.y_range[0]);
        egui::pos2(
            self.plot.left() + fx as f32 * self.plot.width(),
            self.plot.bottom() - fy as f32 * self.plot.height(),
        )
    }

    /// The plane point under screen position `pos`.
    pub fn from_screen(&self, pos: egui::Pos2) -> [f64; 2] {
        let fx = f64::from((pos.x - self.plot.left()) / self.plot.width());
        let fy = f64::from((self.plot.bottom() - pos.y) / self.plot.height());
        [
            self.x_range[0] + fx * (self.x_range[1] - self.x_range[0]),
            self.y_range[0] + fy * (self.y_range[1] - self.y_range[0]),
        ]
    }

    /// `p` held inside the box.
    pub fn clamp(&self, p: [f64; 2]) -> [f64; 2] {
        [
            p[0].clamp(self.x_range[0], self.x_range[1]),
            p[1].clamp(self.y_range[0], self.y_range[1]),
        ]
    }
}

/// Where the axes' box is drawn inside the view's rect (room left for the tick labels).
fn plot_rect(rect: egui::Rect) -> egui::Rect {
    egui::Rect::from_min_max(
        egui::pos2(rect.left() + AXIS_ROOM_PT.0, rect.top() + 8.0),
        egui::pos2(rect.right() - 12.0, rect.bottom() - AXIS_ROOM_PT.1),
    )
}

/// The axis extent `max` (the axis spans [-BOX_BELOW_ZERO max, max]) kept where it holds
/// `p`, else doubled until `p` lies inside with a fifth of the extent to spare (at most 2^64
/// times: a finite gain always fits).
fn fit_extent(max: f64, p: f64) -> f64 {
    let inside = |m: f64, room: f64| p <= room * m && p >= -room * BOX_BELOW_ZERO * m;
    if !p.is_finite() || inside(max, 1.0) {
        return max;
    }
    let mut m = max;
    for _ in 0..64 {
        m *= 2.0;
        if inside(m, 0.8) {
            break;
        }
    }
    m
}

/// The view's extent on each axis: a multiple of the IMC-PD's gains at lambda_min (CDT), or
/// at the home lambda where there is none.
fn box_extent(derived: &Derived, plane: &Plane) -> (f64, f64) {
    let line = &derived.imc_line;
    let limit = line
        .lambda_min_cdt
        .or(line.lambda_min_disk)
        .unwrap_or_else(|| {
            let c = derived.controller;
            [c.kc(), c.kc() * c.td_s()]
        });
    let x_max = BOX_OVER_LIMIT * limit[0];
    let y_max = match plane.kind {
        // Ki's scale: the plane's own ([`Plane::axis_scale`]).
        ControllerKind::Pi => x_max * plane.axis_scale(&derived.plant)[1],
        _ => BOX_OVER_LIMIT * limit[1],
    };
    let ok = |v: f64| if v.is_finite() && v > 0.0 { v } else { 1.0 };
    (ok(x_max), ok(y_max))
}

/// The hover readout of a plane point, kept while the pointer stays on it.
#[derive(Debug, Clone, PartialEq)]
struct HoverReadout {
    at: [f64; 2],
    margin: Result<RobustGainMargin, String>,
}

/// Whether the design point is being dragged (egui's temporary memory).
fn drag_id() -> egui::Id {
    egui::Id::unique("plane_point_dragged")
}

/// The frame's ranges held while the point is dragged (egui's temporary memory): the plane
/// does not rescale under the pointer.
fn drag_ranges_id() -> egui::Id {
    egui::Id::unique("plane_drag_ranges")
}

/// The controller plane view in `ui`'s available rect; `gpu`: the region renderer is
/// installed (without it the region is outlined only).
pub fn show(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    gpu: bool,
    actions: &mut Actions,
) {
    let kind = plane_kind(session);
    let plane = design_plane(&session.design);
    controls(ui, session, derived, &plane, actions);
    let available = ui.available_rect_before_wrap();
    let rect = egui::Rect::from_min_max(
        available.min,
        egui::pos2(available.max.x, available.max.y - readout_room_pt(ui)),
    );
    let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
    super::note_rect("plane_plot", &response);
    let held: Option<[[f64; 2]; 2]> = ui
        .data(|d| d.get_temp::<bool>(drag_id()))
        .unwrap_or(false)
        .then(|| ui.data(|d| d.get_temp(drag_ranges_id())))
        .flatten();
    let frame = match held {
        Some([x_range, y_range]) => PlaneFrame {
            plot: plot_rect(rect),
            x_range,
            y_range,
        },
        None => PlaneFrame::new(session, derived, rect),
    };
    let point = design_point(session, derived);
    let point_pos = frame.to_screen(frame.clamp(point));

    // The drag: pressed on the point, it follows the pointer until released, in the frame it
    // was pressed in.
    if response.drag_started() {
        let origin = ui.input(|i| i.pointer.press_origin());
        let on_point = origin.is_some_and(|o| o.distance(point_pos) <= PICK_RADIUS_PT);
        ui.data_mut(|d| {
            d.insert_temp(drag_id(), on_point);
            d.insert_temp(drag_ranges_id(), [frame.x_range, frame.y_range]);
        });
    }
    let dragging = ui.data(|d| d.get_temp::<bool>(drag_id())).unwrap_or(false);
    if dragging
        && (response.dragged() || response.drag_stopped())
        && let Some(pos) = response.interact_pointer_pos()
    {
        // A controller's gains are >= 0: a drag past an axis holds the point on it.
        let p = frame.clamp(frame.from_screen(pos)).map(|v| v.max(0.0));
        if let Ok(free) = free_at(session, p)
            && session.design.free() != Some(&free)
        {
            actions.push(Edit::SetDesign(Design::Free(free)));
        }
    }
    if response.drag_stopped() {
        ui.data_mut(|d| d.insert_temp(drag_id(), false));
    }

    let painter = ui.painter_at(rect);
    let dark = super::is_dark(session);
    if gpu {
        fill_region(ui, &painter, &frame, derived, dark);
    }
    draw_axes(&painter, &frame, &plane, ui.visuals());
    outline_region(&painter, &frame, derived, dark);
    if kind == ControllerKind::Pd {
        draw_imc_line(&painter, &frame, derived, dark);
    }
    // The design point, coloured by the CDT's verdict.
    let verdict = derived.verdicts().cdt;
    let fill = match verdict {
        Verdict::Robust => Color32::from_rgb(0x2c, 0xa0, 0x2c),
        _ => Color32::from_rgb(0xd6, 0x27, 0x28),
    };
    let outline = ui.visuals().strong_text_color();
    painter.circle(
        point_pos,
        POINT_RADIUS_PT * super::line_scale(session),
        fill,
        Stroke::new(1.5, outline),
    );

    // The hover readout (not while dragging: the point's own readouts move then).
    let hovered = response
        .hover_pos()
        .filter(|p| frame.plot.contains(*p) && !dragging);
    let readout = hovered.map(|pos| {
        let at = frame.from_screen(pos);
        let id = egui::Id::unique("plane_hover_readout");
        let kept: Option<HoverReadout> = ui.data(|d| d.get_temp(id));
        match kept {
            Some(r) if r.at == at => r,
            _ => {
                let margin = free_at(session, at)
                    .map(|f| f.controller())
                    .map_err(|e| e.to_string())
                    .and_then(|c| derived.ray_margin(&c).map_err(|e| e.to_string()));
                let r = HoverReadout { at, margin };
                ui.data_mut(|d| d.insert_temp(id, r.clone()));
                r
            }
        }
    });
    let (x_name, y_name) = axis_names(&plane);
    let text = match &readout {
        Some(r) => format!(
            "{x_name} {:.4}, {y_name} {:.4}: {}",
            r.at[0],
            r.at[1],
            margin_text(&r.margin)
        ),
        None => "Hover a point: its robust gain margin along the ray through it and the worst \
                 member there. Drag the design point to move it."
            .to_string(),
    };
    draw_legend(&painter, &frame, derived, dark, ui.visuals());
    let r = ui.label(RichText::new(text).small());
    super::note_rect("plane_hover_readout", &r);
}

/// Room under the plane for the hover readout, points: two lines of its small text (it wraps
/// on a narrow window or a projector's scale) and the space between them and the plane.
fn readout_room_pt(ui: &egui::Ui) -> f32 {
    2.0 * ui.text_style_height(&egui::TextStyle::Small) + 2.0 * ui.spacing().item_spacing.y
}

/// The region's mesh for the view's box, built once per region and box (kept in egui's
/// temporary memory with its key).
fn cached_mesh(
    ui: &egui::Ui,
    frame: &PlaneFrame,
    derived: &Derived,
) -> Option<(u64, Arc<Vec<GpuVertex>>)> {
    let (region, _, generation) = derived.current_region()?;
    let key = {
        use std::hash::{Hash, Hasher};
        let mut h = std::hash::DefaultHasher::new();
        generation.hash(&mut h);
        for v in frame.x_range.iter().chain(&frame.y_range) {
            v.to_bits().hash(&mut h);
        }
        h.finish()
    };
    let id = egui::Id::unique("plane_region_mesh");
    if let Some((k, mesh)) = ui.data(|d| d.get_temp::<(u64, Arc<Vec<GpuVertex>>)>(id))
        && k == key
    {
        return Some((k, mesh));
    }
    let window = PlaneWindow {
        x_range: frame.x_range,
        y_range: frame.y_range,
    };
    let mesh = Arc::new(region_mesh(region, &window));
    ui.data_mut(|d| d.insert_temp(id, (key, mesh.clone())));
    Some((key, mesh))
}

/// The region's three fills (our wgpu renderer), under everything else of the plane.
fn fill_region(
    ui: &egui::Ui,
    painter: &egui::Painter,
    frame: &PlaneFrame,
    derived: &Derived,
    dark: bool,
) {
    let Some((key, mesh)) = cached_mesh(ui, frame, derived) else {
        return;
    };
    painter.add(RegionCallback::paint_callback(
        frame.plot,
        REGION_FILL_BUFFER,
        key,
        mesh,
        palette::region(dark),
    ));
}

/// The CDT region's boundary (the library's polylines), inside the plot.
fn outline_region(painter: &egui::Painter, frame: &PlaneFrame, derived: &Derived, dark: bool) {
    let Some((_, outlines, _)) = derived.current_region() else {
        return;
    };
    let clipped = painter.with_clip_rect(frame.plot.intersect(painter.clip_rect()));
    let stroke = Stroke::new(1.5, palette::region_outline(dark));
    for line in outlines.iter().filter(|l| l.set == RegionSet::Box) {
        let points: Vec<egui::Pos2> = line.points.iter().map(|p| frame.to_screen(*p)).collect();
        if points.len() >= 2 {
            clipped.add(egui::Shape::line(points, stroke));
        }
    }
}

/// The legend (top right of the plot), or the region's progress or failure.
fn draw_legend(
    painter: &egui::Painter,
    frame: &PlaneFrame,
    derived: &Derived,
    dark: bool,
    visuals: &egui::Visuals,
) {
    let font = egui::FontId::proportional(11.0);
    let text = visuals.text_color();
    let note = |msg: String| {
        let at = frame.plot.center_top() + egui::vec2(0.0, 10.0);
        let galley = painter.layout_no_wrap(msg, font.clone(), text);
        let r = egui::Align2::CENTER_TOP
            .anchor_size(at, galley.size())
            .expand(4.0);
        painter.rect_filled(r, 3.0, visuals.panel_fill);
        painter.galley(r.min + egui::vec2(4.0, 4.0), galley, text);
    };
    match derived.region_state() {
        Some(RegionState::Computing { progress }) => {
            note(format!(
                "Computing the region of robust controllers: {:.0} %",
                100.0 * progress
            ));
            return;
        }
        Some(RegionState::Failed(e)) => {
            note(format!("No region: {e}"));
            return;
        }
        Some(RegionState::Ready { .. }) => {}
        None => return,
    }
    let colors = palette::region(dark);
    let row_h = 15.0;
    let swatch = egui::vec2(14.0, 10.0);
    let width = LEGEND
        .iter()
        .map(|t| {
            painter
                .layout_no_wrap(t.to_string(), font.clone(), text)
                .size()
                .x
        })
        .fold(0.0f32, f32::max)
        + swatch.x
        + 14.0;
    let height = row_h * LEGEND.len() as f32 + 6.0;
    let box_rect = egui::Rect::from_min_size(
        frame.plot.right_top() + egui::vec2(-width - 8.0, 8.0),
        egui::vec2(width, height),
    );
    painter.rect_filled(box_rect, 3.0, visuals.panel_fill.gamma_multiply(0.92));
    painter.rect_stroke(
        box_rect,
        3.0,
        Stroke::new(1.0, visuals.weak_text_color()),
        egui::StrokeKind::Inside,
    );
    for (i, (name, color)) in LEGEND.iter().zip(colors).enumerate() {
        let y = box_rect.top() + 3.0 + row_h * i as f32;
        let sw = egui::Rect::from_min_size(
            egui::pos2(box_rect.left() + 5.0, y + (row_h - swatch.y) * 0.5),
            swatch,
        );
        painter.rect_filled(sw, 1.0, color);
        if i == 1 {
            painter.rect_stroke(
                sw,
                1.0,
                Stroke::new(1.0, palette::region_outline(dark)),
                egui::StrokeKind::Inside,
            );
        }
        painter.text(
            egui::pos2(sw.right() + 5.0, y + row_h * 0.5),
            egui::Align2::LEFT_CENTER,
            *name,
            font.clone(),
            text,
        );
    }
}

/// The plane's choice (PD, PI, PID), the design point's gains, Tf and the PID plane's Ki, and
/// the way back to the IMC-PD of lambda.
fn controls(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    plane: &Plane,
    actions: &mut Actions,
) {
    let kind = plane.controller_kind();
    let c = derived.design_controller();
    ui.horizontal_wrapped(|ui| {
        ui.strong("Controller plane").on_hover_text(
            "C = Kp + Ki/s + Kd s/(Tf s + 1). Drag the point: every view follows. Hover a \
             point: its robust gain margin along the ray through it.",
        );
        for (k, label) in [
            (ControllerKind::Pd, "PD (Kp, Kd)"),
            (ControllerKind::Pi, "PI (Kp, Ki)"),
            (ControllerKind::Pid, "PID (Kp, Kd) at Ki"),
        ] {
            let on = k == kind && (session.design.free().is_some() || k == ControllerKind::Pd);
            if ui.selectable_label(on, label).clicked()
                && k != kind
                && let Ok(free) = FreeController::onto(k, &c)
            {
                actions.push(Edit::SetDesign(Design::Free(free)));
            }
        }
        let imc = session.design.free().is_none();
        if ui
            .add_enabled(!imc, egui::Button::new("IMC-PD of lambda"))
            .on_hover_text("Back to the IMC-PD line at the lambda slider's value.")
            .clicked()
        {
            actions.push(Edit::SetDesign(Design::ImcPd));
        }
    });
    ui.horizontal_wrapped(|ui| {
        let (x_name, y_name) = axis_names(plane);
        let p = design_point(session, derived);
        label_tip(
            ui,
            format!("{x_name} = {:.4}", p[0]),
            "The design point's proportional gain.",
        );
        label_tip(
            ui,
            format!("{y_name} = {:.4}", p[1]),
            "The design point's other gain (the plane's vertical axis).",
        );
        if kind == ControllerKind::Pid {
            let mut ki = c.ki();
            let label = ui.label("Ki (1/s)");
            if ui
                .add(egui::DragValue::new(&mut ki).speed(0.01))
                .labelled_by(label.id)
                .changed()
                && session.design.free().is_some()
                && let Ok(free) = FreeController::at(&Plane::pid(ki, plane.tf_s), p)
            {
                actions.push(Edit::SetDesign(Design::Free(free)));
            }
        }
        if kind != ControllerKind::Pi {
            let mut tf_s = c.tf_s();
            let label = ui.label("Tf (s)");
            if ui
                .add(
                    egui::DragValue::new(&mut tf_s)
                        .speed(0.001)
                        .range(0.0..=10.0),
                )
                .labelled_by(label.id)
                .changed()
                && let Ok(free) = FreeController::at(&Plane { tf_s, ..*plane }, p)
            {
                actions.push(Edit::SetDesign(Design::Free(free)));
            }
        }
        let v = derived.verdicts();
        ui.label(RichText::new(format!("CDT: {}", v.cdt.text())).strong());
        ui.label(format!("disk: {}", v.disk.text()));
    });
}

/// Round tick values across `range`: 1, 2 or 5 times a power of ten apart, about 6 of them.
fn ticks(range: [f64; 2]) -> Vec<f64> {
    let span = range[1] - range[0];
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let raw = span / 6.0;
    let decade = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * decade);
    let first = (range[0] / step).ceil() as i64;
    let last = (range[1] / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

fn draw_axes(painter: &egui::Painter, frame: &PlaneFrame, plane: &Plane, visuals: &egui::Visuals) {
    let text = visuals.text_color();
    let grid = visuals.weak_text_color().gamma_multiply(0.3);
    let axis = Stroke::new(1.0, visuals.weak_text_color());
    let font = egui::FontId::proportional(11.0);
    painter.rect_stroke(
        frame.plot,
        0.0,
        Stroke::new(1.0, grid),
        egui::StrokeKind::Inside,
    );
    for x in ticks(frame.x_range) {
        let top = frame.to_screen([x, frame.y_range[1]]);
        let bottom = frame.to_screen([x, frame.y_range[0]]);
        painter.line_segment([top, bottom], Stroke::new(1.0, grid));
        painter.text(
            bottom + egui::vec2(0.0, 3.0),
            egui::Align2::CENTER_TOP,
            format!("{}", round_label(x)),
            font.clone(),
            text,
        );
    }
    for y in ticks(frame.y_range) {
        let left = frame.to_screen([frame.x_range[0], y]);
        let right = frame.to_screen([frame.x_range[1], y]);
        painter.line_segment([left, right], Stroke::new(1.0, grid));
        painter.text(
            left - egui::vec2(4.0, 0.0),
            egui::Align2::RIGHT_CENTER,
            format!("{}", round_label(y)),
            font.clone(),
            text,
        );
    }
    // The axes through 0.
    let o = frame.to_screen([0.0, 0.0]);
    painter.line_segment(
        [
            egui::pos2(frame.plot.left(), o.y),
            egui::pos2(frame.plot.right(), o.y),
        ],
        axis,
    );
    painter.line_segment(
        [
            egui::pos2(o.x, frame.plot.top()),
            egui::pos2(o.x, frame.plot.bottom()),
        ],
        axis,
    );
    let (x_name, y_name) = axis_names(plane);
    painter.text(
        frame.plot.right_bottom() + egui::vec2(0.0, 16.0),
        egui::Align2::RIGHT_TOP,
        x_name,
        font.clone(),
        text,
    );
    painter.text(
        frame.plot.left_top() + egui::vec2(6.0, 4.0),
        egui::Align2::LEFT_TOP,
        y_name,
        font,
        text,
    );
}

/// A tick value as printed: without float noise (0.30000000000000004 reads 0.3).
fn round_label(v: f64) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    let digits = 6 - v.abs().log10().ceil() as i32;
    let f = 10f64.powi(digits.clamp(0, 15));
    (v * f).round() / f
}

/// The IMC-PD line through the origin, its lambda ticks and both lambda_min.
fn draw_imc_line(painter: &egui::Painter, frame: &PlaneFrame, derived: &Derived, dark: bool) {
    let line = &derived.imc_line;
    let color = if dark {
        Color32::from_gray(200)
    } else {
        Color32::from_gray(70)
    };
    let font = egui::FontId::proportional(10.5);
    if let Some(far) = line
        .ticks
        .iter()
        .map(|t| t.1)
        .max_by(|a, b| a[0].total_cmp(&b[0]))
    {
        painter.line_segment(
            [frame.to_screen([0.0, 0.0]), frame.to_screen(far)],
            Stroke::new(1.5, color),
        );
    }
    for (lambda_s, p) in &line.ticks {
        let at = frame.to_screen(*p);
        if !frame.plot.contains(at) {
            continue;
        }
        painter.circle_filled(at, 2.5, color);
        painter.text(
            at + egui::vec2(6.0, 2.0),
            egui::Align2::LEFT_TOP,
            format!("lambda {lambda_s}"),
            font.clone(),
            color,
        );
    }
    for (p, name, c) in [
        (line.lambda_min_cdt, "lambda_min CDT", palette::K_N),
        (line.lambda_min_disk, "lambda_min disk", palette::T0_L),
    ] {
        let Some(p) = p else { continue };
        let at = frame.to_screen(p);
        painter.circle_stroke(at, 5.0, Stroke::new(2.0, c));
        painter.text(
            at + egui::vec2(-8.0, -4.0),
            egui::Align2::RIGHT_BOTTOM,
            name,
            font.clone(),
            c,
        );
    }
}

/// A robust gain margin in words: "robust gain margin 1.352 (w 3.21 rad/s; K 2.89, tau 0.29,
/// theta 0.11)".
pub fn margin_text(margin: &Result<RobustGainMargin, String>) -> String {
    match margin {
        Err(e) => format!("no analysis: {e}"),
        Ok(m) => {
            let value = match m.value {
                None => "infinite".to_string(),
                Some(v) => format!("{v:.4}"),
            };
            let robust = if m.robust { "" } else { " (not robust)" };
            let at = match (m.omega_rad_s, m.plant) {
                (Some(w), Some(q)) => format!(
                    " at w {w:.3} rad/s, worst member K {:.3}, tau {:.3}, theta {:.3}",
                    q.k(),
                    q.tau(),
                    q.theta()
                ),
                _ => String::new(),
            };
            format!("robust gain margin {value}{robust}{at}")
        }
    }
}
