//! The scenario: every model choice and parameter of one simulation, as a serde document
//! whose defaults are the reference scenario (`docs/models.md`). Unknown keys are errors;
//! every value is checked by [`Scenario::validate`], whose errors name the JSON path, the
//! value and what was expected.

use crate::env::sun::SunModel;
use crate::fsw::control::{DetumbleLaw, DipoleSaturation, RateTerm};
use crate::fsw::determination::Method;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// An error in a scenario (file, `--set` override or validation).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: unknown field{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownField {
        path: String,
        suggestion: Option<String>,
    },
    #[error("{path} = {value}: expected {expected}")]
    Invalid {
        path: String,
        value: String,
        expected: String,
    },
    #[error("{path}: {DUPLICATE_KEY}")]
    DuplicateKey { path: String },
}

/// Why a duplicated key is refused, for the scenario's and the campaign's messages.
pub const DUPLICATE_KEY: &str = "duplicated key (it appears more than once in its object; JSON readers keep one of the values silently, so the file is refused)";

fn invalid(path: &str, value: impl std::fmt::Display, expected: &str) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.to_string(),
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

/// Geomagnetic field model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldModelKind {
    Igrf14,
    Igrf13,
    /// Centred tilted dipole (the n = 1 terms of IGRF-14).
    Dipole,
}

impl FieldModelKind {
    /// The IGRF generation whose coefficients (and validity) the model uses: the dipole
    /// is IGRF-14's n = 1 terms.
    pub fn igrf_generation(self) -> crate::env::igrf::IgrfGeneration {
        match self {
            FieldModelKind::Igrf13 => crate::env::igrf::IgrfGeneration::Igrf13,
            FieldModelKind::Igrf14 | FieldModelKind::Dipole => {
                crate::env::igrf::IgrfGeneration::Igrf14
            }
        }
    }

    /// The name used in the scenario file.
    pub fn file_name(self) -> &'static str {
        match self {
            FieldModelKind::Igrf14 => "igrf14",
            FieldModelKind::Igrf13 => "igrf13",
            FieldModelKind::Dipole => "dipole",
        }
    }
}

/// Height used by the atmosphere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeightModel {
    Geodetic,
    Spherical,
}

/// How the flight software gets its first attitude estimate when the Sun is not in view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Acquisition {
    /// TRIAD from the magnetometer (first) and the nadir vector until the first Sun fix.
    MagnetometerNadir,
    /// No estimate until the Sun sensor sees the Sun (rate damping only until then).
    None,
}

/// What the flight software does for its estimate while the Sun is out of view (after
/// the first Sun fix).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WithoutSun {
    /// Propagate with the gyro (the reference scenario's rule).
    Propagate,
    /// TRIAD fixes from the magnetometer and the nadir vector.
    MagnetometerNadir,
}

