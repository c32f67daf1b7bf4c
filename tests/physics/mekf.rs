//! The MEKF in the assembled simulator (docs/models.md sec. 11a): consistency of its
//! covariance against the truth over a Monte Carlo (NEES, Bar-Shalom, Li & Kirubarajan
//! 2001, sec. 5.4), convergence of the bias estimate, and the pointing through an eclipse
//! against the bound derived from its covariance. Each tolerance is argued where it is
//! asserted.

use adcs_mc::fsw::determination::Method;
use adcs_mc::scenario::{MissionMode, Scenario};
use adcs_mc::sim::record::{RunOutcome, Trajectory};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use crate::common;

use common::run_with_history as run;

/// Sun tracking from 1 deg/s over one orbit with the MEKF, replicate `seed`: the true
/// initial gyro bias drawn from N(0, (1e-4 rad/s)^2) per axis (its own stream, seeded by
/// the replicate), the filter's prior on the bias the same 1e-4 rad/s, and the onboard
/// field the truth model's (`field_degree = null`): the magnetometer's error is then the
/// white noise the filter models, so the test is of the filter, not of the field model.
fn nees_scenario(seed: u64, field_degree: Option<usize>) -> Scenario {
    let mut s = Scenario::default();
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.sample_s = 10.0;
    s.simulation.seed = seed;
    s.fsw.determination = Method::Mekf;
    s.fsw.mekf.field_degree = field_degree;
    s.fsw.mekf.initial_bias_sigma_rad_s = 1e-4;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + seed);
    let n = Normal::new(0.0, 1e-4).unwrap();
    s.sensors.gyro.initial_bias_rad_s =
        [n.sample(&mut rng), n.sample(&mut rng), n.sample(&mut rng)];
    s
}

/// Runs `count` scenarios on two threads (the machine's cores), in order.
fn run_all(scenarios: Vec<Scenario>) -> Vec<(RunOutcome, Trajectory)> {
    let half = scenarios.len() / 2;
    let (a, b) = scenarios.split_at(half);
    std::thread::scope(|sc| {
        let ha = sc.spawn(|| a.iter().map(run).collect::<Vec<_>>());
        let mut out: Vec<_> = b.iter().map(run).collect();
        let mut first = ha.join().unwrap();
        first.append(&mut out);
        first
    })
}

/// Wilson-Hilferty's chi-square quantile for `k` degrees of freedom at the standard
/// normal quantile `z` (relative error below 1e-3 for k = 300, Abramowitz & Stegun
/// 26.4.17).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + z * c.sqrt()).powi(3)
}

/// (a) NEES and (b) bias convergence over 50 replicates.
///
/// (a) At each sample the NEES of the 6-state error (`mekf_nees`, `x^T P^-1 x` with the
/// attitude error in the filter's body-frame convention and the true bias of the last
/// gyro sample) averaged over N = 50 runs is, for a consistent filter, chi-square with
/// 6N = 300 degrees of freedom divided by N: its two-sided 95 % band is
/// [253.9, 349.9] / 50 = [5.08, 7.00]. Samples after the first 120 s are checked (the
/// initialisation's TRIAD fix is not Gaussian with the stated 2 deg prior; the Sun updates
/// remove it within seconds, the bias prior matches the dispersion). A consistent filter
/// leaves 95 % of the samples in the band; the samples are correlated in time (the
/// bias error has a time constant of minutes), so the fraction over one orbit scatters
/// about 95 % by more than binomially, and at least 90 % is required.
///
/// (b) The bias error within 3 sigma on all three axes, for at least 95 % of the
/// samples after the first 10 minutes across the runs (Gaussian: 0.9973^3 = 99.2 %).
#[test]
fn nees_is_consistent_and_the_bias_converges() {
    let n = 50;
    let runs = run_all((1..=n as u64).map(|k| nees_scenario(k, None)).collect());
    let nees = nees_band(&runs);
    let frac = nees.inside as f64 / nees.total as f64;
    // (b)
    let (mut ok, mut all) = (0, 0);
    for (_, tr) in &runs {
        for row in &tr.rows {
            let ti = row[adcs_mc::sim::record::col::t_s];
            if ti < 600.0 {
                continue;
            }
            let e = tr_v3(row, "bias_err_x_rad_s");
            let s3 = tr_v3(row, "bias_3sigma_x_rad_s");
            all += 1;
            if (0..3).all(|k| e[k].abs() <= s3[k]) {
                ok += 1;
            }
        }
    }
    let bias_frac = ok as f64 / all as f64;
    let final_err: Vec<f64> = runs.iter().map(|(o, _)| o.bias_error_final_rad_s).collect();
    eprintln!(
        "bias within 3 sigma on all axes: {ok}/{all} ({:.2} %); final |error| median {:.2e} rad/s",
        100.0 * bias_frac,
        median(&final_err)
    );
    assert!(frac >= 0.90, "NEES in band for {:.1} %", 100.0 * frac);
    assert!(bias_frac >= 0.95, "{bias_frac}");
}

/// The run-averaged NEES against its band: counts of samples after 120 s inside, below
/// and above it, and its time mean.
struct NeesBand {
    inside: usize,
    below: usize,
    above: usize,
    total: usize,
    time_mean: f64,
}

