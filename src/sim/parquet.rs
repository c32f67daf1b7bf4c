//! Writing a time history to Parquet (polars). Files are written to a temporary name in
//! the target directory, synced, then renamed (`crate::fsio`), so an interrupted write
//! never leaves a half-written file under the final name.

use crate::scenario::Scenario;
use crate::sim::record::{COLUMNS, ECLIPSE_COLUMN, MODE_COLUMN, SUN_VISIBLE_COLUMN, Trajectory};
use polars::prelude::*;
use std::path::Path;

/// Parquet key-value metadata key of a time history naming its format and version, so
/// that a reader can tell a history from another table and a newer layout from this one.
pub const HISTORY_FORMAT_KEY: &str = "adcs_mc.format";
/// The value of [`HISTORY_FORMAT_KEY`] this version writes.
pub const HISTORY_FORMAT: &str = "adcs-mc time history 1";
/// Metadata key holding the resolved scenario of the run (JSON, as `adcs-mc scenario`
/// prints it), so that the history says which spacecraft, limits and criteria it is of.
pub const HISTORY_SCENARIO_KEY: &str = "adcs_mc.scenario";
/// Metadata key holding the version of adcs-mc that wrote the history.
pub const HISTORY_TOOL_VERSION_KEY: &str = "adcs_mc.tool_version";

/// Errors writing or reading tables.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Polars { path: String, source: PolarsError },
}

/// The time history as a DataFrame: the numeric columns, then `mode`, `eclipse` and
/// `sun_visible`.
pub fn trajectory_frame(tr: &Trajectory) -> PolarsResult<DataFrame> {
    let mut cols: Vec<Column> = Vec::with_capacity(COLUMNS.len() + 3);
    for (i, name) in COLUMNS.iter().enumerate() {
        let v: Vec<f64> = tr.rows.iter().map(|r| r[i]).collect();
        cols.push(Column::new((*name).into(), v));
    }
    cols.push(Column::new(MODE_COLUMN.into(), tr.mode.clone()));
    cols.push(Column::new(ECLIPSE_COLUMN.into(), tr.eclipse.clone()));
    cols.push(Column::new(
        SUN_VISIBLE_COLUMN.into(),
        tr.sun_visible.clone(),
    ));
    DataFrame::new(tr.len(), cols)
}

/// Writes `df` to `path` durably: encoded in memory, then written under a temporary name,
/// synced and renamed with [`crate::fsio::write_atomic`]. The parent folder is created.
pub fn write_frame_atomic(df: &mut DataFrame, path: &Path) -> Result<(), TableError> {
    write_frame_atomic_with(df, path, None)
}

/// [`write_frame_atomic`] with file-level key-value metadata (the Arrow schema that
/// polars writes is kept).
fn write_frame_atomic_with(
    df: &mut DataFrame,
    path: &Path,
    metadata: Option<KeyValueMetadata>,
) -> Result<(), TableError> {
    let p = path.display().to_string();
    let io = |source| TableError::Io {
        path: p.clone(),
        source,
    };
    // `--out results/run.parquet` on a fresh checkout: make the folder.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let bytes = encode_frame(df, path, metadata)?;
    crate::fsio::write_atomic(path, &bytes).map_err(io)
}

/// `df` as the bytes of a Parquet file (Zstd) with file-level key-value `metadata`;
/// `path` only names the file in an error.
pub fn encode_frame(
    df: &mut DataFrame,
    path: &Path,
    metadata: Option<KeyValueMetadata>,
) -> Result<Vec<u8>, TableError> {
    let mut bytes: Vec<u8> = Vec::new();
    ParquetWriter::new(&mut bytes)
        .with_compression(ParquetCompression::Zstd(None))
        .with_key_value_metadata(metadata)
        .finish(df)
        .map_err(|source| TableError::Polars {
            path: path.display().to_string(),
            source,
        })?;
    Ok(bytes)
}

/// Writes the time history of a run of `scenario` to `path` atomically, with the
/// resolved scenario, the format and the tool version as key-value metadata (see
/// [`read_history_metadata`]).
pub fn write_trajectory(
    tr: &Trajectory,
    scenario: &Scenario,
    path: &Path,
) -> Result<(), TableError> {
    write_trajectory_with(tr, scenario, path, &[])
}

