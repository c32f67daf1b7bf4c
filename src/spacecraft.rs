//! The spacecraft as the physics sees it: mass properties, the six-face surface model and
//! the residual magnetic dipole (seed 1.1; reference scenario "Spacecraft").
//!
//! The body frame B has its origin at the centre of mass and its axes along the principal
//! axes of the *nominal* inertia. A dispersed inertia is a full symmetric matrix in B.
//! Face centroids are given from the geometric centre of the box; torque arms are
//! `c_i - r_cm`, with `r_cm` the centre-of-mass offset from the geometric centre.

use nalgebra::{Matrix3, Vector3};

/// One flat face of the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    /// Outward unit normal in B.
    pub normal: Vector3<f64>,
    /// Area, m^2.
    pub area_m2: f64,
    /// Centroid relative to the centre of mass, m (`c_i - r_cm`): the torque arm.
    pub arm_m: Vector3<f64>,
    /// Specular reflectivity.
    pub rho_s: f64,
    /// Diffuse reflectivity (absorbed fraction is 1 - rho_s - rho_d).
    pub rho_d: f64,
    /// `arm x normal`, constant for the face (used by the SRP torque).
    pub arm_cross_normal: Vector3<f64>,
}

/// Optical coefficients of a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optical {
    pub rho_s: f64,
    pub rho_d: f64,
}

/// The spacecraft model used by the torques and the dynamics.
#[derive(Debug, Clone, PartialEq)]
pub struct Spacecraft {
    pub mass_kg: f64,
    /// Inertia about the centre of mass in B, kg m^2 (symmetric, positive definite).
    pub inertia: Matrix3<f64>,
    pub inertia_inv: Matrix3<f64>,
    /// Centre-of-mass offset from the geometric centre, m.
    pub com_offset_m: Vector3<f64>,
    /// Faces in the order +x, -x, +y, -y, +z, -z.
    pub faces: [Face; 6],
    pub drag_coefficient: f64,
    /// Residual magnetic dipole, A m^2.
    pub residual_dipole_am2: Vector3<f64>,
}

use crate::scenario::SpacecraftSpec;
pub use crate::scenario::face_index;

impl Spacecraft {
    /// The spacecraft of a validated scenario's `spacecraft` section.
    pub fn from_spec(sc: &SpacecraftSpec) -> Self {
        Spacecraft::rectangular_box(
            sc.mass_kg,
            Matrix3::from_fn(|i, j| sc.inertia_kg_m2[i][j]),
            Vector3::from(sc.com_offset_m),
            Vector3::from(sc.dimensions_m),
            Optical {
                rho_s: sc.body_optical.specular,
                rho_d: sc.body_optical.diffuse,
            },
            Optical {
                rho_s: sc.panel_optical.specular,
                rho_d: sc.panel_optical.diffuse,
            },
            face_index(&sc.solar_panel_face)
                .expect("a validated scenario: its panel face is one of six"),
            sc.drag_coefficient,
            Vector3::from(sc.residual_dipole_am2),
        )
    }

    /// A rectangular box of edge lengths `dims_m` (x, y, z) whose face `panel_face`
    /// carries the solar panel with its own optical coefficients.
    #[allow(clippy::too_many_arguments)]
    pub fn rectangular_box(
        mass_kg: f64,
        inertia: Matrix3<f64>,
        com_offset_m: Vector3<f64>,
        dims_m: Vector3<f64>,
        body: Optical,
        panel: Optical,
        panel_face: usize,
        drag_coefficient: f64,
        residual_dipole_am2: Vector3<f64>,
    ) -> Self {
        let mut faces = [Face {
            normal: Vector3::zeros(),
            area_m2: 0.0,
            arm_m: Vector3::zeros(),
            rho_s: 0.0,
            rho_d: 0.0,
            arm_cross_normal: Vector3::zeros(),
        }; 6];
        for axis in 0..3 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let area = dims_m[u] * dims_m[v];
            for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
                let idx = 2 * axis + k;
                let mut n = Vector3::zeros();
                n[axis] = sign;
                let opt = if idx == panel_face { panel } else { body };
                let arm = n * (0.5 * dims_m[axis]) - com_offset_m;
                faces[idx] = Face {
                    normal: n,
                    area_m2: area,
                    arm_m: arm,
                    rho_s: opt.rho_s,
                    rho_d: opt.rho_d,
                    arm_cross_normal: arm.cross(&n),
                };
            }
        }
        let inertia_inv = inertia.try_inverse().unwrap_or_else(Matrix3::zeros);
        Self {
            mass_kg,
            inertia,
            inertia_inv,
            com_offset_m,
            faces,
            drag_coefficient,
            residual_dipole_am2,
        }
    }

    /// Smallest principal moment of inertia, kg m^2.
    pub fn min_principal_inertia(&self) -> f64 {
        self.inertia.symmetric_eigenvalues().min()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 6U box of the contract: areas 0.06, 0.03, 0.02 m^2, centroids at 0.05, 0.10,
    /// 0.15 m, arms shifted by the CoM offset; the panel on +x.
    #[test]
    fn reference_box_faces() {
        let sc = Spacecraft::rectangular_box(
            9.004,
            Matrix3::from_diagonal(&Vector3::new(0.0975, 0.0750, 0.0375)),
            Vector3::new(0.018, 0.018, 0.018),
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
            Vector3::new(0.01, 0.01, 0.01),
        );
        let areas = [0.06, 0.06, 0.03, 0.03, 0.02, 0.02];
        let offs = [0.05, 0.05, 0.10, 0.10, 0.15, 0.15];
        for (i, f) in sc.faces.iter().enumerate() {
            assert!((f.area_m2 - areas[i]).abs() < 1e-15);
            let c = f.arm_m + sc.com_offset_m;
            assert!((c.dot(&f.normal) - offs[i]).abs() < 1e-15);
        }
        assert_eq!(sc.faces[0].rho_s, 0.1);
        assert_eq!(sc.faces[1].rho_s, 0.5);
        assert_eq!(face_index("-y"), Some(3));
        assert!((sc.min_principal_inertia() - 0.0375).abs() < 1e-15);
    }
}
