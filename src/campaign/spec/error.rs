//! The campaign reader's error and the accessors of the raw JSON that make its messages:
//! each names the JSON path, the value found and what was expected.

use crate::scenario::{self, ScenarioError};
use crate::suggest::closest;
use serde_json::{Map, Value};

/// An error in a campaign file. Paths are JSON paths into the campaign file
/// (`dispersions[2].sigma`); scenario fields are named as dotted paths.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("{path}: {source}")]
    Read {
        path: String,
        source: crate::fsio::InputFileError,
    },
    #[error("{message}")]
    Json { message: String },
    #[error("{path}: unknown field{hint}")]
    UnknownField { path: String, hint: String },
    #[error("{path}: missing ({expected})")]
    Missing { path: String, expected: String },
    #[error("{path} = {value}: expected {expected}")]
    Invalid {
        path: String,
        value: String,
        expected: String,
    },
    #[error("{path} = \"{field}\": unknown scenario field{hint}")]
    UnknownScenarioField {
        path: String,
        field: String,
        hint: String,
    },
    #[error("{path}: {source}")]
    Scenario { path: String, source: ScenarioError },
    #[error("{path}: {}", scenario::DUPLICATE_KEY)]
    DuplicateKey { path: String },
}

pub(super) fn invalid(
    path: &str,
    value: impl std::fmt::Display,
    expected: impl Into<String>,
) -> SpecError {
    SpecError::Invalid {
        path: path.to_string(),
        value: scenario::shown(value.to_string()),
        expected: expected.into(),
    }
}

/// Checks that `m` has only `allowed` keys.
pub(super) fn check_keys(
    m: &Map<String, Value>,
    path: &str,
    allowed: &[&str],
) -> Result<(), SpecError> {
    for k in m.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(SpecError::UnknownField {
                path: join(path, k),
                hint: crate::suggest::key_hint(k, allowed),
            });
        }
    }
    Ok(())
}

pub(super) fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

pub(super) fn as_object<'a>(
    v: &'a Value,
    path: &str,
    what: &str,
) -> Result<&'a Map<String, Value>, SpecError> {
    v.as_object()
        .ok_or_else(|| invalid(path, v, format!("an object ({what})")))
}

pub(super) fn get_f64(
    m: &Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<Option<f64>, SpecError> {
    match m.get(key) {
        None => Ok(None),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(invalid(&join(path, key), v, "a finite number")),
        },
    }
}

pub(super) fn req_f64(
    m: &Map<String, Value>,
    path: &str,
    key: &str,
    what: &str,
) -> Result<f64, SpecError> {
    get_f64(m, path, key)?.ok_or_else(|| SpecError::Missing {
        path: join(path, key),
        expected: what.into(),
    })
}

pub(super) fn get_str<'a>(
    m: &'a Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<Option<&'a str>, SpecError> {
    match m.get(key) {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(invalid(&join(path, key), v, "a string")),
    }
}

pub(super) fn get_u64(
    m: &Map<String, Value>,
    path: &str,
    key: &str,
    what: &str,
) -> Result<Option<u64>, SpecError> {
    match m.get(key) {
        None => Ok(None),
        Some(v) => v
            .as_u64()
            .map(Some)
            .ok_or_else(|| invalid(&join(path, key), v, what.to_string())),
    }
}

/// A choice among named options, with a suggestion for misspellings.
pub(super) fn get_enum<'a>(
    m: &Map<String, Value>,
    path: &str,
    key: &str,
    options: &[&'a str],
) -> Result<Option<&'a str>, SpecError> {
    let Some(s) = get_str(m, path, key)? else {
        return Ok(None);
    };
    match options.iter().find(|o| **o == s) {
        Some(o) => Ok(Some(o)),
        None => {
            let sugg = closest(s, options)
                .map(|c| format!(" (did you mean \"{c}\"?)"))
                .unwrap_or_default();
            Err(invalid(
                &join(path, key),
                format!("\"{s}\""),
                format!("one of {}{sugg}", quoted(options)),
            ))
        }
    }
}

/// The strings of `v` as `&str`s (for [`quoted`]).
pub(super) fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

pub(super) fn quoted(options: &[&str]) -> String {
    options
        .iter()
        .map(|o| format!("\"{o}\""))
        .collect::<Vec<_>>()
        .join(", ")
}
