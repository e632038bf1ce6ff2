//! A resolved robot profile: the TOML file checked, its expressions compiled, its numbers
//! validated and its constraint set probed for feasibility.

use crate::constraints::{ConstraintValues, CurveConstraints, JointLimitCheck, Phase};
use crate::error::{DecodeError, DecodeErrorKind, ProfileError};
use crate::expr::{Expr, ExprError};
use crate::leg::{ProfileLeg, resolve_leg};
// Defined in `origin` (the leg resolver needs it too); re-exported under its first path.
pub use crate::origin::ProfileOrigin;
use crate::policy::{ConstraintPolicy, VariableKind, VariableSpec};
use crate::schema::{ExprValue, LimitsSource, NoBending, ProfileFile};
use ftfof_core::{
    BezierTrajectory, DECISION_VARIABLE_NAMES, DecisionVector, FootCurve, N_DECISION, Objective,
    Point3, Samples, SegmentDurations,
};
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use std::ops::Range;
use toml::Spanned;

/// Foot structure constants, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FootConstants {
    /// Pad length l_f, m.
    pub pad_length_m: f64,
    /// Minimum bend radius f_c, m.
    pub min_bend_radius_m: f64,
    /// Droop height h_s, m.
    pub droop_height_m: f64,
    /// Minimum detachment length l_d (x), m.
    pub detachment_length_m: f64,
    /// Minimum detachment height h_d (z), m.
    pub detachment_height_m: f64,
}

/// Maximum foot position and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FootLimits {
    /// Where they come from.
    pub source: LimitsSource,
    /// P_pl = (x, z) after the safety factor, m.
    pub position_m: [f64; 2],
    /// V_pl = (x, z) after the safety factor, m/s.
    pub velocity_mps: [f64; 2],
    /// P_pl before the safety factor, when known, m.
    pub raw_position_m: Option<[f64; 2]>,
    /// V_pl before the safety factor, when known, m/s.
    pub raw_velocity_mps: Option<[f64; 2]>,
    /// Position safety factor.
    pub position_safety: f64,
    /// Velocity safety factor.
    pub velocity_safety: f64,
}

/// NSGA-II settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OptimizerSettings {
    /// Population size.
    pub population: usize,
    /// Generations (pymoo's n_gen; the initial population is generation 1).
    pub generations: usize,
    /// Seed.
    pub seed: u64,
    /// SBX η.
    pub sbx_eta: f64,
    /// SBX probability.
    pub sbx_prob: f64,
    /// PM η.
    pub pm_eta: f64,
    /// Duplicate elimination.
    pub eliminate_duplicates: bool,
}

/// `[uncertainty]` settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UncertaintySettings {
    /// κ of the pessimistic estimate `mean + κ·spread` over ensemble members (≥ 0).
    pub kappa: f64,
    /// Maximum RMS distance to the nearest training curve, m (a constraint when set).
    pub max_data_distance_m: Option<f64>,
    /// The `failure_nearest` constraint: nearer to a valid-measurement curve than to a failed one.
    /// `None` (the default): on whenever the data hold failures; `Some(true)`: on, and required;
    /// `Some(false)`: off. See [`UncertaintySettings::failure_guard_wanted`].
    pub failure_guard: Option<bool>,
    /// Threshold of the learned detachability constraint `detachability` (P(valid measurement)
    /// ≥ this, where the data hold failures); 0 turns it off. Default
    /// [`DEFAULT_MIN_DETACH_PROBABILITY`].
    pub min_detach_probability: f64,
    /// The distance to the nearest training curve as a last objective, `data_distance`.
    pub data_distance_objective: bool,
}

/// Default threshold of the learned detachability constraint: at P ≥ 0.8 the classifier leaves
/// 6 of the 221 failures of the MST-Q glass study predicted safe in cross-validation (and keeps
/// 87 % of the valid trajectories), against 29 for the nearest-neighbour failure guard (README,
/// "Trusting the optimum").
pub const DEFAULT_MIN_DETACH_PROBABILITY: f64 = 0.8;

/// `[compare]` settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CompareSettings {
    /// Lift height of the fixed reference baselines of `ftfof compare`, m above the start
    /// point (unset: the pick's apex).
    pub reference_lift_m: Option<f64>,
}

impl UncertaintySettings {
    /// Whether the failure guard applies when the models' data hold failures: unless the profile
    /// sets `failure_guard = false`. (With no failure in the data there is nothing to guard.)
    pub fn failure_guard_wanted(&self) -> bool {
        self.failure_guard != Some(false)
    }
}

/// The largest `[trajectory] samples` a profile may ask for: each trajectory, model input and
/// force series lives on this grid, so a larger one only exhausts memory (the paper uses 100).
pub const MAX_SAMPLES: usize = 100_000;

