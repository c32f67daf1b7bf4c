//! Paired comparisons of two designs run on the same dispersed cases (common random
//! numbers): the baseline and the compared design see case i with the same dispersions,
//! so their outcomes are correlated and the difference of pass rates is estimated far
//! more precisely than from two independent campaigns of the same size.
//!
//! Notation: of n paired cases, `both` pass under both designs, `baseline_only` (b) pass
//! under the baseline only, `design_only` (c) under the design only, `neither` (d) under
//! neither. The baseline passes x1 = both + b cases, the design x2 = both + c, and
//! p̂1 = x1/n, p̂2 = x2/n. Every interval is for the difference p_design - p_baseline,
//! estimated by p̂2 - p̂1 = (c - b)/n; a positive difference favours the design.
//!
//! - [`newcombe_paired`]: Newcombe (1998b) method 10, "Improved confidence intervals
//!   for the difference between binomial proportions based on paired data", Stat. Med.
//!   17:2635-2650. With (l_i, u_i) the two-sided Wilson limits of p̂_i at C
//!   ([`binomial::wilson_interval`]) and φ̂ the correlation of the two outcomes,
//!   ```text
//!   L = d̂ - sqrt((p̂2 - l2)² - 2 φ̂ (p̂2 - l2)(u1 - p̂1) + (u1 - p̂1)²)
//!   U = d̂ + sqrt((u2 - p̂2)² - 2 φ̂ (u2 - p̂2)(p̂1 - l1) + (p̂1 - l1)²)
//!   φ̂ = C' / sqrt(x1 (n - x1) x2 (n - x2)),   A = both·neither - b·c,
//!   C' = A - n/2 if A > n/2,  0 if 0 <= A <= n/2,  A if A < 0,
//!   ```
//!   and φ̂ = 0 when the product of the margins is 0 (Newcombe's specification; the
//!   n/2 is his continuity correction of φ̂ and shrinks only positive association).
//! - [`newcombe_unpaired`]: the same difference from two independent samples, Newcombe
//!   (1998a) method 10, "Interval estimation for the difference between independent
//!   proportions: comparison of eleven methods", Stat. Med. 17:873-890: the formulas
//!   above with φ̂ = 0 and each p̂_i on its own n_i ("square-and-add" of Wilson limits).
//!   Both lie in [-1, 1] exactly (L >= l2 - u1 >= -1 since |φ̂| <= 1) and hold d̂; the
//!   results are clamped to [-1, 1] against rounding.
//! - [`mcnemar_exact`]: McNemar's test of p_design = p_baseline conditional on the b + c
//!   discordant pairs, under which b ~ Binomial(b + c, 1/2): two-sided
//!   p = min(1, 2 P[Bin(b + c, 1/2) <= min(b, c)]) (the doubled one-sided exact
//!   binomial p-value, as statsmodels' `mcnemar(exact=True)`), 1 when b + c = 0.
//! - [`median_with_interval`]: the median of paired differences of a continuous metric
//!   (e.g. settling time, design minus baseline, case by case) with the distribution-free
//!   interval [x_(k), x_(n+1-k)] from the sign test: for any continuous distribution,
//!   P(x_(k) <= m <= x_(n+1-k)) = 1 - 2 P[Bin(n, 1/2) <= k - 1] (the order-statistic
//!   interval of a quantile, e.g. Conover, "Practical nonparametric statistics", 3rd
//!   ed. 1999, the quantile test), and k is the largest with that coverage >= C.
//!
//! Checks: tests/data/stats/paired_statsmodels.json (scripts/fixtures/
//! paired_statsmodels.py: statsmodels and scipy, and the paired interval recomputed
//! from Newcombe's formulas there, since no reachable package implements it), and
//! coverage by simulation with a fixed seed in the tests below.

use crate::stats::binomial::{binomial_cdf, wilson_interval};

/// Outcomes of n paired cases: baseline design and compared design on the same case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pairs {
    pub both: u64,
    pub baseline_only: u64,
    pub design_only: u64,
    pub neither: u64,
}

