//! The subcommands.

use crate::diagnostics::ProfileDiagnostic;
use crate::output::{num, write_csv, write_json};
use clap::Args;
use ftfof_core::limits::{MAX_TEXT_BYTES, read_capped_to_string};
use ftfof_core::objectives::{adhesion_path_length, bending, mean_lift_height};
use ftfof_core::{
    Baseline, BaselineKind, BezierTrajectory, DECISION_VARIABLE_NAMES, DecisionVector, FootCurve,
    N_DECISION, Samples,
};
use ftfof_profile::{
    BUILTIN_PROFILES, ClimbableSet, ConstraintValues, Profile, ProfileOrigin, VariableKind,
    builtin_text, random_feasible_bezier, sample_climbable,
};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The paper's published optima (mm), for the built-in profiles.
pub(crate) fn paper_optimum(profile: &Profile) -> Option<[f64; N_DECISION]> {
    match &profile.origin {
        ProfileOrigin::Builtin(n) if n == "mst-m3f" => Some([
            2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
        ]),
        ProfileOrigin::Builtin(n) if n == "mst-q" => Some([
            0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
        ]),
        _ => None,
    }
}

/// Loads a profile given as a built-in name or a file path.
pub fn load_profile(arg: &str) -> Result<Profile> {
    let path = Path::new(arg);
    if path.exists() || arg.ends_with(".toml") || arg.contains(std::path::MAIN_SEPARATOR) {
        let text = read_capped_to_string(path, MAX_TEXT_BYTES, "a profile TOML file")
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot read profile file {}", path.display()))?;
        return Profile::from_toml(&text, ProfileOrigin::File(path.display().to_string()))
            .map_err(|e| ProfileDiagnostic::new(e, &path.display().to_string(), &text).into());
    }
    match builtin_text(arg) {
        Some(text) => Profile::from_toml(
            text,
            ProfileOrigin::Builtin(arg.to_ascii_lowercase().replace('_', "-")),
        )
        .map_err(|e| ProfileDiagnostic::new(e, &format!("built-in {arg}"), text).into()),
        None => {
            let names: Vec<&str> = BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect();
            Err(miette!(
                help = "pass a built-in name or the path of a .toml profile (see `ftfof profile show mst-m3f`)",
                "no built-in profile `{arg}` and no such file; built-in profiles: {}",
                names.join(", ")
            ))
        }
    }
}

fn mm(v: f64) -> String {
    format!("{:.3}", v * 1e3)
}

