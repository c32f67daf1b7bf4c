//! `adcs-mc slurm`: the campaign's Slurm job array and merge job written (a campaign that
//! cannot be split into shards refused first); submitting them is
//! [`crate::campaign::slurm::submit`].

use super::Loaded;
use crate::campaign::runner::RunError;
use crate::campaign::slurm::{self, Scripts, SlurmOptions};
use std::path::Path;

/// Why the scripts were not written.
#[derive(Debug, thiserror::Error)]
pub enum SlurmCommandError {
    /// The sequential test decides on the runs in order (exit code 2).
    #[error(
        "{path}: requirement.statistic \"sequential\" decides on the runs in order and cannot be split into shards; use `adcs-mc run`"
    )]
    Sequential { path: String },
    /// The scripts must name this binary (exit code 1).
    #[error("cannot tell where this adcs-mc binary is: {0}")]
    Binary(#[source] std::io::Error),
    #[error(transparent)]
    Run(#[from] RunError),
}

impl SlurmCommandError {
    /// Whether the error is the user's input (exit code 2) rather than a runtime failure.
    pub fn is_input(&self) -> bool {
        match self {
            SlurmCommandError::Sequential { .. } => true,
            SlurmCommandError::Binary(_) => false,
            SlurmCommandError::Run(e) => e.is_input(),
        }
    }
}

/// The scripts written, and a note when some tasks will have no run to do.
#[derive(Debug)]
pub struct Written {
    pub scripts: Scripts,
    pub note: Option<String>,
}

/// Writes the scripts of the campaign read from `campaign_path` (`loaded`) for this
/// binary.
pub fn write(
    loaded: &Loaded,
    campaign_path: &Path,
    out: &Path,
    opts: &SlurmOptions,
) -> Result<Written, SlurmCommandError> {
    let c = &loaded.campaign;
    if c.requirement
        .as_ref()
        .is_some_and(|r| r.sequential.is_some())
    {
        return Err(SlurmCommandError::Sequential {
            path: campaign_path.display().to_string(),
        });
    }
    let bin = std::env::current_exe().map_err(SlurmCommandError::Binary)?;
    let scripts = slurm::write_scripts(&bin, campaign_path, &loaded.text, c, out, opts)?;
    let shards = opts.shards;
    let note = (shards > c.total_runs()).then(|| {
        format!(
            "note: {shards} shards of {} runs: {} task(s) will have no run to do",
            c.total_runs(),
            shards - c.total_runs()
        )
    });
    Ok(Written { scripts, note })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(shards: u64) -> SlurmOptions {
        SlurmOptions::new(shards)
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d =
            std::env::temp_dir().join(format!("adcs-mc-app-slurm-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_sequential_campaign_is_refused_and_nothing_is_written() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/ci_gate.json");
        let loaded = super::super::load_campaign(&path).unwrap();
        let out = scratch("sequential");
        let e = write(&loaded, &path, &out, &options(4)).unwrap_err();
        assert!(e.is_input());
        assert!(e.to_string().contains("cannot be split into shards"), "{e}");
        assert!(!out.exists());
    }

    #[test]
    fn more_shards_than_runs_are_written_with_a_note() {
        let text = r#"{"seed": 1, "runs_per_point": 2, "grid": [{"field": "initial.rate_deg_s", "values": [5, 10]}]}"#;
        let out = scratch("note");
        std::fs::create_dir_all(&out).unwrap();
        let path = out.join("c.json");
        std::fs::write(&path, text).unwrap();
        let loaded = super::super::load_campaign(&path).unwrap();
        let w = write(&loaded, &path, &out.join("o"), &options(6)).unwrap();
        assert_eq!(
            w.note.as_deref(),
            Some("note: 6 shards of 4 runs: 2 task(s) will have no run to do")
        );
        assert!(w.scripts.array.is_file() && w.scripts.merge.is_file());
        let w = write(&loaded, &path, &out.join("o2"), &options(4)).unwrap();
        assert_eq!(w.note, None);
        std::fs::remove_dir_all(&out).unwrap();
    }
}
