//! The simulator: scenario in, time history and outcome out.
pub mod parquet;
pub mod record;
pub mod simulator;
mod validate;
pub mod watch;
