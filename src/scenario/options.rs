//! The option words of a scenario: every enumerated choice, as the file spells it.

use serde::{Deserialize, Serialize};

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

/// How an over-limit dipole command is brought within the rods' limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DipoleSaturation {
    /// Clamp each axis at its limit (seed eq. 32).
    PerAxis,
    /// Scale the whole vector so that the most-loaded axis sits at its limit.
    Scale,
}

/// Form of the rate term of the tracking law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RateTerm {
    /// `-k1 w_e` (default: converges at 10 Hz with the seed's gains).
    Direct,
    /// `-k1 I w_e`, as printed in the seed's eq. 35.
    InertiaWeighted,
}

/// The detumbling law (`control.detumble.law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetumbleLaw {
    /// `u = -k w_m` from the gyro, made by the magnetorquers (seed 4.2; the default).
    RateFeedback,
    /// Normalised B-dot from the magnetometer alone.
    Bdot,
    /// Bang-bang B-dot: each rod at its limit against the sign of the field's derivative.
    BdotBangBang,
}

/// Attitude determination method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// TRIAD with the first two observations, the first one matched exactly.
    Triad,
    /// Davenport's q-method (eigenvector of `K`).
    QMethod,
    /// Shuster's QUEST.
    Quest,
    /// Markley's SVD method.
    Svd,
    /// The multiplicative EKF with gyro-bias estimation (`crate::fsw::mekf`), run by the
    /// flight-software cycle; its snapshot fixes (initialisation) are TRIAD's, which
    /// `crate::fsw::determination::determine` gives for it.
    Mekf,
}

impl Method {
    /// Every snapshot method, in declaration order (the MEKF, a filter, is not one).
    pub const ALL: [Method; 4] = [Method::Triad, Method::QMethod, Method::Quest, Method::Svd];
}

/// Which Sun model the environment uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SunModel {
    /// Astronomical Almanac low-precision ephemeris (default).
    Almanac,
    /// The seed's circular orbit in the ecliptic (eqs. 14-16).
    Circular,
}

/// Index of a face in `crate::spacecraft::Spacecraft::faces` from its name ("+x", "-x", ... "-z").
pub fn face_index(name: &str) -> Option<usize> {
    ["+x", "-x", "+y", "-y", "+z", "-z"]
        .iter()
        .position(|n| *n == name)
}
