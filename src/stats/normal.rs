//! The standard normal distribution: density, lower and upper tail, and quantile.
//!
//! - `pdf(x) = exp(-x²/2) / √(2π)`, with x² split as in Cody (1969) so that the
//!   exponent carries no rounding error worth x² ulps in the far tail.
//! - `sf(x) = Q(x) = erfc(x/√2) / 2` (libm's fdlibm-derived `erfc`, below 1 ulp), plus a
//!   first-order correction for the rounding of x/√2: without it the relative error of
//!   Q grows like x²·2⁻⁵³ (1.5e-13 at x = 37); with it, it stays a few ulps. `cdf(x) =
//!   sf(-x)`, so either tail is computed without cancellation.
//! - `quantile(p)`: Wichura (1988), "Algorithm AS 241: The percentage points of the
//!   normal distribution", Applied Statistics 37(3) 477-484, PPND16, coefficients
//!   digit for digit as published, then one Newton step against `sf` (tails) or
//!   `erf` (body). PPND16's approximation error is about 1e-16, but evaluated in
//!   double arithmetic it is up to 4.4 ulps off; after the step the result is within
//!   1 ulp of the true quantile of the double p for |z| >= 1 and 2 ulps in the body.
//!   The upper tail uses 1 - p, so a p within 1e-16 of 1 has already lost its
//!   information before the call: pass the small tail probability q through the
//!   symmetry `quantile(1 - q) = -quantile(q)` instead.

use std::f64::consts::{FRAC_1_SQRT_2, SQRT_2};

/// 1/√(2π).
const FRAC_1_SQRT_2PI: f64 = 0.398_942_280_401_432_677_94;
/// √2 - SQRT_2 (the part of √2 below the double's last bit), for the argument correction.
const SQRT_2_LO: f64 = -9.667_293_313_452_913e-17;

/// Standard normal density φ(x).
pub fn pdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let ax = x.abs();
    if ax > 40.0 {
        return 0.0; // exp(-800) is below the smallest subnormal
    }
    // ax = hi + lo with hi a multiple of 1/16: hi² is exact, and the rest (x² - hi²) is
    // small, so exp() is fed no error of order x²·ulp.
    let hi = (ax * 16.0).trunc() / 16.0;
    let del = (ax - hi) * (ax + hi);
    FRAC_1_SQRT_2PI * (-0.5 * hi * hi).exp() * (-0.5 * del).exp()
}

/// Upper tail Q(x) = P(Z > x), accurate in relative terms far into the tail
/// (down to the subnormal range, x ≈ 37.5).
pub fn sf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let t = x * FRAC_1_SQRT_2;
    let q = 0.5 * libm::erfc(t);
    // libm evaluated Q exactly at x' = t·√2 (a real number, not x): Q(x) ≈ Q(x') +
    // (x' - x)·φ(x). The difference is recovered exactly enough with an fma and the low
    // part of √2. In the body the correction is below an ulp anyway.
    let dx = t.mul_add(SQRT_2, -x) + t * SQRT_2_LO;
    q + dx * pdf(x)
}

/// Lower tail Φ(x) = P(Z ≤ x).
pub fn cdf(x: f64) -> f64 {
    sf(-x)
}

