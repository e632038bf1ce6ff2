//! NSGA-II as pymoo 0.6.2 runs it, with batched offspring-only evaluation, a per-generation
//! callback and serialisable state for checkpoint and resume.

use std::fmt;

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{MooError, Result, param_err};
use crate::matrix::Matrix;
use crate::nds::{Dominance, crowding_of, dominance, fronts_of};
use crate::operators::{
    Pm, Sbx, concatenated_permutations, float_random_sampling, pm_mutate, random_permutation,
    sbx_mating, unique_rows,
};
use crate::problem::{Bounds, Evaluation, Problem, cv_of};

/// A repair hook, pymoo's `Repair._do(problem, X)`: it may change the rows of `x` in place
/// (keeping them inside the bounds). It runs on the initial sample and on every batch of
/// offspring after mutation, before duplicate elimination.
pub trait Repair {
    /// Repairs every row of `x` (`rows × n_var`).
    fn repair(&self, x: &mut Matrix);
}

impl<F: Fn(&mut Matrix)> Repair for F {
    fn repair(&self, x: &mut Matrix) {
        self(x)
    }
}

/// Where the initial population comes from.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Sampling {
    /// pymoo's `FloatRandomSampling`: `pop_size` uniform rows in the box.
    #[default]
    Random,
    /// User-supplied rows (pymoo's `sampling=<ndarray>`). They go through the repair and
    /// duplicate elimination like a random sample, and the first population is as large as the
    /// matrix (`pop_size` applies from the first survival on). Rows must lie within the bounds.
    Rows(Matrix),
}

/// Tunable parameters of [`Nsga2`]; the defaults are pymoo's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Params {
    /// Population size (pymoo default 100; the FTFOF paper uses 200).
    pub pop_size: usize,
    /// Offspring per generation; `None` means `pop_size`.
    pub n_offsprings: Option<usize>,
    /// Crossover parameters.
    pub sbx: Sbx,
    /// Mutation parameters.
    pub pm: Pm,
    /// Whether duplicates (in decision space) are eliminated (pymoo default `true`).
    pub eliminate_duplicates: bool,
    /// Euclidean distance at or below which two rows are duplicates (pymoo: 1e-16).
    pub dedup_epsilon: f64,
    /// Maximum iterations of the mating loop per generation (pymoo: 100).
    pub n_max_mating_iterations: usize,
}

impl Default for Nsga2Params {
    fn default() -> Self {
        Self {
            pop_size: 100,
            n_offsprings: None,
            sbx: Sbx::default(),
            pm: Pm::default(),
            eliminate_duplicates: true,
            dedup_epsilon: 1e-16,
            n_max_mating_iterations: 100,
        }
    }
}

impl Nsga2Params {
    /// Checks every parameter; errors name the offending field.
    pub fn validate(&self) -> Result<()> {
        if self.pop_size == 0 {
            return Err(param_err("pop_size", 0, "must be >= 1"));
        }
        if self.n_offsprings == Some(0) {
            return Err(param_err("n_offsprings", 0, "must be >= 1"));
        }
        if self.n_max_mating_iterations == 0 {
            return Err(param_err("n_max_mating_iterations", 0, "must be >= 1"));
        }
        if self.dedup_epsilon.is_nan() || self.dedup_epsilon < 0.0 {
            return Err(param_err(
                "dedup_epsilon",
                self.dedup_epsilon,
                "must be >= 0",
            ));
        }
        self.sbx.validate()?;
        self.pm.validate()
    }

    fn n_off(&self) -> usize {
        self.n_offsprings.unwrap_or(self.pop_size)
    }
}

/// When to stop, as pymoo's `("n_gen", G)` and `("n_evals", E)` terminations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Termination {
    /// Stop once `n_gen` generations exist; the initial population is generation 1, so there
    /// are `pop + (G − 1)·n_offsprings` evaluations.
    NGen(usize),
    /// Stop after the first generation at which at least this many rows have been evaluated.
    NEvals(usize),
}

