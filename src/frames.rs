//! Attitude conventions, stated once for the whole crate.
//!
//! The attitude is the quaternion `q_BN = [q1, q2, q3, q4]` with the **scalar last**
//! (reference scenario, seed eq. 7). Its attitude matrix maps inertial components to body
//! components, `v_B = A_BN v_N`, with (Markley & Crassidis 2014, eq. 2.125)
//!
//! ```text
//! A(q) = (q4^2 - |q13|^2) I3 + 2 q13 q13^T - 2 q4 [q13 x]
//! ```
//!
//! Quaternions are plain `Vector4<f64>` in that order; nalgebra's `UnitQuaternion`
//! (scalar first, Hamilton product) is never used so that no boundary can mix the two.
//! Composition follows Shuster's product, `A(p (x) q) = A(p) A(q)`.

use crate::simd::Real;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Scalar-last quaternion `[q1, q2, q3, q4]`.
pub type Quat = Vector4<f64>;

/// The identity attitude `[0, 0, 0, 1]`.
pub fn quat_identity() -> Quat {
    Vector4::new(0.0, 0.0, 0.0, 1.0)
}

/// `m v` written out (the stages of RK4 run it a dozen times each): the same sums in the
/// same order as nalgebra's product, `(m_i0 v_0 + m_i1 v_1) + m_i2 v_2`, so the results
/// are bit for bit those of `m * v`, in fewer instructions (no vector shuffles).
#[inline(always)]
pub fn mat_vec(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let (x, y, z) = (v.x, v.y, v.z);
    Vector3::new(
        m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z,
        m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z,
        m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z,
    )
}

/// `a b` written out with nalgebra's sums, `c_ij = (a_i0 b_0j + a_i1 b_1j) + a_i2 b_2j`:
/// bit for bit `a * b` (tested), inlined where nalgebra's general product is a call.
#[inline(always)]
pub fn mat_mul(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)])
}

/// Cross-product matrix: `skew(a) b = a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Inverse of [`skew`] for the skew part of any matrix: `[S32, S13, S21]`.
#[inline]
pub fn vee(s: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
}

/// Attitude matrix `A_BN(q)` (v_B = A_BN v_N). `q` need not be exactly unit: the
/// formula is used as is, callers keep `q` normalised.
#[inline]
pub fn attitude_matrix(q: &Quat) -> Matrix3<f64> {
    // Written out entry by entry (it runs at every RK4 stage); the same operations as
    // `I (s^2 - |v|^2) + 2 v v^T - 2 s [v x]`.
    let (x, y, z, s) = (q[0], q[1], q[2], q[3]);
    let c = s * s - (x * x + y * y + z * z);
    let s2 = 2.0 * s;
    let (xy, xz, yz) = ((x * y) * 2.0, (x * z) * 2.0, (y * z) * 2.0);
    let (sx, sy, sz) = (x * s2, y * s2, z * s2);
    Matrix3::new(
        c + (x * x) * 2.0,
        xy + sz,
        xz - sy,
        xy - sz,
        c + (y * y) * 2.0,
        yz + sx,
        xz + sy,
        yz - sx,
        c + (z * z) * 2.0,
    )
}

/// Quaternion of an attitude matrix (Shepperd's method, numerically safe for every
/// rotation), normalised, with the sign chosen so that `q4 >= 0`.
#[inline(always)]
pub fn quat_from_matrix(a: &Matrix3<f64>) -> Quat {
    let tr = a.trace();
    // Pick the largest of 4 q4^2, 4 q1^2, 4 q2^2, 4 q3^2 to divide by.
    let cands = [tr, a[(0, 0)], a[(1, 1)], a[(2, 2)]];
    let mut i = 0;
    for k in 1..4 {
        if cands[k] > cands[i] {
            i = k;
        }
    }
    // Every case's radicand and products are formed and the case's are picked by index,
    // without a branch: the case depends on the attitude, which a predictor cannot guess,
    // and a mispredicted branch at the end of TRIAD's chain of square roots and divisions
    // discards the work issued after it. The same operations on the same values as a
    // branch per case, so the same bits.
    let r = [
        1.0 + tr,
        1.0 + 2.0 * a[(0, 0)] - tr,
        1.0 + 2.0 * a[(1, 1)] - tr,
        1.0 + 2.0 * a[(2, 2)] - tr,
    ][i];
    let s = 0.5 * r.sqrt();
    let f = 0.25 / s;
    let (d12, d20, d01) = (
        (a[(1, 2)] - a[(2, 1)]) * f,
        (a[(2, 0)] - a[(0, 2)]) * f,
        (a[(0, 1)] - a[(1, 0)]) * f,
    );
    let (s01, s02, s12) = (
        (a[(0, 1)] + a[(1, 0)]) * f,
        (a[(0, 2)] + a[(2, 0)]) * f,
        (a[(1, 2)] + a[(2, 1)]) * f,
    );
    let q = Vector4::new(
        [d12, s, s01, s02][i],
        [d20, s01, s, s12][i],
        [d01, s02, s12, s][i],
        [s, d12, d20, d01][i],
    );
    let q = q.normalize();
    // -q where q4 < 0, as an exact sign flip without a branch.
    let flip = ((q[3] < 0.0) as u64) << 63;
    q.map(|c| f64::from_bits(c.to_bits() ^ flip))
}

