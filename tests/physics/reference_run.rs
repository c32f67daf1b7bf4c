//! The default scenario against an independent implementation of the same contract
//! (`tests/data/reference_detumble_10deg_111.csv` and `reference_environment.csv`, see
//! `tests/data/README.md`). Two faithful implementations agree on |w| to ~1e-9 deg/s;
//! the contract's tolerance is 0.01 deg/s at every sample and 1e-3 relative for the
//! torques at t = 0. Known legitimate modelling differences are 0.005 deg/s or more, so
//! a gap above 1e-3 deg/s here means a modelling difference.

use crate::common;
use adcs_mc::scenario::Scenario;
use adcs_mc::sim::record::{Trajectory, column_index};
use adcs_mc::sim::simulator::Simulator;
use common::{col, read_csv};

fn reference_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.simulation.sample_s = 10.0;
    s
}

/// Both environment paths against the reference: the exact per-step evaluation and the
/// default interpolated one.
#[test]
fn detumble_matches_the_independent_reference() {
    let mut exact = reference_scenario();
    exact.environment.interpolation_step_s = None;
    check_against_reference(&exact);
    check_against_reference(&reference_scenario());
}

/// Issue 5's bound for any shortcut: the final |w| of the reference cases within 1e-5
/// rad/s of the exact evaluation. Measured for the 5 s default: 1.7e-11 rad/s on the
/// reference run; the whole history within 1e-6 deg/s. The other reference cases (20 and
/// 30 deg/s about other axes, Sun tracking) are checked with the same bound.
#[test]
fn interpolated_environment_matches_the_exact_path() {
    type Edit = Box<dyn Fn(&mut Scenario)>;
    let cases: Vec<Edit> = vec![
        Box::new(|_s| {}),
        Box::new(|s| {
            s.initial.rate_deg_s = 20.0;
            s.initial.axis = [0.0, 1.0, 0.3];
        }),
        Box::new(|s| {
            s.initial.rate_deg_s = 30.0;
            s.initial.axis = [1.0, -0.2, 0.1];
            s.sensors.noise = true;
            s.simulation.seed = 5;
        }),
        Box::new(|s| {
            s.mission.mode = adcs_mc::scenario::MissionMode::Track;
            s.initial.rate_deg_s = 1.0;
        }),
    ];
    for (i, case) in cases.iter().enumerate() {
        let mut fast = reference_scenario();
        case(&mut fast);
        let mut exact = fast.clone();
        exact.environment.interpolation_step_s = None;
        let (a, b) = (history(&fast), history(&exact));
        let fin = |t: &Trajectory| {
            let r = t.rows.last().unwrap();
            let j = column_index("w_x_rad_s").unwrap();
            nalgebra::Vector3::new(r[j], r[j + 1], r[j + 2]).norm()
        };
        let d_final = (fin(&a) - fin(&b)).abs();
        let d_hist = max_rate_gap(&a, &b);
        eprintln!("case {i}: final |w| gap {d_final:.2e} rad/s, history gap {d_hist:.2e} deg/s");
        assert!(d_final < 1e-5, "case {i}: {d_final}");
    }
}

fn check_against_reference(s: &Scenario) {
    let sim = Simulator::new(s).unwrap();
    let mut tr = Trajectory::with_capacity(sim.sample_count());
    let out = sim.run(Some(&mut tr));
    let (head, rows) = read_csv("reference_detumble_10deg_111.csv");
    let (it, iw) = (col(&head, "t_s"), col(&head, "w_x"));
    let t_col = column_index("t_s").unwrap();
    let w_col = column_index("w_x_rad_s").unwrap();
    let mut worst: f64 = 0.0;
    for (k, r) in rows.iter().enumerate() {
        let mine = &tr.rows[k];
        assert!(
            (mine[t_col] - r[it]).abs() < 1e-9,
            "row {k}: t {} vs {}",
            mine[t_col],
            r[it]
        );
        let w_ref = (r[iw].powi(2) + r[iw + 1].powi(2) + r[iw + 2].powi(2))
            .sqrt()
            .to_degrees();
        let w_me = (mine[w_col].powi(2) + mine[w_col + 1].powi(2) + mine[w_col + 2].powi(2))
            .sqrt()
            .to_degrees();
        worst = worst.max((w_ref - w_me).abs());
    }
    eprintln!(
        "worst |w| difference {worst:.3e} deg/s; final {:.6} deg/s",
        out.final_rate_deg_s
    );
    assert!(worst < 0.01, "worst |w| difference {worst} deg/s");
    // Regression guard, far inside the contract: we measured 2.2e-9 deg/s, the level of
    // agreement of two faithful implementations; 1e-6 leaves room for round-off from
    // reordered arithmetic while any modelling change (>= 5e-3 deg/s) fails.
    assert!(
        worst < 1e-6,
        "worst |w| difference {worst} deg/s: a modelling change?"
    );
    // Final |w| of the reference: 0.100533 deg/s at 5801.3 s.
    assert!((out.duration_s - 5801.3).abs() < 1e-9);
    assert!(
        (out.final_rate_deg_s - 0.100533).abs() < 1e-3,
        "{}",
        out.final_rate_deg_s
    );
    assert!(out.passed);

    // Torques and field at t = 0, 1e-3 relative per vector.
    let r0 = &rows[0];
    for (theirs, mine) in [
        ("b_x", "b_x_T"),
        ("tau_gg_x", "tau_gg_x_Nm"),
        ("tau_drag_x", "tau_drag_x_Nm"),
        ("tau_srp_x", "tau_srp_x_Nm"),
        ("tau_res_x", "tau_res_x_Nm"),
    ] {
        let a = col(&head, theirs);
        let b = column_index(mine).unwrap();
        let vr = nalgebra::Vector3::new(r0[a], r0[a + 1], r0[a + 2]);
        let vm = nalgebra::Vector3::new(tr.rows[0][b], tr.rows[0][b + 1], tr.rows[0][b + 2]);
        let rel = if vr.norm() == 0.0 {
            vm.norm()
        } else {
            (vm - vr).norm() / vr.norm()
        };
        eprintln!("{theirs}: relative difference {rel:.3e}");
        assert!(rel < 1e-3, "{theirs}: {vm} vs {vr}");
    }
    // The commanded dipole at t = 30 s (first control step).
    let r30 = &rows[3];
    let a = col(&head, "m_x");
    let b = column_index("m_x_Am2").unwrap();
    for i in 0..3 {
        assert!(
            (tr.rows[3][b + i] - r30[a + i]).abs() < 1e-3 * 0.34,
            "m at 30 s"
        );
    }
}

