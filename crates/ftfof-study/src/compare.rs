//! The compare stage (`ftfof compare`): the selected optimum against the baselines on the acquisition platform —
//! the paper's Table 2 (max detachment force, max pre-pressure, max body jitter, and the
//! reductions against the polynomial baseline).

use crate::events::Ctx;
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::say;
use ftfof_core::{Baseline, BaselineKind, BezierTrajectory, DecisionVector, FootCurve, Samples};
use ftfof_platform::{
    BuildOptions, FlagPolicy, ImportOptions, PlatformParams, RobotInfo, TrajectoryType, TrialSpec,
    build_dataset, import_dataset,
};
use ftfof_profile::trajectory_file::TrajectoryFile;
use ftfof_profile::{ConstraintValues, Profile, random_feasible_bezier};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use std::path::{Path, PathBuf};

/// The settings of a comparison (`ftfof compare`, the study's compare stage).
#[derive(Debug, Clone, PartialEq)]
pub struct CompareSettings {
    /// The optimum as a trajectory file (`optimize/selected.trajectory.json`).
    pub trajectory: PathBuf,
    /// Adhesion plate of the virtual platform: glass, painted, rough or custom.
    pub surface: String,
    /// Lift height of the fixed reference baselines, m (default: the profile's `[compare]
    /// reference_lift_m` — 64 mm for MST-M3F, 22.9 mm for MST-Q, the apex of the paper's
    /// optimum — else the optimum's apex). A like-for-like set at the optimum's apex is always
    /// measured as well.
    pub lift: Option<f64>,
    /// Seed of the platform and of the random feasible Bezier baseline.
    pub seed: u64,
    /// Output folder (recordings, table.json, table.csv, table.md).
    pub out: PathBuf,
    /// Overwrite an output folder that already holds recordings.
    pub force: bool,
    /// A fitted `[platform]` table (`ftfof calibrate`'s `platform.toml`) instead of the
    /// profile's own.
    pub platform_file: Option<PathBuf>,
}

// The comparison's record (`compare/table.json`) is the report's to read; the study writes it
// with the same types.
pub use ftfof_report::records::{
    AT_APEX_SUFFIX, CompareRow, CompareTable, PAPER_OPTIMUM_ROW, PaperRow, PickWarning,
    SET_LIKE_FOR_LIKE, SET_PAPER, SET_PICK, SET_RANDOM, SET_REFERENCE,
};

const PAPER_M3F: [(&str, f64, f64, f64); 4] = [
    ("polynomial", 7.49, 5.41, 327.27),
    ("cycloid", 7.24, 5.21, 285.22),
    ("random-bezier", 6.11, 5.85, 141.30),
    ("optimal", 5.40, 5.85, 58.41),
];

fn constraints_of(
    p: &Profile,
    s: &Samples,
    cps: Option<&ftfof_core::ControlPoints>,
) -> Result<(bool, Vec<String>)> {
    let mut cv = ConstraintValues::default();
    p.constraints
        .evaluate_samples_into(s, cps, &mut cv)
        .into_diagnostic()?;
    let violated = p.constraints.violated(&cv);
    Ok((violated.is_empty(), violated))
}

/// Reads a trajectory file and checks it against the profile.
pub fn read_trajectory(path: &Path) -> Result<BezierTrajectory> {
    let file = TrajectoryFile::read(path).map_err(|e| miette!("{e}"))?;
    file.to_trajectory()
        .map_err(|e| miette!("{}: {e}", path.display()))
}

/// The analytic baselines of the comparison, in row order.
const BASELINE_KINDS: [BaselineKind; 4] = [
    BaselineKind::Polynomial,
    BaselineKind::Cycloid,
    BaselineKind::LowImpactCycloid,
    BaselineKind::MitCheetah,
];

/// One trajectory to run: its recording, its constraint check and how the table labels it.
struct Planned {
    name: String,
    set: &'static str,
    check: (bool, Vec<String>),
    lift_height_m: Option<f64>,
    duration_s: f64,
}

