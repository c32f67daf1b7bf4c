//! Sensor models (seed 2.3; reference scenario "Sensors"). Each sensor samples the true
//! state at the start of a step when its period is due, and draws its noise from its own
//! random stream (ChaCha8, one stream per sensor of the run's seed), so that switching one
//! sensor's noise off never changes another's draws.
//!
//! - Gyro (seed eq. 26): `w_m = w + n + b`, `n ~ N(0, sigma_n / sqrt(dt_s))` per sample,
//!   `b` a random walk with increment `sigma_b sqrt(dt_s) N(0, 1)` after each sample.
//! - Magnetometer: `b_m = b_B + bias + N(0, sigma)`, sigma = density x sqrt(f_s / 2).
//! - Sun sensor: unit vector to the Sun rotated by a random small rotation whose angle has
//!   an RMS of sigma (a rotation vector with sigma / sqrt 2 per axis: the two axes normal
//!   to the vector each move it by sigma / sqrt 2); blind in eclipse and outside a cone
//!   about its boresight.
//! - Horizon sensor: nadir unit vector rotated the same way; optional field of view.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Stream ids of the per-sensor random streams (fixed: part of the reproducibility contract).
pub const STREAM_GYRO: u64 = 1;
pub const STREAM_MAGNETOMETER: u64 = 2;
pub const STREAM_SUN: u64 = 3;
pub const STREAM_HORIZON: u64 = 4;

/// A random stream for `stream` of the run seed `seed`.
pub fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Inlined into the samplers, and they into the run loop: a 3-vector returned through
/// memory and read back with packed loads stalled on store forwarding after each call
/// (`perf annotate`; 3.4 % of a campaign's time for this one, 1.7 % more for the
/// samplers).
#[inline(always)]
fn normal3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::new(
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
        StandardNormal.sample(rng),
    )
}

/// Rotates `v` by the rotation vector `theta` (Rodrigues' formula, exact):
/// `v cos a + (theta x v) sin(a)/a + theta (theta . v) (1 - cos a)/a^2`, `a = |theta|`.
/// For `a < 0.05` (every sensor's noise) the three factors come from their series in
/// `a^2` ([`crate::frames::small_angle_series`], exact to round-off there), without
/// the square root and divisions of `theta / a` in the sensor's chain.
#[inline(always)]
pub fn rotate_by_vector(v: &Vector3<f64>, theta: &Vector3<f64>) -> Vector3<f64> {
    let a2 = theta.norm_squared();
    if a2 < 0.0025 {
        let (sinc, versine_over_a2) = crate::frames::small_angle_series(a2);
        let c = 1.0 - a2 * versine_over_a2;
        return v * c + theta.cross(v) * sinc + theta * (theta.dot(v) * versine_over_a2);
    }
    let a = a2.sqrt();
    let k = theta / a;
    let (s, c) = a.sin_cos();
    v * c + k.cross(v) * s + k * (k.dot(v) * (1.0 - c))
}

