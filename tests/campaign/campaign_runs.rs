//! Executing campaigns: determinism across thread counts, shards and interruptions,
//! rerun to the bit, failure isolation and exit codes.
//!
//! Every comparison here is exact (floats by their bits): the engine's contract is that
//! a run's inputs and outcome are a pure function of (campaign, run index), so any
//! difference at all is a bug. Runs are shortened (`simulation.duration_s`) where the
//! physics does not matter, to keep the tests fast in a dev build.

use adcs_mc::campaign::runner::{self, Plan, RunOptions, Shard};
use adcs_mc::campaign::spec::Campaign;
use adcs_mc::campaign::tables::frames_identical;
use adcs_mc::sim::parquet::read_frame;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("campaign_runs")
        .join(name);
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    p
}

/// A small campaign with every kind of dispersion (runs of 300 s).
const SMALL: &str = r#"{
  "name": "small", "seed": 42,
  "base": { "set": { "simulation.duration_s": 300 } },
  "grid": [ { "field": "initial.rate_deg_s", "values": [5, 10, 20] } ],
  "runs_per_point": 9,
  "chunk_size": 4,
  "dispersions": [
    { "field": "initial.axis", "dist": "unit_vector" },
    { "field": "initial.q_BN", "dist": "random_rotation" },
    { "field": "spacecraft.inertia_kg_m2", "dist": "inertia",
      "moment_scale": { "dist": "uniform", "low": 0.8, "high": 1.2 }, "axis_rotation_sigma_deg": 3 },
    { "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0, "sigma": 0.003, "op": "add" },
    { "field": "spacecraft.residual_dipole_Am2", "dist": "unit_vector", "magnitude": { "dist": "uniform", "low": 0, "high": 0.02 } },
    { "field": "sensors.gyro.initial_bias_rad_s", "dist": "truncated_normal", "mean": 0, "sigma": 1e-4, "sigmas": 3 },
    { "field": "actuators.magnetorquer.max_dipole_Am2", "dist": "uniform", "low": 0.9, "high": 1.1, "op": "scale", "components": "same" },
    { "field": "environment.density_scale", "dist": "log_uniform", "low": 0.5, "high": 2 },
    { "field": "fsw.determination", "dist": "choice", "values": ["triad", "q_method"], "weights": [3, 1] },
    { "field": "epoch_utc", "dist": "uniform", "low": 0, "high": 86400, "op": "add" }
  ]
}"#;

fn campaign(text: &str) -> Campaign {
    Campaign::from_json_str(text, Path::new("."), "test", None).unwrap()
}

fn run(text: &str, out: &Path, opts: RunOptions) -> runner::Finished {
    runner::run_campaign(campaign(text), "test.json", text, out, &opts).unwrap()
}

fn same_file(a: &Path, b: &Path) {
    let (fa, fb) = (read_frame(a).unwrap(), read_frame(b).unwrap());
    if let Err(e) = frames_identical(&fa, &fb) {
        panic!("{} vs {}: {e}", a.display(), b.display());
    }
}

#[test]
fn one_and_several_threads_give_identical_tables() {
    let a = tmp("threads1");
    let b = tmp("threads3");
    run(
        SMALL,
        &a,
        RunOptions {
            threads: Some(1),
            ..Default::default()
        },
    );
    run(
        SMALL,
        &b,
        RunOptions {
            threads: Some(3),
            ..Default::default()
        },
    );
    same_file(&a.join("runs.parquet"), &b.join("runs.parquet"));
    same_file(&a.join("summary.parquet"), &b.join("summary.parquet"));
    let df = read_frame(&a.join("runs.parquet")).unwrap();
    assert_eq!(df.height(), 27);
    // Every dispersed input is its own flat column, with units in the name.
    for c in [
        "initial_axis_x",
        "initial_q_BN_4",
        "spacecraft_inertia_xy_kg_m2",
        "spacecraft_inertia_scale_z",
        "spacecraft_inertia_redraws",
        "spacecraft_com_offset_z_m",
        "spacecraft_residual_dipole_x_Am2",
        "sensors_gyro_initial_bias_y_rad_s",
        "actuators_magnetorquer_max_dipole_z_Am2",
        "environment_density_scale",
        "fsw_determination",
        "epoch_utc",
        "epoch_offset_s",
        "simulation_seed",
        "status",
        "reason",
        "passed",
        "final_rate_deg_s",
    ] {
        assert!(df.column(c).is_ok(), "no column {c}");
    }
    // The manifest records the hash, the seed and the thread count.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["threads"], 3);
    assert_eq!(m["seed"], 42);
    assert_eq!(m["campaign_sha256"].as_str().unwrap().len(), 64);
    assert_eq!(m["complete"], true);
}

