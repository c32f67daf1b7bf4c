//! Statistical checks of the dispersion samplers and the Wilson interval.
//!
//! With n = 1e5 draws a sample mean has a standard error of sigma / sqrt(n); the moment
//! checks allow 5 standard errors (a false alarm has probability ~6e-7 per check, and the
//! streams are fixed, so the test is deterministic anyway). Distribution shapes are
//! checked with the Kolmogorov-Smirnov statistic against the 0.1 % critical value
//! 1.95 / sqrt(n).

use adcs_mc::campaign::dispersion::*;
use adcs_mc::campaign::runner::Plan;
use adcs_mc::campaign::spec::Campaign;
use adcs_mc::campaign::streams;
use adcs_mc::campaign::summary::{Z95, wilson_interval};
use adcs_mc::campaign::tables::Cell;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

const N: usize = 100_000;

fn rng(k: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(k)
}

fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0),
    )
}

/// Kolmogorov-Smirnov statistic of samples against a CDF.
fn ks(mut x: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, v)| {
            let f = cdf(*v);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

const KS_CRIT: f64 = 1.95; // / sqrt(n), alpha = 0.001

fn draws(d: &Scalar, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    (0..N).map(|_| d.sample(&mut r).as_f64().unwrap()).collect()
}

#[test]
fn uniform_normal_truncated_and_log_uniform_moments() {
    let sn = (N as f64).sqrt();
    // Uniform(2, 5): mean 3.5, variance 9/12, and uniform by KS.
    let x = draws(
        &Scalar::Uniform {
            low: 2.0,
            high: 5.0,
        },
        1,
    );
    let (m, v) = mean_var(&x);
    assert!((m - 3.5).abs() < 5.0 * (0.75f64).sqrt() / sn, "{m}");
    assert!((v - 0.75).abs() < 5.0 * 0.75 * (0.8f64).sqrt() / sn, "{v}"); // var of s^2 = (mu4 - s^4)/n, mu4 = 1.8 s^4
    assert!(x.iter().all(|v| (2.0..5.0).contains(v)));
    assert!(ks(x, |t| (t - 2.0) / 3.0) < KS_CRIT / sn);

    // Normal(1, 2): mean, variance (se of s^2 = s^2 sqrt(2/n)), skewness 0, kurtosis 3.
    let x = draws(
        &Scalar::Normal {
            mean: 1.0,
            sigma: 2.0,
        },
        2,
    );
    let (m, v) = mean_var(&x);
    assert!((m - 1.0).abs() < 5.0 * 2.0 / sn, "{m}");
    assert!((v - 4.0).abs() < 5.0 * 4.0 * (2.0f64).sqrt() / sn, "{v}");
    let skew = x.iter().map(|t| ((t - m) / v.sqrt()).powi(3)).sum::<f64>() / N as f64;
    let kurt = x.iter().map(|t| ((t - m) / v.sqrt()).powi(4)).sum::<f64>() / N as f64;
    assert!(skew.abs() < 5.0 * (6.0f64).sqrt() / sn, "{skew}");
    assert!((kurt - 3.0).abs() < 5.0 * (24.0f64).sqrt() / sn, "{kurt}");
    assert!(ks(x, |t| norm_cdf((t - 1.0) / 2.0)) < KS_CRIT / sn);

    // Truncated normal on [mean - sigma, mean + 2 sigma]: inside the bounds, analytic mean.
    let d = Scalar::TruncatedNormal {
        mean: 0.0,
        sigma: 1.0,
        low: -1.0,
        high: 2.0,
    };
    let x = draws(&d, 3);
    assert!(x.iter().all(|v| (-1.0..=2.0).contains(v)));
    let (m, _) = mean_var(&x);
    assert!(
        (m - d.mean().unwrap()).abs() < 5.0 / sn,
        "{m} vs {}",
        d.mean().unwrap()
    );
    let (pa, pb) = (norm_cdf(-1.0), norm_cdf(2.0));
    assert!(ks(x, |t| (norm_cdf(t) - pa) / (pb - pa)) < KS_CRIT / sn);

    // Log-uniform(0.5, 2): ln x uniform on [ln 0.5, ln 2].
    let x = draws(
        &Scalar::LogUniform {
            low: 0.5,
            high: 2.0,
        },
        4,
    );
    assert!(x.iter().all(|v| (0.5..=2.0).contains(v)));
    let (a, b) = (0.5f64.ln(), 2.0f64.ln());
    assert!(ks(x.iter().map(|v| v.ln()).collect(), |t| (t - a) / (b - a)) < KS_CRIT / sn);
}

#[test]
fn choice_frequencies_follow_the_weights() {
    let d = Scalar::Choice {
        values: vec!["a".into(), "b".into(), "c".into()],
        weights: vec![1.0, 2.0, 7.0],
    };
    let mut r = rng(5);
    let mut counts = [0usize; 3];
    for _ in 0..N {
        let v = d.sample(&mut r);
        counts[["a", "b", "c"].iter().position(|s| v == *s).unwrap()] += 1;
    }
    for (k, p) in [0.1, 0.2, 0.7].iter().enumerate() {
        let se = (p * (1.0 - p) / N as f64).sqrt();
        let f = counts[k] as f64 / N as f64;
        assert!((f - p).abs() < 5.0 * se, "value {k}: {f} vs {p}");
    }
}

#[test]
fn unit_vectors_are_uniform_on_the_sphere() {
    let mut r = rng(6);
    let v: Vec<[f64; 3]> = (0..N).map(|_| unit_vector(&mut r)).collect();
    let sn = (N as f64).sqrt();
    for k in 0..3 {
        let c: Vec<f64> = v.iter().map(|u| u[k]).collect();
        let (m, var) = mean_var(&c);
        // Each coordinate of a uniform point on S^2 is uniform on [-1, 1] (Archimedes):
        // mean 0, variance 1/3, and KS against (t + 1) / 2.
        assert!(
            m.abs() < 5.0 * (1.0f64 / 3.0).sqrt() / sn,
            "axis {k}: mean {m}"
        );
        assert!(
            (var - 1.0 / 3.0).abs() < 5.0 * 0.2981 / sn,
            "axis {k}: var {var}"
        ); // sd of x^2 = sqrt(1/5 - 1/9)
        assert!(ks(c, |t| (t + 1.0) / 2.0) < KS_CRIT / sn, "axis {k}");
    }
    assert!(
        v.iter()
            .all(|u| ((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt() - 1.0).abs() < 1e-12)
    );
    // Azimuth about z uniform on (-pi, pi].
    let az: Vec<f64> = v.iter().map(|u| u[1].atan2(u[0])).collect();
    assert!(ks(az, |t| (t + std::f64::consts::PI) / std::f64::consts::TAU) < KS_CRIT / sn);
}

#[test]
fn random_rotations_are_uniform() {
    let mut r = rng(7);
    let sn = (N as f64).sqrt();
    let qs: Vec<[f64; 4]> = (0..N).map(|_| random_quaternion(&mut r)).collect();
    assert!(
        qs.iter()
            .all(|q| (q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12)
    );
    // Haar measure: the rotation angle theta = 2 acos|q4| has CDF (theta - sin theta) / pi.
    let angles: Vec<f64> = qs
        .iter()
        .map(|q| 2.0 * q[3].abs().min(1.0).acos())
        .collect();
    assert!(ks(angles, |t| (t - t.sin()) / std::f64::consts::PI) < KS_CRIT / sn);
    // Each component squared has mean 1/4 (uniform on S^3).
    for k in 0..4 {
        let c: Vec<f64> = qs.iter().map(|q| q[k] * q[k]).collect();
        let (m, _) = mean_var(&c);
        assert!((m - 0.25).abs() < 5.0 * 0.2 / sn, "component {k}: {m}");
    }
    // A fixed body vector rotated by uniform rotations is uniform on the sphere.
    let z: Vec<f64> = qs
        .iter()
        .map(|q| {
            let uq = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
            (uq * Vector3::new(0.3, -0.5, 0.81).normalize()).z
        })
        .collect();
    assert!(ks(z, |t| (t + 1.0) / 2.0) < KS_CRIT / sn);
}

/// The physical check the simulator makes (and more): symmetric, positive definite,
/// triangle inequality on the principal moments.
#[test]
fn inertia_draws_are_always_physical() {
    let base = [[0.0975, 0.0, 0.0], [0.0, 0.0750, 0.0], [0.0, 0.0, 0.0375]];
    let frame = PrincipalFrame::of(&base);
    // A wide scale (+-30 %) so that many draws break the triangle inequality
    // (0.075 + 0.0375 = 0.1125 vs 0.0975) and must be redrawn.
    let d = InertiaDispersion {
        moment_scale: Scalar::Uniform {
            low: 0.7,
            high: 1.3,
        },
        axis_rotation_sigma_deg: 3.0,
        max_redraws: 1000,
    };
    let mut r = rng(8);
    let mut redraws = 0u64;
    let mut angles = Vec::with_capacity(N);
    let mut sc = adcs_mc::scenario::Scenario::default();
    for _ in 0..N {
        let draw = d.sample(&frame, &mut r).unwrap();
        redraws += draw.redraws as u64;
        angles.push(draw.rotation_deg);
        let m = Matrix3::from_fn(|i, j| draw.matrix[i][j]);
        assert_eq!(m, m.transpose());
        let e = m.symmetric_eigenvalues();
        assert!(e.min() > 0.0);
        assert!(
            e[0] < e[1] + e[2] && e[1] < e[0] + e[2] && e[2] < e[0] + e[1],
            "{e:?}"
        );
        sc.spacecraft.inertia_kg_m2 = draw.matrix;
        sc.validate().unwrap();
    }
    // Rejections are counted: the fraction of rejected draws matches P(reject) for these
    // scales, 0.2649 (an independent Monte Carlo estimate, 2e5 draws in Python, standard
    // error 0.001); the allowance 0.006 is ~5 standard errors of both estimates.
    let rate = redraws as f64 / (N as f64 + redraws as f64);
    assert!((rate - 0.2649).abs() < 0.006, "rejection rate {rate}");
    // |theta| / sigma is chi-distributed with 3 degrees of freedom: mean 2 sqrt(2 / pi).
    let (m, _) = mean_var(&angles);
    let expect = 3.0 * 2.0 * (2.0 / std::f64::consts::PI).sqrt();
    assert!(
        (m - expect).abs() < 5.0 * 3.0 * 0.6734 / (N as f64).sqrt(),
        "{m} vs {expect}"
    ); // sd of chi_3 = 0.6734
    // An impossible dispersion is an error, not a loop.
    let bad = InertiaDispersion {
        moment_scale: Scalar::Uniform {
            low: 0.01,
            high: 100.0,
        },
        axis_rotation_sigma_deg: 0.0,
        max_redraws: 0,
    };
    let mut errors = 0;
    for _ in 0..100 {
        errors += bad.sample(&frame, &mut r).is_err() as u32;
    }
    assert!(errors > 0);
}

#[test]
fn latin_hypercube_fills_every_stratum_once_per_grid_point() {
    let text = r#"{
      "seed": 3, "runs_per_point": 50, "sampling": "latin_hypercube",
      "grid": [ { "field": "initial.rate_deg_s", "values": [5, 10, 15] } ],
      "dispersions": [
        { "field": "environment.density_scale", "dist": "uniform", "low": 0.5, "high": 1.5 },
        { "field": "orbit.true_anomaly_deg", "dist": "normal", "mean": 0, "sigma": 10 },
        { "field": "initial.axis", "dist": "unit_vector" },
        { "field": "spacecraft.com_offset_m", "dist": "uniform", "low": -0.01, "high": 0.01 }
      ]
    }"#;
    let c = Campaign::from_json_str(text, Path::new("."), "t", None).unwrap();
    assert_eq!(c.lhs_dims(), 5);
    let cols = c.input_columns();
    let col = |name: &str| cols.iter().position(|d| d.name == name).unwrap();
    let plan = Plan::new(c);
    let mut perms = Vec::new();
    for g in 0..3u64 {
        let runs: Vec<Vec<Cell>> = (0..50).map(|r| plan.build_run(g * 50 + r).inputs).collect();
        let num = |row: &Vec<Cell>, k: usize| match row[k] {
            Cell::F64(x) => x,
            _ => panic!(),
        };
        // Probabilities of each dimension: one per stratum [k/50, (k+1)/50).
        for (name, to_p) in [
            (
                "environment_density_scale",
                Box::new(|x: f64| x - 0.5) as Box<dyn Fn(f64) -> f64>,
            ),
            (
                "orbit_true_anomaly_deg",
                Box::new(|x: f64| norm_cdf(x / 10.0)),
            ),
            (
                "spacecraft_com_offset_x_m",
                Box::new(|x: f64| (x + 0.01) / 0.02),
            ),
            (
                "spacecraft_com_offset_z_m",
                Box::new(|x: f64| (x + 0.01) / 0.02),
            ),
        ] {
            let k = col(name);
            let mut strata: Vec<usize> = runs
                .iter()
                .map(|r| (to_p(num(r, k)) * 50.0).floor() as usize)
                .collect();
            if name == "environment_density_scale" {
                perms.push(strata.clone());
            }
            strata.sort();
            assert_eq!(
                strata,
                (0..50).collect::<Vec<_>>(),
                "grid point {g}, {name}"
            );
        }
    }
    // Different grid points use different permutations (from lhs_rng(seed, g)).
    assert_ne!(perms[0], perms[1]);
    assert_ne!(perms[1], perms[2]);
    // And they are the permutations that stream draws.
    let mut r = streams::lhs_rng(3, 1);
    let p = permutation(50, &mut r);
    assert_eq!(perms[1], p.iter().map(|x| *x as usize).collect::<Vec<_>>());
}

/// Wilson score intervals without continuity correction against published values:
/// R `prop.test(x, 10, correct = FALSE)$conf.int` for 0/10, 5/10, 10/10 (to the 7 digits
/// R prints), and Newcombe (1998), "Two-sided confidence intervals for the single
/// proportion", Stat. Med. 17, 857-872, table I, method 3 (4 digits).
#[test]
fn wilson_interval_known_values() {
    for (x, n, lo, hi, tol) in [
        (0, 10, 0.0, 0.2775328, 5e-8),
        (5, 10, 0.2365931, 0.7634069, 5e-8),
        (10, 10, 0.7224672, 1.0, 5e-8),
        (81, 263, 0.2553, 0.3662, 5e-5),
        (15, 148, 0.0624, 0.1605, 5e-5),
        (0, 20, 0.0, 0.1611, 5e-5),
        (1, 29, 0.0061, 0.1718, 5e-5),
    ] {
        let (l, h) = wilson_interval(x, n, Z95);
        assert!(
            (l - lo).abs() < tol && (h - hi).abs() < tol,
            "{x}/{n}: [{l}, {h}] vs [{lo}, {hi}]"
        );
    }
    let (l, h) = wilson_interval(0, 0, Z95);
    assert!(l.is_nan() && h.is_nan());
}
