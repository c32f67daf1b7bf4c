//! The designs a campaign compares, as the report reads them.
//!
//! The *design* of a grid point is the values of every grid column but the x (rate)
//! column ([`CampaignData::x_column`]): the value columns of the design axes, their
//! `{column}_label` columns and the columns of their `with` fields. A campaign without
//! such columns has no designs and every figure is drawn as it always was.
//!
//! A design's display label is, axis by axis, the axis's label when it has labels (the
//! label names the whole value, `with` fields included), else `pretty(column) = value`
//! for the axis's column and each of its `with` columns; the axes' parts are joined with
//! ", " ("B-dot, wheel torque (N m) = 2e-3"). Numbers are written with at most three
//! significant digits: plainly from 0.01 to 9999 ("0.05", "12.5", "2500"), else in
//! engineering notation, a mantissa from 1 to 999 and an exponent that is a multiple of
//! three ("200e-6" for 2e-4, "15e6"). Which columns are axes, labels and `with` fields,
//! and which design is the baseline, comes from the campaign's layout (`layout.json`,
//! [`crate::campaign::spec::layout`]). Labels are made distinct: when two designs would
//! read the same, every design is named by all its columns.

use super::data::{CampaignData, f64s, strings};
use super::labels::pretty;
use crate::report::style::{FONT, ensure_font, palette};
use plotters::style::{IntoFont, RGBColor};
use polars::prelude::DataFrame;

/// Colours of designs 1, 2, ... (Tableau 10 without red and grey, which mean failure and
/// reference in the report). Design `i` has colour `i % 8` in every figure.
pub(super) const DESIGN_COLORS: [RGBColor; 8] = [
    palette::BLUE,
    palette::ORANGE,
    palette::GREEN,
    palette::PURPLE,
    palette::BROWN,
    palette::PINK,
    palette::OLIVE,
    palette::CYAN,
];

/// Most designs drawn in one panel by colour; more get one panel each.
pub(super) const MAX_COLORED: usize = 6;

/// The designs of a campaign.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Designs {
    /// The design columns (value, label and `with` columns), in the tables' order.
    pub columns: Vec<String>,
    /// Each design's display label, designs in order of first appearance in
    /// summary.parquet (the grid's order).
    pub labels: Vec<String>,
    /// The design of each row of summary.parquet.
    pub of_summary: Vec<usize>,
    /// The design of each run (None: a run of no design of the summary).
    pub of_run: Vec<Option<usize>>,
    /// The baseline design of a paired campaign (`"pairing": "common"`).
    pub baseline: Option<usize>,
}

fn sig3_trim(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A number of a design label: at most three significant digits, plain from 0.01 to
/// 9999, else engineering notation ("200e-6", "15e6").
pub(super) fn eng(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (0.01..9999.5).contains(&a) {
        let d = (2 - a.log10().floor() as i32).max(0) as usize;
        return sig3_trim(x, d);
    }
    let mut e = (a.log10().floor() as i32).div_euclid(3) * 3;
    let mut m = x / 10f64.powi(e);
    // Rounding to three digits may carry into the next power of a thousand.
    if format!("{:.0}", m.abs()).len() > 3 && m.abs() >= 999.5 {
        e += 3;
        m = x / 10f64.powi(e);
    }
    let d = (2 - m.abs().log10().floor() as i32).max(0) as usize;
    format!("{}e{e}", sig3_trim(m, d))
}

/// The pixel width of `s` in the report's font at `px` (a rough estimate if the font
/// cannot measure it).
pub(super) fn text_width(s: &str, px: u32) -> u32 {
    let est = || (s.chars().count() as f64 * f64::from(px) * 0.62).ceil() as u32;
    if ensure_font().is_err() {
        return est();
    }
    (FONT, px)
        .into_font()
        .box_size(s)
        .map(|b| b.0)
        .unwrap_or_else(|_| est())
}

/// The width of a legend column that shows `entries` without shrinking them (the
/// renderer keeps 52 px for the glyph and margins), at least `min`.
pub(super) fn legend_width<'a>(entries: impl IntoIterator<Item = &'a str>, min: u32) -> u32 {
    let widest = entries
        .into_iter()
        .map(|e| text_width(e, 16))
        .max()
        .unwrap_or(0);
    (widest + 64).max(min)
}

