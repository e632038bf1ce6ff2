//! Force models: trajectories in, detachment-force and pre-pressure series out.

use crate::error::OptimizeError;
use ftfof_core::Samples;
use ftfof_model::GruWorkspace;
use ftfof_model::features::{FEATURE_NAMES, N_FEATURES, trajectory_features};
use ftfof_model::surrogate::Surrogate;
use std::sync::Mutex;

/// Force series of a batch of trajectories, in N: row-major `[members, batch, steps]`, one block
/// per ensemble member (a single model pair is one member). With a body-acceleration model the
/// body series (m/s²) have the same layout; without one `body_mps2` is empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ForceSeries {
    /// Detachment force F_d.
    pub detachment_n: Vec<f64>,
    /// Pre-pressure F_p.
    pub prepressure_n: Vec<f64>,
    /// Body-acceleration envelope |a_body|, m/s² (empty without a body model).
    pub body_mps2: Vec<f64>,
    /// Steps per trajectory.
    pub steps: usize,
    /// Trajectories in the batch.
    pub batch: usize,
    /// Ensemble members (≥ 1 once sized).
    pub members: usize,
}

impl ForceSeries {
    fn range(&self, member: usize, i: usize) -> std::ops::Range<usize> {
        let start = (member * self.batch + i) * self.steps;
        start..start + self.steps
    }

    /// F_d of trajectory `i` from member 0 (the only one of a single model pair).
    pub fn detachment(&self, i: usize) -> &[f64] {
        self.member_detachment(0, i)
    }

    /// F_p of trajectory `i` from member 0.
    pub fn prepressure(&self, i: usize) -> &[f64] {
        self.member_prepressure(0, i)
    }

    /// F_d of trajectory `i` from ensemble member `member`.
    pub fn member_detachment(&self, member: usize, i: usize) -> &[f64] {
        &self.detachment_n[self.range(member, i)]
    }

    /// F_p of trajectory `i` from ensemble member `member`.
    pub fn member_prepressure(&self, member: usize, i: usize) -> &[f64] {
        &self.prepressure_n[self.range(member, i)]
    }

    /// |a_body| of trajectory `i` from ensemble member `member`, when the series has a body model.
    pub fn member_body(&self, member: usize, i: usize) -> Option<&[f64]> {
        if self.body_mps2.is_empty() {
            None
        } else {
            Some(&self.body_mps2[self.range(member, i)])
        }
    }

    /// Whether the series carry body accelerations.
    pub fn has_body(&self) -> bool {
        !self.body_mps2.is_empty()
    }

    /// Resizes for one member, `batch` trajectories of `steps` samples (contents unspecified).
    pub fn resize(&mut self, batch: usize, steps: usize) {
        self.resize_members(1, batch, steps);
    }

    /// Resizes for `members` members of `batch` trajectories of `steps` samples.
    pub fn resize_members(&mut self, members: usize, batch: usize, steps: usize) {
        self.steps = steps;
        self.batch = batch;
        self.members = members;
        self.detachment_n.resize(members * batch * steps, 0.0);
        self.prepressure_n.resize(members * batch * steps, 0.0);
    }

    /// Sizes the body series like the force series (`with` true) or drops it (`with` false).
    pub fn resize_body(&mut self, with: bool) {
        if with {
            self.body_mps2
                .resize(self.members * self.batch * self.steps, 0.0);
        } else {
            self.body_mps2.clear();
        }
    }

    /// Per-step ensemble mean and spread of the body series of trajectory `i`, m/s², when it has
    /// one.
    pub fn body_mean_and_spread(&self, i: usize) -> Option<(Vec<f64>, Vec<f64>)> {
        self.has_body().then(|| self.stats(&self.body_mps2, i))
    }

    /// Per-step ensemble mean and spread (sample standard deviation over the members, 0 for a
    /// single member) of trajectory `i`: `(fd_mean, fd_spread, fp_mean, fp_spread)`.
    pub fn mean_and_spread(&self, i: usize) -> [Vec<f64>; 4] {
        let (fd_mean, fd_spread) = self.stats(&self.detachment_n, i);
        let (fp_mean, fp_spread) = self.stats(&self.prepressure_n, i);
        [fd_mean, fd_spread, fp_mean, fp_spread]
    }

    fn stats(&self, series: &[f64], i: usize) -> (Vec<f64>, Vec<f64>) {
        let k = self.members.max(1);
        let mut mean = vec![0.0; self.steps];
        let mut spread = vec![0.0; self.steps];
        for m in 0..k {
            for (a, v) in mean.iter_mut().zip(&series[self.range(m, i)]) {
                *a += v / k as f64;
            }
        }
        if k > 1 {
            for m in 0..k {
                for ((s, v), mu) in spread.iter_mut().zip(&series[self.range(m, i)]).zip(&mean) {
                    *s += (v - mu) * (v - mu) / (k - 1) as f64;
                }
            }
            for s in spread.iter_mut() {
                *s = s.sqrt();
            }
        }
        (mean, spread)
    }
}

