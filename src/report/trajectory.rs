//! The figures of one run's time history (the Parquet file of `adcs-mc sim --out`):
//! the results section of a design review.
//!
//! | file | what it shows |
//! |---|---|
//! | `angular_velocity` | body rates, true and measured, per axis; \|ω\| on a log axis with the rate criterion |
//! | `magnetic_dipole` | applied dipole per axis with its saturation levels |
//! | `control_torque` | magnetorquer torque per axis and its magnitude |
//! | `disturbance_torques` | magnitude of each disturbance torque and of their sum, log axis |
//! | `reaction_wheels` | wheel momentum and wheel torque with their limits |
//! | `pointing_error` | Sun-pointing error, with the tracking start and statistics window |
//! | `determination_error` | attitude-determination error, log axis |
//! | `timeline` | control mode, eclipse and Sun-sensor visibility lanes over \|ω\| and pointing error |
//!
//! Eclipses are shaded on every time axis. Limits come from a [`Limits`], normally built
//! from the scenario of the run ([`Limits::from_scenario`]).

use super::PlotError;
use super::style::{
    DEFAULT_HEIGHT, DEFAULT_WIDTH, Figure, Format, Mark, Panel, RefLine, Scale, Series, Span,
    lighten, palette, render,
};
use crate::scenario::{self, Scenario, ScenarioError};
use crate::sim::parquet::{HISTORY_SCENARIO_KEY, read_history_metadata};
use crate::sim::record::{ECLIPSE_COLUMN, MODE_COLUMN, SUN_VISIBLE_COLUMN, group, name};
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// The limits drawn on the figures.
#[derive(Debug, Clone, PartialEq)]
#[allow(non_snake_case)]
pub struct Limits {
    /// Magnetorquer saturation per axis, A m^2.
    pub max_dipole_Am2: [f64; 3],
    /// Wheel torque limit, N m.
    pub wheel_max_torque_Nm: f64,
    /// Wheel momentum limit, N m s.
    pub wheel_max_momentum_Nms: f64,
    /// Whether a fourth (skewed) wheel is fitted.
    pub skewed_fourth_wheel: bool,
    /// Detumbling success criterion on the final |ω|, deg/s.
    pub rate_criterion_deg_s: f64,
    /// Optional tracking criterion on the steady pointing error, deg.
    pub max_pointing_error_deg: Option<f64>,
    /// Tracking statistics start this long after tracking begins, s.
    pub tracking_settle_s: f64,
}

impl Limits {
    /// The limits of a scenario (actuators and success criteria).
    pub fn from_scenario(s: &Scenario) -> Self {
        Self {
            max_dipole_Am2: s.actuators.magnetorquer.max_dipole_am2,
            wheel_max_torque_Nm: s.actuators.wheels.max_torque_nm,
            wheel_max_momentum_Nms: s.actuators.wheels.max_momentum_nms,
            skewed_fourth_wheel: s.actuators.wheels.skewed_fourth,
            rate_criterion_deg_s: s.criteria.final_rate_deg_s,
            max_pointing_error_deg: s.criteria.max_pointing_error_deg,
            tracking_settle_s: s.criteria.tracking_settle_s,
        }
    }
}

impl Default for Limits {
    /// The reference scenario's limits.
    fn default() -> Self {
        Self::from_scenario(&Scenario::default())
    }
}

/// How to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    pub format: Format,
    /// Figure size, px.
    pub width: u32,
    pub height: u32,
    /// A line under each title naming the run (e.g. the file and where the limits came
    /// from); the sample count and time span are appended.
    pub subtitle: Option<String>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            format: Format::Png,
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            subtitle: None,
        }
    }
}

impl PlotOptions {
    fn check(&self) -> Result<(), PlotError> {
        if !(400..=8000).contains(&self.width) || !(300..=8000).contains(&self.height) {
            return Err(PlotError::Option(format!(
                "figure size {}x{} px: expected a width of 400-8000 and a height of 300-8000",
                self.width, self.height
            )));
        }
        Ok(())
    }
}

