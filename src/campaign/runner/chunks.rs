//! The worker/chunk writer: rayon workers run the pending chunks, finished chunks are
//! written and listed in `chunks/finished.json`.

use super::error::{RunError, table_write_err};
use super::outdir::write_atomic;
use super::plan::Plan;
use super::progress::Progress;
use super::shard::Chunks;
use crate::campaign::tables::{self, ColumnDef, RunRecord};
use crate::dynamics::step::LANES;
use crate::sim::parquet::read_frame;
use crate::sim::record::Status;
use crate::sim::watch::Watch;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

pub(super) fn finished_path(out: &Path) -> PathBuf {
    tables::chunks_dir(out).join("finished.json")
}

/// Finished chunks as `chunks/finished.json` lists them: first run -> (end, exclusive;
/// the SHA-256 of the chunk file as written). Grows with the chunks finished, never with
/// the campaign's size.
#[derive(Debug, Clone, Default)]
pub(super) struct Done(BTreeMap<u64, (u64, String)>);

impl Done {
    pub(super) fn new() -> Self {
        Self::default()
    }

    /// Whether the chunk `ch` is listed as finished.
    pub(super) fn has(&self, ch: &Range<u64>) -> bool {
        self.0.get(&ch.start).is_some_and(|(e, _)| *e == ch.end)
    }

    pub(super) fn insert(&mut self, ch: Range<u64>, sha256: String) {
        self.0.insert(ch.start, (ch.end, sha256));
    }

    pub(super) fn remove(&mut self, ch: &Range<u64>) {
        self.0.remove(&ch.start);
    }

    pub(super) fn len(&self) -> usize {
        self.0.len()
    }

    /// The listed chunks in run order, with their checksums.
    pub(super) fn iter(&self) -> impl Iterator<Item = (Range<u64>, &str)> {
        self.0.iter().map(|(s, (e, h))| (*s..*e, h.as_str()))
    }

    /// The listed chunk holding run `run`.
    pub(super) fn containing(&self, run: u64) -> Option<Range<u64>> {
        self.0
            .range(..=run)
            .next_back()
            .filter(|(_, (e, _))| run < *e)
            .map(|(s, (e, _))| *s..*e)
    }
}

/// Why `chunks/finished.json` cannot be read as a list of chunks.
#[derive(Debug, thiserror::Error)]
#[error("{path} is damaged ({why})")]
pub(super) struct DamagedList {
    pub path: String,
    pub why: String,
}

/// The chunks listed as finished (`{"chunks": [[start, end, "sha256"], ...]}`, half-open
/// run ranges); empty when there is no list yet. A list that is there but is not one
/// (not JSON, another shape) is an error: the caller says what it does about it, never
/// silently starting over.
pub(super) fn read_finished(out: &Path) -> Result<Done, DamagedList> {
    let path = finished_path(out);
    let damaged = |why: String| DamagedList {
        path: path.display().to_string(),
        why,
    };
    let text = match std::fs::read(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Done::new()),
        Err(e) => return Err(damaged(e.to_string())),
        Ok(b) => b,
    };
    let v: Value = serde_json::from_slice(&text).map_err(|e| damaged(format!("not JSON: {e}")))?;
    let list = v["chunks"]
        .as_array()
        .ok_or_else(|| damaged("no \"chunks\" list".into()))?;
    let mut done = Done::new();
    for (k, x) in list.iter().enumerate() {
        let entry = (|| {
            Some((
                x.get(0)?.as_u64()?,
                x.get(1)?.as_u64()?,
                x.get(2)?.as_str()?,
            ))
        })();
        match entry {
            Some((s, e, h)) if s < e => done.insert(s..e, h.to_string()),
            _ => {
                return Err(damaged(format!(
                    "entry {k} is {}, not [first run, end run, \"sha256\"]",
                    super::manifest::brief(Some(x), 60)
                )));
            }
        }
    }
    Ok(done)
}

pub(super) fn write_finished(out: &Path, done: &Done) -> Result<(), RunError> {
    let v = json!({ "chunks": done.iter().map(|(ch, h)| json!([ch.start, ch.end, h])).collect::<Vec<_>>() });
    write_atomic(
        &finished_path(out),
        serde_json::to_string(&v).expect("json").as_bytes(),
    )
}

