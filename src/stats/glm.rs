//! The pass-probability curve: P(pass | x) as a binomial generalised linear model in the
//! tumble rate x, its critical values x_p with profile-likelihood confidence bounds, a
//! pointwise confidence band, goodness of fit, and the check for (and remedy of) a knee.
//!
//! # Model
//!
//! Observation i is s_i passes in n_i runs at rate x_i (runs at the same x grouped,
//! [`group_runs`]). With u = x ([`Scale::Linear`]) or u = ln x ([`Scale::Log`]) and a
//! link g ([`Link`]),
//!
//! ```text
//!   g(P(pass | x)) = eta = b0 + b1 u,      s_i ~ Binomial(n_i, mu_i),  mu_i = g^{-1}(eta_i)
//!   l(b) = sum_i s_i ln mu_i + f_i ln(1 - mu_i)                     (f_i = n_i - s_i)
//!   D = 2 sum_i [ s_i ln(s_i / (n_i mu_i)) + f_i ln(f_i / (n_i (1 - mu_i))) ]   (0 ln 0 = 0)
//! ```
//!
//! [`fit`] maximises l by Fisher scoring (= iteratively reweighted least squares;
//! McCullagh & Nelder 1989, "Generalized Linear Models", 2nd ed., §2.5 and ch. 4):
//!
//! ```text
//!   score   U = sum_i (s_i - n_i mu_i) h_i [1, u_i]^T,         h = (dmu/deta) / (mu (1 - mu))
//!   info    I = sum_i n_i w_i [1, u_i] [1, u_i]^T,              w = (dmu/deta)^2 / (mu (1 - mu))
//!   b <- b + I^{-1} U   (halved up to 40 times while D increases beyond rounding)
//! ```
//!
//! started as R's `glm` does (mu = (s + 1/2) / (n + 1), one weighted least-squares step),
//! with u centred and scaled inside, and stopped as R's `glm.control` does, |D - D_old| /
//! (|D| + 0.1) < 1e-10, once the Fisher step is also negligible ([`STEP_TOLERANCE`]),
//! at most 100 iterations. The covariance is I^{-1} at the estimate
//! (the expected information: what R's `glm` and statsmodels' `GLM` report; for the
//! logit it equals the observed information).
//!
//! The maximum-likelihood estimate exists exactly when the data are not (quasi-)
//! completely separated (Albert & Anderson 1984, Biometrika 71(1) 1-10). With one
//! covariate that is decided from the data before fitting: the fit is refused
//! ([`GlmError::Separation`]) when every pass lies at or below every failure in x (or at
//! or above), since then the likelihood only grows as the curve steepens into a step.
//!
//! # Critical values
//!
//! x_p, the rate where P(pass) = p, is u_p = (g(p) - b0) / b1 mapped back through the
//! scale. Its one-sided lower confidence bound at level C is from the profile likelihood
//! (Venzon & Moolgavkar 1988, Applied Statistics 37(1) 87-94; Pawitan 2001, "In All
//! Likelihood", §9.3): re-parameterise eta = g(p) + b (u - u0), so that u0 is u_p, and
//!
//! ```text
//!   l_p(u0) = max_b l,    r(u0) = sign(u_p - u0) sqrt(2 (l^ - l_p(u0))),
//!   lower bound: the u0 < u_p with r(u0) = z_C = Phi^{-1}(C);  upper: u0 > u_p, r = -z_C.
//! ```
//!
//! As u0 runs off to either side the best constrained curve flattens into a constant, so
//! r tends to sqrt(D_null - D), the slope's likelihood-ratio statistic: when that is
//! below z_C the confidence set reaches to infinity and the bound is reported as `None`
//! (unbounded), never as a number. Otherwise the root is bracketed by stepping out from
//! u_p in steps doubling from one delta-method standard error, then Brent's method; the
//! bound is the first crossing met walking out from u_p (r is monotone there in every
//! case we have seen; a profile that crossed back would make the set a union of
//! intervals, which this does not look for).
//! The lower and upper bounds at C together make a two-sided interval at 2C - 1.
//!
//! # The knee
//!
//! A design whose runs all pass up to some rate and then fail increasingly often is not
//! what a symmetric two-parameter curve looks like: fitted over the whole sweep, the
//! logit's slope is set by the slow decline at high rates, and its mirror-image lower
//! tail predicts failures where none occur, putting x_0.99 far below the last rate that
//! never failed. [`Fit::knee_check`] tests for exactly that; [`fit_auto`] runs it and, when
//! it fires, also fits the remedy. See [`fit_auto`] for the choice of remedy and the
//! numbers behind it.
use std::fmt;

use serde::Serialize;

use crate::stats::normal;
use crate::stats::special;

/// Largest number of Fisher-scoring iterations (R's default is 25; the start is close
/// enough that the usual count is 4-15).
pub const MAX_ITERATIONS: usize = 100;
/// R's `glm.control(epsilon)`: stop when |D - D_old| / (|D| + 0.1) is below it.
pub const DEVIANCE_TOLERANCE: f64 = 1e-10;
/// Besides R's criterion, the Fisher step must be this small in the information metric
/// (delta^T I delta < 1e-16 (|D| + 1), in deviance units), or R's criterion must have
/// held for five iterations more: R's criterion alone leaves the coefficients uncertain
/// at the sqrt(1e-10 D) level, 2e-6 relative for a cloglog on 300 runs against
/// statsmodels run to 1e-14; this puts them within about 1e-7 standard errors of the
/// maximum. Fisher scoring converges linearly for non-canonical links, so it costs one
/// to three more iterations.
pub const STEP_TOLERANCE: f64 = 1e-16;
/// Level of the knee check in [`fit_auto`]: the knee is reported when the fit gives the
/// observed failure-free region a probability below this.
pub const KNEE_ALPHA: f64 = 0.05;
/// Level of the goodness-of-fit warning in [`fit_auto`].
pub const GOF_ALPHA: f64 = 0.05;

// ---------------------------------------------------------------------------------------
// Data
// ---------------------------------------------------------------------------------------

/// Runs at one rate: `passes` of `trials` passed at `x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Obs {
    pub x: f64,
    pub passes: u64,
    pub trials: u64,
}

impl Obs {
    pub fn new(x: f64, passes: u64, trials: u64) -> Self {
        Self { x, passes, trials }
    }

    pub fn failures(&self) -> u64 {
        self.trials.saturating_sub(self.passes)
    }

    /// Observed pass fraction s / n.
    pub fn fraction(&self) -> f64 {
        self.passes as f64 / self.trials as f64
    }
}

/// Groups per-run outcomes (x, passed) into one [`Obs`] per distinct x (exact equality),
/// sorted by x. A NaN x stays a group of its own (and [`fit`] then refuses it).
pub fn group_runs(runs: &[(f64, bool)]) -> Vec<Obs> {
    let mut v = runs.to_vec();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Obs> = Vec::new();
    for (x, pass) in v {
        match out.last_mut() {
            Some(o) if o.x == x => {
                o.trials += 1;
                o.passes += pass as u64;
            }
            _ => out.push(Obs::new(x, pass as u64, 1)),
        }
    }
    out
}

/// Merges observations at equal x and sorts them by x (input already validated).
fn merge(data: &[Obs]) -> Vec<Obs> {
    let mut v = data.to_vec();
    v.sort_by(|a, b| a.x.total_cmp(&b.x));
    let mut out: Vec<Obs> = Vec::with_capacity(v.len());
    for o in v {
        match out.last_mut() {
            Some(m) if m.x == o.x => {
                m.passes += o.passes;
                m.trials += o.trials;
            }
            _ => out.push(o),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// Links and scales
// ---------------------------------------------------------------------------------------

/// The link g between the pass probability mu and the linear predictor eta.
///
/// - logit: eta = ln(mu / (1 - mu)), mu = 1 / (1 + e^-eta); symmetric.
/// - probit: eta = Phi^{-1}(mu), mu = Phi(eta); symmetric, lighter tails than the logit.
/// - cloglog: eta = ln(-ln(1 - mu)), mu = 1 - exp(-e^eta); asymmetric: as eta grows,
///   1 - mu = exp(-e^eta) vanishes double-exponentially (a sharp approach to
///   P(pass) = 1), while as eta falls mu ~ e^eta decays only exponentially.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Link {
    Logit,
    Probit,
    Cloglog,
}

/// Everything a fit needs from the link at one eta, each computed without cancellation.
#[derive(Debug, Clone, Copy)]
struct LinkEval {
    mu: f64,
    /// 1 - mu
    mu_c: f64,
    ln_mu: f64,
    ln_mu_c: f64,
    /// (dmu/deta) / (mu (1 - mu)): the score factor
    h: f64,
    /// (dmu/deta)^2 / (mu (1 - mu)): the Fisher weight per trial
    w: f64,
}

/// ln(1 + e^t) without overflow.
fn softplus(t: f64) -> f64 {
    t.max(0.0) + (-t.abs()).exp().ln_1p()
}

/// ln Phi(t): direct above -35, else the asymptotic series of the Mills ratio
/// (Abramowitz & Stegun 26.2.12), whose fourth term is below 1e-9 relative there.
fn ln_phi_cdf(t: f64) -> f64 {
    if t > -35.0 {
        normal::cdf(t).ln()
    } else {
        let t2 = t * t;
        -0.5 * t2 - 0.5 * (2.0 * std::f64::consts::PI).ln() - (-t).ln()
            + (1.0 - 1.0 / t2 + 3.0 / (t2 * t2) - 15.0 / (t2 * t2 * t2)).ln()
    }
}

/// phi(t) / Phi(-t) for t > 35 (the same series).
fn inverse_mills(t: f64) -> f64 {
    let t2 = t * t;
    t / (1.0 - 1.0 / t2 + 3.0 / (t2 * t2) - 15.0 / (t2 * t2 * t2))
}

impl Link {
    /// Fisher information per Bernoulli observation at `eta`: (dmu/deta)^2 / (mu (1 - mu))
    /// (0 where the variance vanishes or the derivative is not finite).
    pub fn fisher_weight(self, eta: f64) -> f64 {
        let d = self.inverse_derivative(eta);
        let v = self.inverse(eta) * self.inverse_complement(eta);
        if v > 0.0 && d.is_finite() {
            (d * d / v).max(0.0)
        } else {
            0.0
        }
    }

    pub const ALL: [Link; 3] = [Link::Logit, Link::Probit, Link::Cloglog];

    pub fn name(self) -> &'static str {
        match self {
            Link::Logit => "logit",
            Link::Probit => "probit",
            Link::Cloglog => "cloglog",
        }
    }

    /// "logit", "probit" or "cloglog" (case and surrounding space ignored).
    pub fn parse(s: &str) -> Option<Link> {
        let s = s.trim();
        Link::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s))
    }

    /// g(mu).
    pub fn link(self, mu: f64) -> f64 {
        match self {
            Link::Logit => mu.ln() - (-mu).ln_1p(),
            Link::Probit => {
                if mu > 0.5 {
                    -normal::quantile(1.0 - mu)
                } else {
                    normal::quantile(mu)
                }
            }
            Link::Cloglog => (-(-mu).ln_1p()).ln(),
        }
    }

    /// g^{-1}(eta) = mu.
    pub fn inverse(self, eta: f64) -> f64 {
        self.eval(eta).mu
    }

    /// 1 - g^{-1}(eta), accurate where mu is close to 1.
    pub fn inverse_complement(self, eta: f64) -> f64 {
        self.eval(eta).mu_c
    }

    /// dmu/deta at eta (the derivative of the inverse link).
    pub fn inverse_derivative(self, eta: f64) -> f64 {
        match self {
            Link::Logit => {
                let e = self.eval(eta);
                e.mu * e.mu_c
            }
            Link::Probit => normal::pdf(eta),
            Link::Cloglog => (eta - eta.exp()).exp(),
        }
    }

    /// g'(mu) = 1 / (dmu/deta at g(mu)).
    pub fn derivative(self, mu: f64) -> f64 {
        1.0 / self.inverse_derivative(self.link(mu))
    }

    fn eval(self, eta: f64) -> LinkEval {
        match self {
            Link::Logit => {
                let e = (-eta.abs()).exp();
                let (mu, mu_c) = if eta >= 0.0 {
                    (1.0 / (1.0 + e), e / (1.0 + e))
                } else {
                    (e / (1.0 + e), 1.0 / (1.0 + e))
                };
                LinkEval {
                    mu,
                    mu_c,
                    ln_mu: -softplus(-eta),
                    ln_mu_c: -softplus(eta),
                    h: 1.0,
                    w: mu * mu_c,
                }
            }
            Link::Probit => {
                let mu = normal::cdf(eta);
                let mu_c = normal::sf(eta);
                let d = normal::pdf(eta);
                let h = if eta.abs() <= 35.0 {
                    d / (mu * mu_c)
                } else {
                    inverse_mills(eta.abs())
                };
                LinkEval {
                    mu,
                    mu_c,
                    ln_mu: ln_phi_cdf(eta),
                    ln_mu_c: ln_phi_cdf(-eta),
                    h,
                    w: d * h,
                }
            }
            Link::Cloglog => {
                let t = eta.exp();
                let mu_c = (-t).exp();
                let mu = -(-t).exp_m1();
                // ln(1 - e^-t) = ln t - t/2 + O(t^2) for small t
                let (ln_mu, h) = if eta < -30.0 {
                    (eta - 0.5 * t, 1.0 + 0.5 * t)
                } else {
                    (mu.ln(), t / mu)
                };
                let w = if eta < -30.0 {
                    t * (1.0 - 0.5 * t)
                } else {
                    (2.0 * eta - t).exp() / mu
                };
                LinkEval {
                    mu,
                    mu_c,
                    ln_mu,
                    ln_mu_c: -t,
                    h,
                    w,
                }
            }
        }
    }
}

