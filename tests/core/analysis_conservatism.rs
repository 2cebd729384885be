//! The conservatism ladder: lambda_min by the value sets (CDT), the disk, a rational
//! weight over l(w) and a sampled family, checked against references computed differently.

use robust_servo_core::analysis::design::DesignSearch;
use robust_servo_core::analysis::{ValueSet, conservatism};
use robust_servo_core::model::{Family, ImcPd, complementary_sensitivity};

/// max over a fine log grid of |T0(jw)| b(w) at lambda (the disk test with the bound b).
fn disk_peak(family: &Family, lambda: f64, b: impl Fn(f64) -> f64) -> f64 {
    let up = family.uncertain_plant();
    let c = ImcPd::design(&up.nominal(), lambda).unwrap();
    (0..20_000)
        .map(|i| 0.01 * (1e6f64).powf(i as f64 / 19_999.0))
        .map(|w| {
            let l0 = up.nominal().freq_response(w) * c.freq_response(w);
            complementary_sensitivity(l0).norm() * b(w)
        })
        .fold(0.0, f64::max)
}

#[test]
fn table_2s_ladder_runs_from_sampled_to_weight_and_each_rung_checks_out() {
    let family = Family::table2();
    let up = family.uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let ladder = conservatism(&search, &family, 400, 7).unwrap();
    let l = |m: robust_servo_core::analysis::LambdaMin| m.lambda_s().unwrap();
    let (sampled, cdt, disk, weight) = (
        l(ladder.lambda_min_sampled),
        l(ladder.lambda_min_cdt),
        l(ladder.lambda_min_disk),
        l(ladder.lambda_min_weight),
    );
    eprintln!(
        "sampled {sampled} cdt {cdt} disk {disk} weight {weight} {:?}",
        ladder.weight
    );
    assert!(
        sampled <= cdt && cdt < disk && disk <= weight,
        "{sampled} {cdt} {disk} {weight}"
    );
    // The 400 draws and the 8 members of Table 2.
    assert_eq!(ladder.sampled_members, 400 + 8);
    // Reproducible for a seed, different for another.
    assert_eq!(conservatism(&search, &family, 400, 7).unwrap(), ladder);
    assert_ne!(
        conservatism(&search, &family, 400, 8)
            .unwrap()
            .lambda_min_sampled,
        ladder.lambda_min_sampled
    );

    // The weight: first order, highest power first, covering l(w) on a grid ten times finer
    // than the fit's, l computed afresh at each point.
    let w = &ladder.weight;
    assert!(w.verified);
    assert_eq!((w.num.len(), w.den.len()), (2, 2));
    let unit = ImcPd::design(&up.nominal(), 1.0).unwrap();
    for i in 0..10_000 {
        let om = 0.03 * (1e5f64).powf(i as f64 / 9_999.0);
        let l = ValueSet::new(&up, &unit, om).uncertainty_bound().l_mult;
        assert!(
            w.magnitude(om) >= l,
            "at {om}: |w_I| {} < l {l}",
            w.magnitude(om)
        );
    }
    // Its lambda_min is where the disk test with |w_I| just holds, on a grid of our own.
    assert!(disk_peak(&family, weight * 1.001, |om| w.magnitude(om)) < 1.0);
    assert!(disk_peak(&family, weight * 0.999, |om| w.magnitude(om)) > 1.0);
    // And the disk's own lambda_min the same way, with l(w).
    let l_of = |om: f64| ValueSet::new(&up, &unit, om).uncertainty_bound().l_mult;
    assert!(disk_peak(&family, disk * 1.001, l_of) < 1.0);
    assert!((disk - 0.2635).abs() < 1e-3 && (cdt - 0.196).abs() < 1e-3);
}
