//! `adcs-mc run`: a campaign from its checks to its finished directory.

use super::chunks::{Done, execute_chunks, execute_sequential, read_finished, verify_chunk};
use super::error::{RunError, write_err};
use super::finalize::{Finished, finalize};
use super::manifest::{Manifest, SearchFacts, ShardId, identity_differences, machine};
use super::outdir::{
    DirState, FINAL_FILES, check_out, dir_state, lock_dir, remove_results, write_atomic,
};
use super::plan::Plan;
use super::progress::{Progress, ProgressMode};
use super::search::{execute_search, write_search_json};
use super::shard::{Chunks, Shard, layout};
use super::{TOOL_BUILD, TOOL_VERSION};
use crate::campaign::search::design::Settings;
use crate::campaign::spec::Campaign;
use crate::campaign::summary::RunFacts;
use crate::campaign::tables;
use crate::fsio;

use std::ops::Range;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;

/// Options of `adcs-mc run`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    pub resume: bool,
    pub force: bool,
    pub shard: Option<Shard>,
    /// What to show on stderr while the runs go (bar, lines or nothing).
    pub progress: ProgressMode,
    /// Test hook (see [`Plan::inject_panic`]); without it the environment variable
    /// `ADCS_MC_TEST_PANIC_RUN` names the run.
    #[cfg(feature = "test-hooks")]
    pub inject_panic: Option<u64>,
    /// Set to a signal number (by a signal handler) to stop: the runs in flight are cut
    /// short within [`crate::sim::watch::CHECK_EVERY`] steps and not kept.
    pub interrupt: Option<Arc<AtomicUsize>>,
    /// Wall-clock seconds a run may take (`--run-timeout`; overrides the campaign's
    /// `run_timeout_s`).
    pub run_timeout_s: Option<f64>,
}

/// Runs a campaign into `out`.
///
/// Everything the user gave is checked before anything is written (an input error
/// leaves the disk as it was). The manifest (with `complete: false`) is the first file
/// written, the chunk files and `chunks/finished.json` follow as runs finish, and the
/// final tables and the complete manifest come last; each file is replaced atomically
/// ([`fsio`]), so a process killed at any moment leaves a directory that `--resume`
/// continues. A failure after the start (disk full, read-only, a signal) is returned as
/// [`RunError::Incomplete`] with what is kept.
pub fn run_campaign(
    c: Campaign,
    campaign_file: &str,
    text: &str,
    out: &Path,
    opts: &RunOptions,
) -> Result<Finished, RunError> {
    execute(c, campaign_file, text, out, opts, None).map(|(f, _)| f)
}

/// A finished search: the campaign's tables and the search's answer.
#[derive(Debug, Clone)]
pub struct Searched {
    pub finished: Finished,
    pub answer: crate::campaign::search::Answer,
    /// `search.json` as written.
    pub json: serde_json::Value,
}

/// Runs the search `c` (a campaign [`crate::campaign::search::layout::prepare`]d for it)
/// into `out`: the same directory, checks, resume and failure handling as
/// [`run_campaign`], the runs placed batch by batch by the search, and `search.json`.
pub fn search_campaign(
    c: Campaign,
    settings: &Settings,
    campaign_file: &str,
    text: &str,
    out: &Path,
    opts: &RunOptions,
) -> Result<Searched, RunError> {
    if opts.shard.is_some() {
        return Err(RunError::Input(
            "--shard: a search places each batch from the outcomes of the ones before, so it cannot be split into shards".into(),
        ));
    }
    let (finished, searched) = execute(c, campaign_file, text, out, opts, Some(settings))?;
    let (answer, json) = searched.expect("a search");
    Ok(Searched {
        finished,
        answer,
        json,
    })
}

/// The most worker threads `--threads` takes: far above any machine's cores (a run is
/// CPU-bound, so more threads than cores gain nothing), far below the thousands that
/// exhaust a process's memory map or thread limit.
pub const MAX_THREADS: usize = 1024;

type SearchResult = Option<(crate::campaign::search::Answer, serde_json::Value)>;

