//! Parquet tables of a campaign (polars): run records, chunk files, `runs.parquet` and
//! `summary.parquet`. Columns are flat and plainly typed (f64, string, bool, u32, u64);
//! "not applicable" numbers (NaN in a [`RunOutcome`]) are written as null.

use crate::fsio;
use crate::sim::parquet::{read_frame, TableError};
use crate::sim::record::RunOutcome;
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// Column types used in campaign tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColType {
    F64,
    Str,
    Bool,
    U32,
    U64,
}

/// A named, typed column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColumnDef {
    pub name: String,
    pub dtype: ColType,
}

impl ColumnDef {
    pub fn new(name: &str, dtype: ColType) -> Self {
        Self { name: name.to_string(), dtype }
    }
}

/// One value of a record.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    F64(f64),
    Str(String),
    Bool(bool),
    U32(u32),
    U64(u64),
    Null,
}

/// Names of the numeric outcome columns, in the order of [`outcome_values`].
pub const OUTCOME_F64: [&str; 16] = [
    "duration_s",
    "final_rate_deg_s",
    "detumble_time_s",
    "peak_dipole_Am2",
    "mtq_saturated_s",
    "wheel_peak_momentum_Nms",
    "wheel_torque_saturated_s",
    "wheel_momentum_saturated_s",
    "tracking_start_s",
    "pointing_err_mean_deg",
    "pointing_err_rms_deg",
    "pointing_err_max_deg",
    "det_err_mean_deg",
    "det_err_rms_deg",
    "det_err_max_deg",
    "det_err_run_rms_deg",
];

/// The numeric fields of an outcome, in [`OUTCOME_F64`] order.
pub fn outcome_values(o: &RunOutcome) -> [f64; 16] {
    [
        o.duration_s,
        o.final_rate_deg_s,
        o.detumble_time_s,
        o.peak_dipole_Am2,
        o.mtq_saturated_s,
        o.wheel_peak_momentum_Nms,
        o.wheel_torque_saturated_s,
        o.wheel_momentum_saturated_s,
        o.tracking_start_s,
        o.pointing_err_mean_deg,
        o.pointing_err_rms_deg,
        o.pointing_err_max_deg,
        o.det_err_mean_deg,
        o.det_err_rms_deg,
        o.det_err_max_deg,
        o.det_err_run_rms_deg,
    ]
}

/// Every column of `runs.parquet`: the campaign's inputs, then `status`, `reason`,
/// `passed` and the numeric outcome fields.
pub fn run_columns(inputs: &[ColumnDef]) -> Vec<ColumnDef> {
    let mut cols = inputs.to_vec();
    cols.push(ColumnDef::new("status", ColType::Str));
    cols.push(ColumnDef::new("reason", ColType::Str));
    cols.push(ColumnDef::new("passed", ColType::Bool));
    cols.extend(OUTCOME_F64.iter().map(|n| ColumnDef::new(n, ColType::F64)));
    cols
}

/// One run as a row: the input cells (aligned with the campaign's input columns) and
/// the outcome (None when the run could not be built or panicked).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    pub inputs: Vec<Cell>,
    pub status: String,
    pub reason: String,
    pub passed: bool,
    pub outcome: Option<RunOutcome>,
}

impl RunRecord {
    /// All cells of the row, aligned with [`run_columns`].
    pub fn cells(&self) -> Vec<Cell> {
        let mut c = self.inputs.clone();
        c.push(Cell::Str(self.status.clone()));
        c.push(Cell::Str(self.reason.clone()));
        c.push(Cell::Bool(self.passed));
        match &self.outcome {
            Some(o) => c.extend(outcome_values(o).iter().map(|x| Cell::F64(*x))),
            None => c.extend(std::iter::repeat_n(Cell::Null, OUTCOME_F64.len())),
        }
        c
    }
}

