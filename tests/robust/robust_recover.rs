//! Every interruption is recoverable by the documented command: `run --force` over a
//! finished campaign and `merge` (as the Slurm merge job runs it, with `--force`, and
//! without) are killed (SIGKILL) half-way through each file they write (the test hook
//! `ADCS_MC_TEST_PAUSE_WRITE`, src/fsio.rs), and the same command run again (and, after
//! `run --force`, `run --resume` too) must finish with the tables of an uninterrupted
//! run, a folder that `verify` passes, and nothing of the previous campaign left (its
//! `report/` included). And a campaign of 10^9 chunks starts without per-chunk state.

use crate::robust_support;

use robust_support::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// 16 runs of 200 s in 4 chunks of 4; two rates, so that `fit.json` is written too.
const CAMPAIGN: &str = r#"{
  "name": "recover", "seed": 11, "runs_per_point": 8, "chunk_size": 4,
  "base": { "set": { "simulation.duration_s": 200 } },
  "grid": [ { "field": "initial.rate_deg_s", "values": [0.3, 15] } ],
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" } ]
}"#;
const LIMIT: Duration = Duration::from_secs(120);

/// Every file `run` writes, in its order (`#K`: the K-th write of that name); `merge`
/// writes the same but its chunk list once ([`merge_writes`]).
const WRITES: [&str; 12] = [
    "manifest.json#1",
    "campaign.json",
    "base_scenario.json",
    "chunk-*",
    "finished.json#2",
    "chunk-*#4",
    "runs.parquet",
    "summary.parquet",
    "fit.json",
    "robustness.md",
    "layout.json",
    "manifest.json#2",
];

fn merge_writes() -> Vec<&'static str> {
    WRITES
        .iter()
        .map(|w| {
            if *w == "finished.json#2" {
                "finished.json"
            } else {
                w
            }
        })
        .collect()
}

struct Clean {
    file: PathBuf,
    /// A campaign with another seed: the results `--force` replaces.
    other: PathBuf,
    out: PathBuf,
    shards: [PathBuf; 2],
}

fn ok(args: &[&str]) {
    let o = adcs(args, &[]);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
}

fn clean() -> &'static Clean {
    static CLEAN: OnceLock<Clean> = OnceLock::new();
    CLEAN.get_or_init(|| {
        let dir = scratch("recover_clean");
        let file = dir.join("recover.json");
        std::fs::write(&file, CAMPAIGN).unwrap();
        let other_file = dir.join("other.json");
        std::fs::write(
            &other_file,
            CAMPAIGN.replace("\"seed\": 11", "\"seed\": 12"),
        )
        .unwrap();
        let (out, other) = (dir.join("out"), dir.join("other"));
        ok(&campaign_args(&file, &out, &[]));
        ok(&campaign_args(&other_file, &other, &[]));
        let shards = [1, 2].map(|k| {
            let s = dir.join(format!("shard{k}"));
            ok(&campaign_args(&file, &s, &["--shard", &format!("{k}/2")]));
            s
        });
        Clean {
            file,
            other,
            out,
            shards,
        }
    })
}

fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// Runs `args` with the write of `name` paused and kills it there (SIGKILL). False when
/// the command ended without writing that file (then there was nothing to interrupt).
fn kill_while_writing(args: &[&str], name: &str, marker: &Path) -> bool {
    let _ = std::fs::remove_file(marker);
    let hook = format!("{name}@{}", marker.display());
    let mut child = Guard::spawn(args, &[("ADCS_MC_TEST_PAUSE_WRITE", &hook)]);
    let start = std::time::Instant::now();
    while !marker.exists() {
        if let Some(st) = child.exited() {
            let err = child.stderr_after_exit();
            assert!(st.success(), "{args:?} failed before {name}: {err}");
            return false;
        }
        assert!(
            start.elapsed() < LIMIT,
            "{name}: not reached within {LIMIT:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill();
    true
}

/// The folder holds the uninterrupted tables, verifies, and keeps nothing of before.
fn finished_like_clean(out: &Path, what: &str) {
    let c = clean();
    for t in ["runs.parquet", "summary.parquet"] {
        same_table(&out.join(t), &c.out.join(t));
    }
    assert_eq!(
        std::fs::read(out.join("fit.json")).unwrap(),
        std::fs::read(c.out.join("fit.json")).unwrap(),
        "{what}: fit.json"
    );
    let o = adcs(&["verify", out.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(0), "{what}: {}", stderr(&o));
}

#[test]
fn run_force_killed_at_every_write_is_taken_by_force_and_by_resume() {
    let c = clean();
    let dir = scratch("recover_force");
    let marker = dir.join("paused");
    let mut killed = 0;
    for (k, name) in WRITES.iter().enumerate() {
        // The previous campaign's results, and its report.
        let out = dir.join(format!("out{k}"));
        copy_dir(&c.other, &out);
        std::fs::create_dir_all(out.join("report")).unwrap();
        std::fs::write(out.join("report/index.md"), "the previous campaign").unwrap();
        if !kill_while_writing(&campaign_args(&c.file, &out, &["--force"]), name, &marker) {
            continue;
        }
        killed += 1;
        let again = dir.join(format!("again{k}"));
        copy_dir(&out, &again);
        // The documented commands: --force again, or --resume.
        let o = adcs(&campaign_args(&c.file, &again, &["--force"]), &[]);
        assert_eq!(o.status.code(), Some(0), "{name}: --force: {}", stderr(&o));
        finished_like_clean(&again, &format!("killed in {name}, then --force"));
        assert!(
            !again.join("report").exists(),
            "{name}: the old report is left"
        );
        let o = adcs(&campaign_args(&c.file, &out, &["--resume"]), &[]);
        assert_eq!(o.status.code(), Some(0), "{name}: --resume: {}", stderr(&o));
        finished_like_clean(&out, &format!("killed in {name}, then --resume"));
        assert!(
            !out.join("report").exists(),
            "{name}: the old report is left"
        );
    }
    assert_eq!(killed, WRITES.len(), "every write was interrupted");
}

#[test]
fn merge_killed_at_every_write_is_finished_by_the_same_merge() {
    let c = clean();
    let dir = scratch("recover_merge");
    let marker = dir.join("paused");
    let mut killed = 0;
    let writes = merge_writes();
    for (k, name) in writes.iter().enumerate() {
        // The layout of `adcs-mc slurm`: the job scripts and the shards inside DIR.
        let out = dir.join(format!("job{k}"));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(out.join("slurm")).unwrap();
        std::fs::write(out.join("slurm/merge.sbatch"), "#!/bin/bash\n").unwrap();
        let shards: Vec<PathBuf> = (1..=2).map(|i| out.join(format!("shards/{i}"))).collect();
        for (s, from) in shards.iter().zip(&c.shards) {
            copy_dir(from, s);
        }
        let mut args = vec!["merge"];
        args.extend(shards.iter().map(|s| s.to_str().unwrap()));
        args.extend(["--out", out.to_str().unwrap()]);
        // As merge.sbatch runs it (--force), and without.
        if k % 2 == 0 {
            args.push("--force");
        }
        if !kill_while_writing(&args, name, &marker) {
            continue;
        }
        killed += 1;
        let o = adcs(&args, &[]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "killed in {name}, the same merge {args:?}: {}",
            stderr(&o)
        );
        finished_like_clean(&out, &format!("merge killed in {name}, then again"));
        assert!(out.join("slurm/merge.sbatch").exists() && shards[1].join("runs.parquet").exists());
    }
    assert_eq!(killed, writes.len(), "every write was interrupted");
}

/// Resident memory (kB) of a campaign of `runs` runs in chunks of 1 000 once its first
/// three chunks are listed (it is killed then).
fn resident_after_three_chunks(name: &str, runs: u64) -> u64 {
    let dir = scratch(name);
    let f = dir.join("big.json");
    std::fs::write(
        &f,
        format!(
            r#"{{ "name": "big", "seed": 1, "runs_per_point": {runs}, "chunk_size": 1000,
             "base": {{ "set": {{ "simulation.duration_s": 20 }} }},
             "grid": [ {{ "field": "initial.rate_deg_s", "values": [5] }} ] }}"#
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let mut child = Guard::spawn(
        &[
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ],
        &[],
    );
    wait_until(&mut child, LIMIT, "three chunks were listed", || {
        listed_chunks(&out, 1000).len() >= 3
    });
    let status = std::fs::read_to_string(format!("/proc/{}/status", child.pid())).unwrap();
    let rss_kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS in /proc/PID/status");
    child.kill();
    rss_kb
}

/// The bookkeeping of a campaign grows with its finished chunks, not with its size: the
/// largest campaign allowed, 10^9 runs in 10^6 chunks (the limit on chunks), holds no
/// more once its first chunks are written than one of 10^6 runs in 10^3 chunks. At the
/// 48 bytes a chunk it once held up front it would hold 48 MB more; the bound (16 MB) is
/// a third of that, generous against the allocator. (The same binary and allocator run
/// both, so the difference is the chunks' state alone.)
#[test]
fn a_campaign_of_a_million_chunks_starts_without_per_chunk_state() {
    let small = resident_after_three_chunks("recover_thousand", 1_000_000);
    let big = resident_after_three_chunks("recover_million", 1_000_000_000);
    assert!(
        big < small + 16 * 1024,
        "{} MB resident after the first chunks of 10^6, {} MB of 10^3",
        big / 1024,
        small / 1024
    );
}
