//! What the spacecraft flies through, independent of its attitude: orbit, time, Earth
//! rotation, Sun and shadow, geomagnetic field and atmosphere. [`Environment::sample`]
//! evaluates all of it once per dynamics step (held through the integrator's stages, as
//! the reference scenario prescribes).
//!
//! The expensive, slowly varying part (IGRF field in N, Sun position, geodetic height,
//! GMST) can be evaluated exactly at nodes every `environment.interpolation_step_s` and
//! interpolated in between with the four-point Lagrange cubic
//!
//! ```text
//! f(t_j + u h) = -u(u-1)(u-2)/6 f[j-1] + (u+1)(u-1)(u-2)/2 f[j]
//!                - (u+1)u(u-2)/2 f[j+1] + (u+1)u(u-1)/6 f[j+2],   0 <= u < 1
//! ```
//! (exact at the nodes; error O(h^4 f'''')). Position and velocity use the cubic Hermite
//! interpolant on [t_j, t_j+1] with their exact derivatives at both nodes (v, and the
//! two-body acceleration -mu r / |r|^3), error h^4 |r''''| / 384 (2e-5 m at h = 5 s).
//! Eclipse, pressure, density and the co-rotating air are computed from the interpolated
//! values at every step. The measured effect on the reference runs is in
//! `docs/performance.md`; `null` selects the exact path.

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

impl EnvSample {
    /// GMST in [0, 2 pi), rad (reduced on demand: the simulator itself never needs it).
    pub fn gmst_rad(&self) -> f64 {
        self.gmst_unwrapped_rad.rem_euclid(std::f64::consts::TAU)
    }
}

/// The environment at one instant, in N unless named otherwise. SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSample {
    pub t_s: f64,
    pub r_n: Vector3<f64>,
    pub v_n: Vector3<f64>,
    /// Velocity relative to the (co-rotating) air, m/s.
    pub v_rel_n: Vector3<f64>,
    /// GMST, rad, continued past 2 pi (see [`EnvSample::gmst_rad`]).
    pub gmst_unwrapped_rad: f64,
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
    /// Interpolation nodes of the slow quantities (None: exact at every step).
    nodes: Option<Nodes>,
}

/// The slow, expensive quantities at one node.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slow {
    r_n: Vector3<f64>,
    v_n: Vector3<f64>,
    /// Two-body acceleration, the derivative of v_n.
    a_n: Vector3<f64>,
    b_n: Vector3<f64>,
    sun_n: Vector3<f64>,
    h_m: f64,
    /// GMST unwrapped (continuous across 2 pi) so that it interpolates.
    gmst_unwrapped: f64,
}

