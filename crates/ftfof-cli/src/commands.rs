//! The subcommands.

use clap::Args;
use ftfof_core::objectives::{adhesion_path_length, bending, mean_lift_height};
use ftfof_core::{
    Baseline, BaselineKind, BezierTrajectory, DECISION_VARIABLE_NAMES, DecisionVector, FootCurve,
    N_DECISION, Samples,
};
use ftfof_profile::{
    BUILTIN_PROFILES, ConstraintValues, Profile, ProfileOrigin, builtin_text,
    random_feasible_bezier,
};
use ftfof_study::output::{num, write_csv, write_json};
use ftfof_study::profile::{describe_profile, mm, paper_optimum, report_reference};
use ftfof_study::{Ctx, load_profile};
use miette::{IntoDiagnostic, Result, miette};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// `ftfof profile list`.
pub fn profile_list() -> Result<()> {
    for (name, text) in BUILTIN_PROFILES {
        let p = Profile::from_toml(text, ProfileOrigin::Builtin(name.into())).into_diagnostic()?;
        println!("{name:10} {}", p.description);
    }
    Ok(())
}

/// `ftfof profile show NAME`.
pub fn profile_show(name: &str) -> Result<()> {
    let text = builtin_text(name).ok_or_else(|| {
        let names: Vec<&str> = BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect();
        miette!(
            "no built-in profile `{name}`; built-in profiles: {}",
            names.join(", ")
        )
    })?;
    print!("{text}");
    Ok(())
}

/// `ftfof profile check P`.
pub fn profile_check(arg: &str) -> Result<()> {
    let p = load_profile(arg)?;
    let (events, cancel) = crate::terminal::plain();
    let ctx = Ctx::new(&events, &cancel);
    describe_profile(&ctx, &p);
    if let Some(opt) = paper_optimum(&p) {
        report_reference(&ctx, &p, &opt)?;
    }
    println!("ok: the profile is valid and its constraint set is feasible");
    Ok(())
}

/// Arguments of `ftfof sample`.
#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Number of climbable trajectories to keep.
    #[arg(long, default_value_t = 1000)]
    pub n: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (default: runs/<profile>-sample-seed<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Give up after this many draws (default: 1000 per requested trajectory).
    #[arg(long)]
    pub max_draws: Option<usize>,
}

/// `ftfof sample`.
pub fn sample(a: SampleArgs) -> Result<()> {
    let p = load_profile(&a.profile)?;
    let dir = a
        .out
        .unwrap_or_else(|| crate::default_out("sample", &p.name, a.seed));
    let (events, cancel) = crate::terminal::plain();
    ftfof_study::sample::sample(
        &Ctx::new(&events, &cancel),
        &p,
        &ftfof_study::sample::SampleSettings {
            n: a.n,
            seed: a.seed,
            max_draws: a.max_draws,
        },
        &dir,
    )
}

/// Arguments of `ftfof evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// The 12 decision variables, comma-separated, in the paper's order
    /// [P3x, P4x, P5x, P10x, P11x, P12x, P3z, P4z, P5z, P10z, P11z, P12z] (metres, or mm with --mm).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "unit")]
    pub decision: Option<String>,
    /// The values of --decision are in millimetres (as the paper prints them).
    #[arg(long)]
    pub mm: bool,
    /// 12 unit-cube coordinates to decode instead of a decision vector.
    #[arg(long)]
    pub unit: Option<String>,
    /// Number of samples of the written trajectory (default: the profile's).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Write the sampled trajectory (t, position, velocity, acceleration, phase) to this CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub(crate) fn parse_vector(s: &str, what: &str) -> Result<[f64; N_DECISION]> {
    let parts: Vec<&str> = s
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != N_DECISION {
        return Err(miette!(
            "{what} needs {N_DECISION} comma-separated numbers, got {}",
            parts.len()
        ));
    }
    let mut v = [0.0; N_DECISION];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p.parse::<f64>().map_err(|_| {
            miette!(
                "{what}: value {} ({}) `{p}` is not a number",
                i + 1,
                DECISION_VARIABLE_NAMES[i]
            )
        })?;
        if !v[i].is_finite() {
            return Err(miette!(
                "{what}: value {} ({}) is not finite",
                i + 1,
                DECISION_VARIABLE_NAMES[i]
            ));
        }
    }
    Ok(v)
}