impl Termination {
    fn validate(&self) -> Result<()> {
        match *self {
            Termination::NGen(0) => Err(param_err("termination n_gen", 0, "must be >= 1")),
            Termination::NEvals(0) => Err(param_err("termination n_evals", 0, "must be >= 1")),
            _ => Ok(()),
        }
    }

    /// `true` when `state` has reached this termination.
    pub fn is_met(&self, state: &Nsga2State) -> bool {
        match *self {
            Termination::NGen(g) => state.n_gen >= g,
            Termination::NEvals(e) => state.n_evals >= e,
        }
    }
}

/// What a [`Callback`] asks the optimiser to do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop now; the result is taken from the current population.
    Stop,
}

/// Called after every generation, including the initial population (generation 1), like
/// pymoo's `Callback.notify(algorithm)`. The state gives the generation index, the population's
/// X/F/G/H/CV/rank, the evaluation count and any warnings.
pub trait Callback {
    /// Observes the state after a generation; return [`Control::Stop`] to stop early.
    fn notify(&mut self, state: &Nsga2State) -> Control;
}

impl<F: FnMut(&Nsga2State) -> Control> Callback for F {
    fn notify(&mut self, state: &Nsga2State) -> Control {
        self(state)
    }
}

/// A callback that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCallback;

impl Callback for NoCallback {
    fn notify(&mut self, _state: &Nsga2State) -> Control {
        Control::Continue
    }
}

/// Something unusual that happened during a run; the run went on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Warning {
    /// Rows whose objectives were not finite or whose constraints were NaN (including values the
    /// problem left unset). They were given `CV = +inf`, i.e. treated as infeasible.
    InvalidEvaluations {
        /// Generation being produced.
        n_gen: usize,
        /// How many rows were invalid.
        rows: usize,
    },
    /// The mating loop could not produce the wanted number of unique offspring.
    FewerOffspring {
        /// Generation being produced.
        n_gen: usize,
        /// Unique offspring produced.
        produced: usize,
        /// Offspring wanted.
        wanted: usize,
    },
    /// The mating loop produced no unique offspring; the run terminated (as pymoo does).
    NoOffspring {
        /// Generation that could not be produced.
        n_gen: usize,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::InvalidEvaluations { n_gen, rows } => write!(
                f,
                "generation {n_gen}: {rows} row(s) had non-finite objectives or NaN constraints; treated as infeasible"
            ),
            Warning::FewerOffspring {
                n_gen,
                produced,
                wanted,
            } => write!(
                f,
                "generation {n_gen}: mating produced only {produced} of {wanted} unique offspring"
            ),
            Warning::NoOffspring { n_gen } => write!(
                f,
                "generation {n_gen}: mating produced no unique offspring; terminated"
            ),
        }
    }
}

/// An evaluated population: decision vectors, objectives, constraints, constraint violation and
/// the rank and crowding distance assigned by the last survival.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Population {
    x: Matrix,
    f: Matrix,
    g: Matrix,
    h: Matrix,
    #[serde(with = "crate::lossless::vec")]
    cv: Vec<f64>,
    rank: Vec<Option<usize>>,
    #[serde(with = "crate::lossless::vec")]
    crowding: Vec<f64>,
}

impl Population {
    /// Number of individuals.
    pub fn len(&self) -> usize {
        self.x.rows()
    }
    /// `true` if there are no individuals.
    pub fn is_empty(&self) -> bool {
        self.x.rows() == 0
    }
    /// Decision vectors, `len × n_var`.
    pub fn x(&self) -> &Matrix {
        &self.x
    }
    /// Objectives, `len × n_obj`.
    pub fn f(&self) -> &Matrix {
        &self.f
    }
    /// Inequality constraints, `len × n_ieq_constr`.
    pub fn g(&self) -> &Matrix {
        &self.g
    }
    /// Equality constraints, `len × n_eq_constr`.
    pub fn h(&self) -> &Matrix {
        &self.h
    }
    /// Constraint violation per individual (`+inf` for invalid evaluations).
    pub fn cv(&self) -> &[f64] {
        &self.cv
    }
    /// Non-domination rank among the feasible individuals (0 = first front); `None` for
    /// infeasible individuals, which pymoo's survival does not rank.
    pub fn rank(&self) -> &[Option<usize>] {
        &self.rank
    }
    /// Crowding distance within the individual's front; NaN where `rank` is `None`.
    pub fn crowding(&self) -> &[f64] {
        &self.crowding
    }
    /// Number of feasible individuals (`CV ≤ 0`).
    pub fn n_feasible(&self) -> usize {
        self.cv.iter().filter(|&&c| c <= 0.0).count()
    }

