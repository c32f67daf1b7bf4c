//! Control laws (seed 4.2, 4.3; reference scenario "Control").
//!
//! **Detumbling** (seed 4.2): ideal torque `u = -k_d w_m`, dipole
//! `m_id = (b_m x u) / |b_m|^2` (so that `m_id x b = u - (u . b_hat) b_hat`, the part of
//! `u` a magnetorquer can make), saturated per axis (seed eq. 32) or scaled as a whole to
//! keep its direction. Default gain (Avanzini & Giulietti 2012, "Magnetic detumbling of a
//! rigid spacecraft", JGCD 35(4)): `k_d = 2 n (1 + sin xi_m) I_min`.
//!
//! **B-dot laws** (`control.detumble.law`), from the magnetometer alone (no gyro):
//!
//! - `bdot`, Avanzini & Giulietti's normalised form (2012, eq. 20):
//!   `m = -(k / |b|) d(b_hat)/dt`, `b_hat = b / |b|`, with the same gain rule. In a field
//!   frozen in inertial space `d(b_hat)/dt = -w x b_hat` in the body frame, so
//!   `m = (k / |b|) w x b_hat`, which is exactly the rate-feedback dipole
//!   `(b x (-k w)) / |b|^2`: the two laws differ only by how `d(b_hat)/dt` is obtained and
//!   by the field's own rotation along the orbit (about 2n), which B-dot takes for body
//!   rate; hence its limit cycle near twice the orbital rate (Avanzini & Giulietti, sec. V).
//! - `bdot_bang_bang`: `m_i = -m_max,i sign(d(b_hat)_i/dt)`, each rod off while
//!   `|d(b_hat)_i/dt|` is inside a dead band (Stickler & Alfriend 1976, "Elementary
//!   magnetic attitude control system", JSR 13(5); the sign of `d(b_hat)/dt` equals the
//!   sign of `db/dt` but for the slow change of `|b|` along the orbit, which the
//!   normalisation removes).
//!
//! `d(b_hat)/dt` comes from successive magnetometer samples, `(b_hat_k - b_hat_(k-1)) /
//! (t_k - t_(k-1))`, smoothed by a first-order low-pass of time constant tau
//! ([`BdotFilter`]).
//!
//! **Sun tracking** (seed 4.3, algorithm 2, eqs. 34-37): target frame x to the Sun,
//! z along `r_S x v_S`, y = z x x, `A_d = [x y z]^T`; `w_d` from `W = -dA_d/dt A_d^T`;
//! `A_err = A_BN A_d^T`, `w_e = w - A_err w_d`,
//! `u = -k1 w_e - k2 (A_err^T - A_err)^V + w x I w + I d/dt(A_err w_d)`,
//! wheels `dh/dt = -A^+ (u + w x A h)`.
//! `d/dt(A_err w_d) = -w x (A_err w_d) + A_err dw_d/dt`; the second term (of order
//! 1e-13 rad/s^2 for a Sun-pointing target) is neglected.

use crate::frames::vee;
pub use crate::scenario::{DetumbleLaw, DipoleSaturation, RateTerm};
use nalgebra::{Matrix3, Matrix3x4, Matrix4x3, Vector3, Vector4};

impl DetumbleLaw {
    /// Whether the law differentiates the magnetometer's field direction.
    pub fn uses_bdot(self) -> bool {
        !matches!(self, DetumbleLaw::RateFeedback)
    }
}

/// Derivative of the measured field direction from successive magnetometer samples,
/// smoothed by a first-order low-pass `tau y' + y = u` (backward Euler:
/// `y_k = y_(k-1) + dt / (tau + dt) (u_k - y_(k-1))`, with `u_k` the difference quotient;
/// the first quotient initialises `y`). The quotient is centred half a sample back, a lag
/// of `dt / 2 + tau` in all.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BdotFilter {
    /// Last sample's direction and time.
    last: Option<(Vector3<f64>, f64)>,
    /// Filtered `d(b_hat)/dt`, 1/s (None before two samples).
    pub rate: Option<Vector3<f64>>,
}

