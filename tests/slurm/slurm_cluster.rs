//! A campaign on a real Slurm: a single-node cluster started on this machine
//! (scripts/slurm-local.sh: munged, slurmctld, slurmd with everything in a scratch
//! folder), a gate campaign (32 runs at 5-20 deg/s: the ci_gate of before the sequential
//! gate, which cannot be sharded) submitted through `adcs-mc slurm --submit` as a job
//! array of 4 shards plus the dependent merge job, and the merged `runs.parquet` compared
//! row for row with a direct unsharded run. Then a second submission has one array task
//! cancelled mid-run: the merge job refuses (exit code 2), naming that shard; the task
//! resubmitted on its own resumes its shard, and its merge gives the same rows again.
//!
//! Every wait is bounded. The daemons are stopped by PID when the test ends, passed or
//! failed (a guard's Drop; kill -9 if they do not stop).
//!
//! Opt-in: it needs root (apt-get install of slurmctld slurmd slurm-client munge when
//! missing; the daemons run as root, munged as user munge), so a plain `cargo test` skips
//! it and says so. It runs with `ADCS_MC_SLURM_TEST=1`, which `.ci/run` sets, so CI runs
//! it on a real Slurm every time; there, if Slurm cannot be installed or started, the
//! test fails and says why. Run it alone with
//! `ADCS_MC_SLURM_TEST=1 cargo test --test slurm_cluster -- --nocapture` to see its steps
//! and timings.

use adcs_mc::campaign::tables::frames_identical;
use adcs_mc::sim::parquet::read_frame;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const SHARDS: u64 = 4;
/// Longest wait for a submission's jobs to end (they take about 15 s here).
const JOBS_LIMIT: Duration = Duration::from_secs(300);

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn script() -> PathBuf {
    manifest_dir().join("scripts/slurm-local.sh")
}

fn log(t0: Instant, msg: &str) {
    eprintln!("[slurm_cluster {:6.1} s] {msg}", t0.elapsed().as_secs_f64());
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Runs `args` under coreutils' `timeout` (SIGTERM after `secs`, SIGKILL 5 s later).
fn bounded(secs: u64, args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new("timeout");
    c.args(["-k", "5", &secs.to_string()]).args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output()
        .unwrap_or_else(|e| panic!("cannot run {args:?} (through coreutils' timeout): {e}"))
}

/// A single-node cluster started for this test; stopped when dropped.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl Cluster {
    fn start(dir: &Path) -> Result<Cluster, String> {
        // Installing the packages can take minutes on a fresh machine; starting takes seconds.
        let o = bounded(
            2400,
            &[
                "bash",
                script().to_str().unwrap(),
                "start",
                dir.to_str().unwrap(),
            ],
            &[],
        );
        let cluster = Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
        };
        if !o.status.success() {
            return Err(text(&o));
        }
        eprintln!("{}", String::from_utf8_lossy(&o.stdout).trim_end());
        Ok(cluster)
    }

    /// A Slurm client command of this cluster, bounded to 30 s.
    fn client(&self, args: &[&str]) -> Output {
        bounded(30, args, &[("SLURM_CONF", &self.conf)])
    }

    /// `adcs-mc ARGS` with this cluster's sbatch.
    fn adcs_mc(&self, bin: &Path, args: &[&str]) -> Output {
        let mut all = vec![bin.to_str().unwrap()];
        all.extend_from_slice(args);
        bounded(120, &all, &[("SLURM_CONF", &self.conf)])
    }

    /// Job ids still pending or running among `ids` ("123", "123_4").
    fn active(&self, ids: &[String]) -> Vec<String> {
        let o = self.client(&["squeue", "-h", "-o", "%i %T", "-j", &ids.join(",")]);
        if !o.status.success() {
            // slurmctld not answering: not "ended"; the caller's time limit decides.
            return vec![format!(
                "(squeue failed: {})",
                String::from_utf8_lossy(&o.stderr).trim()
            )];
        }
        const ENDED: [&str; 9] = [
            "COMPLETED",
            "FAILED",
            "CANCELLED",
            "TIMEOUT",
            "NODE_FAIL",
            "PREEMPTED",
            "BOOT_FAIL",
            "DEADLINE",
            "OUT_OF_MEMORY",
        ];
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| l.trim().to_string())
            .filter(|l| !l.is_empty() && !ENDED.iter().any(|s| l.ends_with(s)))
            .collect()
    }

    /// Waits until none of `ids` is pending or running.
    fn wait_ended(&self, ids: &[String], t0: Instant) {
        let start = Instant::now();
        loop {
            let a = self.active(ids);
            if a.is_empty() {
                log(
                    t0,
                    &format!(
                        "jobs {} ended after {:.1} s",
                        ids.join(","),
                        start.elapsed().as_secs_f64()
                    ),
                );
                return;
            }
            if start.elapsed() > JOBS_LIMIT {
                let q = self.client(&["squeue"]);
                let i = self.client(&["sinfo", "-N", "-l"]);
                panic!(
                    "jobs still active after {JOBS_LIMIT:?}: {a:?}\n{}\n{}\n{}",
                    text(&q),
                    text(&i),
                    self.logs()
                );
            }
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// (array task id or None, state, exit code) of each job record of `id`.
    fn states(&self, id: &str) -> Vec<(Option<u64>, String, String)> {
        let o = self.client(&["scontrol", "-o", "show", "job", id]);
        assert!(o.status.success(), "scontrol show job {id}: {}", text(&o));
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| l.contains("JobId="))
            .map(|l| {
                let field = |k: &str| {
                    l.split_whitespace()
                        .find_map(|w| w.strip_prefix(k))
                        .unwrap_or("")
                        .to_string()
                };
                (
                    field("ArrayTaskId=").parse().ok(),
                    field("JobState="),
                    field("ExitCode="),
                )
            })
            .collect()
    }

    fn logs(&self) -> String {
        let mut s = String::new();
        for f in ["log/slurmctld.log", "log/slurmd.log", "munge/munged.log"] {
            let t = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
            let tail: Vec<&str> = t.lines().rev().take(30).collect();
            s += &format!(
                "----- {f} (last lines)\n{}\n",
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            );
        }
        s
    }
}

