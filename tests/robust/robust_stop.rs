//! Prompt stops: Ctrl-C and SIGTERM cut long runs short (the runs in flight are not kept:
//! their chunk stays unfinished for --resume), and a per-run wall-clock limit
//! (`run_timeout_s`, `--run-timeout`) records a run past it as `error` (timed out) and the
//! campaign goes on.
//!
//! The campaign has four runs of 60 s (chunk 0, done in milliseconds) and four of
//! 3e6 s (chunk 1: 3e7 steps each, half a minute or more of wall-clock time on any machine
//! this runs on). The bounds on how long a stop takes (10 s) are a third of that or less:
//! wide enough for a loaded CI machine, narrow enough that a stop that waits for the runs
//! in flight fails.

use crate::robust_support;

use adcs_mc::campaign::tables::{self, col};
use adcs_mc::sim::parquet::read_frame;
use robust_support::*;
use std::path::Path;
use std::time::{Duration, Instant};

const CHUNK: u64 = 4;

fn campaign(dir: &Path, extra: &str) -> String {
    let f = dir.join("stop.json");
    std::fs::write(
        &f,
        format!(
            r#"{{ "name": "stop", "seed": 3, "runs_per_point": 4, "chunk_size": 4{extra},
  "grid": [ {{ "field": "simulation.duration_s", "values": [60, 3000000] }} ] }}"#
        ),
    )
    .unwrap();
    f.to_str().unwrap().to_string()
}

fn signal(pid: u32, sig: &str) {
    let st = std::process::Command::new("kill")
        .args(["-s", sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -s {sig}");
}

#[test]
fn ctrl_c_and_sigterm_stop_long_runs_within_seconds() {
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let dir = scratch(&format!("stop_{sig}"));
        let f = campaign(&dir, "");
        let out = dir.join("out");
        let os = out.to_str().unwrap().to_string();
        let mut child = Guard::spawn(&["run", &f, "--out", &os, "--threads", "2"], &[]);
        wait_until(
            &mut child,
            Duration::from_secs(60),
            "the short chunk was listed",
            || listed_chunks(&out, CHUNK) == [0],
        );
        // The long runs are in flight now (their batch started with the short one).
        std::thread::sleep(Duration::from_millis(200));
        let sent = Instant::now();
        signal(child.pid(), sig);
        let (status, err) = child.wait();
        let took = sent.elapsed();
        assert_eq!(status, Some(code), "{err}");
        assert!(
            took < Duration::from_secs(10),
            "SIG{sig} took {took:?} to stop runs of 3e6 s:\n{err}"
        );
        assert!(err.contains("the runs in flight are not kept"), "{err}");
        assert_eq!(
            err.contains("press Ctrl-C again"),
            sig == "INT",
            "only Ctrl-C is told to press Ctrl-C again:\n{err}"
        );
        assert!(
            err.contains(&format!("adcs-mc run {f} --out {os} --resume")),
            "{err}"
        );
        // Only the short chunk is kept; the cut runs left no chunk behind.
        assert_eq!(check_invariants(&out, CHUNK, 8), vec![0]);
        assert!(!out.join(chunk_file(1, CHUNK, 8)).exists());
        assert_eq!(manifest(&out)["complete"], false);
    }
}

#[test]
fn a_run_past_its_wall_clock_limit_is_an_error_and_the_campaign_goes_on() {
    // The limit from the campaign file and from the command line (which overrides it).
    for (extra, flag) in [(r#", "run_timeout_s": 1"#, None), ("", Some("1"))] {
        let dir = scratch(if flag.is_some() {
            "timeout_flag"
        } else {
            "timeout_key"
        });
        let f = campaign(&dir, extra);
        let out = dir.join("out");
        let os = out.to_str().unwrap().to_string();
        let mut args = vec!["run", f.as_str(), "--out", os.as_str(), "--threads", "2"];
        if let Some(v) = flag {
            args.extend(["--run-timeout", v]);
        }
        let started = Instant::now();
        let o = adcs(&args, &[]);
        let took = started.elapsed();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(
            took < Duration::from_secs(30),
            "the limit did not stop the runs: {took:?}"
        );
        let df = read_frame(&out.join("runs.parquet")).unwrap();
        let status = tables::str_column(&df, col::STATUS).unwrap();
        let reason = tables::str_column(&df, col::REASON).unwrap();
        let dur = tables::f64_column(&df, "duration_s").unwrap();
        for i in 0..4 {
            assert_eq!(status[i], "ok", "run {i}: {}", reason[i]);
            assert_eq!(dur[i], 60.0);
        }
        for i in 4..8 {
            assert_eq!(status[i], "error", "run {i}");
            assert!(
                reason[i].starts_with("timed out: more than 1 s of wall-clock time"),
                "run {i}: {}",
                reason[i]
            );
            // NaN when the limit passed while its environment was being built (before
            // its first step), shorter than the run otherwise.
            assert!(dur[i].is_nan() || dur[i] < 3e6, "run {i} ran {} s", dur[i]);
        }
    }
}

#[test]
fn a_bad_run_timeout_is_refused_before_anything_is_written() {
    let dir = scratch("timeout_bad");
    for (extra, flag, named) in [
        (r#", "run_timeout_s": -1"#, None, "run_timeout_s"),
        (r#", "run_timeout_s": 0"#, None, "run_timeout_s"),
        ("", Some("0"), "--run-timeout 0"),
        ("", Some("inf"), "--run-timeout inf"),
        ("", Some("-3"), "--run-timeout -3"),
    ] {
        let f = campaign(&dir, extra);
        let out = dir.join("out");
        let os = out.to_str().unwrap().to_string();
        let mut args = vec!["run", f.as_str(), "--out", os.as_str()];
        if let Some(v) = flag {
            args.extend(["--run-timeout", v]);
        }
        let o = adcs(&args, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra} {flag:?}: {err}");
        assert!(err.contains(named), "{named} not named in:\n{err}");
        assert!(err.contains("above 0"), "{err}");
        assert!(!out.exists(), "{extra} {flag:?}: {out:?} was written");
    }
}
