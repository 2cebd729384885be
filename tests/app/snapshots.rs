//! Snapshot tests of the whole app and of each view at fixed states, rendered by egui_kittest's
//! wgpu renderer (lavapipe on a machine without a GPU). The PNGs live in tests/snapshots/;
//! `UPDATE_SNAPSHOTS=1` rewrites them (review every one by eye before committing).

use eframe::egui;
use egui_kittest::Harness;
use robust_servo_app::RobustServoApp;
use robust_servo_app::session::{Session, ThemeChoice, View};

fn harness(session: Session) -> Harness<'static, RobustServoApp> {
    let mut h = crate::harness::app_wgpu(session);
    mask_timing(&mut h);
    h
}

/// The recompute time is wall-clock time: masked out of every snapshot. The mask has a fixed
/// width, wider than any "Last recompute: ... ms" label, so that its own size does not
/// depend on how long the text happens to be.
pub(crate) fn mask_timing(h: &mut Harness<'static, RobustServoApp>) {
    use egui_kittest::kittest::Queryable as _;
    let rect = h.get_by_label_contains("Last recompute").rect();
    let fixed = egui::Rect::from_min_size(rect.min, egui::vec2(240.0, rect.height()));
    h.mask(fixed.expand(2.0));
}

/// The readouts the design panel shows, read back from the accessibility tree of the frame,
/// against the library's analysis of the same family, lambda and w (4 decimals shown: within
/// 5e-5 plus rounding room).
fn assert_readouts(h: &Harness<'static, RobustServoApp>, lambda: f64, omega: f64) {
    use egui_kittest::kittest::{NodeT as _, Queryable as _};
    use robust_servo_core::analysis::FrequencyAnalysis;
    use robust_servo_core::analysis::design::{DesignSearch, RobustnessTest};
    use robust_servo_core::model::{Family, ImcPd};
    let up = Family::table2().uncertain_plant();
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let search = DesignSearch::new(&up).unwrap();
    let peaks = search.peaks(lambda);
    let fa = FrequencyAnalysis::new(&up, &c, omega);
    // egui gives a label's text to accesskit as the node's value, a button's as its label;
    // a label's text comes twice in a row (the label and its text run): kept once. The typed
    // value fields (lambda, w) are inputs, not readouts.
    let mut labels: Vec<String> = h
        .get_all_by(|n| n.label().is_some() || n.value().is_some())
        .filter(|n| {
            let input = |n: &egui_kittest::Node<'_>| {
                n.accesskit_node().role() == egui::accesskit::Role::TextInput
            };
            !input(n) && !n.parent().is_some_and(|p| input(&p))
        })
        .filter_map(|n| {
            let n = n.accesskit_node();
            n.value().or_else(|| n.label())
        })
        .collect();
    labels.dedup();
    let close = |shown: f64, want: f64, what: &str| {
        assert!(
            (shown - want).abs() <= 5.1e-5,
            "{what}: the app shows {shown}, the analysis gives {want}"
        );
    };
    // "0.7453  at w = 7.80 rad/s": the disk test's peak, then the CDT's.
    let peaks_shown: Vec<f64> = labels
        .iter()
        .filter(|l| l.contains("  at w = "))
        .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(peaks_shown.len(), 2, "{labels:?}");
    close(peaks_shown[0], peaks.disk.value, "max |T0| l");
    close(peaks_shown[1], peaks.cdt.value, "max k_N");
    // ... and where: "at w = 7.75 rad/s", to 2 decimals.
    let peak_omegas: Vec<f64> = labels
        .iter()
        .filter_map(|l| l.split("  at w = ").nth(1))
        .map(|w| w.trim_end_matches(" rad/s").parse().unwrap())
        .collect();
    for (shown, want, what) in [
        (peak_omegas[0], peaks.disk.omega_rad_s, "the disk peak's w"),
        (peak_omegas[1], peaks.cdt.omega_rad_s, "the k_N peak's w"),
    ] {
        assert!(
            (shown - want).abs() <= 5.1e-3,
            "{what}: the app shows {shown}, the analysis gives {want}"
        );
    }
    // "lambda_min: disk 0.2635 s (w = 7.80), CDT 0.1960 s (w = 13.29)".
    let lm = labels
        .iter()
        .find(|l| l.starts_with("lambda_min: disk "))
        .unwrap_or_else(|| panic!("no lambda_min readout in {labels:?}"));
    let nums: Vec<f64> = lm
        .split(|ch: char| !(ch.is_ascii_digit() || ch == '.'))
        .filter_map(|t| t.parse().ok())
        .collect();
    close(
        nums[0],
        search.lambda_min(RobustnessTest::Disk).lambda_s().unwrap(),
        "lambda_min disk",
    );
    close(
        nums[2],
        search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap(),
        "lambda_min CDT",
    );
    // The plain numbers of the readout grids, in order: Kc, Td; the family's worst margins GM,
    // PM, DM, Ms, Mt (where finite); l(w), |T0|, rho_c, k_N. Each to its shown digits.
    let plain: Vec<f64> = labels
        .iter()
        .filter_map(|l| l.trim().parse().ok())
        .collect();
    let m = robust_servo_core::analysis::family_margins(
        &search,
        robust_servo_core::analysis::NegativeReach::of(&search).as_ref(),
        lambda,
    )
    .unwrap();
    let mut want = vec![(c.kc(), 5.1e-5), (c.td_s(), 5.1e-5)];
    // Below lambda_min (CDT) a member is unstable: the phase margin reads "unstable".
    let pm_unstable = m.phase_margin_deg.reason
        == Some(robust_servo_core::analysis::MarginReason::NegativePhaseMargin);
    assert_eq!(
        pm_unstable,
        labels.iter().any(|l| l.as_str() == "unstable"),
        "{labels:?}: the phase margin {:?}",
        m.phase_margin_deg
    );
    for (v, tol) in [
        (m.gain_margin.value, 5.1e-4),
        (m.phase_margin_deg.value.filter(|_| !pm_unstable), 5.1e-3),
        (m.delay_margin_s.value, 5.1e-5),
        (m.ms.value, 5.1e-4),
        (m.mt.value, 5.1e-4),
    ] {
        if let Some(v) = v {
            want.push((v, tol));
        }
    }
    want.extend([fa.l_mult, fa.t0_abs, fa.cpr.rho_c, fa.cpr.k_n].map(|v| (v, 5.1e-5)));
    let found = plain.windows(want.len()).any(|w| {
        w.iter()
            .zip(&want)
            .all(|(a, (b, tol))| (a - b).abs() <= *tol)
    });
    assert!(found, "readouts {plain:?}, the analysis gives {want:?}");
}