/// PIDs in the cluster's pid files whose process is alive and is that daemon.
fn daemon_pids(dir: &Path) -> Vec<(u32, &'static str)> {
    let mut v = Vec::new();
    for (f, name) in [
        ("slurmd.pid", "slurmd"),
        ("slurmctld.pid", "slurmctld"),
        ("munge/munged.pid", "munged"),
    ] {
        let Ok(t) = std::fs::read_to_string(dir.join(f)) else {
            continue;
        };
        let Ok(pid) = t.trim().parse::<u32>() else {
            continue;
        };
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        let zombie = status
            .lines()
            .any(|l| l.starts_with("State:") && l.contains('Z'));
        if String::from_utf8_lossy(&cmd).contains(name) && !zombie {
            v.push((pid, name));
        }
    }
    v
}

/// Stops the cluster of `dir`: the script's stop (jobs cancelled, daemons by PID, SIGKILL
/// fallback, leftover job processes), then kill -9 of any daemon still alive.
fn stop_cluster(dir: &Path) {
    let o = bounded(
        90,
        &[
            "bash",
            script().to_str().unwrap(),
            "stop",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    eprintln!("{}", String::from_utf8_lossy(&o.stdout).trim_end());
    if !o.status.success() {
        eprintln!("slurm-local.sh stop: {}", text(&o));
    }
    for (pid, name) in daemon_pids(dir) {
        eprintln!("{name} (PID {pid}) still running after stop: kill -9");
        let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
    }
    std::thread::sleep(Duration::from_millis(200));
    let left = daemon_pids(dir);
    assert!(
        left.is_empty() || std::thread::panicking(),
        "daemons still running after kill -9: {left:?}"
    );
}

impl Drop for Cluster {
    fn drop(&mut self) {
        stop_cluster(&self.dir);
    }
}

/// Clusters of earlier runs of this test whose process is gone (killed before its guard
/// could run): stopped and removed.
fn clean_earlier_runs(root: &Path) {
    let Ok(rd) = std::fs::read_dir(root) else {
        return;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix("run-")
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && Path::new(&format!("/proc/{pid}")).exists() {
            continue; // another run of this test, still going
        }
        let c = e.path().join("cluster");
        if c.join("slurm.conf").exists() {
            eprintln!(
                "stopping the cluster left by an earlier run in {}",
                c.display()
            );
            stop_cluster(&c);
        }
        let _ = std::fs::remove_dir_all(e.path());
    }
}

fn same_table(a: &Path, b: &Path) {
    let (fa, fb) = (read_frame(a).unwrap(), read_frame(b).unwrap());
    assert_eq!(fa.height(), 32, "{}", a.display());
    if let Err(e) = frames_identical(&fa, &fb) {
        panic!("{} vs {}: {e}", a.display(), b.display());
    }
}

/// The job ids that `adcs-mc slurm --submit` printed.
fn submitted(o: &Output) -> (String, String) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "adcs-mc slurm --submit: {}",
        text(o)
    );
    let out = String::from_utf8_lossy(&o.stdout);
    let id = |prefix: &str| {
        out.lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|r| r.split_whitespace().next())
            .filter(|w| w.parse::<u64>().is_ok())
            .unwrap_or_else(|| {
                panic!("no \"{prefix}ID\" in the output of adcs-mc slurm --submit:\n{out}")
            })
            .to_string()
    };
    (id("array job: "), id("merge job: "))
}

