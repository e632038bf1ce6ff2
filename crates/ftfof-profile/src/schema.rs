//! The profile file format (TOML), as written by users. Every table rejects unknown keys so a
//! typo is named instead of silently ignored. See `profiles/mst-m3f.toml` for a commented example.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use toml::Spanned;

/// A number or an expression string (`"max(P5x, l_f)"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ExprValue {
    /// A plain number.
    Number(f64),
    /// An expression of profile constants and earlier decision variables.
    Text(String),
}

impl ExprValue {
    /// The expression source text.
    pub fn source(&self) -> String {
        match self {
            ExprValue::Number(v) => format!("{v}"),
            ExprValue::Text(s) => s.clone(),
        }
    }
}

/// The whole profile file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileFile {
    /// `[robot]`: identification.
    pub robot: RobotSection,
    /// `[trajectory]`: start, landing, timing and sampling.
    pub trajectory: TrajectorySection,
    /// `[limits]`: maximum foot position P_pl and velocity V_pl.
    pub limits: LimitsSection,
    /// `[foot]`: foot structure constants.
    pub foot: FootSection,
    /// `[constants]`: extra named constants usable in expressions.
    #[serde(default)]
    pub constants: BTreeMap<String, Spanned<ExprValue>>,
    /// `[variables]`: the rule of each of the 12 decision variables.
    pub variables: Spanned<BTreeMap<String, Spanned<VariableRule>>>,
    /// `[constraints]`: curve-level constraints, by name.
    pub constraints: ConstraintsSection,
    /// `[objectives]`: objective list in priority order and its constants.
    pub objectives: ObjectivesSection,
    /// `[selection]`: redundancy hierarchical strategy settings.
    #[serde(default)]
    pub selection: SelectionSection,
    /// `[optimizer]`: NSGA-II settings.
    #[serde(default)]
    pub optimizer: OptimizerSection,
    /// `[uncertainty]`: how the optimiser treats model disagreement and distance to the data.
    #[serde(default)]
    pub uncertainty: UncertaintySection,
    /// `[compare]`: the fixed reference set `ftfof compare` measures every pick against.
    #[serde(default)]
    pub compare: CompareSection,
    /// `[platform]`: virtual acquisition platform parameters (foot, surface, sensor), checked
    /// by the platform crate, which owns their meaning.
    #[serde(default)]
    pub platform: Option<toml::Table>,
    /// `[leg]`: the leg model (DH rows, a link table or a URDF) and the stance foot position;
    /// needed for `limits.source = "leg"` and for joint-space export.
    #[serde(default)]
    pub leg: Option<LegSection>,
}

/// `[leg]`: exactly one of `dh`, `links` or `urdf` describes the chain (base → foot); the
/// base frame's axes are parallel to the trajectory frame's (x forward along the wall, z out
/// of the wall).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LegSection {
    /// Free text shown with the leg (e.g. "illustrative, not the real robot").
    #[serde(default)]
    pub label: String,
    /// Stance foot position at the start of detachment (P0) in the leg base frame, m.
    pub stance_foot_m: Spanned<[f64; 3]>,
    /// Joint values near the stance configuration, rad or m: the first IK seed (picks the
    /// branch, e.g. knee up or down). Optional.
    #[serde(default)]
    pub stance_joints: Option<Spanned<Vec<f64>>>,
    /// Standard DH rows `{ name, a, alpha, d, offset, lower, upper, vmax, type }`.
    #[serde(default)]
    pub dh: Option<Spanned<Vec<Spanned<ftfof_kin::DhRow>>>>,
    /// Link table rows `{ name, xyz, rpy, axis, lower, upper, vmax, type }`.
    #[serde(default)]
    pub links: Option<Spanned<Vec<Spanned<ftfof_kin::LinkRow>>>>,
    /// With `links`: the foot point in the last joint's frame, m (default origin).
    #[serde(default)]
    pub foot_offset_m: Option<Spanned<[f64; 3]>>,
    /// URDF file, relative to the profile file.
    #[serde(default)]
    pub urdf: Option<Spanned<String>>,
    /// With `urdf`: the foot link (the foot point is its origin).
    #[serde(default)]
    pub foot: Option<Spanned<String>>,
    /// With `urdf`: the base link (default: the URDF's root link).
    #[serde(default)]
    pub base: Option<Spanned<String>>,
    /// Per-joint overrides of the limits `{ lower, upper, vmax }`, by joint name.
    #[serde(default)]
    pub overrides: BTreeMap<String, Spanned<ftfof_kin::JointOverride>>,
    /// Joint-grid values per joint of the P_pl / V_pl search (default: 32 for three joints).
    #[serde(default)]
    pub grid_per_joint: Option<Spanned<i64>>,
}

