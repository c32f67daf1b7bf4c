//! The simulator's integration step: one classical RK4 step of the gyrostat
//! ([`crate::dynamics::gyrostat`], seed eqs. 7, 28-29) with every attitude-dependent
//! torque recomputed at each stage ([`crate::dynamics::torques`]: magnetic, gravity
//! gradient, drag, solar radiation), written once over [`Real`] so that it steps one run
//! (`f64`) or a batch of runs in SIMD lanes ([`Lanes`]) with the same operations.
//!
//! At each stage, with the stage's attitude matrix `A = A(q)`:
//! ```text
//! T = (m_cmd + m_res) x (A b_N)                               magnetic
//!   + k_gg (A r_N) x (I A r_N),          k_gg = 3 mu / |r|^5   gravity gradient
//!   - q_d (sum_axes arm_f A_f |c|) x c,  c = A v_hat_N         drag (exposed face per axis)
//!   - P [(sum arm_f A_f |s| (1 - rho_s)) x s
//!        + sum (arm_f x n_f) A_f |s| (2 rho_s |s| + 2/3 rho_d)], s = A s_N   SRP
//! dw/dt = I^-1 (T - w x (I w + A_w h) - A_w dh/dt),   dq/dt = 1/2 Omega(w) q
//! ```
//! The attitude-independent factors (k_gg, q_d = rho C_D |v|^2 / 2, P with the eclipse,
//! the unit flow) are formed once per step by the caller; a factor of zero switches its
//! torque off exactly as the scalar formulas' guards do.
//!
//! # The mirror rule
//!
//! This file is the batched twin of the scalar reference: [`crate::dynamics::gyrostat`]
//! (the RK4 step and the gyrostat right-hand side) and [`crate::dynamics::torques`] (the
//! torque formulas). Every expression here repeats one there **operation for operation**:
//! the same IEEE-754 operations on the same operands in the same order and association,
//! as nalgebra forms them (`(m_i0 v_0 + m_i1 v_1) + m_i2 v_2` for a product with a
//! vector, nalgebra's cross product, `(q0^2 + q2^2) + (q1^2 + q3^2)` for the 4-vector
//! norm, sums folded from zero), the same constants formed the same way (`0.5 * dt`,
//! `dt / 6`, `2/3 rho_d`), and every guard of the scalar code (`if c != 0.0`, the face on
//! the side of a component's sign, a torque switched off) as a per-lane select between the
//! same two values. The `f64` instance is then the textbook step bit for bit, and each lane
//! of a batch is the `f64` instance bit for bit ([`crate::simd`]), so a campaign's results
//! do not depend on how its runs were grouped into batches.
//!
//! Floating-point operations do not reassociate: a sum taken in another order, a factor
//! pulled out of a sum, or a product fused by hand gives other last bits, and those grow
//! into other trajectories over a run. So:
//! - a change to the physics goes into the scalar reference first (the readable form,
//!   next to its equations) and is mirrored here in the same commit;
//! - a change made only here (a faster form) must keep every operation of the reference;
//!   if it cannot, change the reference too, on purpose, and say so (the results change).
//!
//! Enforced by `tests/physics/step_mirrors_reference.rs`: one step of this file (`f64`) against
//! `gyrostat::rk4_step` with the `torques` functions, bit for bit, over random states,
//! spacecraft, wheels and environments (proptest, every torque on and off, flows and Sun
//! directions along an axis). The unit tests below repeat that over 4 000 seeded cases and
//! check every lane of a batch against the `f64` step on each instruction set; whole runs,
//! batched and alone: `tests/physics/batch_equals_single.rs`.

/// The SIMD types at the paths they had when they lived here.
pub use crate::simd::{Batch, Isa, LANES, V3};
use crate::simd::{Real, dispatch, lane_struct};
use crate::spacecraft::Face;
use nalgebra::{Matrix3, Matrix3x4};

/// A 3x3 matrix, row by row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct M3<T> {
    pub r: [V3<T>; 3],
}
lane_struct!(M3 { r });

