//! Benchmarks of the analysis core: one frequency's full analysis, a 1000-point curve set at a
//! new lambda with l cached, and both lambda_min searches (the family's grid built included)
//! for Table 2, a family with a 1 ms delay and a delay-free one; the worst member, the
//! family's margins and the conservatism ladder; and `analyze` of a
//! 100k-member family, its CSV file read, parsed and reported by the CLI in-process.

use clap::Parser as _;
use criterion::{Criterion, criterion_group, criterion_main};
use robust_servo::cli::{Cli, run};
use robust_servo_core::analysis::design::{DesignSearch, RobustnessTest};
use robust_servo_core::analysis::{
    CurveCache, Design, FrequencyAnalysis, NegativeReach, OmegaGrid, Plane, analyse,
    analyse_with_curves, conservatism, family_margins, region, worst_at_peak,
};
use robust_servo_core::cancel::CancelToken;
use robust_servo_core::model::{Controller, Family, ImcPd, Param};
use std::hint::black_box;

/// A family CSV of `n` members spread over Table 2's box (K 2.27 .. 2.94, tau 0.088 .. 0.37 s,
/// theta 0.10 .. 0.15 s).
fn big_family_csv(n: usize) -> String {
    let mut s = String::from("label,amplitude_rev,K,tau,theta\n");
    for i in 0..n {
        let x = (i % 1000) as f64 / 999.0;
        let y = ((i * 7) % 1000) as f64 / 999.0;
        let z = ((i * 13) % 1000) as f64 / 999.0;
        s.push_str(&format!(
            "m{i},0.5,{:.4},{:.4},{:.4}\n",
            2.2669 + 0.6685 * x,
            0.0883 + 0.2775 * y,
            0.1000 + 0.0499 * z
        ));
    }
    s
}

fn benches(c: &mut Criterion) {
    let up = Family::table2().uncertain_plant();
    let ctrl = ImcPd::design(&up.nominal(), 0.265).unwrap();
    c.bench_function("frequency_analysis_w5", |b| {
        b.iter(|| FrequencyAnalysis::new(black_box(&up), &ctrl, black_box(5.0)))
    });
    let cache = CurveCache::new(&up, OmegaGrid::log_space(1e-2, 1e3, 1000).unwrap()).unwrap();
    let mut lambda = 0.2;
    c.bench_function("curves_1000_new_lambda_cached", |b| {
        b.iter(|| {
            lambda = if lambda > 1.0 { 0.2 } else { lambda * 1.001 };
            cache.curves(black_box(lambda))
        })
    });
    c.bench_function("curve_cache_build_1000", |b| {
        b.iter(|| CurveCache::new(&up, OmegaGrid::log_space(1e-2, 1e3, 1000).unwrap()).unwrap())
    });
    c.bench_function("lambda_min_both_searches", |b| {
        b.iter(|| {
            let s = DesignSearch::new(black_box(&up)).unwrap();
            (
                s.lambda_min(RobustnessTest::Disk),
                s.lambda_min(RobustnessTest::Cdt),
            )
        })
    });
    // Beyond the paper: a 1 ms delay (the grid reaches 5e5 rad/s) and a delay-free family.
    for (name, theta_factor) in [("theta_over_100", 0.01), ("theta_zero", 0.0)] {
        let f = Family::table2()
            .edited(|ms| {
                for m in ms {
                    let theta = m.params.theta() * theta_factor;
                    m.params = m.params.with(Param::Theta, theta).unwrap();
                }
            })
            .unwrap();
        let other = f.uncertain_plant();
        c.bench_function(&format!("lambda_min_both_searches_{name}"), |b| {
            b.iter(|| {
                let s = DesignSearch::new(black_box(&other)).unwrap();
                (
                    s.lambda_min(RobustnessTest::Disk),
                    s.lambda_min(RobustnessTest::Cdt),
                )
            })
        });
    }
    let search = DesignSearch::new(&up).unwrap();
    c.bench_function("peaks_at_lambda", |b| {
        b.iter(|| search.peaks(black_box(0.265)))
    });
    // What a new lambda adds (target < 2 ms): the worst member at the known k_N peak
    // (its rightmost pole checked) and the family's margins, from the cached grid; above and
    // below lambda_min (CDT).
    let reach = NegativeReach::of(&search);
    for lambda in [0.265, 0.15] {
        let peak = search.peak(RobustnessTest::Cdt, lambda);
        c.bench_function(&format!("worst_member_and_margins_lambda_{lambda}"), |b| {
            b.iter(|| {
                (
                    worst_at_peak(&search, black_box(lambda), &peak).unwrap(),
                    family_margins(&search, reach.as_ref(), black_box(lambda)).unwrap(),
                )
            })
        });
    }
    let peak = search.peak(RobustnessTest::Cdt, 0.265);
    c.bench_function("worst_member_only", |b| {
        b.iter(|| worst_at_peak(&search, black_box(0.265), &peak).unwrap())
    });
    c.bench_function("margins_only", |b| {
        b.iter(|| family_margins(&search, reach.as_ref(), black_box(0.265)).unwrap())
    });
    // A lambda change as the app computes it: the one analysis of the IMC-PD with its curves
    // on the family's grid, its worst member and its margins.
    c.bench_function("lambda_change_analysis", |b| {
        b.iter(|| {
            let design = Design::imc_pd(&search, black_box(0.265)).unwrap();
            let (a, curves) = analyse_with_curves(&search, &design).unwrap();
            let worst = a.worst_member(&search, None).unwrap();
            let margins = a.margins(&search).unwrap();
            (a, curves, worst, margins)
        })
    });
    // The ladder on a family change (target < 50 ms): weight fit and check, 200 samples.
    let family = Family::table2();
    c.bench_function("conservatism_ladder_200_samples", |b| {
        b.iter(|| conservatism(&search, &family, 200, 1).unwrap())
    });
}

