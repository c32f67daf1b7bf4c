//! The `adcs-mc` binary as a user runs it: outputs, formats and errors.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_adcs-mc"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("spawn adcs-mc")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("adcs-mc-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stdout_json(o: &Output) -> serde_json::Value {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is one JSON object")
}

/// The default reference run with noise off: the outcome JSON and the Parquet history.
/// Final |w| 0.100533 deg/s is the independent reference's value (tests/data/README.md).
#[test]
fn sim_writes_outcome_and_time_history() {
    let dir = tmp("sim");
    // A folder that does not exist yet, as in the README's first command.
    let _ = std::fs::remove_dir_all(dir.join("new"));
    let out = dir.join("new/folder/traj.parquet");
    let o = run(&[
        "sim",
        "--no-noise",
        "--sample-s",
        "10",
        "--out",
        out.to_str().unwrap(),
    ]);
    let j = stdout_json(&o);
    assert_eq!(j["status"], "ok");
    assert_eq!(j["passed"], true);
    assert!((j["duration_s"].as_f64().unwrap() - 5801.3).abs() < 1e-9);
    assert!((j["final_rate_deg_s"].as_f64().unwrap() - 0.100533).abs() < 1e-5);
    let df = adcs_mc::sim::parquet::read_frame(&out).unwrap();
    // 0, 10, ..., 5800 s and the final state at 5801.3 s.
    assert_eq!(df.height(), 582);
    for c in [
        "t_s",
        "w_x_rad_s",
        "w_y_rad_s",
        "w_z_rad_s",
        "q1",
        "q2",
        "q3",
        "q4",
        "b_x_T",
        "b_y_T",
        "b_z_T",
        "m_x_Am2",
        "m_y_Am2",
        "m_z_Am2",
        "tau_gg_x_Nm",
        "tau_drag_x_Nm",
        "tau_srp_x_Nm",
        "tau_res_x_Nm",
        "tau_mtq_x_Nm",
        "tau_mtq_z_Nm",
        "h_rw1_Nms",
        "pointing_err_deg",
        "det_err_deg",
        "mode",
        "eclipse",
    ] {
        assert!(df.column(c).is_ok(), "missing column {c}");
    }
    // q_BN stays unit in every row (renormalised each step; round-off 1e-15).
    let q: Vec<Vec<f64>> = ["q1", "q2", "q3", "q4"]
        .iter()
        .map(|c| {
            df.column(c)
                .unwrap()
                .f64()
                .unwrap()
                .into_no_null_iter()
                .collect()
        })
        .collect();
    for i in 0..df.height() {
        let n = (q[0][i].powi(2) + q[1][i].powi(2) + q[2][i].powi(2) + q[3][i].powi(2)).sqrt();
        assert!((n - 1.0).abs() < 1e-12, "row {i}: |q| = {n}");
    }
    let t: Vec<f64> = df
        .column("t_s")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    assert_eq!(t[1], 10.0);
    assert!((t[581] - 5801.3).abs() < 1e-9);
    let mode = df.column("mode").unwrap();
    assert_eq!(mode.str().unwrap().get(0), Some("detumble"));
}

/// `field` against the independent IGRF-14 vectors (ppigrf 2.1.0): 1 nT per component
/// (ppigrf's time interpolation differs from the decimal-year rule by up to 0.2 nT).
#[test]
fn field_matches_independent_vectors() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/igrf_vectors.csv"
    ))
    .unwrap();
    for line in text.lines().skip(1).take(6) {
        let f: Vec<&str> = line.split(',').collect();
        let o = run(&[
            "field",
            "--date",
            f[0],
            "--lat-deg",
            f[1],
            "--lon-deg",
            f[2],
            "--alt-km",
            f[3],
        ]);
        let j = stdout_json(&o);
        for (k, idx) in [("north_nT", 4), ("east_nT", 5), ("down_nT", 6)] {
            let want: f64 = f[idx].parse().unwrap();
            let got = j[k].as_f64().unwrap();
            assert!((got - want).abs() < 1.0, "{line}: {k} {got} vs {want}");
        }
        let total = j["total_nT"].as_f64().unwrap();
        assert!(total > 15_000.0 && total < 70_000.0);
    }
}