/// Every text the last frame paints where it can be seen (inside its clip rect): labels,
/// table cells, plot labels and the readouts painted on the Nyquist plane, in paint order.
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

/// Asserts that the frame paints each of `wanted` (whole texts) where it can be seen.
fn assert_paints(h: &Harness<'static, RobustServoApp>, wanted: &[String]) {
    let texts = painted_texts(h);
    for w in wanted {
        assert!(
            texts.iter().any(|t| t == w),
            "the frame does not show {w:?}; it shows {texts:?}"
        );
    }
}

/// The Nyquist plane's painted readouts at (lambda, w) by the library's analysis of Table 2:
/// the legend's k_N and l(w) and the CPR point's rho_c, to their 3 shown decimals.
fn nyquist_readouts(lambda: f64, omega: f64) -> Vec<String> {
    use robust_servo_core::analysis::FrequencyAnalysis;
    use robust_servo_core::model::{Family, ImcPd};
    let up = Family::table2().uncertain_plant();
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    let fa = FrequencyAnalysis::new(&up, &c, omega);
    vec![
        format!("k_N = {:.3}\nl(w) = {:.3}", fa.cpr.k_n, fa.l_mult),
        format!("rho_c = {:.3}", fa.cpr.rho_c),
    ]
}

/// lambda_min by both tests as the paper gives them for Table 2 (Fig. 5: disk 0.2635 s; CDT
/// 0.196 s), as the design panel's buttons show them.
fn paper_lambda_min_buttons() -> Vec<String> {
    vec!["Disk: 0.2635".to_string(), "CDT: 0.1960".to_string()]
}

fn session(lambda_s: f64, omega_rad_s: f64, view: View) -> Session {
    Session {
        lambda_s,
        omega_rad_s,
        view,
        ..Session::default()
    }
}

