//! `adcs-mc sim`: one run of a resolved scenario, its outcome as JSON and optionally its
//! time history.

use crate::fsio::{OutPathError, check_output_path};
use crate::scenario::{Scenario, ScenarioError};
use crate::sim::parquet::{
    HISTORY_FORMAT, HISTORY_FORMAT_KEY, TableError, read_kv_metadata, write_trajectory,
};
use crate::sim::record::{Trajectory, outcome_json};
use crate::sim::simulator::{SimError, Simulator};
use serde_json::{Value, json};
use std::path::Path;

/// A run that could not be written (exit code 1).
#[derive(Debug, thiserror::Error)]
pub enum SimCommandError {
    #[error("writing the time history: {0}")]
    History(#[source] TableError),
}

/// Why a time history (`sim --out`, `rerun --out`) is not written where asked, said
/// before the run (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum HistoryTargetError {
    #[error("--out {0}")]
    Path(#[from] OutPathError),
    #[error(
        "--out {path}: {what}; only a file that is not there or a time history written by adcs-mc is replaced (give --force to replace it anyway)"
    )]
    NotAHistory { path: String, what: String },
    #[error(
        "--out {path}: inside the campaign folder {dir} (it holds {marker}), whose files a time history must not replace; write it elsewhere (or give --force)"
    )]
    InCampaign {
        path: String,
        dir: String,
        marker: &'static str,
    },
    #[error("--out {path}: {source}")]
    TooLarge { path: String, source: ScenarioError },
}

/// What marks `dir` as a campaign's folder, if anything: its manifest (one this tool
/// wrote: `"tool": "adcs-mc"`), or the list of finished chunks of a campaign running
/// or interrupted before its manifest.
fn campaign_marker(dir: &Path) -> Option<&'static str> {
    let finished = crate::campaign::tables::chunks_dir(dir).join("finished.json");
    if finished.is_file() {
        return Some("chunks/finished.json");
    }
    let manifest = crate::fsio::read_input_file(&dir.join("manifest.json")).ok()?;
    let v: Value = serde_json::from_str(&manifest).ok()?;
    (v.get("tool").and_then(Value::as_str) == Some("adcs-mc")).then_some("manifest.json")
}

/// Whether the existing regular file `path` is a time history adcs-mc wrote (its
/// Parquet metadata carries the history format): `Err` says what it is instead.
fn is_history(path: &Path) -> Result<(), String> {
    let kv = read_kv_metadata(path).map_err(|_| "exists and is not a Parquet file".to_string())?;
    let format = kv
        .iter()
        .find(|(k, _)| k == HISTORY_FORMAT_KEY)
        .and_then(|(_, v)| v.as_deref());
    match format {
        Some(f) if f.starts_with(HISTORY_FORMAT.trim_end_matches(char::is_numeric)) => Ok(()),
        _ => Err("exists and is a Parquet file but not a time history written by adcs-mc".into()),
    }
}

/// Checks, before the run, that a time history may be written to `out`: a path that can
/// be created, not a directory or other non-file, not an existing file other than a
/// history this tool wrote, and not inside a campaign folder (`rerun DIR 3 --out
/// DIR/runs.parquet` would replace the campaign's table). `force` allows the last two.
pub fn check_history_target(out: &Path, force: bool) -> Result<(), HistoryTargetError> {
    check_output_path(out)?;
    let p = out.display().to_string();
    if let Ok(m) = std::fs::metadata(out) {
        if m.is_dir() {
            return Err(HistoryTargetError::NotAHistory {
                path: p,
                what: "is a directory (--out takes the history's file name)".into(),
            });
        }
        if !m.is_file() {
            return Err(HistoryTargetError::NotAHistory {
                path: p,
                what: "exists and is not a regular file".into(),
            });
        }
        if !force && let Err(what) = is_history(out) {
            return Err(HistoryTargetError::NotAHistory { path: p, what });
        }
    }
    if force {
        return Ok(());
    }
    let existing = out
        .ancestors()
        .skip(1)
        .map(|a| {
            if a.as_os_str().is_empty() {
                Path::new(".")
            } else {
                a
            }
        })
        .find(|a| a.is_dir());
    if let Some(dir) = existing.and_then(|d| d.canonicalize().ok()) {
        for a in dir.ancestors() {
            if let Some(marker) = campaign_marker(a) {
                return Err(HistoryTargetError::InCampaign {
                    path: p,
                    dir: a.display().to_string(),
                    marker,
                });
            }
        }
    }
    Ok(())
}

