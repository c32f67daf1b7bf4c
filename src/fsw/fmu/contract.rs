//! The FMU contract's variables (docs/fsw-fmu.md, "Inputs", "Outputs"), listed once: their
//! names, FMI types, units and where each input's value comes from in [`FswInput`].

use crate::fsw::seam::FswInput;

/// The FMI 2.0 type a contract variable has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    Boolean,
    Integer,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Boolean => "Boolean",
            Kind::Integer => "Integer",
        }
    }
}

/// A unit of the contract: its spelling there, the spellings taken as the same, and its
/// SI base-unit exponents (kg, m, s, A, K, mol, cd) for FMUs that declare their units in
/// `UnitDefinitions` (radians are dimensionless and not compared).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub spellings: &'static [&'static str],
    pub si: [i32; 7],
}

pub const RAD_S: Unit = Unit {
    name: "rad/s",
    spellings: &["rad/s", "rad.s-1", "rad s-1", "1/s", "s-1"],
    si: [0, 0, -1, 0, 0, 0, 0],
};
pub const TESLA: Unit = Unit {
    name: "T",
    spellings: &["T", "tesla", "kg.s-2.A-1"],
    si: [1, 0, -2, -1, 0, 0, 0],
};
pub const SECOND: Unit = Unit {
    name: "s",
    spellings: &["s"],
    si: [0, 0, 1, 0, 0, 0, 0],
};
pub const ONE: Unit = Unit {
    name: "1",
    spellings: &["1", "", "-"],
    si: [0; 7],
};
pub const NMS: Unit = Unit {
    name: "N.m.s",
    spellings: &["N.m.s", "N m s", "Nms", "N*m*s", "kg.m2/s", "kg.m2.s-1"],
    si: [1, 2, -1, 0, 0, 0, 0],
};
pub const NM: Unit = Unit {
    name: "N.m",
    spellings: &["N.m", "N m", "Nm", "N*m", "kg.m2.s-2"],
    si: [1, 2, -2, 0, 0, 0, 0],
};
pub const AM2: Unit = Unit {
    name: "A.m2",
    spellings: &["A.m2", "A m2", "Am2", "A*m^2", "A.m^2", "A m^2"],
    si: [0, 2, 0, 1, 0, 0, 0],
};
pub const METRE: Unit = Unit {
    name: "m",
    spellings: &["m"],
    si: [0, 1, 0, 0, 0, 0, 0],
};
pub const M_S: Unit = Unit {
    name: "m/s",
    spellings: &["m/s", "m.s-1", "m s-1"],
    si: [0, 1, -1, 0, 0, 0, 0],
};

/// Where an input's value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Gyro(usize),
    Mag(usize),
    MagAge,
    Sun(usize),
    SunValid,
    Nadir(usize),
    NadirValid,
    WheelH(usize),
    REci(usize),
    VEci(usize),
    Utc,
}

/// One input of the contract.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input {
    pub name: &'static str,
    pub kind: Kind,
    pub unit: Unit,
    pub source: Source,
}

const fn real(name: &'static str, unit: Unit, source: Source) -> Input {
    Input {
        name,
        kind: Kind::Real,
        unit,
        source,
    }
}

