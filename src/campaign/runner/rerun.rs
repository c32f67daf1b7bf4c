//! `adcs-mc rerun`: one run rebuilt from a results directory, with its time history,
//! compared bit for bit with its stored row.

use super::chunks::read_finished;
use super::error::RunError;
use super::manifest::load_from_dir;
use super::plan::Plan;
use crate::campaign::summary;
use crate::campaign::tables::{self, RunRecord};
use crate::fsw::fmu::instance::CycleTrace;
use crate::scenario::Scenario;
use crate::sim::parquet::read_frame;
use crate::sim::record::Trajectory;
use crate::sim::simulator::Simulator;
use std::path::Path;

#[derive(Debug)]
pub struct Rerun {
    pub record: RunRecord,
    pub trajectory: Trajectory,
    /// An FMU run's every cycle (its inputs set and outputs read), and the FMU's
    /// provenance.
    pub cycles: Option<CycleTrace>,
    pub fmu: Option<crate::fsw::fmu::Provenance>,
    /// The run's resolved scenario (None if it could not be built).
    pub scenario: Option<Scenario>,
    /// None: bit-identical to the stored row; Some(difference) otherwise. Err if no
    /// stored row was found.
    pub comparison: Result<Option<String>, String>,
}

/// Rebuilds run `run_id` of the campaign stored in `dir`, runs it with its full time
/// history, and compares its row with the stored one bit for bit.
pub fn rerun(dir: &Path, run_id: u64) -> Result<Rerun, RunError> {
    let (c, _, _) = load_from_dir(dir)?;
    if run_id >= c.total_runs() {
        return Err(RunError::Input(format!(
            "run {run_id}: the campaign has runs 0 to {}",
            c.total_runs() - 1
        )));
    }
    let fmu = crate::campaign::fmu::open(&c).map_err(|e| RunError::Input(e.to_string()))?;
    let stored_fmu = super::manifest::Manifest::read(dir)?.fmu.map(|f| f.sha256);
    let now_fmu = fmu.as_ref().map(|f| f.provenance.sha256.clone());
    if stored_fmu != now_fmu {
        return Err(RunError::Input(format!(
            "{}: rerun refused: the campaign ran the FMU with SHA-256 {}, and {} is {}; rerun with the FMU the campaign ran",
            dir.display(),
            stored_fmu.as_deref().unwrap_or("none"),
            c.base_scenario
                .fsw
                .fmu
                .path
                .as_deref()
                .unwrap_or("fsw.fmu.path"),
            now_fmu
                .as_deref()
                .map_or("not used now".to_string(), |s| format!("SHA-256 {s} now"))
        )));
    }
    let mut plan = Plan::new(c);
    plan.workers = fmu.map(|f| {
        std::sync::Arc::new(super::workers::WorkerPool::for_this_binary(
            std::sync::Arc::new(f),
        ))
    });
    let mut tr = Trajectory::default();
    let scenario = plan.build_run(run_id).scenario.ok();
    if let Some(s) = &scenario {
        s.check_history_size()
            .map_err(|e| RunError::Input(format!("run {run_id}'s time history: {e}")))?;
    }
    if let Some(s) = &scenario
        && let Ok(sim) = Simulator::new(s)
    {
        tr = Trajectory::with_capacity(sim.sample_count());
    }
    let (record, cycles) = plan.execute_recorded(run_id, Some(&mut tr));
    let fresh = tables::frame(&plan.columns, &[record.cells()]).map_err(summary::table_err(dir))?;
    let comparison = stored_row(dir, run_id).and_then(|row| match row {
        Some(row) => Ok(tables::frames_identical(&row, &fresh).err()),
        None => Err(format!(
            "run {run_id} is not in {} (not run yet?)",
            dir.display()
        )),
    });
    Ok(Rerun {
        record,
        cycles,
        fmu: plan.workers.as_ref().map(|w| w.fmu.provenance.clone()),
        trajectory: tr,
        scenario,
        comparison,
    })
}

pub(super) fn stored_row(
    dir: &Path,
    run_id: u64,
) -> Result<Option<polars::prelude::DataFrame>, String> {
    // A damaged list: the row is looked up in runs.parquet.
    let chunk = read_finished(dir).ok().and_then(|d| d.containing(run_id));
    let df = if let Some(ch) = chunk {
        let p = tables::chunk_path(dir, &ch);
        read_frame(&p).map_err(|e| e.to_string())?
    } else {
        let rp = dir.join("runs.parquet");
        if !rp.exists() {
            return Ok(None);
        }
        read_frame(&rp).map_err(|e| e.to_string())?
    };
    let ids = tables::u64_column(&df, tables::col::RUN_ID).map_err(|e| e.to_string())?;
    Ok(ids
        .iter()
        .position(|i| *i == run_id)
        .map(|k| df.slice(k as i64, 1)))
}
