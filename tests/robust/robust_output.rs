//! The output directory: a full disk or a read-only directory gives a clear error and
//! keeps what was written (and `--resume` then completes the campaign exactly); an
//! existing directory is never overwritten without `--force`, and `--force` never
//! deletes files that are not a campaign's; `--resume` with a changed campaign file,
//! seed, base scenario, tool version or build is refused with what differs, and changes
//! nothing.
//!
//! How the failures are produced:
//! - Disk full, failing disk, read-only file system: the test-only hook
//!   `ADCS_MC_TEST_FAIL_WRITE=NAME:ERRNO` (src/campaign/fsio.rs) makes the write of one
//!   file fail half-way with ENOSPC / EIO / EROFS, exactly as the kernel would report
//!   it; everything after that point is the real error path.
//! - A read-only directory for real: the tests run as root, for whom permission bits do
//!   not stop writes, so the binary is run as user `nobody` (`setpriv --reuid 65534`)
//!   on a directory with mode 0555 (run directly when the tests are not root).
//! - A directory that cannot be created: `--out` below a regular file (ENOTDIR).
//!
//! Tolerance: none (tables compared bit for bit, directories byte for byte).

use crate::robust_support;

use robust_support::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// 24 runs of 300 s in 8 chunks of 3.
const CAMPAIGN: &str = r#"{
  "name": "output", "seed": 7, "runs_per_point": 12, "chunk_size": 3,
  "base": { "set": { "simulation.duration_s": 300 } },
  "grid": [ { "field": "initial.rate_deg_s", "values": [5, 15] } ],
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" },
                   { "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0, "sigma": 0.003, "op": "add" } ]
}"#;

fn write_campaign(dir: &Path, text: &str) -> String {
    let f = dir.join("campaign.json");
    std::fs::write(&f, text).unwrap();
    f.to_str().unwrap().to_string()
}

fn clean() -> &'static Path {
    static CLEAN: OnceLock<PathBuf> = OnceLock::new();
    CLEAN.get_or_init(|| {
        let dir = scratch("output_clean");
        let f = write_campaign(&dir, CAMPAIGN);
        let out = dir.join("out");
        let o = adcs(&["run", &f, "--out", out.to_str().unwrap()], &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        out
    })
}

/// A campaign directory with chunks 1 and 2 finished (the write of chunk 3 failed).
fn partial(test: &str, text: &str) -> (PathBuf, String, PathBuf) {
    let dir = scratch(test);
    let f = write_campaign(&dir, text);
    let out = dir.join("out");
    let o = adcs(
        &["run", &f, "--out", out.to_str().unwrap(), "--threads", "1"],
        &[(
            "ADCS_MC_TEST_FAIL_WRITE",
            "chunk-000000006-000000008.parquet:EIO",
        )],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(listed_chunks(&out, 3), vec![0, 1], "{}", stderr(&o));
    (dir, f, out)
}

#[test]
fn a_full_disk_keeps_the_finished_chunks_and_resume_completes_the_campaign() {
    let dir = scratch("output_full");
    let f = write_campaign(&dir, CAMPAIGN);
    let out = dir.join("out");
    let os = out.to_str().unwrap();
    // The disk fills up while chunk 4 is written.
    let o = adcs(
        &["run", &f, "--out", os, "--threads", "2"],
        &[(
            "ADCS_MC_TEST_FAIL_WRITE",
            "chunk-000000009-000000011.parquet:ENOSPC",
        )],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("cannot write {os}/chunks/chunk-000000009-000000011.parquet: No space left on device (os error 28): the disk is full")), "{err}");
    let listed = check_invariants(&out, 3, 24);
    assert!(!listed.is_empty() && !listed.contains(&3), "{listed:?}");
    assert!(
        err.contains(&format!(
            "{} of 8 chunks ({} of 24 runs) are finished and kept in {os}",
            listed.len(),
            3 * listed.len()
        )),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "once the problem is fixed, continue with:\n  adcs-mc run {f} --out {os} --resume"
        )),
        "{err}"
    );
    assert!(
        !out.join("chunks/chunk-000000009-000000011.parquet")
            .exists()
    );
    let temps: Vec<_> = std::fs::read_dir(out.join("chunks"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(temps.is_empty(), "the failed write left its temporary");

    // The disk fills up again while runs.parquet is assembled: every chunk is kept.
    let o = adcs(
        &["run", &f, "--out", os, "--resume"],
        &[("ADCS_MC_TEST_FAIL_WRITE", "runs.parquet:ENOSPC")],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "cannot write {os}/runs.parquet: No space left on device"
        )),
        "{err}"
    );
    assert!(
        err.contains("8 of 8 chunks (24 of 24 runs) are finished and kept"),
        "{err}"
    );
    assert!(!out.join("runs.parquet").exists());
    assert_eq!(check_invariants(&out, 3, 24).len(), 8);

    // Space freed: resume finishes without running anything again.
    let o = adcs(&["run", &f, "--out", os, "--resume"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(manifest(&out)["runs_executed"], 0);
    same_table(&out.join("runs.parquet"), &clean().join("runs.parquet"));
    same_table(
        &out.join("summary.parquet"),
        &clean().join("summary.parquet"),
    );
}

/// `adcs-mc ARGS` as user nobody when the tests run as root (None if that is not
/// possible here).
fn as_unprivileged(args: &[&str]) -> Option<std::process::Output> {
    let root = std::process::Command::new("id")
        .arg("-u")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")?;
    if !root {
        return Some(adcs(args, &[]));
    }
    std::process::Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", BIN])
        .args(args)
        .output()
        .ok()
}

fn set_mode(p: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode)).unwrap();
}

