//! Shards and merge as a cluster uses them, and `adcs-mc slurm` without a cluster: the
//! union of N shards equals the unsharded campaign row for row for any N (more shards
//! than runs included) and any merge order; merge refuses foreign, missing and unfinished
//! shards, naming them; the generated scripts run as plain bash (as GNU parallel or any
//! batch system would run them) and `--submit` calls sbatch as documented (a stand-in
//! sbatch records its arguments). The real Slurm cluster is tests/slurm/slurm_cluster.rs.

use adcs_mc::campaign::runner::{self, RunOptions, Shard};
use adcs_mc::campaign::spec::Campaign;
use adcs_mc::campaign::tables::frames_identical;
use adcs_mc::sim::parquet::read_frame;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("slurm_scripts")
        .join(name);
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    p
}

/// 7 runs of 60 s in chunks of `cs`, with dispersions.
fn tiny(cs: u64) -> String {
    format!(
        r#"{{
  "name": "tiny", "seed": 7,
  "base": {{ "set": {{ "simulation.duration_s": 60 }} }},
  "grid": [ {{ "field": "initial.rate_deg_s", "values": [5, 10, 15, 20, 25, 30, 35] }} ],
  "runs_per_point": 1,
  "chunk_size": {cs},
  "dispersions": [
    {{ "field": "initial.axis", "dist": "unit_vector" }},
    {{ "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0, "sigma": 0.003, "op": "add" }}
  ]
}}"#
    )
}

fn run(text: &str, out: &Path, shard: Option<Shard>) -> runner::Finished {
    let c = Campaign::from_json_str(text, Path::new("."), "tiny", None).unwrap();
    runner::run_campaign(
        c,
        "tiny.json",
        text,
        out,
        &RunOptions {
            threads: Some(1),
            shard,
            ..Default::default()
        },
    )
    .unwrap()
}

fn same_table(a: &Path, b: &Path) {
    let (fa, fb) = (read_frame(a).unwrap(), read_frame(b).unwrap());
    if let Err(e) = frames_identical(&fa, &fb) {
        panic!("{} vs {}: {e}", a.display(), b.display());
    }
}

fn set_manifest(dir: &Path, key: &str, value: serde_json::Value) {
    let p = dir.join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    m[key] = value;
    std::fs::write(&p, serde_json::to_string_pretty(&m).unwrap()).unwrap();
}

#[test]
fn union_of_n_shards_equals_the_unsharded_campaign_for_any_n_and_order() {
    for cs in [1u64, 3] {
        let text = tiny(cs);
        let full = tmp(&format!("full_{cs}"));
        run(&text, &full, None);
        assert_eq!(read_frame(&full.join("runs.parquet")).unwrap().height(), 7);
        // 7 runs: N = 1 to 9, so 8 and 9 shards are more than the runs: the extra
        // shards are empty, and every other holds floor(7/N) or one more runs.
        for n in 1..=9u64 {
            let mut dirs = Vec::new();
            let mut rows = 0;
            for k in 1..=n {
                let d = tmp(&format!("c{cs}_n{n}_k{k}"));
                let f = run(&text, &d, Some(Shard { index: k, count: n }));
                assert!(f.verdict.is_none() || n == 1);
                let h = read_frame(&d.join("runs.parquet")).unwrap().height();
                assert!(
                    h as u64 == 7 / n || h as u64 == 7 / n + 1,
                    "chunks of {cs}, shard {k}/{n}: {h} runs"
                );
                rows += h;
                dirs.push(d);
            }
            assert_eq!(rows, 7, "chunks of {cs}, {n} shards");
            // Merged in reverse and in a shuffled order: the same table as unsharded.
            dirs.reverse();
            let k = dirs.len();
            dirs.rotate_left(k / 2);
            let merged = tmp(&format!("c{cs}_n{n}_merged"));
            let f = runner::merge(&dirs, &merged, false).unwrap();
            assert_eq!(f.points.len(), 7);
            same_table(&full.join("runs.parquet"), &merged.join("runs.parquet"));
            same_table(
                &full.join("summary.parquet"),
                &merged.join("summary.parquet"),
            );
            for file in [
                "robustness.md",
                "manifest.json",
                "campaign.json",
                "base_scenario.json",
            ] {
                assert!(
                    merged.join(file).is_file(),
                    "chunks of {cs}, {n} shards: no {file}"
                );
            }
        }
    }
}

