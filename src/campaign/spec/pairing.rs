//! `pairing` and `baseline`: the case axis, the design axes and the baseline design.

use super::error::{SpecError, as_object, get_enum, invalid, quoted, strs};
use super::model::{FitSpec, GridAxis, Pairing, PairingMode};
use super::schema;
use crate::suggest::closest;
use serde_json::{Map, Value};

/// `pairing` and `baseline`: the case axis (the grid axis of the fitted field, or of
/// `initial.rate_deg_s` without a fit), the design axes (every other one) and the
/// baseline design.
pub(super) fn parse_pairing(
    top: &Map<String, Value>,
    grid: &[GridAxis],
    fit: Option<&FitSpec>,
) -> Result<Pairing, SpecError> {
    let mode = get_enum(top, "", "pairing", schema::PAIRINGS)?
        .map_or(PairingMode::Independent, PairingMode::of_name);
    let case_field = fit.map_or(super::fields::RATE_FIELD, |f| f.field.as_str());
    let case_axis = grid.iter().position(|a| a.field.field == case_field);
    let design_axes: Vec<usize> = (0..grid.len()).filter(|k| Some(*k) != case_axis).collect();
    let mut baseline = vec![0; design_axes.len()];
    if mode == PairingMode::Common && design_axes.is_empty() {
        let why = match case_axis {
            Some(k) => format!(
                "the grid's only axis, grid[{k}] ({case_field}), is the case axis: its values are cases, not designs"
            ),
            None => "the campaign has no grid".into(),
        };
        return Err(invalid(
            "pairing",
            "\"common\"",
            format!(
                "a campaign with designs to pair: a grid axis other than the case axis ({case_field}, the fitted field); {why}. \
                 Add an axis of designs, or remove `pairing`"
            ),
        ));
    }
    if let Some(b) = top.get("baseline") {
        if mode != PairingMode::Common {
            return Err(invalid(
                "baseline",
                b,
                "no `baseline` without \"pairing\": \"common\" (it names the design the paired designs are compared with)",
            ));
        }
        let bm = as_object(
            b,
            "baseline",
            "mapping design axis fields to one of their values or labels",
        )?;
        let names: Vec<String> = design_axes
            .iter()
            .map(|k| grid[*k].field.field.clone())
            .collect();
        for (k, v) in bm {
            let kp = format!("baseline.\"{k}\"");
            let Some(j) = names.iter().position(|n| n == k) else {
                let why = if k == case_field && case_axis.is_some() {
                    format!(" ({k} is the case axis: its values are cases, not designs)")
                } else {
                    match closest(k, names.iter()) {
                        Some(s) => format!(" (did you mean \"{s}\"?)"),
                        None => String::new(),
                    }
                };
                return Err(invalid(
                    "baseline",
                    format!("\"{k}\""),
                    format!(
                        "the field of a design axis, one of {}{why}",
                        names
                            .iter()
                            .map(|n| format!("\"{n}\""))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            };
            let a = &grid[design_axes[j]];
            let n = a.values.len();
            let by_label: Vec<usize> = match (&a.labels, v) {
                (Some(l), Value::String(s)) => (0..n).filter(|i| l[*i] == *s).collect(),
                _ => Vec::new(),
            };
            let num_eq = |x: &Value| match (x.as_f64(), v.as_f64()) {
                (Some(p), Some(q)) => p == q,
                _ => x == v,
            };
            let hits = if by_label.is_empty() {
                (0..n)
                    .filter(|i| num_eq(&a.given[*i]) || num_eq(&a.values[*i]))
                    .collect()
            } else {
                by_label
            };
            match hits.as_slice() {
                [i] => baseline[j] = *i,
                [] => {
                    let vals: Vec<String> = a.given.iter().map(Value::to_string).collect();
                    let labels = match &a.labels {
                        Some(l) => format!(" or one of its labels {}", quoted(&strs(l))),
                        None => String::new(),
                    };
                    return Err(invalid(
                        &kp,
                        v,
                        format!(
                            "one of the values of grid[{}] [{}]{labels}",
                            design_axes[j],
                            vals.join(", ")
                        ),
                    ));
                }
                [i, i2, ..] => {
                    return Err(invalid(
                        &kp,
                        v,
                        format!(
                            "one design of grid[{}]: values[{i}] and values[{i2}] both have this value (with different `with` values); {}",
                            design_axes[j],
                            if a.labels.is_some() {
                                "name it by its label"
                            } else {
                                "give the axis `labels` and name the baseline by its label"
                            }
                        ),
                    ));
                }
            }
        }
    }
    Ok(Pairing {
        mode,
        case_axis,
        design_axes,
        baseline,
    })
}
