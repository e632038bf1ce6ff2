//! The training support of a pair of models: the foot curves they were trained on, and the
//! distance of a new curve to the nearest of them (the distance-to-data guard).
//!
//! An optimiser searching a learned model drifts to where the model is wrong — trajectories
//! unlike any it was trained on. The guard measures "unlike" in trajectory space, on the
//! model's own input grid: the RMS over the `T` samples of the Euclidean distance in the
//! (x, z) plane,
//!
//! `d(c, j) = sqrt( (1/T) Σ_t |p_c(t) − p_j(t)|² )`  (m),
//!
//! and `d(c) = min_j d(c, j)` over the training curves `j`. Trajectory space rather than the
//! decision space because it is what the GRU sees, and because imported real recordings have
//! a foot path but no decision vector.
//!
//! The curves are stored next to the models as `training-curves.safetensors` (tensor `xz`,
//! `[N, T, 2]` f32, metres, plus the trial ids in the metadata).

use crate::error::{ModelError, Result, invalid};
use crate::io::atomic_write;
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use std::collections::HashMap;
use std::path::Path;

const FORMAT: &str = "ftfof-training-curves/1";

/// The one metadata key, holding [`CurvesMeta`] as JSON. One key, because safetensors writes its
/// metadata map in `HashMap` order: with two keys the file's bytes changed from run to run,
/// breaking the byte-identical outputs of a seeded run.
const META_KEY: &str = "training_curves";

/// The metadata of a curves file.
#[derive(serde::Serialize, serde::Deserialize)]
struct CurvesMeta {
    format: String,
    ids: Vec<String>,
}

/// The nearest training curve of a candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Index of the nearest training curve.
    pub index: usize,
    /// Its RMS distance, m.
    pub rms_m: f64,
}

/// Foot curves `[N, T]` of (x, z), in m, on the models' time grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingCurves {
    n_steps: usize,
    /// Interleaved x, z per step, per curve, f64 for the distance sums.
    xz: Vec<f64>,
    ids: Vec<String>,
}

impl TrainingCurves {
    /// Takes the positions (feature columns 0 and 1, `x` and `z`; see [`crate::features`]) of
    /// `n` feature matrices `[n, steps, n_features]`, with one id per curve.
    pub fn from_features(
        features: &[f32],
        n: usize,
        steps: usize,
        n_features: usize,
        ids: Vec<String>,
    ) -> Result<Self> {
        if n == 0 || steps == 0 || n_features < 2 {
            return Err(invalid(
                "training curves",
                format!(
                    "need ≥ 1 curve, ≥ 1 step and the x, z features (got {n}, {steps}, {n_features})"
                ),
            ));
        }
        crate::error::check_len(
            "training-curve features",
            &[n, steps, n_features],
            features.len(),
        )?;
        if ids.len() != n {
            return Err(invalid(
                "training curves",
                format!("{} ids for {n} curves", ids.len()),
            ));
        }
        let mut xz = Vec::with_capacity(n * steps * 2);
        for row in features.chunks_exact(n_features) {
            xz.push(f64::from(row[0]));
            xz.push(f64::from(row[1]));
        }
        Self::checked(steps, xz, ids)
    }

    fn checked(n_steps: usize, xz: Vec<f64>, ids: Vec<String>) -> Result<Self> {
        if let Some(i) = xz.iter().position(|v| !v.is_finite()) {
            let per = n_steps * 2;
            return Err(ModelError::NonFiniteData {
                what: "training curves".into(),
                row: i / per,
                index: i % per,
                value: xz[i],
            });
        }
        Ok(Self { n_steps, xz, ids })
    }

    /// Number of curves.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there is no curve (never true for a constructed value).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Samples per curve.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// Trial id of curve `i`.
    pub fn id(&self, i: usize) -> Option<&str> {
        self.ids.get(i).map(String::as_str)
    }

    /// The nearest training curve of the candidate `xz` (`[T]` of (x, z), m), by RMS distance.
    /// Ties go to the lower index. Exact: the early exit only skips curves already farther than
    /// the best so far.
    pub fn nearest(&self, xz: &[[f64; 2]]) -> Result<Nearest> {
        if xz.len() != self.n_steps {
            return Err(invalid(
                "candidate curve",
                format!(
                    "{} samples, the training curves have {}",
                    xz.len(),
                    self.n_steps
                ),
            ));
        }
        let per = self.n_steps * 2;
        let mut best = (0usize, f64::INFINITY);
        for (j, curve) in self.xz.chunks_exact(per).enumerate() {
            let mut sum = 0.0;
            // Blocks of 8 steps between checks: the check costs more than the sums it saves.
            for (cb, pb) in curve.chunks(16).zip(xz.chunks(8)) {
                for (c, p) in cb.chunks_exact(2).zip(pb) {
                    let (dx, dz) = (c[0] - p[0], c[1] - p[1]);
                    sum += dx * dx + dz * dz;
                }
                if sum >= best.1 {
                    break;
                }
            }
            if sum < best.1 {
                best = (j, sum);
            }
        }
        if !best.1.is_finite() {
            return Err(invalid("candidate curve", "contains a non-finite position"));
        }
        Ok(Nearest {
            index: best.0,
            rms_m: (best.1 / self.n_steps as f64).sqrt(),
        })
    }