/// Rate gyro with white noise and bias random walk, optionally with a per-axis range
/// (each measured component clamped to +-range) or failed (reading zero).
#[derive(Debug, Clone)]
pub struct Gyro {
    /// Per-axis range, rad/s (infinite: unlimited).
    pub range: f64,
    /// A failed gyro reads zero (its noise streams still advance, so a failure changes
    /// no other draw).
    pub failed: bool,
    /// White-noise sigma per sample, rad/s.
    pub sigma_sample: f64,
    /// Bias random-walk sigma per sample, rad/s.
    pub sigma_bias_step: f64,
    /// Current bias, rad/s.
    pub bias: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Gyro {
    /// `sigma_n` (rad/s/sqrt(Hz)) and `sigma_b` (rad/s^2/sqrt(Hz)) at sample period `dt_s`.
    pub fn new(
        sigma_n: f64,
        sigma_b: f64,
        dt_s: f64,
        bias0: Vector3<f64>,
        rng: ChaCha8Rng,
    ) -> Self {
        Self {
            range: f64::INFINITY,
            failed: false,
            sigma_sample: sigma_n / dt_s.sqrt(),
            sigma_bias_step: sigma_b * dt_s.sqrt(),
            bias: bias0,
            rng,
        }
    }

    #[inline(always)]
    pub fn sample(&mut self, w: &Vector3<f64>) -> Vector3<f64> {
        let mut out = w + self.bias;
        if self.sigma_sample > 0.0 {
            out += normal3(&mut self.rng) * self.sigma_sample;
        }
        if self.sigma_bias_step > 0.0 {
            self.bias += normal3(&mut self.rng) * self.sigma_bias_step;
        }
        if self.failed {
            return Vector3::zeros();
        }
        if self.range < f64::INFINITY {
            out = out.map(|x| x.clamp(-self.range, self.range));
        }
        out
    }
}

/// Three-axis magnetometer with white noise and a constant bias.
#[derive(Debug, Clone)]
pub struct Magnetometer {
    /// Sigma per sample and axis, T.
    pub sigma: f64,
    pub bias: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Magnetometer {
    /// `density` in T/sqrt(Hz) at sample rate `rate_hz`: sigma = density sqrt(f_s / 2).
    pub fn new(density: f64, rate_hz: f64, bias: Vector3<f64>, rng: ChaCha8Rng) -> Self {
        Self {
            sigma: density * (rate_hz / 2.0).sqrt(),
            bias,
            rng,
        }
    }

    #[inline(always)]
    pub fn sample(&mut self, b_b: &Vector3<f64>) -> Vector3<f64> {
        let mut out = b_b + self.bias;
        if self.sigma > 0.0 {
            out += normal3(&mut self.rng) * self.sigma;
        }
        out
    }
}

/// A unit-vector sensor (Sun sensor, horizon sensor): angular noise and a cone-shaped
/// field of view about its boresight.
#[derive(Debug, Clone)]
pub struct VectorSensor {
    /// RMS angular error of a sample, rad.
    pub sigma_rad: f64,
    /// Boresight in B (unit).
    pub boresight: Vector3<f64>,
    /// cos of the field-of-view half-angle; `None` = always in view.
    pub fov_cos: Option<f64>,
    rng: ChaCha8Rng,
}

impl VectorSensor {
    pub fn new(
        sigma_rad: f64,
        boresight: Vector3<f64>,
        fov_half_angle_rad: Option<f64>,
        rng: ChaCha8Rng,
    ) -> Self {
        Self {
            sigma_rad,
            boresight: boresight.normalize(),
            fov_cos: fov_half_angle_rad.map(f64::cos),
            rng,
        }
    }