impl BdotFilter {
    /// Takes the magnetometer sample `b` (any unit) taken at `t`; a sample at the time of
    /// the last one (no new reading) or a zero field changes nothing.
    pub fn update(&mut self, b: &Vector3<f64>, t: f64, tau: f64) {
        let n = b.norm();
        if n == 0.0 {
            return;
        }
        let bh = b / n;
        match self.last {
            Some((_, t0)) if t <= t0 => {}
            Some((b0, t0)) => {
                let dt = t - t0;
                let u = (bh - b0) / dt;
                self.rate = Some(match self.rate {
                    Some(y) => y + (u - y) * (dt / (tau + dt)),
                    None => u,
                });
                self.last = Some((bh, t));
            }
            None => self.last = Some((bh, t)),
        }
    }
}

/// Dipole of the normalised B-dot law `m = -(k / |b|) d(b_hat)/dt`, saturated as
/// [`detumble_dipole`]'s, and whether it was saturated.
#[inline]
pub fn bdot_dipole(
    gain: f64,
    b_hat_rate: &Vector3<f64>,
    b_m: &Vector3<f64>,
    max_dipole: &Vector3<f64>,
    saturation: DipoleSaturation,
) -> (Vector3<f64>, bool) {
    let n = b_m.norm();
    if n == 0.0 {
        return (Vector3::zeros(), false);
    }
    saturate(-(gain / n) * b_hat_rate, max_dipole, saturation)
}

/// Dipole of the bang-bang B-dot law: `m_i = -m_max,i sign(d(b_hat)_i/dt)`, zero while
/// `|d(b_hat)_i/dt| <= dead_band` (1/s). It always sits at the limits: never "saturated".
#[inline]
pub fn bang_bang_dipole(
    b_hat_rate: &Vector3<f64>,
    max_dipole: &Vector3<f64>,
    dead_band: f64,
) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        let d = b_hat_rate[i];
        if d.abs() <= dead_band {
            0.0
        } else {
            -max_dipole[i].copysign(d)
        }
    })
}

/// Brings a dipole command within the rods' limits: unchanged when it is within them,
/// else clamped per axis or scaled as a whole.
#[inline(always)]
pub fn saturate(
    mut m: Vector3<f64>,
    max_dipole: &Vector3<f64>,
    saturation: DipoleSaturation,
) -> (Vector3<f64>, bool) {
    let ratio = (0..3)
        .map(|i| m[i].abs() / max_dipole[i])
        .fold(0.0, f64::max);
    if ratio <= 1.0 {
        return (m, false);
    }
    match saturation {
        DipoleSaturation::PerAxis => {
            for i in 0..3 {
                m[i] = m[i].clamp(-max_dipole[i], max_dipole[i]);
            }
        }
        DipoleSaturation::Scale => m /= ratio,
    }
    (m, true)
}

/// Default detumbling gain `k_d = 2 n (1 + sin xi_m) I_min` (N m s) for mean motion `n`,
/// geomagnetic inclination `xi_m` and smallest principal inertia.
pub fn default_detumble_gain(mean_motion: f64, xi_m: f64, i_min: f64) -> f64 {
    2.0 * mean_motion * (1.0 + xi_m.sin()) * i_min
}

/// Inclination of the orbit plane to the geomagnetic equator, folded into [0, pi/2]:
/// `xi_m = acos(h_N . p_N)` with `h_N` the orbit normal and `p_N` the dipole axis.
pub fn geomagnetic_inclination(orbit_normal_n: &Vector3<f64>, dipole_axis_n: &Vector3<f64>) -> f64 {
    let x = orbit_normal_n
        .normalize()
        .dot(&dipole_axis_n.normalize())
        .clamp(-1.0, 1.0)
        .acos();
    if x > std::f64::consts::FRAC_PI_2 {
        std::f64::consts::PI - x
    } else {
        x
    }
}

/// Commanded dipole of the detumbling law and whether it was saturated.
#[inline(always)]
pub fn detumble_dipole(
    gain: f64,
    w_m: &Vector3<f64>,
    b_m: &Vector3<f64>,
    max_dipole: &Vector3<f64>,
    saturation: DipoleSaturation,
) -> (Vector3<f64>, bool) {
    let b2 = b_m.norm_squared();
    if b2 == 0.0 {
        return (Vector3::zeros(), false);
    }
    let u = -gain * w_m;
    saturate(b_m.cross(&u) / b2, max_dipole, saturation)
}