    /// Serialises to a safetensors container (tensor `xz` `[N, T, 2]` f32, ids in the metadata).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let data: Vec<u8> = self
            .xz
            .iter()
            .flat_map(|&v| (v as f32).to_le_bytes())
            .collect();
        let info = CurvesMeta {
            format: FORMAT.to_string(),
            ids: self.ids.clone(),
        };
        let meta = HashMap::from([(META_KEY.to_string(), serde_json::to_string(&info)?)]);
        let view = TensorView::new(Dtype::F32, vec![self.len(), self.n_steps, 2], &data)?;
        Ok(safetensors::serialize([("xz", view)], Some(meta))?)
    }

    /// Parses [`to_bytes`](Self::to_bytes) output.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let st = SafeTensors::deserialize(bytes)?;
        let (_, header) = SafeTensors::read_metadata(bytes)?;
        let meta = header.metadata().clone().unwrap_or_default();
        let info: CurvesMeta = serde_json::from_str(meta.get(META_KEY).ok_or_else(|| {
            invalid(
                "training curves",
                format!("not a `{FORMAT}` file (no `{META_KEY}` metadata)"),
            )
        })?)?;
        if info.format != FORMAT {
            return Err(invalid(
                "training curves",
                format!("not a `{FORMAT}` file (format = {:?})", info.format),
            ));
        }
        let ids = info.ids;
        let (shape, values) = crate::io::read_f32_tensor(&st, "xz", None)?;
        if shape.len() != 3 || shape[2] != 2 || shape[0] != ids.len() || shape[1] == 0 {
            return Err(invalid(
                "training curves",
                format!(
                    "tensor xz has shape {shape:?}, expected [{}, T ≥ 1, 2]",
                    ids.len()
                ),
            ));
        }
        Self::checked(shape[1], values.into_iter().map(f64::from).collect(), ids)
    }

    /// Writes the curves atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        atomic_write(path, &self.to_bytes()?)
    }

    /// Reads curves written by [`save`](Self::save).
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = ftfof_core::fileio::read_capped(
            path,
            ftfof_core::fileio::MAX_MODEL_BYTES,
            "a training-curves file",
        )?;
        Self::from_bytes(&bytes).map_err(|e| match e {
            ModelError::Io { .. } => e,
            other => invalid(&path.display().to_string(), other.to_string()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curves() -> TrainingCurves {
        // Three straight lines z = c, x = t/10, c = 0, 1, 3 mm, with a third feature to skip.
        let steps = 20;
        let mut f = Vec::new();
        for c in [0.0f32, 0.001, 0.003] {
            for t in 0..steps {
                f.extend_from_slice(&[t as f32 / 10.0, c, 9.0]);
            }
        }
        TrainingCurves::from_features(&f, 3, steps, 3, vec!["a".into(), "b".into(), "c".into()])
            .unwrap()
    }

    #[test]
    fn the_file_bytes_do_not_depend_on_hash_order() {
        // Each HashMap gets its own random hash keys: a multi-key metadata map would come out
        // in a different order in some of these.
        let c = curves();
        let first = c.to_bytes().unwrap();
        for _ in 0..32 {
            assert_eq!(c.to_bytes().unwrap(), first);
        }
        assert_eq!(TrainingCurves::from_bytes(&first).unwrap(), c);
    }

    #[test]
    fn nearest_is_the_rms_distance_by_hand() {
        let c = curves();
        // A line at z = 2.5 mm: 0.5 mm from c, 1.5 mm from b.
        let cand: Vec<[f64; 2]> = (0..20).map(|t| [t as f64 / 10.0, 0.0025]).collect();
        let n = c.nearest(&cand).unwrap();
        assert_eq!(n.index, 2);
        assert!((n.rms_m - 0.0005).abs() < 1e-9, "{}", n.rms_m);
        // Offset on half the samples only: RMS = sqrt(0.5) · offset.
        let cand: Vec<[f64; 2]> = (0..20)
            .map(|t| [t as f64 / 10.0, if t < 10 { 0.0 } else { -0.002 }])
            .collect();
        let n = c.nearest(&cand).unwrap();
        assert_eq!(n.index, 0);
        assert!((n.rms_m - 0.002 * 0.5f64.sqrt()).abs() < 1e-9);
        // A training curve is at distance 0 of itself (the curves are stored as f32).
        let own: Vec<[f64; 2]> = (0..20)
            .map(|t| [f64::from(t as f32 / 10.0), f64::from(0.001f32)])
            .collect();
        let n = c.nearest(&own).unwrap();
        assert_eq!((n.index, n.rms_m), (1, 0.0));
    }

    #[test]
    fn round_trip_and_bad_input() {
        let c = curves();
        let back = TrainingCurves::from_bytes(&c.to_bytes().unwrap()).unwrap();
        assert_eq!(back.len(), 3);
        assert_eq!(back.id(2), Some("c"));
        let cand: Vec<[f64; 2]> = (0..20).map(|t| [t as f64 / 10.0, 0.0025]).collect();
        assert_eq!(back.nearest(&cand).unwrap(), c.nearest(&cand).unwrap());
        // Wrong length, NaN, garbage bytes, mismatched ids: errors, not panics.
        assert!(c.nearest(&cand[1..]).is_err());
        let mut nan = cand.clone();
        nan[3][1] = f64::NAN;
        assert!(c.nearest(&nan).is_err());
        assert!(TrainingCurves::from_bytes(b"not a container").is_err());
        let e = TrainingCurves::from_features(&[0.0; 6], 1, 3, 2, vec![]).unwrap_err();
        assert!(e.to_string().contains("0 ids for 1 curves"), "{e}");
        let e =
            TrainingCurves::from_features(&[0.0, f32::NAN, 0.0, 0.0], 1, 2, 2, vec!["x".into()])
                .unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }
}