/// The inputs, in the contract's order. An FMU declares those it uses.
pub const INPUTS: &[Input] = &[
    real("gyro_x_rad_s", RAD_S, Source::Gyro(0)),
    real("gyro_y_rad_s", RAD_S, Source::Gyro(1)),
    real("gyro_z_rad_s", RAD_S, Source::Gyro(2)),
    real("mag_x_T", TESLA, Source::Mag(0)),
    real("mag_y_T", TESLA, Source::Mag(1)),
    real("mag_z_T", TESLA, Source::Mag(2)),
    real("mag_age_s", SECOND, Source::MagAge),
    real("sun_x", ONE, Source::Sun(0)),
    real("sun_y", ONE, Source::Sun(1)),
    real("sun_z", ONE, Source::Sun(2)),
    Input {
        name: "sun_valid",
        kind: Kind::Boolean,
        unit: ONE,
        source: Source::SunValid,
    },
    real("nadir_x", ONE, Source::Nadir(0)),
    real("nadir_y", ONE, Source::Nadir(1)),
    real("nadir_z", ONE, Source::Nadir(2)),
    Input {
        name: "nadir_valid",
        kind: Kind::Boolean,
        unit: ONE,
        source: Source::NadirValid,
    },
    real("wheel_h_1_Nms", NMS, Source::WheelH(0)),
    real("wheel_h_2_Nms", NMS, Source::WheelH(1)),
    real("wheel_h_3_Nms", NMS, Source::WheelH(2)),
    real("wheel_h_4_Nms", NMS, Source::WheelH(3)),
    real("r_eci_x_m", METRE, Source::REci(0)),
    real("r_eci_y_m", METRE, Source::REci(1)),
    real("r_eci_z_m", METRE, Source::REci(2)),
    real("v_eci_x_m_s", M_S, Source::VEci(0)),
    real("v_eci_y_m_s", M_S, Source::VEci(1)),
    real("v_eci_z_m_s", M_S, Source::VEci(2)),
    real("utc_s_since_j2000", SECOND, Source::Utc),
];

/// What an output sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sink {
    Dipole(usize),
    WheelTorque(usize),
    QEst(usize),
    Mode,
}

/// One output of the contract.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    pub name: &'static str,
    pub kind: Kind,
    pub unit: Unit,
    pub sink: Sink,
    pub required: bool,
}

const fn out(name: &'static str, unit: Unit, sink: Sink, required: bool) -> Output {
    Output {
        name,
        kind: Kind::Real,
        unit,
        sink,
        required,
    }
}

/// The outputs, in the contract's order.
pub const OUTPUTS: &[Output] = &[
    out("m_cmd_x_Am2", AM2, Sink::Dipole(0), true),
    out("m_cmd_y_Am2", AM2, Sink::Dipole(1), true),
    out("m_cmd_z_Am2", AM2, Sink::Dipole(2), true),
    out("wheel_torque_1_Nm", NM, Sink::WheelTorque(0), false),
    out("wheel_torque_2_Nm", NM, Sink::WheelTorque(1), false),
    out("wheel_torque_3_Nm", NM, Sink::WheelTorque(2), false),
    out("wheel_torque_4_Nm", NM, Sink::WheelTorque(3), false),
    out("q_est_x", ONE, Sink::QEst(0), false),
    out("q_est_y", ONE, Sink::QEst(1), false),
    out("q_est_z", ONE, Sink::QEst(2), false),
    out("q_est_w", ONE, Sink::QEst(3), false),
    Output {
        name: "mode",
        kind: Kind::Integer,
        unit: ONE,
        sink: Sink::Mode,
        required: false,
    },
];

/// The value of input `source` at a cycle (Booleans as 0 or 1). Before the first
/// magnetometer sample the field is zero and its age is +infinity (no sample was ever
/// taken; with the default sensors the first is taken at t = 0, so cycles never see it).
#[inline]
pub fn input_value(source: Source, i: &FswInput) -> f64 {
    let unit = |v: Option<nalgebra::Vector3<f64>>, k: usize| v.map_or(0.0, |v| v[k]);
    match source {
        Source::Gyro(k) => i.gyro_rad_s[k],
        Source::Mag(k) => i.mag.b_t[k],
        Source::MagAge => i.t_s - i.mag.t_s,
        Source::Sun(k) => unit(i.sun.body, k),
        Source::SunValid => f64::from(u8::from(i.sun.body.is_some())),
        Source::Nadir(k) => unit(i.nadir.body, k),
        Source::NadirValid => f64::from(u8::from(i.nadir.body.is_some())),
        Source::WheelH(k) => i.wheel_h_nms[k],
        Source::REci(k) => i.nav.r_eci_m[k],
        Source::VEci(k) => i.nav.v_eci_m_s[k],
        Source::Utc => i.utc_s_since_j2000,
    }
}
