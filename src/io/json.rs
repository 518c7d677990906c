//! JSON text into serde types with errors that name the field path and
//! say what is wrong in words (for specs, study specs and request bodies).
//! Stricter than serde alone: no `null` where the type has no null, no
//! `1.0` where it wants an integer, no object inside an array unless the
//! path is a list of records.

use crate::cloth::spec::ClothSpec;
use crate::cloth::{Params, SpecError};

/// Parse JSON text into a spec and validate it.
pub fn spec_and_params(text: &str) -> Result<(ClothSpec, Params), SpecError> {
    let spec = parse_spec(text)?;
    let params = Params::from_spec(&spec)?;
    Ok((spec, params))
}

/// Parse JSON text into a [`ClothSpec`]; errors name the field path.
pub fn parse_spec(text: &str) -> Result<ClothSpec, SpecError> {
    parse_json(text, "spec")
}

/// Parse a JSON object into any serde type, with errors that name the
/// field path (`root` for the document itself) and say what is wrong in
/// words. The document must be an object, and no array may hold an object
/// (serde would otherwise read a struct from an array, field by field).
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, root: &str) -> Result<T, SpecError> {
    parse_json_allowing(text, root, &[])
}

/// [`parse_json`], except that the arrays at the dotted paths `object_arrays`
/// (lists of records, such as a study's `vary`) may hold objects.
pub fn parse_json_allowing<T: serde::de::DeserializeOwned>(
    text: &str,
    root: &str,
    object_arrays: &[&str],
) -> Result<T, SpecError> {
    if text.trim().is_empty() {
        return Err(SpecError::one(root, "is empty: expected a JSON object").syntax());
    }
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
        if !value.is_object() {
            return Err(SpecError::one(root, "must be a JSON object"));
        }
        if let Some((path, n)) = object_in_array(&value, String::new(), object_arrays) {
            return Err(SpecError::one(
                if path.is_empty() {
                    root.to_string()
                } else {
                    path
                },
                format!(
                    "is an array with an object at [{n}]: where an object is expected write \
                     one, and arrays hold only numbers or arrays of numbers"
                ),
            ));
        }
        if let Some(path) = null_in(&value, String::new()) {
            return Err(SpecError::one(
                path,
                "must not be null: leave the field out for its default, or give a value",
            ));
        }
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // serde_path_to_error writes `?` for a segment it cannot name.
        let path = e.path().to_string().replace(".?", "");
        let path = if path == "?" { ".".to_string() } else { path };
        let inner = e.inner();
        let at = if inner.line() == 0 {
            "in the message".to_string()
        } else {
            format!("at line {} column {}", inner.line(), inner.column())
        };
        let raw = inner.to_string();
        // serde_json appends the position; we say it our way.
        let what = raw.split(" at line ").next().unwrap_or(&raw).to_string();
        let join = |name: &str| {
            if path == "." || path.is_empty() {
                name.to_string()
            } else {
                format!("{path}.{name}")
            }
        };
        let field = if path == "." || path.is_empty() { root.to_string() } else { path.clone() };
        let named = |prefix: &str| {
            what.strip_prefix(prefix)
                .and_then(|rest| rest.split('`').next())
                .map(str::to_string)
        };
        if let Some(name) = named("missing field `") {
            return SpecError::one(join(&name), format!("is required but missing ({at})"));
        }
        if let Some(name) = named("unknown field `") {
            // The path most often ends at the unknown field already; inside
            // an internally tagged enum (a control's `op`) it stops at the
            // enum, and the field is added.
            let last = path.rsplit(['.', ']']).next().unwrap_or_default();
            let name = if path == "." || path.is_empty() {
                name
            } else if last == name {
                field.clone()
            } else {
                join(&name)
            };
            let message = match what.split(", expected ").nth(1) {
                Some(expected) => {
                    format!("is not a field of this spec; expected {expected} ({at})")
                }
                None => format!("is not a field; this object takes no other fields ({at})"),
            };
            return SpecError::one(name, message);
        }
        let syntax = matches!(
            inner.classify(),
            serde_json::error::Category::Eof | serde_json::error::Category::Syntax
        );
        let message = match inner.classify() {
            serde_json::error::Category::Eof => {
                format!("the JSON ends too early ({at})")
            }
            serde_json::error::Category::Syntax if what == "number out of range" => {
                format!("the number is out of range of a 64-bit float; values must be finite ({at})")
            }
            serde_json::error::Category::Syntax if what == "expected value" && field != root => {
                format!("expected a JSON value; JSON has no NaN or Infinity, numbers must be finite ({at})")
            }
            serde_json::error::Category::Syntax => {
                format!("is not valid JSON: {what} ({at})")
            }
            _ if what.starts_with("invalid type: floating point")
                && what.split(", expected ").nth(1).is_some_and(is_integer_type) =>
            {
                let got = what.split('`').nth(1).unwrap_or("a fraction");
                format!(
                    "must be an integer, written without a fraction or an exponent (1, not \
                     1.0 or 1e0); got {got} ({at})"
                )
            }
            _ => format!("{what} ({at})"),
        };
        let e = SpecError::one(field, message);
        if syntax { e.syntax() } else { e }
    })?;
    de.end().map_err(|e| {
        SpecError::one(
            root,
            format!(
                "unexpected text after the JSON object at line {} column {}",
                e.line(),
                e.column()
            ),
        )
        .syntax()
    })?;
    Ok(value)
}

/// Whether serde's name of an expected type is an integer type (`u32`,
/// `i64`, ...).
fn is_integer_type(t: &str) -> bool {
    let t = t.trim();
    let digits = t.strip_prefix('u').or_else(|| t.strip_prefix('i'));
    matches!(t, "usize" | "isize")
        || digits.is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// Lists of records a cloth spec holds, wherever the spec sits in a
/// document (`obstacles`, `spec.obstacles`, `base.obstacles`, ...).
const SPEC_RECORD_LISTS: [&str; 1] = ["obstacles"];

/// Whether the array at `path` is one of [`SPEC_RECORD_LISTS`].
fn is_record_list(path: &str) -> bool {
    let last = path.rsplit('.').next().unwrap_or(path);
    SPEC_RECORD_LISTS.contains(&last)
}

/// Fields that may be `null` (`null` meaning none): a WebSocket control
/// message's `id`. No field of a spec or a REST body is nullable.
const NULLABLE: [&str; 1] = ["id"];

/// The path of the first `null` that is not at one of [`NULLABLE`].
fn null_in(v: &serde_json::Value, path: String) -> Option<String> {
    match v {
        serde_json::Value::Null if !NULLABLE.contains(&path.as_str()) => Some(path),
        serde_json::Value::Object(m) => m.iter().find_map(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            null_in(x, p)
        }),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(n, x)| null_in(x, format!("{path}[{n}]"))),
        _ => None,
    }
}

/// The first array that holds an object: its path and the object's index.
fn object_in_array(
    v: &serde_json::Value,
    path: String,
    allowed: &[&str],
) -> Option<(String, usize)> {
    match v {
        serde_json::Value::Object(m) => m.iter().find_map(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            object_in_array(x, p, allowed)
        }),
        serde_json::Value::Array(a) => a.iter().enumerate().find_map(|(n, x)| {
            if x.is_object() && !allowed.contains(&path.as_str()) && !is_record_list(&path) {
                Some((path.clone(), n))
            } else {
                object_in_array(x, format!("{path}[{n}]"), allowed)
            }
        }),
        _ => None,
    }
}
