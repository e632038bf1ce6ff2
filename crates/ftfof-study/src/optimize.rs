//! The optimize stage (`ftfof optimize`: NSGA-II over the surrogate models, with checkpoints,
//! history and the pick's uncertainty) and `ftfof select` (the redundancy hierarchical strategy
//! on a Pareto front).

use crate::estimate::{ANNOUNCE_AFTER_S, human_duration};
use crate::events::{Cancel, Ctx, Progress};
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::say;
use ftfof_core::DECISION_VARIABLE_NAMES;
use ftfof_model::coverage::TrainingCurves;
use ftfof_model::surrogate::Surrogate;
use ftfof_moo::{Control, Matrix, Nsga2, Nsga2Params, Nsga2State, Sampling, Termination};
use ftfof_optimize::{FtfofProblem, SurrogateForces, select as rhs_select};
use ftfof_profile::Profile;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The settings of an NSGA-II optimisation (`ftfof optimize`, the study's optimize stage).
#[derive(Debug, Clone, PartialEq)]
pub struct OptimizeSettings {
    /// Folder holding the two models as `fd.safetensors` and `fp.safetensors` (each with its
    /// `.json` sidecar), as `ftfof train` writes them.
    pub models: Option<PathBuf>,
    /// The F_d (detachment force) model file (overrides --models).
    pub fd: Option<PathBuf>,
    /// The F_p (pre-pressure) model file (overrides --models).
    pub fp: Option<PathBuf>,
    /// Population size (default: the profile's, the paper's 200).
    pub pop: Option<usize>,
    /// Generations, counted as pymoo's n_gen (default: the profile's, the paper's 2000).
    pub generations: Option<usize>,
    /// Compute the hypervolume of the front every this many generations (history.csv).
    pub hv_every: usize,
    /// Seed (default: the profile's).
    pub seed: Option<u64>,
    /// Threads for the model forward pass and for decoding, sampling and constraining the
    /// rows (the results do not depend on it).
    pub threads: usize,
    /// Start from the rows of a climbable set (trajectories.csv of `ftfof sample`).
    pub initial: Option<PathBuf>,
    /// Output folder (pareto.csv, selected.json, history.csv, pareto_star.svg, optimize.json,
    /// checkpoint.json).
    pub out: PathBuf,
    /// Continue from out/checkpoint.json (it must come from the same inputs and settings).
    pub resume: bool,
    /// Write a checkpoint every this many generations.
    pub checkpoint_every: usize,
}

/// What `--resume` needs: the optimiser state, the history so far and the front snapshots of
/// the hypervolume history, tied to the run's inputs by a fingerprint.
#[derive(Serialize, Deserialize)]
struct Checkpoint {
    fingerprint: String,
    state: Nsga2State,
    history: Vec<Vec<String>>,
    fronts: FrontSnapshots,
}

// `optimize.json` is the report's to read too; the study writes it with the same type.
pub use ftfof_report::records::OptimizeSummary;

fn file_bytes(p: &Path) -> Result<Vec<u8>> {
    // Model files and initial rows: the largest inputs the fingerprint reads.
    ftfof_core::fileio::read_capped(p, ftfof_core::fileio::MAX_MODEL_BYTES, "an input file")
        .into_diagnostic()
}

fn load_surrogate(p: &Path, what: &str) -> Result<Surrogate> {
    Surrogate::load(p).map_err(|e| miette!(help = "a model is a .safetensors file with its .json sidecar next to it, as `ftfof train` writes them", "{what} model {}: {e}", p.display()))
}

/// Reads the unit-cube columns of a climbable set as initial rows of the optimiser.
fn initial_rows(path: &Path, problem: &FtfofProblem<'_>) -> Result<Matrix> {
    let mut rd = csv::Reader::from_path(path)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", path.display()))?;
    let headers = rd.headers().into_diagnostic()?.clone();
    let cols: Vec<usize> = problem
        .free_variables()
        .iter()
        .map(|&i| {
            let name = format!("u_{}", DECISION_VARIABLE_NAMES[i]);
            headers.iter().position(|h| h == name).ok_or_else(|| {
                miette!(
                    "{}: missing column `{name}` (expected the trajectories.csv of `ftfof sample`)",
                    path.display()
                )
            })
        })
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for (line, rec) in rd.records().enumerate() {
        let rec = rec
            .into_diagnostic()
            .wrap_err_with(|| format!("{}: line {}", path.display(), line + 2))?;
        let row: Vec<f64> = cols
            .iter()
            .map(|&c| {
                let v: f64 = rec.get(c).unwrap_or("").parse().map_err(|_| {
                    miette!(
                        "{}:{}: column {} is not a number",
                        path.display(),
                        line + 2,
                        headers.get(c).unwrap_or("?")
                    )
                })?;
                if (0.0..=1.0).contains(&v) {
                    Ok(v)
                } else {
                    Err(miette!(
                        "{}:{}: {} = {v} is outside [0, 1]",
                        path.display(),
                        line + 2,
                        headers.get(c).unwrap_or("?")
                    ))
                }
            })
            .collect::<Result<_>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(miette!("{}: no rows", path.display()));
    }
    Matrix::from_rows(&rows).into_diagnostic()
}

fn write_pareto(
    path: &Path,
    profile: &Profile,
    problem: &FtfofProblem<'_>,
    x: &Matrix,
    f: &Matrix,
    g: &Matrix,
    h: &Matrix,
) -> Result<()> {
    let mut header: Vec<String> = vec!["row".into()];
    header.extend(
        problem
            .free_variables()
            .iter()
            .map(|&i| format!("u_{}", DECISION_VARIABLE_NAMES[i])),
    );
    header.extend(DECISION_VARIABLE_NAMES.iter().map(|n| format!("{n}_m")));
    header.extend(problem.objective_codes());
    // The problem's names: the profile's constraints and, when active, `data_distance`.
    header.extend(
        problem
            .inequality_names()
            .into_iter()
            .map(|n| format!("g:{n}")),
    );
    header.extend(
        profile
            .constraints
            .equality_names()
            .into_iter()
            .map(|n| format!("h:{n}")),
    );
    for unit in ["m", "mm"] {
        for i in 0..16 {
            for a in ["x", "y", "z"] {
                header.push(format!("P{i}{a}_{unit}"));
            }
        }
    }
    let mut rows = Vec::with_capacity(x.rows());
    for i in 0..x.rows() {
        let d = problem.decode_row(x.row(i)).into_diagnostic()?;
        let mut r = vec![i.to_string()];
        r.extend(x.row(i).iter().map(|v| num(*v)));
        r.extend(d.decision.0.iter().map(|v| num(*v)));
        r.extend(f.row(i).iter().map(|v| num(*v)));
        r.extend(g.row(i).iter().map(|v| num(*v)));
        r.extend(h.row(i).iter().map(|v| num(*v)));
        for scale in [1.0, 1e3] {
            for c in &d.trajectory.control_points().0 {
                r.extend([num(c.x * scale), num(c.y * scale), num(c.z * scale)]);
            }
        }
        rows.push(r);
    }
    write_csv(path, &header, &rows)
}

/// Sorts the rows of a front lexicographically by objectives (priority order), so written files
/// do not depend on the population's internal order.
fn sorted_front(x: &Matrix, f: &Matrix, g: &Matrix, h: &Matrix) -> [Matrix; 4] {
    let mut order: Vec<usize> = (0..x.rows()).collect();
    order.sort_by(|&a, &b| {
        f.row(a)
            .iter()
            .zip(f.row(b))
            .map(|(p, q)| p.total_cmp(q))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    [
        x.select_rows(&order),
        f.select_rows(&order),
        g.select_rows(&order),
        h.select_rows(&order),
    ]
}

/// Runs the RHS on a front and writes `selected.json` and the star-coordinate plot.
#[allow(clippy::too_many_arguments)]
fn write_selection(
    profile: &Profile,
    x: &Matrix,
    f: &Matrix,
    codes: &[String],
    (alpha, beta): (f64, f64),
    json_path: &Path,
    svg_path: Option<&Path>,
) -> Result<ftfof_optimize::Selection> {
    let sel = rhs_select(profile, x, f, alpha, beta).into_diagnostic()?;
    write_json(json_path, &sel)?;
    // The chosen trajectory alone, in the trajectory-file format that `export` and `compare` read.
    let tr =
        ftfof_core::BezierTrajectory::new(sel.control_points, sel.durations).into_diagnostic()?;
    let file = ftfof_profile::TrajectoryFile::new(&tr, Some(&profile.name), Some(&sel.decision));
    write_atomic(
        &json_path.with_extension("trajectory.json"),
        file.to_json().as_bytes(),
    )?;
    if let Some(svg) = svg_path {
        let title = format!("{}: Pareto front in star coordinates", profile.name);
        let text = ftfof_report::star_coordinates_svg(f, codes, Some(sel.row), &title)
            .into_diagnostic()?;
        write_atomic(svg, text.as_bytes())?;
    }
    Ok(sel)
}

fn say_selection(
    ctx: &Ctx<'_>,
    codes: &[String],
    sel: &ftfof_optimize::Selection,
    alpha: f64,
    beta: f64,
    rows: usize,
) {
    say!(
        ctx,
        "redundancy hierarchical strategy (alpha = {alpha}, beta = {beta}) on {rows} rows:"
    );
    for l in &sel.rhs.levels {
        say!(
            ctx,
            "  level {} on {}: V_mi = {:.6}, V_ma = {:.6}, V_r = {:.6} (alpha {:.4}); kept {}, removed {}",
            l.level,
            codes[l.column],
            l.v_mi,
            l.v_ma,
            l.v_r,
            l.alpha,
            l.kept.len(),
            l.removed.len()
        );
    }
    let objs: Vec<String> = codes
        .iter()
        .zip(&sel.objectives)
        .map(|(o, v)| format!("{o} = {v:.6}"))
        .collect();
    say!(
        ctx,
        "chosen row {} ({:?}): {}",
        sel.row,
        sel.rhs.stop,
        objs.join(", ")
    );
    say!(
        ctx,
        "decision vector (mm): {}",
        sel.decision
            .0
            .iter()
            .map(|v| format!("{:.2}", v * 1e3))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

/// The fronts (feasible rank-0 objective rows) of every `hv_every`-th generation, so that their
/// hypervolumes can be computed at the end on one normalisation: the ideal and nadir of the
/// **final** front, reference point 1.1 on every axis (rows beyond it do not count). Fixing the
/// bounds early (from the first feasible population) made later fronts fall outside the
/// reference box; the final front's bounds make the history comparable across generations.
#[derive(Default, Serialize, Deserialize)]
pub(crate) struct FrontSnapshots {
    fronts: Vec<(usize, Vec<Vec<f64>>)>,
}

impl FrontSnapshots {
    fn front(state: &Nsga2State) -> Vec<usize> {
        let pop = state.pop();
        (0..pop.len())
            .filter(|&i| pop.cv()[i] <= 0.0 && pop.rank()[i] == Some(0))
            .collect()
    }

    fn observe(&mut self, state: &Nsga2State) {
        let pop = state.pop();
        let rows = Self::front(state)
            .iter()
            .map(|&i| pop.f().row(i).to_vec())
            .collect();
        self.fronts.push((state.n_gen(), rows));
    }
}

/// The history observer: one `history.csv` row per generation (the hypervolume column filled
/// in at the end) and the front snapshots of every `hv_every`-th generation.
struct History {
    rows: Vec<Vec<String>>,
    fronts: FrontSnapshots,
    hv_every: usize,
    n_obj: usize,
}

impl History {
    /// Records generation `st`; returns the size of its feasible first front.
    fn record(&mut self, st: &Nsga2State) -> usize {
        let popn = st.pop();
        let feas: Vec<usize> = (0..popn.len()).filter(|&i| popn.cv()[i] <= 0.0).collect();
        let front = FrontSnapshots::front(st).len();
        // On a fixed schedule (not tied to --generations), so a resumed run writes the same
        // history.
        if st.n_gen().is_multiple_of(self.hv_every) || st.n_gen() == 1 {
            self.fronts.observe(st);
        }
        let mut row = vec![
            st.n_gen().to_string(),
            st.n_evals().to_string(),
            feas.len().to_string(),
            front.to_string(),
        ];
        row.push(String::new()); // hypervolume, filled in at the end
        for k in 0..self.n_obj {
            let best = feas
                .iter()
                .map(|&i| popn.f().get(i, k))
                .fold(f64::INFINITY, f64::min);
            row.push(if best.is_finite() {
                num(best)
            } else {
                String::new()
            });
        }
        self.rows.push(row);
        front
    }
}

/// The checkpoint observer: `checkpoint.json` every `every` generations and at the last one.
struct CheckpointWriter<'a> {
    path: &'a Path,
    every: usize,
    last_generation: usize,
    fingerprint: String,
}

impl CheckpointWriter<'_> {
    fn due(&self, st: &Nsga2State) -> bool {
        st.n_gen().is_multiple_of(self.every) || st.n_gen() == self.last_generation
    }

    fn write(&self, st: &Nsga2State, history: &History) -> Result<()> {
        let ck = Checkpoint {
            fingerprint: self.fingerprint.clone(),
            state: st.clone(),
            history: history.rows.clone(),
            fronts: FrontSnapshots {
                fronts: history.fronts.fronts.clone(),
            },
        };
        write_atomic(self.path, &serde_json::to_vec(&ck).into_diagnostic()?)
    }
}

/// The observers of one optimisation, called after every generation.
struct Observers<'a> {
    history: History,
    progress: Box<dyn Progress + 'a>,
    checkpoint: CheckpointWriter<'a>,
    cancel: &'a Cancel,
    /// A checkpoint that could not be written (the run stops with it).
    error: Option<miette::Report>,
    /// The run stopped on a cancellation (after writing its checkpoint).
    interrupted: bool,
}

impl Observers<'_> {
    fn notify(&mut self, st: &Nsga2State) -> Control {
        let front = self.history.record(st);
        tracing::debug!(
            generation = st.n_gen(),
            evaluations = st.n_evals(),
            front,
            "NSGA-II generation"
        );
        self.progress.set_position(st.n_gen() as u64);
        self.progress.set_prefix(format!("front {front}"));
        let interrupted = self.cancel.is_cancelled();
        if (self.checkpoint.due(st) || interrupted)
            && let Err(e) = self.checkpoint.write(st, &self.history)
        {
            self.error = Some(e);
            return Control::Stop;
        }
        if interrupted {
            self.interrupted = true;
            return Control::Stop;
        }
        Control::Continue
    }
}

/// `ftfof optimize`: NSGA-II over the models into the output folder, then the RHS pick.
pub fn optimize(ctx: &Ctx<'_>, profile: &Profile, a: &OptimizeSettings) -> Result<()> {
    let pop = a.pop.unwrap_or(profile.optimizer.population);
    let generations = a.generations.unwrap_or(profile.optimizer.generations);
    let seed = a.seed.unwrap_or(profile.optimizer.seed);
    if pop < 4 || generations < 1 {
        return Err(miette!(
            "--pop must be at least 4 and --generations at least 1"
        ));
    }
    let loaded = load_models(
        a.models.as_deref(),
        a.fd.as_deref(),
        a.fp.as_deref(),
        profile,
        a.threads,
    )?;
    let forces = &loaded.forces;
    let mut problem = FtfofProblem::new(profile, forces)
        .into_diagnostic()?
        .with_threads(a.threads)
        // Constrained NSGA-II never reads an infeasible row's objectives.
        .skipping_infeasible_forces();
    if let Some(c) = &loaded.curves {
        problem = problem
            .with_training_curves(c)
            .map_err(|e| miette!("{}: {e}", loaded.curves_path.display()))?;
    }
    if let Some(f) = &loaded.failures {
        problem = problem.with_failure_curves(f).into_diagnostic()?;
    }
    if let Some(c) = &loaded.detach
        && profile.uncertainty.min_detach_probability > 0.0
    {
        problem = problem
            .with_detach_classifier(c, profile.uncertainty.min_detach_probability)
            .into_diagnostic()?;
    }

    let params = Nsga2Params {
        pop_size: pop,
        sbx: ftfof_moo::operators::Sbx {
            eta: profile.optimizer.sbx_eta,
            prob: profile.optimizer.sbx_prob,
            ..Default::default()
        },
        pm: ftfof_moo::operators::Pm {
            eta: profile.optimizer.pm_eta,
            ..Default::default()
        },
        eliminate_duplicates: profile.optimizer.eliminate_duplicates,
        ..Nsga2Params::default()
    };
    let mut alg = Nsga2::with_params(params.clone());
    let initial = match &a.initial {
        Some(p) => Some(file_bytes(p)?),
        None => None,
    };
    if let Some(path) = &a.initial {
        alg = alg.with_sampling(Sampling::Rows(initial_rows(path, &problem)?));
    }

    // Everything that determines the run goes into the fingerprint a checkpoint must match.
    let mut hasher = Sha256::new();
    let mut parts = vec![profile.source_text.as_bytes().to_vec()];
    for f in &loaded.files {
        parts.push(file_bytes(f)?);
    }
    parts.push(initial.clone().unwrap_or_default());
    for part in &parts {
        hasher.update((part.len() as u64).to_le_bytes());
        hasher.update(part);
    }
    hasher.update(serde_json::to_vec(&params).into_diagnostic()?);
    hasher.update(seed.to_le_bytes());
    hasher.update((a.hv_every as u64).to_le_bytes());
    let fingerprint: String = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();

    std::fs::create_dir_all(&a.out)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", a.out.display()))?;
    let ckpt_path = a.out.join("checkpoint.json");
    let model_files = loaded
        .files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let eval_err = |e: ftfof_moo::MooError| {
        miette!(
            help = format!("the models and curves in use: {model_files}"),
            "{e}"
        )
    };
    let started = Instant::now();
    let hv_every = a.hv_every.max(1);
    let mut hv = FrontSnapshots::default();
    let mut history: Vec<Vec<String>> = Vec::new();
    let n_obj = ftfof_moo::Problem::n_obj(&problem);
    let mut state = if a.resume {
        let text = ftfof_core::fileio::read_capped_to_string(
            &ckpt_path,
            ftfof_core::fileio::MAX_MODEL_BYTES,
            "an NSGA-II checkpoint",
        )
        .map_err(|e| miette!("--resume: {e}"))?;
        let ck: Checkpoint = serde_json::from_str(&text)
            .into_diagnostic()
            .wrap_err_with(|| {
                format!(
                    "--resume: {} is not a checkpoint of this tool",
                    ckpt_path.display()
                )
            })?;
        if ck.fingerprint != fingerprint {
            return Err(miette!(
                help = if ctx.in_run {
                    "rerun `ftfof run` with --force to start the stages over"
                } else {
                    "rerun without --resume to start over"
                },
                "--resume: {} was written for other inputs or settings (profile, models, initial rows, NSGA-II parameters or seed differ)",
                ckpt_path.display()
            ));
        }
        say!(
            ctx,
            "resuming from generation {} of {generations}",
            ck.state.n_gen()
        );
        history = ck.history;
        hv = ck.fronts;
        ck.state
    } else {
        let t0 = Instant::now();
        let st = alg.initialize(&problem, seed).map_err(&eval_err)?;
        // Evaluating the initial population is one generation's work: announce a long run.
        let per_gen = t0.elapsed().as_secs_f64();
        let total = per_gen * generations.saturating_sub(1) as f64;
        if total > ANNOUNCE_AFTER_S {
            say!(
                ctx,
                "NSGA-II {pop} x {generations}: one generation takes {:.0} ms, so about {} in all (Ctrl-C writes a checkpoint; {} continues)",
                per_gen * 1e3,
                human_duration(total),
                if ctx.in_run {
                    "rerunning `ftfof run`"
                } else {
                    "--resume"
                }
            );
        }
        st
    };

    // The generations, observed: history and front snapshots, progress, checkpoints and the
    // cancellation token, each its own observer of `Nsga2::run`'s callback.
    let mut observers = Observers {
        history: History {
            rows: history,
            fronts: hv,
            hv_every,
            n_obj,
        },
        progress: ctx.progress("NSGA-II", generations as u64),
        checkpoint: CheckpointWriter {
            path: &ckpt_path,
            every: a.checkpoint_every.max(1),
            last_generation: generations,
            fingerprint: fingerprint.clone(),
        },
        cancel: ctx.cancel,
        error: None,
        interrupted: false,
    };
    if !a.resume {
        // The initial population is generation 1 (a resumed history has it already).
        observers.history.record(&state);
    }
    observers.progress.set_position(state.n_gen() as u64);
    alg.run(
        &problem,
        &mut state,
        Termination::NGen(generations),
        |st: &Nsga2State| observers.notify(st),
    )
    .map_err(&eval_err)?;
    observers.progress.finish();
    if let Some(e) = observers.error.take() {
        return Err(e);
    }
    if observers.interrupted {
        return Err(miette!(
            help = ctx.resume_help(),
            "interrupted at generation {} of {generations}; checkpoint written to {}",
            state.n_gen(),
            ckpt_path.display()
        ));
    }
    if state.is_exhausted() {
        // The last generation's checkpoint, so that a resumed run ends here too.
        observers.checkpoint.write(&state, &observers.history)?;
        say!(
            ctx,
            "the mating loop could not produce new offspring at generation {}; stopping",
            state.n_gen()
        );
    }
    let History {
        rows: mut history,
        fronts: hv,
        ..
    } = observers.history;
    let mut res = state.result();
    if !res.feasible {
        // No feasible row: the result is the least-violating rows, whose objectives are
        // reported, so they are scored now (their forces were skipped during the run).
        problem.score_every_row();
        let mut out = ftfof_moo::Evaluation::for_problem(&problem, res.x.rows());
        ftfof_moo::Problem::evaluate(&problem, &res.x, &mut out).map_err(|e| miette!("{e}"))?;
        res.f = out.f;
    }
    let (rows_evaluated, rows_skipped) = problem.skipped_rows();
    tracing::info!(
        rows_evaluated,
        rows_skipped,
        "NSGA-II: force models skipped for rows that break a constraint"
    );
    let elapsed = started.elapsed().as_secs_f64();
    // A front row without finite objectives is not a result: say why rows failed instead of
    // writing it (and letting the RHS fail on it without a cause).
    if let Some(r) = (0..res.f.rows()).find(|&r| res.f.row(r).iter().any(|v| !v.is_finite())) {
        return Err(miette!(
            help = "check the models (`ftfof train` output) and the profile's constraints",
            "no usable Pareto front: row {r} of the final population has non-finite objectives ({}); the first row that could not be scored: {}",
            res.f
                .row(r)
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            problem
                .first_error()
                .unwrap_or_else(|| "no error was recorded".into())
        ));
    }
    // The hypervolume history, on the final front's normalisation.
    let final_hv = if res.feasible {
        let (lo, range) = ftfof_moo::normalisation_bounds(&res.f);
        for (generation, rows) in &hv.fronts {
            if let (Some(v), Some(row)) = (
                ftfof_moo::normalised_hypervolume(rows, &lo, &range),
                history.iter_mut().find(|r| r[0] == generation.to_string()),
            ) {
                row[4] = num(v);
            }
        }
        let rows: Vec<Vec<f64>> = res.f.iter_rows().map(|r| r.to_vec()).collect();
        ftfof_moo::normalised_hypervolume(&rows, &lo, &range)
    } else {
        None
    };

    let mut header: Vec<String> = [
        "generation",
        "n_evals",
        "n_feasible",
        "front_size",
        "hypervolume",
    ]
    .map(String::from)
    .to_vec();
    header.extend(
        problem
            .objective_codes()
            .iter()
            .map(|c| format!("best_{c}")),
    );
    write_csv(&a.out.join("history.csv"), &header, &history)?;
    let [x, f, g, h] = sorted_front(&res.x, &res.f, &res.g, &res.h);
    write_pareto(&a.out.join("pareto.csv"), profile, &problem, &x, &f, &g, &h)?;
    let summary = OptimizeSummary {
        profile: profile.name.clone(),
        models: ftfof_optimize::ForceModel::describe(forces),
        population: pop,
        generations,
        seed,
        n_gen: res.n_gen,
        n_evals: res.n_evals,
        feasible: res.feasible,
        front_size: res.x.rows(),
        hypervolume: final_hv,
        objectives: problem.objective_codes(),
        warnings: res.warnings.iter().map(|w| format!("{w:?}")).collect(),
        fingerprint,
    };
    write_json(&a.out.join("optimize.json"), &summary)?;
    say!(
        ctx,
        "NSGA-II {pop} x {} generations: {} evaluations in {elapsed:.2} s; {} {} on the front",
        res.n_gen,
        res.n_evals,
        res.x.rows(),
        if res.feasible {
            "feasible trajectories"
        } else {
            "least-violating trajectory (no feasible one found)"
        }
    );
    for w in &summary.warnings {
        say!(ctx, "warning: {w}");
    }
    if rows_skipped > 0 {
        say!(
            ctx,
            "the force models were skipped for {rows_skipped} of {rows_evaluated} evaluated rows ({:.1} %), which break a constraint (constrained NSGA-II ranks them by their violation alone)",
            100.0 * rows_skipped as f64 / rows_evaluated.max(1) as f64
        );
    }
    let sel = write_selection(
        profile,
        &x,
        &f,
        &problem.objective_codes(),
        (profile.rhs_alpha, profile.rhs_beta),
        &a.out.join("selected.json"),
        Some(&a.out.join("pareto_star.svg")),
    )?;
    say_selection(
        ctx,
        &problem.objective_codes(),
        &sel,
        profile.rhs_alpha,
        profile.rhs_beta,
        x.rows(),
    );
    let unc = write_uncertainty(profile, &problem, forces, &x, &sel, &a.out)?;
    if forces.members() > 1 {
        let spreads: Vec<String> = unc
            .objectives
            .iter()
            .map(|o| format!("{} ± {}", o.code, num(o.spread)))
            .collect();
        say!(
            ctx,
            "ensemble of {} at the pick (mean ± spread): {}",
            forces.members(),
            spreads.join(", ")
        );
    }
    if let Some(d) = unc.data_distance_m {
        say!(
            ctx,
            "distance of the pick to the nearest training trajectory ({}): {:.3} mm RMS",
            unc.nearest_trial.as_deref().unwrap_or("?"),
            d * 1e3
        );
    }
    say!(ctx, "wrote {}", a.out.display());
    Ok(())
}

/// The surrogate pair(s) of a run and the files they came from.
pub struct LoadedModels {
    /// The force model (one member, or an ensemble).
    pub forces: SurrogateForces,
    /// Every model file, F_d members, F_p members, then the body members when the profile needs
    /// them (for fingerprints).
    pub files: Vec<PathBuf>,
    /// The training curves of the models folder, if it has them.
    pub curves: Option<TrainingCurves>,
    /// Where the curves are (or would be).
    pub curves_path: PathBuf,
    /// The curves of the trajectories that gave no valid measurement, if the folder has them.
    pub failures: Option<TrainingCurves>,
    /// The learned detachability classifier, if the folder has one (written by `train` when
    /// the data hold failures).
    pub detach: Option<ftfof_optimize::DetachClassifier>,
}

/// Loads `--models DIR` (every ensemble member listed there, and its training curves) or the
/// explicit `--fd`/`--fp` pair.
pub fn load_models(
    models: Option<&Path>,
    fd: Option<&Path>,
    fp: Option<&Path>,
    profile: &Profile,
    threads: usize,
) -> Result<LoadedModels> {
    let (fd_files, fp_files) = match (models, fd, fp) {
        (_, Some(fd), Some(fp)) => (vec![fd.to_path_buf()], vec![fp.to_path_buf()]),
        (Some(dir), fd, fp) => (
            match fd {
                Some(f) => vec![f.to_path_buf()],
                None => crate::train::ensemble_members(dir, "fd")?,
            },
            match fp {
                Some(f) => vec![f.to_path_buf()],
                None => crate::train::ensemble_members(dir, "fp")?,
            },
        ),
        _ => {
            return Err(miette!(
                "give --models DIR (with fd.safetensors and fp.safetensors), or both --fd and --fp"
            ));
        }
    };
    if fd_files.len() != fp_files.len() {
        return Err(miette!(
            help = "train both targets with the same --ensemble K",
            "the models folder has {} F_d member(s) but {} F_p member(s)",
            fd_files.len(),
            fp_files.len()
        ));
    }
    let fds = fd_files
        .iter()
        .map(|p| load_surrogate(p, "F_d"))
        .collect::<Result<Vec<_>>>()?;
    let fps = fp_files
        .iter()
        .map(|p| load_surrogate(p, "F_p"))
        .collect::<Result<Vec<_>>>()?;
    let mut forces =
        SurrogateForces::ensemble(fds, fps, profile.samples, threads).into_diagnostic()?;
    let curves_dir = models
        .map(Path::to_path_buf)
        .or_else(|| fd.and_then(Path::parent).map(Path::to_path_buf))
        .unwrap_or_default();
    // The body-acceleration model only when an objective needs it: the paper's objectives do not,
    // and a models folder without `fb` must keep working for them.
    let fb_files = if crate::train::needs_body_model(profile) {
        let files = crate::train::ensemble_members(&curves_dir, "fb")?;
        if let Some(missing) = files.iter().find(|f| !f.exists()) {
            return Err(miette!(
                help = "train it with `ftfof train --target all` (or `--target body`) on recordings with imu.csv; `ftfof run` does so when the profile lists f_b1 or f_b2",
                "the profile's objectives {} need the body-acceleration model, but {} does not exist",
                crate::train::body_codes(profile),
                missing.display()
            ));
        }
        if files.len() != fd_files.len() {
            return Err(miette!(
                help = "train every target with the same --ensemble K",
                "the models folder has {} F_d member(s) but {} body-acceleration member(s)",
                fd_files.len(),
                files.len()
            ));
        }
        let fbs = files
            .iter()
            .map(|p| load_surrogate(p, "body-acceleration (fb)"))
            .collect::<Result<Vec<_>>>()?;
        forces = forces.with_body(fbs, profile.samples).into_diagnostic()?;
        files
    } else {
        Vec::new()
    };
    // Curves files are optional: without them the guards are unavailable (checked below).
    let optional_curves = |name: &str, what: &str| -> Result<(PathBuf, Option<TrainingCurves>)> {
        let path = curves_dir.join(name);
        let curves = if path.exists() {
            Some(
                TrainingCurves::load(&path)
                    .map_err(|e| miette!("{what} curves {}: {e}", path.display()))?,
            )
        } else {
            None
        };
        Ok((path, curves))
    };
    let (curves_path, curves) = optional_curves(crate::train::TRAINING_CURVES_FILE, "training")?;
    let (failures_path, failures) = optional_curves(crate::train::FAILURE_CURVES_FILE, "failure")?;
    for (set, key) in [
        (
            profile.uncertainty.max_data_distance_m.is_some(),
            "max_data_distance_m",
        ),
        (
            profile.uncertainty.data_distance_objective,
            "data_distance_objective",
        ),
        // Only when asked for explicitly: by default the guard applies where the files exist.
        (
            profile.uncertainty.failure_guard == Some(true),
            "failure_guard",
        ),
    ] {
        if set && curves.is_none() {
            return Err(miette!(
                help = "retrain with this version of `ftfof train` (it writes the curves next to the models), or remove it from [uncertainty]",
                "the profile sets uncertainty.{key}, but {} does not exist",
                curves_path.display()
            ));
        }
    }
    let detach_path = curves_dir.join(crate::train::DETACH_CLASSIFIER_FILE);
    let detach = if detach_path.exists() {
        let text = ftfof_core::fileio::read_capped_to_string(
            &detach_path,
            ftfof_core::fileio::MAX_TEXT_BYTES,
            "a detachability classifier",
        )
        .map_err(|e| miette!("{}: {e}", detach_path.display()))?;
        let c: ftfof_optimize::DetachClassifier = serde_json::from_str(&text).map_err(|e| {
            miette!(
                "{}: not a detachability classifier: {e}",
                detach_path.display()
            )
        })?;
        c.validate()
            .map_err(|e| miette!("{}: {e}", detach_path.display()))?;
        Some(c)
    } else {
        None
    };
    let mut files = fd_files;
    files.extend(fp_files);
    if detach.is_some() {
        files.push(detach_path);
    }
    files.extend(fb_files);
    if curves.is_some() {
        files.push(curves_path.clone());
    }
    if failures.is_some() {
        files.push(failures_path);
    }
    Ok(LoadedModels {
        forces,
        files,
        curves,
        curves_path,
        failures,
        detach,
    })
}

// `selected.uncertainty.json` is the report's to read; the study writes it with the same types.
pub use ftfof_report::records::{ObjectiveSpread, PickUncertainty};

/// Writes `selected.uncertainty.json` and `selected.forces.csv` (per-step ensemble mean and
/// spread of F_d and F_p of the pick).
fn write_uncertainty(
    profile: &Profile,
    problem: &FtfofProblem<'_>,
    forces: &SurrogateForces,
    front: &Matrix,
    sel: &ftfof_optimize::Selection,
    out: &Path,
) -> Result<PickUncertainty> {
    use ftfof_core::FootCurve;
    use ftfof_optimize::ForceModel;
    let tr =
        ftfof_core::BezierTrajectory::new(sel.control_points, sel.durations).into_diagnostic()?;
    let samples = tr.sample(profile.samples).into_diagnostic()?;
    let mut series = ftfof_optimize::ForceSeries::default();
    forces.predict(&[&samples], &mut series).into_diagnostic()?;
    let n_obj = profile.objectives.len();
    let (mut row, mut mean, mut spread) = (vec![0.0; n_obj], vec![0.0; n_obj], vec![0.0; n_obj]);
    ftfof_optimize::objectives::ensemble_objective_values(
        profile,
        &tr,
        &samples,
        &series,
        0,
        &mut row,
        &mut mean,
        &mut spread,
    )
    .map_err(|e| miette!("objectives of the pick: {e}"))?;
    let kappa = profile.uncertainty.kappa;
    let [fd_mean, fd_spread, fp_mean, fp_spread] = series.mean_and_spread(0);
    // The body columns only with a body model, so the paper's study writes the same file.
    let body = series.body_mean_and_spread(0);
    let rows: Vec<Vec<String>> = (0..samples.len())
        .map(|k| {
            let mut r = vec![
                num(samples.t[k]),
                num(fd_mean[k]),
                num(fd_spread[k]),
                num(fp_mean[k]),
                num(fp_spread[k]),
            ];
            if let Some((m, s)) = &body {
                r.extend([num(m[k]), num(s[k])]);
            }
            r
        })
        .collect();
    let mut header: Vec<String> = [
        "t_s",
        "fd_mean_n",
        "fd_spread_n",
        "fp_mean_n",
        "fp_spread_n",
    ]
    .map(String::from)
    .to_vec();
    if body.is_some() {
        header.extend(["fb_mean_mps2".into(), "fb_spread_mps2".into()]);
    }
    write_csv(&out.join("selected.forces.csv"), &header, &rows)?;
    let nearest = problem.data_distance(&samples).into_diagnostic()?;
    let failure = problem.failure_distance(&samples).into_diagnostic()?;
    let mut front_d = Vec::new();
    if nearest.is_some() {
        for i in 0..front.rows() {
            let d = problem.decode_row(front.row(i)).into_diagnostic()?;
            let s = d.trajectory.sample(profile.samples).into_diagnostic()?;
            if let Some(n) = problem.data_distance(&s).into_diagnostic()? {
                front_d.push(n.rms_m);
            }
        }
        front_d.sort_by(f64::total_cmp);
    }
    let unc = PickUncertainty {
        members: forces.members(),
        kappa,
        objectives: profile
            .objectives
            .iter()
            .zip(mean.iter().zip(&spread))
            .map(|(o, (&m, &s))| ObjectiveSpread {
                code: o.code().to_string(),
                mean: m,
                spread: s,
                pessimistic: m + kappa * s,
            })
            .collect(),
        max_spread_detachment_n: fd_spread.iter().copied().fold(0.0, f64::max),
        max_spread_prepressure_n: fp_spread.iter().copied().fold(0.0, f64::max),
        data_distance_m: nearest.map(|n| n.rms_m),
        nearest_trial: nearest.and_then(|n| {
            problem
                .training_curves()
                .and_then(|c| c.id(n.index))
                .map(String::from)
        }),
        front_data_distance_m: (!front_d.is_empty()).then(|| {
            [
                front_d[0],
                front_d[front_d.len() / 2],
                front_d[front_d.len() - 1],
            ]
        }),
        max_data_distance_m: problem
            .data_guard_active()
            .then_some(profile.uncertainty.max_data_distance_m)
            .flatten(),
        failure_distance_m: failure.map(|n| n.rms_m),
        nearest_failure: failure.and_then(|n| {
            problem
                .failure_curves()
                .and_then(|c| c.id(n.index))
                .map(String::from)
        }),
        failures_known: problem.failure_curves().map_or(0, |c| c.len()),
        failure_guard: problem.failure_guard_active(),
        detach_probability: problem.detach_probability(&samples).into_diagnostic()?,
        min_detach_probability: problem
            .detach_guard_active()
            .then_some(profile.uncertainty.min_detach_probability),
    };
    write_json(&out.join("selected.uncertainty.json"), &unc)?;
    Ok(unc)
}

/// The settings of `ftfof select` (the RHS on a written Pareto front).
#[derive(Debug, Clone, PartialEq)]
pub struct SelectSettings {
    /// The Pareto front (pareto.csv of `ftfof optimize`).
    pub pareto: PathBuf,
    /// Redundancy factor α (default: the profile's).
    pub alpha: Option<f64>,
    /// Decay coefficient β (default: the profile's).
    pub beta: Option<f64>,
    /// Where to write the chosen trajectory (JSON).
    pub out: PathBuf,
}

/// Reads a front from a `pareto.csv` of `ftfof optimize`: the optimiser rows (the `u_…` columns
/// of the profile's free variables) and the objectives (columns named by their codes, priority
/// order). Every value must be a finite number; an empty front is an error.
pub(crate) fn read_pareto(path: &Path, profile: &Profile) -> Result<(Matrix, Matrix, Vec<String>)> {
    let mut rd = csv::Reader::from_path(path)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", path.display()))?;
    let headers = rd.headers().into_diagnostic()?.clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| miette!("{}: missing column `{name}`", path.display()))
    };
    let u_cols: Vec<usize> = profile
        .free_variables()
        .iter()
        .map(|&i| col(&format!("u_{}", DECISION_VARIABLE_NAMES[i])))
        .collect::<Result<_>>()?;
    // The profile's objectives, and the distance to data when the front was optimised with it.
    let mut codes: Vec<String> = profile
        .objectives
        .iter()
        .map(|o| o.code().to_string())
        .collect();
    if headers
        .iter()
        .any(|h| h == ftfof_optimize::DATA_DISTANCE_OBJECTIVE)
    {
        codes.push(ftfof_optimize::DATA_DISTANCE_OBJECTIVE.into());
    }
    let f_cols: Vec<usize> = codes.iter().map(|c| col(c)).collect::<Result<_>>()?;
    let (mut xs, mut fs) = (Vec::new(), Vec::new());
    for (line, rec) in rd.records().enumerate() {
        let rec = rec
            .into_diagnostic()
            .wrap_err_with(|| format!("{}: line {}", path.display(), line + 2))?;
        let parse = |c: usize| -> Result<f64> {
            let v: f64 = rec.get(c).unwrap_or("").parse().map_err(|_| {
                miette!(
                    "{}:{}: column `{}` is not a number",
                    path.display(),
                    line + 2,
                    &headers[c]
                )
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(miette!(
                    "{}:{}: column `{}` is {v}",
                    path.display(),
                    line + 2,
                    &headers[c]
                ))
            }
        };
        xs.push(
            u_cols
                .iter()
                .map(|&c| parse(c))
                .collect::<Result<Vec<_>>>()?,
        );
        fs.push(
            f_cols
                .iter()
                .map(|&c| parse(c))
                .collect::<Result<Vec<_>>>()?,
        );
    }
    if xs.is_empty() {
        return Err(miette!("{}: the front is empty", path.display()));
    }
    Ok((
        Matrix::from_rows(&xs).into_diagnostic()?,
        Matrix::from_rows(&fs).into_diagnostic()?,
        codes,
    ))
}

