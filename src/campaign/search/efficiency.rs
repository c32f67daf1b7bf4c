//! What the search's precision would have cost another design: a flat grid, and the
//! best design there is.
//!
//! Under a fitted curve P(pass | x) = F(b0 + b1 u), u = x or ln x, one run at u carries
//! the Fisher information w(u) v v^T, with v = [1, u] and
//! w = F'(eta)^2 / (F(eta) (1 - F(eta))). The estimate of u_R = (g(R) - b0) / b1 has the
//! gradient -(1/b1) c with c = [1, u_R], so runs of total information M estimate it with
//! the asymptotic variance c^T M^-1 c / b1^2 (delta method). For the variance V that the
//! search's own runs give:
//!
//! - a **flat grid** over the values g_1..g_m, the same number of runs at each, needs
//!   n_grid = c^T Mbar^-1 c / V runs, where Mbar = (1/m) sum_j w(g_j) v_j v_j^T is the
//!   information of one run of the grid on average;
//! - the **c-optimal design** (the best any design, sequential or not, can do at this
//!   curve) needs n_opt = min_xi c^T M(xi)^-1 c / V runs, the minimum over the
//!   distributions xi of runs over the lattice. By Elfving's theorem (Ann. Math. Statist.
//!   23, 1952; Pukelsheim, "Optimal Design of Experiments", 1993, sec. 2.14) a c-optimal
//!   design of a two-parameter model needs at most two support points. With two points
//!   u_1 != u_2, c = alpha v_1 + beta v_2 and shares f, 1 - f,
//!   c^T M^-1 c = alpha^2 / (f w_1) + beta^2 / ((1 - f) w_2), least at
//!   f = a_1 / (a_1 + a_2) with a_i = |coefficient_i| / sqrt(w_i), where it is
//!   (a_1 + a_2)^2. The minimum over every pair of lattice rates is therefore the minimum
//!   over every design the search could have run.
//!
//! Both are asymptotic (they compare information, not the profile-likelihood bound the
//! search reports, whose width they predict: width ~ z_C sqrt(V) / |b1|) and local (they
//! take the fitted curve for the truth). They answer "how far is this search from the
//! best possible, and what did it save against a grid?" without running either.

use crate::stats::glm::Fit;

/// The runs other designs would need for the search's variance of x_R.
#[derive(Debug, Clone, PartialEq)]
pub struct Efficiency {
    /// The flat grid's values.
    pub grid: Vec<f64>,
    /// Runs the flat grid needs (equal runs per value).
    pub grid_runs: f64,
    /// Runs the c-optimal design needs.
    pub optimal_runs: f64,
    /// The c-optimal design: (rate, share of the runs), one or two rates.
    pub optimal_design: Vec<(f64, f64)>,
}

