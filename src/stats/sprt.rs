//! Wald's sequential probability ratio test for a pass rate, decided at chunk
//! boundaries, and its exact operating characteristic.
//!
//! Wald (1945), "Sequential tests of statistical hypotheses", Ann. Math. Statist.
//! 16(2) 117-186. H0: p = p0 (acceptable reliability) against H1: p = p1 < p0
//! (rejectable). After s passes and f failures the log-likelihood ratio of H1 against
//! H0 is
//!
//!   llr = s ln(p1/p0) + f ln((1-p1)/(1-p0))
//!
//! (each pass lowers it, each failure raises it). With Wald's bounds A = (1-β)/α and
//! B = β/(1-α): reject H0 (the design fails the requirement) when llr >= ln A, accept
//! when llr <= ln B, otherwise continue; at `max_runs` without a crossing the result
//! is Undecided. α = P(reject | p0) and β = P(accept | p1) are the nominal risks. For
//! any stopping rule that rejects only with llr >= ln A and accepts only with llr <=
//! ln B (so also for decisions taken only every `chunk` runs, which overshoot the
//! bounds, and for the truncation at `max_runs`), the achieved risks obey Wald's
//! inequalities α' <= (1-β')/A <= α/(1-β) and β' <= B(1-α') <= β/(1-α).
//!
//! In failure counts: after n runs the test accepts iff f <= (ln B - n ln(p1/p0)) / D
//! and rejects iff f >= (ln A - n ln(p1/p0)) / D, D = ln((1-p1)/(1-p0)) - ln(p1/p0) > 0:
//! two parallel lines, a continuation band (ln A - ln B)/D failures wide
//! (`accept_max_failures`, `reject_min_failures`).
//!
//! The operating characteristic is computed exactly: the distribution of the failure
//! count over the paths still undecided is propagated chunk by chunk (convolved with
//! Binomial(chunk, 1 - p)), and the mass that crosses a bound at each chunk boundary
//! is absorbed. Only the continuation band carries mass, so a step costs O(band ×
//! band) plus O(chunk) once for the binomial weights.

use std::fmt;

/// Wald's SPRT of H0: p = p0 against H1: p = p1 (p1 < p0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sprt {
    /// Acceptable pass rate (H0), e.g. 0.99.
    pub p0: f64,
    /// Rejectable pass rate (H1), e.g. 0.95; 0 < p1 < p0.
    pub p1: f64,
    /// Nominal P(reject | p = p0).
    pub alpha: f64,
    /// Nominal P(accept | p = p1).
    pub beta: f64,
    /// Runs after which an uncrossed test stops as Undecided.
    pub max_runs: u64,
}

/// The outcome of the test at a decision point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// llr <= ln B: the pass rate is acceptable (H0).
    Accept,
    /// llr >= ln A: the pass rate is rejectable (H1), the design fails the requirement.
    Reject,
    /// Neither bound crossed; run more.
    Continue,
    /// Neither bound crossed by `max_runs`.
    Undecided,
}

impl Decision {
    /// "accept", "reject", "continue" or "undecided".
    pub fn name(self) -> &'static str {
        match self {
            Decision::Accept => "accept",
            Decision::Reject => "reject",
            Decision::Continue => "continue",
            Decision::Undecided => "undecided",
        }
    }
}

/// An out-of-range parameter: which field, its value, and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct SprtError {
    pub field: &'static str,
    pub value: f64,
    pub expected: String,
}

impl fmt::Display for Sprt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "SPRT p0 = {}, p1 = {}, alpha = {}, beta = {}, max_runs = {}",
            self.p0, self.p1, self.alpha, self.beta, self.max_runs
        )
    }
}

impl fmt::Display for SprtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "sequential test: {} = {}, expected {}",
            self.field, self.value, self.expected
        )
    }
}

impl std::error::Error for SprtError {}

/// The operating characteristic at one true pass rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oc {
    pub p_accept: f64,
    pub p_reject: f64,
    pub p_undecided: f64,
    /// Expected number of runs until the decision (max_runs for Undecided).
    pub expected_runs: f64,
}

