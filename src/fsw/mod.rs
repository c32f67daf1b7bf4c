//! The flight software and the hardware it talks to: sensors, actuators, attitude
//! determination, control laws and mode logic, and the cycle that runs them. The flight
//! software sees only sensor outputs and its own models, never the true state.
pub mod actuators;
pub mod control;
pub mod cycle;
pub mod determination;
pub mod mekf;
pub mod modes;
pub mod sensors;
