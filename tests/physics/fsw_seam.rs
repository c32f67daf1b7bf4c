//! The flight-software seam (src/fsw/seam.rs): the built-in flight software driven
//! through it without a simulator reproduces the full run's cycles bit for bit, and a
//! hand-made cycle gives the hand-worked command.

use adcs_mc::env::Environment;
use adcs_mc::frames::Quat;
use adcs_mc::fsw::builtin::Builtin;
use adcs_mc::fsw::mekf::Mekf;
use adcs_mc::fsw::seam::{
    Commands, FlightSoftware, FswInput, MagSample, Nav, Output, VectorSample,
};
use adcs_mc::scenario::{Scenario, setters};
use adcs_mc::sim::simulator::Simulator;
use nalgebra::{Vector3, Vector4};
use std::cell::RefCell;
use std::rc::Rc;

/// One cycle as it crossed the seam: the input, the commands and the estimate after it.
type Cycle = (FswInput, Commands, Option<Quat>);

/// Any flight software with every cycle written down.
struct Recorder<F> {
    inner: F,
    log: Rc<RefCell<Vec<Cycle>>>,
}

impl<F: FlightSoftware> FlightSoftware for Recorder<F> {
    fn cycle(&mut self, input: &FswInput) -> &Output {
        let out = self.inner.cycle(input);
        self.log
            .borrow_mut()
            .push((*input, out.commands, out.telemetry.q_est));
        out
    }
    fn output(&self) -> &Output {
        self.inner.output()
    }
    fn filter(&self) -> Option<&Mekf> {
        self.inner.filter()
    }
}

fn bits3(v: &Vector3<f64>) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

fn bits4(v: &Vector4<f64>) -> [u64; 4] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits(), v.w.to_bits()]
}

fn scenario(sets: &[&str]) -> Scenario {
    let mut s = Scenario::default();
    for set in sets {
        setters::apply_override(&mut s, set).unwrap();
    }
    s.validate().unwrap();
    s
}

/// Runs `s` with the built-in flight software behind a recorder, checks that the outcome
/// is the default run's bit for bit, then replays every recorded input into a new
/// built-in flight software built from the scenario alone (no simulator) and checks each
/// cycle's commands and estimate bit for bit. Returns the number of cycles and of those
/// that commanded the wheels (Sun tracking).
fn replay(s: &Scenario) -> (usize, usize) {
    let sim = Simulator::new(s).unwrap();
    let log = Rc::new(RefCell::new(Vec::new()));
    let recorded = sim.run_with_flight_software(
        Box::new(Recorder {
            inner: sim.fsw.start(),
            log: log.clone(),
        }),
        None,
    );
    let plain = sim.run(None);
    assert_eq!(
        serde_json::to_string(&recorded).unwrap(),
        serde_json::to_string(&plain).unwrap(),
        "the seam's run differs from the default run"
    );
    let env = Environment::from_scenario(s, s.step_count() as f64 * s.simulation.step_s).unwrap();
    let fsw = Builtin::new(s, &env).unwrap();
    let mut alone = fsw.start();
    let log = log.borrow();
    for (i, (input, cmd, q)) in log.iter().enumerate() {
        assert_eq!(input.cycle, i as u64);
        let out = *alone.cycle(input);
        let c = out.commands;
        assert_eq!(
            bits3(&c.m_cmd_am2),
            bits3(&cmd.m_cmd_am2),
            "cycle {i}: dipole"
        );
        assert_eq!(
            bits4(&c.wheel_torque_nm),
            bits4(&cmd.wheel_torque_nm),
            "cycle {i}: wheel torques"
        );
        assert_eq!(c.mtq_saturated, cmd.mtq_saturated, "cycle {i}");
        assert_eq!(
            out.telemetry.q_est.map(|q| bits4(&q)),
            q.map(|q| bits4(&q)),
            "cycle {i}: estimate"
        );
    }
    let tracking = log
        .iter()
        .filter(|(_, c, _)| c.wheel_torque_nm != Vector4::zeros())
        .count();
    (log.len(), tracking)
}

