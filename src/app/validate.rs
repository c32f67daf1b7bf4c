//! `adcs-mc validate`: what it says after the campaign's description, a dry draw of up to
//! [`DRY_DRAW_RUNS`] runs (their dispersed scenarios built and validated, none
//! simulated) to catch dispersions that produce invalid scenarios, and an estimate of
//! the campaign's CPU time from a few runs simulated and timed ([`estimate`]), with the
//! shards that fit a wall time.

use crate::campaign::runner::Plan;
use crate::campaign::spec::Campaign;
use crate::dynamics::step::LANES;
use crate::sim::watch::Watch;
use std::fmt;
use std::time::Instant;

/// Runs the estimate simulates by default (`validate --estimate-runs`), spread over the
/// campaign's run indices like the dry draw.
pub const ESTIMATE_RUNS: u64 = 8;
/// The estimate stops timing after the batch that passes this many seconds, so that
/// `validate` stays quick on long runs.
pub const ESTIMATE_BUDGET_S: f64 = 10.0;
/// The wall time a shard should fit in when `validate --wall-time` is not given, s.
pub const DEFAULT_WALL_TIME_S: u64 = 4 * 3600;
/// The suggested shards leave this margin on the estimate (slower nodes, longer runs).
pub const SHARD_MARGIN: f64 = 1.5;

/// A campaign's CPU time estimated from a few timed runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Runs simulated and timed.
    pub timed_runs: u64,
    /// Their mean wall-clock time on one thread, s.
    pub seconds_per_run: f64,
    /// The campaign's runs.
    pub total_runs: u64,
    /// The wall time each shard should fit in, s.
    pub wall_time_s: u64,
    /// Whether the campaign's requirement is sequential (it runs in one process).
    pub sequential: bool,
}

impl Estimate {
    /// CPU-hours of the whole campaign.
    pub fn cpu_hours(&self) -> f64 {
        self.seconds_per_run * self.total_runs as f64 / 3600.0
    }

    /// One-CPU shards that each finish within the wall time with the
    /// [`SHARD_MARGIN`]: ceil(margin x CPU seconds / wall time), at least 1, at most one
    /// per run.
    pub fn shards(&self) -> u64 {
        let cpu_s = self.seconds_per_run * self.total_runs as f64;
        let n = (SHARD_MARGIN * cpu_s / self.wall_time_s as f64).ceil();
        (n.max(1.0) as u64).min(self.total_runs.max(1))
    }
}

/// Simulates and times up to `runs` runs of `c` on this thread (`k * total / n`,
/// [`LANES`] at a time as the campaign runs them), stopping after the batch that passes
/// [`ESTIMATE_BUDGET_S`]; None when `runs` is 0 or the campaign has none.
pub fn estimate(c: &Campaign, runs: u64, wall_time_s: u64) -> Option<Estimate> {
    let total = c.total_runs();
    let n = total.min(runs);
    if n == 0 {
        return None;
    }
    let mut plan = Plan::new(c.clone());
    // FMU runs are timed as a campaign runs them: in worker processes.
    if let Ok(Some(f)) = crate::campaign::fmu::open(c) {
        plan.workers = Some(std::sync::Arc::new(
            crate::campaign::runner::workers::WorkerPool::for_this_binary(std::sync::Arc::new(f)),
        ));
    }
    let picked: Vec<u64> = (0..n).map(|k| k * total / n).collect();
    let start = Instant::now();
    let mut timed = 0;
    for batch in picked.chunks(LANES) {
        let _ = plan.execute_batch(batch, &Watch::NONE);
        timed += batch.len() as u64;
        if start.elapsed().as_secs_f64() > ESTIMATE_BUDGET_S {
            break;
        }
    }
    Some(Estimate {
        timed_runs: timed,
        seconds_per_run: start.elapsed().as_secs_f64() / timed as f64,
        total_runs: total,
        wall_time_s,
        sequential: c
            .requirement
            .as_ref()
            .is_some_and(|r| r.sequential.is_some()),
    })
}

/// `x` to three significant digits, without an exponent (0.00689, 12.3, 4520).
fn three_digits(x: f64) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let decimals = (2 - x.log10().floor() as i64).max(0) as usize;
    format!("{x:.decimals$}")
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use crate::campaign::slurm::duration_words;
        write!(
            f,
            "estimated CPU time: {} CPU-hours for {} runs ({} s a run on one thread, from {} run(s) simulated and timed on this machine; an estimate: runs differ in length and nodes in speed)",
            three_digits(self.cpu_hours()),
            self.total_runs,
            three_digits(self.seconds_per_run),
            self.timed_runs
        )?;
        if self.sequential {
            return write!(
                f,
                "\nshards: none (a sequential requirement decides on its runs in order: `adcs-mc run` on one node)"
            );
        }
        let n = self.shards();
        write!(
            f,
            "\nsuggested shards: --shards {n} for one-CPU tasks of at most {} each ({:.1}x margin on the estimate; `validate --wall-time T` for another limit; with --cpus-per-task C, about {n}/C shards)",
            duration_words(self.wall_time_s),
            SHARD_MARGIN
        )
    }
}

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

    #[test]
    fn the_estimate_scales_to_the_campaign_and_suggests_shards_for_the_wall_time() {
        let e = Estimate {
            timed_runs: 8,
            seconds_per_run: 36.0,
            total_runs: 1000,
            wall_time_s: 3600,
            sequential: false,
        };
        // 36 000 CPU-seconds = 10 CPU-hours; with the 1.5 margin, 15 one-hour shards.
        assert_eq!(e.cpu_hours(), 10.0);
        assert_eq!(e.shards(), 15);
        let text = e.to_string();
        assert!(
            text.contains("10.0 CPU-hours for 1000 runs (36.0 s a run"),
            "{text}"
        );
        assert_eq!(three_digits(0.006891), "0.00689");
        assert_eq!(three_digits(4523.7), "4524");
        assert!(text.contains("from 8 run(s) simulated and timed"), "{text}");
        assert!(text.contains("an estimate"), "{text}");
        assert!(
            text.contains("--shards 15 for one-CPU tasks of at most 1 h each"),
            "{text}"
        );
        // Never more shards than runs, never fewer than one.
        let long = Estimate {
            total_runs: 3,
            seconds_per_run: 36_000.0,
            ..e.clone()
        };
        assert_eq!(long.shards(), 3);
        assert_eq!(
            Estimate {
                seconds_per_run: 1e-3,
                ..e.clone()
            }
            .shards(),
            1
        );
        let seq = Estimate {
            sequential: true,
            ..e
        };
        assert!(seq.to_string().contains("shards: none"), "{seq}");
    }

    #[test]
    fn the_estimate_times_a_few_runs_of_the_campaign() {
        let c =
            campaign(r#"{"field": "orbit.raan_deg", "dist": "uniform", "low": 0, "high": 360}"#);
        // Short runs: a fiftieth of an orbit.
        let mut c = c;
        c.base_scenario.simulation.duration_orbits = 0.02;
        let e = estimate(&c, 4, 3600).expect("an estimate");
        assert_eq!(e.timed_runs, 4);
        assert_eq!(e.total_runs, 300);
        assert!(e.seconds_per_run > 0.0 && e.seconds_per_run.is_finite());
        assert_eq!(estimate(&c, 0, 3600), None);
    }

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
