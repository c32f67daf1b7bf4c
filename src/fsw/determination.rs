//! Static (single-frame) attitude determination from vector observations, and gyro
//! propagation of the estimate between fixes.
//!
//! Conventions are those of [`crate::frames`]: the attitude is the scalar-last quaternion
//! `q_BN = [q1, q2, q3, q4]` and `b = A_BN r` maps a reference (inertial) direction `r` to
//! its body-frame components `b`. Every solver returns the quaternion with `q4 >= 0`.
//!
//! # TRIAD (seed report, algorithm 1)
//!
//! With `s` the first, most accurate measurement (the Sun) and `r` the second (nadir):
//!
//! ```text
//! b1 = s_B / |s_B|,  b2 = (s_B x r_B) / |s_B x r_B|,  b3 = b1 x b2
//! n1 = s_N / |s_N|,  n2 = (s_N x r_N) / |s_N x r_N|,  n3 = n1 x n2
//! A_BN = [b1 b2 b3] [n1 n2 n3]^T
//! ```
//!
//! The first vector is matched exactly, the second only through its projection on the
//! plane normal to the first, so the error of TRIAD is dominated by the first vector
//! (Shuster & Oh 1981; Markley & Crassidis 2014, sec. 5.2).
//!
//! # Wahba's problem (Markley & Crassidis 2014, sec. 5.3–5.5)
//!
//! Find the rotation minimising `L(A) = 1/2 sum_i a_i |b_i - A r_i|^2`. Since
//! `L(A) = sum_i a_i - tr(A B^T)` with the attitude profile matrix
//! `B = sum_i a_i b_i r_i^T` (eq. 5.9), the optimum maximises `tr(A B^T)`. The solvers here
//! normalise the weights to `sum a_i = 1` (the optimum does not change) and normalise
//! every vector to unit length.
//!
//! * **Davenport's q-method** (eqs. 5.15–5.17): `tr(A(q) B^T) = q^T K q` with, for the
//!   scalar-last quaternion and `A(q) = (q4^2 - |q13|^2) I + 2 q13 q13^T - 2 q4 [q13 x]`,
//!
//!   ```text
//!   K = [ S - tr(B) I3   z     ]     S = B + B^T,
//!       [ z^T            tr(B) ]     z = [B23 - B32, B31 - B13, B12 - B21]^T
//!   ```
//!
//!   and the optimal quaternion is the unit eigenvector of `K` for its largest
//!   eigenvalue `lambda_max` (computed here with a symmetric 4x4 eigen-decomposition).
//!
//! * **Shuster's QUEST** (Shuster & Oh 1981; eqs. 5.25–5.38): `lambda_max` is the largest
//!   root of the characteristic equation of `K`,
//!
//!   ```text
//!   f(l) = l^4 - (a + b) l^2 - c l + (a b + c sigma - d) = 0,
//!   sigma = tr B, kappa = tr adj S, Delta = det S,
//!   a = sigma^2 - kappa, b = sigma^2 + z^T z, c = Delta + z^T S z, d = z^T S^2 z,
//!   ```
//!
//!   found by Newton–Raphson from `l0 = sum a_i = 1` (an upper bound, from which Newton
//!   converges monotonically). The Gibbs vector is `p = [(lambda + sigma) I - S]^-1 z`,
//!   evaluated without an inverse through Cayley–Hamilton:
//!
//!   ```text
//!   alpha = l^2 - sigma^2 + kappa, beta = l - sigma, gamma = (l + sigma) alpha - Delta,
//!   x = (alpha I + beta S + S^2) z,    q = [x; gamma] / |[x; gamma]|.
//!   ```
//!
//!   `[x; gamma]` is the 4th column of `adj(lambda_max I - K)`, whose length is
//!   proportional to `|q4|`: it vanishes for 180-degree rotations. The method of
//!   sequential rotations (Shuster & Oh 1981) re-solves the problem with the reference
//!   frame turned by 180 degrees about x, y or z (`r' = T_k r`, `B' = B T_k`, same
//!   `lambda_max`); in frame `k` the length is proportional to `|q_k|`. All four
//!   candidates are evaluated and the longest one is kept (`max_k |q_k| >= 1/2`), then
//!   the rotation is undone, `q = q' (x) q_Tk` (so `A = A' T_k`).
//!
//! * **Markley's SVD method** (Markley 1988; eqs. 5.52–5.53): with `B = U S V^T`,
//!   `A_opt = U diag(1, 1, det U det V) V^T`. The solution is unique when
//!   `s2 + det(U) det(V) s3 > 0`.
//!
//! # Gyro propagation
//!
//! Between fixes the estimate is propagated with the measured body rate `w_BN^B` (minus an
//! optional bias estimate) through [`crate::frames::quat_propagate`], exact for a rate
//! constant over the step (Markley & Crassidis 2014, eq. 3.17).

// `!(x > limit)` is used on purpose so that NaN fails the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub use crate::scenario::Method;
use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3, Vector4};

use crate::frames::{
    Quat, attitude_matrix, mat_mul, quat_compose, quat_from_matrix, quat_propagate,
};

/// Smallest accepted `sin` of the angle between two observation directions (in each of
/// the body and reference sets). Below it the rotation about their common direction is
/// unobservable to working precision (1e-6 rad is 0.2 arcsec, far below any sensor).
pub const MIN_SIN_SEPARATION: f64 = 1e-6;

/// Smallest accepted length of an observation vector before normalisation. Directions
/// are expected as roughly unit vectors (or physical vectors such as a field in tesla,
/// ~3e-5); anything shorter is treated as a missing measurement.
pub const MIN_VECTOR_NORM: f64 = 1e-12;

/// Smallest accepted gap, relative to `lambda_max = 1` (weights normalised), between
/// the two largest eigenvalues of `K` (`2 (s2 + d s3)` in SVD terms). Below it the
/// Wahba problem has no unique solution.
pub const MIN_EIGEN_GAP: f64 = 1e-12;

/// Newton–Raphson iteration limit of QUEST (quadratic convergence usually needs 1–5;
/// a nearly double root converges linearly and may need ~40).
pub const QUEST_MAX_ITERATIONS: usize = 100;

/// One vector observation: the measured body-frame direction, the modelled reference
/// (inertial) direction of the same physical vector, and a positive weight (optimal:
/// `1 / sigma^2`, sigma the per-axis measurement error in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Measured direction in the body frame (need not be unit length).
    pub body: Vector3<f64>,
    /// Modelled direction in the reference (inertial) frame (need not be unit length).
    pub reference: Vector3<f64>,
    /// Weight, positive and finite. Ignored by TRIAD.
    pub weight: f64,
}