impl std::str::FromStr for Link {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Link::parse(s).ok_or_else(|| {
            format!("unknown link {s:?}: expected one of \"logit\", \"probit\", \"cloglog\"")
        })
    }
}

impl fmt::Display for Link {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The covariate of the linear predictor: u = x or u = ln x (x > 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    Linear,
    Log,
}

impl Scale {
    pub const ALL: [Scale; 2] = [Scale::Linear, Scale::Log];

    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }

    /// "linear" or "log" (case and surrounding space ignored).
    pub fn parse(s: &str) -> Option<Scale> {
        let s = s.trim();
        Scale::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s))
    }

    /// u(x).
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Scale::Linear => x,
            Scale::Log => x.ln(),
        }
    }

    /// x(u).
    pub fn invert(self, u: f64) -> f64 {
        match self {
            Scale::Linear => u,
            Scale::Log => u.exp(),
        }
    }
}

/// "logit in x", "cloglog in ln x": a model's name for messages.
pub fn model_name(link: Link, scale: Scale) -> String {
    match scale {
        Scale::Linear => format!("{link} in x"),
        Scale::Log => format!("{link} in ln x"),
    }
}

// ---------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------

/// Why a curve cannot be fitted (or a request cannot be answered).
#[derive(Debug, Clone, PartialEq)]
pub enum GlmError {
    /// No observations.
    Empty,
    /// Observation `index` has a non-finite x.
    NonFinite { index: usize, x: f64 },
    /// Observation `index` has no trials or more passes than trials.
    InvalidCounts {
        index: usize,
        x: f64,
        passes: u64,
        trials: u64,
    },
    /// The log scale needs x > 0.
    NonPositiveForLog { index: usize, x: f64 },
    /// Fewer than two distinct rates: no slope can be estimated.
    FewerThanTwoX { distinct: usize },
    /// Every run passed (or every run failed): the likelihood rises without bound as the
    /// curve moves away, so there is no finite estimate.
    NoVariation { all_pass: bool, runs: u64 },
    /// (Quasi-)complete separation: all passes on one side of all failures in x.
    /// `decreasing`: passes at x <= `pass_edge`, failures at x >= `fail_edge` (else the
    /// mirror image). `quasi`: the edges coincide, one rate having both outcomes.
    Separation {
        quasi: bool,
        decreasing: bool,
        pass_edge: f64,
        fail_edge: f64,
        pass_runs: u64,
        fail_runs: u64,
    },
    /// A probability or confidence level outside its open interval.
    InvalidLevel { what: &'static str, value: f64 },
}

impl fmt::Display for GlmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GlmError::Empty => write!(f, "no runs to fit a pass-probability curve to"),
            GlmError::NonFinite { index, x } => write!(
                f,
                "observation {index} has rate x = {x}: every rate must be a finite number"
            ),
            GlmError::InvalidCounts {
                index,
                x,
                passes,
                trials,
            } => write!(
                f,
                "observation {index} (x = {x}) has {passes} passes in {trials} runs: \
                 each rate needs at least one run and no more passes than runs"
            ),
            GlmError::NonPositiveForLog { index, x } => write!(
                f,
                "observation {index} has rate x = {x}: a curve in ln x needs every rate \
                 above 0; fit it in x instead or leave out the zero-rate runs"
            ),
            GlmError::FewerThanTwoX { distinct } => write!(
                f,
                "the runs are at {distinct} distinct rate(s): a pass-probability curve \
                 needs runs at two or more rates"
            ),
            GlmError::NoVariation { all_pass, runs } => {
                let (what, hint) = if *all_pass {
                    (
                        "passed",
                        "extend the sweep to higher rates until some runs fail",
                    )
                } else {
                    (
                        "failed",
                        "extend the sweep to lower rates until some runs pass",
                    )
                };
                write!(
                    f,
                    "all {runs} runs {what}: the curve has no finite maximum-likelihood \
                     fit (it can always be moved further out); {hint}"
                )
            }
            GlmError::Separation {
                quasi,
                decreasing,
                pass_edge,
                fail_edge,
                pass_runs,
                fail_runs,
            } => {
                let (pw, fw) = if *decreasing {
                    ("at or below", "at or above")
                } else {
                    ("at or above", "at or below")
                };
                let kind = if *quasi {
                    "quasi-complete separation"
                } else {
                    "complete separation"
                };
                write!(
                    f,
                    "{kind}: all {pass_runs} passing runs are {pw} x = {pass_edge} and all \
                     {fail_runs} failing runs are {fw} x = {fail_edge}, so the likelihood \
                     keeps rising as the curve steepens into a step and there is no finite \
                     maximum-likelihood fit"
                )?;
                if *quasi {
                    write!(
                        f,
                        " (only x = {pass_edge} has both outcomes); add runs at rates on \
                         both sides close to {pass_edge}"
                    )
                } else {
                    write!(
                        f,
                        "; the data only say the pass probability steps somewhere between \
                         {pass_edge} and {fail_edge}: add runs at rates in between"
                    )
                }
            }
            GlmError::InvalidLevel { what, value } => {
                write!(f, "{what} = {value} must lie strictly between 0 and 1")
            }
        }
    }
}

impl std::error::Error for GlmError {}

fn check_level(what: &'static str, value: f64) -> Result<(), GlmError> {
    if value > 0.0 && value < 1.0 {
        Ok(())
    } else {
        Err(GlmError::InvalidLevel { what, value })
    }
}

/// Validates the data for a fit in `scale` and returns them merged and sorted.
fn validate(data: &[Obs], scale: Scale) -> Result<Vec<Obs>, GlmError> {
    if data.is_empty() {
        return Err(GlmError::Empty);
    }
    for (index, o) in data.iter().enumerate() {
        if !o.x.is_finite() {
            return Err(GlmError::NonFinite { index, x: o.x });
        }
        if o.trials == 0 || o.passes > o.trials {
            return Err(GlmError::InvalidCounts {
                index,
                x: o.x,
                passes: o.passes,
                trials: o.trials,
            });
        }
        if scale == Scale::Log && o.x <= 0.0 {
            return Err(GlmError::NonPositiveForLog { index, x: o.x });
        }
    }
    let m = merge(data);
    if m.len() < 2 {
        return Err(GlmError::FewerThanTwoX { distinct: m.len() });
    }
    let passes: u64 = m.iter().map(|o| o.passes).sum();
    let runs: u64 = m.iter().map(|o| o.trials).sum();
    if passes == 0 || passes == runs {
        return Err(GlmError::NoVariation {
            all_pass: passes == runs,
            runs,
        });
    }
    // Separation (Albert & Anderson 1984) with one covariate: compare the ranges in x of
    // the passes and of the failures.
    let with_pass = m.iter().filter(|o| o.passes > 0);
    let with_fail = m.iter().filter(|o| o.failures() > 0);
    let pass_lo = with_pass.clone().map(|o| o.x).fold(f64::INFINITY, f64::min);
    let pass_hi = with_pass.map(|o| o.x).fold(f64::NEG_INFINITY, f64::max);
    let fail_lo = with_fail.clone().map(|o| o.x).fold(f64::INFINITY, f64::min);
    let fail_hi = with_fail.map(|o| o.x).fold(f64::NEG_INFINITY, f64::max);
    let fail_runs = runs - passes;
    if pass_hi <= fail_lo {
        return Err(GlmError::Separation {
            quasi: pass_hi == fail_lo,
            decreasing: true,
            pass_edge: pass_hi,
            fail_edge: fail_lo,
            pass_runs: passes,
            fail_runs,
        });
    }
    if fail_hi <= pass_lo {
        return Err(GlmError::Separation {
            quasi: fail_hi == pass_lo,
            decreasing: false,
            pass_edge: pass_lo,
            fail_edge: fail_hi,
            pass_runs: passes,
            fail_runs,
        });
    }
    Ok(m)
}

// ---------------------------------------------------------------------------------------
// Fitting
// ---------------------------------------------------------------------------------------

/// A fitted curve g(P(pass | x)) = intercept + slope u(x).
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    pub link: Link,
    pub scale: Scale,
    /// b0 of eta = b0 + b1 u, u = x or ln x.
    pub intercept: f64,
    /// b1 (< 0 when the pass probability falls with the rate).
    pub slope: f64,
    /// Inverse expected Fisher information at the estimate, order (intercept, slope).
    pub covariance: [[f64; 2]; 2],
    pub intercept_se: f64,
    pub slope_se: f64,
    /// Residual deviance D (grouped binomial: against the saturated model of one
    /// probability per distinct x).
    pub deviance: f64,
    /// Deviance of the intercept-only model.
    pub null_deviance: f64,
    /// Full binomial log-likelihood, with the ln C(n, s) terms (as R and statsmodels).
    pub log_likelihood: f64,
    /// -2 log_likelihood + 2 * 2.
    pub aic: f64,
    /// Total number of runs.
    pub runs: u64,
    /// Number of distinct rates.
    pub points: usize,
    pub iterations: usize,
    pub converged: bool,
    /// The merged, sorted observations the curve was fitted to.
    #[serde(skip)]
    pub data: Vec<Obs>,
    /// Trial-weighted mean and standard deviation of u (the internal centring).
    #[serde(skip)]
    center: (f64, f64),
}

/// The arrays of a fit: u, passes, failures, trials (as f64).
struct Design {
    u: Vec<f64>,
    s: Vec<f64>,
    f: Vec<f64>,
    n: Vec<f64>,
}

impl Design {
    fn new(data: &[Obs], scale: Scale) -> Self {
        Self {
            u: data.iter().map(|o| scale.apply(o.x)).collect(),
            s: data.iter().map(|o| o.passes as f64).collect(),
            f: data.iter().map(|o| o.failures() as f64).collect(),
            n: data.iter().map(|o| o.trials as f64).collect(),
        }
    }

