//! `adcs-mc search`: the critical rate x_R found adaptively.
//!
//! A search runs batches of runs over one swept field (the tumble rate by default);
//! after each batch it refits the pass-probability curve and places the next batch
//! where it most narrows the estimate of x_R ([`design`]), until the lower confidence
//! bound of x_R is within the tolerance of its estimate or the budget is spent.
//!
//! [`drive`] is the loop, generic over what produces the outcomes: the campaign runner
//! (`runner::search`) in the tool, or a seeded Bernoulli draw from a known curve
//! ([`synthetic`]) in the tests that check the answer's coverage. Only library code can
//! call the latter: no campaign file or flag reaches it.

pub mod design;
pub mod efficiency;
pub mod layout;
pub mod synthetic;

use crate::stats::binomial;
use design::{Assessment, Lattice, Outcome, Phase, Settings, Status};
use serde_json::{Value, json};

/// One batch: its runs are `first_run .. first_run + levels.len()`.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    pub index: u32,
    pub first_run: u64,
    pub phase: Phase,
    /// Lattice index of each run.
    pub levels: Vec<usize>,
}

/// The search so far: its batches, every run's outcome in run order, and the fit after
/// each batch.
#[derive(Debug, Clone)]
pub struct Trace {
    pub batches: Vec<Batch>,
    pub runs: Vec<Outcome>,
    /// (estimate, lower bound) of x_R after each batch (NaN / None without a curve).
    pub progress: Vec<(f64, Option<f64>)>,
    pub last: Option<Assessment>,
    pub next_check: u64,
}

impl Trace {
    pub fn status(&self) -> Status {
        self.last.as_ref().map_or(Status::Running, |a| a.status)
    }
}

/// Runs the search: batches from [`design::next_batch`], outcomes from `oracle` (the
/// batch's runs in order), [`design::assess`] after each, `after` told of every batch
/// (to save progress). Stops as [`design::assess`] says. Batches have `s.batch` runs.
pub fn drive<E>(
    s: &Settings,
    lattice: &Lattice,
    mut oracle: impl FnMut(&Batch) -> Result<Vec<bool>, E>,
    mut after: impl FnMut(&Trace) -> Result<(), E>,
) -> Result<Trace, E> {
    let mut t = Trace {
        batches: Vec::new(),
        runs: Vec::new(),
        progress: Vec::new(),
        last: None,
        next_check: 0,
    };
    while t.status() == Status::Running {
        let (phase, levels) =
            design::next_batch(s, lattice, &t.runs, t.last.as_ref(), s.batch as usize);
        let batch = Batch {
            index: t.batches.len() as u32,
            first_run: t.runs.len() as u64,
            phase,
            levels,
        };
        let outcomes = oracle(&batch)?;
        assert_eq!(outcomes.len(), batch.levels.len(), "one outcome per run");
        t.runs
            .extend(batch.levels.iter().copied().zip(outcomes.iter().copied()));
        t.batches.push(batch);
        let mut a = design::assess(s, lattice, &t.runs);
        let n = t.runs.len() as u64;
        // A change of model re-plans the next checkpoint (the plan predicted another
        // model's width); the batch before one that would exceed the budget is always
        // a checkpoint (design.rs, module documentation).
        let model_changed =
            t.last.as_ref().and_then(Assessment::model).map(model_key) != a.model().map(model_key);
        let last_chance = n + s.batch > s.budget;
        if model_changed && n < t.next_check {
            t.next_check = design::next_check(s, n, a.critical.as_ref());
        }
        if n < t.next_check && !last_chance {
            // Between checkpoints the search does not stop on its bound.
            if a.status == Status::Converged {
                a.status = Status::Running;
            }
        } else if a.status != Status::Converged {
            t.next_check = design::next_check(s, n, a.critical.as_ref());
        }
        t.progress
            .push(a.critical.map_or((f64::NAN, None), |c| (c.x, c.lower)));
        t.last = Some(a);
        after(&t)?;
    }
    Ok(t)
}

/// Which model a fit is (link and scale).
fn model_key(f: &crate::stats::glm::Fit) -> (crate::stats::glm::Link, crate::stats::glm::Scale) {
    (f.link, f.scale)
}