fn execute(
    c: Campaign,
    campaign_file: &str,
    text: &str,
    out: &Path,
    opts: &RunOptions,
    search: Option<&Settings>,
) -> Result<(Finished, SearchResult), RunError> {
    let started = Instant::now();
    let mut ident = Manifest::new(&c, campaign_file, text, opts.shard);
    if let (Some(s), Some(layout)) = (search, &c.search) {
        ident.search = Some(SearchFacts {
            batch_size: s.batch,
            budget: s.budget,
            confidence: s.confidence,
            field: layout.field.clone(),
            from: layout.lattice.from,
            reliability: s.reliability,
            to: layout.lattice.to,
            tolerance: s.tolerance,
        });
        ident.total_runs = s.budget;
    }
    // The FMU is read and checked before anything is written (exit 2 on a bad one).
    let fmu = crate::campaign::fmu::open(&c)
        .map_err(|e| RunError::Input(e.to_string()))?
        .map(std::sync::Arc::new);
    ident.fmu = fmu.as_ref().map(|f| f.provenance.clone());
    let manifest_path = out.join("manifest.json");
    let threads = match opts.threads {
        Some(0) => return Err(RunError::Input("--threads 0: expected at least 1".into())),
        Some(t) if t > MAX_THREADS => {
            return Err(RunError::Input(format!(
                "--threads {t}: expected at most {MAX_THREADS} worker threads (each holds a stack and its runs' state; more than the cores gains nothing)"
            )));
        }
        Some(t) => t,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let run_timeout_s = match crate::campaign::spec::parse_run_timeout(opts.run_timeout_s) {
        Ok(t) => t.or(c.run_timeout_s),
        Err((v, want)) => {
            return Err(RunError::Input(format!(
                "--run-timeout {v}: expected {want}"
            )));
        }
    };
    let sprt = c
        .requirement
        .as_ref()
        .and_then(|r| r.sequential)
        .map(crate::stats::sprt::Sprt::from);
    if sprt.is_some() && opts.shard.is_some_and(|s| s.count > 1) {
        return Err(RunError::Input(
            "--shard: a campaign whose requirement is \"sequential\" decides on its runs in order and cannot be split into shards; run it whole".into(),
        ));
    }
    // Any N is valid, more shards than runs included (issue 7): such a shard finishes
    // with an empty table.
    let mut previous_wall = 0.0;
    // Held to the end of the campaign: from before the directory is looked at when it
    // exists, from its creation otherwise (below).
    let early_lock = lock_dir(out)?;
    let state = if opts.resume {
        let st = dir_state(out)?;
        match st {
            DirState::NotADirectory | DirState::Foreign => {
                check_out(out, false, "")?;
            }
            _ => {}
        }
        st
    } else {
        check_out(
            out,
            opts.force,
            "use --resume to continue that campaign or ",
        )?
    };
    let resuming = opts.resume && state == DirState::Campaign;
    if resuming {
        // A damaged manifest: which campaign the chunks are of is unknown.
        let m = Manifest::read(out).map_err(|e| {
            RunError::Input(format!(
                "{e}\n--resume cannot tell which campaign {} holds, so it changes nothing there; start afresh with --force (which replaces its results) or with a new --out",
                out.display()
            ))
        })?;
        if !m.same_identity(&ident) {
            let diffs = identity_differences(out, &m, &ident, text, &c.base, ("there", "now"));
            return Err(RunError::Input(format!(
                "{}: --resume refused: the directory holds results of a different campaign, and mixing them would give a wrong table:\n  - {}\n\
                 Resume with the campaign as it was (a copy is in {}), or start afresh with a new --out or with --force.",
                out.display(),
                diffs.join("\n  - "),
                out.join("campaign.json").display()
            )));
        }
        if m.shard != ident.shard {
            let show = |v: &Option<ShardId>| match v {
                None => "none (the whole campaign)".to_string(),
                Some(s) => format!("{}/{}", s.index, s.count),
            };
            return Err(RunError::Input(format!(
                "{}: --resume refused: the directory holds shard {} but this is shard {}",
                out.display(),
                show(&m.shard),
                show(&ident.shard)
            )));
        }
        previous_wall = m.total_wall_time_s;
    } else if state == DirState::Campaign {
        remove_results(out)?;
    }

    // Everything from here on writes; a failure keeps what is finished (Incomplete).
    // The directory's chunks, computed rather than listed (no per-chunk state up front).
    let mine = match search {
        Some(s) => Chunks::new(0..s.budget, c.chunk_size),
        None => layout(&c, opts.shard),
    };
    let total_mine = mine.runs().end - mine.runs().start;
    let incomplete = |cause: RunError| {
        if cause.is_input() {
            return cause;
        }
        let kept = read_finished(out).unwrap_or_default();
        let saved: Vec<Range<u64>> = kept
            .iter()
            .map(|(ch, _)| ch)
            .filter(|ch| mine.contains(ch))
            .collect();
        RunError::Incomplete {
            cause: Box::new(cause),
            saved_runs: saved.iter().map(|ch| ch.end - ch.start).sum(),
            total_runs: total_mine,
            saved_chunks: saved.len() as u64,
            total_chunks: mine.len(),
        }
    };
    let body = || -> Result<(Finished, SearchResult), RunError> {
        // Nothing was written up to here.
        std::fs::create_dir_all(out).map_err(write_err(out))?;
        let _late_lock = if early_lock.is_none() {
            lock_dir(out)?
        } else {
            None
        };
        fsio::remove_stale_temporaries(out);
        let mut manifest = Manifest {
            total_wall_time_s: previous_wall,
            ..ident.clone()
        };
        write_atomic(&manifest_path, manifest.to_json().as_bytes())?;
        for f in FINAL_FILES {
            let p = out.join(f);
            if p.exists() {
                std::fs::remove_file(&p).map_err(write_err(&p))?;
            }
        }
        let cd = tables::chunks_dir(out);
        std::fs::create_dir_all(&cd).map_err(write_err(&cd))?;
        fsio::remove_stale_temporaries(&cd);
        write_atomic(&out.join("campaign.json"), text.as_bytes())?;
        write_atomic(
            &out.join("base_scenario.json"),
            serde_json::to_string_pretty(&c.base)
                .expect("json")
                .as_bytes(),
        )?;

        let mut plan = Plan::new(c);
        plan.run_timeout_s = run_timeout_s;
        plan.workers = fmu
            .clone()
            .map(|f| std::sync::Arc::new(super::workers::WorkerPool::for_this_binary(f)));
        #[cfg(feature = "test-hooks")]
        {
            plan.inject_panic = opts.inject_panic.or_else(|| {
                std::env::var("ADCS_MC_TEST_PANIC_RUN")
                    .ok()
                    .and_then(|v| v.parse().ok())
            });
        }
        plan.identity = ident.identity_sha256();
        plan.table = Some(tables::TableIdentity::of_manifest(&ident));
        let mut done = Done::new();
        if resuming {
            match read_finished(out) {
                Err(e) => eprintln!(
                    "warning: {e}: which chunks are finished, and their checksums, are unknown, so every chunk is done again"
                ),
                Ok(listed) => {
                    for (ch, sha) in listed.iter() {
                        let path = tables::chunk_path(out, &ch);
                        if !mine.contains(&ch) {
                            // Only a directory edited by hand can list a chunk of another layout.
                            eprintln!(
                                "warning: {} is not a chunk of this directory's runs; ignored",
                                path.display()
                            );
                            continue;
                        }
                        match verify_chunk(out, &ch, sha, &plan.identity, &plan.columns) {
                            Ok(()) => done.insert(ch, sha.to_string()),
                            Err(e) => eprintln!(
                                "warning: {} is listed as finished but {e}; its runs are done again",
                                path.display()
                            ),
                        }
                    }
                }
            }
        }
        let done_before = done.len();
        let pending: Vec<Chunks> = mine.without(done.iter().map(|(ch, _)| ch));
        let to_run: u64 = pending
            .iter()
            .map(|st| st.runs().end - st.runs().start)
            .sum();
        let progress = Progress::new(opts.progress, total_mine, total_mine - to_run);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| RunError::Io {
                path: "(worker threads)".into(),
                source: std::io::Error::other(e.to_string()),
            })?;
        // The chunks the tables are made of: all of them, those the sequential test
        // kept, or those of the search's runs.
        let mut trace = None;
        let result = match (&sprt, search) {
            (_, Some(s)) => execute_search(
                &mut plan,
                out,
                done,
                &pool,
                threads,
                &progress,
                opts.interrupt.as_deref(),
                s,
            )
            .map(|(t, executed)| {
                let kept = Chunks::new(0..t.runs.len() as u64, plan.campaign.chunk_size).len();
                trace = Some(t);
                (kept, executed)
            }),
            (None, None) => execute_chunks(
                &plan,
                &pending,
                out,
                done,
                &pool,
                threads,
                &progress,
                opts.interrupt.as_deref(),
            )
            .map(|_| (mine.len(), to_run)),
            (Some(t), None) => execute_sequential(
                &plan,
                &mine,
                out,
                done,
                &pool,
                threads,
                &progress,
                opts.interrupt.as_deref(),
                t,
            ),
        };
        progress.finish(result.is_ok());
        let (kept, to_run) = result?;
        let kept = mine.first(kept);
        let kept_runs: u64 = kept.runs().end - kept.runs().start;
        let wall = started.elapsed().as_secs_f64();
        manifest.threads = Some(threads as u64);
        manifest.runs_executed = Some(to_run);
        manifest.wall_time_s = Some(wall);
        manifest.runs_per_s = Some(if wall > 0.0 {
            to_run as f64 / wall
        } else {
            0.0
        });
        manifest.total_wall_time_s = previous_wall + wall;
        manifest.resumed = Some(resuming && done_before > 0);
        let partial = opts
            .shard
            .filter(|s| s.count > 1)
            .map(|s| format!("shard {}/{}", s.index, s.count));
        let facts = RunFacts {
            campaign_file: campaign_file.to_string(),
            sha256: ident.campaign_sha256.clone(),
            tool_version: format!("{TOOL_VERSION} (build {TOOL_BUILD})"),
            threads,
            wall_time_s: previous_wall + wall,
            runs: kept_runs,
            partial: partial.clone(),
            machine: machine().cpu,
        };
        // Listed only now, every run done.
        let kept: Vec<Range<u64>> = kept.iter().collect();
        let mut f = finalize(
            &plan.campaign,
            out,
            &kept,
            manifest,
            &facts,
            partial.is_none(),
        )?;
        f.runs_executed = to_run;
        let searched = match (search, trace) {
            (Some(s), Some(t)) => {
                let layout = plan.campaign.search.as_ref().expect("a search");
                let answer =
                    crate::campaign::search::Answer::new(&layout.field, s, &layout.lattice, &t);
                let json = answer.to_json(&t);
                write_search_json(out, &json)?;
                Some((answer, json))
            }
            _ => None,
        };
        Ok((f, searched))
    };
    body().map_err(incomplete)
}