impl Observation {
    /// An observation from its body and reference vectors and its weight.
    pub fn new(body: Vector3<f64>, reference: Vector3<f64>, weight: f64) -> Self {
        Self {
            body,
            reference,
            weight,
        }
    }
}

/// Which frame's vectors an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VectorSet {
    /// The measured, body-frame vectors.
    Body,
    /// The modelled, reference-frame vectors.
    Reference,
}

impl std::fmt::Display for VectorSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            VectorSet::Body => "body",
            VectorSet::Reference => "reference",
        })
    }
}

/// Why an attitude could not be determined.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeterminationError {
    /// Fewer observations than the method needs.
    #[error("attitude determination needs at least {needed} vector observations, got {got}")]
    TooFewObservations {
        /// Number required (2).
        needed: usize,
        /// Number given.
        got: usize,
    },
    /// A vector component or a weight is NaN or infinite.
    #[error("observation {index}: the {set} vector has a non-finite component ({vector:?})")]
    NonFiniteVector {
        /// Index of the observation.
        index: usize,
        /// Body or reference vector.
        set: VectorSet,
        /// The offending vector.
        vector: [f64; 3],
    },
    /// A vector is zero or too short to give a direction.
    #[error(
        "observation {index}: the {set} vector has length {norm:e}, below {MIN_VECTOR_NORM:e}: no direction"
    )]
    ZeroVector {
        /// Index of the observation.
        index: usize,
        /// Body or reference vector.
        set: VectorSet,
        /// Its length.
        norm: f64,
    },
    /// A weight is not positive and finite.
    #[error("observation {index}: weight {weight} must be positive and finite")]
    BadWeight {
        /// Index of the observation.
        index: usize,
        /// The offending weight.
        weight: f64,
    },
    /// All directions of one set are (nearly) parallel: rotation about them is unobservable.
    #[error(
        "the {set} vectors are parallel to within sin(angle) = {sin_angle:e} (need more than {MIN_SIN_SEPARATION:e}): the rotation about their common direction is unobservable"
    )]
    ParallelVectors {
        /// Body or reference vectors.
        set: VectorSet,
        /// Largest `sin` of the angle between any two of them.
        sin_angle: f64,
    },
    /// The Wahba problem has no unique optimum (inconsistent data with a repeated
    /// largest eigenvalue of `K`), or, for QUEST, one too nearly repeated to be resolved
    /// from the characteristic polynomial.
    #[error(
        "Wahba's problem has no unique solution: gap between the two largest eigenvalues of K is {gap:e} (need more than {MIN_EIGEN_GAP:e})"
    )]
    NoUniqueSolution {
        /// Gap between the two largest eigenvalues of `K` (weights normalised to sum 1);
        /// for QUEST a lower-bound estimate `f'(lambda) / 4`.
        gap: f64,
    },
    /// QUEST's Newton–Raphson iteration for `lambda_max` failed.
    #[error(
        "QUEST: Newton-Raphson for lambda_max did not converge in {iterations} iterations (last step {last_step:e}, derivative {derivative:e})"
    )]
    NoConvergence {
        /// Iterations performed.
        iterations: usize,
        /// Size of the last Newton step.
        last_step: f64,
        /// Derivative of the characteristic polynomial at the last iterate.
        derivative: f64,
    },
    /// A linear-algebra routine (SVD, eigen-decomposition) failed.
    #[error("{0} did not converge")]
    Decomposition(&'static str),
}

/// Determine the attitude `q_BN` from the observations with `method`. TRIAD uses the
/// first two observations, in order (the first should be the most accurate); the Wahba
/// solvers use all of them with their weights.
pub fn determine(method: Method, obs: &[Observation]) -> Result<Quat, DeterminationError> {
    match method {
        Method::Triad | Method::Mekf => {
            if obs.len() < 2 {
                return Err(DeterminationError::TooFewObservations {
                    needed: 2,
                    got: obs.len(),
                });
            }
            triad(
                &obs[0].body,
                &obs[1].body,
                &obs[0].reference,
                &obs[1].reference,
            )
        }
        Method::QMethod => q_method(obs),
        Method::Quest => quest(obs),
        Method::Svd => svd_method(obs),
    }
}

/// Validate a vector and return its length.
#[inline(always)]
fn checked_norm(v: &Vector3<f64>, index: usize, set: VectorSet) -> Result<f64, DeterminationError> {
    if !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite()) {
        return Err(DeterminationError::NonFiniteVector {
            index,
            set,
            vector: [v.x, v.y, v.z],
        });
    }
    let n = v.norm();
    if !(n > MIN_VECTOR_NORM) {
        return Err(DeterminationError::ZeroVector {
            index,
            set,
            norm: n,
        });
    }
    Ok(n)
}

/// Validate a vector and return it normalised.
#[inline(always)]
fn unit(
    v: &Vector3<f64>,
    index: usize,
    set: VectorSet,
) -> Result<Vector3<f64>, DeterminationError> {
    checked_norm(v, index, set).map(|n| v / n)
}

/// The right-handed orthonormal triad `[v1, v1 x v2 / |.|, v1 x (v1 x v2) / |.|]` as
/// the columns of a matrix.
// TRIAD is inlined into the flight software's cycle: its frames and quaternion returned
// through memory stalled on store forwarding (paired campaigns: 3.4 % of the time).
#[inline(always)]
fn triad_frame(
    v1: &Vector3<f64>,
    v2: &Vector3<f64>,
    set: VectorSet,
) -> Result<Matrix3<f64>, DeterminationError> {
    let n1 = checked_norm(v1, 0, set)?;
    let t1 = v1 / n1;
    let n2 = checked_norm(v2, 1, set)?;
    // The second axis from the vectors as they are, so that it does not wait for the
    // first axis's normalisation (TRIAD's chain of roots and divisions is on the flight
    // software's critical path); the separation test uses the lengths instead.
    let c = v1.cross(v2);
    let c_norm = c.norm();
    let n12 = n1 * n2;
    if !(c_norm > MIN_SIN_SEPARATION * n12) {
        return Err(DeterminationError::ParallelVectors {
            set,
            sin_angle: c_norm / n12,
        });
    }
    let t2 = c / c_norm;
    let t3 = t1.cross(&t2);
    Ok(Matrix3::from_columns(&[t1, t2, t3]))
}

/// TRIAD attitude matrix `A_BN` (seed algorithm 1). `body1`/`ref1` are the first, most
/// accurate observation (matched exactly), `body2`/`ref2` the second. Vectors need not be
/// unit length. Errors on zero, non-finite or (nearly) parallel vectors; error indices
/// refer to the argument pair (0 = first, 1 = second).
#[inline(always)]
pub fn triad_matrix(
    body1: &Vector3<f64>,
    body2: &Vector3<f64>,
    ref1: &Vector3<f64>,
    ref2: &Vector3<f64>,
) -> Result<Matrix3<f64>, DeterminationError> {
    let mb = triad_frame(body1, body2, VectorSet::Body)?;
    let mn = triad_frame(ref1, ref2, VectorSet::Reference)?;
    // Written out: nalgebra's general product is a call here (1-3 % of a campaign's time).
    Ok(mat_mul(&mb, &mn.transpose()))
}

