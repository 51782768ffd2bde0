//! The keys each table of the scene schema accepts, asked of the `Raw*` types themselves: serde's
//! derive hands a struct's field names to `Deserializer::deserialize_struct`, so a deserializer
//! that only records them gives the list without a copy that could drift from the schema.
//! `toml_error` uses it to tell an unknown key from any other error without reading serde's or
//! toml's wording. The same trick with an empty table finds the key a table cannot do without:
//! serde's derive asks the error type for `missing_field(name)`, which records the name.

use serde::de::{self, Deserialize, Visitor};
use std::fmt;

use super::camera_flight::RawCameraPath;
use super::schema::{RawCamera, RawLight, RawObject, RawScene};

/// The keys a table named `path` accepts ("" for the top level, "camera", "camera.path", "light",
/// "object"); `None` for a table the schema does not have.
pub(super) fn keys_of(path: &str) -> Option<&'static [&'static str]> {
    match path {
        "" => Some(fields::<RawScene>()),
        "camera" => Some(fields::<RawCamera>()),
        "camera.path" => Some(fields::<RawCameraPath>()),
        "light" => Some(fields::<RawLight>()),
        "object" => Some(fields::<RawObject>()),
        _ => None,
    }
}

/// The first key a table named `path` (as in [`keys_of`]) requires, if any.
pub(super) fn required_of(path: &str) -> Option<&'static str> {
    match path {
        "" => required::<RawScene>(),
        "camera" => required::<RawCamera>(),
        "camera.path" => required::<RawCameraPath>(),
        "light" => required::<RawLight>(),
        "object" => required::<RawObject>(),
        _ => None,
    }
}

/// The first field `T` cannot be built without: what its derive reports for an empty table.
fn required<T: for<'de> Deserialize<'de>>() -> Option<&'static str> {
    match T::deserialize(EmptyTable) {
        Err(Missing(field)) => field,
        Ok(_) => None,
    }
}

/// A deserializer that offers every struct an empty table.
struct EmptyTable;

/// The field serde's derive found missing (`None`: any other failure).
#[derive(Debug)]
struct Missing(Option<&'static str>);

impl fmt::Display for Missing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("missing field recorded")
    }
}

impl std::error::Error for Missing {}

impl de::Error for Missing {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Missing(None)
    }

    fn missing_field(field: &'static str) -> Self {
        Missing(Some(field))
    }
}

impl<'de> de::MapAccess<'de> for EmptyTable {
    type Error = Missing;

    fn next_key_seed<K: de::DeserializeSeed<'de>>(
        &mut self,
        _: K,
    ) -> Result<Option<K::Value>, Missing> {
        Ok(None)
    }

    fn next_value_seed<V: de::DeserializeSeed<'de>>(&mut self, _: V) -> Result<V::Value, Missing> {
        Err(Missing(None))
    }
}

impl<'de> de::Deserializer<'de> for EmptyTable {
    type Error = Missing;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Missing> {
        visitor.visit_map(EmptyTable)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier
        ignored_any
    }
}

/// The field names serde's derive gives `T` (empty for a type that is not a struct).
fn fields<T: for<'de> Deserialize<'de>>() -> &'static [&'static str] {
    match T::deserialize(FieldNames) {
        Err(Recorded(Some(fields))) => fields,
        _ => &[],
    }
}

/// A deserializer that records the field list of the struct asked of it and refuses everything.
struct FieldNames;

/// Not an error: the carrier of the recorded list.
#[derive(Debug)]
struct Recorded(Option<&'static [&'static str]>);

impl fmt::Display for Recorded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("field names recorded")
    }
}

impl std::error::Error for Recorded {}

impl de::Error for Recorded {
    fn custom<T: fmt::Display>(_: T) -> Self {
        Recorded(None)
    }
}

impl<'de> de::Deserializer<'de> for FieldNames {
    type Error = Recorded;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Recorded> {
        Err(Recorded(None))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Recorded> {
        Err(Recorded(Some(fields)))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_lists_its_keys() {
        assert_eq!(
            keys_of(""),
            Some(&["background", "camera", "light", "object"][..])
        );
        let camera = keys_of("camera").unwrap();
        assert!(
            camera.contains(&"position") && camera.contains(&"path"),
            "{camera:?}"
        );
        assert!(keys_of("camera.path").unwrap().contains(&"keys"));
        assert!(keys_of("light").unwrap().contains(&"color"));
        assert!(keys_of("object").unwrap().contains(&"tessellation"));
        assert_eq!(keys_of("lights"), None);
    }

    #[test]
    fn required_keys_are_the_ones_without_a_default() {
        assert_eq!(required_of(""), None);
        assert_eq!(required_of("camera"), Some("position"));
        assert_eq!(required_of("camera.path"), Some("keys"));
        assert_eq!(required_of("light"), Some("position"));
        assert_eq!(required_of("object"), None);
    }
}
