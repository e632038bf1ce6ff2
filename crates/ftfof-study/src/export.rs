//! The export stage: a trajectory at the controller rate in Cartesian and joint space, for
//! ROS 2 (`joint_trajectory.json`, `trajectory_msgs/JointTrajectory` field for field) and for
//! custom controllers (`trajectory.csv` described by `trajectory.meta.json`).

use crate::events::Ctx;
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::say;
use ftfof_core::{BezierTrajectory, DecisionVector, FootCurve};
use ftfof_kin::{
    CartesianSample, IkOptions, Joint, JointKind, LegModel, LimitViolation, to_joint_space,
};
use ftfof_profile::{LegSource, Profile, ProfileLeg, TrajectoryFile};
use miette::{IntoDiagnostic, Result, miette};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What to export.
#[derive(Debug, Clone, PartialEq)]
pub enum ExportSource {
    /// A decision vector of the profile (m).
    Decision(DecisionVector),
    /// A trajectory file (`ftfof-trajectory` JSON), e.g. a run's `optimize/selected.trajectory.json`.
    TrajectoryFile(PathBuf),
}

/// The settings of the export stage.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSettings {
    /// The profile as the user named it (for advice that repeats the command).
    pub profile_arg: String,
    /// The trajectory.
    pub source: ExportSource,
    /// Controller rate, Hz (samples at t = k / rate; the last sample is at T).
    pub rate_hz: f64,
    /// Output folder (default: runs/<profile>-export).
    pub out: Option<PathBuf>,
    /// Report joint-limit violations as warnings and write the files anyway.
    pub allow_limit_violations: bool,
    /// Export a trajectory file written for another profile (a warning instead of an error).
    pub allow_other_profile: bool,
}

/// Refuses a trajectory written for another profile than `p`: by the file's `profile` name and
/// by its landing point P15 against the profile's. With `allow`, both are warnings.
pub fn check_written_for(
    ctx: &Ctx<'_>,
    path: &Path,
    file_profile: Option<&str>,
    landing: ftfof_core::Point3,
    p: &Profile,
    allow: bool,
) -> Result<()> {
    let mut problems = Vec::new();
    if let Some(name) = file_profile
        && !name.eq_ignore_ascii_case(&p.name)
    {
        problems.push(format!(
            "it was written for profile {name}, not for {}",
            p.name
        ));
    }
    if landing.max_abs_diff(p.landing) > 1e-9 {
        problems.push(format!(
            "its landing point P15 = ({}, {}, {}) m is not {}'s P15 = ({}, {}, {}) m",
            landing.x, landing.y, landing.z, p.name, p.landing.x, p.landing.y, p.landing.z
        ));
    }
    if problems.is_empty() {
        return Ok(());
    }
    let what = format!("{}: {}", path.display(), problems.join("; "));
    if allow {
        ctx.events
            .warning(&format!("warning: {what} (--allow-other-profile)"));
        return Ok(());
    }
    Err(miette!(
        help = format!(
            "pass the profile it was written for (--profile), or --allow-other-profile to export it with {} anyway",
            p.name
        ),
        "{what}"
    ))
}

/// The profile's leg, or an error saying how to add one (`arg`: the profile as the user named it).
pub fn leg_of<'a>(p: &'a Profile, arg: &str) -> Result<&'a ProfileLeg> {
    p.leg.as_ref().ok_or_else(|| {
        miette!(
            help = "add a [leg] table (dh = [...], links = [...] or urdf = \"leg.urdf\" with foot = \"<link>\", and stance_foot_m); see `ftfof profile show mst-m3f`",
            "profile `{arg}` ({}) has no [leg] table, so it has no joint space",
            p.name
        )
    })
}

/// Where the leg model comes from, for messages and the export's metadata.
pub fn source_text(leg: &ProfileLeg) -> String {
    match &leg.source {
        LegSource::Dh => "DH table in the profile".into(),
        LegSource::Links => "link table in the profile".into(),
        LegSource::Urdf { path, foot, base } => format!(
            "URDF {} (foot link `{foot}`, base link `{}`)",
            path.display(),
            base.as_deref().unwrap_or("root")
        ),
    }
}