/// TRIAD attitude quaternion `q_BN` (`q4 >= 0`); see [`triad_matrix`].
#[inline(always)]
pub fn triad(
    body1: &Vector3<f64>,
    body2: &Vector3<f64>,
    ref1: &Vector3<f64>,
    ref2: &Vector3<f64>,
) -> Result<Quat, DeterminationError> {
    triad_matrix(body1, body2, ref1, ref2).map(|a| quat_from_matrix(&a))
}

/// Largest `sin` of the angle between any two of the (unit) vectors picked by `get`.
fn max_pair_sin(obs: &[Observation], get: impl Fn(&Observation) -> Vector3<f64>) -> f64 {
    let mut best = 0.0_f64;
    for i in 0..obs.len() {
        let vi = get(&obs[i]).normalize();
        for o in &obs[i + 1..] {
            best = best.max(vi.cross(&get(o).normalize()).norm());
        }
    }
    best
}

/// Attitude profile matrix `B = sum_i a_i b_i r_i^T` of unit vectors with weights
/// normalised to `sum a_i = 1` (Markley & Crassidis eq. 5.9), after validating the
/// observations: at least two, finite non-zero vectors, positive finite weights, and in
/// each set two directions at least [`MIN_SIN_SEPARATION`] apart.
pub fn attitude_profile_matrix(obs: &[Observation]) -> Result<Matrix3<f64>, DeterminationError> {
    if obs.len() < 2 {
        return Err(DeterminationError::TooFewObservations {
            needed: 2,
            got: obs.len(),
        });
    }
    let mut wsum = 0.0;
    for (i, o) in obs.iter().enumerate() {
        unit(&o.body, i, VectorSet::Body)?;
        unit(&o.reference, i, VectorSet::Reference)?;
        if !(o.weight.is_finite() && o.weight > 0.0) {
            return Err(DeterminationError::BadWeight {
                index: i,
                weight: o.weight,
            });
        }
        wsum += o.weight;
    }
    if !wsum.is_finite() {
        // Individually finite weights whose sum overflows: report the largest.
        let (index, weight) = obs
            .iter()
            .enumerate()
            .map(|(i, o)| (i, o.weight))
            .fold((0, 0.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        return Err(DeterminationError::BadWeight { index, weight });
    }
    for (set, s) in [
        (VectorSet::Body, max_pair_sin(obs, |o| o.body)),
        (VectorSet::Reference, max_pair_sin(obs, |o| o.reference)),
    ] {
        if !(s > MIN_SIN_SEPARATION) {
            return Err(DeterminationError::ParallelVectors { set, sin_angle: s });
        }
    }
    let mut b = Matrix3::zeros();
    for o in obs {
        b += (o.body.normalize() * o.reference.normalize().transpose()) * (o.weight / wsum);
    }
    Ok(b)
}

/// `z = [B23 - B32, B31 - B13, B12 - B21]^T` (Markley & Crassidis eq. 5.17).
fn z_vector(b: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        b[(1, 2)] - b[(2, 1)],
        b[(2, 0)] - b[(0, 2)],
        b[(0, 1)] - b[(1, 0)],
    )
}

/// Davenport's matrix `K` of the attitude profile matrix `B`, for scalar-last
/// quaternions, such that `tr(A(q) B^T) = q^T K q` (Markley & Crassidis eq. 5.17).
pub fn davenport_k(b: &Matrix3<f64>) -> Matrix4<f64> {
    let s = b + b.transpose();
    let sigma = b.trace();
    let z = z_vector(b);
    let mut k = Matrix4::zeros();
    k.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(s - Matrix3::identity() * sigma));
    k.fixed_view_mut::<3, 1>(0, 3).copy_from(&z);
    k.fixed_view_mut::<1, 3>(3, 0).copy_from(&z.transpose());
    k[(3, 3)] = sigma;
    k
}

/// Wahba's loss `L(A(q)) = 1/2 sum_i w_i |b_i - A(q) r_i|^2` with the observations' own
/// (unnormalised) weights and unit-normalised vectors. Zero vectors contribute `NaN`;
/// call on validated observations.
pub fn wahba_loss(obs: &[Observation], q: &Quat) -> f64 {
    let a = attitude_matrix(q);
    obs.iter()
        .map(|o| 0.5 * o.weight * (o.body.normalize() - a * o.reference.normalize()).norm_squared())
        .sum()
}

/// The quaternion with `q4 >= 0`, normalised.
fn canonical(q: Vector4<f64>) -> Quat {
    let q = q.normalize();
    if q[3] < 0.0 { -q } else { q }
}

/// Davenport's q-method: the unit eigenvector of `K` for its largest eigenvalue
/// (`q4 >= 0`). Errors on invalid observations (see [`attitude_profile_matrix`]) and when
/// the largest eigenvalue is not separated from the next by [`MIN_EIGEN_GAP`].
pub fn q_method(obs: &[Observation]) -> Result<Quat, DeterminationError> {
    let b = attitude_profile_matrix(obs)?;
    let eig = SymmetricEigen::try_new(davenport_k(&b), f64::EPSILON, 1000).ok_or(
        DeterminationError::Decomposition("symmetric eigen-decomposition of K"),
    )?;
    let ev = eig.eigenvalues;
    let mut imax = 0;
    for i in 1..4 {
        if ev[i] > ev[imax] {
            imax = i;
        }
    }
    let second = (0..4)
        .filter(|&i| i != imax)
        .map(|i| ev[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let gap = ev[imax] - second;
    if !(gap > MIN_EIGEN_GAP) {
        return Err(DeterminationError::NoUniqueSolution { gap });
    }
    Ok(canonical(eig.eigenvectors.column(imax).into_owned()))
}

/// Quantities of the QUEST characteristic equation for a profile matrix `B`.
struct QuestTerms {
    s: Matrix3<f64>,
    z: Vector3<f64>,
    sigma: f64,
    kappa: f64,
    delta: f64,
}

impl QuestTerms {
    fn new(b: &Matrix3<f64>) -> Self {
        let s = b + b.transpose();
        // tr adj S = sum of the principal 2x2 minors.
        let kappa = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)] + s[(0, 0)] * s[(2, 2)]
            - s[(0, 2)] * s[(2, 0)]
            + s[(1, 1)] * s[(2, 2)]
            - s[(1, 2)] * s[(2, 1)];
        Self {
            s,
            z: z_vector(b),
            sigma: b.trace(),
            kappa,
            delta: s.determinant(),
        }
    }

    /// `[x; gamma]`, the 4th column of `adj(lambda I - K)` (unnormalised quaternion).
    fn candidate(&self, lambda: f64) -> Vector4<f64> {
        let alpha = lambda * lambda - self.sigma * self.sigma + self.kappa;
        let beta = lambda - self.sigma;
        let gamma = (lambda + self.sigma) * alpha - self.delta;
        let sz = self.s * self.z;
        let x = self.z * alpha + sz * beta + self.s * sz;
        Vector4::new(x.x, x.y, x.z, gamma)
    }
}

