//! Lesson mode (crates/app/src/panels/lesson.rs, crates/core/src/lesson/): stepping, tasks checked at the right
//! lambda and w, a malformed lesson file that keeps the state, links, persistence, the
//! classroom keys, and a snapshot of every built-in step (with assertions of what it shows).

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use robust_servo_app::RobustServoApp;
use robust_servo_app::panels::Edit;
use robust_servo_app::session::{Session, ThemeChoice, View};
use robust_servo_core::lesson::{Lesson, LessonId, builtin};
use robust_servo_core::model::Param;

use crate::harness::app as harness;

fn paper() -> &'static Lesson {
    builtin("paper").unwrap()
}

fn go(h: &mut Harness<'static, RobustServoApp>, step: usize) {
    h.state_mut().apply(Edit::GoToLessonStep {
        lesson_id: LessonId::paper(),
        step,
    });
    h.run();
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
}

/// The panel's progress line with `n` tasks solved, of the built-in lesson's tasks.
fn solved_of(n: usize) -> String {
    let tasks = paper().steps.iter().filter(|s| s.task.is_some()).count();
    format!("{n} of {tasks} tasks solved")
}

fn view_of(step: usize) -> View {
    paper().steps[step].state.view
}

/// The session shows step `i`'s state.
fn assert_at_step(app: &RobustServoApp, i: usize) {
    let st = &paper().steps[i].state;
    let a = app
        .session()
        .lesson
        .active
        .as_ref()
        .expect("a lesson is open");
    assert_eq!((a.lesson_id.as_str(), a.step), ("paper", i));
    assert_eq!(app.session().lambda_s, st.lambda_s);
    assert_eq!(app.session().omega_rad_s, st.omega_rad_s);
    assert_eq!(app.session().view, view_of(i));
    if let Some(amps) = &st.step_amplitudes_rev {
        assert_eq!(&app.session().options.step_amplitudes_rev, amps);
    }
    if let Some(n) = st.layers.normalised_steps {
        assert_eq!(app.session().options.normalised_steps, n);
    }
}

#[test]
fn next_previous_and_reset_set_each_steps_state() {
    let mut h = harness(Session::default());
    go(&mut h, 0);
    assert_at_step(h.state(), 0);
    assert!(h.query_by_label(&paper().steps[0].title).is_some());
    // Next by clicking, through every step.
    for i in 1..paper().steps.len() {
        h.get_by_label("Next >").click();
        h.run();
        assert_at_step(h.state(), i);
        assert!(
            h.query_by_label(&paper().steps[i].title).is_some(),
            "step {i}'s title"
        );
    }
    // Previous goes back one.
    h.get_by_label("< Previous").click();
    h.run();
    assert_at_step(h.state(), paper().steps.len() - 2);
    // Moving lambda inside a step keeps the step; Reset step restores its state.
    go(&mut h, 3);
    h.state_mut().apply(Edit::SetLambda(0.4));
    h.state_mut().apply(Edit::SetOmega(9.0));
    h.run();
    assert_eq!(h.state().session().lesson.active.as_ref().unwrap().step, 3);
    assert_eq!(h.state().session().lambda_s, 0.4);
    h.get_by_label("Reset step").click();
    h.run();
    assert_at_step(h.state(), 3);
    // Closing leaves the state as it is and hides the panel.
    h.state_mut().apply(Edit::CloseLesson);
    h.run();
    assert!(h.state().session().lesson.active.is_none());
    assert!(h.query_by_label("Reset step").is_none());
}

