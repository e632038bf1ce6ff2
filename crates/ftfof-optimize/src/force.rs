//! Force models: trajectories in, detachment-force and pre-pressure series out.

use crate::error::OptimizeError;
use ftfof_core::Samples;
use ftfof_model::GruWorkspace;
use ftfof_model::features::{FEATURE_NAMES, N_FEATURES, trajectory_features};
use ftfof_model::surrogate::Surrogate;
use std::sync::Mutex;

/// Force series of a batch of trajectories, row-major `[batch, steps]`, in N.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ForceSeries {
    /// Detachment force F_d.
    pub detachment_n: Vec<f64>,
    /// Pre-pressure F_p.
    pub prepressure_n: Vec<f64>,
    /// Steps per trajectory.
    pub steps: usize,
}

impl ForceSeries {
    /// F_d of trajectory `i`.
    pub fn detachment(&self, i: usize) -> &[f64] {
        &self.detachment_n[i * self.steps..(i + 1) * self.steps]
    }

    /// F_p of trajectory `i`.
    pub fn prepressure(&self, i: usize) -> &[f64] {
        &self.prepressure_n[i * self.steps..(i + 1) * self.steps]
    }

    /// Resizes for `batch` trajectories of `steps` samples (contents unspecified).
    pub fn resize(&mut self, batch: usize, steps: usize) {
        self.steps = steps;
        self.detachment_n.resize(batch * steps, 0.0);
        self.prepressure_n.resize(batch * steps, 0.0);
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
    /// `out` (resized by the implementation).
    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError>;
}

struct Buffers {
    features: Vec<f32>,
    output: Vec<f32>,
    workspaces: Vec<GruWorkspace>,
    xz: Vec<[f64; 2]>,
    vxz: Vec<[f64; 2]>,
}

/// The paper's pair of GRU surrogates: F_d from one model, F_p from the other, one batched
/// forward pass each.
pub struct SurrogateForces {
    detachment: Surrogate,
    prepressure: Surrogate,
    buffers: Mutex<Buffers>,
}

impl std::fmt::Debug for SurrogateForces {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SurrogateForces")
            .field("detachment", &self.detachment.manifest().target)
            .field("prepressure", &self.prepressure.manifest().target)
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
        check_model("F_d", &detachment, steps)?;
        check_model("F_p", &prepressure, steps)?;
        let threads = threads.max(1);
        Ok(SurrogateForces {
            detachment,
            prepressure,
            buffers: Mutex::new(Buffers {
                features: Vec::new(),
                output: Vec::new(),
                workspaces: (0..threads).map(|_| GruWorkspace::new()).collect(),
                xz: Vec::new(),
                vxz: Vec::new(),
            }),
        })
    }

    /// The F_d model.
    pub fn detachment_model(&self) -> &Surrogate {
        &self.detachment
    }

    /// The F_p model.
    pub fn prepressure_model(&self) -> &Surrogate {
        &self.prepressure
    }
}

impl ForceModel for SurrogateForces {
    fn describe(&self) -> String {
        let d = self.detachment.manifest();
        let p = self.prepressure.manifest();
        format!(
            "GRU surrogates (F_d: H = {}, F_p: H = {})",
            d.hidden_size, p.hidden_size
        )
    }

    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError> {
        let b = batch.len();
        let steps = batch.first().map(|s| s.len()).unwrap_or(0);
        out.resize(b, steps);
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
        self.detachment
            .predict(features, b, steps, output, workspaces)?;
        for (o, v) in out.detachment_n.iter_mut().zip(output.iter()) {
            *o = f64::from(*v);
        }
        self.prepressure
            .predict(features, b, steps, output, workspaces)?;
        for (o, v) in out.prepressure_n.iter_mut().zip(output.iter()) {
            *o = f64::from(*v);
        }
        Ok(())
    }
}