/// The controller plane: one dragged controller analysed as the app does on a drag
/// (crates/app/src/derived.rs: the one analysis on the family's design search with its curves
/// on the family's grid, the worst member, the margins: what every view shows; target < 2 ms),
/// the same as the CLI runs it (the design search built first), and the region of 512 rays
/// on a family change (target < 250 ms on 2 cores), PD (with the IMC line) and PI; the PID plane
/// at a fixed Ki with 16 rays.
fn controller_plane(c: &mut Criterion) {
    let up = Family::table2().uncertain_plant();
    let n = up.nominal();
    let search = DesignSearch::new(&up).unwrap();
    // A PD near the IMC-PD at lambda = 0.3 s, Td off tau0; a PID; a PD off the IMC line that
    // no member of the box survives (the worst member's search over the trace's ends).
    let dragged = Controller::pd(1.0 / (0.3 * n.k()), 0.8 * n.tau() / (0.3 * n.k()), 0.0).unwrap();
    let pid = Controller::pid(
        1.0 / (0.3 * n.k()),
        0.5 / (n.k() * n.tau() * n.tau()),
        0.25 / n.k(),
        0.0,
    )
    .unwrap();
    let unstable =
        Controller::pd(1.0 / (0.15 * n.k()), 0.6 * n.tau() / (0.15 * n.k()), 0.0).unwrap();
    for (name, ctrl) in [("pd", dragged), ("pid", pid), ("pd_not_robust", unstable)] {
        c.bench_function(&format!("drag_{name}"), |b| {
            b.iter(|| {
                let design = Design::Free(ctrl);
                let (a, curves) = analyse_with_curves(black_box(&search), &design).unwrap();
                let worst = a.worst_member(&search, None).unwrap();
                let margins = a.margins(&search).unwrap();
                (a, curves, worst, margins)
            })
        });
    }
    // The CLI's `analyze`, `worst` and `margins` of one controller: the family's design search
    // built, then the one analysis on it.
    c.bench_function("analyse_controller_cli_pd", |b| {
        b.iter(|| {
            let search = DesignSearch::new(black_box(&up)).unwrap();
            let a = analyse(&search, &Design::Free(dragged)).unwrap();
            let worst = a.worst_member(&search, None).unwrap();
            let margins = a.margins(&search).unwrap();
            (a, worst, margins)
        })
    });
    let cancel = CancelToken::new();
    for (name, plane) in [("pd", Plane::pd(0.0)), ("pi", Plane::pi())] {
        c.bench_function(&format!("region_512_rays_{name}"), |b| {
            b.iter(|| region(black_box(&up), &plane, 512, &cancel).unwrap())
        });
    }
    // The PID plane's D-partition rays are slower: 16 rays, and the 512 of the target (any
    // plane's 512 rays within 1 s on 2 cores).
    let pid_plane = Plane::pid(0.5 / (n.k() * n.tau() * n.tau()), 0.0);
    c.bench_function("region_16_rays_pid", |b| {
        b.iter(|| region(black_box(&up), &pid_plane, 16, &cancel).unwrap())
    });
    c.bench_function("region_512_rays_pid", |b| {
        b.iter(|| region(black_box(&up), &pid_plane, 512, &cancel).unwrap())
    });
}

/// `robust-servo analyze --family F.csv` on a 100k-member family (about 3 MB): reading the
/// file, parsing and checking every member, the nominal and box, both lambda_min, the peaks
/// and the report (target < 1 s).
fn analyze_big_family(c: &mut Criterion) {
    let path = std::env::temp_dir().join(format!("robust-servo-bench-{}.csv", std::process::id()));
    std::fs::write(&path, big_family_csv(100_000)).unwrap();
    let file = path.to_str().unwrap().to_string();
    c.bench_function("analyze_cli_100k_members", |b| {
        b.iter(|| {
            let cli = Cli::try_parse_from(["robust-servo", "analyze", "--family", &file]).unwrap();
            let mut out = Vec::new();
            run(cli.command.unwrap(), &mut out).unwrap();
            out
        })
    });
    let _ = std::fs::remove_file(&path);
}

criterion_group! {
    name = big_family;
    config = Criterion::default().sample_size(10);
    targets = analyze_big_family
}

criterion_group! {
    name = analysis;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_group! {
    name = plane;
    config = Criterion::default().sample_size(10);
    targets = controller_plane
}
criterion_main!(analysis, big_family, plane);
