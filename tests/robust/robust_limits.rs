//! Issue 30, items 2, 3, 5 and 7, end to end against the real binary: inputs that once
//! overflowed silently, exhausted memory or threads, hung on a FIFO, read /dev/zero,
//! overwrote files that were not the tool's, or were reported under the wrong name. Each
//! must exit with code 2 promptly (a generous bound of a few seconds for a debug binary on
//! a loaded machine: the point is "before any work", not speed), print a message naming
//! what is wrong, and write nothing (the --out path absent, or an existing one unchanged).

use crate::robust_support;

use robust_support::*;
use std::path::Path;
use std::time::{Duration, Instant};

/// How long refusing an input may take: validation only, no run.
const PROMPT: Duration = Duration::from_secs(5);

/// Runs `adcs-mc ARGS` and checks exit 2, `expected` in stderr and promptness.
fn refused<S: AsRef<str>>(args: &[S], expected: &str) -> String {
    let args: Vec<&str> = args.iter().map(AsRef::as_ref).collect();
    let t = Instant::now();
    let o = adcs(&args, &[]);
    let took = t.elapsed();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(expected),
        "{args:?}: expected `{expected}` in {err}"
    );
    assert!(took < PROMPT, "{args:?}: took {took:?}");
    err
}

fn campaign(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn inputs_that_overflowed_silently_are_refused() {
    let dir = scratch("limits_overflow");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let cases = [
        (
            r#"{"seed": 1, "runs_per_point": 4, "base": {"set": {"initial.axis": [1e200, 1e200, 1e200]}}}"#,
            "base: initial.axis = [1e200, 1e200, 1e200]: expected a direction that can be normalised: its squared length is inf",
        ),
        (
            r#"{"seed": 1, "runs_per_point": 4, "dispersions": [{"field": "mission.mode", "dist": "choice", "values": ["detumble", "mission"], "weights": [1e308, 1e308]}]}"#,
            "dispersions[0].weights = [1e+308,1e+308]: expected weights with a finite sum",
        ),
        (
            r#"{"seed": 1, "runs_per_point": 4, "base": {"set": {"sensors.sun_sensor.boresight": [1e-160, 0, 0]}}}"#,
            "base: sensors.sun_sensor.boresight = [1e-160, 0, 0]: expected a direction that can be normalised",
        ),
    ];
    for (i, (text, expected)) in cases.iter().enumerate() {
        let c = campaign(&dir, &format!("c{i}.json"), text);
        refused(&["validate", &c], expected);
        refused(&["run", &c, "--out", o], expected);
        assert!(!out.exists(), "case {i} wrote {o}");
    }
    // The same axis on the command line of `sim`.
    refused(
        &["sim", "--axis", "1e200,1e200,1e200", "--rate-deg-s", "5"],
        "initial.axis = [1e200, 1e200, 1e200]: expected a direction that can be normalised",
    );
}

#[test]
fn work_that_cannot_fit_is_refused_before_it_starts() {
    let dir = scratch("limits_resources");
    let traj = dir.join("h.parquet");
    let t = traj.to_str().unwrap();
    // Histories of 1e7 and 9.9e7 rows (12 and 119 GiB): refused with the estimate, the
    // limit and the fields that shorten them.
    for d in ["1e6", "9.9e6"] {
        let set = format!("simulation.duration_s={d}");
        let err = refused(
            &["sim", "--set", &set, "--sample-s", "0.1", "--out", t],
            "simulation.sample_s = 0.1: expected a time history that fits in memory",
        );
        assert!(
            err.contains("(limit 4.0 GiB)") && err.contains("--sample-s"),
            "{err}"
        );
        assert!(!traj.exists());
    }
    // 1e9 runs in chunks of 4: 2.5e8 chunks.
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let c = campaign(
        &dir,
        "huge.json",
        r#"{"seed": 1, "runs_per_point": 1000000000, "chunk_size": 4}"#,
    );
    refused(
        &["run", &c, "--out", o],
        "chunk_size = 4: expected at most 1000000 chunks in all (1000000000 runs in chunks of 4 make 250000000",
    );
    assert!(!out.exists());
    // Threads.
    let ok = campaign(
        &dir,
        "ok.json",
        r#"{"seed": 1, "runs_per_point": 2, "base": {"set": {"simulation.duration_s": 1}}}"#,
    );
    refused(
        &["run", &ok, "--out", o, "--threads", "100000"],
        "--threads 100000: expected at most 1024 worker threads",
    );
    assert!(!out.exists());
}

#[test]
fn only_regular_files_are_read_as_campaigns_and_scenarios() {
    let dir = scratch("limits_files");
    let fifo = dir.join("fifo.json");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let f = fifo.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    refused(&["validate", f], "not a regular file (it is a FIFO)");
    refused(&["run", f, "--out", o], "not a regular file (it is a FIFO)");
    refused(
        &["sim", "--scenario", f],
        "not a regular file (it is a FIFO)",
    );
    refused(
        &["validate", "/dev/zero"],
        "/dev/zero: not a regular file (it is a character device)",
    );
    refused(
        &["sim", "--scenario", "/dev/zero"],
        "not a regular file (it is a character device)",
    );
    let d = dir.to_str().unwrap();
    refused(&["validate", d], "not a regular file (it is a directory)");
    // A campaign's base scenario file, too.
    let c = campaign(
        &dir,
        "c.json",
        r#"{"seed": 1, "runs_per_point": 2, "base": {"scenario": "fifo.json"}}"#,
    );
    refused(&["validate", &c], "not a regular file (it is a FIFO)");
    // Larger than 16 MiB: refused on its size, before reading.
    let big = dir.join("big.json");
    let file = std::fs::File::create(&big).unwrap();
    file.set_len(17 << 20).unwrap();
    refused(
        &["validate", big.to_str().unwrap()],
        "the file has 17825792 bytes, more than the 16 MiB",
    );
    assert!(!out.exists());
}

/// Runs a tiny campaign into `dir` (8 runs of 1 s).
fn small_campaign(dir: &Path) -> std::path::PathBuf {
    let c = campaign(
        dir,
        "small.json",
        r#"{"seed": 1, "runs_per_point": 4, "chunk_size": 4, "base": {"set": {"simulation.duration_s": 1}}}"#,
    );
    let out = dir.join("camp");
    let r = adcs(&["run", &c, "--out", out.to_str().unwrap()], &[]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    out
}

#[test]
fn histories_overwrite_only_histories_and_nothing_in_a_campaign() {
    let dir = scratch("limits_overwrite");
    let camp = small_campaign(&dir);
    let cd = camp.to_str().unwrap();
    let with_force = |mut a: Vec<String>, force: bool| {
        if force {
            a.push("--force".into());
        }
        a
    };
    let sim = |out: &Path, force: bool| {
        let a = ["sim", "--set", "simulation.duration_s=1", "--out"];
        let mut a: Vec<String> = a.into_iter().map(String::from).collect();
        a.push(out.display().to_string());
        with_force(a, force)
    };
    let rerun = |out: &Path, force: bool| {
        let a = ["rerun", cd, "3", "--out"];
        let mut a: Vec<String> = a.into_iter().map(String::from).collect();
        a.push(out.display().to_string());
        with_force(a, force)
    };
    let run = |a: Vec<String>, expected: &str| refused(&a, expected);
    let ok = |a: Vec<String>| {
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let r = adcs(&a, &[]);
        assert_eq!(r.status.code(), Some(0), "{a:?}: {}", stderr(&r));
    };
    // A file that is not a history: refused, unchanged.
    let victim = dir.join("victim.json");
    std::fs::write(&victim, "{\"precious\": true}").unwrap();
    run(sim(&victim, false), "exists and is not a Parquet file");
    assert_eq!(
        std::fs::read_to_string(&victim).unwrap(),
        "{\"precious\": true}"
    );
    // The campaign's own table: a Parquet file, but not a history; and inside the folder.
    let runs = camp.join("runs.parquet");
    let before = snapshot(&camp);
    run(sim(&runs, false), "not a time history written by adcs-mc");
    run(rerun(&runs, false), "not a time history written by adcs-mc");
    // A new file inside the campaign folder (or below it).
    run(
        rerun(&camp.join("h.parquet"), false),
        "inside the campaign folder",
    );
    run(
        sim(&camp.join("report/h.parquet"), false),
        "inside the campaign folder",
    );
    assert_eq!(snapshot(&camp), before, "the campaign folder changed");
    // A history may replace a history, and --force replaces anything.
    let h = dir.join("h.parquet");
    for force in [false, false, true] {
        ok(sim(&h, force));
    }
    ok(rerun(&h, false));
    ok(sim(&victim, true));
    assert_ne!(std::fs::read(&victim).unwrap(), b"{\"precious\": true}");
}

#[test]
fn messages_name_the_field_set_the_real_size_and_sane_numbers() {
    let dir = scratch("limits_messages");
    // duration_s, not duration_orbits.
    refused(
        &["sim", "--set", "simulation.duration_s=1e9"],
        "simulation.duration_s = 1000000000: expected a run of at most 100000000 steps (this one has 10000000000 steps",
    );
    // The real number of grid points.
    let c = campaign(
        &dir,
        "grid.json",
        r#"{"seed": 1, "runs_per_point": 1, "grid": [
            {"field": "orbit.raan_deg", "from": 0, "to": 9999, "step": 1},
            {"field": "orbit.inclination_deg", "from": 0, "to": 9999, "step": 1},
            {"field": "initial.rate_deg_s", "from": 0, "to": 9999, "step": 1}]}"#,
    );
    refused(
        &["validate", &c],
        "grid = 1000000000000 points (10000 x 10000 x 10000)",
    );
    // A number in its short form, and a long value cut.
    let err = refused(
        &["sim", "--set", "spacecraft.mass_kg=-1e300"],
        "spacecraft.mass_kg = -1e300: expected a positive number",
    );
    assert!(err.len() < 400, "{err}");
    let label = "x".repeat(100_000);
    let c = campaign(
        &dir,
        "label.json",
        &format!(
            r#"{{"seed": 1, "runs_per_point": 1, "grid": [{{"field": "initial.rate_deg_s", "values": [1, 2], "labels": ["a", "{label}"]}}]}}"#
        ),
    );
    let err = refused(&["validate", &c], "... (100002 characters)");
    assert!(err.len() < 1000, "{} bytes of message", err.len());
}

