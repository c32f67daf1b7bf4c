//! The comparison of the designs of a paired campaign (`"pairing": "common"`), from
//! `comparison.parquet`: one row per design other than the baseline and per rate, and one
//! pooled row per design with the rate null (the paired counts, both pass rates, their
//! difference with its paired Newcombe interval at the campaign's confidence, the
//! unpaired interval of the same difference and McNemar's p).
//!
//! The figure has two panels on one rate axis: (a) the pass rate of every design against
//! the rate (summary.parquet, with its 95 % Wilson interval; the baseline thick), with the
//! pooled pass rate over the paired cases at "all rates"; (b) each design's paired
//! difference from the baseline against the rate with its paired interval, a zero line,
//! and the pooled difference at "all rates", which the notes also state with its interval,
//! the unpaired interval and McNemar's p.

use super::context::{FigureContext, interval_legend};
use super::data::{CampaignData, f64s, strings};
use super::designs::{Designs, legend_width};
use super::labels::{num, p_text, pct, pretty};
use crate::report::style::{Figure, Legend, Mark, Panel, RefLine, Series, palette};
use crate::stats::binomial::wilson95;
use polars::prelude::*;

/// A comparison row as the figure uses it.
struct Row {
    design: usize,
    label: String,
    /// NaN on a pooled row.
    rate: f64,
    pairs: f64,
    both: f64,
    base_only: f64,
    design_only: f64,
    diff: f64,
    lo: f64,
    hi: f64,
    unpaired: (f64, f64),
    p: f64,
}

fn rows(df: &DataFrame, rate: &str) -> Vec<Row> {
    let col = |c: &str| f64s(df, c);
    let (design, pairs, both, bo, d_o) = (
        col("design"),
        col("pairs"),
        col("both_pass"),
        col("baseline_only"),
        col("design_only"),
    );
    let (diff, lo, hi, p) = (
        col("difference"),
        col("difference_ci_low"),
        col("difference_ci_high"),
        col("mcnemar_p"),
    );
    let (ulo, uhi) = (col("unpaired_ci_low"), col("unpaired_ci_high"));
    let x = col(rate);
    let labels = strings(df, "design_label");
    (0..df.height())
        .map(|i| Row {
            design: if design[i].is_finite() && design[i] >= 0.0 {
                design[i] as usize
            } else {
                usize::MAX
            },
            label: labels[i].clone(),
            rate: x[i],
            pairs: pairs[i],
            both: both[i],
            base_only: bo[i],
            design_only: d_o[i],
            diff: diff[i],
            lo: lo[i],
            hi: hi[i],
            unpaired: (ulo[i], uhi[i]),
            p: p[i],
        })
        .collect()
}