/// Target attitude matrix `A_d` (rows x, y, z of the target frame in N) from the
/// spacecraft-to-Sun vector `r_s` and the Sun's velocity `v_s` (seed algorithm 2).
pub fn sun_target_attitude(r_s: &Vector3<f64>, v_s: &Vector3<f64>) -> Matrix3<f64> {
    let x = r_s.normalize();
    let z = r_s.cross(v_s).normalize();
    let y = z.cross(&x);
    Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()])
}

/// Target frame `A_d` and its rate `w_d` (target-frame components) from the
/// spacecraft-to-Sun vector `r_s`, the Sun's velocity `v_s` and their time derivatives,
/// with the frame's derivative written out instead of differenced (seed algorithm 2):
///
/// ```text
/// x = r_s/|r_s|,  x' = (r_s' - x (x . r_s')) / |r_s|
/// n = r_s x v_s,  n' = r_s' x v_s + r_s x v_s',  z = n/|n|,  z' = (n' - z (z . n')) / |n|
/// y = z x x,      y' = z' x x + z x x'
/// W = -A_d' A_d^T,  w_d = [-W23, W13, -W12] = [y' . z, -x' . z, x' . y]
/// ```
pub fn sun_target(
    r_s: &Vector3<f64>,
    r_s_dot: &Vector3<f64>,
    v_s: &Vector3<f64>,
    v_s_dot: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    let rn = r_s.norm();
    let x = r_s / rn;
    let x_dot = (r_s_dot - x * x.dot(r_s_dot)) / rn;
    let n = r_s.cross(v_s);
    let n_dot = r_s_dot.cross(v_s) + r_s.cross(v_s_dot);
    let nn = n.norm();
    let z = n / nn;
    let z_dot = (n_dot - z * z.dot(&n_dot)) / nn;
    let y = z.cross(&x);
    let y_dot = z_dot.cross(&x) + z.cross(&x_dot);
    let a_d = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    (
        a_d,
        Vector3::new(y_dot.dot(&z), -x_dot.dot(&z), x_dot.dot(&y)),
    )
}

/// Target rate `w_d` (target-frame components) from `A_d` at `t - h` and `t + h`:
/// `W = -dA_d/dt A_d^T` by central difference, `w_d = [-W23, W13, -W12]` (seed alg. 2).
pub fn target_rate(
    a_minus: &Matrix3<f64>,
    a_0: &Matrix3<f64>,
    a_plus: &Matrix3<f64>,
    h: f64,
) -> Vector3<f64> {
    let adot = (a_plus - a_minus) / (2.0 * h);
    let w = -adot * a_0.transpose();
    Vector3::new(-w[(1, 2)], w[(0, 2)], -w[(0, 1)])
}

/// Gains and form of the Sun-tracking law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingGains {
    pub k1: f64,
    pub k2: f64,
    pub rate_term: RateTerm,
}

/// Ideal tracking torque `u` (seed eq. 35 with the rate-term choice) from the estimated
/// attitude matrix `a_bn`, the target `a_d`, the estimated rate `w` and target rate `w_d`.
/// Returns `u` and the attitude error matrix `A_err`.
pub fn sun_tracking_torque(
    gains: &TrackingGains,
    inertia: &Matrix3<f64>,
    a_bn: &Matrix3<f64>,
    a_d: &Matrix3<f64>,
    w: &Vector3<f64>,
    w_d: &Vector3<f64>,
) -> Vector3<f64> {
    let a_err = a_bn * a_d.transpose();
    let w_d_b = a_err * w_d;
    let w_e = w - w_d_b;
    let rate = match gains.rate_term {
        RateTerm::Direct => w_e * gains.k1,
        RateTerm::InertiaWeighted => inertia * w_e * gains.k1,
    };
    let att = vee(&(a_err.transpose() - a_err)) * gains.k2;
    let dwd = -w.cross(&w_d_b);
    -rate - att + w.cross(&(inertia * w)) + inertia * dwd
}