#[test]
fn app_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Overview));
    assert!(h.state().error.is_none());
    assert_readouts(&h, 0.265, 5.0);
    h.snapshot("app_paper_defaults");
}

#[test]
fn app_below_lambda_min_cdt() {
    let mut h = harness(session(0.18, 13.0, View::Overview));
    let d = &h.state().derived();
    assert!(
        d.analysis.peaks.cdt.value > 1.0,
        "lambda 0.18 is below lambda_min (CDT)"
    );
    assert_readouts(&h, 0.18, 13.0);
    h.snapshot("app_below_lambda_min_cdt");
}

#[test]
fn app_dark_theme() {
    let mut s = session(0.265, 5.0, View::Overview);
    s.theme = ThemeChoice::Dark;
    let mut h = harness(s);
    assert_readouts(&h, 0.265, 5.0);
    h.snapshot("app_dark_theme");
}

#[test]
fn nyquist_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Nyquist));
    assert_readouts(&h, 0.265, 5.0);
    assert_paints(&h, &nyquist_readouts(0.265, 5.0));
    assert_paints(&h, &["Nyquist, w = 5.000 rad/s".to_string()]);
    h.snapshot("nyquist_paper_defaults");
}

#[test]
fn nyquist_wrapped_value_set() {
    let mut h = harness(session(0.265, 120.0, View::Nyquist));
    assert_readouts(&h, 0.265, 120.0);
    assert_paints(&h, &nyquist_readouts(0.265, 120.0));
    h.snapshot("nyquist_wrapped_w120");
}

#[test]
fn nyquist_wrapped_value_set_zoomed() {
    // Zoomed on the origin: the set wraps around it, leaving a hole.
    let mut s = session(0.265, 120.0, View::Nyquist);
    s.nyquist_box = Some(robust_servo_app::session::NyquistBox {
        center_re: 0.0,
        center_im: 0.0,
        units_per_point: 0.13 / 360.0,
    });
    let mut h = harness(s);
    // Zooming moves no readout: the same numbers as the whole plane's.
    assert_readouts(&h, 0.265, 120.0);
    assert_paints(&h, &nyquist_readouts(0.265, 120.0));
    h.snapshot("nyquist_wrapped_w120_zoomed");
}

#[test]
fn nyquist_ribbon() {
    let mut s = session(0.265, 5.0, View::Nyquist);
    s.options.show_ribbon = true;
    let mut h = harness(s);
    assert_readouts(&h, 0.265, 5.0);
    assert_paints(&h, &nyquist_readouts(0.265, 5.0));
    h.snapshot("nyquist_ribbon");
}

#[test]
fn curves_paper_defaults() {
    let mut h = harness(session(0.265, 5.0, View::Curves));
    assert_readouts(&h, 0.265, 5.0);
    assert_paints(&h, &paper_lambda_min_buttons());
    assert_paints(&h, &["Robustness over w at lambda = 0.2650 s".to_string()]);
    h.snapshot("curves_paper_defaults");
}

