//! The command-line front end's library half: building a scenario from a file and
//! command-line overrides. Kept in the library so tests can drive it without a process.

use crate::scenario::{self, Scenario, ScenarioError};
use serde_json::Value;
use std::path::Path;

/// Errors of the command line (all are the user's input: exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{file}: {source}")]
    Scenario { file: String, source: ScenarioError },
    #[error("{0}")]
    Argument(String),
}

/// Options that map onto scenario fields.
#[derive(Debug, Clone, Default)]
pub struct SimOverrides {
    pub rate_deg_s: Option<f64>,
    pub axis: Option<[f64; 3]>,
    pub no_noise: bool,
    pub orbits: Option<f64>,
    pub mode: Option<String>,
    pub sample_s: Option<f64>,
    pub seed: Option<u64>,
    pub sets: Vec<String>,
}

/// Parses "x,y,z" into three finite numbers.
pub fn parse_axis(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated numbers like 1,1,1, got \"{s}\""
        ));
    }
    let mut out = [0.0; 3];
    for (i, p) in parts.iter().enumerate() {
        out[i] = p
            .parse::<f64>()
            .map_err(|_| format!("\"{p}\" in \"{s}\" is not a number"))?;
        if !out[i].is_finite() {
            return Err(format!("\"{p}\" in \"{s}\" is not a finite number"));
        }
    }
    Ok(out)
}

/// The scenario from an optional JSON file plus overrides, validated.
pub fn build_scenario(file: Option<&Path>, o: &SimOverrides) -> Result<Scenario, InputError> {
    let label = file
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "built-in reference scenario".into());
    let mut v: Value = match file {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| InputError::Read {
                path: p.display().to_string(),
                source,
            })?;
            scenario::parse_json(&text).map_err(|source| InputError::Scenario {
                file: label.clone(),
                source,
            })?
        }
        None => serde_json::to_value(Scenario::default()).expect("default serialises"),
    };
    let mut sets = Vec::new();
    if let Some(r) = o.rate_deg_s {
        sets.push(format!("initial.rate_deg_s={}", json_num(r)));
    }
    if let Some(a) = o.axis {
        sets.push(format!(
            "initial.axis=[{},{},{}]",
            json_num(a[0]),
            json_num(a[1]),
            json_num(a[2])
        ));
    }
    if o.no_noise {
        sets.push("sensors.noise=false".into());
    }
    if let Some(n) = o.orbits {
        sets.push(format!("simulation.duration_orbits={}", json_num(n)));
        sets.push("simulation.duration_s=null".into());
    }
    if let Some(m) = &o.mode {
        sets.push(format!("mission.mode=\"{m}\""));
    }
    if let Some(s) = o.sample_s {
        sets.push(format!("simulation.sample_s={}", json_num(s)));
    }
    if let Some(s) = o.seed {
        sets.push(format!("simulation.seed={s}"));
    }
    sets.extend(o.sets.iter().cloned());
    let err = |source| InputError::Scenario {
        file: label.clone(),
        source,
    };
    scenario::apply_overrides(&mut v, &sets).map_err(err)?;
    let s = scenario::from_value(v).map_err(err)?;
    s.validate().map_err(err)?;
    Ok(s)
}

/// A finite number as JSON; NaN and infinities become strings so that validation names
/// them instead of the JSON parser failing obscurely.
fn json_num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else {
        format!("\"{x}\"")
    }
}
