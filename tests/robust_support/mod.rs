//! Helpers of the robustness tests (tests/robust/*.rs): the binary, scratch
//! directories, children that are killed when a test fails, and checks of an output
//! directory's invariants.
#![allow(dead_code)]

use adcs_mc::campaign::tables::frames_identical;
use adcs_mc::sim::parquet::read_frame;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_adcs-mc");

/// A fresh scratch directory for `test` (removed first).
pub fn scratch(test: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("robust")
        .join(test);
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    p
}

/// `adcs-mc ARGS` with extra environment variables, to completion.
pub fn adcs(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    // The tests' stdout is the tool's own: no CI annotations when they run under a CI
    // system (tests that want them set these).
    for k in ["GITHUB_ACTIONS", "GITLAB_CI", "GITHUB_STEP_SUMMARY"] {
        c.env_remove(k);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// `run FILE --out OUT --threads 2 EXTRA...`: a campaign as the tests run it (two
/// workers, as on the project's machine).
pub fn campaign_args<'a>(f: &'a Path, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ];
    a.extend(extra);
    a
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A child process killed (SIGKILL) when dropped, so that a failing test leaves none.
pub struct Guard(pub Option<Child>);

impl Guard {
    pub fn spawn(args: &[&str], env: &[(&str, &str)]) -> Guard {
        let mut c = Command::new(BIN);
        c.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
        for (k, v) in env {
            c.env(k, v);
        }
        Guard(Some(c.spawn().unwrap()))
    }

    pub fn pid(&self) -> u32 {
        self.0.as_ref().unwrap().id()
    }

    /// Whether the child has exited (and its status).
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.0.as_mut().unwrap().try_wait().unwrap()
    }

    /// SIGKILL, then reap.
    pub fn kill(&mut self) {
        let mut c = self.0.take().unwrap();
        let _ = c.kill();
        let _ = c.wait();
    }

    /// Waits for the exit and returns the status and stderr.
    pub fn wait(&mut self) -> (Option<i32>, String) {
        let c = self.0.take().unwrap();
        let o = c.wait_with_output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    }

    /// The stderr of a child that exited on its own (for failure messages).
    pub fn stderr_after_exit(&mut self) -> String {
        self.wait().1
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Polls `cond` every 10 ms until it holds; fails if the child exits first or after
/// `limit` (a bound against a hung test, not a timing requirement).
pub fn wait_until(child: &mut Guard, limit: Duration, what: &str, mut cond: impl FnMut() -> bool) {
    let start = Instant::now();
    loop {
        if cond() {
            return;
        }
        if let Some(st) = child.exited() {
            if cond() {
                return;
            }
            let err = child.stderr_after_exit();
            panic!("the campaign exited ({st}) before {what}; stderr:\n{err}");
        }
        assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Chunks listed in `chunks/finished.json` (empty if there is none), as 0-based chunk
/// numbers of an unsharded run in chunks of `chunk_size` (the file lists half-open run
/// ranges `[start, end]`; each must start on a chunk boundary).
pub fn listed_chunks(out: &Path, chunk_size: u64) -> Vec<u64> {
    let v: serde_json::Value = match std::fs::read_to_string(out.join("chunks/finished.json")) {
        Ok(t) => serde_json::from_str(&t)
            .unwrap_or_else(|e| panic!("finished.json under its final name is not JSON: {e}")),
        Err(_) => return Vec::new(),
    };
    v["chunks"]
        .as_array()
        .expect("a chunks array")
        .iter()
        .map(|x| {
            let start = x[0].as_u64().expect("a run range [start, end]");
            assert_eq!(
                start % chunk_size,
                0,
                "chunk {x} does not start on a chunk boundary"
            );
            start / chunk_size
        })
        .collect()
}

/// File name of the 0-based chunk `ch` of an unsharded run in chunks of `chunk_size`.
pub fn chunk_file(ch: u64, chunk_size: u64, total_runs: u64) -> String {
    format!(
        "chunk-{:09}-{:09}.parquet",
        ch * chunk_size,
        ((ch + 1) * chunk_size).min(total_runs) - 1
    )
}

pub fn manifest(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

/// The invariants of an output directory at any moment: every file under a final name
/// is complete (JSON parses, Parquet reads), every chunk listed as finished exists and
/// holds exactly its `chunk_size` runs, and the manifest is there. Returns the listed
/// chunks.
pub fn check_invariants(out: &Path, chunk_size: u64, total_runs: u64) -> Vec<u64> {
    let m = manifest(out);
    assert_eq!(m["chunk_size"], chunk_size);
    let listed = listed_chunks(out, chunk_size);
    for e in std::fs::read_dir(out.join("chunks"))
        .into_iter()
        .flatten()
        .flatten()
    {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("chunk-") {
            read_frame(&e.path()).unwrap_or_else(|err| {
                panic!("{name} is under its final name but unreadable: {err}")
            });
        }
    }
    for ch in &listed {
        let p = out
            .join("chunks")
            .join(chunk_file(*ch, chunk_size, total_runs));
        let df = read_frame(&p).unwrap_or_else(|e| panic!("listed chunk {ch}: {e}"));
        let ids: Vec<u64> = df
            .column("run_id")
            .unwrap()
            .u64()
            .unwrap()
            .into_no_null_iter()
            .collect();
        let want: Vec<u64> = (ch * chunk_size..((ch + 1) * chunk_size).min(total_runs)).collect();
        assert_eq!(ids, want, "chunk {ch} holds other runs");
    }
    for f in ["runs.parquet", "summary.parquet"] {
        if out.join(f).exists() {
            read_frame(&out.join(f))
                .unwrap_or_else(|e| panic!("{f} is under its final name but unreadable: {e}"));
        }
    }
    listed
}

/// Fails unless the two Parquet files hold identical rows (floats by their bits).
pub fn same_table(a: &Path, b: &Path) {
    let (fa, fb) = (read_frame(a).unwrap(), read_frame(b).unwrap());
    if let Err(e) = frames_identical(&fa, &fb) {
        panic!("{} vs {}: {e}", a.display(), b.display());
    }
}

/// Every file under `dir` with its bytes (to show that nothing changed).
pub fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    fn walk(d: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        let mut entries: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                out.push((p.clone(), Vec::new()));
                walk(&p, out);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    walk(dir, &mut out);
    out
}

/// A small xorshift generator for the random kill times (seed printed by the test).
pub struct Rng(pub u64);

impl Rng {
    pub fn from_env_or_time(var: &str) -> Rng {
        let seed = std::env::var(var)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| {
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .unwrap()
                    .as_nanos() as u64
                    | 1
            });
        eprintln!("{var}={seed} (set it to repeat these random kill moments)");
        Rng(seed.max(1))
    }

    pub fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo)
    }
}
