//! # ftfof-model — the surrogate force models of ftfof
//!
//! This crate owns the two sequence models of the FTFOF pipeline (SPEC §5): trajectory →
//! detachment-force series F_d(t) and trajectory → pre-pressure series F_p(t). Each is a
//! one-layer GRU with a linear read-out at every time step, in PyTorch's exact equations and weight
//! layout, trained with the DILATE loss (or MSE for the paper's comparison). Everything is
//! hand-written: no ML framework.
//!
//! * [`gru`] — the GRU + read-out: f32 batched forward on `matrixmultiply` (the optimiser's hottest
//!   code), a multi-threaded variant, and backward through time.
//! * [`dilate`] — DILATE in f64 exactly as `dilate.md` §3.3 (soft-DTW, TDI, Hessian-vector
//!   product), returning the true gradient of the batch-mean loss; MSE; hard DTW.
//! * [`adam`] — Adam with PyTorch's update rule and defaults, gradient-norm clipping.
//! * [`io`] — safetensors under PyTorch names plus a JSON sidecar ([`io::ModelManifest`]); atomic
//!   writes (through [`ftfof_core::fileio`]); strict shape/dtype checks on load.
//! * [`config`] — what a model file records about its model: normalisation constants, loss and
//!   training configuration (shared by [`io`] and [`train`], so the file format needs no trainer).
//! * [`train`] — the training library: seeded 85 %/15 % split, normalisation, mini-batches, early
//!   stopping, NaN guard, per-epoch records, checkpoint/resume, progress through
//!   [`train::TrainObserver`].
//! * [`folder`] — the models folder: its file names, the ensemble list ([`folder::EnsembleFile`]),
//!   the training summary and the data-set hash every sidecar records.
//! * [`features`] — the documented per-time-step input features of a sampled trajectory.
//! * [`surrogate`] — a trained model ready for the optimiser: raw features in, physical force out.
//! * [`coverage`] — the foot curves a model was trained on, and a candidate's distance to the
//!   nearest of them (the distance-to-data guard).
//!
//! ## Conventions
//!
//! * Inputs `[B, T, F]` and outputs `[B, T]`, row-major, batch first, zero initial state.
//! * Tensor names: `gru.weight_ih_l0` `[3H, F]`, `gru.weight_hh_l0` `[3H, H]`, `gru.bias_ih_l0` `[3H]`,
//!   `gru.bias_hh_l0` `[3H]` (row blocks r | z | n), `head.weight` `[1, H]`, `head.bias` `[1]`.
//! * The model works on normalised data: inputs `(x − mean)/std` per feature, output
//!   `(y − mean)/std`, constants fitted on the training split and stored in the sidecar.
//! * DILATE's gradient is the true gradient of the batch-mean loss; the reference code's autograd
//!   is `B` times larger ([`dilate::GradientForm::Reference`]).
//!
//! ## Example
//!
//! ```
//! use ftfof_model::{Gru, GruWorkspace};
//! // 5 features per step, H = 16, a batch of 2 trajectories of 10 steps.
//! let model = Gru::init(5, 16, 42)?;
//! let x = vec![0.1f32; 2 * 10 * 5];
//! let mut y = vec![0.0f32; 2 * 10];
//! let mut ws = GruWorkspace::new(); // reuse it: buffers are kept between calls
//! model.forward(&x, 2, 10, &mut y, &mut ws)?;
//! assert!(y.iter().all(|v| v.is_finite()));
//! // Wrong shapes are errors, not panics.
//! assert!(model.forward(&x[1..], 2, 10, &mut y, &mut ws).is_err());
//! # Ok::<(), ftfof_model::ModelError>(())
//! ```
//!
//! ## Loading a saved model in PyTorch
//!
//! `io::save_model` writes `NAME.safetensors` and `NAME.json`. In Python:
//!
//! ```python
//! import json, torch, safetensors.torch as st
//! meta, sd = json.load(open("model.json")), st.load_file("model.safetensors")
//! gru = torch.nn.GRU(meta["input_size"], meta["hidden_size"], batch_first=True)
//! head = torch.nn.Linear(meta["hidden_size"], 1)
//! gru.load_state_dict({k[4:]: v for k, v in sd.items() if k.startswith("gru.")}); head.load_state_dict({k[5:]: v for k, v in sd.items() if k.startswith("head.")})
//! ```
//!
//! then `y_norm = head(gru(x_norm)[0])[..., 0]` with `x_norm = (x − input_mean)/input_std` and
//! `y = y_norm · output_std + output_mean` from the sidecar's `normalisation`.

// Numeric kernels index several parallel slices with one loop variable; iterator chains would be
// less readable and no faster.
#![allow(clippy::needless_range_loop)]

pub mod adam;
pub mod config;
pub mod coverage;
pub mod dilate;
pub mod error;
pub mod features;
pub mod folder;
mod gemm;
pub mod gru;
pub mod io;
pub mod math;
pub mod surrogate;
pub mod train;

pub use error::{ModelError, Result};
pub use gru::{Gru, GruTape, GruWorkspace, TENSOR_NAMES};
