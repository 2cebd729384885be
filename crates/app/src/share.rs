//! Share links: the part of a [`Session`] a teacher sends (family, lambda, w, view) as the
//! fragment of a URL, e.g.
//!
//! `https://host/robust-servo/#lambda=0.265&w=5&view=nyquist`
//!
//! * `lambda` (s) and `w` (rad/s) are written with Rust's shortest round-trip formatting of an
//!   f64, so decoding gives back exactly the same numbers;
//! * `view` is the view's name in lower case (`overview`, `nyquist`, `curves`, ...);
//! * `family` is present only when the family is not the paper's Table 2: the members as JSON
//!   (the session file's format), in unpadded base64url;
//! * `controller` (`pd`, `pi` or `pid`) with `kp`, and `ki`, `kd`, `tf` where not 0: a free
//!   design point of the controller plane ([`crate::session::FreeController`]); without
//!   `controller` the design is the IMC-PD of `lambda`;
//! * `lesson` and `step` (1-based) open a step of a built-in lesson, e.g.
//!   `#lesson=paper&step=4`: the step's state is the default of every other key, so a link with
//!   only these two sets the step as written, and one with `lambda=` too keeps the student's
//!   lambda. A teacher's lesson file does not travel in a link (send the file).
//!
//! A key left out takes the default session's value (so `#lambda=0.3` is a valid hand-written
//! link). Anything else (an unknown or repeated key, a number that does not parse, is not finite
//! or is out of range, an unknown view, a family that does not decode or validate) is an
//! [`Err`] with a message for the notice the app shows; the caller then falls back to the
//! defaults. Nothing here panics on any input.

use crate::session::{ActiveLesson, Design, FreeController, Session, View};
use base64::Engine as _;
use base64::engine::general_purpose::URL_SAFE_NO_PAD;
use robust_servo_core::lesson::LessonId;
use robust_servo_core::model::{ControllerKind, Family, Member};

/// The longest fragment accepted, bytes (a family of a few hundred members fits).
pub const MAX_FRAGMENT_LEN: usize = 64 * 1024;

/// What a share link carries.
#[derive(Debug, Clone, PartialEq)]
pub struct ShareState {
    pub family: Family,
    pub lambda_s: f64,
    /// The IMC-PD of lambda, or a free design point.
    pub design: Design,
    pub omega_rad_s: f64,
    pub view: View,
    /// A built-in lesson's id and the step (0-based).
    pub lesson: Option<(LessonId, usize)>,
}

impl Default for ShareState {
    fn default() -> Self {
        Self::from_session(&Session::default())
    }
}

impl ShareState {
    /// The shared part of a session.
    pub fn from_session(session: &Session) -> Self {
        Self {
            family: session.family.clone(),
            lambda_s: session.lambda_s,
            design: session.design,
            omega_rad_s: session.omega_rad_s,
            view: session.view,
            lesson: session
                .lesson
                .active
                .as_ref()
                .filter(|a| robust_servo_core::lesson::builtin(&a.lesson_id).is_some())
                .map(|a| (a.lesson_id.clone(), a.step)),
        }
    }

    /// Writes the shared fields into a session, leaving the others (theme, options) alone.
    pub fn apply_to(&self, session: &mut Session) {
        session.family = self.family.clone();
        session.lambda_s = self.lambda_s;
        session.design = self.design;
        session.omega_rad_s = self.omega_rad_s;
        session.view = self.view;
        if let Some((lesson_id, step)) = &self.lesson {
            session.lesson.active = Some(ActiveLesson::open(&session.lesson, lesson_id, *step));
        }
    }

    /// Whether a session already shows this state.
    pub fn matches(&self, session: &Session) -> bool {
        session.family == self.family
            && session.lambda_s == self.lambda_s
            && session.design == self.design
            && session.omega_rad_s == self.omega_rad_s
            && session.view == self.view
            && self.lesson.as_ref().is_none_or(|(id, step)| {
                session
                    .lesson
                    .active
                    .as_ref()
                    .is_some_and(|a| a.lesson_id == *id && a.step == *step)
            })
    }
}