/// `Omega(w)` of the kinematics `dq/dt = 1/2 Omega(w) q` (seed eq. 7).
#[inline]
pub fn omega_matrix(w: &Vector3<f64>) -> Matrix4<f64> {
    Matrix4::new(
        0.0, w.z, -w.y, w.x, //
        -w.z, 0.0, w.x, w.y, //
        w.y, -w.x, 0.0, w.z, //
        -w.x, -w.y, -w.z, 0.0,
    )
}

/// `dq/dt = 1/2 Omega(w) q`.
#[inline]
pub fn quat_derivative(q: &Quat, w: &Vector3<f64>) -> Quat {
    0.5 * Vector4::new(
        w.z * q[1] - w.y * q[2] + w.x * q[3],
        -w.z * q[0] + w.x * q[2] + w.y * q[3],
        w.y * q[0] - w.x * q[1] + w.z * q[3],
        -w.x * q[0] - w.y * q[1] - w.z * q[2],
    )
}

/// `sin(x) / x` and `(1 - cos x) / x^2` from their Taylor series in `x^2`, for `x^2 <
/// 0.0025` (|x| < 0.05: the first neglected terms, x^8/9! and x^8/10!, are at most
/// 1.1e-16 and 1.1e-17 relative there, half an ulp and less). The simulator's small rotations (the flight software's propagator,
/// `|w| dt / 2 ~ 1e-2`, and the sensors' noise, ~1e-3 rad) take them from `x^2`, without
/// the square root of `|x|` or a division by it. The coefficients are products with the
/// reciprocals rather than quotients: a division occupies the divider about four times as
/// long as a product, and the flight software's step is short of it. A product differs
/// from the quotient by at most half an ulp of a term below 4e-4 next to 1 (tested
/// through [`sin_cos_small`]).
#[inline(always)]
pub fn small_angle_series(x2: f64) -> (f64, f64) {
    let sinc = 1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0)));
    let versine_over_x2 =
        0.5 * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0) * (1.0 - x2 * (1.0 / 56.0))));
    (sinc, versine_over_x2)
}

/// `(sin x, cos x)`: `x sinc` and `1 - x^2 versine/x^2` from [`small_angle_series`] for
/// |x| < 0.05, `sin_cos` otherwise.
#[inline]
pub fn sin_cos_small(x: f64) -> (f64, f64) {
    if x.abs() < 0.05 {
        let x2 = x * x;
        let (sinc, v) = small_angle_series(x2);
        (x * sinc, 1.0 - x2 * v)
    } else {
        x.sin_cos()
    }
}

/// Exact propagation of `q` over `dt` at constant body rate `w`:
/// `q(t+dt) = [cos(|w| dt/2) I4 + sin(|w| dt/2)/|w| Omega(w)] q` (Markley & Crassidis
/// eq. 3.17 written for scalar-last quaternions).
pub fn quat_propagate(q: &Quat, w: &Vector3<f64>, dt: f64) -> Quat {
    Propagator::new(w, dt).apply(q)
}

/// [`quat_propagate`] for one rate and interval, applied to several quaternions with
/// one trigonometric evaluation.
#[derive(Debug, Clone, Copy)]
pub struct Propagator {
    w: Vector3<f64>,
    cos_h: f64,
    /// 2 sin(|w| dt/2) / |w|.
    k: f64,
}

