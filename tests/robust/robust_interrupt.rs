//! Interruptions: a real `adcs-mc run` process is killed with SIGKILL at many moments
//! (during runs at random times, while a chunk file is half-written, while the list of
//! finished chunks is being replaced, while `runs.parquet`, `summary.parquet`,
//! `robustness.md` and the final manifest are being written), resumed each time, and
//! the final tables must equal an uninterrupted campaign's row for row, bit for bit.
//! Ctrl-C (SIGINT) and SIGTERM must stop cleanly, keep the finished chunks, say how to
//! resume, and exit 130 / 143.
//!
//! The moments "while a file is being written" are made exact with the test-only hook
//! `ADCS_MC_TEST_PAUSE_WRITE` (src/campaign/fsio.rs): the writer stops half-way through
//! the named file (half of its bytes in the synced temporary), creates a marker file and
//! sleeps; the test kills it then. The random moments come from a seeded generator whose
//! seed is printed (`ROBUST_KILL_SEED` repeats them). `ADCS_MC_TEST_RUN_DELAY_MS` makes
//! each (short) run last at least 40 ms so that random kills land mid-campaign.
//!
//! Tolerance: none. Any difference in any cell is a failure.

use crate::robust_support;

use robust_support::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// 48 runs of 600 s in 16 chunks of 3: a signal stops the campaign after the runs in
/// flight (2 threads x a batch of 4), so it must have several batches more than that for a
/// second interruption to leave work undone.
const CAMPAIGN: &str = r#"{
  "name": "interrupt", "seed": 7, "runs_per_point": 24, "chunk_size": 3,
  "base": { "set": { "simulation.duration_s": 600 } },
  "grid": [ { "field": "initial.rate_deg_s", "values": [5, 15] } ],
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" },
                   { "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0, "sigma": 0.003, "op": "add" },
                   { "field": "environment.density_scale", "dist": "log_uniform", "low": 0.5, "high": 2 } ]
}"#;
const CHUNK: u64 = 3;
const RUNS: u64 = 48;
const CHUNKS: u64 = 16;
const DELAY: (&str, &str) = ("ADCS_MC_TEST_RUN_DELAY_MS", "40");
const LIMIT: Duration = Duration::from_secs(120);

fn campaign_file(dir: &Path) -> PathBuf {
    let f = dir.join("interrupt.json");
    std::fs::write(&f, CAMPAIGN).unwrap();
    f
}

/// The uninterrupted campaign (run once per test binary).
fn clean() -> &'static Path {
    static CLEAN: OnceLock<PathBuf> = OnceLock::new();
    CLEAN.get_or_init(|| {
        let dir = scratch("interrupt_clean");
        let f = campaign_file(&dir);
        let out = dir.join("out");
        let o = adcs(&campaign_args(&f, &out, &[]), &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        out
    })
}

fn run_args<'a>(f: &'a str, out: &'a str, resume: bool) -> Vec<&'a str> {
    let mut a = vec!["run", f, "--out", out, "--threads", "2"];
    if resume {
        a.push("--resume");
    }
    a
}

fn temporaries(dir: &Path) -> Vec<(String, u64)> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            (n.starts_with('.') && n.contains(".tmp-"))
                .then(|| (n, e.metadata().map(|m| m.len()).unwrap_or(0)))
        })
        .collect()
}

