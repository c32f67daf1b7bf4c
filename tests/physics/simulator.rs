//! The assembled simulator: invariants with every torque off, switches, modes and
//! determinism. Each tolerance is argued where it is asserted.

use adcs_mc::frames::attitude_matrix;
use adcs_mc::scenario::{MissionMode, Scenario};
use adcs_mc::sim::record::{Status, Trajectory, column_index};
use adcs_mc::sim::simulator::Simulator;
use nalgebra::{Matrix3, Vector3, Vector4};

use crate::common;

use common::run_with_history as run;

use common::row_v3 as v3;

/// With every disturbance off and the controller's gain at zero the full loop is a
/// torque-free rigid body: inertial angular momentum and kinetic energy hold to 1e-9
/// relative over one orbit at 0.1 s from 10 deg/s (the RK4 bound of the contract).
#[test]
fn torque_free_loop_conserves_momentum_and_energy() {
    let mut s = Scenario::default();
    s.disturbances.gravity_gradient = false;
    s.disturbances.drag = false;
    s.disturbances.solar_radiation = false;
    s.disturbances.residual_dipole = false;
    s.control.detumble.gain_nms = Some(0.0);
    s.sensors.noise = false;
    s.simulation.sample_s = 100.0;
    let (o, tr) = run(&s);
    assert_eq!(o.status, Status::Ok);
    let inertia = Matrix3::from_diagonal(&Vector3::new(0.0975, 0.0750, 0.0375));
    let qi = column_index("q1").unwrap();
    let h_n = |row: &[f64]| {
        let q = Vector4::new(row[qi], row[qi + 1], row[qi + 2], row[qi + 3]);
        attitude_matrix(&q).transpose() * (inertia * v3(row, "w_x_rad_s"))
    };
    let e = |row: &[f64]| {
        let w = v3(row, "w_x_rad_s");
        0.5 * w.dot(&(inertia * w))
    };
    let (first, last) = (&tr.rows[0], tr.rows.last().unwrap());
    let dh = (h_n(last) - h_n(first)).norm() / h_n(first).norm();
    let de = (e(last) - e(first)).abs() / e(first);
    assert!(dh < 1e-9 && de < 1e-9, "dH {dh:e}, dE {de:e}");
    // No control torque was applied either.
    assert!(tr.rows.iter().all(|r| v3(r, "tau_mtq_x_Nm").norm() == 0.0));
}

/// Each disturbance switch removes exactly its own torque from the record, and the
/// other torques are unchanged at t = 0.
#[test]
fn disturbance_switches_are_independent() {
    let mut base = Scenario::default();
    base.sensors.noise = false;
    base.simulation.duration_s = Some(1.0);
    let (_, all) = run(&base);
    let names = [
        "tau_gg_x_Nm",
        "tau_drag_x_Nm",
        "tau_srp_x_Nm",
        "tau_res_x_Nm",
    ];
    for k in 0..names.len() {
        let mut s = base.clone();
        match k {
            0 => s.disturbances.gravity_gradient = false,
            1 => s.disturbances.drag = false,
            2 => s.disturbances.solar_radiation = false,
            _ => s.disturbances.residual_dipole = false,
        }
        let (_, tr) = run(&s);
        // Row 0 is t = 0, the same state in both runs, so the torques left on are
        // identical to the bit and the one switched off is exactly zero.
        for (j, other) in names.iter().enumerate() {
            let a = v3(&tr.rows[0], other);
            if j == k {
                assert_eq!(a.norm(), 0.0, "{other} should be off");
                assert!(
                    v3(&tr.rows[1], other).norm() == 0.0,
                    "{other} should stay off"
                );
            } else {
                assert_eq!(a, v3(&all.rows[0], other), "{other}");
            }
        }
    }
}

