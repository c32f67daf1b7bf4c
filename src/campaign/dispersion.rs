//! Distributions, sampling designs and the physical inertia dispersion.
//!
//! Every sampler here draws from an explicit [`ChaCha8Rng`] through the few primitives
//! below (one 64-bit word per uniform), so a run's draws depend only on its stream and on
//! the order of the campaign's dispersions, never on a library's sampling algorithm.
//!
//! - Uniform on [0, 1): `u = (w >> 11) 2^-53` for a 64-bit word `w`; on the open interval
//!   (0, 1): `u = ((w >> 11) + 1/2) 2^-53`, so that inverse CDFs stay finite.
//! - Normal and truncated normal by inversion, `x = mu + sigma Phi^-1(u)`; truncated to
//!   [a, b]: `x = mu + sigma Phi^-1(Phi(alpha) + u (Phi(beta) - Phi(alpha)))` with
//!   `alpha = (a - mu) / sigma`, `beta = (b - mu) / sigma`. `Phi^-1` is Acklam's rational
//!   approximation (relative error 1.15e-9) refined by one Halley step on `erfc` (libm),
//!   which brings it to about machine precision. One uniform per draw means every scalar
//!   distribution can also be driven by Latin hypercube strata.
//! - Log-uniform on [a, b]: `x = exp(ln a + u (ln b - ln a))`.
//! - Uniform direction on the sphere: Marsaglia (1972), "Choosing a point from the surface
//!   of a sphere", Ann. Math. Statist. 43(2): draw `x1, x2` uniform in (-1, 1) until
//!   `s = x1^2 + x2^2 < 1`; the point is `(2 x1 sqrt(1-s), 2 x2 sqrt(1-s), 1 - 2 s)`.
//! - Uniform random rotation: Shoemake (1992), "Uniform random rotations", Graphics Gems
//!   III, pp. 124-132: with `u1, u2, u3` uniform,
//!   `q = (sqrt(1-u1) sin 2 pi u2, sqrt(1-u1) cos 2 pi u2, sqrt(u1) sin 2 pi u3,
//!   sqrt(u1) cos 2 pi u3)`, a unit quaternion uniform on S^3 (Haar measure on SO(3));
//!   written scalar last.
//! - Latin hypercube: McKay, Beckman and Conover (1979), "A comparison of three methods
//!   for selecting values of input variables in the analysis of output from a computer
//!   code", Technometrics 21(2). With N samples, sample `r` of dimension `d` takes
//!   `u = (pi_d(r) + v) / N`, `pi_d` a random permutation of 0..N and `v` uniform in
//!   (0, 1), so each of the N equal-probability strata of every dimension holds exactly
//!   one sample.
//! - Inertia: the base tensor's principal moments `lambda_i` are scaled by independent
//!   draws `s_i` and its principal axes rotated by a small random rotation
//!   `dR = exp([theta]x)`, `theta ~ N(0, sigma^2 I)`:
//!   `I' = dR R diag(s lambda) R^T dR^T`. A draw whose moments are not all positive or
//!   break the triangle inequality `lambda_i < lambda_j + lambda_k` (with a relative
//!   margin of 1e-9 so that the simulator's check, made on a re-diagonalised matrix,
//!   agrees) is rejected and the scales redrawn; rejections are counted. A rotation
//!   changes neither property, so it is drawn once after the moments are accepted.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const TWO_POW_M53: f64 = 1.0 / 9007199254740992.0;

/// Uniform on [0, 1) from one 64-bit word.
pub fn uniform01(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * TWO_POW_M53
}

/// Uniform on the open interval (0, 1) from one 64-bit word.
pub fn uniform_open01(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * TWO_POW_M53
}

/// Uniform integer in 0..n (n > 0), unbiased by rejection of the top partial range.
pub fn uniform_below(rng: &mut ChaCha8Rng, n: u64) -> u64 {
    assert!(n > 0);
    let zone = u64::MAX - (u64::MAX % n + 1) % n;
    loop {
        let w = rng.next_u64();
        if w <= zone {
            return w % n;
        }
    }
}

/// Standard normal draw by inversion of one open-interval uniform.
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    norm_inv_cdf(uniform_open01(rng))
}

/// Standard normal CDF, `Phi(x) = erfc(-x / sqrt 2) / 2`.
pub fn norm_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Standard normal quantile `Phi^-1(p)` for p in (0, 1) (p = 0 or 1 give -inf / +inf).
///
/// P. J. Acklam's algorithm (2003) with one Halley refinement step.
pub fn norm_inv_cdf(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.38357751867269e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    const P_LOW: f64 = 0.02425;
    let x = if p < P_LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - P_LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // Halley step: e = Phi(x) - p, u = e sqrt(2 pi) exp(x^2 / 2).
    let e = norm_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    x - u / (1.0 + 0.5 * x * u)
}

