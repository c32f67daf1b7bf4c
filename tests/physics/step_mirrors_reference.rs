//! The mirror rule of `src/dynamics/step.rs` (its module docs, and docs/models.md section
//! 9): the simulator's integration step, written once over `Real` for one run and for a
//! batch in SIMD lanes, repeats the scalar reference (`dynamics::gyrostat::rk4_step` with
//! the `dynamics::torques` functions) operation for operation.
//!
//! Tolerance: none. The same IEEE-754 operations in the same order give the same bits, so
//! every component of the new state, the quaternion's norm before renormalisation, |w|
//! and the state's sum must be equal bit for bit. A reordered sum or a factored product
//! in either file changes last bits on some inputs; random states over several decades of
//! magnitude, every torque on and off, idle and spinning wheels, and flows and Sun
//! directions along an axis (where a guard decides which face counts) are there to find
//! such an input, and proptest shrinks it to a small case.

use adcs_mc::dynamics::gyrostat::{Plant, State, rk4_step};
use adcs_mc::dynamics::step::{Body, StepInput, StepOutput, rk4};
use adcs_mc::dynamics::torques;
use adcs_mc::frames::{attitude_matrix, mat_vec};
use adcs_mc::simd::V3;
use adcs_mc::spacecraft::{Optical, Spacecraft};
use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};
use proptest::prelude::*;

/// A 3-vector with components in `-1..1` times a power of ten in `lo..hi`, each
/// component its own magnitude (so that sums mix magnitudes and any reordering shows).
fn vec3(lo: i32, hi: i32) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3((-1.0f64..1.0, lo..hi))
        .prop_map(|c| Vector3::from_fn(|i, _| c[i].0 * 10f64.powi(c[i].1)))
}

/// A unit vector: a random direction, or a body axis (a zero component picks no face).
fn unit() -> impl Strategy<Value = Vector3<f64>> {
    prop_oneof![
        3 => prop::array::uniform3(-1.0f64..1.0)
            .prop_filter("a direction", |v| Vector3::from(*v).norm() > 1e-3)
            .prop_map(|v| Vector3::from(v).normalize()),
        1 => (0usize..3, prop::bool::ANY).prop_map(|(axis, neg)| {
            let mut v = Vector3::zeros();
            v[axis] = if neg { -1.0 } else { 1.0 };
            v
        }),
    ]
}

/// An attitude: a random unit quaternion, or the identity.
fn quaternion() -> impl Strategy<Value = Vector4<f64>> {
    prop_oneof![
        4 => prop::array::uniform4(-1.0f64..1.0)
            .prop_filter("a rotation", |q| Vector4::from(*q).norm() > 1e-3)
            .prop_map(|q| Vector4::from(q).normalize()),
        1 => Just(Vector4::new(0.0, 0.0, 0.0, 1.0)),
    ]
}

/// A box spacecraft around the 6U reference with dispersed inertia (products of inertia
/// included), centre of mass, size, optical properties and panel face.
fn spacecraft() -> impl Strategy<Value = Spacecraft> {
    (
        prop::array::uniform3(0.8f64..1.2),
        prop::array::uniform3(-2e-3f64..2e-3),
        prop::array::uniform3(-0.02f64..0.02),
        prop::array::uniform3(0.05f64..0.4),
        (0.0f64..0.9, 0.0f64..0.1),
        (0.0f64..0.9, 0.0f64..0.1),
        0usize..6,
        1.8f64..2.6,
    )
        .prop_map(|(diag, prod, com, dims, body, panel, face, cd)| {
            let mut inertia = Matrix3::from_diagonal(&Vector3::new(
                0.0975 * diag[0],
                0.075 * diag[1],
                0.0375 * diag[2],
            ));
            for (k, (i, j)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
                inertia[(i, j)] = prod[k];
                inertia[(j, i)] = prod[k];
            }
            Spacecraft::rectangular_box(
                9.0,
                inertia,
                Vector3::from(com),
                Vector3::from(dims),
                Optical {
                    rho_s: body.0,
                    rho_d: body.1,
                },
                Optical {
                    rho_s: panel.0,
                    rho_d: panel.1,
                },
                face,
                cd,
                Vector3::zeros(),
            )
        })
}