impl<T: Real> M3<T> {
    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        M3 {
            r: std::array::from_fn(|i| V3::splat([m[(i, 0)], m[(i, 1)], m[(i, 2)]])),
        }
    }
    /// `m v` as nalgebra forms it: `(m_i0 v_0 + m_i1 v_1) + m_i2 v_2`.
    #[inline(always)]
    fn mul(&self, v: V3<T>) -> V3<T> {
        let [a, b, c] = &self.r;
        V3 {
            x: a.x * v.x + a.y * v.y + a.z * v.z,
            y: b.x * v.x + b.y * v.y + b.z * v.z,
            z: c.x * v.x + c.y * v.y + c.z * v.z,
        }
    }
}

/// A face of the box with the factors its torques use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceK<T> {
    pub arm: V3<T>,
    pub area: T,
    pub one_minus_rho_s: T,
    pub two_rho_s: T,
    pub two_thirds_rho_d: T,
    pub arm_cross_normal: V3<T>,
}
lane_struct!(FaceK {
    arm,
    area,
    one_minus_rho_s,
    two_rho_s,
    two_thirds_rho_d,
    arm_cross_normal
});

/// What is fixed for a run: mass properties, wheel axes (columns of A_w) and faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body<T> {
    pub inertia: M3<T>,
    pub inertia_inv: M3<T>,
    /// Wheel axes in B: `axes[j]` is column j of A_w (a zero column for an absent wheel).
    pub axes: [V3<T>; 4],
    pub faces: [FaceK<T>; 6],
}
lane_struct!(Body {
    inertia,
    inertia_inv,
    axes,
    faces
});

impl Body<f64> {
    pub fn new(
        inertia: &Matrix3<f64>,
        inertia_inv: &Matrix3<f64>,
        axes: &Matrix3x4<f64>,
        faces: &[Face; 6],
    ) -> Self {
        Body {
            inertia: M3::from_matrix(inertia),
            inertia_inv: M3::from_matrix(inertia_inv),
            axes: std::array::from_fn(|j| V3::splat([axes[(0, j)], axes[(1, j)], axes[(2, j)]])),
            // The same values the scalar formulas form on the fly: 1 - rho_s, 2 rho_s and
            // 2/3 rho_d are each one correctly rounded operation either way.
            faces: std::array::from_fn(|i| {
                let f = &faces[i];
                FaceK {
                    arm: (&f.arm_m).into(),
                    area: f.area_m2,
                    one_minus_rho_s: 1.0 - f.rho_s,
                    two_rho_s: 2.0 * f.rho_s,
                    two_thirds_rho_d: 2.0 / 3.0 * f.rho_d,
                    arm_cross_normal: (&f.arm_cross_normal).into(),
                }
            }),
        }
    }
}

/// The state and everything held over one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInput<T> {
    /// q_BN, scalar last.
    pub q: [T; 4],
    /// Body rate, rad/s.
    pub w: V3<T>,
    /// Wheel momenta, N m s.
    pub h: [T; 4],
    /// Wheel torque command held over the step, N m.
    pub h_dot: [T; 4],
    pub dt: T,
    /// Residual plus applied magnetorquer dipole, A m^2.
    pub dipole: V3<T>,
    /// Field, position, unit flow and spacecraft-to-Sun unit vector in N.
    pub b_n: V3<T>,
    pub r_n: V3<T>,
    pub v_hat_n: V3<T>,
    pub sun_n: V3<T>,
    /// 3 mu / |r|^5 (0: gravity gradient off).
    pub gg_k: T,
    /// rho C_D |v_rel|^2 / 2 (0: drag off).
    pub drag_q: T,
    /// Solar pressure with the eclipse (0: off or in shadow).
    pub p_srp: T,
}
lane_struct!(StepInput {
    q,
    w,
    h,
    h_dot,
    dt,
    dipole,
    b_n,
    r_n,
    v_hat_n,
    sun_n,
    gg_k,
    drag_q,
    p_srp
});

/// The state after the step, with what the caller watches for numerical trouble: the
/// quaternion's norm before renormalisation, the new rate's magnitude, and the sum of
/// every state component (non-finite if any component is: inf - inf is NaN too), each
/// formed as nalgebra forms it (`w.norm()`, `q.sum() + w.sum() + h.sum()`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput<T> {
    pub q: [T; 4],
    pub w: V3<T>,
    pub h: [T; 4],
    pub q_norm: T,
    pub w_norm: T,
    pub state_sum: T,
}
lane_struct!(StepOutput {
    q,
    w,
    h,
    q_norm,
    w_norm,
    state_sum
});

