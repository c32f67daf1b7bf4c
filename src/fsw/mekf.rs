//! Multiplicative extended Kalman filter (MEKF) for the attitude and the gyro bias
//! (Lefferts, Markley & Shuster, "Kalman filtering for spacecraft attitude estimation",
//! JGCD 5(5), 1982; Markley & Crassidis, "Fundamentals of Spacecraft Attitude
//! Determination and Control", 2014, sec. 6.2, table 6.3).
//!
//! **State.** The filter carries the estimate `q_hat` (q_BN, scalar last) and the gyro
//! bias estimate `beta_hat` (rad/s, body frame); its 6-state error is
//!
//! ```text
//! x = [dtheta; dbeta],   q_true = dq(dtheta) (x) q_hat,   A_true = A(dq) A_hat ~ (I - [dtheta x]) A_hat
//!                        dbeta = beta_true - beta_hat
//! ```
//!
//! with `dtheta` the small rotation vector of the error **in the body frame** (Shuster's
//! product, [`crate::frames::quat_compose`]) and `P = E[x x^T]`.
//!
//! **Gyro model** (M&C eq. 6.58, the simulator's gyro of docs/models.md sec. 10):
//! `w_m = w + beta + eta_v`, `beta' = eta_u`, with the angle random walk `sigma_n`
//! (rad/s/sqrt(Hz), the density of `eta_v`) and the rate random walk `sigma_b`
//! (rad/s^2/sqrt(Hz), of `eta_u`). With `w_hat = w_m - beta_hat` the error obeys
//! `dtheta' = -[w_hat x] dtheta - dbeta - eta_v`, `dbeta' = eta_u`.
//!
//! **Propagation** over `dt` at a constant corrected rate `w_hat` ([`transition`],
//! [`process_noise`]):
//!
//! ```text
//! q_hat <- Theta(w_hat, dt) q_hat                             (exact for constant w_hat, M&C eq. 3.17)
//! P     <- Phi P Phi^T + Q
//! Phi   = [[Phi11, Phi12], [0, I]]                            (M&C eq. 6.83, closed form)
//!   Phi11 = I - [w x] sin(w dt)/w + [w x]^2 (1 - cos(w dt))/w^2
//!   Phi12 = [w x] (1 - cos(w dt))/w^2 - I dt - [w x]^2 (w dt - sin(w dt))/w^3
//! Q     = [[(sigma_n^2 dt + sigma_b^2 dt^3/3) I, -(sigma_b^2 dt^2/2) I],
//!          [-(sigma_b^2 dt^2/2) I,               sigma_b^2 dt I]]   (M&C eq. 6.93, exact at w = 0)
//! ```
//!
//! **Vector update** (M&C table 6.3) of a unit measurement `b_m` of a known unit reference
//! `r_N`, `b_m = A(q) r_N + v`, `v ~ N(0, sigma^2 I3)` (sigma per axis, rad):
//!
//! ```text
//! b_hat = A(q_hat) r_N,   H = [[b_hat x], 0_3]                (b = b_hat + [b_hat x] dtheta)
//! K = P H^T (H P H^T + sigma^2 I)^-1,   x_hat = K (b_m - b_hat)
//! P <- (I - K H) P (I - K H)^T + sigma^2 K K^T               (Joseph form), then (P + P^T)/2
//! q_hat <- normalize([dtheta_hat/2; 1] (x) q_hat),   beta_hat <- beta_hat + dbeta_hat   (reset)
//! ```
//!
//! The component of the residual along `b_hat` carries no information (`b_hat^T H = 0`);
//! with `sigma^2 I3` it only enters `S` and is harmless. Several vectors of one cycle are
//! processed one after another, each after the previous one's reset (sequential updates,
//! M&C sec. 6.2.2), which for uncorrelated vectors is the batch update to first order.
//! The reset leaves `P` unchanged (its effect is of second order, M&C sec. 6.2.1).

use crate::frames::{Propagator, Quat, attitude_matrix, quat_compose, quat_conjugate, skew};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Process noise of the gyro: angle and rate random walk densities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroNoise {
    /// Angle random walk, rad/s/sqrt(Hz).
    pub sigma_n: f64,
    /// Rate random walk, rad/s^2/sqrt(Hz).
    pub sigma_b: f64,
}

