//! The runs of `adcs-mc search`: each batch the design places
//! ([`crate::campaign::search::drive`]) is run as chunks by the campaign's workers, and
//! its outcomes are read back from the chunk files in run order.
//!
//! A resumed search replays the design from the chunks it finds: the first batch is
//! the same spread, its outcomes (read from its chunks) give the same second batch, and
//! so on, so it ends where an uninterrupted search does. A chunk whose runs are not at
//! the rates the design gives them (a directory edited by hand) is run again.

use super::chunks::{Done, chunk_read_err, execute_chunks, read_chunk, write_finished};
use super::error::RunError;
use super::outdir::write_atomic;
use super::plan::Plan;
use super::progress::Progress;
use super::shard::Chunks;
use crate::campaign::search::design::Settings;
use crate::campaign::search::{Answer, Trace, drive};
use crate::campaign::tables;
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::AtomicUsize;

/// The search's answer so far or at its end.
pub(super) fn write_search_json(out: &Path, json: &serde_json::Value) -> Result<(), RunError> {
    let text = serde_json::to_string_pretty(json).expect("json");
    write_atomic(&out.join("search.json"), text.as_bytes())
}

/// Outcomes of the runs of chunk `ch`, after checking that they ran at the rates and in
/// the batch the plan gives them.
fn chunk_outcomes(plan: &Plan, out: &Path, ch: &Range<u64>) -> Result<Vec<bool>, RunError> {
    let path = tables::chunk_path(out, ch);
    let err = |e: String| chunk_read_err(&path, e);
    let df = read_chunk(out, ch)?;
    let c = &plan.campaign;
    let layout = c.search.as_ref().expect("a search");
    let rates = tables::f64_column(&df, &c.grid[0].column).map_err(|e| err(e.to_string()))?;
    let batches = tables::u64_column(&df, "batch").map_err(|e| err(e.to_string()))?;
    for (j, run) in ch.clone().enumerate() {
        let i = run as usize;
        let want = layout.lattice.level(layout.levels[i] as usize);
        if rates.get(j) != Some(&want) || batches.get(j) != Some(&(layout.batches[i] as u64)) {
            return Err(err(format!(
                "run {run} is not at {want} in batch {} as the search places it",
                layout.batches[i]
            )));
        }
    }
    tables::bool_column(&df, tables::col::PASSED).map_err(|e| err(e.to_string()))
}

/// Runs the search, batch by batch, reusing the finished chunks in `done` (a resume).
/// Returns the trace and how many runs this call executed.
#[allow(clippy::too_many_arguments)]
pub(super) fn execute_search(
    plan: &mut Plan,
    out: &Path,
    mut done: Done,
    pool: &rayon::ThreadPool,
    threads: usize,
    progress: &Progress,
    interrupt: Option<&AtomicUsize>,
    s: &Settings,
) -> Result<(Trace, u64), RunError> {
    let layout = plan.campaign.search.clone().expect("a search");
    let (field, lattice) = (layout.field, layout.lattice);
    let mut executed = 0;
    let trace = drive(
        s,
        &lattice,
        |b| {
            let c = &mut plan.campaign;
            c.search
                .as_mut()
                .expect("a search")
                .push_batch(b.index, &b.levels);
            let runs = b.first_run..b.first_run + b.levels.len() as u64;
            let chunks = c.chunks_of(runs);
            let mut pending = Vec::new();
            let mut outcomes: Vec<Option<Vec<bool>>> = vec![None; chunks.len()];
            for (k, ch) in chunks.iter().enumerate() {
                if done.has(ch) {
                    match chunk_outcomes(plan, out, ch) {
                        Ok(v) => outcomes[k] = Some(v),
                        Err(e) => {
                            eprintln!("warning: {e}; its runs are done again");
                            done.remove(ch);
                            write_finished(out, &done)?;
                            pending.push(ch.clone());
                        }
                    }
                } else {
                    pending.push(ch.clone());
                }
            }
            let reused: u64 = chunks
                .iter()
                .zip(&outcomes)
                .filter(|(_, o)| o.is_some())
                .map(|(ch, _)| ch.end - ch.start)
                .sum();
            progress.set_done(b.first_run + reused);
            executed += pending.iter().map(|ch| ch.end - ch.start).sum::<u64>();
            let size = plan.campaign.chunk_size;
            let stretches: Vec<Chunks> = pending
                .into_iter()
                .map(|ch| Chunks::new(ch, size))
                .collect();
            done = execute_chunks(
                plan,
                &stretches,
                out,
                std::mem::take(&mut done),
                pool,
                threads,
                progress,
                interrupt,
            )?;
            let mut all = Vec::with_capacity(b.levels.len());
            for (ch, o) in chunks.iter().zip(outcomes) {
                match o {
                    Some(v) => all.extend(v),
                    None => all.extend(chunk_outcomes(plan, out, ch)?),
                }
            }
            Ok(all)
        },
        |t| {
            if let Some((x, lo)) = t.progress.last() {
                progress.set_message(format!(
                    "batch {}: x_{} = {} (lower bound {})",
                    t.batches.len(),
                    crate::stats::short(s.reliability),
                    crate::stats::short(*x),
                    lo.map_or("-".into(), crate::stats::short)
                ));
            }
            let answer = Answer::new(&field, s, &lattice, t);
            write_search_json(out, &answer.to_json(t))
        },
    )?;
    Ok((trace, executed))
}
