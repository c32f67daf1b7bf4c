//! The sequential design of `adcs-mc search`: where the next batch of runs goes, and
//! when the answer is good enough.
//!
//! The target is x_R, the rate where P(pass | x) = R, with its one-sided lower
//! confidence bound at C from the profile likelihood of the fitted curve
//! ([`crate::stats::glm`]). Every batch is placed on a lattice of candidate rates
//! ([`Lattice`]) in one of three ways, in the spirit of the three-phase optimal design
//! for extreme quantiles of Wu & Tian ("Three-phase optimal design of sensitivity
//! experiments", J. Statistical Planning and Inference 149, 2014):
//!
//! 1. **Spread** (first batch): evenly over the range, endpoints included, so that the
//!    first fit sees the whole curve.
//! 2. **Bracket** (while no maximum-likelihood curve exists): the data are then
//!    separated (every pass below every failure) or one-sided. A separated batch goes
//!    evenly over the gap between the highest pass and the lowest failure (widened by
//!    two lattice steps each way when they touch), so that passes and failures come to
//!    overlap; with no failure yet the batch goes to the top of the range (the one place
//!    a failure is likeliest), with no pass yet to the bottom.
//! 3. **Optimal** (once a curve is fitted): each run in turn goes to the lattice rate
//!    that most lowers a weighted sum of two asymptotic variances under the current fit:
//!    that of the estimate of u_R = (g(R) - b0)/b1 (u = x or ln x), which the answer
//!    needs, and that of the slope b1, which the answer's bound needs to be honest. With
//!    M = sum_i w_i v_i v_i^T the Fisher information of the runs so far (v = [1, u],
//!    w = (dmu/deta)^2 / (mu (1 - mu)) at the current fit), c = [1, u_R] (the gradient
//!    of u_R up to a factor) and e = [0, 1], the criterion is
//!    Phi(M) = c^T M^-1 c / V_c + lambda e^T M^-1 e / V_e, V_c and V_e the two
//!    variances before the run (so that each term is a relative change), and one more
//!    run at u lowers it by (Sherman-Morrison)
//!
//!    ```text
//!      gain(u) = w [(c^T M^-1 v)^2 / V_c + lambda (e^T M^-1 v)^2 / V_e] / (1 + w v^T M^-1 v)
//!    ```
//!
//!    The run goes where that is largest (ties: the lowest rate); M takes it in and the
//!    next run is placed the same way. This is the sequential construction of a
//!    linear (L-) optimal design (Fedorov, "Theory of Optimal Experiments", 1972, ch. 4;
//!    Ford, Torsney & Wu, JRSS B 54(2), 1992, for the locally optimal designs of binary
//!    models), a compound of the c-optimal design for u_R (lambda = 0) and of the
//!    c-optimal design for the slope; by Cook & Wong (JASA 89, 1994) it is also the
//!    design that is best for u_R under a bound on the slope's variance.
//!    lambda = [`SLOPE_WEIGHT`] = 0.5. Why neither extreme:
//!    - lambda = 0 puts nearly every run at one rate near x_R; the slope is then known
//!      only from the first batches, and the bound's width (about se(eta) / |slope|) is
//!      noisy enough that stopping at a narrow one under-covers (85 % instead of 95 % on
//!      synthetic logistic outcomes);
//!    - the design before this one alternated the c-optimal rule with Neyer's D-optimal
//!      rule (Technometrics 36(1), 1994). On the shipped campaign that sent 40 % of the
//!      runs to 40-45 deg/s, the D-optimal support at P(pass) ~ 0.2, where they carried
//!      0.1 % of the information about x_0.9; the compound criterion learns the slope
//!      from runs nearer x_R that also inform x_R. On a synthetic logistic curve
//!      (x_50 = 30, scale 1.5, 1000 seeded replications) the search now needs 531 runs
//!      for x_0.9 where the alternation needed 686, and 1892 for x_0.99 instead of 2054,
//!      covering 93.8 % and 93.7 % (the alternation 93.5 % and 95.0 %). Measured with
//!      the stopping rule of the time (before the amendments below): lambda = 0.25
//!      saved a few per cent more but covered 92.1 % and 93.4 %; lambda = 1 covered no
//!      better than 0.5 and needed more runs (590 and 1957 against 532 and 1920).
//!
//!    How far the result is from the best any design can do is in `search.json`'s
//!    `efficiency` ([`super::efficiency`]).
//!
//!    The last [`CHECK_RUNS`] runs of each batch check the model instead: they go
//!    below the estimate of x_R, at rates spread over [from, x_R] by the van der Corput
//!    sequence, batch after batch. The optimal runs all sit where failures are common,
//!    and without runs in the failure-free region the knee check of
//!    [`glm::fit_auto`] has nothing to test: on the shipped campaign the logit in x
//!    then stays the model, extrapolates into the knee, and the search spends its
//!    budget; with the checks the knee is seen and the cloglog in ln x takes over.
//!
//! The model is the one the automatic analysis recommends ([`glm::fit_auto`]: the
//! requested link in x, or the knee remedy), refitted after every batch, so the design
//! follows the model that will report the answer.
//!
//! The bound is looked at only at checkpoints ([`next_check`]): the first once a curve
//! exists, each later one where the current width predicts [`PLAN_MARGIN`] = 0.9 of the
//! tolerance is reached (width ~ 1/sqrt(runs): runs x (width / (0.9 tolerance))^2, at
//! least one batch on and at most twice the runs so far). Every look is a chance to stop
//! on a bound that happens to be narrow; a few planned looks instead of one after every
//! batch keep that selection small (Stein's two-stage idea, 1945, applied repeatedly),
//! and planning for a width a little under the tolerance makes the planned look the one
//! that stops, nearly always, instead of a run of looks a batch apart at the margin. On
//! the synthetic curve above, planning for the tolerance itself (margin 1) covered
//! 92.3 % for x_0.9 with 482 runs; the margin 0.9 buys 1.4 points for 50 runs. With a
//! fixed budget instead of the stopping rule the design covers 95 %: what is left of the
//! shortfall comes from the run count depending on the data.
//!
//! Two amendments where a plan no longer holds: a refit that changes the model re-plans
//! the next checkpoint from the new model's width (the plan predicted another model's;
//! on the shipped campaign's x_0.99 the knee check replaces the logit in x after about
//! 2 400 runs, whose plan would have run to the budget), and the batch before one that
//! would exceed the budget is a checkpoint (the last chance to stop on the bound).
//! Tried and set aside: a look at every change of model (92.6 % and 92.8 % over 1000
//! synthetic replications for x_0.9 and x_0.99; with the re-plan 93.8 % and 93.7 %), and
//! checks up to x_0.9 when R = 0.99, to catch a wrong model's tail sooner (89.5 % over
//! 200).
//!
//! The search stops after a batch when (in this order) the fitted x_R is inside the
//! range and its lower bound at C is within the tolerance of it at a checkpoint
//! ([`Status::Converged`]);
//! the runs at the top of the range demonstrate P(pass) >= R there (exact one-sided
//! Clopper-Pearson bound at C: x_R is above the range, [`Status::AboveRange`]); the runs
//! at the bottom show P(pass) < R there (x_R is below it, [`Status::BelowRange`]); or
//! the next batch would exceed the budget ([`Status::Budget`]).
//!
//! Everything here is a pure function of the settings and the outcomes so far, in run
//! order: the same outcomes give the same next batch, bit for bit, whatever ran them.