/// Checks, before the simulator is built (its environment nodes span the whole run),
/// that the time history of `scenario` fits in memory
/// ([`Scenario::check_history_size`]) and may be written to `out`
/// ([`check_history_target`]).
pub fn check_history(
    scenario: &Scenario,
    out: &Path,
    force: bool,
) -> Result<(), HistoryTargetError> {
    scenario
        .check_history_size()
        .map_err(|source| HistoryTargetError::TooLarge {
            path: out.display().to_string(),
            source,
        })?;
    check_history_target(out, force)
}

/// Why a scenario cannot be run (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum SimBuildError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Fmu(#[from] crate::fsw::fmu::FmuError),
}

/// One run of a scenario, built and ready.
pub struct SimRun {
    scenario: Scenario,
    sim: Simulator,
    /// The scenario's FMU (`fsw.implementation = "fmu"`), read and checked.
    fmu: Option<std::sync::Arc<crate::fsw::fmu::Fmu>>,
}

impl SimRun {
    /// Builds the simulator of `scenario` and reads its FMU (an error is the
    /// scenario's: exit code 2).
    pub fn new(scenario: Scenario) -> Result<Self, SimBuildError> {
        let sim = Simulator::new(&scenario)?;
        let fmu = match (&scenario.fsw.implementation, &scenario.fsw.fmu.path) {
            (crate::scenario::FswImplementation::Fmu, Some(p)) => {
                let f = crate::fsw::fmu::Fmu::open(Path::new(p))?;
                f.check_parameters(
                    scenario
                        .fsw
                        .fmu
                        .parameters
                        .iter()
                        .map(|(k, v)| (k.as_str(), Some(*v))),
                )?;
                Some(std::sync::Arc::new(f))
            }
            _ => None,
        };
        Ok(Self { scenario, sim, fmu })
    }

    /// What `validate` and `sim` say about the FMU (matched and ignored variables).
    pub fn fmu_description(&self) -> Vec<String> {
        self.fmu.as_ref().map(|f| f.describe()).unwrap_or_default()
    }

    /// Runs it (the time history written to `history` when given) and returns what
    /// `sim` prints: the outcome, the scenario's name, the detumbling gain and the wall
    /// time.
    pub fn run(&self, history: Option<&Path>) -> Result<Value, SimCommandError> {
        let start = std::time::Instant::now();
        let outcome = match (history, &self.fmu) {
            (Some(path), Some(fmu)) => {
                let mut tr = Trajectory::with_capacity(self.sim.sample_count());
                let (outcome, cycles) =
                    crate::campaign::runner::workers::run_fmu_alone(fmu, &self.sim, Some(&mut tr));
                crate::sim::parquet::write_trajectory_with(
                    &tr,
                    &self.scenario,
                    path,
                    &fmu.provenance
                        .pairs()
                        .into_iter()
                        .map(|(k, v)| (k.to_string(), v))
                        .collect::<Vec<_>>(),
                )
                .map_err(SimCommandError::History)?;
                if let Some(c) = cycles {
                    crate::sim::parquet::write_cycles(&c, &crate::sim::parquet::cycles_path(path))
                        .map_err(SimCommandError::History)?;
                }
                outcome
            }
            (None, Some(fmu)) => {
                crate::campaign::runner::workers::run_fmu_alone(fmu, &self.sim, None).0
            }
            (Some(path), None) => {
                let mut tr = Trajectory::with_capacity(self.sim.sample_count());
                let outcome = self.sim.run(Some(&mut tr));
                write_trajectory(&tr, &self.scenario, path).map_err(SimCommandError::History)?;
                outcome
            }
            (None, None) => self.sim.run(None),
        };
        let mut j = outcome_json(&outcome);
        j["scenario"] = Value::String(self.scenario.name.clone());
        j["detumble_gain_Nms"] = json!(self.sim.fsw.detumble_gain);
        j["wall_time_s"] = json!(start.elapsed().as_secs_f64());
        Ok(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_run_says_its_scenario_and_outcome() {
        let mut s = Scenario::default();
        s.simulation.duration_orbits = 0.01;
        let j = SimRun::new(s).unwrap().run(None).unwrap();
        assert_eq!(j["scenario"], Scenario::default().name.as_str());
        assert!(j["wall_time_s"].as_f64().unwrap() >= 0.0);
        assert!(j["detumble_gain_Nms"].as_f64().unwrap() > 0.0);
        assert!(j.get("passed").is_some(), "{j}");
    }
}