/// The fragment (without `#`) of a share link.
pub fn encode(state: &ShareState) -> String {
    let mut out = String::new();
    if let Some((lesson_id, step)) = &state.lesson {
        out.push_str(&format!("lesson={lesson_id}&step={}&", step + 1));
    }
    out += &format!(
        "lambda={}&w={}&view={}",
        state.lambda_s,
        state.omega_rad_s,
        view_name(state.view)
    );
    if let Design::Free(f) = &state.design {
        let c = f.controller();
        out.push_str(&format!("&controller={}&kp={}", f.kind().name(), c.kp()));
        for (key, value) in [("ki", c.ki()), ("kd", c.kd()), ("tf", c.tf_s())] {
            if value != 0.0 {
                out.push_str(&format!("&{key}={value}"));
            }
        }
    }
    if state.family != Family::table2() {
        // Serialising plain numbers and strings cannot fail; an empty string would be refused
        // by `decode`, never silently read as another family.
        let json = serde_json::to_string(&state.family.members()).unwrap_or_default();
        out.push_str("&family=");
        out.push_str(&base64url_encode(json.as_bytes()));
    }
    out
}

/// Reads a fragment (with or without the leading `#`). `Ok(None)`: the fragment is empty, the
/// URL carries no state.
pub fn decode_fragment(fragment: &str) -> Result<Option<ShareState>, String> {
    let fragment = fragment.strip_prefix('#').unwrap_or(fragment);
    if fragment.trim().is_empty() {
        return Ok(None);
    }
    decode(fragment).map(Some)
}

/// Reads the fragment of a share link (without `#`).
pub fn decode(fragment: &str) -> Result<ShareState, String> {
    if fragment.len() > MAX_FRAGMENT_LEN {
        return Err(format!(
            "the link is too long ({} bytes, at most {MAX_FRAGMENT_LEN})",
            fragment.len()
        ));
    }
    let mut lesson_id: Option<String> = None;
    let mut step_number: Option<usize> = None;
    let mut lambda_s = None;
    let mut omega_rad_s = None;
    let mut view = None;
    let mut family = None;
    let mut controller = None;
    // kp, ki, kd, tf.
    let mut gains: [Option<f64>; 4] = [None; 4];
    for pair in fragment.split('&') {
        if pair.is_empty() {
            continue;
        }
        let (key, value) = pair
            .split_once('=')
            .ok_or_else(|| format!("'{}' is not key=value", clip(pair)))?;
        let repeated = |set: bool| {
            if set {
                Err(format!("'{}' appears twice", clip(key)))
            } else {
                Ok(())
            }
        };
        match key {
            "lambda" => {
                repeated(lambda_s.is_some())?;
                lambda_s = Some(number(key, value)?);
            }
            "w" => {
                repeated(omega_rad_s.is_some())?;
                omega_rad_s = Some(number(key, value)?);
            }
            "view" => {
                repeated(view.is_some())?;
                view = Some(parse_view(value)?);
            }
            "family" => {
                repeated(family.is_some())?;
                family = Some(parse_family(value)?);
            }
            "controller" => {
                repeated(controller.is_some())?;
                controller = Some(parse_controller_kind(value)?);
            }
            "kp" | "ki" | "kd" | "tf" => {
                let i = ["kp", "ki", "kd", "tf"]
                    .iter()
                    .position(|k| *k == key)
                    .unwrap_or(0);
                repeated(gains[i].is_some())?;
                gains[i] = Some(number(key, value)?);
            }
            "lesson" => {
                repeated(lesson_id.is_some())?;
                lesson_id = Some(value.to_string());
            }
            "step" => {
                repeated(step_number.is_some())?;
                step_number = Some(
                    value
                        .parse()
                        .map_err(|_| format!("step = '{}' is not a step number", clip(value)))?,
                );
            }
            _ => return Err(format!("unknown key '{}'", clip(key))),
        }
    }
    // The defaults: the lesson step's state, or the default session's.
    let mut defaults = Session::default();
    let lesson = match (lesson_id, step_number) {
        (None, None) => None,
        (None, Some(_)) => return Err("'step' needs a 'lesson'".into()),
        (Some(id), number) => {
            let lesson = robust_servo_core::lesson::builtin(&id)
                .ok_or_else(|| format!("unknown lesson '{}'", clip(&id)))?;
            let number = number.unwrap_or(1);
            if !(1..=lesson.steps.len()).contains(&number) {
                return Err(format!(
                    "lesson '{id}' has steps 1 to {}, not {number}",
                    lesson.steps.len()
                ));
            }
            let st = &lesson.steps[number - 1].state;
            defaults.family = st.family().map_err(|e| e.to_string())?;
            defaults.lambda_s = st.lambda_s;
            defaults.omega_rad_s = st.omega_rad_s;
            defaults.view = st.view;
            Some((lesson.id.clone(), number - 1))
        }
    };
    let design = match (controller, gains) {
        (None, [None, None, None, None]) => Design::ImcPd,
        (None, _) => return Err("'kp', 'ki', 'kd' and 'tf' need a 'controller'".into()),
        (Some(_), [None, ..]) => return Err("'controller' needs a 'kp'".into()),
        (Some(kind), [Some(kp), ki, kd, tf]) => Design::Free(
            FreeController::new(
                kind,
                kp,
                ki.unwrap_or(0.0),
                kd.unwrap_or(0.0),
                tf.unwrap_or(0.0),
            )
            .map_err(|e| crate::session::SessionError::Controller(e).to_string())?,
        ),
    };
    let state = ShareState {
        family: family.unwrap_or(defaults.family),
        lambda_s: lambda_s.unwrap_or(defaults.lambda_s),
        design,
        omega_rad_s: omega_rad_s.unwrap_or(defaults.omega_rad_s),
        view: view.unwrap_or(defaults.view),
        lesson,
    };
    // The same checks as a session file: lambda and w in the sliders' ranges, a valid family.
    let mut session = Session::default();
    state.apply_to(&mut session);
    session.validate().map_err(|e| e.to_string())?;
    Ok(state)
}