use super::efficiency::Info;
use crate::stats::binomial;
use crate::stats::glm::{self, Analysis, CriticalValue, Link, Obs, Scale};
use serde_json::{Value, json};

/// The candidate rates `from, from + step, ..., to`.
#[derive(Debug, Clone, PartialEq)]
pub struct Lattice {
    pub from: f64,
    pub to: f64,
    pub step: f64,
    levels: Vec<f64>,
}

/// Most candidate rates a lattice has.
pub const MAX_LEVELS: usize = 4001;

impl Lattice {
    /// The lattice over `[from, to]` whose step is the largest 1, 2 or 5 times a power
    /// of ten at most `tolerance / 2` (finer than the answer needs, so that the lattice
    /// never limits it), coarsened if that would give more than [`MAX_LEVELS`] rates.
    /// Levels are rounded to the step's decimals (17.25, not 17.250000000000004); the
    /// last is `to` itself.
    pub fn new(from: f64, to: f64, tolerance: f64) -> Lattice {
        let span = to - from;
        let mut step = nice_step(tolerance / 2.0);
        while span / step > (MAX_LEVELS - 1) as f64 {
            step = next_nice_step(step);
        }
        let decimals = (-step.log10().floor()).max(0.0) as i32 + 1;
        let round = |x: f64| {
            let f = 10f64.powi(decimals);
            (x * f).round() / f
        };
        let n = (span / step + 1e-9).floor() as usize;
        let mut levels: Vec<f64> = (0..=n).map(|k| round(from + k as f64 * step)).collect();
        if let Some(last) = levels.last_mut()
            && (to - *last).abs() <= 1e-9 * step
        {
            *last = to;
        } else {
            levels.push(to);
        }
        Lattice {
            from,
            to,
            step,
            levels,
        }
    }

