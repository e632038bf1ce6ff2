//! # ftfof-report — figures for papers and reports
//!
//! Self-contained SVG written by hand: no fonts or system libraries are needed to build or view
//! them, the text is left to the viewer's sans-serif font, and the same data always give the same
//! bytes (numbers are printed with fixed precision), so figures can be diffed and snapshot-tested.
//!
//! * [`star_coordinates_svg`]: the Pareto front in star coordinates (pymoo's `StarCoordinate`,
//!   the paper's Fig. "Star_Coordinate_Plot"), the chosen trajectory highlighted.

pub mod star;
pub mod svg;

pub use star::star_coordinates_svg;

/// Errors of figure generation.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The data cannot be drawn (empty, non-finite, mismatched lengths).
    #[error("{0}")]
    Data(String),
    /// The projection failed.
    #[error(transparent)]
    Moo(#[from] ftfof_moo::MooError),
}
