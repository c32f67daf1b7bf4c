//! Synthetic outcomes from a known curve, to check the search against the truth.
//!
//! Run `i` passes when `U_i < P(pass | x_i)`, `U_i` the first uniform of its own ChaCha8
//! stream (the campaign seed, domain `synthetc`, stream `i`), so a synthetic search is
//! as deterministic as a real one. Only library code reaches this module (the tests
//! that measure the coverage of the search's bound): no campaign file or flag selects it.

use super::design::{Lattice, Settings};
use super::{Trace, drive};
use crate::campaign::dispersion::uniform_open01;
use crate::campaign::streams;

/// Domain of the synthetic pass/fail draws (stream = run index).
pub const DOMAIN_SYNTHETIC: &[u8; 8] = b"synthetc";

/// P(pass | x) = 1 / (1 + exp((x - x50) / scale)): a logistic curve falling with x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Logistic {
    pub x50: f64,
    pub scale: f64,
}

impl Logistic {
    pub fn pass_probability(&self, x: f64) -> f64 {
        1.0 / (1.0 + ((x - self.x50) / self.scale).exp())
    }

    /// x_R: P(pass | x_R) = R, i.e. x50 + scale ln((1 - R) / R).
    pub fn critical(&self, r: f64) -> f64 {
        self.x50 + self.scale * ((1.0 - r) / r).ln()
    }
}

/// Whether run `run` at `x` passes under `truth` with campaign seed `seed`.
pub fn outcome(truth: &Logistic, seed: u64, run: u64, x: f64) -> bool {
    let mut rng = streams::stream(seed, DOMAIN_SYNTHETIC, run);
    uniform_open01(&mut rng) < truth.pass_probability(x)
}

/// A whole search on synthetic outcomes.
pub fn search(truth: &Logistic, s: &Settings, lattice: &Lattice, seed: u64) -> Trace {
    let result: Result<Trace, std::convert::Infallible> = drive(
        s,
        lattice,
        |b| {
            Ok(b.levels
                .iter()
                .enumerate()
                .map(|(j, k)| outcome(truth, seed, b.first_run + j as u64, lattice.level(*k)))
                .collect())
        },
        |_| Ok(()),
    );
    match result {
        Ok(t) => t,
    }
}

#[cfg(test)]
mod tests {
    use super::super::design::Status;
    use super::*;

    /// Coverage of the search's one-sided 95 % lower bound of x_R on a known logistic
    /// curve (x_50 = 30, scale 1.5 deg/s, so x_0.9 = 26.70 and x_0.99 = 23.11; range
    /// 5-45, tolerance 0.5), over seeded replications (seeds 1000 + k). Measured:
    /// 377 of 400 (94.3 %) for R = 0.9 with 535 runs on average, and 191 of 200
    /// (95.5 %) for R = 0.99 with 1920 (over 1000 replications: 93.7 % and 94.9 %,
    /// src/campaign/search/design.rs). The band
    /// asked of the search is 93-97 %: a correct 95 % bound falls outside it with
    /// probability about 4 % over 400 replications and 13 % over 200 (binomial), so
    /// the band is a real check of calibration, not a formality.
    fn coverage(r: f64, reps: u64) -> (u64, u64) {
        let truth = Logistic {
            x50: 30.0,
            scale: 1.5,
        };
        let lattice = Lattice::new(5.0, 45.0, 0.5);
        let s = Settings {
            reliability: r,
            confidence: 0.95,
            tolerance: 0.5,
            budget: 20_000,
            batch: 16,
            link: None,
            reference_grid: Vec::new(),
        };
        let x = truth.critical(r);
        let (mut covered, mut runs) = (0, 0);
        for rep in 0..reps {
            let t = search(&truth, &s, &lattice, 1000 + rep);
            assert_eq!(t.status(), Status::Converged, "replication {rep}");
            let c = t.last.as_ref().unwrap().critical.unwrap();
            covered += c.lower.is_some_and(|l| l <= x) as u64;
            runs += t.runs.len();
        }
        eprintln!(
            "R = {r}: covered {covered} of {reps}, {:.0} runs on average",
            runs as f64 / reps as f64
        );
        (covered, reps)
    }

    #[test]
    fn the_lower_bound_of_x_0_9_covers_the_truth_in_93_to_97_percent() {
        let (k, n) = coverage(0.9, 400);
        let f = k as f64 / n as f64;
        assert!((0.93..=0.97).contains(&f), "{k} of {n}");
    }

    #[test]
    fn the_lower_bound_of_x_0_99_covers_the_truth_in_93_to_97_percent() {
        let (k, n) = coverage(0.99, 200);
        let f = k as f64 / n as f64;
        assert!((0.93..=0.97).contains(&f), "{k} of {n}");
    }

    #[test]
    fn synthetic_outcomes_follow_the_curve() {
        // 20 000 draws at P(pass) = 0.9: within 4.5 standard errors (0.0095).
        let truth = Logistic {
            x50: 30.0,
            scale: 1.5,
        };
        let x = truth.critical(0.9);
        assert!((truth.pass_probability(x) - 0.9).abs() < 1e-12);
        let k = (0..20_000).filter(|i| outcome(&truth, 5, *i, x)).count();
        assert!((k as f64 / 20_000.0 - 0.9).abs() < 0.0095, "{k}");
    }
}
