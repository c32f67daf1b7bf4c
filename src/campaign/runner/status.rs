//! `adcs-mc status DIR`: how far an output folder is, read from what the runner leaves on
//! disk (the manifest, `chunks/finished.json` and the finished chunks) and from its lock,
//! without writing anything.

use super::chunks::{chunk_tally, read_finished};
use super::error::RunError;
use super::manifest::Manifest;
use super::outdir::{MANIFEST, held_by_another, is_slurm_dir};
use std::path::Path;

/// Where the campaign of a folder is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// The final tables are written.
    Complete,
    /// Another process holds the folder's lock: a campaign (or merge) is writing it.
    Running,
    /// Not complete and no process holds it: interrupted or killed; `--resume` goes on.
    Stopped,
}

/// What `status` found.
#[derive(Debug, Clone)]
pub struct DirStatus {
    pub manifest: Manifest,
    pub state: State,
    pub chunks_done: u64,
    pub chunks_total: u64,
    pub runs_done: u64,
    /// Runs that did not pass, in the finished chunks (or the complete tables).
    pub failures: Option<u64>,
    /// What could not be read (a damaged list of chunks, an unreadable chunk).
    pub notes: Vec<String>,
}

/// Reads the folder `dir`. A folder without a manifest is refused as bad input.
pub fn status(dir: &Path) -> Result<DirStatus, RunError> {
    if !dir.join(MANIFEST).is_file() {
        let slurm = dir.is_dir() && is_slurm_dir(dir).unwrap_or(false);
        return Err(RunError::Input(format!(
            "{}: no {MANIFEST}; not a campaign output directory{}",
            dir.display(),
            if slurm {
                " (a folder of `adcs-mc slurm` before its merge: ask each of its shards/K)"
            } else {
                ""
            }
        )));
    }
    let manifest = Manifest::read(dir)?;
    let chunks_total = manifest.total_runs.div_ceil(manifest.chunk_size.max(1));
    let mut notes = Vec::new();
    if manifest.complete {
        let runs = manifest
            .results
            .as_ref()
            .map_or(manifest.total_runs, |r| r.runs);
        return Ok(DirStatus {
            failures: manifest.results.as_ref().map(|r| r.runs - r.passes),
            state: State::Complete,
            chunks_done: chunks_total,
            chunks_total,
            runs_done: runs,
            manifest,
            notes,
        });
    }
    let state = if held_by_another(dir) {
        State::Running
    } else {
        State::Stopped
    };
    let done = read_finished(dir).unwrap_or_else(|e| {
        notes.push(format!(
            "{}: {}; the finished chunks are unknown",
            e.path, e.why
        ));
        Default::default()
    });
    let (mut runs_done, mut failures) = (0, Some(0));
    for (ch, _) in done.iter() {
        runs_done += ch.end - ch.start;
        match chunk_tally(dir, &ch) {
            Ok((passes, n)) => failures = failures.map(|f| f + n - passes),
            Err(e) => {
                // A chunk being replaced or damaged: its failures are not known.
                notes.push(e.to_string());
                failures = None;
            }
        }
    }
    Ok(DirStatus {
        manifest,
        state,
        chunks_done: done.len() as u64,
        chunks_total,
        runs_done,
        failures,
        notes,
    })
}
