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
//!
//! The interpolation and what follows it are written once over [`Real`]: one run samples
//! in `f64`, and a batch of runs on the same node grid samples all its runs at once in
//! SIMD lanes (`BatchEnvironment`), each lane bit for bit the run's own sample (tested).

pub mod atmosphere;
pub mod geodesy;
pub mod igrf;
pub mod orbit;
pub mod sun;
pub mod time;

use crate::constants::{OMEGA_EARTH, R_EARTH};
use crate::dynamics::lanes::{lane_struct, Lane, Lanes, Real, V3};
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
    nodes: Option<Nodes<f64>>,
}

/// The slow, expensive quantities at one node, for one run (`f64`) or for a batch of runs
/// side by side ([`Lanes`]: lane i holds run i's node).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Slow<T> {
    r_n: V3<T>,
    v_n: V3<T>,
    /// Two-body acceleration, the derivative of v_n.
    a_n: V3<T>,
    b_n: V3<T>,
    sun_n: V3<T>,
    h_m: T,
    /// GMST unwrapped (continuous across 2 pi) so that it interpolates.
    gmst_unwrapped: T,
}
lane_struct!(Slow { r_n, v_n, a_n, b_n, sun_n, h_m, gmst_unwrapped });

/// Nodes `t_j = j h` for j = -1 ..= n + 2, enough for the cubic on [0, n h].
#[derive(Debug, Clone, PartialEq)]
struct Nodes<T> {
    h: f64,
    slow: Vec<Slow<T>>,
}

/// [`EnvSample`] over a number type: one run's, or a batch's lane by lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample<T: Real> {
    pub t_s: T,
    pub r_n: V3<T>,
    pub v_n: V3<T>,
    pub v_rel_n: V3<T>,
    pub gmst_unwrapped_rad: T,
    pub b_n: V3<T>,
    pub sun_n: V3<T>,
    pub sun_dir_sc_n: V3<T>,
    pub eclipse: T::Mask,
    pub p_srp: T,
    pub h_m: T,
    pub rho: T,
}

impl From<&Sample<f64>> for EnvSample {
    fn from(s: &Sample<f64>) -> Self {
        EnvSample {
            t_s: s.t_s,
            r_n: s.r_n.into(),
            v_n: s.v_n.into(),
            v_rel_n: s.v_rel_n.into(),
            gmst_unwrapped_rad: s.gmst_unwrapped_rad,
            b_n: s.b_n.into(),
            sun_n: s.sun_n.into(),
            sun_dir_sc_n: s.sun_dir_sc_n.into(),
            eclipse: s.eclipse,
            p_srp: s.p_srp,
            h_m: s.h_m,
            rho: s.rho,
        }
    }
}

lane_struct!(Sample { t_s, r_n, v_n, v_rel_n, gmst_unwrapped_rad, b_n, sun_n, sun_dir_sc_n, eclipse, p_srp, h_m, rho });

/// The slow quantities at `t_s` interpolated from the nodes (module doc): the weights
/// depend on the time only, so a batch whose runs share the nodes' times shares them.
/// The operations are those of the nalgebra forms this replaced, in the same order.
#[inline(always)]
fn interpolate<T: Real>(nodes: &Nodes<T>, t_s: f64) -> Slow<T> {
    let x = t_s / nodes.h;
    let j = (x.floor() as i64).clamp(0, nodes.slow.len() as i64 - 4) as usize;
    let u = x - j as f64;
    // Node j sits at index j + 1 (the table starts at j = -1).
    let f = &nodes.slow[j..j + 4];
    if u == 0.0 {
        return f[1];
    }
    let w = [
        -u * (u - 1.0) * (u - 2.0) / 6.0,
        (u + 1.0) * (u - 1.0) * (u - 2.0) / 2.0,
        -(u + 1.0) * u * (u - 2.0) / 2.0,
        (u + 1.0) * u * (u - 1.0) / 6.0,
    ];
    // Hermite basis on [t_j, t_j+1] for the orbit.
    let (u2, u3) = (u * u, u * u * u);
    let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, 3.0 * u2 - 2.0 * u3, u3 - u2);
    let (p, q, dt) = (&f[1], &f[2], nodes.h);
    let k = T::splat;
    let (h00, h10, h01, h11) = (k(h00), k(h10 * dt), k(h01), k(h11 * dt));
    let mut out = Slow {
        r_n: p.r_n.scale(h00).add(p.v_n.scale(h10)).add(q.r_n.scale(h01)).add(q.v_n.scale(h11)),
        v_n: p.v_n.scale(h00).add(p.a_n.scale(h10)).add(q.v_n.scale(h01)).add(q.a_n.scale(h11)),
        a_n: V3::zero(),
        b_n: V3::zero(),
        sun_n: V3::zero(),
        h_m: k(0.0),
        gmst_unwrapped: k(0.0),
    };
    for (wi, fi) in w.iter().zip(f) {
        let wi = k(*wi);
        out.b_n = out.b_n.add(fi.b_n.scale(wi));
        out.sun_n = out.sun_n.add(fi.sun_n.scale(wi));
        out.h_m = out.h_m + fi.h_m * wi;
        out.gmst_unwrapped = out.gmst_unwrapped + fi.gmst_unwrapped * wi;
    }
    out
}

