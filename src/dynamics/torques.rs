//! Disturbance and actuator torques about the centre of mass (seed 2.2, reference
//! scenario "Disturbance torques"). Pure functions of body-frame inputs; all SI.
//!
//! - Gravity gradient: `T = 3 mu / |r|^5 (r_B x I r_B)` (Wertz 1978, eq. 17-32).
//! - Drag (seed eq. 8), per face with `n_i . v_hat > 0`:
//!   `F_i = -1/2 rho C_D |v|^2 A_i (n_i . v_hat) v_hat`, `T = sum (c_i - r_cm) x F_i`.
//! - Solar radiation pressure, per lit face (`cos th = n_i . s_hat > 0`):
//!   `F_i = -P A_i cos th [(1 - rho_s) s_hat + (2 rho_s cos th + 2/3 rho_d) n_i]`
//!   (Wertz 1978, eq. 17-53 with absorbed + specular + diffuse fractions summing to 1).
//! - Magnetic: `T = m x b_B` for the residual dipole and the magnetorquers alike.

use crate::constants::MU_EARTH;
use crate::simd::Real;
use crate::spacecraft::Face;
use nalgebra::{Matrix3, Vector3};

/// Gravity-gradient torque for position `r_b` (body components, m) and inertia.
#[inline]
pub fn gravity_gradient(r_b: &Vector3<f64>, inertia: &Matrix3<f64>) -> Vector3<f64> {
    gravity_gradient_scaled(r_b, inertia, gravity_gradient_factor(r_b.norm()))
}

/// `3 mu / |r|^5`: attitude-independent, so the integrator computes it once per step
/// (over [`Real`]: for one run or lane by lane for a batch).
#[inline(always)]
pub fn gravity_gradient_factor<T: Real>(r: T) -> T {
    let r2 = r * r;
    T::splat(3.0 * MU_EARTH) / (r2 * r2 * r)
}

/// Gravity-gradient torque with the factor `k = 3 mu / |r|^5` given.
#[inline]
pub fn gravity_gradient_scaled(r_b: &Vector3<f64>, inertia: &Matrix3<f64>, k: f64) -> Vector3<f64> {
    r_b.cross(&(inertia * r_b)) * k
}

/// Aerodynamic drag torque for the air velocity relative to the spacecraft `v_rel_b`
/// (the spacecraft's velocity through the air, body components, m/s) and density `rho`.
///
/// Every exposed face's force is along `v_hat`, so the sum of torques factors as
/// `T = -q (sum_i A_i c_i arm_i) x v_hat` with `q = rho C_D |v|^2 / 2`: one cross product
/// per call instead of one per face (this runs four times per integration step). The
/// faces are the box's, in the order +x, -x, +y, -y, +z, -z: along each axis exactly the
/// face whose normal has the sign of that component is exposed, with `c = |v_hat_j|`.
#[inline]
pub fn drag(faces: &[Face; 6], v_rel_b: &Vector3<f64>, rho: f64, cd: f64) -> Vector3<f64> {
    let v2 = v_rel_b.norm_squared();
    if v2 == 0.0 || rho == 0.0 {
        return Vector3::zeros();
    }
    drag_along(faces, &(v_rel_b / v2.sqrt()), 0.5 * rho * cd * v2)
}

/// Drag torque for the unit flow direction `v_hat_b` and `q = rho C_D |v|^2 / 2` (N/m^2),
/// both attitude-independent in magnitude, so the integrator forms them once per step.
#[inline]
pub fn drag_along(faces: &[Face; 6], v_hat: &Vector3<f64>, q: f64) -> Vector3<f64> {
    let mut lever = Vector3::zeros();
    for axis in 0..3 {
        let c = v_hat[axis];
        if c != 0.0 {
            let f = &faces[2 * axis + usize::from(c < 0.0)];
            lever += f.arm_m * (f.area_m2 * c.abs());
        }
    }
    lever.cross(v_hat) * (-q)
}