/// Draws every figure of a time history into `out` (created if needed); returns the
/// files written, figure by figure.
pub fn plot_trajectory(
    df: &DataFrame,
    limits: &Limits,
    out: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, PlotError> {
    opts.check()?;
    let figs = trajectory_figures(df, limits, opts)?;
    std::fs::create_dir_all(out).map_err(|source| PlotError::Io {
        path: out.display().to_string(),
        source,
    })?;
    let mut files = Vec::new();
    for f in &figs {
        files.extend(render(f, out, opts.format)?);
    }
    Ok(files)
}

/// A time history read for plotting, with the scenario it carries.
#[derive(Debug, Clone)]
pub struct History {
    pub frame: DataFrame,
    /// The run's resolved scenario from the file's metadata (None for a history written
    /// before histories carried it).
    pub scenario: Option<Scenario>,
}

/// What `plot` reads.
const HISTORY_EXPECTED: &str =
    "a time history written by `adcs-mc sim --out` or `adcs-mc rerun --out`";

/// Reads a time history and the scenario in its metadata. A file that is not Parquet,
/// has no `t_s` column, or carries an unreadable scenario is refused as bad input.
pub fn read_history(path: &Path) -> Result<History, PlotError> {
    let frame = super::read_input_frame(path, HISTORY_EXPECTED)?;
    if frame.column(name::t_s).is_err() {
        return Err(PlotError::NotHistory {
            path: path.display().to_string(),
            reason: format!("no column `{}`", name::t_s),
        });
    }
    let meta = read_history_metadata(path)?;
    let scenario = match meta.scenario_json {
        Some(text) => Some(
            scenario::from_json_str(&text).map_err(|e| PlotError::NotHistory {
                path: path.display().to_string(),
                reason: format!("its `{HISTORY_SCENARIO_KEY}` metadata is not a scenario: {e}"),
            })?,
        ),
        None => None,
    };
    Ok(History { frame, scenario })
}

/// The scenario `s` with `--set` overrides applied and validated, as `sim` applies them
/// (for `plot --set` on a history that carries its scenario).
pub fn with_overrides(s: &Scenario, sets: &[String]) -> Result<Scenario, ScenarioError> {
    if sets.is_empty() {
        return Ok(s.clone());
    }
    let mut s = s.clone();
    for set in sets {
        crate::scenario::setters::apply_override(&mut s, set)?;
    }
    s.validate()?;
    Ok(s)
}

/// Names of the figures [`plot_trajectory`] writes, in order (file stems).
pub const FIGURES: [&str; 8] = [
    "angular_velocity",
    "magnetic_dipole",
    "control_torque",
    "disturbance_torques",
    "reaction_wheels",
    "pointing_error",
    "determination_error",
    "timeline",
];

// ---------------------------------------------------------------------------------------
// Reading the table

/// The columns of a time history as plain vectors; a missing column reads as `None`.
struct Table<'a> {
    df: &'a DataFrame,
}

impl Table<'_> {
    fn num(&self, name: &str) -> Result<Option<Vec<f64>>, PlotError> {
        let Ok(c) = self.df.column(name) else {
            return Ok(None);
        };
        let err = |e: PolarsError| PlotError::Column {
            column: name.into(),
            message: e.to_string(),
        };
        let c = c.cast(&DataType::Float64).map_err(err)?;
        let ca = c.f64().map_err(err)?;
        Ok(Some(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect()))
    }

    /// A numeric column, NaN where missing.
    fn num_or_nan(&self, name: &str) -> Result<Vec<f64>, PlotError> {
        Ok(self
            .num(name)?
            .unwrap_or_else(|| vec![f64::NAN; self.df.height()]))
    }

    fn flags(&self, name: &str) -> Result<Option<Vec<bool>>, PlotError> {
        let Ok(c) = self.df.column(name) else {
            return Ok(None);
        };
        let err = |e: PolarsError| PlotError::Column {
            column: name.into(),
            message: e.to_string(),
        };
        let ca = c.bool().map_err(err)?;
        Ok(Some(ca.iter().map(|v| v.unwrap_or(false)).collect()))
    }

    fn strings(&self, name: &str) -> Result<Option<Vec<String>>, PlotError> {
        let Ok(c) = self.df.column(name) else {
            return Ok(None);
        };
        let err = |e: PolarsError| PlotError::Column {
            column: name.into(),
            message: e.to_string(),
        };
        let ca = c.str().map_err(err)?;
        Ok(Some(
            ca.iter().map(|v| v.unwrap_or("").to_string()).collect(),
        ))
    }
}

/// What is wrong with a column for plotting, in words (None: it has data).
fn missing_note(label: &str, column: &str, present: bool, v: &[f64]) -> Option<String> {
    if !present {
        Some(format!("{label}: no column {column} in this file"))
    } else if v.is_empty() {
        Some(format!("{label}: the file has no samples"))
    } else if v.iter().all(|x| !x.is_finite()) {
        Some(format!("{label}: NaN in every sample ({column})"))
    } else {
        None
    }
}

fn all_zero(v: &[f64]) -> bool {
    v.iter().any(|x| x.is_finite()) && v.iter().filter(|x| x.is_finite()).all(|x| *x == 0.0)
}

fn norm3(a: &[f64], b: &[f64], c: &[f64]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .zip(c)
        .map(|((x, y), z)| (x * x + y * y + z * z).sqrt())
        .collect()
}

fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

/// Maximum of the finite values (NaN if none).
fn finite_max(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NAN, f64::max)
}

