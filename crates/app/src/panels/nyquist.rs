//! The Nyquist plane at w (Fig. 4): the value set V(jw) filled by our wgpu renderer, its 12
//! edge images coloured by the varying parameter, L0, the uncertainty disk, -1, the critical
//! line, the CPR point with rho_c, the family members, the nominal Nyquist curve, the ribbon
//! of value sets along it; pan (drag), zoom (scroll), reset (double click or button), and a
//! hover readout (value, inside V or not, nearest edge).

use super::{Actions, Edit, Fit, HALO_WIDTH, is_dark, line_scale, palette};
use crate::derived::Derived;
use crate::render::valueset_fill::{FillCallback, FillItem, FillParams, NyquistWindow};
use crate::session::{NyquistBox, Session};
use eframe::egui::{self, Color32, Pos2, Rect, Stroke, Vec2};
use num_complex::Complex64;
use robust_servo_core::lesson::Highlight;
use robust_servo_core::model::Param;

/// The map between the Nyquist plane and the screen rect of the view.
#[derive(Debug, Clone, Copy)]
pub struct ScreenFromNyquist {
    pub rect: Rect,
    pub view: NyquistBox,
}

impl ScreenFromNyquist {
    pub fn to_screen(&self, z: Complex64) -> Pos2 {
        let c = self.rect.center();
        let s = self.view.units_per_point;
        Pos2::new(
            c.x + ((z.re - self.view.center_re) / s) as f32,
            c.y - ((z.im - self.view.center_im) / s) as f32,
        )
    }
    pub fn to_nyquist(&self, p: Pos2) -> Complex64 {
        let c = self.rect.center();
        let s = self.view.units_per_point;
        Complex64::new(
            self.view.center_re + f64::from(p.x - c.x) * s,
            self.view.center_im - f64::from(p.y - c.y) * s,
        )
    }
    pub fn window(&self) -> NyquistWindow {
        let s = self.view.units_per_point;
        NyquistWindow {
            center: Complex64::new(self.view.center_re, self.view.center_im),
            half_extent_re: f64::from(self.rect.width()) * 0.5 * s,
            half_extent_im: f64::from(self.rect.height()) * 0.5 * s,
        }
    }
}

/// The automatic view: the value set, L0, the disk, -1 and the origin, with a margin.
pub fn auto_box(derived: &Derived, rect: Rect) -> NyquistBox {
    let a = &derived.at_omega;
    let (bbox_min, bbox_max) = derived.at_omega_bbox;
    let mut lo = Complex64::new(bbox_min.re.min(-1.0).min(0.0), bbox_min.im.min(0.0));
    let mut hi = Complex64::new(bbox_max.re.max(0.0), bbox_max.im.max(0.0));
    let r = a.disk.radius;
    let dc = a.disk.center;
    if r.is_finite() && r < 1e3 {
        lo = Complex64::new(lo.re.min(dc.re - r), lo.im.min(dc.im - r));
        hi = Complex64::new(hi.re.max(dc.re + r), hi.im.max(dc.im + r));
    }
    let span = hi - lo;
    let upp = (span.re / f64::from(rect.width().max(1.0)))
        .max(span.im / f64::from(rect.height().max(1.0)))
        * 1.12;
    let mid = (lo + hi) * 0.5;
    NyquistBox {
        center_re: mid.re,
        center_im: mid.im,
        units_per_point: upp.max(1e-9),
    }
}

/// The colour of an edge image by its varying parameter.
pub fn edge_color(varying: Param) -> Color32 {
    match varying {
        Param::K => palette::K_EDGE,
        Param::Tau => palette::TAU_EDGE,
        Param::Theta => palette::THETA_EDGE,
    }
}

/// Where the fill comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FillMode {
    /// The wgpu paint callback (buffer id of this view).
    Gpu(u64),
    /// No wgpu renderer (e.g. glow): edges only.
    None,
}

/// The Nyquist view filling `ui`'s available rect.
pub fn show(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    fill: FillMode,
    actions: &mut Actions,
) {
    show_fit(ui, session, derived, fill, actions, Fit::Full);
}