/// Solar radiation pressure torque for the unit spacecraft-to-Sun direction `s_hat_b`
/// and pressure `p` (N/m^2). The caller passes `p = 0` in eclipse.
///
/// Factored like [`drag`]: `T = -P [(sum A c (1 - rho_s) arm) x s_hat
/// + sum A c (2 rho_s c + 2/3 rho_d) (arm x n)]`, with `arm x n` precomputed per face and
/// the lit face of each axis chosen by the sign of `s_hat`'s component.
#[inline]
pub fn solar_radiation(faces: &[Face; 6], s_hat_b: &Vector3<f64>, p: f64) -> Vector3<f64> {
    if p == 0.0 {
        return Vector3::zeros();
    }
    let mut lever = Vector3::zeros();
    let mut normal_part = Vector3::zeros();
    for axis in 0..3 {
        let comp = s_hat_b[axis];
        if comp != 0.0 {
            let f = &faces[2 * axis + usize::from(comp < 0.0)];
            let c = comp.abs();
            let ac = f.area_m2 * c;
            lever += f.arm_m * (ac * (1.0 - f.rho_s));
            normal_part += f.arm_cross_normal * (ac * (2.0 * f.rho_s * c + 2.0 / 3.0 * f.rho_d));
        }
    }
    (lever.cross(s_hat_b) + normal_part) * (-p)
}