/// `ftfof profile list`.
pub fn profile_list() -> Result<()> {
    for (name, text) in BUILTIN_PROFILES {
        let p = Profile::from_toml(text, ProfileOrigin::Builtin(name.into()))
            .map_err(|e| miette!("{e}"))?;
        crate::say!("{name:10} {}", p.description);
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

pub(crate) fn print_profile(p: &Profile) {
    let origin = match &p.origin {
        ProfileOrigin::Builtin(n) => format!("built-in {n}"),
        ProfileOrigin::File(f) => f.clone(),
    };
    crate::say!("profile {} ({origin})", p.name);
    crate::say!(
        "  start P0 = ({}, {}, {}) mm, landing P15 = ({}, {}, {}) mm",
        mm(p.start.x),
        mm(p.start.y),
        mm(p.start.z),
        mm(p.landing.x),
        mm(p.landing.y),
        mm(p.landing.z)
    );
    let [d1, d2, d3] = p.durations.as_array();
    crate::say!(
        "  duration T = {} s (detachment {d1:.4} s, swing {d2:.4} s, adhesion {d3:.4} s), {} samples",
        p.durations.total(),
        p.samples
    );
    let source = match p.limits.source {
        ftfof_profile::schema::LimitsSource::Given => "given in the profile",
        ftfof_profile::schema::LimitsSource::Leg => "from the leg model",
    };
    crate::say!(
        "  P_pl = ({}, {}) mm, V_pl = ({}, {}) m/s ({source})",
        mm(p.limits.position_m[0]),
        mm(p.limits.position_m[1]),
        p.limits.velocity_mps[0],
        p.limits.velocity_mps[1]
    );
    let f = &p.foot;
    crate::say!(
        "  foot: l_f = {} mm, f_c = {} mm, h_s = {} mm, m_d = (l_d {} mm, h_d {} mm)",
        mm(f.pad_length_m),
        mm(f.min_bend_radius_m),
        mm(f.droop_height_m),
        mm(f.detachment_length_m),
        mm(f.detachment_height_m)
    );
    if let Some(leg) = &p.leg {
        use ftfof_kin::LegModel;
        crate::say!(
            "  leg ({}): {}",
            leg.label,
            leg.chain.joint_names().join(", ")
        );
        for j in leg.chain.joints() {
            crate::say!(
                "    {:12} q in [{:+.3}, {:+.3}] rad, |q_dot| <= {:.3} rad/s",
                j.name,
                j.lower,
                j.upper,
                j.max_rate
            );
        }
    }
    crate::say!(
        "  decision variables in decode order ({} free):",
        p.free_variables().len()
    );
    for v in p.policy.decode_order() {
        let how = match &v.kind {
            VariableKind::Interval { lower, upper } => {
                format!("[{}, {}]", lower.source(), upper.source())
            }
            VariableKind::Fixed(e) => format!("= {}", e.source()),
        };
        crate::say!("    {:5} {how:60} {}", v.name(), v.rule);
    }
    let c = &p.constraints;
    let mut names = c.inequality_names();
    names.extend(
        c.equality_names()
            .into_iter()
            .map(|n| format!("{n} (f_s6 = 0)")),
    );
    crate::say!("  curve constraints: {}", names.join(", "));
    crate::say!(
        "  objectives (priority order): {}",
        p.objectives
            .iter()
            .map(|o| o.code())
            .collect::<Vec<_>>()
            .join(", ")
    );
    crate::say!(
        "  optimal pre-pressure a = {} N, f_s7 threshold m = {}",
        p.optimal_prepressure_n,
        p.jitter_threshold_sigma
    );
    crate::say!(
        "  RHS alpha = {}, beta = {}; NSGA-II population {} x {} generations, seed {}",
        p.rhs_alpha,
        p.rhs_beta,
        p.optimizer.population,
        p.optimizer.generations,
        p.optimizer.seed
    );
}

/// `ftfof profile check P`.
pub fn profile_check(arg: &str) -> Result<()> {
    let p = load_profile(arg)?;
    print_profile(&p);
    if let Some(opt) = paper_optimum(&p) {
        report_reference(&p, &opt)?;
    }
    crate::say!("ok: the profile is valid and its constraint set is feasible");
    Ok(())
}

pub(crate) fn report_reference(p: &Profile, opt_mm: &[f64; N_DECISION]) -> Result<()> {
    let dv = DecisionVector::from_mm(*opt_mm);
    let rules = p.policy.encode(&dv, 1e-12);
    let tr = p.trajectory(&dv).map_err(|e| miette!("{e}"))?;
    let (_, cv) = p.check(&tr).map_err(|e| miette!("{e}"))?;
    let s = tr.sample(20_001).map_err(|e| miette!("{e}"))?;
    crate::say!(
        "  paper's published optimum: rules {}, curve constraints {}, max z = {} mm, max x = {} mm (20001 samples)",
        if rules.is_ok() { "met" } else { "BROKEN" },
        if cv.is_feasible() { "met" } else { "BROKEN" },
        mm(s.max_z()),
        mm(s.max_x())
    );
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

#[derive(Serialize)]
struct SampleReport<'a> {
    profile: &'a str,
    profile_origin: &'a ProfileOrigin,
    seed: u64,
    requested: usize,
    kept: usize,
    draws: usize,
    rejected: usize,
    rejection_rate: f64,
    rejections_by_rule: Vec<RuleCount<'a>>,
    note: &'static str,
}

#[derive(Serialize)]
struct RuleCount<'a> {
    rule: &'a str,
    draws_violating: usize,
}

fn set_rows(p: &Profile, set: &ClimbableSet) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header: Vec<String> = vec!["id".into(), "draw".into(), "profile".into(), "seed".into()];
    header.extend(DECISION_VARIABLE_NAMES.iter().map(|n| format!("{n}_m")));
    header.extend(DECISION_VARIABLE_NAMES.iter().map(|n| format!("u_{n}")));
    for i in 0..16 {
        for a in ["x", "y", "z"] {
            header.push(format!("P{i}{a}_m"));
        }
    }
    header.extend(["d1_s", "d2_s", "d3_s"].map(String::from));
    let [d1, d2, d3] = p.durations.as_array();
    let rows = set
        .trajectories
        .iter()
        .map(|t| {
            let mut r = vec![
                t.id.to_string(),
                t.draw.to_string(),
                set.profile.clone(),
                set.seed.to_string(),
            ];
            r.extend(t.decision.0.iter().map(|v| num(*v)));
            r.extend(t.unit.iter().map(|v| num(*v)));
            for c in &t.control_points.0 {
                r.extend([num(c.x), num(c.y), num(c.z)]);
            }
            r.extend([num(d1), num(d2), num(d3)]);
            r
        })
        .collect();
    (header, rows)
}