/// A validated robot profile.
#[derive(Debug, Clone)]
pub struct Profile {
    /// Display name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Where it came from.
    pub origin: ProfileOrigin,
    /// The profile text as read (for hashing and run manifests).
    pub source_text: String,
    /// Start of detachment P0, m.
    pub start: Point3,
    /// Landing point P15, m.
    pub landing: Point3,
    /// Segment durations.
    pub durations: SegmentDurations,
    /// Number of samples uniform in time.
    pub samples: usize,
    /// Foot limits.
    pub limits: FootLimits,
    /// Foot structure constants.
    pub foot: FootConstants,
    /// The compiled decision-variable rules.
    pub policy: ConstraintPolicy,
    /// Curve-level constraints.
    pub constraints: CurveConstraints,
    /// Objectives in priority order.
    pub objectives: Vec<Objective>,
    /// The optimal pre-pressure a, N.
    pub optimal_prepressure_n: f64,
    /// f_s7 threshold m, standard deviations.
    pub jitter_threshold_sigma: f64,
    /// RHS α.
    pub rhs_alpha: f64,
    /// RHS β.
    pub rhs_beta: f64,
    /// NSGA-II settings.
    pub optimizer: OptimizerSettings,
    /// Ensemble pessimism and the distance-to-data guard.
    pub uncertainty: UncertaintySettings,
    /// The fixed reference set of `ftfof compare`.
    pub compare: CompareSettings,
    /// The raw `[platform]` table (virtual platform parameters), if the profile has one.
    pub platform: Option<toml::Table>,
    /// The leg model and its stance, if the profile has a `[leg]` table.
    pub leg: Option<ProfileLeg>,
}

fn span_of<T>(s: &Spanned<T>) -> Option<Range<usize>> {
    let r = s.span();
    if r.start == 0 && r.end == 0 {
        None
    } else {
        Some(r)
    }
}

/// Where in the file an expression's own byte offsets land: inside the quotes of a plain string.
fn expr_span(text: &str, value: &Spanned<ExprValue>, e: &ExprError) -> Option<Range<usize>> {
    let outer = span_of(value)?;
    if let ExprValue::Text(src) = value.get_ref() {
        let inner = outer.start + 1..outer.end.saturating_sub(1);
        if text.get(inner.clone()) == Some(src.as_str()) {
            let s = inner.start + e.span.start.min(src.len());
            let end = (inner.start + e.span.end.min(src.len()))
                .max(s + 1)
                .min(inner.end.max(s + 1));
            return Some(s..end);
        }
    }
    Some(outer)
}

/// Names of the built-in symbols, with what they mean (shown by `ftfof check`).
pub const BUILTIN_SYMBOLS: [(&str, &str); 17] = [
    ("P0x", "start point x, m"),
    ("P0y", "start point y, m"),
    ("P0z", "start point z, m"),
    ("P15x", "landing point x, m"),
    ("P15y", "landing point y, m"),
    ("P15z", "landing point z, m"),
    ("P_pl_x", "maximum foot position x (after safety factor), m"),
    ("P_pl_z", "maximum foot position z (after safety factor), m"),
    (
        "V_pl_x",
        "maximum foot velocity x (after safety factor), m/s",
    ),
    (
        "V_pl_z",
        "maximum foot velocity z (after safety factor), m/s",
    ),
    ("l_f", "pad length, m"),
    ("f_c", "minimum bend radius, m"),
    ("h_s", "droop height, m"),
    ("l_d", "minimum detachment length, m"),
    ("h_d", "minimum detachment height, m"),
    ("T", "total duration, s"),
    ("a", "optimal pre-pressure, N"),
];

impl Profile {
    /// Parses and validates a profile from TOML text.
    pub fn from_toml(text: &str, origin: ProfileOrigin) -> Result<Profile, ProfileError> {
        let file: ProfileFile = toml::from_str(text)
            .map_err(|e| ProfileError::at(format!("invalid profile: {}", e.message()), e.span()))?;
        resolve(file, text, origin)
    }

    /// The trajectory of a decision vector (P6..P9 derived by C2 continuity in time).
    pub fn trajectory(&self, dv: &DecisionVector) -> Result<BezierTrajectory, DecodeError> {
        Ok(BezierTrajectory::from_decision(
            dv,
            self.start,
            self.landing,
            self.durations,
        )?)
    }

    /// Decodes a unit-cube vector into a decision vector and its trajectory.
    pub fn decode_trajectory(
        &self,
        u: &[f64; N_DECISION],
    ) -> Result<(DecisionVector, BezierTrajectory), DecodeError> {
        let dv = self.policy.decode(u)?;
        let tr = self.trajectory(&dv)?;
        Ok((dv, tr))
    }

