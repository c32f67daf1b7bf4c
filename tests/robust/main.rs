//! Robustness: bad input, fuzzed input, kills and signals, numerical failure and failing
//! output directories, each against the real binary. One test binary; each other file of
//! this folder is a module (`cargo test --test robust robust_interrupt::` runs one). The
//! fault-injection hooks (`ADCS_MC_TEST_*`) are set on the child processes only, never in
//! this process, so the modules can share it.

#[path = "../robust_support/mod.rs"]
mod robust_support;

mod robust_bad_input;
mod robust_fmu;
mod robust_fuzz;
mod robust_interrupt;
mod robust_limits;
mod robust_numerics;
mod robust_output;
mod robust_progress;
mod robust_recover;
mod robust_stop;
mod robust_verify;
