//! The detumbling laws and the sensor/actuator options around them, in the assembled
//! simulator: the B-dot limit cycle, detumbling without a gyro, the gain scale, the
//! coil-to-magnetometer coupling and duty cycling, and the gyro's range. Each tolerance is
//! argued where it is asserted.

use adcs_mc::frames::attitude_matrix;
use adcs_mc::fsw::control::DetumbleLaw;
use adcs_mc::scenario::Scenario;
use adcs_mc::sim::record::{Trajectory, column_index};
use adcs_mc::sim::simulator::Simulator;
use nalgebra::{Vector3, Vector4};

use crate::common;

use common::run_with_history as run;

use common::row_v3 as v3;

fn noiseless(law: DetumbleLaw) -> Scenario {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.control.detumble.law = law;
    s
}

/// The B-dot limit cycle (Avanzini & Giulietti 2012, sec. V; Stickler & Alfriend 1976):
/// B-dot damps the rate relative to the field, and on a near-polar orbit the field turns
/// twice per orbit about the orbit normal, so the body settles into a rotation of about
/// 2n about it. Reference orbit and disturbances, noise off, 3 orbits from 10 deg/s: over
/// the third orbit the mean inertial rate along the orbit normal is within 20 % of 2n
/// (0.124 deg/s; measured 0.126), and the mean rate across it below half of 2n (measured
/// 0.04 deg/s: the disturbances and the field's tilt keep some).
#[test]
fn bdot_settles_near_twice_the_orbital_rate_about_the_orbit_normal() {
    let mut s = noiseless(DetumbleLaw::Bdot);
    s.simulation.duration_orbits = 3.0;
    s.simulation.sample_s = 10.0;
    let sim = Simulator::new(&s).unwrap();
    let period = sim.env.orbit.period_s();
    let two_n = 2.0 * std::f64::consts::TAU / period;
    let mut tr = Trajectory::with_capacity(sim.sample_count());
    sim.run(Some(&mut tr));
    let qi = column_index("q1").unwrap();
    let (mut along, mut across, mut count) = (0.0, 0.0, 0.0);
    for pair in tr.rows.windows(2) {
        let row = &pair[0];
        if row[0] < 2.0 * period {
            continue;
        }
        // Orbit normal from successive positions (10 s apart: the orbit turns 0.6 deg).
        let h = v3(row, "r_x_m").cross(&v3(&pair[1], "r_x_m")).normalize();
        let q = Vector4::new(row[qi], row[qi + 1], row[qi + 2], row[qi + 3]);
        let w_n = attitude_matrix(&q).transpose() * v3(row, "w_x_rad_s");
        along += w_n.dot(&h);
        across += (w_n - h * w_n.dot(&h)).norm();
        count += 1.0;
    }
    let (along, across) = (along / count, across / count);
    assert!(
        (along / two_n - 1.0).abs() < 0.2,
        "along the orbit normal {:.4} deg/s, 2n = {:.4} deg/s",
        along.to_degrees(),
        two_n.to_degrees()
    );
    assert!(
        across < 0.5 * two_n,
        "across the orbit normal {:.4} deg/s",
        across.to_degrees()
    );
}

/// The B-dot laws read the magnetometer only: in detumbling mode a failed gyro (reading
/// zero) changes nothing of their run, bit for bit, and they still detumble from 10 deg/s
/// (B-dot within one orbit, as the gyro-based law does with a gyro; bang-bang, which stays
/// on at its limits and stalls for a while when the spin lies along the field, within
/// three). Rate feedback on a failed gyro commands nothing: the rate stays near 10 deg/s.
#[test]
fn the_bdot_laws_detumble_without_a_gyro() {
    for (law, orbits) in [(DetumbleLaw::Bdot, 1.0), (DetumbleLaw::BdotBangBang, 3.0)] {
        let mut s = Scenario::default();
        s.control.detumble.law = law;
        s.simulation.duration_orbits = orbits;
        let (healthy, _) = run(&s);
        s.sensors.gyro.failed = true;
        let (failed, tr) = run(&s);
        assert!(
            failed.passed,
            "{law:?}: final {} deg/s",
            failed.final_rate_deg_s
        );
        assert_eq!(
            healthy.final_rate_deg_s.to_bits(),
            failed.final_rate_deg_s.to_bits(),
            "{law:?}"
        );
        assert_eq!(
            healthy.detumble_time_s.to_bits(),
            failed.detumble_time_s.to_bits()
        );
        assert!(
            tr.rows
                .iter()
                .all(|r| v3(r, "w_meas_x_rad_s") == Vector3::zeros())
        );
    }
    let mut s = Scenario::default();
    s.sensors.gyro.failed = true;
    let (o, tr) = run(&s);
    assert!(!o.passed);
    assert!(o.final_rate_deg_s > 9.0, "{}", o.final_rate_deg_s);
    assert!(tr.rows.iter().all(|r| v3(r, "m_x_Am2") == Vector3::zeros()));
}