    /// Checks that all parts describe the same individuals with the given sizes (used on
    /// deserialised checkpoints).
    fn validate(&self, dims: (usize, usize, usize, usize)) -> Result<()> {
        let n = self.x.rows();
        self.x.expect_shape("checkpoint population X", n, dims.0)?;
        self.f.expect_shape("checkpoint population F", n, dims.1)?;
        self.g.expect_shape("checkpoint population G", n, dims.2)?;
        self.h.expect_shape("checkpoint population H", n, dims.3)?;
        for (what, len) in [
            ("checkpoint population CV", self.cv.len()),
            ("checkpoint population rank", self.rank.len()),
            ("checkpoint population crowding", self.crowding.len()),
        ] {
            if len != n {
                return Err(crate::error::shape_err(
                    what,
                    format!("{n} values"),
                    format!("{len} values"),
                ));
            }
        }
        if n == 0 {
            return Err(MooError::Empty {
                what: "checkpoint population".into(),
            });
        }
        Ok(())
    }

    fn select(&self, idx: &[usize]) -> Population {
        Population {
            x: self.x.select_rows(idx),
            f: self.f.select_rows(idx),
            g: self.g.select_rows(idx),
            h: self.h.select_rows(idx),
            cv: idx.iter().map(|&i| self.cv[i]).collect(),
            rank: idx.iter().map(|&i| self.rank[i]).collect(),
            crowding: idx.iter().map(|&i| self.crowding[i]).collect(),
        }
    }

    fn merge(&mut self, other: Population) -> Result<()> {
        self.x.append_rows(&other.x)?;
        self.f.append_rows(&other.f)?;
        self.g.append_rows(&other.g)?;
        self.h.append_rows(&other.h)?;
        self.cv.extend(other.cv);
        self.rank.extend(other.rank);
        self.crowding.extend(other.crowding);
        Ok(())
    }
}

/// The complete state of an NSGA-II run between generations. Serialise it (serde) to
/// checkpoint a long run; [`Nsga2::run`] on the deserialised state continues exactly as the
/// uninterrupted run would (with JSON, enable serde_json's `float_roundtrip` feature so floats
/// read back bit-exactly; non-finite values are written as strings).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nsga2State {
    params: Nsga2Params,
    n_var: usize,
    n_obj: usize,
    n_ieq_constr: usize,
    n_eq_constr: usize,
    pop: Population,
    n_gen: usize,
    n_evals: usize,
    rng: ChaCha8Rng,
    warnings: Vec<Warning>,
    exhausted: bool,
}

impl Nsga2State {
    /// Number of generations so far (the initial population is generation 1).
    pub fn n_gen(&self) -> usize {
        self.n_gen
    }
    /// Number of rows evaluated so far.
    pub fn n_evals(&self) -> usize {
        self.n_evals
    }
    /// The current population (after survival).
    pub fn pop(&self) -> &Population {
        &self.pop
    }
    /// Warnings collected so far.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }
    /// The parameters the run was started with.
    pub fn params(&self) -> &Nsga2Params {
        &self.params
    }
    /// `true` once mating produced no offspring; further steps do nothing.
    pub fn is_exhausted(&self) -> bool {
        self.exhausted
    }

    /// Indices of pymoo's `opt` in the current population: the feasible rank-0 members in
    /// population order, or the single lowest-CV individual if none is feasible.
    pub fn opt_indices(&self) -> Vec<usize> {
        let feas: Vec<usize> = (0..self.pop.len())
            .filter(|&i| self.pop.cv[i] <= 0.0)
            .collect();
        if feas.is_empty() {
            let best = (0..self.pop.len())
                .min_by(|&a, &b| self.pop.cv[a].total_cmp(&self.pop.cv[b]))
                .into_iter()
                .collect();
            return best;
        }
        fronts_of(&self.pop.f, &feas, 1)
            .into_iter()
            .next()
            .unwrap_or_default()
    }