/// The name of a view in links (as lesson files name it).
pub fn view_name(view: View) -> String {
    view.name().to_string()
}

fn parse_view(value: &str) -> Result<View, String> {
    View::ALL
        .into_iter()
        .find(|&v| view_name(v).eq_ignore_ascii_case(value))
        .ok_or_else(|| {
            let names: Vec<String> = View::ALL.into_iter().map(view_name).collect();
            format!(
                "unknown view '{}' (one of {})",
                clip(value),
                names.join(", ")
            )
        })
}

fn parse_controller_kind(value: &str) -> Result<ControllerKind, String> {
    [ControllerKind::Pd, ControllerKind::Pi, ControllerKind::Pid]
        .into_iter()
        .find(|k| k.name().eq_ignore_ascii_case(value))
        .ok_or_else(|| format!("unknown controller '{}' (one of pd, pi, pid)", clip(value)))
}

fn number(key: &str, value: &str) -> Result<f64, String> {
    let v: f64 = value
        .parse()
        .map_err(|_| format!("{key} = '{}' is not a number", clip(value)))?;
    if !v.is_finite() {
        return Err(format!("{key} = '{}' is not finite", clip(value)));
    }
    Ok(v)
}

fn parse_family(value: &str) -> Result<Family, String> {
    let bytes = base64url_decode(value).ok_or("the family is not valid base64url")?;
    let members: Vec<Member> =
        serde_json::from_slice(&bytes).map_err(|e| format!("the family does not decode: {e}"))?;
    Family::new(members).map_err(|e| format!("the family is not valid: {e}"))
}