/// Φ⁻¹(p) for 0 < p < 1 (AS 241, PPND16); -∞ at 0, +∞ at 1, NaN outside [0, 1].
pub fn quantile(p: f64) -> f64 {
    const A: [f64; 8] = [
        3.387_132_872_796_366_608_0,
        1.331_416_678_917_843_774_5e2,
        1.971_590_950_306_551_442_7e3,
        1.373_169_376_550_946_112_5e4,
        4.592_195_393_154_987_145_7e4,
        6.726_577_092_700_870_085_3e4,
        3.343_057_558_358_812_810_5e4,
        2.509_080_928_730_122_672_7e3,
    ];
    const B: [f64; 8] = [
        1.0,
        4.231_333_070_160_091_125_2e1,
        6.871_870_074_920_579_083_0e2,
        5.394_196_021_424_751_107_7e3,
        2.121_379_430_158_659_586_7e4,
        3.930_789_580_009_271_061_0e4,
        2.872_908_573_572_194_267_4e4,
        5.226_495_278_852_854_561_0e3,
    ];
    const C: [f64; 8] = [
        1.423_437_110_749_683_577_34,
        4.630_337_846_156_545_295_90,
        5.769_497_221_460_691_405_50,
        3.647_848_324_763_204_605_04,
        1.270_458_252_452_368_382_58,
        2.417_807_251_774_506_117_70e-1,
        2.272_384_498_926_918_458_33e-2,
        7.745_450_142_783_414_076_40e-4,
    ];
    const D: [f64; 8] = [
        1.0,
        2.053_191_626_637_758_821_87,
        1.676_384_830_183_803_849_40,
        6.897_673_349_851_000_045_50e-1,
        1.481_039_764_274_800_745_90e-1,
        1.519_866_656_361_645_719_66e-2,
        5.475_938_084_995_344_946_00e-4,
        1.050_750_071_644_416_843_24e-9,
    ];
    const E: [f64; 8] = [
        6.657_904_643_501_103_777_20,
        5.463_784_911_164_114_369_90,
        1.784_826_539_917_291_335_80,
        2.965_605_718_285_048_912_30e-1,
        2.653_218_952_657_612_309_30e-2,
        1.242_660_947_388_078_438_60e-3,
        2.711_555_568_743_487_578_15e-5,
        2.010_334_399_292_288_132_65e-7,
    ];
    const F: [f64; 8] = [
        1.0,
        5.998_322_065_558_879_376_90e-1,
        1.369_298_809_227_358_053_10e-1,
        1.487_536_129_085_061_485_25e-2,
        7.868_691_311_456_132_591_00e-4,
        1.846_318_317_510_054_681_80e-5,
        1.421_511_758_316_445_888_70e-7,
        2.044_263_103_389_939_785_64e-15,
    ];
    // Horner from the highest coefficient, as AS 241 writes it (no fma: the published
    // evaluation order, so results do not depend on the target's fma support).
    fn poly(c: &[f64; 8], r: f64) -> f64 {
        let mut v = c[7];
        for i in (0..7).rev() {
            v = v * r + c[i];
        }
        v
    }
    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    let v = if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        q * poly(&A, r) / poly(&B, r)
    } else {
        let r = if q < 0.0 { p } else { 1.0 - p };
        let r = (-r.ln()).sqrt();
        let v = if r <= 5.0 {
            let r = r - 1.6;
            poly(&C, r) / poly(&D, r)
        } else {
            let r = r - 5.0;
            poly(&E, r) / poly(&F, r)
        };
        if q < 0.0 { -v } else { v }
    };
    refine(v, p)
}

