//! Choosing one trajectory from the Pareto front with the redundancy hierarchical strategy.

use crate::error::OptimizeError;
use crate::problem::decode_free_row;
use ftfof_core::{ControlPoints, DecisionVector, N_DECISION, SegmentDurations};
use ftfof_moo::Matrix;
use ftfof_moo::rhs::{RhsOutcome, redundancy_hierarchical_strategy};
use ftfof_profile::Profile;
use serde::Serialize;

/// The chosen trajectory and why it was chosen.
#[derive(Debug, Clone, Serialize)]
pub struct Selection {
    /// Row of the front that was chosen.
    pub row: usize,
    /// Its objective values, in priority order.
    pub objectives: Vec<f64>,
    /// Its unit-cube coordinates (12, 0 for fixed variables).
    pub unit: [f64; N_DECISION],
    /// Its decision vector, m.
    pub decision: DecisionVector,
    /// Its 16 control points, m.
    pub control_points: ControlPoints,
    /// Its segment durations.
    pub durations: SegmentDurations,
    /// The RHS trace: every level with V_mi, V_ma, V_r, α and the rows kept/removed.
    pub rhs: RhsOutcome,
}

/// Runs the RHS with `alpha`, `beta` on a front (`x`: optimiser rows, `f`: objectives in
/// priority order) and decodes the chosen row with the profile's decoder.
pub fn select(
    profile: &Profile,
    x: &Matrix,
    f: &Matrix,
    alpha: f64,
    beta: f64,
) -> Result<Selection, OptimizeError> {
    if x.rows() != f.rows() {
        return Err(OptimizeError::Invalid(format!(
            "front has {} decision rows but {} objective rows",
            x.rows(),
            f.rows()
        )));
    }
    let rhs = redundancy_hierarchical_strategy(f, alpha, beta)?;
    let row = rhs.chosen;
    let d = decode_free_row(profile, x.row(row))?;
    Ok(Selection {
        row,
        objectives: f.row(row).to_vec(),
        unit: d.unit,
        decision: d.decision,
        control_points: *d.trajectory.control_points(),
        durations: *d.trajectory.durations(),
        rhs,
    })
}
