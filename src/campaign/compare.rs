//! Paired comparison of designs: `comparison.parquet` and its table in robustness.md.
//!
//! In a paired campaign (`"pairing": "common"`) run `(design, rate, replicate)` draws its
//! dispersions and noise from the case `(rate, replicate)` alone, so every design meets
//! the same spacecraft, initial state and noise (common random numbers). Each design other
//! than the baseline is then compared with the baseline on the cases both ran (status ok
//! or diverged; a run that errored says nothing about the design), at each rate and pooled
//! over every rate of the grid:
//!
//! - the difference in pass rate, design minus baseline, `(design_only - baseline_only) /
//!   n`, with Newcombe's interval for paired proportions ([`paired::newcombe_paired`]) at
//!   the campaign's confidence, and beside it the interval the same counts would get as two
//!   independent samples ([`paired::newcombe_unpaired`]), which is what pairing saves;
//! - McNemar's exact test on the discordant cases ([`paired::mcnemar_exact`]);
//! - the median paired difference of the final rate (over the cases where both have a
//!   finite final rate) and of the detumbling time (where both detumbled), with their
//!   distribution-free intervals ([`paired::median_with_interval`]).

use crate::campaign::spec::{Campaign, PairingMode};
use crate::campaign::tables::{Cell, ColType, ColumnDef};
use crate::campaign::tally::{CaseOutcome, PointAcc};
use crate::stats::paired::{self, MedianEstimate, Pairs};
use polars::prelude::*;
use std::collections::BTreeMap;

/// One row of `comparison.parquet`: a design against the baseline at one rate (or pooled).
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonRow {
    pub design: u64,
    pub design_label: String,
    /// The case axis' value (None: pooled over every rate).
    pub rate: Option<f64>,
    pub pairs: Pairs,
    pub difference_ci: Option<(f64, f64)>,
    pub unpaired_ci: Option<(f64, f64)>,
    pub mcnemar_p: f64,
    pub final_rate: Option<MedianEstimate>,
    pub detumble_time: Option<MedianEstimate>,
}

/// Every comparison of a paired campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub baseline: u64,
    pub baseline_label: String,
    pub confidence: f64,
    /// The case axis' column (None: no rate axis; every row is pooled).
    pub rate_column: Option<String>,
    pub rows: Vec<ComparisonRow>,
}

/// The cases of one (design, rate) cell, by replicate.
type ByReplicate = BTreeMap<u64, CaseOutcome>;

/// The row of `design` against the baseline over the matched cases `cases` (also the
/// statistics of `adcs-mc compare`, [`crate::campaign::regress`], with a grid point as
/// the "design").
pub(crate) fn row(
    design: u64,
    label: String,
    rate: Option<f64>,
    cases: &[(CaseOutcome, CaseOutcome)],
    confidence: f64,
) -> ComparisonRow {
    let base: Vec<bool> = cases.iter().map(|(b, _)| b.passed).collect();
    let des: Vec<bool> = cases.iter().map(|(_, d)| d.passed).collect();
    let pairs = Pairs::from_outcomes(&base, &des);
    let n = pairs.n();
    let fr: Vec<f64> = cases
        .iter()
        .filter(|(b, d)| b.final_rate.is_finite() && d.final_rate.is_finite())
        .map(|(b, d)| d.final_rate - b.final_rate)
        .collect();
    let dt: Vec<f64> = cases
        .iter()
        .filter(|(b, d)| b.detumble_time.is_finite() && d.detumble_time.is_finite())
        .map(|(b, d)| d.detumble_time - b.detumble_time)
        .collect();
    ComparisonRow {
        design,
        design_label: label,
        rate,
        pairs,
        difference_ci: paired::newcombe_paired(&pairs, confidence),
        unpaired_ci: paired::newcombe_unpaired(
            pairs.both + pairs.baseline_only,
            n,
            pairs.both + pairs.design_only,
            n,
            confidence,
        ),
        mcnemar_p: paired::mcnemar_exact(pairs.baseline_only, pairs.design_only),
        final_rate: paired::median_with_interval(&fr, confidence),
        detumble_time: paired::median_with_interval(&dt, confidence),
    }
}