fn write_climbable(p: &Profile, set: &ClimbableSet, requested: usize, dir: &Path) -> Result<()> {
    let (header, rows) = set_rows(p, set);
    write_csv(&dir.join("trajectories.csv"), &header, &rows)?;
    let report = SampleReport {
        profile: &p.name,
        profile_origin: &p.origin,
        seed: set.seed,
        requested,
        kept: set.trajectories.len(),
        draws: set.draws,
        rejected: set.rejected,
        rejection_rate: set.rejection_rate(),
        rejections_by_rule: set
            .rejections_by_rule
            .iter()
            .map(|(r, c)| RuleCount {
                rule: r,
                draws_violating: *c,
            })
            .collect(),
        note: "a rejected draw can violate several rules, so the per-rule counts may add up to more than `rejected`",
    };
    write_json(&dir.join("sample_report.json"), &report)
}

fn print_set_summary(set: &ClimbableSet) {
    crate::say!(
        "kept {} climbable trajectories from {} draws ({} rejected, {:.1} %)",
        set.trajectories.len(),
        set.draws,
        set.rejected,
        100.0 * set.rejection_rate()
    );
    for (rule, count) in &set.rejections_by_rule {
        crate::say!("  {rule:32} violated by {count} draws");
    }
}

fn draw_set(p: &Profile, n: usize, seed: u64, max_draws: Option<usize>) -> Result<ClimbableSet> {
    if n == 0 {
        return Err(miette!("--n must be at least 1"));
    }
    let budget = max_draws.unwrap_or(n.saturating_mul(1000));
    sample_climbable(p, n, seed, budget).map_err(|e| {
        miette!(
            help = "raise --max-draws, or relax the profile's constraints",
            "{e}"
        )
    })
}

