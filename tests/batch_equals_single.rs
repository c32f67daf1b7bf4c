//! Runs stepped side by side in SIMD lanes (`run_batch`) against the same runs stepped
//! alone (`Simulator::run`).
//!
//! Tolerance: none. The batch shares only the integration step, which does the same IEEE
//! operations lane by lane as the single step (`dynamics::step`), so every outcome must be
//! identical bit for bit, whatever runs share its batch, in whatever order, on every
//! instruction set the CPU has. This is what keeps a campaign's results independent of
//! how its runs were grouped onto threads.

use adcs_mc::dynamics::step::{Isa, LANES};
use adcs_mc::sim::scenario::{MissionMode, Scenario};
use adcs_mc::sim::simulator::{run_batch, run_batch_with, Simulator};

/// Scenarios that differ in everything a lane can differ in: rates, axes, attitudes,
/// seeds, noise, mission mode (idle and spinning wheels in one batch), torques on and
/// off, environment path, length, step, and a run that diverges at once.
fn scenarios() -> Vec<Scenario> {
    let mut v = Vec::new();
    let mut add = |f: &dyn Fn(&mut Scenario)| {
        let mut s = Scenario::default();
        s.simulation.duration_orbits = 0.25;
        f(&mut s);
        v.push(s);
    };
    add(&|_| {});
    add(&|s| {
        s.initial.rate_deg_s = 30.0;
        s.initial.axis = [0.2, -1.0, 0.4];
        s.initial.q_bn = [0.3, -0.1, 0.5, 0.8];
        s.simulation.seed = 99;
    });
    add(&|s| {
        s.initial.rate_deg_s = 5.0;
        s.sensors.noise = false;
        s.simulation.duration_orbits = 1.0;
    });
    add(&|s| {
        s.mission.mode = MissionMode::Track;
        s.initial.rate_deg_s = 0.5;
    });
    add(&|s| {
        s.mission.mode = MissionMode::Mission;
        s.initial.rate_deg_s = 2.0;
        s.simulation.duration_orbits = 0.5;
    });
    add(&|s| {
        s.disturbances.gravity_gradient = false;
        s.disturbances.drag = false;
        s.initial.rate_deg_s = 20.0;
    });
    add(&|s| {
        s.disturbances.solar_radiation = false;
        s.disturbances.residual_dipole = false;
        s.environment.interpolation_step_s = None;
        s.simulation.duration_s = Some(300.0);
    });
    add(&|s| {
        // Diverges at the first step: the rate is above the divergence limit.
        s.initial.rate_deg_s = 40.0;
        s.simulation.max_rate_deg_s = 30.0;
    });
    add(&|s| {
        s.simulation.step_s = 0.05;
        s.simulation.duration_s = Some(200.0);
        s.initial.rate_deg_s = 15.0;
    });
    add(&|s| {
        s.initial.rate_deg_s = 10.0;
        s.initial.axis = [0.0, 0.0, 1.0];
        s.simulation.seed = 7;
    });
    v
}

fn outcomes_alone(sims: &[Simulator]) -> Vec<String> {
    sims.iter().map(|s| format!("{:?}", s.run(None))).collect()
}

#[test]
fn batched_runs_equal_single_runs_bit_for_bit() {
    let sims: Vec<Simulator> = scenarios().iter().map(|s| Simulator::new(s).expect("valid scenario")).collect();
    assert!(sims.len() > 2 * LANES, "several full batches and a partial one");
    let alone = outcomes_alone(&sims);
    assert!(alone.iter().any(|o| o.contains("Diverged")), "one run diverges");
    let refs: Vec<&Simulator> = sims.iter().collect();
    for isa in Isa::available() {
        let batched: Vec<String> = run_batch_with(isa, &refs).iter().map(|o| format!("{o:?}")).collect();
        for (i, (b, a)) in batched.iter().zip(&alone).enumerate() {
            assert_eq!(b, a, "run {i} on {isa:?}");
        }
    }
    // Other batch compositions: reversed, and every run next to different neighbours.
    let mut rev = refs.clone();
    rev.reverse();
    let batched: Vec<String> = run_batch(&rev).iter().map(|o| format!("{o:?}")).collect();
    for (i, b) in batched.iter().enumerate() {
        assert_eq!(b, &alone[sims.len() - 1 - i], "reversed, run {}", sims.len() - 1 - i);
    }
    let rotated: Vec<&Simulator> = refs.iter().cycle().skip(3).take(refs.len()).copied().collect();
    let batched: Vec<String> = run_batch(&rotated).iter().map(|o| format!("{o:?}")).collect();
    for (i, b) in batched.iter().enumerate() {
        assert_eq!(b, &alone[(i + 3) % sims.len()], "rotated");
    }
}