impl Propagator {
    /// For a half angle `x = |w| dt / 2` below 0.05 (every rate up to 57 deg/s at the
    /// flight software's 0.1 s) `cos x` and `k = dt sin(x) / x` come from their series in
    /// `x^2 = (w . w) dt^2 / 4` ([`small_angle_series`], exact to round-off there), so
    /// that no square root or division stands at the head of the flight software's chain
    /// each cycle; larger turns take the library's `sin_cos` of `x` and divide by `|w|`.
    pub fn new(w: &Vector3<f64>, dt: f64) -> Self {
        let x2 = w.norm_squared() * (0.25 * dt * dt);
        if x2 < 0.0025 {
            let (sinc, v) = small_angle_series(x2);
            return Self {
                w: *w,
                cos_h: 1.0 - x2 * v,
                k: dt * sinc,
            };
        }
        let wn = w.norm();
        let (sin_h, cos_h) = (0.5 * wn * dt).sin_cos();
        Self {
            w: *w,
            cos_h,
            k: 2.0 * (sin_h / wn),
        }
    }

    /// Normalised with one division and four products (the cycle is short of the divider).
    pub fn apply(&self, q: &Quat) -> Quat {
        let out = q * self.cos_h + quat_derivative(q, &self.w) * self.k;
        out * (1.0 / out.norm())
    }

    /// `apply(&quat_identity())` bit for bit for finite rates (tested), without the
    /// products with the identity's zeros that the compiler must keep (`x * 0` may be
    /// `-0` or NaN). For `cos_h > 0` (a turn of less than pi) each vector part there is
    /// `+0 + (w_i / 2) k`, since the other terms are zeros, and the scalar part `cos_h`;
    /// larger turns take `apply`, where the signs of the zeros differ.
    #[inline]
    // `!(x > 0)` on purpose: NaN takes the general path too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn rotation(&self) -> Quat {
        if !(self.cos_h > 0.0) {
            return self.apply(&quat_identity());
        }
        let (w, k) = (&self.w, self.k);
        let out = Vector4::new(
            (0.5 * w.x) * k + 0.0,
            (0.5 * w.y) * k + 0.0,
            (0.5 * w.z) * k + 0.0,
            self.cos_h,
        );
        out * (1.0 / out.norm())
    }
}

/// Shuster's quaternion product `p (x) q`, scalar last, so that `A(p (x) q) = A(p) A(q)`.
pub fn quat_compose(p: &Quat, q: &Quat) -> Quat {
    let pv = Vector3::new(p[0], p[1], p[2]);
    let qv = Vector3::new(q[0], q[1], q[2]);
    let v = qv * p[3] + pv * q[3] - pv.cross(&qv);
    Vector4::new(v.x, v.y, v.z, p[3] * q[3] - pv.dot(&qv))
}

/// Conjugate (inverse of a unit quaternion): `A(q*) = A(q)^T`.
pub fn quat_conjugate(q: &Quat) -> Quat {
    Vector4::new(-q[0], -q[1], -q[2], q[3])
}

/// Quaternion whose attitude matrix rotates frames by `angle` about the unit `axis`:
/// `q = [e sin(angle/2), cos(angle/2)]`, `A = cos(a) I + (1 - cos a) e e^T - sin(a) [e x]`.
pub fn quat_from_axis_angle(axis: &Vector3<f64>, angle: f64) -> Quat {
    let e = axis.normalize();
    let (s, c) = (0.5 * angle).sin_cos();
    Vector4::new(e.x * s, e.y * s, e.z * s, c)
}

/// Angle (rad, in [0, pi]) of the rotation between two attitudes, i.e. of `A(a) A(b)^T`.
/// Uses atan2 of the error quaternion, accurate for tiny and large angles alike.
pub fn attitude_error_angle(a: &Quat, b: &Quat) -> f64 {
    let (v, s) = attitude_error_parts(a, b);
    attitude_error_from_parts(v, s)
}

