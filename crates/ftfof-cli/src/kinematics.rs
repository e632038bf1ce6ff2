//! `ftfof limits` (P_pl and V_pl from the profile's leg) and `ftfof export` (a trajectory at the
//! controller rate in Cartesian and joint space, for ROS 2 and for custom controllers).

use clap::Args;
use ftfof_core::DecisionVector;
use ftfof_kin::{Attained, FootLimitsReport, Joint, LegModel};
use ftfof_study::export::{ExportSettings, ExportSource, leg_of, source_text, unit};
use ftfof_study::{Ctx, load_profile};
use miette::{IntoDiagnostic, Result, miette};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `ftfof limits`.
#[derive(Debug, Args)]
pub struct LimitsArgs {
    /// Built-in profile name or path to a TOML profile with a `[leg]` table.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Joint-grid values per joint (default: the profile's `leg.grid_per_joint`, else 32 for
    /// three joints).
    #[arg(long)]
    pub grid: Option<usize>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `ftfof export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Built-in profile name or path to a TOML profile with a `[leg]` table.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// The 12 decision variables, comma-separated, in the paper's order
    /// [P3x, P4x, P5x, P10x, P11x, P12x, P3z, P4z, P5z, P10z, P11z, P12z] (metres, or mm with --mm).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "trajectory")]
    pub decision: Option<String>,
    /// The values of --decision are in millimetres (as the paper prints them).
    #[arg(long, requires = "decision")]
    pub mm: bool,
    /// A trajectory file (JSON: format "ftfof-trajectory", control_points_m P0..P15,
    /// segment_durations_s).
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Controller rate, Hz (samples at t = k / rate; the last sample is at T).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Output directory (default: runs/<profile>-export).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Report joint-limit violations as warnings and write the files anyway.
    #[arg(long)]
    pub allow_limit_violations: bool,
    /// Export a trajectory file written for another profile (its `profile` name or its landing
    /// point differs), e.g. for a variant of the same robot; P0 must still be this profile's start.
    #[arg(long)]
    pub allow_other_profile: bool,
}

fn fmt_joints(q: &[f64]) -> String {
    q.iter()
        .map(|v| format!("{v:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The JSON of `ftfof limits --json`.
#[derive(Debug, Serialize)]
struct LimitsJson<'a> {
    profile: &'a str,
    leg_label: &'a str,
    leg_source: String,
    joints: &'a [Joint],
    stance_foot_m: [f64; 3],
    stance_joints: &'a [f64],
    computed: &'a FootLimitsReport,
    profile_limits: &'a ftfof_profile::FootLimits,
}

/// `ftfof limits`.
pub fn limits(a: LimitsArgs) -> Result<()> {
    let p = load_profile(&a.profile)?;
    let leg = leg_of(&p, &a.profile)?;
    let report = match a.grid {
        None => leg.limits(),
        Some(g) => {
            if g < 2 {
                return Err(miette!("--grid must be at least 2, got {g}"));
            }
            let mut l = leg.clone();
            l.limit_options.grid_per_joint = Some(g);
            l.compute_limits()
        }
    }
    .into_diagnostic()?;
    if a.json {
        let j = LimitsJson {
            profile: &p.name,
            leg_label: &leg.label,
            leg_source: source_text(leg),
            joints: leg.chain.joints(),
            stance_foot_m: leg.frame.stance_foot_m,
            stance_joints: &leg.stance_joints,
            computed: &report,
            profile_limits: &p.limits,
        };
        println!("{}", serde_json::to_string_pretty(&j).into_diagnostic()?);
        return Ok(());
    }
    println!("profile {}", p.name);
    if !leg.label.is_empty() {
        println!("leg: {}", leg.label);
    }
    println!("  {}", source_text(leg));
    for j in leg.chain.joints() {
        println!(
            "  joint {:12} [{:+.4}, {:+.4}] {u}, |rate| <= {:.4} {u}/s",
            j.name,
            j.lower,
            j.upper,
            j.max_rate,
            u = unit(j)
        );
    }
    let s = leg.frame.stance_foot_m;
    println!(
        "  stance foot P0 = ({:.4}, {:.4}, {:.4}) m in the base frame, joints [{}]",
        s[0],
        s[1],
        s[2],
        fmt_joints(&leg.stance_joints)
    );
    println!(
        "maximum foot position P_pl (trajectory frame, feasible set: joint box and z <= x), safety factor {}:",
        report.position_safety
    );
    let line = |name: &str, a: &Attained, u: &str| {
        println!(
            "  {name} = {:.6} {u} raw -> {:.6} {u}  at joints [{}]{}  (foot at ({:.4}, {:.4}, {:.4}) m)",
            a.raw,
            a.limit,
            fmt_joints(&a.joints),
            a.joint_rates
                .as_ref()
                .map(|r| format!(", rates [{}]", fmt_joints(r)))
                .unwrap_or_default(),
            a.foot_m[0],
            a.foot_m[1],
            a.foot_m[2]
        );
    };
    line("P_pl,x", &report.position_x, "m");
    line("P_pl,z", &report.position_z, "m");
    println!(
        "maximum foot velocity V_pl (|J q_dot| over the same set, joint rates within limits), safety factor {}:",
        report.velocity_safety
    );
    line("V_pl,x", &report.velocity_x, "m/s");
    line("V_pl,z", &report.velocity_z, "m/s");
    println!(
        "method: {} ({} kinematics evaluations)",
        report.method, report.evaluations
    );
    let l = &p.limits;
    println!(
        "the profile uses P_pl = ({:.6}, {:.6}) m, V_pl = ({:.6}, {:.6}) m/s (source = {})",
        l.position_m[0],
        l.position_m[1],
        l.velocity_mps[0],
        l.velocity_mps[1],
        match l.source {
            ftfof_profile::schema::LimitsSource::Given => "given",
            ftfof_profile::schema::LimitsSource::Leg => "leg",
        }
    );
    Ok(())
}

fn parse_decision(s: &str, mm: bool) -> Result<DecisionVector> {
    let v = crate::commands::parse_vector(s, "--decision")?;
    Ok(DecisionVector(if mm { v.map(|x| x * 1e-3) } else { v }))
}

/// `ftfof export`.
pub fn export(a: ExportArgs) -> Result<()> {
    let p = load_profile(&a.profile)?;
    let source = match (&a.decision, &a.trajectory) {
        (Some(d), None) => ExportSource::Decision(parse_decision(d, a.mm)?),
        (None, Some(path)) => ExportSource::TrajectoryFile(path.clone()),
        _ => {
            return Err(miette!(
                "give --decision \"…\" (optionally with --mm) or --trajectory FILE"
            ));
        }
    };
    let (events, cancel) = crate::terminal::plain();
    ftfof_study::export::export(
        &Ctx::new(&events, &cancel),
        &p,
        &ExportSettings {
            profile_arg: a.profile.clone(),
            source,
            rate_hz: a.rate,
            out: a.out.clone(),
            allow_limit_violations: a.allow_limit_violations,
            allow_other_profile: a.allow_other_profile,
        },
    )
}