/// The reference lift of the comparison and where it comes from.
fn reference_lift(p: &Profile, lift_flag: Option<f64>, pick_apex_m: f64) -> (f64, String) {
    match (lift_flag, p.compare.reference_lift_m) {
        (Some(l), _) => (l, "--lift (a study's [compare] lift_m)".to_string()),
        (None, Some(l)) => (l, "the profile's [compare] reference_lift_m".to_string()),
        // Without a documented lift there is no fixed yardstick; say so rather than invent one.
        (None, None) => (
            pick_apex_m,
            "the pick's apex (the profile sets no [compare] reference_lift_m)".to_string(),
        ),
    }
}

/// The paper's published optimum of a built-in robot, by profile name.
fn paper_optimum_of(p: &Profile) -> Option<[f64; 12]> {
    match p.name.as_str() {
        "MST-M3F" => Some(ftfof_platform::reference::PAPER_OPTIMUM_M3F_MM),
        "MST-Q" => Some(ftfof_platform::reference::PAPER_OPTIMUM_Q_MM),
        _ => None,
    }
}

/// The platform flags that make a trial's force measurement invalid, with what each means for
/// the pick and what to change; `apex_mm` is the pick's apex.
fn pick_warning(flags: &[String], apex_mm: f64, switch_height_mm: f64) -> Option<PickWarning> {
    let mut causes = Vec::new();
    let mut what = Vec::new();
    for f in flags {
        let text = match f.as_str() {
            "no_complete_detachment" => format!(
                "the pad did not detach completely (no_complete_detachment): the peel front never reached the pad's end, so the foot never left the plate — the pick's motion (apex {apex_mm:.1} mm) is too low or too gentle for this foot and surface"
            ),
            "photo_switch_not_fired" => format!(
                "the photo switch never fired (photo_switch_not_fired): the pad never rose {switch_height_mm:.1} mm above the plate, so there is no detachment window and no pre-pressure measurement"
            ),
            "foot_low_when_plate_arrived" => "the foot was already low when the plate arrived (foot_low_when_plate_arrived): the pick lands before the platform's plate is back in place, so its pre-pressure is mis-measured".to_string(),
            _ => continue,
        };
        if !causes.contains(f) {
            causes.push(f.clone());
            what.push(text);
        }
    }
    if causes.is_empty() {
        return None;
    }
    Some(PickWarning {
        message: format!(
            "The pick gave no valid measurement on the platform: {}. Do not use it on the robot as it is. \
The force models learn only from trials that gave a valid measurement, so they cannot see this failure: \
keep the failure guard and the detachability classifier on ([uncertainty] failure_guard, min_detach_probability: \
on by default when the data hold failures; a higher min_detach_probability keeps more margin), \
keep the optimiser near the data ([uncertainty] max_data_distance_m), measure the front's neighbourhood \
(`ftfof refine --run RUN`), or check the platform's foot and surface ([platform], `ftfof calibrate`) against the robot.",
            what.join("; ")
        ),
        causes,
    })
}

/// Each row's change in % of `figure` against the row named `base` (`None` where either is
/// missing or the base is not positive, and for every row when there is no such row).
fn changes_against(
    rows: &[CompareRow],
    base: &str,
    figure: impl Fn(&CompareRow) -> Option<f64>,
) -> Vec<Option<f64>> {
    let b = rows.iter().find(|r| r.trajectory == base).and_then(&figure);
    rows.iter()
        .map(|r| match (b, figure(r)) {
            (Some(b), Some(v)) if b > 0.0 => Some(100.0 * (v - b) / b),
            _ => None,
        })
        .collect()
}

