//! Lessons (crates/core/src/lesson/): the built-in lesson follows the paper, a teacher's file gets an
//! error with its line, and each task's check agrees with references computed differently
//! (the paper's lambda_min, a dense scan of k_N, the CPR point's own member, Table 2's
//! columns).

use crate::cli_support::{run_cli, temp_file};
use crate::common::loop_value;
use robust_servo_core::analysis::design::RobustnessTest;
use robust_servo_core::analysis::{DesignSearch, FrequencyAnalysis};
use robust_servo_core::lesson::{
    Lesson, LessonError, Task, TaskFacts, TaskKind, builtin, builtin_lessons, cpr_edge_kind,
};
use robust_servo_core::model::{Family, ImcPd, Param};

fn paper() -> &'static Lesson {
    builtin("paper").expect("the built-in lesson")
}

#[test]
fn the_builtin_lesson_follows_the_paper() {
    assert_eq!(builtin_lessons().len(), 1);
    let lesson = paper();
    assert!(lesson.steps.len() >= 8, "{} steps", lesson.steps.len());
    // The sections the issue names, in the paper's order.
    let sections: Vec<&str> = lesson.steps.iter().map(|s| s.section.as_str()).collect();
    let mut at = 0;
    for wanted in [
        "2.1", "2.2.1", "Fig. 4", "2.2.2.1", "2.2.2.2", "Fig. 5", "Fig. 7",
    ] {
        let i = sections[at..]
            .iter()
            .position(|s| s.contains(wanted))
            .unwrap_or_else(|| {
                panic!("no step for section {wanted} after step {at}: {sections:?}")
            });
        at += i;
    }
    // A step goes below lambda_min (CDT) = 0.196 s (Table 2) and shows the worst member; the
    // last one sets the servo far below both lambda_min (its own limit).
    let worst = &lesson.steps[lesson.find_step("below-limit").unwrap()];
    assert!(worst.state.lambda_s < 0.196);
    assert!(
        worst
            .highlight
            .contains(&robust_servo_core::lesson::Highlight::WorstMember)
    );
    let last = lesson.steps.last().unwrap();
    assert_eq!(last.state.view, robust_servo_core::lesson::View::Steps);
    assert!(last.state.lambda_s < 0.196 / 2.0);
    // Each step sets a state of its own (they draw different pictures).
    for (i, a) in lesson.steps.iter().enumerate() {
        for b in &lesson.steps[i + 1..] {
            assert!(
                a.state != b.state || a.highlight != b.highlight,
                "{} and {} set the same picture",
                a.id,
                b.id
            );
        }
    }
    // At most one equation, on one line; texts are a few sentences.
    for s in &lesson.steps {
        assert!(s.text.split(". ").count() <= 8, "{}: too long", s.id);
    }
}

#[test]
fn find_step_takes_an_id_or_a_number() {
    let lesson = paper();
    assert_eq!(lesson.find_step("rig"), Some(0));
    assert_eq!(lesson.find_step("3"), Some(2));
    assert_eq!(lesson.find_step("0"), None);
    assert_eq!(
        lesson.find_step(&format!("{}", lesson.steps.len() + 1)),
        None
    );
    assert_eq!(lesson.find_step("nope"), None);
}

/// A minimal lesson with `state` as its one step's state (line 8 holds the state).
fn one_step(state: &str, task: &str) -> String {
    format!(
        "{{\n  \"id\": \"t\",\n  \"title\": \"T\",\n  \"steps\": [\n    {{\n      \"id\": \"s1\",\n      \"title\": \"S\", \"section\": \"1\", \"text\": \"Hello.\",\n      \"state\": {state}{task}\n    }}\n  ]\n}}\n"
    )
}

