//! Loading a campaign output directory for the report: the manifest, the campaign and
//! base scenario files, `runs.parquet`, `summary.parquet`, `robustness.md`, `fit.json` and
//! (the output of `adcs-mc search`) `search.json`, and the column readers the figures use.

use crate::campaign::runner::Manifest;
use crate::campaign::spec::layout::{self, Layout};
use crate::campaign::tables::col;
use crate::report::PlotError;
use crate::scenario::{self, MissionMode, Scenario};
use polars::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Columns of `runs.parquet` that are not dispersed inputs.
const NOT_INPUTS: [&str; 8] = [
    col::RUN_ID,
    col::GRID_POINT,
    col::REPLICATE,
    // The batch index of a run of `adcs-mc search`.
    col::BATCH,
    col::SIMULATION_SEED,
    col::STATUS,
    col::REASON,
    col::PASSED,
];

/// What the report reads from a campaign output directory.
#[derive(Debug, Clone)]
pub struct CampaignData {
    pub dir: PathBuf,
    /// The manifest, through the one type the campaign engine writes it with.
    pub manifest: Manifest,
    pub campaign: Value,
    /// The tables' structure (axes, design columns, baseline): `layout.json`, or for a
    /// directory of an earlier build the same description worked out from its
    /// campaign.json and base scenario.
    pub layout: Layout,
    /// The base scenario (criteria and limits); the reference scenario if unreadable.
    pub base: Scenario,
    pub runs: DataFrame,
    pub summary: DataFrame,
    pub robustness_md: Option<String>,
    /// `fit.json` (the fitted pass-probability curves), when the campaign wrote one.
    pub fit: Option<Value>,
    /// `search.json` (the answer and history of `adcs-mc search`), when the directory
    /// is a search's.
    pub search: Option<Value>,
    /// `comparison.parquet` (a paired campaign's comparison of its designs with the
    /// baseline), when the campaign wrote one.
    pub comparison: Option<DataFrame>,
}

pub(super) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> PlotError + '_ {
    move |source| PlotError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn read_json(path: &Path) -> Result<Value, PlotError> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    serde_json::from_str(&text)
        .map_err(|e| PlotError::Input(format!("{}: not valid JSON: {e}", path.display())))
}

