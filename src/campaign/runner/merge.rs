//! `adcs-mc merge`: the finished chunks of every shard into one directory.

use super::chunks::{Done, read_finished, verify_chunk, write_finished};
use super::error::{RunError, io_err, write_err};
use super::finalize::{Finished, finalize};
use super::manifest::{Manifest, MergedShard, identity_differences, load_from_dir};
use super::outdir::{DirState, check_out, lock_dir, remove_results, write_atomic};
use super::shard::{Shard, show_runs, show_runs_verb};
use super::verify::final_file_problems;
use super::{TOOL_BUILD, TOOL_VERSION, sha256_hex};
use crate::campaign::summary::RunFacts;
use crate::campaign::tables;

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Merges shard directories into `out` (see the module documentation).
pub fn merge(shards: &[PathBuf], out: &Path, force: bool) -> Result<Finished, RunError> {
    if shards.is_empty() {
        return Err(RunError::Input("merge: no shard directories given".into()));
    }
    let (c, text, first) = load_from_dir(&shards[0]).map_err(|e| match e {
        RunError::Input(e) if shards[0].join("manifest.json").is_file() => {
            damaged_manifest(&shards[0], e)
        }
        e => e,
    })?;
    // Every table of every shard carries this identity (shards share it).
    let identity = first.identity_sha256();
    let columns = tables::run_columns(&c.input_columns());
    // First run of each finished chunk -> (end, directory holding it, its SHA-256).
    let mut owner: BTreeMap<u64, (u64, PathBuf, String)> = Default::default();
    let mut wall_sum = 0.0;
    let mut wall_max: f64 = 0.0;
    let mut threads_max = 0u64;
    let mut parts = Vec::new();
    let mut given: Vec<GivenShard> = Vec::new();
    for s in shards {
        // A manifest that is there but not one names its field (Input).
        let m = Manifest::read(s).map_err(|e| match e {
            RunError::Input(e) => damaged_manifest(s, e),
            _ => RunError::Input(format!(
                "{}: no readable manifest.json; not a campaign output directory",
                s.display()
            )),
        })?;
        if !m.same_identity(&first) {
            let (l0, l1) = (
                format!("in {}", s.display()),
                format!("in {}", shards[0].display()),
            );
            let diffs = identity_differences(s, &m, &first, &text, &c.base, (&l0, &l1));
            return Err(RunError::Input(format!(
                "{}: a different campaign from {}; shards of one campaign must share campaign file, base scenario, seed, tool version and chunk size:\n  - {}",
                s.display(),
                shards[0].display(),
                diffs.join("\n  - ")
            )));
        }
        // Nothing a shard holds is trusted before it is checked: a damaged list, a chunk
        // or a final table that does not match its checksum or identity is refused.
        let redo = redo_hint(s, &m);
        let finished = read_finished(s).map_err(|e| {
            RunError::Input(format!(
                "{e}: merge cannot tell which of its chunks are sound; {redo}"
            ))
        })?;
        for (ch, sha) in finished.iter() {
            if let Err(e) = verify_chunk(s, &ch, sha, &identity, &columns) {
                return Err(RunError::Mismatch {
                    head: format!("merge: refused: {} is not sound", s.display()),
                    problems: vec![
                        format!("{}: {e}", tables::chunk_path(s, &ch).display()),
                        redo.clone(),
                    ],
                });
            }
            if let Some((e, prev, _)) = owner.insert(ch.start, (ch.end, s.clone(), sha.into())) {
                return Err(RunError::Input(format!(
                    "{} in both {} and {}; give each shard once",
                    show_runs_verb(&(ch.start..e.min(ch.end))),
                    prev.display(),
                    s.display()
                )));
            }
        }
        if m.complete {
            let mut problems = final_file_problems(s, &m);
            if !problems.is_empty() {
                problems.push(redo);
                return Err(RunError::Mismatch {
                    head: format!("merge: refused: {} is not sound", s.display()),
                    problems,
                });
            }
        }
        given.push(GivenShard {
            dir: s.clone(),
            shard: m.shard.map(Shard::from),
            complete: m.complete,
            finished: finished.len() as u64,
            campaign_file: m.campaign_file.clone(),
        });
        let w = m.total_wall_time_s;
        wall_sum += w;
        wall_max = wall_max.max(w);
        threads_max = threads_max.max(m.threads.unwrap_or(0));
        parts.push(MergedShard {
            dir: s.display().to_string(),
            shard: m.shard,
            threads: m.threads,
            wall_time_s: w,
        });
    }
    // The chunks must tile 0..total: no overlap (shards of different N given together)
    // and gaps are the missing runs.
    let mut missing: Vec<Range<u64>> = Vec::new();
    let mut at = 0u64;
    let mut last_dir: Option<&PathBuf> = None;
    for (start, (end, dir, _)) in &owner {
        if *start < at {
            return Err(RunError::Input(format!(
                "{} in both {} and {}; the directories are not shards of one split (give the K/N shards of one N, each once)",
                show_runs_verb(&(*start..at.min(*end))),
                last_dir.expect("an earlier chunk").display(),
                dir.display()
            )));
        }
        if *start > at {
            missing.push(at..*start);
        }
        at = *end;
        last_dir = Some(dir);
    }
    if at < c.total_runs() {
        missing.push(at..c.total_runs());
    }
    if let Some(e) = unfinished_shards(c.total_runs(), c.chunk_size, &missing, &given) {
        return Err(RunError::Input(e));
    }
    if let Ok(o) = out.canonicalize() {
        for s in shards {
            if s.canonicalize().is_ok_and(|p| p == o) {
                return Err(RunError::Input(format!(
                    "--out {}: is one of the shard directories being merged; merge into a new directory",
                    out.display()
                )));
            }
        }
    }
    let early_lock = lock_dir(out)?;
    // A merge that was stopped before its end is this command's own work: the same
    // merge redoes it, with or without --force (as the Slurm merge job, requeued, does).
    let unfinished_merge =
        Manifest::read(out).is_ok_and(|m| !m.complete && m.merged_from.is_some());
    if check_out(out, force || unfinished_merge, "use ")? == DirState::Campaign {
        remove_results(out)?;
    }
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let _late_lock = if early_lock.is_none() {
        lock_dir(out)?
    } else {
        None
    };
    // The manifest first (`complete: false`), as `run` writes it: a merge stopped at
    // any later write leaves a directory that the same merge redoes.
    let started = Manifest {
        merged_from: Some(parts.clone()),
        ..Manifest::new(&c, &first.campaign_file, &text, None)
    };
    write_atomic(&out.join("manifest.json"), started.to_json().as_bytes())?;
    let cd = tables::chunks_dir(out);
    std::fs::create_dir_all(&cd).map_err(write_err(&cd))?;
    write_atomic(&out.join("campaign.json"), text.as_bytes())?;
    write_atomic(
        &out.join("base_scenario.json"),
        serde_json::to_string_pretty(&c.base)
            .expect("json")
            .as_bytes(),
    )?;
    if first.search.is_some() {
        // A search's rates are in its search.json (`layout::from_dir` reads them back).
        let src = shards[0].join("search.json");
        let bytes = std::fs::read(&src).map_err(io_err(&src))?;
        write_atomic(&out.join("search.json"), &bytes)?;
    }
    let mut all = Done::new();
    for (start, (end, dir, sha)) in &owner {
        let ch = *start..*end;
        let src = tables::chunk_path(dir, &ch);
        let dst = tables::chunk_path(out, &ch);
        let bytes = std::fs::read(&src).map_err(io_err(&src))?;
        if sha256_hex(&bytes) != *sha {
            return Err(RunError::Mismatch {
                head: "merge: refused".into(),
                problems: vec![format!(
                    "{}: changed while it was being merged (its SHA-256 is no longer the one in chunks/finished.json)",
                    src.display()
                )],
            });
        }
        write_atomic(&dst, &bytes)?;
        all.insert(ch, sha.clone());
    }
    write_finished(out, &all)?;
    let manifest = Manifest {
        merged_from: Some(parts),
        threads: Some(threads_max),
        wall_time_s: Some(wall_max),
        total_wall_time_s: wall_sum,
        runs_executed: Some(0),
        runs_per_s: Some(if wall_sum > 0.0 {
            c.total_runs() as f64 / wall_sum
        } else {
            0.0
        }),
        search: first.search.clone(),
        total_runs: if first.search.is_some() {
            first.total_runs
        } else {
            c.total_runs()
        },
        ..Manifest::new(&c, &first.campaign_file, &text, None)
    };
    let facts = RunFacts {
        campaign_file: first.campaign_file.clone(),
        sha256: manifest.campaign_sha256.clone(),
        tool_version: format!("{TOOL_VERSION} (build {TOOL_BUILD})"),
        threads: threads_max as usize,
        wall_time_s: wall_sum,
        runs: c.total_runs(),
        partial: None,
        machine: format!("merged from {} shard directories", shards.len()),
    };
    let chunks: Vec<Range<u64>> = all.iter().map(|(ch, _)| ch).collect();
    finalize(&c, out, &chunks, manifest, &facts, true)
}