#[test]
fn killed_at_many_moments_and_resumed_equals_uninterrupted() {
    let clean = clean();
    let dir = scratch("interrupt_kills");
    let f = campaign_file(&dir);
    let out = dir.join("out");
    let (fs, os) = (
        f.to_str().unwrap().to_string(),
        out.to_str().unwrap().to_string(),
    );
    let marker = dir.join("paused");
    let mut rng = Rng::from_env_or_time("ROBUST_KILL_SEED");
    let mut kills: Vec<String> = Vec::new();

    enum When {
        /// Half-way through the write of this file (hook pattern).
        Pause(&'static str),
        /// A random moment after the next chunk is listed (up to this many ms later).
        AfterChunk(u64),
        /// A random moment after the start (up to this many ms).
        AfterStart(u64),
    }
    let plan = [
        When::Pause("chunk-000000003-000000005.parquet"),
        When::AfterChunk(120),
        When::AfterStart(250),
        When::Pause("finished.json"),
        When::Pause("chunk-*"),
        When::Pause("runs.parquet"),
        When::Pause("summary.parquet"),
        When::Pause("robustness.md"),
        When::Pause("manifest.json#2"),
    ];
    for (i, when) in plan.iter().enumerate() {
        let resume = i > 0;
        let listed_before = if resume {
            listed_chunks(&out, CHUNK).len()
        } else {
            0
        };
        let pending = CHUNKS as usize - listed_before;
        let _ = std::fs::remove_file(&marker);
        match when {
            When::Pause(name) => {
                // A chunk (or chunk list) pause needs a chunk still to write.
                if (name.starts_with("chunk-") || *name == "finished.json") && pending == 0 {
                    eprintln!("step {i}: every chunk is finished; no chunk write to interrupt");
                    continue;
                }
                let hook = format!("{name}@{}", marker.display());
                let mut child = Guard::spawn(
                    &run_args(&fs, &os, resume),
                    &[DELAY, ("ADCS_MC_TEST_PAUSE_WRITE", &hook)],
                );
                wait_until(
                    &mut child,
                    LIMIT,
                    &format!("the write of {name} began"),
                    || marker.exists(),
                );
                child.kill();
                let target = name.split('#').next().unwrap();
                let where_ = if target.starts_with("chunk-") || target == "finished.json" {
                    out.join("chunks")
                } else {
                    out.clone()
                };
                let temps = temporaries(&where_);
                assert!(
                    temps.iter().any(|(n, len)| n
                        .starts_with(&format!(".{}", target.trim_end_matches('*')))
                        && *len > 0),
                    "step {i}: killed while writing {name}, but no partly written temporary: {temps:?}"
                );
                if *name == "chunk-000000003-000000005.parquet" {
                    assert!(
                        !out.join("chunks/chunk-000002.parquet").exists(),
                        "the half-written chunk has its final name"
                    );
                }
                if *name == "runs.parquet" {
                    assert!(
                        !out.join("runs.parquet").exists(),
                        "the half-written runs.parquet has its final name"
                    );
                }
                kills.push(format!("while writing {name}"));
            }
            When::AfterChunk(max_ms) => {
                if pending < 2 {
                    continue;
                }
                let mut child = Guard::spawn(&run_args(&fs, &os, resume), &[DELAY]);
                wait_until(&mut child, LIMIT, "a chunk was listed", || {
                    listed_chunks(&out, CHUNK).len() > listed_before
                });
                let ms = rng.range(0, *max_ms);
                std::thread::sleep(Duration::from_millis(ms));
                if child.exited().is_some() {
                    continue;
                }
                child.kill();
                kills.push(format!("{ms} ms after a chunk was listed"));
            }
            When::AfterStart(max_ms) => {
                if pending < 3 {
                    continue;
                }
                let mut child = Guard::spawn(&run_args(&fs, &os, resume), &[DELAY]);
                let ms = rng.range(0, *max_ms);
                std::thread::sleep(Duration::from_millis(ms));
                if child.exited().is_some() {
                    continue;
                }
                child.kill();
                kills.push(format!("{ms} ms after the start"));
            }
        }
        // At every kill: nothing under a final name is partial, the listed chunks hold
        // their runs, and the campaign is not marked complete.
        if out.join("manifest.json").exists() {
            check_invariants(&out, CHUNK, RUNS);
            assert_eq!(
                manifest(&out)["complete"],
                false,
                "step {i}: killed, yet marked complete"
            );
        }
    }
    eprintln!("SIGKILLs: {kills:?}");
    assert!(kills.len() >= 5, "only {} kills: {kills:?}", kills.len());
    assert!(
        kills.iter().any(|k| k.contains("chunk-")),
        "no kill during a chunk write"
    );
    assert!(
        kills.iter().any(|k| k.contains("summary.parquet")),
        "no kill during the summary write"
    );

    let o = adcs(&run_args(&fs, &os, true), &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m = manifest(&out);
    assert_eq!(m["complete"], true);
    assert_eq!(
        m["runs_executed"], 0,
        "the last killed process had finished every chunk"
    );
    assert_eq!(m["results"], manifest(clean)["results"]);
    assert_eq!(listed_chunks(&out, CHUNK), (0..CHUNKS).collect::<Vec<_>>());
    assert!(
        temporaries(&out).is_empty() && temporaries(&out.join("chunks")).is_empty(),
        "temporaries left behind"
    );
    same_table(&out.join("runs.parquet"), &clean.join("runs.parquet"));
    same_table(&out.join("summary.parquet"), &clean.join("summary.parquet"));
}

fn signal(child: &Guard, sig: &str) {
    let st = std::process::Command::new("kill")
        .args(["-s", sig, &child.pid().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -s {sig}");
}

#[test]
fn ctrl_c_and_sigterm_stop_cleanly_and_say_how_to_resume() {
    let clean = clean();
    let dir = scratch("interrupt_sigint");
    let f = campaign_file(&dir);
    let out = dir.join("out");
    let (fs, os) = (
        f.to_str().unwrap().to_string(),
        out.to_str().unwrap().to_string(),
    );
    let resume_cmd = format!("adcs-mc run {fs} --out {os} --resume");

    for (k, (sig, code, name)) in [("INT", 130, "SIGINT (Ctrl-C)"), ("TERM", 143, "SIGTERM")]
        .into_iter()
        .enumerate()
    {
        let before = listed_chunks(&out, CHUNK).len();
        let mut child = Guard::spawn(&run_args(&fs, &os, k > 0), &[DELAY]);
        wait_until(&mut child, LIMIT, "a chunk was listed", || {
            listed_chunks(&out, CHUNK).len() > before
        });
        signal(&child, sig);
        let (status, err) = child.wait();
        assert_eq!(status, Some(code), "{err}");
        assert!(err.contains(&format!("interrupted by {name}")), "{err}");
        assert!(err.contains("are finished and kept in"), "{err}");
        assert!(
            err.contains(&resume_cmd),
            "the message must give the command that resumes:\n{err}"
        );
        let listed = check_invariants(&out, CHUNK, RUNS);
        assert!(
            listed.len() > before && listed.len() < CHUNKS as usize,
            "{sig}: chunks {listed:?}"
        );
        // The message counts what is on disk.
        let saved = format!("{} of {CHUNKS} chunks", listed.len());
        assert!(err.contains(&saved), "expected `{saved}` in:\n{err}");
        assert!(!out.join("runs.parquet").exists());
        assert_eq!(manifest(&out)["complete"], false);
    }
    let o = adcs(&run_args(&fs, &os, true), &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let executed = manifest(&out)["runs_executed"].as_u64().unwrap();
    assert!(
        executed > 0 && executed < RUNS && executed.is_multiple_of(CHUNK),
        "resume ran {executed} runs"
    );
    same_table(&out.join("runs.parquet"), &clean.join("runs.parquet"));
    same_table(&out.join("summary.parquet"), &clean.join("summary.parquet"));
}

/// Two processes on one `--out`: while a campaign runs, a second `run` on the directory
/// (with --resume, with --force, or afresh) and a `merge` into it are refused with exit
/// code 1 and a message that names the directory and what to do; the running campaign
/// finishes unharmed. After it has ended the directory is free again (the lock dies with
/// its process, so a killed campaign never blocks `--resume`: the SIGKILL test above
/// resumes after every kill).
#[test]
fn a_second_process_on_the_same_out_is_refused_while_the_first_runs() {
    let clean = clean();
    let dir = scratch("interrupt_busy");
    let f = campaign_file(&dir);
    let out = dir.join("out");
    let (fs, os) = (
        f.to_str().unwrap().to_string(),
        out.to_str().unwrap().to_string(),
    );
    let mut first = Guard::spawn(&run_args(&fs, &os, false), &[DELAY]);
    wait_until(&mut first, LIMIT, "the manifest was written", || {
        out.join("manifest.json").exists()
    });
    let mut force = run_args(&fs, &os, false);
    force.push("--force");
    let merge = vec!["merge", clean.to_str().unwrap(), "--out", &os];
    for args in [
        run_args(&fs, &os, true),
        force,
        run_args(&fs, &os, false),
        merge,
    ] {
        let o = adcs(&args, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(&format!(
                "{os}: another adcs-mc process is writing this directory"
            )),
            "{args:?}: {err}"
        );
        assert!(err.contains("--resume"), "{err}");
    }
    assert!(
        first.exited().is_none(),
        "the first campaign must still be running for the refusals to mean anything"
    );
    let (status, err) = first.wait();
    assert_eq!(status, Some(0), "{err}");
    same_table(&out.join("runs.parquet"), &clean.join("runs.parquet"));
    same_table(&out.join("summary.parquet"), &clean.join("summary.parquet"));
    let o = adcs(&run_args(&fs, &os, true), &[]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "free again once the first has ended: {}",
        stderr(&o)
    );
}
