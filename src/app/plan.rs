//! `adcs-mc plan`: the runs a grid point needs to demonstrate a pass rate (exact
//! binomial, Clopper-Pearson one-sided lower bound).

use crate::stats::{binomial, percent};
use serde_json::{Value, json};

/// Options `plan` cannot work with (exit code 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{option} {value}: expected a probability strictly between 0 and 1")]
    NotAProbability { option: &'static str, value: f64 },
    #[error(
        "--reliability {reliability} with {failures} failure(s): the runs needed do not fit in 64 bits"
    )]
    TooManyRuns { reliability: f64, failures: u64 },
}

/// A demonstration: `runs` runs with at most `failures` failures show a pass rate of at
/// least `reliability` at `confidence`.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    pub runs: u64,
    pub reliability: f64,
    pub confidence: f64,
    pub failures: u64,
    /// The one-sided lower bound of `runs - failures` passes in `runs`.
    pub lower_bound: f64,
}

/// The fewest runs that demonstrate `reliability` at `confidence` with `failures`
/// failures.
pub fn demonstration(
    reliability: f64,
    confidence: f64,
    failures: u64,
) -> Result<Demonstration, PlanError> {
    for (option, value) in [("--reliability", reliability), ("--confidence", confidence)] {
        if !(value > 0.0 && value < 1.0) {
            return Err(PlanError::NotAProbability { option, value });
        }
    }
    let runs = binomial::runs_needed(reliability, confidence, failures);
    if runs == u64::MAX {
        return Err(PlanError::TooManyRuns {
            reliability,
            failures,
        });
    }
    Ok(Demonstration {
        runs,
        reliability,
        confidence,
        failures,
        lower_bound: binomial::exact_lower_bound(runs - failures, runs, confidence),
    })
}

impl Demonstration {
    /// What `plan` prints on stdout.
    pub fn json(&self) -> Value {
        json!({
            "runs": self.runs,
            "reliability": self.reliability,
            "confidence": self.confidence,
            "failures": self.failures,
            "method": "exact binomial (Clopper-Pearson one-sided lower bound)",
            "lower_bound": self.lower_bound,
        })
    }

    /// The sentence `plan` says on stderr.
    pub fn sentence(&self) -> String {
        let Self {
            runs,
            reliability,
            confidence,
            failures,
            ..
        } = self;
        format!(
            "{runs} runs with at most {failures} failure(s) demonstrate a pass rate of at least {reliability} at {} confidence (one-sided exact binomial bound); {} runs with {failures} failure(s) would not",
            percent(*confidence),
            runs - 1
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_success_run_theorem() {
        // 0.99 at 95 % with no failure: ln(0.05) / ln(0.99) = 298.07 -> 299 runs.
        let d = demonstration(0.99, 0.95, 0).unwrap();
        assert_eq!(d.runs, 299);
        assert!(d.lower_bound >= 0.99, "{d:?}");
        assert_eq!(d.json()["runs"], 299);
        assert!(
            d.sentence().starts_with(
                "299 runs with at most 0 failure(s) demonstrate a pass rate of at least 0.99 at 95 % confidence"
            ),
            "{}",
            d.sentence()
        );
        assert!(
            d.sentence()
                .ends_with("; 298 runs with 0 failure(s) would not")
        );
    }

    #[test]
    fn probabilities_outside_zero_one_are_refused_by_name() {
        for (r, c, option) in [
            (1.0, 0.95, "--reliability"),
            (0.9, 0.0, "--confidence"),
            (f64::NAN, 0.9, "--reliability"),
        ] {
            match demonstration(r, c, 0) {
                Err(PlanError::NotAProbability { option: o, .. }) => assert_eq!(o, option),
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(
            demonstration(1.5, 0.95, 0).unwrap_err().to_string(),
            "--reliability 1.5: expected a probability strictly between 0 and 1"
        );
    }
}