/// A shard whose manifest is damaged (`why`): what merge does about it.
fn damaged_manifest(dir: &Path, why: String) -> RunError {
    RunError::Input(format!(
        "{why}\nmerge refuses this shard (which campaign its chunks are of is unknown) and writes nothing; run the shard again with adcs-mc run ... --out {} --force",
        dir.display()
    ))
}

/// How a shard directory whose results do not verify is redone: its own `run --resume`
/// verifies every chunk and redoes those that do not match.
fn redo_hint(dir: &Path, m: &Manifest) -> String {
    let shard = m
        .shard
        .map(|s| format!(" --shard {}/{}", s.index, s.count))
        .unwrap_or_default();
    format!(
        "redo what does not match with: adcs-mc run {}{shard} --out {} --resume (it verifies every chunk and redoes those that do not match), then merge again",
        m.campaign_file,
        dir.display()
    )
}

/// What `merge` knows of one shard directory it was given.
pub(super) struct GivenShard {
    dir: PathBuf,
    /// None for the output of an unsharded run.
    shard: Option<Shard>,
    /// Whether its run completed (manifest `complete: true`).
    complete: bool,
    /// Chunks listed as finished there.
    finished: u64,
    campaign_file: String,
}

/// Why the shards `given` cannot be merged yet (the runs `missing` of `total`, chunks of
/// `cs`), naming each shard that is unfinished and, when the given shards are all K/N of
/// one N, each shard that is missing; None if every run is there and every shard's run
/// completed.
pub(super) fn unfinished_shards(
    total: u64,
    cs: u64,
    missing: &[Range<u64>],
    given: &[GivenShard],
) -> Option<String> {
    let mut lines = Vec::new();
    for g in given.iter().filter(|g| !g.complete) {
        let what = match g.shard {
            Some(s) => {
                let r = s.runs(total);
                let mine = (r.end - r.start).div_ceil(cs);
                format!(
                    "shard {}/{} ({}) is unfinished: {} of {mine} chunks done",
                    s.index,
                    s.count,
                    g.dir.display(),
                    g.finished
                )
            }
            None => format!(
                "{} is unfinished: {} of {} chunks done",
                g.dir.display(),
                g.finished,
                total.div_ceil(cs)
            ),
        };
        let shard_arg = g
            .shard
            .map(|s| format!(" --shard {}/{}", s.index, s.count))
            .unwrap_or_default();
        lines.push(format!(
            "{what}; resume it: adcs-mc run {}{shard_arg} --out {} --resume",
            g.campaign_file,
            g.dir.display()
        ));
    }
    let counts: BTreeSet<Option<u64>> = given.iter().map(|g| g.shard.map(|s| s.count)).collect();
    if let (1, Some(Some(n))) = (counts.len(), counts.first()) {
        let present: BTreeSet<u64> = given
            .iter()
            .filter_map(|g| g.shard.map(|s| s.index))
            .collect();
        for k in (1..=*n).filter(|k| !present.contains(k)) {
            let r = Shard {
                index: k,
                count: *n,
            }
            .runs(total);
            if r.is_empty() || !missing.iter().any(|m| m.start < r.end && r.start < m.end) {
                continue;
            }
            let file = given
                .first()
                .map(|g| g.campaign_file.as_str())
                .unwrap_or("CAMPAIGN.json");
            lines.push(format!(
                "shard {k}/{n} is missing: no directory given for it ({}); run it: adcs-mc run {file} --shard {k}/{n} --out DIR",
                show_runs(&r)
            ));
        }
    }
    if missing.is_empty() && lines.is_empty() {
        return None;
    }
    let mut head = String::from("merge: refused: the shards are not all finished");
    if !missing.is_empty() {
        let count: u64 = missing.iter().map(|m| m.end - m.start).sum();
        let list: Vec<String> = missing.iter().take(10).map(show_runs).collect();
        head += &format!(
            " ({count} of {total} runs are missing: {}{})",
            list.join(", "),
            if missing.len() > 10 { ", ..." } else { "" }
        );
    }
    if lines.is_empty() {
        lines.push(
            "give the directories of all the shards (adcs-mc run --shard K/N), finished".into(),
        );
    }
    Some(format!("{head}:\n  - {}", lines.join("\n  - ")))
}