/// Why a chunk listed as finished is not to be trusted.
#[derive(Debug, thiserror::Error)]
pub(super) enum ChunkProblem {
    #[error("it is missing")]
    Missing,
    #[error("it cannot be read: {0}")]
    Unreadable(String),
    #[error(
        "its SHA-256 is {actual}, not the {listed} recorded in chunks/finished.json when it was written (the file changed since)"
    )]
    Checksum { listed: String, actual: String },
    #[error(
        "it was written for another campaign or build (identity {found} in its metadata, {want} here)"
    )]
    Identity { found: String, want: String },
    #[error("its columns are not this campaign's")]
    Columns,
    #[error("it does not hold exactly the chunk's runs")]
    Runs,
}

/// Checks the chunk `ch` of directory `dir` before it is trusted: its bytes against the
/// checksum `listed` in `chunks/finished.json`, its identity metadata against the
/// campaign's identity hash `identity`, its columns against `columns` and its run ids
/// against the chunk's runs.
pub(super) fn verify_chunk(
    dir: &Path,
    ch: &Range<u64>,
    listed: &str,
    identity: &str,
    columns: &[ColumnDef],
) -> Result<(), ChunkProblem> {
    let path = tables::chunk_path(dir, ch);
    let actual = match crate::campaign::runner::sha256_file(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(ChunkProblem::Missing),
        Err(e) => return Err(ChunkProblem::Unreadable(e.to_string())),
        Ok(h) => h,
    };
    if actual != listed {
        return Err(ChunkProblem::Checksum {
            listed: if listed.is_empty() {
                "(none)".into()
            } else {
                listed.to_string()
            },
            actual,
        });
    }
    let found = tables::TableIdentity::read(&path)
        .map_err(|e| ChunkProblem::Unreadable(e.to_string()))?
        .map(|i| i.campaign)
        .unwrap_or_else(|| "(none)".into());
    if found != identity {
        return Err(ChunkProblem::Identity {
            found,
            want: identity.to_string(),
        });
    }
    let df = read_frame(&path).map_err(|e| ChunkProblem::Unreadable(e.to_string()))?;
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    if !names.iter().eq(columns.iter().map(|c| &c.name)) {
        return Err(ChunkProblem::Columns);
    }
    let ids = tables::u64_column(&df, tables::col::RUN_ID)
        .map_err(|e| ChunkProblem::Unreadable(e.to_string()))?;
    if !ids.iter().copied().eq(ch.clone()) {
        return Err(ChunkProblem::Runs);
    }
    Ok(())
}

/// Test hook `ADCS_MC_TEST_RUN_DELAY_MS` ([`crate::fsio`]); None without the
/// `test-hooks` feature.
#[cfg(not(feature = "test-hooks"))]
pub(super) fn test_run_delay_ms() -> Option<u64> {
    None
}

/// Test hook `ADCS_MC_TEST_RUN_DELAY_MS` ([`crate::fsio`]).
#[cfg(feature = "test-hooks")]
pub(super) fn test_run_delay_ms() -> Option<u64> {
    static D: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *D.get_or_init(|| {
        std::env::var("ADCS_MC_TEST_RUN_DELAY_MS")
            .ok()
            .and_then(|v| v.parse().ok())
    })
}

pub(super) fn signal_name(n: usize) -> String {
    match n {
        2 => "SIGINT (Ctrl-C)".into(),
        15 => "SIGTERM".into(),
        1 => "SIGHUP".into(),
        n => format!("signal {n}"),
    }
}