#[test]
fn steps_paper_defaults() {
    use robust_servo_app::derived::{STEP_DURATION_S, STEP_SEED};
    use robust_servo_core::analysis::design::DesignSearch;
    use robust_servo_core::analysis::worst_at_peak;
    use robust_servo_core::model::{Family, ImcPd};
    use robust_servo_core::sim::{
        ServoParams, simulate_step_linear, simulate_step_linear_plant, simulate_step_nonlinear,
    };
    let mut h = harness(session(0.265, 5.0, View::Steps));
    assert_readouts(&h, 0.265, 5.0);
    assert_paints(&h, &paper_lambda_min_buttons());
    assert_paints(
        &h,
        &["family's lambda_min: disk 0.2635 s, CDT 0.1960 s".to_string()],
    );
    // The metrics table, each cell by the library's simulation of the same loop: the servo
    // at each amplitude (the view's seed), the worst member of the box at the k_N peak and
    // the nominal plant, both linear unit steps.
    let up = Family::table2().uncertain_plant();
    let c = ImcPd::design(&up.nominal(), 0.265).unwrap();
    let mut wanted = Vec::new();
    let mut measured = |m: &robust_servo_core::sim::StepMetrics, last: String| {
        wanted.push(format!("{:.2} %", m.overshoot_pct));
        wanted.push(format!("{:.3} s", m.settling_time_s.expect("settled")));
        wanted.push(last);
    };
    for a in [0.25, 0.5, 1.0] {
        let r = simulate_step_nonlinear(&ServoParams::default(), &c, a, STEP_DURATION_S, STEP_SEED)
            .unwrap();
        let m = r.metrics;
        measured(
            &m,
            format!(
                "{:.4} rev, {:.1} %",
                m.final_value_rev,
                100.0 * m.final_fraction
            ),
        );
    }
    let search = DesignSearch::new(&up).unwrap();
    let worst = worst_at_peak(&search, 0.265, &search.peaks(0.265).cdt).unwrap();
    let worst_step = simulate_step_linear_plant(&worst.plant, &c, 1.0, STEP_DURATION_S);
    let nominal_step = simulate_step_linear(&up.nominal(), &c, 1.0, STEP_DURATION_S);
    for m in [worst_step.unwrap().metrics, nominal_step.unwrap().metrics] {
        measured(&m, format!("{:.1} % (unit step)", 100.0 * m.final_fraction));
    }
    assert_paints(&h, &wanted);
    h.snapshot("steps_paper_defaults");
}

#[test]
fn family_table() {
    let mut h = harness(session(0.265, 5.0, View::Family));
    assert_readouts(&h, 0.265, 5.0);
    // Table 2 of the paper, each member's cells; the nominal is the columns' mean and the
    // box Q their range (Eqs. 6 and 10), computed here from the paper's columns.
    let amplitudes = [
        "0.125", "0.25", "0.375", "0.5", "0.625", "0.75", "0.875", "1",
    ];
    let k = [
        2.2858, 2.2669, 2.3935, 2.5229, 2.7573, 2.8144, 2.8499, 2.9354,
    ];
    let tau = [
        0.0883, 0.1453, 0.2019, 0.2516, 0.3062, 0.3523, 0.3461, 0.3658,
    ];
    let theta = [
        0.1499, 0.1411, 0.1192, 0.1045, 0.0825, 0.0693, 0.0736, 0.0687,
    ];
    let mut wanted: Vec<String> = amplitudes.iter().map(|a| a.to_string()).collect();
    for column in [&k, &tau, &theta] {
        wanted.extend(column.iter().map(|v| format!("{v:.4}")));
        let mean = column.iter().sum::<f64>() / column.len() as f64;
        let (lo, hi) = column
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        wanted.push(format!("{mean:.4}"));
        wanted.push(format!("[{lo:.4}, {hi:.4}]"));
    }
    assert_paints(&h, &wanted);
    h.snapshot("family_table");
}