/// A short number for notes: 4 significant digits.
fn num_text(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    let a = x.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        let s = format!("{x:.3e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim(m.to_string())),
            None => s,
        }
    } else {
        let d = if a == 0.0 {
            0
        } else {
            (3 - a.log10().floor() as i32).clamp(0, 6) as usize
        };
        trim(format!("{x:.d$}"))
    }
}

/// Unit of the time axis, chosen from the span of the run.
#[derive(Debug, Clone, Copy)]
struct TimeUnit {
    per_s: f64,
    name: &'static str,
}

impl TimeUnit {
    fn for_span(span_s: f64) -> Self {
        if span_s <= 1800.0 {
            Self {
                per_s: 1.0,
                name: "s",
            }
        } else if span_s <= 6.0 * 3600.0 {
            Self {
                per_s: 1.0 / 60.0,
                name: "min",
            }
        } else {
            Self {
                per_s: 1.0 / 3600.0,
                name: "h",
            }
        }
    }

    fn text(&self, t_s: f64) -> String {
        format!("{} {}", num_text(t_s * self.per_s), self.name)
    }
}

/// Intervals where `flag` holds, as [t_start, t_end] with t_end the time of the first
/// sample after the interval (or the last sample).
fn intervals(t: &[f64], flag: &[bool]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, f) in flag.iter().enumerate().take(t.len()) {
        match (start, *f) {
            (None, true) => start = Some(t[i]),
            (Some(s), false) => {
                out.push((s, t[i]));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(last)) = (start, t.last()) {
        out.push((s, *last));
    }
    out
}

/// Everything the figure builders share.
struct Ctx {
    /// Time in the axis unit.
    t: Vec<f64>,
    unit: TimeUnit,
    range: (f64, f64),
    eclipse: Vec<Span>,
    /// Start of Sun tracking after a hand-over (axis unit), if the mode changes to it.
    track_start: Option<f64>,
    /// Whether the run tracks the Sun at all.
    tracks: bool,
    subtitle: Option<String>,
    width: u32,
    height: u32,
}

impl Ctx {
    /// A time on the axis as text ("t = 50.33 min"; seconds when early).
    fn when(&self, t_axis: f64) -> String {
        let s = t_axis / self.unit.per_s;
        if s < 120.0 {
            format!("t = {} s", num_text(s))
        } else {
            format!("t = {} {}", num_text(t_axis), self.unit.name)
        }
    }

    fn time_label(&self) -> String {
        format!("Time since start ({})", self.unit.name)
    }

    /// An empty time-history panel with the eclipse shading and the tracking start.
    fn panel(&self, y_label: &str) -> Panel {
        let mut p = Panel {
            y_label: y_label.into(),
            x_range: Some(self.range),
            spans: self.eclipse.clone(),
            ..Panel::default()
        };
        if let Some(ts) = self.track_start {
            p.lines
                .push(RefLine::event(ts, "Sun tracking starts", palette::BLUE));
        }
        p
    }

    fn figure(&self, name: &str, title: &str) -> Figure {
        let mut f = Figure::new(name, title);
        f.subtitle = self.subtitle.clone();
        f.width = self.width;
        f.height = self.height;
        f
    }

    fn line(
        &self,
        name: &str,
        color: plotters::style::RGBColor,
        width: u32,
        y: Vec<f64>,
    ) -> Series {
        Series::line(name, color, width, self.t.clone(), y)
    }
}

/// Log scale when the positive values span more than two decades (1st to 99th
/// percentile), linear otherwise.
fn scale_for(v: &[f64]) -> Scale {
    let mut p: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    if p.len() < 2 {
        return Scale::Linear;
    }
    p.sort_by(f64::total_cmp);
    let lo = p[p.len() / 100];
    let hi = p[p.len() - 1 - p.len() / 100];
    if hi / lo > 100.0 {
        Scale::Log
    } else {
        Scale::Linear
    }
}

/// The figures of a time history, as data (see [`plot_trajectory`] to write them).
pub fn trajectory_figures(
    df: &DataFrame,
    limits: &Limits,
    opts: &PlotOptions,
) -> Result<Vec<Figure>, PlotError> {
    let tb = Table { df };
    let t_s = tb.num(name::t_s)?.ok_or_else(|| PlotError::MissingColumn {
        what: "time history".into(),
        column: name::t_s.into(),
    })?;
    let t0 = t_s.iter().copied().find(|x| x.is_finite()).unwrap_or(0.0);
    let t1 = t_s
        .iter()
        .copied()
        .rev()
        .find(|x| x.is_finite())
        .unwrap_or(t0);
    let unit = TimeUnit::for_span(t1 - t0);
    let t: Vec<f64> = scaled(&t_s, unit.per_s);
    let range = if t1 > t0 {
        (t0 * unit.per_s, t1 * unit.per_s)
    } else {
        (t0 * unit.per_s, t0 * unit.per_s + 1.0)
    };

    let eclipse_flags = tb.flags(ECLIPSE_COLUMN)?;
    let eclipse: Vec<Span> = eclipse_flags
        .as_deref()
        .map(|f| intervals(&t, f))
        .unwrap_or_default()
        .into_iter()
        .map(|(a, b)| Span {
            x0: a,
            x1: b,
            label: "eclipse".into(),
            color: palette::SHADE,
            alpha: 0.16,
        })
        .collect();
    let mode = tb.strings(MODE_COLUMN)?;
    let first_track = mode
        .as_ref()
        .and_then(|m| m.iter().position(|s| s == "track"));
    let tracks = first_track.is_some();
    let track_start = first_track.filter(|i| *i > 0).map(|i| t[i]);

    let span_text = format!(
        "{} samples, {} to {}",
        df.height(),
        unit.text(t0),
        unit.text(t1)
    );
    let subtitle = Some(match &opts.subtitle {
        Some(s) => format!("{s} · {span_text}"),
        None => span_text,
    });
    let ctx = Ctx {
        t,
        unit,
        range,
        eclipse,
        track_start,
        tracks,
        subtitle,
        width: opts.width,
        height: opts.height,
    };

    Ok(vec![
        angular_velocity(&tb, &ctx, limits)?,
        magnetic_dipole(&tb, &ctx, limits)?,
        control_torque(&tb, &ctx)?,
        disturbance_torques(&tb, &ctx)?,
        reaction_wheels(&tb, &ctx, limits)?,
        pointing_error(&tb, &ctx, limits)?,
        determination_error(&tb, &ctx)?,
        timeline(&tb, &ctx, limits, mode.as_deref(), eclipse_flags.as_deref())?,
    ])
}

const AXIS: [&str; 3] = ["x", "y", "z"];

fn rate_panel(tb: &Table, ctx: &Ctx, limits: &Limits) -> Result<Panel, PlotError> {
    let rate = tb.num(name::rate_deg_s)?;
    let present = rate.is_some();
    let rate = match rate {
        Some(r) => r,
        None => {
            let c: Vec<Vec<f64>> = group::w_rad_s
                .iter()
                .map(|c| tb.num_or_nan(c))
                .collect::<Result<_, _>>()?;
            norm3(&c[0], &c[1], &c[2])
                .iter()
                .map(|x| x.to_degrees())
                .collect()
        }
    };
    let meas: Vec<Vec<f64>> = group::w_meas_rad_s
        .iter()
        .map(|c| tb.num_or_nan(c))
        .collect::<Result<_, _>>()?;
    let meas = scaled(
        &norm3(&meas[0], &meas[1], &meas[2]),
        180.0 / std::f64::consts::PI,
    );
    let mut p = ctx.panel("|ω| (deg/s)");
    p.y_scale = Scale::Log;
    p.series.push(
        ctx.line("|ω| measured (gyro)", palette::GREY, 1, meas)
            .with_alpha(0.8),
    );
    p.series
        .push(ctx.line("|ω| true", palette::BLACK, 2, rate.clone()));
    let thr = limits.rate_criterion_deg_s;
    p.lines.push(RefLine::limit(
        thr,
        format!("criterion {} deg/s", num_text(thr)),
    ));
    if let Some(n) = missing_note(
        "|ω|",
        name::rate_deg_s,
        present || rate.iter().any(|x| x.is_finite()),
        &rate,
    ) {
        p.notes.push(n);
    } else {
        let last = rate.iter().rposition(|x| x.is_finite()).unwrap_or(0);
        let final_rate = rate[last];
        // Time after which the sampled |ω| stays below the criterion.
        let above = rate[..=last].iter().rposition(|x| x.is_nan() || *x >= thr);
        match above {
            None => p.notes.push(format!(
                "below the criterion from the start; final |ω| {} deg/s",
                num_text(final_rate)
            )),
            Some(i) if i < last => {
                let tb_ = ctx.t[i + 1];
                p.lines.push(RefLine::event(
                    tb_,
                    "stays below the criterion",
                    palette::GREEN,
                ));
                p.notes.push(format!(
                    "below {} deg/s from {}; final |ω| {} deg/s",
                    num_text(thr),
                    ctx.when(tb_),
                    num_text(final_rate)
                ));
            }
            Some(_) => p.notes.push(format!(
                "final |ω| {} deg/s: above the criterion",
                num_text(final_rate)
            )),
        }
    }
    Ok(p)
}

fn angular_velocity(tb: &Table, ctx: &Ctx, limits: &Limits) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "angular_velocity",
        "Body angular velocity (true and measured)",
    );
    let mut a = ctx.panel("ω (deg/s)");
    let mut missing = Vec::new();
    for (i, ax) in AXIS.iter().enumerate() {
        let col = group::w_rad_s[i];
        let w = tb.num(col)?;
        let present = w.is_some();
        let w = scaled(
            &w.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]),
            180.0 / std::f64::consts::PI,
        );
        missing.extend(missing_note(&format!("ω {ax} true"), col, present, &w));
        let mcol = group::w_meas_rad_s[i];
        let m = tb.num(mcol)?;
        let mpresent = m.is_some();
        let m = scaled(
            &m.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]),
            180.0 / std::f64::consts::PI,
        );
        missing.extend(missing_note(
            &format!("ω {ax} measured"),
            mcol,
            mpresent,
            &m,
        ));
        a.series
            .push(ctx.line(&format!("ω {ax} true"), palette::AXES[i], 2, w));
        a.series.push(
            ctx.line(
                &format!("ω {ax} measured"),
                lighten(palette::AXES[i], 0.45),
                1,
                m,
            )
            .with_alpha(0.9),
        );
    }
    a.notes = missing;
    f.panels.push(a);
    let mut b = rate_panel(tb, ctx, limits)?;
    b.x_label = Some(ctx.time_label());
    f.panels.push(b);
    f.row_weights = vec![1, 1];
    Ok(f)
}

