//! Malformed records give clear errors naming the file, line and field.

use robust_servo_core::ident::{IdentError, Record, identify};

fn good(n: usize) -> String {
    let mut s = String::from("t,r,u,y\n");
    for i in 0..n {
        let r = if i >= 5 { 0.25 } else { 0.0 };
        s.push_str(&format!("{},{},{},{}\n", i as f64 * 0.0084, r, r, 0.0));
    }
    s
}

fn err(text: &str) -> String {
    Record::from_csv_str(text, "rec.csv")
        .unwrap_err()
        .to_string()
}

#[test]
fn empty_record() {
    let e = err("");
    assert!(e.contains("rec.csv") && e.contains("empty"), "{e}");
    let e = err("   \n\n");
    assert!(e.contains("empty"), "{e}");
}

#[test]
fn header_only() {
    let e = err("t,r,u,y\n");
    assert!(e.contains("rec.csv") && e.contains("0 samples"), "{e}");
}

#[test]
fn wrong_columns() {
    let e = err("time,setpoint,y\n0,0,0\n");
    assert!(
        e.contains("column `t`") && e.contains("time,setpoint,y"),
        "{e}"
    );
    let mut text = good(30);
    text = text.replace("t,r,u,y", "t,r,v,y");
    let e = err(&text);
    assert!(e.contains("column `u`"), "{e}");
}

#[test]
fn ragged_row() {
    let mut text = good(30);
    text.push_str("1,2,3\n");
    let e = err(&text);
    assert!(e.contains("line 32") && e.contains("3 fields"), "{e}");
}

#[test]
fn nan_and_text_values() {
    let text = good(30).replacen("0.0168,0,0,0", "0.0168,0,NaN,0", 1);
    let e = err(&text);
    assert!(
        e.contains("line 4") && e.contains("field `u`") && e.contains("NaN"),
        "{e}"
    );
    let text = good(30).replacen("0.0168,0,0,0", "0.0168,0,0,abc", 1);
    let e = err(&text);
    assert!(
        e.contains("line 4") && e.contains("field `y`") && e.contains("abc"),
        "{e}"
    );
    let text = good(30).replacen("0.0168,0,0,0", "0.0168,inf,0,0", 1);
    let e = err(&text);
    assert!(e.contains("field `r`") && e.contains("not finite"), "{e}");
}

#[test]
fn non_uniform_and_non_monotone_time() {
    let text = good(30).replacen("0.0252,", "0.03,", 1);
    let e = err(&text);
    assert!(e.contains("line 5") && e.contains("non-uniform"), "{e}");
    let text = good(30).replacen("0.0252,", "0.0,", 1);
    let e = err(&text);
    assert!(
        e.contains("line 5") && e.contains("does not increase"),
        "{e}"
    );
}

#[test]
fn too_few_samples_and_no_experiment() {
    let e = err(&good(5));
    assert!(e.contains("5 samples"), "{e}");
    // A valid record without any set-point change: nothing to identify.
    let mut s = String::from("t,r,u,y\n");
    for i in 0..50 {
        s.push_str(&format!("{},0,0,0\n", i as f64 * 0.01));
    }
    let rec = Record::from_csv_str(&s, "flat.csv").unwrap();
    let e = identify(&rec).unwrap_err();
    assert!(matches!(e, IdentError::NoExperiments { .. }), "{e}");
    assert!(e.to_string().contains("flat.csv"));
}

#[test]
fn columns_in_any_order_and_round_trip() {
    let rec = Record::from_csv_str(&good(30), "a.csv").unwrap();
    let text = rec.to_csv_string();
    let again = Record::from_csv_str(&text, "b.csv").unwrap();
    assert_eq!(rec.signals.y_rev, again.signals.y_rev);
    let swapped = "y,u,r,t\n".to_string()
        + &(0..20)
            .map(|i| format!("{},{},{},{}\n", 0.5, 0.1, 1.0, i as f64 * 0.01))
            .collect::<String>();
    let rec = Record::from_csv_str(&swapped, "c.csv").unwrap();
    assert_eq!(rec.signals.r_rev[0], 1.0);
    assert!((rec.sample_period_s() - 0.01).abs() < 1e-12);
}

#[test]
fn missing_file() {
    let e = Record::from_csv_path(std::path::Path::new("/nonexistent/x.csv")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.csv"), "{e}");
}

#[test]
fn a_byte_order_mark_is_dropped_and_non_utf8_files_are_named() {
    // As for families: spreadsheets write a BOM before the header.
    let with_bom = format!("\u{feff}{}", good(30));
    assert_eq!(
        Record::from_csv_str(&with_bom, "bom.csv").unwrap(),
        Record::from_csv_str(&good(30), "bom.csv").unwrap()
    );
    // A Latin-1 file: the error names the file and the first byte that is not UTF-8 (8 + 8 +
    // 11 bytes precede the e acute).
    let dir = std::env::temp_dir().join(format!("rsl-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.csv");
    std::fs::write(&path, b"t,r,u,y\n0,0,0,0\n0.0084,1,1,\xe9\n").unwrap();
    let e = Record::from_csv_path(&path).unwrap_err().to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        e.contains("latin1.csv") && e.contains("not a UTF-8 text file") && e.contains("offset 27"),
        "{e}"
    );
}

#[test]
fn line_numbers_count_blank_lines() {
    // header 1, blank 2, samples on 3 and 4, blank 5: the sample whose time does not increase
    // is on line 6 of the file (its 4th row).
    let mut text = String::from("t,r,u,y\n\n0,0,0,0\n0.01,0,0,0\n\n0.01,0,0,0\n");
    for i in 2..12 {
        text.push_str(&format!("{},0,0,0\n", i as f64 * 0.01));
    }
    let e = err(&text);
    assert!(e.contains("line 6") && e.contains("`t`"), "{e}");
    let e = err("t,r,u,y\n\n\n0,0,0,0\n0.01,0,0,x\n");
    assert!(e.contains("line 5") && e.contains("`y`"), "{e}");
}
