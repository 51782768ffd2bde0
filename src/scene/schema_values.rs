//! The scene file's values in TOML's words. serde's own `Deserialize` for `f32` expects "f32",
//! for a `Vec` "a sequence", for `[f32; 2]` "an array of length 2", and calls a TOML table "a map"
//! and an array "a sequence". The schema reads its values through [`TomlValue`] instead, whose
//! visitors say "a number", "a string", "an array of 3 numbers", and name what they were given
//! "a table" or "an array": the messages are the file's words from the start, and nothing in
//! `toml_error` rewrites serde's.
//!
//! Used with `#[serde(default, deserialize_with = "optional")]` on an `Option` field (absent:
//! `None`) and `deserialize_with = "required"` on a required one.

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Unexpected, Visitor};
use std::fmt;
use std::marker::PhantomData;

/// A value read with a message in TOML's words.
pub trait TomlValue: Sized {
    /// What the value must be, as the message says it: "a number", "an array of 3 numbers".
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result;
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error>;
}

/// For an optional key: its value read as a [`TomlValue`].
pub fn optional<'de, D: Deserializer<'de>, T: TomlValue>(
    deserializer: D,
) -> Result<Option<T>, D::Error> {
    T::deserialize(deserializer).map(Some)
}

/// For a required key.
pub fn required<'de, D: Deserializer<'de>, T: TomlValue>(deserializer: D) -> Result<T, D::Error> {
    T::deserialize(deserializer)
}

/// A [`TomlValue`] where serde wants a `Deserialize` (an element of an array).
struct InToml<T>(T);

impl<'de, T: TomlValue> Deserialize<'de> for InToml<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        T::deserialize(deserializer).map(InToml)
    }
}

/// The visitor of a [`TomlValue`]: each kind implements the `visit_*` it accepts; every other
/// kind is refused by serde's defaults, except tables and arrays, which serde would call "map"
/// and "sequence" (`refuse_tables_and_arrays!`, below).
struct Expect<T>(PhantomData<T>);

impl<T> Expect<T> {
    fn new() -> Self {
        Expect(PhantomData)
    }
}

/// `visit_map` and `visit_seq` for a visitor that takes neither: the refusal in TOML's words.
macro_rules! refuse_tables_and_arrays {
    () => {
        fn visit_map<A: MapAccess<'de>>(self, _: A) -> Result<Self::Value, A::Error> {
            Err(de::Error::invalid_type(Unexpected::Other("table"), &self))
        }
        fn visit_seq<A: SeqAccess<'de>>(self, _: A) -> Result<Self::Value, A::Error> {
            Err(de::Error::invalid_type(Unexpected::Other("array"), &self))
        }
    };
}

/// A TOML integer or float, as `f64`.
impl<'de> Visitor<'de> for Expect<f64> {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    refuse_tables_and_arrays!();
}

impl<'de> Visitor<'de> for Expect<String> {
    type Value = String;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a string")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<String, E> {
        Ok(v.to_string())
    }
    refuse_tables_and_arrays!();
}

impl<'de> Visitor<'de> for Expect<bool> {
    type Value = bool;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a boolean")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<bool, E> {
        Ok(v)
    }
    refuse_tables_and_arrays!();
}

/// `[a, b, …]`: exactly `N` numbers (a wrong length is counted to the end, so the message says
/// how many there were).
impl<'de, T: Number + TomlValue, const N: usize> Visitor<'de> for Expect<[T; N]> {
    type Value = [T; N];
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "an array of {N} numbers")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
        let mut out = [T::default(); N];
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = seq
                .next_element::<InToml<T>>()?
                .ok_or_else(|| de::Error::invalid_length(i, &self))?
                .0;
        }
        let mut len = N;
        while seq.next_element::<de::IgnoredAny>()?.is_some() {
            len += 1;
        }
        if len != N {
            return Err(de::Error::invalid_length(len, &self));
        }
        Ok(out)
    }
    fn visit_map<A: MapAccess<'de>>(self, _: A) -> Result<[T; N], A::Error> {
        Err(de::Error::invalid_type(Unexpected::Other("table"), &self))
    }
}

