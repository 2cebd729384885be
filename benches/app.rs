//! Headless benchmark of the app's frame while lambda is dragged: 100 frames, each one
//! recompute (what lambda invalidates) + UI (every panel of the overview) + tessellation; the
//! same while the design point is dragged in the controller plane (plane view).
//! Prints the mean and worst frame time and the resident memory (VmRSS).
//!
//! Run: `cargo bench --bench app`. Target: < 16 ms per frame, < 300 MB resident.

use robust_servo_app::RobustServoApp;
use robust_servo_app::session::Session;
use std::time::Instant;

const FRAMES: usize = 100;

fn vm_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() {
    let build = Instant::now();
    // gpu_fill = true: the panels emit the fill's paint callback exactly as in the window
    // (its GPU work happens in the renderer, outside this measurement).
    let mut app = RobustServoApp::with_session(Session::default(), true);
    let build_ms = build.elapsed().as_secs_f64() * 1e3;
    let t = robust_servo_app::frame_bench::drag_frames(&mut app, FRAMES);
    let (recompute, ui_time, tess, frame) =
        (t.recompute_ms, t.ui_ms, t.tessellation_ms, t.frame_ms);
    let stats = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let worst = v.iter().cloned().fold(0.0, f64::max);
        (mean, worst)
    };
    println!(
        "app frame benchmark: {FRAMES} frames dragging lambda 0.15 .. 0.6 .. 0.15 s, 1280x800"
    );
    println!("  initial build (family: value-set cache, lambda_min x2): {build_ms:.1} ms");
    for (name, v) in [
        ("recompute", &recompute),
        ("UI", &ui_time),
        ("tessellation", &tess),
        ("frame total", &frame),
    ] {
        let (mean, worst) = stats(v);
        println!("  {name:<13} mean {mean:7.3} ms   worst {worst:7.3} ms");
    }
    let (mean, worst) = stats(&frame);
    println!(
        "  target < 16 ms: mean {}, worst {}",
        if mean < 16.0 { "met" } else { "MISSED" },
        if worst < 16.0 { "met" } else { "MISSED" }
    );
    // Dragging the design point in the controller plane (the plane view shown, its region
    // computed), against the lambda slider's frame figure above (target: under it plus 1 ms),
    // and the lambda slider dragged in the same plane view for a like-for-like view.
    let mut plane_app = RobustServoApp::with_session(Session::default(), true);
    let p = robust_servo_app::frame_bench::plane_drag_frames(&mut plane_app, FRAMES);
    let mut plane_lambda_app = RobustServoApp::with_session(
        Session {
            view: robust_servo_core::lesson::View::Plane,
            ..Session::default()
        },
        true,
    );
    robust_servo_app::frame_bench::wait_for_region(&mut plane_lambda_app);
    let pl = robust_servo_app::frame_bench::drag_frames(&mut plane_lambda_app, FRAMES);
    println!(
        "  plane drag: {FRAMES} frames moving a PD point (Kp of lambda 0.15 .. 0.6 .. 0.15 s,          Td 0.7 .. 1.3 tau0), plane view"
    );
    for (name, v) in [
        ("recompute", &p.recompute_ms),
        ("UI", &p.ui_ms),
        ("tessellation", &p.tessellation_ms),
        ("frame total", &p.frame_ms),
    ] {
        let (mean, worst) = stats(v);
        println!("    {name:<13} mean {mean:7.3} ms   worst {worst:7.3} ms");
    }
    let (lambda_mean, _) = stats(&frame);
    let (plane_mean, plane_worst) = stats(&p.frame_ms);
    let (pl_mean, pl_worst) = stats(&pl.frame_ms);
    println!(
        "    target < lambda drag + 1 ms = {:.3} ms: mean {}; the lambda slider in the plane          view: frame mean {pl_mean:.3} ms, worst {pl_worst:.3} ms (plane drag worst          {plane_worst:.3} ms)",
        lambda_mean + 1.0,
        if plane_mean < lambda_mean + 1.0 {
            "met"
        } else {
            "MISSED"
        }
    );
    // Stepping through the lesson: each frame a step change (its state set and recomputed,
    // the lesson panel drawn), two rounds of the built-in lesson.
    let mut lesson_app = RobustServoApp::with_session(Session::default(), true);
    let steps = robust_servo_core::lesson::builtin(robust_servo_core::lesson::PAPER_LESSON_ID)
        .map_or(1, |l| l.steps.len());
    let l = robust_servo_app::frame_bench::lesson_step_frames(&mut lesson_app, 2 * steps);
    let (mean, worst) = stats(&l.frame_ms);
    let (rmean, rworst) = stats(&l.recompute_ms);
    println!(
        "  lesson step change ({} frames): frame mean {mean:7.3} ms, worst {worst:7.3} ms \
         (recompute mean {rmean:.3}, worst {rworst:.3}); target < 16 ms: {}",
        2 * steps,
        if worst < 16.0 { "met" } else { "MISSED" }
    );
    if let Some(lesson) =
        robust_servo_core::lesson::builtin(robust_servo_core::lesson::PAPER_LESSON_ID)
    {
        let per_step: Vec<String> = lesson
            .steps
            .iter()
            .enumerate()
            .map(|(i, st)| {
                let worst = l.frame_ms[i].max(l.frame_ms[i + steps]);
                format!("{} {worst:.1}", st.id)
            })
            .collect();
        println!("    worst frame per step, ms: {}", per_step.join(", "));
    }
    match vm_rss_mb() {
        Some(mb) => println!("  resident memory VmRSS {mb:.1} MB (target < 300 MB)"),
        None => println!("  resident memory: /proc/self/status not readable"),
    }
    // Where the recompute goes (one lambda change, averaged over 20).
    let plant = robust_servo_core::model::Family::table2().uncertain_plant();
    let search = robust_servo_core::analysis::DesignSearch::new(&plant).expect("Table 2");
    let c = robust_servo_core::model::ImcPd::design(&plant.nominal(), 0.265).expect("lambda");
    let servo = robust_servo_core::sim::ServoParams::default();
    let time = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..20 {
            f();
        }
        t.elapsed().as_secs_f64() * 1e3 / 20.0
    };
    let curves_ms = time(&mut || drop(std::hint::black_box(search.cache().curves(0.265))));
    let peaks_ms = time(&mut || {
        std::hint::black_box(search.peaks(0.265));
    });
    let nonlinear_ms = time(&mut || {
        for a in [0.25, 0.5, 1.0] {
            let r = robust_servo_core::sim::simulate_step_nonlinear(&servo, &c, a, 2.5, 1);
            drop(std::hint::black_box(r));
        }
    });
    // The linear steps as the app computes them: the nominal (exact), the family band (each
    // member at the display integration) and the worst member (accurate: its metrics are
    // printed).
    let members = robust_servo_core::model::Family::table2();
    let linear_ms = time(&mut || {
        use robust_servo_core::sim::{Integration, simulate_step_linear_plant_with};
        let r = robust_servo_core::sim::simulate_step_linear(&plant.nominal(), &c, 1.0, 2.5);
        drop(std::hint::black_box(r));
        for m in members.members() {
            let r = simulate_step_linear_plant_with(&m.params, &c, 1.0, 2.5, Integration::Display);
            drop(std::hint::black_box(r));
        }
        let r = simulate_step_linear_plant_with(
            &members.members()[0].params,
            &c,
            1.0,
            2.5,
            Integration::Accurate,
        );
        drop(std::hint::black_box(r));
    });
    println!(
        "  recompute breakdown: curves {curves_ms:.2} ms, peaks {peaks_ms:.2} ms, \
         3 nonlinear steps {nonlinear_ms:.2} ms, the linear steps (nominal, {} band members, \
         the worst member) {linear_ms:.2} ms",
        members.members().len()
    );
    println!(
        "  threads available: {}",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
}