/// Torque of a magnetic dipole `m` (A m^2) in the field `b_b` (T): `m x b`.
#[inline]
pub fn magnetic(m: &Vector3<f64>, b_b: &Vector3<f64>) -> Vector3<f64> {
    m.cross(b_b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spacecraft::{Optical, Spacecraft};

    fn sc(com: Vector3<f64>) -> Spacecraft {
        Spacecraft::rectangular_box(
            9.004,
            Matrix3::from_diagonal(&Vector3::new(0.0975, 0.0750, 0.0375)),
            com,
            Vector3::new(0.1, 0.2, 0.3),
            Optical {
                rho_s: 0.5,
                rho_d: 0.1,
            },
            Optical {
                rho_s: 0.1,
                rho_d: 0.1,
            },
            0,
            2.2,
            Vector3::zeros(),
        )
    }

    /// Hand case: r along a principal axis gives no torque; r at 45 deg in the x-y
    /// plane gives T_z = 3 mu / r^3 (Iy - Ix) sin(45) cos(45) ... = 1.5 mu/r^3 (Iy - Ix).
    #[test]
    fn gravity_gradient_hand_case() {
        let i = Matrix3::from_diagonal(&Vector3::new(0.0975, 0.0750, 0.0375));
        let r = 6.978137e6;
        assert!(gravity_gradient(&Vector3::new(r, 0.0, 0.0), &i).norm() == 0.0);
        let rb = Vector3::new(r, r, 0.0) / 2f64.sqrt();
        let t = gravity_gradient(&rb, &i);
        let expected = 1.5 * MU_EARTH / r.powi(3) * (0.0750 - 0.0975);
        assert!((t.z - expected).abs() < 1e-15 * expected.abs().max(1e-30) + 1e-22);
        assert!(t.x.abs() < 1e-22 && t.y.abs() < 1e-22);
    }

    /// Hand case: flow along -x hits only the -x face (area 0.06 m^2, centroid
    /// (-0.05, 0, 0)). With the CoM at (0, 0.018, 0) the arm is (-0.05, -0.018, 0) and
    /// the force (q A, 0, 0)... with v = (-v, 0, 0): F = -q A (1)(-1, 0, 0) = (q A, 0, 0);
    /// T = arm x F = (0, 0, 0.018 q A).
    #[test]
    fn drag_hand_case() {
        let s = sc(Vector3::new(0.0, 0.018, 0.0));
        let v = 7500.0;
        let rho = 1.6e-13;
        let t = drag(&s.faces, &Vector3::new(-v, 0.0, 0.0), rho, 2.2);
        let qa = 0.5 * rho * 2.2 * v * v * 0.06;
        assert!((t - Vector3::new(0.0, 0.0, 0.018 * qa)).norm() < 1e-12 * qa);
        // No CoM offset and flow along an axis: the torque vanishes by symmetry.
        let s0 = sc(Vector3::zeros());
        assert!(drag(&s0.faces, &Vector3::new(0.0, v, 0.0), rho, 2.2).norm() < 1e-25);
    }

    /// Hand case: Sun along +z lights only the +z face (rho_s = 0.5, rho_d = 0.1,
    /// A = 0.02, cos th = 1): F = -P A [(0.5) z + (1 + 1/15) z] = -P A (1.5 + 1/15) z.
    /// Arm (0.018, 0, 0.15): T = arm x F = (0, 0.018 P A (1.5667), 0).
    #[test]
    fn srp_hand_case() {
        let s = sc(Vector3::new(-0.018, 0.0, 0.0));
        let p = 4.56e-6;
        let t = solar_radiation(&s.faces, &Vector3::z(), p);
        let f = p * 0.02 * (0.5 + 1.0 + 2.0 / 30.0);
        // arm = (0, 0, 0.15) - (-0.018, 0, 0) = (0.018, 0, 0.15); arm x (0, 0, -f) = (0, 0.018 f, 0).
        assert!((t - Vector3::new(0.0, 0.018 * f, 0.0)).norm() < 1e-12 * f);
        assert_eq!(
            solar_radiation(&s.faces, &Vector3::z(), 0.0),
            Vector3::zeros()
        );
    }

    /// SRP of an oblique Sun on two faces equals the sum of each face worked alone.
    #[test]
    fn srp_oblique_is_sum_of_faces() {
        let s = sc(Vector3::new(0.018, 0.018, 0.018));
        let sh = Vector3::new(1.0, 1.0, 0.0).normalize();
        let p = 4.5e-6;
        let mut expected = Vector3::zeros();
        for idx in [0usize, 2] {
            let f = &s.faces[idx];
            let c = f.normal.dot(&sh);
            let force = -(sh * (1.0 - f.rho_s)
                + f.normal * (2.0 * f.rho_s * c + 2.0 / 3.0 * f.rho_d))
                * p
                * f.area_m2
                * c;
            expected += f.arm_m.cross(&force);
        }
        assert!((solar_radiation(&s.faces, &sh, p) - expected).norm() < 1e-20);
    }

    /// The factored, per-axis forms equal the face-by-face sums of the contract's formulas
    /// for many directions (1e-15 relative: the same terms summed in another order).
    #[test]
    fn factored_forms_equal_face_sums() {
        let s = sc(Vector3::new(0.018, -0.01, 0.018));
        let mut k = 0u64;
        let mut next = || {
            k = k
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (k >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..200 {
            let d = Vector3::new(next(), next(), next()).normalize();
            let (mut td, mut ts) = (Vector3::zeros(), Vector3::zeros());
            let (rho, cd, v, p) = (1.6e-13, 2.2, 7500.0, 4.5e-6);
            for f in &s.faces {
                let c = f.normal.dot(&d);
                if c > 0.0 {
                    td += f
                        .arm_m
                        .cross(&(d * (-0.5 * rho * cd * v * v * f.area_m2 * c)));
                    let force = -(d * (1.0 - f.rho_s)
                        + f.normal * (2.0 * f.rho_s * c + 2.0 / 3.0 * f.rho_d))
                        * p
                        * f.area_m2
                        * c;
                    ts += f.arm_m.cross(&force);
                }
            }
            assert!((drag(&s.faces, &(d * v), rho, cd) - td).norm() <= 1e-14 * td.norm() + 1e-30);
            assert!((solar_radiation(&s.faces, &d, p) - ts).norm() <= 1e-14 * ts.norm() + 1e-30);
        }
    }

    #[test]
    fn magnetic_torque_is_cross_product() {
        let m = Vector3::new(0.31, 0.0, 0.0);
        let b = Vector3::new(0.0, 2e-5, 0.0);
        assert!((magnetic(&m, &b) - Vector3::new(0.0, 0.0, 0.31 * 2e-5)).norm() < 1e-20);
    }
}
