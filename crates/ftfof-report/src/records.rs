//! The run folder's records that the report reads: `compare/table.json` ([`CompareTable`]),
//! `optimize/selected.uncertainty.json` ([`PickUncertainty`]) and `optimize/optimize.json`
//! ([`OptimizeSummary`]). The study writes them with these
//! types and the report reads them back with them, so the two cannot drift apart. Every field
//! has a default (absent numbers are `None`), so a run folder written by an older version, or a
//! partial one, still reads and the report says what is missing.

use serde::{Deserialize, Serialize};

/// One trajectory of the comparison.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CompareRow {
    /// "optimal", "polynomial", "cycloid", "random-bezier", …
    pub trajectory: String,
    /// Whether the pad detached completely (the photo switch fired); without it there is no
    /// detachment window and no landing, so the force figures are absent.
    pub detached: bool,
    /// Max detachment force, N.
    pub max_detachment_force_n: Option<f64>,
    /// Max pre-pressure, N.
    pub max_prepressure_n: Option<f64>,
    /// Max body jitter |a| over the whole trial (detachment and landing), m/s².
    pub max_body_jitter_mps2: Option<f64>,
    /// Max body jitter during detachment only ([0, t_switch + 50 ms]), m/s².
    pub max_detachment_jitter_mps2: Option<f64>,
    /// Max body jitter in the landing window (model-grid instants t ≥ T2, the measured f_b2),
    /// m/s².
    #[serde(default)]
    pub max_landing_jitter_mps2: Option<f64>,
    /// Change of max F_d against the polynomial baseline, % (negative = lower; the sign
    /// convention of every file `compare` writes, and the paper's).
    pub fd_change_vs_polynomial_pct: Option<f64>,
    /// Change of max jitter against the polynomial baseline, % (negative = lower).
    pub jitter_change_vs_polynomial_pct: Option<f64>,
    /// Change of the detachment jitter against the polynomial baseline, % (negative = lower).
    pub detachment_jitter_change_vs_polynomial_pct: Option<f64>,
    /// Whether the trajectory meets the profile's curve constraints.
    pub meets_profile_constraints: bool,
    /// The constraints it breaks.
    #[serde(default)]
    pub violated: Vec<String>,
    /// Platform flags of the run.
    #[serde(default)]
    pub flags: Vec<String>,
    /// The film's smallest bend radius during the peel on the platform, m (the tensioned
    /// elastica of `ftfof_platform::sim::film_bend_radius`; compare with
    /// [`CompareTable::film_min_bend_radius_m`]).
    #[serde(default)]
    pub min_film_bend_radius_m: Option<f64>,
    /// Lift height used (analytic baselines), m.
    #[serde(default)]
    pub lift_height_m: Option<f64>,
    /// Which set the row belongs to: [`SET_PICK`], [`SET_REFERENCE`] (the fixed reference
    /// baselines), [`SET_LIKE_FOR_LIKE`] (the baselines at the pick's apex and duration),
    /// [`SET_RANDOM`] (the random feasible Bezier of the compare seed) or [`SET_PAPER`] (the
    /// paper's published optimum P_f).
    #[serde(default)]
    pub set: Option<String>,
    /// Duration of this trajectory, s.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Change of max F_d against the like-for-like polynomial (the pick's apex and duration),
    /// % (negative = lower).
    #[serde(default)]
    pub fd_change_vs_polynomial_at_apex_pct: Option<f64>,
    /// Change of max jitter against the like-for-like polynomial, % (negative = lower).
    #[serde(default)]
    pub jitter_change_vs_polynomial_at_apex_pct: Option<f64>,
    /// Change of the detachment jitter against the like-for-like polynomial, % (negative =
    /// lower).
    #[serde(default)]
    pub detachment_jitter_change_vs_polynomial_at_apex_pct: Option<f64>,
}

/// [`CompareRow::set`] of the pick (row `optimal`).
pub const SET_PICK: &str = "pick";
/// [`CompareRow::set`] of the fixed reference baselines (the profile's reference lift and
/// duration), the yardstick of the `*_vs_polynomial_pct` changes.
pub const SET_REFERENCE: &str = "reference";
/// [`CompareRow::set`] of the baselines at the pick's apex and duration (rows `*-at-apex`).
pub const SET_LIKE_FOR_LIKE: &str = "like-for-like";
/// [`CompareRow::set`] of the random feasible Bezier (drawn with the compare seed).
pub const SET_RANDOM: &str = "random";
/// [`CompareRow::set`] of the paper's published optimum (row `paper-optimum`).
pub const SET_PAPER: &str = "paper";
/// Suffix of the like-for-like baselines' row names (`polynomial-at-apex`, …).
pub const AT_APEX_SUFFIX: &str = "-at-apex";
/// Row name of the paper's published optimum P_f (MST-M3F and MST-Q profiles).
pub const PAPER_OPTIMUM_ROW: &str = "paper-optimum";

/// Why the pick gave no valid measurement on the platform, and what to change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PickWarning {
    /// The platform's flags that invalidate the measurement (`no_complete_detachment`,
    /// `photo_switch_not_fired`, `foot_low_when_plate_arrived`).
    pub causes: Vec<String>,
    /// One paragraph: what happened and what to change.
    pub message: String,
}