/// The Nyquist view as a tile of the Overview in presentation mode: its caption (with k_N and
/// l(w)) and the plane, without the layer switches.
pub fn show_tile(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    fill: FillMode,
    actions: &mut Actions,
) {
    show_fit(ui, session, derived, fill, actions, Fit::Tile);
}

fn show_fit(
    ui: &mut egui::Ui,
    session: &Session,
    derived: &Derived,
    fill: FillMode,
    actions: &mut Actions,
    fit: Fit,
) {
    let dark = is_dark(session);
    let presentation = session.options.presentation;
    if fit == Fit::Tile {
        let a = &derived.at_omega;
        ui.strong(format!(
            "Nyquist, w = {:.3} rad/s · k_N = {:.3} · l(w) = {:.3}",
            session.omega_rad_s, a.cpr.k_n, a.l_mult
        ));
    } else {
        header(ui, session, actions);
    }
    // In presentation mode the legend is a strip under the plane, where it covers nothing.
    let strip = presentation.then(|| {
        LegendStrip::layout(
            ui,
            ui.available_width(),
            dark,
            (fit == Fit::Full).then_some((derived.at_omega.cpr.k_n, derived.at_omega.l_mult)),
        )
    });
    let strip_h = strip
        .as_ref()
        .map_or(0.0, |s| s.height + ui.spacing().item_spacing.y);
    let size = (ui.available_size() - Vec2::new(0.0, strip_h)).max(Vec2::splat(64.0));
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
    super::note_rect("nyquist_plot", &response);
    let strip_rect = strip.map(|strip| {
        let (strip_rect, _) =
            ui.allocate_exact_size(Vec2::new(size.x, strip.height), egui::Sense::hover());
        strip.paint(ui.painter(), strip_rect.min);
        strip_rect
    });
    plane(
        ui, session, derived, fill, actions, rect, &response, strip_rect,
    );
}

/// The caption and the layer switches.
fn header(ui: &mut egui::Ui, session: &Session, actions: &mut Actions) {
    ui.horizontal_wrapped(|ui| {
        ui.strong(format!("Nyquist, w = {:.3} rad/s", session.omega_rad_s))
            .on_hover_text(
                "The value set V(jw) of the loop over the uncertainty box (Fu, Eqs. 23-25) \
                 and both robustness tests at one frequency (Fig. 4).",
            );
        let mut opts = session.options.clone();
        let mut changed = ui
            .checkbox(&mut opts.show_ribbon, "ribbon")
            .on_hover_text(
                "Value sets at 28 frequencies (1 .. 40 rad/s) along the nominal curve, QFT-style.",
            )
            .changed();
        changed |= ui
            .checkbox(&mut opts.show_disk, "disk")
            .on_hover_text("The uncertainty disk: centre L0, radius |L0| l(w) (Eq. 15).")
            .changed();
        changed |= ui
            .checkbox(&mut opts.show_members, "members")
            .on_hover_text("The family members' L(jw) (Table 2).")
            .changed();
        changed |= ui
            .checkbox(&mut opts.show_nominal_curve, "L0(jw)")
            .on_hover_text("The nominal Nyquist curve L0(jw) = e^(-j w theta0) / (j w lambda).")
            .changed();
        changed |= ui
            .checkbox(&mut opts.show_worst_curve, "worst member")
            .on_hover_text(
                "The Nyquist curve of the box's worst member at this lambda (its point at w is \
                 the marked diamond): the plant at the k_N peak's CPR point, or below \
                 lambda_min (CDT) one whose loop is unstable.",
            )
            .changed();
        if changed {
            actions.push(Edit::SetOptions(opts));
        }
        if ui
            .small_button("Reset view")
            .on_hover_text("Fit the view to the value set (also: double click).")
            .clicked()
        {
            actions.push(Edit::SetNyquistBox(None));
        }
    });
}