impl Sprt {
    /// Checks 0 < p1 < p0 < 1, 0 < alpha < 1, 0 < beta < 1, alpha + beta < 1 and
    /// max_runs > 0 (in that order), naming the first field that is out of range.
    pub fn validate(&self) -> Result<(), SprtError> {
        let err = |field, value, expected: String| {
            Err(SprtError {
                field,
                value,
                expected,
            })
        };
        if !(self.p0 > 0.0 && self.p0 < 1.0) {
            return err(
                "p0",
                self.p0,
                "0 < p0 < 1 (the acceptable pass rate)".into(),
            );
        }
        if !(self.p1 > 0.0 && self.p1 < self.p0) {
            return err(
                "p1",
                self.p1,
                format!(
                    "0 < p1 < p0 = {} (the rejectable pass rate, below the acceptable one)",
                    self.p0
                ),
            );
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return err("alpha", self.alpha, "0 < alpha < 1".into());
        }
        if !(self.beta > 0.0 && self.beta < 1.0) {
            return err("beta", self.beta, "0 < beta < 1".into());
        }
        if self.alpha + self.beta >= 1.0 {
            return err(
                "beta",
                self.beta,
                format!(
                    "alpha + beta < 1 (alpha = {}; otherwise the bounds cross)",
                    self.alpha
                ),
            );
        }
        if self.max_runs == 0 {
            return err("max_runs", 0.0, "max_runs > 0".into());
        }
        Ok(())
    }

    /// (ln B, ln A) = (ln(β/(1-α)), ln((1-β)/α)): accept at or below the first, reject
    /// at or above the second. α = β = 0.05 gives ∓ln 19 = ∓2.944.
    pub fn thresholds(&self) -> (f64, f64) {
        (
            self.beta.ln() - (-self.alpha).ln_1p(),
            (-self.beta).ln_1p() - self.alpha.ln(),
        )
    }

    /// (ln(p1/p0), ln((1-p1)/(1-p0))): the llr's step per pass (< 0) and per failure
    /// (> 0).
    pub fn llr_steps(&self) -> (f64, f64) {
        (
            ((self.p1 - self.p0) / self.p0).ln_1p(),
            ((1.0 - self.p1) / (1.0 - self.p0)).ln(),
        )
    }

    /// The log-likelihood ratio of H1 against H0 after `passes` and `failures`.
    pub fn llr(&self, passes: u64, failures: u64) -> f64 {
        let (per_pass, per_failure) = self.llr_steps();
        passes as f64 * per_pass + failures as f64 * per_failure
    }

    /// The decision after `passes` and `failures` (call it at each chunk boundary).
    /// A crossing at max_runs counts; Undecided once passes + failures >= max_runs.
    pub fn decide(&self, passes: u64, failures: u64) -> Decision {
        let (ln_b, ln_a) = self.thresholds();
        let l = self.llr(passes, failures);
        if l >= ln_a {
            Decision::Reject
        } else if l <= ln_b {
            Decision::Accept
        } else if passes + failures >= self.max_runs {
            Decision::Undecided
        } else {
            Decision::Continue
        }
    }

    /// The most failures with which the test accepts after n runs ("after n runs the
    /// gate accepts with at most f failures"); None if it cannot accept yet (n below
    /// `min_runs_to_accept`). Found from the line, then settled on `decide`'s own
    /// comparison so that the two never disagree by rounding.
    pub fn accept_max_failures(&self, n: u64) -> Option<u64> {
        let (ln_b, _) = self.thresholds();
        let (per_pass, per_failure) = self.llr_steps();
        let accepts = |f: u64| self.llr(n - f, f) <= ln_b;
        let est = ((ln_b - n as f64 * per_pass) / (per_failure - per_pass)).floor();
        let mut f = est.clamp(-1.0, n as f64) as i64;
        while f < n as i64 && accepts((f + 1) as u64) {
            f += 1;
        }
        while f >= 0 && !accepts(f as u64) {
            f -= 1;
        }
        (f >= 0).then_some(f as u64)
    }