    /// Measurement of the true unit vector `u_b`, or `None` when blind (`visible` false or
    /// outside the field of view).
    #[inline(always)]
    pub fn sample(&mut self, u_b: &Vector3<f64>, visible: bool) -> Option<Vector3<f64>> {
        if !visible {
            return None;
        }
        if let Some(c) = self.fov_cos
            && u_b.dot(&self.boresight) < c
        {
            return None;
        }
        if self.sigma_rad > 0.0 {
            let theta = normal3(&mut self.rng) * (self.sigma_rad * std::f64::consts::FRAC_1_SQRT_2);
            let m = rotate_by_vector(u_b, &theta);
            Some(m * (1.0 / m.norm()))
        } else {
            Some(*u_b)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gyro white noise: the sample standard deviation over 20 000 samples matches
    /// sigma_n / sqrt(dt) within 3 % (the standard error of a std estimate from n samples
    /// is sigma / sqrt(2 n) = 0.5 %, so 3 % is six standard errors).
    #[test]
    fn gyro_white_noise_sigma() {
        let mut g = Gyro::new(3e-4, 0.0, 0.1, Vector3::zeros(), stream(7, STREAM_GYRO));
        let n = 20_000;
        let mut ss = 0.0;
        for _ in 0..n {
            ss += g.sample(&Vector3::zeros()).norm_squared();
        }
        let sd = (ss / (3 * n) as f64).sqrt();
        let expected = 3e-4 / 0.1_f64.sqrt();
        assert!((sd / expected - 1.0).abs() < 0.03, "{sd} vs {expected}");
    }

    /// Bias random walk: after k steps the bias variance is k sigma_b^2 dt; over 400
    /// independent walks of 1000 steps the estimated variance is within 15 % (standard
    /// error of a variance from 1200 values is sqrt(2/1200) = 4 %).
    #[test]
    fn gyro_bias_random_walk_variance() {
        let (sb, dt, k) = (3e-6, 0.1, 1000);
        let mut acc = 0.0;
        for run in 0..400 {
            let mut g = Gyro::new(0.0, sb, dt, Vector3::zeros(), stream(run, STREAM_GYRO));
            for _ in 0..k {
                g.sample(&Vector3::zeros());
            }
            acc += g.bias.norm_squared();
        }
        let var = acc / (3.0 * 400.0);
        let expected = k as f64 * sb * sb * dt;
        assert!((var / expected - 1.0).abs() < 0.15, "{var} vs {expected}");
    }

    /// Magnetometer sigma from its density: 16 nT/sqrt(Hz) at 10 Hz gives 35.78 nT.
    #[test]
    fn magnetometer_sigma_from_density() {
        let m = Magnetometer::new(
            16e-9,
            10.0,
            Vector3::zeros(),
            stream(1, STREAM_MAGNETOMETER),
        );
        assert!((m.sigma - 16e-9 * 5f64.sqrt()).abs() < 1e-20);
    }

    /// Sun sensor: blind in eclipse and outside 60 deg of +x; in view at 59 deg. The
    /// angular error of noisy samples has E[angle^2] = sigma^2 (within 5 % over 10 000
    /// samples: the standard error of a mean of scaled chi-square(2) values is 1 %).
    #[test]
    fn vector_sensor_fov_and_noise() {
        let sigma = 0.1_f64.to_radians();
        let mut s = VectorSensor::new(
            sigma,
            Vector3::x(),
            Some(60f64.to_radians()),
            stream(3, STREAM_SUN),
        );
        let at = |deg: f64| Vector3::new(deg.to_radians().cos(), deg.to_radians().sin(), 0.0);
        assert!(s.sample(&at(59.0), true).is_some());
        assert!(s.sample(&at(61.0), true).is_none());
        assert!(s.sample(&at(0.0), false).is_none());
        let n = 10_000;
        let mut acc = 0.0;
        for _ in 0..n {
            let m = s.sample(&at(10.0), true).unwrap();
            assert!((m.norm() - 1.0).abs() < 1e-15);
            acc += crate::frames::angle_between(&m, &at(10.0)).powi(2);
        }
        let ratio = acc / n as f64 / (sigma * sigma);
        assert!((ratio - 1.0).abs() < 0.05, "{ratio}");
    }

    /// Streams of different sensors and seeds differ; the same seed and stream repeat.
    #[test]
    fn streams_are_independent_and_repeatable() {
        use rand::Rng;
        let a: u64 = stream(1, STREAM_GYRO).next_u64();
        let b: u64 = stream(1, STREAM_GYRO).next_u64();
        let c: u64 = stream(1, STREAM_SUN).next_u64();
        let d: u64 = stream(2, STREAM_GYRO).next_u64();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }

    /// Rodrigues' series (angles below 0.05 rad) against the formula with the unit axis
    /// and the library's sine and cosine: within 4e-16 on unit vectors (a few ulps of
    /// components of size 1; both are exact to round-off), over random vectors and
    /// rotation vectors from 1e-9 rad to the series' limit.
    #[test]
    fn rodrigues_series_agree_with_the_axis_form() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut r = || {
            Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
        };
        for k in 0..100_000 {
            let v = r().normalize();
            let theta = r().normalize() * 10f64.powf(-9.0 + 7.69 * (k as f64 / 100_000.0));
            let a = theta.norm();
            if a >= 0.05 {
                continue;
            }
            let e = theta / a;
            let (s, c) = a.sin_cos();
            let exact = v * c + e.cross(&v) * s + e * (e.dot(&v) * (1.0 - c));
            assert!(
                (rotate_by_vector(&v, &theta) - exact).amax() <= 4e-16,
                "{theta:?}"
            );
        }
        assert_eq!(
            rotate_by_vector(&Vector3::new(0.3, -0.4, 0.5), &Vector3::zeros()),
            Vector3::new(0.3, -0.4, 0.5)
        );
    }

    /// Rodrigues: rotating x by pi/2 about z gives y.
    #[test]
    fn rotate_by_vector_hand_case() {
        let v = rotate_by_vector(&Vector3::x(), &(Vector3::z() * std::f64::consts::FRAC_PI_2));
        assert!((v - Vector3::y()).norm() < 1e-15);
    }
}