fn magnetic_dipole(tb: &Table, ctx: &Ctx, limits: &Limits) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "magnetic_dipole",
        "Magnetorquer dipole (applied) and saturation",
    );
    for (i, ax) in AXIS.iter().enumerate() {
        let col = group::m_Am2[i];
        let m = tb.num(col)?;
        let present = m.is_some();
        let m = m.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]);
        let lim = limits.max_dipole_Am2[i];
        let mut p = ctx.panel(&format!("m {ax} (A m²)"));
        if let Some(n) = missing_note(&format!("m {ax}"), col, present, &m) {
            p.notes.push(n);
        } else if all_zero(&m) {
            p.notes
                .push("magnetorquer idle: zero dipole in every sample".into());
        } else {
            let finite: Vec<f64> = m.iter().copied().filter(|x| x.is_finite()).collect();
            let sat = finite
                .iter()
                .filter(|x| x.abs() >= lim * (1.0 - 1e-9))
                .count();
            p.notes.push(format!(
                "at saturation in {:.0} % of samples; peak |m| {} A m²",
                100.0 * sat as f64 / finite.len() as f64,
                num_text(finite_max(&m.iter().map(|x| x.abs()).collect::<Vec<_>>()))
            ));
        }
        p.series
            .push(ctx.line(&format!("m {ax}"), palette::AXES[i], 1, m));
        let label = format!("saturation ±{} A m²", num_text(lim));
        p.lines.push(RefLine::limit(lim, label.clone()));
        p.lines.push(RefLine::limit(-lim, label));
        if i == 2 {
            p.x_label = Some(ctx.time_label());
        }
        f.panels.push(p);
    }
    Ok(f)
}