#[test]
fn field_models_and_errors() {
    let base = [
        "field",
        "--date",
        "2024-06-01",
        "--lat-deg",
        "45",
        "--lon-deg",
        "10",
        "--alt-km",
        "600",
    ];
    let a = stdout_json(&run(&base));
    let mut args = base.to_vec();
    args.extend(["--model", "igrf13"]);
    let b = stdout_json(&run(&args));
    // IGRF-14 replaces IGRF-13's 2020 model and 2020-2025 forecast with definitive values: tens of nT.
    let d = (a["north_nT"].as_f64().unwrap() - b["north_nT"].as_f64().unwrap()).abs();
    assert!(d > 0.0 && d < 300.0, "{d}");
    let mut args = base.to_vec();
    args.extend(["--model", "dipole"]);
    let c = stdout_json(&run(&args));
    // The dipole is within ~20 % of the full field's magnitude at 600 km.
    let r = c["total_nT"].as_f64().unwrap() / a["total_nT"].as_f64().unwrap();
    assert!((0.8..1.2).contains(&r), "{r}");
    let o = run(&[
        "field",
        "--date",
        "2031-01-01",
        "--lat-deg",
        "0",
        "--lon-deg",
        "0",
        "--alt-km",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside the validity of IGRF-14"));
    let o = run(&[
        "field",
        "--date",
        "2025-02-30",
        "--lat-deg",
        "0",
        "--lon-deg",
        "0",
        "--alt-km",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--date"));
}

/// Bad input: exit code 2, a message naming the field, the value and the expectation,
/// and no output file written.
#[test]
fn bad_input_is_rejected_with_a_clear_message() {
    let dir = tmp("bad");
    let bad_file = dir.join("bad.json");
    std::fs::write(
        &bad_file,
        r#"{"spacecraft": {"inertia_kg_m2": [[0.1, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]}}"#,
    )
    .unwrap();
    let nan_file = dir.join("nan.json");
    std::fs::write(&nan_file, r#"{"spacecraft": {"mass_kg": NaN}}"#).unwrap();
    let f = bad_file.to_str().unwrap();
    let n = nan_file.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--set", "spacecraft.mass_kgg=3"],
            "spacecraft.mass_kgg: unknown field (did you mean `mass_kg`?)",
        ),
        (
            vec!["--set", "simulation.step_s=0"],
            "simulation.step_s = 0: expected a positive number",
        ),
        (
            vec!["--set", "simulation.step_s=-0.1"],
            "simulation.step_s = -0.1: expected a positive number",
        ),
        (
            vec!["--set", "spacecraft.mass_kg=-9"],
            "spacecraft.mass_kg = -9: expected a positive number",
        ),
        (vec!["--scenario", f], "triangle inequality"),
        (vec!["--scenario", n], "nan.json"),
        (
            vec![
                "--set",
                "spacecraft.inertia_kg_m2=[[0.1,0,0],[0,-0.1,0],[0,0,0.1]]",
            ],
            "positive definite",
        ),
        (
            vec!["--axis", "0,0,0"],
            "initial.axis = [0, 0, 0]: expected a non-zero vector",
        ),
        (
            vec!["--set", "orbit.eccentricity=\"high\""],
            "orbit.eccentricity: invalid type",
        ),
        (
            vec!["--set", "mission.mode=spin"],
            "mission.mode: unknown variant `spin`",
        ),
        (
            vec!["--scenario", "/nonexistent/scenario.json"],
            "/nonexistent/scenario.json",
        ),
        (vec!["--set", "noequals"], "expected key=value"),
        (
            vec!["--sample-s", "0.15"],
            "simulation.sample_s = 0.15: expected a whole multiple",
        ),
    ];
    for (extra, expected) in cases {
        let out = dir.join("never.parquet");
        let mut args = vec!["sim", "--out", out.to_str().unwrap()];
        args.extend(extra.iter());
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(
            err.contains(expected),
            "{extra:?}: expected {expected:?} in {err:?}"
        );
        assert!(!out.exists(), "{extra:?} wrote an output");
    }
    // clap's own argument errors also exit with 2.
    assert_eq!(run(&["sim", "--mode", "spin"]).status.code(), Some(2));
    assert_eq!(run(&["sim", "--rate-deg-s", "fast"]).status.code(), Some(2));
}

/// `scenario` prints the resolved scenario, and `--set` reaches it.
#[test]
fn scenario_prints_resolved_defaults() {
    let j = stdout_json(&run(&["scenario", "--set", "initial.rate_deg_s=25"]));
    assert_eq!(j["initial"]["rate_deg_s"], 25.0);
    assert_eq!(j["spacecraft"]["mass_kg"], 9.004);
    assert_eq!(j["epoch_utc"], "2025-03-20T09:01:00Z");
}

/// `validate` estimates the CPU time from a few timed runs (saying how many, and that it
/// is an estimate) and suggests shards for a wall time; `--estimate-runs 0` skips it; a
/// bad `--wall-time` is exit 2 naming the flag.
#[test]
fn validate_estimates_cpu_hours_and_suggests_shards() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/detumble_rates.json");
    let o = run(&[
        "validate",
        file,
        "--estimate-runs",
        "4",
        "--wall-time",
        "30m",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("estimated CPU time: "), "{out}");
    assert!(out.contains(" CPU-hours for 800 runs ("), "{out}");
    assert!(
        out.contains("from 4 run(s) simulated and timed on this machine; an estimate"),
        "{out}"
    );
    assert!(out.contains("suggested shards: --shards "), "{out}");
    assert!(
        out.contains("for one-CPU tasks of at most 30 min each (1.5x margin"),
        "{out}"
    );
    // The suggestion follows from the printed estimate: ceil(1.5 x CPU-seconds / 1800).
    let line = out
        .lines()
        .find(|l| l.starts_with("estimated CPU time: "))
        .unwrap();
    let hours: f64 = line["estimated CPU time: ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let shards: u64 = out
        .split("--shards ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let want = (1.5 * hours * 3600.0 / 1800.0).ceil().max(1.0) as u64;
    assert!(
        shards.abs_diff(want) <= 1,
        "{shards} vs {want} from {hours} CPU-hours"
    );

    let gate = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/ci_gate.json");
    let o = run(&["validate", gate, "--estimate-runs", "4"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("shards: none (a sequential requirement"),
        "{out}"
    );

    let o = run(&["validate", file, "--estimate-runs", "0"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("estimated CPU time"));

    for bad in ["0", "4 hours", "h", "-1"] {
        let o = run(&["validate", file, &format!("--wall-time={bad}")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains(&format!("--wall-time {bad:?}")),
            "{bad}: {err}"
        );
        assert!(
            o.stdout.is_empty(),
            "{bad}: nothing printed before the error"
        );
    }
}

/// `validate` states every requirement's operating characteristic and warns when a
/// design ten times better than required would fail the gate more often than 1 in 10
/// (the issue's 3 rates x 299 runs with no failure allowed: 59 %).
#[test]
fn validate_states_what_a_fixed_size_gate_risks() {
    let dir = tmp("oc");
    let file = dir.join("gate.json");
    std::fs::write(
        &file,
        r#"{"name": "gate", "seed": 1, "runs_per_point": 299,
            "grid": [{"field": "initial.rate_deg_s", "values": [5, 10, 15]}],
            "requirement": {"statistic": "exact_lower_bound", "min_pass_rate": 0.99, "confidence": 0.95}}"#,
    )
    .unwrap();
    let o = run(&["validate", file.to_str().unwrap(), "--estimate-runs", "0"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains(
            "operating characteristic (exact binomial: 3 grid point(s) covered, 299 runs each"
        ),
        "{out}"
    );
    assert!(
        out.contains("0.4076 at 0.001 (ten times fewer failures)"),
        "{out}"
    );
    assert!(
        out.contains("warning: a design with ten times fewer failures than required"),
        "{out}"
    );
    assert!(
        out.contains("fails this gate with probability 0.5924"),
        "{out}"
    );
    // The shipped certification plan (628 runs, 2 failures, 4 rates up to 15 deg/s):
    // the good design fails it 9.97 % of the time, under 1 in 10.
    let cert = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/campaigns/detumble_certify.json"
    );
    let o = run(&["validate", cert, "--estimate-runs", "0"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("operating characteristic (exact binomial: 4 grid point(s) covered, 628 runs each, passing with at most 2 failure(s) each"), "{out}");
    assert!(
        !out.contains("warning: a design with ten times fewer"),
        "{out}"
    );
}