    pub fn levels(&self) -> &[f64] {
        &self.levels
    }

    pub fn len(&self) -> usize {
        self.levels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    pub fn level(&self, k: usize) -> f64 {
        self.levels[k]
    }

    /// The index of the level nearest `x` (the lower one on a tie).
    pub fn nearest(&self, x: f64) -> usize {
        let k = self.levels.partition_point(|l| *l < x);
        if k == 0 {
            return 0;
        }
        if k == self.levels.len() {
            return k - 1;
        }
        if x - self.levels[k - 1] <= self.levels[k] - x {
            k - 1
        } else {
            k
        }
    }

    /// `n` levels evenly over the indices `lo..=hi` (both ends included when n >= 2).
    fn spread(&self, lo: usize, hi: usize, n: usize) -> Vec<usize> {
        if n == 1 || hi == lo {
            return vec![(lo + hi) / 2; n];
        }
        (0..n)
            .map(|j| lo + ((j * (hi - lo)) as f64 / (n - 1) as f64).round() as usize)
            .collect()
    }
}

/// The largest 1, 2 or 5 times a power of ten at most `x` (x > 0).
fn nice_step(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s <= x * (1.0 + 1e-12))
        .unwrap_or(p)
}

/// The next 1, 2 or 5 times a power of ten above the nice step `x`.
fn next_nice_step(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s > x * (1.0 + 1e-9))
        .unwrap_or(10.0 * p)
}

/// What the search aims at and how long it may go on.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// R: the pass probability whose rate is sought.
    pub reliability: f64,
    /// C of the one-sided lower bound.
    pub confidence: f64,
    /// Converged when estimate - lower bound <= tolerance (in the field's unit).
    pub tolerance: f64,
    /// Most runs.
    pub budget: u64,
    /// Runs per batch.
    pub batch: u64,
    /// The link of the primary model (None: logit), as the campaign's `fit.link`.
    pub link: Option<Link>,
    /// The flat grid the answer's efficiency is measured against (search.json's
    /// `efficiency`): the campaign's own grid on the field, within the range.
    pub reference_grid: Vec<f64>,
}

/// How a batch was placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Spread,
    Bracket,
    Optimal,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Spread => "spread",
            Phase::Bracket => "bracket",
            Phase::Optimal => "optimal",
        }
    }
}

/// Why the search stopped (or that it has not).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Running,
    Converged,
    AboveRange,
    BelowRange,
    Budget,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Converged => "converged",
            Status::AboveRange => "above_range",
            Status::BelowRange => "below_range",
            Status::Budget => "budget_spent",
        }
    }
}

/// One run's outcome: its lattice level and whether it passed.
pub type Outcome = (usize, bool);

/// The fit of the runs so far and what it says about x_R.
#[derive(Debug, Clone)]
pub struct Assessment {
    /// The automatic analysis (Err: no curve, e.g. separated data).
    pub analysis: Result<Analysis, String>,
    /// The recommended model's x_R with its bounds.
    pub critical: Option<CriticalValue>,
    pub status: Status,
}