/// The answer of a search: what `search.json` holds and stdout shows.
#[derive(Debug, Clone)]
pub struct Answer {
    pub field: String,
    pub settings: Settings,
    pub lattice: Lattice,
    pub status: Status,
    /// x_R (NaN without a curve).
    pub estimate: f64,
    pub lower_bound: Option<f64>,
    pub upper_bound: Option<f64>,
    /// "logit in x", ...
    pub model: Option<String>,
    pub link: Option<&'static str>,
    pub scale: Option<&'static str>,
    pub runs: u64,
    pub batches: u32,
    /// The exact binomial check of the runs at or below the reported rate.
    pub assumption_free: Option<AssumptionFree>,
    /// The runs a flat grid and the c-optimal design would need for the same precision.
    pub efficiency: Option<efficiency::Efficiency>,
    pub warnings: Vec<String>,
}

/// Clopper-Pearson one-sided lower bound at C of the pooled pass rate of the runs at or
/// below a rate: under a pass probability that does not rise with the rate, it bounds
/// the mean P(pass) over those runs' rates from below without any curve model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssumptionFree {
    pub rate: f64,
    pub runs: u64,
    pub passes: u64,
    pub lower_bound: f64,
}

impl Answer {
    pub fn new(field: &str, s: &Settings, lattice: &Lattice, t: &Trace) -> Answer {
        let status = t.status();
        let a = t.last.as_ref();
        let crit = a.and_then(|a| a.critical);
        let names = a.and_then(Assessment::model).map(design::model_names);
        let estimate = crit.map_or(f64::NAN, |c| c.x);
        let mut warnings: Vec<String> = a
            .and_then(|a| a.analysis.as_ref().ok())
            .map(|an| an.warnings.clone())
            .unwrap_or_default();
        if let Some(Err(e)) = a.map(|a| &a.analysis) {
            warnings.push(format!("no pass-probability curve: {e}"));
        }
        let rate = match status {
            Status::AboveRange => Some(lattice.to),
            _ if estimate.is_finite() => Some(estimate.clamp(lattice.from, lattice.to)),
            _ => None,
        };
        let assumption_free = rate.map(|r| {
            let (mut n, mut k) = (0, 0);
            for (lv, pass) in &t.runs {
                if lattice.level(*lv) <= r {
                    n += 1;
                    k += *pass as u64;
                }
            }
            AssumptionFree {
                rate: r,
                runs: n,
                passes: k,
                lower_bound: if n > 0 {
                    binomial::exact_lower_bound(k, n, s.confidence)
                } else {
                    0.0
                },
            }
        });
        // The efficiency is the finished answer's (an O(levels^2) search over pairs of
        // rates): not worked out for the search.json written after every batch.
        let finished = status != Status::Running;
        let efficiency = a
            .and_then(Assessment::model)
            .filter(|_| finished)
            .and_then(|f| {
                let rates: Vec<f64> = t.runs.iter().map(|(k, _)| lattice.level(*k)).collect();
                efficiency::efficiency(
                    f,
                    s.reliability,
                    &rates,
                    &s.reference_grid,
                    lattice.levels(),
                )
            });
        match status {
            Status::Budget => warnings.push(format!(
                "budget spent: {} runs without the lower bound coming within {} of the estimate",
                t.runs.len(),
                s.tolerance
            )),
            Status::AboveRange => warnings.push(format!(
                "x_R is above the range: the runs at {} show P(pass) >= {} at {} confidence",
                lattice.to,
                s.reliability,
                crate::stats::percent(s.confidence)
            )),
            Status::BelowRange => warnings.push(format!(
                "x_R is below the range: the runs at {} show P(pass) < {} at {} confidence",
                lattice.from,
                s.reliability,
                crate::stats::percent(s.confidence)
            )),
            _ => {}
        }
        Answer {
            field: field.to_string(),
            settings: s.clone(),
            lattice: lattice.clone(),
            status,
            estimate,
            lower_bound: match status {
                Status::AboveRange => Some(lattice.to),
                _ => crit.and_then(|c| c.lower),
            },
            upper_bound: match status {
                Status::BelowRange => Some(lattice.from),
                _ => crit.and_then(|c| c.upper),
            },
            model: names.as_ref().map(|n| n.0.clone()),
            link: names.as_ref().map(|n| n.1),
            scale: names.as_ref().map(|n| n.2),
            runs: t.runs.len() as u64,
            batches: t.batches.len() as u32,
            assumption_free,
            efficiency,
            warnings,
        }
    }

