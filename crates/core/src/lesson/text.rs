//! The strings of a lesson, each built only valid: ids (1 to 40 of a-z, 0-9, '_' or '-'; a
//! teacher's lesson id not one of [`RESERVED_LESSON_IDS`]) and texts within their stated
//! limits (the `MAX_*_CHARS` of the lesson module, README.md "Lessons in the app"), not
//! blank. One generic type, [`Text`], with a rule per field ([`rules`]) that names the field
//! in its errors.

use super::checked::{Shape, read_checked};
use super::{
    MAX_EQUATION_CHARS, MAX_PROMPT_CHARS, MAX_SECTION_CHARS, MAX_TEXT_CHARS, MAX_TITLE_CHARS,
    RESERVED_LESSON_IDS,
};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

/// What one string field of a lesson allows: the field's name in errors and the check.
pub trait TextRule {
    /// The field, as errors name it ("step title").
    const FIELD: &'static str;
    /// Why `value` is refused; None when it is fine.
    fn refuse(value: &str) -> Option<String>;
}

/// A string of a lesson that its rule `R` allows; built only valid ([`Text::new`], and serde
/// through the same check).
pub struct Text<R> {
    text: String,
    rule: PhantomData<R>,
}

/// The rules of a lesson's strings (see [`Text`]).
pub mod rules {
    use super::*;

    /// A lesson's id: 1 to 40 of a-z, 0-9, '_' or '-' (a built-in lesson's included).
    pub enum LessonId {}
    /// A teacher's lesson id as a file gives it: a lesson id that is not reserved
    /// ([`RESERVED_LESSON_IDS`]).
    pub enum TeacherLessonId {}
    pub enum StepId {}
    /// At most [`MAX_TITLE_CHARS`].
    pub enum LessonTitle {}
    /// At most [`MAX_TITLE_CHARS`].
    pub enum StepTitle {}
    /// At most [`MAX_SECTION_CHARS`].
    pub enum Section {}
    /// At most [`MAX_TEXT_CHARS`].
    pub enum StepText {}
    /// One line of at most [`MAX_EQUATION_CHARS`].
    pub enum Equation {}
    /// At most [`MAX_PROMPT_CHARS`].
    pub enum Prompt {}

    impl TextRule for TeacherLessonId {
        const FIELD: &'static str = "lesson id";
        fn refuse(value: &str) -> Option<String> {
            LessonId::refuse(value).or_else(|| {
                RESERVED_LESSON_IDS.contains(&value).then(|| {
                    format!(
                        "'{value}' is the id of a built-in lesson (reserved: {}); choose another",
                        RESERVED_LESSON_IDS.join(", ")
                    )
                })
            })
        }
    }
    impl TextRule for LessonId {
        const FIELD: &'static str = "lesson id";
        fn refuse(value: &str) -> Option<String> {
            id_refused(value)
        }
    }
    impl TextRule for StepId {
        const FIELD: &'static str = "step id";
        fn refuse(value: &str) -> Option<String> {
            id_refused(value)
        }
    }
    impl TextRule for LessonTitle {
        const FIELD: &'static str = "lesson title";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_TITLE_CHARS)
        }
    }
    impl TextRule for StepTitle {
        const FIELD: &'static str = "step title";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_TITLE_CHARS)
        }
    }
    impl TextRule for Section {
        const FIELD: &'static str = "step section";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_SECTION_CHARS)
        }
    }
    impl TextRule for StepText {
        const FIELD: &'static str = "step text";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_TEXT_CHARS)
        }
    }
    impl TextRule for Equation {
        const FIELD: &'static str = "step equation";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_EQUATION_CHARS).or_else(|| {
                value
                    .contains('\n')
                    .then(|| "one line, one equation".into())
            })
        }
    }
    impl TextRule for Prompt {
        const FIELD: &'static str = "task prompt";
        fn refuse(value: &str) -> Option<String> {
            text_limit(value, MAX_PROMPT_CHARS)
        }
    }

    /// Why an id is refused: ids are 1 to 40 of a-z, 0-9, '_' or '-'.
    fn id_refused(value: &str) -> Option<String> {
        (!valid_id(value)).then(|| format!("'{value}' must be 1 to 40 of a-z, 0-9, '_' or '-'"))
    }
}

/// A lesson's id (the share link's `lesson=`, a session's open lesson), built-in or a
/// teacher's. A teacher's file is read through [`rules::TeacherLessonId`], which also refuses
/// the reserved ids.
pub type LessonId = Text<rules::LessonId>;
pub type StepId = Text<rules::StepId>;
pub type LessonTitle = Text<rules::LessonTitle>;
pub type StepTitle = Text<rules::StepTitle>;
pub type Section = Text<rules::Section>;
pub type StepText = Text<rules::StepText>;
pub type Equation = Text<rules::Equation>;
pub type Prompt = Text<rules::Prompt>;

