//! `adcs-mc rerun`: one run of a finished campaign again, with its full time history, and
//! whether it reproduces its stored row.

use crate::campaign::runner::{self, RunError};
use crate::sim::parquet::TableError;
use crate::sim::record::outcome_json;
use serde_json::{Value, json};
use std::path::Path;

/// Why a rerun gives no history (exit code 1).
#[derive(Debug, thiserror::Error)]
pub enum RerunError {
    /// The run was recorded as `error`: it has no outcome to reproduce.
    #[error("run {run_id} did not run: {reason}")]
    NotRun { run_id: u64, reason: String },
    #[error("writing the time history: {0}")]
    History(#[source] TableError),
}

/// Whether the rerun reproduces the stored row.
#[derive(Debug, Clone, PartialEq)]
pub enum Reproduced {
    /// Bit for bit.
    Identical,
    /// Not: how it differs (exit code 1).
    Differs(String),
    /// No stored row to compare with (a warning).
    Unchecked(String),
}

/// A run of a finished campaign, run again.
pub struct Rerun {
    run_id: u64,
    run: runner::Rerun,
}

impl Rerun {
    /// Runs run `run_id` of the campaign stored in `dir` again.
    pub fn new(dir: &Path, run_id: u64) -> Result<Self, RunError> {
        Ok(Self {
            run_id,
            run: runner::rerun(dir, run_id)?,
        })
    }

    /// The outcome as `rerun` prints it, with its `run_id`.
    pub fn outcome_json(&self) -> Result<Value, RerunError> {
        let Some(o) = &self.run.record.outcome else {
            return Err(RerunError::NotRun {
                run_id: self.run_id,
                reason: self.run.record.reason.clone(),
            });
        };
        let mut j = outcome_json(o);
        j[crate::campaign::tables::col::RUN_ID] = json!(self.run_id);
        Ok(j)
    }

    /// Writes the time history (Parquet, with the run's scenario) to `out`.
    pub fn write_history(&self, out: &Path) -> Result<(), RerunError> {
        let scenario = self
            .run
            .scenario
            .as_ref()
            .expect("a run with an outcome has its scenario");
        let extra: Vec<(String, String)> = self
            .run
            .fmu
            .iter()
            .flat_map(|p| p.pairs())
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        crate::sim::parquet::write_trajectory_with(&self.run.trajectory, scenario, out, &extra)
            .map_err(RerunError::History)?;
        if let Some(c) = &self.run.cycles {
            crate::sim::parquet::write_cycles(c, &crate::sim::parquet::cycles_path(out))
                .map_err(RerunError::History)?;
        }
        Ok(())
    }

    /// Whether the outcome is the stored row's.
    pub fn reproduced(&self) -> Reproduced {
        match &self.run.comparison {
            Ok(None) => Reproduced::Identical,
            Ok(Some(diff)) => Reproduced::Differs(diff.clone()),
            Err(e) => Reproduced::Unchecked(e.clone()),
        }
    }
}
