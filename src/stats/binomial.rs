//! Binomial confidence bounds on a pass rate, and the sample sizes that demonstrate a
//! reliability.
//!
//! With k successes in n independent trials of unknown success probability p, and
//! confidence C:
//!
//! - Exact (Clopper & Pearson 1934, "The use of confidence or fiducial limits
//!   illustrated in the case of the binomial", Biometrika 26(4) 404-413), through the
//!   identity P(X >= k; n, p) = I_p(k, n-k+1):
//!   two-sided, low = B⁻¹((1-C)/2; k, n-k+1) (0 at k = 0) and high =
//!   B⁻¹((1+C)/2; k+1, n-k) (1 at k = n); one-sided, lower = B⁻¹(1-C; k, n-k+1) and
//!   upper = B⁻¹(C; k+1, n-k). B⁻¹ is `beta::beta_inc_inv`; the upper quantiles are
//!   taken from their upper tail (1-C)/2 or 1-C directly, never as 1 minus a rounded
//!   probability. Coverage is at least C for every p.
//! - Wilson (1927, "Probable inference, the law of succession, and statistical
//!   inference", JASA 22(158) 209-212), score interval without continuity correction,
//!   p̂ = k/n: (p̂ + z²/2n ± z √(p̂(1-p̂)/n + z²/4n²)) / (1 + z²/n), clamped to [0, 1],
//!   with z = Φ⁻¹((1+C)/2) two-sided and Φ⁻¹(C) one-sided. Coverage is near C on
//!   average but below it for some p.
//! - Sample size: the smallest n such that a run with at most f failures
//!   demonstrates reliability R at confidence C, i.e. the exact one-sided lower bound
//!   B⁻¹(1-C; n-f, f+1) >= R, equivalently P(X <= f; n, 1-R) <= 1-C with X the
//!   number of failures. At f = 0 it is the success-run formula n = ⌈ln(1-C)/ln R⌉
//!   (Hanson & Beard 2010, "Applying Monte Carlo simulation to launch vehicle design
//!   and requirements analysis", NASA/TP-2010-216447): 299 runs for 0.99 at 95 %.
//!
//! Preconditions, throughout: n > 0, k <= n, 0 < C < 1, 0 < R < 1 (debug-asserted).
//! n = 0 gives NaN bounds, as the campaign engine's `wilson_interval`; in release
//! builds the other violations give NaN (bounds) or u64::MAX / None (sample sizes).

use crate::stats::beta::{beta_inc_both, beta_inc_inv, beta_inc_inv_upper};
use crate::stats::normal;

fn valid(k: u64, n: u64, confidence: f64) -> bool {
    debug_assert!(
        k <= n,
        "binomial bound: k = {k} successes exceed n = {n} trials"
    );
    debug_assert!(
        confidence > 0.0 && confidence < 1.0,
        "binomial bound: confidence = {confidence}, expected 0 < C < 1"
    );
    n > 0 && k <= n && confidence > 0.0 && confidence < 1.0
}

/// Exact lower quantile B⁻¹(α; k, n-k+1): the p at which P(X >= k; n, p) = α.
fn exact_low(k: u64, n: u64, alpha: f64) -> f64 {
    if k == 0 {
        0.0
    } else {
        beta_inc_inv(k as f64, (n - k + 1) as f64, alpha)
    }
}

/// Exact upper quantile B⁻¹(1-α; k+1, n-k): the p at which P(X <= k; n, p) = α.
fn exact_high(k: u64, n: u64, alpha: f64) -> f64 {
    if k == n {
        1.0
    } else {
        beta_inc_inv_upper((k + 1) as f64, (n - k) as f64, alpha)
    }
}

/// Two-sided exact (Clopper-Pearson) interval for p from k successes in n trials.
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> (f64, f64) {
    if !valid(k, n, confidence) {
        return (f64::NAN, f64::NAN);
    }
    // (1 - C)/2 is exact in floating point for C >= 1/2 (Sterbenz, then a halving).
    let alpha = 0.5 * (1.0 - confidence);
    (exact_low(k, n, alpha), exact_high(k, n, alpha))
}