/// What the flight software does over the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionMode {
    /// Magnetorquer detumbling for the whole run.
    Detumble,
    /// Sun tracking with the reaction wheels from t = 0.
    Track,
    /// Detumbling, then Sun tracking once the measured rate has stayed low for a dwell.
    Mission,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub name: String,
    /// UTC epoch of t = 0, ISO 8601.
    pub epoch_utc: String,
    pub orbit: OrbitSpec,
    pub environment: EnvironmentSpec,
    pub spacecraft: SpacecraftSpec,
    pub disturbances: DisturbanceSpec,
    pub initial: InitialSpec,
    pub sensors: SensorsSpec,
    pub actuators: ActuatorsSpec,
    pub fsw: FswSpec,
    pub control: ControlSpec,
    pub mission: MissionSpec,
    pub simulation: SimulationSpec,
    pub criteria: CriteriaSpec,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrbitSpec {
    pub semi_major_axis_m: f64,
    pub eccentricity: f64,
    pub inclination_deg: f64,
    pub raan_deg: f64,
    pub arg_perigee_deg: f64,
    pub true_anomaly_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvironmentSpec {
    pub magnetic_field: FieldModelKind,
    pub sun: SunModel,
    /// Multiplies the CIRA-72 density.
    pub density_scale: f64,
    pub height: HeightModel,
    /// Air co-rotates with the Earth (v_rel = v - omega_E x r).
    pub corotating_atmosphere: bool,
    /// Evaluate the orbit, field, Sun, height and GMST exactly every this many seconds
    /// and interpolate (cubic) in between; null = exact at every step. The default 5 s
    /// moves the reference run's final |w| by 1e-9 deg/s (docs/performance.md).
    pub interpolation_step_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OpticalSpec {
    pub specular: f64,
    pub diffuse: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpacecraftSpec {
    pub mass_kg: f64,
    /// Inertia about the CoM in B, kg m^2 (rows).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// CoM offset from the geometric centre, m.
    pub com_offset_m: [f64; 3],
    /// Box edge lengths along x, y, z, m.
    pub dimensions_m: [f64; 3],
    /// Face carrying the solar panel: one of "+x", "-x", "+y", "-y", "+z", "-z".
    pub solar_panel_face: String,
    pub body_optical: OpticalSpec,
    pub panel_optical: OpticalSpec,
    pub drag_coefficient: f64,
    #[serde(rename = "residual_dipole_Am2")]
    pub residual_dipole_am2: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceSpec {
    pub gravity_gradient: bool,
    pub drag: bool,
    pub solar_radiation: bool,
    pub residual_dipole: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// Initial |w|, deg/s, about `axis` (body frame).
    pub rate_deg_s: f64,
    pub axis: [f64; 3],
    /// Initial q_BN, scalar last (normalised on use).
    #[serde(rename = "q_BN")]
    pub q_bn: [f64; 4],
    #[serde(rename = "wheel_momentum_Nms")]
    pub wheel_momentum_nms: [f64; 4],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GyroSpec {
    pub rate_hz: f64,
    #[serde(rename = "noise_density_rad_s_rtHz")]
    pub noise_density: f64,
    #[serde(rename = "bias_walk_rad_s2_rtHz")]
    pub bias_walk: f64,
    pub initial_bias_rad_s: [f64; 3],
    /// Per-axis range: each measured component is clamped to +-range (null = unlimited).
    pub range_deg_s: Option<f64>,
    /// A failed gyro reads zero on every axis (the B-dot laws do not need it).
    pub failed: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MagnetometerSpec {
    pub rate_hz: f64,
    #[serde(rename = "noise_density_T_rtHz")]
    pub noise_density: f64,
    #[serde(rename = "bias_T")]
    pub bias: [f64; 3],
    /// Coil-to-magnetometer coupling C (T per A m^2, rows = magnetometer axes): the
    /// magnetometer reads b + C m with m the applied dipole, unless the coils are duty
    /// cycled (actuators.magnetorquer.duty_cycle < 1: it is read while they are off).
    #[serde(rename = "coil_coupling_T_per_Am2")]
    pub coil_coupling: [[f64; 3]; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VectorSensorSpec {
    pub rate_hz: f64,
    pub sigma_deg: f64,
    /// Field-of-view half-angle about the boresight; null = always in view.
    pub fov_half_angle_deg: Option<f64>,
    pub boresight: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsSpec {
    /// Master switch: false turns every noise source (and bias walk) off.
    pub noise: bool,
    pub gyro: GyroSpec,
    pub magnetometer: MagnetometerSpec,
    pub sun_sensor: VectorSensorSpec,
    pub horizon_sensor: VectorSensorSpec,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MagnetorquerSpec {
    #[serde(rename = "max_dipole_Am2")]
    pub max_dipole_am2: [f64; 3],
    /// Fraction of each flight-software cycle the coils are on, in (0, 1]; below 1 the
    /// magnetometer is read in the off window and the applied dipole is the command times
    /// the duty (its mean over the cycle).
    pub duty_cycle: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelSpec {
    #[serde(rename = "max_torque_Nm")]
    pub max_torque_nm: f64,
    #[serde(rename = "max_momentum_Nms")]
    pub max_momentum_nms: f64,
    /// A fourth wheel along (1, 1, 1)/sqrt(3).
    pub skewed_fourth: bool,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorsSpec {
    pub magnetorquer: MagnetorquerSpec,
    pub wheels: WheelSpec,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FswSpec {
    /// Flight-software (determination + control + actuator command) rate.
    pub rate_hz: f64,
    pub determination: Method,
    /// Add the magnetometer (against the onboard field model) to the Wahba solvers.
    pub use_magnetometer: bool,
    /// Skip a determination fix when the Sun and nadir vectors are closer than this to
    /// collinear (the rotation about them is then poorly observable); the estimate is
    /// propagated with the gyro instead.
    pub min_separation_deg: f64,
    /// First estimate before the Sun is seen.
    pub acquisition: Acquisition,
    /// Estimate while the Sun is out of view (eclipse, outside the field of view).
    pub without_sun: WithoutSun,
    /// Acquire again (see `acquisition`) when the Sun should be up but no Sun fix has been
    /// made for this long, s.
    pub reacquire_after_s: f64,
    /// The multiplicative EKF's settings (used when `determination = "mekf"`).
    pub mekf: MekfSpec,
}

/// Settings of the MEKF (`fsw.determination = "mekf"`; docs/models.md sec. 11a).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MekfSpec {
    /// Degree of the onboard IGRF the magnetometer update uses (1-13); null = the truth
    /// model's field itself (no model error).
    pub field_degree: Option<usize>,
    /// RMS per axis of the onboard field model's error (the truncation), T.
    #[serde(rename = "field_model_sigma_T")]
    pub field_model_sigma_t: f64,
    /// Correlation time of that error along the orbit, s: each magnetometer update counts
    /// it with the variance `sigma^2 tau / dt_mag`, the white-noise equivalent.
    pub field_model_correlation_s: f64,
    /// Use the magnetometer in the filter.
    pub magnetometer: bool,
    /// Initial attitude 1-sigma per axis at the first fix, deg.
    pub initial_attitude_sigma_deg: f64,
    /// Initial gyro-bias 1-sigma per axis, rad/s (the estimate starts at 0).
    pub initial_bias_sigma_rad_s: f64,
}

impl Default for MekfSpec {
    fn default() -> Self {
        Self {
            field_degree: Some(6),
            field_model_sigma_t: 150e-9,
            field_model_correlation_s: 120.0,
            magnetometer: true,
            initial_attitude_sigma_deg: 2.0,
            initial_bias_sigma_rad_s: 1e-3,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetumbleSpec {
    /// Detumbling law: rate feedback from the gyro (default), or B-dot from the
    /// magnetometer (normalised or bang-bang).
    pub law: DetumbleLaw,
    /// Control starts at t >= wait_s (gyro settling).
    pub wait_s: f64,
    /// k_d, N m s; null = the default 2 n (1 + sin xi_m) I_min.
    #[serde(rename = "gain_Nms")]
    pub gain_nms: Option<f64>,
    /// Multiplies the gain (the rule's or gain_Nms), so designs can say "2x the default".
    pub gain_scale: f64,
    pub saturation: DipoleSaturation,
    /// Time constant of the low-pass on the B-dot laws' field-direction derivative, s
    /// (0 = the raw difference of successive samples). The default 0.5 s cuts the
    /// difference's noise from 1.5e-2 to 1.9e-3 rad/s per axis (reference magnetometer,
    /// |b| = 33 uT) for a lag of 0.55 s (25 deg of phase at 45 deg/s).
    pub bdot_filter_s: f64,
    /// Bang-bang B-dot: a rod is off while |d(b_hat)_i/dt| is at most this, rad/s. The
    /// default 5e-3 is 2.6 sigma of the filtered noise above, so a rod seldom switches on
    /// noise alone.
    pub dead_band_rad_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSpec {
    pub k1: f64,
    pub k2: f64,
    pub rate_term: RateTerm,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSpec {
    pub detumble: DetumbleSpec,
    pub tracking: TrackingSpec,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionSpec {
    pub mode: MissionMode,
    /// Mission mode: hand over once the measured |w| has stayed below this for the dwell.
    pub handover_rate_deg_s: f64,
    pub handover_dwell_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    pub step_s: f64,
    /// Duration in orbital periods (ceil(N T / dt) steps); ignored when duration_s is set.
    pub duration_orbits: f64,
    pub duration_s: Option<f64>,
    /// Time-history sample interval (a multiple of step_s).
    pub sample_s: f64,
    /// Seed of the run's random streams.
    pub seed: u64,
    /// A true |w| above this stops the run as diverged.
    pub max_rate_deg_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CriteriaSpec {
    /// Success when the final true |w| is below this (seed section 6).
    pub final_rate_deg_s: f64,
    /// Tracking statistics start this long after tracking begins.
    pub tracking_settle_s: f64,
    /// Optional tracking criterion: steady pointing error at most this.
    pub max_pointing_error_deg: Option<f64>,
    /// Optional tracking criterion: the wheels never saturate in momentum.
    pub forbid_wheel_saturation: bool,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "reference-6u".into(),
            epoch_utc: "2025-03-20T09:01:00Z".into(),
            orbit: OrbitSpec::default(),
            environment: EnvironmentSpec::default(),
            spacecraft: SpacecraftSpec::default(),
            disturbances: DisturbanceSpec::default(),
            initial: InitialSpec::default(),
            sensors: SensorsSpec::default(),
            actuators: ActuatorsSpec::default(),
            fsw: FswSpec::default(),
            control: ControlSpec::default(),
            mission: MissionSpec::default(),
            simulation: SimulationSpec::default(),
            criteria: CriteriaSpec::default(),
        }
    }
}

impl Default for OrbitSpec {
    fn default() -> Self {
        Self {
            semi_major_axis_m: 6978137.0,
            eccentricity: 0.001,
            inclination_deg: 97.79,
            raan_deg: 0.0,
            arg_perigee_deg: 0.0,
            true_anomaly_deg: 0.0,
        }
    }
}

impl Default for EnvironmentSpec {
    fn default() -> Self {
        Self {
            magnetic_field: FieldModelKind::Igrf14,
            sun: SunModel::Almanac,
            density_scale: 1.0,
            height: HeightModel::Geodetic,
            corotating_atmosphere: true,
            interpolation_step_s: Some(5.0),
        }
    }
}

impl Default for OpticalSpec {
    fn default() -> Self {
        Self {
            specular: 0.5,
            diffuse: 0.1,
        }
    }
}

impl Default for SpacecraftSpec {
    fn default() -> Self {
        Self {
            mass_kg: 9.004,
            inertia_kg_m2: [[0.0975, 0.0, 0.0], [0.0, 0.0750, 0.0], [0.0, 0.0, 0.0375]],
            com_offset_m: [0.018, 0.018, 0.018],
            dimensions_m: [0.1, 0.2, 0.3],
            solar_panel_face: "+x".into(),
            body_optical: OpticalSpec {
                specular: 0.5,
                diffuse: 0.1,
            },
            panel_optical: OpticalSpec {
                specular: 0.1,
                diffuse: 0.1,
            },
            drag_coefficient: 2.2,
            residual_dipole_am2: [0.01, 0.01, 0.01],
        }
    }
}

impl Default for DisturbanceSpec {
    fn default() -> Self {
        Self {
            gravity_gradient: true,
            drag: true,
            solar_radiation: true,
            residual_dipole: true,
        }
    }
}

impl Default for InitialSpec {
    fn default() -> Self {
        Self {
            rate_deg_s: 10.0,
            axis: [1.0, 1.0, 1.0],
            q_bn: [0.0, 0.0, 0.0, 1.0],
            wheel_momentum_nms: [0.0; 4],
        }
    }
}

impl Default for GyroSpec {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            noise_density: 3e-4,
            bias_walk: 3e-6,
            initial_bias_rad_s: [0.0; 3],
            range_deg_s: None,
            failed: false,
        }
    }
}

impl Default for MagnetometerSpec {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            noise_density: 16e-9,
            bias: [0.0; 3],
            coil_coupling: [[0.0; 3]; 3],
        }
    }
}

impl Default for VectorSensorSpec {
    /// The Sun sensor's defaults (the horizon sensor's are set in [`SensorsSpec`]).
    fn default() -> Self {
        Self {
            rate_hz: 5.0,
            sigma_deg: 0.1,
            fov_half_angle_deg: Some(60.0),
            boresight: [1.0, 0.0, 0.0],
        }
    }
}

impl Default for SensorsSpec {
    fn default() -> Self {
        Self {
            noise: true,
            gyro: GyroSpec::default(),
            magnetometer: MagnetometerSpec::default(),
            sun_sensor: VectorSensorSpec::default(),
            horizon_sensor: VectorSensorSpec {
                rate_hz: 2.0,
                sigma_deg: 0.25,
                fov_half_angle_deg: None,
                boresight: [0.0, 0.0, -1.0],
            },
        }
    }
}

impl Default for MagnetorquerSpec {
    fn default() -> Self {
        Self {
            max_dipole_am2: [0.31, 0.31, 0.34],
            duty_cycle: 1.0,
        }
    }
}

impl Default for WheelSpec {
    fn default() -> Self {
        Self {
            max_torque_nm: 4.5e-3,
            max_momentum_nms: 57e-3,
            skewed_fourth: false,
        }
    }
}

impl Default for FswSpec {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            determination: Method::Triad,
            use_magnetometer: false,
            min_separation_deg: 10.0,
            acquisition: Acquisition::MagnetometerNadir,
            without_sun: WithoutSun::Propagate,
            reacquire_after_s: 60.0,
            mekf: MekfSpec::default(),
        }
    }
}

impl Default for DetumbleSpec {
    fn default() -> Self {
        Self {
            law: DetumbleLaw::RateFeedback,
            wait_s: 30.0,
            gain_nms: None,
            gain_scale: 1.0,
            saturation: DipoleSaturation::PerAxis,
            bdot_filter_s: 0.5,
            dead_band_rad_s: 5e-3,
        }
    }
}

impl Default for TrackingSpec {
    fn default() -> Self {
        Self {
            k1: 0.008,
            k2: 0.01,
            rate_term: RateTerm::Direct,
        }
    }
}

impl Default for MissionSpec {
    fn default() -> Self {
        Self {
            mode: MissionMode::Detumble,
            handover_rate_deg_s: 0.5,
            handover_dwell_s: 60.0,
        }
    }
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            step_s: 0.1,
            duration_orbits: 1.0,
            duration_s: None,
            sample_s: 1.0,
            seed: 0,
            max_rate_deg_s: 1000.0,
        }
    }
}

impl Default for CriteriaSpec {
    fn default() -> Self {
        Self {
            final_rate_deg_s: 0.5,
            tracking_settle_s: 600.0,
            max_pointing_error_deg: None,
            forbid_wheel_saturation: false,
        }
    }
}

/// Deserialises a scenario from a JSON value, naming the path of any error.
pub fn from_value(v: Value) -> Result<Scenario, ScenarioError> {
    let reference = serde_json::to_value(Scenario::default()).expect("default scenario serialises");
    check_keys(&v, &reference, "")?;
    serde_path_to_error::deserialize(v).map_err(|e| ScenarioError::Parse {
        path: display_path(&e.path().to_string()),
        message: e.inner().to_string(),
    })
}

/// Parses a scenario from JSON text (a file's content).
pub fn from_json_str(text: &str) -> Result<Scenario, ScenarioError> {
    from_value(parse_json(text)?)
}

/// A scenario file's JSON text as a document: syntax errors with their path, and a key
/// that appears twice in one object refused with its path.
pub fn parse_json(text: &str) -> Result<Value, ScenarioError> {
    let v: Value = serde_json::from_str(text).map_err(|e| {
        let (path, message) = json_syntax_error(text, &e);
        ScenarioError::Parse {
            path: path.unwrap_or_else(|| "(file)".into()),
            message,
        }
    })?;
    match duplicate_key(text) {
        Some(path) => Err(ScenarioError::DuplicateKey { path }),
        None => Ok(v),
    }
}

/// The JSON path of the first key that appears twice in one object of `text` (None when
/// every object's keys are distinct, or when the text is not JSON: its parser says why).
///
/// serde_json keeps the last of the values silently and has no option to refuse them, so
/// the text is walked once more with a visitor that records each object's keys.
pub fn duplicate_key(text: &str) -> Option<String> {
    use serde::de::{DeserializeSeed, Deserializer, Error, MapAccess, SeqAccess, Visitor};
    use std::cell::RefCell;
    struct Walk<'f> {
        path: String,
        found: &'f RefCell<Option<String>>,
    }
    impl<'de> DeserializeSeed<'de> for Walk<'_> {
        type Value = ();
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
            d.deserialize_any(self)
        }
    }
    impl<'de> Visitor<'de> for Walk<'_> {
        type Value = ();
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("any JSON value")
        }
        fn visit_bool<E: Error>(self, _: bool) -> Result<(), E> {
            Ok(())
        }
        fn visit_i64<E: Error>(self, _: i64) -> Result<(), E> {
            Ok(())
        }
        fn visit_u64<E: Error>(self, _: u64) -> Result<(), E> {
            Ok(())
        }
        fn visit_f64<E: Error>(self, _: f64) -> Result<(), E> {
            Ok(())
        }
        fn visit_str<E: Error>(self, _: &str) -> Result<(), E> {
            Ok(())
        }
        fn visit_unit<E: Error>(self) -> Result<(), E> {
            Ok(())
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
            let mut i = 0;
            while seq
                .next_element_seed(Walk {
                    path: format!("{}[{i}]", self.path),
                    found: self.found,
                })?
                .is_some()
            {
                i += 1;
            }
            Ok(())
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
            let mut seen = std::collections::HashSet::new();
            while let Some(k) = map.next_key::<String>()? {
                let p = path_join(&self.path, &k);
                if !seen.insert(k) {
                    *self.found.borrow_mut() = Some(p);
                    return Err(A::Error::custom("duplicated key"));
                }
                map.next_value_seed(Walk {
                    path: p,
                    found: self.found,
                })?;
            }
            Ok(())
        }
    }
    let found = RefCell::new(None);
    let mut d = serde_json::Deserializer::from_str(text);
    let _ = Walk {
        path: String::new(),
        found: &found,
    }
    .deserialize(&mut d);
    found.into_inner()
}

/// `path.key`, the key quoted when it is empty or holds a dot, bracket, space or quote
/// (as in the syntax errors' paths).
fn path_join(path: &str, k: &str) -> String {
    let k = if k.is_empty() || k.contains(['.', '[', ']', ' ', '"']) {
        format!("\"{k}\"")
    } else {
        k.to_string()
    };
    if path.is_empty() {
        k
    } else {
        format!("{path}.{k}")
    }
}

/// A JSON syntax error in words: the JSON path where it happened (None at the top
/// level) and "not valid JSON at line L column C (near `...`): what; hint".
pub fn json_syntax_error(text: &str, e: &serde_json::Error) -> (Option<String>, String) {
    let full = e.to_string();
    let what = full
        .rsplit_once(" at line ")
        .map(|(m, _)| m.to_string())
        .unwrap_or(full);
    let (line, col) = (e.line(), e.column());
    // serde_json counts columns in bytes from 1; the error is at the byte before `col`.
    let offset = byte_offset(text, line, col.saturating_sub(1));
    let path = json_path_at(text, offset);
    // Back up to the start of the token the error points into (a number's end, say).
    let tb = text.as_bytes();
    let mut start = offset.min(tb.len());
    while start > 0 && (tb[start - 1].is_ascii_alphanumeric() || b"+-.".contains(&tb[start - 1])) {
        start -= 1;
    }
    let near: String = text
        .get(start..)
        .unwrap_or("")
        .chars()
        .take(16)
        .take_while(|c| *c != '\n')
        .collect();
    let near_t = near.trim_start();
    let hint = if ["NaN", "nan", "Infinity", "-Infinity", "inf", "-inf", "+inf"]
        .iter()
        .any(|p| near_t.starts_with(p))
    {
        "; JSON has no NaN or infinity: write a finite number"
    } else if what.contains("number out of range") {
        "; the number is beyond the range of a 64-bit float (a finite number is expected)"
    } else {
        ""
    };
    let near_txt = if near_t.is_empty() {
        String::new()
    } else {
        format!(" (near `{near_t}`)")
    };
    (
        path,
        format!("not valid JSON at line {line} column {col}{near_txt}: {what}{hint}"),
    )
}

/// Byte offset of a 1-based line and column (as serde_json reports them).
fn byte_offset(text: &str, line: usize, col: usize) -> usize {
    let mut start = 0;
    for _ in 1..line.max(1) {
        match text[start..].find('\n') {
            Some(i) => start += i + 1,
            None => return text.len(),
        }
    }
    let mut o = (start + col).min(text.len());
    while !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

/// The JSON path (`a.b[2]`) of the value being read at byte `offset`, from a scan of
/// the text before it (None at the top level). Malformed text just ends the scan.
fn json_path_at(text: &str, offset: usize) -> Option<String> {
    enum Frame {
        Obj {
            key: Option<String>,
            after_colon: bool,
        },
        Arr {
            index: usize,
        },
    }
    let mut stack: Vec<Frame> = Vec::new();
    let b = text.as_bytes();
    let end = offset.min(b.len());
    let mut i = 0;
    while i < end {
        match b[i] {
            b'{' => stack.push(Frame::Obj {
                key: None,
                after_colon: false,
            }),
            b'[' => stack.push(Frame::Arr { index: 0 }),
            b'}' | b']' => {
                stack.pop();
            }
            b':' => {
                if let Some(Frame::Obj { after_colon, .. }) = stack.last_mut() {
                    *after_colon = true;
                }
            }
            b',' => match stack.last_mut() {
                Some(Frame::Obj { key, after_colon }) => {
                    *key = None;
                    *after_colon = false;
                }
                Some(Frame::Arr { index }) => *index += 1,
                None => {}
            },
            b'"' => {
                let mut j = i + 1;
                while j < b.len() && b[j] != b'"' {
                    j += if b[j] == b'\\' { 2 } else { 1 };
                }
                let s = text.get(i + 1..j.min(b.len())).unwrap_or("");
                let s = serde_json::from_str::<String>(&format!("\"{s}\""))
                    .unwrap_or_else(|_| s.to_string());
                if let Some(Frame::Obj {
                    key,
                    after_colon: false,
                }) = stack.last_mut()
                {
                    *key = Some(s);
                }
                i = j;
            }
            _ => {}
        }
        i += 1;
    }
    let mut path = String::new();
    for f in &stack {
        match f {
            Frame::Obj { key: Some(k), .. } => {
                if !path.is_empty() {
                    path.push('.');
                }
                if k.is_empty() || k.contains(['.', '[', ']', ' ', '"']) {
                    path.push_str(&format!("\"{k}\""));
                } else {
                    path.push_str(k);
                }
            }
            Frame::Obj { key: None, .. } => break,
            Frame::Arr { index } => path.push_str(&format!("[{index}]")),
        }
    }
    (!path.is_empty()).then_some(path)
}

fn display_path(p: &str) -> String {
    if p.is_empty() || p == "." {
        "(root)".into()
    } else {
        p.to_string()
    }
}

/// Unknown keys, with a suggestion from the known keys at that level. Objects in the
/// reference are walked; a reference `null` (an optional field) accepts anything.
fn check_keys(v: &Value, reference: &Value, path: &str) -> Result<(), ScenarioError> {
    if let (Value::Object(m), Value::Object(r)) = (v, reference) {
        for (k, sub) in m {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            match r.get(k) {
                Some(rsub) => check_keys(sub, rsub, &p)?,
                None => {
                    return Err(ScenarioError::UnknownField {
                        path: p,
                        suggestion: closest(k, r.keys()),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The crate's one suggestion helper, re-exported where it has always been.
pub use crate::suggest::closest;

/// Applies `key=value` overrides (dotted paths, value as JSON or else a bare string) to a
/// scenario value. Unknown keys are errors with a suggestion.
pub fn apply_overrides(v: &mut Value, sets: &[String]) -> Result<(), ScenarioError> {
    let reference = serde_json::to_value(Scenario::default()).expect("default scenario serialises");
    for s in sets {
        let (key, raw) = s.split_once('=').ok_or_else(|| ScenarioError::Parse {
            path: s.clone(),
            message: "expected key=value, e.g. initial.rate_deg_s=20".into(),
        })?;
        let key = key.trim();
        let value: Value = serde_json::from_str(raw.trim())
            .unwrap_or_else(|_| Value::String(raw.trim().to_string()));
        let parts: Vec<&str> = key.split('.').collect();
        let mut cur = &mut *v;
        let mut rcur = &reference;
        for (i, part) in parts.iter().enumerate() {
            let path = parts[..=i].join(".");
            let robj = rcur.as_object();
            let Some(rnext) = robj.and_then(|o| o.get(*part)) else {
                return Err(ScenarioError::UnknownField {
                    path,
                    suggestion: robj.and_then(|o| closest(part, o.keys())),
                });
            };
            rcur = rnext;
            if !cur.is_object() {
                *cur = Value::Object(Default::default());
            }
            let obj = cur.as_object_mut().expect("object");
            if i + 1 == parts.len() {
                obj.insert(part.to_string(), value.clone());
                break;
            }
            cur = obj
                .entry(part.to_string())
                .or_insert_with(|| Value::Object(Default::default()));
        }
    }
    Ok(())
}

/// A number as written in messages: exponent form when very large or small (1e-300,
/// not three hundred zeros).
fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-6..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A derived bound as written in messages: four significant digits (0.1, not
/// 0.10000000000000002).
fn sig4(x: f64) -> String {
    num(format!("{x:.3e}").parse().unwrap_or(x))
}

fn finite(path: &str, x: f64) -> Result<f64, ScenarioError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(path, x, "a finite number"))
    }
}

fn positive(path: &str, x: f64) -> Result<f64, ScenarioError> {
    finite(path, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(path, num(x), "a positive number"))
    }
}

fn non_negative(path: &str, x: f64) -> Result<f64, ScenarioError> {
    finite(path, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(invalid(path, num(x), "a number >= 0"))
    }
}

fn finite_arr(path: &str, a: &[f64]) -> Result<(), ScenarioError> {
    for (i, x) in a.iter().enumerate() {
        finite(&format!("{path}[{i}]"), *x)?;
    }
    Ok(())
}

fn fmt_arr(a: &[f64]) -> String {
    format!(
        "[{}]",
        a.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// [`Scenario::warnings`]: a diagonal inertia above this many times the corner-mass
/// bound `m (d_j^2 + d_k^2) / 4` is implausible. The bound already puts all the mass at
/// the box's corners; the factor leaves room for appendages outside the box.
pub const INERTIA_UPPER_FACTOR: f64 = 2.0;
/// [`Scenario::warnings`]: a diagonal inertia below this fraction of the solid box's
/// `m (d_j^2 + d_k^2) / 12` is implausible (the mass within the central tenth of each
/// edge: (1/10)^2).
pub const INERTIA_LOWER_FRACTION: f64 = 0.01;

/// Checks that `period` is a whole multiple of `step` (to 1e-9 relative) and returns it
/// in steps.
pub fn period_in_steps(path: &str, period: f64, step: f64) -> Result<u64, ScenarioError> {
    let n = (period / step).round();
    if n < 1.0 || ((n * step - period) / period).abs() > 1e-9 {
        return Err(invalid(
            path,
            period,
            &format!("a whole multiple of simulation.step_s = {step} s"),
        ));
    }
    Ok(n as u64)
}

impl Scenario {
    /// Physical and numerical validity of every field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        crate::env::time::Epoch::parse_iso8601(&self.epoch_utc).map_err(|e| {
            invalid(
                "epoch_utc",
                format!("\"{}\"", self.epoch_utc),
                &format!("an ISO 8601 UTC date ({e})"),
            )
        })?;
        let o = &self.orbit;
        positive("orbit.semi_major_axis_m", o.semi_major_axis_m)?;
        finite("orbit.eccentricity", o.eccentricity)?;
        if !(0.0..1.0).contains(&o.eccentricity) {
            return Err(invalid(
                "orbit.eccentricity",
                o.eccentricity,
                "0 <= e < 1 (an elliptical orbit)",
            ));
        }
        let perigee = o.semi_major_axis_m * (1.0 - o.eccentricity);
        if perigee <= crate::constants::R_EARTH {
            return Err(invalid(
                "orbit.semi_major_axis_m",
                o.semi_major_axis_m,
                &format!("a perigee above the Earth's surface (perigee radius {perigee:.0} m)"),
            ));
        }
        for (p, x) in [
            ("orbit.inclination_deg", o.inclination_deg),
            ("orbit.raan_deg", o.raan_deg),
            ("orbit.arg_perigee_deg", o.arg_perigee_deg),
            ("orbit.true_anomaly_deg", o.true_anomaly_deg),
        ] {
            finite(p, x)?;
        }
        non_negative("environment.density_scale", self.environment.density_scale)?;
        if let Some(h) = self.environment.interpolation_step_s {
            positive("environment.interpolation_step_s", h)?;
            if h > 600.0 {
                return Err(invalid(
                    "environment.interpolation_step_s",
                    h,
                    "at most 600 s (or null for exact evaluation)",
                ));
            }
        }

        let s = &self.spacecraft;
        positive("spacecraft.mass_kg", s.mass_kg)?;
        for (i, row) in s.inertia_kg_m2.iter().enumerate() {
            finite_arr(&format!("spacecraft.inertia_kg_m2[{i}]"), row)?;
        }
        let m = nalgebra::Matrix3::from_fn(|i, j| s.inertia_kg_m2[i][j]);
        let asym = (m - m.transpose()).abs().max();
        if asym > 1e-12 * m.abs().max() {
            return Err(invalid(
                "spacecraft.inertia_kg_m2",
                format!("{:?}", s.inertia_kg_m2),
                "a symmetric matrix",
            ));
        }
        let eig = m.symmetric_eigenvalues();
        let mut sorted = [eig[0], eig[1], eig[2]];
        sorted.sort_by(f64::total_cmp);
        let [i1, i2, i3] = sorted;
        if eig.min() <= 0.0 {
            return Err(invalid(
                "spacecraft.inertia_kg_m2",
                format!("{:?}", s.inertia_kg_m2),
                &format!(
                    "a positive definite matrix (principal moments {})",
                    fmt_arr(&[i1, i2, i3])
                ),
            ));
        }
        let tol = 1e-12 * eig.max();
        if i1 + i2 < i3 - tol || i2 + i3 < i1 - tol || i1 + i3 < i2 - tol {
            return Err(invalid(
                "spacecraft.inertia_kg_m2",
                format!("{:?}", s.inertia_kg_m2),
                &format!(
                    "principal moments obeying the triangle inequality (each at most the sum of the other two; got {})",
                    fmt_arr(&[i1, i2, i3])
                ),
            ));
        }
        for i in 0..3 {
            positive(&format!("spacecraft.dimensions_m[{i}]"), s.dimensions_m[i])?;
        }
        finite_arr("spacecraft.com_offset_m", &s.com_offset_m)?;
        for i in 0..3 {
            if s.com_offset_m[i].abs() >= 0.5 * s.dimensions_m[i] {
                return Err(invalid(
                    &format!("spacecraft.com_offset_m[{i}]"),
                    s.com_offset_m[i],
                    &format!(
                        "a centre of mass inside the body (|offset| < {} m)",
                        0.5 * s.dimensions_m[i]
                    ),
                ));
            }
        }
        if crate::spacecraft::face_index(&s.solar_panel_face).is_none() {
            return Err(invalid(
                "spacecraft.solar_panel_face",
                format!("\"{}\"", s.solar_panel_face),
                "one of \"+x\", \"-x\", \"+y\", \"-y\", \"+z\", \"-z\"",
            ));
        }
        for (p, opt) in [
            ("spacecraft.body_optical", &s.body_optical),
            ("spacecraft.panel_optical", &s.panel_optical),
        ] {
            non_negative(&format!("{p}.specular"), opt.specular)?;
            non_negative(&format!("{p}.diffuse"), opt.diffuse)?;
            if opt.specular + opt.diffuse > 1.0 {
                return Err(invalid(
                    &format!("{p}.specular"),
                    opt.specular,
                    &format!("specular + diffuse <= 1 (diffuse is {})", opt.diffuse),
                ));
            }
        }
        non_negative("spacecraft.drag_coefficient", s.drag_coefficient)?;
        finite_arr("spacecraft.residual_dipole_Am2", &s.residual_dipole_am2)?;

        let ini = &self.initial;
        non_negative("initial.rate_deg_s", ini.rate_deg_s)?;
        finite_arr("initial.axis", &ini.axis)?;
        if ini.rate_deg_s > 0.0 && nalgebra::Vector3::from(ini.axis).norm() == 0.0 {
            return Err(invalid(
                "initial.axis",
                fmt_arr(&ini.axis),
                "a non-zero vector",
            ));
        }
        finite_arr("initial.q_BN", &ini.q_bn)?;
        if nalgebra::Vector4::from(ini.q_bn).norm() < 1e-6 {
            return Err(invalid(
                "initial.q_BN",
                fmt_arr(&ini.q_bn),
                "a non-zero quaternion [q1, q2, q3, q4] (scalar last)",
            ));
        }
        finite_arr("initial.wheel_momentum_Nms", &ini.wheel_momentum_nms)?;

        let sim = &self.simulation;
        positive("simulation.step_s", sim.step_s)?;
        if sim.step_s > 10.0 {
            return Err(invalid(
                "simulation.step_s",
                sim.step_s,
                "a step of at most 10 s",
            ));
        }
        if let Some(h) = self.environment.interpolation_step_s
            && h < sim.step_s
        {
            return Err(invalid(
                "environment.interpolation_step_s",
                num(h),
                &format!(
                    "at least simulation.step_s = {} s (nodes closer than the step cannot help; null evaluates exactly at every step)",
                    sim.step_s
                ),
            ));
        }
        positive("simulation.duration_orbits", sim.duration_orbits)?;
        if let Some(d) = sim.duration_s {
            positive("simulation.duration_s", d)?;
        }
        let steps = self.step_count();
        if steps > 100_000_000 {
            return Err(invalid(
                "simulation.duration_orbits",
                sim.duration_orbits,
                "a run of at most 1e8 steps",
            ));
        }
        if let Some(h) = self.environment.interpolation_step_s {
            let duration = steps as f64 * sim.step_s;
            if duration / h > 2e6 {
                return Err(invalid(
                    "environment.interpolation_step_s",
                    num(h),
                    &format!(
                        "an interval giving at most 2e6 exact nodes over the {duration} s run (held in memory); use a larger one or null"
                    ),
                ));
            }
        }
        period_in_steps(
            "simulation.sample_s",
            positive("simulation.sample_s", sim.sample_s)?,
            sim.step_s,
        )?;
        positive("simulation.max_rate_deg_s", sim.max_rate_deg_s)?;

        let sn = &self.sensors;
        for (p, rate) in [
            ("sensors.gyro.rate_hz", sn.gyro.rate_hz),
            ("sensors.magnetometer.rate_hz", sn.magnetometer.rate_hz),
            ("sensors.sun_sensor.rate_hz", sn.sun_sensor.rate_hz),
            ("sensors.horizon_sensor.rate_hz", sn.horizon_sensor.rate_hz),
            ("fsw.rate_hz", self.fsw.rate_hz),
        ] {
            period_in_steps(p, 1.0 / positive(p, rate)?, sim.step_s).map_err(|_| {
                invalid(
                    p,
                    rate,
                    &format!(
                        "a rate whose period is a whole multiple of simulation.step_s = {} s",
                        sim.step_s
                    ),
                )
            })?;
        }
        non_negative(
            "sensors.gyro.noise_density_rad_s_rtHz",
            sn.gyro.noise_density,
        )?;
        non_negative("sensors.gyro.bias_walk_rad_s2_rtHz", sn.gyro.bias_walk)?;
        finite_arr(
            "sensors.gyro.initial_bias_rad_s",
            &sn.gyro.initial_bias_rad_s,
        )?;
        non_negative(
            "sensors.magnetometer.noise_density_T_rtHz",
            sn.magnetometer.noise_density,
        )?;
        finite_arr("sensors.magnetometer.bias_T", &sn.magnetometer.bias)?;
        if let Some(r) = sn.gyro.range_deg_s {
            positive("sensors.gyro.range_deg_s", r)?;
        }
        for (i, row) in sn.magnetometer.coil_coupling.iter().enumerate() {
            finite_arr(
                &format!("sensors.magnetometer.coil_coupling_T_per_Am2[{i}]"),
                row,
            )?;
        }
        for (p, vs) in [
            ("sensors.sun_sensor", &sn.sun_sensor),
            ("sensors.horizon_sensor", &sn.horizon_sensor),
        ] {
            non_negative(&format!("{p}.sigma_deg"), vs.sigma_deg)?;
            finite_arr(&format!("{p}.boresight"), &vs.boresight)?;
            if nalgebra::Vector3::from(vs.boresight).norm() == 0.0 {
                return Err(invalid(
                    &format!("{p}.boresight"),
                    fmt_arr(&vs.boresight),
                    "a non-zero vector",
                ));
            }
            if let Some(f) = vs.fov_half_angle_deg {
                finite(&format!("{p}.fov_half_angle_deg"), f)?;
                if !(f > 0.0 && f <= 180.0) {
                    return Err(invalid(
                        &format!("{p}.fov_half_angle_deg"),
                        f,
                        "a half-angle in (0, 180] deg or null",
                    ));
                }
            }
        }
        for i in 0..3 {
            positive(
                &format!("actuators.magnetorquer.max_dipole_Am2[{i}]"),
                self.actuators.magnetorquer.max_dipole_am2[i],
            )?;
        }
        let duty = self.actuators.magnetorquer.duty_cycle;
        if !(duty > 0.0 && duty <= 1.0) {
            return Err(invalid(
                "actuators.magnetorquer.duty_cycle",
                num(duty),
                "a fraction of the cycle in (0, 1] (1 = coils always on)",
            ));
        }
        positive(
            "actuators.wheels.max_torque_Nm",
            self.actuators.wheels.max_torque_nm,
        )?;
        positive(
            "actuators.wheels.max_momentum_Nms",
            self.actuators.wheels.max_momentum_nms,
        )?;
        non_negative("fsw.min_separation_deg", self.fsw.min_separation_deg)?;
        positive("fsw.reacquire_after_s", self.fsw.reacquire_after_s)?;
        let mk = &self.fsw.mekf;
        if let Some(n) = mk.field_degree
            && !(1..=crate::env::igrf::NMAX).contains(&n)
        {
            return Err(invalid(
                "fsw.mekf.field_degree",
                n,
                "a degree from 1 to 13, or null for the truth model's field",
            ));
        }
        non_negative("fsw.mekf.field_model_sigma_T", mk.field_model_sigma_t)?;
        positive(
            "fsw.mekf.field_model_correlation_s",
            mk.field_model_correlation_s,
        )?;
        positive(
            "fsw.mekf.initial_attitude_sigma_deg",
            mk.initial_attitude_sigma_deg,
        )?;
        if mk.initial_attitude_sigma_deg > 180.0 {
            return Err(invalid(
                "fsw.mekf.initial_attitude_sigma_deg",
                num(mk.initial_attitude_sigma_deg),
                "an angle of at most 180 deg",
            ));
        }
        positive(
            "fsw.mekf.initial_bias_sigma_rad_s",
            mk.initial_bias_sigma_rad_s,
        )?;
        if self.fsw.min_separation_deg >= 90.0 {
            return Err(invalid(
                "fsw.min_separation_deg",
                self.fsw.min_separation_deg,
                "an angle below 90 deg",
            ));
        }
        non_negative("control.detumble.wait_s", self.control.detumble.wait_s)?;
        if let Some(g) = self.control.detumble.gain_nms {
            non_negative("control.detumble.gain_Nms", g)?;
        }
        non_negative(
            "control.detumble.gain_scale",
            self.control.detumble.gain_scale,
        )?;
        non_negative(
            "control.detumble.bdot_filter_s",
            self.control.detumble.bdot_filter_s,
        )?;
        non_negative(
            "control.detumble.dead_band_rad_s",
            self.control.detumble.dead_band_rad_s,
        )?;
        non_negative("control.tracking.k1", self.control.tracking.k1)?;
        non_negative("control.tracking.k2", self.control.tracking.k2)?;
        positive(
            "mission.handover_rate_deg_s",
            self.mission.handover_rate_deg_s,
        )?;
        non_negative("mission.handover_dwell_s", self.mission.handover_dwell_s)?;
        positive("criteria.final_rate_deg_s", self.criteria.final_rate_deg_s)?;
        non_negative(
            "criteria.tracking_settle_s",
            self.criteria.tracking_settle_s,
        )?;
        if let Some(p) = self.criteria.max_pointing_error_deg {
            positive("criteria.max_pointing_error_deg", p)?;
        }
        self.check_field_model_validity()
    }

    /// The run's dates, from `epoch_utc` to its end after `step_count() * step_s`, lie
    /// within the magnetic field model's validity (the environment refuses a date
    /// outside it, so that every run would end as an error). Called last by
    /// [`Scenario::validate`], once the epoch and the duration are known to be valid.
    fn check_field_model_validity(&self) -> Result<(), ScenarioError> {
        let Ok(epoch) = crate::env::time::Epoch::parse_iso8601(&self.epoch_utc) else {
            return Ok(()); // reported by validate's first check
        };
        let kind = self.environment.magnetic_field;
        let generation = kind.igrf_generation();
        let (first, last) = crate::env::igrf::model(generation).validity();
        let model = match kind {
            FieldModelKind::Dipole => format!(
                "the dipole field ({}'s first-degree terms)",
                generation.name()
            ),
            _ => generation.name().to_string(),
        };
        let within = format!(
            "the validity of {model} (environment.magnetic_field = \"{}\"), {first:.1} to {last:.1} in decimal years",
            kind.file_name()
        );
        let start = epoch.decimal_year();
        if !(first..=last).contains(&start) {
            return Err(invalid(
                "epoch_utc",
                format!("\"{}\"", self.epoch_utc),
                &format!("a date within {within} (this one is {start:.4})"),
            ));
        }
        let duration_s = self.step_count() as f64 * self.simulation.step_s;
        let end = epoch.plus_seconds(duration_s).decimal_year();
        if !(first..=last).contains(&end) {
            return Err(invalid(
                "epoch_utc",
                format!("\"{}\"", self.epoch_utc),
                &format!(
                    "a run within {within} (the run of {duration_s} s from this epoch ends at {end:.4})"
                ),
            ));
        }
        Ok(())
    }

    /// Values that are valid but implausible together, most likely a wrong unit (an
    /// inertia in g cm^2, dimensions in millimetres): one message per finding, naming the
    /// fields and the bound. `validate`, `run` and `sim` print them and go on.
    ///
    /// The bounds, for the inertia about the centre of mass in the body axes (the axes
    /// of the box `dimensions_m` = (d_x, d_y, d_z)):
    /// - Upper, rigorous: any mass distribution inside the box has, about the box's
    ///   centre, `J_xx = sum m_i (y_i^2 + z_i^2) <= m (d_y^2 + d_z^2) / 4` (equality with
    ///   the mass at the corners), and about the centre of mass at most that (parallel
    ///   axes: moving the reference point to the centre of mass only removes
    ///   `m (c_y^2 + c_z^2)`). A factor [`INERTIA_UPPER_FACTOR`] on top allows for
    ///   appendages outside the box.
    /// - Lower, a plausibility floor: a solid box has `m (d_y^2 + d_z^2) / 12`; below
    ///   [`INERTIA_LOWER_FRACTION`] of that the mass would sit within the central tenth of
    ///   each edge, which no spacecraft does.
    ///
    /// (The triangle inequality of the principal moments is an error of
    /// [`Scenario::validate`], not a warning.) Call on a validated scenario.
    pub fn warnings(&self) -> Vec<String> {
        let s = &self.spacecraft;
        let d = s.dimensions_m;
        let m = s.mass_kg;
        let mut out = Vec::new();
        for (i, axis) in ["xx", "yy", "zz"].iter().enumerate() {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let jii = s.inertia_kg_m2[i][i];
            let corners = m * (d[j] * d[j] + d[k] * d[k]) / 4.0;
            let solid = m * (d[j] * d[j] + d[k] * d[k]) / 12.0;
            if jii > INERTIA_UPPER_FACTOR * corners {
                out.push(format!(
                    "spacecraft.inertia_kg_m2[{i}][{i}] = {} kg m^2 (J_{axis}) is more than a spacecraft of spacecraft.mass_kg = {m} kg inside spacecraft.dimensions_m = {} can have: at most m (d_{}^2 + d_{}^2) / 4 = {} kg m^2 with all the mass at the corners ({INERTIA_UPPER_FACTOR}x that allowed for appendages); is the inertia, the mass or a dimension in another unit?",
                    num(jii),
                    fmt_arr(&d),
                    ["x", "y", "z"][j],
                    ["x", "y", "z"][k],
                    sig4(corners)
                ));
            } else if jii < INERTIA_LOWER_FRACTION * solid {
                out.push(format!(
                    "spacecraft.inertia_kg_m2[{i}][{i}] = {} kg m^2 (J_{axis}) is implausibly small for spacecraft.mass_kg = {m} kg spread through spacecraft.dimensions_m = {}: a solid box has m (d_{}^2 + d_{}^2) / 12 = {} kg m^2, and below {INERTIA_LOWER_FRACTION} of that the mass would sit within the central tenth of each edge; are the dimensions in millimetres, or the inertia in another unit?",
                    num(jii),
                    fmt_arr(&d),
                    ["x", "y", "z"][j],
                    ["x", "y", "z"][k],
                    sig4(solid)
                ));
            }
        }
        out
    }

    /// Orbital period of the scenario's orbit, s.
    pub fn orbit_period_s(&self) -> f64 {
        std::f64::consts::TAU
            * (self.orbit.semi_major_axis_m.powi(3) / crate::constants::MU_EARTH).sqrt()
    }

    /// Number of integration steps: ceil(duration / dt) (58 013 for one reference orbit).
    pub fn step_count(&self) -> u64 {
        let d = self
            .simulation
            .duration_s
            .unwrap_or(self.simulation.duration_orbits * self.orbit_period_s());
        let n = d / self.simulation.step_s;
        // Guard against round-off pushing an exact multiple up by one step.
        let r = n.round();
        if (n - r).abs() < 1e-9 * n.max(1.0) {
            r as u64
        } else {
            n.ceil() as u64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_round_trips() {
        let s = Scenario::default();
        s.validate().unwrap();
        let v = serde_json::to_value(&s).unwrap();
        assert_eq!(from_value(v).unwrap(), s);
        assert_eq!(from_json_str("{}").unwrap(), s);
    }

    /// One reference orbit at 0.1 s is ceil(5801.2318 / 0.1) = 58 013 steps (contract).
    #[test]
    fn reference_step_count() {
        assert_eq!(Scenario::default().step_count(), 58013);
    }

    #[test]
    fn unknown_key_is_named_with_suggestion() {
        let e = from_json_str(r#"{"spacecraft": {"mass_kgg": 3}}"#).unwrap_err();
        assert_eq!(
            e.to_string(),
            "spacecraft.mass_kgg: unknown field (did you mean `mass_kg`?)"
        );
    }

    #[test]
    fn syntax_errors_name_the_path_and_the_text_there() {
        let e = from_json_str("{\"a\": {\"b\": [1, 2, NaN]}}")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "a.b[2]: not valid JSON at line 1 column 20 (near `NaN]}}`): expected value; JSON has no NaN or infinity: write a finite number"
        );
        let e = from_json_str("{\"x.y\": 1,\n \"z\": 1e999}")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "z: not valid JSON at line 2 column 11 (near `1e999}`): number out of range"
            ),
            "{e}"
        );
        // Multi-byte text before the error, and keys with dots or escapes.
        let e = from_json_str("{\"éé\": {\"a.b\": [tru]}}")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("éé.\"a.b\"[0]: not valid JSON"), "{e}");
        let e = from_json_str("").unwrap_err().to_string();
        assert!(
            e.starts_with("(file): not valid JSON at line 1 column 0"),
            "{e}"
        );
    }

    #[test]
    fn wrong_type_names_path() {
        let e = from_json_str(r#"{"orbit": {"eccentricity": "big"}}"#).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("orbit.eccentricity: invalid type"),
            "{e}"
        );
    }

    #[test]
    fn overrides_set_nested_fields_and_reject_unknown() {
        let mut v = serde_json::to_value(Scenario::default()).unwrap();
        apply_overrides(
            &mut v,
            &[
                "initial.rate_deg_s=20".into(),
                "mission.mode=track".into(),
                "initial.axis=[1,0,0]".into(),
            ],
        )
        .unwrap();
        let s = from_value(v.clone()).unwrap();
        assert_eq!(s.initial.rate_deg_s, 20.0);
        assert_eq!(s.mission.mode, MissionMode::Track);
        assert_eq!(s.initial.axis, [1.0, 0.0, 0.0]);
        let e = apply_overrides(&mut v, &["initial.rate_deg=3".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "initial.rate_deg: unknown field (did you mean `rate_deg_s`?)"
        );
        apply_overrides(&mut v, &["control.detumble.gain_Nms=2e-4".into()]).unwrap();
        assert_eq!(from_value(v).unwrap().control.detumble.gain_nms, Some(2e-4));
    }

    #[test]
    fn duplicated_keys_are_found_with_their_path() {
        assert_eq!(
            duplicate_key(r#"{"a": 1, "b": {"c": [1, {"d": 2, "d": 3}]}}"#).as_deref(),
            Some("b.c[1].d")
        );
        assert_eq!(
            duplicate_key(r#"{"x.y": {"k": 1, "k": 1}}"#).as_deref(),
            Some("\"x.y\".k")
        );
        // The same key in two objects is not a duplicate; nor is anything in bad JSON.
        assert_eq!(duplicate_key(r#"{"a": {"k": 1}, "b": {"k": 1}}"#), None);
        assert_eq!(duplicate_key(r#"{"a": 1, "a": 2"#).as_deref(), Some("a"));
        assert_eq!(duplicate_key("[1, 2"), None);
        let e = from_json_str(r#"{"spacecraft": {"mass_kg": 9, "mass_kg": 4}}"#).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("spacecraft.mass_kg: duplicated key"),
            "{e}"
        );
    }

    /// 4 kg, 10 x 10 x 30 cm: J_xx <= 4 (0.1^2 + 0.3^2) / 4 = 0.1 kg m^2 whatever the mass
    /// distribution, so 380 kg m^2 warns; the reference 6U (about a third of its bounds,
    /// as a solid box) does not.
    #[test]
    fn implausible_inertia_warns() {
        assert_eq!(Scenario::default().warnings(), Vec::<String>::new());
        let mut s = Scenario::default();
        s.spacecraft.mass_kg = 4.0;
        s.spacecraft.dimensions_m = [0.1, 0.1, 0.3];
        s.spacecraft.com_offset_m = [0.0; 3];
        s.spacecraft.inertia_kg_m2 = [[380.0, 0.0, 0.0], [0.0, 380.0, 0.0], [0.0, 0.0, 380.0]];
        s.validate().unwrap();
        let w = s.warnings();
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(
            w[0].contains("at most m (d_y^2 + d_z^2) / 4 = 0.1 kg m^2"),
            "{}",
            w[0]
        );
        assert!(
            w[2].contains("(J_zz)") && w[2].contains("= 0.02 kg m^2"),
            "{}",
            w[2]
        );
        // Just inside the bound (twice the corner bound: 0.2, 0.2, 0.04) is quiet.
        s.spacecraft.inertia_kg_m2 = [[0.19, 0.0, 0.0], [0.0, 0.19, 0.0], [0.0, 0.0, 0.039]];
        assert_eq!(s.warnings(), Vec::<String>::new());
        // The same body with its dimensions in millimetres.
        s.spacecraft.dimensions_m = [100.0, 100.0, 300.0];
        s.spacecraft.inertia_kg_m2 = [[0.033, 0.0, 0.0], [0.0, 0.033, 0.0], [0.0, 0.0, 0.007]];
        let w = s.warnings();
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w[0].contains("implausibly small"), "{}", w[0]);
    }

    #[test]
    fn epochs_outside_the_field_model_are_refused() {
        let e = err_of(|s| s.epoch_utc = "2030-06-01".into());
        assert!(
            e.starts_with(
                "epoch_utc = \"2030-06-01\": expected a date within the validity of IGRF-14"
            ),
            "{e}"
        );
        // The end of the run counts too: one orbit (5801 s) from 1 h before the end.
        let e = err_of(|s| s.epoch_utc = "2029-12-31T23:00:00Z".into());
        assert!(
            e.contains("expected a run within the validity of IGRF-14"),
            "{e}"
        );
        Scenario {
            epoch_utc: "2029-12-31T22:00:00Z".into(),
            ..Scenario::default()
        }
        .validate()
        .unwrap();
        let e = err_of(|s| {
            s.environment.magnetic_field = FieldModelKind::Igrf13;
            s.epoch_utc = "2025-03-20".into();
        });
        assert!(
            e.contains("IGRF-13 (environment.magnetic_field = \"igrf13\"), 1900.0 to 2025.0"),
            "{e}"
        );
    }

    fn err_of(f: impl FnOnce(&mut Scenario)) -> String {
        let mut s = Scenario::default();
        f(&mut s);
        s.validate().unwrap_err().to_string()
    }

    #[test]
    fn physical_validation_messages() {
        assert_eq!(
            err_of(|s| s.simulation.step_s = 0.0),
            "simulation.step_s = 0: expected a positive number"
        );
        assert!(err_of(|s| s.spacecraft.inertia_kg_m2[2][2] = -0.01).contains("positive definite"));
        assert!(err_of(|s| s.spacecraft.inertia_kg_m2[0][0] = 0.2).contains("triangle inequality"));
        assert!(err_of(|s| s.spacecraft.inertia_kg_m2[0][1] = 0.001).contains("symmetric"));
        assert!(err_of(|s| s.spacecraft.com_offset_m[0] = 0.06).contains("inside the body"));
        assert_eq!(
            err_of(|s| s.spacecraft.mass_kg = f64::NAN),
            "spacecraft.mass_kg = NaN: expected a finite number"
        );
        assert!(err_of(|s| s.sensors.sun_sensor.rate_hz = 3.0).contains("whole multiple"));
        assert!(
            err_of(|s| s.epoch_utc = "2025-13-01".into()).starts_with("epoch_utc = \"2025-13-01\"")
        );
        assert!(err_of(|s| s.orbit.eccentricity = 1.2).contains("elliptical"));
    }
}
