//! The long computations stop at a cancel token: the identification of a record, the campaign
//! and the servo's lambda limit, each on a thread cancelled while it runs, end soon after the
//! request with a "cancelled" error; the sliced lambda-limit search gives the result of a
//! plain scan and bisection written here.

use robust_servo_core::cancel::CancelToken;
use robust_servo_core::ident::campaign::{CAMPAIGN_OPTIONS, simulate_member_record};
use robust_servo_core::ident::{CampaignRunner, IdentError, IdentifyRunner, identify_cancellable};
use robust_servo_core::model::Family;
use robust_servo_core::sim::ServoParams;
use robust_servo_core::sim::limit::{
    FIG7_AMPLITUDES_REV, LambdaLimitError, LambdaLimitOptions, ServoLambdaLimit, ServoLimitRunner,
    servo_lambda_limit, step_settling,
};
use std::time::{Duration, Instant};

/// How long a cancelled computation may take to end, measured from the cancel to the end of
/// its thread. The checks come at every model evaluation of a fit and before every
/// simulation (the longest unit: one amplitude's campaign record, about 30 ms in a debug
/// build), so this bound is generous for a loaded 2-core machine and still catches a
/// computation that runs on to its end (seconds).
const CANCEL_BOUND: Duration = Duration::from_millis(250);
/// How long after its start a computation is cancelled: well inside the identification's and
/// the servo limit's runs (tens of milliseconds even with the core optimised), so that the
/// cancel lands while their fits or simulations run.
const WORK_UNDER_WAY: Duration = Duration::from_millis(5);

/// Runs `work` on a thread, cancels its token after `after`, and returns what it gave and
/// the time from the cancel to the thread's end.
fn cancel_while_running<T: Send + 'static>(
    after: impl Fn() -> bool,
    work: impl FnOnce(CancelToken) -> T + Send + 'static,
) -> (T, Duration) {
    let token = CancelToken::new();
    let held = token.clone();
    let handle = std::thread::spawn(move || work(held));
    let start = Instant::now();
    while !after() && !handle.is_finished() {
        assert!(start.elapsed() < Duration::from_secs(60), "never ready");
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        !handle.is_finished(),
        "the work ended before the cancel: the test needs a longer computation"
    );
    let cancelled_at = Instant::now();
    token.cancel();
    let out = handle.join().expect("the worker does not panic");
    (out, cancelled_at.elapsed())
}

#[test]
fn a_cancelled_identification_stops_within_the_bound() {
    let record = simulate_member_record(&ServoParams::default(), 0.125, 1).unwrap();
    // Already cancelled: nothing is fitted.
    let token = CancelToken::new();
    token.cancel();
    assert_eq!(
        identify_cancellable(&record, &CAMPAIGN_OPTIONS, &token),
        Err(IdentError::Cancelled)
    );
    // Cancelled while its fits run (in parallel on native).
    let started = Instant::now();
    let (out, latency) = cancel_while_running(
        || started.elapsed() > WORK_UNDER_WAY,
        move |cancel| identify_cancellable(&record, &CAMPAIGN_OPTIONS, &cancel),
    );
    assert_eq!(out, Err(IdentError::Cancelled));
    assert!(latency < CANCEL_BOUND, "ended {latency:?} after the cancel");
    eprintln!("identification ended {latency:?} after the cancel");
}

#[test]
fn the_identify_runner_stops_at_its_token() {
    let record = simulate_member_record(&ServoParams::default(), 0.25, 1).unwrap();
    let token = CancelToken::new();
    let mut runner =
        IdentifyRunner::with_options(record, CAMPAIGN_OPTIONS).with_cancel(token.clone());
    let p = runner.step();
    assert!(p > 0.0 && p < 1.0, "one experiment of several fitted: {p}");
    token.cancel();
    runner.step();
    assert!(runner.is_done());
    assert_eq!(runner.take_result(), Some(Err(IdentError::Cancelled)));
}