/// Runs the chunks `pending` on `threads` workers of `pool`.
///
/// Workers take run indices in increasing order from a shared counter (so the runs in
/// flight always span a few consecutive chunks) and send each record to this thread,
/// which files it under its chunk and writes the chunk as soon as it is complete. No
/// worker ever waits for another (nested rayon joins would let every chunk start before
/// any finishes), memory holds only the open chunks, and the order in which runs finish
/// has no effect on what is written.
///
/// When `interrupt` becomes non-zero (a signal number) the workers take no new run; the
/// runs in flight finish and every chunk they complete is written, then
/// [`RunError::Interrupted`] is returned (unless every run had finished anyway). A write
/// failure stops the workers the same way and is returned. Returns `done` with the
/// chunks written.
#[allow(clippy::too_many_arguments)]
pub(super) fn execute_chunks(
    plan: &Plan,
    pending: &[Chunks],
    out: &Path,
    mut done: Done,
    pool: &rayon::ThreadPool,
    threads: usize,
    progress: &Progress,
    interrupt: Option<&AtomicUsize>,
) -> Result<Done, RunError> {
    // The k-th pending run is in the pending stretch `j` with `first[j] <= k < first[j + 1]`
    // (`first`: pending runs before each stretch; one entry a stretch, not a chunk).
    let first: Vec<u64> = pending
        .iter()
        .scan(0, |n, st| {
            let r = st.runs();
            Some(std::mem::replace(n, *n + r.end - r.start))
        })
        .collect();
    let to_run: u64 = pending
        .iter()
        .map(|st| st.runs().end - st.runs().start)
        .sum();
    let run_at = |k: u64| {
        let j = first.partition_point(|f| *f <= k) - 1;
        pending[j].runs().start + (k - first[j])
    };
    let next = AtomicU64::new(0);
    let stop = std::sync::atomic::AtomicBool::new(false);
    let signalled = || interrupt.map(|i| i.load(Ordering::Relaxed)).unwrap_or(0);
    let (tx, rx) = std::sync::mpsc::sync_channel::<(u64, RunRecord)>(4 * threads);
    // The chunks being filled, by first run.
    let mut open: std::collections::HashMap<u64, Vec<Option<RunRecord>>> = Default::default();
    let mut received = 0u64;
    let mut result = Ok(());
    std::thread::scope(|ts| {
        let (next, stop, run_at, signalled) = (&next, &stop, &run_at, &signalled);
        ts.spawn(move || {
            pool.scope(move |s| {
                for _ in 0..threads {
                    let tx = tx.clone();
                    s.spawn(move |_| {
                        loop {
                            if stop.load(Ordering::Relaxed) || signalled() != 0 {
                                break;
                            }
                            // A batch of consecutive pending runs shares its integration steps.
                            let k = next.fetch_add(LANES as u64, Ordering::Relaxed);
                            if k >= to_run {
                                break;
                            }
                            let runs: Vec<u64> =
                                (k..to_run.min(k + LANES as u64)).map(run_at).collect();
                            if let Some(ms) = test_run_delay_ms() {
                                std::thread::sleep(std::time::Duration::from_millis(
                                    ms * runs.len() as u64,
                                ));
                            }
                            // Each batch's runs are timed from their start.
                            let watch = Watch::new(interrupt, plan.run_timeout_s);
                            let recs = plan.execute_batch(&runs, &watch);
                            // A signal may have cut these runs short: they are not kept
                            // (their chunks stay unfinished, for --resume).
                            if signalled() != 0 {
                                break;
                            }
                            if runs.into_iter().zip(recs).any(|r| tx.send(r).is_err()) {
                                break;
                            }
                        }
                    });
                }
                drop(tx);
            });
        });
        for (run, rec) in rx.iter() {
            received += 1;
            progress.run_finished(rec.passed, rec.status == Status::Error);
            let j = pending.partition_point(|st| st.runs().end <= run);
            let range = &pending[j].of_run(run);
            let slot = open
                .entry(range.start)
                .or_insert_with(|| vec![None; (range.end - range.start) as usize]);
            slot[(run - range.start) as usize] = Some(rec);
            if slot.iter().all(Option::is_some) {
                let recs: Vec<RunRecord> = open
                    .remove(&range.start)
                    .expect("open chunk")
                    .into_iter()
                    .map(|r| r.expect("complete"))
                    .collect();
                let cp = tables::chunk_path(out, range);
                let written =
                    tables::write_chunk(out, range, &plan.columns, &recs, &plan.table_identity())
                        .map_err(table_write_err(&cp))
                        .and_then(|sha| {
                            done.insert(range.clone(), sha);
                            write_finished(out, &done)
                        });
                if let Err(e) = written {
                    result = Err(e);
                    stop.store(true, Ordering::Relaxed);
                    break;
                }
            }
        }
        // Dropping the receiver (on error) makes the workers' next send fail.
        drop(rx);
    });
    result?;
    let sig = signalled();
    if sig != 0 && received < to_run {
        return Err(RunError::Interrupted {
            signal: signal_name(sig),
            number: sig as i32,
        });
    }
    Ok(done)
}

