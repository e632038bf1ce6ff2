//! The variation operators of pymoo 0.6.2's NSGA-II: random sampling, SBX crossover, polynomial
//! mutation, duplicate detection and the random permutations behind tournament selection.
//!
//! They are public so they can be tested and reused on their own; [`crate::Nsga2`] composes
//! them. All take the random generator explicitly.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::{Result, param_err};
use crate::matrix::Matrix;

/// Parents closer than this in a variable are not crossed (pymoo's `cross_sbx` `eps`).
pub const SBX_EPS: f64 = 1e-14;

/// Simulated binary crossover parameters, pymoo's `SBX(eta=15, prob=0.9)` defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sbx {
    /// Distribution index η (default 15).
    pub eta: f64,
    /// Probability that a mating is crossed at all; otherwise the parents are copied (0.9).
    pub prob: f64,
    /// Probability that a variable is crossed (`prob_var`, 0.5).
    pub prob_var: f64,
    /// Probability of exchanging the children's values in a crossed variable (`prob_bin`, 0.5).
    pub prob_bin: f64,
}

impl Default for Sbx {
    fn default() -> Self {
        Self {
            eta: 15.0,
            prob: 0.9,
            prob_var: 0.5,
            prob_bin: 0.5,
        }
    }
}

/// Polynomial mutation parameters, pymoo's `PM(eta=20)` with `prob = 0.9`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pm {
    /// Distribution index η (default 20).
    pub eta: f64,
    /// Probability that an individual is mutated at all (0.9).
    pub prob: f64,
    /// Probability that a variable of a mutated individual changes; `None` means pymoo's
    /// `min(0.5, 1 / n_var)`.
    pub prob_var: Option<f64>,
}

impl Default for Pm {
    fn default() -> Self {
        Self {
            eta: 20.0,
            prob: 0.9,
            prob_var: None,
        }
    }
}

fn check_prob(name: &str, p: f64) -> Result<()> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(param_err(name, p, "must be a probability in [0, 1]"))
    }
}

fn check_eta(name: &str, eta: f64) -> Result<()> {
    if eta.is_finite() && eta >= 0.0 {
        Ok(())
    } else {
        Err(param_err(name, eta, "must be finite and >= 0"))
    }
}

impl Sbx {
    /// Checks that η ≥ 0 and all probabilities are in `[0, 1]`.
    pub fn validate(&self) -> Result<()> {
        check_eta("sbx.eta", self.eta)?;
        check_prob("sbx.prob", self.prob)?;
        check_prob("sbx.prob_var", self.prob_var)?;
        check_prob("sbx.prob_bin", self.prob_bin)
    }
}

impl Pm {
    /// Checks that η ≥ 0 and all probabilities are in `[0, 1]`.
    pub fn validate(&self) -> Result<()> {
        check_eta("pm.eta", self.eta)?;
        check_prob("pm.prob", self.prob)?;
        if let Some(p) = self.prob_var {
            check_prob("pm.prob_var", p)?;
        }
        Ok(())
    }

    /// The per-variable probability for a problem with `n_var` variables.
    pub fn prob_var_for(&self, n_var: usize) -> f64 {
        self.prob_var
            .unwrap_or_else(|| (1.0 / n_var.max(1) as f64).min(0.5))
    }
}

/// pymoo's `FloatRandomSampling`: `n` rows of `xl + U(0,1)·(xu − xl)`, drawn row by row.
pub fn float_random_sampling<R: Rng>(n: usize, xl: &[f64], xu: &[f64], rng: &mut R) -> Matrix {
    let m = xl.len();
    let mut data = Vec::with_capacity(n * m);
    for _ in 0..n {
        for j in 0..m {
            let u: f64 = rng.random();
            data.push(xl[j] + u * (xu[j] - xl[j]));
        }
    }
    Matrix::new(n, m, data).expect("sizes agree by construction")
}

/// pymoo's `calc_betaq` for one spread factor β and one uniform number `r`.
fn betaq(beta: f64, r: f64, eta: f64) -> f64 {
    let alpha = 2.0 - beta.powf(-(eta + 1.0));
    if r <= 1.0 / alpha {
        (r * alpha).powf(1.0 / (eta + 1.0))
    } else {
        (1.0 / (2.0 - r * alpha)).powf(1.0 / (eta + 1.0))
    }
}

