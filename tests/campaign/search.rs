//! `adcs-mc search` end to end through the binary: the answer and its files, the same
//! bit for bit with one or two threads and after failed writes and `--resume`, `rerun`
//! of a searched run, and bad input refused before anything is written.
//!
//! Tolerances: none; the search is deterministic, so tables and search.json are compared
//! byte for byte.

use crate::robust_support;

use robust_support::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn campaign() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("campaigns/critical_rate.json")
        .display()
        .to_string()
}

/// A search of two batches (32 runs) for x_0.9 into `out`.
fn search(out: &Path, threads: &str, extra: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let c = campaign();
    let os = out.to_str().unwrap().to_string();
    let mut a = vec![
        "search",
        c.as_str(),
        "--out",
        os.as_str(),
        "--reliability",
        "0.9",
        "--budget",
        "32",
        "--threads",
        threads,
    ];
    a.extend_from_slice(extra);
    adcs(&a, env)
}

fn search_json(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("search.json")).unwrap()).unwrap()
}

#[test]
fn a_search_answers_the_same_whatever_the_threads_and_interruptions() {
    let dir = scratch("search_threads");
    let one: PathBuf = dir.join("one");
    let o = search(&one, "1", &[], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let answer: Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    for k in [
        "field",
        "reliability",
        "confidence",
        "estimate",
        "lower_bound",
        "runs",
        "batches",
        "converged",
        "link",
        "assumption_free",
    ] {
        assert!(answer.get(k).is_some(), "{k} missing from {answer}");
    }
    assert_eq!(answer["field"], "initial.rate_deg_s");
    assert_eq!(answer["runs"], 32);
    assert_eq!(answer["batches"], 2);
    assert_eq!(answer["status"], "budget_spent");
    assert_eq!(answer["converged"], false);
    let sj = search_json(&one);
    assert_eq!(sj["history"].as_array().unwrap().len(), 2);
    // The efficiency: against the campaign's own grid (5 to 45 in steps of 2.5), and
    // the c-optimal design, which no design over the lattice, the search's included,
    // can beat (Elfving): optimal_runs <= runs and <= grid_runs, whatever the outcomes.
    let e = &sj["efficiency"];
    assert_eq!(e["grid"].as_array().map(Vec::len), Some(17), "{e}");
    let (g, o) = (
        e["grid_runs"].as_f64().unwrap(),
        e["optimal_runs"].as_f64().unwrap(),
    );
    assert!(o > 0.0 && o <= 32.0 && o <= g, "{e}");
    assert_eq!(answer["efficiency"], sj["efficiency"]);
    assert_eq!(sj["history"][0]["phase"], "spread");
    // The first batch spreads over the campaign's grid range, 5 to 45 deg/s.
    let first: Vec<f64> = sj["history"][0]["rates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(first.first(), Some(&5.0));
    assert_eq!(first.last(), Some(&45.0));
    // The tables hold each run's batch and rate, as search.json places them.
    let df = adcs_mc::sim::parquet::read_frame(&one.join("runs.parquet")).unwrap();
    let batch = adcs_mc::campaign::tables::u64_column(&df, "batch").unwrap();
    let rate = adcs_mc::campaign::tables::f64_column(&df, "initial_rate_deg_s").unwrap();
    assert_eq!(batch.len(), 32);
    assert!(batch[..16].iter().all(|b| *b == 0) && batch[16..].iter().all(|b| *b == 1));
    assert_eq!(&rate[..16], &first[..]);
    assert!(one.join("summary.parquet").exists() && one.join("robustness.md").exists());

    let two = dir.join("two");
    let o = search(&two, "2", &[], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    same_table(&one.join("runs.parquet"), &two.join("runs.parquet"));
    same_table(&one.join("summary.parquet"), &two.join("summary.parquet"));
    assert_eq!(search_json(&one), search_json(&two));

    // A write of the chunk list fails part-way at several moments; --resume ends the same.
    for k in [1, 2, 3] {
        let out = dir.join(format!("failed_{k}"));
        let hook = format!("finished.json#{k}:EIO");
        let o = search(&out, "2", &[], &[("ADCS_MC_TEST_FAIL_WRITE", &hook)]);
        assert_ne!(o.status.code(), Some(0), "k {k}: the write did not fail");
        let o = search(&out, "2", &["--resume"], &[]);
        assert_eq!(o.status.code(), Some(0), "k {k}: {}", stderr(&o));
        same_table(&one.join("runs.parquet"), &out.join("runs.parquet"));
        assert_eq!(search_json(&one), search_json(&out), "k {k}");
    }

    // rerun rebuilds a run of the second batch at its searched rate, bit for bit.
    let os = one.to_str().unwrap().to_string();
    let traj = dir.join("run20.parquet");
    let o = adcs(&["rerun", &os, "20", "--out", traj.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("identical")
            || stderr(&o).contains("identical"),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
}

/// `merge` of a search directory gives the same tables and search.json, and `rerun`
/// works on the merged directory.
#[test]
fn a_search_directory_merges_and_reruns() {
    let dir = scratch("search_merge");
    let one = dir.join("one");
    let o = search(&one, "2", &[], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let merged = dir.join("merged");
    let (os, ms) = (one.to_str().unwrap(), merged.to_str().unwrap());
    let o = adcs(&["merge", os, "--out", ms], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    same_table(&one.join("runs.parquet"), &merged.join("runs.parquet"));
    same_table(
        &one.join("summary.parquet"),
        &merged.join("summary.parquet"),
    );
    assert_eq!(search_json(&one), search_json(&merged));
    assert_eq!(manifest(&merged)["search"], manifest(&one)["search"]);
    let traj = dir.join("run25.parquet");
    let o = adcs(&["rerun", ms, "25", "--out", traj.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn bad_search_input_is_refused_before_anything_is_written() {
    let dir = scratch("search_bad_input");
    let c = campaign();
    let cases: [(&[&str], &str); 6] = [
        (&["--reliability", "1.5"], "--reliability 1.5"),
        (&["--reliability", "0"], "--reliability 0"),
        (
            &[
                "--reliability",
                "0.9",
                "--field",
                "spacecraft.inertia_kg_m2",
            ],
            "numeric scalar",
        ),
        (
            &["--reliability", "0.9", "--from", "30", "--to", "10"],
            "non-empty range",
        ),
        (
            &["--reliability", "0.9", "--budget", "8"],
            "at least one batch",
        ),
        (
            &["--reliability", "0.9", "--field", "orbit.true_anomaly_deg"],
            "disperses it",
        ),
    ];
    for (k, (args, want)) in cases.iter().enumerate() {
        let out = dir.join(format!("case_{k}"));
        let os = out.to_str().unwrap().to_string();
        let mut a = vec!["search", c.as_str(), "--out", os.as_str()];
        a.extend_from_slice(args);
        let o = adcs(&a, &[]);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

/// A search killed (SIGKILL) in the middle of a batch and again in the next one, and
/// resumed each time, ends with the same files as one that was never interrupted.
#[test]
fn a_killed_search_resumed_equals_an_uninterrupted_one() {
    use std::time::Duration;
    let dir = scratch("search_kill");
    let c = campaign();
    let whole = dir.join("whole");
    let ws = whole.to_str().unwrap().to_string();
    let out = dir.join("killed");
    let os = out.to_str().unwrap().to_string();
    let args_for = |o: &str, resume: bool| {
        let mut a = vec![
            "search",
            c.as_str(),
            "--out",
            o,
            "--reliability",
            "0.9",
            "--budget",
            "48",
            "--threads",
            "2",
        ];
        if resume {
            a.push("--resume");
        }
        a.into_iter().map(String::from).collect::<Vec<String>>()
    };
    let args = |resume: bool| args_for(&os, resume);
    let o = adcs(
        &args_for(&ws, false)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Chunks of 8 runs, batches of two chunks: kill after 3 chunks (inside the second
    // batch) and after 5 (inside the third).
    for (k, chunks) in [(0, 3), (1, 5)] {
        let a = args(k > 0);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let mut child = Guard::spawn(&a, &[("ADCS_MC_TEST_RUN_DELAY_MS", "20")]);
        wait_until(
            &mut child,
            Duration::from_secs(300),
            "chunks to finish",
            || listed_chunks(&out, 8).len() >= chunks,
        );
        child.kill();
        assert_eq!(
            manifest(&out)["complete"],
            false,
            "kill {k}: marked complete"
        );
    }
    let a = args(true);
    let o = adcs(&a.iter().map(String::as_str).collect::<Vec<_>>(), &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    same_table(&whole.join("runs.parquet"), &out.join("runs.parquet"));
    same_table(&whole.join("summary.parquet"), &out.join("summary.parquet"));
    assert_eq!(search_json(&whole), search_json(&out));
}