impl Pairs {
    /// Count the four cells from case-by-case pass flags (`baseline[i]`, `design[i]` for
    /// case i). Panics if the slices differ in length.
    pub fn from_outcomes(baseline: &[bool], design: &[bool]) -> Pairs {
        assert_eq!(
            baseline.len(),
            design.len(),
            "paired outcomes: {} baseline cases against {} design cases",
            baseline.len(),
            design.len()
        );
        let mut p = Pairs::default();
        for (&a, &b) in baseline.iter().zip(design) {
            match (a, b) {
                (true, true) => p.both += 1,
                (true, false) => p.baseline_only += 1,
                (false, true) => p.design_only += 1,
                (false, false) => p.neither += 1,
            }
        }
        p
    }

    /// The number of paired cases.
    pub fn n(&self) -> u64 {
        self.both + self.baseline_only + self.design_only + self.neither
    }

    /// p_design - p_baseline = (design_only - baseline_only) / n  (NaN when n = 0)
    pub fn difference(&self) -> f64 {
        (self.design_only as f64 - self.baseline_only as f64) / self.n() as f64
    }

    /// Newcombe's φ̂ with its continuity correction (module doc); 0 when a margin is 0.
    fn phi(&self) -> f64 {
        let n = self.n();
        let x1 = self.both + self.baseline_only;
        let x2 = self.both + self.design_only;
        if x1 == 0 || x1 == n || x2 == 0 || x2 == n {
            return 0.0;
        }
        // A in exact integer arithmetic; 2A against n avoids the half.
        let a = self.both as i128 * self.neither as i128
            - self.baseline_only as i128 * self.design_only as i128;
        let (a2, n_i) = (2 * a, n as i128);
        let c = if a2 > n_i {
            (a2 - n_i) as f64 / 2.0
        } else if a >= 0 {
            0.0
        } else {
            a as f64
        };
        // sqrt of each pair of margins separately: their product may exceed f64's exact
        // integers (and u128 for n > 2^32).
        let s = (x1 as f64 * (n - x1) as f64).sqrt() * (x2 as f64 * (n - x2) as f64).sqrt();
        (c / s).clamp(-1.0, 1.0)
    }
}

fn valid_confidence(confidence: f64) -> bool {
    debug_assert!(
        confidence > 0.0 && confidence < 1.0,
        "paired: confidence = {confidence}, expected 0 < C < 1"
    );
    confidence > 0.0 && confidence < 1.0
}

/// Square-and-add of Wilson limits for d = p2 - p1 with correlation φ (module doc).
fn square_and_add(
    p1: f64,
    (l1, u1): (f64, f64),
    p2: f64,
    (l2, u2): (f64, f64),
    phi: f64,
) -> (f64, f64) {
    let d = p2 - p1;
    let (dl2, du1) = (p2 - l2, u1 - p1);
    let (du2, dl1) = (u2 - p2, p1 - l1);
    let lo = d
        - (dl2 * dl2 - 2.0 * phi * dl2 * du1 + du1 * du1)
            .max(0.0)
            .sqrt();
    let hi = d
        + (du2 * du2 - 2.0 * phi * du2 * dl1 + dl1 * dl1)
            .max(0.0)
            .sqrt();
    (lo.clamp(-1.0, d), hi.clamp(d, 1.0))
}

/// Two-sided interval at `confidence` for p_design - p_baseline from paired data:
/// Newcombe (1998b) method 10, "Improved confidence intervals for the difference between
/// binomial proportions based on paired data", Stat. Med. 17:2635-2650: Wilson score limits
/// of each marginal proportion combined with the phi correlation correction (phi set to 0
/// when the product of margins is 0, as Newcombe specifies). None when n = 0.
///
/// Equations in the module doc; φ̂ carries Newcombe's n/2 continuity correction. Also
/// None when `confidence` is not in (0, 1) (debug-asserted).
pub fn newcombe_paired(p: &Pairs, confidence: f64) -> Option<(f64, f64)> {
    let n = p.n();
    if n == 0 || !valid_confidence(confidence) {
        return None;
    }
    let x1 = p.both + p.baseline_only;
    let x2 = p.both + p.design_only;
    let nf = n as f64;
    Some(square_and_add(
        x1 as f64 / nf,
        wilson_interval(x1, n, confidence),
        x2 as f64 / nf,
        wilson_interval(x2, n, confidence),
        p.phi(),
    ))
}

