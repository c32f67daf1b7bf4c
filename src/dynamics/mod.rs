//! How the body moves: the torques acting on it and the gyrostat equations of motion.
pub mod gyrostat;
pub mod lanes;
pub mod step;
pub mod torques;
