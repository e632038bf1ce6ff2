//! The redundancy hierarchical strategy (RHS, FTFOF paper Algorithm 1, SPEC §7): pick one
//! solution from a Pareto front by objective priority, keeping at each level the rows within a
//! shrinking redundancy band of the best value.
//!
//! On a front `P_f` (rows = solutions, columns = objectives in priority order) with
//! `α, β ∈ (0, 1)`: `M` starts as all rows. For level `i = 0, 1, …` the column is `i mod N_c`
//! (cycling through the columns again if needed); `V_mi`, `V_ma` are the minimum and maximum
//! of that column over the rows still in `M`; `V_r = V_mi + (V_ma − V_mi)·α` uses the current
//! `α`; every row whose value exceeds `V_r` is removed from `M`; then `α ← α·β^i`. The loop
//! stops when `|M| = 1`. The row holding the column minimum is never removed, so `M` never
//! empties. If a full cycle of `N_c` levels removes nothing (exact ties), the row that is
//! lexicographically best in priority order is chosen (lowest index among identical rows).

use serde::{Deserialize, Serialize};

use crate::error::{Result, param_err};
use crate::matrix::Matrix;
use crate::nds::lex_cmp;

/// The paper's default redundancy factor α.
pub const DEFAULT_ALPHA: f64 = 0.9;
/// The paper's default decay coefficient β.
pub const DEFAULT_BETA: f64 = 0.9;

/// What happened at one level of the strategy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RhsLevel {
    /// Level index `i` (0-based).
    pub level: usize,
    /// Column (objective) examined, `i mod N_c`.
    pub column: usize,
    /// Minimum of the column over the rows in `M`.
    pub v_mi: f64,
    /// Maximum of the column over the rows in `M`.
    pub v_ma: f64,
    /// Threshold `V_r = V_mi + (V_ma − V_mi)·α`.
    pub v_r: f64,
    /// The `α` used for `V_r` at this level (before the update `α ← α·β^i`).
    pub alpha: f64,
    /// Rows still in `M` after this level, ascending.
    pub kept: Vec<usize>,
    /// Rows removed at this level, ascending.
    pub removed: Vec<usize>,
}

/// Why the strategy stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RhsStop {
    /// The front had a single row; no level was run.
    SingleRow,
    /// `|M|` reached 1.
    Converged,
    /// A full cycle through the columns removed nothing; the lexicographically best row of `M`
    /// in priority order was taken.
    TieBreak,
}

/// The outcome of [`redundancy_hierarchical_strategy`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RhsOutcome {
    /// Index of the chosen row of the front.
    pub chosen: usize,
    /// Every level that was run, in order.
    pub levels: Vec<RhsLevel>,
    /// How the strategy ended.
    pub stop: RhsStop,
}

/// Runs the redundancy hierarchical strategy on `front` (rows = solutions, columns = objectives
/// already in priority order, minimised) with redundancy factor `alpha` and decay `beta`, both
/// in the open interval `(0, 1)`. See the module docs for the exact rule.
///
/// Errors on an empty front, a front without columns, non-finite values, or `alpha`/`beta`
/// outside `(0, 1)`.
pub fn redundancy_hierarchical_strategy(
    front: &Matrix,
    alpha: f64,
    beta: f64,
) -> Result<RhsOutcome> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(param_err(
            "alpha",
            alpha,
            "must lie in the open interval (0, 1)",
        ));
    }
    if !(beta > 0.0 && beta < 1.0) {
        return Err(param_err(
            "beta",
            beta,
            "must lie in the open interval (0, 1)",
        ));
    }
    front.expect_nonempty("RHS front")?;
    front.expect_finite("RHS front", false)?;
    let n_c = front.cols();
    let mut m: Vec<usize> = (0..front.rows()).collect();
    let mut levels = Vec::new();
    if m.len() == 1 {
        return Ok(RhsOutcome {
            chosen: 0,
            levels,
            stop: RhsStop::SingleRow,
        });
    }
    let mut alpha = alpha;
    let mut idle = 0usize;
    let mut i = 0usize;
    while m.len() > 1 {
        if idle >= n_c {
            let best = *m
                .iter()
                .min_by(|&&a, &&b| lex_cmp(front.row(a), front.row(b)).then(a.cmp(&b)))
                .expect("M is never empty");
            return Ok(RhsOutcome {
                chosen: best,
                levels,
                stop: RhsStop::TieBreak,
            });
        }
        let col = i % n_c;
        let vals = m.iter().map(|&r| front.get(r, col));
        let v_mi = vals.clone().fold(f64::INFINITY, f64::min);
        let v_ma = vals.fold(f64::NEG_INFINITY, f64::max);
        let v_r = v_mi + (v_ma - v_mi) * alpha;
        let (kept, removed): (Vec<usize>, Vec<usize>) =
            m.iter().partition(|&&r| front.get(r, col) <= v_r);
        idle = if removed.is_empty() { idle + 1 } else { 0 };
        levels.push(RhsLevel {
            level: i,
            column: col,
            v_mi,
            v_ma,
            v_r,
            alpha,
            kept: kept.clone(),
            removed,
        });
        m = kept;
        alpha *= beta.powi(i.min(i32::MAX as usize) as i32);
        i += 1;
    }
    Ok(RhsOutcome {
        chosen: m[0],
        levels,
        stop: RhsStop::Converged,
    })
}
