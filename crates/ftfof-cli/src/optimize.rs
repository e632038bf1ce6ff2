//! `ftfof optimize` (NSGA-II over the surrogate models) and `ftfof select` (the redundancy
//! hierarchical strategy on the Pareto front).

use crate::commands::load_profile;
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::progress;
use clap::Args;
use ftfof_core::DECISION_VARIABLE_NAMES;
use ftfof_model::surrogate::Surrogate;
use ftfof_moo::{Matrix, Nsga2, Nsga2Params, Nsga2State, Sampling};
use ftfof_optimize::{FtfofProblem, SurrogateForces, select};
use ftfof_profile::Profile;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `ftfof optimize`.
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// The F_d (detachment force) model: a .safetensors file with its .json sidecar.
    #[arg(long)]
    pub fd: PathBuf,
    /// The F_p (pre-pressure) model: a .safetensors file with its .json sidecar.
    #[arg(long)]
    pub fp: PathBuf,
    /// Population size (default: the profile's, the paper's 200).
    #[arg(long)]
    pub pop: Option<usize>,
    /// Generations, counted as pymoo's n_gen (default: the profile's, the paper's 2000).
    #[arg(long)]
    pub generations: Option<usize>,
    /// Seed (default: the profile's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Threads for the model forward pass.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Start from the rows of a climbable set (trajectories.csv of `ftfof sample`).
    #[arg(long)]
    pub initial: Option<PathBuf>,
    /// Output folder (pareto.csv, history.csv, optimize.json, checkpoint.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from out/checkpoint.json (it must come from the same inputs and settings).
    #[arg(long)]
    pub resume: bool,
    /// Write a checkpoint every this many generations.
    #[arg(long, default_value_t = 50)]
    pub checkpoint_every: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Serialize, Deserialize)]
struct Checkpoint {
    fingerprint: String,
    state: Nsga2State,
}

#[derive(Serialize)]
struct OptimizeSummary {
    profile: String,
    models: String,
    population: usize,
    generations: usize,
    seed: u64,
    n_gen: usize,
    n_evals: usize,
    feasible: bool,
    front_size: usize,
    wall_time_s: f64,
    evaluations_per_second: f64,
    objectives: Vec<String>,
    warnings: Vec<String>,
    fingerprint: String,
}