#[test]
fn merge_refuses_foreign_missing_and_unfinished_shards_and_names_them() {
    let text = tiny(1);
    let dirs: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let d = tmp(&format!("refuse_{k}"));
            run(&text, &d, Some(Shard { index: k, count: 3 }));
            d
        })
        .collect();
    let out = tmp("refuse_out");
    runner::merge(&dirs, &out, false).unwrap();

    // A missing shard: named, with the command that makes it.
    let e = runner::merge(
        &[dirs[0].clone(), dirs[1].clone()],
        &tmp("refuse_missing"),
        false,
    )
    .unwrap_err()
    .to_string();
    // 7 runs in 3 shards: runs 0-1, 2-3, 4-6.
    assert!(e.contains("3 of 7 runs are missing: runs 4-6"), "{e}");
    assert!(e.contains("shard 3/3 is missing: no directory given for it (runs 4-6); run it: adcs-mc run tiny.json --shard 3/3"), "{e}");

    // An unfinished shard (its run never completed): named, with the resume command,
    // even though its chunks are there.
    set_manifest(&dirs[1], "complete", serde_json::json!(false));
    let e = runner::merge(&dirs, &tmp("refuse_unfinished"), false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!(
            "shard 2/3 ({}) is unfinished: 2 of 2 chunks done",
            dirs[1].display()
        )),
        "{e}"
    );
    assert!(
        e.contains("--shard 2/3 --out") && e.contains("--resume"),
        "{e}"
    );
    set_manifest(&dirs[1], "complete", serde_json::json!(true));

    // A shard of another tool version, another seed, another campaign file.
    let other_version = tmp("refuse_version");
    run(&text, &other_version, Some(Shard { index: 3, count: 3 }));
    set_manifest(&other_version, "tool_version", serde_json::json!("0.0.1"));
    let e = runner::merge(
        &[dirs[0].clone(), dirs[1].clone(), other_version],
        &tmp("refuse_v"),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("a different campaign")
            && (e.contains("tool_version") || e.contains("tool version")),
        "{e}"
    );

    let other_seed = tmp("refuse_seed");
    run(
        &text.replace("\"seed\": 7", "\"seed\": 8"),
        &other_seed,
        Some(Shard { index: 3, count: 3 }),
    );
    let e = runner::merge(
        &[dirs[0].clone(), dirs[1].clone(), other_seed],
        &tmp("refuse_s"),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("a different campaign"), "{e}");

    let other_text = tmp("refuse_text");
    run(
        &text.replace(
            "\"name\": \"tiny\"",
            "\"name\": \"tiny\", \"description\": \"edited\"",
        ),
        &other_text,
        Some(Shard { index: 3, count: 3 }),
    );
    let e = runner::merge(
        &[other_text, dirs[0].clone(), dirs[1].clone()],
        &tmp("refuse_t"),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("a different campaign")
            && (e.contains("campaign_sha256") || e.contains("campaign file")),
        "{e}"
    );

    // The same shard twice.
    let e = runner::merge(
        &[
            dirs[0].clone(),
            dirs[0].clone(),
            dirs[1].clone(),
            dirs[2].clone(),
        ],
        &tmp("refuse_twice"),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("is in both"), "{e}");
}