/// Nodes `t_j = j h` for j = -1 ..= n + 2, enough for the cubic on [0, n h].
#[derive(Debug, Clone, PartialEq)]
struct Nodes {
    h: f64,
    slow: Vec<Slow>,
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
        let mut env = Self {
            epoch,
            orbit,
            field: s.environment.magnetic_field,
            sun: s.environment.sun,
            density_scale: s.environment.density_scale,
            height: s.environment.height,
            corotating_atmosphere: s.environment.corotating_atmosphere,
            nodes: None,
        };
        // The run's interval must lie in the field model's validity (the interpolation
        // nodes just outside it use the clamped date).
        env.coefficients(0.0)?;
        env.coefficients(duration_s)?;
        if let Some(h) = s.environment.interpolation_step_s {
            env.nodes = Some(env.build_nodes(h, duration_s));
        }
        Ok(env)
    }

    /// The exact slow quantities at `t_s`.
    fn slow_exact(&self, t_s: f64) -> Slow {
        let at = self.epoch.plus_seconds(t_s);
        let gmst = at.gmst_rad();
        let st = self.orbit.state_at(t_s);
        let r_n = st.r_n;
        let a_n = -r_n * (crate::constants::MU_EARTH / r_n.norm().powi(3));
        let coeffs = self.coefficients_clamped(t_s);
        let h_m = match self.height {
            HeightModel::Geodetic => geodesy::geodetic_height(&r_n),
            HeightModel::Spherical => r_n.norm() - R_EARTH,
        };
        Slow {
            r_n,
            v_n: st.v_n,
            a_n,
            b_n: self.field_n(&coeffs, &r_n, gmst),
            sun_n: self.sun_at(&at, t_s),
            h_m,
            gmst_unwrapped: gmst,
        }
    }

    fn build_nodes(&self, h: f64, duration_s: f64) -> Nodes {
        let n = (duration_s / h).ceil() as i64;
        let mut slow: Vec<Slow> = (-1..=n + 2).map(|j| self.slow_exact(j as f64 * h)).collect();
        for j in 1..slow.len() {
            let prev = slow[j - 1].gmst_unwrapped;
            let g = &mut slow[j].gmst_unwrapped;
            *g += std::f64::consts::TAU * ((prev - *g) / std::f64::consts::TAU).round();
        }
        Nodes { h, slow }
    }

    /// The slow quantities at `t_s`: exact, or interpolated from the nodes.
    fn slow_at(&self, t_s: f64) -> Slow {
        let Some(nodes) = &self.nodes else {
            return self.slow_exact(t_s);
        };
        let x = t_s / nodes.h;
        let j = (x.floor() as i64).clamp(0, nodes.slow.len() as i64 - 4) as usize;
        let u = x - j as f64;
        // Node j sits at index j + 1 (the table starts at j = -1).
        let f = &nodes.slow[j..j + 4];
        let w = [
            -u * (u - 1.0) * (u - 2.0) / 6.0,
            (u + 1.0) * (u - 1.0) * (u - 2.0) / 2.0,
            -(u + 1.0) * u * (u - 2.0) / 2.0,
            (u + 1.0) * u * (u - 1.0) / 6.0,
        ];
        if u == 0.0 {
            return f[1];
        }
        // Hermite basis on [t_j, t_j+1] for the orbit.
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, 3.0 * u2 - 2.0 * u3, u3 - u2);
        let (p, q, dt) = (&f[1], &f[2], nodes.h);
        let mut out = Slow {
            r_n: p.r_n * h00 + p.v_n * (h10 * dt) + q.r_n * h01 + q.v_n * (h11 * dt),
            v_n: p.v_n * h00 + p.a_n * (h10 * dt) + q.v_n * h01 + q.a_n * (h11 * dt),
            a_n: Vector3::zeros(),
            b_n: Vector3::zeros(),
            sun_n: Vector3::zeros(),
            h_m: 0.0,
            gmst_unwrapped: 0.0,
        };
        for (wi, fi) in w.iter().zip(f) {
            out.b_n += fi.b_n * *wi;
            out.sun_n += fi.sun_n * *wi;
            out.h_m += fi.h_m * wi;
            out.gmst_unwrapped += fi.gmst_unwrapped * wi;
        }
        out
    }

    /// Coefficients at `t_s`, with the date clamped into the model's validity (the run's
    /// interval is checked at construction, so the clamp only keeps this total).
    fn coefficients_clamped(&self, t_s: f64) -> Coefficients {
        self.coefficients(t_s).unwrap_or_else(|_| {
            let m = igrf::model(self.generation());
            let (a, b) = m.validity();
            m.coefficients_at(self.epoch.plus_seconds(t_s).decimal_year().clamp(a, b)).expect("clamped date is valid")
        })
    }

    fn sun_at(&self, at: &Epoch, t_s: f64) -> Vector3<f64> {
        match self.sun {
            SunModel::Almanac => sun::sun_almanac(at.julian_date()),
            SunModel::Circular => sun::sun_circular(t_s),
        }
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
        self.sun_at(&self.epoch.plus_seconds(t_s), t_s)
    }

    /// Velocity of the Sun relative to the Earth in N at `t_s`, m/s (analytic for both
    /// models).
    pub fn sun_velocity(&self, t_s: f64) -> Vector3<f64> {
        self.sun_motion(t_s).1
    }

    /// Position (m), velocity (m/s) and acceleration (m/s^2) of the Sun relative to the
    /// Earth in N at `t_s`: analytic for the circular model (`a = -n^2 R`); for the
    /// almanac its formulas differentiated in time ([`sun::sun_almanac_motion`]).
    pub fn sun_motion(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        match self.sun {
            SunModel::Circular => {
                let r = sun::sun_circular(t_s);
                (r, sun::sun_circular_velocity(t_s), -r * (sun::CIRCULAR_SUN_RATE * sun::CIRCULAR_SUN_RATE))
            }
            SunModel::Almanac => sun::sun_almanac_motion(self.epoch.plus_seconds(t_s).julian_date()),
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
        let slow = self.slow_at(t_s);
        let (r_n, v_n) = (slow.r_n, slow.v_n);
        let sun_n = slow.sun_n;
        let to_sun = sun_n - r_n;
        let d = to_sun.norm();
        let eclipse = sun::in_eclipse(&r_n, &sun_n);
        let p_srp = if eclipse { 0.0 } else { sun::solar_pressure(d) };
        let rho = atmosphere::density(slow.h_m) * self.density_scale;
        let v_rel_n = if self.corotating_atmosphere {
            v_n - Vector3::new(0.0, 0.0, OMEGA_EARTH).cross(&r_n)
        } else {
            v_n
        };
        EnvSample {
            t_s,
            r_n,
            v_n,
            v_rel_n,
            gmst_unwrapped_rad: slow.gmst_unwrapped,
            b_n: slow.b_n,
            sun_n,
            sun_dir_sc_n: to_sun / d,
            eclipse,
            p_srp,
            h_m: slow.h_m,
            rho,
        }
    }

    /// Unit geomagnetic dipole axis in N at the epoch: `p_N = R3(GMST)^T p_E`,
    /// `p_E = -[g11, h11, g10] / norm` (reference scenario, "Control").
    pub fn dipole_axis_n_at_epoch(&self) -> Vector3<f64> {
        let c = self.coefficients(0.0).expect("checked at construction");
        r3(self.epoch.gmst_rad()).transpose() * igrf::dipole_axis_ecef(&c)
    }
}
