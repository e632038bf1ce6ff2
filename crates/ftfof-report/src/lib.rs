//! # ftfof-report — figures and the run report
//!
//! Self-contained SVG written by hand: no fonts or system libraries are needed to build or view
//! them, the text is left to the viewer's sans-serif font, and the same data always give the same
//! bytes (numbers are printed with fixed precision), so figures can be diffed and snapshot-tested.
//!
//! * [`chart`]: generic line charts, scatter plots and grouped bar charts of named series, with
//!   axes, ticks, units and a legend; an HTML table helper.
//! * [`star_coordinates_svg`]: the Pareto front in star coordinates (pymoo's `StarCoordinate`,
//!   the paper's Fig. "Star_Coordinate_Plot"), the chosen trajectory highlighted.
//! * [`records`]: the run folder's records the report reads (the comparison table, the pick's
//!   uncertainty), which the study writes with the same types.
//! * [`build_report`]: `report.html` of a run folder — one self-contained page with every
//!   figure and table of the study (see the crate README for its sections), one module file per
//!   section under `report/`.

pub mod chart;
pub mod date;
pub mod records;
pub mod report;
pub mod star;
pub mod svg;

pub use date::utc_date;
pub use report::{SECTIONS, build_report, default_report_path};
pub use star::star_coordinates_svg;

use std::path::PathBuf;

/// Errors of figure and report generation.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The data cannot be drawn (empty, non-finite, mismatched lengths).
    #[error("{0}")]
    Data(String),
    /// The projection failed.
    #[error(transparent)]
    Moo(#[from] ftfof_moo::MooError),
    /// A required file or folder is missing.
    #[error("{} is missing: {what}", .path.display())]
    Missing {
        /// The path that was looked for.
        path: PathBuf,
        /// What it is and where it comes from.
        what: String,
    },
    /// A required file cannot be read or parsed.
    #[error("{}: {message}", .path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
}
