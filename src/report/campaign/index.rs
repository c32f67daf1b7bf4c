//! The report's `index.md`: the campaign's facts, its robustness table, the figures with
//! their captions and the sensitivity ranking.

use super::data::CampaignData;
use super::labels::p_text;
use super::sensitivity::Sensitivity;
use crate::report::style::{Figure, fmt_tick};
use std::fmt::Write as _;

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

/// The Markdown of the index, from the campaign and its figures.
pub(super) fn index_md(d: &CampaignData, figs: &[Figure], ranking: &[Sensitivity]) -> String {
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
