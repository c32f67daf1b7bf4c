//! Actuators (seed 2.3.5, 2.3.6, 3.2; reference scenario "Actuators").
//!
//! - Magnetorquers: three orthogonal rods along x, y, z; the applied dipole is the command
//!   clamped to each rod's limit (0.31, 0.31, 0.34 A m^2 by default); torque `m x b_B`.
//!   Duty cycled (`actuators.magnetorquer.duty_cycle` d < 1), the coils are off for a
//!   window of (1 - d) of each flight-software cycle in which the magnetometer is read; the
//!   applied dipole is then d times the clamped command, its mean over the cycle (the
//!   cycle, 0.1 s, is short against the attitude motion, so the mean torque is what acts).
//! - Reaction wheels: three along x, y, z, optionally a fourth along (1, 1, 1)/sqrt(3).
//!   Each wheel's torque is clamped to its limit, then to what keeps its momentum within
//!   the momentum limit at the end of the step (the torque is held over the step, so
//!   `|h + h_dot dt| <= h_max` is exact).

use nalgebra::{Matrix3x4, Matrix4x3, Vector3, Vector4};

/// Three magnetorquers along the body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Magnetorquers {
    /// Per-axis dipole limits, A m^2.
    pub max_dipole_am2: Vector3<f64>,
    /// Fraction of each cycle the coils are on, (0, 1]: the applied dipole is the clamped
    /// command times it (its mean over the cycle).
    pub duty_cycle: f64,
}

impl Magnetorquers {
    /// Applied dipole for a command, and whether any rod was clamped.
    #[inline(always)]
    pub fn apply(&self, cmd: &Vector3<f64>) -> (Vector3<f64>, bool) {
        let mut out = *cmd;
        let mut sat = false;
        for i in 0..3 {
            let lim = self.max_dipole_am2[i];
            if out[i].abs() > lim {
                out[i] = lim.copysign(out[i]);
                sat = true;
            }
        }
        if self.duty_cycle != 1.0 {
            out *= self.duty_cycle;
        }
        (out, sat)
    }
}

/// A reaction-wheel assembly of three or four wheels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactionWheels {
    /// Spin axes in B as columns; an absent fourth wheel is a zero column.
    pub axes: Matrix3x4<f64>,
    /// Moore-Penrose pseudo-inverse of `axes` (4 x 3), A^+ = A^T (A A^T)^-1.
    pub pinv: Matrix4x3<f64>,
    pub count: usize,
    pub max_torque_nm: f64,
    pub max_momentum_nms: f64,
}

/// Result of applying a wheel torque command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelActuation {
    /// Wheel torques applied over the step (dh/dt), N m.
    pub h_dot: Vector4<f64>,
    pub torque_saturated: bool,
    pub momentum_saturated: bool,
}

impl ReactionWheels {
    /// The wheels of a scenario's `actuators.wheels` section.
    pub fn from_spec(w: &crate::scenario::WheelSpec) -> Self {
        Self::new(w.skewed_fourth, w.max_torque_nm, w.max_momentum_nms)
    }

    pub fn new(skewed_fourth: bool, max_torque_nm: f64, max_momentum_nms: f64) -> Self {
        let mut axes = Matrix3x4::zeros();
        for i in 0..3 {
            axes[(i, i)] = 1.0;
        }
        let count = if skewed_fourth {
            let s = 1.0 / 3f64.sqrt();
            axes.set_column(3, &Vector3::new(s, s, s));
            4
        } else {
            3
        };
        let aat = axes * axes.transpose();
        let pinv = axes.transpose() * aat.try_inverse().expect("wheel axes span 3-D space");
        Self {
            axes,
            pinv,
            count,
            max_torque_nm,
            max_momentum_nms,
        }
    }

    /// Clamps the commanded wheel torques for a step of `dt` from momenta `h`.
    #[inline(always)]
    pub fn apply(&self, cmd: &Vector4<f64>, h: &Vector4<f64>, dt: f64) -> WheelActuation {
        let mut out = Vector4::zeros();
        // Idle wheels (all of detumbling): nothing to clamp. The loop below gives the same.
        if cmd.iter().all(|c| *c == 0.0) && max_abs4(h) <= self.max_momentum_nms {
            return WheelActuation {
                h_dot: out,
                torque_saturated: false,
                momentum_saturated: false,
            };
        }
        let (mut ts, mut ms) = (false, false);
        for i in 0..self.count {
            let mut u = cmd[i];
            if u.abs() > self.max_torque_nm {
                u = self.max_torque_nm.copysign(u);
                ts = true;
            }
            let h_end = h[i] + u * dt;
            if h_end.abs() > self.max_momentum_nms {
                u = (self.max_momentum_nms.copysign(h_end) - h[i]) / dt;
                ms = true;
            }
            out[i] = u;
        }
        WheelActuation {
            h_dot: out,
            torque_saturated: ts,
            momentum_saturated: ms,
        }
    }
}

