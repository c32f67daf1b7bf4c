//! The Sun: position models and the cylindrical Earth shadow (seed 2.2.2).
//!
//! **Almanac** (default): the low-precision solar ephemeris of the Astronomical Almanac
//! (section C, "Low precision formulas for the Sun", about 0.01 deg), with
//! `n = JD - 2451545.0`:
//! ```text
//! L = 280.460 + 0.9856474 n,  g = 357.528 + 0.9856003 n          (deg)
//! lambda = L + 1.915 sin g + 0.020 sin 2g,  eps = 23.439 - 4e-7 n (deg)
//! R = 1.00014 - 0.01671 cos g - 0.00014 cos 2g                   (AU)
//! s_N = R AU [cos lambda, cos eps sin lambda, sin eps sin lambda]
//! ```
//! **Circular** (seed eqs. 14-16): `s_N = AU [cos nt, sin nt cos e, sin nt sin e]` with
//! n = 1.9924e-7 rad/s, e = 23.45 deg and t in seconds from the epoch.
//!
//! **Eclipse** (cylindrical shadow): in shadow when `r . s_E < 0` and
//! `|r - (r . s_E) s_E| < R_E`, with `s_E` the unit Earth-to-Sun vector.

use crate::constants::{AU, P_SUN_1AU, R_EARTH};
pub use crate::scenario::SunModel;
use crate::simd::{Real, V3};
use nalgebra::Vector3;

/// Mean motion of the seed's circular Sun model, rad/s.
pub const CIRCULAR_SUN_RATE: f64 = 1.9924e-7;
/// Obliquity of the seed's circular Sun model, deg.
pub const CIRCULAR_SUN_OBLIQUITY_DEG: f64 = 23.45;

/// Earth-to-Sun vector in N (m) from the Almanac formulas at Julian date `jd` (UT = TT).
pub fn sun_almanac(jd: f64) -> Vector3<f64> {
    let n = jd - 2451545.0;
    let l = 280.460 + 0.9856474 * n;
    let g = (357.528 + 0.9856003 * n).to_radians();
    let lambda = (l + 1.915 * g.sin() + 0.020 * (2.0 * g).sin()).to_radians();
    let eps = (23.439 - 4.0e-7 * n).to_radians();
    let r = (1.00014 - 0.01671 * g.cos() - 0.00014 * (2.0 * g).cos()) * AU;
    let (sl, cl) = lambda.sin_cos();
    Vector3::new(r * cl, r * eps.cos() * sl, r * eps.sin() * sl)
}

/// A quantity with its first and second time derivatives (forward-mode differentiation),
/// so that the almanac's formulas give the Sun's velocity and acceleration exactly.
#[derive(Debug, Clone, Copy)]
struct Jet {
    v: f64,
    d: f64,
    dd: f64,
}

impl Jet {
    /// `c0 + c1 x`.
    fn affine(c0: f64, c1: f64, x: Jet) -> Jet {
        Jet {
            v: c0 + c1 * x.v,
            d: c1 * x.d,
            dd: c1 * x.dd,
        }
    }
    fn scale(self, k: f64) -> Jet {
        Jet {
            v: self.v * k,
            d: self.d * k,
            dd: self.dd * k,
        }
    }
    fn add(self, o: Jet) -> Jet {
        Jet {
            v: self.v + o.v,
            d: self.d + o.d,
            dd: self.dd + o.dd,
        }
    }
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        }
    }
    fn sin_cos(self) -> (Jet, Jet) {
        let (s, c) = self.v.sin_cos();
        let d2 = self.d * self.d;
        (
            Jet {
                v: s,
                d: c * self.d,
                dd: c * self.dd - s * d2,
            },
            Jet {
                v: c,
                d: -s * self.d,
                dd: -s * self.dd - c * d2,
            },
        )
    }
}

