//! Runs stepped side by side in SIMD lanes (`run_batch`) against the same runs stepped
//! alone (`Simulator::run`).
//!
//! Tolerance: none. The batch shares only the integration step, which does the same IEEE
//! operations lane by lane as the single step (`dynamics::step`), so every outcome must be
//! identical bit for bit, whatever runs share its batch, in whatever order, on every
//! instruction set the CPU has. This is what keeps a campaign's results independent of
//! how its runs were grouped onto threads.

use adcs_mc::scenario::{MissionMode, Scenario};
use adcs_mc::sim::simulator::{Simulator, run_batch, run_batch_with};
use adcs_mc::simd::{Isa, LANES};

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
    add(&|s| {
        // The MEKF's cycle (docs/models.md sec. 11a).
        s.mission.mode = MissionMode::Track;
        s.initial.rate_deg_s = 0.5;
        s.fsw.determination = adcs_mc::fsw::determination::Method::Mekf;
        s.simulation.seed = 3;
    });
    v
}

fn outcomes_alone(sims: &[Simulator]) -> Vec<String> {
    sims.iter().map(|s| format!("{:?}", s.run(None))).collect()
}

#[test]
fn batched_runs_equal_single_runs_bit_for_bit() {
    let sims: Vec<Simulator> = scenarios()
        .iter()
        .map(|s| Simulator::new(s).expect("valid scenario"))
        .collect();
    assert!(
        sims.len() > 2 * LANES,
        "several full batches and a partial one"
    );
    let alone = outcomes_alone(&sims);
    assert!(
        alone.iter().any(|o| o.contains("Diverged")),
        "one run diverges"
    );
    let refs: Vec<&Simulator> = sims.iter().collect();
    for isa in Isa::available() {
        let batched: Vec<String> = run_batch_with(isa, &refs)
            .iter()
            .map(|o| format!("{o:?}"))
            .collect();
        for (i, (b, a)) in batched.iter().zip(&alone).enumerate() {
            assert_eq!(b, a, "run {i} on {isa:?}");
        }
    }
    // Other batch compositions: reversed, and every run next to different neighbours.
    let mut rev = refs.clone();
    rev.reverse();
    let batched: Vec<String> = run_batch(&rev).iter().map(|o| format!("{o:?}")).collect();
    for (i, b) in batched.iter().enumerate() {
        assert_eq!(
            b,
            &alone[sims.len() - 1 - i],
            "reversed, run {}",
            sims.len() - 1 - i
        );
    }
    let rotated: Vec<&Simulator> = refs
        .iter()
        .cycle()
        .skip(3)
        .take(refs.len())
        .copied()
        .collect();
    let batched: Vec<String> = run_batch(&rotated)
        .iter()
        .map(|o| format!("{o:?}"))
        .collect();
    for (i, b) in batched.iter().enumerate() {
        assert_eq!(b, &alone[(i + 3) % sims.len()], "rotated");
    }
}

/// Runs on the same node grid and step sample their environments together, lane by lane
/// (`env::BatchEnvironment`): runs that differ in everything the nodes hold (orbit, phase,
/// epoch, field model, height model, density scale) must still equal their single runs bit
/// for bit, in a full batch and a partial one, and next to a run that cannot share (its air
/// does not co-rotate, so its batch samples run by run).
#[test]
fn runs_sampling_their_environments_together_equal_single_runs_bit_for_bit() {
    use adcs_mc::scenario::{FieldModelKind, HeightModel};
    let mut v = Vec::new();
    let mut add = |f: &dyn Fn(&mut Scenario)| {
        let mut s = Scenario::default();
        s.simulation.duration_orbits = 0.3;
        s.initial.rate_deg_s = 12.0;
        f(&mut s);
        v.push(s);
    };
    add(&|_| {});
    add(&|s| s.orbit.true_anomaly_deg = 137.0);
    add(&|s| {
        s.orbit.true_anomaly_deg = 250.0;
        s.environment.density_scale = 1.9;
        s.simulation.seed = 3;
    });
    add(&|s| {
        s.orbit.inclination_deg = 51.6;
        s.orbit.raan_deg = 300.0;
        s.environment.magnetic_field = FieldModelKind::Igrf13;
        s.epoch_utc = "2024-06-21T12:00:00Z".into();
    });
    add(&|s| {
        s.environment.height = HeightModel::Spherical;
        s.orbit.true_anomaly_deg = 20.0;
        s.sensors.noise = false;
    });
    add(&|s| s.environment.corotating_atmosphere = false);
    let sims: Vec<Simulator> = v
        .iter()
        .map(|s| Simulator::new(s).expect("valid scenario"))
        .collect();
    let alone = outcomes_alone(&sims);
    let refs: Vec<&Simulator> = sims.iter().collect();
    let orders: [Vec<usize>; 3] = [
        (0..6).collect(),
        vec![5, 0, 1, 2, 3, 4],
        vec![4, 3, 2, 1, 5, 0],
    ];
    for isa in Isa::available() {
        for order in &orders {
            let group: Vec<&Simulator> = order.iter().map(|i| refs[*i]).collect();
            let batched = run_batch_with(isa, &group);
            for (b, i) in batched.iter().zip(order) {
                assert_eq!(
                    format!("{b:?}"),
                    alone[*i],
                    "run {i} in order {order:?} on {isa:?}"
                );
            }
        }
    }
}

/// A single run compiled for each instruction set (`Simulator::run_with`: with AVX2 the
/// scalar code of the run is VEX-encoded and may be packed differently) gives the same
/// outcome and the same recorded history, bit for bit, as on the baseline target.
#[test]
fn single_runs_are_the_same_on_every_instruction_set() {
    use adcs_mc::sim::record::Trajectory;
    let sims: Vec<Simulator> = scenarios()
        .iter()
        .map(|s| Simulator::new(s).expect("valid scenario"))
        .collect();
    let once = |sim: &Simulator, isa: Isa| {
        let mut tr = Trajectory::default();
        let o = sim.run_with(isa, Some(&mut tr));
        format!("{o:?} {tr:?}")
    };
    for (i, sim) in sims.iter().enumerate() {
        let base = once(sim, Isa::Baseline);
        for isa in Isa::available() {
            assert_eq!(once(sim, isa), base, "run {i} on {isa:?}");
        }
    }
}