#[inline(always)]
fn attitude_matrix<T: Real>(q: &[T; 4]) -> M3<T> {
    // The operations of `frames::attitude_matrix`.
    let [x, y, z, s] = *q;
    let two = T::splat(2.0);
    let c = s * s - (x * x + y * y + z * z);
    let s2 = two * s;
    let (xy, xz, yz) = ((x * y) * two, (x * z) * two, (y * z) * two);
    let (sx, sy, sz) = (x * s2, y * s2, z * s2);
    M3 {
        r: [
            V3 {
                x: c + (x * x) * two,
                y: xy + sz,
                z: xz - sy,
            },
            V3 {
                x: xy - sz,
                y: c + (y * y) * two,
                z: yz + sx,
            },
            V3 {
                x: xz + sy,
                y: yz - sx,
                z: c + (z * z) * two,
            },
        ],
    }
}

/// The component of `u` on `axis` and the faces on its `+` and `-` sides.
#[inline(always)]
fn axis_faces<'a, T: Real>(
    faces: &'a [FaceK<T>; 6],
    u: &V3<T>,
    axis: usize,
) -> (T, &'a FaceK<T>, &'a FaceK<T>) {
    (u.get(axis), &faces[2 * axis], &faces[2 * axis + 1])
}

// Drag and radiation sum one term per axis, from the face on the side of the component's
// sign (`+` face for `c > 0`), over the axes in order. Two things keep the vector-compiled
// step free of the compiler's heuristics, each measured (issue 18: together 20 % of the
// step's instructions after an unrelated change): the axes are three calls with a constant
// axis, not a loop whose unrolling is left to the compiler; and on several lanes both
// faces' terms are computed and the results selected, not the faces' numbers (a lane-wise
// choice between two numbers loaded from memory may be turned into a choice of address
// and a scalar load per lane). Each lane does the operations of its own face either way,
// so the result is the `f64` step's bit for bit; one lane (`f64`) branches.

/// Drag torque for the unit flow `v` in B (`torques::drag_along`).
#[inline(always)]
fn drag<T: Real>(faces: &[FaceK<T>; 6], v: &V3<T>, q: T) -> V3<T> {
    let lever = drag_axis(faces, v, 0, V3::zero());
    let lever = drag_axis(faces, v, 1, lever);
    let lever = drag_axis(faces, v, 2, lever);
    lever.cross(*v).scale(-q)
}

/// The lever sum of [`drag`] with the term of `axis` added.
#[inline(always)]
fn drag_axis<T: Real>(faces: &[FaceK<T>; 6], v: &V3<T>, axis: usize, lever: V3<T>) -> V3<T> {
    let (c, p, m) = axis_faces(faces, v, axis);
    let neg = c.is_negative();
    let added = match T::one(neg) {
        Some(n) => drag_term(if n { m } else { p }, c, lever),
        None => V3::select_all(neg, drag_term(m, c, lever), drag_term(p, c, lever)),
    };
    V3::select_all(c.is_nonzero(), added, lever)
}

#[inline(always)]
fn drag_term<T: Real>(f: &FaceK<T>, c: T, lever: V3<T>) -> V3<T> {
    lever.add(f.arm.scale(f.area * c.abs()))
}

/// Solar radiation torque for the unit Sun vector `s` in B (`torques::solar_radiation`).
#[inline(always)]
fn solar_radiation<T: Real>(faces: &[FaceK<T>; 6], s: &V3<T>, p: T) -> V3<T> {
    let sums = (V3::zero(), V3::zero());
    let sums = solar_axis(faces, s, 0, sums);
    let sums = solar_axis(faces, s, 1, sums);
    let (lever, normal_part) = solar_axis(faces, s, 2, sums);
    lever.cross(*s).add(normal_part).scale(-p)
}