/// Everything at `t_s` from the slow quantities there: shadow, pressure, density and the
/// flow.
#[inline(always)]
fn finish<T: Real>(slow: &Slow<T>, t_s: f64, density_scale: T, corotating: bool) -> Sample<T> {
    let (r_n, v_n, sun_n) = (slow.r_n, slow.v_n, slow.sun_n);
    let to_sun = sun_n.sub(r_n);
    let d = to_sun.norm();
    let eclipse = sun::in_eclipse(&r_n, &sun_n);
    let p_srp = T::select(eclipse, T::splat(0.0), sun::solar_pressure(d));
    let rho = slow.h_m.map(atmosphere::density) * density_scale;
    let v_rel_n = if corotating { v_n.sub(V3::splat([0.0, 0.0, OMEGA_EARTH]).cross(r_n)) } else { v_n };
    Sample {
        t_s: T::splat(t_s),
        r_n,
        v_n,
        v_rel_n,
        gmst_unwrapped_rad: slow.gmst_unwrapped,
        b_n: slow.b_n,
        sun_n,
        sun_dir_sc_n: to_sun.div(d),
        eclipse,
        p_srp,
        h_m: slow.h_m,
        rho,
    }
}

/// The environments of a batch of runs whose samples fall at the same times on the same
/// node grid (they may differ in orbit, epoch, field, density scale: everything that is in
/// the nodes), their nodes interleaved lane by lane so that a batch samples all its runs'
/// environments at once.
#[derive(Debug, Clone)]
pub(crate) struct BatchEnvironment<const N: usize> {
    nodes: Nodes<Lanes<N>>,
    density_scale: Lanes<N>,
    corotating: bool,
}

impl<const N: usize> BatchEnvironment<N> {
    /// None unless every environment (at most `N`; missing lanes repeat the first) is
    /// interpolated on the same node grid with the same air model.
    pub(crate) fn new(envs: &[&Environment]) -> Option<Self> {
        let first = envs.first()?;
        let n0 = first.nodes.as_ref()?;
        if envs.len() > N
            || envs.iter().any(|e| {
                e.corotating_atmosphere != first.corotating_atmosphere
                    || e.nodes.as_ref().is_none_or(|n| n.h != n0.h || n.slow.len() != n0.slow.len())
            })
        {
            return None;
        }
        let mut slow: Vec<Slow<Lanes<N>>> = n0.slow.iter().map(Lane::broadcast).collect();
        let mut density_scale = Lanes::broadcast(&first.density_scale);
        for (i, e) in envs.iter().enumerate().skip(1) {
            let nodes = e.nodes.as_ref().expect("checked");
            for (b, one) in slow.iter_mut().zip(&nodes.slow) {
                b.set_lane(i, one);
            }
            density_scale.set_lane(i, &e.density_scale);
        }
        Some(Self { nodes: Nodes { h: n0.h, slow }, density_scale, corotating: first.corotating_atmosphere })
    }

