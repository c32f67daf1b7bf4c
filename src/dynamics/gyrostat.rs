//! Gyrostat dynamics and quaternion kinematics, integrated with fixed-step RK4
//! (seed 2.1.2, eqs. 7, 28-29).
//!
//! ```text
//! I dw/dt + w x (I w + A h_r) + A dh_r/dt = T_ext
//! dq/dt   = 1/2 Omega(w) q                          (q_BN scalar last)
//! dh_r/dt = wheel torque command (held over the step)
//! ```
//! `A` (3 x 4) holds the wheel spin axes in B as columns; an absent fourth wheel is a
//! zero column. The external torque is a function of the stage's attitude and rate, so
//! every attitude-dependent torque is recomputed at each RK4 stage (reference scenario,
//! "Environment"). The quaternion is renormalised after each step.

use crate::frames::{Quat, quat_derivative};
use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};

/// The integrated state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Attitude q_BN, scalar last.
    pub q: Quat,
    /// Body rate of B relative to N, in B, rad/s.
    pub w: Vector3<f64>,
    /// Wheel momenta about their spin axes, N m s.
    pub h: Vector4<f64>,
}

/// Time derivative of the state.
#[derive(Debug, Clone, Copy)]
struct Deriv {
    q: Quat,
    w: Vector3<f64>,
    h: Vector4<f64>,
}

/// Mass and wheel properties the dynamics needs.
#[derive(Debug, Clone, Copy)]
pub struct Plant<'a> {
    pub inertia: &'a Matrix3<f64>,
    pub inertia_inv: &'a Matrix3<f64>,
    pub wheel_axes: &'a Matrix3x4<f64>,
}

/// Body angular acceleration of the gyrostat for external torque `t_ext` and wheel
/// torque `h_dot` (seed eq. 29 solved for dw/dt).
#[inline]
pub fn angular_acceleration(
    plant: &Plant,
    w: &Vector3<f64>,
    h: &Vector4<f64>,
    h_dot: &Vector4<f64>,
    t_ext: &Vector3<f64>,
) -> Vector3<f64> {
    let h_body = plant.inertia * w + plant.wheel_axes * h;
    plant.inertia_inv * (t_ext - w.cross(&h_body) - plant.wheel_axes * h_dot)
}

/// The state derivative; `idle` says that every wheel momentum and torque is zero over
/// the step (all of detumbling), where the wheel terms are exactly zero and skipped.
#[inline]
fn deriv<F: FnMut(&Quat, &Vector3<f64>) -> Vector3<f64>>(
    plant: &Plant,
    s: &State,
    h_dot: &Vector4<f64>,
    idle: bool,
    torque: &mut F,
) -> Deriv {
    let t = torque(&s.q, &s.w);
    let w_dot = if idle {
        plant.inertia_inv * (t - s.w.cross(&(plant.inertia * s.w)))
    } else {
        angular_acceleration(plant, &s.w, &s.h, h_dot, &t)
    };
    Deriv {
        q: quat_derivative(&s.q, &s.w),
        w: w_dot,
        h: *h_dot,
    }
}

#[inline]
fn advance(s: &State, d: &Deriv, dt: f64) -> State {
    State {
        q: s.q + d.q * dt,
        w: s.w + d.w * dt,
        h: s.h + d.h * dt,
    }
}