impl Designs {
    /// The designs of the campaign in `d` (None: no design columns).
    pub(super) fn of(d: &CampaignData) -> Option<Designs> {
        let xcol = d.x_column();
        let columns: Vec<String> = d
            .grid_columns()
            .into_iter()
            .filter(|c| Some(c) != xcol.as_ref())
            .collect();
        if columns.is_empty() {
            return None;
        }
        let key_of = |df: &DataFrame| {
            let cols: Vec<Vec<String>> = columns.iter().map(|c| strings(df, c)).collect();
            (0..df.height())
                .map(|i| cols.iter().map(|c| c[i].clone()).collect::<Vec<String>>())
                .collect::<Vec<_>>()
        };
        let skeys = key_of(&d.summary);
        let mut keys: Vec<Vec<String>> = Vec::new();
        let mut first: Vec<usize> = Vec::new();
        let mut of_summary = Vec::with_capacity(skeys.len());
        for (i, k) in skeys.iter().enumerate() {
            match keys.iter().position(|x| x == k) {
                Some(j) => of_summary.push(j),
                None => {
                    keys.push(k.clone());
                    first.push(i);
                    of_summary.push(keys.len() - 1);
                }
            }
        }
        let of_run = if columns.iter().all(|c| d.runs.column(c).is_ok()) {
            key_of(&d.runs)
                .iter()
                .map(|k| keys.iter().position(|x| x == k))
                .collect()
        } else {
            vec![None; d.runs.height()]
        };
        let labels = design_labels(d, &columns, &first);
        let baseline = d
            .layout
            .paired
            .then(|| baseline_design(d, &of_summary, &labels));
        Some(Designs {
            columns,
            labels,
            of_summary,
            of_run,
            baseline,
        })
    }

    pub(super) fn len(&self) -> usize {
        self.labels.len()
    }

    /// Design `i`'s colour.
    pub(super) fn color(&self, i: usize) -> RGBColor {
        DESIGN_COLORS[i % DESIGN_COLORS.len()]
    }

    /// Design `i`'s label, "(baseline)" added to the baseline's.
    pub(super) fn legend(&self, i: usize) -> String {
        if self.baseline == Some(i) {
            format!("{} (baseline)", self.labels[i])
        } else {
            self.labels[i].clone()
        }
    }

    /// Whether the designs are too many to tell apart by colour in one panel.
    pub(super) fn multiples(&self) -> bool {
        self.len() > MAX_COLORED
    }

    /// The runs of design `i`.
    pub(super) fn runs_of(&self, i: usize) -> Vec<usize> {
        (0..self.of_run.len())
            .filter(|r| self.of_run[*r] == Some(i))
            .collect()
    }
}

/// The layout of one panel per design: (columns, width, height) for `n` panels of at
/// least 600 x 400 px, each wide enough for its title (`title_px` wide at the caption's
/// 19 px) beside a legend column of `legend_px`; at most 2400 px wide (fewer columns when
/// the titles need it).
pub(super) fn multiples_layout(n: usize, title_px: u32, legend_px: u32) -> (usize, u32, u32) {
    let cell = (title_px + legend_px + 60).max(600);
    let mut cols = if n <= 4 { 2.min(n.max(1)) } else { 3 };
    while cols > 1 && cell * cols as u32 > 2400 {
        cols -= 1;
    }
    let rows = n.max(1).div_ceil(cols) as u32;
    (cols, cell * cols as u32, 400 * rows + 90)
}

/// The axes of the design columns: for each column, whether it starts an axis (its
/// value column, in the campaign's layout; else it is a label or `with` column of the
/// axis before it). Without a layout every column is an axis of its own.
fn axis_starts(d: &CampaignData, columns: &[String]) -> Vec<bool> {
    let known = !d.layout.axes.is_empty();
    columns
        .iter()
        .enumerate()
        .map(|(k, c)| k == 0 || !known || d.layout.axis_of_column(c).is_some())
        .collect()
}

