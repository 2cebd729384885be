//! Interaction tests of the app, headless (egui_kittest): the lambda slider drives the
//! readouts and the k_N curve, the snap buttons land on lambda_min, a malformed file shows an
//! error and keeps the state, an invalid family edit is not applied. File dialogs are not
//! opened: the code behind them is called with the text a dialog would have read.

use eframe::egui;
use egui_kittest::kittest::{NodeT, Queryable};
use robust_servo_app::RobustServoApp;
use robust_servo_app::derived::Derived;
use robust_servo_app::panels::{Edit, Effect};
use robust_servo_app::session::{Session, View};
use robust_servo_core::analysis::design::RobustnessTest;

use crate::harness::app as harness;
use std::time::{Duration, Instant};

fn k_n_curve(app: &RobustServoApp) -> Vec<f64> {
    app.derived().curves.points.iter().map(|p| p.k_n).collect()
}

#[test]
fn dragging_the_lambda_slider_changes_readouts_and_k_n_curve() {
    let mut h = harness(Session::default());
    let lambda_before = h.state().session().lambda_s;
    let peak_before = h.state().derived().analysis.peaks.cdt.value;
    let curve_before = k_n_curve(h.state());
    let readout_before = format!("{peak_before:.4}  at w");
    assert!(h.query_by_label_contains(&readout_before).is_some());

    let rect = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "lambda")
        .rect();
    // Press on the rail and drag towards small lambda.
    let start = egui::pos2(rect.left() + 0.55 * rect.width(), rect.center().y);
    let end = egui::pos2(rect.left() + 0.40 * rect.width(), rect.center().y);
    h.drag_at(start);
    h.run();
    for i in 1..=10 {
        let t = i as f32 / 10.0;
        h.hover_at(start + (end - start) * t);
        h.run();
    }
    h.drop_at(end);
    h.run();

    let app = h.state();
    assert!(
        app.session().lambda_s < lambda_before,
        "lambda {} should have dropped below {lambda_before}",
        app.session().lambda_s
    );
    assert!(
        (app.derived().controller.lambda_s() - app.session().lambda_s).abs() < 1e-15,
        "derived follows"
    );
    let peak_after = app.derived().analysis.peaks.cdt.value;
    assert!(peak_after > peak_before, "smaller lambda, larger max k_N");
    let curve_after = k_n_curve(app);
    assert_eq!(curve_after.len(), curve_before.len());
    assert!(
        curve_after
            .iter()
            .zip(&curve_before)
            .any(|(a, b)| (a - b).abs() > 1e-6)
    );
    let readout_after = format!("{peak_after:.4}  at w");
    assert!(
        h.query_by_label_contains(&readout_after).is_some(),
        "readout shows {readout_after}"
    );
    assert!(h.query_by_label_contains(&readout_before).is_none());
}

#[test]
fn malformed_family_csv_shows_an_error_and_keeps_the_state() {
    let mut h = harness(Session::default());
    h.state_mut().apply(Edit::SetLambda(0.3));
    h.run();
    let before = h.state().session().clone();
    let plant_before = h.state().derived().plant;
    // What the dialog would hand over: a header without theta, then a bad number.
    for (text, needle) in [
        ("label,K,tau\na,2.5,0.2\n", "theta"),
        ("label,K,tau,theta\na,abc,0.2,0.1\n", "not a number"),
        ("label,K,tau,theta\na,2.5,-0.2,0.1\n", "> 0"),
        ("", "no members"),
    ] {
        h.state_mut().apply(Edit::OpenFamilyCsv {
            text: text.into(),
            source: "bad.csv".into(),
        });
        h.run();
        let app = h.state();
        let err = app.error.clone().expect("an error is shown").to_string();
        assert!(err.contains("bad.csv"), "{err}");
        assert!(
            err.contains(needle) || err.contains("column"),
            "{err} lacks {needle}"
        );
        assert_eq!(*app.session(), before, "the session is kept");
        assert_eq!(app.derived().plant, plant_before);
        assert!(
            h.query_by_label_contains("Error: bad.csv").is_some(),
            "shown in the app"
        );
        h.state_mut().apply(Effect::DismissError);
    }
    // A good file is applied.
    let good = "label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\n";
    h.state_mut().apply(Edit::OpenFamilyCsv {
        text: good.into(),
        source: "good.csv".into(),
    });
    h.run();
    let app = h.state();
    assert!(app.error.is_none());
    assert_eq!(app.session().family.members().len(), 2);
    assert_eq!(app.derived().plant.param_box().k().lo(), 2.3);
}

