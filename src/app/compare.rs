//! `adcs-mc compare BASE NEW`: the comparison is the library's
//! ([`crate::campaign::regress`]); this is what the command prints, as Markdown or as
//! the JSON verdict.

use crate::campaign::compare::p_value;
use crate::campaign::regress::{PointRow, Regression};
use crate::stats::paired::MedianEstimate;
use serde_json::{Value, json};
use std::fmt::Write;

/// The decision's name in the Markdown and on stderr ("regression" or
/// "no_regression"); the JSON's `verdict` is the one list's ([`super::ci::Verdict`]).
pub fn verdict(r: &Regression) -> &'static str {
    if r.is_regression() {
        "regression"
    } else {
        "no_regression"
    }
}

/// "bit-identical: N of M runs", the line a CI log greps.
pub fn identical_line(r: &Regression) -> String {
    format!("bit-identical: {} of {} runs", r.identical_runs, r.runs)
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn signed_pct(x: f64) -> String {
    format!("{:+.1} %", 100.0 * x)
}

fn median_cell(m: &Option<MedianEstimate>, digits: usize) -> String {
    match m {
        None => "-".into(),
        Some(m) => {
            let ci = m.interval.map_or("-".to_string(), |(a, b)| {
                format!("[{a:+.digits$}, {b:+.digits$}]")
            });
            format!("{:+.*} {ci} (n = {})", digits, m.median, m.n)
        }
    }
}

/// The report on stdout (or `--out-md`).
pub fn markdown(r: &Regression) -> String {
    let mut s = String::new();
    let pc = crate::stats::percent(r.confidence);
    let _ = writeln!(
        s,
        "# adcs-mc compare\n\nBASE: `{}`  \nNEW: `{}`\n",
        r.base.display(),
        r.new.display()
    );
    let _ = writeln!(
        s,
        "**Verdict: {}** (exit code {}): {}.\n",
        verdict(r).replace('_', " "),
        r.exit_code(),
        if r.is_regression() {
            "a Holm-adjusted one-sided McNemar p is below alpha"
        } else {
            "no Holm-adjusted one-sided McNemar p is below alpha"
        }
    );
    let _ = writeln!(s, "{}.\n", identical_line(r));
    let _ = writeln!(s, "## Differences in settings and build\n");
    if r.differences.is_empty() {
        let _ = writeln!(
            s,
            "None: the same campaign, base scenario and tool build.\n"
        );
    } else {
        for d in &r.differences {
            let _ = writeln!(s, "- {d}");
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Run by run\n");
    let _ = writeln!(
        s,
        "Runs joined on run_id (the same inputs in both); runs that errored in either are left out. \
         Differences are NEW minus BASE. p: one-sided exact McNemar for a regression, \
         P(X >= pass->fail) with X ~ Bin(discordant, 1/2); Holm p: adjusted over the {} tests \
         below; regression where Holm p < alpha = {}. Intervals two-sided at {pc} \
         (Newcombe's paired interval; distribution-free intervals of the medians).\n",
        r.rows.len(),
        r.alpha
    );
    let _ = writeln!(
        s,
        "| grid point | runs | pass->fail | fail->pass | BASE pass rate | NEW pass rate | difference [{pc}] | p | Holm p | median Δ final rate, deg/s | median Δ detumble time, s |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---|---:|---:|---|---|");
    for row in &r.rows {
        let p = &row.stats.pairs;
        let n = p.n();
        let rate = |k: u64| {
            if n > 0 {
                pct(k as f64 / n as f64)
            } else {
                "-".into()
            }
        };
        let diff = if n > 0 {
            let ci = row.stats.difference_ci.map_or("-".to_string(), |(a, b)| {
                format!("[{}, {}]", signed_pct(a), signed_pct(b))
            });
            format!("{} {ci}", signed_pct(p.difference()))
        } else {
            "-".into()
        };
        let mark = if row.p_holm < r.alpha { " **" } else { "" };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {}{mark} | {} | {} |",
            row.label,
            n,
            p.baseline_only,
            p.design_only,
            rate(p.both + p.baseline_only),
            rate(p.both + p.design_only),
            diff,
            p_value(row.p_regression),
            p_value(row.p_holm),
            median_cell(&row.stats.final_rate, 3),
            median_cell(&row.stats.detumble_time, 0),
        );
    }
    if r.rows.iter().any(|x| x.errored > 0) {
        let e: u64 = r.rows[0].errored;
        let _ = writeln!(
            s,
            "\n{e} runs errored in BASE or NEW and are not compared (their reasons are in runs.parquet)."
        );
    }
    s
}

fn median_json(m: &Option<MedianEstimate>) -> Value {
    match m {
        None => Value::Null,
        Some(m) => json!({
            "median": m.median,
            "ci": m.interval.map(|(a, b)| vec![a, b]),
            "n": m.n,
        }),
    }
}

fn row_json(r: &Regression, row: &PointRow) -> Value {
    let p = &row.stats.pairs;
    let n = p.n();
    json!({
        "grid_point": row.grid_point,
        "label": row.label,
        "runs": n,
        "errored": row.errored,
        "pass_to_fail": p.baseline_only,
        "fail_to_pass": p.design_only,
        "both_pass": p.both,
        "both_fail": p.neither,
        "base_pass_rate": (n > 0).then(|| (p.both + p.baseline_only) as f64 / n as f64),
        "new_pass_rate": (n > 0).then(|| (p.both + p.design_only) as f64 / n as f64),
        "difference": (n > 0).then(|| p.difference()),
        "difference_ci": row.stats.difference_ci.map(|(a, b)| vec![a, b]),
        "p_regression": row.p_regression,
        "p_holm": row.p_holm,
        "p_two_sided": row.stats.mcnemar_p,
        "regression": row.p_holm < r.alpha,
        "final_rate_diff_deg_s": median_json(&row.stats.final_rate),
        "detumble_time_diff_s": median_json(&row.stats.detumble_time),
    })
}

/// The comparison as JSON: the fields of `--json`'s verdict object
/// ([`super::ci::compare_report`]).
pub fn json(r: &Regression) -> Value {
    let v = if r.is_regression() {
        super::ci::Verdict::Fail
    } else {
        super::ci::Verdict::Pass
    };
    json!({
        "verdict": v.name(),
        "exit_code": v.exit_code(),
        "regression": r.is_regression(),
        "alpha": r.alpha,
        "confidence": r.confidence,
        "base": r.base.display().to_string(),
        "new": r.new.display().to_string(),
        "runs": r.runs,
        "bit_identical_runs": r.identical_runs,
        "differences": r.differences,
        "pooled": row_json(r, &r.rows[0]),
        "grid_points": r.rows[1..].iter().map(|x| row_json(r, x)).collect::<Vec<_>>(),
    })
}