#[test]
fn a_read_only_output_gives_a_clear_error_and_changes_nothing() {
    // A real read-only directory (mode 0555, writer without root's override).
    let (dir, f, out) = partial("output_readonly", CAMPAIGN);
    let os = out.to_str().unwrap().to_string();
    for p in [&out, &out.join("chunks")] {
        set_mode(p, 0o555);
    }
    let before = snapshot(&out);
    match as_unprivileged(&["run", &f, "--out", &os, "--resume"]) {
        Some(o) => {
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{err}");
            assert!(err.contains(&format!("cannot write {os}/manifest.json: Permission denied (os error 13): no permission to write there")), "{err}");
            assert!(snapshot(&out) == before, "the read-only directory changed");
        }
        None => {
            eprintln!("setpriv is not available: the real read-only directory is not tested here")
        }
    }
    // A fresh campaign into an empty read-only directory writes nothing either.
    let empty = dir.join("empty");
    std::fs::create_dir(&empty).unwrap();
    set_mode(&empty, 0o555);
    if let Some(o) = as_unprivileged(&["run", &f, "--out", empty.to_str().unwrap()]) {
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("Permission denied"), "{}", stderr(&o));
        assert_eq!(std::fs::read_dir(&empty).unwrap().count(), 0);
    }
    for p in [&out, &out.join("chunks")] {
        set_mode(p, 0o755);
    }

    // A read-only file system (EROFS at the first write of the resume).
    let o = adcs(
        &["run", &f, "--out", &os, "--resume"],
        &[("ADCS_MC_TEST_FAIL_WRITE", "manifest.json:EROFS")],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("Read-only file system (os error 30): the file system is read-only"),
        "{err}"
    );
    assert!(
        err.contains("2 of 8 chunks (6 of 24 runs) are finished and kept"),
        "{err}"
    );
    assert!(
        snapshot(&out) == before,
        "a failed first write changed the directory"
    );

    // An output directory that cannot be created (below a regular file): a bad path on
    // the command line, refused before any work (issue 30: exit 2).
    let file = dir.join("a_file");
    std::fs::write(&file, "mine").unwrap();
    let below = file.join("out");
    let o = adcs(&["run", &f, "--out", below.to_str().unwrap()], &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("a_file is not a directory, so nothing can be created inside it"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");

    // Writable again: the resume completes the campaign exactly.
    let o = adcs(&["run", &f, "--out", &os, "--resume"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(manifest(&out)["runs_executed"], 18);
    same_table(&out.join("runs.parquet"), &clean().join("runs.parquet"));
}

#[test]
fn an_existing_output_is_never_overwritten_without_force() {
    let dir = scratch("output_force");
    let f = write_campaign(&dir, CAMPAIGN);
    let done = clean();
    let ds = done.to_str().unwrap();
    let before = snapshot(done);
    let o = adcs(&["run", &f, "--out", ds], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("exists and is not empty; use --resume to continue that campaign or --force to replace its results"), "{}", stderr(&o));
    let o = adcs(&["run", &f, "--out", ds, "--resume", "--force"], &[]);
    assert_eq!(o.status.code(), Some(2), "--resume and --force together");
    assert!(snapshot(done) == before);

    // A directory of someone else's files: refused even with --force or --resume.
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(foreign.join("chunks")).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    std::fs::write(foreign.join("chunks/mine.txt"), "mine too").unwrap();
    std::fs::write(foreign.join("runs.parquet"), "not a table").unwrap();
    let fbefore = snapshot(&foreign);
    for flag in ["--force", "--resume"] {
        let o = adcs(&["run", &f, "--out", foreign.to_str().unwrap(), flag], &[]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("holds no campaign results (no manifest.json)"),
            "{}",
            stderr(&o)
        );
        assert!(
            snapshot(&foreign) == fbefore,
            "{flag} touched a foreign directory"
        );
    }
    // --out naming a file.
    let file = dir.join("file");
    std::fs::write(&file, "mine").unwrap();
    let o = adcs(
        &["run", &f, "--out", file.to_str().unwrap(), "--force"],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("exists and is not a directory"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");

    // Shards: merging into one of them is refused (it would delete its chunks).
    let (s1, s2) = (dir.join("s1"), dir.join("s2"));
    for (k, s) in [(1, &s1), (2, &s2)] {
        let o = adcs(
            &[
                "run",
                &f,
                "--out",
                s.to_str().unwrap(),
                "--shard",
                &format!("{k}/2"),
            ],
            &[],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let s1before = snapshot(&s1);
    let o = adcs(
        &[
            "merge",
            s1.to_str().unwrap(),
            s2.to_str().unwrap(),
            "--out",
            s1.to_str().unwrap(),
            "--force",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("is one of the shard directories being merged"),
        "{}",
        stderr(&o)
    );
    assert!(snapshot(&s1) == s1before);
    let merged = dir.join("merged");
    let o = adcs(
        &[
            "merge",
            s1.to_str().unwrap(),
            s2.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    same_table(&merged.join("runs.parquet"), &done.join("runs.parquet"));

    // --force replaces a campaign's results (here with another seed's).
    let other = write_campaign(&dir, &CAMPAIGN.replace("\"seed\": 7", "\"seed\": 8"));
    let o = adcs(
        &["run", &other, "--out", merged.to_str().unwrap(), "--force"],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(manifest(&merged)["seed"], 8);
    assert!(
        !merged
            .join("chunks")
            .read_dir()
            .unwrap()
            .any(|e| e.unwrap().file_name() == "mine.txt")
    );
}

#[test]
fn resume_refuses_a_changed_campaign_and_says_what_differs() {
    let (_dir, f, out) = partial("output_identity", CAMPAIGN);
    let os = out.to_str().unwrap().to_string();
    let before = snapshot(&out);
    let refused = |campaign_text: &str, extra: &[&str], expected: &[&str]| {
        std::fs::write(&f, campaign_text).unwrap();
        let mut args = vec!["run", f.as_str(), "--out", os.as_str(), "--resume"];
        args.extend_from_slice(extra);
        let o = adcs(&args, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        for e in expected {
            assert!(err.contains(e), "expected `{e}` in:\n{err}");
        }
        assert!(
            snapshot(&out) == before,
            "a refused resume changed the directory"
        );
    };
    let header = "--resume refused: the directory holds results of a different campaign, and mixing them would give a wrong table";
    refused(
        &CAMPAIGN.replace("\"runs_per_point\": 12", "\"runs_per_point\": 13"),
        &[],
        &[
            header,
            "  - campaign file: runs_per_point: 12 there, 13 now",
        ],
    );
    refused(
        &CAMPAIGN.replace("\"seed\": 7", "\"seed\": 8"),
        &[],
        &["  - seed: 7 there, 8 now\n"],
    );
    refused(
        &CAMPAIGN.replace("0.003", "0.004"),
        &[],
        &["  - campaign file: dispersions[1].sigma: 0.003 there, 0.004 now"],
    );
    refused(
        &CAMPAIGN.replace("\"seed\": 7,", "\"seed\":   7,"),
        &[],
        &["the text differs only in formatting"],
    );
    refused(
        CAMPAIGN,
        &["--shard", "1/2"],
        &["holds shard none (the whole campaign) but this is shard 1/2"],
    );

    // Another tool version wrote the directory.
    let mp = out.join("manifest.json");
    let original = std::fs::read_to_string(&mp).unwrap();
    let version = env!("CARGO_PKG_VERSION");
    std::fs::write(
        &mp,
        original.replace(
            &format!("\"tool_version\": \"{version}\""),
            "\"tool_version\": \"0.0.1\"",
        ),
    )
    .unwrap();
    assert_ne!(std::fs::read_to_string(&mp).unwrap(), original);
    let before_v = snapshot(&out);
    std::fs::write(&f, CAMPAIGN).unwrap();
    let o = adcs(&["run", &f, "--out", &os, "--resume"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(&format!(
            "  - tool version: adcs-mc \"0.0.1\" there, \"{version}\" now"
        )),
        "{}",
        stderr(&o)
    );
    assert!(snapshot(&out) == before_v);
    std::fs::write(&mp, &original).unwrap();

    // Another build of the same version wrote the directory (build.rs: ADCS_MC_BUILD_ID).
    let build = original
        .split("\"tool_build\": \"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .expect("manifest names the build")
        .to_string();
    assert_eq!(build.len(), 16, "a 64-bit hash in hex: {build}");
    std::fs::write(
        &mp,
        original.replace(
            &format!("\"tool_build\": \"{build}\""),
            "\"tool_build\": \"0123456789abcdef\"",
        ),
    )
    .unwrap();
    let before_b = snapshot(&out);
    let o = adcs(&["run", &f, "--out", &os, "--resume"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(&format!(
            "  - tool build: \"0123456789abcdef\" there, \"{build}\" now"
        )),
        "{}",
        stderr(&o)
    );
    assert!(snapshot(&out) == before_b);
    std::fs::write(&mp, &original).unwrap();

    // The base scenario file changed under an unchanged campaign file.
    let with_file = CAMPAIGN.replace("\"base\": {", "\"base\": { \"scenario\": \"scn.json\",");
    let dir3 = scratch("output_identity_base");
    std::fs::write(dir3.join("scn.json"), r#"{"spacecraft": {"mass_kg": 9.0}}"#).unwrap();
    let f3 = write_campaign(&dir3, &with_file);
    let out3 = dir3.join("out");
    let o = adcs(
        &["run", &f3, "--out", out3.to_str().unwrap()],
        &[(
            "ADCS_MC_TEST_FAIL_WRITE",
            "chunk-000000006-000000008.parquet:EIO",
        )],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    std::fs::write(
        dir3.join("scn.json"),
        r#"{"spacecraft": {"mass_kg": 10.0}}"#,
    )
    .unwrap();
    let b3 = snapshot(&out3);
    let o = adcs(
        &["run", &f3, "--out", out3.to_str().unwrap(), "--resume"],
        &[],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("  - base scenario: spacecraft.mass_kg: 9.0 there, 10.0 now"),
        "{}",
        stderr(&o)
    );
    assert!(snapshot(&out3) == b3);

    // The unchanged campaign resumes.
    std::fs::write(&f, CAMPAIGN).unwrap();
    let o = adcs(&["run", &f, "--out", &os, "--resume"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    same_table(&out.join("runs.parquet"), &clean().join("runs.parquet"));
}