/// Runs the comparison and returns the table (also written to `out`).
pub fn run_compare(
    ctx: &Ctx<'_>,
    p: &Profile,
    optimum: &BezierTrajectory,
    a: &CompareSettings,
) -> Result<CompareTable> {
    let params = PlatformParams::from_profile(p, &a.surface).into_diagnostic()?;
    let duration = optimum.duration();
    let fine = optimum.sample(20_001).into_diagnostic()?;
    let pick_apex = fine.max_z() - p.start.z;
    let (lift, lift_source) = reference_lift(p, a.lift, pick_apex);
    if !(lift.is_finite() && lift >= 0.0) {
        return Err(miette!("--lift must be a finite height >= 0 m, got {lift}"));
    }
    let reference_duration = p.durations.total();
    let mut specs = vec![TrialSpec::bezier(
        "optimal",
        optimum.clone(),
        None,
        TrajectoryType::FtfofBezier5x3,
    )];
    let mut planned = vec![Planned {
        name: "optimal".to_string(),
        set: SET_PICK,
        check: constraints_of(
            p,
            &optimum.sample(p.samples).into_diagnostic()?,
            Some(optimum.control_points()),
        )?,
        lift_height_m: None,
        duration_s: duration,
    }];
    let baselines = |suffix: &str,
                     set: &'static str,
                     lift: f64,
                     duration: f64,
                     specs: &mut Vec<TrialSpec>,
                     planned: &mut Vec<Planned>|
     -> Result<()> {
        for kind in BASELINE_KINDS {
            let b = Baseline::new(kind, p.start, p.landing, lift, duration).into_diagnostic()?;
            let s = b.sample(p.samples).into_diagnostic()?;
            let name = format!("{}{suffix}", kind.name());
            planned.push(Planned {
                name: name.clone(),
                set,
                check: constraints_of(p, &s, None)?,
                lift_height_m: Some(lift),
                duration_s: duration,
            });
            specs.push(TrialSpec::baseline(&name, b));
        }
        Ok(())
    };
    // The fixed reference set keeps the old row names, so old readers of the table see the
    // yardstick the percentages are against.
    baselines(
        "",
        SET_REFERENCE,
        lift,
        reference_duration,
        &mut specs,
        &mut planned,
    )?;
    // The random feasible Bezier baseline: the profile's own timing scaled to the optimum's duration.
    let mut q = p.clone();
    let k = duration / p.durations.total();
    q.durations = ftfof_core::SegmentDurations {
        detachment_s: p.durations.detachment_s * k,
        swing_s: p.durations.swing_s * k,
        adhesion_s: p.durations.adhesion_s * k,
    };
    match random_feasible_bezier(&q, a.seed) {
        Ok(t) => {
            let tr = q.trajectory(&t.decision).into_diagnostic()?;
            planned.push(Planned {
                name: "random-bezier".to_string(),
                set: SET_RANDOM,
                check: constraints_of(
                    &q,
                    &tr.sample(q.samples).into_diagnostic()?,
                    Some(tr.control_points()),
                )?,
                lift_height_m: None,
                duration_s: duration,
            });
            specs.push(TrialSpec::bezier(
                "random-bezier",
                tr,
                Some(t.decision),
                TrajectoryType::RandomBezier,
            ));
        }
        Err(e) => say!(ctx, "random-bezier: no feasible draw ({e})"),
    }
    // Like for like: the same baselines at the pick's own apex and duration (what the table
    // held before the fixed reference set).
    baselines(
        AT_APEX_SUFFIX,
        SET_LIKE_FOR_LIKE,
        pick_apex,
        duration,
        &mut specs,
        &mut planned,
    )?;
    // The paper's optimum P_f of a built-in robot, to read the platform against Table 2.
    if let Some(mm) = paper_optimum_of(p) {
        let tr = ftfof_platform::reference::paper_optimum(p, mm).into_diagnostic()?;
        planned.push(Planned {
            name: PAPER_OPTIMUM_ROW.to_string(),
            set: SET_PAPER,
            check: constraints_of(
                p,
                &tr.sample(p.samples).into_diagnostic()?,
                Some(tr.control_points()),
            )?,
            lift_height_m: None,
            duration_s: tr.duration(),
        });
        specs.push(TrialSpec::bezier(
            PAPER_OPTIMUM_ROW,
            tr,
            Some(DecisionVector::from_mm(mm)),
            TrajectoryType::FtfofBezier5x3,
        ));
    }

    let rec_dir = a.out.join("recordings");
    if rec_dir.exists() {
        if !a.force {
            return Err(miette!(
                help = "pass --force to redo it",
                "{} already holds a comparison",
                rec_dir.display()
            ));
        }
        std::fs::remove_dir_all(&rec_dir)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot clear {}", rec_dir.display()))?;
    }
    let pb = ctx.progress("compare", specs.len() as u64);
    build_dataset(
        &rec_dir,
        &specs,
        &params,
        &RobotInfo::from_profile(p),
        BuildOptions {
            master_seed: a.seed,
            threads: 2,
        },
        &|done, _| pb.set_position(done as u64),
    )
    .into_diagnostic()?;
    pb.finish();
    // A run whose pad never detached is a result of the comparison, not a broken recording:
    // import the others and report it as such.
    let opts = ImportOptions::for_profile(p, true, FlagPolicy::KeepAll);
    // Every run failing to detach (MST-Q's placeholder foot on a short lift) is a table of
    // non-detached rows, not an error.
    let (trials, skipped) = match import_dataset(&rec_dir, &opts) {
        Ok(r) => (r.dataset.trials, r.skipped),
        Err(ftfof_platform::ImportError::Empty { skipped, .. }) => (Vec::new(), skipped),
        Err(e) => return Err(miette!("{e}")),
    };

    let mut rows = Vec::new();
    for Planned {
        name,
        set,
        check: (ok, violated),
        lift_height_m: lift,
        duration_s,
    } in planned
    {
        let row = match trials.iter().find(|t| t.id == name) {
            Some(t) => CompareRow {
                trajectory: name,
                detached: true,
                max_detachment_force_n: Some(t.features.max_fd_n),
                max_prepressure_n: Some(t.features.max_fp_n),
                max_body_jitter_mps2: t.features.max_abs_accel_mps2,
                max_detachment_jitter_mps2: t.features.max_abs_accel_detachment_mps2,
                max_landing_jitter_mps2: t.features.max_abs_accel_landing_mps2,
                fd_change_vs_polynomial_pct: None,
                jitter_change_vs_polynomial_pct: None,
                detachment_jitter_change_vs_polynomial_pct: None,
                meets_profile_constraints: ok,
                violated,
                flags: t.flags.names().iter().map(|s| s.to_string()).collect(),
                min_film_bend_radius_m: t.features.min_film_bend_radius_m,
                lift_height_m: lift,
                set: Some(set.to_string()),
                duration_s: Some(duration_s),
                fd_change_vs_polynomial_at_apex_pct: None,
                jitter_change_vs_polynomial_at_apex_pct: None,
                detachment_jitter_change_vs_polynomial_at_apex_pct: None,
            },
            None => {
                let skipped = skipped
                    .iter()
                    .find(|s| s.dir.file_name().is_some_and(|n| n == name.as_str()));
                let Some(skipped) = skipped else {
                    return Err(miette!(
                        "the comparison run of {name} is missing from {}",
                        rec_dir.display()
                    ));
                };
                // The simulator's own flags say why first (no_complete_detachment, …); a real
                // rig's recording has none, and the import problems below say it then.
                let mut flags: Vec<String> =
                    ftfof_platform::import::read_meta(&skipped.dir.join("meta.json"))
                        .ok()
                        .and_then(|m| m.simulator)
                        .map(|s| s.flags.names().iter().map(|f| f.to_string()).collect())
                        .unwrap_or_default();
                // Paths relative to the comparison folder, so that the same study in two
                // folders writes the same table.
                flags.extend(skipped.problems.iter().map(|p| {
                    let file = p.file.strip_prefix(&a.out).unwrap_or(&p.file);
                    match p.line {
                        Some(l) => format!("{}:{l}: {}", file.display(), p.message),
                        None => format!("{}: {}", file.display(), p.message),
                    }
                }));
                if !flags
                    .iter()
                    .any(|f| f == "no_complete_detachment" || f == "photo_switch_not_fired")
                {
                    // A recording without simulator flags (a rig's) that never detached.
                    flags.insert(0, "photo_switch_not_fired".to_string());
                }
                CompareRow {
                    trajectory: name,
                    detached: false,
                    max_detachment_force_n: None,
                    max_prepressure_n: None,
                    max_body_jitter_mps2: None,
                    max_detachment_jitter_mps2: None,
                    max_landing_jitter_mps2: None,
                    fd_change_vs_polynomial_pct: None,
                    jitter_change_vs_polynomial_pct: None,
                    detachment_jitter_change_vs_polynomial_pct: None,
                    meets_profile_constraints: ok,
                    violated,
                    flags,
                    min_film_bend_radius_m: None,
                    lift_height_m: lift,
                    set: Some(set.to_string()),
                    duration_s: Some(duration_s),
                    fd_change_vs_polynomial_at_apex_pct: None,
                    jitter_change_vs_polynomial_at_apex_pct: None,
                    detachment_jitter_change_vs_polynomial_at_apex_pct: None,
                }
            }
        };
        rows.push(row);
    }
    // The changes in % against the fixed reference polynomial (the headline figures) and
    // against the like-for-like one, at the pick's apex and duration.
    let at_apex = format!("polynomial{AT_APEX_SUFFIX}");
    let fd_changes = changes_against(&rows, "polynomial", |r| r.max_detachment_force_n);
    let fd_changes_at_apex = changes_against(&rows, &at_apex, |r| r.max_detachment_force_n);
    let jitter_changes = changes_against(&rows, "polynomial", |r| r.max_body_jitter_mps2);
    let jitter_changes_at_apex = changes_against(&rows, &at_apex, |r| r.max_body_jitter_mps2);
    let det_changes = changes_against(&rows, "polynomial", |r| r.max_detachment_jitter_mps2);
    let det_changes_at_apex = changes_against(&rows, &at_apex, |r| r.max_detachment_jitter_mps2);
    for (i, r) in rows.iter_mut().enumerate() {
        r.fd_change_vs_polynomial_pct = fd_changes[i];
        r.jitter_change_vs_polynomial_pct = jitter_changes[i];
        r.detachment_jitter_change_vs_polynomial_pct = det_changes[i];
        r.fd_change_vs_polynomial_at_apex_pct = fd_changes_at_apex[i];
        r.jitter_change_vs_polynomial_at_apex_pct = jitter_changes_at_apex[i];
        r.detachment_jitter_change_vs_polynomial_at_apex_pct = det_changes_at_apex[i];
    }
    let pick_warning = rows
        .first()
        .and_then(|r| pick_warning(&r.flags, pick_apex * 1e3, params.switch_height_m * 1e3));
    let paper = (p.name == "MST-M3F").then(|| {
        PAPER_M3F
            .iter()
            .map(|&(t, fd, fp, j)| PaperRow {
                trajectory: t.to_string(),
                max_detachment_force_n: fd,
                max_prepressure_n: fp,
                max_body_jitter_mps2: j,
            })
            .collect()
    });
    let has_paper = paper.is_some();
    let has_paper_optimum = rows.iter().any(|r| r.trajectory == PAPER_OPTIMUM_ROW);
    let fmt_mm = |m: f64| format!("{:.1}", m * 1e3);
    let table = CompareTable {
        profile: p.name.clone(),
        surface: params.surface.id.clone(),
        duration_s: Some(duration),
        film_min_bend_radius_m: Some(p.foot.min_bend_radius_m),
        rows,
        reference_lift_m: Some(lift),
        reference_lift_source: Some(lift_source.clone()),
        reference_duration_s: Some(reference_duration),
        pick_apex_m: Some(pick_apex),
        pick_warning,
        paper,
        note: format!(
            "ours: the virtual platform (foot preset `{}` with the {} release, crates/ftfof-platform/README.md), sensed force and IMU-mode acceleration of one run each \
(max jitter over the whole trial includes the landing impact; the detachment column stops 50 ms after the photo switch); {} \
Changes are against the fixed reference polynomial (lift {} mm from {}, the profile's duration {} s), \
in % (negative = lower); the like-for-like baselines (`*-at-apex`) run at the pick's apex ({} mm) and duration, and the \
`*_at_apex_pct` changes are against that polynomial; random-bezier is one feasible draw of the compare seed{}. \
The film's smallest bend radius is the platform's elastica radius at the peel front (crates/ftfof-platform/README.md) \
against the foot's f_c.",
            params.foot.preset,
            params.foot.release.name(),
            if has_paper {
                "the paper's: MST-M3F on real hardware (force on the platform, jitter from the robot's body IMU while climbing)."
                    .to_string()
            } else {
                format!(
                    "the paper reports Table 2 for MST-M3F only, so there are no paper figures for {}.",
                    p.name
                )
            },
            fmt_mm(lift),
            lift_source,
            reference_duration,
            fmt_mm(pick_apex),
            if has_paper_optimum {
                "; paper-optimum is the paper's published optimum P_f of this robot on this platform"
            } else {
                ""
            }
        ),
    };
    write_json(&a.out.join("table.json"), &table)?;
    let header: Vec<String> = [
        "trajectory",
        "detached",
        "max_fd_N",
        "max_fp_N",
        "max_jitter_mps2",
        "max_detachment_jitter_mps2",
        "fd_change_vs_polynomial_pct",
        "jitter_change_vs_polynomial_pct",
        "detachment_jitter_change_vs_polynomial_pct",
        "meets_constraints",
        "violated",
        "flags",
        "min_film_bend_radius_m",
        "f_c_m",
        // Appended (the fixed reference set): readers of the columns above are unaffected.
        "set",
        "lift_height_m",
        "duration_s",
        "fd_change_vs_polynomial_at_apex_pct",
        "jitter_change_vs_polynomial_at_apex_pct",
        "detachment_jitter_change_vs_polynomial_at_apex_pct",
        "max_landing_jitter_mps2",
    ]
    .map(String::from)
    .to_vec();
    let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
    let csv_rows: Vec<Vec<String>> = table
        .rows
        .iter()
        .map(|r| {
            vec![
                r.trajectory.clone(),
                r.detached.to_string(),
                opt(r.max_detachment_force_n),
                opt(r.max_prepressure_n),
                opt(r.max_body_jitter_mps2),
                opt(r.max_detachment_jitter_mps2),
                opt(r.fd_change_vs_polynomial_pct),
                opt(r.jitter_change_vs_polynomial_pct),
                opt(r.detachment_jitter_change_vs_polynomial_pct),
                r.meets_profile_constraints.to_string(),
                r.violated.join(" "),
                r.flags.join(" "),
                opt(r.min_film_bend_radius_m),
                table.film_min_bend_radius_m.map(num).unwrap_or_default(),
                r.set.clone().unwrap_or_default(),
                opt(r.lift_height_m),
                r.duration_s.map(num).unwrap_or_default(),
                opt(r.fd_change_vs_polynomial_at_apex_pct),
                opt(r.jitter_change_vs_polynomial_at_apex_pct),
                opt(r.detachment_jitter_change_vs_polynomial_at_apex_pct),
                opt(r.max_landing_jitter_mps2),
            ]
        })
        .collect();
    write_csv(&a.out.join("table.csv"), &header, &csv_rows)?;
    write_atomic(&a.out.join("table.md"), markdown(&table).as_bytes())?;
    Ok(table)
}

