//! `adcs-mc status DIR`: how far an output folder is and how to continue it, in words.

use super::search::{Continue, continue_search};
use crate::campaign::runner::{DirStatus, State};
use std::path::Path;

/// What `status` prints for the folder `dir`.
pub fn describe(dir: &Path, s: &DirStatus) -> String {
    let m = &s.manifest;
    let what = match (&m.search, &m.merged_from, &m.shard) {
        (Some(_), _, _) => "search".to_string(),
        (None, Some(_), _) => "merged campaign".to_string(),
        (None, None, Some(sh)) if sh.count > 1 => {
            format!("shard {}/{} of campaign", sh.index, sh.count)
        }
        _ => "campaign".to_string(),
    };
    let failed = s
        .failures
        .map_or(String::new(), |f| format!(", {f} of them failed"));
    let mut out = format!(
        "{}: {what} \"{}\" (seed {}): {} of {} chunks, {} of {} runs done{failed}\n",
        dir.display(),
        m.name,
        m.seed,
        s.chunks_done,
        s.chunks_total,
        s.runs_done,
        m.total_runs,
    );
    match s.state {
        State::Complete => out.push_str(&format!(
            "complete: results in {} (runs.parquet, summary.parquet, robustness.md)\n",
            dir.display()
        )),
        State::Running => out.push_str(&format!(
            "running: another adcs-mc process is writing it (if that process is stopped, continue with:\n  {})\n",
            resume_command(dir, s)
        )),
        State::Stopped => out.push_str(&format!(
            "not complete and no process is writing it (interrupted or killed); continue with:\n  {}\n",
            resume_command(dir, s)
        )),
    }
    if s.state != State::Complete {
        let campaign = Path::new(&m.campaign_file);
        let same = crate::campaign::runner::sha256_file(campaign)
            .is_ok_and(|sha| sha == m.campaign_sha256);
        if !same {
            out.push_str(&format!(
                "note: {} is not here or has changed since (the command names it as the campaign named it; run it from the folder it ran in); the campaign as it ran is {}\n",
                campaign.display(),
                dir.join("campaign.json").display()
            ));
        }
    }
    for n in &s.notes {
        out.push_str(&format!("note: {n}\n"));
    }
    out
}

/// The command that continues the folder's campaign or search.
pub fn resume_command(dir: &Path, s: &DirStatus) -> String {
    let m = &s.manifest;
    let campaign = Path::new(&m.campaign_file);
    match &m.search {
        Some(f) => continue_search(
            campaign,
            dir,
            &Continue {
                reliability: f.reliability,
                field: &f.field,
                budget: f.budget,
                tolerance: f.tolerance,
                from: f.from.to_string(),
                to: f.to.to_string(),
                confidence: Some(f.confidence),
            },
        ),
        None => {
            // As it was given (1/1 too): the shard is part of what resume compares.
            let shard = m.shard.map(|sh| format!("{}/{}", sh.index, sh.count));
            super::run::resume_command(campaign, dir, shard.as_deref())
        }
    }
}