#[test]
fn the_disk_task_passes_and_fails_at_the_right_lambda_by_the_arrow_keys() {
    let mut h = harness(Session::default());
    let i = paper().find_step("design-disk").unwrap();
    go(&mut h, i);
    let lambda_min = h.state().derived().lambda_min_disk.lambda_s().unwrap();
    // The paper's figure (Fig. 5) within its 4 digits.
    assert!((lambda_min - 0.2635).abs() < 1e-4);
    assert!(!h.state().derived().lesson_outcome.as_ref().unwrap().solved);
    // Left arrow: lambda down by about 1.5 % per press to a round value, from the step's 0.6 s.
    let mut presses = 0;
    let mut expected = 0.6;
    while h.state().session().lambda_s > lambda_min * 1.02 {
        h.key_press(egui::Key::ArrowLeft);
        h.run();
        presses += 1;
        expected =
            robust_servo_app::session::key_step(expected, false, robust_servo_app::LAMBDA_KEY_STEP);
        assert!(presses < 100);
        let o = h.state().derived().lesson_outcome.clone().unwrap();
        if h.state().session().lambda_s > lambda_min * 1.02 {
            assert!(!o.solved, "at {}: {o:?}", h.state().session().lambda_s);
        }
    }
    let app = h.state();
    let lambda = app.session().lambda_s;
    assert_eq!(lambda, expected, "after {presses} presses");
    assert!(
        lambda >= lambda_min,
        "{lambda} went below {lambda_min} in one step"
    );
    let o = app.derived().lesson_outcome.as_ref().unwrap();
    assert!(o.solved, "{o:?}");
    assert!(app.session().lesson.is_solved("paper", "design-disk"));
    assert!(
        h.query_by_label_contains("Solved: the disk test just holds")
            .is_some()
    );
    // On below lambda_min (one or two presses of 1.5 % from inside the 2 % window): the test
    // fails (the task is solved before, though).
    for _ in 0..2 {
        if h.state().session().lambda_s >= lambda_min {
            h.key_press(egui::Key::ArrowLeft);
            h.run();
        }
    }
    let o = h.state().derived().lesson_outcome.clone().unwrap();
    assert!(h.state().session().lambda_s < lambda_min);
    assert!(!o.solved && o.feedback.contains("fails"), "{o:?}");
    assert!(h.state().session().lesson.is_solved("paper", "design-disk"));
    assert!(h.query_by_label_contains(&solved_of(1)).is_some());
}

#[test]
fn the_choice_task_checks_the_edge_the_analysis_finds() {
    let mut h = harness(Session::default());
    let i = paper().find_step("critical").unwrap();
    go(&mut h, i);
    // The edge by the library's own analysis at the step's lambda and w.
    let right = {
        let s = h.state().session();
        let plant = s.family.uncertain_plant();
        let c = robust_servo_core::model::ImcPd::design(&plant.nominal(), s.lambda_s).unwrap();
        let at = robust_servo_core::analysis::FrequencyAnalysis::new(&plant, &c, s.omega_rad_s);
        robust_servo_core::lesson::cpr_edge_kind(&at).unwrap()
    };
    assert_eq!(h.state().session().omega_rad_s, 5.0, "the task's own w");
    let label = |p: Param| match p {
        Param::K => "K",
        Param::Tau => "tau",
        Param::Theta => "theta",
    };
    let wrong = [Param::K, Param::Tau, Param::Theta]
        .into_iter()
        .find(|p| *p != right)
        .unwrap();
    h.get_by_label(label(wrong)).click();
    h.run();
    let o = h.state().derived().lesson_outcome.clone().unwrap();
    assert!(!o.solved && o.feedback.starts_with("Not "), "{o:?}");
    h.get_by_label(label(right)).click();
    h.run();
    let o = h.state().derived().lesson_outcome.clone().unwrap();
    assert!(o.solved, "{o:?}");
    // The task is about w = 5 even when the student moves w.
    h.state_mut().apply(Edit::SetOmega(20.0));
    h.run();
    assert!(h.state().derived().lesson_outcome.as_ref().unwrap().solved);
}

#[test]
fn a_malformed_lesson_file_keeps_the_state() {
    let mut h = harness(Session::default());
    go(&mut h, 4);
    h.state_mut().apply(Edit::SetLambda(0.33));
    h.run();
    let before = h.state().session().clone();
    let text = r#"{ "id": "mine", "title": "Mine", "steps": [
  { "id": "a", "title": "A", "section": "1", "text": "x",
    "state": { "lambda_s": 0.3, "omega_rad_s": 2, "veiw": "steps" } } ] }"#;
    let r = h.state_mut().open_lesson_json(text, "mine.json");
    let e = r.unwrap_err().to_string();
    assert!(e.contains("mine.json: line 3") && e.contains("veiw"), "{e}");
    h.state_mut().apply(Edit::OpenLessonJson {
        text: text.into(),
        source: "mine.json".into(),
    });
    h.run();
    assert!(h.state().error.is_some());
    assert_eq!(*h.state().session(), before, "nothing the user had is lost");
    // A lesson that takes a built-in id is refused too.
    let taken = text
        .replace("\"mine\"", "\"paper\"")
        .replace("veiw", "view");
    let e = h
        .state_mut()
        .open_lesson_json(&taken, "p.json")
        .unwrap_err();
    assert!(e.to_string().contains("built-in"), "{e}");
    assert_eq!(*h.state().session(), before);
    // The good file opens at its first step, and persists with the session.
    let good = text.replace("veiw", "view");
    h.state_mut().open_lesson_json(&good, "mine.json").unwrap();
    h.run();
    let s = h.state().session();
    assert_eq!(s.lesson.active.as_ref().unwrap().lesson_id, "mine");
    assert_eq!((s.lambda_s, s.omega_rad_s, s.view), (0.3, 2.0, View::Steps));
    let back = Session::from_json(&s.to_json(), "saved.json").unwrap();
    assert_eq!(&back, s);
    assert!(h.query_by_label("A").is_some());
}