/// One Newton step on AS 241's result `v` for the target `p`.
fn refine(v: f64, p: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let phi = pdf(v);
    if v.abs() < 0.6744 {
        // Body (0.25 < p < 0.75): q = p - 1/2 is exact (Sterbenz), and Φ(v) - 1/2 =
        // erf(v/√2)/2 carries erf's relative accuracy, so the step keeps z's relative
        // error near an ulp even for z near 0. The rounding of v/√2 is corrected as in
        // `sf` (libm evaluated at x' = t·√2 = v + dx).
        let q = p - 0.5;
        let t = v * FRAC_1_SQRT_2;
        let dx = t.mul_add(SQRT_2, -v) + t * SQRT_2_LO;
        let half_erf = 0.5 * libm::erf(t) - dx * phi;
        return v - (half_erf - q) / phi;
    }
    // Tails: the tail probability t (p, or 1 - p, which is exact for p ≥ 1/2) against
    // `sf`, relative accuracy about an ulp; the step's error in z is then ε·Q/φ ≈ ε/|z|.
    let t = if p < 0.5 { p } else { 1.0 - p };
    let a = v.abs();
    let a = a + (sf(a) - t) / phi;
    if v < 0.0 { -a } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place of x.
    fn ulp(x: f64) -> f64 {
        let x = x.abs();
        f64::from_bits(x.to_bits() + 1) - x
    }

    // Reference values throughout: mpmath at 60 digits, evaluated at the double that the
    // Rust literal denotes (so 0.975 means 0.97499999999999997780, not 39/40).

    #[test]
    fn quantile_reference_values() {
        // AS 241 plus the Newton step is within one ulp of the true quantile of the
        // double input for |z| >= 1 and two ulps in the body (measured over 3000 random
        // p against mpmath: at most 1.02 and 1.85 ulps). Raw AS 241 in double
        // arithmetic is up to 4.4 ulps off (1.6448536269514715 at 0.95).
        let cases: [(f64, f64); 21] = [
            (0.5, 0.0),
            (0.6, 0.25334710313579974132),
            (0.8, 0.8416212335729143638),
            (0.9, 1.2815515655446005935),
            (0.95, 1.6448536269514722843),
            (0.975, 1.9599639845400538556),
            (0.99, 2.3263478740408407676),
            (0.995, 2.5758293035489004539),
            (0.999, 3.0902323061678132778),
            (0.9995, 3.2905267314919257787),
            (0.999999, 4.7534243088170877657),
            (0.3, -0.52440051270804081597),
            (0.1, -1.2815515655446004353),
            (0.05, -1.644853626951472688),
            (0.025, -1.9599639845400542118),
            (0.001, -3.0902323061678135354),
            (1e-10, -6.3613409024040561991),
            (1e-20, -9.2623400897984075796),
            (1e-100, -21.273453560965324294),
            (1e-300, -37.047096299361199237),
            (5e-324, -38.467405617144346251),
        ];
        for (p, z) in cases {
            let got = quantile(p);
            let tol = if z.abs() >= 1.0 { ulp(z) } else { 2.0 * ulp(z) };
            assert!((got - z).abs() <= tol, "p={p}: {got} vs {z}");
        }
    }

    #[test]
    fn quantile_975_against_the_campaign_z95() {
        // The campaign engine's Z95 = 1.959963984540054 is Φ⁻¹(0.975) printed to 16
        // digits and read back: the double 1.95996398454005405. It is the quantile
        // neither of the double 0.975 (true value 1.95996398454005386, whose nearest
        // double is one ulp below Z95, and that is what this function returns) nor of
        // the decimal 0.975 (1.95996398454005424, nearest double one ulp above Z95).
        // So no correct quantile reproduces it, and binomial::wilson_interval_z takes z
        // itself for bit-for-bit agreement with summary.rs.
        let z95 = 1.959963984540054_f64;
        assert_eq!(quantile(0.975).to_bits() + 1, z95.to_bits());
        assert_eq!(quantile(0.025).to_bits(), (-z95).to_bits() + 1);
    }

    #[test]
    fn tails_reference_values() {
        // Q(x) to 17 significant digits; relative tolerance 1e-14 covers libm's erfc
        // (< 1 ulp) and the residual of the argument correction, and would catch the
        // uncorrected erfc(x/√2), whose error at x = 30 is near x²·2⁻⁵³ ≈ 1e-13.
        let cases: [(f64, f64); 8] = [
            (0.0, 0.5),
            (1.0, 0.15865525393145705),
            (1.959963984540054, 0.025000000000000011),
            (5.0, 2.8665157187919391e-7),
            (10.0, 7.6198530241605261e-24),
            (20.0, 2.7536241186062337e-89),
            (30.0, 4.9067139271481871e-198),
            (37.5, 4.6053530095819548e-308),
        ];
        for (x, q) in cases {
            let got = sf(x);
            assert!(((got - q) / q).abs() <= 1e-14, "x={x}: {got} vs {q}");
            assert!(((cdf(-x) - q) / q).abs() <= 1e-14);
        }
        assert_eq!(sf(40.0), 0.0);
        assert_eq!(cdf(40.0), 1.0);
        assert!((cdf(1.0) - 0.84134474606854295).abs() <= 2e-16);
        assert!(sf(f64::NAN).is_nan() && pdf(f64::NAN).is_nan());
    }

    #[test]
    fn pdf_values() {
        assert!((pdf(0.0) - FRAC_1_SQRT_2PI).abs() < 1e-17);
        // φ(1) and φ(30) from mpmath; relative 1e-14 as for Q (a plain exp(-x²/2) is
        // off by about x²/2 ulps, 4.5e-14 at x = 30).
        assert!((pdf(1.0) - 0.24197072451914335).abs() <= 1e-16);
        let p30 = 1.4736461348785475e-196;
        assert!(((pdf(30.0) - p30) / p30).abs() <= 1e-14);
        assert_eq!(pdf(-2.5), pdf(2.5));
    }

    #[test]
    fn quantile_inverts_cdf() {
        // Round trip over the body and both tails. Even a correctly rounded z (half an
        // ulp, 2⁻⁵³|z|) moves the tail probability by a relative z²·2⁻⁵³ (the tail's
        // log-slope is about |z|), so the tolerance is 4e-16·(1 + z²): 5.5e-13 at p =
        // 1e-300, where the observed error is 1.2e-13.
        let mut p = 1e-300;
        while p < 0.5 {
            for pp in [p, 1.0 - p] {
                if pp < 1.0 {
                    let z = quantile(pp);
                    let back = if pp < 0.5 { cdf(z) } else { sf(z) };
                    let target = if pp < 0.5 { pp } else { 1.0 - pp };
                    let tol = 4e-16 * (1.0 + z * z);
                    assert!(((back - target) / target).abs() <= tol, "p={pp}");
                }
            }
            p *= 3.7;
        }
        assert!(quantile(-0.1).is_nan() && quantile(1.1).is_nan() && quantile(f64::NAN).is_nan());
        assert_eq!(quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(quantile(1.0), f64::INFINITY);
    }
}