#[test]
fn bad_output_paths_on_the_command_line_exit_2() {
    let dir = scratch("limits_paths");
    let afile = dir.join("afile");
    std::fs::write(&afile, "x").unwrap();
    let below = afile.join("sub");
    let b = below.to_str().unwrap();
    refused(
        &["sim", "--set", "simulation.duration_s=1", "--out", b],
        "afile is not a directory",
    );
    let link = dir.join("dangling");
    std::os::unix::fs::symlink(dir.join("nowhere"), &link).unwrap();
    refused(
        &[
            "sim",
            "--set",
            "simulation.duration_s=1",
            "--out",
            link.to_str().unwrap(),
        ],
        "which does not exist",
    );
    // A campaign file that is a dangling link.
    refused(&["validate", link.to_str().unwrap()], "dangling");
    // Every command's --out.
    let ok = campaign(
        &dir,
        "ok.json",
        r#"{"seed": 1, "runs_per_point": 2, "base": {"set": {"simulation.duration_s": 1}}}"#,
    );
    let l = link.to_str().unwrap();
    refused(&["run", &ok, "--out", b], "afile is not a directory");
    refused(&["run", &ok, "--out", l], "which does not exist");
    refused(&["merge", &ok, "--out", b], "afile is not a directory");
    refused(&["plot", &ok, "--out", b], "afile is not a directory");
    assert_eq!(std::fs::read_to_string(&afile).unwrap(), "x");
    // A file with Parquet's magic at both ends and nothing readable between: a history
    // for `plot`, a campaign's table for `report`.
    let fake = dir.join("fake.parquet");
    std::fs::write(&fake, b"PAR1 not a parquet file at all PAR1").unwrap();
    let plots = dir.join("plots");
    refused(
        &[
            "plot",
            fake.to_str().unwrap(),
            "--out",
            plots.to_str().unwrap(),
        ],
        "fake.parquet: a damaged Parquet file that cannot be read",
    );
    assert!(!plots.exists());
    let camp = small_campaign(&dir);
    std::fs::copy(&fake, camp.join("runs.parquet")).unwrap();
    refused(
        &["report", camp.to_str().unwrap()],
        "runs.parquet: a damaged Parquet file that cannot be read",
    );
    assert!(!camp.join("report").exists());
}