#[test]
fn malformed_session_json_keeps_the_state() {
    let mut h = harness(Session::default());
    let before = h.state().session().clone();
    for text in ["{", "{\"lambda_s\": -1}", "{\"family\": {\"members\": []}}"] {
        h.state_mut().apply(Edit::OpenSessionJson {
            text: text.into(),
            source: "s.json".into(),
        });
        h.run();
        assert!(h.state().error.is_some(), "{text}");
        assert_eq!(*h.state().session(), before);
    }
    // Round trip.
    let mut s = Session {
        lambda_s: 0.4,
        view: View::Curves,
        ..Session::default()
    };
    s.options.show_ribbon = true;
    let json = s.to_json();
    assert_eq!(Session::from_json(&json, "x").unwrap(), s);
    h.state_mut().apply(Edit::OpenSessionJson {
        text: json,
        source: "s.json".into(),
    });
    h.run();
    assert_eq!(*h.state().session(), s);
}

#[test]
fn invalid_family_edit_is_shown_and_not_applied() {
    let s = Session {
        view: View::Family,
        ..Session::default()
    };
    let mut h = harness(s);
    let before = h.state().session().family.clone();
    // The first K cell holds 2.2858 (Table 2, 1/8 rev).
    h.get_all_by_role(egui::accesskit::Role::TextInput)
        .find(|n| n.value().as_deref() == Some("2.2858"))
        .expect("the K cell of row 1")
        .focus();
    h.run();
    h.key_press(egui::Key::End);
    h.run();
    h.event(egui::Event::Text("x".into()));
    h.run();
    assert_eq!(h.state().session().family, before, "not applied");
    assert!(h.query_by_label_contains("Not applied: row 1: K").is_some());
}

#[test]
fn omega_from_the_curves_and_recompute_scope() {
    let mut h = harness(Session::default());
    h.state_mut().apply(Edit::SetOmega(120.0));
    h.run();
    let app = h.state();
    assert_eq!(app.derived().at_omega.omega_rad_s, 120.0);
    assert!(
        app.derived().timing.what.starts_with("w "),
        "{}",
        app.derived().timing.what
    );
    // Out-of-range values are clamped, never applied raw.
    h.state_mut().apply(Edit::SetOmega(1e9));
    h.state_mut().apply(Edit::SetLambda(f64::NAN));
    h.run();
    let app = h.state();
    assert_eq!(app.session().omega_rad_s, 300.0);
    assert!(app.session().lambda_s.is_finite());
}

#[test]
fn malformed_record_csv_shows_an_error_and_keeps_the_state() {
    let s = Session {
        view: View::Family,
        ..Session::default()
    };
    let mut h = harness(s);
    let before = h.state().session().clone();
    h.state_mut().apply(Effect::OpenRecordCsv {
        text: "t,r,u\n0,0,0\n".into(),
        source: "bad_record.csv".into(),
    });
    h.run();
    let app = h.state();
    let err = app.error.clone().expect("an error is shown").to_string();
    assert!(err.contains("bad_record.csv"), "{err}");
    assert!(app.ident.record.is_none());
    assert_eq!(*app.session(), before);
    assert!(h.query_by_label_contains("Error: bad_record.csv").is_some());
}

/// The most CPU time a frame may take on the test's thread while a job runs, measured around
/// each `h.step()` (one frame, whose input events were processed): an app frame takes 10 to
/// 50 ms in a debug build, work on the frame (the campaign's comparison with Table 2, 180 ms
/// in a debug build; the servo's lambda limit, 460 ms; a whole campaign, seconds) does not fit.
/// CPU time of this thread, not wall time: the job's worker thread and the other test binaries
/// on a loaded 2-core machine delay a frame without being work done on it.
const FRAME_GAP_BOUND: Duration = Duration::from_millis(150);
/// The longest a cancelled job may take to be gone (its thread ended and joined), from the
/// click on Cancel, frames included: the work stops within a model evaluation or one
/// simulation (under 100 ms; about 1 ms measured), the rest is the frames that notice.
const CANCEL_BOUND: Duration = Duration::from_millis(400);