/// One-sided exact lower bound: p >= bound with confidence C (0 at k = 0).
pub fn exact_lower_bound(k: u64, n: u64, confidence: f64) -> f64 {
    if !valid(k, n, confidence) {
        return f64::NAN;
    }
    exact_low(k, n, 1.0 - confidence)
}

/// One-sided exact upper bound: p <= bound with confidence C (1 at k = n).
pub fn exact_upper_bound(k: u64, n: u64, confidence: f64) -> f64 {
    if !valid(k, n, confidence) {
        return f64::NAN;
    }
    exact_high(k, n, 1.0 - confidence)
}

/// The 97.5 % quantile of the standard normal (two-sided 95 %) as the campaign engine
/// has always written it: the summary's `pass_rate_ci95_*` columns use this z.
pub const Z95: f64 = 1.959963984540054;

/// The Wilson score interval for a given z (the campaign engine's 95 % interval is
/// `wilson_interval_z(k, n, Z95)`; NaN, NaN for n = 0).
///
/// z is taken as given: Z95 = 1.959963984540054 is Φ⁻¹(0.975) printed to
/// 16 digits, one ulp above what `normal::quantile` returns for the double 0.975 (and
/// one below the true quantile of the decimal 0.975), so results pinned with Z95 are
/// reproduced by `wilson_interval_z(k, n, Z95)`, not by `wilson_interval(k, n, 0.95)`,
/// which differs from them by about 1e-16.
pub fn wilson_interval_z(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Two-sided Wilson score interval at confidence C (z = Φ⁻¹((1+C)/2), no continuity
/// correction, clamped to [0, 1]).
pub fn wilson_interval(k: u64, n: u64, confidence: f64) -> (f64, f64) {
    if !valid(k, n, confidence) {
        return (f64::NAN, f64::NAN);
    }
    // Φ⁻¹((1+C)/2) through its exact upper tail (1-C)/2.
    let z = -normal::quantile(0.5 * (1.0 - confidence));
    wilson_interval_z(k, n, z)
}

/// One-sided Wilson lower bound at confidence C (z = Φ⁻¹(C)).
pub fn wilson_lower_bound(k: u64, n: u64, confidence: f64) -> f64 {
    if !valid(k, n, confidence) {
        return f64::NAN;
    }
    wilson_interval_z(k, n, -normal::quantile(1.0 - confidence)).0
}

/// One-sided Wilson upper bound at confidence C (z = Φ⁻¹(C)).
pub fn wilson_upper_bound(k: u64, n: u64, confidence: f64) -> f64 {
    if !valid(k, n, confidence) {
        return f64::NAN;
    }
    wilson_interval_z(k, n, -normal::quantile(1.0 - confidence)).1
}

/// (P(X <= k), P(X > k)) for X ~ Binomial(n, p), each accurate in relative terms when
/// it is the smaller (about 1e-14; `beta::beta_inc_both`), through
/// P(X <= k) = 1 - I_p(k+1, n-k).
pub fn binomial_cdf(k: u64, n: u64, p: f64) -> (f64, f64) {
    if k >= n || p <= 0.0 {
        return (1.0, 0.0);
    }
    if p >= 1.0 {
        return (0.0, 1.0);
    }
    let (upper_tail, cdf) = beta_inc_both((k + 1) as f64, (n - k) as f64, p);
    (cdf, upper_tail)
}

/// The operating characteristic of a fixed-size gate: (P(pass), P(fail)) when each of
/// `points` grid points runs `n` runs and passes with at most `max_failures` failures,
/// every run failing independently with probability `p_fail`. P(pass) =
/// P(X <= k)^m, X ~ Bin(n, q); P(fail) = -expm1(m ln(1 - P(X > k))), so that the
/// smaller of the two keeps its digits (checked against scipy and exact rationals,
/// tests/data/stats/gate_oc_scipy.json).
pub fn gate_pass_probability(n: u64, max_failures: u64, points: u64, p_fail: f64) -> (f64, f64) {
    if points == 0 {
        return (1.0, 0.0);
    }
    let (cdf, upper) = binomial_cdf(max_failures, n, p_fail);
    let m = points as f64;
    if upper < 0.5 {
        let ln_pass = m * (-upper).ln_1p();
        (ln_pass.exp(), -ln_pass.exp_m1())
    } else {
        let pass = cdf.powf(m);
        (pass, 1.0 - pass)
    }
}

fn valid_rc(reliability: f64, confidence: f64) -> bool {
    debug_assert!(
        reliability > 0.0 && reliability < 1.0,
        "reliability = {reliability}, expected 0 < R < 1"
    );
    debug_assert!(
        confidence > 0.0 && confidence < 1.0,
        "confidence = {confidence}, expected 0 < C < 1"
    );
    reliability > 0.0 && reliability < 1.0 && confidence > 0.0 && confidence < 1.0
}

/// Whether n runs with `failures` failures demonstrate R at C: P(X <= f; n, 1-R) <= 1-C.
///
/// 1 - R and 1 - C are exact for R, C >= 1/2 (Sterbenz), so the comparison is made on
/// the doubles given. The cdf is good to ~1e-14 relative; at the boundaries of the
/// fixture's 19 plans it sits at least 6e-6 (relative) from 1 - C on either side (the
/// closest: 0.0499997 at 4742 runs, one failure, 0.999 at 95 %), so rounding would
/// have to be 1e8 times larger to move a boundary.
fn demonstrates(n: u64, failures: u64, reliability: f64, confidence: f64) -> bool {
    n > failures && binomial_cdf(failures, n, 1.0 - reliability).0 <= 1.0 - confidence
}

/// The smallest number of runs n such that at most `failures` failures in n runs
/// demonstrate reliability R at confidence C (exact_lower_bound(n - f, n, C) >= R).
/// R = 0.99 at 95 %: 299 runs with no failure, 473 with one, 628 with two.
/// u64::MAX if the inputs are out of range (release builds).
pub fn runs_needed(reliability: f64, confidence: f64, failures: u64) -> u64 {
    if !valid_rc(reliability, confidence) {
        return u64::MAX;
    }
    // P(X <= f; n, q) decreases strictly in n, so the set of n that demonstrate is
    // [n*, ∞): bracket by doubling, then bisect.
    let mut lo = failures; // does not demonstrate (n = f: every run may fail)
    let mut hi = failures.saturating_add(1).max(2 * failures);
    while !demonstrates(hi, failures, reliability, confidence) {
        lo = hi;
        hi = match hi.checked_mul(2) {
            Some(h) => h,
            None => return u64::MAX,
        };
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if demonstrates(mid, failures, reliability, confidence) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The most failures that n runs may show and still demonstrate reliability R at
/// confidence C; None if even a clean run of n does not (n < runs_needed(R, C, 0)).
pub fn max_failures(n: u64, reliability: f64, confidence: f64) -> Option<u64> {
    if n == 0 || !valid_rc(reliability, confidence) {
        return None;
    }
    if !demonstrates(n, 0, reliability, confidence) {
        return None;
    }
    // P(X <= f) increases in f, so the failures that pass are [0, f*].
    let (mut lo, mut hi) = (0, n); // lo passes; hi = n never does
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if demonstrates(n, mid, reliability, confidence) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// Wilson score interval at 95 % (the campaign engine's, without continuity
/// correction).
pub fn wilson95(x: u64, n: u64) -> (f64, f64) {
    wilson_interval_z(x, n, Z95)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use serde_json::Value;

    const FIXTURE: &str = include_str!("../../tests/data/stats/binomial_scipy.json");

    fn fixture() -> Value {
        serde_json::from_str(FIXTURE).expect("binomial_scipy.json parses")
    }

    #[test]
    fn known_sample_sizes_and_their_neighbours() {
        // (R, C, f, n): Hanson & Beard's 299 for 0.99/95 %, and the one- and
        // two-failure plans; the same numbers are in the scipy fixture below.
        let cases = [
            (0.99, 0.95, 0, 299),
            (0.99, 0.95, 1, 473),
            (0.99, 0.95, 2, 628),
            (0.99, 0.90, 0, 230),
            (0.99, 0.90, 1, 388),
            (0.99, 0.90, 2, 531),
            (0.999, 0.95, 0, 2995),
        ];
        for (r, c, f, n) in cases {
            assert_eq!(runs_needed(r, c, f), n, "runs_needed({r}, {c}, {f})");
            // The defining property, through the exact bound itself, at n and n - 1.
            assert!(exact_lower_bound(n - f, n, c) >= r, "n = {n} demonstrates");
            assert!(
                exact_lower_bound(n - 1 - f, n - 1, c) < r,
                "n - 1 = {} does not",
                n - 1
            );
            assert_eq!(max_failures(n, r, c), Some(f));
            if f == 0 {
                assert_eq!(max_failures(n - 1, r, c), None);
            } else {
                assert_eq!(max_failures(n - 1, r, c), Some(f - 1));
            }
        }
    }

    #[test]
    fn zero_failure_size_is_the_success_run_formula() {
        // n = ⌈ln(1-C)/ln R⌉ (Hanson & Beard, eq. for zero failures), an independent
        // closed form: R^n <= 1-C. Cases where ln(1-C)/ln R is within 1e-9 of an
        // integer would be decided by rounding and are skipped (none in this grid).
        for &r in &[0.5_f64, 0.8, 0.9, 0.95, 0.97, 0.99, 0.995, 0.999, 0.9999] {
            for &c in &[0.6, 0.8, 0.9, 0.95, 0.99, 0.999] {
                let x = (1.0_f64 - c).ln() / r.ln();
                assert!((x - x.round()).abs() > 1e-9, "tie at R = {r}, C = {c}");
                assert_eq!(runs_needed(r, c, 0), x.ceil() as u64, "R = {r}, C = {c}");
            }
        }
    }

    #[test]
    fn binomial_cdf_matches_a_direct_sum() {
        // The beta-function route against Σ_{j<=k} C(n, j) p^j (1-p)^(n-j), summed
        // from term ratios (j <= 60, n <= 5000: no underflow, error ~j ulps):
        // relative 1e-12.
        for &(n, p) in &[
            (10u64, 0.3_f64),
            (299, 0.01),
            (1000, 0.01),
            (5000, 0.002),
            (60, 0.5),
        ] {
            let mut term = (n as f64 * (-p).ln_1p()).exp();
            let mut sum = 0.0;
            for k in 0..=n.min(60) {
                sum += term;
                let got = binomial_cdf(k, n, p).0;
                assert!(
                    ((got - sum) / sum).abs() <= 1e-12,
                    "n={n} p={p} k={k}: {got} vs {sum}"
                );
                term *= (n - k) as f64 / (k + 1) as f64 * p / (1.0 - p);
            }
        }
        assert_eq!(binomial_cdf(5, 5, 0.3), (1.0, 0.0));
    }

    fn close(got: f64, want: &Value, tol: f64, what: &str) {
        let want = want.as_f64().expect("number");
        assert!((got - want).abs() <= tol, "{what}: {got} vs scipy {want}");
    }

    #[test]
    fn intervals_match_scipy() {
        let doc = fixture();
        let cases = doc["intervals"].as_array().expect("intervals");
        assert!(cases.len() >= 60);
        for c in cases {
            let k = c["k"].as_u64().unwrap();
            let n = c["n"].as_u64().unwrap();
            let conf = c["confidence"].as_f64().unwrap();
            let what = format!("k={k} n={n} C={conf}");
            // proportion_ci (all eight fields): 1e-9 absolute, the brief's tolerance. Its
            // exact bounds come from brentq with xtol 2e-12, and the largest difference
            // is 4.9e-13 (k = 99, n = 100, C = 0.9), where mpmath agrees with us to the
            // last digit and beta.ppf too.
            let (lo, hi) = clopper_pearson(k, n, conf);
            let (l1, u1) = (exact_lower_bound(k, n, conf), exact_upper_bound(k, n, conf));
            close(
                lo,
                &c["exact_two_sided"][0],
                1e-9,
                &format!("CP low {what}"),
            );
            close(
                hi,
                &c["exact_two_sided"][1],
                1e-9,
                &format!("CP high {what}"),
            );
            close(l1, &c["exact_lower"], 1e-9, &format!("exact lower {what}"));
            close(u1, &c["exact_upper"], 1e-9, &format!("exact upper {what}"));
            // beta.ppf / beta.isf (Boost's ibeta_inv): 4e-15 absolute. The largest
            // difference is 1.2e-15 (k = 7, n = 10, C = 0.9), and there mpmath puts
            // our value 2.5 ulps from the truth and Boost's 20.
            close(
                lo,
                &c["exact_two_sided_beta"][0],
                4e-15,
                &format!("CP low {what}"),
            );
            close(
                hi,
                &c["exact_two_sided_beta"][1],
                4e-15,
                &format!("CP high {what}"),
            );
            close(
                l1,
                &c["exact_lower_beta"],
                4e-15,
                &format!("exact lower {what}"),
            );
            close(
                u1,
                &c["exact_upper_beta"],
                4e-15,
                &format!("exact upper {what}"),
            );
            // Wilson: the same closed form on both sides, z from scipy's ndtri against
            // our quantile (an ulp apart at most): 1e-9 as asked, observed 4.8e-15.
            let (lo, hi) = wilson_interval(k, n, conf);
            close(
                lo,
                &c["wilson_two_sided"][0],
                1e-9,
                &format!("Wilson low {what}"),
            );
            close(
                hi,
                &c["wilson_two_sided"][1],
                1e-9,
                &format!("Wilson high {what}"),
            );
            let (wl, wu) = (
                wilson_lower_bound(k, n, conf),
                wilson_upper_bound(k, n, conf),
            );
            close(
                wl,
                &c["wilson_lower"],
                1e-9,
                &format!("Wilson lower {what}"),
            );
            close(
                wu,
                &c["wilson_upper"],
                1e-9,
                &format!("Wilson upper {what}"),
            );
        }
    }

    #[test]
    fn sample_sizes_match_scipy() {
        let doc = fixture();
        for c in doc["runs_needed"].as_array().expect("runs_needed") {
            let r = c["reliability"].as_f64().unwrap();
            let conf = c["confidence"].as_f64().unwrap();
            let f = c["failures"].as_u64().unwrap();
            let n = c["n"].as_u64().unwrap();
            assert_eq!(runs_needed(r, conf, f), n, "runs_needed({r}, {conf}, {f})");
            // The cdf itself at n and n - 1, against scipy's binom.cdf (relative 1e-12).
            for (m, key) in [(n, "cdf_at_n"), (n - 1, "cdf_at_n_minus_1")] {
                let want = c[key].as_f64().unwrap();
                let got = binomial_cdf(f, m, 1.0 - r).0;
                assert!(
                    ((got - want) / want).abs() <= 1e-12,
                    "cdf({f}; {m}, {}): {got} vs {want}",
                    1.0 - r
                );
            }
        }
        for c in doc["max_failures"].as_array().expect("max_failures") {
            let n = c["n"].as_u64().unwrap();
            let r = c["reliability"].as_f64().unwrap();
            let conf = c["confidence"].as_f64().unwrap();
            assert_eq!(
                max_failures(n, r, conf),
                c["max_failures"].as_u64(),
                "max_failures({n}, {r}, {conf})"
            );
        }
    }

    #[test]
    fn wilson_at_z95_is_the_engines_published_interval() {
        // The README's and robustness.md's 95/100 row, 88.8-97.8 %: the closed form
        // evaluated by hand (Python floats) gives 0.8882495307680808, 0.9784563208456319;
        // a different operation order may move the last digits, so 1e-14.
        let (a, b) = wilson_interval_z(95, 100, Z95);
        assert!((a - 0.8882495307680808).abs() < 1e-14 && (b - 0.9784563208456319).abs() < 1e-14);
        for n in [1u64, 2, 7, 30, 100, 299, 1000, 12_345, 100_000] {
            for k in [0, 1, n / 3, n / 2, n - 1, n] {
                let (a, b) = wilson_interval_z(k, n, Z95);
                // The confidence form uses z one ulp below Z95: the same to a few ulps
                // of the bound.
                let (e, f) = wilson_interval(k, n, 0.95);
                assert!(
                    (e - a).abs() <= 4e-16 && (f - b).abs() <= 4e-16,
                    "k={k} n={n}"
                );
            }
        }
        assert!(wilson_interval_z(0, 0, Z95).0.is_nan());
        assert!(wilson_interval(0, 0, 0.95).1.is_nan());
        assert!(clopper_pearson(0, 0, 0.95).0.is_nan());
    }

    #[test]
    fn exact_bounds_invert_the_binomial_tails() {
        // The lower bound L solves P(X >= k; n, L) = 1 - C, the upper U solves
        // P(X <= k; n, U) = 1 - C: relative 1e-9 (the bound is a double, and the tail's
        // relative change over an ulp of it is at most n·ulp/(L(1-L)) ~ 1e-10 here).
        for &(k, n) in &[
            (1u64, 10u64),
            (5, 10),
            (299, 299),
            (298, 299),
            (9990, 10000),
            (3, 10000),
        ] {
            for &c in &[0.8, 0.95, 0.999] {
                let l = exact_lower_bound(k, n, c);
                let tail = binomial_cdf(k - 1, n, l).1;
                assert!(
                    ((tail - (1.0 - c)) / (1.0 - c)).abs() <= 1e-9,
                    "k={k} n={n} C={c}: {tail}"
                );
                if k < n {
                    let u = exact_upper_bound(k, n, c);
                    let tail = binomial_cdf(k, n, u).0;
                    assert!(
                        ((tail - (1.0 - c)) / (1.0 - c)).abs() <= 1e-9,
                        "k={k} n={n} C={c}: {tail}"
                    );
                }
            }
        }
        // Closed forms at the edges: k = n gives L = (1-C)^(1/n), k = 0 gives U =
        // 1 - (1-C)^(1/n); relative 1e-14.
        let l = exact_lower_bound(299, 299, 0.95);
        assert!((l - 0.05_f64.powf(1.0 / 299.0)).abs() <= 1e-14);
        let u = exact_upper_bound(0, 299, 0.95);
        assert!((u - (1.0 - 0.05_f64.powf(1.0 / 299.0))).abs() <= 1e-14);
    }

    fn kn() -> impl Strategy<Value = (u64, u64)> {
        (1u64..3000).prop_flat_map(|n| (0..=n, Just(n)))
    }

    fn conf() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(0.8),
            Just(0.9),
            Just(0.95),
            Just(0.99),
            Just(0.999),
            0.5f64..0.9999
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Every bound is non-decreasing in k at fixed n (one more success never
        /// lowers a bound on p), exact and Wilson alike.
        #[test]
        fn bounds_are_monotone_in_k((k, n) in kn(), c in conf()) {
            prop_assume!(k < n);
            let (a, b) = clopper_pearson(k, n, c);
            let (a1, b1) = clopper_pearson(k + 1, n, c);
            prop_assert!(a1 >= a && b1 >= b);
            prop_assert!(exact_lower_bound(k + 1, n, c) >= exact_lower_bound(k, n, c));
            prop_assert!(exact_upper_bound(k + 1, n, c) >= exact_upper_bound(k, n, c));
            let (a, b) = wilson_interval(k, n, c);
            let (a1, b1) = wilson_interval(k + 1, n, c);
            prop_assert!(a1 >= a && b1 >= b);
        }

        /// Monotonicity in n, exactly as it holds for the exact bounds: with the same
        /// number of failures f, one more run (a success) never lowers the lower bound,
        /// L(n+1-f, n+1) >= L(n-f, n), since {S_{n+1} >= s+1} ⊂ {S_n >= s}; with the same
        /// number of successes k, one more run (a failure) never raises either bound.
        #[test]
        fn exact_bounds_are_monotone_in_n((k, n) in kn(), c in conf()) {
            let f = n - k;
            prop_assert!(exact_lower_bound(k + 1, n + 1, c) >= exact_lower_bound(k, n, c));
            prop_assert!(exact_lower_bound(n + 1 - f, n + 1, c) >= exact_lower_bound(n - f, n, c));
            prop_assert!(exact_lower_bound(k, n + 1, c) <= exact_lower_bound(k, n, c));
            prop_assert!(exact_upper_bound(k, n + 1, c) <= exact_upper_bound(k, n, c));
        }

        /// Each interval holds the observed rate, the one-sided bounds are tighter than
        /// the two-sided ones at the same C (tail 1-C against (1-C)/2), and a higher C
        /// widens every bound.
        #[test]
        fn bounds_bracket_the_rate_and_nest((k, n) in kn(), c in conf()) {
            let rate = k as f64 / n as f64;
            let (lo, hi) = clopper_pearson(k, n, c);
            let (l1, u1) = (exact_lower_bound(k, n, c), exact_upper_bound(k, n, c));
            prop_assert!(lo <= rate && rate <= hi);
            prop_assert!(lo <= l1 && l1 <= rate && rate <= u1 && u1 <= hi);
            let (wlo, whi) = wilson_interval(k, n, c);
            let (wl1, wu1) = (wilson_lower_bound(k, n, c), wilson_upper_bound(k, n, c));
            // Wilson's bounds hold p̂ and nest to rounding: at k = 0 (k = n) the lower
            // (upper) bound is a difference (sum) of terms that is 0 (1) in exact
            // arithmetic, so it lands an ulp either side of the clamp.
            prop_assert!(wlo <= rate + 1e-15 && rate <= whi + 1e-15);
            prop_assert!(wlo <= wl1 + 1e-15 && wu1 <= whi + 1e-15);
            let c2 = 1.0 - 0.5 * (1.0 - c); // higher confidence
            prop_assert!(exact_lower_bound(k, n, c2) <= l1);
            prop_assert!(exact_upper_bound(k, n, c2) >= u1);
        }
    }

    /// Wilson interval against R's prop.test(x, n, correct = FALSE)$conf.int.
    #[test]
    fn wilson_interval_values() {
        let (lo, hi) = wilson95(95, 100);
        assert!(
            (lo - 0.8882).abs() < 1e-4 && (hi - 0.9785).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson95(100, 100);
        assert!((lo - 0.9630).abs() < 1e-4 && hi == 1.0);
    }

    /// The fixed-size gate's operating characteristic against scipy and exact rationals
    /// (tests/data/stats/gate_oc_scipy.json): P(pass) and P(fail), each to 1e-12 relative
    /// where it is above 1e-300.
    #[test]
    fn gate_pass_probability_matches_scipy_and_exact_rationals() {
        let v: Value =
            serde_json::from_str(include_str!("../../tests/data/stats/gate_oc_scipy.json"))
                .expect("gate_oc_scipy.json parses");
        let rows = v["gate_oc"].as_array().expect("a list gate_oc");
        assert_eq!(rows.len(), 20);
        for r in rows {
            let u = |k: &str| r[k].as_u64().unwrap();
            let f = |k: &str| r[k].as_f64().unwrap();
            let (pass, fail) =
                gate_pass_probability(u("n"), u("max_failures"), u("points"), f("p_fail"));
            for (got, want, what) in [
                (pass, f("p_pass_exact"), "P(pass)"),
                (fail, f("p_gate_fails_exact"), "P(fail)"),
                (pass, f("p_pass_scipy"), "P(pass) (scipy)"),
            ] {
                let tol = if what.contains("scipy") { 1e-11 } else { 1e-12 };
                assert!(
                    (got - want).abs() <= tol * want.abs().max(1e-300),
                    "{r}: {what} {got} vs {want}"
                );
            }
        }
        // The case: 3 rates x 299 runs, no failure allowed, a design failing 1 run
        // in 1000 fails the gate 59 % of the time.
        let (_, fail) = gate_pass_probability(299, 0, 3, 0.001);
        assert!((fail - 0.5924).abs() < 1e-4, "{fail}");
    }

    /// The same probabilities by simulating the gate (fixed seed): 20 000 campaigns of m
    /// points x n runs, each run failing with probability q; the pass frequency within 4.5
    /// standard errors of the exact value.
    #[test]
    fn gate_pass_probability_matches_a_simulated_gate() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20261224);
        for (n, k, m, q) in [
            (299u64, 0u64, 3u64, 0.001),
            (628, 2, 3, 0.001),
            (100, 3, 8, 0.02),
            (59, 0, 1, 0.01),
        ] {
            let reps = 20_000u64;
            let mut passed = 0u64;
            for _ in 0..reps {
                let ok =
                    (0..m).all(|_| (0..n).filter(|_| rng.random::<f64>() < q).count() as u64 <= k);
                passed += ok as u64;
            }
            let (p, _) = gate_pass_probability(n, k, m, q);
            let freq = passed as f64 / reps as f64;
            let se = (p * (1.0 - p) / reps as f64).sqrt();
            assert!(
                (freq - p).abs() <= 4.5 * se,
                "n {n} k {k} m {m} q {q}: simulated {freq}, exact {p} (se {se})"
            );
        }
    }
}
