//! `dispersions`: the dispersed fields, each checked against its field's shape, the grid
//! and the base scenario, with the columns it adds to runs.parquet.

use super::base::check_value_on_base;
use super::distribution::{parse_nested_scalar, parse_scalar};
use super::error::{
    SpecError, as_object, check_keys, get_enum, get_f64, get_str, get_u64, invalid, join, quoted,
};
use super::fields::{FieldRef, Shape, component_labels, get_at, resolve_field, vector_columns};
use super::grid::{GridUse, grid_use};
use super::model::{Components, Dispersion, DispersionKind, GridAxis, Op};
use super::schema;
use crate::campaign::dispersion::{InertiaDispersion, PrincipalFrame, Scalar};
use crate::campaign::tables::{ColType, ColumnDef};
use crate::scenario::Scenario;
use serde_json::Value;

pub(super) fn parse_dispersions(
    d: Option<&Value>,
    base: &Value,
    base_scenario: &Scenario,
    grid: &[GridAxis],
) -> Result<Vec<Dispersion>, SpecError> {
    let list = match d {
        None => return Ok(vec![]),
        Some(Value::Array(a)) => a,
        Some(v) => {
            return Err(invalid(
                "dispersions",
                v,
                "a list of dispersions like [{\"field\": ..., \"dist\": ...}]",
            ));
        }
    };
    let mut out: Vec<Dispersion> = Vec::new();
    for (i, item) in list.iter().enumerate() {
        let path = format!("dispersions[{i}]");
        let m = as_object(item, &path, "a dispersion with `field` and `dist`")?;
        let field = get_str(m, &path, "field")?.ok_or_else(|| SpecError::Missing {
            path: join(&path, "field"),
            expected: "the scenario field to disperse, e.g. \"initial.axis\"".into(),
        })?;
        let fpath = join(&path, "field");
        let kinds = schema::dist_names();
        let kind = get_enum(m, &path, "dist", &kinds)?.ok_or_else(|| SpecError::Missing {
            path: join(&path, "dist"),
            expected: format!("the distribution, one of {}", quoted(&kinds)),
        })?;
        let def = schema::dist(kind).expect("a name from the table");
        let f = resolve_field(base, field, &fpath)?;
        if let Some((k, by)) = grid_use(grid, &f.field) {
            let what = match by {
                GridUse::Swept => {
                    format!("a field that is not swept by the grid (grid[{k}] sweeps it)")
                }
                GridUse::With => format!(
                    "a field that is not set by the grid (grid[{k}] sets it per grid point, in `with`)"
                ),
            };
            return Err(invalid(&fpath, format!("\"{field}\""), what));
        }
        if let Some(j) = out.iter().position(|o| o.field.field == f.field) {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!("a field not already dispersed (dispersions[{j}] disperses it)"),
            ));
        }
        let op = get_enum(m, &path, "op", schema::OPS)?.map_or(Op::Set, Op::of_name);
        if !def.takes_op && m.contains_key("op") {
            return Err(invalid(
                &join(&path, "op"),
                &m["op"],
                format!("nothing here: \"{kind}\" always replaces the field"),
            ));
        }
        let components = match get_enum(m, &path, "components", schema::COMPONENTS)? {
            None | Some("each") => Components::Each,
            Some(_) => Components::Same,
        };
        if m.contains_key("components") && !(matches!(f.shape, Shape::Vector(_)) && def.scalar) {
            return Err(invalid(
                &join(&path, "components"),
                &m["components"],
                "nothing here: `components` applies to a scalar distribution on a vector field",
            ));
        }
        let base_value = get_at(base, &f.parts).expect("resolved");
        let shape_err = |what: &str| {
            invalid(
                &fpath,
                format!("\"{field}\""),
                format!("{what} (this field is {})", f.shape.describe()),
            )
        };
        let is_epoch = f.field == "epoch_utc";
        let (kind_v, columns) = match kind {
            "unit_vector" => {
                check_keys(m, &path, &def.dispersion_keys())?;
                if f.shape != Shape::Vector(3) {
                    return Err(shape_err("a 3-vector field for \"unit_vector\""));
                }
                if op == Op::Scale {
                    return Err(invalid(
                        &join(&path, "op"),
                        "\"scale\"",
                        "\"set\" or \"add\" for a unit vector",
                    ));
                }
                let magnitude = m
                    .get("magnitude")
                    .map(|v| parse_nested_scalar(v, &join(&path, "magnitude")))
                    .transpose()?;
                (
                    DispersionKind::UnitVector { magnitude, op },
                    vector_columns(&f, 3),
                )
            }
            "random_rotation" => {
                check_keys(m, &path, &def.dispersion_keys())?;
                if f.shape != Shape::Vector(4) {
                    return Err(shape_err(
                        "a quaternion field (4 numbers, scalar last) for \"random_rotation\"",
                    ));
                }
                (DispersionKind::Rotation, vector_columns(&f, 4))
            }
            "inertia" => {
                check_keys(m, &path, &def.dispersion_keys())?;
                if f.field != "spacecraft.inertia_kg_m2" {
                    return Err(shape_err("spacecraft.inertia_kg_m2 for \"inertia\""));
                }
                let ms = m.get("moment_scale").ok_or_else(|| SpecError::Missing {
                    path: join(&path, "moment_scale"),
                    expected: "the distribution of the factor on each principal moment, e.g. {\"dist\": \"uniform\", \"low\": 0.9, \"high\": 1.1}".into(),
                })?;
                let moment_scale = parse_nested_scalar(ms, &join(&path, "moment_scale"))?;
                let sigma = get_f64(m, &path, "axis_rotation_sigma_deg")?.unwrap_or(0.0);
                if !(0.0..=45.0).contains(&sigma) {
                    return Err(invalid(
                        &join(&path, "axis_rotation_sigma_deg"),
                        sigma,
                        "a small rotation, 0 to 45 deg",
                    ));
                }
                let max_redraws =
                    get_u64(m, &path, "max_redraws", "a non-negative integer")?.unwrap_or(1000);
                if max_redraws > 1_000_000 {
                    return Err(invalid(
                        &join(&path, "max_redraws"),
                        max_redraws,
                        "at most 1000000",
                    ));
                }
                let mat: [[f64; 3]; 3] =
                    serde_json::from_value(base_value.clone()).expect("inertia matrix");
                let frame = PrincipalFrame::of(&mat);
                let labels: Vec<String> = if is_axis_ordered(&frame) {
                    component_labels(3)
                } else {
                    vec!["1".into(), "2".into(), "3".into()]
                };
                let mut cols = Vec::new();
                for c in ["xx", "yy", "zz", "xy", "xz", "yz"] {
                    cols.push(ColumnDef::new(&f.column(Some(c)), ColType::F64));
                }
                for l in &labels {
                    cols.push(ColumnDef::new(
                        &format!("spacecraft_inertia_scale_{l}"),
                        ColType::F64,
                    ));
                }
                cols.push(ColumnDef::new(
                    "spacecraft_inertia_axis_rotation_deg",
                    ColType::F64,
                ));
                cols.push(ColumnDef::new("spacecraft_inertia_redraws", ColType::U32));
                (
                    DispersionKind::Inertia {
                        spec: InertiaDispersion {
                            moment_scale,
                            axis_rotation_sigma_deg: sigma,
                            max_redraws: max_redraws as u32,
                        },
                        frame,
                    },
                    cols,
                )
            }
            _ => {
                let own: Vec<&str> = schema::names(schema::DISPERSION)
                    .into_iter()
                    .filter(|k| *k != "dist")
                    .collect();
                let dist = parse_scalar(m, &path, kind, &own)?;
                if op != Op::Set && !dist.is_numeric() {
                    return Err(invalid(
                        &join(&path, "op"),
                        format!("\"{}\"", op.name()),
                        "\"set\" for non-numeric values",
                    ));
                }
                let whole_vector = matches!(&dist, Scalar::Fixed(v) if v.is_array())
                    || matches!(&dist, Scalar::Choice { values, .. } if values.iter().any(Value::is_array));
                if is_epoch && op == Op::Add {
                    if !dist.is_numeric() {
                        return Err(invalid(
                            &fpath,
                            "\"epoch_utc\"",
                            "a numeric distribution of seconds to add",
                        ));
                    }
                    if let Some(x) =
                        largest_offset(&dist).filter(|x| x.is_finite() && *x > MAX_EPOCH_OFFSET_S)
                    {
                        return Err(invalid(
                            &path,
                            format!("offsets up to {x:e} s"),
                            format!(
                                "epoch offsets within +-{MAX_EPOCH_OFFSET_S:e} s (10 000 years), so that the epoch stays a date"
                            ),
                        ));
                    }
                    check_epoch_offsets_on_base(base, base_scenario, &dist, &path)?;
                    let cols = vec![
                        ColumnDef::new("epoch_utc", ColType::Str),
                        ColumnDef::new("epoch_offset_s", ColType::F64),
                    ];
                    (DispersionKind::EpochOffset { dist }, cols)
                } else if is_epoch && op == Op::Scale {
                    return Err(invalid(
                        &join(&path, "op"),
                        "\"scale\"",
                        "\"set\" (an ISO 8601 date) or \"add\" (seconds) for epoch_utc",
                    ));
                } else if whole_vector {
                    let Shape::Vector(n) = f.shape else {
                        return Err(shape_err("a vector field for vector values"));
                    };
                    check_values(
                        &dist,
                        &path,
                        |v| Shape::Vector(n).admits(v),
                        &Shape::Vector(n).describe(),
                    )?;
                    if m.contains_key("components") {
                        return Err(invalid(
                            &join(&path, "components"),
                            &m["components"],
                            "nothing here: whole-vector values have no per-component draws",
                        ));
                    }
                    if op == Op::Set {
                        check_dist_values_on_base(base_scenario, &f, &dist, &path)?;
                    }
                    (
                        DispersionKind::VectorValue { dist, op },
                        vector_columns(&f, n),
                    )
                } else {
                    match f.shape {
                        Shape::Number | Shape::OptionalNumber => {
                            if !dist.is_numeric() {
                                return Err(invalid(
                                    &path,
                                    item,
                                    format!(
                                        "numeric values for {} ({})",
                                        f.field,
                                        f.shape.describe()
                                    ),
                                ));
                            }
                            if f.shape == Shape::OptionalNumber && op != Op::Set {
                                return Err(invalid(
                                    &join(&path, "op"),
                                    format!("\"{}\"", op.name()),
                                    format!(
                                        "\"set\": {} is null in the base, so there is nothing to add to or scale",
                                        f.field
                                    ),
                                ));
                            }
                        }
                        Shape::Str | Shape::Bool => {
                            if !matches!(dist, Scalar::Fixed(_) | Scalar::Choice { .. }) {
                                return Err(shape_err(
                                    "\"fixed\" or \"choice\" values for a non-numeric field",
                                ));
                            }
                            check_values(&dist, &path, |v| f.shape.admits(v), &f.shape.describe())?;
                        }
                        Shape::Vector(_) => {
                            if !dist.is_numeric() {
                                return Err(invalid(
                                    &path,
                                    item,
                                    "numeric values for a vector field",
                                ));
                            }
                        }
                        Shape::Matrix3 => {
                            return Err(shape_err(
                                "the \"inertia\" dispersion for the inertia matrix",
                            ));
                        }
                    }
                    if op == Op::Set && f.shape.is_scalar() {
                        check_dist_values_on_base(base_scenario, &f, &dist, &path)?;
                    }
                    let cols = match f.shape {
                        Shape::Vector(n) => vector_columns(&f, n),
                        s => vec![ColumnDef::new(&f.column(None), s.col_type())],
                    };
                    (
                        DispersionKind::Scalar {
                            dist,
                            op,
                            components,
                        },
                        cols,
                    )
                }
            }
        };
        out.push(Dispersion {
            field: f,
            kind: kind_v,
            columns,
        });
    }
    Ok(out)
}