/// The comparison of a paired campaign from its per-point tallies (None when the
/// campaign is not paired).
pub fn compare(c: &Campaign, accs: &[PointAcc]) -> Option<Comparison> {
    if c.pairing.mode != PairingMode::Common {
        return None;
    }
    let case_axis = c.pairing.case_axis;
    let baseline = c.baseline_design();
    // (design, rate index) -> cases by replicate.
    let mut cells: BTreeMap<(u64, usize), ByReplicate> = BTreeMap::new();
    for (g, a) in accs.iter().enumerate() {
        let ri = case_axis.map_or(0, |k| c.grid_indices(g as u64)[k]);
        let e = cells.entry((c.design_of(g as u64), ri)).or_default();
        for o in &a.cases {
            e.insert(o.replicate, *o);
        }
    }
    let rate_values: Vec<Option<f64>> = match case_axis {
        Some(k) => c.grid[k].values.iter().map(|v| v.as_f64()).collect(),
        None => vec![None],
    };
    let designs: Vec<u64> = {
        let mut d: Vec<u64> = cells.keys().map(|(d, _)| *d).collect();
        d.dedup();
        d
    };
    let mut rows = Vec::new();
    for &d in designs.iter().filter(|d| **d != baseline) {
        let label = c.design_label(d);
        let mut pooled = Vec::new();
        let mut per_rate = Vec::new();
        for (ri, rate) in rate_values.iter().enumerate() {
            let (Some(b), Some(x)) = (cells.get(&(baseline, ri)), cells.get(&(d, ri))) else {
                continue;
            };
            let matched: Vec<(CaseOutcome, CaseOutcome)> = b
                .iter()
                .filter_map(|(r, bo)| x.get(r).map(|xo| (*bo, *xo)))
                .collect();
            if case_axis.is_some() {
                per_rate.push(row(d, label.clone(), *rate, &matched, c.confidence));
            }
            pooled.extend(matched);
        }
        rows.push(row(d, label, None, &pooled, c.confidence));
        rows.extend(per_rate);
    }
    Some(Comparison {
        baseline,
        baseline_label: c.design_label(baseline),
        confidence: c.confidence,
        rate_column: case_axis.map(|k| c.grid[k].column.clone()),
        rows,
    })
}

fn opt(x: Option<f64>) -> Cell {
    match x {
        Some(v) if v.is_finite() => Cell::F64(v),
        _ => Cell::Null,
    }
}

impl Comparison {
    /// The frame of `comparison.parquet` (the columns the report reads).
    pub fn frame(&self) -> PolarsResult<DataFrame> {
        let rate = self
            .rate_column
            .clone()
            .unwrap_or_else(|| crate::campaign::spec::RATE_COLUMN.into());
        let mut cols = vec![
            ColumnDef::new("design", ColType::U32),
            ColumnDef::new("design_label", ColType::Str),
            ColumnDef::new("baseline_label", ColType::Str),
            ColumnDef::new(&rate, ColType::F64),
        ];
        for n in [
            "pairs",
            "both_pass",
            "baseline_only",
            "design_only",
            "neither",
        ] {
            cols.push(ColumnDef::new(n, ColType::U64));
        }
        for n in [
            "baseline_pass_rate",
            "design_pass_rate",
            "difference",
            "difference_ci_low",
            "difference_ci_high",
            "unpaired_ci_low",
            "unpaired_ci_high",
            "mcnemar_p",
            "final_rate_diff_median_deg_s",
            "final_rate_diff_ci_low_deg_s",
            "final_rate_diff_ci_high_deg_s",
            "detumble_time_diff_median_s",
            "detumble_time_diff_ci_low_s",
            "detumble_time_diff_ci_high_s",
        ] {
            cols.push(ColumnDef::new(n, ColType::F64));
        }
        cols.push(ColumnDef::new("detumble_time_pairs", ColType::U64));
        let rows: Vec<Vec<Cell>> = self
            .rows
            .iter()
            .map(|r| {
                let p = &r.pairs;
                let n = p.n();
                let rate_of = |x: u64| (n > 0).then(|| x as f64 / n as f64);
                let med = |m: &Option<MedianEstimate>| {
                    [
                        opt(m.map(|m| m.median)),
                        opt(m.and_then(|m| m.interval).map(|i| i.0)),
                        opt(m.and_then(|m| m.interval).map(|i| i.1)),
                    ]
                };
                let mut cells = vec![
                    Cell::U32(r.design as u32),
                    Cell::Str(r.design_label.clone()),
                    Cell::Str(self.baseline_label.clone()),
                    opt(r.rate),
                    Cell::U64(n),
                    Cell::U64(p.both),
                    Cell::U64(p.baseline_only),
                    Cell::U64(p.design_only),
                    Cell::U64(p.neither),
                    opt(rate_of(p.both + p.baseline_only)),
                    opt(rate_of(p.both + p.design_only)),
                    opt((n > 0).then(|| p.difference())),
                    opt(r.difference_ci.map(|i| i.0)),
                    opt(r.difference_ci.map(|i| i.1)),
                    opt(r.unpaired_ci.map(|i| i.0)),
                    opt(r.unpaired_ci.map(|i| i.1)),
                    opt(Some(r.mcnemar_p)),
                ];
                cells.extend(med(&r.final_rate));
                cells.extend(med(&r.detumble_time));
                cells.push(Cell::U64(r.detumble_time.map_or(0, |m| m.n as u64)));
                cells
            })
            .collect();
        crate::campaign::tables::frame(&cols, &rows)
    }

