//! Refinement (`ftfof refine`): closed-loop refinement of a finished run (beyond the paper).
//!
//! The paper trains its surrogates once and optimises against them; an optimiser searching a
//! learned model drifts to where the model is wrong. Each round here:
//!
//! 1. takes `K` diverse candidates from the current Pareto front — the RHS pick first, then
//!    greedy farthest points in the front's min–max normalised objective space;
//! 2. runs them on the platform (the virtual one; or writes them out for a real rig and waits
//!    for the recordings to be put in the round's `data/` folder);
//! 3. measures the current surrogates' error at these new points;
//! 4. retrains every model (and every ensemble member) on the grown data set, warm-started from
//!    the current weights and normalisation;
//! 5. re-optimises, starting from the current front;
//! 6. measures the new pick and the new front on the platform.
//!
//! Every pick (one-shot FTFOF = round 0, then one per round) and every front is measured with
//! the **same** platform seed, so the per-round figures differ by the trajectory alone, not by
//! a new noise draw. Hypervolumes use one normalisation for all rounds: the one-shot front's
//! ideal and nadir (surrogate objectives for the surrogate HV, platform-measured ones for the
//! platform HV), reference point 1.1.
//!
//! Outputs, in `RUN/refine/`: `round-R/` (candidates.csv, data/, models/, optimize/,
//! round.json) per round, `rounds.csv` and `refine.json` (one row per round, round 0 =
//! one-shot). A rerun continues after the last finished round.

use crate::events::Ctx;
use crate::manifest::RunManifest;
use crate::optimize::load_models;
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::profile::load_profile;
use crate::say;
use ftfof_core::{BezierTrajectory, DECISION_VARIABLE_NAMES, FootCurve, N_DECISION};
use ftfof_model::surrogate::{SeriesMetrics, series_metrics};
use ftfof_moo::Matrix;
use ftfof_optimize::{ForceModel, ForceSeries, objective_values};
use ftfof_platform::recording::{RobotInfo, TrajectoryType};
use ftfof_platform::{
    BuildOptions, FlagPolicy, ImportOptions, PlatformParams, TrialSpec, build_dataset,
    import_dataset,
};
use ftfof_profile::Profile;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where the candidates of a round are run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RefinePlatform {
    /// The virtual platform (physics-model.md), with the run's surface.
    Virtual,
    /// A real rig: the candidates are written as trajectory files; record them, put the
    /// recordings (import format) in the round's data/ folder and rerun `ftfof refine`.
    External,
}

/// The settings of a refinement (`ftfof refine`).
#[derive(Debug, Clone, PartialEq)]
pub struct RefineSettings {
    /// The run folder of `ftfof run`.
    pub run: PathBuf,
    /// Refinement rounds.
    pub rounds: usize,
    /// Candidates run on the platform per round (the RHS pick included).
    pub batch: usize,
    /// Maximum epochs of each warm-started retraining (default: a quarter of the run's, ≥ 10).
    pub epochs: Option<usize>,
    /// Generations of each re-optimisation (default: the run's).
    pub generations: Option<usize>,
    /// Where the candidates are run.
    pub platform: RefinePlatform,
}

/// A trajectory measured on the platform (with the refinement's fixed measurement seed); the
/// default is a pad that did not detach (nothing measured).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Measured {
    /// Whether the pad detached completely.
    pub detached: bool,
    /// Max F_d, N.
    pub max_detachment_force_n: Option<f64>,
    /// Max F_p, N.
    pub max_prepressure_n: Option<f64>,
    /// Max body jitter during detachment, m/s².
    pub max_detachment_jitter_mps2: Option<f64>,
    /// Max body jitter over the whole trial (landing impact included), m/s².
    pub max_body_jitter_mps2: Option<f64>,
    /// The profile's objectives on the measured series, priority order.
    pub objectives: Option<Vec<f64>>,
    /// Surrogate error at this trajectory: MSE of F_d, N².
    pub fd_mse_n2: Option<f64>,
    /// Surrogate error at this trajectory: |peak F_d predicted − measured|, N.
    pub fd_peak_error_n: Option<f64>,
    /// Surrogate error: MSE of F_p, N².
    pub fp_mse_n2: Option<f64>,
    /// Surrogate error: |peak F_p predicted − measured|, N.
    pub fp_peak_error_n: Option<f64>,
}

/// One round's record (`round.json`; round 0 is the one-shot run).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RoundRecord {
    /// Round number (0 = one-shot FTFOF).
    pub round: usize,
    /// Trials the models of this round were trained on.
    pub training_trials: usize,
    /// Candidates run on the platform in this round (0 for round 0).
    pub candidates: usize,
    /// Of those, how many detached (the others have no force series to learn from).
    pub candidates_detached: usize,
    /// Surrogate error of the previous round's models at the new points: mean F_d MSE, N².
    pub new_points_fd_mse_n2: Option<f64>,
    /// … mean |peak F_d error|, N.
    pub new_points_fd_peak_error_n: Option<f64>,
    /// … mean F_p MSE, N².
    pub new_points_fp_mse_n2: Option<f64>,
    /// … mean |peak F_p error|, N.
    pub new_points_fp_peak_error_n: Option<f64>,
    /// The RHS pick of this round's front, measured; the model errors are this round's models'.
    pub pick: Measured,
    /// The pick's objectives as the surrogates predict them (what the optimiser saw).
    pub pick_predicted_objectives: Vec<f64>,
    /// Front size.
    pub front_size: usize,
    /// Hypervolume of the front under the surrogates (one-shot normalisation).
    pub hv_surrogate: Option<f64>,
    /// Hypervolume of the front measured on the platform (one-shot normalisation).
    pub hv_platform: Option<f64>,
    /// Front rows that did not detach on the platform.
    pub front_not_detached: usize,
    /// The trajectories this round added to the archive of measured ones (see [`Archived`]).
    #[serde(default)]
    pub archived: Vec<Archived>,
    /// The best measured trajectory after this round (see [`best_measured`]).
    #[serde(default)]
    pub best_so_far: Option<Archived>,
}