/// Largest root of QUEST's characteristic equation by Newton–Raphson from 1 (the sum of
/// the normalised weights, an upper bound on `lambda_max`).
fn quest_lambda_max(t: &QuestTerms) -> Result<f64, DeterminationError> {
    let sz = t.s * t.z;
    let sig2 = t.sigma * t.sigma;
    let a = sig2 - t.kappa;
    let b = sig2 + t.z.norm_squared();
    let c = t.delta + t.z.dot(&sz);
    let d = sz.norm_squared();
    // Newton from above converges monotonically (f is convex beyond lambda_max), so the
    // steps shrink, quadratically for a simple root. A step that does not shrink, that
    // points upwards (f <= 0), or a non-positive derivative means round-off has been
    // reached, which before the 1e-13 tolerance happens at a (nearly) repeated root.
    // There the attitude error is ~ |step| / gap, and since the other two gaps are at
    // most 2 (all eigenvalues lie in [-1, 1]), gap >= f'/4: accept only when the bound
    // 4 |step| / f' is below 1e-9 rad, otherwise the problem is too close to having no
    // unique solution for QUEST to resolve it.
    let accept = |lam: f64, f: f64, fp: f64| {
        let bound = 4.0 * (f / fp).abs() / fp;
        if fp > 0.0 && bound <= 1e-9 {
            Ok(lam)
        } else {
            Err(DeterminationError::NoUniqueSolution {
                gap: (fp / 4.0).max(0.0),
            })
        }
    };
    let mut lam = 1.0_f64;
    let mut step = f64::INFINITY;
    let mut fp = f64::NAN;
    for _ in 0..QUEST_MAX_ITERATIONS {
        let l2 = lam * lam;
        let f = (l2 - a) * (l2 - b) - c * lam + c * t.sigma - d;
        fp = 4.0 * l2 * lam - 2.0 * (a + b) * lam - c;
        if !(f.is_finite() && fp.is_finite()) {
            break;
        }
        if fp <= 0.0 {
            return accept(lam, f, fp);
        }
        let next = f / fp;
        if next <= 0.0 || next >= step {
            return accept(lam, f, fp);
        }
        step = next;
        lam -= step;
        // Converged once the step reaches round-off of lambda ~ 1 (quadratic convergence:
        // the next step would be ~1e-26 plus round-off).
        if step <= 1e-13 {
            return Ok(lam);
        }
    }
    Err(DeterminationError::NoConvergence {
        iterations: QUEST_MAX_ITERATIONS,
        last_step: step,
        derivative: fp,
    })
}

/// Shuster's QUEST with sequential rotations for the 180-degree singularity (`q4 >= 0`).
/// Errors on invalid observations (see [`attitude_profile_matrix`]), when Newton–Raphson
/// fails, and when the solution is not unique.
pub fn quest(obs: &[Observation]) -> Result<Quat, DeterminationError> {
    let b = attitude_profile_matrix(obs)?;
    let lambda = quest_lambda_max(&QuestTerms::new(&b))?;
    // Candidate k: reference frame turned by 180 deg about axis k (k = 0: unrotated),
    // T_k = diag with -1 off axis k, B' = B T_k: negate the columns other than k.
    let mut best = Vector4::zeros();
    let mut best_k = 0;
    for k in 0..4 {
        let mut bk = b;
        if k > 0 {
            for j in 0..3 {
                if j != k - 1 {
                    bk.column_mut(j).neg_mut();
                }
            }
        }
        let cand = QuestTerms::new(&bk).candidate(lambda);
        if cand.norm() > best.norm() {
            best = cand;
            best_k = k;
        }
    }
    // |[x; gamma]| = |prod_{j != max} (lambda_max - lambda_j)| |q_k|, with |q_k| >= 1/2:
    // tiny only when lambda_max is (nearly) repeated.
    let n = best.norm();
    if !(n > MIN_EIGEN_GAP) {
        return Err(DeterminationError::NoUniqueSolution { gap: n });
    }
    let qp = best / n;
    let q = if best_k == 0 {
        qp
    } else {
        // q_Tk = [e_k sin(pi/2), cos(pi/2)] = [e_k, 0]; A = A' T_k -> q = q' (x) q_Tk.
        let mut qt = Vector4::zeros();
        qt[best_k - 1] = 1.0;
        quat_compose(&qp, &qt)
    };
    Ok(canonical(q))
}

/// Markley's SVD method: `A = U diag(1, 1, det U det V) V^T` of `B = U S V^T`.
/// Errors on invalid observations (see [`attitude_profile_matrix`]) and when
/// `s2 + det U det V s3` is below [`MIN_EIGEN_GAP`] / 2 (no unique solution).
pub fn svd_matrix(obs: &[Observation]) -> Result<Matrix3<f64>, DeterminationError> {
    let b = attitude_profile_matrix(obs)?;
    let svd =
        b.try_svd(true, true, f64::EPSILON, 1000)
            .ok_or(DeterminationError::Decomposition(
                "SVD of the attitude profile matrix",
            ))?;
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(DeterminationError::Decomposition(
            "SVD of the attitude profile matrix",
        ));
    };
    let d = u.determinant() * vt.determinant();
    let s = svd.singular_values; // descending
    let gap = 2.0 * (s[1] + d * s[2]);
    if !(gap > MIN_EIGEN_GAP) {
        return Err(DeterminationError::NoUniqueSolution { gap });
    }
    Ok(u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt)
}

/// Markley's SVD method as a quaternion (`q4 >= 0`); see [`svd_matrix`].
pub fn svd_method(obs: &[Observation]) -> Result<Quat, DeterminationError> {
    svd_matrix(obs).map(|a| quat_from_matrix(&a))
}

/// Attitude estimate propagated between fixes with measured rates, corrected by a
/// (fixed, externally estimated) gyro bias: `w = w_meas - bias`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroPropagator {
    /// Current estimate of `q_BN`.
    pub q: Quat,
    /// Gyro bias estimate (rad/s, body frame) subtracted from every measurement.
    pub bias: Vector3<f64>,
}