impl CampaignData {
    /// Reads a campaign output directory (it must be complete: `runs.parquet` and
    /// `summary.parquet` exist once a campaign has finished).
    pub fn load(dir: &Path) -> Result<Self, PlotError> {
        let not_campaign = |reason: String| PlotError::NotCampaign {
            dir: dir.display().to_string(),
            reason,
        };
        if !dir.is_dir() {
            return Err(not_campaign("not a directory".into()));
        }
        let mp = dir.join("manifest.json");
        if !mp.is_file() {
            return Err(not_campaign("no manifest.json".into()));
        }
        for f in ["runs.parquet", "summary.parquet"] {
            if !dir.join(f).is_file() {
                return Err(not_campaign(format!(
                    "no {f}; the campaign has not finished (or this is a shard: merge the shards first)"
                )));
            }
        }
        let campaign = read_json(&dir.join("campaign.json")).unwrap_or(Value::Null);
        let base_doc = read_json(&dir.join("base_scenario.json")).ok();
        let base = base_doc
            .clone()
            .and_then(|v| scenario::from_value(v).ok())
            .unwrap_or_default();
        let layout = match read_json(&dir.join(layout::FILE)) {
            Ok(v) => Some(serde_json::from_value(v).map_err(|e| {
                PlotError::Input(format!(
                    "{}: not the layout.json of `adcs-mc run`: {e}",
                    dir.join(layout::FILE).display()
                ))
            })?),
            Err(_) => None,
        };
        let table = |f: &str| {
            let p = dir.join(f);
            crate::report::read_input_frame(&p, &format!("the {f} table a campaign writes"))
        };
        let runs = table("runs.parquet")?;
        let summary = table("summary.parquet")?;
        // After the tables, so that a directory of files that are not a campaign's is
        // named by its first table.
        let manifest = Manifest::read(dir).map_err(|e| PlotError::Input(e.to_string()))?;
        // A directory of a build before layout.json: the same description from its
        // campaign.json, and the `up_to` axis from its manifest.
        let layout = layout.unwrap_or_else(|| {
            let mut l = std::fs::read_to_string(dir.join("campaign.json"))
                .ok()
                .zip(base_doc.as_ref())
                .and_then(|(text, base)| Layout::of_campaign_text(&text, base))
                .unwrap_or_default();
            if let Some(Some(r)) = &manifest.requirement
                && let Some(up) = &r.up_to
            {
                l.up_to_column = l.column_of_field(&up.field);
            }
            l
        });
        let robustness_md = std::fs::read_to_string(dir.join("robustness.md")).ok();
        let fp = dir.join("fit.json");
        let fit = if fp.is_file() {
            let v = read_json(&fp)?;
            if !v["fits"].is_array() {
                return Err(PlotError::Input(format!(
                    "{}: not the fit.json of `adcs-mc run` (no list \"fits\")",
                    fp.display()
                )));
            }
            Some(v)
        } else {
            None
        };
        let sp = dir.join("search.json");
        let search = if sp.is_file() {
            let v = read_json(&sp)?;
            if !(v["field"].is_string() && v["history"].is_array()) {
                return Err(PlotError::Input(format!(
                    "{}: not the search.json of `adcs-mc search` (no \"field\" and list \"history\")",
                    sp.display()
                )));
            }
            Some(v)
        } else {
            None
        };
        for c in [col::PASSED, "final_rate_deg_s"] {
            if runs.column(c).is_err() {
                return Err(PlotError::MissingColumn {
                    what: "runs.parquet".into(),
                    column: c.into(),
                });
            }
        }
        for c in [
            col::PASS_RATE,
            col::PASS_RATE_CI95_LOW,
            col::PASS_RATE_CI95_HIGH,
            col::RUNS,
        ] {
            if summary.column(c).is_err() {
                return Err(PlotError::MissingColumn {
                    what: "summary.parquet".into(),
                    column: c.into(),
                });
            }
        }
        let mut d = Self {
            dir: dir.to_path_buf(),
            manifest,
            campaign,
            layout,
            base,
            runs,
            summary,
            robustness_md,
            fit,
            search,
            comparison: None,
        };
        let cp = dir.join("comparison.parquet");
        if cp.is_file() {
            let df = table("comparison.parquet")?;
            check_comparison(&df, &cp, d.x_column().as_deref())?;
            d.comparison = Some(df);
        }
        Ok(d)
    }

    pub(super) fn name(&self) -> String {
        Some(self.manifest.name.as_str())
            .filter(|n| !n.is_empty())
            .or(self.campaign["name"].as_str())
            .unwrap_or("campaign")
            .to_string()
    }

    /// Grid columns: those of `summary.parquet` between `grid_point` and `runs`.
    pub(super) fn grid_columns(&self) -> Vec<String> {
        let names: Vec<String> = self
            .summary
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let start = names
            .iter()
            .position(|n| n == col::GRID_POINT)
            .map_or(0, |i| i + 1);
        let end = names
            .iter()
            .position(|n| n == col::RUNS)
            .unwrap_or(names.len());
        names
            .get(start..end)
            .map(|s| s.to_vec())
            .unwrap_or_default()
    }

    /// The grid column drawn along x: the requirement's `up_to` axis, else the first
    /// numeric grid column.
    /// Only the axes' own columns are candidates when the layout lists the axes (not
    /// their label or `with` columns).
    pub(super) fn x_column(&self) -> Option<String> {
        let mut grid = self.grid_columns();
        let axes: Vec<String> = self.layout.axes.iter().map(|a| a.column.clone()).collect();
        if !axes.is_empty() {
            grid.retain(|c| axes.contains(c));
        }
        let numeric = |c: &String| {
            self.summary
                .column(c)
                .map(|s| s.dtype().is_primitive_numeric())
                .unwrap_or(false)
        };
        if let Some(c) = &self.layout.up_to_column
            && grid.contains(c)
            && numeric(c)
        {
            return Some(c.clone());
        }
        grid.into_iter().find(numeric)
    }