fn write_samples(path: &Path, s: &Samples) -> Result<()> {
    let header: Vec<String> = [
        "t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2", "az_mps2",
        "phase",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = (0..s.len())
        .map(|i| {
            let (p, v, a) = (s.position[i], s.velocity[i], s.acceleration[i]);
            let phase = match s.phase_end_times {
                Some([t1, t2, _]) => {
                    if s.t[i] <= t1 {
                        "0"
                    } else if s.t[i] <= t2 {
                        "1"
                    } else {
                        "2"
                    }
                }
                None => "",
            };
            vec![
                num(s.t[i]),
                num(p.x),
                num(p.y),
                num(p.z),
                num(v.x),
                num(v.y),
                num(v.z),
                num(a.x),
                num(a.y),
                num(a.z),
                phase.to_string(),
            ]
        })
        .collect();
    write_csv(path, &header, &rows)
}

fn print_constraints(p: &Profile, cv: &ConstraintValues) {
    let violated = p.constraints.violated(cv);
    for (name, v) in p.constraints.names().iter().zip(cv.g.iter().chain(&cv.h)) {
        let (status, shown) = if v.is_infinite() {
            ("n/a", String::from("-"))
        } else if violated.contains(name) {
            ("VIOLATED", format!("{v:+.6e}"))
        } else {
            ("ok", format!("{v:+.6e}"))
        };
        println!("  {name:32} {shown:>14}  {status}");
    }
}

/// `ftfof evaluate`: whether the trajectory meets every curve constraint (`main` turns `false`
/// into exit status 2).
pub fn evaluate(a: EvaluateArgs) -> Result<bool> {
    let p = load_profile(&a.profile)?;
    let dv = match (&a.decision, &a.unit) {
        (Some(d), None) => {
            let mut v = parse_vector(d, "--decision")?;
            if a.mm {
                v = v.map(|x| x * 1e-3);
            }
            DecisionVector(v)
        }
        (None, Some(u)) => p
            .policy
            .decode(&parse_vector(u, "--unit")?)
            .into_diagnostic()?,
        _ => return Err(miette!("give --decision (optionally with --mm) or --unit")),
    };
    let tr: BezierTrajectory = p.trajectory(&dv).into_diagnostic()?;
    println!("profile {}", p.name);
    match p.policy.encode(&dv, 1e-9) {
        Ok(u) => println!(
            "bound, order and shape rules: met (unit-cube coordinates {})",
            u.iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Err(e) => println!("bound, order and shape rules: BROKEN: {e}"),
    }
    println!("control points (mm):");
    for (i, c) in tr.control_points().0.iter().enumerate() {
        println!("  P{i:<2} ({:>9}, {:>9}, {:>9})", mm(c.x), mm(c.y), mm(c.z));
    }
    let (s, cv) = p.check(&tr).into_diagnostic()?;
    let fine = tr.sample(20_001).into_diagnostic()?;
    println!(
        "curve: max x = {} mm, max z = {} mm, min z = {} mm (on 20001 samples)",
        mm(fine.max_x()),
        mm(fine.max_z()),
        mm(fine.min_z())
    );
    println!("curve constraints on {} samples:", p.samples);
    print_constraints(&p, &cv);
    println!(
        "trajectory objectives: f_s4 = {:.6} m, f_s5 = {:.6} m, f_s6 = {:.6} rad (whole curve)",
        mean_lift_height(&s).into_diagnostic()?,
        adhesion_path_length(&tr),
        bending(&s.position).into_diagnostic()?
    );
    println!(
        "{}",
        if cv.is_feasible() {
            "feasible"
        } else {
            "NOT feasible"
        }
    );
    if let Some(out) = a.out {
        let n = a.samples.unwrap_or(p.samples);
        let s = tr.sample(n).into_diagnostic()?;
        write_samples(&out, &s)?;
        println!("wrote {}", out.display());
    }
    Ok(cv.is_feasible())
}

/// Arguments of `ftfof baselines`.
#[derive(Debug, Args)]
pub struct BaselinesArgs {
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Lift height H of the analytic baselines, m (default: the profile's P_pl,z).
    #[arg(long)]
    pub lift: Option<f64>,
    /// Seed of the random feasible Bezier baseline.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write each baseline's sampled trajectory and a summary here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Serialize)]
struct BaselineSummary {
    name: String,
    lift_height_m: Option<f64>,
    max_z_m: f64,
    max_abs_vx_mps: f64,
    max_abs_vz_mps: f64,
    f_s4_m: f64,
    f_s6_rad: f64,
    feasible: bool,
    violated: Vec<String>,
}

fn summarise(
    p: &Profile,
    name: &str,
    lift: Option<f64>,
    s: &Samples,
    cps: Option<&ftfof_core::ControlPoints>,
) -> Result<BaselineSummary> {
    let mut cv = ConstraintValues::default();
    p.constraints
        .evaluate_samples_into(s, cps, &mut cv)
        .into_diagnostic()?;
    let violated = p.constraints.violated(&cv);
    Ok(BaselineSummary {
        name: name.into(),
        lift_height_m: lift,
        max_z_m: s.max_z(),
        max_abs_vx_mps: s.velocity.iter().map(|v| v.x.abs()).fold(0.0, f64::max),
        max_abs_vz_mps: s.velocity.iter().map(|v| v.z.abs()).fold(0.0, f64::max),
        f_s4_m: mean_lift_height(s).into_diagnostic()?,
        f_s6_rad: bending(&s.position).into_diagnostic()?,
        feasible: cv.is_feasible(),
        violated,
    })
}

fn run_baselines(
    p: &Profile,
    lift: f64,
    seed: u64,
    out: Option<&Path>,
) -> Result<Vec<BaselineSummary>> {
    if !(lift.is_finite() && lift >= 0.0) {
        return Err(miette!("--lift must be a finite height >= 0 m, got {lift}"));
    }
    let mut rows = Vec::new();
    for kind in BaselineKind::ALL {
        let b =
            Baseline::new(kind, p.start, p.landing, lift, p.durations.total()).into_diagnostic()?;
        let s = b.sample(p.samples).into_diagnostic()?;
        if let Some(dir) = out {
            write_samples(&dir.join(format!("{}.csv", kind.name())), &s)?;
        }
        rows.push(summarise(p, kind.name(), Some(lift), &s, None)?);
    }
    match random_feasible_bezier(p, seed) {
        Ok(t) => {
            let tr = p.trajectory(&t.decision).into_diagnostic()?;
            let s = tr.sample(p.samples).into_diagnostic()?;
            if let Some(dir) = out {
                write_samples(&dir.join("random-bezier.csv"), &s)?;
            }
            rows.push(summarise(
                p,
                "random-bezier",
                None,
                &s,
                Some(tr.control_points()),
            )?);
        }
        Err(e) => println!("random-bezier: none found ({e})"),
    }
    if let Some(dir) = out {
        write_json(&dir.join("baselines.json"), &rows)?;
    }
    Ok(rows)
}

fn print_baselines(p: &Profile, rows: &[BaselineSummary]) {
    println!(
        "baselines on {} (T = {} s, {} samples):",
        p.name,
        p.durations.total(),
        p.samples
    );
    println!(
        "  {:20} {:>9} {:>9} {:>9} {:>9}  profile constraints",
        "trajectory", "max z mm", "|vx| m/s", "|vz| m/s", "f_s6 all"
    );
    for r in rows {
        let status = if r.feasible {
            "met".to_string()
        } else {
            format!("violated: {}", r.violated.join(", "))
        };
        println!(
            "  {:20} {:>9} {:>9.3} {:>9.3} {:>9.4}  {status}",
            r.name,
            mm(r.max_z_m),
            r.max_abs_vx_mps,
            r.max_abs_vz_mps,
            r.f_s6_rad
        );
    }
}

/// `ftfof baselines`.
pub fn baselines(a: BaselinesArgs) -> Result<()> {
    let p = load_profile(&a.profile)?;
    let lift = a.lift.unwrap_or(p.limits.position_m[1]);
    let rows = run_baselines(&p, lift, a.seed, a.out.as_deref())?;
    print_baselines(&p, &rows);
    if let Some(dir) = a.out {
        println!("wrote {}", dir.display());
    }
    Ok(())
}
