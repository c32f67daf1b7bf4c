//! `adcs-mc verify DIR`, and the checks of a complete directory's final files that
//! `merge` makes on every shard it reads.

use super::chunks::{read_finished, verify_chunk};
use super::error::RunError;
use super::manifest::{Manifest, read_json};
use super::shard::{Shard, show_runs};
use super::{load_from_dir, sha256_file, sha256_hex};
use crate::campaign::tables::{self, TableIdentity};
use crate::sim::parquet::read_frame;
use std::path::Path;

/// What `verify` found in a sound directory.
#[derive(Debug, Clone)]
pub struct Verified {
    /// Chunks listed in `chunks/finished.json`, each matching its checksum.
    pub chunks: u64,
    /// Final files matching the checksums of the manifest.
    pub files: u64,
    pub runs: u64,
    pub passes: u64,
    /// The campaign identity every table carries.
    pub identity: String,
}

/// The final files of the complete directory `dir` (manifest `m`) against the checksums
/// the manifest records, and its tables' identity metadata against the campaign's;
/// one line per mismatch, naming the file and what differs.
pub(super) fn final_file_problems(dir: &Path, m: &Manifest) -> Vec<String> {
    let mut problems = Vec::new();
    let Some(sums) = &m.checksums else {
        problems.push(format!(
            "{}: records no checksums of the final files (written by a build before they were recorded, or edited)",
            dir.join("manifest.json").display()
        ));
        return problems;
    };
    let identity = m.identity_sha256();
    for (name, want) in sums {
        let path = dir.join(name);
        match sha256_file(&path) {
            Err(e) => problems.push(format!("{}: cannot be read: {e}", path.display())),
            Ok(h) if h != *want => problems.push(format!(
                "{}: its SHA-256 is {h}, not the {want} recorded in manifest.json (the file changed since it was written)",
                path.display()
            )),
            Ok(_) if name.ends_with(".parquet") => match TableIdentity::read(&path) {
                Ok(Some(id)) if id.campaign == identity => {}
                Ok(found) => problems.push(format!(
                    "{}: carries the campaign identity {} in its metadata, not this directory's {identity}",
                    path.display(),
                    found.map_or("(none)".into(), |i| i.campaign)
                )),
                Err(e) => problems.push(format!("{}: cannot be read: {e}", path.display())),
            },
            Ok(_) => {}
        }
    }
    problems
}