/// The parts of [`attitude_error_angle`]: `|e_13|` and `|e_4|` of the error quaternion
/// `e = a (x) b*`.
#[inline]
pub fn attitude_error_parts(a: &Quat, b: &Quat) -> (f64, f64) {
    let e = quat_compose(a, &quat_conjugate(b));
    ((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt(), e[3].abs())
}

/// [`attitude_error_angle`] from its parts: `2 atan2(|e_13|, |e_4|)` ([`atan2_nonneg`]),
/// for one run's `f64` or a batch's lanes alike.
#[inline(always)]
pub fn attitude_error_from_parts<T: Real>(v: T, s: T) -> T {
    T::splat(2.0) * atan2_nonneg(v, s)
}

/// fdlibm's `atan` (FreeBSD msun `s_atan.c`, Sun Microsystems 1993, as ported by the
/// `libm` crate): the break points of its argument intervals, `atan` of their centres
/// (high and low parts) and the coefficients of its odd polynomial on `[0, 7/16]`.
const ATAN_BREAKS: [f64; 4] = [0.4375, 0.6875, 1.1875, 2.4375];
// fdlibm's table digit for digit (its high parts of atan(1) and atan(inf) are pi/4 and pi/2
// to the double; writing the std constants would hide the source).
#[allow(clippy::approx_constant)]
const ATAN_HI: [f64; 4] = [
    4.63647609000806093515e-01,
    7.85398163397448278999e-01,
    9.82793723247329054082e-01,
    1.57079632679489655800e+00,
];
const ATAN_LO: [f64; 4] = [
    2.26987774529616870924e-17,
    3.06161699786838301793e-17,
    1.39033110312309984516e-17,
    6.12323399573676603587e-17,
];
const ATAN_T: [f64; 11] = [
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
    -3.65315727442169155270e-02,
    1.62858201153657823623e-02,
];

/// The value of the interval that `m` (the tests `t < ATAN_BREAKS[i]`) puts each lane in:
/// `v[0]` below the first break point, ..., `v[4]` above the last.
#[inline(always)]
fn atan_interval<T: Real>(m: &[T::Mask; 4], v: [f64; 5]) -> T {
    let c = T::splat;
    T::select(
        m[0],
        c(v[0]),
        T::select(
            m[1],
            c(v[1]),
            T::select(m[2], c(v[2]), T::select(m[3], c(v[3]), c(v[4]))),
        ),
    )
}

/// `atan2(y, x)` for `y >= 0`, `x >= 0`, not both zero (the attitude error's parts), for
/// one run's `f64` or a batch's lanes: fdlibm's `atan` of `t = y / x` with its interval
/// chosen per lane by selects instead of branches. Each interval's reduction is the one
/// fdlibm writes, as `(a t - b) / (a + b t)` with the interval's `a, b` (`1 t`, `0 t`
/// and `0 + t` are exact), and its sum `hi - ((x s - lo) - x)` is fdlibm's `x - x s` on the
/// first interval with `hi = lo = 0`; its early returns (`t < 2^-27`, `t >= 2^66`) give
/// what the general formula gives. So the result is bit for bit `libm::atan(y / x)`
/// (tested), which is within one ulp of `atan(y / x)`; the quotient adds at most half an
/// ulp. Against the C library's `atan2`: at most one ulp apart (tested). A batch takes
/// its four runs' angles in lanes with it instead of four calls into the C library (about
/// 105 instructions each): 1.5 % fewer instructions a campaign run, no measurable change
/// in time; and the knowledge error no longer depends on the platform's C library.
#[inline(always)]
pub fn atan2_nonneg<T: Real>(y: T, x: T) -> T {
    let t = y / x;
    let c = T::splat;
    let b = ATAN_BREAKS;
    let m = [t.lt(c(b[0])), t.lt(c(b[1])), t.lt(c(b[2])), t.lt(c(b[3]))];
    // (2t - 1)/(2 + t), (t - 1)/(1 + t), (t - 1.5)/(1 + 1.5t), -1/t; t itself below 7/16:
    // each is (a t - b) / (a + b t) with the interval's a and b.
    let ka = atan_interval::<T>(&m, [1.0, 2.0, 1.0, 1.0, 0.0]);
    let kb = atan_interval::<T>(&m, [0.0, 1.0, 1.0, 1.5, 1.0]);
    // Above the last break the numerator is -1 itself: `0 t` would be NaN for t = inf (x = 0).
    let num = T::select(m[3], ka * t - kb, c(-1.0));
    let xr = num / (ka + kb * t);
    let hi = atan_interval::<T>(&m, [0.0, ATAN_HI[0], ATAN_HI[1], ATAN_HI[2], ATAN_HI[3]]);
    let lo = atan_interval::<T>(&m, [0.0, ATAN_LO[0], ATAN_LO[1], ATAN_LO[2], ATAN_LO[3]]);
    let a = ATAN_T;
    let z = xr * xr;
    let w = z * z;
    let s1 = z
        * (c(a[0]) + w * (c(a[2]) + w * (c(a[4]) + w * (c(a[6]) + w * (c(a[8]) + w * c(a[10]))))));
    let s2 = w * (c(a[1]) + w * (c(a[3]) + w * (c(a[5]) + w * (c(a[7]) + w * c(a[9])))));
    hi - ((xr * (s1 + s2) - lo) - xr)
}

/// Angle (rad) between two non-zero vectors, accurate near 0 and pi.
pub fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Rotation matrix about z by `angle` as a frame change: `R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]`
/// (so that `r_E = R3(GMST) r_N`).
pub fn r3(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Frame rotation about x: `R1(a) = [[1, 0, 0], [0, c, s], [0, -s, c]]`.
pub fn r1(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Propagator::rotation` is `apply` to the identity bit for bit: random rates of
    /// every size the simulator sees, rates with zero components of both signs, the
    /// series branch and the library branch of the half angle, both signs of `cos_h`.
    #[test]
    fn propagator_rotation_is_apply_to_the_identity_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let comps = [0.0, -0.0, 1e-12, -3e-5, 0.4, -1.0, 30.0];
        for i in 0..50_000 {
            let w = Vector3::from_fn(|_, _| {
                if rng.random::<f64>() < 0.3 {
                    comps[rng.random_range(0..comps.len())]
                } else {
                    (rng.random::<f64>() - 0.5) * 10f64.powf(rng.random_range(-9.0..1.5))
                }
            });
            let dt = [0.1, 0.2, 0.05, 1.0][i % 4];
            let p = Propagator::new(&w, dt);
            let (a, b) = (p.rotation(), p.apply(&quat_identity()));
            for j in 0..4 {
                assert_eq!(
                    a[j].to_bits(),
                    b[j].to_bits(),
                    "w = {w:?}, dt = {dt}: {a:?} vs {b:?}"
                );
            }
        }
    }

    fn some_quats() -> Vec<Quat> {
        vec![
            quat_identity(),
            Vector4::new(0.3, -0.5, 0.1, 0.8).normalize(),
            Vector4::new(0.9, 0.1, -0.3, 0.05).normalize(),
            Vector4::new(0.0, 0.0, 1.0, 0.0),
            Vector4::new(-0.2, 0.7, 0.6, -0.3).normalize(),
        ]
    }

    /// A(q) of a unit quaternion is orthonormal with determinant +1 (to round-off).
    /// The written-out forms are the library expressions operation for operation: equal
    /// bit for bit (not just within round-off) on unit and non-unit quaternions (RK4's
    /// stages are not normalised) and on arbitrary matrices and vectors.
    #[test]
    fn written_out_products_equal_the_library_bit_for_bit() {
        let mut x = 0.3_f64;
        let mut next = || {
            x = (x * 7919.0 + 0.1234).fract();
            x * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let q = Vector4::new(next(), next(), next(), next()) * (1.0 + 0.1 * next());
            let v = Vector3::new(q[0], q[1], q[2]);
            let s = q[3];
            let lib = Matrix3::identity() * (s * s - v.norm_squared()) + v * v.transpose() * 2.0
                - skew(&v) * (2.0 * s);
            let mine = attitude_matrix(&q);
            assert!(
                lib.iter().zip(mine.iter()).all(|(a, b)| a == b),
                "{q:?}: {lib} vs {mine}"
            );
            let m = Matrix3::from_fn(|_, _| next() * 1e3);
            let u = Vector3::new(next(), next(), next()) * 1e-5;
            assert_eq!(mat_vec(&m, &u), m * u);
            let n = Matrix3::from_fn(|_, _| next() * 1e-2);
            assert_eq!(mat_mul(&m, &n).map(f64::to_bits), (m * n).map(f64::to_bits));
        }
    }

    #[test]
    fn attitude_matrix_is_a_rotation() {
        for q in some_quats() {
            let a = attitude_matrix(&q);
            assert!((a * a.transpose() - Matrix3::identity()).norm() < 1e-14);
            assert!((a.determinant() - 1.0).abs() < 1e-14);
        }
    }

    /// Hand-worked case: a 90 deg rotation of the frame about z maps inertial x to body -y.
    #[test]
    fn axis_angle_matches_hand_case() {
        let q = quat_from_axis_angle(&Vector3::z(), std::f64::consts::FRAC_PI_2);
        let a = attitude_matrix(&q);
        let vb = a * Vector3::x();
        assert!((vb - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
        assert!((a - r3(std::f64::consts::FRAC_PI_2)).norm() < 1e-15);
    }

    #[test]
    fn matrix_quaternion_round_trip() {
        for q in some_quats() {
            let q2 = quat_from_matrix(&attitude_matrix(&q));
            // q and -q are the same attitude.
            let d = (q2 - q).norm().min((q2 + q).norm());
            assert!(d < 1e-14, "{q} -> {q2}");
        }
    }

    #[test]
    fn composition_matches_matrix_product() {
        let qs = some_quats();
        for p in &qs {
            for q in &qs {
                let a = attitude_matrix(&quat_compose(p, q));
                assert!((a - attitude_matrix(p) * attitude_matrix(q)).norm() < 1e-14);
            }
        }
    }

    #[test]
    fn vee_inverts_skew() {
        let v = Vector3::new(0.3, -2.0, 5.0);
        assert_eq!(vee(&skew(&v)), v);
        assert!(
            (skew(&v) * Vector3::new(1.0, 2.0, 3.0) - v.cross(&Vector3::new(1.0, 2.0, 3.0))).norm()
                < 1e-15
        );
    }

    /// The derivative written out by components equals 1/2 Omega(w) q.
    #[test]
    fn quat_derivative_matches_omega_matrix() {
        let w = Vector3::new(0.1, -0.3, 0.7);
        for q in some_quats() {
            assert!((quat_derivative(&q, &w) - 0.5 * omega_matrix(&w) * q).norm() < 1e-16);
        }
    }

    /// dA/dt = -[w x] A: the kinematics of this convention, checked by a central
    /// difference of the exact propagation (error O(h^2) ~ 1e-12 with h = 1e-5).
    #[test]
    fn kinematics_give_minus_skew_w_times_a() {
        let w = Vector3::new(0.2, -0.1, 0.4);
        let q = some_quats()[1];
        let h = 1e-5;
        let ap = attitude_matrix(&quat_propagate(&q, &w, h));
        let am = attitude_matrix(&quat_propagate(&q, &w, -h));
        let adot = (ap - am) / (2.0 * h);
        assert!((adot + skew(&w) * attitude_matrix(&q)).norm() < 1e-9);
    }

    /// The series branch agrees with the library to round-off (2 ulp) across its range.
    #[test]
    fn small_angle_sin_cos_is_exact() {
        for k in -1000..=1000 {
            let x = k as f64 * 0.05 / 1000.0 * 0.9999;
            let (s, c) = sin_cos_small(x);
            assert!(
                (s - x.sin()).abs() <= 4.0 * f64::EPSILON * x.abs().max(1e-300),
                "{x}"
            );
            assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON, "{x}");
        }
        assert_eq!(sin_cos_small(0.3), 0.3f64.sin_cos());
    }

    /// The reciprocal products stay within one ulp of the quotients they replaced
    /// (`x2 / 6` and so on) over the series' range.
    #[test]
    fn small_angle_series_products_are_the_quotients_to_an_ulp() {
        let quotients = |x: f64| {
            let x2 = x * x;
            let s = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0)));
            let c = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0)));
            (s, c)
        };
        let ulps = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
        for k in 1..=100_000 {
            let x = k as f64 * 0.05 / 100_000.0 * 0.99999;
            for x in [x, -x] {
                let ((s, c), (sq, cq)) = (sin_cos_small(x), quotients(x));
                assert!(
                    ulps(s, sq) <= 1 && ulps(c, cq) <= 1,
                    "{x}: {s} {sq} {c} {cq}"
                );
            }
        }
    }

    /// The arguments `atan2_nonneg` is tested on: the parts of random error quaternions
    /// (angles from 1e-12 rad to pi), quotients log-uniform over 2^-70..2^80, every break
    /// point of fdlibm's intervals with its neighbours, zero and x = 0 (an infinite
    /// quotient).
    fn atan2_arguments() -> Vec<(f64, f64)> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let mut args = vec![
            (0.0, 1.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (1e-300, 1.0),
            (1.0, 1e-300),
        ];
        for _ in 0..400_000 {
            let angle = 10f64
                .powf(rng.random_range(-12.0..0.5))
                .min(std::f64::consts::PI);
            let (s, c) = (0.5 * angle).sin_cos();
            args.push((s.abs(), c.abs()));
            let t = 2f64.powf(rng.random_range(-70.0..80.0));
            let x = rng.random_range(0.1..10.0);
            args.push((t * x, x));
        }
        for b in ATAN_BREAKS {
            for t in [
                b.next_down().next_down(),
                b.next_down(),
                b,
                b.next_up(),
                b.next_up().next_up(),
            ] {
                args.push((t, 1.0));
                args.push((t * 3.0, 3.0));
            }
        }
        args
    }

    /// `atan2_nonneg` is fdlibm's `atan` of the quotient bit for bit (the `libm` crate's
    /// port), alone and in every lane of a batch, and at most one ulp from the C library's
    /// `atan2` (correctly rounded in nearly every case): the quotient's rounding and
    /// fdlibm's own error (under one ulp) stay within that here.
    #[test]
    fn atan2_nonneg_is_fdlibm_atan_bit_for_bit_and_within_an_ulp_of_the_c_library() {
        use crate::simd::Lanes;
        let ulps = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
        let args = atan2_arguments();
        let mut off_by_one = 0usize;
        for (y, x) in &args {
            let (y, x) = (*y, *x);
            let ours = atan2_nonneg(y, x);
            assert_eq!(
                ours.to_bits(),
                libm::atan(y / x).to_bits(),
                "atan2_nonneg({y:e}, {x:e})"
            );
            let d = ulps(ours, y.atan2(x));
            assert!(
                d <= 1,
                "atan2_nonneg({y:e}, {x:e}) = {ours:e}, C library {:e}: {d} ulps",
                y.atan2(x)
            );
            off_by_one += d as usize;
        }
        // Not a bound, a check that the comparison above saw both kinds of result.
        assert!(
            off_by_one > 0 && off_by_one < args.len() / 2,
            "{off_by_one} of {}",
            args.len()
        );
        for c in args.chunks_exact(4) {
            let y = Lanes([c[0].0, c[1].0, c[2].0, c[3].0]);
            let x = Lanes([c[0].1, c[1].1, c[2].1, c[3].1]);
            let lanes = atan2_nonneg(y, x);
            for i in 0..4 {
                assert_eq!(
                    lanes.0[i].to_bits(),
                    atan2_nonneg(c[i].0, c[i].1).to_bits(),
                    "lane {i} of {c:?}"
                );
            }
        }
    }

    /// The branch-free Shepperd's method gives the bits of one branch per case (the form
    /// it replaced, written here), on random rotations of every angle and rotations near
    /// the identity and near pi about each axis, so that each of the four cases and both
    /// signs of the quaternion are taken.
    #[test]
    fn shepperd_without_branches_equals_the_branch_per_case_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        /// The quaternion and the case taken.
        fn by_branches(a: &Matrix3<f64>) -> (Quat, usize) {
            let tr = a.trace();
            let cands = [tr, a[(0, 0)], a[(1, 1)], a[(2, 2)]];
            let mut i = 0;
            for k in 1..4 {
                if cands[k] > cands[i] {
                    i = k;
                }
            }
            let q = match i {
                0 => {
                    let s = 0.5 * (1.0 + tr).sqrt();
                    let f = 0.25 / s;
                    Vector4::new(
                        (a[(1, 2)] - a[(2, 1)]) * f,
                        (a[(2, 0)] - a[(0, 2)]) * f,
                        (a[(0, 1)] - a[(1, 0)]) * f,
                        s,
                    )
                }
                1 => {
                    let s = 0.5 * (1.0 + 2.0 * a[(0, 0)] - tr).sqrt();
                    let f = 0.25 / s;
                    Vector4::new(
                        s,
                        (a[(0, 1)] + a[(1, 0)]) * f,
                        (a[(0, 2)] + a[(2, 0)]) * f,
                        (a[(1, 2)] - a[(2, 1)]) * f,
                    )
                }
                2 => {
                    let s = 0.5 * (1.0 + 2.0 * a[(1, 1)] - tr).sqrt();
                    let f = 0.25 / s;
                    Vector4::new(
                        (a[(0, 1)] + a[(1, 0)]) * f,
                        s,
                        (a[(1, 2)] + a[(2, 1)]) * f,
                        (a[(2, 0)] - a[(0, 2)]) * f,
                    )
                }
                _ => {
                    let s = 0.5 * (1.0 + 2.0 * a[(2, 2)] - tr).sqrt();
                    let f = 0.25 / s;
                    Vector4::new(
                        (a[(0, 2)] + a[(2, 0)]) * f,
                        (a[(1, 2)] + a[(2, 1)]) * f,
                        s,
                        (a[(0, 1)] - a[(1, 0)]) * f,
                    )
                }
            };
            let q = q.normalize();
            (if q[3] < 0.0 { -q } else { q }, i)
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut cases = [0usize; 4];
        let mut negative = 0;
        for k in 0..200_000 {
            let axis = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let angle = match k % 4 {
                0 => rng.random_range(0.0..std::f64::consts::PI),
                1 => rng.random_range(0.0..1e-6),
                _ => std::f64::consts::PI - rng.random_range(0.0..1e-3),
            };
            let a = attitude_matrix(&quat_from_axis_angle(&axis, angle));
            let (ours, (theirs, i)) = (quat_from_matrix(&a), by_branches(&a));
            for c in 0..4 {
                assert_eq!(ours[c].to_bits(), theirs[c].to_bits(), "{a:?}");
            }
            cases[i] += 1;
            // The sign of q4 before the flip (positive in case 0).
            let q4 = [
                1.0,
                a[(1, 2)] - a[(2, 1)],
                a[(2, 0)] - a[(0, 2)],
                a[(0, 1)] - a[(1, 0)],
            ][i];
            negative += usize::from(q4 < 0.0);
        }
        assert!(cases.iter().all(|n| *n > 1_000), "{cases:?}");
        assert!(negative > 1_000, "{negative}");
    }

    /// The propagator's series (half angles below 0.05) against the library's sine and
    /// cosine of the half angle and the quotient by |w|: within 2 ulp of those (which are
    /// within about an ulp of the exact values), over random rates of every size up to the
    /// series' limit and zero; the exact limit `k = dt` at zero rate.
    #[test]
    fn propagator_series_agree_with_the_library_to_round_off() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let dt = 0.1;
        let zero = Propagator::new(&Vector3::zeros(), dt);
        assert_eq!((zero.cos_h, zero.k), (1.0, dt));
        for _ in 0..200_000 {
            let dir = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let half = 10f64.powf(rng.random_range(-12.0..(0.05f64).log10()));
            let w = dir.normalize() * (2.0 * half / dt);
            let p = Propagator::new(&w, dt);
            let x = 0.5 * w.norm() * dt;
            if x >= 0.05 {
                continue;
            }
            let (s, c) = x.sin_cos();
            let k = 2.0 * (s / w.norm());
            assert!(
                (p.cos_h - c).abs() <= 2.0 * f64::EPSILON * c,
                "{x}: {} {c}",
                p.cos_h
            );
            assert!(
                (p.k - k).abs() <= 2.0 * f64::EPSILON * k,
                "{x}: {} {k}",
                p.k
            );
        }
    }

    #[test]
    fn error_angle_of_known_rotation() {
        let q = some_quats()[2];
        let dq = quat_from_axis_angle(&Vector3::new(1.0, 2.0, 3.0), 1e-7);
        let qb = quat_compose(&dq, &q);
        assert!((attitude_error_angle(&qb, &q) - 1e-7).abs() < 1e-15);
        let dq = quat_from_axis_angle(&Vector3::new(1.0, 2.0, 3.0), 3.0);
        assert!((attitude_error_angle(&quat_compose(&dq, &q), &q) - 3.0).abs() < 1e-12);
    }
}
