//! Per-run random streams: a pure function of (campaign seed, run index), never of the
//! thread count or the order in which runs complete.
//!
//! Each purpose has its own ChaCha8 key, `key = seed (8 bytes LE) || domain tag (8 bytes)
//! || "adcs-mc\0" || 0^8`, and the run index (or, for the Latin hypercube strata, the
//! grid-point index) is the ChaCha stream id (its 64-bit nonce); with `"pairing":
//! "common"` the run's case index (`Campaign::case_of`) and, for the strata, the case
//! axis's value index take their place. ChaCha is a
//! pseudo-random function of (key, nonce, counter), so the streams are independent for
//! every practical purpose, and a run can be regenerated alone (`adcs-mc rerun`).
//!
//! These constants are part of the reproducibility contract: changing them changes
//! every campaign's results.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Domain of the dispersion draws of a run (stream = run index).
pub const DOMAIN_DISPERSION: &[u8; 8] = b"disperse";
/// Domain of the seed of a run's sensor-noise streams (stream = run index).
pub const DOMAIN_NOISE: &[u8; 8] = b"sensnois";
/// Domain of the Latin hypercube strata permutations (stream = grid-point index).
pub const DOMAIN_LHS: &[u8; 8] = b"latinhyp";

fn key(seed: u64, domain: &[u8; 8]) -> [u8; 32] {
    let mut k = [0u8; 32];
    k[..8].copy_from_slice(&seed.to_le_bytes());
    k[8..16].copy_from_slice(domain);
    k[16..24].copy_from_slice(b"adcs-mc\0");
    k
}

/// The stream of `domain` for campaign `seed` and stream id `id`.
pub fn stream(seed: u64, domain: &[u8; 8], id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::from_seed(key(seed, domain));
    rng.set_stream(id);
    rng
}

/// The dispersion stream of run `run`.
pub fn dispersion_rng(seed: u64, run: u64) -> ChaCha8Rng {
    stream(seed, DOMAIN_DISPERSION, run)
}

/// The `simulation.seed` of run `run` (the seed of its sensor-noise streams): the first
/// word of its noise-domain stream.
pub fn noise_seed(seed: u64, run: u64) -> u64 {
    stream(seed, DOMAIN_NOISE, run).next_u64()
}

/// The stream that draws the Latin hypercube permutations of grid point `point`.
pub fn lhs_rng(seed: u64, point: u64) -> ChaCha8Rng {
    stream(seed, DOMAIN_LHS, point)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_run_domain_and_seed() {
        let a = dispersion_rng(7, 0).next_u64();
        assert_eq!(a, dispersion_rng(7, 0).next_u64());
        assert_ne!(a, dispersion_rng(7, 1).next_u64());
        assert_ne!(a, dispersion_rng(8, 0).next_u64());
        assert_ne!(a, stream(7, DOMAIN_NOISE, 0).next_u64());
        assert_ne!(noise_seed(7, 0), noise_seed(7, 1));
    }
}
