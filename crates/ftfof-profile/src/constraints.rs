//! Curve-level constraints: the ones that cannot be built into the reparametrisation and stay
//! as inequality values g ≤ 0 (pymoo's convention) and the equality f_s6 = 0.

use ftfof_core::objectives::bending;
use ftfof_core::{BezierTrajectory, ControlPoints, CoreError, Samples};
use ftfof_kin::{
    Joint, KinError, LegModel, LimitPeaks, SerialChain, TrackScratch, TrajectoryFrame,
    YawPitchPitch, limit_peaks, limit_peaks_closed_form,
};
use serde::Serialize;
use std::cell::RefCell;

/// A phase of the foot trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Segment 1, [0, T1].
    Detachment,
    /// Segment 2, [T1, T2].
    Swing,
    /// Segment 3, [T2, T3].
    Adhesion,
}

impl Phase {
    /// Parses "detachment", "swing", "adhesion".
    pub fn from_name(s: &str) -> Option<Phase> {
        match s {
            "detachment" => Some(Phase::Detachment),
            "swing" => Some(Phase::Swing),
            "adhesion" => Some(Phase::Adhesion),
            _ => None,
        }
    }
}

/// The resolved curve constraints of a profile (all bounds are numbers, SI).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurveConstraints {
    /// Position box bounds (x_min, x_max, z_min, z_max), m; `None` = unbounded.
    pub position_box: Option<[Option<f64>; 4]>,
    /// Velocity limits (|v_x|, |v_z|), m/s.
    pub velocity_limit: Option<[f64; 2]>,
    /// Largest press-in depth below the wall, m.
    pub press_in_depth_m: Option<f64>,
    /// f_s6 = 0 on the samples of these phases; `None` = not constrained.
    pub no_bending_phases: Option<Vec<Phase>>,
    /// P6..P9 inside the position box (the paper's literal, stricter rule).
    pub swing_control_point_box: bool,
    /// Detachment corridor (height, max x), m: until the curve first reaches `height`, x may not
    /// exceed `max x` (a vertical detachment when max x = 0).
    pub detachment_corridor: Option<[f64; 2]>,
    /// Joint position and rate limits of the profile's leg along the sampled curve (on by
    /// default when the profile has a `[leg]`; `[constraints] joint_limits = false` turns it
    /// off).
    pub joint_limits: Option<JointLimitCheck>,
}

/// Safety margin of `joint_limits.position`, as a fraction of each joint's range: covers the
/// parabolic estimate of peaks between the grid's samples and the export's IK tolerance.
pub const JOINT_POSITION_MARGIN: f64 = 1e-3;

/// Safety margin of `joint_limits.rate`, as a fraction of each joint's rate limit: a curve is
/// feasible when every |q̇| ≤ (1 − margin)·limit on the grid and at the parabolic peaks
/// between its samples. On the models' 10 ms grid the parabolas recover the 1 kHz peak to
/// ~1e-5 of the limit (tested), so 0.2 % leaves room for coarser custom grids.
pub const JOINT_RATE_MARGIN: f64 = 2e-3;

/// Both `joint_limits` values when the IK continuation loses the curve (out of the leg's
/// reach, or through a singular configuration): worse than any plausible excess, so NSGA-II
/// ranks such curves last, but finite, as pymoo's constraint violation sums must be.
pub const JOINT_TRACK_FAILED_G: f64 = 10.0;

/// The `joint_limits` curve constraint: the profile's leg, where it stands, and the IK seed.
///
/// Its two values are dimensionless, normalised by each joint's own limits so that revolute
/// and prismatic joints compare:
///
/// * `joint_limits.position` = max over joints and samples of
///   max(q − upper, lower − q) / (upper − lower) + [`JOINT_POSITION_MARGIN`];
/// * `joint_limits.rate` = max over joints and samples of |q̇| / q̇_max − 1 +
///   [`JOINT_RATE_MARGIN`].
///
/// q follows the curve by IK continuation from the stance configuration (the export's first
/// seed) — for a yaw–pitch–pitch leg such as the illustrative MST-M3F one, by the closed-form
/// IK on the stance's branch instead, which gives the same values without iterations — and
/// q̇ = J⁺ v with the analytic foot velocity, the export's formula; peaks between
/// the grid's samples come from parabolic interpolation (see [`ftfof_kin::tracking`]).
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimitCheck {
    chain: SerialChain,
    frame: TrajectoryFrame,
    seed: Vec<f64>,
    /// The closed-form IK when the leg is a yaw–pitch–pitch chain and the stance lies inside a
    /// branch: the same figures as the continuation (tested to 1e-7) at a fraction of the
    /// cost, which keeps the constraint within the issue's ~10 % of an NSGA-II run.
    closed_form: Option<YawPitchPitch>,
}

