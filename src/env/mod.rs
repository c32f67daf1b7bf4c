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
use crate::frames::r3;
use crate::scenario::{FieldModelKind, HeightModel, Scenario};
use crate::simd::{Isa, LANES, Lane, Lanes, Real, V3, lane_struct};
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
lane_struct!(Slow {
    r_n,
    v_n,
    a_n,
    b_n,
    sun_n,
    h_m,
    gmst_unwrapped
});

/// Nodes `t_j = j h` for j = -1 ..= n + 2, enough for the cubic on [0, n h].
#[derive(Debug, Clone, PartialEq)]
struct Nodes<T> {
    h: f64,
    slow: Vec<Slow<T>>,
}

/// A node without its field ([`Environment::slow_but_field`]).
struct NodeBase {
    slow: Slow<f64>,
    /// The node's rotation N -> ECEF, `R3(GMST)`.
    rot: nalgebra::Matrix3<f64>,
    r_e: Vector3<f64>,
    date: f64,
}

impl NodeBase {
    /// The node with the field `b_e` (ECEF, T) rotated into N.
    fn with_field(self, b_e: &Vector3<f64>) -> Slow<f64> {
        Slow {
            b_n: (&(self.rot.transpose() * b_e)).into(),
            ..self.slow
        }
    }
}

/// GMST unwrapped from node to node, so that it interpolates across 2 pi.
fn unwrap_gmst(mut slow: Vec<Slow<f64>>) -> Vec<Slow<f64>> {
    for j in 1..slow.len() {
        let prev = slow[j - 1].gmst_unwrapped;
        let g = &mut slow[j].gmst_unwrapped;
        *g += std::f64::consts::TAU * ((prev - *g) / std::f64::consts::TAU).round();
    }
    slow
}

/// The nodes of 2 to [`LANES`] environments on the same grid (`h`, `duration_s`) whose
/// fields are synthesised: node by node, each run's orbit, Sun and height alone, the
/// coefficients once where the runs' dates agree, and the synthesis in lanes
/// ([`Coefficients::field_ecef_lanes`]), which gives each run's field bit for bit.
fn build_nodes_together(
    isa: Isa,
    envs: &[&Environment],
    h: f64,
    duration_s: f64,
    stop: &dyn Fn() -> bool,
) -> Option<Vec<Nodes<f64>>> {
    let k = envs.len();
    debug_assert!((2..=LANES).contains(&k));
    let n = (duration_s / h).ceil() as i64;
    let mut slows: Vec<Vec<Slow<f64>>> = vec![Vec::with_capacity((n + 4) as usize); k];
    let one_generation = envs.iter().all(|e| e.generation() == envs[0].generation());
    for j in -1..=n + 2 {
        if j % NODES_BETWEEN_LOOKS == 0 && stop() {
            return None;
        }
        let t = j as f64 * h;
        let bases: Vec<NodeBase> = envs.iter().map(|e| e.slow_but_field(t)).collect();
        let shared = one_generation
            && bases
                .iter()
                .all(|b| b.date.to_bits() == bases[0].date.to_bits());
        let fields: Vec<Vector3<f64>> = if shared {
            let coeffs = envs[0].coefficients_at_date(bases[0].date);
            // Lanes without a run repeat the first run's position.
            let r_e: [Vector3<f64>; LANES] =
                std::array::from_fn(|i| if i < k { bases[i].r_e } else { bases[0].r_e });
            coeffs.field_ecef_lanes(isa, &r_e)[..k].to_vec()
        } else {
            envs.iter()
                .zip(&bases)
                .map(|(e, b)| e.field_ecef(&e.coefficients_at_date(b.date), &b.r_e))
                .collect()
        };
        for ((s, b), f) in slows.iter_mut().zip(bases).zip(fields) {
            s.push(b.with_field(&f));
        }
    }
    Some(
        slows
            .into_iter()
            .map(|s| Nodes {
                h,
                slow: unwrap_gmst(s),
            })
            .collect(),
    )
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

lane_struct!(Sample {
    t_s,
    r_n,
    v_n,
    v_rel_n,
    gmst_unwrapped_rad,
    b_n,
    sun_n,
    sun_dir_sc_n,
    eclipse,
    p_srp,
    h_m,
    rho
});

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
    let (h00, h10, h01, h11) = (
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        3.0 * u2 - 2.0 * u3,
        u3 - u2,
    );
    let (p, q, dt) = (&f[1], &f[2], nodes.h);
    let k = T::splat;
    let (h00, h10, h01, h11) = (k(h00), k(h10 * dt), k(h01), k(h11 * dt));
    let mut out = Slow {
        r_n: p
            .r_n
            .scale(h00)
            .add(p.v_n.scale(h10))
            .add(q.r_n.scale(h01))
            .add(q.v_n.scale(h11)),
        v_n: p
            .v_n
            .scale(h00)
            .add(p.a_n.scale(h10))
            .add(q.v_n.scale(h01))
            .add(q.a_n.scale(h11)),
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
    let v_rel_n = if corotating {
        v_n.sub(V3::splat([0.0, 0.0, OMEGA_EARTH]).cross(r_n))
    } else {
        v_n
    };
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
                    || e.nodes
                        .as_ref()
                        .is_none_or(|n| n.h != n0.h || n.slow.len() != n0.slow.len())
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
        Some(Self {
            nodes: Nodes { h: n0.h, slow },
            density_scale,
            corotating: first.corotating_atmosphere,
        })
    }

    /// Every run's [`Environment::sample`] at `t_s`, lane by lane, bit for bit.
    #[inline(always)]
    pub(crate) fn sample(&self, t_s: f64) -> Sample<Lanes<N>> {
        finish(
            &interpolate(&self.nodes, t_s),
            t_s,
            self.density_scale,
            self.corotating,
        )
    }
}