/// The table as Markdown (also what the terminal shows).
pub fn markdown(t: &CompareTable) -> String {
    let f = |v: Option<f64>, d: usize| v.map(|x| format!("{x:.d$}")).unwrap_or_else(|| "-".into());
    // The study always writes these; a table read back from an older version may lack them.
    let value = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let mut s = format!(
        "Comparison on the virtual platform ({}, surface {}, T = {} s)\n\n",
        t.profile,
        t.surface,
        value(t.duration_s)
    );
    if let Some(w) = &t.pick_warning {
        s.push_str(&format!("**WARNING: {}**\n\n", w.message));
    }
    s.push_str(&format!(
        "Changes against the fixed reference polynomial (lift {:.1} mm, T = {} s; {}); the like-for-like baselines (`-at-apex`) run at the pick's apex, {:.1} mm.\n\n",
        value(t.reference_lift_m) * 1e3,
        value(t.reference_duration_s),
        t.reference_lift_source.as_deref().unwrap_or("?"),
        value(t.pick_apex_m) * 1e3
    ));
    let fc_mm = value(t.film_min_bend_radius_m) * 1e3;
    s.push_str(&format!("| trajectory | max F_d (N) | max F_p (N) | max jitter (m/s²) | jitter in detachment (m/s²) | F_d change vs polynomial (%) | jitter change vs polynomial (%) | detachment jitter change vs polynomial (%) | film bend radius (mm) vs f_c = {fc_mm} mm | profile constraints | set | F_d change vs polynomial at the pick's apex (%) | jitter change vs polynomial at the pick's apex (%) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"));
    for r in &t.rows {
        let pct = |v: Option<f64>| {
            // Signed change against the polynomial: −55 % means 55 % lower.
            v.map(|x| {
                if x.abs() < 0.5 {
                    "0 %".to_string()
                } else {
                    format!("{x:+.0} %")
                }
            })
            .unwrap_or_else(|| "-".into())
        };
        let cons = if r.meets_profile_constraints {
            "met".to_string()
        } else {
            format!("violated: {}", r.violated.join(", "))
        };
        let cons = if r.detached {
            cons
        } else {
            format!("did not detach completely; {cons}")
        };
        let film = match r.min_film_bend_radius_m {
            Some(v) if v < value(t.film_min_bend_radius_m) => {
                format!("{:.2} < f_c (over-bent)", v * 1e3)
            }
            Some(v) => format!("{:.2} ≥ f_c", v * 1e3),
            None => "-".into(),
        };
        let set = match r.lift_height_m {
            Some(l) => format!(
                "{} ({:.1} mm, {} s)",
                r.set.as_deref().unwrap_or("?"),
                l * 1e3,
                value(r.duration_s)
            ),
            None => r.set.clone().unwrap_or_default(),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.trajectory,
            f(r.max_detachment_force_n, 2),
            f(r.max_prepressure_n, 2),
            f(r.max_body_jitter_mps2, 1),
            f(r.max_detachment_jitter_mps2, 1),
            pct(r.fd_change_vs_polynomial_pct),
            pct(r.jitter_change_vs_polynomial_pct),
            pct(r.detachment_jitter_change_vs_polynomial_pct),
            film,
            cons,
            set,
            pct(r.fd_change_vs_polynomial_at_apex_pct),
            pct(r.jitter_change_vs_polynomial_at_apex_pct),
        ));
    }
    if let Some(paper) = &t.paper {
        s.push_str("\nThe paper's Table 2 (MST-M3F, real hardware):\n\n| trajectory | max F_d (N) | max F_p (N) | max jitter (m/s²) |\n|---|---|---|---|\n");
        for r in paper {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {:.2} |\n",
                r.trajectory, r.max_detachment_force_n, r.max_prepressure_n, r.max_body_jitter_mps2
            ));
        }
    }
    s.push_str(&format!("\n{}\n", t.note));
    s
}

