//! `adcs-mc run` (and what `merge` and `search` share with it): the campaign read and its
//! shard parsed before anything is written, the command that continues it, and how a
//! finished or stopped campaign ends.

use super::{CampaignFileError, Loaded, load_campaign, path_word};
use crate::campaign::runner::{Finished, RunError, Shard};
use std::path::Path;

/// Input `run` refuses before it writes anything (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum RunCommandError {
    #[error("{0}")]
    Shard(String),
    #[error(transparent)]
    Campaign(#[from] CampaignFileError),
}

/// A campaign ready to run: the file read, the shard parsed and the command that
/// continues it after an interruption.
#[derive(Debug)]
pub struct PreparedRun {
    pub loaded: Loaded,
    pub shard: Option<Shard>,
    pub resume_command: String,
}

/// Reads the campaign file and the `--shard` text (the shard first).
pub fn prepare(
    campaign: &Path,
    out: &Path,
    shard: Option<&str>,
) -> Result<PreparedRun, RunCommandError> {
    let parsed = shard
        .map(Shard::parse)
        .transpose()
        .map_err(RunCommandError::Shard)?;
    let loaded = load_campaign(campaign)?;
    Ok(PreparedRun {
        loaded,
        shard: parsed,
        resume_command: resume_command(campaign, out, shard),
    })
}

/// The command that continues this campaign (each path quoted for the shell when it
/// needs it).
pub fn resume_command(campaign: &Path, out: &Path, shard: Option<&str>) -> String {
    let mut c = format!(
        "adcs-mc run {} --out {} --resume",
        path_word(campaign),
        path_word(out)
    );
    if let Some(s) = shard {
        c.push_str(&format!(
            " --shard {}",
            crate::campaign::slurm::shell_quote(s)
        ));
    }
    c
}

/// How a campaign that ran to its end ends.
#[derive(Debug)]
pub enum Ending {
    /// Its requirement holds, or it has none.
    Met,
    /// Every run ended in `error` (its exit code is the error's).
    EveryRunErrored(RunError),
    /// Its requirement fails (exit code 3): what to say.
    RequirementFailed(String),
}

/// How the finished campaign `f` ends.
pub fn ending(f: &Finished) -> Ending {
    if let Some(e) = f.every_run_errored() {
        return Ending::EveryRunErrored(e);
    }
    match &f.verdict {
        Some(v) if !v.passed => Ending::RequirementFailed(match &v.sequential {
            Some(q) => format!(
                "requirement FAILED: the sequential test decided \"{}\" after {} runs ({} failed)",
                q.decision.name(),
                q.runs,
                q.runs - q.passes
            ),
            None => format!("requirement FAILED at grid point(s) {:?}", v.failing_points),
        }),
        _ => Ending::Met,
    }
}

/// A campaign (or search) that stopped before its end: why, and what is kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Stopped {
    /// The failure or signal that stopped it.
    pub cause: String,
    /// How much is finished and kept, and the command that continues (None when
    /// nothing was started).
    pub kept: Option<String>,
}

/// What to say of `e` when it is [`RunError::Incomplete`] (None otherwise); `out` is the
/// output directory, `resume` the command that continues.
pub fn stopped(e: &RunError, out: &Path, resume: &str) -> Option<Stopped> {
    let RunError::Incomplete {
        cause,
        saved_runs,
        total_runs,
        saved_chunks,
        total_chunks,
    } = e
    else {
        return None;
    };
    let started = *saved_chunks > 0 || out.join("manifest.json").exists();
    let when = if cause.signal().is_some() {
        ""
    } else {
        " once the problem is fixed,"
    };
    Some(Stopped {
        cause: cause.to_string(),
        kept: started.then(|| {
            format!(
                "{saved_chunks} of {total_chunks} chunks ({saved_runs} of {total_runs} runs) are finished and kept in {};{when} continue with:\n  {resume}",
                out.display()
            )
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resume_command_quotes_what_the_shell_would_split() {
        assert_eq!(
            resume_command(Path::new("campaigns/a.json"), Path::new("out/x"), None),
            "adcs-mc run campaigns/a.json --out out/x --resume"
        );
        assert_eq!(
            resume_command(
                Path::new("my campaigns/it's.json"),
                Path::new("o"),
                Some("2/4")
            ),
            "adcs-mc run 'my campaigns/it'\\''s.json' --out o --resume --shard 2/4"
        );
    }

    #[test]
    fn a_bad_shard_is_refused_before_the_campaign_is_read() {
        let e = prepare(Path::new("/nonexistent.json"), Path::new("o"), Some("5/4")).unwrap_err();
        assert!(matches!(e, RunCommandError::Shard(_)), "{e}");
        let e = prepare(Path::new("/nonexistent.json"), Path::new("o"), Some("1/4")).unwrap_err();
        assert!(matches!(e, RunCommandError::Campaign(_)), "{e}");
    }

    fn incomplete(cause: RunError, saved_chunks: u64) -> RunError {
        RunError::Incomplete {
            cause: Box::new(cause),
            saved_runs: saved_chunks * 4,
            total_runs: 40,
            saved_chunks,
            total_chunks: 10,
        }
    }

    #[test]
    fn a_stopped_campaign_says_what_is_kept_and_how_to_continue() {
        let out = Path::new("/nonexistent/out");
        let sig = RunError::Interrupted {
            signal: "SIGINT (Ctrl-C)".into(),
            number: 2,
        };
        let s = stopped(
            &incomplete(sig, 3),
            out,
            "adcs-mc run c.json --out o --resume",
        )
        .unwrap();
        assert_eq!(s.cause, "interrupted by SIGINT (Ctrl-C)");
        assert_eq!(
            s.kept.as_deref(),
            Some(
                "3 of 10 chunks (12 of 40 runs) are finished and kept in /nonexistent/out; continue with:\n  adcs-mc run c.json --out o --resume"
            )
        );
        let io = RunError::Input("disk".into());
        let s = stopped(&incomplete(io, 1), out, "R").unwrap();
        assert!(
            s.kept.unwrap().contains(
                "kept in /nonexistent/out; once the problem is fixed, continue with:\n  R"
            )
        );
        // Nothing started: nothing to continue.
        let sig = RunError::Interrupted {
            signal: "SIGTERM".into(),
            number: 15,
        };
        assert_eq!(stopped(&incomplete(sig, 0), out, "R").unwrap().kept, None);
        assert_eq!(stopped(&RunError::Input("x".into()), out, "R"), None);
    }
}
