//! What the figure modules share, below all of them: the [`ReportOptions`], the
//! [`FigureContext`] (the campaign, the options, the subtitle and the columns most
//! figures read) and the marks several figures draw alike (every run as passed and
//! failed dots, the one legend entry of the interval bands). The figure modules ([`super::figures`], [`super::comparison`],
//! [`super::search`], [`super::fitted`]) import this module and never each other's
//! context.

use super::data::{CampaignData, bools};
use super::designs::Designs;
use crate::report::style::{Figure, Format, Mark, Panel, Series, palette};

/// How to draw the report.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// Figure format(s); the HTML index embeds the PNGs, so PNGs are always written.
    pub format: Format,
    /// Most panels on the sensitivity page.
    pub max_sensitivity_panels: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            format: Format::Png,
            max_sensitivity_panels: 12,
        }
    }
}

/// Height of one row of the sensitivity page, px (three rows: 1600 x 1000).
pub const SENSITIVITY_ROW_PX: u32 = 300;

/// What every figure of the report shares: the campaign, the options, the subtitle and
/// the columns most figures read.
pub(super) struct FigureContext<'a> {
    pub(super) d: &'a CampaignData,
    pub(super) opts: &'a ReportOptions,
    /// "campaign NAME · seed S · N runs · adcs-mc VERSION", under every title.
    pub(super) sub: String,
    pub(super) runs_n: usize,
    /// The grid column along x (see [`CampaignData::x_column`]).
    pub(super) xcol: Option<String>,
    /// The success criterion on the final |ω|, deg/s.
    pub(super) thr: f64,
    /// Whether each run passed.
    pub(super) passed: Vec<bool>,
    /// The designs the campaign compares (None: no grid column but x).
    pub(super) designs: Option<Designs>,
}

impl<'a> FigureContext<'a> {
    pub(super) fn new(d: &'a CampaignData, opts: &'a ReportOptions) -> Self {
        let name = d.name();
        let runs_n = d.runs.height();
        let sub = format!(
            "campaign {name} · seed {} · {runs_n} runs · adcs-mc {}",
            d.manifest.seed, d.manifest.tool_version
        );
        Self {
            d,
            opts,
            sub,
            runs_n,
            xcol: d.x_column(),
            thr: d.base.criteria.final_rate_deg_s,
            passed: bools(&d.runs, crate::campaign::tables::col::PASSED),
            designs: Designs::of(d),
        }
    }

    /// An empty figure with the campaign subtitle.
    pub(super) fn figure(&self, stem: &str, title: &str) -> Figure {
        let mut f = Figure::new(stem, title);
        f.subtitle = Some(self.sub.clone());
        f
    }
}

/// One grey legend entry that stands for every design's Wilson interval band (a band
/// with no points: it draws nothing but its legend line).
pub(super) fn interval_legend() -> Series {
    Series {
        name: "95 % interval (Wilson)".into(),
        color: palette::GREY,
        alpha: 0.3,
        mark: Mark::Band { lower: Vec::new() },
        x: Vec::new(),
        y: Vec::new(),
    }
}

/// Every run at (xr, y) as two scatters, passed (green) and failed (red), with their
/// counts in the legend.
pub(super) fn push_pass_fail(p: &mut Panel, cx: &FigureContext, xr: &[f64], y: &[f64]) {
    let all: Vec<usize> = (0..cx.runs_n).collect();
    push_pass_fail_rows(p, cx, &all, xr, y);
}

/// [`push_pass_fail`] of the runs `rows`.
pub(super) fn push_pass_fail_rows(
    p: &mut Panel,
    cx: &FigureContext,
    rows: &[usize],
    xr: &[f64],
    y: &[f64],
) {
    for (want, name, color, alpha) in [
        (true, "passed", palette::GREEN, 0.65),
        (false, "failed", palette::RED, 0.75),
    ] {
        let (x, y): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .copied()
            .filter(|i| cx.passed[*i] == want)
            .map(|i| (xr[i], y[i]))
            .unzip();
        p.series.push(Series {
            name: format!("{name} ({})", x.len()),
            color,
            alpha,
            mark: Mark::Points(3),
            x,
            y,
        });
    }
}
