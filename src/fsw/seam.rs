//! The seam between the simulator and the flight software: what flight software receives
//! each cycle and what it returns, as plain data, and the one interface every flight
//! software implements ([`FlightSoftware`]): the built-in one ([`crate::fsw::builtin`]),
//! and a team's own behind the same calls (docs/fsw-fmu.md is the FMU's contract, whose
//! inputs and outputs these types carry one for one).
//!
//! What crosses the seam is what a spacecraft's computer has: the sensor samples of the
//! cycle, the wheel tachometers, the onboard clock and the onboard orbit knowledge. No
//! field of [`FswInput`] is the true attitude, rate or wheel state, or the true
//! environment at the spacecraft (density, pressure, torques): the types make it so, and
//! the simulator (`src/sim/simulator.rs`) builds an input from nothing else.
//!
//! Onboard knowledge. The reference scenario gives the flight software perfect orbit
//! knowledge and onboard Sun-ephemeris and field models equal to the truth models
//! (docs/models.md): so [`Nav`] carries the onboard orbit's position and velocity and the
//! onboard models' products at that position (the modelled field, the Sun's direction,
//! whether the ephemeris has the Sun up), and each vector sample carries the onboard
//! models' reference direction at its sample time. The simulator evaluates those models
//! once per step for its own use and passes the products on, instead of having the flight
//! software evaluate the same models at the same times again.

use crate::frames::Quat;
use crate::fsw::mekf::Mekf;
use crate::fsw::modes::Mode;
use nalgebra::{Vector3, Vector4};

/// The latest magnetometer sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagSample {
    /// Measured field in B (with the coils' coupling where it is modelled), T.
    pub b_t: Vector3<f64>,
    /// Onboard time of the sample, s after the epoch (-inf before the first sample).
    pub t_s: f64,
    /// A sample was taken since the last cycle.
    pub fresh: bool,
}

impl MagSample {
    /// No sample yet.
    pub const NONE: MagSample = MagSample {
        b_t: Vector3::new(0.0, 0.0, 0.0),
        t_s: f64::NEG_INFINITY,
        fresh: false,
    };
}

/// The latest sample of a unit-vector sensor (Sun sensor, horizon sensor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorSample {
    /// Measured unit vector in B; None when the sample was not valid (the Sun in eclipse
    /// or outside the field of view, no horizon), or before the first sample.
    pub body: Option<Vector3<f64>>,
    /// The same direction in N from the onboard models at the sample time (the
    /// spacecraft-to-Sun direction, the nadir).
    pub reference_n: Vector3<f64>,
    /// Onboard time of the sample, s after the epoch.
    pub t_s: f64,
    /// A sample was taken since the last cycle (valid or not).
    pub fresh: bool,
}

impl VectorSample {
    /// No sample yet.
    pub const NONE: VectorSample = VectorSample {
        body: None,
        reference_n: Vector3::new(0.0, 0.0, 0.0),
        t_s: f64::NEG_INFINITY,
        fresh: false,
    };
}

/// Onboard orbit knowledge and the onboard models' products at the cycle's time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nav {
    /// Position and velocity in N (ECI), m and m/s.
    pub r_eci_m: Vector3<f64>,
    pub v_eci_m_s: Vector3<f64>,
    /// Greenwich mean sidereal time, rad, continued past 2 pi.
    pub gmst_rad: f64,
    /// The onboard field model at the position, in N, T.
    pub b_model_n_t: Vector3<f64>,
    /// The onboard ephemeris has the Sun up (the spacecraft is not in the Earth's shadow).
    pub sun_up: bool,
}

/// Everything the flight software receives at one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FswInput {
    /// Cycle number, 0 at t = 0.
    pub cycle: u64,
    /// Onboard clock, s after the scenario's epoch (t_k = k h).
    pub t_s: f64,
    /// Onboard clock, UTC seconds since 2000-01-01T12:00:00.
    pub utc_s_since_j2000: f64,
    /// Latest gyro sample, rad/s (zeros before the first).
    pub gyro_rad_s: Vector3<f64>,
    pub mag: MagSample,
    pub sun: VectorSample,
    pub nadir: VectorSample,
    /// Wheel tachometer momenta, N m s (wheel 4 is 0 without the skewed fourth wheel).
    pub wheel_h_nms: Vector4<f64>,
    pub nav: Nav,
}

/// The commands of one cycle, applied over `[t_k, t_k + h)` by the actuators (which
/// clamp them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commands {
    /// Commanded magnetic dipole in B, A m^2.
    pub m_cmd_am2: Vector3<f64>,
    /// Commanded wheel torques d h_wheel / dt, N m.
    pub wheel_torque_nm: Vector4<f64>,
    /// The control law clipped its own dipole (counted with the rods' saturation).
    pub mtq_saturated: bool,
}

impl Commands {
    /// No command (before the first cycle).
    pub const NONE: Commands = Commands {
        m_cmd_am2: Vector3::new(0.0, 0.0, 0.0),
        wheel_torque_nm: Vector4::new(0.0, 0.0, 0.0, 0.0),
        mtq_saturated: false,
    };
}

/// What the flight software reports after a cycle, for the outcome and the history.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Telemetry {
    /// The attitude estimate q_BN, scalar last (None before the first fix).
    pub q_est: Option<Quat>,
    pub mode: Mode,
    /// Onboard time at which tracking began (None while it has not).
    pub tracking_since: Option<f64>,
    /// The flight software runs an attitude filter whose state
    /// [`FlightSoftware::filter`] gives, for its diagnostics.
    pub filter: bool,
    /// The cycle failed (an FMU's error status or non-finite output): the run ends here
    /// with status `error` and [`FlightSoftware::fault`] as its reason.
    pub fault: bool,
}

/// What one cycle gives: the commands and the telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    pub commands: Commands,
    pub telemetry: Telemetry,
}

/// Flight software as the simulator drives it: one call a cycle, the cycle's samples in,
/// the commands and telemetry out. An implementation owns its onboard models, gains and
/// state; it is built for one run and driven from cycle 0 on.
pub trait FlightSoftware {
    /// One flight-software cycle.
    fn cycle(&mut self, input: &FswInput) -> &Output;

    /// The output of the last cycle (before the first: no command, no estimate, the
    /// starting mode).
    fn output(&self) -> &Output;

    /// The attitude filter's state when [`Telemetry::filter`] says there is one.
    fn filter(&self) -> Option<&Mekf> {
        None
    }

    /// Why the last cycle failed, when [`Telemetry::fault`] says it did.
    fn fault(&self) -> Option<String> {
        None
    }
}
