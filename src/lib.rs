//! adcs-mc: a deterministic CubeSat attitude determination and control simulator and
//! the Monte Carlo campaign engine around it.
//!
//! Data flows one way: scenario -> [`sim::simulator::Simulator`] -> run outcome and time
//! history -> tables. The environment ([`env`](mod@env)) does not depend on attitude; the flight
//! software ([`fsw`]) sees only sensor outputs; the dynamics ([`dynamics`]) move the true
//! state. Conventions are stated once in [`frames`]: SI units, `q_BN` scalar last,
//! `v_B = A_BN v_N`.

pub mod app;
pub mod build_identity;
pub mod campaign;
pub mod cli;
pub mod constants;
pub mod dynamics;
pub mod env;
pub mod frames;
pub mod fsio;
pub mod fsw;
pub mod report;
pub mod scenario;
pub mod sim;
pub mod simd;
pub mod spacecraft;
pub mod stats;
pub mod suggest;
#[cfg(test)]
mod testdata;