/// Determinism: the same scenario and seed give the same outcome to the bit; another
/// seed gives other noise.
#[test]
fn runs_are_deterministic_per_seed() {
    let mut s = Scenario::default();
    s.simulation.duration_s = Some(600.0);
    let (a, _) = run(&s);
    let (b, _) = run(&s);
    // Debug formatting compares every field to the bit (NaN fields included).
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    s.simulation.seed = 7;
    let (c, _) = run(&s);
    assert_ne!(a.final_rate_deg_s, c.final_rate_deg_s);
}

/// Nominal detumbling from 10 deg/s about (1,1,1) with noise off succeeds inside one
/// orbit with final |w| 0.1005 deg/s (contract), dipole saturated at first.
#[test]
fn nominal_detumbling_succeeds() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    let (o, _) = run(&s);
    assert!(o.passed);
    assert!(
        (o.final_rate_deg_s - 0.1005).abs() < 1e-4,
        "{}",
        o.final_rate_deg_s
    );
    assert!(
        o.detumble_time_s > 30.0 && o.detumble_time_s < 5801.3,
        "{}",
        o.detumble_time_s
    );
    assert!(o.mtq_saturated_s > 0.0);
    // The per-axis clamp allows |m| up to |(0.31, 0.31, 0.34)| = 0.555 A m^2.
    assert!(o.peak_dipole_Am2 <= (0.31f64.powi(2) * 2.0 + 0.34f64.powi(2)).sqrt() + 1e-12);
}

/// Sun tracking from 1 deg/s at the identity attitude, noise off: converges and holds
/// the Sun through the eclipse. With perfect sensors the only errors are the gyro
/// propagation's first-order hold and the 0.1 s command hold: steady pointing error below
/// 0.01 deg, determination error below 1e-4 deg while the Sun is seen.
#[test]
fn sun_tracking_converges_through_eclipse() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.sample_s = 10.0;
    let (o, tr) = run(&s);
    assert_eq!(o.status, Status::Ok);
    assert!(o.passed);
    assert_eq!(o.tracking_start_s, 0.0);
    assert!(o.pointing_err_max_deg < 0.01, "{}", o.pointing_err_max_deg);
    assert!(o.wheel_momentum_saturated_s == 0.0);
    assert!(
        tr.eclipse.iter().filter(|e| **e).count() > 100,
        "the orbit has an eclipse"
    );
    assert!(tr.mode.iter().all(|m| *m == "track"));
}

/// With the contract's sensor noise, tracking still converges in sunlight; the steady
/// error is dominated by the unestimated gyro bias walk during the ~35 min eclipse, so
/// we only bound the mean (10 deg) and check the determination error recovers to the
/// TRIAD level (< 1 deg) in sunlight after the eclipse (4300-5000 s, away from the
/// subsolar point near 5801 s where the Sun and nadir are collinear and the fixes pause).
#[test]
fn sun_tracking_with_noise_recovers_after_eclipse() {
    let mut s = Scenario::default();
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.sample_s = 10.0;
    s.simulation.seed = 1;
    let (o, tr) = run(&s);
    assert!(
        o.pointing_err_mean_deg < 10.0,
        "{}",
        o.pointing_err_mean_deg
    );
    let det = tr.column("det_err_deg").unwrap();
    let t = tr.column("t_s").unwrap();
    let window_max = det
        .iter()
        .zip(&t)
        .filter(|(_, t)| (4300.0..5000.0).contains(*t))
        .map(|(d, _)| *d)
        .fold(0.0, f64::max);
    assert!(window_max < 1.0, "{window_max}");
}

/// Mission mode: detumbles with magnetorquers, hands over by itself once the measured
/// rate stays below 0.5 deg/s for 60 s, then tracks the Sun with the wheels.
#[test]
fn mission_hands_over_from_detumbling_to_tracking() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.mission.mode = MissionMode::Mission;
    s.simulation.duration_orbits = 2.0;
    s.simulation.sample_s = 10.0;
    let (o, tr) = run(&s);
    assert!(o.passed);
    let t0 = o.tracking_start_s;
    assert!(t0 > 60.0 && t0 < 5801.3, "hand-over at {t0}");
    let t = tr.column("t_s").unwrap();
    let first_track = tr.mode.iter().position(|m| *m == "track").unwrap();
    assert!(t[first_track] >= t0 && t[first_track] - t0 <= 10.0);
    assert!(tr.mode[..first_track].iter().all(|m| *m == "detumble"));
    // Magnetorquers off and wheels working after the hand-over.
    let row = tr.rows.last().unwrap();
    assert_eq!(v3(row, "m_x_Am2").norm(), 0.0);
    assert!(o.wheel_peak_momentum_Nms > 0.0);
    assert!(o.pointing_err_max_deg < 0.5, "{}", o.pointing_err_max_deg);
}