fn file_bytes(p: &Path) -> Result<Vec<u8>> {
    std::fs::read(p)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", p.display()))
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
    Matrix::from_rows(&rows).map_err(|e| miette!("{e}"))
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
    header.extend(profile.objectives.iter().map(|o| o.code().to_string()));
    header.extend(
        profile
            .constraints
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
    // Rows sorted by objectives (lexicographic in priority order), so the file does not depend
    // on the population's internal order.
    let mut order: Vec<usize> = (0..x.rows()).collect();
    order.sort_by(|&a, &b| {
        f.row(a)
            .iter()
            .zip(f.row(b))
            .map(|(p, q)| p.total_cmp(q))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut rows = Vec::with_capacity(order.len());
    for (k, &i) in order.iter().enumerate() {
        let d = problem.decode_row(x.row(i)).map_err(|e| miette!("{e}"))?;
        let mut r = vec![k.to_string()];
        r.extend(x.row(i).iter().map(|v| num(*v)));
        r.extend(d.decision.0.iter().map(|v| num(*v)));
        r.extend(f.row(i).iter().map(|v| num(*v)));
        r.extend(g.row(i).iter().map(|v| num(*v)));
        r.extend(h.row(i).iter().map(|v| num(*v)));
        rows.push(r);
    }
    write_csv(path, &header, &rows)
}

/// `ftfof optimize`.
pub fn optimize(a: OptimizeArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let pop = a.pop.unwrap_or(profile.optimizer.population);
    let generations = a.generations.unwrap_or(profile.optimizer.generations);
    let seed = a.seed.unwrap_or(profile.optimizer.seed);
    if pop < 4 || generations < 1 {
        return Err(miette!(
            "--pop must be at least 4 and --generations at least 1"
        ));
    }
    let fd = load_surrogate(&a.fd, "F_d")?;
    let fp = load_surrogate(&a.fp, "F_p")?;
    let forces =
        SurrogateForces::new(fd, fp, profile.samples, a.threads).map_err(|e| miette!("{e}"))?;
    let problem = FtfofProblem::new(&profile, &forces).map_err(|e| miette!("{e}"))?;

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
    for part in [
        profile.source_text.as_bytes(),
        &file_bytes(&a.fd)?,
        &file_bytes(&a.fp)?,
        initial.as_deref().unwrap_or(b""),
    ] {
        hasher.update((part.len() as u64).to_le_bytes());
        hasher.update(part);
    }
    hasher.update(serde_json::to_vec(&params).into_diagnostic()?);
    hasher.update(seed.to_le_bytes());
    let fingerprint: String = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();

    std::fs::create_dir_all(&a.out)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", a.out.display()))?;
    let ckpt_path = a.out.join("checkpoint.json");
    let history_path = a.out.join("history.csv");
    let started = Instant::now();
    let mut history: Vec<Vec<String>> = Vec::new();
    let mut state = if a.resume {
        let text = std::fs::read_to_string(&ckpt_path)
            .into_diagnostic()
            .wrap_err_with(|| format!("--resume: cannot read {}", ckpt_path.display()))?;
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
                help = "rerun without --resume to start over",
                "--resume: {} was written for other inputs or settings (profile, models, initial rows, NSGA-II parameters or seed differ)",
                ckpt_path.display()
            ));
        }
        if let Ok(text) = std::fs::read_to_string(&history_path) {
            // Keep the history of the generations the checkpoint covers.
            history = text
                .lines()
                .skip(1)
                .map(|l| l.split(',').map(String::from).collect::<Vec<_>>())
                .filter(|r| {
                    r.first()
                        .and_then(|g| g.parse::<usize>().ok())
                        .is_some_and(|g| g <= ck.state.n_gen())
                })
                .collect();
        }
        println!(
            "resuming from generation {} of {generations}",
            ck.state.n_gen()
        );
        ck.state
    } else {
        alg.initialize(&problem, seed).map_err(|e| miette!("{e}"))?
    };

    let pb = progress::bar(generations as u64, "NSGA-II", a.quiet);
    let n_obj = profile.objectives.len();
    let record = |st: &Nsga2State, history: &mut Vec<Vec<String>>| {
        let popn = st.pop();
        let feas: Vec<usize> = (0..popn.len()).filter(|&i| popn.cv()[i] <= 0.0).collect();
        let mut row = vec![
            st.n_gen().to_string(),
            st.n_evals().to_string(),
            feas.len().to_string(),
        ];
        for k in 0..n_obj {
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
        history.push(row);
    };
    if history.is_empty() || !a.resume {
        history.clear();
        record(&state, &mut history);
    }
    pb.set_position(state.n_gen() as u64);
    while state.n_gen() < generations {
        let more = alg.step(&problem, &mut state).map_err(|e| miette!("{e}"))?;
        record(&state, &mut history);
        pb.set_position(state.n_gen() as u64);
        if state.n_gen() % a.checkpoint_every.max(1) == 0 || state.n_gen() == generations || !more {
            let ck = Checkpoint {
                fingerprint: fingerprint.clone(),
                state: state.clone(),
            };
            write_atomic(&ckpt_path, &serde_json::to_vec(&ck).into_diagnostic()?)?;
        }
        if !more {
            println!(
                "the mating loop could not produce new offspring at generation {}; stopping",
                state.n_gen()
            );
            break;
        }
    }
    pb.finish_and_clear();
    let res = state.result();
    let elapsed = started.elapsed().as_secs_f64();

    let mut header: Vec<String> = vec!["generation".into(), "n_evals".into(), "n_feasible".into()];
    header.extend(
        profile
            .objectives
            .iter()
            .map(|o| format!("best_{}", o.code())),
    );
    write_csv(&history_path, &header, &history)?;
    write_pareto(
        &a.out.join("pareto.csv"),
        &profile,
        &problem,
        &res.x,
        &res.f,
        &res.g,
        &res.h,
    )?;
    let summary = OptimizeSummary {
        profile: profile.name.clone(),
        models: ftfof_optimize::ForceModel::describe(&forces),
        population: pop,
        generations,
        seed,
        n_gen: res.n_gen,
        n_evals: res.n_evals,
        feasible: res.feasible,
        front_size: res.x.rows(),
        wall_time_s: elapsed,
        evaluations_per_second: res.n_evals as f64 / elapsed.max(1e-9),
        objectives: profile
            .objectives
            .iter()
            .map(|o| o.code().to_string())
            .collect(),
        warnings: res.warnings.iter().map(|w| format!("{w:?}")).collect(),
        fingerprint,
    };
    write_json(&a.out.join("optimize.json"), &summary)?;
    println!(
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
        println!("warning: {w}");
    }
    println!("wrote {}", a.out.join("pareto.csv").display());
    Ok(())
}

/// Arguments of `ftfof select`.
#[derive(Debug, Args)]
pub struct SelectArgs {
    /// Built-in profile name or path to a TOML profile (the one the front was optimised for).
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// The Pareto front (pareto.csv of `ftfof optimize`).
    #[arg(long)]
    pub pareto: PathBuf,
    /// Redundancy factor α (default: the profile's).
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Decay coefficient β (default: the profile's).
    #[arg(long)]
    pub beta: Option<f64>,
    /// Where to write the chosen trajectory (JSON).
    #[arg(long)]
    pub out: PathBuf,
}

/// A tiny force model that is never called: `select` only decodes rows.
struct NoForces;

impl ftfof_optimize::ForceModel for NoForces {
    fn describe(&self) -> String {
        "none".into()
    }
    fn predict(
        &self,
        _: &[&ftfof_core::Samples],
        _: &mut ftfof_optimize::ForceSeries,
    ) -> std::result::Result<(), ftfof_optimize::OptimizeError> {
        Err(ftfof_optimize::OptimizeError::Invalid(
            "select does not evaluate forces".into(),
        ))
    }
}

/// `ftfof select`.
pub fn select_cmd(a: SelectArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let problem = FtfofProblem::new(&profile, &NoForces).map_err(|e| miette!("{e}"))?;
    let path = &a.pareto;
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
    let u_cols: Vec<usize> = problem
        .free_variables()
        .iter()
        .map(|&i| col(&format!("u_{}", DECISION_VARIABLE_NAMES[i])))
        .collect::<Result<_>>()?;
    let f_cols: Vec<usize> = profile
        .objectives
        .iter()
        .map(|o| col(o.code()))
        .collect::<Result<_>>()?;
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
    let x = Matrix::from_rows(&xs).map_err(|e| miette!("{e}"))?;
    let f = Matrix::from_rows(&fs).map_err(|e| miette!("{e}"))?;
    let alpha = a.alpha.unwrap_or(profile.rhs_alpha);
    let beta = a.beta.unwrap_or(profile.rhs_beta);
    let sel = select(&problem, &x, &f, alpha, beta).map_err(|e| miette!("{e}"))?;
    write_json(&a.out, &sel)?;
    println!(
        "redundancy hierarchical strategy (alpha = {alpha}, beta = {beta}) on {} rows:",
        x.rows()
    );
    for l in &sel.rhs.levels {
        println!(
            "  level {} on {}: V_mi = {:.6}, V_ma = {:.6}, V_r = {:.6} (alpha {:.4}); kept {}, removed {}",
            l.level,
            profile.objectives[l.column].code(),
            l.v_mi,
            l.v_ma,
            l.v_r,
            l.alpha,
            l.kept.len(),
            l.removed.len()
        );
    }
    println!(
        "chosen row {} ({:?}): objectives {:?}",
        sel.row, sel.rhs.stop, sel.objectives
    );
    println!(
        "decision vector (mm): {}",
        sel.decision
            .0
            .iter()
            .map(|v| format!("{:.2}", v * 1e3))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("wrote {}", a.out.display());
    Ok(())
}