    /// The result of the run so far (see [`MinimizeResult`]).
    pub fn result(&self) -> MinimizeResult {
        let idx = self.opt_indices();
        let opt = self.pop.select(&idx);
        MinimizeResult {
            feasible: opt.cv.iter().all(|&c| c <= 0.0),
            x: opt.x,
            f: opt.f,
            g: opt.g,
            h: opt.h,
            cv: opt.cv,
            n_gen: self.n_gen,
            n_evals: self.n_evals,
            pop: self.pop.clone(),
            warnings: self.warnings.clone(),
        }
    }
}

/// The outcome of [`minimize`], pymoo's `Result`: `x`, `f`, `g`, `h`, `cv` are those of `opt`,
/// the feasible first front of the final population (rows in population order), or the single
/// least-violating individual if nothing is feasible. There is no archive across generations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MinimizeResult {
    /// Decision vectors of the optimum set.
    pub x: Matrix,
    /// Objectives of the optimum set.
    pub f: Matrix,
    /// Inequality constraints of the optimum set.
    pub g: Matrix,
    /// Equality constraints of the optimum set.
    pub h: Matrix,
    /// Constraint violation of the optimum set.
    #[serde(with = "crate::lossless::vec")]
    pub cv: Vec<f64>,
    /// `true` if the optimum set is feasible (`false`: the least-violating individual).
    pub feasible: bool,
    /// Generations run (initial population = 1).
    pub n_gen: usize,
    /// Rows evaluated.
    pub n_evals: usize,
    /// The final population.
    pub pop: Population,
    /// Warnings collected during the run.
    pub warnings: Vec<Warning>,
}

/// NSGA-II following pymoo 0.6.2 (`NSGA2(pop_size=100)` defaults, see the crate docs and
/// `nsga2-pymoo.md`): random sampling (or user rows), repair, duplicate elimination, binary
/// tournament by CV then dominance then crowding, SBX (η = 15, p = 0.9, prob_var = 0.5), PM
/// (η = 20, p = 0.9, prob_var = min(0.5, 1/n_var)), evaluation of the offspring only, and
/// feasible-first rank-and-crowding survival.
///
/// Non-finite objectives or NaN constraints in an evaluation are not an error: the row gets
/// `CV = +inf` (infeasible) and a [`Warning::InvalidEvaluations`] is recorded.
pub struct Nsga2 {
    params: Nsga2Params,
    sampling: Sampling,
    repair: Option<Box<dyn Repair + Send + Sync>>,
}

impl Default for Nsga2 {
    fn default() -> Self {
        Self::new()
    }
}

impl fmt::Debug for Nsga2 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Nsga2")
            .field("params", &self.params)
            .field("sampling", &self.sampling)
            .field("repair", &self.repair.is_some())
            .finish()
    }
}

impl Nsga2 {
    /// pymoo's defaults: pop 100, SBX(15, 0.9), PM(20), duplicate elimination on.
    pub fn new() -> Self {
        Self::with_params(Nsga2Params::default())
    }

    /// An algorithm with explicit parameters.
    pub fn with_params(params: Nsga2Params) -> Self {
        Self {
            params,
            sampling: Sampling::Random,
            repair: None,
        }
    }

    /// Sets the population size.
    pub fn with_pop_size(mut self, pop_size: usize) -> Self {
        self.params.pop_size = pop_size;
        self
    }

    /// Sets the number of offspring per generation (default: the population size).
    pub fn with_n_offsprings(mut self, n: usize) -> Self {
        self.params.n_offsprings = Some(n);
        self
    }

    /// Sets the initial sampling.
    pub fn with_sampling(mut self, sampling: Sampling) -> Self {
        self.sampling = sampling;
        self
    }

    /// Sets a repair hook (applied to the initial sample and to every batch of offspring).
    pub fn with_repair(mut self, repair: impl Repair + Send + Sync + 'static) -> Self {
        self.repair = Some(Box::new(repair));
        self
    }