/// Errors building the environment.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error("epoch_utc: {0}")]
    Epoch(#[from] time::TimeError),
    #[error("environment.magnetic_field: {0}")]
    Field(#[from] igrf::IgrfError),
    /// The caller's stop condition held while the nodes were being built (a signal or a
    /// run's wall-clock limit: [`Environment::from_scenarios_until`]).
    #[error("stopped while the environment's nodes were being built")]
    Stopped,
}

/// Nodes built between two looks at a caller's stop condition (a few milliseconds).
const NODES_BETWEEN_LOOKS: i64 = 4096;

impl Environment {
    /// Builds the models and checks that the field model covers the whole run
    /// `[0, duration_s]`.
    pub fn from_scenario(s: &Scenario, duration_s: f64) -> Result<Self, EnvError> {
        let (mut env, plan) = Self::without_nodes(s, duration_s)?;
        if let Some((h, d)) = plan {
            env.nodes = Some(env.build_nodes(h, d));
        }
        Ok(env)
    }

    /// The environments of several scenarios, each what [`Environment::from_scenario`]
    /// gives bit for bit (tested), their interpolation nodes built [`LANES`] runs at a
    /// time where the runs share the nodes' times and field coefficients (the field's
    /// synthesis, the largest part of a node, then runs in SIMD lanes).
    pub fn from_scenarios(isa: Isa, scenarios: &[(&Scenario, f64)]) -> Vec<Result<Self, EnvError>> {
        Self::from_scenarios_until(isa, scenarios, &|| false)
    }

    /// [`Environment::from_scenarios`], looking at `stop` every few thousand nodes (a
    /// long run's nodes take seconds): once it holds, the environments not yet built are
    /// [`EnvError::Stopped`].
    pub fn from_scenarios_until(
        isa: Isa,
        scenarios: &[(&Scenario, f64)],
        stop: &dyn Fn() -> bool,
    ) -> Vec<Result<Self, EnvError>> {
        // Each environment with its node plan (interpolation step, duration), if any.
        type Planned = (Environment, Option<(f64, f64)>);
        let mut built: Vec<Result<Planned, EnvError>> = scenarios
            .iter()
            .map(|(s, d)| Self::without_nodes(s, *d))
            .collect();
        let mut waiting: Vec<&mut (Self, Option<(f64, f64)>)> = built
            .iter_mut()
            .filter_map(|b| b.as_mut().ok())
            .filter(|(_, plan)| plan.is_some())
            .collect();
        // Consecutive runs with the same node grid and a field that is synthesised.
        let mut start = 0;
        while start < waiting.len() {
            let plan = waiting[start].1;
            let lanes_ok = |e: &Environment| e.field != FieldModelKind::Dipole;
            let mut end = start + 1;
            if lanes_ok(&waiting[start].0) {
                while end < waiting.len()
                    && end - start < LANES
                    && waiting[end].1 == plan
                    && lanes_ok(&waiting[end].0)
                {
                    end += 1;
                }
            }
            let (h, d) = plan.expect("waiting");
            if end - start >= 2 {
                let group: Vec<&Environment> = waiting[start..end].iter().map(|w| &w.0).collect();
                let nodes = build_nodes_together(isa, &group, h, d, stop);
                for (w, n) in waiting[start..end]
                    .iter_mut()
                    .zip(nodes.into_iter().flatten())
                {
                    w.0.nodes = Some(n);
                }
            } else {
                for w in &mut waiting[start..end] {
                    w.0.nodes = w.0.build_nodes_until(h, d, stop);
                }
            }
            start = end;
        }
        // An environment whose nodes were planned but not built was stopped.
        built
            .into_iter()
            .map(|b| match b {
                Ok((e, Some(_))) if e.nodes.is_none() => Err(EnvError::Stopped),
                b => b.map(|(e, _)| e),
            })
            .collect()
    }

    /// The models without their nodes, and the nodes' step and span if they are to be
    /// built.
    fn without_nodes(
        s: &Scenario,
        duration_s: f64,
    ) -> Result<(Self, Option<(f64, f64)>), EnvError> {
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
            nodes: None,
        };
        // The run's interval must lie in the field model's validity (the interpolation
        // nodes just outside it use the clamped date).
        env.coefficients(0.0)?;
        env.coefficients(duration_s)?;
        Ok((
            env,
            s.environment.interpolation_step_s.map(|h| (h, duration_s)),
        ))
    }

    /// The exact slow quantities at `t_s`.
    fn slow_exact(&self, t_s: f64) -> Slow<f64> {
        let pre = self.slow_but_field(t_s);
        let b_e = self.field_ecef(&self.coefficients_at_date(pre.date), &pre.r_e);
        pre.with_field(&b_e)
    }

    /// Everything of a node but the field, and what the field needs: the rotation to
    /// ECEF ([`Environment::field_n`]'s), the ECEF position and the coefficients' date.
    fn slow_but_field(&self, t_s: f64) -> NodeBase {
        let at = self.epoch.plus_seconds(t_s);
        let gmst = at.gmst_rad();
        let st = self.orbit.state_at(t_s);
        let r_n = st.r_n;
        let a_n = -r_n * (crate::constants::MU_EARTH / r_n.norm().powi(3));
        let h_m = match self.height {
            HeightModel::Geodetic => geodesy::geodetic_height(&r_n),
            HeightModel::Spherical => r_n.norm() - R_EARTH,
        };
        let rot = r3(gmst);
        let slow = Slow {
            r_n: (&r_n).into(),
            v_n: (&st.v_n).into(),
            a_n: (&a_n).into(),
            b_n: V3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            sun_n: (&self.sun_at(&at, t_s)).into(),
            h_m,
            gmst_unwrapped: gmst,
        };
        NodeBase {
            slow,
            r_e: rot * r_n,
            rot,
            date: self.coefficient_date(t_s),
        }
    }

    fn build_nodes(&self, h: f64, duration_s: f64) -> Nodes<f64> {
        self.build_nodes_until(h, duration_s, &|| false)
            .expect("never stopped")
    }

    /// [`Environment::build_nodes`], None once `stop` holds (looked at every
    /// [`NODES_BETWEEN_LOOKS`] nodes).
    fn build_nodes_until(
        &self,
        h: f64,
        duration_s: f64,
        stop: &dyn Fn() -> bool,
    ) -> Option<Nodes<f64>> {
        let n = (duration_s / h).ceil() as i64;
        let mut slow = Vec::with_capacity((n + 4).max(0) as usize);
        for j in -1..=n + 2 {
            if j % NODES_BETWEEN_LOOKS == 0 && stop() {
                return None;
            }
            slow.push(self.slow_exact(j as f64 * h));
        }
        Some(Nodes {
            h,
            slow: unwrap_gmst(slow),
        })
    }

    /// The coefficients' date at `t_s`, clamped into the model's validity (the run's
    /// interval is checked at construction, so the clamp only keeps this total).
    fn coefficient_date(&self, t_s: f64) -> f64 {
        let (a, b) = igrf::model(self.generation()).validity();
        let d = self.epoch.plus_seconds(t_s).decimal_year();
        if d >= a && d <= b { d } else { d.clamp(a, b) }
    }

    fn coefficients_at_date(&self, date: f64) -> Coefficients {
        igrf::model(self.generation())
            .coefficients_at(date)
            .expect("clamped date is valid")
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
                (
                    r,
                    sun::sun_circular_velocity(t_s),
                    -r * (sun::CIRCULAR_SUN_RATE * sun::CIRCULAR_SUN_RATE),
                )
            }
            SunModel::Almanac => {
                sun::sun_almanac_motion(self.epoch.plus_seconds(t_s).julian_date())
            }
        }
    }

    /// Geomagnetic field in N (T) at position `r_n` and time `t_s` with GMST `gmst`.
    pub fn field_n(&self, coeffs: &Coefficients, r_n: &Vector3<f64>, gmst: f64) -> Vector3<f64> {
        let rot = r3(gmst);
        rot.transpose() * self.field_ecef(coeffs, &(rot * r_n))
    }

    /// Geomagnetic field in ECEF (T) at the ECEF position `r_e`, of this environment's
    /// field model.
    fn field_ecef(&self, coeffs: &Coefficients, r_e: &Vector3<f64>) -> Vector3<f64> {
        match self.field {
            FieldModelKind::Dipole => igrf::dipole_field_ecef(coeffs, r_e),
            _ => coeffs.field_ecef(r_e),
        }
    }

    /// The same models without the interpolation nodes of the run's samples: what the
    /// onboard software evaluates itself (the Sun ephemeris, the field at a position).
    pub fn models_only(&self) -> Environment {
        Environment {
            epoch: self.epoch,
            orbit: self.orbit,
            field: self.field,
            sun: self.sun,
            density_scale: self.density_scale,
            height: self.height,
            corotating_atmosphere: self.corotating_atmosphere,
            nodes: None,
        }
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
        let mut v = vec![
            e.t_s,
            e.gmst_unwrapped_rad,
            e.p_srp,
            e.h_m,
            e.rho,
            f64::from(u8::from(e.eclipse)),
        ];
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

    /// Environments built together are those built alone, to the bit (compared through
    /// their debug form, which prints every `f64` exactly): runs that share the grid and
    /// the coefficients (their fields synthesised in lanes), runs whose epochs or field
    /// generations differ (coefficients per run), a dipole field, the exact path, another
    /// grid, groups cut short, and a scenario the field model refuses, with every
    /// instruction set.
    #[test]
    fn environments_built_together_are_those_built_alone_bit_for_bit() {
        use crate::scenario::{FieldModelKind, HeightModel};
        type Edit = Box<dyn Fn(&mut Scenario)>;
        let variants: Vec<Edit> = vec![
            Box::new(|_| {}),
            Box::new(|s| s.orbit.true_anomaly_deg = 200.0),
            Box::new(|s| s.orbit.true_anomaly_deg = 75.5),
            Box::new(|s| s.environment.height = HeightModel::Spherical),
            Box::new(|s| s.epoch_utc = "2023-03-01T00:00:00Z".into()),
            Box::new(|s| s.environment.magnetic_field = FieldModelKind::Igrf13),
            Box::new(|s| s.orbit.inclination_deg = 51.6),
            Box::new(|s| s.environment.magnetic_field = FieldModelKind::Dipole),
            Box::new(|s| s.orbit.raan_deg = 10.0),
            Box::new(|s| s.environment.interpolation_step_s = None),
            Box::new(|s| s.environment.interpolation_step_s = Some(10.0)),
            Box::new(|s| s.epoch_utc = "1890-01-01T00:00:00Z".into()),
            Box::new(|s| s.orbit.true_anomaly_deg = 300.0),
            Box::new(|s| s.orbit.eccentricity = 0.01),
        ];
        let scenarios: Vec<Scenario> = variants
            .iter()
            .map(|f| {
                let mut s = Scenario::default();
                f(&mut s);
                s
            })
            .collect();
        let alone: Vec<String> = scenarios
            .iter()
            .map(|s| {
                format!(
                    "{:?}",
                    Environment::from_scenario(s, 6000.0).map_err(|e| e.to_string())
                )
            })
            .collect();
        assert!(
            alone[11].starts_with("Err"),
            "the 1890 epoch is outside the field model"
        );
        for isa in Isa::available() {
            for take in [scenarios.len(), 5, 3, 2] {
                let spans: Vec<(&Scenario, f64)> =
                    scenarios[..take].iter().map(|s| (s, 6000.0)).collect();
                let together = Environment::from_scenarios(isa, &spans);
                for (i, e) in together.into_iter().enumerate() {
                    assert_eq!(
                        format!("{:?}", e.map_err(|e| e.to_string())),
                        alone[i],
                        "{} run {i} of {take}",
                        isa.name()
                    );
                }
            }
        }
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
                s.environment.magnetic_field = crate::scenario::FieldModelKind::Igrf13;
                s.epoch_utc = "2023-03-01T00:00:00Z".into();
            }),
        ];
        let refs: Vec<&Environment> = envs.iter().collect();
        let batch = BatchEnvironment::<4>::new(&refs).expect("one grid");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let times = (0..2000)
            .map(|_| rng.random_range(0.0..6000.0))
            .chain((0..40).map(|j| j as f64 * 5.0));
        for t in times {
            let b = batch.sample(t);
            for (i, e) in envs.iter().enumerate() {
                assert_eq!(
                    bits(&EnvSample::from(&b.lane(i))),
                    bits(&e.sample(t)),
                    "lane {i} at {t} s"
                );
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
        assert!(
            BatchEnvironment::<2>::new(&refs).is_none(),
            "more environments than lanes"
        );
    }
}