thread_local! {
    // One scratch per thread: the check runs inside `&self` evaluations, possibly in parallel.
    static TRACK_SCRATCH: RefCell<TrackScratch> = RefCell::new(TrackScratch::default());
}

impl JointLimitCheck {
    /// The check of a resolved leg (chain, frame, stance configuration as the first seed).
    pub fn new(leg: &crate::ProfileLeg) -> Self {
        let closed_form =
            YawPitchPitch::of(&leg.chain).filter(|ik| ik.branch_of(&leg.stance_joints).is_some());
        JointLimitCheck {
            chain: leg.chain.clone(),
            frame: leg.frame,
            seed: leg.stance_joints.clone(),
            closed_form,
        }
    }

    /// The joints checked, base to foot.
    pub fn joints(&self) -> &[Joint] {
        self.chain.joints()
    }

    /// Whether the check uses the closed-form IK of a yaw–pitch–pitch leg (otherwise the
    /// general IK continuation).
    pub fn closed_form(&self) -> bool {
        self.closed_form.is_some()
    }

    /// The raw worst figures along the samples (without margins).
    pub fn peaks(&self, samples: &Samples) -> Result<LimitPeaks, KinError> {
        TRACK_SCRATCH.with(|s| {
            let mut s = s.borrow_mut();
            let it = samples
                .t
                .iter()
                .zip(&samples.position)
                .zip(&samples.velocity)
                .map(|((t, p), v)| (*t, [p.x, p.y, p.z], [v.x, v.y, v.z]));
            match &self.closed_form {
                Some(ik) => limit_peaks_closed_form(ik, &self.frame, &self.seed, it, &mut s),
                None => limit_peaks(&self.chain, &self.frame, &self.seed, it, &mut s),
            }
        })
    }

    /// The two g values ([position, rate], dimensionless, see the type's docs).
    pub fn values(&self, samples: &Samples) -> [f64; 2] {
        match self.peaks(samples) {
            Ok(p) => [
                p.position + JOINT_POSITION_MARGIN,
                p.rate_ratio - 1.0 + JOINT_RATE_MARGIN,
            ],
            Err(_) => [JOINT_TRACK_FAILED_G; 2],
        }
    }
}

impl Serialize for JointLimitCheck {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = ser.serialize_struct("JointLimitCheck", 4)?;
        st.serialize_field("joints", self.chain.joints())?;
        st.serialize_field("stance_joints", &self.seed)?;
        st.serialize_field("position_margin", &JOINT_POSITION_MARGIN)?;
        st.serialize_field("rate_margin", &JOINT_RATE_MARGIN)?;
        st.end()
    }
}

/// Tolerance on the equality constraints: |h| ≤ 1e-4 counts as satisfied, as in pymoo's
/// `calc_cv` and `ftfof_moo::EQ_TOLERANCE`, so the climbable set, `ftfof evaluate` and NSGA-II
/// agree on what is feasible.
///
/// The tolerance policy (README, "Decisions"): inequalities are feasible at g ≤ 0 with **no**
/// tolerance — sound because a curve that touches a bound by construction (P0 and P15 on the
/// position box, the rest points against the velocity limits, a run of equal control points
/// on the corridor) touches it exactly in floating point too (`ftfof_core::bezier` evaluates in
/// Bernstein form); the only equality, f_s6 = 0 (no_bending, radians), takes pymoo's 1e-4 rad,
/// far below any turn that matters and above the rounding of a turn of exactly 90°.
pub const EQUALITY_TOLERANCE: f64 = 1e-4;

/// Constraint values of one trajectory: g ≤ 0 feasible, |h| ≤ [`EQUALITY_TOLERANCE`] feasible.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ConstraintValues {
    /// Inequality values, in [`CurveConstraints::inequality_names`] order.
    pub g: Vec<f64>,
    /// Equality values, in [`CurveConstraints::equality_names`] order.
    pub h: Vec<f64>,
}

