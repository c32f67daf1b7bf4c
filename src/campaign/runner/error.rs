//! The errors of running, merging and rerunning a campaign, and the helpers that turn
//! I/O and table failures into them.

use crate::campaign::spec::SpecError;
use crate::sim::parquet::TableError;
use std::path::Path;

/// Errors of running, merging or rerunning a campaign.
///
/// Exit codes ([`RunError::exit_code`]): 2 the user's input, 4 every run of the campaign
/// ended in `error` ([`RunError::EveryRunErrored`]), 128 + N a signal N, 1 anything else
/// (I/O). A failed requirement (3) is not an error of this type.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The user's input (exit code 2).
    #[error("{0}")]
    Input(String),
    /// Result files that do not match what was recorded for them (exit code 2): a
    /// checksum, the campaign identity in a table's metadata, or tables that disagree.
    #[error("{head}:\n  - {}", problems.join("\n  - "))]
    Mismatch { head: String, problems: Vec<String> },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Writing, creating or removing a file of the output failed.
    #[error("cannot write {path}: {source}{}", io_hint(source))]
    Write {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Table(TableError),
    #[error("{path}: {source}")]
    Spec { path: String, source: SpecError },
    /// A signal stopped the campaign (the runs in flight were finished first).
    #[error("interrupted by {signal}")]
    Interrupted { signal: String, number: i32 },
    /// Every run ended in `error` (exit code 4): none could be simulated (invalid
    /// dispersed parameters, a model that refused them, a panic), so the campaign's
    /// table says nothing about the design. The tables are written all the same, so that
    /// each run's reason can be read.
    #[error(
        "every one of the {runs} runs ended in error, so the table says nothing about the design; each run's reason is in the reason column of runs.parquet"
    )]
    EveryRunErrored { runs: u64 },
    /// Another process holds the output directory's lock.
    #[error(
        "{path}: another adcs-mc process is writing this directory; wait for it to finish, or stop it (Ctrl-C) and continue with --resume, or choose another --out"
    )]
    Busy { path: String },
    /// The campaign stopped before its end (`cause`); the `saved_runs` runs of the
    /// chunks listed as finished are kept and `--resume` continues from them.
    #[error("{cause}")]
    Incomplete {
        cause: Box<RunError>,
        saved_runs: u64,
        total_runs: u64,
        saved_chunks: u64,
        total_chunks: u64,
    },
}

impl RunError {
    /// Whether the error is the user's input (exit code 2) rather than a runtime failure.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            RunError::Input(_) | RunError::Spec { .. } | RunError::Mismatch { .. }
        )
    }

    /// The exit code of the process that ends with this error (see [`RunError`]).
    pub fn exit_code(&self) -> u8 {
        if self.is_input() {
            return 2;
        }
        match (self, self.signal()) {
            (RunError::EveryRunErrored { .. }, _) => EXIT_EVERY_RUN_ERRORED,
            (_, Some(sig)) => (128 + sig).clamp(0, 255) as u8,
            _ => 1,
        }
    }

    /// The signal number if a signal stopped the campaign.
    pub fn signal(&self) -> Option<i32> {
        match self {
            RunError::Interrupted { number, .. } => Some(*number),
            RunError::Incomplete { cause, .. } => cause.signal(),
            _ => None,
        }
    }
}

/// Exit code of a campaign (or merge) whose every run ended in `error`.
pub const EXIT_EVERY_RUN_ERRORED: u8 = 4;

impl From<TableError> for RunError {
    fn from(e: TableError) -> Self {
        match e {
            TableError::Io { path, source } => RunError::Io { path, source },
            TableError::Polars {
                path,
                source: polars::prelude::PolarsError::IO { error, .. },
            } => RunError::Io {
                path,
                source: std::io::Error::new(error.kind(), error.to_string()),
            },
            e => RunError::Table(e),
        }
    }
}

/// Plain words for the I/O failures a user can act on.
pub(super) fn io_hint(e: &std::io::Error) -> &'static str {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::StorageFull => ": the disk is full",
        K::QuotaExceeded => ": the disk quota is exceeded",
        K::ReadOnlyFilesystem => ": the file system is read-only",
        K::PermissionDenied => ": no permission to write there",
        K::NotADirectory => ": a part of the path is a file, not a directory",
        _ => "",
    }
}

pub(super) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

pub(super) fn write_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Write {
        path: path.display().to_string(),
        source,
    }
}

/// A table error of writing `target`: its I/O failures are write failures.
pub(super) fn table_write_err(target: &Path) -> impl Fn(TableError) -> RunError + '_ {
    move |e| match RunError::from(e) {
        RunError::Io { path, source } if path == target.display().to_string() => {
            RunError::Write { path, source }
        }
        e => e,
    }
}