/// The same difference as if the two samples were independent (x1 of n1 for the baseline,
/// x2 of n2 for the design): Newcombe (1998a) method 10 (hybrid score, "square-and-add" of
/// Wilson limits), Stat. Med. 17:873-890. None when n1 or n2 = 0.
///
/// L = d̂ - sqrt((p̂2 - l2)² + (u1 - p̂1)²), U = d̂ + sqrt((u2 - p̂2)² + (p̂1 - l1)²),
/// d̂ = x2/n2 - x1/n1. Also None when `confidence` is not in (0, 1) (debug-asserted);
/// x1 <= n1 and x2 <= n2 are debug-asserted by the Wilson interval.
pub fn newcombe_unpaired(
    x1: u64,
    n1: u64,
    x2: u64,
    n2: u64,
    confidence: f64,
) -> Option<(f64, f64)> {
    if n1 == 0 || n2 == 0 || !valid_confidence(confidence) {
        return None;
    }
    Some(square_and_add(
        x1 as f64 / n1 as f64,
        wilson_interval(x1, n1, confidence),
        x2 as f64 / n2 as f64,
        wilson_interval(x2, n2, confidence),
        0.0,
    ))
}

/// McNemar's exact test on the discordant pairs b = baseline_only, c = design_only:
/// two-sided p = min(1, 2 P[Bin(b + c, 1/2) <= min(b, c)]); 1 when b + c = 0.
///
/// The cdf is `binomial::binomial_cdf` (relative ~1e-14 in the lower tail), so small
/// p-values keep their relative accuracy (b = 0, c = 200: 2^-199).
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let m = b + c;
    if m == 0 {
        return 1.0;
    }
    (2.0 * binomial_cdf(b.min(c), m, 0.5).0).min(1.0)
}

/// The median of paired differences and its distribution-free interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MedianEstimate {
    /// The sample median (the mean of the two middle values for even n).
    pub median: f64,
    /// [x_(k), x_(n+1-k)] with coverage 1 - 2 P[Bin(n, 1/2) <= k-1] >= C; None when
    /// even [min, max] (k = 1, coverage 1 - 2^(1-n)) falls short of C.
    pub interval: Option<(f64, f64)>,
    /// The number of differences used.
    pub n: usize,
}

/// Median of paired differences with its distribution-free two-sided interval at
/// `confidence` (order statistics from the sign test / binomial(n, 1/2), the interval with
/// coverage >= confidence; None for the interval when n is too small to reach it). NaNs
/// are excluded by the caller (below). Returns None for an empty slice.
///
/// `diffs` must hold no NaN (debug-asserted): a case whose metric is undefined under
/// either design is the caller's to drop or to count, and that choice changes the
/// estimand. The interval is [x_(k), x_(n+1-k)] with k the largest integer such that
/// P[Bin(n, 1/2) <= k - 1] <= (1 - C)/2 (module doc); its coverage is exact for a
/// continuous distribution and at least that with ties. With C not in (0, 1) the
/// interval is None (debug-asserted). At 95 % the interval exists from n = 6 on.
pub fn median_with_interval(diffs: &[f64], confidence: f64) -> Option<MedianEstimate> {
    if diffs.is_empty() {
        return None;
    }
    debug_assert!(
        diffs.iter().all(|x| !x.is_nan()),
        "median_with_interval: NaN among the differences"
    );
    let mut x = diffs.to_vec();
    x.sort_by(f64::total_cmp);
    let n = x.len();
    let median = if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    };
    let interval = if valid_confidence(confidence) {
        order_statistic_index(n as u64, 0.5 * (1.0 - confidence))
            .map(|k| (x[k as usize - 1], x[n - k as usize]))
    } else {
        None
    };
    Some(MedianEstimate {
        median,
        interval,
        n,
    })
}