/// Wheel axes: three orthogonal wheels, with or without a skewed fourth.
fn wheel_axes() -> impl Strategy<Value = Matrix3x4<f64>> {
    prop::bool::ANY.prop_map(|fourth| {
        let mut a = Matrix3x4::zeros();
        for j in 0..3 {
            a[(j, j)] = 1.0;
        }
        if fourth {
            let s3 = 1.0 / 3f64.sqrt();
            for i in 0..3 {
                a[(i, 3)] = s3;
            }
        }
        a
    })
}

/// Wheel momenta and torque commands: all zero (the idle form of the step, all of
/// detumbling) or spinning.
fn wheels() -> impl Strategy<Value = ([f64; 4], [f64; 4])> {
    prop_oneof![
        1 => Just(([0.0; 4], [0.0; 4])),
        2 => (
            prop::array::uniform4(-5e-2f64..5e-2),
            prop::array::uniform4(-2e-3f64..2e-3),
        ),
    ]
}

/// A torque factor that is on (a value in `range`: dynamic pressure or solar pressure,
/// N/m^2) or off (exactly zero).
fn factor(range: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    prop_oneof![1 => Just(0.0), 3 => range]
}

/// The step's input: state, wheel command, dipole and the held environment.
fn step_input() -> impl Strategy<Value = StepInput<f64>> {
    (
        (quaternion(), vec3(-4, 0), wheels()),
        (
            prop_oneof![Just(0.1), Just(0.05), 0.01f64..1.0],
            vec3(-4, 0),
            vec3(-6, -4),
        ),
        (6.6e6f64..7.4e6, unit(), unit(), unit()),
        (
            prop::bool::weighted(0.75),
            factor(1e-6..1e-3),
            factor(1e-6..1e-5),
        ),
    )
        .prop_map(
            |((q, w, (h, h_dot)), (dt, dipole, b_n), (r, r_dir, v_hat, sun), (gg, drag, srp))| {
                let v = |x: &Vector3<f64>| V3::splat([x.x, x.y, x.z]);
                StepInput {
                    q: [q.x, q.y, q.z, q.w],
                    w: v(&w),
                    h,
                    h_dot,
                    dt,
                    dipole: v(&dipole),
                    b_n: v(&b_n),
                    r_n: v(&(r_dir * r)),
                    v_hat_n: v(&v_hat),
                    sun_n: v(&sun),
                    // 3 mu / r^5 of the position when on, as the simulator forms it.
                    gg_k: if gg {
                        torques::gravity_gradient_factor(r)
                    } else {
                        0.0
                    },
                    drag_q: drag,
                    p_srp: srp,
                }
            },
        )
}

/// The scalar reference: `gyrostat::rk4_step` with each stage's torque from the
/// `torques` functions at the stage's attitude, a factor of zero leaving its torque out,
/// and the step's watched quantities formed as nalgebra forms them.
fn reference(sc: &Spacecraft, axes: &Matrix3x4<f64>, s: &StepInput<f64>) -> StepOutput<f64> {
    let nv = |v: &V3<f64>| -> Vector3<f64> { (*v).into() };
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
        let a = attitude_matrix(q);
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

/// Every output of a step as bits, named, for a readable failure.
fn bits(o: &StepOutput<f64>) -> Vec<(&'static str, u64)> {
    let names = [
        "q0",
        "q1",
        "q2",
        "q3",
        "wx",
        "wy",
        "wz",
        "h0",
        "h1",
        "h2",
        "h3",
        "q_norm",
        "w_norm",
        "state_sum",
    ];
    let (w, watched) = ([o.w.x, o.w.y, o.w.z], [o.q_norm, o.w_norm, o.state_sum]);
    let values = o.q.iter().chain(&w).chain(&o.h).chain(&watched);
    names.into_iter().zip(values.map(|v| v.to_bits())).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// One step of `dynamics::step` (`f64`) is the scalar reference's step bit for bit.
    #[test]
    fn the_step_mirrors_gyrostat_and_torques_bit_for_bit(
        sc in spacecraft(),
        axes in wheel_axes(),
        s in step_input(),
    ) {
        // The simulator takes the idle form exactly when rk4_step does: every wheel
        // momentum and torque zero.
        let idle = s.h.iter().chain(&s.h_dot).all(|v| *v == 0.0);
        let body = Body::new(&sc.inertia, &sc.inertia_inv, &axes, &sc.faces);
        prop_assert_eq!(bits(&rk4(&body, &s, idle)), bits(&reference(&sc, &axes, &s)));
    }
}
