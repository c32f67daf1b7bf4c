//! What the spacecraft flies through, independent of its attitude: orbit, time, Earth
//! rotation, Sun and shadow, geomagnetic field and atmosphere. [`Environment::sample`]
//! evaluates all of it once per dynamics step (held through the integrator's stages, as
//! the reference scenario prescribes).

pub mod atmosphere;
pub mod geodesy;
pub mod igrf;
pub mod orbit;
pub mod sun;
pub mod time;

use crate::constants::{OMEGA_EARTH, R_EARTH};
use crate::frames::r3;
use crate::sim::scenario::{FieldModelKind, HeightModel, Scenario};
use igrf::{Coefficients, IgrfGeneration};
use nalgebra::Vector3;
use orbit::KeplerOrbit;
use sun::SunModel;
use time::Epoch;

/// The environment at one instant, in N unless named otherwise. SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSample {
    pub t_s: f64,
    pub r_n: Vector3<f64>,
    pub v_n: Vector3<f64>,
    /// Velocity relative to the (co-rotating) air, m/s.
    pub v_rel_n: Vector3<f64>,
    /// GMST, rad.
    pub gmst_rad: f64,
    /// Geomagnetic field in N, T.
    pub b_n: Vector3<f64>,
    /// Earth-to-Sun vector, m.
    pub sun_n: Vector3<f64>,
    /// Unit spacecraft-to-Sun direction.
    pub sun_dir_sc_n: Vector3<f64>,
    pub eclipse: bool,
    /// Solar radiation pressure at the spacecraft (0 in eclipse), N/m^2.
    pub p_srp: f64,
    /// Height used by the atmosphere, m.
    pub h_m: f64,
    /// Air density (scaled), kg/m^3.
    pub rho: f64,
}

/// The environment models of a scenario.
#[derive(Debug, Clone)]
pub struct Environment {
    pub epoch: Epoch,
    pub orbit: KeplerOrbit,
    pub field: FieldModelKind,
    pub sun: SunModel,
    pub density_scale: f64,
    pub height: HeightModel,
    pub corotating_atmosphere: bool,
}

/// Errors building the environment.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error("epoch_utc: {0}")]
    Epoch(#[from] time::TimeError),
    #[error("environment.magnetic_field: {0}")]
    Field(#[from] igrf::IgrfError),
}

impl Environment {
    /// Builds the models and checks that the field model covers the whole run
    /// `[0, duration_s]`.
    pub fn from_scenario(s: &Scenario, duration_s: f64) -> Result<Self, EnvError> {
        let epoch = Epoch::parse_iso8601(&s.epoch_utc)?;
        let o = &s.orbit;
        let orbit = KeplerOrbit::new(
            o.semi_major_axis_m,
            o.eccentricity,
            o.inclination_deg.to_radians(),
            o.raan_deg.to_radians(),
            o.arg_perigee_deg.to_radians(),
            o.true_anomaly_deg.to_radians(),
        );
        let env = Self {
            epoch,
            orbit,
            field: s.environment.magnetic_field,
            sun: s.environment.sun,
            density_scale: s.environment.density_scale,
            height: s.environment.height,
            corotating_atmosphere: s.environment.corotating_atmosphere,
        };
        env.coefficients(0.0)?;
        env.coefficients(duration_s)?;
        Ok(env)
    }

    fn generation(&self) -> IgrfGeneration {
        match self.field {
            FieldModelKind::Igrf13 => IgrfGeneration::Igrf13,
            FieldModelKind::Igrf14 | FieldModelKind::Dipole => IgrfGeneration::Igrf14,
        }
    }

    /// Gauss coefficients at `t_s` after the epoch.
    pub fn coefficients(&self, t_s: f64) -> Result<Coefficients, igrf::IgrfError> {
        igrf::model(self.generation()).coefficients_at(self.epoch.plus_seconds(t_s).decimal_year())
    }

    /// Earth-to-Sun vector in N at `t_s`, m.
    pub fn sun_position(&self, t_s: f64) -> Vector3<f64> {
        match self.sun {
            SunModel::Almanac => sun::sun_almanac(self.epoch.plus_seconds(t_s).julian_date()),
            SunModel::Circular => sun::sun_circular(t_s),
        }
    }

    /// Velocity of the Sun relative to the Earth in N at `t_s`, m/s: analytic for the
    /// circular model, a central difference over +-60 s for the almanac (relative error
    /// ~1e-9, far below the model's own accuracy).
    pub fn sun_velocity(&self, t_s: f64) -> Vector3<f64> {
        match self.sun {
            SunModel::Circular => sun::sun_circular_velocity(t_s),
            SunModel::Almanac => (self.sun_position(t_s + 60.0) - self.sun_position(t_s - 60.0)) / 120.0,
        }
    }

    /// Geomagnetic field in N (T) at position `r_n` and time `t_s` with GMST `gmst`.
    pub fn field_n(&self, coeffs: &Coefficients, r_n: &Vector3<f64>, gmst: f64) -> Vector3<f64> {
        let rot = r3(gmst);
        let r_e = rot * r_n;
        let b_e = match self.field {
            FieldModelKind::Dipole => igrf::dipole_field_ecef(coeffs, &r_e),
            _ => coeffs.field_ecef(&r_e),
        };
        rot.transpose() * b_e
    }

    /// Everything at `t_s` after the epoch.
    pub fn sample(&self, t_s: f64) -> EnvSample {
        let at = self.epoch.plus_seconds(t_s);
        let gmst = at.gmst_rad();
        let st = self.orbit.state_at(t_s);
        let (r_n, v_n) = (st.r_n, st.v_n);
        // The run's whole interval was checked at construction; a clamp keeps this total.
        let coeffs = self.coefficients(t_s).unwrap_or_else(|_| {
            let m = igrf::model(self.generation());
            let (a, b) = m.validity();
            m.coefficients_at(at.decimal_year().clamp(a, b)).expect("clamped date is valid")
        });
        let b_n = self.field_n(&coeffs, &r_n, gmst);
        let sun_n = match self.sun {
            SunModel::Almanac => sun::sun_almanac(at.julian_date()),
            SunModel::Circular => sun::sun_circular(t_s),
        };
        let to_sun = sun_n - r_n;
        let d = to_sun.norm();
        let eclipse = sun::in_eclipse(&r_n, &sun_n);
        let p_srp = if eclipse { 0.0 } else { sun::solar_pressure(d) };
        let h_m = match self.height {
            HeightModel::Geodetic => geodesy::geodetic_height(&r_n),
            HeightModel::Spherical => r_n.norm() - R_EARTH,
        };
        let rho = atmosphere::density(h_m) * self.density_scale;
        let v_rel_n = if self.corotating_atmosphere {
            v_n - Vector3::new(0.0, 0.0, OMEGA_EARTH).cross(&r_n)
        } else {
            v_n
        };
        EnvSample { t_s, r_n, v_n, v_rel_n, gmst_rad: gmst, b_n, sun_n, sun_dir_sc_n: to_sun / d, eclipse, p_srp, h_m, rho }
    }

    /// Unit geomagnetic dipole axis in N at the epoch: `p_N = R3(GMST)^T p_E`,
    /// `p_E = -[g11, h11, g10] / norm` (reference scenario, "Control").
    pub fn dipole_axis_n_at_epoch(&self) -> Vector3<f64> {
        let c = self.coefficients(0.0).expect("checked at construction");
        r3(self.epoch.gmst_rad()).transpose() * igrf::dipole_axis_ecef(&c)
    }
}