    /// The fewest failures with which the test rejects after n runs; None if even n
    /// failures do not (n below `min_runs_to_reject`).
    pub fn reject_min_failures(&self, n: u64) -> Option<u64> {
        let (_, ln_a) = self.thresholds();
        let (per_pass, per_failure) = self.llr_steps();
        let rejects = |f: u64| self.llr(n - f, f) >= ln_a;
        let est = ((ln_a - n as f64 * per_pass) / (per_failure - per_pass)).ceil();
        let mut f = est.clamp(0.0, n as f64 + 1.0) as u64;
        while f >= 1 && rejects(f - 1) {
            f -= 1;
        }
        while f <= n && !rejects(f) {
            f += 1;
        }
        (f <= n).then_some(f)
    }

    /// Runs needed to accept with no failure at all: ⌈ln B / ln(p1/p0)⌉ (72 for p0 =
    /// 0.99, p1 = 0.95, α = β = 0.05). If it exceeds max_runs the test cannot accept.
    pub fn min_runs_to_accept(&self) -> u64 {
        let (ln_b, _) = self.thresholds();
        let (per_pass, _) = self.llr_steps();
        let mut n = (ln_b / per_pass).ceil().max(1.0) as u64;
        while n > 1 && self.llr(n - 1, 0) <= ln_b {
            n -= 1;
        }
        while self.llr(n, 0) > ln_b {
            n += 1;
        }
        n
    }

    /// Runs needed to reject when every run fails: ⌈ln A / ln((1-p1)/(1-p0))⌉.
    pub fn min_runs_to_reject(&self) -> u64 {
        let (_, ln_a) = self.thresholds();
        let (_, per_failure) = self.llr_steps();
        let mut n = (ln_a / per_failure).ceil().max(1.0) as u64;
        while n > 1 && self.llr(0, n - 1) >= ln_a {
            n -= 1;
        }
        while self.llr(0, n) < ln_a {
            n += 1;
        }
        n
    }

    /// Exact operating characteristic when every run passes with probability `p_true`
    /// and the test is decided after each `chunk` runs (the last chunk shortened to end
    /// at max_runs). Cost: O(max_runs/chunk × band²) + O(chunk), band ≈ (ln A - ln
    /// B)/D + 1 failure counts (5 for the example above).
    ///
    /// Panics if chunk is 0; expects a validated test and 0 <= p_true <= 1.
    pub fn operating_characteristic(&self, p_true: f64, chunk: u64) -> Oc {
        assert!(chunk > 0, "operating_characteristic: chunk must be > 0");
        debug_assert!(self.validate().is_ok(), "{self}: {:?}", self.validate());
        debug_assert!((0.0..=1.0).contains(&p_true), "p_true = {p_true}");
        let q = 1.0 - p_true; // failure probability of one run
        let mut weights_full: Option<ChunkWeights> = None;
        // mass[i]: probability of the undecided paths with f_lo + i failures so far.
        let mut f_lo = 0u64;
        let mut mass = vec![1.0];
        let mut n = 0u64;
        let (mut p_accept, mut p_reject, mut expected_runs) = (0.0, 0.0, 0.0);
        while n < self.max_runs && !mass.is_empty() {
            let m = chunk.min(self.max_runs - n);
            let partial;
            let w = if m == chunk {
                weights_full.get_or_insert_with(|| ChunkWeights::new(m, q))
            } else {
                partial = ChunkWeights::new(m, q);
                &partial
            };
            let n_new = n + m;
            let acc = self.accept_max_failures(n_new);
            let rej = self.reject_min_failures(n_new);
            // Failure counts that continue: acc < f' < rej (and f' <= n_new). rej is
            // never Some(0): with no failure the llr is n ln(p1/p0) < 0 < ln A.
            let lo_c = acc.map_or(0, |a| a + 1);
            let hi_c = rej.map_or(n_new, |r| r - 1);
            let (mut acc_step, mut rej_step) = (0.0, 0.0);
            let new_lo = lo_c.max(f_lo);
            let new_hi = hi_c.min(f_lo + mass.len() as u64 - 1 + m);
            let mut new_mass = if new_hi >= new_lo {
                vec![0.0; (new_hi - new_lo + 1) as usize]
            } else {
                Vec::new()
            };
            for (i, &pm) in mass.iter().enumerate() {
                if pm == 0.0 {
                    continue;
                }
                let f = f_lo + i as u64;
                if let Some(a) = acc.filter(|&a| a >= f) {
                    acc_step += pm * w.cdf[(a - f).min(m) as usize];
                }
                if let Some(r) = rej {
                    let need = r.saturating_sub(f);
                    if need <= m {
                        rej_step += pm * w.sf[need as usize];
                    }
                }
                if !new_mass.is_empty() {
                    let j_lo = new_lo.saturating_sub(f);
                    let j_hi = new_hi.saturating_sub(f).min(m);
                    if new_hi >= f {
                        for j in j_lo..=j_hi {
                            new_mass[(f + j - new_lo) as usize] += pm * w.pmf[j as usize];
                        }
                    }
                }
            }
            p_accept += acc_step;
            p_reject += rej_step;
            expected_runs += (acc_step + rej_step) * n_new as f64;
            mass = new_mass;
            f_lo = new_lo;
            n = n_new;
        }
        let p_undecided: f64 = mass.iter().sum();
        expected_runs += p_undecided * self.max_runs as f64;
        Oc {
            p_accept,
            p_reject,
            p_undecided,
            expected_runs,
        }
    }
}