/// Position (m), velocity (m/s) and acceleration (m/s^2) of the Sun relative to the
/// Earth in N from the Almanac formulas at Julian date `jd`: the formulas of
/// [`sun_almanac`] differentiated twice in time (forward mode; `dn/dt = 1/86400` per s).
pub fn sun_almanac_motion(jd: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let n = Jet {
        v: jd - 2451545.0,
        d: 1.0 / 86400.0,
        dd: 0.0,
    };
    let deg = std::f64::consts::PI / 180.0;
    let l = Jet::affine(280.460, 0.9856474, n);
    let g = Jet::affine(357.528, 0.9856003, n).scale(deg);
    let (sg, cg) = g.sin_cos();
    let (s2g, c2g) = g.scale(2.0).sin_cos();
    let lambda = l.add(sg.scale(1.915)).add(s2g.scale(0.020)).scale(deg);
    let eps = Jet::affine(23.439, -4.0e-7, n).scale(deg);
    let r = Jet::affine(1.00014, -0.01671, cg)
        .add(c2g.scale(-0.00014))
        .scale(AU);
    let (sl, cl) = lambda.sin_cos();
    let (se, ce) = eps.sin_cos();
    let (x, y, z) = (r.mul(cl), r.mul(ce).mul(sl), r.mul(se).mul(sl));
    (
        Vector3::new(x.v, y.v, z.v),
        Vector3::new(x.d, y.d, z.d),
        Vector3::new(x.dd, y.dd, z.dd),
    )
}

/// Earth-to-Sun vector in N (m) from the seed's circular model, `t_s` after the epoch.
pub fn sun_circular(t_s: f64) -> Vector3<f64> {
    let (s, c) = (CIRCULAR_SUN_RATE * t_s).sin_cos();
    let e = CIRCULAR_SUN_OBLIQUITY_DEG.to_radians();
    Vector3::new(c, s * e.cos(), s * e.sin()) * AU
}

/// Velocity of the Sun relative to the Earth in N (m/s) of the circular model (seed
/// algorithm 2): `AU n [-sin nt, cos nt cos e, cos nt sin e]`.
pub fn sun_circular_velocity(t_s: f64) -> Vector3<f64> {
    let (s, c) = (CIRCULAR_SUN_RATE * t_s).sin_cos();
    let e = CIRCULAR_SUN_OBLIQUITY_DEG.to_radians();
    Vector3::new(-s, c * e.cos(), c * e.sin()) * (AU * CIRCULAR_SUN_RATE)
}

/// True when the spacecraft at `r_n` is inside the cylindrical shadow of the Earth,
/// `sun_n` being the Earth-to-Sun vector: `r . s < 0` and `|r - (r . s) s| < R_E` with
/// `s = sun_n / |sun_n|`. Over [`Real`]: for one run or lane by lane for a batch.
#[inline(always)]
pub fn in_eclipse<T: Real>(r_n: &V3<T>, sun_n: &V3<T>) -> T::Mask {
    let s = sun_n.div(sun_n.norm());
    let along = r_n.dot(s);
    T::and(
        along.lt(T::splat(0.0)),
        r_n.sub(s.scale(along)).norm().lt(T::splat(R_EARTH)),
    )
}

