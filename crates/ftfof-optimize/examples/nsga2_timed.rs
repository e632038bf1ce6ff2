//! The paper's NSGA-II over a trained model pair with the time split into evaluation (decode,
//! sample, constraints, both GRU forwards, objectives) and optimizer overhead (everything else),
//! the same split `bench/compare/nsga2_pymoo.py` measures for pymoo:
//!
//! `cargo run --release -p ftfof-optimize --example nsga2_timed MODELS OUT_DIR [POP GENS SEED THREADS]`
//!
//! Defaults: 200, 2000, 1, 2. Writes `OUT_DIR/pareto.csv` (unit-cube rows `u0..u11` of the final
//! front, then the objectives) and prints a JSON line with `wall_s`, `eval_s`, `optimizer_s`.

use ftfof_model::surrogate::Surrogate;
use ftfof_moo::{EvalError, Evaluation, Matrix, NoCallback, Nsga2, Problem, Termination};
use ftfof_optimize::{FtfofProblem, SurrogateForces};
use ftfof_profile::builtin;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

/// A problem that times its batched evaluations.
struct Timed<'a, P: Problem> {
    inner: &'a P,
    eval_s: Mutex<f64>,
}

impl<P: Problem> Problem for Timed<'_, P> {
    fn n_var(&self) -> usize {
        self.inner.n_var()
    }
    fn n_obj(&self) -> usize {
        self.inner.n_obj()
    }
    fn n_ieq_constr(&self) -> usize {
        self.inner.n_ieq_constr()
    }
    fn n_eq_constr(&self) -> usize {
        self.inner.n_eq_constr()
    }
    fn xl(&self) -> Vec<f64> {
        self.inner.xl()
    }
    fn xu(&self) -> Vec<f64> {
        self.inner.xu()
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        let t0 = Instant::now();
        let r = self.inner.evaluate(x, out);
        *self.eval_s.lock().expect("timer") += t0.elapsed().as_secs_f64();
        r
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: nsga2_timed MODELS OUT_DIR [POP GENS SEED THREADS]");
        std::process::exit(2);
    }
    let num = |i: usize, d: usize| args.get(i).map_or(d, |s| s.parse().expect("a number"));
    let (pop, gens, seed, threads) = (num(2, 200), num(3, 2000), num(4, 1), num(5, 2));
    let models = PathBuf::from(&args[0]);
    let out_dir = PathBuf::from(&args[1]);
    let profile = builtin("mst-m3f").expect("built-in profile");
    let fd = Surrogate::load(&models.join("fd.safetensors")).expect("load fd");
    let fp = Surrogate::load(&models.join("fp.safetensors")).expect("load fp");
    let forces = SurrogateForces::new(fd, fp, profile.samples, threads).expect("model pair");
    let problem = FtfofProblem::new(&profile, &forces)
        .expect("problem")
        .with_threads(threads);
    let timed = Timed {
        inner: &problem,
        eval_s: Mutex::new(0.0),
    };
    // Nsga2::new() is pymoo's NSGA2 defaults: SBX eta 15 p 0.9, PM eta 20, duplicate elimination.
    let alg = Nsga2::new().with_pop_size(pop);
    let t0 = Instant::now();
    let res = ftfof_moo::minimize(
        &timed,
        &alg,
        Termination::NGen(gens),
        seed as u64,
        NoCallback,
    )
    .expect("NSGA-II");
    let wall = t0.elapsed().as_secs_f64();
    let eval = *timed.eval_s.lock().expect("timer");
    std::fs::create_dir_all(&out_dir).expect("create OUT_DIR");
    let mut csv = (0..12)
        .map(|i| format!("u{i}"))
        .collect::<Vec<_>>()
        .join(",");
    csv.push_str(",f_s1,f_s3,f_s7,f_s2,f_s5\n");
    for i in 0..res.x.rows() {
        let vals: Vec<String> = res
            .x
            .row(i)
            .iter()
            .chain(res.f.row(i))
            .map(|v| format!("{v:.17e}"))
            .collect();
        let _ = writeln!(csv, "{}", vals.join(","));
    }
    std::fs::write(out_dir.join("pareto.csv"), csv).expect("write pareto.csv");
    println!(
        "{{\"wall_s\": {wall}, \"eval_s\": {eval}, \"optimizer_s\": {}, \"rows_evaluated\": {}, \"generations\": {gens}, \"population\": {pop}, \"front_size\": {}, \"feasible\": {}, \"threads\": {threads}}}",
        wall - eval,
        res.n_evals,
        res.x.rows(),
        res.feasible
    );
}
