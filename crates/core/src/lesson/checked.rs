//! Reading a lesson's value so that its refusal carries the parser's position.
//!
//! A value is read in two stages: first its raw form (what the JSON schema allows), then a
//! check that refuses what a lesson may not hold, with a message that names the field. The
//! check runs inside serde_json's visit of the value, so serde_json gives its error the
//! position of the value's last character: a string's closing quote, an object's `}`.
//! `#[serde(try_from)]` would check after the visit, where serde_json gives the position of
//! whatever follows the value (the next line, when the value ends its object).
//!
//! Assumes a self-describing deserializer that tracks positions (serde_json); another one
//! still reads and checks the value, without a position.

use serde::Deserializer;
use serde::de::value::MapAccessDeserializer;
use serde::de::{self, DeserializeOwned, IntoDeserializer, Visitor};
use std::fmt;
use std::marker::PhantomData;

/// The JSON shape of a value read by [`read_checked`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Shape {
    Str,
    Map,
}

/// Reads `Raw`, a string or an object (`shape`), and returns `check`'s value or its refusal
/// at the position of the value's end (see the module docs). `expecting` is serde's "invalid
/// type" wording ("a task (an object)").
pub(super) fn read_checked<'de, D, Raw, T, F>(
    d: D,
    shape: Shape,
    expecting: &'static str,
    check: F,
) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    Raw: DeserializeOwned,
    F: FnOnce(Raw) -> Result<T, String>,
{
    struct CheckedVisitor<Raw, F> {
        expecting: &'static str,
        check: F,
        raw: PhantomData<Raw>,
    }
    impl<'de, Raw, T, F> Visitor<'de> for CheckedVisitor<Raw, F>
    where
        Raw: DeserializeOwned,
        F: FnOnce(Raw) -> Result<T, String>,
    {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str(self.expecting)
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<T, E> {
            let raw = Raw::deserialize(v.into_deserializer())?;
            (self.check)(raw).map_err(E::custom)
        }
        fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            let raw = Raw::deserialize(MapAccessDeserializer::new(map))?;
            (self.check)(raw).map_err(de::Error::custom)
        }
    }
    let visitor = CheckedVisitor {
        expecting,
        check,
        raw: PhantomData,
    };
    match shape {
        Shape::Str => d.deserialize_str(visitor),
        Shape::Map => d.deserialize_map(visitor),
    }
}