/// Solar radiation pressure (N/m^2) at distance `d_m` from the Sun: `P (AU / d)^2`.
#[inline(always)]
pub fn solar_pressure<T: Real>(d_m: T) -> T {
    let x = T::splat(AU) / d_m;
    T::splat(P_SUN_1AU) * (x * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The differentiated almanac: its position is the almanac's (to round-off: the
    /// formulas are regrouped), and its velocity and acceleration match central
    /// differences of the almanac. A Julian date near 2.46e6 resolves only 5e-10 day
    /// (40 us), which moves a +-60 s difference by ~3e-7 relative and ruins a second
    /// difference over +-60 s (~10 %); so the velocity is differenced over +-0.1 day
    /// (truncation (n h)^2 / 6 = 5e-7 relative at n = 2e-7 rad/s) and the acceleration
    /// over +-0.5 day (truncation (n h)^2 / 12 = 6e-6): bounds of 2e-6 and 1e-4
    /// relative. The acceleration is also the inverse-square pull towards the Sun within
    /// the series' own truncation (~1e-2).
    #[test]
    fn almanac_motion_is_the_derivative_of_the_almanac() {
        for jd in [2451545.0, 2460754.876, 2461000.25, 2462000.5] {
            let (p, v, a) = sun_almanac_motion(jd);
            assert!((p - sun_almanac(jd)).norm() < 1e-14 * p.norm(), "{jd}");
            let diff = |h_day: f64| {
                let (m, c, q) = (
                    sun_almanac(jd - h_day),
                    sun_almanac(jd),
                    sun_almanac(jd + h_day),
                );
                let h = h_day * 86400.0;
                ((q - m) / (2.0 * h), (q - c * 2.0 + m) / (h * h))
            };
            let (v_fd, _) = diff(0.1);
            let (_, a_fd) = diff(0.5);
            assert!((v - v_fd).norm() < 2e-6 * v.norm(), "{jd}: {v} vs {v_fd}");
            assert!((a - a_fd).norm() < 1e-4 * a.norm(), "{jd}: {a} vs {a_fd}");
            let pull = -p * (1.32712440018e20 / p.norm().powi(3));
            assert!(
                (a - pull).norm() < 2e-2 * pull.norm(),
                "{jd}: {a} vs {pull}"
            );
        }
    }

    /// At the 2025 March equinox (20 March 09:01 UTC) the Sun's ecliptic longitude is
    /// 0 by definition; the low-precision series is good to ~0.01 deg, so the angle from
    /// +x must be below ~0.02 deg. Distance: ~0.9958 AU in late March.
    #[test]
    fn equinox_sun_is_on_the_x_axis() {
        let jd = 2460754.5 + (9.0 * 3600.0 + 60.0) / 86400.0;
        let s = sun_almanac(jd);
        let ang = s.y.hypot(s.z).atan2(s.x).to_degrees();
        assert!(ang < 0.02, "{ang}");
        assert!((s.norm() / AU - 0.9959).abs() < 5e-4);
    }

    /// The two models agree to about a degree at the default epoch (contract).
    #[test]
    fn circular_and_almanac_agree_to_a_degree_at_the_epoch() {
        let jd0 = 2460754.5 + (9.0 * 3600.0 + 60.0) / 86400.0;
        for k in 0..10 {
            let t = k as f64 * 5000.0;
            let a = sun_almanac(jd0 + t / 86400.0);
            let c = sun_circular(t);
            let ang = crate::frames::angle_between(&a, &c).to_degrees();
            assert!(ang < 1.5, "{ang}");
        }
    }

    /// The circular model's velocity is its time derivative (central difference,
    /// relative error O((n h)^2) ~ 1e-9 at h = 1000 s).
    #[test]
    fn circular_velocity_is_derivative() {
        let h = 1000.0;
        let t = 3.0e6;
        let vd = (sun_circular(t + h) - sun_circular(t - h)) / (2.0 * h);
        let v = sun_circular_velocity(t);
        assert!((vd - v).norm() / v.norm() < 1e-8);
    }

    /// Hand cases of the cylinder: behind the Earth on the axis (shadow), behind but
    /// off-axis by more than R_E (lit), on the day side (lit), just inside the edge.
    #[test]
    fn cylindrical_shadow_hand_cases() {
        let sun = V3::<f64>::splat([AU, 0.0, 0.0]);
        let at = |x: f64, y: f64, z: f64| in_eclipse(&V3::<f64>::splat([x, y, z]), &sun);
        assert!(at(-7.0e6, 0.0, 0.0));
        assert!(!at(-7.0e6, R_EARTH + 1.0, 0.0));
        assert!(at(-7.0e6, 0.0, R_EARTH - 1.0));
        assert!(!at(7.0e6, 0.0, 0.0));
    }

    #[test]
    fn pressure_scales_with_inverse_square() {
        assert!((solar_pressure(AU) - 1361.0 / 299792458.0).abs() < 1e-20);
        assert!((solar_pressure(2.0 * AU) - 0.25 * 1361.0 / 299792458.0).abs() < 1e-20);
    }

    /// The shadow and pressure over `Real` are the nalgebra forms they replaced
    /// (`normalize`, `dot`, `norm`, `powi(2)`), bit for bit, on random geometries about
    /// the Earth (over a tenth of them in the shadow) and Sun distances of both models.
    #[test]
    fn shadow_and_pressure_equal_their_nalgebra_forms_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut shadowed, n) = (0, 20_000);
        for _ in 0..n {
            let mut unit = || {
                Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
            };
            let (s_dir, r) = (unit().normalize(), unit() * 8.0e6);
            let sun = s_dir * AU * (0.98 + 0.04 * rng.random::<f64>());
            let s = sun.normalize();
            let along = r.dot(&s);
            let want = along < 0.0 && (r - s * along).norm() < R_EARTH;
            assert_eq!(in_eclipse(&V3::from(&r), &V3::from(&sun)), want);
            let d = (sun - r).norm();
            assert_eq!(
                solar_pressure(d).to_bits(),
                (P_SUN_1AU * (AU / d).powi(2)).to_bits()
            );
            shadowed += usize::from(want);
        }
        assert!(shadowed > n / 10, "the shadow is exercised: {shadowed}");
    }
}