fn control_torque(tb: &Table, ctx: &Ctx) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "control_torque",
        "Control torque of the magnetorquers (m × B)",
    );
    let mut p = ctx.panel("τ magnetorquer (µN m)");
    let mut comps = Vec::new();
    let mut notes = Vec::new();
    for (i, ax) in AXIS.iter().enumerate() {
        let col = group::tau_mtq_Nm[i];
        let v = tb.num(col)?;
        let present = v.is_some();
        let v = scaled(&v.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]), 1e6);
        notes.extend(missing_note(&format!("τ {ax}"), col, present, &v));
        p.series
            .push(ctx.line(&format!("τ {ax}"), palette::AXES[i], 1, v.clone()));
        comps.push(v);
    }
    let mag = norm3(&comps[0], &comps[1], &comps[2]);
    if notes.is_empty() && all_zero(&mag) {
        notes.push("magnetorquers idle: zero torque in every sample".into());
    } else if notes.is_empty() {
        notes.push(format!("peak |τ| {} µN m", num_text(finite_max(&mag))));
    }
    p.series
        .push(ctx.line("|τ|", lighten(palette::BLACK, 0.3), 2, mag));
    p.notes = notes;
    p.x_label = Some(ctx.time_label());
    f.panels.push(p);
    Ok(f)
}