#[test]
fn shards_union_equals_the_unsharded_campaign() {
    let full = tmp("shard_full");
    run(
        SMALL,
        &full,
        RunOptions {
            threads: Some(2),
            ..Default::default()
        },
    );
    let mut dirs = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("shard_{k}"));
        let f = run(
            SMALL,
            &d,
            RunOptions {
                threads: Some(1),
                shard: Some(Shard { index: k, count: 3 }),
                ..Default::default()
            },
        );
        assert!(
            f.verdict.is_none(),
            "a partial shard must not give a verdict"
        );
        dirs.push(d);
    }
    // 27 runs: shards hold runs 0-8, 9-17 and 18-26.
    let rows: Vec<usize> = dirs
        .iter()
        .map(|d| read_frame(&d.join("runs.parquet")).unwrap().height())
        .collect();
    assert_eq!(rows, vec![9, 9, 9]);
    let merged = tmp("shard_merged");
    let f = runner::merge(&dirs, &merged, false).unwrap();
    assert_eq!(f.points.len(), 3);
    same_file(&full.join("runs.parquet"), &merged.join("runs.parquet"));
    same_file(
        &full.join("summary.parquet"),
        &merged.join("summary.parquet"),
    );
    // Missing shards and foreign shards are refused.
    let e = runner::merge(&dirs[..2], &tmp("shard_incomplete"), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("9 of 27 runs are missing: runs 18-26"), "{e}");
    let other = tmp("shard_other_seed");
    let text = SMALL.replace("\"seed\": 42", "\"seed\": 43");
    run(
        &text,
        &other,
        RunOptions {
            threads: Some(1),
            shard: Some(Shard { index: 1, count: 3 }),
            ..Default::default()
        },
    );
    let e = runner::merge(
        &[other, dirs[1].clone(), dirs[2].clone()],
        &tmp("shard_mixed"),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("a different campaign"), "{e}");
    // An existing non-empty output is refused without --force.
    let e = runner::merge(&dirs, &merged, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("exists and is not empty"), "{e}");
    runner::merge(&dirs, &merged, true).unwrap();
}

#[test]
fn rerun_reproduces_a_run_to_the_bit_with_its_time_history() {
    let out = tmp("rerun");
    run(
        SMALL,
        &out,
        RunOptions {
            threads: Some(2),
            ..Default::default()
        },
    );
    for id in [0, 13, 26] {
        let r = runner::rerun(&out, id).unwrap();
        assert_eq!(r.comparison, Ok(None), "run {id}");
        assert!(
            r.trajectory.len() > 290,
            "run {id}: {} rows",
            r.trajectory.len()
        );
    }
    // Through the CLI, from the stored copy only (beside the campaign folder: rerun
    // writes nothing inside one).
    let traj = out.with_file_name("rerun_traj13.parquet");
    let o = Command::new(env!("CARGO_BIN_EXE_adcs-mc"))
        .args([
            "rerun",
            out.to_str().unwrap(),
            "13",
            "--out",
            traj.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("bit for bit"));
    let df = read_frame(&traj).unwrap();
    let runs = read_frame(&out.join("runs.parquet")).unwrap();
    let final_rate = runs
        .column("final_rate_deg_s")
        .unwrap()
        .f64()
        .unwrap()
        .get(13)
        .unwrap();
    let last = df
        .column("rate_deg_s")
        .unwrap()
        .f64()
        .unwrap()
        .last()
        .unwrap();
    assert_eq!(last.to_bits(), final_rate.to_bits());
}

#[test]
fn failing_runs_are_recorded_and_the_campaign_goes_on() {
    // CoM offsets up to 6 cm make some runs leave the 10 cm-wide body (invalid), and one
    // run panics (test hook).
    let text = r#"{
      "seed": 5, "runs_per_point": 12, "chunk_size": 5,
      "base": { "set": { "simulation.duration_s": 60 } },
      "dispersions": [ { "field": "spacecraft.com_offset_m", "dist": "uniform", "low": -0.06, "high": 0.06 } ]
    }"#;
    let out = tmp("failures");
    let f = runner::run_campaign(
        campaign(text),
        "t.json",
        text,
        &out,
        &RunOptions {
            threads: Some(2),
            inject_panic: Some(7),
            ..Default::default()
        },
    )
    .unwrap();
    let df = read_frame(&out.join("runs.parquet")).unwrap();
    assert_eq!(df.height(), 12);
    let status: Vec<String> = df
        .column("status")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap().to_string())
        .collect();
    let reason: Vec<String> = df
        .column("reason")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap().to_string())
        .collect();
    assert_eq!(status[7], "error");
    assert!(
        reason[7].contains("panic: injected test panic in run 7"),
        "{}",
        reason[7]
    );
    let invalid = reason
        .iter()
        .filter(|r| r.contains("invalid dispersed parameters: spacecraft.com_offset_m"))
        .count();
    assert!(invalid >= 1, "{reason:?}");
    assert!(status.iter().any(|s| s == "ok"));
    assert_eq!(f.points[0].errors as usize, 1 + invalid);
}