/// Binomial(m, q) weights of the failures in one chunk: pmf, cdf P(J <= j) and upper
/// tail P(J >= j) (summed from the top, so small tails keep their digits).
struct ChunkWeights {
    pmf: Vec<f64>,
    cdf: Vec<f64>,
    sf: Vec<f64>,
}

impl ChunkWeights {
    fn new(m: u64, q: f64) -> Self {
        let len = m as usize + 1;
        let mut pmf = vec![0.0; len];
        if q <= 0.0 {
            pmf[0] = 1.0;
        } else if q >= 1.0 {
            pmf[len - 1] = 1.0;
        } else {
            // ln pmf_j = ln C(m, j) + j ln q + (m - j) ln(1 - q), with ln C built up by
            // ratios (no ln Γ differences, no underflow of q^j on the way).
            let (lq, lp) = (q.ln(), (-q).ln_1p());
            let mut ln_c = 0.0;
            for j in 0..len {
                if j > 0 {
                    ln_c += ((m - j as u64 + 1) as f64 / j as f64).ln();
                }
                pmf[j] = (ln_c + j as f64 * lq + (m - j as u64) as f64 * lp).exp();
            }
        }
        let mut cdf = vec![0.0; len];
        let mut acc = 0.0;
        for j in 0..len {
            acc += pmf[j];
            cdf[j] = acc;
        }
        let mut sf = vec![0.0; len];
        let mut acc = 0.0;
        for j in (0..len).rev() {
            acc += pmf[j];
            sf[j] = acc;
        }
        ChunkWeights { pmf, cdf, sf }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn gate() -> Sprt {
        Sprt {
            p0: 0.99,
            p1: 0.95,
            alpha: 0.05,
            beta: 0.05,
            max_runs: 1000,
        }
    }

    #[test]
    fn hand_checked_thresholds() {
        // ln 19 = 2.9444389791664403; ln(0.95/0.99) = -0.041242958534049134;
        // ln(0.05/0.01) = ln 5 = 1.6094379124341003 (Python's math.log, 17 digits).
        // Tolerance 4e-16 absolute: one or two roundings of values near 1-3.
        let s = gate();
        let (ln_b, ln_a) = s.thresholds();
        assert!((ln_a - 2.9444389791664403).abs() <= 4e-16);
        assert!((ln_b + 2.9444389791664403).abs() <= 4e-16);
        let (per_pass, per_failure) = s.llr_steps();
        assert!((per_pass + 0.041242958534049134).abs() <= 1e-17);
        assert!((per_failure - 1.6094379124341003).abs() <= 4e-16);
        // ln 19 / 0.041243 = 71.39 → 72 clean runs to accept; ln 19 / ln 5 = 1.83 → two
        // straight failures reject.
        assert_eq!(s.min_runs_to_accept(), 72);
        assert_eq!(s.min_runs_to_reject(), 2);
        assert_eq!(s.decide(71, 0), Decision::Continue);
        assert_eq!(s.decide(72, 0), Decision::Accept);
        assert_eq!(s.decide(0, 2), Decision::Reject);
        assert_eq!(s.decide(1, 1), Decision::Continue);
        // The lines f <= (ln B - n ln(p1/p0))/D and f >= (ln A - n ln(p1/p0))/D, D =
        // 1.6506808709681494: at n = 100, 0.71 and 4.28; at 200, 3.21 and 6.78; at
        // 1000, 23.20 and 26.77.
        for (n, acc, rej) in [
            (71, None, Some(4)),
            (72, Some(0), Some(4)),
            (100, Some(0), Some(5)),
        ]
        .into_iter()
        .chain([(200, Some(3), Some(7)), (1000, Some(23), Some(27))])
        {
            assert_eq!(s.accept_max_failures(n), acc, "n = {n}");
            assert_eq!(s.reject_min_failures(n), rej, "n = {n}");
        }
        assert_eq!(s.reject_min_failures(1), None);
        assert_eq!(s.reject_min_failures(2), Some(2));
        // max_runs: an uncrossed count there is Undecided, a crossing still decides.
        assert_eq!(s.decide(975, 25), Decision::Undecided);
        assert_eq!(s.decide(974, 26), Decision::Undecided);
        assert_eq!(s.decide(977, 23), Decision::Accept);
    }

    #[test]
    fn boundaries_agree_with_decide() {
        // accept_max_failures / reject_min_failures classify every (n, f) exactly as
        // `decide` does (the DP relies on it).
        for s in [
            gate(),
            Sprt {
                p0: 0.999,
                p1: 0.99,
                alpha: 0.01,
                beta: 0.1,
                max_runs: 5000,
            },
        ] {
            for n in 1..=600u64 {
                let acc = s.accept_max_failures(n);
                let rej = s.reject_min_failures(n);
                for f in 0..=n {
                    let want = s.decide(n - f, f);
                    let got = if acc.is_some_and(|a| f <= a) {
                        Decision::Accept
                    } else if rej.is_some_and(|r| f >= r) {
                        Decision::Reject
                    } else {
                        Decision::Continue
                    };
                    assert_eq!(got, want, "{s} n={n} f={f}");
                }
            }
        }
    }

    #[test]
    fn validation_names_the_field() {
        let cases = [
            (Sprt { p0: 1.0, ..gate() }, "p0"),
            (
                Sprt {
                    p1: 0.995,
                    ..gate()
                },
                "p1",
            ),
            (Sprt { p1: 0.0, ..gate() }, "p1"),
            (
                Sprt {
                    alpha: 0.0,
                    ..gate()
                },
                "alpha",
            ),
            (
                Sprt {
                    beta: 1.0,
                    ..gate()
                },
                "beta",
            ),
            (
                Sprt {
                    alpha: 0.6,
                    beta: 0.5,
                    ..gate()
                },
                "beta",
            ),
            (
                Sprt {
                    max_runs: 0,
                    ..gate()
                },
                "max_runs",
            ),
            (
                Sprt {
                    p0: f64::NAN,
                    ..gate()
                },
                "p0",
            ),
        ];
        for (s, field) in cases {
            let e = s.validate().unwrap_err();
            assert_eq!(e.field, field, "{s}");
            let msg = e.to_string();
            assert!(msg.contains(field) && msg.contains("expected"), "{msg}");
        }
        assert_eq!(gate().validate(), Ok(()));
        let e = Sprt {
            p1: 0.995,
            ..gate()
        }
        .validate()
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "sequential test: p1 = 0.995, expected 0 < p1 < p0 = 0.99 (the rejectable pass \
             rate, below the acceptable one)"
        );
    }