    /// The parameters.
    pub fn params(&self) -> &Nsga2Params {
        &self.params
    }

    /// Samples, repairs, de-duplicates and evaluates the initial population, then runs survival
    /// over all of it so ranks and crowding are set. The result is generation 1.
    pub fn initialize<P: Problem + ?Sized>(&self, problem: &P, seed: u64) -> Result<Nsga2State> {
        self.params.validate()?;
        let bounds = Bounds::of(problem)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut x = match &self.sampling {
            Sampling::Random => {
                float_random_sampling(self.params.pop_size, &bounds.xl, &bounds.xu, &mut rng)
            }
            Sampling::Rows(m) => {
                if m.rows() == 0 {
                    return Err(MooError::Empty {
                        what: "initial rows (Sampling::Rows)".into(),
                    });
                }
                m.expect_shape("initial rows (Sampling::Rows)", m.rows(), problem.n_var())?;
                bounds.check("initial rows (Sampling::Rows)", m)?;
                m.clone()
            }
        };
        self.repair_rows(&bounds, &mut x)?;
        if self.params.eliminate_duplicates {
            x = x.select_rows(&unique_rows(&x, &[], self.params.dedup_epsilon));
        }
        let mut warnings = Vec::new();
        let pop = evaluate(problem, x, 1, &mut warnings)?;
        let n_evals = pop.len();
        let n = pop.len();
        let pop = survive(pop, n, &mut rng);
        Ok(Nsga2State {
            params: self.params.clone(),
            n_var: problem.n_var(),
            n_obj: problem.n_obj(),
            n_ieq_constr: problem.n_ieq_constr(),
            n_eq_constr: problem.n_eq_constr(),
            pop,
            n_gen: 1,
            n_evals,
            rng,
            warnings,
            exhausted: false,
        })
    }

    fn repair_rows(&self, bounds: &Bounds, x: &mut Matrix) -> Result<()> {
        if let Some(r) = &self.repair {
            let rows = x.rows();
            r.repair(x);
            x.expect_shape("repair output", rows, bounds.xl.len())?;
            bounds.check("repair output", x)?;
        }
        Ok(())
    }

    fn check_state<P: Problem + ?Sized>(&self, problem: &P, state: &Nsga2State) -> Result<()> {
        if state.params != self.params {
            return Err(MooError::StateMismatch(format!(
                "state was created with parameters {:?}, algorithm has {:?}",
                state.params, self.params
            )));
        }
        let dims = (
            problem.n_var(),
            problem.n_obj(),
            problem.n_ieq_constr(),
            problem.n_eq_constr(),
        );
        let sdims = (
            state.n_var,
            state.n_obj,
            state.n_ieq_constr,
            state.n_eq_constr,
        );
        if dims != sdims {
            return Err(MooError::StateMismatch(format!(
                "state has (n_var, n_obj, n_ieq_constr, n_eq_constr) = {sdims:?}, problem has {dims:?}"
            )));
        }
        state.pop.validate(dims)
    }

