//! `fit`: the pass-probability curve over a swept numeric field.

use super::error::{SpecError, as_object, check_keys, get_enum, get_str, invalid};
use super::model::{Dispersion, FitSpec, GridAxis};
use super::schema;
use crate::campaign::tables::ColType;
use crate::suggest::closest;
use serde_json::Value;

/// The pass-probability curve (`fit`): on by default when `initial.rate_deg_s` is a
/// numeric grid axis with two values or more, or a scalar dispersion.
pub(super) fn parse_fit(
    v: Option<&Value>,
    grid: &[GridAxis],
    dispersions: &[Dispersion],
) -> Result<Option<FitSpec>, SpecError> {
    use crate::stats::glm::Link;
    const DEFAULT_FIELD: &str = super::fields::RATE_FIELD;
    // The column of `field` in runs.parquet and its grid axis, if it is swept.
    let swept = |field: &str| -> Option<(String, Option<usize>)> {
        if let Some(k) = grid.iter().position(|a| a.field.field == field) {
            let a = &grid[k];
            return (a.numeric_values().is_some() && a.values.len() >= 2)
                .then(|| (a.column.clone(), Some(k)));
        }
        dispersions
            .iter()
            .find(|d| d.field.field == field)
            .filter(|d| d.columns.len() == 1 && d.columns[0].dtype == ColType::F64)
            .map(|d| (d.columns[0].name.clone(), None))
    };
    let default = || {
        swept(DEFAULT_FIELD).map(|(column, axis)| FitSpec {
            field: DEFAULT_FIELD.into(),
            column,
            axis,
            link: Link::Logit,
            p: vec![0.5, 0.9, 0.99],
        })
    };
    let m = match v {
        None => return Ok(default()),
        Some(Value::Bool(false)) => return Ok(None),
        Some(Value::Bool(true)) => {
            return default().map(Some).ok_or_else(|| {
                invalid(
                    "fit",
                    "true",
                    format!("a campaign that sweeps {DEFAULT_FIELD} (a numeric grid axis of two values or more, or a scalar dispersion); name another field in `fit.field`"),
                )
            });
        }
        Some(other) => as_object(
            other,
            "fit",
            "false, true, or an object with optional `field`, `link` and `p`",
        )?,
    };
    check_keys(m, "fit", &schema::names(schema::FIT))?;
    let field = get_str(m, "fit", "field")?.unwrap_or(DEFAULT_FIELD);
    let (column, axis) = swept(field).ok_or_else(|| {
        let names: Vec<String> = grid
            .iter()
            .map(|a| a.field.field.clone())
            .chain(dispersions.iter().map(|d| d.field.field.clone()))
            .collect();
        let hint = match closest(field, names.iter()) {
            Some(s) if s != field => format!(" (did you mean \"{s}\"?)"),
            _ => String::new(),
        };
        invalid(
            "fit.field",
            format!("\"{field}\""),
            format!("a field the campaign sweeps with numbers: a grid axis of two values or more, or a scalar dispersion{hint}"),
        )
    })?;
    let link = match get_enum(m, "fit", "link", schema::LINKS)? {
        None => Link::Logit,
        Some(l) => Link::parse(l).expect("a name of schema::LINKS"),
    };
    let p = match m.get("p") {
        None => vec![0.5, 0.9, 0.99],
        Some(Value::Array(a)) if !a.is_empty() && a.len() <= 20 => {
            let mut p = Vec::new();
            for (i, x) in a.iter().enumerate() {
                match x.as_f64() {
                    Some(q) if q > 0.0 && q < 1.0 => p.push(q),
                    _ => {
                        return Err(invalid(
                            &format!("fit.p[{i}]"),
                            x,
                            "a pass probability in (0, 1), e.g. 0.99",
                        ));
                    }
                }
            }
            p
        }
        Some(x) => {
            return Err(invalid(
                "fit.p",
                x,
                "a list of 1 to 20 pass probabilities in (0, 1), e.g. [0.5, 0.9, 0.99]",
            ));
        }
    };
    Ok(Some(FitSpec {
        field: field.to_string(),
        column,
        axis,
        link,
        p,
    }))
}