/// A trajectory of the refinement that has been measured: round 0's pick, each round's
/// candidates and each round's pick, with its measured objectives.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Archived {
    /// Trial id (`round-R-pick`, or the candidate's `refine-rR-KK`).
    pub id: String,
    /// The round that measured it (0 = the one-shot run).
    pub round: usize,
    /// `pick` (an RHS pick of a round's front) or `candidate`.
    pub source: String,
    /// The optimiser's unit-cube coordinates of the free variables.
    pub unit: Vec<f64>,
    /// What the platform (or the rig) measured; `objectives` are the profile's, in priority
    /// order, computed from the recording as from a surrogate's series.
    pub measured: Measured,
}

/// The file of the refined result: the best measured trajectory, ready for `ftfof export`.
pub const BEST_TRAJECTORY_FILE: &str = "best.trajectory.json";

/// The best measured trajectory of `archive` given the previous best: among the archived
/// trajectories that detached and are at least as good as the previous best in the
/// first-priority measured objective (all of them in round 0), the RHS (the profile's α, β and
/// priorities) chooses on their measured Pareto front. So the best-so-far never gets worse in
/// what the profile ranks first, round after round, while any round's pick or candidate can
/// win and the lower priorities decide among the ones that qualify.
///
/// Why not the RHS over the whole archive: an archive is not a converged front — the
/// candidates are spread out on purpose — so the RHS's first level (keep what lies within 90 %
/// of the first objective's range) keeps nearly everything and the lowest priorities pick,
/// and the answer could jump back to a trajectory with several times the detachment force.
pub fn best_measured(
    archive: &[Archived],
    incumbent: Option<&Archived>,
    alpha: f64,
    beta: f64,
) -> Result<Option<Archived>> {
    let first = |a: &Archived| {
        a.measured
            .objectives
            .as_ref()
            .and_then(|o| o.first().copied())
    };
    let bar = incumbent.and_then(first);
    let eligible: Vec<&Archived> = archive
        .iter()
        .chain(incumbent.filter(|i| !archive.iter().any(|a| a.unit == i.unit)))
        .filter(|a| a.measured.detached)
        .filter(|a| match (first(a), bar) {
            (Some(v), Some(b)) => v <= b,
            (Some(_), None) => true,
            (None, _) => false,
        })
        .collect();
    if eligible.is_empty() {
        return Ok(incumbent.cloned());
    }
    let rows: Vec<Vec<f64>> = eligible
        .iter()
        .map(|a| a.measured.objectives.clone().unwrap_or_default())
        .collect();
    let f = Matrix::from_rows(&rows).into_diagnostic()?;
    let fronts = ftfof_moo::non_dominated_sort(&f, Some(1)).into_diagnostic()?;
    let front: Vec<usize> = fronts.first().cloned().unwrap_or_default();
    let front_rows: Vec<Vec<f64>> = front.iter().map(|&i| rows[i].clone()).collect();
    let fm = Matrix::from_rows(&front_rows).into_diagnostic()?;
    let pick = ftfof_moo::rhs::redundancy_hierarchical_strategy(&fm, alpha, beta)
        .into_diagnostic()?
        .chosen;
    Ok(Some(eligible[front[pick]].clone()))
}

/// `refine.json`.
#[derive(Debug, Serialize, Deserialize)]
struct RefineSummary {
    profile: String,
    surface: String,
    batch: usize,
    epochs: usize,
    generations: usize,
    measurement_seed: u64,
    objectives: Vec<String>,
    /// Normalisation of the hypervolumes: (lower, range) per objective.
    surrogate_bounds: (Vec<f64>, Vec<f64>),
    platform_bounds: (Vec<f64>, Vec<f64>),
    /// Why the refinement stopped before `--rounds`, if it did.
    stopped_early: Option<String>,
    /// The best measured trajectory over every round (written as `best.trajectory.json`).
    best: Option<Archived>,
    rounds: Vec<RoundRecord>,
}

/// A front read back from `pareto.csv`: optimiser rows, objectives and the RHS pick's row.
struct Front {
    x: Matrix,
    f: Matrix,
    pick: usize,
    /// Objective codes of the columns of `f` (the profile's, then `data_distance` if it was one).
    codes: Vec<String>,
}

/// A JSON file of a run folder, read under the text-file size limit.
fn read_text(path: &Path) -> Result<String> {
    ftfof_core::fileio::read_capped_to_string(
        path,
        ftfof_core::fileio::MAX_TEXT_BYTES,
        "a JSON file",
    )
    .into_diagnostic()
}

fn read_front(opt_dir: &Path, profile: &Profile) -> Result<Front> {
    let path = opt_dir.join("pareto.csv");
    let (x, f, codes) = crate::optimize::read_pareto(&path, profile)?;
    let sel_path = opt_dir.join("selected.json");
    let sel: serde_json::Value = serde_json::from_str(&read_text(&sel_path)?)
        .into_diagnostic()
        .wrap_err_with(|| format!("{} is not JSON", sel_path.display()))?;
    let pick = sel["row"]
        .as_u64()
        .map(|r| r as usize)
        .filter(|&r| r < x.rows())
        .ok_or_else(|| {
            miette!(
                "{}: `row` is missing or outside the front of {} rows",
                sel_path.display(),
                x.rows()
            )
        })?;
    Ok(Front { x, f, pick, codes })
}