#[test]
fn a_minimal_lesson_loads() {
    let text = one_step(r#"{ "lambda_s": 0.3, "omega_rad_s": 2 }"#, "");
    let lesson = Lesson::from_json(&text, "mine.json").unwrap();
    assert_eq!(lesson.steps[0].state.family().unwrap(), Family::table2());
}

#[test]
fn a_bad_lesson_names_its_line() {
    // Syntax: a missing comma on line 8.
    let text = one_step(r#"{ "lambda_s": 0.3 "omega_rad_s": 2 }"#, "");
    match Lesson::from_json(&text, "mine.json") {
        Err(LessonError::Syntax { line, .. }) => assert_eq!(line, 8),
        other => panic!("{other:?}"),
    }
    // An unknown field (a typo) is refused, not ignored.
    let text = one_step(r#"{ "lambda_s": 0.3, "omega_rads": 2 }"#, "");
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mine.json: line 8") && e.contains("omega_rads"),
        "{e}"
    );
    // A value out of range: the state's closing brace (line 8, column 51) and the field.
    let text = one_step(r#"{ "lambda_s": -1, "omega_rad_s": 2 }"#, "");
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("mine.json: line 8, column 51: state.lambda_s: -1 is outside "),
        "{e}"
    );
    // A task of an unknown kind, and one missing a field.
    let state = r#"{ "lambda_s": 0.3, "omega_rad_s": 2 }"#;
    let text = one_step(
        state,
        ",\n\"task\": { \"prompt\": \"p\", \"kind\": \"guess\" }",
    );
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    // A task's own checks are placed at its closing brace (line 9, column 42).
    assert!(
        e.contains("unknown kind `guess`") && e.contains("mine.json: line 9, column 42: "),
        "{e}"
    );
    let text = one_step(
        state,
        ",\n\"task\": { \"prompt\": \"p\", \"kind\": \"omega_peak\", \"curve\": \"k_n\" }",
    );
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("needs the field `tolerance`"), "{e}");
    let text = one_step(
        state,
        ",\n\"task\": { \"prompt\": \"p\", \"kind\": \"lambda_limit\", \"test\": \"disk\", \"tolerance\": 2 }",
    );
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("task.tolerance"), "{e}");
    // A family that does not validate.
    let text = one_step(
        r#"{ "lambda_s": 0.3, "omega_rad_s": 2, "family": [ { "label": "a", "K": -1, "tau": 0.1, "theta": 0.1 } ] }"#,
        "",
    );
    let e = Lesson::from_json(&text, "mine.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("state.family"), "{e}");
    // Duplicate step ids; an empty lesson; not JSON at all; a byte-order mark is fine.
    let dup = r#"{"id":"t","title":"T","steps":[
{"id":"a","title":"A","section":"1","text":"x","state":{"lambda_s":0.3,"omega_rad_s":2}},
{"id":"a","title":"B","section":"1","text":"y","state":{"lambda_s":0.3,"omega_rad_s":2}}]}"#;
    let e = Lesson::from_json(dup, "dup.json").unwrap_err().to_string();
    assert!(e.contains("appears twice") && e.contains("step 2"), "{e}");
    let e = Lesson::from_json(r#"{"id":"t","title":"T","steps":[]}"#, "e.json").unwrap_err();
    assert!(e.to_string().contains("1 to 100 steps"), "{e}");
    assert!(matches!(
        Lesson::from_json("<html>", "x.json"),
        Err(LessonError::Syntax {
            line: 1,
            column: 1,
            ..
        })
    ));
    let bom = format!("\u{feff}{}", one_step(state, ""));
    assert!(Lesson::from_json(&bom, "bom.json").is_ok());
}

/// A teacher's lesson of two steps, a field a line (the layout an editor gives it).
const TWO_STEPS: &str = r#"{
  "id": "mine",
  "title": "Mine",
  "steps": [
    {
      "id": "one",
      "title": "One",
      "section": "2.1",
      "text": "Hello.",
      "equation": "L = K e^(-theta s) / (tau s + 1)",
      "state": { "lambda_s": 0.3, "omega_rad_s": 2 }
    },
    {
      "id": "two",
      "title": "Two",
      "section": "2.2",
      "text": "Again.",
      "state": { "lambda_s": 0.3, "omega_rad_s": 5 },
      "task": { "prompt": "Find it.", "kind": "lambda_limit", "test": "disk", "tolerance": 0.02 }
    }
  ]
}
"#;

/// The 1-based line and column of the last character of `needle`'s first occurrence in
/// `text` (ASCII: serde_json counts a column in bytes).
fn end_of(text: &str, needle: &str) -> (usize, usize) {
    let end = text.find(needle).unwrap_or_else(|| panic!("no {needle:?}")) + needle.len();
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    (line, end - before.rfind('\n').map_or(0, |i| i + 1))
}