/// `ftfof compare`: applies the platform file, runs the comparison, says the table and its
/// warnings.
pub fn compare(ctx: &Ctx<'_>, profile: &Profile, a: &CompareSettings) -> Result<()> {
    let mut p = profile.clone();
    if let Some(f) = &a.platform_file {
        crate::platform_file::apply_platform_file(ctx, &mut p, f, &a.surface)?;
    }
    let optimum = read_trajectory(&a.trajectory)?;
    let table = run_compare(ctx, &p, &optimum, a)?;
    ctx.say(markdown(&table).trim_end_matches('\n'));
    let unfit: Vec<&str> = table
        .rows
        .iter()
        .filter(|r| !r.meets_profile_constraints && r.trajectory != "optimal")
        .map(|r| r.trajectory.as_str())
        .collect();
    if !unfit.is_empty() {
        say!(
            ctx,
            "baselines that cannot satisfy {}'s constraints: {}",
            p.name,
            unfit.join(", ")
        );
    }
    if let Some(w) = &table.pick_warning {
        // Whatever the verbosity (`ftfof run` repeats it at its end).
        ctx.events.warning(&format!("WARNING: {}", w.message));
    }
    say!(
        ctx,
        "wrote {}, {} and {}",
        a.out.join("table.md").display(),
        a.out.join("table.csv").display(),
        a.out.join("table.json").display()
    );
    Ok(())
}