/// The finished chunk `ch` and a reader of its columns' errors.
pub(super) fn read_chunk(
    out: &Path,
    ch: &Range<u64>,
) -> Result<polars::prelude::DataFrame, RunError> {
    let path = tables::chunk_path(out, ch);
    read_frame(&path).map_err(|e| chunk_read_err(&path, e.to_string()))
}

pub(super) fn chunk_read_err(path: &Path, e: String) -> RunError {
    RunError::Io {
        path: path.display().to_string(),
        source: std::io::Error::other(e),
    }
}

/// Passes and runs in the finished chunk `ch`.
pub(super) fn chunk_tally(out: &Path, ch: &Range<u64>) -> Result<(u64, u64), RunError> {
    let df = read_chunk(out, ch)?;
    let passed = tables::bool_column(&df, tables::col::PASSED)
        .map_err(|e| chunk_read_err(&tables::chunk_path(out, ch), e.to_string()))?;
    Ok((
        passed.iter().filter(|p| **p).count() as u64,
        passed.len() as u64,
    ))
}

/// Runs the chunks of `mine` (the whole campaign, in run order) under Wald's
/// sequential test `sprt` and returns how many leading chunks the test kept and how
/// many runs this call executed (a wave's runs past the decision included).
///
/// The test is decided at each chunk boundary on the runs before it, in run-index
/// order, so its stopping point depends only on the outcomes and never on the threads:
/// the chunks run in waves of at least one chunk (enough to keep every worker busy),
/// after each wave the finished chunks are scanned from the first, and once the test
/// decides (accept, reject, or undecided at `max_runs`) the chunks after the decision
/// that a wave ran anyway are removed from the directory. A resumed campaign scans the
/// chunks it finds the same way, so it stops where an uninterrupted one does.
#[allow(clippy::too_many_arguments)]
pub(super) fn execute_sequential(
    plan: &Plan,
    mine: &Chunks,
    out: &Path,
    mut done: Done,
    pool: &rayon::ThreadPool,
    threads: usize,
    progress: &Progress,
    interrupt: Option<&AtomicUsize>,
    sprt: &crate::stats::sprt::Sprt,
) -> Result<(u64, u64), RunError> {
    use crate::stats::sprt::Decision;
    let chunk = plan.campaign.chunk_size.max(1);
    let wave = ((threads * LANES) as u64).div_ceil(chunk).max(1) as usize;
    // The passes and runs of the leading finished chunks, in order (grows with them).
    let mut tally: Vec<(u64, u64)> = Vec::new();
    let mut executed = 0;
    loop {
        let (mut passes, mut failures) = (0, 0);
        let mut missing = None;
        let mut decided = None;
        for (k, ch) in mine.iter().enumerate() {
            if !done.has(&ch) {
                missing = Some(k as u64);
                break;
            }
            if k == tally.len() {
                tally.push(chunk_tally(out, &ch)?);
            }
            let (p, n) = tally[k];
            passes += p;
            failures += n - p;
            if sprt.decide(passes, failures) != Decision::Continue {
                decided = Some(k as u64);
                break;
            }
        }
        let next = if decided.is_some() { None } else { missing };
        let Some(first_missing) = next else {
            let kept = decided.map_or(mine.len(), |k| k + 1);
            let kept_end = mine.first(kept).runs().end;
            let later: Vec<Range<u64>> = done
                .iter()
                .map(|(ch, _)| ch)
                .filter(|ch| ch.start >= kept_end && mine.contains(ch))
                .collect();
            if !later.is_empty() {
                // Unlist first: a process killed in between leaves only unlisted files,
                // which a resumed campaign writes over.
                for ch in &later {
                    done.remove(ch);
                }
                write_finished(out, &done)?;
                for ch in &later {
                    let p = tables::chunk_path(out, ch);
                    std::fs::remove_file(&p).map_err(super::error::write_err(&p))?;
                }
            }
            return Ok((kept, executed));
        };
        let batch: Vec<Chunks> = (first_missing..mine.len())
            .map(|k| mine.get(k))
            .filter(|ch| !done.has(ch))
            .take(wave)
            .map(|ch| Chunks::new(ch, chunk))
            .collect();
        executed += batch
            .iter()
            .map(|st| st.runs().end - st.runs().start)
            .sum::<u64>();
        done = execute_chunks(plan, &batch, out, done, pool, threads, progress, interrupt)?;
    }
}
