//! The robustness report of a campaign output directory (`adcs-mc report DIR`): figures
//! and an `index.md` / self-contained `index.html` in `DIR/report/`.
//!
//! Read from the directory the campaign engine writes: `manifest.json` (seed, run
//! count, wall time, tool version, requirement verdict), `campaign.json` (description),
//! `base_scenario.json` (criteria and actuator limits), `summary.parquet` (one row per
//! grid point: `grid_point`, the grid columns, `runs`, `passes`, ..., `pass_rate`,
//! `pass_rate_ci95_low/high`, quantiles, `meets_requirement`), `runs.parquet` (one row
//! per run: `run_id`, `grid_point`, `replicate`, the grid columns, the dispersed inputs,
//! `simulation_seed`, `status`, `reason`, `passed` and the outcome columns) and
//! `robustness.md` (the robustness table, reproduced in the index).
//!
//! | file | what it shows |
//! |---|---|
//! | `pass_rate` | pass rate against the grid's rate axis with its 95 % interval and the requirement |
//! | `final_rate` | final \|ω\| of every run against its initial rate, passes and failures, with the criterion |
//! | `detumble_time` | empirical CDF of the time to detumble, one curve per rate band |
//! | `sensitivity` | pass rate against each dispersed input in equal-count bins, most influential first |
//! | `pointing_error` | (tracking) distribution of the steady pointing error over the runs, with the requirement |
//! | `wheel_momentum` | (tracking) peak wheel momentum of every run against its limit |
//!
//! The sensitivity view ranks inputs by a chi-square test of homogeneity of the pass
//! rate across the bins (2 x k table, k - 1 degrees of freedom), over the runs of the
//! grid points where both passes and failures occur (where an input can make the
//! difference), or over every run when there is no such point.

use super::PlotError;
use super::style::{
    Figure, Format, Legend, Mark, Panel, RefLine, Scale, Series, Span, fmt_tick, lighten, palette,
    render,
};
use crate::sim::scenario::{self, MissionMode, Scenario};
use polars::prelude::*;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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

/// Columns of `runs.parquet` that are not dispersed inputs.
const NOT_INPUTS: [&str; 7] = [
    "run_id",
    "grid_point",
    "replicate",
    "simulation_seed",
    "status",
    "reason",
    "passed",
];