impl Assessment {
    /// The recommended model's fit, if any.
    pub fn model(&self) -> Option<&glm::Fit> {
        self.analysis.as_ref().ok().map(|a| &a.recommended().fit)
    }
}

/// The outcomes as observations, one per level visited.
pub fn observations(lattice: &Lattice, runs: &[Outcome]) -> Vec<Obs> {
    let mut count = vec![(0u64, 0u64); lattice.len()];
    for (k, pass) in runs {
        count[*k].0 += *pass as u64;
        count[*k].1 += 1;
    }
    count
        .iter()
        .enumerate()
        .filter(|(_, (_, n))| *n > 0)
        .map(|(k, (s, n))| Obs::new(lattice.level(k), *s, *n))
        .collect()
}

/// Fits the runs so far and decides whether the search may stop (see the module
/// documentation for the order of the rules).
pub fn assess(s: &Settings, lattice: &Lattice, runs: &[Outcome]) -> Assessment {
    let data = observations(lattice, runs);
    let analysis =
        glm::fit_auto(&data, s.link, &[s.reliability], s.confidence).map_err(|e| e.to_string());
    // fit_auto computed x_R (the only p asked) at C for the recommended model.
    let critical = analysis
        .as_ref()
        .ok()
        .and_then(|a| a.recommended().critical.first().copied());
    let converged = critical.is_some_and(|c| {
        c.x.is_finite()
            && c.x >= lattice.from
            && c.x <= lattice.to
            && c.lower.is_some_and(|l| c.x - l <= s.tolerance)
    });
    let at = |k: usize| {
        data.iter()
            .find(|o| o.x == lattice.level(k))
            .map_or((0, 0), |o| (o.passes, o.trials))
    };
    let (top_s, top_n) = at(lattice.len() - 1);
    let (bot_s, bot_n) = at(0);
    let status = if converged {
        Status::Converged
    } else if top_n > 0 && binomial::exact_lower_bound(top_s, top_n, s.confidence) >= s.reliability
    {
        Status::AboveRange
    } else if bot_n > 0 && binomial::exact_upper_bound(bot_s, bot_n, s.confidence) < s.reliability {
        Status::BelowRange
    } else if runs.len() as u64 + s.batch > s.budget {
        Status::Budget
    } else {
        Status::Running
    };
    Assessment {
        analysis,
        critical,
        status,
    }
}

/// The run count of the next checkpoint after one at `n` runs that did not converge:
/// where the width of the bound (`critical`) predicts the tolerance is met, at least one
/// batch on and at most `2 n`.
pub fn next_check(s: &Settings, n: u64, critical: Option<&CriticalValue>) -> u64 {
    let width = critical
        .and_then(|c| c.lower.map(|l| c.x - l))
        .filter(|w| w.is_finite())
        .unwrap_or(f64::INFINITY);
    let want = (n as f64 * (width / (PLAN_MARGIN * s.tolerance)).powi(2)).min(2.0 * n as f64);
    (want.ceil() as u64).max(n + s.batch)
}

/// The levels of the next batch of `n` runs, and how they were chosen.
pub fn next_batch(
    s: &Settings,
    lattice: &Lattice,
    runs: &[Outcome],
    last: Option<&Assessment>,
    n: usize,
) -> (Phase, Vec<usize>) {
    let top = lattice.len() - 1;
    if runs.is_empty() {
        return (Phase::Spread, lattice.spread(0, top, n));
    }
    if let Some(f) = last.and_then(Assessment::model) {
        let checks = CHECK_RUNS.min(n / 4);
        let mut levels = optimal_runs(s, lattice, runs, f, n - checks, SLOPE_WEIGHT);
        // The model checks: below x_R, spread over [from, x_R] batch after batch.
        let x_r = f.critical_x(s.reliability).clamp(lattice.from, lattice.to);
        let batch = runs.len() / n.max(1);
        for j in 0..checks {
            let q = van_der_corput((batch * checks + j) as u64 + 1);
            levels.push(lattice.nearest(lattice.from + q * (x_r - lattice.from)));
        }
        return (Phase::Optimal, levels);
    }
    let max_pass = runs.iter().filter(|r| r.1).map(|r| r.0).max();
    let min_fail = runs.iter().filter(|r| !r.1).map(|r| r.0).min();
    let levels = match (max_pass, min_fail) {
        (Some(_), None) => vec![top; n],
        (None, _) => vec![0; n],
        (Some(p), Some(f)) => {
            let (mut lo, mut hi) = (p.min(f), p.max(f));
            if hi - lo < 2 {
                lo = lo.saturating_sub(2);
                hi = (hi + 2).min(top);
            }
            lattice.spread(lo, hi, n)
        }
    };
    (Phase::Bracket, levels)
}