fn disturbance_torques(tb: &Table, ctx: &Ctx) -> Result<Figure, PlotError> {
    let mut f = ctx.figure("disturbance_torques", "Disturbance torques (magnitude)");
    let mut p = ctx.panel("|τ| (N m)");
    p.y_scale = Scale::Log;
    let kinds = [
        ("gg", group::tau_gg_Nm, "gravity gradient", palette::BLUE),
        (
            "drag",
            group::tau_drag_Nm,
            "aerodynamic drag",
            palette::ORANGE,
        ),
        (
            "srp",
            group::tau_srp_Nm,
            "solar radiation pressure",
            palette::GREEN,
        ),
        ("res", group::tau_res_Nm, "residual dipole", palette::PURPLE),
    ];
    let n = ctx.t.len();
    let mut sum = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut any = false;
    let mut zero_gaps = Vec::new();
    for (key, columns, name, color) in kinds {
        let mut c = Vec::new();
        let mut present = true;
        for col in columns {
            let v = tb.num(col)?;
            present &= v.is_some();
            c.push(v.unwrap_or_else(|| vec![f64::NAN; n]));
        }
        for (s, v) in sum.iter_mut().zip(&c) {
            s.iter_mut()
                .zip(v)
                .for_each(|(a, b)| *a += if b.is_finite() { *b } else { 0.0 });
        }
        let mag = norm3(&c[0], &c[1], &c[2]);
        let label = if let Some(n) = missing_note(name, &format!("tau_{key}_*_Nm"), present, &mag) {
            p.notes.push(n);
            format!("{name} (no data)")
        } else if all_zero(&mag) {
            p.notes
                .push(format!("{name}: zero in every sample (switched off)"));
            format!("{name} (zero)")
        } else {
            any = true;
            if mag.contains(&0.0) {
                zero_gaps.push(name);
            }
            name.to_string()
        };
        p.series.push(ctx.line(&label, color, 2, mag));
    }
    if !zero_gaps.is_empty() {
        p.notes.push(format!(
            "gaps: zero values cannot be drawn on a log axis ({} zero in some samples, e.g. in eclipse)",
            zero_gaps.join(", ")
        ));
    }
    if any {
        p.series.push(ctx.line(
            "sum of disturbances",
            lighten(palette::BLACK, 0.4),
            2,
            norm3(&sum[0], &sum[1], &sum[2]),
        ));
    }
    p.x_label = Some(ctx.time_label());
    f.panels.push(p);
    Ok(f)
}

fn reaction_wheels(tb: &Table, ctx: &Ctx, limits: &Limits) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "reaction_wheels",
        "Reaction wheels: momentum and torque against their limits",
    );
    let names = [
        "wheel 1 (x)",
        "wheel 2 (y)",
        "wheel 3 (z)",
        "wheel 4 (skewed)",
    ];
    let mut hp = ctx.panel("h wheel (mN m s)");
    let mut tp = ctx.panel("ḣ wheel torque (mN m)");
    let mut idle = true;
    let mut peak_h: f64 = f64::NAN;
    for (i, name) in names.iter().enumerate() {
        let h = tb.num(group::h_rw_Nms[i])?;
        let hd = tb.num(group::hdot_rw_Nm[i])?;
        let (hpres, hdpres) = (h.is_some(), hd.is_some());
        let h = scaled(&h.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]), 1e3);
        let hd = scaled(&hd.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]), 1e3);
        let used = |v: &[f64]| v.iter().any(|x| x.is_finite() && *x != 0.0);
        if i == 3 && !limits.skewed_fourth_wheel && !used(&h) && !used(&hd) {
            continue; // not fitted
        }
        if let Some(n) = missing_note(name, group::h_rw_Nms[i], hpres, &h) {
            hp.notes.push(n);
        }
        if let Some(n) = missing_note(name, group::hdot_rw_Nm[i], hdpres, &hd) {
            tp.notes.push(n);
        }
        idle &= !used(&h) && !used(&hd);
        peak_h = peak_h.max(finite_max(&h.iter().map(|x| x.abs()).collect::<Vec<_>>()));
        hp.series.push(ctx.line(name, palette::WHEELS[i], 2, h));
        tp.series.push(ctx.line(name, palette::WHEELS[i], 1, hd));
    }
    let hl = limits.wheel_max_momentum_Nms * 1e3;
    let tl = limits.wheel_max_torque_Nm * 1e3;
    let hlabel = format!("momentum limit ±{} mN m s", num_text(hl));
    hp.lines.extend([
        RefLine::limit(hl, hlabel.clone()),
        RefLine::limit(-hl, hlabel),
    ]);
    let tlabel = format!("torque limit ±{} mN m", num_text(tl));
    tp.lines.extend([
        RefLine::limit(tl, tlabel.clone()),
        RefLine::limit(-tl, tlabel),
    ]);
    if idle && hp.notes.is_empty() {
        hp.notes
            .push("wheels idle: zero momentum and torque in every sample".into());
    } else if hp.notes.is_empty() && peak_h.is_finite() {
        hp.notes.push(format!(
            "peak |h| {} mN m s ({:.0} % of the limit)",
            num_text(peak_h),
            100.0 * peak_h / hl
        ));
    }
    if !limits.skewed_fourth_wheel && hp.series.len() == 3 {
        tp.notes
            .push("three wheels fitted (no skewed fourth wheel)".into());
    }
    tp.x_label = Some(ctx.time_label());
    f.panels.push(hp);
    f.panels.push(tp);
    Ok(f)
}