/// "+12.5" (percentage points, signed).
fn pts(x: f64) -> String {
    if x.is_finite() {
        format!("{:+.1}", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// The comparison figure (None without comparison.parquet or designs).
pub(super) fn comparison_figure(cx: &FigureContext) -> Option<Figure> {
    let d: &CampaignData = cx.d;
    let cmp = d.comparison.as_ref()?;
    let ds: &Designs = cx.designs.as_ref()?;
    let xcol = cx.xcol.as_deref()?;
    let conf = crate::stats::percent(d.campaign["confidence"].as_f64().unwrap_or(0.95));
    let all = rows(cmp, xcol);
    // A comparison row's design: by its index when the labels agree, else by its label.
    let design_of = |r: &Row| {
        if ds.labels.get(r.design) == Some(&r.label) {
            Some(r.design)
        } else {
            ds.labels
                .iter()
                .position(|l| *l == r.label)
                .or((r.design < ds.len()).then_some(r.design))
        }
    };
    let baseline_label = strings(cmp, "baseline_label")
        .into_iter()
        .find(|s| !s.is_empty());
    let baseline = baseline_label
        .as_ref()
        .and_then(|b| ds.labels.iter().position(|l| l == b))
        .or(ds.baseline)
        .unwrap_or(0);
    let legend = |i: usize| {
        if i == baseline {
            format!("{} (baseline)", ds.labels[i])
        } else {
            ds.labels[i].clone()
        }
    };

    // The rate axis shared by both panels, with "all rates" at its right end.
    let s = &d.summary;
    let sx = f64s(s, xcol);
    let mut xs: Vec<f64> = sx
        .iter()
        .chain(all.iter().map(|r| &r.rate))
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let (x0, x1) = (*xs.first()?, *xs.last()?);
    let gap = xs
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let gap = if gap.is_finite() { gap } else { 1.0 };
    let pooled_x = x1 + 1.5 * gap;
    let mut ticks: Vec<(f64, String)> = xs.iter().map(|v| (*v, num(*v))).collect();
    ticks.push((pooled_x, "all rates".into()));
    let panel = |y_label: &str, title: &str| Panel {
        title: Some(title.into()),
        x_label: Some(pretty(xcol)),
        y_label: y_label.into(),
        x_range: Some((x0 - 0.6 * gap, pooled_x + 0.6 * gap)),
        x_ticks: Some(ticks.clone()),
        ..Panel::default()
    };
    let separator = RefLine {
        horizontal: false,
        value: x1 + 0.75 * gap,
        label: String::new(),
        color: palette::GREY,
        dashed: false,
    };

    // (a) Pass rate per design.
    let mut a = panel("Pass rate (%)", "(a) Pass rate of each design");
    a.y_range = Some((-2.0, 102.0));
    let (lo, hi, rate) = (
        f64s(s, crate::campaign::tables::col::PASS_RATE_CI95_LOW),
        f64s(s, crate::campaign::tables::col::PASS_RATE_CI95_HIGH),
        f64s(s, crate::campaign::tables::col::PASS_RATE),
    );
    let pooled: Vec<&Row> = all.iter().filter(|r| !r.rate.is_finite()).collect();
    for i in 0..ds.len() {
        let mut ix: Vec<usize> = (0..s.height()).filter(|r| ds.of_summary[*r] == i).collect();
        ix.sort_by(|p, q| sx[*p].total_cmp(&sx[*q]));
        let pick = |v: &[f64]| ix.iter().map(|k| v[*k]).collect::<Vec<f64>>();
        let c = ds.color(i);
        let w = if i == baseline { 4 } else { 2 };
        a.series.push(Series {
            name: String::new(),
            color: c,
            alpha: if i == baseline { 0.22 } else { 0.12 },
            mark: Mark::Band {
                lower: pct(&pick(&lo)),
            },
            x: pick(&sx),
            y: pct(&pick(&hi)),
        });
        a.series
            .push(Series::line(legend(i), c, w, pick(&sx), pct(&pick(&rate))));
        a.series
            .push(Series::line("", c, w, pick(&sx), pct(&pick(&rate))).with_mark(Mark::Points(5)));
        // The pooled pass rate over the paired cases.
        let counts = if i == baseline {
            pooled.first().map(|r| (r.both + r.base_only, r.pairs))
        } else {
            pooled
                .iter()
                .find(|r| design_of(r) == Some(i))
                .map(|r| (r.both + r.design_only, r.pairs))
        };
        if let Some((k, n)) = counts.filter(|(k, n)| k.is_finite() && *n > 0.0) {
            let (l, h) = wilson95(k as u64, n as u64);
            let off = (i as f64 - (ds.len() as f64 - 1.0) / 2.0) * 0.08 * gap;
            a.series.push(Series {
                name: String::new(),
                color: c,
                alpha: 1.0,
                mark: Mark::ErrorBars {
                    lower: vec![100.0 * l],
                    upper: vec![100.0 * h],
                },
                x: vec![pooled_x + off],
                y: vec![100.0 * k / n],
            });
            a.series.push(
                Series::line("", c, 1, vec![pooled_x + off], vec![100.0 * k / n])
                    .with_mark(Mark::Points(5)),
            );
        }
    }
    a.series.push(interval_legend());
    if let Some(Some(r)) = &d.manifest.requirement {
        a.lines.push(RefLine::limit(
            100.0 * r.min_pass_rate,
            format!("requirement ≥ {} %", num(100.0 * r.min_pass_rate)),
        ));
    }
    a.lines.push(separator.clone());
    a.notes
        .push("at all rates: each design's pass rate over the paired cases".into());

    // (b) The paired difference from the baseline.
    let mut b = panel(
        "Difference from the baseline (points)",
        "(b) Paired difference in pass rate, design − baseline",
    );
    b.lines.push(RefLine {
        horizontal: true,
        value: 0.0,
        label: "no difference".into(),
        color: palette::BLACK,
        dashed: true,
    });
    b.lines.push(separator);
    let others: Vec<usize> = (0..ds.len()).filter(|i| *i != baseline).collect();
    let m = others.len().max(1) as f64;
    let mut pooled_notes = Vec::new();
    for (j, i) in others.iter().enumerate() {
        let mut mine: Vec<&Row> = all.iter().filter(|r| design_of(r) == Some(*i)).collect();
        if mine.is_empty() {
            continue;
        }
        mine.sort_by(|p, q| p.rate.total_cmp(&q.rate));
        let off = (j as f64 - (m - 1.0) / 2.0) * 0.1 * gap;
        let c = ds.color(*i);
        let at = |r: &Row| if r.rate.is_finite() { r.rate } else { pooled_x };
        let x: Vec<f64> = mine.iter().map(|r| at(r) + off).collect();
        let y: Vec<f64> = mine.iter().map(|r| 100.0 * r.diff).collect();
        b.series.push(Series {
            name: legend(*i),
            color: c,
            alpha: 1.0,
            mark: Mark::ErrorBars {
                lower: mine.iter().map(|r| 100.0 * r.lo).collect(),
                upper: mine.iter().map(|r| 100.0 * r.hi).collect(),
            },
            x: x.clone(),
            y: y.clone(),
        });
        // The per-rate differences joined; the pooled one apart, as a ring.
        let (rx, ry): (Vec<f64>, Vec<f64>) = x
            .iter()
            .zip(&y)
            .zip(&mine)
            .filter(|(_, r)| r.rate.is_finite())
            .map(|((x, y), _)| (*x, *y))
            .unzip();
        b.series
            .push(Series::line("", c, 1, rx.clone(), ry.clone()));
        b.series
            .push(Series::line("", c, 1, rx, ry).with_mark(Mark::Points(5)));
        if let Some(r) = mine.iter().find(|r| !r.rate.is_finite()) {
            b.series.push(
                Series::line("", c, 2, vec![pooled_x + off], vec![100.0 * r.diff])
                    .with_mark(Mark::Rings(7)),
            );
            // Beside the ring, faint: the interval the same counts would get unpaired.
            if r.unpaired.0.is_finite() && r.unpaired.1.is_finite() {
                b.series.push(Series {
                    name: String::new(),
                    color: c,
                    alpha: 0.35,
                    mark: Mark::ErrorBars {
                        lower: vec![100.0 * r.unpaired.0],
                        upper: vec![100.0 * r.unpaired.1],
                    },
                    x: vec![pooled_x + off + 0.04 * gap],
                    y: vec![100.0 * r.diff],
                });
            }
            // One short line a design, so that seven designs fit under the legend (the
            // unpaired interval is in robustness.md and comparison.parquet).
            pooled_notes.push(format!(
                "{}: {} [{}, {}], p {}, {}/{}",
                ds.labels[*i],
                pts(r.diff),
                pts(r.lo),
                pts(r.hi),
                p_text(r.p),
                num(r.design_only),
                num(r.base_only),
            ));
        }
    }
    if others.is_empty() || b.series.is_empty() {
        b.notes
            .push("comparison.parquet holds no design other than the baseline".into());
    }
    b.notes.push(format!(
        "bars: paired {conf} interval (Newcombe); ring: over all rates, with the unpaired interval of the same counts faint beside it; points: percentage points"
    ));
    if !pooled_notes.is_empty() {
        b.notes.push(format!(
            "over all rates: design − baseline [paired {conf} CI], McNemar's exact p, cases only the design / only the baseline passed"
        ));
        b.notes.extend(pooled_notes);
    }
    let mut f = cx.figure(
        "comparison",
        &format!(
            "Designs compared with the baseline ({}) on common random cases",
            ds.labels[baseline]
        ),
    );
    f.height = 1100;
    let names: Vec<String> = [&a, &b]
        .iter()
        .flat_map(|p| {
            p.series
                .iter()
                .map(|s| s.name.clone())
                .chain(p.lines.iter().map(|l| l.label.clone()))
        })
        .collect();
    f.legend = Legend::Right(legend_width(names.iter().map(String::as_str), 340).min(560));
    f.panels = vec![a, b];
    Some(f)
}