    /// Kernel log-likelihood sum s ln mu + f ln(1 - mu) at the etas given by `eta(i)`.
    fn loglik(&self, link: Link, eta: impl Fn(usize) -> f64) -> f64 {
        let mut l = 0.0;
        for i in 0..self.u.len() {
            let e = link.eval(eta(i));
            if self.s[i] > 0.0 {
                l += self.s[i] * e.ln_mu;
            }
            if self.f[i] > 0.0 {
                l += self.f[i] * e.ln_mu_c;
            }
        }
        if l.is_nan() { f64::NEG_INFINITY } else { l }
    }

    /// Kernel log-likelihood of the saturated model.
    fn saturated(&self) -> f64 {
        let mut l = 0.0;
        for i in 0..self.u.len() {
            if self.s[i] > 0.0 {
                l += self.s[i] * (self.s[i] / self.n[i]).ln();
            }
            if self.f[i] > 0.0 {
                l += self.f[i] * (self.f[i] / self.n[i]).ln();
            }
        }
        l
    }
}

/// Solves the 2x2 system [a b; b c] v = r; None if singular.
fn solve2(a: f64, b: f64, c: f64, r0: f64, r1: f64) -> Option<[f64; 2]> {
    let det = a * c - b * b;
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    Some([(c * r0 - b * r1) / det, (a * r1 - b * r0) / det])
}

/// Fits g(P(pass | x)) = b0 + b1 u(x) by maximum likelihood (Fisher scoring with step
/// halving; see the module documentation). The data need not be grouped or sorted.
pub fn fit(data: &[Obs], link: Link, scale: Scale) -> Result<Fit, GlmError> {
    let data = validate(data, scale)?;
    let d = Design::new(&data, scale);
    let k = data.len();
    let total: f64 = d.n.iter().sum();
    let mean = (0..k).map(|i| d.n[i] * d.u[i]).sum::<f64>() / total;
    let sd = ((0..k)
        .map(|i| d.n[i] * (d.u[i] - mean).powi(2))
        .sum::<f64>()
        / total)
        .sqrt();
    let uc: Vec<f64> = d.u.iter().map(|u| (u - mean) / sd).collect();
    let sat = d.saturated();
    let dev_of = |c: [f64; 2]| 2.0 * (sat - d.loglik(link, |i| c[0] + c[1] * uc[i]));

    // Start (R's binomial()$initialize and the first IRLS step): weighted least squares
    // of the working response at mu = (s + 1/2) / (n + 1).
    let (mut a, mut b, mut cc, mut r0, mut r1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..k {
        let mu0 = (d.s[i] + 0.5) / (d.n[i] + 1.0);
        let eta0 = link.link(mu0);
        let dmu = link.inverse_derivative(eta0);
        let z = eta0 + (d.s[i] / d.n[i] - mu0) / dmu;
        let w = d.n[i] * dmu * dmu / (mu0 * (1.0 - mu0));
        a += w;
        b += w * uc[i];
        cc += w * uc[i] * uc[i];
        r0 += w * z;
        r1 += w * z * uc[i];
    }
    let pooled = link.link(d.s.iter().sum::<f64>() / total);
    let mut c = solve2(a, b, cc, r0, r1).unwrap_or([pooled, 0.0]);
    let mut dev = dev_of(c);
    if !dev.is_finite() {
        c = [pooled, 0.0];
        dev = dev_of(c);
    }

    let info = |c: [f64; 2]| {
        let (mut a, mut b, mut cc, mut u0, mut u1) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..k {
            let e = link.eval(c[0] + c[1] * uc[i]);
            let w = d.n[i] * e.w;
            a += w;
            b += w * uc[i];
            cc += w * uc[i] * uc[i];
            // s - n mu = s (1 - mu) - f mu, without cancellation near mu = 1
            let sc = (d.s[i] * e.mu_c - d.f[i] * e.mu) * e.h;
            u0 += sc;
            u1 += sc * uc[i];
        }
        (a, b, cc, u0, u1)
    };

    let mut converged = false;
    let mut iterations = 0;
    let mut change = f64::INFINITY;
    let mut settled = 0;
    // D is only known to ~1e-15 |D|: a step that raises it by less is rounding, not
    // divergence, and is taken whole.
    let slack = |dev: f64| 1e-12 * (dev.abs() + 0.1);
    while iterations < MAX_ITERATIONS {
        let (a, b, cc, u0, u1) = info(c);
        let Some(delta) = solve2(a, b, cc, u0, u1) else {
            break;
        };
        // delta^T I delta: the deviance the quadratic model still expects to gain.
        let decrement = delta[0] * u0 + delta[1] * u1;
        if change < DEVIANCE_TOLERANCE {
            settled += 1;
            if decrement < STEP_TOLERANCE * (dev.abs() + 1.0) || settled > 5 {
                converged = true;
                break;
            }
        } else {
            settled = 0;
        }
        iterations += 1;
        let mut step = 1.0;
        let mut next = [c[0] + delta[0], c[1] + delta[1]];
        let mut dev_next = dev_of(next);
        let mut halvings = 0;
        while !(dev_next.is_finite() && dev_next <= dev + slack(dev)) && halvings < 40 {
            step *= 0.5;
            next = [c[0] + step * delta[0], c[1] + step * delta[1]];
            dev_next = dev_of(next);
            halvings += 1;
        }
        if !(dev_next.is_finite() && dev_next <= dev + slack(dev)) {
            // No step along the scoring direction lowers D: at the optimum to rounding.
            converged = true;
            break;
        }
        change = (dev_next - dev).abs() / (dev_next.abs() + 0.1);
        c = next;
        dev = dev_next;
    }

    // Covariance at the estimate, then back from centred u to u.
    let (a, b, cc, _, _) = info(c);
    let det = a * cc - b * b;
    let cov_c = [[cc / det, -b / det], [-b / det, a / det]];
    // b0 = c0 - c1 mean / sd, b1 = c1 / sd: J = [[1, -mean/sd], [0, 1/sd]]
    let j = [[1.0, -mean / sd], [0.0, 1.0 / sd]];
    let mut cov = [[0.0; 2]; 2];
    for r in 0..2 {
        for s in 0..2 {
            let mut v = 0.0;
            for p in 0..2 {
                for q in 0..2 {
                    v += j[r][p] * cov_c[p][q] * j[s][q];
                }
            }
            cov[r][s] = v;
        }
    }
    let slope = c[1] / sd;
    let intercept = c[0] - c[1] * mean / sd;

    let p_bar = d.s.iter().sum::<f64>() / total;
    let null_l: f64 = (0..k)
        .map(|i| {
            let mut l = 0.0;
            if d.s[i] > 0.0 {
                l += d.s[i] * p_bar.ln();
            }
            if d.f[i] > 0.0 {
                l += d.f[i] * (-p_bar).ln_1p();
            }
            l
        })
        .sum();
    let null_deviance = 2.0 * (sat - null_l);
    let ln_choose: f64 = data
        .iter()
        .map(|o| {
            special::ln_gamma(o.trials as f64 + 1.0)
                - special::ln_gamma(o.passes as f64 + 1.0)
                - special::ln_gamma(o.failures() as f64 + 1.0)
        })
        .sum();
    let kernel = sat - 0.5 * dev;
    let log_likelihood = kernel + ln_choose;

    Ok(Fit {
        link,
        scale,
        intercept,
        slope,
        covariance: cov,
        intercept_se: cov[0][0].sqrt(),
        slope_se: cov[1][1].sqrt(),
        deviance: dev,
        null_deviance,
        log_likelihood,
        aic: -2.0 * log_likelihood + 4.0,
        runs: total as u64,
        points: k,
        iterations,
        converged,
        data,
        center: (mean, sd),
    })
}

// ---------------------------------------------------------------------------------------
// Curve, band, critical values
// ---------------------------------------------------------------------------------------

/// The curve and its pointwise band at one rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    pub x: f64,
    /// Fitted P(pass | x).
    pub p: f64,
    pub lower: f64,
    pub upper: f64,
}

/// A critical value x_p with its profile-likelihood bounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriticalValue {
    /// The pass probability p.
    pub p: f64,
    /// x_p: the rate where the fitted P(pass) = p (NaN if the slope is 0).
    pub x: f64,
    /// Confidence level C of each one-sided bound.
    pub confidence: f64,
    /// One-sided lower bound at C (profile likelihood); `None`: unbounded below.
    pub lower: Option<f64>,
    /// One-sided upper bound at C; `None`: unbounded above.
    pub upper: Option<f64>,
    /// Delta-method one-sided bounds at C (on the u scale, then mapped to x), for
    /// comparison only: symmetric in u, they ignore the ratio's skewness.
    pub lower_delta: f64,
    pub upper_delta: f64,
    /// x_p lies outside the observed range of rates.
    pub extrapolated: bool,
    /// Some rate's observed pass fraction is >= p and some rate's is <= p.
    pub bracketed: bool,
}

impl Fit {
    /// eta(x) = b0 + b1 u(x).
    pub fn eta(&self, x: f64) -> f64 {
        self.intercept + self.slope * self.scale.apply(x)
    }

    /// se(eta(x))^2 = [1, u] Cov [1, u]^T.
    pub fn eta_se(&self, x: f64) -> f64 {
        let u = self.scale.apply(x);
        let c = &self.covariance;
        (c[0][0] + 2.0 * u * c[0][1] + u * u * c[1][1])
            .max(0.0)
            .sqrt()
    }

    /// Fitted P(pass | x).
    pub fn probability(&self, x: f64) -> f64 {
        self.link.inverse(self.eta(x))
    }

    /// The curve with its pointwise two-sided band at `confidence` at each x:
    /// g^{-1}(eta -+ z se(eta)) with z = Phi^{-1}((1 + C) / 2) (monotone link, so the
    /// band in eta maps to a band in P). For the log scale, x <= 0 gives NaN.
    pub fn curve(&self, xs: &[f64], confidence: f64) -> Vec<CurvePoint> {
        let z = normal::quantile(0.5 + 0.5 * confidence);
        xs.iter()
            .map(|&x| {
                let eta = self.eta(x);
                let se = self.eta_se(x);
                CurvePoint {
                    x,
                    p: self.link.inverse(eta),
                    lower: self.link.inverse(eta - z * se),
                    upper: self.link.inverse(eta + z * se),
                }
            })
            .collect()
    }

    /// u_p = (g(p) - b0) / b1.
    pub fn u_critical(&self, p: f64) -> f64 {
        (self.link.link(p) - self.intercept) / self.slope
    }

    /// x_p: the rate where the fitted P(pass) = p.
    pub fn critical_x(&self, p: f64) -> f64 {
        self.scale.invert(self.u_critical(p))
    }

    /// Delta-method standard error of u_p: gradient (-1/b1, -u_p/b1).
    fn u_critical_se(&self, p: f64) -> f64 {
        let u = self.u_critical(p);
        let c = &self.covariance;
        ((c[0][0] + 2.0 * u * c[0][1] + u * u * c[1][1]) / (self.slope * self.slope))
            .max(0.0)
            .sqrt()
    }

    /// Kernel log-likelihood at the estimate.
    fn kernel_loglik(&self) -> f64 {
        let d = Design::new(&self.data, self.scale);
        d.loglik(self.link, |i| self.intercept + self.slope * d.u[i])
    }

