//! The output directory: what an existing `--out` holds, what `--force` may remove, and
//! the lock that keeps two writers out of one directory.

use super::error::{RunError, io_err, write_err};
use crate::campaign::tables;
use crate::fsio;
use std::path::Path;

/// Files a campaign or merge writes when it starts (besides the manifest); `--force`
/// removes them with [`FINAL_FILES`] and [`OWN_DIRS`], the manifest last.
pub(super) const START_FILES: &[&str] = &["campaign.json", "base_scenario.json", "search.json"];

/// The files a finished campaign writes at its end (stale while a campaign runs).
pub(super) const FINAL_FILES: &[&str] = &[
    "runs.parquet",
    "summary.parquet",
    "robustness.md",
    "fit.json",
    "comparison.parquet",
    "layout.json",
];

/// The directories of an output directory that adcs-mc writes: the chunks and the
/// report of `adcs-mc report DIR`.
pub(super) const OWN_DIRS: &[&str] = &["chunks", tables::REPORT_DIR];

/// The manifest: written first and removed last, so that a directory whose results are
/// half written or half removed is still a campaign directory that `--force` (and, for a
/// campaign, `--resume`) takes.
pub(super) const MANIFEST: &str = "manifest.json";

/// Every file the tool writes in an output directory (and `--force` removes), in the
/// order `--force` removes them: the manifest last.
pub(super) fn own_files() -> impl Iterator<Item = &'static str> {
    FINAL_FILES
        .iter()
        .chain(START_FILES)
        .copied()
        .chain([MANIFEST])
}

/// What an existing `--out` holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DirState {
    /// Absent, empty, or only temporaries of a writer killed before its first file.
    Fresh,
    NotADirectory,
    /// Has a `manifest.json`.
    Campaign,
    /// Other files: never deleted.
    Foreign,
}

pub(super) fn only_temporaries(dir: &Path, allow_chunks: bool) -> Result<bool, RunError> {
    let rd = std::fs::read_dir(dir).map_err(io_err(dir))?;
    for e in rd {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if fsio::is_temporary(&name) {
            continue;
        }
        if allow_chunks
            && name == "chunks"
            && e.path().is_dir()
            && only_temporaries(&e.path(), false)?
        {
            continue;
        }
        return Ok(false);
    }
    Ok(true)
}

pub(super) fn dir_state(out: &Path) -> Result<DirState, RunError> {
    match std::fs::metadata(out) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(DirState::Fresh),
        // Below a regular file, or not searchable: the directory cannot be made.
        Err(e) => return Err(write_err(out)(e)),
        Ok(m) if !m.is_dir() => return Ok(DirState::NotADirectory),
        Ok(_) => {}
    }
    if out.join(MANIFEST).is_file() {
        return Ok(DirState::Campaign);
    }
    if is_slurm_dir(out)? {
        // `adcs-mc slurm --out DIR` before its first merge: the job scripts and the
        // shards, which the merge writes beside and never touches.
        return Ok(DirState::Fresh);
    }
    Ok(if only_temporaries(out, true)? {
        DirState::Fresh
    } else {
        DirState::Foreign
    })
}

/// A directory holding only `slurm/` and `shards/` (and temporaries): the layout that
/// `adcs-mc slurm` writes and its merge job fills.
pub(super) fn is_slurm_dir(out: &Path) -> Result<bool, RunError> {
    let mut saw_slurm = false;
    for e in std::fs::read_dir(out).map_err(write_err(out))? {
        let e = e.map_err(write_err(out))?;
        let name = e.file_name();
        let name = name.to_string_lossy();
        match name.as_ref() {
            "slurm" | "shards" if e.path().is_dir() => saw_slurm |= name == "slurm",
            n if fsio::is_temporary(n) => {}
            _ => return Ok(false),
        }
    }
    Ok(saw_slurm)
}

/// Removes the results of a campaign from `out` (for `--force`): the chunks and the
/// report first, then every file of [`own_files`], the manifest last.
pub(super) fn remove_results(out: &Path) -> Result<(), RunError> {
    for d in OWN_DIRS {
        let p = out.join(d);
        if p.is_dir() {
            std::fs::remove_dir_all(&p).map_err(write_err(&p))?;
        }
    }
    for f in own_files() {
        let p = out.join(f);
        if p.exists() {
            std::fs::remove_file(&p).map_err(write_err(&p))?;
        }
    }
    fsio::remove_stale_temporaries(out);
    Ok(())
}

/// Checks that `out` may be written by a new campaign or merge (`force` replaces the
/// results of a previous campaign, never other files). Returns the state found.
pub(super) fn check_out(out: &Path, force: bool, resume_hint: &str) -> Result<DirState, RunError> {
    let state = dir_state(out)?;
    match state {
        DirState::NotADirectory => Err(RunError::Input(format!(
            "{}: exists and is not a directory; --out names a directory (created if missing)",
            out.display()
        ))),
        DirState::Foreign => Err(RunError::Input(format!(
            "{}: exists, is not empty and holds no campaign results (no manifest.json); \
             adcs-mc never writes into such a directory, with or without --force: choose a new or empty --out",
            out.display()
        ))),
        DirState::Campaign if !force => Err(RunError::Input(format!(
            "{}: exists and is not empty; {resume_hint}--force to replace its results",
            out.display()
        ))),
        s => Ok(s),
    }
}

/// Holds the output directory `dir` for this process: an exclusive advisory lock
/// (`flock`) on the directory itself, so that two campaigns (or a campaign and a merge)
/// never write one directory at once. The kernel releases it when the process ends,
/// however it ends, so a killed campaign leaves no stale lock in the way of `--resume`.
/// None when `dir` does not exist yet, or where the file system cannot lock (some network
/// file systems): the work goes on unlocked there.
pub(super) fn lock_dir(dir: &Path) -> Result<Option<std::fs::File>, RunError> {
    let Ok(f) = std::fs::File::open(dir) else {
        return Ok(None);
    };
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(std::fs::TryLockError::WouldBlock) => Err(RunError::Busy {
            path: dir.display().to_string(),
        }),
        Err(std::fs::TryLockError::Error(_)) => Ok(None),
    }
}

/// Whether another process holds `dir`'s lock ([`lock_dir`]): a campaign or merge is
/// writing it. The lock is taken and let go at once when free, so a campaign that starts
/// in that instant is refused as busy (and can simply be started again).
pub(super) fn held_by_another(dir: &Path) -> bool {
    matches!(lock_dir(dir), Err(RunError::Busy { .. }))
}

pub(super) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    fsio::write_atomic(path, bytes).map_err(write_err(path))
}
