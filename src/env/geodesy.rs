//! WGS-84 geodetic coordinates and local North-East-Down frames.
//!
//! Ellipsoid: a = 6378137 m, f = 1/298.257223563, e² = f(2 − f) (NIMA TR8350.2).
//!
//! Geodetic → ECEF: N(φ) = a / √(1 − e² sin²φ),
//! x = (N + h) cosφ cosλ, y = (N + h) cosφ sinλ, z = (N(1 − e²) + h) sinφ.
//!
//! ECEF → geodetic: Bowring's (1976) parametric-latitude iteration,
//! tanφ = (z + e'² b sin³β) / (p − e² a cos³β), tanβ = (1 − f) tanφ, started from
//! tanβ = z / ((1 − f) p); the error falls by ~e⁴ per pass, so 3 passes give far below
//! 1 µm for any point above the Earth's centre region. Height uses the form
//! h = p cosφ + z sinφ − a √(1 − e² sin²φ), which is well conditioned at the poles
//! (unlike p / cosφ − N).
//!
//! Geocentric spherical (r, θ = colatitude, φ = longitude) field components are turned
//! into geodetic NED by rotating about East through ψ = φ_geodetic − (90° − θ):
//! N = −B_θ cosψ − B_r sinψ, E = B_φ, D = B_θ sinψ − B_r cosψ
//! (e.g. Langel 1987, "The main field", in Geomagnetism vol. 1, eq. 5 / the conversion used
//! by IGRF synthesis programs).

use nalgebra::{Matrix3, Vector3};

/// WGS-84 semi-major axis (m).
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 semi-minor axis (m).
pub const WGS84_B: f64 = WGS84_A * (1.0 - WGS84_F);
/// WGS-84 first eccentricity squared.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// Geodetic (WGS-84) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Geodetic latitude (rad), [−π/2, π/2].
    pub lat_rad: f64,
    /// Longitude (rad), (−π, π].
    pub lon_rad: f64,
    /// Height above the ellipsoid (m).
    pub h_m: f64,
}

/// ECEF position (m) of a geodetic point.
pub fn geodetic_to_ecef(lat_rad: f64, lon_rad: f64, h_m: f64) -> Vector3<f64> {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
    Vector3::new(
        (n + h_m) * cl * co,
        (n + h_m) * cl * so,
        (n * (1.0 - WGS84_E2) + h_m) * sl,
    )
}

/// Geodetic coordinates of an ECEF position (m). Accurate to well below 1 mm from the
/// surface to beyond GEO, including the poles (for `r` = 0 returns lat 0, h = −a).
pub fn ecef_to_geodetic(r: &Vector3<f64>) -> Geodetic {
    let (x, y, z) = (r.x, r.y, r.z);
    let p = x.hypot(y);
    let lon_rad = y.atan2(x);
    let ep2 = WGS84_E2 / (1.0 - WGS84_E2); // second eccentricity squared
    // Parametric latitude β: (sinβ, cosβ) kept as an unnormalised pair.
    let (mut sb, mut cb) = (z, (1.0 - WGS84_F) * p);
    let mut lat = 0.0;
    for _ in 0..3 {
        let n = sb.hypot(cb);
        if n == 0.0 {
            break; // r = 0
        }
        let (s, c) = (sb / n, cb / n);
        lat = (z + ep2 * WGS84_B * s * s * s).atan2(p - WGS84_E2 * WGS84_A * c * c * c);
        let (sl, cl) = lat.sin_cos();
        (sb, cb) = ((1.0 - WGS84_F) * sl, cl);
    }
    let (sl, cl) = lat.sin_cos();
    let h_m = p * cl + z * sl - WGS84_A * (1.0 - WGS84_E2 * sl * sl).sqrt();
    Geodetic {
        lat_rad: lat,
        lon_rad,
        h_m,
    }
}

/// Height (m) above the WGS-84 ellipsoid of an ECEF position. Invariant under rotation
/// about z, so an inertial (N-frame) position gives the same value.
pub fn geodetic_height(r: &Vector3<f64>) -> f64 {
    ecef_to_geodetic(r).h_m
}

/// Matrix taking geocentric spherical components [B_r, B_θ, B_φ] (θ = colatitude) at a
/// point to local geodetic [North, East, Down].
///
/// `geocentric_colat_rad` is the point's geocentric colatitude, `geodetic_lat_rad` its
/// geodetic latitude (same longitude).
pub fn spherical_to_geodetic_ned(geocentric_colat_rad: f64, geodetic_lat_rad: f64) -> Matrix3<f64> {
    let psi = geodetic_lat_rad - (std::f64::consts::FRAC_PI_2 - geocentric_colat_rad);
    let (s, c) = psi.sin_cos();
    #[rustfmt::skip]
    let m = Matrix3::new(
        -s, -c, 0.0,
        0.0, 0.0, 1.0,
        -c, s, 0.0,
    );
    m
}