    /// l_p(u0) = max over b of the kernel log-likelihood of eta = g(p) + b (u - u0).
    /// Concave in b for these links, so Newton (Fisher) steps with halving converge.
    fn profile_loglik(&self, d: &Design, gp: f64, u0: f64) -> f64 {
        let (mean, sd) = self.center;
        let dd: Vec<f64> = d.u.iter().map(|u| (u - u0) / sd).collect();
        let l = |c: f64| d.loglik(self.link, |i| gp + c * dd[i]);
        // Start from the line through g(p) at u0 and the fitted eta at the data's centre
        // (exactly the estimate's slope when u0 = u_p), or from the flat curve.
        let eta_mean = self.intercept + self.slope * mean;
        let through = if ((mean - u0) / sd).abs() > 1e-8 {
            (eta_mean - gp) / ((mean - u0) / sd)
        } else {
            self.slope * sd
        };
        let (mut c, mut lc) = {
            let (l1, l0) = (l(through), l(0.0));
            if l1 >= l0 { (through, l1) } else { (0.0, l0) }
        };
        for _ in 0..200 {
            let (mut u, mut info) = (0.0, 0.0);
            for i in 0..dd.len() {
                let e = self.link.eval(gp + c * dd[i]);
                u += (d.s[i] * e.mu_c - d.f[i] * e.mu) * e.h * dd[i];
                info += d.n[i] * e.w * dd[i] * dd[i];
            }
            if !(info > 0.0 && info.is_finite() && u.is_finite()) {
                break;
            }
            let mut delta = u / info;
            let mut next = c + delta;
            let mut ln = l(next);
            let mut halvings = 0;
            while (ln.is_nan() || ln < lc) && halvings < 60 {
                delta *= 0.5;
                next = c + delta;
                ln = l(next);
                halvings += 1;
            }
            if ln.is_nan() || ln < lc {
                break;
            }
            c = next;
            lc = ln;
            if delta.abs() <= 1e-12 * (1.0 + c.abs()) {
                break;
            }
        }
        lc
    }

    /// The signed root r(x0) = sign(x_p - x0) sqrt(2 (l^ - l_p(x0))) of the profile
    /// likelihood of x_p (see the module documentation). Approximately standard normal
    /// at the true x_p.
    pub fn signed_root(&self, p: f64, x0: f64) -> f64 {
        let d = Design::new(&self.data, self.scale);
        let lhat = self.kernel_loglik();
        self.signed_root_u(&d, lhat, p, self.scale.apply(x0))
    }

    fn signed_root_u(&self, d: &Design, lhat: f64, p: f64, u0: f64) -> f64 {
        let lp = self.profile_loglik(d, self.link.link(p), u0);
        let uh = self.u_critical(p);
        let s = if uh > u0 { 1.0 } else { -1.0 };
        s * (2.0 * (lhat - lp)).max(0.0).sqrt()
    }

    /// x_p with its one-sided lower and upper profile-likelihood bounds at `confidence`
    /// (each one-sided at C; together two-sided at 2C - 1).
    pub fn critical_value(&self, p: f64, confidence: f64) -> Result<CriticalValue, GlmError> {
        check_level("p", p)?;
        check_level("confidence", confidence)?;
        let z = normal::quantile(confidence);
        let uh = self.u_critical(p);
        let se = self.u_critical_se(p);
        let x = self.scale.invert(uh);
        let xmin = self.data.first().map_or(f64::NAN, |o| o.x);
        let xmax = self.data.last().map_or(f64::NAN, |o| o.x);
        let bracketed = self.data.iter().any(|o| o.fraction() >= p)
            && self.data.iter().any(|o| o.fraction() <= p);
        let mut out = CriticalValue {
            p,
            x,
            confidence,
            lower: None,
            upper: None,
            lower_delta: self.scale.invert(uh - z * se),
            upper_delta: self.scale.invert(uh + z * se),
            extrapolated: !(x >= xmin && x <= xmax),
            bracketed,
        };
        if !(uh.is_finite() && se.is_finite() && se > 0.0) {
            return Ok(out);
        }
        // r tends to sqrt(D_null - D) on both sides: below z the set is unbounded.
        let lr = (self.null_deviance - self.deviance).max(0.0);
        if lr.sqrt() <= z {
            return Ok(out);
        }
        let d = Design::new(&self.data, self.scale);
        let lhat = self.kernel_loglik();
        let tol = 1e-12 * (self.center.1 + uh.abs());
        for dir in [-1.0, 1.0] {
            // lower: r(u0) = z left of u_p; upper: r(u0) = -z right of it. In both,
            // g(u0) = dir * r(u0) + z goes from z > 0 at u_p to <= 0 at the bound.
            let g = |u0: f64| dir * self.signed_root_u(&d, lhat, p, u0) + z;
            let mut prev = uh;
            let mut gprev = z;
            let mut step = se;
            let mut found = None;
            for _ in 0..64 {
                let t = uh + dir * step;
                let gt = g(t);
                if gt <= 0.0 {
                    found = Some(brent(&g, prev, t, gprev, gt, tol));
                    break;
                }
                prev = t;
                gprev = gt;
                step *= 2.0;
            }
            let bound = found.map(|u| self.scale.invert(u));
            if dir < 0.0 {
                out.lower = bound;
            } else {
                out.upper = bound;
            }
        }
        Ok(out)
    }
}

/// Brent's method (Brent 1973, "Algorithms for Minimization without Derivatives",
/// ch. 4, `zero`) for a root of f in [a, b] with f(a) f(b) <= 0.
fn brent(f: &impl Fn(f64) -> f64, a: f64, b: f64, fa: f64, fb: f64, tol: f64) -> f64 {
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(m) };
        fb = f(b);
    }
    b
}

// ---------------------------------------------------------------------------------------
// Goodness of fit
// ---------------------------------------------------------------------------------------

/// Which goodness-of-fit test was used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum GofTest {
    /// Residual deviance against chi-square with (points - 2) df: the data are grouped,
    /// every rate having at least [`GOF_MIN_TRIALS`] runs.
    #[serde(rename = "deviance")]
    Deviance,
    /// Hosmer-Lemeshow: groups of about equal runs by fitted probability.
    #[serde(rename = "hosmer-lemeshow")]
    HosmerLemeshow,
}

impl GofTest {
    pub fn name(self) -> &'static str {
        match self {
            GofTest::Deviance => "deviance",
            GofTest::HosmerLemeshow => "hosmer-lemeshow",
        }
    }
}

/// Runs per rate from which the grouped deviance test is used instead of
/// Hosmer-Lemeshow.
pub const GOF_MIN_TRIALS: u64 = 5;

/// A goodness-of-fit test result (large p-value: no evidence of misfit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GoodnessOfFit {
    pub test: GofTest,
    pub statistic: f64,
    pub df: usize,
    pub p_value: f64,
    /// Number of groups (rates for the deviance test).
    pub groups: usize,
}

impl Fit {
    /// Goodness of fit, with the test chosen by the data's shape:
    ///
    /// - grouped data (every rate has >= [`GOF_MIN_TRIALS`] runs) at three or more
    ///   rates: the residual deviance D ~ chi-square(points - 2) (McCullagh & Nelder
    ///   1989, §4.4.3; adequate when the expected counts are not small).
    /// - otherwise Hosmer-Lemeshow (Hosmer, Lemeshow & Sturdivant 2013, "Applied
    ///   Logistic Regression", 3rd ed., §5.2.2): the rates sorted by fitted probability
    ///   are cut into g = min(10, points) groups of about N/g runs each (a rate is never
    ///   split, so ties stay together and fewer groups may result), and
    ///   C = sum_k (O_k - E_k)^2 / (E_k (1 - E_k / n_k)) ~ chi-square(g - 2), with O_k
    ///   the passes, E_k = sum n_i mu_i and n_k the runs of group k.
    ///
    /// `None` when fewer than three groups are left (no degrees of freedom).
    pub fn goodness_of_fit(&self) -> Option<GoodnessOfFit> {
        let k = self.data.len();
        if self.data.iter().all(|o| o.trials >= GOF_MIN_TRIALS) {
            if k < 3 {
                return None;
            }
            let df = k - 2;
            return Some(GoodnessOfFit {
                test: GofTest::Deviance,
                statistic: self.deviance,
                df,
                p_value: special::chi2_sf(self.deviance.max(0.0), df as f64),
                groups: k,
            });
        }
        let g = k.min(10);
        let mut idx: Vec<(f64, &Obs)> = self
            .data
            .iter()
            .map(|o| (self.probability(o.x), o))
            .collect();
        idx.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total = self.runs as f64;
        let mut groups: Vec<(f64, f64, f64)> = Vec::new(); // (observed, expected, runs)
        let mut cum = 0.0;
        let mut cur = (0.0, 0.0, 0.0);
        let mut next_cut = 1;
        for (mu, o) in idx {
            let n = o.trials as f64;
            cur.0 += o.passes as f64;
            cur.1 += n * mu;
            cur.2 += n;
            cum += n;
            if cum >= total * next_cut as f64 / g as f64 - 1e-9 {
                groups.push(cur);
                cur = (0.0, 0.0, 0.0);
                while next_cut < g && cum >= total * next_cut as f64 / g as f64 - 1e-9 {
                    next_cut += 1;
                }
            }
        }
        if cur.2 > 0.0 {
            groups.push(cur);
        }
        if groups.len() < 3 {
            return None;
        }
        let stat: f64 = groups
            .iter()
            .map(|&(o, e, n)| {
                let v = e * (1.0 - e / n);
                if v > 0.0 { (o - e).powi(2) / v } else { 0.0 }
            })
            .sum();
        let df = groups.len() - 2;
        Some(GoodnessOfFit {
            test: GofTest::HosmerLemeshow,
            statistic: stat,
            df,
            p_value: special::chi2_sf(stat, df as f64),
            groups: groups.len(),
        })
    }
}

// ---------------------------------------------------------------------------------------
// The knee
// ---------------------------------------------------------------------------------------

/// Does the fitted lower tail contradict a failure-free region?
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KneeCheck {
    /// The region: the rates from the high-pass end of the sweep (the low-x end when
    /// the slope is negative) up to the last one before the first failure.
    /// `None` when the first rate already has a failure (the region is empty).
    pub region_end: Option<f64>,
    pub region_points: usize,
    /// Runs in the region (all of which passed).
    pub region_runs: u64,
    /// Failures the fit expects there: sum n_i (1 - mu_i).
    pub expected_failures: f64,
    /// The fit's probability of no failure there: prod mu_i^{n_i}
    /// (about exp(-expected_failures)).
    pub probability: f64,
    pub alpha: f64,
    /// probability < alpha.
    pub detected: bool,
}

impl Fit {
    /// The knee check.
    ///
    /// Take the rates from the high-pass end of the sweep for as long as no run has
    /// failed (the failure-free region), and ask the fit how likely zero failures there
    /// are: P0 = prod_i mu_i^{n_i}. A knee is reported when P0 < `alpha` (0.05 in
    /// [`fit_auto`], i.e. the fit expects about 3 or more failures where none occurred).
    ///
    /// Why this region and not "x below the fitted x_0.99": by construction the fit
    /// expects few failures per rate below its own x_0.99 (under 1 % per run), so that
    /// region seldom holds enough expected failures to be detectable: in the synthetic
    /// knee test, the logit's x_0.99 lies near 8.5 deg/s and only the rate 5 is below
    /// it, where the fit expects 0.22 failures (median of 200 replications), against
    /// 4.2 (10-90 %: 3.2-5.7) over the failure-free rates 5..20. The failure-free
    /// region is where the data speak against the lower tail. The regions are nested
    /// (a longer failure-free region implies the shorter ones), so choosing the longest
    /// does not inflate the level: the check fires only if the shortest prefix whose P0
    /// is below alpha has no failure, which has probability at most alpha under the
    /// fitted curve. (The curve is fitted to the same data, which pulls it towards them
    /// and makes the check conservative: 0.1 % false alarms at alpha = 0.05 when a
    /// logit is the truth, `coverage_of_the_lower_bound`.) A stray failure at a low
    /// rate ends the region there; the check then sees only the rates before it.
    pub fn knee_check(&self, alpha: f64) -> KneeCheck {
        let order: Vec<&Obs> = if self.slope < 0.0 {
            self.data.iter().collect()
        } else {
            self.data.iter().rev().collect()
        };
        let mut region_end = None;
        let (mut points, mut runs, mut expected, mut ln_p0) = (0usize, 0u64, 0.0, 0.0);
        for o in order {
            if o.failures() > 0 {
                break;
            }
            let e = self.link.eval(self.eta(o.x));
            let n = o.trials as f64;
            expected += n * e.mu_c;
            ln_p0 += n * e.ln_mu;
            runs += o.trials;
            points += 1;
            region_end = Some(o.x);
        }
        let probability = ln_p0.exp();
        KneeCheck {
            region_end,
            region_points: points,
            region_runs: runs,
            expected_failures: expected,
            probability,
            alpha,
            detected: probability < alpha,
        }
    }
}