    #[test]
    fn oc_matches_brute_force_enumeration() {
        // Every one of the 2^11 pass/fail sequences of a small test, decided at runs 3,
        // 6, 9 and 11 (last chunk partial), weighted by its probability. The same sums
        // in another order: 1e-13 relative (observed 2e-14 on the mean run count, a
        // sum of 2048 rounded products).
        let s = Sprt {
            p0: 0.9,
            p1: 0.6,
            alpha: 0.1,
            beta: 0.1,
            max_runs: 11,
        };
        let chunk = 3;
        for p in [0.95_f64, 0.8, 0.6, 0.3] {
            let (mut pa, mut pr, mut pu, mut en) = (0.0, 0.0, 0.0, 0.0);
            for bits in 0u32..(1 << 11) {
                // The probability of the whole 11-run sequence; its outcome is decided
                // by its prefix, so summing over all sequences weights each prefix
                // by the sum over its continuations, i.e. by its own probability.
                let fails = bits.count_ones() as i32;
                let prob = (1.0 - p).powi(fails) * p.powi(11 - fails);
                let (mut passes, mut failures) = (0u64, 0u64);
                let mut outcome = Decision::Continue;
                for i in 0..11u64 {
                    if bits >> i & 1 == 1 {
                        failures += 1;
                    } else {
                        passes += 1;
                    }
                    let n = i + 1;
                    if n % chunk == 0 || n == s.max_runs {
                        outcome = s.decide(passes, failures);
                        if outcome != Decision::Continue {
                            break;
                        }
                    }
                }
                match outcome {
                    Decision::Accept => pa += prob,
                    Decision::Reject => pr += prob,
                    Decision::Undecided => pu += prob,
                    Decision::Continue => unreachable!("decided by run 11"),
                }
                en += prob * (passes + failures) as f64;
            }
            let oc = s.operating_characteristic(p, chunk);
            for (got, want, what) in [
                (oc.p_accept, pa, "accept"),
                (oc.p_reject, pr, "reject"),
                (oc.p_undecided, pu, "undecided"),
                (oc.expected_runs, en, "runs"),
            ] {
                let tol = 1e-13 * want.abs().max(1.0);
                assert!((got - want).abs() <= tol, "p={p} {what}: {got} vs {want}");
            }
            assert!((pa + pr + pu - 1.0).abs() <= 1e-14);
        }
    }