/// Maps sampled trajectories to F_d and F_p series on the same time grid.
///
/// Called once per NSGA-II generation with the whole offspring batch, so implementations should
/// batch their work.
pub trait ForceModel: Sync {
    /// A short description for logs and manifests.
    fn describe(&self) -> String;

    /// Predicts the series of every trajectory in `batch` (all sampled on the same grid) into
    /// `out` (resized by the implementation, with one block per ensemble member).
    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError>;
}

struct Buffers {
    features: Vec<f32>,
    output: Vec<f32>,
    workspaces: Vec<GruWorkspace>,
    xz: Vec<[f64; 2]>,
    vxz: Vec<[f64; 2]>,
}

/// The paper's pair of GRU surrogates — F_d from one model, F_p from the other, one batched
/// forward pass each — or an ensemble of such pairs (member `k` = the `k`-th F_d model and the
/// `k`-th F_p model).
pub struct SurrogateForces {
    detachment: Vec<Surrogate>,
    prepressure: Vec<Surrogate>,
    /// The body-acceleration models (`fb`), one per member, or none.
    body: Vec<Surrogate>,
    buffers: Mutex<Buffers>,
}

impl std::fmt::Debug for SurrogateForces {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SurrogateForces")
            .field("members", &self.detachment.len())
            .field("detachment", &self.detachment[0].manifest().target)
            .field("prepressure", &self.prepressure[0].manifest().target)
            .finish()
    }
}

fn check_model(name: &str, s: &Surrogate, steps: usize) -> Result<(), OptimizeError> {
    let m = s.manifest();
    let expected: Vec<String> = FEATURE_NAMES.iter().map(|s| s.to_string()).collect();
    if m.input_features != expected {
        return Err(OptimizeError::ModelMismatch {
            model: name.into(),
            why: format!(
                "input features are {:?}, the trajectory sampler provides {:?}",
                m.input_features, expected
            ),
        });
    }
    if m.n_steps != steps {
        return Err(OptimizeError::ModelMismatch {
            model: name.into(),
            why: format!(
                "trained on {} time steps but the profile samples {steps}; retrain or set trajectory.samples = {}",
                m.n_steps, m.n_steps
            ),
        });
    }
    Ok(())
}

impl SurrogateForces {
    /// Pairs two surrogates for trajectories sampled at `steps` instants, running the forward
    /// pass on `threads` threads (≥ 1). Checks that both models take this project's features and
    /// were trained on `steps` steps.
    pub fn new(
        detachment: Surrogate,
        prepressure: Surrogate,
        steps: usize,
        threads: usize,
    ) -> Result<Self, OptimizeError> {
        Self::ensemble(vec![detachment], vec![prepressure], steps, threads)
    }

    /// An ensemble of `K ≥ 1` model pairs (as many F_d as F_p models), with the checks of
    /// [`new`](Self::new) on every member.
    pub fn ensemble(
        detachment: Vec<Surrogate>,
        prepressure: Vec<Surrogate>,
        steps: usize,
        threads: usize,
    ) -> Result<Self, OptimizeError> {
        if detachment.is_empty() || detachment.len() != prepressure.len() {
            return Err(OptimizeError::Invalid(format!(
                "an ensemble needs as many F_d as F_p models, at least one each (got {} and {})",
                detachment.len(),
                prepressure.len()
            )));
        }
        for (k, (d, p)) in detachment.iter().zip(&prepressure).enumerate() {
            let tag = |t: &str| {
                if detachment.len() == 1 {
                    t.to_string()
                } else {
                    format!("{t} member {k}")
                }
            };
            check_model(&tag("F_d"), d, steps)?;
            check_model(&tag("F_p"), p, steps)?;
        }
        let threads = threads.max(1);
        Ok(SurrogateForces {
            detachment,
            prepressure,
            body: Vec::new(),
            buffers: Mutex::new(Buffers {
                features: Vec::new(),
                output: Vec::new(),
                workspaces: (0..threads).map(|_| GruWorkspace::new()).collect(),
                xz: Vec::new(),
                vxz: Vec::new(),
            }),
        })
    }