    /// The robustness.md section: one row per design, pooled over every rate.
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let pc = crate::stats::percent(self.confidence);
        let mut s = String::new();
        let _ = writeln!(
            s,
            "## Paired comparison with the baseline ({})\n",
            self.baseline_label
        );
        let _ = writeln!(
            s,
            "Every design ran on the same cases as the baseline (common random numbers: the same \
             dispersions and noise at each rate and replicate). Pooled over every rate of the grid; \
             per rate in `comparison.parquet`. Difference = design minus baseline; intervals \
             two-sided at {pc} (Newcombe's for paired proportions, and for scale the interval the \
             same counts would get as independent samples); McNemar's exact p on the discordant \
             cases; median paired differences with distribution-free intervals.\n"
        );
        let _ = writeln!(
            s,
            "| design | cases | pass rate | baseline | difference [{pc}] | unpaired [{pc}] | McNemar p | median Δ final rate, deg/s | median Δ detumble time, s |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---|---|---:|---|---|");
        let pct = |x: f64| format!("{:.1} %", 100.0 * x);
        let ci = |i: Option<(f64, f64)>, f: &dyn Fn(f64) -> String| match i {
            Some((a, b)) => format!("[{}, {}]", f(a), f(b)),
            None => "-".into(),
        };
        let signed_pct = |x: f64| format!("{:+.1} %", 100.0 * x);
        for r in self.rows.iter().filter(|r| r.rate.is_none()) {
            let p = &r.pairs;
            let n = p.n();
            if n == 0 {
                let _ = writeln!(s, "| {} | 0 | - | - | - | - | - | - | - |", r.design_label);
                continue;
            }
            let med = |m: &Option<MedianEstimate>, digits: usize| match m {
                Some(m) => format!(
                    "{:+.*} {} (n = {})",
                    digits,
                    m.median,
                    ci(m.interval, &|x| format!("{x:+.digits$}")),
                    m.n
                ),
                None => "-".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} {} | {} | {} | {} | {} |",
                r.design_label,
                n,
                pct((p.both + p.design_only) as f64 / n as f64),
                pct((p.both + p.baseline_only) as f64 / n as f64),
                signed_pct(p.difference()),
                ci(r.difference_ci, &signed_pct),
                ci(r.unpaired_ci, &signed_pct),
                p_value(r.mcnemar_p),
                med(&r.final_rate, 3),
                med(&r.detumble_time, 0),
            );
        }
        s
    }
}