#[test]
fn a_cancelled_campaign_stops_within_the_bound_without_a_result() {
    let progress = std::sync::Arc::new(std::sync::atomic::AtomicU32::new(0));
    let seen = progress.clone();
    let (runner, latency) = cancel_while_running(
        // Cancelled in its second amplitude, past the first simulation and fits.
        move || f32::from_bits(seen.load(std::sync::atomic::Ordering::Relaxed)) > 0.15,
        move |cancel| {
            let mut runner = CampaignRunner::new(ServoParams::default(), 2002).with_cancel(cancel);
            while !runner.is_done() {
                let p = runner.step() as f32;
                progress.store(p.to_bits(), std::sync::atomic::Ordering::Relaxed);
            }
            runner
        },
    );
    assert!(latency < CANCEL_BOUND, "ended {latency:?} after the cancel");
    eprintln!("campaign ended {latency:?} after the cancel");
    assert!(runner.result().is_none());
    assert_eq!(runner.error(), Some(&IdentError::Cancelled));
}

#[test]
fn a_cancelled_servo_limit_stops_within_the_bound() {
    let nominal = Family::table2().nominal();
    let started = Instant::now();
    let (out, latency) = cancel_while_running(
        || started.elapsed() > WORK_UNDER_WAY,
        move |cancel| {
            let mut runner = ServoLimitRunner::new(
                ServoParams::default(),
                nominal,
                &FIG7_AMPLITUDES_REV,
                LambdaLimitOptions::default(),
            )
            .with_cancel(cancel);
            while !runner.is_done() {
                runner.step();
            }
            runner.take_result()
        },
    );
    assert_eq!(out, Some(Err(LambdaLimitError::Cancelled)));
    assert!(latency < CANCEL_BOUND, "ended {latency:?} after the cancel");
}

/// The scan and bisection of `sim::limit`'s docs, written out as one loop.
fn plain_search(
    nominal: &robust_servo_core::model::PlantParams,
    amp: f64,
    o: &LambdaLimitOptions,
) -> ServoLambdaLimit {
    let servo = ServoParams::default();
    let settles = |l: f64| step_settling(&servo, nominal, l, amp, o).unwrap();
    let top = settles(o.lambda_hi_s);
    if !top.settles() {
        return ServoLambdaLimit::FailsAtTop {
            lambda_s: o.lambda_hi_s,
            failure: top,
        };
    }
    let (hi, lo) = (o.lambda_hi_s.ln(), o.lambda_lo_s.ln());
    let mut passing = hi;
    for i in 1..o.grid_points {
        let l = hi + (lo - hi) * i as f64 / (o.grid_points - 1) as f64;
        let r = settles(l.exp());
        if r.settles() {
            passing = l;
            continue;
        }
        let (mut good, mut bad, mut failure) = (passing, l, r);
        while good - bad > o.rel_tol.ln_1p() {
            let mid = 0.5 * (good + bad);
            let r = settles(mid.exp());
            if r.settles() {
                good = mid;
            } else {
                bad = mid;
                failure = r;
            }
        }
        return ServoLambdaLimit::Limit {
            lambda_s: good.exp(),
            fails_at_s: bad.exp(),
            failure,
        };
    }
    ServoLambdaLimit::BelowScan {
        lowest_s: o.lambda_lo_s,
    }
}

#[test]
fn the_sliced_search_gives_the_plain_search_and_reports_progress() {
    let nominal = Family::table2().nominal();
    let options = LambdaLimitOptions {
        grid_points: 12,
        rel_tol: 1e-2,
        ..LambdaLimitOptions::default()
    };
    let amplitudes = [0.25, 0.5];
    let mut runner = ServoLimitRunner::new(ServoParams::default(), nominal, &amplitudes, options);
    let (mut last, mut seen_second) = (0.0, false);
    while !runner.is_done() {
        runner.step();
        let p = runner.progress();
        assert!(p >= last && p <= 1.0, "progress {p} after {last}");
        last = p;
        let (i, n) = runner.amplitude();
        assert_eq!(n, 2);
        seen_second |= i == 1;
    }
    assert!(
        seen_second,
        "the second amplitude was reported while searched"
    );
    assert_eq!(runner.progress(), 1.0);
    let rows = runner.take_result().unwrap().unwrap();
    for (row, &a) in rows.iter().zip(&amplitudes) {
        assert_eq!(row.amplitude_rev, a);
        assert_eq!(row.limit, plain_search(&nominal, a, &options));
        assert!(row.limit.lambda_s().is_some(), "{row:?}");
        let alone = servo_lambda_limit(&ServoParams::default(), &nominal, a, &options).unwrap();
        assert_eq!(row.limit, alone);
    }
}