/// The unit of a joint's position (rad or m).
pub fn unit(j: &Joint) -> &'static str {
    j.kind.unit()
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RosDuration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl RosDuration {
    /// From seconds, rounded to the nearest nanosecond.
    pub fn from_secs(t: f64) -> Result<Self> {
        if !(t.is_finite() && t >= 0.0 && t < i32::MAX as f64) {
            return Err(miette!("time {t} s cannot be a ROS duration"));
        }
        let total_ns = (t * 1e9).round() as u64;
        Ok(RosDuration {
            sec: (total_ns / 1_000_000_000) as i32,
            nanosec: (total_ns % 1_000_000_000) as u32,
        })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RosHeader {
    /// Zero stamp: "start now" for joint_trajectory_controller.
    pub stamp: RosDuration,
    /// Frame id (empty, as for joint-space trajectories).
    pub frame_id: String,
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RosJointTrajectoryPoint {
    /// Joint positions, rad (revolute) or m (prismatic).
    pub positions: Vec<f64>,
    /// Joint velocities, rad/s or m/s.
    pub velocities: Vec<f64>,
    /// Joint accelerations, rad/s² or m/s².
    pub accelerations: Vec<f64>,
    /// Efforts (empty: not commanded).
    pub effort: Vec<f64>,
    /// Time from the start of the trajectory.
    pub time_from_start: RosDuration,
}

/// `trajectory_msgs/msg/JointTrajectory`, field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RosJointTrajectory {
    /// Header (zero stamp, empty frame).
    pub header: RosHeader,
    /// Joint names, in the order of every point's arrays.
    pub joint_names: Vec<String>,
    /// The points, strictly increasing in time_from_start.
    pub points: Vec<RosJointTrajectoryPoint>,
}

/// One column of `trajectory.csv`, described in `trajectory.meta.json`.
#[derive(Debug, Serialize)]
struct Column {
    name: String,
    unit: String,
    description: String,
}

/// `path` relative to the folder `base`, lexically (no file-system access), when both are
/// relative or both absolute; otherwise `path` as given.
fn relative_to(path: &Path, base: &Path) -> PathBuf {
    use std::path::Component;
    if path.is_absolute() != base.is_absolute()
        || path.components().any(|c| c == Component::ParentDir)
        || base.components().any(|c| c == Component::ParentDir)
    {
        return path.to_path_buf();
    }
    let norm = |p: &Path| -> Vec<std::ffi::OsString> {
        p.components()
            .filter(|c| *c != Component::CurDir)
            .map(|c| c.as_os_str().to_os_string())
            .collect()
    };
    let (pc, bc) = (norm(path), norm(base));
    let common = pc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..bc.len() {
        rel.push("..");
    }
    for c in &pc[common..] {
        rel.push(c);
    }
    rel
}

/// `trajectory.meta.json`.
#[derive(Debug, Serialize)]
struct ExportMeta {
    format: &'static str,
    profile: String,
    leg_label: String,
    leg_source: String,
    source: String,
    rate_hz: f64,
    samples: usize,
    duration_s: f64,
    frame: &'static str,
    stance_foot_base_m: [f64; 3],
    start_m: [f64; 3],
    joint_names: Vec<String>,
    joints: Vec<Joint>,
    joint_rates_method: &'static str,
    max_ik_residual_m: f64,
    limit_violations: Vec<LimitViolation>,
    columns: Vec<Column>,
}

/// Sample times at `rate`: k / rate for k = 0, 1, … while ≤ T, plus T itself if the grid
/// does not end on it.
fn sample_times(duration: f64, rate: f64) -> Result<Vec<f64>> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(miette!(
            "--rate must be a positive number of Hz, got {rate}"
        ));
    }
    let n = (duration * rate + 1e-9).floor();
    if n > 10_000_000.0 {
        return Err(miette!(
            "--rate {rate} Hz over {duration} s gives {n} samples; at most 10 000 000"
        ));
    }
    let n = n as usize;
    let mut t: Vec<f64> = (0..=n).map(|k| k as f64 / rate).collect();
    if let Some(last) = t.last_mut()
        && (duration - *last).abs() <= 1e-9
    {
        *last = duration;
    } else {
        t.push(duration);
    }
    Ok(t)
}