    /// Every run's [`Environment::sample`] at `t_s`, lane by lane, bit for bit.
    #[inline(always)]
    pub(crate) fn sample(&self, t_s: f64) -> Sample<Lanes<N>> {
        finish(&interpolate(&self.nodes, t_s), t_s, self.density_scale, self.corotating)
    }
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
    fn slow_exact(&self, t_s: f64) -> Slow<f64> {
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
            r_n: (&r_n).into(),
            v_n: (&st.v_n).into(),
            a_n: (&a_n).into(),
            b_n: (&self.field_n(&coeffs, &r_n, gmst)).into(),
            sun_n: (&self.sun_at(&at, t_s)).into(),
            h_m,
            gmst_unwrapped: gmst,
        }
    }

    fn build_nodes(&self, h: f64, duration_s: f64) -> Nodes<f64> {
        let n = (duration_s / h).ceil() as i64;
        let mut slow: Vec<Slow<f64>> = (-1..=n + 2).map(|j| self.slow_exact(j as f64 * h)).collect();
        for j in 1..slow.len() {
            let prev = slow[j - 1].gmst_unwrapped;
            let g = &mut slow[j].gmst_unwrapped;
            *g += std::f64::consts::TAU * ((prev - *g) / std::f64::consts::TAU).round();
        }
        Nodes { h, slow }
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
        EnvSample::from(&self.sample_k(t_s))
    }

    /// [`Environment::sample`] in the form a batch gathers (`BatchEnvironment`).
    pub(crate) fn sample_k(&self, t_s: f64) -> Sample<f64> {
        let slow = match &self.nodes {
            Some(nodes) => interpolate(nodes, t_s),
            None => self.slow_exact(t_s),
        };
        finish(&slow, t_s, self.density_scale, self.corotating_atmosphere)
    }

    /// Unit geomagnetic dipole axis in N at the epoch: `p_N = R3(GMST)^T p_E`,
    /// `p_E = -[g11, h11, g10] / norm` (reference scenario, "Control").
    pub fn dipole_axis_n_at_epoch(&self) -> Vector3<f64> {
        let c = self.coefficients(0.0).expect("checked at construction");
        r3(self.epoch.gmst_rad()).transpose() * igrf::dipole_axis_ecef(&c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn bits(e: &EnvSample) -> Vec<u64> {
        let mut v = vec![e.t_s, e.gmst_unwrapped_rad, e.p_srp, e.h_m, e.rho, f64::from(u8::from(e.eclipse))];
        for x in [e.r_n, e.v_n, e.v_rel_n, e.b_n, e.sun_n, e.sun_dir_sc_n] {
            v.extend(x.iter());
        }
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn env_of(f: &dyn Fn(&mut Scenario)) -> Environment {
        let mut s = Scenario::default();
        f(&mut s);
        Environment::from_scenario(&s, 6000.0).expect("valid")
    }

    /// A batch of environments on one node grid samples each lane as its environment alone
    /// does, bit for bit, at random times and at the nodes themselves; environments that
    /// cannot share a grid (exact path, other spacing or length, other air model) are
    /// refused.
    #[test]
    fn a_batch_samples_every_environment_as_alone_bit_for_bit() {
        let envs = [
            env_of(&|_| {}),
            env_of(&|s| s.orbit.true_anomaly_deg = 200.0),
            env_of(&|s| {
                s.environment.density_scale = 0.6;
                s.environment.magnetic_field = crate::sim::scenario::FieldModelKind::Igrf13;
                s.epoch_utc = "2023-03-01T00:00:00Z".into();
            }),
        ];
        let refs: Vec<&Environment> = envs.iter().collect();
        let batch = BatchEnvironment::<4>::new(&refs).expect("one grid");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let times = (0..2000).map(|_| rng.random_range(0.0..6000.0)).chain((0..40).map(|j| j as f64 * 5.0));
        for t in times {
            let b = batch.sample(t);
            for (i, e) in envs.iter().enumerate() {
                assert_eq!(bits(&EnvSample::from(&b.lane(i))), bits(&e.sample(t)), "lane {i} at {t} s");
            }
            // The missing lane repeats the first.
            assert_eq!(bits(&EnvSample::from(&b.lane(3))), bits(&envs[0].sample(t)));
        }
        let exact = env_of(&|s| s.environment.interpolation_step_s = None);
        let coarse = env_of(&|s| s.environment.interpolation_step_s = Some(10.0));
        let still_air = env_of(&|s| s.environment.corotating_atmosphere = false);
        let mut s = Scenario::default();
        s.simulation.duration_s = Some(100.0);
        let short = Environment::from_scenario(&s, 100.0).expect("valid");
        for other in [&exact, &coarse, &still_air, &short] {
            assert!(BatchEnvironment::<4>::new(&[&envs[0], other]).is_none());
        }
        assert!(BatchEnvironment::<2>::new(&refs).is_none(), "more environments than lanes");
    }
}