/// The file beside a history that holds an FMU run's every cycle: `run.parquet` ->
/// `run.fmu.csv`.
pub fn cycles_path(history: &Path) -> std::path::PathBuf {
    history.with_extension("fmu.csv")
}

/// Writes an FMU run's cycles (docs/fsw-fmu.md, "What the FMU saw and did"): a CSV with
/// `time` (t_k, s) and the FMU's inputs and outputs under the contract's names, one row a
/// cycle, every number in its shortest round-trip decimal (so a reader gets the doubles
/// back bit for bit), the form FMPy's `read_csv` takes as an input table.
pub fn write_cycles(
    trace: &crate::fsw::fmu::instance::CycleTrace,
    path: &Path,
) -> Result<(), TableError> {
    use std::fmt::Write;
    let mut text = String::new();
    let header: Vec<&str> = trace
        .columns
        .iter()
        .map(|c| if c == "time_s" { "time" } else { c.as_str() })
        .collect();
    text.push_str(&header.join(","));
    text.push('\n');
    for row in &trace.rows {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                text.push(',');
            }
            let _ = write!(text, "{v:?}");
        }
        text.push('\n');
    }
    crate::fsio::write_atomic(path, text.as_bytes()).map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// [`write_trajectory`] with more key-value metadata (an FMU run's provenance).
pub fn write_trajectory_with(
    tr: &Trajectory,
    scenario: &Scenario,
    path: &Path,
    extra: &[(String, String)],
) -> Result<(), TableError> {
    let mut df = trajectory_frame(tr).map_err(|source| TableError::Polars {
        path: path.display().to_string(),
        source,
    })?;
    let scenario_json = serde_json::to_string_pretty(scenario).expect("a scenario serialises");
    let metadata = KeyValueMetadata::from_static(
        vec![
            (HISTORY_FORMAT_KEY.to_string(), HISTORY_FORMAT.to_string()),
            (
                HISTORY_TOOL_VERSION_KEY.to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            (HISTORY_SCENARIO_KEY.to_string(), scenario_json),
        ]
        .into_iter()
        .chain(extra.iter().cloned())
        .collect(),
    );
    write_frame_atomic_with(&mut df, path, Some(metadata))
}

/// The file-level key-value metadata of a Parquet file (key, value), in file order;
/// empty when the file has none. Polars' own `ARROW:schema` entry is included.
pub fn read_kv_metadata(path: &Path) -> Result<Vec<(String, Option<String>)>, TableError> {
    let p = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| TableError::Io {
        path: p.clone(),
        source,
    })?;
    let mut reader = ParquetReader::new(file);
    let meta = reader
        .get_metadata()
        .map_err(|source| TableError::Polars { path: p, source })?;
    Ok(meta
        .key_value_metadata()
        .iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone()))
        .collect())
}

/// What a time history says about itself (all `None` for a file written before
/// histories carried metadata).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HistoryMetadata {
    /// [`HISTORY_FORMAT_KEY`].
    pub format: Option<String>,
    /// [`HISTORY_TOOL_VERSION_KEY`].
    pub tool_version: Option<String>,
    /// The resolved scenario's JSON text ([`HISTORY_SCENARIO_KEY`]).
    pub scenario_json: Option<String>,
}

/// Reads the metadata [`write_trajectory`] writes.
pub fn read_history_metadata(path: &Path) -> Result<HistoryMetadata, TableError> {
    let mut m = HistoryMetadata::default();
    for (k, v) in read_kv_metadata(path)? {
        match k.as_str() {
            HISTORY_FORMAT_KEY => m.format = v,
            HISTORY_TOOL_VERSION_KEY => m.tool_version = v,
            HISTORY_SCENARIO_KEY => m.scenario_json = v,
            _ => {}
        }
    }
    Ok(m)
}

/// Reads a Parquet file.
pub fn read_frame(path: &Path) -> Result<DataFrame, TableError> {
    let p = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| TableError::Io {
        path: p.clone(),
        source,
    })?;
    ParquetReader::new(file)
        .finish()
        .map_err(|source| TableError::Polars { path: p, source })
}
