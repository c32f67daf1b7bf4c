//! The flight software and the hardware it talks to: sensors, actuators, attitude
//! determination, control laws and mode logic. The flight software sees only sensor
//! outputs and its own models, never the true state.
pub mod actuators;
pub mod control;
pub mod determination;
pub mod modes;
pub mod sensors;