    #[test]
    fn oc_matches_simulated_streams() {
        // 20 000 Bernoulli streams per p with ChaCha8 (seed fixed), decided every 20
        // runs up to 610 (last chunk 10). Each estimate must lie within 4 Monte Carlo
        // standard errors of the exact value (for probabilities √(P(1-P)/N) with the
        // exact P; for the mean run count the sample SD/√N): 16 comparisons at 4σ fail
        // by chance with probability about 1e-3, and the seed is fixed, so a failure
        // means the DP and the simulation disagree.
        let s = Sprt {
            max_runs: 610,
            ..gate()
        };
        let chunk = 20;
        let streams = 20_000;
        let mut rng = ChaCha8Rng::seed_from_u64(20_240_611);
        for p in [0.99, 0.97, 0.95, 0.90] {
            let (mut na, mut nr, mut nu) = (0u32, 0u32, 0u32);
            let (mut sum_n, mut sum_n2) = (0.0, 0.0);
            for _ in 0..streams {
                let (mut passes, mut failures) = (0u64, 0u64);
                let outcome = loop {
                    let m = chunk.min(s.max_runs - passes - failures);
                    for _ in 0..m {
                        if rng.random::<f64>() < p {
                            passes += 1;
                        } else {
                            failures += 1;
                        }
                    }
                    let d = s.decide(passes, failures);
                    if d != Decision::Continue {
                        break d;
                    }
                };
                match outcome {
                    Decision::Accept => na += 1,
                    Decision::Reject => nr += 1,
                    _ => nu += 1,
                }
                let n = (passes + failures) as f64;
                sum_n += n;
                sum_n2 += n * n;
            }
            let oc = s.operating_characteristic(p, chunk);
            let nf = streams as f64;
            for (count, exact, what) in [
                (na, oc.p_accept, "accept"),
                (nr, oc.p_reject, "reject"),
                (nu, oc.p_undecided, "undecided"),
            ] {
                let se = (exact * (1.0 - exact) / nf).sqrt();
                let est = count as f64 / nf;
                assert!(
                    (est - exact).abs() <= 4.0 * se + 1e-12,
                    "p={p} {what}: {est} vs {exact}"
                );
            }
            let mean = sum_n / nf;
            let sd = (sum_n2 / nf - mean * mean).sqrt();
            let se = sd / nf.sqrt();
            assert!(
                (mean - oc.expected_runs).abs() <= 4.0 * se,
                "p={p} runs: {mean} vs {}",
                oc.expected_runs
            );
        }
    }