impl ConstraintValues {
    /// True when every g ≤ 0 and every |h| ≤ [`EQUALITY_TOLERANCE`].
    pub fn is_feasible(&self) -> bool {
        self.g.iter().all(|g| *g <= 0.0) && self.h.iter().all(|h| equality_met(*h))
    }
}

/// Whether an equality value meets its constraint (|h| ≤ [`EQUALITY_TOLERANCE`]; NaN never).
pub fn equality_met(h: f64) -> bool {
    h.abs() <= EQUALITY_TOLERANCE
}

const BOX_NAMES: [&str; 4] = ["x_min", "x_max", "z_min", "z_max"];

impl CurveConstraints {
    /// Names of the inequality constraints, e.g. "position_box.z_max", "velocity_limit.vx".
    pub fn inequality_names(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(b) = &self.position_box {
            for (k, name) in BOX_NAMES.iter().enumerate() {
                if b[k].is_some() {
                    v.push(format!("position_box.{name}"));
                }
            }
        }
        if self.velocity_limit.is_some() {
            v.push("velocity_limit.vx".into());
            v.push("velocity_limit.vz".into());
        }
        if self.press_in_depth_m.is_some() {
            v.push("press_in".into());
        }
        if self.detachment_corridor.is_some() {
            v.push("detachment_corridor.x".into());
            v.push("detachment_corridor.height".into());
        }
        if let (true, Some(b)) = (self.swing_control_point_box, &self.position_box) {
            for (k, name) in BOX_NAMES.iter().enumerate() {
                if b[k].is_some() {
                    v.push(format!("swing_control_point_box.{name}"));
                }
            }
        }
        if self.joint_limits.is_some() {
            v.push("joint_limits.position".into());
            v.push("joint_limits.rate".into());
        }
        v
    }

    /// Names of every constraint: the inequalities, then the equalities (the order of
    /// `g` followed by `h` in [`ConstraintValues`]).
    pub fn names(&self) -> Vec<String> {
        let mut v = self.inequality_names();
        v.extend(self.equality_names());
        v
    }

    /// Names of the constraints that `values` break (g > 0, or |h| > [`EQUALITY_TOLERANCE`]).
    pub fn violated(&self, values: &ConstraintValues) -> Vec<String> {
        let ineq = self
            .inequality_names()
            .into_iter()
            .zip(&values.g)
            .filter(|(_, g)| **g > 0.0);
        let eq = self
            .equality_names()
            .into_iter()
            .zip(&values.h)
            .filter(|(_, h)| !equality_met(**h));
        ineq.chain(eq).map(|(n, _)| n).collect()
    }

    /// Names of the equality constraints ("no_bending" for f_s6 = 0).
    pub fn equality_names(&self) -> Vec<String> {
        if self.no_bending_phases.is_some() {
            vec!["no_bending".into()]
        } else {
            Vec::new()
        }
    }

    /// Evaluates every constraint on a trajectory and its samples into `out` (buffers reused).
    ///
    /// Each inequality is the worst margin over the samples: e.g. `max_t z(t) − z_max`, so a
    /// satisfied constraint gives its (negative) clearance and a violated one its excess.
    pub fn evaluate_into(
        &self,
        trajectory: &BezierTrajectory,
        samples: &Samples,
        out: &mut ConstraintValues,
    ) -> Result<(), CoreError> {
        self.evaluate_samples_into(samples, Some(trajectory.control_points()), out)
    }