fn nees_band(runs: &[(RunOutcome, Trajectory)]) -> NeesBand {
    let n = runs.len();
    let t = runs[0].1.column("t_s").unwrap();
    let nees: Vec<Vec<f64>> = runs
        .iter()
        .map(|(_, tr)| tr.column("mekf_nees").unwrap())
        .collect();
    let (lo, hi) = (
        chi2_quantile(6.0 * n as f64, -1.959964) / n as f64,
        chi2_quantile(6.0 * n as f64, 1.959964) / n as f64,
    );
    let mut b = NeesBand {
        inside: 0,
        below: 0,
        above: 0,
        total: 0,
        time_mean: 0.0,
    };
    for (i, ti) in t.iter().enumerate() {
        if *ti < 120.0 {
            continue;
        }
        let mean = nees.iter().map(|v| v[i]).sum::<f64>() / n as f64;
        assert!(mean.is_finite(), "t = {ti}: {mean}");
        b.time_mean += mean;
        b.total += 1;
        if mean < lo {
            b.below += 1;
        } else if mean > hi {
            b.above += 1;
        } else {
            b.inside += 1;
        }
    }
    b.time_mean /= b.total as f64;
    eprintln!(
        "NEES over {n} runs: band [{lo:.3}, {hi:.3}], {}/{} samples inside ({:.1} %), {} below, {} above, time-mean {:.3}",
        b.inside,
        b.total,
        100.0 * b.inside as f64 / b.total as f64,
        b.below,
        b.above,
        b.time_mean
    );
    b
}

/// The same 50 runs with the default onboard field (degree 6 against the truth's 13,
/// with the model-error term of docs/models.md sec. 11a): the model error is correlated
/// along the orbit, and its white-noise equivalent must not make the filter overconfident.
/// Overconfidence shows as a NEES above the band: it may be there at no more than 5 % of
/// the samples (the share a consistent filter leaves above the two-sided band is 2.5 %;
/// correlated samples scatter it), and the time mean may not exceed the band's upper edge.
/// (Measured: 1.8 % above, 9.3 % below, time mean 5.83: slightly conservative.)
#[test]
fn nees_with_the_onboard_field_model_is_not_overconfident() {
    let runs = run_all((1..=50).map(|k| nees_scenario(k, Some(6))).collect());
    let b = nees_band(&runs);
    assert!(b.above as f64 <= 0.05 * b.total as f64, "{} above", b.above);
    assert!(b.time_mean <= chi2_quantile(300.0, 1.959964) / 50.0);
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

fn tr_v3(row: &[f64], name: &str) -> [f64; 3] {
    let i = adcs_mc::sim::record::column_index(name).unwrap();
    [row[i], row[i + 1], row[i + 2]]
}

/// (c) Through the eclipse in Sun tracking with the reference sensors (noise on, the
/// onboard field of degree 6 with its stated model error): the pointing error at every
/// sample in the eclipse stays below the bound derived from the covariance
/// (docs/models.md sec. 11a), `3 sqrt(P_yy + P_zz) + e_c`, with `e_c` the control error
/// measured in sunlight, against the propagate-only estimate of the reference rule.
#[test]
fn eclipse_pointing_stays_within_the_covariance_bound() {
    let mut s = Scenario::default();
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.sample_s = 10.0;
    s.simulation.seed = 1;
    let (triad, tr_triad) = run(&s);
    s.fsw.determination = Method::Mekf;
    let (mekf, tr) = run(&s);
    let col = |tr: &Trajectory, n: &str| tr.column(n).unwrap();
    let t = col(&tr, "t_s");
    let p = col(&tr, "pointing_err_deg");
    let p_triad = col(&tr_triad, "pointing_err_deg");
    let (sy, sz) = (col(&tr, "att_3sigma_y_deg"), col(&tr, "att_3sigma_z_deg"));
    let det = col(&tr, "det_err_deg");
    let ecl = &tr.eclipse;
    let mut min_bound = f64::INFINITY;
    let (mut max_p, mut max_bound, mut max_triad, mut worst_margin) =
        (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
    let mut sunlit = 0.0f64;
    for i in 0..t.len() {
        if t[i] < 600.0 {
            continue;
        }
        if !ecl[i] {
            sunlit = sunlit.max(p[i] - det[i]);
        }
    }
    let e_c = sunlit.max(0.0);
    let mut n_ecl = 0;
    for i in 0..t.len() {
        if !ecl[i] || t[i] < 600.0 {
            continue;
        }
        n_ecl += 1;
        let bound = (sy[i] * sy[i] + sz[i] * sz[i]).sqrt() + e_c;
        max_p = max_p.max(p[i]);
        max_bound = max_bound.max(bound);
        min_bound = min_bound.min(bound);
        max_triad = max_triad.max(p_triad[i]);
        worst_margin = worst_margin.min(bound - p[i]);
    }
    eprintln!(
        "eclipse ({n_ecl} samples): MEKF pointing max {max_p:.3} deg, bound {min_bound:.3}-{max_bound:.3} deg (control error {e_c:.4} deg), least margin {worst_margin:.3} deg; propagate-only pointing max {max_triad:.2} deg; outcome pointing max {:.3} (MEKF) vs {:.2} (TRIAD), attitude 3-sigma max {:.3} deg",
        mekf.pointing_err_max_deg, triad.pointing_err_max_deg, mekf.attitude_3sigma_max_deg
    );
    assert!(n_ecl > 100);
    assert!(worst_margin > 0.0);
    assert!(max_p < max_triad);
}
