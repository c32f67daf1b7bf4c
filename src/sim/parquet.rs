//! Writing a time history to Parquet (polars). Files are written to a temporary name in
//! the target directory, synced, then renamed (`crate::fsio`), so an interrupted write
//! never leaves a half-written file under the final name.

use crate::sim::record::{COLUMNS, ECLIPSE_COLUMN, MODE_COLUMN, SUN_VISIBLE_COLUMN, Trajectory};
use polars::prelude::*;
use std::path::Path;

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
    let p = path.display().to_string();
    let io = |source| TableError::Io {
        path: p.clone(),
        source,
    };
    // `--out results/run.parquet` on a fresh checkout: make the folder.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let mut bytes: Vec<u8> = Vec::new();
    ParquetWriter::new(&mut bytes)
        .with_compression(ParquetCompression::Zstd(None))
        .finish(df)
        .map_err(|source| TableError::Polars {
            path: p.clone(),
            source,
        })?;
    crate::fsio::write_atomic(path, &bytes).map_err(io)
}

/// Writes a time history to `path` atomically.
pub fn write_trajectory(tr: &Trajectory, path: &Path) -> Result<(), TableError> {
    let mut df = trajectory_frame(tr).map_err(|source| TableError::Polars {
        path: path.display().to_string(),
        source,
    })?;
    write_frame_atomic(&mut df, path)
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
