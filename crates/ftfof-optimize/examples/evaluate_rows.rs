//! Evaluates given unit-cube rows of the MST-M3F FTFOF problem with a trained model pair and
//! prints objectives and constraints, so that another implementation of the same problem (the
//! Python one in `bench/compare/`) can be checked against this crate's:
//!
//! `cargo run --release -p ftfof-optimize --example evaluate_rows MODELS IN.csv OUT.csv`
//!
//! `IN.csv`: one row per individual, 12 comma-separated unit-cube coordinates (paper order), no
//! header. `OUT.csv`: a header, then per row the objectives (priority order), the inequality
//! constraints and the equality constraint, printed with 17 significant digits.

use ftfof_model::surrogate::Surrogate;
use ftfof_moo::{Evaluation, Matrix, Problem};
use ftfof_optimize::{FtfofProblem, SurrogateForces};
use ftfof_profile::builtin;
use std::fmt::Write as _;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [models, input, output] = args.as_slice() else {
        eprintln!("usage: evaluate_rows MODELS IN.csv OUT.csv");
        std::process::exit(2);
    };
    let models = PathBuf::from(models);
    let profile = builtin("mst-m3f").expect("built-in profile");
    let fd = Surrogate::load(&models.join("fd.safetensors")).expect("load fd");
    let fp = Surrogate::load(&models.join("fp.safetensors")).expect("load fp");
    let forces = SurrogateForces::new(fd, fp, profile.samples, 1).expect("model pair");
    let problem = FtfofProblem::new(&profile, &forces).expect("problem");
    let text = std::fs::read_to_string(input).expect("read IN.csv");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().expect("a number"))
                .collect()
        })
        .collect();
    let x = Matrix::from_rows(&rows).expect("rows of equal length");
    let mut ev = Evaluation::for_problem(&problem, rows.len());
    problem.evaluate(&x, &mut ev).expect("evaluate");
    let mut names: Vec<String> = profile
        .objectives
        .iter()
        .map(|o| o.code().to_string())
        .collect();
    names.extend(profile.constraints.names());
    let mut out = names.join(",");
    out.push('\n');
    for i in 0..rows.len() {
        let vals: Vec<String> =
            ev.f.row(i)
                .iter()
                .chain(ev.g.row(i))
                .chain(ev.h.row(i))
                .map(|v| format!("{v:.17e}"))
                .collect();
        let _ = writeln!(out, "{}", vals.join(","));
    }
    std::fs::write(output, out).expect("write OUT.csv");
    println!("{} rows evaluated into {output}", rows.len());
}