/// The line, column and message of the refusal of `text`.
fn refusal(text: &str) -> (usize, usize, String) {
    match Lesson::from_json(text, "mine.json") {
        Err(e @ LessonError::Invalid { line, column, .. }) => {
            let shown = e.to_string();
            let prefix = format!("mine.json: line {line}, column {column}: ");
            assert!(shown.starts_with(&prefix), "{shown}");
            (line, column, shown[prefix.len()..].to_string())
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn each_kind_of_refusal_carries_the_line_and_column_where_its_value_ends() {
    assert!(Lesson::from_json(TWO_STEPS, "mine.json").is_ok());
    let long = |n: usize| "x".repeat(n);
    // (what is replaced, by what, the text whose last character is the error's position, the
    // message's start)
    let task = r#""kind": "lambda_limit", "test": "disk", "tolerance": 0.02 }"#;
    let cases: Vec<(&str, String, String, &str)> = vec![
        // Ids: a string's closing quote.
        (r#""id": "mine""#, r#""id": "Mine 2""#.into(), r#""id": "Mine 2""#.into(),
         "lesson id: 'Mine 2' must be 1 to 40 of a-z, 0-9, '_' or '-'"),
        (r#""id": "mine""#, r#""id": "paper""#.into(), r#""id": "paper""#.into(),
         "lesson id: 'paper' is the id of a built-in lesson (reserved: paper)"),
        (r#""id": "two""#, r#""id": "two!""#.into(), r#""id": "two!""#.into(),
         "step id: 'two!' must be 1 to 40"),
        // A step id taken before: the second step's closing brace.
        (r#""id": "two""#, r#""id": "one""#.into(), format!("{task}\n    }}"),
         "step 2 id: 'one' appears twice (step 1 has it)"),
        // Text limits: the string's closing quote.
        (r#""title": "Mine""#, r#""title": " ""#.into(), r#""title": " ""#.into(),
         "lesson title: is empty"),
        (r#""title": "Two""#, format!(r#""title": "{}""#, long(121)),
         format!(r#""title": "{}""#, long(121)),
         "step title: is 121 characters long; at most 120 are allowed"),
        (r#""section": "2.2""#, format!(r#""section": "{}""#, long(41)),
         format!(r#""section": "{}""#, long(41)),
         "step section: is 41 characters long; at most 40 are allowed"),
        (r#""text": "Again.""#, format!(r#""text": "{}""#, long(1201)),
         format!(r#""text": "{}""#, long(1201)),
         "step text: is 1201 characters long; at most 1200 are allowed"),
        (r#"(tau s + 1)""#, r#"(tau s + 1)\n= 1""#.into(), r#"(tau s + 1)\n= 1""#.into(),
         "step equation: one line, one equation"),
        (r#""prompt": "Find it.""#, format!(r#""prompt": "{}""#, long(401)),
         format!(r#""prompt": "{}""#, long(401)),
         "task prompt: is 401 characters long; at most 400 are allowed"),
        // A state's values: the state's closing brace.
        (r#""lambda_s": 0.3, "omega_rad_s": 5 }"#, r#""lambda_s": 1e9, "omega_rad_s": 5 }"#.into(),
         r#""lambda_s": 1e9, "omega_rad_s": 5 }"#.into(),
         "state.lambda_s: 1000000000 is outside 3.658e-7 .. 3.658e5 s"),
        (r#""lambda_s": 0.3, "omega_rad_s": 2 }"#, r#""lambda_s": 0.3, "omega_rad_s": 0 }"#.into(),
         r#""lambda_s": 0.3, "omega_rad_s": 0 }"#.into(),
         "state.omega_rad_s: 0 is not > 0"),
        (r#""omega_rad_s": 2 }"#,
         r#""omega_rad_s": 2, "family": [{ "label": "a", "K": -1, "tau": 0.1, "theta": 0.1 }] }"#.into(),
         r#""theta": 0.1 }] }"#.into(),
         "state.family: "),
        // A task's kind and values: the task's closing brace.
        (task, r#""kind": "guess" }"#.into(), r#""kind": "guess" }"#.into(),
         "task kind: unknown kind `guess`"),
        (task, r#""kind": "lambda_limit", "tolerance": 0.02 }"#.into(),
         r#""kind": "lambda_limit", "tolerance": 0.02 }"#.into(),
         "task kind `lambda_limit` needs the field `test`"),
        (task, r#""kind": "lambda_limit", "test": "disk", "tolerance": 2 }"#.into(),
         r#""test": "disk", "tolerance": 2 }"#.into(),
         "task.tolerance: 2 is not in (0, 1]"),
        // A field the schema does not have: its name's closing quote.
        (r#""section": "2.2""#, r#""sektion": "2.2""#.into(), r#""sektion""#.into(),
         "unknown field `sektion`, expected one of"),
    ];
    for (from, to, end, message) in cases {
        assert!(TWO_STEPS.contains(from), "{from}");
        let text = TWO_STEPS.replacen(from, &to, 1);
        let (line, column, shown) = refusal(&text);
        assert_eq!((line, column), end_of(&text, &end), "{shown}");
        assert!(shown.starts_with(message), "{shown}");
    }
    // The number of steps: an empty list at its `]`; the 101st step at its closing brace.
    let text = "{\n  \"id\": \"mine\",\n  \"title\": \"Mine\",\n  \"steps\": [\n  ]\n}\n";
    let (line, column, shown) = refusal(text);
    assert_eq!((line, column), (5, 3), "{shown}");
    assert_eq!(shown, "lesson steps: 0 steps; a lesson has 1 to 100 steps");
    let step = |i: usize| {
        format!(
            r#"    {{"id": "s{i}", "title": "T", "section": "1", "text": "x", "state": {{"lambda_s": 0.3, "omega_rad_s": 2}}}}"#
        )
    };
    let steps: Vec<String> = (1..=101).map(step).collect();
    let text = format!(
        "{{\n  \"id\": \"mine\",\n  \"title\": \"Mine\",\n  \"steps\": [\n{}\n  ]\n}}\n",
        steps.join(",\n")
    );
    let (line, column, shown) = refusal(&text);
    assert_eq!((line, column), (105, step(101).len()), "{shown}");
    assert_eq!(
        shown,
        "lesson steps: 101 steps or more; a lesson has 1 to 100 steps"
    );
    // Not JSON: serde_json's position of the syntax error (a missing comma on line 3).
    let text = TWO_STEPS.replacen(r#""title": "Mine","#, r#""title": "Mine""#, 1);
    match Lesson::from_json(&text, "mine.json") {
        Err(LessonError::Syntax { line, column, .. }) => assert_eq!((line, column), (4, 3)),
        other => panic!("{other:?}"),
    }
}

fn task(lesson: &Lesson, id: &str) -> Task {
    let i = lesson.find_step(id).unwrap();
    lesson.steps[i].task.clone().expect("a task")
}

#[test]
fn the_disk_limit_task_passes_within_two_percent_of_the_papers_lambda_min() {
    let family = Family::table2();
    let search = DesignSearch::new(&family.uncertain_plant()).unwrap();
    let t = task(paper(), "design-disk");
    // The paper's lambda_min (disk) = 0.2635 s (Fig. 5), read to 4 digits.
    let paper_min = 0.2635;
    let check = |lambda: f64| {
        TaskFacts::compute(&search, &family, &t, lambda, 5.0, None)
            .map(|f| t.check(&f))
            .unwrap()
    };
    assert!(
        !check(paper_min * 0.99).solved,
        "the test fails below lambda_min"
    );
    assert!(check(paper_min * 1.002).solved);
    assert!(check(paper_min * 1.018).solved);
    assert!(
        !check(paper_min * 1.03).solved,
        "3 % above is not 'just holds'"
    );
    assert!(!check(0.6).solved);
    let fb = check(0.6).feedback;
    assert!(fb.contains("room to spare"), "{fb}");
    let fb = check(0.2).feedback;
    assert!(fb.contains("fails"), "{fb}");
}

#[test]
fn the_cdt_limit_task_passes_at_the_papers_lambda_min() {
    let family = Family::table2();
    let search = DesignSearch::new(&family.uncertain_plant()).unwrap();
    let t = task(paper(), "design-cdt");
    let paper_min = 0.196;
    let solved = |lambda: f64| {
        t.check(&TaskFacts::compute(&search, &family, &t, lambda, 5.0, None).unwrap())
            .solved
    };
    assert!(!solved(paper_min * 0.99));
    assert!(solved(paper_min * 1.01));
    assert!(!solved(0.2635), "the disk's limit is 34 % above CDT's");
}

/// k_N's peak over w by a dense log scan of the analysis at each w (not the search's
/// refinement).
fn k_n_peak_by_scan(family: &Family, lambda: f64) -> f64 {
    let plant = family.uncertain_plant();
    let c = ImcPd::design(&plant.nominal(), lambda).unwrap();
    let (mut best, mut at) = (0.0, 0.0);
    for i in 0..=3000 {
        let w = 10f64.powf(-1.0 + 3.5 * i as f64 / 3000.0);
        let k = FrequencyAnalysis::new(&plant, &c, w).cpr.k_n;
        if k > best {
            (best, at) = (k, w);
        }
    }
    at
}

#[test]
fn the_k_n_peak_task_passes_within_five_percent_of_a_scanned_peak() {
    let family = Family::table2();
    let search = DesignSearch::new(&family.uncertain_plant()).unwrap();
    let t = task(paper(), "k-n-peak");
    let lambda = 0.265;
    let peak = k_n_peak_by_scan(&family, lambda);
    let solved = |w: f64| {
        t.check(&TaskFacts::compute(&search, &family, &t, lambda, w, None).unwrap())
            .solved
    };
    assert!(solved(peak));
    assert!(solved(peak * 1.04));
    assert!(solved(peak * 0.96));
    assert!(!solved(peak * 1.07));
    assert!(!solved(peak * 0.93));
    let facts = TaskFacts::compute(&search, &family, &t, lambda, 1.0, None).unwrap();
    assert!(t.check(&facts).feedback.contains("higher"));
}

#[test]
fn the_cpr_edge_task_agrees_with_the_member_at_the_cpr_point() {
    let family = Family::table2();
    let plant = family.uncertain_plant();
    let search = DesignSearch::new(&plant).unwrap();
    let t = task(paper(), "critical");
    let TaskKind::CprEdge { omega_rad_s } = t.kind else {
        panic!("a cpr_edge task")
    };
    let c = ImcPd::design(&plant.nominal(), 0.265).unwrap();
    let fa = FrequencyAnalysis::new(&plant, &c, omega_rad_s);
    let edge = cpr_edge_kind(&fa).expect("an edge attains rho_c at w = 5");
    // The plant of the box at the CPR point: its L(jw) (by the tests' own formula) is the
    // point, its varying parameter is inside the box and the two others at bounds.
    let i = fa.cpr.edge.unwrap();
    let q = fa.value_set.edge_member(i, fa.cpr.param_value.unwrap());
    let z = loop_value(&q, &plant.nominal(), 0.265, omega_rad_s);
    assert!(
        (z - fa.cpr.point).norm() < 1e-6 * (1.0 + z.norm()),
        "{z} vs {}",
        fa.cpr.point
    );
    let b = &plant.param_box();
    let at_bound = |v: f64, lo: f64, hi: f64| (v - lo).abs() < 1e-12 || (v - hi).abs() < 1e-12;
    let bounds = [
        (Param::K, at_bound(q.k(), b.k().lo(), b.k().hi())),
        (Param::Tau, at_bound(q.tau(), b.tau().lo(), b.tau().hi())),
        (
            Param::Theta,
            at_bound(q.theta(), b.theta().lo(), b.theta().hi()),
        ),
    ];
    for (p, on_bound) in bounds {
        if p != edge {
            assert!(
                on_bound,
                "{p:?} must sit at a bound on a {edge:?}-edge: {q:?}"
            );
        }
    }
    let outcome =
        |answer| t.check(&TaskFacts::compute(&search, &family, &t, 0.265, 5.0, answer).unwrap());
    assert!(outcome(Some(edge)).solved);
    for wrong in [Param::K, Param::Tau, Param::Theta]
        .into_iter()
        .filter(|p| *p != edge)
    {
        assert!(!outcome(Some(wrong)).solved);
    }
    assert!(!outcome(None).solved);
}

#[test]
fn the_largest_spread_task_reads_table_2s_columns() {
    // Table 2 (assets/table2_family.csv), (max - min) / mean per column, by hand:
    let k = [
        2.2858, 2.2669, 2.3935, 2.5229, 2.7573, 2.8144, 2.8499, 2.9354,
    ];
    let tau = [
        0.0883, 0.1453, 0.2019, 0.2516, 0.3062, 0.3523, 0.3461, 0.3658,
    ];
    let theta = [
        0.1499, 0.1411, 0.1192, 0.1045, 0.0825, 0.0693, 0.0736, 0.0687,
    ];
    let rel = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
        (hi - lo) / (v.iter().sum::<f64>() / v.len() as f64)
    };
    assert!(rel(&tau) > rel(&theta) && rel(&theta) > rel(&k));
    let family = Family::table2();
    let search = DesignSearch::new(&family.uncertain_plant()).unwrap();
    let t = task(paper(), "rig");
    let f = TaskFacts::compute(&search, &family, &t, 0.265, 5.0, Some(Param::Tau)).unwrap();
    assert!(t.check(&f).solved);
    assert!((f.largest_spread_percent - 100.0 * rel(&tau)).abs() < 0.01);
    let f = TaskFacts::compute(&search, &family, &t, 0.265, 5.0, Some(Param::Theta)).unwrap();
    assert!(!t.check(&f).solved);
    // Another family, where K varies most.
    let other = Family::from_csv_str(
        "label,K,tau,theta\na,1,0.30,0.10\nb,3,0.31,0.11\n",
        "other.csv",
    )
    .unwrap();
    let s2 = DesignSearch::new(&other.uncertain_plant()).unwrap();
    let f = TaskFacts::compute(&s2, &other, &t, 0.5, 5.0, Some(Param::K)).unwrap();
    assert!(t.check(&f).solved, "{:?}", t.check(&f));
}

#[test]
fn a_lambda_task_on_a_family_where_no_lambda_passes_says_so() {
    // A gain spread that no lambda survives (l(0) = 10/4 - 1 >= 1: K0 = 4, K+ = 10).
    let family = Family::from_csv_str(
        "label,K,tau,theta\na,1,0.3,0.1\nb,1,0.3,0.1\nc,10,0.3,0.1\n",
        "f.csv",
    )
    .unwrap();
    let search = DesignSearch::new(&family.uncertain_plant()).unwrap();
    assert!(search.lambda_min(RobustnessTest::Disk).lambda_s().is_none());
    let t = task(paper(), "design-disk");
    let f = TaskFacts::compute(&search, &family, &t, 1.0, 5.0, None).unwrap();
    let o = t.check(&f);
    assert!(
        !o.solved && o.feedback.contains("no lambda passes"),
        "{o:?}"
    );
}

/// The facts of a free controller as the app takes them: the controller analysis' verdicts
/// and peaks, both lambda_min of the family.
fn facts_of(
    search: &DesignSearch,
    family: &Family,
    c: &robust_servo_core::model::Controller,
) -> TaskFacts {
    let a = robust_servo_core::analysis::analyse_controller(search.plant(), c).unwrap();
    let v = robust_servo_core::analysis::Verdicts {
        nominal_stable: a.verdicts.nominal_stable,
        disk: a.verdicts.disk,
        cdt: a.verdicts.cdt,
    };
    TaskFacts::from_results(
        family,
        0.265,
        5.0,
        search.lambda_min(RobustnessTest::Disk).lambda_s(),
        search.lambda_min(RobustnessTest::Cdt).lambda_s(),
        &v,
        &a.peaks,
        None,
        None,
        c.kp(),
    )
}

#[test]
fn the_robust_kp_task_needs_a_robust_pd_off_the_imc_line_beyond_its_limit() {
    use crate::common::closed_loop_unstable;
    use robust_servo_core::model::Controller;
    let family = Family::table2();
    let plant = family.uncertain_plant();
    let search = DesignSearch::new(&plant).unwrap();
    let t = task(paper(), "why-td-tau0");
    let TaskKind::RobustKp { ratio } = t.kind else {
        panic!("{t:?}");
    };
    let lambda_min = search.lambda_min(RobustnessTest::Cdt).lambda_s().unwrap();
    let limit = 1.0 / (lambda_min * plant.nominal().k());
    // The paper: lambda_min (CDT) = 0.196 s, so the line's largest robust Kc is about 1.96.
    assert!(
        (limit - 1.0 / (0.196 * plant.nominal().k())).abs() < 0.01 * limit,
        "{limit}"
    );
    // On the IMC-PD line no lambda solves it: robust ones have Kc <= limit, the others fail.
    for lambda in [0.15, 0.19, lambda_min * 1.001, 0.265, 0.6] {
        let f = TaskFacts::compute(&search, &family, &t, lambda, 5.0, None).unwrap();
        let o = t.check(&f);
        assert!(!o.solved, "lambda {lambda}: {o:?}");
    }
    // Off the line: members of the box sampled on a grid, their closed-loop poles by the
    // independent oracle, decide which PDs are robust.
    let grid = crate::common::box_grid(&plant.param_box(), 3);
    let robust_by_poles = |c: &Controller| grid.iter().all(|q| !closed_loop_unstable(c, q));
    // Kd / Kp = 0.07 s, a third of tau0: robust well past the line's Kc (the region reaches
    // about Kp = 3.6 there, against 1.3 x 1.2 x 1.96 = 3.06 here).
    let good = Controller::pd(1.3 * ratio * limit, 0.07 * 1.3 * ratio * limit, 0.0).unwrap();
    assert!(robust_by_poles(&good), "{good:?}");
    let o = t.check(&facts_of(&search, &family, &good));
    assert!(o.solved && o.feedback.contains("Td = tau0"), "{o:?}");
    // The same Kp on the line's direction (Kd = tau0 Kp) is not robust: a member goes unstable.
    let on_line = Controller::pd(good.kp(), plant.nominal().tau() * good.kp(), 0.0).unwrap();
    assert!(!robust_by_poles(&on_line), "{on_line:?}");
    let o = t.check(&facts_of(&search, &family, &on_line));
    assert!(!o.solved && o.feedback.contains("not robust"), "{o:?}");
    // Robust but below the target Kp.
    let small = Controller::pd(0.9 * limit, 0.07 * 0.9 * limit, 0.0).unwrap();
    let o = t.check(&facts_of(&search, &family, &small));
    assert!(
        !o.solved && o.feedback.contains("find a Kd off the line"),
        "{o:?}"
    );
}

#[test]
fn cli_lessons_lists_the_steps() {
    let (code, out, err) = run_cli(&["lessons", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["id"], "paper");
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), paper().steps.len());
    assert_eq!(steps[0]["number"], 1);
    assert_eq!(steps[0]["id"], "rig");
    assert_eq!(steps[6]["state"]["lambda_s"], 0.6);
    assert_eq!(steps[6]["task"]["kind"], "lambda_limit");
    // A teacher's file; a broken one exits 2 with the file and line.
    let text = one_step(
        r#"{ "lambda_s": 0.3, "omega_rad_s": 2, "view": "steps" }"#,
        "",
    );
    let path = temp_file("lessons", "mine.json", &text);
    let (code, out, _) = run_cli(&["lessons", "--lessons", path.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(out.contains("[s1]") && out.contains("view steps"), "{out}");
    let bad = temp_file("lessons", "bad.json", &text.replace("0.3", "0.3,"));
    let (code, _, err) = run_cli(&["lessons", "--lessons", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.json: line 8"), "{err}");
    let (code, _, err) = run_cli(&["lessons", "--lessons", "/nonexistent/x.json"]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read"), "{err}");
}

#[test]
fn no_lesson_text_panics_the_parser() {
    // Every 7th byte of the built-in lesson deleted, or replaced by a character that matters
    // to JSON (or a multi-byte one): Ok or an error with a line, never a panic.
    // As a teacher's file: the built-in id is reserved, so the copy takes another.
    let text = include_str!("../../assets/lessons/paper.json").replacen(
        "\"id\": \"paper\"",
        "\"id\": \"mine\"",
        1,
    );
    assert!(Lesson::from_json(&text, "m.json").is_ok());
    let bytes = text.as_bytes();
    let mut errors = 0;
    for i in (0..bytes.len()).step_by(7) {
        for replacement in ["", "\"", "}", "é", "1e999", "\n"] {
            let mut mutated = bytes[..i].to_vec();
            mutated.extend_from_slice(replacement.as_bytes());
            mutated.extend_from_slice(&bytes[i + 1..]);
            let Ok(s) = String::from_utf8(mutated) else {
                continue;
            };
            if let Err(e) = Lesson::from_json(&s, "m.json") {
                errors += 1;
                let msg = e.to_string();
                assert!(msg.starts_with("m.json: line "), "{msg}");
            }
        }
    }
    assert!(
        errors > 100,
        "the mutations were refused {errors} times only"
    );
}