/// A distribution of one scalar value.
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    /// Always this value (any JSON scalar or array matching the field).
    Fixed(Value),
    Uniform {
        low: f64,
        high: f64,
    },
    Normal {
        mean: f64,
        sigma: f64,
    },
    /// Normal (mean, sigma) restricted to [low, high] (either may be infinite).
    TruncatedNormal {
        mean: f64,
        sigma: f64,
        low: f64,
        high: f64,
    },
    LogUniform {
        low: f64,
        high: f64,
    },
    /// One of `values`, with probabilities proportional to `weights` (equal if absent).
    Choice {
        values: Vec<Value>,
        weights: Vec<f64>,
    },
}

impl Scalar {
    /// Whether a draw consumes randomness (everything but `Fixed`).
    pub fn is_random(&self) -> bool {
        !matches!(self, Scalar::Fixed(_))
    }

    /// Whether every value is a number (so that it can be added or multiplied).
    pub fn is_numeric(&self) -> bool {
        match self {
            Scalar::Fixed(v) => v.is_number(),
            Scalar::Choice { values, .. } => values.iter().all(Value::is_number),
            _ => true,
        }
    }

    /// The value at probability `u` in (0, 1): the inverse CDF (for `Choice`, the value
    /// whose cumulative-weight interval holds `u`).
    pub fn quantile(&self, u: f64) -> Value {
        match self {
            Scalar::Fixed(v) => v.clone(),
            Scalar::Choice { values, weights } => {
                let total: f64 = weights.iter().sum();
                let target = u * total;
                let mut acc = 0.0;
                for (v, w) in values.iter().zip(weights) {
                    acc += w;
                    if target < acc {
                        return v.clone();
                    }
                }
                // u * total rounded up to total: the last value with non-zero weight.
                let last = weights
                    .iter()
                    .rposition(|w| *w > 0.0)
                    .unwrap_or(values.len() - 1);
                values[last].clone()
            }
            _ => Value::from(self.quantile_f64(u)),
        }
    }

    /// The numeric inverse CDF (NaN for non-numeric distributions).
    pub fn quantile_f64(&self, u: f64) -> f64 {
        match self {
            Scalar::Uniform { low, high } => low + u * (high - low),
            Scalar::Normal { mean, sigma } => mean + sigma * norm_inv_cdf(u),
            Scalar::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => {
                let (pa, pb) = (
                    norm_cdf((low - mean) / sigma),
                    norm_cdf((high - mean) / sigma),
                );
                let x = mean + sigma * norm_inv_cdf(pa + u * (pb - pa));
                x.clamp(*low, *high)
            }
            Scalar::LogUniform { low, high } => (low.ln() + u * (high.ln() - low.ln())).exp(),
            Scalar::Fixed(_) | Scalar::Choice { .. } => {
                self.quantile(u).as_f64().unwrap_or(f64::NAN)
            }
        }
    }

    /// One draw with plain random sampling (one uniform; none for `Fixed`).
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Value {
        if self.is_random() {
            self.quantile(uniform_open01(rng))
        } else {
            self.quantile(0.5)
        }
    }

    /// Mean and variance where they have a closed form (for tests and `validate`).
    pub fn mean(&self) -> Option<f64> {
        match self {
            Scalar::Uniform { low, high } => Some(0.5 * (low + high)),
            Scalar::Normal { mean, .. } => Some(*mean),
            Scalar::LogUniform { low, high } => Some((high - low) / (high.ln() - low.ln())),
            Scalar::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => {
                let (a, b) = ((low - mean) / sigma, (high - mean) / sigma);
                let z = norm_cdf(b) - norm_cdf(a);
                Some(mean + sigma * (pdf(a) - pdf(b)) / z)
            }
            Scalar::Fixed(v) => v.as_f64(),
            Scalar::Choice { .. } => None,
        }
    }