/// A run beyond the rate bound stops as diverged with the time and reason rather than
/// running on; at 500 deg/s (w dt = 0.87 rad per step) RK4 itself breaks down and the
/// quaternion-norm check fires first.
#[test]
fn divergence_is_detected_and_reported() {
    let mut s = Scenario::default();
    s.initial.rate_deg_s = 120.0;
    s.simulation.max_rate_deg_s = 100.0;
    let (o, _) = run(&s);
    assert_eq!(o.status, Status::Diverged);
    assert!(!o.passed);
    assert!(o.final_rate_deg_s.is_finite());
    // |w| itself is not an invariant of an asymmetric body (only H and E are): 120.9 after one step.
    assert!(
        o.reason.starts_with("rate 12")
            && o.reason
                .ends_with("deg/s above simulation.max_rate_deg_s = 100 at t = 0.1 s")
            || o.reason
                .contains("above simulation.max_rate_deg_s = 100 at t = 0.1 s"),
        "{}",
        o.reason
    );
    s.initial.rate_deg_s = 500.0;
    s.simulation.max_rate_deg_s = 1000.0;
    let (o, _) = run(&s);
    assert_eq!(o.status, Status::Diverged);
    assert!(
        o.reason.starts_with("quaternion norm drifted"),
        "{}",
        o.reason
    );
    assert!((o.duration_s - 0.1).abs() < 1e-12);
}

/// Every determination method and the skewed fourth wheel run the tracking loop.
#[test]
fn options_run() {
    for method in ["q_method", "quest", "svd"] {
        let mut s = Scenario::default();
        for set in [
            format!("fsw.determination={method}"),
            "fsw.use_magnetometer=true".to_string(),
            "mission.mode=track".to_string(),
            "initial.rate_deg_s=1".to_string(),
            "sensors.noise=false".to_string(),
            "simulation.duration_s=1200".to_string(),
            "actuators.wheels.skewed_fourth=true".to_string(),
            "criteria.tracking_settle_s=600".to_string(),
        ] {
            adcs_mc::scenario::setters::apply_override(&mut s, &set).unwrap();
        }
        let (o, tr) = run(&s);
        assert!(
            o.pointing_err_max_deg < 0.01,
            "{method}: {}",
            o.pointing_err_max_deg
        );
        // The fourth wheel shares the load (minimum-norm distribution).
        let h4 = tr.column("h_rw4_Nms").unwrap();
        assert!(h4.iter().any(|h| h.abs() > 1e-6), "{method}");
    }
}