    /// Samples a trajectory on the profile's grid and evaluates the curve constraints.
    pub fn check(
        &self,
        trajectory: &BezierTrajectory,
    ) -> Result<(Samples, ConstraintValues), DecodeError> {
        let samples = trajectory.sample(self.samples)?;
        let cv = self.constraints.evaluate(trajectory, &samples)?;
        Ok((samples, cv))
    }

    /// The decision variables that have a degree of freedom (paper order indices).
    pub fn free_variables(&self) -> Vec<usize> {
        self.policy.free_indices()
    }
}

struct Symbols {
    names: Vec<String>,
    values: Vec<f64>,
}

fn resolve(file: ProfileFile, text: &str, origin: ProfileOrigin) -> Result<Profile, ProfileError> {
    let tr = &file.trajectory;
    let positive = |what: &str, v: f64, span: Option<Range<usize>>| -> Result<(), ProfileError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ProfileError::at(
                format!("{what} must be a finite positive number, got {v}"),
                span,
            ))
        }
    };
    let [sx, sy, sz] = *tr.start_m.get_ref();
    let [lx, ly, lz] = *tr.landing_m.get_ref();
    for (what, v, s) in [
        ("trajectory.start_m", [sx, sy, sz], span_of(&tr.start_m)),
        ("trajectory.landing_m", [lx, ly, lz], span_of(&tr.landing_m)),
    ] {
        if v.iter().any(|c| !c.is_finite()) {
            return Err(ProfileError::at(
                format!("{what} must be finite, got {v:?}"),
                s,
            ));
        }
    }
    positive(
        "trajectory.duration_s",
        *tr.duration_s.get_ref(),
        span_of(&tr.duration_s),
    )?;
    let durations = SegmentDurations::split(*tr.duration_s.get_ref(), *tr.phase_split.get_ref())
        .map_err(|e| {
            ProfileError::at(
                format!("trajectory.phase_split: {e}"),
                span_of(&tr.phase_split),
            )
        })?;
    let n = *tr.samples.get_ref();
    if n < 3 {
        return Err(ProfileError::at(
            format!("trajectory.samples must be at least 3 (f_s6 needs three points), got {n}"),
            span_of(&tr.samples),
        ));
    }
    if n > MAX_SAMPLES as i64 {
        return Err(ProfileError::at(
            format!(
                "trajectory.samples must be at most {MAX_SAMPLES} (every trajectory, model input and series is sampled on this grid; the paper uses 100), got {n}"
            ),
            span_of(&tr.samples),
        ));
    }
    let lim = &file.limits;
    for (what, v) in [
        ("limits.position_safety", lim.position_safety),
        ("limits.velocity_safety", lim.velocity_safety),
    ] {
        if !(v > 0.0 && v <= 1.0) {
            return Err(ProfileError::new(format!(
                "{what} must be in (0, 1], got {v}"
            )));
        }
    }
    let mut leg = match &file.leg {
        None => None,
        Some(sec) => Some(resolve_leg(
            sec,
            &origin,
            [sx, sy, sz],
            lim.position_safety,
            lim.velocity_safety,
        )?),
    };
    let (ppx, ppz, vpx, vpz, raw_position_m, raw_velocity_mps) = match lim.source.get_ref() {
        LimitsSource::Given => {
            let (Some(pos), Some(vel)) = (&lim.position_m, &lim.velocity_mps) else {
                return Err(ProfileError::at(
                    "limits.source = \"given\" needs position_m = [x, z] (m) and velocity_mps = [x, z] (m/s)",
                    span_of(&lim.source),
                )
                .with_help("or set source = \"leg\" and describe the leg in [leg]"));
            };
            let [ppx, ppz] = *pos.get_ref();
            let [vpx, vpz] = *vel.get_ref();
            positive("limits.position_m[x]", ppx, span_of(pos))?;
            positive("limits.position_m[z]", ppz, span_of(pos))?;
            positive("limits.velocity_mps[x]", vpx, span_of(vel))?;
            positive("limits.velocity_mps[z]", vpz, span_of(vel))?;
            (ppx, ppz, vpx, vpz, lim.raw_position_m, lim.raw_velocity_mps)
        }
        LimitsSource::Leg => {
            for (what, given) in [
                ("position_m", lim.position_m.as_ref().and_then(span_of)),
                ("velocity_mps", lim.velocity_mps.as_ref().and_then(span_of)),
            ] {
                if given.is_some() {
                    return Err(ProfileError::at(
                        format!(
                            "limits.{what} is computed from the leg model with source = \"leg\"; remove it or use source = \"given\""
                        ),
                        given,
                    ));
                }
            }
            if lim.raw_position_m.is_some() || lim.raw_velocity_mps.is_some() {
                return Err(ProfileError::at(
                    "limits.raw_position_m / raw_velocity_mps are computed from the leg with source = \"leg\"; remove them",
                    span_of(&lim.source),
                ));
            }
            let Some(l) = leg.as_mut() else {
                return Err(ProfileError::at(
                    "limits.source = \"leg\" needs a [leg] table (dh, links or urdf, and stance_foot_m)",
                    span_of(&lim.source),
                ));
            };
            let report = l.compute_limits().map_err(|e| {
                ProfileError::at(
                    format!("limits.source = \"leg\": {e}"),
                    span_of(&lim.source),
                )
            })?;
            let [ppx, ppz] = report.position_m();
            let [vpx, vpz] = report.velocity_mps();
            for (what, v) in [
                ("P_pl,x", ppx),
                ("P_pl,z", ppz),
                ("V_pl,x", vpx),
                ("V_pl,z", vpz),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(ProfileError::at(
                        format!(
                            "limits.source = \"leg\": the leg gives {what} = {v}, which must be positive (check stance_foot_m and the joint limits)"
                        ),
                        span_of(&lim.source),
                    ));
                }
            }
            let raw = (
                Some(report.raw_position_m()),
                Some(report.raw_velocity_mps()),
            );
            l.computed_limits = Some(report);
            (ppx, ppz, vpx, vpz, raw.0, raw.1)
        }
    };
    let f = &file.foot;
    for (what, v) in [
        ("foot.pad_length_m", f.pad_length_m),
        ("foot.min_bend_radius_m", f.min_bend_radius_m),
        ("foot.droop_height_m", f.droop_height_m),
        ("foot.detachment_length_m", f.detachment_length_m),
        ("foot.detachment_height_m", f.detachment_height_m),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ProfileError::new(format!(
                "{what} must be a finite number >= 0, got {v}"
            )));
        }
    }
    let a = *file.objectives.optimal_prepressure_n.get_ref();
    if !a.is_finite() {
        return Err(ProfileError::at(
            "objectives.optimal_prepressure_n must be finite",
            span_of(&file.objectives.optimal_prepressure_n),
        ));
    }

    // Symbol table: built-ins, then user constants in dependency order.
    let builtin_values = [
        sx,
        sy,
        sz,
        lx,
        ly,
        lz,
        ppx,
        ppz,
        vpx,
        vpz,
        f.pad_length_m,
        f.min_bend_radius_m,
        f.droop_height_m,
        f.detachment_length_m,
        f.detachment_height_m,
        durations.total(),
        a,
    ];
    let mut sym = Symbols {
        names: BUILTIN_SYMBOLS.iter().map(|(n, _)| n.to_string()).collect(),
        values: builtin_values.to_vec(),
    };
    for name in file.constants.keys() {
        if sym.names.contains(name) || DECISION_VARIABLE_NAMES.contains(&name.as_str()) {
            return Err(ProfileError::at(
                format!("constants.{name}: `{name}` is a built-in name and cannot be redefined"),
                span_of(&file.constants[name]),
            ));
        }
        if !valid_ident(name) {
            return Err(ProfileError::at(
                format!(
                    "constants.{name}: names must be letters, digits and `_`, starting with a letter"
                ),
                span_of(&file.constants[name]),
            ));
        }
    }
    let mut pending: Vec<&String> = file.constants.keys().collect();
    while !pending.is_empty() {
        let mut progressed = false;
        let mut still = Vec::new();
        for name in pending {
            let value = &file.constants[name];
            let mut missing = None;
            let compiled = Expr::compile(&value.get_ref().source(), &mut |s: &str| {
                if let Some(i) = sym.names.iter().position(|n| n == s) {
                    Ok(i)
                } else if file.constants.contains_key(s) {
                    missing = Some(s.to_string());
                    Err(format!("`{s}` is not resolved yet"))
                } else if DECISION_VARIABLE_NAMES.contains(&s) {
                    Err(format!("constants cannot read decision variables (`{s}`)"))
                } else {
                    Err(format!(
                        "unknown name `{s}`; constants can use {}",
                        sym.names.join(", ")
                    ))
                }
            });
            match compiled {
                Ok(e) => {
                    let v = e.eval(&sym.values);
                    if !v.is_finite() {
                        return Err(ProfileError::at(
                            format!("constants.{name} = `{}` evaluates to {v}", e.source()),
                            span_of(value),
                        ));
                    }
                    sym.names.push(name.clone());
                    sym.values.push(v);
                    progressed = true;
                }
                Err(_) if missing.is_some() => still.push(name),
                Err(e) => {
                    return Err(ProfileError::at(
                        format!("constants.{name}: {}", e.message),
                        expr_span(text, value, &e),
                    ));
                }
            }
        }
        if !progressed && !still.is_empty() {
            let names: Vec<&str> = still.iter().map(|s| s.as_str()).collect();
            return Err(ProfileError::at(
                format!("constants form a cycle: {}", names.join(", ")),
                span_of(&file.constants[still[0]]),
            ));
        }
        pending = still;
    }
    let k = sym.names.len();

    let policy = compile_variables(&file, text, &sym)?;
    let constraints = resolve_constraints(&file, text, &sym, leg.as_ref())?;

    // Objectives.
    let mut objectives = Vec::new();
    for code in file.objectives.priority.get_ref() {
        let Some(o) = Objective::from_code(code.get_ref()) else {
            return Err(ProfileError::at(
                format!(
                    "objectives.priority: unknown objective `{}` (known: f_s1 … f_s7, f_b1, f_b2)",
                    code.get_ref()
                ),
                span_of(code),
            ));
        };
        if objectives.contains(&o) {
            return Err(ProfileError::at(
                format!("objectives.priority: `{}` is listed twice", code.get_ref()),
                span_of(code),
            ));
        }
        objectives.push(o);
    }
    if objectives.is_empty() {
        return Err(ProfileError::at(
            "objectives.priority must list at least one objective",
            span_of(&file.objectives.priority),
        ));
    }
    if !(file.objectives.jitter_threshold_sigma.is_finite()
        && file.objectives.jitter_threshold_sigma >= 0.0)
    {
        return Err(ProfileError::new(
            "objectives.jitter_threshold_sigma must be finite and >= 0",
        ));
    }
    let sel = &file.selection;
    for (what, v) in [
        ("selection.alpha", &sel.alpha),
        ("selection.beta", &sel.beta),
    ] {
        let x = *v.get_ref();
        if !(x > 0.0 && x < 1.0) {
            return Err(ProfileError::at(
                format!("{what} must be in the open interval (0, 1), got {x}"),
                span_of(v),
            ));
        }
    }
    let opt = &file.optimizer;
    let population = *opt.population.get_ref();
    let generations = *opt.generations.get_ref();
    if population < 4 {
        return Err(ProfileError::at(
            format!("optimizer.population must be at least 4, got {population}"),
            span_of(&opt.population),
        ));
    }
    if generations < 1 {
        return Err(ProfileError::at(
            format!("optimizer.generations must be at least 1, got {generations}"),
            span_of(&opt.generations),
        ));
    }
    let p = *opt.sbx_prob.get_ref();
    if !(0.0..=1.0).contains(&p) {
        return Err(ProfileError::at(
            format!("optimizer.sbx_prob must be in [0, 1], got {p}"),
            span_of(&opt.sbx_prob),
        ));
    }
    if !(opt.sbx_eta > 0.0 && opt.pm_eta > 0.0) {
        return Err(ProfileError::new(
            "optimizer.sbx_eta and optimizer.pm_eta must be > 0",
        ));
    }

    let unc = &file.uncertainty;
    let kappa = *unc.kappa.get_ref();
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(ProfileError::at(
            format!("uncertainty.kappa must be finite and ≥ 0, got {kappa}"),
            span_of(&unc.kappa),
        ));
    }
    if let Some(d) = &unc.max_data_distance_m {
        let v = *d.get_ref();
        if !(v.is_finite() && v > 0.0) {
            return Err(ProfileError::at(
                format!("uncertainty.max_data_distance_m must be finite and > 0, got {v}"),
                span_of(d),
            ));
        }
    }

    let min_detach_probability = match &unc.min_detach_probability {
        None => DEFAULT_MIN_DETACH_PROBABILITY,
        Some(v) => {
            let p = *v.get_ref();
            if !(0.0..1.0).contains(&p) {
                return Err(ProfileError::at(
                    format!(
                        "uncertainty.min_detach_probability must be in [0, 1) (0 turns the constraint off), got {p}"
                    ),
                    span_of(v),
                ));
            }
            p
        }
    };
    if let Some(l) = &file.compare.reference_lift_m {
        let v = *l.get_ref();
        if !(v.is_finite() && v > 0.0) {
            return Err(ProfileError::at(
                format!("compare.reference_lift_m must be finite and > 0 m, got {v}"),
                span_of(l),
            ));
        }
    }

    let profile = Profile {
        name: file.robot.name.clone(),
        description: file.robot.description.clone(),
        origin,
        source_text: text.to_string(),
        start: Point3::new(sx, sy, sz),
        landing: Point3::new(lx, ly, lz),
        durations,
        samples: n as usize,
        limits: FootLimits {
            source: *lim.source.get_ref(),
            position_m: [ppx, ppz],
            velocity_mps: [vpx, vpz],
            raw_position_m,
            raw_velocity_mps,
            position_safety: lim.position_safety,
            velocity_safety: lim.velocity_safety,
        },
        foot: FootConstants {
            pad_length_m: f.pad_length_m,
            min_bend_radius_m: f.min_bend_radius_m,
            droop_height_m: f.droop_height_m,
            detachment_length_m: f.detachment_length_m,
            detachment_height_m: f.detachment_height_m,
        },
        policy,
        constraints,
        objectives,
        optimal_prepressure_n: a,
        jitter_threshold_sigma: file.objectives.jitter_threshold_sigma,
        rhs_alpha: *sel.alpha.get_ref(),
        rhs_beta: *sel.beta.get_ref(),
        optimizer: OptimizerSettings {
            population: population as usize,
            generations: generations as usize,
            seed: opt.seed,
            sbx_eta: opt.sbx_eta,
            sbx_prob: p,
            pm_eta: opt.pm_eta,
            eliminate_duplicates: opt.eliminate_duplicates,
        },
        uncertainty: UncertaintySettings {
            kappa,
            max_data_distance_m: unc.max_data_distance_m.as_ref().map(|d| *d.get_ref()),
            failure_guard: unc.failure_guard,
            min_detach_probability,
            data_distance_objective: unc.data_distance_objective,
        },
        compare: CompareSettings {
            reference_lift_m: file.compare.reference_lift_m.as_ref().map(|l| *l.get_ref()),
        },
        platform: file.platform.clone(),
        leg,
    };
    debug_assert_eq!(profile.policy.n_constants(), k);
    probe_feasibility(&profile, &file)?;
    Ok(profile)
}