/// Largest difference of the rate vectors w (deg/s) over the samples of two runs: how
/// far one history moves from the other.
fn max_rate_gap(a: &Trajectory, b: &Trajectory) -> f64 {
    let j = column_index("w_x_rad_s").unwrap();
    let w = |r: &[f64]| nalgebra::Vector3::new(r[j], r[j + 1], r[j + 2]);
    a.rows
        .iter()
        .zip(&b.rows)
        .map(|(x, y)| (w(x) - w(y)).norm().to_degrees())
        .fold(0.0, f64::max)
}

fn history(s: &Scenario) -> Trajectory {
    let sim = Simulator::new(s).unwrap();
    let mut tr = Trajectory::with_capacity(sim.sample_count());
    sim.run(Some(&mut tr));
    tr
}

/// The reference set quotes the sizes of legitimate modelling choices: a spherical
/// instead of a geodetic height moves the histories by about 0.005 deg/s. Our model must
/// respond to the same change by the same amount (within a factor of two: "about" in the
/// source; measured 0.0042 deg/s), which checks the drag path independently of the
/// reference run. The notes also put "starting control one step late" at about 0.04 deg/s
/// without defining it exactly; a first dipole at 30.1 s instead of 30.0 s moves our
/// history by 0.0104 deg/s, so we only require a visible effect no larger than that quote.
#[test]
fn sensitivities_match_the_reference_notes() {
    let base = history(&reference_scenario());
    let mut s = reference_scenario();
    s.environment.height = adcs_mc::scenario::HeightModel::Spherical;
    let gap = max_rate_gap(&base, &history(&s));
    eprintln!("spherical height: {gap:.4} deg/s");
    assert!(
        (0.0025..0.01).contains(&gap),
        "spherical height moved w by {gap}"
    );
    let mut s = reference_scenario();
    s.control.detumble.wait_s = 30.1;
    let gap = max_rate_gap(&base, &history(&s));
    eprintln!("control one step late: {gap:.4} deg/s");
    assert!(
        (0.005..0.04).contains(&gap),
        "one step late moved w by {gap}"
    );
}

/// The optional environment models run the reference mission and change it by amounts
/// that fit what they approximate: the seed's circular Sun agrees with the almanac to
/// about a degree, which moves only the (small) SRP torque (measured 3.6e-5 deg/s); the
/// tilted dipole drops the n >= 2 field (~10-20 % at 600 km) and so changes the tumbling
/// history completely (measured 5.7 deg/s at some sample) while still detumbling; IGRF-13
/// and IGRF-14 differ by tens of nT in 2024 and detumble alike.
#[test]
fn optional_environment_models_run() {
    use adcs_mc::env::sun::SunModel;
    use adcs_mc::scenario::FieldModelKind;
    let base = history(&reference_scenario());
    let mut s = reference_scenario();
    s.environment.sun = SunModel::Circular;
    let gap_sun = max_rate_gap(&base, &history(&s));
    let mut s = reference_scenario();
    s.environment.magnetic_field = FieldModelKind::Dipole;
    let gap_dipole = max_rate_gap(&base, &history(&s));
    eprintln!("circular sun {gap_sun:.2e}, dipole {gap_dipole:.2e} deg/s");
    assert!(gap_sun > 0.0 && gap_sun < 1e-3, "{gap_sun}");
    assert!(gap_dipole > 0.1, "{gap_dipole}");
    let mut s = reference_scenario();
    s.epoch_utc = "2024-03-20T09:01:00Z".into();
    let t14 = history(&s);
    s.environment.magnetic_field = FieldModelKind::Igrf13;
    let t13 = history(&s);
    let gap = max_rate_gap(&t14, &t13);
    eprintln!("igrf13 vs igrf14 in 2024: {gap:.2e} deg/s");
    assert!(gap > 0.0, "{gap}");
    let fin = |t: &Trajectory| t.rows.last().unwrap()[column_index("rate_deg_s").unwrap()];
    assert!(fin(&t13) < 0.5 && fin(&t14) < 0.5);
}