fn read_json(p: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
}

/// 4 grid points x 8 runs with an observed-rate requirement: a campaign made of
/// independent grid points, which shards split freely.
const SLURM_GATE: &str = r#"{
  "name": "slurm_gate",
  "description": "CI gate: detumbling from 5 to 20 deg/s about random axes from random attitudes, with inertia, centre-of-mass and sensor dispersions. Requirement: at most one of the 8 runs at each rate up to 20 deg/s may end above 0.5 deg/s after one orbit (observed pass rate >= 0.85). The statistical campaign detumble_rates.json measures 100 % at 5-15 deg/s and 95 % (Wilson 95 % CI 88.8-97.8 %) at 20 deg/s; 8 runs cannot demonstrate 99 % (that takes >= 381 passing runs per point for the Wilson bound), so this gate detects regressions rather than certifying the rate.",
  "seed": 20250320,
  "criteria": { "final_rate_deg_s": 0.5 },
  "grid": [ { "field": "initial.rate_deg_s", "values": [5, 10, 15, 20] } ],
  "runs_per_point": 8,
  "dispersions": [
    { "field": "initial.axis", "dist": "unit_vector" },
    { "field": "initial.q_BN", "dist": "random_rotation" },
    { "field": "spacecraft.inertia_kg_m2", "dist": "inertia",
      "moment_scale": { "dist": "truncated_normal", "mean": 1.0, "sigma": 0.05, "sigmas": 3 },
      "axis_rotation_sigma_deg": 2.0 },
    { "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0.0, "sigma": 0.003, "op": "add" },
    { "field": "sensors.gyro.initial_bias_rad_s", "dist": "normal", "mean": 0.0, "sigma": 1e-4 },
    { "field": "sensors.magnetometer.bias_T", "dist": "normal", "mean": 0.0, "sigma": 2e-7 },
    { "field": "orbit.true_anomaly_deg", "dist": "uniform", "low": 0, "high": 360 }
  ],
  "requirement": { "min_pass_rate": 0.85, "statistic": "observed",
                   "up_to": { "field": "initial.rate_deg_s", "value": 20 } }
}"#;