/// Detumbling from 10 deg/s over one orbit: 58 014 cycles at 10 Hz.
#[test]
fn reference_detumbling_replays_bit_for_bit() {
    let (n, tracking) = replay(&Scenario::default());
    assert_eq!((n, tracking), (58_014, 0));
}

/// Detumbling from 2 deg/s, handover and Sun tracking with the wheels, TRIAD with
/// acquisition fixes;
/// and the same with the MEKF, a Sun sensor at 1 Hz and a magnetometer at 2 Hz (samples
/// between cycles and cycles without a fresh sample).
#[test]
fn mission_and_mekf_replay_bit_for_bit() {
    let (_, tracking) = replay(&scenario(&[
        "mission.mode=\"mission\"",
        "simulation.duration_s=4000",
        "initial.rate_deg_s=2",
    ]));
    assert!(tracking > 1000, "{tracking} tracking cycles");
    let (_, tracking) = replay(&scenario(&[
        "mission.mode=\"mission\"",
        "simulation.duration_s=4000",
        "initial.rate_deg_s=2",
        "fsw.determination=\"mekf\"",
        "sensors.sun_sensor.rate_hz=1",
        "sensors.magnetometer.rate_hz=2",
        "fsw.rate_hz=5",
    ]));
    assert!(tracking > 500, "{tracking} tracking cycles");
}

/// A hand-made cycle of the rate-feedback law: m = b x (-k w) / |b|^2 (seed eq. 31)
/// with k the scenario's gain, computed here from the formula, to 1e-15 relative (the
/// same formula in another order of operations: a few ulps).
#[test]
fn hand_made_cycle_gives_the_rate_feedback_dipole() {
    let s = Scenario::default();
    let env = Environment::from_scenario(&s, 100.0).unwrap();
    let fsw = Builtin::new(&s, &env).unwrap();
    let k = fsw.detumble_gain;
    let w = Vector3::new(0.001, -0.002, 0.0015);
    let b = Vector3::new(2.1e-5, -1.3e-5, 3.4e-5);
    // Control starts at control.detumble.wait_s = 30 s: cycle 300 at 10 Hz.
    let input = FswInput {
        cycle: 300,
        t_s: 30.0,
        utc_s_since_j2000: 0.0,
        gyro_rad_s: w,
        mag: MagSample {
            b_t: b,
            t_s: 0.0,
            fresh: true,
        },
        sun: VectorSample::NONE,
        nadir: VectorSample::NONE,
        wheel_h_nms: Vector4::zeros(),
        nav: Nav {
            r_eci_m: Vector3::new(6.9e6, 0.0, 0.0),
            v_eci_m_s: Vector3::new(0.0, 7.6e3, 0.0),
            gmst_rad: 0.0,
            b_model_n_t: b,
            sun_up: true,
        },
    };
    let mut alone = fsw.start();
    let out = *alone.cycle(&input);
    let c = out.commands;
    let u = -k * w;
    let want = Vector3::new(
        b.y * u.z - b.z * u.y,
        b.z * u.x - b.x * u.z,
        b.x * u.y - b.y * u.x,
    ) / (b.x * b.x + b.y * b.y + b.z * b.z);
    // Below every rod's limit (0.31-0.34 A m^2 in the reference), so no clamping.
    assert!(want.amax() < 0.3 && want.amax() > 1e-3, "{want}");
    for i in 0..3 {
        let rel = ((c.m_cmd_am2[i] - want[i]) / want[i]).abs();
        assert!(rel < 1e-15, "axis {i}: {} vs {}", c.m_cmd_am2[i], want[i]);
    }
    assert_eq!(c.wheel_torque_nm, Vector4::zeros());
    assert!(!c.mtq_saturated);
    let t = out.telemetry;
    assert_eq!(t.q_est, None, "no Sun, no nadir: no estimate");
    assert_eq!(t.mode.name(), "detumble");
}
