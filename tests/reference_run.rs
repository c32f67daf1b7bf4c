//! The default scenario against an independent implementation of the same contract
//! (`tests/data/reference_detumble_10deg_111.csv` and `reference_environment.csv`, see
//! `tests/data/README.md`). Two faithful implementations agree on |w| to ~1e-9 deg/s;
//! the contract's tolerance is 0.01 deg/s at every sample and 1e-3 relative for the
//! torques at t = 0. Known legitimate modelling differences are 0.005 deg/s or more, so
//! a gap above 1e-3 deg/s here means a modelling difference.

mod common;
use adcs_mc::sim::record::{column_index, Trajectory};
use adcs_mc::sim::scenario::Scenario;
use adcs_mc::sim::simulator::Simulator;
use common::{col, read_csv};

fn reference_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.sensors.noise = false;
    s.simulation.sample_s = 10.0;
    s
}

#[test]
fn detumble_matches_the_independent_reference() {
    let sim = Simulator::new(&reference_scenario()).unwrap();
    let mut tr = Trajectory::with_capacity(sim.sample_count());
    let out = sim.run(Some(&mut tr));
    let (head, rows) = read_csv("reference_detumble_10deg_111.csv");
    let (it, iw) = (col(&head, "t_s"), col(&head, "w_x"));
    let t_col = column_index("t_s").unwrap();
    let w_col = column_index("w_x_rad_s").unwrap();
    let mut worst: f64 = 0.0;
    for (k, r) in rows.iter().enumerate() {
        let mine = &tr.rows[k];
        assert!((mine[t_col] - r[it]).abs() < 1e-9, "row {k}: t {} vs {}", mine[t_col], r[it]);
        let w_ref = (r[iw].powi(2) + r[iw + 1].powi(2) + r[iw + 2].powi(2)).sqrt().to_degrees();
        let w_me = (mine[w_col].powi(2) + mine[w_col + 1].powi(2) + mine[w_col + 2].powi(2)).sqrt().to_degrees();
        worst = worst.max((w_ref - w_me).abs());
    }
    eprintln!("worst |w| difference {worst:.3e} deg/s; final {:.6} deg/s", out.final_rate_deg_s);
    assert!(worst < 0.01, "worst |w| difference {worst} deg/s");
    // Regression guard, far inside the contract: we measured 2.2e-9 deg/s, the level of
    // agreement of two faithful implementations; 1e-6 leaves room for round-off from
    // reordered arithmetic while any modelling change (>= 5e-3 deg/s) fails.
    assert!(worst < 1e-6, "worst |w| difference {worst} deg/s: a modelling change?");
    // Final |w| of the reference: 0.100533 deg/s at 5801.3 s.
    assert!((out.duration_s - 5801.3).abs() < 1e-9);
    assert!((out.final_rate_deg_s - 0.100533).abs() < 1e-3, "{}", out.final_rate_deg_s);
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
        let rel = if vr.norm() == 0.0 { vm.norm() } else { (vm - vr).norm() / vr.norm() };
        eprintln!("{theirs}: relative difference {rel:.3e}");
        assert!(rel < 1e-3, "{theirs}: {vm} vs {vr}");
    }
    // The commanded dipole at t = 30 s (first control step).
    let r30 = &rows[3];
    let a = col(&head, "m_x");
    let b = column_index("m_x_Am2").unwrap();
    for i in 0..3 {
        assert!((tr.rows[3][b + i] - r30[a + i]).abs() < 1e-3 * 0.34, "m at 30 s");
    }
}
