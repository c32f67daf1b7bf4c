//! `base` and `criteria`: the base scenario (a file or an inline object, with `set`
//! overrides) and the checks of single values on it.

use super::error::{SpecError, as_object, check_keys, invalid};
use super::fields::{FieldRef, resolve_field, set_at};
use super::schema;
use crate::scenario::{self, Scenario};
use serde_json::{Map, Value};
use std::path::Path;

pub(super) fn resolve_base(top: &Map<String, Value>, dir: &Path) -> Result<Scenario, SpecError> {
    let mut doc = match top.get("base") {
        None => serde_json::to_value(Scenario::default()).expect("serialises"),
        Some(b) => {
            let bm = as_object(b, "base", "with optional `scenario` and `set`")?;
            check_keys(bm, "base", &schema::names(schema::BASE))?;
            let s = match bm.get("scenario") {
                None => Scenario::default(),
                Some(Value::String(file)) => {
                    let p = dir.join(file);
                    let text =
                        crate::fsio::read_input_file(&p).map_err(|source| SpecError::Read {
                            path: format!("base.scenario (\"{}\")", p.display()),
                            source,
                        })?;
                    let mut s =
                        scenario::from_json_str(&text).map_err(|source| SpecError::Scenario {
                            path: format!("base.scenario (\"{file}\")"),
                            source,
                        })?;
                    s.resolve_paths(p.parent().unwrap_or(dir));
                    s
                }
                Some(Value::Object(_)) => {
                    scenario::from_value(bm["scenario"].clone()).map_err(|source| {
                        SpecError::Scenario {
                            path: "base.scenario".into(),
                            source,
                        }
                    })?
                }
                Some(v) => {
                    return Err(invalid(
                        "base.scenario",
                        v,
                        "a scenario file path (relative to the campaign file) or an inline scenario object",
                    ));
                }
            };
            let mut doc = serde_json::to_value(&s).expect("serialises");
            if let Some(set) = bm.get("set") {
                let sm = as_object(set, "base.set", "of dotted scenario paths to values")?;
                apply_set(&mut doc, sm, "base.set", "")?;
            }
            doc
        }
    };
    if let Some(c) = top.get("criteria") {
        let cm = as_object(c, "criteria", "of scenario criteria")?;
        let keys: Vec<String> = doc["criteria"]
            .as_object()
            .expect("criteria")
            .keys()
            .cloned()
            .collect();
        let allowed: Vec<&str> = keys.iter().map(String::as_str).collect();
        check_keys(cm, "criteria", &allowed)?;
        apply_set(&mut doc, cm, "criteria", "criteria.")?;
    }
    let mut s = scenario::from_value(doc).map_err(|source| SpecError::Scenario {
        path: "base".into(),
        source,
    })?;
    // Inline and `base.set` paths are relative to the campaign file.
    s.resolve_paths(dir);
    Ok(s)
}

/// Applies `{ "a.b": value }` entries to a full scenario document.
pub(super) fn apply_set(
    doc: &mut Value,
    m: &Map<String, Value>,
    at: &str,
    prefix: &str,
) -> Result<(), SpecError> {
    for (k, v) in m {
        let field = format!("{prefix}{k}");
        let here = format!("{at}.\"{k}\"");
        let f = resolve_field(doc, &field, &here)?;
        let mut trial = doc.clone();
        set_at(&mut trial, &f.parts, v.clone());
        if let Err(source) = scenario::from_value(trial.clone()) {
            return Err(SpecError::Scenario { path: here, source });
        }
        *doc = trial;
    }
    Ok(())
}

/// Applies one value to the base and validates the result (for grid values and fixed or
/// choice values), so that a bad value is reported before anything runs.
pub(super) fn check_value_on_base(
    base: &Scenario,
    f: &FieldRef,
    value: &Value,
    at: &str,
) -> Result<(), SpecError> {
    let mut trial = base.clone();
    f.set(&mut trial, value)
        .and_then(|()| trial.validate())
        .map_err(|source| SpecError::Scenario {
            path: at.into(),
            source,
        })
}