/// Multi-rate schedule: the contract's rates map to periods of 1 (gyro, magnetometer,
/// flight software at 10 Hz), 2 (Sun sensor, 5 Hz) and 5 (horizon, 2 Hz) steps of 0.1 s;
/// a gyro slowed to 1 Hz holds its sample for ten steps (zero-order hold) and the
/// controller acts on the held value.
#[test]
fn sensors_run_at_their_own_rates_with_zero_order_hold() {
    let s = Scenario::default();
    let sim = Simulator::new(&s).unwrap();
    let p = sim.schedule;
    assert_eq!(
        (
            p.gyro,
            p.magnetometer,
            p.fsw,
            p.sun_sensor,
            p.horizon,
            p.sample
        ),
        (1, 1, 1, 2, 5, 10)
    );
    let mut s = Scenario::default();
    s.sensors.gyro.rate_hz = 1.0;
    s.simulation.sample_s = 0.1;
    s.simulation.duration_s = Some(60.0);
    let (_, tr) = run(&s);
    let wm = tr.column("w_meas_x_rad_s").unwrap();
    let t = tr.column("t_s").unwrap();
    for k in 1..wm.len() - 1 {
        let sampled = ((t[k] * 10.0).round() as u64).is_multiple_of(10);
        if !sampled {
            assert_eq!(
                wm[k],
                wm[k - 1],
                "gyro changed between samples at t = {}",
                t[k]
            );
        }
    }
    // And it does change at its samples (noise on).
    assert_ne!(wm[10], wm[9]);
    // Sample periods that are not whole steps are refused up front.
    let mut s = Scenario::default();
    s.sensors.horizon_sensor.rate_hz = 3.0;
    let e = Simulator::new(&s).unwrap_err().to_string();
    assert!(e.starts_with("sensors.horizon_sensor.rate_hz = 3"), "{e}");
}

/// Held vectors are carried with the gyro: while tumbling at up to 10 deg/s the nadir
/// sample ages up to 0.4 s between horizon samples (4 deg of rotation); carried with the
/// (noise-free) gyro at the trapezoidal mean rate, the TRIAD fixes stay exact to second
/// order in the cycle time, so the determination error is far below those 4 deg. Measured
/// RMS 1.2e-4 deg at 10 Hz and 2.9e-3 deg with the flight software at 5 Hz (a hold of the
/// rate instead of the mean gave 0.06 deg); bounds 1e-3 and 2e-2 deg.
#[test]
fn held_vectors_are_carried_with_the_gyro() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.simulation.duration_s = Some(600.0);
    let (o, _) = run(&s);
    eprintln!(
        "determination error RMS while tumbling: {:.2e} deg",
        o.det_err_run_rms_deg
    );
    assert!(o.det_err_run_rms_deg < 1e-3, "{}", o.det_err_run_rms_deg);
    // The same with the flight software at 5 Hz (samples and cycles no longer aligned).
    s.fsw.rate_hz = 5.0;
    s.sensors.sun_sensor.rate_hz = 10.0;
    let (o, _) = run(&s);
    eprintln!(
        "... with the flight software at 5 Hz: {:.2e} deg",
        o.det_err_run_rms_deg
    );
    assert!(o.det_err_run_rms_deg < 2e-2, "{}", o.det_err_run_rms_deg);
}

/// Sun acquisition: starting with the Sun behind the spacecraft (180 deg about z, far
/// outside the 60 deg Sun-sensor cone), the magnetometer-nadir coarse fix lets the
/// tracking law turn +x to the Sun; without it the spacecraft only damps its rate and
/// never sees the Sun. Noise off: steady pointing below 0.01 deg as in the nominal case.
#[test]
fn sun_acquisition_from_outside_the_field_of_view() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.initial.q_bn = [0.0, 0.0, 1.0, 0.0];
    let (o, _) = run(&s);
    assert!(o.pointing_err_max_deg < 0.01, "{}", o.pointing_err_max_deg);
    s.fsw.acquisition = adcs_mc::scenario::Acquisition::None;
    let (o, _) = run(&s);
    assert!(
        o.pointing_err_mean_deg > 60.0,
        "{}",
        o.pointing_err_mean_deg
    );
}

/// With the contract's gyro noise the unestimated bias walks the propagated estimate off
/// through the 35 min eclipse; magnetometer-nadir fixes while the Sun is out of view bound
/// that drift. Same seed, same noise: the steady pointing error's maximum must drop by more
/// than half (measured 8.6 deg -> 1.7 deg for seed 1).
#[test]
fn magnetometer_fixes_without_sun_bound_the_eclipse_drift() {
    let mut s = Scenario::default();
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.seed = 1;
    let (gyro_only, _) = run(&s);
    s.fsw.without_sun = adcs_mc::scenario::WithoutSun::MagnetometerNadir;
    let (with_mag, _) = run(&s);
    eprintln!(
        "pointing max {:.2} -> {:.2} deg",
        gyro_only.pointing_err_max_deg, with_mag.pointing_err_max_deg
    );
    assert!(with_mag.pointing_err_max_deg < 0.5 * gyro_only.pointing_err_max_deg);
}