/// `max |h_i|`, the same value as nalgebra's `amax` (a maximum of absolute values does not
/// depend on the order it is taken in), written out: `amax` is a fold the compiler left as
/// a loop in the run loop.
#[inline(always)]
pub fn max_abs4(h: &Vector4<f64>) -> f64 {
    h[0].abs().max(h[1].abs()).max(h[2].abs().max(h[3].abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `max_abs4` is nalgebra's `amax` bit for bit, zeros of both signs included.
    #[test]
    fn max_abs4_is_amax() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let pick = [0.0, -0.0, 1e-300, -2.5, 57e-3, -57e-3];
        for _ in 0..20_000 {
            let h = Vector4::from_fn(|_, _| {
                if rng.random::<f64>() < 0.3 {
                    pick[rng.random_range(0..pick.len())]
                } else {
                    rng.random::<f64>() - 0.5
                }
            });
            assert_eq!(max_abs4(&h).to_bits(), h.amax().to_bits(), "{h:?}");
        }
    }

    #[test]
    fn magnetorquer_clamps_each_axis() {
        let mut m = Magnetorquers {
            max_dipole_am2: Vector3::new(0.31, 0.31, 0.34),
            duty_cycle: 1.0,
        };
        let (a, s) = m.apply(&Vector3::new(1.0, -0.2, -5.0));
        assert_eq!(a, Vector3::new(0.31, -0.2, -0.34));
        assert!(s);
        assert!(!m.apply(&Vector3::new(0.3, 0.0, 0.0)).1);
        // Duty cycled: the mean dipole over the cycle, clamped first (the limit is the
        // rod's while it is on).
        m.duty_cycle = 0.8;
        let (a, s) = m.apply(&Vector3::new(1.0, -0.2, -5.0));
        assert_eq!(a, Vector3::new(0.31 * 0.8, -0.2 * 0.8, -0.34 * 0.8));
        assert!(s);
    }

    /// The pseudo-inverse is a right inverse (A A^+ = I) for 3 and 4 wheels, and for four
    /// wheels it is the minimum-norm distribution: A^+ u is orthogonal to the null space
    /// of A, spanned by (1, 1, 1, -sqrt 3).
    #[test]
    fn pseudo_inverse_properties() {
        for four in [false, true] {
            let w = ReactionWheels::new(four, 4.5e-3, 57e-3);
            assert!((w.axes * w.pinv - nalgebra::Matrix3::identity()).norm() < 1e-14);
        }
        let w = ReactionWheels::new(true, 4.5e-3, 57e-3);
        let u = Vector3::new(1e-3, -2e-3, 0.5e-3);
        let null = Vector4::new(1.0, 1.0, 1.0, -3f64.sqrt());
        assert!((w.pinv * u).dot(&null).abs() < 1e-18);
    }

    /// Torque limit 4.5 mN m; momentum limit 57 mN m s reached exactly at the step end.
    #[test]
    fn wheel_saturation() {
        let w = ReactionWheels::new(false, 4.5e-3, 57e-3);
        let a = w.apply(&Vector4::new(1e-2, -1e-3, 0.0, 0.0), &Vector4::zeros(), 0.1);
        assert_eq!(a.h_dot[0], 4.5e-3);
        assert!(a.torque_saturated && !a.momentum_saturated);
        let a = w.apply(
            &Vector4::new(4e-3, 0.0, 0.0, 0.0),
            &Vector4::new(0.0567, 0.0, 0.0, 0.0),
            0.1,
        );
        assert!(a.momentum_saturated);
        assert!((0.0567 + a.h_dot[0] * 0.1 - 0.057).abs() < 1e-15);
        // The fourth channel stays zero with three wheels.
        let a = w.apply(&Vector4::new(0.0, 0.0, 0.0, 1.0), &Vector4::zeros(), 0.1);
        assert_eq!(a.h_dot[3], 0.0);
    }
}
