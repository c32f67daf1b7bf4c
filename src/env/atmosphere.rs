//! CIRA-72 piecewise exponential atmosphere (seed 2.2.1, eq. 9).
//!
//! `rho = rho0 exp(-(h - h0) / H)` with the band of Wertz (1978, table 4-3) / Vallado
//! (*Fundamentals of Astrodynamics*, table 8-4) for which `h0 <= h < next h0` (the first
//! band below 0 km, the last above 1000 km). `h` is the geodetic height above WGS-84.

/// (h0 km, rho0 kg/m^3, H km).
const TABLE: [(f64, f64, f64); 28] = [
    (0.0, 1.225, 7.249),
    (25.0, 3.899e-2, 6.349),
    (30.0, 1.774e-2, 6.682),
    (40.0, 3.972e-3, 7.554),
    (50.0, 1.057e-3, 8.382),
    (60.0, 3.206e-4, 7.714),
    (70.0, 8.770e-5, 6.549),
    (80.0, 1.905e-5, 5.799),
    (90.0, 3.396e-6, 5.382),
    (100.0, 5.297e-7, 5.877),
    (110.0, 9.661e-8, 7.263),
    (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636),
    (140.0, 3.845e-9, 16.149),
    (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740),
    (200.0, 2.789e-10, 37.105),
    (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628),
    (350.0, 9.518e-12, 53.298),
    (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828),
    (500.0, 6.967e-13, 63.822),
    (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667),
    (800.0, 1.170e-14, 124.64),
    (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
];

/// Density (kg/m^3) at height `h_m` (m).
pub fn density(h_m: f64) -> f64 {
    let h_km = h_m / 1000.0;
    // Last band whose base is at or below h (the first band below 0 km).
    let i = TABLE.iter().rposition(|b| b.0 <= h_km).unwrap_or(0);
    let (h0, rho0, scale) = TABLE[i];
    rho0 * (-(h_km - h0) / scale).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At a band base the density is the table value exactly (hand check).
    #[test]
    fn band_bases_return_table_values() {
        for &(h0, rho0, _) in TABLE.iter() {
            assert!((density(h0 * 1000.0) - rho0).abs() <= 1e-15 * rho0);
        }
    }

    /// Hand-worked: 550 km lies in the 500 km band: 6.967e-13 exp(-50/63.822).
    #[test]
    fn mid_band_hand_case() {
        let expected = 6.967e-13 * (-50.0_f64 / 63.822).exp();
        assert!((density(550e3) - expected).abs() < 1e-24);
        // Below 0 km and above 1000 km: the end bands extrapolate.
        assert!((density(-1000.0) - 1.225 * (1.0_f64 / 7.249).exp()).abs() < 1e-12);
        assert!((density(1.1e6) - 3.019e-15 * (-100.0_f64 / 268.0).exp()).abs() < 1e-27);
    }

    /// Density falls monotonically with height (the table's bands join without jumps
    /// large enough to reverse it).
    #[test]
    fn monotone_decreasing() {
        let mut prev = f64::INFINITY;
        for k in 0..1200 {
            let rho = density(k as f64 * 1000.0);
            assert!(rho < prev, "at {k} km");
            prev = rho;
        }
    }
}
