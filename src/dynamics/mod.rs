//! How the body moves: the torques acting on it and the gyrostat equations of motion.
pub mod gyrostat;
pub mod step;
pub mod torques;

/// The number types moved to [`crate::simd`]; this path is kept for code that still names
/// `dynamics::lanes`.
pub use crate::simd::lanes;
