//! The environment along the default orbit against the independent implementation
//! (`tests/data/reference_environment.csv`, every 10 s for one orbit). Each tolerance is
//! set from what the two implementations can legitimately differ by (round-off of the
//! same closed forms), far below any modelling difference; the measured worst cases are
//! printed and quoted beside each bound.

use crate::common;
use adcs_mc::env::Environment;
use adcs_mc::scenario::Scenario;
use common::{col, read_csv};
use nalgebra::Vector3;

#[test]
fn environment_matches_the_independent_reference() {
    let s = Scenario::default();
    let env = Environment::from_scenario(&s, 6000.0).unwrap();
    let (head, rows) = read_csv("reference_environment.csv");
    let c = |n: &str| col(&head, n);
    let v3 = |r: &Vec<f64>, n: &str| Vector3::new(r[c(n)], r[c(n) + 1], r[c(n) + 2]);
    let mut worst = [0.0f64; 9];
    let mut eclipse_rows = 0;
    for r in &rows {
        let e = env.sample(r[c("t_s")]);
        let d = [
            (e.r_n - v3(r, "r_x")).norm(),
            (e.v_n - v3(r, "v_x")).norm(),
            (e.gmst_rad() - r[c("gmst_rad")]).abs(),
            (e.b_n - v3(r, "bN_x")).norm() * 1e9,
            angle(&e.sun_n, &v3(r, "sun_x")),
            ((e.sun_n.norm() - v3(r, "sun_x").norm()) / e.sun_n.norm()).abs(),
            ((e.p_srp - r[c("P_srp")]) / 4.5e-6).abs(),
            (e.h_m - r[c("h_m")]).abs(),
            ((e.rho - r[c("rho")]) / r[c("rho")]).abs(),
        ];
        for i in 0..9 {
            worst[i] = worst[i].max(d[i]);
        }
        assert_eq!(
            e.eclipse,
            r[c("eclipse")] > 0.5,
            "eclipse flag at t = {}",
            r[c("t_s")]
        );
        eclipse_rows += usize::from(e.eclipse);
    }
    eprintln!(
        "worst: r {:.2e} m, v {:.2e} m/s, gmst {:.2e} rad, bN {:.2e} nT, sun dir {:.2e} rad, sun dist {:.2e} rel, P {:.2e} rel, h {:.2e} m, rho {:.2e} rel; {eclipse_rows} eclipse rows",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6], worst[7], worst[8]
    );
    // The orbit has a shadow pass (SSO at the equinox): make sure the flag was exercised.
    assert!(eclipse_rows > 100 && eclipse_rows < 300, "{eclipse_rows}");
    // Kepler's equation solved to machine precision on both sides: 1e-3 m and 1e-6 m/s
    // are ~1e-10 relative, round-off level for ~7e6 m.
    assert!(worst[0] < 1e-3, "position {:.3e} m", worst[0]);
    assert!(worst[1] < 1e-6, "velocity {:.3e} m/s", worst[1]);
    // IAU-82 GMST in double precision: 1e-9 rad.
    assert!(worst[2] < 1e-9, "gmst {:.3e} rad", worst[2]);
    // IGRF-14 synthesis: the reference agrees with ppigrf to 2e-4 nT; 1e-3 nT.
    assert!(worst[3] < 1e-3, "field {:.3e} nT", worst[3]);
    // Same Almanac series evaluated in double precision: 1e-8 rad, 1e-9 relative.
    assert!(worst[4] < 1e-8, "sun direction {:.3e} rad", worst[4]);
    assert!(worst[5] < 1e-9, "sun distance {:.3e}", worst[5]);
    assert!(worst[6] < 1e-9, "solar pressure {:.3e}", worst[6]);
    // Geodetic height from the same position: 1e-3 m.
    assert!(worst[7] < 1e-3, "height {:.3e} m", worst[7]);
    // Density: exp of the same band; relative 1e-9.
    assert!(worst[8] < 1e-9, "density {:.3e}", worst[8]);
}

fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}