/// The pick, then greedy farthest points (max–min Euclidean distance) in the front's min–max
/// normalised objective space; ties go to the lower row. Deterministic.
pub(crate) fn diverse_candidates(f: &Matrix, pick: usize, k: usize) -> Vec<usize> {
    let n = f.rows();
    let (lo, range) = ftfof_moo::normalisation_bounds(f);
    let norm: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            f.row(i)
                .iter()
                .zip(lo.iter().zip(&range))
                .map(|(v, (l, r))| (v - l) / r)
                .collect()
        })
        .collect();
    let dist = |a: usize, b: usize| -> f64 {
        norm[a]
            .iter()
            .zip(&norm[b])
            .map(|(p, q)| (p - q) * (p - q))
            .sum::<f64>()
            .sqrt()
    };
    let mut chosen = vec![pick];
    let mut nearest: Vec<f64> = (0..n).map(|i| dist(i, pick)).collect();
    while chosen.len() < k.min(n) {
        let next = (0..n)
            .filter(|i| !chosen.contains(i))
            .fold(None::<(usize, f64)>, |best, i| match best {
                Some((_, d)) if nearest[i] <= d => best,
                _ => Some((i, nearest[i])),
            });
        let Some((i, _)) = next else { break };
        chosen.push(i);
        for (j, d) in nearest.iter_mut().enumerate() {
            *d = d.min(dist(j, i));
        }
    }
    chosen
}

/// Everything a round needs that does not change between rounds.
struct RefineContext {
    profile: Profile,
    manifest: RunManifest,
    params: PlatformParams,
    robot: RobotInfo,
    measurement_seed: u64,
    dt: f64,
}

impl RefineContext {
    fn trajectory(&self, unit_free: &[f64]) -> Result<BezierTrajectory> {
        let mut u = [0.0; N_DECISION];
        for (k, &i) in self.profile.free_variables().iter().enumerate() {
            u[i] = unit_free[k];
        }
        let (_, tr) = self.profile.decode_trajectory(&u).into_diagnostic()?;
        Ok(tr)
    }

    /// Runs `tr` on the platform with the fixed measurement seed and scores it; with `models`,
    /// also the surrogates' error on it.
    fn measure(&self, tr: &BezierTrajectory, models: Option<&dyn ForceModel>) -> Result<Measured> {
        let spec = TrialSpec::bezier("measure", tr.clone(), None, TrajectoryType::FtfofBezier5x3);
        let rec =
            ftfof_platform::record_trial(&spec, &self.params, &self.robot, self.measurement_seed)
                .map_err(|e| miette!("platform: {e}"))?;
        let p = &self.profile;
        let Ok(trial) = ftfof_platform::import::derive(&rec, p.samples, p.jitter_threshold_sigma)
        else {
            return Ok(Measured::default());
        };
        let samples = tr.sample(p.samples).into_diagnostic()?;
        let mut m = self.score(tr, &samples, &trial)?;
        if let Some(models) = models {
            let (fd, fp) = self.model_error(models, &samples, &trial)?;
            m.fd_mse_n2 = Some(fd.mse);
            m.fd_peak_error_n = Some(fd.peak_error);
            m.fp_mse_n2 = Some(fp.mse);
            m.fp_peak_error_n = Some(fp.peak_error);
        }
        Ok(m)
    }

    /// The measured figures and the profile's objectives of a derived trial of `tr` (a virtual
    /// one from [`Self::measure`], or one recorded on a rig and imported).
    fn score(
        &self,
        tr: &BezierTrajectory,
        samples: &ftfof_core::Samples,
        trial: &ftfof_platform::DatasetTrial,
    ) -> Result<Measured> {
        let p = &self.profile;
        let mut obj = vec![0.0; p.objectives.len()];
        objective_values(
            p,
            tr,
            samples,
            &trial.fd_n,
            &trial.fp_n,
            trial.fb_mps2.as_deref(),
            &mut obj,
        )
        .map_err(|e| miette!("measured objectives of {}: {e}", trial.id))?;
        Ok(Measured {
            detached: true,
            max_detachment_force_n: Some(trial.features.max_fd_n),
            max_prepressure_n: Some(trial.features.max_fp_n),
            max_detachment_jitter_mps2: trial.features.max_abs_accel_detachment_mps2,
            max_body_jitter_mps2: trial.features.max_abs_accel_mps2,
            objectives: Some(obj),
            ..Measured::default()
        })
    }

    /// The models' error on a measured trial of `samples` (ensemble mean against the measured
    /// series): (F_d, F_p) metrics.
    fn model_error(
        &self,
        models: &dyn ForceModel,
        samples: &ftfof_core::Samples,
        trial: &ftfof_platform::DatasetTrial,
    ) -> Result<(SeriesMetrics, SeriesMetrics)> {
        let mut s = ForceSeries::default();
        models.predict(&[samples], &mut s).into_diagnostic()?;
        let [fd_mean, _, fp_mean, _] = s.mean_and_spread(0);
        let metrics = |predicted: &[f64], measured: &[f64]| {
            let p: Vec<f32> = predicted.iter().map(|&v| v as f32).collect();
            let t: Vec<f32> = measured.iter().map(|&v| v as f32).collect();
            series_metrics(&p, &t, 1, p.len(), self.dt, self.manifest.config.gamma)
                .into_diagnostic()
        };
        Ok((
            metrics(&fd_mean, &trial.fd_n)?,
            metrics(&fp_mean, &trial.fp_n)?,
        ))
    }

    /// Measured objectives of every front row (`None` where the pad did not detach).
    fn measure_front(&self, front: &Front) -> Result<Vec<Option<Vec<f64>>>> {
        let trs: Vec<BezierTrajectory> = (0..front.x.rows())
            .map(|i| self.trajectory(front.x.row(i)))
            .collect::<Result<_>>()?;
        // Two threads: the trials are independent and each is deterministic by its seed.
        let half = trs.len().div_ceil(2);
        let (a, b) = trs.split_at(half);
        let run = |part: &[BezierTrajectory]| -> Result<Vec<Option<Vec<f64>>>> {
            part.iter()
                .map(|t| self.measure(t, None).map(|m| m.objectives))
                .collect()
        };
        let (ra, rb) = std::thread::scope(|s| {
            let h = s.spawn(|| run(b));
            (run(a), h.join())
        });
        let mut out = ra?;
        out.extend(rb.map_err(|_| miette!("a measurement thread panicked"))??);
        Ok(out)
    }