    /// Runs one generation: mating (tournament, SBX, PM, repair, duplicate elimination, up to
    /// `n_max_mating_iterations` rounds), evaluation of the offspring only, and survival of
    /// `[pop, off]` to `pop_size`. Returns `false` (and changes nothing but the warnings) if no
    /// unique offspring could be produced.
    pub fn step<P: Problem + ?Sized>(&self, problem: &P, state: &mut Nsga2State) -> Result<bool> {
        self.check_state(problem, state)?;
        if state.exhausted {
            return Ok(false);
        }
        let bounds = Bounds::of(problem)?;
        let n_var = bounds.xl.len();
        let n_off = self.params.n_off();
        let next_gen = state.n_gen + 1;
        let prob_var_pm = self.params.pm.prob_var_for(n_var);
        let mut off_x = Matrix::zeros(0, n_var);
        for _ in 0..self.params.n_max_mating_iterations {
            if off_x.rows() >= n_off {
                break;
            }
            let remaining = n_off - off_x.rows();
            let n_matings = remaining.div_ceil(2);
            let parents = tournament(&state.pop, 2 * n_matings, &mut state.rng);
            let mut children = Matrix::zeros(2 * n_matings, n_var);
            {
                let (first, second) = children.as_mut_slice().split_at_mut(n_matings * n_var);
                for k in 0..n_matings {
                    sbx_mating(
                        state.pop.x.row(parents[2 * k]),
                        state.pop.x.row(parents[2 * k + 1]),
                        &bounds.xl,
                        &bounds.xu,
                        &self.params.sbx,
                        &mut state.rng,
                        &mut first[k * n_var..(k + 1) * n_var],
                        &mut second[k * n_var..(k + 1) * n_var],
                    );
                }
            }
            for i in 0..children.rows() {
                pm_mutate(
                    children.row_mut(i),
                    &bounds.xl,
                    &bounds.xu,
                    &self.params.pm,
                    prob_var_pm,
                    &mut state.rng,
                );
            }
            self.repair_rows(&bounds, &mut children)?;
            let mut keep: Vec<usize> = if self.params.eliminate_duplicates {
                unique_rows(
                    &children,
                    &[&state.pop.x, &off_x],
                    self.params.dedup_epsilon,
                )
            } else {
                (0..children.rows()).collect()
            };
            keep.truncate(remaining);
            off_x.append_rows(&children.select_rows(&keep))?;
        }
        if off_x.rows() == 0 {
            state
                .warnings
                .push(Warning::NoOffspring { n_gen: next_gen });
            state.exhausted = true;
            return Ok(false);
        }
        if off_x.rows() < n_off {
            state.warnings.push(Warning::FewerOffspring {
                n_gen: next_gen,
                produced: off_x.rows(),
                wanted: n_off,
            });
        }
        let off = evaluate(problem, off_x, next_gen, &mut state.warnings)?;
        state.n_evals += off.len();
        let mut merged = state.pop.clone();
        merged.merge(off)?;
        state.pop = survive(merged, self.params.pop_size, &mut state.rng);
        state.n_gen = next_gen;
        Ok(true)
    }

    /// Continues `state` until `termination` is met, the callback asks to stop, or mating is
    /// exhausted; the callback is called after every generation run here. Use it to resume a
    /// deserialised checkpoint.
    pub fn run<P: Problem + ?Sized, C: Callback>(
        &self,
        problem: &P,
        state: &mut Nsga2State,
        termination: Termination,
        mut callback: C,
    ) -> Result<MinimizeResult> {
        termination.validate()?;
        // `step` checks that the state fits this algorithm and problem.
        while !termination.is_met(state) {
            if !self.step(problem, state)? {
                break;
            }
            if callback.notify(state) == Control::Stop {
                break;
            }
        }
        Ok(state.result())
    }
}

/// pymoo's `minimize(problem, algorithm, termination, seed, callback)`: initialises the
/// algorithm with `seed`, calls the callback on generation 1, and runs until `termination`.
pub fn minimize<P: Problem + ?Sized, C: Callback>(
    problem: &P,
    algorithm: &Nsga2,
    termination: Termination,
    seed: u64,
    mut callback: C,
) -> Result<MinimizeResult> {
    termination.validate()?;
    let mut state = algorithm.initialize(problem, seed)?;
    if callback.notify(&state) == Control::Stop {
        return Ok(state.result());
    }
    algorithm.run(problem, &mut state, termination, callback)
}

/// Evaluates `x` in one batch and computes CV; invalid rows get `CV = +inf`.
fn evaluate<P: Problem + ?Sized>(
    problem: &P,
    x: Matrix,
    n_gen: usize,
    warnings: &mut Vec<Warning>,
) -> Result<Population> {
    let n = x.rows();
    let mut out = Evaluation::for_problem(problem, n);
    problem
        .evaluate(&x, &mut out)
        .map_err(MooError::Evaluation)?;
    out.f
        .expect_shape("evaluation output F", n, problem.n_obj())?;
    out.g
        .expect_shape("evaluation output G", n, problem.n_ieq_constr())?;
    out.h
        .expect_shape("evaluation output H", n, problem.n_eq_constr())?;
    let mut n_invalid = 0;
    let cv: Vec<f64> = (0..n)
        .map(|i| {
            let c = cv_of(out.g.row(i), out.h.row(i));
            if c.is_nan() || out.f.row(i).iter().any(|v| !v.is_finite()) {
                n_invalid += 1;
                f64::INFINITY
            } else {
                c
            }
        })
        .collect();
    if n_invalid > 0 {
        warnings.push(Warning::InvalidEvaluations {
            n_gen,
            rows: n_invalid,
        });
    }
    Ok(Population {
        x,
        f: out.f,
        g: out.g,
        h: out.h,
        cv,
        rank: vec![None; n],
        crowding: vec![f64::NAN; n],
    })
}

