//! A scalar distribution object (`dist` and its parameters) of a dispersion, or nested in
//! one (`magnitude`, `moment_scale`).

use super::error::{SpecError, as_object, get_enum, get_f64, invalid, join, req_f64};
use super::schema;
use crate::campaign::dispersion::Scalar;
use crate::scenario::validate::num;
use crate::suggest::closest;
use serde_json::{Map, Value};

/// Parameters of the distribution `kind` (none for an unknown name).
pub(super) fn kind_params(kind: &str) -> Vec<&'static str> {
    schema::dist(kind)
        .map(schema::Dist::param_names)
        .unwrap_or_default()
}

/// A scalar distribution from an object with `dist` and its parameters (`extra` keys
/// are allowed alongside, for the dispersion's own keys).
pub(super) fn parse_scalar(
    m: &Map<String, Value>,
    path: &str,
    kind: &str,
    extra: &[&str],
) -> Result<Scalar, SpecError> {
    let mut allowed: Vec<&str> = extra.to_vec();
    allowed.push("dist");
    allowed.extend(kind_params(kind));
    for k in m.keys() {
        if !allowed.contains(&k.as_str()) {
            let other = schema::DISTS
                .iter()
                .find(|d| d.params.iter().any(|p| p.name == k));
            let hint = match (closest(k, &allowed), other) {
                (Some(s), _) => format!(" (did you mean `{s}`?)"),
                (None, Some(_)) => format!(
                    " (not a parameter of \"{kind}\", which takes: {})",
                    kind_params(kind).join(", ")
                ),
                (None, None) => format!(" (\"{kind}\" takes: {})", kind_params(kind).join(", ")),
            };
            return Err(SpecError::UnknownField {
                path: join(path, k),
                hint,
            });
        }
    }
    let low_high = |what: &str| -> Result<(f64, f64), SpecError> {
        let low = req_f64(m, path, "low", &format!("the lower bound of the {what}"))?;
        let high = req_f64(m, path, "high", &format!("the upper bound of the {what}"))?;
        if high <= low {
            return Err(invalid(
                &join(path, "high"),
                high,
                format!(
                    "a value above low ({}); use \"fixed\" for a constant",
                    num(low)
                ),
            ));
        }
        Ok((low, high))
    };
    let sigma = || -> Result<(f64, f64), SpecError> {
        let mean = req_f64(m, path, "mean", "the mean")?;
        let sigma = req_f64(m, path, "sigma", "the standard deviation")?;
        if sigma <= 0.0 {
            return Err(invalid(
                &join(path, "sigma"),
                sigma,
                "a positive standard deviation; use \"fixed\" for a constant",
            ));
        }
        Ok((mean, sigma))
    };
    Ok(match kind {
        "fixed" => Scalar::Fixed(m.get("value").cloned().ok_or_else(|| SpecError::Missing {
            path: join(path, "value"),
            expected: "the fixed value".into(),
        })?),
        "uniform" => {
            let (low, high) = low_high("uniform interval")?;
            Scalar::Uniform { low, high }
        }
        "log_uniform" => {
            let (low, high) = low_high("log-uniform interval")?;
            if low <= 0.0 {
                return Err(invalid(
                    &join(path, "low"),
                    low,
                    "a positive lower bound (log-uniform)",
                ));
            }
            Scalar::LogUniform { low, high }
        }
        "normal" => {
            let (mean, sigma) = sigma()?;
            Scalar::Normal { mean, sigma }
        }
        "truncated_normal" => {
            let (mean, sigma) = sigma()?;
            let k = get_f64(m, path, "sigmas")?;
            let (lo, hi) = (get_f64(m, path, "low")?, get_f64(m, path, "high")?);
            let (low, high) = match (k, lo, hi) {
                (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                    return Err(invalid(
                        path,
                        "both `sigmas` and `low`/`high`",
                        "the truncation either by `sigmas` or by bounds `low`/`high`",
                    ));
                }
                (Some(k), None, None) => {
                    if k <= 0.0 {
                        return Err(invalid(
                            &join(path, "sigmas"),
                            k,
                            "a positive number of standard deviations",
                        ));
                    }
                    (mean - k * sigma, mean + k * sigma)
                }
                (None, None, None) => {
                    return Err(SpecError::Missing {
                        path: join(path, "sigmas"),
                        expected: "the truncation: `sigmas` (e.g. 3) or bounds `low` and/or `high`"
                            .into(),
                    });
                }
                (None, lo, hi) => (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY)),
            };
            if high <= low {
                return Err(invalid(
                    &join(path, "high"),
                    high,
                    format!("a value above low ({})", num(low)),
                ));
            }
            let mass = crate::campaign::dispersion::norm_cdf((high - mean) / sigma)
                - crate::campaign::dispersion::norm_cdf((low - mean) / sigma);
            if mass < 1e-9 {
                return Err(invalid(
                    path,
                    format!("[{}, {}]", num(low), num(high)),
                    format!(
                        "bounds holding a real part of the normal's probability (this interval holds {mass:.1e})"
                    ),
                ));
            }
            Scalar::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            }
        }
        "choice" => {
            let values = match m.get("values") {
                Some(Value::Array(a)) if !a.is_empty() => a.clone(),
                Some(v) => {
                    return Err(invalid(
                        &join(path, "values"),
                        v,
                        "a non-empty list of values",
                    ));
                }
                None => {
                    return Err(SpecError::Missing {
                        path: join(path, "values"),
                        expected: "the list of values to choose from".into(),
                    });
                }
            };
            let weights = match m.get("weights") {
                None => vec![1.0; values.len()],
                Some(Value::Array(w)) => {
                    if w.len() != values.len() {
                        return Err(invalid(
                            &join(path, "weights"),
                            format!("{} weights", w.len()),
                            format!("one weight per value ({})", values.len()),
                        ));
                    }
                    let mut out = Vec::with_capacity(w.len());
                    for (i, x) in w.iter().enumerate() {
                        match x.as_f64() {
                            Some(x) if x.is_finite() && x >= 0.0 => out.push(x),
                            _ => {
                                return Err(invalid(
                                    &format!("{path}.weights[{i}]"),
                                    x,
                                    "a weight >= 0",
                                ));
                            }
                        }
                    }
                    let sum: f64 = out.iter().sum();
                    if sum <= 0.0 {
                        return Err(invalid(
                            &join(path, "weights"),
                            Value::Array(w.clone()),
                            "weights with a positive sum",
                        ));
                    }
                    // A sum that overflows would make every draw pick the first value.
                    if !sum.is_finite() {
                        return Err(invalid(
                            &join(path, "weights"),
                            Value::Array(w.clone()),
                            "weights with a finite sum (these add up to more than the largest double, 1.8e308); scale them down, e.g. to fractions of 1",
                        ));
                    }
                    out
                }
                Some(v) => return Err(invalid(&join(path, "weights"), v, "a list of weights")),
            };
            Scalar::Choice { values, weights }
        }
        _ => unreachable!("scalar kinds only"),
    })
}

/// A nested scalar distribution object (`magnitude`, `moment_scale`).
pub(super) fn parse_nested_scalar(v: &Value, path: &str) -> Result<Scalar, SpecError> {
    let m = as_object(
        v,
        path,
        "a distribution like {\"dist\": \"uniform\", \"low\": 0.9, \"high\": 1.1}",
    )?;
    let kind = get_enum(m, path, "dist", &schema::scalar_dist_names())?.ok_or_else(|| {
        SpecError::Missing {
            path: join(path, "dist"),
            expected: "a scalar distribution name".into(),
        }
    })?;
    let s = parse_scalar(m, path, kind, &[])?;
    if !s.is_numeric() {
        return Err(invalid(path, v, "a numeric distribution"));
    }
    Ok(s)
}