/// A p-value for a table: three significant digits, "< 1e-6" below.
pub(crate) fn p_value(p: f64) -> String {
    if p < 1e-6 {
        "< 1e-6".into()
    } else if p >= 0.001 {
        format!("{p:.3}")
    } else {
        format!("{p:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn case(replicate: u64, passed: bool, final_rate: f64, detumble_time: f64) -> CaseOutcome {
        CaseOutcome {
            replicate,
            passed,
            final_rate,
            detumble_time,
        }
    }

    /// Two designs (the baseline "a" first) x two rates x four replicates, worked by hand:
    /// the cases are matched by (rate, replicate); a case the design did not run (an
    /// errored run) is left out of both; the pooled row adds the rates' tables.
    #[test]
    fn comparison_matches_cases_by_rate_and_replicate() {
        let c = Campaign::from_json_str(
            r#"{"seed": 1, "runs_per_point": 4, "pairing": "common",
                "grid": [{"field": "control.detumble.gain_Nms", "values": [1e-4, 2e-4], "labels": ["a", "b"]},
                         {"field": "initial.rate_deg_s", "values": [10, 30]}]}"#,
            Path::new("."),
            "x",
            None,
        )
        .unwrap();
        let mut accs = vec![PointAcc::default(); 4];
        // Grid points: (a, 10), (a, 30), (b, 10), (b, 30).
        let inf = f64::INFINITY;
        accs[0].cases = vec![
            case(0, true, 0.2, 3000.0),
            case(1, true, 0.3, 3100.0),
            case(2, false, 0.9, inf),
            case(3, true, 0.1, 2000.0),
        ];
        accs[2].cases = vec![
            case(0, true, 0.1, 2500.0),
            case(1, false, 0.6, inf),
            case(2, true, 0.4, 4000.0),
            // replicate 3 errored: not a case of the comparison
        ];
        accs[1].cases = vec![case(0, false, 2.0, inf), case(1, false, 3.0, inf)];
        accs[3].cases = vec![case(0, true, 0.3, 5000.0), case(1, false, 1.0, inf)];
        let cmp = compare(&c, &accs).unwrap();
        assert_eq!((cmp.baseline, cmp.baseline_label.as_str()), (0, "a"));
        assert_eq!(cmp.rate_column.as_deref(), Some("initial_rate_deg_s"));
        let rates: Vec<Option<f64>> = cmp.rows.iter().map(|r| r.rate).collect();
        assert_eq!(rates, vec![None, Some(10.0), Some(30.0)]);
        let at10 = &cmp.rows[1];
        // Replicates 0, 1, 2: (T, T), (T, F), (F, T).
        assert_eq!(
            at10.pairs,
            Pairs {
                both: 1,
                baseline_only: 1,
                design_only: 1,
                neither: 0
            }
        );
        let at30 = &cmp.rows[2];
        assert_eq!(
            at30.pairs,
            Pairs {
                both: 0,
                baseline_only: 0,
                design_only: 1,
                neither: 1
            }
        );
        let all = &cmp.rows[0];
        assert_eq!(all.design_label, "b");
        assert_eq!(
            all.pairs,
            Pairs {
                both: 1,
                baseline_only: 1,
                design_only: 2,
                neither: 1
            }
        );
        assert_eq!(all.difference_ci, paired::newcombe_paired(&all.pairs, 0.95));
        assert_eq!(all.mcnemar_p, paired::mcnemar_exact(1, 2));
        // Final-rate differences (design - baseline) over the five cases:
        // -0.1, 0.3, -0.5 at 10 deg/s and -1.7, -2.0 at 30: median -0.5.
        let fr = all.final_rate.unwrap();
        assert_eq!((fr.n, fr.median), (5, -0.5));
        // Detumble time: only case (10, 0) has both finite: 2500 - 3000.
        let dt = all.detumble_time.unwrap();
        assert_eq!((dt.n, dt.median), (1, -500.0));
        let df = cmp.frame().unwrap();
        assert_eq!(df.height(), 3);
        let md = cmp.markdown();
        assert!(md.contains("| b | 5 | 60.0 % | 40.0 % | +20.0 % ["), "{md}");
    }

    #[test]
    fn unpaired_campaigns_have_no_comparison() {
        let c = Campaign::from_json_str(
            r#"{"seed": 1, "runs_per_point": 2, "grid": [{"field": "initial.rate_deg_s", "values": [10, 30]}]}"#,
            Path::new("."),
            "x",
            None,
        )
        .unwrap();
        assert!(compare(&c, &vec![PointAcc::default(); 2]).is_none());
    }
}