fn valid_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|f| f.is_ascii_alphabetic())
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

fn compile_variables(
    file: &ProfileFile,
    text: &str,
    sym: &Symbols,
) -> Result<ConstraintPolicy, ProfileError> {
    let vars = file.variables.get_ref();
    let table_span = span_of(&file.variables);
    for name in vars.keys() {
        if !DECISION_VARIABLE_NAMES.contains(&name.as_str()) {
            return Err(ProfileError::at(
                format!(
                    "variables.{name}: not a decision variable; the 12 are {}",
                    DECISION_VARIABLE_NAMES.join(", ")
                ),
                span_of(&vars[name]),
            ));
        }
    }
    let k = sym.names.len();
    let mut all_names = sym.names.clone();
    all_names.extend(DECISION_VARIABLE_NAMES.iter().map(|s| s.to_string()));
    let mut specs: Vec<VariableSpec> = Vec::with_capacity(N_DECISION);
    let mut deps: Vec<Vec<usize>> = Vec::with_capacity(N_DECISION);
    for (i, name) in DECISION_VARIABLE_NAMES.iter().enumerate() {
        let Some(entry) = vars.get(*name) else {
            return Err(ProfileError::at(
                format!(
                    "variables: `{name}` is missing; every decision variable needs a rule (lower/upper, fixed or tied)"
                ),
                table_span.clone(),
            ));
        };
        let rule = entry.get_ref();
        let espan = span_of(entry);
        let mut my_deps = Vec::new();
        let compile = |field: &str,
                       value: &Spanned<ExprValue>,
                       my_deps: &mut Vec<usize>|
         -> Result<Expr, ProfileError> {
            Expr::compile(&value.get_ref().source(), &mut |s: &str| {
                if *s == **name {
                    return Err(format!("{name} cannot depend on itself"));
                }
                if let Some(j) = DECISION_VARIABLE_NAMES.iter().position(|n| *n == s) {
                    my_deps.push(j);
                    return Ok(k + j);
                }
                sym.names.iter().position(|n| n == s).ok_or_else(|| {
                    format!("unknown name `{s}`; available: {}, the decision variables, and [constants]", BUILTIN_SYMBOLS.iter().map(|b| b.0).collect::<Vec<_>>().join(", "))
                })
            })
            .map_err(|e| ProfileError::at(format!("variables.{name}.{field}: {}", e.message), expr_span(text, value, &e)))
        };
        let kind = match (&rule.lower, &rule.upper, &rule.fixed, &rule.tied) {
            (Some(lo), Some(hi), None, None) => VariableKind::Interval {
                lower: compile("lower", lo, &mut my_deps)?,
                upper: compile("upper", hi, &mut my_deps)?,
            },
            (None, None, Some(fx), None) => {
                VariableKind::Fixed(compile("fixed", fx, &mut my_deps)?)
            }
            (None, None, None, Some(t)) => {
                let target = t.get_ref();
                let Some(j) = DECISION_VARIABLE_NAMES.iter().position(|n| n == target) else {
                    return Err(ProfileError::at(
                        format!("variables.{name}.tied: `{target}` is not a decision variable"),
                        span_of(t),
                    ));
                };
                if j == i {
                    return Err(ProfileError::at(
                        format!("variables.{name}.tied: a variable cannot be tied to itself"),
                        span_of(t),
                    ));
                }
                my_deps.push(j);
                VariableKind::Fixed(
                    Expr::compile(target, &mut |_| Ok(k + j))
                        .map_err(|e| ProfileError::at(e.message, span_of(t)))?,
                )
            }
            (Some(_), None, None, None) | (None, Some(_), None, None) => {
                return Err(ProfileError::at(
                    format!("variables.{name}: give both `lower` and `upper`"),
                    espan,
                ));
            }
            _ => {
                return Err(ProfileError::at(
                    format!(
                        "variables.{name}: give exactly one of `lower`+`upper`, `fixed` or `tied`"
                    ),
                    espan,
                ));
            }
        };
        let rule_text = rule.rule.clone().unwrap_or_else(|| match &kind {
            VariableKind::Interval { lower, upper } => {
                format!("{} <= {name} <= {}", lower.source(), upper.source())
            }
            VariableKind::Fixed(e) => format!("{name} = {}", e.source()),
        });
        my_deps.sort_unstable();
        my_deps.dedup();
        deps.push(my_deps);
        specs.push(VariableSpec {
            index: i,
            kind,
            rule: rule_text,
            span: espan,
        });
    }
    // Kahn's algorithm; ties go to the paper's order.
    let mut done = [false; N_DECISION];
    let mut order = Vec::with_capacity(N_DECISION);
    while order.len() < N_DECISION {
        let next = (0..N_DECISION).find(|&i| !done[i] && deps[i].iter().all(|d| done[*d]));
        match next {
            Some(i) => {
                done[i] = true;
                order.push(specs[i].clone());
            }
            None => {
                let cyc: Vec<&str> = (0..N_DECISION)
                    .filter(|i| !done[*i])
                    .map(|i| DECISION_VARIABLE_NAMES[i])
                    .collect();
                let first = (0..N_DECISION).find(|i| !done[*i]).unwrap_or(0);
                return Err(ProfileError::at(
                    format!(
                        "variables: the bounds of {} depend on each other in a cycle; no decode order exists",
                        cyc.join(", ")
                    ),
                    specs[first].span.clone(),
                ));
            }
        }
    }
    Ok(ConstraintPolicy {
        symbols: all_names,
        constants: sym.values.clone(),
        order,
    })
}