/// The filter's state: estimate, bias estimate and the 6-state error covariance
/// (`[dtheta (rad, body frame); dbeta (rad/s)]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mekf {
    pub q: Quat,
    pub bias: Vector3<f64>,
    pub p: Matrix6<f64>,
}

/// The state-transition matrix `Phi` of the error over `dt` at the corrected rate `w`
/// (M&C eq. 6.83). Below `|w| dt = 1e-3` the trigonometric ratios take their series to
/// the next term (relative error below 1e-13).
pub fn transition(w: &Vector3<f64>, dt: f64) -> Matrix6<f64> {
    let wn = w.norm();
    let x = wn * dt;
    // s1 = sin(x)/w, c1 = (1 - cos x)/w^2, c2 = (x - sin x)/w^3.
    let (s1, c1, c2) = if x < 1e-3 {
        let x2 = x * x;
        (
            dt * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)),
            dt * dt * (0.5 - x2 / 24.0 * (1.0 - x2 / 30.0)),
            dt * dt * dt * (1.0 / 6.0 - x2 / 120.0 * (1.0 - x2 / 42.0)),
        )
    } else {
        let (s, c) = x.sin_cos();
        (s / wn, (1.0 - c) / (wn * wn), (x - s) / (wn * wn * wn))
    };
    let wx = skew(w);
    let wx2 = wx * wx;
    let i3 = Matrix3::identity();
    let phi11 = i3 - wx * s1 + wx2 * c1;
    let phi12 = wx * c1 - i3 * dt - wx2 * c2;
    let mut phi = Matrix6::identity();
    phi.fixed_view_mut::<3, 3>(0, 0).copy_from(&phi11);
    phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&phi12);
    phi
}

/// The discrete process noise over `dt` (M&C eq. 6.93; exact for `w = 0`).
pub fn process_noise(noise: &GyroNoise, dt: f64) -> Matrix6<f64> {
    let (vn, vb) = (noise.sigma_n * noise.sigma_n, noise.sigma_b * noise.sigma_b);
    let i3 = Matrix3::identity();
    let mut q = Matrix6::zeros();
    q.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(i3 * (vn * dt + vb * dt * dt * dt / 3.0)));
    q.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(i3 * (-0.5 * vb * dt * dt)));
    q.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(i3 * (-0.5 * vb * dt * dt)));
    q.fixed_view_mut::<3, 3>(3, 3).copy_from(&(i3 * (vb * dt)));
    q
}

/// The small-angle error `dtheta` (rad, body frame) of the estimate `q_est` against the
/// truth `q_true` in the filter's convention `q_true = dq (x) q_est`: `2 dq_13` with the
/// sign of `dq` taken so that `dq4 >= 0` (the shorter rotation).
pub fn attitude_error(q_true: &Quat, q_est: &Quat) -> Vector3<f64> {
    let dq = quat_compose(q_true, &quat_conjugate(q_est));
    let s = if dq[3] < 0.0 { -2.0 } else { 2.0 };
    Vector3::new(dq[0], dq[1], dq[2]) * s
}

/// `P` made exactly symmetric: `(P + P^T) / 2`.
fn symmetrise(p: &Matrix6<f64>) -> Matrix6<f64> {
    (p + p.transpose()) * 0.5
}

impl Mekf {
    /// The filter initialised at `q0` and `bias0` with the block-diagonal covariance
    /// `diag(sigma_att^2 I3, sigma_bias^2 I3)` (rad, rad/s).
    pub fn new(q0: Quat, bias0: Vector3<f64>, sigma_att: f64, sigma_bias: f64) -> Self {
        let mut p = Matrix6::zeros();
        for i in 0..3 {
            p[(i, i)] = sigma_att * sigma_att;
            p[(i + 3, i + 3)] = sigma_bias * sigma_bias;
        }
        Self {
            q: q0 * (1.0 / q0.norm()),
            bias: bias0,
            p,
        }
    }

    /// The bias-corrected rate `w_m - beta_hat`, rad/s.
    pub fn rate(&self, w_meas: &Vector3<f64>) -> Vector3<f64> {
        w_meas - self.bias
    }