/// `[robot]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Display name, e.g. "MST-M3F".
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
}

/// `[trajectory]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySection {
    /// Start of detachment P0 = (x, y, z), m.
    #[serde(default = "zero3")]
    pub start_m: Spanned<[f64; 3]>,
    /// Landing point P15 = (x, y, z), m.
    pub landing_m: Spanned<[f64; 3]>,
    /// Total duration T3, s.
    pub duration_s: Spanned<f64>,
    /// Relative durations of detachment, swing and adhesion (normalised), default equal.
    #[serde(default = "equal_split")]
    pub phase_split: Spanned<[f64; 3]>,
    /// Number of samples uniform in time (model input grid and constraint checks).
    pub samples: Spanned<i64>,
}

fn zero3() -> Spanned<[f64; 3]> {
    Spanned::new(0..0, [0.0; 3])
}
fn equal_split() -> Spanned<[f64; 3]> {
    Spanned::new(0..0, [1.0; 3])
}

/// Where the position and velocity limits come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitsSource {
    /// P_pl and V_pl are given in the profile (e.g. the paper's published values).
    Given,
    /// Computed from a leg model (forward kinematics and Jacobian over the joint box).
    Leg,
}

/// `[limits]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSection {
    /// `given` (default) or `leg`.
    #[serde(default = "given")]
    pub source: Spanned<LimitsSource>,
    /// Maximum foot position P_pl = (x, z) after the safety factor, m.
    /// Required with `source = "given"`, not allowed with `source = "leg"`.
    #[serde(default)]
    pub position_m: Option<Spanned<[f64; 2]>>,
    /// Maximum foot velocity V_pl = (x, z) after the safety factor, m/s. Required with
    /// `source = "given"`, not allowed with `source = "leg"`.
    #[serde(default)]
    pub velocity_mps: Option<Spanned<[f64; 2]>>,
    /// Raw P_pl before the safety factor (informative), m.
    #[serde(default)]
    pub raw_position_m: Option<[f64; 2]>,
    /// Raw V_pl before the safety factor (informative), m/s.
    #[serde(default)]
    pub raw_velocity_mps: Option<[f64; 2]>,
    /// Position safety factor (paper: 0.85).
    #[serde(default = "pos_safety")]
    pub position_safety: f64,
    /// Velocity safety factor (paper: 0.80).
    #[serde(default = "vel_safety")]
    pub velocity_safety: f64,
}

fn given() -> Spanned<LimitsSource> {
    Spanned::new(0..0, LimitsSource::Given)
}
fn pos_safety() -> f64 {
    0.85
}
fn vel_safety() -> f64 {
    0.80
}

/// `[foot]`: foot structure constants (SPEC §2 item 3–4).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FootSection {
    /// Adhesive pad length l_f, m.
    pub pad_length_m: f64,
    /// Minimum bend radius of the film f_c, m.
    pub min_bend_radius_m: f64,
    /// Droop height of the film h_s, m (not given in the paper; 0.010 m default).
    #[serde(default = "droop")]
    pub droop_height_m: f64,
    /// Minimum detachment point, length l_d (x), m.
    pub detachment_length_m: f64,
    /// Minimum detachment point, height h_d (z), m.
    pub detachment_height_m: f64,
}

fn droop() -> f64 {
    0.010
}

/// The rule for one decision variable.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VariableRule {
    /// Lower bound expression.
    #[serde(default)]
    pub lower: Option<Spanned<ExprValue>>,
    /// Upper bound expression.
    #[serde(default)]
    pub upper: Option<Spanned<ExprValue>>,
    /// Fixed value expression (no freedom).
    #[serde(default)]
    pub fixed: Option<Spanned<ExprValue>>,
    /// Tied to another decision variable (same value).
    #[serde(default)]
    pub tied: Option<Spanned<String>>,
    /// The rule in words, quoted in error messages (e.g. "transition point P5, paper Eq. 21").
    #[serde(default)]
    pub rule: Option<String>,
}