#[cfg(test)]
// The missing-run lists are slices of ranges; one range is a list of one.
#[allow(clippy::single_range_in_vec_init)]
mod tests {
    use super::*;

    fn given(k: u64, n: u64, complete: bool, finished: u64) -> GivenShard {
        GivenShard {
            dir: PathBuf::from(format!("out/shards/{k}")),
            shard: Some(Shard { index: k, count: n }),
            complete,
            finished,
            campaign_file: "c.json".into(),
        }
    }

    #[test]
    fn merge_names_the_missing_and_unfinished_shards() {
        // 32 runs in chunks of 4, 4 shards of 8 runs (2 chunks): shard 2 killed after one
        // chunk (runs 12-15 missing), shard 4 never started (runs 24-31 missing).
        let g = vec![
            given(1, 4, true, 2),
            given(2, 4, false, 1),
            given(3, 4, true, 2),
        ];
        let e = unfinished_shards(32, 4, &[12..16, 24..32], &g).unwrap();
        assert!(
            e.contains("12 of 32 runs are missing: runs 12-15, runs 24-31"),
            "{e}"
        );
        assert!(
            e.contains("shard 2/4 (out/shards/2) is unfinished: 1 of 2 chunks done"),
            "{e}"
        );
        assert!(
            e.contains("adcs-mc run c.json --shard 2/4 --out out/shards/2 --resume"),
            "{e}"
        );
        assert!(
            e.contains("shard 4/4 is missing: no directory given for it (runs 24-31)"),
            "{e}"
        );
        assert!(!e.contains("shard 1/4") && !e.contains("shard 3/4"), "{e}");
        // Every run there, but one shard's run never completed (killed while finishing).
        let g = vec![given(1, 2, true, 1), given(2, 2, false, 1)];
        let e = unfinished_shards(8, 4, &[], &g).unwrap();
        assert!(
            e.contains("shard 2/2 (out/shards/2) is unfinished: 1 of 1 chunks done"),
            "{e}"
        );
        assert!(!e.contains("missing"), "{e}");
        // All done.
        let g = vec![given(2, 2, true, 1), given(1, 2, true, 1)];
        assert!(unfinished_shards(8, 4, &[], &g).is_none());
        // Shards of different N: runs are named, not shards.
        let g = vec![given(1, 2, true, 2), given(2, 4, true, 1)];
        let e = unfinished_shards(16, 4, &[12..16], &g).unwrap();
        assert!(e.contains("4 of 16 runs are missing: runs 12-15)"), "{e}");
        assert!(!e.contains("shard 4/4"), "{e}");
        // With 2 runs and N = 4 shards 1 and 3 are empty, shard 2 has run 0, shard 4 run 1:
        // an empty shard is never reported missing.
        let g = vec![given(4, 4, true, 1)];
        let e = unfinished_shards(2, 4, &[0..1], &g).unwrap();
        assert!(
            e.contains("shard 2/4 is missing: no directory given for it (run 0)"),
            "{e}"
        );
        assert!(!e.contains("shard 1/4") && !e.contains("shard 3/4"), "{e}");
    }
}