/// Largest epoch offset a run may add, s (about 10 000 years: no date beyond it parses).
pub const MAX_EPOCH_OFFSET_S: f64 = 3.2e11;

/// The largest |value| a bounded distribution can draw (None for the normal).
pub(super) fn largest_offset(d: &Scalar) -> Option<f64> {
    match d {
        Scalar::Fixed(v) => v.as_f64().map(f64::abs),
        Scalar::Uniform { low, high }
        | Scalar::LogUniform { low, high }
        | Scalar::TruncatedNormal { low, high, .. } => Some(low.abs().max(high.abs())),
        Scalar::Choice { values, .. } => values
            .iter()
            .filter_map(Value::as_f64)
            .map(f64::abs)
            .reduce(f64::max),
        Scalar::Normal { .. } => None,
    }
}

/// The probability at which the normal's unbounded tails are cut for
/// [`reachable_range`]: below the smallest probability any sampler uses (an open-interval
/// uniform is at least 2^-54, a Latin hypercube stratum divides that by at most 1e9 runs:
/// about 5.6e-26), so no draw lies beyond it (about 11.4 standard deviations).
const TAIL_PROBABILITY: f64 = 1e-30;

/// The smallest and largest value a numeric distribution can draw (None for
/// non-numeric values).
pub(super) fn reachable_range(d: &Scalar) -> Option<(f64, f64)> {
    let k = -crate::campaign::dispersion::norm_inv_cdf(TAIL_PROBABILITY);
    match d {
        Scalar::Fixed(v) => v.as_f64().map(|x| (x, x)),
        Scalar::Uniform { low, high } | Scalar::LogUniform { low, high } => Some((*low, *high)),
        Scalar::Normal { mean, sigma } => Some((mean - k * sigma, mean + k * sigma)),
        Scalar::TruncatedNormal {
            mean,
            sigma,
            low,
            high,
        } => Some((low.max(mean - k * sigma), high.min(mean + k * sigma))),
        Scalar::Choice { values, .. } => {
            let xs: Vec<f64> = values.iter().filter_map(Value::as_f64).collect();
            (!xs.is_empty()).then(|| {
                xs.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                        (a.min(*x), b.max(*x))
                    })
            })
        }
    }
}