/// `ftfof sample`.
pub fn sample(a: SampleArgs) -> Result<()> {
    let p = load_profile(&a.profile)?;
    let set = draw_set(&p, a.n, a.seed, a.max_draws)?;
    let dir = a
        .out
        .unwrap_or_else(|| crate::default_out("sample", &p.name, a.seed));
    write_climbable(&p, &set, a.n, &dir)?;
    print_set_summary(&set);
    crate::say!("wrote {}", dir.join("trajectories.csv").display());
    Ok(())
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
        crate::say!("  {name:32} {shown:>14}  {status}");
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
            .map_err(|e| miette!("{e}"))?,
        _ => return Err(miette!("give --decision (optionally with --mm) or --unit")),
    };
    let tr: BezierTrajectory = p.trajectory(&dv).map_err(|e| miette!("{e}"))?;
    crate::say!("profile {}", p.name);
    match p.policy.encode(&dv, 1e-9) {
        Ok(u) => crate::say!(
            "bound, order and shape rules: met (unit-cube coordinates {})",
            u.iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Err(e) => crate::say!("bound, order and shape rules: BROKEN: {e}"),
    }
    crate::say!("control points (mm):");
    for (i, c) in tr.control_points().0.iter().enumerate() {
        crate::say!("  P{i:<2} ({:>9}, {:>9}, {:>9})", mm(c.x), mm(c.y), mm(c.z));
    }
    let (s, cv) = p.check(&tr).map_err(|e| miette!("{e}"))?;
    let fine = tr.sample(20_001).map_err(|e| miette!("{e}"))?;
    crate::say!(
        "curve: max x = {} mm, max z = {} mm, min z = {} mm (on 20001 samples)",
        mm(fine.max_x()),
        mm(fine.max_z()),
        mm(fine.min_z())
    );
    crate::say!("curve constraints on {} samples:", p.samples);
    print_constraints(&p, &cv);
    crate::say!(
        "trajectory objectives: f_s4 = {:.6} m, f_s5 = {:.6} m, f_s6 = {:.6} rad (whole curve)",
        mean_lift_height(&s).map_err(|e| miette!("{e}"))?,
        adhesion_path_length(&tr),
        bending(&s.position).map_err(|e| miette!("{e}"))?
    );
    crate::say!(
        "{}",
        if cv.is_feasible() {
            "feasible"
        } else {
            "NOT feasible"
        }
    );
    if let Some(out) = a.out {
        let n = a.samples.unwrap_or(p.samples);
        let s = tr.sample(n).map_err(|e| miette!("{e}"))?;
        write_samples(&out, &s)?;
        crate::say!("wrote {}", out.display());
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
        .map_err(|e| miette!("{e}"))?;
    let violated = p.constraints.violated(&cv);
    Ok(BaselineSummary {
        name: name.into(),
        lift_height_m: lift,
        max_z_m: s.max_z(),
        max_abs_vx_mps: s.velocity.iter().map(|v| v.x.abs()).fold(0.0, f64::max),
        max_abs_vz_mps: s.velocity.iter().map(|v| v.z.abs()).fold(0.0, f64::max),
        f_s4_m: mean_lift_height(s).map_err(|e| miette!("{e}"))?,
        f_s6_rad: bending(&s.position).map_err(|e| miette!("{e}"))?,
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
        let b = Baseline::new(kind, p.start, p.landing, lift, p.durations.total())
            .map_err(|e| miette!("{e}"))?;
        let s = b.sample(p.samples).map_err(|e| miette!("{e}"))?;
        if let Some(dir) = out {
            write_samples(&dir.join(format!("{}.csv", kind.name())), &s)?;
        }
        rows.push(summarise(p, kind.name(), Some(lift), &s, None)?);
    }
    match random_feasible_bezier(p, seed) {
        Ok(t) => {
            let tr = p.trajectory(&t.decision).map_err(|e| miette!("{e}"))?;
            let s = tr.sample(p.samples).map_err(|e| miette!("{e}"))?;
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
        Err(e) => crate::say!("random-bezier: none found ({e})"),
    }
    if let Some(dir) = out {
        write_json(&dir.join("baselines.json"), &rows)?;
    }
    Ok(rows)
}

fn print_baselines(p: &Profile, rows: &[BaselineSummary]) {
    crate::say!(
        "baselines on {} (T = {} s, {} samples):",
        p.name,
        p.durations.total(),
        p.samples
    );
    crate::say!(
        "  {:20} {:>9} {:>9} {:>9} {:>9}  profile constraints",
        "trajectory",
        "max z mm",
        "|vx| m/s",
        "|vz| m/s",
        "f_s6 all"
    );
    for r in rows {
        let status = if r.feasible {
            "met".to_string()
        } else {
            format!("violated: {}", r.violated.join(", "))
        };
        crate::say!(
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
        crate::say!("wrote {}", dir.display());
    }
    Ok(())
}