/// The largest k >= 1 with P[Bin(n, 1/2) <= k - 1] <= alpha, None if even k = 1 fails.
/// The cdf increases in k, so bisect on j = k - 1 in [0, n).
fn order_statistic_index(n: u64, alpha: f64) -> Option<u64> {
    let fits = |j: u64| binomial_cdf(j, n, 0.5).0 <= alpha;
    if !fits(0) {
        return None;
    }
    // fits(lo); !fits(hi) (j = n - 1 gives 1 - 2^-n > alpha for alpha < 1/2).
    let (mut lo, mut hi) = (0, n.saturating_sub(1).max(1));
    if fits(hi) {
        return Some(hi + 1);
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde_json::Value;

    const FIXTURE: &str = include_str!("../../tests/data/stats/paired_statsmodels.json");

    fn fixture() -> Value {
        serde_json::from_str(FIXTURE).expect("paired_statsmodels.json parses")
    }

    fn pair_of(v: &Value) -> (f64, f64) {
        (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
    }

    fn table(c: &Value) -> Pairs {
        Pairs {
            both: c["both"].as_u64().unwrap(),
            baseline_only: c["baseline_only"].as_u64().unwrap(),
            design_only: c["design_only"].as_u64().unwrap(),
            neither: c["neither"].as_u64().unwrap(),
        }
    }

    /// Tolerance for the closed forms against the fixture: both sides evaluate the same
    /// square-and-add of Wilson limits in doubles, z from scipy's ndtri against our
    /// quantile (an ulp apart), so the bounds (in [-1, 1]) agree to a few ulps of 1;
    /// absolute, since a bound near 0 makes a relative error meaningless. Observed
    /// largest difference: see `paired_and_unpaired_match_statsmodels`.
    const CLOSED_FORM_ABS: f64 = 1e-13;

    #[test]
    fn paired_and_unpaired_match_statsmodels() {
        let doc = fixture();
        let cases = doc["paired"].as_array().expect("paired");
        assert!(cases.len() >= 100);
        let mut worst: f64 = 0.0;
        let mut phi_zero = 0;
        for c in cases {
            let p = table(c);
            let conf = c["confidence"].as_f64().unwrap();
            let what = format!("{p:?} C={conf}");
            let (lo, hi) = newcombe_paired(&p, conf).expect("n > 0");
            let (wl, wh) = pair_of(&c["paired"]);
            worst = worst.max((lo - wl).abs()).max((hi - wh).abs());
            assert!(
                (lo - wl).abs() <= CLOSED_FORM_ABS && (hi - wh).abs() <= CLOSED_FORM_ABS,
                "{what}: ({lo}, {hi}) vs ({wl}, {wh})"
            );
            // φ̂ itself: a ratio of exact integers, relative 1e-15.
            let phi = c["phi"].as_f64().unwrap();
            assert!(
                (p.phi() - phi).abs() <= 1e-15 * phi.abs(),
                "{what}: phi {} vs {phi}",
                p.phi()
            );
            assert_eq!(p.difference(), c["difference"].as_f64().unwrap(), "{what}");
            assert!(-1.0 <= lo && lo <= p.difference() && p.difference() <= hi && hi <= 1.0);
            // Where φ̂ = 0 the paired interval is the unpaired one of the same margins,
            // which statsmodels computes by its own code (not the script's formulas).
            let x1 = p.both + p.baseline_only;
            let x2 = p.both + p.design_only;
            let (ul, uh) = newcombe_unpaired(x1, p.n(), x2, p.n(), conf).unwrap();
            let (sl, sh) = pair_of(&c["paired_as_unpaired"]);
            assert!(
                (ul - sl).abs() <= CLOSED_FORM_ABS && (uh - sh).abs() <= CLOSED_FORM_ABS,
                "{what}"
            );
            if phi == 0.0 {
                phi_zero += 1;
                assert!(
                    (lo - sl).abs() <= CLOSED_FORM_ABS && (hi - sh).abs() <= CLOSED_FORM_ABS,
                    "{what}"
                );
            }
        }
        assert!(
            phi_zero >= 20,
            "the fixture exercises phi = 0 ({phi_zero} cases)"
        );
        for c in doc["unpaired"].as_array().expect("unpaired") {
            let g = |k: &str| c[k].as_u64().unwrap();
            let conf = c["confidence"].as_f64().unwrap();
            let (lo, hi) = newcombe_unpaired(g("x1"), g("n1"), g("x2"), g("n2"), conf).unwrap();
            let (wl, wh) = pair_of(&c["interval"]);
            worst = worst.max((lo - wl).abs()).max((hi - wh).abs());
            assert!(
                (lo - wl).abs() <= CLOSED_FORM_ABS && (hi - wh).abs() <= CLOSED_FORM_ABS,
                "{c}: ({lo}, {hi})"
            );
            let d = g("x2") as f64 / g("n2") as f64 - g("x1") as f64 / g("n1") as f64;
            assert!(-1.0 <= lo && lo <= d && d <= hi && hi <= 1.0);
        }
        eprintln!("paired/unpaired: largest difference from the fixture {worst:e}");
    }

    #[test]
    fn mcnemar_matches_statsmodels_and_exact_rationals() {
        // Against the exact rational value: relative 1e-13 (binomial_cdf is good to
        // ~1e-14 relative in the lower tail, which is the one used; it is the smaller
        // tail unless b = c, where the doubled value is capped at 1 anyway).
        for c in fixture()["mcnemar"].as_array().expect("mcnemar") {
            let (b, cc) = (c["b"].as_u64().unwrap(), c["c"].as_u64().unwrap());
            let got = mcnemar_exact(b, cc);
            for key in ["exact", "statsmodels"] {
                let want = c[key].as_f64().unwrap();
                assert!(
                    ((got - want) / want).abs() <= 1e-13,
                    "b={b} c={cc}: {got} vs {key} {want}"
                );
            }
        }
        // Closed forms: b + c = 0 gives 1; one cell 0 gives 2^(1-m); b = c gives 1.
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(1, 0), 1.0);
        assert_eq!(mcnemar_exact(7, 7), 1.0);
        assert!((mcnemar_exact(0, 10) - 2f64.powi(-9)).abs() <= 1e-14 * 2f64.powi(-9));
        assert_eq!(mcnemar_exact(3, 12), mcnemar_exact(12, 3));
    }

    #[test]
    fn median_intervals_match_scipy() {
        let doc = fixture();
        let samples = doc["median"].as_array().expect("median");
        assert!(samples.len() >= 8);
        for s in samples {
            let name = s["name"].as_str().unwrap();
            let x: Vec<f64> = s["diffs"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for iv in s["intervals"].as_array().unwrap() {
                let conf = iv["confidence"].as_f64().unwrap();
                let m = median_with_interval(&x, conf).unwrap();
                assert_eq!(m.n, x.len());
                // The middle value, or half the sum of the two: the same operations as
                // numpy, so exact.
                assert_eq!(m.median, s["median"].as_f64().unwrap(), "{name}");
                // Order statistics are sample values: exact. The index too.
                let k = iv["k"].as_u64().unwrap();
                assert_eq!(
                    order_statistic_index(x.len() as u64, 0.5 * (1.0 - conf)).unwrap_or(0),
                    k,
                    "{name} C={conf}"
                );
                match (&iv["interval"], m.interval) {
                    (Value::Null, None) => {}
                    (w, Some((lo, hi))) if !w.is_null() => {
                        assert_eq!((lo, hi), pair_of(w), "{name} C={conf}");
                        assert!(lo <= m.median && m.median <= hi);
                        // The coverage 1 - 2 F(k - 1) at least C, and scipy's value of it
                        // to 1e-13 (binomial_cdf ~1e-14 relative).
                        let cov = 1.0 - 2.0 * binomial_cdf(k - 1, x.len() as u64, 0.5).0;
                        assert!(cov >= conf);
                        assert!((cov - iv["coverage"].as_f64().unwrap()).abs() <= 1e-13);
                    }
                    (w, got) => panic!("{name} C={conf}: {got:?} vs scipy {w}"),
                }
            }
        }
    }

    #[test]
    fn pairs_from_outcomes_and_difference() {
        let base = [true, true, false, false, true, false, true];
        let des = [true, false, true, false, true, true, true];
        let p = Pairs::from_outcomes(&base, &des);
        assert_eq!(
            p,
            Pairs {
                both: 3,
                baseline_only: 1,
                design_only: 2,
                neither: 1
            }
        );
        assert_eq!(p.n(), 7);
        assert_eq!(p.difference(), 1.0 / 7.0);
        assert!(Pairs::default().difference().is_nan());
        assert_eq!(Pairs::from_outcomes(&[], &[]), Pairs::default());
        assert_eq!(newcombe_paired(&Pairs::default(), 0.95), None);
        assert_eq!(newcombe_unpaired(0, 0, 3, 5, 0.95), None);
        assert_eq!(newcombe_unpaired(3, 5, 0, 0, 0.95), None);
        assert_eq!(median_with_interval(&[], 0.95), None);
    }

    #[test]
    #[should_panic(expected = "paired outcomes")]
    fn pairs_from_outcomes_of_different_lengths_panics() {
        Pairs::from_outcomes(&[true, false], &[true]);
    }

    fn check_interval(p: &Pairs, conf: f64) -> (f64, f64) {
        let (lo, hi) = newcombe_paired(p, conf).unwrap();
        let d = p.difference();
        assert!(
            -1.0 <= lo && lo <= d && d <= hi && hi <= 1.0,
            "{p:?} C={conf}: ({lo}, {hi})"
        );
        assert!(hi > lo, "{p:?}: a non-degenerate interval");
        (lo, hi)
    }

    #[test]
    fn edge_cases() {
        let t = |both, b, c, neither| Pairs {
            both,
            baseline_only: b,
            design_only: c,
            neither,
        };
        for conf in [0.9, 0.95, 0.99, 0.999999, 1.0 - 1e-12] {
            // n = 1, each cell.
            for p in [t(1, 0, 0, 0), t(0, 1, 0, 0), t(0, 0, 1, 0), t(0, 0, 0, 1)] {
                check_interval(&p, conf);
            }
            // All pass / all fail: margins 0, φ̂ = 0, the interval is symmetric about 0,
            // ±(1 - Wilson lower bound of n/n) = ±(Wilson upper bound of 0/n).
            for n in [1u64, 10, 299] {
                let w = wilson_interval(0, n, conf).1;
                for p in [t(n, 0, 0, 0), t(0, 0, 0, n)] {
                    assert_eq!(p.phi(), 0.0);
                    let (lo, hi) = check_interval(&p, conf);
                    assert!(
                        (hi - w).abs() <= 1e-15 && (lo + w).abs() <= 1e-15,
                        "{p:?} C={conf}"
                    );
                }
            }
            // All concordant, both designs mixed: φ̂ = (A - n/2)/A, close to 1, so the
            // interval is much narrower than the unpaired one, and symmetric about 0.
            let p = t(30, 0, 0, 70);
            assert!((p.phi() - (2100.0 - 50.0) / 2100.0).abs() <= 1e-15);
            let (lo, hi) = check_interval(&p, conf);
            let (ul, uh) = newcombe_unpaired(30, 100, 30, 100, conf).unwrap();
            assert!(
                hi - lo < 0.5 * (uh - ul),
                "C={conf}: {lo} {hi} vs {ul} {uh}"
            );
            assert!((lo + hi).abs() <= 1e-15);
            // One discordant cell 0: the sign of the difference, mirrored exactly when
            // the designs swap.
            let (a, b) = check_interval(&t(40, 0, 7, 53), conf);
            let (c, d) = check_interval(&t(40, 7, 0, 53), conf);
            assert!((a + d).abs() <= 1e-15 && (b + c).abs() <= 1e-15, "C={conf}");
            // One design always passes, the other never: d̂ = ±1, the bound at d̂ clamped
            // to ±1 and the other 1 - sqrt(2) w, w the Wilson upper bound of 0/10
            // (φ̂ = 0, both margins at the edge).
            let w = wilson_interval(0, 10, conf).1;
            let (lo, hi) = check_interval(&t(0, 0, 10, 0), conf);
            assert!(
                hi == 1.0 && (lo - (1.0 - 2f64.sqrt() * w)).abs() <= 1e-15,
                "C={conf}: {lo}"
            );
            let (lo, hi) = check_interval(&t(0, 10, 0, 0), conf);
            assert!(
                lo == -1.0 && (hi + (1.0 - 2f64.sqrt() * w)).abs() <= 1e-15,
                "C={conf}: {hi}"
            );
        }
        // A higher confidence widens the interval.
        let p = t(59, 6, 16, 80);
        let (a, b) = newcombe_paired(&p, 0.9).unwrap();
        let (c, d) = newcombe_paired(&p, 0.99).unwrap();
        assert!(c < a && b < d);
        // The median: n = 1 and n = 5 at 95 % have no interval (1 - 2^(1-n) < C);
        // n = 6 has [min, max] with coverage 1 - 2/64 = 0.96875.
        let m = median_with_interval(&[2.5], 0.95).unwrap();
        assert_eq!((m.median, m.interval, m.n), (2.5, None, 1));
        assert_eq!(
            median_with_interval(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.95)
                .unwrap()
                .interval,
            None
        );
        let m = median_with_interval(&[6.0, -1.0, 3.0, 2.0, 5.0, 4.0], 0.95).unwrap();
        assert_eq!((m.median, m.interval), (3.5, Some((-1.0, 6.0))));
        // Ties and infinities sort without NaN trouble.
        let m = median_with_interval(&[0.0; 40], 0.99).unwrap();
        assert_eq!((m.median, m.interval), (0.0, Some((0.0, 0.0))));
        let m =
            median_with_interval(&[f64::NEG_INFINITY, 1.0, 2.0, f64::INFINITY, 3.0], 0.5).unwrap();
        assert_eq!(m.median, 2.0);
    }

    /// Draw one table of n cases from the joint probabilities (both, b, c, neither).
    fn draw(rng: &mut ChaCha8Rng, probs: [f64; 4], n: usize) -> Pairs {
        let mut p = Pairs::default();
        for _ in 0..n {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            if u < probs[0] {
                p.both += 1;
            } else if u < probs[0] + probs[1] {
                p.baseline_only += 1;
            } else if u < probs[0] + probs[1] + probs[2] {
                p.design_only += 1;
            } else {
                p.neither += 1;
            }
        }
        p
    }

    #[test]
    fn paired_coverage_by_simulation_and_gain_over_unpaired() {
        // Latent correlated pairs: each case's outcome pair drawn from a known 2x2 joint
        // distribution, so the true difference is c - b. R = 3000 replications per
        // scenario, standard error s = sqrt(K(1-K)/R) of the observed coverage around the
        // interval's true coverage K, and three checks per scenario and C:
        // - K itself, by enumerating every table with its multinomial probability
        //   (`exact_coverage`, no sampling error), is within 0.015 of nominal: the
        //   method's own approximation error, largest here 0.0103 at 90 % (a wrong φ̂
        //   moves K by more: with φ̂ = 0 it is 0.9923 at 95 % in the first).
        //   (0.5, .1, .15, .25), n = 50: K = 0.9071, 0.9499, 0.9907;
        //   (0.7, .05, .15, .1), n = 80: K = 0.9103, 0.9578, 0.9924.
        // - the simulated coverage is within 3 s of K (the simulation and the
        //   enumeration agree);
        // - in the first scenario, where K is within 0.0008 of nominal, the simulated
        //   coverage is within nominal ± 3 sqrt(C(1-C)/R) (0.0164 at 90 %, 0.0119 at
        //   95 %, 0.0054 at 99 %). In the second K sits 0.0078 above nominal at 95 %
        //   (two thirds of that band) and this seed observes 0.9633, outside it: the
        //   band there is K's.
        const R: usize = 3000;
        let scenarios: [([f64; 4], u64, bool); 2] = [
            ([0.5, 0.1, 0.15, 0.25], 50, true),
            ([0.7, 0.05, 0.15, 0.1], 80, false),
        ];
        let confs = [0.9, 0.95, 0.99];
        let mut rng = ChaCha8Rng::seed_from_u64(20_261_218);
        for (probs, n, near_nominal) in scenarios {
            let truth = probs[2] - probs[1];
            let mut hits = [0usize; 3];
            let (mut w_paired, mut w_unpaired) = (0.0, 0.0);
            for _ in 0..R {
                let p = draw(&mut rng, probs, n as usize);
                for (i, &conf) in confs.iter().enumerate() {
                    let (lo, hi) = newcombe_paired(&p, conf).unwrap();
                    hits[i] += usize::from(lo <= truth && truth <= hi);
                    if conf == 0.95 {
                        let x1 = p.both + p.baseline_only;
                        let x2 = p.both + p.design_only;
                        let (ul, uh) = newcombe_unpaired(x1, p.n(), x2, p.n(), conf).unwrap();
                        w_paired += hi - lo;
                        w_unpaired += uh - ul;
                    }
                }
            }
            for (i, &conf) in confs.iter().enumerate() {
                let cov = hits[i] as f64 / R as f64;
                let k = exact_coverage(probs, n, conf);
                let s = (k * (1.0 - k) / R as f64).sqrt();
                let s_nominal = (conf * (1.0 - conf) / R as f64).sqrt();
                eprintln!(
                    "paired coverage {probs:?} n={n} C={conf}: simulated {cov:.4}, exact {k:.4} \
                     (3 s = {:.4}, nominal band ±{:.4})",
                    3.0 * s,
                    3.0 * s_nominal
                );
                assert!(
                    (k - conf).abs() <= 0.015,
                    "{probs:?} n={n} C={conf}: exact {k}"
                );
                assert!(
                    (cov - k).abs() <= 3.0 * s,
                    "{probs:?} n={n} C={conf}: simulated {cov} against exact {k}"
                );
                if near_nominal {
                    assert!(
                        (cov - conf).abs() <= 3.0 * s_nominal,
                        "{probs:?} n={n} C={conf}: coverage {cov}"
                    );
                }
            }
            // Positive correlation (P(both) > p1 p2 in both scenarios): the paired
            // interval is narrower on average. Its width scales as the standard error,
            // sqrt(b + c - (c - b)²) against sqrt(p1 q1 + p2 q2): ratios 0.73 and 0.78
            // here (mean widths measured: 0.756 and 0.812), so 0.9 leaves room for the Wilson limits' own shape and still fails
            // if φ̂ were ignored (ratio 1).
            let ratio = w_paired / w_unpaired;
            eprintln!("mean width paired/unpaired {probs:?} n={n}: {ratio:.3}");
            assert!(ratio < 0.9, "{probs:?}: width ratio {ratio}");
        }
    }

    /// The exact coverage of the paired interval for the true joint probabilities:
    /// Σ over every table of n cases of its multinomial probability × [truth in interval].
    fn exact_coverage(probs: [f64; 4], n: u64, conf: f64) -> f64 {
        let ln_fact: Vec<f64> = (0..=n)
            .scan(0.0, |s, i| {
                if i > 0 {
                    *s += (i as f64).ln();
                }
                Some(*s)
            })
            .collect();
        let lp = probs.map(f64::ln);
        let truth = probs[2] - probs[1];
        let mut total = 0.0;
        let mut covered = 0.0;
        for a in 0..=n {
            for b in 0..=n - a {
                for c in 0..=n - a - b {
                    let d = n - a - b - c;
                    let cells = [a, b, c, d];
                    let mut l = ln_fact[n as usize];
                    for (k, &x) in cells.iter().enumerate() {
                        l += x as f64 * lp[k] - ln_fact[x as usize];
                    }
                    let w = l.exp();
                    total += w;
                    let p = Pairs {
                        both: a,
                        baseline_only: b,
                        design_only: c,
                        neither: d,
                    };
                    let (lo, hi) = newcombe_paired(&p, conf).unwrap();
                    if lo <= truth && truth <= hi {
                        covered += w;
                    }
                }
            }
        }
        assert!((total - 1.0).abs() < 1e-9, "probabilities sum to {total}");
        covered
    }

    #[test]
    fn exact_coverage_is_near_nominal() {
        // Enumeration, no sampling error: the coverages quoted in the simulation test
        // (computed independently by a numpy enumeration of the same formulas while
        // writing this test; 5e-5 is their rounding), and, with small discordant
        // probabilities as between two good ADCS designs, conservative (0.9775 for
        // P(b) = 0.02, P(c) = 0.06, n = 60): the interval does not under-cover there.
        let c1 = exact_coverage([0.5, 0.1, 0.15, 0.25], 50, 0.95);
        assert!((c1 - 0.9499).abs() < 5e-5, "{c1}");
        let c2 = exact_coverage([0.7, 0.05, 0.15, 0.1], 80, 0.95);
        assert!((c2 - 0.9578).abs() < 5e-5, "{c2}");
        let c3 = exact_coverage([0.85, 0.02, 0.06, 0.07], 60, 0.95);
        eprintln!("exact coverage at 95 %: {c1:.4} {c2:.4} {c3:.4}");
        assert!(c3 >= 0.95, "{c3}");
    }

    #[test]
    fn median_interval_coverage_by_simulation() {
        // n = 20 differences from a continuous distribution with median 0.3 (uniform on
        // [-0.2, 0.8]); at 95 % k = 6 and the exact coverage is 1 - 2 F(5; 20, 1/2) =
        // 0.95861. 4000 samples: within 3 standard errors (0.0094) of it.
        const R: usize = 4000;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut hits = 0;
        for _ in 0..R {
            let x: Vec<f64> = (0..20)
                .map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.2)
                .collect();
            let (lo, hi) = median_with_interval(&x, 0.95).unwrap().interval.unwrap();
            hits += usize::from(lo <= 0.3 && 0.3 <= hi);
        }
        let exact = 1.0 - 2.0 * binomial_cdf(5, 20, 0.5).0;
        assert!((exact - 0.958_610_534_667_968_8).abs() < 1e-12);
        let cov = hits as f64 / R as f64;
        let se = (exact * (1.0 - exact) / R as f64).sqrt();
        eprintln!("median interval coverage: {cov:.4} vs exact {exact:.5}");
        assert!((cov - exact).abs() <= 3.0 * se, "{cov}");
    }
}
