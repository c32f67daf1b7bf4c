//! Figures people take into design reviews, drawn by the tool itself (plotters, pure
//! Rust, embedded font): the time history of one run ([`trajectory`]) and, for a
//! campaign, the robustness report ([`campaign`]).
//!
//! Every figure is first described as data ([`style::Figure`]) and then rendered to PNG
//! and/or SVG by [`style::render`], so both formats show the same picture. Figures
//! never come out empty: where a quantity has no usable sample (all NaN, a unit that is
//! not fitted, an actuator that stays idle) the figure says so in words.

pub mod campaign;
pub mod stats;
pub mod style;
pub mod trajectory;

pub use campaign::{ReportOptions, write_report};
pub use style::{DEFAULT_HEIGHT, DEFAULT_WIDTH, Format};
pub use trajectory::{Limits, PlotOptions, plot_trajectory};

/// Errors drawing figures.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The input table lacks a column every figure needs.
    #[error(
        "{what}: no column `{column}` (is this a time history written by `adcs-mc sim --out`?)"
    )]
    MissingColumn { what: String, column: String },
    /// A column has a type that cannot be read as expected.
    #[error("column `{column}`: {message}")]
    Column { column: String, message: String },
    /// Reading a table.
    #[error(transparent)]
    Table(#[from] crate::sim::parquet::TableError),
    /// Creating the output directory or writing a file.
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// plotters failed while drawing or encoding a figure.
    #[error("drawing {figure}: {message}")]
    Draw { figure: String, message: String },
    /// The embedded font could not be registered.
    #[error("the embedded font (data/fonts/DejaVuSans.ttf) could not be loaded")]
    Font,
    /// An option is out of range.
    #[error("{0}")]
    Option(String),
    /// The input is not what the command reads (e.g. not a campaign output directory).
    #[error("{0}")]
    Input(String),
}