/// Why a string is not a [`Text`] of its rule: the field and the reason.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct TextError {
    pub field: &'static str,
    pub reason: String,
}

impl<R: TextRule> Text<R> {
    /// `text`, checked by `R`.
    pub fn new(text: impl Into<String>) -> Result<Self, TextError> {
        let text = text.into();
        match R::refuse(&text) {
            Some(reason) => Err(TextError {
                field: R::FIELD,
                reason,
            }),
            None => Ok(Self {
                text,
                rule: PhantomData,
            }),
        }
    }
}

impl<R> Text<R> {
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

impl Text<rules::TeacherLessonId> {
    /// The teacher's id as a [`LessonId`] (every id that rule allows, this one does).
    pub(super) fn into_lesson_id(self) -> LessonId {
        Text {
            text: self.text,
            rule: PhantomData,
        }
    }
}

impl LessonId {
    /// The built-in lesson of the paper's id ([`super::PAPER_LESSON_ID`]).
    pub fn paper() -> Self {
        Text {
            text: super::PAPER_LESSON_ID.to_string(),
            rule: PhantomData,
        }
    }
}

impl<R> std::ops::Deref for Text<R> {
    type Target = str;
    fn deref(&self) -> &str {
        &self.text
    }
}

impl<R> AsRef<str> for Text<R> {
    fn as_ref(&self) -> &str {
        &self.text
    }
}

impl<R> fmt::Display for Text<R> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl<R> fmt::Debug for Text<R> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        fmt::Debug::fmt(&self.text, f)
    }
}

impl<R> Clone for Text<R> {
    fn clone(&self) -> Self {
        Self {
            text: self.text.clone(),
            rule: PhantomData,
        }
    }
}

impl<R> PartialEq for Text<R> {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

impl<R> Eq for Text<R> {}

impl<R> PartialEq<str> for Text<R> {
    fn eq(&self, other: &str) -> bool {
        self.text == other
    }
}

impl<R> PartialEq<&str> for Text<R> {
    fn eq(&self, other: &&str) -> bool {
        self.text == *other
    }
}

impl<R> PartialEq<Text<R>> for str {
    fn eq(&self, other: &Text<R>) -> bool {
        self == other.text
    }
}

impl<R> PartialEq<Text<R>> for String {
    fn eq(&self, other: &Text<R>) -> bool {
        *self == other.text
    }
}

impl<R> Serialize for Text<R> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

impl<'de, R: TextRule> Deserialize<'de> for Text<R> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        read_checked(d, Shape::Str, "a string", |raw: String| {
            Self::new(raw).map_err(|e| e.to_string())
        })
    }
}

/// Why a required string of a lesson is refused: empty (blank), or longer than `max`
/// characters (the message gives the limit and the actual length); None when it is fine.
fn text_limit(value: &str, max: usize) -> Option<String> {
    if value.trim().is_empty() {
        return Some("is empty".into());
    }
    let chars = value.chars().count();
    (chars > max).then(|| format!("is {chars} characters long; at most {max} are allowed"))
}

/// Lesson and step ids: 1 to 40 of a-z, 0-9, '_' or '-'.
fn valid_id(id: &str) -> bool {
    (1..=40).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_checked() {
        assert!(valid_id("paper"));
        assert!(valid_id("k_n-peak2"));
        assert!(!valid_id(""));
        assert!(!valid_id("Paper"));
        assert!(!valid_id("a b"));
    }

    #[test]
    fn a_lesson_id_is_an_id_and_a_teachers_is_not_reserved() {
        assert_eq!(LessonId::new("paper").unwrap(), LessonId::paper());
        assert_eq!(LessonId::paper(), super::super::PAPER_LESSON_ID);
        assert_eq!(LessonId::new("k_n-2").unwrap().as_str(), "k_n-2");
        for bad in ["", "Paper", "a b", &"x".repeat(41)] {
            let e = LessonId::new(bad).unwrap_err();
            assert_eq!(e.field, "lesson id");
            assert_eq!(
                e.to_string(),
                format!("lesson id: '{bad}' must be 1 to 40 of a-z, 0-9, '_' or '-'")
            );
        }
        let e = Text::<rules::TeacherLessonId>::new("paper").unwrap_err();
        assert_eq!(
            e.to_string(),
            "lesson id: 'paper' is the id of a built-in lesson (reserved: paper); choose another"
        );
        assert!(Text::<rules::TeacherLessonId>::new("mine").is_ok());
    }

    #[test]
    fn a_lesson_id_is_a_plain_json_string_checked_as_it_is_read() {
        let id: LessonId = serde_json::from_str(r#""paper""#).unwrap();
        assert_eq!(serde_json::to_string(&id).unwrap(), r#""paper""#);
        let e = serde_json::from_str::<LessonId>(r#""No!""#).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("lesson id: 'No!' must be 1 to 40"),
            "{e}"
        );
    }
}