fn const_expr(
    text: &str,
    sym: &Symbols,
    field: &str,
    value: &Spanned<ExprValue>,
) -> Result<f64, ProfileError> {
    let e = Expr::compile(&value.get_ref().source(), &mut |s: &str| {
        if DECISION_VARIABLE_NAMES.contains(&s) {
            return Err(format!(
                "curve constraints are fixed numbers; they cannot read the decision variable `{s}`"
            ));
        }
        sym.names
            .iter()
            .position(|n| n == s)
            .ok_or_else(|| format!("unknown name `{s}`"))
    })
    .map_err(|e| {
        ProfileError::at(
            format!("{field}: {}", e.message),
            expr_span(text, value, &e),
        )
    })?;
    let v = e.eval(&sym.values);
    if !v.is_finite() {
        return Err(ProfileError::at(
            format!("{field} = `{}` evaluates to {v}", e.source()),
            span_of(value),
        ));
    }
    Ok(v)
}

fn resolve_constraints(
    file: &ProfileFile,
    text: &str,
    sym: &Symbols,
    leg: Option<&ProfileLeg>,
) -> Result<CurveConstraints, ProfileError> {
    let c = &file.constraints;
    let position_box = match &c.position_box {
        None => None,
        Some(b) => {
            let mut out = [None; 4];
            for (k, (name, v)) in [
                ("x_min", &b.x_min),
                ("x_max", &b.x_max),
                ("z_min", &b.z_min),
                ("z_max", &b.z_max),
            ]
            .into_iter()
            .enumerate()
            {
                if let Some(v) = v {
                    out[k] = Some(const_expr(
                        text,
                        sym,
                        &format!("constraints.position_box.{name}"),
                        v,
                    )?);
                }
            }
            for (lo, hi, axis) in [(out[0], out[1], "x"), (out[2], out[3], "z")] {
                if let (Some(lo), Some(hi)) = (lo, hi)
                    && lo > hi
                {
                    return Err(ProfileError::new(format!(
                        "constraints.position_box: {axis}_min = {lo} m exceeds {axis}_max = {hi} m; no curve can satisfy it"
                    )));
                }
            }
            Some(out)
        }
    };
    let velocity_limit = match &c.velocity_limit {
        None => None,
        Some(v) => {
            let x = const_expr(text, sym, "constraints.velocity_limit.x", &v.x)?;
            let z = const_expr(text, sym, "constraints.velocity_limit.z", &v.z)?;
            if x <= 0.0 || z <= 0.0 {
                return Err(ProfileError::new(format!(
                    "constraints.velocity_limit must be positive, got ({x}, {z}) m/s"
                )));
            }
            Some([x, z])
        }
    };
    let press_in_depth_m = match &c.press_in {
        None => None,
        Some(p) => {
            let d = *p.depth_m.get_ref();
            if !(d.is_finite() && d >= 0.0) {
                return Err(ProfileError::at(
                    format!("constraints.press_in.depth_m must be finite and >= 0, got {d}"),
                    span_of(&p.depth_m),
                ));
            }
            Some(d)
        }
    };
    let no_bending_phases = match &c.no_bending {
        None | Some(NoBending::Flag(false)) => None,
        Some(NoBending::Flag(true)) => Some(vec![Phase::Detachment, Phase::Swing, Phase::Adhesion]),
        Some(NoBending::Phases { phases }) => {
            let mut out = Vec::new();
            for p in phases {
                let Some(ph) = Phase::from_name(p) else {
                    return Err(ProfileError::new(format!(
                        "constraints.no_bending.phases: unknown phase `{p}` (detachment, swing, adhesion)"
                    )));
                };
                out.push(ph);
            }
            if out.is_empty() {
                return Err(ProfileError::new(
                    "constraints.no_bending.phases is empty; use `no_bending = false` to switch it off",
                ));
            }
            Some(out)
        }
    };
    let detachment_corridor = match &c.detachment_corridor {
        None => None,
        Some(d) => {
            let h = const_expr(
                text,
                sym,
                "constraints.detachment_corridor.height",
                &d.height,
            )?;
            let x = const_expr(text, sym, "constraints.detachment_corridor.max_x", &d.max_x)?;
            let z0 = sym.values[2];
            if h <= z0 {
                return Err(ProfileError::at(
                    format!(
                        "constraints.detachment_corridor.height = {h} m must be above the start point z = {z0} m"
                    ),
                    span_of(&d.height),
                ));
            }
            Some([h, x])
        }
    };
    // On by default with a leg: a pick the leg cannot execute would only fail at the export,
    // after the whole study.
    let joint_limits = match (c.joint_limits.as_ref(), leg) {
        (Some(flag), None) if *flag.get_ref() => {
            return Err(ProfileError::at(
                "constraints.joint_limits = true needs a [leg] table (the joint limits come from the leg model)",
                span_of(flag),
            )
            .with_help("add a [leg] table (see `ftfof profile show mst-m3f`) or remove the key"));
        }
        (Some(flag), Some(_)) if !*flag.get_ref() => None,
        (_, Some(l)) => Some(JointLimitCheck::new(l)),
        (_, None) => None,
    };
    Ok(CurveConstraints {
        joint_limits,
        detachment_corridor,
        position_box,
        velocity_limit,
        press_in_depth_m,
        no_bending_phases,
        swing_control_point_box: c.swing_control_point_box,
    })
}

/// Decodes corners, the centre and seeded random points of the unit cube; any empty interval or
/// non-finite bound means the constraint set is infeasible or ill-posed for part of the cube.
fn probe_feasibility(profile: &Profile, file: &ProfileFile) -> Result<(), ProfileError> {
    let mut probes: Vec<[f64; N_DECISION]> =
        vec![[0.0; N_DECISION], [1.0; N_DECISION], [0.5; N_DECISION]];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed);
    for _ in 0..256 {
        probes.push(std::array::from_fn(|_| rng.random::<f64>()));
    }
    for u in &probes {
        if let Err(e) = profile.policy.decode(u) {
            let span = match e.kind() {
                DecodeErrorKind::EmptyInterval { name, .. }
                | DecodeErrorKind::NonFinite { name, .. } => {
                    file.variables.get_ref().get(*name).and_then(span_of)
                }
                _ => None,
            };
            return Err(ProfileError::at(format!("infeasible constraint set: {e}"), span)
                .with_help("every interval must be non-empty for every value of the variables decoded before it; check the bounds named above"));
        }
    }
    Ok(())
}
