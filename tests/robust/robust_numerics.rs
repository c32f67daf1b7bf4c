//! Numerical failure inside a campaign: runs that blow up are stopped as `diverged` with
//! the time and the reason, a run that panics is recorded as `error` with the panic's
//! message, a dispersion that cannot make a physical spacecraft is recorded as `error`,
//! the campaign goes on to the end, and the summary counts diverged runs and errors
//! separately from ordinary failures (runs that ran to the end and missed the criterion).
//!
//! The divergences are forced from outside the physics: dispersions draw an absurd
//! initial rate (50 000 deg/s against `simulation.max_rate_deg_s` = 1000) or a
//! near-zero inertia (every principal moment x 1e-9, so the residual-dipole torque spins
//! the body up beyond the bound within a step or two). The panic comes from the hidden
//! test hook `ADCS_MC_TEST_PANIC_RUN` of `adcs-mc run` (the runner's `inject_panic`),
//! which panics inside the worker exactly where the simulator would.
//!
//! Tolerance: exact counts; the divergence time in the reason equals `duration_s` to the
//! 0.1 s it is printed with.

use crate::robust_support;

use adcs_mc::sim::parquet::read_frame;
use robust_support::*;

const CAMPAIGN: &str = r#"{
  "name": "numerics", "seed": 11, "runs_per_point": 32, "chunk_size": 4,
  "base": { "set": { "simulation.duration_s": 30 } },
  "dispersions": [
    { "field": "initial.rate_deg_s", "dist": "choice", "values": [5, 50000], "weights": [3, 1] },
    { "field": "spacecraft.inertia_kg_m2", "dist": "inertia",
      "moment_scale": { "dist": "choice", "values": [1, 1e-9] }, "max_redraws": 10000 }
  ]
}"#;
const PANIC_RUN: u64 = 6;

fn strs(df: &polars::prelude::DataFrame, c: &str) -> Vec<String> {
    df.column(c)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap_or("").to_string())
        .collect()
}

fn f64s(df: &polars::prelude::DataFrame, c: &str) -> Vec<f64> {
    df.column(c)
        .unwrap()
        .f64()
        .unwrap()
        .iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect()
}

fn u64s(df: &polars::prelude::DataFrame, c: &str) -> Vec<u64> {
    let s = df
        .column(c)
        .unwrap()
        .as_materialized_series()
        .cast(&polars::prelude::DataType::UInt64)
        .unwrap();
    s.u64().unwrap().into_no_null_iter().collect()
}

/// The time printed in a reason ("... at t = 0.1 s").
fn reason_time(r: &str) -> Option<f64> {
    r.rsplit_once("at t = ")?
        .1
        .trim_end_matches(" s")
        .parse()
        .ok()
}