/// `[v, …]` of any length, each element a `T`.
impl<'de, T: TomlValue> Visitor<'de> for Expect<Vec<T>> {
    type Value = Vec<T>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array, each element ")?;
        T::expecting(f)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let mut out = Vec::new();
        while let Some(InToml(v)) = seq.next_element::<InToml<T>>()? {
            out.push(v);
        }
        Ok(out)
    }
    fn visit_map<A: MapAccess<'de>>(self, _: A) -> Result<Vec<T>, A::Error> {
        Err(de::Error::invalid_type(Unexpected::Other("table"), &self))
    }
}

/// The numbers a scene file holds: read as TOML's `f64`, then narrowed (as serde's `f32` does).
pub trait Number: Copy + Default {
    fn from_f64(v: f64) -> Self;
}

impl Number for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
}

impl Number for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
}

impl TomlValue for f32 {
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer
            .deserialize_any(Expect::<f64>::new())
            .map(f32::from_f64)
    }
}

impl TomlValue for f64 {
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(Expect::<f64>::new())
    }
}

impl TomlValue for String {
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a string")
    }
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(Expect::<String>::new())
    }
}

impl TomlValue for bool {
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a boolean")
    }
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(Expect::<bool>::new())
    }
}

impl<T: Number + TomlValue, const N: usize> TomlValue for [T; N] {
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "an array of {N} numbers")
    }
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(Expect::<[T; N]>::new())
    }
}

impl<T: TomlValue> TomlValue for Vec<T> {
    fn expecting(f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an array, each element ")?;
        T::expecting(f)
    }
    fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(Expect::<Vec<T>>::new())
    }
}

/// For an array of tables (`[[light]]`, `[[object]]`), absent: empty. The tables are read by
/// their own `Deserialize`; only the array's wording is this module's.
pub fn tables<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Vec<T>, D::Error> {
    struct Tables<T>(PhantomData<T>);
    impl<'de, T: Deserialize<'de>> Visitor<'de> for Tables<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("an array")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let mut out = Vec::new();
            while let Some(table) = seq.next_element()? {
                out.push(table);
            }
            Ok(out)
        }
        fn visit_map<A: MapAccess<'de>>(self, _: A) -> Result<Vec<T>, A::Error> {
            Err(de::Error::invalid_type(Unexpected::Other("table"), &self))
        }
    }
    deserializer.deserialize_any(Tables(PhantomData))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    struct Sample {
        #[serde(default, deserialize_with = "optional")]
        number: Option<f32>,
        #[serde(default, deserialize_with = "optional")]
        text: Option<String>,
        #[serde(default, deserialize_with = "optional")]
        flag: Option<bool>,
        #[serde(default, deserialize_with = "optional")]
        pair: Option<[f32; 2]>,
        #[serde(default, deserialize_with = "optional")]
        list: Option<Vec<[f64; 3]>>,
    }

    fn message(text: &str) -> String {
        toml::from_str::<Sample>(text)
            .expect_err("refused")
            .message()
            .to_string()
    }

    /// Each kind says what it expects and what it got in TOML's words.
    #[test]
    fn refusals_are_in_toml_words() {
        assert_eq!(
            message("number = 'x'"),
            "invalid type: string \"x\", expected a number"
        );
        assert_eq!(
            message("number = [1]"),
            "invalid type: array, expected a number"
        );
        assert_eq!(
            message("text = { a = 1 }"),
            "invalid type: table, expected a string"
        );
        assert_eq!(
            message("flag = 1"),
            "invalid type: integer `1`, expected a boolean"
        );
        assert_eq!(
            message("pair = [1, 2, 3]"),
            "invalid length 3, expected an array of 2 numbers"
        );
        assert_eq!(
            message("pair = [1, true]"),
            "invalid type: boolean `true`, expected a number"
        );
        assert_eq!(
            message("list = 2"),
            "invalid type: integer `2`, expected an array, each element an array of 3 numbers"
        );
    }

    #[test]
    fn values_read_as_serde_would() {
        let s: Sample = toml::from_str(
            "number = 2\ntext = 'a'\nflag = true\npair = [0.5, 1]\nlist = [[1, 2, 3]]",
        )
        .expect("valid");
        assert_eq!(s.number, Some(2.0));
        assert_eq!(s.text.as_deref(), Some("a"));
        assert_eq!(s.flag, Some(true));
        assert_eq!(s.pair, Some([0.5, 1.0]));
        assert_eq!(s.list, Some(vec![[1.0, 2.0, 3.0]]));
        let none: Sample = toml::from_str("").expect("valid");
        assert!(none.number.is_none() && none.list.is_none());
    }
}