/// What the report reads from a campaign output directory.
#[derive(Debug, Clone)]
pub struct CampaignData {
    pub dir: PathBuf,
    pub manifest: Value,
    pub campaign: Value,
    /// The base scenario (criteria and limits); the reference scenario if unreadable.
    pub base: Scenario,
    pub runs: DataFrame,
    pub summary: DataFrame,
    pub robustness_md: Option<String>,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> PlotError + '_ {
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
        let mp = dir.join("manifest.json");
        if !mp.is_file() {
            return Err(PlotError::Input(format!(
                "{}: no manifest.json; not a campaign output directory",
                dir.display()
            )));
        }
        let manifest = read_json(&mp)?;
        for f in ["runs.parquet", "summary.parquet"] {
            if !dir.join(f).is_file() {
                return Err(PlotError::Input(format!(
                    "{}: no {f}; the campaign has not finished (or this is a shard: merge the shards first)",
                    dir.display()
                )));
            }
        }
        let campaign = read_json(&dir.join("campaign.json")).unwrap_or(Value::Null);
        let base = read_json(&dir.join("base_scenario.json"))
            .ok()
            .and_then(|v| scenario::from_value(v).ok())
            .unwrap_or_default();
        let runs = crate::sim::parquet::read_frame(&dir.join("runs.parquet"))?;
        let summary = crate::sim::parquet::read_frame(&dir.join("summary.parquet"))?;
        let robustness_md = std::fs::read_to_string(dir.join("robustness.md")).ok();
        for c in ["passed", "final_rate_deg_s"] {
            if runs.column(c).is_err() {
                return Err(PlotError::MissingColumn {
                    what: "runs.parquet".into(),
                    column: c.into(),
                });
            }
        }
        for c in [
            "pass_rate",
            "pass_rate_ci95_low",
            "pass_rate_ci95_high",
            "runs",
        ] {
            if summary.column(c).is_err() {
                return Err(PlotError::MissingColumn {
                    what: "summary.parquet".into(),
                    column: c.into(),
                });
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
            campaign,
            base,
            runs,
            summary,
            robustness_md,
        })
    }

    fn name(&self) -> String {
        self.manifest["name"]
            .as_str()
            .or(self.campaign["name"].as_str())
            .unwrap_or("campaign")
            .to_string()
    }

    /// Grid columns: those of `summary.parquet` between `grid_point` and `runs`.
    fn grid_columns(&self) -> Vec<String> {
        let names: Vec<String> = self
            .summary
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let start = names
            .iter()
            .position(|n| n == "grid_point")
            .map_or(0, |i| i + 1);
        let end = names
            .iter()
            .position(|n| n == "runs")
            .unwrap_or(names.len());
        names
            .get(start..end)
            .map(|s| s.to_vec())
            .unwrap_or_default()
    }

    /// The grid column drawn along x: the requirement's `up_to` axis, else the first
    /// numeric grid column.
    fn x_column(&self) -> Option<String> {
        let grid = self.grid_columns();
        let numeric = |c: &String| {
            self.summary
                .column(c)
                .map(|s| s.dtype().is_primitive_numeric())
                .unwrap_or(false)
        };
        if let Some(f) = self.manifest["requirement"]["up_to"]["field"].as_str() {
            let c = f.replace('.', "_");
            if grid.contains(&c) && numeric(&c) {
                return Some(c);
            }
        }
        grid.into_iter().find(numeric)
    }

    /// Dispersed input columns of `runs.parquet`: numeric columns that are neither
    /// identifiers, grid columns nor outcomes (everything after `simulation_seed`).
    fn input_columns(&self) -> Vec<String> {
        let grid = self.grid_columns();
        let mut out = Vec::new();
        for c in self.runs.columns() {
            let n = c.name().to_string();
            if n == "simulation_seed" || n == "status" {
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

    fn tracks(&self) -> bool {
        self.base.mission.mode != MissionMode::Detumble
            || f64s(&self.runs, "pointing_err_mean_deg")
                .iter()
                .any(|x| x.is_finite())
    }

    fn duration_s(&self) -> f64 {
        let b = &self.base;
        b.simulation
            .duration_s
            .unwrap_or(b.simulation.duration_orbits * b.orbit_period_s())
    }
}

/// A column as f64 (null and missing -> NaN).
fn f64s(df: &DataFrame, name: &str) -> Vec<f64> {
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

fn bools(df: &DataFrame, name: &str) -> Vec<bool> {
    df.column(name)
        .ok()
        .and_then(|c| {
            c.bool()
                .ok()
                .map(|ca| ca.iter().map(|v| v.unwrap_or(false)).collect())
        })
        .unwrap_or_else(|| vec![false; df.height()])
}

fn strings(df: &DataFrame, name: &str) -> Vec<String> {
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

/// Wilson score interval at 95 % (the campaign engine's, without continuity
/// correction).
pub fn wilson95(x: u64, n: u64) -> (f64, f64) {
    crate::campaign::summary::wilson_interval(x, n, crate::campaign::summary::Z95)
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9; relative error below 1e-13).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.5203681218851,
        -1259.1392167224028,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507343278686905,
        -0.13857109526572012,
        9.984_369_578_019_572e-6,
        1.5056327351493116e-7,
    ];
    if x < 0.5 {
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma Q(a, x) (series below a + 1, continued fraction
/// above; Numerical Recipes, 3rd ed., section 6.2).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let lead = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * lead.exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        lead.exp() * h
    }
}

/// P(X > x) for X chi-square with `df` degrees of freedom.
pub fn chi2_sf(x: f64, df: f64) -> f64 {
    if !x.is_finite() || df <= 0.0 {
        return f64::NAN;
    }
    gamma_q(df / 2.0, x / 2.0).clamp(0.0, 1.0)
}

/// Pass rate of one input in bins, and the test of its influence.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    pub column: String,
    /// Bin centres (median input value of each bin).
    pub centre: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub runs: Vec<u64>,
    pub passes: Vec<u64>,
    /// Chi-square statistic of the 2 x k table and its degrees of freedom.
    pub chi2: f64,
    pub df: usize,
    /// p-value (NaN when every run has the same outcome).
    pub p: f64,
}

impl Sensitivity {
    fn rates(&self) -> Vec<f64> {
        self.passes
            .iter()
            .zip(&self.runs)
            .map(|(p, n)| {
                if *n > 0 {
                    *p as f64 / *n as f64
                } else {
                    f64::NAN
                }
            })
            .collect()
    }
}

/// Bins `x` (finite values) into about `k` equal-count bins, or by distinct value when
/// there are few; returns the bin of each sample (None for non-finite).
fn bins(x: &[f64], k: usize) -> (Vec<Option<usize>>, usize) {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let mut distinct = v.clone();
    distinct.dedup();
    if distinct.len() <= k {
        let idx = x
            .iter()
            .map(|a| distinct.iter().position(|d| d == a))
            .collect();
        return (idx, distinct.len());
    }
    // Upper edges at the quantiles j/k; ties go to the lower bin.
    let edges: Vec<f64> = (1..k)
        .map(|j| v[(j * v.len() / k).min(v.len() - 1)])
        .collect();
    let idx = x
        .iter()
        .map(|a| {
            a.is_finite()
                .then(|| edges.iter().filter(|e| a > *e).count())
        })
        .collect();
    (idx, k)
}

/// The sensitivity of the pass/fail outcome to `x` over the runs `use_run`.
pub fn sensitivity(
    column: &str,
    x: &[f64],
    passed: &[bool],
    use_run: &[bool],
    k: usize,
) -> Option<Sensitivity> {
    let xs: Vec<f64> = x
        .iter()
        .zip(use_run)
        .map(|(v, u)| if *u { *v } else { f64::NAN })
        .collect();
    let (idx, nb) = bins(&xs, k);
    if nb < 2 {
        return None;
    }
    let mut runs = vec![0u64; nb];
    let mut passes = vec![0u64; nb];
    let mut members: Vec<Vec<f64>> = vec![Vec::new(); nb];
    for (i, b) in idx.iter().enumerate() {
        if let Some(b) = b {
            runs[*b] += 1;
            passes[*b] += passed[i] as u64;
            members[*b].push(xs[i]);
        }
    }
    let keep: Vec<usize> = (0..nb).filter(|b| runs[*b] > 0).collect();
    let runs: Vec<u64> = keep.iter().map(|b| runs[*b]).collect();
    let passes: Vec<u64> = keep.iter().map(|b| passes[*b]).collect();
    let centre: Vec<f64> = keep
        .iter()
        .map(|b| {
            let m = &mut members[*b];
            m.sort_by(f64::total_cmp);
            m[m.len() / 2]
        })
        .collect();
    let (lo, hi): (Vec<f64>, Vec<f64>) = runs
        .iter()
        .zip(&passes)
        .map(|(n, p)| wilson95(*p, *n))
        .unzip();
    let n: u64 = runs.iter().sum();
    let pt: u64 = passes.iter().sum();
    let df = runs.len().saturating_sub(1);
    let (chi2, p) = if pt == 0 || pt == n || df == 0 {
        (0.0, f64::NAN)
    } else {
        let pr = pt as f64 / n as f64;
        let mut c = 0.0;
        for (nb, pb) in runs.iter().zip(&passes) {
            let e_pass = *nb as f64 * pr;
            let e_fail = *nb as f64 * (1.0 - pr);
            c += (*pb as f64 - e_pass).powi(2) / e_pass
                + ((nb - pb) as f64 - e_fail).powi(2) / e_fail;
        }
        (c, chi2_sf(c, df as f64))
    };
    Some(Sensitivity {
        column: column.into(),
        centre,
        lo,
        hi,
        runs,
        passes,
        chi2,
        df,
        p,
    })
}

/// Readable name of a grid or input column: the section prefix dropped, underscores as
/// spaces and the unit suffix in parentheses ("spacecraft_com_offset_x_m" -> "com offset
/// x (m)").
pub fn pretty(column: &str) -> String {
    if column == "initial_rate_deg_s" {
        return "Initial tumble rate (deg/s)".into();
    }
    const UNITS: [(&str, &str); 11] = [
        ("_deg_s", "deg/s"),
        ("_rad_s", "rad/s"),
        ("_kg_m2", "kg m²"),
        ("_Am2", "A m²"),
        ("_Nms", "N m s"),
        ("_Nm", "N m"),
        ("_deg", "deg"),
        ("_kg", "kg"),
        ("_T", "T"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    let mut stem = column;
    for p in [
        "initial_",
        "spacecraft_",
        "sensors_",
        "actuators_",
        "environment_",
        "orbit_",
        "simulation_",
        "fsw_",
        "control_",
    ] {
        if let Some(r) = stem.strip_prefix(p) {
            stem = r;
            break;
        }
    }
    let mut unit = None;
    for (suffix, u) in UNITS {
        if let Some(r) = stem.strip_suffix(suffix) {
            stem = r;
            unit = Some(u);
            break;
        }
    }
    let name = stem.replace('_', " ");
    match unit {
        Some(u) => format!("{name} ({u})"),
        None => name,
    }
}

fn pct(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| 100.0 * x).collect()
}

fn num(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        return format!("{x:.2e}");
    }
    let d = if a == 0.0 {
        0
    } else {
        (3 - a.log10().floor() as i32).clamp(0, 6) as usize
    };
    let s = format!("{x:.d$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A p-value for people, with its relation: "= 0.0322", "< 1e-15" (below what the
/// tail computation resolves).
fn p_text(p: f64) -> String {
    if !p.is_finite() {
        "n/a".into()
    } else if p < 1e-15 {
        "< 1e-15".into()
    } else if p < 1e-4 {
        format!("= {p:.1e}")
    } else {
        format!("= {p:.4}")
    }
}

/// Eight steps of viridis, dark to light (for ordered bands).
const VIRIDIS: [plotters::style::RGBColor; 8] = [
    plotters::style::RGBColor(68, 1, 84),
    plotters::style::RGBColor(70, 50, 127),
    plotters::style::RGBColor(54, 92, 141),
    plotters::style::RGBColor(39, 127, 142),
    plotters::style::RGBColor(31, 161, 135),
    plotters::style::RGBColor(74, 193, 109),
    plotters::style::RGBColor(160, 218, 57),
    plotters::style::RGBColor(223, 227, 24),
];

fn ramp(i: usize, n: usize) -> plotters::style::RGBColor {
    if n <= 1 {
        return VIRIDIS[2];
    }
    // The lightest step (yellow) is too faint on white.
    VIRIDIS[(i * 6 / (n - 1)).min(6)]
}

/// Requirement facts from the manifest.
struct Requirement {
    min_pass_rate: f64,
    statistic: String,
    up_to: Option<(String, f64)>,
    passed: Option<bool>,
    holds_up_to: Option<f64>,
}

fn requirement(m: &Value) -> Option<Requirement> {
    let r = &m["requirement"];
    let min_pass_rate = r["min_pass_rate"].as_f64()?;
    Some(Requirement {
        min_pass_rate,
        statistic: r["statistic"].as_str().unwrap_or("observed").to_string(),
        up_to: r["up_to"]["field"]
            .as_str()
            .zip(r["up_to"]["value"].as_f64())
            .map(|(f, v)| (f.to_string(), v)),
        passed: r["passed"].as_bool(),
        holds_up_to: r["holds_up_to"].as_f64(),
    })
}

/// The figures of the report and the sensitivity ranking (most influential first).
pub fn campaign_figures(
    d: &CampaignData,
    opts: &ReportOptions,
) -> Result<(Vec<Figure>, Vec<Sensitivity>), PlotError> {
    let name = d.name();
    let runs_n = d.runs.height();
    let sub = format!(
        "campaign {name} · seed {} · {runs_n} runs · adcs-mc {}",
        d.manifest["seed"]
            .as_u64()
            .map(|s| s.to_string())
            .unwrap_or_else(|| "?".into()),
        d.manifest["tool_version"].as_str().unwrap_or("?")
    );
    let figure = |stem: &str, title: &str| {
        let mut f = Figure::new(stem, title);
        f.subtitle = Some(sub.clone());
        f
    };
    let xcol = d.x_column();
    let thr = d.base.criteria.final_rate_deg_s;
    let passed = bools(&d.runs, "passed");
    let mut figs = Vec::new();

    // 1. Pass rate with its interval and the requirement.
    {
        let mut f = figure(
            "pass_rate",
            "Pass rate against initial tumble rate, with its 95 % interval",
        );
        let s = &d.summary;
        let rate = f64s(s, "pass_rate");
        let lo = f64s(s, "pass_rate_ci95_low");
        let hi = f64s(s, "pass_rate_ci95_high");
        let x = match &xcol {
            Some(c) => f64s(s, c),
            None => (0..s.height()).map(|i| i as f64).collect(),
        };
        let mut p = Panel {
            x_label: Some(
                xcol.as_deref()
                    .map(pretty)
                    .unwrap_or_else(|| "grid point".into()),
            ),
            y_label: "Pass rate (%)".into(),
            y_range: Some((-2.0, 102.0)),
            ..Panel::default()
        };
        // Groups: the other grid columns' values.
        let others: Vec<String> = d
            .grid_columns()
            .into_iter()
            .filter(|c| Some(c) != xcol.as_ref())
            .collect();
        let keys: Vec<String> = (0..s.height())
            .map(|i| {
                others
                    .iter()
                    .map(|c| format!("{c} = {}", strings(s, c)[i]))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect();
        let mut groups: Vec<String> = Vec::new();
        for k in &keys {
            if !groups.contains(k) {
                groups.push(k.clone());
            }
        }
        for (gi, g) in groups.iter().enumerate() {
            let mut ix: Vec<usize> = (0..s.height()).filter(|i| keys[*i] == *g).collect();
            ix.sort_by(|a, b| x[*a].total_cmp(&x[*b]));
            let pick = |v: &[f64]| ix.iter().map(|i| v[*i]).collect::<Vec<f64>>();
            let color = if groups.len() == 1 {
                palette::BLUE
            } else {
                [
                    palette::BLUE,
                    palette::ORANGE,
                    palette::GREEN,
                    palette::PURPLE,
                    palette::BROWN,
                ][gi % 5]
            };
            let suffix = if g.is_empty() {
                String::new()
            } else {
                format!(" ({g})")
            };
            p.series.push(Series {
                name: format!("95 % interval (Wilson){suffix}"),
                color,
                alpha: 0.18,
                mark: Mark::Band {
                    lower: pct(&pick(&lo)),
                },
                x: pick(&x),
                y: pct(&pick(&hi)),
            });
            p.series.push(Series::line(
                format!("pass rate{suffix}"),
                color,
                2,
                pick(&x),
                pct(&pick(&rate)),
            ));
            p.series.push(
                Series::line("", color, 2, pick(&x), pct(&pick(&rate))).with_mark(Mark::Points(5)),
            );
        }
        match requirement(&d.manifest) {
            Some(r) => {
                let stat = if r.statistic == "wilson_lower95" {
                    "lower 95 % bound"
                } else {
                    "observed"
                };
                p.lines.push(RefLine {
                    horizontal: true,
                    value: 100.0 * r.min_pass_rate,
                    label: format!("requirement ≥ {} % ({stat})", num(100.0 * r.min_pass_rate)),
                    color: palette::LIMIT,
                    dashed: true,
                });
                if let Some((field, v)) = &r.up_to {
                    let _ = field;
                    p.lines.push(RefLine::event(
                        *v,
                        format!("requirement scope: up to {}", num(*v)),
                        palette::GREY,
                    ));
                    p.spans.push(Span {
                        x0: *v,
                        x1: f64::INFINITY,
                        label: "outside the requirement's scope".into(),
                        color: palette::SHADE,
                        alpha: 0.10,
                    });
                }
                p.notes.push(match r.passed {
                    Some(true) => "requirement PASSED".to_string(),
                    Some(false) => "requirement FAILED".to_string(),
                    None => "requirement not evaluated (partial result)".to_string(),
                });
                if let Some(h) = r.holds_up_to {
                    p.notes.push(format!("it holds up to {}", num(h)));
                }
            }
            None => p.notes.push("the campaign states no requirement".into()),
        }
        let runs = f64s(s, "runs");
        let per: Vec<String> = runs
            .iter()
            .filter(|v| v.is_finite())
            .map(|v| num(*v))
            .collect();
        let mut per_d = per.clone();
        per_d.dedup();
        p.notes.push(if per_d.len() == 1 {
            format!("{} runs per point", per_d[0])
        } else {
            format!("{} grid points", s.height())
        });
        let mut xs: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        if let (Some(a), Some(b)) = (xs.first(), xs.last()) {
            let gap = xs
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
            let pad = if gap.is_finite() { 0.3 * gap } else { 1.0 };
            p.x_range = Some((a - pad, b + pad));
        }
        if xcol.is_none() {
            p.x_ticks = Some(vec![(0.0, "all runs".into())]);
            p.x_range = Some((-1.0, s.height().max(1) as f64));
        }
        f.panels.push(p);
        figs.push(f);
    }

    // Initial rate per run, spread a little within each grid value so that runs at the
    // same value are told apart (deterministic, by replicate).
    let (xr, x_label) = match &xcol {
        Some(c) => {
            let v = f64s(&d.runs, c);
            let mut distinct: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            distinct.sort_by(f64::total_cmp);
            distinct.dedup();
            let spacing = distinct
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
            let spacing = if spacing.is_finite() { spacing } else { 1.0 };
            let rep = f64s(&d.runs, "replicate");
            let j: Vec<f64> = v
                .iter()
                .zip(&rep)
                .map(|(x, r)| {
                    let r = if r.is_finite() { *r } else { 0.0 };
                    x + spacing * 0.5 * ((r * 0.618_033_988_75).fract() - 0.5)
                })
                .collect();
            (j, format!("{} (runs spread within each value)", pretty(c)))
        }
        None => ((0..runs_n).map(|i| i as f64).collect(), "run".to_string()),
    };

    // 2. Final rate against initial rate.
    {
        let mut f = figure(
            "final_rate",
            "Final |ω| of every run against its initial rate",
        );
        let fr = f64s(&d.runs, "final_rate_deg_s");
        let mut p = Panel {
            x_label: Some(x_label.clone()),
            y_label: "Final |ω| (deg/s)".into(),
            y_scale: Scale::Log,
            ..Panel::default()
        };
        let split = |want: bool| -> (Vec<f64>, Vec<f64>) {
            (0..runs_n)
                .filter(|i| passed[*i] == want)
                .map(|i| (xr[i], fr[i]))
                .unzip()
        };
        let (px, py) = split(true);
        let (fx, fy) = split(false);
        let np = px.len();
        let nf = fx.len();
        p.series.push(Series {
            name: format!("passed ({np})"),
            color: palette::GREEN,
            alpha: 0.65,
            mark: Mark::Points(3),
            x: px,
            y: py,
        });
        p.series.push(Series {
            name: format!("failed ({nf})"),
            color: palette::RED,
            alpha: 0.75,
            mark: Mark::Points(3),
            x: fx,
            y: fy,
        });
        p.lines.push(RefLine {
            horizontal: true,
            value: thr,
            label: format!("criterion {} deg/s", num(thr)),
            color: palette::BLACK,
            dashed: true,
        });
        let missing = fr.iter().filter(|v| !(v.is_finite() && **v > 0.0)).count();
        if missing > 0 {
            p.notes.push(format!(
                "{missing} run(s) without a final rate (error or non-finite) not shown"
            ));
        }
        f.panels.push(p);
        figs.push(f);
    }

    // 3. Time to detumble: empirical CDF per rate band.
    {
        let mut f = figure(
            "detumble_time",
            "Time to detumble: share of runs below the criterion for good, per rate band",
        );
        let dt = f64s(&d.runs, "detumble_time_s");
        let xv = xcol
            .as_ref()
            .map(|c| f64s(&d.runs, c))
            .unwrap_or_else(|| vec![0.0; runs_n]);
        let mut distinct: Vec<f64> = xv.iter().copied().filter(|x| x.is_finite()).collect();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        // Bands: each grid value, or six equal-count groups when there are many.
        let band_of: Vec<Option<usize>> = if distinct.len() <= 8 {
            xv.iter()
                .map(|x| distinct.iter().position(|d| d == x))
                .collect()
        } else {
            bins(&xv, 6).0
        };
        let nb = band_of.iter().flatten().max().map_or(0, |m| m + 1);
        let t_end = d.duration_s() / 60.0;
        let mut p = Panel {
            x_label: Some("Time to detumble (min)".into()),
            y_label: "Runs detumbled (%)".into(),
            y_range: Some((-2.0, 102.0)),
            x_range: Some((0.0, t_end)),
            ..Panel::default()
        };
        for b in 0..nb {
            let members: Vec<usize> = (0..runs_n).filter(|i| band_of[*i] == Some(b)).collect();
            let n = members.len();
            if n == 0 {
                continue;
            }
            let mut t: Vec<f64> = members
                .iter()
                .map(|i| dt[*i] / 60.0)
                .filter(|x| x.is_finite())
                .collect();
            t.sort_by(f64::total_cmp);
            let (mut sx, mut sy) = (vec![0.0], vec![0.0]);
            for (k, v) in t.iter().enumerate() {
                sx.push(*v);
                sy.push(100.0 * k as f64 / n as f64);
                sx.push(*v);
                sy.push(100.0 * (k + 1) as f64 / n as f64);
            }
            sx.push(t_end);
            sy.push(100.0 * t.len() as f64 / n as f64);
            let vals: Vec<f64> = members.iter().map(|i| xv[*i]).collect();
            let (lo, hi) = vals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), v| {
                    (a.min(*v), c.max(*v))
                });
            let unit = xcol
                .as_deref()
                .map(|c| if c.ends_with("deg_s") { " deg/s" } else { "" })
                .unwrap_or("");
            let band = if xcol.is_none() {
                "all runs".to_string()
            } else if lo == hi {
                format!("{}{unit}", num(lo))
            } else {
                format!("{}-{}{unit}", num(lo), num(hi))
            };
            let share = 100.0 * t.len() as f64 / n as f64;
            p.series.push(Series::line(
                format!("{band}: {share:.0} % of {n}"),
                ramp(b, nb),
                2,
                sx,
                sy,
            ));
        }
        p.notes.push(
            "a run that never stays below the criterion keeps its band's curve under 100 %".into(),
        );
        f.panels.push(p);
        figs.push(f);
    }

    // 4. Sensitivity to each dispersed input.
    let mut ranking = Vec::new();
    {
        let g = f64s(&d.runs, "grid_point");
        // Grid points with both outcomes.
        let mut mixed: Vec<f64> = Vec::new();
        let mut seen: Vec<(f64, bool, bool)> = Vec::new();
        for i in 0..runs_n {
            match seen.iter_mut().find(|s| s.0 == g[i]) {
                Some(s) => {
                    s.1 |= passed[i];
                    s.2 |= !passed[i];
                }
                None => seen.push((g[i], passed[i], !passed[i])),
            }
        }
        for s in &seen {
            if s.1 && s.2 {
                mixed.push(s.0);
            }
        }
        let use_run: Vec<bool> = if mixed.is_empty() {
            vec![true; runs_n]
        } else {
            g.iter().map(|v| mixed.contains(v)).collect()
        };
        let used = use_run.iter().filter(|u| **u).count();
        let used_pass = (0..runs_n).filter(|i| use_run[*i] && passed[*i]).count();
        // Bins of at least about ten runs: k = sqrt(n) / 2, from 2 to 6.
        let k = ((used as f64).sqrt() / 2.0).round().clamp(2.0, 6.0) as usize;
        for c in d.input_columns() {
            if let Some(s) = sensitivity(&c, &f64s(&d.runs, &c), &passed, &use_run, k) {
                ranking.push(s);
            }
        }
        ranking.sort_by(|a, b| {
            a.p.total_cmp(&b.p)
                .then(b.chi2.total_cmp(&a.chi2))
                .then(a.column.cmp(&b.column))
        });
        let scope = if mixed.is_empty() {
            if used_pass == used {
                "every run passed: no failure to attribute".to_string()
            } else if used_pass == 0 {
                "every run failed: no input separates passes from failures".to_string()
            } else {
                format!("all {used} runs")
            }
        } else {
            format!(
                "the {used} runs at the {} grid point(s) with both passes and failures",
                mixed.len()
            )
        };
        let mut f = figure(
            "sensitivity",
            "Sensitivity: pass rate against each dispersed input, most influential first",
        );
        f.subtitle = Some(format!(
            "{sub} · {scope} · dots: pass rate in equal-count bins with 95 % intervals; dashed: their overall pass rate"
        ));
        f.width = 1600;
        f.columns = 4;
        f.height = SENSITIVITY_ROW_PX
            * ranking
                .len()
                .clamp(1, opts.max_sensitivity_panels.max(1))
                .div_ceil(4) as u32
            + 100;
        f.legend = Legend::None;
        let overall = if used > 0 {
            100.0 * used_pass as f64 / used as f64
        } else {
            f64::NAN
        };
        for s in ranking.iter().take(opts.max_sensitivity_panels.max(1)) {
            let title = if s.p.is_finite() {
                format!("{} · p {}", pretty(&s.column), p_text(s.p))
            } else {
                pretty(&s.column)
            };
            let mut p = Panel {
                title: Some(title),
                y_label: "Pass rate (%)".into(),
                y_range: Some((-2.0, 102.0)),
                x_tick_target: Some(4),
                ..Panel::default()
            };
            p.series.push(Series {
                name: String::new(),
                color: palette::BLUE,
                alpha: 1.0,
                mark: Mark::ErrorBars {
                    lower: pct(&s.lo),
                    upper: pct(&s.hi),
                },
                x: s.centre.clone(),
                y: pct(&s.rates()),
            });
            p.series.push(Series::line(
                "",
                lighten(palette::BLUE, 0.3),
                1,
                s.centre.clone(),
                pct(&s.rates()),
            ));
            p.series.push(
                Series::line("", palette::BLUE, 1, s.centre.clone(), pct(&s.rates()))
                    .with_mark(Mark::Points(4)),
            );
            p.lines.push(RefLine {
                horizontal: true,
                value: overall,
                label: String::new(),
                color: palette::GREY,
                dashed: true,
            });
            f.panels.push(p);
        }
        if f.panels.is_empty() {
            f.panels.push(Panel {
                y_label: "Pass rate (%)".into(),
                notes: vec!["this campaign disperses no input".into()],
                ..Panel::default()
            });
            f.columns = 1;
        }
        f.row_weights = Vec::new();
        figs.push(f);
    }

    // 5. Tracking campaigns.
    if d.tracks() {
        let mut f = figure(
            "pointing_error",
            "Steady pointing error over the runs (from tracking start + settle time)",
        );
        let mean = f64s(&d.runs, "pointing_err_mean_deg");
        let max = f64s(&d.runs, "pointing_err_max_deg");
        let sorted = |v: &[f64]| {
            let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            s.sort_by(f64::total_cmp);
            let n = s.len();
            let x: Vec<f64> = (0..n)
                .map(|i| 100.0 * (i as f64 + 0.5) / n as f64)
                .collect();
            (x, s)
        };
        let (mx, my) = sorted(&mean);
        let (xx, xy) = sorted(&max);
        let all: Vec<f64> = my.iter().chain(&xy).copied().collect();
        let log = {
            let pos: Vec<f64> = all.iter().copied().filter(|v| *v > 0.0).collect();
            let lo = pos.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = pos.iter().copied().fold(0.0, f64::max);
            pos.len() > 1 && hi / lo > 100.0
        };
        let mut p = Panel {
            x_label: Some("Share of runs, sorted by error (%)".into()),
            y_label: "Steady pointing error (deg)".into(),
            y_scale: if log { Scale::Log } else { Scale::Linear },
            y_from_zero: true,
            x_range: Some((0.0, 100.0)),
            ..Panel::default()
        };
        p.series.push(Series::line(
            "mean over the window",
            palette::BLUE,
            2,
            mx.clone(),
            my,
        ));
        p.series.push(Series::line(
            "maximum over the window",
            palette::ORANGE,
            2,
            xx,
            xy,
        ));
        if let Some(r) = d.base.criteria.max_pointing_error_deg {
            p.lines
                .push(RefLine::limit(r, format!("requirement ≤ {} deg", num(r))));
        }
        let none = mean.iter().filter(|v| !v.is_finite()).count();
        if none > 0 {
            p.notes.push(format!("{none} of {runs_n} runs have no steady window (tracking never started or started too late)"));
        }
        f.panels.push(p);
        figs.push(f);

        let mut f = figure(
            "wheel_momentum",
            "Peak wheel momentum of every run against its limit",
        );
        let h: Vec<f64> = f64s(&d.runs, "wheel_peak_momentum_Nms")
            .iter()
            .map(|v| v * 1e3)
            .collect();
        let lim = d.base.actuators.wheels.max_momentum_nms * 1e3;
        let mut p = Panel {
            x_label: Some(x_label.clone()),
            y_label: "Peak wheel momentum (mN m s)".into(),
            y_from_zero: true,
            ..Panel::default()
        };
        let split = |want: bool| -> (Vec<f64>, Vec<f64>) {
            (0..runs_n)
                .filter(|i| passed[*i] == want)
                .map(|i| (xr[i], h[i]))
                .unzip()
        };
        let (px, py) = split(true);
        let (fx, fy) = split(false);
        let (np, nf) = (px.len(), fx.len());
        p.series.push(Series {
            name: format!("passed ({np})"),
            color: palette::GREEN,
            alpha: 0.65,
            mark: Mark::Points(3),
            x: px,
            y: py,
        });
        p.series.push(Series {
            name: format!("failed ({nf})"),
            color: palette::RED,
            alpha: 0.75,
            mark: Mark::Points(3),
            x: fx,
            y: fy,
        });
        p.lines.push(RefLine::limit(
            lim,
            format!("momentum limit {} mN m s", num(lim)),
        ));
        let over = h.iter().filter(|v| **v >= lim * (1.0 - 1e-9)).count();
        p.notes
            .push(format!("{over} of {runs_n} runs reach the limit"));
        f.panels.push(p);
        figs.push(f);
    }
    Ok((figs, ranking))
}

// ---------------------------------------------------------------------------------------
// Index

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline Markdown (`**bold**`, `` `code` ``) as HTML.
fn inline_html(s: &str) -> String {
    let e = esc(s);
    let mut out = String::new();
    let mut bold = false;
    let mut code = false;
    let mut rest = e.as_str();
    while !rest.is_empty() {
        if !code && rest.starts_with("**") {
            out.push_str(if bold { "</strong>" } else { "<strong>" });
            bold = !bold;
            rest = &rest[2..];
        } else if rest.starts_with('`') {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
            rest = &rest[1..];
        } else {
            let ch = rest.chars().next().unwrap_or(' ');
            out.push(ch);
            rest = &rest[ch.len_utf8()..];
        }
    }
    if code {
        out.push_str("</code>");
    }
    if bold {
        out.push_str("</strong>");
    }
    out
}

/// The subset of Markdown the index uses (headings, paragraphs, lists, pipe tables,
/// images, inline bold and code) as HTML, images embedded from `dir`.
fn markdown_html(md: &str, dir: &Path) -> String {
    let mut h = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].trim_end();
        if l.trim().is_empty() {
            i += 1;
        } else if let Some(rest) = l.strip_prefix('#') {
            let level = 1 + rest.chars().take_while(|c| *c == '#').count();
            let text = rest.trim_start_matches('#').trim();
            let _ = writeln!(h, "<h{level}>{}</h{level}>", inline_html(text));
            i += 1;
        } else if l.starts_with('|') {
            let mut rows: Vec<Vec<String>> = Vec::new();
            // Column alignment from the delimiter row ("---:" right, else left).
            let mut right: Vec<bool> = Vec::new();
            while i < lines.len() && lines[i].trim_start().starts_with('|') {
                let cells: Vec<String> = lines[i]
                    .trim()
                    .trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect();
                let delimiter = cells
                    .iter()
                    .all(|c| c.contains('-') && c.chars().all(|ch| ch == '-' || ch == ':'));
                if delimiter {
                    right = cells.iter().map(|c| c.ends_with(':')).collect();
                } else {
                    rows.push(cells);
                }
                i += 1;
            }
            h.push_str("<table>\n");
            for (r, row) in rows.iter().enumerate() {
                let tag = if r == 0 { "th" } else { "td" };
                h.push_str("<tr>");
                for (k, c) in row.iter().enumerate() {
                    let align = if right.get(k).copied().unwrap_or(false) {
                        " class=\"r\""
                    } else {
                        ""
                    };
                    let _ = write!(h, "<{tag}{align}>{}</{tag}>", inline_html(c));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</table>\n");
        } else if l.starts_with("- ") {
            h.push_str("<ul>\n");
            while i < lines.len() && lines[i].starts_with("- ") {
                let _ = writeln!(h, "<li>{}</li>", inline_html(&lines[i][2..]));
                i += 1;
            }
            h.push_str("</ul>\n");
        } else if let Some(img) = l.strip_prefix("![") {
            // ![alt](file)
            let (alt, file) = img
                .split_once("](")
                .map(|(a, f)| (a, f.trim_end_matches(')')))
                .unwrap_or(("", ""));
            match std::fs::read(dir.join(file)) {
                Ok(bytes) => {
                    let _ = writeln!(
                        h,
                        "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"></figure>",
                        esc(alt),
                        base64(&bytes)
                    );
                }
                Err(_) => {
                    let _ = writeln!(h, "<p>(missing image {})</p>", esc(file));
                }
            }
            i += 1;
        } else {
            let mut para = Vec::new();
            while i < lines.len()
                && !lines[i].trim().is_empty()
                && !lines[i].starts_with('#')
                && !lines[i].starts_with('|')
                && !lines[i].starts_with("- ")
                && !lines[i].starts_with("![")
            {
                para.push(lines[i].trim());
                i += 1;
            }
            let _ = writeln!(h, "<p>{}</p>", inline_html(&para.join(" ")));
        }
    }
    h
}

/// The robustness table and requirement line of `robustness.md` (its Markdown).
fn robustness_section(md: &str) -> String {
    let mut out = String::new();
    let mut in_table = false;
    for l in md.lines() {
        if l.starts_with('|') {
            out.push_str(l);
            out.push('\n');
            in_table = true;
        } else if l.starts_with("Requirement:") {
            if in_table {
                out.push('\n');
            }
            out.push_str(l);
            out.push_str("\n\n");
            in_table = false;
        } else if in_table {
            out.push('\n');
            in_table = false;
        }
    }
    if in_table {
        out.push('\n');
    }
    out
}

fn index_md(d: &CampaignData, figs: &[Figure], ranking: &[Sensitivity]) -> String {
    let m = &d.manifest;
    let mut s = String::new();
    let _ = writeln!(s, "# Campaign report: {}\n", d.name());
    if let Some(desc) = d.campaign["description"].as_str().filter(|x| !x.is_empty()) {
        let _ = writeln!(s, "{desc}\n");
    }
    let wall = m["total_wall_time_s"]
        .as_f64()
        .or(m["wall_time_s"].as_f64());
    let res = &m["results"];
    let _ = writeln!(s, "| fact | value |\n|---|---|");
    let rows: Vec<(&str, String)> = vec![
        (
            "campaign file",
            m["campaign_file"]
                .as_str()
                .map(|c| format!("`{c}`"))
                .unwrap_or_default(),
        ),
        (
            "campaign SHA-256",
            m["campaign_sha256"]
                .as_str()
                .map(|c| format!("`{c}`"))
                .unwrap_or_default(),
        ),
        (
            "seed",
            m["seed"]
                .as_u64()
                .map(|v| v.to_string())
                .unwrap_or_default(),
        ),
        (
            "runs",
            format!(
                "{} ({} passed, {} failed; {} diverged, {} errors)",
                res["runs"].as_u64().unwrap_or(d.runs.height() as u64),
                res["passes"]
                    .as_u64()
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
                res["failures"]
                    .as_u64()
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
                res["diverged"]
                    .as_u64()
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
                res["errors"]
                    .as_u64()
                    .map(|v| v.to_string())
                    .unwrap_or_default()
            ),
        ),
        (
            "wall time",
            match wall {
                Some(w) => format!(
                    "{w:.1} s on {} thread(s)",
                    m["threads"]
                        .as_u64()
                        .map(|t| t.to_string())
                        .unwrap_or("?".into())
                ),
                None => String::new(),
            },
        ),
        (
            "tool version",
            m["tool_version"]
                .as_str()
                .map(|v| format!("adcs-mc {v}"))
                .unwrap_or_default(),
        ),
        ("machine", {
            let mc = &m["machine"];
            let mut parts = Vec::new();
            if let Some(c) = mc["cpu"].as_str() {
                parts.push(c.to_string());
            }
            if let Some(n) = mc["logical_cpus"].as_u64() {
                parts.push(format!("{n} logical CPUs"));
            }
            let os = [mc["os"].as_str(), mc["arch"].as_str()]
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>()
                .join(" ");
            if !os.is_empty() {
                parts.push(os);
            }
            parts.join(", ")
        }),
    ];
    for (k, v) in rows {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "## Robustness table\n");
    match &d.robustness_md {
        Some(md) => s.push_str(&robustness_section(md)),
        None => s.push_str("(no robustness.md in the campaign directory)\n\n"),
    }
    let _ = writeln!(s, "## Figures\n");
    for f in figs {
        let _ = writeln!(s, "### {}\n", f.title);
        let _ = writeln!(s, "{}\n", caption(&f.name));
        let _ = writeln!(s, "![{}]({}.png)\n", f.title, f.name);
    }
    let _ = writeln!(s, "## Sensitivity ranking\n");
    if ranking.is_empty() {
        let _ = writeln!(s, "No dispersed input.\n");
    } else {
        let _ = writeln!(
            s,
            "Chi-square test of equal pass rates across the bins of each input (the runs and bins of the sensitivity figure). \
             With {} inputs, about {:.1} would show p < 0.05 by chance alone.\n",
            ranking.len(),
            0.05 * ranking.len() as f64
        );
        let _ = writeln!(
            s,
            "| input | bins | chi-square | p | lowest bin pass rate | highest bin pass rate |\n|---|---:|---:|---:|---:|---:|"
        );
        for r in ranking {
            let rates = r.rates();
            let lo = rates.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = rates.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let _ = writeln!(
                s,
                "| `{}` | {} | {} | {} | {:.1} % | {:.1} % |",
                r.column,
                r.runs.len(),
                fmt_tick(r.chi2, 0.01),
                p_text(r.p).trim_start_matches("= "),
                100.0 * lo,
                100.0 * hi
            );
        }
        let _ = writeln!(s);
    }
    s
}

fn caption(stem: &str) -> &'static str {
    match stem {
        "pass_rate" => {
            "Observed pass rate per grid point (line and dots) with its 95 % Wilson interval (band) and the requirement (dashed red); the shaded region is outside the requirement's scope."
        }
        "final_rate" => {
            "Every run's final |ω| against its initial rate (runs at one grid value are spread sideways to be seen); green passed, red failed; the dashed line is the success criterion."
        }
        "detumble_time" => {
            "Empirical CDF of the time after which |ω| stays below the criterion, one curve per rate band; the legend gives the share of each band that detumbled by the end of the run."
        }
        "sensitivity" => {
            "Pass rate against each dispersed input in equal-count bins (dots, 95 % intervals), most influential first by a chi-square test; a flat row of dots at the dashed overall rate means the input does not matter."
        }
        "pointing_error" => {
            "Steady pointing error of the runs, sorted: the mean and the maximum over each run's statistics window, with the requirement."
        }
        "wheel_momentum" => {
            "Peak wheel momentum of every run against its initial rate, with the momentum limit."
        }
        _ => "",
    }
}

const HTML_HEAD: &str = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>{TITLE}</title>\n<style>\nbody{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1300px;margin:2em auto;padding:0 1em;color:#1e1e1e;line-height:1.45}\ntable{border-collapse:collapse;margin:1em 0;font-size:0.9em}\nth,td{border:1px solid #ccc;padding:4px 8px;text-align:left}\nth{background:#f0f0f0}\n.r{text-align:right}\nimg{max-width:100%;border:1px solid #ddd}\nfigure{margin:0.5em 0 2em 0}\ncode{font-size:0.9em;background:#f4f4f4;padding:0 3px}\n</style></head><body>\n";

/// Writes the report of the campaign in `dir` into `out` (default `dir/report`):
/// the figures, `index.md` and `index.html`; returns the files written.
pub fn write_report(
    dir: &Path,
    out: Option<&Path>,
    opts: &ReportOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    let d = CampaignData::load(dir)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join("report"));
    std::fs::create_dir_all(&out).map_err(io_err(&out))?;
    let (figs, ranking) = campaign_figures(&d, opts)?;
    // PNGs always (the HTML embeds them); SVGs too when asked.
    let fmt = match opts.format {
        Format::Png => Format::Png,
        Format::Svg | Format::Both => Format::Both,
    };
    let mut files = Vec::new();
    for f in &figs {
        files.extend(render(f, &out, fmt)?);
    }
    let md = index_md(&d, &figs, &ranking);
    let mdp = out.join("index.md");
    std::fs::write(&mdp, &md).map_err(io_err(&mdp))?;
    files.push(mdp);
    let mut html = HTML_HEAD.replace("{TITLE}", &esc(&format!("Campaign report: {}", d.name())));
    html.push_str(&markdown_html(&md, &out));
    html.push_str("</body></html>\n");
    let hp = out.join("index.html");
    std::fs::write(&hp, html).map_err(io_err(&hp))?;
    files.push(hp);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    /// Chi-square survival against tabulated critical values (p = 0.05 and 0.01).
    #[test]
    fn chi_square_tail() {
        for (x, df, p) in [
            (3.841458820694124, 1.0, 0.05),
            (11.070497693516351, 5.0, 0.05),
            (15.08627246938899, 5.0, 0.01),
            (2.0, 2.0, (-1.0f64).exp()),
        ] {
            let got = chi2_sf(x, df);
            assert!(
                (got - p).abs() < 1e-9,
                "chi2_sf({x}, {df}) = {got}, want {p}"
            );
        }
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }

    /// Wilson interval against R's prop.test(x, n, correct = FALSE)$conf.int.
    #[test]
    fn wilson_interval_values() {
        let (lo, hi) = wilson95(95, 100);
        assert!(
            (lo - 0.8882).abs() < 1e-4 && (hi - 0.9785).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson95(100, 100);
        assert!((lo - 0.9630).abs() < 1e-4 && hi == 1.0);
    }

    #[test]
    fn sensitivity_finds_a_planted_dependence() {
        // Pass when x < 0.3: the pass rate falls across the bins and p is tiny; y is noise.
        let n = 600;
        let x: Vec<f64> = (0..n).map(|i| ((i * 37) % n) as f64 / n as f64).collect();
        let y: Vec<f64> = (0..n).map(|i| ((i * 113) % n) as f64 / n as f64).collect();
        let passed: Vec<bool> = x.iter().map(|v| *v < 0.3).collect();
        let all = vec![true; n];
        let sx = sensitivity("x", &x, &passed, &all, 6).unwrap();
        let sy = sensitivity("y", &y, &passed, &all, 6).unwrap();
        assert_eq!(sx.runs.iter().sum::<u64>(), n as u64);
        assert!(sx.p < 1e-30, "{}", sx.p);
        assert!(sy.p > 0.01, "{}", sy.p);
        assert_eq!(sx.rates()[0], 1.0);
        assert_eq!(*sx.rates().last().unwrap(), 0.0);
        // Few distinct values: one bin per value.
        let z: Vec<f64> = (0..n).map(|i| (i % 3) as f64).collect();
        assert_eq!(
            sensitivity("z", &z, &passed, &all, 6).unwrap().runs.len(),
            3
        );
    }

    #[test]
    fn markdown_subset_to_html() {
        let h = markdown_html(
            "# T\n\nsome **bold** `c`\n\n| a | b |\n|---|---:|\n| 1 | <2 |\n\n- i\n",
            Path::new("."),
        );
        assert!(h.contains("<h1>T</h1>"));
        assert!(h.contains("<strong>bold</strong> <code>c</code>"));
        assert!(h.contains("<th>a</th><th class=\"r\">b</th>"));
        assert!(h.contains("<td class=\"r\">&lt;2</td>"));
        // An empty header row is a row, not the delimiter.
        let e = markdown_html("| | |\n|---|---|\n| k | v |\n", Path::new("."));
        assert_eq!(e.matches("<tr>").count(), 2);
        assert!(h.contains("<li>i</li>"));
    }
}