#[test]
fn family_after_campaign() {
    // The simulated campaign (worker thread) to its end, then the fit against the record.
    let mut h = harness(session(0.265, 5.0, View::Family));
    h.state_mut()
        .apply(robust_servo_app::panels::Effect::RunCampaign);
    let start = std::time::Instant::now();
    while h.state().ident.busy() {
        assert!(
            start.elapsed().as_secs() < 300,
            "the campaign should end within 5 minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
    }
    h.run();
    mask_timing(&mut h);
    let app = h.state();
    assert!(app.ident.error.is_none(), "{:?}", app.ident.error);
    let c = app.ident.campaign.as_ref().expect("a campaign result");
    assert_eq!(c.members.len(), 8);
    eprintln!("campaign took {:.1} s", start.elapsed().as_secs_f64());
    h.snapshot("family_after_campaign");
}

#[test]
fn steps_normalised_below_lambda_min_cdt() {
    // lambda = 0.15 < lambda_min (CDT): the worst member's linear step diverges beside the
    // family band (normalised view), cut where it leaves the plot and marked there; its
    // metrics row says so.
    let mut s = session(0.15, 13.0, View::Steps);
    s.options.normalised_steps = true;
    let mut h = harness(s);
    let worst = h.state().derived().worst.expect("a worst member");
    assert!(worst.destabilising);
    let robust_servo_app::derived::StepsState::Ready(steps) = &h.state().derived().steps else {
        panic!("no steps");
    };
    let y = &steps
        .worst
        .as_ref()
        .expect("its step")
        .as_ref()
        .unwrap()
        .signals
        .y_rev;
    // Diverging: the late samples swing far beyond the set point.
    let late = y[y.len() * 3 / 4..]
        .iter()
        .fold(0.0f64, |m, v| m.max((v - 1.0).abs()));
    assert!(late > 1.0, "late deviation {late}");
    {
        use egui_kittest::kittest::Queryable as _;
        assert!(h.query_by_label("diverges").is_some());
    }
    h.snapshot("steps_normalised_below_lambda_min_cdt");
}

#[test]
fn steps_raw_below_lambda_min_cdt() {
    // lambda = 0.19, just below lambda_min (CDT) = 0.196: in rev, the worst member's step
    // scaled to 1 rev grows out of the plot ("diverges" where it leaves), the band around each
    // amplitude, the y range the stable curves'.
    let mut h = harness(session(0.19, 13.0, View::Steps));
    let robust_servo_app::derived::StepsState::Ready(steps) = &h.state().derived().steps else {
        panic!("no steps");
    };
    assert!(steps.raw_view.worst_diverges_at.is_some());
    h.snapshot("steps_raw_below_lambda_min_cdt");
}

#[test]
fn plane_region_paper_defaults() {
    // The controller plane of Table 2's box with its region: pixels where the library's
    // region says (computed here on its own), then the snapshot.
    use robust_servo_app::derived::REGION_RAYS;
    use robust_servo_app::panels::palette;
    use robust_servo_app::panels::plane::{LEGEND, PlaneFrame};
    use robust_servo_app::platform::RectSink;
    use robust_servo_core::analysis::{Plane, region};
    use robust_servo_core::cancel::CancelToken;
    use robust_servo_core::model::Controller;
    use robust_servo_core::model::Family;
    let mut h = crate::harness::app_wgpu(session(0.265, 5.0, View::Plane));
    let sink = RectSink::install(&h.ctx);
    crate::plane::wait_for_region(&mut h);
    h.run();
    mask_timing(&mut h);
    let rect = sink
        .take()
        .into_iter()
        .find(|(n, _)| *n == "plane_plot")
        .expect("the plane was drawn")
        .1;
    let app = h.state();
    let f = PlaneFrame::new(app.session(), app.derived(), rect);
    let plant = Family::table2().uncertain_plant();
    let reg = region(&plant, &Plane::pd(0.0), REGION_RAYS, &CancelToken::new()).unwrap();
    let texts = painted_texts(&h);
    for want in LEGEND {
        assert!(texts.iter().any(|t| t == want), "no legend row {want:?}");
    }
    let legend_zone = egui::Rect::from_min_max(
        egui::pos2(f.plot.right() - 230.0, f.plot.top()),
        egui::pos2(f.plot.right(), f.plot.top() + 70.0),
    );
    let imc = reg.imc_line.as_ref().unwrap();
    // Clear of the IMC-PD line, its ticks' and lambda_min's labels and the design point: the
    // fills show there alone (grid lines aside).
    let mut marks: Vec<egui::Pos2> = imc.ticks.iter().map(|t| f.to_screen(t.1)).collect();
    marks.extend(
        imc.lambda_min_cdt
            .iter()
            .chain(&imc.lambda_min_disk)
            .map(|p| f.to_screen(*p)),
    );
    marks.push(f.to_screen(robust_servo_app::panels::plane::design_point(
        app.session(),
        app.derived(),
    )));
    let o = f.to_screen([0.0, 0.0]);
    let far = f.to_screen(imc.direction);
    let clear = |at: egui::Pos2| {
        let d = (far - o).normalized();
        let off_line = ((at - o).x * d.y - (at - o).y * d.x).abs();
        // The axes are the fill's edges (gains are >= 0): a point by them is half covered.
        f.plot.shrink(4.0).contains(at)
            && (at.x - o.x).abs() > 6.0
            && (o.y - at.y).abs() > 6.0
            && !legend_zone.contains(at)
            && off_line > 14.0
            && marks.iter().all(|m| (at - *m).length() > 90.0)
    };
    // On each ray: the middle of the disk test's first interval (disk colour) and the middle
    // between its end and the CDT's (CDT colour only: robust, the disk test undecided).
    let mut disk_points = Vec::new();
    let mut cdt_points = Vec::new();
    for ray in &reg.rays {
        let (Some(b), Some(k)) = (ray.box_intervals.first(), ray.disk_intervals.first()) else {
            continue;
        };
        let (Some(b_hi), Some(k_hi)) = (b.hi, k.hi) else {
            continue;
        };
        if b.lo != 0.0 || k.lo != 0.0 {
            continue;
        }
        // The disk's middle on every such ray; the band between the two ends only where it is
        // wide enough to hold a pixel of the CDT's colour alone.
        let mut checks = vec![(0.5 * k_hi, &mut disk_points)];
        if k_hi < 0.9 * b_hi {
            checks.push((0.5 * (k_hi + b_hi), &mut cdt_points));
        }
        for (g, out) in checks {
            if clear(f.to_screen(ray.point(g))) {
                out.push(ray.point(g));
            }
        }
        // The disk's middle lies by the IMC-PD line's ticks on most rays: a point farther
        // out on the ray's disk interval where it does not.
        if let Some(g) = [0.35, 0.7, 0.85]
            .map(|share| share * k_hi)
            .into_iter()
            .find(|g| {
                !clear(f.to_screen(ray.point(0.5 * k_hi))) && clear(f.to_screen(ray.point(*g)))
            })
        {
            disk_points.push(ray.point(g));
        }
    }
    // The disk test's region is the smallest and sits by the IMC-PD line's ticks near the
    // origin, so fewer of its points are clear of every mark.
    assert!(
        cdt_points.len() >= 3 && disk_points.len() >= 2,
        "points to check: {} CDT, {} disk",
        cdt_points.len(),
        disk_points.len()
    );
    let colors = palette::region(false);
    let bg = h.ctx.global_style().visuals.panel_fill;
    let image = h.render().expect("rendered");
    let ppp = h.ctx.pixels_per_point();
    // The colour most of a 5 x 5 pixel block shows (grid lines are one pixel wide).
    let block_colour = |p: egui::Pos2| -> [u8; 3] {
        let mut seen: Vec<([u8; 3], usize)> = Vec::new();
        for dy in -2i32..=2 {
            for dx in -2i32..=2 {
                let x = (p.x * ppp).round() as i32 + dx;
                let y = (p.y * ppp).round() as i32 + dy;
                let px = image.get_pixel(x as u32, y as u32).0;
                let c = [px[0], px[1], px[2]];
                match seen.iter_mut().find(|(s, _)| *s == c) {
                    Some(slot) => slot.1 += 1,
                    None => seen.push((c, 1)),
                }
            }
        }
        seen.into_iter().max_by_key(|(_, n)| *n).unwrap().0
    };
    let near = |a: [u8; 3], b: egui::Color32| {
        a.iter()
            .zip([b.r(), b.g(), b.b()])
            .all(|(x, y)| (i32::from(*x) - i32::from(y)).abs() <= 3)
    };
    let mut checked = [0usize; 3];
    for (points, color, what, slot) in [
        (&cdt_points, colors[1], "CDT", 1usize),
        (&disk_points, colors[2], "disk", 2),
    ] {
        for p in points.iter() {
            let at = f.to_screen(*p);
            let c = block_colour(at);
            assert!(
                near(c, color),
                "{what} point {p:?} at {at:?}: {c:?}, want {color:?}"
            );
            checked[slot] += 1;
        }
    }
    assert!(checked[1] >= 3 && checked[2] >= 2, "checked {checked:?}");
    // Left of the Kd axis (Kp < 0) no controller lies (a gain is >= 0): the plane's
    // background there.
    for share in [0.3, 0.6] {
        let p = [0.5 * f.x_range[0], share * f.y_range[1]];
        assert!(
            p[0] < 0.0 && Controller::pd(p[0], p[1], 0.0).is_err(),
            "{p:?}"
        );
        let got = block_colour(f.to_screen(p));
        assert!(near(got, bg), "outside at {p:?}: {got:?}, want {bg:?}");
    }
    h.snapshot("plane_region_paper_defaults");
}
