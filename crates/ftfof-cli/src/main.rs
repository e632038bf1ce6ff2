//! `ftfof`: the command-line front end of the FTFOF pipeline. This crate owns the flags, the
//! terminal (progress bars, `--quiet`, `--json`), signals and the rendering of errors; the study
//! and its stages are `ftfof-study`, the work below it the library crates.

mod acquire;
mod calibrate;
mod commands;
mod compare;
mod interrupt;
mod kinematics;
mod optimize;
mod refine;
mod report;
mod run;
mod terminal;
mod train;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// FTFOF: foot trajectory and force optimisation for dry-adhesion legged wall-climbing robots.
#[derive(Debug, Parser)]
#[command(name = "ftfof", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the whole pipeline on a profile (default: the built-in MST-M3F).
    #[command(
        after_help = "Exit status: 0 when every stage is done (or not applicable); 1 when a stage failed (the manifest records it as \"failed\" with its error and report.html says so at the top), when the run was interrupted, or on any other error; 3 when every stage is done but the pick gave no valid measurement on the platform (did not detach completely, photo switch not fired, or foot low when the plate arrived): the run ends with a warning naming the cause, the manifest lists it under \"warnings\" and report.html says it at the top."
    )]
    Run(run::RunArgs),
    /// Draw the climbable trajectory set of a profile.
    Sample(commands::SampleArgs),
    /// Check one trajectory (a decision vector) against a profile and sample it.
    #[command(
        after_help = "Exit status: 0 feasible (every curve constraint met); 2 NOT feasible; 1 error (the input could not be checked)."
    )]
    Evaluate(commands::EvaluateArgs),
    /// Sample the baseline trajectories and check them against a profile's constraints.
    Baselines(commands::BaselinesArgs),
    /// P_pl and V_pl from the profile's leg (forward kinematics and Jacobian over the joint box).
    Limits(kinematics::LimitsArgs),
    /// A trajectory at the controller rate: trajectory.csv (Cartesian + joints) and joint_trajectory.json (ROS 2).
    Export(kinematics::ExportArgs),
    /// Train the F_d and F_p surrogate models (GRU + DILATE) on a data set.
    Train(train::TrainArgs),
    /// Run the optimum and the baselines on the platform: the paper's Table 2.
    Compare(compare::CompareArgs),
    /// NSGA-II over the surrogate models: the Pareto front of the profile's objectives.
    Optimize(optimize::OptimizeArgs),
    /// Choose one trajectory from a Pareto front with the redundancy hierarchical strategy.
    Select(optimize::SelectArgs),
    /// Closed-loop refinement of a run: run diverse front candidates on the platform, retrain
    /// (warm start), re-optimise, repeat; per-round measured figures against one-shot FTFOF.
    Refine(refine::RefineArgs),
    /// Run a trajectory set (and baselines) through the virtual platform into a data set.
    Acquire(acquire::AcquireArgs),
    /// Fit named [platform] parameters of the virtual platform to recordings (real or virtual).
    Calibrate(calibrate::CalibrateArgs),
    /// Validate recordings (real or virtual) and derive the F_d / F_p series for the models.
    Import(acquire::ImportArgs),
    /// Build the run folder's self-contained report.html (figures, tables, configuration).
    Report(report::ReportArgs),
    /// List, show or check robot profiles.
    #[command(subcommand)]
    Profile(ProfileCommand),
}

#[derive(Debug, Subcommand)]
enum ProfileCommand {
    /// List the built-in profiles.
    List,
    /// Print a built-in profile's TOML (a starting point for your own robot).
    Show {
        /// Built-in profile name.
        name: String,
    },
    /// Validate a profile (built-in name or file) and print what it resolves to.
    Check {
        /// Built-in profile name or path to a TOML file.
        profile: String,
    },
}

/// Where outputs go when the user gives no directory.
pub(crate) fn default_out(kind: &str, profile: &str, seed: u64) -> PathBuf {
    PathBuf::from("runs").join(format!(
        "{}-{kind}-seed{seed}",
        profile.to_ascii_lowercase()
    ))
}

/// Logs go to stderr through `tracing`, filtered by `RUST_LOG` (e.g. `RUST_LOG=ftfof=debug`);
/// nothing is logged by default. Colours only on a terminal.
fn init_logging() {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("off"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

fn main() -> miette::Result<()> {
    init_logging();
    interrupt::install();
    ftfof_model::gru::gemm_request().map_err(|e| {
        miette::miette!(
            help = "unset it, or set it to `portable` to force the matrixmultiply GEMM path",
            "{e}"
        )
    })?;
    let cli = Cli::parse();
    match cli.command {
        Command::Run(a) => match run::run(a)? {
            ftfof_study::RunOutcome::Done => Ok(()),
            ftfof_study::RunOutcome::PickInvalid => {
                use std::io::Write;
                let _ = std::io::stdout().flush();
                std::process::exit(ftfof_study::EXIT_PICK_INVALID)
            }
        },
        Command::Sample(a) => commands::sample(a),
        Command::Evaluate(a) => {
            if commands::evaluate(a)? {
                Ok(())
            } else {
                use std::io::Write;
                let _ = std::io::stdout().flush();
                std::process::exit(2)
            }
        }
        Command::Baselines(a) => commands::baselines(a),
        Command::Limits(a) => kinematics::limits(a),
        Command::Export(a) => kinematics::export(a),
        Command::Train(a) => train::train(a),
        Command::Compare(a) => compare::compare(a),
        Command::Optimize(a) => optimize::optimize(a),
        Command::Select(a) => optimize::select_cmd(a),
        Command::Refine(a) => refine::refine(a),
        Command::Acquire(a) => acquire::acquire(a),
        Command::Import(a) => acquire::import(a),
        Command::Calibrate(a) => calibrate::calibrate(a),
        Command::Report(a) => report::report(a),
        Command::Profile(ProfileCommand::List) => commands::profile_list(),
        Command::Profile(ProfileCommand::Show { name }) => commands::profile_show(&name),
        Command::Profile(ProfileCommand::Check { profile }) => commands::profile_check(&profile),
    }
}