/// Both ends of the epochs an `epoch_utc` offset can reach make a valid scenario (the
/// field model's validity above all: a dispersed epoch outside it would make those runs
/// errors).
pub(super) fn check_epoch_offsets_on_base(
    base: &Value,
    base_scenario: &Scenario,
    dist: &Scalar,
    path: &str,
) -> Result<(), SpecError> {
    let Some((lo, hi)) = reachable_range(dist) else {
        return Ok(());
    };
    let Some(epoch) = base["epoch_utc"]
        .as_str()
        .and_then(|e| crate::env::time::Epoch::parse_iso8601(e).ok())
    else {
        return Ok(()); // the base's own validation names a bad epoch
    };
    for x in [lo, hi] {
        if !(x.is_finite() && x.abs() <= MAX_EPOCH_OFFSET_S) {
            return Err(invalid(
                path,
                format!("offsets up to {x:e} s"),
                format!(
                    "epoch offsets within +-{MAX_EPOCH_OFFSET_S:e} s (10 000 years), so that the epoch stays a date"
                ),
            ));
        }
        let date = epoch.plus_seconds(x).to_iso8601();
        let mut trial = base_scenario.clone();
        trial.epoch_utc = date;
        trial.validate().map_err(|source| SpecError::Scenario {
            path: format!(
                "{path} (an offset of {x} s it can draw, from the base epoch {})",
                base["epoch_utc"]
            ),
            source,
        })?;
    }
    Ok(())
}

pub(super) fn is_axis_ordered(frame: &PrincipalFrame) -> bool {
    (0..3).all(|k| frame.axes.column(k).iamax() == k)
}

pub(super) fn check_values(
    dist: &Scalar,
    path: &str,
    ok: impl Fn(&Value) -> bool,
    expected: &str,
) -> Result<(), SpecError> {
    match dist {
        Scalar::Fixed(v) if !ok(v) => Err(invalid(&join(path, "value"), v, expected.to_string())),
        Scalar::Choice { values, .. } => {
            for (i, v) in values.iter().enumerate() {
                if !ok(v) {
                    return Err(invalid(
                        &format!("{path}.values[{i}]"),
                        v,
                        expected.to_string(),
                    ));
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Each fixed or choice value must make a valid scenario on its own.
pub(super) fn check_dist_values_on_base(
    base: &Scenario,
    f: &FieldRef,
    dist: &Scalar,
    path: &str,
) -> Result<(), SpecError> {
    match dist {
        Scalar::Fixed(v) => check_value_on_base(base, f, v, &join(path, "value")),
        Scalar::Choice { values, .. } => {
            for (i, v) in values.iter().enumerate() {
                check_value_on_base(base, f, v, &format!("{path}.values[{i}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}
