//! The flight software and the hardware it talks to: sensors, actuators, attitude
//! determination, control laws and mode logic, the seam through which the simulator drives
//! any flight software ([`seam`]), and the built-in flight software behind it
//! ([`builtin`]). The flight software sees only sensor outputs and its own models, never
//! the true state: the seam's types carry nothing else.
pub mod actuators;
pub mod builtin;
pub mod control;
pub mod determination;
pub mod fmu;
pub mod mekf;
pub mod modes;
pub mod seam;
pub mod sensors;