    /// A short human description, e.g. `uniform(0.9, 1.1)`.
    pub fn describe(&self) -> String {
        match self {
            Scalar::Fixed(v) => format!("fixed {v}"),
            Scalar::Uniform { low, high } => format!("uniform({low}, {high})"),
            Scalar::Normal { mean, sigma } => format!("normal(mean {mean}, sigma {sigma})"),
            Scalar::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            } => {
                format!("truncated normal(mean {mean}, sigma {sigma}) on [{low}, {high}]")
            }
            Scalar::LogUniform { low, high } => format!("log-uniform({low}, {high})"),
            Scalar::Choice { values, weights } => {
                let eq = weights.windows(2).all(|w| w[0] == w[1]);
                let vs: Vec<String> = values.iter().map(|v| v.to_string()).collect();
                if eq {
                    format!("choice of {}", vs.join(", "))
                } else {
                    let ws: Vec<String> = weights.iter().map(|w| w.to_string()).collect();
                    format!("choice of {} (weights {})", vs.join(", "), ws.join(", "))
                }
            }
        }
    }
}

fn pdf(x: f64) -> f64 {
    if x.is_infinite() {
        return 0.0;
    }
    (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// A uniformly distributed unit vector (Marsaglia 1972).
pub fn unit_vector(rng: &mut ChaCha8Rng) -> [f64; 3] {
    loop {
        let x1 = 2.0 * uniform01(rng) - 1.0;
        let x2 = 2.0 * uniform01(rng) - 1.0;
        let s = x1 * x1 + x2 * x2;
        if s < 1.0 && s > 0.0 {
            let r = 2.0 * (1.0 - s).sqrt();
            return [x1 * r, x2 * r, 1.0 - 2.0 * s];
        }
    }
}

/// A uniformly distributed rotation as a unit quaternion, scalar last (Shoemake 1992).
pub fn random_quaternion(rng: &mut ChaCha8Rng) -> [f64; 4] {
    let u1 = uniform01(rng);
    let u2 = uniform01(rng);
    let u3 = uniform01(rng);
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    [
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    ]
}

/// Rotation matrix of the rotation vector `theta` (Rodrigues), exact for any angle.
pub fn rotation_matrix(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a = theta.norm();
    if a == 0.0 {
        return Matrix3::identity();
    }
    let k = theta / a;
    let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() + kx * a.sin() + kx * kx * (1.0 - a.cos())
}

/// The principal frame of a base inertia tensor, computed once per campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct PrincipalFrame {
    /// Principal moments, kg m^2, in the order of `axes`' columns.
    pub moments: [f64; 3],
    /// Principal axes in the body frame (columns), ordered by the body axis each lies
    /// closest to, so that for a diagonal tensor moment i belongs to body axis i.
    pub axes: Matrix3<f64>,
}

impl PrincipalFrame {
    pub fn of(inertia: &[[f64; 3]; 3]) -> Self {
        let m = Matrix3::from_fn(|i, j| 0.5 * (inertia[i][j] + inertia[j][i]));
        let eig = SymmetricEigen::new(m);
        let mut pairs: Vec<(usize, f64, Vector3<f64>)> = (0..3)
            .map(|k| {
                let v: Vector3<f64> = eig.eigenvectors.column(k).into();
                let axis = v.iamax();
                (axis, eig.eigenvalues[k], v)
            })
            .collect();
        let mut axis_ids: Vec<usize> = pairs.iter().map(|p| p.0).collect();
        axis_ids.sort_unstable();
        axis_ids.dedup();
        if axis_ids.len() == 3 {
            pairs.sort_by_key(|p| p.0);
        } else {
            // No clean body-axis match (a strongly rotated tensor): descending moments.
            pairs.sort_by(|a, b| b.1.total_cmp(&a.1));
        }
        let mut axes = Matrix3::zeros();
        let mut moments = [0.0; 3];
        for (k, (axis, lambda, v)) in pairs.into_iter().enumerate() {
            // Sign: the component along the nearest body axis is positive.
            let v = if v[axis] < 0.0 { -v } else { v };
            axes.set_column(k, &v);
            moments[k] = lambda;
        }
        Self { moments, axes }
    }
}

/// The inertia dispersion of a campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct InertiaDispersion {
    /// Distribution of the factor on each principal moment (independent per moment).
    pub moment_scale: Scalar,
    /// Per-axis standard deviation of the small rotation of the principal axes, deg.
    pub axis_rotation_sigma_deg: f64,
    /// Redraws allowed before the run is recorded as an error.
    pub max_redraws: u32,
}

/// One accepted inertia draw.
#[derive(Debug, Clone, PartialEq)]
pub struct InertiaDraw {
    /// The dispersed tensor in the body frame, kg m^2 (exactly symmetric).
    pub matrix: [[f64; 3]; 3],
    /// Factors on the principal moments (in [`PrincipalFrame`] order).
    pub scales: [f64; 3],
    /// Angle of the principal-axis rotation, deg.
    pub rotation_deg: f64,
    /// Rejected draws before this one.
    pub redraws: u32,
}

