//! The campaign's layout as the engine writes it beside the tables (`layout.json`): the
//! grid axes with their columns (value, label, `with` fields) and values, the case and
//! design axes, the baseline design and the requirement's `up_to` column. The report
//! reads the tables' structure from it, never from column-name patterns.

use super::model::{Campaign, PairingMode};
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
        Layout {
            axes: c
                .grid
                .iter()
                .map(|a| AxisLayout {
                    field: a.field.field.clone(),
                    column: a.column.clone(),
                    label_column: a.label_column(),
                    with_columns: a.with.iter().map(|w| w.column.clone()).collect(),
                    values: a.values.clone(),
                })
                .collect(),
            case_axis: c.pairing.case_axis,
            design_axes: c.pairing.design_axes.clone(),
            paired: c.pairing.mode == PairingMode::Common,
            baseline: c.pairing.baseline.clone(),
            up_to_column: c
                .requirement
                .as_ref()
                .and_then(|r| r.up_to.as_ref())
                .and_then(|u| c.grid.get(u.axis))
                .map(|a| a.column.clone()),
        }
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
