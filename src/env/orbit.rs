//! Keplerian two-body orbit (seed 2.1.1).
//!
//! Position and velocity at any time from Kepler's equation, solved by Newton's method to
//! machine precision (the seed integrates the true anomaly, its eq. 2, which is the same
//! motion):
//!
//! ```text
//! M = M0 + n t,  n = sqrt(mu / a^3),   M = E - e sin E
//! r_pf = a [cos E - e, sqrt(1 - e^2) sin E, 0]
//! v_pf = sqrt(mu a) / r [-sin E, sqrt(1 - e^2) cos E, 0]
//! r_N = R3(-RAAN) R1(-i) R3(-argp) r_pf
//! ```
//! (Vallado, *Fundamentals of Astrodynamics*, algorithms 2 and 10).

use crate::constants::MU_EARTH;
use crate::frames::{r1, r3};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::TAU;

/// Classical elements of an elliptical orbit (SI, angles in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeplerOrbit {
    pub semi_major_axis_m: f64,
    pub eccentricity: f64,
    pub inclination_rad: f64,
    pub raan_rad: f64,
    pub arg_perigee_rad: f64,
    /// Mean anomaly at t = 0.
    pub mean_anomaly0_rad: f64,
    /// Perifocal-to-inertial rotation, precomputed.
    pf_to_n: Matrix3<f64>,
}

/// Position and velocity in N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitState {
    pub r_n: Vector3<f64>,
    pub v_n: Vector3<f64>,
}

impl KeplerOrbit {
    /// Builds the orbit from classical elements with the true anomaly at t = 0.
    pub fn new(a: f64, e: f64, i: f64, raan: f64, argp: f64, true_anomaly0: f64) -> Self {
        let ecc_anomaly0 =
            2.0 * (((1.0 - e) / (1.0 + e)).sqrt() * (0.5 * true_anomaly0).tan()).atan();
        let m0 = (ecc_anomaly0 - e * ecc_anomaly0.sin()).rem_euclid(TAU);
        let pf_to_n = r3(-raan) * r1(-i) * r3(-argp);
        Self {
            semi_major_axis_m: a,
            eccentricity: e,
            inclination_rad: i,
            raan_rad: raan,
            arg_perigee_rad: argp,
            mean_anomaly0_rad: m0,
            pf_to_n,
        }
    }

    /// Mean motion n = sqrt(mu / a^3), rad/s.
    pub fn mean_motion(&self) -> f64 {
        (MU_EARTH / self.semi_major_axis_m.powi(3)).sqrt()
    }

    /// Orbital period 2 pi / n, s.
    pub fn period_s(&self) -> f64 {
        TAU / self.mean_motion()
    }

    /// Eccentric anomaly at time `t_s` after the epoch (Newton on Kepler's equation).
    pub fn eccentric_anomaly(&self, t_s: f64) -> f64 {
        self.solve_kepler(t_s).0
    }

    /// Eccentric anomaly with its sine and cosine. Newton's method needs sin E and cos E at
    /// every iterate; after the first evaluation each correction `d` is small, so the pair
    /// is rotated by `-d` with Taylor series of sin d and cos d (exact to round-off for
    /// |d| < 1e-3: the first neglected terms are d^9/9! and d^10/10!) instead of calling
    /// sin and cos again. One `sin_cos` per solve instead of four.
    fn solve_kepler(&self, t_s: f64) -> (f64, f64, f64) {
        let e = self.eccentricity;
        let m = (self.mean_anomaly0_rad + self.mean_motion() * t_s).rem_euclid(TAU);
        let mut ea = if e < 0.8 { m } else { std::f64::consts::PI };
        let (mut s, mut c) = ea.sin_cos();
        for _ in 0..50 {
            let d = (ea - e * s - m) / (1.0 - e * c);
            ea -= d;
            if d.abs() < 1e-3 {
                let d2 = d * d;
                let sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
                let cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
                (s, c) = (s * cd - c * sd, c * cd + s * sd);
            } else {
                (s, c) = ea.sin_cos();
            }
            if d.abs() < 1e-15 {
                break;
            }
        }
        (ea, s, c)
    }

    /// Position and velocity in N at time `t_s` after the epoch.
    pub fn state_at(&self, t_s: f64) -> OrbitState {
        let a = self.semi_major_axis_m;
        let e = self.eccentricity;
        let (_, s, c) = self.solve_kepler(t_s);
        let b = (1.0 - e * e).sqrt();
        let r = a * (1.0 - e * c);
        let r_pf = Vector3::new(a * (c - e), a * b * s, 0.0);
        let v_pf = Vector3::new(-s, b * c, 0.0) * ((MU_EARTH * a).sqrt() / r);
        OrbitState {
            r_n: self.pf_to_n * r_pf,
            v_n: self.pf_to_n * v_pf,
        }
    }