// ---------------------------------------------------------------------------------------
// The automatic analysis
// ---------------------------------------------------------------------------------------

/// One fitted model with everything the report shows of it.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    /// "logit in x", "cloglog in ln x", ...
    pub name: String,
    pub fit: Fit,
    pub critical: Vec<CriticalValue>,
    pub gof: Option<GoodnessOfFit>,
    pub knee: KneeCheck,
}

/// One model considered for the knee remedy.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    pub link: Link,
    pub scale: Scale,
    pub deviance: f64,
    pub aic: f64,
    /// The knee check's P0 under this model.
    pub knee_probability: f64,
    pub knee_detected: bool,
    /// Why this model could not be fitted (e.g. ln x with x <= 0).
    pub error: Option<String>,
}

/// The knee remedy: the chosen model and the table it was chosen from.
#[derive(Debug, Clone, Serialize)]
pub struct Remedy {
    pub report: ModelReport,
    pub candidates: Vec<Candidate>,
    /// The chosen model passes the knee check.
    pub resolved: bool,
}

/// The whole analysis of a campaign's pass/fail data.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// The requested model (or the default logit in x).
    pub primary: ModelReport,
    /// Present when the knee check fired on the primary model.
    pub remedy: Option<Remedy>,
    pub warnings: Vec<String>,
}

impl Analysis {
    /// The model the report should lead with: the remedy if there is one.
    pub fn recommended(&self) -> &ModelReport {
        self.remedy.as_ref().map_or(&self.primary, |r| &r.report)
    }
}

fn report(fit: Fit, ps: &[f64], confidence: f64) -> Result<ModelReport, GlmError> {
    let critical = ps
        .iter()
        .map(|&p| fit.critical_value(p, confidence))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ModelReport {
        name: model_name(fit.link, fit.scale),
        gof: fit.goodness_of_fit(),
        knee: fit.knee_check(KNEE_ALPHA),
        critical,
        fit,
    })
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "unbounded".to_string(), |v| format!("{v:.3}"))
}

