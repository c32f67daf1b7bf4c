//! The command-line front end's library half: building a scenario from a file and
//! command-line overrides. Kept in the library so tests can drive it without a process.

use crate::scenario::{self, MissionMode, Scenario, ScenarioError, setters};
use std::path::Path;

/// Errors of the command line (all are the user's input: exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{path}: {source}")]
    Read {
        path: String,
        source: crate::fsio::InputFileError,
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
    pub mode: Option<MissionMode>,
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

impl SimOverrides {
    /// Writes the flags into `s`, each into its typed field (the `--set` overrides come
    /// after them and win).
    pub fn apply_flags(&self, s: &mut Scenario) {
        if let Some(r) = self.rate_deg_s {
            s.initial.rate_deg_s = r;
        }
        if let Some(a) = self.axis {
            s.initial.axis = a;
        }
        if self.no_noise {
            s.sensors.noise = false;
        }
        if let Some(n) = self.orbits {
            s.simulation.duration_orbits = n;
            s.simulation.duration_s = None;
        }
        if let Some(m) = self.mode {
            s.mission.mode = m;
        }
        if let Some(x) = self.sample_s {
            s.simulation.sample_s = x;
        }
        if let Some(n) = self.seed {
            s.simulation.seed = n;
        }
    }
}

/// The scenario from an optional JSON file plus overrides, validated.
pub fn build_scenario(file: Option<&Path>, o: &SimOverrides) -> Result<Scenario, InputError> {
    let label = file
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "built-in reference scenario".into());
    let err = |source| InputError::Scenario {
        file: label.clone(),
        source,
    };
    let mut s = match file {
        Some(p) => {
            let text = crate::fsio::read_input_file(p).map_err(|source| InputError::Read {
                path: p.display().to_string(),
                source,
            })?;
            let mut s = scenario::from_json_str(&text).map_err(err)?;
            s.resolve_paths(p.parent().unwrap_or(Path::new(".")));
            s
        }
        None => Scenario::default(),
    };
    o.apply_flags(&mut s);
    for set in &o.sets {
        setters::apply_override(&mut s, set).map_err(err)?;
    }
    // A path given with --set is relative to the working directory.
    s.resolve_paths(Path::new("."));
    s.validate().map_err(err)?;
    Ok(s)
}
