//! The `search` figure of the output of `adcs-mc search` (`search.json`): how the search
//! went, batch by batch, and where it ended. Every run at its batch (runs of a batch
//! spread sideways in run order), passed and failed as on the other scatter figures, with
//! the estimate of x_R after each batch and its one-sided lower bound, and the final
//! estimate and lower bound as horizontal lines.
//!
//! The fitted curve against the rate is the pass-rate figure's (a search's rate is the
//! campaign's one grid axis, its values the search's lattice): for a search it draws the
//! many rates with few runs each as dots of a few sizes by their runs, without the line
//! and per-rate band of a grid, and the search's final estimate and lower bound as
//! vertical lines ([`push_sized_dots`], [`search_lines`]).

use super::context::{FigureContext, push_pass_fail};
use super::data::f64s;
use super::labels::{pretty, sig3};
use crate::report::style::{Figure, Legend, Mark, Panel, RefLine, Series, lighten, palette};
use crate::stats::{percent, short};
use plotters::style::RGBColor;
use serde_json::Value;

/// One batch of `history`.
#[derive(Debug, Clone, PartialEq)]
struct Step {
    batch: f64,
    first_run: f64,
    runs: f64,
    phase: String,
    /// x_R after the batch (NaN: no estimate).
    estimate: f64,
    /// Its one-sided lower bound (NaN: none).
    lower: f64,
}