    pub fn converged(&self) -> bool {
        self.status == Status::Converged
    }

    /// The answer with the search's history (every batch's rates, passes and the
    /// estimate after it), as written to `search.json`.
    pub fn to_json(&self, t: &Trace) -> Value {
        let s = &self.settings;
        let history: Vec<Value> = t
            .batches
            .iter()
            .zip(&t.progress)
            .map(|(b, (x, lo))| {
                let n = b.levels.len();
                let first = b.first_run as usize;
                let passes = t.runs[first..first + n].iter().filter(|r| r.1).count();
                json!({
                    "batch": b.index,
                    "first_run": b.first_run,
                    "runs": n,
                    "phase": b.phase.name(),
                    "rates": b.levels.iter().map(|k| self.lattice.level(*k)).collect::<Vec<_>>(),
                    "passes": passes,
                    "estimate": finite(*x),
                    "lower_bound": lo,
                })
            })
            .collect();
        json!({
            "field": self.field,
            "reliability": s.reliability,
            "confidence": s.confidence,
            "estimate": finite(self.estimate),
            "lower_bound": self.lower_bound,
            "upper_bound": self.upper_bound,
            "runs": self.runs,
            "batches": self.batches,
            "converged": self.converged(),
            "status": self.status.name(),
            "link": self.link,
            "scale": self.scale,
            "model": self.model,
            "tolerance": s.tolerance,
            "budget": s.budget,
            "batch_size": s.batch,
            "from": self.lattice.from,
            "to": self.lattice.to,
            "lattice_step": self.lattice.step,
            "assumption_free": self.assumption_free.map(|a| json!({
                "rate": a.rate,
                "runs": a.runs,
                "passes": a.passes,
                "lower_bound": a.lower_bound,
                "meets_reliability": a.lower_bound >= s.reliability,
                "statistic": "Clopper-Pearson one-sided lower bound of the pooled pass rate of the runs at or below `rate`",
            })),
            "efficiency": self.efficiency.as_ref().map(|e| json!({
                "basis": "asymptotic variance of the estimate of x_R under the final fitted curve (Fisher information; src/campaign/search/efficiency.rs)",
                "grid": e.grid,
                "grid_runs": e.grid_runs.ceil(),
                "optimal_runs": e.optimal_runs.ceil(),
                "optimal_design": e.optimal_design.iter().map(|(x, w)| json!({"rate": x, "share": w})).collect::<Vec<_>>(),
                "fraction_of_grid": self.runs as f64 / e.grid_runs,
                "optimal_fraction_of_grid": e.optimal_runs / e.grid_runs,
            })),
            "warnings": self.warnings,
            "design": "spread, bracket, then sequential L-optimal runs (the relative variance of x_R plus half that of the slope) under the current fit, with model checks below x_R (src/campaign/search/design.rs, docs/statistics.md)",
            "history": history,
        })
    }

    /// One sentence for stderr.
    pub fn sentence(&self) -> String {
        let s = &self.settings;
        let what = format!(
            "x_{} of {} (P(pass) = {})",
            crate::stats::short(s.reliability),
            self.field,
            crate::stats::short(s.reliability)
        );
        match self.status {
            Status::Converged | Status::Budget if self.estimate.is_finite() => format!(
                "{what}: {} with {} one-sided lower bound {} ({}), {} runs in {} batches{}",
                crate::stats::short(self.estimate),
                crate::stats::percent(s.confidence),
                self.lower_bound
                    .map_or("unbounded".into(), crate::stats::short),
                self.model.as_deref().unwrap_or("-"),
                self.runs,
                self.batches,
                if self.converged() {
                    ""
                } else {
                    "; budget spent before the bound came within the tolerance"
                }
            ),
            Status::AboveRange => format!(
                "{what}: above the range (> {}), {} runs in {} batches",
                crate::stats::short(self.lattice.to),
                self.runs,
                self.batches
            ),
            Status::BelowRange => format!(
                "{what}: below the range (< {}), {} runs in {} batches",
                crate::stats::short(self.lattice.from),
                self.runs,
                self.batches
            ),
            _ => format!(
                "{what}: no estimate after {} runs in {} batches",
                self.runs, self.batches
            ),
        }
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
