//! Durable writes of output files (campaign tables and chunks, time histories), and the
//! test-only hooks that let the interruption tests stop or fail the writer at a chosen moment.
//!
//! Every file of an output directory is written to a temporary name in the same
//! directory (`.NAME.tmp-PID`), synced to disk, renamed over the final name, and the
//! directory is synced so that the rename itself is durable. A reader therefore sees
//! either the previous complete file or the new complete file, never a part of one,
//! whatever moment the process is killed at; temporaries left by a killed writer are
//! removed by the next run ([`remove_stale_temporaries`]).
//!
//! Test hooks (environment variables, read once; compiled only with the cargo feature
//! `test-hooks`, which the tests enable and a release build leaves out):
//!
//! - `ADCS_MC_TEST_PAUSE_WRITE=NAME[#K]@MARKER`: the K-th write (default the first) of a
//!   file named NAME (or, for `PREFIX*`, of any file whose name starts with PREFIX) in
//!   this process stops half-way (half of its bytes in the synced
//!   temporary), creates the file MARKER, and sleeps (at most 120 s) so that a test can
//!   kill the process exactly while the file is being written.
//! - `ADCS_MC_TEST_FAIL_WRITE=NAME[#K]:ERRNO`: that write fails half-way with the given
//!   error (`ENOSPC`, `EROFS`, `EACCES` or `EIO`), as a full or failing disk would.
//! - `ADCS_MC_TEST_RUN_DELAY_MS=N` (read by the runner): each run sleeps N ms before it
//!   starts, so that a test can interrupt a campaign of short runs mid-way.

#[cfg(feature = "test-hooks")]
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
#[cfg(feature = "test-hooks")]
use std::sync::{Mutex, OnceLock};

/// The temporary name used while `path` is written.
pub fn temp_path(path: &Path) -> PathBuf {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    dir.join(format!(".{name}.tmp-{}", std::process::id()))
}

/// Whether a file name is one of our temporaries.
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Syncs a directory so that renames into it survive a crash (best effort: some file
/// systems do not support syncing a directory).
pub fn sync_dir(dir: &Path) {
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

/// Removes temporary files left in `dir` by an interrupted writer.
pub fn remove_stale_temporaries(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            if is_temporary(&e.file_name().to_string_lossy()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Renames the finished temporary over `path` and syncs the directory.
pub fn commit(tmp: &Path, path: &Path) -> std::io::Result<()> {
    std::fs::rename(tmp, path)?;
    sync_dir(
        path.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    );
    Ok(())
}

/// Writes `bytes` to `path` atomically and durably (see the module documentation). On
/// failure the temporary is removed and the previous file, if any, is left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        let half = bytes.len() / 2;
        f.write_all(&bytes[..half])?;
        mid_write(path, &f)?;
        f.write_all(&bytes[half..])?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    commit(&tmp, path)
}

#[cfg(feature = "test-hooks")]
struct Hook {
    name: String,
    occurrence: u32,
    action: Action,
}

#[cfg(feature = "test-hooks")]
enum Action {
    Pause(PathBuf),
    Fail(i32),
}

#[cfg(feature = "test-hooks")]
fn parse_target(s: &str) -> (String, u32) {
    match s.rsplit_once('#') {
        Some((n, k)) => (n.to_string(), k.parse().unwrap_or(1)),
        None => (s.to_string(), 1),
    }
}

#[cfg(feature = "test-hooks")]
fn hooks() -> &'static [Hook] {
    static HOOKS: OnceLock<Vec<Hook>> = OnceLock::new();
    HOOKS.get_or_init(|| {
        let mut v = Vec::new();
        if let Ok(s) = std::env::var("ADCS_MC_TEST_PAUSE_WRITE")
            && let Some((target, marker)) = s.split_once('@')
        {
            let (name, occurrence) = parse_target(target);
            v.push(Hook {
                name,
                occurrence,
                action: Action::Pause(PathBuf::from(marker)),
            });
        }
        if let Ok(s) = std::env::var("ADCS_MC_TEST_FAIL_WRITE")
            && let Some((target, errno)) = s.rsplit_once(':')
        {
            let (name, occurrence) = parse_target(target);
            let code = match errno {
                "ENOSPC" => 28,
                "EROFS" => 30,
                "EACCES" => 13,
                _ => 5,
            };
            v.push(Hook {
                name,
                occurrence,
                action: Action::Fail(code),
            });
        }
        v
    })
}

/// Called once per write of `path`, half-way through (the temporary `f` holds part of the
/// file). Without the `test-hooks` feature this does nothing.
#[cfg(not(feature = "test-hooks"))]
pub fn mid_write(_path: &Path, _f: &std::fs::File) -> std::io::Result<()> {
    Ok(())
}

/// Called once per write of `path`, half-way through (the temporary `f` holds part of the
/// file): pauses or fails the write as a hook asks.
#[cfg(feature = "test-hooks")]
pub fn mid_write(path: &Path, f: &std::fs::File) -> std::io::Result<()> {
    let hooks = hooks();
    if hooks.is_empty() {
        return Ok(());
    }
    static COUNTS: Mutex<Option<HashMap<usize, u32>>> = Mutex::new(None);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (i, h) in hooks.iter().enumerate() {
        let matches = match h.name.strip_suffix('*') {
            Some(prefix) => name.starts_with(prefix),
            None => h.name == name,
        };
        if !matches {
            continue;
        }
        let n = {
            let mut g = COUNTS.lock().unwrap_or_else(|e| e.into_inner());
            let c = g.get_or_insert_with(HashMap::new).entry(i).or_insert(0);
            *c += 1;
            *c
        };
        if h.occurrence != n {
            continue;
        }
        match &h.action {
            Action::Pause(marker) => {
                f.sync_all()?;
                let _ = std::fs::write(marker, format!("{}", std::process::id()));
                for _ in 0..1200 {
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
            }
            Action::Fail(code) => return Err(std::io::Error::from_raw_os_error(*code)),
        }
    }
    Ok(())
}
