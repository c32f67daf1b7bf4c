//! Numbers for one run (`f64`) or for several runs side by side ([`Lanes`]), the 3-vector
//! [`V3`] over them, and the instruction set ([`Isa`]) a batch's code is compiled for, so
//! that the integration step ([`crate::dynamics::step`]), the environment's sampling
//! ([`crate::env`]) and the frames' lane-wise functions ([`crate::frames`]) are written
//! once and serve a single run and a batch of runs in SIMD registers.
//!
//! Both do the same IEEE-754 operations in the same order on every lane: `+ - * /` and
//! `sqrt` are correctly rounded in scalar and vector units alike, nothing is fused (Rust
//! never contracts `a * b + c` into an FMA), and branches become per-lane selects of the
//! same two values. A run's result therefore does not depend on whether it was stepped
//! alone or in a batch, on which runs shared its batch, nor on the CPU's vector width
//! (tested bit for bit in [`lanes`], `dynamics::step` and
//! `tests/physics/batch_equals_single.rs`).
//! The one freedom IEEE-754 leaves, the sign and payload of a NaN, does not reach a
//! result: a non-finite state ends the run as diverged.
//!
//! Code that has a baseline and an AVX2 copy is chosen with one macro, `dispatch!`
//! ([`isa`]), which writes the pair and the `match` on [`Isa`].

pub mod isa;
pub mod lanes;

pub(crate) use isa::dispatch;
pub use isa::{Batch, Isa, LANES};
pub(crate) use lanes::lane_struct;
pub use lanes::{Lane, LaneMask, Lanes, Real, V3};