/// One classical RK4 step of length `dt`. `torque(q, w)` returns the total external
/// torque (disturbances + magnetorquers) for a stage's attitude and rate. The returned
/// quaternion is renormalised; the norm before renormalisation is returned too so that
/// the caller can watch for numerical trouble.
pub fn rk4_step<F: FnMut(&Quat, &Vector3<f64>) -> Vector3<f64>>(
    plant: &Plant,
    s: &State,
    h_dot: &Vector4<f64>,
    dt: f64,
    mut torque: F,
) -> (State, f64) {
    let idle = *h_dot == Vector4::zeros() && s.h == Vector4::zeros();
    let k1 = deriv(plant, s, h_dot, idle, &mut torque);
    let k2 = deriv(plant, &advance(s, &k1, 0.5 * dt), h_dot, idle, &mut torque);
    let k3 = deriv(plant, &advance(s, &k2, 0.5 * dt), h_dot, idle, &mut torque);
    let k4 = deriv(plant, &advance(s, &k3, dt), h_dot, idle, &mut torque);
    let c = dt / 6.0;
    let mut out = State {
        q: s.q + (k1.q + k2.q * 2.0 + k3.q * 2.0 + k4.q) * c,
        w: s.w + (k1.w + k2.w * 2.0 + k3.w * 2.0 + k4.w) * c,
        h: s.h + (k1.h + k2.h * 2.0 + k3.h * 2.0 + k4.h) * c,
    };
    let norm = out.q.norm();
    out.q /= norm;
    (out, norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{attitude_matrix, quat_identity};

    const I_REF: [f64; 3] = [0.0975, 0.0750, 0.0375];

    fn plant_parts() -> (Matrix3<f64>, Matrix3<f64>, Matrix3x4<f64>) {
        let i = Matrix3::from_diagonal(&Vector3::from(I_REF));
        let mut a = Matrix3x4::zeros();
        a.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        (i, i.try_inverse().unwrap(), a)
    }

    /// Torque-free rigid body for `t_end` s at step `dt` from rate `w0`; returns the
    /// relative drifts of inertial angular momentum and kinetic energy and the largest
    /// deviation of |q| from 1 before renormalisation.
    fn torque_free(w0: Vector3<f64>, dt: f64, t_end: f64) -> (f64, f64, f64) {
        let (i, ii, a) = plant_parts();
        let plant = Plant {
            inertia: &i,
            inertia_inv: &ii,
            wheel_axes: &a,
        };
        let mut s = State {
            q: quat_identity(),
            w: w0,
            h: Vector4::zeros(),
        };
        let h_n0 = attitude_matrix(&s.q).transpose() * (i * s.w);
        let e0 = 0.5 * s.w.dot(&(i * s.w));
        let n = (t_end / dt).round() as usize;
        let mut max_norm_dev: f64 = 0.0;
        for _ in 0..n {
            let (next, norm) = rk4_step(&plant, &s, &Vector4::zeros(), dt, |_, _| Vector3::zeros());
            max_norm_dev = max_norm_dev.max((norm - 1.0).abs());
            s = next;
        }
        let h_n = attitude_matrix(&s.q).transpose() * (i * s.w);
        let e = 0.5 * s.w.dot(&(i * s.w));
        (
            (h_n - h_n0).norm() / h_n0.norm(),
            (e - e0).abs() / e0,
            max_norm_dev,
        )
    }

    fn axis111(rate_deg_s: f64) -> Vector3<f64> {
        Vector3::new(1.0, 1.0, 1.0).normalize() * rate_deg_s.to_radians()
    }

    /// Contract: torque-free motion over one orbit (5801.3 s) at 0.1 s from 10 deg/s
    /// conserves inertial angular momentum and kinetic energy to 1e-9 relative. RK4's
    /// local error is O((w dt)^5): at 10 deg/s, w dt = 0.017 rad and the accumulated
    /// drift over 58 013 steps is of order 1e-10.
    #[test]
    fn torque_free_conserves_momentum_and_energy_at_10_deg_s() {
        let (dh, de, dq) = torque_free(axis111(10.0), 0.1, 5801.3);
        assert!(dh < 1e-9, "momentum drift {dh:e}");
        assert!(de < 1e-9, "energy drift {de:e}");
        // Quaternion stays unit: each step's norm error is O(dt^5) before renormalising.
        assert!(dq < 1e-10, "norm deviation {dq:e}");
    }

    /// The drift grows steeply with rate (contract: about 1e-8 at 20 deg/s and 5e-7 at
    /// 40 deg/s) and RK4 is fourth order globally: halving the step divides the error by
    /// 2^4 = 16 to 2^5 = 32 (local fifth-order terms dominate for this drift). We check
    /// the ratio lies in [12, 40] and the 40 deg/s drift stays below 2e-6.
    #[test]
    fn rk4_error_order_and_growth_with_rate() {
        let (dh20, _, _) = torque_free(axis111(20.0), 0.1, 5801.3);
        let (dh40, _, _) = torque_free(axis111(40.0), 0.1, 5801.3);
        assert!(dh20 < 5e-8, "{dh20:e}");
        assert!(dh40 < 2e-6 && dh40 > dh20, "{dh40:e}");
        let (_, de_a, _) = torque_free(axis111(40.0), 0.1, 5801.3);
        let (_, de_b, _) = torque_free(axis111(40.0), 0.05, 5801.3);
        let ratio = de_a / de_b;
        assert!((12.0..=40.0).contains(&ratio), "step-halving ratio {ratio}");
    }

    /// With a constant external torque about a principal axis and no initial rate, the
    /// body spins up linearly: w = T t / I (hand case; RK4 is exact for linear w, and the
    /// gyroscopic term w x I w vanishes for rotation about a principal axis).
    #[test]
    fn constant_torque_spin_up() {
        let (i, ii, a) = plant_parts();
        let plant = Plant {
            inertia: &i,
            inertia_inv: &ii,
            wheel_axes: &a,
        };
        let mut s = State {
            q: quat_identity(),
            w: Vector3::zeros(),
            h: Vector4::zeros(),
        };
        let t = Vector3::new(0.0, 0.0, 1e-4);
        for _ in 0..100 {
            s = rk4_step(&plant, &s, &Vector4::zeros(), 0.1, |_, _| t).0;
        }
        assert!((s.w.z - 1e-4 * 10.0 / 0.0375).abs() < 1e-14);
        assert!(s.w.x.abs() < 1e-18 && s.w.y.abs() < 1e-18);
    }

    /// Wheels exchange momentum: with no external torque the total inertial angular
    /// momentum I w + A h (rotated to N) is conserved while the wheels spin up. The body
    /// stays below ~3 deg/s here, where RK4's drift over 300 steps is ~1e-12; 1e-10 allows
    /// for it while any modelling error (a missing w x A h term) shows at 1e-3.
    #[test]
    fn wheel_momentum_exchange_conserves_total() {
        let (i, ii, a) = plant_parts();
        let plant = Plant {
            inertia: &i,
            inertia_inv: &ii,
            wheel_axes: &a,
        };
        let mut s = State {
            q: quat_identity(),
            w: axis111(2.0),
            h: Vector4::zeros(),
        };
        let total = |s: &State| attitude_matrix(&s.q).transpose() * (i * s.w + a * s.h);
        let h0 = total(&s);
        let hd = Vector4::new(1e-5, -2e-5, 0.5e-5, 0.0);
        for _ in 0..300 {
            s = rk4_step(&plant, &s, &hd, 0.1, |_, _| Vector3::zeros()).0;
        }
        assert!((s.h - hd * 30.0).norm() < 1e-15);
        assert!((total(&s) - h0).norm() / h0.norm() < 1e-10);
    }
}