/// Runs of each optimal batch placed below x_R to check the model's tail.
pub const CHECK_RUNS: usize = 2;

/// The base-2 van der Corput sequence: 1/2, 1/4, 3/4, 1/8, 5/8, ... (k >= 1).
fn van_der_corput(mut k: u64) -> f64 {
    let (mut q, mut f) = (0.0, 0.5);
    while k > 0 {
        q += f * (k & 1) as f64;
        k >>= 1;
        f *= 0.5;
    }
    q
}

/// `n` levels placed one at a time, each where it most lowers the relative variance of
/// u_R plus `lambda` times that of the slope (module documentation, phase 3).
fn optimal_runs(
    s: &Settings,
    lattice: &Lattice,
    runs: &[Outcome],
    f: &glm::Fit,
    n: usize,
    lambda: f64,
) -> Vec<usize> {
    let (link, scale) = (f.link, f.scale);
    let us: Vec<f64> = lattice.levels().iter().map(|x| scale.apply(*x)).collect();
    let ws: Vec<f64> = us
        .iter()
        .map(|u| link.fisher_weight(f.intercept + f.slope * u))
        .collect();
    let mut m = Info::default();
    for (k, _) in runs {
        m.add(ws[*k], us[*k]);
    }
    let u_r = f.u_critical(s.reliability);
    let u_r = if u_r.is_finite() {
        u_r
    } else {
        us[us.len() / 2]
    };
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let Info { a, b, c } = m;
        let det = a * c - b * b;
        let mut best = (f64::NEG_INFINITY, nearest_u(&us, u_r));
        if det.is_finite() && det > 0.0 {
            // M^-1 x = [c -b; -b a] x / det.
            let minv = |x0: f64, x1: f64| ((c * x0 - b * x1) / det, (a * x1 - b * x0) / det);
            // M^-1 c and M^-1 e (e = [0, 1], the slope), with c^T M^-1 c and e^T M^-1 e.
            let (m0, m1) = minv(1.0, u_r);
            let (e0, e1) = minv(0.0, 1.0);
            let (vc, ve) = (m0 + m1 * u_r, e1);
            for (k, (&u, &w)) in us.iter().zip(&ws).enumerate() {
                if w <= 0.0 {
                    continue;
                }
                let (q0, q1) = minv(1.0, u);
                let vv = q0 + q1 * u;
                let (cv, ev) = (m0 + m1 * u, e0 + e1 * u);
                let gain = w * (cv * cv / vc + lambda * ev * ev / ve) / (1.0 + w * vv);
                if gain > best.0 {
                    best = (gain, k);
                }
            }
        }
        let k = best.1;
        m.add(ws[k], us[k]);
        out.push(k);
    }
    out
}

/// lambda: the weight of the slope's relative variance against that of u_R in the
/// criterion of the optimal phase (module documentation).
pub const SLOPE_WEIGHT: f64 = 0.5;

/// A checkpoint is planned where the width is predicted to be this fraction of the
/// tolerance (module documentation).
pub const PLAN_MARGIN: f64 = 0.9;

fn nearest_u(us: &[f64], u: f64) -> usize {
    us.iter()
        .enumerate()
        .min_by(|x, y| (x.1 - u).abs().total_cmp(&(y.1 - u).abs()))
        .map_or(0, |(k, _)| k)
}

