//! The maps between a plane of gains and its controllers (`Plane::controller_at`,
//! `Plane::point_of`, `Plane::of`), the IMC-PD line built from a family's lambda_min
//! (`ImcLine::new`), the controller's bounds (`check_gain`, `check_filter`), its JSON read
//! through its checking constructor, and its one text form (`Display`).

use proptest::prelude::*;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::{DesignSearch, ImcLine, Plane};
use robust_servo_core::model::controller::{check_filter, check_gain};
use robust_servo_core::model::{
    Controller, ControllerError, ControllerKind, Family, MAX_GAIN, MIN_GAIN,
};

/// A gain the controller accepts, over its whole range of magnitudes (gains are >= 0).
fn gain() -> impl Strategy<Value = f64> {
    (-100.0f64..=100.0).prop_map(|e| 10f64.powf(e).clamp(MIN_GAIN, MAX_GAIN))
}

fn filter() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        (-100.0f64..=100.0).prop_map(|e| 10f64.powf(e).min(MAX_GAIN))
    ]
}

fn plane() -> impl Strategy<Value = Plane> {
    prop_oneof![
        filter().prop_map(Plane::pd),
        Just(Plane::pi()),
        (prop_oneof![Just(0.0), gain()], filter()).prop_map(|(ki, tf)| Plane::pid(ki, tf)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// A point of a plane is the point of its controller, exactly, at every scale of the
    /// gains; and the controller's plane (of its kind) is the plane, its controller the same.
    #[test]
    fn a_point_round_trips_through_its_controller(plane in plane(), a in gain(), b in gain()) {
        let c = plane.controller_at([a, b]).unwrap();
        prop_assert_eq!(plane.point_of(&c), [a, b]);
        let kind = plane.controller_kind();
        let back = Plane::of(kind, &c);
        prop_assert_eq!(back.kind, plane.kind);
        prop_assert_eq!(back.controller_at(back.point_of(&c)).unwrap(), c);
        // Tf is the plane's where the point has a derivative term.
        if plane.kind != ControllerKind::Pi {
            prop_assert_eq!(back.tf_s, plane.tf_s);
        }
    }

    /// A controller's JSON reads back as the same controller; the bounds the CLI's flags
    /// use are the constructor's.
    #[test]
    fn a_controller_round_trips_through_its_json(
        kp in gain(), ki in prop_oneof![Just(0.0), gain()], kd in prop_oneof![Just(0.0), gain()],
        tf in filter(),
    ) {
        let c = Controller::new(kp, ki, kd, tf).unwrap();
        let text = serde_json::to_string(&c).unwrap();
        let back: Controller = serde_json::from_str(&text).unwrap();
        prop_assert_eq!(back, c);
        prop_assert_eq!(check_gain("Kp", kp), Ok(kp));
        prop_assert_eq!(check_filter(tf), Ok(tf));
    }

    /// A negative gain of any magnitude is refused with its own reason, in every term.
    #[test]
    fn a_negative_gain_is_refused_in_every_term(g in gain(), term in 0usize..3) {
        let mut gains = [1.0, 1.0, 1.0];
        gains[term] = -g;
        let e = Controller::new(gains[0], gains[1], gains[2], 0.0).unwrap_err();
        let name = ["Kp", "Ki", "Kd"][term];
        prop_assert_eq!(e, ControllerError::NegativeGain { name, value: -g });
        let refused = matches!(check_gain(name, -g), Err(ControllerError::NegativeGain { .. }));
        prop_assert!(refused, "check_gain({}, {})", name, -g);
    }
}

#[test]
fn the_plane_names_its_axes_and_kind() {
    assert_eq!(Plane::pd(0.0).axes(), ["Kp", "Kd"]);
    assert_eq!(Plane::pi().axes(), ["Kp", "Ki"]);
    assert_eq!(Plane::pid(0.5, 0.01).axes(), ["Kp", "Kd"]);
    let c = Controller::pid(1.0, 0.5, 0.2, 0.01).unwrap();
    assert_eq!(Plane::of(ControllerKind::Pd, &c), Plane::pd(0.01));
    assert_eq!(Plane::of(ControllerKind::Pi, &c), Plane::pi());
    assert_eq!(Plane::of(ControllerKind::Pid, &c), Plane::pid(0.5, 0.01));
    assert_eq!(Plane::pi().point_of(&c), [1.0, 0.5]);
    assert_eq!(Plane::pd(0.01).point_of(&c), [1.0, 0.2]);
    for plane in [Plane::pd(0.0), Plane::pi(), Plane::pid(1.0, 0.0)] {
        let of = Plane::of(plane.controller_kind(), &Controller::pi(1.0, 1.0).unwrap());
        assert_eq!(of.kind, plane.kind);
        let ki = if plane.kind == ControllerKind::Pid {
            1.0
        } else {
            0.0
        };
        assert_eq!(of.ki, ki);
    }
    // The origin of a plane without Ki is refused as the controller refuses it.
    assert_eq!(
        Plane::pd(0.0).controller_at([0.0, 1.0]),
        Err(ControllerError::CancelsIntegrator)
    );
}

#[test]
fn a_controllers_json_is_refused_as_its_constructor_refuses_it() {
    let read = |text: &str| serde_json::from_str::<Controller>(text);
    assert_eq!(
        read(r#"{"Kp": 1.5, "Kd": 0.4}"#).unwrap(),
        Controller::pd(1.5, 0.4, 0.0).unwrap()
    );
    for (text, why) in [
        (r#"{"Kp": 0}"#, "Kp and Ki are both 0"),
        (r#"{"Kp": 1e300}"#, "Kp = 1e300 must be"),
        (r#"{"Kp": 1, "Kd": 1, "Tf": -1}"#, "Tf = -1 s must be"),
        (r#"{"Kp": 1, "gain": 2}"#, "unknown field"),
        (r#"{"Ki": 1}"#, "missing field `Kp`"),
    ] {
        let e = read(text).unwrap_err().to_string();
        assert!(e.contains(why), "{text}: {e}");
    }
    // The refusals of a term the kind lacks name no flag of the CLI.
    let e = Controller::of_kind(ControllerKind::Pd, 1.0, 2.0, 0.0, 0.0).unwrap_err();
    assert!(!e.to_string().contains("--"), "{e}");
}

#[test]
fn a_controller_is_written_as_its_kind_and_gains() {
    let c = Controller::pd(1.44961, 0.37284, 0.0).unwrap();
    assert_eq!(
        c.to_string(),
        "PD Kp = 1.44961, Ki = 0 1/s, Kd = 0.37284 s, Tf = 0 s"
    );
    assert_eq!(
        format!("{c:.4}"),
        "PD Kp = 1.4496, Ki = 0.0000 1/s, Kd = 0.3728 s, Tf = 0.0000 s"
    );
    let c = Controller::pid(1.2, 0.3, 0.25, 0.01).unwrap();
    assert_eq!(
        format!("{c:.2}"),
        "PID Kp = 1.20, Ki = 0.30 1/s, Kd = 0.25 s, Tf = 0.01 s"
    );
    assert!(
        Controller::pi(0.5, 0.2)
            .unwrap()
            .to_string()
            .starts_with("PI Kp = 0.5, Ki = 0.2 1/s")
    );
}

/// The family's IMC-PD line: its ticks are the 1-2-5 lambdas of the range, each the point
/// (Kc, Kc tau0) of the IMC-PD of its lambda, and its lambda_min points those of the design
/// search's lambda_min.
#[test]
fn the_imc_line_of_a_family_has_its_ticks_and_both_lambda_min() {
    let up = Family::table2().uncertain_plant();
    let search = DesignSearch::new(&up).unwrap();
    let cdt = search.lambda_min(RobustnessTest::Cdt).lambda_s();
    let disk = search.lambda_min(RobustnessTest::Disk).lambda_s();
    let line = ImcLine::new(&up, [0.03, 3.0], cdt, disk);
    let lambdas: Vec<f64> = line.ticks.iter().map(|t| t.0).collect();
    assert_eq!(lambdas, [0.05, 0.1, 0.2, 0.5, 1.0, 2.0]);
    let (k0, tau0) = (up.nominal().k(), up.nominal().tau());
    for (lambda, p) in &line.ticks {
        let kc = 1.0 / (lambda * k0);
        assert_eq!(*p, [kc, kc * tau0], "{lambda}");
    }
    let kc = 1.0 / (cdt.unwrap() * k0);
    let p = line.lambda_min_cdt.unwrap();
    assert!((p[0] / kc - 1.0).abs() < 1e-15 && (p[1] / (kc * tau0) - 1.0).abs() < 1e-15);
    assert_eq!(line.lambda_min_cdt_s, cdt);
    assert_eq!(line.lambda_min_disk_s, disk);
    assert!(line.lambda_min_disk.is_some());
    let d = line.direction;
    assert!((d[1] / d[0] - tau0).abs() < 1e-12 && (d[0].hypot(d[1]) - 1.0).abs() < 1e-15);
    // A lambda that is not > 0 has no point; an empty or inverted range no ticks.
    let none = ImcLine::new(&up, [1.0, 0.5], Some(0.0), Some(f64::NAN));
    assert!(none.ticks.is_empty());
    assert_eq!(
        (
            none.lambda_min_cdt,
            none.lambda_min_disk,
            none.lambda_min_cdt_s
        ),
        (None, None, None)
    );
    assert_eq!(ImcLine::point_at(&up.nominal(), -1.0), None);
}
