//! The simulator's physics: the models against independent reference data, the assembled
//! simulator's invariants, the detumbling laws and the MEKF, and the SIMD step and batch
//! against the scalar reference, and the flight-software seam. One test binary; each other file of this folder is a
//! module (`cargo test --test physics mekf::` runs one).

#[path = "../common/mod.rs"]
mod common;

mod batch_equals_single;
mod detumble_laws;
mod fsw_seam;
mod mekf;
mod reference_environment;
mod reference_run;
mod simulator;
mod step_mirrors_reference;
