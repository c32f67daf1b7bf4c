//! The worker/chunk writer: rayon workers run the pending chunks, finished chunks are
//! written and listed in `chunks/finished.json`.

use super::error::{RunError, table_write_err};
use super::manifest::read_json;
use super::outdir::write_atomic;
use super::plan::Plan;
use crate::campaign::tables::{self, RunRecord};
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

/// Finished chunks: first run -> end (exclusive).
pub(super) type Done = BTreeMap<u64, u64>;

/// Chunks listed as finished (`{"chunks": [[start, end], ...]}`, half-open run ranges)
/// whose files exist.
pub(super) fn read_finished(out: &Path) -> Done {
    let Ok(v) = read_json(&finished_path(out)) else {
        return Done::new();
    };
    let pair = |x: &Value| Some((x.get(0)?.as_u64()?, x.get(1)?.as_u64()?));
    v["chunks"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(pair)
                .filter(|(s, e)| s < e && tables::chunk_path(out, &(*s..*e)).exists())
                .collect()
        })
        .unwrap_or_default()
}

pub(super) fn write_finished(out: &Path, done: &Done) -> Result<(), RunError> {
    let v = json!({ "chunks": done.iter().map(|(s, e)| [*s, *e]).collect::<Vec<_>>() });
    write_atomic(
        &finished_path(out),
        serde_json::to_string(&v).expect("json").as_bytes(),
    )
}

/// Whether the chunk of runs `ch` in `out` is a readable table of exactly its runs with
/// this campaign's columns.
pub(super) fn check_chunk(plan: &Plan, out: &Path, ch: &Range<u64>) -> Result<(), String> {
    let df = read_frame(&tables::chunk_path(out, ch)).map_err(|e| e.to_string())?;
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    let want: Vec<String> = plan.columns.iter().map(|c| c.name.clone()).collect();
    if names != want {
        return Err("its columns are not this campaign's".into());
    }
    let ids = tables::u64_column(&df, tables::col::RUN_ID).map_err(|e| e.to_string())?;
    if !ids.iter().copied().eq(ch.clone()) {
        return Err("it does not hold exactly the chunk's runs".into());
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
    pending: &[Range<u64>],
    out: &Path,
    mut done: Done,
    pool: &rayon::ThreadPool,
    threads: usize,
    pb: Option<&indicatif::ProgressBar>,
    interrupt: Option<&AtomicUsize>,
) -> Result<Done, RunError> {
    // The k-th pending run is in the pending chunk `j` with `first[j] <= k < first[j + 1]`
    // (`first`: pending runs before each chunk).
    let first: Vec<u64> = pending
        .iter()
        .scan(0, |n, ch| {
            Some(std::mem::replace(n, *n + ch.end - ch.start))
        })
        .collect();
    let to_run: u64 = pending.iter().map(|ch| ch.end - ch.start).sum();
    let run_at = |k: u64| {
        let j = first.partition_point(|f| *f <= k) - 1;
        pending[j].start + (k - first[j])
    };
    let next = AtomicU64::new(0);
    let stop = std::sync::atomic::AtomicBool::new(false);
    let signalled = || interrupt.map(|i| i.load(Ordering::Relaxed)).unwrap_or(0);
    let (tx, rx) = std::sync::mpsc::sync_channel::<(u64, RunRecord)>(4 * threads);
    let mut open: std::collections::HashMap<usize, Vec<Option<RunRecord>>> = Default::default();
    let (mut failed, mut errors, mut received) = (0u64, 0u64, 0u64);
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
            failed += !rec.passed as u64;
            errors += (rec.status == Status::Error) as u64;
            if let Some(pb) = pb {
                pb.inc(1);
                pb.set_message(format!("{failed} failed ({errors} errors)"));
            }
            let j = pending.partition_point(|ch| ch.end <= run);
            let range = &pending[j];
            let slot = open
                .entry(j)
                .or_insert_with(|| vec![None; (range.end - range.start) as usize]);
            slot[(run - range.start) as usize] = Some(rec);
            if slot.iter().all(Option::is_some) {
                let recs: Vec<RunRecord> = open
                    .remove(&j)
                    .expect("open chunk")
                    .into_iter()
                    .map(|r| r.expect("complete"))
                    .collect();
                let cp = tables::chunk_path(out, range);
                let written = tables::write_chunk(out, range, &plan.columns, &recs)
                    .map_err(table_write_err(&cp))
                    .and_then(|_| {
                        done.insert(range.start, range.end);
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
fn chunk_tally(out: &Path, ch: &Range<u64>) -> Result<(u64, u64), RunError> {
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
    mine: &[Range<u64>],
    out: &Path,
    mut done: Done,
    pool: &rayon::ThreadPool,
    threads: usize,
    pb: Option<&indicatif::ProgressBar>,
    interrupt: Option<&AtomicUsize>,
    sprt: &crate::stats::sprt::Sprt,
) -> Result<(usize, u64), RunError> {
    use crate::stats::sprt::Decision;
    let chunk = plan.campaign.chunk_size.max(1);
    let wave = ((threads * LANES) as u64).div_ceil(chunk).max(1) as usize;
    let mut tally: Vec<Option<(u64, u64)>> = vec![None; mine.len()];
    let mut executed = 0;
    loop {
        let (mut passes, mut failures) = (0, 0);
        let mut missing = None;
        let mut decided = None;
        for (k, ch) in mine.iter().enumerate() {
            if done.get(&ch.start) != Some(&ch.end) {
                missing = Some(k);
                break;
            }
            let (p, n) = match tally[k] {
                Some(t) => t,
                None => *tally[k].insert(chunk_tally(out, ch)?),
            };
            passes += p;
            failures += n - p;
            if sprt.decide(passes, failures) != Decision::Continue {
                decided = Some(k);
                break;
            }
        }
        let next = if decided.is_some() { None } else { missing };
        let Some(first_missing) = next else {
            let kept = decided.map_or(mine.len(), |k| k + 1);
            let later: Vec<&Range<u64>> = mine[kept..]
                .iter()
                .filter(|ch| done.get(&ch.start) == Some(&ch.end))
                .collect();
            if !later.is_empty() {
                // Unlist first: a process killed in between leaves only unlisted files,
                // which a resumed campaign writes over.
                for ch in &later {
                    done.remove(&ch.start);
                }
                write_finished(out, &done)?;
                for ch in later {
                    let p = tables::chunk_path(out, ch);
                    std::fs::remove_file(&p).map_err(super::error::write_err(&p))?;
                }
            }
            return Ok((kept, executed));
        };
        let batch: Vec<Range<u64>> = mine[first_missing..]
            .iter()
            .filter(|ch| done.get(&ch.start) != Some(&ch.end))
            .take(wave)
            .cloned()
            .collect();
        executed += batch.iter().map(|ch| ch.end - ch.start).sum::<u64>();
        done = execute_chunks(plan, &batch, out, done, pool, threads, pb, interrupt)?;
    }
}