#[test]
fn a_lesson_link_opens_its_step_in_one_edit() {
    use robust_servo_app::share;
    let mut h = harness(Session::default());
    let (recomputes, generation) = (h.state().recompute_count(), h.state().session_generation());
    let state = share::decode("lesson=paper&step=3").unwrap();
    h.state_mut().apply(Edit::ApplyLink(state));
    h.run();
    assert_at_step(h.state(), 2);
    // One edit: at most one recompute (this step's lambda and w are the defaults: none).
    assert!(h.state().recompute_count() <= recomputes + 1);
    assert_eq!(h.state().session_generation(), generation + 1);
    assert!(h.query_by_label(&paper().steps[2].title).is_some());
    // The link of this state names the step.
    let link = share::encode(&share::ShareState::from_session(h.state().session()));
    assert!(link.starts_with("lesson=paper&step=3&"), "{link}");
}

#[test]
fn progress_survives_a_saved_session() {
    let mut h = harness(Session::default());
    let i = paper().find_step("design-cdt").unwrap();
    go(&mut h, i);
    let lambda_min = h.state().derived().lambda_min_cdt.lambda_s().unwrap();
    h.state_mut().apply(Edit::SetLambda(lambda_min * 1.005));
    h.run();
    assert!(h.state().session().lesson.is_solved("paper", "design-cdt"));
    let json = h.state().session().to_json();
    let restored = Session::from_json(&json, "s.json").unwrap();
    let h2 = harness(restored);
    assert!(h2.state().session().lesson.is_solved("paper", "design-cdt"));
    assert_eq!(h2.state().session().lesson.active.as_ref().unwrap().step, i);
    assert!(h2.query_by_label(&paper().steps[i].title).is_some());
    // A session naming a step that does not exist is refused whole.
    let bad = json.replace(&format!("\"step\": {i}"), "\"step\": 99");
    assert!(bad != json);
    let e = Session::from_json(&bad, "bad.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a step 100"), "{e}");
}

#[test]
fn classroom_keys_sweep_hide_and_present() {
    let mut h = harness(Session::default());
    go(&mut h, 2);
    // Up / Down step w by about 5 %, Right / Left lambda by about 1.5 %, to round values.
    let (w0, l0) = (
        h.state().session().omega_rad_s,
        h.state().session().lambda_s,
    );
    h.key_press(egui::Key::ArrowUp);
    h.key_press(egui::Key::ArrowRight);
    h.run();
    let (w1, l1) = (
        h.state().session().omega_rad_s,
        h.state().session().lambda_s,
    );
    assert!(
        (w1 / w0 / robust_servo_app::OMEGA_KEY_STEP - 1.0).abs() < 2.6e-3,
        "{w0} -> {w1}"
    );
    assert!(
        (l1 / l0 / robust_servo_app::LAMBDA_KEY_STEP - 1.0).abs() < 2.6e-3,
        "{l0} -> {l1}"
    );
    // Space plays a sweep of w upward over the range; the value set follows each frame, and
    // w comes back when it ends.
    let w_before = h.state().session().omega_rad_s;
    h.key_press(egui::Key::Space);
    h.step();
    assert!(h.state().sweep_playing());
    let mut last = 0.0;
    let mut frames = 0;
    while h.state().sweep_playing() {
        let w = h.state().session().omega_rad_s;
        assert!(w >= last, "the sweep goes up: {w} after {last}");
        assert_eq!(h.state().derived().at_omega.omega_rad_s, w);
        last = w;
        h.step();
        frames += 1;
        assert!(frames <= 40, "the sweep ends (8 s of 0.25 s frames)");
    }
    let (lo, hi) = h.state().derived().omega_range_rad_s();
    assert!(last > lo * 10.0 && last < hi, "{last}");
    assert_eq!(h.state().session().omega_rad_s, w_before, "w is put back");
    // Page Down: the next step.
    h.key_press(egui::Key::PageDown);
    h.run();
    assert_at_step(h.state(), 3);
    // H hides the design panel; P turns presentation mode on (a larger UI).
    assert!(h.query_by_label("IMC-PD design").is_some());
    h.key_press(egui::Key::H);
    h.run();
    assert!(h.query_by_label("IMC-PD design").is_none());
    assert!(h.state().design_panel_hidden());
    h.key_press(egui::Key::P);
    h.run();
    assert!(h.state().session().options.presentation);
    assert_eq!(h.ctx.zoom_factor(), robust_servo_app::PRESENTATION_ZOOM);
    h.key_press(egui::Key::P);
    h.run();
    assert_eq!(h.ctx.zoom_factor(), 1.0);
}