/// Frames while the job runs, as the native window would get them: each frame's CPU time on
/// this thread is measured, and
/// after each one the app must have asked for the next one within its busy poll (the worker
/// also wakes it with each report). Runs until `done` holds (or the job ended); returns the
/// longest frame and the progress values seen, in order.
fn frames_while_busy(
    h: &mut egui_kittest::Harness<'static, RobustServoApp>,
    limit: Duration,
    mut done: impl FnMut(&RobustServoApp) -> bool,
) -> (Duration, Vec<f64>) {
    let start = Instant::now();
    let mut longest = Duration::ZERO;
    let mut progress = Vec::new();
    while h.state().ident.busy() && !done(h.state()) {
        assert!(start.elapsed() < limit, "the job did not end in {limit:?}");
        let (frame, ()) = crate::cpu_time::on_this_thread(|| h.step());
        longest = longest.max(frame);
        if let Some(p) = h.state().ident.progress() {
            progress.push(p);
        }
        if h.state().ident.busy() {
            let delay = h.output().viewport_output[&egui::ViewportId::ROOT].repaint_delay;
            assert!(
                delay <= Duration::from_millis(100),
                "a running job asks for frames (asked {delay:?})"
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    (longest, progress)
}

/// Clicks Cancel (`label`) and runs frames until the job is gone; returns the time it took.
fn cancel_and_wait(
    h: &mut egui_kittest::Harness<'static, RobustServoApp>,
    label: &str,
) -> Duration {
    h.get_by_label(label).click();
    let clicked = Instant::now();
    while h.state().ident.busy() {
        assert!(
            clicked.elapsed() < Duration::from_secs(30),
            "the cancelled job never stops"
        );
        h.step();
    }
    clicked.elapsed()
}

#[test]
fn campaign_runs_off_the_ui_thread_with_progress() {
    let s = Session {
        view: View::Family,
        ..Session::default()
    };
    let mut h = harness(s);
    let t = Instant::now();
    h.get_by_label("Run simulated campaign").click();
    h.run_steps(2);
    let click_frames = t.elapsed();
    assert!(h.state().ident.busy(), "the campaign runs");
    assert!(
        h.query_by_label_contains("Simulated campaign").is_some(),
        "progress bar shown"
    );
    // Frames keep coming while it runs, none long; the progress grows to its end, and the
    // comparison with Table 2 arrives with the campaign (computed on the worker).
    let (longest, progress) = frames_while_busy(&mut h, Duration::from_secs(300), |_| false);
    eprintln!(
        "campaign: click frames {click_frames:?}, longest frame {longest:?}, {} frames",
        progress.len()
    );
    assert!(longest < FRAME_GAP_BOUND, "a frame took {longest:?}");
    assert!(
        progress.windows(2).all(|w| w[1] >= w[0]),
        "progress never goes back"
    );
    // Seen moving while it runs: the worker does its 56 units between the frames at its own
    // pace (a loaded machine slows the frames more than the worker: 4 moves in 13 frames were
    // seen there), so three moves, not a number tied to the frame rate.
    let distinct = progress.windows(2).filter(|w| w[1] > w[0]).count();
    assert!(
        distinct >= 3,
        "the progress bar moved {distinct} times: {progress:?}"
    );
    let (frame, ()) = crate::cpu_time::on_this_thread(|| h.step());
    assert!(
        frame < FRAME_GAP_BOUND,
        "the first frame with the results: {frame:?}"
    );
    let ident = &h.state().ident;
    assert!(ident.campaign.is_some() && ident.calibration.is_some());
    assert_eq!(
        h.state().status.as_deref(),
        Some("Simulated campaign: done")
    );
}

#[test]
fn cancelling_the_campaign_stops_its_worker_and_keeps_the_state() {
    let s = Session {
        view: View::Family,
        ..Session::default()
    };
    let mut h = harness(s.clone());
    h.get_by_label("Run simulated campaign").click();
    h.run_steps(2);
    // Into its second amplitude.
    let (longest, _) = frames_while_busy(&mut h, Duration::from_secs(120), |app| {
        app.ident.progress().is_some_and(|p| p > 0.15)
    });
    assert!(longest < FRAME_GAP_BOUND, "a frame took {longest:?}");
    assert!(h.state().ident.busy(), "still running when cancelled");
    let took = cancel_and_wait(&mut h, "cancel");
    eprintln!("campaign: gone {took:?} after the click on cancel");
    assert!(took < CANCEL_BOUND, "the campaign took {took:?} to stop");
    h.run();
    let app = h.state();
    assert!(app.ident.campaign.is_none() && app.ident.calibration.is_none());
    assert!(app.ident.error.is_none() && app.error.is_none());
    assert_eq!(*app.session(), s, "the session (the family) is kept");
    assert!(
        h.query_by_label("Simulated campaign: cancelled").is_some(),
        "on the message line"
    );
    // And it runs again.
    assert!(
        !h.get_by_label("Run simulated campaign")
            .accesskit_node()
            .is_disabled()
    );
}

#[test]
fn cancelling_an_identification_stops_it() {
    let servo = robust_servo_core::sim::ServoParams::default();
    let record =
        robust_servo_core::ident::campaign::simulate_member_record(&servo, 0.125, 1).unwrap();
    let mut h = harness(Session {
        view: View::Family,
        ..Session::default()
    });
    h.state_mut().apply(Effect::OpenRecordCsv {
        text: record.to_csv_string(),
        source: "rig.csv".into(),
    });
    h.run();
    h.get_by_label("Identify record").click();
    h.run_steps(2);
    assert!(h.state().ident.busy());
    let took = cancel_and_wait(&mut h, "cancel");
    eprintln!("identification: gone {took:?} after the click on cancel");
    assert!(
        took < CANCEL_BOUND,
        "the identification took {took:?} to stop"
    );
    h.run();
    let app = h.state();
    assert!(app.ident.identification.is_none() && app.ident.error.is_none());
    assert!(app.ident.record.is_some(), "the record is kept");
    assert!(
        h.query_by_label("Identifying the record: cancelled")
            .is_some()
    );
}

#[test]
fn a_family_change_gives_both_lambda_min_at_once() {
    // lambda_min is exact and lambda-free (about a millisecond per test), so a family change
    // computes both in the same edit, on every build.
    let mut h = harness(Session::default());
    let family = robust_servo_core::model::Family::from_csv_str(
        "label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\nc,2.6,0.2,0.1\n",
        "three.csv",
    )
    .unwrap();
    h.state_mut().apply(Edit::SetFamily(family.clone()));
    let direct = Derived::new(&Session {
        family: family.clone(),
        ..Session::default()
    })
    .unwrap();
    {
        let app = h.state();
        assert_eq!(app.derived().plant, family.uncertain_plant());
        assert_eq!(app.derived().lambda_min_disk, direct.lambda_min_disk);
        assert_eq!(app.derived().lambda_min_cdt, direct.lambda_min_cdt);
        // An independent check of what the CDT lambda_min means: at it, the k_N peak is 1.
        let cdt = direct.lambda_min_cdt.lambda_s().unwrap();
        let peak = direct.search.peaks(cdt).cdt.value;
        assert!((peak - 1.0).abs() < 1e-3, "k_N peak {peak} at lambda_min");
    }
    h.state_mut().apply(Edit::SnapLambda(RobustnessTest::Cdt));
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    let cdt = direct.lambda_min_cdt.lambda_s().unwrap();
    let snapped = h.state().session().lambda_s;
    assert!(
        snapped > cdt && snapped / cdt - 1.0 < 1e-5,
        "{snapped} just above {cdt}"
    );
}

#[test]
fn a_share_link_is_applied_as_one_edit() {
    use robust_servo_app::share::{self, ShareState};
    let mut h = harness(Session::default());
    h.run();
    let (recomputes, generation) = (h.state().recompute_count(), h.state().session_generation());
    let family = robust_servo_core::model::Family::table2()
        .edited(|m| m.truncate(3))
        .unwrap();
    let state = ShareState {
        family: family.clone(),
        lambda_s: 0.4,
        design: robust_servo_app::session::Design::ImcPd,
        omega_rad_s: 7.0,
        view: View::Curves,
        lesson: None,
    };
    h.state_mut().apply(Edit::ApplyLink(state.clone()));
    let app = h.state();
    assert!(app.error.is_none(), "{:?}", app.error);
    assert_eq!(app.session().family, family);
    assert_eq!(
        (
            app.session().lambda_s,
            app.session().omega_rad_s,
            app.session().view
        ),
        (0.4, 7.0, View::Curves)
    );
    // One recompute and one session change, not one per field.
    assert_eq!(app.recompute_count(), recomputes + 1);
    assert_eq!(app.session_generation(), generation + 1);
    assert_eq!(app.derived().controller.lambda_s(), 0.4);
    assert_eq!(app.derived().at_omega.omega_rad_s, 7.0);
    // Without a page address there is no share link and no menu item for it.
    assert_eq!(app.share_link(), None);
    h.get_by_label("File").click();
    h.run();
    assert!(h.query_by_label("Copy share link").is_none());
    h.key_press(egui::Key::Escape);
    h.run();
    // With the address the shell hands in, the link restores the state exactly.
    h.state_mut().platform.share_base_url = Some("https://example.org/lab/?q=1".into());
    let link = h.state().share_link().expect("a link");
    let (base, fragment) = link.split_once('#').unwrap();
    assert_eq!(base, "https://example.org/lab/?q=1");
    let back = share::decode(fragment).unwrap();
    assert_eq!(back, state);
    h.get_by_label("File").click();
    h.run();
    assert!(h.query_by_label("Copy share link").is_some());
}

#[test]
fn below_the_nominal_limit_the_verdict_rows_say_so() {
    // lambda = 0.05 < 2 theta0/pi = 0.0644: the slider reaches it, and no test may say robust.
    let mut h = harness(Session {
        lambda_s: 0.05,
        ..Session::default()
    });
    h.run();
    let v = h.state().derived().verdicts();
    assert!(!v.nominal_stable);
    assert_eq!(
        v.disk,
        robust_servo_core::analysis::Verdict::NominalUnstable
    );
    assert_eq!(v.cdt, robust_servo_core::analysis::Verdict::NominalUnstable);
    assert!(h.query_all_by_label("nominal loop unstable").count() == 2);
    assert!(h.query_by_label("robust").is_none());
}

#[test]
fn a_family_with_a_small_delay_moves_the_views_to_its_frequencies() {
    // theta / 100: the k_N peak moves to about 1000 rad/s, beyond the paper's 0.1 .. 300.
    let family = robust_servo_core::model::Family::table2()
        .edited(|ms| {
            for m in ms {
                let theta = m.params.theta() / 100.0;
                m.params = m
                    .params
                    .with(robust_servo_core::model::Param::Theta, theta)
                    .unwrap();
            }
        })
        .unwrap();
    let mut h = harness(Session::default());
    h.state_mut().apply(Edit::SetFamily(family));
    h.run();
    let app = h.state();
    assert!(app.error.is_none(), "{:?}", app.error);
    let (w_lo, w_hi) = app.derived().omega_range_rad_s();
    assert_eq!((w_lo, w_hi), (10.0, 30_000.0));
    // w was moved into the new range, and the curves cover it.
    assert!((w_lo..=w_hi).contains(&app.session().omega_rad_s));
    let pts = &app.derived().curves.points;
    assert!(pts.first().unwrap().omega_rad_s <= w_lo && pts.last().unwrap().omega_rad_s >= w_hi);
    // lambda_min (CDT) = 0.00312 s is on the slider, and snapping lands there.
    let cdt = app.derived().lambda_min_cdt.lambda_s().unwrap();
    let (l_lo, l_hi) = app.derived().lambda_slider_range_s();
    assert!(l_lo < cdt && cdt < l_hi, "{cdt} in {l_lo} .. {l_hi}");
    h.state_mut().apply(Edit::SnapLambda(RobustnessTest::Cdt));
    h.run();
    let app = h.state();
    assert!(app.session().lambda_s > cdt && app.session().lambda_s / cdt - 1.0 < 1e-5);
    let peak = app.derived().analysis.peaks.cdt;
    assert!(
        (peak.value - 1.0).abs() < 1e-3 && peak.omega_rad_s > 500.0,
        "{peak:?}"
    );
}

#[test]
fn an_identified_record_lists_its_experiments_with_their_quality() {
    // A simulated rig record (the servo under unity P control, 1/4 rev steps): the panel's
    // table shows each experiment, where its initial output came from and whether it is used.
    let servo = robust_servo_core::sim::ServoParams::default();
    let record =
        robust_servo_core::ident::campaign::simulate_member_record(&servo, 0.25, 1).unwrap();
    // The app identifies as the campaign does: the linear model's residual on the nonlinear
    // servo is far above the sensor's quantisation, and those fits are used, marked accepted.
    let direct = robust_servo_core::ident::identify_with(
        &record,
        &robust_servo_app::jobs::APP_IDENTIFY_OPTIONS,
    )
    .unwrap();
    assert!(
        direct.experiments.iter().any(|e| !e.accepted.is_empty()),
        "the servo's fits sit above the noise"
    );
    assert!(robust_servo_core::ident::identify(&record).is_err());
    let s = Session {
        view: View::Family,
        ..Session::default()
    };
    let mut h = harness(s);
    h.state_mut().apply(Effect::OpenRecordCsv {
        text: record.to_csv_string(),
        source: "rig.csv".into(),
    });
    h.run();
    h.get_by_label("Identify record").click();
    h.run_steps(2);
    let start = std::time::Instant::now();
    while h.state().ident.busy() {
        h.run_steps(1);
        assert!(
            start.elapsed().as_secs() < 120,
            "the identification does not end"
        );
    }
    h.run();
    let id = h.state().ident.identification.clone().expect("identified");
    assert_eq!(id.experiments.len(), direct.experiments.len());
    assert_eq!(id.mean, direct.mean);
    // Against the paper: the simulated servo is calibrated to Table 2, and the record's fit
    // lands near Table 2's 1/4 rev member (the campaign's RMS errors are 2.6 to 4.2 %).
    let table2 = robust_servo_core::model::Family::table2();
    let paper = table2
        .members()
        .iter()
        .find(|m| m.amplitude_rev == Some(0.25))
        .expect("Table 2 has a 1/4 rev member")
        .params;
    for (name, got, want) in [
        ("K", id.mean.k(), paper.k()),
        ("tau", id.mean.tau(), paper.tau()),
        ("theta", id.mean.theta(), paper.theta()),
    ] {
        assert!(
            (got / want - 1.0).abs() < 0.15,
            "{name}: {got} against {want}"
        );
    }
    let header = format!("Experiments ({} of {} used)", id.used, id.experiments.len());
    h.get_by_label(&header).click();
    h.run();
    assert!(h.query_by_label("y0 from").is_some());
    let sources = id
        .experiments
        .iter()
        .map(|e| e.initial_output.as_str())
        .collect::<std::collections::BTreeSet<_>>();
    for s in sources {
        assert!(h.query_all_by_label(s).count() >= 1, "{s} shown");
    }
}

#[test]
fn each_input_recomputes_only_its_own_results() {
    // Step amplitudes and the ribbon used to fire the whole lambda branch (and report it).
    let mut h = harness(Session::default());
    let curves_before = h.state().derived().curves.clone();
    let mut opts = h.state().session().options.clone();
    opts.step_amplitudes_rev = robust_servo_core::sim::StepAmplitudes::new(vec![0.3, 0.6]).unwrap();
    h.state_mut().apply(Edit::SetOptions(opts.clone()));
    h.run();
    let app = h.state();
    assert_eq!(app.derived().timing.what, "steps");
    assert_eq!(
        app.derived().curves,
        curves_before,
        "the curves are not recomputed"
    );
    let robust_servo_app::derived::StepsState::Ready(steps) = &app.derived().steps else {
        panic!("no step responses");
    };
    let amps: Vec<f64> = steps.nonlinear.iter().map(|s| s.amplitude_rev).collect();
    assert_eq!(amps, [0.3, 0.6]);
    opts.show_ribbon = !opts.show_ribbon;
    h.state_mut().apply(Edit::SetOptions(opts));
    h.run();
    let app = h.state();
    assert_eq!(app.derived().timing.what, "ribbon");
    assert_eq!(
        app.derived().ribbon.is_empty(),
        !app.session().options.show_ribbon
    );
    h.state_mut().apply(Edit::SetLambda(0.3));
    h.run();
    assert!(h.state().derived().timing.what.starts_with("lambda"));
}

#[test]
fn the_worst_case_readouts_follow_lambda() {
    let mut h = harness(Session::default());
    let (gm, cdt) = {
        let app = h.state();
        let m = app.derived().margins.expect("margins");
        let cdt = app.derived().lambda_min_cdt.lambda_s().unwrap();
        (m.gain_margin.value.unwrap(), cdt)
    };
    // GM = lambda / lambda_min (CDT): shown to 3 digits.
    assert!((gm - 0.265 / cdt).abs() < 1e-12);
    assert!(h.query_by_label(&format!("{gm:.3}")).is_some());
    assert!(h.query_by_label_contains("(stable)").is_some());
    // The step panel's key names the worst member's step; it diverges only below lambda_min.
    assert!(h.query_by_label_contains("diverges").is_none());
    // The worst member's step is computed for both views (both draw it).
    assert!(
        matches!(&h.state().derived().steps, robust_servo_app::derived::StepsState::Ready(d) if matches!(d.worst, Some(Ok(_))))
    );
    let mut opts = h.state().session().options.clone();
    opts.normalised_steps = true;
    h.state_mut().apply(Edit::SetOptions(opts));
    // Below lambda_min (CDT): the worst member's loop is unstable, and so is its step.
    h.state_mut().apply(Edit::SetLambda(0.15));
    h.run();
    let app = h.state();
    let worst = app.derived().worst.expect("a worst member");
    assert!(
        worst.destabilising && worst.rightmost_pole.re > 0.0,
        "{worst:?}"
    );
    let gm = app.derived().margins.unwrap().gain_margin.value.unwrap();
    assert!((gm - 0.15 / cdt).abs() < 1e-12 && gm < 1.0);
    assert!(h.query_by_label_contains("(unstable)").is_some());
    assert!(
        h.query_by_label_contains("worst member (linear): diverges")
            .is_some()
    );
    // A member is unstable: Ms and Mt have no finite peak, and there is no delay margin.
    assert_eq!(h.query_all_by_label("unbounded").count(), 2, "Ms and Mt");
    assert!(
        h.query_all_by_label("none").count() >= 1,
        "the delay margin"
    );
    let pm = app_pm(&h);
    assert!(pm <= 0.0, "the worst member's phase margin {pm}");
}

/// The worst phase margin the app holds, deg.
fn app_pm(h: &egui_kittest::Harness<'static, RobustServoApp>) -> f64 {
    h.state()
        .derived()
        .margins
        .unwrap()
        .phase_margin_deg
        .value
        .unwrap()
}

/// Runs the simulated campaign to its end (the job on its worker thread).
fn run_campaign(h: &mut egui_kittest::Harness<'static, RobustServoApp>) {
    h.get_by_label("Run simulated campaign").click();
    h.run_steps(2);
    let start = std::time::Instant::now();
    while h.state().ident.busy() {
        assert!(start.elapsed().as_secs() < 300, "the campaign did not end");
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
    }
    h.run();
    assert!(
        h.state().ident.campaign.is_some(),
        "{:?}",
        h.state().ident.error
    );
}

#[test]
fn the_campaign_shows_beside_table_2_and_is_designed_on_in_one_click() {
    use robust_servo_core::analysis::design::DesignSearch;
    let mut h = harness(Session {
        view: View::Family,
        ..Session::default()
    });
    run_campaign(&mut h);
    let campaign = h.state().ident.campaign.clone().unwrap();
    let report = h
        .state()
        .ident
        .calibration
        .clone()
        .expect("the comparison is made when the campaign ends")
        .unwrap();
    assert!(h.query_by_label_contains("Beside Table 2").is_some());
    // Its numbers against Table 2 computed here from the two families' members.
    let table2 = robust_servo_core::model::Family::table2();
    for (row, (sim, paper)) in report
        .rows
        .iter()
        .zip(campaign.family.members().iter().zip(table2.members()))
    {
        assert!((row.rel_diff.k - (sim.params.k() / paper.params.k() - 1.0)).abs() < 1e-12);
        assert!((row.rel_diff.tau - (sim.params.tau() / paper.params.tau() - 1.0)).abs() < 1e-12);
        let shown = format!("{:+.1} %", 100.0 * row.rel_diff.theta);
        assert!(
            h.query_all_by_label(&shown).next().is_some(),
            "{shown} shown"
        );
    }
    // The chain: Design on it sets the campaign's family, its lambda_min (disk), the steps.
    h.get_by_label("Design on it").click();
    h.run();
    let app = h.state();
    assert!(app.error.is_none(), "{:?}", app.error);
    assert_eq!(app.session().family, campaign.family);
    assert_eq!(app.session().view, View::Steps);
    let search = DesignSearch::new(&campaign.family.uncertain_plant()).unwrap();
    let lambda_min = search.lambda_min(RobustnessTest::Disk).lambda_s().unwrap();
    // Just above the limit, on the robust side, and the readout says so.
    let lambda = app.session().lambda_s;
    assert!(
        lambda > lambda_min && lambda / lambda_min - 1.0 < 1e-5,
        "{lambda}"
    );
    assert_eq!(
        app.derived().verdicts().disk,
        robust_servo_core::analysis::Verdict::Robust
    );
    assert_eq!(report.simulated_lambda_min.disk_s, Some(lambda_min));
    h.get_by_label("Overview").click();
    h.run();
    assert!(h.query_by_label("robust (at the limit)").is_some());
}

#[test]
fn the_servos_own_limit_is_found_on_request_far_below_lambda_min() {
    let mut h = harness(Session {
        view: View::Steps,
        ..Session::default()
    });
    assert!(
        h.state().derived().servo_limit.is_none(),
        "not computed until asked"
    );
    h.get_by_label("Find").click();
    h.run_steps(2);
    assert!(h.state().ident.busy(), "a job finds it");
    assert!(h.query_by_label_contains("amplitude 1 of 3").is_some());
    // Frames keep coming while it runs; the amplitudes are reported in turn (how many of them
    // a frame sees depends on how fast the job runs beside the frames: the order is what
    // holds).
    let mut amplitudes: Vec<String> = Vec::new();
    let (longest, progress) = frames_while_busy(&mut h, Duration::from_secs(300), |app| {
        if let Some(d) = app.ident.job.as_ref().and_then(|j| j.detail.clone())
            && amplitudes.last() != Some(&d)
        {
            amplitudes.push(d);
        }
        false
    });
    eprintln!(
        "servo limit: longest frame {longest:?}, {} frames",
        progress.len()
    );
    assert!(longest < FRAME_GAP_BOUND, "a frame took {longest:?}");
    let index = |a: &String| {
        a.strip_prefix("amplitude ")
            .and_then(|r| r.split(' ').next()?.parse::<usize>().ok())
    };
    let seen: Vec<Option<usize>> = amplitudes.iter().map(index).collect();
    assert!(
        seen.iter().all(|i| i.is_some_and(|i| (1..=3).contains(&i)))
            && seen.windows(2).all(|w| w[1] > w[0]),
        "the amplitudes in turn: {amplitudes:?}"
    );
    assert!(
        progress.windows(2).all(|w| w[1] >= w[0]),
        "progress never goes back"
    );
    h.run();
    assert_eq!(
        h.state().status.as_deref(),
        Some("Servo's lambda limit: done")
    );
    let d = &h.state().derived();
    let limit = d.servo_limit.as_ref().unwrap().as_ref().unwrap();
    assert_eq!(limit.rows.len(), 3);
    let cdt = d.lambda_min_cdt.lambda_s().unwrap();
    let quarter = limit.rows[0].limit.lambda_s().expect("a limit at 1/4 rev");
    assert!(
        quarter < cdt / 5.0,
        "{quarter} against lambda_min CDT {cdt}"
    );
    // Above it the 1/4 rev step settles, below it it does not: the servo itself, by a test
    // written here (zero crossings of the error, with 1 % hysteresis, over the last 2 s).
    let servo = robust_servo_core::sim::ServoParams::default();
    let crossings = |lambda: f64| {
        let c = robust_servo_core::model::ImcPd::design(&d.plant.nominal(), lambda).unwrap();
        let r = robust_servo_core::sim::simulate_step_nonlinear(&servo, &c, 0.25, 8.0, 0).unwrap();
        let mut sign = 0.0;
        let mut n = 0;
        for (t, y) in r.signals.t_s.iter().zip(&r.signals.y_rev) {
            let e = y - 0.25;
            if *t > 6.0 && e.abs() > 0.0025 {
                if sign != 0.0 && e.signum() != sign {
                    n += 1;
                }
                sign = e.signum();
            }
        }
        n
    };
    assert_eq!(crossings(quarter * 1.1), 0, "settles above the limit");
    assert!(crossings(quarter * 0.8) >= 4, "oscillates below it");
    assert!(h.query_by_label_contains("0.25 rev ").is_some());
    // A family change forgets it.
    let family = robust_servo_core::model::Family::table2()
        .edited(|m| m.truncate(4))
        .unwrap();
    h.state_mut().apply(Edit::SetFamily(family));
    h.run();
    assert!(h.state().derived().servo_limit.is_none());
}

#[test]
fn a_family_change_discards_a_running_servo_limit() {
    let mut h = harness(Session {
        view: View::Steps,
        ..Session::default()
    });
    h.get_by_label("Find").click();
    h.run_steps(2);
    let (longest, _) = frames_while_busy(&mut h, Duration::from_secs(120), |app| {
        app.ident.progress().is_some_and(|p| p > 0.1)
    });
    assert!(longest < FRAME_GAP_BOUND, "a frame took {longest:?}");
    assert!(h.state().ident.busy(), "still running at the family change");
    let table2 = robust_servo_core::model::Family::table2();
    let family = table2.clone().edited(|m| m.truncate(4)).unwrap();
    h.state_mut().apply(Edit::SetFamily(family.clone()));
    let changed = Instant::now();
    while h.state().ident.busy() {
        assert!(
            changed.elapsed() < CANCEL_BOUND,
            "the discarded job still runs"
        );
        h.step();
    }
    h.run();
    let app = h.state();
    assert_eq!(app.derived().family(), &family);
    assert!(
        app.derived().servo_limit.is_none(),
        "nothing entered for the new family"
    );
    assert_eq!(
        app.status.as_deref(),
        Some("Servo's lambda limit: discarded (the family changed)")
    );
    assert!(
        !h.get_by_label("Find").accesskit_node().is_disabled(),
        "it can be found for the new family"
    );
    // A result keyed to another family never enters.
    let limit = robust_servo_app::derived::ServoLimit {
        rows: Vec::new(),
        small_signal_limit_s: 0.03,
    };
    let app = h.state_mut();
    assert!(!app.offer_servo_limit(&table2, Ok(limit.clone())));
    assert!(app.derived().servo_limit.is_none());
    assert!(app.offer_servo_limit(&family, Ok(limit)));
}

#[test]
fn the_servo_limit_is_cancelled_from_its_button() {
    // In the step view and in the overview's step panel, at both window sizes: the progress
    // bar and Cancel are on the screen and Cancel is clicked where it is drawn.
    for (view, size) in [
        (View::Steps, egui::vec2(1280.0, 800.0)),
        (View::Steps, egui::vec2(1024.0, 768.0)),
        (View::Overview, egui::vec2(1024.0, 768.0)),
    ] {
        let mut h = harness(Session {
            view,
            ..Session::default()
        });
        h.set_size(size);
        h.run();
        h.get_by_label("Find").click();
        h.run_steps(2);
        assert!(h.state().ident.busy());
        let bar = h.get_by_label_contains("amplitude 1 of 3").rect();
        let cancel = h.get_by_label("Cancel").rect();
        let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, size);
        assert!(
            screen.contains_rect(bar) && screen.contains_rect(cancel),
            "{view:?} {size:?}"
        );
        let took = cancel_and_wait(&mut h, "Cancel");
        eprintln!("servo limit ({view:?}, {size:?}): gone {took:?} after the click on Cancel");
        assert!(took < CANCEL_BOUND, "the servo limit took {took:?} to stop");
        h.run();
        assert!(h.state().derived().servo_limit.is_none());
        assert_eq!(
            h.state().status.as_deref(),
            Some("Servo's lambda limit: cancelled")
        );
        assert!(!h.get_by_label("Find").accesskit_node().is_disabled());
    }
}