/// Re-acquisition: a 1e-3 rad/s gyro bias (no noise otherwise) turns the propagated
/// estimate by ~120 deg during the eclipse, so the tracking law points the Sun sensor
/// away and no Sun fix comes back by itself. When the onboard ephemeris says the Sun is
/// up but no Sun fix has come for fsw.reacquire_after_s (60 s), the flight software takes
/// magnetometer-nadir fixes again and recovers: pointing below 1 deg over the last 20
/// minutes (in sunlight, away from the subsolar point). With re-acquisition pushed out of
/// the run, the pointing error there stays above 30 deg.
#[test]
fn lost_sun_is_reacquired_after_the_eclipse() {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.sensors.gyro.initial_bias_rad_s = [0.0, 0.0, 1e-3];
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.sample_s = 10.0;
    let tail = |tr: &Trajectory| {
        let p = tr.column("pointing_err_deg").unwrap();
        let t = tr.column("t_s").unwrap();
        p.iter()
            .zip(&t)
            .filter(|(_, t)| (4300.0..5500.0).contains(*t))
            .map(|(p, _)| *p)
            .fold(0.0, f64::max)
    };
    let (_, tr) = run(&s);
    let recovered = tail(&tr);
    s.fsw.reacquire_after_s = 1e9;
    let (_, tr) = run(&s);
    let lost = tail(&tr);
    eprintln!(
        "pointing after the eclipse: {recovered:.3} deg with re-acquisition, {lost:.1} deg without"
    );
    assert!(recovered < 1.0, "{recovered}");
    assert!(lost > 30.0, "{lost}");
}

/// A watch that never fires leaves a run bit for bit as it was, alone and in a batch;
/// a set cancel flag stops every run at its first look (t = 0, status error, a reason
/// that says so), and a passed wall-clock limit likewise, naming the limit.
#[test]
fn a_watch_stops_runs_only_when_it_fires() {
    use adcs_mc::sim::simulator::{run_batch, run_batch_watched};
    use adcs_mc::sim::watch::Watch;
    use adcs_mc::simd::Isa;
    use std::sync::atomic::AtomicUsize;
    let mut s = Scenario::default();
    s.simulation.duration_s = Some(300.0);
    let sims: Vec<Simulator> = [5.0, 10.0, 15.0, 20.0, 25.0]
        .iter()
        .map(|r| {
            let mut s = s.clone();
            s.initial.rate_deg_s = *r;
            Simulator::new(&s).unwrap()
        })
        .collect();
    let refs: Vec<&Simulator> = sims.iter().collect();
    let plain = run_batch(&refs);
    let idle = AtomicUsize::new(0);
    let far = Watch::new(Some(&idle), Some(86_400.0));
    let watched = run_batch_watched(Isa::detect(), &refs, &far);
    for (a, b) in plain.iter().zip(&watched) {
        assert_eq!(a.status, Status::Ok);
        assert_eq!(
            format!("{a:?}"),
            format!("{b:?}"),
            "a quiet watch changed a run"
        );
    }
    let set = AtomicUsize::new(2);
    for o in run_batch_watched(Isa::detect(), &refs, &Watch::new(Some(&set), None)) {
        assert_eq!(o.status, Status::Error);
        assert!(o.reason.starts_with("cancelled (signal 2)"), "{}", o.reason);
        assert_eq!(o.duration_s, 0.0);
    }
    let passed = Watch::new(None, Some(1e-9));
    std::thread::sleep(std::time::Duration::from_millis(1));
    for o in run_batch_watched(Isa::detect(), &refs, &passed) {
        assert_eq!(o.status, Status::Error);
        assert!(
            o.reason.starts_with("timed out: more than 0.000000001 s"),
            "{}",
            o.reason
        );
    }
}