/// Writes the trajectory at the controller rate into the export folder: `trajectory.csv`
/// (Cartesian and joint space), `trajectory.meta.json` and `joint_trajectory.json` (ROS 2).
pub fn export(ctx: &Ctx<'_>, p: &Profile, a: &ExportSettings) -> Result<()> {
    let leg = leg_of(p, &a.profile_arg)?;
    let (trajectory, source): (BezierTrajectory, String) = match &a.source {
        ExportSource::Decision(dv) => {
            let tr = p.trajectory(dv).into_diagnostic()?;
            (tr, format!("decision vector {:?} m", dv.0))
        }
        ExportSource::TrajectoryFile(path) => {
            let f = TrajectoryFile::read(path).map_err(|e| miette!("trajectory file {e}"))?;
            let tr = f
                .to_trajectory()
                .map_err(|e| miette!("trajectory file {}: {e}", path.display()))?;
            check_written_for(
                ctx,
                path,
                f.profile.as_deref(),
                tr.control_points().0[15],
                p,
                a.allow_other_profile,
            )?;
            let p0 = tr.control_points().0[0];
            if p0.max_abs_diff(p.start) > 1e-9 {
                return Err(miette!(
                    help = "the leg's stance foot is the profile's start point; write the trajectory for this profile",
                    "trajectory file {}: P0 = ({}, {}, {}) m is not the profile's start point P0 = ({}, {}, {}) m",
                    path.display(),
                    p0.x,
                    p0.y,
                    p0.z,
                    p.start.x,
                    p.start.y,
                    p.start.z
                ));
            }
            (tr, "trajectory file".to_string())
        }
    };
    let times = sample_times(trajectory.duration(), a.rate_hz)?;
    let cart: Vec<CartesianSample> = times
        .iter()
        .map(|&t| {
            let s = trajectory.state(t);
            CartesianSample {
                t,
                position: [s.position.x, s.position.y, s.position.z],
                velocity: [s.velocity.x, s.velocity.y, s.velocity.z],
                acceleration: [s.acceleration.x, s.acceleration.y, s.acceleration.z],
            }
        })
        .collect();
    let jt = to_joint_space(
        &leg.chain,
        &leg.frame,
        &cart,
        Some(&leg.stance_joints),
        &IkOptions::default(),
    )
    .into_diagnostic()?;
    if !jt.violations.is_empty() {
        let shown: Vec<String> = jt
            .violations
            .iter()
            .take(5)
            .map(|v| format!("  {v}"))
            .collect();
        let summary = format!(
            "{} joint-limit violation(s) in {} samples; first:\n{}",
            jt.violations.len(),
            cart.len(),
            shown.join("\n")
        );
        if !a.allow_limit_violations {
            // Under `ftfof run` a rerun gives the same optimum, and `run` has no
            // --allow-limit-violations: name the export command that writes it anyway.
            let help = match (&a.source, &a.out) {
                (ExportSource::TrajectoryFile(t), Some(o)) if ctx.in_run => format!(
                    "rerunning cannot change this (same inputs, same optimum); to write it anyway: `ftfof export --profile {} --trajectory {} --rate {} --out {} --allow-limit-violations`",
                    a.profile_arg,
                    t.display(),
                    a.rate_hz,
                    o.display()
                ),
                _ => "slow the trajectory down, change it, or pass --allow-limit-violations to write it anyway".into(),
            };
            return Err(miette!(help = help, "{summary}"));
        }
        ctx.events.warning(&format!("warning: {summary}"));
    }
    let names = jt.joint_names.clone();
    let joints = leg.chain.joints().to_vec();
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("{}-export", p.name.to_ascii_lowercase()))
    });
    // trajectory.csv
    let mut columns = vec![
        col("t_s", "s", "time from the start of detachment"),
        col(
            "x_m",
            "m",
            "foot x, trajectory frame (forward along the wall, from P0)",
        ),
        col("y_m", "m", "foot y, trajectory frame (lateral)"),
        col("z_m", "m", "foot z, trajectory frame (out of the wall)"),
        col("vx_mps", "m/s", "foot velocity x (analytic)"),
        col("vy_mps", "m/s", "foot velocity y"),
        col("vz_mps", "m/s", "foot velocity z"),
        col("ax_mps2", "m/s^2", "foot acceleration x (analytic)"),
        col("ay_mps2", "m/s^2", "foot acceleration y"),
        col("az_mps2", "m/s^2", "foot acceleration z"),
    ];
    for (prefix, what, suffix) in [
        ("q_", "position", ""),
        ("qd_", "rate", "/s"),
        ("qdd_", "acceleration", "/s^2"),
    ] {
        for j in &joints {
            columns.push(col(
                &format!("{prefix}{}", j.name),
                &format!("{}{suffix}", unit(j)),
                &format!("joint `{}` {what}", j.name),
            ));
        }
    }
    let header: Vec<String> = columns.iter().map(|c| c.name.clone()).collect();
    let rows: Vec<Vec<String>> = cart
        .iter()
        .zip(&jt.samples)
        .map(|(c, j)| {
            let mut r = vec![num(c.t)];
            r.extend(c.position.iter().map(|v| num(*v)));
            r.extend(c.velocity.iter().map(|v| num(*v)));
            r.extend(c.acceleration.iter().map(|v| num(*v)));
            r.extend(j.positions.iter().map(|v| num(*v)));
            r.extend(j.velocities.iter().map(|v| num(*v)));
            r.extend(j.accelerations.iter().map(|v| num(*v)));
            r
        })
        .collect();
    // joint_trajectory.json
    let mut points = Vec::with_capacity(jt.samples.len());
    for s in &jt.samples {
        points.push(RosJointTrajectoryPoint {
            positions: s.positions.clone(),
            velocities: s.velocities.clone(),
            accelerations: s.accelerations.clone(),
            effort: Vec::new(),
            time_from_start: RosDuration::from_secs(s.t)?,
        });
    }
    for w in points.windows(2) {
        let (t0, t1) = (w[0].time_from_start, w[1].time_from_start);
        if (t1.sec, t1.nanosec) <= (t0.sec, t0.nanosec) {
            return Err(miette!(
                "--rate {} Hz is too fine for nanosecond time stamps (two samples at {}.{:09} s)",
                a.rate_hz,
                t1.sec,
                t1.nanosec
            ));
        }
    }
    let ros = RosJointTrajectory {
        header: RosHeader {
            stamp: RosDuration { sec: 0, nanosec: 0 },
            frame_id: String::new(),
        },
        joint_names: names.clone(),
        points,
    };
    // The trajectory file is named relative to the export folder (`../optimize/…` in a run
    // folder): the reference survives moving the folder, and the meta file does not depend on
    // the folder's name, so two runs with the same seed write identical files.
    let source = match &a.source {
        ExportSource::TrajectoryFile(path) => {
            format!("{source} {}", relative_to(path, &out).display())
        }
        ExportSource::Decision(_) => source,
    };
    let meta = ExportMeta {
        format: "ftfof-export-1",
        profile: p.name.clone(),
        leg_label: leg.label.clone(),
        leg_source: source_text(leg),
        source,
        rate_hz: a.rate_hz,
        samples: cart.len(),
        duration_s: trajectory.duration(),
        frame: "trajectory frame: x forward along the wall, y lateral, z out of the wall, origin at P0; base frame = trajectory frame shifted so that P0 is at stance_foot_base_m (axes parallel)",
        stance_foot_base_m: leg.frame.stance_foot_m,
        start_m: leg.frame.start_m,
        joint_names: names,
        joints: joints.clone(),
        joint_rates_method: "q = IK(p) per sample (damped least squares within the joint limits, seeded with the previous sample, the first with the stance configuration); q_dot = J+ v; q_ddot = J+ (a - J_dot q_dot), with J+ the Moore-Penrose pseudo-inverse and J_dot q_dot analytic",
        max_ik_residual_m: jt.max_ik_residual_m,
        limit_violations: jt.violations.clone(),
        columns,
    };
    write_csv(&out.join("trajectory.csv"), &header, &rows)?;
    write_json(&out.join("trajectory.meta.json"), &meta)?;
    let mut ros_text = serde_json::to_string(&ros).into_diagnostic()?;
    ros_text.push('\n');
    write_atomic(&out.join("joint_trajectory.json"), ros_text.as_bytes())?;
    say_summary(ctx, &out, p, leg, &jt, cart.len(), a.rate_hz);
    Ok(())
}