    /// Adds the body-acceleration models (`fb`, one per member, as many as the F_d models), so
    /// that [`ForceModel::predict`] also fills [`ForceSeries::body_mps2`] — one more batched
    /// forward pass per member. Checked like the force models.
    pub fn with_body(mut self, body: Vec<Surrogate>, steps: usize) -> Result<Self, OptimizeError> {
        if body.len() != self.detachment.len() {
            return Err(OptimizeError::Invalid(format!(
                "an ensemble needs as many body-acceleration as F_d models (got {} and {})",
                body.len(),
                self.detachment.len()
            )));
        }
        for (k, b) in body.iter().enumerate() {
            let tag = if body.len() == 1 {
                "fb".to_string()
            } else {
                format!("fb member {k}")
            };
            check_model(&tag, b, steps)?;
        }
        self.body = body;
        Ok(self)
    }

    /// The body-acceleration model (of member 0), if there is one.
    pub fn body_model(&self) -> Option<&Surrogate> {
        self.body.first()
    }

    /// The F_d model (of member 0).
    pub fn detachment_model(&self) -> &Surrogate {
        &self.detachment[0]
    }

    /// The F_p model (of member 0).
    pub fn prepressure_model(&self) -> &Surrogate {
        &self.prepressure[0]
    }

    /// Number of ensemble members.
    pub fn members(&self) -> usize {
        self.detachment.len()
    }
}

impl ForceModel for SurrogateForces {
    fn describe(&self) -> String {
        let d = self.detachment[0].manifest();
        let p = self.prepressure[0].manifest();
        let k = self.detachment.len();
        format!(
            "GRU surrogates (F_d: H = {}, F_p: H = {}{}){}",
            d.hidden_size,
            p.hidden_size,
            match self.body.first() {
                Some(b) => format!(", fb: H = {}", b.manifest().hidden_size),
                None => String::new(),
            },
            if k > 1 {
                format!(", ensemble of {k}")
            } else {
                String::new()
            }
        )
    }

    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError> {
        let b = batch.len();
        let steps = batch.first().map(|s| s.len()).unwrap_or(0);
        out.resize_members(self.detachment.len(), b, steps);
        out.resize_body(!self.body.is_empty());
        if b == 0 {
            return Ok(());
        }
        let mut guard = self.buffers.lock().map_err(|_| {
            OptimizeError::Invalid("force model buffers poisoned by an earlier panic".into())
        })?;
        let Buffers {
            features,
            output,
            workspaces,
            xz,
            vxz,
        } = &mut *guard;
        features.resize(b * steps * N_FEATURES, 0.0);
        output.resize(b * steps, 0.0);
        for (i, s) in batch.iter().enumerate() {
            if s.len() != steps {
                return Err(OptimizeError::Invalid(format!(
                    "trajectory {i} has {} samples, the batch {steps}",
                    s.len()
                )));
            }
            xz.clear();
            vxz.clear();
            xz.extend(s.position.iter().map(|p| [p.x, p.z]));
            vxz.extend(s.velocity.iter().map(|v| [v.x, v.z]));
            trajectory_features(
                xz,
                vxz,
                &mut features[i * steps * N_FEATURES..(i + 1) * steps * N_FEATURES],
            )?;
        }
        let block = b * steps;
        let members = self.detachment.len();
        // A model that predicts NaN or ±inf (broken weights or normalisation) is an error here,
        // with its name and the place, not an invalid row discovered in the Pareto front.
        let check = |what: &str, k: usize, out: &[f32]| -> Result<(), OptimizeError> {
            match out.iter().position(|v| !v.is_finite()) {
                None => Ok(()),
                Some(at) => Err(OptimizeError::ModelMismatch {
                    model: if members > 1 {
                        format!("{what} member {k}")
                    } else {
                        what.to_string()
                    },
                    why: format!(
                        "predicted {} for trajectory {} of the batch at step {}; its weights or its sidecar's normalisation are not usable",
                        out[at],
                        at / steps,
                        at % steps
                    ),
                }),
            }
        };
        for (k, (d, p)) in self.detachment.iter().zip(&self.prepressure).enumerate() {
            d.predict(features, b, steps, output, workspaces)?;
            check("F_d", k, output)?;
            for (o, v) in out.detachment_n[k * block..(k + 1) * block]
                .iter_mut()
                .zip(output.iter())
            {
                *o = f64::from(*v);
            }
            p.predict(features, b, steps, output, workspaces)?;
            check("F_p", k, output)?;
            for (o, v) in out.prepressure_n[k * block..(k + 1) * block]
                .iter_mut()
                .zip(output.iter())
            {
                *o = f64::from(*v);
            }
            if let Some(bm) = self.body.get(k) {
                bm.predict(features, b, steps, output, workspaces)?;
                check("fb", k, output)?;
                for (o, v) in out.body_mps2[k * block..(k + 1) * block]
                    .iter_mut()
                    .zip(output.iter())
                {
                    *o = f64::from(*v);
                }
            }
        }
        Ok(())
    }
}