/// gain_scale multiplies the gain in effect, the rule's or gain_Nms, exactly.
#[test]
fn gain_scale_multiplies_the_gain() {
    let mut s = Scenario::default();
    let rule = Simulator::new(&s).unwrap().fsw.detumble_gain;
    s.control.detumble.gain_scale = 2.0;
    assert_eq!(Simulator::new(&s).unwrap().fsw.detumble_gain, 2.0 * rule);
    s.control.detumble.gain_nms = Some(3e-4);
    s.control.detumble.gain_scale = 0.5;
    assert_eq!(Simulator::new(&s).unwrap().fsw.detumble_gain, 1.5e-4);
}

/// With the coils always on the magnetometer reads b + C m, m the dipole applied since
/// the last cycle; with noise and bias off the recorded b_meas - b is that exactly (to the
/// rounding of adding a 1e-7 T term to a 3e-5 T field: 1e-20 T). Duty cycled, it reads in
/// the off window: the coupling has no effect at all (bit for bit the run without it),
/// and the applied dipole is the duty times the command.
#[test]
fn coil_coupling_and_duty_cycle() {
    let c = [[2e-7, 0.0, 1e-8], [0.0, 3e-7, 0.0], [-1e-8, 0.0, 1e-7]];
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.simulation.duration_s = Some(120.0);
    s.simulation.sample_s = 0.1;
    s.sensors.magnetometer.coil_coupling = c;
    let (_, tr) = run(&s);
    let cm = nalgebra::Matrix3::from_fn(|i, j| c[i][j]);
    let mut seen = 0;
    for pair in tr.rows.windows(2) {
        let m_prev = v3(&pair[0], "m_x_Am2");
        let row = &pair[1];
        let read = v3(row, "b_meas_x_T") - v3(row, "b_x_T");
        assert!((read - cm * m_prev).norm() < 1e-20, "t {}: {read}", row[0]);
        seen += usize::from(m_prev != Vector3::zeros());
    }
    assert!(seen > 800, "the coils were on in {seen} samples");

    s.actuators.magnetorquer.duty_cycle = 0.9;
    let (with_c, tr_c) = run(&s);
    s.sensors.magnetometer.coil_coupling = [[0.0; 3]; 3];
    let (without_c, tr_0) = run(&s);
    assert_eq!(format!("{with_c:?}"), format!("{without_c:?}"));
    // Bit for bit (the columns of an unused filter are NaN, which == would refuse).
    let bits = |tr: &Trajectory| -> Vec<Vec<u64>> {
        tr.rows
            .iter()
            .map(|r| r.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&tr_c), bits(&tr_0));
    // Applied dipole = 0.9 x the (clamped) command: the first command at 30 s is the
    // per-axis clamp (0.31, ., -0.34) of the reference run.
    let first = tr_0
        .rows
        .iter()
        .find(|r| v3(r.as_slice(), "m_x_Am2") != Vector3::zeros())
        .unwrap();
    let m = v3(first, "m_x_Am2");
    assert!(
        (m.x.abs() - 0.9 * 0.31).abs() < 1e-15 && (m.z.abs() - 0.9 * 0.34).abs() < 1e-15,
        "{m}"
    );
}

/// The gyro's range clamps each measured component: from 10 deg/s about (1, 1, 1)
/// (5.77 deg/s per axis) with a 5 deg/s range and noise off, every component reads +-5
/// deg/s exactly until the rate has fallen below it.
#[test]
fn gyro_range_clamps_each_axis() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.sensors.gyro.range_deg_s = Some(5.0);
    s.simulation.duration_s = Some(60.0);
    let (_, tr) = run(&s);
    let r = 5f64.to_radians();
    for row in &tr.rows {
        let (w, m) = (v3(row, "w_x_rad_s"), v3(row, "w_meas_x_rad_s"));
        for i in 0..3 {
            assert_eq!(m[i], w[i].clamp(-r, r), "t {} axis {i}", row[0]);
        }
    }
    assert!(tr.rows.iter().any(|row| v3(row, "w_meas_x_rad_s").x == r));
}