/// Wheel torque command `dh/dt = -A^+ (u + w x A h)` (seed eq. 36).
pub fn wheel_command(
    pinv: &Matrix4x3<f64>,
    axes: &Matrix3x4<f64>,
    u: &Vector3<f64>,
    w: &Vector3<f64>,
    h: &Vector4<f64>,
) -> Vector4<f64> {
    -(pinv * (u + w.cross(&(axes * h))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{attitude_matrix, quat_from_axis_angle};

    /// Contract value: n = 2 pi / 5801.2318 s, xi_m = 89.755 deg, I_min = 0.0375 kg m^2
    /// give k_d = 1.6246e-4 N m s (to the 5 digits quoted).
    #[test]
    fn default_gain_matches_contract() {
        let n = std::f64::consts::TAU / 5801.2318;
        let k = default_detumble_gain(n, 89.755_f64.to_radians(), 0.0375);
        assert!((k - 1.6246e-4).abs() < 5e-9, "{k}");
    }

    #[test]
    fn inclination_is_folded() {
        let a = geomagnetic_inclination(&Vector3::z(), &Vector3::new(0.0, 0.1, -1.0));
        assert!((a - 0.1_f64.atan()).abs() < 1e-12);
    }

    /// The dipole's torque is the part of u perpendicular to b (unsaturated), and the
    /// per-axis clamp reproduces the reference dipole at t = 30 s of the reference run
    /// (m = [0.31, 0.0690096, -0.34] A m^2).
    #[test]
    fn detumble_dipole_torque_and_clamp() {
        let b = Vector3::new(2e-5, -1e-5, 3e-5);
        let w = Vector3::new(1e-3, 2e-3, -1e-3);
        let k = 1.6e-4;
        let big = Vector3::new(10.0, 10.0, 10.0);
        let (m, sat) = detumble_dipole(k, &w, &b, &big, DipoleSaturation::PerAxis);
        assert!(!sat);
        let u = -k * w;
        let bh = b.normalize();
        assert!((m.cross(&b) - (u - bh * u.dot(&bh))).norm() < 1e-20);
        let (ms, sat) = detumble_dipole(
            1.0,
            &w,
            &b,
            &Vector3::new(1e-3, 1e-3, 1e-3),
            DipoleSaturation::Scale,
        );
        assert!(sat && (ms.normalize() - m.normalize()).norm() < 1e-12);
        assert!((ms.amax() - 1e-3).abs() < 1e-15);
    }

    /// In a field frozen in inertial space, B-dot from two successive samples commands the
    /// rate-feedback dipole to first order in the sample interval h: the difference
    /// quotient is d(b_hat)/dt at t - h/2, where b_hat is turned from its value at t by
    /// |w| h / 2, so the relative gap is at most about |w| h / 2 (plus O((w h)^2)); it is
    /// asserted below 0.6 |w| h, and halving h must halve it (ratio 2 +- 10 %).
    #[test]
    fn bdot_equals_rate_feedback_in_a_frozen_field() {
        let w = Vector3::new(0.12, -0.05, 0.15); // 11.6 deg/s
        let b_n = Vector3::new(2.1e-5, -1.3e-5, 3.4e-5);
        let q0 = quat_from_axis_angle(&Vector3::new(0.3, 1.0, -0.2), 0.7);
        // Body-fixed rotation at constant w: A_BN(t) = R(w_hat, -|w| t) A_BN(0), so
        // b_B(t) = A_BN(t) b_N turns as db/dt = -w x b.
        let b_at = |t: f64| {
            let r = attitude_matrix(&quat_from_axis_angle(&w, w.norm() * t));
            r * attitude_matrix(&q0) * b_n
        };
        let k = 1.6246e-4;
        let big = Vector3::new(10.0, 10.0, 10.0);
        let gap = |h: f64| {
            let mut f = BdotFilter::default();
            f.update(&b_at(0.0), 0.0, 0.0);
            f.update(&b_at(h), h, 0.0);
            let b = b_at(h);
            let (m_bdot, _) = bdot_dipole(k, &f.rate.unwrap(), &b, &big, DipoleSaturation::PerAxis);
            let (m_rf, _) = detumble_dipole(k, &w, &b, &big, DipoleSaturation::PerAxis);
            (m_bdot - m_rf).norm() / m_rf.norm()
        };
        for h in [0.1, 0.05, 0.01] {
            let g = gap(h);
            assert!(g < 0.6 * w.norm() * h, "h {h}: relative gap {g:e}");
            let ratio = g / gap(h / 2.0);
            assert!(
                (ratio - 2.0).abs() < 0.2,
                "h {h}: first order, ratio {ratio}"
            );
        }
    }

    /// The filter's first quotient initialises it, a repeated sample time changes nothing,
    /// and on a constant input quotient it moves by dt / (tau + dt) of the gap per sample.
    #[test]
    fn bdot_filter_steps() {
        let mut f = BdotFilter::default();
        f.update(&Vector3::new(1.0, 0.0, 0.0), 0.0, 0.5);
        assert_eq!(f.rate, None);
        let b1 = Vector3::new(1.0, 0.1, 0.0);
        f.update(&b1, 0.1, 0.5);
        let u1 = (b1.normalize() - Vector3::x()) / 0.1;
        assert!((f.rate.unwrap() - u1).norm() < 1e-15);
        f.update(&(b1 * 3.0), 0.1, 0.5); // same time: no new sample
        assert!((f.rate.unwrap() - u1).norm() < 1e-15);
        f.update(&b1, 0.2, 0.5); // the direction stands still: the quotient is zero
        let expect = u1 * (1.0 - 0.1 / 0.6);
        assert!((f.rate.unwrap() - expect).norm() < 1e-14, "{:?}", f.rate);
    }

    /// Bang-bang: each rod at its limit against the sign of its derivative component, off
    /// inside the dead band (at its edge too).
    #[test]
    fn bang_bang_signs_and_dead_band() {
        let max = Vector3::new(0.31, 0.31, 0.34);
        let m = bang_bang_dipole(&Vector3::new(0.02, -0.01, 0.004), &max, 0.005);
        assert_eq!(m, Vector3::new(-0.31, 0.31, 0.0));
        let m = bang_bang_dipole(&Vector3::new(0.005, -0.0051, 0.0), &max, 0.005);
        assert_eq!(m, Vector3::new(0.0, 0.31, 0.0));
    }

    /// At the target attitude with the target rate, the law's feedback terms vanish and
    /// it only cancels the gyroscopic torque; a small rotation error theta about an axis
    /// produces the restoring torque -2 k2 theta (small-angle: (A^T - A)^V = 2 theta).
    #[test]
    fn tracking_law_restores_small_errors() {
        let g = TrackingGains {
            k1: 0.008,
            k2: 0.01,
            rate_term: RateTerm::Direct,
        };
        let i = Matrix3::from_diagonal(&Vector3::new(0.0975, 0.0750, 0.0375));
        let a_d = attitude_matrix(&quat_from_axis_angle(&Vector3::new(0.2, 0.5, 1.0), 1.0));
        let u = sun_tracking_torque(&g, &i, &a_d, &a_d, &Vector3::zeros(), &Vector3::zeros());
        assert!(u.norm() < 1e-18);
        let th = 1e-4;
        let de = attitude_matrix(&quat_from_axis_angle(&Vector3::z(), th));
        let u = sun_tracking_torque(
            &g,
            &i,
            &(de * a_d),
            &a_d,
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        // de = A(rotation of the frame by +th about z) = I - th [z x]: the error vector is
        // +th z, so the torque is -2 k2 th z (to O(th^3)).
        assert!(
            (u - Vector3::new(0.0, 0.0, -2.0 * 0.01 * th)).norm() < 1e-12,
            "{u}"
        );
    }

    /// Target frame: x to the Sun, z normal to the Sun's apparent motion, right-handed.
    /// Target rate of a frame spinning at a known rate about z is recovered: the central
    /// difference of sin(w t) over +-h has the truncation error w^3 h^2 / 6 = 1.3e-9
    /// rad/s at w = 2e-3 rad/s and h = 1 s, so 1e-8 bounds it with margin.
    #[test]
    fn target_frame_and_rate() {
        let a = sun_target_attitude(&Vector3::new(1.0, 0.0, 0.0), &Vector3::new(0.0, 1.0, 0.0));
        assert!((a - Matrix3::identity()).norm() < 1e-15);
        let rate = 2e-3;
        let frame = |t: f64| {
            let r = Vector3::new((rate * t).cos(), (rate * t).sin(), 0.0);
            let v = Vector3::new(-(rate * t).sin(), (rate * t).cos(), 0.0);
            sun_target_attitude(&r, &v)
        };
        let wd = target_rate(&frame(9.0), &frame(10.0), &frame(11.0), 1.0);
        assert!((wd - Vector3::new(0.0, 0.0, rate)).norm() < 1e-8, "{wd}");
    }

    /// The analytic target rate against the central difference of the frame itself, for
    /// the frame spinning at a known rate and for a Sun at 1 AU seen from a low orbit
    /// (parallax: w_d ~ 1e-7 rad/s). The difference of sin(w t) over +-h has the
    /// truncation error w^3 h^2 / 6 (1.3e-9 rad/s at w = 2e-3, h = 1 s; 2e-13 rad/s for the
    /// parallax at the orbital rate 1.1e-3 rad/s and w_d ~ 1e-6), so 2e-9 and 1e-12 bound
    /// the gaps; the frames agree to round-off.
    #[test]
    fn analytic_target_rate_matches_the_difference_of_frames() {
        const RATE: f64 = 2e-3;
        let spin = |t: f64| {
            let (s, c) = (RATE * t).sin_cos();
            let r = Vector3::new(c, s, 0.0);
            let v = Vector3::new(-s, c, 0.0);
            (r, v * RATE, v, -r * RATE)
        };
        let orbit = |t: f64| {
            // Earth-to-Sun vector and velocity (1 AU, one year), spacecraft on a 7000 km
            // inclined circular orbit.
            let (n_sun, n_sc, au, rs) = (1.99e-7, 1.07e-3, 1.496e11, 7.0e6);
            let (ss, cs) = (n_sun * t).sin_cos();
            let (so, co) = (n_sc * t).sin_cos();
            let i: f64 = 0.9;
            let sun = Vector3::new(cs, ss * 0.917, ss * 0.398) * au;
            let sun_v = Vector3::new(-ss, cs * 0.917, cs * 0.398) * (au * n_sun);
            let sun_a = -sun * (n_sun * n_sun);
            let r = Vector3::new(co, so * i.cos(), so * i.sin()) * rs;
            let v = Vector3::new(-so, co * i.cos(), co * i.sin()) * (rs * n_sc);
            (sun - r, sun_v - v, sun_v, sun_a)
        };
        type Motion = fn(f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>);
        for (motion, tol) in [(spin as Motion, 2e-9), (orbit as Motion, 1e-12)] {
            for t in [0.0, 777.0, 2500.0, 5000.0] {
                let (r, rd, v, vd) = motion(t);
                let (a_d, w_d) = sun_target(&r, &rd, &v, &vd);
                let frame = |t: f64| {
                    let (r, _, v, _) = motion(t);
                    sun_target_attitude(&r, &v)
                };
                assert!((a_d - frame(t)).norm() < 1e-15);
                let fd = target_rate(&frame(t - 1.0), &frame(t), &frame(t + 1.0), 1.0);
                assert!(
                    (w_d - fd).norm() < tol,
                    "t {t}: analytic {w_d} vs difference {fd}"
                );
                assert!(w_d.norm() > 1e3 * tol, "a rate to compare: {w_d}");
            }
        }
    }

    /// With a perfect wheel the body torque -A dh/dt - w x A h equals u.
    #[test]
    fn wheel_command_delivers_u() {
        let wheels = crate::fsw::actuators::ReactionWheels::new(true, 1.0, 1.0);
        let u = Vector3::new(1e-4, -2e-4, 3e-4);
        let w = Vector3::new(0.01, 0.02, -0.01);
        let h = Vector4::new(1e-3, 2e-3, -1e-3, 5e-4);
        let hd = wheel_command(&wheels.pinv, &wheels.axes, &u, &w, &h);
        let body = -(wheels.axes * hd) - w.cross(&(wheels.axes * h));
        assert!((body - u).norm() < 1e-16);
    }
}