#[test]
fn latin_hypercube_runs_do_not_depend_on_order() {
    let text = SMALL.replace(
        "\"runs_per_point\": 9,",
        "\"runs_per_point\": 9, \"sampling\": \"latin_hypercube\",",
    );
    let plan = Plan::new(campaign(&text));
    let forward: Vec<_> = (0..27).map(|i| plan.build_run(i).inputs).collect();
    let backward: Vec<_> = (0..27).rev().map(|i| plan.build_run(i).inputs).collect();
    let backward: Vec<_> = backward.into_iter().rev().collect();
    assert_eq!(forward, backward);
}

#[test]
fn exit_codes_and_output_directory_rules() {
    let bin = env!("CARGO_BIN_EXE_adcs-mc");
    let dir = tmp("exit_codes");
    std::fs::create_dir_all(&dir).unwrap();
    let failing = dir.join("failing.json");
    // 60 s is far too short to detumble from 10 deg/s: the requirement fails -> 3.
    std::fs::write(
        &failing,
        r#"{"seed": 1, "runs_per_point": 2, "base": {"set": {"simulation.duration_s": 60}},
            "grid": [{"field": "initial.rate_deg_s", "values": [10]}],
            "requirement": {"min_pass_rate": 0.5}}"#,
    )
    .unwrap();
    let out = dir.join("out");
    let o = Command::new(bin)
        .args([
            "run",
            failing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("**FAILED**"));
    // Non-empty --out without --force or --resume: bad input -> 2.
    let o = Command::new(bin)
        .args([
            "run",
            failing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("exists and is not empty"));
    let o = Command::new(bin)
        .args([
            "run",
            failing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    // --resume of a finished campaign runs nothing and gives the same verdict.
    let o = Command::new(bin)
        .args([
            "run",
            failing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resume",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["runs_executed"], 0);
    // A different campaign cannot resume into that directory.
    let other = dir.join("other.json");
    std::fs::write(
        &other,
        r#"{"seed": 2, "runs_per_point": 2, "base": {"set": {"simulation.duration_s": 60}}}"#,
    )
    .unwrap();
    let o = Command::new(bin)
        .args([
            "run",
            other.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resume",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a different campaign"));
    let o = Command::new(bin)
        .args([
            "run",
            failing.to_str().unwrap(),
            "--out",
            dir.join("o2").to_str().unwrap(),
            "--shard",
            "4/3",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn killed_and_resumed_equals_uninterrupted() {
    // 48 one-orbit runs in chunks of 4 on one thread: several seconds, so the kill
    // lands mid-campaign. The test waits until at least one chunk is listed as finished,
    // then SIGKILLs the child (no chance to clean up), and resumes.
    let text = r#"{
      "name": "killme", "seed": 99, "runs_per_point": 12, "chunk_size": 4,
      "grid": [ { "field": "initial.rate_deg_s", "values": [5, 10, 15, 20] } ],
      "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" },
                       { "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0, "sigma": 0.003, "op": "add" } ]
    }"#;
    let dir = tmp("kill");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("killme.json");
    std::fs::write(&file, text).unwrap();
    let bin = env!("CARGO_BIN_EXE_adcs-mc");
    let killed = dir.join("killed");
    let mut child = Command::new(bin)
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            killed.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let finished = killed.join("chunks/finished.json");
    let start = std::time::Instant::now();
    loop {
        let listed = std::fs::read_to_string(&finished)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .map(|v| v["chunks"].as_array().map(|a| a.len()).unwrap_or(0))
            .unwrap_or(0);
        if listed >= 1 {
            break;
        }
        if let Some(st) = child.try_wait().unwrap() {
            panic!("the campaign finished ({st}) before it could be killed");
        }
        assert!(
            start.elapsed().as_secs() < 300,
            "no chunk finished in 300 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    assert!(
        !killed.join("runs.parquet").exists(),
        "killed before the end, so no runs.parquet yet"
    );
    let o = Command::new(bin)
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            killed.to_str().unwrap(),
            "--threads",
            "2",
            "--resume",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(killed.join("manifest.json")).unwrap())
            .unwrap();
    let executed = m["runs_executed"].as_u64().unwrap();
    assert!(
        executed < 48 && executed.is_multiple_of(4),
        "resume ran {executed} runs"
    );
    let clean = dir.join("clean");
    let o = Command::new(bin)
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            clean.to_str().unwrap(),
            "--threads",
            "2",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    same_file(&killed.join("runs.parquet"), &clean.join("runs.parquet"));
    same_file(
        &killed.join("summary.parquet"),
        &clean.join("summary.parquet"),
    );
}