/// A critical value as JSON numbers (null where unbounded).
pub fn critical_json(c: &CriticalValue) -> Value {
    json!({
        "estimate": c.x,
        "lower_bound": c.lower,
        "upper_bound": c.upper,
        "extrapolated": c.extrapolated,
        "bracketed": c.bracketed,
    })
}

/// The model's name and link of an analysis ("logit in x", "logit", "linear").
pub fn model_names(f: &glm::Fit) -> (String, &'static str, &'static str) {
    (
        glm::model_name(f.link, f.scale),
        f.link.name(),
        match f.scale {
            Scale::Linear => "x",
            Scale::Log => "ln x",
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_levels_are_round_and_end_at_to() {
        let l = Lattice::new(5.0, 45.0, 0.5);
        assert_eq!(l.step, 0.2);
        assert_eq!(l.len(), 201);
        assert_eq!(l.level(1), 5.2);
        assert_eq!(l.level(62), 17.4);
        assert_eq!(*l.levels().last().unwrap(), 45.0);
        let l = Lattice::new(0.0, 1.0, 0.3);
        assert_eq!(l.step, 0.1);
        assert_eq!(l.levels().len(), 11);
        // A range that is not a whole number of steps still ends at `to`.
        let l = Lattice::new(1.0, 2.05, 0.2);
        assert_eq!(*l.levels().last().unwrap(), 2.05);
        assert_eq!(l.nearest(1.04), 0);
        assert_eq!(l.nearest(1.06), 1);
        assert_eq!(l.nearest(99.0), l.len() - 1);
        // Never more than MAX_LEVELS levels.
        assert!(Lattice::new(0.0, 1e6, 0.5).len() <= MAX_LEVELS);
    }

    #[test]
    fn van_der_corput_fills_the_unit_interval() {
        let v: Vec<f64> = (1..=4).map(van_der_corput).collect();
        assert_eq!(v, vec![0.5, 0.25, 0.75, 0.125]);
    }

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.25), 0.2);
        assert_eq!(nice_step(0.5), 0.5);
        assert_eq!(nice_step(3.0), 2.0);
        assert_eq!(nice_step(0.099), 0.05);
        assert_eq!(next_nice_step(0.2), 0.5);
        assert_eq!(next_nice_step(0.5), 1.0);
        assert_eq!(next_nice_step(2.0), 5.0);
    }

    fn settings(r: f64) -> Settings {
        Settings {
            reliability: r,
            confidence: 0.95,
            tolerance: 0.5,
            budget: 10_000,
            batch: 16,
            link: None,
            reference_grid: Vec::new(),
        }
    }

    #[test]
    fn first_batch_spreads_over_the_range_and_brackets_follow_the_data() {
        let l = Lattice::new(5.0, 45.0, 0.5);
        let s = settings(0.9);
        let (ph, first) = next_batch(&s, &l, &[], None, 5);
        assert_eq!(ph, Phase::Spread);
        assert_eq!(first, vec![0, 50, 100, 150, 200]);
        // All passed: the top of the range.
        let runs: Vec<Outcome> = first.iter().map(|k| (*k, true)).collect();
        let a = assess(&s, &l, &runs);
        assert!(a.model().is_none());
        assert_eq!(
            next_batch(&s, &l, &runs, Some(&a), 3),
            (Phase::Bracket, vec![200; 3])
        );
        // Separated: evenly over the gap between the highest pass and the lowest failure.
        let runs = vec![(0, true), (50, true), (100, false), (150, false)];
        let a = assess(&s, &l, &runs);
        assert_eq!(
            next_batch(&s, &l, &runs, Some(&a), 3),
            (Phase::Bracket, vec![50, 75, 100])
        );
    }

    #[test]
    fn the_optimal_phase_places_runs_around_the_quantile() {
        // Data from a logistic curve with x_0.5 = 20, scale 2: x_0.9 = 20 - 2 ln 9 = 15.6.
        let l = Lattice::new(5.0, 45.0, 0.5);
        let s = settings(0.9);
        let mut runs = Vec::new();
        for k in (0..l.len()).step_by(10) {
            let p = 1.0 / (1.0 + ((l.level(k) - 20.0) / 2.0).exp());
            for j in 0..20 {
                runs.push((k, (j as f64 + 0.5) / 20.0 < p));
            }
        }
        let a = assess(&s, &l, &runs);
        let f = a.model().expect("a curve");
        assert!(
            (f.critical_x(0.9) - 15.6).abs() < 1.5,
            "{}",
            f.critical_x(0.9)
        );
        let (ph, next) = next_batch(&s, &l, &runs, Some(&a), 16);
        assert_eq!(ph, Phase::Optimal);
        // The fitted curve's rates at eta = z: x(z) = (z - b0) / b1 (u = x here).
        assert_eq!(f.scale, Scale::Linear);
        let x_at = |z: f64| (z - f.intercept) / f.slope;
        let x_r = f.critical_x(0.9);
        // lambda = 0.5: between P(pass) = 0.95 and 0.05; the checks below the estimate.
        for (j, k) in next.iter().enumerate() {
            let x = l.level(*k);
            if j < 16 - CHECK_RUNS {
                assert!((x_at(2.944)..=x_at(-2.944)).contains(&x), "run {j}: {x}");
            } else {
                assert!(x <= x_r + l.step, "check run {j}: {x} above {x_r}");
            }
        }
        // A long sequence converges to the optimal design of its criterion (Wynn 1970;
        // Wu & Wynn 1978), the 180 runs above soon outweighed: 4000 runs, and the
        // fit's curve taken for the truth.
        // lambda = 0, the c-optimal rule alone: for the logit at R = 0.9 the c-optimal
        // design is the single rate x_0.9 (Elfving; tests/data/stats/
        // design_efficiency_scipy.json, "logit x ... R = 0.9"), so the runs go there.
        let n = 4000;
        let c_only = optimal_runs(&s, &l, &runs, f, n, 0.0);
        let near = c_only
            .iter()
            .filter(|k| (l.level(**k) - x_r).abs() <= 0.5)
            .count();
        assert!(near >= n * 9 / 10, "{near} of {n} within 0.5 of {x_r}");
        // lambda large, the slope alone: its optimal design for the logit has equal
        // weights at eta = +-z*, z* tanh(z*/2) = 2, z* = 2.3994 (P = 0.917 and 0.083).
        let slope_only = optimal_runs(&s, &l, &runs, f, n, 1e9);
        let (lo, hi) = (x_at(2.3994), x_at(-2.3994));
        let at_lo = slope_only
            .iter()
            .filter(|k| (l.level(**k) - lo).abs() <= 0.5)
            .count();
        let at_hi = slope_only
            .iter()
            .filter(|k| (l.level(**k) - hi).abs() <= 0.5)
            .count();
        assert!(
            at_lo + at_hi >= n * 9 / 10,
            "{at_lo} near {lo}, {at_hi} near {hi} of {n}"
        );
        assert!(
            at_lo.abs_diff(at_hi) <= n / 10,
            "{at_lo} near {lo}, {at_hi} near {hi}"
        );
    }

    #[test]
    fn edges_of_the_range_stop_the_search() {
        let l = Lattice::new(5.0, 45.0, 0.5);
        let s = settings(0.9);
        // 29 clean runs at the top: the exact lower bound 0.05^(1/29) = 0.9019 >= 0.9.
        let runs: Vec<Outcome> = vec![(l.len() - 1, true); 29];
        assert_eq!(assess(&s, &l, &runs).status, Status::AboveRange);
        let runs: Vec<Outcome> = vec![(l.len() - 1, true); 28];
        assert_eq!(assess(&s, &l, &runs).status, Status::Running);
        let runs: Vec<Outcome> = vec![(0, false); 2];
        assert_eq!(assess(&s, &l, &runs).status, Status::BelowRange);
        let s = Settings { budget: 17, ..s };
        let runs: Vec<Outcome> = vec![(3, true), (5, false)];
        assert_eq!(assess(&s, &l, &runs).status, Status::Budget);
    }
}