/// Checks the finished campaign directory `dir`: the manifest (complete, its campaign and
/// base scenario hashes against the stored copies), every chunk listed in
/// `chunks/finished.json` (checksum, identity, columns, runs), the final files against
/// the manifest's checksums, and that the tables agree (runs.parquet holds the chunks'
/// rows in order, and its run and pass counts are the summary's and the manifest's).
/// Any mismatch is [`RunError::Mismatch`] listing every one.
pub fn verify(dir: &Path) -> Result<Verified, RunError> {
    let mp = dir.join("manifest.json");
    if !mp.is_file() {
        return Err(RunError::Input(format!(
            "{}: no manifest.json; not a campaign output directory",
            dir.display()
        )));
    }
    let m = Manifest::read(dir)?;
    let mut problems = Vec::new();
    if !m.complete {
        problems.push(format!(
            "{}: the campaign is not complete (\"complete\": false); continue it with adcs-mc run {} --out {} --resume",
            mp.display(),
            m.campaign_file,
            dir.display()
        ));
    }
    let cp = dir.join("campaign.json");
    match std::fs::read(&cp) {
        Ok(b) if sha256_hex(&b) != m.campaign_sha256 => problems.push(format!(
            "{}: its SHA-256 is {}, not the campaign_sha256 {} of manifest.json",
            cp.display(),
            sha256_hex(&b),
            m.campaign_sha256
        )),
        Ok(_) => {}
        Err(e) => problems.push(format!("{}: cannot be read: {e}", cp.display())),
    }
    let bp = dir.join("base_scenario.json");
    match read_json(&bp) {
        Ok(v) => {
            let h = sha256_hex(serde_json::to_string(&v).expect("json").as_bytes());
            if h != m.base_scenario_sha256 {
                problems.push(format!(
                    "{}: its hash is {h}, not the base_scenario_sha256 {} of manifest.json",
                    bp.display(),
                    m.base_scenario_sha256
                ));
            }
        }
        Err(e) => problems.push(e.to_string()),
    }
    let identity = m.identity_sha256();
    let columns = match load_from_dir(dir) {
        Ok((c, _, _)) => Some(tables::run_columns(&c.input_columns())),
        Err(e) => {
            problems.push(format!("the stored campaign cannot be read: {e}"));
            None
        }
    };
    // The chunks: each sound, and together the directory's runs from its first, in order.
    let first_run = m
        .shard
        .map_or(0, |s| Shard::from(s).runs(m.total_runs).start);
    let mut chunks = Vec::new();
    match read_finished(dir) {
        Err(e) => problems.push(e.to_string()),
        Ok(done) => {
            let mut at = first_run;
            for (ch, sha) in done.iter() {
                let path = tables::chunk_path(dir, &ch);
                if ch.start != at {
                    problems.push(format!(
                        "{}: chunks/finished.json lists {} next, where run {at} was expected",
                        path.display(),
                        show_runs(&ch)
                    ));
                }
                at = ch.end;
                if let Some(cols) = &columns
                    && let Err(e) = verify_chunk(dir, &ch, sha, &identity, cols)
                {
                    problems.push(format!("{}: {e}", path.display()));
                    continue;
                }
                chunks.push(ch);
            }
        }
    }
    let file_problems = final_file_problems(dir, &m);
    let files = m.checksums.as_ref().map_or(0, |s| s.len() as u64);
    problems.extend(file_problems);
    // The tables agree with each other, the chunks and the manifest.
    let (mut runs, mut passes) = (0, 0);
    let rp = dir.join("runs.parquet");
    match read_frame(&rp) {
        Err(e) => problems.push(e.to_string()),
        Ok(df) => {
            runs = df.height() as u64;
            let ids = tables::u64_column(&df, tables::col::RUN_ID).unwrap_or_default();
            if !ids.iter().copied().eq(first_run..first_run + runs) {
                problems.push(format!(
                    "{}: its run_id column is not the runs {first_run} to {} in order",
                    rp.display(),
                    first_run + runs
                ));
            }
            passes = tables::bool_column(&df, tables::col::PASSED)
                .map(|p| p.iter().filter(|x| **x).count() as u64)
                .unwrap_or(0);
            let listed: u64 = chunks.iter().map(|ch| ch.end - ch.start).sum();
            if listed == runs && chunks.first().is_none_or(|ch| ch.start == first_run) {
                for ch in &chunks {
                    let part =
                        df.slice((ch.start - first_run) as i64, (ch.end - ch.start) as usize);
                    let same = read_frame(&tables::chunk_path(dir, ch))
                        .is_ok_and(|c| c.equals_missing(&part));
                    if !same {
                        problems.push(format!(
                            "{}: its {} differ from those of {}",
                            rp.display(),
                            show_runs(ch),
                            tables::chunk_path(dir, ch).display()
                        ));
                    }
                }
            } else if problems.is_empty() {
                problems.push(format!(
                    "{}: holds {runs} runs, the sound chunks listed {listed}",
                    rp.display()
                ));
            }
            if let Some(r) = m.results
                && (r.runs != runs || r.passes != passes)
            {
                problems.push(format!(
                    "{}: holds {runs} runs of which {passes} passed; manifest.json says {} and {}",
                    rp.display(),
                    r.runs,
                    r.passes
                ));
            }
        }
    }
    let sp = dir.join("summary.parquet");
    match read_frame(&sp) {
        Err(e) => problems.push(e.to_string()),
        Ok(df) => {
            let sum = |name: &str| {
                tables::u64_column(&df, name)
                    .map(|v| v.iter().sum::<u64>())
                    .unwrap_or(u64::MAX)
            };
            let (sr, spass) = (sum(tables::col::RUNS), sum("passes"));
            if sr != runs || spass != passes {
                problems.push(format!(
                    "{}: counts {sr} runs and {spass} passes; runs.parquet holds {runs} and {passes}",
                    sp.display()
                ));
            }
        }
    }
    if !problems.is_empty() {
        return Err(RunError::Mismatch {
            head: format!("{}: does not verify", dir.display()),
            problems,
        });
    }
    Ok(Verified {
        chunks: chunks.len() as u64,
        files,
        runs,
        passes,
        identity,
    })
}