/// The 2x2 symmetric information [a b; b c] = sum w [1 u]^T [1 u].
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Info {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl Info {
    /// Takes in one run of weight `w` at `u`.
    pub fn add(&mut self, w: f64, u: f64) {
        self.a += w;
        self.b += w * u;
        self.c += w * u * u;
    }

    /// c^T M^-1 c for c = [1, u_r]; None if M is singular.
    fn c_variance(&self, u_r: f64) -> Option<f64> {
        let det = self.a * self.c - self.b * self.b;
        if !(det.is_finite() && det > 1e-12 * (self.a * self.c).abs()) {
            return None;
        }
        Some((self.c - 2.0 * self.b * u_r + self.a * u_r * u_r) / det)
    }
}

/// c^T M^-1 c per run of the c-optimal design over the rates `levels`, with that design.
/// None when no pair of rates carries information.
pub fn optimal_variance(
    f: &Fit,
    reliability: f64,
    levels: &[f64],
) -> Option<(f64, Vec<(f64, f64)>)> {
    let u_r = f.u_critical(reliability);
    let pts: Vec<(f64, f64, f64)> = levels
        .iter()
        .map(|&x| {
            let u = f.scale.apply(x);
            (x, u, f.link.fisher_weight(f.intercept + f.slope * u))
        })
        .filter(|p| p.2 > 0.0 && p.1.is_finite())
        .collect();
    let mut best: Option<(f64, Vec<(f64, f64)>)> = None;
    for (i, &(x1, u1, w1)) in pts.iter().enumerate() {
        // A single rate at u_R carries all the information c needs.
        if u1 == u_r {
            let v = 1.0 / w1;
            if best.as_ref().is_none_or(|b| v < b.0) {
                best = Some((v, vec![(x1, 1.0)]));
            }
        }
        for &(x2, u2, w2) in &pts[i + 1..] {
            // c = alpha v1 + beta v2: alpha + beta = 1, alpha u1 + beta u2 = u_r.
            let beta = (u_r - u1) / (u2 - u1);
            let alpha = 1.0 - beta;
            let (a1, a2) = (alpha.abs() / w1.sqrt(), beta.abs() / w2.sqrt());
            let v = (a1 + a2) * (a1 + a2);
            if v.is_finite() && best.as_ref().is_none_or(|b| v < b.0) {
                let share = a1 / (a1 + a2);
                let design = [(x1, share), (x2, 1.0 - share)]
                    .into_iter()
                    .filter(|p| p.1 > 0.0)
                    .collect();
                best = Some((v, design));
            }
        }
    }
    best
}

/// c^T Mbar^-1 c per run of a flat grid over `grid` (equal runs at each value).
pub fn grid_variance(f: &Fit, reliability: f64, grid: &[f64]) -> Option<f64> {
    let u_r = f.u_critical(reliability);
    let mut m = Info::default();
    for &x in grid {
        let u = f.scale.apply(x);
        m.add(
            f.link.fisher_weight(f.intercept + f.slope * u) / grid.len() as f64,
            u,
        );
    }
    m.c_variance(u_r)
}

/// c^T M^-1 c of the runs at the rates `runs` (one entry per run).
pub fn runs_variance(f: &Fit, reliability: f64, runs: &[f64]) -> Option<f64> {
    let u_r = f.u_critical(reliability);
    let mut m = Info::default();
    for &x in runs {
        let u = f.scale.apply(x);
        m.add(f.link.fisher_weight(f.intercept + f.slope * u), u);
    }
    m.c_variance(u_r)
}

/// The efficiency of runs at `runs` (the rate of each) under the fit `f`, against a
/// flat grid over `grid` and the c-optimal design over `levels`. None if x_R is not
/// finite or any of the three has no information about it.
pub fn efficiency(
    f: &Fit,
    reliability: f64,
    runs: &[f64],
    grid: &[f64],
    levels: &[f64],
) -> Option<Efficiency> {
    if !f.critical_x(reliability).is_finite() || grid.len() < 2 {
        return None;
    }
    let v = runs_variance(f, reliability, runs)?;
    let g = grid_variance(f, reliability, grid)?;
    let (o, design) = optimal_variance(f, reliability, levels)?;
    Some(Efficiency {
        grid: grid.to_vec(),
        grid_runs: g / v,
        optimal_runs: o / v,
        optimal_design: design,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::glm::{self, Link, Obs, Scale};

    /// A fit with the given coefficients (fitted to nothing; only the curve is used).
    fn curve(link: Link, scale: Scale, b0: f64, b1: f64) -> Fit {
        // Any fit gives the struct; its coefficients are then set to the stated curve.
        let data = [
            Obs::new(1.0, 9, 10),
            Obs::new(2.0, 5, 10),
            Obs::new(3.0, 1, 10),
        ];
        let mut f = glm::fit(&data, link, scale).expect("a fit");
        f.intercept = b0;
        f.slope = b1;
        f
    }

    #[test]
    fn hand_worked_logit_at_the_median() {
        // logit, eta = -x: x_0.5 = 0, w(0) = 1/4, w(+-1) = e / (1 + e)^2.
        let f = curve(Link::Logit, Scale::Linear, 0.0, -1.0);
        // The singular design at x_0.5 is c-optimal: c^T M^-1 c = 1 / w(0) = 4.
        let levels = [-2.0, -1.0, 0.0, 1.0, 2.0];
        let (o, d) = optimal_variance(&f, 0.5, &levels).unwrap();
        assert!((o - 4.0).abs() < 1e-12, "{o}");
        assert_eq!(d, vec![(0.0, 1.0)]);
        // Grid {-1, 0, 1}: Mbar = diag((1/4 + 2 w1) / 3, 2 w1 / 3), c = [1, 0]:
        // c^T Mbar^-1 c = 3 / (1/4 + 2 w1).
        let w1 = std::f64::consts::E / (1.0 + std::f64::consts::E).powi(2);
        let g = grid_variance(&f, 0.5, &[-1.0, 0.0, 1.0]).unwrap();
        assert!((g - 3.0 / (0.25 + 2.0 * w1)).abs() < 1e-12, "{g}");
        // 10 runs at -1 and 10 at +1: M = diag(20 w1, 20 w1), variance 1 / (20 w1); the
        // grid needs (3 / (1/4 + 2 w1)) 20 w1 runs for it, the optimum 4 x 20 w1.
        let runs: Vec<f64> = (0..20)
            .map(|i| if i % 2 == 0 { -1.0 } else { 1.0 })
            .collect();
        let e = efficiency(&f, 0.5, &runs, &[-1.0, 0.0, 1.0], &levels).unwrap();
        assert!((e.grid_runs - 3.0 / (0.25 + 2.0 * w1) * 20.0 * w1).abs() < 1e-9);
        assert!((e.optimal_runs - 80.0 * w1).abs() < 1e-9);
    }

    #[test]
    fn a_sequential_run_set_never_beats_the_optimum() {
        // Whatever the runs, n_opt <= n: the optimum is a lower bound (Elfving).
        let f = curve(Link::Cloglog, Scale::Log, 11.2, -3.36);
        let levels: Vec<f64> = (0..=200).map(|k| 5.0 + 0.2 * k as f64).collect();
        for (n, at) in [(40, 22.0), (40, 30.0), (100, 18.0)] {
            let runs: Vec<f64> = (0..n)
                .map(|i| {
                    if i % 5 == 0 {
                        40.0
                    } else {
                        at + (i % 3) as f64
                    }
                })
                .collect();
            let e = efficiency(&f, 0.9, &runs, &[5.0, 25.0, 45.0], &levels).unwrap();
            assert!(e.optimal_runs <= n as f64 * (1.0 + 1e-12), "{e:?}");
            assert!(e.optimal_runs > 0.0 && e.grid_runs > 0.0);
        }
    }

    const FIXTURE: &str = include_str!("../../../tests/data/stats/design_efficiency_scipy.json");

    #[test]
    fn grid_and_optimum_match_scipy() {
        // scripts/fixtures/design_efficiency_scipy.py: the grid's c^T Mbar^-1 c by
        // numpy, the continuous optimum by Nelder-Mead over two-point designs, weights
        // from a central difference of the inverse link (relative error ~1e-10).
        let doc: serde_json::Value = serde_json::from_str(FIXTURE).unwrap();
        let levels: Vec<f64> = (0..=200).map(|k| 5.0 + 0.2 * k as f64).collect();
        let cases = doc["cases"].as_array().unwrap();
        assert_eq!(cases.len(), 6);
        for c in cases {
            let name = c["name"].as_str().unwrap();
            let link = Link::parse(c["link"].as_str().unwrap()).unwrap();
            let scale = Scale::parse(c["scale"].as_str().unwrap()).unwrap();
            let f = curve(
                link,
                scale,
                c["intercept"].as_f64().unwrap(),
                c["slope"].as_f64().unwrap(),
            );
            let r = c["reliability"].as_f64().unwrap();
            let grid: Vec<f64> = c["grid"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let g = grid_variance(&f, r, &grid).unwrap();
            let g_ref = c["grid_variance"].as_f64().unwrap();
            // The reference's weights carry ~1e-10 of difference error.
            assert!(
                (g / g_ref - 1.0).abs() < 1e-7,
                "{name}: grid {g} vs {g_ref}"
            );
            // The lattice's optimum can only be worse than the continuous one, and by
            // little: its support is within one step (0.2) of the continuous support,
            // and the variance is flat there to first order (it is a minimum), so the
            // excess is second order in the offset over the curve's scale: measured
            // 1.1e-3 on the steepest cases (logit, scale 1.5: x_0.9 = 26.70 between
            // 26.6 and 26.8), 5e-4 or less on the others.
            let (o, design) = optimal_variance(&f, r, &levels).unwrap();
            let o_ref = c["optimal_variance"].as_f64().unwrap();
            assert!(
                o >= o_ref * (1.0 - 1e-7),
                "{name}: {o} below the optimum {o_ref}"
            );
            assert!(o <= o_ref * (1.0 + 3e-3), "{name}: {o} vs {o_ref}");
            for p in c["optimal_design"].as_array().unwrap() {
                let (x, share) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
                if share > 0.05 {
                    assert!(
                        design.iter().any(|(y, _)| (x - y).abs() <= 0.2 + 1e-9),
                        "{name}: no support near {x}: {design:?}"
                    );
                }
            }
        }
    }
}