    /// Dispersed input columns of `runs.parquet`: numeric columns that are neither
    /// identifiers, grid columns nor outcomes (everything after `simulation_seed`).
    pub(super) fn input_columns(&self) -> Vec<String> {
        let grid = self.grid_columns();
        let mut out = Vec::new();
        for c in self.runs.columns() {
            let n = c.name().to_string();
            if n == col::SIMULATION_SEED || n == col::STATUS {
                break;
            }
            if NOT_INPUTS.contains(&n.as_str())
                || grid.contains(&n)
                || !c.dtype().is_primitive_numeric()
            {
                continue;
            }
            out.push(n);
        }
        out
    }

    pub(super) fn tracks(&self) -> bool {
        self.base.mission.mode != MissionMode::Detumble
            || f64s(&self.runs, "pointing_err_mean_deg")
                .iter()
                .any(|x| x.is_finite())
    }

    pub(super) fn duration_s(&self) -> f64 {
        let b = &self.base;
        b.simulation
            .duration_s
            .unwrap_or(b.simulation.duration_orbits * b.orbit_period_s())
    }
}

/// A column as f64 (null and missing -> NaN).
pub(super) fn f64s(df: &DataFrame, name: &str) -> Vec<f64> {
    df.column(name)
        .ok()
        .and_then(|c| c.cast(&DataType::Float64).ok())
        .and_then(|c| {
            c.f64()
                .ok()
                .map(|ca| ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        })
        .unwrap_or_else(|| vec![f64::NAN; df.height()])
}

pub(super) fn bools(df: &DataFrame, name: &str) -> Vec<bool> {
    df.column(name)
        .ok()
        .and_then(|c| {
            c.bool()
                .ok()
                .map(|ca| ca.iter().map(|v| v.unwrap_or(false)).collect())
        })
        .unwrap_or_else(|| vec![false; df.height()])
}

pub(super) fn strings(df: &DataFrame, name: &str) -> Vec<String> {
    df.column(name)
        .ok()
        .and_then(|c| c.cast(&DataType::String).ok())
        .and_then(|c| {
            c.str()
                .ok()
                .map(|ca| ca.iter().map(|v| v.unwrap_or("").to_string()).collect())
        })
        .unwrap_or_else(|| vec![String::new(); df.height()])
}

/// The columns of comparison.parquet the comparison figure reads: (name, numeric).
const COLUMNS: [(&str, bool); 14] = [
    ("design", true),
    ("design_label", false),
    ("baseline_label", false),
    ("pairs", true),
    ("both_pass", true),
    ("baseline_only", true),
    ("design_only", true),
    ("neither", true),
    ("baseline_pass_rate", true),
    ("design_pass_rate", true),
    ("difference", true),
    ("difference_ci_low", true),
    ("difference_ci_high", true),
    ("mcnemar_p", true),
];

/// Checks the comparison table read from `path`: every column the figure reads, of its
/// type, and the rate column `rate` (f64, null on the pooled rows).
fn check_comparison(df: &DataFrame, path: &Path, rate: Option<&str>) -> Result<(), PlotError> {
    let bad = |c: &str, why: &str| {
        PlotError::Input(format!(
            "{}: column `{c}` {why} (the comparison table of a paired campaign)",
            path.display()
        ))
    };
    let mut want: Vec<(&str, bool)> = COLUMNS.to_vec();
    if let Some(r) = rate {
        want.push((r, true));
    }
    for (c, numeric) in want {
        let col = df.column(c).map_err(|_| bad(c, "is missing"))?;
        let ok = if numeric {
            col.dtype().is_primitive_numeric() || col.dtype() == &DataType::Null
        } else {
            col.dtype() == &DataType::String
        };
        if !ok {
            return Err(bad(
                c,
                &format!(
                    "is {}, expected {}",
                    col.dtype(),
                    if numeric { "a number" } else { "a string" }
                ),
            ));
        }
    }
    Ok(())
}