/// The paper's Table 2 (MST-M3F, real hardware): polynomial, cycloidal, random Bezier, optimal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// Trajectory name.
    pub trajectory: String,
    /// Max detachment force, N.
    pub max_detachment_force_n: f64,
    /// Max pre-pressure, N.
    pub max_prepressure_n: f64,
    /// Max body jitter, m/s².
    pub max_body_jitter_mps2: f64,
}

/// Everything `compare` found.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CompareTable {
    /// Profile name.
    pub profile: String,
    /// Surface of the virtual platform.
    pub surface: String,
    /// Duration of the pick (and of the like-for-like baselines and the random Bezier), s.
    pub duration_s: Option<f64>,
    /// The film's minimum bend radius f_c of the profile's foot, m.
    #[serde(default)]
    pub film_min_bend_radius_m: Option<f64>,
    /// Rows, optimal first; then the fixed reference baselines, the random Bezier, the
    /// like-for-like baselines and the paper's optimum (see [`CompareRow::set`]).
    pub rows: Vec<CompareRow>,
    /// Lift height of the fixed reference baselines, m.
    #[serde(default)]
    pub reference_lift_m: Option<f64>,
    /// Where the reference lift comes from (`--lift`, the profile's `[compare]
    /// reference_lift_m`, or the pick's apex when the profile sets none).
    #[serde(default)]
    pub reference_lift_source: Option<String>,
    /// Duration of the fixed reference baselines (the profile's), s.
    #[serde(default)]
    pub reference_duration_s: Option<f64>,
    /// The pick's apex above the start point, m: the lift of the like-for-like baselines.
    #[serde(default)]
    pub pick_apex_m: Option<f64>,
    /// Set when the pick gave no valid measurement on the platform (did not detach, …).
    #[serde(default)]
    pub pick_warning: Option<PickWarning>,
    /// The paper's figures for MST-M3F (measured on real hardware), when the profile is MST-M3F.
    #[serde(default)]
    pub paper: Option<Vec<PaperRow>>,
    /// How to read the figures.
    #[serde(default)]
    pub note: String,
}

/// One objective of the pick over the ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectiveSpread {
    /// Objective code.
    pub code: String,
    /// Mean over the members.
    pub mean: f64,
    /// Sample standard deviation over the members (0 for one member).
    pub spread: f64,
    /// `mean + kappa * spread`, what the optimiser minimised.
    pub pessimistic: f64,
}

/// `selected.uncertainty.json`: how much to trust the pick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PickUncertainty {
    /// Ensemble members.
    pub members: usize,
    /// κ of the profile.
    pub kappa: f64,
    /// Per objective, in priority order.
    pub objectives: Vec<ObjectiveSpread>,
    /// Largest per-step spread of F_d and F_p over the trajectory, N.
    pub max_spread_detachment_n: f64,
    /// Largest per-step spread of F_p, N.
    pub max_spread_prepressure_n: f64,
    /// RMS distance of the pick's foot curve to the nearest training curve, m.
    pub data_distance_m: Option<f64>,
    /// The id of that training trial.
    pub nearest_trial: Option<String>,
    /// The same distance over the whole front: min, median, max, m.
    pub front_data_distance_m: Option<[f64; 3]>,
    /// The bound of the constraint, if active, m.
    pub max_data_distance_m: Option<f64>,
    /// RMS distance of the pick to the nearest trajectory without a valid measurement, m.
    pub failure_distance_m: Option<f64>,
    /// The id of that trial.
    pub nearest_failure: Option<String>,
    /// Trajectories without a valid measurement known to the models folder.
    pub failures_known: usize,
    /// Whether the `failure_nearest` constraint was active.
    pub failure_guard: bool,
    /// The detachability classifier's P(valid measurement) at the pick, if the models folder
    /// has one and the constraint is on.
    #[serde(default)]
    pub detach_probability: Option<f64>,
    /// The threshold of the `detachability` constraint when it was active.
    #[serde(default)]
    pub min_detach_probability: Option<f64>,
}

/// `optimize/optimize.json`: what one NSGA-II run did. Wall times are not in it (they go to the
/// run manifest and the terminal), so the file is byte-identical for the same inputs and seed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OptimizeSummary {
    /// Profile name.
    pub profile: String,
    /// The model files, comma separated.
    pub models: String,
    /// Population size.
    pub population: usize,
    /// Generations asked for.
    pub generations: usize,
    /// Seed.
    pub seed: u64,
    /// Generations run (pymoo's n_gen).
    pub n_gen: usize,
    /// Rows evaluated.
    pub n_evals: usize,
    /// Whether the final front is feasible.
    pub feasible: bool,
    /// Rows on the final front.
    pub front_size: usize,
    /// Hypervolume of the final front (objectives normalised by the final front's ideal and
    /// nadir, reference point 1.1 on every axis).
    pub hypervolume: Option<f64>,
    /// Objective codes in priority order (the profile's, then `data_distance` when it was an
    /// objective).
    pub objectives: Vec<String>,
    /// The optimiser's warnings.
    pub warnings: Vec<String>,
    /// Fingerprint of the inputs and settings (the checkpoint's).
    pub fingerprint: String,
}