fn opt(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn history(s: &Value) -> Vec<Step> {
    s["history"]
        .as_array()
        .map(|a| {
            a.iter()
                .enumerate()
                .map(|(i, h)| Step {
                    batch: h["batch"].as_f64().unwrap_or(i as f64),
                    first_run: opt(&h["first_run"]),
                    runs: opt(&h["runs"]),
                    phase: h["phase"].as_str().unwrap_or("").to_string(),
                    estimate: opt(&h["estimate"]),
                    lower: opt(&h["lower_bound"]),
                })
                .collect()
        })
        .unwrap_or_default()
}

/// "spread 0 · bracket 1-2 · optimal 3-29": the phases over the batches.
fn phases(h: &[Step]) -> String {
    let mut parts: Vec<(String, f64, f64)> = Vec::new();
    for st in h.iter().filter(|st| !st.phase.is_empty()) {
        match parts.last_mut() {
            Some(p) if p.0 == st.phase => p.2 = st.batch,
            _ => parts.push((st.phase.clone(), st.batch, st.batch)),
        }
    }
    parts
        .iter()
        .map(|(ph, a, b)| {
            if a == b {
                format!("{ph} {a}")
            } else {
                format!("{ph} {a}-{b}")
            }
        })
        .collect::<Vec<_>>()
        .join(" · ")
}

/// Each run's batch: the `batch` column, or (a table without it) from the history's
/// run ranges by `run_id`.
fn run_batches(cx: &FigureContext, h: &[Step]) -> Vec<f64> {
    let runs = &cx.d.runs;
    if runs.column("batch").is_ok() {
        return f64s(runs, "batch");
    }
    let id = f64s(runs, crate::campaign::tables::col::RUN_ID);
    id.iter()
        .map(|r| {
            h.iter()
                .find(|st| *r >= st.first_run && *r < st.first_run + st.runs)
                .map_or(f64::NAN, |st| st.batch)
        })
        .collect()
}

/// Runs of one batch spread over ±0.35 around its index, in run order.
fn spread(cx: &FigureContext, batch: &[f64]) -> Vec<f64> {
    let id = f64s(&cx.d.runs, crate::campaign::tables::col::RUN_ID);
    let key = |i: usize| if id[i].is_finite() { id[i] } else { i as f64 };
    let mut order: Vec<usize> = (0..batch.len()).collect();
    order.sort_by(|a, b| {
        batch[*a]
            .total_cmp(&batch[*b])
            .then(key(*a).total_cmp(&key(*b)))
    });
    let mut x = vec![f64::NAN; batch.len()];
    let mut i = 0;
    while i < order.len() {
        let b = batch[order[i]];
        let mut e = i;
        while e < order.len() && batch[order[e]].total_cmp(&b).is_eq() {
            e += 1;
        }
        let n = (e - i) as f64;
        for (j, r) in order[i..e].iter().enumerate() {
            x[*r] = b + 0.7 * ((j as f64 + 0.5) / n - 0.5);
        }
        i = e;
    }
    x
}

/// The search figure of a directory with `search.json` (`s`).
pub(super) fn search_figure(cx: &FigureContext, s: &Value) -> Figure {
    let d = cx.d;
    let field = s["field"].as_str().unwrap_or("?");
    let column = field.replace('.', "_");
    let rel = s["reliability"].as_f64().unwrap_or(f64::NAN);
    let conf = s["confidence"].as_f64().unwrap_or(0.95);
    let xr_name = format!("x_{}", short(rel));
    let estimate = opt(&s["estimate"]);
    let lower = opt(&s["lower_bound"]);
    let upper = opt(&s["upper_bound"]);
    let (from, to) = (opt(&s["from"]), opt(&s["to"]));
    let h = history(s);
    let mut f = cx.figure("search", &format!("Search for {xr_name} of {field}"));
    f.legend = Legend::Right(360);
    let est_color = palette::BLUE;
    let lb_color = palette::PURPLE;
    let est_label = format!("{xr_name} = {}", sig3(estimate));
    let lb_label = format!("{} lower bound {}", percent(conf), sig3(lower));
    let rate = f64s(&d.runs, &column);
    let has_rate = d.runs.column(&column).is_ok();
    let range_pad = |a: f64, b: f64| {
        (a.is_finite() && b.is_finite() && b > a)
            .then_some((a - 0.03 * (b - a), b + 0.03 * (b - a)))
    };

    // Top: the runs of every batch and the estimate after it.
    let mut p = Panel {
        x_label: Some("Batch (its runs spread sideways in run order)".into()),
        y_label: pretty(&column),
        y_range: range_pad(from, to),
        ..Panel::default()
    };
    let batch = run_batches(cx, &h);
    let nb = h
        .iter()
        .map(|st| st.batch)
        .chain(batch.iter().copied())
        .filter(|b| b.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if nb.is_finite() {
        p.x_range = Some((-0.6, nb + 0.6));
        p.x_tick_target = Some((nb as usize + 1).min(10));
    }
    push_pass_fail(&mut p, cx, &spread(cx, &batch), &rate);
    let hx: Vec<f64> = h.iter().map(|st| st.batch).collect();
    let he: Vec<f64> = h.iter().map(|st| st.estimate).collect();
    let hl: Vec<f64> = h.iter().map(|st| st.lower).collect();
    p.series.push(Series::line(
        format!("{xr_name} after each batch"),
        est_color,
        2,
        hx.clone(),
        he.clone(),
    ));
    p.series
        .push(Series::line("", est_color, 2, hx.clone(), he).with_mark(Mark::Points(4)));
    p.series.push(
        Series::line(
            format!("its {} lower bound", percent(conf)),
            lb_color,
            2,
            hx,
            hl,
        )
        .with_mark(Mark::Dashed(2)),
    );
    for (v, label, color, dashed) in [
        (estimate, &est_label, est_color, false),
        (lower, &lb_label, lb_color, true),
    ] {
        if v.is_finite() {
            p.lines.push(RefLine {
                horizontal: true,
                value: v,
                label: label.clone(),
                color: lighten(color, 0.25),
                dashed,
            });
        }
    }
    let status = match s["status"].as_str().unwrap_or("?") {
        "converged" => "converged",
        "budget_spent" => "budget spent",
        "running" => "still running",
        "above_range" => "above the range",
        "below_range" => "below the range",
        other => other,
    };
    p.notes.push(format!(
        "{status} after {} runs in {} batches (tolerance {}, budget {})",
        s["runs"].as_u64().unwrap_or(d.runs.height() as u64),
        s["batches"].as_u64().unwrap_or(h.len() as u64),
        s["tolerance"].as_f64().map_or("?".into(), short),
        s["budget"].as_u64().map_or("?".into(), |b| b.to_string()),
    ));
    if !estimate.is_finite() {
        p.notes.push(format!("no estimate of {xr_name}"));
    } else if !lower.is_finite() {
        p.notes.push("lower bound: unbounded".into());
    }
    if upper.is_finite() {
        p.notes
            .push(format!("{} upper bound {}", percent(conf), sig3(upper)));
    }
    if let Some(m) = s["model"].as_str() {
        p.notes.push(format!("model: {m}"));
    }
    let ph = phases(&h);
    if !ph.is_empty() {
        p.notes.push(format!("batches: {ph}"));
    }
    let af = &s["assumption_free"];
    if let (Some(r), Some(n), Some(k), Some(lb)) = (
        af["rate"].as_f64(),
        af["runs"].as_u64(),
        af["passes"].as_u64(),
        af["lower_bound"].as_f64(),
    ) {
        p.notes.push(format!(
            "assumption-free: {k} of {n} runs at or below {} passed, exact {} lower bound {} ({} {})",
            sig3(r),
            percent(conf),
            sig3(lb),
            if lb >= rel { "≥" } else { "<" },
            short(rel)
        ));
    }
    let eff = &s["efficiency"];
    if let (Some(g), Some(o)) = (eff["grid_runs"].as_f64(), eff["optimal_runs"].as_f64()) {
        p.notes.push(format!(
            "same precision (asymptotic, fitted curve): a flat grid over {} values needs {} runs, the best possible design {}",
            eff["grid"].as_array().map_or(0, Vec::len),
            g,
            o
        ));
    }
    if let Some(w) = s["warnings"].as_array() {
        p.notes.extend(
            w.iter()
                .filter_map(Value::as_str)
                .map(|w| format!("warning: {w}")),
        );
    }
    if !has_rate {
        p.notes.push(format!(
            "runs.parquet has no column {column}: no runs drawn"
        ));
    }
    f.panels.push(p);
    f
}

/// Radius and legend text of the dots of rates with `runs` runs: a few sizes, so that
/// many rates with one run each stay small and a well-sampled rate stands out without
/// the markers growing with the count.
fn dot_class(runs: f64) -> (u32, &'static str) {
    match runs {
        r if r < 2.0 => (3, "1 run"),
        r if r < 5.0 => (5, "2-4 runs"),
        r if r < 20.0 => (7, "5-19 runs"),
        _ => (9, "20+ runs"),
    }
}

/// (A search's pass-rate figure: many rates with few runs each) the pass rate at each
/// rate as dots sized by [`dot_class`] of its runs, without the line and per-rate
/// interval band a grid gets (at one or two runs a rate they say nothing).
pub(super) fn push_sized_dots(
    p: &mut Panel,
    color: RGBColor,
    suffix: &str,
    x: &[f64],
    y: &[f64],
    runs: &[f64],
) {
    for r in [1.0, 2.0, 5.0, 20.0] {
        let (radius, name) = dot_class(r);
        let ix: Vec<usize> = (0..x.len())
            .filter(|i| dot_class(runs[*i]).0 == radius)
            .collect();
        if ix.is_empty() {
            continue;
        }
        p.series.push(Series {
            name: format!("pass rate at a rate with {name}{suffix}"),
            color,
            alpha: 0.75,
            mark: Mark::Points(radius),
            x: ix.iter().map(|i| x[*i]).collect(),
            y: ix.iter().map(|i| y[*i]).collect(),
        });
    }
}

/// Vertical lines at the search's final estimate and lower bound (for the pass-rate
/// figure of a search).
pub(super) fn search_lines(s: &Value) -> Vec<RefLine> {
    let rel = s["reliability"].as_f64().unwrap_or(f64::NAN);
    let conf = s["confidence"].as_f64().unwrap_or(0.95);
    let mut out = Vec::new();
    for (v, label, color, dashed) in [
        (
            opt(&s["estimate"]),
            format!("search: x_{} = {}", short(rel), sig3(opt(&s["estimate"]))),
            palette::BLUE,
            false,
        ),
        (
            opt(&s["lower_bound"]),
            format!(
                "search: {} lower bound {}",
                percent(conf),
                sig3(opt(&s["lower_bound"]))
            ),
            palette::PURPLE,
            true,
        ),
    ] {
        if v.is_finite() {
            out.push(RefLine {
                horizontal: false,
                value: v,
                label,
                color,
                dashed,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn phases_are_listed_by_range() {
        let s = json!({"history": [
            {"batch": 0, "phase": "spread", "estimate": null, "lower_bound": null},
            {"batch": 1, "phase": "bracket", "estimate": 20.0, "lower_bound": null},
            {"batch": 2, "phase": "bracket", "estimate": 21.0, "lower_bound": 19.0},
            {"batch": 3, "phase": "optimal", "estimate": 21.3, "lower_bound": 20.9},
        ]});
        let h = history(&s);
        assert_eq!(h.len(), 4);
        assert!(h[0].estimate.is_nan() && h[1].lower.is_nan());
        assert_eq!(h[3].lower, 20.9);
        assert_eq!(phases(&h), "spread 0 · bracket 1-2 · optimal 3");
    }
}
