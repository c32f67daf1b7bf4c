//! The tallies of a campaign's runs, read from the runs frames one grid point at a time:
//! what [`super::summary`] (the statistics of each point), [`super::fit`] (the curve) and
//! [`super::compare`] (a paired campaign's designs, case by case) all start from. Below
//! the three, so that none of them imports another for them.

use crate::campaign::spec::Campaign;
use crate::campaign::tables;
use polars::prelude::*;

/// What one run that ran contributes to the comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseOutcome {
    pub replicate: u64,
    pub passed: bool,
    /// deg/s (inf when not finite).
    pub final_rate: f64,
    /// s (inf when never reached).
    pub detumble_time: f64,
}

/// Tallies of one grid point while the runs are read.
#[derive(Debug, Clone, Default)]
pub struct PointAcc {
    pub runs: u64,
    pub passes: u64,
    pub ok: u64,
    pub diverged: u64,
    pub errors: u64,
    pub final_rates: Vec<f64>,
    pub detumble_times: Vec<f64>,
    /// The fitted field's value and pass/fail of each run that ran (status ok or
    /// diverged), when the campaign fits a curve.
    pub fit_runs: Vec<(f64, bool)>,
    /// Each run that ran, by replicate, in a paired campaign (for the comparison).
    pub cases: Vec<CaseOutcome>,
}

/// Accumulates the rows of a runs frame into per-point tallies (with the values of the
/// column `fit_column` for the curve fit, and each run's case when `keep_cases`).
pub fn accumulate(
    df: &DataFrame,
    accs: &mut [PointAcc],
    fit_column: Option<&str>,
    keep_cases: bool,
) -> PolarsResult<()> {
    let g = tables::u64_column(df, tables::col::GRID_POINT)?;
    let status = tables::str_column(df, "status")?;
    let passed = tables::bool_column(df, tables::col::PASSED)?;
    let rate = tables::f64_column(df, "final_rate_deg_s")?;
    let det = tables::f64_column(df, "detumble_time_s")?;
    let fit_x = fit_column.map(|c| tables::f64_column(df, c)).transpose()?;
    let replicate = keep_cases
        .then(|| tables::u64_column(df, tables::col::REPLICATE))
        .transpose()?;
    for i in 0..df.height() {
        let Some(a) = accs.get_mut(g[i] as usize) else {
            polars_bail!(ComputeError: "grid_point {} out of range", g[i]);
        };
        a.runs += 1;
        a.passes += passed[i] as u64;
        match status[i].as_str() {
            "ok" => a.ok += 1,
            "diverged" => a.diverged += 1,
            _ => a.errors += 1,
        }
        if status[i] != "error" {
            if let Some(x) = &fit_x {
                a.fit_runs.push((x[i], passed[i]));
            }
            a.final_rates.push(if rate[i].is_finite() {
                rate[i]
            } else {
                f64::INFINITY
            });
            a.detumble_times.push(if det[i].is_finite() {
                det[i]
            } else {
                f64::INFINITY
            });
            if let Some(r) = &replicate {
                a.cases.push(CaseOutcome {
                    replicate: r[i],
                    passed: passed[i],
                    final_rate: *a.final_rates.last().expect("pushed"),
                    detumble_time: *a.detumble_times.last().expect("pushed"),
                });
            }
        }
    }
    Ok(())
}

/// One empty tally per grid point of `c`.
pub fn new_accs(c: &Campaign) -> Vec<PointAcc> {
    vec![PointAcc::default(); c.grid_points() as usize]
}