fn col(name: &str, unit: &str, description: &str) -> Column {
    Column {
        name: name.to_string(),
        unit: unit.to_string(),
        description: description.to_string(),
    }
}

fn say_summary(
    ctx: &Ctx<'_>,
    out: &Path,
    p: &Profile,
    leg: &ProfileLeg,
    jt: &ftfof_kin::JointTrajectory,
    n: usize,
    rate: f64,
) {
    say!(
        ctx,
        "profile {}: {n} samples at {rate} Hz, joints {}",
        p.name,
        jt.joint_names.join(", ")
    );
    if !leg.label.is_empty() {
        say!(ctx, "  leg: {}", leg.label);
    }
    for (i, j) in leg.chain.joints().iter().enumerate() {
        let (mut lo, mut hi, mut rate_max) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for s in &jt.samples {
            lo = lo.min(s.positions[i]);
            hi = hi.max(s.positions[i]);
            rate_max = rate_max.max(s.velocities[i].abs());
        }
        let u = j.kind.unit();
        let kind = if j.kind == JointKind::Revolute {
            "revolute"
        } else {
            "prismatic"
        };
        say!(
            ctx,
            "  {:12} ({kind}) q in [{lo:+.4}, {hi:+.4}] {u} (limits [{:+.4}, {:+.4}]), max |q_dot| {rate_max:.4} {u}/s (limit {:.4})",
            j.name,
            j.lower,
            j.upper,
            j.max_rate
        );
    }
    say!(
        ctx,
        "  max IK residual {:.2e} m; {} limit violation(s)",
        jt.max_ik_residual_m,
        jt.violations.len()
    );
    say!(
        ctx,
        "wrote {}/trajectory.csv, trajectory.meta.json, joint_trajectory.json",
        out.display()
    );
}

#[cfg(test)]
mod tests {
    use super::relative_to;
    use std::path::{Path, PathBuf};

    #[test]
    fn a_trajectory_is_named_relative_to_the_export_folder() {
        let rel = |p: &str, b: &str| relative_to(Path::new(p), Path::new(b));
        assert_eq!(
            rel("runs/a/optimize/selected.trajectory.json", "runs/a/export"),
            PathBuf::from("../optimize/selected.trajectory.json")
        );
        assert_eq!(
            rel("/r/x/t.json", "/r/y/z"),
            PathBuf::from("../../x/t.json")
        );
        assert_eq!(rel("./t.json", "out"), PathBuf::from("../t.json"));
        // Mixed or `..` paths cannot be related lexically: kept as given.
        assert_eq!(rel("/abs/t.json", "out"), PathBuf::from("/abs/t.json"));
        assert_eq!(rel("../t.json", "out"), PathBuf::from("../t.json"));
    }
}