/// `[constraints]`: the curve-level constraints, each listed by name.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsSection {
    /// `position_box`: the sampled curve stays inside the box (each bound optional).
    #[serde(default)]
    pub position_box: Option<PositionBox>,
    /// `velocity_limit`: |v_x| ≤ x and |v_z| ≤ z on the sampled curve.
    #[serde(default)]
    pub velocity_limit: Option<VelocityLimit>,
    /// `press_in`: the curve may go at most `depth_m` below the wall (z ≥ −depth).
    #[serde(default)]
    pub press_in: Option<PressIn>,
    /// `no_bending`: the equality f_s6 = 0.
    #[serde(default)]
    pub no_bending: Option<NoBending>,
    /// `swing_control_point_box`: the stricter rule that P6..P9 lie in the position box.
    #[serde(default)]
    pub swing_control_point_box: bool,
    /// `detachment_corridor`: until the curve first reaches `height`, x stays ≤ `max_x`.
    #[serde(default)]
    pub detachment_corridor: Option<DetachmentCorridor>,
    /// `joint_limits`: the leg's joint position and rate limits along the sampled curve
    /// (default: on when the profile has a `[leg]`; `true` without a leg is an error).
    #[serde(default)]
    pub joint_limits: Option<Spanned<bool>>,
}

/// `detachment_corridor = { height = "h_d", max_x = "l_d" }`: a vertical (or nearly vertical)
/// detachment — the foot must rise to `height` before moving more than `max_x` forward.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DetachmentCorridor {
    /// Height to reach first, m.
    pub height: Spanned<ExprValue>,
    /// Largest forward travel below that height, m.
    pub max_x: Spanned<ExprValue>,
}

/// `position_box = { x_min = …, x_max = …, z_min = …, z_max = … }`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PositionBox {
    /// Smallest x, m.
    pub x_min: Option<Spanned<ExprValue>>,
    /// Largest x, m.
    pub x_max: Option<Spanned<ExprValue>>,
    /// Smallest z, m.
    pub z_min: Option<Spanned<ExprValue>>,
    /// Largest z, m.
    pub z_max: Option<Spanned<ExprValue>>,
}

/// `velocity_limit = { x = "V_pl_x", z = "V_pl_z" }`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VelocityLimit {
    /// Largest |v_x|, m/s.
    pub x: Spanned<ExprValue>,
    /// Largest |v_z|, m/s.
    pub z: Spanned<ExprValue>,
}

/// `press_in = { depth_m = 0.012 }`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PressIn {
    /// Largest depth below the wall, m.
    pub depth_m: Spanned<f64>,
}

/// `no_bending = true` or `no_bending = { phases = ["detachment", "swing"] }`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum NoBending {
    /// On (whole curve) or off.
    Flag(bool),
    /// On, restricted to some phases.
    Phases {
        /// Phases whose samples are checked: "detachment", "swing", "adhesion".
        phases: Vec<String>,
    },
}

/// `[objectives]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectivesSection {
    /// Objective codes in priority order, e.g. ["f_s1", "f_s3", "f_s7", "f_s2", "f_s5"].
    pub priority: Spanned<Vec<Spanned<String>>>,
    /// The optimal pre-pressure a of f_s3, N.
    pub optimal_prepressure_n: Spanned<f64>,
    /// Threshold m of f_s7 in standard deviations (paper: 3).
    #[serde(default = "three")]
    pub jitter_threshold_sigma: f64,
}

fn three() -> f64 {
    3.0
}

/// `[selection]`: RHS redundancy factor α and decay β.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SelectionSection {
    /// Initial redundancy factor α ∈ (0, 1).
    #[serde(default = "nine_tenths")]
    pub alpha: Spanned<f64>,
    /// Decay coefficient β ∈ (0, 1).
    #[serde(default = "nine_tenths")]
    pub beta: Spanned<f64>,
}

impl Default for SelectionSection {
    fn default() -> Self {
        SelectionSection {
            alpha: nine_tenths(),
            beta: nine_tenths(),
        }
    }
}

fn nine_tenths() -> Spanned<f64> {
    Spanned::new(0..0, 0.9)
}