/// The plane in `rect` (pan, zoom, every layer, the readout) and its legend: in the plane, or
/// (presentation mode) already drawn in `strip`.
#[allow(clippy::too_many_arguments)]
fn plane(
    ui: &egui::Ui,
    session: &Session,
    derived: &Derived,
    fill: FillMode,
    actions: &mut Actions,
    rect: Rect,
    response: &egui::Response,
    strip: Option<Rect>,
) {
    let dark = is_dark(session);
    let view = session
        .nyquist_box
        .unwrap_or_else(|| auto_box(derived, rect));
    let map = ScreenFromNyquist { rect, view };

    // Pan and zoom.
    if response.double_clicked() {
        actions.push(Edit::SetNyquistBox(None));
    } else if response.dragged() {
        let d = response.drag_delta();
        if d != Vec2::ZERO {
            let s = view.units_per_point;
            actions.push(Edit::SetNyquistBox(Some(NyquistBox {
                center_re: view.center_re - f64::from(d.x) * s,
                center_im: view.center_im + f64::from(d.y) * s,
                units_per_point: s,
            })));
        }
    } else if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        let zoom = ui.input(|i| i.zoom_delta());
        let factor = f64::from(zoom) * (f64::from(scroll) / 200.0).exp();
        if (factor - 1.0).abs() > 1e-6
            && let Some(p) = response.hover_pos()
        {
            let anchor = map.to_nyquist(p);
            let s = (view.units_per_point / factor).clamp(1e-9, 1e6);
            let c = map.rect.center();
            actions.push(Edit::SetNyquistBox(Some(NyquistBox {
                center_re: anchor.re - f64::from(p.x - c.x) * s,
                center_im: anchor.im + f64::from(p.y - c.y) * s,
                units_per_point: s,
            })));
        }
    }

    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 2.0, visuals.extreme_bg_color);
    let axis = Stroke::new(1.0, visuals.weak_text_color().gamma_multiply(0.6));
    let origin = map.to_screen(Complex64::new(0.0, 0.0));
    painter.hline(rect.x_range(), origin.y, axis);
    painter.vline(origin.x, rect.y_range(), axis);

    // The fill (and ribbon) by the GPU, under every line.
    match fill {
        FillMode::Gpu(buffer_id) => {
            let mut items = Vec::new();
            if session.options.show_ribbon {
                items.extend(derived.ribbon.iter().map(|b| FillItem {
                    params: FillParams::new(&b.value_set, b.bbox),
                    color: palette::ribbon(dark),
                }));
            }
            items.push(FillItem {
                params: FillParams::new(&derived.at_omega.value_set, derived.at_omega_bbox),
                color: palette::fill(dark),
            });
            painter.add(FillCallback::paint_callback(
                rect,
                buffer_id,
                &items,
                &map.window(),
            ));
        }
        FillMode::None => {
            painter.text(
                rect.left_bottom() + egui::vec2(6.0, -6.0),
                egui::Align2::LEFT_BOTTOM,
                "(fill needs the wgpu renderer)",
                egui::FontId::proportional(11.0),
                visuals.weak_text_color(),
            );
        }
    }

    let text_color = visuals.text_color();
    let a = &derived.at_omega;
    // Presentation mode draws every line and marker thicker; a lesson step's highlights get a
    // halo under them (drawn first) and a heavier stroke.
    let ls = line_scale(session);
    let hl = |h: Highlight| session.lesson.highlights(h);
    let halo = Stroke::new(HALO_WIDTH * ls, palette::HIGHLIGHT);
    let weight = |h: Highlight| if hl(h) { 2.0 * ls } else { ls };
    if session.options.show_nominal_curve {
        let pts: Vec<Pos2> = derived
            .nominal_curve
            .iter()
            .map(|&z| map.to_screen(z))
            .filter(|p| p.x.abs() < 1e5 && p.y.abs() < 1e5)
            .collect();
        painter.add(egui::Shape::line(
            pts,
            Stroke::new(1.2 * ls, text_color.gamma_multiply(0.5)),
        ));
    }
    if session.options.show_worst_curve {
        let pts: Vec<Pos2> = derived
            .worst_curve
            .iter()
            .map(|&z| map.to_screen(z))
            .filter(|p| p.x.abs() < 1e5 && p.y.abs() < 1e5)
            .collect();
        if hl(Highlight::WorstMember) {
            painter.add(egui::Shape::line(pts.clone(), halo));
        }
        let w = weight(Highlight::WorstMember);
        painter.add(egui::Shape::line(pts, Stroke::new(1.4 * w, palette::WORST)));
    }
    if session.options.show_disk && a.disk.radius.is_finite() {
        let r = (a.disk.radius / view.units_per_point) as f32;
        if r < 1e5 {
            let c = map.to_screen(a.disk.center);
            if hl(Highlight::Disk) {
                painter.circle_stroke(c, r, halo);
            }
            let w = weight(Highlight::Disk);
            painter.circle_stroke(c, r, Stroke::new(1.5 * w, palette::DISK));
        }
    }
    let edge_highlight = |p: Param| match p {
        Param::K => Highlight::KEdges,
        Param::Tau => Highlight::TauEdges,
        Param::Theta => Highlight::ThetaEdges,
    };
    for (edge, pl) in a.value_set.edges.iter().zip(&derived.edge_polylines) {
        let pts: Vec<Pos2> = pl.iter().map(|&z| map.to_screen(z)).collect();
        let h = edge_highlight(edge.id.varying);
        if hl(h) {
            painter.add(egui::Shape::line(pts.clone(), halo));
        }
        painter.add(egui::Shape::line(
            pts,
            Stroke::new(1.6 * weight(h), edge_color(edge.id.varying)),
        ));
    }
    // Critical line from L0 to -1, the CPR point.
    let l0 = map.to_screen(a.value_set.l0);
    let crit = map.to_screen(Complex64::new(-1.0, 0.0));
    if hl(Highlight::CriticalLine) {
        painter.line_segment([l0, crit], halo);
    }
    painter.line_segment(
        [l0, crit],
        Stroke::new(1.2 * weight(Highlight::CriticalLine), palette::CRITICAL),
    );
    let cpr = map.to_screen(a.cpr.point);
    if hl(Highlight::Cpr) {
        painter.circle_filled(cpr, 10.0 * ls, palette::HIGHLIGHT);
    }
    painter.circle_filled(cpr, 4.0 * ls, palette::CPR);
    let label = painter.layout_no_wrap(
        format!("rho_c = {:.3}", a.cpr.rho_c),
        egui::FontId::proportional(12.0),
        palette::CPR,
    );
    let label_rect =
        Rect::from_min_size(cpr + egui::vec2(6.0, -6.0 - label.size().y), label.size());
    painter.rect_filled(
        label_rect.expand(2.0),
        2.0,
        visuals.extreme_bg_color.gamma_multiply(0.8),
    );
    painter.galley(label_rect.min, label, palette::CPR);
    if session.options.show_members {
        let w = weight(Highlight::Members);
        for (_, z) in &derived.member_points {
            let p = map.to_screen(*z);
            if hl(Highlight::Members) {
                painter.circle_filled(p, 7.0 * ls, palette::HIGHLIGHT);
            }
            painter.circle_stroke(p, 3.0 * w, Stroke::new(1.5 * ls, palette::member(dark)));
        }
    }
    if let Some(z) = derived.worst_point {
        let p = map.to_screen(z);
        if p.x.abs() < 1e5 && p.y.abs() < 1e5 {
            if hl(Highlight::WorstMember) {
                painter.circle_filled(p, 12.0 * ls, palette::HIGHLIGHT);
            }
            let r = 5.0 * weight(Highlight::WorstMember);
            let diamond = vec![
                p + egui::vec2(0.0, -r),
                p + egui::vec2(r, 0.0),
                p + egui::vec2(0.0, r),
                p + egui::vec2(-r, 0.0),
            ];
            painter.add(egui::Shape::convex_polygon(
                diamond,
                palette::WORST,
                Stroke::new(1.0, text_color),
            ));
        }
    }
    if hl(Highlight::Nominal) {
        painter.circle_filled(l0, 10.0 * ls, palette::HIGHLIGHT);
    }
    painter.circle_filled(l0, 4.0 * weight(Highlight::Nominal), text_color);
    painter.text(
        l0 + egui::vec2(6.0, 4.0),
        egui::Align2::LEFT_TOP,
        "L0",
        egui::FontId::proportional(12.0),
        text_color,
    );
    painter.circle_filled(crit, 4.5 * ls, palette::CRITICAL);
    painter.text(
        crit + egui::vec2(-6.0, 4.0),
        egui::Align2::RIGHT_TOP,
        "-1",
        egui::FontId::proportional(12.0),
        palette::CRITICAL,
    );

    let (bbox_min, bbox_max) = derived.at_omega_bbox;
    let set_box = Rect::from_two_pos(map.to_screen(bbox_min), map.to_screen(bbox_max));
    match strip {
        Some(strip) => super::note_area(ui.ctx(), "nyquist_legend", strip),
        None => {
            let legend_at = legend_rect(rect, LEGEND_SIZE, &[crit, l0, cpr], set_box);
            legend(
                &painter,
                legend_at,
                dark,
                a.cpr.k_n,
                a.l_mult,
                text_color,
                visuals.extreme_bg_color,
            );
            super::note_area(ui.ctx(), "nyquist_legend", legend_at);
        }
    }

    // Hover readout.
    if let Some(p) = response.hover_pos() {
        let z = map.to_nyquist(p);
        let info = derived.hover_info(z, 8.0 * view.units_per_point);
        let mut text = format!(
            "z = {:.4} {} {:.4}j  ({})",
            z.re,
            if z.im < 0.0 { "-" } else { "+" },
            z.im.abs(),
            if info.inside {
                "in V(jw)"
            } else {
                "outside V(jw)"
            }
        );
        if let Some(label) = info.near_edge {
            text.push_str(&format!("\nnearest edge: {label}"));
        }
        painter.text(
            rect.right_bottom() + egui::vec2(-6.0, -6.0),
            egui::Align2::RIGHT_BOTTOM,
            text,
            egui::FontId::monospace(11.0),
            text_color,
        );
    }
}