#[test]
fn divergence_and_panics_are_recorded_and_counted_apart_from_failures() {
    let dir = scratch("numerics");
    let f = dir.join("numerics.json");
    std::fs::write(&f, CAMPAIGN).unwrap();
    let out = dir.join("out");
    let o = adcs(
        &campaign_args(&f, &out, &[]),
        &[("ADCS_MC_TEST_PANIC_RUN", &PANIC_RUN.to_string())],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let runs = read_frame(&out.join("runs.parquet")).unwrap();
    assert_eq!(
        u64s(&runs, "run_id"),
        (0..32).collect::<Vec<_>>(),
        "the campaign went on past every failure"
    );
    let (status, reason) = (strs(&runs, "status"), strs(&runs, "reason"));
    let (rate, scale, dur) = (
        f64s(&runs, "initial_rate_deg_s"),
        f64s(&runs, "spacecraft_inertia_scale_x"),
        f64s(&runs, "duration_s"),
    );
    let passed: Vec<bool> = runs
        .column("passed")
        .unwrap()
        .bool()
        .unwrap()
        .iter()
        .map(|b| b.unwrap_or(false))
        .collect();
    let (mut n_div, mut n_err, mut n_fail) = (0, 0, 0);
    for i in 0..32 {
        let why = format!(
            "run {i}: rate {} scale {} -> {} ({})",
            rate[i], scale[i], status[i], reason[i]
        );
        if i as u64 == PANIC_RUN {
            assert_eq!(status[i], "error", "{why}");
            assert_eq!(
                reason[i],
                format!("panic: injected test panic in run {PANIC_RUN}"),
                "{why}"
            );
            assert!(dur[i].is_nan(), "{why}: a run that panicked has no outcome");
            n_err += 1;
        } else if rate[i] == 50000.0 || scale[i] == 1e-9 {
            assert_eq!(status[i], "diverged", "{why}");
            assert!(
                [
                    "above simulation.max_rate_deg_s = 1000",
                    "quaternion norm drifted",
                    "non-finite state"
                ]
                .iter()
                .any(|r| reason[i].contains(r)),
                "{why}"
            );
            let t =
                reason_time(&reason[i]).unwrap_or_else(|| panic!("{why}: no time in the reason"));
            assert!(
                (t - dur[i]).abs() < 0.051 && dur[i] < 30.0,
                "{why}: duration_s {}",
                dur[i]
            );
            assert!(!passed[i]);
            n_div += 1;
        } else {
            assert_eq!((rate[i], scale[i]), (5.0, 1.0), "{why}");
            assert_eq!(status[i], "ok", "{why}");
            assert_eq!(dur[i], 30.0);
            // 30 s is far too short to detumble: an ordinary failure.
            assert!(!passed[i], "{why}");
            n_fail += 1;
        }
    }
    assert!(
        n_div >= 3 && n_fail >= 3,
        "the draws should give each kind several times: {n_div} diverged, {n_fail} ordinary failures"
    );

    // The summary keeps the kinds apart.
    let s = read_frame(&out.join("summary.parquet")).unwrap();
    let get = |c: &str| u64s(&s, c)[0];
    assert_eq!((get("runs"), get("passes"), get("failures")), (32, 0, 32));
    assert_eq!(
        (get("ok"), get("diverged"), get("errors")),
        (n_fail, n_div, n_err)
    );
    let m = manifest(&out);
    assert_eq!(m["results"]["diverged"], n_div);
    assert_eq!(m["results"]["errors"], n_err);
    assert_eq!(m["results"]["ok"], n_fail);
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains(&format!("| 32 ({n_div}, {n_err}) |")), "{md}");
}

#[test]
fn a_dispersion_that_gives_zero_inertia_is_an_error_run_not_a_crash() {
    // Every principal moment x 0: no physical draw exists; each run is recorded as an
    // error with the reason, and the campaign completes, writes its tables and exits 4
    // (every run errored: the table says nothing about the design).
    let dir = scratch("numerics_zero");
    let f = dir.join("zero.json");
    std::fs::write(
        &f,
        r#"{"seed": 3, "runs_per_point": 4, "chunk_size": 2, "base": {"set": {"simulation.duration_s": 10}},
            "dispersions": [{"field": "spacecraft.inertia_kg_m2", "dist": "inertia",
                             "moment_scale": {"dist": "fixed", "value": 0}, "max_redraws": 2}]}"#,
    )
    .unwrap();
    let out = dir.join("out");
    let o = adcs(
        &["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &[],
    );
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("error: every one of the 4 runs ended in error, so the table says nothing about the design"),
        "{}",
        stderr(&o)
    );
    let runs = read_frame(&out.join("runs.parquet")).unwrap();
    assert_eq!(runs.height(), 4);
    for (st, r) in strs(&runs, "status").iter().zip(strs(&runs, "reason")) {
        assert_eq!(st, "error");
        assert_eq!(
            r,
            "invalid dispersed parameters: inertia dispersion: no physically valid draw (positive moments obeying the triangle inequality) in 3 attempts"
        );
    }
    let s = read_frame(&out.join("summary.parquet")).unwrap();
    assert_eq!(
        (
            u64s(&s, "errors")[0],
            u64s(&s, "diverged")[0],
            u64s(&s, "ok")[0]
        ),
        (4, 0, 0)
    );
    // `validate` warns about it before anything runs.
    let v = adcs(&["validate", f.to_str().unwrap()], &[]);
    assert_eq!(v.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&v.stdout).contains("4 have invalid dispersed parameters"),
        "{}",
        String::from_utf8_lossy(&v.stdout)
    );
}