impl GyroPropagator {
    /// A propagator starting at `q0` with zero bias.
    pub fn new(q0: Quat) -> Self {
        Self {
            q: canonical(q0),
            bias: Vector3::zeros(),
        }
    }

    /// A propagator starting at `q0` with the bias estimate `bias`.
    pub fn with_bias(q0: Quat, bias: Vector3<f64>) -> Self {
        Self {
            q: canonical(q0),
            bias,
        }
    }

    /// The current estimate of `q_BN`.
    pub fn attitude(&self) -> Quat {
        self.q
    }

    /// Replace the estimate by a new fix (e.g. from [`determine`]).
    pub fn reset(&mut self, q: Quat) {
        self.q = canonical(q);
    }

    /// Propagate by `dt` with the measured rate `w_meas` (held constant over the step)
    /// and return the new estimate.
    pub fn propagate(&mut self, w_meas: &Vector3<f64>, dt: f64) -> Quat {
        self.q = quat_propagate(&self.q, &(w_meas - self.bias), dt);
        self.q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{attitude_error_angle, quat_from_axis_angle, quat_identity};
    use std::f64::consts::PI;

    /// xorshift64* pseudo-random generator (deterministic, no dependency).
    struct Rng(u64);

    impl Rng {
        fn new(seed: u64) -> Self {
            Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
        }
        fn next_u64(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            x.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        /// Uniform in (0, 1).
        fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        /// Standard normal (Box–Muller).
        fn normal(&mut self) -> f64 {
            let (u1, u2) = (self.uniform(), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
        }
        fn unit_vector(&mut self) -> Vector3<f64> {
            Vector3::new(self.normal(), self.normal(), self.normal()).normalize()
        }
        /// Uniformly distributed attitude.
        fn quat(&mut self) -> Quat {
            canonical(Vector4::new(
                self.normal(),
                self.normal(),
                self.normal(),
                self.normal(),
            ))
        }
    }

    /// Test attitudes: identity, hand-picked, exact and near 180-degree rotations
    /// (q4 = 0 or ~1e-9, where QUEST without sequential rotations breaks down), and
    /// pseudo-random ones.
    fn attitudes() -> Vec<Quat> {
        let mut v = vec![
            quat_identity(),
            Vector4::new(0.3, -0.5, 0.1, 0.8).normalize(),
            Vector4::new(-0.2, 0.7, 0.6, -0.3).normalize(),
            quat_from_axis_angle(&Vector3::x(), PI),
            quat_from_axis_angle(&Vector3::z(), PI),
            quat_from_axis_angle(&Vector3::new(1.0, -2.0, 0.5), PI),
            quat_from_axis_angle(&Vector3::new(0.3, 0.4, -0.9), PI - 1e-9),
            quat_from_axis_angle(&Vector3::new(-0.7, 0.1, 0.2), PI - 1e-5),
            quat_from_axis_angle(&Vector3::new(0.0, 1.0, 1.0), PI - 1e-2),
            quat_from_axis_angle(&Vector3::new(0.2, 0.1, 1.0), 1e-8),
        ];
        let mut rng = Rng::new(7);
        v.extend((0..20).map(|_| rng.quat()));
        v
    }

    /// Reference directions: a Sun vector, a nadir vector 80 deg from it, and a third
    /// (magnetic-field-like) one.
    fn references() -> [Vector3<f64>; 3] {
        let s = Vector3::new(0.6, -0.3, 0.74).normalize();
        let perp = s.cross(&Vector3::new(0.1, 1.0, -0.2)).normalize();
        let n = quat_rotate_about(&perp, 80f64.to_radians(), &s);
        [s, n, Vector3::new(-0.5, 0.8, 0.33).normalize()]
    }

    /// Actively rotate `v` by `angle` about unit `axis` (Rodrigues).
    fn quat_rotate_about(axis: &Vector3<f64>, angle: f64, v: &Vector3<f64>) -> Vector3<f64> {
        // A(q) of quat_from_axis_angle rotates frames, i.e. vectors by -angle.
        attitude_matrix(&quat_from_axis_angle(axis, -angle)) * v
    }

    fn noiseless_obs(q: &Quat, refs: &[Vector3<f64>]) -> [Observation; 3] {
        let a = attitude_matrix(q);
        let w = [1.0, 0.7, 2.5];
        core::array::from_fn(|i| {
            let r = refs[i % refs.len()];
            Observation::new(a * r, r, w[i])
        })
    }

    /// Noiseless recovery: every method returns the true attitude to 1e-9 rad for every
    /// test attitude with 2 and 3 observations. The solvers are exact up to round-off
    /// (~1e-15 rad expected); 1e-9 leaves room for the conditioning of the 80-deg
    /// geometry while still catching any convention or sign error (those give >= 1e-3).
    #[test]
    fn noiseless_recovery_all_methods() {
        let refs = references();
        let mut worst = [0.0_f64; 4];
        for q in attitudes() {
            let obs = noiseless_obs(&q, &refs);
            for n in [2, 3] {
                for (m, method) in Method::ALL.iter().enumerate() {
                    let qe = determine(*method, &obs[..n]).unwrap();
                    let e = attitude_error_angle(&qe, &q);
                    worst[m] = worst[m].max(e);
                    assert!(
                        e < 1e-9,
                        "{method:?} with {n} obs, q = {q}: error {e:e} rad"
                    );
                    assert!(qe[3] >= 0.0 && (qe.norm() - 1.0).abs() < 1e-14);
                }
            }
        }
        eprintln!("noiseless worst errors [triad, q, quest, svd]: {worst:?}");
    }

    /// TRIAD reproduces seed algorithm 1 literally: the first body vector is mapped
    /// exactly onto the first reference vector even when the second is inconsistent
    /// (round-off tolerance 1e-15), and the second only in the plane of the first.
    #[test]
    fn triad_matches_first_vector_exactly() {
        let q = Vector4::new(0.3, -0.5, 0.1, 0.8).normalize();
        let a = attitude_matrix(&q);
        let [s, n, _] = references();
        let n_bad = quat_rotate_about(&s.cross(&n).normalize(), 0.05, &n);
        let at = triad_matrix(&(a * s), &(a * n_bad), &s, &n).unwrap();
        assert!((at * s - a * s).norm() < 1e-15);
        assert!((at * at.transpose() - Matrix3::identity()).norm() < 1e-14);
        assert!((at.determinant() - 1.0).abs() < 1e-14);
        // The second vector is off by 0.05 rad in the s-n plane: TRIAD's estimate does not
        // change at all (only the plane matters), so it matches the true attitude.
        assert!(attitude_error_angle(&quat_from_matrix(&at), &q) < 1e-14);
    }

    /// The frame's second axis taken from the vectors as they are equals the textbook
    /// `t1 x u2 / |t1 x u2|` (both unit) to round-off on random pairs of any lengths (1e-6
    /// to 1e3, a field in tesla among them) and separations from 1e-4 rad to 3 rad: within
    /// 4e-16 (a few ulps of unit components) times 1/sin of the separation, the factor by
    /// which either form's rounding is amplified in the cross product's direction. The
    /// separation test still refuses parallel and antiparallel pairs with their sine.
    #[test]
    fn triad_frame_from_unnormalised_vectors_is_the_textbook_frame() {
        let mut rng = Rng::new(17);
        for k in 0..50_000 {
            let scale = |r: &mut Rng| 10f64.powf(-6.0 + 9.0 * r.uniform());
            let v1 = rng.unit_vector() * scale(&mut rng);
            let sep = 10f64.powf(-4.0 + 4.0 * rng.uniform()) * if k % 2 == 0 { 1.0 } else { 3.0 };
            let axis = v1.cross(&rng.unit_vector()).normalize();
            let v2 = quat_rotate_about(&axis, sep, &v1).normalize() * scale(&mut rng);
            let f = triad_frame(&v1, &v2, VectorSet::Body).unwrap();
            let (t1, u2) = (v1.normalize(), v2.normalize());
            let t2 = t1.cross(&u2).normalize();
            let textbook = Matrix3::from_columns(&[t1, t2, t1.cross(&t2)]);
            assert!(
                (f - textbook).amax() <= 4e-16 / sep.sin().min(1.0) + 4e-16,
                "{v1:?} {v2:?}: {f} {textbook}"
            );
        }
        let x = Vector3::x() * 3e-5;
        for v2 in [Vector3::x() * 2.0, -Vector3::x()] {
            match triad_frame(&x, &v2, VectorSet::Reference) {
                Err(DeterminationError::ParallelVectors { sin_angle, .. }) => {
                    assert!(sin_angle < 1e-15, "{sin_angle}")
                }
                other => panic!("{other:?}"),
            }
        }
    }

    /// Rotate each body vector by a random small rotation of per-axis sigma
    /// `sig / sqrt(2)` perpendicular to it, so that the RMS angle between measured and
    /// true direction is `sig`.
    fn noisy(rng: &mut Rng, b: &Vector3<f64>, sig: f64) -> Vector3<f64> {
        let e1 = b.cross(&rng.unit_vector()).normalize();
        let e2 = b.cross(&e1);
        let th = (e1 * rng.normal() + e2 * rng.normal()) * (sig / 2f64.sqrt());
        let ang = th.norm();
        if ang == 0.0 {
            *b
        } else {
            quat_rotate_about(&(th / ang), ang, b)
        }
    }

    /// Monte Carlo: RMS attitude error (rad) of each method over `trials` random
    /// attitudes with body-vector noise `sigmas` (RMS angle) and optimal weights
    /// `w = 1 / (sigma^2 / 2)`. Also returns the largest disagreement between the three
    /// Wahba solvers.
    fn monte_carlo(
        seed: u64,
        trials: usize,
        sigmas: &[f64],
        refs: &[Vector3<f64>],
    ) -> ([f64; 4], f64) {
        let mut rng = Rng::new(seed);
        let mut sum = [0.0; 4];
        let mut max_disagree = 0.0_f64;
        let n = sigmas.len();
        for _ in 0..trials {
            let q = rng.quat();
            let a = attitude_matrix(&q);
            let mut obs = [Observation::new(Vector3::x(), Vector3::x(), 1.0); 3];
            for i in 0..n {
                let b = noisy(&mut rng, &(a * refs[i]), sigmas[i]);
                obs[i] = Observation::new(b, refs[i], 2.0 / (sigmas[i] * sigmas[i]));
            }
            let mut qs = [Vector4::zeros(); 4];
            for (m, method) in Method::ALL.iter().enumerate() {
                qs[m] = determine(*method, &obs[..n]).unwrap();
                sum[m] += attitude_error_angle(&qs[m], &q).powi(2);
            }
            for (i, j) in [(1, 2), (1, 3), (2, 3)] {
                max_disagree = max_disagree.max(attitude_error_angle(&qs[i], &qs[j]));
            }
        }
        (sum.map(|s| (s / trials as f64).sqrt()), max_disagree)
    }

    /// Predicted RMS errors (rad) from the linearised covariances, with per-axis
    /// variances `v_i = sigma_i^2 / 2`:
    /// * TRIAD (Shuster & Oh 1981), first two vectors at angle theta:
    ///   `tr P = 2 v1 + (v2 + v1 cos^2 theta) / sin^2 theta`;
    /// * Wahba with optimal weights (QUEST measurement model):
    ///   `P = [sum_i (I - r_i r_i^T) / v_i]^-1` (trace is frame independent).
    fn predicted_rms(sigmas: &[f64], refs: &[Vector3<f64>]) -> (f64, f64) {
        let v: Vec<f64> = sigmas.iter().map(|s| s * s / 2.0).collect();
        let c = refs[0].dot(&refs[1]);
        let s2 = 1.0 - c * c;
        let triad = (2.0 * v[0] + (v[1] + v[0] * c * c) / s2).sqrt();
        let mut f = Matrix3::zeros();
        for (i, vi) in v.iter().enumerate() {
            f += (Matrix3::identity() - refs[i] * refs[i].transpose()) / *vi;
        }
        (triad, f.try_inverse().unwrap().trace().sqrt())
    }

    /// Noise scaling: with sigma = 1e-3 and 1e-4 rad on both vectors (2000 trials each,
    /// different seeds), every method's RMS error scales by 10 within 10 % (small-error
    /// regime, errors are linear in the noise; the Monte Carlo scatter of each RMS is
    /// ~1.6 %, so 10 % is > 4 sigma), and matches the linearised prediction within 6 %.
    /// The three Wahba solvers agree to 1e-9 rad on the same noisy data.
    #[test]
    fn error_scales_linearly_with_noise() {
        let refs = references();
        let (hi, dis_hi) = monte_carlo(11, 2000, &[1e-3, 1e-3], &refs);
        let (lo, dis_lo) = monte_carlo(12, 2000, &[1e-4, 1e-4], &refs);
        let (p_triad, p_wahba) = predicted_rms(&[1e-3, 1e-3], &refs);
        eprintln!(
            "sigma 1e-3 RMS [triad, q, quest, svd] = {hi:?}; predicted triad {p_triad:e}, wahba {p_wahba:e}"
        );
        eprintln!(
            "sigma 1e-4 RMS = {lo:?}; ratios {:?}",
            [0, 1, 2, 3].map(|m| hi[m] / lo[m])
        );
        eprintln!("max Wahba-solver disagreement {dis_hi:e}, {dis_lo:e} rad");
        for m in 0..4 {
            let ratio = hi[m] / lo[m];
            assert!(
                (ratio / 10.0 - 1.0).abs() < 0.10,
                "{:?}: ratio {ratio}",
                Method::ALL[m]
            );
            let p = if m == 0 { p_triad } else { p_wahba };
            assert!(
                (hi[m] / p - 1.0).abs() < 0.06,
                "{:?}: {} vs predicted {p}",
                Method::ALL[m],
                hi[m]
            );
        }
        assert!(dis_hi < 1e-9 && dis_lo < 1e-9);
    }

    /// Equal noise on both vectors (sigma = 1e-3 rad, 80 deg apart): the Wahba solvers use
    /// both vectors fully and beat TRIAD, which discards part of the second; predicted
    /// RMS ratio sqrt(tr P_wahba / tr P_triad) = 0.91. Checked: Wahba < 0.97 TRIAD and the
    /// ratio within 4 % of the prediction (same noise samples for both, so the scatter of
    /// the ratio is well below the 1.6 % of each RMS).
    #[test]
    fn wahba_beats_triad_with_equal_noise() {
        let refs = references();
        let (rms, dis) = monte_carlo(21, 2000, &[1e-3, 1e-3], &refs);
        let (pt, pw) = predicted_rms(&[1e-3, 1e-3], &refs);
        eprintln!(
            "equal sigma: RMS {rms:?}, ratio {} (predicted {})",
            rms[1] / rms[0],
            pw / pt
        );
        for m in 1..4 {
            assert!(rms[m] < 0.97 * rms[0]);
            assert!(((rms[m] / rms[0]) / (pw / pt) - 1.0).abs() < 0.04);
        }
        assert!(dis < 1e-9);
    }

    /// Mission sensors: Sun 0.1 deg (first) and horizon 0.25 deg (second), 80 deg apart.
    /// Predicted RMS (see `predicted_rms`): TRIAD Sun-first 0.2059 deg, below the
    /// horizon sensor's 0.25 deg since the poorer vector only sets the rotation about the
    /// Sun line; TRIAD horizon-first 0.262 deg; Wahba with 1/sigma^2 weights 0.2042 deg.
    /// Checked: TRIAD(Sun first) < 0.25 deg and within 6 % of prediction (Monte Carlo
    /// scatter ~1.6 %), TRIAD(Sun first) < TRIAD(horizon first), and the Wahba solvers
    /// match or beat TRIAD(Sun first) (<= 1.002x, predicted 0.99x on the same samples).
    #[test]
    fn triad_dominated_by_first_vector() {
        let refs = references();
        let sig = [0.1f64.to_radians(), 0.25f64.to_radians()];
        let (rms, dis) = monte_carlo(31, 2000, &sig, &refs);
        let (pt, pw) = predicted_rms(&sig, &refs);
        let swapped_refs = [refs[1], refs[0]];
        let (rms_sw, _) = monte_carlo(31, 2000, &[sig[1], sig[0]], &swapped_refs);
        let (pt_sw, _) = predicted_rms(&[sig[1], sig[0]], &swapped_refs);
        let deg = |x: f64| x.to_degrees();
        eprintln!(
            "mission: TRIAD sun-first {:.4} deg (pred {:.4}), horizon-first {:.4} deg (pred {:.4}); q/quest/svd {:.4} {:.4} {:.4} deg (pred {:.4})",
            deg(rms[0]),
            deg(pt),
            deg(rms_sw[0]),
            deg(pt_sw),
            deg(rms[1]),
            deg(rms[2]),
            deg(rms[3]),
            deg(pw)
        );
        assert!(
            rms[0] < sig[1],
            "TRIAD {} deg not below 0.25 deg",
            deg(rms[0])
        );
        assert!((rms[0] / pt - 1.0).abs() < 0.06);
        assert!((rms_sw[0] / pt_sw - 1.0).abs() < 0.06);
        assert!(rms[0] < rms_sw[0]);
        for m in 1..4 {
            assert!(
                rms[m] <= 1.002 * rms[0],
                "{:?} {} vs TRIAD {}",
                Method::ALL[m],
                rms[m],
                rms[0]
            );
            assert!((rms[m] / pw - 1.0).abs() < 0.06);
        }
        assert!(dis < 1e-9);
    }

    /// Three noisy vectors (0.1, 0.25, 0.5 deg): the three Wahba solvers agree to 1e-9 rad
    /// (they solve the same problem; observed ~1e-14) and their common solution has a
    /// Wahba loss no larger than TRIAD's or than 1e-4-rad perturbations of it (relative
    /// tolerance 1e-12 for round-off in the loss).
    #[test]
    fn wahba_solvers_agree_and_are_optimal() {
        let refs = references();
        let sig = [
            0.1f64.to_radians(),
            0.25f64.to_radians(),
            0.5f64.to_radians(),
        ];
        let (_, dis) = monte_carlo(41, 2000, &sig, &refs);
        eprintln!("3 obs: max disagreement q/QUEST/SVD {dis:e} rad");
        assert!(dis < 1e-9);
        let mut rng = Rng::new(42);
        for _ in 0..50 {
            let q = rng.quat();
            let a = attitude_matrix(&q);
            let obs: [Observation; 3] = core::array::from_fn(|i| {
                Observation::new(
                    noisy(&mut rng, &(a * refs[i]), sig[i]),
                    refs[i],
                    2.0 / (sig[i] * sig[i]),
                )
            });
            let qq = quest(&obs).unwrap();
            let l = wahba_loss(&obs, &qq);
            assert!(
                l <= wahba_loss(
                    &obs,
                    &triad(&obs[0].body, &obs[1].body, &refs[0], &refs[1]).unwrap()
                ) * (1.0 + 1e-12)
            );
            for _ in 0..10 {
                let dq = quat_from_axis_angle(&rng.unit_vector(), 1e-4);
                assert!(l <= wahba_loss(&obs, &quat_compose(&dq, &qq)) * (1.0 + 1e-12));
            }
        }
    }

    /// Degenerate inputs give typed errors, never NaN.
    #[test]
    fn degenerate_inputs_are_errors() {
        let x = Vector3::x();
        let y = Vector3::y();
        let z0 = Vector3::zeros();
        use DeterminationError as E;
        // TRIAD: parallel, antiparallel, nearly parallel (1e-8 rad), zero, NaN.
        let near = Vector3::new(1.0, 1e-8, 0.0);
        assert!(matches!(
            triad(&x, &(x * 3.0), &x, &y),
            Err(E::ParallelVectors {
                set: VectorSet::Body,
                ..
            })
        ));
        assert!(matches!(
            triad(&x, &y, &x, &-x),
            Err(E::ParallelVectors {
                set: VectorSet::Reference,
                ..
            })
        ));
        assert!(matches!(
            triad(&x, &near, &x, &y),
            Err(E::ParallelVectors { .. })
        ));
        assert!(matches!(
            triad(&z0, &y, &x, &y),
            Err(E::ZeroVector {
                index: 0,
                set: VectorSet::Body,
                ..
            })
        ));
        assert!(matches!(
            triad(&x, &y, &x, &z0),
            Err(E::ZeroVector {
                index: 1,
                set: VectorSet::Reference,
                ..
            })
        ));
        assert!(matches!(
            triad(&Vector3::new(f64::NAN, 0.0, 1.0), &y, &x, &y),
            Err(E::NonFiniteVector { .. })
        ));
        // Just above the threshold (1e-5 rad apart) still works and is finite.
        let ok = triad(
            &x,
            &Vector3::new(1.0, 1e-5, 0.0),
            &x,
            &Vector3::new(1.0, 1e-5, 0.0),
        )
        .unwrap();
        assert!(ok.iter().all(|c| c.is_finite()));

        let o = |b: Vector3<f64>, r: Vector3<f64>, w: f64| Observation::new(b, r, w);
        for method in Method::ALL {
            assert_eq!(
                determine(method, &[]),
                Err(E::TooFewObservations { needed: 2, got: 0 })
            );
            assert_eq!(
                determine(method, &[o(x, x, 1.0)]),
                Err(E::TooFewObservations { needed: 2, got: 1 })
            );
            let r = determine(method, &[o(x, x, 1.0), o(-x, -x, 1.0)]);
            assert!(
                matches!(r, Err(E::ParallelVectors { .. })),
                "{method:?}: {r:?}"
            );
            let r = determine(method, &[o(x, x, 1.0), o(z0, y, 1.0)]);
            assert!(
                matches!(r, Err(E::ZeroVector { index: 1, .. })),
                "{method:?}: {r:?}"
            );
            let r = determine(method, &[o(x, x, 1.0), o(y, y * f64::INFINITY, 1.0)]);
            assert!(
                matches!(r, Err(E::NonFiniteVector { .. })),
                "{method:?}: {r:?}"
            );
            // Three vectors in one plane but all along one line in the other set.
            let r = determine(method, &[o(x, x, 1.0), o(y, x, 1.0), o(-y, x * 2.0, 1.0)]);
            assert!(
                matches!(
                    r,
                    Err(E::ParallelVectors {
                        set: VectorSet::Reference,
                        ..
                    })
                ),
                "{method:?}: {r:?}"
            );
        }
        for method in [Method::QMethod, Method::Quest, Method::Svd] {
            for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                let r = determine(method, &[o(x, x, 1.0), o(y, y, w)]);
                assert!(
                    matches!(r, Err(E::BadWeight { index: 1, .. })),
                    "{method:?}, w = {w}: {r:?}"
                );
            }
            // Inconsistent data with no unique optimum: three orthogonal pairs reversed,
            // b = -r, give B = -I/3 (s = (1,1,1)/3, det U det V = -1, s2 - s3 = 0) and
            // K = diag(1/3, 1/3, 1/3, -1): every 180-degree rotation is optimal.
            let r = determine(
                method,
                &[
                    o(-x, x, 1.0),
                    o(-y, y, 1.0),
                    o(-Vector3::z(), Vector3::z(), 1.0),
                ],
            );
            assert!(
                matches!(r, Err(E::NoUniqueSolution { .. })),
                "{method:?}: {r:?}"
            );
        }
        // Error messages say what was wrong.
        let msg = determine(Method::Quest, &[o(x, x, 1.0)])
            .unwrap_err()
            .to_string();
        assert!(msg.contains("at least 2") && msg.contains("got 1"), "{msg}");
    }

    /// Serde names are snake_case (`"q_method"`), checked with serde's own string
    /// deserializer.
    #[test]
    fn method_serde_names() {
        use serde::Deserialize;
        use serde::de::IntoDeserializer;
        use serde::de::value::{Error, StrDeserializer};
        for (name, m) in [
            ("triad", Method::Triad),
            ("q_method", Method::QMethod),
            ("quest", Method::Quest),
            ("svd", Method::Svd),
        ] {
            let d: StrDeserializer<'_, Error> = name.into_deserializer();
            assert_eq!(Method::deserialize(d).unwrap(), m);
        }
        let d: StrDeserializer<'_, Error> = "QMethod".into_deserializer();
        assert!(Method::deserialize(d).is_err());
    }

    /// Gyro propagation at a constant rate is exact: 1000 steps of 0.1 s at
    /// w = (0.01, -0.02, 0.03) rad/s with a bias of (1e-3, 0, -2e-3) rad/s removed equal
    /// one rotation by |w| 100 s about w (round-off growth over 1000 steps: 1e-12 rad);
    /// without the bias correction the estimate follows w + bias instead (same
    /// tolerance) and so differs from the truth by more than 0.1 rad.
    #[test]
    fn gyro_propagation_constant_rate() {
        let q0 = Vector4::new(0.3, -0.5, 0.1, 0.8).normalize();
        let w = Vector3::new(0.01, -0.02, 0.03);
        let bias = Vector3::new(1e-3, 0.0, -2e-3);
        let mut p = GyroPropagator::with_bias(q0, bias);
        let mut p0 = GyroPropagator::new(q0);
        for _ in 0..1000 {
            p.propagate(&(w + bias), 0.1);
            p0.propagate(&(w + bias), 0.1);
        }
        // A(t) = exp(-[w x] t) A(0): the frame rotation quaternion about w composed with q0.
        let expect = quat_compose(&quat_from_axis_angle(&w, w.norm() * 100.0), &q0);
        let e = attitude_error_angle(&p.attitude(), &expect);
        assert!(e < 1e-12, "error {e:e}");
        let wb = w + bias;
        let expect_biased = quat_compose(&quat_from_axis_angle(&wb, wb.norm() * 100.0), &q0);
        assert!(attitude_error_angle(&p0.attitude(), &expect_biased) < 1e-12);
        let drift = attitude_error_angle(&p0.attitude(), &expect);
        assert!(drift > 0.1, "drift {drift}");
        // A single step with the free function equals the propagator's step.
        let q1 = quat_propagate(&q0, &w, 0.1);
        let mut p1 = GyroPropagator::new(q0);
        assert!(attitude_error_angle(&p1.propagate(&w, 0.1), &q1) < 1e-15);
        p1.reset(expect);
        assert_eq!(p1.attitude(), canonical(expect));
    }
}