/// The legend's rows (one per kind of line), and its size in points.
const LEGEND_ROWS: usize = 7;
pub const LEGEND_SIZE: Vec2 = Vec2::new(150.0, 16.0 * LEGEND_ROWS as f32 + 36.0);

/// Where the legend goes: the first of the top-left, top-right and bottom-left corners of
/// `rect` (the bottom right holds the hover readout) that covers none of the `marks` (-1, L0,
/// the CPR point) and the least of the value set's screen box; the top left when every corner
/// covers a mark.
pub fn legend_rect(rect: Rect, size: Vec2, marks: &[egui::Pos2], set_box: Rect) -> Rect {
    let m = 8.0;
    let corners = [
        Rect::from_min_size(rect.left_top() + egui::vec2(m, m), size),
        Rect::from_min_size(egui::pos2(rect.right() - m - size.x, rect.top() + m), size),
        Rect::from_min_size(
            egui::pos2(rect.left() + m, rect.bottom() - m - size.y),
            size,
        ),
    ];
    let score = |r: &Rect| {
        let covers_mark = marks.iter().any(|p| r.expand(6.0).contains(*p));
        let overlap = r.intersect(set_box);
        let area = if overlap.is_positive() {
            overlap.area()
        } else {
            0.0
        };
        (covers_mark, area)
    };
    corners
        .iter()
        .copied()
        .min_by(|a, b| {
            let (ma, aa) = score(a);
            let (mb, ab) = score(b);
            ma.cmp(&mb).then(aa.total_cmp(&ab))
        })
        .unwrap_or(corners[0])
}

