//! Progress where there is no terminal, and `adcs-mc status DIR`. A campaign with stderr
//! to a file prints a plain progress line every `--progress-every` seconds while its runs
//! go (read from the file before it ends) and a final line; `--quiet` prints neither; a
//! zero interval is refused naming the flag. `status` says a finished folder is complete,
//! and names the exact command that continues a running or a killed one.
//! `ADCS_MC_TEST_RUN_DELAY_MS` makes each run last long enough for lines to be due.

use crate::robust_support;

use robust_support::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// 48 runs in 16 chunks of 3 (as robust_interrupt's campaign).
const CAMPAIGN: &str = r#"{
  "name": "progress", "seed": 7, "runs_per_point": 24, "chunk_size": 3,
  "base": { "set": { "simulation.duration_s": 600 } },
  "grid": [ { "field": "initial.rate_deg_s", "values": [5, 15] } ],
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" } ]
}"#;
const LIMIT: Duration = Duration::from_secs(120);

fn campaign_file(dir: &Path) -> PathBuf {
    let f = dir.join("progress.json");
    std::fs::write(&f, CAMPAIGN).unwrap();
    f
}

fn progress_lines(err: &str) -> Vec<&str> {
    err.lines()
        .filter(|l| l.starts_with("progress: "))
        .collect()
}

fn status(dir: &Path) -> (Option<i32>, String) {
    let o = adcs(&["status", dir.to_str().unwrap()], &[]);
    assert!(
        o.stderr.is_empty() || o.status.code() != Some(0),
        "{}",
        stderr(&o)
    );
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned() + &stderr(&o),
    )
}

/// stderr to a file: progress lines appear while the campaign runs; `status` meanwhile
/// says it is running, and after a SIGKILL that it is not, with the resume command.
#[test]
fn a_logged_campaign_prints_progress_lines_while_it_runs_and_status_names_the_resume() {
    let dir = scratch("progress_log");
    let f = campaign_file(&dir);
    let out = dir.join("out");
    let log = dir.join("stderr.log");
    let (fs, os) = (f.to_str().unwrap(), out.to_str().unwrap());
    let mut c = Command::new(BIN);
    c.args([
        "run",
        fs,
        "--out",
        os,
        "--threads",
        "2",
        "--progress-every",
        "1",
    ])
    .env("ADCS_MC_TEST_RUN_DELAY_MS", "250")
    .stdout(Stdio::null())
    .stderr(std::fs::File::create(&log).unwrap());
    let mut child = Guard(Some(c.spawn().unwrap()));
    let read = || std::fs::read_to_string(&log).unwrap_or_default();
    wait_until(&mut child, LIMIT, "a progress line in the log", || {
        !progress_lines(&read()).is_empty()
    });
    assert!(
        child.exited().is_none(),
        "the line must be there while the campaign runs:\n{}",
        read()
    );
    let text = read();
    let line = progress_lines(&text)[0];
    for part in ["/48 runs", "failed (", "runs/s", "ETA ", "elapsed "] {
        assert!(line.contains(part), "`{part}` in {line:?}");
    }
    let resume = format!("adcs-mc run {fs} --out {os} --resume");
    let (code, running) = status(&out);
    assert_eq!(code, Some(0), "{running}");
    assert!(
        running.contains("running: another adcs-mc process"),
        "{running}"
    );
    child.kill();
    let (code, killed) = status(&out);
    assert_eq!(code, Some(0), "{killed}");
    assert!(
        killed.contains("interrupted or killed") && killed.contains(&resume),
        "status must name the command that continues it ({resume}):\n{killed}"
    );
    let listed = listed_chunks(&out, 3).len();
    assert!(
        killed.contains(&format!("{listed} of 16 chunks, {} of 48 runs", 3 * listed)),
        "the counts of chunks/finished.json ({listed} chunks):\n{killed}"
    );

    // The resumed campaign ends with its final line; `status` then says it is complete.
    let o = adcs(&["run", fs, "--out", os, "--resume"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.lines().any(|l| l.starts_with("finished: 48/48 runs")),
        "a final line:\n{err}"
    );
    let (code, done) = status(&out);
    assert_eq!(code, Some(0), "{done}");
    assert!(
        done.contains("16 of 16 chunks, 48 of 48 runs done"),
        "{done}"
    );
    assert!(done.contains("complete: results in"), "{done}");
    assert!(!done.contains("--resume"), "nothing to continue:\n{done}");
}

#[test]
fn quiet_prints_no_progress_and_a_zero_interval_is_refused() {
    let dir = scratch("progress_quiet");
    let f = campaign_file(&dir);
    let out = dir.join("out");
    let (fs, os) = (f.to_str().unwrap(), out.to_str().unwrap());
    let delay = [("ADCS_MC_TEST_RUN_DELAY_MS", "60")];
    let o = adcs(
        &[
            "run",
            fs,
            "--out",
            os,
            "--quiet",
            "--progress-every",
            "0.05",
        ],
        &delay,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(progress_lines(&err).is_empty(), "{err}");
    assert!(!err.contains("finished: "), "{err}");

    // The same without --quiet prints them (so the check above can fail).
    let o = adcs(
        &[
            "run",
            fs,
            "--out",
            os,
            "--force",
            "--progress-every",
            "0.05",
        ],
        &delay,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!progress_lines(&stderr(&o)).is_empty(), "{}", stderr(&o));

    for bad in ["0", "-1", "nan"] {
        let fresh = dir.join(format!("bad{bad}"));
        let o = adcs(
            &[
                "run",
                fs,
                "--out",
                fresh.to_str().unwrap(),
                "--progress-every",
                bad,
            ],
            &[],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--progress-every") && err.contains(bad),
            "{err}"
        );
        assert!(!fresh.exists(), "nothing written for {bad}");
    }
}

#[test]
fn status_refuses_a_folder_that_is_not_a_campaign() {
    let dir = scratch("progress_status_foreign");
    std::fs::write(dir.join("notes.txt"), "x").unwrap();
    let (code, err) = status(&dir);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no manifest.json"), "{err}");
    let (code, err) = status(&dir.join("absent"));
    assert_eq!(code, Some(2), "{err}");
}