/// This build's binary under a private name: the scripts embed the path of the binary
/// that wrote them, and the shared target directory may get another build of adcs-mc
/// while the test runs (a hard link keeps this one; a copy if linking fails).
fn bin() -> &'static str {
    static BIN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    BIN.get_or_init(|| {
        let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("slurm_scripts");
        // Copies of earlier runs whose process is gone.
        for e in std::fs::read_dir(&root).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(pid) = name.strip_prefix("bin-")
                && !Path::new(&format!("/proc/{pid}")).exists()
            {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
        let dir = root.join(format!("bin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("adcs-mc");
        let _ = std::fs::remove_file(&p);
        if std::fs::hard_link(env!("CARGO_BIN_EXE_adcs-mc"), &p).is_err() {
            std::fs::copy(env!("CARGO_BIN_EXE_adcs-mc"), &p).unwrap();
        }
        let help = Command::new(&p).args(["slurm", "--help"]).output().unwrap();
        assert!(
            help.status.success(),
            "{} has no `slurm` subcommand: another build replaced it; run the test again",
            env!("CARGO_BIN_EXE_adcs-mc")
        );
        p.to_str().unwrap().to_string()
    })
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

#[test]
fn generated_scripts_run_as_plain_bash_and_merge_to_the_unsharded_table() {
    let dir = tmp("bash");
    let campaign = dir.join("tiny.json");
    write(&campaign, &tiny(2));
    let out = dir.join("out");
    let o = Command::new(bin())
        .args([
            "slurm",
            campaign.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shards",
            "8",
            "--cpus-per-task",
            "2",
        ])
        .args(["--partition", "batch", "--time", "0:30:00"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // 7 runs, 8 shards: one task (shard 1, runs 0..0) has nothing to do, and says so.
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("1 task(s) will have no run to do"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let array = std::fs::read_to_string(out.join("slurm/campaign.sbatch")).unwrap();
    let merge = std::fs::read_to_string(out.join("slurm/merge.sbatch")).unwrap();
    let abs_out = out.canonicalize().unwrap();
    for want in [
        "#SBATCH --array=1-8",
        "each task runs 0 to 1 runs",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --partition=batch",
        "#SBATCH --time=0:30:00",
        &format!(
            "#SBATCH --output={}/slurm/logs/task-%a-job-%A.out",
            abs_out.display()
        ),
        &format!(
            "--shard \"$K/8\" --out {}/shards/\"$K\" --threads 2 --resume",
            abs_out.display()
        ),
    ] {
        assert!(array.contains(want), "no {want:?} in\n{array}");
    }
    for want in [
        "#SBATCH --cpus-per-task=1",
        &format!(
            "merge \"${{shards[@]}}\" --out {} --force",
            abs_out.display()
        ),
    ] {
        assert!(merge.contains(want), "no {want:?} in\n{merge}");
    }
    assert!(out.join("slurm/logs").is_dir() && out.join("shards").is_dir());

    // The merge before any task ran: refused, exit code 2.
    let m = Command::new("bash")
        .arg(out.join("slurm/merge.sbatch"))
        .output()
        .unwrap();
    assert_eq!(
        m.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&m.stderr)
    );
    assert!(String::from_utf8_lossy(&m.stderr).contains("no task of the array has started"));

    // Tasks 8, 5, 3, 1, 4, 6 and 7 as Slurm (or GNU parallel) would run them; task 2 not
    // yet: the merge names it.
    let task = |k: u64| {
        Command::new("bash")
            .arg(out.join("slurm/campaign.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .output()
            .unwrap()
    };
    for k in [8, 5, 3, 1, 4, 6, 7] {
        let t = task(k);
        assert_eq!(
            t.status.code(),
            Some(0),
            "task {k}: {}",
            String::from_utf8_lossy(&t.stderr)
        );
    }
    let m = Command::new("bash")
        .arg(out.join("slurm/merge.sbatch"))
        .output()
        .unwrap();
    assert_eq!(m.status.code(), Some(2));
    let err = String::from_utf8_lossy(&m.stderr);
    assert!(
        err.contains("shard 2/8 is missing: no directory given for it (run 0)"),
        "{err}"
    );
    let t = task(2);
    assert_eq!(
        t.status.code(),
        Some(0),
        "task 2: {}",
        String::from_utf8_lossy(&t.stderr)
    );
    // A task run again resumes (nothing to do) and succeeds.
    let t = task(3);
    assert_eq!(
        t.status.code(),
        Some(0),
        "task 3 again: {}",
        String::from_utf8_lossy(&t.stderr)
    );
    let m = Command::new("bash")
        .arg(out.join("slurm/merge.sbatch"))
        .output()
        .unwrap();
    assert_eq!(
        m.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&m.stderr)
    );
    let full = dir.join("full");
    let o = Command::new(bin())
        .args([
            "run",
            campaign.to_str().unwrap(),
            "--out",
            full.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    same_table(&full.join("runs.parquet"), &out.join("runs.parquet"));
    same_table(&full.join("summary.parquet"), &out.join("summary.parquet"));

    // An edited campaign file fails the task before it runs anything.
    write(&campaign, &tiny(2).replace("\"seed\": 7", "\"seed\": 9"));
    let t = task(1);
    assert_eq!(t.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&t.stderr)
            .contains("changed since adcs-mc slurm wrote this script")
    );
}

#[test]
fn submit_calls_sbatch_for_the_array_then_an_afterany_merge() {
    let dir = tmp("submit");
    let campaign = dir.join("tiny.json");
    write(&campaign, &tiny(1));
    // A stand-in sbatch: records its arguments, prints job ids 101, 102, ... as
    // `sbatch --parsable` does ("ID;CLUSTER" on a multi-cluster site).
    let log = dir.join("sbatch.log");
    let fake = dir.join("fake-sbatch");
    write(
        &fake,
        &format!(
            "#!/bin/bash\necho \"$*\" >> '{log}'\nn=$(wc -l < '{log}')\necho \"$((100 + n));cluster\"\n",
            log = log.display()
        ),
    );
    Command::new("chmod")
        .args(["+x", fake.to_str().unwrap()])
        .status()
        .unwrap();
    let out = dir.join("out");
    let slurm = |extra: &[&str]| {
        Command::new(bin())
            .args([
                "slurm",
                campaign.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--shards",
                "4",
            ])
            .args(extra)
            .env("ADCS_MC_SBATCH", &fake)
            .output()
            .unwrap()
    };
    let o = slurm(&["--submit"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("array job: 101 (tasks 1-4 of 4)"),
        "{stdout}"
    );
    assert!(stdout.contains("merge job: 102"), "{stdout}");
    // Resubmitting tasks 2 and 4: the array with only those, and a new merge after them.
    let o = slurm(&["--submit", "--tasks", "4,2"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("array job: 103 (tasks 2,4 of 4)"));
    let calls: Vec<String> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    let abs = out.canonicalize().unwrap();
    assert_eq!(
        calls,
        vec![
            format!(
                "--parsable --array=1-4 {}/slurm/campaign.sbatch",
                abs.display()
            ),
            format!(
                "--parsable --dependency=afterany:101 {}/slurm/merge.sbatch",
                abs.display()
            ),
            format!(
                "--parsable --array=2,4 {}/slurm/campaign.sbatch",
                abs.display()
            ),
            format!(
                "--parsable --dependency=afterany:103 {}/slurm/merge.sbatch",
                abs.display()
            ),
        ]
    );
    // Bad input: exit code 2 and nothing submitted.
    for (args, msg) in [
        (
            vec!["--submit", "--tasks", "5"],
            "tasks are numbered 1 to 4",
        ),
        (vec!["--time", "1 day"], "--time \"1 day\""),
        (vec!["--tasks", "1"], "--submit"),
    ] {
        let o = slurm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(msg),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let o = Command::new(bin())
        .args([
            "slurm",
            campaign.to_str().unwrap(),
            "--out",
            dir.join("a b").to_str().unwrap(),
            "--shards",
            "2",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot carry a path with spaces"));
    let o = Command::new(bin())
        .args([
            "slurm",
            campaign.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shards",
            "0",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&log).unwrap().lines().count(), 4);
    // A failing sbatch: its message, exit code 1.
    let o = Command::new(bin())
        .args([
            "slurm",
            campaign.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shards",
            "4",
            "--submit",
        ])
        .env("ADCS_MC_SBATCH", "/bin/false")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
}

/// The cluster settings: account, QoS, memory, time limit and pass-through options in
/// both scripts, the array throttle `%N` in the array script and in a submission; a bad
/// value is refused with exit code 2 naming its flag, and nothing is written.
#[test]
fn cluster_settings_go_into_the_scripts_and_bad_values_are_refused() {
    let dir = tmp("settings");
    let campaign = dir.join("tiny.json");
    write(&campaign, &tiny(1));
    let log = dir.join("sbatch.log");
    let fake = dir.join("fake-sbatch");
    write(
        &fake,
        &format!(
            "#!/bin/bash\necho \"$*\" >> '{log}'\nn=$(wc -l < '{log}')\necho \"$((200 + n))\"\n",
            log = log.display()
        ),
    );
    Command::new("chmod")
        .args(["+x", fake.to_str().unwrap()])
        .status()
        .unwrap();
    let slurm = |out: &Path, extra: &[&str]| {
        Command::new(bin())
            .args([
                "slurm",
                campaign.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--shards",
                "4",
            ])
            .args(extra)
            .env("ADCS_MC_SBATCH", &fake)
            .output()
            .unwrap()
    };
    let out = dir.join("out");
    let settings = [
        "--partition",
        "batch",
        "--account",
        "proj-42",
        "--qos",
        "long",
        "--mem",
        "4G",
        "--time",
        "90m",
        "--max-concurrent",
        "3",
        "--sbatch-arg=--constraint=avx2",
        "--sbatch-arg",
        "--mail-type=FAIL",
    ];
    let o = slurm(&out, &settings);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let array = std::fs::read_to_string(out.join("slurm/campaign.sbatch")).unwrap();
    let merge = std::fs::read_to_string(out.join("slurm/merge.sbatch")).unwrap();
    let common = [
        "#SBATCH --partition=batch\n",
        "#SBATCH --account=proj-42\n",
        "#SBATCH --qos=long\n",
        "#SBATCH --mem=4G\n",
        "#SBATCH --time=1:30:00\n",
        "#SBATCH --constraint=avx2\n",
        "#SBATCH --mail-type=FAIL\n",
    ];
    for want in common {
        assert!(array.contains(want), "no {want:?} in\n{array}");
        assert!(merge.contains(want), "no {want:?} in\n{merge}");
    }
    assert!(array.contains("#SBATCH --array=1-4%3\n"), "{array}");
    assert!(!merge.contains("--array"), "{merge}");
    // The scripts still run as plain bash: a task of the throttled array.
    let t = Command::new("bash")
        .arg(out.join("slurm/campaign.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "2")
        .output()
        .unwrap();
    assert_eq!(
        t.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&t.stderr)
    );
    // A submission and a resubmission carry the throttle on the command line too (it
    // overrides the script's --array).
    let mut sub = settings.to_vec();
    sub.push("--submit");
    assert_eq!(slurm(&out, &sub).status.code(), Some(0));
    sub.extend(["--tasks", "4,2"]);
    assert_eq!(slurm(&out, &sub).status.code(), Some(0));
    let calls = std::fs::read_to_string(&log).unwrap();
    let arrays: Vec<&str> = calls
        .lines()
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with("--array=")))
        .collect();
    assert_eq!(arrays, ["--array=1-4%3", "--array=2,4%3"], "{calls}");

    // Bad values: exit code 2, the flag named, nothing written.
    for (args, msg) in [
        (
            vec!["--mem", "4 GB"],
            "--mem \"4 GB\": expected a whole number",
        ),
        (vec!["--mem", "1.5G"], "--mem \"1.5G\""),
        (vec!["--time", "0"], "--time \"0\""),
        (vec!["--time", "soon"], "--time \"soon\""),
        (
            vec!["--account", "a b"],
            "--account \"a b\": expected one word",
        ),
        (vec!["--qos", "x#y"], "--qos \"x#y\""),
        (vec!["--partition", ""], "--partition \"\""),
        (
            vec!["--max-concurrent", "0"],
            "--max-concurrent 0: expected at least 1",
        ),
        (vec!["--max-concurrent=-1"], "--max-concurrent"),
        (
            vec!["--sbatch-arg", "constraint=avx2"],
            "--sbatch-arg \"constraint=avx2\": expected an sbatch option",
        ),
        (
            vec!["--sbatch-arg=--array=1-2"],
            "--array is set by adcs-mc slurm itself",
        ),
        (vec!["--sbatch-arg=--mem=8G"], "use --mem"),
        (
            vec!["--sbatch-arg=-t=5"],
            "--time is set by adcs-mc slurm itself",
        ),
        (vec!["--sbatch-arg=--comment=a b"], "expected one word"),
    ] {
        let fresh = dir.join("never");
        let o = slurm(&fresh, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: {err}");
        assert!(!fresh.exists(), "{args:?}: nothing is written");
    }
}