/// The legend's rows: each kind of line's colour, name, and short name (the strip's).
fn legend_rows(dark: bool) -> [(Color32, &'static str, &'static str); LEGEND_ROWS] {
    [
        (palette::K_EDGE, "K-edges (segments)", "K-edges"),
        (palette::TAU_EDGE, "tau-edges (arcs)", "tau-edges"),
        (palette::THETA_EDGE, "theta-edges (arcs)", "theta-edges"),
        (palette::DISK, "uncertainty disk", "disk"),
        (palette::CRITICAL, "critical line to -1", "critical line"),
        (palette::member(dark), "family members", "members"),
        (palette::WORST, "worst member", "worst member"),
    ]
}

/// The legend of presentation mode: the rows side by side, wrapped into lines as wide as the
/// plane, under it; with k_N and l(w) where the caption does not show them.
struct LegendStrip {
    /// Each entry's offset from the strip's top left, its colour (None: text only) and text.
    entries: Vec<(Vec2, Option<Color32>, std::sync::Arc<egui::Galley>)>,
    height: f32,
}

impl LegendStrip {
    const SWATCH: f32 = 18.0;
    const GAP: f32 = 14.0;

    fn layout(ui: &egui::Ui, width: f32, dark: bool, values: Option<(f64, f64)>) -> Self {
        let font = egui::TextStyle::Body.resolve(ui.style());
        let color = ui.visuals().text_color();
        let mut items: Vec<(Option<Color32>, String)> = legend_rows(dark)
            .into_iter()
            .map(|(c, _, short)| (Some(c), short.to_string()))
            .collect();
        if let Some((k_n, l_mult)) = values {
            items.push((None, format!("k_N = {k_n:.3}, l(w) = {l_mult:.3}")));
        }
        let mut entries = Vec::new();
        let (mut x, mut y, mut row_h) = (0.0f32, 0.0f32, 0.0f32);
        for (swatch, text) in items {
            let galley = ui.painter().layout_no_wrap(text, font.clone(), color);
            let lead = if swatch.is_some() {
                Self::SWATCH + 4.0
            } else {
                0.0
            };
            let w = lead + galley.size().x;
            if x > 0.0 && x + w > width {
                x = 0.0;
                y += row_h + 2.0;
                row_h = 0.0;
            }
            row_h = row_h.max(galley.size().y);
            entries.push((Vec2::new(x, y), swatch, galley));
            x += w + Self::GAP;
        }
        Self {
            entries,
            height: y + row_h,
        }
    }

