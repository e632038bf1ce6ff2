//! A learned detachability constraint: a logistic classifier of "gives a valid measurement on
//! the platform" (detaches completely, fires the photo switch, foot not low when the plate
//! arrives) on the foot path, trained on every trial of the data — the valid ones the force
//! models learn from and the failed ones they never see. The study (issue 16) also counts as
//! failures the valid trials whose pad let go only after the commanded apex (a foot that is
//! still bonded while the swing comes down drags the pad, and on the platform lands as the
//! plate arrives): the classifier is then P(valid and released before the apex).
//!
//! Why beside the failure guard's nearest-neighbour rule: on the MST-Q glass study (1000
//! climbable trajectories, 221 without a valid measurement), five-fold cross-validation of the
//! nearest-neighbour rule leaves 29 failures predicted safe, 27 of them
//! `foot_low_when_plate_arrived`, while this classifier at P ≥ 0.8 leaves 6 and keeps 87 % of
//! the valid trajectories (README, "Trusting the optimum"). The rule has no margin; the
//! threshold is one.
//!
//! Features: x and z of the path at [`DEFAULT_POINTS`] samples spread evenly over the model grid,
//! standardised over the training trials, and their squares (a failure is a too low *or* badly
//! timed path, not one side of a plane). The fit is deterministic full-batch gradient descent on
//! the L2-regularised log loss (fixed step, iterations and start), so the same data give the
//! same classifier bit for bit.

use crate::error::OptimizeError;
use serde::{Deserialize, Serialize};

/// Path samples the classifier reads (x and z at each), spread evenly over the grid.
pub const DEFAULT_POINTS: usize = 36;
/// Format name of the classifier file.
pub const DETACH_FORMAT: &str = "ftfof-detachability";
const ITERATIONS: usize = 400;
const STEP: f64 = 0.1;
const L2: f64 = 1e-3;

/// A fitted detachability classifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetachClassifier {
    /// Always [`DETACH_FORMAT`].
    pub format: String,
    /// Samples per curve of the grid it was fitted on (the profile's `samples`).
    pub n_steps: usize,
    /// Grid indices it reads, ascending.
    pub indices: Vec<usize>,
    /// Mean of each raw feature (x then z at each index), m.
    pub mean: Vec<f64>,
    /// Standard deviation of each raw feature, m (features with none are left out: `used`).
    pub std: Vec<f64>,
    /// Which raw features vary over the training trials (the others carry no information).
    pub used: Vec<bool>,
    /// Bias, then one weight per used standardised feature, then one per its square.
    pub weights: Vec<f64>,
    /// Trials with a valid measurement it was fitted on.
    pub n_valid: usize,
    /// Trials without one.
    pub n_failed: usize,
    /// Fraction of the training trials it classifies right at P = 0.5.
    pub training_accuracy: f64,
}

fn sigmoid(s: f64) -> f64 {
    1.0 / (1.0 + (-s.clamp(-30.0, 30.0)).exp())
}

impl DetachClassifier {
    /// Fits the classifier on the foot paths (x, z on one grid of `n_steps` samples) of the
    /// trials with a valid measurement and of those without; `points` path samples are read.
    pub fn fit(
        valid: &[Vec<[f64; 2]>],
        failed: &[Vec<[f64; 2]>],
        points: usize,
    ) -> Result<Self, OptimizeError> {
        let invalid = |m: String| Err(OptimizeError::Invalid(m));
        if valid.is_empty() || failed.is_empty() {
            return invalid(format!(
                "a detachability classifier needs trials of both kinds ({} valid, {} failed)",
                valid.len(),
                failed.len()
            ));
        }
        let n_steps = valid[0].len();
        if n_steps < 2 || points < 2 {
            return invalid("a detachability classifier needs at least 2 samples per path".into());
        }
        if let Some(p) = valid.iter().chain(failed).find(|p| p.len() != n_steps) {
            return invalid(format!(
                "foot paths of {} and {n_steps} samples cannot be compared",
                p.len()
            ));
        }
        // A broken path anywhere is an error, even between the samples the classifier reads.
        if valid
            .iter()
            .chain(failed)
            .any(|p| p.iter().flatten().any(|v| !v.is_finite()))
        {
            return invalid("a foot path holds a non-finite coordinate".into());
        }
        let k = points.min(n_steps);
        let indices: Vec<usize> = (0..k)
            .map(|j| ((j * (n_steps - 1)) as f64 / (k - 1) as f64).round() as usize)
            .collect();
        let raw = |p: &[[f64; 2]]| -> Vec<f64> {
            indices.iter().flat_map(|&i| [p[i][0], p[i][1]]).collect()
        };
        let xs: Vec<(Vec<f64>, bool)> = valid
            .iter()
            .map(|p| (raw(p), true))
            .chain(failed.iter().map(|p| (raw(p), false)))
            .collect();
        let n = xs.len() as f64;
        let m = 2 * k;
        let mean: Vec<f64> = (0..m)
            .map(|j| xs.iter().map(|(x, _)| x[j]).sum::<f64>() / n)
            .collect();
        let std: Vec<f64> = (0..m)
            .map(|j| {
                (xs.iter()
                    .map(|(x, _)| (x[j] - mean[j]).powi(2))
                    .sum::<f64>()
                    / n)
                    .sqrt()
            })
            .collect();
        // Below a micrometre a coordinate is fixed by the profile (e.g. x during a vertical
        // detachment), not information.
        let used: Vec<bool> = std.iter().map(|&s| s > 1e-6).collect();
        let mut c = DetachClassifier {
            format: DETACH_FORMAT.into(),
            n_steps,
            indices,
            mean,
            std,
            used,
            weights: Vec::new(),
            n_valid: valid.len(),
            n_failed: failed.len(),
            training_accuracy: 0.0,
        };
        let feats: Vec<(Vec<f64>, f64)> = xs
            .iter()
            .map(|(x, y)| (c.features(x), if *y { 1.0 } else { 0.0 }))
            .collect();
        let dim = feats[0].0.len();
        let mut w = vec![0.0; dim];
        let mut grad = vec![0.0; dim];
        for _ in 0..ITERATIONS {
            grad.fill(0.0);
            for (f, y) in &feats {
                let e = sigmoid(dot(&w, f)) - y;
                for (g, fi) in grad.iter_mut().zip(f) {
                    *g += e * fi;
                }
            }
            for (wi, g) in w.iter_mut().zip(&grad) {
                *wi -= STEP * (g / n + L2 * *wi);
            }
        }
        let right = feats
            .iter()
            .filter(|(f, y)| (sigmoid(dot(&w, f)) >= 0.5) == (*y == 1.0))
            .count();
        c.weights = w;
        c.training_accuracy = right as f64 / n;
        Ok(c)
    }