/// The lever and normal sums of [`solar_radiation`] with the term of `axis` added.
#[inline(always)]
fn solar_axis<T: Real>(
    faces: &[FaceK<T>; 6],
    s: &V3<T>,
    axis: usize,
    sums: (V3<T>, V3<T>),
) -> (V3<T>, V3<T>) {
    let (comp, p, m) = axis_faces(faces, s, axis);
    let neg = comp.is_negative();
    let (lever, normal_part) = match T::one(neg) {
        Some(n) => solar_term(if n { m } else { p }, comp, sums),
        None => {
            let (lm, nm) = solar_term(m, comp, sums);
            let (lp, np) = solar_term(p, comp, sums);
            (V3::select_all(neg, lm, lp), V3::select_all(neg, nm, np))
        }
    };
    let nz = comp.is_nonzero();
    (
        V3::select_all(nz, lever, sums.0),
        V3::select_all(nz, normal_part, sums.1),
    )
}

#[inline(always)]
fn solar_term<T: Real>(
    f: &FaceK<T>,
    comp: T,
    (lever, normal_part): (V3<T>, V3<T>),
) -> (V3<T>, V3<T>) {
    let c = comp.abs();
    let ac = f.area * c;
    let k = ac * (f.two_rho_s * c + f.two_thirds_rho_d);
    (
        lever.add(f.arm.scale(ac * f.one_minus_rho_s)),
        normal_part.add(f.arm_cross_normal.scale(k)),
    )
}

/// Which torques some lane needs (a zero factor leaves a torque out on its lane).
#[derive(Clone, Copy)]
struct On<T: Real> {
    gg: T::Mask,
    drag: T::Mask,
    srp: T::Mask,
}

/// Total external torque at a stage's attitude.
#[inline(always)]
fn torque<T: Real>(body: &Body<T>, s: &StepInput<T>, on: &On<T>, q: &[T; 4]) -> V3<T> {
    let a = attitude_matrix(q);
    let mut tq = s.dipole.cross(a.mul(s.b_n));
    if T::any(on.gg) {
        let r = a.mul(s.r_n);
        let gg = r.cross(body.inertia.mul(r)).scale(s.gg_k);
        tq = V3::select_all(on.gg, tq.add(gg), tq);
    }
    if T::any(on.drag) {
        let d = drag(&body.faces, &a.mul(s.v_hat_n), s.drag_q);
        tq = V3::select_all(on.drag, tq.add(d), tq);
    }
    if T::any(on.srp) {
        let sr = solar_radiation(&body.faces, &a.mul(s.sun_n), s.p_srp);
        tq = V3::select_all(on.srp, tq.add(sr), tq);
    }
    tq
}

/// `A_w h` for a 4-vector: `((a_0 h_0 + a_1 h_1) + a_2 h_2) + a_3 h_3` row by row.
#[inline(always)]
fn axes_mul<T: Real>(axes: &[V3<T>; 4], h: &[T; 4]) -> V3<T> {
    let [a, b, c, d] = axes;
    V3 {
        x: a.x * h[0] + b.x * h[1] + c.x * h[2] + d.x * h[3],
        y: a.y * h[0] + b.y * h[1] + c.y * h[2] + d.y * h[3],
        z: a.z * h[0] + b.z * h[1] + c.z * h[2] + d.z * h[3],
    }
}

struct Deriv<T> {
    q: [T; 4],
    w: V3<T>,
}

/// The state derivative at a stage (`gyrostat::deriv`): `idle` (every wheel momentum and
/// torque zero) leaves the wheel terms out, as the scalar step does.
#[inline(always)]
fn deriv<T: Real>(
    body: &Body<T>,
    s: &StepInput<T>,
    on: &On<T>,
    idle: bool,
    q: &[T; 4],
    w: &V3<T>,
    h: &[T; 4],
) -> Deriv<T> {
    let t = torque(body, s, on, q);
    let w = *w;
    let w_dot = if idle {
        body.inertia_inv.mul(t.sub(w.cross(body.inertia.mul(w))))
    } else {
        let h_body = body.inertia.mul(w).add(axes_mul(&body.axes, h));
        body.inertia_inv
            .mul(t.sub(w.cross(h_body)).sub(axes_mul(&body.axes, &s.h_dot)))
    };
    let half = T::splat(0.5);
    let qd = [
        half * (w.z * q[1] - w.y * q[2] + w.x * q[3]),
        half * (-w.z * q[0] + w.x * q[2] + w.y * q[3]),
        half * (w.y * q[0] - w.x * q[1] + w.z * q[3]),
        half * (-w.x * q[0] - w.y * q[1] - w.z * q[2]),
    ];
    Deriv { q: qd, w: w_dot }
}