/// `[uncertainty]`: beyond the paper — pessimism over an ensemble of surrogates and a guard
/// against trajectories far from the training data.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySection {
    /// κ of the pessimistic objective estimate `mean + κ·spread` over ensemble members (1.0;
    /// no effect with a single model pair).
    #[serde(default = "one_f")]
    pub kappa: Spanned<f64>,
    /// If set, a candidate whose foot curve is farther than this (RMS, m) from every training
    /// curve is infeasible (constraint `data_distance`). Unset: the distance is only reported.
    #[serde(default)]
    pub max_data_distance_m: Option<Spanned<f64>>,
    /// The constraint `failure_nearest` (a nearest-neighbour test of detachability): a candidate
    /// whose foot curve is nearer to a trajectory that gave no valid force measurement on the
    /// platform (did not detach, …) than to every one that did is infeasible. Unset: on whenever
    /// the models' data hold such failures (the models learn only from valid measurements, so
    /// without it they cannot see failure); `true`: on, and an error without the curves files;
    /// `false`: off (the paper's optimiser).
    #[serde(default)]
    pub failure_guard: Option<bool>,
    /// The learned detachability constraint: where the models' data hold failures, `train`
    /// fits a classifier of "gives a valid measurement" on every trial's foot path and the
    /// optimiser requires its probability to reach this value (0.8; 0 turns it off).
    #[serde(default)]
    pub min_detach_probability: Option<Spanned<f64>>,
    /// If true, the RMS distance to the nearest training curve (m) is one more objective, after
    /// the profile's (lowest priority in the RHS), named `data_distance`.
    #[serde(default)]
    pub data_distance_objective: bool,
}

impl Default for UncertaintySection {
    fn default() -> Self {
        UncertaintySection {
            kappa: one_f(),
            max_data_distance_m: None,
            failure_guard: None,
            min_detach_probability: None,
            data_distance_objective: false,
        }
    }
}

/// `[compare]`: the fixed reference set of `ftfof compare`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSection {
    /// Lift height of the fixed reference baselines (polynomial, cycloid, …), m above the start
    /// point. They run with this lift and the profile's duration whatever the pick is, so that
    /// changes against them compare picks of different seeds with one yardstick. Unset: the
    /// reference set is at the pick's apex (like the like-for-like set).
    #[serde(default)]
    pub reference_lift_m: Option<Spanned<f64>>,
}

fn one_f() -> Spanned<f64> {
    Spanned::new(0..0, 1.0)
}

/// `[optimizer]`: NSGA-II settings (defaults from the paper and pymoo).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerSection {
    /// Population size (paper: 200).
    #[serde(default = "pop")]
    pub population: Spanned<i64>,
    /// Generations, pymoo's n_gen (paper: 2000).
    #[serde(default = "gens")]
    pub generations: Spanned<i64>,
    /// Seed.
    #[serde(default = "one")]
    pub seed: u64,
    /// SBX distribution index η (pymoo: 15).
    #[serde(default = "fifteen")]
    pub sbx_eta: f64,
    /// SBX crossover probability (pymoo: 0.9).
    #[serde(default = "nine_tenths_f")]
    pub sbx_prob: Spanned<f64>,
    /// Polynomial mutation distribution index η (pymoo: 20).
    #[serde(default = "twenty")]
    pub pm_eta: f64,
    /// Eliminate duplicate offspring (pymoo default: true).
    #[serde(default = "yes")]
    pub eliminate_duplicates: bool,
}

impl Default for OptimizerSection {
    fn default() -> Self {
        OptimizerSection {
            population: pop(),
            generations: gens(),
            seed: 1,
            sbx_eta: 15.0,
            sbx_prob: nine_tenths_f(),
            pm_eta: 20.0,
            eliminate_duplicates: true,
        }
    }
}

fn pop() -> Spanned<i64> {
    Spanned::new(0..0, 200)
}
fn gens() -> Spanned<i64> {
    Spanned::new(0..0, 2000)
}
fn one() -> u64 {
    1
}
fn fifteen() -> f64 {
    15.0
}
fn twenty() -> f64 {
    20.0
}
fn yes() -> bool {
    true
}
fn nine_tenths_f() -> Spanned<f64> {
    Spanned::new(0..0, 0.9)
}