/// pymoo's binary tournament (`comp_by_dom_and_crowding`) over concatenated random
/// permutations; returns `n_select` winners, consecutive pairs forming matings.
fn tournament<R: Rng>(pop: &Population, n_select: usize, rng: &mut R) -> Vec<usize> {
    let p = concatenated_permutations(2 * n_select, pop.len(), rng);
    (0..n_select)
        .map(|t| {
            let (a, b) = (p[2 * t], p[2 * t + 1]);
            let (ca, cb) = (pop.cv[a], pop.cv[b]);
            if ca > 0.0 || cb > 0.0 {
                return pick_smaller(a, ca, b, cb, rng);
            }
            match dominance(pop.f.row(a), pop.f.row(b)) {
                Dominance::First => a,
                Dominance::Second => b,
                Dominance::Neither => pick_smaller(a, -pop.crowding[a], b, -pop.crowding[b], rng),
            }
        })
        .collect()
}

/// pymoo's `compare(..., 'smaller_is_better', return_random_if_equal=True)`.
fn pick_smaller<R: Rng>(a: usize, va: f64, b: usize, vb: f64, rng: &mut R) -> usize {
    if va < vb {
        a
    } else if vb < va {
        b
    } else if rng.random_range(0..2usize) == 0 {
        a
    } else {
        b
    }
}

/// pymoo's `Survival(filter_infeasible=True)` + `RankAndCrowding`: the feasible individuals
/// survive by rank and crowding (ties on the splitting front broken by a random permutation),
/// remaining slots go to the infeasible ones in ascending CV order.
fn survive<R: Rng>(pop: Population, n_survive: usize, rng: &mut R) -> Population {
    let n_survive = n_survive.min(pop.len());
    // CV is never NaN here (invalid rows get +inf), so `> 0` is the complement of `<= 0`.
    let (feas, mut infeas): (Vec<usize>, Vec<usize>) =
        (0..pop.len()).partition(|&i| pop.cv[i] <= 0.0);
    infeas.sort_by(|&a, &b| pop.cv[a].total_cmp(&pop.cv[b]));
    let mut survivors = Vec::with_capacity(n_survive);
    let mut rank = Vec::with_capacity(n_survive);
    let mut crowding = Vec::with_capacity(n_survive);
    let n_feas = feas.len().min(n_survive);
    if n_feas > 0 {
        for (k, front) in fronts_of(&pop.f, &feas, n_feas).into_iter().enumerate() {
            if survivors.len() >= n_feas {
                break;
            }
            let cd = crowding_of(&pop.f, &front);
            let chosen: Vec<usize> = if survivors.len() + front.len() > n_feas {
                let n_keep = n_feas - survivors.len();
                // randomized_argsort(cd, descending): permute, sort ascending, flip.
                let mut order = random_permutation(front.len(), rng);
                order.sort_by(|&a, &b| cd[a].total_cmp(&cd[b]));
                order.reverse();
                order.truncate(n_keep);
                order
            } else {
                (0..front.len()).collect()
            };
            for c in chosen {
                survivors.push(front[c]);
                rank.push(Some(k));
                crowding.push(cd[c]);
            }
        }
    }
    let n_fill = n_survive - survivors.len();
    for &i in infeas.iter().take(n_fill) {
        survivors.push(i);
        rank.push(None);
        crowding.push(f64::NAN);
    }
    let mut out = pop.select(&survivors);
    out.rank = rank;
    out.crowding = crowding;
    out
}