#[inline(always)]
fn axpy4<T: Real>(a: &[T; 4], d: &[T; 4], k: T) -> [T; 4] {
    [
        a[0] + d[0] * k,
        a[1] + d[1] * k,
        a[2] + d[2] * k,
        a[3] + d[3] * k,
    ]
}

/// One RK4 step (`gyrostat::rk4_step` with the simulator's stage torque). `idle`: every
/// lane's wheels are idle over the step.
#[inline(always)]
pub fn rk4<T: Real>(body: &Body<T>, s: &StepInput<T>, idle: bool) -> StepOutput<T> {
    let on = On::<T> {
        gg: s.gg_k.is_nonzero(),
        drag: s.drag_q.is_nonzero(),
        srp: s.p_srp.is_nonzero(),
    };
    let dt = s.dt;
    let half = T::splat(0.5) * dt;
    let hd = s.h_dot;
    let two = T::splat(2.0);
    // The four stages in one loop, so one copy of the derivative's code: written out, the
    // four copies made the step larger than the instruction cache (32 KiB), and the rest
    // of the run loop evicted it at every step (docs/performance.md).
    let (mut q, mut w, mut h) = (s.q, s.w, s.h);
    // k1 + 2 k2 + 2 k3 + k4, added left to right as the scalar step adds them.
    let (mut sum_q, mut sum_w) = (s.q, s.w);
    for stage in 0..4 {
        let k = deriv(body, s, &on, idle, &q, &w, &h);
        if stage == 0 {
            (sum_q, sum_w) = (k.q, k.w);
        } else {
            let f = if stage == 3 { T::splat(1.0) } else { two };
            sum_q = [
                sum_q[0] + k.q[0] * f,
                sum_q[1] + k.q[1] * f,
                sum_q[2] + k.q[2] * f,
                sum_q[3] + k.q[3] * f,
            ];
            sum_w = sum_w.add(k.w.scale(f));
        }
        if stage < 3 {
            // The next stage's state: half a step from the start, the last a whole step.
            let to = if stage == 2 { dt } else { half };
            (q, w, h) = (
                axpy4(&s.q, &k.q, to),
                s.w.add(k.w.scale(to)),
                axpy4(&s.h, &hd, to),
            );
        }
    }
    let c = dt / T::splat(6.0);
    let q = [
        s.q[0] + sum_q[0] * c,
        s.q[1] + sum_q[1] * c,
        s.q[2] + sum_q[2] * c,
        s.q[3] + sum_q[3] * c,
    ];
    let w = V3 {
        x: s.w.x + sum_w.x * c,
        y: s.w.y + sum_w.y * c,
        z: s.w.z + sum_w.z * c,
    };
    // dh/dt is the same at every stage; the sum is formed as the scalar step forms it.
    let h = [
        s.h[0] + (hd[0] + hd[0] * two + hd[0] * two + hd[0]) * c,
        s.h[1] + (hd[1] + hd[1] * two + hd[1] * two + hd[1]) * c,
        s.h[2] + (hd[2] + hd[2] * two + hd[2] * two + hd[2]) * c,
        s.h[3] + (hd[3] + hd[3] * two + hd[3] * two + hd[3]) * c,
    ];
    // nalgebra's 4-vector norm: (q0^2 + q2^2) + (q1^2 + q3^2).
    let norm = ((q[0] * q[0] + q[2] * q[2]) + (q[1] * q[1] + q[3] * q[3])).sqrt();
    let q = [q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm];
    // nalgebra's sums fold from zero.
    let zero = T::splat(0.0);
    let sum = (((zero + q[0]) + q[1]) + q[2]) + q[3];
    let sum = sum + (((zero + w.x) + w.y) + w.z);
    let sum = sum + ((((zero + h[0]) + h[1]) + h[2]) + h[3]);
    StepOutput {
        q,
        w,
        h,
        q_norm: norm,
        w_norm: w.norm(),
        state_sum: sum,
    }
}