fn pointing_panel(
    tb: &Table,
    ctx: &Ctx,
    limits: &Limits,
    with_stats: bool,
) -> Result<Panel, PlotError> {
    let v = tb.num(name::pointing_err_deg)?;
    let present = v.is_some();
    let v = v.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]);
    let mut p = ctx.panel("Pointing error (deg)");
    p.y_scale = scale_for(&v);
    p.y_from_zero = true;
    if let Some(n) = missing_note("pointing error", name::pointing_err_deg, present, &v) {
        p.notes.push(n);
    } else if !ctx.tracks {
        p.notes.push(
            "no Sun tracking in this run: angle from body +x to the Sun, not controlled".into(),
        );
    } else if with_stats {
        // Statistics window: tracking start + settle time to the end (sampled).
        let start =
            ctx.track_start.unwrap_or(ctx.range.0) + limits.tracking_settle_s * ctx.unit.per_s;
        let w: Vec<f64> = v
            .iter()
            .zip(&ctx.t)
            .filter(|(x, t)| **t >= start && x.is_finite())
            .map(|(x, _)| *x)
            .collect();
        if start < ctx.range.1 {
            p.lines.push(RefLine::event(
                start,
                "statistics window starts",
                palette::GREY,
            ));
        }
        if w.is_empty() {
            p.notes.push(
                "the run ends before the statistics window (tracking start + settle time)".into(),
            );
        } else {
            let mean = w.iter().sum::<f64>() / w.len() as f64;
            p.notes.push(format!(
                "in the window (samples): mean {} deg, max {} deg",
                num_text(mean),
                num_text(finite_max(&w))
            ));
        }
    }
    if let Some(m) = limits.max_pointing_error_deg {
        p.lines.push(RefLine::limit(
            m,
            format!("requirement {} deg", num_text(m)),
        ));
    }
    p.series
        .push(ctx.line("Sun-pointing error (body +x)", palette::BLUE, 2, v));
    Ok(p)
}

fn pointing_error(tb: &Table, ctx: &Ctx, limits: &Limits) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "pointing_error",
        "Sun-pointing error: angle between body +x and the Sun",
    );
    let mut p = pointing_panel(tb, ctx, limits, true)?;
    p.x_label = Some(ctx.time_label());
    f.panels.push(p);
    Ok(f)
}

fn determination_error(tb: &Table, ctx: &Ctx) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "determination_error",
        "Attitude-determination error (estimate against truth)",
    );
    let v = tb.num(name::det_err_deg)?;
    let present = v.is_some();
    let v = v.unwrap_or_else(|| vec![f64::NAN; ctx.t.len()]);
    let mut p = ctx.panel("Determination error (deg)");
    p.y_scale = if scale_for(&v) == Scale::Log || v.iter().all(|x| !x.is_finite()) {
        Scale::Log
    } else {
        Scale::Linear
    };
    p.y_from_zero = true;
    if let Some(sv) = tb.flags(SUN_VISIBLE_COLUMN)? {
        let eclipse = tb
            .flags(ECLIPSE_COLUMN)?
            .unwrap_or_else(|| vec![false; sv.len()]);
        let hidden: Vec<bool> = sv.iter().zip(&eclipse).map(|(s, e)| !s && !e).collect();
        p.spans
            .extend(intervals(&ctx.t, &hidden).into_iter().map(|(a, b)| Span {
                x0: a,
                x1: b,
                label: "Sun outside the sensor's view (sunlit)".into(),
                color: palette::OLIVE,
                alpha: 0.18,
            }));
    }
    if !present {
        p.notes.push("no column det_err_deg in this file".into());
    } else if v.iter().all(|x| !x.is_finite()) {
        p.notes
            .push("No attitude estimate in this run: det_err_deg is NaN in every sample".into());
    } else {
        if let Some(first) = v.iter().position(|x| x.is_finite()).filter(|i| *i > 0) {
            p.notes.push(format!(
                "no estimate before {} (first attitude fix)",
                ctx.when(ctx.t[first])
            ));
        }
        let fin: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        let rms = (fin.iter().map(|x| x * x).sum::<f64>() / fin.len() as f64).sqrt();
        p.notes.push(format!(
            "over the run (samples): RMS {} deg, max {} deg",
            num_text(rms),
            num_text(finite_max(&fin))
        ));
    }
    p.series
        .push(ctx.line("determination error", palette::PURPLE, 1, v));
    p.x_label = Some(ctx.time_label());
    f.panels.push(p);
    Ok(f)
}