#[test]
fn the_projector_theme_is_light_with_pure_white_and_black() {
    let s = Session {
        theme: ThemeChoice::Projector,
        ..Session::default()
    };
    let h = harness(s);
    let v = &h.ctx.global_style().visuals;
    assert!(!v.dark_mode);
    assert_eq!(v.panel_fill, egui::Color32::WHITE);
    assert_eq!(v.override_text_color, Some(egui::Color32::BLACK));
}

/// A snapshot of each built-in step, rendered by wgpu, with what it must show asserted: the
/// step's title, its view and state, and its task's feedback where it has one.
#[test]
fn snapshot_every_builtin_step() {
    let mut h = crate::harness::app_wgpu(Session::default());
    let mut failures = Vec::new();
    for (i, step) in paper().steps.iter().enumerate() {
        go(&mut h, i);
        h.run();
        assert_at_step(h.state(), i);
        assert!(h.query_by_label(&step.title).is_some(), "{}", step.id);
        if step.task.is_some() {
            let fb = &h
                .state()
                .derived()
                .lesson_outcome
                .as_ref()
                .unwrap()
                .feedback;
            assert!(h.query_by_label(fb).is_some(), "{}: {fb}", step.id);
        }
        crate::snapshots::mask_timing(&mut h);
        if let Err(e) = h.try_snapshot(format!("lesson_{:02}_{}", i + 1, step.id)) {
            failures.push(e.to_string());
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// Solves the `design-disk` step's task by the Left key, from the step's own lambda.
fn solve_disk_task(h: &mut Harness<'static, RobustServoApp>) {
    let lambda_min = h.state().derived().lambda_min_disk.lambda_s().unwrap();
    let mut presses = 0;
    while h.state().session().lambda_s > lambda_min * 1.02 {
        h.key_press(egui::Key::ArrowLeft);
        h.run();
        presses += 1;
        assert!(presses < 100);
    }
    assert!(h.state().derived().lesson_outcome.as_ref().unwrap().solved);
}

#[test]
fn solved_before_shows_only_when_a_task_is_solved_again() {
    let mut h = harness(Session::default());
    let i = paper().find_step("design-disk").unwrap();
    go(&mut h, i);
    assert!(h.query_by_label("(solved before)").is_none());
    // The first solve: the feedback says solved, and nothing says "before".
    solve_disk_task(&mut h);
    assert!(h.state().session().lesson.is_solved("paper", "design-disk"));
    assert!(
        h.query_by_label_contains("Solved: the disk test just holds")
            .is_some()
    );
    assert!(
        h.query_by_label("(solved before)").is_none(),
        "a first solve is not a solve before"
    );
    // Away (Next) and back (Previous): the step opens at its own lambda, solved before.
    h.get_by_label("Next >").click();
    h.run();
    h.get_by_label("< Previous").click();
    h.run();
    assert_at_step(h.state(), i);
    assert!(!h.state().derived().lesson_outcome.as_ref().unwrap().solved);
    assert!(h.query_by_label("(solved before)").is_some());
    // Solved again: both.
    solve_disk_task(&mut h);
    assert!(
        h.query_by_label_contains("Solved: the disk test just holds")
            .is_some()
    );
    assert!(h.query_by_label("(solved before)").is_some());
    assert!(h.query_by_label_contains(&solved_of(1)).is_some());
}

/// The k_N peak step with frames of `dt` seconds (fine enough for the sweep to land within
/// the task's 5 % of the peak).
fn at_peak_step(dt: f32) -> (Harness<'static, RobustServoApp>, usize) {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_step_dt(dt)
        .build_eframe(|cc| RobustServoApp::with_creation_context(cc, Session::default()));
    h.run();
    let i = paper().find_step("k-n-peak").unwrap();
    go(&mut h, i);
    (h, i)
}

#[test]
fn the_sweep_solves_no_task_and_puts_w_back() {
    let (mut h, _) = at_peak_step(0.05);
    let w0 = h.state().session().omega_rad_s;
    assert!(!h.state().derived().lesson_outcome.as_ref().unwrap().solved);
    // Space: the sweep plays to its end.
    h.key_press(egui::Key::Space);
    h.step();
    let mut over_the_peak = false;
    let mut frames = 0;
    while h.state().sweep_playing() {
        // The check passes while w crosses the peak: the sweep would solve the task.
        over_the_peak |= h.state().derived().lesson_outcome.as_ref().unwrap().solved;
        assert!(!h.state().session().lesson.is_solved("paper", "k-n-peak"));
        h.step();
        frames += 1;
        assert!(frames < 400, "the sweep ends");
    }
    assert!(over_the_peak, "the sweep passed within 5 % of the k_N peak");
    assert!(frames as f64 * 0.05 >= robust_servo_app::SWEEP_DURATION_S - 0.1);
    h.run();
    let app = h.state();
    assert_eq!(app.session().omega_rad_s, w0, "w is back where it was");
    assert!(!app.derived().lesson_outcome.as_ref().unwrap().solved);
    assert!(!app.session().lesson.is_solved("paper", "k-n-peak"));
    assert!(h.query_by_label_contains(&solved_of(0)).is_some());
    assert!(h.query_by_label("(solved before)").is_none());

    // Stopped midway by Space again: w is put back too.
    h.key_press(egui::Key::Space);
    for _ in 0..30 {
        h.step();
    }
    assert!(h.state().sweep_playing());
    assert!(h.state().session().omega_rad_s != w0, "the sweep moved w");
    h.key_press(egui::Key::Space);
    h.step();
    assert!(!h.state().sweep_playing());
    h.run();
    assert_eq!(h.state().session().omega_rad_s, w0);
    assert!(!h.state().session().lesson.is_solved("paper", "k-n-peak"));

    // The student's own w at the peak still solves it (Up key presses, 5 % each).
    let peak = h.state().derived().analysis.peaks.cdt.omega_rad_s;
    let mut presses = 0;
    while h.state().session().omega_rad_s < peak * 0.97 {
        h.key_press(egui::Key::ArrowUp);
        h.run();
        presses += 1;
        assert!(presses < 100);
    }
    assert!(h.state().session().lesson.is_solved("paper", "k-n-peak"));
}

#[test]
fn a_step_opened_during_a_sweep_keeps_its_own_w() {
    let (mut h, i) = at_peak_step(0.25);
    h.key_press(egui::Key::Space);
    h.step();
    h.step();
    assert!(h.state().sweep_playing());
    h.key_press(egui::Key::PageDown);
    h.step();
    h.step();
    assert!(!h.state().sweep_playing(), "a new step ends the sweep");
    for _ in 0..3 {
        h.step();
    }
    assert_at_step(h.state(), i + 1);
}

/// The "why Td = tau0?" step's task solved as a student does it: the design point pressed on
/// the IMC-PD line and dragged off it, to a robust PD with a larger Kp than the line allows.
#[test]
fn the_why_td_tau0_task_is_solved_by_dragging_the_point_off_the_imc_line() {
    use robust_servo_app::panels::plane::design_point;
    use robust_servo_app::session::Design;
    let i = paper()
        .steps
        .iter()
        .position(|s| s.id == "why-td-tau0")
        .unwrap();
    let (mut h, sink) = crate::plane::harness_at(Session::default(), (1280.0, 800.0), false);
    go(&mut h, i);
    h.run();
    assert_at_step(h.state(), i);
    let o = h.state().derived().lesson_outcome.clone().unwrap();
    assert!(!o.solved && o.feedback.contains("Kp"), "{o:?}");
    let f = crate::plane::frame(&h, &sink);
    let app = h.state();
    // The line's largest robust Kc, 1/(lambda_min K0) (Eq. 18), and a PD with half as much
    // again at Kd / Kp = 0.07 s, inside the box's robust region (it reaches Kp = 3.6 there).
    let limit = 1.0
        / (app.derived().lambda_min_cdt.lambda_s().unwrap() * app.derived().plant.nominal().k());
    let from = f.to_screen(design_point(app.session(), app.derived()));
    let to = f.to_screen([1.5 * limit, 0.07 * 1.5 * limit]);
    crate::plane::drag(&mut h, from, to);
    let app = h.state();
    let Design::Free(free) = app.session().design else {
        panic!("the drag left the IMC-PD: {:?}", app.session().design);
    };
    assert!(
        (free.controller().kp() / (1.5 * limit) - 1.0).abs() < 0.02,
        "{free:?}"
    );
    let o = app.derived().lesson_outcome.clone().unwrap();
    assert!(o.solved, "{o:?}");
    assert!(h.query_by_label(&o.feedback).is_some(), "{}", o.feedback);
}