/// One RK4 step of a batch, compiled for `isa` (which must be in [`Isa::available`]).
pub fn rk4_batch(
    isa: Isa,
    body: &Body<Batch>,
    s: &StepInput<Batch>,
    idle: bool,
) -> StepOutput<Batch> {
    dispatch!(isa, |_,
                    body: &Body<Batch>,
                    s: &StepInput<Batch>,
                    idle: bool|
     -> StepOutput<Batch> { rk4(body, s, idle) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::gyrostat::{Plant, State, rk4_step};
    use crate::dynamics::torques;
    use crate::frames::{attitude_matrix as a_of, mat_vec};
    use crate::simd::Lane;
    use crate::spacecraft::{Optical, Spacecraft};
    use nalgebra::{Vector3, Vector4};
    use rand::{Rng, SeedableRng};

    /// A dispersed-looking spacecraft and step, with each torque switched on or off.
    fn case(
        rng: &mut rand_chacha::ChaCha8Rng,
        wheels: bool,
    ) -> (Spacecraft, Matrix3x4<f64>, StepInput<f64>) {
        let mut u =
            |a: f64, b: f64| a + (b - a) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64);
        let diag = Vector3::new(
            0.0975 * u(0.9, 1.1),
            0.075 * u(0.9, 1.1),
            0.0375 * u(0.9, 1.1),
        );
        let mut inertia = Matrix3::from_diagonal(&diag);
        let (ixy, ixz) = (u(-1e-3, 1e-3), u(-1e-3, 1e-3));
        inertia[(0, 1)] = ixy;
        inertia[(1, 0)] = ixy;
        inertia[(0, 2)] = ixz;
        inertia[(2, 0)] = ixz;
        let sc = Spacecraft::rectangular_box(
            9.0,
            inertia,
            Vector3::new(u(-0.02, 0.02), u(-0.02, 0.02), u(-0.02, 0.02)),
            Vector3::new(0.1, 0.2, 0.3),
            Optical {
                rho_s: 0.5,
                rho_d: 0.1,
            },
            Optical {
                rho_s: 0.1,
                rho_d: 0.2,
            },
            (u(0.0, 6.0) as usize).min(5),
            2.2,
            Vector3::zeros(),
        );
        let mut axes = Matrix3x4::zeros();
        for j in 0..3 {
            axes[(j, j)] = 1.0;
        }
        let s3 = 1.0 / 3f64.sqrt();
        for i in 0..3 {
            axes[(i, 3)] = s3;
        }
        let unit = |u: &mut dyn FnMut(f64, f64) -> f64| {
            let v = Vector3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize();
            [v.x, v.y, v.z]
        };
        let q = Vector4::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize();
        let (hw, hdw) = if wheels { (1e-3, 1e-4) } else { (0.0, 0.0) };
        let r = 6.9e6 * u(0.99, 1.01);
        let sw =
            |u: &mut dyn FnMut(f64, f64) -> f64, on: f64| if u(0.0, 1.0) < 0.8 { on } else { 0.0 };
        let s = StepInput {
            q: [q.x, q.y, q.z, q.w],
            w: V3::splat([u(-0.5, 0.5), u(-0.5, 0.5), u(-0.5, 0.5)]),
            h: std::array::from_fn(|_| hw * u(-1.0, 1.0)),
            h_dot: std::array::from_fn(|_| hdw * u(-1.0, 1.0)),
            dt: 0.1,
            dipole: V3::splat([u(-0.2, 0.2), u(-0.2, 0.2), u(-0.2, 0.2)]),
            b_n: V3::splat([u(-4e-5, 4e-5), u(-4e-5, 4e-5), u(-4e-5, 4e-5)]),
            r_n: V3::splat(unit(&mut u)).scale(r),
            v_hat_n: V3::splat(unit(&mut u)),
            sun_n: V3::splat(unit(&mut u)),
            gg_k: sw(&mut u, torques::gravity_gradient_factor(r)),
            drag_q: sw(&mut u, 0.5 * 1e-13 * 2.2 * 7.6e3 * 7.6e3),
            p_srp: sw(&mut u, 4.56e-6),
        };
        (sc, axes, s)
    }

    fn nv(v: &V3<f64>) -> Vector3<f64> {
        (*v).into()
    }

    /// The textbook step: `gyrostat::rk4_step` with the torque functions of `torques`.
    fn textbook(sc: &Spacecraft, axes: &Matrix3x4<f64>, s: &StepInput<f64>) -> StepOutput<f64> {
        let plant = Plant {
            inertia: &sc.inertia,
            inertia_inv: &sc.inertia_inv,
            wheel_axes: axes,
        };
        let x = State {
            q: Vector4::from(s.q),
            w: nv(&s.w),
            h: Vector4::from(s.h),
        };
        let (b_n, r_n, v_n, sun_n, m) = (
            nv(&s.b_n),
            nv(&s.r_n),
            nv(&s.v_hat_n),
            nv(&s.sun_n),
            nv(&s.dipole),
        );
        let (next, norm) = rk4_step(&plant, &x, &Vector4::from(s.h_dot), s.dt, |q, _| {
            let a = a_of(q);
            let mut t = torques::magnetic(&m, &mat_vec(&a, &b_n));
            if s.gg_k != 0.0 {
                t += torques::gravity_gradient_scaled(&mat_vec(&a, &r_n), &sc.inertia, s.gg_k);
            }
            if s.drag_q != 0.0 {
                t += torques::drag_along(&sc.faces, &mat_vec(&a, &v_n), s.drag_q);
            }
            if s.p_srp != 0.0 {
                t += torques::solar_radiation(&sc.faces, &mat_vec(&a, &sun_n), s.p_srp);
            }
            t
        });
        StepOutput {
            q: next.q.into(),
            w: V3::splat(next.w.into()),
            h: next.h.into(),
            q_norm: norm,
            w_norm: next.w.norm(),
            state_sum: next.q.sum() + next.w.sum() + next.h.sum(),
        }
    }

    fn bits(o: &StepOutput<f64>) -> Vec<u64> {
        o.q.iter()
            .chain(&[o.w.x, o.w.y, o.w.z])
            .chain(&o.h)
            .chain(&[o.q_norm, o.w_norm, o.state_sum])
            .map(|v| v.to_bits())
            .collect()
    }

    fn idle_of(s: &StepInput<f64>) -> bool {
        s.h.iter().chain(&s.h_dot).all(|v| *v == 0.0)
    }

    /// Tolerance: none. The `f64` step is the textbook step (nalgebra forms, the torque
    /// functions, `rk4_step`) bit for bit, with and without wheels, every torque on or off,
    /// flows and Sun vectors along an axis (a zero component picks no face).
    #[test]
    fn the_step_is_the_textbook_step_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in 0..4000 {
            let (sc, axes, mut s) = case(&mut rng, n % 3 == 0);
            if n % 7 == 0 {
                s.q = [0.0, 0.0, 0.0, 1.0];
                s.v_hat_n = V3::splat([0.0, -1.0, 0.0]);
                s.sun_n = V3::splat([1.0, 0.0, 0.0]);
            }
            let body = Body::new(&sc.inertia, &sc.inertia_inv, &axes, &sc.faces);
            assert_eq!(
                bits(&rk4(&body, &s, idle_of(&s))),
                bits(&textbook(&sc, &axes, &s)),
                "case {n}"
            );
        }
    }

    /// Tolerance: none. Each lane of a batch equals the `f64` step bit for bit on every
    /// instruction set this CPU has, for batches mixing torques switched on and off.
    #[test]
    fn every_lane_of_a_batch_is_the_single_step_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for n in 0..300 {
            let wheels = n % 2 == 0;
            let cases: Vec<_> = (0..LANES).map(|_| case(&mut rng, wheels)).collect();
            let mut body = Body::<Batch>::broadcast(&Body::new(
                &cases[0].0.inertia,
                &cases[0].0.inertia_inv,
                &cases[0].1,
                &cases[0].0.faces,
            ));
            let mut s = StepInput::<Batch>::broadcast(&cases[0].2);
            for (i, (sc, axes, si)) in cases.iter().enumerate() {
                body.set_lane(i, &Body::new(&sc.inertia, &sc.inertia_inv, axes, &sc.faces));
                s.set_lane(i, si);
            }
            for isa in Isa::available() {
                let out = rk4_batch(isa, &body, &s, !wheels);
                for (i, (sc, axes, si)) in cases.iter().enumerate() {
                    let b1 = Body::new(&sc.inertia, &sc.inertia_inv, axes, &sc.faces);
                    assert_eq!(
                        bits(&out.lane(i)),
                        bits(&rk4(&b1, si, !wheels)),
                        "batch {n} lane {i} {isa:?}"
                    );
                }
            }
        }
    }
}