/// The warnings of one model: convergence, goodness of fit, bracketing, unbounded
/// bounds.
fn model_warnings(m: &ModelReport, out: &mut Vec<String>) {
    let name = &m.name;
    let f = &m.fit;
    if !f.converged {
        out.push(format!(
            "{name}: the fit did not converge in {} iterations; its numbers are not a \
             maximum-likelihood estimate",
            f.iterations
        ));
    }
    if let Some(g) = &m.gof
        && g.p_value < GOF_ALPHA
    {
        out.push(format!(
            "{name}: poor fit by the {} test (statistic {:.2} on {} df, p = {:.3} < {}): \
             the curve does not describe the data, and its critical values and bounds \
             inherit the misfit",
            g.test.name(),
            g.statistic,
            g.df,
            g.p_value,
            GOF_ALPHA
        ));
    }
    let xmin = crate::stats::short(f.data.first().map_or(f64::NAN, |o| o.x));
    let xmax = crate::stats::short(f.data.last().map_or(f64::NAN, |o| o.x));
    let lr = (f.null_deviance - f.deviance).max(0.0);
    let estimates = |cs: &[&CriticalValue]| {
        cs.iter()
            .map(|c| format!("x_{} = {:.3}", c.p, c.x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // A curve the data cannot tell from flat leaves every lower bound unbounded: one
    // warning says so, rather than three per p.
    if !m.critical.is_empty() && m.critical.iter().all(|c| c.lower.is_none()) {
        let all: Vec<&CriticalValue> = m.critical.iter().collect();
        out.push(format!(
            "{name}: no measurable dependence on the rate: the slope's likelihood-ratio \
             statistic {lr:.2} does not exceed z^2 = {:.2}, so the data cannot rule out a \
             flat curve, every {:.0} % lower bound of x_p is unbounded, and {} rest on the \
             curve's shape alone; more runs, or a wider range of rates, are needed",
            normal::quantile(m.critical[0].confidence).powi(2),
            100.0 * m.critical[0].confidence,
            estimates(&all)
        ));
        return;
    }
    let outside: Vec<&CriticalValue> = m.critical.iter().filter(|c| c.extrapolated).collect();
    if !outside.is_empty() {
        out.push(format!(
            "{name}: {} outside the observed rates {xmin}..{xmax}: an extrapolation of the \
             curve's shape, not a measurement",
            estimates(&outside)
        ));
    }
    let unbracketed: Vec<String> = m
        .critical
        .iter()
        .filter(|c| !c.bracketed)
        .map(|c| {
            let missing = if f.data.iter().any(|o| o.fraction() >= c.p) {
                "at or below"
            } else {
                "at or above"
            };
            format!(
                "p = {} (no rate has an observed pass fraction {missing} it)",
                c.p
            )
        })
        .collect();
    if !unbracketed.is_empty() {
        out.push(format!(
            "{name}: the data do not bracket {}: those x_p rest on the curve's shape alone",
            unbracketed.join("; ")
        ));
    }
    let unbounded: Vec<String> = m
        .critical
        .iter()
        .filter(|c| c.lower.is_none())
        .map(|c| format!("x_{}", c.p))
        .collect();
    if !unbounded.is_empty() {
        out.push(format!(
            "{name}: the {:.0} % lower bound of {} is unbounded (the profile likelihood \
             does not close below the estimate); more runs are needed",
            100.0 * m.critical[0].confidence,
            unbounded.join(", ")
        ));
    }
}

/// Fits the requested link (default logit) in x, checks it for a knee, and when the
/// check fires fits the remedy as well, returning both with warnings.
///
/// `ps`: the pass probabilities whose critical values are wanted (e.g. 0.5, 0.9, 0.99);
/// `confidence`: the level C of each one-sided bound (e.g. 0.95).
///
/// # The remedy: choose the two-parameter model by AIC among those the data do not
/// contradict
///
/// The candidates are the six models {logit, probit, cloglog} x {u = x, u = ln x}; the
/// remedy is the one with the lowest AIC (all have two parameters, so the lowest
/// deviance) among those that pass the knee check; if none does, the lowest AIC overall,
/// with a warning. Both curves are reported, the remedy first ([`Analysis::recommended`]).
///
/// Why this remedy. The synthetic knee of the tests: P(pass) = 1 up to 22 deg/s, then
/// 0.37 + 0.63 exp(-(x - 22)/6) (0.75 at 25, 0.40 at 40); 8 rates 5..40 step 5, 20-50
/// runs each; the true x_0.99 is 22.1 and x_0.9 23.0. Over 200 replications
/// (`knee_over_replications`):
///
/// | model (whole sweep)  | median x_0.99 | mean deviance (6 df) | rates <= 30 only |
/// |----------------------|---------------|----------------------|------------------|
/// | logit in x           | 8.5           | 18.9                 | 16.8             |
/// | cloglog in x         | 16.1          | 10.9                 | 19.7             |
/// | logit in ln x        | 13.7          | 12.7                 | 17.9             |
/// | cloglog in ln x      | 18.1          | 7.4                  | 20.1             |
///
/// The check fires on the logit in 188 of the 200 (it fires in 0.1 % of replications
/// when a logit is the truth, `coverage_of_the_lower_bound`); the remedy chosen is then
/// the cloglog in ln x every time, it passes the check in 185 of 188, its median x_0.99
/// is 18.0 (10-90 %: 16.0-19.1, against 5.4-11.3 for the logit) with median 95 % lower
/// bound 15.3, and the deviance test rejects it at 5 % in 19 of 188.
///
/// The cloglog in ln x is P(fail | x) = exp(-(x/lambda)^-k), a Frechet distribution of
/// the rate each run can survive: its lower tail dies faster than any power (the knee)
/// and its upper tail is heavy (the slow decline towards the floor), the shape of such
/// data, where the symmetric logit must mirror the slow decline into a slow approach to
/// P = 1. Selecting among the six keeps a GLM with the same profile likelihood, bounds and
/// checks, uses all the data, lets the data pick the shape, and leaves a design without
/// a knee on the requested model. The alternatives were weaker: an asymmetric link alone
/// (cloglog in x) or the log scale alone gets half the way; a fit restricted to a
/// window around the knee (rates up to 30, last row) gains 1-2 deg/s more but discards
/// data and needs a window rule per quantile (the window that suits x_0.99 is wrong for
/// x_0.5); an onset model (P = 1 below a change point) is not regular, so its
/// profile-likelihood bounds lose their chi-square calibration.
///
/// No two-parameter curve reaches 22.1 from these data, and none could be trusted to:
/// with no rate between 20 and 25, the position of the knee inside that gap is a
/// matter of the model's shape (40 clean runs at 20 deg/s show only P(20) >= 0.93 at
/// 95 %). The model choice is made on the same data, which the bounds do not account
/// for: more runs at rates just above the failure-free region settle it better than any
/// model.
pub fn fit_auto(
    data: &[Obs],
    requested_link: Option<Link>,
    ps: &[f64],
    confidence: f64,
) -> Result<Analysis, GlmError> {
    check_level("confidence", confidence)?;
    for &p in ps {
        check_level("p", p)?;
    }
    let link = requested_link.unwrap_or(Link::Logit);
    let primary = report(fit(data, link, Scale::Linear)?, ps, confidence)?;
    let mut warnings = Vec::new();
    let mut remedy = None;
    if primary.knee.detected {
        let k = &primary.knee;
        let mut candidates = Vec::new();
        let mut fits = Vec::new();
        for scale in Scale::ALL {
            for link in Link::ALL {
                match fit(data, link, scale) {
                    Ok(f) => {
                        let kc = f.knee_check(KNEE_ALPHA);
                        candidates.push(Candidate {
                            link,
                            scale,
                            deviance: f.deviance,
                            aic: f.aic,
                            knee_probability: kc.probability,
                            knee_detected: kc.detected,
                            error: None,
                        });
                        fits.push((f, kc.detected));
                    }
                    Err(e) => candidates.push(Candidate {
                        link,
                        scale,
                        deviance: f64::NAN,
                        aic: f64::NAN,
                        knee_probability: f64::NAN,
                        knee_detected: true,
                        error: Some(e.to_string()),
                    }),
                }
            }
        }
        let best = |ok_only: bool| {
            fits.iter()
                .filter(|(_, det)| !ok_only || !det)
                .min_by(|a, b| a.0.aic.total_cmp(&b.0.aic))
                .map(|(f, det)| (f.clone(), !det))
        };
        let chosen = best(true).or_else(|| best(false));
        let edge = k.region_end.map_or("-".into(), crate::stats::short);
        let region = if primary.fit.slope < 0.0 {
            format!("rates up to {edge}")
        } else {
            format!("rates from {edge} up")
        };
        let mut msg = format!(
            "knee: the {} predicts {:.1} failures at the {region} where all {} runs \
             passed (probability {:.2e} < {}): its lower tail is contradicted by the data \
             and its high-p critical values are too low",
            primary.name, k.expected_failures, k.region_runs, k.probability, KNEE_ALPHA
        );
        if let Some((f, resolved)) = chosen
            && !(f.link == primary.fit.link && f.scale == primary.fit.scale)
        {
            let rep = report(f, ps, confidence)?;
            if resolved {
                msg.push_str(&format!(
                    "; remedy: the {} (lowest AIC, {:.2} against {:.2}, among the six \
                     two-parameter models the data do not contradict) is reported \
                     alongside",
                    rep.name, rep.fit.aic, primary.fit.aic
                ));
            } else {
                msg.push_str(&format!(
                    "; no two-parameter model passes the check: the {} (lowest AIC) is \
                     reported alongside; add runs at rates just beyond {edge}",
                    rep.name,
                ));
            }
            for (c0, c1) in primary.critical.iter().zip(&rep.critical) {
                msg.push_str(&format!(
                    "; x_{}: {:.3} ({:.0} % lower bound {}) by the {}, {:.3} (lower {}) by \
                     the {}",
                    c0.p,
                    c1.x,
                    100.0 * confidence,
                    fmt_opt(c1.lower),
                    rep.name,
                    c0.x,
                    fmt_opt(c0.lower),
                    primary.name
                ));
            }
            remedy = Some(Remedy {
                report: rep,
                candidates,
                resolved,
            });
        } else {
            msg.push_str(&format!(
                "; no other two-parameter model does better; add runs at rates just beyond \
                 {edge}"
            ));
        }
        warnings.push(msg);
    }
    model_warnings(&primary, &mut warnings);
    if let Some(r) = &remedy {
        model_warnings(&r.report, &mut warnings);
    }
    Ok(Analysis {
        primary,
        remedy,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde_json::Value;

    const FIXTURE: &str = include_str!("../../tests/data/stats/glm_statsmodels.json");

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    fn uniform(rng: &mut ChaCha8Rng) -> f64 {
        (rng.next_u64() >> 11) as f64 / 9007199254740992.0
    }

    fn binomial(rng: &mut ChaCha8Rng, n: u64, p: f64) -> u64 {
        (0..n).filter(|_| uniform(rng) < p).count() as u64
    }

    fn logistic(t: f64) -> f64 {
        1.0 / (1.0 + (-t).exp())
    }

    fn fixture_data(v: &Value, name: &str) -> Vec<Obs> {
        let d = &v["datasets"][name];
        let x: Vec<f64> = d["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        if name == "grid" {
            let s = d["passes"].as_array().unwrap();
            let n = d["trials"].as_array().unwrap();
            (0..x.len())
                .map(|i| Obs::new(x[i], s[i].as_u64().unwrap(), n[i].as_u64().unwrap()))
                .collect()
        } else {
            let y = d["pass"].as_array().unwrap();
            let runs: Vec<(f64, bool)> = (0..x.len())
                .map(|i| (x[i], y[i].as_bool().unwrap()))
                .collect();
            group_runs(&runs)
        }
    }

    /// Coefficients, standard errors, deviances and log-likelihoods against statsmodels
    /// 0.15 (scripts/fixtures/glm_statsmodels.py), for the three links on a 9 x 40 grid
    /// and on 300 dispersed runs, and two fits in ln x.
    ///
    /// Tolerances: both sides converge the deviance far below 1e-10 relative, which
    /// leaves the coefficients within ~1e-8: 1e-6 relative is loose enough for any
    /// platform and tight enough to catch a wrong weight, link or centring (each of
    /// which moves them by 1e-3 or more). statsmodels takes the covariance from the last
    /// IRLS weights (at the previous iterate), ours at the estimate: they differ at the
    /// 1e-8 level, so 1e-4 for the standard errors.
    #[test]
    fn statsmodels_fits() {
        let v: Value = serde_json::from_str(FIXTURE).unwrap();
        let fits = v["fits"].as_array().unwrap();
        assert_eq!(fits.len(), 8);
        // largest relative differences: params, se, deviances/llf; most iterations
        let mut worst = [0.0f64; 4];
        for c in fits {
            let data = fixture_data(&v, c["dataset"].as_str().unwrap());
            let link = Link::parse(c["link"].as_str().unwrap()).unwrap();
            let scale = Scale::parse(c["scale"].as_str().unwrap()).unwrap();
            let f = fit(&data, link, scale).unwrap();
            let what = format!("{} {}", c["dataset"], model_name(link, scale));
            assert!(f.converged, "{what}: {f:?}");
            worst[3] = worst[3].max(f.iterations as f64);
            let params = [f.intercept, f.slope];
            let se = [f.intercept_se, f.slope_se];
            for k in 0..2 {
                let p = c["params"][k].as_f64().unwrap();
                let s = c["bse"][k].as_f64().unwrap();
                worst[0] = worst[0].max(rel(params[k], p));
                worst[1] = worst[1].max(rel(se[k], s));
                assert!(
                    rel(params[k], p) < 1e-6,
                    "{what}: param {k} {} vs {p}",
                    params[k]
                );
                assert!(rel(se[k], s) < 1e-4, "{what}: se {k} {} vs {s}", se[k]);
            }
            for (ours, key) in [
                (f.deviance, "deviance"),
                (f.null_deviance, "null_deviance"),
                (f.log_likelihood, "llf"),
                (f.aic, "aic"),
            ] {
                let r = c[key].as_f64().unwrap();
                worst[2] = worst[2].max(rel(ours, r));
                assert!(rel(ours, r) < 1e-6, "{what}: {key} {ours} vs {r}");
            }
            assert_eq!(f.runs, data.iter().map(|o| o.trials).sum::<u64>());
        }
        eprintln!(
            "statsmodels: largest relative difference of params {:.1e}, se {:.1e}, \
             deviance/llf/aic {:.1e}; most iterations {}",
            worst[0], worst[1], worst[2], worst[3]
        );
    }

    /// Profile-likelihood bounds against scipy's brentq on statsmodels offset fits.
    /// Both solve r(x0) = +-z to ~1e-12 and the profile maxima agree to ~1e-10, so the
    /// bounds agree to far better than the 1e-6 relative asserted.
    #[test]
    fn statsmodels_profile_bounds() {
        let v: Value = serde_json::from_str(FIXTURE).unwrap();
        for c in v["profile"].as_array().unwrap() {
            let data = fixture_data(&v, c["dataset"].as_str().unwrap());
            let link = Link::parse(c["link"].as_str().unwrap()).unwrap();
            let scale = Scale::parse(c["scale"].as_str().unwrap()).unwrap();
            let p = c["p"].as_f64().unwrap();
            let conf = c["confidence"].as_f64().unwrap();
            let f = fit(&data, link, scale).unwrap();
            let cv = f.critical_value(p, conf).unwrap();
            let what = format!("{} {} p = {p}", c["dataset"], model_name(link, scale));
            eprintln!(
                "{what}: relative difference x_p {:.1e}, lower {:.1e}, upper {:.1e}",
                rel(cv.x, c["x_hat"].as_f64().unwrap()),
                rel(cv.lower.unwrap(), c["lower"].as_f64().unwrap()),
                rel(cv.upper.unwrap(), c["upper"].as_f64().unwrap())
            );
            let xh = c["x_hat"].as_f64().unwrap();
            let lo = c["lower"].as_f64().unwrap();
            let hi = c["upper"].as_f64().unwrap();
            assert!(rel(cv.x, xh) < 1e-6, "{what}: x_p {} vs {xh}", cv.x);
            let l = cv.lower.unwrap();
            let u = cv.upper.unwrap();
            assert!(rel(l, lo) < 1e-6, "{what}: lower {l} vs {lo}");
            assert!(rel(u, hi) < 1e-6, "{what}: upper {u} vs {hi}");
            // The delta-method bounds are near but not equal (the profile is skewed).
            assert!(cv.lower_delta < cv.x && cv.upper_delta > cv.x);
            assert!((cv.lower_delta - l).abs() < 0.5 * (cv.x - l), "{what}");
        }
    }

    #[test]
    fn links_invert_and_differentiate() {
        for link in Link::ALL {
            assert_eq!(Link::parse(link.name()), Some(link));
            assert_eq!(link.name().parse::<Link>().unwrap(), link);
            for eta in [-6.0, -2.0, -0.3, 0.0, 0.7, 2.5, 6.0] {
                let mu = link.inverse(eta);
                if link == Link::Cloglog && eta > 3.0 {
                    // 1 - mu = exp(-e^6) = 1e-175: mu rounds to 1 and g(mu) = inf.
                    assert_eq!(mu, 1.0);
                    continue;
                }
                // g(g^-1(eta)) = eta to the rounding of mu (an ulp of 1 near mu = 1)
                // magnified by deta/dmu.
                let tol = 4e-16 / link.inverse_derivative(eta) + 1e-13;
                assert!((link.link(mu) - eta).abs() < tol, "{link} {eta}");
                assert!((mu + link.inverse_complement(eta) - 1.0).abs() < 1e-15);
                // dmu/deta against a central difference (error ~h^2 = 1e-10).
                let h = 1e-5;
                let fd = (link.inverse(eta + h) - link.inverse(eta - h)) / (2.0 * h);
                assert!(
                    (link.inverse_derivative(eta) - fd).abs() < 1e-9,
                    "{link} {eta}"
                );
                if eta.abs() <= 2.5 {
                    let g1 = link.derivative(mu) * link.inverse_derivative(eta);
                    // g'(mu) is evaluated at g(mu), off by up to tol; d ln(dmu/deta)/deta
                    // is below 20 in magnitude here.
                    assert!((g1 - 1.0).abs() < 1e-12 + 20.0 * tol, "{link} {eta}");
                }
            }
            // Far tails: finite logs, complement computed without cancellation.
            for eta in [-60.0, -40.0, 40.0, 60.0] {
                let e = link.eval(eta);
                assert!(e.ln_mu.is_finite() && e.ln_mu_c.is_finite(), "{link} {eta}");
                assert!(
                    e.h.is_finite() && e.w.is_finite() && e.w >= 0.0,
                    "{link} {eta}"
                );
            }
        }
        assert_eq!(Link::parse(" CLogLog "), Some(Link::Cloglog));
        assert!(Link::parse("loglog").is_none());
        assert!("x".parse::<Link>().unwrap_err().contains("cloglog"));
        assert_eq!(Scale::parse("log"), Some(Scale::Log));
        // Tail values against exact forms: logit 1 - mu = e^-40 / (1 + e^-40); probit's
        // series at -40 against ln Q(40) = -804.608442013754 (mpmath); cloglog 1 - mu =
        // exp(-e^3).
        assert!(rel(Link::Logit.inverse_complement(40.0), (-40.0f64).exp()) < 1e-15);
        assert!(rel(ln_phi_cdf(-40.0), -804.608442013754) < 1e-12);
        assert!(
            rel(
                Link::Cloglog.inverse_complement(3.0),
                (-(3.0f64).exp()).exp()
            ) < 1e-14
        );
    }

    #[test]
    fn grouping_merges_equal_rates() {
        let g = group_runs(&[
            (10.0, true),
            (5.0, true),
            (10.0, false),
            (5.0, true),
            (7.5, false),
        ]);
        assert_eq!(
            g,
            vec![
                Obs::new(5.0, 2, 2),
                Obs::new(7.5, 0, 1),
                Obs::new(10.0, 1, 2)
            ]
        );
        // fit() merges ungrouped observations: same fit as grouped.
        let a = [
            Obs::new(5.0, 9, 10),
            Obs::new(10.0, 6, 10),
            Obs::new(15.0, 2, 10),
        ];
        let b = [
            Obs::new(15.0, 1, 5),
            Obs::new(5.0, 9, 10),
            Obs::new(10.0, 6, 10),
            Obs::new(15.0, 1, 5),
        ];
        let fa = fit(&a, Link::Logit, Scale::Linear).unwrap();
        let fb = fit(&b, Link::Logit, Scale::Linear).unwrap();
        assert_eq!(fb.points, 3);
        assert!(rel(fa.slope, fb.slope) < 1e-12 && rel(fa.deviance, fb.deviance) < 1e-10);
    }

    #[test]
    fn typed_errors() {
        let f = |d: &[Obs]| fit(d, Link::Logit, Scale::Linear).unwrap_err();
        assert_eq!(f(&[]), GlmError::Empty);
        let all_pass = [Obs::new(5.0, 40, 40), Obs::new(10.0, 40, 40)];
        assert_eq!(
            f(&all_pass),
            GlmError::NoVariation {
                all_pass: true,
                runs: 80
            }
        );
        assert!(f(&all_pass).to_string().contains("higher rates"));
        let all_fail = [Obs::new(5.0, 0, 4), Obs::new(10.0, 0, 4)];
        assert!(matches!(
            f(&all_fail),
            GlmError::NoVariation {
                all_pass: false,
                ..
            }
        ));
        let one_x = [Obs::new(5.0, 3, 4), Obs::new(5.0, 1, 4)];
        assert_eq!(f(&one_x), GlmError::FewerThanTwoX { distinct: 1 });
        assert!(matches!(
            f(&[Obs::new(f64::NAN, 1, 2), Obs::new(1.0, 1, 2)]),
            GlmError::NonFinite { index: 0, .. }
        ));
        assert!(matches!(
            f(&[Obs::new(1.0, 3, 2), Obs::new(2.0, 1, 2)]),
            GlmError::InvalidCounts { index: 0, .. }
        ));
        assert!(matches!(
            f(&[Obs::new(1.0, 1, 2), Obs::new(2.0, 0, 0)]),
            GlmError::InvalidCounts { index: 1, .. }
        ));
        assert!(matches!(
            fit(
                &[Obs::new(0.0, 1, 2), Obs::new(2.0, 1, 2)],
                Link::Logit,
                Scale::Log
            ),
            Err(GlmError::NonPositiveForLog { index: 0, .. })
        ));
        // Complete separation: all pass up to 20, all fail from 25.
        let sep: Vec<Obs> = [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
            .iter()
            .map(|&x| Obs::new(x, if x <= 20.0 { 30 } else { 0 }, 30))
            .collect();
        let e = f(&sep);
        assert_eq!(
            e,
            GlmError::Separation {
                quasi: false,
                decreasing: true,
                pass_edge: 20.0,
                fail_edge: 25.0,
                pass_runs: 120,
                fail_runs: 60
            }
        );
        assert!(e.to_string().contains("between 20 and 25"), "{e}");
        // Quasi-complete: only x = 20 has both outcomes.
        let mut q = sep.clone();
        q[3].passes = 17;
        let e = f(&q);
        assert!(
            matches!(
                e,
                GlmError::Separation {
                    quasi: true,
                    pass_edge: 20.0,
                    ..
                }
            ),
            "{e}"
        );
        // Increasing curve separated.
        let inc = [Obs::new(1.0, 0, 5), Obs::new(2.0, 5, 5)];
        assert!(matches!(
            f(&inc),
            GlmError::Separation {
                decreasing: false,
                ..
            }
        ));
        // Levels.
        let ok = fit(
            &fixture_data(&serde_json::from_str(FIXTURE).unwrap(), "grid"),
            Link::Logit,
            Scale::Linear,
        )
        .unwrap();
        assert!(matches!(
            ok.critical_value(1.0, 0.95),
            Err(GlmError::InvalidLevel { what: "p", .. })
        ));
        assert!(matches!(
            ok.critical_value(0.9, 0.0),
            Err(GlmError::InvalidLevel { .. })
        ));
        // Every error message is non-empty prose.
        for e in [GlmError::Empty, f(&one_x), f(&q)] {
            assert!(e.to_string().len() > 30);
        }
    }

    /// Near-separation stays finite: one failure among the passes keeps the MLE finite
    /// however steep, and the fit converges.
    #[test]
    fn steep_but_not_separated() {
        let d = [
            Obs::new(5.0, 30, 30),
            Obs::new(10.0, 30, 30),
            Obs::new(15.0, 29, 30),
            Obs::new(20.0, 1, 30),
            Obs::new(25.0, 0, 30),
        ];
        for link in Link::ALL {
            let f = fit(&d, link, Scale::Linear).unwrap();
            assert!(
                f.converged && f.slope < -0.5 && f.slope.is_finite(),
                "{link} {f:?}"
            );
        }
    }

    /// The curve inverts x_p, and the band contains the curve and widens away from the
    /// data's centre; the signed root is 0 at x_p and z at the lower bound.
    #[test]
    fn band_critical_values_and_signed_root() {
        let v: Value = serde_json::from_str(FIXTURE).unwrap();
        for (name, link, scale) in [
            ("grid", Link::Logit, Scale::Linear),
            ("grid", Link::Probit, Scale::Linear),
            ("dispersed", Link::Cloglog, Scale::Linear),
            ("grid", Link::Cloglog, Scale::Log),
        ] {
            let f = fit(&fixture_data(&v, name), link, scale).unwrap();
            for p in [0.5, 0.9, 0.99] {
                let x = f.critical_x(p);
                // mu(x_p) = p to rounding of g and g^-1.
                assert!((f.probability(x) - p).abs() < 1e-12, "{name} {link} {p}");
                let cv = f.critical_value(p, 0.95).unwrap();
                let (lo, hi) = (cv.lower.unwrap(), cv.upper.unwrap());
                assert!(lo < x && x < hi);
                assert!(f.signed_root(p, x).abs() < 1e-6);
                // r at the bound is z_C to the root finder's tolerance (1e-12 in u,
                // times dr/du ~ 1/se).
                let z = normal::quantile(0.95);
                assert!((f.signed_root(p, lo) - z).abs() < 1e-7, "{name} {link} {p}");
                assert!((f.signed_root(p, hi) + z).abs() < 1e-7);
                // r decreases through x_p.
                assert!(f.signed_root(p, 0.5 * (lo + x)) > 0.0);
                assert!(f.signed_root(p, 0.5 * (x + hi)) < 0.0);
            }
            let xs: Vec<f64> = (1..=50).map(|i| i as f64).collect();
            let band = f.curve(&xs, 0.95);
            for b in &band {
                assert!(b.lower <= b.p && b.p <= b.upper, "{b:?}");
                assert!(b.lower >= 0.0 && b.upper <= 1.0);
            }
            // eta's standard error is smallest inside the data and grows outside.
            assert!(f.eta_se(60.0) > f.eta_se(20.0));
            assert!(f.eta_se(1.0) > f.eta_se(20.0));
        }
    }

    /// A weak slope leaves the lower bound unbounded (r's limit sqrt(D0 - D) < z)
    /// rather than inventing a number; fit_auto warns.
    #[test]
    fn flat_likelihood_is_unbounded() {
        let d = [
            Obs::new(10.0, 15, 20),
            Obs::new(20.0, 14, 20),
            Obs::new(30.0, 13, 20),
        ];
        let f = fit(&d, Link::Logit, Scale::Linear).unwrap();
        assert!((f.null_deviance - f.deviance).sqrt() < normal::quantile(0.95));
        let cv = f.critical_value(0.9, 0.95).unwrap();
        assert!(cv.lower.is_none() && cv.upper.is_none());
        assert!(cv.lower_delta.is_finite());
        // r stays below z however far out.
        for x0 in [-1e3, -1e5, -1e7] {
            assert!(f.signed_root(0.9, x0) < normal::quantile(0.95));
        }
        let a = fit_auto(&d, None, &[0.9], 0.95).unwrap();
        assert!(
            a.warnings.iter().any(|w| w.contains("unbounded")),
            "{:?}",
            a.warnings
        );
    }

    /// Critical values outside the data are flagged, and p = 0.99 with a failure at
    /// A pass rate that does not move with x (sun_tracking's tumble rates): every lower
    /// bound is unbounded, and one warning says why instead of three per p.
    #[test]
    fn a_flat_curve_gets_one_warning() {
        let d = [
            Obs::new(1.0, 18, 20),
            Obs::new(2.0, 19, 20),
            Obs::new(3.0, 18, 20),
        ];
        let a = fit_auto(&d, None, &[0.5, 0.9, 0.99], 0.95).unwrap();
        assert!(a.primary.critical.iter().all(|c| c.lower.is_none()));
        let flat = a
            .warnings
            .iter()
            .filter(|w| w.contains("no measurable dependence on the rate"))
            .count();
        assert_eq!(flat, 1, "{:?}", a.warnings);
        assert!(
            !a.warnings
                .iter()
                .any(|w| w.contains("do not bracket") || w.contains("outside the observed")),
            "{:?}",
            a.warnings
        );
    }

    /// every rate is "not bracketed"; no knee without a failure-free rate.
    #[test]
    fn extrapolation_warnings() {
        let d = [
            Obs::new(5.0, 37, 40),
            Obs::new(10.0, 30, 40),
            Obs::new(15.0, 21, 40),
            Obs::new(20.0, 9, 40),
        ];
        let a = fit_auto(&d, Some(Link::Probit), &[0.5, 0.99], 0.95).unwrap();
        let c = &a.primary.critical;
        assert!(!c[0].extrapolated && c[0].bracketed);
        assert!(c[1].extrapolated && !c[1].bracketed && c[1].x < 5.0);
        assert_eq!(a.primary.name, "probit in x");
        assert_eq!(a.primary.knee.region_end, None);
        assert!(!a.primary.knee.detected && a.remedy.is_none());
        let w = a.warnings.join("\n");
        assert!(
            w.contains("x_0.99") && w.contains("outside the observed rates"),
            "{w}"
        );
        assert!(
            w.contains("do not bracket p = 0.99") && w.contains("at or above"),
            "{w}"
        );
        assert!(!w.contains("x_0.5 ="), "{w}");
        assert!(matches!(
            fit_auto(&d, None, &[1.5], 0.95),
            Err(GlmError::InvalidLevel { what: "p", .. })
        ));
    }

    /// Goodness of fit: the grouped grid uses the deviance test, the dispersed runs
    /// Hosmer-Lemeshow; and Hosmer-Lemeshow on a small hand-checked case.
    #[test]
    fn goodness_of_fit_test_choice() {
        let v: Value = serde_json::from_str(FIXTURE).unwrap();
        let g = fit(&fixture_data(&v, "grid"), Link::Logit, Scale::Linear).unwrap();
        let t = g.goodness_of_fit().unwrap();
        assert_eq!((t.test, t.df, t.groups), (GofTest::Deviance, 7, 9));
        assert_eq!(t.statistic, g.deviance);
        let d = fit(&fixture_data(&v, "dispersed"), Link::Logit, Scale::Linear).unwrap();
        let t = d.goodness_of_fit().unwrap();
        assert_eq!((t.test, t.df, t.groups), (GofTest::HosmerLemeshow, 8, 10));
        assert!(t.p_value > 0.0 && t.p_value < 1.0);
        // Hand check: four rates of 2 runs (below GOF_MIN_TRIALS), so HL with g = 4
        // groups of one rate each; the statistic is then the Pearson chi-square with
        // 4 - 2 df.
        let small = [
            Obs::new(1.0, 2, 2),
            Obs::new(2.0, 1, 2),
            Obs::new(3.0, 2, 2),
            Obs::new(4.0, 0, 2),
        ];
        let f = fit(&small, Link::Logit, Scale::Linear).unwrap();
        let t = f.goodness_of_fit().unwrap();
        let pearson: f64 = small
            .iter()
            .map(|o| {
                let mu = f.probability(o.x);
                let n = o.trials as f64;
                (o.passes as f64 - n * mu).powi(2) / (n * mu * (1.0 - mu))
            })
            .sum();
        assert_eq!((t.test, t.df, t.groups), (GofTest::HosmerLemeshow, 2, 4));
        assert!(rel(t.statistic, pearson) < 1e-12);
        assert!(rel(t.p_value, (-pearson / 2.0).exp()) < 1e-10); // chi2(2) tail
        // Two rates: no degrees of freedom.
        let two = [Obs::new(1.0, 8, 10), Obs::new(2.0, 3, 10)];
        assert!(
            fit(&two, Link::Logit, Scale::Linear)
                .unwrap()
                .goodness_of_fit()
                .is_none()
        );
    }

    /// Draws a grid data set from P(pass | x) = `p(x)`, `runs(rng)` runs per rate.
    fn draw(
        rng: &mut ChaCha8Rng,
        xs: &[f64],
        p: impl Fn(f64) -> f64,
        runs: impl Fn(&mut ChaCha8Rng) -> u64,
    ) -> Vec<Obs> {
        xs.iter()
            .map(|&x| {
                let n = runs(rng);
                Obs::new(x, binomial(rng, n, p(x)), n)
            })
            .collect()
    }

    /// Coverage of the one-sided 95 % profile lower bound of x_0.9 on a true logistic
    /// curve, logit P = 6 - 0.25 x (x_0.9 = 15.211), 8 rates 5..40 x 30 runs, 1000
    /// replications. The bound is asserted to cover in 93-97 %: a bound with exactly
    /// 95 % coverage lands outside with probability ~0.4 % (binomial sd of 1000
    /// Bernoulli(0.95) is 0.69 %, the band is +-2.9 sd), while the delta-method bound,
    /// 92.7 % in the same replications, would fail it. Measured: lower 94.2 %, upper
    /// 95.2 %. The seed is fixed, so the test is deterministic; it fails if a change
    /// moves the bound's calibration by more than about 1 point. Also checks that the
    /// knee check (0.1 % false alarms) and the deviance test (4.0 % at 5 %) hold their
    /// levels when the model is right.
    #[test]
    fn coverage_of_the_lower_bound() {
        let xs: Vec<f64> = (1..=8).map(|i| 5.0 * i as f64).collect();
        let truth = |x: f64| logistic(6.0 - 0.25 * x);
        let x90 = (6.0 - Link::Logit.link(0.9)) / 0.25;
        let mut rng = ChaCha8Rng::seed_from_u64(0x6c6d_2024);
        let reps = 1000;
        let (mut lo, mut hi, mut delta, mut knee, mut gof) = (0, 0, 0, 0, 0);
        for _ in 0..reps {
            let d = draw(&mut rng, &xs, truth, |_| 30);
            let f = fit(&d, Link::Logit, Scale::Linear).unwrap();
            let cv = f.critical_value(0.9, 0.95).unwrap();
            lo += cv.lower.is_none_or(|l| l <= x90) as usize;
            hi += cv.upper.is_none_or(|u| u >= x90) as usize;
            delta += (cv.lower_delta <= x90) as usize;
            knee += f.knee_check(KNEE_ALPHA).detected as usize;
            gof += (f.goodness_of_fit().unwrap().p_value < 0.05) as usize;
        }
        let pct = |k: usize| 100.0 * k as f64 / reps as f64;
        eprintln!(
            "coverage of x_0.9 = {x90:.3}: lower {:.1} %, upper {:.1} %, delta lower {:.1} %; \
             knee false alarms {:.1} %, deviance test rejections {:.1} %",
            pct(lo),
            pct(hi),
            pct(delta),
            pct(knee),
            pct(gof)
        );
        assert!(
            (93.0..=97.0).contains(&pct(lo)),
            "lower coverage {}",
            pct(lo)
        );
        assert!(
            (93.0..=97.0).contains(&pct(hi)),
            "upper coverage {}",
            pct(hi)
        );
        // Level checks (the checks are approximate: these only catch gross errors).
        assert!(pct(knee) <= 6.0, "knee false alarms {}", pct(knee));
        assert!(
            (2.0..=9.0).contains(&pct(gof)),
            "gof rejections {}",
            pct(gof)
        );
    }

    /// Dispersed rates (one run each, x ~ U(2, 45), true logit P = 5 - 0.2 x, 300 runs,
    /// 1000 replications): the profile lower bound of x_0.9 covers in 93-97 % (as
    /// above; measured 95.2 %), and Hosmer-Lemeshow (the test these data get) rejects the true model at
    /// 5 % in 2-9 % of replications (its chi-square(8) reference is approximate: the
    /// band only catches a wrong statistic or df).
    #[test]
    fn dispersed_coverage_and_hosmer_lemeshow_level() {
        let mut rng = ChaCha8Rng::seed_from_u64(300);
        let x90 = (5.0 - Link::Logit.link(0.9)) / 0.2;
        let reps = 1000;
        let (mut lo, mut hl) = (0, 0);
        for _ in 0..reps {
            let runs: Vec<(f64, bool)> = (0..300)
                .map(|_| {
                    let x = 2.0 + 43.0 * uniform(&mut rng);
                    (x, uniform(&mut rng) < logistic(5.0 - 0.2 * x))
                })
                .collect();
            let f = fit(&group_runs(&runs), Link::Logit, Scale::Linear).unwrap();
            let cv = f.critical_value(0.9, 0.95).unwrap();
            lo += cv.lower.is_none_or(|l| l <= x90) as usize;
            let g = f.goodness_of_fit().unwrap();
            assert_eq!(g.test, GofTest::HosmerLemeshow);
            hl += (g.p_value < 0.05) as usize;
        }
        let pct = |k: usize| 100.0 * k as f64 / reps as f64;
        eprintln!(
            "dispersed: coverage of x_0.9 = {x90:.3} by the lower bound {:.1} %, \
             Hosmer-Lemeshow rejections {:.1} %",
            pct(lo),
            pct(hl)
        );
        assert!(
            (93.0..=97.0).contains(&pct(lo)),
            "lower coverage {}",
            pct(lo)
        );
        assert!((2.0..=9.0).contains(&pct(hl)), "HL rejections {}", pct(hl));
    }

    /// The knee: P(pass) = 1 up to 22 deg/s, then 0.37 + 0.63 exp(-(x - 22)/6) (0.75 at
    /// 25, 0.40 at 40), 8 rates 5..40 x 20-50 runs; the true x_0.99 is 22.1.
    fn knee_truth(x: f64) -> f64 {
        if x <= 22.0 {
            1.0
        } else {
            0.37 + 0.63 * (-(x - 22.0) / 6.0).exp()
        }
    }

    fn knee_data(rng: &mut ChaCha8Rng) -> Vec<Obs> {
        let xs: Vec<f64> = (1..=8).map(|i| 5.0 * i as f64).collect();
        draw(rng, &xs, knee_truth, |r| 20 + (r.next_u64() % 31))
    }

    /// One knee data set in detail: the plain logit's x_0.99 is far below 22 and the
    /// check fires; the remedy is not contradicted and puts x_0.99 near the last
    /// failure-free rate.
    #[test]
    fn knee_detected_and_remedied() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let d = knee_data(&mut rng);
        let a = fit_auto(&d, None, &[0.5, 0.9, 0.99], 0.95).unwrap();
        let p = &a.primary;
        eprintln!(
            "data {:?}",
            d.iter()
                .map(|o| (o.x, o.passes, o.trials))
                .collect::<Vec<_>>()
        );
        eprintln!("warnings:\n  {}", a.warnings.join("\n  "));
        assert_eq!(p.name, "logit in x");
        assert!(p.knee.detected, "{:?}", p.knee);
        assert_eq!(p.knee.region_end, Some(20.0));
        let x99 = p.critical[2].x;
        assert!(x99 < 14.0, "logit x_0.99 = {x99}");
        let r = a.remedy.as_ref().expect("remedy");
        assert!(r.resolved && !r.report.knee.detected);
        assert_eq!(r.candidates.len(), 6);
        let rx99 = r.report.critical[2].x;
        assert!((16.0..=25.0).contains(&rx99), "remedy x_0.99 = {rx99}");
        assert!(r.report.critical[2].lower.unwrap() > x99);
        assert!(r.report.fit.aic < p.fit.aic);
        assert!(std::ptr::eq(a.recommended(), &r.report));
        assert!(a.warnings[0].starts_with("knee:"), "{:?}", a.warnings);
        // And the report serialises (the engine writes it as JSON).
        let j = serde_json::to_value(&a).unwrap();
        assert_eq!(j["primary"]["fit"]["link"], "logit");
        assert!(j["remedy"]["candidates"].as_array().unwrap().len() == 6);
    }

    /// 200 knee data sets: how often the check fires on the logit, the chosen remedy,
    /// and the median x_0.99 of each (the numbers in fit_auto's documentation).
    #[test]
    fn knee_over_replications() {
        let mut rng = ChaCha8Rng::seed_from_u64(2022);
        let reps = 200;
        let (mut detected, mut resolved) = (0, 0);
        let (mut plain, mut remedied, mut below) = (Vec::new(), Vec::new(), Vec::new());
        let mut chosen = std::collections::BTreeMap::new();
        const ALTERNATIVES: [(Link, Scale); 4] = [
            (Link::Logit, Scale::Linear),
            (Link::Cloglog, Scale::Linear),
            (Link::Logit, Scale::Log),
            (Link::Cloglog, Scale::Log),
        ];
        let mut alt: Vec<Vec<f64>> = vec![Vec::new(); 4];
        let mut window: Vec<Vec<f64>> = vec![Vec::new(); 4];
        let mut alt_dev = [0.0; 4];
        let mut lower = Vec::new();
        let mut clean = Vec::new();
        let mut gof_rejected = 0;
        for _ in 0..reps {
            let d = knee_data(&mut rng);
            let a = fit_auto(&d, None, &[0.99], 0.95).unwrap();
            let p = &a.primary;
            plain.push(p.critical[0].x);
            clean.push(p.knee.expected_failures);
            // What the brief's first idea would see: the expected failures below the
            // fitted x_0.99.
            below.push(
                p.fit
                    .data
                    .iter()
                    .filter(|o| o.x < p.critical[0].x)
                    .map(|o| o.trials as f64 * (1.0 - p.fit.probability(o.x)))
                    .sum::<f64>(),
            );
            // The alternatives the documentation compares: each model over the whole
            // sweep, and fits restricted to the rates up to 30 (the knee's window).
            for (k, (link, scale)) in ALTERNATIVES.iter().enumerate() {
                let f = fit(&d, *link, *scale).unwrap();
                alt[k].push(f.critical_x(0.99));
                alt_dev[k] += f.deviance / reps as f64;
                let w: Vec<Obs> = d.iter().copied().filter(|o| o.x <= 30.0).collect();
                window[k].push(fit(&w, *link, *scale).unwrap().critical_x(0.99));
            }
            if let Some(r) = &a.remedy {
                lower.push(r.report.critical[0].lower.unwrap_or(f64::NEG_INFINITY));
                gof_rejected += r.report.gof.is_some_and(|g| g.p_value < 0.05) as usize;
                resolved += r.resolved as usize;
                detected += 1;
                *chosen.entry(r.report.name.clone()).or_insert(0) += 1;
                remedied.push(r.report.critical[0].x);
            } else {
                remedied.push(p.critical[0].x);
            }
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(|a, b| a.total_cmp(b));
            v[v.len() / 2]
        };
        let q = |v: &Vec<f64>, f: f64| v[((v.len() - 1) as f64 * f) as usize];
        let (mp, mr, mb) = (
            median(&mut plain),
            median(&mut remedied),
            median(&mut below),
        );
        eprintln!(
            "knee: detected {detected}/{reps}, resolved {resolved}; chosen {chosen:?}; \
             median x_0.99 logit {mp:.1} (10-90 % {:.1}-{:.1}), analysis {mr:.1} \
             (10-90 % {:.1}-{:.1}); median expected failures below the logit's x_0.99 {mb:.2}",
            q(&plain, 0.1),
            q(&plain, 0.9),
            q(&remedied, 0.1),
            q(&remedied, 0.9)
        );
        clean.sort_by(|a, b| a.total_cmp(b));
        eprintln!(
            "  logit: expected failures in the failure-free region, 10/50/90 %: {:.2} {:.2} {:.2}",
            q(&clean, 0.1),
            q(&clean, 0.5),
            q(&clean, 0.9)
        );
        for k in 0..4 {
            let (l, sc) = ALTERNATIVES[k];
            eprintln!(
                "  {:16} whole sweep: median x_0.99 {:.1}, mean deviance {:.1} (6 df); \
                 rates <= 30 only: median x_0.99 {:.1}",
                model_name(l, sc),
                median(&mut alt[k]),
                alt_dev[k],
                median(&mut window[k])
            );
        }
        eprintln!(
            "  remedy: median 95 % lower bound of x_0.99 {:.1}, poor fit (deviance test, 5 %) \
             in {gof_rejected} of {detected}",
            median(&mut lower)
        );
        assert!(detected >= reps * 8 / 10, "detected {detected}");
        assert!(mp < 12.0, "median logit x_0.99 {mp}");
        assert!(mr > 16.0, "median remedied x_0.99 {mr}");
    }
}