fn timeline(
    tb: &Table,
    ctx: &Ctx,
    limits: &Limits,
    mode: Option<&[String]>,
    eclipse: Option<&[bool]>,
) -> Result<Figure, PlotError> {
    let mut f = ctx.figure(
        "timeline",
        "Timeline: control mode, eclipse and Sun visibility",
    );
    let mut lanes = Panel {
        y_label: String::new(),
        x_range: Some(ctx.range),
        y_range: Some((0.0, 3.0)),
        y_ticks: Some(vec![
            (0.5, "Sun sensor".into()),
            (1.5, "eclipse".into()),
            (2.5, "mode".into()),
        ]),
        ..Panel::default()
    };
    let lane = |series: &mut Vec<Series>, name: &str, color, y: f64, iv: Vec<(f64, f64)>| {
        let (x, x1): (Vec<f64>, Vec<f64>) = iv.into_iter().unzip();
        let n = x.len();
        series.push(Series {
            name: name.into(),
            color,
            alpha: 1.0,
            mark: Mark::Rects {
                x1,
                y1: vec![y + 0.35; n],
            },
            x,
            y: vec![y - 0.35; n],
        });
    };
    match mode {
        Some(m) => {
            let mut kinds: Vec<&str> = Vec::new();
            for s in m {
                if !kinds.contains(&s.as_str()) {
                    kinds.push(s);
                }
            }
            let colors = [
                palette::ORANGE,
                palette::BLUE,
                palette::GREEN,
                palette::PURPLE,
                palette::BROWN,
            ];
            for (k, kind) in kinds.iter().enumerate() {
                let color = match *kind {
                    "detumble" => palette::ORANGE,
                    "track" => palette::BLUE,
                    _ => colors[k % colors.len()],
                };
                let flag: Vec<bool> = m.iter().map(|s| s == kind).collect();
                let label = match *kind {
                    "detumble" => "detumbling (magnetorquers)".to_string(),
                    "track" => "Sun tracking (wheels)".to_string(),
                    other => format!("mode: {other}"),
                };
                lane(
                    &mut lanes.series,
                    &label,
                    color,
                    2.5,
                    intervals(&ctx.t, &flag),
                );
            }
        }
        None => lanes.notes.push("no column mode in this file".into()),
    }
    match eclipse {
        Some(e) => lane(
            &mut lanes.series,
            "eclipse",
            palette::SHADE,
            1.5,
            intervals(&ctx.t, e),
        ),
        None => lanes.notes.push("no column eclipse in this file".into()),
    }
    match tb.flags(SUN_VISIBLE_COLUMN)? {
        Some(s) => lane(
            &mut lanes.series,
            "Sun in the sensor's view",
            palette::OLIVE,
            0.5,
            intervals(&ctx.t, &s),
        ),
        None => lanes
            .notes
            .push("no column sun_visible in this file".into()),
    }
    if let Some(ts) = ctx.track_start {
        lanes
            .lines
            .push(RefLine::event(ts, "Sun tracking starts", palette::BLUE));
    }
    f.panels.push(lanes);
    let mut r = rate_panel(tb, ctx, limits)?;
    r.notes.clear();
    f.panels.push(r);
    let mut p = pointing_panel(tb, ctx, limits, false)?;
    p.notes.clear();
    p.x_label = Some(ctx.time_label());
    f.panels.push(p);
    f.row_weights = vec![2, 3, 3];
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_of_flags() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(
            intervals(&t, &[false, true, true, false, true]),
            vec![(1.0, 3.0), (4.0, 4.0)]
        );
        assert_eq!(intervals(&t, &[true; 5]), vec![(0.0, 4.0)]);
        assert!(intervals(&t, &[false; 5]).is_empty());
    }

    #[test]
    fn time_unit_follows_span() {
        assert_eq!(TimeUnit::for_span(600.0).name, "s");
        assert_eq!(TimeUnit::for_span(5801.3).name, "min");
        assert_eq!(TimeUnit::for_span(86400.0).name, "h");
    }

    #[test]
    fn limits_follow_the_scenario() {
        let l = Limits::default();
        assert_eq!(l.max_dipole_Am2, [0.31, 0.31, 0.34]);
        assert_eq!(
            (l.wheel_max_torque_Nm, l.wheel_max_momentum_Nms),
            (4.5e-3, 57e-3)
        );
        assert_eq!(l.rate_criterion_deg_s, 0.5);
    }

    #[test]
    fn note_numbers() {
        assert_eq!(num_text(0.5), "0.5");
        assert_eq!(num_text(57.0), "57");
        assert_eq!(num_text(0.10743), "0.1074");
        assert_eq!(num_text(50.333), "50.33");
        assert_eq!(num_text(4.5e-7), "4.5e-7");
        assert_eq!(num_text(f64::NAN), "n/a");
    }

    #[test]
    fn log_scale_only_when_it_helps() {
        assert_eq!(scale_for(&[1.0, 2.0, 3.0]), Scale::Linear);
        let v: Vec<f64> = (0..1000).map(|i| 10f64.powf(-(i as f64) / 200.0)).collect();
        assert_eq!(scale_for(&v), Scale::Log);
    }
}