    #[test]
    fn oc_obeys_walds_bounds() {
        // α' <= α/(1-β) at p0 and β' <= β/(1-α) at p1 hold for any chunking and
        // truncation (module notes), so they are asserted exactly (plus 1e-12 for the
        // DP's rounding); the mass adds up to 1 within 1e-12 over up to 10^4 steps.
        for (s, chunks) in [
            (gate(), [1u64, 10, 100, 1000]),
            (
                Sprt {
                    max_runs: 10_000,
                    ..gate()
                },
                [1, 7, 50, 1000],
            ),
            (
                Sprt {
                    p0: 0.999,
                    p1: 0.99,
                    alpha: 0.01,
                    beta: 0.1,
                    max_runs: 10_000,
                },
                [1, 25, 100, 500],
            ),
        ] {
            for chunk in chunks {
                let at0 = s.operating_characteristic(s.p0, chunk);
                let at1 = s.operating_characteristic(s.p1, chunk);
                for oc in [at0, at1] {
                    let total = oc.p_accept + oc.p_reject + oc.p_undecided;
                    assert!((total - 1.0).abs() <= 1e-12, "{s} chunk {chunk}: {oc:?}");
                    // No decision before the first boundary (relative 1e-12: the
                    // mean is the absorbed mass times n, and the mass sums to 1 - ε).
                    let first = chunk.min(s.max_runs) as f64;
                    assert!(oc.expected_runs >= first * (1.0 - 1e-12));
                    assert!(oc.expected_runs <= s.max_runs as f64 * (1.0 + 1e-12));
                }
                assert!(
                    at0.p_reject <= s.alpha / (1.0 - s.beta) + 1e-12,
                    "{s} {chunk}: {at0:?}"
                );
                assert!(
                    at1.p_accept <= s.beta / (1.0 - s.alpha) + 1e-12,
                    "{s} {chunk}: {at1:?}"
                );
                // Coarser decisions overshoot more but do not flip the test: at p0 it
                // still accepts most of the time, at p1 it still rejects.
                assert!(at0.p_accept > 0.9 && at1.p_reject > 0.9, "{s} {chunk}");
            }
        }
    }

    #[test]
    fn oc_edges() {
        let s = gate();
        // Every run passes: accepted at the first boundary at or after 72 runs.
        let oc = s.operating_characteristic(1.0, 10);
        assert_eq!((oc.p_accept, oc.p_reject, oc.p_undecided), (1.0, 0.0, 0.0));
        assert_eq!(oc.expected_runs, 80.0);
        // Every run fails: rejected at the first boundary (10 failures >= 2).
        let oc = s.operating_characteristic(0.0, 10);
        assert_eq!((oc.p_accept, oc.p_reject, oc.p_undecided), (0.0, 1.0, 0.0));
        assert_eq!(oc.expected_runs, 10.0);
        // A test too short to accept: max_runs 50 < 72, so p = 1 is Undecided.
        let short = Sprt { max_runs: 50, ..s };
        let oc = short.operating_characteristic(1.0, 1);
        assert_eq!(
            (oc.p_accept, oc.p_undecided, oc.expected_runs),
            (0.0, 1.0, 50.0)
        );
    }
}