    fn paint(&self, painter: &egui::Painter, top_left: Pos2) {
        for (offset, swatch, galley) in &self.entries {
            let p = top_left + *offset;
            let mut text_at = p;
            if let Some(c) = swatch {
                let y = p.y + galley.size().y / 2.0;
                painter.line_segment(
                    [egui::pos2(p.x, y), egui::pos2(p.x + Self::SWATCH, y)],
                    Stroke::new(3.0, *c),
                );
                text_at.x += Self::SWATCH + 4.0;
            }
            painter.galley(text_at, galley.clone(), Color32::PLACEHOLDER);
        }
    }
}

fn legend(
    painter: &egui::Painter,
    rect: Rect,
    dark: bool,
    k_n: f64,
    l_mult: f64,
    text: Color32,
    bg: Color32,
) {
    let rows = legend_rows(dark);
    let top_left = rect.left_top();
    painter.rect_filled(rect, 3.0, bg.gamma_multiply(0.85));
    for (i, (color, label, _)) in rows.iter().enumerate() {
        let y = top_left.y + 8.0 + 16.0 * i as f32;
        painter.line_segment(
            [
                egui::pos2(top_left.x + 6.0, y),
                egui::pos2(top_left.x + 22.0, y),
            ],
            Stroke::new(2.0, *color),
        );
        painter.text(
            egui::pos2(top_left.x + 28.0, y),
            egui::Align2::LEFT_CENTER,
            *label,
            egui::FontId::proportional(11.0),
            text,
        );
    }
    let y = top_left.y + 8.0 + 16.0 * rows.len() as f32;
    painter.text(
        egui::pos2(top_left.x + 6.0, y),
        egui::Align2::LEFT_TOP,
        format!("k_N = {k_n:.3}\nl(w) = {l_mult:.3}"),
        egui::FontId::proportional(11.0),
        text,
    );
}