/// Matrix taking ECEF components to local geodetic [North, East, Down] at geodetic
/// latitude `lat_rad`, longitude `lon_rad`.
pub fn ecef_to_ned(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    #[rustfmt::skip]
    let m = Matrix3::new(
        -sl * co, -sl * so, cl,
        -so, co, 0.0,
        -cl * co, -cl * so, -sl,
    );
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn hand_cases() {
        // Exact geometry; 1e-9 m is f64 rounding of ~6.4e6 m values.
        let r = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!((r - Vector3::new(WGS84_A, 0.0, 0.0)).norm() < 1e-9);
        let r = geodetic_to_ecef(FRAC_PI_2, 0.0, 100.0);
        assert!((r.z - (WGS84_B + 100.0)).abs() < 1e-9 && r.x.abs() < 1e-6);
        let g = ecef_to_geodetic(&Vector3::new(0.0, 0.0, -(WGS84_B + 500e3)));
        assert!(
            (g.lat_rad + FRAC_PI_2).abs() < 1e-15 && (g.h_m - 500e3).abs() < 1e-9,
            "{g:?}"
        );
        let g = ecef_to_geodetic(&Vector3::new(0.0, WGS84_A + 400e3, 0.0));
        assert!(g.lat_rad.abs() < 1e-15 && (g.lon_rad - FRAC_PI_2).abs() < 1e-15);
        assert!((g.h_m - 400e3).abs() < 1e-9);
        assert!((geodetic_height(&Vector3::new(0.0, 0.0, 7e6)) - (7e6 - WGS84_B)).abs() < 1e-9);
    }

    #[test]
    fn round_trips() {
        // Round trip within 1e-6 m (brief) over latitudes incl. ±90° and within 1e-3° of
        // the poles, heights from −1 km to GEO.
        let mut worst = 0.0f64;
        for &lat_deg in &[
            -90.0, -89.999, -89.72, -60.0, -30.0, -1e-7, 0.0, 10.0, 45.0, 80.0, 89.75, 89.9999,
            90.0,
        ] {
            for &lon_deg in &[-180.0, -100.0, 0.0, 37.0, 179.9] {
                for &h in &[-1e3, 0.0, 150e3, 593e3, 1045e3, 36e6] {
                    let (la, lo) = (f64::to_radians(lat_deg), f64::to_radians(lon_deg));
                    let r = geodetic_to_ecef(la, lo, h);
                    let g = ecef_to_geodetic(&r);
                    let r2 = geodetic_to_ecef(g.lat_rad, g.lon_rad, g.h_m);
                    worst = worst.max((r2 - r).norm());
                    assert!((g.h_m - h).abs() < 1e-6, "{lat_deg} {h} {g:?}");
                    assert!((g.lat_rad - la).abs() < 1e-13, "{lat_deg} {h} {g:?}");
                    if lat_deg.abs() < 90.0 {
                        let dlon = (g.lon_rad - lo + PI).rem_euclid(2.0 * PI) - PI;
                        assert!(dlon.abs() < 1e-12);
                    }
                }
            }
        }
        assert!(worst < 1e-6, "{worst}");
    }

    #[test]
    fn reference_file_heights() {
        // h_m column (independent implementation) within 1e-3 m at every row. Height is
        // invariant under rotation about z, so r_N is used directly.
        let (head, rows) = crate::testdata::numeric_csv("reference_environment.csv");
        let col = |n: &str| crate::testdata::col(&head, n);
        let (ix, ih) = (col("r_x"), col("h_m"));
        let mut worst = 0.0f64;
        for f in &rows {
            let r = Vector3::new(f[ix], f[ix + 1], f[ix + 2]);
            worst = worst.max((geodetic_height(&r) - f[ih]).abs());
        }
        assert!(worst < 1e-3, "worst height residual {worst} m");
        eprintln!("geodetic height: worst residual {worst:e} m");
    }

    #[test]
    fn ned_rotations_consistent() {
        // Spherical->NED composed with the spherical basis must equal ECEF->NED
        // (orthonormal matrices; 1e-14 = rounding).
        let (lat, lon, h) = (0.7_f64, -1.2_f64, 500e3);
        let r = geodetic_to_ecef(lat, lon, h);
        let colat = r.xy().norm().atan2(r.z);
        let (st, ct) = colat.sin_cos();
        let (sp, cp) = lon.sin_cos();
        // Columns: r̂, θ̂, φ̂ in ECEF.
        #[rustfmt::skip]
        let sph_to_ecef = Matrix3::new(
            st * cp, ct * cp, -sp,
            st * sp, ct * sp, cp,
            ct, -st, 0.0,
        );
        let a = ecef_to_ned(lat, lon) * sph_to_ecef;
        let b = spherical_to_geodetic_ned(colat, lat);
        assert!((a - b).abs().max() < 1e-14, "{a} {b}");
    }
}