/// The label of every design (`first`: each design's first summary row).
fn design_labels(d: &CampaignData, columns: &[String], first: &[usize]) -> Vec<String> {
    let s = &d.summary;
    let numeric: Vec<bool> = columns
        .iter()
        .map(|c| {
            s.column(c)
                .map(|x| x.dtype().is_primitive_numeric())
                .unwrap_or(false)
        })
        .collect();
    let text: Vec<Vec<String>> = columns.iter().map(|c| strings(s, c)).collect();
    let nums: Vec<Vec<f64>> = columns.iter().map(|c| f64s(s, c)).collect();
    let value = |k: usize, r: usize| {
        if numeric[k] {
            eng(nums[k][r])
        } else {
            text[k][r].clone()
        }
    };
    let is_label: Vec<bool> = columns
        .iter()
        .map(|c| d.layout.is_label_column(c))
        .collect();
    let starts = axis_starts(d, columns);
    // Axes: ranges of columns.
    let mut axes: Vec<Vec<usize>> = Vec::new();
    for k in 0..columns.len() {
        if starts[k] || axes.is_empty() {
            axes.push(vec![k]);
        } else if let Some(a) = axes.last_mut() {
            a.push(k);
        }
    }
    let full = |r: usize| {
        (0..columns.len())
            .filter(|k| !is_label[*k])
            .map(|k| format!("{} = {}", pretty(&columns[k]), value(k, r)))
            .collect::<Vec<_>>()
    };
    let mut labels: Vec<String> = first
        .iter()
        .map(|r| {
            axes.iter()
                .flat_map(|a| match a.iter().find(|k| is_label[**k]) {
                    Some(l) => vec![text[*l][*r].clone()],
                    None => a
                        .iter()
                        .map(|k| format!("{} = {}", pretty(&columns[*k]), value(*k, *r)))
                        .collect(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    let distinct = |l: &[String]| (1..l.len()).all(|i| !l[..i].contains(&l[i]));
    if !distinct(&labels) {
        labels = first
            .iter()
            .zip(&labels)
            .map(|(r, l)| {
                let mut parts = vec![l.clone()];
                parts.extend(full(*r).into_iter().filter(|p| !l.contains(p.as_str())));
                parts.join(", ")
            })
            .collect();
    }
    labels
}

/// The baseline of a paired campaign: the design of the summary rows whose grid point
/// has the layout's baseline values on every design axis (the first design if none).
fn baseline_design(d: &CampaignData, of_summary: &[usize], labels: &[String]) -> usize {
    let points = f64s(&d.summary, crate::campaign::tables::col::GRID_POINT);
    points
        .iter()
        .zip(of_summary)
        .find(|(g, _)| g.is_finite() && d.layout.is_baseline(**g as u64))
        .map(|(_, k)| *k)
        .filter(|k| *k < labels.len())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engineering_numbers() {
        assert_eq!(eng(2e-4), "200e-6");
        assert_eq!(eng(1.5e-5), "15e-6");
        assert_eq!(eng(0.05), "0.05");
        assert_eq!(eng(12.5), "12.5");
        assert_eq!(eng(2.0), "2");
        assert_eq!(eng(2500.0), "2500");
        assert_eq!(eng(1.5e7), "15e6");
        assert_eq!(eng(0.004), "4e-3");
        assert_eq!(eng(-3e-4), "-300e-6");
        assert_eq!(eng(0.0), "0");
        assert_eq!(eng(9.9996e-4), "1e-3");
    }

    #[test]
    fn layouts() {
        assert_eq!(multiples_layout(2, 100, 200), (2, 1200, 490));
        assert_eq!(multiples_layout(3, 100, 200), (2, 1200, 890));
        assert_eq!(multiples_layout(7, 100, 200), (3, 1800, 1290));
        // Long titles: wider cells, fewer columns.
        assert_eq!(multiples_layout(7, 600, 240), (2, 1800, 1690));
    }
}
