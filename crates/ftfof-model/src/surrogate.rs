//! A trained model ready for the optimiser: raw features in, physical force series out.
//!
//! [`Surrogate`] folds the sidecar's normalisation into the weights once
//! ([`Gru::fold_normalisation`]), so a prediction costs exactly one GRU forward pass, with no
//! per-call buffers once the workspaces are warm. Threading is the caller's choice: pass one
//! [`GruWorkspace`] per thread.

use crate::dilate::{DilateWorkspace, dtw, soft_dtw_and_tdi};
use crate::error::{Result, check_len, invalid};
use crate::gru::{Gru, GruWorkspace};
use crate::io::{ModelManifest, load_model};
use std::path::Path;

/// A model with its manifest, evaluating raw (un-normalised) features.
#[derive(Debug, Clone)]
pub struct Surrogate {
    folded: Gru,
    manifest: ModelManifest,
}

impl Surrogate {
    /// Builds a surrogate from a model trained on normalised data and its manifest.
    pub fn new(model: &Gru, manifest: ModelManifest) -> Result<Self> {
        manifest.check_against(model, Path::new("<in memory>"))?;
        let n = &manifest.normalisation;
        let folded =
            model.fold_normalisation(&n.input_mean, &n.input_std, n.output_mean, n.output_std)?;
        Ok(Self { folded, manifest })
    }

    /// Loads `weights` and its sidecar ([`load_model`]).
    pub fn load(weights: &Path) -> Result<Self> {
        let (model, manifest) = load_model(weights)?;
        Self::new(&model, manifest)
    }

    /// The manifest.
    pub fn manifest(&self) -> &ModelManifest {
        &self.manifest
    }

    /// Number of input features per time step.
    pub fn input_size(&self) -> usize {
        self.folded.input_size()
    }

    /// Predicts `[batch, steps]` physical outputs from raw features `[batch, steps, F]`, spread over
    /// `workspaces.len()` threads.
    pub fn predict(
        &self,
        features: &[f32],
        batch: usize,
        steps: usize,
        out: &mut [f32],
        workspaces: &mut [GruWorkspace],
    ) -> Result<()> {
        self.folded
            .forward_parallel(features, batch, steps, out, workspaces)
    }
}

/// Validation metrics of predicted against measured series, in physical units.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SeriesMetrics {
    /// Mean squared error over all samples and steps, N².
    pub mse: f64,
    /// Mean hard DTW distance (squared-difference cost), N².
    pub dtw: f64,
    /// Mean TDI `⟨E, Ω⟩` of the soft-DTW alignment at the given γ (on the series as given).
    pub tdi: f64,
    /// Mean absolute error of the peak value, N.
    pub peak_error: f64,
    /// Mean absolute error of the peak value relative to the measured peak, %.
    pub peak_error_pct: f64,
    /// Mean absolute error of the time of the peak, s.
    pub peak_time_error: f64,
}

impl SeriesMetrics {
    /// Adds the metrics to a manifest's metric map under the names `mse`, `dtw`, `tdi`,
    /// `peak_error`, `peak_error_pct` and `peak_time_error`.
    pub fn insert_into(&self, metrics: &mut std::collections::BTreeMap<String, f64>) {
        for (k, v) in [
            ("mse", self.mse),
            ("dtw", self.dtw),
            ("tdi", self.tdi),
            ("peak_error", self.peak_error),
            ("peak_error_pct", self.peak_error_pct),
            ("peak_time_error", self.peak_time_error),
        ] {
            metrics.insert(k.to_string(), v);
        }
    }
}

/// Computes [`SeriesMetrics`] of `pred` against `target` (`[batch, steps]`), with sample spacing
/// `dt` seconds and soft-DTW smoothing `gamma` for the TDI.
pub fn series_metrics(
    pred: &[f32],
    target: &[f32],
    batch: usize,
    steps: usize,
    dt: f64,
    gamma: f64,
) -> Result<SeriesMetrics> {
    if batch == 0 || steps == 0 {
        return Err(invalid("batch/steps", "both must be ≥ 1"));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(invalid("dt", format!("{dt} must be finite and > 0")));
    }
    check_len("prediction", &[batch, steps], pred.len())?;
    check_len("target", &[batch, steps], target.len())?;
    let mut ws = DilateWorkspace::new(steps);
    let mut m = SeriesMetrics::default();
    let argmax = |s: &[f64]| {
        s.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |a, (i, &v)| if v > a.1 { (i, v) } else { a },
        )
    };
    for k in 0..batch {
        let p: Vec<f64> = pred[k * steps..(k + 1) * steps]
            .iter()
            .map(|&v| f64::from(v))
            .collect();
        let t: Vec<f64> = target[k * steps..(k + 1) * steps]
            .iter()
            .map(|&v| f64::from(v))
            .collect();
        m.mse += p
            .iter()
            .zip(&t)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            / steps as f64;
        m.dtw += dtw(&p, &t)?;
        m.tdi += soft_dtw_and_tdi(&p, &t, gamma, &mut ws)?.1;
        let (ip, vp) = argmax(&p);
        let (it, vt) = argmax(&t);
        m.peak_error += (vp - vt).abs();
        m.peak_error_pct += if vt != 0.0 {
            100.0 * (vp - vt).abs() / vt.abs()
        } else {
            0.0
        };
        m.peak_time_error += (ip as f64 - it as f64).abs() * dt;
    }
    let b = batch as f64;
    m.mse /= b;
    m.dtw /= b;
    m.tdi /= b;
    m.peak_error /= b;
    m.peak_error_pct /= b;
    m.peak_time_error /= b;
    Ok(m)
}
