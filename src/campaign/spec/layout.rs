//! The campaign's layout as the engine writes it beside the tables (`layout.json`): the
//! grid axes with their columns (value, label, `with` fields) and values, the case and
//! design axes, the baseline design and the requirement's `up_to` column. The report
//! reads the tables' structure from it, never from column-name patterns.

use super::fit::parse_fit;
use super::grid::parse_grid;
use super::model::{Campaign, GridAxis, Pairing, PairingMode};
use super::pairing::parse_pairing;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The file's name in a results directory.
pub const FILE: &str = "layout.json";

/// One grid axis and its columns in runs.parquet and summary.parquet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisLayout {
    /// The swept scenario field (`initial.rate_deg_s`).
    pub field: String,
    /// The column of its values.
    pub column: String,
    /// The column of its labels (`labels`), when it has them.
    pub label_column: Option<String>,
    /// The columns of its `with` fields, in order.
    pub with_columns: Vec<String>,
    /// Its values as the tables hold them (after `op`).
    pub values: Vec<Value>,
}

/// The layout of a campaign's tables.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Layout {
    /// The grid axes, in grid order (none without a grid).
    pub axes: Vec<AxisLayout>,
    /// The case axis (the fitted field's axis), an index into `axes`.
    pub case_axis: Option<usize>,
    /// The design axes (every other axis), indices into `axes`.
    pub design_axes: Vec<usize>,
    /// Whether the designs share their random cases (`pairing` "common").
    pub paired: bool,
    /// The baseline's value index on each design axis (parallel to `design_axes`).
    pub baseline: Vec<usize>,
    /// The column of the requirement's `up_to` axis.
    pub up_to_column: Option<String>,
}

impl Layout {
    /// The layout of campaign `c`.
    pub fn of(c: &Campaign) -> Layout {
        let up_to = c
            .requirement
            .as_ref()
            .and_then(|r| r.up_to.as_ref())
            .map(|u| u.axis);
        Layout::build(&c.grid, &c.pairing, up_to)
    }

    /// The layout of a campaign file's text, its `grid`, `fit` and `pairing` sections
    /// read by the campaign reader's own parsers against the resolved base scenario
    /// document `base` (for a results directory of a build before layout.json; the
    /// requirement's `up_to` column is left to the manifest). None when those sections
    /// do not read.
    pub fn of_campaign_text(text: &str, base: &Value) -> Option<Layout> {
        let v: Value = serde_json::from_str(text).ok()?;
        let top = v.as_object()?;
        let base_scenario = crate::scenario::from_value(base.clone()).ok()?;
        let grid = parse_grid(top.get("grid"), base, &base_scenario).ok()?;
        let fit = parse_fit(top.get("fit"), &grid, &[]).ok()?;
        let pairing = parse_pairing(top, &grid, fit.as_ref()).ok()?;
        Some(Layout::build(&grid, &pairing, None))
    }

    fn build(grid: &[GridAxis], pairing: &Pairing, up_to: Option<usize>) -> Layout {
        Layout {
            axes: grid
                .iter()
                .map(|a| AxisLayout {
                    field: a.field.field.clone(),
                    column: a.column.clone(),
                    label_column: a.label_column(),
                    with_columns: a.with.iter().map(|w| w.column.clone()).collect(),
                    values: a.values.clone(),
                })
                .collect(),
            case_axis: pairing.case_axis,
            design_axes: pairing.design_axes.clone(),
            paired: pairing.mode == PairingMode::Common,
            baseline: pairing.baseline.clone(),
            up_to_column: up_to.and_then(|k| grid.get(k)).map(|a| a.column.clone()),
        }
    }

    /// The column of the axis of scenario field `field`.
    pub fn column_of_field(&self, field: &str) -> Option<String> {
        self.axes
            .iter()
            .find(|a| a.field == field)
            .map(|a| a.column.clone())
    }

    /// The value index on each axis of grid point `g` (last axis fastest).
    pub fn grid_indices(&self, g: u64) -> Vec<usize> {
        let mut idx = vec![0; self.axes.len()];
        let mut rest = g;
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len().max(1) as u64;
            idx[k] = (rest % n) as usize;
            rest /= n;
        }
        idx
    }

    /// Whether grid point `g` is of the baseline design.
    pub fn is_baseline(&self, g: u64) -> bool {
        let idx = self.grid_indices(g);
        self.design_axes
            .iter()
            .zip(&self.baseline)
            .all(|(k, b)| idx.get(*k) == Some(b))
    }

    /// The axis whose value column is `column`.
    pub fn axis_of_column(&self, column: &str) -> Option<&AxisLayout> {
        self.axes.iter().find(|a| a.column == column)
    }

    /// Whether `column` is an axis's label column.
    pub fn is_label_column(&self, column: &str) -> bool {
        self.axes
            .iter()
            .any(|a| a.label_column.as_deref() == Some(column))
    }
}