/// Crosses one mating with pymoo's bounded SBX (`cross_sbx`), writing the two children.
///
/// With probability `1 − prob` the parents are copied unchanged. Otherwise each variable is
/// crossed with probability `prob_var`, unless `|p1 − p2| ≤ 1e-14` or `xl == xu`. For a crossed
/// variable, y1 = min, y2 = max, δ = y2 − y1 and one uniform `r` is shared by both children:
/// `c1 = ½(y1 + y2 − βq(1 + 2(y1 − xl)/δ)·δ)`, `c2 = ½(y1 + y2 + βq(1 + 2(xu − y2)/δ)·δ)`.
/// Child 1 takes `c1` if `p1 < p2`, else `c2`; the children are then swapped if
/// `(U < prob_bin) XOR (p1 > p2)`; both are clamped to `[xl, xu]`.
///
/// All slices must have the same length (the caller guarantees it).
#[allow(clippy::too_many_arguments)]
pub fn sbx_mating<R: Rng>(
    p1: &[f64],
    p2: &[f64],
    xl: &[f64],
    xu: &[f64],
    params: &Sbx,
    rng: &mut R,
    c1: &mut [f64],
    c2: &mut [f64],
) {
    c1.copy_from_slice(p1);
    c2.copy_from_slice(p2);
    let do_cross: f64 = rng.random();
    if do_cross >= params.prob {
        return;
    }
    let eta = params.eta;
    for j in 0..p1.len() {
        let u: f64 = rng.random();
        if u >= params.prob_var {
            continue;
        }
        let (a, b) = (p1[j], p2[j]);
        let (lo, hi) = (xl[j], xu[j]);
        if (a - b).abs() <= SBX_EPS || lo == hi {
            continue;
        }
        let (y1, y2) = if a < b { (a, b) } else { (b, a) };
        let delta = y2 - y1;
        let r: f64 = rng.random();
        let bq1 = betaq(1.0 + 2.0 * (y1 - lo) / delta, r, eta);
        let k1 = 0.5 * ((y1 + y2) - bq1 * delta);
        let bq2 = betaq(1.0 + 2.0 * (hi - y2) / delta, r, eta);
        let k2 = 0.5 * ((y1 + y2) + bq2 * delta);
        let (mut v1, mut v2) = if a < b { (k1, k2) } else { (k2, k1) };
        let exch: f64 = rng.random();
        if (exch < params.prob_bin) ^ (a > b) {
            std::mem::swap(&mut v1, &mut v2);
        }
        c1[j] = v1.clamp(lo, hi);
        c2[j] = v2.clamp(lo, hi);
    }
}

/// Mutates one individual in place with pymoo's polynomial mutation (`mut_pm`).
///
/// With probability `params.prob` the individual is mutated; then each variable with
/// `xl != xu` changes with probability `prob_var`: `d1 = (x − xl)/(xu − xl)`,
/// `d2 = (xu − x)/(xu − xl)`, `r = U(0,1)`; if `r ≤ 0.5`,
/// `dq = (2r + (1 − 2r)(1 − d1)^(η+1))^(1/(η+1)) − 1`, else
/// `dq = 1 − (2(1 − r) + 2(r − 0.5)(1 − d2)^(η+1))^(1/(η+1))`; `x' = clamp(x + dq·(xu − xl))`.
pub fn pm_mutate<R: Rng>(
    x: &mut [f64],
    xl: &[f64],
    xu: &[f64],
    params: &Pm,
    prob_var: f64,
    rng: &mut R,
) {
    let u: f64 = rng.random();
    if u >= params.prob {
        return;
    }
    let eta = params.eta;
    let mut_pow = 1.0 / (eta + 1.0);
    for j in 0..x.len() {
        let u: f64 = rng.random();
        if u >= prob_var || xl[j] == xu[j] {
            continue;
        }
        let (lo, hi) = (xl[j], xu[j]);
        let span = hi - lo;
        let v = x[j];
        let d1 = (v - lo) / span;
        let d2 = (hi - v) / span;
        let r: f64 = rng.random();
        let dq = if r <= 0.5 {
            let val = 2.0 * r + (1.0 - 2.0 * r) * (1.0 - d1).powf(eta + 1.0);
            val.powf(mut_pow) - 1.0
        } else {
            let val = 2.0 * (1.0 - r) + 2.0 * (r - 0.5) * (1.0 - d2).powf(eta + 1.0);
            1.0 - val.powf(mut_pow)
        };
        x[j] = (v + dq * span).clamp(lo, hi);
    }
}

/// `true` when the Euclidean distance between `a` and `b` is at most `eps` (pymoo's
/// `DefaultDuplicateElimination`, `epsilon = 1e-16` by default).
pub fn is_close(a: &[f64], b: &[f64], eps: f64) -> bool {
    let mut sq = 0.0;
    for (&x, &y) in a.iter().zip(b) {
        let d = (x - y).abs();
        if d > eps {
            return false;
        }
        sq += d * d;
    }
    sq.sqrt() <= eps
}

/// Indices of the rows of `x` that survive pymoo's duplicate elimination: a row is dropped if
/// it is within `eps` of an earlier row of `x` (dropped or not) or of any row of the matrices in
/// `others`.
pub fn unique_rows(x: &Matrix, others: &[&Matrix], eps: f64) -> Vec<usize> {
    (0..x.rows())
        .filter(|&i| {
            let r = x.row(i);
            !(0..i).any(|k| is_close(r, x.row(k), eps))
                && !others
                    .iter()
                    .any(|o| o.iter_rows().any(|q| is_close(r, q, eps)))
        })
        .collect()
}

/// A uniformly random permutation of `0..n` (Fisher–Yates).
pub fn random_permutation<R: Rng>(n: usize, rng: &mut R) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        p.swap(i, j);
    }
    p
}

/// The first `n` entries of concatenated random permutations of `0..len` (pymoo's
/// `random_permutations`, as used by `TournamentSelection`). Empty if `len == 0`.
pub fn concatenated_permutations<R: Rng>(n: usize, len: usize, rng: &mut R) -> Vec<usize> {
    let mut out = Vec::with_capacity(n + len);
    if len == 0 {
        return out;
    }
    while out.len() < n {
        out.extend(random_permutation(len, rng));
    }
    out.truncate(n);
    out
}
