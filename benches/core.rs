//! Micro-benchmarks of the simulator's building blocks and of one full run, timed with
//! the monotonic clock: each figure is the median over repeated batches (min and max
//! shown), so one slow or lucky batch does not move it. Run with `cargo bench --bench
//! core` (or `scripts/bench`, which adds whole-process campaign timings and writes
//! `reports/bench.md`). Output: one Markdown table on stdout, and JSON lines to the file
//! named by `ADCS_MC_BENCH_OUT` if set.

use adcs_mc::dynamics::gyrostat::{Plant, State, rk4_step};
use adcs_mc::dynamics::step::{self, Body, StepInput};
use adcs_mc::dynamics::torques;
use adcs_mc::env::Environment;
use adcs_mc::env::igrf::{IgrfGeneration, model};
use adcs_mc::frames::attitude_matrix;
use adcs_mc::scenario::Scenario;
use adcs_mc::sim::simulator::{Simulator, run_batch_with};
use adcs_mc::simd::{Batch, Isa, LANES, Lane, V3};
use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};
use std::hint::black_box;
use std::time::Instant;

/// Median, min and max of the per-iteration time (s) over `batches` batches of `iters`.
fn time<F: FnMut()>(batches: usize, iters: usize, mut f: F) -> (f64, f64, f64) {
    f(); // warm-up
    let mut v: Vec<f64> = (0..batches)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..iters {
                f();
            }
            t0.elapsed().as_secs_f64() / iters as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn main() {
    let mut rows: Vec<(String, (f64, f64, f64))> = Vec::new();

    // One IGRF-14 degree-13 evaluation (coefficients at the date + synthesis in ECEF).
    let m = model(IgrfGeneration::Igrf14);
    let r_e = Vector3::new(4.0e6, 3.0e6, 4.5e6);
    rows.push((
        "IGRF-14 degree 13: coefficients + field at one point".into(),
        time(15, 20_000, || {
            let c = m.coefficients_at(black_box(2025.3)).unwrap();
            black_box(c.field_ecef(black_box(&r_e)));
        }),
    ));
    let c = m.coefficients_at(2025.3).unwrap();
    rows.push((
        "IGRF-14 degree 13: field synthesis only".into(),
        time(15, 20_000, || {
            black_box(c.field_ecef(black_box(&r_e)));
        }),
    ));

    // The environment at one step, exact and interpolated (the default).
    let mut exact = Scenario::default();
    exact.environment.interpolation_step_s = None;
    let env_exact = Environment::from_scenario(&exact, 5801.3).unwrap();
    let env_fast = Environment::from_scenario(&Scenario::default(), 5801.3).unwrap();
    let mut t = 0.0;
    rows.push((
        "environment at one step, exact (Kepler, GMST, IGRF, Sun, eclipse, density)".into(),
        time(15, 20_000, || {
            t = (t + 0.1) % 5800.0;
            black_box(env_exact.sample(black_box(t)));
        }),
    ));
    rows.push((
        "environment at one step, interpolated (5 s nodes, default)".into(),
        time(15, 20_000, || {
            t = (t + 0.1) % 5800.0;
            black_box(env_fast.sample(black_box(t)));
        }),
    ));

    // One RK4 step of the gyrostat with all four disturbances and the magnetorquers.
    let sim = Simulator::new(&Scenario::default()).unwrap();
    let sc = &sim.spacecraft;
    let inertia: Matrix3<f64> = sc.inertia;
    let inertia_inv = sc.inertia_inv;
    let axes: Matrix3x4<f64> = sim.wheels.axes;
    let plant = Plant {
        inertia: &inertia,
        inertia_inv: &inertia_inv,
        wheel_axes: &axes,
    };
    let e = env_fast.sample(1234.5);
    let mut x = State {
        q: Vector4::new(0.1, 0.2, 0.3, 0.9).normalize(),
        w: Vector3::new(0.1, 0.1, 0.1),
        h: Vector4::zeros(),
    };
    let m_app = Vector3::new(0.31, -0.2, 0.34);
    let gg_k = torques::gravity_gradient_factor(e.r_n.norm());
    let v = e.v_rel_n.norm();
    let drag_q = 0.5 * e.rho * sc.drag_coefficient * v * v;
    let v_hat = e.v_rel_n / v;
    rows.push((
        "one RK4 step (4 stages, every torque recomputed per stage)".into(),
        time(15, 20_000, || {
            let (next, _) = rk4_step(&plant, &x, &Vector4::zeros(), 0.1, |q, _w| {
                let a = attitude_matrix(q);
                torques::magnetic(&(m_app + sc.residual_dipole_am2), &(a * e.b_n))
                    + torques::gravity_gradient_scaled(&(a * e.r_n), &inertia, gg_k)
                    + torques::drag_along(&sc.faces, &(a * v_hat), drag_q)
                    + torques::solar_radiation(&sc.faces, &(a * e.sun_dir_sc_n), e.p_srp)
            });
            x = black_box(next);
        }),
    ));

    // The simulator's step (dynamics::step) on one run and on a batch of LANES runs, per
    // run, for each instruction set this CPU has (the same bits on all of them).
    let body = Body::new(&inertia, &inertia_inv, &axes, &sc.faces);
    let input = StepInput {
        q: [0.1, 0.2, 0.3, 0.9].map(|c| c / 0.95f64.sqrt()),
        w: V3::splat([0.1; 3]),
        h: [0.0; 4],
        h_dot: [0.0; 4],
        dt: 0.1,
        dipole: V3::from(&(m_app + sc.residual_dipole_am2)),
        b_n: V3::from(&e.b_n),
        r_n: V3::from(&e.r_n),
        v_hat_n: V3::from(&v_hat),
        sun_n: V3::from(&e.sun_dir_sc_n),
        gg_k,
        drag_q,
        p_srp: e.p_srp,
    };
    let mut one = input;
    rows.push((
        "simulator step, one run (f64)".into(),
        time(15, 20_000, || {
            let o = step::rk4(&body, black_box(&one), true);
            one.q = o.q;
            one.w = o.w;
        }),
    ));
    let body_b = Body::<Batch>::broadcast(&body);
    for isa in Isa::available() {
        let mut b = StepInput::<Batch>::broadcast(&input);
        let (med, lo, hi) = time(15, 5_000, || {
            let o = step::rk4_batch(isa, &body_b, black_box(&b), true);
            b.q = o.q;
            b.w = o.w;
        });
        let per = |x: f64| x / LANES as f64;
        rows.push((
            format!(
                "simulator step, batch of {LANES} runs ({}), per run",
                isa.name()
            ),
            (per(med), per(lo), per(hi)),
        ));
    }

    // One full detumbling run of the reference scenario (one orbit, all models, noise on),
    // without and with the time history.
    rows.push((
        "one detumbling run: 1 orbit, 58 013 steps, noise on (Simulator::new + run)".into(),
        time(9, 1, || {
            let s = Simulator::new(&Scenario::default()).unwrap();
            black_box(s.run(None));
        }),
    ));
    // The same run as a campaign builds and steps it: LANES runs side by side (seeds
    // differ), their environments built together, per run.
    for isa in Isa::available() {
        let (med, lo, hi) = time(5, 1, || {
            let scenarios: Vec<Scenario> = (0..LANES as u64)
                .map(|seed| {
                    let mut s = Scenario::default();
                    s.simulation.seed = seed;
                    s
                })
                .collect();
            let sims: Vec<Simulator> = Simulator::new_batch(&scenarios.iter().collect::<Vec<_>>())
                .into_iter()
                .map(|s| s.unwrap())
                .collect();
            black_box(run_batch_with(isa, &sims.iter().collect::<Vec<_>>()));
        });
        let per = |x: f64| x / LANES as f64;
        rows.push((
            format!(
                "one detumbling run in a batch of {LANES} ({}), per run",
                isa.name()
            ),
            (per(med), per(lo), per(hi)),
        ));
    }
    let mut exact_run = Scenario::default();
    exact_run.environment.interpolation_step_s = None;
    rows.push((
        "one detumbling run, exact environment at every step".into(),
        time(5, 1, || {
            let s = Simulator::new(&exact_run).unwrap();
            black_box(s.run(None));
        }),
    ));

    println!("| benchmark | median | min | max |");
    println!("|---|---:|---:|---:|");
    let fmt = |s: f64| {
        if s < 1e-6 {
            format!("{:.0} ns", s * 1e9)
        } else if s < 1e-3 {
            format!("{:.2} us", s * 1e6)
        } else {
            format!("{:.2} ms", s * 1e3)
        }
    };
    for (name, (med, lo, hi)) in &rows {
        println!("| {name} | {} | {} | {} |", fmt(*med), fmt(*lo), fmt(*hi));
    }
    if let Ok(path) = std::env::var("ADCS_MC_BENCH_OUT") {
        let lines: Vec<String> = rows
            .iter()
            .map(|(n, (m, lo, hi))| {
                serde_json::json!({"benchmark": n, "median_s": m, "min_s": lo, "max_s": hi})
                    .to_string()
            })
            .collect();
        std::fs::write(&path, lines.join("\n") + "\n").expect("write benchmark output");
    }
}