/// Failure of an inertia draw.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InertiaError {
    #[error(
        "inertia dispersion: no physically valid draw (positive moments obeying the triangle inequality) in {attempts} attempts"
    )]
    NoValidDraw { attempts: u32 },
}

/// Whether principal moments are a physical rigid body: all positive and each strictly
/// below the sum of the other two, with a relative margin `1e-9 max(lambda)`.
pub fn valid_moments(l: &[f64; 3]) -> bool {
    let max = l[0].max(l[1]).max(l[2]);
    let margin = 1e-9 * max;
    l.iter().all(|x| *x > 0.0 && x.is_finite())
        && l[0] < l[1] + l[2] - margin
        && l[1] < l[0] + l[2] - margin
        && l[2] < l[0] + l[1] - margin
}

impl InertiaDispersion {
    /// Draws a dispersed tensor about `frame` (see the module documentation).
    pub fn sample(
        &self,
        frame: &PrincipalFrame,
        rng: &mut ChaCha8Rng,
    ) -> Result<InertiaDraw, InertiaError> {
        let mut redraws = 0u32;
        let (scales, moments) = loop {
            let s = [
                self.moment_scale.sample(rng).as_f64().unwrap_or(f64::NAN),
                self.moment_scale.sample(rng).as_f64().unwrap_or(f64::NAN),
                self.moment_scale.sample(rng).as_f64().unwrap_or(f64::NAN),
            ];
            let l = [
                s[0] * frame.moments[0],
                s[1] * frame.moments[1],
                s[2] * frame.moments[2],
            ];
            if valid_moments(&l) {
                break (s, l);
            }
            if redraws >= self.max_redraws {
                return Err(InertiaError::NoValidDraw {
                    attempts: redraws + 1,
                });
            }
            redraws += 1;
        };
        let sigma = self.axis_rotation_sigma_deg.to_radians();
        let theta = if sigma > 0.0 {
            Vector3::new(
                standard_normal(rng),
                standard_normal(rng),
                standard_normal(rng),
            ) * sigma
        } else {
            Vector3::zeros()
        };
        let r = rotation_matrix(&theta) * frame.axes;
        let m = r * Matrix3::from_diagonal(&Vector3::from(moments)) * r.transpose();
        let mut out = [[0.0; 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = 0.5 * (m[(i, j)] + m[(j, i)]);
            }
        }
        Ok(InertiaDraw {
            matrix: out,
            scales,
            rotation_deg: theta.norm().to_degrees(),
            redraws,
        })
    }
}

/// A random permutation of 0..n (Fisher-Yates, Durstenfeld's form).
pub fn permutation(n: usize, rng: &mut ChaCha8Rng) -> Vec<u32> {
    let mut p: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let j = uniform_below(rng, i as u64 + 1) as usize;
        p.swap(i, j);
    }
    p
}

/// Latin hypercube probability for sample `r` of N: `(stratum + v) / N`, `v` uniform in
/// (0, 1) from the run's stream.
pub fn lhs_probability(stratum: u32, n: u64, rng: &mut ChaCha8Rng) -> f64 {
    (stratum as f64 + uniform_open01(rng)) / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Quantiles of the standard normal to 1e-15 absolute (values from R's qnorm,
    /// printed with 16 digits), after the Halley step.
    #[test]
    fn normal_quantile_known_values() {
        for (p, x) in [
            (0.5, 0.0),
            (0.975, 1.959963984540054),
            (0.025, -1.959963984540054),
            (0.999, 3.090232306167814),
            (1e-10, -6.361340902404056),
        ] {
            assert!(
                (norm_inv_cdf(p) - x).abs() < 1e-12 * x.abs().max(1.0),
                "p {p}: {}",
                norm_inv_cdf(p)
            );
        }
    }

    #[test]
    fn uniform_below_covers_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut seen = [0u32; 7];
        for _ in 0..7000 {
            seen[uniform_below(&mut rng, 7) as usize] += 1;
        }
        assert!(seen.iter().all(|c| *c > 850 && *c < 1150), "{seen:?}");
    }

    #[test]
    fn principal_frame_of_diagonal_keeps_body_order() {
        let f = PrincipalFrame::of(&[[0.0975, 0.0, 0.0], [0.0, 0.075, 0.0], [0.0, 0.0, 0.0375]]);
        assert_eq!(f.moments, [0.0975, 0.075, 0.0375]);
        assert!((f.axes - Matrix3::identity()).abs().max() < 1e-15);
    }
}