    /// Propagates the estimate and the covariance over `dt` at the measured rate `w_meas`
    /// (held constant over the interval; the flight software passes the mean of the
    /// samples at its ends).
    pub fn propagate(&mut self, w_meas: &Vector3<f64>, dt: f64, noise: &GyroNoise) {
        let w = self.rate(w_meas);
        self.q = Propagator::new(&w, dt).apply(&self.q);
        let phi = transition(&w, dt);
        self.p = symmetrise(&(phi * self.p * phi.transpose() + process_noise(noise, dt)));
    }

    /// One vector update: the measured body direction `b_meas` of the inertial direction
    /// `r_n` (both normalised here) with the per-axis sigma `sigma_rad`; the error is reset
    /// into the estimate. Returns the estimated error state `[dtheta; dbeta]` that was
    /// applied, or None (nothing changed) for a zero or non-finite vector or a singular
    /// innovation covariance.
    pub fn update_vector(
        &mut self,
        b_meas: &Vector3<f64>,
        r_n: &Vector3<f64>,
        sigma_rad: f64,
    ) -> Option<Vector6<f64>> {
        let (nb, nr) = (b_meas.norm(), r_n.norm());
        if !(nb > 0.0 && nr > 0.0 && nb.is_finite() && nr.is_finite() && sigma_rad > 0.0) {
            return None;
        }
        let b_m = b_meas / nb;
        let b_hat = attitude_matrix(&self.q) * (r_n / nr);
        let mut h = nalgebra::Matrix3x6::zeros();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&b_hat));
        let r = Matrix3::identity() * (sigma_rad * sigma_rad);
        let s = h * self.p * h.transpose() + r;
        let s_inv = s.try_inverse()?;
        let k = self.p * h.transpose() * s_inv;
        let dx = k * (b_m - b_hat);
        if !dx.iter().all(|v| v.is_finite()) {
            return None;
        }
        let ikh = Matrix6::identity() - k * h;
        self.p = symmetrise(&(ikh * self.p * ikh.transpose() + k * r * k.transpose()));
        self.reset(&dx);
        Some(dx)
    }

    /// The reset: the estimated attitude error into the quaternion (multiplicative,
    /// renormalised), the bias error into the bias.
    fn reset(&mut self, dx: &Vector6<f64>) {
        let dq = Quat::new(0.5 * dx[0], 0.5 * dx[1], 0.5 * dx[2], 1.0);
        let q = quat_compose(&dq, &self.q);
        self.q = q * (1.0 / q.norm());
        self.bias += Vector3::new(dx[3], dx[4], dx[5]);
    }

    /// 1-sigma of the attitude error per body axis, rad.
    pub fn attitude_sigma(&self) -> Vector3<f64> {
        Vector3::new(self.p[(0, 0)], self.p[(1, 1)], self.p[(2, 2)]).map(f64::sqrt)
    }

    /// 1-sigma of the bias error per body axis, rad/s.
    pub fn bias_sigma(&self) -> Vector3<f64> {
        Vector3::new(self.p[(3, 3)], self.p[(4, 4)], self.p[(5, 5)]).map(f64::sqrt)
    }

    /// The error state against the truth, `[dtheta; beta_true - beta_hat]`.
    pub fn error_state(&self, q_true: &Quat, bias_true: &Vector3<f64>) -> Vector6<f64> {
        let d = attitude_error(q_true, &self.q);
        let db = bias_true - self.bias;
        Vector6::new(d.x, d.y, d.z, db.x, db.y, db.z)
    }

    /// The normalised estimation error squared `x^T P^-1 x` of the error state against
    /// the truth (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4); NaN if `P` is singular.
    pub fn nees(&self, q_true: &Quat, bias_true: &Vector3<f64>) -> f64 {
        let x = self.error_state(q_true, bias_true);
        match self.p.cholesky() {
            Some(c) => x.dot(&c.solve(&x)),
            None => f64::NAN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{attitude_error_angle, quat_from_axis_angle, quat_propagate};
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// Hand-worked single update: estimate at the identity, the truth turned by `eps`
    /// about z, one measurement of r = x. With `P = diag(pa^2 I, pb^2 I)` plus a
    /// cross-covariance `c` between the z attitude and the z bias, `b_hat = x`,
    /// `H = [[x x], 0]`, the residual is `y = normalize(1, -eps, 0) - x` and only its y
    /// component is informative: the scalar Kalman update about z,
    /// `dtheta_z = pa^2/(pa^2 + s^2) (-y_y)`, `dbeta_z = c/(pa^2 + s^2) (-y_y)`,
    /// `P_zz = pa^2 s^2/(pa^2 + s^2)`, `P_bz = pb^2 - c^2/(pa^2 + s^2)`, and x untouched.
    /// Tolerance 1e-15 relative: the closed form takes the same residual, so only
    /// round-off differs.
    #[test]
    fn single_update_matches_the_closed_form() {
        let (pa, pb, c, s, eps) = (0.01_f64, 1e-4_f64, 2e-7_f64, 0.002_f64, 3e-3_f64);
        let mut f = Mekf::new(Quat::new(0.0, 0.0, 0.0, 1.0), Vector3::zeros(), pa, pb);
        f.p[(2, 5)] = c;
        f.p[(5, 2)] = c;
        let q_true = quat_from_axis_angle(&Vector3::z(), eps);
        let r = Vector3::x();
        let b = attitude_matrix(&q_true) * r;
        let y_y = b.y; // b_hat = (1, 0, 0)
        let dx = f.update_vector(&b, &r, s).unwrap();
        let d = pa * pa + s * s;
        let close = |a: f64, b: f64, what: &str| {
            assert!(
                (a - b).abs() <= 1e-15 * b.abs().max(1e-30),
                "{what}: {a} vs {b}"
            );
        };
        close(dx[2], pa * pa / d * (-y_y), "dtheta_z");
        close(dx[5], c / d * (-y_y), "dbeta_z");
        assert!(dx[0].abs() < 1e-20 && dx[3].abs() < 1e-20);
        close(f.p[(2, 2)], pa * pa * s * s / d, "P_zz");
        close(f.p[(1, 1)], pa * pa * s * s / d, "P_yy");
        close(f.p[(5, 5)], pb * pb - c * c / d, "P_bz");
        close(f.p[(0, 0)], pa * pa, "P_xx (unobservable about r)");
        // Reset: the estimate turned by dtheta_z about z (multiplicative, renormalised).
        let want = quat_from_axis_angle(&Vector3::z(), 2.0 * (0.5 * dx[2]).atan());
        assert!(attitude_error_angle(&f.q, &want) < 1e-15);
        assert!((f.q.norm() - 1.0).abs() < 1e-15);
    }

    /// Phi is the exponential of F dt, `F = [[-[w x], -I], [0, 0]]`: checked against the
    /// Richardson extrapolation of Euler products of `I + F h` with 50 000 and 100 000
    /// steps (error O(h^2) ~ 1e-10 here; tolerance 1e-9), for a turn of 0.3 rad (the
    /// closed form) and of 0.9e-3 rad (the series branch).
    #[test]
    fn transition_is_the_exponential() {
        let dt = 0.5;
        for w in [
            Vector3::new(0.3, -0.2, 0.5),
            Vector3::new(0.3, -0.2, 0.5) * (0.9e-3 / (0.5 * 0.6164414)),
        ] {
            let mut f = Matrix6::zeros();
            f.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&w)));
            f.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(-Matrix3::<f64>::identity()));
            let euler = |n: usize| {
                let step = Matrix6::identity() + f * (dt / n as f64);
                let mut e = Matrix6::identity();
                for _ in 0..n {
                    e = step * e;
                }
                e
            };
            let rich = euler(100_000) * 2.0 - euler(50_000);
            let d = (transition(&w, dt) - rich).amax();
            assert!(d < 1e-9, "|w| dt = {}: {d}", w.norm() * dt);
        }
    }

    fn synthetic_run(
        seed: u64,
        bias_true0: Vector3<f64>,
        noise: Option<(GyroNoise, f64)>,
        steps: usize,
    ) -> (Mekf, Vec<f64>, Quat, Vector3<f64>) {
        // Known rotation: a coning motion, body rate w(t) = [0.02 cos, 0.02 sin, 0.01].
        let dt = 0.1;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n3 =
            |rng: &mut rand_chacha::ChaCha8Rng| Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let refs = [
            Vector3::new(1.0, 0.2, 0.1).normalize(),
            Vector3::new(-0.1, 1.0, 0.4).normalize(),
        ];
        let mut q_true = quat_from_axis_angle(&Vector3::new(1.0, 2.0, 3.0), 0.7);
        let mut bias = bias_true0;
        let (gn, sig) = noise.unwrap_or((
            GyroNoise {
                sigma_n: 1e-7,
                sigma_b: 1e-9,
            },
            1e-6,
        ));
        let mut f = Mekf::new(
            quat_compose(&quat_from_axis_angle(&Vector3::y(), 0.01), &q_true),
            Vector3::zeros(),
            0.02,
            if noise.is_some() { 1e-3 } else { 1e-4 },
        );
        let mut nees = Vec::new();
        for k in 0..steps {
            let t = k as f64 * dt;
            // Truth over dt at the mid-interval rate (the truth's own rate is smooth; the
            // filter sees the same mid-interval rate plus bias and noise).
            let tm = t + 0.5 * dt;
            let wm = Vector3::new(0.02 * (0.01 * tm).cos(), 0.02 * (0.01 * tm).sin(), 0.01);
            q_true = quat_propagate(&q_true, &wm, dt);
            let mut w_meas = wm + bias;
            if noise.is_some() {
                w_meas += n3(&mut rng) * (gn.sigma_n / dt.sqrt());
                bias += n3(&mut rng) * (gn.sigma_b * dt.sqrt());
            }
            f.propagate(&w_meas, dt, &gn);
            for r in &refs {
                let mut b = attitude_matrix(&q_true) * r;
                if noise.is_some() {
                    b += n3(&mut rng) * sig;
                }
                f.update_vector(&b, r, sig).unwrap();
            }
            nees.push(f.nees(&q_true, &bias));
        }
        (f, nees, q_true, bias)
    }

    /// Noiseless measurements and gyro with zero bias: after a 0.57 deg initial error the
    /// filter tracks the known rotation to 1e-6 rad (the brief's bound; the filter's
    /// floor sigmas 1e-6 rad and the exact propagation leave round-off and the floor).
    #[test]
    fn noiseless_tracks_the_truth() {
        let (f, _, q_true, _) = synthetic_run(1, Vector3::zeros(), None, 3000);
        let e = attitude_error_angle(&f.q, &q_true);
        assert!(e < 1e-6, "error {e} rad");
        assert!(f.bias.norm() < 1e-7, "{}", f.bias.norm());
    }

    /// Covariance symmetric positive definite over 20 000 noisy steps (two vectors per
    /// step), and the bias converges: its error under 3 sigma per axis at the end with
    /// a 3e-4 rad/s true bias (one run, so 3 sigma per axis holds with probability 0.992).
    #[test]
    fn covariance_stays_symmetric_positive_definite() {
        let gn = GyroNoise {
            sigma_n: 3e-4,
            sigma_b: 3e-6,
        };
        let b0 = Vector3::new(3e-4, -2e-4, 1e-4);
        let (f, nees, q_true, bias) = synthetic_run(2, b0, Some((gn, 2e-3)), 20_000);
        assert_eq!(f.p, f.p.transpose());
        let eig = f.p.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "{eig}");
        assert!(nees.iter().all(|v| v.is_finite()));
        let db = bias - f.bias;
        let sb = f.bias_sigma();
        for i in 0..3 {
            assert!(
                db[i].abs() < 3.0 * sb[i],
                "axis {i}: {} vs {}",
                db[i],
                sb[i]
            );
        }
        let e = f.error_state(&q_true, &bias);
        let sa = f.attitude_sigma();
        for i in 0..3 {
            assert!(e[i].abs() < 4.0 * sa[i]);
        }
        // Mean NEES over the last 10 000 steps near 6 (dof): the samples are correlated,
        // so only a loose band, [4, 8].
        let m = nees[10_000..].iter().sum::<f64>() / 10_000.0;
        assert!((4.0..8.0).contains(&m), "mean NEES {m}");
    }
}