/// Builds a frame from rows of cells; NaN becomes null.
pub fn frame(cols: &[ColumnDef], rows: &[Vec<Cell>]) -> PolarsResult<DataFrame> {
    let mut out: Vec<Column> = Vec::with_capacity(cols.len());
    for (k, c) in cols.iter().enumerate() {
        let name: PlSmallStr = c.name.as_str().into();
        let col = match c.dtype {
            ColType::F64 => Column::new(
                name,
                rows.iter()
                    .map(|r| match &r[k] {
                        Cell::F64(x) if !x.is_nan() => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<Option<f64>>>(),
            ),
            ColType::Str => Column::new(
                name,
                rows.iter()
                    .map(|r| match &r[k] {
                        Cell::Str(s) => Some(s.as_str()),
                        _ => None,
                    })
                    .collect::<Vec<Option<&str>>>(),
            ),
            ColType::Bool => Column::new(
                name,
                rows.iter()
                    .map(|r| match &r[k] {
                        Cell::Bool(b) => Some(*b),
                        _ => None,
                    })
                    .collect::<Vec<Option<bool>>>(),
            ),
            ColType::U32 => Column::new(
                name,
                rows.iter()
                    .map(|r| match &r[k] {
                        Cell::U32(x) => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<Option<u32>>>(),
            ),
            ColType::U64 => Column::new(
                name,
                rows.iter()
                    .map(|r| match &r[k] {
                        Cell::U64(x) => Some(*x),
                        _ => None,
                    })
                    .collect::<Vec<Option<u64>>>(),
            ),
        };
        out.push(col);
    }
    DataFrame::new(rows.len(), out)
}

/// Directory of chunk files in an output directory.
pub fn chunks_dir(out: &Path) -> PathBuf {
    out.join("chunks")
}

/// Path of the chunk of runs `runs` (half-open, not empty): named by its first and last
/// run index, so that the chunks of any shards can sit side by side in one directory.
pub fn chunk_path(out: &Path, runs: &std::ops::Range<u64>) -> PathBuf {
    chunks_dir(out).join(format!("chunk-{:09}-{:09}.parquet", runs.start, runs.end - 1))
}

/// Writes the records of one chunk atomically ([`write_parquet_atomic`]).
pub fn write_chunk(out: &Path, c: &std::ops::Range<u64>, cols: &[ColumnDef], recs: &[RunRecord]) -> Result<(), TableError> {
    let rows: Vec<Vec<Cell>> = recs.iter().map(RunRecord::cells).collect();
    let path = chunk_path(out, c);
    let mut df = frame(cols, &rows).map_err(|source| TableError::Polars { path: path.display().to_string(), source })?;
    write_parquet_atomic(&mut df, &path)
}

/// Writes `df` as Parquet to `path` through [`fsio::write_atomic`] (encoded in memory,
/// then temporary name, fsync, rename, directory fsync).
pub fn write_parquet_atomic(df: &mut DataFrame, path: &Path) -> Result<(), TableError> {
    crate::sim::parquet::write_frame_atomic(df, path)
}

/// Streams the chunk files `chunks` (in order) into one Parquet file at `path` (written
/// to a temporary name, synced, renamed), calling `each` on every chunk's frame.
pub fn assemble(
    chunk_files: &[PathBuf],
    path: &Path,
    mut each: impl FnMut(&DataFrame) -> Result<(), TableError>,
) -> Result<u64, TableError> {
    let p = path.display().to_string();
    let io = |source| TableError::Io { path: p.clone(), source };
    let pol = |source| TableError::Polars { path: p.clone(), source };
    let tmp = fsio::temp_path(path);
    let file = std::fs::File::create(&tmp).map_err(io)?;
    let mut writer: Option<polars::io::parquet::write::BatchedWriter<&std::fs::File>> = None;
    let mut rows = 0u64;
    let result = (|| {
        for cf in chunk_files {
            let df = read_frame(cf)?;
            each(&df)?;
            if writer.is_none() {
                writer = Some(
                    ParquetWriter::new(&file)
                        .with_compression(ParquetCompression::Zstd(None))
                        .batched(&df.schema())
                        .map_err(pol)?,
                );
            }
            writer.as_mut().expect("writer").write_batch(&df).map_err(pol)?;
            if rows == 0 {
                fsio::mid_write(path, &file).map_err(io)?;
            }
            rows += df.height() as u64;
        }
        match &writer {
            Some(w) => {
                w.finish().map_err(pol)?;
            }
            None => return Err(TableError::Io { path: p.clone(), source: std::io::Error::other("no chunks to assemble") }),
        }
        file.sync_all().map_err(io)
    })();
    drop(writer);
    drop(file);
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    fsio::commit(&tmp, path).map_err(io)?;
    Ok(rows)
}

/// A column of a frame as f64 values (null -> NaN).
pub fn f64_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<f64>> {
    let s = df.column(name)?.as_materialized_series().cast(&DataType::Float64)?;
    Ok(s.f64()?.iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// A column as u64 values (null -> u64::MAX).
pub fn u64_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<u64>> {
    let s = df.column(name)?.as_materialized_series().cast(&DataType::UInt64)?;
    Ok(s.u64()?.iter().map(|x| x.unwrap_or(u64::MAX)).collect())
}

/// A string column (null -> "").
pub fn str_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<String>> {
    let s = df.column(name)?.as_materialized_series().clone();
    Ok(s.str()?.iter().map(|x| x.unwrap_or("").to_string()).collect())
}

/// A bool column (null -> false).
pub fn bool_column(df: &DataFrame, name: &str) -> PolarsResult<Vec<bool>> {
    let s = df.column(name)?.as_materialized_series().clone();
    Ok(s.bool()?.iter().map(|x| x.unwrap_or(false)).collect())
}

/// Whether two frames hold the same columns (names, types, order) and the same values,
/// floats compared by their bits (null equals null).
pub fn frames_identical(a: &DataFrame, b: &DataFrame) -> Result<(), String> {
    if a.get_column_names() != b.get_column_names() {
        return Err(format!("columns differ: {:?} vs {:?}", a.get_column_names(), b.get_column_names()));
    }
    if a.height() != b.height() {
        return Err(format!("row counts differ: {} vs {}", a.height(), b.height()));
    }
    for (ca, cb) in a.columns().iter().zip(b.columns()) {
        if ca.dtype() != cb.dtype() {
            return Err(format!("column {}: types differ ({} vs {})", ca.name(), ca.dtype(), cb.dtype()));
        }
        let (sa, sb) = (ca.as_materialized_series(), cb.as_materialized_series());
        for i in 0..a.height() {
            let (x, y) = (sa.get(i).map_err(|e| e.to_string())?, sb.get(i).map_err(|e| e.to_string())?);
            let same = match (&x, &y) {
                (AnyValue::Float64(p), AnyValue::Float64(q)) => p.to_bits() == q.to_bits(),
                _ => x == y,
            };
            if !same {
                return Err(format!("column {} row {i}: {x} vs {y}", ca.name()));
            }
        }
    }
    Ok(())
}
