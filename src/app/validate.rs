//! `adcs-mc validate`: what it says after the campaign's description, a dry draw of up to
//! [`DRY_DRAW_RUNS`] runs (their dispersed scenarios built and validated, none
//! simulated) to catch dispersions that produce invalid scenarios.

use crate::campaign::runner::Plan;
use crate::campaign::spec::Campaign;
use std::fmt;

/// The most runs the dry draw builds, spread evenly over the campaign's run indices.
pub const DRY_DRAW_RUNS: u64 = 200;

/// What the dry draw found.
#[derive(Debug, Clone, PartialEq)]
pub struct DryDraw {
    /// Runs built.
    pub runs: u64,
    /// Runs whose dispersed scenario is invalid (they would be recorded as errors).
    pub invalid: u64,
    /// The first of them: its run index and why.
    pub first: Option<(u64, String)>,
}

/// Builds up to [`DRY_DRAW_RUNS`] runs of `c`, `k * total / n` for `k` in `0..n`.
pub fn dry_draw(c: Campaign) -> DryDraw {
    let plan = Plan::new(c);
    let total = plan.campaign.total_runs();
    let n = total.min(DRY_DRAW_RUNS);
    let mut invalid = 0;
    let mut first = None;
    for k in 0..n {
        let run = k * total / n;
        let err = match plan.build_run(run).scenario {
            Err(e) => Some(e),
            Ok(s) => s.validate().err().map(|e| e.to_string()),
        };
        if let Some(e) = err {
            invalid += 1;
            first.get_or_insert((run, e));
        }
    }
    DryDraw {
        runs: n,
        invalid,
        first,
    }
}

impl fmt::Display for DryDraw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.runs;
        match &self.first {
            None => write!(f, "dry draw of {n} runs: every dispersed scenario is valid"),
            Some((run, e)) => write!(
                f,
                "warning: dry draw of {n} runs: {} have invalid dispersed parameters and would be recorded as errors (first: run {run}: {e})",
                self.invalid
            ),
        }
    }
}

/// What `validate` says of a campaign's FMU: the variables matched and ignored, and
/// whether the FMU is deterministic: the first FMU run is run twice in this process and
/// every output of every cycle compared bit for bit. An FMU that cannot be used, or that
/// answers the same inputs differently, is an error (exit code 2) naming the problem.
pub fn fmu_check(c: &Campaign) -> Result<Vec<String>, String> {
    let Some(fmu) = crate::campaign::fmu::open(c).map_err(|e| e.to_string())? else {
        return Ok(Vec::new());
    };
    let fmu = std::sync::Arc::new(fmu);
    let mut lines = fmu.describe();
    let plan = Plan::new(c.clone());
    let first = (0..plan.campaign.total_runs()).find_map(|r| {
        let s = plan.build_run(r).scenario.ok()?;
        (s.fsw.implementation == crate::scenario::FswImplementation::Fmu).then_some((r, s))
    });
    let Some((run, scenario)) = first else {
        return Ok(lines);
    };
    let sim =
        crate::sim::simulator::Simulator::new(&scenario).map_err(|e| format!("run {run}: {e}"))?;
    let once = || crate::campaign::runner::workers::run_fmu_alone(&fmu, &sim, None);
    let (o1, t1) = once();
    let (o2, t2) = once();
    let (t1, t2) = (t1.unwrap_or_default(), t2.unwrap_or_default());
    let n_in = 1 + fmu.inputs.len();
    for (k, (a, b)) in t1.rows.iter().zip(&t2.rows).enumerate() {
        if let Some(j) = (n_in..a.len()).find(|j| a[*j].to_bits() != b[*j].to_bits()) {
            return Err(format!(
                "fsw.fmu.path: the FMU is not deterministic: run {run} run twice differs first at cycle {k} (t = {} s) in output {}: {:?}, then {:?}; adcs-mc needs the same outputs for the same inputs (hidden state shared by instances, a clock or a random seed?)",
                a[0], t1.columns[j], a[j], b[j]
            ));
        }
    }
    let bits = |o: &crate::sim::record::RunOutcome| o.numeric_values().map(f64::to_bits);
    if t1.rows.len() != t2.rows.len() || bits(&o1) != bits(&o2) || o1.reason != o2.reason {
        return Err(format!(
            "fsw.fmu.path: the FMU is not deterministic: run {run} run twice ended differently ({} cycles, {}; then {} cycles, {})",
            t1.rows.len(),
            o1.reason,
            t2.rows.len(),
            o2.reason
        ));
    }
    lines.push(format!(
        "  deterministic: run {run} run twice gives the same {} cycles of outputs bit for bit (status {}{})",
        t1.rows.len(),
        o1.status.name(),
        if o1.reason.is_empty() { String::new() } else { format!(": {}", o1.reason) }
    ));
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn campaign(dispersions: &str) -> Campaign {
        let text = format!(
            r#"{{"seed": 1, "runs_per_point": 150, "grid": [{{"field": "initial.rate_deg_s", "values": [5, 10]}}], "dispersions": [{dispersions}]}}"#
        );
        Campaign::from_json_str(&text, Path::new("."), "dry", None).unwrap()
    }

    #[test]
    fn valid_dispersions_draw_clean_over_at_most_200_runs() {
        let d = dry_draw(campaign(
            r#"{"field": "orbit.raan_deg", "dist": "uniform", "low": 0, "high": 360}"#,
        ));
        assert_eq!(
            d,
            DryDraw {
                runs: 200,
                invalid: 0,
                first: None
            }
        );
        assert_eq!(
            d.to_string(),
            "dry draw of 200 runs: every dispersed scenario is valid"
        );
    }

    #[test]
    fn invalid_dispersed_scenarios_are_counted_and_the_first_named() {
        // A mass of normal(1, 5) kg is negative in about 42 % of the runs.
        let d = dry_draw(campaign(
            r#"{"field": "spacecraft.mass_kg", "dist": "normal", "mean": 1, "sigma": 5}"#,
        ));
        assert_eq!(d.runs, 200);
        assert!(d.invalid > 40 && d.invalid < 140, "{d:?}");
        let (run, why) = d.first.clone().expect("an invalid run");
        assert!(why.contains("spacecraft.mass_kg"), "{why}");
        let text = d.to_string();
        assert!(
            text.starts_with(&format!(
                "warning: dry draw of 200 runs: {} have invalid dispersed parameters and would be recorded as errors (first: run {run}: ",
                d.invalid
            )),
            "{text}"
        );
    }
}