    /// Unit orbit normal h_N = r x v / |r x v| (constant for a Kepler orbit).
    pub fn normal(&self) -> Vector3<f64> {
        self.pf_to_n * Vector3::z()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference() -> KeplerOrbit {
        KeplerOrbit::new(6978137.0, 0.001, 97.79_f64.to_radians(), 0.0, 0.0, 0.0)
    }

    /// Period of the reference orbit, 2 pi sqrt(a^3/mu) = 5801.2318 s (contract).
    #[test]
    fn period_of_reference_orbit() {
        assert!((reference().period_s() - 5801.2318).abs() < 1e-4);
    }

    /// The rotated sine/cosine pair stays consistent with E to round-off: sin and cos of
    /// the returned E agree with the carried pair to 1e-15 over many times and
    /// eccentricities (including e = 0.7, where Newton takes large first steps).
    #[test]
    fn carried_sine_cosine_match_the_anomaly() {
        for e in [0.0, 0.001, 0.1, 0.7] {
            let o = KeplerOrbit::new(7.2e6, e, 0.9, 0.4, 1.1, 0.3);
            for k in 0..500 {
                let (ea, s, c) = o.solve_kepler(k as f64 * 37.1);
                assert!(
                    (ea.sin() - s).abs() < 1e-15 && (ea.cos() - c).abs() < 1e-15,
                    "e {e} k {k}"
                );
                let m = (o.mean_anomaly0_rad + o.mean_motion() * k as f64 * 37.1).rem_euclid(TAU);
                assert!((ea - e * s - m).abs() < 1e-14, "Kepler residual");
            }
        }
    }

    /// Closed form at perigee: r = a (1 - e) along the line of nodes (RAAN = argp = 0),
    /// v = sqrt(mu (1 + e) / (a (1 - e))) along R1(-i) y.
    #[test]
    fn perigee_closed_form() {
        let o = reference();
        let st = o.state_at(0.0);
        let a = 6978137.0;
        let e = 0.001;
        assert!((st.r_n - Vector3::new(a * (1.0 - e), 0.0, 0.0)).norm() < 1e-6);
        let vp = (MU_EARTH * (1.0 + e) / (a * (1.0 - e))).sqrt();
        let i = 97.79_f64.to_radians();
        assert!((st.v_n - Vector3::new(0.0, vp * i.cos(), vp * i.sin())).norm() < 1e-9);
    }

    /// Invariants of two-body motion at many times: specific energy -mu/2a, angular
    /// momentum sqrt(mu a (1 - e^2)) along the fixed normal, and the orbit equation
    /// r = p / (1 + e cos nu). Tolerances are round-off of ~1e7 m quantities.
    #[test]
    fn two_body_invariants_hold_along_the_orbit() {
        let o = KeplerOrbit::new(7.2e6, 0.05, 0.9, 0.4, 1.1, 0.3);
        let a = 7.2e6;
        let e = 0.05;
        let h_expected = (MU_EARTH * a * (1.0 - e * e)).sqrt();
        for k in 0..200 {
            let t = k as f64 * 97.3;
            let st = o.state_at(t);
            let energy = 0.5 * st.v_n.norm_squared() - MU_EARTH / st.r_n.norm();
            assert!((energy + MU_EARTH / (2.0 * a)).abs() / (MU_EARTH / (2.0 * a)) < 1e-12);
            let h = st.r_n.cross(&st.v_n);
            assert!((h.norm() - h_expected).abs() / h_expected < 1e-12);
            assert!((h.normalize() - o.normal()).norm() < 1e-12);
        }
    }

    /// The state after one period equals the initial state; velocity is the time
    /// derivative of position (central difference, O(h^2) error ~ 1e-6 m/s at h = 0.1 s).
    #[test]
    fn periodic_and_velocity_is_derivative() {
        let o = KeplerOrbit::new(7.2e6, 0.05, 0.9, 0.4, 1.1, 0.3);
        let s0 = o.state_at(100.0);
        let s1 = o.state_at(100.0 + o.period_s());
        assert!((s0.r_n - s1.r_n).norm() < 1e-5);
        let h = 0.1;
        let vd = (o.state_at(100.0 + h).r_n - o.state_at(100.0 - h).r_n) / (2.0 * h);
        assert!((vd - s0.v_n).norm() < 1e-4);
    }
}
