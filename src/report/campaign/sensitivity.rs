//! How much each dispersed input matters: the pass rate in equal-count bins of the input
//! and a chi-square test of homogeneity across the bins (2 x k table, k - 1 degrees of
//! freedom).

use crate::stats::binomial::wilson95;
use crate::stats::special::chi2_sf;

/// Pass rate of one input in bins, and the test of its influence.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    pub column: String,
    /// Bin centres (median input value of each bin).
    pub centre: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub runs: Vec<u64>,
    pub passes: Vec<u64>,
    /// Chi-square statistic of the 2 x k table and its degrees of freedom.
    pub chi2: f64,
    pub df: usize,
    /// p-value (NaN when every run has the same outcome).
    pub p: f64,
}

impl Sensitivity {
    pub(super) fn rates(&self) -> Vec<f64> {
        self.passes
            .iter()
            .zip(&self.runs)
            .map(|(p, n)| {
                if *n > 0 {
                    *p as f64 / *n as f64
                } else {
                    f64::NAN
                }
            })
            .collect()
    }
}

/// Bins `x` (finite values) into about `k` equal-count bins, or by distinct value when
/// there are few; returns the bin of each sample (None for non-finite).
pub(super) fn bins(x: &[f64], k: usize) -> (Vec<Option<usize>>, usize) {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let mut distinct = v.clone();
    distinct.dedup();
    if distinct.len() <= k {
        let idx = x
            .iter()
            .map(|a| distinct.iter().position(|d| d == a))
            .collect();
        return (idx, distinct.len());
    }
    // Upper edges at the quantiles j/k; ties go to the lower bin.
    let edges: Vec<f64> = (1..k)
        .map(|j| v[(j * v.len() / k).min(v.len() - 1)])
        .collect();
    let idx = x
        .iter()
        .map(|a| {
            a.is_finite()
                .then(|| edges.iter().filter(|e| a > *e).count())
        })
        .collect();
    (idx, k)
}

/// The sensitivity of the pass/fail outcome to `x` over the runs `use_run`.
pub fn sensitivity(
    column: &str,
    x: &[f64],
    passed: &[bool],
    use_run: &[bool],
    k: usize,
) -> Option<Sensitivity> {
    let xs: Vec<f64> = x
        .iter()
        .zip(use_run)
        .map(|(v, u)| if *u { *v } else { f64::NAN })
        .collect();
    let (idx, nb) = bins(&xs, k);
    if nb < 2 {
        return None;
    }
    let mut runs = vec![0u64; nb];
    let mut passes = vec![0u64; nb];
    let mut members: Vec<Vec<f64>> = vec![Vec::new(); nb];
    for (i, b) in idx.iter().enumerate() {
        if let Some(b) = b {
            runs[*b] += 1;
            passes[*b] += passed[i] as u64;
            members[*b].push(xs[i]);
        }
    }
    let keep: Vec<usize> = (0..nb).filter(|b| runs[*b] > 0).collect();
    let runs: Vec<u64> = keep.iter().map(|b| runs[*b]).collect();
    let passes: Vec<u64> = keep.iter().map(|b| passes[*b]).collect();
    let centre: Vec<f64> = keep
        .iter()
        .map(|b| {
            let m = &mut members[*b];
            m.sort_by(f64::total_cmp);
            m[m.len() / 2]
        })
        .collect();
    let (lo, hi): (Vec<f64>, Vec<f64>) = runs
        .iter()
        .zip(&passes)
        .map(|(n, p)| wilson95(*p, *n))
        .unzip();
    let n: u64 = runs.iter().sum();
    let pt: u64 = passes.iter().sum();
    let df = runs.len().saturating_sub(1);
    let (chi2, p) = if pt == 0 || pt == n || df == 0 {
        (0.0, f64::NAN)
    } else {
        let pr = pt as f64 / n as f64;
        let mut c = 0.0;
        for (nb, pb) in runs.iter().zip(&passes) {
            let e_pass = *nb as f64 * pr;
            let e_fail = *nb as f64 * (1.0 - pr);
            c += (*pb as f64 - e_pass).powi(2) / e_pass
                + ((nb - pb) as f64 - e_fail).powi(2) / e_fail;
        }
        (c, chi2_sf(c, df as f64))
    };
    Some(Sensitivity {
        column: column.into(),
        centre,
        lo,
        hi,
        runs,
        passes,
        chi2,
        df,
        p,
    })
}

/// The sensitivity rankings: of every run, and with designs of each design's runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ranking {
    /// Of every run (without designs; empty with them).
    pub overall: Vec<Sensitivity>,
    /// With designs: each design's label, the runs ranked (described) and its ranking.
    pub by_design: Vec<(String, String, Vec<Sensitivity>)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensitivity_finds_a_planted_dependence() {
        // Pass when x < 0.3: the pass rate falls across the bins and p is tiny; y is noise.
        let n = 600;
        let x: Vec<f64> = (0..n).map(|i| ((i * 37) % n) as f64 / n as f64).collect();
        let y: Vec<f64> = (0..n).map(|i| ((i * 113) % n) as f64 / n as f64).collect();
        let passed: Vec<bool> = x.iter().map(|v| *v < 0.3).collect();
        let all = vec![true; n];
        let sx = sensitivity("x", &x, &passed, &all, 6).unwrap();
        let sy = sensitivity("y", &y, &passed, &all, 6).unwrap();
        assert_eq!(sx.runs.iter().sum::<u64>(), n as u64);
        assert!(sx.p < 1e-30, "{}", sx.p);
        assert!(sy.p > 0.01, "{}", sy.p);
        assert_eq!(sx.rates()[0], 1.0);
        assert_eq!(*sx.rates().last().unwrap(), 0.0);
        // Few distinct values: one bin per value.
        let z: Vec<f64> = (0..n).map(|i| (i % 3) as f64).collect();
        assert_eq!(
            sensitivity("z", &z, &passed, &all, 6).unwrap().runs.len(),
            3
        );
    }
}