    /// Evaluates the constraints on the samples of any foot curve (e.g. a baseline).
    ///
    /// Without control points the swing control-point box does not apply and its values are
    /// −∞; without phase end times in the samples, `no_bending` covers the whole curve.
    /// `joint_limits` tracks the leg along these samples (they must start at the profile's P0,
    /// the stance foot, and be uniform in time, as [`FootCurve::sample_into`] makes them).
    ///
    /// [`FootCurve::sample_into`]: ftfof_core::FootCurve::sample_into
    pub fn evaluate_samples_into(
        &self,
        samples: &Samples,
        control_points: Option<&ControlPoints>,
        out: &mut ConstraintValues,
    ) -> Result<(), CoreError> {
        out.g.clear();
        out.h.clear();
        let (mut x_lo, mut x_hi, mut z_lo, mut z_hi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        let (mut vx, mut vz) = (0.0f64, 0.0f64);
        for (p, v) in samples.position.iter().zip(&samples.velocity) {
            x_lo = x_lo.min(p.x);
            x_hi = x_hi.max(p.x);
            z_lo = z_lo.min(p.z);
            z_hi = z_hi.max(p.z);
            vx = vx.max(v.x.abs());
            vz = vz.max(v.z.abs());
        }
        if !(x_lo.is_finite()
            && x_hi.is_finite()
            && z_lo.is_finite()
            && z_hi.is_finite()
            && vx.is_finite()
            && vz.is_finite())
        {
            return Err(CoreError::BadSeries {
                what: "trajectory samples",
                why: "empty or not finite".into(),
            });
        }
        let box_g =
            |b: &[Option<f64>; 4], lo_x: f64, hi_x: f64, lo_z: f64, hi_z: f64, g: &mut Vec<f64>| {
                if let Some(m) = b[0] {
                    g.push(m - lo_x);
                }
                if let Some(m) = b[1] {
                    g.push(hi_x - m);
                }
                if let Some(m) = b[2] {
                    g.push(m - lo_z);
                }
                if let Some(m) = b[3] {
                    g.push(hi_z - m);
                }
            };
        if let Some(b) = &self.position_box {
            box_g(b, x_lo, x_hi, z_lo, z_hi, &mut out.g);
        }
        if let Some([lx, lz]) = self.velocity_limit {
            out.g.push(vx - lx);
            out.g.push(vz - lz);
        }
        if let Some(d) = self.press_in_depth_m {
            out.g.push(-d - z_lo);
        }
        if let Some([height, max_x]) = self.detachment_corridor {
            // The start sample lies below `height` (checked at load), so `worst_x` is finite.
            let worst_x = samples
                .position
                .iter()
                .take_while(|p| p.z < height)
                .map(|p| p.x)
                .fold(f64::NEG_INFINITY, f64::max);
            out.g.push(worst_x - max_x);
            out.g.push(height - z_hi);
        }
        match (
            self.swing_control_point_box,
            &self.position_box,
            control_points,
        ) {
            (true, Some(b), None) => {
                out.g.extend(b.iter().flatten().map(|_| f64::NEG_INFINITY));
            }
            (true, Some(b), Some(cps)) => {
                let cps = &cps.0[6..10];
                let lo_x = cps.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
                let hi_x = cps.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
                let lo_z = cps.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
                let hi_z = cps.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
                box_g(b, lo_x, hi_x, lo_z, hi_z, &mut out.g);
            }
            _ => {}
        }
        if let Some(check) = &self.joint_limits {
            out.g.extend(check.values(samples));
        }
        if let Some(phases) = &self.no_bending_phases {
            out.h.push(phase_bending(samples, phases)?);
        }
        Ok(())
    }

    /// [`evaluate_into`](Self::evaluate_into) returning fresh buffers.
    pub fn evaluate(
        &self,
        trajectory: &BezierTrajectory,
        samples: &Samples,
    ) -> Result<ConstraintValues, CoreError> {
        let mut out = ConstraintValues::default();
        self.evaluate_into(trajectory, samples, &mut out)?;
        Ok(out)
    }
}

/// f_s6 over the samples that fall in the given phases (all three = the whole curve).
fn phase_bending(samples: &Samples, phases: &[Phase]) -> Result<f64, CoreError> {
    let all = [Phase::Detachment, Phase::Swing, Phase::Adhesion]
        .iter()
        .all(|p| phases.contains(p));
    let Some([t1, t2, _]) = samples.phase_end_times.filter(|_| !all) else {
        return bending(&samples.position);
    };
    // Contiguous runs of included samples are scored separately, so excluding a middle phase
    // does not create a fake corner between its neighbours.
    let mut total = 0.0;
    let mut run: Vec<ftfof_core::Point3> = Vec::with_capacity(samples.len());
    // Phases are closed intervals: a sample on a join (the grid puts it exactly at T1 or T2)
    // is the end of one phase and the start of the next, and is included if either is.
    let included = |t: f64| {
        (t <= t1 && phases.contains(&Phase::Detachment))
            || (t >= t1 && t <= t2 && phases.contains(&Phase::Swing))
            || (t >= t2 && phases.contains(&Phase::Adhesion))
    };
    for (t, p) in samples.t.iter().zip(&samples.position) {
        if included(*t) {
            run.push(*p);
        } else {
            if run.len() >= 3 {
                total += bending(&run)?;
            }
            run.clear();
        }
    }
    if run.len() >= 3 {
        total += bending(&run)?;
    }
    Ok(total)
}