    /// Bias term, standardised used features, their squares.
    fn features(&self, raw: &[f64]) -> Vec<f64> {
        let z: Vec<f64> = raw
            .iter()
            .zip(&self.mean)
            .zip(&self.std)
            .zip(&self.used)
            .filter(|(_, u)| **u)
            .map(|(((v, m), s), _)| (v - m) / s)
            .collect();
        let mut f = Vec::with_capacity(1 + 2 * z.len());
        f.push(1.0);
        f.extend(&z);
        f.extend(z.iter().map(|v| v * v));
        f
    }

    /// Checks a classifier read from a file (lengths agree, numbers finite).
    pub fn validate(&self) -> Result<(), OptimizeError> {
        let m = 2 * self.indices.len();
        let used = self.used.iter().filter(|u| **u).count();
        let ok = self.format == DETACH_FORMAT
            && self.indices.iter().all(|&i| i < self.n_steps)
            && self.mean.len() == m
            && self.std.len() == m
            && self.used.len() == m
            && self.weights.len() == 1 + 2 * used
            && self
                .std
                .iter()
                .zip(&self.used)
                .all(|(s, u)| !u || (s.is_finite() && *s > 0.0))
            && self.mean.iter().chain(&self.weights).all(|v| v.is_finite());
        if ok {
            Ok(())
        } else {
            Err(OptimizeError::Invalid(
                "not a valid detachability classifier (lengths or numbers do not agree)".into(),
            ))
        }
    }

    /// P(the path gives a valid measurement), for a path on the classifier's grid.
    pub fn probability(&self, xz: &[[f64; 2]]) -> Result<f64, OptimizeError> {
        if xz.len() != self.n_steps {
            return Err(OptimizeError::Invalid(format!(
                "the detachability classifier was fitted on {} samples per path, not {}",
                self.n_steps,
                xz.len()
            )));
        }
        if xz.iter().flatten().any(|v| !v.is_finite()) {
            return Err(OptimizeError::Invalid(
                "the foot path holds a non-finite coordinate".into(),
            ));
        }
        let raw: Vec<f64> = self
            .indices
            .iter()
            .flat_map(|&i| [xz[i][0], xz[i][1]])
            .collect();
        Ok(sigmoid(dot(&self.weights, &self.features(&raw))))
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straight-up-and-over paths of apex `h` on 50 samples.
    fn path(h: f64) -> Vec<[f64; 2]> {
        (0..50)
            .map(|i| {
                let s = i as f64 / 49.0;
                [0.1 * s, h * (std::f64::consts::PI * s).sin()]
            })
            .collect()
    }

    #[test]
    fn it_separates_low_paths_from_high_ones_and_refuses_bad_input() {
        // Paths below 20 mm fail, above it they detach (the MST-Q foot's threshold, roughly).
        let valid: Vec<_> = (0..20).map(|k| path(0.021 + 0.001 * k as f64)).collect();
        let failed: Vec<_> = (0..20).map(|k| path(0.001 + 0.001 * k as f64)).collect();
        let c = DetachClassifier::fit(&valid, &failed, 10).unwrap();
        c.validate().unwrap();
        assert_eq!(c.indices.len(), 10);
        assert_eq!((c.indices[0], c.indices[9]), (0, 49));
        assert!(c.training_accuracy >= 0.95, "{}", c.training_accuracy);
        assert!(c.probability(&path(0.045)).unwrap() > 0.9);
        assert!(c.probability(&path(0.002)).unwrap() < 0.1);
        // x at the start and the end (and z there) never vary: left out.
        assert!(!c.used[0] && !c.used[1]);
        // Deterministic.
        assert_eq!(c, DetachClassifier::fit(&valid, &failed, 10).unwrap());
        assert!(DetachClassifier::fit(&valid, &[], 10).is_err());
        assert!(c.probability(&path(0.03)[..40]).is_err());
        let mut bad = path(0.03);
        bad[7][0] = f64::INFINITY;
        assert!(c.probability(&bad).is_err());
        let mut nan = failed.clone();
        nan[0][3][1] = f64::NAN;
        assert!(DetachClassifier::fit(&valid, &nan, 10).is_err());
        let mut broken = c.clone();
        broken.weights.pop();
        assert!(broken.validate().is_err());
    }
}