/// At most 40 characters of user input in a message.
fn clip(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

/// Base64url (RFC 4648 section 5) without padding: the `base64` crate's URL_SAFE_NO_PAD.
pub fn base64url_encode(bytes: &[u8]) -> String {
    URL_SAFE_NO_PAD.encode(bytes)
}

/// Decodes unpadded (or padded) base64url; None on any other character, a bad length or
/// non-canonical trailing bits (e.g. "QR" for one byte), so that every accepted text is the
/// encoding of exactly one byte string.
pub fn base64url_decode(text: &str) -> Option<Vec<u8>> {
    URL_SAFE_NO_PAD.decode(text.trim_end_matches('=')).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use robust_servo_core::model::PlantParams;

    fn custom_family() -> Family {
        Family::new(vec![
            Member {
                label: "a & b = c #1 é".into(),
                amplitude_rev: Some(0.25),
                params: PlantParams::new(2.1, 0.1234567890123, 0.1).unwrap(),
            },
            Member {
                label: "second".into(),
                amplitude_rev: None,
                params: PlantParams::new(3.0, 0.3, 0.07).unwrap(),
            },
        ])
        .unwrap()
    }

    #[test]
    fn base64url_round_trips_every_length() {
        let data: Vec<u8> = (0..=255u8).collect();
        for n in 0..data.len() {
            let text = base64url_encode(&data[..n]);
            assert!(
                text.bytes()
                    .all(|c| c.is_ascii_alphanumeric() || c == b'-' || c == b'_'),
                "{text}"
            );
            assert_eq!(
                base64url_decode(&text).as_deref(),
                Some(&data[..n]),
                "n = {n}"
            );
        }
    }

    #[test]
    fn base64url_matches_rfc_4648_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg"),
            ("fo", "Zm8"),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg"),
            ("fooba", "Zm9vYmE"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64url_encode(plain.as_bytes()), coded);
            assert_eq!(base64url_decode(coded).unwrap(), plain.as_bytes());
        }
        assert_eq!(base64url_encode(&[0xfb, 0xff]), "-_8");
        assert_eq!(base64url_decode("Zm8=").unwrap(), b"fo");
    }

    #[test]
    fn base64url_refuses_bad_text() {
        for bad in [
            "Z", "Zm9vY", "Zm+v", "Zm/v", "Zm v", "Zh", "Zm9", "é", "Zg\u{0}",
        ] {
            // "Zh" and "Zm9" have non-zero trailing bits.
            assert_eq!(base64url_decode(bad), None, "{bad:?}");
        }
    }

    /// Texts written by the hand-made codec this crate's engine replaced (share links made
    /// before must still decode): a family's JSON, and every byte value once.
    #[test]
    fn base64url_decodes_what_the_previous_codec_wrote() {
        let family_json: &[u8] = br#"[{"label":"a & b = c #1 \u00e9","amplitude_rev":0.25,"K":2.1,"tau":0.1234567890123,"theta":0.1},{"label":"second","K":3.0,"tau":0.3,"theta":0.07}]"#;
        let family_text = "W3sibGFiZWwiOiJhICYgYiA9IGMgIzEgXHUwMGU5IiwiYW1wbGl0dWRlX3JldiI6MC4yNSwiSyI6Mi4xLCJ0YXUiOjAuMTIzNDU2Nzg5MDEyMywidGhldGEiOjAuMX0seyJsYWJlbCI6InNlY29uZCIsIksiOjMuMCwidGF1IjowLjMsInRoZXRhIjowLjA3fV0";
        let all_bytes: Vec<u8> = (0..=255u8).collect();
        let all_text = "AAECAwQFBgcICQoLDA0ODxAREhMUFRYXGBkaGxwdHh8gISIjJCUmJygpKissLS4vMDEyMzQ1Njc4OTo7PD0-P0BBQkNERUZHSElKS0xNTk9QUVJTVFVWV1hZWltcXV5fYGFiY2RlZmdoaWprbG1ub3BxcnN0dXZ3eHl6e3x9fn-AgYKDhIWGh4iJiouMjY6PkJGSk5SVlpeYmZqbnJ2en6ChoqOkpaanqKmqq6ytrq-wsbKztLW2t7i5uru8vb6_wMHCw8TFxsfIycrLzM3Oz9DR0tPU1dbX2Nna29zd3t_g4eLj5OXm5-jp6uvs7e7v8PHy8_T19vf4-fr7_P3-_w";
        for (bytes, text) in [(family_json, family_text), (&all_bytes[..], all_text)] {
            assert_eq!(base64url_decode(text).as_deref(), Some(bytes));
            assert_eq!(base64url_encode(bytes), text);
        }
        // The whole link of that family decodes to it.
        let state = decode(&format!("lambda=0.3&w=2&view=nyquist&family={family_text}")).unwrap();
        assert_eq!(state.family.members().len(), 2);
        assert_eq!(state.family.members()[0].label, "a & b = c #1 é");
        assert_eq!(state.family.members()[0].params.tau(), 0.1234567890123);
    }

    #[test]
    fn default_state_is_a_short_readable_link() {
        let state = ShareState::default();
        let link = encode(&state);
        assert_eq!(link, "lambda=0.265&w=5&view=overview");
        assert_eq!(decode(&link).unwrap(), state);
    }

    #[test]
    fn every_view_and_custom_family_round_trip_exactly() {
        for view in View::ALL {
            let state = ShareState {
                family: custom_family(),
                lambda_s: 0.1 + 0.2, // 0.30000000000000004: not a short decimal
                design: Design::ImcPd,
                omega_rad_s: std::f64::consts::PI,
                view,
                lesson: None,
            };
            let link = encode(&state);
            assert!(link.contains("&family="), "{link}");
            assert!(
                link.bytes()
                    .all(|c| c.is_ascii_alphanumeric() || b"=&._-".contains(&c)),
                "not URL-safe: {link}"
            );
            let back = decode(&link).unwrap();
            assert_eq!(back, state);
            assert_eq!(back.lambda_s.to_bits(), state.lambda_s.to_bits());
        }
    }

    #[test]
    fn apply_to_restores_the_shared_fields_only() {
        let mut session = Session {
            theme: crate::session::ThemeChoice::Dark,
            ..Session::default()
        };
        let state = ShareState {
            family: custom_family(),
            lambda_s: 0.5,
            design: Design::ImcPd,
            omega_rad_s: 12.0,
            view: View::Curves,
            lesson: None,
        };
        assert!(!state.matches(&session));
        state.apply_to(&mut session);
        assert!(state.matches(&session));
        assert_eq!(ShareState::from_session(&session), state);
        assert_eq!(session.theme, crate::session::ThemeChoice::Dark);
    }

    #[test]
    fn a_free_design_point_round_trips_and_bad_ones_are_refused() {
        use robust_servo_core::model::ControllerKind;
        let pid =
            FreeController::new(ControllerKind::Pid, 1.0 / 3.0, 0.25, 0.1 + 0.2, 0.01).unwrap();
        let pd = FreeController::new(ControllerKind::Pd, 1.2, 0.0, 0.4, 0.0).unwrap();
        for free in [pid, pd] {
            let state = ShareState {
                design: Design::Free(free),
                view: View::Plane,
                ..ShareState::default()
            };
            let link = encode(&state);
            assert!(link.contains("&controller="), "{link}");
            let back = decode(&link).unwrap();
            assert_eq!(back, state, "{link}");
        }
        assert_eq!(
            encode(&ShareState {
                design: Design::Free(pd),
                ..ShareState::default()
            }),
            "lambda=0.265&w=5&view=overview&controller=pd&kp=1.2&kd=0.4"
        );
        for (bad, why) in [
            ("controller=pd", "needs a 'kp'"),
            ("kp=1&kd=0.3", "need a 'controller'"),
            ("controller=lead&kp=1", "unknown controller"),
            ("controller=pd&kp=1&kp=2", "twice"),
            ("controller=pd&kp=0", "Kp and Ki are both 0"),
            ("controller=pd&kp=1&ki=2", "no integral term"),
            ("controller=pi&kp=1&kd=2", "no derivative term"),
            ("controller=pid&kp=1&ki=1&kd=1&tf=-1", "Tf = -1"),
            ("controller=pd&kp=1e300", "Kp = 1e300 must be"),
            ("controller=pd&kp=x", "not a number"),
        ] {
            let e = decode(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn a_lesson_link_sets_the_step_and_round_trips() {
        let lesson = robust_servo_core::lesson::builtin("paper").unwrap();
        let state = decode("lesson=paper&step=7").unwrap();
        let step = &lesson.steps[6];
        assert_eq!(state.lesson, Some((LessonId::paper(), 6)));
        assert_eq!(state.lambda_s, step.state.lambda_s);
        assert_eq!(state.omega_rad_s, step.state.omega_rad_s);
        assert_eq!(state.view, step.state.view);
        let link = encode(&state);
        assert!(link.starts_with("lesson=paper&step=7&"), "{link}");
        assert_eq!(decode(&link).unwrap(), state);
        // The student's lambda travels with the step.
        let moved = decode("lesson=paper&step=7&lambda=0.3").unwrap();
        assert_eq!(moved.lambda_s, 0.3);
        // Bad lessons and steps are refused with what is wrong.
        for (bad, why) in [
            ("lesson=nope", "unknown lesson"),
            ("lesson=paper&step=0", "not 0"),
            ("lesson=paper&step=99", "not 99"),
            ("lesson=paper&step=x", "not a step number"),
            ("step=2", "needs a 'lesson'"),
            ("lesson=paper&lesson=paper", "twice"),
        ] {
            let e = decode(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn fragments_with_hash_empty_and_partial() {
        assert_eq!(decode_fragment(""), Ok(None));
        assert_eq!(decode_fragment("#"), Ok(None));
        let s = decode_fragment("#lambda=0.3").unwrap().unwrap();
        assert_eq!(s.lambda_s, 0.3);
        assert_eq!(s.omega_rad_s, Session::default().omega_rad_s);
        assert_eq!(s.family, Family::table2());
        let s = decode_fragment("#view=NYQUIST&w=2.5&").unwrap().unwrap();
        assert_eq!((s.view, s.omega_rad_s), (View::Nyquist, 2.5));
    }

    #[test]
    fn malformed_links_are_errors_not_panics() {
        let good_family = base64url_encode(
            serde_json::to_string(&custom_family().members())
                .unwrap()
                .as_bytes(),
        );
        let long = "x".repeat(MAX_FRAGMENT_LEN + 1);
        let cases: Vec<String> = vec![
            "lambda".into(),
            "lambda=".into(),
            "lambda=abc".into(),
            "lambda=NaN".into(),
            "lambda=inf".into(),
            "lambda=-0.3".into(),
            "lambda=0".into(),
            "lambda=1e308".into(),
            "lambda=1e-9".into(), // below the family's range (1e-6 x its slowest time scale)
            "w=1000".into(),      // above the family's w range
            "w=0.3&w=0.3".into(),
            "view=sideways".into(),
            "view=".into(),
            "colour=red".into(),
            "lambda=0.3;w=2".into(),
            "family=".into(),
            "family=!!!".into(),
            "family=e30".into(), // "{}": not a member list
            format!("family={}", base64url_encode(b"[]")),
            format!(
                "family={}",
                base64url_encode(br#"[{"label":"x","K":-1,"tau":0.1,"theta":0.1}]"#)
            ),
            format!(
                "family={}",
                base64url_encode(br#"[{"label":"x","K":2,"tau":0.1,"theta":1e999}]"#)
            ),
            format!("family={good_family}&family={good_family}"),
            format!("family={}", &good_family[..good_family.len() - 3]),
            "%6Cambda=0.3".into(),
            "lambda=0.3&\u{7f}=\u{0}".into(),
            "é=ü".into(),
            long,
        ];
        for case in &cases {
            let result = decode(case);
            assert!(result.is_err(), "{case:?} decoded to {result:?}");
            let message = result.unwrap_err();
            assert!(!message.is_empty());
            assert!(message.len() < 400, "message too long: {message}");
        }
        assert!(decode(&format!("family={good_family}")).is_ok());
    }

    #[test]
    fn arbitrary_bytes_never_panic() {
        // A cheap deterministic fuzz: every byte string of a pseudo-random stream.
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        let alphabet = b"lambdawviefyo=&0123456789.-_eE+ABCxyz#%";
        for _ in 0..3_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let len = (x % 24) as usize;
            let s: String = (0..len)
                .map(|i| char::from(alphabet[((x >> (i % 8 * 8)) as usize + i) % alphabet.len()]))
                .collect();
            let _ = decode_fragment(&s);
        }
    }
}