/// Refuses a front optimised for another profile: the profile named by the `optimize.json`
/// beside it, and the landing point P15 of its first row.
fn check_front_profile(path: &Path, profile: &Profile) -> Result<()> {
    let summary = path.with_file_name("optimize.json");
    let name = std::fs::read_to_string(&summary)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["profile"].as_str().map(str::to_string));
    if let Some(n) = &name
        && !n.eq_ignore_ascii_case(&profile.name)
    {
        return Err(miette!(
            help = format!("pass --profile for {n}, the profile it was optimised for"),
            "{}: the front was optimised for profile {n} (says {}), not for {}",
            path.display(),
            summary.display(),
            profile.name
        ));
    }
    let mut rd = csv::Reader::from_path(path)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", path.display()))?;
    let headers = rd.headers().into_diagnostic()?.clone();
    let cols: Option<Vec<usize>> = ["P15x_m", "P15y_m", "P15z_m"]
        .iter()
        .map(|c| headers.iter().position(|h| h == *c))
        .collect();
    if let (Some(cols), Some(Ok(rec))) = (cols, rd.records().next()) {
        let v: Option<Vec<f64>> = cols
            .iter()
            .map(|&c| rec.get(c).and_then(|t| t.parse().ok()))
            .collect();
        if let Some(v) = v {
            let landing = ftfof_core::Point3::new(v[0], v[1], v[2]);
            if landing.max_abs_diff(profile.landing) > 1e-9 {
                return Err(miette!(
                    help = "pass --profile for the profile the front was optimised for",
                    "{}: its trajectories land at P15 = ({}, {}, {}) m, not at {}'s P15 = ({}, {}, {}) m: the front was optimised for another profile",
                    path.display(),
                    v[0],
                    v[1],
                    v[2],
                    profile.name,
                    profile.landing.x,
                    profile.landing.y,
                    profile.landing.z
                ));
            }
        }
    }
    Ok(())
}

/// `ftfof select`: the RHS pick of a written front, as a trajectory file (and its star plot).
pub fn select(ctx: &Ctx<'_>, profile: &Profile, a: &SelectSettings) -> Result<()> {
    check_front_profile(&a.pareto, profile)?;
    let (x, f, codes) = read_pareto(&a.pareto, profile)?;
    let alpha = a.alpha.unwrap_or(profile.rhs_alpha);
    let beta = a.beta.unwrap_or(profile.rhs_beta);
    let svg = a.out.with_extension("svg");
    let sel = write_selection(profile, &x, &f, &codes, (alpha, beta), &a.out, Some(&svg))?;
    say_selection(ctx, &codes, &sel, alpha, beta, x.rows());
    say!(ctx, "wrote {}", a.out.display());
    Ok(())
}