    fn models(&self, dir: &Path) -> Result<crate::optimize::LoadedModels> {
        load_models(Some(dir), None, None, &self.profile, 2)
    }
}

fn hv_of(rows: &[Vec<f64>], bounds: &(Vec<f64>, Vec<f64>)) -> Option<f64> {
    ftfof_moo::normalised_hypervolume(rows, &bounds.0, &bounds.1)
}

fn count_trials(ctx: &Ctx<'_>, dirs: &[PathBuf], rc: &RefineContext) -> Result<usize> {
    Ok(
        crate::train::load_training_set(ctx, dirs, &rc.profile, true)?
            .data
            .len(),
    )
}

/// `ftfof refine`: the rounds of closed-loop refinement of run folder `a.run` (continues after
/// the last finished round).
pub fn refine(ctx: &Ctx<'_>, a: &RefineSettings) -> Result<()> {
    if a.rounds == 0 || a.batch == 0 {
        return Err(miette!("--rounds and --batch must be at least 1"));
    }
    // One process per run folder (a `run` or another `refine` on it is refused).
    let _lock = if a.run.is_dir() {
        Some(crate::lock::acquire(ctx, &a.run, "refine")?)
    } else {
        None
    };
    let manifest_path = a.run.join("manifest.json");
    let manifest: RunManifest = serde_json::from_str(
        &read_text(&manifest_path)
            .wrap_err("refine works on the folder of a finished `ftfof run`")?,
    )
    .into_diagnostic()
    .wrap_err_with(|| format!("{} is not a run manifest", manifest_path.display()))?;
    for stage in ["acquire", "train", "optimize"] {
        if !manifest
            .stages
            .iter()
            .any(|s| s.name == stage && s.status == crate::manifest::StageStatus::Done)
        {
            return Err(miette!(
                help = "finish the run first (rerun `ftfof run` with the same options)",
                "{}: stage `{stage}` is not done",
                a.run.display()
            ));
        }
    }
    let profile_arg = a.run.join("profile.toml").display().to_string();
    let base_profile = load_profile(&profile_arg)?;
    let mut profile = base_profile.clone();
    let cfg = manifest.config.clone();
    // The run's fitted platform table, if it had one: candidates, picks and fronts are measured
    // on the platform the data were acquired on.
    if let Some(f) = &cfg.platform_file {
        crate::platform_file::apply_platform_file(ctx, &mut profile, Path::new(f), &cfg.surface)?;
    }
    let params = PlatformParams::from_profile(&profile, &cfg.surface).into_diagnostic()?;
    let rc = RefineContext {
        robot: RobotInfo::from_profile(&profile),
        measurement_seed: ftfof_platform::sim::trial_seed(cfg.seed, 0x7e57),
        dt: profile.durations.total() / (profile.samples.max(2) - 1) as f64,
        params,
        profile,
        manifest,
    };
    let epochs = a.epochs.unwrap_or((cfg.epochs / 4).max(10));
    let generations = a.generations.unwrap_or(cfg.generations);
    let dir = a.run.join("refine");
    std::fs::create_dir_all(&dir).into_diagnostic()?;

    // Round 0: the one-shot result, and the normalisation every round's hypervolume uses.
    say!(ctx, "== refine: round 0 (one-shot FTFOF)");
    let front0 = read_front(&a.run.join("optimize"), &rc.profile)?;
    let models0 = rc.models(&a.run.join("models"))?;
    let measured0 = rc.measure_front(&front0)?;
    let surrogate_bounds = ftfof_moo::normalisation_bounds(&front0.f);
    let detached0: Vec<Vec<f64>> = measured0.iter().flatten().cloned().collect();
    if detached0.is_empty() {
        return Err(miette!(
            "no trajectory of the one-shot front detaches on the platform; there is nothing to normalise the platform hypervolume by"
        ));
    }
    let platform_bounds =
        ftfof_moo::normalisation_bounds(&Matrix::from_rows(&detached0).into_diagnostic()?);
    let front_record = |round: usize,
                        front: &Front,
                        measured: &[Option<Vec<f64>>],
                        pick: Measured,
                        training_trials: usize|
     -> RoundRecord {
        let surrogate_rows: Vec<Vec<f64>> = front.f.iter_rows().map(|r| r.to_vec()).collect();
        let platform_rows: Vec<Vec<f64>> = measured.iter().flatten().cloned().collect();
        RoundRecord {
            round,
            training_trials,
            candidates: 0,
            candidates_detached: 0,
            new_points_fd_mse_n2: None,
            new_points_fd_peak_error_n: None,
            new_points_fp_mse_n2: None,
            new_points_fp_peak_error_n: None,
            pick,
            pick_predicted_objectives: front.f.row(front.pick).to_vec(),
            front_size: front.x.rows(),
            hv_surrogate: hv_of(&surrogate_rows, &surrogate_bounds),
            hv_platform: hv_of(&platform_rows, &platform_bounds),
            front_not_detached: measured.iter().filter(|m| m.is_none()).count(),
            archived: Vec::new(),
            best_so_far: None,
        }
    };
    let (alpha, beta) = (rc.profile.rhs_alpha, rc.profile.rhs_beta);
    let external = a.platform == RefinePlatform::External;
    let mut data_dirs = vec![a.run.join("data")];
    let pick0 = rc.measure(
        &rc.trajectory(front0.x.row(front0.pick))?,
        Some(&models0.forces),
    )?;
    let mut record0 = front_record(
        0,
        &front0,
        &measured0,
        pick0.clone(),
        count_trials(ctx, &data_dirs, &rc)?,
    );
    // With a rig, only its recordings count as measurements: the picks are measured on the
    // virtual platform, so they enter the archive as the next round's first candidate.
    if !external {
        record0.archived.push(Archived {
            id: "round-0-pick".into(),
            round: 0,
            source: "pick".into(),
            unit: front0.x.row(front0.pick).to_vec(),
            measured: pick0,
        });
    }
    record0.best_so_far = best_measured(&record0.archived, None, alpha, beta)?;
    let mut archive: Vec<Archived> = record0.archived.clone();
    let mut records = vec![record0];
    let (mut prev_models, mut prev_opt) = (a.run.join("models"), a.run.join("optimize"));
    let mut stopped: Option<String> = None;

    for round in 1..=a.rounds {
        let rdir = dir.join(format!("round-{round}"));
        let record_path = rdir.join("round.json");
        data_dirs.push(rdir.join("data"));
        if let Ok(text) = read_text(&record_path)
            && let Ok(rec) = serde_json::from_str::<RoundRecord>(&text)
        {
            say!(
                ctx,
                "== refine: round {round} is done (from {})",
                record_path.display()
            );
            archive.extend(rec.archived.iter().cloned());
            records.push(rec);
            prev_models = rdir.join("models");
            prev_opt = rdir.join("optimize");
            continue;
        }
        say!(ctx, "\n== refine: round {round} of {}", a.rounds);
        std::fs::create_dir_all(&rdir).into_diagnostic()?;
        let front = read_front(&prev_opt, &rc.profile)?;
        let chosen = diverse_candidates(&front.f, front.pick, a.batch);
        let ids: Vec<String> = (0..chosen.len())
            .map(|k| format!("refine-r{round}-{k:02}"))
            .collect();
        let trs: Vec<BezierTrajectory> = chosen
            .iter()
            .map(|&i| rc.trajectory(front.x.row(i)))
            .collect::<Result<_>>()?;
        let data = rdir.join("data");
        match a.platform {
            RefinePlatform::Virtual => {
                if data.exists() {
                    std::fs::remove_dir_all(&data)
                        .into_diagnostic()
                        .wrap_err_with(|| format!("cannot clear {}", data.display()))?;
                }
                let specs: Vec<TrialSpec> = ids
                    .iter()
                    .zip(&trs)
                    .map(|(id, tr)| {
                        TrialSpec::bezier(
                            id.clone(),
                            tr.clone(),
                            None,
                            TrajectoryType::FtfofBezier5x3,
                        )
                    })
                    .collect();
                build_dataset(
                    &data,
                    &specs,
                    &rc.params,
                    &rc.robot,
                    BuildOptions {
                        // A fresh noise draw per round, reproducible from the run's seed.
                        master_seed: cfg.seed.wrapping_mul(1_000_003).wrapping_add(round as u64),
                        threads: 2,
                    },
                    &|_, _| {},
                )
                .into_diagnostic()?;
            }
            RefinePlatform::External => {
                // Recordings are there once the folder has a manifest or a trial folder.
                let recorded = data.join("manifest.json").exists()
                    || std::fs::read_dir(&data).is_ok_and(|rd| {
                        rd.filter_map(|e| e.ok())
                            .any(|e| e.path().join("meta.json").exists())
                    });
                if !recorded {
                    let cdir = rdir.join("candidates");
                    std::fs::create_dir_all(&cdir).into_diagnostic()?;
                    for (id, tr) in ids.iter().zip(&trs) {
                        let file =
                            ftfof_profile::TrajectoryFile::new(tr, Some(&rc.profile.name), None);
                        write_atomic(
                            &cdir.join(format!("{id}.trajectory.json")),
                            file.to_json().as_bytes(),
                        )?;
                    }
                    say!(
                        ctx,
                        "wrote {} candidate trajectories to {}; run them on the rig (e.g. `ftfof export --trajectory FILE` for the joint space), put the recordings in the import format in {} (one folder per trial, named by its id; a manifest.json with hashes is optional), then rerun this command",
                        ids.len(),
                        cdir.display(),
                        data.display()
                    );
                    return Ok(());
                }
            }
        }
        // The previous models' error at the new points (before they learn from them).
        let opts = ImportOptions::for_profile(&rc.profile, true, FlagPolicy::ExcludeInvalid);
        let (new_trials, excluded) = match import_dataset(&data, &opts) {
            Ok(r) => (r.dataset.trials, r.excluded_flagged),
            Err(ftfof_platform::ImportError::Empty {
                excluded_flagged, ..
            }) => (Vec::new(), excluded_flagged),
            Err(e) => return Err(miette!("{e}")),
        };
        let flags_of = |id: &str| -> String {
            excluded
                .iter()
                .find(|(i, _)| i == id)
                .map(|(_, f)| f.join(" "))
                .unwrap_or_else(|| {
                    if new_trials.iter().any(|t| t.id == id) {
                        String::new()
                    } else {
                        "unreadable".into()
                    }
                })
        };
        let prev = rc.models(&prev_models)?;
        let (mut fd_mse, mut fd_peak, mut fp_mse, mut fp_peak) = (0.0, 0.0, 0.0, 0.0);
        let n_new = new_trials.len();
        for t in &new_trials {
            let k = ids
                .iter()
                .position(|id| *id == t.id)
                .ok_or_else(|| miette!("{}: unexpected trial {}", data.display(), t.id))?;
            let samples = trs[k].sample(rc.profile.samples).into_diagnostic()?;
            let (fd, fp) = rc.model_error(&prev.forces, &samples, t)?;
            fd_mse += fd.mse / n_new as f64;
            fd_peak += fd.peak_error / n_new as f64;
            fp_mse += fp.mse / n_new as f64;
            fp_peak += fp.peak_error / n_new as f64;
        }
        say!(
            ctx,
            "{} candidates on the platform, {n_new} detached; the current surrogates at them: F_d MSE {:.4} N², peak error {:.3} N; F_p MSE {:.4} N², peak error {:.3} N",
            ids.len(),
            fd_mse,
            fd_peak,
            fp_mse,
            fp_peak
        );
        let cand_rows: Vec<Vec<String>> = chosen
            .iter()
            .zip(&ids)
            .map(|(&i, id)| {
                let mut r = vec![id.clone(), i.to_string()];
                r.extend(front.x.row(i).iter().map(|v| num(*v)));
                r.extend(front.f.row(i).iter().map(|v| num(*v)));
                r.push(new_trials.iter().any(|t| t.id == *id).to_string());
                r.push(flags_of(id));
                r
            })
            .collect();
        let mut header: Vec<String> = vec!["id".into(), "front_row".into()];
        header.extend(
            rc.profile
                .free_variables()
                .iter()
                .map(|&i| format!("u_{}", DECISION_VARIABLE_NAMES[i])),
        );
        header.extend(front.codes.iter().map(|c| format!("predicted_{c}")));
        header.push("valid_measurement".into());
        header.push("flags".into());
        write_csv(&rdir.join("candidates.csv"), &header, &cand_rows)?;
        if n_new == 0 && !rc.profile.uncertainty.failure_guard_wanted() {
            // The surrogates learn only from valid force measurements; with none (and no failure
            // guard to learn the failures), retraining would reproduce the same models and front,
            // and the next round the same candidates.
            let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
            for (_, f) in &excluded {
                for name in f {
                    *counts.entry(name).or_default() += 1;
                }
            }
            let why = format!(
                "round {round}: none of the {} candidates gave a valid force measurement ({}); the surrogates cannot learn from them, so the refinement stops here (the models are trained on trials that detached; the failure guard learns the failures unless [uncertainty] failure_guard = false, max_data_distance_m keeps the optimiser near the trials that detached)",
                ids.len(),
                counts
                    .iter()
                    .map(|(k, v)| format!("{k} × {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            ctx.events.warning(&format!("warning: {why}"));
            stopped = Some(why);
            break;
        }

        // Retrain on the grown data set, warm-started, every member.
        let models_dir = rdir.join("models");
        let ckpt_exists = models_dir.join("fd.checkpoint.safetensors").exists();
        let set = crate::train::load_training_set(ctx, &data_dirs, &rc.profile, true)?;
        crate::train::train_on(
            ctx,
            &crate::train::TrainSettings {
                data: data_dirs.clone(),
                // The body model too when the profile's objectives need it.
                target: crate::train::study_target(&rc.profile),
                loss: crate::train::Loss::Dilate,
                hidden: cfg.hidden,
                epochs,
                patience: cfg.patience.min(epochs),
                lr: cfg.lr,
                batch: cfg.batch,
                alpha: cfg.alpha,
                gamma: cfg.gamma,
                clip: cfg.clip,
                rollbacks: Some(3),
                seed: cfg.seed.wrapping_add(round as u64),
                threads: 2,
                skip_bad: true,
                out: models_dir.clone(),
                resume: ckpt_exists,
                ensemble: cfg.ensemble,
                warm_start: Some(prev_models.clone()),
            },
            &rc.profile,
            &set,
        )?;
        // Re-optimise from the current front.
        let opt_dir = rdir.join("optimize");
        crate::optimize::optimize(
            ctx,
            &rc.profile,
            &crate::optimize::OptimizeSettings {
                models: Some(models_dir.clone()),
                fd: None,
                fp: None,
                pop: Some(cfg.population),
                generations: Some(generations),
                hv_every: 10,
                seed: Some(cfg.seed.wrapping_add(round as u64)),
                threads: 2,
                initial: Some(prev_opt.join("pareto.csv")),
                out: opt_dir.clone(),
                resume: opt_dir.join("checkpoint.json").exists(),
                checkpoint_every: 50,
            },
        )?;
        let new_front = read_front(&opt_dir, &rc.profile)?;
        let models = rc.models(&models_dir)?;
        let measured = rc.measure_front(&new_front)?;
        let pick = rc.measure(
            &rc.trajectory(new_front.x.row(new_front.pick))?,
            Some(&models.forces),
        )?;
        let mut rec = front_record(round, &new_front, &measured, pick.clone(), set.data.len());
        rec.candidates = ids.len();
        rec.candidates_detached = n_new;
        // The archive: this round's candidates (measured with the fixed measurement seed on
        // the virtual platform, from their recordings with a rig), then its pick. A trajectory
        // already archived (a round's first candidate is the previous round's pick) is not
        // added again.
        let mut added: Vec<Archived> = Vec::new();
        for (k, (&i, id)) in chosen.iter().zip(&ids).enumerate() {
            let unit = front.x.row(i).to_vec();
            if archive.iter().chain(&added).any(|e| e.unit == unit) {
                continue;
            }
            let measured = if external {
                match new_trials.iter().find(|t| t.id == *id) {
                    Some(t) => {
                        let samples = trs[k].sample(rc.profile.samples).into_diagnostic()?;
                        rc.score(&trs[k], &samples, t)?
                    }
                    None => Measured::default(),
                }
            } else {
                rc.measure(&trs[k], None)?
            };
            added.push(Archived {
                id: id.clone(),
                round,
                source: "candidate".into(),
                unit,
                measured,
            });
        }
        let pick_unit = new_front.x.row(new_front.pick).to_vec();
        if !external && !archive.iter().chain(&added).any(|e| e.unit == pick_unit) {
            added.push(Archived {
                id: format!("round-{round}-pick"),
                round,
                source: "pick".into(),
                unit: pick_unit,
                measured: pick,
            });
        }
        archive.extend(added.iter().cloned());
        rec.archived = added;
        let incumbent = records.last().and_then(|r| r.best_so_far.clone());
        rec.best_so_far = best_measured(&archive, incumbent.as_ref(), alpha, beta)?;
        if n_new > 0 {
            rec.new_points_fd_mse_n2 = Some(fd_mse);
            rec.new_points_fd_peak_error_n = Some(fd_peak);
            rec.new_points_fp_mse_n2 = Some(fp_mse);
            rec.new_points_fp_peak_error_n = Some(fp_peak);
        }
        write_json(&record_path, &rec)?;
        say_round(ctx, &rec);
        records.push(rec);
        prev_models = models_dir;
        prev_opt = opt_dir;
    }
    say!(
        ctx,
        "\n== refine: one-shot (round 0) against refined (measured with one platform seed)"
    );
    say_round(ctx, &records[0]);
    if let Some(last) = records.last() {
        say_round(ctx, last);
    }
    // The best-so-far chain is a function of the archive: recomputed here, so that rounds
    // read back from their round.json follow the same rule as the new ones.
    let mut prefix: Vec<Archived> = Vec::new();
    let mut incumbent: Option<Archived> = None;
    for r in records.iter_mut() {
        prefix.extend(r.archived.iter().cloned());
        incumbent = best_measured(&prefix, incumbent.as_ref(), alpha, beta)?;
        r.best_so_far = incumbent.clone();
    }
    write_rounds(&dir, &rc, &records)?;
    write_archive(&dir, &rc, &archive)?;
    let best = records.last().and_then(|r| r.best_so_far.clone());
    if let Some(b) = &best {
        let tr = rc.trajectory(&b.unit)?;
        let file = ftfof_profile::TrajectoryFile::new(&tr, Some(&rc.profile.name), None);
        let path = dir.join(BEST_TRAJECTORY_FILE);
        write_atomic(&path, file.to_json().as_bytes())?;
        say!(
            ctx,
            "best measured trajectory: {} ({} of round {}): max F_d {} N, max jitter {} m/s², detachment jitter {} m/s²; written to {}",
            b.id,
            b.source,
            b.round,
            opt(b.measured.max_detachment_force_n, 3),
            opt(b.measured.max_body_jitter_mps2, 1),
            opt(b.measured.max_detachment_jitter_mps2, 1),
            path.display()
        );
        // Its Table 2 row against the baselines, with the run's compare seed (so the baselines
        // are measured exactly as in the run's own table).
        let no_bars = crate::events::WithoutProgress(ctx.events);
        crate::compare::compare(
            &Ctx {
                events: &no_bars,
                ..*ctx
            },
            &base_profile,
            &crate::compare::CompareSettings {
                trajectory: path,
                surface: cfg.surface.clone(),
                lift: cfg.lift_m,
                seed: cfg.seed,
                out: dir.join("best-compare"),
                force: true,
                platform_file: cfg.platform_file.as_ref().map(PathBuf::from),
            },
        )?;
    } else {
        say!(
            ctx,
            "no measured trajectory detached: there is no best measured trajectory"
        );
    }
    write_json(
        &dir.join("refine.json"),
        &RefineSummary {
            profile: rc.profile.name.clone(),
            surface: cfg.surface.clone(),
            batch: a.batch,
            epochs,
            generations,
            measurement_seed: rc.measurement_seed,
            objectives: rc
                .profile
                .objectives
                .iter()
                .map(|o| o.code().to_string())
                .collect(),
            surrogate_bounds,
            platform_bounds,
            stopped_early: stopped,
            best,
            rounds: records,
        },
    )?;
    say!(ctx, "wrote {}", dir.display());
    Ok(())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "—".into())
}

fn say_round(ctx: &Ctx<'_>, r: &RoundRecord) {
    say!(
        ctx,
        "round {}: pick max F_d {} N, detachment jitter {} m/s², model F_d peak error at the pick {} N; front HV surrogate {} / platform {} ({} of {} rows did not detach)",
        r.round,
        opt(r.pick.max_detachment_force_n, 3),
        opt(r.pick.max_detachment_jitter_mps2, 2),
        opt(r.pick.fd_peak_error_n, 3),
        opt(r.hv_surrogate, 4),
        opt(r.hv_platform, 4),
        r.front_not_detached,
        r.front_size
    );
}

/// `archive.csv`: every measured trajectory of the refinement, in the order measured.
fn write_archive(dir: &Path, rc: &RefineContext, archive: &[Archived]) -> Result<()> {
    let mut header: Vec<String> = [
        "id",
        "round",
        "source",
        "detached",
        "max_detachment_force_n",
        "max_prepressure_n",
        "max_detachment_jitter_mps2",
        "max_body_jitter_mps2",
    ]
    .map(String::from)
    .to_vec();
    header.extend(
        rc.profile
            .objectives
            .iter()
            .map(|o| format!("measured_{}", o.code())),
    );
    header.extend(
        rc.profile
            .free_variables()
            .iter()
            .map(|&i| format!("u_{}", DECISION_VARIABLE_NAMES[i])),
    );
    let o = |v: Option<f64>| v.map(num).unwrap_or_default();
    let rows: Vec<Vec<String>> = archive
        .iter()
        .map(|e| {
            let m = &e.measured;
            let mut row = vec![
                e.id.clone(),
                e.round.to_string(),
                e.source.clone(),
                m.detached.to_string(),
                o(m.max_detachment_force_n),
                o(m.max_prepressure_n),
                o(m.max_detachment_jitter_mps2),
                o(m.max_body_jitter_mps2),
            ];
            for k in 0..rc.profile.objectives.len() {
                row.push(o(m.objectives.as_ref().and_then(|v| v.get(k).copied())));
            }
            row.extend(e.unit.iter().map(|v| num(*v)));
            row
        })
        .collect();
    write_csv(&dir.join("archive.csv"), &header, &rows)
}

/// `rounds.csv`: one line per round (0 = one-shot).
fn write_rounds(dir: &Path, rc: &RefineContext, records: &[RoundRecord]) -> Result<()> {
    let mut header: Vec<String> = [
        "round",
        "training_trials",
        "candidates",
        "candidates_detached",
        "new_points_fd_mse_n2",
        "new_points_fd_peak_error_n",
        "pick_detached",
        "pick_max_detachment_force_n",
        "pick_max_prepressure_n",
        "pick_max_detachment_jitter_mps2",
        "pick_max_body_jitter_mps2",
        "pick_fd_mse_n2",
        "pick_fd_peak_error_n",
        "pick_fp_peak_error_n",
        "front_size",
        "front_not_detached",
        "hv_surrogate",
        "hv_platform",
        "best_id",
        "best_round",
        "best_source",
        "best_max_detachment_force_n",
        "best_max_body_jitter_mps2",
        "best_max_detachment_jitter_mps2",
    ]
    .map(String::from)
    .to_vec();
    for o in &rc.profile.objectives {
        header.push(format!("pick_measured_{}", o.code()));
        header.push(format!("pick_predicted_{}", o.code()));
    }
    for o in &rc.profile.objectives {
        header.push(format!("best_measured_{}", o.code()));
    }
    let o = |v: Option<f64>| v.map(num).unwrap_or_default();
    let rows: Vec<Vec<String>> = records
        .iter()
        .map(|r| {
            let mut row = vec![
                r.round.to_string(),
                r.training_trials.to_string(),
                r.candidates.to_string(),
                r.candidates_detached.to_string(),
                o(r.new_points_fd_mse_n2),
                o(r.new_points_fd_peak_error_n),
                r.pick.detached.to_string(),
                o(r.pick.max_detachment_force_n),
                o(r.pick.max_prepressure_n),
                o(r.pick.max_detachment_jitter_mps2),
                o(r.pick.max_body_jitter_mps2),
                o(r.pick.fd_mse_n2),
                o(r.pick.fd_peak_error_n),
                o(r.pick.fp_peak_error_n),
                r.front_size.to_string(),
                r.front_not_detached.to_string(),
                o(r.hv_surrogate),
                o(r.hv_platform),
            ];
            let best = r.best_so_far.as_ref();
            row.push(best.map(|b| b.id.clone()).unwrap_or_default());
            row.push(best.map(|b| b.round.to_string()).unwrap_or_default());
            row.push(best.map(|b| b.source.clone()).unwrap_or_default());
            row.push(o(best.and_then(|b| b.measured.max_detachment_force_n)));
            row.push(o(best.and_then(|b| b.measured.max_body_jitter_mps2)));
            row.push(o(best.and_then(|b| b.measured.max_detachment_jitter_mps2)));
            // The profile's objectives (a data_distance objective has no measured counterpart).
            for k in 0..rc.profile.objectives.len() {
                row.push(o(r
                    .pick
                    .objectives
                    .as_ref()
                    .and_then(|m| m.get(k).copied())));
                row.push(o(r.pick_predicted_objectives.get(k).copied()));
            }
            for k in 0..rc.profile.objectives.len() {
                row.push(o(best
                    .and_then(|b| b.measured.objectives.as_ref())
                    .and_then(|m| m.get(k).copied())));
            }
            row
        })
        .collect();
    write_csv(&dir.join("rounds.csv"), &header, &rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(id: &str, objectives: Option<[f64; 2]>) -> Archived {
        Archived {
            id: id.into(),
            round: 0,
            source: "candidate".into(),
            unit: vec![id.len() as f64, id.as_bytes()[0] as f64],
            measured: Measured {
                detached: objectives.is_some(),
                objectives: objectives.map(|o| o.to_vec()),
                ..Measured::default()
            },
        }
    }

    #[test]
    fn best_measured_never_gets_worse_in_the_first_priority() {
        let (a, b) = (0.9, 0.9);
        // No detached trajectory: nothing to choose.
        assert_eq!(
            best_measured(&[entry("x", None)], None, a, b).unwrap(),
            None
        );
        // A dominated trajectory never wins.
        let round1 = vec![entry("a", Some([2.0, 1.0])), entry("b", Some([3.0, 2.0]))];
        let best1 = best_measured(&round1, None, a, b).unwrap().unwrap();
        assert_eq!(best1.id, "a", "b is dominated by a");
        // A later trajectory better in the first objective replaces it …
        let mut round2 = round1.clone();
        round2.push(entry("c", Some([1.0, 9.0])));
        let best2 = best_measured(&round2, Some(&best1), a, b).unwrap().unwrap();
        assert_eq!(best2.id, "c");
        // … one worse in the first objective never does, even where the RHS over the whole
        // archive prefers it: on the front {c (1, 9), d (1.05, 0), e (3, −1)} level 0 drops e
        // (3 > 1 + 0.9·2) and level 1 drops c (9 > 0.9·9), so the RHS alone would pick d.
        let mut round3 = round2.clone();
        round3.push(entry("d", Some([1.05, 0.0])));
        round3.push(entry("ee", Some([3.0, -1.0])));
        assert_eq!(best_measured(&round3, None, a, b).unwrap().unwrap().id, "d");
        let best3 = best_measured(&round3, Some(&best2), a, b).unwrap().unwrap();
        assert_eq!(best3.id, "c");
        // Ties in the first objective go down the priority order.
        let tie = vec![entry("e", Some([1.0, 3.0])), entry("f", Some([1.0, 2.0]))];
        let inc = entry("e", Some([1.0, 3.0]));
        assert_eq!(
            best_measured(&tie, Some(&inc), a, b).unwrap().unwrap().id,
            "f"
        );
    }

    #[test]
    fn candidates_start_at_the_pick_and_spread_out() {
        // Five points on a line in 2-D objective space: 0, 1, 2, 3, 10 (second objective = −first).
        let rows: Vec<Vec<f64>> = [0.0, 1.0, 2.0, 3.0, 10.0]
            .iter()
            .map(|&v| vec![v, -v])
            .collect();
        let f = Matrix::from_rows(&rows).unwrap();
        // From the pick at 2: farthest is 10 (row 4), then 0 (row 0: distance 2 vs 1 for 1 and 3).
        assert_eq!(diverse_candidates(&f, 2, 3), vec![2, 4, 0]);
        // Asking for more than the front holds gives the whole front, each row once.
        let all = diverse_candidates(&f, 2, 99);
        let mut sorted = all.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, vec![0, 1, 2, 3, 4]);
        assert_eq!(diverse_candidates(&f, 1, 1), vec![1]);
    }
}