#[test]
fn a_gate_as_a_slurm_job_array_with_a_task_cancelled_and_resubmitted() {
    if std::env::var("ADCS_MC_SLURM_TEST").as_deref() != Ok("1") {
        eprintln!(
            "SKIPPED: the real-Slurm test (needs root; set ADCS_MC_SLURM_TEST=1 to run it, as .ci/run does)"
        );
        return;
    }
    let t0 = Instant::now();
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("slurm_cluster");
    clean_earlier_runs(&root);
    let scratch = root.join(format!("run-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();

    // This branch's binary, in a private copy: the shared target directory may get
    // another build of adcs-mc while the jobs run.
    let bin = scratch.join("adcs-mc");
    std::fs::copy(env!("CARGO_BIN_EXE_adcs-mc"), &bin).unwrap();
    let help = Command::new(&bin)
        .args(["slurm", "--help"])
        .output()
        .unwrap();
    assert!(
        help.status.success(),
        "{} has no `slurm` subcommand: another build replaced the binary under test; run the test again",
        env!("CARGO_BIN_EXE_adcs-mc")
    );
    let campaign = scratch.join("slurm_gate.json");
    std::fs::write(&campaign, SLURM_GATE).unwrap();
    let campaign = campaign.to_str().unwrap();

    // The direct, unsharded run to compare with.
    let direct = scratch.join("direct");
    let o = bounded(
        600,
        &[
            bin.to_str().unwrap(),
            "run",
            campaign,
            "--out",
            direct.to_str().unwrap(),
            "--threads",
            "2",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "direct run: {}", text(&o));
    log(t0, "direct unsharded run done");

    let cluster = match Cluster::start(&scratch.join("cluster")) {
        Ok(c) => c,
        Err(e) => {
            // The script stops what it started when it fails; this also covers a script
            // that was itself stopped by its time limit.
            stop_cluster(&scratch.join("cluster"));
            panic!(
                "\n\n*** SLURM COULD NOT BE STARTED, so the Slurm test FAILS (it does not pass silently). ***\n\
             scripts/slurm-local.sh start said:\n{e}\n\
             Unset ADCS_MC_SLURM_TEST to skip this test on a machine without Slurm.\n"
            )
        }
    };
    log(t0, "cluster up");

    // 1. The whole campaign as a job array of 4 shards plus the merge job.
    let out1 = scratch.join("p1");
    let (array, merge) = submitted(&cluster.adcs_mc(
        &bin,
        &[
            "slurm",
            campaign,
            "--out",
            out1.to_str().unwrap(),
            "--shards",
            "4",
            "--time",
            "10:00",
            "--submit",
        ],
    ));
    log(t0, &format!("submitted array {array} and merge {merge}"));
    cluster.wait_ended(&[array.clone(), merge.clone()], t0);
    let tasks = cluster.states(&array);
    assert_eq!(tasks.len() as u64, SHARDS, "{tasks:?}");
    for (k, state, exit) in &tasks {
        assert!(
            state == "COMPLETED" && exit == "0:0",
            "task {k:?}: {state} {exit}\n{}",
            cluster.logs()
        );
    }
    let m = cluster.states(&merge);
    assert_eq!(
        (m[0].1.as_str(), m[0].2.as_str()),
        ("COMPLETED", "0:0"),
        "merge job"
    );
    same_table(&out1.join("runs.parquet"), &direct.join("runs.parquet"));
    let (s1, s0) = (
        read_frame(&out1.join("summary.parquet")).unwrap(),
        read_frame(&direct.join("summary.parquet")).unwrap(),
    );
    frames_identical(&s1, &s0).unwrap();
    let man = read_json(&out1.join("manifest.json")).unwrap();
    assert_eq!(man["merged_from"].as_array().map(|a| a.len()), Some(4));
    assert!(
        std::fs::read_to_string(out1.join("robustness.md"))
            .unwrap()
            .contains("**PASSED**")
    );
    log(
        t0,
        "phase 1: merged runs.parquet equals the direct run, row for row",
    );

    // 2. Again, with task 1 cancelled mid-run (after it started its shard, before the
    // shard's only chunk is done). If the task happens to finish before scancel lands,
    // the submission is cancelled and tried again.
    let mut attempt = 0;
    let (out2, array2, merge2) = loop {
        attempt += 1;
        assert!(
            attempt <= 3,
            "three times task 1 finished before it could be cancelled"
        );
        let out2 = scratch.join(format!("p2-{attempt}"));
        let (array2, merge2) = submitted(&cluster.adcs_mc(
            &bin,
            &[
                "slurm",
                campaign,
                "--out",
                out2.to_str().unwrap(),
                "--shards",
                "4",
                "--time",
                "10:00",
                "--submit",
            ],
        ));
        let m1 = out2.join("shards/1/manifest.json");
        let start = Instant::now();
        loop {
            if read_json(&m1).is_some() {
                break;
            }
            assert!(
                start.elapsed() < JOBS_LIMIT,
                "task 1 did not start in {JOBS_LIMIT:?}\n{}",
                cluster.logs()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        let started = start.elapsed().as_secs_f64();
        let task1 = format!("{array2}_1");
        let o = cluster.client(&["scancel", &task1]);
        assert!(o.status.success(), "scancel {task1}: {}", text(&o));
        log(
            t0,
            &format!(
                "task {task1} started its shard {started:.2} s after submission; cancelled it ({:.2} s)",
                start.elapsed().as_secs_f64()
            ),
        );
        cluster.wait_ended(&[array2.clone(), merge2.clone()], t0);
        let complete = read_json(&m1)
            .map(|m| m["complete"] == serde_json::json!(true))
            .unwrap_or(false);
        if complete {
            log(
                t0,
                "task 1 had finished before scancel landed: trying again",
            );
            continue;
        }
        break (out2, array2, merge2);
    };
    let tasks = cluster.states(&array2);
    for (k, state, _) in &tasks {
        let want = if *k == Some(1) {
            "CANCELLED"
        } else {
            "COMPLETED"
        };
        assert_eq!(state, want, "task {k:?}");
    }
    // The merge job ran after every task had ended and refused, naming the shard.
    let m = cluster.states(&merge2);
    assert_eq!(
        (m[0].1.as_str(), m[0].2.as_str()),
        ("FAILED", "2:0"),
        "the merge job with a cancelled shard"
    );
    let merge_log =
        std::fs::read_to_string(out2.join(format!("slurm/logs/merge-job-{merge2}.out"))).unwrap();
    assert!(
        merge_log.contains("shard 1/4") && merge_log.contains("is unfinished"),
        "merge log:\n{merge_log}"
    );
    assert!(
        !out2.join("runs.parquet").exists(),
        "a refused merge wrote runs.parquet"
    );
    log(
        t0,
        "phase 2: the merge job refused the unfinished shard 1/4",
    );

    // Task 1 resubmitted on its own (resuming its shard), with a new merge job.
    let (array3, merge3) = submitted(&cluster.adcs_mc(
        &bin,
        &[
            "slurm",
            campaign,
            "--out",
            out2.to_str().unwrap(),
            "--shards",
            "4",
            "--time",
            "10:00",
            "--submit",
            "--tasks",
            "1",
        ],
    ));
    cluster.wait_ended(&[array3.clone(), merge3.clone()], t0);
    let tasks = cluster.states(&array3);
    assert_eq!(tasks.len(), 1, "{tasks:?}");
    assert_eq!(
        (tasks[0].0, tasks[0].1.as_str(), tasks[0].2.as_str()),
        (Some(1), "COMPLETED", "0:0")
    );
    let m = cluster.states(&merge3);
    assert_eq!(
        (m[0].1.as_str(), m[0].2.as_str()),
        ("COMPLETED", "0:0"),
        "the second merge job"
    );
    let shard1 = read_json(&out2.join("shards/1/manifest.json")).unwrap();
    assert_eq!(shard1["complete"], true);
    same_table(&out2.join("runs.parquet"), &direct.join("runs.parquet"));
    log(
        t0,
        "phase 2: task 1 resubmitted; merged runs.parquet equals the direct run again",
    );

    drop(cluster);
    assert!(daemon_pids(&scratch.join("cluster")).is_empty());
    log(t0, "daemons stopped");
    let _ = std::fs::remove_dir_all(&scratch);
}
